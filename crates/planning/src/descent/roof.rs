//! Roof identification (paper Eq. 1), made robust, and a frame-to-frame tracker.
//!
//! The paper picks the roof segment whose *centroid* is closest to the drone,
//! `argmin_i ||c_i - p_drone||` (Eq. 1, [`roof_by_centroid_eq1`]). That fails
//! when the GPS start is near the edge of a large house next to a small one: the
//! neighbour's centroid can be nearer although the drone is over our roof. We
//! prefer the segment *under* `p_drone`, and otherwise the one whose nearest
//! *pixel* is closest ([`identify_roof`]). Once chosen, the roof is tracked
//! ([`RoofTracker`]): its pixels are back-projected to the ground (Eq. 7) and
//! re-projected into the next frame with the drone's estimated motion, and the
//! roof segment they land on is kept, so the drone moving away from the house
//! (toward the descent region) does not switch to a neighbour.

use super::components::Components;
use super::config::DescentConfig;
use super::error::DescentError;
use super::mask::pixel_containing;
use super::orientation::{FrontEstimate, FrontMethod};
use doorstep_core::{Intrinsics, Transform};
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// How the recipient's roof was chosen in this frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case", tag = "how")]
pub enum RoofChoice {
    /// `p_drone` lies on it.
    UnderDrone,
    /// Its nearest pixel is the closest to `p_drone`, at this distance (pixels).
    NearestPixel {
        /// Distance from `p_drone` to the segment's nearest pixel centre (pixels).
        distance_px: f32,
    },
    /// The previous frame's roof, predicted into this frame, lands on it.
    Tracked {
        /// Fraction of the roof points predicted inside the image that fall on
        /// this segment.
        overlap: f32,
    },
    /// No predicted point landed on a roof; it is the segment nearest to the
    /// predicted centroid, within the tracking gate.
    TrackedNearest {
        /// Distance from the predicted centroid to the segment (m on the ground).
        distance_m: f32,
    },
}

/// The paper's Eq. 1: the roof segment whose centroid is closest to `p_drone`.
/// Kept as the baseline for comparison; [`identify_roof`] is what the planner uses.
pub fn roof_by_centroid_eq1(roofs: &Components, p_drone: Vec2) -> Option<usize> {
    roofs
        .segments
        .iter()
        .enumerate()
        .min_by(|a, b| {
            a.1.centroid_px
                .distance_squared(p_drone)
                .total_cmp(&b.1.centroid_px.distance_squared(p_drone))
        })
        .map(|(i, _)| i)
}

/// Robust Eq. 1: the roof segment under `p_drone`, else the one with the pixel
/// nearest to `p_drone`. `None` when there is no roof segment.
pub fn identify_roof(roofs: &Components, p_drone: Vec2) -> Option<(usize, RoofChoice)> {
    if let Some(px) = pixel_containing(p_drone, roofs.width(), roofs.height())
        && let Some(i) = roofs.segment_at(px.u as usize, px.v as usize)
    {
        return Some((i, RoofChoice::UnderDrone));
    }
    roofs
        .segments
        .iter()
        .enumerate()
        .map(|(i, s)| (i, s.distance_to_pixels(p_drone)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, distance_px)| (i, RoofChoice::NearestPixel { distance_px }))
}

/// Where a down camera was and how high above the surface it saw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraGround {
    /// Intrinsics matching the label map's resolution.
    pub intrinsics: Intrinsics,
    /// Estimated camera pose, `T_world_cam` (from odometry).
    pub t_world_cam: Transform,
    /// Range-finder height (m) used for the back-projection (Eq. 7).
    pub height_m: f32,
}

impl CameraGround {
    /// World point seen at image point `p` on the plane `height_m` below the camera.
    fn ground_point_world(&self, p: Vec2) -> Vec3 {
        self.t_world_cam
            .transform_point(self.intrinsics.back_project(p.x, p.y, self.height_m))
    }

