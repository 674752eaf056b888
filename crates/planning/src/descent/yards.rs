//! Front/back categorisation of grass pixels (paper Eqs. 3-5).
//!
//! For every grass pixel `g_i` the paper computes the angle between it and the
//! front vector (Eq. 3), normalises it to `(-pi, pi]` (Eq. 4) and calls the pixel
//! front when the angle lies in `[-pi/2, pi/2]`, back otherwise (Eq. 5).
//!
//! Eq. 3 as printed, `theta_i = atan2(g_iy, g_ix) - atan2(v_fy, v_fx)`, measures
//! the pixel's direction from the *image origin* (the top-left corner), which
//! says nothing about which side of the house the pixel is on. The geometry needs
//! the direction from the house: we use `g_i - c_roof`,
//! `theta_i = atan2(g_iy - c_roof,y, g_ix - c_roof,x) - atan2(v_fy, v_fx)`.
//! The result is the same as the sign of `(g_i - c_roof) . v_front`; we keep the
//! paper's angle form and test the equivalence.

use super::mask::PixelMask;
use doorstep_core::{AerialClass, LabelMap};
use glam::Vec2;
use std::f32::consts::{FRAC_PI_2, PI, TAU};

/// Eq. 4: brings an angle from `(-2 pi, 2 pi)` into `(-pi, pi]`.
pub fn normalize_angle_eq4(theta_rad: f32) -> f32 {
    if theta_rad > PI {
        theta_rad - TAU
    } else if theta_rad <= -PI {
        theta_rad + TAU
    } else {
        theta_rad
    }
}

/// Eqs. 3 and 4: the normalised angle between the direction from the roof
/// centroid to grass pixel `g_px` and the front vector (see the module docs for
/// why the angle is measured from the roof centroid, not the image origin).
pub fn grass_angle_eq3(g_px: Vec2, roof_centroid_px: Vec2, front_px: Vec2) -> f32 {
    let d = g_px - roof_centroid_px;
    normalize_angle_eq4(d.y.atan2(d.x) - front_px.y.atan2(front_px.x))
}

/// Eq. 5: front when `-pi/2 <= theta <= pi/2`, back otherwise.
pub fn is_front_eq5(theta_rad: f32) -> bool {
    (-FRAC_PI_2..=FRAC_PI_2).contains(&theta_rad)
}

/// Grass pixels split into the front and the back of the house.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct YardSplit {
    /// Grass pixels in front (Eq. 5).
    pub front: PixelMask,
    /// Grass pixels behind.
    pub back: PixelMask,
}

/// Splits every grass pixel of `labels` by Eqs. 3-5 around `roof_centroid_px`.
pub fn split_grass(labels: &LabelMap, roof_centroid_px: Vec2, front_px: Vec2) -> YardSplit {
    let (w, h) = (labels.width(), labels.height());
    let mut front = PixelMask::new(w, h);
    let mut back = PixelMask::new(w, h);
    for v in 0..h {
        for u in 0..w {
            if labels.get(u, v) != Some(AerialClass::Grass) {
                continue;
            }
            let g = Vec2::new(u as f32 + 0.5, v as f32 + 0.5);
            if is_front_eq5(grass_angle_eq3(g, roof_centroid_px, front_px)) {
                front.set(u, v, true);
            } else {
                back.set(u, v, true);
            }
        }
    }
    YardSplit { front, back }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn eq4_normalises_into_the_half_open_interval() {
        assert_eq!(normalize_angle_eq4(PI), PI);
        assert!((normalize_angle_eq4(-PI) - PI).abs() < 1e-6);
        assert!((normalize_angle_eq4(1.5 * PI) + 0.5 * PI).abs() < 1e-6);
        assert!((normalize_angle_eq4(-1.5 * PI) - 0.5 * PI).abs() < 1e-6);
        assert_eq!(normalize_angle_eq4(0.3), 0.3);
    }

    #[test]
    fn grass_in_front_of_and_behind_a_house_facing_down() {
        // Roof in the middle rows, front toward +v (down the image).
        let m = LabelMap::from_fn(10, 10, |_, v| {
            if (4..6).contains(&v) {
                AerialClass::Roof
            } else {
                AerialClass::Grass
            }
        });
        let y = split_grass(&m, Vec2::new(5.0, 5.0), Vec2::Y);
        assert_eq!(y.front.count(), 40);
        assert_eq!(y.back.count(), 40);
        assert!(y.front.get(0, 9) && y.back.get(9, 0));
        // The paper's origin-based angle would call the top-right pixel (9, 0)
        // front (its direction from the origin is along +u, 90 deg from +v);
        // measured from the roof it is behind the house.
        let paper = normalize_angle_eq4(0.5f32.atan2(9.5) - 1f32.atan2(0.0));
        assert!(is_front_eq5(paper));
        assert!(!is_front_eq5(grass_angle_eq3(
            Vec2::new(9.5, 0.5),
            Vec2::new(5.0, 5.0),
            Vec2::Y
        )));
    }

    proptest! {
        #[test]
        fn angle_rule_equals_the_sign_of_the_projection(
            gx in -100.0f32..100.0, gy in -100.0f32..100.0,
            a in -3.2f32..3.2,
        ) {
            let f = Vec2::from_angle(a);
            let d = Vec2::new(gx, gy);
            let dot = d.dot(f);
            prop_assume!(dot.abs() > 1e-3 * d.length() && d.length() > 1e-3);
            let theta = grass_angle_eq3(d, Vec2::ZERO, f);
            prop_assert!((-PI..=PI).contains(&theta) && theta > -PI);
            prop_assert_eq!(is_front_eq5(theta), dot > 0.0);
        }
    }
}
