//! A door prior at the garage door: the route goes round the garage's side
//! first.
//!
//! The door prior from above is where a narrow paved strip meets the house
//! (`doorstep_planning::descent::door_prior`). Where the front door is on
//! the side wall past the garage, the strip it finds is often the
//! driveway's edge beside a parked car, at the garage door, and the route's
//! first leg then goes the wrong way round. The search at the hover point
//! faces the prior, so when no front door is fixed there but the detector
//! sees a garage door at the prior (in at least [`MIN_GARAGE_SIGHTINGS`]
//! frames, within [`GARAGE_AT_PRIOR_M`]), the garage door is what the prior
//! found. A walkway that leaves the driveway to a door runs up beside the
//! garage, so the route's first leg goes the way along the roof outline
//! that leads away from the house's middle past the garage door, to a point
//! [`PAST_GARAGE_ARC_M`] round it: past the garage's outer corner and along
//! its side, where such a door is. The route's overshoot and its second leg
//! still cover the rest of the house when the door is not there.
//!
//! The garage door's sightings also veto a "door" on it: the learned
//! detector calls part of a garage door a door now and then, in two
//! frames running, and a point that lies within the garage door's own
//! width of its centre ([`DoorStage::on_garage_door`]) is that, not the
//! front door. A fix that later sightings put on a garage door is dropped
//! and the route taken up again.

use super::DoorStage;
use doorstep_core::{Vec2, Vec3};
use doorstep_planning::route::Polygon;

/// A garage door's point this near the door prior (m, x-y) is the one the
/// prior found: half a double garage door's width and stereo's error at
/// the 5-8 m the search sees it from.
pub const GARAGE_AT_PRIOR_M: f32 = 3.0;

/// A garage door seen this far or nearer (m, median depth of its box) is
/// placed; beyond, stereo's depth error is metres.
pub const GARAGE_RANGE_M: f32 = 12.0;

/// Garage door sightings at the prior needed: one box in one frame may be
/// anything.
pub const MIN_GARAGE_SIGHTINGS: usize = 2;

/// A garage door seen this near or nearer (m) vetoes a door on it: stereo
/// places its box's centre within a few decimetres along the wall there.
pub const GARAGE_VETO_RANGE_M: f32 = super::shape::MAX_RANGE_M;

/// A door point this far from a garage door's centre, as a fraction of the
/// garage door's half-width, lies on it. Short of 1: a front door beside
/// the garage stands at least its own half-width (0.45 m) past the garage
/// door's edge, and the box's width seen at a slant is less than the door's.
pub const GARAGE_COVER_FRACTION: f32 = 0.8;

/// One garage door box, placed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GarageSighting {
    /// The box centre at its median depth (estimated world frame).
    pub point: Vec3,
    /// That median depth (m).
    pub depth_m: f32,
    /// Half the box's width at that depth (m): the garage door's half-width
    /// as far as the box shows it.
    pub half_width_m: f32,
}

/// How far round the roof outline past the garage door the route's first
/// leg aims (m): half a garage's width (1.7-3.4 m) to its outer corner,
/// then most of the way along its 6-7 m side; the route flies on past it
/// by its overshoot.
pub const PAST_GARAGE_ARC_M: f32 = 8.0;

impl DoorStage {
    /// Keeps a garage door box's sighting seen within [`GARAGE_RANGE_M`].
    pub(super) fn note_garage_sighting(&mut self, sighting: GarageSighting) {
        if sighting.point.is_finite()
            && sighting.half_width_m.is_finite()
            && sighting.depth_m <= GARAGE_RANGE_M
        {
            self.garage_sightings.push(sighting);
        }
    }

