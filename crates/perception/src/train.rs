//! Training the U-Net from scratch on a dataset directory (or samples in memory).
//!
//! Each step draws `batch_size` random samples, augments each into a random
//! square crop ([`crate::augment`]; a share of the crops is placed around a
//! pixel of a rare class), and minimises the class-weighted cross-entropy plus
//! a soft-Dice term with Adam under a warm-up + cosine learning-rate schedule.
//! Every `val_every` steps the network is scored on the validation images (at
//! the network's full input size, as at inference); the checkpoint with the
//! best validation mean IoU is kept, and the loss and IoU curves are redrawn.
//! At the end the per-class logit offsets of the kept checkpoint are fitted on
//! the validation split ([`crate::calibrate`]) and stored in its sidecar.
//! The gradients are computed by [`crate::segment::backprop`] (burn initialises
//! and stores the network). Everything random is seeded from `seed` (the
//! initial weights through [`Unet::seeded`], which guards burn's
//! process-wide generator), and every sum over the batch is taken in a fixed
//! order, so a run is repeatable whatever the number of threads and whatever
//! else the process trains at the same time.

use crate::PerceptionError;
use crate::augment::{AugmentConfig, Example, augment_around};
use crate::calibrate::{CalibrateConfig, CalibrationReport, fit_class_bias};
use crate::data::{Dataset, Sample};
use crate::eval::ConfusionMatrix;
use crate::image_ops::{resize_labels_nearest, resize_rgb, rgb_to_planar};
use crate::plots::{Series, plot_curves};
use crate::segment::backprop::{Adam, LossConfig};
use crate::segment::engine::FeatureMap;
use crate::segment::{ModelSpec, UNET_STRIDE, Unet, UnetSegmenter, cpu_device, save_model};
use doorstep_core::AerialClass;
use doorstep_core::dataset::Split;
use doorstep_core::rng::derive_seed;
use indicatif::{ProgressBar, ProgressStyle};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;

/// The network in model directory `dir`, to start training from; its shape
/// must be the one `cfg` trains.
fn initial_weights(dir: &Path, cfg: &TrainConfig) -> Result<Unet, PerceptionError> {
    let seg = UnetSegmenter::load(dir)?;
    let (have, want) = (seg.spec().shape(), cfg.spec().shape());
    if have != want {
        return Err(PerceptionError::BadConfig(format!(
            "init_weights {}: that network is {have:?}, this config trains {want:?}; \
             start from weights of the same shape or leave init_weights out",
            dir.display()
        )));
    }
    Ok(seg.model().clone())
}

/// Sub-directory of the output holding the most recent (not necessarily best) weights.
pub const LAST_CHECKPOINT_DIR: &str = "checkpoint-last";
/// Validation images segmented per forward pass.
const VAL_BATCH: usize = 8;

fn one() -> usize {
    1
}

