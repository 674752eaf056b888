//! What a user chooses for an episode besides the scene and the seed: the
//! segmenter, the method that finds the front door, the door detector and
//! the depth, and the loaders of the files they come from.

use anyhow::{Context, Result};
use doorstep_autonomy::MissionConfig;
use doorstep_core::DeliveryTarget;
use doorstep_perception::UnetSegmenter;
use doorstep_perception::door::detector::LearnedDoorDetector;
use serde::{Deserialize, Serialize};

/// Which segmenter the autonomy sees through.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum SegmenterKind {
    /// The learned U-Net shipped with doorstep (`models/segmenter`, trained by
    /// `doorstep train segmenter`).
    Unet,
    /// Ground-truth labels from the simulator (an oracle: reports say so).
    Oracle,
    /// Ground truth corrupted by the paper's error modes (shadows, trees/grass).
    OracleNoisy,
}

impl SegmenterKind {
    /// Whether this reads ground truth.
    pub fn is_oracle(self) -> bool {
        matches!(self, SegmenterKind::Oracle | SegmenterKind::OracleNoisy)
    }

    /// The name `--segmenter` takes for this kind (`oracle-noisy`).
    pub fn cli_name(self) -> &'static str {
        match self {
            SegmenterKind::Unet => "unet",
            SegmenterKind::Oracle => "oracle",
            SegmenterKind::OracleNoisy => "oracle-noisy",
        }
    }
}

/// How the front door is found (EVALUATION.md, "Methods"). The yards and the
/// paved area are flown by doorstep's descent whatever the method.
#[derive(
    Debug,
    Clone,
    Copy,
    PartialEq,
    Eq,
    Hash,
    PartialOrd,
    Ord,
    Default,
    Serialize,
    Deserialize,
    clap::ValueEnum,
)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// The paper's method as built here: the descent nearest the door prior,
    /// the search, the route round the footprint.
    #[default]
    Doorstep,
    /// The paper's baseline: the descent at a random open spot in front of
    /// the house, then frontier exploration (Yamauchi 1997) until the door
    /// is found.
    Frontier,
    /// Knows the true drop point: the descent at the safe spot nearest it,
    /// the door's pose given at every look (an oracle: reports say so).
    Oracle,
}

impl Method {
    /// The name `--methods` takes and reports print.
    pub fn cli_name(self) -> &'static str {
        match self {
            Method::Doorstep => "doorstep",
            Method::Frontier => "frontier",
            Method::Oracle => "oracle",
        }
    }

    /// Whether the method flies `target`: frontier and the oracle are ways
    /// of finding a front door, so they fly only that target.
    pub fn flies(self, target: DeliveryTarget) -> bool {
        self == Method::Doorstep || target == DeliveryTarget::FrontDoor
    }
}

impl std::str::FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim() {
            "doorstep" => Ok(Method::Doorstep),
            "frontier" => Ok(Method::Frontier),
            "oracle" => Ok(Method::Oracle),
            other => Err(format!(
                "unknown method `{other}`: use doorstep, frontier or oracle"
            )),
        }
    }
}

/// Which door detector the front-door stage sees through.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum DoorDetectorKind {
    /// The simulator's truth: the box of every door seen whole in the left
    /// image, door or garage door (an oracle: reports say so).
    Oracle,
    /// The learned detector (`perception::door::detector`) on each front
    /// frame's left image, from [`door_detector_dir`].
    Learned,
}

impl DoorDetectorKind {
    /// The name `--door-detector` takes.
    pub fn cli_name(self) -> &'static str {
        match self {
            DoorDetectorKind::Oracle => "oracle",
            DoorDetectorKind::Learned => "learned",
        }
    }
}

/// Where the front-door stage's depth comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum DepthKind {
    /// Semi-global matching of the front stereo pair.
    #[default]
    Stereo,
    /// The renderer's true depth of the left view, for ablations (an
    /// oracle: reports say so).
    Oracle,
}

/// Reads a mission configuration (JSON, nested by phase or in the flat form
/// of earlier versions; missing fields take the paper's defaults), or the
/// defaults when `path` is `None`.
pub fn load_mission_config(path: Option<&std::path::Path>) -> Result<MissionConfig> {
    let Some(p) = path else {
        return Ok(MissionConfig::default());
    };
    let text =
        std::fs::read_to_string(p).with_context(|| format!("could not read {}", p.display()))?;
    MissionConfig::from_json(&text)
        .with_context(|| format!("{}: not a valid mission configuration", p.display()))
}

/// Where the learned door detector's files are: `models/door-detector`
/// under the working directory when it is there (a checkout's root),
/// otherwise the one in the source tree this binary was built from.
pub fn door_detector_dir() -> std::path::PathBuf {
    let here = std::path::PathBuf::from("models/door-detector");
    if here
        .join(doorstep_perception::door::detector::DETECTOR_SPEC_FILE)
        .exists()
    {
        here
    } else {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/door-detector")
    }
}

/// Loads the learned door detector from `dir`, or from [`door_detector_dir`].
pub fn load_door_detector(dir: Option<&std::path::Path>) -> Result<LearnedDoorDetector> {
    let dir = dir.map_or_else(door_detector_dir, std::path::Path::to_path_buf);
    LearnedDoorDetector::load(&dir)
        .with_context(|| format!("loading the learned door detector from {}", dir.display()))
}

/// Loads the U-Net the autonomy flies: `dir`'s weights, or the shipped ones.
/// Weights from a directory are named `unet:DIR` in every report, so results
/// flown through them are never mistaken for the shipped model's.
pub fn load_unet(dir: Option<&std::path::Path>) -> Result<UnetSegmenter> {
    match dir {
        None => UnetSegmenter::load_default()
            .context("loading the shipped segmenter (or run with --segmenter oracle)"),
        Some(d) => {
            let seg = UnetSegmenter::load(d).with_context(|| {
                format!(
                    "loading the segmenter in {} (a directory `doorstep train segmenter --out` wrote)",
                    d.display()
                )
            })?;
            Ok(seg.named(format!("unet:{}", d.display())))
        }
    }
}
