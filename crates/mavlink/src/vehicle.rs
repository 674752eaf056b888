//! The companion computer's side: [`MavlinkVehicle`], a [`Vehicle`] and the
//! telemetry half of [`Sensors`] for a PX4-class autopilot.

use crate::frames::{ned_to_enu, yaw_ned_to_enu};
use crate::link::{Link, Received, parse_udp_address};
use crate::px4::{self, FlightMode};
use crate::truth::{TrueState, true_state_from};
use crate::{MavlinkError, Pacing};
use doorstep_core::{
    CameraFrame, Command, Odometry, Pose, RangeReading, SensorError, Sensors, Vec3, Vehicle,
    VehicleError,
};
use mavlink::dialects::common::{
    COMMAND_LONG_DATA, GripperActions, HEARTBEAT_DATA, MavAutopilot, MavCmd, MavLandedState,
    MavMessage, MavModeFlag, MavResult, MavState, MavType,
};
use std::time::{Duration, Instant};

/// MAV_COMP_ID_ONBOARD_COMPUTER: the component id a companion computer uses.
pub const COMPANION_COMPONENT_ID: u8 = 191;
/// The component id of an autopilot (MAV_COMP_ID_AUTOPILOT1).
pub const AUTOPILOT_COMPONENT_ID: u8 = 1;
/// PX4's magic param2 that forces a disarm in the air.
const FORCE_DISARM_MAGIC: f32 = 21196.0;
/// How often the companion announces itself (s).
const HEARTBEAT_PERIOD: Duration = Duration::from_secs(1);

/// How the companion talks to the autopilot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CompanionConfig {
    /// Lockstep (one step per exchange) or real time.
    pub pacing: Pacing,
    /// The control step (s); in lockstep it must equal the simulator's.
    pub dt_s: f32,
    /// How long to wait for the autopilot's first heartbeat.
    pub heartbeat_timeout: Duration,
    /// Silence after which the link counts as lost.
    pub link_timeout: Duration,
    /// How long to wait for one COMMAND_ACK before sending again.
    pub ack_timeout: Duration,
    /// How often a command is sent before giving up.
    pub ack_tries: u32,
    /// Setpoints streamed before offboard is requested (PX4 refuses offboard
    /// without a stream; 20 at 20 Hz is 1 s).
    pub preroll_setpoints: u32,
    /// This companion's MAVLink system id.
    pub system_id: u8,
}

impl Default for CompanionConfig {
    fn default() -> Self {
        Self {
            pacing: Pacing::Lockstep,
            dt_s: 0.05,
            heartbeat_timeout: Duration::from_secs(10),
            link_timeout: Duration::from_secs(1),
            ack_timeout: Duration::from_millis(1000),
            ack_tries: 3,
            preroll_setpoints: 20,
            system_id: 1,
        }
    }
}

/// What the autopilot last told us.
#[derive(Debug, Clone, Default)]
struct Telemetry {
    /// LOCAL_POSITION_NED: (time_boot_ms, position ENU, velocity ENU).
    local: Option<(u32, Vec3, Vec3)>,
    /// ATTITUDE's yaw, ENU.
    yaw_enu: Option<f32>,
    /// DISTANCE_SENSOR: `Some(None)` when it saw nothing in range.
    range_m: Option<Option<f32>>,
    /// SIM_STATE (simulation only).
    truth: Option<TrueState>,
    landed_state: Option<MavLandedState>,
    mode: Option<FlightMode>,
    armed: bool,
}

/// A PX4-class autopilot over MAVLink 2, flown with offboard setpoints.
///
/// [`MavlinkVehicle::connect`] waits for the autopilot's heartbeat;
/// [`MavlinkVehicle::take_control`] streams setpoints, asks for offboard and
/// arms; from then on [`Vehicle::send`] sets the command and
/// [`MavlinkVehicle::step`] streams it once per control step and takes in the
/// telemetry. [`Sensors::odometry`] and [`Sensors::range_down`] read
/// LOCAL_POSITION_NED, ATTITUDE and DISTANCE_SENSOR; the cameras are not
/// streamed over MAVLink and report `Unavailable`.
pub struct MavlinkVehicle {
    link: Link,
    config: CompanionConfig,
    address: String,
    target_system: u8,
    target_component: u8,
    telemetry: Telemetry,
    setpoint: Command,
    commanded_mode: FlightMode,
    clock_s: f64,
    handover_ms: Option<u32>,
    last_frame_ms: Option<u32>,
    last_rx: Instant,
    last_heartbeat: Option<Instant>,
    lost: Option<String>,
    boot: Instant,
}

