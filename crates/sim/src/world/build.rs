//! Scene -> [`WorldGeometry`]: walls as cuboids, roofs as triangles, trees as
//! cylinders and ellipsoids, ground as prioritised patches, and the object
//! table. Colours the scene leaves open are drawn per lot and object from
//! fixed palettes with seeded jitter, so neighbouring houses differ but a
//! scene always builds to the same bytes.

use doorstep_core::AerialClass;
use doorstep_core::rng::{derive_seed, splitmix64};
use glam::{Vec2, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::model::{
    Bush, Car, DoorKind, FENCE_THICKNESS_M, Fence, Footprint, House, Lot, PavedKind, Paving,
    RoofKind, RoofMaterial, Scene, Street, Tree, WallMaterial,
};
use super::plane::{
    ccw, centroid, dist_point_segment, offset_polygon, outward_normal_ccw, signed_area,
};
use super::query::{Region, wall_at};
use crate::geometry::{
    GroundPatch, LotId, Material, MaterialKind, ObjectId, ObjectInfo, ObjectKind, Primitive, Shape,
    Surface, WorldGeometry,
};

/// Wall thickness (m); walls sit inside the footprint line.
pub const WALL_THICKNESS_M: f32 = 0.2;
/// How far doors and windows stand proud of the wall face (m), so a front
/// camera sees them in front of the wall.
pub const WINDOW_PROUD_M: f32 = 0.05;
/// Thickness of door and window leaves (m).
const OPENING_THICKNESS_M: f32 = 0.06;
/// Porch roofs overhang their slab by this much (m).
pub const PORCH_ROOF_OVERHANG_M: f32 = 0.15;
/// Porch roof slope (deg).
const PORCH_ROOF_PITCH_DEG: f32 = 12.0;
/// Porch post radius (m).
const PORCH_POST_RADIUS_M: f32 = 0.08;
/// Flat roof slab thickness (m).
const FLAT_ROOF_THICKNESS_M: f32 = 0.25;
/// A recessed door's niche is this much wider than the door on each side (m).
const NICHE_MARGIN_M: f32 = 0.2;
/// Ground clearance of a car body (m).
const CAR_CLEARANCE_M: f32 = 0.15;
/// Fraction of a car's height that is the body (the rest is cabin).
const CAR_BODY_FRACTION: f32 = 0.55;

/// Draw order of ground patches (higher wins).
mod priority {
    pub const LAWN: i32 = 10;
    pub const SIDEWALK: i32 = 20;
    pub const ROAD: i32 = 30;
    pub const FLOWER_BED: i32 = 40;
    pub const PAVED: i32 = 50;
    pub const PORCH: i32 = 60;
}

const SHINGLE_COLORS: [[f32; 3]; 6] = [
    [0.10, 0.10, 0.11],
    [0.18, 0.18, 0.19],
    [0.24, 0.16, 0.10],
    [0.32, 0.12, 0.08],
    [0.14, 0.20, 0.14],
    [0.33, 0.32, 0.30],
];
const METAL_COLORS: [[f32; 3]; 3] = [[0.30, 0.33, 0.36], [0.38, 0.10, 0.08], [0.12, 0.24, 0.17]];
const MEMBRANE_COLORS: [[f32; 3]; 3] = [[0.50, 0.50, 0.48], [0.22, 0.22, 0.22], [0.40, 0.38, 0.34]];
const SIDING_COLORS: [[f32; 3]; 6] = [
    [0.80, 0.80, 0.77],
    [0.68, 0.60, 0.46],
    [0.50, 0.60, 0.70],
    [0.52, 0.52, 0.50],
    [0.78, 0.68, 0.40],
    [0.45, 0.54, 0.42],
];
const BRICK_COLORS: [[f32; 3]; 2] = [[0.45, 0.18, 0.12], [0.55, 0.32, 0.22]];
const DOOR_COLORS: [[f32; 3]; 6] = [
    [0.45, 0.06, 0.05],
    [0.06, 0.22, 0.10],
    [0.06, 0.09, 0.25],
    [0.04, 0.04, 0.04],
    [0.85, 0.85, 0.82],
    [0.30, 0.18, 0.09],
];
const CAR_COLORS: [[f32; 3]; 8] = [
    [0.85, 0.85, 0.85],
    [0.03, 0.03, 0.03],
    [0.55, 0.56, 0.58],
    [0.50, 0.04, 0.03],
    [0.05, 0.12, 0.40],
    [0.20, 0.20, 0.22],
    [0.60, 0.55, 0.42],
    [0.10, 0.25, 0.15],
];
const GRASS: [f32; 3] = [0.13, 0.28, 0.07];
const FOLIAGE: [f32; 3] = [0.09, 0.20, 0.05];
const BARK: [f32; 3] = [0.24, 0.17, 0.11];
const MULCH: [f32; 3] = [0.24, 0.14, 0.07];
const CONCRETE: [f32; 3] = [0.55, 0.54, 0.51];
const PAVERS: [f32; 3] = [0.45, 0.30, 0.24];
const ASPHALT: [f32; 3] = [0.11, 0.11, 0.12];
const GLASS: [f32; 3] = [0.06, 0.08, 0.10];
const WINDOW: [f32; 3] = [0.20, 0.25, 0.30];
const GARAGE_DOOR: [f32; 3] = [0.82, 0.82, 0.79];
const FENCE_WOOD: [f32; 3] = [0.42, 0.32, 0.22];
const FENCE_WHITE: [f32; 3] = [0.85, 0.85, 0.82];

fn pick(rng: &mut ChaCha8Rng, palette: &[[f32; 3]]) -> [f32; 3] {
    let i = rng.random_range(0..palette.len());
    palette[i]
}

/// Multiplies each channel by a shared brightness and a small per-channel
/// factor, so the same palette entry differs between objects.
fn jitter(rng: &mut ChaCha8Rng, c: [f32; 3], amount: f32) -> [f32; 3] {
    let b = 1.0 + rng.random_range(-amount..=amount);
    let mut out = c;
    for x in &mut out {
        *x = (*x * b * (1.0 + rng.random_range(-0.3 * amount..=0.3 * amount))).clamp(0.0, 1.0);
    }
    out
}

struct Builder {
    geo: WorldGeometry,
}

impl Builder {
    fn object(&mut self, kind: ObjectKind, lot: Option<LotId>) -> ObjectId {
        self.geo.objects.push(ObjectInfo { kind, lot });
        (self.geo.objects.len() - 1) as ObjectId
    }

    fn surface(
        &self,
        kind: MaterialKind,
        albedo: [f32; 3],
        class: AerialClass,
        object: ObjectId,
        salt: u64,
    ) -> Surface {
        Surface {
            material: Material {
                kind,
                albedo,
                seed: (splitmix64(((object as u64) << 8) ^ salt) & 0xffff_ffff) as u32,
            },
            class,
            object,
        }
    }

    fn prim(&mut self, shape: Shape, surface: Surface) {
        self.geo.primitives.push(Primitive { shape, surface });
    }

    fn patch(&mut self, polygon: &[Vec2], surface: Surface, priority: i32) {
        if polygon.len() >= 3 && signed_area(polygon).abs() > 1e-6 {
            self.geo.ground.push(GroundPatch {
                polygon: ccw(polygon),
                surface,
                priority,
            });
        }
    }

    fn tri(&mut self, a: Vec3, b: Vec3, c: Vec3, s: Surface) {
        self.prim(Shape::Triangle { v: [a, b, c] }, s);
    }

    fn quad(&mut self, a: Vec3, b: Vec3, c: Vec3, d: Vec3, s: Surface) {
        self.tri(a, b, c, s);
        self.tri(a, c, d, s);
    }

    /// An upright box along the segment `a..b` (outer face on the segment
    /// when `inset` is half the thickness), from `z0` to `z1`.
    #[allow(clippy::too_many_arguments)]
    fn slab(
        &mut self,
        a: Vec2,
        b: Vec2,
        inward: Vec2,
        inset: f32,
        thick: f32,
        z0: f32,
        z1: f32,
        s: Surface,
    ) {
        let len = a.distance(b);
        if len <= 1e-4 || z1 <= z0 {
            return;
        }
        let dir = (b - a) / len;
        let mid = 0.5 * (a + b) + inward * inset;
        self.prim(
            Shape::Cuboid {
                center: mid.extend(0.5 * (z0 + z1)),
                half_extents: Vec3::new(0.5 * len, 0.5 * thick, 0.5 * (z1 - z0)),
                yaw: dir.y.atan2(dir.x),
            },
            s,
        );
    }
}

fn lot_rng(lot: LotId, stream: &str) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(derive_seed(u64::from(lot), stream))
}

