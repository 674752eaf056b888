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
//! One constraint rides on the search: at least
//! [`CalibrateConfig::min_shadowed_roof_as_roof`] of the shadowed roof pixels
//! must stay roof. The mean IoU weighs every class alike, but the errors are
//! not alike for the drone: a shadowed roof read as pavement or "other" is a
//! roof the safe-spot search no longer keeps its distance from, while roof
//! read where there is none only makes it more careful. Left to the mean
//! IoU, the offsets of the second shipped model pushed "other" (walls) up
//! and shadowed roof went with it (82 % roof on validation; 90 % for 0.001 of
//! mean IoU). Candidates short of the floor are scored
//! `mean IoU - 10 x shortfall`, so the floor wins whenever it can be met
//! and, when it cannot, the search still climbs toward it.
//!
//! The floor is off by default. It was measured with the weights trained
//! with synthetic shadows (`augment`): on the test split it raised shadowed
//! roof read as roof from 0.820 to 0.902 for 0.003 of mean IoU, but those
//! weights, with or without the floor, released the package in the wrong
//! place more often than the shipped ones on the front paved area (7-8
//! against 4 of 60 episodes on the development houses), so they are not
//! shipped, and the shipped weights' offsets were fitted without it.
//!
//! Only validation images are used, never the test split, so the test score
//! stays an honest estimate. Grass (the most common class) is the reference
//! and keeps offset 0: offsets are only defined up to a common constant.

use crate::data::Sample;
use crate::eval::ConfusionMatrix;
use crate::image_ops::resize_labels_nearest;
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
    /// The least fraction of shadowed roof pixels (where the dataset has
    /// shadow masks) that must stay roof; 0 (the default) turns the floor
    /// off. 0.9, the bar for the test split applied to validation, is
    /// what was measured (module docs).
    pub min_shadowed_roof_as_roof: f64,
}

/// Weight of a shortfall below [`CalibrateConfig::min_shadowed_roof_as_roof`]
/// against mean IoU (a point of recall short costs 0.1 of mean IoU).
const SHADOW_SHORTFALL_WEIGHT: f64 = 10.0;

