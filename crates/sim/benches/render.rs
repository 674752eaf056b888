//! Renderer benchmarks: the 512x512 aerial frame (RGB + labels + depth +
//! object/lot ids, with shadows) single-threaded, and raw ray-cast rate.
//!
//! Run with `cargo bench -p doorstep-sim --bench render`.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use doorstep_core::Pose;
use doorstep_sim::geometry::{Lighting, WorldGeometry};
use doorstep_sim::render::demo::demo_geometry;
use doorstep_sim::render::{CameraView, Renderer};
use glam::Vec3;
use std::hint::black_box;

/// Lots on each side of the street in the benchmark neighborhood.
const BENCH_LOTS_PER_SIDE: u32 = 5;

fn bench_world() -> WorldGeometry {
    demo_geometry(1, BENCH_LOTS_PER_SIDE, Lighting::default())
}

fn render_frame(c: &mut Criterion) {
    let geo = bench_world();
    let r = Renderer::new(&geo);
    eprintln!(
        "bench world: {} primitives, {} ground patches",
        geo.primitives.len(),
        geo.ground.len()
    );
    let view = CameraView::down(&Pose::new(Vec3::new(0.0, 20.0, 25.0), 0.0));
    c.bench_function("render_down_512_25m", |b| {
        b.iter(|| black_box(r.render(black_box(&view))))
    });
    let high = CameraView::down(&Pose::new(Vec3::new(0.0, 0.0, 60.0), 0.3));
    c.bench_function("render_down_512_60m", |b| {
        b.iter(|| black_box(r.render(black_box(&high))))
    });
}

fn cast_rays(c: &mut Criterion) {
    let geo = bench_world();
    let r = Renderer::new(&geo);
    // 4096 rays of a 64x64 downward fan from 25 m and oblique rays.
    let view = CameraView::down_with(
        &Pose::new(Vec3::new(0.0, 20.0, 25.0), 0.0),
        doorstep_core::Intrinsics::default_down().scaled_to(64, 64),
    );
    let rays: Vec<(Vec3, Vec3)> = (0..64 * 64)
        .map(|i| view.ray((i % 64) as f32 + 0.5, (i / 64) as f32 + 0.5))
        .collect();
    c.bench_function("cast_ray_4096", |b| {
        b.iter(|| {
            let mut n = 0u32;
            for (o, d) in &rays {
                n += r.cast_ray(*o, *d, 1e3).is_some() as u32;
            }
            black_box(n)
        })
    });
    c.bench_function("distance_to_nearest_4096", |b| {
        b.iter(|| {
            let mut s = 0.0f32;
            for (o, d) in &rays {
                s += r.distance_to_nearest(*o + *d * 20.0, 5.0);
            }
            black_box(s)
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = render_frame, cast_rays
}
criterion_main!(benches);
