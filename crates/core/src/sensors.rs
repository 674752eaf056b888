//! What the drone can sense: the only inputs the autonomy ever gets.
//!
//! Every message carries the time at which it was valid (`stamp_s`, simulated or
//! autopilot seconds since the start of the episode) and the odometry pose
//! estimate at that time, as a real drone's logs would. Nothing here is ground
//! truth: poses are estimates with drift, images are rendered pixels.

use crate::camera::Intrinsics;
use crate::frame::{Pose, Transform};
use glam::Vec3;
use image::RgbImage;
use serde::{Deserialize, Serialize};

/// A sensor could not deliver a reading.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensorError {
    /// This platform has no such sensor.
    #[error("the {0} is not available on this vehicle")]
    Unavailable(&'static str),
    /// The sensor saw nothing within its range (e.g. range finder over a drop).
    #[error("the {0} returned no valid reading")]
    NoReading(&'static str),
    /// The sensor or its driver failed.
    #[error("the {sensor} failed: {reason}")]
    Failed {
        /// Which sensor.
        sensor: &'static str,
        /// What went wrong.
        reason: String,
    },
}

/// The vehicle's own estimate of where it is (drifts over time).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Odometry {
    /// Time of validity (s).
    pub stamp_s: f64,
    /// Estimated pose in the world frame.
    pub pose: Pose,
    /// Estimated velocity, world frame (m/s).
    pub velocity: Vec3,
}

/// One image from a camera, with the intrinsics and mounting needed to use it.
#[derive(Debug, Clone)]
pub struct CameraFrame {
    /// Unique id of this capture within an episode (lets an oracle fetch the
    /// matching ground truth from the simulator without the autonomy seeing it).
    pub id: u64,
    /// Time the image was taken (s).
    pub stamp_s: f64,
    /// Camera intrinsics.
    pub intrinsics: Intrinsics,
    /// Camera mounting, `T_body_cam`.
    pub t_body_cam: Transform,
    /// Odometry pose estimate when the image was taken.
    pub pose_est: Pose,
    /// The pixels.
    pub image: RgbImage,
}

impl CameraFrame {
    /// Estimated `T_world_cam` (odometry pose composed with the mounting).
    pub fn t_world_cam_est(&self) -> Transform {
        self.pose_est.to_transform().compose(&self.t_body_cam)
    }
}

/// A rectified stereo pair from the front camera rig.
#[derive(Debug, Clone)]
pub struct StereoFrame {
    /// Unique capture id.
    pub id: u64,
    /// Time of capture (s).
    pub stamp_s: f64,
    /// Intrinsics shared by both rectified views.
    pub intrinsics: Intrinsics,
    /// Baseline between the optical centres (m); the right camera sits at
    /// `+baseline` along the left camera's x axis.
    pub baseline_m: f32,
    /// Left camera mounting, `T_body_cam`.
    pub t_body_left: Transform,
    /// Odometry pose estimate at capture.
    pub pose_est: Pose,
    /// Left view.
    pub left: RgbImage,
    /// Right view.
    pub right: RgbImage,
}

/// A downward range-finder reading.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RangeReading {
    /// Time of the reading (s).
    pub stamp_s: f64,
    /// Distance along body -z to the first surface (m).
    pub distance_m: f32,
}

/// A dense per-pixel depth image (metres along the optical axis; `f32::INFINITY`
/// where nothing was hit).
#[derive(Debug, Clone, PartialEq)]
pub struct DepthImage {
    /// Width (pixels).
    pub width: usize,
    /// Height (pixels).
    pub height: usize,
    /// Row-major depths.
    pub data: Vec<f32>,
}

impl DepthImage {
    /// Depth at `(u, v)`, `None` outside the image.
    pub fn get(&self, u: usize, v: usize) -> Option<f32> {
        if u < self.width && v < self.height {
            self.data.get(v * self.width + u).copied()
        } else {
            None
        }
    }
}

/// The sensors of a delivery drone, as the autonomy sees them.
///
/// Implemented by the simulator (rendering at the true pose, reporting the
/// drifting estimate) and, later, by the MAVLink bridge. Captures happen on
/// demand, at the vehicle's current state.
pub trait Sensors {
    /// The latest odometry estimate.
    fn odometry(&self) -> Odometry;

    /// Takes a picture with the downward camera.
    fn capture_down(&mut self) -> Result<CameraFrame, SensorError>;

    /// Reads the downward range finder.
    fn range_down(&mut self) -> Result<RangeReading, SensorError>;

    /// Takes a rectified pair with the front stereo camera.
    fn capture_front_stereo(&mut self) -> Result<StereoFrame, SensorError> {
        Err(SensorError::Unavailable("front stereo camera"))
    }
}
