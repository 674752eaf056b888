//! The U-Net in burn (behind the `train` feature): the initialisation the
//! shipped weights were trained from, and the reference the engine and the
//! hand-written gradients are tested against.
//!
//! The binary flies [`super::engine`], trains with [`super::backprop`] and
//! stores weights with [`super::weights`]; none of them needs burn. burn
//! stays for two things only: [`Unet::seeded`] draws the recipe's initial
//! weights exactly as the shipped run drew them (no other code reproduces
//! burn's generator), and its forward pass and autodiff check that the
//! engine and the hand gradients compute what burn computes (tests here and
//! in `tests/model_files.rs`, run with `--features train`).

use super::backprop::{ConvBnLayer, Dense1x1, Param as TrainParam, TrainNet};
use super::engine::{BatchNormParams, EngineUnet, FoldedConv};
use super::shape::UnetShape;
use super::spec::ModelSpec;
use crate::PerceptionError;
use burn::module::{Param, RunningState};
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::pool::{MaxPool2d, MaxPool2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::activation::relu;
use burn::tensor::module::interpolate;
use burn::tensor::ops::{InterpolateMode, InterpolateOptions};
use std::sync::Mutex;

/// Held while the backend's random generator is seeded and a network drawn
/// from it ([`Unet::seeded`]). burn's CPU backend keeps that generator in one
/// static for the whole process, so two threads that each seed it and then
/// initialise a network can draw from each other's stream: two trainings in
/// one process (the tests) would not be functions of their own seeds.
static INIT_LOCK: Mutex<()> = Mutex::new(());

/// The device burn runs on here: its pure-Rust CPU backend.
pub fn cpu_device() -> Device {
    Device::flex()
}

/// Loads weights into a burn network built from `spec` with burn's own
/// store (the loader the binary used before [`super::weights::load_net`]),
/// turning every mismatch into [`PerceptionError::WeightsMismatch`]. Kept
/// as the reference that the `safetensors` loader is tested against.
pub fn load_with_burn(
    spec: &ModelSpec,
    weights: Vec<u8>,
    source_name: &str,
    device: &Device,
) -> Result<Unet, PerceptionError> {
    use burn::store::{ModuleSnapshot, SafetensorsStore};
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

/// The logits `[N, classes, h, w]` of burn's forward pass of `net` (in
/// inference mode) on planar inputs of `3 x sh x sw` values: the reference
/// the engine is held to.
pub fn reference_logits(
    net: &TrainNet,
    inputs: &[Vec<f32>],
    w: usize,
    h: usize,
) -> Result<Vec<f32>, PerceptionError> {
    if inputs.is_empty() {
        return Ok(Vec::new());
    }
    let device = cpu_device();
    let model = Unet::new(net.shape(), &device).with_trained(net, &device);
    let s = net.input_scale();
    let flat: Vec<f32> = inputs.iter().flatten().copied().collect();
    let x = Tensor::<4>::from_data(
        TensorData::new(flat, [inputs.len(), 3, s * h, s * w]),
        &device,
    );
    model
        .forward(x)
        .into_data()
        .try_into_vec_as::<f32>()
        .map_err(|e| PerceptionError::Network(format!("cannot read the logits: {e:?}")))
}

/// 3x3 convolution (no bias), batch norm, ReLU.
#[derive(Module, Debug)]
pub struct ConvBnRelu {
    conv: Conv2d,
    bn: BatchNorm,
}

impl ConvBnRelu {
    fn new(c_in: usize, c_out: usize, stride: usize, device: &Device) -> Self {
        Self {
            conv: Conv2dConfig::new([c_in, c_out], [3, 3])
                .with_stride([stride, stride])
                .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                .with_bias(false)
                .init(device),
            bn: BatchNormConfig::new(c_out).init(device),
        }
    }

    fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        relu(self.bn.forward(self.conv.forward(x)))
    }

    /// This layer with its batch norm folded in (inference statistics).
    fn fold(&self) -> Result<FoldedConv, PerceptionError> {
        let [c_out, c_in, k, _] = self.conv.weight.dims();
        let bn = BatchNormParams {
            gamma: values(self.bn.gamma.val())?,
            beta: values(self.bn.beta.val())?,
            running_mean: values(self.bn.running_mean.value())?,
            running_var: values(self.bn.running_var.value())?,
            epsilon: self.bn.epsilon as f32,
        };
        Ok(FoldedConv::with_batch_norm(
            c_in,
            c_out,
            k,
            self.conv.stride[0],
            values(self.conv.weight.val())?,
            &bn,
        ))
    }
}

impl ConvBnRelu {
    /// This layer in trainable form (weights and batch-norm state copied out).
    fn to_trainable(&self) -> Result<ConvBnLayer, PerceptionError> {
        let [c_out, c_in, _, _] = self.conv.weight.dims();
        Ok(ConvBnLayer {
            c_in,
            c_out,
            stride: self.conv.stride[0],
            weight: TrainParam::new(values(self.conv.weight.val())?),
            gamma: TrainParam::new(values(self.bn.gamma.val())?),
            beta: TrainParam::new(values(self.bn.beta.val())?),
            running_mean: values(self.bn.running_mean.value())?,
            running_var: values(self.bn.running_var.value())?,
            epsilon: self.bn.epsilon as f32,
            momentum: self.bn.momentum as f32,
        })
    }

    /// This layer with the trained values of `l`.
    fn with_trained(mut self, l: &ConvBnLayer, device: &Device) -> Self {
        self.conv.weight =
            Param::from_tensor(tensor4(&l.weight.value, self.conv.weight.dims(), device));
        self.bn.gamma = Param::from_tensor(tensor1(&l.gamma.value, device));
        self.bn.beta = Param::from_tensor(tensor1(&l.beta.value, device));
        self.bn.running_mean = RunningState::new(tensor1(&l.running_mean, device));
        self.bn.running_var = RunningState::new(tensor1(&l.running_var, device));
        self
    }
}

fn tensor1(v: &[f32], device: &Device) -> Tensor<1> {
    Tensor::from_data(TensorData::new(v.to_vec(), [v.len()]), device)
}

fn tensor4(v: &[f32], dims: [usize; 4], device: &Device) -> Tensor<4> {
    Tensor::from_data(TensorData::new(v.to_vec(), dims), device)
}

fn dense_to_trainable(conv: &Conv2d, relu: bool) -> Result<Dense1x1, PerceptionError> {
    let f = fold_1x1(conv, relu)?;
    Ok(Dense1x1 {
        c_in: f.c_in,
        c_out: f.c_out,
        weight: TrainParam::new(f.weight),
        bias: TrainParam::new(f.bias),
        relu,
    })
}

fn dense_with_trained(mut conv: Conv2d, d: &Dense1x1, device: &Device) -> Conv2d {
    conv.weight = Param::from_tensor(tensor4(&d.weight.value, conv.weight.dims(), device));
    conv.bias = Some(Param::from_tensor(tensor1(&d.bias.value, device)));
    conv
}

/// A tensor's values, row-major.
fn values<const D: usize>(t: Tensor<D>) -> Result<Vec<f32>, PerceptionError> {
    t.into_data()
        .try_to_vec::<f32>()
        .map_err(|e| PerceptionError::Network(format!("cannot read a weight tensor: {e:?}")))
}

/// A 1x1 convolution with bias (no batch norm) as an engine layer.
fn fold_1x1(conv: &Conv2d, relu: bool) -> Result<FoldedConv, PerceptionError> {
    let [c_out, c_in, _, _] = conv.weight.dims();
    let bias = match &conv.bias {
        Some(b) => values(b.val())?,
        None => vec![0.0; c_out],
    };
    Ok(FoldedConv {
        c_in,
        c_out,
        kernel: 1,
        stride: 1,
        weight: values(conv.weight.val())?,
        bias,
        relu,
    })
}

/// The segmentation network: `[N, 3, H, W]` normalised RGB in, `[N, classes, H, W]` logits out.
#[derive(Module, Debug)]
pub struct Unet {
    full: Option<ConvBnRelu>,
    stem: ConvBnRelu,
    enc1: ConvBnRelu,
    enc2a: ConvBnRelu,
    enc2b: ConvBnRelu,
    enc3a: ConvBnRelu,
    enc3b: ConvBnRelu,
    bott_a: ConvBnRelu,
    bott_b: ConvBnRelu,
    dec3: ConvBnRelu,
    dec2: ConvBnRelu,
    dec1: ConvBnRelu,
    head_hidden: Conv2d,
    head_out: Conv2d,
    pool: MaxPool2d,
}

fn conv1x1(c_in: usize, c_out: usize, device: &Device) -> Conv2d {
    Conv2dConfig::new([c_in, c_out], [1, 1]).init(device)
}

/// [`crate::image_ops::shrink2x_planar`] on every image of a batch (a new
/// tensor, off any autodiff tape).
fn shrink2x_tensor(x: Tensor<4>) -> Tensor<4> {
    let [n, c, h2, w2] = x.dims();
    let (h, w) = (h2 / 2, w2 / 2);
    let device = x.device();
    let flat: Vec<f32> = x.into_data().try_into_vec_as::<f32>().unwrap_or_default();
    let small: Vec<f32> = flat
        .chunks_exact(c * h2 * w2)
        .flat_map(|img| crate::image_ops::shrink2x_planar(img, c, h, w))
        .collect();
    Tensor::from_data(TensorData::new(small, [n, c, h, w]), &device)
}

fn upsample_to(x: Tensor<4>, height: usize, width: usize) -> Tensor<4> {
    let mut options = InterpolateOptions::new(InterpolateMode::Bilinear);
    options.align_corners = false;
    options.output_size = Some([height, width]);
    interpolate(x, options)
}

impl Unet {
    /// A freshly initialised network drawn from `seed` alone: the backend's
    /// generator is seeded and the network drawn under one process-wide lock,
    /// so a network initialised at the same time on another thread cannot
    /// take numbers from this one's stream. Single-threaded it is exactly
    /// `device.seed(seed)` followed by [`Unet::new`].
    pub fn seeded(shape: UnetShape, device: &Device, seed: u64) -> Self {
        // A poisoned lock only means another initialisation panicked; the
        // generator is reseeded here anyway.
        let _guard = INIT_LOCK.lock().unwrap_or_else(|p| p.into_inner());
        device.seed(seed);
        Self::draw(shape, device).drawn()
    }

    /// A freshly initialised network (weights from the device's RNG, which
    /// the whole process shares: use [`Unet::seeded`] for reproducible
    /// training). It draws under the same lock, so that a network drawn here
    /// (as when weights are loaded into a fresh one) never takes numbers from
    /// the middle of a seeded initialisation on another thread.
    pub fn new(shape: UnetShape, device: &Device) -> Self {
        let _guard = INIT_LOCK.lock().unwrap_or_else(|p| p.into_inner());
        Self::draw(shape, device).drawn()
    }

    /// burn initialises a parameter lazily, when it is first read, so the
    /// random numbers are drawn then, not when the network is built. This
    /// reads every parameter now (callers hold [`INIT_LOCK`]), first in
    /// [`Unet::to_trainable`]'s order, the order the recipe's weights were
    /// drawn in (so a seed gives the recipe's weights), then any left.
    fn drawn(self) -> Self {
        struct ReadAll;
        impl burn::module::ModuleVisitor for ReadAll {
            fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
                let _ = param.val();
            }
        }
        // An error here is the caller's to see when it converts the network
        // itself; the reads have happened either way.
        let _ = self.to_trainable();
        self.visit(&mut ReadAll);
        self
    }

    /// The initialisation itself; callers hold [`INIT_LOCK`].
    fn draw(shape: UnetShape, device: &Device) -> Self {
        let c = shape.base_channels;
        let f = shape.full_res_channels;
        Self {
            full: (f > 0).then(|| {
                ConvBnRelu::new(shape.in_channels, f, shape.full_res_scale.max(1), device)
            }),
            stem: ConvBnRelu::new(shape.in_channels, c, 2, device),
            enc1: ConvBnRelu::new(c, c, 1, device),
            enc2a: ConvBnRelu::new(c, 2 * c, 1, device),
            enc2b: ConvBnRelu::new(2 * c, 2 * c, 1, device),
            enc3a: ConvBnRelu::new(2 * c, 4 * c, 1, device),
            enc3b: ConvBnRelu::new(4 * c, 4 * c, 1, device),
            bott_a: ConvBnRelu::new(4 * c, 8 * c, 1, device),
            bott_b: ConvBnRelu::new(8 * c, 8 * c, 1, device),
            dec3: ConvBnRelu::new(8 * c + 4 * c, 4 * c, 1, device),
            dec2: ConvBnRelu::new(4 * c + 2 * c, 2 * c, 1, device),
            dec1: ConvBnRelu::new(2 * c + c, c, 1, device),
            head_hidden: conv1x1(c + f, c, device),
            head_out: conv1x1(c, shape.classes, device),
            pool: MaxPool2dConfig::new([2, 2]).init(),
        }
    }

    /// The same network for [`super::engine`]: batch norm folded, weights copied
    /// out of burn (call on an inference-mode network, `model.valid()`).
    pub fn to_engine(&self) -> Result<EngineUnet, PerceptionError> {
        Ok(EngineUnet {
            full: self.full.as_ref().map(ConvBnRelu::fold).transpose()?,
            body: [
                self.stem.fold()?,
                self.enc1.fold()?,
                self.enc2a.fold()?,
                self.enc2b.fold()?,
                self.enc3a.fold()?,
                self.enc3b.fold()?,
                self.bott_a.fold()?,
                self.bott_b.fold()?,
                self.dec3.fold()?,
                self.dec2.fold()?,
                self.dec1.fold()?,
            ],
            head: [
                fold_1x1(&self.head_hidden, true)?,
                fold_1x1(&self.head_out, false)?,
            ],
        })
    }

    /// The network in trainable form for [`super::backprop`] (call on a
    /// freshly initialised or loaded network).
    pub fn to_trainable(&self) -> Result<TrainNet, PerceptionError> {
        Ok(TrainNet {
            full: self
                .full
                .as_ref()
                .map(ConvBnRelu::to_trainable)
                .transpose()?,
            body: [
                self.stem.to_trainable()?,
                self.enc1.to_trainable()?,
                self.enc2a.to_trainable()?,
                self.enc2b.to_trainable()?,
                self.enc3a.to_trainable()?,
                self.enc3b.to_trainable()?,
                self.bott_a.to_trainable()?,
                self.bott_b.to_trainable()?,
                self.dec3.to_trainable()?,
                self.dec2.to_trainable()?,
                self.dec1.to_trainable()?,
            ],
            head: [
                dense_to_trainable(&self.head_hidden, true)?,
                dense_to_trainable(&self.head_out, false)?,
            ],
        })
    }

    /// This network with the values trained in `net` (same shape: `net` came
    /// from [`Self::to_trainable`] of a network of this shape).
    pub fn with_trained(self, net: &TrainNet, device: &Device) -> Self {
        let [
            stem,
            enc1,
            enc2a,
            enc2b,
            enc3a,
            enc3b,
            bott_a,
            bott_b,
            dec3,
            dec2,
            dec1,
        ] = &net.body;
        let [hidden, out] = &net.head;
        Self {
            full: match (self.full, &net.full) {
                (Some(f), Some(t)) => Some(f.with_trained(t, device)),
                (f, _) => f,
            },
            stem: self.stem.with_trained(stem, device),
            enc1: self.enc1.with_trained(enc1, device),
            enc2a: self.enc2a.with_trained(enc2a, device),
            enc2b: self.enc2b.with_trained(enc2b, device),
            enc3a: self.enc3a.with_trained(enc3a, device),
            enc3b: self.enc3b.with_trained(enc3b, device),
            bott_a: self.bott_a.with_trained(bott_a, device),
            bott_b: self.bott_b.with_trained(bott_b, device),
            dec3: self.dec3.with_trained(dec3, device),
            dec2: self.dec2.with_trained(dec2, device),
            dec1: self.dec1.with_trained(dec1, device),
            head_hidden: dense_with_trained(self.head_hidden, hidden, device),
            head_out: dense_with_trained(self.head_out, out, device),
            pool: self.pool,
        }
    }

    /// Input pixels per output pixel along each axis (the full-resolution
    /// branch's stride; 1 without one).
    pub fn input_scale(&self) -> usize {
        self.full.as_ref().map_or(1, |f| f.conv.stride[0])
    }

    /// Per-pixel class logits `[N, classes, H, W]` for a batch of inputs
    /// `[N, 3, sH, sW]`, `s` = [`Self::input_scale`] (H, W multiples of [`UNET_STRIDE`]).
    /// With `s` 2 the trunk's half-size input is computed off the tape (by
    /// [`crate::image_ops::shrink2x_planar`]): no gradient flows to the input.
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let full = self.full.as_ref().map(|b| b.forward(x.clone()));
        let x = if self.input_scale() == 2 {
            shrink2x_tensor(x)
        } else {
            x
        };
        let [_, _, h, w] = x.dims();
        let s1 = self.enc1.forward(self.stem.forward(x));
        let s2 = self
            .enc2b
            .forward(self.enc2a.forward(self.pool.forward(s1.clone())));
        let s3 = self
            .enc3b
            .forward(self.enc3a.forward(self.pool.forward(s2.clone())));
        let b = self
            .bott_b
            .forward(self.bott_a.forward(self.pool.forward(s3.clone())));
        let up = |t: Tensor<4>, like: &Tensor<4>| {
            let [_, _, th, tw] = like.dims();
            upsample_to(t, th, tw)
        };
        let d3 = self.dec3.forward(Tensor::cat(vec![up(b, &s3), s3], 1));
        let d2 = self.dec2.forward(Tensor::cat(vec![up(d3, &s2), s2], 1));
        let d1 = self.dec1.forward(Tensor::cat(vec![up(d2, &s1), s1], 1));
        let head = |x: Tensor<4>| {
            let hidden = relu(self.head_hidden.forward(x));
            self.head_out.forward(hidden)
        };
        match full {
            // Full-resolution skip: fuse at H, classify at H.
            Some(full) => head(Tensor::cat(vec![upsample_to(d1, h, w), full], 1)),
            // No skip: classify at H/2 and up-sample the logits.
            None => upsample_to(head(d1), h, w),
        }
    }
}

#[cfg(test)]
mod tests;
