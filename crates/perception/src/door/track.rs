//! One door's pose fused over frames, so that one bad frame cannot move the
//! goal far.
//!
//! Each frame's [`super::pose::DoorPose`] becomes a [`DoorObservation`]. Once
//! a track holds [`DoorTrackConfig::min_for_gating`] observations, a new one
//! is gated against the running robust estimate: the component-wise median
//! of the points, and the median absolute deviation (MAD) of their distances
//! from it (Hampel's identifier: scaled by 1.4826, a standard deviation for
//! Gaussian noise). An observation farther than
//! `max(min_gate_m, gate_sigmas * 1.4826 * MAD)` from the median, or whose
//! normal is more than [`DoorTrackConfig::max_normal_deviation_deg`] from the
//! median normal, is rejected and counted. The fused estimate is the mean of
//! the kept observations inside that gate (the median alone would waste the
//! averaging of independent frames); with fewer than the gating minimum it is
//! their plain median. Rejected observations are kept aside; when those
//! that agree with one another outweigh what the track holds, the first few
//! frames were wrong together and the track starts again from the ones that
//! agree. Each observation weighs the inverse of stereo's depth variance
//! there: the depth error grows with the square of the range (`sigma_z =
//! z^2 sigma_d / (f B)`), so the weight is `(NEAR_RANGE_M / range)^4`, 1
//! within [`NEAR_RANGE_M`]; two frames from 5-6 m outweigh four from
//! 6.3-8.8 m.
//!
//! The drop point is the fused point moved [`DROP_OFFSET_M`] along the
//! normal's horizontal direction, on the ground (paper Sec. V: "offset by a
//! distance of 1 m along the normal direction").

use super::error::DoorError;
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// The paper's offset of the drop point from the door (m).
pub const DROP_OFFSET_M: f32 = 1.0;
/// An observation from this near or nearer weighs 1 when the rejected ones
/// are weighed against the track (m); one from farther `(NEAR_RANGE_M /
/// range)^4`.
pub const NEAR_RANGE_M: f32 = 3.0;
/// MAD to standard deviation for Gaussian noise.
const MAD_TO_SIGMA: f32 = 1.4826;

/// One frame's view of a door.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DoorObservation {
    /// When the frame was taken (s).
    pub stamp_s: f64,
    /// The door's point, world (m).
    pub point_world: Vec3,
    /// Its outward unit normal, world.
    pub normal_world: Vec3,
    /// Where the camera was (m, world): observations from places some way
    /// apart are independent of one another, two from one place are not;
    /// and its distance from the point is what the observation weighs when
    /// the track is outvoted (see the module docs).
    #[serde(default)]
    pub viewpoint_world: Vec3,
}

impl DoorObservation {
    /// What the observation weighs against others: `(NEAR_RANGE_M /
    /// range)^4`, at most 1 (the inverse of stereo's depth variance, in
    /// units of its variance at [`NEAR_RANGE_M`]).
    pub fn weight(&self) -> f32 {
        let r = self
            .point_world
            .distance(self.viewpoint_world)
            .max(NEAR_RANGE_M);
        if r.is_finite() {
            (NEAR_RANGE_M / r).powi(4)
        } else {
            0.0
        }
    }
}

/// The gate of a [`DoorTrack`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DoorTrackConfig {
    /// Observations kept (the oldest is dropped).
    pub max_observations: usize,
    /// Observations before the gate closes; the first ones all count.
    pub min_for_gating: usize,
    /// The gate is never narrower than this (m): stereo's own spread at 3 m.
    pub min_gate_m: f32,
    /// The gate's width in robust standard deviations.
    pub gate_sigmas: f32,
    /// The most a normal may turn from the median normal (deg).
    pub max_normal_deviation_deg: f32,
}

impl Default for DoorTrackConfig {
    fn default() -> Self {
        Self {
            max_observations: 30,
            min_for_gating: 3,
            min_gate_m: 0.25,
            gate_sigmas: 3.0,
            max_normal_deviation_deg: 20.0,
        }
    }
}

/// What [`DoorTrack::observe`] did with an observation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum TrackDecision {
    /// Kept.
    Accepted,
    /// Too far from the running estimate.
    RejectedPoint {
        /// Its distance from the median point (m).
        distance_m: f32,
        /// The gate (m).
        gate_m: f32,
    },
    /// Its normal turned too far from the running estimate's.
    RejectedNormal {
        /// Angle from the median normal (deg).
        angle_deg: f32,
    },
}

