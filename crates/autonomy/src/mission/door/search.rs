//! DoorSearch: at the hover point in front of the house, yaw to each search
//! heading about the house's direction and look for the front door (the
//! paper's +-45 deg search).

use super::super::context::MissionContext;
use super::super::{ActivePhase, PhaseBehaviour, Step, Tick, Transition};
use super::approach::DoorApproach;
use super::follow::DoorFollow;
use doorstep_core::{Command, Vec3};

/// The DoorSearch phase: where it holds, and the next heading to look at.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DoorSearch {
    hold: Option<Vec3>,
    base_yaw: Option<f32>,
    next: usize,
}

/// `a - b` wrapped into (-pi, pi].
pub(crate) fn yaw_error(a: f32, b: f32) -> f32 {
    let d = (a - b).rem_euclid(std::f32::consts::TAU);
    if d > std::f32::consts::PI {
        d - std::f32::consts::TAU
    } else {
        d
    }
}

impl PhaseBehaviour for DoorSearch {
    fn on_active(&mut self, ctx: &mut MissionContext, tick: &mut Tick<'_>) -> Step {
        if let Err(reason) = ctx.ensure_door_stage() {
            return Step::then(Command::Hover, Transition::Fail(reason));
        }
        let hold = *self.hold.get_or_insert(tick.p());
        let Some(stage) = ctx.door.as_ref() else {
            return Step::then(
                Command::Hover,
                Transition::Fail("no door stage (internal)".into()),
            );
        };
        let to_house = stage.house_center() - hold.truncate();
        let base = *self
            .base_yaw
            .get_or_insert_with(|| to_house.y.atan2(to_house.x));
        let cfg = ctx.config.door.clone();
        if stage.door_found(&cfg) {
            return Step::then(
                Command::Hover,
                Transition::To(ActivePhase::DoorApproach(DoorApproach::default())),
            );
        }
        let Some(offset_deg) = cfg.search_yaws_deg.get(self.next).copied() else {
            // Every heading looked at: a door seen once is approached (the
            // approach goes on looking); none, the route round the house.
            let next = if stage.track.estimate().is_some() {
                ActivePhase::DoorApproach(DoorApproach::default())
            } else {
                ActivePhase::DoorFollow(DoorFollow::default())
            };
            return Step::then(Command::Hover, Transition::To(next));
        };
        let yaw = base + offset_deg.to_radians();
        let command = Command::Position { p_world: hold, yaw };
        let settled = yaw_error(tick.yaw(), yaw).abs() < cfg.yaw_tolerance_deg.to_radians()
            && tick.odo.velocity.length() < ctx.config.settle_speed_mps;
        if settled {
            self.next += 1;
            ctx.door_look(tick.now, tick.sensors);
        }
        Step::stay(command)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn yaw_errors_wrap_the_short_way_round() {
        let pi = std::f32::consts::PI;
        assert!((yaw_error(0.1, -0.1) - 0.2).abs() < 1e-6);
        assert!((yaw_error(pi - 0.1, -pi + 0.1) + 0.2).abs() < 1e-5);
        assert!((yaw_error(-pi + 0.1, pi - 0.1) - 0.2).abs() < 1e-5);
    }
}
