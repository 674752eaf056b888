//! Training the U-Net by hand: the forward pass with batch statistics, its
//! gradients written out layer by layer, and Adam.
//!
//! Why not burn's autodiff: a burn training step spends most of its time
//! outside the matrix products (a naive transposed convolution for the input
//! gradients, the bilinear backward, tensor copies and allocation), several
//! times slower than this pass on the project's CPU (docs/segmenter.md,
//! "Training"). Here every 3x3 convolution is an im2col and three matrix
//! products (forward, weight gradient, input gradient) or a direct kernel
//! ([`super::direct`]), as in [`super::engine`]; the crops of a batch run in
//! parallel and meet only at the batch-norm statistics, summed in a fixed
//! order so that a run does not depend on the thread count.
//!
//! [`TrainNet`] is also the network's stored form: [`super::weights`] reads
//! and writes it, [`super::engine::EngineUnet::from_net`] folds it for
//! inference. With the `train` feature the test
//! `hand_gradients_equal_burns_autodiff` holds the loss, every gradient and
//! the running statistics to burn's autodiff.
//!
//! Layout: one [`FeatureMap`] per crop, planar `f32`.

use super::engine::{FeatureMap, bilinear_taps, upsample_bilinear};
use rayon::prelude::*;

mod adam;
mod layers;
mod loss;

pub use layers::{ConvBnLayer, Dense1x1};

pub use adam::Adam;
use loss::loss_and_grad;
pub use loss::{LossConfig, StepStats};

/// A trainable tensor: its values, the last gradient and Adam's two moments.
#[derive(Debug, Clone)]
pub struct Param {
    /// Values, row-major (`[out, in, kh, kw]` for a convolution's weight).
    pub value: Vec<f32>,
    /// Gradient of the last [`TrainNet::step`] (overwritten each step).
    pub grad: Vec<f32>,
    m: Vec<f32>,
    v: Vec<f32>,
}

impl Param {
    /// A parameter with these values and zero gradient and moments.
    pub fn new(value: Vec<f32>) -> Self {
        let n = value.len();
        Self {
            value,
            grad: vec![0.0; n],
            m: vec![0.0; n],
            v: vec![0.0; n],
        }
    }
}

/// 2x2 max pooling, keeping for each output the index of its winner in the input plane.
fn maxpool_forward(xs: &[FeatureMap]) -> (Vec<FeatureMap>, Vec<Vec<u32>>) {
    xs.par_iter()
        .map(|x| {
            let (ho, wo) = (x.height / 2, x.width / 2);
            let mut data = Vec::with_capacity(x.channels * ho * wo);
            let mut arg = Vec::with_capacity(x.channels * ho * wo);
            for c in 0..x.channels {
                let p = &x.data[c * x.plane()..(c + 1) * x.plane()];
                for oy in 0..ho {
                    for ox in 0..wo {
                        let i0 = 2 * oy * x.width + 2 * ox;
                        let mut best = i0;
                        for i in [i0 + 1, i0 + x.width, i0 + x.width + 1] {
                            if p[i] > p[best] {
                                best = i;
                            }
                        }
                        data.push(p[best]);
                        arg.push(best as u32);
                    }
                }
            }
            let fm = FeatureMap {
                channels: x.channels,
                height: ho,
                width: wo,
                data,
            };
            (fm, arg)
        })
        .unzip()
}

/// Routes each output gradient to its winner; `h x w` is the input's size.
fn maxpool_backward(
    dys: Vec<FeatureMap>,
    args: &[Vec<u32>],
    h: usize,
    w: usize,
) -> Vec<FeatureMap> {
    dys.into_par_iter()
        .zip(args.par_iter())
        .map(|(dy, arg)| {
            let plane_out = dy.plane();
            let mut data = vec![0.0f32; dy.channels * h * w];
            for c in 0..dy.channels {
                let dst = &mut data[c * h * w..(c + 1) * h * w];
                for (g, &a) in dy.data[c * plane_out..(c + 1) * plane_out]
                    .iter()
                    .zip(&arg[c * plane_out..(c + 1) * plane_out])
                {
                    dst[a as usize] += g;
                }
            }
            FeatureMap {
                channels: dy.channels,
                height: h,
                width: w,
                data,
            }
        })
        .collect()
}

