//! The door detector's simulated data (issue 30): front-camera images from
//! where a drone in front of, beside or behind a generated house would be at
//! the front-door stage's heights, each with the box of every door seen whole
//! (`oracle::doors::true_door_boxes`, the same rule as the oracle detector),
//! in the YOLO layout that DoorDetect and most detectors use:
//!
//! ```text
//! DIR/train/images/003012_4.png   DIR/train/labels/003012_4.txt
//! DIR/val/...   DIR/test/...      DIR/manifest.json
//! ```
//!
//! A label file holds one line per box, `class cx cy w h`, the centre and
//! size normalised to the image: class 0 is a door (any house's: the mission,
//! not the detector, decides whose it is), class 1 a garage door. Images
//! with no box are kept: garage doors, windows and dark wall patches seen
//! without a door are the hard negatives a detector must learn to pass.
//!
//! Views: per house and sun, `views_per_sun` poses drawn round the
//! recipient's house (its box from above, a side chosen with the front twice
//! as likely as each other side), `distance_m` out from that side and
//! `height_m` up, facing the house with up to `yaw_jitter_deg` either way.
//! The camera is the simulator's front camera, so the images are what the
//! mission's detector will see.

use crate::dataset::{DatasetError, random_lighting};
use crate::flight::{FlightConfig, StereoTruth};
use crate::generate::{GeneratorParams, generate};
use crate::oracle::doors::{DoorClass, DoorOracleConfig, true_door_boxes};
use crate::render::{CameraView, Renderer};
use doorstep_core::dataset::{Split, SplitSeeds};
use doorstep_core::rng::derive_seed;
use doorstep_core::{Intrinsics, Pose, T_BODY_FRONTCAM};
use glam::Vec2;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

/// Format tag of the manifest.
pub const DOOR_DATASET_FORMAT: &str = "doorstep-doors-yolo-v1";

/// The class names, in YOLO index order.
pub const DOOR_CLASSES: [&str; 2] = ["door", "garage-door"];

/// A view whose nearest surface is nearer than this (m) stands inside
/// something (a bush, a fence, a tree's crown) and is drawn again.
const MIN_VIEW_DEPTH_M: f32 = 0.5;

/// How many draws a view gets before it is given up.
const MAX_DRAWS: usize = 20;

/// How the door dataset is drawn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DoorDatasetParams {
    /// Sun positions per house (the first is the scene's own).
    pub suns_per_scene: usize,
    /// Views per sun.
    pub views_per_sun: usize,
    /// Camera heights above the ground (m): the approach's 1.5 m to the
    /// hover's 2 m, and a little either side.
    pub height_m: [f32; 2],
    /// Distances out from the house's side (m).
    pub distance_m: [f32; 2],
    /// Largest turn away from facing the house (deg).
    pub yaw_jitter_deg: f32,
    /// The camera (the simulator's front camera by default).
    pub intrinsics: Intrinsics,
    /// The houses.
    pub generator: GeneratorParams,
    /// When a door counts as seen (the oracle detector's rule).
    pub seen: DoorOracleConfig,
}

impl Default for DoorDatasetParams {
    fn default() -> Self {
        Self {
            suns_per_scene: 2,
            views_per_sun: 6,
            height_m: [1.3, 2.3],
            distance_m: [1.5, 9.0],
            yaw_jitter_deg: 35.0,
            intrinsics: FlightConfig::default().front_camera,
            generator: GeneratorParams::default(),
            seen: DoorOracleConfig::default(),
        }
    }
}

impl DoorDatasetParams {
    fn validate(&self) -> Result<(), DatasetError> {
        let bad = |m: String| Err(DatasetError::Params(m));
        if self.suns_per_scene == 0 || self.views_per_sun == 0 {
            return bad("suns_per_scene and views_per_sun must be positive".into());
        }
        for (name, [lo, hi]) in [("height_m", self.height_m), ("distance_m", self.distance_m)] {
            if !(lo.is_finite() && hi.is_finite() && 0.0 < lo && lo <= hi) {
                return bad(format!(
                    "{name} must be two positive numbers, low first, got [{lo}, {hi}]"
                ));
            }
        }
        if !(self.yaw_jitter_deg.is_finite() && (0.0..=90.0).contains(&self.yaw_jitter_deg)) {
            return bad(format!(
                "yaw_jitter_deg must be within 0..90, got {}",
                self.yaw_jitter_deg
            ));
        }
        Ok(())
    }
}

/// What a dataset holds.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DoorDatasetCounts {
    /// Images written.
    pub images: usize,
    /// Door boxes (class 0).
    pub doors: usize,
    /// Garage-door boxes (class 1).
    pub garage_doors: usize,
    /// Images with no box at all.
    pub without_boxes: usize,
}

