//! The autopilot's side: [`SimVehicleServer`] answers as PX4 does for the
//! messages doorstep uses, and flies a simulated drone ([`Plant`]).
//!
//! What it does, as PX4 would:
//! * HEARTBEAT at 1 Hz (wall clock): MAV_TYPE_QUADROTOR, MAV_AUTOPILOT_PX4,
//!   `base_mode` with CUSTOM_MODE_ENABLED, SAFETY_ARMED when armed, and
//!   `custom_mode` in PX4's encoding ([`crate::px4`]).
//! * MAV_CMD_DO_SET_MODE: Hold, Land, Takeoff, and Offboard, which is
//!   refused (MAV_RESULT_TEMPORARILY_REJECTED) unless a setpoint arrived
//!   within COM_OF_LOSS_T; anything else is MAV_RESULT_UNSUPPORTED.
//! * MAV_CMD_COMPONENT_ARM_DISARM: arming is accepted (the drone is already
//!   flying when the companion connects: it arrived by GPS above the house,
//!   armed, in Hold); disarming in the air is denied unless forced (21196).
//! * MAV_CMD_NAV_TAKEOFF, MAV_CMD_NAV_LAND, MAV_CMD_DO_GRIPPER (release).
//! * The offboard-loss failsafe: in Offboard, no setpoint for
//!   `offboard_loss_s` of autopilot time (COM_OF_LOSS_T) switches to the
//!   failsafe mode (COM_OBL_RC_ACT: Hold by default, or Land).
//! * Each step publishes, in this order, ATTITUDE, DISTANCE_SENSOR,
//!   EXTENDED_SYS_STATE, SIM_STATE (simulation-only truth, [`crate::truth`])
//!   and LOCAL_POSITION_NED (the drifting estimate), which ends the frame.
//!
//! Time: see the crate documentation's "Time" section ([`crate::Pacing`]).

use crate::frames::yaw_enu_to_ned;
use crate::link::{Link, Received, parse_udp_address};
use crate::px4::{self, FlightMode};
use crate::range::distance_sensor_for;
use crate::truth::{TrueState, sim_state_for};
use crate::vehicle::AUTOPILOT_COMPONENT_ID;
use crate::{MavlinkError, Pacing};
use doorstep_core::{Command, Odometry, Vec3, VehicleError};
use mavlink::dialects::common::{
    ATTITUDE_DATA, COMMAND_ACK_DATA, COMMAND_LONG_DATA, EXTENDED_SYS_STATE_DATA, GripperActions,
    HEARTBEAT_DATA, LOCAL_POSITION_NED_DATA, MavAutopilot, MavCmd, MavLandedState, MavMessage,
    MavModeFlag, MavResult, MavState, MavType, MavVtolState,
};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// PX4's magic param2 that forces a disarm in the air.
const FORCE_DISARM_MAGIC: f32 = 21196.0;
/// The heartbeat period (wall clock).
const HEARTBEAT_PERIOD: Duration = Duration::from_secs(1);
/// How close to the takeoff altitude counts as there (m).
const TAKEOFF_REACHED_M: f32 = 0.1;
/// PX4's MIS_TAKEOFF_ALT default: how high a takeoff without an altitude climbs (m).
const DEFAULT_TAKEOFF_CLIMB_M: f32 = 2.5;

/// Something that flies like `doorstep_sim::flight::SimDrone`: it takes
/// commands, steps `dt_s` at a time, and can say what it senses and where
/// it really is.
pub trait Plant {
    /// The simulation step (s).
    fn dt_s(&self) -> f32;
    /// Advances one step.
    fn step(&mut self);
    /// Puts a command in force.
    fn command(&mut self, cmd: &Command) -> Result<(), VehicleError>;
    /// The vehicle's own (drifting) estimate.
    fn odometry(&self) -> Odometry;
    /// A downward range reading (m), `None` when nothing is in range.
    fn range_m(&mut self) -> Option<f32>;
    /// The range finder's maximum range (m).
    fn range_max_m(&self) -> f32;
    /// The simulator's truth (published on SIM_STATE only).
    fn true_state(&self) -> TrueState;
    /// Whether the vehicle has touched down.
    fn landed(&self) -> bool;
}

