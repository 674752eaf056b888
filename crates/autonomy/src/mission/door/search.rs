//! DoorSearch: at the hover point in front of the house, yaw to each search
//! heading about the house's direction and look for the front door (the
//! paper's +-45 deg search).

use super::super::context::MissionContext;
use super::super::{ActivePhase, PhaseBehaviour, Step, Tick, Transition};
use super::approach::DoorApproach;
use super::follow::DoorFollow;
use super::{no_stage, to_approach};
use doorstep_core::{Command, Vec3};

/// The DoorSearch phase: where it holds, and the next heading to look at.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DoorSearch {
    hold: Option<Vec3>,
    base_yaw: Option<f32>,
    next: usize,
    last_look_s: Option<f64>,
    repeats: usize,
}

/// Looks again from a heading that saw a door, at most this many times in
/// the whole search.
const MAX_REPEATS: usize = 3;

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
            return no_stage();
        };
        // Facing the door prior when there is one (the walkway's end, seen
        // from above), else the house's centre.
        let toward = stage
            .door_prior
            .filter(|d| d.distance(hold.truncate()) > 0.5)
            .unwrap_or_else(|| stage.house_center());
        let to_house = toward - hold.truncate();
        let base = *self
            .base_yaw
            .get_or_insert_with(|| to_house.y.atan2(to_house.x));
        let cfg = ctx.config.door.clone();
        if stage.door_found(&cfg) {
            return to_approach();
        }
        let Some(offset_deg) = cfg.search_yaws_deg.get(self.next).copied() else {
            // Every heading looked at: a door seen once is approached (the
            // approach goes on looking); none, the route round the house.
            let next = if stage.track.estimate().is_some() {
                ActivePhase::DoorApproach(DoorApproach::default())
            } else if stage.far_lead().is_some() {
                let then = ActivePhase::DoorFollow(DoorFollow::default());
                ActivePhase::DoorCloser(super::closer::DoorCloser::then(then))
            } else {
                ActivePhase::DoorFollow(DoorFollow::default())
            };
            return Step::then(Command::Hover, Transition::To(next));
        };
        let yaw = base + offset_deg.to_radians();
        let command = Command::Position { p_world: hold, yaw };
        let settled = yaw_error(tick.yaw(), yaw).abs() < cfg.yaw_tolerance_deg.to_radians()
            && tick.odo.velocity.length() < ctx.config.settle_speed_mps;
        let due = self
            .last_look_s
            .is_none_or(|t| tick.now - t >= cfg.look_period_s);
        if settled && due {
            self.last_look_s = Some(tick.now);
            ctx.door_look(tick.now, tick.sensors);
            // A door seen from this heading is looked at again from it
            // (a few times) rather than turned away from.
            let seen = ctx
                .door
                .as_ref()
                .is_some_and(|s| s.track.estimate().is_some());
            if seen && self.repeats < MAX_REPEATS {
                self.repeats += 1;
            } else {
                self.next += 1;
            }
        }
        Step::stay(command)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::testing::{FakeSensors, door_context};
    use crate::trace::TraceEvent;

    #[test]
    fn it_looks_at_each_heading_about_the_house_then_follows_the_route() {
        // The hand-made house seen from 25 m over its driveway, the drone
        // then down at 2 m there.
        let mut ctx = door_context();
        let mut search = DoorSearch::default();
        let mut low = FakeSensors::at(Vec3::new(3.5, 9.0, 2.0));
        let mut headings = Vec::new();
        let mut next = Transition::Stay;
        for k in 0..20 {
            let step = search.on_active(&mut ctx, &mut low.tick(100.0 + k as f64));
            if let Command::Position { yaw, .. } = step.command {
                // The vehicle turns at once in this test.
                low.pose.yaw = yaw;
                if headings.last().is_none_or(|h: &f32| (h - yaw).abs() > 1e-4) {
                    headings.push(yaw);
                }
            }
            if step.next != Transition::Stay {
                next = step.next;
                break;
            }
        }
        assert!(
            matches!(next, Transition::To(ActivePhase::DoorFollow(_))),
            "{next:?}"
        );
        // The house's centre (the origin) from the drone at (3.5, 9): then
        // 45 deg either side of it, within the footprint's raster error.
        let base = (-9.0f32).atan2(-3.5).to_degrees();
        let deg: Vec<f32> = headings.iter().map(|h| h.to_degrees()).collect();
        assert_eq!(deg.len(), 3, "{deg:?}");
        for (got, want) in deg.iter().zip([base, base - 45.0, base + 45.0]) {
            let off = yaw_error(got.to_radians(), want.to_radians()).to_degrees();
            assert!(off.abs() < 2.0, "{deg:?} against {base} +- 45");
        }
        // Each look was tried (the fake has no stereo camera) and said so.
        let failed = ctx
            .trace
            .events
            .iter()
            .filter(|e| matches!(e, TraceEvent::PerceptionFailed { reason, .. } if reason.contains("front stereo")))
            .count();
        assert_eq!(failed, 3);
    }

    #[test]
    fn yaw_errors_wrap_the_short_way_round() {
        let pi = std::f32::consts::PI;
        assert!((yaw_error(0.1, -0.1) - 0.2).abs() < 1e-6);
        assert!((yaw_error(pi - 0.1, -pi + 0.1) + 0.2).abs() < 1e-5);
        assert!((yaw_error(-pi + 0.1, pi - 0.1) - 0.2).abs() < 1e-5);
    }
}
