//! # doorstep-mavlink
//!
//! doorstep over MAVLink 2 (common dialect, UDP): the companion computer's
//! [`MavlinkVehicle`], which flies a PX4-class autopilot with offboard
//! setpoints, and the autopilot's [`SimVehicleServer`], which answers as PX4
//! does and flies the simulator, so that the whole stack can be run across a
//! real link. MAVLink's NED frame lives only here ([`frames`]).
//!
//! ## The messages
//!
//! | direction | message | when |
//! |---|---|---|
//! | both | HEARTBEAT | 1 Hz (wall clock) |
//! | companion -> autopilot | SET_POSITION_TARGET_LOCAL_NED (LOCAL_NED; position+yaw or velocity+yaw rate, [`px4`]) | every control step (20 Hz at the default 0.05 s) |
//! | companion -> autopilot | COMMAND_LONG: DO_SET_MODE, COMPONENT_ARM_DISARM, NAV_TAKEOFF, NAV_LAND, DO_GRIPPER | on demand; each COMMAND_ACK awaited |
//! | autopilot -> companion | LOCAL_POSITION_NED, ATTITUDE, DISTANCE_SENSOR, EXTENDED_SYS_STATE | every step |
//! | autopilot -> companion | SIM_STATE: the simulator's truth, **simulation only** ([`truth`]) | every step |
//!
//! ## Release
//!
//! MAVLink has no "drop the package" command; doorstep's
//! [`doorstep_core::Command::Release`] is MAV_CMD_DO_GRIPPER with
//! GRIPPER_ACTION_RELEASE (param1 = 0: every gripper). It is what PX4's
//! payload delivery uses (its `payload_deliverer` module and mission item
//! DO_GRIPPER), so a PX4 with a gripper configured (PD_GRIPPER_EN) releases on
//! it without any custom firmware; the release is acknowledged like any
//! other command, and a refusal is an error the mission sees.
//!
//! ## Time
//!
//! Two pacings ([`Pacing`]), chosen at both ends:
//! * **Lockstep** (the default with the simulator): every setpoint the
//!   companion sends is one exchange, and the endpoint answers it by
//!   advancing the simulation exactly one `dt_s` step and sending the new
//!   state. Nothing moves while the companion thinks (segmentation and stereo
//!   take longer than a step on a laptop), so a run is reproducible and runs
//!   as fast as the two processes can go, like PX4 SITL's lockstep with its
//!   simulator. The companion's clock is the number of steps times `dt_s`,
//!   which is how the in-process simulator counts time; each frame's
//!   `time_boot_ms` is checked against it, so two ends with different steps
//!   fail loudly. The simulated world starts at the offboard handover (the
//!   drone has arrived by GPS and holds): the setpoints streamed before it,
//!   which PX4 requires, advance the autopilot's clock but not the world, so
//!   a lockstep run begins in the same state as the in-process one.
//!   A companion silent for [`ServerConfig::lockstep_silence`] of wall time
//!   (generous: 30 s) counts as gone: the endpoint then runs on in real time,
//!   and its offboard-loss failsafe acts as PX4's would.
//! * **Real time**: the endpoint steps every `dt_s` of wall time whatever
//!   the companion does, and the companion streams at its own `dt_s`; this is
//!   how a real autopilot behaves, and what to demonstrate against one. Runs
//!   are not reproducible to the step.
//!
//! What crosses the link is rounded where the messages say so: the range to
//! the centimetre ([`range`]), `time_boot_ms` to the millisecond, SIM_STATE's
//! position to about 1e-5 m near the origin ([`truth`]), and each yaw by one ENU/NED conversion (a few
//! ulp). The endpoint publishes DISTANCE_SENSOR every step; the simulated
//! range finder already reports whole centimetres and draws its noise from
//! the step (`doorstep_sim::flight`), so the mission reads over the link
//! exactly what it reads in process.
//!
//! ## A lost link
//!
//! No telemetry for [`CompanionConfig::link_timeout`] (1 s) is a lost link:
//! [`MavlinkVehicle::step`] returns [`MavlinkError::LinkLost`], and from then
//! on [`doorstep_core::Vehicle::send`] fails with
//! [`doorstep_core::VehicleError::Link`] and the range finder with a
//! [`doorstep_core::SensorError::Failed`] that says so. The package stays on
//! board; the vehicle, no longer hearing setpoints, falls back to its
//! failsafe after COM_OF_LOSS_T.
//!
//! ```no_run
//! use doorstep_core::{Command, Vehicle};
//! use doorstep_mavlink::{CompanionConfig, MavlinkVehicle};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let mut v = MavlinkVehicle::connect("udp:127.0.0.1:14540", CompanionConfig::default())?;
//! v.take_control()?;
//! v.send(&Command::Hover)?;
//! for _ in 0..20 {
//!     v.step()?;
//! }
//! # Ok(()) }
//! ```

#![warn(missing_docs)]

pub mod error;
pub mod frames;
pub mod link;
pub mod px4;
pub mod range;
pub mod server;
pub mod truth;
pub mod vehicle;

pub use error::MavlinkError;
pub use px4::FlightMode;
pub use server::{FailsafeAction, Plant, ServerConfig, SimVehicleServer};
pub use truth::TrueState;
pub use vehicle::{CompanionConfig, MavlinkVehicle};

/// The `mavlink` crate's common dialect, for callers that build messages.
pub use mavlink::dialects::common;

/// How simulated time advances across the link (see "Time" above).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Pacing {
    /// One `dt_s` step per exchange: reproducible and as fast as possible.
    #[default]
    Lockstep,
    /// One step per `dt_s` of wall time, as a real autopilot runs.
    RealTime,
}
