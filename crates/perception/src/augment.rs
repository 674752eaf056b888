//! Seeded training-time augmentation: random crop, flips, 90-degree rotations,
//! synthetic cast shadows, colour jitter, blur and sensor noise.
//!
//! The geometric part applies the same pixel mapping to the image and its labels
//! (the dihedral group of the square: a down-looking camera has no preferred
//! up, so all eight orientations are equally likely in flight). The photometric
//! part changes the image only; it stands in for the real camera's exposure,
//! white balance, focus and noise, which the simulator does not vary enough.
//!
//! Synthetic shadows darken a random polygon of the crop, labels unchanged. The
//! paper's U-Net read shadowed roof as pavement, and so did ours (72 % of
//! shadowed roof pixels read as roof before the class offsets): the renders hold
//! shadows, but every shadow there has the shape and place the scene gives it,
//! mostly on the ground beside the house. A polygon anywhere, roof included,
//! teaches that a darker patch keeps its class.

use crate::image_ops::INPUT_OFFSET;
use doorstep_core::{AerialClass, LabelMap, RgbImage};
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Augmentation strengths.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AugmentConfig {
    /// Random horizontal flips.
    pub flip: bool,
    /// Random rotations by multiples of 90 degrees.
    pub rotate90: bool,
    /// Brightness offset drawn from `[-b, b]` (in normalised units, 1 = full scale).
    pub brightness: f32,
    /// Contrast factor drawn from `[1 - c, 1 + c]`.
    pub contrast: f32,
    /// Saturation factor drawn from `[1 - s, 1 + s]`.
    pub saturation: f32,
    /// Per-channel gain (white balance) drawn from `[1 - g, 1 + g]`.
    pub channel_gain: f32,
    /// Probability of a Gaussian blur.
    pub blur_probability: f32,
    /// Largest blur sigma (pixels).
    pub blur_sigma_max_px: f32,
    /// Probability of additive Gaussian noise.
    pub noise_probability: f32,
    /// Largest noise standard deviation (normalised units).
    pub noise_sigma_max: f32,
    /// Probability of one synthetic cast shadow on a crop (0 by default).
    pub shadow_probability: f32,
    /// Range of the light a shadow leaves (1 = no shadow). The renderer's
    /// shadows leave the sky term only: about 0.3-0.6 of the lit value.
    pub shadow_light: [f32; 2],
}

impl Default for AugmentConfig {
    fn default() -> Self {
        Self {
            flip: true,
            rotate90: true,
            brightness: 0.12,
            contrast: 0.25,
            saturation: 0.3,
            channel_gain: 0.08,
            blur_probability: 0.3,
            blur_sigma_max_px: 1.2,
            noise_probability: 0.5,
            noise_sigma_max: 0.03,
            // Off by default: measured on, it helped the segmentation scores
            // and hurt the deliveries (docs/segmenter.md, "Tried"); turn it on
            // with `--config` (`"augment": {"shadow_probability": 0.4}`).
            shadow_probability: 0.0,
            shadow_light: [0.3, 0.7],
        }
    }
}

impl AugmentConfig {
    /// No augmentation at all (for evaluation-like crops).
    pub fn none() -> Self {
        Self {
            flip: false,
            rotate90: false,
            brightness: 0.0,
            contrast: 0.0,
            saturation: 0.0,
            channel_gain: 0.0,
            blur_probability: 0.0,
            blur_sigma_max_px: 0.0,
            noise_probability: 0.0,
            noise_sigma_max: 0.0,
            shadow_probability: 0.0,
            shadow_light: [1.0, 1.0],
        }
    }
}

/// One augmented training example: a planar normalised `[3, s crop, s crop]`
/// image (`s` the image's pixels per label pixel) and its `crop * crop` class
/// indices.
#[derive(Debug, Clone)]
pub struct Example {
    /// Planar RGB (see [`crate::image_ops::rgb_to_planar`]).
    pub planar: Vec<f32>,
    /// Class index per pixel, row-major.
    pub labels: Vec<u8>,
}

/// Source pixel of output pixel `(u, v)` of an `n x n` square under rotation by
/// `quarter_turns * 90` degrees and an optional horizontal flip.
pub fn dihedral_source(
    u: usize,
    v: usize,
    n: usize,
    quarter_turns: u8,
    flip: bool,
) -> (usize, usize) {
    let last = n - 1;
    let u = if flip { last - u } else { u };
    match quarter_turns % 4 {
        0 => (u, v),
        1 => (v, last - u),
        2 => (last - u, last - v),
        _ => (last - v, u),
    }
}

