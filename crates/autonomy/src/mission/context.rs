//! What every phase shares: the configuration, the segmenter and planners,
//! the latest perception, the spot being flown to, and the trace.
//!
//! Phases own only their own progress (a direction, the looks still to
//! take); anything a later phase needs lives here, so a phase can be built,
//! stepped and tested on its own with a context made for the test.

use super::config::{DoorExploration, MissionConfig};
use crate::trace::{MissionTrace, Snapshot, TraceEvent};
use doorstep_core::{CameraFrame, DeliveryTarget, LabelMap, Sensors, Transform, Vec3};
use doorstep_perception::Segmenter;
use doorstep_planning::descent::{
    AerialView, DescentConfig, DescentError, DescentPlan, DescentPlanner, DoorSpot, PriorRule,
    RoofTracker,
};
use glam::Vec2;

/// The spot the mission is flying to or descending at.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Spot {
    /// Ground point, estimated world frame (m).
    pub ground: Vec3,
    /// Whether a look from straight above confirmed it clear.
    pub verified: bool,
}

/// The mission's shared state; see the module docs.
pub struct MissionContext {
    /// The parameters.
    pub config: MissionConfig,
    /// What the recipient asked for.
    pub target: DeliveryTarget,
    segmenter: Box<dyn Segmenter + Send>,
    planner: DescentPlanner,
    planner_with_map: DescentPlanner,
    tracker: RoofTracker,
    /// What was seen and decided.
    pub trace: MissionTrace,
    /// The latest perception (image, labels, plan).
    pub last: Option<Snapshot>,
    /// When the latest perception was attempted (s).
    pub last_perception_s: f64,
    /// Consecutive perception failures.
    pub perception_failures: u32,
    /// Altitude to hold while flying at cruise height (m, estimated world z).
    pub cruise_z: f32,
    /// The front door's spot the transit headed for (world, estimated):
    /// the safe-spot search keeps it while its image still finds it clear.
    pub transit_spot: Option<Vec3>,
    /// The spot, once the safe-spot search chose one.
    pub spot: Option<Spot>,
    /// Looks from straight above the spot taken so far.
    pub spot_refinements: u32,
    /// The perception the spot was chosen in, whose region bounds a
    /// re-target (`ConfirmConfig::retarget_within_region`).
    pub spot_view: Option<Snapshot>,
    /// Second looks at a near miss taken so far.
    pub near_miss_looks: u32,
    /// The door detector and depth of the front-door stage, when given.
    pub door_senses: Option<super::door::DoorSenses>,
    /// The front-door stage's maps and track, once it has begun.
    pub door: Option<super::door::DoorStage>,
    /// The lowest look on the way down (its frame, labels and height above
    /// the ground): the front-door stage adds what it shows to the maps
    /// from the spot's view, taken before most of the wind's push.
    pub low_look: Option<(CameraFrame, LabelMap, f32)>,
    /// Every door prior seen from above so far (the rule that found it, and
    /// the point in estimated world x, y), in the order seen: the view the
    /// spot is chosen in may not show the walkway that an earlier one did.
    pub door_priors: Vec<(PriorRule, Vec2)>,
    /// The land check's stereo matcher, built at its first look.
    pub land_depth: Option<super::door::StereoDepth>,
    /// The ground's estimated world z under the hover the descent ends at,
    /// read by the range finder there (`Descend`). The spot's own ground
    /// height comes from the aerial view and can sit most of a metre off;
    /// the front-door stage flies its 1.5 m route on this one.
    pub hover_ground_z: Option<f32>,
}

impl MissionContext {
    /// A context for a mission to `target` seeing through `segmenter`.
    pub fn new(
        target: DeliveryTarget,
        config: MissionConfig,
        segmenter: Box<dyn Segmenter + Send>,
    ) -> Result<Self, super::MissionError> {
        config.validate()?;
        // The frontier baseline descends at a random open spot in front of
        // the house; doorstep nearest the door prior (a known door's drop
        // point replaces it per view, `try_perceive`).
        let door_spot = match config.door.explore {
            DoorExploration::Route => DoorSpot::NearDoorPrior,
            DoorExploration::Frontier => DoorSpot::Random {
                seed: config.door.random_spot_seed,
            },
        };
        let planner = |keep_clearance_map| {
            DescentPlanner::new(DescentConfig {
                keep_clearance_map,
                ..config.descent.clone()
            })
            .map(|p| p.with_door_spot(door_spot))
            .map_err(|e| super::MissionError::InvalidConfig(e.to_string()))
        };
        Ok(Self {
            planner: planner(false)?,
            planner_with_map: planner(true)?,
            config,
            target,
            segmenter,
            tracker: RoofTracker::new(),
            trace: MissionTrace::default(),
            last: None,
            last_perception_s: f64::NEG_INFINITY,
            perception_failures: 0,
            cruise_z: 0.0,
            transit_spot: None,
            spot: None,
            spot_refinements: 0,
            spot_view: None,
            door_senses: None,
            door: None,
            low_look: None,
            near_miss_looks: 0,
            door_priors: Vec::new(),
            land_depth: None,
            hover_ground_z: None,
        })
    }

