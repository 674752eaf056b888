//! The model sidecar: what a weights file was trained to take and to predict.
//!
//! Weights alone cannot say what input size or class list they were trained
//! with; a network loaded with the wrong ones runs and returns garbage. The
//! sidecar (`segmenter.json`, beside `segmenter.safetensors`) records both, and
//! the channel widths needed to rebuild the network, so a mismatch is an error.

use super::unet::{UNET_STRIDE, UnetShape};
use crate::PerceptionError;
use doorstep_core::AerialClass;
use serde::{Deserialize, Serialize};

/// Format tag of the sidecar.
pub const MODEL_FORMAT: &str = "doorstep-unet-v1";

/// Input channels of the network (RGB).
pub const RGB_CHANNELS: usize = 3;

/// The largest input side accepted (guards against a corrupt sidecar asking for
/// gigabytes of activations).
pub const MAX_INPUT_SIDE: u32 = 2048;

/// The largest logit offset a sidecar may carry (a larger one would silence a
/// class or force it everywhere, which is a corrupt sidecar, not a calibration).
pub const MAX_CLASS_BIAS: f32 = 20.0;

/// Ground sample distance of the training views: a 90 deg camera at 25 m (the
/// middle of the 20-30 m band) sees 50 m across 256 pixels.
pub const DEFAULT_REFERENCE_GSD_M: f32 = 50.0 / 256.0;

fn default_reference_gsd_m() -> f32 {
    DEFAULT_REFERENCE_GSD_M
}

fn default_one() -> usize {
    1
}

fn is_one(x: &usize) -> bool {
    *x == 1
}

/// The sidecar JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModelSpec {
    /// Always [`MODEL_FORMAT`].
    pub format: String,
    /// Width of the network's output and of its trunk's input (pixels); frames
    /// are resized to `full_res_scale` times it.
    pub input_width: u32,
    /// Height of the output and of the trunk's input (pixels).
    pub input_height: u32,
    /// Class names in output-channel order.
    pub classes: Vec<String>,
    /// Channels of the first encoder stage.
    pub base_channels: usize,
    /// Channels of the full-resolution skip branch.
    pub full_res_channels: usize,
    /// Frame pixels per output pixel along each axis: 1 (the network reads an
    /// `input_width x input_height` frame) or 2 (it reads the frame at twice
    /// that, its full-resolution branch through a stride-2 convolution and its
    /// trunk halved; see [`super::unet`]). Absent in older sidecars: 1.
    #[serde(default = "default_one", skip_serializing_if = "is_one")]
    pub full_res_scale: usize,
    /// 3x3 convolutions in the full-resolution branch: 1 (the one that reads
    /// the frame) or 2 (a second, `full_res_channels` to `full_res_channels`,
    /// at the output's resolution; see [`super::unet`]). Absent in older
    /// sidecars: 1.
    #[serde(default = "default_one", skip_serializing_if = "is_one")]
    pub full_res_depth: usize,
    /// Layers of the head before its output 1x1: 1 (the hidden 1x1 that fuses
    /// the trunk with the full-resolution branch) or 2 (then a 3x3
    /// convolution, batch norm and ReLU over those fused features, at the
    /// head's resolution; see [`super::unet`]). Absent in older sidecars: 1.
    #[serde(default = "default_one", skip_serializing_if = "is_one")]
    pub head_depth: usize,
    /// Views of each frame the network is run on at inference, their logits
    /// mapped back and averaged (test-time augmentation): 1 (the frame as it
    /// is), 2 (and its mirror image), 4 (and its vertical mirror and half
    /// turn) or 8 (all eight flips and quarter turns, the training
    /// augmentation's group). Each view costs one forward pass. Absent in
    /// older sidecars: 1.
    #[serde(default = "default_one", skip_serializing_if = "is_one")]
    pub test_time_views: usize,
    /// Ground sample distance the network was trained at (m per network pixel);
    /// [`super::UnetSegmenter::segment_image_at_gsd`] rescales photos to it.
    #[serde(default = "default_reference_gsd_m")]
    pub reference_gsd_m: f32,
    /// How these weights were made (command line, data, steps, validation score).
    #[serde(default)]
    pub provenance: String,
    /// Per-class offsets added to the network's logits before the arg-max (one
    /// per class, or empty for none). Training with class weights and rare-class
    /// crops skews the network towards rare classes; these offsets, fitted on the
    /// validation split by [`crate::calibrate`], undo that skew for mean IoU.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub class_bias: Vec<f32>,
    /// Per-class least margin a blob must reach somewhere to be kept (one per
    /// class, 0 for none, or empty for none): see
    /// [`super::blobs`]. Fitted with the offsets by [`crate::calibrate`].
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub blob_min_margin: Vec<f32>,
    /// An extra roof offset for the pixels darker than a luminance (`None`:
    /// none). The paper's named failure is a shadowed roof read as something
    /// else; here it is read as "other" (the walls in shadow beside it) at
    /// the roof's outline. A roof offset for every pixel fattens the sunlit
    /// outlines too, which the drone's regions are cut along; this one moves
    /// only the dark outlines. Fitted with the offsets by [`crate::calibrate`]
    /// (`train calibrate --shadow-roof-boost`). Absent in older sidecars.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shadow_roof_boost: Option<ShadowRoofBoost>,
}

