//! DoorApproach: the door's fused pose gives the drop point, 1 m out along
//! its normal on the ground. Down to the final height where the drone is,
//! then A* to the point above the drop point on the planning grid with the
//! obstacles near the door taken out (the eaves and a porch roof, which the
//! aerial image calls roof, overhang the last metre; the drone flies under
//! them), replanned on the voxel map at 2 Hz while it goes on looking at
//! the door, facing it; there, land.

use super::super::context::MissionContext;
use super::super::land::Land;
use super::super::{ActivePhase, PhaseBehaviour, Step, Tick, Transition};
use super::path::FlightPath;
use super::{DoorStage, back_to_route, no_stage, trace_path};
use crate::trace::TraceEvent;
use doorstep_core::{Command, Vec2, Vec3};
use doorstep_planning::route::{DRONE_RADIUS_M, PlanningGrid, Replan, find_path, replan_path};

/// The drop point moves the plan only when the fused door moves it more
/// than this (m).
const REPLAN_ON_MOVE_M: f32 = 0.3;

/// The planning grid's obstacles this near the door (m) come out: the drop
/// point is 1 m out and eaves overhang up to a metre; the voxel map, which
/// the front camera has been filling while looking at the door, guards it.
const OPEN_NEAR_DOOR_M: f32 = 3.5;

/// And the way out from the door along its normal, this far (m) and this
/// wide either side of the normal (m): where people walk to a door is open,
/// whatever the aerial image calls it (a porch roof 2-3 m deep over the
/// door and its steps reaches past [`OPEN_NEAR_DOOR_M`]'s circle, whose
/// edge then lies in the porch roof's inflated rim, an island with no way
/// in). The voxel map guards what is really there.
const WALK_OUT_M: f32 = 6.0;

/// See [`WALK_OUT_M`] (m): the drone's 0.4 m, its margin and as much again.
const WALK_HALF_WIDTH_M: f32 = 0.9;

/// Distance from `p` to the segment `a`-`b` (m).
fn distance_to_segment(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let t = if ab.length_squared() > 0.0 {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance(a + ab * t)
}

/// When the voxel map shows something within the drone's radius of the
/// point above the drop point (a plant pot by the door, or stereo's noise
/// on the wall beside a door in a corner), the hover point is the free one
/// nearest it on rings this far out (m). The release is scored within 1 m
/// of the drop point.
const GOAL_RINGS_M: [f32; 4] = [0.0, 0.15, 0.3, 0.45];

/// The way down from the hover point is checked on the voxel map until
/// the drone's underside is this high over the ground (m): above stereo's
/// error on the ground (the land check's `ColumnConfig::min_height_m`). A
/// bush by the door stands 0.5-1.5 m.
const COLUMN_FLOOR_M: f32 = 0.3;

/// Whether the voxel map leaves the hover point `p` and the way down from
/// it to the ground at `ground_z` free: the drone's sphere swept down until
/// its underside is [`COLUMN_FLOOR_M`] over the ground, and the column of
/// the drone's radius below that sphere down to the same height. The
/// sphere alone misses the rim of the way down: a bush 0.55 m tall whose
/// near side stood 0.38 m from the axis passed it and was touched on the
/// last half metre of the landing (house 8383).
fn way_down_is_clear(voxels: &doorstep_mapping::VoxelMap, p: Vec3, ground_z: f32) -> bool {
    let floor = ground_z + COLUMN_FLOOR_M;
    let low = p.truncate().extend((floor + DRONE_RADIUS_M).min(p.z));
    !voxels.segment_collides(p, low, DRONE_RADIUS_M)
        && !voxels.column_collides(p.truncate(), floor, low.z, DRONE_RADIUS_M)
}

/// Headings tried on each ring.
const GOAL_RING_STEPS: usize = 12;

/// With no free hover point, the drone flies on toward the drop point
/// until this near (m), the map growing as it goes, and then gives up.
const GIVE_UP_WITHIN_M: f32 = 1.2;

/// Farther than this from the next point of the path (m), the drone faces
/// the way it flies; nearer, the door.
const FACE_TRAVEL_BEYOND_M: f32 = 0.8;

/// The DoorApproach phase.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DoorApproach {
    path: FlightPath,
    drop: Option<Vec3>,
    grid: Option<Box<PlanningGrid>>,
    /// The door point `grid` was opened round.
    opened_at: Option<Vec2>,
    last_look_s: Option<f64>,
    /// Whether the planned hover point was free in the voxel map.
    goal_free: bool,
    /// Looks taken at the hover point with the door not yet seen from a
    /// second place ([`DoorStage::door_confirmed`]).
    unconfirmed_looks: usize,
}

