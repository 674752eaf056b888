//! What `doorstep bench` writes, and the one path from results to figures
//! shared by a whole run, each shard of a campaign and their merge.
//!
//! A run's folder holds `results.jsonl` (one [`ResultLine`] per flight: an
//! episode flown by one method), `results.csv` (the same, flat),
//! `summary.json` (a [`summary::Summary`]: the run's [`RunMeta`] and its
//! figures per method and target) and, for a whole run or a merge, the
//! pictures of [`plots`]. [`write_run`] writes all of them from the lines'
//! text, so a merge, which reads the shards' lines, writes byte for byte what
//! the whole run wrote, wall-clock times apart.

pub mod log_pick;
pub mod merge;
pub mod plots;
pub mod shard;
pub mod summary;
#[cfg(test)]
mod test_data;

use crate::episode::{DepthKind, DoorDetectorKind, EpisodeResult, Method, SegmenterKind};
use crate::suites::Suite;
use anyhow::{Context, Result};
use doorstep_autonomy::MissionConfig;
use doorstep_core::DeliveryTarget;
use doorstep_sim::flight::FlightConfig;
use doorstep_sim::scoring::LotRelation;
use serde::{Deserialize, Serialize};
use shard::Shard;
use std::io::Write;
use std::path::Path;

/// The git revision this binary was built from (`git rev-parse --short
/// HEAD` at build time), or "unknown" when it was built without git.
pub const REVISION: &str = match option_env!("DOORSTEP_GIT_REVISION") {
    Some(r) => r,
    None => "unknown",
};

/// The results file of a run.
pub const RESULTS_FILE: &str = "results.jsonl";
/// The summary file of a run.
pub const SUMMARY_FILE: &str = "summary.json";
/// The flat copy of the results.
pub const CSV_FILE: &str = "results.csv";

/// Everything that decides how each episode is flown, whatever its house,
/// start or method: what [`config_hash`] hashes.
#[derive(Debug, Serialize)]
pub struct FlownConfig<'a> {
    /// The mission's parameters, defaults filled in.
    pub mission: &'a MissionConfig,
    /// Sensors, noise and vehicle.
    pub flight: &'a FlightConfig,
    /// The segmenter (`unet`, `oracle`, `oracle-noisy`).
    pub segmenter: SegmenterKind,
    /// The U-Net's weights' fingerprint, when the U-Net flies.
    pub segmenter_weights: Option<String>,
    /// The front-door stage's detector.
    pub door_detector: Option<DoorDetectorKind>,
    /// The front-door stage's depth.
    pub depth: DepthKind,
    /// Whether a shrub is put on the way after the aerial images.
    pub obstacle_after_photo: bool,
    /// The OpenStreetMap extract's fingerprint, for `--suite osm`.
    pub osm_extract: Option<String>,
}

/// 64-bit FNV-1a of `bytes`, as 16 hex digits: stable across Rust versions
/// and machines, which `std`'s hashers do not promise.
pub fn fingerprint(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The config hash of a run: the [`fingerprint`] of `config` as JSON. Two
/// runs with the same hash fly every episode alike; a mission file given by
/// another path but with the same settings hashes the same.
pub fn config_hash(config: &FlownConfig<'_>) -> Result<String> {
    // Through `Value`, whose objects keep their keys sorted, so that the text
    // does not depend on the order the structs declare their fields in.
    let value =
        serde_json::to_value(config).context("internal: the run's configuration as JSON")?;
    Ok(fingerprint(value.to_string().as_bytes()))
}

/// What defines a run besides its results: the same in every shard of a
/// campaign but [`RunMeta::shard`], which `bench merge` checks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunMeta {
    /// The suite.
    pub suite: Suite,
    /// Seed of the suite's starts and of every episode's noise.
    pub suite_seed: u64,
    /// The targets asked for, in the order given.
    pub targets: Vec<DeliveryTarget>,
    /// The methods asked for (doorstep, frontier, oracle order).
    pub methods: Vec<Method>,
    /// `--only`: the houses kept (empty: all).
    pub only: Vec<u64>,
    /// `--limit`: the first episodes kept.
    pub limit: Option<usize>,
    /// With `--suite osm`: how many houses were drawn from the extract.
    pub osm_houses: Option<usize>,
    /// The segmenter (`unet`, `oracle`, `oracle-noisy`).
    pub segmenter: SegmenterKind,
    /// The U-Net's weights' fingerprint, when the U-Net flies.
    pub segmenter_weights: Option<String>,
    /// Whether any oracle flies: the segmenter, the front door's detector
    /// or depth, or the oracle method.
    pub oracle_used: bool,
    /// No sensor noise, GPS error, drift or wind.
    pub noiseless: bool,
    /// The front-door stage's detector.
    pub door_detector: Option<DoorDetectorKind>,
    /// The front-door stage's depth.
    pub depth: DepthKind,
    /// The clearance the mission asks of a spot (m), against which releases
    /// are measured by ground truth.
    pub mission_clearance_m: f32,
    /// [`config_hash`] of the run.
    pub config_hash: String,
    /// [`REVISION`] of the binary that flew it.
    pub revision: String,
    /// Episodes of the whole run, all shards together.
    pub run_episodes: usize,
    /// Flights (an episode flown by one method) of the whole run.
    pub run_flights: usize,
    /// The slice this folder holds, `None` for a whole run or a merge.
    pub shard: Option<Shard>,
}

