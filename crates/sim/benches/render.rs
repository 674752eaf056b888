//! Renderer benchmarks: the 512x512 aerial frame (RGB + labels + depth +
//! object/lot ids, with shadows) single-threaded, and raw ray-cast rate.
//!
//! Run with `cargo bench -p doorstep-sim --bench render`.
//!
//! The machine is shared, so besides wall time the frame is also measured in
//! *thread CPU time* (`render_cpu/...`, from `/proc/thread-self/schedstat`),
//! which is what the renderer itself costs when it has a core to itself.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use criterion::measurement::{Measurement, ValueFormatter};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use doorstep_core::Pose;
use doorstep_sim::generate::{DEFAULT_SEED, GeneratorParams, generate};
use doorstep_sim::geometry::WorldGeometry;
use doorstep_sim::render::{CameraView, Renderer};
use glam::Vec3;
use std::hint::black_box;

/// Criterion measurement: CPU time of the calling thread (ns), read from
/// `/proc/thread-self/schedstat` (Linux; 0 where unavailable).
struct ThreadCpuTime;

fn thread_cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse().ok()))
        .unwrap_or(0)
}

impl Measurement for ThreadCpuTime {
    type Intermediate = u64;
    type Value = u64;
    fn start(&self) -> u64 {
        thread_cpu_ns()
    }
    fn end(&self, i: u64) -> u64 {
        thread_cpu_ns().saturating_sub(i)
    }
    fn add(&self, a: &u64, b: &u64) -> u64 {
        a + b
    }
    fn zero(&self) -> u64 {
        0
    }
    fn to_f64(&self, v: &u64) -> f64 {
        *v as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        &CpuFormatter
    }
}

/// Formats CPU nanoseconds as milliseconds.
struct CpuFormatter;

impl ValueFormatter for CpuFormatter {
    fn scale_values(&self, _typical: f64, values: &mut [f64]) -> &'static str {
        for v in values.iter_mut() {
            *v /= 1e6;
        }
        "ms cpu"
    }
    fn scale_throughputs(&self, _typical: f64, t: &Throughput, values: &mut [f64]) -> &'static str {
        let n = match t {
            Throughput::Elements(n) | Throughput::Bytes(n) | Throughput::BytesDecimal(n) => *n,
            _ => 1,
        } as f64;
        for v in values.iter_mut() {
            *v = n / (*v * 1e-9);
        }
        "elem/s cpu"
    }
    fn scale_for_machines(&self, _values: &mut [f64]) -> &'static str {
        "ns"
    }
}

/// The built-in default neighborhood, and where its recipient's house is.
fn bench_world() -> (WorldGeometry, Vec3) {
    let scene = generate(DEFAULT_SEED, &GeneratorParams::default());
    let c = scene
        .house_center(scene.recipient())
        .unwrap_or(glam::Vec2::ZERO);
    (scene.build_geometry(), c.extend(0.0))
}

fn render_frame(c: &mut Criterion) {
    let (geo, house) = bench_world();
    let r = Renderer::new(&geo);
    eprintln!(
        "bench world: {} primitives, {} ground patches",
        geo.primitives.len(),
        geo.ground.len()
    );
    let view = CameraView::down(&Pose::new(house + Vec3::new(0.0, 0.0, 25.0), 0.0));
    c.bench_function("render_down_512_25m", |b| {
        b.iter(|| black_box(r.render(black_box(&view))))
    });
    let high = CameraView::down(&Pose::new(house + Vec3::new(0.0, 0.0, 60.0), 0.3));
    c.bench_function("render_down_512_60m", |b| {
        b.iter(|| black_box(r.render(black_box(&high))))
    });
}

fn cast_rays(c: &mut Criterion) {
    let (geo, house) = bench_world();
    let r = Renderer::new(&geo);
    // 4096 rays of a 64x64 downward fan from 25 m and oblique rays.
    let view = CameraView::down_with(
        &Pose::new(house + Vec3::new(0.0, 0.0, 25.0), 0.0),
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

/// The 25 m frame in thread CPU time.
fn render_frame_cpu(c: &mut Criterion<ThreadCpuTime>) {
    let (geo, house) = bench_world();
    let r = Renderer::new(&geo);
    let view = CameraView::down(&Pose::new(house + Vec3::new(0.0, 0.0, 25.0), 0.0));
    let mut g = c.benchmark_group("render_cpu");
    g.bench_function("down_512_25m", |b| {
        b.iter(|| black_box(r.render(black_box(&view))))
    });
    g.finish();
    let (o, _) = view.ray(256.5, 256.5);
    let rays: Vec<(Vec3, Vec3)> = (0..64 * 64)
        .map(|i| view.ray((i % 64) as f32 * 8.0 + 0.5, (i / 64) as f32 * 8.0 + 0.5))
        .collect();
    let mut g = c.benchmark_group("rays_cpu");
    g.throughput(Throughput::Elements(rays.len() as u64));
    g.bench_function("cast_ray_4096", |b| {
        b.iter(|| {
            let mut n = 0u32;
            for (_, d) in &rays {
                n += r.cast_ray(o, *d, 1e3).is_some() as u32;
            }
            black_box(n)
        })
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20);
    targets = render_frame, cast_rays
}
criterion_group! {
    name = cpu_benches;
    config = Criterion::default().with_measurement(ThreadCpuTime).sample_size(20);
    targets = render_frame_cpu
}
criterion_main!(benches, cpu_benches);
