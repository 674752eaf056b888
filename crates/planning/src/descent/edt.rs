//! Exact Euclidean distance transform of a pixel mask, in metres.
//!
//! The safe-spot search (paper Sec. IV-A, "Safe Descending") needs, for every
//! pixel, the distance to the closest roof or obstacle pixel. The paper measures
//! it per obstacle from the drone; we compute it for the whole image at once with
//! the exact separable algorithm of Felzenszwalb and Huttenlocher ("Distance
//! Transforms of Sampled Functions", 2012): a 1D transform along every column
//! (on a binary mask simply the distance to the column's nearest set pixel, two
//! sweeps in memory order), then the 1D squared-distance transform along every
//! row as the lower envelope of parabolas rooted at the samples. The result is
//! exact (not a chamfer approximation) and takes `O(W H)` time.
//!
//! The pixel spacing may differ between the axes (metres per pixel along `u` and
//! `v`), so a downward camera with `fx != fy` still gets exact metric distances
//! through Eq. 7. Distances are between pixel centres.
//!
//! [`distance_transform_brute_force`] is the obviously-correct `O((W H)^2)`
//! version, kept for the tests and the benchmark.

use super::mask::PixelMask;

/// Distance from every pixel to the nearest set pixel of a mask (centre to centre).
#[derive(Debug, Clone, PartialEq)]
pub struct DistanceField {
    width: usize,
    height: usize,
    data: Vec<f32>,
}

impl DistanceField {
    /// Width (pixels).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height (pixels).
    pub fn height(&self) -> usize {
        self.height
    }

    /// The distance at `(u, v)`: `f32::INFINITY` when the mask was empty,
    /// `None` outside the field.
    pub fn get(&self, u: usize, v: usize) -> Option<f32> {
        if u < self.width && v < self.height {
            self.data.get(v * self.width + u).copied()
        } else {
            None
        }
    }

    /// Row-major distances.
    pub fn as_slice(&self) -> &[f32] {
        &self.data
    }

    /// The field with `f` applied to every value.
    pub fn map(mut self, f: impl Fn(f32) -> f32) -> Self {
        for d in &mut self.data {
            *d = f(*d);
        }
        self
    }

    /// The largest finite distance (0 for an empty field or one with no finite value).
    pub fn max_finite(&self) -> f32 {
        self.data
            .iter()
            .copied()
            .filter(|d| d.is_finite())
            .fold(0.0, f32::max)
    }
}

/// Spacing between pixel centres along each image axis (metres, or 1.0 for pixels).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelSpacing {
    /// Distance between horizontally adjacent pixel centres.
    pub along_u: f64,
    /// Distance between vertically adjacent pixel centres.
    pub along_v: f64,
}

impl PixelSpacing {
    /// Unit spacing: distances come out in pixels.
    pub const PIXELS: Self = Self {
        along_u: 1.0,
        along_v: 1.0,
    };
}

/// One row or column: `out[p] = min_q (s (p - q))^2 + f[q]` over the samples `q`
/// with finite `f[q]`; `INFINITY` everywhere when there are none. `sites` and
/// `bounds` are scratch buffers (the envelope's parabola roots and the
/// boundaries between them).
fn lower_envelope_1d(
    f: &[f64],
    spacing: f64,
    out: &mut [f64],
    sites: &mut Vec<usize>,
    bounds: &mut Vec<f64>,
) {
    sites.clear();
    bounds.clear();
    let s2 = spacing * spacing;
    for (q, &fq) in f.iter().enumerate() {
        if !fq.is_finite() {
            continue;
        }
        let hq = fq + s2 * (q * q) as f64;
        loop {
            let Some(&p) = sites.last() else {
                sites.push(q);
                bounds.push(f64::NEG_INFINITY);
                break;
            };
            let hp = f.get(p).copied().unwrap_or(f64::INFINITY) + s2 * (p * p) as f64;
            // Abscissa where the parabolas rooted at p and q intersect.
            let x = (hq - hp) / (2.0 * s2 * (q - p) as f64);
            if bounds.last().is_some_and(|&b| x <= b) {
                sites.pop();
                bounds.pop();
            } else {
                sites.push(q);
                bounds.push(x);
                break;
            }
        }
    }
    if sites.is_empty() {
        out.fill(f64::INFINITY);
        return;
    }
    let mut k = 0;
    for (p, o) in out.iter_mut().enumerate() {
        while k + 1 < sites.len() && bounds.get(k + 1).is_some_and(|&b| b < p as f64) {
            k += 1;
        }
        let q = sites.get(k).copied().unwrap_or(0);
        let d = spacing * (p as f64 - q as f64);
        *o = d * d + f.get(q).copied().unwrap_or(f64::INFINITY);
    }
}

