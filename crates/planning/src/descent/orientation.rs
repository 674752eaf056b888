//! House orientation (paper Eq. 2): which way the front of the house faces.
//!
//! The paper takes the paved segment that shares a boundary with the roof and
//! reaches the image border (the driveway or walkway joined to the street) and
//! writes `v_front = c_roof - c_paved`. Two things go wrong with that:
//!
//! * **The sign.** `c_roof - c_paved` points from the paved area to the house,
//!   i.e. *away* from the street. The front of the house faces the street, so
//!   the geometry wants the opposite direction, from the house toward the paved
//!   area that leads to the street. We follow the geometry, not the printed sign.
//! * **The centroid.** The paved segment that reaches the border is mostly the
//!   street (and the sidewalks and the neighbours' driveways joined to it). It
//!   runs along the image, so its centroid can lie far to the side of the house;
//!   `c_paved - c_roof` is then skewed by as much as 45 degrees.
//!
//! We therefore fit the street line instead ([`FrontMethod::StreetNormal`]): the
//! paved segment's pixels are projected onto each candidate direction `n` (1 deg
//! steps, refined to 0.1 deg), and the direction whose projection profile is most
//! concentrated (largest sum of squared bin counts) is the street's normal: a
//! long straight band collapses into a few bins only when viewed along its
//! normal. The front vector is that normal, signed toward the densest band (the
//! road), and finally snapped to the nearest axis of the roof's minimum-area
//! rectangle when within [`DescentConfig::axis_snap_max_deg`], because a house
//! faces along one of its own axes even when set at an angle to the street.
//!
//! Fallbacks, with lower confidence: the largest border-touching paved segment
//! when none touches the roof ([`FrontMethod::LargestBorderPaved`]), and the
//! direction from the roof centroid to a paved segment's centroid when no paved
//! segment reaches the border ([`FrontMethod::PavedCentroid`]). With no paved
//! pixel at all there is no estimate ([`DescentError::NoPavedArea`]).
//!
//! All vectors are in image coordinates (pixels, `u` right, `v` down).

use super::components::{Components, Segment};
use super::config::DescentConfig;
use super::edt::DistanceField;
use super::error::DescentError;
use glam::Vec2;
use serde::{Deserialize, Serialize};

/// How the front vector was estimated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FrontMethod {
    /// Normal of the street line fitted to the paved segment that touches the
    /// roof and the image border (Eq. 2, as the paper intends it).
    StreetNormal,
    /// Fallback: no paved segment touches both; the street line of the largest
    /// border-touching paved segment.
    LargestBorderPaved,
    /// Fallback: no paved segment reaches the border; the direction from the roof
    /// centroid to the centroid of the paved segment touching the roof (or the
    /// largest one).
    PavedCentroid,
}

/// The estimated front of the house.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FrontEstimate {
    /// Unit vector (image coordinates) from the house toward the street.
    pub front_px: Vec2,
    /// The roof centroid `c_roof` (image coordinates).
    pub roof_centroid_px: Vec2,
    /// Where the estimate points to: on the street line in front of the roof, or
    /// the paved centroid for [`FrontMethod::PavedCentroid`] (image coordinates).
    pub paved_anchor_px: Vec2,
    /// Which method gave the estimate.
    pub method: FrontMethod,
    /// 0 (a guess) to 1 (a clear, straight street).
    pub confidence: f32,
    /// The paved segment used, as an index into the paved [`Components`].
    pub paved_segment: Option<usize>,
    /// Distance along `front_px` from the roof centroid to the near edge of the
    /// first street-like band (road or sidewalk) in front of the roof (pixels).
    pub street_offset_px: Option<f32>,
    /// Whether `front_px` was snapped to an axis of the roof's rectangle.
    pub snapped_to_roof_axis: bool,
}

/// Most pixels the street fit looks at (subsampled evenly beyond that).
const MAX_FIT_PIXELS: usize = 20_000;
/// Coarse search: this many directions over [0, pi).
const COARSE_STEPS: usize = 180;
/// Refinement: +-1 coarse step, in this many sub-steps each side.
const REFINE_STEPS: usize = 10;
/// Confidence multipliers of the fallbacks.
const LARGEST_BORDER_CONFIDENCE: f32 = 0.5;
const PAVED_CENTROID_CONFIDENCE: f32 = 0.25;
/// Confidence scale when the street was out of view and the driveway decided.
const FLIPPED_AXIS_CONFIDENCE: f32 = 0.3;
/// Below this |cos| between the exit direction and the street normal the exit
/// says nothing about the sign, and the profile's peak decides.
const MIN_EXIT_ALIGNMENT: f32 = 0.2;