impl Scene {
    /// Builds the renderable geometry (see the module docs of
    /// [`crate::geometry`]). Deterministic: the same scene gives the same
    /// geometry.
    pub fn build_geometry(&self) -> WorldGeometry {
        let mut b = Builder {
            geo: WorldGeometry {
                primitives: Vec::new(),
                ground: Vec::new(),
                base_ground: Surface {
                    material: Material {
                        kind: MaterialKind::Grass,
                        albedo: GRASS,
                        seed: 1,
                    },
                    class: AerialClass::Grass,
                    object: 0,
                },
                lighting: self.lighting,
                objects: Vec::new(),
            },
        };
        let base = b.object(ObjectKind::BaseGround, None);
        b.geo.base_ground.object = base;
        for (i, s) in self.streets.iter().enumerate() {
            build_street(&mut b, s, i as u64);
        }
        for (i, t) in self.street_trees.iter().enumerate() {
            let mut rng = lot_rng(u32::MAX, &format!("street-tree-{i}"));
            build_tree(&mut b, t, None, &mut rng);
        }
        for (i, c) in self.street_cars.iter().enumerate() {
            let mut rng = lot_rng(u32::MAX, &format!("street-car-{i}"));
            build_car(&mut b, c, None, &mut rng);
        }
        for (i, lot) in self.lots.iter().enumerate() {
            build_lot(&mut b, lot, i as LotId);
        }
        b.geo
    }
}

