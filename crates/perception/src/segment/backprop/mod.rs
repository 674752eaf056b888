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

use super::direct::{self, Padded};
use super::engine::{FeatureMap, bilinear_taps, im2col3x3, upsample_bilinear};
use ndarray::linalg::general_mat_mul;
use ndarray::{ArrayView2, ArrayViewMut2};
use rayon::prelude::*;

mod adam;
mod loss;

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

/// `c = a . b` (`alpha = 1`, `beta = 0` or 1) on row-major slices: `a` is
/// `[m, k]` (or its transpose when `ta`), `b` is `[k, n]` (or its transpose
/// when `tb`), `c` is `[m, n]`. The shapes come from the layer sizes, so a
/// mismatch is a bug: it is caught in debug builds and skipped otherwise.
#[allow(clippy::too_many_arguments)]
fn matmul(
    a: &[f32],
    ta: bool,
    b: &[f32],
    tb: bool,
    c: &mut [f32],
    m: usize,
    k: usize,
    n: usize,
    beta: f32,
) {
    let a = if ta {
        ArrayView2::from_shape((k, m), a).map(|v| v.reversed_axes())
    } else {
        ArrayView2::from_shape((m, k), a)
    };
    let b = if tb {
        ArrayView2::from_shape((n, k), b).map(|v| v.reversed_axes())
    } else {
        ArrayView2::from_shape((k, n), b)
    };
    let c = ArrayViewMut2::from_shape((m, n), c);
    debug_assert!(a.is_ok() && b.is_ok() && c.is_ok(), "matmul shapes");
    if let (Ok(a), Ok(b), Ok(mut c)) = (a, b, c) {
        general_mat_mul(1.0, &a, &b, beta, &mut c);
    }
}

/// Adds the im2col matrix's gradient back onto the input it was gathered
/// from: the transpose of [`im2col3x3`] for all output rows.
fn col2im3x3(
    cols: &[f32],
    channels: usize,
    h: usize,
    w: usize,
    stride: usize,
    ho: usize,
    wo: usize,
) -> FeatureMap {
    let n = ho * wo;
    let mut data = vec![0.0f32; channels * h * w];
    for ci in 0..channels {
        let dst = &mut data[ci * h * w..(ci + 1) * h * w];
        for ky in 0..3isize {
            for kx in 0..3isize {
                let row = ci * 9 + (ky as usize) * 3 + kx as usize;
                let src = &cols[row * n..(row + 1) * n];
                for oy in 0..ho {
                    let iy = (oy * stride) as isize + ky - 1;
                    if iy < 0 || iy >= h as isize {
                        continue;
                    }
                    let dst_row = &mut dst[(iy as usize) * w..(iy as usize + 1) * w];
                    let src_row = &src[oy * wo..(oy + 1) * wo];
                    for (ox, &g) in src_row.iter().enumerate() {
                        let ix = (ox * stride) as isize + kx - 1;
                        if ix >= 0 && ix < w as isize {
                            dst_row[ix as usize] += g;
                        }
                    }
                }
            }
        }
    }
    FeatureMap {
        channels,
        height: h,
        width: w,
        data,
    }
}

/// A 3x3 convolution (no bias, padding 1), batch norm and ReLU.
#[derive(Debug, Clone)]
pub struct ConvBnLayer {
    /// Input channels.
    pub c_in: usize,
    /// Output channels.
    pub c_out: usize,
    /// Stride (1 or 2).
    pub stride: usize,
    /// `[c_out, c_in, 3, 3]`.
    pub weight: Param,
    /// Batch-norm scale, one per output channel.
    pub gamma: Param,
    /// Batch-norm shift.
    pub beta: Param,
    /// Running mean (updated by each training forward pass).
    pub running_mean: Vec<f32>,
    /// Running (biased) variance.
    pub running_var: Vec<f32>,
    /// Added to the variance.
    pub epsilon: f32,
    /// Weight of the newest batch in the running statistics.
    pub momentum: f32,
}

/// What a [`ConvBnLayer`]'s backward pass needs from its forward pass.
pub(crate) struct ConvBnTape {
    in_shape: (usize, usize),
    out_shape: (usize, usize),
    /// Per crop, what the weight gradient reads the input from.
    inputs: Vec<Gathered>,
    /// Per crop: the normalised pre-activation `[c_out, ho * wo]`.
    xhat: Vec<Vec<f32>>,
    /// `1 / sqrt(var + eps)` per channel.
    inv_std: Vec<f32>,
}

