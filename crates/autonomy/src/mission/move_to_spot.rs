//! MoveToSpot: flying to the spot at cruise height, and confirming it from
//! straight above before any descent.
//!
//! The spot was chosen in an image taken from beside it, where obstacles
//! that stand up (a tree canopy, a roof edge) are seen displaced away from
//! the image centre by parallax, and the flat-ground back-projection (Eq. 7)
//! puts them too far from the spot: from 27 m, a canopy 7 m up looks 35 %
//! farther out than its edge is. Straight above the spot the parallax
//! vanishes, so the spot is only descended to once an image taken over it
//! shows the required clearance there. A look that finds it clear may still
//! nudge the spot toward a better one nearby (`ConfirmConfig`); one that
//! finds it unsafe re-targets to that image's safe spot (confirmed in turn
//! on arrival) when it lies in the region as planned where the spot was
//! chosen, and holds otherwise. Without a confirmation within
//! `ConfirmConfig::max_spot_refinements` looks the mission holds: it never
//! descends on a spot it saw as unsafe.

use super::context::MissionContext;
use super::descend::Descend;
use super::{ActivePhase, PhaseBehaviour, Step, Tick, Transition};
use doorstep_core::{Command, Vec3};
use doorstep_planning::descent::RegionKind;

/// The MoveToSpot phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoveToSpot;

impl PhaseBehaviour for MoveToSpot {
    fn on_active(&mut self, ctx: &mut MissionContext, tick: &mut Tick<'_>) -> Step {
        let Some(spot) = ctx.spot else {
            let reason = "no spot to fly to (internal)".to_string();
            return Step::then(Command::Hover, Transition::Fail(reason));
        };
        let goal = Vec3::new(spot.ground.x, spot.ground.y, ctx.cruise_z);
        if tick.arrived(ctx, goal) {
            return confirm(ctx, tick, spot.ground, goal);
        }
        Step::stay(Command::Position {
            p_world: goal,
            yaw: tick.yaw(),
        })
    }
}

/// Over the spot at cruise height: descend if it is confirmed, else look.
fn confirm(ctx: &mut MissionContext, tick: &mut Tick<'_>, spot: Vec3, goal: Vec3) -> Step {
    let yaw = tick.yaw();
    let stay_at = |p: Vec3| Command::Position { p_world: p, yaw };
    let descend = Transition::To(ActivePhase::Descend(Descend::default()));
    if ctx.spot.is_some_and(|s| s.verified) {
        return Step::then(stay_at(goal), descend);
    }
    let cfg = ctx.config.confirm.clone();
    if ctx.spot_refinements >= cfg.max_spot_refinements {
        let detail = format!(
            "the spot at ({:.1}, {:.1}) could not be confirmed clear from straight above \
             in {} looks: hover and report, do not descend",
            spot.x, spot.y, ctx.spot_refinements
        );
        return hold(detail);
    }
    ctx.spot_refinements += 1;
    let Some(plan) = ctx.perceive(tick.now, tick.sensors, true) else {
        return match ctx.too_many_failures() {
            Some(reason) => Step::then(stay_at(goal), Transition::Fail(reason)),
            None => Step::stay(stay_at(goal)),
        };
    };
    let required = ctx.config.descent.clearance_m;
    let here = ctx.clearance_at(&plan, spot);
    let candidate = plan
        .safe_spot()
        .ok()
        .map(|s| (s.ground_world_est, s.clearance_m));
    let flat = |a: Vec3| Vec3::new(a.x, a.y, 0.0);
    if here.is_some_and(|c| c >= required) {
        if let Some((g, c)) = candidate {
            let moved = (flat(g) - flat(spot)).length();
            if (cfg.spot_refinement_m..=cfg.spot_refinement_max_m).contains(&moved) {
                // Seen at most `spot_refinement_max_m` from straight below,
                // in this image: clear, with little parallax.
                ctx.choose_spot(tick.now, g, c);
                mark_verified(ctx);
                return Step::stay(stay_at(Vec3::new(g.x, g.y, ctx.cruise_z)));
            }
        }
        mark_verified(ctx);
        return Step::then(stay_at(goal), descend);
    }
    match candidate {
        Some((g, _))
            if cfg.retarget_within_region && in_spot_view_region(ctx, g) == Some(false) =>
        {
            hold(format!(
                "the spot at ({:.1}, {:.1}) is not clear seen from straight above, and the \
                 best spot seen from there, ({:.1}, {:.1}, {:.1} m away), lies outside the \
                 {} region as planned where the spot was chosen: hover and report, do not descend",
                spot.x,
                spot.y,
                g.x,
                g.y,
                (flat(g) - flat(spot)).length(),
                RegionKind::for_target(ctx.target).name(),
            ))
        }
        Some((g, c)) => {
            ctx.keep_snapshot("safe-spot-retarget");
            ctx.choose_spot(tick.now, g, c);
            Step::stay(stay_at(Vec3::new(g.x, g.y, ctx.cruise_z)))
        }
        None => hold(match plan.safe_spot() {
            Err(e) => format!("seen from above the spot, {e}"),
            Ok(_) => "no safe spot seen from above the spot".into(),
        }),
    }
}