impl MavlinkVehicle {
    /// Opens the link to `address` (`udp:HOST:PORT`) and waits for an
    /// autopilot's heartbeat.
    pub fn connect(address: &str, config: CompanionConfig) -> Result<Self, MavlinkError> {
        if !(config.dt_s.is_finite() && config.dt_s > 0.0) {
            return Err(MavlinkError::Lockstep(format!(
                "control step {} s: must be a positive number of seconds",
                config.dt_s
            )));
        }
        let remote = parse_udp_address(address)?;
        let link = Link::connect(remote, config.system_id, COMPANION_COMPONENT_ID)?;
        let now = Instant::now();
        let mut v = Self {
            link,
            config,
            address: remote.to_string(),
            target_system: 0,
            target_component: AUTOPILOT_COMPONENT_ID,
            telemetry: Telemetry::default(),
            setpoint: Command::Hover,
            commanded_mode: FlightMode::Hold,
            clock_s: 0.0,
            handover_ms: None,
            last_frame_ms: None,
            last_rx: now,
            last_heartbeat: None,
            lost: None,
            boot: now,
        };
        v.wait_for_autopilot()?;
        Ok(v)
    }

    fn wait_for_autopilot(&mut self) -> Result<(), MavlinkError> {
        let start = Instant::now();
        let deadline = start + self.config.heartbeat_timeout;
        while Instant::now() < deadline {
            self.heartbeat_if_due()?;
            let until = (Instant::now() + Duration::from_millis(200)).min(deadline);
            if let Some(r) = self.link.recv_until(until)?
                && let MavMessage::HEARTBEAT(hb) = &r.msg
                && is_autopilot(hb)
            {
                self.target_system = u8::try_from(r.header.system_id).unwrap_or(0);
                self.target_component = r.header.component_id;
                self.take(&r);
                return Ok(());
            }
        }
        Err(MavlinkError::NoHeartbeat {
            address: self.address.clone(),
            waited_s: start.elapsed().as_secs_f64(),
        })
    }

    /// The autopilot's system id (from its heartbeat).
    pub fn target_system(&self) -> u8 {
        self.target_system
    }

    /// Streams [`CompanionConfig::preroll_setpoints`] hover setpoints, asks
    /// for offboard (still streaming), and arms. The episode clock starts
    /// here: [`MavlinkVehicle::time_s`] is 0 at the handover.
    pub fn take_control(&mut self) -> Result<(), MavlinkError> {
        self.setpoint = Command::Hover;
        for _ in 0..self.config.preroll_setpoints {
            self.exchange()?;
        }
        self.set_mode(FlightMode::Offboard)?;
        self.arm()?;
        self.handover_ms = self.last_frame_ms.or(Some(0));
        self.clock_s = 0.0;
        Ok(())
    }

    /// Asks for a flight mode (MAV_CMD_DO_SET_MODE with PX4's custom mode).
    pub fn set_mode(&mut self, mode: FlightMode) -> Result<(), MavlinkError> {
        let (main, sub) = mode.px4_modes();
        let flag = MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED.bits();
        self.command_long(
            MavCmd::MAV_CMD_DO_SET_MODE,
            "MAV_CMD_DO_SET_MODE",
            [f32::from(flag), f32::from(main), f32::from(sub), 0.0, 0.0, 0.0, 0.0],
            match mode {
                FlightMode::Offboard => {
                    ": PX4 enters offboard only while setpoints stream (at least 2 Hz, within COM_OF_LOSS_T)"
                }
                _ => "",
            },
        )?;
        self.commanded_mode = mode;
        Ok(())
    }

    /// Arms the motors (MAV_CMD_COMPONENT_ARM_DISARM, param1 = 1).
    pub fn arm(&mut self) -> Result<(), MavlinkError> {
        self.command_long(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            "MAV_CMD_COMPONENT_ARM_DISARM (arm)",
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            ": check the autopilot's pre-arm checks (QGroundControl shows them)",
        )
    }

    /// Disarms; `force` disarms even in the air (PX4's magic 21196).
    pub fn disarm(&mut self, force: bool) -> Result<(), MavlinkError> {
        let p2 = if force { FORCE_DISARM_MAGIC } else { 0.0 };
        self.command_long(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            "MAV_CMD_COMPONENT_ARM_DISARM (disarm)",
            [0.0, p2, 0.0, 0.0, 0.0, 0.0, 0.0],
            ": PX4 refuses to disarm in the air unless forced",
        )
    }