/// A crop's input as a convolution's backward pass reads it.
enum Gathered {
    /// The im2col matrix `[c_in * 9, ho * wo]` (strided layers and shapes
    /// the direct kernels do not take).
    Cols(Vec<f32>),
    /// The input padded by one pixel ([`direct`]'s layers).
    Padded(Padded),
}

impl ConvBnLayer {
    /// Whether this layer runs on the direct kernels ([`direct`]) for an
    /// input `w` pixels wide.
    fn direct(&self, w: usize) -> bool {
        self.stride == 1 && direct::handles(self.c_out, w)
    }

    fn out_side(&self, n: usize) -> usize {
        (n + 2 - 3) / self.stride + 1
    }

    /// Forward with the batch's statistics; updates the running statistics.
    pub(crate) fn forward(&mut self, xs: &[FeatureMap]) -> (Vec<FeatureMap>, ConvBnTape) {
        let (h, w) = (xs[0].height, xs[0].width);
        let (ho, wo) = (self.out_side(h), self.out_side(w));
        let (n, k, c_out) = (ho * wo, self.c_in * 9, self.c_out);
        let weight = &self.weight.value;
        let stride = self.stride;
        let use_direct = self.direct(w);
        let (inputs, z): (Vec<Gathered>, Vec<Vec<f32>>) = xs
            .par_iter()
            .map(|x| {
                if use_direct {
                    let xp = Padded::new(&x.data, x.channels, h, w);
                    let z = direct::conv3x3(&xp, weight, c_out);
                    return (Gathered::Padded(xp), z);
                }
                let mut cols = Vec::new();
                im2col3x3(x, stride, 0..ho, wo, &mut cols);
                let mut z = vec![0.0f32; c_out * n];
                matmul(weight, false, &cols, false, &mut z, c_out, k, n, 0.0);
                (Gathered::Cols(cols), z)
            })
            .unzip();
        // Batch statistics per channel, over crops and pixels (two passes, in
        // f64), the channels in parallel: each channel's sums keep their
        // order, so the result does not depend on the thread count.
        let count = (xs.len() * n) as f64;
        let (mean, var): (Vec<f32>, Vec<f32>) = (0..c_out)
            .into_par_iter()
            .map(|c| {
                let s: f64 = z
                    .iter()
                    .map(|zb| {
                        zb[c * n..(c + 1) * n]
                            .iter()
                            .map(|&v| v as f64)
                            .sum::<f64>()
                    })
                    .sum();
                let mu = s / count;
                let ss: f64 = z
                    .iter()
                    .map(|zb| {
                        zb[c * n..(c + 1) * n]
                            .iter()
                            .map(|&v| (v as f64 - mu).powi(2))
                            .sum::<f64>()
                    })
                    .sum();
                (mu as f32, (ss / count) as f32)
            })
            .unzip();
        let inv_std: Vec<f32> = var
            .iter()
            .map(|&v| 1.0 / (v + self.epsilon).sqrt())
            .collect();
        let m = self.momentum;
        for c in 0..c_out {
            self.running_mean[c] = (1.0 - m) * self.running_mean[c] + m * mean[c];
            self.running_var[c] = (1.0 - m) * self.running_var[c] + m * var[c];
        }
        let (gamma, beta) = (&self.gamma.value, &self.beta.value);
        let (xhat, ys): (Vec<Vec<f32>>, Vec<FeatureMap>) = z
            .into_par_iter()
            .map(|mut zb| {
                let mut y = vec![0.0f32; c_out * n];
                for c in 0..c_out {
                    let (mu, is, g, b) = (mean[c], inv_std[c], gamma[c], beta[c]);
                    for (xh, yv) in zb[c * n..(c + 1) * n]
                        .iter_mut()
                        .zip(&mut y[c * n..(c + 1) * n])
                    {
                        *xh = (*xh - mu) * is;
                        *yv = (g * *xh + b).max(0.0);
                    }
                }
                let fm = FeatureMap {
                    channels: c_out,
                    height: ho,
                    width: wo,
                    data: y,
                };
                (zb, fm)
            })
            .unzip();
        let tape = ConvBnTape {
            in_shape: (h, w),
            out_shape: (ho, wo),
            inputs,
            xhat,
            inv_std,
        };
        (ys, tape)
    }

