//! Scoring a segmenter: confusion matrix, per-class IoU and pixel accuracy in
//! the layout of the paper's Table I, the shadowed-roof recall (the paper's
//! main failure: shadowed roof read as pavement), and the time per frame.

use crate::data::Sample;
use crate::{PerceptionError, UnetSegmenter};
use doorstep_core::AerialClass;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::time::Instant;

/// The classes averaged into the mean IoU: every class but `other`, which is
/// a catch-all rather than something the drone must recognise.
pub const SCORED_CLASSES: [AerialClass; 7] = [
    AerialClass::Roof,
    AerialClass::Paved,
    AerialClass::Grass,
    AerialClass::Vegetation,
    AerialClass::Tree,
    AerialClass::Car,
    AerialClass::Fence,
];

/// The paper's Table I (U-Net on the Semantic Drone Dataset), for comparison.
pub const PAPER_TABLE_I: [(AerialClass, f64); 6] = [
    (AerialClass::Roof, 0.81),
    (AerialClass::Paved, 0.76),
    (AerialClass::Car, 0.74),
    (AerialClass::Grass, 0.69),
    (AerialClass::Vegetation, 0.54),
    (AerialClass::Tree, 0.15),
];

/// The paper's pixel accuracy.
pub const PAPER_PIXEL_ACCURACY: f64 = 0.836;

/// Pixel counts: `counts[truth][prediction]`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ConfusionMatrix {
    /// `counts[t][p]`: pixels of true class `t` predicted as `p`.
    pub counts: [[u64; AerialClass::COUNT]; AerialClass::COUNT],
}

impl ConfusionMatrix {
    /// Adds one pixel.
    pub fn add(&mut self, truth: AerialClass, prediction: AerialClass) {
        self.counts[truth.index() as usize][prediction.index() as usize] += 1;
    }

    /// Adds two aligned class slices (extra elements of the longer one are ignored).
    pub fn add_all(&mut self, truth: &[AerialClass], prediction: &[AerialClass]) {
        for (&t, &p) in truth.iter().zip(prediction) {
            self.add(t, p);
        }
    }

    /// Adds another matrix.
    pub fn merge(&mut self, other: &ConfusionMatrix) {
        for t in 0..AerialClass::COUNT {
            for p in 0..AerialClass::COUNT {
                self.counts[t][p] += other.counts[t][p];
            }
        }
    }

    /// Total pixels.
    pub fn total(&self) -> u64 {
        self.counts.iter().flatten().sum()
    }

    /// Pixels of true class `c`.
    pub fn support(&self, c: AerialClass) -> u64 {
        self.counts[c.index() as usize].iter().sum()
    }

    /// Intersection over union of class `c`, `TP / (TP + FP + FN)`; `None` when the
    /// class appears neither in the truth nor in the prediction.
    pub fn iou(&self, c: AerialClass) -> Option<f64> {
        let i = c.index() as usize;
        let tp = self.counts[i][i];
        let fn_ = self.support(c) - tp;
        let fp: u64 = (0..AerialClass::COUNT)
            .map(|t| self.counts[t][i])
            .sum::<u64>()
            - tp;
        let union = tp + fn_ + fp;
        (union > 0).then(|| tp as f64 / union as f64)
    }

    /// Fraction of pixels labelled correctly.
    pub fn pixel_accuracy(&self) -> f64 {
        let correct: u64 = (0..AerialClass::COUNT).map(|i| self.counts[i][i]).sum();
        correct as f64 / self.total().max(1) as f64
    }

