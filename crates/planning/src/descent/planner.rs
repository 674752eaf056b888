//! The whole descent estimator (paper Sec. IV-A) in one call.

use super::components::{Segment, class_segments, split_at_necks};
use super::config::DescentConfig;
use super::door_prior::{DoorPrior, door_prior};
use super::edt::{DistanceField, distance_transform};
use super::error::{DescentError, NoSafeSpot};
use super::mask::PixelMask;
use super::motion::{Motion, MotionGoal, is_over_region, motion_toward};
use super::orientation::{FrontEstimate, estimate_front};
use super::region::{
    DescentRegion, HouseContext, RegionKind, SpotRule, descent_region, descent_region_widened,
};
use super::roof::{CameraGround, RoofChoice, RoofTracker, roof_by_centroid_eq1};
use super::safe_spot::{
    HouseAxis, SafeSpot, elevated_clearance_map, find_safe_spot, ground_spacing,
};
use super::yards::{YardSplit, split_grass};
use doorstep_core::{AerialClass, DeliveryTarget, Intrinsics, LabelMap, Transform};
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// One segmented down image and what is needed to measure it.
#[derive(Debug, Clone, Copy)]
pub struct AerialView<'a> {
    /// The segmented image.
    pub labels: &'a LabelMap,
    /// The down camera's intrinsics; rescaled to the label map's size when they
    /// differ (a segmenter may run at a lower resolution).
    pub intrinsics: Intrinsics,
    /// Range-finder height above the surface under the drone (m), Eq. 7's `h`.
    /// Over the roof this is the height above the roof: metric results are then
    /// scaled too small; plan the safe spot once over the ground.
    pub height_m: f32,
    /// Estimated `T_world_cam` when the image was taken (from odometry).
    pub t_world_cam: Transform,
}

/// Everything the estimator found in one image: what the mission acts on and
/// what the pictures draw.
#[derive(Debug, Clone, PartialEq)]
pub struct DescentPlan {
    /// The delivery target asked for.
    pub target: DeliveryTarget,
    /// `p_drone`: the principal point, `(W/2, H/2)` for a symmetric camera.
    pub p_drone_px: Vec2,
    /// Ground size of a pixel along `u` and `v` (m), from Eq. 7.
    pub m_per_px: Vec2,
    /// The recipient's roof segment.
    pub roof: Segment,
    /// How it was chosen.
    pub roof_choice: RoofChoice,
    /// The roof the paper's Eq. 1 (nearest centroid) would have chosen, by its
    /// centroid, for comparison.
    pub paper_eq1_roof_centroid_px: Option<Vec2>,
    /// The house orientation (Eq. 2).
    pub front: FrontEstimate,
    /// Grass split into front and back (Eqs. 3-5).
    pub yards: YardSplit,
    /// The descent region for the target.
    pub region: DescentRegion,
    /// Whether the drone is over the region.
    pub over_region: bool,
    /// Where to fly (Eq. 6, corrected sign); `None` when at the goal already.
    pub motion: Option<Motion>,
    /// The safe spot, or why there is none.
    pub safe_spot: Result<SafeSpot, NoSafeSpot>,
    /// Front door only: where the walkway meets the roof
    /// ([`super::door_prior`]); the spot is the safe one nearest it.
    pub door_prior: Option<DoorPrior>,
    /// The clearance map (m), when [`DescentConfig::keep_clearance_map`] is set.
    pub clearance_map: Option<DistanceField>,
}

impl DescentPlan {
    /// The safe spot, or [`DescentError::NoSafeSpot`].
    pub fn safe_spot(&self) -> Result<&SafeSpot, DescentError> {
        self.safe_spot
            .as_ref()
            .map_err(|e| DescentError::NoSafeSpot(e.clone()))
    }

