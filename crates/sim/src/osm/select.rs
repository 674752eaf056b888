//! Choosing the houses of a map and laying out each one's lot.
//!
//! A building is a *house* when it is tagged as one (`house`, `detached`,
//! `residential`, `semidetached_house`, `bungalow`, ...) and has a plausible
//! size, or is an untagged `building=yes` of a house's size
//! ([`UNTAGGED_HOUSE_M2`]). It is *usable* when, in addition,
//!
//! 1. a drivable street passes within [`MAX_STREET_DISTANCE_M`] of it,
//! 2. it stands alone (no other building within [`ATTACHED_GAP_M`]),
//! 3. one of its walls, at least [`MIN_DOOR_WALL_M`] long, faces a street:
//!    the front door goes at that wall's midpoint, on its outward normal,
//! 4. a lot can be drawn around it (below) that holds the whole house and
//!    leaves a front and a back yard, and
//! 5. a driveway can run from the street to its front without crossing any
//!    other building.
//!
//! **Lots.** Real cadastral boundaries are not in OpenStreetMap, so the land is
//! split between neighbours by nearest footprint, the way a Voronoi diagram of
//! the footprints would: for every neighbouring building that claims land
//! (house candidates, and anything else larger than a shed, [`LAND_CLAIM_MIN_M2`]), the lot is
//! clipped by the perpendicular bisector of the shortest segment between the
//! two convex hulls (which separates the two buildings). It is further clipped
//! by the edge of every street and footpath corridor it reaches (centreline
//! offset by half the width plus [`ROAD_VERGE_M`]) and bounded to
//! [`LOT_SIDE_MAX_M`] beside and [`LOT_BACK_MAX_M`] behind the house. Each lot is
//! thus an intersection of half-planes: convex, simple, and disjoint from its
//! neighbours' lots (both sides of a pair use the same bisector). Small
//! outbuildings (sheds, saunas, garages) claim no land: they stand in the lot
//! around them as obstacles.

use glam::DVec2;

use super::features::{Building, MapFeatures, SkipCounts, SkipReason, Street};
use super::polygon::{self, HalfPlane};
use super::read::tag;

/// The farthest a house may stand from a drivable street's centreline (m).
pub const MAX_STREET_DISTANCE_M: f64 = 40.0;
/// Footprint range for an untagged `building=yes` to count as a house (m^2).
pub const UNTAGGED_HOUSE_M2: std::ops::RangeInclusive<f64> = 50.0..=400.0;
/// Footprint range for a house-tagged building to be believed (m^2).
pub const TAGGED_HOUSE_M2: std::ops::RangeInclusive<f64> = 30.0..=600.0;
/// `building=*` values that are houses.
pub const HOUSE_TAGS: &[&str] = &[
    "house",
    "detached",
    "residential",
    "semidetached_house",
    "bungalow",
    "farm",
];
/// `building=*` values that never claim land of their own.
pub const OUTBUILDING_TAGS: &[&str] = &[
    "garage",
    "garages",
    "shed",
    "carport",
    "hut",
    "roof",
    "sauna",
    "greenhouse",
    "kiosk",
];
/// Buildings smaller than this claim no land of their own (m^2).
pub const LAND_CLAIM_MIN_M2: f64 = 40.0;
/// Buildings closer than this to another building count as attached (m).
pub const ATTACHED_GAP_M: f64 = 0.3;
/// Shortest wall that can hold the front door (m).
pub const MIN_DOOR_WALL_M: f64 = 2.0;
/// How far the lot may extend beside the house (m).
pub const LOT_SIDE_MAX_M: f64 = 15.0;
/// How far the lot may extend behind the house (m).
pub const LOT_BACK_MAX_M: f64 = 25.0;
/// Unpaved margin between the carriageway edge and a lot (m).
pub const ROAD_VERGE_M: f64 = 0.5;
/// Smallest front yard (lot area in front of the door wall) (m^2).
pub const MIN_FRONT_YARD_M2: f64 = 10.0;
/// Smallest back yard (lot area behind the house's rearmost point) (m^2).
pub const MIN_BACK_YARD_M2: f64 = 20.0;
/// Driveway width (m).
pub const DRIVEWAY_WIDTH_M: f64 = 3.0;
/// Walkway width (m).
pub const WALKWAY_WIDTH_M: f64 = 1.2;
/// Front door width (m).
pub const DOOR_WIDTH_M: f64 = 1.0;
/// A driveway or walkway must run within this angle of the door wall's
/// normal (cosine).
pub const MIN_PATH_ALIGNMENT_COS: f64 = 0.5;
/// Buildings and streets farther than this from a house do not shape its lot (m).
const NEIGHBOUR_RANGE_M: f64 = 60.0;

