//! Exact Euclidean distance transform: Felzenszwalb-Huttenlocher vs brute force.
//!
//! `cargo bench -p doorstep-planning --bench edt`. The brute force is
//! O(pixels x obstacle pixels), so it runs on a sparse 512x512 mask (the fast
//! one on the same mask and on a dense one).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use doorstep_planning::descent::edt::{
    distance_transform, distance_transform_brute_force, distance_transform_with_border,
};
use doorstep_planning::descent::{PixelMask, PixelSpacing};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

const SIZE: usize = 512;

fn mask(density: f64, stream: &str) -> PixelMask {
    let mut rng = ChaCha8Rng::seed_from_u64(doorstep_core::rng::derive_seed(1, stream));
    PixelMask::from_fn(SIZE, SIZE, |_, _| rng.random_bool(density))
}

fn bench(c: &mut Criterion) {
    let spacing = PixelSpacing {
        along_u: 0.1,
        along_v: 0.1,
    };
    let sparse = mask(0.0005, "edt-bench-sparse"); // ~130 obstacle pixels
    let dense = mask(0.2, "edt-bench-dense");
    let mut g = c.benchmark_group("edt_512");
    g.throughput(Throughput::Elements((SIZE * SIZE) as u64));
    g.sample_size(10);
    g.bench_function("vanilla_sparse", |b| {
        b.iter(|| distance_transform_brute_force(black_box(&sparse), spacing))
    });
    g.bench_function("fast_sparse", |b| {
        b.iter(|| distance_transform(black_box(&sparse), spacing))
    });
    g.bench_function("fast_dense", |b| {
        b.iter(|| distance_transform(black_box(&dense), spacing))
    });
    g.bench_function("fast_dense_with_border", |b| {
        b.iter(|| distance_transform_with_border(black_box(&dense), spacing))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
