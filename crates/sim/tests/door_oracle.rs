//! The oracle door detector sees the doors a good detector would: whole and
//! unhidden, labelled door or garage door.
#![allow(clippy::unwrap_used, clippy::expect_used)] // a failed unwrap is a failed test

use doorstep_core::{Pose, Sensors, Vec3};
use doorstep_sim::flight::{FlightConfig, SimDrone};
use doorstep_sim::generate::{GeneratorParams, generate};
use doorstep_sim::oracle::doors::{DoorClass, DoorOracle, DoorOracleConfig};
use doorstep_sim::render::Renderer;
use doorstep_sim::world::{DoorInfo, DoorKind, DoorPlacement, Scene};
use std::sync::Arc;

/// A drone hovering `distance` m out along a door's normal at 2 m, facing
/// the door (or turned by `turn` rad), and its oracle.
fn facing(scene: &Scene, door: &DoorInfo, distance: f32, turn: f32) -> (SimDrone, DoorOracle) {
    let renderer = Arc::new(Renderer::new(&scene.build_geometry()));
    let p = door.center + door.outward_normal * distance;
    let yaw = (-door.outward_normal.y).atan2(-door.outward_normal.x) + turn;
    let drone = SimDrone::new(
        renderer,
        FlightConfig::noiseless(),
        Pose::new(Vec3::new(p.x, p.y, 2.0), yaw),
        1,
    );
    let oracle = DoorOracle::new(
        drone.ground_truth(),
        Arc::new(scene.clone()),
        DoorOracleConfig::default(),
    );
    (drone, oracle)
}

/// Houses whose front door is in plain sight, among the first seeds.
fn plain_sight_houses() -> Vec<(Scene, DoorInfo)> {
    (1..60u64)
        .map(|seed| generate(seed, &GeneratorParams::default()))
        .filter_map(|scene| {
            let door = scene.front_door(scene.recipient())?;
            (door.placement == Some(DoorPlacement::PlainSight)).then_some((scene, door))
        })
        .take(3)
        .collect()
}

#[test]
fn a_front_door_in_plain_sight_is_boxed_where_it_is_and_called_a_door() {
    let houses = plain_sight_houses();
    assert_eq!(houses.len(), 3, "three plain-sight houses in seeds 1..60");
    for (scene, door) in &houses {
        let (mut drone, oracle) = facing(scene, door, 4.0, 0.0);
        let frame = drone.capture_front_stereo().unwrap();
        let boxes = oracle.detect(frame.id).unwrap();
        let front: Vec<_> = boxes
            .iter()
            .filter(|b| b.truth.kind == DoorKind::Front && b.truth.lot == scene.recipient())
            .collect();
        assert_eq!(front.len(), 1, "{boxes:#?}");
        let b = front[0];
        assert_eq!(b.class, DoorClass::Door);
        assert!(b.visible_share > 0.9, "{b:?}");
        // The door's centre projects inside the box, near its middle.
        let t_cam_world = frame
            .pose_est
            .to_transform()
            .compose(&frame.t_body_left)
            .inverse();
        let (u, v) = frame
            .intrinsics
            .project(t_cam_world.transform_point(door.center))
            .unwrap();
        let (cu, cv) = (
            0.5 * (b.u_min + b.u_max) as f32,
            0.5 * (b.v_min + b.v_max) as f32,
        );
        assert!(
            (u - cu).abs() < 3.0 && (v - cv).abs() < 3.0,
            "centre ({u}, {v}) against the box's ({cu}, {cv})"
        );
        // Turned away, the door is not seen.
        let (mut drone, oracle) = facing(scene, door, 4.0, std::f32::consts::PI);
        let frame = drone.capture_front_stereo().unwrap();
        let behind = oracle.detect(frame.id).unwrap();
        assert!(
            behind
                .iter()
                .all(|b| !(b.truth.kind == DoorKind::Front && b.truth.lot == scene.recipient())),
            "{behind:#?}"
        );
    }
}

#[test]
fn a_door_cut_by_the_image_edge_is_not_reported() {
    let (scene, door) = plain_sight_houses().remove(0);
    // Turned so that the door sits at the image's edge (the camera's
    // horizontal half field of view is 45 deg).
    let (mut drone, oracle) = facing(&scene, &door, 4.0, 45f32.to_radians());
    let frame = drone.capture_front_stereo().unwrap();
    let boxes = oracle.detect(frame.id).unwrap();
    assert!(
        boxes
            .iter()
            .all(|b| !(b.truth.kind == DoorKind::Front && b.truth.lot == scene.recipient())),
        "{boxes:#?}"
    );
}

#[test]
fn a_garage_door_is_called_a_garage_door() {
    let scene = (1..80u64)
        .map(|seed| generate(seed, &GeneratorParams::default()))
        .find(|s| {
            s.doors(s.recipient())
                .iter()
                .any(|d| d.kind == DoorKind::Garage)
        })
        .expect("a house with a garage in seeds 1..80");
    let garage = scene
        .doors(scene.recipient())
        .into_iter()
        .find(|d| d.kind == DoorKind::Garage)
        .unwrap();
    let (mut drone, oracle) = facing(&scene, &garage, 7.0, 0.0);
    let frame = drone.capture_front_stereo().unwrap();
    let boxes = oracle.detect(frame.id).unwrap();
    let b = boxes
        .iter()
        .find(|b| b.truth.kind == DoorKind::Garage)
        .unwrap_or_else(|| panic!("{boxes:#?}"));
    assert_eq!(b.class, DoorClass::GarageDoor);
}

#[test]
fn an_unknown_capture_is_refused() {
    let (scene, door) = plain_sight_houses().remove(0);
    let (_drone, oracle) = facing(&scene, &door, 4.0, 0.0);
    assert!(oracle.detect(12345).is_err());
}
