//! DoorExplore: the paper's baseline (EVALUATION.md, "frontier"). From the
//! random open spot the descent chose in front of the house, frontier
//! exploration (`doorstep_planning::frontier`, Yamauchi 1997) on the stereo
//! voxel map projected to 2D, within a fixed radius of the spot, until the
//! door is found; then the same approach as doorstep.
//!
//! It begins with a look each quarter turn, so the first frontiers are the
//! edges of what the camera saw all round, not of the drone's own column.
//! Then, at the look rate: a stereo frame is mapped and searched for doors,
//! the goal is chosen again (kept while its frontier is there), the path
//! to it planned on the aerial grid with the map's occupied columns added,
//! and checked on the voxel map. The drone faces the way it flies; at the
//! goal it turns to face the frontier's unknown side, looks, and the goal
//! is served. A goal it cannot reach, or not in time, is given up.

use super::super::context::MissionContext;
use super::super::{ActivePhase, PhaseBehaviour, Step, Tick, Transition};
use super::closer::DoorCloser;
use super::path::FlightPath;
use super::search::yaw_error;
use super::{no_stage, to_approach, trace_path};
use doorstep_core::{Command, Vec2, Vec3};
use doorstep_planning::frontier::{ExploreStep, Explorer, project};
use doorstep_planning::route::{find_path, to_flight_height};

/// Headings of the first looks, from the direction of the house (deg).
const SCAN_DEG: [f32; 4] = [0.0, 90.0, 180.0, 270.0];

/// A path's ends inside an inflated obstacle move this far at most (m).
const SNAP_M: f32 = 1.0;

/// A goal is given up after the time its path takes at the cruise speed
/// times this, plus [`GOAL_SLACK_S`].
const GOAL_TIME_FACTOR: f64 = 2.0;

/// See [`GOAL_TIME_FACTOR`] (s): the turn at the goal and a replan or two.
const GOAL_SLACK_S: f64 = 10.0;

/// The explorer's speed along its paths for the goal's time budget (m/s):
/// the vehicle's limit (the paper's 0.5 m/s).
const CRUISE_MPS: f64 = 0.5;

/// The DoorExplore phase.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DoorExplore {
    explorer: Option<Explorer>,
    hold: Option<Vec3>,
    base_yaw: Option<f32>,
    scanned: usize,
    last_look_s: Option<f64>,
    /// The goal flown to and which way to look there.
    goal: Option<(Vec2, Vec2)>,
    goal_deadline_s: f64,
    path: FlightPath,
    /// Looks in a row that found the map closed round the drone.
    stuck: usize,
    /// A front door seen: where the drone holds, the door (x, y) it faces,
    /// and the looks left before it explores on.
    confirm: Option<(Vec3, Vec2, usize)>,
    /// The track's kept observations when the last confirmation began.
    confirmed_kept: usize,
}

/// Looks at a door seen once before exploring on: the paper's baseline
/// explores "until the door detector fires", and as doorstep's search does,
/// a sighting is looked at again from where it was made, so that the
/// approach starts from agreeing observations rather than one far glimpse.
const CONFIRM_LOOKS: usize = 3;

/// After this many looks in a row with the map closed round the drone,
/// the exploration gives up ("path blocked").
const MAX_STUCK_LOOKS: usize = 10;