/// Training settings (serde; `Default` is the shipped model's recipe).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct TrainConfig {
    /// Optimiser steps.
    pub steps: usize,
    /// Crops per step.
    pub batch_size: usize,
    /// Side of the square training crops (pixels, multiple of 16).
    pub crop_px: usize,
    /// Network input size (pixels, square, multiple of 16); images are resized to it.
    pub input_px: u32,
    /// Channels of the first encoder stage. 16 rather than 12: `matrixmultiply`'s
    /// AVX-512 kernel works in 16 x 16 tiles, so a 12-channel layer pays for 16
    /// anyway (its "masked" edge kernel took 14 % of a frame). Measured on the
    /// idle machine, back to back: 16 channels 85-90 ms a frame, 12 channels
    /// 82-88 ms, for test mean IoU 0.808 against 0.786.
    pub base_channels: usize,
    /// Channels of the full-resolution skip (0 = none).
    pub full_res_channels: usize,
    /// Frame pixels per output pixel (1 or 2): with 2 the network reads the
    /// camera frame at twice `input_px` (the dataset's `*_full.png`), its
    /// full-resolution branch through a stride-2 convolution
    /// ([`crate::segment::unet`]).
    pub full_res_scale: usize,
    /// 3x3 convolutions in the full-resolution branch (1 or 2; with 2 a second
    /// one at the output's resolution, [`crate::segment::unet`]). A config file
    /// without the field (written before it existed) reads as 1, whatever the
    /// default here.
    #[serde(default = "one")]
    pub full_res_depth: usize,
    /// Layers of the head before its output 1x1 (1 or 2; with 2 a 3x3
    /// convolution over the fused features at the output's resolution,
    /// [`crate::segment::unet`]). A config file without the field reads as 1.
    #[serde(default = "one")]
    pub head_depth: usize,
    /// Augment each crop from its own random stream (seeded in order from the
    /// run's stream), the crops of a batch in parallel on rayon; a run still
    /// does not depend on the thread count. On in the shipped weights'
    /// recipe (since 2026-12-17: serial augmentation was about a fifth of a
    /// step at `full_res_scale` 2 on this 2-core machine). Off, one stream
    /// serves the crops in turn on one thread: the recipe of the weights
    /// before, kept so that it still makes them exactly.
    #[serde(default)]
    pub per_crop_streams: bool,
    /// Peak Adam learning rate.
    pub learning_rate: f64,
    /// Linear warm-up steps.
    pub warmup_steps: usize,
    /// Final learning rate as a fraction of the peak (cosine decay).
    pub final_lr_fraction: f64,
    /// Class weight = `(median frequency / frequency) ^ power`.
    pub class_weight_power: f64,
    /// Upper bound on a class weight.
    pub max_class_weight: f64,
    /// Weight of the soft-Dice term (mean over the classes present in the
    /// batch of `1 - 2|P.Y| / (|P| + |Y|)`), which scores overlap like IoU and
    /// so, unlike the weighted cross-entropy, punishes false positives of rare
    /// classes; 0 = cross-entropy only.
    pub dice_weight: f64,
    /// A class is rare when it covers less than this fraction of the training pixels.
    pub rare_class_fraction: f64,
    /// Probability that a crop is placed around a pixel of a rare class (the
    /// class drawn among the rare ones as `rare_crop_frequency_power` says)
    /// instead of anywhere.
    pub rare_crop_probability: f64,
    /// How the rare class of a rare-class crop is drawn: with probability
    /// proportional to `frequency ^ -power` among the rare classes. 0 (the
    /// default, and what files without the field read as) draws them
    /// uniformly, from the same random numbers as before the field existed;
    /// 0.5 gives vegetation (0.18 % of the pixels) about half the rare crops
    /// beside car and fence (about 1 % and 2 %).
    #[serde(default)]
    pub rare_crop_frequency_power: f64,
    /// Fit the per-class logit offsets on the validation split at the end
    /// (`None`: leave them at zero).
    pub calibrate: Option<CalibrateConfig>,
    /// Validate every this many steps (and at the end).
    pub val_every: usize,
    /// Validation images used (the first ones of the split within `val_height_range_m`).
    pub val_max_images: usize,
    /// Checkpoints are chosen on validation images from these heights (m), the
    /// operating band where the test bar is set; all heights when none is in it.
    pub val_height_range_m: [f32; 2],
    /// Log a line / refresh the bar every this many steps.
    pub log_every: usize,
    /// Stop early (after a final validation) when this much time has passed (s).
    pub time_budget_s: Option<f64>,
    /// Start from the weights in this model directory (its sidecar must
    /// describe this config's network) instead of burn's random
    /// initialisation: a second run on a trained network. The optimiser's
    /// state starts afresh, with the warm-up and the cosine below; give the
    /// run its own `seed` so its crops are not the first run's again.
    /// `None` (the recipe): from scratch.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub init_weights: Option<std::path::PathBuf>,
    /// Base seed of every random stream.
    pub seed: u64,
    /// Augmentation.
    pub augment: AugmentConfig,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            // The shipped weights' recipe (2026-12-18): 18000 steps, which
            // fit the 56 min budget on this 2-core machine since the direct
            // convolutions (43.0 min, otherwise idle but for its first
            // minutes).
            steps: 18000,
            batch_size: 8,
            crop_px: 128,
            input_px: 256,
            base_channels: 16,
            // The shipped weights (2026-12-17): the full-resolution branch
            // reads the camera's 512 px frame (docs/segmenter.md, "The network").
            full_res_channels: 16,
            full_res_scale: 2,
            full_res_depth: 1,
            head_depth: 1,
            per_crop_streams: true,
            learning_rate: 3e-3,
            warmup_steps: 100,
            final_lr_fraction: 0.03,
            class_weight_power: 0.5,
            max_class_weight: 5.0,
            dice_weight: 0.5,
            rare_class_fraction: 0.02,
            rare_crop_probability: 0.4,
            rare_crop_frequency_power: 0.0,
            calibrate: Some(CalibrateConfig::default()),
            val_every: 200,
            val_max_images: 96,
            val_height_range_m: [20.0, 30.0],
            log_every: 10,
            time_budget_s: None,
            init_weights: None,
            seed: 2024,
            augment: AugmentConfig::default(),
        }
    }
}

