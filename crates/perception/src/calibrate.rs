//! Fitting the per-class logit offsets ([`ModelSpec::class_bias`](crate::ModelSpec))
//! on the validation split.
//!
//! The network is trained with class-weighted cross-entropy, Dice and extra
//! crops around rare classes ([`crate::train`]). All three make it say
//! "vegetation" or "car" more often than those classes occur, which buys
//! recall but costs IoU: in the first shipped model, false vegetation pixels
//! outnumbered true ones about 2:1. Adding a constant `b_c` to the logit of
//! class `c` before the arg-max moves the decision boundary between that class
//! and the others without retraining. This module picks the offsets that
//! maximise the validation mean IoU, by coordinate ascent over a grid: one
//! class at a time, every candidate offset is scored exactly on every
//! validation pixel (a pixel goes to class `c` iff `l_c + b_c` beats the best
//! other biased logit), and the best one is kept; a few sweeps converge.
//!
//! Only validation images are used, never the test split, so the test score
//! stays an honest estimate. Grass (the most common class) is the reference
//! and keeps offset 0: offsets are only defined up to a common constant.

use crate::data::Sample;
use crate::eval::ConfusionMatrix;
use crate::image_ops::{resize_labels_nearest, resize_rgb, rgb_to_planar};
use crate::{PerceptionError, UnetSegmenter};
use doorstep_core::AerialClass;
use serde::{Deserialize, Serialize};

/// Images per forward pass while collecting logits.
const BATCH: usize = 4;

/// Settings of the offset search.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct CalibrateConfig {
    /// Offsets searched lie in `[-max_bias, max_bias]`.
    pub max_bias: f32,
    /// Grid step of the search.
    pub step: f32,
    /// Coordinate-ascent sweeps over the classes.
    pub sweeps: usize,
    /// Only validation images taken from these heights (m) are used: the
    /// operating band, where the test bar is set.
    pub height_range_m: [f32; 2],
}

impl Default for CalibrateConfig {
    fn default() -> Self {
        Self {
            max_bias: 4.0,
            step: 0.125,
            sweeps: 3,
            height_range_m: [20.0, 30.0],
        }
    }
}

/// What the search found.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CalibrationReport {
    /// The offsets, by class index.
    pub class_bias: Vec<f32>,
    /// Validation mean IoU (7 classes) with no offsets.
    pub mean_iou_before: f64,
    /// Validation mean IoU with the offsets.
    pub mean_iou_after: f64,
    /// Validation images used.
    pub images: usize,
    /// Validation pixels used.
    pub pixels: usize,
}

/// Raw logits and truth of the calibration pixels.
struct Pixels {
    /// `[pixel][class]` logits, flattened.
    logits: Vec<f32>,
    /// True class index per pixel.
    truth: Vec<u8>,
}

impl Pixels {
    fn len(&self) -> usize {
        self.truth.len()
    }

    /// Confusion of the arg-max of `logits + bias`.
    fn confusion(&self, bias: &[f32]) -> ConfusionMatrix {
        let k = AerialClass::COUNT;
        let mut m = ConfusionMatrix::default();
        for (row, &t) in self.logits.chunks_exact(k).zip(&self.truth) {
            let p = biased_argmax(row, bias);
            m.counts[t as usize][p] += 1;
        }
        m
    }
}

fn biased_argmax(row: &[f32], bias: &[f32]) -> usize {
    let mut best = 0;
    let mut best_v = f32::NEG_INFINITY;
    for (i, (&l, &b)) in row.iter().zip(bias).enumerate() {
        if l + b > best_v {
            best_v = l + b;
            best = i;
        }
    }
    best
}