    /// Image point of a world point, `None` behind the camera.
    pub(crate) fn image_point(&self, p_world: Vec3) -> Option<Vec2> {
        let p_cam = self.t_world_cam.inverse().transform_point(p_world);
        self.intrinsics.project(p_cam).map(|(u, v)| Vec2::new(u, v))
    }

    /// Image point of the ground under world point `p` (x, y; on the plane
    /// `height_m` below the camera), `None` behind the camera.
    pub(crate) fn ground_pixel(&self, p_world: Vec3) -> Option<Vec2> {
        let z = self.t_world_cam.translation.z - self.height_m;
        self.image_point(Vec3::new(p_world.x, p_world.y, z))
    }
}

/// The most roof points the tracker keeps (subsampled evenly).
const MAX_TRACKED_POINTS: usize = 512;
/// Overlap is only measured when at least this fraction of the tracked roof
/// points is predicted inside the new image.
const MIN_IN_VIEW_FRACTION: f32 = 0.1;

/// Keeps following the recipient's roof from frame to frame.
///
/// Start with [`RoofTracker::default`] over the GPS target; the first
/// [`RoofTracker::select`] uses [`identify_roof`], later ones predict the
/// previous roof into the new image with the camera poses and keep the segment
/// it lands on. Call [`RoofTracker::reset`] to start over.
#[derive(Debug, Clone, Default)]
pub struct RoofTracker {
    points_world: Vec<Vec3>,
    centroid_world: Option<Vec3>,
    front: Option<RememberedFront>,
}

/// The most confident front estimate so far, in the world frame.
#[derive(Debug, Clone, Copy, PartialEq)]
struct RememberedFront {
    /// Unit vector (world xy) from the house toward the street.
    dir_world: Vec2,
    /// The estimate's confidence.
    confidence: f32,
    /// Distance from the roof centroid to the street band along the front (m).
    street_offset_m: Option<f32>,
}

/// A later frame's front estimate within this angle of the remembered one is
/// taken as it is (it agrees); beyond it, the more confident one wins.
const FRONT_AGREEMENT_DEG: f32 = 30.0;
/// A disagreeing estimate replaces the remembered one only when it is this
/// much more confident: a road seen at last beats a paved-area guess, but one
/// road normal does not beat another on a few hundredths of elongation: the
/// first clear view of the street, from over the house, is kept, not
/// swapped for a driveway seen from the back yard (see docs/descent.md,
/// 'Cases behind the rules', remembered front).
const FRONT_REPLACE_MARGIN: f32 = 0.2;

impl RoofTracker {
    /// A tracker with no roof yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Forgets the tracked roof.
    pub fn reset(&mut self) {
        self.points_world.clear();
        self.centroid_world = None;
        self.front = None;
    }

    /// Fuses this frame's front estimate with the ones before it.
    ///
    /// The front of a house does not turn while the drone flies: what changes
    /// is what the camera sees. Over the house the street is in view; over the
    /// back yard it may not be, and a side driveway leaving the image then
    /// looks like the way to the street. So the tracker keeps the most
    /// confident estimate (in the world frame, through the camera pose), and a
    /// later estimate that points more than [`FRONT_AGREEMENT_DEG`] away from
    /// it, with no more confidence, is replaced by the remembered front
    /// (method [`FrontMethod::Remembered`]). A clearly more confident estimate
    /// (a road seen at last, [`FRONT_REPLACE_MARGIN`]) replaces the memory. `m_per_px` converts the street
    /// offset between frames.
    pub fn fuse_front(
        &mut self,
        estimate: FrontEstimate,
        camera: &CameraGround,
        m_per_px: f32,
    ) -> FrontEstimate {
        let m_per_px = if m_per_px.is_finite() && m_per_px > 0.0 {
            m_per_px
        } else {
            return estimate;
        };
        let c = estimate.roof_centroid_px;
        let c_world = camera.ground_point_world(c);
        let ahead = camera.ground_point_world(c + estimate.front_px * 10.0);
        let dir_world = (ahead - c_world).truncate().normalize_or_zero();
        let fresh = RememberedFront {
            dir_world,
            confidence: estimate.confidence,
            street_offset_m: estimate.street_offset_px.map(|o| o * m_per_px),
        };
        let Some(memory) = self.front else {
            if dir_world != Vec2::ZERO {
                self.front = Some(fresh);
            }
            return estimate;
        };
        if dir_world != Vec2::ZERO && estimate.confidence > memory.confidence + FRONT_REPLACE_MARGIN
        {
            self.front = Some(fresh);
            return estimate;
        }
        let agrees = dir_world.dot(memory.dir_world) >= FRONT_AGREEMENT_DEG.to_radians().cos();
        if agrees {
            let mut e = estimate;
            if e.street_offset_px.is_none() {
                e.street_offset_px = memory.street_offset_m.map(|o| o / m_per_px);
            }
            return e;
        }
        match self.remembered_front(c, camera, m_per_px) {
            Some(remembered) => FrontEstimate {
                paved_segment: estimate.paved_segment,
                snapped_to_roof_axis: estimate.snapped_to_roof_axis,
                // The road this frame saw runs where it runs, whichever way
                // the house is taken to face.
                street_dir_px: estimate.street_dir_px,
                ..remembered
            },
            None => estimate,
        }
    }

