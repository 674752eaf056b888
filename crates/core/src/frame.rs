//! Frames and poses.
//!
//! * **World** (ENU): x east, y north, z up, metres; the ground is `z = 0`.
//! * **Body** (FLU): x forward, y left, z up. The drone flies level (the cameras
//!   are stabilised), so a body pose is a position and a yaw.
//! * **Camera** (OpenCV): x right, y down, z forward along the optical axis.
//!
//! Names carry their frames: `p_world`, `t_world_cam` (maps camera coordinates to
//! world coordinates).

use glam::{Mat3, Quat, Vec3};
use serde::{Deserialize, Serialize};

/// A level vehicle pose: position in the world frame and yaw about world z
/// (0 = body x points east, counter-clockwise positive).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Pose {
    /// Position of the body origin, world frame (m).
    pub position: Vec3,
    /// Yaw about world z (rad).
    pub yaw: f32,
}

impl Pose {
    /// A pose at `position` with `yaw`.
    pub fn new(position: Vec3, yaw: f32) -> Self {
        Self { position, yaw }
    }

    /// The rigid transform body -> world.
    pub fn to_transform(&self) -> Transform {
        Transform {
            rotation: Quat::from_rotation_z(self.yaw),
            translation: self.position,
        }
    }

    /// Unit forward vector (body x) in the world frame.
    pub fn forward(&self) -> Vec3 {
        Vec3::new(self.yaw.cos(), self.yaw.sin(), 0.0)
    }
}

/// A rigid transform `p_a = rotation * p_b + translation` (named `T_a_b`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// Rotation from frame b to frame a.
    pub rotation: Quat,
    /// Origin of frame b expressed in frame a.
    pub translation: Vec3,
}

impl Default for Transform {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Transform {
    /// The identity transform.
    pub const IDENTITY: Self = Self {
        rotation: Quat::IDENTITY,
        translation: Vec3::ZERO,
    };

    /// Builds a transform from a rotation matrix whose *columns* are frame b's axes
    /// expressed in frame a, and b's origin in a.
    pub fn from_axes(x_b_in_a: Vec3, y_b_in_a: Vec3, z_b_in_a: Vec3, origin: Vec3) -> Self {
        let m = Mat3::from_cols(x_b_in_a, y_b_in_a, z_b_in_a);
        Self {
            rotation: Quat::from_mat3(&m).normalize(),
            translation: origin,
        }
    }

    /// Maps a point from frame b to frame a.
    pub fn transform_point(&self, p_b: Vec3) -> Vec3 {
        self.rotation * p_b + self.translation
    }

    /// Maps a direction (no translation) from frame b to frame a.
    pub fn transform_vector(&self, v_b: Vec3) -> Vec3 {
        self.rotation * v_b
    }

    /// The inverse transform `T_b_a`.
    pub fn inverse(&self) -> Self {
        let r = self.rotation.conjugate();
        Self {
            rotation: r,
            translation: -(r * self.translation),
        }
    }

    /// Composition `T_a_c = T_a_b * T_b_c`.
    pub fn compose(&self, t_b_c: &Transform) -> Self {
        Self {
            rotation: (self.rotation * t_b_c.rotation).normalize(),
            translation: self.rotation * t_b_c.translation + self.translation,
        }
    }
}

/// Body -> down camera: the optical axis points down (body -z) and the top of
/// the image faces forward, so image `u` grows to the body's right (-y) and `v`
/// grows backward (-x). With yaw 0 the image's up is east.
pub const T_BODY_DOWNCAM: Transform = Transform {
    // Columns: x_cam = -y_body, y_cam = -x_body, z_cam = -z_body.
    // Quaternion of that matrix (a 180 deg rotation about (1,-1,0)/sqrt 2).
    rotation: Quat::from_xyzw(
        std::f32::consts::FRAC_1_SQRT_2,
        -std::f32::consts::FRAC_1_SQRT_2,
        0.0,
        0.0,
    ),
    translation: Vec3::ZERO,
};

/// Body -> front (left stereo) camera: optical axis forward (body x), image
/// right = body -y, image down = body -z. Mounted 0.1 m ahead of the body origin.
pub const T_BODY_FRONTCAM: Transform = Transform {
    // Columns: x_cam = -y_body, y_cam = -z_body, z_cam = x_body.
    rotation: Quat::from_xyzw(0.5, -0.5, 0.5, -0.5),
    translation: Vec3::new(0.1, 0.0, 0.0),
};

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).length() < 1e-5
    }

    #[test]
    fn down_camera_axes_match_the_documented_convention() {
        let r = T_BODY_DOWNCAM;
        assert!(close(r.transform_vector(Vec3::X), -Vec3::Y));
        assert!(close(r.transform_vector(Vec3::Y), -Vec3::X));
        assert!(close(r.transform_vector(Vec3::Z), -Vec3::Z));
    }

    #[test]
    fn front_camera_axes_match_the_documented_convention() {
        let r = T_BODY_FRONTCAM;
        assert!(close(r.transform_vector(Vec3::X), -Vec3::Y));
        assert!(close(r.transform_vector(Vec3::Y), -Vec3::Z));
        assert!(close(r.transform_vector(Vec3::Z), Vec3::X));
    }

    #[test]
    fn from_axes_reproduces_the_constants() {
        let t = Transform::from_axes(-Vec3::Y, -Vec3::X, -Vec3::Z, Vec3::ZERO);
        for v in [Vec3::X, Vec3::Y, Vec3::Z] {
            assert!(close(
                t.transform_vector(v),
                T_BODY_DOWNCAM.transform_vector(v)
            ));
        }
    }

    #[test]
    fn inverse_and_compose_round_trip() {
        let a = Pose::new(Vec3::new(3.0, -2.0, 25.0), 0.7).to_transform();
        let p = Vec3::new(1.0, 2.0, 3.0);
        let back = a.inverse().transform_point(a.transform_point(p));
        assert!(close(back, p));
        let id = a.compose(&a.inverse());
        assert!(close(id.transform_point(p), p));
    }
}
