//! The U-Net's forward pass for inference: batch norm folded into the
//! convolutions, each 3x3 convolution an im2col followed by one matrix
//! product (`matrixmultiply`, through ndarray's safe interface) or a direct
//! kernel ([`super::direct`]), on one thread.
//!
//! Why not burn's forward pass: its `flex` backend spends most of a frame
//! outside the matrix products (the general bilinear interpolation and max
//! pooling; docs/segmenter.md, "The network"), and the issue aims at 100 ms
//! per frame on one core. This engine computes the same function as burn's
//! network in inference mode from the same weights; with the `train`
//! feature the test `the_engine_computes_what_burn_computes` holds it to
//! burn's logits. Training runs in [`super::backprop`], the same layers with
//! batch statistics and their gradients.
//!
//! Layout: one image at a time, planar (channel-major) `f32`, row-major rows.

use super::backprop::{ConvBnLayer, Dense1x1, TrainNet};
use ndarray::ArrayView2;
use ndarray::ArrayViewMut2;
use ndarray::linalg::general_mat_mul;
use ndarray::{Axis, Slice};

/// A feature map: `channels` planes of `height x width` values.
#[derive(Debug, Clone, PartialEq)]
pub struct FeatureMap {
    /// Number of planes.
    pub channels: usize,
    /// Rows per plane.
    pub height: usize,
    /// Columns per plane.
    pub width: usize,
    /// `channels * height * width` values, plane after plane.
    pub data: Vec<f32>,
}

impl FeatureMap {
    pub(crate) fn plane(&self) -> usize {
        self.height * self.width
    }

    /// Channel-wise concatenation (`self` first), as the U-Net's skip connections.
    pub(crate) fn cat(mut self, other: &FeatureMap) -> FeatureMap {
        debug_assert_eq!((self.height, self.width), (other.height, other.width));
        self.data.extend_from_slice(&other.data);
        self.channels += other.channels;
        self
    }
}

/// A convolution with its batch norm folded in: `y = W x + b`, then ReLU when `relu`.
#[derive(Debug, Clone)]
pub struct FoldedConv {
    /// Input channels.
    pub c_in: usize,
    /// Output channels.
    pub c_out: usize,
    /// Kernel side: 1 or 3 (a 3x3 kernel is zero-padded by one pixel).
    pub kernel: usize,
    /// Stride (1 or 2).
    pub stride: usize,
    /// `[c_out, c_in * kernel * kernel]`, row-major (burn's `[out, in, kh, kw]` flattened).
    pub weight: Vec<f32>,
    /// One per output channel.
    pub bias: Vec<f32>,
    /// Whether a ReLU follows.
    pub relu: bool,
}

impl FoldedConv {
    /// Folds `gamma (W x - mean) / sqrt(var + eps) + beta` into one weight and bias.
    pub fn with_batch_norm(
        c_in: usize,
        c_out: usize,
        kernel: usize,
        stride: usize,
        weight: Vec<f32>,
        bn: &BatchNormParams,
    ) -> Self {
        let k = c_in * kernel * kernel;
        let mut w = weight;
        let mut bias = vec![0.0; c_out];
        for o in 0..c_out {
            let scale = bn.gamma[o] / (bn.running_var[o] + bn.epsilon).sqrt();
            for v in &mut w[o * k..(o + 1) * k] {
                *v *= scale;
            }
            bias[o] = bn.beta[o] - bn.running_mean[o] * scale;
        }
        Self {
            c_in,
            c_out,
            kernel,
            stride,
            weight: w,
            bias,
            relu: true,
        }
    }

    /// Output side for an input side `n` (padding 1 for 3x3, none for 1x1).
    fn out_side(&self, n: usize) -> usize {
        let pad = self.kernel / 2;
        (n + 2 * pad - self.kernel) / self.stride + 1
    }

    /// Applies the convolution; `cols` is scratch space for the im2col matrix.
    pub(crate) fn forward(&self, x: &FeatureMap, cols: &mut Vec<f32>) -> FeatureMap {
        self.forward_blocked(x, cols, MAX_IM2COL_VALUES)
    }

