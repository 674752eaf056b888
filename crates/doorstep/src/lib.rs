//! # doorstep (library half of the binary)
//!
//! Wires the autonomy to the simulator: scene selection, one delivery episode,
//! the result schema shared by `deliver` and `bench`, `bench`'s files and
//! figures, the pictures a person wants to look at, and the delivery's MCAP
//! log for Foxglove. The command-line front end is `src/main.rs`.

pub mod bench;
pub mod door_pictures;
pub mod draw;
pub mod episode;
pub mod flown;
pub mod mcap_log;
mod oracles;
pub mod pictures;
pub mod scenes;
pub mod suites;
pub mod vehicle_link;