/// Looks at the hover point (at 2 Hz) that may confirm the door from there
/// before its fix is dropped and the route taken up again.
const CONFIRM_LOOKS: usize = 4;

/// Where the approach goes, from the door track.
#[derive(Debug, Clone, Copy)]
struct Goals {
    /// The drop point (ground).
    drop: Vec3,
    /// The door's point.
    door: Vec3,
    /// The door's horizontal outward normal (unit).
    n: Vec2,
}

/// The approach's goals from the track.
fn goals(ctx: &MissionContext) -> Option<Goals> {
    let cfg = &ctx.config.door;
    let stage = ctx.door.as_ref()?;
    let est = stage.track.estimate()?;
    let n = est.normal_world.truncate();
    let n = (n.length() > 1e-3).then(|| n.normalize())?;
    let drop = est.drop_point(cfg.drop_offset_m, stage.ground_z).ok()?;
    Some(Goals {
        drop,
        door: est.point_world,
        n,
    })
}

/// A blocked path is flown as far as the voxel map shows it clear, less
/// this (m), when that is at least [`MIN_ADVANCE_M`].
const PREFIX_MARGIN_M: f32 = 0.3;

/// See [`PREFIX_MARGIN_M`] (m).
const MIN_ADVANCE_M: f32 = 0.5;

/// The start of `path` the voxel map shows clear for the drone's sphere,
/// [`PREFIX_MARGIN_M`] short of the first point that is not; `None` when
/// that is under [`MIN_ADVANCE_M`] of travel.
fn clear_prefix(path: &[Vec3], voxels: &doorstep_mapping::VoxelMap) -> Option<Vec<Vec3>> {
    const STEP_M: f32 = 0.1;
    let mut out = vec![*path.first()?];
    let mut travelled = 0.0f32;
    let mut last = out[0];
    let mut blocked = false;
    'segments: for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        let n = ((b - a).length() / STEP_M).ceil().max(1.0) as usize;
        for k in 1..=n {
            let p = a.lerp(b, k as f32 / n as f32);
            if voxels.segment_collides(last, p, DRONE_RADIUS_M) {
                blocked = true;
                break 'segments;
            }
            travelled += last.distance(p);
            last = p;
        }
        out.push(b);
    }
    if !blocked {
        return Some(path.to_vec());
    }
    // Back off the margin along the way flown.
    let keep = travelled - PREFIX_MARGIN_M;
    if keep < MIN_ADVANCE_M {
        return None;
    }
    let mut prefix = vec![out[0]];
    let mut left = keep;
    for w in path.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = a.distance(b);
        if len >= left {
            prefix.push(a.lerp(b, if len > 0.0 { left / len } else { 0.0 }));
            return Some(prefix);
        }
        left -= len;
        prefix.push(b);
    }
    Some(prefix)
}