/// Draws a square crop of side `crop` (at most the image size) and augments it.
pub fn augment(
    image: &RgbImage,
    labels: &LabelMap,
    crop: usize,
    cfg: &AugmentConfig,
    rng: &mut impl Rng,
) -> Example {
    augment_around(image, labels, crop, None, cfg, rng)
}

/// [`augment`], with the crop placed at random among those that contain pixel
/// `around` (`None`: anywhere), so training can show rare classes more often.
///
/// The image may be a whole number `s` of times the labels' size (the
/// camera's full frame for a network with `full_res_scale` 2): the crop then
/// covers the same ground in both, `s crop` image pixels across; the
/// eight orientations map image and label blocks alike; the polygon shadow
/// covers the same ground; blur is `s` times wider in image pixels; noise is
/// drawn per image pixel (it is the sensor's). The random draws are the same
/// for every `s`, so `s` 1 gives exactly the crops it gave before `s` existed.
pub fn augment_around(
    image: &RgbImage,
    labels: &LabelMap,
    crop: usize,
    around: Option<(usize, usize)>,
    cfg: &AugmentConfig,
    rng: &mut impl Rng,
) -> Example {
    let (w, h) = (labels.width(), labels.height());
    let scale = (image.width() as usize / w.max(1)).max(1);
    let (iw, ih) = (image.width().max(1) - 1, image.height().max(1) - 1);
    let n = crop.min(w).min(h).max(1);
    let u0 = crop_origin(around.map(|a| a.0), n, w, rng);
    let v0 = crop_origin(around.map(|a| a.1), n, h, rng);
    let turns = if cfg.rotate90 {
        rng.random_range(0..4u8)
    } else {
        0
    };
    let flip = cfg.flip && rng.random_bool(0.5);

    let mut out_labels = vec![0u8; n * n];
    for v in 0..n {
        for u in 0..n {
            let (su, sv) = dihedral_source(u, v, n, turns, flip);
            out_labels[v * n + u] = labels
                .get(u0 + su, v0 + sv)
                .unwrap_or(AerialClass::Other)
                .index();
        }
    }
    let ns = scale * n;
    let area = ns * ns;
    let mut planar = vec![0.0f32; 3 * area];
    for v in 0..ns {
        for u in 0..ns {
            let (su, sv) = dihedral_source(u, v, ns, turns, flip);
            let (x, y) = (scale * u0 + su, scale * v0 + sv);
            let p = image.get_pixel((x as u32).min(iw), (y as u32).min(ih)).0;
            let i = v * ns + u;
            for c in 0..3 {
                planar[c * area + i] = p[c] as f32 / 255.0;
            }
        }
    }
    if cfg.shadow_probability > 0.0 && rng.random::<f32>() < cfg.shadow_probability {
        cast_shadow(&mut planar, ns, cfg.shadow_light, rng);
    }
    photometric(&mut planar, ns, scale as f32, cfg, rng);
    for x in &mut planar {
        *x -= INPUT_OFFSET;
    }
    Example {
        planar,
        labels: out_labels,
    }
}

/// A random origin of an `n`-wide window on an axis of length `len >= n`, among
/// those whose window holds coordinate `x` (any origin when `x` is `None`).
fn crop_origin(x: Option<usize>, n: usize, len: usize, rng: &mut impl Rng) -> usize {
    match x {
        Some(x) if x < len => {
            let lo = (x + 1).saturating_sub(n);
            let hi = x.min(len - n);
            rng.random_range(lo..=hi)
        }
        _ => rng.random_range(0..=len - n),
    }
}

fn uniform_sym(rng: &mut impl Rng, half_width: f32) -> f32 {
    if half_width > 0.0 {
        rng.random_range(-half_width..=half_width)
    } else {
        0.0
    }
}

/// A standard normal sample (Box-Muller).
fn standard_normal(rng: &mut impl Rng) -> f32 {
    let u1: f32 = rng.random_range(f32::EPSILON..1.0);
    let u2: f32 = rng.random();
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}