    /// [`Self::forward`] with the im2col matrix built for as many output rows
    /// at a time as fit in `max_cols` values (at least one row), so a large
    /// photo (up to 2048 px a side) does not need gigabytes of scratch.
    fn forward_blocked(&self, x: &FeatureMap, cols: &mut Vec<f32>, max_cols: usize) -> FeatureMap {
        let (ho, wo) = (self.out_side(x.height), self.out_side(x.width));
        let n = ho * wo;
        if self.kernel == 3 && self.stride == 1 && super::direct::handles(self.c_out, x.width) {
            // The direct kernels (`super::direct`): no im2col matrix.
            let xp = super::direct::Padded::new(&x.data, x.channels, x.height, x.width);
            let mut out = super::direct::conv3x3(&xp, &self.weight, self.c_out);
            for (plane, &b) in out.chunks_exact_mut(n).zip(&self.bias) {
                for v in plane {
                    *v += b;
                    if self.relu {
                        *v = v.max(0.0);
                    }
                }
            }
            return FeatureMap {
                channels: self.c_out,
                height: ho,
                width: wo,
                data: out,
            };
        }
        let k = self.c_in * self.kernel * self.kernel;
        // Each plane starts at its bias (the product below adds to it).
        let mut out: Vec<f32> = Vec::with_capacity(self.c_out * n);
        for &bias in &self.bias {
            out.extend(std::iter::repeat_n(bias, n));
        }
        // The shapes agree by construction (`k` and `n` are how the slices
        // were sized), so the views cannot fail; stay total anyway.
        if let (Ok(a), Ok(mut c)) = (
            ArrayView2::from_shape((self.c_out, k), &self.weight),
            ArrayViewMut2::from_shape((self.c_out, n), &mut out),
        ) {
            if self.kernel == 1 && self.stride == 1 {
                if let Ok(b) = ArrayView2::from_shape((k, n), &x.data[..]) {
                    general_mat_mul(1.0, &a, &b, 1.0, &mut c);
                }
            } else {
                let rows_per_block = (max_cols / (k * wo).max(1)).max(1);
                let mut oy0 = 0;
                while oy0 < ho {
                    let oy1 = (oy0 + rows_per_block).min(ho);
                    im2col3x3(x, self.stride, oy0..oy1, wo, cols);
                    let m = (oy1 - oy0) * wo;
                    if let Ok(b) = ArrayView2::from_shape((k, m), &cols[..]) {
                        let mut block = c.slice_axis_mut(Axis(1), Slice::from(oy0 * wo..oy1 * wo));
                        general_mat_mul(1.0, &a, &b, 1.0, &mut block);
                    }
                    oy0 = oy1;
                }
            }
        }
        if self.relu {
            for v in &mut out {
                *v = v.max(0.0);
            }
        }
        FeatureMap {
            channels: self.c_out,
            height: ho,
            width: wo,
            data: out,
        }
    }
}

/// Largest im2col matrix built at once (values; 16 MB): a 256x256 frame's
/// layers fit whole, larger photos are done in bands of output rows. Not
/// bands the size of the L2 cache: a deep layer's band would then be one
/// output row, its weights packed again for every band, and whole frames
/// run slower that way (docs/segmenter.md, "The engine's im2col bands").
const MAX_IM2COL_VALUES: usize = 4 << 20;

/// Batch-norm parameters of one layer (inference: running statistics).
#[derive(Debug, Clone)]
pub struct BatchNormParams {
    /// Scale.
    pub gamma: Vec<f32>,
    /// Shift.
    pub beta: Vec<f32>,
    /// Running mean.
    pub running_mean: Vec<f32>,
    /// Running variance.
    pub running_var: Vec<f32>,
    /// Added to the variance.
    pub epsilon: f32,
}