fn build_street(b: &mut Builder, s: &Street, index: u64) {
    let road = b.object(ObjectKind::Road, None);
    let walk = b.object(ObjectKind::Sidewalk, None);
    let road_s = b.surface(
        MaterialKind::Asphalt,
        ASPHALT,
        AerialClass::Paved,
        road,
        index,
    );
    let walk_s = b.surface(
        MaterialKind::Concrete,
        CONCRETE,
        AerialClass::Paved,
        walk,
        index,
    );
    let hw = 0.5 * s.road_width_m;
    let inner = hw + s.verge_width_m;
    let outer = inner + s.sidewalk_width_m;
    let n = s.centerline.len();
    for (k, w) in s.centerline.windows(2).enumerate() {
        let (a, c) = (w[0], w[1]);
        let dir = (c - a).normalize_or_zero();
        if dir == Vec2::ZERO {
            continue;
        }
        // Extend interior joints so consecutive segments meet without gaps.
        let a_ext = if k > 0 { a - dir * outer } else { a };
        let c_ext = if k + 2 < n { c + dir * outer } else { c };
        let nrm = dir.perp();
        let band = |lo: f32, hi: f32, side: f32| {
            vec![
                a_ext + nrm * (side * lo),
                c_ext + nrm * (side * lo),
                c_ext + nrm * (side * hi),
                a_ext + nrm * (side * hi),
            ]
        };
        b.patch(&band(-hw, hw, 1.0), road_s, priority::ROAD);
        if s.sidewalk_width_m > 0.0 {
            b.patch(&band(inner, outer, 1.0), walk_s, priority::SIDEWALK);
            b.patch(&band(inner, outer, -1.0), walk_s, priority::SIDEWALK);
        }
    }
}

/// Sutherland-Hodgman clip of a polygon to the half-plane `p.dot(n) >= d`.
fn clip_halfplane(poly: &[Vec2], n: Vec2, d: f32) -> Vec<Vec2> {
    let mut out = Vec::new();
    let len = poly.len();
    for i in 0..len {
        let p = poly[i];
        let q = poly[(i + 1) % len];
        let (dp, dq) = (p.dot(n) - d, q.dot(n) - d);
        if dp >= 0.0 {
            out.push(p);
        }
        if (dp >= 0.0) != (dq >= 0.0) {
            let t = dp / (dp - dq);
            out.push(p + (q - p) * t);
        }
    }
    out
}

