//! A door prior from above (beyond the paper): a walkway leads to the front
//! door, so where a narrow strip of the recipient's front paved area meets
//! the chosen roof is where the door usually is.
//!
//! The paved pixels of the front paved region within [`CONTACT_M`] of the
//! roof are grouped into connected contacts; each contact's width is its
//! extent along its longer principal axis. A walkway is 1-1.5 m wide where
//! it meets the house; a driveway meets the garage 3-6 m wide (and a garage
//! door is no front door), so the narrowest contact under
//! [`MAX_WALKWAY_M`] on the front half of the roof is the prior.
//!
//! A door round the side (past the garage) is reached by a walkway that
//! leaves the driveway and runs along the garage's wall to the door: it
//! touches the roof all the way, so its contact is as long as a driveway's
//! and the rule above finds nothing. Then the prior is the walkway's dead
//! end: the paved area is split into wide ground (every pixel under a disc of
//! [`MAX_WALKWAY_M`] across that fits in the paved area: a driveway, a
//! parking pad) and narrow strips (walkways); walking the strips from where
//! they leave the wide ground, the contact pixel reached last, at least
//! [`MIN_WALKWAY_RUN_M`] along, is where the walkway ends at the house. A
//! walkway goes somewhere, and at a house that is a door. The strip past the
//! house's front line lies outside the front paved region, so this rule
//! reads the region together with every paved pixel within
//! [`SIDE_BAND_M`] of the roof. A side door past the garage stands well
//! back (the generator's, and many real ones, in the rear third of the
//! house), so only an end on the roof's back tenth ([`BACK_SHARE`], along
//! the front direction: the back wall, a back door's) is no prior.
//!
//! From above, the part of such a walkway that runs under the garage's
//! eaves is hidden, and what is seen of it is a short paved strip touching
//! the house's side, cut off from the driveway. So last, the strip cut off
//! from the wide ground with the longest contact with the roof at its side
//! (not on the back or front tenth of its depth) is the prior: it is the
//! door's side of the house.
//!
//! A car parked on the driveway against the garage door splits the
//! driveway's contact into pieces a walkway's width on either side of it,
//! and leaves strips that narrow beside it: every rule reads car pixels
//! (`cars`) with the paving they stand on.
//!
//! With none of these (no walkway seen, or it meets the house under a
//! tree) there is no prior, and the door stage searches from the usual
//! spot.

use super::components::{Connectivity, connected_components};
use super::edt::{DistanceField, PixelSpacing, distance_transform};
use super::mask::PixelMask;
use super::orientation::FrontEstimate;
use glam::Vec2;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// Paved pixels this near the roof (m) touch it: the eaves hide the first
/// half metre of a walkway from above.
pub const CONTACT_M: f32 = 0.5;

/// A contact wider than this (m) is a driveway's, not a walkway's.
pub const MAX_WALKWAY_M: f32 = 2.2;

/// A contact narrower than this (m) is a few misread pixels.
pub const MIN_WALKWAY_M: f32 = 0.4;

/// A walkway's dead end counts only this far (m, walked along the strip)
/// from the wide paved ground it leaves: nearer, it is a driveway's ragged
/// edge or corner.
pub const MIN_WALKWAY_RUN_M: f32 = 3.0;

/// Paved pixels this near the roof (m) are read with the front paved region
/// for a walkway's dead end: a side path runs within a metre or two of the
/// wall.
pub const SIDE_BAND_M: f32 = 3.0;

/// A walkway's end on this share of the roof's depth at its back (along the
/// front direction) is a back door's, not a prior; a strip cut off from the
/// driveway counts only between this share at the back and at the front
/// (at the house's side).
pub const BACK_SHARE: f32 = 0.1;

/// Which of the module docs' rules found a prior, strongest first: a
/// walkway seen meeting the front is better evidence than one seen ending
/// at the side, and that than a strip seen alone at the side.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PriorRule {
    /// A walkway's contact with the front half of the roof.
    FrontWalkway,
    /// The dead end of a walkway that leaves the driveway.
    WalkwayEnd,
    /// A strip cut off from the driveway at the house's side.
    SideStrip,
}