    /// The remembered front (see [`RoofTracker::fuse_front`]) seen in a new
    /// frame from the roof centroid `roof_centroid_px`; `None` before any
    /// estimate. The planner falls back on it when a frame shows no paved
    /// area at all (over a back yard, the street is often out of view).
    pub fn remembered_front(
        &self,
        roof_centroid_px: Vec2,
        camera: &CameraGround,
        m_per_px: f32,
    ) -> Option<FrontEstimate> {
        let memory = self.front?;
        if !(m_per_px.is_finite() && m_per_px > 0.0) {
            return None;
        }
        let c = roof_centroid_px;
        let tip = camera.ground_point_world(c) + memory.dir_world.extend(0.0) * 5.0;
        let front_px = camera
            .image_point(tip)
            .map(|q| (q - c).normalize_or_zero())
            .filter(|f| *f != Vec2::ZERO)?;
        Some(FrontEstimate {
            front_px,
            roof_centroid_px: c,
            paved_anchor_px: c + front_px * 10.0,
            method: FrontMethod::Remembered,
            confidence: memory.confidence,
            paved_segment: None,
            street_offset_px: memory.street_offset_m.map(|o| o / m_per_px),
            snapped_to_roof_axis: false,
            street_dir_px: None,
        })
    }

    /// Whether a roof is being tracked.
    pub fn is_tracking(&self) -> bool {
        self.centroid_world.is_some()
    }

    /// Predicted image position of the tracked roof's centroid in a frame.
    pub fn predicted_centroid_px(&self, camera: &CameraGround) -> Option<Vec2> {
        self.centroid_world.and_then(|c| camera.image_point(c))
    }

