//! Deterministic hash-based value noise and fractional Brownian motion (fBm)
//! in world coordinates, so that procedural textures are stable across views
//! and runs (no global state, no time-based randomness).
//!
//! The `*_filtered` variants take the pixel footprint (in noise units) and fade
//! out octaves finer than about two footprints to their mean: a cheap form of
//! procedural anti-aliasing that keeps fine detail from turning into aliasing
//! speckle when the camera is far away.

use glam::{Vec2, Vec3};

/// Octaves whose period is below this many footprints are faded to their mean.
const FILTER_PERIODS_PER_FOOTPRINT: f32 = 2.0;

/// A 32-bit integer mixer (xor-shift / multiply rounds) with good avalanche.
#[inline(always)]
pub fn mix32(mut h: u32) -> u32 {
    h ^= h >> 16;
    h = h.wrapping_mul(0x7feb_352d);
    h ^= h >> 15;
    h = h.wrapping_mul(0x846c_a68b);
    h ^= h >> 16;
    h
}

/// Hash of a 2D lattice point and a seed.
#[inline(always)]
pub fn hash2(x: i32, y: i32, seed: u32) -> u32 {
    mix32(seed ^ (x as u32).wrapping_mul(0x8da6_b343) ^ (y as u32).wrapping_mul(0xd816_3841))
}

/// Hash of a 3D lattice point and a seed.
#[inline(always)]
pub fn hash3(x: i32, y: i32, z: i32, seed: u32) -> u32 {
    mix32(
        seed ^ (x as u32).wrapping_mul(0x8da6_b343)
            ^ (y as u32).wrapping_mul(0xd816_3841)
            ^ (z as u32).wrapping_mul(0xcb1a_b31f),
    )
}

/// Maps a hash to `[0, 1)`.
#[inline(always)]
pub fn unit(h: u32) -> f32 {
    (h >> 8) as f32 * (1.0 / 16_777_216.0)
}

/// `floor` without a libm call (the baseline x86-64 target has no SSE4.1
/// rounding instruction); exact for |x| < 2^31.
#[inline(always)]
pub fn fast_floor(x: f32) -> f32 {
    let i = x as i32 as f32;
    if i > x { i - 1.0 } else { i }
}

/// [`fast_floor`] and the same value as an `i32` (`fast_floor(x) as i32`,
/// saturating, 0 for NaN) without converting twice.
#[inline(always)]
pub fn floor_with_int(x: f32) -> (f32, i32) {
    let i = x as i32;
    let fi = i as f32;
    if fi > x {
        (fi - 1.0, i.saturating_sub(1))
    } else {
        (fi, i)
    }
}

/// `round` (half away from zero is not needed: ties go up) without libm.
#[inline(always)]
pub fn fast_round(x: f32) -> f32 {
    fast_floor(x + 0.5)
}

/// Cubic smoothstep fade used for interpolation weights.
#[inline(always)]
fn fade(t: f32) -> f32 {
    t * t * (3.0 - 2.0 * t)
}

/// [`mix32`] of four independent values, step by step across them.
#[inline(always)]
fn mix32x4(mut h: [u32; 4]) -> [u32; 4] {
    for x in &mut h {
        *x ^= *x >> 16;
    }
    for x in &mut h {
        *x = x.wrapping_mul(0x7feb_352d);
    }
    for x in &mut h {
        *x ^= *x >> 15;
    }
    for x in &mut h {
        *x = x.wrapping_mul(0x846c_a68b);
    }
    for x in &mut h {
        *x ^= *x >> 16;
    }
    h
}

/// [`unit`] of four hashes (`h >> 8` fits an `i32`, so the conversion is
/// the same and cheaper).
#[inline(always)]
fn unit4(h: [u32; 4]) -> [f32; 4] {
    h.map(|h| (h >> 8) as i32 as f32 * (1.0 / 16_777_216.0))
}

