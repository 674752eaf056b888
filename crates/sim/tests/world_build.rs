//! Scene -> WorldGeometry: roofs, doors, recesses, classes, the object table,
//! and agreement between the solid geometry and the 2D obstacle footprints
//! the scoring uses.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use doorstep_core::AerialClass;
use doorstep_sim::generate::{GeneratorParams, generate};
use doorstep_sim::geometry::{ObjectKind, Primitive, Shape, WorldGeometry};
use doorstep_sim::world::{Scene, plane};
use glam::{Vec2, Vec3};

const FIXTURE: &str = include_str!("fixtures/one_house.json");

fn fixture_with(from: &str, to: &str) -> Scene {
    let text = FIXTURE.replace(from, to);
    assert_ne!(text, FIXTURE, "edit did not apply");
    Scene::from_json_str(&text, "edited").unwrap()
}

fn kind_of(g: &WorldGeometry, p: &Primitive) -> ObjectKind {
    g.objects[p.surface.object as usize].kind
}

fn prims(g: &WorldGeometry, kind: ObjectKind) -> Vec<&Primitive> {
    g.primitives
        .iter()
        .filter(|p| kind_of(g, p) == kind)
        .collect()
}

/// Points spanning a primitive's horizontal extent.
fn xy_samples(shape: &Shape) -> Vec<Vec2> {
    match *shape {
        Shape::Triangle { v } => v.iter().map(|p| p.truncate()).collect(),
        Shape::Cuboid {
            center,
            half_extents,
            yaw,
        } => {
            let (u, w) = (Vec2::from_angle(yaw), Vec2::from_angle(yaw).perp());
            plane::rect_corners(center.truncate(), u, w, half_extents.x, half_extents.y)
        }
        Shape::Cylinder { base, radius, .. } => (0..8)
            .map(|k| base.truncate() + Vec2::from_angle(k as f32 * 0.785) * radius)
            .collect(),
        Shape::Ellipsoid { center, radii } => (0..8)
            .map(|k| {
                let d = Vec2::from_angle(k as f32 * 0.785);
                center.truncate() + Vec2::new(d.x * radii.x, d.y * radii.y)
            })
            .collect(),
    }
}

fn inside_cuboid(shape: &Shape, p: Vec3) -> bool {
    let Shape::Cuboid {
        center,
        half_extents,
        yaw,
    } = *shape
    else {
        return false;
    };
    let d = p - center;
    let (u, w) = (Vec2::from_angle(yaw), Vec2::from_angle(yaw).perp());
    let local = Vec3::new(d.truncate().dot(u), d.truncate().dot(w), d.z);
    local.abs().cmple(half_extents).all()
}

#[test]
fn gable_roof_has_the_right_ridge_eaves_and_ends() {
    let s = Scene::from_json_str(FIXTURE, "one_house").unwrap();
    let g = s.build_geometry();
    let roof: Vec<_> = prims(&g, ObjectKind::HouseRoof)
        .into_iter()
        .filter(|p| matches!(p.shape, Shape::Triangle { v } if v.iter().all(|q| q.x <= 6.6)))
        .collect();
    // House wing: 2 planes x 2 triangles (the garage's are at x > 6).
    let verts: Vec<Vec3> = roof
        .iter()
        .flat_map(|p| match p.shape {
            Shape::Triangle { v } => v.to_vec(),
            _ => vec![],
        })
        .collect();
    assert_eq!(roof.len(), 4);
    let tan = 30f32.to_radians().tan();
    let zmax = verts.iter().map(|v| v.z).fold(f32::MIN, f32::max);
    let zmin = verts.iter().map(|v| v.z).fold(f32::MAX, f32::min);
    assert!((zmax - (3.0 + 5.0 * tan)).abs() < 1e-4, "ridge {zmax}");
    assert!((zmin - (3.0 - 0.5 * tan)).abs() < 1e-4, "eave {zmin}");
    let (xmin, xmax) = verts
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), v| (a.min(v.x), b.max(v.x)));
    let (ymin, ymax) = verts
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), v| (a.min(v.y), b.max(v.y)));
    assert!((xmin + 6.5).abs() < 1e-4 && (xmax - 6.5).abs() < 1e-4);
    assert!((ymin - 14.5).abs() < 1e-4 && (ymax - 25.5).abs() < 1e-4);
    assert!(roof.iter().all(|p| p.surface.class == AerialClass::Roof));
    // Gable-end triangles close the walls up to the ridge at x = +-6.
    let ends = prims(&g, ObjectKind::HouseWall)
        .into_iter()
        .filter(|p| matches!(p.shape, Shape::Triangle { v } if v.iter().all(|q| (q.x.abs() - 6.0).abs() < 1e-4)))
        .count();
    assert_eq!(ends, 2);
}