/// Darkens a random convex polygon of a planar `[3, n, n]` image in `[0, 1]`.
///
/// The polygon is 3 to 6 points at sorted random angles around a random centre
/// (radii 15-60 % of the crop), so it is star-shaped with straight edges like a
/// cast shadow. Inside it each channel keeps a fraction `light` of its value,
/// blue a little more and red a little less (what is left is blue sky light).
fn cast_shadow(planar: &mut [f32], n: usize, light: [f32; 2], rng: &mut impl Rng) {
    let area = n * n;
    let (lo, hi) = (light[0].min(light[1]), light[0].max(light[1]));
    let k = if hi > lo {
        rng.random_range(lo..=hi)
    } else {
        lo
    };
    let tint = [0.94f32, 1.0, 1.08].map(|t| (k * t).min(1.0));
    let size = n as f32;
    let centre = (
        rng.random_range(0.0..size.max(f32::EPSILON)),
        rng.random_range(0.0..size.max(f32::EPSILON)),
    );
    let corners = rng.random_range(3..=6usize);
    let mut angles: Vec<f32> = (0..corners)
        .map(|_| rng.random_range(0.0..std::f32::consts::TAU))
        .collect();
    angles.sort_by(f32::total_cmp);
    let polygon: Vec<(f32, f32)> = angles
        .iter()
        .map(|&a| {
            let r = size * rng.random_range(0.15..0.6f32);
            (centre.0 + r * a.cos(), centre.1 + r * a.sin())
        })
        .collect();
    for v in 0..n {
        for u in 0..n {
            if inside(&polygon, u as f32 + 0.5, v as f32 + 0.5) {
                let i = v * n + u;
                for (c, t) in tint.iter().enumerate() {
                    planar[c * area + i] *= t;
                }
            }
        }
    }
}

/// Whether `(x, y)` lies inside `polygon` (even-odd rule).
fn inside(polygon: &[(f32, f32)], x: f32, y: f32) -> bool {
    let mut odd = false;
    for (i, &(xa, ya)) in polygon.iter().enumerate() {
        let (xb, yb) = polygon[(i + 1) % polygon.len()];
        if (ya > y) != (yb > y) && x < xa + (y - ya) / (yb - ya) * (xb - xa) {
            odd = !odd;
        }
    }
    odd
}

/// Colour jitter, blur and noise on a planar `[3, n, n]` image in `[0, 1]`
/// whose pixels are `1 / scale` of a label pixel (blur is scaled to match).
fn photometric(planar: &mut [f32], n: usize, scale: f32, cfg: &AugmentConfig, rng: &mut impl Rng) {
    let area = n * n;
    let brightness = uniform_sym(rng, cfg.brightness);
    let contrast = 1.0 + uniform_sym(rng, cfg.contrast);
    let saturation = 1.0 + uniform_sym(rng, cfg.saturation);
    let gains = [0, 1, 2].map(|_| 1.0 + uniform_sym(rng, cfg.channel_gain));
    let mean = planar.iter().sum::<f32>() / planar.len().max(1) as f32;
    for i in 0..area {
        let rgb = [planar[i], planar[area + i], planar[2 * area + i]];
        let grey = (rgb[0] + rgb[1] + rgb[2]) / 3.0;
        for c in 0..3 {
            let s = grey + (rgb[c] - grey) * saturation;
            let s = (s - mean) * contrast + mean + brightness;
            planar[c * area + i] = (s * gains[c]).clamp(0.0, 1.0);
        }
    }
    if cfg.blur_probability > 0.0 && rng.random::<f32>() < cfg.blur_probability {
        let sigma = rng.random_range(0.3..=cfg.blur_sigma_max_px.max(0.3));
        for c in 0..3 {
            gaussian_blur(&mut planar[c * area..(c + 1) * area], n, n, sigma * scale);
        }
    }
    if cfg.noise_probability > 0.0 && rng.random::<f32>() < cfg.noise_probability {
        let sigma = rng.random_range(0.0..=cfg.noise_sigma_max);
        for x in planar.iter_mut() {
            *x = (*x + sigma * standard_normal(rng)).clamp(0.0, 1.0);
        }
    }
}