    /// A compact, serialisable record for traces (no masks).
    pub fn summary(&self) -> DescentSummary {
        DescentSummary {
            target: self.target,
            region: self.region.kind,
            p_drone_px: self.p_drone_px,
            roof_centroid_px: self.roof.centroid_px,
            roof_area_px: self.roof.area_px(),
            roof_choice: self.roof_choice,
            paper_eq1_roof_centroid_px: self.paper_eq1_roof_centroid_px,
            front: self.front,
            region_centroid_px: self.region.centroid_px,
            region_area_px: self.region.area_px,
            over_region: self.over_region,
            motion: self.motion,
            safe_spot: self.safe_spot.as_ref().ok().copied(),
            no_safe_spot: self.safe_spot.as_ref().err().cloned(),
            door_prior: self.door_prior,
        }
    }
}

/// [`DescentPlan`] without its masks, for traces and JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DescentSummary {
    /// The delivery target.
    pub target: DeliveryTarget,
    /// The descent region kind.
    pub region: RegionKind,
    /// `p_drone` (image coordinates).
    pub p_drone_px: Vec2,
    /// The chosen roof's centroid.
    pub roof_centroid_px: Vec2,
    /// The chosen roof's area (pixels).
    pub roof_area_px: usize,
    /// How the roof was chosen.
    pub roof_choice: RoofChoice,
    /// The paper's Eq. 1 choice, by centroid.
    pub paper_eq1_roof_centroid_px: Option<Vec2>,
    /// The front estimate.
    pub front: FrontEstimate,
    /// The region's centroid.
    pub region_centroid_px: Option<Vec2>,
    /// The region's area (pixels).
    pub region_area_px: usize,
    /// Whether the drone is over the region.
    pub over_region: bool,
    /// Where to fly.
    pub motion: Option<Motion>,
    /// Front door only: where the walkway meets the roof.
    #[serde(default)]
    pub door_prior: Option<DoorPrior>,
    /// The safe spot, if any.
    pub safe_spot: Option<SafeSpot>,
    /// Why there is no safe spot, if none.
    pub no_safe_spot: Option<NoSafeSpot>,
}

/// The paper's descent estimator, with the corrections documented in each step.
///
/// ```
/// use doorstep_core::{AerialClass, DeliveryTarget, Intrinsics, LabelMap, Pose, T_BODY_DOWNCAM, Vec3};
/// use doorstep_planning::descent::{AerialView, DescentConfig, DescentPlanner, RoofTracker};
/// // 40 m across from 20 m: a roof, a driveway down to a street along the bottom.
/// let labels = LabelMap::from_fn(160, 160, |u, v| match (u, v) {
///     (50..110, 40..90) => AerialClass::Roof,
///     (90..100, 90..140) | (_, 140..) => AerialClass::Paved,
///     _ => AerialClass::Grass,
/// });
/// let view = AerialView {
///     labels: &labels,
///     intrinsics: Intrinsics::from_hfov(160, 160, 90f32.to_radians()),
///     height_m: 20.0,
///     t_world_cam: Pose::new(Vec3::new(0.0, 0.0, 20.0), 0.0).to_transform().compose(&T_BODY_DOWNCAM),
/// };
/// let planner = DescentPlanner::new(DescentConfig::default()).unwrap();
/// let plan = planner.plan(&view, DeliveryTarget::FrontYard, &mut RoofTracker::new()).unwrap();
/// assert!(plan.front.front_px.y > 0.99); // the front faces the street (+v)
/// let spot = plan.safe_spot().unwrap();
/// assert!(spot.clearance_m >= 2.5 && spot.center_px.y > 90.0);
/// ```
#[derive(Debug, Clone, Default)]
pub struct DescentPlanner {
    config: DescentConfig,
    door_spot: DoorSpot,
}

/// Where a front-door delivery descends: the method's choice (EVALUATION.md,
/// "Methods"); the other targets ignore it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum DoorSpot {
    /// The safe spot nearest the door prior (doorstep).
    #[default]
    NearDoorPrior,
    /// A random open spot in front of the house (the frontier baseline),
    /// drawn with this seed ([`super::SpotRule::Random`]).
    Random {
        /// The draw's seed.
        seed: u64,
    },
    /// The safe spot nearest this point (world, estimated frame): a drop
    /// point known from outside (the oracle).
    Near(Vec3),
}

