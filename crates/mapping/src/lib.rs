//! # doorstep-mapping
//!
//! Maps the autonomy builds from its own sensors. Today: the
//! [`AerialOccupancyGrid`], the paper's "Aerial Occupancy Map" (Sec. V): the
//! segmented down image taken right before the descent, turned into a metric
//! grid on the ground where roof and obstacles (vegetation, tree, car, fence,
//! other) are occupied and paved area and grass are free. Its resolution comes
//! from the height the image was taken at (Eq. 7: `h / f` metres per pixel), and
//! the estimated camera pose places it in the world, so the footprint route can
//! be planned on it and flown in world coordinates.

pub mod aerial_grid;

pub use aerial_grid::{AerialOccupancyGrid, Cell, MappingError, Occupancy};