/// Separable Gaussian blur of one `width x height` plane, edges clamped.
pub fn gaussian_blur(plane: &mut [f32], width: usize, height: usize, sigma_px: f32) {
    if sigma_px <= 0.0 || width == 0 || height == 0 {
        return;
    }
    let radius = (2.0 * sigma_px).ceil() as isize;
    let mut kernel: Vec<f32> = (-radius..=radius)
        .map(|k| (-(k * k) as f32 / (2.0 * sigma_px * sigma_px)).exp())
        .collect();
    let total: f32 = kernel.iter().sum();
    for k in &mut kernel {
        *k /= total;
    }
    let mut tmp = vec![0.0f32; plane.len()];
    let clamp = |i: isize, n: usize| i.clamp(0, n as isize - 1) as usize;
    for y in 0..height {
        for x in 0..width {
            tmp[y * width + x] = kernel
                .iter()
                .enumerate()
                .map(|(j, k)| k * plane[y * width + clamp(x as isize + j as isize - radius, width)])
                .sum();
        }
    }
    for y in 0..height {
        for x in 0..width {
            plane[y * width + x] = kernel
                .iter()
                .enumerate()
                .map(|(j, k)| k * tmp[clamp(y as isize + j as isize - radius, height) * width + x])
                .sum();
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn a_crop_around_a_pixel_always_contains_it() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for (x, n, len) in [
            (0, 8, 32),
            (31, 8, 32),
            (15, 8, 32),
            (3, 32, 32),
            (20, 1, 32),
        ] {
            let mut seen_lo = usize::MAX;
            let mut seen_hi = 0;
            for _ in 0..200 {
                let o = crop_origin(Some(x), n, len, &mut rng);
                assert!(
                    o <= x && x < o + n && o + n <= len,
                    "x {x} n {n} origin {o}"
                );
                seen_lo = seen_lo.min(o);
                seen_hi = seen_hi.max(o);
            }
            // Every admissible origin is drawn, not only one.
            assert_eq!(seen_lo, (x + 1).saturating_sub(n), "x {x} n {n}");
            assert_eq!(seen_hi, x.min(len - n), "x {x} n {n}");
        }
    }

    #[test]
    fn dihedral_maps_are_bijections_and_four_turns_are_identity() {
        let n = 5;
        for turns in 0..4u8 {
            for flip in [false, true] {
                let mut seen = vec![false; n * n];
                for v in 0..n {
                    for u in 0..n {
                        let (su, sv) = dihedral_source(u, v, n, turns, flip);
                        assert!(!seen[sv * n + su]);
                        seen[sv * n + su] = true;
                    }
                }
            }
        }
        // A quarter turn moves the top-left corner to the top-right... of the source.
        assert_eq!(dihedral_source(0, 0, n, 1, false), (0, 4));
        assert_eq!(dihedral_source(2, 2, n, 3, true), (2, 2));
    }

    #[test]
    fn labels_follow_the_image_through_every_transform() {
        // Label = class of the red level, so after any geometric transform the
        // pixel's colour must still match its label.
        let img = RgbImage::from_fn(16, 12, |u, v| image::Rgb([((u + v) % 8) as u8 * 30, 0, 0]));
        let labels = LabelMap::from_fn(16, 12, |u, v| AerialClass::ALL[(u + v) % 8]);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let cfg = AugmentConfig {
            noise_probability: 0.0,
            blur_probability: 0.0,
            ..AugmentConfig::none()
        };
        let cfg = AugmentConfig {
            flip: true,
            rotate90: true,
            ..cfg
        };
        for _ in 0..20 {
            let ex = augment(&img, &labels, 8, &cfg, &mut rng);
            for (i, &l) in ex.labels.iter().enumerate() {
                let red = ((ex.planar[i] + INPUT_OFFSET) * 255.0).round() as u32;
                assert_eq!(red, l as u32 * 30);
            }
        }
    }

    #[test]
    fn a_frame_twice_the_labels_size_is_cropped_over_the_same_ground() {
        // Image pixel (x, y) of a 2x frame lies in label pixel (x / 2, y / 2),
        // and its red level says which: after any crop and orientation, each
        // 2 x 2 block of the image crop must carry its label pixel's code.
        let labels = LabelMap::from_fn(16, 12, |u, v| AerialClass::ALL[(u + 3 * v) % 8]);
        let img = RgbImage::from_fn(32, 24, |x, y| {
            let (u, v) = (x as usize / 2, y as usize / 2);
            image::Rgb([((u + 3 * v) % 8) as u8 * 30, 0, 0])
        });
        let cfg = AugmentConfig {
            flip: true,
            rotate90: true,
            ..AugmentConfig::none()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..20 {
            let ex = augment(&img, &labels, 8, &cfg, &mut rng);
            assert_eq!(ex.labels.len(), 64);
            assert_eq!(ex.planar.len(), 3 * 16 * 16);
            for v in 0..16 {
                for u in 0..16 {
                    let red = ((ex.planar[v * 16 + u] + INPUT_OFFSET) * 255.0).round() as u32;
                    assert_eq!(red, ex.labels[(v / 2) * 8 + u / 2] as u32 * 30);
                }
            }
        }
    }

    #[test]
    fn augmentation_is_deterministic_per_seed() {
        let img = RgbImage::from_fn(32, 32, |u, v| image::Rgb([u as u8 * 7, v as u8 * 5, 90]));
        let labels = LabelMap::filled(32, 32, AerialClass::Grass);
        let cfg = AugmentConfig::default();
        let a = augment(&img, &labels, 16, &cfg, &mut ChaCha8Rng::seed_from_u64(9));
        let b = augment(&img, &labels, 16, &cfg, &mut ChaCha8Rng::seed_from_u64(9));
        let c = augment(&img, &labels, 16, &cfg, &mut ChaCha8Rng::seed_from_u64(10));
        assert_eq!(a.planar, b.planar);
        assert_ne!(a.planar, c.planar);
    }

    #[test]
    fn a_shadow_darkens_part_of_the_crop_and_keeps_the_labels() {
        let img = RgbImage::from_fn(64, 64, |_, _| image::Rgb([200, 180, 160]));
        let labels = LabelMap::from_fn(64, 64, |u, v| AerialClass::ALL[(u / 8 + v / 8) % 8]);
        let cfg = AugmentConfig {
            shadow_probability: 1.0,
            shadow_light: [0.5, 0.5],
            ..AugmentConfig::none()
        };
        let plain = augment(
            &img,
            &labels,
            64,
            &AugmentConfig::none(),
            &mut ChaCha8Rng::seed_from_u64(4),
        );
        let mut darkened_somewhere = false;
        for seed in 0..10 {
            let ex = augment(
                &img,
                &labels,
                64,
                &cfg,
                &mut ChaCha8Rng::seed_from_u64(seed),
            );
            assert_eq!(ex.labels, plain.labels, "a shadow must not move labels");
            let area = 64 * 64;
            let mut dark = 0;
            for i in 0..area {
                let g = ex.planar[area + i] + INPUT_OFFSET;
                let g0 = 180.0 / 255.0;
                if (g - g0).abs() < 1e-5 {
                    continue;
                }
                // Inside: green keeps half; red a little less, blue a little more.
                assert!((g - 0.5 * g0).abs() < 1e-5, "green {g}");
                let r = ex.planar[i] + INPUT_OFFSET;
                let b = ex.planar[2 * area + i] + INPUT_OFFSET;
                assert!(r < 0.5 * 200.0 / 255.0 && b > 0.5 * 160.0 / 255.0);
                dark += 1;
            }
            // A shadow covers some of the crop but never all of it... or nothing.
            assert!(dark < area, "seed {seed}: the whole crop is dark");
            darkened_somewhere |= dark > area / 20;
        }
        assert!(darkened_somewhere);
    }

    #[test]
    fn the_polygon_test_knows_inside_from_outside() {
        let square = [(0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0)];
        assert!(inside(&square, 2.0, 2.0));
        assert!(!inside(&square, 5.0, 2.0));
        assert!(!inside(&square, 2.0, -0.5));
        let triangle = [(0.0, 0.0), (4.0, 0.0), (0.0, 4.0)];
        assert!(inside(&triangle, 1.0, 1.0));
        assert!(!inside(&triangle, 3.0, 3.0));
    }

    #[test]
    fn blur_keeps_the_mean_of_a_constant_and_smooths_a_spike() {
        let mut flat = vec![0.4f32; 49];
        gaussian_blur(&mut flat, 7, 7, 1.0);
        assert!(flat.iter().all(|&x| (x - 0.4).abs() < 1e-5));
        let mut spike = vec![0.0f32; 49];
        spike[24] = 1.0;
        gaussian_blur(&mut spike, 7, 7, 1.0);
        assert!(spike[24] < 0.3 && spike[25] > 0.05);
        assert!((spike.iter().sum::<f32>() - 1.0).abs() < 1e-4);
    }
}
