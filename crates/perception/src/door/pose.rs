//! A door's 3D point and outward normal from its box in the left image and
//! the stereo depth in and around it.
//!
//! The paper maps the box centre into the point cloud and takes PCL's normal
//! there. One depth sample and a local normal are at the mercy of a single
//! bad match; here the whole region votes. The points are those inside the
//! box and in a band left, right and above it ([`DoorPoseConfig::band_fraction`]
//! of the box's size): the wall the door is set in, which has texture where
//! a painted door may have none. Not below: a door stands on the ground, and
//! the ground's plane must not win. A robust plane is fitted to them
//! ([`super::plane::fit_plane_ransac`]) in the camera frame, its normal turned
//! toward the camera (outward, the side the drone is on), and the ray through
//! the box's centre is intersected with it: the door's point. A recessed door
//! comes out on the wall's plane, a few centimetres in front of its leaf,
//! which is where a package dropped 1 m out should be measured from anyway.
//!
//! A door's normal is horizontal. A fitted normal more than
//! [`DoorPoseConfig::max_tilt_deg`] from horizontal in the world is not a wall
//! and the detection is refused ([`DoorError::NotVertical`]), as is a ray
//! that meets the plane at a grazing angle.

use super::ImageBox;
use super::error::DoorError;
use super::plane::{PlaneFit, RansacConfig, fit_plane_ransac};
use crate::stereo::DisparityMap;
use doorstep_core::{DepthImage, Intrinsics, Transform};
use glam::Vec3;
use serde::{Deserialize, Serialize};

/// Depth along the optical axis at a pixel of the left image.
pub trait PixelDepth {
    /// Image width and height (px).
    fn size(&self) -> (usize, usize);
    /// Depth of pixel `(u, v)` (m), `None` where unknown.
    fn depth_m(&self, u: usize, v: usize) -> Option<f32>;
}

impl PixelDepth for DepthImage {
    fn size(&self) -> (usize, usize) {
        (self.width, self.height)
    }

    fn depth_m(&self, u: usize, v: usize) -> Option<f32> {
        self.get(u, v).filter(|d| d.is_finite() && *d > 0.0)
    }
}

/// A disparity map read as depth, `z = f_x B / d`.
#[derive(Debug, Clone, Copy)]
pub struct DisparityDepth<'a> {
    /// The left image's disparities.
    pub disparity: &'a DisparityMap,
    /// Focal length times baseline (px m).
    pub fx_baseline: f32,
}

impl PixelDepth for DisparityDepth<'_> {
    fn size(&self) -> (usize, usize) {
        (self.disparity.width, self.disparity.height)
    }

    fn depth_m(&self, u: usize, v: usize) -> Option<f32> {
        let d = self.disparity.get(u, v)?;
        (d >= crate::stereo::cloud::MIN_DISPARITY_PX).then(|| self.fx_baseline / d)
    }
}

/// Settings of [`estimate_door_pose`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DoorPoseConfig {
    /// Width of the wall band on each side and above the box, as a fraction
    /// of the box's width (sides) and height (top).
    pub band_fraction: f32,
    /// The band is at least this wide (px), for a small, far box.
    pub min_band_px: f32,
    /// At most this many pixels are used (a regular subsample).
    pub max_points: usize,
    /// At least this many points with depth are needed.
    pub min_points: usize,
    /// At least this fraction of the points must lie on the plane.
    pub min_inlier_fraction: f32,
    /// Points farther than this are left out (m).
    pub max_depth_m: f32,
    /// The most a door's normal may tilt from horizontal (deg).
    pub max_tilt_deg: f32,
    /// The most the box centre's ray may be from the normal (deg): beyond,
    /// the intersection slides along a grazing wall.
    pub max_ray_angle_deg: f32,
    /// The plane fit.
    pub ransac: RansacConfig,
}

impl Default for DoorPoseConfig {
    fn default() -> Self {
        Self {
            band_fraction: 0.5,
            min_band_px: 4.0,
            max_points: 4000,
            min_points: 40,
            min_inlier_fraction: 0.3,
            max_depth_m: 15.0,
            max_tilt_deg: 15.0,
            max_ray_angle_deg: 80.0,
            ransac: RansacConfig::default(),
        }
    }
}

impl DoorPoseConfig {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), DoorError> {
        let ok = self.band_fraction.is_finite()
            && self.band_fraction >= 0.0
            && self.min_band_px.is_finite()
            && self.min_band_px >= 0.0
            && self.max_points >= 3
            && self.min_points >= 3
            && (0.0..=1.0).contains(&self.min_inlier_fraction)
            && self.max_depth_m > 0.0
            && (0.0..=90.0).contains(&self.max_tilt_deg)
            && (0.0..90.0).contains(&self.max_ray_angle_deg);
        if !ok {
            return Err(DoorError::BadConfig(format!(
                "{self:?}: needs band_fraction, min_band_px >= 0, max_points, min_points >= 3, \
                 min_inlier_fraction in [0, 1], max_depth_m > 0, max_tilt_deg in [0, 90], \
                 max_ray_angle_deg in [0, 90)"
            )));
        }
        self.ransac.validate()
    }
}