    /// Chooses the recipient's roof among `roofs` in a frame taken by `camera`,
    /// and remembers it for the next frame.
    pub fn select(
        &mut self,
        roofs: &Components,
        camera: &CameraGround,
        config: &DescentConfig,
    ) -> Result<(usize, RoofChoice), DescentError> {
        let (w, h) = (roofs.width(), roofs.height());
        let chosen = match self.centroid_world {
            None => {
                identify_roof(roofs, super::mask::p_drone(w, h)).ok_or(DescentError::NoRoof {
                    min_area_px: 0,
                    width: w,
                    height: h,
                })?
            }
            Some(c_world) => {
                let mut votes = vec![0usize; roofs.len()];
                let mut in_view = 0usize;
                for &p in &self.points_world {
                    let Some(q) = camera
                        .image_point(p)
                        .and_then(|q| pixel_containing(q, w, h))
                    else {
                        continue;
                    };
                    in_view += 1;
                    let hit = roofs.segment_at(q.u as usize, q.v as usize);
                    if let Some(v) = hit.and_then(|i| votes.get_mut(i)) {
                        *v += 1;
                    }
                }
                // The overlap counts only the part of the old roof still in view
                // (the drone flies away from it), but needs enough of it.
                let enough =
                    (self.points_world.len() as f32 * MIN_IN_VIEW_FRACTION).ceil() as usize;
                let total = if in_view >= enough.max(1) {
                    in_view
                } else {
                    usize::MAX
                };
                let best = votes
                    .iter()
                    .enumerate()
                    .max_by(|a, b| a.1.cmp(b.1).then(b.0.cmp(&a.0)))
                    .map(|(i, &n)| (i, n as f32 / total as f32));
                let predicted_px = camera.image_point(c_world).unwrap_or(Vec2::splat(f32::NAN));
                match best {
                    Some((i, overlap)) if overlap >= config.track_min_overlap => {
                        (i, RoofChoice::Tracked { overlap })
                    }
                    _ => {
                        let m_per_px = camera.height_m / camera.intrinsics.fx.abs().max(1e-6);
                        let nearest = roofs
                            .segments
                            .iter()
                            .enumerate()
                            .map(|(i, s)| (i, s.distance_to_pixels(predicted_px) * m_per_px))
                            .filter(|(_, d)| d.is_finite())
                            .min_by(|a, b| a.1.total_cmp(&b.1));
                        match nearest {
                            Some((i, distance_m)) if distance_m <= config.track_gate_m => {
                                (i, RoofChoice::TrackedNearest { distance_m })
                            }
                            _ => return Err(DescentError::RoofLost { predicted_px }),
                        }
                    }
                }
            }
        };
        self.remember(roofs, chosen.0, camera);
        Ok(chosen)
    }

    fn remember(&mut self, roofs: &Components, index: usize, camera: &CameraGround) {
        let Some(seg) = roofs.segments.get(index) else {
            return;
        };
        let stride = seg.pixels.len().div_ceil(MAX_TRACKED_POINTS).max(1);
        self.points_world = seg
            .pixels
            .iter()
            .step_by(stride)
            .map(|p| camera.ground_point_world(p.center()))
            .collect();
        self.centroid_world = Some(camera.ground_point_world(seg.centroid_px));
    }
}

#[cfg(test)]
mod tests {
    use super::super::components::{Connectivity, class_segments};
    use super::*;
    use doorstep_core::{AerialClass, LabelMap, Pose, T_BODY_DOWNCAM};

    /// Two houses: a big one whose edge is under the drone, a small neighbour
    /// whose centroid is nearer to the drone than the big roof's centroid.
    fn near_edge_map() -> LabelMap {
        LabelMap::from_fn(64, 64, |u, v| {
            let big = (2..33).contains(&u) && (10..54).contains(&v);
            let small = (38..46).contains(&u) && (28..36).contains(&v);
            if big || small {
                AerialClass::Roof
            } else {
                AerialClass::Grass
            }
        })
    }

    #[test]
    fn paper_eq1_picks_the_neighbour_near_the_edge_and_we_do_not() {
        let m = near_edge_map();
        let roofs = class_segments(&m, AerialClass::Roof, Connectivity::Four, 4);
        let p = super::super::mask::p_drone(64, 64); // (32, 32): last column of the big roof
        let big = roofs.segment_at(10, 30).unwrap();
        let small = roofs.segment_at(40, 30).unwrap();
        assert_eq!(roof_by_centroid_eq1(&roofs, p), Some(small));
        assert_eq!(
            identify_roof(&roofs, p),
            Some((big, RoofChoice::UnderDrone))
        );
    }

    #[test]
    fn nearest_pixel_wins_over_nearest_centroid_when_off_the_roof() {
        // The drone is in the 5-px gap right of the big roof (u = 33..38).
        let mut m = near_edge_map();
        for v in 0..64 {
            m.set(32, v, AerialClass::Grass);
            m.set(31, v, AerialClass::Grass);
        }
        let roofs = class_segments(&m, AerialClass::Roof, Connectivity::Four, 4);
        let p = Vec2::new(33.0, 32.5);
        let big = roofs.segment_at(10, 30).unwrap();
        let small = roofs.segment_at(40, 30).unwrap();
        assert_eq!(roof_by_centroid_eq1(&roofs, p), Some(small));
        let (i, how) = identify_roof(&roofs, p).unwrap();
        assert_eq!(i, big);
        assert_eq!(how, RoofChoice::NearestPixel { distance_px: 2.5 });
        assert!(
            identify_roof(
                &class_segments(
                    &LabelMap::filled(4, 4, AerialClass::Grass),
                    AerialClass::Roof,
                    Connectivity::Four,
                    1
                ),
                p
            )
            .is_none()
        );
    }