    /// Takes off to `altitude_m` (MAV_CMD_NAV_TAKEOFF, param7; PX4 reads it
    /// as AMSL, the simulator as height above its local origin).
    pub fn takeoff(&mut self, altitude_m: f32) -> Result<(), MavlinkError> {
        self.command_long(
            MavCmd::MAV_CMD_NAV_TAKEOFF,
            "MAV_CMD_NAV_TAKEOFF",
            [0.0, 0.0, 0.0, f32::NAN, f32::NAN, f32::NAN, altitude_m],
            ": the vehicle must be armed",
        )?;
        self.commanded_mode = FlightMode::Takeoff;
        Ok(())
    }

    /// Lands where it is (MAV_CMD_NAV_LAND; PX4 switches to AUTO.LAND).
    pub fn land(&mut self) -> Result<(), MavlinkError> {
        self.command_long(
            MavCmd::MAV_CMD_NAV_LAND,
            "MAV_CMD_NAV_LAND",
            [0.0, 0.0, 0.0, f32::NAN, f32::NAN, f32::NAN, f32::NAN],
            "",
        )?;
        self.commanded_mode = FlightMode::Land;
        Ok(())
    }

    /// Opens the package gripper (MAV_CMD_DO_GRIPPER, all grippers,
    /// GRIPPER_ACTION_RELEASE): doorstep's [`Command::Release`].
    pub fn release_package(&mut self) -> Result<(), MavlinkError> {
        self.command_long(
            MavCmd::MAV_CMD_DO_GRIPPER,
            "MAV_CMD_DO_GRIPPER (release)",
            [
                0.0,
                f32::from(GripperActions::GRIPPER_ACTION_RELEASE as u8),
                0.0,
                0.0,
                0.0,
                0.0,
                0.0,
            ],
            ": is a gripper configured on the vehicle (PX4: PD_GRIPPER_EN = 1)?",
        )
    }

    /// One control step: streams the setpoint in force and takes in the
    /// telemetry. In lockstep it returns when the autopilot has stepped once
    /// and sent the new state; in real time, one `dt_s` later. An error means
    /// the link is lost (or the two ends disagree about the step).
    pub fn step(&mut self) -> Result<(), MavlinkError> {
        let before = self.last_frame_ms;
        self.exchange()?;
        if self.handover_ms.is_some() {
            match self.config.pacing {
                Pacing::Lockstep => {
                    let dt_ms = (self.config.dt_s * 1000.0).round() as i64;
                    if let (Some(a), Some(b)) = (before, self.last_frame_ms) {
                        let got = i64::from(b) - i64::from(a);
                        if (got - dt_ms).abs() > 1 {
                            return Err(MavlinkError::Lockstep(format!(
                                "the autopilot stepped {got} ms in one exchange, the companion \
                                 steps {dt_ms} ms: give both ends the same control step"
                            )));
                        }
                    }
                    self.clock_s += f64::from(self.config.dt_s);
                }
                Pacing::RealTime => {
                    if let (Some(h), Some(now)) = (self.handover_ms, self.last_frame_ms) {
                        self.clock_s = f64::from(now.wrapping_sub(h)) / 1000.0;
                    }
                }
            }
        }
        Ok(())
    }

    /// Sends the setpoint in force and waits for the next telemetry (lockstep)
    /// or for one control step (real time).
    fn exchange(&mut self) -> Result<(), MavlinkError> {
        if let Some(why) = &self.lost {
            return Err(MavlinkError::LinkLost(why.clone()));
        }
        self.heartbeat_if_due()?;
        self.send_setpoint()?;
        let dt = Duration::from_secs_f32(self.config.dt_s);
        match self.config.pacing {
            Pacing::Lockstep => {
                let before = self.last_frame_ms;
                let deadline = Instant::now() + self.config.link_timeout;
                loop {
                    let Some(r) = self.link.recv_until(deadline)? else {
                        return Err(self.lose_link());
                    };
                    self.take(&r);
                    // The autopilot ends each frame with LOCAL_POSITION_NED;
                    // the rest of the frame came before it.
                    if self.last_frame_ms.is_some() && self.last_frame_ms != before {
                        return Ok(());
                    }
                }
            }
            Pacing::RealTime => {
                let deadline = Instant::now() + dt;
                while let Some(r) = self.link.recv_until(deadline)? {
                    self.take(&r);
                }
                if self.last_rx.elapsed() > self.config.link_timeout {
                    return Err(self.lose_link());
                }
                Ok(())
            }
        }
    }

