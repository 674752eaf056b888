//! The layers with their hand-written gradients: the 3x3 convolution with
//! batch norm and ReLU ([`ConvBnLayer`]), the 1x1 output layer ([`Dense1x1`]),
//! and the matrix products and col2im they are built on.

use super::super::direct::{self, Padded};
use super::super::engine::{FeatureMap, im2col3x3};
use super::Param;
use ndarray::linalg::general_mat_mul;
use ndarray::{ArrayView2, ArrayViewMut2};
use rayon::prelude::*;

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
pub(super) fn col2im3x3(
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
