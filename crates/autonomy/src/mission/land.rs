//! Land: down from the hover height until the range finder says the gear
//! is on the ground and the drone has stopped; never onto something the
//! range finder reads standing under the drone (it fails and keeps the
//! package instead).

use super::context::MissionContext;
use super::release::Release;
use super::{ActivePhase, PhaseBehaviour, Step, Tick, Transition};
use doorstep_core::Command;

/// The Land phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Land;

/// The range finder may read this much less than the height over the
/// ground measured at the hover (m) before something counts as standing
/// under the drone: its noise (2 cm), the odometry's height drift, and a
/// kerb or a step.
pub const STANDING_UNDER_M: f32 = 0.3;

impl PhaseBehaviour for Land {
    fn on_active(&mut self, ctx: &mut MissionContext, tick: &mut Tick<'_>) -> Step {
        let range = tick.sensors.range_down().map(|r| r.distance_m).ok();
        // The ground's height was measured at the hover; a reading well
        // short of it is the top of something under the drone (a bush the
        // front camera never saw, below its view): it is not landed on.
        if let (Some(r), Some(ground_z)) = (range, ctx.hover_ground_z) {
            let above_ground = tick.p().z - ground_z;
            if r >= ctx.config.land.landed_range_m && r < above_ground - STANDING_UNDER_M {
                let reason = format!(
                    "something stands under the drone: the range finder reads {r:.2} m where \
                     the ground measured at the hover is {above_ground:.2} m down; not landing \
                     on it: hover and report, the package kept"
                );
                return Step::then(Command::Hover, Transition::Fail(reason));
            }
        }
        let landed = range.is_some_and(|r| r < ctx.config.land.landed_range_m)
            && tick.odo.velocity.length() < ctx.config.settle_speed_mps;
        if landed {
            return Step::then(Command::Land, Transition::To(ActivePhase::Release(Release)));
        }
        Step::stay(Command::Land)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::testing::{FakeSensors, context};
    use doorstep_core::{DeliveryTarget, Vec3};

    #[test]
    fn it_lands_until_the_range_finder_reads_the_ground() {
        let mut ctx = context(DeliveryTarget::BackYard);
        let mut air = FakeSensors::at(Vec3::new(0.0, -12.0, 1.0));
        assert_eq!(
            Land.on_active(&mut ctx, &mut air.tick(0.0)),
            Step::stay(Command::Land)
        );
        let mut down = FakeSensors::at(Vec3::new(0.0, -12.0, 0.1));
        let next = Land.on_active(&mut ctx, &mut down.tick(1.0)).next;
        assert_eq!(next, Transition::To(ActivePhase::Release(Release)));
        // A lost range finder never counts as landed.
        down.range_ok = false;
        assert_eq!(
            Land.on_active(&mut ctx, &mut down.tick(2.0)).next,
            Transition::Stay
        );
    }

    #[test]
    fn it_does_not_land_on_what_stands_under_it() {
        let mut ctx = context(DeliveryTarget::FrontDoor);
        ctx.hover_ground_z = Some(0.0);
        // 1.5 m up over open ground: down it goes.
        let mut open = FakeSensors::at(Vec3::new(0.0, -12.0, 1.5));
        assert_eq!(
            Land.on_active(&mut ctx, &mut open.tick(0.0)),
            Step::stay(Command::Land)
        );
        // The same height with a bush's top 0.8 m under the drone.
        let mut over_bush = FakeSensors::at(Vec3::new(0.0, -12.0, 1.5));
        over_bush.range_m = Some(0.8);
        let step = Land.on_active(&mut ctx, &mut over_bush.tick(1.0));
        assert_eq!(step.command, Command::Hover);
        assert!(
            matches!(&step.next, Transition::Fail(why) if why.contains("stands under")),
            "{:?}",
            step.next
        );
    }
}
