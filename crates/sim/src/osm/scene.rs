//! From map to scene: one usable house (the recipient) and its neighbourhood
//! as a [`Scene`].
//!
//! The scene's origin is the recipient's footprint centroid; every map point
//! `p` (local frame, m) becomes `(p - origin)` in world xy, and nothing else is
//! done to the footprints: they are the projected OSM polygons (the
//! [`Footprint::Polygon`] variant), with zero roof overhang so that the roof
//! seen from above is exactly the footprint.
//!
//! What OSM gives is used as given: footprints, streets (drivable ones become
//! scene streets, with their tagged or typical width, no sidewalk), trees
//! (`natural=tree` nodes), wood areas (filled with trees on a jittered grid,
//! except on house lots, which are yards: the wood begins at their boundary),
//! `building:levels`, `height` and `roof:shape`. What OSM does not say is drawn
//! from the seed: wall heights (one or two storeys), roof shape, pitch and
//! material, paving, a parked car, bushes along the walls, a yard tree or
//! two, and the light. Every other building within the neighbourhood (sheds,
//! saunas, apartment blocks, houses that are not usable) becomes a lot of its
//! own whose boundary hugs its footprint and whose house has no doors: those
//! lots come first in [`Scene::lots`] so that [`Scene::region_at`] reports a
//! shed standing in a back yard as a house, not as yard.