fn hold(detail: String) -> Step {
    Step::then(
        Command::Hover,
        Transition::Hold {
            detail,
            snapshot: true,
        },
    )
}

fn mark_verified(ctx: &mut MissionContext) {
    if let Some(s) = &mut ctx.spot {
        s.verified = true;
    }
}

/// Whether world point `p` lies in the descent region of the image the spot
/// was chosen in, or within `ConfirmConfig::retarget_region_tolerance_m` of
/// it: `Some(false)` also when that image did not see `p`; `None` without
/// such an image.
fn in_spot_view_region(ctx: &MissionContext, p: Vec3) -> Option<bool> {
    let view = ctx.spot_view.as_ref()?;
    Some(view.region_near(p, ctx.config.confirm.retarget_region_tolerance_m))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::safe_spot::SafeSpot;
    use crate::mission::testing::{FakeSensors, context};
    use doorstep_core::DeliveryTarget;

    /// A context with the back-yard spot chosen from over the back lawn.
    fn chosen() -> (crate::mission::MissionContext, Vec3) {
        let mut ctx = context(DeliveryTarget::BackYard);
        ctx.cruise_z = 25.0;
        let mut sensors = FakeSensors::at(Vec3::new(0.0, -12.0, 25.0));
        SafeSpot.on_active(&mut ctx, &mut sensors.tick(0.0));
        let spot = ctx.spot.expect("a spot").ground;
        (ctx, spot)
    }

    #[test]
    fn it_flies_to_the_spot_then_confirms_it_from_above_and_descends() {
        let (mut ctx, spot) = chosen();
        let mut far = FakeSensors::at(Vec3::new(0.0, -12.0, 25.0));
        let step = MoveToSpot.on_active(&mut ctx, &mut far.tick(1.0));
        assert_eq!(step.next, Transition::Stay);
        assert!(
            matches!(step.command, Command::Position { p_world, .. } if (p_world.truncate() - spot.truncate()).length() < 1e-4)
        );
        // Over it: the exact labels show the room, so it is confirmed (and
        // perhaps nudged, then confirmed on arrival) and the descent begins.
        let mut next = Transition::Stay;
        for i in 0..4 {
            let s = ctx.spot.expect("still a spot").ground;
            let mut over = FakeSensors::at(Vec3::new(s.x, s.y, 25.0));
            next = MoveToSpot
                .on_active(&mut ctx, &mut over.tick(2.0 + i as f64))
                .next;
            if next != Transition::Stay {
                break;
            }
        }
        assert!(
            matches!(next, Transition::To(ActivePhase::Descend(_))),
            "{next:?}"
        );
        assert!(ctx.spot.is_some_and(|s| s.verified));
        assert!(ctx.spot_refinements >= 1);
    }

    #[test]
    fn a_spot_never_confirmed_holds_after_its_looks() {
        let (mut ctx, spot) = chosen();
        ctx.spot_refinements = ctx.config.confirm.max_spot_refinements;
        let mut over = FakeSensors::at(Vec3::new(spot.x, spot.y, 25.0));
        match MoveToSpot.on_active(&mut ctx, &mut over.tick(3.0)).next {
            Transition::Hold { detail, .. } => {
                assert!(detail.contains("could not be confirmed"), "{detail}");
            }
            other => panic!("expected a hold, got {other:?}"),
        }
    }

    #[test]
    fn a_point_far_outside_the_planned_region_is_not_in_it() {
        let (ctx, spot) = chosen();
        assert_eq!(in_spot_view_region(&ctx, spot), Some(true));
        // The street, in front of the house: not the back yard.
        assert_eq!(
            in_spot_view_region(&ctx, Vec3::new(0.0, 20.0, 0.0)),
            Some(false)
        );
    }
}