/// Estimates the front of the house (Eq. 2, corrected; see the module docs).
///
/// `roof` is the recipient's roof segment; `roof_distance_m` the distance from
/// every pixel to it; `paved` the paved segments; `m_per_px` the ground size of
/// a pixel.
pub fn estimate_front(
    roof: &Segment,
    roof_distance_m: &DistanceField,
    paved: &Components,
    m_per_px: f32,
    config: &DescentConfig,
) -> Result<FrontEstimate, DescentError> {
    let c_roof = roof.centroid_px;
    let m_per_px = if m_per_px.is_finite() && m_per_px > 0.0 {
        m_per_px
    } else {
        1.0
    };
    // A gap of less than a pixel diagonal cannot be resolved.
    let gap_m = config.touch_gap_m.max(1.5 * m_per_px);
    let contact: Vec<usize> = paved
        .segments
        .iter()
        .map(|s| {
            s.pixels
                .iter()
                .filter(|p| {
                    roof_distance_m
                        .get(p.u as usize, p.v as usize)
                        .is_some_and(|d| d <= gap_m)
                })
                .count()
        })
        .collect();
    let touching_border = paved
        .segments
        .iter()
        .enumerate()
        .filter(|(i, s)| s.touches_border && contact.get(*i).copied().unwrap_or(0) > 0)
        .max_by_key(|(i, s)| (contact.get(*i).copied().unwrap_or(0), s.area_px()))
        .map(|(i, _)| i);
    let (index, method) = if let Some(i) = touching_border {
        (i, FrontMethod::StreetNormal)
    } else if let Some(i) = largest(paved, |s| s.touches_border) {
        (i, FrontMethod::LargestBorderPaved)
    } else {
        let touching = paved
            .segments
            .iter()
            .enumerate()
            .filter(|(i, _)| contact.get(*i).copied().unwrap_or(0) > 0)
            .max_by_key(|(i, s)| (contact.get(*i).copied().unwrap_or(0), s.area_px()))
            .map(|(i, _)| i);
        let i = touching
            .or_else(|| largest(paved, |_| true))
            .ok_or(DescentError::NoPavedArea)?;
        let c_paved = paved.segments.get(i).map_or(c_roof, |s| s.centroid_px);
        // Eq. 2 with the geometric sign: from the roof toward the paved area.
        let d = c_paved - c_roof;
        let (front_px, confidence) = if d.length() > 1e-3 {
            (d.normalize(), PAVED_CENTROID_CONFIDENCE)
        } else {
            (Vec2::Y, 0.0)
        };
        return Ok(FrontEstimate {
            front_px,
            roof_centroid_px: c_roof,
            paved_anchor_px: c_paved,
            method: FrontMethod::PavedCentroid,
            confidence,
            paved_segment: Some(i),
            street_offset_px: None,
            snapped_to_roof_axis: false,
        });
    };
    let Some(seg) = paved.segments.get(index) else {
        return Err(DescentError::NoPavedArea);
    };
    let stride = seg.pixels.len().div_ceil(MAX_FIT_PIXELS).max(1);
    let pts: Vec<Vec2> = seg
        .pixels
        .iter()
        .step_by(stride)
        .map(|p| p.center() - c_roof)
        .collect();
    let bin_px = (config.street_bin_m / m_per_px).max(1.0);
    let profile = StreetProfile {
        pts: &pts,
        bin_px,
        weight: stride as u32,
    };
    let (theta, best_score) = profile.best_direction();
    let ortho_score = profile.score(theta + std::f32::consts::FRAC_PI_2);
    let normal = Vec2::from_angle(theta);
    // Where the segment leaves the image: toward the street (the paper's
    // "extends to the boundary of the image").
    let exit = exit_direction(seg, paved.width(), paved.height(), c_roof);
    // When the street itself is out of view the profile is dominated by the
    // driveway, whose concentrated direction is *across* it: the exit direction
    // decides between the fitted normal and its perpendicular, and the sign.
    let (mut front_px, axis_flipped) = match exit {
        Some(e) if e.dot(normal.perp()).abs() > e.dot(normal).abs() => {
            let p = normal.perp();
            (if e.dot(p) >= 0.0 { p } else { -p }, true)
        }
        Some(e) if e.dot(normal).abs() >= MIN_EXIT_ALIGNMENT => (
            if e.dot(normal) >= 0.0 {
                normal
            } else {
                -normal
            },
            false,
        ),
        _ => {
            // Sign: the densest band (the road) is in front.
            let (peak_s, _) = profile.peak(normal);
            (if peak_s >= 0.0 { normal } else { -normal }, false)
        }
    };
    let mut snapped = false;
    if config.axis_snap_max_deg > 0.0
        && let Some(axis) = roof_rectangle_axis(roof)
    {
        let perp = axis.perp();
        let fitted = front_px;
        let best = [axis, -axis, perp, -perp]
            .into_iter()
            .max_by(|a, b| a.dot(fitted).total_cmp(&b.dot(fitted)))
            .unwrap_or(fitted);
        if best.dot(fitted) >= config.axis_snap_max_deg.to_radians().cos() {
            front_px = best;
            snapped = true;
        }
    }
    let (peak_s, peak_count) = profile.peak(front_px);
    let roof_front_s = roof
        .pixels
        .iter()
        .map(|p| (p.center() - c_roof).dot(front_px))
        .fold(f32::NEG_INFINITY, f32::max);
    // A street-like band is as full as the peak's fraction and also long: a
    // driveway or walkway band is a few metres, a road or sidewalk crosses the view.
    let min_band_px = (config.street_band_fraction * peak_count as f32)
        .max(config.street_min_length_m / m_per_px * bin_px);
    let street_offset_px = profile.first_band_beyond(front_px, roof_front_s, min_band_px);
    let sharpness = if best_score > 0.0 {
        (1.0 - ortho_score / best_score).clamp(0.0, 1.0) as f32
    } else {
        0.0
    };
    let confidence = match (method, axis_flipped) {
        (_, true) => FLIPPED_AXIS_CONFIDENCE * exit.map_or(0.0, |e| e.dot(front_px).abs()),
        (FrontMethod::StreetNormal, false) => sharpness,
        _ => sharpness * LARGEST_BORDER_CONFIDENCE,
    };
    Ok(FrontEstimate {
        front_px,
        roof_centroid_px: c_roof,
        paved_anchor_px: c_roof + front_px * peak_s,
        method,
        confidence,
        paved_segment: Some(index),
        street_offset_px,
        snapped_to_roof_axis: snapped,
    })
}