use glam::{DVec2, Vec2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use doorstep_core::rng::derive_seed;

use super::features::{Building, LandCover};
use super::polygon;
use super::select::{DOOR_WIDTH_M, OsmHouse};
use super::{NEIGHBOURHOOD_RADIUS_M, OSM_ATTRIBUTION, OsmMap};
use crate::geometry::{Lighting, LotId};
use crate::world::{
    Bush, Car, Door, DoorKind, DoorPlacement, Footprint, House, Lot, PavedArea, PavedKind, Paving,
    Roof, RoofKind, RoofMaterial, Scene, Street, Tree, WallMaterial, Window, wall_at,
};

/// Streets and trees this far beyond the neighbourhood radius still enter the scene (m).
pub const SCENE_MARGIN_M: f64 = 40.0;
/// Front door height (m).
pub const DOOR_HEIGHT_M: f32 = 2.1;
/// Storey height for `building:levels` (m).
pub const STOREY_HEIGHT_M: f32 = 2.8;
/// Tallest wall generated (m; the scene model accepts up to 40).
pub const MAX_WALL_HEIGHT_M: f32 = 30.0;
/// Lowest wall accepted (m): a door must fit under it.
pub const MIN_WALL_HEIGHT_M: f32 = 2.5;
/// Tree spacing when filling wood areas (m).
pub const WOOD_TREE_SPACING_M: f64 = 6.0;
/// Trees keep this far from any building wall, plus their canopy radius (m).
pub const TREE_WALL_CLEARANCE_M: f64 = 0.5;
/// Margin of the boundary drawn around buildings that are not usable houses (m).
pub const OTHER_BUILDING_LOT_MARGIN_M: f64 = 0.05;
/// Wall height of outbuildings under [`crate::osm::select::LAND_CLAIM_MIN_M2`] (m).
pub const OUTBUILDING_WALL_M: f32 = 2.6;
/// Window size and spacing on long walls (m).
const WINDOW_WIDTH_M: f32 = 1.2;
const WINDOW_HEIGHT_M: f32 = 1.2;
const WINDOW_SILL_M: f32 = 0.9;
const WINDOW_SPACING_M: f32 = 3.5;
/// Openings keep this far from a wall's ends (m).
const OPENING_END_MARGIN_M: f32 = 0.6;

fn to_world(p: DVec2, origin: DVec2) -> Vec2 {
    (p - origin).as_vec2()
}

fn ring_to_world(ring: &[DVec2], origin: DVec2) -> Vec<Vec2> {
    ring.iter().map(|p| to_world(*p, origin)).collect()
}

/// The scene polygon of a map footprint: the projected OSM polygon moved to
/// the scene origin. Tests compare scenes against this.
pub fn footprint_in_scene(footprint_m: &[DVec2], origin_m: DVec2) -> Vec<Vec2> {
    ring_to_world(footprint_m, origin_m)
}

fn wall_height(
    levels: Option<f32>,
    height_m: Option<f32>,
    pitched: bool,
    rng: &mut ChaCha8Rng,
) -> f32 {
    let h = match (levels, height_m) {
        (_, Some(h)) => {
            if pitched {
                0.7 * h
            } else {
                h
            }
        }
        (Some(l), None) => STOREY_HEIGHT_M * l.round().max(1.0) + 0.3,
        (None, None) => {
            if rng.random_bool(0.7) {
                rng.random_range(2.7..3.2)
            } else {
                rng.random_range(5.4..6.1)
            }
        }
    };
    h.clamp(MIN_WALL_HEIGHT_M, MAX_WALL_HEIGHT_M)
}

fn roof_for(shape: Option<&str>, rng: &mut ChaCha8Rng) -> Roof {
    let kind = match shape {
        Some("flat") => RoofKind::Flat,
        Some(_) => RoofKind::Hip,
        None => {
            if rng.random_bool(0.8) {
                RoofKind::Hip
            } else {
                RoofKind::Flat
            }
        }
    };
    let material = match kind {
        RoofKind::Flat => RoofMaterial::Membrane,
        _ => {
            if rng.random_bool(0.6) {
                RoofMaterial::Metal
            } else {
                RoofMaterial::Shingles
            }
        }
    };
    Roof {
        kind,
        pitch_deg: if kind == RoofKind::Flat {
            0.0
        } else {
            rng.random_range(18.0..32.0)
        },
        overhang_m: 0.0,
        material,
        color: None,
    }
}

/// Windows spread along the walls, away from the door.
fn windows(fp: &[Vec2], door: Vec2, wall_h: f32) -> Vec<Window> {
    let mut out = Vec::new();
    if wall_h < WINDOW_SILL_M + WINDOW_HEIGHT_M + 0.2 {
        return out;
    }
    let n = fp.len();
    for i in 0..n {
        let (a, b) = (fp[i], fp[(i + 1) % n]);
        let len = a.distance(b);
        let usable = len - 2.0 * OPENING_END_MARGIN_M - WINDOW_WIDTH_M;
        if usable < 0.0 || len < 3.0 {
            continue;
        }
        let count = ((usable / WINDOW_SPACING_M).floor() as usize + 1).min(6);
        let dir = (b - a) / len;
        for k in 0..count {
            let s = if count == 1 {
                0.5 * len
            } else {
                OPENING_END_MARGIN_M + 0.5 * WINDOW_WIDTH_M + usable * k as f32 / (count - 1) as f32
            };
            let p = a + dir * s;
            if p.distance(door) < 0.5 * (DOOR_WIDTH_M as f32 + WINDOW_WIDTH_M) + 0.4 {
                continue;
            }
            out.push(Window {
                position: p,
                sill_m: WINDOW_SILL_M,
                width_m: WINDOW_WIDTH_M,
                height_m: WINDOW_HEIGHT_M,
            });
        }
    }
    out
}

fn back_door(fp: &[Vec2], front_normal: Vec2) -> Option<Vec2> {
    let n = fp.len();
    (0..n)
        .filter_map(|i| {
            let (a, b) = (fp[i], fp[(i + 1) % n]);
            let len = a.distance(b);
            if len < 2.0 * OPENING_END_MARGIN_M + DOOR_WIDTH_M as f32 + 0.5 {
                return None;
            }
            let e = (b - a) / len;
            let normal = Vec2::new(e.y, -e.x);
            let facing = normal.dot(front_normal);
            (facing < -0.7).then_some(((a + b) * 0.5, len))
        })
        .max_by(|x, y| x.1.total_cmp(&y.1))
        .map(|(p, _)| p)
}

fn tree(position: Vec2, rng: &mut ChaCha8Rng) -> Tree {
    let height_m = rng.random_range(6.0..14.0);
    Tree {
        position,
        trunk_radius_m: rng.random_range(0.12..0.3),
        canopy_base_m: height_m * rng.random_range(0.25..0.45),
        height_m,
        canopy_radius_m: rng.random_range(1.8..3.5),
        lobes: rng.random_range(1..=3),
    }
}

struct Area<'a> {
    buildings: Vec<&'a Building>,
    paved: Vec<Vec<DVec2>>,
    streets: Vec<(Vec<DVec2>, f64)>,
}