    fn camera_at(x: f32, y: f32, h: f32, yaw: f32) -> CameraGround {
        let t = Pose::new(Vec3::new(x, y, h), yaw)
            .to_transform()
            .compose(&T_BODY_DOWNCAM);
        CameraGround {
            intrinsics: Intrinsics::from_hfov(64, 64, 90f32.to_radians()),
            t_world_cam: t,
            height_m: h,
        }
    }

    /// A 64x64 view from 32 m (1 m per pixel) of two 8x8 m roofs centred at world
    /// (0, 0) ("ours") and (14, 0) (the neighbour), seen from a camera at (cx, cy).
    fn view(cx: f32, cy: f32, ours: bool) -> LabelMap {
        let cam = camera_at(cx, cy, 32.0, 0.0);
        LabelMap::from_fn(64, 64, |u, v| {
            let p = cam.ground_point_world(Vec2::new(u as f32 + 0.5, v as f32 + 0.5));
            let in_roof = |x0: f32| (p.x - x0).abs() < 4.0 && p.y.abs() < 4.0;
            if (ours && in_roof(0.0)) || in_roof(14.0) {
                AerialClass::Roof
            } else {
                AerialClass::Grass
            }
        })
    }

    #[test]
    fn tracker_keeps_the_chosen_roof_while_the_drone_moves_toward_the_neighbour() {
        let cfg = DescentConfig::default();
        let mut tr = RoofTracker::new();
        let roof_id = |m: &LabelMap, cam: &CameraGround, x: f32| {
            let roofs = class_segments(m, AerialClass::Roof, Connectivity::Four, 4);
            let px = cam.image_point(Vec3::new(x, 0.0, 0.0)).unwrap();
            (
                roofs.segment_at(px.x as usize, px.y as usize).unwrap(),
                roofs,
            )
        };
        // Over our roof at world (0, 0).
        let cam0 = camera_at(0.0, 0.0, 32.0, 0.0);
        let m0 = view(0.0, 0.0, true);
        let (ours0, roofs0) = roof_id(&m0, &cam0, 0.0);
        assert_eq!(tr.select(&roofs0, &cam0, &cfg).unwrap().0, ours0);
        // Moved 12 m east: now the neighbour (x = 14) is under the drone.
        let cam1 = camera_at(12.0, 0.0, 32.0, 0.0);
        let m1 = view(12.0, 0.0, true);
        let (ours1, roofs1) = roof_id(&m1, &cam1, 0.0);
        let (neighbour1, _) = roof_id(&m1, &cam1, 14.0);
        assert_eq!(
            identify_roof(&roofs1, Vec2::new(32.0, 32.0)).unwrap().0,
            neighbour1
        );
        let (i, how) = tr.select(&roofs1, &cam1, &cfg).unwrap();
        assert_eq!(i, ours1);
        assert!(
            matches!(how, RoofChoice::Tracked { overlap } if overlap > 0.9),
            "{how:?}"
        );
        // Further on, our roof is half out of the image: still tracked.
        let cam_far = camera_at(30.0, 0.0, 32.0, 0.0);
        let m_far = view(30.0, 0.0, true);
        let roofs_far = class_segments(&m_far, AerialClass::Roof, Connectivity::Four, 4);
        let neighbour_far = roof_id(&m_far, &cam_far, 14.0).0;
        let ours_far = roofs_far
            .segments
            .iter()
            .position(|s| s.touches_border)
            .unwrap();
        assert_ne!(ours_far, neighbour_far);
        let mut tr_far = tr.clone();
        let (i, how) = tr_far.select(&roofs_far, &cam_far, &cfg).unwrap();
        assert_eq!(i, ours_far, "{how:?}");
        assert!(matches!(how, RoofChoice::Tracked { .. }), "{how:?}");
        // A frame where our roof has vanished (mis-segmented): lost, not switched.
        let m2 = view(12.0, 0.0, false);
        let roofs2 = class_segments(&m2, AerialClass::Roof, Connectivity::Four, 4);
        assert!(matches!(
            tr.select(&roofs2, &cam1, &cfg),
            Err(DescentError::RoofLost { .. })
        ));
        tr.reset();
        assert!(!tr.is_tracking());
    }

