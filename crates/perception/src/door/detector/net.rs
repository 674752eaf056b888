//! The detector's network: a strided 3x3 backbone, one skip from stride 8
//! to stride 16, and a 1x1 head with the class heatmaps, the box size and
//! the centre offset at stride 8.
//!
//! ```text
//! input 3 x H x W
//!   stem   3x3 s2  -> c0 @ 1/2
//!   down2  3x3 s2  -> c1 @ 1/4     block2 3x3 s1
//!   down3  3x3 s2  -> c2 @ 1/8     block3 3x3 s1 ----------------+
//!   down4  3x3 s2  -> c3 @ 1/16    block4, block5 3x3 s1 -> up to 1/8 --cat
//!   fuse   3x3 s1  -> c4 @ 1/8
//!   head   1x1     -> 2 heatmap logits, 2 sizes, 2 offsets @ 1/8
//! ```
//!
//! The layers are the U-Net's ([`ConvBnLayer`], [`Dense1x1`]): the same
//! forward pass with batch statistics and hand-written gradients for
//! training ([`DetectorNet::forward_backward`]), and the same folded
//! convolutions for inference ([`FoldedDetector`]). The 1/16 branch widens
//! the receptive field to about 130 input pixels, more than a door's height
//! at the input size (a photographed door fills the frame), at a sixth of
//! the cost of a 1/8 layer.

use super::loss::{HeadTargets, head_loss_and_grad};
use super::spec::DetectorSpec;
use crate::segment::backprop::{ConvBnLayer, Dense1x1, Param, split_channels, upsample_backward};
use crate::segment::engine::{BatchNormParams, FeatureMap, FoldedConv, upsample_bilinear};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

/// The detector's output stride: input pixels per heatmap cell.
pub const OUTPUT_STRIDE: usize = 8;
/// Heatmap classes: door, garage door.
pub const CLASSES: usize = 2;
/// Output channels of the head: the heatmaps, then `w, h`, then `dx, dy`.
pub const HEAD_CHANNELS: usize = CLASSES + 4;
/// The heatmap's initial bias: `sigmoid(-2.19) = 0.1`, CenterNet's prior,
/// so the focal loss of the many empty cells does not swamp the first steps.
const HEATMAP_PRIOR_BIAS: f32 = -2.19;
/// Names of the 3x3 layers in forward order, as stored in the weights file.
pub const CONV_LAYERS: [&str; 9] = [
    "stem", "down2", "block2", "down3", "block3", "down4", "block4", "block5", "fuse",
];
/// Name of the 1x1 head in the weights file.
pub const HEAD_LAYER: &str = "head";

/// Statistics of one training step.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DetectorStepStats {
    /// The heatmaps' focal loss, per object.
    pub heatmap: f32,
    /// The size L1 loss (weighted), per object.
    pub size: f32,
    /// The offset L1 loss, per object.
    pub offset: f32,
}

impl DetectorStepStats {
    /// The loss minimised: the sum of the three terms.
    pub fn total(&self) -> f32 {
        self.heatmap + self.size + self.offset
    }
}

/// The detector in trainable form.
#[derive(Debug, Clone)]
pub struct DetectorNet {
    /// The 3x3 layers, in [`CONV_LAYERS`]' order.
    pub convs: [ConvBnLayer; 9],
    /// The 1x1 head ([`HEAD_CHANNELS`] outputs, no ReLU).
    pub head: Dense1x1,
}

fn conv(c_in: usize, c_out: usize, stride: usize) -> ConvBnLayer {
    ConvBnLayer {
        c_in,
        c_out,
        stride,
        weight: Param::new(vec![0.0; c_out * c_in * 9]),
        gamma: Param::new(vec![1.0; c_out]),
        beta: Param::new(vec![0.0; c_out]),
        running_mean: vec![0.0; c_out],
        running_var: vec![1.0; c_out],
        epsilon: 1e-5,
        momentum: 0.1,
    }
}

