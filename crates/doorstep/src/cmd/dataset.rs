//! `doorstep dataset aerial`: render a labelled aerial dataset for the
//! segmenter; `doorstep dataset doors`: front-camera images with door boxes
//! for the door detector.

use anyhow::{Context, bail};
use clap::{Args, Subcommand};
use doorstep_sim::dataset::{AerialDatasetParams, split_seeds, write_aerial_dataset};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;

/// Arguments of `doorstep dataset`.
#[derive(Args, Debug)]
pub struct DatasetArgs {
    /// Which dataset.
    #[command(subcommand)]
    pub kind: DatasetKind,
}

/// The datasets `doorstep dataset` can make.
#[derive(Subcommand, Debug)]
pub enum DatasetKind {
    /// Aerial images of generated neighborhoods with per-pixel labels and roof shadow masks.
    Aerial(AerialArgs),
    /// Front-camera images round generated houses with the box of every door
    /// seen whole, YOLO layout (class 0 door, 1 garage door).
    Doors(DoorsArgs),
}

/// Arguments of `doorstep dataset doors`.
#[derive(Args, Debug)]
pub struct DoorsArgs {
    /// Scene seeds `A..B` (both ends included), split contiguously into
    /// train, val and test; must not touch any benchmark suite's houses.
    #[arg(long, default_value = "3001..3400")]
    pub seeds: String,
    /// Output directory.
    #[arg(long, default_value = "data/doors")]
    pub out: PathBuf,
    /// Fraction of the seeds used for validation.
    #[arg(long, default_value_t = 0.05)]
    pub val_fraction: f64,
    /// Fraction of the seeds held out for testing.
    #[arg(long, default_value_t = 0.1)]
    pub test_fraction: f64,
    /// Sun positions per house.
    #[arg(long, default_value_t = 2)]
    pub suns: usize,
    /// Views per sun.
    #[arg(long, default_value_t = 6)]
    pub views: usize,
}

/// Arguments of `doorstep dataset aerial`.
#[derive(Args, Debug)]
pub struct AerialArgs {
    /// Scene seeds `A..B` (both ends included), split contiguously into train, val
    /// and test; must not touch paper-20 (1..20).
    #[arg(long, default_value = "1001..1200")]
    pub seeds: String,
    /// Output directory.
    #[arg(long, default_value = "data/aerial")]
    pub out: PathBuf,
    /// Fraction of the seeds used for validation.
    #[arg(long, default_value_t = 0.05)]
    pub val_fraction: f64,
    /// Fraction of the seeds held out for testing.
    #[arg(long, default_value_t = 0.1)]
    pub test_fraction: f64,
    /// Stored image side (pixels).
    #[arg(long, default_value_t = 256)]
    pub image_px: u32,
    /// Render at this multiple of the stored size and shrink (anti-aliasing).
    #[arg(long, default_value_t = 2)]
    pub render_scale: u32,
    /// Sun positions per scene.
    #[arg(long, default_value_t = 2)]
    pub suns: usize,
    /// Views per sun.
    #[arg(long, default_value_t = 4)]
    pub views: usize,
    /// Do not store the full-resolution renders (`*_full.png`, the camera's
    /// own frames). Without them the dataset is a quarter of the size, but a
    /// network whose full-resolution branch reads the camera frame cannot
    /// train or be evaluated on it.
    #[arg(long)]
    pub no_full_render: bool,
}

/// Parses `A..B` or `A..=B` (both inclusive).
pub fn parse_seed_range(text: &str) -> anyhow::Result<(u64, u64)> {
    let (a, b) = text
        .split_once("..")
        .with_context(|| format!("seed range {text:?} must look like 1001..1200"))?;
    let b = b.trim_start_matches('=');
    let first: u64 = a
        .trim()
        .parse()
        .with_context(|| format!("bad first seed in {text:?}"))?;
    let last: u64 = b
        .trim()
        .parse()
        .with_context(|| format!("bad last seed in {text:?}"))?;
    if last < first {
        bail!("seed range {text:?} is empty");
    }
    Ok((first, last))
}

/// Runs `doorstep dataset`.
pub fn run(args: &DatasetArgs) -> anyhow::Result<()> {
    match &args.kind {
        DatasetKind::Aerial(a) => run_aerial(a),
        DatasetKind::Doors(a) => run_doors(a),
    }
}

fn run_doors(a: &DoorsArgs) -> anyhow::Result<()> {
    use doorstep_sim::door_dataset::{DoorDatasetParams, write_door_dataset};
    let (first, last) = parse_seed_range(&a.seeds)?;
    let seeds = split_seeds(first, last, a.val_fraction, a.test_fraction)?;
    let params = DoorDatasetParams {
        suns_per_scene: a.suns,
        views_per_sun: a.views,
        ..DoorDatasetParams::default()
    };
    let command = format!(
        "{} (doorstep {})",
        std::env::args().collect::<Vec<_>>().join(" "),
        env!("CARGO_PKG_VERSION")
    );
    let bar = ProgressBar::new(seeds.train.len() + seeds.val.len() + seeds.test.len());
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{wide_bar}] {pos}/{len} houses eta {eta_precise}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let manifest = write_door_dataset(&a.out, seeds, &params, &command, |done, _| {
        bar.set_position(done)
    })
    .with_context(|| format!("writing the door dataset to {}", a.out.display()))?;
    bar.finish();
    for (split, c) in &manifest.counts {
        println!(
            "{split:<5} {} images: {} doors, {} garage doors, {} images with no box",
            c.images, c.doors, c.garage_doors, c.without_boxes
        );
    }
    println!("wrote {} (YOLO layout; manifest.json)", a.out.display());
    Ok(())
}

fn run_aerial(a: &AerialArgs) -> anyhow::Result<()> {
    let (first, last) = parse_seed_range(&a.seeds)?;
    let seeds = split_seeds(first, last, a.val_fraction, a.test_fraction)?;
    let params = AerialDatasetParams {
        image_px: a.image_px,
        render_scale: a.render_scale,
        suns_per_scene: a.suns,
        views_per_sun: a.views,
        keep_full_render: !a.no_full_render,
        ..AerialDatasetParams::default()
    };
    let command: Vec<String> = std::env::args().collect();
    let note = format!(
        "{} (doorstep {})",
        command.join(" "),
        env!("CARGO_PKG_VERSION")
    );
    let bar = ProgressBar::new(seeds.train.len() + seeds.val.len() + seeds.test.len());
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{wide_bar}] {pos}/{len} scenes eta {eta_precise}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let manifest = write_aerial_dataset(&a.out, seeds, &params, &note, |done, _| {
        bar.set_position(done)
    })
    .with_context(|| format!("writing the aerial dataset to {}", a.out.display()))?;
    bar.finish();
    println!(
        "wrote {} images to {} (train seeds {}..{}, val {}..{}, test {}..{})",
        manifest.samples.len(),
        a.out.display(),
        seeds.train.first,
        seeds.train.last,
        seeds.val.first,
        seeds.val.last,
        seeds.test.first,
        seeds.test.last
    );
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn seed_ranges_parse_inclusively() {
        assert_eq!(parse_seed_range("1001..1200").unwrap(), (1001, 1200));
        assert_eq!(parse_seed_range("5..=5").unwrap(), (5, 5));
        assert!(parse_seed_range("9..3").is_err());
        assert!(parse_seed_range("abc").is_err());
    }
}
