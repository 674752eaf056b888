//! Pixel plumbing between images, label maps and network tensors.

use doorstep_core::{AerialClass, LabelMap, RgbImage};
use image::imageops::FilterType;

/// Pixel values are scaled to `value / 255 - INPUT_OFFSET`, roughly zero-centred.
pub const INPUT_OFFSET: f32 = 0.5;

/// Full-scale 8-bit pixel value.
const U8_MAX_F: f32 = 255.0;

/// Resizes an RGB image (triangle filter, which widens its support when shrinking,
/// so it anti-aliases like a camera). Returns a copy when the size already matches.
pub fn resize_rgb(img: &RgbImage, width: u32, height: u32) -> RgbImage {
    if img.width() == width && img.height() == height {
        img.clone()
    } else {
        image::imageops::resize(img, width, height, FilterType::Triangle)
    }
}

/// An RGB image as a normalised planar `[3, H, W]` buffer (row-major per channel).
pub fn rgb_to_planar(img: &RgbImage) -> Vec<f32> {
    let n = (img.width() * img.height()) as usize;
    let mut out = vec![0.0; 3 * n];
    for (i, p) in img.pixels().enumerate() {
        for c in 0..3 {
            out[c * n + i] = p.0[c] as f32 / U8_MAX_F - INPUT_OFFSET;
        }
    }
    out
}

/// Halves a planar `[channels, 2h, 2w]` image to `[channels, h, w]` with the
/// separable filter `[1, 3, 3, 1] / 8`: the triangle filter's weights for a
/// factor of two (output pixel `u` sits between input pixels `2u` and `2u + 1`),
/// renormalised over the taps inside the image at the edges, as
/// [`resize_rgb`] does. A network whose full-resolution branch reads the camera
/// frame gives its trunk this half-size frame, in training and in flight alike.
/// Returns an empty buffer when `input` is not `channels * 2h * 2w` values.
pub fn shrink2x_planar(input: &[f32], channels: usize, h: usize, w: usize) -> Vec<f32> {
    let (h2, w2) = (2 * h, 2 * w);
    if input.len() != channels * h2 * w2 || h == 0 || w == 0 {
        return Vec::new();
    }
    // Per output index: the four input taps and their weights (0 outside).
    let taps = |n_out: usize, n_in: usize| -> Vec<([usize; 4], [f32; 4])> {
        (0..n_out)
            .map(|u| {
                let mut idx = [0usize; 4];
                let mut wt = [0.0f32; 4];
                for (k, base) in [1.0f32, 3.0, 3.0, 1.0].into_iter().enumerate() {
                    let i = 2 * u as isize - 1 + k as isize;
                    if (0..n_in as isize).contains(&i) {
                        idx[k] = i as usize;
                        wt[k] = base;
                    }
                }
                let total: f32 = wt.iter().sum();
                (idx, wt.map(|x| x / total))
            })
            .collect()
    };
    let (tx, ty) = (taps(w, w2), taps(h, h2));
    let mut rows = vec![0.0f32; channels * h2 * w];
    for (src, dst) in input.chunks_exact(w2).zip(rows.chunks_exact_mut(w)) {
        for (d, (ix, wt)) in dst.iter_mut().zip(&tx) {
            *d = (0..4).map(|k| wt[k] * src[ix[k]]).sum();
        }
    }
    let mut out = vec![0.0f32; channels * h * w];
    for c in 0..channels {
        let plane = &rows[c * h2 * w..(c + 1) * h2 * w];
        for (v, (iy, wt)) in ty.iter().enumerate() {
            let dst = &mut out[(c * h + v) * w..(c * h + v + 1) * w];
            for k in 0..4 {
                let y = iy[k];
                for (d, s) in dst.iter_mut().zip(&plane[y * w..(y + 1) * w]) {
                    *d += wt[k] * s;
                }
            }
        }
    }
    out
}

/// Resizes a label map by nearest neighbour on pixel centres: output pixel `u`
/// takes the source pixel whose area contains the output pixel's centre.
pub fn resize_labels_nearest(map: &LabelMap, width: usize, height: usize) -> LabelMap {
    if map.width() == width && map.height() == height {
        return map.clone();
    }
    let (sw, sh) = (map.width(), map.height());
    LabelMap::from_fn(width, height, |u, v| {
        let su = (((u as f64 + 0.5) * sw as f64 / width as f64) as usize).min(sw.saturating_sub(1));
        let sv =
            (((v as f64 + 0.5) * sh as f64 / height as f64) as usize).min(sh.saturating_sub(1));
        map.get(su, sv).unwrap_or(AerialClass::Other)
    })
}

/// A label map from class indices as the network emits them (any integer);
/// out-of-range values become [`AerialClass::Other`].
pub fn labels_from_argmax(width: usize, height: usize, idx: &[i64]) -> LabelMap {
    LabelMap::from_fn(width, height, |u, v| {
        idx.get(v * width + u)
            .and_then(|&i| u8::try_from(i).ok())
            .and_then(AerialClass::from_index)
            .unwrap_or(AerialClass::Other)
    })
}