impl TrainConfig {
    /// Checks ranges before a long run starts.
    pub fn validate(&self) -> Result<(), PerceptionError> {
        let bad = |m: String| Err(PerceptionError::BadConfig(m));
        if self.steps == 0 || self.batch_size == 0 {
            return bad("steps and batch_size must be positive".into());
        }
        if self.crop_px == 0 || !self.crop_px.is_multiple_of(UNET_STRIDE) {
            return bad(format!(
                "crop_px {} must be a positive multiple of {UNET_STRIDE}",
                self.crop_px
            ));
        }
        if self.crop_px > self.input_px as usize {
            return bad(format!(
                "crop_px {} exceeds input_px {}",
                self.crop_px, self.input_px
            ));
        }
        if !(self.learning_rate > 0.0 && self.learning_rate < 1.0) {
            return bad(format!(
                "learning_rate {} must be in (0, 1)",
                self.learning_rate
            ));
        }
        if !(self.dice_weight >= 0.0 && self.dice_weight.is_finite()) {
            return bad(format!(
                "dice_weight {} must be zero or positive",
                self.dice_weight
            ));
        }
        if !(0.0..=1.0).contains(&self.rare_crop_probability)
            || !(0.0..=1.0).contains(&self.rare_class_fraction)
        {
            return bad(format!(
                "rare_crop_probability {} and rare_class_fraction {} must lie in [0, 1]",
                self.rare_crop_probability, self.rare_class_fraction
            ));
        }
        if !(0.0..=4.0).contains(&self.rare_crop_frequency_power) {
            return bad(format!(
                "rare_crop_frequency_power {} must lie in [0, 4] (0 draws the rare classes uniformly)",
                self.rare_crop_frequency_power
            ));
        }
        if self.val_every == 0 || self.log_every == 0 {
            return bad("val_every and log_every must be positive".into());
        }
        self.spec().validate("training config")
    }

    /// The sidecar the trained weights will carry.
    pub fn spec(&self) -> ModelSpec {
        let mut spec = ModelSpec::new(
            self.input_px,
            self.input_px,
            self.base_channels,
            self.full_res_channels,
        );
        spec.full_res_scale = self.full_res_scale;
        spec.full_res_depth = self.full_res_depth;
        spec.head_depth = self.head_depth;
        spec
    }

    /// Learning rate at `step` (0-based): linear warm-up, then cosine decay.
    pub fn lr_at(&self, step: usize) -> f64 {
        self.lr_at_progress(step, 0.0)
    }

    /// Learning rate at `step` when `time_fraction` of the time budget is spent:
    /// the cosine follows whichever of steps and time is further along, so a run
    /// cut short by its budget still ends on the low learning rate.
    pub fn lr_at_progress(&self, step: usize, time_fraction: f64) -> f64 {
        if step < self.warmup_steps {
            return self.learning_rate * (step + 1) as f64 / self.warmup_steps as f64;
        }
        let span = (self.steps.saturating_sub(self.warmup_steps)).max(1) as f64;
        let t = ((step - self.warmup_steps) as f64 / span)
            .max(time_fraction)
            .min(1.0);
        let floor = self.learning_rate * self.final_lr_fraction;
        floor + (self.learning_rate - floor) * 0.5 * (1.0 + (std::f64::consts::PI * t).cos())
    }
}

/// Training loss and accuracy over one logging interval.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrainPoint {
    /// Step at the end of the interval.
    pub step: usize,
    /// Mean loss.
    pub loss: f64,
    /// Mean pixel accuracy on the (augmented) training crops.
    pub pixel_accuracy: f64,
    /// Learning rate.
    pub learning_rate: f64,
}

/// One validation.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ValPoint {
    /// Step.
    pub step: usize,
    /// Mean IoU over the seven scored classes.
    pub mean_iou: f64,
    /// Pixel accuracy.
    pub pixel_accuracy: f64,
    /// IoU per class (`None`: absent).
    pub iou: Vec<(String, Option<f64>)>,
}

/// What a run did.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrainReport {
    /// The configuration.
    pub config: TrainConfig,
    /// Steps actually run.
    pub steps_done: usize,
    /// Wall time (s).
    pub elapsed_s: f64,
    /// Best validation mean IoU and its step.
    pub best_val_mean_iou: f64,
    /// Step of the best checkpoint.
    pub best_step: usize,
    /// Class weights used in the loss, by class index.
    pub class_weights: Vec<f64>,
    /// Training curve.
    pub train: Vec<TrainPoint>,
    /// Validation curve.
    pub val: Vec<ValPoint>,
    /// The class offsets fitted at the end, if any.
    #[serde(default)]
    pub calibration: Option<CalibrationReport>,
    /// Classes counted as rare for the crop placement (names).
    #[serde(default)]
    pub rare_classes: Vec<String>,
    /// The probability that a rare-class crop is placed on each of
    /// `rare_classes` (empty in reports written before the field).
    #[serde(default)]
    pub rare_crop_shares: Vec<f64>,
}

