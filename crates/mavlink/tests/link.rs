//! doorstep's two MAVLink ends against each other over UDP on 127.0.0.1
//! (ephemeral ports): the handshake, setpoints, commands, the lockstep, a
//! lost link and the offboard-loss failsafe.

#![allow(clippy::unwrap_used, clippy::expect_used)] // a failed unwrap is a failed test

mod common;

use common::{DT_S, ESTIMATE_OFFSET, PointMass, ServerThread};
use doorstep_core::{Command, SensorError, Sensors, Vec3, Vehicle, VehicleError};
use doorstep_mavlink::common::{
    COMMAND_LONG_DATA, HEARTBEAT_DATA, MavAutopilot, MavCmd, MavMessage, MavModeFlag, MavResult,
    MavState, MavType,
};
use doorstep_mavlink::link::{Link, parse_udp_address};
use doorstep_mavlink::{
    CompanionConfig, FailsafeAction, FlightMode, MavlinkError, MavlinkVehicle, ServerConfig,
};
use std::time::{Duration, Instant};

fn companion() -> CompanionConfig {
    CompanionConfig {
        heartbeat_timeout: Duration::from_secs(5),
        ..CompanionConfig::default()
    }
}

#[test]
fn flies_a_position_then_lands_and_releases() {
    let server = ServerThread::start(
        PointMass::at(Vec3::new(0.0, 0.0, 10.0)),
        ServerConfig::default(),
    );
    let mut v = MavlinkVehicle::connect(&server.address, companion()).unwrap();
    assert_eq!(v.target_system(), 1);
    v.take_control().unwrap();
    assert_eq!(v.time_s(), 0.0, "the episode clock starts at the handover");
    // The world did not move during the pre-roll: still at the start.
    let start = v.odometry().pose.position;
    assert_eq!(start, Vec3::new(0.0, 0.0, 10.0) + ESTIMATE_OFFSET);
    assert_eq!(
        v.simulation_truth().unwrap().pose.position,
        Vec3::new(0.0, 0.0, 10.0)
    );

    let target = Vec3::new(2.0, 1.0, 10.0);
    v.send(&Command::Position {
        p_world: target,
        yaw: 0.7,
    })
    .unwrap();
    for _ in 0..200 {
        v.step().unwrap();
    }
    assert!((v.time_s() - 200.0 * f64::from(DT_S)).abs() < 1e-9);
    let odo = v.odometry();
    assert!(
        (odo.pose.position - target).length() < 0.01,
        "estimate {:?}",
        odo.pose.position
    );
    assert!((odo.pose.yaw - 0.7).abs() < 1e-5, "yaw {}", odo.pose.yaw);
    let truth = v.simulation_truth().unwrap();
    assert!((truth.pose.position - (target - ESTIMATE_OFFSET)).length() < 0.01);
    let range = v.range_down().unwrap();
    assert!(
        (range.distance_m - 10.0).abs() <= 0.005 + 1e-4,
        "range {}",
        range.distance_m
    );

    v.send(&Command::Land).unwrap();
    for _ in 0..250 {
        v.step().unwrap();
    }
    assert_eq!(
        v.landed_state(),
        Some(doorstep_mavlink::common::MavLandedState::MAV_LANDED_STATE_ON_GROUND)
    );
    v.send(&Command::Release).unwrap();
    let again = v.send(&Command::Release).unwrap_err();
    assert!(
        matches!(&again, VehicleError::Rejected(m) if m.contains("MAV_CMD_DO_GRIPPER") && m.contains("DENIED")),
        "{again}"
    );
    // Back to a setpoint after the landing: offboard is asked for again.
    v.send(&Command::Hover).unwrap();
    v.step().unwrap();
    let server = server.stop();
    assert_eq!(server.mode(), FlightMode::Offboard);
    let plant = server.into_plant();
    assert!(plant.released);
    assert!(plant.commands.contains(&Command::Land));
}

