//! The subcommands, one file each.

pub mod dataset;
pub mod eval;
pub mod osm;
pub mod segment;
pub mod train;
