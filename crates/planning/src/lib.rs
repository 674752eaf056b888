//! # doorstep-planning
//!
//! Planning for the doorstep autonomy. Today: [`descent`], the paper's
//! estimator of where to descend next to the recipient's house (Sec. IV), as
//! pure functions of a segmented down image. It never sees ground truth: its
//! inputs are a label map, the camera intrinsics, a range height and an
//! odometry pose estimate. And [`route`], the front-door stage's route round
//! the house (Sec. V): the roof's offset outline from the aerial occupancy
//! grid, A* on a 2D grid, replanning against the stereo voxel map, and the
//! checks that a seen door is the recipient's front door. And [`frontier`],
//! the paper's baseline: frontier exploration (Yamauchi 1997) on the voxel
//! map projected to 2D. And [`landing`], the last metres: whether the way
//! down from the hover is clear of what the front stereo pair saw.

pub mod descent;
pub mod frontier;
pub mod landing;
pub mod route;
