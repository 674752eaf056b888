//! The descent region for a delivery target (paper Sec. IV-A, "Motion to
//! Descent Region").
//!
//! The paper maps front door and front paved area to the *front paved area*,
//! back yard to the *back yard* and front yard to the *front yard*
//! ([`RegionKind::for_target`]). It leaves open which pixels these are; with
//! labels alone we decide as follows (all distances on the ground, through
//! Eq. 7's scale):
//!
//! * **The recipient's lot.** A pixel can only belong to the recipient when it is
//!   at least as close to the recipient's roof as to any other roof (the
//!   Voronoi cell of the roof: the property line between two houses is roughly
//!   half-way between them), and within [`DescentConfig::max_yard_distance_m`]
//!   of the roof. This keeps the neighbour's lawn out.
//! * **Within the house's width.** Lot lines are not always half-way between
//!   roofs (a narrow house on a wide lot, a garage on one side), but the lot is
//!   at least as wide as the house: every region is limited to the roof's extent
//!   across `v_front`, plus [`DescentConfig::lateral_margin_m`] on each side
//!   for the yards (0 m by default: a house may stand half a metre from its
//!   lot line) and [`DescentConfig::paved_lateral_margin_m`] for the paved
//!   area (1 m: the driveway joined to the house may run past its side).
//! * **Front yard**: grass classified front by Eq. 5, lying wholly in front of
//!   the facade line (the roof's farthest extent along `v_front`, so lawns beside
//!   the house, the side yards, are excluded), and short of the first
//!   street-like band (sidewalk or road) found by the orientation step, minus
//!   [`DescentConfig::street_margin_m`]: the verge across the sidewalk and the
//!   lawns across the street are not the recipient's.
//! * **Back yard**: grass classified back by Eq. 5, wholly behind the roof's rear
//!   extent.
//! * **Yards end at fences**: of a yard's side of the house, only the parts
//!   that reach the roof without crossing a fence are its yard
//!   ([`DescentConfig::fences_bound_yards`]); a fence hidden under a tree
//!   canopy is continued along its line ([`super::fences`]).
//! * **Front paved area**: paved pixels of the paved segment that touches the roof
//!   (Eq. 2's segment, and any other paved segment touching the roof; any paved
//!   pixel when there is none), on the
//!   front half-plane of Eq. 5, within
//!   [`DescentConfig::max_front_paved_distance_m`] of the roof and short of the
//!   first street-like band: the driveway and walkway, not the street. Its
//!   ownership is decided per connected part: a part that touches the
//!   recipient's roof and no other is the recipient's whole (a driveway may run
//!   nearer the neighbour's house than ours), any other part keeps only its
//!   pixels in the roof's Voronoi cell. Pixels whose paved run across the lot
//!   is longer than the house is wide plus 4 m either side are a sidewalk or
//!   road the street band missed, and are dropped
//!   ([`DescentConfig::drop_street_runs`]).
//!
//! Segments of the region smaller than the noise threshold are dropped.

use super::components::{Components, Connectivity, Segment, connected_components};
use super::config::DescentConfig;
use super::edt::{DistanceField, PixelSpacing, distance_transform};
use super::fences::{cut_along, fence_lines};
use super::mask::PixelMask;
use super::orientation::{FrontEstimate, FrontMethod};
use super::street_band::STREET_BAND_SIDE_EXTENSION_M;
use super::yards::YardSplit;
use doorstep_core::{AerialClass, DeliveryTarget, LabelMap};
use glam::Vec2;
use serde::{Deserialize, Serialize};

/// Where the drone descends.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RegionKind {
    /// The paved area in front of the house (driveway, walkway).
    FrontPaved,
    /// The lawn in front of the house.
    FrontYard,
    /// The lawn behind the house.
    BackYard,
}

