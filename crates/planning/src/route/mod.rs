//! The front-door stage's route (paper Sec. V, "Door Search"): round the
//! recipient's house at a clearance, planned on the aerial occupancy grid
//! and replanned on the stereo voxel map.
//!
//! | step | module |
//! |---|---|
//! | the world-aligned 2D grid, obstacles inflated by the drone's radius | [`grid`] |
//! | the roof's outline and its outward offset, world (x, y) | [`footprint`], [`polygon`] |
//! | the route from the descent spot round the offset, both ways | [`tour`] |
//! | A* between points, shortened by line of sight | [`search`] |
//! | the remaining path checked and detoured on the voxel map | [`replan`] |
//! | a seen door: the recipient's? the front one? | [`door_check`] |
//!
//! Everything is a pure function of the autonomy's own maps: the aerial grid
//! built from the segmented down image (its odometry-estimated pose), and the
//! voxel map built from stereo. All positions are world ENU (m).
//!
//! ## Using it in a mission
//!
//! ```
//! use doorstep_core::{AerialClass, Intrinsics, LabelMap, Pose, T_BODY_DOWNCAM, Vec2, Vec3};
//! use doorstep_mapping::{AerialOccupancyGrid, VoxelMap, VoxelMapConfig};
//! use doorstep_planning::descent::PixelMask;
//! use doorstep_planning::route::*;
//!
//! // A 10 x 8 m house seen from 20 m: 128 px at 90 deg, the camera over (5, 4).
//! let k = Intrinsics::from_hfov(128, 128, 90f32.to_radians());
//! let t = Pose::new(Vec3::new(5.0, 4.0, 20.0), 0.0).to_transform().compose(&T_BODY_DOWNCAM);
//! let labels = LabelMap::from_fn(128, 128, |u, v| {
//!     let p = t.transform_point(k.back_project(u as f32 + 0.5, v as f32 + 0.5, 20.0));
//!     if (0.0..10.0).contains(&p.x) && (0.0..8.0).contains(&p.y) { AerialClass::Roof } else { AerialClass::Grass }
//! });
//! let aerial = AerialOccupancyGrid::from_labels(&labels, &k, 20.0, &t).unwrap();
//! let roof = PixelMask::of_class(&labels, AerialClass::Roof);
//!
//! let config = RouteConfig::default();
//! let grid = PlanningGrid::from_aerial(&aerial, GridConfig::default()).unwrap();
//! let footprint = footprint_from_roof_mask(&aerial, &roof, &config).unwrap();
//! let spot = Vec2::new(3.0, -4.0);
//! let route = footprint_route(&footprint, spot, Some(Vec2::new(8.0, 0.0)), &config).unwrap();
//! let path = to_flight_height(&plan_route_path(&grid, spot, &route, &config).unwrap().points, FLIGHT_HEIGHT_M);
//!
//! // Each control step: replan what is left against the voxel map.
//! let voxels = VoxelMap::new(VoxelMapConfig::default()).unwrap();
//! match replan_path(&path, &voxels, &grid, &ReplanConfig::default()) {
//!     Ok(Replan::Clear) => {}                         // keep flying `path`
//!     Ok(Replan::Detoured { path: new_path, .. }) => { let _ = new_path; } // fly this instead
//!     Err(e) => panic!("{e}"),                        // "path blocked": hold, report
//! }
//! ```

pub mod config;
pub mod door_check;
pub mod error;
pub mod footprint;
pub mod grid;
pub mod polygon;
pub mod replan;
pub mod search;
#[cfg(test)]
mod test_scenes;
pub mod tour;

pub use config::{DRONE_RADIUS_M, FLIGHT_HEIGHT_M, GridConfig, ReplanConfig, RouteConfig};
pub use door_check::{DoorCheckConfig, DoorRejection, check_front_door};
pub use error::RouteError;
pub use footprint::{
    RoofFootprint, footprint_from_grid, footprint_from_points, footprint_from_roof_mask,
};
pub use grid::{GridCell, PlanningGrid};
pub use polygon::Polygon;
pub use replan::{Replan, replan_path};
pub use search::{find_path, find_path_with};
pub use tour::{FootprintRoute, RouteLeg, RouteWaypoint, Winding, footprint_route};

use glam::{Vec2, Vec3};

/// A route made flyable on the planning grid.
#[derive(Debug, Clone, PartialEq)]
pub struct RoutePath {
    /// World (x, y) points from the start through the route's waypoints.
    pub points: Vec<Vec2>,
    /// Indices into [`FootprintRoute::waypoints`] of those left out: inside
    /// an inflated obstacle with no free cell within the snap radius, or cut
    /// off from the rest.
    pub skipped_waypoints: Vec<usize>,
}

