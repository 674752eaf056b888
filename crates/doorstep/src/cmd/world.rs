//! The flags that define a flight's world, shared by `deliver` and
//! `sim-vehicle` (the two ends of a MAVLink run must build the same one).

use anyhow::{Context, Result};
use clap::Args;
use doorstep::scenes::{SceneSource, parse_xy};
use doorstep_core::Vec2;
use doorstep_mavlink::Pacing;
use doorstep_sim::flight::FlightConfig;
use doorstep_sim::world::Scene;
use std::path::PathBuf;

/// The scene, the start and the flight's errors.
#[derive(Args, Debug, Clone)]
pub struct WorldArgs {
    /// Generator seed of the neighborhood. Default: the built-in default house.
    #[arg(long, conflicts_with = "scene")]
    pub seed: Option<u64>,
    /// A scene file (JSON) instead of a seed.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// An OpenStreetMap extract (.osm.pbf): simulate one of its real houses
    /// (pick it with --house or --near; --seed seeds what OSM does not say).
    #[arg(long)]
    pub osm: Option<PathBuf>,
    /// With --osm: the house index from `doorstep osm list`, or way/ID.
    #[arg(long)]
    pub house: Option<String>,
    /// With --osm: the usable house nearest LAT,LON (degrees).
    #[arg(long, value_name = "LAT,LON", allow_hyphen_values = true)]
    pub near: Option<String>,
    /// Start height above the ground (m), 5-60; the paper uses 20-30 m.
    #[arg(long, default_value_t = 25.0)]
    pub height: f32,
    /// GPS start relative to the recipient's house centre, `X,Y` (m, east,
    /// north), at most 300 m from it.
    #[arg(long, default_value = "0,0", allow_hyphen_values = true)]
    pub start: String,
    /// Start yaw (deg, counter-clockwise from east; any finite angle). 90 =
    /// north-up images.
    #[arg(long, default_value_t = 90.0, allow_hyphen_values = true)]
    pub yaw: f32,
    /// Episode seed (sensor noise, wind). Default: the scene seed, or 0.
    #[arg(long)]
    pub episode_seed: Option<u64>,
    /// Wind drift over a 20 m descent (m), 0-10; the paper cites up to 2 m.
    #[arg(long, default_value_t = 1.0)]
    pub wind: f32,
    /// No sensor noise, GPS error, drift or wind.
    #[arg(long)]
    pub noiseless: bool,
}

/// A flight's world, as the flags define it.
pub struct World {
    /// The scene.
    pub scene: Scene,
    /// Its name in reports.
    pub label: String,
    /// The episode seed.
    pub seed: u64,
    /// GPS start relative to the house centre (m).
    pub start_offset_m: Vec2,
    /// Start height (m).
    pub start_height_m: f32,
    /// Start yaw (rad).
    pub start_yaw_rad: f32,
    /// Sensors, errors and vehicle.
    pub flight: FlightConfig,
}

impl WorldArgs {
    /// Loads the scene and reads the start and the flight configuration.
    pub fn load(&self) -> Result<World> {
        let source = SceneSource::from_cli(
            self.seed,
            self.scene.as_deref(),
            self.osm.as_deref(),
            self.house.as_deref(),
            self.near.as_deref(),
        )?;
        let scene = source.load()?;
        let (sx, sy) = parse_xy(&self.start).context("--start")?;
        let mut flight = if self.noiseless {
            FlightConfig::noiseless()
        } else {
            FlightConfig::default()
        };
        if !self.noiseless {
            flight.wind_drift_m = self.wind;
        }
        let seed = self.episode_seed.unwrap_or(match source {
            SceneSource::Seed(s) => s,
            SceneSource::File(_) => 0,
            SceneSource::Osm { seed, .. } => seed,
        });
        Ok(World {
            scene,
            label: source.label(),
            seed,
            start_offset_m: Vec2::new(sx, sy),
            start_height_m: self.height,
            start_yaw_rad: self.yaw.to_radians(),
            flight,
        })
    }
}

/// `--pacing`: how simulated time crosses a MAVLink link.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PacingArg {
    /// One simulation step per exchange: reproducible, as fast as both ends go.
    Lockstep,
    /// One step per control period of wall time, as a real autopilot runs.
    RealTime,
}

impl From<PacingArg> for Pacing {
    fn from(p: PacingArg) -> Self {
        match p {
            PacingArg::Lockstep => Pacing::Lockstep,
            PacingArg::RealTime => Pacing::RealTime,
        }
    }
}
