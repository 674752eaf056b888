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
//! The floor can be held with confidence
//! ([`CalibrateConfig::shadowed_roof_confidence`]): the fraction checked is
//! then a lower quantile over bootstrap resamples of the validation houses,
//! not the pooled fraction, because the pooled floor fitted on 12 houses
//! landed under it on the test split's 24 in four runs of five.
//!
//! After the offsets, per-class blob margins can be fitted too
//! ([`CalibrateConfig::fit_blob_margins`], `segment::blobs`): each with a new
//! offset for its class, scored exactly on inference's own labels.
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
    /// How sure the floor must be, as a fraction: 0 (the default, and what
    /// files without the field read as) holds the pooled validation fraction
    /// to the floor; a value in (0, 1) holds the `1 - confidence` quantile of
    /// that fraction over [`BOOTSTRAP_RESAMPLES`] resamples of the validation
    /// houses (scene seeds, drawn with replacement; a house's views share its
    /// roofs, so they are not independent). See "Class offsets" in
    /// docs/segmenter.md for why.
    #[serde(default)]
    pub shadowed_roof_confidence: f64,
    /// After the offsets, also fit each class's blob margin
    /// ([`ModelSpec::blob_min_margin`](crate::ModelSpec), `segment::blobs`)
    /// together with a new offset for it, one class at a time (all but grass,
    /// the reference, and roof, whose blobs the drone must never lose). Off
    /// by default and in files without the field.
    #[serde(default)]
    pub fit_blob_margins: bool,
    /// Before the offsets' final fit, choose the shadow roof boost
    /// ([`ModelSpec::shadow_roof_boost`](crate::ModelSpec)): every
    /// (luminance, logit) pair of [`BOOST_LUMA_GRID`] x [`BOOST_LOGIT_GRID`]
    /// is tried with offsets fitted for it, and the pair whose fit scores
    /// best is kept if it gains [`BOOST_MIN_GAIN`] over none. Off by default
    /// and in files without the field.
    #[serde(default)]
    pub fit_shadow_roof_boost: bool,
}

/// Luminances below which a pixel may count as dark for the shadow roof
/// boost. The validation split's shadowed roof pixels have a median
/// luminance of 0.29 and sunlit roof 0.48 (the shipped weights' inputs,
/// 2026-12-18); the grid spans both sides of the shadowed median.
pub const BOOST_LUMA_GRID: [f32; 5] = [0.25, 0.30, 0.35, 0.40, 0.45];

/// Roof logits the shadow roof boost may add.
pub const BOOST_LOGIT_GRID: [f32; 8] = [0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0];

/// A boost is kept only if its fit's objective beats the fit without one by
/// this much (noise guard, as for the blob margins: two more parameters).
const BOOST_MIN_GAIN: f64 = 2e-4;

/// Blob margins searched: `0, 0.25, .., 4` logits.
const BLOB_MARGIN_GRID: [f32; 17] = [
    0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5, 2.75, 3.0, 3.25, 3.5, 3.75, 4.0,
];

/// How far (logits) the offset of a class may move while its blob margin is fitted.
const BLOB_BIAS_RANGE: f32 = 1.5;

/// A blob margin is kept only if it raises the validation mean IoU by at
/// least this much (noise guard: two parameters fitted on 79 images).
const BLOB_MIN_GAIN: f64 = 2e-4;

/// Resamples of the validation houses behind
/// [`CalibrateConfig::shadowed_roof_confidence`].
pub const BOOTSTRAP_RESAMPLES: usize = 400;

/// Seed of those resamples (a fit is a function of its inputs).
const BOOTSTRAP_SEED: u64 = 0x5ad0_3d20_0f18;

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
            shadowed_roof_confidence: 0.0,
            fit_blob_margins: false,
            fit_shadow_roof_boost: false,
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
    /// With [`CalibrateConfig::shadowed_roof_confidence`] set: the quantile
    /// of the shadowed-roof fraction over the resampled houses that the floor
    /// held, with the offsets (`None` otherwise).
    #[serde(default)]
    pub shadowed_roof_lower_quantile_after: Option<f64>,
    /// The houses (scene seeds) the validation images came from.
    #[serde(default)]
    pub houses: usize,
    /// The blob margins, by class index (empty unless
    /// [`CalibrateConfig::fit_blob_margins`]).
    #[serde(default)]
    pub blob_min_margin: Vec<f32>,
    /// Validation mean IoU with the offsets fitted alone, before the blob
    /// margins (and the offsets fitted with them) were added (`None` without them).
    #[serde(default)]
    pub mean_iou_without_blobs: Option<f64>,
    /// The shadow roof boost chosen (`None`: not fitted, or none gained).
    #[serde(default)]
    pub shadow_roof_boost: Option<crate::segment::ShadowRoofBoost>,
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
        if let Some(w) = self.mean_iou_without_blobs {
            s.push_str(&format!(" ({w:.4} before the blob margins)"));
        }
        if let Some(b) = self.shadow_roof_boost {
            s.push_str(&format!(
                ", roof +{:.2} below luminance {:.2}",
                b.logit, b.luma_below
            ));
        }
        if let Some(q) = self.shadowed_roof_lower_quantile_after {
            s.push_str(&format!(
                " (its lower quantile over resampled houses {q:.3})"
            ));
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
    /// The house (index into the distinct scene seeds) of each pixel.
    house: Vec<u16>,
    /// Each pixel's luminance ([`crate::segment::output_luma`]), for the
    /// shadow roof boost.
    luma: Vec<f32>,
    /// How the shadowed-roof fraction is estimated from the houses' counts.
    estimate: ShadowEstimate,
    /// Each image's size (`width * height` pixels each, in order).
    width: usize,
    /// See `width`.
    height: usize,
}

