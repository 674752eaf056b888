//! A whole delivery over MAVLink: `sim-vehicle`'s endpoint on one thread, the
//! mission and its in-process cameras on this one, UDP on 127.0.0.1 between
//! them (ephemeral ports). The lockstep flight follows the in-process one,
//! and an endpoint that dies mid-flight ends the episode with a named
//! failure and the package still on board.

#![allow(clippy::unwrap_used, clippy::expect_used)] // a failed unwrap is a failed test

use doorstep::episode::{EpisodeSpec, SegmenterKind, episode_drone, run_episode, run_episode_on};
use doorstep::vehicle_link::{SimPlant, VehicleChoice};
use doorstep_autonomy::MissionConfig;
use doorstep_core::{DeliveryTarget, Vec2};
use doorstep_mavlink::{Pacing, ServerConfig, SimVehicleServer};
use doorstep_sim::flight::FlightConfig;
use doorstep_sim::generate::{DEFAULT_SEED, GeneratorParams, generate};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

fn spec() -> EpisodeSpec {
    EpisodeSpec {
        scene: Arc::new(generate(DEFAULT_SEED, &GeneratorParams::default())),
        scene_label: "default".into(),
        seed: 3,
        target: DeliveryTarget::BackYard,
        start_offset_m: Vec2::new(1.0, -2.0),
        start_height_m: 25.0,
        start_yaw_rad: 90f32.to_radians(),
        flight: FlightConfig::default(),
        mission: MissionConfig::default(),
        method: doorstep::episode::Method::Doorstep,
        segmenter: SegmenterKind::Oracle,
        segmenter_model: None,
        door_detector: None,
        depth: Default::default(),
        obstacle_after_photo: false,
    }
}

/// `sim-vehicle` for `spec` on its own thread, until its drone's clock
/// reaches `until_s`; then the endpoint is dropped, as if its process died.
fn sim_vehicle(spec: &EpisodeSpec, until_s: f64) -> (VehicleChoice, JoinHandle<()>) {
    let drone = episode_drone(
        &spec.scene,
        &spec.flight,
        spec.seed,
        spec.start_offset_m,
        spec.start_height_m,
        spec.start_yaw_rad,
    )
    .unwrap();
    let mut server =
        SimVehicleServer::bind("udp:127.0.0.1:0", SimPlant(drone), ServerConfig::default())
            .unwrap();
    let choice = VehicleChoice::Mavlink {
        address: format!("udp:{}", server.local_addr()),
        pacing: Pacing::Lockstep,
    };
    let handle = std::thread::spawn(move || {
        while server.plant().0.time_s() < until_s {
            server.poll(Duration::from_millis(20)).unwrap();
        }
    });
    (choice, handle)
}

#[test]
fn a_lockstep_flight_follows_the_in_process_one_until_the_link_dies() {
    let spec = spec();
    let local = run_episode(&spec).unwrap();
    assert!(local.result.success, "{:#?}", local.result);

    let kill_at_s = 12.0;
    let (vehicle, server) = sim_vehicle(&spec, kill_at_s);
    let remote = run_episode_on(&spec, &vehicle).unwrap();
    server.join().unwrap();
    let r = &remote.result;

    // A named outcome, the package on board.
    assert!(!r.success);
    assert!(r.release_point.is_none(), "{r:#?}");
    assert!(!r.collision);
    let failure = r.failure.as_deref().unwrap_or_default();
    assert!(failure.contains("link is lost"), "{failure}");
    assert!(failure.contains("package is held"), "{failure}");

    // Until then, the same flight: the true trajectories agree step by step
    // (what the link rounds is far below a centimetre).
    let steps = remote.trajectory.len();
    assert!(
        steps as f64 >= kill_at_s / f64::from(spec.flight.dt_s),
        "{steps} steps"
    );
    for (a, b) in local.trajectory.iter().zip(&remote.trajectory) {
        assert!(
            (a.time_s - b.time_s).abs() < 1e-9,
            "{} vs {}",
            a.time_s,
            b.time_s
        );
        assert!(
            a.p_true.distance(b.p_true) < 0.01,
            "at t = {:.2} s: in process {:?}, over MAVLink {:?}",
            a.time_s,
            a.p_true,
            b.p_true
        );
    }
    assert_eq!(r.start, local.result.start);
}