    fn lose_link(&mut self) -> MavlinkError {
        let why = format!(
            "no telemetry from the autopilot at {} for {:.1} s (last state at t = {:.2} s); the \
             package is held, and the vehicle's own offboard-loss failsafe (COM_OF_LOSS_T) takes over",
            self.address,
            self.last_rx.elapsed().as_secs_f64(),
            self.clock_s
        );
        self.lost = Some(why.clone());
        MavlinkError::LinkLost(why)
    }

    fn send_setpoint(&mut self) -> Result<(), MavlinkError> {
        let ms = self.time_boot_ms();
        if let Some(sp) = px4::setpoint_for(
            &self.setpoint,
            ms,
            self.target_system,
            self.target_component,
        ) {
            self.link
                .send(&MavMessage::SET_POSITION_TARGET_LOCAL_NED(sp))?;
        }
        Ok(())
    }

    fn time_boot_ms(&self) -> u32 {
        u32::try_from(self.boot.elapsed().as_millis()).unwrap_or(u32::MAX)
    }

    fn heartbeat_if_due(&mut self) -> Result<(), MavlinkError> {
        if self
            .last_heartbeat
            .is_some_and(|t| t.elapsed() < HEARTBEAT_PERIOD)
        {
            return Ok(());
        }
        self.last_heartbeat = Some(Instant::now());
        self.link.send(&MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 0,
            mavtype: MavType::MAV_TYPE_ONBOARD_CONTROLLER,
            autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
            base_mode: MavModeFlag::empty(),
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        }))?;
        Ok(())
    }

    /// Sends a COMMAND_LONG and waits for its COMMAND_ACK, sending it again
    /// (with `confirmation` counting up) when no ack comes.
    fn command_long(
        &mut self,
        command: MavCmd,
        name: &'static str,
        params: [f32; 7],
        hint: &'static str,
    ) -> Result<(), MavlinkError> {
        if let Some(why) = &self.lost {
            return Err(MavlinkError::LinkLost(why.clone()));
        }
        let start = Instant::now();
        let [param1, param2, param3, param4, param5, param6, param7] = params;
        for attempt in 0..self.config.ack_tries.max(1) {
            let msg = MavMessage::COMMAND_LONG(COMMAND_LONG_DATA {
                param1,
                param2,
                param3,
                param4,
                param5,
                param6,
                param7,
                command,
                target_system: self.target_system,
                target_component: self.target_component,
                confirmation: u8::try_from(attempt).unwrap_or(u8::MAX),
            });
            self.link.send(&msg)?;
            let deadline = Instant::now() + self.config.ack_timeout;
            let mut next_setpoint = Instant::now();
            loop {
                // In real time the setpoint stream must not stop while a
                // command waits (PX4 would leave offboard); in lockstep a
                // setpoint is a step, and waiting does not step.
                let until = match self.config.pacing {
                    Pacing::RealTime => {
                        if Instant::now() >= next_setpoint {
                            self.send_setpoint()?;
                            next_setpoint =
                                Instant::now() + Duration::from_secs_f32(self.config.dt_s);
                        }
                        next_setpoint.min(deadline)
                    }
                    Pacing::Lockstep => deadline,
                };
                let Some(r) = self.link.recv_until(until)? else {
                    if Instant::now() >= deadline {
                        break;
                    }
                    continue;
                };
                self.take(&r);
                if let MavMessage::COMMAND_ACK(ack) = &r.msg {
                    if ack.command != command || !self.sent_by_autopilot(&r) {
                        continue;
                    }
                    match ack.result {
                        MavResult::MAV_RESULT_ACCEPTED => return Ok(()),
                        MavResult::MAV_RESULT_IN_PROGRESS => {}
                        other => {
                            return Err(MavlinkError::Refused {
                                command: name,
                                result: format!("{other:?}"),
                                hint,
                            });
                        }
                    }
                }
            }
        }
        Err(MavlinkError::NoAck {
            command: name,
            waited_s: start.elapsed().as_secs_f64(),
            tries: self.config.ack_tries.max(1),
        })
    }

    fn sent_by_autopilot(&self, r: &Received) -> bool {
        u8::try_from(r.header.system_id).ok() == Some(self.target_system)
            && r.header.component_id == self.target_component
    }

    /// Takes in one message from the autopilot.
    fn take(&mut self, r: &Received) {
        if self.target_system != 0 && !self.sent_by_autopilot(r) {
            return;
        }
        self.last_rx = Instant::now();
        let t = &mut self.telemetry;
        match &r.msg {
            MavMessage::HEARTBEAT(hb) => {
                t.armed = hb
                    .base_mode
                    .contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED);
                if hb
                    .base_mode
                    .contains(MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED)
                {
                    t.mode = Some(FlightMode::from_custom_mode(hb.custom_mode));
                }
            }
            MavMessage::LOCAL_POSITION_NED(m) => {
                t.local = Some((
                    m.time_boot_ms,
                    ned_to_enu(Vec3::new(m.x, m.y, m.z)),
                    ned_to_enu(Vec3::new(m.vx, m.vy, m.vz)),
                ));
                self.last_frame_ms = Some(m.time_boot_ms);
            }
            MavMessage::ATTITUDE(m) => t.yaw_enu = Some(yaw_ned_to_enu(m.yaw)),
            MavMessage::DISTANCE_SENSOR(m) => {
                t.range_m = Some(crate::range::metres_from(m));
            }
            MavMessage::SIM_STATE(m) => t.truth = Some(true_state_from(m)),
            MavMessage::EXTENDED_SYS_STATE(m) => t.landed_state = Some(m.landed_state),
            _ => {}
        }
    }

    /// Episode time (s): 0 at the handover; in lockstep, one `dt_s` per step.
    pub fn time_s(&self) -> f64 {
        self.clock_s
    }

    /// The control step (s).
    pub fn dt_s(&self) -> f32 {
        self.config.dt_s
    }

    /// Whether the autopilot's heartbeat says it is armed.
    pub fn armed(&self) -> bool {
        self.telemetry.armed
    }

    /// The mode the autopilot's heartbeat reports.
    pub fn mode(&self) -> Option<FlightMode> {
        self.telemetry.mode
    }

    /// EXTENDED_SYS_STATE's landed state.
    pub fn landed_state(&self) -> Option<MavLandedState> {
        self.telemetry.landed_state
    }

    /// Why the link was declared lost, once it was.
    pub fn lost(&self) -> Option<&str> {
        self.lost.as_deref()
    }

    /// **Simulation only**: the simulator's true state from SIM_STATE, for
    /// in-process cameras and scoring. The autonomy never reads this.
    pub fn simulation_truth(&self) -> Option<TrueState> {
        self.telemetry.truth
    }
}