impl Area<'_> {
    /// Whether a tree of canopy radius `r` at `p` stays clear of buildings,
    /// paving and roads.
    fn tree_fits(&self, p: DVec2, r: f64) -> bool {
        let clear = r + TREE_WALL_CLEARANCE_M;
        self.buildings
            .iter()
            .all(|b| polygon::distance_to_polygon(&b.footprint, p) > clear)
            && self
                .paved
                .iter()
                .all(|q| polygon::distance_to_polygon(q, p) > 0.5)
            && self.streets.iter().all(|(pts, half)| {
                pts.windows(2)
                    .all(|w| polygon::point_segment(p, w[0], w[1]).0 > *half + 0.5)
            })
    }
}

fn lighting(rng: &mut ChaCha8Rng) -> Lighting {
    let base = Lighting::default();
    Lighting {
        sun_azimuth_rad: rng.random_range(0.0..std::f32::consts::TAU),
        sun_elevation_rad: rng.random_range(35f32..65.0).to_radians(),
        sun_intensity: rng.random_range(0.85..1.1),
        ambient_intensity: rng.random_range(0.28..0.4),
        ..base
    }
}

/// A convex lot hugging a building: its convex hull pushed out by `margin`.
fn hugging_lot(b: &Building, margin: f64) -> Vec<DVec2> {
    let hull = &b.hull;
    let n = hull.len();
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let prev = hull[(i + n - 1) % n];
        let cur = hull[i];
        let next = hull[(i + 1) % n];
        let e0 = (cur - prev).normalize_or_zero();
        let e1 = (next - cur).normalize_or_zero();
        let n0 = DVec2::new(e0.y, -e0.x);
        let n1 = DVec2::new(e1.y, -e1.x);
        let bis = (n0 + n1).normalize_or_zero();
        let cos_half = bis.dot(n0).max(0.2);
        out.push(cur + bis * (margin / cos_half));
    }
    out
}

