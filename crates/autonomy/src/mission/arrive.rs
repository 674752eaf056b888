//! Arrive: the first look at the house from the GPS point (Sec. IV-A).
//!
//! The drone segments its down image, picks the recipient's roof (Eq. 1),
//! estimates the front (Eq. 2), splits the lawn (Eqs. 3-5) and finds the
//! descent region. Over the region already, it settles; otherwise it flies
//! toward it (Eq. 6). The altitude it arrived at is the cruise height for the
//! flight that follows; for the front door, no higher than
//! `TransitConfig::door_cruise_height_m`, so that the drone comes down while
//! it flies across.

use super::context::MissionContext;
use super::settle::Settle;
use super::transit::Transit;
use super::{ActivePhase, PhaseBehaviour, Step, Tick, Transition};
use doorstep_core::{Command, DeliveryTarget};

/// The Arrive phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arrive;

impl PhaseBehaviour for Arrive {
    fn on_active(&mut self, ctx: &mut MissionContext, tick: &mut Tick<'_>) -> Step {
        ctx.cruise_z = tick.p().z;
        if ctx.target == DeliveryTarget::FrontDoor {
            ctx.cruise_z = ctx.cruise_z.min(ctx.config.transit.door_cruise_height_m);
        }
        let Some(plan) = ctx.perceive(tick.now, tick.sensors, false) else {
            return match ctx.too_many_failures() {
                Some(reason) => Step::then(Command::Hover, Transition::Fail(reason)),
                None => Step::stay(Command::Hover),
            };
        };
        ctx.keep_snapshot("arrival");
        if plan.region.area_px == 0 {
            let detail = ctx.no_region_detail(&plan);
            return Step::then(
                Command::Hover,
                Transition::Hold {
                    detail,
                    snapshot: false,
                },
            );
        }
        let next = if ctx.at_region(&plan) {
            ActivePhase::Settle(Settle)
        } else {
            ActivePhase::Transit(Transit::from_plan(
                &plan,
                ctx.latest_direction(&plan),
                tick.p(),
            ))
        };
        Step::then(Command::Hover, Transition::To(next))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::testing::{FakeSensors, context, failing_context};
    use doorstep_core::DeliveryTarget;

    #[test]
    fn over_the_region_it_settles_and_elsewhere_it_flies_toward_it() {
        // The drone is over the roof: the back yard is behind it.
        let mut ctx = context(DeliveryTarget::BackYard);
        let mut sensors = FakeSensors::at_height(25.0);
        let step = Arrive.on_active(&mut ctx, &mut sensors.tick(0.0));
        match step.next {
            Transition::To(ActivePhase::Transit(t)) => {
                assert!(t.direction().length() > 0.9, "{:?}", t.direction());
            }
            other => panic!("expected a transit, got {other:?}"),
        }
        assert_eq!(step.command, Command::Hover);
        assert_eq!(ctx.cruise_z, 25.0);
        assert_eq!(ctx.trace.snapshots.first().map(|s| s.name), Some("arrival"));
    }

    #[test]
    fn the_front_door_cruises_no_higher_than_its_cruise_height() {
        for (start_z, cruise_z) in [(27.0, 20.0), (18.0, 18.0)] {
            let mut ctx = context(DeliveryTarget::FrontDoor);
            let mut sensors = FakeSensors::at_height(start_z);
            Arrive.on_active(&mut ctx, &mut sensors.tick(0.0));
            assert_eq!(ctx.cruise_z, cruise_z, "arrived at {start_z} m");
        }
        // A yard keeps the height it arrived at.
        let mut ctx = context(DeliveryTarget::FrontYard);
        let mut sensors = FakeSensors::at_height(27.0);
        Arrive.on_active(&mut ctx, &mut sensors.tick(0.0));
        assert_eq!(ctx.cruise_z, 27.0);
    }

    #[test]
    fn a_segmenter_that_keeps_failing_ends_the_mission() {
        let mut ctx = failing_context(DeliveryTarget::BackYard);
        let mut sensors = FakeSensors::at_height(25.0);
        for i in 0..2 {
            let step = Arrive.on_active(&mut ctx, &mut sensors.tick(i as f64));
            assert_eq!(step.next, Transition::Stay, "failure {i} is retried");
        }
        match Arrive.on_active(&mut ctx, &mut sensors.tick(2.0)).next {
            Transition::Fail(reason) => {
                assert!(reason.contains("3 perception failures"), "{reason}")
            }
            other => panic!("expected a failure, got {other:?}"),
        }
    }
}