impl DescentPlanner {
    /// A planner with a validated configuration.
    pub fn new(config: DescentConfig) -> Result<Self, DescentError> {
        config.validate()?;
        Ok(Self {
            config,
            door_spot: DoorSpot::default(),
        })
    }

    /// The same planner descending for the front door at `door_spot`.
    pub fn with_door_spot(self, door_spot: DoorSpot) -> Self {
        Self { door_spot, ..self }
    }

    /// The configuration.
    pub fn config(&self) -> &DescentConfig {
        &self.config
    }

    /// Runs every step on one image: roof (Eq. 1, tracked), front (Eq. 2), grass
    /// split (Eqs. 3-5), descent region, motion (Eq. 6) and safe spot (Eq. 7).
    ///
    /// Errors: bad inputs, no roof, the tracked roof lost, no paved area. The
    /// absence of a safe spot is not an error of the plan (the drone may still
    /// be in transit); read it from [`DescentPlan::safe_spot`].
    pub fn plan(
        &self,
        view: &AerialView<'_>,
        target: DeliveryTarget,
        tracker: &mut RoofTracker,
    ) -> Result<DescentPlan, DescentError> {
        let cfg = &self.config;
        let labels = view.labels;
        let (w, h) = (labels.width(), labels.height());
        if w == 0 || h == 0 {
            return Err(DescentError::InvalidInput(format!(
                "the label map is {w}x{h}: it needs at least one pixel"
            )));
        }
        if !(view.height_m.is_finite() && view.height_m > 0.0) {
            return Err(DescentError::InvalidInput(format!(
                "the range height is {} m: it must be a finite number > 0 (no range reading?)",
                view.height_m
            )));
        }
        let mut intrinsics = view.intrinsics;
        if intrinsics.width as usize != w || intrinsics.height as usize != h {
            if intrinsics.width == 0 || intrinsics.height == 0 {
                return Err(DescentError::InvalidInput(
                    "the intrinsics have a zero image size".into(),
                ));
            }
            intrinsics = intrinsics.scaled_to(w as u32, h as u32);
        }
        let k = [intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy];
        if !(k.iter().all(|x| x.is_finite()) && intrinsics.fx > 0.0 && intrinsics.fy > 0.0) {
            return Err(DescentError::InvalidInput(format!(
                "the intrinsics are not usable: fx {}, fy {}, cx {}, cy {}",
                intrinsics.fx, intrinsics.fy, intrinsics.cx, intrinsics.cy
            )));
        }
        let camera = CameraGround {
            intrinsics,
            t_world_cam: view.t_world_cam,
            height_m: view.height_m,
        };
        let spacing = ground_spacing(&intrinsics, view.height_m);
        let m_per_px = Vec2::new(spacing.along_u as f32, spacing.along_v as f32);
        let m_per_px_mean = 0.5 * (m_per_px.x + m_per_px.y);
        let px_area_m2 = m_per_px.x * m_per_px.y;
        let min_area_px = ((cfg.min_segment_area_m2 / px_area_m2).ceil() as usize).max(1);
        let p_drone_px = Vec2::new(intrinsics.cx, intrinsics.cy);

        // Eq. 1 (robust) and tracking.
        // Roof segments, two houses bridged by a few misread pixels split apart.
        let roofs = split_at_necks(
            &PixelMask::of_class(labels, AerialClass::Roof),
            spacing,
            cfg.roof_min_neck_m,
            cfg.connectivity,
            min_area_px,
        );
        if roofs.is_empty() {
            return Err(DescentError::NoRoof {
                min_area_px,
                width: w,
                height: h,
            });
        }
        let (roof_index, roof_choice) = tracker.select(&roofs, &camera, cfg)?;
        let roof = roofs
            .segments
            .get(roof_index)
            .cloned()
            .ok_or(DescentError::NoRoof {
                min_area_px,
                width: w,
                height: h,
            })?;
        let paper_eq1_roof_centroid_px = roof_by_centroid_eq1(&roofs, p_drone_px)
            .and_then(|i| roofs.segments.get(i))
            .map(|s| s.centroid_px);
        let roof_mask = roof.to_mask(w, h);
        let roof_distance_m = distance_transform(&roof_mask, spacing);
        // Other houses: the other roof segments, not every roof-labelled pixel
        // (a speckle of roof read on a driveway is not a neighbour's house).
        let other_roofs = PixelMask::from_fn(w, h, |u, v| {
            roofs.segment_at(u, v).is_some_and(|k| k != roof_index)
        });
        let other_roofs_distance_m = distance_transform(&other_roofs, spacing);

        // Eq. 2.
        let paved = class_segments(labels, AerialClass::Paved, cfg.connectivity, min_area_px);
        let obstacles = PixelMask::obstacles(labels);
        // The street band is looked for with the target region's threshold.
        let front_cfg = DescentConfig {
            street_band_fraction: cfg.street_band_fraction_for(RegionKind::for_target(target)),
            ..cfg.clone()
        };
        let front = match estimate_front(
            &roof,
            &roof_distance_m,
            &paved,
            &obstacles,
            m_per_px_mean,
            &front_cfg,
        ) {
            Ok(front) => tracker.fuse_front(front, &camera, m_per_px_mean),
            // No paved pixel in view (over a back yard): the front seen before.
            Err(DescentError::NoPavedArea) => tracker
                .remembered_front(roof.centroid_px, &camera, m_per_px_mean)
                .ok_or(DescentError::NoPavedArea)?,
            Err(e) => return Err(e),
        };

        // Eqs. 3-5.
        let yards = split_grass(labels, front.roof_centroid_px, front.front_px);

        // Descent region(s), and the safe spot in it (Eq. 7).
        let house = HouseContext {
            labels,
            roof: &roof,
            roof_distance_m: &roof_distance_m,
            other_roofs_distance_m: &other_roofs_distance_m,
            front: &front,
            yards: &yards,
            paved: &paved,
            m_per_px: m_per_px_mean,
            min_area_px,
        };
        let clearance =
            elevated_clearance_map(labels, &intrinsics, view.height_m, &cfg.obstacle_heights);
        let mut kinds = vec![RegionKind::for_target(target)];
        if target == DeliveryTarget::FrontDoor && cfg.front_door_yard_fallback {
            kinds.push(RegionKind::FrontYard);
        }
        let axis = HouseAxis {
            origin_px: front.roof_centroid_px,
            front_px: front.front_px,
            m_per_px: m_per_px_mean,
        };
        let mut attempts: Vec<(RegionKind, bool)> = Vec::new();
        for kind in kinds {
            attempts.push((kind, false));
            if kind != RegionKind::FrontPaved && cfg.yard_fallback_lateral_m > cfg.lateral_margin_m
            {
                attempts.push((kind, true));
            }
        }
        let mut chosen: Option<(DescentRegion, Result<SafeSpot, NoSafeSpot>)> = None;
        let mut door: Option<DoorPrior> = None;
        for (kind, widened) in attempts {
            let region = if widened {
                descent_region_widened(
                    kind,
                    &house,
                    cfg,
                    cfg.yard_fallback_lateral_m,
                    2.0 * cfg.fallback_lot_line_clearance_m,
                )
            } else {
                descent_region(kind, &house, cfg)
            };
            let mut region = region;
            if target == DeliveryTarget::FrontDoor {
                if kind == RegionKind::FrontPaved {
                    door = door_prior(
                        &region.mask,
                        &PixelMask::of_class(labels, AerialClass::Paved),
                        &PixelMask::of_class(labels, AerialClass::Car),
                        &roof_distance_m,
                        &front,
                        m_per_px_mean,
                    );
                }
                // Nearest the door prior, the drone hovers as well over the
                // lawn beside the walkway as over the walkway: with a prior,
                // the paved region takes in the front yard, so that a paved
                // spot crowded by a car or a tree does not send it 10-18 m
                // off along the driveway while clear lawn lies beside the
                // door.
                if kind == RegionKind::FrontPaved
                    && door.is_some()
                    && self.door_spot == DoorSpot::NearDoorPrior
                    && cfg.front_door_yard_fallback
                {
                    let yard = descent_region(RegionKind::FrontYard, &house, cfg);
                    region.mask = region.mask.or(&yard.mask);
                    region.centroid_px = region.mask.centroid();
                    region.area_px = region.mask.count();
                }
                region.spot_rule = match self.door_spot {
                    DoorSpot::NearDoorPrior if kind == RegionKind::FrontPaved => {
                        door.map_or(SpotRule::NearRoof, |d| SpotRule::Toward(d.contact_px))
                    }
                    DoorSpot::NearDoorPrior => SpotRule::NearRoof,
                    DoorSpot::Random { seed } => SpotRule::Random { seed },
                    DoorSpot::Near(p) => camera
                        .ground_pixel(p)
                        .map_or(SpotRule::NearRoof, SpotRule::Toward),
                };
            }
            let spot = match find_safe_spot(
                &region,
                &clearance,
                &roof_distance_m,
                &camera,
                p_drone_px,
                Some(&axis),
                cfg,
            ) {
                Ok(s) => Ok(s),
                Err(DescentError::NoSafeSpot(n)) => Err(n),
                Err(e) => return Err(e),
            };
            let found = spot.is_ok();
            // Keep the first region's answer unless a later one has a spot.
            if chosen.is_none() || found {
                chosen = Some((region, spot));
            }
            if found {
                break;
            }
        }
        let Some((region, safe_spot)) = chosen else {
            return Err(DescentError::InvalidInput(
                "no descent region for the target".into(),
            ));
        };
        let kind = region.kind;

        // Eq. 6 and the stop test.
        let over_region = is_over_region(&region.mask, p_drone_px);
        // The front door's spot is the one nearest the door (the prior, the
        // oracle's drop point, or frontier's draw), so the drone heads for it
        // rather than for the region's centroid. The yards and the front
        // paved area keep Eq. 6: any spot in their region will do.
        let spot_goal = match (&safe_spot, target) {
            (Ok(s), DeliveryTarget::FrontDoor) => Some(s.center_px),
            _ => None,
        };
        let motion = match (spot_goal, region.centroid_px) {
            _ if over_region => None,
            (Some(s), _) => motion_toward(p_drone_px, s, MotionGoal::Spot, &intrinsics),
            (None, Some(c)) => {
                motion_toward(p_drone_px, c, MotionGoal::RegionCentroid, &intrinsics)
            }
            (None, None) => {
                // Not in view: head to the side of the house where it should be.
                let goal = front.roof_centroid_px
                    + front.front_px
                        * kind.side()
                        * (roof.bbox.u_max - roof.bbox.u_min + roof.bbox.v_max - roof.bbox.v_min
                            + 2) as f32;
                motion_toward(p_drone_px, goal, MotionGoal::ExpectedSide, &intrinsics)
            }
        };
        Ok(DescentPlan {
            target,
            p_drone_px,
            m_per_px,
            roof,
            roof_choice,
            paper_eq1_roof_centroid_px,
            front,
            yards,
            region,
            over_region,
            motion,
            safe_spot,
            door_prior: door,
            clearance_map: cfg.keep_clearance_map.then_some(clearance),
        })
    }
}

/// The camera-frame offset (Eq. 7) of an image point at the plan's height; a
/// convenience for the mission to turn any drawn pixel into metres.
pub fn pixel_to_camera_m(intrinsics: &Intrinsics, p_px: Vec2, height_m: f32) -> Vec3 {
    intrinsics.back_project(p_px.x, p_px.y, height_m)
}