    /// Mean IoU over [`SCORED_CLASSES`] that are present (truth or prediction).
    pub fn mean_iou(&self) -> f64 {
        let v: Vec<f64> = SCORED_CLASSES.iter().filter_map(|&c| self.iou(c)).collect();
        if v.is_empty() {
            0.0
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    }

    /// Row-normalised matrix (each true class sums to 1; empty rows stay 0).
    pub fn normalised_rows(&self) -> [[f64; AerialClass::COUNT]; AerialClass::COUNT] {
        let mut out = [[0.0; AerialClass::COUNT]; AerialClass::COUNT];
        for (t, row) in self.counts.iter().enumerate() {
            let s: u64 = row.iter().sum();
            if s > 0 {
                for (p, &n) in row.iter().enumerate() {
                    out[t][p] = n as f64 / s as f64;
                }
            }
        }
        out
    }
}

/// The result of `doorstep eval segmenter` (the `--json` object).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EvalReport {
    /// Segmenter name.
    pub segmenter: String,
    /// IoU per class name (classes never seen nor predicted are left out).
    pub iou: BTreeMap<String, f64>,
    /// Mean IoU over the seven scored classes.
    pub mean_iou: f64,
    /// Pixel accuracy over all pixels.
    pub pixel_accuracy: f64,
    /// Fraction of shadowed roof pixels labelled roof (`None` without shadow masks).
    pub shadowed_roof_as_roof: Option<f64>,
    /// Shadowed roof pixels counted.
    pub shadowed_roof_pixels: u64,
    /// Size of the frames segmented, `[width, height]` (of the first sample):
    /// the camera's full frame when the dataset's full renders were loaded,
    /// else the stored image. The times below include resizing it.
    #[serde(default)]
    pub frame_px: [u32; 2],
    /// Mean wall time per frame (ms), resize included, on this machine's threads.
    pub ms_per_frame: f64,
    /// Mean CPU time of this process per frame (ms; Linux only). On a shared
    /// machine this is the better measure of the network's own cost.
    pub cpu_ms_per_frame: Option<f64>,
    /// Scene seeds of the evaluated images.
    pub seeds: Vec<u64>,
    /// Number of images.
    pub images: usize,
    /// Camera heights covered (m), `[min, max]`.
    pub height_range_m: [f32; 2],
    /// The confusion matrix.
    pub confusion: ConfusionMatrix,
}

impl EvalReport {
    /// The paper's Table I layout, with the paper's numbers beside ours.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:<12} {:>8} {:>8} {:>12}",
            "class", "IoU", "paper", "pixels"
        );
        for c in AerialClass::ALL {
            let ours = self
                .iou
                .get(c.name())
                .map_or("-".to_string(), |v| format!("{v:.3}"));
            let paper = PAPER_TABLE_I
                .iter()
                .find(|(pc, _)| *pc == c)
                .map_or("-".to_string(), |(_, v)| format!("{v:.2}"));
            let _ = writeln!(
                s,
                "{:<12} {:>8} {:>8} {:>12}",
                c.name(),
                ours,
                paper,
                self.confusion.support(c)
            );
        }
        let _ = writeln!(
            s,
            "{:<12} {:>8.3} {:>8}",
            "mean IoU (7)", self.mean_iou, "-"
        );
        let _ = writeln!(
            s,
            "{:<12} {:>8.3} {:>8.3}",
            "pixel acc.", self.pixel_accuracy, PAPER_PIXEL_ACCURACY
        );
        if let Some(r) = self.shadowed_roof_as_roof {
            let _ = writeln!(
                s,
                "shadowed roof labelled roof: {:.3} of {} pixels",
                r, self.shadowed_roof_pixels
            );
        }
        let _ = writeln!(
            s,
            "{} images, seeds {}..{}, heights {:.1}-{:.1} m, {}x{} px frames (resize included): \
             {:.1} ms/frame wall{}",
            self.images,
            self.seeds
                .first()
                .map_or("-".to_string(), |s| s.to_string()),
            self.seeds.last().map_or("-".to_string(), |s| s.to_string()),
            self.height_range_m[0],
            self.height_range_m[1],
            self.frame_px[0],
            self.frame_px[1],
            self.ms_per_frame,
            self.cpu_ms_per_frame
                .map_or(String::new(), |c| format!(", {c:.1} ms/frame CPU"))
        );
        s
    }
}

