//! Lighting and the camera response: what a [`SurfaceLook`] sends toward
//! the eye, and how the camera turns that radiance into 8-bit sRGB.
//!
//! Shading is Lambert for the sun (with cast shadows, computed by the caller)
//! plus a hemispherical sky term, a Blinn-Phong highlight for glossy
//! materials, exposure, a soft shoulder tone curve and sRGB encoding.

use super::shade::SurfaceLook;
use crate::geometry::Lighting;
use glam::Vec3;
use std::sync::LazyLock;

/// Linear radiance below which the tone curve is the identity.
const TONE_SHOULDER_START: f32 = 0.8;
/// Width of the soft shoulder above [`TONE_SHOULDER_START`].
const TONE_SHOULDER_WIDTH: f32 = 0.2;
/// Ambient sky light reaching a downward-facing surface, relative to an upward one.
const SKY_FLOOR_FRACTION: f32 = 0.35;

/// Precomputed lighting of a scene.
#[derive(Debug, Clone, Copy)]
pub struct Light {
    /// Unit vector toward the sun.
    pub to_sun: Vec3,
    /// Sun irradiance (linear RGB, intensity x colour).
    pub sun: Vec3,
    /// Sky irradiance (linear RGB, intensity x colour).
    pub sky: Vec3,
    /// Exposure multiplier.
    pub exposure: f32,
    /// Whether the sun is above the horizon.
    pub sun_up: bool,
}

impl Light {
    /// From the scene's [`Lighting`] (non-finite values fall back to defaults).
    pub fn new(l: &Lighting) -> Light {
        let d = Lighting::default();
        let fin = |x: f32, dflt: f32| if x.is_finite() { x } else { dflt };
        let col = |c: [f32; 3], dflt: [f32; 3]| {
            Vec3::new(fin(c[0], dflt[0]), fin(c[1], dflt[1]), fin(c[2], dflt[2])).max(Vec3::ZERO)
        };
        let to_sun = l.to_sun();
        let to_sun = if to_sun.is_finite() {
            to_sun
        } else {
            d.to_sun()
        };
        Light {
            to_sun,
            sun: col(l.sun_color, d.sun_color) * fin(l.sun_intensity, d.sun_intensity).max(0.0),
            sky: col(l.sky_color, d.sky_color)
                * fin(l.ambient_intensity, d.ambient_intensity).max(0.0),
            exposure: fin(l.exposure, d.exposure).max(0.0),
            sun_up: to_sun.z > 0.0,
        }
    }

    /// Linear radiance leaving a surface point toward the eye.
    /// `sun_visibility` is the fraction of the sun not blocked (shadow rays).
    pub fn radiance(&self, look: &SurfaceLook, to_eye: Vec3, sun_visibility: f32) -> Vec3 {
        let n = look.normal;
        let ndl = n.dot(self.to_sun).max(0.0) * sun_visibility;
        // From the floor fraction facing down to 1 facing up.
        let up = 0.5 + 0.5 * n.z;
        let sky_w = (SKY_FLOOR_FRACTION + (1.0 - SKY_FLOOR_FRACTION) * up) * look.occlusion;
        let mut c = look.albedo * (self.sun * ndl + self.sky * sky_w);
        if look.specular > 0.0 {
            let h = (self.to_sun + to_eye).normalize_or(n);
            let nh = n.dot(h).max(0.0);
            let spec = look.specular * nh.powf(look.shininess) * sun_visibility;
            // Fresnel-weighted sky reflection (Schlick, F0 = 0.04).
            let ndv = n.dot(to_eye).clamp(0.0, 1.0);
            let fres = 0.04 + 0.96 * (1.0 - ndv).powi(5);
            c += self.sun * spec * (ndl > 0.0) as u32 as f32
                + self.sky * (0.35 * fres * look.specular);
        }
        c * self.exposure
    }

    /// Radiance of the sky seen along `dir` (for rays that hit nothing).
    pub fn sky_radiance(&self, dir: Vec3) -> Vec3 {
        let up = dir.z.clamp(-1.0, 1.0);
        let horizon = Vec3::new(0.78, 0.84, 0.92);
        let zenith = Vec3::new(0.32, 0.5, 0.85);
        let t = up.max(0.0).sqrt();
        let base = horizon.lerp(zenith, t);
        let glow = dir.dot(self.to_sun).max(0.0).powi(32) * 0.6;
        (base * (self.sky * 2.2) + self.sun * glow) * self.exposure
    }
}

