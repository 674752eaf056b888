//! One mapping step of the front-door stage on one thread: SGM of the
//! simulator's 320x240 front pair, the disparity to a world cloud, and the
//! cloud into a 0.1 m voxel map. The flight maps and replans at 2 Hz or more
//! only if the whole step takes at most 100 ms.
//!
//! `cargo bench -p doorstep-perception --bench stereo_frame`. The pair is
//! house 5001 of the generator from the hover 5 m before its front door
//! (`tests/fixtures/sim-front-5001/`, written by `doorstep stereo --sim-seed
//! 5001`).
//!
//! Each routine is measured twice: by the wall clock (`front_stereo_320x240`)
//! and by the thread's CPU time (`front_stereo_320x240_cpu`, Linux's
//! `/proc/thread-self/schedstat`, charged in scheduler ticks but summed over
//! a whole sample of iterations). On a machine shared with other work the
//! wall clock also counts the time the thread waited for a core; the CPU time
//! is what the step costs on a core of its own.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use criterion::measurement::{Measurement, ValueFormatter, WallTime};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use doorstep_core::{Intrinsics, Pose, StereoFrame, T_BODY_FRONTCAM, Vec3};
use doorstep_mapping::{VoxelMap, VoxelMapConfig};
use doorstep_perception::data::read_rgb;
use doorstep_perception::stereo::{
    SgmConfig, StereoMatcher, disparity_to_points_world, match_stereo_rgb, to_gray,
};
use std::hint::black_box;
use std::path::PathBuf;

/// Disparities searched for the front camera: 32 px is 0.6 m at its 160 px
/// focal length and 0.12 m baseline.
const NUM_DISPARITIES: usize = 32;
/// Rays are cut at this range (m): stereo depth at 25 m is off by metres.
const MAX_RANGE_M: f32 = 25.0;

fn frame() -> StereoFrame {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/sim-front-5001");
    StereoFrame {
        id: 5001,
        stamp_s: 0.0,
        intrinsics: Intrinsics::from_hfov(320, 240, 90f32.to_radians()),
        baseline_m: 0.12,
        t_body_left: T_BODY_FRONTCAM,
        pose_est: Pose::new(Vec3::new(0.0, 0.0, 2.0), 0.0),
        left: read_rgb(&dir.join("left.png")).unwrap(),
        right: read_rgb(&dir.join("right.png")).unwrap(),
    }
}

/// The CPU time of the calling thread (ns), 0 where the OS does not say.
fn thread_cpu_ns() -> u64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse().ok())
        .unwrap_or(0)
}

/// Criterion's measurement by the thread's CPU time, in nanoseconds
/// (formatted as the wall clock's durations are).
struct ThreadCpuTime;

static WALL: WallTime = WallTime;

impl Measurement for ThreadCpuTime {
    type Intermediate = u64;
    type Value = u64;
    fn start(&self) -> u64 {
        thread_cpu_ns()
    }
    fn end(&self, start: u64) -> u64 {
        thread_cpu_ns().saturating_sub(start)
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
        WALL.formatter()
    }
}

fn bench_wall(c: &mut Criterion) {
    bench(c, "front_stereo_320x240");
}

fn bench_cpu(c: &mut Criterion<ThreadCpuTime>) {
    bench(c, "front_stereo_320x240_cpu");
}

fn bench<M: Measurement>(c: &mut Criterion<M>, group: &str) {
    let frame = frame();
    let config = SgmConfig {
        num_disparities: NUM_DISPARITIES,
        ..SgmConfig::default()
    };
    let disparity = match_stereo_rgb(&frame.left, &frame.right, &config).unwrap();
    let cloud = disparity_to_points_world(&disparity, &frame, MAX_RANGE_M);
    let insert = |cloud: &doorstep_perception::stereo::StereoCloud| {
        let mut map = VoxelMap::new(VoxelMapConfig::default()).unwrap();
        map.insert_point_cloud(cloud.origin_world, &cloud.points_world, MAX_RANGE_M);
        map
    };
    let mut g = c.benchmark_group(group);
    g.throughput(Throughput::Elements(320 * 240));
    g.sample_size(20);
    // The flight keeps one matcher and its buffers from frame to frame.
    let mut matcher = StereoMatcher::new(config.clone()).unwrap();
    let mut match_frame = |f: &StereoFrame| {
        matcher
            .match_pair(&to_gray(black_box(&f.left)), &to_gray(black_box(&f.right)))
            .unwrap()
    };
    g.bench_function("sgm", |b| b.iter(|| match_frame(&frame)));
    g.bench_function("sgm_fresh_buffers", |b| {
        b.iter(|| match_stereo_rgb(black_box(&frame.left), black_box(&frame.right), &config))
    });
    g.bench_function("cloud_and_insert", |b| {
        b.iter(|| {
            insert(&disparity_to_points_world(
                black_box(&disparity),
                &frame,
                MAX_RANGE_M,
            ))
        })
    });
    g.bench_function("sgm_cloud_and_insert", |b| {
        b.iter(|| {
            let d = match_frame(&frame);
            insert(&disparity_to_points_world(&d, &frame, MAX_RANGE_M))
        })
    });
    g.finish();
    eprintln!(
        "{} of {} pixels valid, {} points in the cloud",
        disparity.valid_count(),
        320 * 240,
        cloud.points_world.len()
    );
}

criterion_group!(wall, bench_wall);
criterion_group! {
    name = cpu;
    config = Criterion::default().with_measurement(ThreadCpuTime);
    targets = bench_cpu
}
criterion_main!(wall, cpu);
