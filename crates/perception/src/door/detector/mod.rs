//! The learned door detector (issue 30): a small single-stage CenterNet-style
//! network (Zhou et al. 2019, "Objects as Points") that finds doors and
//! garage doors in the front camera's left image, trained from scratch on
//! the CPU on simulated houses and DoorDetect's photographs.
//!
//! | step | module |
//! |---|---|
//! | the frame letterboxed to the input (160 x 120: the 320 x 240 camera halved) | [`data`] |
//! | a strided 3x3 backbone, heatmap, size and offset heads at stride 8 | [`net`] |
//! | peaks of the heatmap (3x3 max pool) above the threshold, best first | [`decode`] |
//! | Gaussian splats, focal loss, L1 at the centres | [`loss`] |
//! | the sidecar and the weights, checked against each other | [`spec`] |
//! | views for training: zoom, shift, flip, colour | [`augment`] |
//! | the training loop | [`train`] |
//! | AP50, precision, recall and garage false positives on a folder | [`evaluate`] |
//!
//! Why half the camera's resolution: a door 2-6 m away is 20-90 px tall in
//! the 320 x 240 frame, 10-45 px at the input, still several heatmap cells;
//! the halving quarters the cost of every layer, which is what lets the
//! network train in half an hour on two cores and run a frame in a few
//! milliseconds on one (docs/door-detector.md).
//!
//! ```no_run
//! use doorstep_perception::door::detector::LearnedDoorDetector;
//! let detector = LearnedDoorDetector::load("models/door-detector".as_ref()).unwrap();
//! let photo = image::open("door.jpg").unwrap().to_rgb8();
//! for d in detector.detect_image(&photo, detector.spec().score_threshold) {
//!     println!("{:?} {:.2} at {:?}", d.kind, d.score, d.bbox);
//! }
//! ```

pub mod augment;
pub mod data;
pub mod decode;
pub mod evaluate;
pub mod loss;
pub mod net;
pub mod spec;
#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests;
pub mod train;

pub use data::{LabelScheme, Letterbox, letterbox, load_yolo_folder};
pub use evaluate::{evaluate_samples, pick_threshold};
pub use net::{DetectorNet, FoldedDetector};
pub use spec::{
    DETECTOR_SPEC_FILE, DETECTOR_WEIGHTS_FILE, DetectorSpec, load_detector, save_detector,
};
pub use train::{DetectorTrainConfig, DetectorTrainReport, train_detector};

use super::{DoorDetection, DoorDetector, DoorKind, ImageBox};
use crate::PerceptionError;
use crate::image_ops::rgb_to_planar;
use crate::segment::engine::FeatureMap;
use decode::{Peak, decode_peaks};
use doorstep_core::{RgbImage, StereoFrame};
use std::path::Path;

/// At most this many boxes per frame.
pub const MAX_DETECTIONS: usize = 20;

/// The learned detector behind [`DoorDetector`] (name `learned`).
#[derive(Debug, Clone)]
pub struct LearnedDoorDetector {
    spec: DetectorSpec,
    net: FoldedDetector,
}

/// The kind of a heatmap class.
fn kind_of(class: usize) -> DoorKind {
    if class == 0 {
        DoorKind::Door
    } else {
        DoorKind::GarageDoor
    }
}

impl LearnedDoorDetector {
    /// The detector in a model directory (`door-detector.json` and
    /// `door-detector.safetensors`, as `doorstep train door-detector` writes).
    pub fn load(dir: &Path) -> Result<Self, PerceptionError> {
        let (spec, net) = load_detector(dir)?;
        Ok(Self::from_net(spec, &net))
    }

    /// A trained network and its sidecar.
    pub fn from_net(spec: DetectorSpec, net: &DetectorNet) -> Self {
        Self {
            spec,
            net: FoldedDetector::from_net(net),
        }
    }

    /// The sidecar.
    pub fn spec(&self) -> &DetectorSpec {
        &self.spec
    }

    /// The peaks scoring at least `threshold` in an image already of the
    /// input size, in its pixels, best first.
    pub fn detect_input(&self, input: &RgbImage, threshold: f32) -> Vec<Peak> {
        let fm = FeatureMap {
            channels: 3,
            height: input.height() as usize,
            width: input.width() as usize,
            data: rgb_to_planar(input),
        };
        decode_peaks(&self.net.forward(fm), threshold, MAX_DETECTIONS)
    }

    /// The doors and garage doors scoring at least `threshold` in an image
    /// of any size, in its pixels (clipped to it), best first.
    pub fn detect_image(&self, img: &RgbImage, threshold: f32) -> Vec<DoorDetection> {
        if img.width() == 0 || img.height() == 0 {
            return Vec::new();
        }
        let (input, lb) = letterbox(img, self.spec.input_width, self.spec.input_height);
        let (w, h) = (img.width() as f32, img.height() as f32);
        self.detect_input(&input, threshold)
            .into_iter()
            .filter_map(|p| {
                let b = lb.to_frame(&p.bbox);
                let bbox = ImageBox {
                    u_min: b.u_min.clamp(0.0, w),
                    v_min: b.v_min.clamp(0.0, h),
                    u_max: b.u_max.clamp(0.0, w),
                    v_max: b.v_max.clamp(0.0, h),
                };
                bbox.is_valid().then_some(DoorDetection {
                    bbox,
                    kind: kind_of(p.class),
                    score: p.score,
                })
            })
            .collect()
    }
}

impl DoorDetector for LearnedDoorDetector {
    fn detect(&mut self, frame: &StereoFrame) -> Result<Vec<DoorDetection>, PerceptionError> {
        if frame.left.width() == 0 || frame.left.height() == 0 {
            return Err(PerceptionError::BadFrame(
                "the front camera's left image is empty".into(),
            ));
        }
        Ok(self.detect_image(&frame.left, self.spec.score_threshold))
    }

    fn name(&self) -> &str {
        "learned"
    }
}