impl DoorExplore {
    /// Chooses the goal again and plans to it when it changed; a goal with
    /// no path is given up and the next one tried. `Err`: the area is
    /// explored, with the reason in words.
    fn choose(&mut self, ctx: &mut MissionContext, now: f64, here: Vec3) -> Result<(), String> {
        let Some(stage) = ctx.door.as_ref() else {
            return Err("no door stage (internal)".into());
        };
        let Some(explorer) = self.explorer.as_mut() else {
            return Err("no explorer (internal)".into());
        };
        let cfg = &ctx.config.door;
        let z = stage.ground_z + cfg.final_height_m;
        let map = project(&stage.voxels, &stage.grid, stage.ground_z, &cfg.frontier);
        let prepared = explorer.prepare(&map, &stage.grid);
        loop {
            match explorer.next_goal_on(&prepared, here.truncate()) {
                // The map closes round the drone: the goal and path stay,
                // and the next look decides, a few times.
                ExploreStep::Stuck => {
                    self.stuck += 1;
                    if self.stuck >= MAX_STUCK_LOOKS {
                        return Err(format!(
                            "path blocked: the voxel map has closed round the drone for \
                             {MAX_STUCK_LOOKS} looks in a row: hover and report, the package kept"
                        ));
                    }
                    return Ok(());
                }
                ExploreStep::Explored => {
                    return Err(format!(
                        "door not found: frontier exploration left no reachable frontier within \
                         {} m of the descent spot ({} goals served or given up, {} stereo \
                         frames): hover and report, the package kept",
                        cfg.frontier.radius_m,
                        explorer.blacklist().len(),
                        stage.frames
                    ));
                }
                ExploreStep::Goal { point, facing } => {
                    self.stuck = 0;
                    if self.goal.is_some_and(|(g, _)| g == point) {
                        return Ok(());
                    }
                    match find_path(&prepared.grid, here.truncate(), point, SNAP_M) {
                        Ok(points) => {
                            let length: f32 = points.windows(2).map(|w| w[0].distance(w[1])).sum();
                            self.goal = Some((point, facing));
                            self.goal_deadline_s = now
                                + GOAL_TIME_FACTOR * f64::from(length) / CRUISE_MPS
                                + GOAL_SLACK_S;
                            self.path = FlightPath::new(to_flight_height(&points, z));
                            trace_path(&mut ctx.trace, now, "frontier", self.path.points());
                            return Ok(());
                        }
                        Err(_) => explorer.abandon(),
                    }
                }
            }
        }
    }

    /// What a look decided: the door found (approach), a door seen once
    /// (hold and look at it: `self.confirm`), or nothing (`None`: explore).
    fn after_look(&mut self, ctx: &MissionContext, here: Vec3) -> Option<Step> {
        let cfg = &ctx.config.door;
        let stage = ctx.door.as_ref()?;
        if stage.door_found(cfg) {
            return Some(to_approach());
        }
        // A door seen too far to fix, as doorstep's route does: nearer, then
        // on exploring from there (the path to the goal planned again).
        if stage.far_lead().is_some() {
            let mut back = self.clone();
            back.goal = None;
            back.path.clear();
            let back = ActivePhase::DoorExplore(Box::new(back));
            return Some(Step::then(
                Command::Hover,
                Transition::To(ActivePhase::DoorCloser(DoorCloser::then(back))),
            ));
        }
        match self.confirm.as_mut() {
            Some((_, _, left)) => {
                *left = left.saturating_sub(1);
                if *left == 0 {
                    self.confirm = None;
                }
            }
            None => {
                let est = stage.track.estimate()?;
                if est.kept > self.confirmed_kept {
                    self.confirmed_kept = est.kept;
                    self.confirm = Some((here, est.point_world.truncate(), CONFIRM_LOOKS));
                }
            }
        }
        None
    }

    /// Drops the goal (reached or given up) so the next look chooses anew.
    fn drop_goal(&mut self, served: bool) {
        if let Some(explorer) = self.explorer.as_mut() {
            if served {
                explorer.reached();
            } else {
                explorer.abandon();
            }
        }
        self.goal = None;
        self.path.clear();
    }
}