/// See [`ModelSpec::shadow_roof_boost`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ShadowRoofBoost {
    /// A network pixel is dark when the mean luminance (Rec. 601 weights,
    /// 0 black to 1 white) of the input pixels it covers is below this.
    pub luma_below: f32,
    /// The logit added to roof on dark pixels, on top of its class offset.
    pub logit: f32,
}

impl ModelSpec {
    /// A spec for this build's classes ([`AerialClass::ALL`]).
    pub fn new(
        input_width: u32,
        input_height: u32,
        base_channels: usize,
        full_res_channels: usize,
    ) -> Self {
        Self {
            format: MODEL_FORMAT.to_string(),
            input_width,
            input_height,
            classes: AerialClass::ALL
                .iter()
                .map(|c| c.name().to_string())
                .collect(),
            base_channels,
            full_res_channels,
            full_res_scale: 1,
            full_res_depth: 1,
            head_depth: 1,
            test_time_views: 1,
            reference_gsd_m: DEFAULT_REFERENCE_GSD_M,
            provenance: String::new(),
            class_bias: Vec::new(),
            blob_min_margin: Vec::new(),
            shadow_roof_boost: None,
        }
    }

    /// The network's channel layout.
    pub fn shape(&self) -> UnetShape {
        UnetShape {
            in_channels: RGB_CHANNELS,
            base_channels: self.base_channels,
            full_res_channels: self.full_res_channels,
            full_res_scale: self.full_res_scale,
            full_res_depth: self.full_res_depth,
            head_depth: self.head_depth,
            classes: self.classes.len(),
        }
    }

    /// Frame size the network reads: `full_res_scale` times the output size.
    pub fn frame_size(&self) -> (u32, u32) {
        let s = self.full_res_scale as u32;
        (s * self.input_width, s * self.input_height)
    }

