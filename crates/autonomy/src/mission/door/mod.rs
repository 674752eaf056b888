//! The front-door stage (paper Sec. V): after the descent to the hover
//! height in front of the house, find the recipient's front door with the
//! front stereo camera and land 1 m in front of it.
//!
//! ```text
//! Descend -> DoorSearch -> DoorApproach -> Land -> Release
//!    |           |   ^          ^  ^
//!    |           v   |          |  |
//!    |        DoorFollow -------+  |    (door not found: Failed, the package kept)
//!    +------> DoorExplore ---------+    (the frontier baseline)
//! ```
//!
//! * [`search`]: yaw to each of `DoorConfig::search_yaws_deg` about the
//!   house's direction (the paper's +-45 deg), one stereo frame each.
//! * [`follow`]: no door yet: the route round the roof's footprint
//!   (`doorstep_planning::route`), the side of the expected door first,
//!   looking at the wall, a frame and a replan on the voxel map at 2 Hz.
//! * [`explore`]: the paper's baseline instead of the search and the
//!   route (`DoorConfig::explore`): frontier exploration on the voxel map
//!   within a radius of the descent spot, until the door is seen.
//! * [`approach`]: the door's fused pose gives the drop point 1 m out;
//!   down to the final height, A* on a grid under the eaves to the point
//!   above it, replanned on the voxel map at 2 Hz, and land.
//!
//! Each phase that moves holds a [`path::FlightPath`] and is steered
//! through it ([`steer`]: to a point 0.6 m ahead on it whose straight way
//! is clear), its rest checked on the voxel map at every look
//! ([`DoorStage::replan_rest`]).
//!
//! Every frame ([`DoorStage::look`]) is mapped into the voxel map (the
//! paper's OctoMap) and searched for doors; a door's pose comes from its box
//! and the depth (`doorstep_perception::door`), and only a door on the
//! chosen roof's footprint, facing the front, joins the track.

pub mod approach;
pub mod closer;
pub(crate) mod depth;
pub mod explore;
pub mod follow;
pub mod garage;
mod grids;
pub mod path;
pub mod search;
pub mod shape;
pub mod steer;
mod wall;

pub use depth::{FrontDepth, StereoDepth};
pub use grids::{APPROACH_MARGIN_M, EAVES_M};
use grids::{occupied_points, roof_footprint, under_canopies, without_eaves};
pub use wall::ARRIVAL_ROOF_SLACK_M;

use super::config::DoorConfig;
use crate::trace::{DoorShot, Snapshot, TraceEvent};
use doorstep_core::{DepthImage, LabelMap, Sensors, Vec2, Vec3};
use doorstep_mapping::{AerialOccupancyGrid, VoxelMap, VoxelMapConfig};
use doorstep_perception::door::{
    DoorDetector, DoorError, DoorKind, DoorObservation, DoorTrack, estimate_door_pose,
};
use doorstep_planning::route::{
    GridConfig, PlanningGrid, Replan, RoofFootprint, check_front_door, footprint_from_roof_mask,
    replan_path,
};

/// How far apart (m, x-y) two of the camera's places must be among a
/// door's agreeing observations before the drone lands at it
/// ([`DoorStage::door_confirmed`]): a second look from half a metre aside
/// sees the wall from another angle, where a box on a shadow or a patch of
/// siding seldom comes back.
pub const MIN_VIEWPOINT_SPREAD_M: f32 = 0.5;

/// The median depth inside a box (m), `None` with no depth there.
fn median_depth(depth: &DepthImage, bbox: &doorstep_perception::door::ImageBox) -> Option<f32> {
    let (u0, v0) = (bbox.u_min.max(0.0) as usize, bbox.v_min.max(0.0) as usize);
    let (u1, v1) = (
        (bbox.u_max.max(0.0) as usize).min(depth.width),
        (bbox.v_max.max(0.0) as usize).min(depth.height),
    );
    let mut zs: Vec<f32> = (v0..v1)
        .flat_map(|v| (u0..u1).map(move |u| (u, v)))
        .filter_map(|(u, v)| depth.get(u, v))
        .filter(|z| z.is_finite() && *z > 0.0)
        .collect();
    if zs.is_empty() {
        return None;
    }
    let mid = zs.len() / 2;
    let (_, m, _) = zs.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
    Some(*m)
}

