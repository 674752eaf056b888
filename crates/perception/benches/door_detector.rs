//! The learned door detector on one front-camera frame, on one thread: the
//! 320x240 left image letterboxed (halved) to the network's input, the
//! network, and the peaks decoded into boxes. Issue 30 asks for at most
//! 30 ms per frame on one core.
//!
//! `cargo bench -p doorstep-perception --bench door_detector`. The frame is
//! house 5001's front view (`tests/fixtures/sim-front-5001/left.png`); the
//! network is the shipped one (`models/door-detector/`), or, where a
//! checkout has none, a freshly drawn network of the same shape (the same
//! work per frame). `network_only` leaves out the resize and the decoding.
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use doorstep_perception::data::read_rgb;
use doorstep_perception::door::detector::{
    DetectorNet, DetectorSpec, LearnedDoorDetector, letterbox,
};
use std::hint::black_box;
use std::path::PathBuf;

fn detector() -> LearnedDoorDetector {
    let shipped = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../models/door-detector");
    LearnedDoorDetector::load(&shipped).unwrap_or_else(|e| {
        eprintln!("{e}\nbenchmarking a fresh network of the default shape instead");
        let spec = DetectorSpec::default();
        let net = DetectorNet::seeded(&spec, 1);
        LearnedDoorDetector::from_net(spec, &net)
    })
}

fn bench(c: &mut Criterion) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/sim-front-5001");
    let left = read_rgb(&dir.join("left.png")).unwrap();
    let det = detector();
    let threshold = det.spec().score_threshold;
    let (input, _) = letterbox(&left, det.spec().input_width, det.spec().input_height);
    let mut g = c.benchmark_group("door_detector_320x240");
    g.throughput(Throughput::Elements(320 * 240));
    g.sample_size(50);
    g.bench_function("frame", |b| {
        b.iter(|| det.detect_image(black_box(&left), threshold))
    });
    g.bench_function("network_only", |b| {
        b.iter(|| det.detect_input(black_box(&input), threshold))
    });
    g.finish();
    eprintln!(
        "{} detections on the frame at threshold {threshold:.2}",
        det.detect_image(&left, threshold).len()
    );
}

criterion_group!(benches, bench);
criterion_main!(benches);