fn build_lot(b: &mut Builder, lot: &Lot, id: LotId) {
    let lid = Some(id);
    let house = &lot.house;
    let mut rng = lot_rng(id, "lot-materials");

    // Lawns, split by the facade lines exactly as `Scene::region_at` does.
    let f = house.front_dir();
    let parts = house.body_parts();
    let (t_back, t_front) = parts
        .iter()
        .flat_map(|q| q.polygon.iter())
        .map(|v| v.dot(f))
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), t| {
            (lo.min(t), hi.max(t))
        });
    let grass = jitter(&mut rng, GRASS, 0.15);
    let boundary = ccw(&lot.boundary);
    let front = clip_halfplane(&boundary, f, t_front);
    let back = clip_halfplane(&boundary, -f, -t_back);
    let side = clip_halfplane(&clip_halfplane(&boundary, -f, -t_front), f, t_back);
    for (poly, kind, region) in [
        (front, ObjectKind::FrontLawn, Region::FrontYard),
        (back, ObjectKind::BackLawn, Region::BackYard),
        (side, ObjectKind::SideLawn, Region::SideYard),
    ] {
        let o = b.object(kind, lid);
        let s = b.surface(
            MaterialKind::Grass,
            grass,
            AerialClass::Grass,
            o,
            region as u64,
        );
        b.patch(&poly, s, priority::LAWN);
    }

    for bed in &lot.flower_beds {
        let o = b.object(ObjectKind::FlowerBed, lid);
        let s = b.surface(
            MaterialKind::Mulch,
            jitter(&mut rng, MULCH, 0.15),
            AerialClass::Vegetation,
            o,
            0,
        );
        b.patch(&bed.polygon, s, priority::FLOWER_BED);
    }
    for a in &lot.paved {
        let kind = match a.kind {
            PavedKind::Driveway => ObjectKind::Driveway,
            PavedKind::Walkway => ObjectKind::Walkway,
        };
        let o = b.object(kind, lid);
        let (mk, col) = match a.paving {
            Paving::Concrete => (MaterialKind::Concrete, CONCRETE),
            Paving::Pavers => (MaterialKind::Pavers, PAVERS),
            Paving::Asphalt => (MaterialKind::Asphalt, ASPHALT),
        };
        let s = b.surface(mk, jitter(&mut rng, col, 0.12), AerialClass::Paved, o, 0);
        b.patch(&a.polygon, s, priority::PAVED);
    }

    build_house(b, house, id, &mut rng);

    for t in &lot.trees {
        build_tree(b, t, lid, &mut rng);
    }
    for bush in &lot.bushes {
        build_bush(b, bush, lid, &mut rng);
    }
    for c in &lot.cars {
        build_car(b, c, lid, &mut rng);
    }
    for fence in &lot.fences {
        build_fence(b, fence, lid, &mut rng);
    }
}

fn roof_material(kind: RoofMaterial) -> (MaterialKind, &'static [[f32; 3]]) {
    match kind {
        RoofMaterial::Shingles => (MaterialKind::Shingles, &SHINGLE_COLORS),
        RoofMaterial::Metal => (MaterialKind::MetalRoof, &METAL_COLORS),
        RoofMaterial::Membrane => (MaterialKind::FlatRoof, &MEMBRANE_COLORS),
    }
}

