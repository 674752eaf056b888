//! DoorApproach: the door's fused pose gives the drop point, 1 m out along
//! its normal on the ground. Fly to a staging point farther out along the
//! normal at the hover height (A* on the planning grid, replanned on the
//! voxel map at 2 Hz), then straight in at the final height, facing the
//! door, and land.

use super::super::context::MissionContext;
use super::super::land::Land;
use super::super::{ActivePhase, PhaseBehaviour, Step, Tick, Transition};
use doorstep_core::{Command, Vec2, Vec3};
use doorstep_perception::door::DoorTrack;
use doorstep_planning::route::{DRONE_RADIUS_M, find_path, to_flight_height};

/// The drop point moves the plan only when the fused door moves it more
/// than this (m).
const REPLAN_ON_MOVE_M: f32 = 0.3;

/// How much farther out than `DoorConfig::staging_extra_m` a staging point
/// is looked for, in order (m).
const STAGING_STEPS_M: [f32; 7] = [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0];

/// With no free point out along the normal, the nearest free cell within
/// this of the first staging point is the staging point (m).
const STAGING_SEARCH_M: f32 = 2.5;

/// The DoorApproach phase.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DoorApproach {
    path: Vec<Vec3>,
    next: usize,
    drop: Option<Vec3>,
    final_leg: bool,
    last_look_s: Option<f64>,
    /// Looks taken from the staging point; `None` before it is reached.
    close_looks: Option<usize>,
    /// The track as it was before the close looks, for when they see
    /// nothing.
    far_track: Option<DoorTrack>,
}

/// At most this many looks from the staging point re-fix the door; with
/// none of them seeing it, the far estimate stands.
const MAX_CLOSE_LOOKS: usize = 6;

/// The drop point (ground), the staging point (at `z`) and the door's
/// horizontal outward normal, from the track.
fn goals(ctx: &MissionContext, far: Option<&DoorTrack>, z: f32) -> Option<(Vec3, Vec3, Vec2)> {
    let cfg = &ctx.config.door;
    let stage = ctx.door.as_ref()?;
    let est = stage
        .track
        .estimate()
        .or_else(|| far.and_then(|t| t.estimate()))?;
    let n = est.normal_world.truncate();
    let n = (n.length() > 1e-3).then(|| n.normalize())?;
    let drop = est.drop_point(cfg.drop_offset_m, stage.ground_z).ok()?;
    // The nearest point out along the normal, from `staging_extra_m` on,
    // that the planning grid has free: a porch roof or the eaves make the
    // aerial image block the first metres in front of some doors, and the
    // straight leg in is checked on the voxel map instead.
    let staging = STAGING_STEPS_M
        .iter()
        .map(|k| drop.truncate() + n * (cfg.staging_extra_m + k))
        .find(|p| stage.grid.is_free_at(*p))
        .or_else(|| {
            // None free along the normal (the outline's eaves or a porch
            // block it): the free cell nearest the first.
            let first = drop.truncate() + n * cfg.staging_extra_m;
            let cell = stage.grid.cell_of(first)?;
            let free = stage.grid.nearest_free(cell, STAGING_SEARCH_M)?;
            Some(stage.grid.cell_center(free))
        })
        .unwrap_or(drop.truncate() + n * cfg.staging_extra_m);
    Some((drop, staging.extend(z), n))
}

impl DoorApproach {
    /// Whether the close looks have fixed the door well enough.
    fn close_enough(&self, ctx: &MissionContext) -> bool {
        self.close_looks.is_some()
            && ctx
                .door
                .as_ref()
                .is_some_and(|s| s.door_found(&ctx.config.door))
    }
}