impl RegionKind {
    /// The paper's mapping from the delivery target to the descent region.
    pub fn for_target(target: DeliveryTarget) -> Self {
        match target {
            DeliveryTarget::FrontDoor | DeliveryTarget::FrontPaved => RegionKind::FrontPaved,
            DeliveryTarget::FrontYard => RegionKind::FrontYard,
            DeliveryTarget::BackYard => RegionKind::BackYard,
        }
    }

    /// Lower-case name (`front-paved`, ...).
    pub fn name(self) -> &'static str {
        match self {
            RegionKind::FrontPaved => "front-paved",
            RegionKind::FrontYard => "front-yard",
            RegionKind::BackYard => "back-yard",
        }
    }

    /// Which side of the house the region lies on: `+1` front, `-1` back.
    pub fn side(self) -> f32 {
        match self {
            RegionKind::BackYard => -1.0,
            _ => 1.0,
        }
    }
}

/// The pixels where the drone may descend.
#[derive(Debug, Clone, PartialEq)]
pub struct DescentRegion {
    /// Which region.
    pub kind: RegionKind,
    /// Its pixels.
    pub mask: PixelMask,
    /// `c_descend` of Eq. 6: the mean of its pixel centres; `None` when empty.
    pub centroid_px: Option<Vec2>,
    /// Number of pixels.
    pub area_px: usize,
    /// How the safe spot is chosen among the safe pixels.
    pub spot_rule: SpotRule,
}

/// How [`super::find_safe_spot`] chooses among the region's safe pixels.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum SpotRule {
    /// Nearest the roof and the house's axis: the yards and the paved area.
    #[default]
    NearRoof,
    /// Nearest this pixel: a place to hover in front of the door (the door
    /// prior, `super::door_prior`, or a drop point known from outside).
    Toward(Vec2),
    /// A random safe pixel, for the frontier baseline's "random open spot
    /// in front of the house": each pixel's ground point, in
    /// [`RANDOM_SPOT_CELL_M`] world cells, is hashed with `seed` and the
    /// smallest hash wins, so that the draw stays on the same ground from
    /// one view to the next.
    Random {
        /// The draw's seed.
        seed: u64,
    },
}

/// The world cell (m) [`SpotRule::Random`] draws in.
pub const RANDOM_SPOT_CELL_M: f32 = 0.5;

impl SpotRule {
    /// Whether the spot is a place to hover in front of the door rather
    /// than to land on.
    pub fn is_for_the_door(&self) -> bool {
        !matches!(self, SpotRule::NearRoof)
    }
}

/// What [`descent_region`] needs to know about the house.
#[derive(Debug, Clone, Copy)]
pub struct HouseContext<'a> {
    /// The label map.
    pub labels: &'a LabelMap,
    /// The recipient's roof segment.
    pub roof: &'a Segment,
    /// Distance from every pixel to the recipient's roof (m).
    pub roof_distance_m: &'a DistanceField,
    /// Distance from every pixel to the nearest *other* roof (m; infinite if none).
    pub other_roofs_distance_m: &'a DistanceField,
    /// The house orientation.
    pub front: &'a FrontEstimate,
    /// The front/back grass split.
    pub yards: &'a YardSplit,
    /// The paved segments the orientation step used.
    pub paved: &'a Components,
    /// Ground size of a pixel (m).
    pub m_per_px: f32,
    /// Segments under this many pixels are noise.
    pub min_area_px: usize,
}

/// The descent region of `kind` (see the module docs for the rules).
pub fn descent_region(
    kind: RegionKind,
    house: &HouseContext<'_>,
    config: &DescentConfig,
) -> DescentRegion {
    let lateral_m = match kind {
        RegionKind::FrontPaved => config.paved_lateral_margin_m,
        RegionKind::FrontYard | RegionKind::BackYard => config.lateral_margin_m,
    };
    descent_region_widened(kind, house, config, lateral_m, 0.0)
}

