//! The on-disk layout of an aerial segmentation dataset.
//!
//! A dataset is a directory with a `manifest.json` ([`DatasetManifest`]) and, for
//! every sample, an RGB PNG and a label PNG (8-bit grey, each value an
//! [`AerialClass`](crate::AerialClass) index), optionally a shadow mask PNG (255 where
//! the surface is out of direct sunlight). The simulator writes it; the perception
//! crate reads it without knowing where it came from, so a real, hand-labelled data
//! set in the same layout trains and evaluates the same way.

use serde::{Deserialize, Serialize};
use std::ops::RangeInclusive;

/// File name of the manifest inside a dataset directory.
pub const MANIFEST_FILE: &str = "manifest.json";

/// Format tag written into every manifest.
pub const DATASET_FORMAT: &str = "doorstep-aerial-v1";

/// Which part of the data a sample belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Split {
    /// Used to fit the weights.
    Train,
    /// Used to pick the best checkpoint.
    Val,
    /// Held out; only for the final evaluation.
    Test,
}

impl Split {
    /// Lower-case name (`train`, `val`, `test`).
    pub fn name(self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::Val => "val",
            Split::Test => "test",
        }
    }
}

/// An inclusive range of scene seeds, `first..=last`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SeedRange {
    /// First seed (inclusive).
    pub first: u64,
    /// Last seed (inclusive).
    pub last: u64,
}

impl SeedRange {
    /// The range as a `RangeInclusive`.
    pub fn range(&self) -> RangeInclusive<u64> {
        self.first..=self.last
    }

    /// Whether two ranges share a seed.
    pub fn overlaps(&self, other: &SeedRange) -> bool {
        self.first <= other.last && other.first <= self.last
    }

    /// Number of seeds (0 if `last < first`).
    pub fn len(&self) -> u64 {
        if self.last < self.first {
            0
        } else {
            self.last - self.first + 1
        }
    }

    /// Whether the range holds no seed.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// The seed ranges of the three splits (disjoint from each other).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct SplitSeeds {
    /// Training scenes.
    pub train: SeedRange,
    /// Validation scenes.
    pub val: SeedRange,
    /// Held-out test scenes.
    pub test: SeedRange,
}

impl SplitSeeds {
    /// The range of one split.
    pub fn get(&self, split: Split) -> SeedRange {
        match split {
            Split::Train => self.train,
            Split::Val => self.val,
            Split::Test => self.test,
        }
    }

    /// Whether the three ranges are pairwise disjoint.
    pub fn are_disjoint(&self) -> bool {
        !self.train.overlaps(&self.val)
            && !self.train.overlaps(&self.test)
            && !self.val.overlaps(&self.test)
    }
}

/// One image of the dataset and how it was taken.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampleInfo {
    /// RGB image, relative to the dataset directory.
    pub image: String,
    /// Label-index image (8-bit grey), relative to the dataset directory.
    pub label: String,
    /// Optional shadow mask (8-bit grey, 255 = in shadow), relative to the dataset directory.
    #[serde(default)]
    pub shadow: Option<String>,
    /// Optional full-resolution render (RGB, `render_scale` times the image's
    /// side) the stored image was shrunk from, relative to the dataset
    /// directory: the camera's own frame, for networks that read it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image_full: Option<String>,
    /// Optional label-index image at the full-resolution render's size (the
    /// camera frame's own labels, before the majority shrink to `label`),
    /// relative to the dataset directory.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub label_full: Option<String>,
    /// The split it belongs to.
    pub split: Split,
    /// Scene seed it was rendered from.
    pub seed: u64,
    /// Camera height above the ground (m).
    pub height_m: f32,
    /// Horizontal field of view (deg).
    pub hfov_deg: f32,
    /// Camera yaw (rad).
    #[serde(default)]
    pub yaw_rad: f32,
    /// Sun elevation (rad).
    #[serde(default)]
    pub sun_elevation_rad: f32,
}

/// The dataset's `manifest.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatasetManifest {
    /// Always [`DATASET_FORMAT`].
    pub format: String,
    /// Class names in label-index order.
    pub classes: Vec<String>,
    /// Image width (pixels); every sample has this size.
    pub width: u32,
    /// Image height (pixels).
    pub height: u32,
    /// The scene seeds of each split.
    pub seeds: SplitSeeds,
    /// Free-form note on how the data was made (command line, generator version).
    #[serde(default)]
    pub generator: String,
    /// The samples.
    pub samples: Vec<SampleInfo>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_ranges_overlap_only_when_they_share_a_seed() {
        let a = SeedRange { first: 1, last: 20 };
        let b = SeedRange {
            first: 21,
            last: 30,
        };
        let c = SeedRange {
            first: 20,
            last: 25,
        };
        assert!(!a.overlaps(&b));
        assert!(a.overlaps(&c) && c.overlaps(&b));
        assert_eq!(a.len(), 20);
        let s = SplitSeeds {
            train: a,
            val: b,
            test: SeedRange {
                first: 31,
                last: 31,
            },
        };
        assert!(s.are_disjoint());
        assert!(!SplitSeeds { test: c, ..s }.are_disjoint());
    }
}
