//! Steering along a path: the door stage's paths are flown through, not
//! stopped at.
//!
//! The vehicle's position controller slows as it nears the point it is
//! sent to (`speed = min(gain * d, 0.5 m/s)`), so a path flown by settling
//! on every waypoint goes at about two thirds of the speed limit and stops
//! at each corner. Instead the drone is sent to a *carrot*: the point
//! [`LOOKAHEAD_M`] further along the path than the point of the path
//! nearest it, as in pure pursuit. It stays near the path (it cuts a
//! corner by a fraction of the lookahead), and the straight way to the
//! carrot is checked before it is taken: where the caller's test refuses
//! it, the drone is sent to the next waypoint itself, as a path with
//! stops would. It stops only at the path's end, where the carrot stays.

use doorstep_core::Vec3;

/// How far ahead along the path the carrot is while the drone faces about
/// the way it goes (m): the controller's speed reaches its 0.5 m/s limit
/// from 0.42 m out.
pub const LOOKAHEAD_M: f32 = 0.6;

/// The lookahead while the drone turns toward a new leg (m): about
/// 0.25 m/s, so that the front camera maps the way ahead before the drone
/// gets there (the yaw rate is limited to 45 deg/s).
pub const TURNING_LOOKAHEAD_M: f32 = 0.2;

/// A yaw this far from the wanted one (rad) counts as turning.
pub const TURNING_RAD: f32 = 45.0 * std::f32::consts::PI / 180.0;

/// A waypoint short of the path's end counts as passed this near (m).
const PASS_M: f32 = 0.35;

/// The lookahead for a drone at `yaw` that wants to face `wanted` (rad).
pub fn lookahead_for(yaw: f32, wanted: f32) -> f32 {
    let err = (wanted - yaw + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU)
        - std::f32::consts::PI;
    if err.abs() > TURNING_RAD {
        TURNING_LOOKAHEAD_M
    } else {
        LOOKAHEAD_M
    }
}

/// The point of segment `a`-`b` nearest `p`.
fn foot(p: Vec3, a: Vec3, b: Vec3) -> Vec3 {
    let ab = b - a;
    let len2 = ab.length_squared();
    if len2 <= 1e-12 {
        return a;
    }
    a + ab * ((p - a).dot(ab) / len2).clamp(0.0, 1.0)
}