    /// The segmenter's name, for reports.
    pub fn segmenter_name(&self) -> &str {
        self.segmenter.name()
    }

    /// The segmenter, for a look that segments without planning.
    pub fn segmenter(&mut self) -> &mut (dyn Segmenter + Send) {
        self.segmenter.as_mut()
    }

    /// Builds the front-door stage's maps from the aerial view the spot was
    /// chosen in, once; the message says what was missing.
    pub fn ensure_door_stage(&mut self) -> Result<(), String> {
        if self.door.is_some() {
            return Ok(());
        }
        if self.door_senses.is_none() {
            return Err(
                "no door detector given for the front-door stage: fly with one \
                        (`--door-detector learned` or `oracle`)"
                    .into(),
            );
        }
        let Some(spot) = self.spot else {
            return Err("the front-door stage began with no descent spot (internal)".into());
        };
        let Some(view) = self.spot_view.as_ref().or(self.last.as_ref()) else {
            return Err("the front-door stage has no aerial view of the house to plan on".into());
        };
        // The ground under the hover, measured, over the spot's estimate
        // from above: a route flown 0.8 m too high meets a garage's eaves.
        let ground_z = self.hover_ground_z.unwrap_or(spot.ground.z);
        let arrival = self.trace.snapshots.iter().find(|s| s.name == "arrival");
        let mut stage = super::door::DoorStage::new(
            view,
            arrival,
            self.low_look.as_ref(),
            ground_z,
            &self.config.door,
        )?;
        // The door prior from every view so far, not the spot's alone: the
        // median of those the strongest rule found (one misread view cannot
        // place it; a walkway seen meeting the front outweighs a strip seen
        // at the side in other views).
        if let Some(best) = self.door_priors.iter().map(|(rule, _)| *rule).min() {
            let points: Vec<Vec2> = self
                .door_priors
                .iter()
                .filter(|(rule, _)| *rule == best)
                .map(|(_, p)| *p)
                .collect();
            if let Some(p) = median_point(&points) {
                stage.door_prior = Some(p);
            }
        }
        // A door known from outside is where the search faces.
        if let Some((door, _)) = self.known_door(view.frame.pose_est) {
            stage.door_prior = Some(door.truncate());
        }
        self.door = Some(stage);
        Ok(())
    }

    /// The recipient's front door (point, outward normal; estimated world
    /// frame) when the senses know it from outside (the oracle method).
    pub fn known_door(&mut self, pose_est: doorstep_core::Pose) -> Option<(Vec3, Vec3)> {
        self.door_senses
            .as_mut()?
            .known_door
            .as_mut()?
            .door(&pose_est)
    }

    /// One frame of the front-door stage (`DoorStage::look`); nothing when
    /// the stage or its senses are missing.
    pub fn door_look(&mut self, now: f64, sensors: &mut dyn Sensors) {
        if let (Some(stage), Some(senses)) = (self.door.as_mut(), self.door_senses.as_mut()) {
            stage.look(now, sensors, senses, &self.config.door, &mut self.trace);
        }
    }

