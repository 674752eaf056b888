//! The one place where doorstep's frames meet MAVLink's.
//!
//! doorstep's world is ENU (x east, y north, z up) and its body frame FLU
//! (x forward, y left, z up); MAVLink's `MAV_FRAME_LOCAL_NED` is NED (x north,
//! y east, z down) and its body frame FRD. The conversions:
//!
//! | quantity | ENU -> NED |
//! |---|---|
//! | position, velocity | `(n, e, d) = (y, x, -z)` |
//! | yaw (heading of body x) | `yaw_ned = wrap(pi/2 - yaw_enu)` |
//! | yaw rate | `yaw_rate_ned = -yaw_rate_enu` (about down instead of up) |
//!
//! Each map is its own inverse. The axis swaps are exact in floating point;
//! the yaw map rounds once per direction (within a few ulp of pi).
//!
//! ```
//! use doorstep_mavlink::frames::{enu_to_ned, yaw_enu_to_ned};
//! use glam::Vec3;
//! // 1 m east, 2 m north, 3 m up is 2 m north, 1 m east, 3 m "down" negative.
//! assert_eq!(enu_to_ned(Vec3::new(1.0, 2.0, 3.0)), Vec3::new(2.0, 1.0, -3.0));
//! // Facing east (ENU yaw 0) is NED heading pi/2.
//! assert!((yaw_enu_to_ned(0.0) - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
//! ```

use glam::Vec3;
use std::f32::consts::{FRAC_PI_2, PI, TAU};

/// A vector in the world ENU frame as MAVLink's local NED frame writes it.
pub fn enu_to_ned(v_enu: Vec3) -> Vec3 {
    Vec3::new(v_enu.y, v_enu.x, -v_enu.z)
}

/// A vector in MAVLink's local NED frame as doorstep's ENU world writes it.
pub fn ned_to_enu(v_ned: Vec3) -> Vec3 {
    Vec3::new(v_ned.y, v_ned.x, -v_ned.z)
}

/// Wraps an angle into `(-pi, pi]`.
pub fn wrap_pi(a: f32) -> f32 {
    if a.is_finite() && (-PI..=PI).contains(&a) && a != -PI {
        return a;
    }
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w <= -PI { w + TAU } else { w }
}

/// ENU yaw (counter-clockwise from east) as NED yaw (clockwise from north).
pub fn yaw_enu_to_ned(yaw_enu: f32) -> f32 {
    wrap_pi(FRAC_PI_2 - yaw_enu)
}

/// NED yaw (clockwise from north) as ENU yaw (counter-clockwise from east).
pub fn yaw_ned_to_enu(yaw_ned: f32) -> f32 {
    wrap_pi(FRAC_PI_2 - yaw_ned)
}

/// A yaw rate about ENU's up axis as one about NED's down axis.
pub fn yaw_rate_enu_to_ned(rate_enu: f32) -> f32 {
    -rate_enu
}

/// A yaw rate about NED's down axis as one about ENU's up axis.
pub fn yaw_rate_ned_to_enu(rate_ned: f32) -> f32 {
    -rate_ned
}

