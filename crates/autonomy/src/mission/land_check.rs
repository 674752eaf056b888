//! LandCheck: at the hover height over a spot on the front paved area, look round with
//! the front stereo pair and land only where nothing stands in the way down.
//!
//! The spot was chosen from above through the segmenter, which can miss a
//! black car on black asphalt, and by now the position estimate may be a
//! metre off the truth (issue 27: house 90028's driveway). Stereo measures
//! from the drone's body, so what it sees is where it is, whatever the
//! estimate's error. The drone yaws to `LandConfig::check_headings` headings
//! over the full turn, maps each frame's points into the estimated world
//! frame, and hands them to [`doorstep_planning::landing::check_cells`]:
//! clear, it lands; something within the clearance, it slides to the nearest
//! point with room inside the planned region and looks round again; no
//! room, or something again after a slide, it holds. A frame the sensor or
//! the matcher fails on is recorded and skipped.

use super::context::MissionContext;
use super::door::depth::world_points;
use super::door::search::yaw_error;
use super::door::{FrontDepth, StereoDepth};
use super::land::Land;
use super::{PhaseBehaviour, Step, Tick, Transition};
use crate::trace::TraceEvent;
use doorstep_core::{Command, Sensors, Vec3};
use doorstep_planning::landing::{ColumnVerdict, ObstacleCells, check_cells};

/// A slide counts as done within this of its goal (m).
const SLIDE_TOLERANCE_M: f32 = 0.05;

/// ... or after this long (s): a 1.5 m slide at 0.5 m/s takes 3 s.
const SLIDE_TIMEOUT_S: f64 = 10.0;

/// The LandCheck phase: where it hovers, the headings still to look from,
/// and the points seen in this round.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LandCheck {
    hold: Option<Vec3>,
    ground_z: Option<f32>,
    base_yaw: Option<f32>,
    next: usize,
    round: usize,
    frames: usize,
    seen: usize,
    points: Vec<Vec3>,
    sliding: bool,
    slide_since_s: Option<f64>,
}

