//! The learned aerial segmenter (the paper's Sec. IV-A): a CPU-sized U-Net,
//! its weights and sidecar, and the [`Segmenter`](crate::Segmenter) that runs it.
//!
//! A frame of any size is resized to the network's input size (from the
//! sidecar), segmented, and the class map is resized back (nearest) to the
//! frame's size, so pixel `(u, v)` of the result labels pixel `(u, v)` of the frame
//! and the camera intrinsics of the frame still apply (Eq. 7).
//!
//! ```no_run
//! use doorstep_perception::segment::UnetSegmenter;
//! let mut seg = UnetSegmenter::load_default()?;
//! let img = image::open("aerial.png").map_err(|e| e.to_string())?.to_rgb8();
//! let labels = seg.segment_image(&img)?;
//! println!("{}x{} labels from {}", labels.width(), labels.height(), seg.spec().provenance);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod backprop;
pub(crate) mod blobs;
mod direct;
pub mod engine;
pub mod spec;
pub mod unet;

pub use spec::{MODEL_FORMAT, ModelSpec, ShadowRoofBoost};
pub use unet::{UNET_STRIDE, Unet, UnetShape};

use crate::image_ops::{
    d4_unview, d4_view, labels_from_argmax, resize_labels_nearest, resize_rgb, rgb_to_planar,
};
use crate::{PerceptionError, Segmenter};
use burn::prelude::*;
use burn::store::{ModuleSnapshot, SafetensorsStore};
use doorstep_core::{CameraFrame, LabelMap, RgbImage};
use rayon::prelude::*;
use std::path::Path;

/// File name of the sidecar inside a model directory.
pub const SPEC_FILE: &str = "segmenter.json";
/// File name of the weights inside a model directory.
pub const WEIGHTS_FILE: &str = "segmenter.safetensors";

/// The shipped sidecar, compiled into the binary (see `docs/segmenter.md`).
const SHIPPED_SPEC: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../models/segmenter/segmenter.json"
));
/// The shipped weights, compiled into the binary so it works from any directory.
const SHIPPED_WEIGHTS: &[u8] = include_bytes!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../models/segmenter/segmenter.safetensors"
));