#[test]
fn hip_and_flat_roofs() {
    let s = fixture_with(
        r#""roof": { "kind": "gable", "pitch_deg": 30.0"#,
        r#""roof": { "kind": "hip", "pitch_deg": 30.0"#,
    );
    let g = s.build_geometry();
    let house_roof: Vec<_> = prims(&g, ObjectKind::HouseRoof)
        .into_iter()
        .filter(|p| matches!(p.shape, Shape::Triangle { v } if v.iter().all(|q| q.x <= 6.6)))
        .collect();
    assert_eq!(house_roof.len(), 6, "two trapezoids and two hip ends");
    let ridge: Vec<Vec3> = house_roof
        .iter()
        .flat_map(|p| match p.shape {
            Shape::Triangle { v } => v.to_vec(),
            _ => vec![],
        })
        .filter(|v| v.z > 5.0)
        .collect();
    // Ridge shortened by the short half size at both ends: x in [-1, 1].
    assert!(
        ridge
            .iter()
            .all(|v| v.x.abs() <= 1.0 + 1e-4 && (v.y - 20.0).abs() < 1e-4)
    );

    let s = fixture_with(
        r#""roof": { "kind": "gable", "pitch_deg": 30.0"#,
        r#""roof": { "kind": "flat", "pitch_deg": 0.0"#,
    );
    let g = s.build_geometry();
    let slab = prims(&g, ObjectKind::HouseRoof)
        .into_iter()
        .find_map(|p| match p.shape {
            Shape::Cuboid {
                center,
                half_extents,
                ..
            } if center.x.abs() < 1e-4 => Some((center, half_extents)),
            _ => None,
        })
        .unwrap();
    assert!(
        (slab.0.z - slab.1.z - 3.0).abs() < 1e-4,
        "flat roof sits on the walls"
    );
}

#[test]
fn doors_stand_proud_of_the_wall_and_recessed_doors_sit_in_a_niche() {
    let s = Scene::from_json_str(FIXTURE, "one_house").unwrap();
    let g = s.build_geometry();
    let door = prims(&g, ObjectKind::FrontDoor)[0];
    let Shape::Cuboid {
        center,
        half_extents,
        ..
    } = door.shape
    else {
        panic!("door is a cuboid")
    };
    // The house faces -y; the wall face is y = 15, the door's face in front of it.
    assert!(
        center.y - half_extents.y < 15.0 - 0.04,
        "door face {}",
        center.y - half_extents.y
    );
    assert!((center.z - 1.05).abs() < 1e-4 && (2.0 * half_extents.x - 1.0).abs() < 1e-4);
    assert_eq!(prims(&g, ObjectKind::Window).len(), 1);
    assert_eq!(prims(&g, ObjectKind::GarageDoor).len(), 1);
    let walls = prims(&g, ObjectKind::HouseWall);
    assert!(
        walls
            .iter()
            .any(|w| inside_cuboid(&w.shape, Vec3::new(0.0, 15.1, 1.0)))
    );

    let s = fixture_with(
        r#""position": [0.0, 15.0], "width_m": 1.0,"#,
        r#""position": [0.0, 15.0], "recess_m": 0.6, "width_m": 1.0,"#,
    );
    let g = s.build_geometry();
    let door = prims(&g, ObjectKind::FrontDoor)[0];
    let Shape::Cuboid {
        center,
        half_extents,
        ..
    } = door.shape
    else {
        panic!("door is a cuboid")
    };
    assert!(
        (center.y - half_extents.y - (15.6 - 0.05)).abs() < 1e-4,
        "recessed face at 15.55"
    );
    // The wall is open in front of the door (no wall between the door and
    // the street), closed above it and beside the niche.
    let walls = prims(&g, ObjectKind::HouseWall);
    for y in [15.05, 15.2, 15.45] {
        assert!(
            !walls
                .iter()
                .any(|w| inside_cuboid(&w.shape, Vec3::new(0.0, y, 1.0))),
            "wall at y {y}"
        );
    }
    assert!(
        walls
            .iter()
            .any(|w| inside_cuboid(&w.shape, Vec3::new(0.0, 15.1, 2.6))),
        "header"
    );
    assert!(
        walls
            .iter()
            .any(|w| inside_cuboid(&w.shape, Vec3::new(-2.0, 15.1, 1.0))),
        "wall beside"
    );
}

