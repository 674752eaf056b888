//! What the mission saw and decided, in order, for reports and pictures.

use crate::mission::Phase;
use doorstep_core::{CameraFrame, DepthImage, Intrinsics, LabelMap, RgbImage, Transform, Vec3};
use doorstep_perception::door::ImageBox;
use doorstep_planning::descent::{DescentPlan, DescentSummary};
use serde::{Deserialize, Serialize};

/// One entry of the trace.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "event", rename_all = "kebab-case")]
pub enum TraceEvent {
    /// The mission moved to another phase.
    Phase {
        /// Time (s).
        time_s: f64,
        /// The phase left.
        from: Phase,
        /// The phase entered.
        to: Phase,
    },
    /// A down image was segmented and planned on.
    Perceived {
        /// Time of the image (s).
        time_s: f64,
        /// Capture id.
        frame_id: u64,
        /// Height used for Eq. 7 (m).
        height_m: f32,
        /// What the descent estimator found.
        plan: Box<DescentSummary>,
    },
    /// A perception or planning step failed (the mission may retry).
    PerceptionFailed {
        /// Time (s).
        time_s: f64,
        /// Why.
        reason: String,
    },
    /// The safe spot the drone will descend at.
    SafeSpotChosen {
        /// Time (s).
        time_s: f64,
        /// Ground point, estimated world frame (m).
        ground_world_est: Vec3,
        /// Its clearance (m).
        clearance_m: f32,
    },
    /// The land check's look round at the hover height
    /// (`mission::land_check`).
    LandCheck {
        /// Time of the round's last frame (s).
        time_s: f64,
        /// Which round: 1, then 2 after a slide to room.
        round: usize,
        /// Frames of the round that gave depth.
        frames: usize,
        /// Stereo points from those frames.
        points: usize,
        /// Of them, those standing in the way down near the axis.
        standing_points: usize,
        /// The nearest obstacle's distance from the axis (m; none seen: null).
        nearest_m: Option<f32>,
        /// `clear`, `slide` or `blocked`.
        verdict: String,
        /// How far it slides (m; 0 unless `slide`).
        slide_m: f32,
    },
    /// A look down on the way down (see `MissionConfig::descent_look_heights_m`).
    DescentLook {
        /// Time of the image (s).
        time_s: f64,
        /// Height above the ground it was taken from (m).
        height_m: f32,
        /// How it placed the spot: `registered` (the flat ground matched
        /// against the image the spot was confirmed in), `clearance` (room
        /// measured in this image alone) or `none`.
        method: String,
        /// Clearance under the spot in it (m).
        clearance_here_m: f32,
        /// How far it moved the spot (m; 0 when it stayed).
        moved_m: f32,
        /// Clearance where the spot is now (m).
        clearance_after_m: f32,
    },
    /// A front stereo frame of the front-door stage.
    DoorLook {
        /// Time (s).
        time_s: f64,
        /// The drone's estimated yaw (rad).
        yaw: f32,
        /// Per door box: where the front door was fixed, or why the box
        /// was not taken (no plane, not the recipient's, not the front).
        doors: Vec<String>,
        /// Garage doors seen.
        garage_doors: usize,
        /// Points mapped into the voxel map.
        mapped_points: usize,
    },
    /// The front-door stage planned or replanned the path it flies.
    DoorPath {
        /// Time (s).
        time_s: f64,
        /// What for: `route` (round the house), `detour` (round what the
        /// voxel map shows) or `approach` (to the point above the drop
        /// point).
        purpose: String,
        /// The path's points (estimated world frame, m).
        points: Vec<Vec3>,
    },
    /// The package was released.
    Released {
        /// Time (s).
        time_s: f64,
        /// Estimated position (m).
        position_est: Vec3,
    },
    /// The mission gave up.
    Failed {
        /// Time (s).
        time_s: f64,
        /// Why.
        reason: String,
    },
}

/// An image with what was made of it, kept for pictures.
#[derive(Debug, Clone)]
pub struct Snapshot {
    /// Which moment (`arrival`, `safe-spot`).
    pub name: &'static str,
    /// The camera frame.
    pub frame: CameraFrame,
    /// The segmentation.
    pub labels: LabelMap,
    /// The plan.
    pub plan: DescentPlan,
}

