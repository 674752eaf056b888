//! The mission's parameters, one section a phase.
//!
//! `Default` gives the paper's values where it states one (2 m hover,
//! 0.5 m/s, 2.5 m clearance in [`DescentConfig`]) and measured choices
//! elsewhere (docs/descent.md). The JSON form nests each phase's settings
//! under its name (`{"transit": {"max_transit_s": 90}}`);
//! [`MissionConfig::from_json`] also reads the flat form of earlier
//! versions (`{"max_transit_s": 90}`), so old `--mission-config` files
//! still load.

use doorstep_perception::door::{DoorPoseConfig, DoorTrackConfig};
use doorstep_perception::stereo::SgmConfig;
use doorstep_planning::descent::DescentConfig;
use doorstep_planning::frontier::FrontierConfig;
use doorstep_planning::landing::ColumnConfig;
use doorstep_planning::route::{DoorCheckConfig, GridConfig, ReplanConfig, RouteConfig};
use serde::{Deserialize, Serialize};

/// The mission could not be set up.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MissionError {
    /// A configuration field is out of range.
    #[error("invalid mission configuration: {0}")]
    InvalidConfig(String),
}

/// Every mission parameter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MissionConfig {
    /// The descent estimator's parameters (2.5 m clearance, ...).
    pub descent: DescentConfig,
    /// Height to descend to before the last phase (m). Paper: 2 m.
    pub hover_height_m: f32,
    /// Cruise speed in transit and to the spot (m/s). Paper: 0.5 m/s.
    pub cruise_speed_mps: f32,
    /// A position setpoint counts as reached within this distance (m) ...
    pub position_tolerance_m: f32,
    /// ... and below this speed (m/s).
    pub settle_speed_mps: f32,
    /// Range and odometry altitude agree within this (m). Eq. 7 needs the
    /// camera's height above the ground; over a roof or a tree the range
    /// finder measures to that instead, so the mission uses the range
    /// reading when it agrees with the odometry altitude and the odometry
    /// altitude otherwise (altitude drifts far less than position).
    pub range_agreement_m: f32,
    /// Consecutive perception failures tolerated before giving up.
    pub max_perception_failures: u32,
    /// Transit toward the descent region (Eq. 6).
    pub transit: TransitConfig,
    /// The safe-spot search and its second look at a near miss.
    pub safe_spot: SafeSpotConfig,
    /// The confirmation from straight above the spot.
    pub confirm: ConfirmConfig,
    /// The descent and its looks on the way down.
    pub descend: DescendConfig,
    /// The landing.
    pub land: LandConfig,
    /// The front-door stage after the descent (search, follow, approach).
    pub door: DoorConfig,
}

