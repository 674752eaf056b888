//! The front-door route on an L-shaped house seen from 25 m (512x512), and
//! its replanning against a voxel map of the walls seen by stereo.
//!
//! `cargo bench -p doorstep-planning --bench route` (or `--profile dev`,
//! where this crate and its dependencies are optimised too).

use criterion::{Criterion, criterion_group, criterion_main};
use doorstep_core::{AerialClass, Intrinsics, LabelMap, Pose, T_BODY_DOWNCAM, Vec2, Vec3};
use doorstep_mapping::{AerialOccupancyGrid, VoxelMap, VoxelMapConfig};
use doorstep_planning::descent::PixelMask;
use doorstep_planning::route::{
    GridConfig, PlanningGrid, Replan, ReplanConfig, RouteConfig, footprint_from_roof_mask,
    footprint_route, plan_route_path, replan_path, to_flight_height,
};
use std::hint::black_box;

const SIZE: usize = 512;
const HEIGHT_M: f32 = 25.0;

fn in_house(p: Vec2) -> bool {
    ((0.0..=12.0).contains(&p.x) && (0.0..=6.0).contains(&p.y))
        || ((0.0..=6.0).contains(&p.x) && (0.0..=12.0).contains(&p.y))
}

fn aerial() -> (LabelMap, AerialOccupancyGrid) {
    let k = Intrinsics::from_hfov(SIZE as u32, SIZE as u32, 90f32.to_radians());
    let t = Pose::new(Vec3::new(6.0, 6.0, HEIGHT_M), 0.3)
        .to_transform()
        .compose(&T_BODY_DOWNCAM);
    let labels = LabelMap::from_fn(SIZE, SIZE, |u, v| {
        let p = t
            .transform_point(k.back_project(u as f32 + 0.5, v as f32 + 0.5, HEIGHT_M))
            .truncate();
        if in_house(p) {
            AerialClass::Roof
        } else if (p - Vec2::new(16.0, 10.0)).length() < 1.5 {
            AerialClass::Tree
        } else {
            AerialClass::Grass
        }
    });
    let grid = AerialOccupancyGrid::from_labels(&labels, &k, HEIGHT_M, &t)
        .unwrap_or_else(|e| panic!("{e}"));
    (labels, grid)
}

/// The house's walls up to 3 m and a stepladder on the route, as stereo
/// would see them: points every 5 cm, inserted from the route.
fn voxels(with_ladder: bool) -> VoxelMap {
    let mut map = VoxelMap::new(VoxelMapConfig::default()).unwrap_or_else(|e| panic!("{e}"));
    let corners = [
        (0.0, 0.0),
        (12.0, 0.0),
        (12.0, 6.0),
        (6.0, 6.0),
        (6.0, 12.0),
        (0.0, 12.0),
    ];
    let mut wall = Vec::new();
    for k in 0..corners.len() {
        let (a, b) = (corners[k], corners[(k + 1) % corners.len()]);
        let (a, b) = (Vec2::new(a.0, a.1), Vec2::new(b.0, b.1));
        let n = (a.distance(b) / 0.05) as usize;
        for i in 0..n {
            let p = a.lerp(b, i as f32 / n as f32);
            wall.extend((0..60).map(|j| p.extend(0.05 * j as f32)));
        }
    }
    for from in [
        Vec2::new(6.0, -2.5),
        Vec2::new(14.5, 3.0),
        Vec2::new(3.0, 14.5),
        Vec2::new(-2.5, 6.0),
    ] {
        map.insert_point_cloud(from.extend(2.0), &wall, 12.0);
    }
    if !with_ladder {
        return map;
    }
    let ladder: Vec<Vec3> = (0..13)
        .flat_map(|i| {
            (0..13).flat_map(move |j| {
                (0..50).map(move |k| {
                    Vec3::new(
                        6.7 + 0.05 * i as f32,
                        -2.8 + 0.05 * j as f32,
                        0.05 * k as f32,
                    )
                })
            })
        })
        .collect();
    map.insert_point_cloud(Vec3::new(3.0, -4.0, 2.0), &ladder, 12.0);
    map.insert_point_cloud(Vec3::new(3.0, -4.0, 2.0), &ladder, 12.0);
    map
}

fn bench_route(c: &mut Criterion) {
    let (labels, aerial) = aerial();
    let roof = PixelMask::of_class(&labels, AerialClass::Roof);
    let config = RouteConfig::default();
    let spot = Vec2::new(3.0, -4.0);
    let door = Some(Vec2::new(10.0, 0.0));
    c.bench_function("route/grid+footprint+route+A* (512x512 aerial)", |b| {
        b.iter(|| {
            let grid = PlanningGrid::from_aerial(&aerial, GridConfig::default())
                .unwrap_or_else(|e| panic!("{e}"));
            let f =
                footprint_from_roof_mask(&aerial, &roof, &config).unwrap_or_else(|e| panic!("{e}"));
            let r = footprint_route(&f, spot, door, &config).unwrap_or_else(|e| panic!("{e}"));
            black_box(plan_route_path(&grid, spot, &r, &config).unwrap_or_else(|e| panic!("{e}")))
        })
    });
    let grid =
        PlanningGrid::from_aerial(&aerial, GridConfig::default()).unwrap_or_else(|e| panic!("{e}"));
    let f = footprint_from_roof_mask(&aerial, &roof, &config).unwrap_or_else(|e| panic!("{e}"));
    let r = footprint_route(&f, spot, door, &config).unwrap_or_else(|e| panic!("{e}"));
    let path = to_flight_height(
        &plan_route_path(&grid, spot, &r, &config)
            .unwrap_or_else(|e| panic!("{e}"))
            .points,
        2.0,
    );
    let empty = VoxelMap::new(VoxelMapConfig::default()).unwrap_or_else(|e| panic!("{e}"));
    let walls = voxels(false);
    let map = voxels(true);
    let replan = ReplanConfig::default();
    assert_eq!(
        replan_path(&path, &empty, &grid, &replan),
        Ok(Replan::Clear)
    );
    assert_eq!(
        replan_path(&path, &walls, &grid, &replan),
        Ok(Replan::Clear)
    );
    let detoured = replan_path(&path, &map, &grid, &replan);
    assert!(
        matches!(detoured, Ok(Replan::Detoured { .. })),
        "{detoured:?}"
    );
    c.bench_function("route/replan, clear (empty map)", |b| {
        b.iter(|| black_box(replan_path(&path, &empty, &grid, &replan)))
    });
    c.bench_function("route/replan, clear (walls mapped)", |b| {
        b.iter(|| black_box(replan_path(&path, &walls, &grid, &replan)))
    });
    c.bench_function(
        "route/replan, detour round a stepladder (walls mapped)",
        |b| b.iter(|| black_box(replan_path(&path, &map, &grid, &replan))),
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10);
    targets = bench_route
}
criterion_main!(benches);