/// The transpose of [`upsample_bilinear`]: spreads each output gradient back
/// onto the (up to four) inputs it was blended from; `h x w` is the input's size.
pub(crate) fn upsample_backward(dy: &FeatureMap, h: usize, w: usize) -> FeatureMap {
    let ys = bilinear_taps(h, dy.height);
    let xs = bilinear_taps(w, dy.width);
    let (oh, ow) = (dy.height, dy.width);
    let mut data = vec![0.0f32; dy.channels * h * w];
    let mut rows = vec![0.0f32; h * ow];
    for c in 0..dy.channels {
        rows.fill(0.0);
        let g = &dy.data[c * oh * ow..(c + 1) * oh * ow];
        for (src, &(y0, y1, wy)) in g.chunks_exact(ow).zip(&ys) {
            for (x, &v) in src.iter().enumerate() {
                rows[y0 * ow + x] += v * (1.0 - wy);
                rows[y1 * ow + x] += v * wy;
            }
        }
        let dst = &mut data[c * h * w..(c + 1) * h * w];
        for (r, d) in rows.chunks_exact(ow).zip(dst.chunks_exact_mut(w)) {
            for (&v, &(x0, x1, wx)) in r.iter().zip(&xs) {
                d[x0] += v * (1.0 - wx);
                d[x1] += v * wx;
            }
        }
    }
    FeatureMap {
        channels: dy.channels,
        height: h,
        width: w,
        data,
    }
}

/// Splits a channel-concatenated gradient into its first `first` channels and the rest.
pub(crate) fn split_channels(d: FeatureMap, first: usize) -> (FeatureMap, FeatureMap) {
    let plane = d.plane();
    let mut a = d.data;
    let b = a.split_off(first * plane);
    (
        FeatureMap {
            channels: first,
            height: d.height,
            width: d.width,
            data: a,
        },
        FeatureMap {
            channels: d.channels - first,
            height: d.height,
            width: d.width,
            data: b,
        },
    )
}

fn add_into(a: &mut [FeatureMap], b: &[FeatureMap]) {
    for (x, y) in a.iter_mut().zip(b) {
        for (u, &v) in x.data.iter_mut().zip(&y.data) {
            *u += v;
        }
    }
}

fn up_all(xs: &[FeatureMap], h: usize, w: usize) -> Vec<FeatureMap> {
    xs.par_iter().map(|x| upsample_bilinear(x, h, w)).collect()
}

fn up_back_all(dys: &[FeatureMap], h: usize, w: usize) -> Vec<FeatureMap> {
    dys.par_iter().map(|d| upsample_backward(d, h, w)).collect()
}

fn cat_all(a: Vec<FeatureMap>, b: &[FeatureMap]) -> Vec<FeatureMap> {
    a.into_iter().zip(b).map(|(x, y)| x.cat(y)).collect()
}

/// The U-Net ([`super::shape`]) in trainable form: its parameters and
/// running statistics, layer by layer ([`super::shape`]).
#[derive(Debug, Clone)]
pub struct TrainNet {
    /// Full-resolution branch, if any.
    pub full: Option<ConvBnLayer>,
    /// stem, enc1, enc2a, enc2b, enc3a, enc3b, bott_a, bott_b, dec3, dec2, dec1.
    pub body: [ConvBnLayer; 11],
    /// 1x1 head: hidden (ReLU) and output (logits).
    pub head: [Dense1x1; 2],
}

impl TrainNet {
    /// Input pixels per output pixel along each axis: the full-resolution
    /// branch's stride (1 without one).
    pub fn input_scale(&self) -> usize {
        self.full.as_ref().map_or(1, |f| f.stride)
    }