    /// Checks the spec against this build: format, input size, and that the class
    /// list is exactly [`AerialClass::ALL`] in order (a label map can only hold those).
    pub fn validate(&self, source_name: &str) -> Result<(), PerceptionError> {
        let bad = |message: String| PerceptionError::BadModelSpec {
            source_name: source_name.to_string(),
            message,
        };
        if self.format != MODEL_FORMAT {
            return Err(bad(format!(
                "format is {:?}, expected {MODEL_FORMAT:?}",
                self.format
            )));
        }
        for (what, side) in [("width", self.input_width), ("height", self.input_height)] {
            if side == 0 || side > MAX_INPUT_SIDE || !(side as usize).is_multiple_of(UNET_STRIDE) {
                return Err(bad(format!(
                    "input {what} {side} must be a positive multiple of {UNET_STRIDE} up to {MAX_INPUT_SIDE}"
                )));
            }
        }
        if !(self.reference_gsd_m.is_finite() && self.reference_gsd_m > 0.0) {
            return Err(bad(format!(
                "reference_gsd_m {} must be a positive number of metres",
                self.reference_gsd_m
            )));
        }
        if self.base_channels == 0 {
            return Err(bad("base_channels must be positive".to_string()));
        }
        // Both options of the full-resolution branch are 1 or 2, and 2 needs the branch.
        for (field, value, meaning) in [
            (
                "full_res_scale",
                self.full_res_scale,
                "frame pixels per output pixel",
            ),
            (
                "full_res_depth",
                self.full_res_depth,
                "3x3 convolutions in the full-resolution branch",
            ),
        ] {
            if !(1..=2).contains(&value) {
                return Err(bad(format!("{field} {value} must be 1 or 2 ({meaning})")));
            }
            if value == 2 && self.full_res_channels == 0 {
                return Err(bad(format!(
                    "{field} 2 needs a full-resolution branch (full_res_channels > 0)"
                )));
            }
        }
        if !(1..=2).contains(&self.head_depth) {
            return Err(bad(format!(
                "head_depth {} must be 1 or 2 (layers of the head before its output)",
                self.head_depth
            )));
        }
        if ![1, 2, 4, 8].contains(&self.test_time_views) {
            return Err(bad(format!(
                "test_time_views {} must be 1, 2, 4 or 8 (views averaged at inference)",
                self.test_time_views
            )));
        }
        if !self.class_bias.is_empty() && self.class_bias.len() != self.classes.len() {
            return Err(bad(format!(
                "class_bias has {} values for {} classes; give one per class or none",
                self.class_bias.len(),
                self.classes.len()
            )));
        }
        if let Some(b) = self
            .class_bias
            .iter()
            .find(|b| !(b.is_finite() && b.abs() <= MAX_CLASS_BIAS))
        {
            return Err(bad(format!(
                "class_bias value {b} must be a finite logit offset within +-{MAX_CLASS_BIAS}"
            )));
        }
        if !self.blob_min_margin.is_empty() && self.blob_min_margin.len() != self.classes.len() {
            return Err(bad(format!(
                "blob_min_margin has {} values for {} classes; give one per class or none",
                self.blob_min_margin.len(),
                self.classes.len()
            )));
        }
        if let Some(m) = self
            .blob_min_margin
            .iter()
            .find(|m| !(m.is_finite() && **m >= 0.0 && **m <= 2.0 * MAX_CLASS_BIAS))
        {
            return Err(bad(format!(
                "blob_min_margin value {m} must be a logit margin within 0..={}",
                2.0 * MAX_CLASS_BIAS
            )));
        }
        if let Some(b) = self.shadow_roof_boost
            && !(b.luma_below > 0.0
                && b.luma_below <= 1.0
                && b.logit.is_finite()
                && b.logit >= 0.0
                && b.logit <= MAX_CLASS_BIAS)
        {
            return Err(bad(format!(
                "shadow_roof_boost {{ luma_below: {}, logit: {} }} needs a luminance in (0, 1] \
                 and a logit within 0..={MAX_CLASS_BIAS}",
                b.luma_below, b.logit
            )));
        }
        let expected: Vec<&str> = AerialClass::ALL.iter().map(|c| c.name()).collect();
        if self.classes.len() != expected.len() {
            return Err(bad(format!(
                "it predicts {} classes {:?}, but this build labels {} classes {:?}; \
                 retrain the model for this class list",
                self.classes.len(),
                self.classes,
                expected.len(),
                expected
            )));
        }
        if let Some(i) = (0..expected.len()).find(|&i| self.classes[i] != expected[i]) {
            return Err(bad(format!(
                "output channel {i} is {:?} but this build expects {:?} there (classes {:?}); \
                 retrain the model for this class list",
                self.classes[i], expected[i], expected
            )));
        }
        Ok(())
    }

    /// Parses and validates a sidecar.
    pub fn from_json_str(text: &str, source_name: &str) -> Result<Self, PerceptionError> {
        let spec: ModelSpec =
            serde_json::from_str(text).map_err(|e| PerceptionError::BadModelSpec {
                source_name: source_name.to_string(),
                message: e.to_string(),
            })?;
        spec.validate(source_name)?;
        Ok(spec)
    }

    /// Pretty JSON.
    pub fn to_json_pretty(&self) -> String {
        // A struct of strings and numbers always serialises.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn a_spec_for_this_build_validates_and_round_trips() {
        let spec = ModelSpec::new(256, 256, 16, 8);
        spec.validate("test").unwrap();
        let back = ModelSpec::from_json_str(&spec.to_json_pretty(), "test").unwrap();
        assert_eq!(back, spec);
    }

