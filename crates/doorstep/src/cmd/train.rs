//! `doorstep train segmenter`: train the aerial U-Net from scratch.

use anyhow::Context;
use clap::{Args, Subcommand};
use doorstep_core::AerialClass;
use doorstep_core::dataset::Split;
use doorstep_perception::UnetSegmenter;
use doorstep_perception::calibrate::{CalibrateConfig, fit_class_bias};
use doorstep_perception::data::Dataset;
use doorstep_perception::door::detector::train::DetectorData;
use doorstep_perception::door::detector::{DetectorTrainConfig, train_detector};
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
    /// The learned door detector, on simulated houses (`doorstep dataset
    /// doors`) and, with `--doordetect`, DoorDetect's photographs.
    DoorDetector(TrainDoorDetectorArgs),
    /// Refit the class offsets (logit bias) of trained weights on a dataset's
    /// validation split; `train segmenter` already does this at its end.
    Calibrate(TrainCalibrateArgs),
}

/// Arguments of `doorstep train door-detector`.
#[derive(Args, Debug)]
pub struct TrainDoorDetectorArgs {
    /// The simulated dataset (`doorstep dataset doors`): its train and val splits.
    #[arg(long, default_value = "data/doors")]
    pub sim: PathBuf,
    /// DoorDetect laid out as `DIR/train/{images,labels}` and
    /// `DIR/val/{images,labels}` (download: docs/door-detector.md, "Data").
    #[arg(long)]
    pub doordetect: Option<PathBuf>,
    /// Where the best weights, sidecar, history and curves go.
    #[arg(long, default_value = "models/door-detector")]
    pub out: PathBuf,
    /// Optimiser steps (the learning-rate schedule's length).
    #[arg(long)]
    pub steps: Option<usize>,
    /// Stop after this many minutes (after a last validation) even if
    /// steps remain; a run cut short is no longer a function of the seed alone.
    #[arg(long)]
    pub minutes: Option<f64>,
    /// Views per step.
    #[arg(long)]
    pub batch_size: Option<usize>,
    /// Peak learning rate.
    #[arg(long)]
    pub lr: Option<f64>,
    /// Base seed of every random stream.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Arguments of `doorstep train calibrate`.
#[derive(Args, Debug)]
pub struct TrainCalibrateArgs {
    /// Dataset directory (its `val` split is used, never `test`).
    #[arg(long, default_value = "data/aerial")]
    pub data: PathBuf,
    /// Model directory whose sidecar gets the offsets (rewritten in place).
    #[arg(long, default_value = "models/segmenter")]
    pub model: PathBuf,
    /// Lowest and highest camera height (m) of the validation images used.
    #[arg(long, num_args = 2, value_names = ["MIN", "MAX"], default_values_t = [20.0, 30.0])]
    pub heights: Vec<f32>,
    /// Keep at least this fraction of the shadowed roof pixels read as roof
    /// (0-1; candidates below it pay 10x the shortfall in mean IoU). 0: off.
    #[arg(long, default_value_t = 0.0)]
    pub min_shadowed_roof: f64,
    /// Also fit per-class blob margins (a connected patch of a class is kept
    /// only where the network is sure of it somewhere), each with its class's
    /// offset; written to the sidecar's `blob_min_margin`.
    #[arg(long)]
    pub blob_margins: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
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

/// Sets the size of the global rayon pool (training, evaluation and the renderer use it).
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
        TrainWhat::Calibrate(a) => run_calibrate(a),
        TrainWhat::DoorDetector(a) => run_door_detector(a),
    }
}