#[test]
fn classes_and_object_table() {
    let s = generate(5, &GeneratorParams::default());
    let g = s.build_geometry();
    let n = g.objects.len() as u32;
    assert!(g.primitives.iter().all(|p| p.surface.object < n));
    assert!(
        g.ground
            .iter()
            .all(|p| p.surface.object < n && plane::signed_area(&p.polygon) > 0.0)
    );
    for p in &g.primitives {
        let want = match kind_of(&g, p) {
            ObjectKind::Tree => Some(AerialClass::Tree),
            ObjectKind::Bush => Some(AerialClass::Vegetation),
            ObjectKind::Car => Some(AerialClass::Car),
            ObjectKind::Fence => Some(AerialClass::Fence),
            ObjectKind::HouseRoof => Some(AerialClass::Roof),
            ObjectKind::FrontDoor | ObjectKind::Window | ObjectKind::GarageDoor => {
                Some(AerialClass::Other)
            }
            _ => None,
        };
        if let Some(c) = want {
            assert_eq!(p.surface.class, c, "{:?}", kind_of(&g, p));
        }
    }
    for kind in [
        ObjectKind::Road,
        ObjectKind::Sidewalk,
        ObjectKind::Driveway,
        ObjectKind::FrontLawn,
        ObjectKind::BackLawn,
    ] {
        assert!(
            g.ground
                .iter()
                .any(|p| g.objects[p.surface.object as usize].kind == kind),
            "{kind:?}"
        );
    }
    let lawn = g
        .ground
        .iter()
        .find(|p| g.objects[p.surface.object as usize].kind == ObjectKind::FrontLawn)
        .unwrap();
    let drive = g
        .ground
        .iter()
        .find(|p| g.objects[p.surface.object as usize].kind == ObjectKind::Driveway)
        .unwrap();
    assert!(drive.priority > lawn.priority && drive.surface.class == AerialClass::Paved);
    // Every lot's house has one front door object on that lot.
    for lot in 0..s.lots.len() as u32 {
        let fronts = g
            .objects
            .iter()
            .filter(|o| o.kind == ObjectKind::FrontDoor && o.lot == Some(lot))
            .count();
        assert_eq!(fronts, 1, "lot {lot}");
    }
    // Houses differ in colour.
    let roofs: Vec<[f32; 3]> = g
        .primitives
        .iter()
        .filter(|p| kind_of(&g, p) == ObjectKind::HouseRoof)
        .map(|p| p.surface.material.albedo)
        .collect();
    assert!(roofs.iter().any(|c| *c != roofs[0]));
    assert_eq!(g, s.build_geometry(), "deterministic");
}

#[test]
fn solid_geometry_lies_inside_the_obstacle_footprints() {
    for seed in 1..=30 {
        let s = generate(seed, &GeneratorParams::default());
        let g = s.build_geometry();
        let obstacles = s.obstacle_footprints();
        for p in &g.primitives {
            for q in xy_samples(&p.shape) {
                let d = obstacles
                    .iter()
                    .map(|o| o.distance(q))
                    .fold(f32::INFINITY, f32::min);
                assert!(
                    d < 0.02,
                    "seed {seed}: {:?} at {q} is {d} m outside every obstacle",
                    kind_of(&g, p)
                );
            }
        }
    }
}

#[test]
fn a_polygon_house_builds_walls_and_a_roof() {
    let s = fixture_with(
        r#""footprint": {
          "type": "wings",
          "wings": [{ "center": [0.0, 20.0], "half_depth_m": 5.0, "half_width_m": 6.0 }]
        }"#,
        r#""footprint": { "type": "polygon", "points": [[-6.0, 15.0], [6.0, 15.0], [6.0, 21.0], [2.0, 25.0], [-6.0, 25.0]] }"#,
    );
    let g = s.build_geometry();
    let walls = prims(&g, ObjectKind::HouseWall).len();
    assert!(
        walls >= 5 + 4,
        "five house walls and four garage walls, got {walls}"
    );
    let roof = prims(&g, ObjectKind::HouseRoof);
    assert!(
        roof.iter()
            .any(|p| matches!(p.shape, Shape::Triangle { v } if v.iter().any(|q| q.z > 4.0)))
    );
    assert!(s.front_door(0).is_some());
}
