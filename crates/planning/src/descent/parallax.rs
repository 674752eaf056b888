//! What stands up near the nadir, from two down images taken at two heights
//! on the way down (depth from the descent's own motion).
//!
//! A point on the ground at offset `g` from the nadir is drawn at
//! `c + f g / h`; a point standing `z` up is drawn at `c + f g / (h - z)`. As
//! the drone descends from `h1` to `h2` the ground grows by `h1 / h2` and a
//! car's roof by `(h1 - z) / (h2 - z)`, more: the two images agree on the
//! ground under one scaling and on the car under another. This sweeps a few
//! heights (a plane sweep, as in multi-view stereo): for each pixel near the
//! nadir of the lower image, the height whose mapping into the higher image
//! matches its patch best. It needs no labels, so it sees what the segmenter
//! cannot (a black car on black asphalt), and no depth sensor.
//!
//! The lateral motion between the images is the odometry's plus the wind's
//! unseen push: the push is found first, as the shift that best matches the
//! ground over the whole disc. Both cameras look straight down (a hovering
//! or slowly descending multirotor keeps its camera level).

use doorstep_core::{Intrinsics, RgbImage, Vec2};

/// Of a standing pixel's 8 grid neighbours, how many must stand too.
const MIN_STANDING_NEIGHBOURS: usize = 3;

/// Parameters of [`standing_clearance`].
#[derive(Debug, Clone, PartialEq)]
pub struct ParallaxConfig {
    /// Heights above the ground swept, besides the ground itself (m).
    pub heights_m: Vec<f32>,
    /// Radius around the lower image's nadir that is examined (m).
    pub radius_m: f32,
    /// The unseen lateral push searched for, at most (m).
    pub max_push_m: f32,
    /// Half size of the compared patches (pixels of the lower image).
    pub patch_half_px: usize,
    /// A pixel stands up when its best height's patch error is under this
    /// fraction of the ground's (and at least [`Self::min_error_drop`] lower).
    pub max_error_ratio: f32,
    /// ... and lower than the ground's by at least this (mean squared grey
    /// level difference per pixel, 0-255 scale): flat patches say nothing.
    pub min_error_drop: f32,
    /// A standing part counts only with at least this many such pixels (the
    /// rest is texture noise).
    pub min_pixels: usize,
    /// A height is judged at a pixel only where its mapping and the ground's
    /// lie at least this far apart in the upper image, the push aside
    /// (pixels). Near the nadir every height maps like the ground but for
    /// the push term, so a push found a fraction of a pixel off would be
    /// fitted by a height there; this keeps the sweep where heights differ.
    pub min_separation_px: f32,
}

impl Default for ParallaxConfig {
    fn default() -> Self {
        Self {
            heights_m: vec![0.5, 1.0, 1.5, 2.0],
            radius_m: 1.8,
            max_push_m: 0.3,
            patch_half_px: 3,
            max_error_ratio: 0.5,
            min_error_drop: 60.0,
            min_pixels: 40,
            min_separation_px: 2.0,
        }
    }
}

/// Two down images and their heights above the ground (the range finder's).
#[derive(Debug, Clone, Copy)]
pub struct DescentPair<'a> {
    /// The image taken higher up.
    pub upper: &'a RgbImage,
    /// Its height above the ground (m).
    pub upper_height_m: f32,
    /// The image taken lower down.
    pub lower: &'a RgbImage,
    /// Its height above the ground (m).
    pub lower_height_m: f32,
    /// The intrinsics of both (the same camera).
    pub intrinsics: Intrinsics,
    /// Where the lower camera is relative to the upper one, as the odometry
    /// says, along the image's u and v axes (m).
    pub odometry_shift_m: Vec2,
}

/// What [`standing_clearance`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StandingClearance {
    /// Ground distance from the lower image's nadir to the nearest pixel that
    /// stands up (m); `None` when nothing within the radius does.
    pub nearest_m: Option<f32>,
    /// How many pixels stand up within the radius.
    pub standing_px: usize,
    /// The unseen push found between the two images (m, image axes).
    pub push_m: Vec2,
}

/// A grey image, for the patch comparisons.
struct Grey {
    w: usize,
    h: usize,
    px: Vec<f32>,
}

impl Grey {
    fn new(img: &RgbImage) -> Self {
        let (w, h) = (img.width() as usize, img.height() as usize);
        let px = img
            .pixels()
            .map(|p| 0.299 * p.0[0] as f32 + 0.587 * p.0[1] as f32 + 0.114 * p.0[2] as f32)
            .collect();
        Self { w, h, px }
    }

