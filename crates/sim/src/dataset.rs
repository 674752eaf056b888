//! Writing aerial segmentation datasets from generated neighborhoods.
//!
//! For every scene seed the generator builds a neighborhood; the sun is
//! redrawn a few times (so shadows fall every way), and for each sun the
//! downward camera is placed over random points of the recipient's lot at
//! random heights (mostly 20-30 m, the paper's survey altitude, some 5-40 m)
//! and yaws. Views are rendered at `render_scale` times the stored size and
//! shrunk with the same triangle filter the segmenter uses on real frames, so
//! the stored images look like a 512-pixel camera frame resized for the
//! network. Labels are the majority class of each block; a pixel's shadow
//! flag (stored for roof pixels only, the paper's failure case) says whether a
//! ray toward the sun is blocked. The layout is [`doorstep_core::dataset`].

use crate::generate::{DEV_20, FRESH_40, GeneratorParams, HOLDOUT_40, PAPER_20, TUNE_60, generate};
use crate::geometry::Lighting;
use crate::render::{CameraView, RenderOutput, Renderer};
use doorstep_core::dataset::{
    DATASET_FORMAT, DatasetManifest, MANIFEST_FILE, SampleInfo, SeedRange, Split, SplitSeeds,
};
use doorstep_core::rng::derive_seed;
use doorstep_core::{AerialClass, Intrinsics, LabelMap, Pose};
use glam::{Vec2, Vec3};
use image::{GrayImage, Luma, RgbImage, imageops::FilterType};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Mask value of a shadowed pixel.
const SHADOW_ON: u8 = 255;
/// A surface whose normal makes at most this cosine with the sun direction is
/// self-shadowed (lit by the sky only).
const SELF_SHADOW_COS: f32 = 0.0;
/// Shadow rays start this far off the surface along its normal (m).
const SHADOW_RAY_OFFSET_M: f32 = 0.05;
/// Shadow rays stop after this distance (m): nothing in a neighborhood is taller.
const SHADOW_RAY_MAX_M: f32 = 200.0;
/// Attempts at drawing a camera position inside the lot polygon.
const POSITION_TRIES: usize = 64;

/// How a dataset is rendered.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct AerialDatasetParams {
    /// Stored image side (pixels, square).
    pub image_px: u32,
    /// Views are rendered at `image_px * render_scale` and shrunk.
    pub render_scale: u32,
    /// Horizontal field of view (deg).
    pub hfov_deg: f32,
    /// Sun positions per scene.
    pub suns_per_scene: usize,
    /// Views per sun.
    pub views_per_sun: usize,
    /// The main height band (m).
    pub height_m: [f32; 2],
    /// The wide height band (m), used for `wide_fraction` of the views.
    pub wide_height_m: [f32; 2],
    /// Fraction of views from the wide band.
    pub wide_fraction: f32,
    /// Camera positions are drawn in the recipient lot grown by this margin (m).
    pub lot_margin_m: f32,
    /// Also store each view as rendered, before shrinking (`*_full.png`):
    /// the camera's own frame, which a network with a full-resolution input
    /// branch reads beside the stored image.
    pub keep_full_render: bool,
    /// The neighborhood generator's parameters.
    pub generator: GeneratorParams,
}

impl Default for AerialDatasetParams {
    fn default() -> Self {
        Self {
            image_px: 256,
            render_scale: 2,
            hfov_deg: 90.0,
            suns_per_scene: 2,
            views_per_sun: 4,
            height_m: [20.0, 30.0],
            wide_height_m: [5.0, 40.0],
            wide_fraction: 0.25,
            lot_margin_m: 3.0,
            keep_full_render: true,
            generator: GeneratorParams::default(),
        }
    }
}

/// Why a dataset could not be written.
#[derive(Debug, thiserror::Error)]
pub enum DatasetError {
    /// A file could not be written.
    #[error("cannot write {path}: {message}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The seed ranges are unusable.
    #[error("bad seed ranges: {0}")]
    Seeds(String),
    /// A parameter is out of range.
    #[error("bad dataset parameter: {0}")]
    Params(String),
}

