//! A delivery's log as MCAP, in Foxglove's schemas, for a viewer such as
//! Foxglove (app.foxglove.dev or the desktop app: open the local file).
//!
//! `deliver` writes `delivery.mcap` beside its pictures, and `bench --log`
//! one per chosen flight. The episode keeps its camera frames, its
//! segmentations and its door boxes only when asked
//! ([`crate::episode::run_episode_with`] and [`recorder`]); the rest comes
//! from what every episode keeps (the trajectory, the mission's trace, the
//! door stage's maps). [`write`] writes the file with the `foxglove`
//! crate's MCAP writer (protobuf messages, no chunk compression: the
//! images in it are JPEG already); [`read`] reads one back, counts its
//! channels and draws a picture of it.
//!
//! # Time
//!
//! Every message's log and publish time, and its `timestamp`, is the
//! simulated time since the episode's start in nanoseconds: the first
//! message is at 0, and a viewer shows the flight as starting on
//! 1970-01-01 00:00:00.
//!
//! # Frames
//!
//! `world` is the simulator's world (ENU, z up, metres). `base_link` is
//! the drone's true body (FLU) and `base_link_est` its odometry estimate,
//! both children of `world` on [`topics::TF`], one message per simulator
//! step. `cam_down` and `cam_front_left` (OpenCV: x right, y down, z
//! along the optical axis) hang off `base_link` on [`topics::TF_STATIC`]:
//! the images were rendered at the true pose. What the autonomy built (the
//! planned paths, the voxel map, the door, the safe spot) lies in `world`
//! at its estimated coordinates, the world as the drone believes it, as in
//! `deliver`'s pictures: its offset from the truth is the estimate's error.

pub mod read;
pub mod recorder;
mod schema;
pub mod write;

pub use recorder::{Recording, SharedRecording};

/// The topics of a delivery's log, with the Foxglove schema each carries.
pub mod topics {
    /// `foxglove.FrameTransforms`: `world` -> `base_link` (true) and
    /// `world` -> `base_link_est` (estimate), one message per step.
    pub const TF: &str = "/tf";
    /// `foxglove.FrameTransforms`: the camera mounts, once at time 0.
    pub const TF_STATIC: &str = "/tf_static";
    /// `foxglove.CompressedImage` (JPEG): every down camera frame.
    pub const DOWN_IMAGE: &str = "/down/image";
    /// `foxglove.CameraCalibration`: the down camera, with every frame.
    pub const DOWN_CALIBRATION: &str = "/down/calibration";
    /// `foxglove.CompressedImage` (JPEG): every segmentation over its frame.
    pub const DOWN_SEGMENTATION: &str = "/down/segmentation";
    /// `foxglove.CompressedImage` (JPEG): every front stereo pair's left image.
    pub const FRONT_IMAGE: &str = "/front/left/image";
    /// `foxglove.CameraCalibration`: the front left camera, with every frame.
    pub const FRONT_CALIBRATION: &str = "/front/left/calibration";
    /// `foxglove.ImageAnnotations`: the door detector's boxes on the front
    /// frames it ran on (door green, garage door orange, with the score).
    pub const FRONT_DOOR_BOXES: &str = "/front/left/door_boxes";
    /// `foxglove.PosesInFrame`: each path the front-door stage planned
    /// (route, detour, approach), when it was planned.
    pub const PLANNED_PATH: &str = "/path/planned";
    /// `foxglove.PosesInFrame`: the true path flown so far, once a second.
    pub const FLOWN_TRUE: &str = "/path/flown_true";
    /// `foxglove.PosesInFrame`: the estimated path flown so far, once a second.
    pub const FLOWN_EST: &str = "/path/flown_est";
    /// `foxglove.SceneUpdate`: each safe spot chosen, a disc of its clearance.
    pub const SAFE_SPOT: &str = "/plan/safe_spot";
    /// `foxglove.PointCloud`: the voxel map's occupied voxel centres at the
    /// end (x, y, z float32).
    pub const VOXELS: &str = "/map/voxels";
    /// `foxglove.SceneUpdate`: the door fixes the trace kept (point and
    /// normal), and the track's fused door with its drop point at the end.
    pub const DOOR: &str = "/door/pose";
    /// `foxglove.Log`: every trace event (phase changes as `phase A -> B`,
    /// the rest as their JSON), and the scored result at the end.
    pub const LOG: &str = "/mission/log";

    /// Every topic with its schema name, in the order above.
    pub const ALL: [(&str, &str); 15] = [
        (TF, "foxglove.FrameTransforms"),
        (TF_STATIC, "foxglove.FrameTransforms"),
        (DOWN_IMAGE, "foxglove.CompressedImage"),
        (DOWN_CALIBRATION, "foxglove.CameraCalibration"),
        (DOWN_SEGMENTATION, "foxglove.CompressedImage"),
        (FRONT_IMAGE, "foxglove.CompressedImage"),
        (FRONT_CALIBRATION, "foxglove.CameraCalibration"),
        (FRONT_DOOR_BOXES, "foxglove.ImageAnnotations"),
        (PLANNED_PATH, "foxglove.PosesInFrame"),
        (FLOWN_TRUE, "foxglove.PosesInFrame"),
        (FLOWN_EST, "foxglove.PosesInFrame"),
        (SAFE_SPOT, "foxglove.SceneUpdate"),
        (VOXELS, "foxglove.PointCloud"),
        (DOOR, "foxglove.SceneUpdate"),
        (LOG, "foxglove.Log"),
    ];
}

/// The frames of a delivery's log.
pub mod frames {
    /// The simulator's world, ENU.
    pub const WORLD: &str = "world";
    /// The drone's true body, FLU.
    pub const BASE_LINK: &str = "base_link";
    /// The drone's body where its odometry puts it.
    pub const BASE_LINK_EST: &str = "base_link_est";
    /// The down camera (OpenCV axes).
    pub const CAM_DOWN: &str = "cam_down";
    /// The front stereo pair's left camera (OpenCV axes).
    pub const CAM_FRONT_LEFT: &str = "cam_front_left";
}

/// The file name `deliver` gives the log.
pub const FILE_NAME: &str = "delivery.mcap";

/// Simulated seconds as the log's nanoseconds (negative and non-finite
/// times, which the simulator does not make, as 0).
pub fn sim_nanos(time_s: f64) -> u64 {
    if time_s.is_finite() && time_s > 0.0 {
        (time_s * 1e9).round() as u64
    } else {
        0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simulated_seconds_become_nanoseconds_and_nonsense_becomes_zero() {
        assert_eq!(sim_nanos(1.5), 1_500_000_000);
        assert_eq!(sim_nanos(0.05), 50_000_000);
        assert_eq!(sim_nanos(-1.0), 0);
        assert_eq!(sim_nanos(f64::NAN), 0);
    }

    #[test]
    fn every_topic_is_listed_once() {
        let mut names: Vec<&str> = topics::ALL.iter().map(|(t, _)| *t).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), topics::ALL.len());
    }
}
