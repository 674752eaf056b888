//! `doorstep eval segmenter`: the paper's Table I on held-out test scenes.

use anyhow::Context;
use clap::{Args, Subcommand};
use doorstep_core::dataset::Split;
use doorstep_perception::UnetSegmenter;
use doorstep_perception::data::Dataset;
use doorstep_perception::door::detector::{
    LabelScheme, LearnedDoorDetector, evaluate_samples, load_yolo_folder,
};
use doorstep_perception::eval::{EvalMode, evaluate_with};
use doorstep_perception::plots::{plot_confusion, save_png, triptych};
use std::path::PathBuf;

/// Arguments of `doorstep eval`.
#[derive(Args, Debug)]
pub struct EvalArgs {
    /// What to evaluate.
    #[command(subcommand)]
    pub what: EvalWhat,
}

/// The evaluable models.
#[derive(Subcommand, Debug)]
pub enum EvalWhat {
    /// The aerial segmenter, on a dataset split.
    Segmenter(EvalSegmenterArgs),
    /// The learned door detector: AP50, precision and recall at its
    /// operating threshold, and doors found on garage doors, on held-out
    /// simulated houses or any YOLO folder.
    Doors(EvalDoorsArgs),
}

/// Arguments of `doorstep eval doors`.
#[derive(Args, Debug)]
pub struct EvalDoorsArgs {
    /// A `doorstep dataset doors` directory. Its `test` houses are never
    /// trained on; the held-out set of docs/door-detector.md is a dataset of
    /// its own, `dataset doors --seeds 3401..3450 --out data/doors-test`,
    /// scored with `--split all`.
    #[arg(long, default_value = "data/doors")]
    pub data: PathBuf,
    /// Split of `--data` to score: test, val, train, or all three.
    #[arg(long, default_value = "test")]
    pub split: String,
    /// Score any folder of YOLO images and labels instead (`images/` and
    /// `labels/`, class 0 = door, other classes ignored), such as
    /// DoorDetect's `val/` or your own photos.
    #[arg(long)]
    pub yolo: Option<PathBuf>,
    /// Model directory (default: the shipped models/door-detector).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Threads for inference (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print one JSON object: ap50, precision, recall, garage_false_positives, images.
    #[arg(long)]
    pub json: bool,
}

/// Arguments of `doorstep eval segmenter`.
#[derive(Args, Debug)]
pub struct EvalSegmenterArgs {
    /// Dataset directory (with `manifest.json`).
    #[arg(long, default_value = "data/aerial")]
    pub data: PathBuf,
    /// Model directory (default: the weights compiled into this binary).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Split to score: test (held out), val or train.
    #[arg(long, default_value = "test")]
    pub split: String,
    /// Lowest camera height included (m).
    #[arg(long, default_value_t = 20.0)]
    pub min_height: f32,
    /// Highest camera height included (m).
    #[arg(long, default_value_t = 30.0)]
    pub max_height: f32,
    /// Where the confusion matrix and the triptychs go.
    #[arg(long, default_value = "out/eval-segmenter")]
    pub out: PathBuf,
    /// Number of input/truth/prediction triptychs written.
    #[arg(long, default_value_t = 6)]
    pub triptychs: usize,
    /// Threads for inference (1 = the per-core time the issue asks for).
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Rescale each frame to the network's training scale from its height
    /// before segmenting (what the descent's looks from 8-15 m do) instead of
    /// resizing it to the network's input size.
    #[arg(long, conflicts_with = "at_camera_resolution")]
    pub at_training_scale: bool,
    /// Score at the camera frame's resolution: the logits up-sampled to the
    /// frame, against the frame's own labels (`*_full_label.png`, in
    /// datasets written since 2026-12-17 night) instead of the stored
    /// labels, the majority of each 2x2 block.
    #[arg(long)]
    pub at_camera_resolution: bool,
}

/// Runs `doorstep eval`.
pub fn run(args: &EvalArgs) -> anyhow::Result<()> {
    match &args.what {
        EvalWhat::Segmenter(a) => run_segmenter(a),
        EvalWhat::Doors(a) => run_doors(a),
    }
}