/// [`descent_region`] reaching `lateral_m` beyond the roof's sides, keeping only
/// pixels at least `ownership_margin_m` nearer the recipient's roof than any
/// other roof (the planner's yard fallback, [`DescentConfig::yard_fallback_lateral_m`]).
pub fn descent_region_widened(
    kind: RegionKind,
    house: &HouseContext<'_>,
    config: &DescentConfig,
    lateral_m: f32,
    ownership_margin_m: f32,
) -> DescentRegion {
    let labels = house.labels;
    let (w, h) = (labels.width(), labels.height());
    let f = house.front.front_px;
    let c = house.front.roof_centroid_px;
    let s_of = |u: usize, v: usize| (Vec2::new(u as f32 + 0.5, v as f32 + 0.5) - c).dot(f);
    let (mut roof_front_s, mut roof_back_s) = (f32::NEG_INFINITY, f32::INFINITY);
    for p in &house.roof.pixels {
        let s = (p.center() - c).dot(f);
        roof_front_s = roof_front_s.max(s);
        roof_back_s = roof_back_s.min(s);
    }
    let m_per_px = house.m_per_px.max(f32::MIN_POSITIVE);
    let street_limit_s = house.front.street_offset_px.map_or(f32::INFINITY, |o| {
        let margin_m = match kind {
            RegionKind::FrontPaved => config.paved_street_margin_m,
            RegionKind::FrontYard | RegionKind::BackYard => config.street_margin_m,
        };
        o - margin_m / m_per_px
    });
    let ours = |u: usize, v: usize, max_m: f32| {
        let d = house.roof_distance_m.get(u, v).unwrap_or(f32::INFINITY);
        let o = house
            .other_roofs_distance_m
            .get(u, v)
            .unwrap_or(f32::INFINITY);
        d <= max_m && d + ownership_margin_m <= o
    };
    // Eq. 2's segment when there is one (it joins the house to the street);
    // any paved pixel otherwise.
    let paved_segment = match house.front.method {
        FrontMethod::LargestBorderPaved => None,
        _ => house.front.paved_segment,
    };
    // Paved segments that touch the roof besides Eq. 2's: a driveway whose
    // link to the street the segmenter broke (a curb, a shadow read as grass)
    // still leads to the house.
    let touching_roof: Vec<bool> = house
        .paved
        .segments
        .iter()
        .map(|seg| {
            seg.pixels.iter().any(|p| {
                house
                    .roof_distance_m
                    .get(p.u as usize, p.v as usize)
                    .is_some_and(|d| d <= config.touch_gap_m)
            })
        })
        .collect();
    let side = f.perp();
    let (mut t_min, mut t_max) = (f32::INFINITY, f32::NEG_INFINITY);
    for p in &house.roof.pixels {
        let t = (p.center() - c).dot(side);
        t_min = t_min.min(t);
        t_max = t_max.max(t);
    }
    let lateral_px = lateral_m / m_per_px;
    let within_width = |u: usize, v: usize| {
        let t = (Vec2::new(u as f32 + 0.5, v as f32 + 0.5) - c).dot(side);
        t >= t_min - lateral_px && t <= t_max + lateral_px
    };
    let mask = PixelMask::from_fn(w, h, |u, v| {
        within_width(u, v)
            && match kind {
                RegionKind::FrontYard => {
                    let s = s_of(u, v);
                    house.yards.front.get(u, v)
                        && s > roof_front_s
                        && s < street_limit_s
                        && ours(u, v, config.max_yard_distance_m)
                }
                RegionKind::BackYard => {
                    house.yards.back.get(u, v)
                        && s_of(u, v) < roof_back_s
                        && ours(u, v, config.max_yard_distance_m)
                }
                RegionKind::FrontPaved => {
                    let s = s_of(u, v);
                    let in_segment = match paved_segment {
                        Some(i) => house.paved.segment_at(u, v).is_some_and(|k| {
                            k == i || touching_roof.get(k).copied().unwrap_or(false)
                        }),
                        None => labels.get(u, v) == Some(AerialClass::Paved),
                    };
                    // Ownership is settled per part below.
                    in_segment
                        && s >= 0.0
                        && s < street_limit_s
                        && house.roof_distance_m.get(u, v).unwrap_or(f32::INFINITY)
                            <= config.max_front_paved_distance_m
                }
            }
    });
    let mask = match kind {
        RegionKind::FrontPaved => {
            let mask = if config.drop_street_runs {
                let width_px = t_max - t_min;
                let along = house.front.street_dir_px.unwrap_or(side);
                drop_street_runs(&mask, labels, along, width_px, m_per_px)
            } else {
                mask
            };
            let mask = paved_parts_we_own(
                &mask,
                house.roof_distance_m,
                house.other_roofs_distance_m,
                config,
                &ours,
            );
            open_mask(&mask, 0.5 * config.paved_min_width_m / m_per_px)
        }
        RegionKind::FrontYard | RegionKind::BackYard if config.fences_bound_yards => {
            // The yard's side of the house, obstacles included (a tree does
            // not cut a yard in two), fences and roofs excluded; only its
            // parts that reach the recipient's roof are its yard.
            let side_of_house = |u: usize, v: usize| {
                let s = s_of(u, v);
                match kind {
                    RegionKind::FrontYard => s > roof_front_s && s < street_limit_s,
                    _ => s < roof_back_s,
                }
            };
            let open = PixelMask::from_fn(w, h, |u, v| {
                within_width(u, v)
                    && side_of_house(u, v)
                    && ours(u, v, config.max_yard_distance_m)
                    && !matches!(
                        labels.get(u, v),
                        Some(AerialClass::Fence | AerialClass::Roof)
                    )
            });
            // Fences hidden under a canopy are continued (see
            // [`super::fences`]): the lawn behind a tree at the back fence
            // is not the yard.
            let open = cut_along(&open, &fence_lines(labels, m_per_px));
            let inside = parts_reaching_the_roof(&open, house.roof_distance_m, config);
            mask.and(&inside)
        }
        RegionKind::FrontYard | RegionKind::BackYard => mask,
    };
    let parts = connected_components(&mask, config.connectivity, house.min_area_px);
    let mut clean = PixelMask::new(w, h);
    for seg in &parts.segments {
        for p in &seg.pixels {
            clean.set(p.u as usize, p.v as usize, true);
        }
    }
    DescentRegion {
        spot_rule: SpotRule::NearRoof,
        kind,
        centroid_px: clean.centroid(),
        area_px: clean.count(),
        mask: clean,
    }
}

