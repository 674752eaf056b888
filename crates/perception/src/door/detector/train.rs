//! Training the door detector from scratch on simulated houses and, when
//! given, DoorDetect's photographs.
//!
//! Each step draws `batch_size` samples (a `real_fraction` share from the
//! photographs, the rest from the simulated houses), makes a random view of
//! each ([`super::augment`]), and takes an Adam step on the CenterNet loss
//! ([`super::loss`]) under a linear warm-up and a cosine decay. Every
//! `val_every` steps the network is scored on the simulated validation
//! houses and on the photographs' validation split: the operating threshold
//! is the best-F1 one on the simulated houses, and the checkpoint with the
//! best mean of the two AP50s is kept in the output directory with its
//! sidecar, `history.json` and the loss and AP curves (`loss.png`,
//! `ap.png`). Every random draw comes from `seed` (the initial weights,
//! the batches, each view from its own stream) and every sum over the
//! batch is taken in a fixed order, so a run of a given number of steps is
//! the same whatever the thread count.

use super::data::{DetectorSample, LabelScheme, load_yolo_folder};
use super::evaluate::{detect_samples, pick_threshold, scores_of};
use super::net::DetectorNet;
use super::spec::{DetectorSpec, save_detector};
use super::{LearnedDoorDetector, augment::augment};
use crate::PerceptionError;
use crate::door::metrics::TrueBoxes;
use crate::plots::{Series, plot_curves};
use crate::segment::backprop::Adam;
use doorstep_core::rng::derive_seed;
use indicatif::{ProgressBar, ProgressStyle};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// Steps between two lines of the training log.
const LOG_EVERY: usize = 25;
/// The learning rate at the end of the cosine, as a share of the peak.
const FINAL_LR_SHARE: f64 = 0.02;

/// How a run trains.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectorTrainConfig {
    /// Base seed of every random stream.
    pub seed: u64,
    /// Optimiser steps (the schedule's length).
    pub steps: usize,
    /// Views per step.
    pub batch_size: usize,
    /// Peak learning rate (Adam).
    pub learning_rate: f64,
    /// Steps of linear warm-up.
    pub warmup_steps: usize,
    /// Share of each batch drawn from the photographs, when there are any.
    pub real_fraction: f64,
    /// Steps between validations.
    pub val_every: usize,
    /// Stop (after a last validation) once this much time has passed (s).
    pub time_budget_s: Option<f64>,
    /// The network's shape and input.
    pub spec: DetectorSpec,
}

impl Default for DetectorTrainConfig {
    fn default() -> Self {
        Self {
            seed: 30,
            steps: 5000,
            batch_size: 16,
            learning_rate: 2e-3,
            warmup_steps: 200,
            real_fraction: 0.35,
            val_every: 250,
            time_budget_s: None,
            spec: DetectorSpec::default(),
        }
    }
}

impl DetectorTrainConfig {
    /// Checks every value once, before loading anything.
    pub fn validate(&self) -> Result<(), PerceptionError> {
        let bad = |m: String| Err(PerceptionError::BadConfig(m));
        if self.steps == 0 || self.batch_size < 2 || self.val_every == 0 {
            return bad(format!(
                "steps {}, batch size {} and val_every {}: need at least 1 step, a batch of 2 \
                 (batch norm needs two views) and a validation interval of at least 1",
                self.steps, self.batch_size, self.val_every
            ));
        }
        let lr = self.learning_rate;
        if lr.is_nan() || lr <= 0.0 || lr >= 1.0 {
            return bad(format!(
                "learning rate {} is not in (0, 1)",
                self.learning_rate
            ));
        }
        if !(0.0..=1.0).contains(&self.real_fraction) {
            return bad(format!(
                "real_fraction {} is not in 0..1",
                self.real_fraction
            ));
        }
        if let Some(t) = self.time_budget_s.filter(|t| t.is_nan() || *t <= 0.0) {
            return bad(format!("time budget {t} s: give a positive time"));
        }
        self.spec.validate(Path::new("the training configuration"))
    }