/// What a door phase does when the stage it should have is missing: a bug,
/// not something a sensor can cause; it hovers and fails, saying so.
pub(crate) fn no_stage() -> super::Step {
    super::Step::then(
        doorstep_core::Command::Hover,
        super::Transition::Fail("no door stage (internal)".into()),
    )
}

/// Hover, then approach the door: what every phase of the stage does once
/// the track holds the door.
pub(crate) fn to_approach() -> super::Step {
    super::Step::then(
        doorstep_core::Command::Hover,
        super::Transition::To(super::ActivePhase::DoorApproach(
            approach::DoorApproach::default(),
        )),
    )
}

/// Hover, then take up the route round the house anew: what the approach
/// does once the fix it flew to is dropped (on a garage door, or never seen
/// from a second place).
pub(crate) fn back_to_route() -> super::Step {
    super::Step::then(
        doorstep_core::Command::Hover,
        super::Transition::To(super::ActivePhase::DoorFollow(follow::DoorFollow::default())),
    )
}

/// Writes a path the stage flies to the trace (`TraceEvent::DoorPath`).
pub(crate) fn trace_path(
    trace: &mut crate::trace::MissionTrace,
    now: f64,
    purpose: &str,
    points: &[Vec3],
) {
    trace.events.push(TraceEvent::DoorPath {
        time_s: now,
        purpose: purpose.into(),
        points: points.to_vec(),
    });
}

/// The recipient's front door known from outside the autonomy: the oracle
/// method of EVALUATION.md, which bounds what any way of finding the door
/// could do. Plugged in by the simulator's side; reports name it.
pub trait KnownDoor {
    /// The door's centre and outward normal (unit, horizontal) in the
    /// mission's estimated world frame, for a drone whose estimated pose
    /// is `pose_est` now.
    fn door(&mut self, pose_est: &doorstep_core::Pose) -> Option<(Vec3, Vec3)>;
}

/// The door detector and the depth source the door stage sees through.
pub struct DoorSenses {
    /// Boxes of doors in the left image.
    pub detector: Box<dyn DoorDetector + Send>,
    /// Depth of the left image; `None`: stereo matching with the mission's
    /// `DoorConfig::stereo`.
    pub depth: Option<Box<dyn FrontDepth + Send>>,
    /// The door's pose known from outside (the oracle method): the descent
    /// aims at its drop point and every look observes it, in place of the
    /// detector's boxes. `None` for every other method.
    pub known_door: Option<Box<dyn KnownDoor + Send>>,
}

impl DoorSenses {
    /// The name of the detector and depth, for reports: `oracle+stereo`,
    /// `known+stereo` when the door is known from outside.
    pub fn name(&self) -> String {
        let depth = self.depth.as_ref().map_or("stereo", |d| d.name());
        let doors = if self.known_door.is_some() {
            "known"
        } else {
            self.detector.name()
        };
        format!("{doors}+{depth}")
    }
}

/// What the door stage knows: its maps, the house it flies round, and the
/// door seen so far.
pub struct DoorStage {
    /// The planning grid from the aerial image (obstacles inflated).
    pub grid: PlanningGrid,
    /// The same with every roof shrunk by [`EAVES_M`] first: the walls
    /// stand under the roof's edge, and the approach to a door flies under
    /// the eaves.
    pub approach_grid: PlanningGrid,
    /// The approach grid with the trees taken out as well
    /// ([`under_canopies`]): the approach's way when the canopies close
    /// every other, the voxel map guarding the trunks and low branches.
    pub canopy_grid: PlanningGrid,
    /// The chosen roof's outline and its offset.
    pub footprint: RoofFootprint,
    /// The recipient's roof as the arrival image saw it, straight above the
    /// GPS point: a door must lie as near it as [`Self::footprint`] allows
    /// (with [`ARRIVAL_ROOF_SLACK_M`] for the two views' segmentation). A
    /// roof that a later, lower view merged with a neighbour's (their roofs
    /// touch in the image) makes the neighbour's door look like one on the
    /// chosen footprint; the arrival's view is the one taken over the house.
    pub arrival_footprint: Option<RoofFootprint>,
    /// From the house toward the street (world x, y, unit), when known.
    pub front: Option<Vec2>,
    /// Where the walkway meets the house, seen from above (world x, y;
    /// `doorstep_planning::descent::door_prior`): the search starts facing
    /// it and the route goes that way first.
    pub door_prior: Option<Vec2>,
    /// The ground's height in the estimated world frame (m).
    pub ground_z: f32,
    /// The 3D map from stereo.
    pub voxels: VoxelMap,
    /// Door boxes seen too far for stereo to fix ([`shape::MAX_RANGE_M`]),
    /// near the chosen roof and not at its back: the box centre at its
    /// median depth (estimated world frame). [`closer::DoorCloser`] flies
    /// nearer to look again.
    pub far_sightings: Vec<Vec3>,
    /// Garage door boxes seen within [`garage::GARAGE_RANGE_M`], placed. A
    /// door prior among them was the garage door's, and a door on one is
    /// part of it ([`garage`]).
    pub garage_sightings: Vec<garage::GarageSighting>,
    /// Where the drone has already flown nearer to a far sighting (world
    /// x, y): a lead is followed once.
    pub closer_visits: Vec<Vec2>,
    /// The recipient's front door's observations.
    pub track: DoorTrack,
    /// Whether the door is known from outside (the oracle method's
    /// [`KnownDoor`]): exact, so it needs no second viewpoint.
    pub door_known: bool,
    /// Frames looked at.
    pub frames: usize,
    /// The stereo matcher, when the senses bring no depth of their own.
    stereo: StereoDepth,
}

