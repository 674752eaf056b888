//! DoorFollow: no door from the hover point; fly the route round the roof's
//! footprint (the side of the expected door first), looking at the wall, a
//! stereo frame mapped and the path replanned on the voxel map at 2 Hz.

use super::super::context::MissionContext;
use super::super::{ActivePhase, PhaseBehaviour, Step, Tick, Transition};
use super::closer::DoorCloser;
use super::path::FlightPath;
use super::{no_stage, to_approach, trace_path};
use doorstep_core::{Command, Vec2, Vec3};
use doorstep_planning::route::{
    FootprintRoute, Replan, RouteLeg, find_path, footprint_route, plan_route_path, replan_path,
    to_flight_height,
};

/// How far the camera turns from the way ahead toward the house (rad):
/// 30 deg keeps the way ahead 15 deg inside the 90 deg view.
const LOOK_TOWARD_HOUSE_RAD: f32 = 30.0 * std::f32::consts::PI / 180.0;

/// The DoorFollow phase: the path round the house and where along it.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct DoorFollow {
    path: FlightPath,
    planned: bool,
    last_look_s: Option<f64>,
    /// The route as planned, for turning back.
    route: Option<FootprintRoute>,
    /// Whether the first leg was found blocked and the route turned back
    /// to go round the other way.
    turned_back: bool,
    /// Back from elsewhere ([`super::closer::DoorCloser`]): the way to the
    /// next waypoint is planned again from where the drone is.
    rejoin: bool,
}

/// Blocked on the route's second leg, the drone goes on from a point of
/// the path up to this far ahead (m of path) that the voxel map leaves a
/// way to, rather than give up the rest of the house.
const SKIP_AHEAD_M: f32 = 8.0;

impl DoorFollow {
    /// The way to the next point is blocked, and the route has already
    /// turned back: the rest of the path from the first point within
    /// [`SKIP_AHEAD_M`] that a detour on the voxel map reaches, or why not.
    fn skip_ahead(&mut self, ctx: &MissionContext, here: Vec3) -> Result<(), String> {
        let Some(stage) = ctx.door.as_ref() else {
            return Err("no door stage (internal)".into());
        };
        let cfg = &ctx.config.door;
        let mut along = 0.0;
        let points = self.path.points();
        for k in self.path.next_index() + 1..points.len() {
            along += points[k].distance(points[k - 1]);
            if along > SKIP_AHEAD_M {
                break;
            }
            let mut rest = vec![here];
            rest.extend_from_slice(&points[k..]);
            let detoured = match replan_path(&rest, &stage.voxels, &stage.grid, &cfg.replan) {
                Ok(Replan::Clear) => rest,
                Ok(Replan::Detoured { path, .. }) => path,
                Err(_) => continue,
            };
            self.path = FlightPath::new(detoured);
            return Ok(());
        }
        Err(format!(
            "the route had already turned back, and no point of it within {SKIP_AHEAD_M} m \
             ahead can be reached"
        ))
    }

    /// The same route, to be rejoined from wherever the drone is next.
    pub(crate) fn rejoining(&self) -> Self {
        Self {
            rejoin: true,
            ..self.clone()
        }
    }

    /// The first leg is blocked: the path from `here` back to the entry
    /// and round the other way (the route's second leg), or why not.
    fn turn_back(&mut self, ctx: &MissionContext, here: Vec3, z: f32) -> Result<(), String> {
        let (Some(route), Some(stage)) = (self.route.as_ref(), ctx.door.as_ref()) else {
            return Err("no route to turn back on (internal)".into());
        };
        let other_way = FootprintRoute {
            waypoints: route
                .waypoints
                .iter()
                .filter(|w| w.leg == RouteLeg::Second)
                .copied()
                .collect(),
            ..route.clone()
        };
        if other_way.waypoints.is_empty() {
            return Err("the first leg went all the way round".into());
        }
        let cfg = &ctx.config.door;
        let path = plan_route_path(&stage.grid, here.truncate(), &other_way, &cfg.route)
            .map_err(|e| e.to_string())?;
        self.path = FlightPath::new(to_flight_height(&path.points, z));
        self.turned_back = true;
        Ok(())
    }
}