/// Trains on a dataset directory: its `train` split, validated on its `val`
/// split; writes the best model, `checkpoint-last/`, `history.json`,
/// `loss.png` and `iou.png` into `out_dir`.
pub fn train_on_dataset(
    dataset: &Dataset,
    cfg: &TrainConfig,
    out_dir: &Path,
    provenance: &str,
    show_progress: bool,
) -> Result<TrainReport, PerceptionError> {
    let dataset = dataset.clone().with_full_renders(cfg.full_res_scale > 1);
    let train = dataset.load_split(Split::Train, |_| true)?;
    let val = dataset.load_split(Split::Val, |_| true)?;
    let seeds = dataset.manifest().seeds;
    let provenance = format!(
        "{provenance}; data {} (train seeds {}..={}, val seeds {}..={})",
        dataset.dir().display(),
        seeds.train.first,
        seeds.train.last,
        seeds.val.first,
        seeds.val.last
    );
    let provenance = match &cfg.init_weights {
        Some(dir) => format!(
            "{provenance}; started from the weights in {}",
            dir.display()
        ),
        None => provenance,
    };
    train_on_samples(&train, &val, cfg, out_dir, &provenance, show_progress)
}

/// A frame resized to the network's input (`scale` times `side`) and its
/// labels resized to the network's output (`side`).
struct Prepared {
    image: doorstep_core::RgbImage,
    labels: doorstep_core::LabelMap,
}

fn prepare(samples: &[Sample], side: u32, scale: u32) -> Result<Vec<Prepared>, PerceptionError> {
    samples
        .iter()
        .map(|s| {
            // A network that reads the camera frame at twice the output size
            // must be given that frame, never the stored image blown up.
            let frame = if scale > 1 {
                s.image_full.as_ref().ok_or_else(|| {
                    PerceptionError::BadConfig(format!(
                        "full_res_scale {scale} reads the full-resolution renders, and sample \
                         {} has none; regenerate the dataset with `doorstep dataset aerial`",
                        s.info.image
                    ))
                })?
            } else {
                &s.image
            };
            Ok(Prepared {
                image: resize_rgb(frame, scale * side, scale * side),
                labels: resize_labels_nearest(&s.labels, side as usize, side as usize),
            })
        })
        .collect()
}

/// Class weights from label frequencies (median-frequency balancing, softened).
pub fn class_weights(
    histogram: &[u64; AerialClass::COUNT],
    power: f64,
    max: f64,
) -> [f64; AerialClass::COUNT] {
    let total: u64 = histogram.iter().sum();
    let mut freqs: Vec<f64> = histogram
        .iter()
        .filter(|&&n| n > 0)
        .map(|&n| n as f64 / total as f64)
        .collect();
    freqs.sort_by(f64::total_cmp);
    let median = freqs.get(freqs.len() / 2).copied().unwrap_or(1.0);
    let mut w = [1.0; AerialClass::COUNT];
    for (c, &n) in histogram.iter().enumerate() {
        if n > 0 {
            let f = n as f64 / total as f64;
            w[c] = (median / f).powf(power).clamp(1.0 / max, max);
        }
    }
    w
}

