//! # doorstep-core
//!
//! The vocabulary every doorstep crate shares: frames and poses, the pinhole
//! camera with the paper's back-projection (Eq. 7), the aerial label classes and
//! label maps, the delivery targets, and the [`Sensors`]/[`Vehicle`] traits that are
//! the *only* window the autonomy has on the world.
//!
//! Conventions (see `ARCHITECTURE.md`): SI units; world frame ENU (z up); body
//! frame FLU (x forward); camera frames OpenCV (x right, y down, z forward);
//! pixel `(u, v)` with `u` right and `v` down.
//!
//! ```
//! use doorstep_core::{Intrinsics, DeliveryTarget};
//! let cam = Intrinsics::from_hfov(512, 512, 90f32.to_radians());
//! // Eq. 7: the image centre seen from 20 m is straight below the camera.
//! let p = cam.back_project(cam.cx, cam.cy, 20.0);
//! assert!(p.x.abs() < 1e-6 && p.y.abs() < 1e-6 && (p.z - 20.0).abs() < 1e-6);
//! let t: DeliveryTarget = "back-yard".parse().unwrap();
//! assert_eq!(t, DeliveryTarget::BackYard);
//! ```

pub mod camera;
pub mod command;
pub mod dataset;
pub mod frame;
pub mod label;
pub mod rng;
pub mod sensors;
pub mod target;

pub use camera::Intrinsics;
pub use command::{Command, Vehicle, VehicleError};
pub use frame::{Pose, T_BODY_DOWNCAM, T_BODY_FRONTCAM, Transform};
pub use label::{AerialClass, LabelMap, LabelMapError};
pub use sensors::{
    CameraFrame, DepthImage, Odometry, RangeReading, SensorError, Sensors, StereoFrame,
};
pub use target::{DeliveryTarget, ParseTargetError};

/// Re-exported maths types (the same `glam` that parry3d uses).
pub use glam::{Mat3, Quat, Vec2, Vec3};
/// Re-exported image type used for camera frames.
pub use image::RgbImage;
