//! DoorFollow: no door from the hover point; fly the route round the roof's
//! footprint (the side of the expected door first), looking at the wall, a
//! stereo frame mapped and the path replanned on the voxel map at 2 Hz.

use super::super::context::MissionContext;
use super::super::{ActivePhase, PhaseBehaviour, Step, Tick, Transition};
use super::approach::DoorApproach;
use doorstep_core::{Command, Vec2, Vec3};
use doorstep_planning::route::{footprint_route, plan_route_path, to_flight_height};

/// The DoorFollow phase: the path round the house and where along it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DoorFollow {
    path: Vec<Vec3>,
    next: usize,
    planned: bool,
    last_look_s: Option<f64>,
}

impl PhaseBehaviour for DoorFollow {
    fn on_active(&mut self, ctx: &mut MissionContext, tick: &mut Tick<'_>) -> Step {
        if let Err(reason) = ctx.ensure_door_stage() {
            return Step::then(Command::Hover, Transition::Fail(reason));
        }
        let cfg = ctx.config.door.clone();
        let hover = ctx.config.hover_height_m;
        let here = tick.p();
        let Some(stage) = ctx.door.as_ref() else {
            return Step::then(
                Command::Hover,
                Transition::Fail("no door stage (internal)".into()),
            );
        };
        let z = stage.ground_z + hover;
        if !self.planned {
            self.planned = true;
            let route = footprint_route(&stage.footprint, here.truncate(), None, &cfg.route)
                .and_then(|r| plan_route_path(&stage.grid, here.truncate(), &r, &cfg.route));
            match route {
                Ok(r) => {
                    self.path = to_flight_height(&r.points, z);
                    self.next = 1.min(self.path.len());
                }
                Err(e) => {
                    let reason = format!("path blocked: no route round the house: {e}");
                    return Step::then(Command::Hover, Transition::Fail(reason));
                }
            }
        }
        // A frame, and the rest of the path checked on the voxel map, at
        // the look rate.
        if self
            .last_look_s
            .is_none_or(|t| tick.now - t >= cfg.look_period_s)
        {
            self.last_look_s = Some(tick.now);
            ctx.door_look(tick.now, tick.sensors);
            let Some(stage) = ctx.door.as_ref() else {
                return Step::then(
                    Command::Hover,
                    Transition::Fail("no door stage (internal)".into()),
                );
            };
            if stage.door_found(&cfg) {
                return Step::then(
                    Command::Hover,
                    Transition::To(ActivePhase::DoorApproach(DoorApproach::default())),
                );
            }
            if self.next < self.path.len() {
                match stage.replan_rest(here, &self.path, self.next, &cfg) {
                    Ok(None) => {}
                    Ok(Some(path)) => {
                        self.path = path;
                        self.next = 1.min(self.path.len());
                    }
                    Err(e) => {
                        let reason = format!("path blocked on the route round the house: {e}");
                        return Step::then(Command::Hover, Transition::Fail(reason));
                    }
                }
            }
        }
        let Some(stage) = ctx.door.as_ref() else {
            return Step::then(
                Command::Hover,
                Transition::Fail("no door stage (internal)".into()),
            );
        };
        let Some(&goal) = self.path.get(self.next) else {
            let reason = format!(
                "door not found: flew the route round the house ({} stereo frames) and saw no \
                 front door on the chosen roof's footprint: hover and report, the package kept",
                stage.frames
            );
            return Step::then(Command::Hover, Transition::Fail(reason));
        };
        // Look at the house while flying round it.
        let to_house: Vec2 = stage.house_center() - here.truncate();
        let yaw = to_house.y.atan2(to_house.x);
        if tick.arrived(ctx, goal) {
            self.next += 1;
        }
        Step::stay(Command::Position { p_world: goal, yaw })
    }
}