/// Trains on in-memory samples (any size; resized to the network input).
pub fn train_on_samples(
    train: &[Sample],
    val_samples: &[Sample],
    cfg: &TrainConfig,
    out_dir: &Path,
    provenance: &str,
    show_progress: bool,
) -> Result<TrainReport, PerceptionError> {
    cfg.validate()?;
    if train.is_empty() {
        return Err(PerceptionError::BadConfig("no training samples".into()));
    }
    if val_samples.is_empty() {
        return Err(PerceptionError::BadConfig("no validation samples".into()));
    }
    std::fs::create_dir_all(out_dir).map_err(|e| PerceptionError::io(out_dir, e))?;
    let started = Instant::now();
    let side = cfg.input_px;
    let scale = cfg.full_res_scale as u32;
    let train = prepare(train, side, scale)?;
    let [lo, hi] = cfg.val_height_range_m;
    let in_band: Vec<Sample> = val_samples
        .iter()
        .filter(|s| s.info.height_m >= lo && s.info.height_m <= hi)
        .take(cfg.val_max_images)
        .cloned()
        .collect();
    let val_for_choice = if in_band.is_empty() {
        &val_samples[..val_samples.len().min(cfg.val_max_images)]
    } else {
        &in_band[..]
    };
    let val = prepare(val_for_choice, side, scale)?;
    let val_inputs: Vec<Vec<f32>> = val.iter().map(|p| rgb_to_planar(&p.image)).collect();

    let mut hist = [0u64; AerialClass::COUNT];
    for p in &train {
        for (h, n) in hist.iter_mut().zip(p.labels.histogram()) {
            *h += n as u64;
        }
    }
    let weights = class_weights(&hist, cfg.class_weight_power, cfg.max_class_weight);
    let rare = RareCrops::find(
        &train,
        &hist,
        cfg.rare_class_fraction,
        cfg.rare_crop_frequency_power,
    );

    // burn initialises the network (and stores it); the hand-written pass in
    // `segment::backprop` trains it (see that module for why).
    let device = cpu_device();
    let template = match &cfg.init_weights {
        None => Unet::seeded(
            cfg.spec().shape(),
            &device,
            derive_seed(cfg.seed, "segmenter-init"),
        ),
        Some(dir) => initial_weights(dir, cfg)?,
    };
    let mut net = template.to_trainable()?;
    let mut adam = Adam::default();
    let loss_cfg = LossConfig {
        class_weights: weights.to_vec(),
        dice_weight: cfg.dice_weight,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(cfg.seed, "segmenter-batches"));
    let mut spec = cfg.spec();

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

    let crop = cfg.crop_px;
    let mut report = TrainReport {
        config: cfg.clone(),
        steps_done: 0,
        elapsed_s: 0.0,
        best_val_mean_iou: f64::NEG_INFINITY,
        best_step: 0,
        class_weights: weights.to_vec(),
        train: Vec::new(),
        val: Vec::new(),
        calibration: None,
        rare_classes: rare
            .classes
            .iter()
            .map(|&(c, _)| AerialClass::ALL[c].name().to_string())
            .collect(),
        rare_crop_shares: rare.shares(),
    };
    let (mut acc_loss, mut acc_acc, mut acc_n) = (0.0f64, 0.0f64, 0usize);
    let mut interval_start = Instant::now();
    let mut last_val = String::new();
    for step in 0..cfg.steps {
        let pick = |rng: &mut ChaCha8Rng| {
            if rng.random_bool(cfg.rare_crop_probability) {
                rare.draw(rng)
            } else {
                None
            }
            .map_or_else(
                || (rng.random_range(0..train.len()), None),
                |(i, x, y)| (i, Some((x, y))),
            )
        };
        let examples: Vec<Example> = if cfg.per_crop_streams {
            // Which crops, drawn in order from the run's stream, each with a
            // seed for its own stream: the crops then augment in parallel.
            let picks: Vec<_> = (0..cfg.batch_size)
                .map(|_| {
                    let (image, around) = pick(&mut rng);
                    (image, around, rng.random::<u64>())
                })
                .collect();
            picks
                .into_par_iter()
                .map(|(image, around, seed)| {
                    let p = &train[image];
                    let mut crop_rng = ChaCha8Rng::seed_from_u64(seed);
                    augment_around(
                        &p.image,
                        &p.labels,
                        crop,
                        around,
                        &cfg.augment,
                        &mut crop_rng,
                    )
                })
                .collect()
        } else {
            // The shipped recipe: one stream, the crops in turn.
            (0..cfg.batch_size)
                .map(|_| {
                    let (image, around) = pick(&mut rng);
                    let p = &train[image];
                    augment_around(&p.image, &p.labels, crop, around, &cfg.augment, &mut rng)
                })
                .collect()
        };
        let (crops, label_maps): (Vec<FeatureMap>, Vec<Vec<u8>>) = examples
            .into_iter()
            .map(|e| {
                let fm = FeatureMap {
                    channels: 3,
                    height: scale as usize * crop,
                    width: scale as usize * crop,
                    data: e.planar,
                };
                (fm, e.labels)
            })
            .unzip();
        let labels: Vec<&[u8]> = label_maps.iter().map(|l| &l[..]).collect();
        let stats = net.forward_backward(crops, &labels, &loss_cfg);
        let loss_value = stats.loss;
        if !loss_value.is_finite() {
            return Err(PerceptionError::Network(format!(
                "loss became {loss_value} at step {step}; lower the learning rate"
            )));
        }
        let time_fraction = cfg
            .time_budget_s
            .map_or(0.0, |b| started.elapsed().as_secs_f64() / b.max(1e-9));
        let lr = cfg.lr_at_progress(step, time_fraction);
        adam.step(&mut net, lr);
        let correct = stats.correct;
        let pred_len = stats.pixels;
        acc_loss += loss_value as f64;
        acc_acc += correct as f64 / pred_len.max(1) as f64;
        acc_n += 1;
        bar.inc(1);
        report.steps_done = step + 1;

        let last_step = step + 1 == cfg.steps;
        let out_of_time = time_fraction >= 1.0;
        if (step + 1) % cfg.log_every == 0 || last_step || out_of_time {
            let secs = interval_start.elapsed().as_secs_f64().max(1e-9);
            let point = TrainPoint {
                step: step + 1,
                loss: acc_loss / acc_n as f64,
                pixel_accuracy: acc_acc / acc_n as f64,
                learning_rate: lr,
            };
            let line = format!(
                "step {} loss {:.4} acc {:.3} lr {:.2e} {:.1} img/s{}",
                point.step,
                point.loss,
                point.pixel_accuracy,
                lr,
                (acc_n * cfg.batch_size) as f64 / secs,
                last_val
            );
            if bar.is_hidden() && show_progress {
                eprintln!("{line}");
            }
            bar.set_message(line);
            report.train.push(point);
            (acc_loss, acc_acc, acc_n) = (0.0, 0.0, 0);
            interval_start = Instant::now();
        }
        if (step + 1) % cfg.val_every == 0 || last_step || out_of_time {
            let model = template.clone().with_trained(&net, &device);
            let seg = UnetSegmenter::from_model(model, spec.clone())?;
            let v = validate(&seg, &val, &val_inputs, step + 1)?;
            last_val = format!(" | val mIoU {:.3} acc {:.3}", v.mean_iou, v.pixel_accuracy);
            if show_progress {
                bar.println(format!("validation at step {}:{last_val}", step + 1));
            }
            if v.mean_iou > report.best_val_mean_iou {
                report.best_val_mean_iou = v.mean_iou;
                report.best_step = step + 1;
                spec.provenance = format!(
                    "{provenance}; best validation mean IoU {:.4} at step {} of {}",
                    v.mean_iou,
                    step + 1,
                    cfg.steps
                );
                save_model(seg.model(), &spec, out_dir)?;
            }
            save_model(seg.model(), &spec, &out_dir.join(LAST_CHECKPOINT_DIR))?;
            report.val.push(v);
            report.elapsed_s = started.elapsed().as_secs_f64();
            write_history(&report, out_dir)?;
        }
        if out_of_time {
            if show_progress {
                bar.println("time budget spent: stopping early");
            }
            break;
        }
    }
    bar.finish();
    if let Some(cal) = &cfg.calibrate {
        // The kept checkpoint (best validation mean IoU) gets the offsets.
        let mut best = UnetSegmenter::load(out_dir)?;
        match fit_class_bias(&best, val_samples, cal) {
            Ok(fit) => {
                let line = format!(
                    "class bias fitted on {} validation images from {}-{} m: {}",
                    fit.images,
                    cal.height_range_m[0],
                    cal.height_range_m[1],
                    fit.describe()
                );
                if show_progress {
                    eprintln!("{line}; offsets {:?}", fit.class_bias);
                }
                best.set_class_bias(fit.class_bias.clone())?;
                best.set_blob_min_margin(fit.blob_min_margin.clone())?;
                best.set_shadow_roof_boost(fit.shadow_roof_boost)?;
                best.set_provenance(format!("{}; {line}", best.spec().provenance));
                best.save(out_dir)?;
                report.calibration = Some(fit);
            }
            // Too few validation images in the band (tiny test runs): keep zero offsets, and say so.
            Err(PerceptionError::BadConfig(m)) => {
                if show_progress {
                    eprintln!("class bias not fitted: {m}");
                }
            }
            Err(e) => return Err(e),
        }
    }
    report.elapsed_s = started.elapsed().as_secs_f64();
    write_history(&report, out_dir)?;
    Ok(report)
}