/// The manifest written beside the images.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DoorDatasetManifest {
    /// [`DOOR_DATASET_FORMAT`].
    pub format: String,
    /// The class names in index order.
    pub classes: Vec<String>,
    /// The seeds of each split.
    pub seeds: SplitSeeds,
    /// How it was drawn.
    pub params: DoorDatasetParams,
    /// Counts per split (`train`, `val`, `test`).
    pub counts: std::collections::BTreeMap<String, DoorDatasetCounts>,
    /// The command that wrote it.
    pub command: String,
}

/// One view's pose round `center`, the house's axes and half-size (front
/// along `front`, sides along `side`), drawn from `rng`.
fn draw_pose(
    center: Vec2,
    (front, side): (Vec2, Vec2),
    half: Vec2,
    params: &DoorDatasetParams,
    rng: &mut ChaCha8Rng,
) -> Pose {
    // The front twice as likely as each other side.
    let (normal, along, half_out, half_along) = match rng.random_range(0..5u32) {
        0 | 1 => (front, side, half.x, half.y),
        2 => (-front, side, half.x, half.y),
        3 => (side, front, half.y, half.x),
        _ => (-side, front, half.y, half.x),
    };
    let d = rng.random_range(params.distance_m[0]..=params.distance_m[1]);
    let t = rng.random_range(-1.0f32..=1.0) * half_along;
    let xy = center + normal * (half_out + d) + along * t;
    let facing = (-normal).y.atan2((-normal).x);
    let jitter = rng.random_range(-1.0f32..=1.0) * params.yaw_jitter_deg.to_radians();
    let z = rng.random_range(params.height_m[0]..=params.height_m[1]);
    Pose::new(xy.extend(z), facing + jitter)
}