/// The im2col matrix of a 3x3, padding-1 convolution for output rows `rows`:
/// row `(ci*3 + ky)*3 + kx`, column `(oy - rows.start)*wo + ox` holds
/// `x[ci][oy*s + ky - 1][ox*s + kx - 1]` (0 outside).
///
/// Every value is written exactly once, in order (`cols` is cleared, not
/// zero-filled first): zeroing the largest buffer of a frame before the
/// copy overwrites it would double its memory traffic. Only the padding is
/// written as zeros.
pub(crate) fn im2col3x3(
    x: &FeatureMap,
    stride: usize,
    rows: std::ops::Range<usize>,
    wo: usize,
    cols: &mut Vec<f32>,
) {
    let n = rows.len() * wo;
    cols.clear();
    cols.reserve(x.channels * 9 * n);
    let zeros = |cols: &mut Vec<f32>, count: usize| cols.extend(std::iter::repeat_n(0.0, count));
    let (h, w) = (x.height as isize, x.width as isize);
    for ci in 0..x.channels {
        let src = &x.data[ci * x.plane()..(ci + 1) * x.plane()];
        for ky in 0..3isize {
            for kx in 0..3isize {
                for oy in rows.clone() {
                    let iy = (oy * stride) as isize + ky - 1;
                    if iy < 0 || iy >= h {
                        zeros(cols, wo);
                        continue;
                    }
                    let src_row = &src[(iy as usize) * x.width..(iy as usize + 1) * x.width];
                    if stride == 1 {
                        // Columns ox with 0 <= ox + kx - 1 < w: a contiguous copy.
                        let shift = kx - 1;
                        let lo = ((-shift).max(0) as usize).min(wo);
                        let hi = ((w - shift).min(wo as isize).max(0) as usize).max(lo);
                        zeros(cols, lo);
                        let s0 = (lo as isize + shift) as usize;
                        cols.extend_from_slice(&src_row[s0..s0 + (hi - lo)]);
                        zeros(cols, wo - hi);
                    } else {
                        cols.extend((0..wo).map(|ox| {
                            let ix = (ox * stride) as isize + kx - 1;
                            if ix >= 0 && ix < w {
                                src_row[ix as usize]
                            } else {
                                0.0
                            }
                        }));
                    }
                }
            }
        }
    }
    debug_assert_eq!(cols.len(), x.channels * 9 * n);
}

/// 2x2 max pooling with stride 2 (sides halved, rounding down).
fn maxpool2x2(x: &FeatureMap) -> FeatureMap {
    let (ho, wo) = (x.height / 2, x.width / 2);
    let mut data = Vec::with_capacity(x.channels * ho * wo);
    for c in 0..x.channels {
        let p = &x.data[c * x.plane()..(c + 1) * x.plane()];
        for oy in 0..ho {
            let r0 = &p[(2 * oy) * x.width..(2 * oy + 1) * x.width];
            let r1 = &p[(2 * oy + 1) * x.width..(2 * oy + 2) * x.width];
            for ox in 0..wo {
                let m = r0[2 * ox]
                    .max(r0[2 * ox + 1])
                    .max(r1[2 * ox])
                    .max(r1[2 * ox + 1]);
                data.push(m);
            }
        }
    }
    FeatureMap {
        channels: x.channels,
        height: ho,
        width: wo,
        data,
    }
}

/// Source index pairs and the weight of the upper one, for bilinear resampling
/// with half-pixel centres (`align_corners = false`), as burn computes them:
/// `coord = (o + 0.5) in/out - 0.5`, clamped below at 0.
pub(crate) fn bilinear_taps(n_in: usize, n_out: usize) -> Vec<(usize, usize, f32)> {
    let ratio = n_in as f64 / n_out as f64;
    (0..n_out)
        .map(|o| {
            let c = (o as f64 + 0.5) * ratio - 0.5;
            let lo = c.floor().max(0.0) as usize;
            let lo = lo.min(n_in - 1);
            let hi = (lo + 1).min(n_in - 1);
            let wgt = (c - lo as f64).max(0.0) as f32;
            (lo, hi, wgt)
        })
        .collect()
}