impl PhaseBehaviour for DoorExplore {
    fn on_active(&mut self, ctx: &mut MissionContext, tick: &mut Tick<'_>) -> Step {
        if let Err(reason) = ctx.ensure_door_stage() {
            return Step::then(Command::Hover, Transition::Fail(reason));
        }
        let cfg = ctx.config.door.clone();
        let here = tick.p();
        let hold = *self.hold.get_or_insert(here);
        let Some(stage) = ctx.door.as_ref() else {
            return no_stage();
        };
        if stage.door_found(&cfg) {
            return to_approach();
        }
        if self.explorer.is_none() {
            match Explorer::new(hold.truncate(), cfg.frontier) {
                Ok(e) => self.explorer = Some(e),
                Err(e) => return Step::then(Command::Hover, Transition::Fail(e)),
            }
        }
        if let Some(explorer) = self.explorer.as_mut() {
            explorer.flown(here.truncate());
        }
        let to_house = stage.house_center() - hold.truncate();
        let base = *self
            .base_yaw
            .get_or_insert_with(|| to_house.y.atan2(to_house.x));
        let due = self
            .last_look_s
            .is_none_or(|t| tick.now - t >= cfg.look_period_s);
        let (yaw_now, speed) = (tick.yaw(), tick.odo.velocity.length());
        let settle_speed = ctx.config.settle_speed_mps;
        let settled = |yaw: f32| {
            yaw_error(yaw_now, yaw).abs() < cfg.yaw_tolerance_deg.to_radians()
                && speed < settle_speed
        };

        // A door seen: held facing it for a few more looks.
        if let Some((at, door, _)) = self.confirm {
            let to_door = door - at.truncate();
            let yaw = to_door.y.atan2(to_door.x);
            if settled(yaw) && due {
                self.last_look_s = Some(tick.now);
                ctx.door_look(tick.now, tick.sensors);
                if let Some(step) = self.after_look(ctx, here) {
                    return step;
                }
            }
            return Step::stay(Command::Position { p_world: at, yaw });
        }

        // The first looks, a quarter turn apart, where the descent ended.
        if let Some(offset) = SCAN_DEG.get(self.scanned) {
            let yaw = base + offset.to_radians();
            if settled(yaw) && due {
                self.last_look_s = Some(tick.now);
                ctx.door_look(tick.now, tick.sensors);
                self.scanned += 1;
                if let Some(step) = self.after_look(ctx, here) {
                    return step;
                }
            }
            return Step::stay(Command::Position { p_world: hold, yaw });
        }

        if due {
            self.last_look_s = Some(tick.now);
            ctx.door_look(tick.now, tick.sensors);
            if let Some(step) = self.after_look(ctx, here) {
                return step;
            }
            if let Some((at, door, _)) = self.confirm {
                let to_door = door - at.truncate();
                return Step::stay(Command::Position {
                    p_world: at,
                    yaw: to_door.y.atan2(to_door.x),
                });
            }
            if self.goal.is_some() && tick.now > self.goal_deadline_s {
                self.drop_goal(false);
            }
            if let Err(reason) = self.choose(ctx, tick.now, here) {
                return Step::then(Command::Hover, Transition::Fail(reason));
            }
            // The rest of the path on the voxel map: blocked, the goal is
            // given up and the next look chooses another.
            if let Some(stage) = ctx.door.as_ref()
                && !self.path.is_done()
                && stage
                    .replan_rest(
                        &stage.grid,
                        tick.now,
                        here,
                        &mut self.path,
                        &cfg,
                        &mut ctx.trace,
                    )
                    .is_err()
            {
                self.drop_goal(false);
            }
        }
        let Some((_, facing)) = self.goal else {
            return Step::stay(Command::Hover);
        };
        match self.path.next_point() {
            Some(p) => {
                if self.path.on_last_leg() && tick.arrived(ctx, p) {
                    self.path.finish();
                }
                let ahead = p.truncate() - here.truncate();
                let yaw = if ahead.length() > 0.3 {
                    ahead.y.atan2(ahead.x)
                } else {
                    facing.y.atan2(facing.x)
                };
                // Through the waypoints as every door phase flies
                // (`steer`): the baseline gets the same flight.
                let Some(stage) = ctx.door.as_ref() else {
                    return no_stage();
                };
                Step::stay(stage.fly_along(&mut self.path, &stage.approach_grid, tick, yaw, p))
            }
            None => {
                // At the goal: face the unknown, look, and it is served.
                let at = self.path.end().unwrap_or(here);
                let yaw = facing.y.atan2(facing.x);
                // This tick's look, taken facing it, serves it.
                if settled(yaw) && self.last_look_s == Some(tick.now) {
                    self.drop_goal(true);
                }
                Step::stay(Command::Position { p_world: at, yaw })
            }
        }
    }
}
