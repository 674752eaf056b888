//! The oracle door detector: the box of every door truly visible in the
//! front camera's left image, labelled as a detector would label it.
//!
//! It stands in for the learned detector so that everything after detection
//! (stereo depth, the door's pose, the approach) can be built and measured on
//! its own, and it is the upper bound the learned detector is judged against.
//! It reads ground truth (the left view's object ids and the scene's doors),
//! so it lives in the simulator; reports name it `oracle`.
//!
//! A door is reported when a good detector would find it whole:
//! * its leaf projects entirely inside the image (a door cut by the image's
//!   edge gives a box whose centre is not the door's), and
//! * at least [`DoorOracleConfig::min_visible_share`] of its projected area
//!   shows the door itself (not a porch post, a bush or the wall of an L in
//!   front of it), over at least [`DoorOracleConfig::min_pixels`] pixels.
//!
//! The box is the bounding box of the door's visible pixels. Its class is what
//! a detector can tell from the image: a door or a garage door. Which house it
//! belongs to and whether it is the front door are the autonomy's to work out;
//! the oracle's [`TrueDoorBox::truth`] keeps them for scoring only.

use super::OracleError;
use crate::flight::{GroundTruthFrames, StereoTruth};
use crate::geometry::{LotId, ObjectKind};
use crate::render::NO_OBJECT;
use crate::world::{DoorInfo, DoorKind, Scene};
use doorstep_core::{Intrinsics, Transform};
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// What a detector can tell a door to be from its image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DoorClass {
    /// A person-sized door (front, back, side).
    Door,
    /// A garage door.
    GarageDoor,
}

impl DoorClass {
    /// The class a detector reports for a door of this kind.
    pub fn of_kind(kind: DoorKind) -> Self {
        match kind {
            DoorKind::Garage => DoorClass::GarageDoor,
            DoorKind::Front | DoorKind::Back => DoorClass::Door,
        }
    }
}

/// Which door a box is, by ground truth (for scoring, never for the autonomy).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DoorTruth {
    /// Front, back or garage.
    pub kind: DoorKind,
    /// The lot whose house it is in.
    pub lot: LotId,
    /// The door as the scene holds it (centre, outward normal, size).
    pub door: DoorInfo,
}

/// One door the oracle sees.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrueDoorBox {
    /// Left edge of the box (pixel column, inclusive).
    pub u_min: u32,
    /// Top edge (pixel row, inclusive).
    pub v_min: u32,
    /// Right edge (inclusive).
    pub u_max: u32,
    /// Bottom edge (inclusive).
    pub v_max: u32,
    /// What a detector would call it.
    pub class: DoorClass,
    /// Pixels of the door seen.
    pub pixels: usize,
    /// Share of the door's projected area that is seen (0..1).
    pub visible_share: f32,
    /// Which door it truly is.
    pub truth: DoorTruth,
}

/// When a door counts as seen.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct DoorOracleConfig {
    /// Fewest door pixels seen (a door farther than ~15 m at 320 px is
    /// smaller than this and no detector finds it).
    pub min_pixels: usize,
    /// Least share of the projected leaf that must be seen.
    pub min_visible_share: f32,
    /// The projected leaf must stay this far inside the image (pixels).
    pub border_px: f32,
}

impl Default for DoorOracleConfig {
    fn default() -> Self {
        Self {
            min_pixels: 120,
            min_visible_share: 0.7,
            border_px: 1.0,
        }
    }
}

/// Every door of the scene with the object kind the renderer gives it.
fn scene_doors(scene: &Scene) -> Vec<(LotId, ObjectKind, DoorInfo)> {
    (0..scene.lots.len() as LotId)
        .flat_map(|lot| {
            scene.doors(lot).into_iter().map(move |d| {
                let kind = match d.kind {
                    DoorKind::Front => ObjectKind::FrontDoor,
                    DoorKind::Back => ObjectKind::BackDoor,
                    DoorKind::Garage => ObjectKind::GarageDoor,
                };
                (lot, kind, d)
            })
        })
        .collect()
}

/// The door leaf's four corners (world).
fn corners(d: &DoorInfo) -> [Vec3; 4] {
    let along = Vec3::Z.cross(d.outward_normal).normalize_or_zero() * (0.5 * d.width_m);
    let up = Vec3::Z * (0.5 * d.height_m);
    [
        d.center - along - up,
        d.center + along - up,
        d.center + along + up,
        d.center - along + up,
    ]
}

/// The door leaf projected into the image: its corners (pixels), `None`
/// when a corner is behind the camera.
fn projected(d: &DoorInfo, k: &Intrinsics, t_cam_world: &Transform) -> Option<[(f32, f32); 4]> {
    let c = corners(d);
    let mut out = [(0.0, 0.0); 4];
    for (o, p) in out.iter_mut().zip(c) {
        *o = k.project(t_cam_world.transform_point(p))?;
    }
    Some(out)
}