/// Largest gap of other labels a street run may have (m): the segmenter
/// reads a few pixels of a sidewalk as grass.
const STREET_RUN_MAX_GAP_M: f32 = 0.6;
/// Runs are followed this far either side of the street's direction (deg)
/// ...: a ray 2 deg off stays on a 1.5 m sidewalk for 20 m. Wider, the rays
/// from the driveway's last metre before the sidewalk turn into it and run
/// on, and the driveway loses the end where its room often is (see
/// docs/descent.md, 'Cases behind the rules', street runs).
const STREET_RUN_MAX_TILT_DEG: f32 = 2.0;
/// ... in this many directions (1 deg apart).
const STREET_RUN_DIRECTIONS: usize = 5;

/// `candidates` without its street-like pixels: those whose run of paved
/// pixels across the lot (along `side`: the fitted street's direction, else
/// perpendicular to the front) is
/// longer than the house is wide (`width_px`) plus
/// [`STREET_BAND_SIDE_EXTENSION_M`] on each side. A sidewalk or road crosses
/// the whole lot; a driveway, a walkway or a parking pad does not. Cars and
/// trees over the run and gaps of up to [`STREET_RUN_MAX_GAP_M`] do not end
/// it. The street band of the orientation step cuts the front regions at
/// the first such band it finds along the front; this catches the pieces it
/// misses where the segmenter broke the band, which would otherwise put a
/// spot on the sidewalk where the walkway meets it (see docs/descent.md,
/// 'Cases behind the rules', street runs).
fn drop_street_runs(
    candidates: &PixelMask,
    labels: &LabelMap,
    side: Vec2,
    width_px: f32,
    m_per_px: f32,
) -> PixelMask {
    let (w, h) = (candidates.width(), candidates.height());
    let side = side.normalize_or_zero();
    if side == Vec2::ZERO || !width_px.is_finite() {
        return candidates.clone();
    }
    let limit_px = width_px + 2.0 * STREET_BAND_SIDE_EXTENSION_M / m_per_px;
    let max_gap_px = STREET_RUN_MAX_GAP_M / m_per_px;
    let passable = |q: Vec2| {
        super::mask::pixel_containing(q, w, h).map(|px| {
            matches!(
                labels.get(px.u as usize, px.v as usize),
                Some(AerialClass::Paved | AerialClass::Car | AerialClass::Tree)
            )
        })
    };
    // Half-pixel steps from the pixel's centre until a gap longer than the
    // tolerance or the image border; the border ends the run where it is,
    // so a run cut by the border counts only what is seen.
    let reach = |start: Vec2, dir: Vec2| {
        let (mut last_paved, mut t) = (0.0f32, 0.0f32);
        loop {
            t += 0.5;
            match passable(start + dir * t) {
                None => return last_paved,
                Some(true) => last_paved = t,
                Some(false) if t - last_paved > max_gap_px => return last_paved,
                Some(false) => {}
            }
            if t > limit_px {
                return t;
            }
        }
    };
    // The fitted street is a degree or so off its sidewalk at times, and
    // over 20 m a ray 3 deg off leaves a 1.5 m sidewalk: try directions
    // within [`STREET_RUN_MAX_TILT_DEG`] of `side` and keep the longest run.
    let dirs: Vec<Vec2> = (0..STREET_RUN_DIRECTIONS)
        .map(|k| {
            let f = k as f32 / (STREET_RUN_DIRECTIONS - 1) as f32;
            Vec2::from_angle(((2.0 * f - 1.0) * STREET_RUN_MAX_TILT_DEG).to_radians()).rotate(side)
        })
        .collect();
    PixelMask::from_fn(w, h, |u, v| {
        if !candidates.get(u, v) {
            return false;
        }
        let c = Vec2::new(u as f32 + 0.5, v as f32 + 0.5);
        dirs.iter()
            .all(|&d| reach(c, d) + reach(c, -d) + 1.0 <= limit_px)
    })
}

