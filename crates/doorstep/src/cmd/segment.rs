//! `doorstep segment`: segment any aerial photo with the learned segmenter.

use anyhow::{Context, bail};
use clap::Args;
use doorstep_core::AerialClass;
use doorstep_perception::UnetSegmenter;
use doorstep_perception::data::read_rgb;
use doorstep_perception::plots::{OVERLAY_ALPHA, save_png};
use std::path::PathBuf;

/// Arguments of `doorstep segment`.
#[derive(Args, Debug)]
pub struct SegmentArgs {
    /// The photo (PNG or JPEG, any size), taken looking straight down.
    #[arg(long)]
    pub image: PathBuf,
    /// Camera height above the ground (m); with `--hfov` it sets the ground
    /// scale, and the photo is rescaled to the training scale. Leave it out for
    /// photos like the drone's own (512 px, 90 deg, 5-40 m): the network was
    /// trained on those as they come, and rescaling them costs accuracy.
    #[arg(long)]
    pub height: Option<f32>,
    /// Horizontal field of view of the photo (deg).
    #[arg(long, default_value_t = 90.0)]
    pub hfov: f32,
    /// Output directory (mask.png, overlay.png, labels.png, summary.json).
    #[arg(long, default_value = "out/segment")]
    pub out: PathBuf,
    /// Model directory (default: the weights compiled into this binary).
    #[arg(long)]
    pub model: Option<PathBuf>,
}

/// Runs `doorstep segment`.
pub fn run(a: &SegmentArgs) -> anyhow::Result<()> {
    if !(a.hfov > 1.0 && a.hfov < 170.0) {
        bail!("--hfov {} must be between 1 and 170 degrees", a.hfov);
    }
    let seg = match &a.model {
        Some(dir) => UnetSegmenter::load(dir)?,
        None => UnetSegmenter::load_default()?,
    };
    let img = read_rgb(&a.image)?;
    let ground_width_m = a
        .height
        .map(|h| 2.0 * h * (a.hfov.to_radians() / 2.0).tan())
        .filter(|w| w.is_finite() && *w > 0.0);
    if a.height.is_some() && ground_width_m.is_none() {
        bail!("--height must be a positive number of metres");
    }
    // With the ground scale known, run the network at the scale it was trained at.
    let labels = match ground_width_m {
        Some(w) => seg.segment_image_at_gsd(&img, w / img.width() as f32)?,
        None => seg.segment_image(&img)?,
    };
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    save_png(&labels.to_rgb(), &a.out.join("mask.png"))?;
    save_png(
        &labels.overlay(&img, OVERLAY_ALPHA),
        &a.out.join("overlay.png"),
    )?;
    labels
        .to_index_image()
        .save(a.out.join("labels.png"))
        .context("writing labels.png")?;
    let hist = labels.histogram();
    let total = hist.iter().sum::<usize>().max(1) as f64;
    let px_area_m2 = ground_width_m.map(|w| (w as f64 / img.width() as f64).powi(2));
    let classes: serde_json::Map<String, serde_json::Value> = AerialClass::ALL
        .iter()
        .map(|c| {
            let n = hist[c.index() as usize];
            let mut o = serde_json::Map::new();
            o.insert("fraction".into(), (n as f64 / total).into());
            if let Some(a) = px_area_m2 {
                o.insert("area_m2".into(), (n as f64 * a).into());
            }
            (c.name().to_string(), serde_json::Value::Object(o))
        })
        .collect();
    let summary = serde_json::json!({
        "image": a.image.display().to_string(),
        "width": img.width(),
        "height": img.height(),
        "ground_width_m": ground_width_m,
        "segmenter": seg.spec().provenance,
        "classes": classes,
    });
    let text = serde_json::to_string_pretty(&summary)?;
    std::fs::write(a.out.join("summary.json"), &text).context("writing summary.json")?;
    println!("{text}");
    Ok(())
}