impl DoorStage {
    /// The stage's maps from the aerial view the spot was chosen in (its
    /// labels, camera and plan: the chosen roof and the front), the ground
    /// `ground_z` (estimated world z, m) below it.
    /// `arrival` is the first image's snapshot, over the GPS point
    /// ([`Self::arrival_footprint`]).
    /// `low_look` (a later down frame, its labels and height above the
    /// ground) adds the obstacles it shows to both planning grids: the
    /// wind pushes the drone about a metre on the way down, which the
    /// odometry sees only in part, so the spot's view may stand off the
    /// truth by that much and the lower, later view much less.
    pub fn new(
        view: &Snapshot,
        arrival: Option<&Snapshot>,
        low_look: Option<&(doorstep_core::CameraFrame, LabelMap, f32)>,
        ground_z: f32,
        config: &DoorConfig,
    ) -> Result<Self, String> {
        let labels = &view.labels;
        let (w, h) = (labels.width(), labels.height());
        let intrinsics = &view.frame.intrinsics.scaled_to(w as u32, h as u32);
        let t_world_cam = &view.frame.t_world_cam_est();
        let height_m = t_world_cam.translation.z - ground_z;
        let roof = &view.plan.roof.to_mask(w, h);
        let front_px = Some(view.plan.front.front_px);
        let aerial = AerialOccupancyGrid::from_labels(labels, intrinsics, height_m, t_world_cam)
            .map_err(|e| format!("the aerial occupancy grid: {e}"))?;
        let grid = PlanningGrid::from_aerial(&aerial, config.grid)
            .map_err(|e| format!("the planning grid: {e}"))?;
        let shrunk_roofs = without_eaves(labels, intrinsics.fx, height_m);
        let under_eaves =
            AerialOccupancyGrid::from_labels(&shrunk_roofs, intrinsics, height_m, t_world_cam)
                .map_err(|e| format!("the aerial occupancy grid under the eaves: {e}"))?;
        let approach_config = GridConfig {
            inflation_margin_m: config.grid.inflation_margin_m.min(APPROACH_MARGIN_M),
            ..config.grid
        };
        let approach_grid = PlanningGrid::from_aerial(&under_eaves, approach_config)
            .map_err(|e| format!("the approach's planning grid: {e}"))?;
        let under_canopy_labels = under_canopies(&shrunk_roofs);
        let under_canopy = AerialOccupancyGrid::from_labels(
            &under_canopy_labels,
            intrinsics,
            height_m,
            t_world_cam,
        )
        .map_err(|e| format!("the aerial occupancy grid under the canopies: {e}"))?;
        let canopy_grid = PlanningGrid::from_aerial(&under_canopy, approach_config)
            .map_err(|e| format!("the approach's planning grid under the canopies: {e}"))?;
        let (grid, approach_grid, canopy_grid) = match low_look {
            Some((frame, labels, height_m)) => {
                let k = frame
                    .intrinsics
                    .scaled_to(labels.width() as u32, labels.height() as u32);
                let t = frame.t_world_cam_est();
                let add = |grid: PlanningGrid, labels: &LabelMap| -> Result<PlanningGrid, String> {
                    let low = AerialOccupancyGrid::from_labels(labels, &k, *height_m, &t)
                        .map_err(|e| format!("the lowest look's occupancy grid: {e}"))?;
                    Ok(grid.with_obstacles(occupied_points(&low), 0.5 * low.resolution_m()))
                };
                let shrunk = without_eaves(labels, k.fx, *height_m);
                let open_canopies = under_canopies(&shrunk);
                (
                    add(grid, labels)?,
                    add(approach_grid, &shrunk)?,
                    add(canopy_grid, &open_canopies)?,
                )
            }
            None => (grid, approach_grid, canopy_grid),
        };
        let footprint = footprint_from_roof_mask(&aerial, roof, &config.route)
            .map_err(|e| format!("the roof's footprint: {e}"))?;
        let arrival_footprint = arrival.and_then(|a| roof_footprint(a, ground_z, config));
        // The image's front direction in the world: the camera's axes u, v
        // turned by its estimated pose.
        let front = front_px.and_then(|f| {
            let w = t_world_cam.transform_vector(Vec3::new(f.x, f.y, 0.0));
            let w = Vec2::new(w.x, w.y);
            (w.length() > 1e-6).then(|| w.normalize())
        });
        let door_prior = view.plan.door_prior.and_then(|d| {
            let c = d.contact_px;
            let p = t_world_cam.transform_point(intrinsics.back_project(c.x, c.y, height_m));
            p.is_finite().then(|| p.truncate())
        });
        let voxels = VoxelMap::new(VoxelMapConfig {
            resolution_m: config.voxel_resolution_m,
            occupancy_threshold: config.voxel_occupied_prob,
            ..VoxelMapConfig::default()
        })
        .map_err(|e| format!("the voxel map: {e}"))?;
        let track = DoorTrack::new(config.track).map_err(|e| format!("the door track: {e}"))?;
        Ok(Self {
            grid,
            approach_grid,
            canopy_grid,
            footprint,
            arrival_footprint,
            front,
            door_prior,
            ground_z,
            voxels,
            far_sightings: Vec::new(),
            garage_sightings: Vec::new(),
            closer_visits: Vec::new(),
            track,
            door_known: false,
            frames: 0,
            stereo: StereoDepth::new(&config.stereo)?,
        })
    }