/// `U(-b, b)` with `b = sqrt(6 / fan_in)`: Kaiming-uniform for a ReLU net.
fn kaiming(values: &mut [f32], fan_in: usize, rng: &mut ChaCha8Rng) {
    let bound = (6.0 / fan_in.max(1) as f32).sqrt();
    for v in values {
        *v = rng.random_range(-bound..bound);
    }
}

impl DetectorNet {
    /// A network of the sidecar's widths with zero weights and identity batch norm.
    pub fn zeroed(spec: &DetectorSpec) -> Self {
        let [c0, c1, c2, c3, c4] = spec.channels;
        Self {
            convs: [
                conv(3, c0, 2),
                conv(c0, c1, 2),
                conv(c1, c1, 1),
                conv(c1, c2, 2),
                conv(c2, c2, 1),
                conv(c2, c3, 2),
                conv(c3, c3, 1),
                conv(c3, c3, 1),
                conv(c3 + c2, c4, 1),
            ],
            head: Dense1x1 {
                c_in: c4,
                c_out: HEAD_CHANNELS,
                weight: Param::new(vec![0.0; HEAD_CHANNELS * c4]),
                bias: Param::new(vec![0.0; HEAD_CHANNELS]),
                relu: false,
            },
        }
    }

    /// A fresh network drawn from `seed` alone: Kaiming-uniform 3x3
    /// weights, a small head, and the heatmap bias at CenterNet's prior.
    pub fn seeded(spec: &DetectorSpec, seed: u64) -> Self {
        let mut net = Self::zeroed(spec);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        for l in &mut net.convs {
            kaiming(&mut l.weight.value, l.c_in * 9, &mut rng);
        }
        let c4 = net.head.c_in;
        let bound = 0.1 / (c4 as f32).sqrt();
        for v in &mut net.head.weight.value {
            *v = rng.random_range(-bound..bound);
        }
        for b in &mut net.head.bias.value[..CLASSES] {
            *b = HEATMAP_PRIOR_BIAS;
        }
        net
    }

    /// Every trainable parameter, in a fixed order.
    pub fn params_mut(&mut self) -> Vec<&mut Param> {
        let mut out = Vec::new();
        for l in &mut self.convs {
            out.extend([&mut l.weight, &mut l.gamma, &mut l.beta]);
        }
        out.extend([&mut self.head.weight, &mut self.head.bias]);
        out
    }