    #[test]
    fn wrong_class_count_or_order_or_size_is_a_clear_error() {
        let mut spec = ModelSpec::new(256, 256, 16, 8);
        spec.classes.pop();
        let e = spec.validate("m.json").unwrap_err().to_string();
        assert!(
            e.contains("predicts 7 classes") && e.contains("m.json"),
            "{e}"
        );

        let mut spec = ModelSpec::new(256, 256, 16, 8);
        spec.classes.swap(0, 1);
        let e = spec.validate("m.json").unwrap_err().to_string();
        assert!(e.contains("output channel 0 is \"paved\""), "{e}");

        let spec = ModelSpec::new(250, 256, 16, 8);
        let e = spec.validate("m.json").unwrap_err().to_string();
        assert!(e.contains("input width 250"), "{e}");

        assert!(ModelSpec::from_json_str("{\"format\": 3}", "x").is_err());

        let mut spec = ModelSpec::new(256, 256, 16, 8);
        spec.full_res_scale = 3;
        let e = spec.validate("m.json").unwrap_err().to_string();
        assert!(e.contains("full_res_scale 3 must be 1 or 2"), "{e}");
        spec.full_res_scale = 2;
        spec.validate("m.json").unwrap();
        assert_eq!(spec.frame_size(), (512, 512));
        let back = ModelSpec::from_json_str(&spec.to_json_pretty(), "m.json").unwrap();
        assert_eq!(back.full_res_scale, 2);
        spec.full_res_depth = 3;
        let e = spec.validate("m.json").unwrap_err().to_string();
        assert!(e.contains("full_res_depth 3 must be 1 or 2"), "{e}");
        spec.full_res_depth = 2;
        spec.validate("m.json").unwrap();
        let json = spec.to_json_pretty();
        assert!(json.contains("\"full_res_depth\": 2"), "{json}");
        assert_eq!(ModelSpec::from_json_str(&json, "m.json").unwrap(), spec);
        spec.full_res_channels = 0;
        let e = spec.validate("m.json").unwrap_err().to_string();
        assert!(e.contains("needs a full-resolution branch"), "{e}");
        // An older sidecar without the field reads as one convolution.
        let old = ModelSpec::new(256, 256, 16, 8).to_json_pretty();
        assert!(!old.contains("full_res_depth"), "{old}");
        assert_eq!(
            ModelSpec::from_json_str(&old, "m.json")
                .unwrap()
                .full_res_depth,
            1
        );

        // The head's depth: 1 or 2, with or without the branch; older sidecars read as 1.
        let mut spec = ModelSpec::new(256, 256, 16, 0);
        assert!(!spec.to_json_pretty().contains("head_depth"));
        spec.head_depth = 0;
        let e = spec.validate("m.json").unwrap_err().to_string();
        assert!(e.contains("head_depth 0 must be 1 or 2"), "{e}");
        spec.head_depth = 2;
        spec.validate("m.json").unwrap();
        let json = spec.to_json_pretty();
        assert!(json.contains("\"head_depth\": 2"), "{json}");
        assert_eq!(ModelSpec::from_json_str(&json, "m.json").unwrap(), spec);

        let mut spec = ModelSpec::new(256, 256, 16, 8);
        spec.class_bias = vec![0.0; 3];
        let e = spec.validate("m.json").unwrap_err().to_string();
        assert!(e.contains("class_bias has 3 values for 8 classes"), "{e}");
        spec.class_bias = vec![0.0; 8];
        spec.class_bias[4] = f32::NAN;
        assert!(spec.validate("m.json").is_err());
        spec.class_bias[4] = -1.5;
        spec.validate("m.json").unwrap();
        let back = ModelSpec::from_json_str(&spec.to_json_pretty(), "m.json").unwrap();
        assert_eq!(back.class_bias, spec.class_bias);
        // Sidecars without blob margins keep every blob and write none.
        assert!(back.blob_min_margin.is_empty());
        assert!(!spec.to_json_pretty().contains("blob_min_margin"));
        spec.blob_min_margin = vec![0.0; 2];
        let e = spec.validate("m.json").unwrap_err().to_string();
        assert!(
            e.contains("blob_min_margin has 2 values for 8 classes"),
            "{e}"
        );
        spec.blob_min_margin = vec![0.0; 8];
        spec.blob_min_margin[3] = -0.5;
        let e = spec.validate("m.json").unwrap_err().to_string();
        assert!(e.contains("blob_min_margin value -0.5"), "{e}");
        spec.blob_min_margin[3] = 1.25;
        let back = ModelSpec::from_json_str(&spec.to_json_pretty(), "m.json").unwrap();
        assert_eq!(back.blob_min_margin, spec.blob_min_margin);
        // The shadow roof boost: absent from older sidecars, checked when present.
        assert!(back.shadow_roof_boost.is_none());
        assert!(!spec.to_json_pretty().contains("shadow_roof_boost"));
        for (luma_below, logit) in [(0.0, 1.0), (1.5, 1.0), (0.3, -1.0), (0.3, f32::NAN)] {
            spec.shadow_roof_boost = Some(ShadowRoofBoost { luma_below, logit });
            let e = spec.validate("m.json").unwrap_err().to_string();
            assert!(e.contains("shadow_roof_boost"), "{e}");
        }
        spec.shadow_roof_boost = Some(ShadowRoofBoost {
            luma_below: 0.35,
            logit: 1.5,
        });
        let back = ModelSpec::from_json_str(&spec.to_json_pretty(), "m.json").unwrap();
        assert_eq!(back.shadow_roof_boost, spec.shadow_roof_boost);
    }
}