    /// The footprint's centroid (world x, y): where the house is.
    pub fn house_center(&self) -> Vec2 {
        let v = self.footprint.outline.vertices();
        if v.is_empty() {
            return Vec2::ZERO;
        }
        v.iter().copied().sum::<Vec2>() / v.len() as f32
    }

    /// The rest of a path (flown from `here`) checked on the voxel map,
    /// detours planned on `grid` (the route's or the approach's); with a
    /// detour round what the map shows, `path` becomes the detoured path
    /// from the drone. Whether it detoured; the error is "path blocked"'s
    /// words. A detour is written to the trace.
    pub fn replan_rest(
        &self,
        grid: &PlanningGrid,
        now: f64,
        here: Vec3,
        path: &mut path::FlightPath,
        config: &DoorConfig,
        trace: &mut crate::trace::MissionTrace,
    ) -> Result<bool, String> {
        match replan_path(&path.rest_from(here), &self.voxels, grid, &config.replan) {
            Ok(Replan::Clear) => Ok(false),
            Ok(Replan::Detoured { path: detoured, .. }) => {
                *path = path::FlightPath::new(detoured);
                trace_path(trace, now, "detour", path.points());
                Ok(true)
            }
            Err(e) => Err(e.to_string()),
        }
    }

    /// Whether the straight way from `a` to `b` may be flown: free on
    /// `grid` and, for the drone's sphere, on the voxel map
    /// ([`steer::steer`]'s test).
    fn way_is_clear(&self, grid: &PlanningGrid, a: Vec3, b: Vec3) -> bool {
        grid.segment_is_free(a.truncate(), b.truncate())
            && !self
                .voxels
                .segment_collides(a, b, doorstep_planning::route::DRONE_RADIUS_M)
    }