impl PhaseBehaviour for DoorApproach {
    fn on_active(&mut self, ctx: &mut MissionContext, tick: &mut Tick<'_>) -> Step {
        let cfg = ctx.config.door.clone();
        let here = tick.p();
        let Some(ground_z) = ctx.door.as_ref().map(|s| s.ground_z) else {
            return Step::then(
                Command::Hover,
                Transition::Fail("no door stage (internal)".into()),
            );
        };
        let z = ground_z + ctx.config.hover_height_m;
        let looking = self
            .last_look_s
            .is_none_or(|t| tick.now - t >= cfg.look_period_s);
        if looking && !self.final_leg {
            self.last_look_s = Some(tick.now);
            ctx.door_look(tick.now, tick.sensors);
        }
        let Some((drop, staging, n)) = goals(ctx, self.far_track.as_ref(), z) else {
            let reason =
                "door lost: the track holds no estimate of the door (internal)".to_string();
            return Step::then(Command::Hover, Transition::Fail(reason));
        };
        let yaw = (-n.y).atan2(-n.x);
        let Some(stage) = ctx.door.as_ref() else {
            return Step::then(
                Command::Hover,
                Transition::Fail("no door stage (internal)".into()),
            );
        };
        if self.final_leg {
            // Straight in along the normal at the final height, then land.
            let target = drop.truncate().extend(ground_z + cfg.final_height_m);
            if tick.arrived(ctx, target) {
                return Step::then(
                    Command::Position {
                        p_world: target,
                        yaw,
                    },
                    Transition::To(ActivePhase::Land(Land)),
                );
            }
            return Step::stay(Command::Position {
                p_world: target,
                yaw,
            });
        }
        let moved = self
            .drop
            .is_none_or(|d| (d - drop).truncate().length() > REPLAN_ON_MOVE_M);
        if moved {
            self.drop = Some(drop);
            match find_path(
                &stage.grid,
                here.truncate(),
                staging.truncate(),
                cfg.route.snap_radius_m,
            ) {
                Ok(points) => {
                    self.path = to_flight_height(&points, z);
                    self.next = 1.min(self.path.len());
                }
                Err(e) => {
                    let reason = format!(
                        "path blocked: no path to the door's staging point ({:.1}, {:.1}): {e}",
                        staging.x, staging.y
                    );
                    return Step::then(Command::Hover, Transition::Fail(reason));
                }
            }
        } else if looking
            && self.next < self.path.len()
            && let Err(e) = stage.replan_rest(here, &mut self.path, &mut self.next, &cfg)
        {
            let reason = format!("path blocked on the way to the door: {e}");
            return Step::then(Command::Hover, Transition::Fail(reason));
        }
        match self.path.get(self.next) {
            Some(&goal) => {
                if tick.arrived(ctx, goal) {
                    self.next += 1;
                }
                Step::stay(Command::Position { p_world: goal, yaw })
            }
            None if self.close_looks.is_none_or(|n| n < MAX_CLOSE_LOOKS)
                && !self.close_enough(ctx) =>
            {
                // At the staging point, 2 m from the door: the door is fixed
                // again from here. Stereo's depth error grows with the square
                // of range (`z^2 dd / (f B)`: a tenth of a pixel is 0.08 m at
                // 4 m and 0.02 m at 2 m with the 160 px focal length and 0.12 m
                // baseline), so the close looks replace the far ones.
                if self.close_looks.is_none() {
                    if let Some(stage) = ctx.door.as_mut() {
                        self.far_track = DoorTrack::new(cfg.track)
                            .ok()
                            .map(|fresh| std::mem::replace(&mut stage.track, fresh));
                    }
                    self.close_looks = Some(0);
                }
                if looking {
                    self.close_looks = self.close_looks.map(|n| n + 1);
                }
                let hold = self.path.last().copied().unwrap_or(here);
                Step::stay(Command::Position { p_world: hold, yaw })
            }
            None => {
                // The close looks saw nothing: the far estimate stands.
                if let (Some(far), Some(stage)) = (self.far_track.take(), ctx.door.as_mut())
                    && stage.track.estimate().is_none()
                {
                    stage.track = far;
                }
                let Some(stage) = ctx.door.as_ref() else {
                    return Step::then(
                        Command::Hover,
                        Transition::Fail("no door stage (internal)".into()),
                    );
                };
                // At the staging point: the last leg must be clear in the
                // voxel map, from here down and in to the final height.
                let target = drop.truncate().extend(ground_z + cfg.final_height_m);
                if stage.voxels.segment_collides(here, target, DRONE_RADIUS_M) {
                    let reason = format!(
                        "path blocked: the voxel map shows something between the staging point \
                         and the drop point ({:.1}, {:.1}): hover and report, the package kept",
                        drop.x, drop.y
                    );
                    return Step::then(Command::Hover, Transition::Fail(reason));
                }
                self.final_leg = true;
                Step::stay(Command::Position {
                    p_world: target,
                    yaw,
                })
            }
        }
    }
}