fn build_house(b: &mut Builder, house: &House, id: LotId, rng: &mut ChaCha8Rng) {
    let lid = Some(id);
    let walls = b.object(ObjectKind::HouseWall, lid);
    let roof_o = b.object(ObjectKind::HouseRoof, lid);
    let (wall_kind, wall_palette): (MaterialKind, &[[f32; 3]]) = match house.wall_material {
        WallMaterial::Siding => (MaterialKind::Siding, &SIDING_COLORS),
        WallMaterial::Brick => (MaterialKind::Brick, &BRICK_COLORS),
    };
    let drawn_wall = pick(rng, wall_palette);
    let wall_col = house
        .wall_color
        .unwrap_or_else(|| jitter(rng, drawn_wall, 0.08));
    let wall_s = b.surface(wall_kind, wall_col, AerialClass::Other, walls, 0);
    let (roof_kind, palette) = roof_material(house.roof.material);
    let drawn_roof = pick(rng, palette);
    let roof_col = house
        .roof
        .color
        .unwrap_or_else(|| jitter(rng, drawn_roof, 0.12));
    let roof_s = b.surface(roof_kind, roof_col, AerialClass::Roof, roof_o, 0);

    // Recessed doors cut niches into their walls.
    let niches: Vec<Niche> = house
        .doors
        .iter()
        .filter(|d| d.recess_m > 0.0)
        .filter_map(|d| {
            let w = wall_at(house, d.position)?;
            Some(Niche {
                center: d.position,
                normal: w.normal,
                half_width_m: 0.5 * d.width_m + NICHE_MARGIN_M,
                depth_m: d.recess_m,
                height_m: d.height_m + 0.1,
            })
        })
        .collect();

    for part in house.body_parts() {
        let poly = &part.polygon;
        let n = poly.len();
        let h = part.wall_height_m;
        for i in 0..n {
            let (a, c) = (poly[i], poly[(i + 1) % n]);
            let along = (c - a).normalize_or_zero();
            let inward = -outward_normal_ccw(a, c);
            // Extend by half a thickness so corners close.
            let a2 = a - along * (0.5 * WALL_THICKNESS_M);
            let c2 = c + along * (0.5 * WALL_THICKNESS_M);
            let here: Vec<&Niche> = niches
                .iter()
                .filter(|ni| {
                    dist_point_segment(ni.center, a, c) < 0.15 && ni.normal.dot(-inward) > 0.9
                })
                .collect();
            if here.is_empty() {
                b.slab(
                    a2,
                    c2,
                    inward,
                    0.5 * WALL_THICKNESS_M,
                    WALL_THICKNESS_M,
                    0.0,
                    h,
                    wall_s,
                );
            } else {
                // Split the wall around each niche (sorted along the wall).
                let mut cuts: Vec<(f32, f32, &Niche)> = here
                    .iter()
                    .map(|ni| {
                        let t = (ni.center - a2).dot(along);
                        (t - ni.half_width_m, t + ni.half_width_m, *ni)
                    })
                    .collect();
                cuts.sort_by(|x, y| x.0.total_cmp(&y.0));
                let mut start = 0.0;
                for (t0, t1, ni) in cuts {
                    let p0 = a2 + along * start;
                    let p1 = a2 + along * t0.max(start);
                    b.slab(
                        p0,
                        p1,
                        inward,
                        0.5 * WALL_THICKNESS_M,
                        WALL_THICKNESS_M,
                        0.0,
                        h,
                        wall_s,
                    );
                    let q0 = a2 + along * t0;
                    let q1 = a2 + along * t1;
                    // Header above the opening.
                    b.slab(
                        q0,
                        q1,
                        inward,
                        0.5 * WALL_THICKNESS_M,
                        WALL_THICKNESS_M,
                        ni.height_m,
                        h,
                        wall_s,
                    );
                    // Jambs, back wall and soffit of the niche.
                    let d = ni.depth_m;
                    b.slab(
                        q0,
                        q0 + inward * d,
                        along,
                        0.0,
                        0.1,
                        0.0,
                        ni.height_m,
                        wall_s,
                    );
                    b.slab(
                        q1,
                        q1 + inward * d,
                        -along,
                        0.0,
                        0.1,
                        0.0,
                        ni.height_m,
                        wall_s,
                    );
                    b.slab(
                        q0 + inward * d,
                        q1 + inward * d,
                        inward,
                        0.05,
                        0.1,
                        0.0,
                        ni.height_m,
                        wall_s,
                    );
                    b.slab(
                        q0,
                        q1,
                        inward,
                        0.5 * d,
                        d,
                        ni.height_m - 0.02,
                        ni.height_m + 0.05,
                        wall_s,
                    );
                    start = t1;
                }
                b.slab(
                    a2 + along * start,
                    c2,
                    inward,
                    0.5 * WALL_THICKNESS_M,
                    WALL_THICKNESS_M,
                    0.0,
                    h,
                    wall_s,
                );
            }
        }
        let rect = match (&house.footprint, part.is_garage) {
            (_, true) => house
                .garage
                .map(|g| (g.center, g.half_depth_m, g.half_width_m)),
            (Footprint::Wings { .. }, false) => rect_params(house, poly),
            (Footprint::Polygon { .. }, false) => None,
        };
        let surface = if part.is_garage {
            let (k, pal) = roof_material(part.roof.material);
            let col = if part.roof.material == house.roof.material {
                roof_col
            } else {
                {
                    let base = pick(rng, pal);
                    jitter(rng, base, 0.12)
                }
            };
            b.surface(
                k,
                part.roof.color.unwrap_or(col),
                AerialClass::Roof,
                roof_o,
                1,
            )
        } else {
            roof_s
        };
        match rect {
            Some((c, hd, hw)) => rect_roof(b, house, c, hd, hw, h, &part.roof, surface, wall_s),
            None => polygon_roof(b, poly, h, &part.roof, surface),
        }
    }

    if let Some(p) = house.porch {
        let porch = b.object(ObjectKind::Porch, lid);
        let slab_s = b.surface(
            MaterialKind::Concrete,
            jitter(rng, CONCRETE, 0.1),
            AerialClass::Paved,
            porch,
            0,
        );
        let roof_ps = b.surface(roof_kind, roof_col, AerialClass::Roof, porch, 1);
        let post_s = b.surface(
            MaterialKind::PaintedWood,
            FENCE_WHITE,
            AerialClass::Other,
            porch,
            2,
        );
        if let Some(poly) = house.porch_polygon() {
            b.patch(&poly, slab_s, priority::PORCH);
        }
        let (f, s) = (house.front_dir(), house.side_dir());
        let hd = p.half_depth_m + PORCH_ROOF_OVERHANG_M;
        let hw = p.half_width_m + PORCH_ROOF_OVERHANG_M;
        let z_front = p.roof_height_m;
        let z_back = z_front + 2.0 * hd * PORCH_ROOF_PITCH_DEG.to_radians().tan();
        let at = |df: f32, ds: f32, z: f32| (p.center + f * df + s * ds).extend(z);
        b.quad(
            at(hd, -hw, z_front),
            at(hd, hw, z_front),
            at(-hd, hw, z_back),
            at(-hd, -hw, z_back),
            roof_ps,
        );
        for side in [-1.0, 1.0] {
            let post =
                p.center + f * (p.half_depth_m - 0.15) + s * (side * (p.half_width_m - 0.15));
            b.prim(
                Shape::Cylinder {
                    base: post.extend(0.0),
                    radius: PORCH_POST_RADIUS_M,
                    height: z_front,
                },
                post_s,
            );
        }
    }

    let door_base = pick(rng, &DOOR_COLORS);
    for d in &house.doors {
        let Some(w) = wall_at(house, d.position) else {
            continue;
        };
        let (kind, mk, col) = match d.kind {
            DoorKind::Front => (ObjectKind::FrontDoor, MaterialKind::PaintedWood, door_base),
            DoorKind::Back => (ObjectKind::BackDoor, MaterialKind::PaintedWood, door_base),
            DoorKind::Garage => (
                ObjectKind::GarageDoor,
                MaterialKind::GarageDoor,
                GARAGE_DOOR,
            ),
        };
        let o = b.object(kind, lid);
        let s = b.surface(mk, d.color.unwrap_or(col), AerialClass::Other, o, 0);
        let face = d.position - w.normal * d.recess_m;
        opening(b, face, w.along, w.normal, d.width_m, 0.0, d.height_m, s);
    }
    for win in &house.windows {
        let Some(w) = wall_at(house, win.position) else {
            continue;
        };
        let o = b.object(ObjectKind::Window, lid);
        let s = b.surface(MaterialKind::Window, WINDOW, AerialClass::Other, o, 0);
        opening(
            b,
            win.position,
            w.along,
            w.normal,
            win.width_m,
            win.sill_m,
            win.sill_m + win.height_m,
            s,
        );
    }
}