/// The fused door.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DoorEstimate {
    /// The door's point, world (m).
    pub point_world: Vec3,
    /// Its outward unit normal, world.
    pub normal_world: Vec3,
    /// Observations the estimate is the mean of.
    pub agreeing: usize,
    /// Observations kept in the track.
    pub kept: usize,
    /// Observations rejected by the gate so far.
    pub rejected: usize,
    /// The farthest apart (m, x-y) two of the agreeing observations' camera
    /// positions are: 0 when every one was taken from one place.
    pub viewpoint_spread_m: f32,
}

impl DoorEstimate {
    /// The drop point: `offset_m` out from the door along its horizontal
    /// normal, at the ground's height `ground_z_m` (world).
    pub fn drop_point(&self, offset_m: f32, ground_z_m: f32) -> Result<Vec3, DoorError> {
        let h = self.normal_world.truncate();
        if !(h.is_finite() && h.length() > 1e-3 && offset_m.is_finite() && ground_z_m.is_finite()) {
            return Err(DoorError::NotFinite("drop point (no horizontal normal)"));
        }
        let p = self.point_world.truncate() + h.normalize() * offset_m;
        Ok(p.extend(ground_z_m))
    }
}

/// A door's observations over frames; see the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct DoorTrack {
    config: DoorTrackConfig,
    observations: VecDeque<DoorObservation>,
    rejected: usize,
    /// The latest rejected observations (at most `max_observations`): when
    /// more of them agree with one another than the track holds, the track
    /// was seeded by a wrong first few and starts again from them.
    outvoted: VecDeque<DoorObservation>,
}

fn median(mut xs: Vec<f32>) -> f32 {
    xs.sort_by(f32::total_cmp);
    let n = xs.len();
    match n {
        0 => f32::NAN,
        _ if n % 2 == 1 => xs[n / 2],
        _ => 0.5 * (xs[n / 2 - 1] + xs[n / 2]),
    }
}

fn median_vec(vs: impl Iterator<Item = Vec3> + Clone) -> Vec3 {
    Vec3::new(
        median(vs.clone().map(|v| v.x).collect()),
        median(vs.clone().map(|v| v.y).collect()),
        median(vs.map(|v| v.z).collect()),
    )
}

/// The largest x-y distance between two observations' camera positions (m).
fn viewpoint_spread<'a>(observations: impl Iterator<Item = &'a DoorObservation> + Clone) -> f32 {
    let place = |o: &DoorObservation| o.viewpoint_world.truncate();
    observations
        .clone()
        .enumerate()
        .flat_map(|(i, a)| {
            observations
                .clone()
                .skip(i + 1)
                .map(move |b| place(a).distance(place(b)))
        })
        .fold(0.0, f32::max)
}

impl DoorTrack {
    /// An empty track.
    pub fn new(config: DoorTrackConfig) -> Result<Self, DoorError> {
        let ok = config.max_observations >= 1
            && config.min_for_gating >= 1
            && config.min_gate_m.is_finite()
            && config.min_gate_m > 0.0
            && config.gate_sigmas.is_finite()
            && config.gate_sigmas > 0.0
            && (0.0..=180.0).contains(&config.max_normal_deviation_deg);
        if !ok {
            return Err(DoorError::BadConfig(format!(
                "{config:?}: needs max_observations, min_for_gating >= 1, min_gate_m and \
                 gate_sigmas > 0, max_normal_deviation_deg in [0, 180]"
            )));
        }
        Ok(Self {
            config,
            observations: VecDeque::new(),
            rejected: 0,
            outvoted: VecDeque::new(),
        })
    }

    /// Observations kept.
    pub fn len(&self) -> usize {
        self.observations.len()
    }

    /// Whether nothing has been kept yet.
    pub fn is_empty(&self) -> bool {
        self.observations.is_empty()
    }

    /// Forgets every observation (kept and rejected): the door the track
    /// held was shown to be something else, and the next one starts anew.
    pub fn clear(&mut self) {
        self.observations.clear();
        self.outvoted.clear();
        self.rejected = 0;
    }