    fn at(&self, u: usize, v: usize) -> f32 {
        self.px.get(v * self.w + u).copied().unwrap_or(0.0)
    }

    /// Bilinear sample at continuous pixel coordinates; `None` outside.
    fn sample(&self, x: f32, y: f32) -> Option<f32> {
        let (x, y) = (x - 0.5, y - 0.5);
        if !(x >= 0.0 && y >= 0.0 && x < (self.w - 1) as f32 && y < (self.h - 1) as f32) {
            return None;
        }
        let (x0, y0) = (x as usize, y as usize);
        let (fx, fy) = (x - x0 as f32, y - y0 as f32);
        let a = self.at(x0, y0) * (1.0 - fx) + self.at(x0 + 1, y0) * fx;
        let b = self.at(x0, y0 + 1) * (1.0 - fx) + self.at(x0 + 1, y0 + 1) * fx;
        Some(a * (1.0 - fy) + b * fy)
    }
}

/// Where pixel `(u, v)` of the lower image falls in the upper one if it
/// shows a point `z` above the ground, the lower camera `t` (m, image axes)
/// from the upper.
fn map_to_upper(pair: &DescentPair<'_>, u: f32, v: f32, z: f32, t: Vec2) -> Option<(f32, f32)> {
    let k = &pair.intrinsics;
    let (h1, h2) = (pair.upper_height_m - z, pair.lower_height_m - z);
    if !(h1 > 0.0 && h2 > 0.0) {
        return None;
    }
    let g = Vec2::new((u - k.cx) * h2 / k.fx, (v - k.cy) * h2 / k.fy) + t;
    Some((k.cx + k.fx * g.x / h1, k.cy + k.fy * g.y / h1))
}

/// How far apart height `z` and the ground map pixel `(u, v)` of the lower
/// image into the upper one, the push aside (pixels): the part of the
/// parallax a push error cannot imitate.
fn separation_px(pair: &DescentPair<'_>, (u, v): (usize, usize), z: f32) -> f32 {
    let (x, y) = (u as f32 + 0.5, v as f32 + 0.5);
    match (
        map_to_upper(pair, x, y, 0.0, Vec2::ZERO),
        map_to_upper(pair, x, y, z, Vec2::ZERO),
    ) {
        (Some(a), Some(b)) => ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt(),
        _ => 0.0,
    }
}

/// Mean squared difference of the patch around `(u, v)` of the lower image
/// and its mapping into the upper one; `None` where the mapping leaves it.
fn patch_error(
    pair: &DescentPair<'_>,
    lower: &Grey,
    upper: &Grey,
    (u, v): (usize, usize),
    z: f32,
    t: Vec2,
    half: usize,
) -> Option<f32> {
    let mut sum = 0.0;
    let mut n = 0.0;
    for dv in 0..=2 * half {
        for du in 0..=2 * half {
            let (x, y) = ((u + du).checked_sub(half)?, (v + dv).checked_sub(half)?);
            if x >= lower.w || y >= lower.h {
                return None;
            }
            let (mx, my) = map_to_upper(pair, x as f32 + 0.5, y as f32 + 0.5, z, t)?;
            let d = lower.at(x, y) - upper.sample(mx, my)?;
            sum += d * d;
            n += 1.0;
        }
    }
    (n > 0.0).then(|| sum / n)
}