struct Niche {
    center: Vec2,
    normal: Vec2,
    half_width_m: f32,
    depth_m: f32,
    height_m: f32,
}

/// A door or window leaf standing just proud of the wall face at `face`.
#[allow(clippy::too_many_arguments)]
fn opening(
    b: &mut Builder,
    face: Vec2,
    along: Vec2,
    normal: Vec2,
    width: f32,
    z0: f32,
    z1: f32,
    s: Surface,
) {
    let c = face + normal * (WINDOW_PROUD_M - 0.5 * OPENING_THICKNESS_M);
    b.prim(
        Shape::Cuboid {
            center: c.extend(0.5 * (z0 + z1)),
            half_extents: Vec3::new(0.5 * width, 0.5 * OPENING_THICKNESS_M, 0.5 * (z1 - z0)),
            yaw: along.y.atan2(along.x),
        },
        s,
    );
}

/// Recovers (centre, half depth, half width) of a wing rectangle polygon.
fn rect_params(house: &House, poly: &[Vec2]) -> Option<(Vec2, f32, f32)> {
    if poly.len() != 4 {
        return None;
    }
    let c = centroid(poly);
    let (f, s) = (house.front_dir(), house.side_dir());
    let hd = poly
        .iter()
        .map(|v| (*v - c).dot(f).abs())
        .fold(0.0, f32::max);
    let hw = poly
        .iter()
        .map(|v| (*v - c).dot(s).abs())
        .fold(0.0, f32::max);
    Some((c, hd, hw))
}

/// Gable, hip or flat roof over a rectangle on the house axes.
#[allow(clippy::too_many_arguments)]
fn rect_roof(
    b: &mut Builder,
    house: &House,
    c: Vec2,
    hd: f32,
    hw: f32,
    wall_h: f32,
    roof: &super::model::Roof,
    s: Surface,
    wall_s: Surface,
) {
    let (f, sd) = (house.front_dir(), house.side_dir());
    // Ridge along the longer axis: u long, v short.
    let (u, v, l, sh) = if hd >= hw {
        (f, sd, hd, hw)
    } else {
        (sd, f, hw, hd)
    };
    let o = roof.overhang_m;
    let at = |du: f32, dv: f32, z: f32| (c + u * du + v * dv).extend(z);
    match roof.kind {
        RoofKind::Flat => {
            let yaw = f.y.atan2(f.x);
            b.prim(
                Shape::Cuboid {
                    center: c.extend(wall_h + 0.5 * FLAT_ROOF_THICKNESS_M),
                    half_extents: Vec3::new(hd + o, hw + o, 0.5 * FLAT_ROOF_THICKNESS_M),
                    yaw,
                },
                s,
            );
        }
        RoofKind::Gable | RoofKind::Hip => {
            let tan = roof.pitch_deg.to_radians().tan();
            let z_eave = wall_h - o * tan;
            let z_ridge = wall_h + sh * tan;
            let (lo, vo) = (l + o, sh + o);
            if roof.kind == RoofKind::Gable {
                for side in [-1.0f32, 1.0] {
                    b.quad(
                        at(-lo, side * vo, z_eave),
                        at(lo, side * vo, z_eave),
                        at(lo, 0.0, z_ridge),
                        at(-lo, 0.0, z_ridge),
                        s,
                    );
                }
                for end in [-1.0f32, 1.0] {
                    b.tri(
                        at(end * l, -sh, wall_h),
                        at(end * l, sh, wall_h),
                        at(end * l, 0.0, z_ridge),
                        wall_s,
                    );
                }
            } else {
                let r = (l - sh).max(0.0);
                for side in [-1.0f32, 1.0] {
                    b.quad(
                        at(-lo, side * vo, z_eave),
                        at(lo, side * vo, z_eave),
                        at(r, 0.0, z_ridge),
                        at(-r, 0.0, z_ridge),
                        s,
                    );
                }
                for end in [-1.0f32, 1.0] {
                    b.tri(
                        at(end * lo, -vo, z_eave),
                        at(end * lo, vo, z_eave),
                        at(end * r, 0.0, z_ridge),
                        s,
                    );
                }
            }
        }
    }
}

