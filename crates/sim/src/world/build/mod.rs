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

mod house;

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
use house::build_house;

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
/// Door colours less common than [`DOOR_COLORS`]: stained oak, teal,
/// mustard, grey, sage, slate blue, off-white.
const DOOR_OTHER_COLORS: [[f32; 3]; 7] = [
    [0.36, 0.22, 0.11],
    [0.08, 0.25, 0.27],
    [0.62, 0.45, 0.12],
    [0.32, 0.33, 0.34],
    [0.35, 0.42, 0.33],
    [0.16, 0.22, 0.36],
    [0.88, 0.87, 0.84],
];
/// Share of house doors painted like their wall, a shade darker.
const DOOR_LIKE_WALL_SHARE: f32 = 0.25;
/// Share of house doors in one of [`DOOR_OTHER_COLORS`].
const DOOR_OTHER_SHARE: f32 = 0.3;
/// Salt of the door colour hash.
const DOOR_COLOR_SALT: u64 = 0x0d00_c010_0000_0001;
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
        self.object_at(kind, lot, None)
    }

    /// An object that is item `index` of its list in the scene (a lot's
    /// `cars[index]`, the street's `street_trees[index]`), so that reports
    /// can name it as the scene file does.
    fn object_at(
        &mut self,
        kind: ObjectKind,
        lot: Option<LotId>,
        index: Option<usize>,
    ) -> ObjectId {
        self.geo.objects.push(ObjectInfo {
            kind,
            lot,
            index: index.and_then(|i| u32::try_from(i).ok()),
        });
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
            build_tree(&mut b, t, None, i, &mut rng);
        }
        for (i, c) in self.street_cars.iter().enumerate() {
            let mut rng = lot_rng(u32::MAX, &format!("street-car-{i}"));
            build_car(&mut b, c, None, i, &mut rng);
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

    for (i, t) in lot.trees.iter().enumerate() {
        build_tree(b, t, lid, i, &mut rng);
    }
    for (i, bush) in lot.bushes.iter().enumerate() {
        build_bush(b, bush, lid, i, &mut rng);
    }
    for (i, c) in lot.cars.iter().enumerate() {
        build_car(b, c, lid, i, &mut rng);
    }
    for (i, fence) in lot.fences.iter().enumerate() {
        build_fence(b, fence, lid, i, &mut rng);
    }
}

fn build_tree(b: &mut Builder, t: &Tree, lot: Option<LotId>, index: usize, rng: &mut ChaCha8Rng) {
    let o = b.object_at(ObjectKind::Tree, lot, Some(index));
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

fn build_bush(
    b: &mut Builder,
    bush: &Bush,
    lot: Option<LotId>,
    index: usize,
    rng: &mut ChaCha8Rng,
) {
    let o = b.object_at(ObjectKind::Bush, lot, Some(index));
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

fn build_car(b: &mut Builder, c: &Car, lot: Option<LotId>, index: usize, rng: &mut ChaCha8Rng) {
    let o = b.object_at(ObjectKind::Car, lot, Some(index));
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

fn build_fence(
    b: &mut Builder,
    fence: &Fence,
    lot: Option<LotId>,
    index: usize,
    rng: &mut ChaCha8Rng,
) {
    let o = b.object_at(ObjectKind::Fence, lot, Some(index));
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