/// One of the eight views of a planar `[channels, h, w]` map under the
/// square's symmetry group (flips and quarter turns): bit 0 of `view` mirrors
/// it left to right, bit 1 top to bottom, and bit 2 then transposes it (rows
/// become columns). Returns the view and its `(h, w)`; [`d4_unview`] undoes it.
pub fn d4_view(
    data: &[f32],
    channels: usize,
    h: usize,
    w: usize,
    view: u8,
) -> (Vec<f32>, usize, usize) {
    let (fx, fy, tr) = (view & 1 != 0, view & 2 != 0, view & 4 != 0);
    let (oh, ow) = if tr { (w, h) } else { (h, w) };
    let mut out = vec![0.0; data.len()];
    for c in 0..channels {
        let src = &data[c * h * w..(c + 1) * h * w];
        let dst = &mut out[c * h * w..(c + 1) * h * w];
        for y in 0..oh {
            for x in 0..ow {
                // The flipped map's pixel this output pixel shows, then the source's.
                let (py, px) = if tr { (x, y) } else { (y, x) };
                let sy = if fy { h - 1 - py } else { py };
                let sx = if fx { w - 1 - px } else { px };
                dst[y * ow + x] = src[sy * w + sx];
            }
        }
    }
    (out, oh, ow)
}

/// The inverse of [`d4_view`]: `data` is a `[channels, h, w]` map computed on
/// view `view` (its own `h`, `w`); the result is the map in the original
/// orientation, `[channels, w, h]` when the view transposed.
pub fn d4_unview(data: &[f32], channels: usize, h: usize, w: usize, view: u8) -> Vec<f32> {
    let (fx, fy, tr) = (view & 1 != 0, view & 2 != 0, view & 4 != 0);
    // Undo the transpose, then the flips (each is its own inverse).
    let (untr, uh, uw) = if tr {
        d4_view(data, channels, h, w, 4)
    } else {
        (data.to_vec(), h, w)
    };
    let flips = (fx as u8) | ((fy as u8) << 1);
    if flips == 0 {
        untr
    } else {
        d4_view(&untr, channels, uh, uw, flips).0
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn nearest_label_resize_keeps_blocks_and_round_trips_integer_scales() {
        let m = LabelMap::from_fn(4, 2, |u, _| AerialClass::ALL[u]);
        let big = resize_labels_nearest(&m, 8, 4);
        assert_eq!(big.get(0, 0), Some(AerialClass::Roof));
        assert_eq!(big.get(1, 3), Some(AerialClass::Roof));
        assert_eq!(big.get(2, 0), Some(AerialClass::Paved));
        assert_eq!(big.get(7, 3), Some(AerialClass::Vegetation));
        assert_eq!(resize_labels_nearest(&big, 4, 2), m);
    }

    #[test]
    fn planar_layout_and_normalisation() {
        let mut img = RgbImage::new(2, 1);
        img.put_pixel(1, 0, image::Rgb([255, 0, 51]));
        let p = rgb_to_planar(&img);
        assert_eq!(p.len(), 6);
        assert!((p[0] + 0.5).abs() < 1e-6); // R of pixel 0
        assert!((p[1] - 0.5).abs() < 1e-6); // R of pixel 1
        assert!((p[3] + 0.5).abs() < 1e-6); // G of pixel 1
        assert!((p[5] - (0.2 - 0.5)).abs() < 1e-6); // B of pixel 1
    }

    #[test]
    fn halving_a_frame_is_the_resize_the_dataset_uses() {
        // A textured 64 x 48 frame: the planar shrink must agree with the
        // image crate's triangle resize (what made the stored 256 px images)
        // up to the latter's rounding to 8 bits, edges included.
        let img = RgbImage::from_fn(64, 48, |u, v| {
            let t = (u * 37 + v * 91 + u * v * 7) % 256;
            image::Rgb([t as u8, (255 - t) as u8, ((u * 4) % 256) as u8])
        });
        let small = shrink2x_planar(&rgb_to_planar(&img), 3, 24, 32);
        let reference = rgb_to_planar(&resize_rgb(&img, 32, 24));
        assert_eq!(small.len(), reference.len());
        let worst = small
            .iter()
            .zip(&reference)
            .fold(0.0f32, |m, (a, b)| m.max((a - b).abs()));
        assert!(
            worst <= 0.51 / 255.0,
            "worst difference {} / 255",
            worst * 255.0
        );
        // A constant stays constant; a wrong length gives nothing.
        let flat = shrink2x_planar(&[0.25; 3 * 8 * 8], 3, 4, 4);
        assert!(flat.iter().all(|&x| (x - 0.25).abs() < 1e-6));
        assert!(shrink2x_planar(&[0.0; 10], 3, 4, 4).is_empty());
    }

    #[test]
    fn argmax_indices_map_to_classes_and_bad_ones_to_other() {
        let m = labels_from_argmax(3, 1, &[0, 5, 99]);
        assert_eq!(
            m.as_slice(),
            &[AerialClass::Roof, AerialClass::Car, AerialClass::Other]
        );
    }

    #[test]
    fn every_d4_view_is_undone_and_the_eight_differ() {
        // A 2-channel 3x5 map with distinct values: nothing is symmetric.
        let (c, h, w) = (2, 3, 5);
        let data: Vec<f32> = (0..c * h * w).map(|i| i as f32).collect();
        let mut seen = Vec::new();
        for view in 0..8u8 {
            let (v, vh, vw) = d4_view(&data, c, h, w, view);
            assert_eq!((vh, vw), if view & 4 != 0 { (w, h) } else { (h, w) });
            assert_eq!(d4_unview(&v, c, vh, vw, view), data, "view {view}");
            assert!(!seen.contains(&v), "view {view} repeats an earlier one");
            seen.push(v);
        }
        // Mirror: the first row reversed.
        let (m, _, _) = d4_view(&data, c, h, w, 1);
        assert_eq!(&m[..5], &[4.0, 3.0, 2.0, 1.0, 0.0]);
        // Transpose: the first output row is the first input column.
        let (t, _, _) = d4_view(&data, c, h, w, 4);
        assert_eq!(&t[..3], &[0.0, 5.0, 10.0]);
    }
}