impl Snapshot {
    /// Whether world point `p` lies in this image's descent region or within
    /// `tolerance_m` of it; false when the image did not see `p`.
    pub fn region_near(&self, p: Vec3, tolerance_m: f32) -> bool {
        let mask = &self.plan.region.mask;
        let k = self
            .frame
            .intrinsics
            .scaled_to(self.labels.width() as u32, self.labels.height() as u32);
        let p_cam = self.frame.t_world_cam_est().inverse().transform_point(p);
        let Some((u, v)) = k.project(p_cam) else {
            return false;
        };
        let m_per_px = self.plan.m_per_px.min_element();
        if !(u.is_finite() && v.is_finite() && m_per_px.is_finite() && m_per_px > 0.0) {
            return false;
        }
        let r = (tolerance_m / m_per_px).ceil() as i64;
        let (u0, v0) = (u.floor() as i64, v.floor() as i64);
        let (w, h) = (mask.width() as i64, mask.height() as i64);
        (-r..=r).any(|dv| {
            (-r..=r).any(|du| {
                let (x, y) = (u0 + du, v0 + dv);
                (du * du + dv * dv) <= r * r
                    && x >= 0
                    && y >= 0
                    && x < w
                    && y < h
                    && mask.get(x as usize, y as usize)
            })
        })
    }
}

/// One front stereo frame of the front-door stage, kept for pictures.
#[derive(Debug, Clone)]
pub struct DoorShot {
    /// Time (s).
    pub time_s: f64,
    /// The left image.
    pub image: RgbImage,
    /// Its depth (stereo or the ablation's truth).
    pub depth: DepthImage,
    /// The left camera's intrinsics.
    pub intrinsics: Intrinsics,
    /// The left camera's estimated pose.
    pub t_world_left: Transform,
    /// Every door box (garage doors left out) and whether it joined the
    /// track as the recipient's front door.
    pub boxes: Vec<(ImageBox, bool)>,
    /// The door point and outward normal (world) this frame fixed, if any.
    pub fix: Option<(Vec3, Vec3)>,
}

/// How many door-fixing frames [`MissionTrace::keep_door_shot`] keeps.
const DOOR_FIX_SHOTS: usize = 3;

/// The whole trace of one mission.
#[derive(Debug, Clone, Default)]
pub struct MissionTrace {
    /// Events in time order.
    pub events: Vec<TraceEvent>,
    /// Key images (arrival, safe spot), for pictures.
    pub snapshots: Vec<Snapshot>,
    /// Front-door frames for pictures: the stage's first, and the first
    /// few that fixed the door ([`MissionTrace::keep_door_shot`]).
    pub door_shots: Vec<DoorShot>,
    /// The stage's latest front frame.
    pub last_door_shot: Option<DoorShot>,
    /// The front camera's left image at release (time, image): the
    /// delivery photo a courier takes.
    pub delivery_photo: Option<(f64, RgbImage)>,
}

impl MissionTrace {
    /// Keeps a front-door frame for pictures: the first of the stage and
    /// the first [`DOOR_FIX_SHOTS`] that fixed the door are kept, and the
    /// latest always, so a long flight keeps a bounded few images.
    pub fn keep_door_shot(&mut self, shot: DoorShot) {
        let fixes = self.door_shots.iter().filter(|s| s.fix.is_some()).count();
        if self.door_shots.is_empty() || (shot.fix.is_some() && fixes < DOOR_FIX_SHOTS) {
            self.door_shots.push(shot.clone());
        }
        self.last_door_shot = Some(shot);
    }

    /// Seconds spent in each phase, in the order first entered, given the end time.
    pub fn phase_durations(&self, end_s: f64) -> Vec<(Phase, f64)> {
        let mut out: Vec<(Phase, f64)> = Vec::new();
        let mut current = (Phase::Arrive, 0.0);
        let add = |p: Phase, d: f64, out: &mut Vec<(Phase, f64)>| {
            if let Some(e) = out.iter_mut().find(|(q, _)| *q == p) {
                e.1 += d;
            } else {
                out.push((p, d));
            }
        };
        for e in &self.events {
            if let TraceEvent::Phase { time_s, to, .. } = e {
                add(current.0, time_s - current.1, &mut out);
                current = (*to, *time_s);
            }
        }
        add(current.0, (end_s - current.1).max(0.0), &mut out);
        out
    }
}
