//! `deliver`'s numeric arguments, however wrong: every run ends in a clear
//! error or an outcome, pictures included, and never hangs or panics.
//!
//! A mistyped `--start 1e9,0` once drew a trajectory line 10^10 pixels long
//! and ran for hours; the start is now bounded and every picture clipped.
#![allow(clippy::unwrap_used, clippy::expect_used)] // a failed unwrap is a failed test

use doorstep::episode::{EpisodeSpec, SegmenterKind, run_episode};
use doorstep::pictures::episode_pictures;
use doorstep_autonomy::MissionConfig;
use doorstep_core::{DeliveryTarget, Vec2};
use doorstep_sim::flight::FlightConfig;
use doorstep_sim::generate::{DEFAULT_SEED, GeneratorParams, generate};
use doorstep_sim::world::Scene;
use proptest::prelude::*;
use std::sync::{Arc, OnceLock, mpsc};
use std::time::{Duration, Instant};

/// A run that takes longer than this is a hang, not a slow delivery: a
/// whole delivery with pictures takes seconds in the test profile.
const HANG_S: u64 = 240;

fn scene() -> Arc<Scene> {
    static SCENE: OnceLock<Arc<Scene>> = OnceLock::new();
    SCENE
        .get_or_init(|| Arc::new(generate(DEFAULT_SEED, &GeneratorParams::default())))
        .clone()
}

/// What `deliver` does with these numbers: the episode, then its pictures.
/// `Ok(true)` when the episode ran, `Ok(false)` when it was refused with a
/// message; the message must say what was wrong.
fn deliver(start: (f32, f32), height: f32, yaw_deg: f32, wind: f32) -> Result<bool, String> {
    let flight = FlightConfig {
        wind_drift_m: wind,
        ..FlightConfig::default()
    };
    let spec = EpisodeSpec {
        scene: scene(),
        scene_label: "default".into(),
        seed: 3,
        target: DeliveryTarget::BackYard,
        start_offset_m: Vec2::new(start.0, start.1),
        start_height_m: height,
        start_yaw_rad: yaw_deg.to_radians(),
        flight,
        mission: MissionConfig::default(),
        method: doorstep::episode::Method::Doorstep,
        segmenter: SegmenterKind::Oracle,
        segmenter_model: None,
        door_detector: None,
        depth: Default::default(),
        obstacle_after_photo: false,
    };
    match run_episode(&spec) {
        Ok(episode) => {
            let pictures = episode_pictures(&spec.scene, &episode);
            if pictures.is_empty() {
                return Err("an episode that ran drew no pictures".into());
            }
            Ok(true)
        }
        Err(e) => {
            let msg = format!("{e:#}");
            if msg.len() < 20 {
                return Err(format!("refused without a clear message: '{msg}'"));
            }
            Ok(false)
        }
    }
}

/// Runs [`deliver`] on a thread and fails the test if it does not end in
/// [`HANG_S`] or if it panics.
fn deliver_bounded(start: (f32, f32), height: f32, yaw: f32, wind: f32) -> bool {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        let r = std::panic::catch_unwind(|| deliver(start, height, yaw, wind));
        let _ = tx.send(r);
    });
    match rx.recv_timeout(Duration::from_secs(HANG_S)) {
        Ok(Ok(Ok(ran))) => ran,
        Ok(Ok(Err(e))) => panic!("start {start:?} height {height} yaw {yaw} wind {wind}: {e}"),
        Ok(Err(_)) => panic!("start {start:?} height {height} yaw {yaw} wind {wind}: panicked"),
        Err(_) => panic!(
            "start {start:?} height {height} yaw {yaw} wind {wind}: still running after {HANG_S} s"
        ),
    }
}

/// Numbers a user could type: huge, tiny, negative, zero, NaN, infinite,
/// and ordinary ones in `ordinary`.
fn wild(ordinary: std::ops::Range<f32>) -> impl Strategy<Value = f32> {
    prop_oneof![
        Just(f32::NAN),
        Just(f32::INFINITY),
        Just(f32::NEG_INFINITY),
        Just(1e30f32),
        Just(-1e30f32),
        Just(1e9f32),
        Just(-1e9f32),
        Just(1e-30f32),
        Just(0.0f32),
        Just(-1.0f32),
        ordinary,
    ]
}

proptest! {
    // Each case may fly a whole delivery: a few dozen cover the special
    // values in every argument.
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]
    #[test]
    fn any_numbers_end_in_an_error_or_an_outcome(
        x in wild(-400.0..400.0),
        y in wild(-400.0..400.0),
        height in wild(0.0..80.0),
        yaw in wild(-720.0..720.0),
        wind in wild(0.0..15.0),
    ) {
        deliver_bounded((x, y), height, yaw, wind);
    }
}

#[test]
fn a_start_a_billion_metres_off_is_refused_at_once_by_the_command() {
    let started = Instant::now();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_doorstep"))
        .args([
            "deliver",
            "--start",
            "1e9,0",
            "--segmenter",
            "oracle",
            "--out",
        ])
        .arg(std::env::temp_dir().join(format!("doorstep-far-start-{}", std::process::id())))
        .output()
        .expect("run doorstep");
    assert!(!out.status.success(), "a start 1e9 m away was accepted");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("start offset") && err.contains("at most 300 m"),
        "unclear message: {err}"
    );
    // A hang guard, not a speed target: refusing costs building the scene.
    assert!(started.elapsed() < Duration::from_secs(HANG_S));
}

#[test]
fn a_start_far_but_allowed_ends_in_an_outcome_with_its_pictures() {
    // 250 m off: no roof in view, the mission says so, and the pictures of
    // a trajectory that ends far from the map are drawn clipped.
    assert!(deliver_bounded((250.0, 0.0), 25.0, 90.0, 1.0));
}
