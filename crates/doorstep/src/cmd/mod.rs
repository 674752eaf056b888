//! The subcommands, one file each.

pub mod bench;
pub mod dataset;
pub mod deliver;
pub mod detect_door;
pub mod eval;
pub mod mcap;
pub mod osm;
pub mod scene;
pub mod segment;
pub mod sim_vehicle;
pub mod stereo;
pub mod train;
pub mod world;

use doorstep::episode::{DepthKind, DoorDetectorKind};

/// The front-door stage's options, shared by `deliver` and `bench`.
#[derive(Debug, Clone, clap::Args)]
pub struct DoorArgs {
    /// The front door's detector: `learned` (the default) runs the trained
    /// detector in models/door-detector on the left image; `oracle` reads
    /// the simulator's truth, for ablations (reports say so).
    #[arg(long, value_enum, default_value = "learned")]
    pub door_detector: DoorDetectorKind,
    /// The front-door stage's depth: `stereo` (semi-global matching of the
    /// front pair) or `oracle` (the renderer's true depth, for ablations).
    #[arg(long, value_enum, default_value = "stereo")]
    pub depth: DepthKind,
    /// Put a shrub (1.2 m) on the way to the front door once the drone is
    /// down, after the aerial images (something only stereo can see).
    #[arg(long)]
    pub obstacle_after_photo: bool,
}

impl DoorArgs {
    /// The same options as `deliver` flags (empty for the defaults), for
    /// the rerun lines.
    pub fn cli_flags(&self) -> String {
        let mut out = String::new();
        if self.door_detector != DoorDetectorKind::Learned {
            out.push_str(&format!(
                " --door-detector {}",
                self.door_detector.cli_name()
            ));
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
