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
    fn argmax_indices_map_to_classes_and_bad_ones_to_other() {
        let m = labels_from_argmax(3, 1, &[0, 5, 99]);
        assert_eq!(
            m.as_slice(),
            &[AerialClass::Roof, AerialClass::Car, AerialClass::Other]
        );
    }
}
