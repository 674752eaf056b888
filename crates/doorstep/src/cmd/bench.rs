//! `doorstep bench`: run a whole suite of deliveries and report the figures of
//! `EVALUATION.md` (success rate per target, mean/std/median time).

use anyhow::{Context, Result};
use clap::Args;
use doorstep::episode::{EpisodeResult, EpisodeSpec, SegmenterKind, run_episode};
use doorstep::suites::{Suite, episodes};
use doorstep_autonomy::MissionConfig;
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
    /// Which suite.
    #[arg(long, value_enum, default_value_t = Suite::Empirical)]
    pub suite: Suite,
    /// Targets, comma-separated.
    #[arg(long, default_value = "front-paved,front-yard,back-yard")]
    pub targets: String,
    /// Which segmenter the autonomy sees through.
    #[arg(long, value_enum, default_value_t = SegmenterKind::Oracle)]
    pub segmenter: SegmenterKind,
    /// No sensor noise, GPS error, drift or wind.
    #[arg(long)]
    pub noiseless: bool,
    /// Seed of the suite's starts and of every episode's noise.
    #[arg(long, default_value_t = 0)]
    pub suite_seed: u64,
    /// Run only the first N episodes (for a quick look).
    #[arg(long)]
    pub limit: Option<usize>,
    /// Output folder (results.jsonl, results.csv, summary.json).
    #[arg(long, default_value = "out/bench")]
    pub out: PathBuf,
}

/// Runs `doorstep bench`.
pub fn run(args: &BenchArgs) -> Result<()> {
    let targets: Vec<DeliveryTarget> = args
        .targets
        .split(',')
        .map(|t| t.parse().map_err(anyhow::Error::from))
        .collect::<Result<_>>()
        .context("--targets")?;
    let mut eps = episodes(args.suite, &targets, args.suite_seed);
    if let Some(n) = args.limit {
        eps.truncate(n);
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
        .map(|&s| (s, Arc::new(generate(s, &GeneratorParams::default()))))
        .collect();

    let bar = ProgressBar::new(eps.len() as u64);
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:40} {pos}/{len} episodes  {elapsed} elapsed, ~{eta} left  {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let started = std::time::Instant::now();
    let results: Vec<Result<EpisodeResult>> = eps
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
            let spec = EpisodeSpec {
                scene,
                scene_label: format!("seed-{}", ep.house_seed),
                seed: ep.episode_seed,
                target: ep.target,
                start_offset_m: ep.start.offset_m(front, side, half),
                start_height_m: ep.start.height_m,
                start_yaw_rad: std::f32::consts::FRAC_PI_2,
                flight,
                mission: MissionConfig::default(),
                segmenter: args.segmenter,
            };
            let r = run_episode(&spec).map(|e| e.result);
            bar.inc(1);
            r
        })
        .collect();
    bar.finish_and_clear();
    let wall_s = started.elapsed().as_secs_f64();
    let results: Vec<EpisodeResult> = results.into_iter().collect::<Result<_>>()?;

    let jsonl = args.out.join("results.jsonl");
    let mut f = std::fs::File::create(&jsonl)
        .with_context(|| format!("could not create {}", jsonl.display()))?;
    for r in &results {
        writeln!(f, "{}", serde_json::to_string(r)?)?;
    }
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
        "suite {:?}, segmenter {}{}, {} episodes in {:.0} s wall ({} threads)",
        args.suite,
        results.first().map(|r| r.segmenter.as_str()).unwrap_or("-"),
        if args.noiseless { ", noiseless" } else { "" },
        results.len(),
        wall_s,
        rayon::current_num_threads()
    );
    println!(
        "{:<12} {:>8} {:>9} {:>8} {:>8} {:>8} {:>10} {:>10}",
        "target", "success", "rate", "mean s", "std s", "median", "collisions", "roof ok"
    );
    let mut summary = serde_json::Map::new();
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
        summary.insert(
            t.name().into(),
            serde_json::json!({"episodes": n, "successes": ok, "mean_time_s": mean, "std_time_s": std,
                "median_time_s": median, "collisions": coll, "roof_on_recipient": roof_ok}),
        );
    }
    for r in results.iter().filter(|r| !r.success) {
        println!(
            "  failed: {} {} seed {}: {}",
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