    /// One forward and backward pass over a batch of planar `3 x sh x sw`
    /// crops (`s` = [`Self::input_scale`]; h, w multiples of 16) with their
    /// `h x w` labels: returns the loss and accuracy
    /// and leaves every parameter's gradient in [`Param::grad`]. Running
    /// statistics are updated as by a training forward pass. Crops of other
    /// sizes, another channel count or a label count that does not match give
    /// a NaN loss and change nothing; an empty batch gives a zero loss.
    pub fn forward_backward(
        &mut self,
        crops: Vec<FeatureMap>,
        labels: &[&[u8]],
        loss: &LossConfig,
    ) -> StepStats {
        let Some(first) = crops.first() else {
            return StepStats {
                loss: 0.0,
                correct: 0,
                pixels: 0,
            };
        };
        let scale = self.input_scale();
        let (hs, ws) = (first.height, first.width);
        let (h, w) = (hs / scale, ws / scale);
        // The caller's contract; broken, nothing is computed (NaN loss, which
        // the training loop reports as an error) rather than a panic.
        let well_formed = labels.len() == crops.len()
            && hs == scale * h
            && ws == scale * w
            && h % 16 == 0
            && w % 16 == 0
            && h > 0
            && w > 0
            && crops.iter().zip(labels).all(|(c, l)| {
                c.channels == 3
                    && c.height == hs
                    && c.width == ws
                    && l.len() == h * w
                    && c.data.len() == 3 * hs * ws
            });
        if !well_formed {
            return StepStats {
                loss: f32::NAN,
                correct: 0,
                pixels: 0,
            };
        }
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
        ] = &mut self.body;
        let full = self.full.as_mut().map(|l| l.forward(&crops));
        // With scale 2 the trunk reads the crops halved, as at inference.
        let crops = if scale == 2 {
            crops
                .par_iter()
                .map(|c| FeatureMap {
                    channels: 3,
                    height: h,
                    width: w,
                    data: crate::image_ops::shrink2x_planar(&c.data, 3, h, w),
                })
                .collect()
        } else {
            crops
        };
        let (st, t_stem) = stem.forward(&crops);
        drop(crops);
        let (s1, t_e1) = enc1.forward(&st);
        drop(st);
        let (p1, a1) = maxpool_forward(&s1);
        let (x, t_e2a) = enc2a.forward(&p1);
        drop(p1);
        let (s2, t_e2b) = enc2b.forward(&x);
        let (p2, a2) = maxpool_forward(&s2);
        let (x, t_e3a) = enc3a.forward(&p2);
        drop(p2);
        let (s3, t_e3b) = enc3b.forward(&x);
        let (p3, a3) = maxpool_forward(&s3);
        let (x, t_ba) = bott_a.forward(&p3);
        drop(p3);
        let (b, t_bb) = bott_b.forward(&x);
        let (d3, t_d3) = dec3.forward(&cat_all(up_all(&b, s3[0].height, s3[0].width), &s3));
        let (d2, t_d2) = dec2.forward(&cat_all(up_all(&d3, s2[0].height, s2[0].width), &s2));
        let (d1, t_d1) = dec1.forward(&cat_all(up_all(&d2, s1[0].height, s1[0].width), &s1));
        let dims = |v: &[FeatureMap]| (v[0].height, v[0].width);
        let (s1d, s2d, s3d, bd, d1d, d2d, d3d) = (
            dims(&s1),
            dims(&s2),
            dims(&s3),
            dims(&b),
            dims(&d1),
            dims(&d2),
            dims(&d3),
        );
        drop((s1, s2, s3, b, d2, d3));
        let [hidden, out] = &mut self.head;
        // The head, forward: hidden 1x1, then the output 1x1.
        let d1c = d1[0].channels;
        let (hy, t_h) = match &full {
            Some((fy, _)) => {
                let top = cat_all(up_all(&d1, h, w), fy);
                drop(d1);
                hidden.forward(top)
            }
            None => hidden.forward(d1),
        };
        let (lo, t_o) = out.forward(hy);
        let at_full = full.is_some();
        let logits = if at_full { lo } else { up_all(&lo, h, w) };
        let (stats, dlogits) = loss_and_grad(&logits, labels, loss);
        let dlo = if at_full {
            dlogits
        } else {
            up_back_all(&dlogits, d1d.0, d1d.1)
        };
        drop(logits);
        // ... and backward.
        let dhy = out.backward(t_o, dlo);
        let dtop = hidden.backward(t_h, dhy);
        let (dd1, dfull) = match full {
            Some((_, t_full)) => {
                let (dup, dfull): (Vec<FeatureMap>, Vec<FeatureMap>) =
                    dtop.into_iter().map(|d| split_channels(d, d1c)).unzip();
                (up_back_all(&dup, d1d.0, d1d.1), Some((t_full, dfull)))
            }
            None => (dtop, None),
        };
        let split_all = |v: Vec<FeatureMap>, first: usize| -> (Vec<FeatureMap>, Vec<FeatureMap>) {
            v.into_iter().map(|d| split_channels(d, first)).unzip()
        };
        // Each decoder's input is [up-sampled deeper map, skip]: split the gradient so.
        let (du, mut ds1) = split_all(dec1.backward(t_d1, dd1, true), dec2.c_out);
        let dd2 = up_back_all(&du, d2d.0, d2d.1);
        let (du, mut ds2) = split_all(dec2.backward(t_d2, dd2, true), dec3.c_out);
        let dd3 = up_back_all(&du, d3d.0, d3d.1);
        let (du, mut ds3) = split_all(dec3.backward(t_d3, dd3, true), bott_b.c_out);
        let db = up_back_all(&du, bd.0, bd.1);
        let dx = bott_a.backward(t_ba, bott_b.backward(t_bb, db, true), true);
        add_into(&mut ds3, &maxpool_backward(dx, &a3, s3d.0, s3d.1));
        let dx = enc3a.backward(t_e3a, enc3b.backward(t_e3b, ds3, true), true);
        add_into(&mut ds2, &maxpool_backward(dx, &a2, s2d.0, s2d.1));
        let dx = enc2a.backward(t_e2a, enc2b.backward(t_e2b, ds2, true), true);
        add_into(&mut ds1, &maxpool_backward(dx, &a1, s1d.0, s1d.1));
        stem.backward(t_stem, enc1.backward(t_e1, ds1, true), false);
        if let (Some(layer), Some((tape, d))) = (self.full.as_mut(), dfull) {
            layer.backward(tape, d, false);
        }
        stats
    }

    /// Every trainable parameter, in a fixed order.
    pub fn params_mut(&mut self) -> Vec<&mut Param> {
        let mut out = Vec::new();
        for l in self.full.iter_mut().chain(self.body.iter_mut()) {
            out.extend([&mut l.weight, &mut l.gamma, &mut l.beta]);
        }
        for d in &mut self.head {
            out.extend([&mut d.weight, &mut d.bias]);
        }
        out
    }
}