/// Fits the class offsets of `seg` on `samples` (the validation split) and
/// returns them with the scores before and after; `seg` is not changed.
pub fn fit_class_bias(
    seg: &UnetSegmenter,
    samples: &[Sample],
    cfg: &CalibrateConfig,
) -> Result<CalibrationReport, PerceptionError> {
    if !(cfg.step > 0.0
        && cfg.max_bias >= 0.0
        && cfg.max_bias <= crate::segment::spec::MAX_CLASS_BIAS)
    {
        return Err(PerceptionError::BadConfig(format!(
            "calibration grid step {} must be positive and max_bias {} within 0..={}",
            cfg.step,
            cfg.max_bias,
            crate::segment::spec::MAX_CLASS_BIAS
        )));
    }
    let [lo, hi] = cfg.height_range_m;
    let used: Vec<&Sample> = samples
        .iter()
        .filter(|s| s.info.height_m >= lo && s.info.height_m <= hi)
        .collect();
    if used.is_empty() {
        return Err(PerceptionError::BadConfig(format!(
            "no validation images from {lo}-{hi} m to calibrate on ({} images in all); \
             render the dataset with `doorstep dataset aerial`",
            samples.len()
        )));
    }
    let pixels = collect_pixels(seg, &used)?;
    let k = AerialClass::COUNT;
    let reference = AerialClass::Grass.index() as usize;
    let mut bias = vec![0.0f32; k];
    let before = pixels.confusion(&bias).mean_iou();
    let n_steps = (cfg.max_bias / cfg.step).round() as i32;
    let grid: Vec<f32> = (-n_steps..=n_steps).map(|i| i as f32 * cfg.step).collect();
    let mut best_score = before;
    for _ in 0..cfg.sweeps {
        let mut changed = false;
        for c in (0..k).filter(|&c| c != reference) {
            let (b, score) = best_offset_for(&pixels, &bias, c, &grid);
            if score > best_score + 1e-12 {
                bias[c] = b;
                best_score = score;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    Ok(CalibrationReport {
        class_bias: bias,
        mean_iou_before: before,
        mean_iou_after: best_score,
        images: used.len(),
        pixels: pixels.len(),
    })
}

/// The offset of class `c` (others fixed) with the best mean IoU, scored on
/// every pixel: pixel goes to `c` iff `b > margin`, where `margin` is the best
/// other biased logit minus `l_c`, so one pass per pixel serves every candidate.
fn best_offset_for(pixels: &Pixels, bias: &[f32], c: usize, grid: &[f32]) -> (f32, f64) {
    let k = AerialClass::COUNT;
    // base[t][p]: counts when class c is never chosen; moved[g][t]: pixels of
    // truth t that candidate g moves to c (from their other arg-max `p`), kept
    // with `from[g][t][p]` so the matrix of each candidate is exact.
    let mut from = vec![[[0u64; AerialClass::COUNT]; AerialClass::COUNT]; grid.len()];
    let mut base = [[0u64; AerialClass::COUNT]; AerialClass::COUNT];
    for (row, &t) in pixels.logits.chunks_exact(k).zip(&pixels.truth) {
        let mut other = 0;
        let mut other_v = f32::NEG_INFINITY;
        for (i, (&l, &b)) in row.iter().zip(bias).enumerate() {
            if i != c && l + b > other_v {
                other_v = l + b;
                other = i;
            }
        }
        base[t as usize][other] += 1;
        let margin = other_v - row[c];
        // Candidates are sorted: the first that wins and every later one take the
        // pixel. `c` wins when `l_c + g` beats the best other; on an exact tie the
        // lower class index wins, as in `biased_argmax`.
        let first = if c < other {
            grid.partition_point(|&g| g < margin)
        } else {
            grid.partition_point(|&g| g <= margin)
        };
        if first < grid.len() {
            from[first][t as usize][other] += 1;
        }
    }
    let mut best = (bias[c], f64::NEG_INFINITY);
    let mut m = ConfusionMatrix { counts: base };
    for (g, moved) in grid.iter().zip(&from) {
        // Pixels whose threshold is this candidate join class c from here on.
        for (row, moved_row) in m.counts.iter_mut().zip(moved) {
            for p in 0..k {
                let n = moved_row[p];
                row[p] -= n;
                row[c] += n;
            }
        }
        let score = m.mean_iou();
        // Ties go to the offset nearest zero (the least change).
        if score > best.1 + 1e-12 || ((score - best.1).abs() <= 1e-12 && g.abs() < best.0.abs()) {
            best = (*g, score);
        }
    }
    best
}

fn collect_pixels(seg: &UnetSegmenter, used: &[&Sample]) -> Result<Pixels, PerceptionError> {
    let spec = seg.spec();
    let (w, h) = (spec.input_width, spec.input_height);
    let area = (w * h) as usize;
    let k = AerialClass::COUNT;
    let mut logits = Vec::with_capacity(used.len() * area * k);
    let mut truth = Vec::with_capacity(used.len() * area);
    for chunk in used.chunks(BATCH) {
        let inputs: Vec<Vec<f32>> = chunk
            .iter()
            .map(|s| rgb_to_planar(&resize_rgb(&s.image, w, h)))
            .collect();
        let out = seg.predict_logits_sized(&inputs, w as usize, h as usize)?;
        if out.len() != chunk.len() * k * area {
            return Err(PerceptionError::Network(format!(
                "the network returned {} logits for {} images of {w}x{h} and {k} classes",
                out.len(),
                chunk.len()
            )));
        }
        for (s, img) in chunk.iter().zip(out.chunks_exact(k * area)) {
            let labels = resize_labels_nearest(&s.labels, w as usize, h as usize);
            for (i, &t) in labels.as_slice().iter().enumerate() {
                truth.push(t.index());
                logits.extend((0..k).map(|c| img[c * area + i]));
            }
        }
    }
    Ok(Pixels { logits, truth })
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// Pixels whose logits favour class `fav` by `gap`, with truth `t`.
    fn px(rows: &[(u8, usize, f32)]) -> Pixels {
        let k = AerialClass::COUNT;
        let mut logits = Vec::new();
        let mut truth = Vec::new();
        for &(t, fav, gap) in rows {
            let mut row = vec![0.0f32; k];
            row[AerialClass::Grass.index() as usize] = 1.0;
            row[fav] = 1.0 + gap;
            logits.extend(row);
            truth.push(t);
        }
        Pixels { logits, truth }
    }

    #[test]
    fn an_over_predicted_class_gets_a_negative_offset_that_is_scored_exactly() {
        let veg = AerialClass::Vegetation.index();
        let grass = AerialClass::Grass.index();
        // 10 true vegetation pixels favoured by 2; 30 grass pixels wrongly
        // favouring vegetation by 0.5; 60 plain grass pixels (tie -> grass, index 2 < 3).
        let mut rows = vec![(veg, veg as usize, 2.0); 10];
        rows.extend(vec![(grass, veg as usize, 0.5); 30]);
        rows.extend(vec![(grass, grass as usize, 0.0); 60]);
        let p = px(&rows);
        let zero = vec![0.0; AerialClass::COUNT];
        let before = p.confusion(&zero);
        assert_eq!(before.counts[grass as usize][veg as usize], 30);
        let grid: Vec<f32> = (-16..=16).map(|i| i as f32 * 0.25).collect();
        let (b, score) = best_offset_for(&p, &zero, veg as usize, &grid);
        // Any offset in (-2, -0.5] removes the false pixels and keeps the true ones;
        // the one nearest zero is -0.5 (a pixel with margin exactly -b stays grass).
        assert_eq!(b, -0.5);
        let mut bias = zero.clone();
        bias[veg as usize] = b;
        let after = p.confusion(&bias);
        assert_eq!(after.counts[grass as usize][veg as usize], 0);
        assert_eq!(after.counts[veg as usize][veg as usize], 10);
        assert!((after.mean_iou() - score).abs() < 1e-12, "{score}");
        assert!(score > before.mean_iou());
    }
}