/// Area of a simple polygon (pixels squared, shoelace).
fn area(q: &[(f32, f32); 4]) -> f32 {
    let mut a = 0.0;
    for i in 0..4 {
        let (x0, y0) = q[i];
        let (x1, y1) = q[(i + 1) % 4];
        a += x0 * y1 - x1 * y0;
    }
    0.5 * a.abs()
}

/// The oracle's view of one stereo capture: the doors a good detector would
/// find whole in the left image (see the module docs).
pub fn true_door_boxes(
    truth: &StereoTruth,
    scene: &Scene,
    config: &DoorOracleConfig,
) -> Vec<TrueDoorBox> {
    let objects = &truth.objects;
    let (intrinsics, t_world_left) = (&truth.intrinsics, &truth.t_world_left);
    let (w, h) = (truth.depth.width, truth.depth.height);
    if w == 0 || h == 0 || truth.object.len() != w * h {
        return Vec::new();
    }
    // Per door object: bounding box and pixel count.
    #[derive(Clone, Copy)]
    struct Seen {
        object: u32,
        u_min: u32,
        v_min: u32,
        u_max: u32,
        v_max: u32,
        pixels: usize,
    }
    let mut seen: Vec<Seen> = Vec::new();
    for (i, &o) in truth.object.iter().enumerate() {
        if o == NO_OBJECT {
            continue;
        }
        let is_door = objects.get(o as usize).is_some_and(|info| {
            matches!(
                info.kind,
                ObjectKind::FrontDoor | ObjectKind::BackDoor | ObjectKind::GarageDoor
            )
        });
        if !is_door {
            continue;
        }
        let (u, v) = ((i % w) as u32, (i / w) as u32);
        match seen.iter_mut().find(|s| s.object == o) {
            Some(s) => {
                s.u_min = s.u_min.min(u);
                s.v_min = s.v_min.min(v);
                s.u_max = s.u_max.max(u);
                s.v_max = s.v_max.max(v);
                s.pixels += 1;
            }
            None => seen.push(Seen {
                object: o,
                u_min: u,
                v_min: v,
                u_max: u,
                v_max: v,
                pixels: 1,
            }),
        }
    }
    let doors = scene_doors(scene);
    let t_cam_world = t_world_left.inverse();
    let (wf, hf, b) = (w as f32, h as f32, config.border_px);
    let mut out = Vec::new();
    for s in seen {
        let Some(info) = objects.get(s.object as usize) else {
            continue;
        };
        let Some(lot) = info.lot else { continue };
        // The scene's door of this kind on this lot whose projection's
        // centre is nearest the pixels' box (a lot may have two garage doors).
        let centre = (
            0.5 * (s.u_min + s.u_max) as f32,
            0.5 * (s.v_min + s.v_max) as f32,
        );
        let best = doors
            .iter()
            .filter(|(l, k, _)| *l == lot && *k == info.kind)
            .filter_map(|(_, _, d)| projected(d, intrinsics, &t_cam_world).map(|q| (d, q)))
            .min_by(|(_, a), (_, b)| {
                let dist = |q: &[(f32, f32); 4]| {
                    let (x, y) = (
                        q.iter().map(|p| p.0).sum::<f32>() / 4.0,
                        q.iter().map(|p| p.1).sum::<f32>() / 4.0,
                    );
                    (x - centre.0).powi(2) + (y - centre.1).powi(2)
                };
                dist(a).total_cmp(&dist(b))
            });
        let Some((door, quad)) = best else { continue };
        let inside = quad
            .iter()
            .all(|&(x, y)| x >= b && y >= b && x <= wf - b && y <= hf - b);
        let projected_area = area(&quad);
        if !inside || projected_area <= 0.0 {
            continue;
        }
        let share = (s.pixels as f32 / projected_area).min(1.0);
        if s.pixels < config.min_pixels || share < config.min_visible_share {
            continue;
        }
        out.push(TrueDoorBox {
            u_min: s.u_min,
            v_min: s.v_min,
            u_max: s.u_max,
            v_max: s.v_max,
            class: DoorClass::of_kind(door.kind),
            pixels: s.pixels,
            visible_share: share,
            truth: DoorTruth {
                kind: door.kind,
                lot,
                door: *door,
            },
        });
    }
    out.sort_by_key(|d| (d.u_min, d.v_min));
    out
}

/// The oracle door detector over a drone's stereo captures.
#[derive(Debug, Clone)]
pub struct DoorOracle {
    truth: GroundTruthFrames,
    scene: Arc<Scene>,
    config: DoorOracleConfig,
}

impl DoorOracle {
    /// An oracle over the captures `truth` keeps, in `scene`.
    pub fn new(truth: GroundTruthFrames, scene: Arc<Scene>, config: DoorOracleConfig) -> Self {
        Self {
            truth,
            scene,
            config,
        }
    }

    /// The doors seen whole in the left view of stereo capture `frame_id`.
    pub fn detect(&self, frame_id: u64) -> Result<Vec<TrueDoorBox>, OracleError> {
        let truth = self
            .truth
            .stereo(frame_id)
            .ok_or(OracleError::UnknownFrame(frame_id))?;
        Ok(true_door_boxes(&truth, &self.scene, &self.config))
    }
}