/// A pixel of a training image: `(image index, x, y)`.
type PixelRef = (u32, u16, u16);

/// Where rare-class pixels are, for crops placed around them.
struct RareCrops {
    /// `(class index, its pixels)` per rare class present in the data.
    classes: Vec<(usize, Vec<PixelRef>)>,
    /// Cumulative draw probabilities of `classes` (last 1), or empty to draw
    /// them uniformly (power 0: the draw of the recipes before the field).
    cumulative: Vec<f64>,
}

impl RareCrops {
    fn find(train: &[Prepared], hist: &[u64; AerialClass::COUNT], below: f64, power: f64) -> Self {
        let total = hist.iter().sum::<u64>().max(1) as f64;
        let mut classes: Vec<(usize, Vec<PixelRef>)> = (0..AerialClass::COUNT)
            .filter(|&c| hist[c] > 0 && (hist[c] as f64 / total) < below)
            .map(|c| (c, Vec::new()))
            .collect();
        for (i, p) in train.iter().enumerate() {
            let w = p.labels.width();
            for (k, l) in p.labels.as_slice().iter().enumerate() {
                if let Some((_, list)) = classes.iter_mut().find(|(c, _)| *c == l.index() as usize)
                {
                    list.push((i as u32, (k % w) as u16, (k / w) as u16));
                }
            }
        }
        classes.retain(|(_, list)| !list.is_empty());
        Self::with_power(classes, total, power)
    }