    /// The command that flies a door phase's `path` through from where
    /// `tick` has the drone, facing `yaw`: to the point
    /// [`steer::lookahead_for`] ahead on it whose straight way is clear on
    /// `grid` (the one the path was planned on, or the approach's) and the
    /// voxel map, else to its next waypoint; to `fallback` when the path is
    /// done.
    pub(crate) fn fly_along(
        &self,
        path: &mut path::FlightPath,
        grid: &PlanningGrid,
        tick: &super::Tick<'_>,
        yaw: f32,
        fallback: Vec3,
    ) -> doorstep_core::Command {
        let lookahead = steer::lookahead_for(tick.yaw(), yaw);
        let carrot = path
            .steer(tick.p(), lookahead, |a, b| self.way_is_clear(grid, a, b))
            .unwrap_or(fallback);
        doorstep_core::Command::Position {
            p_world: carrot,
            yaw,
        }
    }

    /// Whether the track holds enough agreeing observations to approach.
    pub fn door_found(&self, config: &DoorConfig) -> bool {
        self.track
            .estimate()
            .is_some_and(|e| e.agreeing >= config.min_observations)
    }

    /// Whether the fused door may be landed at: seen from places at least
    /// [`MIN_VIEWPOINT_SPREAD_M`] apart (or known from outside). The learned
    /// detector boxes a patch of wall now and then in several frames from
    /// one place, and those frames are not independent; a door seen again
    /// from elsewhere is.
    pub fn door_confirmed(&self) -> bool {
        self.door_known
            || self
                .track
                .estimate()
                .is_some_and(|e| e.viewpoint_spread_m >= MIN_VIEWPOINT_SPREAD_M)
    }