/// Unit direction from `c_roof` to the mean of the segment's pixels on the
/// image border; `None` when it does not touch the border.
fn exit_direction(seg: &Segment, width: usize, height: usize, c_roof: Vec2) -> Option<Vec2> {
    let mut sum = glam::DVec2::ZERO;
    let mut n = 0usize;
    for p in &seg.pixels {
        let (u, v) = (p.u as usize, p.v as usize);
        if u == 0 || v == 0 || u + 1 == width || v + 1 == height {
            sum += p.center().as_dvec2();
            n += 1;
        }
    }
    if n == 0 {
        return None;
    }
    let d = (sum / n as f64).as_vec2() - c_roof;
    (d.length() > 1e-3).then(|| d.normalize())
}

fn largest(paved: &Components, pred: impl Fn(&Segment) -> bool) -> Option<usize> {
    // Segments are sorted largest first.
    paved.segments.iter().position(pred)
}

/// Projection profiles of a point set (relative to the roof centroid).
struct StreetProfile<'a> {
    pts: &'a [Vec2],
    bin_px: f32,
    /// Pixels each point stands for (the subsampling stride).
    weight: u32,
}

impl StreetProfile<'_> {
    fn histogram(&self, n: Vec2) -> (Vec<u32>, f32) {
        let s_min = self
            .pts
            .iter()
            .map(|p| p.dot(n))
            .fold(f32::INFINITY, f32::min);
        if !s_min.is_finite() {
            return (Vec::new(), 0.0);
        }
        let mut bins: Vec<u32> = Vec::new();
        for p in self.pts {
            let k = ((p.dot(n) - s_min) / self.bin_px) as usize;
            if k >= bins.len() {
                bins.resize(k + 1, 0);
            }
            if let Some(b) = bins.get_mut(k) {
                *b += self.weight;
            }
        }
        (bins, s_min)
    }

    /// Concentration of the projection onto the direction at angle `theta`.
    fn score(&self, theta: f32) -> f64 {
        self.histogram(Vec2::from_angle(theta))
            .0
            .iter()
            .map(|&c| (c as f64) * (c as f64))
            .sum()
    }

    fn best_direction(&self) -> (f32, f64) {
        let step = std::f32::consts::PI / COARSE_STEPS as f32;
        let mut best = (0.0f32, f64::NEG_INFINITY);
        for k in 0..COARSE_STEPS {
            let t = k as f32 * step;
            let s = self.score(t);
            if s > best.1 {
                best = (t, s);
            }
        }
        let coarse = best.0;
        let fine = step / REFINE_STEPS as f32;
        for k in 0..=(2 * REFINE_STEPS) {
            let t = coarse - step + k as f32 * fine;
            let s = self.score(t);
            if s > best.1 {
                best = (t, s);
            }
        }
        best
    }

    /// Centre of the fullest bin along `n` and its count.
    fn peak(&self, n: Vec2) -> (f32, u32) {
        let (bins, s_min) = self.histogram(n);
        let (k, c) = bins
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(&a.0)))
            .map_or((0, 0), |(k, &c)| (k, c));
        (s_min + (k as f32 + 0.5) * self.bin_px, c)
    }

    /// Near edge of the first bin with at least `need` pixels lying wholly
    /// beyond `s_from` along `n`.
    fn first_band_beyond(&self, n: Vec2, s_from: f32, need: f32) -> Option<f32> {
        let (bins, s_min) = self.histogram(n);
        let need = need.max(1.0);
        bins.iter().enumerate().find_map(|(k, &c)| {
            let lo = s_min + k as f32 * self.bin_px;
            (lo >= s_from && c as f32 >= need).then_some(lo)
        })
    }
}

