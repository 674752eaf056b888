//! Motion toward the descent region (paper Eq. 6) and the "over the region" test.
//!
//! The paper writes `v_drone = p_drone - c_descend`, which points from the
//! region's centroid to the drone, i.e. *away* from the region. The drone must
//! fly toward it: we use `v_drone = c_descend - p_drone`, normalised. The paper
//! stops when the label at `p_drone` is the descent region; we test membership in
//! the region mask (the right class *and* the recipient's side of the house).

use super::mask::{PixelMask, pixel_containing};
use doorstep_core::{Intrinsics, Transform};
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// What the drone is flying toward.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MotionGoal {
    /// The centroid of the visible descent region (Eq. 6).
    RegionCentroid,
    /// The region is not in view: the side of the house where it should be
    /// (along `v_front` for the front regions, against it for the back yard).
    ExpectedSide,
    /// The safe spot this image chose (the front-door target): that spot is
    /// one point (the one nearest the door prior), not anywhere in the region,
    /// so heading for the region's centroid and then back to it is a dog-leg.
    Spot,
}

/// A direction to fly at constant altitude.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Motion {
    /// Unit direction in image coordinates (pixels).
    pub direction_px: Vec2,
    /// The same direction in the camera frame's x-y plane (unit; camera x right,
    /// y down): rotate by the camera's orientation to get a world direction.
    pub direction_cam: Vec2,
    /// The image point it heads for.
    pub goal_px: Vec2,
    /// What that point is.
    pub goal: MotionGoal,
}

impl Motion {
    /// The direction as a unit world x-y vector, through the camera pose the
    /// image was taken with (`T_world_cam`, from odometry); zero if the camera
    /// looks along the world's horizontal plane.
    pub fn direction_world(&self, t_world_cam: &Transform) -> Vec2 {
        let d = t_world_cam.transform_vector(Vec3::new(
            self.direction_cam.x,
            self.direction_cam.y,
            0.0,
        ));
        d.truncate().normalize_or_zero()
    }
}

/// Below this many pixels the drone is at its goal and there is no direction.
const AT_GOAL_PX: f32 = 1e-3;

/// Eq. 6 with the corrected sign: the unit direction from `p_drone` toward
/// `c_descend`; `None` when they coincide.
pub fn motion_direction_eq6(p_drone: Vec2, c_descend: Vec2) -> Option<Vec2> {
    let d = c_descend - p_drone;
    (d.is_finite() && d.length() > AT_GOAL_PX).then(|| d.normalize())
}

/// A [`Motion`] from `p_drone` toward `goal_px`; `None` when already there.
pub fn motion_toward(
    p_drone: Vec2,
    goal_px: Vec2,
    goal: MotionGoal,
    intrinsics: &Intrinsics,
) -> Option<Motion> {
    let direction_px = motion_direction_eq6(p_drone, goal_px)?;
    // Eq. 7: a pixel step (du, dv) is (du / fx, dv / fy) per metre of height.
    let cam = Vec2::new(
        direction_px.x / intrinsics.fx,
        direction_px.y / intrinsics.fy,
    );
    let direction_cam = if cam.is_finite() && cam.length() > 0.0 {
        cam.normalize()
    } else {
        direction_px
    };
    Some(Motion {
        direction_px,
        direction_cam,
        goal_px,
        goal,
    })
}

/// Whether the drone is over the region: the pixel under `p_drone` is in `region`.
pub fn is_over_region(region: &PixelMask, p_drone: Vec2) -> bool {
    pixel_containing(p_drone, region.width(), region.height()).is_some_and(|p| region.contains(p))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq6_points_toward_the_region_not_away() {
        let p = Vec2::new(50.0, 50.0);
        let c = Vec2::new(50.0, 80.0);
        assert_eq!(motion_direction_eq6(p, c), Some(Vec2::Y));
        // The paper's printed p_drone - c_descend points away.
        assert!((p - c).dot(c - p) < 0.0);
        assert_eq!(motion_direction_eq6(p, p), None);
        assert_eq!(motion_direction_eq6(p, Vec2::NAN), None);
        // Camera frame: with fx = 2 fy, a diagonal pixel step is mostly along y.
        let k = Intrinsics {
            width: 100,
            height: 100,
            fx: 200.0,
            fy: 100.0,
            cx: 50.0,
            cy: 50.0,
        };
        let m = motion_toward(p, Vec2::new(60.0, 60.0), MotionGoal::RegionCentroid, &k).unwrap();
        assert!((m.direction_cam - Vec2::new(1.0, 2.0).normalize()).length() < 1e-5);
    }

    #[test]
    fn world_direction_follows_the_down_camera_mounting() {
        use doorstep_core::{Pose, T_BODY_DOWNCAM};
        let k = Intrinsics::default_down();
        let p = Vec2::new(k.cx, k.cy);
        // Body yaw 0 (x east): the down camera's image "up" (-v) is body forward.
        let t = Pose::new(Vec3::new(0.0, 0.0, 20.0), 0.0)
            .to_transform()
            .compose(&T_BODY_DOWNCAM);
        let m = motion_toward(p, p - Vec2::new(0.0, 50.0), MotionGoal::RegionCentroid, &k).unwrap();
        assert!(
            (m.direction_world(&t) - Vec2::X).length() < 1e-5,
            "{:?}",
            m.direction_world(&t)
        );
        // Yawed 90 deg (x north): the same image motion flies north.
        let t = Pose::new(Vec3::new(0.0, 0.0, 20.0), std::f32::consts::FRAC_PI_2)
            .to_transform()
            .compose(&T_BODY_DOWNCAM);
        assert!((m.direction_world(&t) - Vec2::Y).length() < 1e-5);
    }

    #[test]
    fn over_region_uses_the_pixel_under_the_drone() {
        let mut m = PixelMask::new(4, 4);
        m.set(2, 2, true);
        assert!(is_over_region(&m, Vec2::new(2.0, 2.0)));
        assert!(!is_over_region(&m, Vec2::new(1.9, 2.0)));
        assert!(!is_over_region(&PixelMask::new(0, 0), Vec2::ZERO));
    }
}
