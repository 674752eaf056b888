//! What can go wrong on a MAVLink link.

use doorstep_core::VehicleError;

/// An error of the MAVLink bridge; each says what was wrong and what to do.
#[derive(Debug, thiserror::Error)]
pub enum MavlinkError {
    /// The address could not be read.
    #[error(
        "bad MAVLink address `{address}`: {reason} (write udp:HOST:PORT, e.g. udp:127.0.0.1:14540)"
    )]
    Address {
        /// What was given.
        address: String,
        /// Why it is not an address.
        reason: String,
    },
    /// The UDP socket could not be opened or used.
    #[error("UDP socket {address}: {source} (is another program bound to that port?)")]
    Socket {
        /// The local or remote address involved.
        address: String,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// No autopilot heartbeat arrived in time.
    #[error(
        "no autopilot heartbeat from {address} within {waited_s:.1} s: is the vehicle (or \
         `doorstep sim-vehicle --listen udp:{address}`) running, and does its MAVLink stream \
         reach this machine?"
    )]
    NoHeartbeat {
        /// Where the autopilot was expected.
        address: String,
        /// How long we waited (s).
        waited_s: f64,
    },
    /// A command got no COMMAND_ACK.
    #[error(
        "{command} got no COMMAND_ACK within {waited_s:.1} s (sent {tries} times): the link may be lost"
    )]
    NoAck {
        /// The command's MAVLink name.
        command: &'static str,
        /// How long we waited in all (s).
        waited_s: f64,
        /// How often it was sent.
        tries: u32,
    },
    /// The autopilot answered a command with anything but MAV_RESULT_ACCEPTED.
    #[error("the autopilot refused {command}: {result}{hint}")]
    Refused {
        /// The command's MAVLink name.
        command: &'static str,
        /// The MAV_RESULT it answered.
        result: String,
        /// What to check (may be empty).
        hint: &'static str,
    },
    /// Telemetry stopped.
    #[error("the MAVLink link is lost: {0}")]
    LinkLost(String),
    /// The two ends disagree about the lockstep.
    #[error("lockstep mismatch: {0}")]
    Lockstep(String),
}

impl From<MavlinkError> for VehicleError {
    fn from(e: MavlinkError) -> Self {
        match e {
            MavlinkError::Refused { .. } => VehicleError::Rejected(e.to_string()),
            other => VehicleError::Link(other.to_string()),
        }
    }
}
