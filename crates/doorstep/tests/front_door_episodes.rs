//! The front-door stage flown end to end (paper Sec. V): descend in front of
//! the house, find the door with the front stereo camera, land 1 m in front
//! of it. Development houses only (paper-20 is the test set).

#![allow(clippy::unwrap_used)] // test helpers: a failed unwrap is a failed test

use doorstep::episode::{DepthKind, DoorDetectorKind, EpisodeSpec, SegmenterKind, run_episode};
use doorstep_autonomy::{MissionConfig, MissionOutcome, Phase};
use doorstep_core::{DeliveryTarget, Vec2};
use doorstep_sim::flight::FlightConfig;
use doorstep_sim::generate::{GeneratorParams, generate};
use std::sync::Arc;

fn front_door(seed: u64, detector: Option<DoorDetectorKind>, depth: DepthKind) -> EpisodeSpec {
    EpisodeSpec {
        scene: Arc::new(generate(seed, &GeneratorParams::default())),
        scene_label: format!("seed-{seed}"),
        seed,
        target: DeliveryTarget::FrontDoor,
        start_offset_m: Vec2::ZERO,
        start_height_m: 25.0,
        start_yaw_rad: std::f32::consts::FRAC_PI_2,
        flight: FlightConfig::noiseless(),
        mission: MissionConfig::default(),
        method: doorstep::episode::Method::Doorstep,
        segmenter: SegmenterKind::Unet,
        segmenter_model: None,
        door_detector: detector,
        depth,
        obstacle_after_photo: false,
    }
}

#[test]
fn the_door_is_found_and_the_package_lands_a_metre_in_front_of_it() {
    // The oracle's depth isolates the stage's geometry from stereo's noise.
    let spec = front_door(101, Some(DoorDetectorKind::Oracle), DepthKind::Oracle);
    let r = run_episode(&spec).unwrap().result;
    assert!(r.success, "{r:#?}");
    assert!(!r.collision);
    let err = r.drop_error_m.unwrap();
    assert!(err < 0.5, "drop error {err} m");
    assert!(r.oracle_used, "the oracle detector is reported");
    assert_eq!(r.door_perception.as_deref(), Some("oracle+oracle-depth"));
    let phases: Vec<Phase> = r.phase_times_s.iter().map(|(p, _)| *p).collect();
    assert!(phases.contains(&Phase::DoorSearch), "{phases:?}");
    assert!(phases.contains(&Phase::DoorApproach), "{phases:?}");
}

#[test]
fn the_learned_detector_finds_the_door_with_no_oracle_anywhere() {
    // The shipped models/door-detector on the left image, stereo depth.
    let spec = front_door(101, Some(DoorDetectorKind::Learned), DepthKind::Stereo);
    let r = run_episode(&spec).unwrap().result;
    assert!(!r.oracle_used, "{r:#?}");
    assert_eq!(r.door_perception.as_deref(), Some("learned+stereo"));
    assert!(r.success, "{r:#?}");
    assert!(!r.collision);
    let err = r.drop_error_m.unwrap();
    assert!(err < 0.5, "drop error {err} m");
}

#[test]
fn without_a_door_detector_the_mission_stops_after_the_descent_and_says_why() {
    let spec = front_door(101, None, DepthKind::Stereo);
    let r = run_episode(&spec).unwrap().result;
    assert!(!r.success);
    assert!(!r.collision);
    match &r.mission_outcome {
        Some(MissionOutcome::Failed { reason }) => {
            assert!(reason.contains("--door-detector"), "{reason}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_shrub_put_down_after_the_aerial_photo_is_flown_around() {
    // The shrub stands halfway between the hover point and the point 2 m
    // in front of the door, where the straight flight to the door passes:
    // only the front camera's voxel map shows it, and the replanning must
    // take the drone round it.
    let mut spec = front_door(101, Some(DoorDetectorKind::Oracle), DepthKind::Oracle);
    spec.obstacle_after_photo = true;
    let ep = run_episode(&spec).unwrap();
    let r = &ep.result;
    let shrub = r.obstacle_after_photo.expect("the shrub was put down");
    assert!(!r.collision, "{r:#?}");
    assert!(r.success, "{r:#?}");
    // The drone passed it: some true position beyond it, toward the door.
    let shrub_xy = Vec2::new(shrub.x, shrub.y);
    let passed = ep.trajectory.iter().any(|s| {
        let p = s.p_true.truncate();
        (p - shrub_xy).length() < 3.0
    });
    assert!(
        passed,
        "the drone never came near the shrub: the test tests nothing"
    );
}

#[test]
fn the_oracle_method_knows_the_door_and_says_so() {
    let spec = EpisodeSpec {
        method: doorstep::episode::Method::Oracle,
        ..front_door(101, None, DepthKind::Oracle)
    };
    let r = run_episode(&spec).unwrap().result;
    assert!(r.success, "{r:#?}");
    assert!(!r.collision);
    assert!(r.drop_error_m.unwrap() < 0.5, "{r:#?}");
    assert_eq!(r.method, "oracle");
    assert!(r.oracle_used);
    assert_eq!(r.door_perception.as_deref(), Some("known+oracle-depth"));
}

#[test]
fn the_frontier_baseline_explores_instead_of_searching_and_touches_nothing() {
    let spec = EpisodeSpec {
        method: doorstep::episode::Method::Frontier,
        ..front_door(101, Some(DoorDetectorKind::Oracle), DepthKind::Oracle)
    };
    let r = run_episode(&spec).unwrap().result;
    assert!(!r.collision, "{r:#?}");
    assert_eq!(r.method, "frontier");
    let phases: Vec<Phase> = r.phase_times_s.iter().map(|(p, _)| *p).collect();
    assert!(phases.contains(&Phase::DoorExplore), "{phases:?}");
    assert!(!phases.contains(&Phase::DoorSearch), "{phases:?}");
    assert!(!phases.contains(&Phase::DoorFollow), "{phases:?}");
}

#[test]
fn frontier_and_the_oracle_refuse_a_yard() {
    let spec = EpisodeSpec {
        method: doorstep::episode::Method::Frontier,
        target: DeliveryTarget::BackYard,
        ..front_door(101, Some(DoorDetectorKind::Oracle), DepthKind::Stereo)
    };
    let e = run_episode(&spec).err().unwrap().to_string();
    assert!(e.contains("--method doorstep"), "{e}");
}