/// 2D value noise in `[0, 1]`, lattice period 1.
#[inline]
pub fn value2(p: Vec2, seed: u32) -> f32 {
    let (fx, ix) = floor_with_int(p.x);
    let (fy, iy) = floor_with_int(p.y);
    let tx = fade(p.x - fx);
    let ty = fade(p.y - fy);
    // The four corner hashes, `hash2(ix + i, iy + j, seed)`, at once.
    let x0 = (ix as u32).wrapping_mul(0x8da6_b343);
    let x1 = x0.wrapping_add(0x8da6_b343);
    let y0 = (iy as u32).wrapping_mul(0xd816_3841);
    let y1 = y0.wrapping_add(0xd816_3841);
    let [a, b, c, d] = unit4(mix32x4([
        seed ^ x0 ^ y0,
        seed ^ x1 ^ y0,
        seed ^ x0 ^ y1,
        seed ^ x1 ^ y1,
    ]));
    let ab = a + (b - a) * tx;
    let cd = c + (d - c) * tx;
    ab + (cd - ab) * ty
}

/// 3D value noise in `[0, 1]`, lattice period 1.
#[inline]
pub fn value3(p: Vec3, seed: u32) -> f32 {
    let (fx, ix) = floor_with_int(p.x);
    let (fy, iy) = floor_with_int(p.y);
    let (fz, iz) = floor_with_int(p.z);
    let t = p - Vec3::new(fx, fy, fz);
    let (tx, ty, tz) = (fade(t.x), fade(t.y), fade(t.z));
    let lerp = |a: f32, b: f32, t: f32| a + (b - a) * t;
    let h = |dx: i32, dy: i32, dz: i32| unit(hash3(ix + dx, iy + dy, iz + dz, seed));
    let x00 = lerp(h(0, 0, 0), h(1, 0, 0), tx);
    let x10 = lerp(h(0, 1, 0), h(1, 1, 0), tx);
    let x01 = lerp(h(0, 0, 1), h(1, 0, 1), tx);
    let x11 = lerp(h(0, 1, 1), h(1, 1, 1), tx);
    lerp(lerp(x00, x10, ty), lerp(x01, x11, ty), tz)
}

/// Weight of an octave of the given period under a pixel footprint (both in
/// the same units): 1 when the period spans many footprints, 0 when it is
/// below [`FILTER_PERIODS_PER_FOOTPRINT`] footprints.
#[inline(always)]
pub fn octave_weight(period: f32, footprint: f32) -> f32 {
    let r = period / (footprint * FILTER_PERIODS_PER_FOOTPRINT).max(1e-6);
    ((r - 1.0) * 1.0).clamp(0.0, 1.0)
}

/// 2D fBm in `[0, 1]` with `octaves` octaves (gain 1/2, lacunarity 2), the
/// octaves finer than the footprint (noise units) faded to the mean.
#[inline]
pub fn fbm2_filtered(p: Vec2, octaves: u32, footprint: f32, seed: u32) -> f32 {
    fbm_filtered(octaves, footprint, seed, |freq, s| value2(p * freq, s))
}

/// 3D fBm in `[0, 1]`, filtered like [`fbm2_filtered`].
#[inline]
pub fn fbm3_filtered(p: Vec3, octaves: u32, footprint: f32, seed: u32) -> f32 {
    fbm_filtered(octaves, footprint, seed, |freq, s| value3(p * freq, s))
}