/// The layout of one usable house: its lot, front door, driveway and walkway.
#[derive(Debug, Clone, PartialEq)]
pub struct HousePlan {
    /// Lot polygon (convex, CCW, m).
    pub lot: Vec<DVec2>,
    /// Index of the footprint edge that holds the front door (edge `i` runs
    /// from vertex `i` to vertex `i + 1`).
    pub door_wall: usize,
    /// Front door centre on the wall (m).
    pub door_center: DVec2,
    /// Outward unit normal of the door wall (toward the street).
    pub door_normal: DVec2,
    /// Index into the map's streets of the street the house faces.
    pub street: usize,
    /// Distance from the door to that street's centreline (m).
    pub street_distance_m: f64,
    /// Driveway polygon, from the carriageway edge to the house front (CCW, m).
    pub driveway: Vec<DVec2>,
    /// Walkway polygon from the door toward the street or driveway (CCW, m).
    pub walkway: Vec<DVec2>,
    /// Lot area in front of the door wall (m^2).
    pub front_yard_m2: f64,
    /// Lot area behind the house (m^2).
    pub back_yard_m2: f64,
}

/// A usable house: a real footprint with its layout.
#[derive(Debug, Clone, PartialEq)]
pub struct OsmHouse {
    /// OSM id of the way (or multipolygon relation) of the footprint.
    pub osm_id: i64,
    /// Index of the building in the map's building list.
    pub building: usize,
    /// The `building=*` value.
    pub building_tag: String,
    /// Footprint area (m^2).
    pub area_m2: f64,
    /// Footprint area centroid in the map's local frame (m).
    pub centroid_m: DVec2,
    /// Latitude of the centroid (deg).
    pub lat_deg: f64,
    /// Longitude of the centroid (deg).
    pub lon_deg: f64,
    /// Footprint: the projected OSM polygon, simple, CCW, open (m).
    pub footprint_m: Vec<DVec2>,
    /// `building:levels`, when tagged.
    pub levels: Option<f32>,
    /// `height` (m), when tagged.
    pub height_m: Option<f32>,
    /// `roof:shape`, when tagged.
    pub roof_shape: Option<String>,
    /// Street address, when tagged.
    pub address: Option<String>,
    /// Lot, door, driveway and walkway.
    pub plan: HousePlan,
}

fn parse_f32(v: Option<&str>) -> Option<f32> {
    v.and_then(|s| s.trim().trim_end_matches('m').trim().parse::<f32>().ok())
        .filter(|x| x.is_finite() && *x > 0.0)
}

/// Whether a building is a house candidate; `Err` gives why not.
pub fn house_candidate(b: &Building) -> Result<(), SkipReason> {
    let t = b.building_tag();
    if HOUSE_TAGS.contains(&t) {
        if TAGGED_HOUSE_M2.contains(&b.area_m2) {
            Ok(())
        } else {
            Err(SkipReason::ImplausibleHouseSize)
        }
    } else if t == "yes" {
        if UNTAGGED_HOUSE_M2.contains(&b.area_m2) {
            Ok(())
        } else {
            Err(SkipReason::NotHouseSized)
        }
    } else {
        Err(SkipReason::NotAHouseType)
    }
}

/// Whether a building claims land of its own when lots are split.
pub fn claims_land(b: &Building) -> bool {
    house_candidate(b).is_ok()
        || (b.area_m2 >= LAND_CLAIM_MIN_M2 && !OUTBUILDING_TAGS.contains(&b.building_tag()))
}

fn bbox_gap(b: &Building, lo: DVec2, hi: DVec2) -> f64 {
    let dx = (b.bbox_min.x - hi.x).max(lo.x - b.bbox_max.x).max(0.0);
    let dy = (b.bbox_min.y - hi.y).max(lo.y - b.bbox_max.y).max(0.0);
    dx.max(dy)
}

/// Nearest point of a street's centreline to `p`: (distance, point, segment).
fn nearest_on_street(s: &Street, p: DVec2) -> (f64, DVec2, usize) {
    let mut best = (f64::INFINITY, p, 0);
    for (k, w) in s.points.windows(2).enumerate() {
        let (d, q) = polygon::point_segment(p, w[0], w[1]);
        if d < best.0 {
            best = (d, q, k);
        }
    }
    best
}