/// A short fingerprint of a sidecar and its weights (64-bit FNV-1a over both,
/// as 16 hex digits): what a report prints so that a run can be matched to
/// the model files it flew.
pub fn model_fingerprint(spec_json: &[u8], weights: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in spec_json.iter().chain(weights) {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The fingerprint of the weights compiled into this binary.
pub fn shipped_fingerprint() -> String {
    model_fingerprint(SHIPPED_SPEC.as_bytes(), SHIPPED_WEIGHTS)
}

/// The fingerprint of the model files in `dir` (`None` if either is missing).
pub fn dir_fingerprint(dir: &Path) -> Option<String> {
    let spec = std::fs::read(dir.join(SPEC_FILE)).ok()?;
    let weights = std::fs::read(dir.join(WEIGHTS_FILE)).ok()?;
    Some(model_fingerprint(&spec, &weights))
}

/// The device the segmenter runs on: burn's pure-Rust CPU backend.
pub fn cpu_device() -> Device {
    Device::flex()
}

/// Loads weights into a network built from `spec`, turning every mismatch
/// (shape, missing or extra tensor) into [`PerceptionError::WeightsMismatch`].
pub fn load_weights(
    spec: &ModelSpec,
    weights: Vec<u8>,
    source_name: &str,
    device: &Device,
) -> Result<Unet, PerceptionError> {
    let mut model = Unet::new(spec.shape(), device);
    let mut store = SafetensorsStore::from_bytes(Some(weights))
        .validate(false)
        .allow_partial(true);
    let result = model
        .load_from(&mut store)
        .map_err(|e| PerceptionError::WeightsMismatch {
            source_name: source_name.to_string(),
            message: e.to_string(),
        })?;
    let mut problems: Vec<String> = result.errors.iter().map(|e| e.to_string()).collect();
    problems.extend(
        result
            .missing
            .iter()
            .map(|(path, _)| format!("tensor '{path}' is missing")),
    );
    problems.extend(
        result
            .unused
            .iter()
            .map(|path| format!("tensor '{path}' is not part of the network")),
    );
    if !problems.is_empty() {
        return Err(PerceptionError::WeightsMismatch {
            source_name: source_name.to_string(),
            message: problems.join("; "),
        });
    }
    Ok(model)
}

/// Saves a network and its sidecar into `dir` ([`SPEC_FILE`], [`WEIGHTS_FILE`]),
/// creating the directory. The spec is also stored in the safetensors metadata.
pub fn save_model(model: &Unet, spec: &ModelSpec, dir: &Path) -> Result<(), PerceptionError> {
    std::fs::create_dir_all(dir).map_err(|e| PerceptionError::io(dir, e))?;
    let weights_path = dir.join(WEIGHTS_FILE);
    let json = spec.to_json_pretty();
    let mut store = SafetensorsStore::from_file(&weights_path)
        .overwrite(true)
        .metadata("doorstep_model_spec", json.clone());
    model
        .save_into(&mut store)
        .map_err(|e| PerceptionError::SaveWeights {
            path: weights_path.clone(),
            message: e.to_string(),
        })?;
    let spec_path = dir.join(SPEC_FILE);
    std::fs::write(&spec_path, json + "\n").map_err(|e| PerceptionError::io(spec_path, e))
}

/// The U-Net segmenter.
#[derive(Debug)]
pub struct UnetSegmenter {
    /// The burn network (inference mode): saved, and the reference the engine is tested against.
    model: Unet,
    /// The same network folded for fast inference ([`engine`]); what segments frames.
    engine: engine::EngineUnet,
    spec: ModelSpec,
    device: Device,
    name: String,
}

impl UnetSegmenter {
    /// Loads `dir/segmenter.json` and `dir/segmenter.safetensors`.
    pub fn load(dir: &Path) -> Result<Self, PerceptionError> {
        let spec_path = dir.join(SPEC_FILE);
        let text =
            std::fs::read_to_string(&spec_path).map_err(|e| PerceptionError::io(&spec_path, e))?;
        let spec = ModelSpec::from_json_str(&text, &spec_path.display().to_string())?;
        let weights_path = dir.join(WEIGHTS_FILE);
        let weights =
            std::fs::read(&weights_path).map_err(|e| PerceptionError::io(&weights_path, e))?;
        Self::from_parts(spec, weights, &weights_path.display().to_string())
    }

    /// The weights shipped in `models/segmenter/`, compiled into this binary.
    pub fn load_default() -> Result<Self, PerceptionError> {
        if SHIPPED_WEIGHTS.is_empty() {
            return Err(PerceptionError::NoShippedModel);
        }
        let spec =
            ModelSpec::from_json_str(SHIPPED_SPEC, "shipped models/segmenter/segmenter.json")?;
        Self::from_parts(
            spec,
            SHIPPED_WEIGHTS.to_vec(),
            "shipped models/segmenter/segmenter.safetensors",
        )
    }

    /// A segmenter from a validated spec and safetensors bytes.
    pub fn from_parts(
        spec: ModelSpec,
        weights: Vec<u8>,
        source_name: &str,
    ) -> Result<Self, PerceptionError> {
        spec.validate(source_name)?;
        let device = cpu_device();
        let model = load_weights(&spec, weights, source_name, &device)?;
        Self::from_model(model, spec)
    }

    /// Wraps an in-memory network (e.g. straight out of training; it is switched
    /// to inference mode and moved to the CPU device, and folded for the engine).
    pub fn from_model(model: Unet, spec: ModelSpec) -> Result<Self, PerceptionError> {
        let device = cpu_device();
        let model = model.valid().to_device(&device);
        let engine = model.to_engine()?;
        Ok(Self {
            model,
            engine,
            spec,
            device,
            name: "unet".to_string(),
        })
    }

    /// The same segmenter under another name (what [`Segmenter::name`] and
    /// so every report calls it).
    pub fn named(mut self, name: impl Into<String>) -> Self {
        self.name = name.into();
        self
    }

    /// The network (inference mode, CPU).
    pub fn model(&self) -> &Unet {
        &self.model
    }

    /// Saves the weights and sidecar into `dir` (see [`save_model`]).
    pub fn save(&self, dir: &Path) -> Result<(), PerceptionError> {
        save_model(&self.model, &self.spec, dir)
    }

    /// The sidecar of the loaded weights.
    pub fn spec(&self) -> &ModelSpec {
        &self.spec
    }

    /// Segments an image of any size; the result has the image's size.
    pub fn segment_image(&self, img: &RgbImage) -> Result<LabelMap, PerceptionError> {
        if img.width() == 0 || img.height() == 0 {
            return Err(PerceptionError::BadFrame(format!(
                "the image is {}x{}; a camera frame needs pixels",
                img.width(),
                img.height()
            )));
        }
        let net = self.predict_batch(&[self.planar_input(img)])?;
        let labels = net.into_iter().next().ok_or_else(|| {
            PerceptionError::Network("the network returned no output for one input".to_string())
        })?;
        Ok(resize_labels_nearest(
            &labels,
            img.width() as usize,
            img.height() as usize,
        ))
    }

    /// A frame as the network's planar input: resized to
    /// [`ModelSpec::frame_size`] (a copy when it already has that size, as
    /// the drone's 512 px frame has for a network with `full_res_scale` 2).
    pub fn planar_input(&self, img: &RgbImage) -> Vec<f32> {
        let (w, h) = self.spec.frame_size();
        rgb_to_planar(&resize_rgb(img, w, h))
    }

    /// A dataset sample as the network's planar input: its camera frame
    /// ([`crate::data::Sample::camera_frame`]) resized to [`ModelSpec::frame_size`].
    /// A network with `full_res_scale` 2 needs the full-resolution render;
    /// without it (not in the dataset, or not loaded) this is an error rather
    /// than the stored image blown up.
    pub fn sample_input(&self, sample: &crate::data::Sample) -> Result<Vec<f32>, PerceptionError> {
        if self.spec.full_res_scale > 1 && sample.image_full.is_none() {
            return Err(PerceptionError::BadFrame(format!(
                "this network reads the camera frame at {}x{} and sample {} has only its \
                 {}x{} image; load the dataset's full-resolution renders \
                 (`Dataset::with_full_renders`) or regenerate it with `doorstep dataset aerial`",
                self.spec.frame_size().0,
                self.spec.frame_size().1,
                sample.info.image,
                sample.image.width(),
                sample.image.height()
            )));
        }
        Ok(self.planar_input(sample.camera_frame()))
    }

    /// Segments a dataset sample ([`Self::sample_input`]); the labels come
    /// back at the size of the sample's label map.
    pub fn segment_sample(
        &self,
        sample: &crate::data::Sample,
    ) -> Result<LabelMap, PerceptionError> {
        let labels = self
            .predict_batch(&[self.sample_input(sample)?])?
            .into_iter()
            .next()
            .ok_or_else(|| PerceptionError::Network("no output for one input".to_string()))?;
        Ok(resize_labels_nearest(
            &labels,
            sample.labels.width(),
            sample.labels.height(),
        ))
    }

    /// Segments a dataset sample at its camera frame's size: the logits are
    /// up-sampled bilinearly (half-pixel centres) to the frame before the
    /// class offsets and the arg-max, instead of the labels being repeated,
    /// so an outline falls between the network's pixels where its logits
    /// cross. What `eval segmenter --at-camera-resolution` scores against the
    /// frame's own labels.
    pub fn segment_sample_at_frame(
        &self,
        sample: &crate::data::Sample,
    ) -> Result<LabelMap, PerceptionError> {
        let x = self.sample_input(sample)?;
        let (w, h) = (
            self.spec.input_width as usize,
            self.spec.input_height as usize,
        );
        self.check_inputs(std::slice::from_ref(&x), w, h)?;
        let logits = self.logits(&x, h, w);
        let frame = sample.camera_frame();
        let (fw, fh) = (frame.width() as usize, frame.height() as usize);
        let mut up = engine::upsample_bilinear(&logits, fh, fw);
        if let Some(boost) = self.spec.shadow_roof_boost {
            // The luminance follows the logits' path: per network pixel, then up-sampled.
            let luma = engine::FeatureMap {
                channels: 1,
                height: h,
                width: w,
                data: output_luma(&x, self.spec.full_res_scale, h, w),
            };
            boost_shadowed_roof(
                &mut up.data,
                &engine::upsample_bilinear(&luma, fh, fw).data,
                boost,
            );
        }
        Ok(argmax_labels(
            &up.data,
            up.channels,
            fw,
            fh,
            &self.spec.class_bias,
            &self.spec.blob_min_margin,
        ))
    }

    /// Whether this network reads frames larger than its output
    /// (`full_res_scale` > 1), so datasets must provide full-resolution renders.
    pub fn needs_full_renders(&self) -> bool {
        self.spec.full_res_scale > 1
    }

    /// Segments a photo whose ground sample distance is `gsd_m` (m per pixel):
    /// it is resized so that a network pixel covers the training scale
    /// ([`ModelSpec::reference_gsd_m`]), the fully convolutional network runs at
    /// that size (rounded to a multiple of [`UNET_STRIDE`], at most
    /// [`spec::MAX_INPUT_SIDE`]), and the labels come back at the photo's size.
    pub fn segment_image_at_gsd(
        &self,
        img: &RgbImage,
        gsd_m: f32,
    ) -> Result<LabelMap, PerceptionError> {
        if img.width() == 0 || img.height() == 0 {
            return Err(PerceptionError::BadFrame(
                "the image has no pixels".to_string(),
            ));
        }
        if !(gsd_m.is_finite() && gsd_m > 0.0) {
            return Err(PerceptionError::BadFrame(format!(
                "ground sample distance {gsd_m} m/px must be positive"
            )));
        }
        let k = gsd_m / self.spec.reference_gsd_m;
        let side = |n: u32| {
            let s = (n as f32 * k / UNET_STRIDE as f32).round() as u32 * UNET_STRIDE as u32;
            s.clamp(UNET_STRIDE as u32, spec::MAX_INPUT_SIDE)
        };
        let (w, h) = (side(img.width()), side(img.height()));
        let s = self.spec.full_res_scale as u32;
        let input = resize_rgb(img, s * w, s * h);
        let labels = self
            .predict_sized(&[rgb_to_planar(&input)], w as usize, h as usize)?
            .into_iter()
            .next()
            .ok_or_else(|| PerceptionError::Network("no output for one input".to_string()))?;
        Ok(resize_labels_nearest(
            &labels,
            img.width() as usize,
            img.height() as usize,
        ))
    }

    /// Runs the network on planar inputs already at the network size
    /// (see [`rgb_to_planar`]) and returns one label map per input, at the network size.
    pub fn predict_batch(&self, inputs: &[Vec<f32>]) -> Result<Vec<LabelMap>, PerceptionError> {
        self.predict_sized(
            inputs,
            self.spec.input_width as usize,
            self.spec.input_height as usize,
        )
    }

    /// Runs the network on planar inputs of `s w x s h` pixels (`s` =
    /// [`ModelSpec::full_res_scale`]; `w`, `h` multiples of [`UNET_STRIDE`]):
    /// `w x h` label maps, the arg-max of the logits plus the sidecar's [`ModelSpec::class_bias`].
    pub fn predict_sized(
        &self,
        inputs: &[Vec<f32>],
        w: usize,
        h: usize,
    ) -> Result<Vec<LabelMap>, PerceptionError> {
        self.check_inputs(inputs, w, h)?;
        let bias = &self.spec.class_bias;
        let blobs = &self.spec.blob_min_margin;
        // One image per task on rayon's pool (one thread under `--threads 1`).
        Ok(inputs
            .par_iter()
            .map(|x| {
                let logits = self.boosted_logits(x, h, w);
                argmax_labels(&logits.data, logits.channels, w, h, bias, blobs)
            })
            .collect())
    }

    /// [`Self::logits`] with the sidecar's [`ModelSpec::shadow_roof_boost`]
    /// added (the class offsets are not: the arg-max adds them).
    fn boosted_logits(&self, x: &[f32], h: usize, w: usize) -> engine::FeatureMap {
        let mut logits = self.logits(x, h, w);
        if let Some(boost) = self.spec.shadow_roof_boost {
            let luma = output_luma(x, self.spec.full_res_scale, h, w);
            boost_shadowed_roof(&mut logits.data, &luma, boost);
        }
        logits
    }

    /// The raw logits (no class bias) of `w x h` planar inputs, `[N, C, h, w]`
    /// row-major: what [`crate::calibrate`] fits the class bias on.
    pub fn predict_logits_sized(
        &self,
        inputs: &[Vec<f32>],
        w: usize,
        h: usize,
    ) -> Result<Vec<f32>, PerceptionError> {
        self.check_inputs(inputs, w, h)?;
        let per_image: Vec<Vec<f32>> = inputs
            .par_iter()
            .map(|x| self.logits(x, h, w).data)
            .collect();
        Ok(per_image.concat())
    }

    /// The engine's logits of one checked input, averaged over the sidecar's
    /// [`ModelSpec::test_time_views`]: each view of the frame (the first
    /// `views` of [`d4_view`]'s eight) is run through the network and its
    /// logits are turned back before they are summed.
    fn logits(&self, x: &[f32], h: usize, w: usize) -> engine::FeatureMap {
        let views = self.spec.test_time_views;
        if views <= 1 {
            return self.engine.forward(x, h, w);
        }
        let s = self.spec.full_res_scale;
        let mut sum = vec![0.0f32; 0];
        let mut channels = 0;
        for view in 0..views as u8 {
            let (vx, _, _) = d4_view(x, 3, s * h, s * w, view);
            let (vh, vw) = if view & 4 != 0 { (w, h) } else { (h, w) };
            let y = self.engine.forward(&vx, vh, vw);
            let back = d4_unview(&y.data, y.channels, vh, vw, view);
            if sum.is_empty() {
                channels = y.channels;
                sum = back;
            } else {
                sum.iter_mut().zip(&back).for_each(|(a, b)| *a += b);
            }
        }
        let k = 1.0 / views as f32;
        sum.iter_mut().for_each(|v| *v *= k);
        engine::FeatureMap {
            channels,
            height: h,
            width: w,
            data: sum,
        }
    }

    /// The raw logits computed by burn instead of the engine (slow; the
    /// reference that `the_engine_computes_what_burn_computes` compares with).
    pub fn predict_logits_reference(
        &self,
        inputs: &[Vec<f32>],
        w: usize,
        h: usize,
    ) -> Result<Vec<f32>, PerceptionError> {
        let Some(logits) = self.forward_checked(inputs, w, h)? else {
            return Ok(Vec::new());
        };
        logits
            .into_data()
            .try_into_vec_as::<f32>()
            .map_err(|e| PerceptionError::Network(format!("cannot read the logits: {e:?}")))
    }

    /// Checks the inputs and runs the network (`None` for no inputs).
    fn forward_checked(
        &self,
        inputs: &[Vec<f32>],
        w: usize,
        h: usize,
    ) -> Result<Option<Tensor<4>>, PerceptionError> {
        self.check_inputs(inputs, w, h)?;
        if inputs.is_empty() {
            return Ok(None);
        }
        let flat: Vec<f32> = inputs.iter().flatten().copied().collect();
        let s = self.spec.full_res_scale;
        let x = Tensor::<4>::from_data(
            TensorData::new(flat, [inputs.len(), 3, s * h, s * w]),
            &self.device,
        );
        Ok(Some(self.model.forward(x)))
    }

    /// Sizes must be multiples of [`UNET_STRIDE`] and every input `3 (s w) (s h)` values.
    fn check_inputs(&self, inputs: &[Vec<f32>], w: usize, h: usize) -> Result<(), PerceptionError> {
        if w == 0 || h == 0 || !w.is_multiple_of(UNET_STRIDE) || !h.is_multiple_of(UNET_STRIDE) {
            return Err(PerceptionError::BadFrame(format!(
                "network input {w}x{h} must be a positive multiple of {UNET_STRIDE}"
            )));
        }
        let s = self.spec.full_res_scale;
        let per = 3 * w * h * s * s;
        if let Some(bad) = inputs.iter().find(|x| x.len() != per) {
            return Err(PerceptionError::BadFrame(format!(
                "planar input has {} values, the network with {w}x{h} outputs reads \
                 {}x{} frames, {per} values",
                bad.len(),
                s * w,
                s * h
            )));
        }
        Ok(())
    }

    /// Replaces the sidecar's class bias (validated like a loaded sidecar).
    pub fn set_class_bias(&mut self, bias: Vec<f32>) -> Result<(), PerceptionError> {
        let mut spec = self.spec.clone();
        spec.class_bias = bias;
        spec.validate("class bias")?;
        self.spec = spec;
        Ok(())
    }

    /// Sets the per-class blob margins ([`ModelSpec::blob_min_margin`]; empty
    /// for none), validated like a loaded sidecar.
    pub fn set_blob_min_margin(&mut self, margins: Vec<f32>) -> Result<(), PerceptionError> {
        let mut spec = self.spec.clone();
        spec.blob_min_margin = margins;
        spec.validate("blob margins")?;
        self.spec = spec;
        Ok(())
    }

    /// Sets [`ModelSpec::shadow_roof_boost`] (validated like a loaded sidecar).
    pub fn set_shadow_roof_boost(
        &mut self,
        boost: Option<spec::ShadowRoofBoost>,
    ) -> Result<(), PerceptionError> {
        let mut spec = self.spec.clone();
        spec.shadow_roof_boost = boost;
        spec.validate("shadow roof boost")?;
        self.spec = spec;
        Ok(())
    }

    /// Sets how many views of each frame are averaged at inference
    /// ([`ModelSpec::test_time_views`]: 1, 2, 4 or 8; validated like a loaded
    /// sidecar). The class bias was fitted for some number of views; refit it
    /// (`train calibrate`) after changing this.
    pub fn set_test_time_views(&mut self, views: usize) -> Result<(), PerceptionError> {
        let mut spec = self.spec.clone();
        spec.test_time_views = views;
        spec.validate("test-time views")?;
        self.spec = spec;
        Ok(())
    }

    /// The sidecar, mutable for its free-text fields (provenance).
    pub fn set_provenance(&mut self, provenance: String) {
        self.spec.provenance = provenance;
    }
}

/// Per output pixel of a network reading `3 x (s h) x (s w)` planar input `x`
/// ([`rgb_to_planar`]), the mean Rec. 601 luminance (0 black, 1 white) of the
/// `s x s` input pixels it covers. Empty when `x` is not that size.
pub fn output_luma(x: &[f32], s: usize, h: usize, w: usize) -> Vec<f32> {
    let (sh, sw) = (s * h, s * w);
    let plane = sh * sw;
    if s == 0 || x.len() != 3 * plane {
        return Vec::new();
    }
    let inv = 1.0 / (s * s) as f32;
    let mut out = vec![0.0f32; h * w];
    for (v, row) in out.chunks_exact_mut(w).enumerate() {
        for (u, o) in row.iter_mut().enumerate() {
            let mut sum = 0.0;
            for dv in 0..s {
                let i0 = (v * s + dv) * sw + u * s;
                for i in i0..i0 + s {
                    sum += 0.299 * x[i] + 0.587 * x[plane + i] + 0.114 * x[2 * plane + i];
                }
            }
            *o = sum * inv + crate::image_ops::INPUT_OFFSET;
        }
    }
    out
}

/// Adds `boost.logit` to the roof plane of planar `[classes, n]` logits where
/// the pixel's luminance (`luma`, `n` values) is below `boost.luma_below`.
pub fn boost_shadowed_roof(logits: &mut [f32], luma: &[f32], boost: spec::ShadowRoofBoost) {
    let n = luma.len();
    let roof = doorstep_core::AerialClass::Roof.index() as usize;
    if let Some(plane) = logits.get_mut(roof * n..(roof + 1) * n) {
        for (l, &y) in plane.iter_mut().zip(luma) {
            if y < boost.luma_below {
                *l += boost.logit;
            }
        }
    }
}

/// The class map of `[classes, h, w]` logits: per pixel, the class with the
/// largest logit plus its offset (`bias` empty: no offsets); the first wins a tie.
/// The arg-max of `logits + bias` (planar `[classes, h, w]`), then the weak
/// blobs dropped ([`blobs`]).
fn argmax_labels(
    logits: &[f32],
    classes: usize,
    w: usize,
    h: usize,
    bias: &[f32],
    blob_min_margin: &[f32],
) -> LabelMap {
    let n = w * h;
    let offset = |c: usize| bias.get(c).copied().unwrap_or(0.0);
    let mut best: Vec<f32> = logits[..n].iter().map(|v| v + offset(0)).collect();
    let mut idx = vec![0i64; n];
    for c in 1..classes {
        let b = offset(c);
        for ((v, bv), bi) in logits[c * n..(c + 1) * n]
            .iter()
            .zip(best.iter_mut())
            .zip(idx.iter_mut())
        {
            if v + b > *bv {
                *bv = v + b;
                *bi = c as i64;
            }
        }
    }
    if blob_min_margin.iter().any(|&m| m > 0.0) {
        blobs::drop_weak_blobs(&mut idx, logits, classes, w, h, bias, blob_min_margin);
    }
    labels_from_argmax(w, h, &idx)
}

impl Segmenter for UnetSegmenter {
    fn segment(&mut self, frame: &CameraFrame) -> Result<LabelMap, PerceptionError> {
        self.segment_image(&frame.image)
    }

    /// The frame rescaled to the training scale: its ground sample distance
    /// is `height_m / f_x` (Eq. 7, in the frame's own pixels).
    fn segment_at_height(
        &mut self,
        frame: &CameraFrame,
        height_m: f32,
    ) -> Result<LabelMap, PerceptionError> {
        let fx = frame
            .intrinsics
            .scaled_to(frame.image.width(), frame.image.height())
            .fx;
        self.segment_image_at_gsd(&frame.image, height_m / fx)
    }

    fn name(&self) -> &str {
        &self.name
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn the_luminance_is_the_mean_of_the_input_pixels_a_network_pixel_covers() {
        // A 4 x 2 input at scale 2 makes 2 x 1 network pixels: the left block
        // black, the right block two white and two pure green pixels.
        let white = image::Rgb([255u8, 255, 255]);
        let green = image::Rgb([0u8, 255, 0]);
        let img = RgbImage::from_fn(4, 2, |u, v| match (u >= 2, v) {
            (false, _) => image::Rgb([0, 0, 0]),
            (true, 0) => white,
            (true, _) => green,
        });
        let luma = output_luma(&rgb_to_planar(&img), 2, 1, 2);
        assert_eq!(luma.len(), 2);
        assert!(luma[0].abs() < 1e-6, "{luma:?}");
        assert!((luma[1] - (1.0 + 0.587) / 2.0).abs() < 1e-5, "{luma:?}");
        // A wrongly sized input gives nothing rather than garbage.
        assert!(output_luma(&rgb_to_planar(&img), 2, 2, 2).is_empty());
    }

    #[test]
    fn the_boost_lifts_roof_on_dark_pixels_only() {
        let roof = doorstep_core::AerialClass::Roof.index() as usize;
        let classes = doorstep_core::AerialClass::COUNT;
        let luma = [0.1f32, 0.5, 0.34, 0.36];
        let mut logits = vec![0.0f32; classes * luma.len()];
        let boost = spec::ShadowRoofBoost {
            luma_below: 0.35,
            logit: 1.5,
        };
        boost_shadowed_roof(&mut logits, &luma, boost);
        let plane = &logits[roof * 4..roof * 4 + 4];
        assert_eq!(plane, &[1.5, 0.0, 1.5, 0.0]);
        let others: f32 = logits.iter().sum::<f32>() - plane.iter().sum::<f32>();
        assert_eq!(others, 0.0);
    }
}