/// The connected parts of `open` (4-connected, so a fence drawn one pixel
/// thin on a diagonal still separates) with a pixel within
/// [`DescentConfig::touch_gap_m`] of the recipient's roof. A fence runs along
/// a lot line, so the lawn beyond it is not the recipient's, however near
/// their roof it looks; see [`DescentConfig::fences_bound_yards`].
fn parts_reaching_the_roof(
    open: &PixelMask,
    roof_distance_m: &DistanceField,
    config: &DescentConfig,
) -> PixelMask {
    let parts = connected_components(open, Connectivity::Four, 1);
    let mut inside = PixelMask::new(open.width(), open.height());
    for seg in &parts.segments {
        let reaches = seg.pixels.iter().any(|p| {
            roof_distance_m
                .get(p.u as usize, p.v as usize)
                .is_some_and(|d| d <= config.touch_gap_m)
        });
        if reaches {
            for p in &seg.pixels {
                inside.set(p.u as usize, p.v as usize, true);
            }
        }
    }
    inside
}

/// The front paved candidates (cut at the street) that are the recipient's: a
/// connected part that touches the recipient's roof (within
/// [`DescentConfig::touch_gap_m`]) and no other roof is a driveway or walkway
/// leading to this house only, and is kept whole even where it passes nearer
/// a neighbour's roof (two houses close together, the driveway between them);
/// every other part keeps only its pixels in the roof's Voronoi cell (`ours`).
fn paved_parts_we_own(
    candidates: &PixelMask,
    roof_distance_m: &DistanceField,
    other_roofs_distance_m: &DistanceField,
    config: &DescentConfig,
    ours: &dyn Fn(usize, usize, f32) -> bool,
) -> PixelMask {
    let (w, h) = (candidates.width(), candidates.height());
    let parts = connected_components(candidates, config.connectivity, 1);
    let mut out = PixelMask::new(w, h);
    for part in &parts.segments {
        let nearest = |field: &DistanceField| {
            part.pixels
                .iter()
                .map(|p| {
                    field
                        .get(p.u as usize, p.v as usize)
                        .unwrap_or(f32::INFINITY)
                })
                .fold(f32::INFINITY, f32::min)
        };
        let attached_to_us_only = nearest(roof_distance_m) <= config.touch_gap_m
            && nearest(other_roofs_distance_m) > config.touch_gap_m;
        for p in &part.pixels {
            let (u, v) = (p.u as usize, p.v as usize);
            if attached_to_us_only || ours(u, v, config.max_front_paved_distance_m) {
                out.set(u, v, true);
            }
        }
    }
    out
}