/// Distance along the ray `origin + t dir` (t in 0..max) to the first
/// crossing of the polyline, if any.
fn ray_polyline(origin: DVec2, dir: DVec2, max_t: f64, points: &[DVec2]) -> Option<f64> {
    let mut best: Option<f64> = None;
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        let e = b - a;
        let denom = dir.perp_dot(e);
        if denom.abs() < 1e-12 {
            continue;
        }
        let ao = a - origin;
        let t = ao.perp_dot(e) / denom;
        let u = ao.perp_dot(dir) / denom;
        if (0.0..=max_t).contains(&t) && (0.0..=1.0).contains(&u) && best.is_none_or(|b| t < b) {
            best = Some(t);
        }
    }
    best
}

struct Context<'a> {
    features: &'a MapFeatures,
}

impl Context<'_> {
    fn drivable(&self) -> impl Iterator<Item = (usize, &Street)> {
        self.features
            .streets
            .iter()
            .enumerate()
            .filter(|(_, s)| s.drivable)
    }

    /// Nearest drivable street to the footprint: (street index, distance).
    fn nearest_street(&self, fp: &[DVec2]) -> Option<(usize, f64)> {
        let mut best: Option<(usize, f64)> = None;
        for (i, s) in self.drivable() {
            let d = fp
                .iter()
                .map(|p| nearest_on_street(s, *p).0)
                .fold(f64::INFINITY, f64::min);
            if best.is_none_or(|(_, bd)| d < bd) {
                best = Some((i, d));
            }
        }
        best
    }

    /// Whether a polygon overlaps any building other than `own`.
    fn hits_building(&self, poly: &[DVec2], own: usize) -> bool {
        let mut lo = DVec2::splat(f64::INFINITY);
        let mut hi = DVec2::splat(f64::NEG_INFINITY);
        for p in poly {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        self.features.buildings.iter().enumerate().any(|(j, b)| {
            j != own && bbox_gap(b, lo, hi) <= 0.0 && polygon::polygons_overlap(&b.footprint, poly)
        })
    }

    /// Picks the door wall: the wall (long enough) whose outward ray reaches a
    /// drivable street soonest; ties within a metre go to the longer wall.
    fn door_wall(&self, fp: &[DVec2], own: usize) -> Option<(usize, DVec2, DVec2, usize, f64)> {
        let n = fp.len();
        let mut best: Option<(usize, DVec2, DVec2, usize, f64, f64)> = None;
        for i in 0..n {
            let (a, b) = (fp[i], fp[(i + 1) % n]);
            let len = a.distance(b);
            if len < MIN_DOOR_WALL_M {
                continue;
            }
            let e = (b - a) / len;
            let normal = DVec2::new(e.y, -e.x);
            let mid = (a + b) * 0.5;
            // The ray must leave the house: no other edge of the footprint in
            // front of this wall's midpoint.
            let start = mid + normal * 0.01;
            let blocked = (0..n).any(|j| {
                j != i
                    && ray_polyline(
                        start,
                        normal,
                        MAX_STREET_DISTANCE_M,
                        &[fp[j], fp[(j + 1) % n]],
                    )
                    .is_some()
            });
            if blocked {
                continue;
            }
            for (si, s) in self.drivable() {
                if let Some(t) = ray_polyline(mid, normal, MAX_STREET_DISTANCE_M, &s.points) {
                    // Nothing else standing between the door and the street.
                    let path = polygon::segment_quad(
                        mid + normal * 0.05,
                        mid + normal * t,
                        0.5 * DOOR_WIDTH_M,
                    );
                    if self.hits_building(&path, own) {
                        continue;
                    }
                    let better = match best {
                        None => true,
                        Some((.., bt, blen)) => t < bt - 1.0 || (t <= bt + 1.0 && len > blen),
                    };
                    if better {
                        best = Some((i, mid, normal, si, t, len));
                    }
                }
            }
        }
        best.map(|(i, mid, normal, si, t, _)| (i, mid, normal, si, t))
    }
}