/// [`super::door`]: the front-door stage (paper Sec. V, "Door Search" and
/// "Path Planning to Door").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DoorConfig {
    /// Headings of the search, relative to the direction of the house from
    /// the hover point (deg), in the order flown. The paper yaws +-45 deg;
    /// with the front camera's 90 deg field of view, three views cover
    /// 180 deg of the house side.
    pub search_yaws_deg: Vec<f32>,
    /// A heading counts as reached within this (deg).
    pub yaw_tolerance_deg: f32,
    /// While following the route or approaching, a stereo frame is mapped
    /// and searched for doors, and the path replanned, this often (s): 2 Hz.
    pub look_period_s: f64,
    /// Observations of the door that agree before the approach starts.
    pub min_observations: usize,
    /// The voxel map's resolution (m).
    pub voxel_resolution_m: f32,
    /// A voxel blocks the path from this probability of occupancy on:
    /// 0.8 takes two frames' hits (OctoMap's sensor model: 0.7 after one,
    /// 0.84 after two), so a stereo mismatch seen once blocks nothing, and
    /// something real is seen in the next frame, half a second later.
    pub voxel_occupied_prob: f32,
    /// Stereo points beyond this range are not mapped (m): disparity's
    /// depth error grows with the square of range.
    pub max_range_m: f32,
    /// Every this many pixels of the left image is mapped (both axes).
    pub cloud_stride_px: usize,
    /// The drop point's distance in front of the door (m). Paper: 1 m.
    pub drop_offset_m: f32,
    /// The approach to the drop point is flown at this height (m): under
    /// a porch roof or the eaves, lower than the hover height.
    pub final_height_m: f32,
    /// The stereo matcher's disparity error (px, one standard deviation),
    /// which sets the door plane's inlier band at the door's range.
    pub disparity_sigma_px: f32,
    /// A door's fitted normal within this of the roof outline's at the
    /// nearest wall takes the outline's (deg; 0: never).
    pub wall_snap_deg: f32,
    /// Semi-global matching of the front stereo pair.
    pub stereo: SgmConfig,
    /// The door's pose from its box and the depth.
    pub pose: DoorPoseConfig,
    /// Fusion of the door's observations.
    pub track: DoorTrackConfig,
    /// Whether a seen door is the recipient's front door.
    pub check: DoorCheckConfig,
    /// The planning grid from the aerial image.
    pub grid: GridConfig,
    /// The route round the house.
    pub route: RouteConfig,
    /// Replanning against the voxel map.
    pub replan: ReplanConfig,
    /// How the door is looked for after the descent.
    pub explore: DoorExploration,
    /// Frontier exploration, with `explore: frontier`.
    pub frontier: FrontierConfig,
    /// With `explore: frontier`, the descent is at a random open spot in
    /// front of the house, drawn with this seed (an episode sets it from its
    /// own seed, so a run stays a function of its seed and configuration).
    pub random_spot_seed: u64,
}

/// How the front-door stage looks for the door after the descent
/// (EVALUATION.md, "Methods").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DoorExploration {
    /// doorstep: the descent nearest the door prior, the +-45 deg search
    /// facing it, then the route round the roof's footprint.
    #[default]
    Route,
    /// The paper's baseline: the descent at a random open spot in front of
    /// the house, then frontier exploration (`doorstep_planning::frontier`)
    /// until the door is seen.
    Frontier,
}

impl DoorConfig {
    /// Checks what [`MissionConfig::validate`] does not (the counts, the
    /// period and every sub-configuration); the message names the field.
    pub fn validate(&self) -> Result<(), MissionError> {
        let bad = |what: String| Err(MissionError::InvalidConfig(what));
        if self.search_yaws_deg.is_empty()
            || self
                .search_yaws_deg
                .iter()
                .any(|y| !(y.is_finite() && y.abs() <= 180.0))
        {
            return bad(format!(
                "mission.door.search_yaws_deg = {:?}: give at least one heading, each within +-180 deg",
                self.search_yaws_deg
            ));
        }
        if !(self.look_period_s.is_finite() && self.look_period_s > 0.0) {
            return bad(format!(
                "mission.door.look_period_s = {}: must be a positive number of seconds",
                self.look_period_s
            ));
        }
        if self.min_observations == 0 || self.cloud_stride_px == 0 {
            return bad(format!(
                "mission.door.min_observations = {}, cloud_stride_px = {}: both must be at least 1",
                self.min_observations, self.cloud_stride_px
            ));
        }
        let sub = |name: &str, r: Result<(), String>| {
            r.map_err(|e| MissionError::InvalidConfig(format!("mission.door.{name}: {e}")))
        };
        sub("stereo", self.stereo.validate().map_err(|e| e.to_string()))?;
        sub("pose", self.pose.validate().map_err(|e| e.to_string()))?;
        sub("grid", self.grid.validate().map_err(|e| e.to_string()))?;
        sub("route", self.route.validate().map_err(|e| e.to_string()))?;
        sub("replan", self.replan.validate().map_err(|e| e.to_string()))?;
        sub("frontier", self.frontier.validate())?;
        Ok(())
    }
}

