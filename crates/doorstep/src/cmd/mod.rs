//! The subcommands, one file each.

pub mod bench;
pub mod dataset;
pub mod deliver;
pub mod detect_door;
pub mod eval;
pub mod osm;
pub mod scene;
pub mod segment;
pub mod stereo;
pub mod train;

use doorstep::episode::{DepthKind, DoorDetectorKind};

/// The front-door stage's options, shared by `deliver` and `bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct DoorArgs {
    /// The front door's detector (`--target front-door` needs one): `oracle`
    /// reads the simulator's truth (reports say so); `learned` runs the
    /// trained detector in models/door-detector on the left image.
    #[arg(long, value_enum)]
    pub door_detector: Option<DoorDetectorKind>,
    /// The front-door stage's depth: `stereo` (semi-global matching of the
    /// front pair) or `oracle` (the renderer's true depth, for ablations).
    #[arg(long, value_enum, default_value = "stereo")]
    pub depth: DepthKind,
    /// Put a tall shrub on the way to the front door once the drone is
    /// down, after the aerial images (something only stereo can see).
    #[arg(long)]
    pub obstacle_after_photo: bool,
}

impl DoorArgs {
    /// The same options as `deliver` flags (empty for the defaults), for
    /// the rerun lines.
    pub fn cli_flags(&self) -> String {
        let mut out = String::new();
        if let Some(d) = self.door_detector {
            out.push_str(&format!(" --door-detector {}", d.cli_name()));
        }
        if self.depth == DepthKind::Oracle {
            out.push_str(" --depth oracle");
        }
        if self.obstacle_after_photo {
            out.push_str(" --obstacle-after-photo");
        }
        out
    }
}