    /// The descent region as planned in the latest perception that has one
    /// (the image the spot was confirmed in, else the one it was chosen
    /// in); `None` when none has.
    pub fn planned_region(&self) -> Option<PlannedRegion<'_>> {
        [self.last.as_ref(), self.spot_view.as_ref()]
            .into_iter()
            .flatten()
            .find(|s| s.plan.region.area_px > 0)
            .map(PlannedRegion::of)
    }

    /// Eq. 7's height for a frame taken `altitude_m` above the ground by the
    /// odometry: the range reading when it agrees, the altitude otherwise
    /// (see `MissionConfig::range_agreement_m`).
    pub fn ground_height(&self, sensors: &mut dyn Sensors, altitude_m: f32) -> f32 {
        match sensors.range_down() {
            Ok(r) if (r.distance_m - altitude_m).abs() <= self.config.range_agreement_m => {
                r.distance_m
            }
            _ => altitude_m,
        }
    }

    /// Captures, segments and plans; records the result in the trace. With
    /// `with_map` the plan carries its clearance map (the confirmation needs
    /// it).
    pub fn perceive(
        &mut self,
        now: f64,
        sensors: &mut dyn Sensors,
        with_map: bool,
    ) -> Option<DescentPlan> {
        self.last_perception_s = now;
        match self.try_perceive(sensors, with_map) {
            Ok((plan, frame, labels, height_m)) => {
                self.perception_failures = 0;
                self.trace.events.push(TraceEvent::Perceived {
                    time_s: frame.stamp_s,
                    frame_id: frame.id,
                    height_m,
                    plan: Box::new(plan.summary()),
                });
                if let Some(prior) = plan.door_prior {
                    let k = frame
                        .intrinsics
                        .scaled_to(labels.width() as u32, labels.height() as u32);
                    let c = prior.contact_px;
                    let p = frame
                        .t_world_cam_est()
                        .transform_point(k.back_project(c.x, c.y, height_m));
                    if p.is_finite() {
                        self.door_priors.push((prior.rule, p.truncate()));
                    }
                }
                self.last = Some(Snapshot {
                    name: "",
                    frame,
                    labels,
                    plan: plan.clone(),
                });
                Some(plan)
            }
            Err(reason) => {
                self.perception_failures += 1;
                self.trace.events.push(TraceEvent::PerceptionFailed {
                    time_s: now,
                    reason,
                });
                None
            }
        }
    }

    fn try_perceive(
        &mut self,
        sensors: &mut dyn Sensors,
        with_map: bool,
    ) -> Result<(DescentPlan, CameraFrame, LabelMap, f32), String> {
        let frame = sensors.capture_down().map_err(|e| e.to_string())?;
        let height_m = self.ground_height(sensors, frame.pose_est.position.z);
        let labels = self.segmenter.segment(&frame).map_err(|e| e.to_string())?;
        let view = AerialView {
            labels: &labels,
            intrinsics: frame.intrinsics,
            height_m,
            t_world_cam: frame.t_world_cam_est(),
        };
        let planner = if with_map {
            &self.planner_with_map
        } else {
            &self.planner
        };
        let known = self
            .door_senses
            .as_mut()
            .and_then(|s| s.known_door.as_mut())
            .and_then(|k| k.door(&frame.pose_est));
        let drop_offset_m = self.config.door.drop_offset_m;
        let plan = match known {
            // The safe spot nearest the known door's drop point.
            Some((door, normal)) => planner
                .clone()
                .with_door_spot(DoorSpot::Near(door + normal * drop_offset_m))
                .plan(&view, self.target, &mut self.tracker),
            None => planner.plan(&view, self.target, &mut self.tracker),
        }
        .map_err(|e: DescentError| e.to_string())?;
        Ok((plan, frame, labels, height_m))
    }

    /// The reason to give up after too many perception failures in a row,
    /// once there have been.
    pub fn too_many_failures(&self) -> Option<String> {
        if self.perception_failures < self.config.max_perception_failures {
            return None;
        }
        let last = self
            .trace
            .events
            .iter()
            .rev()
            .find_map(|e| match e {
                TraceEvent::PerceptionFailed { reason, .. } => Some(reason.clone()),
                _ => None,
            })
            .unwrap_or_default();
        Some(format!(
            "{} perception failures in a row; last: {last}",
            self.perception_failures
        ))
    }

    /// Keeps the latest perception under `name` for the pictures.
    pub fn keep_snapshot(&mut self, name: &'static str) {
        if let Some(s) = &self.last {
            self.trace.snapshots.push(Snapshot { name, ..s.clone() });
        }
    }

    /// Takes `ground` as the spot (unconfirmed) and records the choice.
    pub fn choose_spot(&mut self, now: f64, ground: Vec3, clearance_m: f32) {
        self.spot = Some(Spot {
            ground,
            verified: false,
        });
        self.trace.events.push(TraceEvent::SafeSpotChosen {
            time_s: now,
            ground_world_est: ground,
            clearance_m,
        });
    }

    /// Over the descent region (the paper's test, Sec. IV-A), or at its
    /// centroid: a region broken up by obstacles may have no pixel under its
    /// own centroid, and hovering there forever helps nobody.
    pub fn at_region(&self, plan: &DescentPlan) -> bool {
        let at_goal = match &plan.motion {
            None => true,
            Some(m) => {
                ((m.goal_px - plan.p_drone_px) * plan.m_per_px).length()
                    < self.config.position_tolerance_m * 5.0
            }
        };
        plan.over_region || at_goal
    }

    /// Why there is nowhere to go when the descent region is not in the
    /// image at all.
    pub fn no_region_detail(&self, plan: &DescentPlan) -> String {
        format!(
            "no {} pixels in the aerial image: nowhere to descend for a {} delivery",
            plan.region.kind.name(),
            self.target
        )
    }

    /// The world direction of travel of the plan just made (Eq. 6),
    /// horizontal, with the pose of the image it came from.
    pub fn latest_direction(&self, plan: &DescentPlan) -> Vec3 {
        self.last
            .as_ref()
            .map(|s| plan_direction(plan, &s.frame.t_world_cam_est()))
            .unwrap_or(Vec3::ZERO)
    }

    /// The clearance (m) the plan's clearance map gives at world point `p`,
    /// through the pose of the latest image (the one the plan came from).
    pub fn clearance_at(&self, plan: &DescentPlan, p: Vec3) -> Option<f32> {
        let snap = self.last.as_ref()?;
        let map = plan.clearance_map.as_ref()?;
        let k = snap
            .frame
            .intrinsics
            .scaled_to(snap.labels.width() as u32, snap.labels.height() as u32);
        let p_cam = snap.frame.t_world_cam_est().inverse().transform_point(p);
        let (u, v) = k.project(p_cam)?;
        if !(u >= 0.0 && v >= 0.0) {
            return None;
        }
        map.get(u as usize, v as usize)
    }
}