/// Where to send a drone at `here` flying `path`, whose next waypoint is
/// `path[*next]` (the module docs). Waypoints before the end that the
/// drone has passed (within [`PASS_M`], or nearer the leg after them than
/// the one before) are stepped over, moving `next`; the end is never
/// stepped over, so `*next` stays below `path.len()` (the caller decides
/// when the end is reached). `clear(a, b)` says whether the straight way
/// from `a` to `b` may be flown. `None` when no point of `path` is left.
pub fn steer(
    path: &[Vec3],
    next: &mut usize,
    here: Vec3,
    lookahead_m: f32,
    mut clear: impl FnMut(Vec3, Vec3) -> bool,
) -> Option<Vec3> {
    if *next >= path.len() {
        return None;
    }
    let prev = |k: usize| if k == 0 { here } else { path[k - 1] };
    while *next + 1 < path.len() {
        let (a, b, c) = (prev(*next), path[*next], path[*next + 1]);
        let on_this = here.distance(foot(here, a, b));
        let on_after = here.distance(foot(here, b, c));
        if here.distance(b) <= PASS_M || on_after < on_this {
            *next += 1;
        } else {
            break;
        }
    }
    let waypoint = path[*next];
    // From the foot on the leg to the next waypoint, `lookahead_m` on.
    let mut at = foot(here, prev(*next), waypoint);
    let mut left = lookahead_m.max(0.0);
    let mut k = *next;
    let carrot = loop {
        let to = path[k];
        let d = at.distance(to);
        if d >= left {
            break at + (to - at) * (left / d.max(1e-6));
        }
        left -= d;
        at = to;
        k += 1;
        if k >= path.len() {
            break to;
        }
    };
    Some(if clear(here, carrot) {
        carrot
    } else {
        waypoint
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f32, y: f32) -> Vec3 {
        Vec3::new(x, y, 1.5)
    }

    #[test]
    fn the_carrot_leads_the_drone_along_the_leg_by_the_lookahead() {
        let path = [v(0.0, 0.0), v(5.0, 0.0)];
        let mut next = 1;
        let c = steer(&path, &mut next, v(1.0, 0.2), 0.6, |_, _| true);
        assert_eq!(next, 1);
        let c = c.unwrap_or_else(|| panic!("no carrot"));
        assert!((c - v(1.6, 0.0)).length() < 1e-5, "{c}");
    }

    #[test]
    fn a_corner_is_rounded_and_stepped_over_without_stopping() {
        let path = [v(0.0, 0.0), v(3.0, 0.0), v(3.0, 3.0)];
        let mut next = 1;
        // 0.5 m short of the corner, the carrot is already round it.
        let c = steer(&path, &mut next, v(2.5, 0.0), 0.6, |_, _| true)
            .unwrap_or_else(|| panic!("no carrot"));
        assert!((c - v(3.0, 0.1)).length() < 1e-5, "{c}");
        assert_eq!(next, 1);
        // 0.3 m short, the corner is passed: the carrot leads from the
        // next leg's nearest point.
        let c = steer(&path, &mut next, v(2.7, 0.0), 0.6, |_, _| true)
            .unwrap_or_else(|| panic!("no carrot"));
        assert!((c - v(3.0, 0.6)).length() < 1e-5, "{c}");
        assert_eq!(next, 2, "within the pass radius of the corner");
        // A drone pushed wide of the corner is nearer the next leg: passed.
        let mut next = 1;
        steer(&path, &mut next, v(3.5, 0.6), 0.6, |_, _| true);
        assert_eq!(next, 2);
        // One still on the first leg is not.
        let mut next = 1;
        steer(&path, &mut next, v(1.5, 0.1), 0.6, |_, _| true);
        assert_eq!(next, 1);
    }

    #[test]
    fn the_carrot_stops_at_the_end_which_is_never_stepped_over() {
        let path = [v(0.0, 0.0), v(1.0, 0.0)];
        let mut next = 1;
        let c = steer(&path, &mut next, v(0.9, 0.0), 0.6, |_, _| true);
        assert_eq!(c, Some(v(1.0, 0.0)));
        let c = steer(&path, &mut next, v(1.0, 0.0), 0.6, |_, _| true);
        assert_eq!((c, next), (Some(v(1.0, 0.0)), 1));
        let mut done = 2;
        assert_eq!(steer(&path, &mut done, v(1.0, 0.0), 0.6, |_, _| true), None);
    }

    #[test]
    fn a_way_the_test_refuses_sends_the_drone_to_the_waypoint_itself() {
        let path = [v(0.0, 0.0), v(3.0, 0.0), v(3.0, 3.0)];
        let mut next = 1;
        let c = steer(&path, &mut next, v(2.7, 0.0), 0.6, |_, b| b.y < 0.1);
        // The corner is passed; the refused carrot gives the next waypoint.
        assert_eq!((c, next), (Some(v(3.0, 3.0)), 2));
        // Before the corner is passed, the refused carrot gives the corner.
        let mut next = 1;
        let c = steer(&path, &mut next, v(2.0, 0.0), 1.5, |_, b| b.y < 0.1);
        assert_eq!((c, next), (Some(v(3.0, 0.0)), 1));
    }

    #[test]
    fn the_lookahead_shortens_while_the_drone_turns() {
        assert_eq!(lookahead_for(0.0, 0.3), LOOKAHEAD_M);
        assert_eq!(lookahead_for(0.0, 1.2), TURNING_LOOKAHEAD_M);
        // Across the wrap at pi.
        assert_eq!(lookahead_for(3.1, -3.1), LOOKAHEAD_M);
    }
}
