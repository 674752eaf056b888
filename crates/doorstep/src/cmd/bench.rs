//! `doorstep bench`: run a whole suite of deliveries and report the figures of
//! `EVALUATION.md` (success rate per target, mean/std/median time).

use anyhow::{Context, Result};
use clap::Args;
use doorstep::episode::{EpisodeResult, EpisodeSpec, SegmenterKind, run_episode};
use doorstep::suites::{Suite, episodes};
use doorstep_core::DeliveryTarget;
use doorstep_sim::flight::FlightConfig;
use doorstep_sim::generate::{GeneratorParams, generate};
use doorstep_sim::scoring::LotRelation;
use indicatif::{ProgressBar, ProgressStyle};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::io::Write;
use std::path::PathBuf;
use std::sync::Arc;

/// Arguments of `doorstep bench`.
#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Which suite: paper-20 (the paper's experiment: one start over each
    /// house), empirical, edge80, osm, dev, fresh, tune, holdout, or
    /// seeds:A..B (the empirical layout on generator seeds A to B, both
    /// included); docs/EVALUATION.md defines each.
    #[arg(long, default_value = "empirical", value_parser = str::parse::<Suite>)]
    pub suite: Suite,
    /// Targets, comma-separated.
    #[arg(long, default_value = "front-paved,front-yard,back-yard")]
    pub targets: String,
    /// Which segmenter the autonomy sees through: the learned U-Net by default;
    /// `oracle` reads the simulator's ground-truth labels (reports say so).
    #[arg(long, value_enum, default_value_t = SegmenterKind::Unet)]
    pub segmenter: SegmenterKind,
    /// Fly the U-Net weights in this directory (what `doorstep train segmenter
    /// --out` wrote) instead of the shipped ones; reports name it `unet:DIR`.
    #[arg(long, value_name = "DIR")]
    pub segmenter_model: Option<std::path::PathBuf>,
    /// The front-door stage.
    #[command(flatten)]
    pub door: super::DoorArgs,
    /// No sensor noise, GPS error, drift or wind.
    #[arg(long)]
    pub noiseless: bool,
    /// Seed of the suite's starts and of every episode's noise.
    #[arg(long, default_value_t = 0)]
    pub suite_seed: u64,
    /// Run only the first N episodes (for a quick look).
    #[arg(long)]
    pub limit: Option<usize>,
    /// Run only these houses of the suite (comma-separated: generator seeds,
    /// or with `--suite osm` the house indices), e.g. to rerun its failures.
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<u64>,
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
    /// Output folder (results.jsonl, results.csv, summary.json; while the
    /// run is going, partial.jsonl holds the episodes finished so far).
    #[arg(long, default_value = "out/bench")]
    pub out: PathBuf,
}