/// Unit direction of one side of the roof's minimum-area bounding rectangle
/// (the other side is its perpendicular); `None` for degenerate roofs.
pub fn roof_rectangle_axis(roof: &Segment) -> Option<Vec2> {
    // Corners of the left-most and right-most pixel of every row bound the hull.
    let mut rows: std::collections::BTreeMap<u32, (u32, u32)> = Default::default();
    for p in &roof.pixels {
        let e = rows.entry(p.v).or_insert((p.u, p.u));
        e.0 = e.0.min(p.u);
        e.1 = e.1.max(p.u);
    }
    let mut pts: Vec<Vec2> = Vec::with_capacity(rows.len() * 4);
    for (&v, &(lo, hi)) in &rows {
        for (u, dv) in [(lo, 0), (lo, 1), (hi + 1, 0), (hi + 1, 1)] {
            pts.push(Vec2::new(u as f32, (v + dv) as f32));
        }
    }
    let hull = convex_hull(pts);
    if hull.len() < 3 {
        return None;
    }
    let mut best: Option<(f32, Vec2)> = None;
    for (i, &a) in hull.iter().enumerate() {
        let b = hull.get((i + 1) % hull.len()).copied().unwrap_or(a);
        let e = b - a;
        if e.length() < 1e-6 {
            continue;
        }
        let e = e.normalize();
        let f = e.perp();
        let (mut lo_e, mut hi_e, mut lo_f, mut hi_f) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
        for q in &hull {
            lo_e = lo_e.min(q.dot(e));
            hi_e = hi_e.max(q.dot(e));
            lo_f = lo_f.min(q.dot(f));
            hi_f = hi_f.max(q.dot(f));
        }
        let area = (hi_e - lo_e) * (hi_f - lo_f);
        if best.is_none_or(|(a, _)| area < a - 1e-3) {
            best = Some((area, e));
        }
    }
    best.map(|(_, e)| e)
}