#[test]
fn lockstep_runs_replay_exactly() {
    let run = || {
        let server = ServerThread::start(
            PointMass::at(Vec3::new(0.0, 0.0, 20.0)),
            ServerConfig::default(),
        );
        let mut v = MavlinkVehicle::connect(&server.address, companion()).unwrap();
        v.take_control().unwrap();
        let mut out = Vec::new();
        for i in 0..60 {
            let cmd = if i < 30 {
                Command::Velocity {
                    v_world: Vec3::new(0.3, -0.2, 0.1),
                    yaw_rate: 0.2,
                }
            } else {
                Command::Position {
                    p_world: Vec3::new(-1.0, 3.0, 18.0),
                    yaw: -2.0,
                }
            };
            v.send(&cmd).unwrap();
            v.step().unwrap();
            out.push((v.time_s(), v.odometry()));
        }
        out
    };
    let (a, b) = (run(), run());
    assert_eq!(a, b);
    assert!(
        a.last()
            .unwrap()
            .1
            .pose
            .position
            .distance(Vec3::new(0.5, 0.0, 20.0))
            > 0.5,
        "it moved"
    );
}

#[test]
fn no_autopilot_is_a_clear_error() {
    // A bound socket that never answers.
    let silent = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let address = format!("udp:{}", silent.local_addr().unwrap());
    let config = CompanionConfig {
        heartbeat_timeout: Duration::from_millis(300),
        ..CompanionConfig::default()
    };
    let err = MavlinkVehicle::connect(&address, config).err().unwrap();
    assert!(matches!(err, MavlinkError::NoHeartbeat { .. }), "{err}");
    assert!(err.to_string().contains("sim-vehicle"), "{err}");
    assert!(parse_udp_address("udp:").is_err());
}

#[test]
fn a_cut_link_is_a_named_fault_and_the_package_stays() {
    let server = ServerThread::start(
        PointMass::at(Vec3::new(0.0, 0.0, 10.0)),
        ServerConfig::default(),
    );
    let mut v = MavlinkVehicle::connect(&server.address, companion()).unwrap();
    v.take_control().unwrap();
    v.send(&Command::Hover).unwrap();
    v.step().unwrap();
    let plant = server.stop().into_plant();
    let started = Instant::now();
    let err = v.step().unwrap_err();
    assert!(
        started.elapsed() >= Duration::from_millis(900),
        "waits the link timeout"
    );
    assert!(matches!(err, MavlinkError::LinkLost(_)), "{err}");
    assert!(err.to_string().contains("package is held"), "{err}");
    let send = v.send(&Command::Release).unwrap_err();
    assert!(matches!(send, VehicleError::Link(_)), "{send}");
    let range = v.range_down().unwrap_err();
    assert!(
        matches!(&range, SensorError::Failed { reason, .. } if reason.contains("link lost")),
        "{range}"
    );
    assert!(!plant.released, "the package was never released");
}

#[test]
fn offboard_loss_falls_back_to_the_failsafe() {
    let config = ServerConfig {
        lockstep_silence: Duration::from_millis(300),
        offboard_loss_s: 0.5,
        failsafe: FailsafeAction::Land,
        ..ServerConfig::default()
    };
    let server = ServerThread::start(PointMass::at(Vec3::new(0.0, 0.0, 10.0)), config);
    let mut v = MavlinkVehicle::connect(&server.address, companion()).unwrap();
    v.take_control().unwrap();
    v.send(&Command::Hover).unwrap();
    v.step().unwrap();
    // The companion goes silent; lockstep gives up after 0.3 s of wall time,
    // then 0.5 s of autopilot time without setpoints is offboard loss.
    std::thread::sleep(Duration::from_millis(1500));
    let server = server.stop();
    assert_eq!(server.mode(), FlightMode::Land);
    assert!(server.free_running());
    assert!(
        server.log().iter().any(|l| l.contains("offboard lost")),
        "{:?}",
        server.log()
    );
    assert!(server.plant().commands.contains(&Command::Land));
}

/// A hand-made ground station: raw messages, to see the endpoint's answers.
struct Gcs {
    link: Link,
}