impl Default for CalibrateConfig {
    fn default() -> Self {
        Self {
            max_bias: 4.0,
            step: 0.125,
            sweeps: 3,
            height_range_m: [20.0, 30.0],
            // Off by default, with the shadow augmentation: see the module docs.
            min_shadowed_roof_as_roof: 0.0,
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
    /// Fraction of shadowed roof pixels read as roof, with no offsets and with
    /// them (`None` without shadow masks).
    #[serde(default)]
    pub shadowed_roof_as_roof_before: Option<f64>,
    /// See `shadowed_roof_as_roof_before`.
    #[serde(default)]
    pub shadowed_roof_as_roof_after: Option<f64>,
}

impl CalibrationReport {
    /// "val mean IoU a -> b[, shadowed roof as roof c -> d]", for logs and
    /// provenance notes.
    pub fn describe(&self) -> String {
        let mut s = format!(
            "val mean IoU {:.4} -> {:.4}",
            self.mean_iou_before, self.mean_iou_after
        );
        if let (Some(a), Some(b)) = (
            self.shadowed_roof_as_roof_before,
            self.shadowed_roof_as_roof_after,
        ) {
            s.push_str(&format!(", shadowed roof as roof {a:.3} -> {b:.3}"));
        }
        s
    }
}

/// Raw logits and truth of the calibration pixels.
struct Pixels {
    /// `[pixel][class]` logits, flattened.
    logits: Vec<f32>,
    /// True class index per pixel.
    truth: Vec<u8>,
    /// Whether the pixel is roof in shadow.
    shadowed_roof: Vec<bool>,
}

/// What a candidate set of offsets is worth (see the module docs).
fn objective(mean_iou: f64, shadowed_roof_as_roof: Option<f64>, floor: f64) -> f64 {
    let short = shadowed_roof_as_roof.map_or(0.0, |r| (floor - r).max(0.0));
    mean_iou - SHADOW_SHORTFALL_WEIGHT * short
}

impl Pixels {
    fn len(&self) -> usize {
        self.truth.len()
    }

    fn shadowed_roof_count(&self) -> u64 {
        self.shadowed_roof.iter().filter(|&&b| b).count() as u64
    }

    /// Fraction of shadowed roof pixels whose biased arg-max is roof.
    fn shadowed_roof_as_roof(&self, bias: &[f32]) -> Option<f64> {
        let k = AerialClass::COUNT;
        let roof = AerialClass::Roof.index() as usize;
        let total = self.shadowed_roof_count();
        let ok = self
            .logits
            .chunks_exact(k)
            .zip(&self.shadowed_roof)
            .filter(|(row, s)| **s && biased_argmax(row, bias) == roof)
            .count();
        (total > 0).then(|| ok as f64 / total as f64)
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
    let shadow_before = pixels.shadowed_roof_as_roof(&bias);
    let floor = cfg.min_shadowed_roof_as_roof;
    let n_steps = (cfg.max_bias / cfg.step).round() as i32;
    let grid: Vec<f32> = (-n_steps..=n_steps).map(|i| i as f32 * cfg.step).collect();
    let mut best_score = objective(before, shadow_before, floor);
    for _ in 0..cfg.sweeps {
        let mut changed = false;
        for c in (0..k).filter(|&c| c != reference) {
            let (b, score) = best_offset_for(&pixels, &bias, c, &grid, floor);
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
        mean_iou_before: before,
        mean_iou_after: pixels.confusion(&bias).mean_iou(),
        images: used.len(),
        pixels: pixels.len(),
        shadowed_roof_as_roof_before: shadow_before,
        shadowed_roof_as_roof_after: pixels.shadowed_roof_as_roof(&bias),
        class_bias: bias,
    })
}

/// The offset of class `c` (others fixed) with the best [`objective`], scored
/// on every pixel: pixel goes to `c` iff `b > margin`, where `margin` is the
/// best other biased logit minus `l_c`, so one pass per pixel serves every
/// candidate.
fn best_offset_for(
    pixels: &Pixels,
    bias: &[f32],
    c: usize,
    grid: &[f32],
    shadow_floor: f64,
) -> (f32, f64) {
    let k = AerialClass::COUNT;
    let roof = AerialClass::Roof.index() as usize;
    // Shadowed roof pixels read as roof when `c` is never chosen, and the
    // change each candidate brings (+1: moves to roof, -1: moves off it).
    let mut shadow_roof_base = 0i64;
    let mut shadow_roof_delta = vec![0i64; grid.len()];
    let shadow_total = pixels.shadowed_roof_count();
    // base[t][p]: counts when class c is never chosen; moved[g][t]: pixels of
    // truth t that candidate g moves to c (from their other arg-max `p`), kept
    // with `from[g][t][p]` so the matrix of each candidate is exact.
    let mut from = vec![[[0u64; AerialClass::COUNT]; AerialClass::COUNT]; grid.len()];
    let mut base = [[0u64; AerialClass::COUNT]; AerialClass::COUNT];
    for (i_px, (row, &t)) in pixels.logits.chunks_exact(k).zip(&pixels.truth).enumerate() {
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
        let shadowed_roof = pixels.shadowed_roof[i_px];
        shadow_roof_base += i64::from(shadowed_roof && other == roof);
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
            if shadowed_roof {
                shadow_roof_delta[first] += i64::from(c == roof) - i64::from(other == roof);
            }
        }
    }
    let mut best = (bias[c], f64::NEG_INFINITY);
    let mut m = ConfusionMatrix { counts: base };
    let mut shadow_roof = shadow_roof_base;
    for ((g, moved), delta) in grid.iter().zip(&from).zip(&shadow_roof_delta) {
        shadow_roof += delta;
        // Pixels whose threshold is this candidate join class c from here on.
        for (row, moved_row) in m.counts.iter_mut().zip(moved) {
            for p in 0..k {
                let n = moved_row[p];
                row[p] -= n;
                row[c] += n;
            }
        }
        let recall = (shadow_total > 0).then(|| shadow_roof as f64 / shadow_total as f64);
        let score = objective(m.mean_iou(), recall, shadow_floor);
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
    let mut shadowed_roof = Vec::with_capacity(used.len() * area);
    for chunk in used.chunks(BATCH) {
        let inputs: Vec<Vec<f32>> = chunk
            .iter()
            .map(|s| seg.sample_input(s))
            .collect::<Result<_, _>>()?;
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
            // Shadowed roof as a label map (roof, else other), resized the same way.
            let shadow = s.shadow.as_ref().map(|mask| {
                let marked = doorstep_core::LabelMap::from_fn(
                    s.labels.width(),
                    s.labels.height(),
                    |u, v| {
                        let i = v * s.labels.width() + u;
                        let roof = s.labels.get(u, v) == Some(AerialClass::Roof);
                        if roof && mask.get(i).copied().unwrap_or(false) {
                            AerialClass::Roof
                        } else {
                            AerialClass::Other
                        }
                    },
                );
                resize_labels_nearest(&marked, w as usize, h as usize)
            });
            for (i, &t) in labels.as_slice().iter().enumerate() {
                truth.push(t.index());
                shadowed_roof.push(
                    shadow
                        .as_ref()
                        .is_some_and(|m| m.as_slice().get(i) == Some(&AerialClass::Roof)),
                );
                logits.extend((0..k).map(|c| img[c * area + i]));
            }
        }
    }
    Ok(Pixels {
        logits,
        truth,
        shadowed_roof,
    })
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
        let shadowed_roof = vec![false; truth.len()];
        Pixels {
            logits,
            truth,
            shadowed_roof,
        }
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
        let (b, score) = best_offset_for(&p, &zero, veg as usize, &grid, 0.9);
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

    #[test]
    fn the_shadowed_roof_floor_is_kept_at_a_little_cost_in_mean_iou() {
        let roof = AerialClass::Roof.index();
        let other = AerialClass::Other.index();
        let k = AerialClass::COUNT;
        // 100 sunlit roof pixels (roof 3, other 1); 5 shadowed roof pixels
        // (roof 1, other 1.3); 40 true "other" pixels just as near roof
        // (other 1.1 .. 1.3 over roof 1); 100 grass pixels (grass 1).
        let mut logits = Vec::new();
        let mut truth = Vec::new();
        let mut shadowed_roof = Vec::new();
        let mut push = |t: u8, roof_l: f32, other_l: f32, grass_l: f32, shadow: bool| {
            let mut row = vec![0.0f32; k];
            row[roof as usize] = roof_l;
            row[other as usize] = other_l;
            row[AerialClass::Grass.index() as usize] = grass_l;
            logits.extend(row);
            truth.push(t);
            shadowed_roof.push(shadow);
        };
        for _ in 0..100 {
            push(roof, 3.0, 1.0, 0.0, false);
        }
        for _ in 0..5 {
            push(roof, 1.0, 1.3, 0.0, true);
        }
        for i in 0..40 {
            push(other, 1.0, 1.1 + 0.005 * i as f32, 0.0, false);
        }
        for _ in 0..100 {
            push(AerialClass::Grass.index(), 0.0, 0.0, 1.0, false);
        }
        let p = Pixels {
            logits,
            truth,
            shadowed_roof,
        };
        let zero = vec![0.0; k];
        assert_eq!(p.shadowed_roof_as_roof(&zero), Some(0.0));
        let grid: Vec<f32> = (-16..=16).map(|i| i as f32 * 0.125).collect();
        // Without the floor "other" keeps its offset: moving it costs IoU.
        let (b_free, _) = best_offset_for(&p, &zero, other as usize, &grid, 0.0);
        assert_eq!(b_free, 0.0);
        // With it, "other" is pulled back until the shadowed roof is roof.
        let (b, score) = best_offset_for(&p, &zero, other as usize, &grid, 0.9);
        let mut bias = zero.clone();
        bias[other as usize] = b;
        let recall = p.shadowed_roof_as_roof(&bias).unwrap();
        assert!(recall >= 0.9, "offset {b}: {recall}");
        // The objective it reports is what the offsets give.
        let exact = objective(p.confusion(&bias).mean_iou(), Some(recall), 0.9);
        assert!((exact - score).abs() < 1e-12, "{exact} vs {score}");
    }
}