fn run_doors(a: &EvalDoorsArgs) -> anyhow::Result<()> {
    super::train::set_threads(a.threads)?;
    let model = a
        .model
        .clone()
        .unwrap_or_else(doorstep::episode::door_detector_dir);
    let det = LearnedDoorDetector::load(&model)
        .with_context(|| format!("loading the door detector in {}", model.display()))?;
    let spec = det.spec();
    let (w, h) = (spec.input_width, spec.input_height);
    let (what, samples) =
        match &a.yolo {
            Some(dir) => (
                format!("YOLO folder {} (class 0 = door)", dir.display()),
                load_yolo_folder(dir, LabelScheme::DoorOnly, w, h)?,
            ),
            None => {
                let splits: &[&str] = match a.split.as_str() {
                    "all" => &["train", "val", "test"],
                    "test" => &["test"],
                    "val" => &["val"],
                    "train" => &["train"],
                    other => anyhow::bail!("unknown split {other:?}: use all, test, val or train"),
                };
                let mut samples = Vec::new();
                for s in splits {
                    let dir = a.data.join(s);
                    samples.extend(
                    load_yolo_folder(&dir, LabelScheme::DoorAndGarage, w, h).with_context(|| {
                        format!(
                            "reading {} (make the held-out houses with `doorstep dataset doors \
                             --seeds 3401..3450 --out data/doors-test`)",
                            dir.display()
                        )
                    })?,
                );
                }
                (
                    format!("simulated houses {} ({})", a.data.display(), a.split),
                    samples,
                )
            }
        };
    let s = evaluate_samples(&det, &samples, spec.score_threshold);
    if a.json {
        let v = serde_json::json!({
            "ap50": s.ap50,
            "precision": s.precision,
            "recall": s.recall,
            "garage_false_positives": s.garage_false_positives,
            "images": s.images,
        });
        println!("{v}");
    } else {
        println!("door detector `learned` ({}) on {what}", model.display());
        println!(
            "  AP50 {:.3}; at the operating threshold {:.2}: precision {:.3}, recall {:.3}",
            s.ap50, spec.score_threshold, s.precision, s.recall
        );
        println!(
            "  doors found on a garage door: {}; images {}, true doors {}",
            s.garage_false_positives, s.images, s.true_doors
        );
    }
    Ok(())
}

fn run_segmenter(a: &EvalSegmenterArgs) -> anyhow::Result<()> {
    let split = match a.split.as_str() {
        "test" => Split::Test,
        "val" => Split::Val,
        "train" => Split::Train,
        other => anyhow::bail!("unknown split {other:?}: use test, val or train"),
    };
    super::train::set_threads(Some(a.threads))?;
    let seg = match &a.model {
        Some(dir) => UnetSegmenter::load(dir)?,
        None => UnetSegmenter::load_default()?,
    };
    let dataset = Dataset::open(&a.data).context("opening the evaluation data")?;
    // Segment what the drone's camera takes, the full render, wherever the
    // dataset keeps it (the stored image is that render shrunk by the same
    // filter, so the scores do not change; the time then includes the resize
    // a flight pays). A network that reads full frames requires them.
    let has_full = dataset
        .manifest()
        .samples
        .iter()
        .all(|s| s.image_full.is_some());
    let dataset = dataset.with_full_renders(seg.needs_full_renders() || has_full);
    let samples = dataset.load_split(split, |s| {
        s.height_m >= a.min_height && s.height_m <= a.max_height
    })?;
    let mode = if a.at_training_scale {
        EvalMode::TrainingScale
    } else if a.at_camera_resolution {
        EvalMode::CameraResolution
    } else {
        EvalMode::NetworkInput
    };
    let (report, preds) = evaluate_with(&seg, &samples, mode)?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    plot_confusion(&a.out.join("confusion.png"), &report.confusion)?;
    let step = (samples.len() / a.triptychs.max(1)).max(1);
    for (k, i) in (0..samples.len())
        .step_by(step)
        .take(a.triptychs)
        .enumerate()
    {
        let s = &samples[i];
        let t = match (&s.labels_full, mode) {
            (Some(full), EvalMode::CameraResolution) => triptych(s.camera_frame(), full, &preds[i]),
            _ => triptych(&s.image, &s.labels, &preds[i]),
        };
        save_png(&t, &a.out.join(format!("triptych_{k}.png")))?;
    }
    let json = serde_json::to_string_pretty(&report)?;
    std::fs::write(a.out.join("report.json"), &json).context("writing report.json")?;
    if a.json {
        let mut v = serde_json::to_value(&report)?;
        if let Some(o) = v.as_object_mut() {
            o.remove("confusion");
        }
        println!("{}", serde_json::to_string(&v)?);
    } else {
        println!(
            "segmenter {} on the {} split, heights {}-{} m\n{}",
            seg.spec().provenance,
            split.name(),
            a.min_height,
            a.max_height,
            report.table()
        );
        println!(
            "confusion matrix, triptychs and report.json in {}",
            a.out.display()
        );
    }
    Ok(())
}