/// Exact squared Euclidean distances (in `spacing` units squared) from every
/// pixel to the nearest set pixel.
///
/// The first pass (along `v`) works on the binary mask, where the 1D transform
/// is just the distance to the nearest set pixel of the column: two sweeps over
/// the rows, in memory order. The second pass (along `u`) is the lower
/// envelope of parabolas on each contiguous row.
pub fn squared_distance_transform(mask: &PixelMask, spacing: PixelSpacing) -> Vec<f64> {
    const NONE: u32 = u32::MAX;
    let (w, h) = (mask.width(), mask.height());
    if w == 0 || h == 0 {
        return Vec::new();
    }
    // Column distances in pixels (NONE: no set pixel in the column).
    let mut g: Vec<u32> = mask
        .as_slice()
        .iter()
        .map(|&b| if b { 0 } else { NONE })
        .collect();
    for v in 1..h {
        let (above, rest) = g.split_at_mut(v * w);
        let prev = &above[(v - 1) * w..];
        for (x, &p) in rest[..w].iter_mut().zip(prev) {
            if *x != 0 && p != NONE {
                *x = (*x).min(p + 1);
            }
        }
    }
    for v in (0..h.saturating_sub(1)).rev() {
        let (upto, below) = g.split_at_mut((v + 1) * w);
        let row = &mut upto[v * w..];
        for (x, &n) in row.iter_mut().zip(&below[..w]) {
            if n != NONE && n + 1 < *x {
                *x = n + 1;
            }
        }
    }
    let sv = spacing.along_v;
    let mut out = vec![0.0; w * h];
    let mut f = vec![0.0; w];
    let mut sites = Vec::new();
    let mut bounds = Vec::new();
    for (g_row, out_row) in g.chunks_exact(w).zip(out.chunks_exact_mut(w)) {
        for (fi, &gi) in f.iter_mut().zip(g_row) {
            *fi = if gi == NONE {
                f64::INFINITY
            } else {
                let d = sv * gi as f64;
                d * d
            };
        }
        lower_envelope_1d(&f, spacing.along_u, out_row, &mut sites, &mut bounds);
    }
    out
}

/// Exact Euclidean distance from every pixel to the nearest set pixel
/// (`INFINITY` when the mask is empty), Felzenszwalb-Huttenlocher.
pub fn distance_transform(mask: &PixelMask, spacing: PixelSpacing) -> DistanceField {
    DistanceField {
        width: mask.width(),
        height: mask.height(),
        data: squared_distance_transform(mask, spacing)
            .into_iter()
            .map(|d2| d2.sqrt() as f32)
            .collect(),
    }
}

/// The same distances with the image border treated as an obstacle: the ring
/// of pixels just outside the image counts as set, so no pixel is farther from
/// an "obstacle" than from the edge of what the camera saw. Used for the
/// safe-spot clearance, where the unseen is unknown and hence not safe.
pub fn distance_transform_with_border(mask: &PixelMask, spacing: PixelSpacing) -> DistanceField {
    let (w, h) = (mask.width(), mask.height());
    let padded = PixelMask::from_fn(w + 2, h + 2, |u, v| {
        u == 0 || v == 0 || u == w + 1 || v == h + 1 || mask.get(u - 1, v - 1)
    });
    let full = squared_distance_transform(&padded, spacing);
    let mut data = Vec::with_capacity(w * h);
    for v in 0..h {
        for u in 0..w {
            let d2 = full.get((v + 1) * (w + 2) + u + 1).copied().unwrap_or(0.0);
            data.push(d2.sqrt() as f32);
        }
    }
    DistanceField {
        width: w,
        height: h,
        data,
    }
}

