//! The pinhole camera a render is taken through: intrinsics and pose, and
//! the ray through a pixel.

use doorstep_core::{Intrinsics, Pose, T_BODY_DOWNCAM, T_BODY_FRONTCAM, Transform};
use glam::Vec3;

/// A pinhole camera: intrinsics and pose (`T_world_cam`, OpenCV camera axes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraView {
    /// Pinhole intrinsics.
    pub intrinsics: Intrinsics,
    /// Camera -> world.
    pub t_world_cam: Transform,
}

impl CameraView {
    /// A camera with these intrinsics at this pose.
    pub fn new(intrinsics: Intrinsics, t_world_cam: Transform) -> CameraView {
        CameraView {
            intrinsics,
            t_world_cam,
        }
    }

    /// The default downward camera (512x512, 90 deg hfov, straight down) of a
    /// vehicle at `pose`: `T_world_cam = pose * T_BODY_DOWNCAM`.
    pub fn down(pose: &Pose) -> CameraView {
        Self::down_with(pose, Intrinsics::default_down())
    }

    /// The downward camera with other intrinsics.
    pub fn down_with(pose: &Pose, intrinsics: Intrinsics) -> CameraView {
        CameraView::new(intrinsics, pose.to_transform().compose(&T_BODY_DOWNCAM))
    }

    /// The front (left stereo) camera of a vehicle at `pose`.
    pub fn front(pose: &Pose, intrinsics: Intrinsics) -> CameraView {
        CameraView::new(intrinsics, pose.to_transform().compose(&T_BODY_FRONTCAM))
    }

    /// The rectified front stereo pair `(left, right)`: the right camera sits
    /// `baseline_m` along the left camera's x axis, with the same orientation.
    pub fn stereo_pair(
        pose: &Pose,
        intrinsics: Intrinsics,
        baseline_m: f32,
    ) -> (CameraView, CameraView) {
        let left = Self::front(pose, intrinsics);
        let offset = Transform {
            rotation: glam::Quat::IDENTITY,
            translation: Vec3::new(baseline_m, 0.0, 0.0),
        };
        let right = CameraView::new(intrinsics, left.t_world_cam.compose(&offset));
        (left, right)
    }

    /// The world ray `(origin, unit direction)` through pixel coordinate
    /// `(u, v)` (continuous; the centre of pixel `(i, j)` is `(i + 0.5, j + 0.5)`).
    pub fn ray(&self, u: f32, v: f32) -> (Vec3, Vec3) {
        (
            self.t_world_cam.translation,
            self.t_world_cam.transform_vector(self.intrinsics.ray(u, v)),
        )
    }
}