impl PhaseBehaviour for LandCheck {
    fn on_active(&mut self, ctx: &mut MissionContext, tick: &mut Tick<'_>) -> Step {
        let hold = *self.hold.get_or_insert(tick.p());
        let base = *self.base_yaw.get_or_insert(tick.yaw());
        if self.ground_z.is_none() {
            match tick.sensors.range_down() {
                Ok(r) => self.ground_z = Some(tick.p().z - r.distance_m),
                Err(e) => {
                    let reason = format!("range finder lost at the hover: {e}");
                    return Step::then(Command::Hover, Transition::Fail(reason));
                }
            }
        }
        let ground_z = self.ground_z.unwrap_or(hold.z - ctx.config.hover_height_m);
        let cfg = ctx.config.land.clone();
        if self.sliding {
            let command = Command::Position {
                p_world: hold,
                yaw: tick.yaw(),
            };
            // A slide is a few decimetres: it is done at a tighter
            // tolerance than a waypoint's, so that the look round is taken
            // from where the room is.
            // A slide that never settles that finely (a controller's
            // steady error) is looked round from where it got to.
            let since = *self.slide_since_s.get_or_insert(tick.now);
            let near = (hold - tick.p()).truncate().length() < SLIDE_TOLERANCE_M;
            let settled = near && tick.odo.velocity.length() < ctx.config.settle_speed_mps;
            if settled || tick.now - since > SLIDE_TIMEOUT_S {
                self.sliding = false;
            }
            return Step::stay(command);
        }
        if self.next < cfg.check_headings {
            let yaw = base + self.next as f32 * std::f32::consts::TAU / cfg.check_headings as f32;
            let command = Command::Position { p_world: hold, yaw };
            let settled = yaw_error(tick.yaw(), yaw).abs()
                < ctx.config.door.yaw_tolerance_deg.to_radians()
                && tick.odo.velocity.length() < ctx.config.settle_speed_mps;
            if settled {
                self.look(ctx, tick.now, tick.sensors);
                self.next += 1;
            }
            return Step::stay(command);
        }
        // The round is complete: judge the way down.
        self.round += 1;
        let axis = hold.truncate();
        let cells = ObstacleCells::from_points(
            &self.points,
            axis,
            ground_z,
            cfg.column.reach_m(),
            &cfg.column,
        );
        // No planned region to stay in: nowhere to slide to.
        let region = ctx.planned_region();
        let verdict = check_cells(&cells, axis, &cfg.column, &|p| {
            region
                .as_ref()
                .is_some_and(|r| r.contains(Vec3::new(p.x, p.y, ground_z)))
        });
        let nearest = verdict.nearest_m();
        let standing = cells.standing_points;
        let (name, slide_m) = match verdict {
            ColumnVerdict::Clear { .. } => ("clear", 0.0),
            ColumnVerdict::Slide { to, .. } => ("slide", to.distance(axis)),
            ColumnVerdict::Blocked { .. } => ("blocked", 0.0),
        };
        ctx.trace.events.push(TraceEvent::LandCheck {
            time_s: tick.now,
            round: self.round,
            frames: self.frames,
            points: self.seen,
            standing_points: standing,
            nearest_m: nearest.is_finite().then_some(nearest),
            verdict: name.to_string(),
            slide_m,
        });
        let here = Command::Position {
            p_world: hold,
            yaw: tick.yaw(),
        };
        match verdict {
            ColumnVerdict::Clear { .. } => Step::then(
                Command::Land,
                Transition::To(super::ActivePhase::Land(Land)),
            ),
            ColumnVerdict::Slide { to, .. } if self.round < cfg.check_rounds => {
                let goal = Vec3::new(to.x, to.y, hold.z);
                if let Some(s) = &mut ctx.spot {
                    s.ground = Vec3::new(to.x, to.y, s.ground.z);
                }
                *self = LandCheck {
                    hold: Some(goal),
                    ground_z: None,
                    base_yaw: Some(base),
                    round: self.round,
                    sliding: true,
                    ..LandCheck::default()
                };
                Step::stay(Command::Position {
                    p_world: goal,
                    yaw: tick.yaw(),
                })
            }
            ColumnVerdict::Slide { nearest_m, .. } => Step::then(
                here,
                Transition::Hold {
                    detail: format!(
                        "something stands {nearest_m:.2} m from the way down after a slide \
                         to room (the land check's look round with the front stereo pair; \
                         {:.2} m is needed): hover and report, do not land",
                        cfg.column.clearance_m
                    ),
                    snapshot: false,
                },
            ),
            ColumnVerdict::Blocked { nearest_m } => Step::then(
                here,
                Transition::Hold {
                    detail: format!(
                        "something stands {nearest_m:.2} m from the way down (the land \
                         check's look round with the front stereo pair; {:.2} m is needed) \
                         and no point within {:.1} m in the region has room: hover and \
                         report, do not land",
                        cfg.column.clearance_m, cfg.column.slide_radius_m
                    ),
                    snapshot: false,
                },
            ),
        }
    }
}