impl Default for DoorConfig {
    fn default() -> Self {
        Self {
            search_yaws_deg: vec![0.0, -45.0, 45.0],
            yaw_tolerance_deg: 3.0,
            look_period_s: 0.5,
            min_observations: 2,
            voxel_resolution_m: 0.1,
            voxel_occupied_prob: 0.8,
            max_range_m: 8.0,
            cloud_stride_px: 2,
            drop_offset_m: 1.0,
            final_height_m: 1.5,
            wall_snap_deg: 35.0,
            disparity_sigma_px: 0.3,
            stereo: SgmConfig::default(),
            pose: DoorPoseConfig::default(),
            track: DoorTrackConfig::default(),
            check: DoorCheckConfig::default(),
            grid: GridConfig::default(),
            route: RouteConfig::default(),
            replan: ReplanConfig::default(),
            explore: DoorExploration::Route,
            frontier: FrontierConfig::default(),
            random_spot_seed: 0,
        }
    }
}

/// [`super::transit`]: flying toward the descent region at constant altitude.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TransitConfig {
    /// Re-segment this often while moving toward the descent region (s).
    pub resegment_period_s: f64,
    /// Give up reaching the descent region after this long (s).
    pub max_transit_s: f64,
    /// After this long, search for the safe spot from where the drone is even
    /// if it is not over the region yet (s): the centroid of a region broken
    /// up by obstacles moves as the view does, and chasing it forever helps
    /// nobody. The safe-spot search looks at the whole region anyway.
    pub transit_patience_s: f64,
    /// For the front door, the flight to the spot descends to this altitude
    /// (m) when the drone arrived higher. Every metre of it comes down while
    /// the drone also flies across (one 0.5 m/s limit on the whole velocity),
    /// which a level flight and then a vertical descent spend apart. The
    /// spot is still chosen and confirmed within the 20-30 m the segmenter
    /// was trained on. The yards and the paved area keep the arrival's height.
    pub door_cruise_height_m: f32,
}

/// [`super::safe_spot`]: the search, and a second look at a near miss.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SafeSpotConfig {
    /// A search that finds no spot, but a best clearance of at least this
    /// (m), flies over that best point at cruise height and searches again
    /// from straight above it, instead of holding at once. From the side a
    /// car's or a wall's flank is in view and reads as obstacle, so a
    /// driveway 2.7 m clear on the ground can measure 2.3-2.5 m from a few
    /// metres off; from straight above, its roof alone is seen. The flight is
    /// at cruise height over a point this far from everything seen, so it is
    /// as safe as the transit. The bar itself never drops: a second search
    /// that still finds nothing holds.
    pub near_miss_clearance_m: f32,
    /// How many such second looks one mission may take (0: never).
    pub near_miss_looks: u32,
}

/// [`super::move_to_spot`]: over the spot, a look from straight above must
/// confirm it before the descent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ConfirmConfig {
    /// Looks from straight above the spot allowed before descending; the
    /// descent needs one that confirms the spot clear, else the mission holds
    /// with `NoSafeSpot`.
    pub max_spot_refinements: u32,
    /// A confirming look nudges the spot when its own safe spot is more than
    /// this far away (m) ...
    pub spot_refinement_m: f32,
    /// ... but never by more than this (m): a look that finds the spot clear
    /// corrects its back-projection, it does not re-decide where to go. From
    /// a new viewpoint the planner may prefer a spot far away (even on a
    /// neighbour's lawn that now looks nearer); the spot chosen is clear, so
    /// it is kept. Only a look that finds the spot *not* clear re-targets.
    pub spot_refinement_max_m: f32,
    /// A look that finds the spot *not* clear re-targets to that image's safe
    /// spot only when that spot lies in the region as planned in the image
    /// the spot was chosen in (within
    /// [`ConfirmConfig::retarget_region_tolerance_m`]); otherwise the mission
    /// holds. Over the spot the house may be at the image's edge or out of
    /// it, where the front estimate and the regions are least reliable, and
    /// the planner's best spot there can be another part of the street
    /// altogether (a sidewalk 20 m off). The region planned with the house in
    /// view already says where the recipient's driveway or yard is; the look
    /// from above is for the room, not for re-deciding that. `false`
    /// re-targets anywhere.
    pub retarget_within_region: bool,
    /// How far outside the planned region a re-target may still be (m): the
    /// two images disagree by their parallax and the segmenter's outlines.
    pub retarget_region_tolerance_m: f32,
}

