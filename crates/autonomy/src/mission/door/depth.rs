//! The front camera's depth for the door stage and the land check: stereo
//! matching of the pair, or the simulator's truth for ablations.

use doorstep_core::StereoFrame;
use doorstep_core::{DepthImage, Intrinsics, Transform, Vec3};
use doorstep_perception::door::{DisparityDepth, PixelDepth};
use doorstep_perception::stereo::{SgmConfig, StereoMatcher, to_gray};

/// Depth of the front camera's left view: stereo matching, or the
/// simulator's truth for ablations (plugged in from outside; reports name it).
pub trait FrontDepth {
    /// Depth along the optical axis per pixel of the left view (m;
    /// `f32::INFINITY` or 0 where unknown).
    fn depth(&mut self, frame: &StereoFrame) -> Result<DepthImage, String>;

    /// A short name for reports (`stereo`, `oracle`).
    fn name(&self) -> &str;
}

/// Depth from semi-global matching of the pair (`doorstep_perception::stereo`),
/// with one matcher whose buffers serve every frame of the flight.
#[derive(Debug, Clone)]
pub struct StereoDepth {
    matcher: StereoMatcher,
}

impl StereoDepth {
    /// A matcher with `config`; the message says what is wrong with it.
    pub fn new(config: &SgmConfig) -> Result<Self, String> {
        let matcher = StereoMatcher::new(config.clone()).map_err(|e| e.to_string())?;
        Ok(Self { matcher })
    }
}

impl FrontDepth for StereoDepth {
    fn depth(&mut self, frame: &StereoFrame) -> Result<DepthImage, String> {
        let disparity = self
            .matcher
            .match_pair(&to_gray(&frame.left), &to_gray(&frame.right))
            .map_err(|e| e.to_string())?;
        let as_depth = DisparityDepth {
            disparity: &disparity,
            fx_baseline: frame.intrinsics.fx * frame.baseline_m,
        };
        let (w, h) = (disparity.width, disparity.height);
        let data = (0..h)
            .flat_map(|v| (0..w).map(move |u| (u, v)))
            .map(|(u, v)| as_depth.depth_m(u, v).unwrap_or(f32::INFINITY))
            .collect();
        Ok(DepthImage {
            width: w,
            height: h,
            data,
        })
    }

    fn name(&self) -> &str {
        "stereo"
    }
}

/// Every `stride`-th pixel of `depth` (both axes) with a finite, positive
/// depth, back-projected through `k` and carried into the world by
/// `t_world_cam`: the cloud the voxel map and the land check read.
pub(crate) fn world_points<'a>(
    depth: &'a DepthImage,
    k: &'a Intrinsics,
    t_world_cam: &'a Transform,
    stride: usize,
) -> impl Iterator<Item = Vec3> + 'a {
    let stride = stride.max(1);
    (0..depth.height).step_by(stride).flat_map(move |v| {
        (0..depth.width).step_by(stride).filter_map(move |u| {
            let z = depth.get(u, v)?;
            (z.is_finite() && z > 0.0).then(|| {
                t_world_cam.transform_point(k.back_project(u as f32 + 0.5, v as f32 + 0.5, z))
            })
        })
    })
}
