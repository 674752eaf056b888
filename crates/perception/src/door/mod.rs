//! Doors seen by the front camera: the detector's interface, and a door's
//! 3D pose from its box and the stereo depth, fused over frames (paper
//! Sec. V, "Path Planning to Door").
//!
//! | step | module |
//! |---|---|
//! | a box per door in the left image ([`DoorDetector`]) | here |
//! | ... by a learned network ([`detector::LearnedDoorDetector`]) | [`detector`] |
//! | the plane of the wall round the box, robustly | [`plane`] |
//! | the door's point and outward normal, world | [`pose`] |
//! | fused over frames, the drop point 1 m out | [`track`] |
//!
//! Whether a door is the recipient's front door (on the chosen roof's
//! footprint, facing the street) is checked where the footprint lives:
//! `doorstep_planning::route::check_front_door`.
//!
//! ```
//! use doorstep_core::{DepthImage, Intrinsics, Pose, T_BODY_FRONTCAM, Vec3};
//! use doorstep_perception::door::{
//!     DoorObservation, DoorPoseConfig, DoorTrack, DoorTrackConfig, ImageBox, estimate_door_pose,
//! };
//!
//! // A wall 3 m ahead of the camera, seen flat on: every pixel's depth is 3 m.
//! let k = Intrinsics::from_hfov(160, 120, 90f32.to_radians());
//! let depth = DepthImage { width: 160, height: 120, data: vec![3.0; 160 * 120] };
//! let t_world_cam = Pose::new(Vec3::new(0.0, 0.0, 2.0), 0.0).to_transform().compose(&T_BODY_FRONTCAM);
//! let door = ImageBox { u_min: 60.0, v_min: 40.0, u_max: 100.0, v_max: 120.0 };
//! let pose = estimate_door_pose(&door, &depth, &k, &t_world_cam, &DoorPoseConfig::default()).unwrap();
//! assert!((pose.normal_world - Vec3::new(-1.0, 0.0, 0.0)).length() < 1e-3); // facing the camera
//!
//! let mut track = DoorTrack::new(DoorTrackConfig::default()).unwrap();
//! track.observe(DoorObservation { stamp_s: 0.0, point_world: pose.point_world, normal_world: pose.normal_world, viewpoint_world: t_world_cam.translation }).unwrap();
//! let drop = track.estimate().unwrap().drop_point(1.0, 0.0).unwrap();
//! assert!((drop.x - (pose.point_world.x - 1.0)).abs() < 1e-3 && drop.z == 0.0);
//! ```

pub mod detector;
pub mod error;
pub mod metrics;
pub mod plane;
pub mod pose;
#[cfg(test)]
mod tests;
pub mod track;

pub use error::DoorError;
pub use plane::{Plane, PlaneFit, RansacConfig, fit_plane_least_squares, fit_plane_ransac};
pub use pose::{
    DisparityDepth, DoorPose, DoorPoseConfig, PixelDepth, door_region_points, estimate_door_pose,
};
pub use track::{
    DROP_OFFSET_M, DoorEstimate, DoorObservation, DoorTrack, DoorTrackConfig, NEAR_RANGE_M,
    TrackDecision,
};

use crate::PerceptionError;
use doorstep_core::StereoFrame;
use glam::Vec2;
use serde::{Deserialize, Serialize};

/// What kind of door a detector saw. What a camera can tell apart: a door a
/// person walks through, or a garage door. Whose door it is (front, back, a
/// neighbour's) is for the checks against the house's footprint.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DoorKind {
    /// A door a person walks through (front, back, side).
    Door,
    /// A garage door: never the delivery door.
    GarageDoor,
}

/// An axis-aligned box in the left image, in continuous pixel coordinates
/// (the top-left pixel's centre is at (0.5, 0.5), as in
/// [`doorstep_core::Intrinsics`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ImageBox {
    /// Left edge (px).
    pub u_min: f32,
    /// Top edge (px).
    pub v_min: f32,
    /// Right edge (px).
    pub u_max: f32,
    /// Bottom edge (px).
    pub v_max: f32,
}

impl ImageBox {
    /// Whether the edges are finite and the box has an area.
    pub fn is_valid(&self) -> bool {
        [self.u_min, self.v_min, self.u_max, self.v_max]
            .iter()
            .all(|x| x.is_finite())
            && self.u_max > self.u_min
            && self.v_max > self.v_min
    }

    /// Width (px).
    pub fn width(&self) -> f32 {
        self.u_max - self.u_min
    }

    /// Height (px).
    pub fn height(&self) -> f32 {
        self.v_max - self.v_min
    }

    /// The centre (px).
    pub fn center(&self) -> Vec2 {
        Vec2::new(
            0.5 * (self.u_min + self.u_max),
            0.5 * (self.v_min + self.v_max),
        )
    }
}

/// One door in one frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DoorDetection {
    /// The door's box in the left image.
    pub bbox: ImageBox,
    /// What kind of door.
    pub kind: DoorKind,
    /// The detector's confidence, 0 to 1 (an oracle reports 1).
    pub score: f32,
}

/// Finds doors in the front camera's left image.
///
/// The stereo frame is passed whole: a learned detector reads the left
/// image; an oracle stand-in (in the simulator, plugged in from outside)
/// uses the capture id to look up what it rendered. The autonomy sees only
/// the boxes.
pub trait DoorDetector {
    /// The doors visible in the frame's left image, best score first.
    fn detect(&mut self, frame: &StereoFrame) -> Result<Vec<DoorDetection>, PerceptionError>;

    /// A short name for reports (`oracle`, `learned`, ...).
    fn name(&self) -> &str;
}