/// [`super::descend`]: down to the hover height, looking down on the way to
/// undo the wind's push.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DescendConfig {
    /// Heights above the ground (m) at which the descent looks down again to
    /// undo the wind's push (`doorstep_planning::descent::look`): at each,
    /// the spot is moved to more room when the image shows it short of the
    /// required clearance. Empty: descend blind, as the paper does. Looks are
    /// only taken from at least [`Self::descent_look_min_height_m`]. Two
    /// looks, because the wind pushes in proportion to the height descended
    /// and the last look leaves the push of its own height.
    pub descent_look_heights_m: Vec<f32>,
    /// Lowest height a look is taken from (m): below it a tree's crown or a
    /// two-storey eave is above the camera, and the standing-obstacle
    /// geometry of the clearance map no longer holds.
    pub descent_look_min_height_m: f32,
    /// How far a look may move the spot by its clearance alone (m): a wind
    /// push, not a new plan.
    pub descent_look_radius_m: f32,
    /// On the front paved area, looks are only taken from at least this
    /// height (m). The paved area is a strip 3-5 m wide whose edge is never
    /// far, and from lower down the standing-obstacle priors misjudge a crown
    /// (the error grows as `d dz / h`) and slide the spot onto the lawn. A
    /// yard is wide, and there the low look only helps.
    pub paved_look_min_height_m: f32,
}

/// [`super::land`]: the touchdown.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LandConfig {
    /// Range below which the vehicle counts as landed (m).
    pub landed_range_m: f32,
    /// Before landing on the front paved area, look round with the front
    /// stereo pair at the hover height and land only where nothing stands
    /// in the way down ([`super::land_check`]). The paved area only: cars
    /// park there, and a dark car on dark asphalt is what the segmenter
    /// misses (issue 27); over the yards the look round's seconds of
    /// odometry drift cost more than it found (docs/mission.md).
    pub check: bool,
    /// The look round's headings, evenly spaced over the full turn: the
    /// front camera's 90 deg, less the matcher's blind left edge, needs 6.
    pub check_headings: usize,
    /// Every this many pixels of the left image is a point (both axes).
    pub check_stride_px: usize,
    /// Looks round at most this many times (the first, and one after each
    /// slide to room): a second obstacle after a slide holds.
    pub check_rounds: usize,
    /// What stands in the way down, and how far the drone slides to room.
    pub column: ColumnConfig,
}

impl Default for MissionConfig {
    fn default() -> Self {
        Self {
            descent: DescentConfig::default(),
            hover_height_m: 2.0,
            cruise_speed_mps: 0.5,
            position_tolerance_m: 0.15,
            settle_speed_mps: 0.08,
            range_agreement_m: 1.5,
            max_perception_failures: 3,
            transit: TransitConfig::default(),
            safe_spot: SafeSpotConfig::default(),
            confirm: ConfirmConfig::default(),
            descend: DescendConfig::default(),
            land: LandConfig::default(),
            door: DoorConfig::default(),
        }
    }
}

impl Default for TransitConfig {
    fn default() -> Self {
        Self {
            resegment_period_s: 1.0,
            max_transit_s: 120.0,
            transit_patience_s: 30.0,
            door_cruise_height_m: 20.0,
        }
    }
}

impl Default for SafeSpotConfig {
    fn default() -> Self {
        Self {
            near_miss_clearance_m: 2.0,
            near_miss_looks: 1,
        }
    }
}

impl Default for ConfirmConfig {
    fn default() -> Self {
        Self {
            max_spot_refinements: 3,
            spot_refinement_m: 0.4,
            spot_refinement_max_m: 2.0,
            retarget_within_region: true,
            retarget_region_tolerance_m: 1.0,
        }
    }
}