/// Roof over an arbitrary outline: a tent roof (every eave edge sloping up to
/// the centroid) when the outline is star-shaped about its centroid and the
/// roof is pitched, else a flat roof (ear-clipped).
fn polygon_roof(
    b: &mut Builder,
    poly: &[Vec2],
    wall_h: f32,
    roof: &super::model::Roof,
    s: Surface,
) {
    let eave = offset_polygon(poly, roof.overhang_m);
    let c = centroid(poly);
    let n = eave.len();
    let star = (0..n).all(|i| (eave[i] - c).perp_dot(eave[(i + 1) % n] - c) > 1e-4);
    if roof.kind != RoofKind::Flat && star && roof.pitch_deg > 0.0 {
        let tan = roof.pitch_deg.to_radians().tan();
        let inner = (0..poly.len())
            .map(|i| dist_point_segment(c, poly[i], poly[(i + 1) % poly.len()]))
            .fold(f32::INFINITY, f32::min);
        let apex = c.extend(wall_h + inner * tan);
        let z_eave = wall_h - roof.overhang_m * tan;
        for i in 0..n {
            b.tri(
                eave[i].extend(z_eave),
                eave[(i + 1) % n].extend(z_eave),
                apex,
                s,
            );
        }
    } else {
        let z = wall_h + FLAT_ROOF_THICKNESS_M;
        for [i, j, k] in ear_clip(&eave) {
            b.tri(eave[i].extend(z), eave[j].extend(z), eave[k].extend(z), s);
        }
    }
}

/// Ear-clipping triangulation of a simple counter-clockwise polygon.
fn ear_clip(poly: &[Vec2]) -> Vec<[usize; 3]> {
    let mut idx: Vec<usize> = (0..poly.len()).collect();
    let mut out = Vec::new();
    let mut guard = 0;
    while idx.len() > 3 && guard < 10 * poly.len() {
        guard += 1;
        let m = idx.len();
        let mut clipped = false;
        for k in 0..m {
            let (i, j, l) = (idx[(k + m - 1) % m], idx[k], idx[(k + 1) % m]);
            let (a, bb, c) = (poly[i], poly[j], poly[l]);
            if (bb - a).perp_dot(c - bb) <= 0.0 {
                continue;
            }
            let inside = idx.iter().any(|&q| {
                q != i && q != j && q != l && {
                    let p = poly[q];
                    (bb - a).perp_dot(p - a) > 0.0
                        && (c - bb).perp_dot(p - bb) > 0.0
                        && (a - c).perp_dot(p - c) > 0.0
                }
            });
            if !inside {
                out.push([i, j, l]);
                idx.remove(k);
                clipped = true;
                break;
            }
        }
        if !clipped {
            break;
        }
    }
    if idx.len() == 3 {
        out.push([idx[0], idx[1], idx[2]]);
    }
    out
}

