//! Why a door's pose could not be estimated or fused.

/// Everything [`crate::door`] can refuse. Messages say what was wrong and
/// what to do about it.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DoorError {
    /// A configuration value is out of range.
    #[error("door pose configuration: {0}")]
    BadConfig(String),
    /// The detector's box is empty, not finite, or off the image.
    #[error(
        "the door box ({u_min}, {v_min})-({u_max}, {v_max}) is empty or outside the \
         {width}x{height} image: check the detector's output"
    )]
    BadBox {
        /// Left edge (px).
        u_min: f32,
        /// Top edge (px).
        v_min: f32,
        /// Right edge (px).
        u_max: f32,
        /// Bottom edge (px).
        v_max: f32,
        /// Image width (px).
        width: usize,
        /// Image height (px).
        height: usize,
    },
    /// The depth image and the intrinsics describe images of different sizes.
    #[error(
        "the depth is {depth_width}x{depth_height} but the intrinsics are for \
         {width}x{height}: compute the depth on the left image itself (or scale the intrinsics)"
    )]
    SizeMismatch {
        /// Depth width (px).
        depth_width: usize,
        /// Depth height (px).
        depth_height: usize,
        /// Intrinsics width (px).
        width: u32,
        /// Intrinsics height (px).
        height: u32,
    },
    /// Too few stereo points in and around the box to fit a plane.
    #[error(
        "only {found} stereo points in and around the door box (need {min}): the door is too \
         far or without texture; come closer, or wait for another frame"
    )]
    TooFewPoints {
        /// Points found.
        found: usize,
        /// Points needed.
        min: usize,
    },
    /// No plane explains enough of the points.
    #[error(
        "no plane fits the points around the door: {inliers} of {points} within {distance_m} m \
         (need {min_fraction} of them); the stereo depth is too noisy here, skip this frame"
    )]
    NoPlane {
        /// Inliers of the best plane.
        inliers: usize,
        /// Points tried.
        points: usize,
        /// The inlier distance (m).
        distance_m: f32,
        /// The fraction needed.
        min_fraction: f32,
    },
    /// The plane is not a wall: its normal is far from horizontal.
    #[error(
        "the plane around the door box is tilted {tilt_deg:.1} deg from vertical (at most \
         {max_deg} deg): the ground or a roof, not a wall with a door; skip this detection"
    )]
    NotVertical {
        /// Angle between the normal and the horizontal plane (deg).
        tilt_deg: f32,
        /// The most accepted (deg).
        max_deg: f32,
    },
    /// The box centre's ray does not meet the plane in front of the camera.
    #[error(
        "the ray through the door box's centre meets the wall at {angle_deg:.1} deg from its \
         normal (at most {max_deg} deg), or behind the camera: face the door more squarely"
    )]
    RayMissesPlane {
        /// Angle between the ray and the normal (deg).
        angle_deg: f32,
        /// The most accepted (deg).
        max_deg: f32,
    },
    /// An observation or pose holds a NaN or an infinity.
    #[error("the door {0} is not finite")]
    NotFinite(&'static str),
}