/// Where the walkway meets the roof, in the image.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DoorPrior {
    /// The contact's centroid (pixels).
    pub contact_px: Vec2,
    /// Its width along the roof's edge (m).
    pub width_m: f32,
    /// The rule that found it.
    pub rule: PriorRule,
}

/// The door prior (see the module docs): `paved` is the front paved
/// region's mask, `all_paved` every pixel labelled paved, `cars` every pixel
/// labelled car, `roof_distance_m`
/// the distance to the chosen roof, `front` the house's front; `None` when
/// no walkway meets the roof's front half or ends at its side.
pub fn door_prior(
    paved: &PixelMask,
    all_paved: &PixelMask,
    cars: &PixelMask,
    roof_distance_m: &DistanceField,
    front: &FrontEstimate,
    m_per_px: f32,
) -> Option<DoorPrior> {
    if !(m_per_px.is_finite() && m_per_px > 0.0) {
        return None;
    }
    let (w, h) = (paved.width(), paved.height());
    // A car stands a metre or less short of the garage door, and the
    // garage's eaves hide most of that gap from above.
    let cars = &grown(cars, (CAR_REACH_M / m_per_px).ceil() as usize);
    let front_dir = front.front_px.normalize_or_zero();
    let in_front = |p: Vec2| (p - front.roof_centroid_px).dot(front_dir) > 0.0;
    // A car counts with the paving it stands on (see `narrowest_contact`):
    // beside one parked on the driveway the paving is a walkway's width.
    let near = PixelMask::from_fn(w, h, |u, v| {
        paved.get(u, v)
            || ((all_paved.get(u, v) || cars.get(u, v))
                && roof_distance_m.get(u, v).is_some_and(|d| d <= SIDE_BAND_M))
    });
    // The roof's extent along the front, once: every candidate is placed in it.
    let extent = roof_extent(roof_distance_m, front);
    let share = |p: Vec2| depth_share(p, extent, front);
    let not_back = |p: Vec2| share(p).is_some_and(|t| t >= BACK_SHARE);
    let at_side = |p: Vec2| share(p).is_some_and(|t| (BACK_SHARE..=1.0 - BACK_SHARE).contains(&t));
    narrowest_contact(paved, cars, roof_distance_m, m_per_px, in_front).or_else(|| {
        let strips = Strips::of(&near, m_per_px);
        walkway_dead_end(&strips, roof_distance_m, m_per_px)
            .filter(|p| not_back(p.contact_px))
            .or_else(|| cut_off_strip(&strips, roof_distance_m, m_per_px, at_side))
    })
}

/// How far from a car (m) the paving counts as the car's: where it parks
/// against the garage, a metre short of the door.
pub const CAR_REACH_M: f32 = 1.0;

/// `mask` grown by `r` pixels (a square: each axis in turn).
fn grown(mask: &PixelMask, r: usize) -> PixelMask {
    let (w, h) = (mask.width(), mask.height());
    let along_u = PixelMask::from_fn(w, h, |u, v| {
        (u.saturating_sub(r)..=(u + r).min(w.saturating_sub(1))).any(|x| mask.get(x, v))
    });
    PixelMask::from_fn(w, h, |u, v| {
        (v.saturating_sub(r)..=(v + r).min(h.saturating_sub(1))).any(|y| along_u.get(u, y))
    })
}