#[cfg(test)]
pub(super) mod tests {
    use super::super::engine::im2col3x3;
    use super::layers::col2im3x3;
    use super::*;

    pub(super) fn ramp(channels: usize, h: usize, w: usize, seed: usize) -> FeatureMap {
        FeatureMap {
            channels,
            height: h,
            width: w,
            data: (0..channels * h * w)
                .map(|i| (((i + seed) * 7919) % 23) as f32 / 11.0 - 1.0)
                .collect(),
        }
    }

    fn dot(a: &[f32], b: &[f32]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| (*x as f64) * (*y as f64))
            .sum()
    }

    #[test]
    fn col2im_is_the_transpose_of_im2col() {
        // <im2col(x), c> == <x, col2im(c)> for any x and c: the adjoint identity.
        for stride in [1, 2] {
            let x = ramp(2, 7, 6, 1);
            let (ho, wo) = ((7 + 2 - 3) / stride + 1, (6 + 2 - 3) / stride + 1);
            let mut cols = Vec::new();
            im2col3x3(&x, stride, 0..ho, wo, &mut cols);
            let c = ramp(1, 1, cols.len(), 5).data;
            let back = col2im3x3(&c, 2, 7, 6, stride, ho, wo);
            assert!((dot(&cols, &c) - dot(&x.data, &back.data)).abs() < 1e-3);
        }
    }

    #[test]
    fn upsample_backward_is_the_transpose_of_upsample() {
        let x = ramp(3, 4, 5, 2);
        let y = upsample_bilinear(&x, 8, 10);
        let g = ramp(3, 8, 10, 9);
        let back = upsample_backward(&g, 4, 5);
        assert!((dot(&y.data, &g.data) - dot(&x.data, &back.data)).abs() < 1e-3);
    }

    #[test]
    fn max_pooling_sends_the_gradient_to_the_winner() {
        let x = FeatureMap {
            channels: 1,
            height: 2,
            width: 4,
            data: vec![1.0, 5.0, -1.0, -2.0, 3.0, 2.0, -3.0, -0.5],
        };
        let (y, arg) = maxpool_forward(std::slice::from_ref(&x));
        assert_eq!(y[0].data, vec![5.0, -0.5]);
        let g = FeatureMap {
            channels: 1,
            height: 1,
            width: 2,
            data: vec![2.0, 3.0],
        };
        let d = maxpool_backward(vec![g], &arg, 2, 4);
        assert_eq!(d[0].data, vec![0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 3.0]);
    }

    #[test]
    fn a_malformed_batch_is_refused_not_a_panic() {
        let conv = ConvBnLayer {
            c_in: 3,
            c_out: 1,
            stride: 1,
            weight: Param::new(vec![0.0; 27]),
            gamma: Param::new(vec![1.0]),
            beta: Param::new(vec![0.0]),
            running_mean: vec![0.0],
            running_var: vec![1.0],
            epsilon: 1e-5,
            momentum: 0.1,
        };
        let dense = Dense1x1 {
            c_in: 1,
            c_out: 1,
            weight: Param::new(vec![1.0]),
            bias: Param::new(vec![0.0]),
            relu: false,
        };
        let mut net = TrainNet {
            full: None,
            body: std::array::from_fn(|_| conv.clone()),
            head: [dense.clone(), dense],
        };
        let cfg = LossConfig {
            class_weights: vec![1.0],
            dice_weight: 0.0,
        };
        assert_eq!(net.forward_backward(Vec::new(), &[], &cfg).pixels, 0);
        let crop = ramp(3, 16, 16, 0);
        let short = vec![0u8; 100]; // 16 x 16 needs 256 labels
        let stats = net.forward_backward(vec![crop.clone()], &[&short], &cfg);
        assert!(stats.loss.is_nan() && stats.pixels == 0);
        let odd = ramp(3, 12, 16, 0); // not a multiple of 16
        let labels = vec![0u8; 12 * 16];
        assert!(
            net.forward_backward(vec![odd], &[&labels], &cfg)
                .loss
                .is_nan()
        );
        assert!(net.forward_backward(vec![crop], &[], &cfg).loss.is_nan());
    }
}
