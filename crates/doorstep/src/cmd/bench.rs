//! `doorstep bench`: fly a whole suite of deliveries with one or more
//! methods and report the figures of `EVALUATION.md`; `--shard K/N` flies
//! one slice of it, and `bench merge` joins the slices (docs/campaigns.md).

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use doorstep::bench::log_pick::LogPick;
use doorstep::bench::shard::Shard;
use doorstep::bench::summary::{Summary, report_lines};
use doorstep::bench::{
    FlownConfig, REVISION, ReadLine, ResultLine, RunMeta, config_hash, fingerprint, write_run,
};
use doorstep::episode::{
    DepthKind, DoorDetectorKind, EpisodeSpec, Method, Recorder, SegmenterKind, run_episode_with,
};
use doorstep::suites::{Suite, SuiteEpisode, episodes};
use doorstep_autonomy::MissionConfig;
use doorstep_core::DeliveryTarget;
use doorstep_sim::flight::FlightConfig;
use doorstep_sim::generate::{GeneratorParams, generate};
use doorstep_sim::world::Scene;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// Arguments of `doorstep bench`.
#[derive(Args, Debug)]
#[command(args_conflicts_with_subcommands = true)]
pub struct BenchArgs {
    /// `merge`: join the folders of `--shard` runs.
    #[command(subcommand)]
    pub action: Option<BenchAction>,
    /// Which suite: paper-20 (the paper's experiment: one start over each
    /// house), empirical, edge80, osm, dev, fresh, tune, holdout, or
    /// seeds:A..B (the empirical layout on generator seeds A to B, both
    /// included); docs/EVALUATION.md defines each.
    #[arg(long, default_value = "empirical", value_parser = str::parse::<Suite>)]
    pub suite: Suite,
    /// Targets, comma-separated.
    #[arg(long, default_value = "front-paved,front-yard,back-yard")]
    pub targets: String,
    /// How the front door is found, comma-separated: every episode is flown
    /// by each, through the same simulator, segmenter and detector.
    /// Frontier and the oracle fly the front door only; their other targets
    /// are skipped.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "doorstep")]
    pub methods: Vec<Method>,
    /// Which segmenter the autonomy sees through: the learned U-Net by default;
    /// `oracle` reads the simulator's ground-truth labels (reports say so).
    #[arg(long, value_enum, default_value_t = SegmenterKind::Unet)]
    pub segmenter: SegmenterKind,
    /// Fly the U-Net weights in this directory (what `doorstep train segmenter
    /// --out` wrote) instead of the shipped ones; reports name it `unet:DIR`.
    #[arg(long, value_name = "DIR")]
    pub segmenter_model: Option<PathBuf>,
    /// The front-door stage.
    #[command(flatten)]
    pub door: super::DoorArgs,
    /// No sensor noise, GPS error, drift or wind.
    #[arg(long)]
    pub noiseless: bool,
    /// Seed of the suite's starts and of every episode's noise.
    #[arg(long, default_value_t = 0)]
    pub suite_seed: u64,
    /// Run only the first N episodes (for a quick look); each is flown by
    /// every method.
    #[arg(long)]
    pub limit: Option<usize>,
    /// Run only these houses of the suite (comma-separated: generator seeds,
    /// or with `--suite osm` the house indices), e.g. to rerun its failures.
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<u64>,
    /// Fly only slice K of N of the episodes (K from 1; every N-th episode
    /// from the K-th), for a campaign over several machines: `bench merge`
    /// joins the slices' folders. A shard draws no pictures.
    #[arg(long, value_name = "K/N", value_parser = str::parse::<Shard>)]
    pub shard: Option<Shard>,
    /// Write an MCAP log (as `deliver` writes delivery.mcap) for these
    /// flights, comma-separated: HOUSE, HOUSE:TARGET or HOUSE:TARGET:START
    /// (the house as --only names it, the start's index within the house,
    /// 0 the centre), e.g. `--log 101:front-door:0`; each method flying a
    /// picked episode writes `logs/SCENE-TARGET-startK-METHOD.mcap` under
    /// --out. The other flights keep no frames and cost nothing more.
    #[arg(long, value_delimiter = ',', value_name = "HOUSE[:TARGET[:START]]", value_parser = str::parse::<LogPick>)]
    pub log: Vec<LogPick>,
    /// The OpenStreetMap extract for `--suite osm`.
    #[arg(long)]
    pub osm: Option<PathBuf>,
    /// How many houses `--suite osm` draws from the extract.
    #[arg(long, default_value_t = 50)]
    pub houses: usize,
    /// Mission configuration for every episode (JSON; missing fields take the
    /// paper's defaults), e.g. to compare a planner setting across a suite.
    #[arg(long)]
    pub mission_config: Option<PathBuf>,
    /// Output folder (results.jsonl, results.csv, summary.json, the
    /// pictures; while the run is going, partial.jsonl holds the flights
    /// finished so far).
    #[arg(long, default_value = "out/bench")]
    pub out: PathBuf,
}