/// Andrew's monotone chain; counter-clockwise in a y-up sense, no collinear points.
fn convex_hull(mut pts: Vec<Vec2>) -> Vec<Vec2> {
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: Vec2, a: Vec2, b: Vec2| (a - o).perp_dot(b - o);
    let mut hull: Vec<Vec2> = Vec::with_capacity(pts.len() * 2);
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &Vec2>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2 {
                let n = hull.len();
                let (Some(&a), Some(&b)) = (hull.get(n - 2), hull.get(n - 1)) else {
                    break;
                };
                if cross(a, b, p) <= 0.0 {
                    hull.pop();
                } else {
                    break;
                }
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

#[cfg(test)]
mod tests {
    use super::super::components::{Connectivity, class_segments};
    use super::super::edt::{PixelSpacing, distance_transform};
    use super::*;
    use doorstep_core::{AerialClass, LabelMap};

    /// A street scene in house coordinates: the house is a 16x10 m rectangle
    /// centred at the origin, its front toward +y; a driveway from the front
    /// face to a street band at y in [14, 22], a sidewalk at [12, 13.5], two
    /// neighbours' houses and driveways at x = +-22. `to_house` maps an image
    /// point (pixel centre) to house coordinates (m).
    fn scene(size: usize, to_house: impl Fn(Vec2) -> Vec2) -> LabelMap {
        LabelMap::from_fn(size, size, |u, v| {
            let p = to_house(Vec2::new(u as f32 + 0.5, v as f32 + 0.5));
            let house = |x0: f32| (p.x - x0).abs() <= 8.0 && p.y.abs() <= 5.0;
            let drive = |x0: f32| (p.x - x0 - 4.0).abs() <= 1.5 && (5.0..=14.0).contains(&p.y);
            if house(0.0) || house(22.0) || house(-22.0) {
                AerialClass::Roof
            } else if drive(0.0)
                || drive(22.0)
                || drive(-22.0)
                || (14.0..=22.0).contains(&p.y)
                || (12.0..=13.5).contains(&p.y)
            {
                AerialClass::Paved
            } else if (6.0..=7.5).contains(&p.y) && (p.x + 5.0).abs() < 1.0 {
                AerialClass::Car
            } else {
                AerialClass::Grass
            }
        })
    }

    fn estimate(m: &LabelMap) -> FrontEstimate {
        let cfg = DescentConfig::default();
        let roofs = class_segments(m, AerialClass::Roof, Connectivity::Four, 4);
        let p = super::super::mask::p_drone(m.width(), m.height());
        let (i, _) = super::super::roof::identify_roof(&roofs, p).unwrap();
        let roof = &roofs.segments[i];
        let s = PixelSpacing {
            along_u: 0.25,
            along_v: 0.25,
        };
        let d = distance_transform(&roof.to_mask(m.width(), m.height()), s);
        let paved = class_segments(m, AerialClass::Paved, Connectivity::Four, 4);
        estimate_front(roof, &d, &paved, 0.25, &cfg).unwrap()
    }

    /// 200x200 px at 0.25 m/px (50 m across), house rotated so that its front
    /// (+y in house coordinates) points along `front_img` in the image.
    fn rotated_scene(front_angle_rad: f32) -> (LabelMap, Vec2) {
        let front_img = Vec2::from_angle(front_angle_rad);
        let side_img = -front_img.perp();
        let centre = Vec2::new(100.0, 100.0);
        let m = scene(200, |q| {
            let d = (q - centre) * 0.25;
            Vec2::new(d.dot(side_img), d.dot(front_img))
        });
        (m, front_img)
    }

    #[test]
    fn front_points_toward_the_street_for_all_four_directions_and_a_diagonal() {
        use std::f32::consts::{FRAC_PI_2, PI};
        for (name, angle) in [
            ("+u", 0.0),
            ("+v", FRAC_PI_2),
            ("-u", PI),
            ("-v", -FRAC_PI_2),
            ("diagonal 30 deg", 30f32.to_radians()),
            ("diagonal -135 deg", -135f32.to_radians()),
        ] {
            let (m, want) = rotated_scene(angle);
            let f = estimate(&m);
            assert_eq!(f.method, FrontMethod::StreetNormal, "{name}");
            let err_deg = f.front_px.angle_to(want).to_degrees().abs();
            assert!(
                err_deg < 2.0,
                "{name}: front {:?}, want {want:?} ({err_deg} deg)",
                f.front_px
            );
            // The paper's printed sign would point the other way.
            let paved = class_segments(&m, AerialClass::Paved, Connectivity::Four, 4);
            let c_paved = paved.segments[f.paved_segment.unwrap()].centroid_px;
            let paper = f.roof_centroid_px - c_paved;
            assert!(paper.dot(want) < 0.0, "{name}");
            // The street band begins 12 m (sidewalk) in front of the centre.
            let off_m = f.street_offset_px.unwrap() * 0.25;
            assert!(
                (off_m - 12.0).abs() < 1.5,
                "{name}: street offset {off_m} m"
            );
            assert!(f.confidence > 0.3, "{name}: {}", f.confidence);
        }
    }

    #[test]
    fn a_house_at_an_angle_to_the_street_faces_along_its_own_axis() {
        // House rotated 10 deg relative to a street along u; the street is at +v.
        let tilt = 10f32.to_radians();
        let m = LabelMap::from_fn(200, 200, |u, v| {
            let q = (Vec2::new(u as f32 + 0.5, v as f32 + 0.5) - Vec2::splat(100.0)) * 0.25;
            let h = Vec2::from_angle(-tilt).rotate(q); // house coordinates
            if h.x.abs() <= 8.0 && h.y.abs() <= 5.0 {
                AerialClass::Roof
            } else if (14.0..=22.0).contains(&q.y)
                || ((h.x - 4.0).abs() <= 1.5 && h.y > 4.0 && q.y < 14.5)
            {
                AerialClass::Paved
            } else {
                AerialClass::Grass
            }
        });
        let f = estimate(&m);
        assert!(f.snapped_to_roof_axis);
        let want = Vec2::from_angle(tilt).rotate(Vec2::Y);
        assert!(
            f.front_px.angle_to(want).abs().to_degrees() < 1.5,
            "{:?} vs {want:?}",
            f.front_px
        );
    }

    #[test]
    fn fallbacks_when_no_paved_segment_touches_the_roof_and_the_border() {
        // Street at the bottom, not joined to the roof: largest border paved.
        let m = LabelMap::from_fn(100, 100, |u, v| {
            if (30..70).contains(&u) && (30..60).contains(&v) {
                AerialClass::Roof
            } else if v >= 85 {
                AerialClass::Paved
            } else {
                AerialClass::Grass
            }
        });
        let f = estimate(&m);
        assert_eq!(f.method, FrontMethod::LargestBorderPaved);
        assert!(f.front_px.angle_to(Vec2::Y).abs() < 0.03);
        assert!(f.confidence <= LARGEST_BORDER_CONFIDENCE);
        // Only an inner patio to the left touching the roof: paved centroid.
        let m = LabelMap::from_fn(100, 100, |u, v| {
            if (30..70).contains(&u) && (30..60).contains(&v) {
                AerialClass::Roof
            } else if (20..30).contains(&u) && (35..55).contains(&v) {
                AerialClass::Paved
            } else {
                AerialClass::Grass
            }
        });
        let f = estimate(&m);
        assert_eq!(f.method, FrontMethod::PavedCentroid);
        assert!(
            f.front_px.angle_to(-Vec2::X).abs() < 0.05,
            "{:?}",
            f.front_px
        );
        // No paved at all: an error, not a guess.
        let m = LabelMap::from_fn(50, 50, |u, _| {
            if u < 25 {
                AerialClass::Roof
            } else {
                AerialClass::Grass
            }
        });
        let roofs = class_segments(&m, AerialClass::Roof, Connectivity::Four, 4);
        let d = distance_transform(&roofs.segments[0].to_mask(50, 50), PixelSpacing::PIXELS);
        let paved = class_segments(&m, AerialClass::Paved, Connectivity::Four, 4);
        assert_eq!(
            estimate_front(
                &roofs.segments[0],
                &d,
                &paved,
                1.0,
                &DescentConfig::default()
            ),
            Err(DescentError::NoPavedArea)
        );
    }

    #[test]
    fn rectangle_axis_of_a_rotated_roof() {
        let m = LabelMap::from_fn(120, 120, |u, v| {
            let q = Vec2::new(u as f32 + 0.5, v as f32 + 0.5) - Vec2::splat(60.0);
            let h = Vec2::from_angle(-0.4).rotate(q);
            if h.x.abs() < 40.0 && h.y.abs() < 20.0 {
                AerialClass::Roof
            } else {
                AerialClass::Grass
            }
        });
        let roofs = class_segments(&m, AerialClass::Roof, Connectivity::Four, 4);
        let a = roof_rectangle_axis(&roofs.segments[0]).unwrap();
        let err = (a.to_angle() - 0.4).rem_euclid(std::f32::consts::FRAC_PI_2);
        let err = err.min(std::f32::consts::FRAC_PI_2 - err);
        assert!(err < 0.03, "axis {a:?}");
    }
}