fn write_err(path: &Path, e: impl std::fmt::Display) -> DatasetError {
    DatasetError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Splits `first..=last` into contiguous train/val/test ranges with the given
/// fractions for val and test (each at least one seed); refuses ranges that
/// touch the evaluation suite `paper-20`.
pub fn split_seeds(
    first: u64,
    last: u64,
    val_fraction: f64,
    test_fraction: f64,
) -> Result<SplitSeeds, DatasetError> {
    let all = SeedRange { first, last };
    let paper = SeedRange {
        first: *PAPER_20.start(),
        last: *PAPER_20.end(),
    };
    if all.overlaps(&paper) {
        return Err(DatasetError::Seeds(format!(
            "{first}..{last} overlaps paper-20 ({}..{}), the evaluation suite; use seeds above {}",
            paper.first, paper.last, paper.last
        )));
    }
    let dev = SeedRange {
        first: *DEV_20.start(),
        last: *DEV_20.end(),
    };
    if all.overlaps(&dev) {
        return Err(DatasetError::Seeds(format!(
            "{first}..{last} overlaps the development houses ({}..{}), on which variants are \
             chosen; use seeds above {}",
            dev.first, dev.last, dev.last
        )));
    }
    let fresh = SeedRange {
        first: *FRESH_40.start(),
        last: *FRESH_40.end(),
    };
    if all.overlaps(&fresh) {
        return Err(DatasetError::Seeds(format!(
            "{first}..{last} overlaps the held-out development houses ({}..{}); use seeds \
             above {}",
            fresh.first, fresh.last, fresh.last
        )));
    }
    let tune = SeedRange {
        first: *TUNE_60.start(),
        last: *TUNE_60.end(),
    };
    if all.overlaps(&tune) {
        return Err(DatasetError::Seeds(format!(
            "{first}..{last} overlaps the tuning houses ({}..{}), on which the planner is \
             tuned; use seeds above {}",
            tune.first, tune.last, tune.last
        )));
    }
    let holdout = SeedRange {
        first: *HOLDOUT_40.start(),
        last: *HOLDOUT_40.end(),
    };
    if all.overlaps(&holdout) {
        return Err(DatasetError::Seeds(format!(
            "{first}..{last} overlaps the second held-out houses ({}..{}); use seeds above {}",
            holdout.first, holdout.last, holdout.last
        )));
    }
    let n = all.len();
    if n < 3 {
        return Err(DatasetError::Seeds(format!(
            "{first}..{last} has {n} seeds; train, val and test need at least one each"
        )));
    }
    let count = |f: f64| ((n as f64 * f).round() as u64).max(1);
    let (n_val, n_test) = (count(val_fraction), count(test_fraction));
    if n_val + n_test >= n {
        return Err(DatasetError::Seeds(format!(
            "{n} seeds leave none for training after {n_val} val and {n_test} test"
        )));
    }
    let train_last = last - n_val - n_test;
    let seeds = SplitSeeds {
        train: SeedRange {
            first,
            last: train_last,
        },
        val: SeedRange {
            first: train_last + 1,
            last: train_last + n_val,
        },
        test: SeedRange {
            first: train_last + n_val + 1,
            last,
        },
    };
    debug_assert!(seeds.are_disjoint());
    Ok(seeds)
}

/// A random sun and sky (wider than the generator's own draw).
pub fn random_lighting(rng: &mut impl Rng) -> Lighting {
    let warm = rng.random_range(0.0..0.2f32);
    let haze = rng.random_range(0.0..0.12f32);
    Lighting {
        sun_azimuth_rad: rng.random_range(0.0..std::f32::consts::TAU),
        sun_elevation_rad: rng.random_range(20f32..75.0).to_radians(),
        sun_intensity: rng.random_range(0.75..1.25),
        sun_color: [1.0, 1.0 - 0.4 * warm, 1.0 - warm],
        ambient_intensity: rng.random_range(0.2..0.45),
        sky_color: [0.8 + haze, 0.87 + 0.5 * haze, 1.0],
        exposure: rng.random_range(0.85..1.15),
    }
}

fn inside(poly: &[Vec2], p: Vec2) -> bool {
    crate::render::ground::point_in_polygon(p, poly)
}

/// A random camera xy over the lot (within `margin_m` of its polygon).
fn random_position(boundary: &[Vec2], margin_m: f32, rng: &mut impl Rng) -> Vec2 {
    let (mut lo, mut hi) = (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN));
    for &p in boundary {
        lo = lo.min(p);
        hi = hi.max(p);
    }
    if lo.x > hi.x {
        return Vec2::ZERO;
    }
    let (lo, hi) = (lo - Vec2::splat(margin_m), hi + Vec2::splat(margin_m));
    let draw = |rng: &mut dyn rand::RngCore| {
        Vec2::new(rng.random_range(lo.x..=hi.x), rng.random_range(lo.y..=hi.y))
    };
    let centroid = boundary.iter().copied().sum::<Vec2>() / boundary.len() as f32;
    for _ in 0..POSITION_TRIES {
        let p = draw(rng);
        let near = boundary.iter().any(|&q| q.distance(p) <= margin_m) || inside(boundary, p);
        if near {
            return p;
        }
    }
    centroid
}