/// Builds the scene of house `index` (in [`OsmMap::houses`]) and its neighbours.
pub fn build_scene(map: &OsmMap, index: usize, seed: u64) -> Scene {
    let houses = map.houses();
    let recipient = &houses[index];
    let origin = recipient.centroid_m;
    let features = map.features();
    let scene_seed = derive_seed(seed, &format!("osm-house-{}", recipient.osm_id));
    let reach = NEIGHBOURHOOD_RADIUS_M + SCENE_MARGIN_M;

    // Lots with usable houses.
    let members = map.neighbourhood(index);
    let member_buildings: Vec<usize> = members.iter().map(|&i| houses[i].building).collect();

    // Every other building in reach.
    let near = |b: &Building| {
        let gap = (b.bbox_min - origin)
            .max(origin - b.bbox_max)
            .max(DVec2::ZERO)
            .length();
        gap <= NEIGHBOURHOOD_RADIUS_M
    };
    let others: Vec<&Building> = features
        .buildings
        .iter()
        .enumerate()
        .filter(|(i, b)| !member_buildings.contains(i) && near(b))
        .map(|(_, b)| b)
        .collect();

    // Drivable streets, cropped to the scene's reach (split into runs).
    let mut streets = Vec::new();
    let mut street_geo = Vec::new();
    for s in features.streets.iter().filter(|s| s.drivable) {
        let mut run: Vec<DVec2> = Vec::new();
        let flush =
            |run: &mut Vec<DVec2>, streets: &mut Vec<Street>, geo: &mut Vec<(Vec<DVec2>, f64)>| {
                if run.len() >= 2 {
                    streets.push(Street {
                        centerline: ring_to_world(run, origin),
                        road_width_m: s.width_m as f32,
                        verge_width_m: super::select::ROAD_VERGE_M as f32,
                        sidewalk_width_m: 0.0,
                    });
                    geo.push((run.clone(), 0.5 * s.width_m));
                }
                run.clear();
            };
        for w in s.points.windows(2) {
            let (d, _) = polygon::point_segment(origin, w[0], w[1]);
            if d <= reach {
                if run.is_empty() {
                    run.push(w[0]);
                }
                run.push(w[1]);
            } else {
                flush(&mut run, &mut streets, &mut street_geo);
            }
        }
        flush(&mut run, &mut streets, &mut street_geo);
    }

    let mut area = Area {
        buildings: features.buildings.iter().filter(|b| near(b)).collect(),
        paved: Vec::new(),
        streets: street_geo,
    };
    for &i in &members {
        area.paved.push(houses[i].plan.driveway.clone());
        area.paved.push(houses[i].plan.walkway.clone());
    }

    let mut lots: Vec<Lot> = Vec::new();
    let mut placed: Vec<Vec<DVec2>> = Vec::new();
    for b in &others {
        // Mapping errors can leave overlapping outlines: keep the first.
        if placed
            .iter()
            .any(|q| polygon::polygons_overlap(q, &b.footprint))
        {
            continue;
        }
        if members
            .iter()
            .any(|&i| polygon::polygons_overlap(&houses[i].footprint_m, &b.footprint))
        {
            continue;
        }
        placed.push(b.footprint.clone());
        let mut rng =
            ChaCha8Rng::seed_from_u64(derive_seed(scene_seed, &format!("building-{}", b.osm_id)));
        let shape = super::read::tag(&b.tags, "roof:shape");
        let roof = roof_for(shape, &mut rng);
        let levels = b
            .tags
            .iter()
            .find(|(k, _)| k == "building:levels")
            .and_then(|(_, v)| v.parse::<f32>().ok());
        let wall_height_m = if b.area_m2 < super::select::LAND_CLAIM_MIN_M2 && levels.is_none() {
            OUTBUILDING_WALL_M
        } else {
            wall_height(levels, None, roof.kind != RoofKind::Flat, &mut rng)
        };
        lots.push(Lot {
            boundary: ring_to_world(&hugging_lot(b, OTHER_BUILDING_LOT_MARGIN_M), origin),
            house: House {
                facing_rad: 0.0,
                footprint: Footprint::Polygon {
                    points: ring_to_world(&b.footprint, origin),
                },
                wall_height_m,
                roof,
                wall_material: WallMaterial::Siding,
                wall_color: None,
                garage: None,
                porch: None,
                doors: Vec::new(),
                windows: Vec::new(),
            },
            paved: Vec::new(),
            flower_beds: Vec::new(),
            trees: Vec::new(),
            bushes: Vec::new(),
            cars: Vec::new(),
            fences: Vec::new(),
        });
    }

    let mut recipient_lot: LotId = 0;
    for &i in &members {
        let h = &houses[i];
        if i == index {
            recipient_lot = lots.len() as LotId;
        }
        let mut rng =
            ChaCha8Rng::seed_from_u64(derive_seed(scene_seed, &format!("house-{}", h.osm_id)));
        lots.push(house_lot(h, origin, &area, &mut rng));
    }

    // Trees from OSM tree nodes and wood areas: on the lot that holds them,
    // else along the street.
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(scene_seed, "trees"));
    let mut tree_points: Vec<DVec2> = features
        .trees
        .iter()
        .map(|t| t.position)
        .filter(|p| p.distance(origin) <= reach)
        .collect();
    for w in features.land.iter().filter(|l| l.cover == LandCover::Wood) {
        let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
        for p in &w.ring {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        lo = lo.max(origin - DVec2::splat(reach));
        hi = hi.min(origin + DVec2::splat(reach));
        let mut y = lo.y;
        while y <= hi.y {
            let mut x = lo.x;
            while x <= hi.x {
                let jitter =
                    DVec2::new(rng.random_range(-0.35..0.35), rng.random_range(-0.35..0.35))
                        * WOOD_TREE_SPACING_M;
                let p = DVec2::new(x, y) + jitter;
                if p.distance(origin) <= reach && polygon::contains_point(&w.ring, p) {
                    tree_points.push(p);
                }
                x += WOOD_TREE_SPACING_M;
            }
            y += WOOD_TREE_SPACING_M;
        }
    }
    let n_mapped_trees = tree_points.len();
    let mut street_trees = Vec::new();
    let house_lots = lots.len() - members.len()..lots.len();
    for (k, p) in tree_points.into_iter().enumerate() {
        let t = tree(to_world(p, origin), &mut rng);
        if !area.tree_fits(p, t.canopy_radius_m as f64) {
            continue;
        }
        let owner = lots
            .iter()
            .position(|l| crate::world::plane::point_in_polygon(t.position, &l.boundary));
        match owner {
            // A lot is a yard: a wood mapped across it begins at its boundary
            // (OSM tree nodes stand where they are mapped).
            Some(l) if k >= n_mapped_trees && house_lots.contains(&l) => {}
            Some(l) => lots[l].trees.push(t),
            None => street_trees.push(t),
        }
    }

    let stem = map
        .source()
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("osm");
    Scene {
        name: format!("osm {stem} house {} (seed {seed})", recipient.osm_id),
        lighting: lighting(&mut ChaCha8Rng::seed_from_u64(derive_seed(
            scene_seed, "light",
        ))),
        streets,
        lots,
        recipient: recipient_lot,
        street_trees,
        street_cars: Vec::new(),
        attribution: Some(OSM_ATTRIBUTION.to_string()),
    }
}

