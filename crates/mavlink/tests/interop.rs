//! doorstep's MAVLink against peers nobody here wrote: pymavlink as a ground
//! station talking to the autopilot-side endpoint, and pymavlink and MAVSDK
//! (the `mavsdk` wheel's C++ library configured as an autopilot) as the
//! autopilot the companion flies, decoding its setpoints field by field.
//!
//! The peers are Python scripts under `tests/peers/` (versions pinned in
//! `tests/peers/requirements.txt`), run with `$DOORSTEP_PYTHON` (default
//! `python3`). Without the packages the tests print a note and pass, unless
//! `DOORSTEP_INTEROP=1` (set by `.ci/run`), where a missing peer fails them.

#![allow(clippy::unwrap_used, clippy::expect_used)] // a failed unwrap is a failed test

mod common;

use common::{PointMass, ServerThread};
use doorstep_core::{Command, Vec3, Vehicle};
use doorstep_mavlink::frames::yaw_enu_to_ned;
use doorstep_mavlink::px4::{TYPE_MASK_POSITION_YAW, TYPE_MASK_VELOCITY_YAW_RATE};
use doorstep_mavlink::{CompanionConfig, MavlinkVehicle, Pacing, ServerConfig};
use serde_json::Value;
use std::path::PathBuf;
use std::process::{Child, Command as Process, Stdio};
use std::time::Duration;

fn peer(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/peers")
        .join(name)
}

/// The Python to run the peers with, when it has `module`; `None` (with a
/// note) when it does not and interop is not required.
fn python_with(module: &str) -> Option<String> {
    let python = std::env::var("DOORSTEP_PYTHON").unwrap_or_else(|_| "python3".into());
    let ok = Process::new(&python)
        .args(["-c", &format!("import {module}")])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if ok {
        return Some(python);
    }
    let required = std::env::var("DOORSTEP_INTEROP").is_ok_and(|v| v == "1");
    assert!(
        !required,
        "DOORSTEP_INTEROP=1 but `{python}` cannot import {module}: install \
         crates/mavlink/tests/peers/requirements.txt into it (.ci/run does)"
    );
    eprintln!(
        "SKIPPED: `{python}` cannot import {module} (pip install -r \
         crates/mavlink/tests/peers/requirements.txt, or set DOORSTEP_PYTHON)"
    );
    None
}

fn spawn(python: &str, script: &str, args: &[String]) -> Child {
    Process::new(python)
        .arg(peer(script))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the peer starts")
}

/// Every JSON line the peer printed, after it exits (or is killed).
fn lines_of(child: Child, kill: bool) -> (Vec<Value>, String, bool) {
    let mut child = child;
    if kill {
        // The peers flush each line; killing one loses nothing it said.
        let _ = child.kill();
    }
    let out = child.wait_with_output().expect("the peer's output");
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    let lines = stdout
        .lines()
        .filter_map(|l| serde_json::from_str::<Value>(l).ok())
        .collect();
    (
        lines,
        format!("stdout:\n{stdout}\nstderr:\n{stderr}"),
        out.status.success(),
    )
}

fn event<'a>(lines: &'a [Value], name: &str) -> &'a Value {
    lines
        .iter()
        .find(|l| l["event"] == name)
        .unwrap_or_else(|| panic!("the peer reported no `{name}`: {lines:?}"))
}

fn free_port() -> u16 {
    let s = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    s.local_addr().unwrap().port()
}

fn f32_of(v: &Value) -> f32 {
    v.as_f64().unwrap_or_else(|| panic!("{v} is not a number")) as f32
}

// MAV_RESULT values, as the peers print them.
const ACCEPTED: i64 = 0;
const TEMPORARILY_REJECTED: i64 = 1;
const DENIED: i64 = 2;
const MAVLINK2_STX: i64 = 0xFD;