    fn front_estimate(front_px: Vec2, confidence: f32, method: FrontMethod) -> FrontEstimate {
        FrontEstimate {
            front_px,
            roof_centroid_px: Vec2::new(32.0, 32.0),
            paved_anchor_px: Vec2::new(32.0, 32.0) + front_px * 10.0,
            method,
            confidence,
            paved_segment: None,
            street_offset_px: Some(12.0),
            snapped_to_roof_axis: false,
            street_dir_px: None,
        }
    }

    /// World xy direction of an image direction seen from `cam` at the centre.
    fn world_dir(cam: &CameraGround, f: Vec2) -> Vec2 {
        let c = Vec2::new(32.0, 32.0);
        (cam.ground_point_world(c + f) - cam.ground_point_world(c))
            .truncate()
            .normalize()
    }

    #[test]
    fn a_less_confident_front_that_turns_away_is_replaced_by_the_remembered_one() {
        let mut t = RoofTracker::new();
        // Over the house, yaw 0: the road is seen toward image +u.
        let cam0 = camera_at(0.0, 0.0, 32.0, 0.0);
        let first = front_estimate(Vec2::X, 1.0, FrontMethod::RoadNormal);
        let out = t.fuse_front(first, &cam0, 1.0);
        assert_eq!(out, first);
        let road_world = world_dir(&cam0, Vec2::X);

        // Over the back yard, turned by 90 deg: a side driveway leaves the
        // image and the frame's own estimate points 90 deg off the road.
        let cam1 = camera_at(-6.0, 0.0, 32.0, std::f32::consts::FRAC_PI_2);
        let wrong = front_estimate(Vec2::X, 0.5, FrontMethod::PavedExit);
        assert!(world_dir(&cam1, wrong.front_px).dot(road_world).abs() < 1e-3);
        let fused = t.fuse_front(wrong, &cam1, 1.0);
        assert_eq!(fused.method, FrontMethod::Remembered);
        assert_eq!(fused.confidence, 1.0);
        assert!(world_dir(&cam1, fused.front_px).dot(road_world) > 0.999);
        assert_eq!(fused.street_offset_px, Some(12.0));
        // The rest of the frame's estimate (centroid) is kept.
        assert_eq!(fused.roof_centroid_px, wrong.roof_centroid_px);

        // An estimate that agrees within 30 deg is this frame's own.
        // (the road's image direction in this frame, turned by 20 deg).
        let agreeing_px = Vec2::from_angle(20f32.to_radians()).rotate(fused.front_px);
        let agreeing = front_estimate(agreeing_px, 0.5, FrontMethod::PavedExit);
        assert_eq!(t.fuse_front(agreeing, &cam1, 1.0), agreeing);

        // A more confident estimate replaces the memory.
        let better = front_estimate(Vec2::Y, 1.5, FrontMethod::RoadNormal);
        assert_eq!(t.fuse_front(better, &cam1, 1.0), better);
        let weak_old = front_estimate(Vec2::X, 1.0, FrontMethod::RoadNormal);
        let again = t.fuse_front(weak_old, &cam1, 1.0);
        assert_eq!(again.method, FrontMethod::Remembered);
        assert!((again.front_px - Vec2::Y).length() < 1e-4, "{again:?}");

        // Reset forgets it.
        t.reset();
        assert_eq!(t.fuse_front(wrong, &cam1, 1.0), wrong);
    }
}