    /// The robust centre, the gate (m) and the median normal of what is kept.
    fn robust(&self) -> Option<(Vec3, f32, Vec3)> {
        if self.observations.is_empty() {
            return None;
        }
        let points = self.observations.iter().map(|o| o.point_world);
        let centre = median_vec(points.clone());
        let mad = median(points.map(|p| p.distance(centre)).collect());
        let gate = (self.config.gate_sigmas * MAD_TO_SIGMA * mad).max(self.config.min_gate_m);
        let normal =
            median_vec(self.observations.iter().map(|o| o.normal_world)).normalize_or_zero();
        Some((centre, gate, normal))
    }

    /// Offers one frame's observation to the track.
    pub fn observe(&mut self, observation: DoorObservation) -> Result<TrackDecision, DoorError> {
        let n = observation.normal_world.normalize_or_zero();
        if !(observation.point_world.is_finite()
            && observation.viewpoint_world.is_finite()
            && n != Vec3::ZERO
            && observation.stamp_s.is_finite())
        {
            return Err(DoorError::NotFinite("observation"));
        }
        let observation = DoorObservation {
            normal_world: n,
            ..observation
        };
        if self.observations.len() >= self.config.min_for_gating
            && let Some((centre, gate, normal)) = self.robust()
        {
            let distance_m = observation.point_world.distance(centre);
            let angle_deg = n.angle_between(normal).to_degrees();
            let decision = if distance_m > gate {
                Some(TrackDecision::RejectedPoint {
                    distance_m,
                    gate_m: gate,
                })
            } else if angle_deg > self.config.max_normal_deviation_deg {
                Some(TrackDecision::RejectedNormal { angle_deg })
            } else {
                None
            };
            if let Some(decision) = decision {
                self.rejected += 1;
                if self.outvoted.len() == self.config.max_observations {
                    self.outvoted.pop_front();
                }
                self.outvoted.push_back(observation);
                self.reseed_if_outvoted();
                return Ok(decision);
            }
        }
        if self.observations.len() == self.config.max_observations {
            self.observations.pop_front();
        }
        self.observations.push_back(observation);
        Ok(TrackDecision::Accepted)
    }

    /// Starts the track again from the rejected observations when those
    /// within twice the narrowest gate of one of them outweigh what the
    /// track holds ([`DoorObservation::weight`]): the first few frames
    /// (from farthest away) agreed on a wrong place, and the nearer frames
    /// since have said otherwise.
    fn reseed_if_outvoted(&mut self) {
        let radius = 2.0 * self.config.min_gate_m;
        let weight = |os: &[DoorObservation]| os.iter().map(DoorObservation::weight).sum::<f32>();
        let held: f32 = self.observations.iter().map(DoorObservation::weight).sum();
        let agreeing = |o: &DoorObservation| -> Vec<DoorObservation> {
            self.outvoted
                .iter()
                .filter(|q| q.point_world.distance(o.point_world) <= radius)
                .copied()
                .collect()
        };
        let best = self
            .outvoted
            .iter()
            .map(agreeing)
            .max_by(|a, b| weight(a).total_cmp(&weight(b)))
            .unwrap_or_default();
        if weight(&best) > held {
            self.observations = best.into_iter().collect();
            self.outvoted.clear();
        }
    }

    /// The fused door, `None` before the first observation.
    pub fn estimate(&self) -> Option<DoorEstimate> {
        let (centre, gate, normal) = self.robust()?;
        let kept = self.observations.len();
        let base = DoorEstimate {
            point_world: centre,
            normal_world: normal,
            agreeing: kept,
            kept,
            rejected: self.rejected,
            viewpoint_spread_m: viewpoint_spread(self.observations.iter()),
        };
        if kept < self.config.min_for_gating {
            return Some(base);
        }
        let max_turn = self.config.max_normal_deviation_deg;
        let agree: Vec<&DoorObservation> = self
            .observations
            .iter()
            .filter(|o| {
                o.point_world.distance(centre) <= gate
                    && o.normal_world.angle_between(normal).to_degrees() <= max_turn
            })
            .collect();
        if agree.is_empty() {
            return Some(base);
        }
        let k = agree.len() as f32;
        let point = agree.iter().fold(Vec3::ZERO, |a, o| a + o.point_world) / k;
        let n = agree
            .iter()
            .fold(Vec3::ZERO, |a, o| a + o.normal_world)
            .normalize_or_zero();
        Some(DoorEstimate {
            point_world: point,
            normal_world: if n == Vec3::ZERO { normal } else { n },
            agreeing: agree.len(),
            viewpoint_spread_m: viewpoint_spread(agree.iter().copied()),
            ..base
        })
    }
}