/// One line of `results.jsonl`: the `deliver --json` object of one flight
/// and where it belongs in the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResultLine {
    /// The episode's place in the run's list (suite order, from 0), the same
    /// in a shard as in the whole run; its methods share it.
    pub episode_index: usize,
    /// The flight, as `deliver --json` prints it.
    #[serde(flatten)]
    pub result: EpisodeResult,
    /// The `doorstep deliver` command that flies it again, with pictures.
    pub rerun: String,
    /// [`RunMeta::config_hash`].
    pub config_hash: String,
    /// [`RunMeta::revision`].
    pub revision: String,
}

/// A line of `results.jsonl` as written, and what it says.
#[derive(Debug, Clone)]
pub struct ReadLine {
    /// The text, copied unchanged into a merge.
    pub text: String,
    /// The text parsed.
    pub line: ResultLine,
}

impl ReadLine {
    /// Parses one line of `results.jsonl`; `place` names it in errors.
    pub fn parse(text: String, place: &str) -> Result<Self> {
        let line = serde_json::from_str(&text).with_context(|| {
            format!("{place} is not a result line of `doorstep bench` (from another version?)")
        })?;
        Ok(ReadLine { text, line })
    }
}

/// Reads `dir/results.jsonl`.
pub fn read_results(dir: &Path) -> Result<Vec<ReadLine>> {
    let path = dir.join(RESULTS_FILE);
    let text = std::fs::read_to_string(&path).with_context(|| {
        format!(
            "could not read {}: is {} a finished `doorstep bench` folder?",
            path.display(),
            dir.display()
        )
    })?;
    text.lines()
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(i, l)| ReadLine::parse(l.to_string(), &format!("{} line {}", path.display(), i + 1)))
        .collect()
}

/// Writes a run's folder from its lines in the run's order: results.jsonl,
/// results.csv, summary.json, and, for a whole run (not a shard), the
/// pictures. Returns the summary and the pictures' paths.
pub fn write_run(
    dir: &Path,
    meta: &RunMeta,
    lines: &[ReadLine],
    wall_s: f64,
) -> Result<(summary::Summary, Vec<std::path::PathBuf>)> {
    std::fs::create_dir_all(dir).with_context(|| format!("could not create {}", dir.display()))?;
    let jsonl = dir.join(RESULTS_FILE);
    let mut text = String::new();
    for l in lines {
        text.push_str(&l.text);
        text.push('\n');
    }
    std::fs::write(&jsonl, text).with_context(|| format!("could not write {}", jsonl.display()))?;
    let results: Vec<&EpisodeResult> = lines.iter().map(|l| &l.line.result).collect();
    write_csv(&dir.join(CSV_FILE), &results)?;
    let summary = summary::summarize(meta, &results, wall_s);
    let sum_path = dir.join(SUMMARY_FILE);
    let doc = serde_json::to_string_pretty(&summary).context("internal: the summary as JSON")?;
    std::fs::write(&sum_path, doc + "\n")
        .with_context(|| format!("could not write {}", sum_path.display()))?;
    // A shard's pictures would show a slice of the houses: the merge draws
    // the campaign's.
    let pictures = match meta.shard {
        Some(_) => Vec::new(),
        None => plots::draw_all(dir, meta, &results)?,
    };
    Ok((summary, pictures))
}

/// The results as CSV, one row per flight.
fn write_csv(path: &Path, results: &[&EpisodeResult]) -> Result<()> {
    let mut c = std::io::BufWriter::new(
        std::fs::File::create(path)
            .with_context(|| format!("could not create {}", path.display()))?,
    );
    writeln!(
        c,
        "scene,target,method,segmenter,seed,success,time_s,lot,region,release_clearance_m,min_clearance_m,collision,roof_on_recipient,failure"
    )?;
    for r in results {
        writeln!(
            c,
            "{},{},{},{},{},{},{:.2},{},{},{},{:.3},{},{},\"{}\"",
            r.scene,
            r.target,
            r.method,
            r.segmenter,
            r.seed,
            r.success,
            r.time_s,
            r.lot.map(|l| format!("{l:?}")).unwrap_or_default(),
            r.region.map(|g| format!("{g:?}")).unwrap_or_default(),
            r.release_clearance_m
                .map(|x| format!("{x:.3}"))
                .unwrap_or_default(),
            r.min_clearance_m,
            r.collision,
            r.roof_lot
                .map(|l| (l == LotRelation::Recipient).to_string())
                .unwrap_or_default(),
            r.failure.clone().unwrap_or_default().replace('"', "'"),
        )?;
    }
    c.flush()
        .with_context(|| format!("could not write {}", path.display()))
}
