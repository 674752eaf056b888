//! The whole descent estimator on a 512x512 street scene.
//!
//! `cargo bench -p doorstep-planning --bench plan`. Also the obstacle mask
//! with obstacles standing up from the ground against the flat one, the
//! part of the clearance map the heights add.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use doorstep_core::{
    AerialClass, DeliveryTarget, Intrinsics, LabelMap, Pose, T_BODY_DOWNCAM, Vec2, Vec3,
};
use doorstep_planning::descent::{
    AerialView, DescentPlanner, ObstacleHeights, PixelMask, RoofTracker, elevated_obstacle_mask,
};
use std::hint::black_box;

const SIZE: u32 = 512;
const HEIGHT_M: f32 = 25.0;

/// A house facing +v with a driveway, a sidewalk and a road, neighbours, trees.
fn street(k: &Intrinsics) -> LabelMap {
    let m_per_px = HEIGHT_M / k.fx;
    LabelMap::from_fn(SIZE as usize, SIZE as usize, |u, v| {
        let p = (Vec2::new(u as f32 + 0.5, v as f32 + 0.5) - Vec2::new(k.cx, k.cy)) * m_per_px;
        let house = |x0: f32| (p.x - x0).abs() <= 7.0 && p.y.abs() <= 5.0;
        if house(0.0) || house(-20.0) || house(20.0) {
            AerialClass::Roof
        } else if ((p.x - 3.5).abs() <= 1.75 && (5.0..16.0).contains(&p.y))
            || (13.0..14.5).contains(&p.y)
            || (16.0..24.0).contains(&p.y)
        {
            AerialClass::Paved
        } else if (p - Vec2::new(-5.0, -13.0)).length() <= 2.0
            || (p - Vec2::new(6.0, 9.0)).length() <= 1.5
        {
            AerialClass::Tree
        } else {
            AerialClass::Grass
        }
    })
}

fn bench(c: &mut Criterion) {
    let k = Intrinsics::from_hfov(SIZE, SIZE, 90f32.to_radians());
    let labels = street(&k);
    let view = AerialView {
        labels: &labels,
        intrinsics: k,
        height_m: HEIGHT_M,
        t_world_cam: Pose::new(Vec3::new(0.0, 0.0, HEIGHT_M), 0.0)
            .to_transform()
            .compose(&T_BODY_DOWNCAM),
    };
    let planner = DescentPlanner::default();
    let mut g = c.benchmark_group("plan_512");
    g.throughput(Throughput::Elements((SIZE * SIZE) as u64));
    g.sample_size(10);
    for target in [DeliveryTarget::BackYard, DeliveryTarget::FrontDoor] {
        g.bench_function(target.name(), |b| {
            b.iter(|| {
                planner
                    .plan(black_box(&view), target, &mut RoofTracker::new())
                    .map(|p| p.region.area_px)
            })
        });
    }
    let nadir = Vec2::new(k.cx, k.cy);
    g.bench_function("obstacle_mask_flat", |b| {
        b.iter(|| PixelMask::obstacles(black_box(&labels)).count())
    });
    g.bench_function("obstacle_mask_elevated", |b| {
        b.iter(|| {
            elevated_obstacle_mask(
                black_box(&labels),
                nadir,
                HEIGHT_M,
                &ObstacleHeights::default(),
            )
            .count()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
