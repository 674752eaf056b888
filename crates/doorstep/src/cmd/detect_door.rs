//! `doorstep detect-door`: the learned door detector on one photo, its
//! boxes drawn with their kind and score.

use anyhow::Context;
use clap::Args;
use doorstep_perception::door::{DoorDetection, DoorKind};
use plotters::prelude::*;
use std::path::PathBuf;

/// Colour of a door's box.
const DOOR_RGB: RGBColor = RGBColor(40, 220, 60);
/// Colour of a garage door's box.
const GARAGE_RGB: RGBColor = RGBColor(240, 140, 20);
/// Label text height (px).
const LABEL_PX: u32 = 14;

/// Arguments of `doorstep detect-door`.
#[derive(Args, Debug)]
pub struct DetectDoorArgs {
    /// The photo (PNG or JPEG, any size).
    #[arg(long)]
    pub image: PathBuf,
    /// Where the photo with its boxes goes (default: `out/detect-door/STEM-doors.png`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Model directory (default: the shipped models/door-detector).
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Score threshold (default: the model's operating threshold).
    #[arg(long)]
    pub threshold: Option<f32>,
}

/// Runs `doorstep detect-door`.
pub fn run(a: &DetectDoorArgs) -> anyhow::Result<()> {
    let det = doorstep::episode::load_door_detector(a.model.as_deref())?;
    let threshold = a.threshold.unwrap_or(det.spec().score_threshold);
    anyhow::ensure!(
        (0.0..=1.0).contains(&threshold),
        "--threshold {threshold}: give a score between 0 and 1"
    );
    let photo = image::open(&a.image)
        .with_context(|| format!("reading {}", a.image.display()))?
        .to_rgb8();
    let started = std::time::Instant::now();
    let found = det.detect_image(&photo, threshold);
    let ms = started.elapsed().as_secs_f64() * 1e3;
    let out = match &a.out {
        Some(p) => p.clone(),
        None => {
            let stem = a
                .image
                .file_stem()
                .map_or_else(|| "photo".into(), |s| s.to_string_lossy().into_owned());
            PathBuf::from("out/detect-door").join(format!("{stem}-doors.png"))
        }
    };
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let drawn = draw_detections(photo, &found)?;
    drawn
        .save(&out)
        .with_context(|| format!("writing {}", out.display()))?;
    for d in &found {
        println!(
            "{:<11} {:.2}  ({:.0}, {:.0})-({:.0}, {:.0})",
            kind_name(d.kind),
            d.score,
            d.bbox.u_min,
            d.bbox.v_min,
            d.bbox.u_max,
            d.bbox.v_max
        );
    }
    println!(
        "{} detections at threshold {threshold:.2} in {ms:.1} ms; drawn in {}",
        found.len(),
        out.display()
    );
    Ok(())
}

fn kind_name(k: DoorKind) -> &'static str {
    match k {
        DoorKind::Door => "door",
        DoorKind::GarageDoor => "garage-door",
    }
}

/// The photo with each detection's box and a `kind score` label above it.
fn draw_detections(
    photo: doorstep_core::RgbImage,
    found: &[DoorDetection],
) -> anyhow::Result<doorstep_core::RgbImage> {
    let (w, h) = (photo.width(), photo.height());
    let mut buf = photo.into_raw();
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let thick = (w.max(h) / 300).max(2);
        for d in found {
            let color = match d.kind {
                DoorKind::Door => DOOR_RGB,
                DoorKind::GarageDoor => GARAGE_RGB,
            };
            let b = d.bbox;
            let (x0, y0, x1, y1) = (
                b.u_min as i32,
                b.v_min as i32,
                b.u_max as i32,
                b.v_max as i32,
            );
            root.draw(&Rectangle::new(
                [(x0, y0), (x1, y1)],
                color.stroke_width(thick),
            ))
            .map_err(|e| anyhow::anyhow!("drawing a box: {e}"))?;
            let label = format!("{} {:.2}", kind_name(d.kind), d.score);
            let ty = (y0 - LABEL_PX as i32 - 2).max(0);
            let width_px = (label.len() as u32 * LABEL_PX * 6 / 10 + 4) as i32;
            // Kept inside the photo: a box at the right edge has its label to its left.
            let lx = x0.min(w as i32 - width_px).max(0);
            root.draw(&Rectangle::new(
                [(lx, ty), (lx + width_px, ty + LABEL_PX as i32 + 2)],
                color.filled(),
            ))
            .map_err(|e| anyhow::anyhow!("drawing a label: {e}"))?;
            root.draw(&Text::new(
                label,
                (lx + 2, ty + 1),
                ("sans-serif", LABEL_PX).into_font().color(&BLACK),
            ))
            .map_err(|e| {
                anyhow::anyhow!("drawing a label (is a sans-serif font installed?): {e}")
            })?;
        }
        root.present()
            .map_err(|e| anyhow::anyhow!("drawing the boxes: {e}"))?;
    }
    doorstep_core::RgbImage::from_raw(w, h, buf).context("the drawn photo lost its size (a bug)")
}