    /// The learning rate at `step`: linear warm-up, then a cosine down to
    /// [`FINAL_LR_SHARE`] of the peak at `steps`.
    pub fn learning_rate_at(&self, step: usize) -> f64 {
        if step < self.warmup_steps {
            return self.learning_rate * (step + 1) as f64 / self.warmup_steps as f64;
        }
        let span = (self.steps - self.warmup_steps.min(self.steps)).max(1) as f64;
        let t = ((step - self.warmup_steps) as f64 / span).min(1.0);
        let share = FINAL_LR_SHARE
            + (1.0 - FINAL_LR_SHARE) * 0.5 * (1.0 + (std::f64::consts::PI * t).cos());
        self.learning_rate * share
    }
}

/// The images a run reads, letterboxed to the input.
#[derive(Debug, Clone, Default)]
pub struct DetectorData {
    /// Simulated training houses.
    pub sim_train: Vec<DetectorSample>,
    /// Simulated validation houses.
    pub sim_val: Vec<DetectorSample>,
    /// Photographs for training (empty: none).
    pub real_train: Vec<DetectorSample>,
    /// Photographs for validation (empty: none).
    pub real_val: Vec<DetectorSample>,
}

impl DetectorData {
    /// The simulated dataset's `train` and `val` splits (`doorstep dataset
    /// doors`), and DoorDetect's `train` and `val` folders when `doordetect`
    /// is given.
    pub fn load(
        sim: &Path,
        doordetect: Option<&Path>,
        spec: &DetectorSpec,
    ) -> Result<Self, PerceptionError> {
        let (w, h) = (spec.input_width, spec.input_height);
        let sim_load =
            |split: &str| load_yolo_folder(&sim.join(split), LabelScheme::DoorAndGarage, w, h);
        let mut data = Self {
            sim_train: sim_load("train")?,
            sim_val: sim_load("val")?,
            ..Self::default()
        };
        if let Some(dd) = doordetect {
            data.real_train = load_yolo_folder(&dd.join("train"), LabelScheme::DoorOnly, w, h)?;
            data.real_val = load_yolo_folder(&dd.join("val"), LabelScheme::DoorOnly, w, h)?;
        }
        Ok(data)
    }
}

/// Loss over one logging interval.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DetectorTrainPoint {
    /// Step at the end of the interval.
    pub step: usize,
    /// Mean total loss.
    pub loss: f64,
    /// Mean heatmap (focal) loss.
    pub heatmap: f64,
    /// Mean size loss (weighted).
    pub size: f64,
    /// Mean offset loss.
    pub offset: f64,
    /// Learning rate.
    pub learning_rate: f64,
}

/// One validation.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DetectorValPoint {
    /// Step.
    pub step: usize,
    /// AP50 of `door` on the simulated validation houses.
    pub sim_ap50: f64,
    /// The best-F1 threshold there.
    pub threshold: f64,
    /// Precision there at that threshold.
    pub sim_precision: f64,
    /// Recall there at that threshold.
    pub sim_recall: f64,
    /// `door` detections on garage doors there at that threshold.
    pub sim_garage_false_positives: usize,
    /// AP50 on the photographs' validation split.
    pub real_ap50: Option<f64>,
    /// What picks the kept checkpoint: the mean of the AP50s.
    pub selection: f64,
}

/// What a run did (`history.json`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DetectorTrainReport {
    /// The configuration.
    pub config: DetectorTrainConfig,
    /// The command that ran it.
    pub provenance: String,
    /// Images per source: sim train, sim val, photo train, photo val.
    pub images: [usize; 4],
    /// Steps taken.
    pub steps_done: usize,
    /// Wall time (s).
    pub elapsed_s: f64,
    /// The kept checkpoint's step.
    pub best_step: usize,
    /// Its validation.
    pub best: Option<DetectorValPoint>,
    /// Loss per logging interval.
    pub train: Vec<DetectorTrainPoint>,
    /// Every validation.
    pub val: Vec<DetectorValPoint>,
}