/// What `doorstep bench` does besides flying a suite.
#[derive(Subcommand, Debug)]
pub enum BenchAction {
    /// Join the folders of a campaign's `--shard` runs into the run they are
    /// slices of: the same results.jsonl, summary.json and pictures as one
    /// unsharded run (its wall-clock times apart).
    Merge(MergeArgs),
}

/// Arguments of `doorstep bench merge`.
#[derive(Args, Debug)]
pub struct MergeArgs {
    /// The shards' `--out` folders: all N slices of one run, in any order.
    #[arg(required = true, value_name = "DIR")]
    pub shards: Vec<PathBuf>,
    /// Where the merged run goes (not one of the shards' folders).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
}

/// One episode flown by one method.
struct Flight<'a> {
    /// The episode's place in the run's list.
    index: usize,
    episode: &'a SuiteEpisode,
    method: Method,
}

/// The `doorstep deliver` command line that flies one episode of the suite
/// again, with its pictures, for a look at a failure.
fn reproduce_command(
    args: &BenchArgs,
    house: u64,
    target: DeliveryTarget,
    method: Method,
    episode_seed: u64,
    offset: doorstep_core::Vec2,
    height_m: f32,
) -> String {
    let scene = match &args.osm {
        Some(p) => format!("--osm {} --house {house} --seed {house}", p.display()),
        None => format!("--seed {house}"),
    };
    let method = match method {
        Method::Doorstep => String::new(),
        m => format!(" --method {}", m.cli_name()),
    };
    // `{}` prints the shortest decimal that parses back to the same f32, so
    // the rerun starts exactly where the episode did (with three decimals a
    // fragile episode could come out differently).
    format!(
        "doorstep deliver {scene} --target {target}{method} --start={},{} --height {} --episode-seed {episode_seed} --segmenter {}{}{}{}{}",
        offset.x,
        offset.y,
        height_m,
        args.segmenter.cli_name(),
        args.segmenter_model
            .as_ref()
            .map(|p| format!(" --segmenter-model {}", p.display()))
            .unwrap_or_default(),
        if args.noiseless { " --noiseless" } else { "" },
        args.mission_config
            .as_ref()
            .map(|p| format!(" --mission-config {}", p.display()))
            .unwrap_or_default(),
        args.door.cli_flags()
    )
}

/// Runs `doorstep bench` or `doorstep bench merge`.
pub fn run(args: &BenchArgs) -> Result<()> {
    match &args.action {
        Some(BenchAction::Merge(m)) => merge(m),
        None => fly(args),
    }
}

/// The targets of `--targets`, each once, in the order given.
fn parse_targets(text: &str) -> Result<Vec<DeliveryTarget>> {
    let mut targets: Vec<DeliveryTarget> = Vec::new();
    for t in text.split(',') {
        let t: DeliveryTarget = t.parse().context("--targets")?;
        if !targets.contains(&t) {
            targets.push(t);
        }
    }
    Ok(targets)
}