fn build_tree(b: &mut Builder, t: &Tree, lot: Option<LotId>, rng: &mut ChaCha8Rng) {
    let o = b.object(ObjectKind::Tree, lot);
    let bark = b.surface(
        MaterialKind::Bark,
        jitter(rng, BARK, 0.15),
        AerialClass::Tree,
        o,
        0,
    );
    let leaves = b.surface(
        MaterialKind::Foliage,
        jitter(rng, FOLIAGE, 0.3),
        AerialClass::Tree,
        o,
        1,
    );
    let crown_h = t.height_m - t.canopy_base_m;
    b.prim(
        Shape::Cylinder {
            base: t.position.extend(0.0),
            radius: t.trunk_radius_m,
            height: t.canopy_base_m + 0.4 * crown_h,
        },
        bark,
    );
    let zc = t.canopy_base_m + 0.5 * crown_h;
    let rz = 0.5 * crown_h;
    let r = t.canopy_radius_m;
    if t.lobes <= 1 {
        b.prim(
            Shape::Ellipsoid {
                center: t.position.extend(zc),
                radii: Vec3::new(r, r, rz),
            },
            leaves,
        );
        return;
    }
    // Lobes of radius 0.65 r whose centres sit 0.35 r out: the union stays
    // inside the canopy circle the obstacle footprint uses.
    let lobe_r = 0.65 * r;
    let phase = rng.random_range(0.0..std::f32::consts::TAU);
    for k in 0..t.lobes {
        let ang = phase + std::f32::consts::TAU * f32::from(k) / f32::from(t.lobes);
        let c = t.position + Vec2::from_angle(ang) * (r - lobe_r);
        let dz = rng.random_range(-0.15..0.15) * rz;
        let lrz = rz * rng.random_range(0.75..0.95);
        b.prim(
            Shape::Ellipsoid {
                center: c.extend((zc + dz).clamp(t.canopy_base_m + lrz, t.height_m - lrz)),
                radii: Vec3::new(lobe_r, lobe_r, lrz),
            },
            leaves,
        );
    }
}

fn build_bush(b: &mut Builder, bush: &Bush, lot: Option<LotId>, rng: &mut ChaCha8Rng) {
    let o = b.object(ObjectKind::Bush, lot);
    let s = b.surface(
        MaterialKind::Foliage,
        jitter(rng, FOLIAGE, 0.3),
        AerialClass::Vegetation,
        o,
        0,
    );
    b.prim(
        Shape::Ellipsoid {
            center: bush.position.extend(0.5 * bush.height_m),
            radii: Vec3::new(bush.radius_m, bush.radius_m, 0.5 * bush.height_m),
        },
        s,
    );
}

fn build_car(b: &mut Builder, c: &Car, lot: Option<LotId>, rng: &mut ChaCha8Rng) {
    let o = b.object(ObjectKind::Car, lot);
    let drawn = pick(rng, &CAR_COLORS);
    let paint = c.color.unwrap_or_else(|| jitter(rng, drawn, 0.08));
    let body_s = b.surface(MaterialKind::CarPaint, paint, AerialClass::Car, o, 0);
    let glass_s = b.surface(MaterialKind::Glass, GLASS, AerialClass::Car, o, 1);
    let d = c.dir();
    let yaw = c.heading_rad;
    let z_body = c.height_m * CAR_BODY_FRACTION;
    b.prim(
        Shape::Cuboid {
            center: c.position.extend(0.5 * (CAR_CLEARANCE_M + z_body)),
            half_extents: Vec3::new(
                0.5 * c.length_m,
                0.5 * c.width_m,
                0.5 * (z_body - CAR_CLEARANCE_M),
            ),
            yaw,
        },
        body_s,
    );
    let cabin_c = c.position - d * (0.05 * c.length_m);
    let cab_len = 0.55 * c.length_m;
    let cab_w = 0.9 * c.width_m;
    let roof_t = 0.06;
    b.prim(
        Shape::Cuboid {
            center: cabin_c.extend(0.5 * (z_body + c.height_m - roof_t)),
            half_extents: Vec3::new(
                0.5 * cab_len,
                0.5 * cab_w,
                0.5 * (c.height_m - roof_t - z_body),
            ),
            yaw,
        },
        glass_s,
    );
    b.prim(
        Shape::Cuboid {
            center: cabin_c.extend(c.height_m - 0.5 * roof_t),
            half_extents: Vec3::new(0.42 * cab_len, 0.45 * cab_w, 0.5 * roof_t),
            yaw,
        },
        body_s,
    );
}

fn build_fence(b: &mut Builder, fence: &Fence, lot: Option<LotId>, rng: &mut ChaCha8Rng) {
    let o = b.object(ObjectKind::Fence, lot);
    let (mk, col) = if rng.random_bool(0.7) {
        (MaterialKind::Wood, FENCE_WOOD)
    } else {
        (MaterialKind::PaintedWood, FENCE_WHITE)
    };
    let s = b.surface(mk, jitter(rng, col, 0.12), AerialClass::Fence, o, 0);
    for w in fence.points.windows(2) {
        let dir = (w[1] - w[0]).normalize_or_zero();
        b.slab(
            w[0],
            w[1],
            dir.perp(),
            0.0,
            FENCE_THICKNESS_M,
            0.0,
            fence.height_m,
            s,
        );
    }
}
