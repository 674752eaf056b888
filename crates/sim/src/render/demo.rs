//! A small hand-built neighborhood for the renderer's tests, benchmark and
//! look checks, independent of the scene generator: a street with a row of
//! lots on each side, gable-roofed houses with garages, driveways, walkways,
//! lawns, trees whose canopies overhang lawns and driveways, bushes, cars on
//! driveways and the street, and back-yard fences.

use crate::geometry::{
    GroundPatch, Lighting, Material, MaterialKind, ObjectInfo, ObjectKind, Primitive, Shape,
    Surface, WorldGeometry,
};
use doorstep_core::AerialClass;
use doorstep_core::rng::derive_seed;
use glam::{Vec2, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Half width of the road (m); the road runs along world x, centred on y = 0.
pub const ROAD_HALF_WIDTH_M: f32 = 4.0;
/// Depth of a lot from the sidewalk (m).
pub const LOT_DEPTH_M: f32 = 38.0;
/// Width of a lot along the street (m).
pub const LOT_WIDTH_M: f32 = 22.0;
/// Where the lots begin, measured from the road centre (m).
const LOT_START_M: f32 = 7.0;

struct Builder {
    geo: WorldGeometry,
    rng: ChaCha8Rng,
}

impl Builder {
    fn object(&mut self, kind: ObjectKind, lot: Option<u32>) -> u32 {
        self.geo.objects.push(ObjectInfo {
            kind,
            lot,
            index: None,
        });
        (self.geo.objects.len() - 1) as u32
    }

    fn surface(
        &mut self,
        kind: MaterialKind,
        albedo: [f32; 3],
        class: AerialClass,
        object: u32,
    ) -> Surface {
        Surface {
            material: Material {
                kind,
                albedo,
                seed: self.rng.random(),
            },
            class,
            object,
        }
    }

    fn prim(&mut self, shape: Shape, surface: Surface) {
        self.geo.primitives.push(Primitive { shape, surface });
    }

    fn patch(&mut self, poly: Vec<Vec2>, surface: Surface, priority: i32) {
        self.geo.ground.push(GroundPatch {
            polygon: poly,
            surface,
            priority,
        });
    }

    fn jitter(&mut self, c: [f32; 3], amount: f32) -> [f32; 3] {
        let k: f32 = 1.0 + self.rng.random_range(-amount..amount);
        c.map(|x| x * k * (1.0 + self.rng.random_range(-0.3 * amount..0.3 * amount)))
    }
}

fn rect(lo: Vec2, hi: Vec2) -> Vec<Vec2> {
    vec![lo, Vec2::new(hi.x, lo.y), hi, Vec2::new(lo.x, hi.y)]
}

/// The demo neighborhood for a seed: `lots_per_side` lots north and south of
/// the street (the recipient would be the middle north lot), under `lighting`.
pub fn demo_geometry(seed: u64, lots_per_side: u32, lighting: Lighting) -> WorldGeometry {
    let mut b = Builder {
        geo: WorldGeometry {
            primitives: Vec::new(),
            ground: Vec::new(),
            base_ground: Surface {
                material: Material {
                    kind: MaterialKind::Grass,
                    albedo: [0.09, 0.13, 0.05],
                    seed: 1,
                },
                class: AerialClass::Grass,
                object: 0,
            },
            lighting,
            objects: vec![ObjectInfo {
                kind: ObjectKind::BaseGround,
                lot: None,
                index: None,
            }],
        },
        rng: ChaCha8Rng::seed_from_u64(derive_seed(seed, "render-demo")),
    };
    let n = lots_per_side.max(1) as f32;
    let x_half = n * LOT_WIDTH_M / 2.0 + 30.0;
    let road = b.object(ObjectKind::Road, None);
    let s = b.surface(
        MaterialKind::Asphalt,
        [0.075, 0.075, 0.08],
        AerialClass::Paved,
        road,
    );
    b.patch(
        rect(
            Vec2::new(-x_half, -ROAD_HALF_WIDTH_M),
            Vec2::new(x_half, ROAD_HALF_WIDTH_M),
        ),
        s,
        2,
    );
    for side in [1.0f32, -1.0] {
        let walk = b.object(ObjectKind::Sidewalk, None);
        let s = b.surface(
            MaterialKind::Concrete,
            [0.42, 0.41, 0.38],
            AerialClass::Paved,
            walk,
        );
        let (y0, y1) = (side * 5.2, side * 6.7);
        b.patch(
            rect(
                Vec2::new(-x_half, y0.min(y1)),
                Vec2::new(x_half, y0.max(y1)),
            ),
            s,
            2,
        );
    }
    let mut lot_id = 0u32;
    for side in [1.0f32, -1.0] {
        for i in 0..lots_per_side {
            let x0 = (i as f32 - n / 2.0) * LOT_WIDTH_M;
            build_lot(&mut b, lot_id, x0, side);
            lot_id += 1;
        }
        // A car parked on the street.
        let cx = b.rng.random_range(-x_half * 0.5..x_half * 0.5);
        car(&mut b, None, Vec3::new(cx, side * 2.6, 0.0), 0.0);
    }
    b.geo
}

/// Maps lot-local coordinates (x along the street, y away from it) to world.
fn lot_to_world(x0: f32, side: f32, p: Vec3) -> Vec3 {
    Vec3::new(x0 + p.x, side * (LOT_START_M + p.y), p.z)
}

fn build_lot(b: &mut Builder, lot: u32, x0: f32, side: f32) {
    let w = |x: f32, y: f32| lot_to_world(x0, side, Vec3::new(x, y, 0.0)).truncate();
    let r = |lo: (f32, f32), hi: (f32, f32)| {
        let (a, c) = (w(lo.0, lo.1), w(hi.0, hi.1));
        rect(a.min(c), a.max(c))
    };
    let grass = b.jitter([0.085, 0.15, 0.045], 0.15);
    let front_lawn = b.object(ObjectKind::FrontLawn, Some(lot));
    let s = b.surface(MaterialKind::Grass, grass, AerialClass::Grass, front_lawn);
    let setback = b.rng.random_range(7.0..10.0);
    let hy = b.rng.random_range(4.0..5.5);
    let hx = b.rng.random_range(5.5..7.5);
    let house_cx = b.rng.random_range(-1.0..1.0) + LOT_WIDTH_M / 2.0;
    let house_cy = setback + hy;
    b.patch(r((0.0, 0.0), (LOT_WIDTH_M, house_cy)), s, 1);
    let back_lawn = b.object(ObjectKind::BackLawn, Some(lot));
    let s = b.surface(MaterialKind::Grass, grass, AerialClass::Grass, back_lawn);
    b.patch(r((0.0, house_cy), (LOT_WIDTH_M, LOT_DEPTH_M)), s, 1);

    // Driveway from the garage (house's right third) to the road.
    let garage_w = 5.5;
    let gx = house_cx + hx - garage_w / 2.0 - 0.3;
    let drive = b.object(ObjectKind::Driveway, Some(lot));
    let concrete = b.jitter([0.36, 0.35, 0.32], 0.2);
    let kind = if b.rng.random_bool(0.7) {
        MaterialKind::Concrete
    } else {
        MaterialKind::Asphalt
    };
    let alb = if kind == MaterialKind::Asphalt {
        [0.07, 0.07, 0.075]
    } else {
        concrete
    };
    let s = b.surface(kind, alb, AerialClass::Paved, drive);
    b.patch(
        r(
            (gx - garage_w / 2.0, -LOT_START_M + ROAD_HALF_WIDTH_M),
            (gx + garage_w / 2.0, setback),
        ),
        s,
        3,
    );
    // Walkway from the front door to the driveway.
    let door_x = house_cx - hx * 0.2;
    let walk = b.object(ObjectKind::Walkway, Some(lot));
    let s = b.surface(
        MaterialKind::Pavers,
        [0.3, 0.17, 0.12],
        AerialClass::Paved,
        walk,
    );
    b.patch(
        r((door_x - 0.6, setback - 3.2), (door_x + 0.6, setback)),
        s,
        3,
    );
    b.patch(
        r(
            (door_x - 0.6, setback - 3.2),
            (gx - garage_w / 2.0, setback - 2.0),
        ),
        s,
        3,
    );
    // Flower bed along the front wall.
    let bed = b.object(ObjectKind::FlowerBed, Some(lot));
    let s = b.surface(
        MaterialKind::Mulch,
        [0.12, 0.07, 0.04],
        AerialClass::Vegetation,
        bed,
    );
    b.patch(
        r((house_cx - hx, setback - 1.2), (door_x - 0.8, setback)),
        s,
        2,
    );

    // House walls and roof.
    let wall_h = b.rng.random_range(2.7..3.2);
    let wall_obj = b.object(ObjectKind::HouseWall, Some(lot));
    let wall_kind = if b.rng.random_bool(0.6) {
        MaterialKind::Siding
    } else {
        MaterialKind::Brick
    };
    let wall_alb = if wall_kind == MaterialKind::Brick {
        b.jitter([0.35, 0.14, 0.09], 0.2)
    } else {
        b.jitter([0.55, 0.52, 0.45], 0.25)
    };
    let ws = b.surface(wall_kind, wall_alb, AerialClass::Other, wall_obj);
    let c = lot_to_world(x0, side, Vec3::new(house_cx, house_cy, wall_h / 2.0));
    b.prim(
        Shape::Cuboid {
            center: c,
            half_extents: Vec3::new(hx, hy, wall_h / 2.0),
            yaw: 0.0,
        },
        ws,
    );
    let roof_obj = b.object(ObjectKind::HouseRoof, Some(lot));
    let roof_alb = match b.rng.random_range(0..4) {
        0 => [0.06, 0.06, 0.065],
        1 => [0.16, 0.11, 0.08],
        2 => [0.2, 0.2, 0.19],
        _ => [0.12, 0.12, 0.13],
    };
    let roof_alb = b.jitter(roof_alb, 0.15);
    let rs = b.surface(
        MaterialKind::Shingles,
        roof_alb,
        AerialClass::Roof,
        roof_obj,
    );
    let pitch: f32 = b.rng.random_range(0.45..0.65);
    let over = 0.5;
    let ridge_z = wall_h + (hy + over) * pitch.tan();
    let l = |x: f32, y: f32, z: f32| lot_to_world(x0, side, Vec3::new(x, y, z));
    let (xa, xb) = (house_cx - hx - over, house_cx + hx + over);
    let (ya, yb) = (house_cy - hy - over, house_cy + hy + over);
    let tri = |b: &mut Builder, a: Vec3, c2: Vec3, d: Vec3, s: Surface| {
        b.prim(Shape::Triangle { v: [a, c2, d] }, s);
    };
    // Front slope, back slope (two triangles each).
    tri(
        b,
        l(xa, ya, wall_h),
        l(xb, ya, wall_h),
        l(xb, house_cy, ridge_z),
        rs,
    );
    tri(
        b,
        l(xa, ya, wall_h),
        l(xb, house_cy, ridge_z),
        l(xa, house_cy, ridge_z),
        rs,
    );
    tri(
        b,
        l(xa, yb, wall_h),
        l(xb, house_cy, ridge_z),
        l(xb, yb, wall_h),
        rs,
    );
    tri(
        b,
        l(xa, yb, wall_h),
        l(xa, house_cy, ridge_z),
        l(xb, house_cy, ridge_z),
        rs,
    );
    // Gable ends (wall material).
    let gz = wall_h + hy * pitch.tan();
    for x in [house_cx - hx, house_cx + hx] {
        tri(
            b,
            l(x, house_cy - hy, wall_h),
            l(x, house_cy + hy, wall_h),
            l(x, house_cy, gz),
            ws,
        );
    }
    // Garage door, front door, windows on the street-facing wall.
    let fy = house_cy - hy - 0.03;
    let gd = b.object(ObjectKind::GarageDoor, Some(lot));
    let s = b.surface(
        MaterialKind::GarageDoor,
        [0.6, 0.6, 0.58],
        AerialClass::Other,
        gd,
    );
    b.prim(
        Shape::Cuboid {
            center: l(gx, fy, 1.05),
            half_extents: Vec3::new(2.4, 0.04, 1.05),
            yaw: 0.0,
        },
        s,
    );
    let fd = b.object(ObjectKind::FrontDoor, Some(lot));
    let door_alb = b.jitter([0.3, 0.05, 0.04], 0.3);
    let s = b.surface(MaterialKind::EntryDoor, door_alb, AerialClass::Other, fd);
    b.prim(
        Shape::Cuboid {
            center: l(door_x, fy, 1.0),
            half_extents: Vec3::new(0.46, 0.04, 1.0),
            yaw: 0.0,
        },
        s,
    );
    for k in 0..2 {
        let win = b.object(ObjectKind::Window, Some(lot));
        let s = b.surface(
            MaterialKind::Window,
            [0.8, 0.8, 0.78],
            AerialClass::Other,
            win,
        );
        let wx = house_cx - hx + 1.3 + k as f32 * 2.0;
        if wx + 0.6 < door_x - 0.5 {
            b.prim(
                Shape::Cuboid {
                    center: l(wx, fy, 1.6),
                    half_extents: Vec3::new(0.55, 0.04, 0.65),
                    yaw: 0.0,
                },
                s,
            );
        }
    }
    // Bushes along the front.
    for k in 0..3 {
        let bush = b.object(ObjectKind::Bush, Some(lot));
        let bush_alb = b.jitter([0.05, 0.11, 0.035], 0.2);
        let s = b.surface(
            MaterialKind::Foliage,
            bush_alb,
            AerialClass::Vegetation,
            bush,
        );
        let bx = house_cx - hx + 0.8 + k as f32 * 1.6;
        if bx < door_x - 1.0 {
            b.prim(
                Shape::Ellipsoid {
                    center: l(bx, house_cy - hy - 0.6, 0.5),
                    radii: Vec3::new(0.75, 0.65, 0.6),
                },
                s,
            );
        }
    }
    // Trees: one by the driveway (overhanging it), one or two in the back.
    let mut spots = vec![(gx - garage_w / 2.0 - 2.2, setback * 0.45)];
    for _ in 0..b.rng.random_range(1..3) {
        spots.push((
            b.rng.random_range(4.0..LOT_WIDTH_M - 4.0),
            b.rng.random_range(house_cy + hy + 4.0..LOT_DEPTH_M - 3.0),
        ));
    }
    for (tx, ty) in spots {
        let tree = b.object(ObjectKind::Tree, Some(lot));
        let trunk_h = b.rng.random_range(2.5..4.0);
        let bark = b.surface(
            MaterialKind::Bark,
            [0.13, 0.09, 0.06],
            AerialClass::Tree,
            tree,
        );
        let base = l(tx, ty, 0.0);
        b.prim(
            Shape::Cylinder {
                base,
                radius: 0.2,
                height: trunk_h + 1.0,
            },
            bark,
        );
        let rxy = b.rng.random_range(2.5..4.0);
        let rz = b.rng.random_range(2.0..3.0);
        let leaf = b.jitter([0.06, 0.12, 0.04], 0.2);
        let s = b.surface(MaterialKind::Foliage, leaf, AerialClass::Tree, tree);
        let ry = rxy * b.rng.random_range(0.85..1.15);
        b.prim(
            Shape::Ellipsoid {
                center: base + Vec3::new(0.0, 0.0, trunk_h + rz * 0.7),
                radii: Vec3::new(rxy, ry, rz),
            },
            s,
        );
    }
    // A car on the driveway (most lots).
    if b.rng.random_bool(0.75) {
        let cy = b.rng.random_range(2.0..setback - 3.0).max(2.5);
        let cx = gx + b.rng.random_range(-0.8..0.8);
        car(b, Some(lot), l(cx, cy, 0.0), std::f32::consts::FRAC_PI_2);
    }
    // Back-yard fence.
    let fence = b.object(ObjectKind::Fence, Some(lot));
    let s = b.surface(
        MaterialKind::Wood,
        [0.32, 0.25, 0.18],
        AerialClass::Fence,
        fence,
    );
    let y_back = LOT_DEPTH_M - 0.1;
    let fh = 0.9;
    let segs = [
        ((0.1, house_cy), (0.1, y_back)),
        ((LOT_WIDTH_M - 0.1, house_cy), (LOT_WIDTH_M - 0.1, y_back)),
        ((0.1, y_back), (LOT_WIDTH_M - 0.1, y_back)),
    ];
    for ((ax, ay), (bx, by)) in segs {
        let a = l(ax, ay, fh);
        let e = l(bx, by, fh);
        let mid = (a + e) / 2.0;
        let dv = (e - a).truncate();
        b.prim(
            Shape::Cuboid {
                center: mid,
                half_extents: Vec3::new(dv.length() / 2.0, 0.04, fh),
                yaw: dv.y.atan2(dv.x),
            },
            s,
        );
    }
}

/// A car (body, glass cabin, painted roof) standing on `at` with heading `yaw`.
fn car(b: &mut Builder, lot: Option<u32>, at: Vec3, yaw: f32) {
    let id = b.object(ObjectKind::Car, lot);
    let paint = match b.rng.random_range(0..6) {
        0 => [0.6, 0.6, 0.62],
        1 => [0.02, 0.02, 0.025],
        2 => [0.35, 0.02, 0.02],
        3 => [0.05, 0.1, 0.3],
        4 => [0.3, 0.3, 0.3],
        _ => [0.7, 0.7, 0.68],
    };
    let body = b.surface(MaterialKind::CarPaint, paint, AerialClass::Car, id);
    let glass = b.surface(
        MaterialKind::Glass,
        [0.05, 0.06, 0.07],
        AerialClass::Car,
        id,
    );
    let (sn, cs) = yaw.sin_cos();
    let fwd = Vec3::new(cs, sn, 0.0);
    b.prim(
        Shape::Cuboid {
            center: at + Vec3::new(0.0, 0.0, 0.6),
            half_extents: Vec3::new(2.3, 0.9, 0.38),
            yaw,
        },
        body,
    );
    b.prim(
        Shape::Cuboid {
            center: at + Vec3::new(0.0, 0.0, 1.24) - fwd * 0.2,
            half_extents: Vec3::new(1.25, 0.8, 0.26),
            yaw,
        },
        glass,
    );
    b.prim(
        Shape::Cuboid {
            center: at + Vec3::new(0.0, 0.0, 1.52) - fwd * 0.25,
            half_extents: Vec3::new(0.9, 0.76, 0.03),
            yaw,
        },
        body,
    );
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn demo_is_deterministic_and_well_formed() {
        let a = demo_geometry(3, 3, Lighting::default());
        let b = demo_geometry(3, 3, Lighting::default());
        assert_eq!(a, b);
        assert!(a.primitives.len() > 60);
        for p in &a.primitives {
            assert!((p.surface.object as usize) < a.objects.len());
        }
        for g in &a.ground {
            assert!((g.surface.object as usize) < a.objects.len());
        }
        assert_ne!(a, demo_geometry(4, 3, Lighting::default()));
    }
}
