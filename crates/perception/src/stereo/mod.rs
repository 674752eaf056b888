//! Dense stereo: semi-global matching (SGM) on a rectified pair, and the
//! disparity turned into a point cloud.
//!
//! What it is: Hirschmüller's SGM (PAMI 2008) with a census matching cost.
//! Each pixel's 9x7 neighbourhood becomes a 63-bit census signature
//! ([`census`]); the cost of disparity `d` at left pixel `x` is the Hamming
//! distance to the signature of right pixel `x - d`. Costs are aggregated
//! along 8 (or 4) straight paths with the penalties `P1` for a disparity step
//! of one and `P2` for a larger one, `P2` shrunk where the image has an edge
//! ([`sgm`]). The disparity is the winner of the summed costs, refined to a
//! subpixel by a parabola through its neighbours, and kept only if it is
//! unique enough, agrees with the right image's own winner (the left-right
//! check) and lies in a connected patch of similar disparities that is not a
//! small speckle ([`speckle`]). Pixels that fail any test are invalid.
//!
//! Why: the front-door stage hovers at 2 m and maps the house around it from
//! the front stereo camera, several times a second on one core, beside
//! everything else. No maintained Rust crate does SGM; OpenCV's StereoSGBM is
//! the yardstick (`bench/stereo/`, `docs/stereo.md`).
//!
//! The aggregation, the census and the cost volume run inside
//! [`pulp::Arch`]-style runtime dispatch: the same source is compiled once
//! for the CPU's AVX2 and once for the baseline, and the AVX2 version is
//! picked at run time where the CPU has it; the aggregation's `u8` kernel is
//! written in AVX2 intrinsics, with a portable kernel beside it. All
//! arithmetic is integer, so every build gives the same disparities bit for
//! bit (tests hold them to it). A [`StereoMatcher`] keeps its buffers from
//! one pair to the next.
//!
//! Conventions: disparities follow Middlebury's, `x_right = x_left - d`, for
//! the rectified pair of [`doorstep_core::StereoFrame`] (the right camera sits
//! `+baseline` along the left camera's x axis); invalid pixels are NaN in
//! memory and `+inf` in a PFM file ([`pfm`]).
//!
//! ```
//! use doorstep_perception::stereo::{match_stereo, SgmConfig};
//! use image::{GrayImage, Luma};
//!
//! // A random texture, and the same texture shifted 5 px to the left.
//! let texture = |x: u32, y: u32| ((x * 7919 + y * 104729) % 251) as u8;
//! let left = GrayImage::from_fn(96, 48, |x, y| Luma([texture(x, y)]));
//! let right = GrayImage::from_fn(96, 48, |x, y| Luma([texture(x + 5, y)]));
//! let config = SgmConfig { num_disparities: 16, ..SgmConfig::default() };
//! let disparity = match_stereo(&left, &right, &config).unwrap();
//! let d = disparity.get(60, 24).unwrap();
//! assert!((d - 5.0).abs() < 0.5);
//! ```

pub mod census;
pub mod cloud;
pub mod colour;
pub mod metrics;
pub mod pfm;
pub mod sgm;
#[cfg(target_arch = "x86_64")]
mod sgm_avx2;
pub mod speckle;

pub use cloud::{StereoCloud, disparity_to_points_cam, disparity_to_points_world};
pub use metrics::{DisparityScore, score_disparity};

use image::{GrayImage, RgbImage};
use std::path::PathBuf;

/// Disparities searched by default: 0..=63 px.
pub const DEFAULT_NUM_DISPARITIES: usize = 64;
/// Disparities are searched in whole vectors of this many (u16 lanes of AVX2).
pub const DISPARITY_LANES: usize = 16;
/// The most disparities searched: keeps the summed costs of 8 paths in u16.
pub const MAX_NUM_DISPARITIES: usize = 256;
/// The largest `P2`: 8 paths of `P2` plus the highest census cost fit in u16.
pub const MAX_P2: u16 = 8000;

/// Why stereo matching (or reading its files) failed.
#[derive(Debug, thiserror::Error)]
pub enum StereoError {
    /// The two views differ in size, or are too small to match.
    #[error(
        "the stereo views are {left_width}x{left_height} and {right_width}x{right_height}: \
         they must be the same size and at least {min}x{min} pixels (a rectified pair)"
    )]
    BadPair {
        /// Left width (pixels).
        left_width: u32,
        /// Left height (pixels).
        left_height: u32,
        /// Right width (pixels).
        right_width: u32,
        /// Right height (pixels).
        right_height: u32,
        /// The smallest side accepted.
        min: u32,
    },
    /// The matcher's configuration is unusable.
    #[error("stereo configuration: {0}")]
    BadConfig(String),
    /// A file could not be read or written.
    #[error("cannot access {path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS's reason.
        error: std::io::Error,
    },
    /// A PFM file is malformed.
    #[error("{path} is not a grayscale PFM file: {message}")]
    BadPfm {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        message: String,
    },
    /// Two disparity maps that must match in size do not.
    #[error(
        "the disparity is {got_width}x{got_height} but the truth is {want_width}x{want_height}"
    )]
    SizeMismatch {
        /// Width of the estimate.
        got_width: usize,
        /// Height of the estimate.
        got_height: usize,
        /// Width of the truth.
        want_width: usize,
        /// Height of the truth.
        want_height: usize,
    },
}