/// What the vehicle does when the offboard setpoints stop (PX4's COM_OBL_RC_ACT).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FailsafeAction {
    /// Hold position (COM_OBL_RC_ACT = 5).
    Hold,
    /// Land where it is (COM_OBL_RC_ACT = 4).
    Land,
}

/// How the endpoint behaves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServerConfig {
    /// Lockstep or real time.
    pub pacing: Pacing,
    /// COM_OF_LOSS_T: setpoint silence after which offboard is lost (s of
    /// autopilot time).
    pub offboard_loss_s: f32,
    /// COM_OBL_RC_ACT.
    pub failsafe: FailsafeAction,
    /// Lockstep only: wall-clock silence after which the companion counts as
    /// gone, and the vehicle runs on in real time (so that its failsafe can
    /// act). Generous, because the companion thinks between steps.
    pub lockstep_silence: Duration,
    /// MAVLink system id of the vehicle.
    pub system_id: u8,
}

impl Default for ServerConfig {
    fn default() -> Self {
        Self {
            pacing: Pacing::Lockstep,
            offboard_loss_s: 1.0,
            failsafe: FailsafeAction::Hold,
            lockstep_silence: Duration::from_secs(30),
            system_id: 1,
        }
    }
}

/// A PX4-like autopilot endpoint flying a [`Plant`].
pub struct SimVehicleServer<P: Plant> {
    link: Link,
    plant: P,
    config: ServerConfig,
    mode: FlightMode,
    armed: bool,
    boot_us: u64,
    dt_us: u64,
    /// The world advances (in lockstep: from the first offboard handover).
    started: bool,
    setpoint: Option<(Command, u64)>,
    takeoff_alt_m: f32,
    last_setpoint_wall: Option<Instant>,
    free_running: bool,
    next_tick: Instant,
    last_heartbeat: Option<Instant>,
    last_peer: Option<std::net::SocketAddr>,
    log: Vec<String>,
}

impl<P: Plant> SimVehicleServer<P> {
    /// Listens on `address` (`udp:HOST:PORT`; port 0 picks a free one) with
    /// the drone armed and holding where it is.
    pub fn bind(address: &str, plant: P, config: ServerConfig) -> Result<Self, MavlinkError> {
        let local = parse_udp_address(address)?;
        let dt_s = plant.dt_s();
        if !(dt_s.is_finite() && dt_s > 0.0) {
            return Err(MavlinkError::Lockstep(format!(
                "the simulator's step is {dt_s} s: must be a positive number of seconds"
            )));
        }
        let link = Link::listen(local, config.system_id, AUTOPILOT_COMPONENT_ID)?;
        Ok(Self {
            link,
            plant,
            config,
            mode: FlightMode::Hold,
            armed: true,
            boot_us: 0,
            dt_us: (f64::from(dt_s) * 1e6).round() as u64,
            started: config.pacing == Pacing::RealTime,
            setpoint: None,
            takeoff_alt_m: 0.0,
            last_setpoint_wall: None,
            free_running: false,
            next_tick: Instant::now(),
            last_heartbeat: None,
            last_peer: None,
            log: Vec::new(),
        })
    }

    /// The bound address (what a companion connects to).
    pub fn local_addr(&self) -> std::net::SocketAddr {
        self.link.local_addr()
    }

    /// The flight mode in force.
    pub fn mode(&self) -> FlightMode {
        self.mode
    }

    /// Whether the vehicle is armed.
    pub fn armed(&self) -> bool {
        self.armed
    }

    /// The plant.
    pub fn plant(&self) -> &P {
        &self.plant
    }

    /// Gives the plant back.
    pub fn into_plant(self) -> P {
        self.plant
    }

    /// What happened, one line per event (mode changes, failsafes, refusals).
    pub fn log(&self) -> &[String] {
        &self.log
    }

    /// Autopilot time since boot (s).
    pub fn boot_time_s(&self) -> f64 {
        self.boot_us as f64 / 1e6
    }