/// The strip cut off from the wide ground with the longest contact with the
/// roof, its centroid accepted by `keep` (the module docs' last rule).
fn cut_off_strip(
    strips: &Strips,
    roof_distance_m: &DistanceField,
    m_per_px: f32,
    keep: impl Fn(Vec2) -> bool,
) -> Option<DoorPrior> {
    let (w, h) = (strips.strip.width(), strips.strip.height());
    let min_px = ((MIN_WALKWAY_M * CONTACT_M) / (m_per_px * m_per_px)).ceil() as usize;
    let pieces = connected_components(&strips.strip, Connectivity::Eight, min_px.max(1));
    pieces
        .segments
        .iter()
        .filter(|piece| {
            !piece.pixels.iter().any(|p| {
                let (u, v) = (p.u as usize, p.v as usize);
                neighbours8(u, v, w, h).any(|(a, b)| strips.wide.get(a, b))
            })
        })
        .filter_map(|piece| {
            let contact: Vec<Vec2> = piece
                .pixels
                .iter()
                .filter(|p| {
                    roof_distance_m
                        .get(p.u as usize, p.v as usize)
                        .is_some_and(|d| d <= CONTACT_M)
                })
                .map(|p| p.center())
                .collect();
            if contact.len() < min_px {
                return None;
            }
            let centroid = contact.iter().copied().sum::<Vec2>() / contact.len() as f32;
            let half_width = piece
                .pixels
                .iter()
                .filter_map(|p| strips.inside.get(p.u as usize, p.v as usize))
                .fold(0.0f32, f32::max);
            keep(centroid).then_some((contact.len(), centroid, half_width))
        })
        .max_by_key(|&(n, _, _)| n)
        .map(|(_, contact_px, half_width)| DoorPrior {
            contact_px,
            width_m: (2.0 * half_width).clamp(MIN_WALKWAY_M, MAX_WALKWAY_M),
            rule: PriorRule::SideStrip,
        })
}

/// The narrowest contact of `paved` with the roof whose width is a
/// walkway's and whose centroid `keep` accepts (the module docs' first rule).
/// A car parked against the house (`cars`) counts with the paving it
/// stands on: one in front of the garage door leaves the driveway's contact
/// cut into pieces a walkway's width on either side of it, and the garage
/// door is no front door.
fn narrowest_contact(
    paved: &PixelMask,
    cars: &PixelMask,
    roof_distance_m: &DistanceField,
    m_per_px: f32,
    keep: impl Fn(Vec2) -> bool,
) -> Option<DoorPrior> {
    let (w, h) = (paved.width(), paved.height());
    let near_roof = |u, v| roof_distance_m.get(u, v).is_some_and(|d| d <= CONTACT_M);
    let contact = PixelMask::from_fn(w, h, |u, v| {
        (paved.get(u, v) || cars.get(u, v)) && near_roof(u, v)
    });
    let min_px = ((MIN_WALKWAY_M * CONTACT_M) / (m_per_px * m_per_px)).ceil() as usize;
    let contacts = connected_components(&contact, Connectivity::Eight, min_px.max(1));
    contacts
        .segments
        .iter()
        .filter_map(|s| {
            // The width over the car too; the place, the paving's.
            let paving: Vec<Vec2> = s
                .pixels
                .iter()
                .filter(|p| paved.get(p.u as usize, p.v as usize))
                .map(|p| p.center())
                .collect();
            if paving.len() < min_px.max(1) {
                return None;
            }
            let centroid = paving.iter().copied().sum::<Vec2>() / paving.len() as f32;
            let centres: Vec<Vec2> = s.pixels.iter().map(|p| p.center()).collect();
            Some((centroid, major_extent_px(&centres) * m_per_px))
        })
        .filter(|&(c, _)| keep(c))
        .filter(|&(_, width)| (MIN_WALKWAY_M..=MAX_WALKWAY_M).contains(&width))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(contact_px, width_m)| DoorPrior {
            contact_px,
            width_m,
            rule: PriorRule::FrontWalkway,
        })
}

/// The chosen roof's pixels (at distance 0) projected on the front
/// direction: their least and greatest projection, `None` without a roof.
fn roof_extent(roof_distance_m: &DistanceField, front: &FrontEstimate) -> Option<(f32, f32)> {
    let dir = front.front_px.normalize_or_zero();
    let (mut lo, mut hi) = (f32::INFINITY, f32::NEG_INFINITY);
    for v in 0..roof_distance_m.height() {
        for u in 0..roof_distance_m.width() {
            if roof_distance_m.get(u, v) == Some(0.0) {
                let t = Vec2::new(u as f32 + 0.5, v as f32 + 0.5).dot(dir);
                (lo, hi) = (lo.min(t), hi.max(t));
            }
        }
    }
    (hi > lo).then_some((lo, hi))
}

