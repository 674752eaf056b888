//! Why a route, a path or a replan could not be made.

use glam::Vec2;

/// Everything [`crate::route`] can refuse. Messages say what was wrong and
/// what to do about it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RouteError {
    /// A configuration value is out of range.
    #[error("route configuration: {0}")]
    BadConfig(String),
    /// The planning grid would be too large to search.
    #[error(
        "the planning grid would be {width}x{height} cells ({resolution_m} m each): more than \
         {max_cells} cells; raise the grid resolution or plan on a smaller aerial view"
    )]
    GridTooLarge {
        /// Columns.
        width: usize,
        /// Rows.
        height: usize,
        /// Cell side (m).
        resolution_m: f32,
        /// The most cells accepted.
        max_cells: usize,
    },
    /// The roof mask does not match the aerial grid it should be read on.
    #[error(
        "the roof mask is {mask_width}x{mask_height} but the aerial grid is \
         {grid_width}x{grid_height} cells: build the grid from the same label map, uncoarsened"
    )]
    MaskSizeMismatch {
        /// Mask width (pixels).
        mask_width: usize,
        /// Mask height (pixels).
        mask_height: usize,
        /// Grid width (cells).
        grid_width: usize,
        /// Grid height (cells).
        grid_height: usize,
    },
    /// Nothing to draw a footprint from.
    #[error(
        "no roof cells to outline ({0}): is the chosen roof in the aerial image? plan the \
         descent first and pass its roof"
    )]
    NoRoof(String),
    /// A point is outside the planning grid.
    #[error(
        "the {what} at ({:.1}, {:.1}) lies outside the planning grid: plan from an aerial image \
         that covers it", point.x, point.y
    )]
    OutsideGrid {
        /// Which point ("start", "goal", ...).
        what: &'static str,
        /// The point, world (m).
        point: Vec2,
    },
    /// The start is inside an (inflated) obstacle with no free cell near it.
    #[error(
        "the start ({:.1}, {:.1}) is within the drone's clearance of an obstacle and no free \
         cell lies within {snap_radius_m} m: move away from the obstacle first",
        point.x, point.y
    )]
    StartBlocked {
        /// The start, world (m).
        point: Vec2,
        /// How far a free cell was looked for (m).
        snap_radius_m: f32,
    },
    /// The goal is inside an (inflated) obstacle with no free cell near it.
    #[error(
        "the goal ({:.1}, {:.1}) is within the drone's clearance of an obstacle and no free cell \
         lies within {snap_radius_m} m: choose another goal",
        point.x, point.y
    )]
    GoalBlocked {
        /// The goal, world (m).
        point: Vec2,
        /// How far a free cell was looked for (m).
        snap_radius_m: f32,
    },
    /// No collision-free path exists on the grid.
    #[error(
        "path blocked: no collision-free path from ({:.1}, {:.1}) to ({:.1}, {:.1}) ({reason}); \
         hold position with the package and report",
        from.x, from.y, to.x, to.y
    )]
    PathBlocked {
        /// Where the search started, world (m).
        from: Vec2,
        /// Where it had to reach, world (m).
        to: Vec2,
        /// What closed it.
        reason: String,
    },
    /// The drone itself is in collision in the voxel map.
    #[error(
        "the drone's position ({:.2}, {:.2}, {:.2}) is within {radius_m} m of an occupied voxel: \
         no path can start there; back off the way it came, then replan",
        point.x, point.y, point.z
    )]
    StartInCollision {
        /// The position, world (m).
        point: glam::Vec3,
        /// The radius checked (m).
        radius_m: f32,
    },
}