    /// The garage door that `p` (a door's point, estimated world frame)
    /// lies on, if one was seen there: the median centre of the sightings
    /// within [`GARAGE_VETO_RANGE_M`] whose [`GARAGE_COVER_FRACTION`] of
    /// the half-width reaches `p` (x-y), when there are at least
    /// [`MIN_GARAGE_SIGHTINGS`].
    pub fn on_garage_door(&self, p: Vec3) -> Option<Vec2> {
        let covering: Vec<Vec2> = self
            .garage_sightings
            .iter()
            .filter(|g| {
                g.depth_m <= GARAGE_VETO_RANGE_M
                    && g.point.truncate().distance(p.truncate())
                        <= GARAGE_COVER_FRACTION * g.half_width_m
            })
            .map(|g| g.point.truncate())
            .collect();
        if covering.len() < MIN_GARAGE_SIGHTINGS {
            return None;
        }
        super::super::context::median_point(&covering)
    }

    /// The garage door the door prior found, if the detector saw one there
    /// (see the module docs): the median of the sightings within
    /// [`GARAGE_AT_PRIOR_M`] of the prior.
    pub fn garage_at_prior(&self) -> Option<Vec2> {
        let points: Vec<Vec3> = self.garage_sightings.iter().map(|g| g.point).collect();
        super::super::context::median_near(
            &points,
            self.door_prior?,
            GARAGE_AT_PRIOR_M,
            MIN_GARAGE_SIGHTINGS,
        )
    }

    /// Where the route's first leg goes: past the garage when the prior
    /// found the garage door, else the prior itself.
    pub fn route_prior(&self) -> Option<Vec2> {
        match self.garage_at_prior() {
            Some(garage) => Some(past_the_garage(
                &self.footprint.outline,
                garage,
                self.house_center(),
            )),
            None => self.door_prior,
        }
    }
}

