//! The U-Net (Ronneberger et al., 2015; the paper's Sec. IV-A network) sized for a CPU.
//!
//! The paper fine-tunes a VGG-16 U-Net; a drone's companion computer (and this
//! 2-core machine) cannot afford that, so this one is small and front-loads its
//! down-sampling:
//!
//! ```text
//! full  : conv3x3 3->f             @ H      (a cheap full-resolution skip for crisp edges)
//! stem  : conv3x3/2 3->c, conv c->c @ H/2
//! enc2  : pool, conv c->2c, 2c->2c  @ H/4
//! enc3  : pool, conv 2c->4c, 4c->4c @ H/8
//! bott  : pool, conv 4c->8c, 8c->8c @ H/16
//! dec3  : up, cat enc3, conv ->4c   @ H/8
//! dec2  : up, cat enc2, conv ->2c   @ H/4
//! dec1  : up, cat stem, conv ->c    @ H/2
//! head  : up, cat full, 1x1 ->c, 1x1 ->classes @ H
//! ```
//!
//! Every 3x3 convolution is followed by batch norm and ReLU. Up-sampling is
//! bilinear. The input height and width must be multiples of [`UNET_STRIDE`].

use super::engine::{BatchNormParams, EngineUnet, FoldedConv};
use crate::PerceptionError;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::pool::{MaxPool2d, MaxPool2dConfig};
use burn::nn::{BatchNorm, BatchNormConfig, PaddingConfig2d};
use burn::prelude::*;
use burn::tensor::activation::relu;
use burn::tensor::module::interpolate;
use burn::tensor::ops::{InterpolateMode, InterpolateOptions};

/// Total down-sampling factor: the input size must be a multiple of it.
pub const UNET_STRIDE: usize = 16;

/// Channel widths of a [`Unet`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct UnetShape {
    /// Input channels (3 for RGB).
    pub in_channels: usize,
    /// Channels of the first encoder stage, `c` (later stages double it).
    pub base_channels: usize,
    /// Channels of the full-resolution skip branch, `f` (0: none; the logits are
    /// then computed at half resolution and up-sampled bilinearly).
    pub full_res_channels: usize,
    /// Output classes.
    pub classes: usize,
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

fn upsample_to(x: Tensor<4>, height: usize, width: usize) -> Tensor<4> {
    let mut options = InterpolateOptions::new(InterpolateMode::Bilinear);
    options.align_corners = false;
    options.output_size = Some([height, width]);
    interpolate(x, options)
}

impl Unet {
    /// A freshly initialised network (weights from the device's RNG; seed it with
    /// `device.seed(..)` first for reproducible training).
    pub fn new(shape: UnetShape, device: &Device) -> Self {
        let c = shape.base_channels;
        let f = shape.full_res_channels;
        Self {
            full: (f > 0).then(|| ConvBnRelu::new(shape.in_channels, f, 1, device)),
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

    /// Per-pixel class logits for a batch `[N, 3, H, W]` (H, W multiples of [`UNET_STRIDE`]).
    pub fn forward(&self, x: Tensor<4>) -> Tensor<4> {
        let [_, _, h, w] = x.dims();
        let full = self.full.as_ref().map(|b| b.forward(x.clone()));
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
        match full {
            // Full-resolution skip: fuse at H, classify at H.
            Some(full) => {
                let top = Tensor::cat(vec![upsample_to(d1, h, w), full], 1);
                self.head_out.forward(relu(self.head_hidden.forward(top)))
            }
            // No skip: classify at H/2 and up-sample the logits.
            None => upsample_to(
                self.head_out.forward(relu(self.head_hidden.forward(d1))),
                h,
                w,
            ),
        }
    }
}
