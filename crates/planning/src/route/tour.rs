//! The route round the house: from the descent spot along the offset
//! outline, both ways round, the way toward the expected door first.
//!
//! The paper's route runs "along the footprint of the house" from the descent
//! spot (Sec. V, Fig. 5c). The drone enters the offset outline at its point
//! nearest the descent spot. Where a door is expected (a prior from above:
//! where the walkway meets the house), the first leg goes round the way that
//! reaches the prior's point of the outline sooner and on past it by
//! [`RouteConfig::door_overshoot_m`]; then the route turns back to the entry
//! and goes round the other way until it meets the first leg's end, so the
//! two legs cover the whole outline. The descent spot lies on the front of
//! the house, so the front on both sides of it is seen before the back.
//! Without a prior each leg covers half the outline, counter-clockwise first.

use super::config::RouteConfig;
use super::error::RouteError;
use super::footprint::RoofFootprint;
use super::polygon::Polygon;
use glam::Vec2;
use serde::{Deserialize, Serialize};

/// Which way round the house a leg goes, seen from above.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Winding {
    /// Counter-clockwise (the house on the left).
    CounterClockwise,
    /// Clockwise (the house on the right).
    Clockwise,
}

/// The part of the route a waypoint belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RouteLeg {
    /// From the entry toward (and past) the door prior.
    First,
    /// Back over the first leg to the entry.
    Return,
    /// From the entry round the other way, to the end of the first leg.
    Second,
}

/// One point of the route.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RouteWaypoint {
    /// World (x, y) (m); fly it at the flight height.
    pub position: Vec2,
    /// Unit vector from the waypoint toward the house's wall: where the
    /// front camera should look for a door.
    pub toward_wall: Vec2,
    /// Arc length of the point along the offset outline (m).
    pub arc_m: f32,
    /// Which leg it is on.
    pub leg: RouteLeg,
}

/// The route round the house.
#[derive(Debug, Clone, PartialEq)]
pub struct FootprintRoute {
    /// Where the route joins the offset outline (nearest the start).
    pub entry: Vec2,
    /// Which way the first leg goes.
    pub first_winding: Winding,
    /// Length of the first leg along the outline (m).
    pub first_leg_m: f32,
    /// Length of the second leg along the outline (m); 0 when the first
    /// went all the way round.
    pub second_leg_m: f32,
    /// The waypoints in flying order, the entry first.
    pub waypoints: Vec<RouteWaypoint>,
}

/// The route from `start` (the descent spot, world x, y) round `footprint`;
/// `door_prior` is where a door is expected, if anywhere (see the module docs).
pub fn footprint_route(
    footprint: &RoofFootprint,
    start: Vec2,
    door_prior: Option<Vec2>,
    config: &RouteConfig,
) -> Result<FootprintRoute, RouteError> {
    config.validate()?;
    if !start.is_finite() {
        return Err(RouteError::BadConfig(format!(
            "the route's start {start} is not finite"
        )));
    }
    let ring = &footprint.offset;
    let total = ring.perimeter();
    let (s0, entry, _) = ring.project(start);
    let (first_winding, first_leg_m) = match door_prior.filter(|p| p.is_finite()) {
        Some(door) => {
            let (sd, _, _) = ring.project(door);
            let ccw = (sd - s0).rem_euclid(total);
            let (winding, to_door) = if ccw <= total - ccw {
                (Winding::CounterClockwise, ccw)
            } else {
                (Winding::Clockwise, total - ccw)
            };
            (winding, (to_door + config.door_overshoot_m).min(total))
        }
        None => (Winding::CounterClockwise, 0.5 * total),
    };
    let second_leg_m = (total - first_leg_m).max(0.0);
    let spacing = config.waypoint_spacing_m;
    let first = walk(
        ring,
        s0,
        first_leg_m,
        first_winding,
        spacing,
        RouteLeg::First,
    );
    let mut waypoints = first.clone();
    if second_leg_m > spacing * 0.5 {
        waypoints.extend(first.iter().rev().skip(1).map(|w| RouteWaypoint {
            leg: RouteLeg::Return,
            ..*w
        }));
        let other = match first_winding {
            Winding::CounterClockwise => Winding::Clockwise,
            Winding::Clockwise => Winding::CounterClockwise,
        };
        waypoints.extend(
            walk(ring, s0, second_leg_m, other, spacing, RouteLeg::Second)
                .into_iter()
                .skip(1),
        );
    }
    Ok(FootprintRoute {
        entry,
        first_winding,
        first_leg_m,
        second_leg_m: if second_leg_m > spacing * 0.5 {
            second_leg_m
        } else {
            0.0
        },
        waypoints,
    })
}