/// The nearest thing standing up near the lower image's nadir (see the
/// module docs). `None` when the pair is unusable (heights not positive,
/// the lower not below the upper, images of different sizes).
pub fn standing_clearance(
    pair: &DescentPair<'_>,
    config: &ParallaxConfig,
) -> Option<StandingClearance> {
    let k = &pair.intrinsics;
    let (h1, h2) = (pair.upper_height_m, pair.lower_height_m);
    let usable = h1.is_finite()
        && h2.is_finite()
        && h2 > 0.0
        && h1 > h2
        && pair.upper.dimensions() == pair.lower.dimensions()
        && k.fx > 0.0
        && k.fy > 0.0;
    if !usable {
        return None;
    }
    let (upper, lower) = (Grey::new(pair.upper), Grey::new(pair.lower));
    let m_per_px = h2 / k.fx;
    let r_px = (config.radius_m / m_per_px).ceil() as i64;
    let (cu, cv) = (k.cx as i64, k.cy as i64);
    // Pixels of the disc, on a grid (every other pixel: patches overlap).
    let step = 2;
    let disc: Vec<(usize, usize)> = (-r_px..=r_px)
        .step_by(step)
        .flat_map(|dv| (-r_px..=r_px).step_by(step).map(move |du| (du, dv)))
        .filter(|(du, dv)| du * du + dv * dv <= r_px * r_px)
        .filter_map(|(du, dv)| {
            let (u, v) = (cu + du, cv + dv);
            (u >= 0 && v >= 0 && (u as usize) < lower.w && (v as usize) < lower.h)
                .then_some((u as usize, v as usize))
        })
        .collect();
    let half = config.patch_half_px;
    // The unseen push: the shift that best matches the disc as ground.
    let ground_error = |t: Vec2| -> f32 {
        let errs: Vec<f32> = disc
            .iter()
            .step_by(7)
            .filter_map(|&p| patch_error(pair, &lower, &upper, p, 0.0, t, 1))
            .collect();
        if errs.is_empty() {
            f32::INFINITY
        } else {
            errs.iter().sum::<f32>() / errs.len() as f32
        }
    };
    let upper_m_per_px = h1 / k.fx;
    let n = (config.max_push_m / upper_m_per_px).ceil().max(0.0) as i32;
    let mut push = Vec2::ZERO;
    let mut best = f32::INFINITY;
    for j in -n..=n {
        for i in -n..=n {
            let d = Vec2::new(i as f32, j as f32) * upper_m_per_px;
            if d.length() > config.max_push_m + upper_m_per_px {
                continue;
            }
            let e = ground_error(pair.odometry_shift_m + d);
            if e < best {
                best = e;
                push = d;
            }
        }
    }
    // The push to a quarter of an upper pixel around the whole-pixel best.
    let (coarse, quarter) = (push, upper_m_per_px / 4.0);
    for j in -3..=3 {
        for i in -3..=3 {
            let d = coarse + Vec2::new(i as f32, j as f32) * quarter;
            let e = ground_error(pair.odometry_shift_m + d);
            if e < best {
                best = e;
                push = d;
            }
        }
    }
    let t = pair.odometry_shift_m + push;
    // Per grid pixel: the height that matches best, where it stands up.
    let mut standing: std::collections::HashMap<(usize, usize), f32> = Default::default();
    for &(u, v) in &disc {
        let Some(e0) = patch_error(pair, &lower, &upper, (u, v), 0.0, t, half) else {
            continue;
        };
        let up = config
            .heights_m
            .iter()
            .filter(|z| **z < h2 - 0.5)
            .filter(|&&z| separation_px(pair, (u, v), z) >= config.min_separation_px)
            .filter_map(|&z| patch_error(pair, &lower, &upper, (u, v), z, t, half).map(|e| (e, z)))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        if let Some((e, z)) = up
            && e < e0 * config.max_error_ratio
            && e0 - e >= config.min_error_drop
        {
            standing.insert((u, v), z);
        }
    }
    // A standing pixel counts where enough of its grid neighbours stand too:
    // a lone one is a patch that matched by chance.
    let supported = |u: usize, v: usize| -> bool {
        let mut n = 0;
        for dv in [-(step as i64), 0, step as i64] {
            for du in [-(step as i64), 0, step as i64] {
                let (x, y) = (u as i64 + du, v as i64 + dv);
                if (du, dv) != (0, 0)
                    && x >= 0
                    && y >= 0
                    && standing.contains_key(&(x as usize, y as usize))
                {
                    n += 1;
                }
            }
        }
        n >= MIN_STANDING_NEIGHBOURS
    };
    let kept: Vec<((usize, usize), f32)> = standing
        .iter()
        .filter(|((u, v), _)| supported(*u, *v))
        .map(|(p, z)| (*p, *z))
        .collect();
    let mut nearest: Option<f32> = None;
    if kept.len() * step * step >= config.min_pixels {
        for ((u, v), z) in &kept {
            // The point is `z` up: its horizontal offset is along its ray.
            let g = Vec2::new(
                (*u as f32 + 0.5 - k.cx) * (h2 - z) / k.fx,
                (*v as f32 + 0.5 - k.cy) * (h2 - z) / k.fy,
            );
            let d = g.length();
            nearest = Some(nearest.map_or(d, |n| n.min(d)));
        }
    }
    Some(StandingClearance {
        nearest_m: nearest,
        standing_px: kept.len() * step * step,
        push_m: push,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A textured ground (deterministic noise) with a box of height `z_box`
    /// whose roof carries its own texture, seen straight down from `h` by a
    /// 90 deg, 256 px camera at lateral position `cam` (m).
    fn render(h: f32, cam: Vec2, box_lo: Vec2, box_hi: Vec2, z_box: f32) -> RgbImage {
        let k = Intrinsics::from_hfov(256, 256, 90f32.to_radians());
        let tex = |x: f32, y: f32, salt: u32| -> u8 {
            let (i, j) = ((x * 20.0).floor() as i32, (y * 20.0).floor() as i32);
            let mut s =
                (i as u32).wrapping_mul(73856093) ^ (j as u32).wrapping_mul(19349663) ^ salt;
            s ^= s >> 13;
            s = s.wrapping_mul(0x5bd1e995);
            s ^= s >> 15;
            60 + (s % 120) as u8
        };
        let mut raw = Vec::with_capacity(256 * 256 * 3);
        for v in 0..256 {
            for u in 0..256 {
                let d = Vec2::new(
                    (u as f32 + 0.5 - k.cx) / k.fx,
                    (v as f32 + 0.5 - k.cy) / k.fy,
                );
                // The box's roof first (it hides the ground behind it).
                let on_roof = cam + d * (h - z_box);
                let g = if on_roof.cmpge(box_lo).all() && on_roof.cmple(box_hi).all() {
                    tex(on_roof.x, on_roof.y, 7)
                } else {
                    let ground = cam + d * h;
                    tex(ground.x, ground.y, 0)
                };
                raw.extend_from_slice(&[g, g, g]);
            }
        }
        RgbImage::from_raw(256, 256, raw).unwrap_or_default()
    }

    fn pair<'a>(upper: &'a RgbImage, lower: &'a RgbImage, h1: f32, h2: f32) -> DescentPair<'a> {
        DescentPair {
            upper,
            upper_height_m: h1,
            lower,
            lower_height_m: h2,
            intrinsics: Intrinsics::from_hfov(256, 256, 90f32.to_radians()),
            odometry_shift_m: Vec2::ZERO,
        }
    }

    #[test]
    fn a_box_beside_the_nadir_stands_up_and_flat_ground_does_not() {
        let lo = Vec2::new(0.6, -1.0);
        let hi = Vec2::new(2.5, 1.0);
        // The wind pushes the drone 0.15 m between the images, unseen.
        let push = Vec2::new(0.0, 0.15);
        let upper = render(6.0, Vec2::ZERO, lo, hi, 1.5);
        let lower = render(4.0, push, lo, hi, 1.5);
        let c = standing_clearance(&pair(&upper, &lower, 6.0, 4.0), &ParallaxConfig::default())
            .expect("a usable pair");
        let near = c.nearest_m.expect("the box is seen standing");
        assert!(
            (near - 0.6).abs() < 0.25,
            "nearest {near} m, the box's edge is 0.6 m off"
        );
        assert!((c.push_m - push).length() < 0.05, "push {:?}", c.push_m);
        // No box: nothing stands.
        let upper = render(6.0, Vec2::ZERO, lo, lo, 0.0);
        let lower = render(4.0, push, lo, lo, 0.0);
        let c = standing_clearance(&pair(&upper, &lower, 6.0, 4.0), &ParallaxConfig::default())
            .expect("a usable pair");
        assert_eq!(c.nearest_m, None, "{c:?}");
    }

    #[test]
    fn flat_ground_stands_nowhere_whatever_fraction_of_a_pixel_the_push_is() {
        // Pushes a fraction of an upper pixel (6 m / 128 px) off the grid,
        // up to the search's bound, in several directions.
        let px = 6.0 / 128.0;
        for (i, push) in [
            Vec2::new(0.5, 0.5) * px,
            Vec2::new(-2.5, 1.5) * px,
            Vec2::new(3.4, -0.6) * px,
            Vec2::new(0.3, 5.5) * px,
            Vec2::new(-4.5, -3.5) * px,
        ]
        .into_iter()
        .enumerate()
        {
            let nothing = Vec2::splat(100.0);
            let upper = render(6.0, Vec2::ZERO, nothing, nothing, 0.0);
            let lower = render(4.0, push, nothing, nothing, 0.0);
            let c = standing_clearance(&pair(&upper, &lower, 6.0, 4.0), &ParallaxConfig::default())
                .expect("a usable pair");
            assert_eq!(c.nearest_m, None, "push {i} {push:?}: {c:?}");
        }
    }

    #[test]
    fn unusable_pairs_are_refused() {
        let a = RgbImage::new(64, 64);
        let b = RgbImage::new(32, 32);
        let cfg = ParallaxConfig::default();
        assert!(standing_clearance(&pair(&a, &a, 4.0, 6.0), &cfg).is_none());
        assert!(standing_clearance(&pair(&a, &b, 6.0, 4.0), &cfg).is_none());
        assert!(standing_clearance(&pair(&a, &a, f32::NAN, 4.0), &cfg).is_none());
    }
}
