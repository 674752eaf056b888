//! Why the descent estimator could not give an answer.

use super::region::RegionKind;
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// The safe-spot search found no pixel of the descent region with the required
/// clearance. The mission reports this and hovers; it never guesses.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NoSafeSpot {
    /// Which region was searched.
    pub region: RegionKind,
    /// Pixels in the region.
    pub region_area_px: usize,
    /// The largest clearance found in the region (m); 0 when the region is empty.
    pub best_clearance_m: f32,
    /// The clearance that was required (m).
    pub required_m: f32,
    /// Where the largest clearance was found: that pixel's ground point in the
    /// world frame, through the estimated camera pose (Eq. 7); `None` when the
    /// region is empty. A near miss seen from the side may clear the bar from
    /// straight above (less of a car's or a wall's side in view); the mission
    /// may look again from there (`MissionConfig::near_miss_clearance_m`).
    #[serde(default)]
    pub best_ground_world_est: Option<Vec3>,
}

/// Errors of the descent estimator.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DescentError {
    /// A configuration field is out of range.
    #[error("invalid descent configuration: `{field}` {reason}")]
    InvalidConfig {
        /// The field.
        field: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// The inputs cannot be used (empty image, bad height, ...).
    #[error("invalid descent input: {0}")]
    InvalidInput(String),
    /// No roof segment large enough was seen.
    #[error(
        "no roof segment of at least {min_area_px} px in the {width}x{height} aerial image: \
         is the drone over the house? try a higher altitude"
    )]
    NoRoof {
        /// The area threshold (pixels).
        min_area_px: usize,
        /// Image width (pixels).
        width: usize,
        /// Image height (pixels).
        height: usize,
    },
    /// The tracked roof is no longer where the drone's motion says it should be.
    #[error(
        "lost the recipient's roof: it was predicted at pixel ({:.0}, {:.0}) but no roof \
         segment is there or within the tracking gate; stop, climb, and reset the tracker \
         over the GPS target",
        predicted_px.x, predicted_px.y
    )]
    RoofLost {
        /// Where the previous roof's centroid was predicted in this image.
        predicted_px: Vec2,
    },
    /// No paved pixel at all: the house's orientation cannot be estimated.
    #[error(
        "no paved area in the aerial image: the front of the house cannot be found \
         (Eq. 2 needs the paved area leading to the street); try a higher altitude"
    )]
    NoPavedArea,
    /// No spot in the descent region is far enough from the roof and obstacles.
    #[error(
        "no safe descent spot in the {} region ({} px): the best clearance is {:.2} m, \
         {:.2} m is required; hover and report, do not descend",
        .0.region.name(), .0.region_area_px, .0.best_clearance_m, .0.required_m
    )]
    NoSafeSpot(NoSafeSpot),
}