impl DoorApproach {
    /// Plans from `here` to the point above `drop` at height `z`: down to
    /// `z` first, then the grid path with the door's surroundings open,
    /// then checked and detoured on the voxel map.
    fn plan(
        &mut self,
        ctx: &mut MissionContext,
        now: f64,
        here: Vec3,
        goals: Goals,
        z: f32,
    ) -> Result<(), String> {
        let Goals { drop, door, n } = goals;
        let cfg = ctx.config.door.clone();
        let Some(stage) = ctx.door.as_ref() else {
            return Err("no door stage (internal)".into());
        };
        // The approach grid opened round the door, again only when the
        // fused door has moved.
        let (d, out) = (door.truncate(), door.truncate() + n * WALK_OUT_M);
        let opened = |g: &PlanningGrid| {
            g.without_obstacles_where(|c| {
                c.distance(d) <= OPEN_NEAR_DOOR_M
                    || distance_to_segment(c, d, out) <= WALK_HALF_WIDTH_M
            })
        };
        let grid = match (self.grid.take(), self.opened_at) {
            (Some(g), Some(at)) if at.distance(d) <= REPLAN_ON_MOVE_M => *g,
            _ => {
                self.opened_at = Some(d);
                opened(&stage.approach_grid)
            }
        };
        let hits = |p: Vec3| !way_down_is_clear(&stage.voxels, p, drop.z);
        let candidates = GOAL_RINGS_M.iter().flat_map(|r| {
            let steps = if *r == 0.0 { 1 } else { GOAL_RING_STEPS };
            (0..steps).map(move |k| {
                let a = k as f32 * std::f32::consts::TAU / steps as f32;
                // The ring starts out along the normal.
                let d = Vec2::new(n.x * a.cos() - n.y * a.sin(), n.x * a.sin() + n.y * a.cos());
                (drop.truncate() + d * *r).extend(z)
            })
        });
        let free_goal = candidates.into_iter().find(|p| !hits(*p));
        let goal = match free_goal {
            Some(g) => g,
            None if here.truncate().distance(drop.truncate()) > GIVE_UP_WITHIN_M => {
                // On toward it, to a point short of it, looking.
                let back = (here.truncate() - drop.truncate()).normalize_or_zero();
                (drop.truncate() + back * (0.8 * GIVE_UP_WITHIN_M)).extend(z)
            }
            None => {
                return Err(format!(
                    "path blocked: the voxel map shows something within {DRONE_RADIUS_M} m of \
                     every point within {:.2} m of the point above the drop point ({:.1}, \
                     {:.1}), or of the way down from it: hover and report, the package kept",
                    GOAL_RINGS_M[GOAL_RINGS_M.len() - 1],
                    drop.x,
                    drop.y
                ));
            }
        };
        self.goal_free = free_goal.is_some();
        let search = |g: &PlanningGrid| {
            find_path(g, here.truncate(), goal.truncate(), cfg.route.snap_radius_m)
        };
        // Trees whose canopies close every way on the grid are flown
        // under (the voxel map, filled by the camera facing the way it
        // flies, holds their trunks and what hangs low).
        let (grid, flat, purpose) = match search(&grid) {
            Ok(flat) => (grid, flat, "approach"),
            Err(e) => {
                let under = opened(&stage.canopy_grid);
                match search(&under) {
                    Ok(flat) => (under, flat, "approach under the canopies"),
                    Err(_) => {
                        return Err(format!(
                            "path blocked: no path to the point above the drop point \
                             ({:.1}, {:.1}), not even under the trees' canopies: {e}",
                            goal.x, goal.y
                        ));
                    }
                }
            }
        };
        let mut path = vec![here, here.truncate().extend(z)];
        path.extend(flat.iter().skip(1).map(|p| p.extend(z)));
        if path.last().is_some_and(|l| l.truncate() != goal.truncate()) {
            path.push(goal);
        }
        // Checked on the voxel map before it is flown. Blocked, the drone
        // flies the part of the grid path the map shows clear and plans
        // again there: the map that blocks it was built from farther away,
        // where stereo's depth error is four times what it is at half the
        // range (a corner of an L fills with noise seen from the street).
        let path = match replan_path(&path, &stage.voxels, &grid, &cfg.replan) {
            Ok(Replan::Clear) => path,
            Ok(Replan::Detoured { path, .. }) => path,
            Err(e) => match clear_prefix(&path, &stage.voxels) {
                Some(prefix) => {
                    self.goal_free = false;
                    prefix
                }
                None => return Err(format!("path blocked on the way to the door: {e}")),
            },
        };
        self.path = FlightPath::new(path);
        self.grid = Some(Box::new(grid));
        trace_path(&mut ctx.trace, now, purpose, self.path.points());
        Ok(())
    }

