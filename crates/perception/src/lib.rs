//! # doorstep-perception
//!
//! What the drone makes of its camera images. This crate holds the aerial
//! semantic segmentation of the paper's Sec. IV-A: the [`Segmenter`] trait the
//! autonomy calls, a CPU-sized U-Net ([`segment::UnetSegmenter`]) with its own
//! inference engine and hand-written gradients, its training loop ([`train`])
//! and evaluation ([`eval`]). burn is an optional dependency (the `train`
//! feature): the initialisation the shipped weights' recipe draws, and the
//! reference the engine is tested against ([`segment`]).
//! And the front camera's dense stereo ([`stereo`]): semi-global matching of
//! the rectified pair into a disparity map and a point cloud for the voxel map.
//! And doors ([`door`]): the [`door::DoorDetector`] trait, the learned
//! detector that implements it ([`door::detector`]), a door's point and
//! outward normal from its box and the stereo depth (RANSAC plane), fused
//! over frames into the drop point 1 m in front of it.
//!
//! It depends on `doorstep-core` and the NN stack only, never on the simulator:
//! training reads a dataset directory (PNG images, label-index PNGs and a
//! `manifest.json`, see [`doorstep_core::dataset`]) without knowing who wrote it.

pub mod augment;
pub mod calibrate;
pub mod data;
pub mod door;
pub mod error;
pub mod eval;
pub mod image_ops;
pub mod plots;
pub mod segment;
pub mod stereo;
pub mod train;

pub use error::PerceptionError;
pub use segment::UnetSegmenter;

use doorstep_core::{CameraFrame, LabelMap};

/// Turns a downward camera frame into a per-pixel class map of the same size.
pub trait Segmenter {
    /// Segments one frame; the label map has the frame's width and height.
    fn segment(&mut self, frame: &CameraFrame) -> Result<LabelMap, PerceptionError>;

    /// Segments a frame taken `height_m` above the ground, far from the
    /// survey heights (a look on the way down, from 8-15 m). The default is
    /// [`Self::segment`]; a network trained at one ground scale rescales the
    /// frame to it first ([`UnetSegmenter::segment_image_at_gsd`]): from 8 m a
    /// lawn's blades and a driveway's grain are three times the size it has
    /// learned, and read as something else.
    fn segment_at_height(
        &mut self,
        frame: &CameraFrame,
        height_m: f32,
    ) -> Result<LabelMap, PerceptionError> {
        let _ = height_m;
        self.segment(frame)
    }

    /// A short name for reports (`unet`, `oracle`, ...).
    fn name(&self) -> &str;
}
