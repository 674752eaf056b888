//! A door prior from above (beyond the paper): a walkway leads to the front
//! door, so where a narrow strip of the recipient's front paved area meets
//! the chosen roof is where the door usually is.
//!
//! The paved pixels of the front paved region within [`CONTACT_M`] of the
//! roof are grouped into connected contacts; each contact's width is its
//! extent along its longer principal axis. A walkway is 1-1.5 m wide where
//! it meets the house; a driveway meets the garage 3-6 m wide (and a garage
//! door is no front door), so the narrowest contact under
//! [`MAX_WALKWAY_M`] on the front half of the roof is the prior. With none
//! (no walkway seen, or it meets the house under a tree) there is no prior,
//! and the door stage searches from the usual spot.

use super::components::{Connectivity, connected_components};
use super::edt::DistanceField;
use super::mask::PixelMask;
use super::orientation::FrontEstimate;
use glam::Vec2;
use serde::{Deserialize, Serialize};

/// Paved pixels this near the roof (m) touch it: the eaves hide the first
/// half metre of a walkway from above.
pub const CONTACT_M: f32 = 0.5;

/// A contact wider than this (m) is a driveway's, not a walkway's.
pub const MAX_WALKWAY_M: f32 = 2.2;

/// A contact narrower than this (m) is a few misread pixels.
pub const MIN_WALKWAY_M: f32 = 0.4;

/// Where the walkway meets the roof, in the image.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DoorPrior {
    /// The contact's centroid (pixels).
    pub contact_px: Vec2,
    /// Its width along the roof's edge (m).
    pub width_m: f32,
}

/// The door prior (see the module docs): `paved` is the front paved
/// region's mask, `roof_distance_m` the distance to the chosen roof, `front`
/// the house's front; `None` when no walkway meets the roof's front half.
pub fn door_prior(
    paved: &PixelMask,
    roof_distance_m: &DistanceField,
    front: &FrontEstimate,
    m_per_px: f32,
) -> Option<DoorPrior> {
    if !(m_per_px.is_finite() && m_per_px > 0.0) {
        return None;
    }
    let (w, h) = (paved.width(), paved.height());
    let contact = PixelMask::from_fn(w, h, |u, v| {
        paved.get(u, v) && roof_distance_m.get(u, v).is_some_and(|d| d <= CONTACT_M)
    });
    let min_px = ((MIN_WALKWAY_M * CONTACT_M) / (m_per_px * m_per_px)).ceil() as usize;
    let contacts = connected_components(&contact, Connectivity::Eight, min_px.max(1));
    let front_dir = front.front_px.normalize_or_zero();
    contacts
        .segments
        .iter()
        .filter(|s| (s.centroid_px - front.roof_centroid_px).dot(front_dir) > 0.0)
        .map(|s| {
            let centres: Vec<Vec2> = s.pixels.iter().map(|p| p.center()).collect();
            (s.centroid_px, major_extent_px(&centres) * m_per_px)
        })
        .filter(|&(_, width)| (MIN_WALKWAY_M..=MAX_WALKWAY_M).contains(&width))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(contact_px, width_m)| DoorPrior {
            contact_px,
            width_m,
        })
}

/// The extent of points along their principal axis (pixels, one pixel
/// added for the pixels' own size).
fn major_extent_px(points: &[Vec2]) -> f32 {
    if points.is_empty() {
        return 0.0;
    }
    let n = points.len() as f32;
    let mean = points.iter().copied().sum::<Vec2>() / n;
    let (mut sxx, mut sxy, mut syy) = (0.0f32, 0.0f32, 0.0f32);
    for p in points {
        let d = *p - mean;
        sxx += d.x * d.x;
        sxy += d.x * d.y;
        syy += d.y * d.y;
    }
    // The larger eigenvector of the 2x2 scatter.
    let angle = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let axis = Vec2::new(angle.cos(), angle.sin());
    let (lo, hi) = points
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| {
            let t = (*p - mean).dot(axis);
            (lo.min(t), hi.max(t))
        });
    hi - lo + 1.0
}

#[cfg(test)]
mod tests {
    use super::super::edt::distance_transform;
    use super::super::orientation::FrontMethod;
    use super::super::safe_spot::ground_spacing;
    use super::*;
    use doorstep_core::Intrinsics;

    /// 0.1 m pixels: a 10 m x 8 m roof, its front toward +v (down the image).
    fn house() -> (PixelMask, DistanceField, FrontEstimate, f32) {
        let (w, h) = (200, 200);
        let roof = PixelMask::from_fn(w, h, |u, v| {
            (50..150).contains(&u) && (40..120).contains(&v)
        });
        let k = Intrinsics {
            width: w as u32,
            height: h as u32,
            fx: 100.0,
            fy: 100.0,
            cx: 100.0,
            cy: 100.0,
        };
        // 10 m up with fx 100: 0.1 m a pixel.
        let spacing = ground_spacing(&k, 10.0);
        let distance = distance_transform(&roof, spacing);
        let front = FrontEstimate {
            front_px: Vec2::new(0.0, 1.0),
            roof_centroid_px: Vec2::new(100.0, 80.0),
            paved_anchor_px: Vec2::new(100.0, 160.0),
            method: FrontMethod::RoadNormal,
            confidence: 1.0,
            paved_segment: None,
            street_offset_px: None,
            snapped_to_roof_axis: false,
            street_dir_px: None,
        };
        (roof, distance, front, 0.1)
    }

    #[test]
    fn the_walkway_not_the_driveway_marks_the_door() {
        let (_, distance, front, m) = house();
        // A 5 m driveway at u 55..105 to the garage, a 1.2 m walkway at
        // u 124..136 to the door; both from the roof's front edge (v 120).
        let paved = PixelMask::from_fn(200, 200, |u, v| {
            v >= 120 && ((55..105).contains(&u) || (124..136).contains(&u))
        });
        let prior = door_prior(&paved, &distance, &front, m).expect("a walkway meets the roof");
        assert!((prior.contact_px.x - 130.0).abs() < 1.0, "{prior:?}");
        assert!((prior.contact_px.y - 122.5).abs() < 2.0, "{prior:?}");
        assert!((prior.width_m - 1.2).abs() < 0.15, "{prior:?}");
    }

    #[test]
    fn a_driveway_alone_or_a_walkway_at_the_back_gives_no_prior() {
        let (_, distance, front, m) = house();
        let drive = PixelMask::from_fn(200, 200, |u, v| v >= 120 && (55..105).contains(&u));
        assert_eq!(door_prior(&drive, &distance, &front, m), None);
        // A walkway to the back door (v < 40): behind the roof's centroid.
        let back = PixelMask::from_fn(200, 200, |u, v| v < 40 && (124..136).contains(&u));
        assert_eq!(door_prior(&back, &distance, &front, m), None);
    }

    #[test]
    fn a_walkway_along_the_wall_is_too_wide_to_be_a_door() {
        let (_, distance, front, m) = house();
        // A path running 6 m along the front wall, touching it all the way.
        let along = PixelMask::from_fn(200, 200, |u, v| {
            (120..124).contains(&v) && (60..120).contains(&u)
        });
        assert_eq!(door_prior(&along, &distance, &front, m), None);
    }
}
