//! The paper's "Descending to the House" (Sec. IV), as pure functions of a
//! segmented down image ([`doorstep_core::LabelMap`]) in pixel coordinates.
//!
//! One file per step, each tested on hand-made label maps with known answers:
//!
//! | step | paper | module |
//! |---|---|---|
//! | segments of a class | "roof segments", "paved area segments" | [`components`] |
//! | roof identification, tracking | Eq. 1 (made robust) | [`roof`] |
//! | house orientation | Eq. 2 (sign and centroid corrected) | [`orientation`] |
//! | the road and its direction | (for Eq. 2's front) | [`road`], [`lines`] |
//! | the street band in front | (where the front regions stop) | [`street_band`] |
//! | the house's axes | (the front snaps to them) | [`roof_rectangle`] |
//! | front/back grass | Eqs. 3-5 (angle from the roof) | [`yards`] |
//! | descent region per target | Sec. IV-A | [`region`] |
//! | fences continued under canopies | (lot lines for the yards) | [`fences`] |
//! | motion, "over the region" | Eq. 6 (sign corrected) | [`motion`] |
//! | exact distance transform | (for Eq. 7's clearance) | [`edt`] |
//! | safe spot | Eq. 7, 2.5 m clearance | [`safe_spot`] |
//! | all of it | Fig. 3 | [`DescentPlanner`] |
//!
//! Where the paper's printed equations disagree with its geometry (Eq. 2's and
//! Eq. 6's signs, Eq. 3's origin), the module says so and follows the geometry.
//!
//! ## Using it in a mission
//!
//! Keep one [`RoofTracker`] per delivery (created over the GPS target) and call
//! [`DescentPlanner::plan`] on every new segmented down image, with the range
//! height and the odometry's `T_world_cam` of that image:
//!
//! * while [`DescentPlan::over_region`] is false, fly
//!   [`DescentPlan::motion`]'s [`Motion::direction_world`] (through the image's
//!   `T_world_cam`) at constant altitude (Eq. 6);
//! * once over the region, take [`DescentPlan::safe_spot`]: fly at constant
//!   altitude to its `ground_world_est` (x, y), then descend; on
//!   `Err(DescentError::NoSafeSpot(..))` hover and report, never guess;
//! * `Err(DescentError::RoofLost { .. })` means the tracked roof vanished:
//!   stop, climb, and [`RoofTracker::reset`] over the GPS target.
//!
//! Plan the safe spot from an image taken over the ground, not over the roof:
//! the range height sets Eq. 7's scale.

pub mod components;
pub mod config;
pub mod door_prior;
pub mod edt;
pub mod error;
pub mod fences;
pub mod lines;
pub mod look;
pub mod mask;
pub mod motion;
pub mod orientation;
pub mod planner;
pub mod region;
pub mod road;
pub mod roof;
pub mod roof_rectangle;
pub mod safe_spot;
pub mod street_band;
#[cfg(test)]
mod test_scenes;
pub mod yards;

pub use components::{
    Components, Connectivity, PixelBox, Segment, class_segments, connected_components,
};
pub use config::{DescentConfig, ObstacleHeights, PAPER_CLEARANCE_M};
pub use door_prior::{DoorPrior, PriorRule};
pub use edt::{DistanceField, PixelSpacing};
pub use error::{DescentError, NoSafeSpot};
pub use look::{
    LookConfig, LookResult, look_down, look_in_map, look_in_region, region_ground_class,
};
pub use mask::{Pixel, PixelMask};
pub use motion::{Motion, MotionGoal};
pub use orientation::{FrontEstimate, FrontMethod, roof_rectangle_axis};
pub use planner::{AerialView, DescentPlan, DescentPlanner, DescentSummary, DoorSpot};
pub use region::{DescentRegion, RANDOM_SPOT_CELL_M, RegionKind, SpotRule};
pub use roof::{CameraGround, RoofChoice, RoofTracker};
pub use safe_spot::{HouseAxis, SafeSpot, elevated_clearance_map, elevated_obstacle_mask};
pub use yards::YardSplit;

/// A roof segment, under the name the team's API contract uses.
pub type RoofSegment = Segment;