impl Gcs {
    fn new(address: &str) -> Self {
        let mut link = Link::connect(parse_udp_address(address).unwrap(), 255, 190).unwrap();
        link.send(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_GCS,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        }))
        .unwrap();
        Self { link }
    }

    fn command(&mut self, command: MavCmd, params: [f32; 3]) -> MavResult {
        self.link
            .send(&MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                param1: params[0],
                param2: params[1],
                param3: params[2],
                command,
                target_system: 1,
                target_component: 1,
                ..COMMAND_LONG_DATA::default()
            }))
            .unwrap();
        let deadline = Instant::now() + Duration::from_secs(2);
        while let Some(r) = self.link.recv_until(deadline).unwrap() {
            if let MavMessage::COMMAND_ACK(a) = r.msg
                && a.command == command
            {
                return a.result;
            }
        }
        panic!("no ack for {command:?}");
    }
}

#[test]
fn offboard_needs_a_setpoint_stream_and_disarm_needs_the_ground() {
    let server = ServerThread::start(
        PointMass::at(Vec3::new(0.0, 0.0, 10.0)),
        ServerConfig::default(),
    );
    let mut gcs = Gcs::new(&server.address);
    let offboard = [1.0, 6.0, 0.0];
    assert_eq!(
        gcs.command(MavCmd::MAV_CMD_DO_SET_MODE, offboard),
        MavResult::MAV_RESULT_TEMPORARILY_REJECTED
    );
    assert_eq!(
        gcs.command(MavCmd::MAV_CMD_DO_SET_MODE, [0.0, 6.0, 0.0]),
        MavResult::MAV_RESULT_UNSUPPORTED,
        "a mode without MAV_MODE_FLAG_CUSTOM_MODE_ENABLED"
    );
    assert_eq!(
        gcs.command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, [0.0, 0.0, 0.0]),
        MavResult::MAV_RESULT_DENIED,
        "no disarm in the air"
    );
    assert_eq!(
        gcs.command(MavCmd::MAV_CMD_DO_GRIPPER, [0.0, 1.0, 0.0]),
        MavResult::MAV_RESULT_UNSUPPORTED,
        "grab is not release"
    );
    let server = server.stop();
    assert_eq!(server.mode(), FlightMode::Hold);
    assert!(server.armed());
}

#[test]
fn takeoff_climbs_then_holds() {
    let server = ServerThread::start(
        PointMass::at(Vec3::new(0.0, 0.0, 5.0)),
        ServerConfig::default(),
    );
    let mut v = MavlinkVehicle::connect(&server.address, companion()).unwrap();
    v.take_control().unwrap();
    v.takeoff(8.0).unwrap();
    for _ in 0..120 {
        v.step().unwrap();
    }
    let z = v.odometry().pose.position.z;
    assert!((z - 8.0).abs() < 0.15, "climbed to {z}");
    let server = server.stop();
    assert_eq!(server.mode(), FlightMode::Hold);
}

#[test]
fn real_time_pacing_steps_with_the_wall_clock() {
    let config = ServerConfig {
        pacing: doorstep_mavlink::Pacing::RealTime,
        ..ServerConfig::default()
    };
    let server = ServerThread::start(PointMass::at(Vec3::new(0.0, 0.0, 10.0)), config);
    let companion = CompanionConfig {
        pacing: doorstep_mavlink::Pacing::RealTime,
        preroll_setpoints: 10,
        ..companion()
    };
    let mut v = MavlinkVehicle::connect(&server.address, companion).unwrap();
    v.take_control().unwrap();
    let started = Instant::now();
    v.send(&Command::Velocity {
        v_world: Vec3::new(0.0, 1.0, 0.0),
        yaw_rate: 0.0,
    })
    .unwrap();
    while started.elapsed() < Duration::from_millis(1500) {
        v.step().unwrap();
    }
    // The episode clock follows the autopilot's, which follows the wall clock.
    let wall = started.elapsed().as_secs_f64();
    assert!(
        (v.time_s() - wall).abs() < 0.3,
        "clock {} after {wall} s",
        v.time_s()
    );
    let north = f64::from(v.odometry().pose.position.y);
    assert!(
        (north - v.time_s()).abs() < 0.3,
        "flew {north} m north in {} s",
        v.time_s()
    );
    let server = server.stop();
    assert!(
        server.boot_time_s() >= wall,
        "the autopilot stepped the whole time"
    );
}