    /// Gradients of the parameters (stored in them) and, when `need_input`,
    /// of the input.
    pub(crate) fn backward(
        &mut self,
        tape: ConvBnTape,
        dys: Vec<FeatureMap>,
        need_input: bool,
    ) -> Vec<FeatureMap> {
        let (ho, wo) = tape.out_shape;
        let (h, w) = tape.in_shape;
        let (n, k, c_out, c_in) = (ho * wo, self.c_in * 9, self.c_out, self.c_in);
        let (gamma, beta) = (&self.gamma.value, &self.beta.value);
        // Through the ReLU: dpre = dy where gamma xhat + beta > 0.
        let dpre: Vec<Vec<f32>> = dys
            .into_par_iter()
            .zip(tape.xhat.par_iter())
            .map(|(dy, xh)| {
                let mut d = dy.data;
                for c in 0..c_out {
                    let (g, b) = (gamma[c], beta[c]);
                    for (dv, &x) in d[c * n..(c + 1) * n]
                        .iter_mut()
                        .zip(&xh[c * n..(c + 1) * n])
                    {
                        if g * x + b <= 0.0 {
                            *dv = 0.0;
                        }
                    }
                }
                d
            })
            .collect();
        // Per channel over crops then pixels, the channels in parallel (the
        // order of each channel's sum is the serial loop's).
        let (dbeta, dgamma): (Vec<f64>, Vec<f64>) = (0..c_out)
            .into_par_iter()
            .map(|c| {
                let (mut b, mut g) = (0.0f64, 0.0f64);
                for (d, xh) in dpre.iter().zip(&tape.xhat) {
                    for (&dv, &x) in d[c * n..(c + 1) * n].iter().zip(&xh[c * n..(c + 1) * n]) {
                        b += dv as f64;
                        g += (dv * x) as f64;
                    }
                }
                (b, g)
            })
            .unzip();
        let count = (dpre.len() * n) as f32;
        let weight = &self.weight.value;
        let inv_std = &tape.inv_std;
        let (db, dg): (Vec<f32>, Vec<f32>) = (
            dbeta.iter().map(|&v| v as f32).collect(),
            dgamma.iter().map(|&v| v as f32).collect(),
        );
        // Through the normalisation (batch statistics):
        // dz = gamma / sigma * (dpre - mean(dpre) - xhat * mean(dpre * xhat)).
        let (dws, dxs): (Vec<Vec<f32>>, Vec<Option<FeatureMap>>) = dpre
            .into_par_iter()
            .zip(tape.xhat.into_par_iter())
            .zip(tape.inputs.into_par_iter())
            .map(|((mut d, xh), input)| {
                for c in 0..c_out {
                    let s = gamma[c] * inv_std[c];
                    let (mb, mg) = (db[c] / count, dg[c] / count);
                    for (dv, &x) in d[c * n..(c + 1) * n]
                        .iter_mut()
                        .zip(&xh[c * n..(c + 1) * n])
                    {
                        *dv = s * (*dv - mb - x * mg);
                    }
                }
                match input {
                    Gathered::Padded(xp) => {
                        let dw = direct::conv3x3_weight_grad(&xp, &d, c_out);
                        let dx = need_input.then(|| {
                            if direct::handles(c_in, w) {
                                let dp = Padded::new(&d, c_out, ho, wo);
                                FeatureMap {
                                    channels: c_in,
                                    height: h,
                                    width: w,
                                    data: direct::conv3x3_input_grad(&dp, weight, c_in),
                                }
                            } else {
                                let mut dcols = vec![0.0f32; k * n];
                                matmul(weight, true, &d, false, &mut dcols, k, c_out, n, 0.0);
                                col2im3x3(&dcols, c_in, h, w, self.stride, ho, wo)
                            }
                        });
                        (dw, dx)
                    }
                    Gathered::Cols(cols) => {
                        let mut dw = vec![0.0f32; c_out * k];
                        matmul(&d, false, &cols, true, &mut dw, c_out, n, k, 0.0);
                        let dx = need_input.then(|| {
                            let mut dcols = cols; // reuse the buffer
                            matmul(weight, true, &d, false, &mut dcols, k, c_out, n, 0.0);
                            col2im3x3(&dcols, c_in, h, w, self.stride, ho, wo)
                        });
                        (dw, dx)
                    }
                }
            })
            .unzip();
        sum_into(&mut self.weight.grad, &dws);
        self.gamma.grad.copy_from_slice(&dg);
        self.beta.grad.copy_from_slice(&db);
        dxs.into_iter().flatten().collect()
    }
}