/// Bilinear resampling of every plane to `height x width`, separably: each
/// source row is resampled along x once, then output rows blend two of those
/// (3 multiply-adds per output value instead of 8; same weights as burn, only
/// the float rounding order differs).
pub(crate) fn upsample_bilinear(x: &FeatureMap, height: usize, width: usize) -> FeatureMap {
    let ys = bilinear_taps(x.height, height);
    let xs = bilinear_taps(x.width, width);
    let mut data = vec![0.0f32; x.channels * height * width];
    let mut rows = vec![0.0f32; x.height * width];
    for (c, out) in data.chunks_exact_mut(height * width).enumerate() {
        let p = &x.data[c * x.plane()..(c + 1) * x.plane()];
        for (src, dst) in p.chunks_exact(x.width).zip(rows.chunks_exact_mut(width)) {
            for (d, &(x0, x1, wx)) in dst.iter_mut().zip(&xs) {
                *d = src[x0] + (src[x1] - src[x0]) * wx;
            }
        }
        for (dst, &(y0, y1, wy)) in out.chunks_exact_mut(width).zip(&ys) {
            let r0 = &rows[y0 * width..(y0 + 1) * width];
            let r1 = &rows[y1 * width..(y1 + 1) * width];
            for ((d, a), b) in dst.iter_mut().zip(r0).zip(r1) {
                *d = a + (b - a) * wy;
            }
        }
    }
    FeatureMap {
        channels: x.channels,
        height,
        width,
        data,
    }
}

/// The whole network, folded ([`EngineUnet::from_net`]).
#[derive(Debug, Clone)]
pub struct EngineUnet {
    /// Full-resolution branch, if any.
    pub full: Option<FoldedConv>,
    /// Encoder and decoder convolutions in forward order:
    /// stem, enc1, enc2a, enc2b, enc3a, enc3b, bott_a, bott_b, dec3, dec2, dec1.
    pub body: [FoldedConv; 11],
    /// 1x1 head: hidden (with ReLU) and output (logits, no ReLU).
    pub head: [FoldedConv; 2],
}

impl EngineUnet {
    /// `net` with each batch norm folded into its convolution (inference
    /// statistics: the running mean and variance).
    pub fn from_net(net: &TrainNet) -> Self {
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
        let dense = |d: &Dense1x1| FoldedConv {
            c_in: d.c_in,
            c_out: d.c_out,
            kernel: 1,
            stride: 1,
            weight: d.weight.value.clone(),
            bias: d.bias.value.clone(),
            relu: d.relu,
        };
        Self {
            full: net.full.as_ref().map(fold),
            body: net.body.each_ref().map(fold),
            head: net.head.each_ref().map(dense),
        }
    }

    /// Output classes.
    pub fn classes(&self) -> usize {
        self.head[1].c_out
    }

    /// Input pixels per output pixel along each axis: the full-resolution
    /// branch's stride (1 without one).
    pub fn input_scale(&self) -> usize {
        self.full.as_ref().map_or(1, |f| f.stride)
    }