/// How many aggregation paths SGM sums.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum AggregationPaths {
    /// Left, right, up and down.
    Four,
    /// Those and the four diagonals (Hirschmüller's recommendation).
    Eight,
}

/// The matcher's parameters. `Default` is what the front-door stage and the
/// Middlebury test run (tuned on the Middlebury pair, `docs/stereo.md`).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SgmConfig {
    /// Disparities searched, `0..num_disparities`; a multiple of
    /// [`DISPARITY_LANES`], at most [`MAX_NUM_DISPARITIES`].
    pub num_disparities: usize,
    /// Penalty for a disparity change of one pixel between neighbours
    /// (in census bits).
    pub p1: u16,
    /// Penalty for a larger change, before the edge adaptation.
    pub p2: u16,
    /// Intensity step (grey levels) at which `P2` is halved: across an edge
    /// of `g` levels the penalty is `max(P1 + 1, P2 * s / (s + g))`. `0`
    /// keeps `P2` fixed.
    pub p2_edge_step: u16,
    /// Aggregation paths.
    pub paths: AggregationPaths,
    /// A winner must beat every disparity more than one away by this
    /// percentage of its cost (OpenCV's `uniquenessRatio`); `0` turns it off.
    pub uniqueness_percent: u8,
    /// The left-right check: the right image's winner may differ by at most
    /// this many pixels; `None` turns the check off.
    pub lr_max_diff: Option<u16>,
    /// Connected patches of fewer pixels than this are speckles and are
    /// invalidated (OpenCV's `speckleWindowSize`); `0` turns it off.
    pub speckle_window: usize,
    /// Neighbours within this many pixels of disparity belong to one patch.
    pub speckle_range_px: f32,
    /// Refine winners by a parabola through the neighbouring costs.
    pub subpixel: bool,
}

impl Default for SgmConfig {
    fn default() -> Self {
        Self {
            num_disparities: DEFAULT_NUM_DISPARITIES,
            p1: 7,
            p2: 100,
            p2_edge_step: 24,
            paths: AggregationPaths::Eight,
            uniqueness_percent: 5,
            lr_max_diff: Some(1),
            speckle_window: 100,
            speckle_range_px: 2.0,
            subpixel: true,
        }
    }
}

impl SgmConfig {
    /// Checks the ranges documented on each field.
    pub fn validate(&self) -> Result<(), StereoError> {
        let n = self.num_disparities;
        if n == 0 || !n.is_multiple_of(DISPARITY_LANES) || n > MAX_NUM_DISPARITIES {
            return Err(StereoError::BadConfig(format!(
                "num_disparities is {n}: it must be a multiple of {DISPARITY_LANES} \
                 between {DISPARITY_LANES} and {MAX_NUM_DISPARITIES}"
            )));
        }
        if self.p1 == 0 || self.p2 <= self.p1 || self.p2 > MAX_P2 {
            return Err(StereoError::BadConfig(format!(
                "P1 = {} and P2 = {}: they need 0 < P1 < P2 <= {MAX_P2}",
                self.p1, self.p2
            )));
        }
        if self.uniqueness_percent >= 100 {
            return Err(StereoError::BadConfig(format!(
                "uniqueness_percent is {}: it must be below 100",
                self.uniqueness_percent
            )));
        }
        if !(self.speckle_range_px.is_finite() && self.speckle_range_px >= 0.0) {
            return Err(StereoError::BadConfig(format!(
                "speckle_range_px is {}: it must be a finite number >= 0",
                self.speckle_range_px
            )));
        }
        Ok(())
    }
}

/// A dense disparity map of the left view (pixels, `x_right = x_left - d`),
/// row-major; NaN where no disparity was found.
#[derive(Debug, Clone, PartialEq)]
pub struct DisparityMap {
    /// Width (pixels).
    pub width: usize,
    /// Height (pixels).
    pub height: usize,
    /// `height * width` disparities, NaN for invalid.
    pub data: Vec<f32>,
}

