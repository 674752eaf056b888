//! `doorstep train segmenter`: train the aerial U-Net from scratch.

use anyhow::Context;
use clap::{Args, Subcommand};
use doorstep_perception::data::Dataset;
use doorstep_perception::train::{TrainConfig, train_on_dataset};
use std::path::PathBuf;

/// Arguments of `doorstep train`.
#[derive(Args, Debug)]
pub struct TrainArgs {
    /// What to train.
    #[command(subcommand)]
    pub what: TrainWhat,
}

/// The trainable models.
#[derive(Subcommand, Debug)]
pub enum TrainWhat {
    /// The aerial segmentation U-Net (reads a `doorstep dataset aerial` directory).
    Segmenter(TrainSegmenterArgs),
}

/// Arguments of `doorstep train segmenter`.
#[derive(Args, Debug)]
pub struct TrainSegmenterArgs {
    /// Dataset directory (with `manifest.json`).
    #[arg(long, default_value = "data/aerial")]
    pub data: PathBuf,
    /// Where the best weights, the last checkpoint, history and curves go.
    #[arg(long, default_value = "models/segmenter")]
    pub out: PathBuf,
    /// A JSON `TrainConfig` (fields left out keep their defaults); flags override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Optimiser steps.
    #[arg(long)]
    pub steps: Option<usize>,
    /// Crops per step.
    #[arg(long)]
    pub batch_size: Option<usize>,
    /// Peak learning rate.
    #[arg(long)]
    pub lr: Option<f64>,
    /// Base seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Stop (after a final validation) once this many minutes have passed.
    #[arg(long)]
    pub time_budget_min: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print the effective configuration and exit.
    #[arg(long)]
    pub print_config: bool,
}

/// Sets the size of the global rayon pool (burn's CPU backend and the renderer use it).
pub fn set_threads(threads: Option<usize>) -> anyhow::Result<()> {
    if let Some(n) = threads {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build_global()
            .context("setting the number of threads")?;
    }
    Ok(())
}

/// Runs `doorstep train`.
pub fn run(args: &TrainArgs) -> anyhow::Result<()> {
    match &args.what {
        TrainWhat::Segmenter(a) => run_segmenter(a),
    }
}

fn run_segmenter(a: &TrainSegmenterArgs) -> anyhow::Result<()> {
    let mut cfg = match &a.config {
        Some(p) => {
            let text =
                std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            serde_json::from_str::<TrainConfig>(&text)
                .with_context(|| format!("parsing {}", p.display()))?
        }
        None => TrainConfig::default(),
    };
    if let Some(v) = a.steps {
        cfg.steps = v;
    }
    if let Some(v) = a.batch_size {
        cfg.batch_size = v;
    }
    if let Some(v) = a.lr {
        cfg.learning_rate = v;
    }
    if let Some(v) = a.seed {
        cfg.seed = v;
    }
    if let Some(v) = a.time_budget_min {
        cfg.time_budget_s = Some(v * 60.0);
    }
    cfg.validate()?;
    if a.print_config {
        println!("{}", serde_json::to_string_pretty(&cfg)?);
        return Ok(());
    }
    set_threads(a.threads)?;
    let dataset = Dataset::open(&a.data)
        .context("opening the training data (make it with `doorstep dataset aerial`)")?;
    let command: Vec<String> = std::env::args().collect();
    let provenance = format!("trained by `{}`", command.join(" "));
    eprintln!(
        "training on {} images ({} val) for {} steps of {} crops of {} px; output in {}",
        dataset.infos(doorstep_core::dataset::Split::Train).len(),
        dataset.infos(doorstep_core::dataset::Split::Val).len(),
        cfg.steps,
        cfg.batch_size,
        cfg.crop_px,
        a.out.display()
    );
    let report = train_on_dataset(&dataset, &cfg, &a.out, &provenance, true)?;
    println!(
        "done: {} steps in {:.1} min; best validation mean IoU {:.4} at step {}; weights in {}",
        report.steps_done,
        report.elapsed_s / 60.0,
        report.best_val_mean_iou,
        report.best_step,
        a.out.display()
    );
    Ok(())
}