/// The shadowed-roof fraction from per-house counts: pooled, or a lower
/// quantile over bootstrap resamples of the houses.
#[derive(Debug, Clone, Default)]
struct ShadowEstimate {
    /// Per resample, how many times each house was drawn (empty: pooled).
    resamples: Vec<Vec<u32>>,
    /// The quantile taken (`1 - confidence`).
    quantile: f64,
}

impl ShadowEstimate {
    /// Pooled, or bootstrap over `houses` houses at `confidence`.
    fn new(houses: usize, confidence: f64) -> Self {
        use rand::{Rng, SeedableRng};
        if confidence <= 0.0 || houses == 0 {
            return Self::default();
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(BOOTSTRAP_SEED);
        let resamples = (0..BOOTSTRAP_RESAMPLES)
            .map(|_| {
                let mut w = vec![0u32; houses];
                for _ in 0..houses {
                    w[rng.random_range(0..houses)] += 1;
                }
                w
            })
            .collect();
        Self {
            resamples,
            quantile: 1.0 - confidence,
        }
    }

    /// The pooled fraction `sum ok / sum total` (`None` without shadowed roof).
    fn pooled(ok: &[i64], total: &[i64]) -> Option<f64> {
        let t: i64 = total.iter().sum();
        (t > 0).then(|| ok.iter().sum::<i64>() as f64 / t as f64)
    }

    /// What the floor is held to, from each house's shadowed roof pixels read
    /// as roof (`ok`) and in all (`total`).
    fn value(&self, ok: &[i64], total: &[i64]) -> Option<f64> {
        let pooled = Self::pooled(ok, total)?;
        if self.resamples.is_empty() {
            return Some(pooled);
        }
        let mut fractions: Vec<f64> = self
            .resamples
            .iter()
            .filter_map(|w| {
                let (mut o, mut t) = (0i64, 0i64);
                for ((&n, &a), &b) in w.iter().zip(ok).zip(total) {
                    o += i64::from(n) * a;
                    t += i64::from(n) * b;
                }
                // A resample without shadowed roof says nothing about it.
                (t > 0).then(|| o as f64 / t as f64)
            })
            .collect();
        if fractions.is_empty() {
            return Some(pooled);
        }
        fractions.sort_by(f64::total_cmp);
        let i = ((fractions.len() - 1) as f64 * self.quantile).floor() as usize;
        Some(fractions[i.min(fractions.len() - 1)])
    }
}

/// What a candidate set of offsets is worth (see the module docs).
fn objective(mean_iou: f64, shadowed_roof_as_roof: Option<f64>, floor: f64) -> f64 {
    let short = shadowed_roof_as_roof.map_or(0.0, |r| (floor - r).max(0.0));
    mean_iou - SHADOW_SHORTFALL_WEIGHT * short
}

impl Pixels {
    /// Adds the shadow roof boost to the logits, as inference does.
    fn boost(&mut self, b: crate::segment::ShadowRoofBoost) {
        let k = AerialClass::COUNT;
        let roof = AerialClass::Roof.index() as usize;
        for (row, &y) in self.logits.chunks_exact_mut(k).zip(&self.luma) {
            if y < b.luma_below {
                row[roof] += b.logit;
            }
        }
    }

    fn len(&self) -> usize {
        self.truth.len()
    }

    fn houses(&self) -> usize {
        self.house
            .iter()
            .map(|&h| h as usize + 1)
            .max()
            .unwrap_or(0)
    }

    /// Shadowed roof pixels per house.
    fn shadowed_roof_per_house(&self) -> Vec<i64> {
        let mut n = vec![0i64; self.houses()];
        for (&s, &h) in self.shadowed_roof.iter().zip(&self.house) {
            n[h as usize] += i64::from(s);
        }
        n
    }