/// The point of `outline` [`PAST_GARAGE_ARC_M`] round from the point
/// nearest `garage`, going the way that leads away from `center` (the
/// house's middle) along the wall there.
pub fn past_the_garage(outline: &Polygon, garage: Vec2, center: Vec2) -> Vec2 {
    let (s, q, _) = outline.project(garage);
    let along = outline.tangent_at(s);
    let ahead = if (q - center).dot(along) >= 0.0 {
        PAST_GARAGE_ARC_M
    } else {
        -PAST_GARAGE_ARC_M
    };
    outline.point_at(s + ahead)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An L from above: the house 10 m wide (x 0..10) and 12 m deep
    /// (y -12..0, the street at +y), and the garage, 4 m wide and 6 m deep,
    /// standing out 3 m in front of it on the east (x 6..10, y 0..3).
    fn house_and_garage() -> Polygon {
        Polygon::new(vec![
            Vec2::new(0.0, -12.0),
            Vec2::new(10.0, -12.0),
            Vec2::new(10.0, 3.0),
            Vec2::new(6.0, 3.0),
            Vec2::new(6.0, 0.0),
            Vec2::new(0.0, 0.0),
        ])
        .unwrap()
    }

    /// A single garage door's box (2.4 m wide) placed at `point`, `depth_m`
    /// away.
    fn sighting(point: Vec3, depth_m: f32) -> GarageSighting {
        GarageSighting {
            point,
            depth_m,
            half_width_m: 1.2,
        }
    }

    #[test]
    fn a_door_on_a_garage_door_seen_twice_is_vetoed_and_one_beside_it_is_not() {
        let mut ctx = crate::mission::testing::door_context();
        ctx.ensure_door_stage().unwrap();
        let stage = ctx.door.as_mut().unwrap();
        let garage = Vec3::new(8.0, 3.2, 1.1);
        let on_it = Vec3::new(8.5, 3.3, 1.0);
        // A front door beside it: its centre 0.45 m past the garage
        // door's edge, 1.65 m from the garage door's centre.
        let beside = Vec3::new(8.0 - 1.65, 3.2, 1.0);
        stage.note_garage_sighting(sighting(garage, 5.0));
        assert_eq!(
            stage.on_garage_door(on_it),
            None,
            "one sighting is not enough"
        );
        stage.note_garage_sighting(sighting(garage + Vec3::new(0.1, -0.1, 0.0), 4.5));
        let on = stage.on_garage_door(on_it).expect("on the garage door");
        assert!(on.distance(garage.truncate()) < 0.2, "{on}");
        assert_eq!(stage.on_garage_door(beside), None);
        // Sightings beyond stereo's range for a door do not veto.
        let far = Vec3::new(-4.0, 3.2, 1.1);
        stage.note_garage_sighting(sighting(far, GARAGE_VETO_RANGE_M + 1.0));
        stage.note_garage_sighting(sighting(far, GARAGE_VETO_RANGE_M + 2.0));
        assert_eq!(stage.on_garage_door(far), None);
    }

    #[test]
    fn past_the_garage_is_round_its_outer_corner_and_along_its_side() {
        let outline = house_and_garage();
        let center = Vec2::new(5.0, -6.0);
        // The garage door's middle, on the garage's front wall.
        let p = past_the_garage(&outline, Vec2::new(8.0, 3.2), center);
        // 2 m to the outer corner (10, 3), then 6 m down the east side.
        assert!(p.distance(Vec2::new(10.0, -3.0)) < 0.05, "{p}");
    }

    #[test]
    fn the_route_prior_moves_past_the_garage_only_when_a_garage_door_is_seen_at_the_prior() {
        let mut ctx = crate::mission::testing::door_context();
        ctx.ensure_door_stage().unwrap();
        let stage = ctx.door.as_mut().unwrap();
        let outline = stage.footprint.outline.clone();
        // The prior on the roof outline's edge nearest the spot.
        let prior = outline.project(Vec2::new(3.5, 9.0)).1;
        stage.door_prior = Some(prior);
        assert_eq!(stage.route_prior(), Some(prior), "no garage door seen");
        // One sighting at the prior is not enough; one 6 m off is another's.
        stage.note_garage_sighting(sighting(prior.extend(1.0) + Vec3::new(0.5, 0.0, 0.0), 6.0));
        stage.note_garage_sighting(sighting(prior.extend(1.0) + Vec3::new(6.0, 0.0, 0.0), 6.0));
        assert_eq!(stage.route_prior(), Some(prior));
        // Too far to place: not kept.
        stage.note_garage_sighting(sighting(prior.extend(1.0), GARAGE_RANGE_M + 1.0));
        assert_eq!(stage.garage_sightings.len(), 2);
        stage.note_garage_sighting(sighting(prior.extend(1.0) + Vec3::new(-0.3, 0.2, 0.0), 5.0));
        let moved = stage.route_prior().expect("a prior");
        let garage = stage.garage_at_prior().expect("two sightings at the prior");
        assert!(garage.distance(prior) < 0.6, "{garage}");
        assert_eq!(
            moved,
            past_the_garage(&outline, garage, stage.house_center())
        );
        let (s_prior, _, _) = outline.project(prior);
        let (s_moved, _, d) = outline.project(moved);
        let round = (s_moved - s_prior).rem_euclid(outline.perimeter());
        let round = round.min(outline.perimeter() - round);
        assert!(d < 1e-3, "on the outline");
        assert!(
            (round - PAST_GARAGE_ARC_M).abs() < 1.0,
            "{round} m round the outline from the prior"
        );
    }

    #[test]
    fn a_garage_on_the_west_sends_the_route_round_the_west_side() {
        // The same house mirrored: the garage at x 0..4.
        let outline = Polygon::new(vec![
            Vec2::new(0.0, -12.0),
            Vec2::new(10.0, -12.0),
            Vec2::new(10.0, 0.0),
            Vec2::new(4.0, 0.0),
            Vec2::new(4.0, 3.0),
            Vec2::new(0.0, 3.0),
        ])
        .unwrap();
        let p = past_the_garage(&outline, Vec2::new(2.0, 3.2), Vec2::new(5.0, -6.0));
        assert!(p.distance(Vec2::new(0.0, -3.0)) < 0.05, "{p}");
    }
}