    /// One stereo frame: mapped into the voxel map, searched for doors, and
    /// every door that is the recipient's front door added to the track. A
    /// sensor or matcher failure is recorded and skipped: the next frame
    /// may do.
    pub fn look(
        &mut self,
        now: f64,
        sensors: &mut dyn Sensors,
        senses: &mut DoorSenses,
        config: &DoorConfig,
        trace: &mut crate::trace::MissionTrace,
    ) {
        let mut note = |reason: String| {
            trace.events.push(TraceEvent::PerceptionFailed {
                time_s: now,
                reason,
            })
        };
        let frame = match sensors.capture_front_stereo() {
            Ok(f) => f,
            Err(e) => return note(format!("front stereo camera: {e}")),
        };
        let depth = match senses.depth.as_mut() {
            Some(d) => d.depth(&frame),
            None => self.stereo.depth(&frame),
        };
        let depth = match depth {
            Ok(d) => d,
            Err(e) => return note(format!("front depth: {e}")),
        };
        self.frames += 1;
        let t_world_left = frame.pose_est.to_transform().compose(&frame.t_body_left);
        let k = frame.intrinsics;
        let cloud: Vec<Vec3> =
            depth::world_points(&depth, &k, &t_world_left, config.cloud_stride_px).collect();
        let origin = t_world_left.translation;
        self.voxels
            .insert_point_cloud(origin, &cloud, config.max_range_m);
        if let Some(known) = senses.known_door.as_mut() {
            let seen = match known.door(&frame.pose_est) {
                Some((point_world, normal_world)) => {
                    self.door_known = true;
                    let observed = self.track.observe(DoorObservation {
                        stamp_s: now,
                        point_world,
                        normal_world,
                        viewpoint_world: origin,
                    });
                    match observed {
                        Ok(_) => vec![format!(
                            "front door known at ({:.2}, {:.2}, {:.2})",
                            point_world.x, point_world.y, point_world.z
                        )],
                        Err(e) => vec![e.to_string()],
                    }
                }
                None => vec!["the known door is not known (internal)".into()],
            };
            trace.events.push(TraceEvent::DoorLook {
                time_s: now,
                yaw: frame.pose_est.yaw,
                doors: seen,
                garage_doors: 0,
                mapped_points: cloud.len(),
            });
            return;
        }
        let detections = match senses.detector.detect(&frame) {
            Ok(d) => d,
            Err(e) => return note(format!("door detector: {e}")),
        };
        // The garage doors first, so that one seen in this frame vetoes a
        // door on it in the same frame.
        let mut garages = 0;
        for det in detections.iter().filter(|d| d.kind == DoorKind::GarageDoor) {
            garages += 1;
            if let Some(z) = median_depth(&depth, &det.bbox) {
                let c = det.bbox.center();
                self.note_garage_sighting(garage::GarageSighting {
                    point: t_world_left.transform_point(k.back_project(c.x, c.y, z)),
                    depth_m: z,
                    half_width_m: 0.5 * det.bbox.width().max(0.0) * z / k.fx,
                });
            }
        }
        let mut seen = Vec::new();
        let mut boxes = Vec::new();
        let mut fix = None;
        for det in detections.iter().filter(|d| d.kind == DoorKind::Door) {
            // The plane's inlier band follows stereo's depth error at the
            // door's range (`sigma_z = z^2 sigma_d / (f B)`): 0.06 m is right
            // at 2 m and ten times too tight at 6 m.
            let mut pose_config = config.pose;
            let z_box = median_depth(&depth, &det.bbox);
            if let Some(z) = z_box {
                let sigma_z = z * z * config.disparity_sigma_px / (k.fx * frame.baseline_m);
                pose_config.ransac.inlier_distance_m =
                    pose_config.ransac.inlier_distance_m.max(2.0 * sigma_z);
            }
            // A box of a window's size and place is no door, whatever the
            // detector's score (`shape`).
            if let Some(why) = z_box
                .and_then(|z| shape::not_a_door(&det.bbox, z, &k, &t_world_left, self.ground_z))
            {
                if let Some(z) = z_box.filter(|z| *z > shape::MAX_RANGE_M)
                    && !shape::cut_by_side(&det.bbox, &k)
                {
                    let c = det.bbox.center();
                    self.note_far_sighting(
                        t_world_left.transform_point(k.back_project(c.x, c.y, z)),
                    );
                }
                boxes.push((det.bbox, false));
                seen.push(why);
                continue;
            }
            let fitted = estimate_door_pose(&det.bbox, &depth, &k, &t_world_left, &pose_config)
                .map(|pose| (pose.point_world, pose.normal_world));
            // No plane, or one along the line of sight (the matcher smears a
            // textureless door along its rays): the door is where the box
            // centre's ray reaches the box's median depth, in the wall the
            // roof outline puts there.
            let fitted = match fitted {
                Err(DoorError::NoPlane { .. } | DoorError::RayMissesPlane { .. }) => self
                    .on_outline_wall(&det.bbox, &depth, &k, &t_world_left)
                    .ok_or_else(|| {
                        "no plane fits the depth round the door box, and no wall of the roof \
                         outline faces the camera behind it"
                            .to_string()
                    }),
                other => other.map_err(|e| e.to_string()),
            };
            let verdict = fitted.and_then(|(point_world, fitted_normal)| {
                check_front_door(
                    point_world,
                    fitted_normal,
                    &self.footprint,
                    self.front,
                    &config.check,
                )
                .map_err(|e| e.to_string())?;
                self.near_arrival_roof(point_world, config)?;
                if let Some(g) = self.on_garage_door(point_world) {
                    return Err(format!(
                        "the door at ({:.1}, {:.1}) lies on the garage door seen at ({:.1}, {:.1}): \
                         part of it; keep searching",
                        point_world.x, point_world.y, g.x, g.y
                    ));
                }
                let normal_world = self.wall_normal(point_world, fitted_normal, config);
                self.track
                    .observe(DoorObservation {
                        stamp_s: now,
                        point_world,
                        normal_world,
                        viewpoint_world: origin,
                    })
                    .map_err(|e| e.to_string())?;
                Ok((point_world, normal_world))
            });
            boxes.push((det.bbox, verdict.is_ok()));
            seen.push(match verdict {
                Ok((p, n)) => {
                    fix = Some((p, n));
                    format!("front door at ({:.2}, {:.2}, {:.2})", p.x, p.y, p.z)
                }
                Err(e) => e,
            });
        }
        // A fix that the garage door's sightings since put on it was part
        // of the garage door: the track starts again.
        if let Some(est) = self.track.estimate()
            && let Some(g) = self.on_garage_door(est.point_world)
        {
            seen.push(format!(
                "the fix at ({:.1}, {:.1}) lies on the garage door seen at ({:.1}, {:.1}): dropped",
                est.point_world.x, est.point_world.y, g.x, g.y
            ));
            fix = None;
            self.track.clear();
        }
        trace.events.push(TraceEvent::DoorLook {
            time_s: now,
            yaw: frame.pose_est.yaw,
            doors: seen,
            garage_doors: garages,
            mapped_points: cloud.len(),
        });
        trace.keep_door_shot(DoorShot {
            time_s: now,
            image: frame.left,
            depth,
            intrinsics: k,
            t_world_left,
            boxes,
            fix,
        });
    }
}