    /// Per house, shadowed roof pixels whose biased arg-max is roof.
    fn shadowed_roof_ok_per_house(&self, bias: &[f32]) -> Vec<i64> {
        let k = AerialClass::COUNT;
        let roof = AerialClass::Roof.index() as usize;
        let mut n = vec![0i64; self.houses()];
        for ((row, &s), &h) in self
            .logits
            .chunks_exact(k)
            .zip(&self.shadowed_roof)
            .zip(&self.house)
        {
            if s && biased_argmax(row, bias) == roof {
                n[h as usize] += 1;
            }
        }
        n
    }

    /// Fraction of shadowed roof pixels whose biased arg-max is roof, pooled.
    fn shadowed_roof_as_roof(&self, bias: &[f32]) -> Option<f64> {
        ShadowEstimate::pooled(
            &self.shadowed_roof_ok_per_house(bias),
            &self.shadowed_roof_per_house(),
        )
    }

    /// That fraction as the floor sees it ([`ShadowEstimate`]).
    fn shadowed_roof_for_floor(&self, bias: &[f32]) -> Option<f64> {
        self.estimate.value(
            &self.shadowed_roof_ok_per_house(bias),
            &self.shadowed_roof_per_house(),
        )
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

impl Pixels {
    /// What inference labels with `bias` and blob `margins` (the arg-max,
    /// then `segment::blobs` image by image): the confusion, and per house
    /// the shadowed roof pixels read as roof.
    fn exact(&self, bias: &[f32], margins: &[f32]) -> (ConfusionMatrix, Vec<i64>) {
        let k = AerialClass::COUNT;
        let roof = AerialClass::Roof.index() as i64;
        let area = self.width * self.height;
        let mut m = ConfusionMatrix::default();
        let mut ok = vec![0i64; self.houses()];
        if area == 0 {
            return (m, ok);
        }
        let mut planar = vec![0.0f32; k * area];
        for start in (0..self.len()).step_by(area) {
            let rows = &self.logits[start * k..(start + area) * k];
            let mut idx: Vec<i64> = rows
                .chunks_exact(k)
                .map(|r| biased_argmax(r, bias) as i64)
                .collect();
            if margins.iter().any(|&t| t > 0.0) {
                for (i, r) in rows.chunks_exact(k).enumerate() {
                    for (c, &v) in r.iter().enumerate() {
                        planar[c * area + i] = v;
                    }
                }
                crate::segment::blobs::drop_weak_blobs(
                    &mut idx,
                    &planar,
                    k,
                    self.width,
                    self.height,
                    bias,
                    margins,
                );
            }
            for (i, &p) in idx.iter().enumerate() {
                let j = start + i;
                m.counts[self.truth[j] as usize][p as usize] += 1;
                if self.shadowed_roof[j] && p == roof {
                    ok[self.house[j] as usize] += 1;
                }
            }
        }
        (m, ok)
    }

    /// [`objective`] of what inference labels with `bias` and `margins`.
    fn exact_objective(&self, bias: &[f32], margins: &[f32], floor: f64) -> (f64, f64) {
        let (m, ok) = self.exact(bias, margins);
        let miou = m.mean_iou();
        let recall = self.estimate.value(&ok, &self.shadowed_roof_per_house());
        (objective(miou, recall, floor), miou)
    }
}

/// Fits the blob margins (and with each, its class's offset again), one class
/// at a time in class order, keeping a class's pair only when the exact
/// objective (inference's own labels, [`Pixels::exact`]) gains at least
/// [`BLOB_MIN_GAIN`]. Returns the margins and the validation mean IoU
/// without and with them.
fn fit_blob_margins(
    pixels: &Pixels,
    bias: &mut [f32],
    floor: f64,
    step: f32,
    max_bias: f32,
) -> (Vec<f32>, f64, f64) {
    let k = AerialClass::COUNT;
    let mut margins = vec![0.0f32; k];
    let (mut current, without) = pixels.exact_objective(bias, &margins, floor);
    let mut with = without;
    let skip = [
        AerialClass::Grass.index() as usize,
        AerialClass::Roof.index() as usize,
    ];
    for c in (0..k).filter(|c| !skip.contains(c)) {
        let Some((b, tau)) = best_blob_for(pixels, bias, c, floor, step, max_bias) else {
            continue;
        };
        if tau <= 0.0 {
            continue;
        }
        let mut trial_bias = bias.to_vec();
        trial_bias[c] = b;
        let mut trial_margins = margins.clone();
        trial_margins[c] = tau;
        let (score, miou) = pixels.exact_objective(&trial_bias, &trial_margins, floor);
        if score >= current + BLOB_MIN_GAIN {
            bias.copy_from_slice(&trial_bias);
            margins = trial_margins;
            current = score;
            with = miou;
        }
    }
    if margins.iter().all(|&t| t == 0.0) {
        margins.clear();
    }
    (margins, without, with)
}

/// The offset and blob margin of class `c` (the other classes as they are,
/// their blobs not dropped) with the best [`objective`]: for each offset on
/// the grid within [`BLOB_BIAS_RANGE`] of the current one, the blobs of `c`
/// are found and every margin of [`BLOB_MARGIN_GRID`] is scored exactly by
/// moving the pixels of the blobs it drops. `None` without pixels.
fn best_blob_for(
    pixels: &Pixels,
    bias: &[f32],
    c: usize,
    floor: f64,
    step: f32,
    max_bias: f32,
) -> Option<(f32, f32)> {
    let k = AerialClass::COUNT;
    let roof = AerialClass::Roof.index() as usize;
    let n = pixels.len();
    let area = pixels.width * pixels.height;
    if n == 0 || area == 0 || step.is_nan() || step <= 0.0 {
        return None;
    }
    // Best other biased class of each pixel, and `l_c - that logit`.
    let mut other = vec![0u8; n];
    let mut margin0 = vec![0.0f32; n];
    for (i, row) in pixels.logits.chunks_exact(k).enumerate() {
        let mut o = 0;
        let mut ov = f32::NEG_INFINITY;
        for (j, (&l, &b)) in row.iter().zip(bias).enumerate() {
            if j != c && l + b > ov {
                ov = l + b;
                o = j;
            }
        }
        other[i] = o as u8;
        margin0[i] = row[c] - ov;
    }
    let total = pixels.shadowed_roof_per_house();
    let houses = total.len();
    let steps = (BLOB_BIAS_RANGE / step).round() as i32;
    let mut best: Option<(f64, f32, f32)> = None;
    for d in -steps..=steps {
        let b = bias[c] + d as f32 * step;
        if b.abs() > max_bias + 1e-6 {
            continue;
        }
        // `c` wins where `l_c + b` beats the best other; ties to the lower index.
        let inside = |i: usize| {
            let m = margin0[i] + b;
            m > 0.0 || (m == 0.0 && c < other[i] as usize)
        };
        let mut m = ConfusionMatrix::default();
        let mut ok = vec![0i64; houses];
        for i in 0..n {
            let t = pixels.truth[i] as usize;
            if inside(i) {
                m.counts[t][c] += 1;
            } else {
                m.counts[t][other[i] as usize] += 1;
                if pixels.shadowed_roof[i] && other[i] as usize == roof {
                    ok[pixels.house[i] as usize] += 1;
                }
            }
        }
        // Blobs of every image, numbered across images; each one's largest
        // margin and its pixels.
        let mut blob_of = vec![u32::MAX; n];
        let mut max_margin: Vec<f32> = Vec::new();
        for start in (0..n).step_by(area) {
            let (comp, count) =
                crate::segment::blobs::components(pixels.width, pixels.height, |j| {
                    inside(start + j)
                });
            let first = max_margin.len() as u32;
            max_margin.extend(std::iter::repeat_n(f32::NEG_INFINITY, count));
            for (j, &q) in comp.iter().enumerate() {
                if q != u32::MAX {
                    let id = first + q;
                    blob_of[start + j] = id;
                    let slot = &mut max_margin[id as usize];
                    *slot = slot.max(margin0[start + j] + b);
                }
            }
        }
        // Pixels grouped by blob, blobs in order of their margin.
        let blobs = max_margin.len();
        let mut offsets = vec![0usize; blobs + 1];
        for &q in blob_of.iter().filter(|&&q| q != u32::MAX) {
            offsets[q as usize + 1] += 1;
        }
        for q in 0..blobs {
            offsets[q + 1] += offsets[q];
        }
        let mut fill = offsets.clone();
        let mut members = vec![0u32; offsets[blobs]];
        for (i, &q) in blob_of.iter().enumerate() {
            if q != u32::MAX {
                members[fill[q as usize]] = i as u32;
                fill[q as usize] += 1;
            }
        }
        let mut order: Vec<u32> = (0..blobs as u32).collect();
        order.sort_by(|&a, &z| max_margin[a as usize].total_cmp(&max_margin[z as usize]));
        let mut next = 0;
        for &tau in &BLOB_MARGIN_GRID {
            while next < order.len() && max_margin[order[next] as usize] < tau {
                let q = order[next] as usize;
                for &i in &members[offsets[q]..offsets[q + 1]] {
                    let i = i as usize;
                    let t = pixels.truth[i] as usize;
                    let o = other[i] as usize;
                    m.counts[t][c] -= 1;
                    m.counts[t][o] += 1;
                    if pixels.shadowed_roof[i] && o == roof {
                        ok[pixels.house[i] as usize] += 1;
                    }
                }
                next += 1;
            }
            let score = objective(m.mean_iou(), pixels.estimate.value(&ok, &total), floor);
            // Ties go to the least change: the offset nearest the current one,
            // then the smallest margin.
            let better = match best {
                None => true,
                Some((s0, b0, t0)) => {
                    score > s0 + 1e-12
                        || ((score - s0).abs() <= 1e-12
                            && ((b - bias[c]).abs() < (b0 - bias[c]).abs()
                                || ((b - bias[c]).abs() == (b0 - bias[c]).abs() && tau < t0)))
                }
            };
            if better {
                best = Some((score, b, tau));
            }
        }
    }
    best.map(|(_, b, t)| (b, t))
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
    if !(0.0..1.0).contains(&cfg.shadowed_roof_confidence) {
        return Err(PerceptionError::BadConfig(format!(
            "shadowed_roof_confidence {} must lie in [0, 1) (0: hold the pooled fraction \
             to the floor; 0.9: hold its 10 % quantile over resampled houses)",
            cfg.shadowed_roof_confidence
        )));
    }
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
    let mut pixels = collect_pixels(seg, &used)?;
    let houses = pixels.houses();
    pixels.estimate = ShadowEstimate::new(houses, cfg.shadowed_roof_confidence);
    let zero = vec![0.0f32; AerialClass::COUNT];
    let before = pixels.confusion(&zero).mean_iou();
    let shadow_before = pixels.shadowed_roof_as_roof(&zero);
    let floor = cfg.min_shadowed_roof_as_roof;
    let (boost, mut bias) = if cfg.fit_shadow_roof_boost {
        choose_boost(&mut pixels, cfg)
    } else {
        (None, fit_offsets(&pixels, cfg).0)
    };
    let mut margins = Vec::new();
    let mut mean_iou_without_blobs = None;
    let mut after = pixels.confusion(&bias).mean_iou();
    if cfg.fit_blob_margins {
        let (m, without, with) =
            fit_blob_margins(&pixels, &mut bias, floor, cfg.step, cfg.max_bias);
        mean_iou_without_blobs = Some(without);
        after = with;
        margins = m;
    }
    let (shadow_after, shadow_floor_after) = {
        let (_, ok) = pixels.exact(&bias, &margins);
        let total = pixels.shadowed_roof_per_house();
        (
            ShadowEstimate::pooled(&ok, &total),
            pixels.estimate.value(&ok, &total),
        )
    };
    Ok(CalibrationReport {
        mean_iou_before: before,
        mean_iou_after: after,
        images: used.len(),
        pixels: pixels.len(),
        shadowed_roof_as_roof_before: shadow_before,
        shadowed_roof_as_roof_after: shadow_after,
        shadowed_roof_lower_quantile_after: (!pixels.estimate.resamples.is_empty())
            .then_some(shadow_floor_after)
            .flatten(),
        houses,
        class_bias: bias,
        blob_min_margin: margins,
        mean_iou_without_blobs,
        shadow_roof_boost: boost,
    })
}

/// The shadow roof boost of [`BOOST_LUMA_GRID`] x [`BOOST_LOGIT_GRID`]
/// whose fitted offsets score best, if it beats none by [`BOOST_MIN_GAIN`],
/// and those offsets. `pixels` keep the boost chosen (none: as they came).
fn choose_boost(
    pixels: &mut Pixels,
    cfg: &CalibrateConfig,
) -> (Option<crate::segment::ShadowRoofBoost>, Vec<f32>) {
    let (plain, plain_score) = fit_offsets(pixels, cfg);
    let raw = pixels.logits.clone();
    let mut best = (plain_score + BOOST_MIN_GAIN, None, plain);
    for &luma_below in &BOOST_LUMA_GRID {
        for &logit in &BOOST_LOGIT_GRID {
            let b = crate::segment::ShadowRoofBoost { luma_below, logit };
            pixels.logits.copy_from_slice(&raw);
            pixels.boost(b);
            let (fit, score) = fit_offsets(pixels, cfg);
            if score > best.0 {
                best = (score, Some(b), fit);
            }
        }
    }
    pixels.logits = raw;
    if let Some(b) = best.1 {
        pixels.boost(b);
    }
    (best.1, best.2)
}

/// Coordinate ascent on the class offsets (grass, the reference, stays 0)
/// for the [`objective`] on `pixels`: the offsets and their score.
fn fit_offsets(pixels: &Pixels, cfg: &CalibrateConfig) -> (Vec<f32>, f64) {
    let k = AerialClass::COUNT;
    let reference = AerialClass::Grass.index() as usize;
    let floor = cfg.min_shadowed_roof_as_roof;
    let mut bias = vec![0.0f32; k];
    let n_steps = (cfg.max_bias / cfg.step).round() as i32;
    let grid: Vec<f32> = (-n_steps..=n_steps).map(|i| i as f32 * cfg.step).collect();
    let mut best_score = objective(
        pixels.confusion(&bias).mean_iou(),
        pixels.shadowed_roof_for_floor(&bias),
        floor,
    );
    for _ in 0..cfg.sweeps {
        let mut changed = false;
        for c in (0..k).filter(|&c| c != reference) {
            let (b, score) = best_offset_for(pixels, &bias, c, &grid, floor);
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
    (bias, best_score)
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
    // Per house, as the floor's estimate needs them.
    let houses = pixels.houses();
    let mut shadow_roof_base = vec![0i64; houses];
    let mut shadow_roof_delta = vec![vec![0i64; houses]; grid.len()];
    let shadow_total = pixels.shadowed_roof_per_house();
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
        let house = pixels.house[i_px] as usize;
        shadow_roof_base[house] += i64::from(shadowed_roof && other == roof);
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
                shadow_roof_delta[first][house] += i64::from(c == roof) - i64::from(other == roof);
            }
        }
    }
    let mut best = (bias[c], f64::NEG_INFINITY);
    let mut m = ConfusionMatrix { counts: base };
    let mut shadow_roof = shadow_roof_base;
    for ((g, moved), delta) in grid.iter().zip(&from).zip(&shadow_roof_delta) {
        for (n, d) in shadow_roof.iter_mut().zip(delta) {
            *n += d;
        }
        // Pixels whose threshold is this candidate join class c from here on.
        for (row, moved_row) in m.counts.iter_mut().zip(moved) {
            for p in 0..k {
                let n = moved_row[p];
                row[p] -= n;
                row[c] += n;
            }
        }
        let recall = pixels.estimate.value(&shadow_roof, &shadow_total);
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
    let mut house = Vec::with_capacity(used.len() * area);
    let mut luma = Vec::with_capacity(used.len() * area);
    let scale = spec.full_res_scale;
    // Houses numbered in order of first appearance.
    let mut seeds: Vec<u64> = Vec::new();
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
        for ((s, img), x) in chunk.iter().zip(out.chunks_exact(k * area)).zip(&inputs) {
            let y = crate::segment::output_luma(x, scale, h as usize, w as usize);
            if y.len() != area {
                return Err(PerceptionError::Network(format!(
                    "an input of {} values does not make a {w}x{h} image at scale {scale}",
                    x.len()
                )));
            }
            luma.extend_from_slice(&y);
            let h_index = match seeds.iter().position(|&x| x == s.info.seed) {
                Some(i) => i,
                None => {
                    seeds.push(s.info.seed);
                    seeds.len() - 1
                }
            };
            let h_index = u16::try_from(h_index).map_err(|_| {
                PerceptionError::BadConfig(format!(
                    "more than {} validation houses to calibrate on; use fewer",
                    u16::MAX
                ))
            })?;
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
                house.push(h_index);
            }
        }
    }
    Ok(Pixels {
        logits,
        truth,
        shadowed_roof,
        house,
        luma,
        estimate: ShadowEstimate::default(),
        width: w as usize,
        height: h as usize,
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
        let house = vec![0; truth.len()];
        let luma = vec![0.5; truth.len()];
        let width = truth.len();
        Pixels {
            logits,
            truth,
            shadowed_roof,
            house,
            luma,
            estimate: ShadowEstimate::default(),
            width,
            height: 1,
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
        let house = vec![0; truth.len()];
        let luma = vec![0.5; truth.len()];
        let width = truth.len();
        let p = Pixels {
            logits,
            truth,
            shadowed_roof,
            house,
            luma,
            estimate: ShadowEstimate::default(),
            width,
            height: 1,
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

    #[test]
    fn the_bootstrap_estimate_is_pooled_when_houses_agree_and_lower_when_they_do_not() {
        let pooled = ShadowEstimate::new(3, 0.0);
        assert_eq!(pooled.value(&[9, 18, 27], &[10, 20, 30]), Some(0.9));
        assert_eq!(pooled.value(&[0, 0], &[0, 0]), None);
        let boot = ShadowEstimate::new(3, 0.9);
        assert_eq!(boot.resamples.len(), BOOTSTRAP_RESAMPLES);
        // Every house at 0.9: every resample is 0.9.
        let same = boot.value(&[9, 18, 27], &[10, 20, 30]).unwrap();
        assert!((same - 0.9).abs() < 1e-12, "{same}");
        // One house far below the others: the quantile sits under the pooled value.
        let (ok, total) = ([100, 100, 2], [100, 100, 10]);
        let p = ShadowEstimate::pooled(&ok, &total).unwrap();
        let q = boot.value(&ok, &total).unwrap();
        assert!(q < p - 0.05, "quantile {q} pooled {p}");
        // Seeded: the same resamples every time.
        assert_eq!(ShadowEstimate::new(3, 0.9).value(&ok, &total), Some(q));
    }

    #[test]
    fn a_floor_held_with_confidence_covers_a_house_the_pooled_fraction_hides() {
        let roof = AerialClass::Roof.index();
        let other = AerialClass::Other.index();
        let grass = AerialClass::Grass.index();
        let k = AerialClass::COUNT;
        let mut logits = Vec::new();
        let mut truth = Vec::new();
        let mut shadowed_roof = Vec::new();
        let mut house = Vec::new();
        let mut push = |t: u8, roof_l: f32, other_l: f32, grass_l: f32, shadow: bool, h: u16| {
            let mut row = vec![0.0f32; k];
            row[roof as usize] = roof_l;
            row[other as usize] = other_l;
            row[grass as usize] = grass_l;
            logits.extend(row);
            truth.push(t);
            shadowed_roof.push(shadow);
            house.push(h);
        };
        // House 0: 90 shadowed roof pixels, all read as roof; 40 true "other"
        // pixels a little above roof; 100 grass pixels.
        for _ in 0..90 {
            push(roof, 1.0, 0.5, 0.0, true, 0);
        }
        for i in 0..40 {
            push(other, 1.0, 1.1 + 0.005 * i as f32, 0.0, false, 0);
        }
        for _ in 0..100 {
            push(grass, 0.0, 0.0, 1.0, false, 0);
        }
        // House 1: 10 shadowed roof pixels, 8 of them read as "other" (by 0.4).
        for _ in 0..2 {
            push(roof, 1.0, 0.5, 0.0, true, 1);
        }
        for _ in 0..8 {
            push(roof, 1.0, 1.4, 0.0, true, 1);
        }
        let luma = vec![0.5; truth.len()];
        let width = truth.len();
        let mut p = Pixels {
            logits,
            truth,
            shadowed_roof,
            house,
            luma,
            estimate: ShadowEstimate::default(),
            width,
            height: 1,
        };
        let zero = vec![0.0; k];
        let grid: Vec<f32> = (-16..=16).map(|i| i as f32 * 0.125).collect();
        // Pooled, 92 of 100 are roof: the floor of 0.9 is met and "other" stays.
        assert!((p.shadowed_roof_as_roof(&zero).unwrap() - 0.92).abs() < 1e-12);
        let (b_pooled, _) = best_offset_for(&p, &zero, other as usize, &grid, 0.9);
        assert_eq!(b_pooled, 0.0);
        // Resampled, a draw of house 1 twice reads 0.2: the floor pulls "other"
        // back until house 1's roof is roof too.
        p.estimate = ShadowEstimate::new(p.houses(), 0.9);
        let (b, score) = best_offset_for(&p, &zero, other as usize, &grid, 0.9);
        assert_eq!(b, -0.5);
        let mut bias = zero.clone();
        bias[other as usize] = b;
        assert_eq!(p.shadowed_roof_for_floor(&bias), Some(1.0));
        let exact = objective(p.confusion(&bias).mean_iou(), Some(1.0), 0.9);
        assert!((exact - score).abs() < 1e-12, "{exact} vs {score}");
    }

    #[test]
    fn blob_margins_drop_a_false_blob_without_a_sure_core_and_keep_a_real_one() {
        let veg = AerialClass::Vegetation.index();
        let grass = AerialClass::Grass.index();
        let k = AerialClass::COUNT;
        // One 12 x 4 image of lawn. A real bush at columns 1-3 of rows 1-2
        // (its core by 3, its outline by 0.3); a false one at columns 8-10
        // (vegetation ahead by 0.4 everywhere).
        let (w, h) = (12usize, 4usize);
        let mut logits = Vec::new();
        let mut truth = Vec::new();
        for v in 0..h {
            for u in 0..w {
                let mut row = vec![0.0f32; k];
                row[grass as usize] = 1.0;
                let real = (1..=3).contains(&u) && (1..=2).contains(&v);
                let fake = (8..=10).contains(&u) && (1..=2).contains(&v);
                if real {
                    row[veg as usize] = if u == 2 { 4.0 } else { 1.3 };
                } else if fake {
                    row[veg as usize] = 1.4;
                }
                logits.extend(row);
                truth.push(if real { veg } else { grass });
            }
        }
        let n = truth.len();
        let p = Pixels {
            logits,
            truth,
            shadowed_roof: vec![false; n],
            house: vec![0; n],
            luma: vec![0.5; n],
            estimate: ShadowEstimate::default(),
            width: w,
            height: h,
        };
        let zero = vec![0.0f32; k];
        let (m0, _) = p.exact(&zero, &[]);
        assert_eq!(m0.counts[grass as usize][veg as usize], 6, "the false bush");
        // An offset alone cannot part them: -0.35 would trim the real outline
        // (margin 0.3) before the false bush (0.4) goes.
        let (b, tau) = best_blob_for(&p, &zero, veg as usize, 0.0, 0.125, 4.0).unwrap();
        assert!(tau > 0.4 && tau <= 3.0, "margin {tau}");
        let mut bias = zero.clone();
        bias[veg as usize] = b;
        let mut margins = vec![0.0f32; k];
        margins[veg as usize] = tau;
        let (m, _) = p.exact(&bias, &margins);
        assert_eq!(m.counts[grass as usize][veg as usize], 0);
        assert_eq!(m.counts[veg as usize][veg as usize], 6);
        assert!(m.mean_iou() > m0.mean_iou());
        // The whole fit keeps it, and says what it gained.
        let mut fitted = zero.clone();
        let (got, without, with) = fit_blob_margins(&p, &mut fitted, 0.0, 0.125, 4.0);
        assert!(got[veg as usize] > 0.4, "{got:?}");
        assert!(with > without + BLOB_MIN_GAIN, "{without} -> {with}");
    }

    #[test]
    fn a_dark_roof_outline_gets_the_boost_where_a_global_roof_offset_would_eat_sunlit_walls() {
        let roof = AerialClass::Roof.index();
        let other = AerialClass::Other.index();
        let grass = AerialClass::Grass.index();
        let k = AerialClass::COUNT;
        let (mut logits, mut truth, mut shadowed_roof, mut luma) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut push = |t: u8, roof_l: f32, other_l: f32, grass_l: f32, dark: bool| {
            let mut row = vec![0.0f32; k];
            row[roof as usize] = roof_l;
            row[other as usize] = other_l;
            row[grass as usize] = grass_l;
            logits.extend(row);
            truth.push(t);
            shadowed_roof.push(t == roof && dark);
            luma.push(if dark { 0.2 } else { 0.6 });
        };
        // Sunlit: 100 roof pixels read as roof, 100 wall ("other") pixels
        // read as other by only 0.5. In shadow: 20 roof pixels read as other
        // by 0.8, 50 wall pixels read as other by 2. And 200 lawn pixels.
        for _ in 0..100 {
            push(roof, 3.0, 1.0, 0.0, false);
            push(other, 1.5, 2.0, 0.0, false);
        }
        for _ in 0..20 {
            push(roof, 1.2, 2.0, 0.0, true);
        }
        for _ in 0..50 {
            push(other, 1.0, 3.0, 0.0, true);
        }
        for _ in 0..200 {
            push(grass, 0.0, 0.0, 1.0, false);
        }
        let n = truth.len();
        let mut p = Pixels {
            logits,
            truth,
            shadowed_roof,
            house: vec![0; n],
            luma,
            estimate: ShadowEstimate::default(),
            width: n,
            height: 1,
        };
        let cfg = CalibrateConfig {
            min_shadowed_roof_as_roof: 0.9,
            fit_shadow_roof_boost: true,
            ..CalibrateConfig::default()
        };
        // Offsets alone meet the floor only by moving roof past "other" by
        // 0.8 everywhere, which takes the sunlit walls (margin 0.5) too.
        let (plain, plain_score) = fit_offsets(&p, &cfg);
        let plain_confusion = p.confusion(&plain);
        assert!(
            plain_confusion.counts[other as usize][roof as usize] >= 100,
            "{plain:?}"
        );
        // The boost lifts roof on the dark pixels only. With the offsets, roof
        // gains on "other" less than 0.5 in the sun (the sunlit walls) and,
        // in the dark, more than 0.8 (the dark roof) and less than 2 (the
        // dark walls).
        let (boost, bias) = choose_boost(&mut p, &cfg);
        let b = boost.unwrap();
        assert!(b.luma_below > 0.2 && b.luma_below <= 0.6, "{b:?}");
        let sunlit = bias[roof as usize] - bias[other as usize];
        assert!(sunlit < 0.5, "{b:?} {bias:?}");
        assert!(
            sunlit + b.logit > 0.8 && sunlit + b.logit < 2.0,
            "{b:?} {bias:?}"
        );
        assert_eq!(p.shadowed_roof_as_roof(&bias), Some(1.0));
        let c = p.confusion(&bias);
        assert_eq!(c.counts[other as usize][other as usize], 150, "{bias:?}");
        assert!(
            c.mean_iou() > plain_score,
            "{} vs {plain_score}",
            c.mean_iou()
        );
    }
}