/// Morphological opening by a disc of `radius_px`: the pixels of `mask` within
/// `radius_px` of a pixel that lies more than `radius_px` inside it. Parts
/// narrower than twice the radius vanish, the rest keeps its shape. It drops
/// the slivers a segmenter leaves along a region's cut-off line (a one-pixel
/// strip of sidewalk left before a street edge found a pixel late), which are
/// far from every obstacle and so look like the best spot.
fn open_mask(mask: &PixelMask, radius_px: f32) -> PixelMask {
    if radius_px.is_nan() || radius_px <= 0.0 {
        return mask.clone();
    }
    let (w, h) = (mask.width(), mask.height());
    let unit = PixelSpacing {
        along_u: 1.0,
        along_v: 1.0,
    };
    let outside = PixelMask::from_fn(w, h, |u, v| !mask.get(u, v));
    let to_outside = distance_transform(&outside, unit);
    let core = PixelMask::from_fn(w, h, |u, v| {
        to_outside.get(u, v).is_some_and(|d| d > radius_px)
    });
    if core.is_empty() {
        return core;
    }
    let to_core = distance_transform(&core, unit);
    PixelMask::from_fn(w, h, |u, v| {
        mask.get(u, v) && to_core.get(u, v).is_some_and(|d| d <= radius_px)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn opening_drops_a_one_pixel_sliver_and_keeps_the_driveway() {
        // A 6 px wide driveway (rows 0..20, columns 2..8) with a 1 px strip
        // running off along row 19 to column 30.
        let m = PixelMask::from_fn(32, 20, |u, v| (2..8).contains(&u) || (v == 19 && u < 30));
        let opened = open_mask(&m, 1.5);
        assert!(opened.get(4, 10) && opened.get(2, 0) && opened.get(7, 19));
        assert!((12..30).all(|u| !opened.get(u, 19)), "the sliver survived");
        assert_eq!(open_mask(&m, 0.0), m);
    }

    #[test]
    fn a_sidewalk_across_the_lot_is_dropped_and_the_driveway_kept() {
        // 0.25 m/px, 120 x 80 px. A 10 m wide house (t in 40..80) faces +v;
        // a 2.5 m driveway (columns 50..60) runs down to a sidewalk (rows
        // 60..66) that crosses the whole view, a car parked on it and a
        // 0.5 m gap the segmenter read as grass; a 7 m wide parking pad
        // (columns 70..98, rows 40..52) joins the driveway.
        let labels = LabelMap::from_fn(120, 80, |u, v| {
            if (60..66).contains(&v) {
                match u {
                    20..=27 => AerialClass::Car,
                    100..=101 => AerialClass::Grass,
                    _ => AerialClass::Paved,
                }
            } else if (50..60).contains(&u) && (30..60).contains(&v)
                || (70..98).contains(&u) && (40..52).contains(&v)
            {
                AerialClass::Paved
            } else {
                AerialClass::Grass
            }
        });
        let candidates = PixelMask::from_labels(&labels, |c| c == AerialClass::Paved);
        let kept = drop_street_runs(&candidates, &labels, Vec2::X, 40.0, 0.25);
        assert!(
            (60..66).all(|v| (0..120).all(|u| !kept.get(u, v))),
            "the sidewalk stayed"
        );
        assert!(kept.get(55, 35) && kept.get(55, 59), "the driveway went");
        assert!(kept.get(72, 45) && kept.get(96, 50), "the pad went");
        // Seen only 10 m wide (the image border cuts it), the sidewalk piece
        // is too short to tell from a walkway and stays.
        let seen = LabelMap::from_fn(40, 80, |u, v| {
            labels.get(u, v).unwrap_or(AerialClass::Grass)
        });
        let candidates = PixelMask::from_labels(&seen, |c| c == AerialClass::Paved);
        let kept = drop_street_runs(&candidates, &seen, Vec2::X, 40.0, 0.25);
        assert!(kept.get(10, 62) && kept.get(35, 63));
    }

    #[test]
    fn targets_map_to_regions_as_in_the_paper() {
        assert_eq!(
            RegionKind::for_target(DeliveryTarget::FrontDoor),
            RegionKind::FrontPaved
        );
        assert_eq!(
            RegionKind::for_target(DeliveryTarget::FrontPaved),
            RegionKind::FrontPaved
        );
        assert_eq!(
            RegionKind::for_target(DeliveryTarget::FrontYard),
            RegionKind::FrontYard
        );
        assert_eq!(
            RegionKind::for_target(DeliveryTarget::BackYard),
            RegionKind::BackYard
        );
        assert_eq!(RegionKind::BackYard.name(), "back-yard");
    }

    #[test]
    fn a_driveway_touching_only_our_roof_is_ours_even_nearer_the_neighbour() {
        // Our roof: columns 0..8 of rows 0..6; the neighbour's, deeper: columns
        // 13..24 of rows 0..12. Our driveway leaves our roof at columns 7..10 and
        // runs down between the houses, lower down nearer the neighbour's roof
        // than ours; a second strip (columns 16..19) leaves the neighbour's roof.
        // 0.25 m pixels: adjacent pixels touch (touch_gap_m 0.75), 4 apart do not.
        let (w, h) = (24, 20);
        let unit = PixelSpacing {
            along_u: 0.25,
            along_v: 0.25,
        };
        let our_roof = PixelMask::from_fn(w, h, |u, v| v < 6 && u < 8);
        let their_roof = PixelMask::from_fn(w, h, |u, v| v < 12 && u >= 13);
        let ours_d = distance_transform(&our_roof, unit);
        let theirs_d = distance_transform(&their_roof, unit);
        let drive = |u: usize, v: usize| {
            (v >= 6 && (7..10).contains(&u)) || (v >= 12 && (16..19).contains(&u))
        };
        let candidates = PixelMask::from_fn(w, h, drive);
        let voronoi = |u: usize, v: usize, _max: f32| {
            ours_d.get(u, v).unwrap_or(f32::INFINITY) <= theirs_d.get(u, v).unwrap_or(f32::INFINITY)
        };
        let cfg = DescentConfig::default();
        let kept = paved_parts_we_own(&candidates, &ours_d, &theirs_d, &cfg, &voronoi);
        assert!(!voronoi(9, 15, 0.0), "the fixture must test the rule");
        assert!(
            (6..20).all(|v| (7..10).all(|u| kept.get(u, v))),
            "our driveway is ours whole"
        );
        assert!(
            (12..20).all(|v| (16..19).all(|u| !kept.get(u, v))),
            "theirs is not"
        );
        // A part touching both roofs keeps only its Voronoi pixels.
        let shared = PixelMask::from_fn(w, h, |u, v| (6..9).contains(&v) && (7..13).contains(&u));
        let kept = paved_parts_we_own(&shared, &ours_d, &theirs_d, &cfg, &voronoi);
        assert!(kept.get(8, 7) && !kept.get(12, 7));
    }
}