impl Default for DescendConfig {
    fn default() -> Self {
        Self {
            descent_look_heights_m: vec![15.0, 8.0],
            descent_look_min_height_m: 6.0,
            descent_look_radius_m: 1.5,
            paved_look_min_height_m: 12.0,
        }
    }
}

impl Default for LandConfig {
    fn default() -> Self {
        Self {
            landed_range_m: 0.2,
            check: true,
            check_headings: 6,
            check_stride_px: 2,
            check_rounds: 2,
            column: ColumnConfig::default(),
        }
    }
}

/// The sections of the nested form, and the fields each took from the flat
/// form of earlier versions.
const FLAT_FIELDS: [(&str, &[&str]); 5] = [
    (
        "transit",
        &["resegment_period_s", "max_transit_s", "transit_patience_s"],
    ),
    ("safe_spot", &["near_miss_clearance_m", "near_miss_looks"]),
    (
        "confirm",
        &[
            "max_spot_refinements",
            "spot_refinement_m",
            "spot_refinement_max_m",
            "retarget_within_region",
            "retarget_region_tolerance_m",
        ],
    ),
    (
        "descend",
        &[
            "descent_look_heights_m",
            "descent_look_min_height_m",
            "descent_look_radius_m",
            "paved_look_min_height_m",
        ],
    ),
    ("land", &["landed_range_m"]),
];

impl MissionConfig {
    /// Reads a configuration from JSON, nested by phase or flat (the form
    /// of earlier versions); missing fields take their defaults, unknown ones
    /// are an error that names them. Validated.
    pub fn from_json(text: &str) -> Result<Self, MissionError> {
        let mut value: serde_json::Value = serde_json::from_str(text)
            .map_err(|e| MissionError::InvalidConfig(format!("not JSON: {e}")))?;
        if let Some(top) = value.as_object_mut() {
            for (section, fields) in FLAT_FIELDS {
                for field in fields {
                    let Some(v) = top.remove(*field) else {
                        continue;
                    };
                    let entry = top
                        .entry(section)
                        .or_insert_with(|| serde_json::Value::Object(Default::default()));
                    let Some(obj) = entry.as_object_mut() else {
                        return Err(MissionError::InvalidConfig(format!(
                            "`{section}` must be an object of settings"
                        )));
                    };
                    if obj.contains_key(*field) {
                        return Err(MissionError::InvalidConfig(format!(
                            "`{field}` is given twice, at the top and in `{section}`: keep one"
                        )));
                    }
                    obj.insert((*field).to_string(), v);
                }
            }
        }
        let config: MissionConfig = serde_json::from_value(value)
            .map_err(|e| MissionError::InvalidConfig(e.to_string()))?;
        config.validate()?;
        Ok(config)
    }