/// Scores `net` on the validation data.
fn validate(
    net: &DetectorNet,
    spec: &DetectorSpec,
    data: &DetectorData,
    step: usize,
) -> DetectorValPoint {
    let det = LearnedDoorDetector::from_net(spec.clone(), net);
    let sim_dets = detect_samples(&det, &data.sim_val);
    let sim_truth: Vec<TrueBoxes> = data.sim_val.iter().map(|s| s.truth()).collect();
    let threshold = pick_threshold(&sim_dets, &sim_truth);
    let sim = scores_of(&sim_dets, &sim_truth, threshold);
    let real_ap50 = (!data.real_val.is_empty()).then(|| {
        let dets = detect_samples(&det, &data.real_val);
        let truth: Vec<TrueBoxes> = data.real_val.iter().map(|s| s.truth()).collect();
        scores_of(&dets, &truth, threshold).ap50 as f64
    });
    let sim_ap50 = sim.ap50 as f64;
    DetectorValPoint {
        step,
        sim_ap50,
        threshold: threshold as f64,
        sim_precision: sim.precision as f64,
        sim_recall: sim.recall as f64,
        sim_garage_false_positives: sim.garage_false_positives,
        real_ap50,
        selection: real_ap50.map_or(sim_ap50, |r| 0.5 * (sim_ap50 + r)),
    }
}

/// Writes `history.json` and the curves into `out`.
fn write_history(report: &DetectorTrainReport, out: &Path) -> Result<(), PerceptionError> {
    let path = out.join("history.json");
    let json = serde_json::to_string_pretty(report)
        .map_err(|e| PerceptionError::BadConfig(e.to_string()))?;
    std::fs::write(&path, json + "\n").map_err(|e| PerceptionError::io(&path, e))?;
    let line = |name: &str, f: &dyn Fn(&DetectorTrainPoint) -> f64| Series {
        name: name.to_string(),
        points: report.train.iter().map(|p| (p.step as f64, f(p))).collect(),
    };
    plot_curves(
        &out.join("loss.png"),
        "door detector: training loss",
        "step",
        "loss per object",
        &[
            line("total", &|p| p.loss),
            line("heatmap (focal)", &|p| p.heatmap),
            line("size (x0.1)", &|p| p.size),
            line("offset", &|p| p.offset),
        ],
    )?;
    let val = |name: &str, f: &dyn Fn(&DetectorValPoint) -> Option<f64>| Series {
        name: name.to_string(),
        points: report
            .val
            .iter()
            .filter_map(|p| f(p).map(|y| (p.step as f64, y)))
            .collect(),
    };
    let mut series = vec![
        val("AP50, simulated val houses", &|p| Some(p.sim_ap50)),
        val("precision (sim, at threshold)", &|p| Some(p.sim_precision)),
        val("recall (sim, at threshold)", &|p| Some(p.sim_recall)),
    ];
    if report.val.iter().any(|p| p.real_ap50.is_some()) {
        series.push(val("AP50, DoorDetect val", &|p| p.real_ap50));
    }
    plot_curves(
        &out.join("ap.png"),
        "door detector: validation",
        "step",
        "AP50 / precision / recall",
        &series,
    )
}

