//! The route's settings, with the paper's values as defaults.

use super::error::RouteError;
use crate::descent::PAPER_CLEARANCE_M;
use serde::{Deserialize, Serialize};

/// The drone's radius (m): its frame and propellers seen from above.
pub const DRONE_RADIUS_M: f32 = 0.4;
/// The height the front-door stage flies at (m): the paper's hover after the
/// descent.
pub const FLIGHT_HEIGHT_M: f32 = 2.0;

/// How the 2D planning grid is built from the aerial occupancy grid.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GridConfig {
    /// Cell side (m). 0.2 m keeps a 40 m aerial view at 200x200 cells (A* in
    /// well under a millisecond per leg) and is finer than the margin below.
    pub resolution_m: f32,
    /// The drone's radius (m): obstacles are inflated by it.
    pub drone_radius_m: f32,
    /// Extra clearance beyond the radius (m), for the odometry's drift and the
    /// controller's tracking error at 0.5 m/s.
    pub inflation_margin_m: f32,
    /// Whether ground the aerial image did not cover counts as free. Off: what
    /// was never seen is not known to be safe, so the path stays inside the
    /// view (the descent's safe spot treats the image border the same way).
    pub unseen_is_free: bool,
    /// The most cells a grid may have (guards against a nonsense pose or
    /// height blowing the grid up).
    pub max_cells: usize,
}

impl Default for GridConfig {
    fn default() -> Self {
        Self {
            resolution_m: 0.2,
            drone_radius_m: DRONE_RADIUS_M,
            inflation_margin_m: 0.3,
            unseen_is_free: false,
            max_cells: 4_000_000,
        }
    }
}

impl GridConfig {
    /// The distance (m) kept between the drone's centre and an obstacle.
    pub fn inflation_m(&self) -> f32 {
        self.drone_radius_m + self.inflation_margin_m
    }

    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), RouteError> {
        positive("grid.resolution_m", self.resolution_m)?;
        non_negative("grid.drone_radius_m", self.drone_radius_m)?;
        non_negative("grid.inflation_margin_m", self.inflation_margin_m)?;
        if self.max_cells == 0 {
            return Err(RouteError::BadConfig(
                "grid.max_cells must be at least 1".into(),
            ));
        }
        Ok(())
    }
}

/// The route along the house's footprint.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RouteConfig {
    /// How far outside the roof's outline the route runs (m). The paper's
    /// 2.5 m clearance: the roof's eaves already stand out past the walls, so
    /// the drone passes the wall at 2.5 m or more and its 90 deg stereo
    /// camera sees about 5 m of wall at once. Lower it for narrow side yards.
    pub clearance_m: f32,
    /// Cell side (m) of the raster the roof is outlined on.
    pub raster_resolution_m: f32,
    /// Douglas-Peucker tolerance of the outlines (m): removes the raster's
    /// staircase, keeps the house's corners.
    pub simplify_tolerance_m: f32,
    /// Largest gap between route waypoints (m); corners are always kept.
    pub waypoint_spacing_m: f32,
    /// How far past the door prior the first leg goes (m) before it turns
    /// back, so that a door a few metres off the prior is still passed. 6 m:
    /// a side door behind the garage lies a garage's depth past a prior at
    /// the garage's corner, and 3 m turned back short of it
    /// (EVALUATION.md, door-8421: 43 -> 44 of 60).
    pub door_overshoot_m: f32,
    /// A waypoint (or a start or goal) inside an inflated obstacle moves to
    /// the nearest free cell within this distance (m); farther, it is skipped
    /// (waypoints) or refused (start, goal).
    pub snap_radius_m: f32,
}

impl Default for RouteConfig {
    fn default() -> Self {
        Self {
            clearance_m: PAPER_CLEARANCE_M,
            raster_resolution_m: 0.1,
            simplify_tolerance_m: 0.25,
            waypoint_spacing_m: 1.0,
            door_overshoot_m: 6.0,
            snap_radius_m: 1.0,
        }
    }
}

impl RouteConfig {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), RouteError> {
        positive("route.clearance_m", self.clearance_m)?;
        positive("route.raster_resolution_m", self.raster_resolution_m)?;
        non_negative("route.simplify_tolerance_m", self.simplify_tolerance_m)?;
        positive("route.waypoint_spacing_m", self.waypoint_spacing_m)?;
        non_negative("route.door_overshoot_m", self.door_overshoot_m)?;
        non_negative("route.snap_radius_m", self.snap_radius_m)?;
        Ok(())
    }
}

/// Replanning the remaining path against the stereo voxel map.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReplanConfig {
    /// Radius of the sphere swept along each segment against the voxel map
    /// (m): the drone's radius.
    pub drone_radius_m: f32,
    /// Occupied voxels whose centre lies within this height of the path's
    /// heights (m) are obstacles for the 2D search; the ground and the roof
    /// above stay out of it. The drone's radius plus 0.3 m.
    pub band_half_height_m: f32,
    /// How many detours one call may splice in before it gives up.
    pub max_detours: usize,
    /// Snap radius (m) for the ends of a detour, as [`RouteConfig::snap_radius_m`].
    pub snap_radius_m: f32,
}

impl Default for ReplanConfig {
    fn default() -> Self {
        Self {
            drone_radius_m: DRONE_RADIUS_M,
            band_half_height_m: DRONE_RADIUS_M + 0.3,
            max_detours: 16,
            snap_radius_m: 1.0,
        }
    }
}

impl ReplanConfig {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), RouteError> {
        non_negative("replan.drone_radius_m", self.drone_radius_m)?;
        non_negative("replan.band_half_height_m", self.band_half_height_m)?;
        non_negative("replan.snap_radius_m", self.snap_radius_m)?;
        if self.max_detours == 0 {
            return Err(RouteError::BadConfig(
                "replan.max_detours must be at least 1".into(),
            ));
        }
        Ok(())
    }
}

fn positive(name: &str, x: f32) -> Result<(), RouteError> {
    if x.is_finite() && x > 0.0 {
        Ok(())
    } else {
        Err(RouteError::BadConfig(format!(
            "{name} is {x}: it must be a finite number > 0"
        )))
    }
}

fn non_negative(name: &str, x: f32) -> Result<(), RouteError> {
    if x.is_finite() && x >= 0.0 {
        Ok(())
    } else {
        Err(RouteError::BadConfig(format!(
            "{name} is {x}: it must be a finite number >= 0"
        )))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_values_are_named() {
        GridConfig::default().validate().unwrap();
        RouteConfig::default().validate().unwrap();
        ReplanConfig::default().validate().unwrap();
        let e = RouteConfig {
            clearance_m: -1.0,
            ..RouteConfig::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("route.clearance_m"), "{e}");
        let e = GridConfig {
            resolution_m: f32::NAN,
            ..GridConfig::default()
        }
        .validate()
        .unwrap_err();
        assert!(e.to_string().contains("grid.resolution_m"), "{e}");
        assert!(
            ReplanConfig {
                max_detours: 0,
                ..ReplanConfig::default()
            }
            .validate()
            .is_err()
        );
        assert!((GridConfig::default().inflation_m() - 0.7).abs() < 1e-6);
    }

    #[test]
    fn configs_load_from_json_with_defaults() {
        let c: RouteConfig = serde_json::from_str(r#"{"clearance_m": 1.5}"#).unwrap();
        assert_eq!(c.clearance_m, 1.5);
        assert_eq!(
            c.waypoint_spacing_m,
            RouteConfig::default().waypoint_spacing_m
        );
        assert!(serde_json::from_str::<GridConfig>(r#"{"nope": 1}"#).is_err());
    }
}