    /// Lands at `p_world` (facing `yaw`) when the door has been seen from
    /// two places ([`DoorStage::door_confirmed`]). Else hovers there and
    /// looks again; after [`CONFIRM_LOOKS`] looks (`looked`: this tick took
    /// one) with no second sighting, the fix was a box on something seen
    /// from one place only: it is dropped and the route taken up again.
    fn land_if_confirmed(
        &mut self,
        ctx: &mut MissionContext,
        now: f64,
        looked: bool,
        p_world: Vec3,
        yaw: f32,
    ) -> Step {
        let hold = Command::Position { p_world, yaw };
        if ctx.door.as_ref().is_some_and(DoorStage::door_confirmed) {
            return Step::then(hold, Transition::To(ActivePhase::Land(Land)));
        }
        if looked {
            self.unconfirmed_looks += 1;
        }
        if self.unconfirmed_looks < CONFIRM_LOOKS {
            return Step::stay(hold);
        }
        if let Some(stage) = ctx.door.as_mut() {
            stage.track.clear();
        }
        ctx.trace.events.push(TraceEvent::PerceptionFailed {
            time_s: now,
            reason: format!(
                "the door was seen from one place only and not again in {CONFIRM_LOOKS} looks \
                 from in front of it: the fix is dropped and the route taken up again"
            ),
        });
        back_to_route()
    }
}