#[test]
fn pymavlink_ground_station_against_the_endpoint() {
    let Some(python) = python_with("pymavlink") else {
        return;
    };
    let server = ServerThread::start(
        PointMass::at(Vec3::new(0.0, 0.0, 30.0)),
        ServerConfig::default(),
    );
    let port = server.address.rsplit(':').next().unwrap().to_string();
    let child = spawn(&python, "gcs_pymavlink.py", &[port]);
    let (lines, output, ok) = lines_of(child, false);
    server.stop();
    assert!(ok, "the ground station failed:\n{output}");

    let hb = event(&lines, "heartbeat");
    assert_eq!(hb["type"], 2, "MAV_TYPE_QUADROTOR: {hb}");
    assert_eq!(hb["autopilot"], 12, "MAV_AUTOPILOT_PX4: {hb}");
    assert_eq!(hb["stx"], MAVLINK2_STX, "MAVLink 2 framing: {hb}");
    assert_eq!(hb["compid"], 1);
    let hold = (4 << 16) | (3 << 24);
    assert_eq!(hb["custom_mode"], hold, "PX4 AUTO.LOITER: {hb}");
    assert_eq!(
        hb["base_mode"].as_i64().unwrap() & 0x81,
        0x81,
        "custom mode + armed: {hb}"
    );

    assert_eq!(
        event(&lines, "offboard_before_setpoints")["result"],
        TEMPORARILY_REJECTED
    );
    assert!(
        event(&lines, "local_position_frames")["count"]
            .as_i64()
            .unwrap()
            >= 15
    );
    assert_eq!(
        event(&lines, "offboard_after_setpoints")["result"],
        ACCEPTED
    );
    assert_eq!(event(&lines, "arm")["result"], ACCEPTED);
    assert_eq!(event(&lines, "disarm_in_air")["result"], DENIED);
    let after = event(&lines, "heartbeat_after");
    assert_eq!(after["custom_mode"], 6 << 16, "PX4 OFFBOARD: {after}");
    assert_eq!(
        after["base_mode"].as_i64().unwrap() & 0x80,
        0x80,
        "armed: {after}"
    );
    assert_eq!(after["system_status"], 4, "MAV_STATE_ACTIVE: {after}");
}

/// The commands the companion flies against a foreign autopilot, and the
/// setpoint fields each must arrive as.
const POSITION: Vec3 = Vec3::new(1.0, 2.0, 30.0);
const POSITION_YAW: f32 = 0.3;
const VELOCITY: Vec3 = Vec3::new(0.5, -0.25, 0.125);
const YAW_RATE: f32 = 0.2;

fn fly_the_three_commands(v: &mut MavlinkVehicle) {
    for cmd in [
        Command::Position {
            p_world: POSITION,
            yaw: POSITION_YAW,
        },
        Command::Velocity {
            v_world: VELOCITY,
            yaw_rate: YAW_RATE,
        },
        Command::Hover,
    ] {
        v.send(&cmd).unwrap();
        for _ in 0..3 {
            v.step().unwrap();
        }
    }
}

/// Checks the decoded setpoints, given a way to read a field of one.
fn check_setpoints(setpoints: &[&Value], field: impl Fn(&Value, &str) -> Value) {
    let num = |sp: &Value, name: &str| f32_of(&field(sp, name));
    let mask = |sp: &Value| field(sp, "type_mask").as_i64().unwrap();
    let position = setpoints
        .iter()
        .find(|sp| mask(sp) == i64::from(TYPE_MASK_POSITION_YAW) && num(sp, "x") != 0.0)
        .unwrap_or_else(|| panic!("no position setpoint among {setpoints:?}"));
    // ENU (1, 2, 30) is NED (2, 1, -30); ENU yaw 0.3 is NED pi/2 - 0.3.
    assert_eq!(num(position, "x"), 2.0);
    assert_eq!(num(position, "y"), 1.0);
    assert_eq!(num(position, "z"), -30.0);
    assert_eq!(num(position, "yaw"), yaw_enu_to_ned(POSITION_YAW));
    assert_eq!(
        field(position, "coordinate_frame"),
        1,
        "MAV_FRAME_LOCAL_NED"
    );
    assert_eq!(field(position, "target_system"), 1);
    assert_eq!(field(position, "target_component"), 1);
    for ignored in ["vx", "vy", "vz", "afx", "afy", "afz", "yaw_rate"] {
        assert_eq!(num(position, ignored), 0.0, "{ignored}");
    }

    let velocity = setpoints
        .iter()
        .find(|sp| mask(sp) == i64::from(TYPE_MASK_VELOCITY_YAW_RATE) && num(sp, "vx") != 0.0)
        .unwrap_or_else(|| panic!("no velocity setpoint among {setpoints:?}"));
    // ENU (0.5, -0.25, 0.125) m/s is NED (-0.25, 0.5, -0.125); the yaw rate
    // about up is minus the one about down.
    assert_eq!(num(velocity, "vx"), -0.25);
    assert_eq!(num(velocity, "vy"), 0.5);
    assert_eq!(num(velocity, "vz"), -0.125);
    assert_eq!(num(velocity, "yaw_rate"), -YAW_RATE);
    assert_eq!(field(velocity, "coordinate_frame"), 1);
    for ignored in ["x", "y", "z", "yaw"] {
        assert_eq!(num(velocity, ignored), 0.0, "{ignored}");
    }

    let last = setpoints.last().unwrap();
    assert_eq!(
        mask(last),
        i64::from(TYPE_MASK_VELOCITY_YAW_RATE),
        "hover: {last}"
    );
    for zero in ["vx", "vy", "vz", "yaw_rate"] {
        assert_eq!(num(last, zero), 0.0, "hover's {zero}");
    }
}