/// Majority class of each `scale x scale` block (ties: lowest class index).
pub fn downsample_labels(labels: &LabelMap, scale: usize) -> LabelMap {
    let (w, h) = (labels.width() / scale, labels.height() / scale);
    LabelMap::from_fn(w, h, |u, v| {
        let mut count = [0u32; AerialClass::COUNT];
        for dv in 0..scale {
            for du in 0..scale {
                if let Some(c) = labels.get(u * scale + du, v * scale + dv) {
                    count[c.index() as usize] += 1;
                }
            }
        }
        let best = (0..AerialClass::COUNT).max_by_key(|&i| (count[i], std::cmp::Reverse(i)));
        best.and_then(|i| AerialClass::from_index(i as u8))
            .unwrap_or(AerialClass::Other)
    })
}

/// The shadow mask of a render: for each pixel labelled roof in the stored
/// (downsampled) labels, whether most of its roof sub-pixels cannot see the sun.
fn roof_shadow_mask(
    renderer: &Renderer,
    view: &CameraView,
    out: &RenderOutput,
    stored: &LabelMap,
    scale: usize,
    to_sun: Vec3,
) -> GrayImage {
    let (w, h) = (stored.width(), stored.height());
    let mut mask = GrayImage::new(w as u32, h as u32);
    for v in 0..h {
        for u in 0..w {
            if stored.get(u, v) != Some(AerialClass::Roof) {
                continue;
            }
            let (mut roof, mut dark) = (0, 0);
            for dv in 0..scale {
                for du in 0..scale {
                    let (x, y) = (u * scale + du, v * scale + dv);
                    if out.labels.get(x, y) != Some(AerialClass::Roof) {
                        continue;
                    }
                    // Re-cast the pixel's ray for the surface normal: a roof face
                    // turned away from the sun is as dark as a cast shadow.
                    let (origin, dir) = view.ray(x as f32 + 0.5, y as f32 + 0.5);
                    let Some(hit) = renderer.cast_ray(origin, dir, SHADOW_RAY_MAX_M) else {
                        continue;
                    };
                    roof += 1;
                    let facing_away = hit.normal.dot(to_sun) <= SELF_SHADOW_COS;
                    let start = hit.point + hit.normal * SHADOW_RAY_OFFSET_M;
                    if facing_away || renderer.cast_ray(start, to_sun, SHADOW_RAY_MAX_M).is_some() {
                        dark += 1;
                    }
                }
            }
            if roof > 0 && 2 * dark >= roof {
                mask.put_pixel(u as u32, v as u32, Luma([SHADOW_ON]));
            }
        }
    }
    mask
}

