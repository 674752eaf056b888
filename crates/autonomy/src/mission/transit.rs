//! Transit: flying toward the descent region at constant altitude (Eq. 6).
//!
//! The drone moves along `v_drone = p_drone - c_descend` (the direction of
//! the latest plan, in the world frame), re-segments every
//! `TransitConfig::resegment_period_s`, and stops once the pixel under it is
//! the descent region, or once it has chased the region's centroid for
//! `TransitConfig::transit_patience_s`: the safe-spot search looks at the
//! whole region from wherever it is.
//!
//! For the front door the plan heads for its safe spot instead
//! (`MotionGoal::Spot`). Two walkways give two door priors of nearly equal
//! rank, and following whichever the latest image prefers flies back and
//! forth between them; so the transit counts, in the world frame, how many
//! images chose each spot (a spot within `SAME_SPOT_M` of one chosen before
//! is that one, seen again) and heads for the one most chose. One image's
//! outlier (the first, far view's) is outvoted. A spot that a later image
//! puts outside the region is struck off, and the safe-spot search keeps
//! the transit's spot only while its own image still finds it in the region
//! and clear (`MissionContext::transit_spot`).

use super::context::MissionContext;
use super::settle::Settle;
use super::{ActivePhase, PhaseBehaviour, Step, Tick, Transition};
use doorstep_core::{Command, Vec3};
use doorstep_planning::descent::{DescentPlan, MotionGoal};

/// The largest vertical speed used to hold the cruise height (m/s).
const CRUISE_HOLD_MAX_VZ_MPS: f32 = 0.3;
/// A later image's spot within this of an earlier one is the same spot (m):
/// the far view's parallax moves a spot by about a metre from 25 m.
const SAME_SPOT_M: f32 = 2.0;
/// A spot within this of a later image's descent region (m) is still in
/// it: a far view's parallax.
const HELD_REGION_TOLERANCE_M: f32 = 1.0;
/// Within this of the spot it heads for (horizontally, m) the transit ends: the
/// flight to the spot takes over from the image taken here.
const AT_SPOT_M: f32 = 1.5;

/// The Transit phase: where it is heading.
#[derive(Debug, Clone, PartialEq)]
pub struct Transit {
    direction: Vec3,
    /// The front door's safe spots the images chose (world, estimated, the
    /// latest sighting), with how many images chose each, in the order
    /// first seen.
    spots: Vec<(Vec3, u32)>,
}

impl Transit {
    /// Heading along `direction` (world, horizontal unit vector).
    pub fn toward(direction: Vec3) -> Self {
        Self {
            direction,
            spots: Vec::new(),
        }
    }

    /// The spot most images chose (the first seen of a tie).
    fn spot(&self) -> Option<Vec3> {
        let mut best: Option<(Vec3, u32)> = None;
        for &(p, n) in &self.spots {
            if best.is_none_or(|(_, m)| n > m) {
                best = Some((p, n));
            }
        }
        best.map(|(p, _)| p)
    }

    /// Heading as `plan` says, from `here`: toward its spot when it heads
    /// for one, else along its direction in the world (`direction`).
    pub fn from_plan(plan: &DescentPlan, direction: Vec3, here: Vec3) -> Self {
        let mut t = Self::toward(direction);
        t.update(plan, direction, here);
        t
    }

    /// Counts a new plan's spot, and heads for the spot most images chose
    /// (along `direction` when none has).
    fn update(&mut self, plan: &DescentPlan, direction: Vec3, here: Vec3) {
        let seen = match (&plan.motion, plan.safe_spot()) {
            (Some(m), Ok(s)) if m.goal == MotionGoal::Spot => Some(s.ground_world_est),
            _ => None,
        };
        if let Some(new) = seen {
            match self
                .spots
                .iter_mut()
                .find(|(p, _)| horizontal(new - *p).length() <= SAME_SPOT_M)
            {
                Some((p, n)) => {
                    *p = new;
                    *n += 1;
                }
                None => self.spots.push((new, 1)),
            }
        }
        self.direction = match self.spot() {
            Some(goal) => horizontal(goal - here).normalize_or_zero(),
            None => direction,
        };
    }

    /// Whether the drone is within `AT_SPOT_M` of the spot it heads for.
    fn at_spot(&self, here: Vec3) -> bool {
        self.spot()
            .is_some_and(|s| horizontal(s - here).length() < AT_SPOT_M)
    }

    /// The current heading.
    #[cfg(test)]
    pub fn direction(&self) -> Vec3 {
        self.direction
    }
}