impl PhaseBehaviour for DoorFollow {
    fn on_active(&mut self, ctx: &mut MissionContext, tick: &mut Tick<'_>) -> Step {
        if let Err(reason) = ctx.ensure_door_stage() {
            return Step::then(Command::Hover, Transition::Fail(reason));
        }
        let cfg = ctx.config.door.clone();
        let here = tick.p();
        let Some(stage) = ctx.door.as_ref() else {
            return no_stage();
        };
        // At the approach's height, not the hover height: a garage's eaves
        // can hang to about 2.2 m (2.6 m walls, a 0.7 m overhang pitched
        // 30 deg), and the top of the drone at the hover height is 2.4 m.
        let z = stage.ground_z + cfg.final_height_m;
        if !self.planned {
            self.planned = true;
            let route = footprint_route(
                &stage.footprint,
                here.truncate(),
                stage.route_prior(),
                &cfg.route,
            )
            .and_then(|route| {
                plan_route_path(&stage.grid, here.truncate(), &route, &cfg.route)
                    .map(|r| (route, r))
            });
            match route {
                Ok((route, r)) => {
                    self.route = Some(route);
                    self.path = FlightPath::new(to_flight_height(&r.points, z));
                    trace_path(&mut ctx.trace, tick.now, "route", self.path.points());
                }
                Err(e) => {
                    let reason = format!("path blocked: no route round the house: {e}");
                    return Step::then(Command::Hover, Transition::Fail(reason));
                }
            }
        }
        if self.rejoin {
            self.rejoin = false;
            if let Some(target) = self.path.next_point()
                && let Ok(flat) = find_path(
                    &stage.grid,
                    here.truncate(),
                    target.truncate(),
                    cfg.route.snap_radius_m,
                )
            {
                let after = self.path.next_index() + 1;
                let mut path = vec![here];
                path.extend(flat.iter().skip(1).map(|p| p.extend(z)));
                path.extend_from_slice(self.path.points().get(after..).unwrap_or(&[]));
                self.path = FlightPath::new(path);
                trace_path(&mut ctx.trace, tick.now, "route", self.path.points());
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
                return no_stage();
            };
            if stage.door_found(&cfg) {
                return to_approach();
            }
            if stage.far_lead().is_some() {
                let back = ActivePhase::DoorFollow(self.rejoining());
                return Step::then(
                    Command::Hover,
                    Transition::To(ActivePhase::DoorCloser(DoorCloser::then(back))),
                );
            }
            // A side yard the route's grid closes (its roofs' eaves and its
            // 0.3 m margin leave a 3-4 m gap between two garages a metre or
            // two wide, and stereo's noise on both walls fills that) is
            // tried again on the approach's grid: roofs without their
            // eaves, which the drone at 1.5 m flies under, and the
            // approach's 0.1 m margin. The voxel map's check of every
            // segment stands either way.
            let replanned = (!self.path.is_done()).then(|| {
                let mut again = |grid| {
                    stage.replan_rest(grid, tick.now, here, &mut self.path, &cfg, &mut ctx.trace)
                };
                again(&stage.grid).or_else(|_| again(&stage.approach_grid))
            });
            if let Some(Err(e)) = replanned {
                // Blocked on the way round: back, and round the other way
                // (a narrow side yard on one side is common); blocked on
                // that too, hold.
                let turned = if self.turned_back {
                    self.skip_ahead(ctx, here)
                } else {
                    self.turn_back(ctx, here, z)
                };
                match turned {
                    Ok(()) => trace_path(&mut ctx.trace, tick.now, "route", self.path.points()),
                    Err(why) => {
                        let reason =
                            format!("path blocked on the route round the house: {e} ({why})");
                        return Step::then(Command::Hover, Transition::Fail(reason));
                    }
                }
            }
        }
        let Some(stage) = ctx.door.as_ref() else {
            return no_stage();
        };
        let finished = (self.path.is_done() || self.path.on_last_leg())
            && self.path.end().is_none_or(|end| tick.arrived(ctx, end));
        let Some(goal) = self.path.next_point().filter(|_| !finished) else {
            let reason = format!(
                "door not found: flew the route round the house ({} stereo frames) and saw no \
                 front door on the chosen roof's footprint: hover and report, the package kept",
                stage.frames
            );
            return Step::then(Command::Hover, Transition::Fail(reason));
        };
        // Look ahead, turned toward the house: the way ahead stays inside
        // the camera's 90 deg view (a neighbour's wall across a narrow side
        // yard is mapped before the drone reaches it; the aerial grid is off
        // by the wind's unseen push), and the house's walls fill the rest.
        let to_house: Vec2 = stage.house_center() - here.truncate();
        let ahead: Vec2 = goal.truncate() - here.truncate();
        let yaw = if ahead.length() > 0.2 && to_house.length() > 1e-3 {
            let travel = ahead.y.atan2(ahead.x);
            let side = ahead.perp_dot(to_house).signum();
            travel + side * LOOK_TOWARD_HOUSE_RAD
        } else {
            to_house.y.atan2(to_house.x)
        };
        // Through the waypoints, checked on the approach's grid (the
        // obstacles as they stand at this height) and the voxel map.
        Step::stay(stage.fly_along(&mut self.path, &stage.approach_grid, tick, yaw, goal))
    }
}