    /// Wall time since the last setpoint arrived (`None`: none yet).
    pub fn setpoint_age(&self) -> Option<Duration> {
        self.last_setpoint_wall.map(|t| t.elapsed())
    }

    /// Whether the lockstep was abandoned for real time (the companion fell silent).
    pub fn free_running(&self) -> bool {
        self.free_running
    }

    /// Serves until `stop` is set.
    pub fn run(&mut self, stop: &AtomicBool) -> Result<(), MavlinkError> {
        while !stop.load(Ordering::Relaxed) {
            self.poll(Duration::from_millis(20))?;
        }
        Ok(())
    }

    /// Handles what arrives within `max_wait`, and steps when the pacing says so.
    pub fn poll(&mut self, max_wait: Duration) -> Result<(), MavlinkError> {
        let realtime = self.config.pacing == Pacing::RealTime || self.free_running;
        let mut deadline = Instant::now() + max_wait;
        if realtime {
            deadline = deadline.min(self.next_tick);
        }
        if let Some(r) = self.link.recv_until(deadline)? {
            self.handle(&r)?;
        }
        if self.link.peer() != self.last_peer {
            self.last_peer = self.link.peer();
            self.last_heartbeat = None;
        }
        if self.config.pacing == Pacing::Lockstep
            && self.started
            && !self.free_running
            && self
                .last_setpoint_wall
                .is_some_and(|t| t.elapsed() > self.config.lockstep_silence)
        {
            self.free_running = true;
            self.next_tick = Instant::now();
            self.note(format!(
                "no setpoint for {:.1} s of wall time: the companion is gone; running on in real time",
                self.config.lockstep_silence.as_secs_f64()
            ));
        }
        if (self.config.pacing == Pacing::RealTime || self.free_running)
            && Instant::now() >= self.next_tick
        {
            self.tick()?;
            self.next_tick += Duration::from_micros(self.dt_us);
            if self.next_tick + Duration::from_secs(1) < Instant::now() {
                // Fell far behind (a debugger, a suspended process): do not
                // race to catch up.
                self.next_tick = Instant::now();
            }
        }
        if self
            .last_heartbeat
            .is_none_or(|t| t.elapsed() >= HEARTBEAT_PERIOD)
        {
            self.send_heartbeat()?;
        }
        Ok(())
    }

    fn note(&mut self, line: String) {
        self.log
            .push(format!("t = {:.2} s: {line}", self.boot_time_s()));
    }

