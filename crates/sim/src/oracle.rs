//! Oracle segmentation: the true labels of a capture, optionally corrupted the
//! way real aerial segmenters fail.
//!
//! This lives in the simulator because it reads ground truth. The binary plugs
//! it into the autonomy through the same `Segmenter` trait as the learned
//! network, and every report names it (`oracle` or `oracle-noisy`).
//!
//! The confusion model reproduces the paper's error modes (Sec. VI-D), in
//! blobs rather than salt-and-pepper, because that is how segmenters fail:
//! * shadowed roof read as paved area (dark roof pixels inside a blob),
//! * tree read as grass and grass read as tree,
//! * random flips to a random class at a rate.

pub mod doors;

use crate::flight::GroundTruthFrames;
use doorstep_core::rng::{derive_seed, splitmix64};
use doorstep_core::{AerialClass, CameraFrame, LabelMap};
use serde::{Deserialize, Serialize};

/// Size of the error blobs (pixels).
const BLOB_SCALE_PX: f32 = 24.0;
/// Luma below which a roof pixel counts as shadowed (0..255).
const SHADOW_LUMA: f32 = 70.0;

/// How the oracle corrupts the truth. All rates are fractions of the eligible
/// pixels, in 0..1; `Default` is no corruption.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ConfusionModel {
    /// Share of shadowed roof pixels read as paved.
    pub shadow_roof_to_paved: f32,
    /// Share of tree pixels read as grass, and of grass pixels read as tree.
    pub tree_grass_swap: f32,
    /// Share of all pixels flipped to another class.
    pub random_flip: f32,
}

impl ConfusionModel {
    /// The paper's failure modes at plausible strengths.
    pub fn paper_like() -> Self {
        Self {
            shadow_roof_to_paved: 0.3,
            tree_grass_swap: 0.15,
            random_flip: 0.02,
        }
    }

    /// Whether it changes anything.
    pub fn is_identity(&self) -> bool {
        self.shadow_roof_to_paved <= 0.0 && self.tree_grass_swap <= 0.0 && self.random_flip <= 0.0
    }
}

/// Why the oracle could not answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum OracleError {
    /// The frame is not one the simulator rendered recently.
    #[error("no ground truth kept for capture {0}: the oracle only labels recent simulator frames")]
    UnknownFrame(u64),
}

/// The ground-truth segmenter.
#[derive(Debug, Clone)]
pub struct OracleSegmenter {
    truth: GroundTruthFrames,
    confusion: ConfusionModel,
    seed: u64,
}

impl OracleSegmenter {
    /// An oracle over the drone's captures, corrupted by `confusion`.
    pub fn new(truth: GroundTruthFrames, confusion: ConfusionModel, seed: u64) -> Self {
        Self {
            truth,
            confusion,
            seed,
        }
    }

    /// The name reports use.
    pub fn name(&self) -> &'static str {
        if self.confusion.is_identity() {
            "oracle"
        } else {
            "oracle-noisy"
        }
    }

    /// The (possibly corrupted) true labels of `frame`.
    pub fn segment(&self, frame: &CameraFrame) -> Result<LabelMap, OracleError> {
        let truth = self
            .truth
            .labels(frame.id)
            .ok_or(OracleError::UnknownFrame(frame.id))?;
        if self.confusion.is_identity() {
            return Ok(truth);
        }
        Ok(corrupt(
            &truth,
            frame,
            &self.confusion,
            derive_seed(self.seed, "oracle") ^ frame.id,
        ))
    }
}

/// Applies the confusion model to `truth` seen in `frame`.
pub fn corrupt(truth: &LabelMap, frame: &CameraFrame, m: &ConfusionModel, seed: u64) -> LabelMap {
    let (w, h) = (truth.width(), truth.height());
    let mut out = truth.clone();
    for v in 0..h {
        for u in 0..w {
            let Some(c) = truth.get(u, v) else { continue };
            let (x, y) = (u as f32, v as f32);
            let new = match c {
                AerialClass::Roof if m.shadow_roof_to_paved > 0.0 => {
                    let luma = frame
                        .image
                        .get_pixel_checked(u as u32, v as u32)
                        .map(|p| 0.299 * p[0] as f32 + 0.587 * p[1] as f32 + 0.114 * p[2] as f32)
                        .unwrap_or(255.0);
                    (luma < SHADOW_LUMA && blob(seed ^ 1, x, y) < m.shadow_roof_to_paved)
                        .then_some(AerialClass::Paved)
                }
                AerialClass::Tree if blob(seed ^ 2, x, y) < m.tree_grass_swap => {
                    Some(AerialClass::Grass)
                }
                AerialClass::Grass if blob(seed ^ 3, x, y) < m.tree_grass_swap * 0.3 => {
                    Some(AerialClass::Tree)
                }
                _ => None,
            };
            let new = new.or_else(|| {
                (blob(seed ^ 4, x, y) < m.random_flip).then(|| {
                    let k = (splitmix64(seed ^ ((u as u64) << 20) ^ v as u64) % 7) as u8 + 1;
                    AerialClass::from_index((c.index() + k) % AerialClass::COUNT as u8).unwrap_or(c)
                })
            });
            if let Some(n) = new {
                out.set(u, v, n);
            }
        }
    }
    out
}

/// Smooth value noise in [0, 1) at the blob scale, roughly uniform, so that
/// `blob < p` selects about a share `p` of the pixels in connected blobs.
fn blob(seed: u64, x: f32, y: f32) -> f32 {
    let (gx, gy) = (x / BLOB_SCALE_PX, y / BLOB_SCALE_PX);
    let (x0, y0) = (gx.floor(), gy.floor());
    let (fx, fy) = (gx - x0, gy - y0);
    let corner = |i: f32, j: f32| {
        let k = splitmix64(seed ^ ((i as i64 as u64) << 32) ^ (j as i64 as u64 & 0xffff_ffff));
        (k >> 40) as f32 / (1u64 << 24) as f32
    };
    let s = |t: f32| t * t * (3.0 - 2.0 * t);
    let (sx, sy) = (s(fx), s(fy));
    let a = corner(x0, y0) * (1.0 - sx) + corner(x0 + 1.0, y0) * sx;
    let b = corner(x0, y0 + 1.0) * (1.0 - sx) + corner(x0 + 1.0, y0 + 1.0) * sx;
    let n = a * (1.0 - sy) + b * sy;
    // Bilinear blending of uniforms concentrates them around 0.5; stretch the
    // tails back so rates stay close to their nominal values.
    (0.5 + (n - 0.5) * 1.8).clamp(0.0, 0.999_999)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blob_noise_is_deterministic_and_selects_about_the_rate() {
        let n = 256;
        let mut below = 0;
        for v in 0..n {
            for u in 0..n {
                let a = blob(9, u as f32, v as f32);
                assert_eq!(a, blob(9, u as f32, v as f32));
                if a < 0.2 {
                    below += 1;
                }
            }
        }
        let share = below as f32 / (n * n) as f32;
        assert!((0.08..0.32).contains(&share), "share {share}");
    }
}