/// The octave sum of [`fbm2_filtered`] and [`fbm3_filtered`]: `noise(freq,
/// octave_seed)` is the value noise at the point scaled by `freq`.
#[inline(always)]
fn fbm_filtered(octaves: u32, footprint: f32, seed: u32, noise: impl Fn(f32, u32) -> f32) -> f32 {
    let mut sum = 0.0;
    let mut norm = 0.0;
    let mut amp = 1.0;
    let mut freq = 1.0;
    for i in 0..octaves {
        let w = octave_weight(1.0 / freq, footprint);
        let n = if w > 0.0 {
            noise(freq, seed.wrapping_add(i.wrapping_mul(0x9e37_79b9)))
        } else {
            0.5
        };
        sum += amp * (0.5 + (n - 0.5) * w);
        norm += amp;
        amp *= 0.5;
        freq *= 2.0;
    }
    sum / norm
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn noise_is_in_range_deterministic_and_continuous() {
        let mut prev = value2(Vec2::new(0.0, 0.3), 7);
        for i in 0..2000 {
            let p = Vec2::new(i as f32 * 0.01, 0.3);
            let n = value2(p, 7);
            assert!((0.0..=1.0).contains(&n));
            assert_eq!(n, value2(p, 7));
            // Continuity: tiny steps give tiny changes.
            assert!((n - prev).abs() < 0.05, "jump at {p:?}");
            prev = n;
            let m = value3(Vec3::new(p.x, -p.x, 2.0 * p.x), 3);
            assert!((0.0..=1.0).contains(&m));
        }
        assert_ne!(
            value2(Vec2::new(0.5, 0.5), 1),
            value2(Vec2::new(0.5, 0.5), 2)
        );
    }

    #[test]
    fn fast_floor_matches_floor() {
        for i in -2000..2000 {
            let x = i as f32 * 0.0137;
            assert_eq!(fast_floor(x), x.floor(), "{x}");
            assert_eq!(fast_round(x + 0.3), (x + 0.3 + 0.5).floor());
        }
        for x in [
            -1.0,
            0.0,
            -0.0,
            2.5,
            -2.5,
            3e9,
            -3e9,
            -2_147_483_648.0,
            2_147_483_520.0,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ] {
            let (f, i) = floor_with_int(x);
            assert_eq!(f.to_bits(), fast_floor(x).to_bits(), "{x}");
            assert_eq!(i, fast_floor(x) as i32, "{x}");
        }
        assert_eq!(fast_floor(-1.0), -1.0);
        assert_eq!(fast_floor(3.0), 3.0);
    }

    #[test]
    fn value2_is_the_bilinear_blend_of_the_corner_hashes() {
        let reference = |p: Vec2, seed: u32| {
            let (fx, fy) = (fast_floor(p.x), fast_floor(p.y));
            let (ix, iy) = (fx as i32, fy as i32);
            let (tx, ty) = (fade(p.x - fx), fade(p.y - fy));
            let a = unit(hash2(ix, iy, seed));
            let b = unit(hash2(ix.wrapping_add(1), iy, seed));
            let c = unit(hash2(ix, iy.wrapping_add(1), seed));
            let d = unit(hash2(ix.wrapping_add(1), iy.wrapping_add(1), seed));
            let ab = a + (b - a) * tx;
            let cd = c + (d - c) * tx;
            ab + (cd - ab) * ty
        };
        for i in 0..5000u32 {
            let h = mix32(i);
            let scale = [0.01, 1.0, 100.0, 1e6, 3e9][(i % 5) as usize];
            let p = Vec2::new((unit(h) - 0.5) * scale, (unit(mix32(h ^ 1)) - 0.5) * scale);
            let seed = mix32(h ^ 2);
            assert_eq!(
                value2(p, seed).to_bits(),
                reference(p, seed).to_bits(),
                "{p}"
            );
        }
    }

    #[test]
    fn lattice_values_are_hashes() {
        assert_eq!(value2(Vec2::new(3.0, -4.0), 9), unit(hash2(3, -4, 9)));
    }

    #[test]
    fn filtering_fades_fine_octaves_to_the_mean() {
        // With a huge footprint every octave is faded: the result is the mean.
        let v = fbm2_filtered(Vec2::new(1.3, 2.7), 4, 100.0, 5);
        assert!((v - 0.5).abs() < 1e-6);
        // With a tiny footprint it is the unfiltered fBm (varies).
        let a = fbm2_filtered(Vec2::new(1.3, 2.7), 4, 1e-4, 5);
        let b = fbm2_filtered(Vec2::new(8.1, 0.2), 4, 1e-4, 5);
        assert_ne!(a, b);
        assert_eq!(octave_weight(10.0, 1.0), 1.0);
        assert_eq!(octave_weight(1.0, 1.0), 0.0);
    }
}