/// The obviously-correct version: for every pixel, the minimum over all set
/// pixels. `O((W H) * set pixels)`; for tests and the benchmark only.
pub fn distance_transform_brute_force(mask: &PixelMask, spacing: PixelSpacing) -> DistanceField {
    let (w, h) = (mask.width(), mask.height());
    let set: Vec<(f64, f64)> = mask
        .pixels()
        .map(|p| (p.u as f64 * spacing.along_u, p.v as f64 * spacing.along_v))
        .collect();
    let mut data = Vec::with_capacity(w * h);
    for v in 0..h {
        for u in 0..w {
            let (x, y) = (u as f64 * spacing.along_u, v as f64 * spacing.along_v);
            let d2 = set
                .iter()
                .map(|&(a, b)| (a - x) * (a - x) + (b - y) * (b - y))
                .fold(f64::INFINITY, f64::min);
            data.push(d2.sqrt() as f32);
        }
    }
    DistanceField {
        width: w,
        height: h,
        data,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn assert_close(a: &DistanceField, b: &DistanceField) {
        assert_eq!((a.width(), a.height()), (b.width(), b.height()));
        for (i, (x, y)) in a.as_slice().iter().zip(b.as_slice()).enumerate() {
            if x.is_infinite() || y.is_infinite() {
                assert_eq!(x, y, "pixel {i}");
            } else {
                assert!(
                    (x - y).abs() <= 1e-4 * (1.0 + y.abs()),
                    "pixel {i}: {x} vs {y}"
                );
            }
        }
    }

    #[test]
    fn single_point_gives_exact_euclidean_distances() {
        let mut m = PixelMask::new(7, 5);
        m.set(2, 1, true);
        let d = distance_transform(&m, PixelSpacing::PIXELS);
        assert_eq!(d.get(2, 1), Some(0.0));
        assert_eq!(d.get(5, 1), Some(3.0));
        assert_eq!(d.get(5, 5), None);
        assert!((d.get(5, 4).unwrap() - 18f32.sqrt()).abs() < 1e-6);
        // Anisotropic spacing: 0.1 m along u, 0.2 m along v.
        let s = PixelSpacing {
            along_u: 0.1,
            along_v: 0.2,
        };
        let d = distance_transform(&m, s);
        let want = ((3.0f32 * 0.1).powi(2) + (3.0f32 * 0.2).powi(2)).sqrt();
        assert!((d.get(5, 4).unwrap() - want).abs() < 1e-6);
    }

    #[test]
    fn empty_mask_is_infinitely_far_and_border_variant_is_not() {
        let m = PixelMask::new(5, 3);
        let d = distance_transform(&m, PixelSpacing::PIXELS);
        assert!(d.as_slice().iter().all(|x| x.is_infinite()));
        let b = distance_transform_with_border(&m, PixelSpacing::PIXELS);
        // Centre pixel (2, 1): one pixel from the top and bottom outer rings.
        assert_eq!(b.get(2, 1), Some(2.0));
        assert_eq!(b.get(0, 0), Some(1.0));
        assert!(
            distance_transform(&PixelMask::new(0, 0), PixelSpacing::PIXELS)
                .as_slice()
                .is_empty()
        );
    }

    #[test]
    fn accuracy_vs_vanilla_on_random_masks() {
        let mut rng = ChaCha8Rng::seed_from_u64(doorstep_core::rng::derive_seed(3, "edt-test"));
        for trial in 0..40 {
            let w = rng.random_range(1..48);
            let h = rng.random_range(1..48);
            let density = [0.002, 0.02, 0.2, 0.7][trial % 4];
            let m = PixelMask::from_fn(w, h, |_, _| rng.random_bool(density));
            let s = PixelSpacing {
                along_u: rng.random_range(0.05..1.0),
                along_v: rng.random_range(0.05..1.0),
            };
            assert_close(
                &distance_transform(&m, s),
                &distance_transform_brute_force(&m, s),
            );
        }
    }

    proptest! {
        #[test]
        fn fast_equals_brute_force(
            w in 1usize..24, h in 1usize..24,
            bits in proptest::collection::vec(proptest::bool::weighted(0.1), 576),
            su in 0.01f64..2.0, sv in 0.01f64..2.0,
        ) {
            let m = PixelMask::from_fn(w, h, |u, v| bits[v * 24 + u]);
            let s = PixelSpacing { along_u: su, along_v: sv };
            assert_close(&distance_transform(&m, s), &distance_transform_brute_force(&m, s));
        }
    }
}