/// The attitude quaternion `(w, x, y, z)` of a level vehicle with NED yaw
/// `yaw_ned`, body FRD to local NED (as ATTITUDE_QUATERNION and SIM_STATE
/// write it).
pub fn level_quaternion_ned(yaw_ned: f32) -> [f32; 4] {
    let h = 0.5 * yaw_ned;
    [h.cos(), 0.0, 0.0, h.sin()]
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn close(a: f32, b: f32) -> bool {
        wrap_pi(a - b).abs() < 1e-5
    }

    #[test]
    fn east_is_ned_y() {
        assert_eq!(enu_to_ned(Vec3::X), Vec3::Y);
        assert_eq!(ned_to_enu(Vec3::Y), Vec3::X);
    }

    #[test]
    fn north_is_ned_x() {
        assert_eq!(enu_to_ned(Vec3::Y), Vec3::X);
        assert_eq!(ned_to_enu(Vec3::X), Vec3::Y);
    }

    #[test]
    fn up_is_ned_minus_z() {
        assert_eq!(enu_to_ned(Vec3::Z), -Vec3::Z);
        assert_eq!(ned_to_enu(-Vec3::Z), Vec3::Z);
        // 30 m above the origin is z = -30 in NED.
        assert_eq!(enu_to_ned(Vec3::new(0.0, 0.0, 30.0)).z, -30.0);
    }

    #[test]
    fn velocity_climbing_north_east() {
        // 0.5 m/s east, 0.25 north, 0.1 up: vn 0.25, ve 0.5, vd -0.1.
        let v_ned = enu_to_ned(Vec3::new(0.5, 0.25, 0.1));
        assert_eq!(v_ned, Vec3::new(0.25, 0.5, -0.1));
        assert_eq!(ned_to_enu(v_ned), Vec3::new(0.5, 0.25, 0.1));
    }

    #[test]
    fn yaw_headings() {
        // ENU yaw 0 faces east: NED heading 90 deg.
        assert!(close(yaw_enu_to_ned(0.0), FRAC_PI_2));
        // ENU yaw 90 deg faces north: NED heading 0.
        assert!(close(yaw_enu_to_ned(FRAC_PI_2), 0.0));
        // ENU yaw 180 deg faces west: NED heading -90 deg (270).
        assert!(close(yaw_enu_to_ned(PI), -FRAC_PI_2));
        // ENU yaw -90 deg faces south: NED heading 180 deg.
        assert!(close(yaw_enu_to_ned(-FRAC_PI_2), PI));
        assert!(close(yaw_ned_to_enu(0.0), FRAC_PI_2));
        assert!(close(yaw_ned_to_enu(FRAC_PI_2), 0.0));
    }

    #[test]
    fn yaw_rate_flips_sign() {
        // Turning left (counter-clockwise seen from above) is positive in
        // ENU and negative about NED's down axis.
        assert_eq!(yaw_rate_enu_to_ned(0.3), -0.3);
        assert_eq!(yaw_rate_ned_to_enu(-0.3), 0.3);
    }

    #[test]
    fn wrap_keeps_range() {
        assert_eq!(wrap_pi(0.5), 0.5);
        assert!(close(wrap_pi(3.0 * PI), PI));
        assert!(wrap_pi(-PI) > 0.0, "-pi wraps to +pi");
        assert!((wrap_pi(TAU + 0.25) - 0.25).abs() < 1e-5);
    }

    #[test]
    fn quaternion_of_heading() {
        let q = level_quaternion_ned(FRAC_PI_2);
        // A 90 deg turn about z: (cos 45, 0, 0, sin 45).
        assert!((q[0] - q[3]).abs() < 1e-6 && q[1] == 0.0 && q[2] == 0.0);
        let yaw = 2.0 * q[3].atan2(q[0]);
        assert!(close(yaw, FRAC_PI_2));
    }

    proptest! {
        #[test]
        fn vectors_round_trip_exactly(x in -1e4f32..1e4, y in -1e4f32..1e4, z in -1e4f32..1e4) {
            let v = Vec3::new(x, y, z);
            prop_assert_eq!(ned_to_enu(enu_to_ned(v)), v);
            prop_assert_eq!(enu_to_ned(ned_to_enu(v)), v);
        }

        #[test]
        fn yaw_round_trips(yaw in -10.0f32..10.0) {
            let back = yaw_ned_to_enu(yaw_enu_to_ned(yaw));
            prop_assert!(close(back, yaw), "{yaw} -> {back}");
            prop_assert!(back > -PI && back <= PI);
            let r = yaw_rate_ned_to_enu(yaw_rate_enu_to_ned(yaw));
            prop_assert_eq!(r, yaw);
        }
    }
}