    fn handle(&mut self, r: &Received) -> Result<(), MavlinkError> {
        match &r.msg {
            MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp) => {
                if !self.addressed_to_me(sp.target_system) {
                    return Ok(());
                }
                match px4::command_from_setpoint(sp) {
                    Ok(cmd) => self.setpoint = Some((cmd, self.boot_us)),
                    Err(e) => self.note(format!("setpoint ignored: {e}")),
                }
                self.last_setpoint_wall = Some(Instant::now());
                if self.config.pacing == Pacing::Lockstep && !self.free_running {
                    self.tick()?;
                }
            }
            MavMessage::COMMAND_LONG(c) => {
                if !self.addressed_to_me(c.target_system) {
                    return Ok(());
                }
                let result = self.command(c);
                self.link.send(&MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
                    command: c.command,
                    result,
                }))?;
            }
            _ => {}
        }
        Ok(())
    }

    fn addressed_to_me(&self, target_system: u8) -> bool {
        target_system == 0 || target_system == self.config.system_id
    }

    fn offboard_available(&self) -> bool {
        self.setpoint
            .is_some_and(|(_, at)| self.boot_us.saturating_sub(at) <= self.loss_us())
    }

    fn loss_us(&self) -> u64 {
        (f64::from(self.config.offboard_loss_s.max(0.0)) * 1e6) as u64
    }

    fn command(&mut self, c: &COMMAND_LONG_DATA) -> MavResult {
        match c.command {
            MavCmd::MAV_CMD_DO_SET_MODE => {
                let custom = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.bits();
                if (c.param1 as u32) & u32::from(custom) == 0 {
                    return MavResult::MAV_RESULT_UNSUPPORTED;
                }
                let mode = FlightMode::from_px4_modes(c.param2 as u8, c.param3 as u8);
                match mode {
                    FlightMode::Offboard if !self.offboard_available() => {
                        self.note("offboard refused: no setpoint stream".into());
                        MavResult::MAV_RESULT_TEMPORARILY_REJECTED
                    }
                    FlightMode::Offboard | FlightMode::Hold | FlightMode::Land => {
                        self.enter(mode);
                        MavResult::MAV_RESULT_ACCEPTED
                    }
                    FlightMode::Takeoff => self.takeoff(f32::NAN),
                    FlightMode::Other(_) => MavResult::MAV_RESULT_UNSUPPORTED,
                }
            }
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM => {
                if c.param1 >= 0.5 {
                    self.armed = true;
                    MavResult::MAV_RESULT_ACCEPTED
                } else if self.plant.landed() || c.param2 == FORCE_DISARM_MAGIC {
                    self.armed = false;
                    MavResult::MAV_RESULT_ACCEPTED
                } else {
                    self.note("disarm refused: the vehicle is in the air".into());
                    MavResult::MAV_RESULT_DENIED
                }
            }
            MavCmd::MAV_CMD_NAV_TAKEOFF => self.takeoff(c.param7),
            MavCmd::MAV_CMD_NAV_LAND => {
                self.enter(FlightMode::Land);
                MavResult::MAV_RESULT_ACCEPTED
            }
            MavCmd::MAV_CMD_DO_GRIPPER => {
                if c.param2.round() as i64 != GripperActions::GRIPPER_ACTION_RELEASE as i64 {
                    return MavResult::MAV_RESULT_UNSUPPORTED;
                }
                match self.plant.command(&Command::Release) {
                    Ok(()) => {
                        self.note("gripper released".into());
                        MavResult::MAV_RESULT_ACCEPTED
                    }
                    Err(e) => {
                        self.note(format!("gripper release refused: {e}"));
                        MavResult::MAV_RESULT_DENIED
                    }
                }
            }
            _ => MavResult::MAV_RESULT_UNSUPPORTED,
        }
    }

    fn takeoff(&mut self, altitude_m: f32) -> MavResult {
        if !self.armed {
            return MavResult::MAV_RESULT_DENIED;
        }
        if self.plant.landed() {
            // The simulated drone does not leave the ground once down.
            self.note("takeoff refused: the simulated vehicle has landed for good".into());
            return MavResult::MAV_RESULT_DENIED;
        }
        let here = self.plant.odometry().pose.position.z;
        self.takeoff_alt_m = if altitude_m.is_finite() {
            altitude_m
        } else {
            here + DEFAULT_TAKEOFF_CLIMB_M
        };
        self.enter(FlightMode::Takeoff);
        MavResult::MAV_RESULT_ACCEPTED
    }

    fn enter(&mut self, mode: FlightMode) {
        if mode != self.mode {
            self.note(format!("mode {:?} -> {mode:?}", self.mode));
        }
        self.mode = mode;
        let odo = self.plant.odometry();
        let cmd = match mode {
            FlightMode::Hold => Some(Command::Hover),
            FlightMode::Land => Some(Command::Land),
            FlightMode::Takeoff => Some(Command::Position {
                p_world: Vec3::new(odo.pose.position.x, odo.pose.position.y, self.takeoff_alt_m),
                yaw: odo.pose.yaw,
            }),
            FlightMode::Offboard => {
                if self.config.pacing == Pacing::Lockstep && !self.started {
                    self.started = true;
                    self.note("offboard handover: the world starts".into());
                }
                None
            }
            FlightMode::Other(_) => None,
        };
        if let Some(cmd) = cmd
            && let Err(e) = self.plant.command(&cmd)
        {
            self.note(format!("the vehicle refused {cmd:?}: {e}"));
        }
    }

    /// One step of autopilot time: the mode's logic, the plant, the frame.
    fn tick(&mut self) -> Result<(), MavlinkError> {
        self.boot_us += self.dt_us;
        match self.mode {
            FlightMode::Offboard => match self.setpoint {
                Some((cmd, at)) if self.boot_us.saturating_sub(at) <= self.loss_us() => {
                    if let Err(e) = self.plant.command(&cmd) {
                        self.note(format!("the vehicle refused {cmd:?}: {e}"));
                    }
                }
                _ => {
                    let to = match self.config.failsafe {
                        FailsafeAction::Hold => FlightMode::Hold,
                        FailsafeAction::Land => FlightMode::Land,
                    };
                    self.note(format!(
                        "offboard lost: no setpoint for {:.1} s (COM_OF_LOSS_T); failsafe",
                        self.config.offboard_loss_s
                    ));
                    self.enter(to);
                }
            },
            FlightMode::Takeoff
                if (self.plant.odometry().pose.position.z - self.takeoff_alt_m).abs()
                    < TAKEOFF_REACHED_M =>
            {
                self.enter(FlightMode::Hold);
            }
            _ => {}
        }
        if self.started {
            self.plant.step();
        }
        self.publish_frame()
    }

    fn time_boot_ms(&self) -> u32 {
        u32::try_from(self.boot_us / 1000).unwrap_or(u32::MAX)
    }

    fn publish_frame(&mut self) -> Result<(), MavlinkError> {
        let ms = self.time_boot_ms();
        let odo = self.plant.odometry();
        let p = crate::frames::enu_to_ned(odo.pose.position);
        let v = crate::frames::enu_to_ned(odo.velocity);
        let range = self.plant.range_m();
        let landed_state = if self.plant.landed() {
            MavLandedState::MAV_LANDED_STATE_ON_GROUND
        } else {
            match self.mode {
                FlightMode::Land => MavLandedState::MAV_LANDED_STATE_LANDING,
                FlightMode::Takeoff => MavLandedState::MAV_LANDED_STATE_TAKEOFF,
                _ => MavLandedState::MAV_LANDED_STATE_IN_AIR,
            }
        };
        let truth = self.plant.true_state();
        let frame = [
            MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: ms,
                roll: 0.0,
                pitch: 0.0,
                yaw: yaw_enu_to_ned(odo.pose.yaw),
                rollspeed: 0.0,
                pitchspeed: 0.0,
                yawspeed: 0.0,
            }),
            MavMessage::DISTANCE_SENSOR(distance_sensor_for(ms, range, self.plant.range_max_m())),
            MavMessage::EXTENDED_SYS_STATE(EXTENDED_SYS_STATE_DATA {
                vtol_state: MavVtolState::MAV_VTOL_STATE_MC,
                landed_state,
            }),
            MavMessage::SIM_STATE(sim_state_for(&truth)),
            MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                time_boot_ms: ms,
                x: p.x,
                y: p.y,
                z: p.z,
                vx: v.x,
                vy: v.y,
                vz: v.z,
            }),
        ];
        for m in &frame {
            self.link.send(m)?;
        }
        Ok(())
    }

    fn send_heartbeat(&mut self) -> Result<(), MavlinkError> {
        let mut base = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED;
        if self.armed {
            base |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
        }
        match self.mode {
            FlightMode::Offboard => {
                base |= MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED
                    | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED;
            }
            FlightMode::Hold | FlightMode::Land | FlightMode::Takeoff => {
                base |= MavModeFlag::MAV_MODE_FLAG_AUTO_ENABLED
                    | MavModeFlag::MAV_MODE_FLAG_GUIDED_ENABLED
                    | MavModeFlag::MAV_MODE_FLAG_STABILIZE_ENABLED;
            }
            FlightMode::Other(_) => {}
        }
        let sent = self.link.send(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: self.mode.custom_mode(),
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: MavAutopilot::MAV_AUTOPILOT_PX4,
            base_mode: base,
            system_status: if self.armed {
                MavState::MAV_STATE_ACTIVE
            } else {
                MavState::MAV_STATE_STANDBY
            },
            mavlink_version: 3,
        }))?;
        if sent {
            self.last_heartbeat = Some(Instant::now());
        }
        Ok(())
    }
}