    /// Logits `[classes, h, w]` of one planar input of `3 x sh x sw` values,
    /// `s` = [`Self::input_scale`] (h, w multiples of 16; the caller checks).
    pub fn forward(&self, input: &[f32], h: usize, w: usize) -> FeatureMap {
        let mut cols = Vec::new();
        let s = self.input_scale();
        let frame = FeatureMap {
            channels: 3,
            height: s * h,
            width: s * w,
            data: input.to_vec(),
        };
        let full = self.full.as_ref().map(|c| c.forward(&frame, &mut cols));
        let x = if s == 2 {
            FeatureMap {
                channels: 3,
                height: h,
                width: w,
                data: crate::image_ops::shrink2x_planar(input, 3, h, w),
            }
        } else {
            frame
        };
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
        ] = &self.body;
        let s1 = enc1.forward(&stem.forward(&x, &mut cols), &mut cols);
        let s2 = enc2b.forward(&enc2a.forward(&maxpool2x2(&s1), &mut cols), &mut cols);
        let s3 = enc3b.forward(&enc3a.forward(&maxpool2x2(&s2), &mut cols), &mut cols);
        let b = bott_b.forward(&bott_a.forward(&maxpool2x2(&s3), &mut cols), &mut cols);
        let up = |t: &FeatureMap, like: &FeatureMap| upsample_bilinear(t, like.height, like.width);
        let d3 = dec3.forward(&up(&b, &s3).cat(&s3), &mut cols);
        let d2 = dec2.forward(&up(&d3, &s2).cat(&s2), &mut cols);
        let d1 = dec1.forward(&up(&d2, &s1).cat(&s1), &mut cols);
        let [hidden, out] = &self.head;
        let mut head = |x: &FeatureMap| {
            let y = hidden.forward(x, &mut cols);
            out.forward(&y, &mut cols)
        };
        match full {
            Some(full) => head(&upsample_bilinear(&d1, h, w).cat(&full)),
            None => upsample_bilinear(&head(&d1), h, w),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_taps_match_half_pixel_centres() {
        // Doubling 4 -> 8: output 0 sits at input -0.25 (clamped to 0), output 1
        // at 0.25, output 7 at 3.25 (upper tap clamped to 3).
        let t = bilinear_taps(4, 8);
        assert_eq!((t[0].0, t[0].1), (0, 1));
        assert!(t[0].2.abs() < 1e-6);
        assert_eq!((t[1].0, t[1].1), (0, 1));
        assert!((t[1].2 - 0.25).abs() < 1e-6);
        assert_eq!((t[2].0, t[2].1), (0, 1));
        assert!((t[2].2 - 0.75).abs() < 1e-6);
        assert_eq!((t[7].0, t[7].1), (3, 3));
    }

    #[test]
    fn im2col_and_one_product_make_a_3x3_convolution() {
        // A 1-channel 3x3 image and a kernel that picks the left neighbour:
        // the output is the image shifted right by one, with a zero column.
        let x = FeatureMap {
            channels: 1,
            height: 3,
            width: 3,
            data: (1..=9).map(|v| v as f32).collect(),
        };
        let mut weight = vec![0.0; 9];
        weight[3] = 1.0; // ky = 1, kx = 0: the pixel to the left
        let conv = FoldedConv {
            c_in: 1,
            c_out: 1,
            kernel: 3,
            stride: 1,
            weight,
            bias: vec![0.5],
            relu: false,
        };
        let y = conv.forward(&x, &mut Vec::new());
        assert_eq!(y.data, vec![0.5, 1.5, 2.5, 0.5, 4.5, 5.5, 0.5, 7.5, 8.5]);
    }

    #[test]
    fn a_convolution_in_bands_of_rows_equals_it_whole() {
        // 2 channels in, 3 out, stride 1 and 2, on a 7x5 input: one output
        // row per band against all rows at once.
        let x = FeatureMap {
            channels: 2,
            height: 7,
            width: 5,
            data: (0..70).map(|v| ((v * 37) % 11) as f32 - 5.0).collect(),
        };
        for stride in [1, 2] {
            let conv = FoldedConv {
                c_in: 2,
                c_out: 3,
                kernel: 3,
                stride,
                weight: (0..54)
                    .map(|v| ((v * 13) % 7) as f32 * 0.25 - 0.75)
                    .collect(),
                bias: vec![0.1, -0.2, 0.3],
                relu: true,
            };
            let whole = conv.forward(&x, &mut Vec::new());
            let banded = conv.forward_blocked(&x, &mut Vec::new(), 1);
            assert_eq!(whole, banded);
            assert_eq!(
                (whole.height, whole.width),
                if stride == 1 { (7, 5) } else { (4, 3) }
            );
        }
    }

    #[test]
    fn max_pooling_keeps_the_largest_of_each_square() {
        let x = FeatureMap {
            channels: 1,
            height: 2,
            width: 4,
            data: vec![1.0, 5.0, -1.0, -2.0, 3.0, 2.0, -3.0, -0.5],
        };
        assert_eq!(maxpool2x2(&x).data, vec![5.0, -0.5]);
    }
}