/// How [`evaluate_with`] segments each sample and what it scores against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum EvalMode {
    /// The frame resized to the network's input; scored against the stored
    /// labels (the majority of each block of the camera frame's labels).
    #[default]
    NetworkInput,
    /// The frame rescaled to the network's training scale from its height
    /// ([`UnetSegmenter::segment_image_at_gsd`], what a look on the way down
    /// does); scored against the stored labels.
    TrainingScale,
    /// The network's logits up-sampled to the camera frame
    /// ([`UnetSegmenter::segment_sample_at_frame`]) and scored against the
    /// frame's own labels (`label_full` in the manifest), with the shadow
    /// mask repeated over each block: what the planner's label map is
    /// worth at the resolution it uses it.
    CameraResolution,
}

/// Segments every sample (at its own size, resize included) and scores it.
/// Returns the report and the predictions in sample order.
pub fn evaluate(
    segmenter: &UnetSegmenter,
    samples: &[Sample],
) -> Result<(EvalReport, Vec<doorstep_core::LabelMap>), PerceptionError> {
    evaluate_with(segmenter, samples, EvalMode::NetworkInput)
}

/// [`evaluate`] in any [`EvalMode`].
pub fn evaluate_with(
    segmenter: &UnetSegmenter,
    samples: &[Sample],
    mode: EvalMode,
) -> Result<(EvalReport, Vec<doorstep_core::LabelMap>), PerceptionError> {
    if samples.is_empty() {
        return Err(PerceptionError::BadConfig(
            "no samples to evaluate; check the split and the height filter".to_string(),
        ));
    }
    let mut confusion = ConfusionMatrix::default();
    let (mut shadow_roof, mut shadow_roof_ok) = (0u64, 0u64);
    let mut any_shadow = false;
    let mut predictions = Vec::with_capacity(samples.len());
    let mut elapsed_s = 0.0;
    let cpu0 = process_cpu_s();
    for s in samples {
        let t0 = Instant::now();
        let pred = match mode {
            EvalMode::TrainingScale => {
                let frame = s.camera_frame();
                let half = (0.5 * s.info.hfov_deg).to_radians().tan();
                let gsd = 2.0 * s.info.height_m * half / frame.width().max(1) as f32;
                crate::image_ops::resize_labels_nearest(
                    &segmenter.segment_image_at_gsd(frame, gsd)?,
                    s.labels.width(),
                    s.labels.height(),
                )
            }
            EvalMode::NetworkInput => segmenter.segment_sample(s)?,
            EvalMode::CameraResolution => segmenter.segment_sample_at_frame(s)?,
        };
        elapsed_s += t0.elapsed().as_secs_f64();
        let truth = match mode {
            EvalMode::CameraResolution => s.labels_full.as_ref().ok_or_else(|| {
                PerceptionError::BadConfig(format!(
                    "sample {} has no camera-resolution labels (`label_full`); \
                     regenerate the dataset with `doorstep dataset aerial`",
                    s.info.image
                ))
            })?,
            _ => &s.labels,
        };
        if (truth.width(), truth.height()) != (pred.width(), pred.height()) {
            return Err(PerceptionError::BadConfig(format!(
                "sample {}: labels are {}x{} and the prediction {}x{}",
                s.info.image,
                truth.width(),
                truth.height(),
                pred.width(),
                pred.height()
            )));
        }
        confusion.add_all(truth.as_slice(), pred.as_slice());
        if let Some(mask) = &s.shadow {
            any_shadow = true;
            // The mask has the stored labels' size; a camera-resolution
            // pixel takes the flag of the block it lies in.
            let (mw, mh) = (s.labels.width(), s.labels.height());
            let (tw, th) = (truth.width(), truth.height());
            for (i, (&t, &p)) in truth.as_slice().iter().zip(pred.as_slice()).enumerate() {
                let (x, y) = (i % tw, i / tw);
                let m = mask
                    .get((y * mh / th) * mw + x * mw / tw)
                    .copied()
                    .unwrap_or(false);
                if m && t == AerialClass::Roof {
                    shadow_roof += 1;
                    shadow_roof_ok += u64::from(p == AerialClass::Roof);
                }
            }
        }
        predictions.push(pred);
    }
    let cpu_ms_per_frame = match (cpu0, process_cpu_s()) {
        (Some(a), Some(b)) => Some(1e3 * (b - a) / samples.len() as f64),
        _ => None,
    };
    let mut seeds: Vec<u64> = samples.iter().map(|s| s.info.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    let heights = samples.iter().map(|s| s.info.height_m);
    let height_range_m = [
        heights.clone().fold(f32::INFINITY, f32::min),
        heights.fold(f32::NEG_INFINITY, f32::max),
    ];
    let report = EvalReport {
        segmenter: crate::Segmenter::name(segmenter).to_string(),
        iou: AerialClass::ALL
            .iter()
            .filter_map(|&c| confusion.iou(c).map(|v| (c.name().to_string(), v)))
            .collect(),
        mean_iou: confusion.mean_iou(),
        pixel_accuracy: confusion.pixel_accuracy(),
        shadowed_roof_as_roof: (any_shadow && shadow_roof > 0)
            .then(|| shadow_roof_ok as f64 / shadow_roof as f64),
        shadowed_roof_pixels: shadow_roof,
        frame_px: [
            samples[0].camera_frame().width(),
            samples[0].camera_frame().height(),
        ],
        ms_per_frame: 1e3 * elapsed_s / samples.len() as f64,
        cpu_ms_per_frame,
        seeds,
        images: samples.len(),
        height_range_m,
        confusion,
    };
    Ok((report, predictions))
}

/// Clock ticks per second of `/proc/self/stat` (USER_HZ, 100 on Linux).
const PROC_TICKS_PER_S: f64 = 100.0;

/// User + system CPU time of this process (s), from `/proc/self/stat`; `None`
/// where that file does not exist or cannot be parsed.
pub fn process_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are the
    // 12th and 13th of them (fields 14 and 15 of proc(5)).
    let rest = stat.get(stat.rfind(')')? + 1..)?;
    let mut f = rest.split_whitespace().skip(11);
    let utime: f64 = f.next()?.parse().ok()?;
    let stime: f64 = f.next()?.parse().ok()?;
    Some((utime + stime) / PROC_TICKS_PER_S)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use AerialClass::*;

    #[test]
    fn iou_and_accuracy_match_a_hand_count() {
        let mut m = ConfusionMatrix::default();
        // 3 roof pixels: 2 right, 1 read as paved; 2 paved pixels: 1 right, 1 read as roof.
        m.add_all(
            &[Roof, Roof, Roof, Paved, Paved],
            &[Roof, Roof, Paved, Paved, Roof],
        );
        // roof: TP 2, FN 1, FP 1 -> 2/4; paved: TP 1, FN 1, FP 1 -> 1/3
        assert!((m.iou(Roof).unwrap() - 0.5).abs() < 1e-12);
        assert!((m.iou(Paved).unwrap() - 1.0 / 3.0).abs() < 1e-12);
        assert_eq!(m.iou(Tree), None);
        assert!((m.pixel_accuracy() - 0.6).abs() < 1e-12);
        assert!((m.mean_iou() - (0.5 + 1.0 / 3.0) / 2.0).abs() < 1e-12);
        let n = m.normalised_rows();
        assert!((n[0][1] - 1.0 / 3.0).abs() < 1e-12 && n[4][4] == 0.0);
    }

    #[test]
    fn process_cpu_time_grows_with_work() {
        if let Some(a) = process_cpu_s() {
            let mut x = 0u64;
            let t0 = std::time::Instant::now();
            while t0.elapsed().as_millis() < 60 {
                x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
            }
            std::hint::black_box(x);
            let b = process_cpu_s().unwrap();
            assert!(b >= a);
        }
    }

    #[test]
    fn other_does_not_enter_the_mean() {
        let mut m = ConfusionMatrix::default();
        m.add_all(&[Grass, Other], &[Grass, Roof]);
        assert_eq!(m.iou(Other), Some(0.0));
        // grass 1.0, roof 0.0 (predicted but absent)
        assert!((m.mean_iou() - 0.5).abs() < 1e-12);
    }
}