/// One door's pose from one frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DoorPose {
    /// Where the box centre's ray meets the wall, world (m).
    pub point_world: Vec3,
    /// The wall's unit normal, pointing out toward the camera, world.
    pub normal_world: Vec3,
    /// The plane fit (camera frame).
    pub fit: PlaneFit,
    /// The normal's angle from horizontal (deg).
    pub tilt_deg: f32,
    /// Distance from the camera to the point (m).
    pub range_m: f32,
}

/// The camera-frame points of the box and its wall band (see the module
/// docs), subsampled to at most [`DoorPoseConfig::max_points`] pixels.
pub fn door_region_points(
    bbox: &ImageBox,
    depth: &impl PixelDepth,
    intrinsics: &Intrinsics,
    config: &DoorPoseConfig,
) -> Result<Vec<Vec3>, DoorError> {
    let (w, h) = depth.size();
    if (w, h) != (intrinsics.width as usize, intrinsics.height as usize) {
        return Err(DoorError::SizeMismatch {
            depth_width: w,
            depth_height: h,
            width: intrinsics.width,
            height: intrinsics.height,
        });
    }
    let bad = || DoorError::BadBox {
        u_min: bbox.u_min,
        v_min: bbox.v_min,
        u_max: bbox.u_max,
        v_max: bbox.v_max,
        width: w,
        height: h,
    };
    if !bbox.is_valid() {
        return Err(bad());
    }
    let side = (bbox.width() * config.band_fraction).max(config.min_band_px);
    let top = (bbox.height() * config.band_fraction).max(config.min_band_px);
    let u0 = (bbox.u_min - side).floor().max(0.0);
    let u1 = (bbox.u_max + side).ceil().min(w as f32);
    let v0 = (bbox.v_min - top).floor().max(0.0);
    let v1 = bbox.v_max.ceil().min(h as f32);
    if u1 <= u0 || v1 <= v0 {
        return Err(bad());
    }
    let (u0, u1, v0, v1) = (u0 as usize, u1 as usize, v0 as usize, v1 as usize);
    let area = (u1 - u0) * (v1 - v0);
    let stride = ((area as f64 / config.max_points as f64).sqrt().ceil() as usize).max(1);
    let mut out = Vec::with_capacity(area / (stride * stride) + 1);
    for v in (v0..v1).step_by(stride) {
        for u in (u0..u1).step_by(stride) {
            if let Some(z) = depth.depth_m(u, v).filter(|&z| z <= config.max_depth_m) {
                out.push(intrinsics.back_project(u as f32 + 0.5, v as f32 + 0.5, z));
            }
        }
    }
    Ok(out)
}

/// The door's point and outward normal in the world from its box in the
/// left image, the depth of that image, its intrinsics and the estimated
/// `T_world_cam` (see the module docs).
pub fn estimate_door_pose(
    bbox: &ImageBox,
    depth: &impl PixelDepth,
    intrinsics: &Intrinsics,
    t_world_cam: &Transform,
    config: &DoorPoseConfig,
) -> Result<DoorPose, DoorError> {
    config.validate()?;
    let points = door_region_points(bbox, depth, intrinsics, config)?;
    if points.len() < config.min_points {
        return Err(DoorError::TooFewPoints {
            found: points.len(),
            min: config.min_points,
        });
    }
    let mut fit = fit_plane_ransac(&points, &config.ransac)?;
    if (fit.inliers as f32) < config.min_inlier_fraction * points.len() as f32 {
        return Err(DoorError::NoPlane {
            inliers: fit.inliers,
            points: points.len(),
            distance_m: config.ransac.inlier_distance_m,
            min_fraction: config.min_inlier_fraction,
        });
    }
    // Outward: the camera (the origin) on the normal's side.
    if fit.plane.signed_distance(Vec3::ZERO) < 0.0 {
        fit.plane = fit.plane.flipped();
    }
    let c = bbox.center();
    let ray = intrinsics.ray(c.x, c.y);
    let facing = -ray.dot(fit.plane.normal);
    let angle_deg = facing.clamp(-1.0, 1.0).acos().to_degrees();
    if !(facing > 0.0 && angle_deg <= config.max_ray_angle_deg) {
        return Err(DoorError::RayMissesPlane {
            angle_deg,
            max_deg: config.max_ray_angle_deg,
        });
    }
    // normal . (t ray) = offset, with offset < 0 (camera on the normal's side).
    let t = fit.plane.offset / fit.plane.normal.dot(ray);
    let point_cam = ray * t;
    let point_world = t_world_cam.transform_point(point_cam);
    let normal_world = t_world_cam.transform_vector(fit.plane.normal).normalize();
    if !(point_world.is_finite() && normal_world.is_finite()) {
        return Err(DoorError::NotFinite("pose"));
    }
    let tilt_deg = normal_world.z.clamp(-1.0, 1.0).asin().abs().to_degrees();
    if tilt_deg > config.max_tilt_deg {
        return Err(DoorError::NotVertical {
            tilt_deg,
            max_deg: config.max_tilt_deg,
        });
    }
    Ok(DoorPose {
        point_world,
        normal_world,
        fit,
        tilt_deg,
        range_m: t,
    })
}