    /// The draw over `classes` (pixels out of `total`) for a frequency power.
    fn with_power(classes: Vec<(usize, Vec<PixelRef>)>, total: f64, power: f64) -> Self {
        let cumulative = if power > 0.0 {
            let w: Vec<f64> = classes
                .iter()
                .map(|(_, list)| (list.len() as f64 / total).powf(-power))
                .collect();
            let sum: f64 = w.iter().sum();
            w.iter()
                .scan(0.0, |acc, x| {
                    *acc += x / sum;
                    Some(*acc)
                })
                .collect()
        } else {
            Vec::new()
        };
        Self {
            classes,
            cumulative,
        }
    }

    /// Probability that a rare-class crop is placed on each rare class.
    fn shares(&self) -> Vec<f64> {
        if self.cumulative.is_empty() {
            let n = self.classes.len().max(1) as f64;
            return vec![1.0 / n; self.classes.len()];
        }
        let mut prev = 0.0;
        self.cumulative
            .iter()
            .map(|&c| {
                let s = c - prev;
                prev = c;
                s
            })
            .collect()
    }

    /// A rare class (uniformly, or by the frequency power), then one of its
    /// pixels: `(image, x, y)`.
    fn draw(&self, rng: &mut impl Rng) -> Option<(usize, usize, usize)> {
        if self.classes.is_empty() {
            return None;
        }
        let class = if self.cumulative.is_empty() {
            rng.random_range(0..self.classes.len())
        } else {
            let u: f64 = rng.random();
            self.cumulative
                .iter()
                .position(|&c| u < c)
                .unwrap_or(self.classes.len() - 1)
        };
        let (_, list) = &self.classes[class];
        let (i, x, y) = list[rng.random_range(0..list.len())];
        Some((i as usize, x as usize, y as usize))
    }
}

fn validate(
    seg: &UnetSegmenter,
    val: &[Prepared],
    inputs: &[Vec<f32>],
    step: usize,
) -> Result<ValPoint, PerceptionError> {
    let mut m = ConfusionMatrix::default();
    for (chunk, prepared) in inputs.chunks(VAL_BATCH).zip(val.chunks(VAL_BATCH)) {
        let preds = seg.predict_batch(chunk)?;
        for (p, truth) in preds.iter().zip(prepared) {
            m.add_all(truth.labels.as_slice(), p.as_slice());
        }
    }
    Ok(ValPoint {
        step,
        mean_iou: m.mean_iou(),
        pixel_accuracy: m.pixel_accuracy(),
        iou: AerialClass::ALL
            .iter()
            .map(|&c| (c.name().to_string(), m.iou(c)))
            .collect(),
    })
}