/// The `doorstep deliver` command line that flies one episode of the suite
/// again, with its pictures, for a look at a failure.
fn reproduce_command(
    args: &BenchArgs,
    house: u64,
    target: DeliveryTarget,
    episode_seed: u64,
    offset: doorstep_core::Vec2,
    height_m: f32,
) -> String {
    let scene = match &args.osm {
        Some(p) => format!("--osm {} --house {house} --seed {house}", p.display()),
        None => format!("--seed {house}"),
    };
    // `{}` prints the shortest decimal that parses back to the same f32, so
    // the rerun starts exactly where the episode did (with three decimals a
    // fragile episode could come out differently).
    format!(
        "doorstep deliver {scene} --target {target} --start={},{} --height {} --episode-seed {episode_seed} --segmenter {}{}{}{}{}",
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

/// Runs `doorstep bench`.
pub fn run(args: &BenchArgs) -> Result<()> {
    let targets: Vec<DeliveryTarget> = args
        .targets
        .split(',')
        .map(|t| t.parse().map_err(anyhow::Error::from))
        .collect::<Result<_>>()
        .context("--targets")?;
    let osm_map = match (&args.osm, args.suite) {
        (Some(p), Suite::Osm) => Some(doorstep::scenes::load_map(p)?),
        (None, Suite::Osm) => anyhow::bail!("--suite osm needs --osm FILE (an .osm.pbf extract)"),
        (Some(_), _) => anyhow::bail!("--osm is only used by --suite osm"),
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
            anyhow::bail!(
                "--only {:?}: none of these houses is in the suite",
                args.only
            );
        }
    }
    if let Some(n) = args.limit {
        eps.truncate(n);
    }
    let mission = doorstep::episode::load_mission_config(args.mission_config.as_deref())?;
    if let Some(dir) = &args.segmenter_model {
        // Fail before the suite starts, not once per episode.
        anyhow::ensure!(
            args.segmenter == SegmenterKind::Unet,
            "--segmenter-model applies to the U-Net only, not --segmenter {}",
            args.segmenter.cli_name()
        );
        doorstep::episode::load_unet(Some(dir))?;
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("could not create {}", args.out.display()))?;
    let flight = if args.noiseless {
        FlightConfig::noiseless()
    } else {
        FlightConfig::default()
    };
    // Scenes are built once per house and shared by that house's episodes.
    let mut houses: Vec<u64> = eps.iter().map(|e| e.house_seed).collect();
    houses.dedup();
    let scenes: BTreeMap<u64, Arc<doorstep_sim::world::Scene>> = houses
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
    let label = |house: u64| match args.suite {
        Suite::Osm => format!("osm-{house}"),
        _ => format!("seed-{house}"),
    };

    let bar = ProgressBar::new(eps.len() as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} episodes  {elapsed} elapsed, ~{eta} left  {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let started = std::time::Instant::now();
    // Each finished episode is appended to partial.jsonl at once, so a run
    // stopped before its end keeps what it flew (in the order the episodes
    // finished); the complete, ordered results.jsonl replaces it at the end.
    let partial_path = args.out.join("partial.jsonl");
    let partial = std::sync::Mutex::new(
        std::fs::File::create(&partial_path)
            .with_context(|| format!("could not create {}", partial_path.display()))?,
    );
    let results: Vec<Result<(EpisodeResult, String)>> = eps
        .par_iter()
        .map(|ep| {
            let scene = scenes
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
            let repro = reproduce_command(
                args,
                ep.house_seed,
                ep.target,
                ep.episode_seed,
                offset,
                ep.start.height_m,
            );
            let spec = EpisodeSpec {
                scene,
                scene_label: label(ep.house_seed),
                seed: ep.episode_seed,
                target: ep.target,
                start_offset_m: offset,
                start_height_m: ep.start.height_m,
                start_yaw_rad: std::f32::consts::FRAC_PI_2,
                flight,
                mission: mission.clone(),
                method: doorstep::episode::Method::Doorstep,
                segmenter: args.segmenter,
                segmenter_model: args.segmenter_model.clone(),
                door_detector: args.door.door_detector,
                depth: args.door.depth,
                obstacle_after_photo: args.door.obstacle_after_photo,
            };
            let r = run_episode(&spec).map(|e| (e.result, repro));
            if let (Ok((result, _)), Ok(mut f)) = (&r, partial.lock())
                && let Ok(line) = serde_json::to_string(result)
            {
                // A failed write loses only the partial copy.
                let _ = writeln!(f, "{line}").and_then(|_| f.flush());
            }
            bar.inc(1);
            r
        })
        .collect();
    bar.finish_and_clear();
    let wall_s = started.elapsed().as_secs_f64();
    let (results, repros): (Vec<EpisodeResult>, Vec<String>) = results
        .into_iter()
        .collect::<Result<Vec<_>>>()?
        .into_iter()
        .unzip();

    let jsonl = args.out.join("results.jsonl");
    let mut f = std::fs::File::create(&jsonl)
        .with_context(|| format!("could not create {}", jsonl.display()))?;
    for r in &results {
        writeln!(f, "{}", serde_json::to_string(r)?)?;
    }
    drop(partial);
    // The complete results are written: the partial copy is no longer needed.
    let _ = std::fs::remove_file(&partial_path);
    let csv = args.out.join("results.csv");
    let mut c = std::fs::File::create(&csv)
        .with_context(|| format!("could not create {}", csv.display()))?;
    writeln!(
        c,
        "scene,target,segmenter,seed,success,time_s,lot,region,release_clearance_m,min_clearance_m,collision,roof_on_recipient,failure"
    )?;
    for r in &results {
        writeln!(
            c,
            "{},{},{},{},{},{:.2},{},{},{},{:.3},{},{},\"{}\"",
            r.scene,
            r.target,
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

    println!(
        "suite {}, segmenter {}{}, {} episodes in {:.0} s wall ({} threads)",
        args.suite,
        results.first().map(|r| r.segmenter.as_str()).unwrap_or("-"),
        if args.noiseless { ", noiseless" } else { "" },
        results.len(),
        wall_s,
        rayon::current_num_threads()
    );
    if results.first().is_some_and(|r| r.segmenter == "unet") {
        let built_in = doorstep_perception::segment::shipped_fingerprint();
        println!("segmenter weights built into this binary: fingerprint {built_in}");
        // A binary built before `train calibrate` rewrote the sidecar flies the
        // old one: say so when the files here differ.
        let here = std::path::Path::new("models/segmenter");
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
    println!(
        "{:<12} {:>8} {:>9} {:>8} {:>8} {:>8} {:>10} {:>10}",
        "target", "success", "rate", "mean s", "std s", "median", "collisions", "roof ok"
    );
    let mut summary = serde_json::Map::new();
    let needed_room_m = mission.descent.clearance_m;
    let mut no_room_lines = Vec::new();
    let mut failure_lines = Vec::new();
    let mut close_lines = Vec::new();
    for t in &targets {
        let rs: Vec<&EpisodeResult> = results.iter().filter(|r| r.target == *t).collect();
        let n = rs.len();
        let ok = rs.iter().filter(|r| r.success).count();
        let mut times: Vec<f64> = rs.iter().map(|r| r.time_s).collect();
        times.sort_by(f64::total_cmp);
        let mean = times.iter().sum::<f64>() / n.max(1) as f64;
        let std = (times.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n.max(1) as f64).sqrt();
        let median = times.get(n / 2).copied().unwrap_or(f64::NAN);
        let coll = rs.iter().filter(|r| r.collision).count();
        let roof_ok = rs
            .iter()
            .filter(|r| r.roof_lot == Some(LotRelation::Recipient))
            .count();
        println!(
            "{:<12} {:>4}/{:<3} {:>8.1}% {:>8.1} {:>8.1} {:>8.1} {:>10} {:>6}/{}",
            t.name(),
            ok,
            n,
            100.0 * ok as f64 / n.max(1) as f64,
            mean,
            std,
            median,
            coll,
            roof_ok,
            n
        );
        // Ground truth: episodes whose requested region has no spot with the
        // mission's clearance, where holding (no release) is the right outcome.
        let no_room: Vec<&&EpisodeResult> = rs
            .iter()
            .filter(|r| r.target_room_m.is_some_and(|m| m < needed_room_m))
            .collect();
        let held = no_room.iter().filter(|r| r.release_point.is_none()).count();
        let ok_with_room = ok - no_room.iter().filter(|r| r.success).count();
        // The two failures are not alike: a hold keeps the parcel and reports,
        // a wrong release leaves it somewhere it was not asked to go.
        let failed: Vec<&&EpisodeResult> = rs.iter().filter(|r| !r.success).collect();
        let wrong_releases = failed.iter().filter(|r| r.release_point.is_some()).count();
        let holds = failed.len() - wrong_releases;
        // Episodes of one house share its hard parts; counting houses shows
        // how many different places the failures come from.
        let houses: std::collections::BTreeSet<&str> =
            rs.iter().map(|r| r.scene.as_str()).collect();
        let failed_houses: std::collections::BTreeSet<&str> =
            failed.iter().map(|r| r.scene.as_str()).collect();
        // The scoring accepts a release 1.0 m from an obstacle; the mission
        // asks for `clearance_m` (2.5 m). Count the releases that broke the
        // mission's own rule by ground truth, scored successes included.
        let clearances: Vec<f32> = rs.iter().filter_map(|r| r.release_clearance_m).collect();
        let too_close = clearances.iter().filter(|&&c| c < needed_room_m).count();
        let closest = clearances.iter().copied().reduce(f32::min);
        // What those releases came closest to, most frequent first.
        let mut by_kind: std::collections::BTreeMap<&str, usize> = Default::default();
        for r in &rs {
            if let (Some(c), Some(k)) = (r.release_clearance_m, r.release_nearest)
                && c < needed_room_m
            {
                *by_kind.entry(k.name()).or_default() += 1;
            }
        }
        let mut kinds: Vec<(&str, usize)> = by_kind.into_iter().collect();
        kinds.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
        if let Some(closest) = closest {
            let what = if kinds.is_empty() {
                String::new()
            } else {
                let list: Vec<String> = kinds.iter().map(|(k, n)| format!("{k} {n}")).collect();
                format!(" (nearest: {})", list.join(", "))
            };
            close_lines.push(format!(
                "{:<12} releases under the mission's {needed_room_m} m from an obstacle (ground truth): {too_close} of {}{what}, the closest {closest:.2} m",
                t.name(),
                clearances.len(),
            ));
        }
        if !failed.is_empty() {
            failure_lines.push(format!(
                "{:<12} failures: {wrong_releases} released in the wrong place, {holds} held or aborted; from {} of {} houses ({})",
                t.name(),
                failed_houses.len(),
                houses.len(),
                failed_houses.iter().copied().collect::<Vec<_>>().join(", ")
            ));
        }
        summary.insert(
            t.name().into(),
            serde_json::json!({"episodes": n, "successes": ok, "mean_time_s": mean, "std_time_s": std,
                "median_time_s": median, "collisions": coll, "roof_on_recipient": roof_ok,
                "no_room": no_room.len(), "no_room_held": held,
                "successes_where_room": ok_with_room,
                "wrong_releases": wrong_releases, "holds": holds,
                "houses": houses.len(), "houses_with_a_failure": failed_houses,
                "releases": clearances.len(), "releases_under_mission_clearance": too_close,
                "closest_release_m": closest,
                "under_mission_clearance_nearest": kinds.iter().map(|(k, n)| (k.to_string(), serde_json::json!(n))).collect::<serde_json::Map<String, serde_json::Value>>()}),
        );
        if !no_room.is_empty() {
            no_room_lines.push(format!(
                "{:<12} {} of {n} have no spot {needed_room_m} m from everything in the region (ground truth): held in {held}, released in {}; {ok_with_room}/{} delivered where there is room",
                t.name(),
                no_room.len(),
                no_room.len() - held,
                n - no_room.len(),
            ));
        }
    }
    for line in failure_lines
        .iter()
        .chain(&close_lines)
        .chain(&no_room_lines)
    {
        println!("{line}");
    }
    for (r, repro) in results.iter().zip(&repros).filter(|(r, _)| !r.success) {
        println!(
            "  failed: {} {} seed {}: {}\n    rerun: {repro}",
            r.scene,
            r.target,
            r.seed,
            r.failure.as_deref().unwrap_or("?")
        );
    }
    let sum_path = args.out.join("summary.json");
    let doc = serde_json::json!({
        "suite": args.suite, "segmenter": results.first().map(|r| r.segmenter.clone()),
        "oracle_used": args.segmenter.is_oracle(), "noiseless": args.noiseless,
        "suite_seed": args.suite_seed, "episodes": results.len(), "wall_s": wall_s,
        "per_target": summary,
    });
    std::fs::write(&sum_path, serde_json::to_string_pretty(&doc)?)?;
    println!(
        "wrote {}, {}, {}",
        jsonl.display(),
        csv.display(),
        sum_path.display()
    );
    Ok(())
}
