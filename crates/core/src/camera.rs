//! The pinhole camera model and the paper's back-projection (Eq. 7).

use glam::Vec3;
use serde::{Deserialize, Serialize};

/// Pinhole intrinsics of an undistorted camera, in pixels.
///
/// Pixel `(u, v)` has `u` to the right and `v` down; the centre of the top-left
/// pixel is at `(0.5, 0.5)`, so for an image `W` wide the optical centre of a
/// symmetric camera is `cx = W / 2`. This matches the paper's `p_drone = (W/2, H/2)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Intrinsics {
    /// Image width (pixels).
    pub width: u32,
    /// Image height (pixels).
    pub height: u32,
    /// Focal length along x (pixels).
    pub fx: f32,
    /// Focal length along y (pixels).
    pub fy: f32,
    /// Optical centre, x (pixels).
    pub cx: f32,
    /// Optical centre, y (pixels).
    pub cy: f32,
}

impl Intrinsics {
    /// A symmetric camera with square pixels and the given horizontal field of view.
    pub fn from_hfov(width: u32, height: u32, hfov_rad: f32) -> Self {
        let fx = width as f32 / 2.0 / (hfov_rad / 2.0).tan();
        Self {
            width,
            height,
            fx,
            fy: fx,
            cx: width as f32 / 2.0,
            cy: height as f32 / 2.0,
        }
    }

    /// The default downward camera: 512x512, 90 deg horizontal field of view.
    pub fn default_down() -> Self {
        Self::from_hfov(512, 512, 90f32.to_radians())
    }

    /// Horizontal field of view (rad).
    pub fn hfov_rad(&self) -> f32 {
        2.0 * (self.width as f32 / 2.0 / self.fx).atan()
    }

    /// The same camera at another resolution (the field of view is kept).
    pub fn scaled_to(&self, width: u32, height: u32) -> Self {
        let sx = width as f32 / self.width as f32;
        let sy = height as f32 / self.height as f32;
        Self {
            width,
            height,
            fx: self.fx * sx,
            fy: self.fy * sy,
            cx: self.cx * sx,
            cy: self.cy * sy,
        }
    }

    /// Projects a point in the camera frame to pixel coordinates; `None` behind
    /// the camera (z <= 0). The result may lie outside the image.
    pub fn project(&self, p_cam: Vec3) -> Option<(f32, f32)> {
        if p_cam.z <= 0.0 {
            return None;
        }
        Some((
            self.fx * p_cam.x / p_cam.z + self.cx,
            self.fy * p_cam.y / p_cam.z + self.cy,
        ))
    }

    /// The paper's Eq. 7: the camera-frame point `(U, V, W)` seen at pixel
    /// `(u, v)` at depth `depth` along the optical axis:
    /// `U = h (u - O_x) / f_x`, `V = h (v - O_y) / f_y`, `W = h`.
    ///
    /// For a downward camera over flat ground, `depth` is the range-finder height.
    pub fn back_project(&self, u: f32, v: f32, depth: f32) -> Vec3 {
        Vec3::new(
            depth * (u - self.cx) / self.fx,
            depth * (v - self.cy) / self.fy,
            depth,
        )
    }

    /// The unit ray through pixel `(u, v)` in the camera frame.
    pub fn ray(&self, u: f32, v: f32) -> Vec3 {
        self.back_project(u, v, 1.0).normalize()
    }

    /// Metres on flat ground covered by one pixel (along x) from `height_m`.
    pub fn ground_sample_distance(&self, height_m: f32) -> f32 {
        height_m / self.fx
    }

    /// Whether the pixel coordinate lies inside the image.
    pub fn contains(&self, u: f32, v: f32) -> bool {
        u >= 0.0 && v >= 0.0 && u < self.width as f32 && v < self.height as f32
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn ninety_degree_camera_has_focal_half_the_width() {
        let c = Intrinsics::default_down();
        assert!((c.fx - 256.0).abs() < 1e-3);
        assert!((c.hfov_rad() - 90f32.to_radians()).abs() < 1e-5);
        // From 20 m a 90 deg camera sees 40 m across: 40/512 m per pixel.
        assert!((c.ground_sample_distance(20.0) - 40.0 / 512.0).abs() < 1e-5);
    }

    proptest! {
        #[test]
        fn back_projection_then_projection_is_identity(
            u in 0.0f32..512.0, v in 0.0f32..512.0, h in 0.5f32..60.0
        ) {
            let c = Intrinsics::default_down();
            let p = c.back_project(u, v, h);
            let (u2, v2) = c.project(p).unwrap();
            prop_assert!((u - u2).abs() < 1e-2 && (v - v2).abs() < 1e-2);
        }
    }

    #[test]
    fn points_behind_the_camera_do_not_project() {
        let c = Intrinsics::default_down();
        assert!(c.project(Vec3::new(0.0, 0.0, -1.0)).is_none());
    }
}