/// Renders the dataset into `out_dir`: the images, their label files and
/// the manifest. `progress` is called with (houses done, houses total).
pub fn write_door_dataset(
    out_dir: &Path,
    seeds: SplitSeeds,
    params: &DoorDatasetParams,
    command: &str,
    mut progress: impl FnMut(u64, u64),
) -> Result<DoorDatasetManifest, DatasetError> {
    params.validate()?;
    if !seeds.are_disjoint() {
        return Err(DatasetError::Seeds(format!(
            "split ranges overlap: {seeds:?}"
        )));
    }
    let write = |path: &Path, e: &dyn std::fmt::Display| DatasetError::Write {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let splits = [Split::Train, Split::Val, Split::Test];
    for split in splits {
        for sub in ["images", "labels"] {
            let d = out_dir.join(split.name()).join(sub);
            std::fs::create_dir_all(&d).map_err(|e| write(&d, &e))?;
        }
    }
    let total: u64 = splits.iter().map(|&s| seeds.get(s).len()).sum();
    let mut done = 0;
    let mut counts = std::collections::BTreeMap::new();
    let k = params.intrinsics;
    let (w, h) = (k.width as f32, k.height as f32);
    for split in splits {
        let c: &mut DoorDatasetCounts = counts.entry(split.name().to_string()).or_default();
        for seed in seeds.get(split).range() {
            let mut scene = generate(seed, &params.generator);
            let lot = scene.recipient();
            let (Some(center), Some(axes), Some(half)) = (
                scene.house_center(lot),
                scene.house_axes(lot),
                scene.house_half_size(lot),
            ) else {
                done += 1;
                progress(done, total);
                continue;
            };
            let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, "door-dataset"));
            let mut index = 0;
            for sun in 0..params.suns_per_scene {
                if sun > 0 {
                    scene.lighting = random_lighting(&mut rng);
                }
                let geometry = scene.build_geometry();
                let renderer = Renderer::new(&geometry);
                for _ in 0..params.views_per_sun {
                    let view = (0..MAX_DRAWS).find_map(|_| {
                        let pose = draw_pose(center, axes, half, params, &mut rng);
                        let t = pose.to_transform().compose(&T_BODY_FRONTCAM);
                        let out = renderer.render(&CameraView::new(k, t));
                        let nearest = out
                            .depth
                            .data
                            .iter()
                            .copied()
                            .filter(|z| z.is_finite())
                            .fold(f32::INFINITY, f32::min);
                        (nearest >= MIN_VIEW_DEPTH_M).then_some((t, out))
                    });
                    let Some((t_world_left, out)) = view else {
                        continue;
                    };
                    let truth = StereoTruth {
                        object: out.object.clone(),
                        depth: out.depth.clone(),
                        t_world_left,
                        intrinsics: k,
                        objects: geometry.objects.clone(),
                    };
                    let boxes = true_door_boxes(&truth, &scene, &params.seen);
                    let stem = format!("{seed:06}_{index}");
                    index += 1;
                    let mut text = String::new();
                    for b in &boxes {
                        let class = match b.class {
                            DoorClass::Door => 0,
                            DoorClass::GarageDoor => 1,
                        };
                        let (u0, v0) = (b.u_min as f32, b.v_min as f32);
                        let (u1, v1) = ((b.u_max + 1) as f32, (b.v_max + 1) as f32);
                        let _ = writeln!(
                            text,
                            "{class} {:.6} {:.6} {:.6} {:.6}",
                            0.5 * (u0 + u1) / w,
                            0.5 * (v0 + v1) / h,
                            (u1 - u0) / w,
                            (v1 - v0) / h
                        );
                        match b.class {
                            DoorClass::Door => c.doors += 1,
                            DoorClass::GarageDoor => c.garage_doors += 1,
                        }
                    }
                    if boxes.is_empty() {
                        c.without_boxes += 1;
                    }
                    let dir = out_dir.join(split.name());
                    let img = dir.join("images").join(format!("{stem}.png"));
                    out.rgb.save(&img).map_err(|e| write(&img, &e))?;
                    let lbl = dir.join("labels").join(format!("{stem}.txt"));
                    std::fs::write(&lbl, text).map_err(|e| write(&lbl, &e))?;
                    c.images += 1;
                }
            }
            done += 1;
            progress(done, total);
        }
    }
    let manifest = DoorDatasetManifest {
        format: DOOR_DATASET_FORMAT.into(),
        classes: DOOR_CLASSES.iter().map(|s| s.to_string()).collect(),
        seeds,
        params: params.clone(),
        counts,
        command: command.into(),
    };
    let path = out_dir.join("manifest.json");
    let text = serde_json::to_string_pretty(&manifest).map_err(|e| write(&path, &e))?;
    std::fs::write(&path, text).map_err(|e| write(&path, &e))?;
    Ok(manifest)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use doorstep_core::dataset::SeedRange;

    fn one_house(seed: u64) -> SplitSeeds {
        let r = |s| SeedRange { first: s, last: s };
        SplitSeeds {
            train: r(seed),
            val: r(seed + 1),
            test: r(seed + 2),
        }
    }

    #[test]
    fn a_small_dataset_has_an_image_and_a_label_file_per_view_with_boxes_inside() {
        let dir = std::env::temp_dir().join(format!("doorstep-doors-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        let params = DoorDatasetParams {
            suns_per_scene: 1,
            views_per_sun: 4,
            ..DoorDatasetParams::default()
        };
        let m = write_door_dataset(&dir, one_house(3001), &params, "test", |_, _| {}).unwrap();
        let train = &m.counts["train"];
        assert_eq!(train.images, 4);
        let mut lines = 0;
        for entry in std::fs::read_dir(dir.join("train/labels")).unwrap() {
            let text = std::fs::read_to_string(entry.unwrap().path()).unwrap();
            for line in text.lines() {
                let f: Vec<f32> = line.split(' ').map(|x| x.parse().unwrap()).collect();
                assert_eq!(f.len(), 5, "{line}");
                assert!(f[0] == 0.0 || f[0] == 1.0, "{line}");
                // Centre and size normalised, the box inside the image.
                assert!(
                    f[1] - 0.5 * f[3] >= 0.0 && f[1] + 0.5 * f[3] <= 1.0 + 1e-5,
                    "{line}"
                );
                assert!(
                    f[2] - 0.5 * f[4] >= 0.0 && f[2] + 0.5 * f[4] <= 1.0 + 1e-5,
                    "{line}"
                );
                lines += 1;
            }
        }
        assert_eq!(lines, train.doors + train.garage_doors);
        assert_eq!(
            std::fs::read_dir(dir.join("train/images")).unwrap().count(),
            4
        );
        let again: DoorDatasetManifest =
            serde_json::from_str(&std::fs::read_to_string(dir.join("manifest.json")).unwrap())
                .unwrap();
        assert_eq!(again, m);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn views_face_the_house_from_outside_its_box() {
        let params = DoorDatasetParams::default();
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (front, side) = (Vec2::Y, Vec2::X);
        let half = Vec2::new(5.0, 8.0);
        for _ in 0..200 {
            let p = draw_pose(Vec2::ZERO, (front, side), half, &params, &mut rng);
            let xy = p.position.truncate();
            let outside = xy.y.abs() >= half.x + params.distance_m[0] - 1e-4
                || xy.x.abs() >= half.y + params.distance_m[0] - 1e-4;
            assert!(outside, "{xy}");
            // Facing the house's centre within the jitter and the angle
            // the centre subtends off the side's normal.
            let to_center = (-xy).normalize();
            let facing = Vec2::new(p.yaw.cos(), p.yaw.sin());
            assert!(facing.dot(to_center) > 0.0, "{xy} yaw {}", p.yaw);
        }
    }

    #[test]
    fn bad_parameters_are_named() {
        let params = DoorDatasetParams {
            distance_m: [3.0, 1.0],
            ..DoorDatasetParams::default()
        };
        let e = write_door_dataset(
            &std::env::temp_dir().join("doorstep-doors-bad"),
            one_house(3001),
            &params,
            "test",
            |_, _| {},
        )
        .unwrap_err();
        assert!(e.to_string().contains("distance_m"), "{e}");
    }
}