/// The one note on the (method, target) pairs that are not flown, or an
/// error when nothing is left to fly.
fn skipped_pairs(methods: &[Method], targets: &[DeliveryTarget]) -> Result<Option<String>> {
    let mut skipped = Vec::new();
    for m in methods {
        let not: Vec<&str> = targets
            .iter()
            .filter(|t| !m.flies(**t))
            .map(|t| t.name())
            .collect();
        if !not.is_empty() {
            skipped.push(format!("{} on {}", m.cli_name(), not.join(", ")));
        }
    }
    if !methods.iter().any(|m| targets.iter().any(|t| m.flies(*t))) {
        bail!(
            "no method asked for flies these targets ({}): frontier and oracle find a front \
             door only; add front-door to --targets or doorstep to --methods",
            skipped.join("; ")
        );
    }
    Ok((!skipped.is_empty()).then(|| {
        format!(
            "note: not flown, as frontier and the oracle find a front door only: {}",
            skipped.join("; ")
        )
    }))
}

/// Flies the suite (or `--shard`'s slice of it) and writes its folder.
fn fly(args: &BenchArgs) -> Result<()> {
    let targets = parse_targets(&args.targets)?;
    let mut methods = args.methods.clone();
    methods.sort();
    methods.dedup();
    let skipped_note = skipped_pairs(&methods, &targets)?;
    let osm_map = match (&args.osm, args.suite) {
        (Some(p), Suite::Osm) => Some(doorstep::scenes::load_map(p)?),
        (None, Suite::Osm) => bail!("--suite osm needs --osm FILE (an .osm.pbf extract)"),
        (Some(_), _) => bail!("--osm is only used by --suite osm"),
        (None, _) => None,
    };
    let osm_houses = osm_map
        .as_ref()
        .map(|m| m.suite(args.houses, args.suite_seed))
        .unwrap_or_default();
    let mut eps = episodes(args.suite, &targets, args.suite_seed, &osm_houses);
    if !args.only.is_empty() {
        eps.retain(|e| args.only.contains(&e.house_seed));
        if eps.is_empty() {
            bail!(
                "--only {:?}: none of these houses is in the suite",
                args.only
            );
        }
    }
    if let Some(n) = args.limit {
        eps.truncate(n);
    }
    let mission = doorstep::episode::load_mission_config(args.mission_config.as_deref())?;
    let segmenter_weights = segmenter_weights(args)?;
    let flight = if args.noiseless {
        FlightConfig::noiseless()
    } else {
        FlightConfig::default()
    };
    let osm_extract = match &args.osm {
        Some(p) => {
            Some(fingerprint(&std::fs::read(p).with_context(|| {
                format!("could not read {}", p.display())
            })?))
        }
        None => None,
    };
    let hash = config_hash(&FlownConfig {
        mission: &mission,
        flight: &flight,
        segmenter: args.segmenter,
        segmenter_weights: segmenter_weights.clone(),
        door_detector: Some(args.door.door_detector),
        depth: args.door.depth,
        obstacle_after_photo: args.door.obstacle_after_photo,
        osm_extract,
    })?;
    let all: Vec<Flight> = eps
        .iter()
        .enumerate()
        .flat_map(|(index, episode)| {
            methods
                .iter()
                .filter(|m| m.flies(episode.target))
                .map(move |&method| Flight {
                    index,
                    episode,
                    method,
                })
        })
        .collect();
    if let Some(unmatched) = args.log.iter().find(|p| {
        !all.iter().any(|f| {
            p.takes(
                f.episode.house_seed,
                f.episode.target,
                f.episode.start.index,
            )
        })
    }) {
        bail!(
            "--log {}{}{}: no flight of this run is that episode (check the house against --only \
             and the suite, the target against --targets, the start against the suite's starts)",
            unmatched.house,
            unmatched
                .target
                .map(|t| format!(":{t}"))
                .unwrap_or_default(),
            unmatched.start.map(|k| format!(":{k}")).unwrap_or_default()
        );
    }
    let meta = RunMeta {
        suite: args.suite,
        suite_seed: args.suite_seed,
        targets: targets.clone(),
        methods: methods.clone(),
        only: args.only.clone(),
        limit: args.limit,
        osm_houses: (args.suite == Suite::Osm).then_some(args.houses),
        segmenter: args.segmenter,
        segmenter_weights,
        // As each flight's `oracle_used` counts them, and the oracle method.
        oracle_used: args.segmenter.is_oracle()
            || methods.contains(&Method::Oracle)
            || (targets.contains(&DeliveryTarget::FrontDoor)
                && (args.door.door_detector == DoorDetectorKind::Oracle
                    || args.door.depth == DepthKind::Oracle)),
        noiseless: args.noiseless,
        door_detector: Some(args.door.door_detector),
        depth: args.door.depth,
        mission_clearance_m: mission.descent.clearance_m,
        config_hash: hash.clone(),
        revision: REVISION.to_string(),
        run_episodes: eps.len(),
        run_flights: all.len(),
        shard: args.shard,
    };
    // The summary is computed from the run as its summary.json will say it,
    // as a merge reads it back, so that both come out alike to the bit.
    let meta: RunMeta = serde_json::from_str(&serde_json::to_string(&meta)?)
        .context("internal: the run's description does not read back")?;
    let flights: Vec<Flight> = all
        .into_iter()
        .filter(|f| args.shard.is_none_or(|s| s.takes(f.index)))
        .collect();
    if let Some(note) = skipped_note {
        println!("{note}");
    }
    if let Some(s) = args.shard
        && flights.is_empty()
    {
        println!(
            "note: shard {s} has no episodes (the run has {} for {} shards); it writes empty results",
            eps.len(),
            s.count()
        );
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("could not create {}", args.out.display()))?;
    // Scenes are built once per house and shared by that house's flights.
    let mut houses: Vec<u64> = flights.iter().map(|f| f.episode.house_seed).collect();
    houses.dedup();
    let scenes: BTreeMap<u64, Arc<Scene>> = houses
        .par_iter()
        .map(|&s| {
            let scene = match &osm_map {
                Some(map) => {
                    map.scene_for_house(doorstep_sim::osm::HouseKey::Index(s as usize), s)?
                }
                None => generate(s, &GeneratorParams::default()),
            };
            Ok((s, Arc::new(scene)))
        })
        .collect::<Result<_>>()?;
    let shared = Shared {
        args,
        scenes,
        mission,
        flight,
        config_hash: hash.clone(),
    };

    let bar = ProgressBar::new(flights.len() as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} flights  {elapsed} elapsed, ~{eta} left  {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let started = std::time::Instant::now();
    // Each finished flight is appended to partial.jsonl at once, so a run
    // stopped before its end keeps what it flew (in the order the flights
    // finished); the complete, ordered results.jsonl replaces it at the end.
    let partial_path = args.out.join("partial.jsonl");
    let partial = std::sync::Mutex::new(
        std::fs::File::create(&partial_path)
            .with_context(|| format!("could not create {}", partial_path.display()))?,
    );
    // Collected in the flights' order (suite order, then method), whatever
    // order they finish in; the first error stops the run.
    let logs = std::sync::Mutex::new(Vec::new());
    let lines: Vec<ReadLine> = flights
        .par_iter()
        .map(|f| {
            let (text, log) = fly_one(&shared, f)?;
            if let Some(log) = log {
                logs.lock()
                    .unwrap_or_else(std::sync::PoisonError::into_inner)
                    .push(log);
            }
            if let Ok(mut p) = partial.lock() {
                // A failed write loses only the partial copy.
                let _ = writeln!(p, "{text}").and_then(|_| p.flush());
            }
            bar.inc(1);
            // Read back, as a merge reads it from the shard's file.
            ReadLine::parse(text, "internal: a result just written")
        })
        .collect::<Result<_>>()?;
    bar.finish_and_clear();
    let wall_s = started.elapsed().as_secs_f64();
    drop(partial);

    let (summary, pictures) = write_run(&args.out, &meta, &lines, wall_s)?;
    // The complete results are written: the partial copy is no longer needed.
    let _ = std::fs::remove_file(&partial_path);
    println!(
        "suite {}{}, segmenter {}{}, {} flights in {:.0} s wall ({} threads), revision {REVISION}, config {hash}",
        args.suite,
        args.shard
            .map(|s| format!(" shard {s}"))
            .unwrap_or_default(),
        args.segmenter.cli_name(),
        if args.noiseless { ", noiseless" } else { "" },
        lines.len(),
        wall_s,
        rayon::current_num_threads()
    );
    if args.segmenter == SegmenterKind::Unet && args.segmenter_model.is_none() {
        let built_in = doorstep_perception::segment::shipped_fingerprint();
        println!("segmenter weights built into this binary: fingerprint {built_in}");
        // A binary built before `train calibrate` rewrote the sidecar flies the
        // old one: say so when the files here differ.
        let here = Path::new("models/segmenter");
        if let Some(on_disk) = doorstep_perception::segment::dir_fingerprint(here)
            && on_disk != built_in
        {
            eprintln!(
                "note: models/segmenter/ here (fingerprint {on_disk}) differs from the weights \
                 built into this binary; rebuild (`cargo build --release`) to fly it, or pass \
                 --segmenter-model models/segmenter"
            );
        }
    }
    let mut logs = logs
        .into_inner()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    logs.sort();
    let mut written = pictures;
    written.extend(logs);
    print_report(&summary, &lines, &args.out, &written);
    Ok(())
}

/// What every flight of a run shares.
struct Shared<'a> {
    args: &'a BenchArgs,
    /// The houses' scenes, built once each.
    scenes: BTreeMap<u64, Arc<Scene>>,
    mission: MissionConfig,
    flight: FlightConfig,
    config_hash: String,
}

