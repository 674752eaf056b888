//! # doorstep-autonomy
//!
//! The mission: a state machine stepped with the time and the sensors, that
//! returns one [`doorstep_core::Command`] per step and keeps a trace of what it
//! saw and decided. It sees only [`doorstep_core::Sensors`]: images, range,
//! odometry, time. Never ground truth.
//!
//! Phases (ARCHITECTURE.md, "How one delivery flows"):
//! `Arrive -> Transit -> Settle -> SafeSpot -> MoveToSpot -> Descend -> Land -> Release -> Done`,
//! with `Hold` when there is no safe spot (the mission reports and hovers; it
//! never guesses) and `Failed` on anything else it cannot handle. The
//! front-door phases (search, follow, approach) slot in after `Descend`.

pub mod mission;
pub mod trace;

pub use mission::{
    ConfirmConfig, DescendConfig, DoorConfig, LandConfig, Mission, MissionConfig, MissionError,
    MissionOutcome, Phase, SafeSpotConfig, TransitConfig,
};
pub use trace::{DoorShot, MissionTrace, Snapshot, TraceEvent};
