//! # doorstep-sim
//!
//! The measuring instrument: a procedural neighborhood simulator that stands in
//! for AirSim. It owns everything the autonomy must never see: the scene model
//! ([`world`]), the generator ([`generate`]), the renderable geometry
//! ([`geometry`]), the ray-cast renderer ([`render`]), vehicle dynamics and
//! sensors ([`vehicle`]), oracles, and the ground-truth scoring ([`scoring`]).

pub mod dataset;
pub mod door_dataset;
pub mod flight;
pub mod generate;
pub mod geometry;
pub mod oracle;
pub mod osm;
pub mod render;
pub mod scoring;
pub mod vehicle;
pub mod witness;
pub mod world;
