//! What the autonomy can ask of the vehicle.

use glam::Vec3;
use serde::{Deserialize, Serialize};

/// One command to the flight controller. Positions and velocities are in the
/// world frame *as the vehicle estimates it* (the odometry frame): a real
/// autopilot tracks setpoints with its own estimate, and so does the simulator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum Command {
    /// Hold the current position and yaw.
    Hover,
    /// Fly with this velocity (clamped to the vehicle limits) and yaw rate.
    Velocity {
        /// Desired velocity, world frame (m/s).
        v_world: Vec3,
        /// Desired yaw rate (rad/s).
        yaw_rate: f32,
    },
    /// Fly to this position and yaw, within the vehicle limits.
    Position {
        /// Desired position, world frame (m).
        p_world: Vec3,
        /// Desired yaw (rad).
        yaw: f32,
    },
    /// Descend vertically at the current horizontal position until touchdown.
    Land,
    /// Release the package (the episode's delivery point is where it falls).
    Release,
}

/// The vehicle refused or failed a command.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VehicleError {
    /// The command is not valid in the vehicle's current state.
    #[error("command rejected: {0}")]
    Rejected(String),
    /// The link to the vehicle failed.
    #[error("vehicle link failed: {0}")]
    Link(String),
}

/// A vehicle that accepts commands (simulated, or a real autopilot).
pub trait Vehicle {
    /// Sends one command; it stays in force until the next.
    fn send(&mut self, cmd: &Command) -> Result<(), VehicleError>;
}