impl DisparityMap {
    /// A map of invalid pixels.
    pub fn invalid(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            data: vec![f32::NAN; width * height],
        }
    }

    /// The disparity at `(x, y)`; `None` outside the map or where invalid.
    pub fn get(&self, x: usize, y: usize) -> Option<f32> {
        if x >= self.width {
            return None;
        }
        let d = *self.data.get(y * self.width + x)?;
        d.is_finite().then_some(d)
    }

    /// Pixels with a disparity.
    pub fn valid_count(&self) -> usize {
        self.data.iter().filter(|d| d.is_finite()).count()
    }

    /// The largest valid disparity (0 if none).
    pub fn max_valid(&self) -> f32 {
        self.data
            .iter()
            .filter(|d| d.is_finite())
            .fold(0.0f32, |a, &b| a.max(b))
    }
}

/// The smallest side of a view the matcher accepts (the census window).
pub const MIN_VIEW_SIDE: u32 = 9;

/// Luma (ITU-R BT.601, integer) of an RGB image.
pub fn to_gray(img: &RgbImage) -> GrayImage {
    let luma = img
        .as_raw()
        .chunks_exact(3)
        .map(|p| {
            let [r, g, b] = [p[0], p[1], p[2]].map(u32::from);
            ((299 * r + 587 * g + 114 * b + 500) / 1000).min(255) as u8
        })
        .collect();
    // The buffer holds exactly width * height pixels, so this never fails.
    GrayImage::from_raw(img.width(), img.height(), luma)
        .unwrap_or_else(|| GrayImage::new(img.width(), img.height()))
}

/// The disparity of the left view of a rectified grey pair; see the module
/// documentation. Runs on the calling thread. Allocates its buffers anew on
/// every call: a [`StereoMatcher`] keeps them from one pair to the next.
pub fn match_stereo(
    left: &GrayImage,
    right: &GrayImage,
    config: &SgmConfig,
) -> Result<DisparityMap, StereoError> {
    StereoMatcher::new(config.clone())?.match_pair(left, right)
}

/// The matcher with its buffers (the census signatures, the cost volume and
/// the first aggregation pass's sums, about `3 w h n` bytes for `n`
/// disparities), kept from one pair to the next so that matching a stream
/// of frames of one size allocates nothing after the first: a fresh 50 MB
/// buffer costs a page fault every 4 kB.
#[derive(Debug, Clone)]
pub struct StereoMatcher {
    config: SgmConfig,
    census_left: Vec<u64>,
    census_right: Vec<u64>,
    cost: Vec<u8>,
    partial: Vec<u16>,
}

impl StereoMatcher {
    /// A matcher for `config` (validated here).
    pub fn new(config: SgmConfig) -> Result<Self, StereoError> {
        config.validate()?;
        Ok(Self {
            config,
            census_left: Vec::new(),
            census_right: Vec::new(),
            cost: Vec::new(),
            partial: Vec::new(),
        })
    }

    /// The configuration it matches with.
    pub fn config(&self) -> &SgmConfig {
        &self.config
    }

    /// [`match_stereo`] with this matcher's buffers.
    pub fn match_pair(
        &mut self,
        left: &GrayImage,
        right: &GrayImage,
    ) -> Result<DisparityMap, StereoError> {
        let config = &self.config;
        let (w, h) = left.dimensions();
        if left.dimensions() != right.dimensions() || w < MIN_VIEW_SIDE || h < MIN_VIEW_SIDE {
            return Err(StereoError::BadPair {
                left_width: w,
                left_height: h,
                right_width: right.width(),
                right_height: right.height(),
                min: MIN_VIEW_SIDE,
            });
        }
        let (w, h) = (w as usize, h as usize);
        census::census_9x7_into(left.as_raw(), w, h, &mut self.census_left);
        census::census_9x7_into(right.as_raw(), w, h, &mut self.census_right);
        let (cl, cr) = (&self.census_left, &self.census_right);
        census::cost_volume_into(cl, cr, w, h, config.num_disparities, &mut self.cost);
        let mut disparity =
            sgm::aggregate_and_select(&self.cost, left.as_raw(), w, h, config, &mut self.partial);
        if config.speckle_window > 0 {
            speckle::filter_speckles(
                &mut disparity,
                config.speckle_window,
                config.speckle_range_px,
            );
        }
        Ok(disparity)
    }
}

/// [`match_stereo`] on an RGB pair (matched on its luma).
pub fn match_stereo_rgb(
    left: &RgbImage,
    right: &RgbImage,
    config: &SgmConfig,
) -> Result<DisparityMap, StereoError> {
    match_stereo(&to_gray(left), &to_gray(right), config)
}

#[cfg(test)]
mod tests;