/// Lays out one house candidate. `index` is the building's index.
fn plan_house(ctx: &Context<'_>, index: usize) -> Result<HousePlan, SkipReason> {
    let features = ctx.features;
    let house = &features.buildings[index];
    let fp = &house.footprint;

    let (_, street_d) = ctx.nearest_street(fp).ok_or(SkipReason::NoStreetNearby)?;
    if street_d > MAX_STREET_DISTANCE_M {
        return Err(SkipReason::NoStreetNearby);
    }
    for (j, b) in features.buildings.iter().enumerate() {
        if j != index
            && bbox_gap(b, house.bbox_min, house.bbox_max) <= ATTACHED_GAP_M
            && polygon::closest_points(fp, &b.footprint).0 <= ATTACHED_GAP_M
        {
            return Err(SkipReason::AttachedToBuilding);
        }
    }
    let (door_wall, door_center, normal, street, street_distance_m) = ctx
        .door_wall(fp, index)
        .ok_or(SkipReason::NoStreetFacingWall)?;
    let side = normal.perp();

    // House extents in the door frame (s along the wall, t along the normal).
    let (mut s_lo, mut s_hi, mut t_lo, mut t_hi) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for p in fp {
        let d = *p - door_center;
        s_lo = s_lo.min(d.dot(side));
        s_hi = s_hi.max(d.dot(side));
        t_lo = t_lo.min(d.dot(normal));
        t_hi = t_hi.max(d.dot(normal));
    }
    let mut lot = polygon::frame_rect(
        door_center,
        side,
        normal,
        DVec2::new(s_lo - LOT_SIDE_MAX_M, t_lo - LOT_BACK_MAX_M),
        DVec2::new(
            s_hi + LOT_SIDE_MAX_M,
            street_distance_m + MAX_STREET_DISTANCE_M,
        ),
    );
    let (lo, hi) = (house.bbox_min, house.bbox_max);

    // Street and path corridors.
    for s in &features.streets {
        let half = 0.5 * s.width_m + ROAD_VERGE_M;
        for w in s.points.windows(2) {
            let (a, b) = (w[0], w[1]);
            let dir = (b - a).normalize_or_zero();
            if dir == DVec2::ZERO {
                continue;
            }
            let nu = dir.perp();
            let sigma = if nu.dot(house.centroid - a) >= 0.0 {
                1.0
            } else {
                -1.0
            };
            let keep_normal = nu * sigma;
            let house_clear = fp.iter().all(|v| keep_normal.dot(*v - a) >= half + 0.05);
            if !house_clear {
                continue;
            }
            let corridor = polygon::segment_quad(a, b, half);
            if !polygon::polygons_overlap(&corridor, &lot) {
                continue;
            }
            lot = polygon::clip_half_plane(
                &lot,
                HalfPlane::through(a + keep_normal * half, -keep_normal),
            );
            if lot.is_empty() {
                return Err(SkipReason::LotTooSmall);
            }
        }
    }

    // Bisectors with neighbouring buildings that claim land.
    for (j, b) in features.buildings.iter().enumerate() {
        if j == index || !claims_land(b) || bbox_gap(b, lo, hi) > NEIGHBOUR_RANGE_M {
            continue;
        }
        let (mut d, mut pa, mut pb) = polygon::closest_points(&house.hull, &b.hull);
        if d <= 0.0 {
            (d, pa, pb) = polygon::closest_points(fp, &b.footprint);
        }
        if d <= 0.0 {
            return Err(SkipReason::AttachedToBuilding);
        }
        let mid = (pa + pb) * 0.5;
        lot = polygon::clip_half_plane(&lot, HalfPlane::through(mid, pb - pa));
        if lot.is_empty() {
            return Err(SkipReason::LotCutsHouse);
        }
    }

    let inside = fp.iter().all(|v| {
        polygon::contains_point(&lot, *v) || polygon::distance_to_boundary(&lot, *v) < 1e-6
    });
    if !inside {
        return Err(SkipReason::LotCutsHouse);
    }

    let front = polygon::clip_half_plane(
        &lot,
        HalfPlane::through(door_center + normal * t_hi.max(0.0), -normal),
    );
    let back = polygon::clip_half_plane(
        &lot,
        HalfPlane::through(door_center + normal * t_lo, normal),
    );
    let front_yard_m2 = polygon::signed_area(&front);
    let back_yard_m2 = polygon::signed_area(&back);
    if front_yard_m2 < MIN_FRONT_YARD_M2 || back_yard_m2 < MIN_BACK_YARD_M2 {
        return Err(SkipReason::LotTooSmall);
    }

    let street_ref = &features.streets[street];
    let road_half = 0.5 * street_ref.width_m;
    let path_to_street = |start: DVec2, half_width: f64| -> Option<Vec<DVec2>> {
        let (d, q, _) = nearest_on_street(street_ref, start);
        if d <= road_half {
            return None;
        }
        let dir = (q - start) / d;
        if dir.dot(normal) < MIN_PATH_ALIGNMENT_COS {
            return None;
        }
        let end = start + dir * (d - road_half + 0.2);
        // Test against the own house with the house end pulled back a little
        // (the path touches the wall by design).
        let probe = polygon::segment_quad(start + dir * 0.1, end, half_width);
        if polygon::polygons_overlap(&probe, fp) || ctx.hits_building(&probe, index) {
            return None;
        }
        Some(polygon::segment_quad(start, end, half_width))
    };

    let offset = 0.5 * DOOR_WIDTH_M + 1.0 + 0.5 * DRIVEWAY_WIDTH_M;
    let mut driveway = None;
    for k in [
        offset,
        -offset,
        offset + 2.0,
        -(offset + 2.0),
        offset + 4.0,
        -(offset + 4.0),
    ] {
        // Start on the front line of the house at this lateral position: the
        // farthest-forward footprint point within the driveway's width.
        let s_mid = k;
        let mut t_front: Option<f64> = None;
        let n = fp.len();
        for i in 0..n {
            let (a, b) = (fp[i] - door_center, fp[(i + 1) % n] - door_center);
            let (sa, sb) = (a.dot(side), b.dot(side));
            let (ta, tb) = (a.dot(normal), b.dot(normal));
            for s_q in [
                s_mid - 0.5 * DRIVEWAY_WIDTH_M,
                s_mid,
                s_mid + 0.5 * DRIVEWAY_WIDTH_M,
            ] {
                if (sa - s_q) * (sb - s_q) <= 0.0 && (sa - sb).abs() > 1e-9 {
                    let t = ta + (tb - ta) * (s_q - sa) / (sb - sa);
                    t_front = Some(t_front.map_or(t, |f: f64| f.max(t)));
                }
            }
        }
        let t0 = t_front.unwrap_or(0.0).max(0.0);
        let start = door_center + side * s_mid + normal * t0;
        if let Some(p) = path_to_street(start, 0.5 * DRIVEWAY_WIDTH_M) {
            driveway = Some(p);
            break;
        }
    }
    let driveway = driveway.ok_or(SkipReason::NoDrivewayPath)?;
    let walkway = path_to_street(door_center, 0.5 * WALKWAY_WIDTH_M).unwrap_or_else(|| {
        // Straight out of the door to the street along the wall normal.
        polygon::segment_quad(
            door_center,
            door_center + normal * (street_distance_m - road_half + 0.2),
            0.5 * WALKWAY_WIDTH_M,
        )
    });

    Ok(HousePlan {
        lot,
        door_wall,
        door_center,
        door_normal: normal,
        street,
        street_distance_m,
        driveway,
        walkway,
        front_yard_m2,
        back_yard_m2,
    })
}