fn write_history(report: &TrainReport, out_dir: &Path) -> Result<(), PerceptionError> {
    let path = out_dir.join("history.json");
    let json = serde_json::to_string_pretty(report).map_err(|e| PerceptionError::BadJson {
        path: path.clone(),
        message: e.to_string(),
    })?;
    std::fs::write(&path, json).map_err(|e| PerceptionError::io(&path, e))?;
    let loss = Series {
        name: "training loss (class-weighted cross-entropy)".into(),
        points: report
            .train
            .iter()
            .map(|p| (p.step as f64, p.loss))
            .collect(),
    };
    plot_curves(
        &out_dir.join("loss.png"),
        "training loss",
        "step",
        "loss",
        &[loss],
    )?;
    let mut series = vec![
        Series {
            name: "val mean IoU (7 classes)".into(),
            points: report
                .val
                .iter()
                .map(|v| (v.step as f64, v.mean_iou))
                .collect(),
        },
        Series {
            name: "val pixel accuracy".into(),
            points: report
                .val
                .iter()
                .map(|v| (v.step as f64, v.pixel_accuracy))
                .collect(),
        },
    ];
    for c in crate::eval::SCORED_CLASSES {
        series.push(Series {
            name: format!("IoU {}", c.name()),
            points: report
                .val
                .iter()
                .filter_map(|v| {
                    v.iou
                        .iter()
                        .find(|(n, _)| n == c.name())
                        .and_then(|(_, x)| *x)
                        .map(|x| (v.step as f64, x))
                })
                .collect(),
        });
    }
    plot_curves(
        &out_dir.join("iou.png"),
        "validation",
        "step",
        "IoU / accuracy",
        &series,
    )
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn schedule_warms_up_then_decays_to_the_floor() {
        let cfg = TrainConfig {
            steps: 1000,
            warmup_steps: 100,
            ..TrainConfig::default()
        };
        assert!(cfg.lr_at(0) < cfg.lr_at(50));
        assert!((cfg.lr_at(99) - cfg.learning_rate).abs() < 1e-12);
        assert!(cfg.lr_at(500) < cfg.learning_rate && cfg.lr_at(500) > cfg.lr_at(900));
        let floor = cfg.learning_rate * cfg.final_lr_fraction;
        assert!((cfg.lr_at(999) - floor).abs() < 1e-4 * cfg.learning_rate);
        // Half the time budget spent at step 200: the schedule is half-way down.
        let mid = floor + (cfg.learning_rate - floor) * 0.5;
        assert!((cfg.lr_at_progress(200, 0.5) - mid).abs() < 1e-9);
        assert!((cfg.lr_at_progress(200, 1.5) - floor).abs() < 1e-9);
    }

    #[test]
    fn rare_crops_follow_the_frequency_power() {
        // Each class's pixels lie in their own image, so a draw names its class.
        let list = |image: u32, n: usize| -> Vec<PixelRef> {
            (0..n).map(|i| (image, i as u16, 0)).collect()
        };
        let classes = || vec![(3, list(0, 10)), (5, list(1, 40)), (6, list(2, 160))];
        // Power 0: uniform, one `random_range` per class draw as before the field.
        let uniform = RareCrops::with_power(classes(), 10_000.0, 0.0);
        assert_eq!(uniform.shares(), vec![1.0 / 3.0; 3]);
        let mut a = ChaCha8Rng::seed_from_u64(7);
        let mut b = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..50 {
            let got = uniform.draw(&mut a).unwrap();
            let (_, l) = &uniform.classes[b.random_range(0..3)];
            let (i, x, y) = l[b.random_range(0..l.len())];
            assert_eq!(got, (i as usize, x as usize, y as usize));
        }
        // Power 0.5: shares go as 1/sqrt(frequency), 4 : 2 : 1 here, and the
        // draws follow them.
        let weighted = RareCrops::with_power(classes(), 10_000.0, 0.5);
        let shares = weighted.shares();
        for (s, want) in shares.iter().zip([4.0 / 7.0, 2.0 / 7.0, 1.0 / 7.0]) {
            assert!((s - want).abs() < 1e-9, "{shares:?}");
        }
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut hits = [0usize; 3];
        let n = 20_000;
        for _ in 0..n {
            let (image, _, _) = weighted.draw(&mut rng).unwrap();
            hits[image] += 1;
        }
        for (h, want) in hits.iter().zip(&shares) {
            let f = *h as f64 / n as f64;
            assert!((f - want).abs() < 0.015, "{hits:?} against {shares:?}");
        }
    }

    #[test]
    fn rare_classes_weigh_more_within_bounds() {
        let mut h = [0u64; AerialClass::COUNT];
        h[0] = 1000;
        h[1] = 1000;
        h[2] = 100;
        h[3] = 1;
        let w = class_weights(&h, 0.5, 5.0);
        assert!(w[3] > w[2] && w[2] > w[0]);
        assert!(w[3] <= 5.0 && w[0] >= 0.2);
        assert_eq!(w[7], 1.0);
    }

    #[test]
    fn bad_configs_are_rejected() {
        let ok = TrainConfig::default();
        ok.validate().unwrap();
        assert!(
            TrainConfig {
                crop_px: 100,
                ..ok.clone()
            }
            .validate()
            .is_err()
        );
        assert!(
            TrainConfig {
                crop_px: 512,
                ..ok.clone()
            }
            .validate()
            .is_err()
        );
        assert!(
            TrainConfig {
                learning_rate: 0.0,
                ..ok
            }
            .validate()
            .is_err()
        );
    }
}