fn is_autopilot(hb: &HEARTBEAT_DATA) -> bool {
    hb.autopilot != MavAutopilot::MAV_AUTOPILOT_INVALID
        && !matches!(
            hb.mavtype,
            MavType::MAV_TYPE_GCS | MavType::MAV_TYPE_ONBOARD_CONTROLLER
        )
}

impl Vehicle for MavlinkVehicle {
    fn send(&mut self, cmd: &Command) -> Result<(), VehicleError> {
        if let Some(why) = &self.lost {
            return Err(VehicleError::Link(why.clone()));
        }
        match cmd {
            Command::Hover | Command::Velocity { .. } | Command::Position { .. } => {
                self.setpoint = *cmd;
                if self.handover_ms.is_some() && self.commanded_mode != FlightMode::Offboard {
                    self.set_mode(FlightMode::Offboard)?;
                }
            }
            Command::Land => {
                if self.commanded_mode != FlightMode::Land {
                    self.land()?;
                }
            }
            Command::Release => self.release_package()?,
        }
        Ok(())
    }
}

impl Sensors for MavlinkVehicle {
    fn odometry(&self) -> Odometry {
        let (position, velocity) = self
            .telemetry
            .local
            .map(|(_, p, v)| (p, v))
            .unwrap_or((Vec3::ZERO, Vec3::ZERO));
        Odometry {
            stamp_s: self.clock_s,
            pose: Pose::new(position, self.telemetry.yaw_enu.unwrap_or(0.0)),
            velocity,
        }
    }

    fn capture_down(&mut self) -> Result<CameraFrame, SensorError> {
        Err(SensorError::Unavailable(
            "down camera (cameras are not streamed over MAVLink yet)",
        ))
    }

    fn range_down(&mut self) -> Result<RangeReading, SensorError> {
        const SENSOR: &str = "downward range finder";
        if let Some(why) = &self.lost {
            return Err(SensorError::Failed {
                sensor: SENSOR,
                reason: format!("MAVLink link lost: {why}"),
            });
        }
        match self.telemetry.range_m {
            None => Err(SensorError::Failed {
                sensor: SENSOR,
                reason: "no DISTANCE_SENSOR from the autopilot yet: is a downward range finder \
                         configured and streamed?"
                    .into(),
            }),
            Some(None) => Err(SensorError::NoReading(SENSOR)),
            Some(Some(d)) => Ok(RangeReading {
                stamp_s: self.clock_s,
                distance_m: d,
            }),
        }
    }
}