/// Selects and lays out the usable houses of a map; returns them with the
/// count of buildings that were not usable, by reason.
pub fn select_houses(
    features: &MapFeatures,
    unproject: impl Fn(DVec2) -> (f64, f64),
) -> (Vec<OsmHouse>, SkipCounts) {
    use rayon::prelude::*;
    let ctx = Context { features };
    // Each house is laid out independently (in parallel); the results are
    // gathered in building order, so the outcome does not depend on threads.
    let plans: Vec<Result<HousePlan, SkipReason>> = (0..features.buildings.len())
        .into_par_iter()
        .map(|i| house_candidate(&features.buildings[i]).and_then(|()| plan_house(&ctx, i)))
        .collect();
    let mut skips = SkipCounts::default();
    let mut houses = Vec::new();
    for ((i, b), planned) in features.buildings.iter().enumerate().zip(plans) {
        match planned {
            Ok(plan) => {
                let (lat_deg, lon_deg) = unproject(b.centroid);
                let address = match (
                    tag(&b.tags, "addr:street"),
                    tag(&b.tags, "addr:housenumber"),
                ) {
                    (Some(s), Some(n)) => Some(format!("{s} {n}")),
                    (Some(s), None) => Some(s.to_string()),
                    _ => None,
                };
                houses.push(OsmHouse {
                    osm_id: b.osm_id,
                    building: i,
                    building_tag: b.building_tag().to_string(),
                    area_m2: b.area_m2,
                    centroid_m: b.centroid,
                    lat_deg,
                    lon_deg,
                    footprint_m: b.footprint.clone(),
                    levels: parse_f32(tag(&b.tags, "building:levels")),
                    height_m: parse_f32(tag(&b.tags, "height")),
                    roof_shape: tag(&b.tags, "roof:shape").map(str::to_string),
                    address,
                    plan,
                });
            }
            Err(r) => skips.add(r),
        }
    }
    (houses, skips)
}
