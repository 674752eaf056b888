//! The downward range finder: its noise belongs to the step, not to the
//! reading, and it reports whole centimetres.
//!
//! Over MAVLink the simulator publishes DISTANCE_SENSOR once per step, in
//! centimetres, while the in-process mission reads the range when it needs
//! it. Both must see the same value at the same step, or the two runs of one
//! delivery part ways (docs/mavlink.md).
#![allow(clippy::unwrap_used, clippy::expect_used)] // a failed unwrap is a failed test

use doorstep_core::{Pose, Sensors, Vec3};
use doorstep_sim::flight::{FlightConfig, RANGE_COUNTS_PER_M, SimDrone};
use doorstep_sim::generate::{GeneratorParams, generate};
use doorstep_sim::render::Renderer;
use std::sync::Arc;

fn drone(seed: u64) -> SimDrone {
    let scene = generate(4242, &GeneratorParams::default());
    let renderer = Arc::new(Renderer::new(&scene.build_geometry()));
    // High above the scene's origin: the ray always meets the ground or a roof.
    let config = FlightConfig {
        range_sigma_m: 0.05,
        ..FlightConfig::default()
    };
    SimDrone::new(
        renderer,
        config,
        Pose::new(Vec3::new(0.0, 0.0, 20.0), 0.0),
        seed,
    )
}

#[test]
fn reading_the_range_twice_in_a_step_gives_the_same_value() {
    let mut d = drone(7);
    for _ in 0..20 {
        let a = d.range_down().unwrap().distance_m;
        let b = d.range_down().unwrap().distance_m;
        assert_eq!(a.to_bits(), b.to_bits(), "two reads in one step differ");
        d.step();
    }
}

#[test]
fn the_noise_at_a_step_does_not_depend_on_earlier_reads() {
    // One drone reads every step, the other only every fifth; where both read,
    // they read the same.
    let (mut every, mut some) = (drone(11), drone(11));
    for step in 0..40 {
        let a = every.range_down().unwrap().distance_m;
        if step % 5 == 0 {
            let b = some.range_down().unwrap().distance_m;
            assert_eq!(a.to_bits(), b.to_bits(), "step {step}: {a} against {b}");
        }
        every.step();
        some.step();
    }
}

#[test]
fn the_noise_changes_from_step_to_step_and_with_the_seed() {
    let mut d = drone(3);
    let mut readings = Vec::new();
    for _ in 0..30 {
        readings.push(d.range_down().unwrap().distance_m);
        d.step();
    }
    let mean = readings.iter().sum::<f32>() / readings.len() as f32;
    let spread = readings
        .iter()
        .map(|r| (r - mean).abs())
        .fold(0.0_f32, f32::max);
    assert!(
        spread >= 0.02,
        "30 readings at sigma 5 cm spread only {spread} m"
    );
    let other = drone(4).range_down().unwrap().distance_m;
    let first = drone(3).range_down().unwrap().distance_m;
    let same_seed = drone(3).range_down().unwrap().distance_m;
    assert_eq!(first.to_bits(), same_seed.to_bits(), "one seed, two values");
    assert_ne!(
        first.to_bits(),
        other.to_bits(),
        "seeds 3 and 4 drew the same noise"
    );
}

#[test]
fn readings_are_whole_centimetres_decoded_as_a_link_would() {
    let mut d = drone(5);
    for _ in 0..20 {
        let r = d.range_down().unwrap().distance_m;
        let counts = (r * RANGE_COUNTS_PER_M).round();
        // Exactly what DISTANCE_SENSOR's `cm / 100` decodes to.
        assert_eq!(
            r.to_bits(),
            (counts / RANGE_COUNTS_PER_M).to_bits(),
            "{r} m"
        );
        d.step();
    }
}