    /// One forward and backward pass over a batch of planar `3 x H x W`
    /// inputs (all one size) and their targets at stride 8: the loss, with
    /// every parameter's gradient left in [`Param::grad`] and the running
    /// statistics updated. An empty batch, or inputs and targets that do not
    /// agree, give a NaN loss and change nothing.
    pub fn forward_backward(
        &mut self,
        inputs: Vec<FeatureMap>,
        targets: &[HeadTargets],
    ) -> DetectorStepStats {
        let nan = DetectorStepStats {
            heatmap: f32::NAN,
            size: f32::NAN,
            offset: f32::NAN,
        };
        let Some(first) = inputs.first() else {
            return nan;
        };
        let (h, w) = (first.height, first.width);
        let (hc, wc) = (h.div_ceil(OUTPUT_STRIDE), w.div_ceil(OUTPUT_STRIDE));
        let well_formed = targets.len() == inputs.len()
            && inputs
                .iter()
                .all(|x| x.channels == 3 && x.height == h && x.width == w)
            && targets.iter().all(|t| t.height == hc && t.width == wc);
        if !well_formed {
            return nan;
        }
        let [
            stem,
            down2,
            block2,
            down3,
            block3,
            down4,
            block4,
            block5,
            fuse,
        ] = &mut self.convs;
        let (a1, t1) = stem.forward(&inputs);
        drop(inputs);
        let (a2, t2) = down2.forward(&a1);
        drop(a1);
        let (a3, t3) = block2.forward(&a2);
        drop(a2);
        let (a4, t4) = down3.forward(&a3);
        drop(a3);
        let (a5, t5) = block3.forward(&a4);
        drop(a4);
        let (a6, t6) = down4.forward(&a5);
        let (a7a, t7a) = block4.forward(&a6);
        drop(a6);
        let (a7, t7) = block5.forward(&a7a);
        drop(a7a);
        let (h8, w8) = (a5[0].height, a5[0].width);
        let (h16, w16) = (a7[0].height, a7[0].width);
        let c3 = a7[0].channels;
        let cat: Vec<FeatureMap> = a7
            .par_iter()
            .zip(&a5)
            .map(|(deep, skip)| upsample_bilinear(deep, h8, w8).cat(skip))
            .collect();
        drop((a5, a7));
        let (f, tf) = fuse.forward(&cat);
        drop(cat);
        let (out, to) = self.head.forward(f);
        let (stats, dout) = head_loss_and_grad(&out, targets);
        drop(out);
        let df = self.head.backward(to, dout);
        let dcat = fuse.backward(tf, df, true);
        let (dup, mut da5): (Vec<FeatureMap>, Vec<FeatureMap>) =
            dcat.into_iter().map(|d| split_channels(d, c3)).unzip();
        let da7: Vec<FeatureMap> = dup
            .par_iter()
            .map(|d| upsample_backward(d, h16, w16))
            .collect();
        let da7a = block5.backward(t7, da7, true);
        let da6 = block4.backward(t7a, da7a, true);
        let from_deep = down4.backward(t6, da6, true);
        for (a, b) in da5.iter_mut().zip(&from_deep) {
            for (u, &v) in a.data.iter_mut().zip(&b.data) {
                *u += v;
            }
        }
        let da4 = block3.backward(t5, da5, true);
        let da3 = down3.backward(t4, da4, true);
        let da2 = block2.backward(t3, da3, true);
        let da1 = down2.backward(t2, da2, true);
        stem.backward(t1, da1, false);
        stats
    }
}

/// The detector for inference: each batch norm folded into its convolution.
#[derive(Debug, Clone)]
pub struct FoldedDetector {
    convs: [FoldedConv; 9],
    head: FoldedConv,
}

impl FoldedDetector {
    /// `net` with the running statistics folded in.
    pub fn from_net(net: &DetectorNet) -> Self {
        let fold = |l: &ConvBnLayer| {
            let bn = BatchNormParams {
                gamma: l.gamma.value.clone(),
                beta: l.beta.value.clone(),
                running_mean: l.running_mean.clone(),
                running_var: l.running_var.clone(),
                epsilon: l.epsilon,
            };
            FoldedConv::with_batch_norm(l.c_in, l.c_out, 3, l.stride, l.weight.value.clone(), &bn)
        };
        let d = &net.head;
        Self {
            convs: net.convs.each_ref().map(fold),
            head: FoldedConv {
                c_in: d.c_in,
                c_out: d.c_out,
                kernel: 1,
                stride: 1,
                weight: d.weight.value.clone(),
                bias: d.bias.value.clone(),
                relu: false,
            },
        }
    }

    /// The head's raw outputs ([`HEAD_CHANNELS`] planes at stride 8) for a
    /// planar `3 x h x w` input.
    pub fn forward(&self, input: FeatureMap) -> FeatureMap {
        let mut cols = Vec::new();
        let [
            stem,
            down2,
            block2,
            down3,
            block3,
            down4,
            block4,
            block5,
            fuse,
        ] = &self.convs;
        let x = stem.forward(&input, &mut cols);
        let x = down2.forward(&x, &mut cols);
        let x = block2.forward(&x, &mut cols);
        let x = down3.forward(&x, &mut cols);
        let skip = block3.forward(&x, &mut cols);
        let x = down4.forward(&skip, &mut cols);
        let x = block4.forward(&x, &mut cols);
        let deep = block5.forward(&x, &mut cols);
        let cat = upsample_bilinear(&deep, skip.height, skip.width).cat(&skip);
        let x = fuse.forward(&cat, &mut cols);
        self.head.forward(&x, &mut cols)
    }
}