/// Where image point `p` lies along the roof's depth (`extent`, from
/// [`roof_extent`]), measured along the front direction: 0 at the back, 1
/// at the front; `None` without a roof.
fn depth_share(p: Vec2, extent: Option<(f32, f32)>, front: &FrontEstimate) -> Option<f32> {
    let (lo, hi) = extent?;
    let dir = front.front_px.normalize_or_zero();
    Some((p.dot(dir) - lo) / (hi - lo))
}

/// The paved area split into wide ground and narrow strips (the module
/// docs' second rule).
struct Strips {
    /// Distance from each pixel to the nearest pixel not paved (m).
    inside: DistanceField,
    /// Wide ground: the morphological opening of the paved area by a disc
    /// of radius `MAX_WALKWAY_M / 2`.
    wide: PixelMask,
    /// Paved and not wide: walkways.
    strip: PixelMask,
}

impl Strips {
    fn of(paved: &PixelMask, m_per_px: f32) -> Self {
        let (w, h) = (paved.width(), paved.height());
        let spacing = PixelSpacing {
            along_u: m_per_px as f64,
            along_v: m_per_px as f64,
        };
        // The centres the disc fits at, grown by its radius again.
        let r = 0.5 * MAX_WALKWAY_M;
        let inside =
            distance_transform(&PixelMask::from_fn(w, h, |u, v| !paved.get(u, v)), spacing);
        let centres = PixelMask::from_fn(w, h, |u, v| inside.get(u, v).is_some_and(|d| d > r));
        let wide = if centres.is_empty() {
            PixelMask::new(w, h)
        } else {
            let to_centres = distance_transform(&centres, spacing);
            PixelMask::from_fn(w, h, |u, v| {
                to_centres
                    .get(u, v)
                    .is_some_and(|d| d <= r + 0.5 * m_per_px)
            })
        };
        let strip = PixelMask::from_fn(w, h, |u, v| paved.get(u, v) && !wide.get(u, v));
        Self {
            inside,
            wide,
            strip,
        }
    }
}

/// Where a walkway that leaves wide paved ground ends at the roof (the
/// module docs' second rule), or `None`.
fn walkway_dead_end(
    strips: &Strips,
    roof_distance_m: &DistanceField,
    m_per_px: f32,
) -> Option<DoorPrior> {
    let Strips {
        inside,
        wide,
        strip,
    } = strips;
    let (w, h) = (strip.width(), strip.height());
    // Steps (pixels, 8-connected) along the strips from the wide ground.
    let mut steps = vec![u32::MAX; w * h];
    let mut queue = VecDeque::new();
    for p in strip.pixels() {
        let (u, v) = (p.u as usize, p.v as usize);
        if neighbours8(u, v, w, h).any(|(a, b)| wide.get(a, b)) {
            steps[v * w + u] = 0;
            queue.push_back((u, v));
        }
    }
    while let Some((u, v)) = queue.pop_front() {
        let next = steps[v * w + u] + 1;
        for (a, b) in neighbours8(u, v, w, h) {
            if strip.get(a, b) && steps[b * w + a] > next {
                steps[b * w + a] = next;
                queue.push_back((a, b));
            }
        }
    }
    // The contact reached last; the first in scan order on a tie.
    let mut end: Option<(usize, usize, u32)> = None;
    for v in 0..h {
        for u in 0..w {
            let s = steps[v * w + u];
            let touches = roof_distance_m.get(u, v).is_some_and(|d| d <= CONTACT_M);
            if s != u32::MAX && touches && end.is_none_or(|(_, _, best)| s > best) {
                end = Some((u, v, s));
            }
        }
    }
    let (u, v, s) = end?;
    if (s as f32) * m_per_px < MIN_WALKWAY_RUN_M {
        return None;
    }
    // The contact pixels within END_M of the end, walked back: their
    // centroid is the prior, the strip's width there its width.
    const END_M: f32 = 1.0;
    let back = (END_M / m_per_px).ceil() as u32;
    let (mut sum, mut n, mut half_width) = (Vec2::ZERO, 0usize, 0.0f32);
    for b in v.saturating_sub(back as usize)..(v + back as usize + 1).min(h) {
        for a in u.saturating_sub(back as usize)..(u + back as usize + 1).min(w) {
            let sa = steps[b * w + a];
            if sa == u32::MAX || sa + back < s {
                continue;
            }
            half_width = half_width.max(inside.get(a, b).unwrap_or(0.0));
            if roof_distance_m.get(a, b).is_some_and(|d| d <= CONTACT_M) {
                sum += Vec2::new(a as f32 + 0.5, b as f32 + 0.5);
                n += 1;
            }
        }
    }
    (n > 0).then(|| DoorPrior {
        contact_px: sum / n as f32,
        width_m: (2.0 * half_width).clamp(MIN_WALKWAY_M, MAX_WALKWAY_M),
        rule: PriorRule::WalkwayEnd,
    })
}