impl PhaseBehaviour for DoorApproach {
    fn on_active(&mut self, ctx: &mut MissionContext, tick: &mut Tick<'_>) -> Step {
        let cfg = ctx.config.door.clone();
        let here = tick.p();
        let Some(ground_z) = ctx.door.as_ref().map(|s| s.ground_z) else {
            return no_stage();
        };
        let z = ground_z + cfg.final_height_m;
        let looking = self
            .last_look_s
            .is_none_or(|t| tick.now - t >= cfg.look_period_s);
        if looking {
            self.last_look_s = Some(tick.now);
            ctx.door_look(tick.now, tick.sensors);
        }
        let Some(g) = goals(ctx) else {
            // A track emptied by the look (its fix lay on a garage door)
            // sends the drone back to the route; any other loss is a bug.
            if ctx.door.as_ref().is_some_and(|s| s.track.is_empty()) {
                return back_to_route();
            }
            let reason =
                "door lost: the track holds no estimate of the door (internal)".to_string();
            return Step::then(Command::Hover, Transition::Fail(reason));
        };
        let (drop, n) = (g.drop, g.n);
        let yaw = (-n.y).atan2(-n.x);
        let moved = self
            .drop
            .is_none_or(|d| (d - drop).truncate().length() > REPLAN_ON_MOVE_M);
        if moved {
            self.drop = Some(drop);
            if let Err(reason) = self.plan(ctx, tick.now, here, g, z) {
                return Step::then(Command::Hover, Transition::Fail(reason));
            }
        } else if looking && !self.path.is_done() {
            let (Some(stage), Some(grid)) = (ctx.door.as_ref(), self.grid.as_ref()) else {
                return no_stage();
            };
            match stage.replan_rest(grid, tick.now, here, &mut self.path, &cfg, &mut ctx.trace) {
                Ok(_) => {}
                Err(e) => {
                    // The map has grown: choose the hover point again, and
                    // give up only when that finds none near the door.
                    if let Err(reason) = self.plan(ctx, tick.now, here, g, z) {
                        let reason = format!("path blocked on the way to the door: {e}; {reason}");
                        return Step::then(Command::Hover, Transition::Fail(reason));
                    }
                }
            }
        } else if looking
            && !self.goal_free
            && let Err(reason) = self.plan(ctx, tick.now, here, g, z)
        {
            return Step::then(Command::Hover, Transition::Fail(reason));
        }
        if self.path.is_done() && !self.goal_free {
            // Short of the drop point with no free hover point yet: choose
            // again from here (it gives up this near).
            if let Err(reason) = self.plan(ctx, tick.now, here, g, z) {
                return Step::then(Command::Hover, Transition::Fail(reason));
            }
        }
        let Some(goal) = self.path.next_point() else {
            return self.land_if_confirmed(ctx, tick.now, looking, here, yaw);
        };
        if self.path.on_last_leg() && tick.arrived(ctx, goal) {
            self.path.finish();
            // The hover point was free when it was chosen; the map has
            // grown on the way (a low bush beside it, seen only as the
            // drone came near), so the way down is checked again before
            // the landing, and a point taken since is chosen anew.
            if self.goal_free {
                let clear_now = ctx
                    .door
                    .as_ref()
                    .is_some_and(|s| way_down_is_clear(&s.voxels, goal, g.drop.z));
                if clear_now {
                    return self.land_if_confirmed(ctx, tick.now, looking, goal, yaw);
                }
                self.goal_free = false;
                if let Err(reason) = self.plan(ctx, tick.now, here, g, z) {
                    return Step::then(Command::Hover, Transition::Fail(reason));
                }
            }
        }
        // Facing the way it flies while the next point is far (what it may
        // run into is mapped before it gets there: a wall seen edge-on
        // from the side is not), facing the door near it.
        let ahead = goal.truncate() - here.truncate();
        let yaw = if ahead.length() > FACE_TRAVEL_BEYOND_M {
            ahead.y.atan2(ahead.x)
        } else {
            yaw
        };
        // Through the waypoints, checked on the grid the path was planned
        // on and the voxel map.
        let (Some(stage), Some(grid)) = (ctx.door.as_ref(), self.grid.as_deref()) else {
            return Step::stay(Command::Position { p_world: goal, yaw });
        };
        Step::stay(stage.fly_along(&mut self.path, grid, tick, yaw, goal))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use doorstep_mapping::{VoxelMap, VoxelMapConfig};

    /// A map of `cloud` seen twice from 1.5 m up at the origin: a voxel is
    /// occupied from two hits on.
    fn seen_twice(cloud: &[Vec3]) -> VoxelMap {
        let mut map = VoxelMap::new(VoxelMapConfig::default()).unwrap_or_else(|e| panic!("{e}"));
        for _ in 0..2 {
            map.insert_point_cloud(Vec3::new(0.0, 0.0, 1.5), cloud, 0.0);
        }
        map
    }

    /// The hand-made house's door stage with a door at (2, 5.2) seen from
    /// each of `viewpoints` (1.5 m up).
    fn door_seen_from(viewpoints: &[Vec2]) -> MissionContext {
        let mut ctx = crate::mission::testing::door_context();
        ctx.ensure_door_stage().unwrap_or_else(|e| panic!("{e}"));
        let stage = ctx.door.as_mut().unwrap_or_else(|| panic!("no stage"));
        for (k, v) in viewpoints.iter().enumerate() {
            let observation = doorstep_perception::door::DoorObservation {
                stamp_s: k as f64 * 0.5,
                point_world: Vec3::new(2.0, 5.2, 1.0),
                normal_world: Vec3::Y,
                viewpoint_world: v.extend(1.5),
            };
            stage
                .track
                .observe(observation)
                .unwrap_or_else(|e| panic!("{e}"));
        }
        ctx
    }

    #[test]
    fn a_door_seen_from_one_place_is_looked_at_again_then_dropped() {
        let hover = Vec3::new(2.0, 6.2, 1.5);
        let yaw = -std::f32::consts::FRAC_PI_2;
        // Three frames 0.1 m apart: one place.
        let mut ctx = door_seen_from(&[
            Vec2::new(2.0, 8.0),
            Vec2::new(2.05, 8.0),
            Vec2::new(2.1, 8.0),
        ]);
        let mut approach = DoorApproach::default();
        for k in 0..CONFIRM_LOOKS - 1 {
            let step = approach.land_if_confirmed(&mut ctx, 10.0 + k as f64, true, hover, yaw);
            assert_eq!(step.next, Transition::Stay, "look {k}");
        }
        let step = approach.land_if_confirmed(&mut ctx, 12.0, true, hover, yaw);
        assert!(
            matches!(step.next, Transition::To(ActivePhase::DoorFollow(_))),
            "{:?}",
            step.next
        );
        assert!(ctx.door.as_ref().is_some_and(|s| s.track.is_empty()));
        assert!(ctx.trace.events.iter().any(|e| matches!(
            e,
            TraceEvent::PerceptionFailed { reason, .. } if reason.contains("one place")
        )));
        // Seen again from 0.8 m aside: it lands at once.
        let mut ctx = door_seen_from(&[Vec2::new(2.0, 8.0), Vec2::new(2.8, 8.0)]);
        let step = DoorApproach::default().land_if_confirmed(&mut ctx, 10.0, false, hover, yaw);
        assert!(
            matches!(step.next, Transition::To(ActivePhase::Land(_))),
            "{:?}",
            step.next
        );
    }

    /// A map with a wall of occupied voxels across x = 3 m at 1-2 m up.
    fn wall_at_x3() -> VoxelMap {
        let cloud: Vec<Vec3> = (0..40)
            .flat_map(|j| {
                (0..10).map(move |k| Vec3::new(3.0, -2.0 + 0.1 * j as f32, 1.0 + 0.1 * k as f32))
            })
            .collect();
        seen_twice(&cloud)
    }

    #[test]
    fn a_bush_under_the_hover_point_closes_its_way_down_and_the_ground_does_not() {
        // A bush 0.7 m tall round (2, 0), and the ground round it, seen
        // twice from 1.5 m up.
        let bush = (0..8).flat_map(|i| {
            (0..8).flat_map(move |j| {
                (0..7).map(move |k| {
                    Vec3::new(
                        1.7 + 0.08 * i as f32,
                        -0.3 + 0.08 * j as f32,
                        0.1 * k as f32,
                    )
                })
            })
        });
        let ground = (0..40).flat_map(|i| {
            (0..40).map(move |j| Vec3::new(0.1 * i as f32, -2.0 + 0.1 * j as f32, 0.0))
        });
        let cloud: Vec<Vec3> = bush.chain(ground).collect();
        let map = seen_twice(&cloud);
        // 1.5 m over the bush: the hover point itself is clear, the way
        // down is not.
        let over_bush = Vec3::new(2.0, 0.0, 1.5);
        assert!(!map.segment_collides(over_bush, over_bush, DRONE_RADIUS_M));
        assert!(!way_down_is_clear(&map, over_bush, 0.0));
        // Over bare ground 1.5 m from the bush: clear to the floor.
        assert!(way_down_is_clear(&map, Vec3::new(2.0, 1.5, 1.5), 0.0));
    }

    #[test]
    fn a_low_bush_beside_the_way_down_closes_it() {
        // A bush's near face 0.3-0.5 m up in the voxels from x = 2.4 on,
        // seen twice from 1.5 m up at the origin: 0.38 m from the axis
        // through (2.02, 0), as house 8383's was from its hover point.
        let face: Vec<Vec3> = (0..6)
            .flat_map(|j| {
                (0..2).map(move |k| Vec3::new(2.43, -0.25 + 0.1 * j as f32, 0.35 + 0.1 * k as f32))
            })
            .collect();
        let map = seen_twice(&face);
        // The sphere swept until its underside is 0.3 m up passes it; the
        // drone landing there would not.
        let beside = Vec3::new(2.02, 0.0, 1.5);
        let low = Vec3::new(2.02, 0.0, COLUMN_FLOOR_M + DRONE_RADIUS_M);
        assert!(!map.segment_collides(beside, low, DRONE_RADIUS_M));
        assert!(!way_down_is_clear(&map, beside, 0.0));
        // 0.3 m farther off, the way down is clear.
        assert!(way_down_is_clear(&map, Vec3::new(1.7, 0.0, 1.5), 0.0));
    }

    #[test]
    fn a_blocked_path_is_flown_to_short_of_the_first_blocked_point() {
        let map = wall_at_x3();
        let path = [
            Vec3::new(0.0, 0.0, 1.5),
            Vec3::new(1.0, 0.0, 1.5),
            Vec3::new(6.0, 0.0, 1.5),
        ];
        let prefix = clear_prefix(&path, &map).unwrap_or_else(|| panic!("0 m flown"));
        let end = prefix[prefix.len() - 1];
        // The sphere (0.4 m) touches the wall's voxels from about x = 2.6 m;
        // the prefix stops the margin short of that, on the path.
        assert!(end.x > 1.8 && end.x < 2.4, "{end}");
        assert!(end.y.abs() < 1e-5 && prefix[1] == path[1], "{prefix:?}");
    }

    #[test]
    fn a_clear_path_is_kept_whole_and_one_blocked_at_once_is_not_flown() {
        let map = wall_at_x3();
        let clear = [Vec3::new(0.0, 0.0, 1.5), Vec3::new(0.0, 5.0, 1.5)];
        assert_eq!(clear_prefix(&clear, &map), Some(clear.to_vec()));
        let at_once = [Vec3::new(2.3, 0.0, 1.5), Vec3::new(6.0, 0.0, 1.5)];
        assert_eq!(clear_prefix(&at_once, &map), None);
    }
}