/// `out = sum of parts` (element-wise).
fn sum_into(out: &mut [f32], parts: &[Vec<f32>]) {
    out.fill(0.0);
    for p in parts {
        for (o, &v) in out.iter_mut().zip(p) {
            *o += v;
        }
    }
}

/// A 1x1 convolution with bias, optionally followed by a ReLU.
#[derive(Debug, Clone)]
pub struct Dense1x1 {
    /// Input channels.
    pub c_in: usize,
    /// Output channels.
    pub c_out: usize,
    /// `[c_out, c_in, 1, 1]`.
    pub weight: Param,
    /// One per output channel.
    pub bias: Param,
    /// Whether a ReLU follows.
    pub relu: bool,
}

pub(crate) struct DenseTape {
    inputs: Vec<FeatureMap>,
    outputs_positive: Vec<Vec<bool>>,
}

impl Dense1x1 {
    pub(crate) fn forward(&self, xs: Vec<FeatureMap>) -> (Vec<FeatureMap>, DenseTape) {
        let (c_in, c_out) = (self.c_in, self.c_out);
        let ys: Vec<FeatureMap> = xs
            .par_iter()
            .map(|x| {
                let n = x.plane();
                let mut y = vec![0.0f32; c_out * n];
                for (plane, &b) in y.chunks_exact_mut(n).zip(&self.bias.value) {
                    plane.fill(b);
                }
                matmul(
                    &self.weight.value,
                    false,
                    &x.data,
                    false,
                    &mut y,
                    c_out,
                    c_in,
                    n,
                    1.0,
                );
                if self.relu {
                    for v in &mut y {
                        *v = v.max(0.0);
                    }
                }
                FeatureMap {
                    channels: c_out,
                    height: x.height,
                    width: x.width,
                    data: y,
                }
            })
            .collect();
        let outputs_positive = if self.relu {
            ys.iter()
                .map(|y| y.data.iter().map(|&v| v > 0.0).collect())
                .collect()
        } else {
            Vec::new()
        };
        (
            ys,
            DenseTape {
                inputs: xs,
                outputs_positive,
            },
        )
    }

    pub(crate) fn backward(&mut self, tape: DenseTape, dys: Vec<FeatureMap>) -> Vec<FeatureMap> {
        let (c_in, c_out) = (self.c_in, self.c_out);
        let relu = self.relu;
        let weight = &self.weight.value;
        let results: Vec<(Vec<f32>, Vec<f32>, FeatureMap)> = dys
            .into_par_iter()
            .zip(tape.inputs.into_par_iter())
            .enumerate()
            .map(|(i, (dy, x))| {
                let n = x.plane();
                let mut d = dy.data;
                if relu {
                    for (dv, &pos) in d.iter_mut().zip(&tape.outputs_positive[i]) {
                        if !pos {
                            *dv = 0.0;
                        }
                    }
                }
                let db: Vec<f32> = d.chunks_exact(n).map(|p| p.iter().sum()).collect();
                let mut dw = vec![0.0f32; c_out * c_in];
                matmul(&d, false, &x.data, true, &mut dw, c_out, n, c_in, 0.0);
                let mut dx = x.data; // reuse the buffer
                matmul(weight, true, &d, false, &mut dx, c_in, c_out, n, 0.0);
                (
                    dw,
                    db,
                    FeatureMap {
                        channels: c_in,
                        height: x.height,
                        width: x.width,
                        data: dx,
                    },
                )
            })
            .collect();
        let dws: Vec<Vec<f32>> = results.iter().map(|r| r.0.clone()).collect();
        let dbs: Vec<Vec<f32>> = results.iter().map(|r| r.1.clone()).collect();
        sum_into(&mut self.weight.grad, &dws);
        sum_into(&mut self.bias.grad, &dbs);
        results.into_iter().map(|r| r.2).collect()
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
