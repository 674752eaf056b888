//! The simulator's true pose on its own channel: SIM_STATE.
//!
//! **Simulation only.** The autopilot-side endpoint publishes SIM_STATE so that
//! the companion process can render its in-process cameras where the
//! simulated drone really is, and score the run. The autonomy never reads it
//! (ARCHITECTURE.md's one rule): [`crate::MavlinkVehicle`] keeps it apart from
//! the odometry, and only the binary's camera and scoring code asks for it. A
//! real autopilot does not send SIM_STATE, and nothing here needs it to fly.
//!
//! SIM_STATE gives position as latitude and longitude (float degrees) and
//! altitude. The simulator's world has no geodetic datum, so the endpoint
//! places the world origin at latitude 0, longitude 0, altitude 0 and maps
//! metres to degrees with the WGS 84 equatorial metres per degree
//! ([`METRES_PER_DEGREE`]); on the equator that map is the same for north and
//! east. A float degree resolves about 1e-5 m within 100 m of the origin and
//! 0.2 mm at 2 km (tested: under 0.25 mm within 2 km), far below a pixel of
//! any camera here.

use crate::frames::{enu_to_ned, level_quaternion_ned, ned_to_enu, yaw_enu_to_ned, yaw_ned_to_enu};
use doorstep_core::{Pose, Vec3};
use mavlink::dialects::common::SIM_STATE_DATA;

/// WGS 84 equatorial circumference / 360 (m per degree).
pub const METRES_PER_DEGREE: f64 = 111_319.490_793_273_6;

/// The simulator's truth of one step (world ENU).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrueState {
    /// True pose.
    pub pose: Pose,
    /// True velocity (m/s).
    pub velocity: Vec3,
}

/// SIM_STATE for a true state.
pub fn sim_state_for(s: &TrueState) -> SIM_STATE_DATA {
    let p = enu_to_ned(s.pose.position);
    let v = enu_to_ned(s.velocity);
    let yaw = yaw_enu_to_ned(s.pose.yaw);
    let [q1, q2, q3, q4] = level_quaternion_ned(yaw);
    SIM_STATE_DATA {
        q1,
        q2,
        q3,
        q4,
        roll: 0.0,
        pitch: 0.0,
        yaw,
        lat: (f64::from(p.x) / METRES_PER_DEGREE) as f32,
        lon: (f64::from(p.y) / METRES_PER_DEGREE) as f32,
        alt: s.pose.position.z,
        vn: v.x,
        ve: v.y,
        vd: v.z,
        ..SIM_STATE_DATA::default()
    }
}

/// The true state a SIM_STATE written by [`sim_state_for`] carries.
pub fn true_state_from(m: &SIM_STATE_DATA) -> TrueState {
    let north = (f64::from(m.lat) * METRES_PER_DEGREE) as f32;
    let east = (f64::from(m.lon) * METRES_PER_DEGREE) as f32;
    let position = Vec3::new(east, north, m.alt);
    TrueState {
        pose: Pose::new(position, yaw_ned_to_enu(m.yaw)),
        velocity: ned_to_enu(Vec3::new(m.vn, m.ve, m.vd)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn origin_is_null_island() {
        let s = TrueState {
            pose: Pose::new(Vec3::new(0.0, 0.0, 30.0), 0.0),
            velocity: Vec3::ZERO,
        };
        let m = sim_state_for(&s);
        assert_eq!((m.lat, m.lon, m.alt), (0.0, 0.0, 30.0));
        // Facing east: NED yaw 90 deg.
        assert!((m.yaw - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
    }

    #[test]
    fn north_is_latitude_east_is_longitude() {
        let s = TrueState {
            pose: Pose::new(Vec3::new(111.319_49, 0.0, 0.0), 0.0),
            velocity: Vec3::new(1.0, 2.0, 3.0),
        };
        let m = sim_state_for(&s);
        assert!(m.lat.abs() < 1e-9, "east moves no latitude");
        assert!(
            (m.lon - 0.001).abs() < 1e-8,
            "111.3 m east is 0.001 deg: {}",
            m.lon
        );
        assert_eq!((m.vn, m.ve, m.vd), (2.0, 1.0, -3.0));
    }

    proptest! {
        #[test]
        fn round_trip_within_a_quarter_millimetre(
            x in -2000.0f32..2000.0, y in -2000.0f32..2000.0, z in -10.0f32..200.0,
            yaw in -3.1f32..3.1, vx in -5.0f32..5.0, vy in -5.0f32..5.0, vz in -5.0f32..5.0,
        ) {
            let s = TrueState { pose: Pose::new(Vec3::new(x, y, z), yaw), velocity: Vec3::new(vx, vy, vz) };
            let back = true_state_from(&sim_state_for(&s));
            prop_assert!((back.pose.position - s.pose.position).abs().max_element() < 2.5e-4,
                "{:?} -> {:?}", s.pose.position, back.pose.position);
            prop_assert_eq!(back.pose.position.z, z);
            prop_assert!(crate::frames::wrap_pi(back.pose.yaw - yaw).abs() < 1e-5);
            prop_assert_eq!(back.velocity, s.velocity);
        }
    }
}