/// Flies one episode with one method; returns its results line as text,
/// and the log written when `--log` picked it.
fn fly_one(shared: &Shared<'_>, f: &Flight<'_>) -> Result<(String, Option<PathBuf>)> {
    let (args, ep) = (shared.args, f.episode);
    let scene = shared
        .scenes
        .get(&ep.house_seed)
        .context("internal: scene not built")?
        .clone();
    let recipient = scene.recipient();
    let (front, side) = scene
        .house_axes(recipient)
        .context("the recipient's house has no axes")?;
    let half = scene
        .house_half_size(recipient)
        .context("the recipient's house has no size")?;
    let offset = ep.start.offset_m(front, side, half);
    let rerun = reproduce_command(
        args,
        ep.house_seed,
        ep.target,
        f.method,
        ep.episode_seed,
        offset,
        ep.start.height_m,
    );
    let spec = EpisodeSpec {
        scene,
        scene_label: match args.suite {
            Suite::Osm => format!("osm-{}", ep.house_seed),
            _ => format!("seed-{}", ep.house_seed),
        },
        seed: ep.episode_seed,
        target: ep.target,
        start_offset_m: offset,
        start_height_m: ep.start.height_m,
        start_yaw_rad: std::f32::consts::FRAC_PI_2,
        flight: shared.flight,
        mission: shared.mission.clone(),
        method: f.method,
        segmenter: args.segmenter,
        segmenter_model: args.segmenter_model.clone(),
        door_detector: Some(args.door.door_detector),
        depth: args.door.depth,
        obstacle_after_photo: args.door.obstacle_after_photo,
    };
    let logged = args
        .log
        .iter()
        .any(|p| p.takes(ep.house_seed, ep.target, ep.start.index));
    let recorder = if logged { Recorder::On } else { Recorder::Off };
    let episode = run_episode_with(&spec, recorder).with_context(|| {
        format!(
            "{} {} start {} flown by the {} method failed to run (rerun: {rerun})",
            spec.scene_label,
            ep.target,
            ep.start.index,
            f.method.cli_name()
        )
    })?;
    let log = if logged {
        let dir = args.out.join("logs");
        std::fs::create_dir_all(&dir)
            .with_context(|| format!("could not create {}", dir.display()))?;
        let path = dir.join(format!(
            "{}-{}-start{}-{}.mcap",
            spec.scene_label,
            ep.target,
            ep.start.index,
            f.method.cli_name()
        ));
        doorstep::mcap_log::write::write_log(&path, &episode, &spec)?;
        Some(path)
    } else {
        None
    };
    let line = ResultLine {
        episode_index: f.index,
        result: episode.result,
        rerun,
        config_hash: shared.config_hash.clone(),
        revision: REVISION.to_string(),
    };
    let text = serde_json::to_string(&line).context("internal: a result as JSON")?;
    Ok((text, log))
}