/// Soft-shoulder tone curve (identity below [`TONE_SHOULDER_START`]).
#[inline]
pub fn tone(x: f32) -> f32 {
    if x <= TONE_SHOULDER_START {
        x.max(0.0)
    } else {
        TONE_SHOULDER_START
            + TONE_SHOULDER_WIDTH * (1.0 - (-(x - TONE_SHOULDER_START) / TONE_SHOULDER_WIDTH).exp())
    }
}

/// Entries of the tone-mapped-linear -> sRGB table (error below half a level).
const SRGB_LUT_SIZE: usize = 8192;

/// Linear 0..1 -> 8-bit sRGB, tabulated (the exact `powf` per channel per
/// pixel was 5 % of a frame).
static SRGB_LUT: LazyLock<[u8; SRGB_LUT_SIZE]> = LazyLock::new(|| {
    std::array::from_fn(|i| linear_to_srgb8(i as f32 / (SRGB_LUT_SIZE - 1) as f32))
});

/// Linear 0..1 to 8-bit sRGB via the table.
#[inline]
pub fn linear_to_srgb8_fast(x: f32) -> u8 {
    // In 0.5..=8191.5 (0 for NaN), so the `i32` conversion is the same as a
    // `usize` one, and cheaper.
    let i = (x.clamp(0.0, 1.0) * (SRGB_LUT_SIZE - 1) as f32 + 0.5) as i32 as usize;
    SRGB_LUT[i.min(SRGB_LUT_SIZE - 1)]
}

/// Linear (0..1) to 8-bit sRGB (exact formula).
#[inline]
pub fn linear_to_srgb8(x: f32) -> u8 {
    let x = x.clamp(0.0, 1.0);
    let s = if x <= 0.003_130_8 {
        12.92 * x
    } else {
        1.055 * x.powf(1.0 / 2.4) - 0.055
    };
    (s * 255.0 + 0.5) as u8
}

/// Camera colour response: saturation kept (aerial cameras render muted
/// colours; the scene albedos are a little vivid for them).
const CAMERA_SATURATION: f32 = 0.82;
/// Camera exposure on top of the scene's own.
const CAMERA_EXPOSURE: f32 = 0.92;

/// Applies the camera response, tone-maps and encodes a linear radiance.
#[inline]
pub fn encode(c: Vec3) -> [u8; 3] {
    let c = c * CAMERA_EXPOSURE;
    let luma = c.dot(Vec3::new(0.2126, 0.7152, 0.0722));
    let c = (Vec3::splat(luma) + (c - Vec3::splat(luma)) * CAMERA_SATURATION).max(Vec3::ZERO);
    [
        linear_to_srgb8_fast(tone(c.x)),
        linear_to_srgb8_fast(tone(c.y)),
        linear_to_srgb8_fast(tone(c.z)),
    ]
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn tone_curve_is_monotone_continuous_and_bounded() {
        let mut prev = -1.0;
        for i in 0..1000 {
            let x = i as f32 * 0.01;
            let y = tone(x);
            assert!(y >= prev && y <= TONE_SHOULDER_START + TONE_SHOULDER_WIDTH);
            prev = y;
        }
        assert!((tone(TONE_SHOULDER_START + 1e-4) - TONE_SHOULDER_START).abs() < 1e-3);
        assert_eq!(linear_to_srgb8(0.0), 0);
        assert_eq!(linear_to_srgb8(1.0), 255);
        assert_eq!(linear_to_srgb8(0.18), 118); // 18 % grey -> sRGB 0.461
        for i in 0..=1000 {
            let x = i as f32 / 1000.0;
            let d = linear_to_srgb8(x) as i32 - linear_to_srgb8_fast(x) as i32;
            assert!(d.abs() <= 1, "{x}");
        }
    }

    #[test]
    fn shadowed_surfaces_are_darker() {
        let light = Light::new(&Lighting::default());
        let look = SurfaceLook {
            albedo: Vec3::splat(0.3),
            normal: Vec3::Z,
            specular: 0.0,
            shininess: 1.0,
            occlusion: 1.0,
        };
        let sun = light.radiance(&look, Vec3::Z, 1.0);
        let shade = light.radiance(&look, Vec3::Z, 0.0);
        assert!(sun.x > 2.0 * shade.x && shade.x > 0.0);
    }
}