/// The world-frame unit direction of a plan's motion (Eq. 6), horizontal.
fn plan_direction(plan: &DescentPlan, t_world_cam: &Transform) -> Vec3 {
    plan.motion
        .map(|m| m.direction_world(t_world_cam).extend(0.0))
        .unwrap_or(Vec3::ZERO)
}

/// The componentwise median of `points` (the upper middle of an even
/// count); `None` when there are none.
pub(crate) fn median_point(points: &[Vec2]) -> Option<Vec2> {
    let middle = |mut xs: Vec<f32>| {
        xs.sort_by(f32::total_cmp);
        xs.get(xs.len() / 2).copied()
    };
    Some(Vec2::new(
        middle(points.iter().map(|p| p.x).collect())?,
        middle(points.iter().map(|p| p.y).collect())?,
    ))
}

/// The componentwise median of the (x, y) of `points` within `radius_m` of
/// `center`, when there are at least `min_count` of them: where repeated
/// sightings of one thing agree, one stray sighting left out.
pub(crate) fn median_near(
    points: &[Vec3],
    center: Vec2,
    radius_m: f32,
    min_count: usize,
) -> Option<Vec2> {
    let near: Vec<Vec2> = points
        .iter()
        .map(|p| p.truncate())
        .filter(|p| p.distance(center) <= radius_m)
        .collect();
    if near.len() < min_count {
        return None;
    }
    median_point(&near)
}

/// A snapshot's planned descent region, ready to be asked about many ground
/// points: its image's intrinsics at the labels' size and the inverse of its
/// camera pose, found once.
pub struct PlannedRegion<'a> {
    k: doorstep_core::Intrinsics,
    t_cam_world: Transform,
    mask: &'a doorstep_planning::descent::PixelMask,
}

impl<'a> PlannedRegion<'a> {
    /// The region `snapshot` planned.
    pub fn of(snapshot: &'a Snapshot) -> Self {
        let k = snapshot.frame.intrinsics.scaled_to(
            snapshot.labels.width() as u32,
            snapshot.labels.height() as u32,
        );
        Self {
            k,
            t_cam_world: snapshot.frame.t_world_cam_est().inverse(),
            mask: &snapshot.plan.region.mask,
        }
    }

    /// Whether the ground point `g` (estimated world frame) projects into
    /// the region's pixels; false outside the image.
    pub fn contains(&self, g: Vec3) -> bool {
        match self.k.project(self.t_cam_world.transform_point(g)) {
            Some((x, y)) if x >= 0.0 && y >= 0.0 => self.mask.get(x as usize, y as usize),
            _ => false,
        }
    }
}