fn run_door_detector(a: &TrainDoorDetectorArgs) -> anyhow::Result<()> {
    let mut cfg = DetectorTrainConfig::default();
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
    cfg.time_budget_s = a.minutes.map(|m| m * 60.0);
    cfg.validate()?;
    set_threads(a.threads)?;
    let started = std::time::Instant::now();
    let data =
        DetectorData::load(&a.sim, a.doordetect.as_deref(), &cfg.spec).with_context(|| {
            format!(
                "reading the training images (simulated: make {} with `doorstep dataset doors`; \
             DoorDetect: DIR/train and DIR/val, see docs/door-detector.md)",
                a.sim.display()
            )
        })?;
    eprintln!(
        "door detector: {} simulated training images ({} val), {} photographs ({} val), read in \
         {:.0} s; {} steps of {} views; output in {}",
        data.sim_train.len(),
        data.sim_val.len(),
        data.real_train.len(),
        data.real_val.len(),
        started.elapsed().as_secs_f64(),
        cfg.steps,
        cfg.batch_size,
        a.out.display()
    );
    let command: Vec<String> = std::env::args().collect();
    let provenance = format!("trained by `{}`", command.join(" "));
    let report = train_detector(&cfg, &data, &a.out, &provenance, true)?;
    let best = report
        .best
        .as_ref()
        .map(|b| {
            format!(
                "sim val AP50 {:.3}{} at threshold {:.2}",
                b.sim_ap50,
                b.real_ap50
                    .map(|r| format!(", DoorDetect val AP50 {r:.3}"))
                    .unwrap_or_default(),
                b.threshold
            )
        })
        .unwrap_or_default();
    println!(
        "done: {} steps in {:.1} min; kept step {} ({best}); weights in {}",
        report.steps_done,
        report.elapsed_s / 60.0,
        report.best_step,
        a.out.display()
    );
    Ok(())
}

fn run_calibrate(a: &TrainCalibrateArgs) -> anyhow::Result<()> {
    set_threads(a.threads)?;
    let [lo, hi] = [a.heights[0], a.heights[1]];
    anyhow::ensure!(
        lo.is_finite() && hi.is_finite() && lo <= hi,
        "--heights {lo} {hi}: give the lowest height first"
    );
    anyhow::ensure!(
        (0.0..=1.0).contains(&a.min_shadowed_roof),
        "--min-shadowed-roof {}: give a fraction between 0 and 1 (0.9 for the issue's bar)",
        a.min_shadowed_roof
    );
    let mut seg = UnetSegmenter::load(&a.model)
        .with_context(|| format!("loading the model in {}", a.model.display()))?;
    let dataset = Dataset::open(&a.data)
        .context("opening the data (make it with `doorstep dataset aerial`)")?
        .with_full_renders(seg.needs_full_renders());
    let val = dataset.load_split(Split::Val, |_| true)?;
    let cfg = CalibrateConfig {
        height_range_m: [lo, hi],
        min_shadowed_roof_as_roof: a.min_shadowed_roof,
        fit_blob_margins: a.blob_margins,
        ..CalibrateConfig::default()
    };
    let fit = fit_class_bias(&seg, &val, &cfg)?;
    let command: Vec<String> = std::env::args().collect();
    let line = format!(
        "class bias fitted by `{}` on {} validation images from {lo}-{hi} m: {}",
        command.join(" "),
        fit.images,
        fit.describe()
    );
    // A refit replaces an earlier fit's note rather than piling them up.
    let base = seg
        .spec()
        .provenance
        .split("; class bias fitted")
        .next()
        .unwrap_or_default()
        .to_string();
    seg.set_class_bias(fit.class_bias.clone())?;
    seg.set_blob_min_margin(fit.blob_min_margin.clone())?;
    seg.set_provenance(format!("{base}; {line}"));
    seg.save(&a.model)?;
    println!("{line}");
    for (i, (c, b)) in AerialClass::ALL.iter().zip(&fit.class_bias).enumerate() {
        match fit.blob_min_margin.get(i).filter(|&&m| m > 0.0) {
            Some(m) => println!(
                "  {:<11} {b:+.3}  blobs kept from a margin of {m:.2}",
                c.name()
            ),
            None => println!("  {:<11} {b:+.3}", c.name()),
        }
    }
    println!(
        "written to {}",
        a.model
            .join(doorstep_perception::segment::SPEC_FILE)
            .display()
    );
    Ok(())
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
    // Printed before it is checked: a build without the `train` feature
    // still shows the recipe it refuses to start.
    if a.print_config {
        println!("{}", serde_json::to_string_pretty(&cfg)?);
        return Ok(());
    }
    cfg.validate()?;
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