/// Renders the dataset into `out_dir` and writes its manifest. `progress` is
/// called with (scenes done, scenes total) after each scene.
pub fn write_aerial_dataset(
    out_dir: &Path,
    seeds: SplitSeeds,
    params: &AerialDatasetParams,
    generator_note: &str,
    mut progress: impl FnMut(u64, u64),
) -> Result<DatasetManifest, DatasetError> {
    if !seeds.are_disjoint() {
        return Err(DatasetError::Seeds(format!(
            "split ranges overlap: {seeds:?}"
        )));
    }
    if params.image_px == 0
        || params.render_scale == 0
        || params.views_per_sun == 0
        || params.suns_per_scene == 0
    {
        return Err(DatasetError::Params(
            "image_px, render_scale, views_per_sun and suns_per_scene must be positive".into(),
        ));
    }
    if !(params.hfov_deg > 1.0 && params.hfov_deg < 170.0) {
        return Err(DatasetError::Params(format!(
            "hfov_deg {} must be in (1, 170)",
            params.hfov_deg
        )));
    }
    for split in [Split::Train, Split::Val, Split::Test] {
        let d = out_dir.join(split.name());
        std::fs::create_dir_all(&d).map_err(|e| write_err(&d, e))?;
    }
    let render_px = params.image_px * params.render_scale;
    let intrinsics = Intrinsics::from_hfov(render_px, render_px, params.hfov_deg.to_radians());
    let scale = params.render_scale as usize;
    let total: u64 = [Split::Train, Split::Val, Split::Test]
        .iter()
        .map(|&s| seeds.get(s).len())
        .sum();
    let mut done = 0;
    let mut samples = Vec::new();
    for split in [Split::Train, Split::Val, Split::Test] {
        for seed in seeds.get(split).range() {
            let mut scene = generate(seed, &params.generator);
            let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, "aerial-dataset"));
            let boundary = scene
                .lots
                .get(scene.recipient as usize)
                .map(|l| l.boundary.clone())
                .unwrap_or_default();
            for sun in 0..params.suns_per_scene {
                // The first sun is the scene's own; the others are redrawn.
                if sun > 0 {
                    scene.lighting = random_lighting(&mut rng);
                }
                let renderer = Renderer::new(&scene.build_geometry());
                let mut poses = Vec::new();
                for _ in 0..params.views_per_sun {
                    let band = if rng.random::<f32>() < params.wide_fraction {
                        params.wide_height_m
                    } else {
                        params.height_m
                    };
                    let height = rng.random_range(band[0]..=band[1].max(band[0]));
                    let xy = random_position(&boundary, params.lot_margin_m, &mut rng);
                    let yaw = rng.random_range(0.0..std::f32::consts::TAU);
                    poses.push(Pose::new(xy.extend(height), yaw));
                }
                let views: Vec<CameraView> = poses
                    .iter()
                    .map(|p| CameraView::down_with(p, intrinsics))
                    .collect();
                let outputs = renderer.render_many(&views);
                let to_sun = scene.lighting.to_sun();
                for (k, ((out, view), pose)) in outputs.iter().zip(&views).zip(&poses).enumerate() {
                    let stem = format!("{}/{seed:06}_{sun}_{k}", split.name());
                    let rgb: RgbImage = image::imageops::resize(
                        &out.rgb,
                        params.image_px,
                        params.image_px,
                        FilterType::Triangle,
                    );
                    let labels = downsample_labels(&out.labels, scale);
                    let shadow = roof_shadow_mask(&renderer, view, out, &labels, scale, to_sun);
                    let (full, label_full) = if params.keep_full_render && scale > 1 {
                        let rel = format!("{stem}_full.png");
                        let path = out_dir.join(&rel);
                        out.rgb.save(&path).map_err(|e| write_err(&path, e))?;
                        let rel_label = format!("{stem}_full_label.png");
                        let path = out_dir.join(&rel_label);
                        out.labels
                            .to_index_image()
                            .save(&path)
                            .map_err(|e| write_err(&path, e))?;
                        (Some(rel), Some(rel_label))
                    } else {
                        (None, None)
                    };
                    let files = [
                        (format!("{stem}.png"), image::DynamicImage::ImageRgb8(rgb)),
                        (
                            format!("{stem}_label.png"),
                            image::DynamicImage::ImageLuma8(labels.to_index_image()),
                        ),
                        (
                            format!("{stem}_shadow.png"),
                            image::DynamicImage::ImageLuma8(shadow),
                        ),
                    ];
                    for (rel, img) in &files {
                        let path = out_dir.join(rel);
                        img.save(&path).map_err(|e| write_err(&path, e))?;
                    }
                    samples.push(SampleInfo {
                        image: files[0].0.clone(),
                        label: files[1].0.clone(),
                        shadow: Some(files[2].0.clone()),
                        image_full: full,
                        label_full,
                        split,
                        seed,
                        height_m: pose.position.z,
                        hfov_deg: params.hfov_deg,
                        yaw_rad: pose.yaw,
                        sun_elevation_rad: scene.lighting.sun_elevation_rad,
                    });
                }
            }
            done += 1;
            progress(done, total);
        }
    }
    let manifest = DatasetManifest {
        format: DATASET_FORMAT.to_string(),
        classes: AerialClass::ALL
            .iter()
            .map(|c| c.name().to_string())
            .collect(),
        width: params.image_px,
        height: params.image_px,
        seeds,
        generator: generator_note.to_string(),
        samples,
    };
    let path = out_dir.join(MANIFEST_FILE);
    let json = serde_json::to_string_pretty(&manifest).map_err(|e| write_err(&path, e))?;
    std::fs::write(&path, json).map_err(|e| write_err(&path, e))?;
    Ok(manifest)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn seed_splits_are_disjoint_cover_the_range_and_avoid_paper_20() {
        let s = split_seeds(301, 400, 0.1, 0.1).unwrap();
        assert!(s.are_disjoint());
        assert_eq!(s.train.first, 301);
        assert_eq!(s.test.last, 400);
        assert_eq!(s.train.len() + s.val.len() + s.test.len(), 100);
        assert_eq!((s.val.len(), s.test.len()), (10, 10));
        assert!(split_seeds(15, 60, 0.1, 0.1).is_err());
        assert!(split_seeds(200, 201, 0.1, 0.1).is_err());
        // Nor the development houses.
        assert!(split_seeds(100, 199, 0.1, 0.1).is_err());
        // Nor the held-out development houses.
        let e = split_seeds(121, 220, 0.1, 0.1).unwrap_err().to_string();
        assert!(e.contains("held-out development houses (121..160)"), "{e}");
        // Nor the tuning houses.
        let e = split_seeds(161, 260, 0.1, 0.1).unwrap_err().to_string();
        assert!(e.contains("tuning houses (201..260)"), "{e}");
        assert!(split_seeds(161, 200, 0.1, 0.1).is_ok());
        // Nor the second held-out houses.
        let e = split_seeds(300, 399, 0.1, 0.1).unwrap_err().to_string();
        assert!(e.contains("second held-out houses (261..300)"), "{e}");
        assert!(split_seeds(301, 400, 0.1, 0.1).is_ok());
    }

    #[test]
    fn majority_downsampling_picks_the_dominant_class() {
        let m = LabelMap::from_fn(4, 2, |u, v| {
            if u < 2 && (u, v) != (0, 0) {
                AerialClass::Roof
            } else {
                AerialClass::Grass
            }
        });
        let d = downsample_labels(&m, 2);
        assert_eq!(d.as_slice(), &[AerialClass::Roof, AerialClass::Grass]);
    }

    #[test]
    fn a_small_dataset_is_written_with_matching_files() {
        let dir = std::env::temp_dir().join(format!("doorstep-sim-dataset-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let seeds = split_seeds(1001, 1003, 0.34, 0.34).unwrap();
        let params = AerialDatasetParams {
            image_px: 32,
            render_scale: 2,
            suns_per_scene: 1,
            views_per_sun: 1,
            ..AerialDatasetParams::default()
        };
        let mut calls = 0;
        let m = write_aerial_dataset(&dir, seeds, &params, "test", |_, _| calls += 1).unwrap();
        assert_eq!(calls, 3);
        assert_eq!(m.samples.len(), 3);
        for s in &m.samples {
            let img = image::open(dir.join(&s.image)).unwrap();
            assert_eq!((img.width(), img.height()), (32, 32));
            let full = image::open(dir.join(s.image_full.as_ref().unwrap())).unwrap();
            assert_eq!((full.width(), full.height()), (64, 64));
            let lab = image::open(dir.join(&s.label)).unwrap().to_luma8();
            assert!(LabelMap::from_index_image(&lab).is_ok());
            // The camera frame's own labels, whose majority shrink is the label file.
            let lab_full = image::open(dir.join(s.label_full.as_ref().unwrap()))
                .unwrap()
                .to_luma8();
            assert_eq!(lab_full.dimensions(), (64, 64));
            let full = LabelMap::from_index_image(&lab_full).unwrap();
            assert_eq!(
                downsample_labels(&full, 2).to_index_image().as_raw(),
                lab.as_raw()
            );
            assert!((20.0..=40.0).contains(&s.height_m) || (5.0..=40.0).contains(&s.height_m));
        }
        assert!(dir.join(MANIFEST_FILE).exists());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