fn house_lot(h: &OsmHouse, origin: DVec2, area: &Area<'_>, rng: &mut ChaCha8Rng) -> Lot {
    let plan = &h.plan;
    let fp = footprint_in_scene(&h.footprint_m, origin);
    let roof = roof_for(h.roof_shape.as_deref(), rng);
    let wall_height_m = wall_height(h.levels, h.height_m, roof.kind != RoofKind::Flat, rng);
    let door_pos = to_world(plan.door_center, origin);
    let normal = plan.door_normal.as_vec2();
    let mut doors = vec![Door {
        kind: DoorKind::Front,
        placement: Some(DoorPlacement::PlainSight),
        position: door_pos,
        width_m: DOOR_WIDTH_M as f32,
        height_m: DOOR_HEIGHT_M,
        recess_m: 0.0,
        color: None,
    }];
    if let Some(p) = back_door(&fp, normal) {
        doors.push(Door {
            kind: DoorKind::Back,
            placement: None,
            position: p,
            width_m: DOOR_WIDTH_M as f32,
            height_m: DOOR_HEIGHT_M,
            recess_m: 0.0,
            color: None,
        });
    }
    let mut windows = windows(&fp, door_pos, wall_height_m);
    windows.retain(|w| {
        doors
            .iter()
            .all(|d| d.position.distance(w.position) > 0.5 * (d.width_m + w.width_m) + 0.3)
    });

    let paving = match rng.random_range(0..3) {
        0 => Paving::Asphalt,
        1 => Paving::Concrete,
        _ => Paving::Pavers,
    };
    let driveway = ring_to_world(&plan.driveway, origin);
    let paved = vec![
        PavedArea {
            kind: PavedKind::Driveway,
            polygon: driveway.clone(),
            paving,
        },
        PavedArea {
            kind: PavedKind::Walkway,
            polygon: ring_to_world(&plan.walkway, origin),
            paving: Paving::Concrete,
        },
    ];

    // A car on the driveway half of the time, near the house end.
    let mut cars = Vec::new();
    let drive_len = plan.driveway[0].distance(plan.driveway[1]);
    if drive_len > 6.5 && rng.random_bool(0.5) {
        let dir = (plan.driveway[1] - plan.driveway[0]) / drive_len;
        let start = 0.5 * (plan.driveway[0] + plan.driveway[3]);
        let pos = start + dir * 3.2;
        cars.push(Car {
            position: to_world(pos, origin),
            heading_rad: dir.y.atan2(dir.x) as f32,
            length_m: 4.5,
            width_m: 1.8,
            height_m: 1.5,
            color: None,
        });
    }

    // Bushes along the back and side walls (not in front of the door).
    let mut bushes = Vec::new();
    let n = h.footprint_m.len();
    let count = rng.random_range(0..=3);
    for _ in 0..count {
        let i = rng.random_range(0..n);
        let (a, b) = (h.footprint_m[i], h.footprint_m[(i + 1) % n]);
        let len = a.distance(b);
        if len < 2.0 || i == plan.door_wall {
            continue;
        }
        let e = (b - a) / len;
        let out = DVec2::new(e.y, -e.x);
        let radius = rng.random_range(0.4..0.8);
        let p = a + e * rng.random_range(0.2..0.8) * len + out * (radius + 0.3);
        let blocked = area
            .paved
            .iter()
            .any(|q| polygon::distance_to_polygon(q, p) < radius + 0.2)
            || area
                .buildings
                .iter()
                .any(|bd| polygon::distance_to_polygon(&bd.footprint, p) < radius + 0.2)
            || !polygon::contains_point(&plan.lot, p);
        if !blocked {
            bushes.push(Bush {
                position: to_world(p, origin),
                radius_m: radius as f32,
                height_m: rng.random_range(0.6..1.3),
            });
        }
    }

    // A yard tree where the back yard has room for one.
    let mut trees = Vec::new();
    if rng.random_bool(0.6) {
        for _ in 0..8 {
            let back = plan.door_center - plan.door_normal * rng.random_range(8.0..20.0)
                + plan.door_normal.perp() * rng.random_range(-8.0..8.0);
            let t = tree(to_world(back, origin), rng);
            if polygon::contains_point(&plan.lot, back)
                && polygon::distance_to_boundary(&plan.lot, back) > 1.0
                && area.tree_fits(back, t.canopy_radius_m as f64 + 1.5)
            {
                trees.push(t);
                break;
            }
        }
    }

    let mut house = House {
        facing_rad: normal.y.atan2(normal.x),
        footprint: Footprint::Polygon { points: fp },
        wall_height_m,
        roof,
        wall_material: if rng.random_bool(0.8) {
            WallMaterial::Siding
        } else {
            WallMaterial::Brick
        },
        wall_color: None,
        garage: None,
        porch: None,
        doors,
        windows,
    };
    // Openings the scene model would not find on one wall (a vertex of a
    // short jog within the on-wall tolerance, say) are dropped; the front
    // door is kept whatever happens, and validation reports it if it is off.
    // (The same test as the scene validation: the opening's centre and both
    // ends lie on outside walls facing one way.)
    let fits = |p: Vec2, width_m: f32, h: &House| {
        wall_at(h, p).is_some_and(|w| {
            let half = 0.5 * width_m;
            [p - w.along * half, p + w.along * half]
                .iter()
                .all(|e| wall_at(h, *e).is_some_and(|we| we.normal.dot(w.normal) > 0.99))
        })
    };
    let probe = house.clone();
    house
        .windows
        .retain(|w| fits(w.position, w.width_m, &probe));
    house
        .doors
        .retain(|d| d.kind == DoorKind::Front || fits(d.position, d.width_m, &probe));

    Lot {
        boundary: ring_to_world(&plan.lot, origin),
        house,
        paved,
        flower_beds: Vec::new(),
        trees,
        bushes,
        cars,
        fences: Vec::new(),
    }
}