#[test]
fn pymavlink_autopilot_decodes_doorstep_setpoints() {
    let Some(python) = python_with("pymavlink") else {
        return;
    };
    let port = free_port();
    let child = spawn(
        &python,
        "autopilot_pymavlink.py",
        &[port.to_string(), "30".into()],
    );
    let config = CompanionConfig {
        heartbeat_timeout: Duration::from_secs(15),
        preroll_setpoints: 5,
        ..CompanionConfig::default()
    };
    let flown =
        MavlinkVehicle::connect(&format!("udp:127.0.0.1:{port}"), config).and_then(|mut v| {
            v.take_control()?;
            fly_the_three_commands(&mut v);
            Ok(v)
        });
    let (lines, output, _) = lines_of(child, true);
    let v = flown.unwrap_or_else(|e| panic!("flying the pymavlink autopilot: {e}\n{output}"));
    assert!(v.armed(), "the peer's heartbeat says armed");

    let commands: Vec<&Value> = lines.iter().filter(|l| l["event"] == "command").collect();
    let set_mode = commands
        .iter()
        .find(|c| c["command"] == 176)
        .unwrap_or_else(|| panic!("no MAV_CMD_DO_SET_MODE: {output}"));
    assert_eq!(
        f32_of(&set_mode["param1"]),
        1.0,
        "MAV_MODE_FLAG_CUSTOM_MODE_ENABLED"
    );
    assert_eq!(f32_of(&set_mode["param2"]), 6.0, "PX4 main mode OFFBOARD");
    assert_eq!(set_mode["stx"], MAVLINK2_STX);
    assert_eq!(
        set_mode["src_component"], 191,
        "MAV_COMP_ID_ONBOARD_COMPUTER"
    );
    let arm = commands
        .iter()
        .find(|c| c["command"] == 400)
        .unwrap_or_else(|| panic!("no MAV_CMD_COMPONENT_ARM_DISARM: {output}"));
    assert_eq!(f32_of(&arm["param1"]), 1.0, "arm");

    let setpoints: Vec<&Value> = lines
        .iter()
        .filter(|l| l["event"] == "setpoint" && l["handed_over"] == true)
        .collect();
    assert!(setpoints.iter().all(|s| s["stx"] == MAVLINK2_STX));
    check_setpoints(&setpoints, |sp, name| sp[name].clone());
}

#[test]
fn mavsdk_autopilot_arms_and_decodes_doorstep_setpoints() {
    let Some(python) = python_with("mavsdk") else {
        return;
    };
    let port = free_port();
    let child = spawn(
        &python,
        "autopilot_mavsdk.py",
        &[port.to_string(), "30".into()],
    );
    // MAVSDK answers in real time; it has no lockstep.
    let config = CompanionConfig {
        pacing: Pacing::RealTime,
        heartbeat_timeout: Duration::from_secs(15),
        link_timeout: Duration::from_secs(3),
        ..CompanionConfig::default()
    };
    let flown =
        MavlinkVehicle::connect(&format!("udp:127.0.0.1:{port}"), config).and_then(|mut v| {
            v.take_control()?;
            fly_the_three_commands(&mut v);
            Ok(v)
        });
    std::thread::sleep(Duration::from_millis(300));
    let (lines, output, _) = lines_of(child, true);
    flown.unwrap_or_else(|e| panic!("flying the MAVSDK autopilot: {e}\n{output}"));

    assert_eq!(
        event(&lines, "flight_mode")["mode"],
        "7",
        "MAVSDK's FlightMode.OFFBOARD"
    );
    assert_eq!(event(&lines, "arm_disarm")["arm"], true);
    let setpoints: Vec<&Value> = lines.iter().filter(|l| l["event"] == "setpoint").collect();
    assert!(
        setpoints.iter().all(|s| s["component_id"] == 191),
        "from the companion's component"
    );
    check_setpoints(&setpoints, |sp, name| sp["fields"][name].clone());
}