    /// Checks every field; the message names the field.
    pub fn validate(&self) -> Result<(), MissionError> {
        self.descent
            .validate()
            .map_err(|e| MissionError::InvalidConfig(e.to_string()))?;
        self.land
            .column
            .validate()
            .map_err(|e| MissionError::InvalidConfig(format!("mission.land.column: {e}")))?;
        for (name, n) in [
            ("land.check_headings", self.land.check_headings),
            ("land.check_stride_px", self.land.check_stride_px),
            ("land.check_rounds", self.land.check_rounds),
        ] {
            if n == 0 {
                return Err(MissionError::InvalidConfig(format!(
                    "mission.{name} = 0: must be at least 1"
                )));
            }
        }
        let metres = [
            ("hover_height_m", self.hover_height_m),
            ("cruise_speed_mps", self.cruise_speed_mps),
            (
                "transit.door_cruise_height_m",
                self.transit.door_cruise_height_m,
            ),
            ("position_tolerance_m", self.position_tolerance_m),
            ("settle_speed_mps", self.settle_speed_mps),
            ("range_agreement_m", self.range_agreement_m),
            ("confirm.spot_refinement_m", self.confirm.spot_refinement_m),
            (
                "confirm.spot_refinement_max_m",
                self.confirm.spot_refinement_max_m,
            ),
            (
                "confirm.retarget_region_tolerance_m",
                self.confirm.retarget_region_tolerance_m,
            ),
            ("land.landed_range_m", self.land.landed_range_m),
            (
                "safe_spot.near_miss_clearance_m",
                self.safe_spot.near_miss_clearance_m,
            ),
            (
                "descend.descent_look_min_height_m",
                self.descend.descent_look_min_height_m,
            ),
            (
                "descend.descent_look_radius_m",
                self.descend.descent_look_radius_m,
            ),
            (
                "descend.paved_look_min_height_m",
                self.descend.paved_look_min_height_m,
            ),
            ("door.yaw_tolerance_deg", self.door.yaw_tolerance_deg),
            ("door.voxel_resolution_m", self.door.voxel_resolution_m),
            ("door.max_range_m", self.door.max_range_m),
            ("door.drop_offset_m", self.door.drop_offset_m),
            ("door.final_height_m", self.door.final_height_m),
            ("door.disparity_sigma_px", self.door.disparity_sigma_px),
        ];
        for (name, v) in metres {
            if !(v.is_finite() && v > 0.0) {
                return Err(MissionError::InvalidConfig(format!(
                    "mission.{name} = {v}: must be a positive number"
                )));
            }
        }
        self.door.validate()?;
        for (name, heights) in [(
            "descent_look_heights_m",
            &self.descend.descent_look_heights_m,
        )] {
            if let Some(h) = heights.iter().find(|h| !(h.is_finite() && **h > 0.0)) {
                return Err(MissionError::InvalidConfig(format!(
                    "mission.descend.{name} contains {h}: every height must be a positive number of metres"
                )));
            }
        }
        for (name, v) in [
            (
                "transit.resegment_period_s",
                self.transit.resegment_period_s,
            ),
            ("transit.max_transit_s", self.transit.max_transit_s),
            (
                "transit.transit_patience_s",
                self.transit.transit_patience_s,
            ),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(MissionError::InvalidConfig(format!(
                    "mission.{name} = {v}: must be a positive number of seconds"
                )));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_flat_form_of_earlier_versions_loads_into_the_sections() {
        let c = MissionConfig::from_json(
            r#"{"hover_height_m": 2.5, "max_transit_s": 90, "near_miss_looks": 0,
                "retarget_within_region": false, "descent_look_heights_m": [14],
                "landed_range_m": 0.3}"#,
        )
        .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(c.hover_height_m, 2.5);
        assert_eq!(c.transit.max_transit_s, 90.0);
        assert_eq!(c.safe_spot.near_miss_looks, 0);
        assert!(!c.confirm.retarget_within_region);
        assert_eq!(c.descend.descent_look_heights_m, vec![14.0]);
        assert_eq!(c.land.landed_range_m, 0.3);
        // Everything else keeps its default.
        assert_eq!(c.transit.resegment_period_s, 1.0);
        assert_eq!(c.descent, DescentConfig::default());
    }

    #[test]
    fn the_nested_form_round_trips_and_the_empty_one_is_the_default() {
        let d = MissionConfig::default();
        let text = serde_json::to_string(&d).unwrap_or_default();
        assert_eq!(MissionConfig::from_json(&text), Ok(d.clone()));
        assert_eq!(MissionConfig::from_json("{}"), Ok(d));
    }

    #[test]
    fn unknown_twice_given_and_out_of_range_fields_are_named() {
        let err = |t: &str| match MissionConfig::from_json(t) {
            Err(MissionError::InvalidConfig(m)) => m,
            Ok(_) => panic!("{t} was accepted"),
        };
        assert!(err(r#"{"hover_hieght_m": 2}"#).contains("hover_hieght_m"));
        assert!(err(r#"{"max_transit_s": 9, "transit": {"max_transit_s": 8}}"#).contains("twice"));
        assert!(err(r#"{"transit": {"max_transit_s": -1}}"#).contains("transit.max_transit_s"));
        assert!(
            err(r#"{"descend": {"descent_look_heights_m": [0]}}"#)
                .contains("descent_look_heights_m")
        );
        assert!(err("[1, 2").contains("not JSON"));
    }
}
