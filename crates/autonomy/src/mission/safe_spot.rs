//! SafeSpot: finding where to descend (Sec. IV-A, "Safe Descending").
//!
//! Over the descent region, the range finder gives the height for Eq. 7's
//! back-projection; the clearance map (the distance of every ground pixel to
//! the nearest roof or obstacle pixel, obstacles standing up to their class's
//! height) gives the spot at least `DescentConfig::clearance_m` (2.5 m) from
//! everything, nearest the house's footprint. Found: fly to it. Not found,
//! but close (a near miss, `SafeSpotConfig::near_miss_clearance_m`): look
//! again from straight above the best point. Otherwise hold: the mission
//! never guesses.

use super::context::MissionContext;
use super::move_to_spot::MoveToSpot;
use super::reposition::Reposition;
use super::{ActivePhase, PhaseBehaviour, Step, Tick, Transition};
use doorstep_core::{Command, Vec3};
use doorstep_planning::descent::DescentPlan;

/// A near miss's best point counts as "already above" within this many
/// position tolerances.
const ABOVE_TOLERANCES: f32 = 5.0;

/// The SafeSpot phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafeSpot;

impl PhaseBehaviour for SafeSpot {
    fn on_active(&mut self, ctx: &mut MissionContext, tick: &mut Tick<'_>) -> Step {
        let Some(plan) = ctx.perceive(tick.now, tick.sensors, true) else {
            return match ctx.too_many_failures() {
                Some(reason) => Step::then(Command::Hover, Transition::Fail(reason)),
                None => Step::stay(Command::Hover),
            };
        };
        let next = match plan.safe_spot() {
            Ok(spot) => {
                ctx.keep_snapshot("safe-spot");
                ctx.spot_view = ctx.last.clone();
                let (ground, clearance) =
                    held_spot(ctx, &plan).unwrap_or((spot.ground_world_est, spot.clearance_m));
                ctx.choose_spot(tick.now, ground, clearance);
                Transition::To(ActivePhase::MoveToSpot(MoveToSpot))
            }
            Err(e) => match near_miss_point(ctx, &plan, tick.p()) {
                Some(g) => {
                    ctx.keep_snapshot("near-miss");
                    ctx.near_miss_looks += 1;
                    Transition::To(ActivePhase::Reposition(Reposition::over(g)))
                }
                None => Transition::Hold {
                    detail: e.to_string(),
                    snapshot: true,
                },
            },
        };
        Step::then(Command::Hover, next)
    }
}

/// The spot the transit headed for, with its clearance in `plan`, when this
/// image (the latest) still finds it in the descent region (within
/// `ConfirmConfig::retarget_region_tolerance_m`, as a re-target) and the
/// clearance there: a spot of nearly equal rank elsewhere (the other of two
/// walkways) is not worth the flight across. A spot chosen far off, that
/// this nearer view puts outside the region (another lot's paving), is not
/// kept.
fn held_spot(ctx: &MissionContext, plan: &DescentPlan) -> Option<(Vec3, f32)> {
    let held = ctx.transit_spot?;
    let tolerance_m = ctx.config.confirm.retarget_region_tolerance_m;
    let in_region = ctx.last.as_ref()?.region_near(held, tolerance_m);
    let clearance = ctx.clearance_at(plan, held)?;
    (in_region && clearance >= ctx.config.descent.clearance_m).then_some((held, clearance))
}

/// Where to search again from after a search found no spot: the best point
/// of the region, when its clearance came close, looks remain, and the drone
/// is not above it already.
fn near_miss_point(ctx: &MissionContext, plan: &DescentPlan, p_drone: Vec3) -> Option<Vec3> {
    let cfg = &ctx.config.safe_spot;
    let miss = plan.safe_spot.as_ref().err()?;
    let g = miss.best_ground_world_est?;
    let off = Vec3::new(g.x - p_drone.x, g.y - p_drone.y, 0.0).length();
    (ctx.near_miss_looks < cfg.near_miss_looks
        && miss.best_clearance_m >= cfg.near_miss_clearance_m
        && off > ctx.config.position_tolerance_m * ABOVE_TOLERANCES)
        .then_some(g)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::MissionConfig;
    use crate::mission::testing::{FakeSensors, context, context_with};
    use doorstep_core::DeliveryTarget;

    #[test]
    fn a_spot_in_the_back_yard_is_chosen_clear_of_roof_and_fence() {
        let mut ctx = context(DeliveryTarget::BackYard);
        let mut sensors = FakeSensors::at(Vec3::new(0.0, -12.0, 25.0));
        let step = SafeSpot.on_active(&mut ctx, &mut sensors.tick(0.0));
        assert_eq!(
            step.next,
            Transition::To(ActivePhase::MoveToSpot(MoveToSpot))
        );
        let spot = ctx.spot.expect("a spot is chosen").ground;
        // Behind the house (y < -5), 2.5 m from the roof and the back fence.
        assert!(spot.y <= -7.4 && spot.y >= -17.6, "{spot:?}");
        assert!(ctx.spot_view.is_some());
    }

    #[test]
    fn the_transit_s_spot_is_kept_while_this_image_finds_it_clear() {
        let choose = |held: Vec3| {
            let mut ctx = context(DeliveryTarget::FrontDoor);
            ctx.transit_spot = Some(held);
            let mut sensors = FakeSensors::at(Vec3::new(3.5, 9.0, 25.0));
            let step = SafeSpot.on_active(&mut ctx, &mut sensors.tick(0.0));
            assert_eq!(
                step.next,
                Transition::To(ActivePhase::MoveToSpot(MoveToSpot))
            );
            ctx.spot.expect("a spot is chosen").ground
        };
        // On the driveway 7 m from the roof: clear, kept.
        let clear = Vec3::new(3.5, 12.0, 0.0);
        assert_eq!(choose(clear), clear);
        // 1 m from the roof: not clear, this image's own spot instead.
        let tight = Vec3::new(3.5, 6.0, 0.0);
        let own = choose(tight);
        assert!(own.y >= 7.4, "{own:?}");
    }

    #[test]
    fn a_region_with_no_room_looks_again_once_then_holds_and_says_why() {
        // A clearance no lawn here offers.
        let mut config = MissionConfig::default();
        config.descent.clearance_m = 30.0;
        let mut ctx = context_with(DeliveryTarget::BackYard, config);
        let mut sensors = FakeSensors::at(Vec3::new(0.0, -12.0, 25.0));
        // Its best point is a near miss away from the drone: look from there.
        let next = SafeSpot.on_active(&mut ctx, &mut sensors.tick(0.0)).next;
        let Transition::To(ActivePhase::Reposition(_)) = next else {
            panic!("expected a second look, got {next:?}");
        };
        assert_eq!(ctx.near_miss_looks, 1);
        // The one second look is spent: the next miss holds.
        match SafeSpot.on_active(&mut ctx, &mut sensors.tick(1.0)).next {
            Transition::Hold { detail, snapshot } => {
                assert!(snapshot);
                assert!(!detail.is_empty());
            }
            other => panic!("expected a hold, got {other:?}"),
        }
        assert!(ctx.spot.is_none());
    }
}