impl PhaseBehaviour for Transit {
    fn on_active(&mut self, ctx: &mut MissionContext, tick: &mut Tick<'_>) -> Step {
        let cfg = ctx.config.transit.clone();
        if tick.in_phase_s > cfg.max_transit_s {
            let reason = format!(
                "did not reach the {} region within {:.0} s",
                ctx.target, cfg.max_transit_s
            );
            return Step::then(Command::Hover, Transition::Fail(reason));
        }
        let mut next = Transition::Stay;
        if tick.now - ctx.last_perception_s >= cfg.resegment_period_s {
            match ctx.perceive(tick.now, tick.sensors, false) {
                Some(plan) if plan.region.area_px == 0 => {
                    let detail = ctx.no_region_detail(&plan);
                    let hold = Transition::Hold {
                        detail,
                        snapshot: false,
                    };
                    return Step::then(Command::Hover, hold);
                }
                Some(plan) => {
                    // A spot this image puts outside the region (a far
                    // view's spot on another lot's paving) is struck off.
                    if let Some(last) = &ctx.last {
                        self.spots
                            .retain(|(p, _)| last.region_near(*p, HELD_REGION_TOLERANCE_M));
                    }
                    let direction = ctx.latest_direction(&plan);
                    self.update(&plan, direction, tick.p());
                    if ctx.at_region(&plan)
                        || self.at_spot(tick.p())
                        || tick.in_phase_s > cfg.transit_patience_s
                    {
                        ctx.transit_spot = self.spot();
                        return Step::then(
                            Command::Hover,
                            Transition::To(ActivePhase::Settle(Settle)),
                        );
                    }
                }
                // A failure is retried at the next period; the velocity
                // command of this step still goes out.
                None => {
                    if let Some(reason) = ctx.too_many_failures() {
                        next = Transition::Fail(reason);
                    }
                }
            }
        }
        let vz = (ctx.cruise_z - tick.p().z).clamp(-CRUISE_HOLD_MAX_VZ_MPS, CRUISE_HOLD_MAX_VZ_MPS);
        let v = self.direction * ctx.config.cruise_speed_mps;
        Step::then(
            Command::Velocity {
                v_world: Vec3::new(v.x, v.y, vz),
                yaw_rate: 0.0,
            },
            next,
        )
    }
}

/// `v` with its vertical part dropped.
fn horizontal(v: Vec3) -> Vec3 {
    Vec3::new(v.x, v.y, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::testing::{FakeSensors, context};
    use doorstep_core::DeliveryTarget;

    #[test]
    fn it_flies_at_cruise_speed_holding_its_height_and_stops_over_the_region() {
        let mut ctx = context(DeliveryTarget::BackYard);
        ctx.cruise_z = 25.0;
        // Over the roof, a little low: it flies south (the back yard) and up.
        let mut sensors = FakeSensors::at(Vec3::new(0.0, 0.0, 24.0));
        let mut t = Transit::toward(Vec3::new(0.0, -1.0, 0.0));
        let step = t.on_active(&mut ctx, &mut sensors.tick(0.0));
        assert_eq!(step.next, Transition::Stay);
        let Command::Velocity { v_world, .. } = step.command else {
            panic!("expected a velocity command, got {:?}", step.command);
        };
        assert!(v_world.y < -0.4 && v_world.z > 0.0, "{v_world:?}");
        assert!((v_world.truncate().length() - 0.5).abs() < 1e-3);
        // Over the back lawn, it settles.
        let mut sensors = FakeSensors::at(Vec3::new(0.0, -12.0, 25.0));
        let step = t.on_active(&mut ctx, &mut sensors.tick(1.0));
        assert!(
            matches!(step.next, Transition::To(ActivePhase::Settle(_))),
            "{:?}",
            step.next
        );
    }

    #[test]
    fn the_front_door_transit_heads_for_the_spot_most_images_chose() {
        let mut ctx = context(DeliveryTarget::FrontDoor);
        let here = Vec3::new(0.0, 0.0, 25.0);
        let mut sensors = FakeSensors::at(here);
        let plan = ctx.perceive(0.0, &mut sensors, false).unwrap();
        let spot = plan.safe_spot().unwrap().ground_world_est;
        let toward = |s: Vec3| horizontal(s - here).normalize();
        let heads_for = |t: &Transit, s: Vec3| t.direction().dot(toward(s)) > 0.999;
        let mut t = Transit::from_plan(&plan, ctx.latest_direction(&plan), here);
        assert!(heads_for(&t, spot), "{:?}", t.direction());
        // Another image prefers a spot 4 m away (the other walkway): a tie,
        // and the first seen is kept.
        let elsewhere = |d: Vec3| {
            let mut p = plan.clone();
            if let Ok(s) = &mut p.safe_spot {
                s.ground_world_est += d;
            }
            p
        };
        // Farther up the driveway, still in the region.
        let up = Vec3::new(0.0, 4.0, 0.0);
        let other = spot + up;
        t.update(&elsewhere(up), Vec3::X, here);
        assert!(heads_for(&t, spot), "{:?}", t.direction());
        // The first spot seen again half a metre off: two votes, there now.
        let half = Vec3::new(0.0, -0.5, 0.0);
        let moved = spot + half;
        t.update(&elsewhere(half), Vec3::X, here);
        assert!(heads_for(&t, moved), "{:?}", t.direction());
        // Two more for the other: it has most.
        t.update(&elsewhere(up), Vec3::X, here);
        assert!(
            heads_for(&t, moved),
            "a tie keeps the first: {:?}",
            t.direction()
        );
        t.update(&elsewhere(up), Vec3::X, here);
        assert!(heads_for(&t, other), "{:?}", t.direction());
        // Near it the transit ends and hands it to the safe-spot search.
        let mut sensors = FakeSensors::at(Vec3::new(other.x + 1.0, other.y, 25.0));
        let step = t.on_active(&mut ctx, &mut sensors.tick(2.0));
        assert!(
            matches!(step.next, Transition::To(ActivePhase::Settle(_))),
            "{:?}",
            step.next
        );
        assert_eq!(ctx.transit_spot, Some(other));
    }

    #[test]
    fn a_transit_that_takes_too_long_fails_with_the_region_named() {
        let mut ctx = context(DeliveryTarget::BackYard);
        let mut sensors = FakeSensors::at_height(25.0);
        let mut t = Transit::toward(Vec3::Y);
        let step = t.on_active(&mut ctx, &mut sensors.tick_at(500.0, 121.0));
        match step.next {
            Transition::Fail(r) => assert!(r.contains("back-yard region within 120 s"), "{r}"),
            other => panic!("expected a failure, got {other:?}"),
        }
    }
}