/// The 8-connected neighbours of `(u, v)` inside a `w x h` image.
fn neighbours8(u: usize, v: usize, w: usize, h: usize) -> impl Iterator<Item = (usize, usize)> {
    (-1isize..=1)
        .flat_map(|dv| (-1isize..=1).map(move |du| (du, dv)))
        .filter(|&d| d != (0, 0))
        .filter_map(move |(du, dv)| {
            let (a, b) = (u as isize + du, v as isize + dv);
            (a >= 0 && b >= 0 && (a as usize) < w && (b as usize) < h)
                .then_some((a as usize, b as usize))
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

    fn no_cars() -> PixelMask {
        PixelMask::from_fn(200, 200, |_, _| false)
    }

    #[test]
    fn the_walkway_not_the_driveway_marks_the_door() {
        let (_, distance, front, m) = house();
        // A 5 m driveway at u 55..105 to the garage, a 1.2 m walkway at
        // u 124..136 to the door; both from the roof's front edge (v 120).
        let paved = PixelMask::from_fn(200, 200, |u, v| {
            v >= 120 && ((55..105).contains(&u) || (124..136).contains(&u))
        });
        let prior = door_prior(&paved, &paved, &no_cars(), &distance, &front, m)
            .expect("a walkway meets the roof");
        assert!((prior.contact_px.x - 130.0).abs() < 1.0, "{prior:?}");
        assert!((prior.contact_px.y - 122.5).abs() < 2.0, "{prior:?}");
        assert!((prior.width_m - 1.2).abs() < 0.15, "{prior:?}");
        assert_eq!(prior.rule, PriorRule::FrontWalkway);
    }

    #[test]
    fn a_car_at_the_garage_door_does_not_make_the_driveway_a_walkway() {
        let (_, distance, front, m) = house();
        // A 5 m driveway at u 55..105 to the garage, a 2 m car parked on it
        // against the garage door (u 70..90): the paving either side of it
        // meets the roof 1.5 m wide, a walkway's width.
        let cars = PixelMask::from_fn(200, 200, |u, v| {
            (120..160).contains(&v) && (70..90).contains(&u)
        });
        let paved = PixelMask::from_fn(200, 200, |u, v| {
            v >= 120 && (55..105).contains(&u) && !cars.get(u, v)
        });
        assert_eq!(
            door_prior(&paved, &paved, &cars, &distance, &front, m),
            None
        );
        // Read without the car, the strip beside it is taken for a walkway.
        let fooled = door_prior(&paved, &paved, &no_cars(), &distance, &front, m);
        assert_eq!(fooled.map(|p| p.rule), Some(PriorRule::FrontWalkway));
        // A real walkway beside it still marks the door.
        let with_walk = PixelMask::from_fn(200, 200, |u, v| {
            paved.get(u, v) || (v >= 120 && (124..136).contains(&u))
        });
        let prior = door_prior(&with_walk, &with_walk, &cars, &distance, &front, m)
            .expect("the walkway meets the roof");
        assert!((prior.contact_px.x - 130.0).abs() < 1.0, "{prior:?}");
    }

    #[test]
    fn a_driveway_alone_or_a_walkway_at_the_back_gives_no_prior() {
        let (_, distance, front, m) = house();
        let drive = PixelMask::from_fn(200, 200, |u, v| v >= 120 && (55..105).contains(&u));
        assert_eq!(
            door_prior(&drive, &drive, &no_cars(), &distance, &front, m),
            None
        );
        // A walkway to the back door (v < 40): behind the roof's centroid.
        let back = PixelMask::from_fn(200, 200, |u, v| v < 40 && (124..136).contains(&u));
        assert_eq!(
            door_prior(&back, &back, &no_cars(), &distance, &front, m),
            None
        );
    }

    #[test]
    fn a_walkway_from_the_driveway_round_the_side_ends_at_the_door() {
        let (_, distance, front, m) = house();
        // A 5 m driveway at u 55..105 to the front (v 120..200); from its
        // right edge a 1.2 m walkway runs along the front wall (v 120..132)
        // to the roof's right corner, then up the side wall (u 150..162) to
        // v 70: the door is on the side, 5 m back from the front.
        // The front paved region stops at the front line (v 120); the side
        // path is paved all the same.
        let path_to = |end_v: usize| {
            PixelMask::from_fn(200, 200, move |u, v| {
                let drive = v >= 120 && (55..105).contains(&u);
                let along_front = (120..132).contains(&v) && (105..162).contains(&u);
                let up_side = (end_v..132).contains(&v) && (150..162).contains(&u);
                drive || along_front || up_side
            })
        };
        let all = path_to(70);
        let region = PixelMask::from_fn(200, 200, |u, v| v >= 120 && all.get(u, v));
        let prior =
            door_prior(&region, &all, &no_cars(), &distance, &front, m).expect("the walkway's end");
        assert!((prior.contact_px.x - 151.0).abs() < 3.0, "{prior:?}");
        assert!((prior.contact_px.y - 74.0).abs() < 4.0, "{prior:?}");
        assert!((prior.width_m - 1.2).abs() < 0.3, "{prior:?}");
        assert_eq!(prior.rule, PriorRule::WalkwayEnd);
        // The same path on to v 41, the back tenth: a back door's.
        let to_back = path_to(41);
        assert_eq!(
            door_prior(&region, &to_back, &no_cars(), &distance, &front, m),
            None
        );
    }

    #[test]
    fn a_strip_seen_alone_at_the_side_of_the_house_marks_the_door() {
        let (_, distance, front, m) = house();
        // The driveway in front; of the side path only its last 1.2 m x 2 m
        // at the right wall (u 150..170, v 70..82) is seen, cut off from it.
        let region = PixelMask::from_fn(200, 200, |u, v| v >= 120 && (55..105).contains(&u));
        let all = PixelMask::from_fn(200, 200, |u, v| {
            region.get(u, v) || ((150..170).contains(&u) && (70..82).contains(&v))
        });
        let prior =
            door_prior(&region, &all, &no_cars(), &distance, &front, m).expect("the side strip");
        assert!((prior.contact_px.x - 152.0).abs() < 3.0, "{prior:?}");
        assert!((prior.contact_px.y - 76.0).abs() < 2.0, "{prior:?}");
        assert_eq!(prior.rule, PriorRule::SideStrip);
    }

    #[test]
    fn a_short_strip_beside_the_driveway_is_not_a_walkway() {
        let (_, distance, front, m) = house();
        // The driveway with a 1 m ragged lip along the roof beside it: under
        // the walked run a dead end needs.
        let paved = PixelMask::from_fn(200, 200, |u, v| {
            (v >= 120 && (55..105).contains(&u))
                || ((120..126).contains(&v) && (105..115).contains(&u))
        });
        assert_eq!(
            door_prior(&paved, &paved, &no_cars(), &distance, &front, m),
            None
        );
    }

    #[test]
    fn a_walkway_along_the_wall_is_too_wide_to_be_a_door() {
        let (_, distance, front, m) = house();
        // A path running 6 m along the front wall, touching it all the way.
        let along = PixelMask::from_fn(200, 200, |u, v| {
            (120..124).contains(&v) && (60..120).contains(&u)
        });
        assert_eq!(
            door_prior(&along, &along, &no_cars(), &distance, &front, m),
            None
        );
    }
}