/// Trains a detector on `data` as `cfg` says, keeping the best checkpoint
/// (and its history and curves) in `out`; `provenance` (the command line)
/// goes into the sidecar.
pub fn train_detector(
    cfg: &DetectorTrainConfig,
    data: &DetectorData,
    out: &Path,
    provenance: &str,
    show_progress: bool,
) -> Result<DetectorTrainReport, PerceptionError> {
    cfg.validate()?;
    if data.sim_train.is_empty() || data.sim_val.is_empty() {
        return Err(PerceptionError::BadConfig(
            "no simulated training or validation images: make them with `doorstep dataset doors`"
                .into(),
        ));
    }
    std::fs::create_dir_all(out).map_err(|e| PerceptionError::io(out, e))?;
    let cfg_path = out.join("train-config.json");
    let cfg_json =
        serde_json::to_string_pretty(cfg).map_err(|e| PerceptionError::BadConfig(e.to_string()))?;
    std::fs::write(&cfg_path, cfg_json + "\n").map_err(|e| PerceptionError::io(&cfg_path, e))?;
    let spec = DetectorSpec {
        provenance: provenance.to_string(),
        ..cfg.spec.clone()
    };
    let mut net = DetectorNet::seeded(&spec, derive_seed(cfg.seed, "door-detector-init"));
    let mut adam = Adam::default();
    let mut batches = ChaCha8Rng::seed_from_u64(derive_seed(cfg.seed, "door-detector-batches"));
    let real_share = if data.real_train.is_empty() {
        0.0
    } else {
        cfg.real_fraction
    };
    let mut report = DetectorTrainReport {
        config: cfg.clone(),
        provenance: provenance.to_string(),
        images: [
            data.sim_train.len(),
            data.sim_val.len(),
            data.real_train.len(),
            data.real_val.len(),
        ],
        steps_done: 0,
        elapsed_s: 0.0,
        best_step: 0,
        best: None,
        train: Vec::new(),
        val: Vec::new(),
    };
    let bar = if show_progress {
        let b = ProgressBar::new(cfg.steps as u64);
        b.set_style(
            ProgressStyle::with_template(
                "{elapsed_precise} [{wide_bar}] {pos}/{len} eta {eta_precise} {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b
    } else {
        ProgressBar::hidden()
    };
    let start = Instant::now();
    let mut acc = [0.0f64; 4];
    let mut acc_n = 0usize;
    let mut last_val = String::new();
    for step in 0..cfg.steps {
        // (photograph?, index, view seed) per slot: drawn serially, so the
        // batch does not depend on the threads that make the views.
        let picks: Vec<(bool, usize, u64)> = (0..cfg.batch_size)
            .map(|_| {
                let real = batches.random_bool(real_share);
                let n = if real {
                    data.real_train.len()
                } else {
                    data.sim_train.len()
                };
                (real, batches.random_range(0..n), batches.random())
            })
            .collect();
        let (inputs, targets): (Vec<_>, Vec<_>) = picks
            .par_iter()
            .map(|&(real, i, seed)| {
                let s = if real {
                    &data.real_train[i]
                } else {
                    &data.sim_train[i]
                };
                augment(s, &mut ChaCha8Rng::seed_from_u64(seed))
            })
            .unzip();
        let stats = net.forward_backward(inputs, &targets);
        if !stats.total().is_finite() {
            return Err(PerceptionError::Network(format!(
                "the loss is {} at step {step}: lower the learning rate (now {:.1e})",
                stats.total(),
                cfg.learning_rate_at(step)
            )));
        }
        let lr = cfg.learning_rate_at(step);
        adam.step_params(net.params_mut(), lr);
        for (a, v) in acc
            .iter_mut()
            .zip([stats.total(), stats.heatmap, stats.size, stats.offset])
        {
            *a += v as f64;
        }
        acc_n += 1;
        bar.inc(1);
        let done = step + 1;
        let out_of_time = cfg
            .time_budget_s
            .is_some_and(|t| start.elapsed().as_secs_f64() >= t);
        let last = done == cfg.steps || out_of_time;
        if done % LOG_EVERY == 0 || last {
            let k = acc_n as f64;
            let point = DetectorTrainPoint {
                step: done,
                loss: acc[0] / k,
                heatmap: acc[1] / k,
                size: acc[2] / k,
                offset: acc[3] / k,
                learning_rate: lr,
            };
            let line = format!(
                "step {done} loss {:.3} (heat {:.3} size {:.3} offset {:.3}) lr {lr:.2e} {:.0} s{last_val}",
                point.loss,
                point.heatmap,
                point.size,
                point.offset,
                start.elapsed().as_secs_f64()
            );
            if bar.is_hidden() && show_progress {
                eprintln!("{line}");
            }
            bar.set_message(line);
            report.train.push(point);
            (acc, acc_n) = ([0.0; 4], 0);
        }
        if done % cfg.val_every == 0 || last {
            let v = validate(&net, &spec, data, done);
            last_val = format!(
                "; val@{done}: sim AP50 {:.3} P {:.3} R {:.3} garage FP {}{}",
                v.sim_ap50,
                v.sim_precision,
                v.sim_recall,
                v.sim_garage_false_positives,
                v.real_ap50
                    .map(|r| format!(", DoorDetect AP50 {r:.3}"))
                    .unwrap_or_default()
            );
            if bar.is_hidden() && show_progress {
                eprintln!("validation{last_val}");
            }
            let better = report
                .best
                .as_ref()
                .is_none_or(|b| v.selection > b.selection);
            if better {
                let best_spec = DetectorSpec {
                    score_threshold: v.threshold as f32,
                    ..spec.clone()
                };
                save_detector(&net, &best_spec, out)?;
                report.best_step = done;
                report.best = Some(v.clone());
            }
            report.val.push(v);
            report.steps_done = done;
            report.elapsed_s = start.elapsed().as_secs_f64();
            write_history(&report, out)?;
        }
        if last {
            break;
        }
    }
    bar.finish_and_clear();
    Ok(report)
}