/// Points along `ring` from arc `s0` for `length` the given way: every
/// vertex passed and enough in between that none is farther than `spacing`
/// from the next; the first at `s0`, the last at the end.
fn walk(
    ring: &Polygon,
    s0: f32,
    length: f32,
    winding: Winding,
    spacing: f32,
    leg: RouteLeg,
) -> Vec<RouteWaypoint> {
    let total = ring.perimeter();
    let sign = match winding {
        Winding::CounterClockwise => 1.0,
        Winding::Clockwise => -1.0,
    };
    // Distances along the walk of the vertices it passes.
    let mut marks: Vec<f32> = ring
        .vertex_arcs()
        .into_iter()
        .map(|a| (sign * (a - s0)).rem_euclid(total))
        .filter(|&d| d > 1e-4 && d < length - 1e-4)
        .collect();
    marks.push(0.0);
    marks.push(length);
    marks.sort_by(f32::total_cmp);
    let mut along = Vec::new();
    for pair in marks.windows(2) {
        let (a, b) = (pair[0], pair[1]);
        let n = ((b - a) / spacing).ceil().max(1.0) as usize;
        along.extend((0..n).map(|k| a + (b - a) * k as f32 / n as f32));
    }
    along.push(length);
    along
        .into_iter()
        .map(|d| {
            let s = (s0 + sign * d).rem_euclid(total);
            // Just ahead along the walk, so a corner's waypoint looks at the wall it turns to.
            let probe = (s0 + sign * (d + 1e-3).min(length)).rem_euclid(total);
            RouteWaypoint {
                position: ring.point_at(s),
                toward_wall: ring.inward_normal_at(if d >= length { s } else { probe }),
                arc_m: s,
                leg,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::route::footprint::footprint_from_roof_mask;
    use crate::route::test_scenes::{in_l_house, roof_mask, scene};

    fn l_footprint() -> RoofFootprint {
        let (labels, aerial) = scene(0.0);
        footprint_from_roof_mask(&aerial, &roof_mask(&labels), &RouteConfig::default()).unwrap()
    }

    /// Index of the first waypoint of `leg` within `r` of `p`.
    fn first_near(route: &FootprintRoute, p: Vec2, r: f32) -> Option<usize> {
        route
            .waypoints
            .iter()
            .position(|w| w.position.distance(p) < r)
    }

    #[test]
    fn the_route_goes_round_both_ways_door_side_first() {
        let f = l_footprint();
        let config = RouteConfig::default();
        // Descent spot in front (south) of the house's west wing; door on the
        // front of the east wing.
        let spot = Vec2::new(3.0, -4.0);
        let door = Vec2::new(10.0, 0.0);
        let r = footprint_route(&f, spot, Some(door), &config).unwrap();
        assert!(
            (r.entry - Vec2::new(3.0, -2.5)).length() < 0.3,
            "{}",
            r.entry
        );
        // East is counter-clockwise from the south side.
        assert_eq!(r.first_winding, Winding::CounterClockwise);
        let to_door = 7.0; // from x = 3 to x = 10 along y = -2.5
        assert!(
            (r.first_leg_m - (to_door + config.door_overshoot_m)).abs() < 0.5,
            "{}",
            r.first_leg_m
        );
        assert!((r.first_leg_m + r.second_leg_m - f.offset.perimeter()).abs() < 1e-3);
        // The door's stretch of outline comes before the west side.
        let at_door = first_near(&r, Vec2::new(10.0, -2.5), 0.6).unwrap();
        let west = first_near(&r, Vec2::new(-2.5, 6.0), 0.6).unwrap();
        assert!(at_door < west);
        assert_eq!(r.waypoints[at_door].leg, RouteLeg::First);
        assert_eq!(r.waypoints[west].leg, RouteLeg::Second);
        // Both ways: the legs are in order, and together they pass every
        // side of the L, the back of both wings and the inner corner too.
        let legs: Vec<RouteLeg> = r.waypoints.iter().map(|w| w.leg).collect();
        assert!(
            legs.windows(2).all(|p| p[0] as u8 <= p[1] as u8),
            "{legs:?}"
        );
        for side in [
            (14.5, 3.0),
            (9.0, 8.5),
            (8.5, 9.0),
            (3.0, 14.5),
            (-2.5, 6.0),
            (3.0, -2.5),
        ] {
            let side = Vec2::new(side.0, side.1);
            assert!(
                first_near(&r, side, 0.8).is_some(),
                "side at {side} never passed"
            );
        }
        // Every waypoint keeps its clearance, looks at the house, and no two
        // consecutive ones are farther apart than the spacing.
        for w in &r.waypoints {
            assert!(!in_l_house(w.position));
            let d = f.outline.boundary_distance(w.position);
            assert!((d - 2.5).abs() < 0.4, "{}: {d}", w.position);
            let (_, nearest, _) = f.outline.project(w.position);
            let to_house = (nearest - w.position).normalize();
            assert!(
                w.toward_wall.dot(to_house) > 0.7,
                "{} looks away",
                w.position
            );
        }
        for p in r.waypoints.windows(2) {
            assert!(p[0].position.distance(p[1].position) <= config.waypoint_spacing_m + 1e-3);
        }
        // The return leg ends back at the entry before the second begins.
        let first_second = legs.iter().position(|&l| l == RouteLeg::Second).unwrap();
        assert!(r.waypoints[first_second - 1].position.distance(r.entry) < 1.01);
    }

    #[test]
    fn a_door_prior_to_the_west_turns_the_first_leg_clockwise() {
        let f = l_footprint();
        let r = footprint_route(
            &f,
            Vec2::new(3.0, -4.0),
            Some(Vec2::new(0.0, 4.0)),
            &RouteConfig::default(),
        )
        .unwrap();
        assert_eq!(r.first_winding, Winding::Clockwise);
        let west = first_near(&r, Vec2::new(-2.5, 4.0), 0.6).unwrap();
        let east = first_near(&r, Vec2::new(12.0, -2.5), 0.6).unwrap();
        assert!(west < east);
        // No prior: half each way, counter-clockwise first.
        let r = footprint_route(&f, Vec2::new(3.0, -4.0), None, &RouteConfig::default()).unwrap();
        assert_eq!(r.first_winding, Winding::CounterClockwise);
        assert!((r.first_leg_m - r.second_leg_m).abs() < 1e-3);
        // A prior farther than the whole way round: one leg, no return.
        let config = RouteConfig {
            door_overshoot_m: 1000.0,
            ..RouteConfig::default()
        };
        let r = footprint_route(
            &f,
            Vec2::new(3.0, -4.0),
            Some(Vec2::new(10.0, 0.0)),
            &config,
        )
        .unwrap();
        assert_eq!(r.second_leg_m, 0.0);
        assert!(r.waypoints.iter().all(|w| w.leg == RouteLeg::First));
        assert!(footprint_route(&f, Vec2::NAN, None, &config).is_err());
    }
}