/// Joins `start` (the drone, world x, y) to the route's waypoints in order
/// with A* on `grid` where a straight line is not free. A waypoint inside an
/// inflated obstacle (a tree by the wall) moves to the nearest free cell
/// within [`RouteConfig::snap_radius_m`], or is skipped; so is one A* cannot
/// reach. "path blocked" when no waypoint can be reached at all.
pub fn plan_route_path(
    grid: &PlanningGrid,
    start: Vec2,
    route: &FootprintRoute,
    config: &RouteConfig,
) -> Result<RoutePath, RouteError> {
    config.validate()?;
    let mut points = vec![start];
    let mut skipped = Vec::new();
    let mut current = start;
    for (k, w) in route.waypoints.iter().enumerate() {
        let snapped = |p: Vec2| {
            let c = grid.cell_of(p)?;
            grid.nearest_free(c, config.snap_radius_m)
                .map(|f| if f == c { p } else { grid.cell_center(f) })
        };
        // A waypoint with no free cell near it, in a side yard narrower
        // than the clearance on both sides (the offset outline runs into
        // the neighbour's house), slides toward the wall until there is
        // one: the drone passes such a wall nearer than the clearance, as
        // close as the grid's inflation allows.
        let target = snapped(w.position).or_else(|| {
            let step = grid.resolution_m();
            let steps = (config.clearance_m / step).floor() as usize;
            (1..=steps).find_map(|k| snapped(w.position + w.toward_wall * (k as f32 * step)))
        });
        let Some(target) = target else {
            skipped.push(k);
            continue;
        };
        if target == current {
            continue;
        }
        if grid.segment_is_free(current, target) {
            points.push(target);
            current = target;
            continue;
        }
        match find_path(grid, current, target, config.snap_radius_m) {
            Ok(leg) => {
                points.extend(leg.into_iter().skip(1));
                current = target;
            }
            Err(RouteError::PathBlocked { .. } | RouteError::GoalBlocked { .. }) => skipped.push(k),
            Err(e) => return Err(e),
        }
    }
    if points.len() < 2 && !route.waypoints.is_empty() {
        return Err(RouteError::PathBlocked {
            from: start,
            to: route.entry,
            reason: "no waypoint of the route round the house can be reached".into(),
        });
    }
    Ok(RoutePath {
        points,
        skipped_waypoints: skipped,
    })
}

/// The points at a constant height `z_m` (world).
pub fn to_flight_height(points: &[Vec2], z_m: f32) -> Vec<Vec3> {
    points.iter().map(|p| p.extend(z_m)).collect()
}

#[cfg(test)]
mod tests {
    use super::test_scenes::{roof_mask, scene};
    use super::*;

    #[test]
    fn a_side_yard_narrower_than_the_clearance_is_flown_nearer_the_wall() {
        let (labels, aerial) = scene(0.0);
        let config = RouteConfig::default();
        let f = footprint_from_roof_mask(&aerial, &roof_mask(&labels), &config).unwrap();
        // A neighbour's wall 2.2 m east of the east wing (x = 12): the
        // offset outline (2.5 m out) lies in it, and the nearest free cell
        // is more than the snap radius from it.
        let wall = (0..=50).flat_map(|j| {
            (0..=5).map(move |i| Vec2::new(14.2 + i as f32 * 0.2, -2.0 + j as f32 * 0.2))
        });
        let grid = PlanningGrid::from_aerial(&aerial, GridConfig::default())
            .unwrap()
            .with_obstacles(wall, 0.1);
        let east_side = Vec2::new(14.5, 3.0);
        let c = grid.cell_of(east_side).unwrap();
        assert!(grid.nearest_free(c, config.snap_radius_m).is_none());
        let spot = Vec2::new(3.0, -4.0);
        let route = footprint_route(&f, spot, Some(Vec2::new(10.0, 0.0)), &config).unwrap();
        let path = plan_route_path(&grid, spot, &route, &config).unwrap();
        let in_side_yard = |p: &Vec2| (12.6..13.6).contains(&p.x) && (0.5..5.5).contains(&p.y);
        assert!(
            path.points.iter().any(in_side_yard),
            "the route never passes the east wing: {:?}",
            path.points
        );
        for p in &path.points {
            assert!(grid.is_free_at(*p), "{p} is not free");
        }
    }
}
