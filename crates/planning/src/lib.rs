//! # doorstep-planning
//!
//! Planning for the doorstep autonomy. Today: [`descent`], the paper's
//! estimator of where to descend next to the recipient's house (Sec. IV), as
//! pure functions of a segmented down image. It never sees ground truth: its
//! inputs are a label map, the camera intrinsics, a range height and an
//! odometry pose estimate.

pub mod descent;