/// The fingerprint of the U-Net weights the run flies (`None` for the
/// oracles), after checking that a `--segmenter-model` loads.
fn segmenter_weights(args: &BenchArgs) -> Result<Option<String>> {
    match (&args.segmenter_model, args.segmenter) {
        (Some(dir), SegmenterKind::Unet) => {
            // Fail before the suite starts, not once per episode.
            doorstep::episode::load_unet(Some(dir))?;
            Ok(doorstep_perception::segment::dir_fingerprint(dir))
        }
        (Some(_), other) => bail!(
            "--segmenter-model applies to the U-Net only, not --segmenter {}",
            other.cli_name()
        ),
        (None, SegmenterKind::Unet) => {
            Ok(Some(doorstep_perception::segment::shipped_fingerprint()))
        }
        (None, _) => Ok(None),
    }
}

/// Prints the summary's table and notes, each failure with its rerun line,
/// and what was written.
fn print_report(summary: &Summary, lines: &[ReadLine], out: &Path, pictures: &[PathBuf]) {
    for line in report_lines(summary) {
        println!("{line}");
    }
    for l in lines.iter().filter(|l| !l.line.result.success) {
        let r = &l.line.result;
        println!(
            "  failed: {} {} {} seed {}: {}\n    rerun: {}",
            r.method,
            r.scene,
            r.target,
            r.seed,
            r.failure.as_deref().unwrap_or("?"),
            l.line.rerun
        );
    }
    let mut written: Vec<String> = [
        doorstep::bench::RESULTS_FILE,
        doorstep::bench::CSV_FILE,
        doorstep::bench::SUMMARY_FILE,
    ]
    .iter()
    .map(|f| out.join(f).display().to_string())
    .collect();
    written.extend(pictures.iter().map(|p| p.display().to_string()));
    println!("wrote {}", written.join(", "));
}

/// Runs `doorstep bench merge`.
fn merge(args: &MergeArgs) -> Result<()> {
    // Writing into a shard's folder would replace the results being merged.
    let out = std::fs::canonicalize(&args.out).ok();
    if let Some(clash) = args
        .shards
        .iter()
        .find(|d| out.is_some() && std::fs::canonicalize(d).ok() == out)
    {
        bail!(
            "--out {} is one of the shards' folders ({}): give the merge a folder of its own",
            args.out.display(),
            clash.display()
        );
    }
    let merged = doorstep::bench::merge::merge(&args.shards)?;
    let (summary, pictures) = write_run(&args.out, &merged.run, &merged.lines, merged.wall_s)?;
    println!(
        "merged {} shards of suite {}: {} flights ({:.0} s wall in all), revision {}, config {}",
        args.shards.len(),
        merged.run.suite,
        merged.lines.len(),
        merged.wall_s,
        merged.run.revision,
        merged.run.config_hash
    );
    print_report(&summary, &merged.lines, &args.out, &pictures);
    Ok(())
}