impl LandCheck {
    /// One frame: its depth's points, in the estimated world frame, added
    /// to the round's.
    fn look(&mut self, ctx: &mut MissionContext, now: f64, sensors: &mut dyn Sensors) {
        let note = |ctx: &mut MissionContext, reason: String| {
            ctx.trace.events.push(TraceEvent::PerceptionFailed {
                time_s: now,
                reason,
            })
        };
        let frame = match sensors.capture_front_stereo() {
            Ok(f) => f,
            Err(e) => return note(ctx, format!("land check, front stereo camera: {e}")),
        };
        if ctx.land_depth.is_none() {
            match StereoDepth::new(&ctx.config.door.stereo) {
                Ok(d) => ctx.land_depth = Some(d),
                Err(e) => return note(ctx, format!("land check, stereo matcher: {e}")),
            }
        }
        let Some(matcher) = ctx.land_depth.as_mut() else {
            return;
        };
        let depth = match matcher.depth(&frame) {
            Ok(d) => d,
            Err(e) => return note(ctx, format!("land check, stereo depth: {e}")),
        };
        self.frames += 1;
        // Only what lies within the check's reach of the axis is kept.
        let reach = ctx.config.land.column.reach_m();
        let axis = self
            .hold
            .map(|h| h.truncate())
            .unwrap_or(frame.pose_est.position.truncate());
        let t_world_left = frame.pose_est.to_transform().compose(&frame.t_body_left);
        let stride = ctx.config.land.check_stride_px;
        for w in world_points(&depth, &frame.intrinsics, &t_world_left, stride) {
            self.seen += 1;
            if w.truncate().distance(axis) <= reach {
                self.points.push(w);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::ActivePhase;
    use crate::mission::testing::{FakeSensors, context};
    use doorstep_core::DeliveryTarget;

    /// Steps the phase with a vehicle that turns to each commanded yaw at
    /// once, until it leaves the phase or `steps` run out; the headings
    /// looked from and the last step.
    fn fly(air: &mut FakeSensors, steps: usize) -> (Vec<f32>, Step, MissionContext) {
        let mut ctx = context(DeliveryTarget::BackYard);
        let mut phase = LandCheck::default();
        let mut yaws = Vec::new();
        let mut last = Step::stay(Command::Hover);
        for i in 0..steps {
            let step = phase.on_active(&mut ctx, &mut air.tick(i as f64 * 0.05));
            if let Command::Position { yaw, .. } = step.command {
                if yaws.last().is_none_or(|y: &f32| (y - yaw).abs() > 1e-3) {
                    yaws.push(yaw);
                }
                air.pose.yaw = yaw;
            }
            let done = step.next != Transition::Stay;
            last = step;
            if done {
                break;
            }
        }
        (yaws, last, ctx)
    }

    #[test]
    fn it_looks_round_from_six_headings_and_lands_where_nothing_stands() {
        let mut air = FakeSensors::at(Vec3::new(0.0, -12.0, 2.0));
        air.front_camera = true;
        let start = air.pose.yaw;
        let (yaws, last, ctx) = fly(&mut air, 200);
        assert_eq!(yaws.len(), 6, "{yaws:?}");
        for (k, y) in yaws.iter().enumerate() {
            let want = start + k as f32 * std::f32::consts::TAU / 6.0;
            assert!(yaw_error(*y, want).abs() < 1e-4, "heading {k}: {y}");
        }
        assert_eq!(last.command, Command::Land);
        assert_eq!(last.next, Transition::To(ActivePhase::Land(Land)));
        // Blank images give no depth: nothing stands, nothing is near.
        let check = ctx.trace.events.iter().find_map(|e| match e {
            TraceEvent::LandCheck {
                frames,
                nearest_m,
                verdict,
                ..
            } => Some((*frames, *nearest_m, verdict.clone())),
            _ => None,
        });
        assert_eq!(check, Some((6, None, "clear".to_string())));
    }

    #[test]
    fn a_camera_that_fails_is_recorded_and_a_lost_range_finder_fails() {
        // No front camera: every look fails and says so; the round still
        // ends, clear of what it could not see (as the paper's descent).
        let mut air = FakeSensors::at(Vec3::new(0.0, -12.0, 2.0));
        let (_, last, ctx) = fly(&mut air, 200);
        assert_eq!(last.command, Command::Land);
        let failures = ctx
            .trace
            .events
            .iter()
            .filter(|e| {
                matches!(e, TraceEvent::PerceptionFailed { reason, .. }
                    if reason.contains("land check, front stereo camera"))
            })
            .count();
        assert_eq!(failures, 6);
        let mut air = FakeSensors::at(Vec3::new(0.0, -12.0, 2.0));
        air.range_ok = false;
        let (_, last, _) = fly(&mut air, 5);
        assert!(
            matches!(&last.next, Transition::Fail(r) if r.contains("range finder")),
            "{last:?}"
        );
    }
}
