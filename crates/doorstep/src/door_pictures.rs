//! Pictures of the front-door stage: the frames in which the door was fixed
//! (its box, point and normal over the left image, beside the depth), the
//! voxel map from above as a height image with the route and the flown path,
//! and the same paths over the aerial image the route was planned on.
//!
//! Colours, in every picture: the route round the house cyan, a detour
//! magenta, the approach to the point above the drop point yellow, the
//! flown path (estimated) white and (true) purple, the door's
//! fused point and normal red, the drop point orange with a black ring, and
//! (ground truth, the scoring's side only) the true drop point green.

use crate::draw;
use crate::episode::Episode;
use crate::pictures::{MapFrame, ramp, side_by_side};
use doorstep_autonomy::mission::door::DoorStage;
use doorstep_autonomy::{DoorShot, MissionTrace, TraceEvent};
use doorstep_core::{DepthImage, Intrinsics, Transform, Vec2, Vec3};
use doorstep_mapping::voxel::VoxelState;
use doorstep_sim::world::Scene;
use image::{Rgb, RgbImage};

const ROUTE: [u8; 3] = [40, 220, 240];
const DETOUR: [u8; 3] = [230, 40, 230];
const APPROACH: [u8; 3] = [250, 230, 40];
const DROP: [u8; 3] = [255, 140, 0];
const FLOWN_EST: [u8; 3] = [245, 245, 245];
const FLOWN_TRUE: [u8; 3] = [150, 40, 200];
const DOOR: [u8; 3] = [230, 30, 30];
const TRUE_DROP: [u8; 3] = [40, 200, 60];

/// Depth shown from blue (this near, m) ...
const DEPTH_NEAR_M: f32 = 0.5;
/// ... to red (this far, m); beyond and unknown black.
const DEPTH_FAR_M: f32 = 12.0;
/// Occupied voxels this near the ground (m) are the ground.
const GROUND_BAND_M: f32 = 0.3;
/// Heights above the ground shown from blue (0 m) to red (this, m).
const HEIGHT_TOP_M: f32 = 6.0;

/// The colour of a path by what it was planned for.
fn path_color(purpose: &str) -> [u8; 3] {
    match purpose {
        "route" => ROUTE,
        "detour" => DETOUR,
        _ => APPROACH,
    }
}

/// The door stage's pictures of one episode (none when the stage never
/// began): `door-frames.png`, `door-voxels.png` and `door-route.png`.
pub fn door_pictures(scene: &Scene, episode: &Episode) -> Vec<(String, RgbImage)> {
    let Some(stage) = episode.door_stage.as_ref() else {
        return Vec::new();
    };
    let mut out = Vec::new();
    if let Some(frames) = door_frames(&episode.trace) {
        out.push(("door-frames.png".into(), frames));
    }
    let true_drop = scene.drop_point(scene.recipient());
    out.push((
        "door-voxels.png".into(),
        voxel_top_down(stage, episode, true_drop),
    ));
    if let Some(route) = route_over_aerial(stage, episode) {
        out.push(("door-route.png".into(), route));
    }
    out
}

/// Depth in colour on a fixed scale ([`DEPTH_NEAR_M`]..[`DEPTH_FAR_M`]), so
/// that frames compare.
fn depth_colors(depth: &DepthImage) -> RgbImage {
    let span = DEPTH_FAR_M - DEPTH_NEAR_M;
    RgbImage::from_fn(depth.width as u32, depth.height as u32, |u, v| match depth
        .get(u as usize, v as usize)
    {
        Some(z) if z.is_finite() && z > 0.0 && z <= DEPTH_FAR_M => {
            Rgb(ramp((z - DEPTH_NEAR_M) / span))
        }
        _ => Rgb([0, 0, 0]),
    })
}

/// A world point in a camera's image (pixels), `None` behind it.
fn to_image(p: Vec3, t_world_cam: &Transform, k: &Intrinsics) -> Option<(f32, f32)> {
    k.project(t_world_cam.inverse().transform_point(p))
}

/// One kept frame: the left image with every door box (green: taken as the
/// front door, red: refused), the fixed point and its normal 1 m long, and
/// the depth beside it.
fn annotated(shot: &DoorShot) -> RgbImage {
    let mut img = shot.image.clone();
    for (b, taken) in &shot.boxes {
        let color = if *taken { [40, 220, 60] } else { [230, 30, 30] };
        let corners = [
            (b.u_min, b.v_min),
            (b.u_max, b.v_min),
            (b.u_max, b.v_max),
            (b.u_min, b.v_max),
        ];
        for i in 0..4 {
            draw::line(&mut img, corners[i], corners[(i + 1) % 4], color);
        }
    }
    if let Some((p, n)) = shot.fix {
        let a = to_image(p, &shot.t_world_left, &shot.intrinsics);
        let b = to_image(p + n, &shot.t_world_left, &shot.intrinsics);
        if let (Some(a), Some(b)) = (a, b) {
            draw::line(&mut img, a, b, DOOR);
            draw::filled_circle(&mut img, b, 2, DOOR);
            draw::cross(&mut img, a, DOOR);
        }
    }
    side_by_side(&[&img, &depth_colors(&shot.depth)], shot.image.height())
}

/// The kept front frames ([`MissionTrace::keep_door_shot`]), one row each:
/// the stage's first frame, the first frames that fixed the door, the last.
pub fn door_frames(trace: &MissionTrace) -> Option<RgbImage> {
    let mut rows: Vec<RgbImage> = trace.door_shots.iter().map(annotated).collect();
    if let Some(last) = &trace.last_door_shot
        && trace
            .door_shots
            .last()
            .is_none_or(|s| s.time_s != last.time_s)
    {
        rows.push(annotated(last));
    }
    let width = rows.iter().map(|r| r.width()).max()?;
    let gap = 8;
    let height = rows.iter().map(|r| r.height() + gap).sum::<u32>() - gap;
    let mut out = RgbImage::from_pixel(width, height, Rgb([255, 255, 255]));
    let mut y = 0;
    for r in &rows {
        image::imageops::replace(&mut out, r, 0, i64::from(y));
        y += r.height() + gap;
    }
    Some(out)
}

/// Every path the stage planned, from the trace, with its purpose.
fn planned_paths(trace: &MissionTrace) -> Vec<(&str, &[Vec3])> {
    trace
        .events
        .iter()
        .filter_map(|e| match e {
            TraceEvent::DoorPath {
                purpose, points, ..
            } => Some((purpose.as_str(), points.as_slice())),
            _ => None,
        })
        .collect()
}

/// Draws a polyline of world points through `to_px`.
fn polyline(
    img: &mut RgbImage,
    points: impl IntoIterator<Item = Vec3>,
    color: [u8; 3],
    to_px: &impl Fn(Vec3) -> Option<(f32, f32)>,
) {
    let mut last = None;
    for p in points {
        let q = to_px(p);
        if let (Some(a), Some(b)) = (last, q) {
            draw::line(img, a, b, color);
        }
        last = q;
    }
}

/// The stage's plans, the flown path, the door and the drop point, drawn
/// through `to_px` (world to pixels).
fn overlay(
    img: &mut RgbImage,
    stage: &DoorStage,
    episode: &Episode,
    true_drop: Option<Vec3>,
    to_px: &impl Fn(Vec3) -> Option<(f32, f32)>,
) {
    let z = stage.ground_z;
    let ring = |poly: &[Vec2]| {
        poly.iter()
            .chain(poly.first())
            .map(|v| v.extend(z))
            .collect::<Vec<_>>()
    };
    polyline(
        img,
        ring(stage.footprint.outline.vertices()),
        [255, 255, 255],
        to_px,
    );
    polyline(
        img,
        ring(stage.footprint.offset.vertices()),
        [150, 150, 150],
        to_px,
    );
    for (purpose, points) in planned_paths(&episode.trace) {
        polyline(img, points.iter().copied(), path_color(purpose), to_px);
    }
    let flown = |f: fn(&doorstep_sim::flight::TrajectorySample) -> Vec3| {
        episode
            .trajectory
            .iter()
            .step_by(5)
            .map(f)
            .collect::<Vec<_>>()
    };
    polyline(img, flown(|s| s.p_est), FLOWN_EST, to_px);
    polyline(img, flown(|s| s.p_true), FLOWN_TRUE, to_px);
    if let Some(p) = true_drop.and_then(to_px) {
        draw::filled_circle(img, p, 3, TRUE_DROP);
    }
    if let Some(est) = stage.track.estimate() {
        let n = est.normal_world.truncate().normalize_or_zero().extend(0.0);
        if let (Some(a), Some(b)) = (to_px(est.point_world), to_px(est.point_world + n)) {
            draw::line(img, a, b, DOOR);
            draw::cross(img, a, DOOR);
        }
        let drop = est.point_world + n;
        if let Some(d) = to_px(drop.truncate().extend(z)) {
            draw::filled_circle(img, d, 3, DROP);
            draw::hollow_circle(img, d, 4, [0, 0, 0]);
        }
    }
}

/// The voxel map from above, 30 m square round the house at 0.05 m a pixel:
/// a column with an occupied voxel above [`GROUND_BAND_M`] is coloured by
/// the highest one's height above the ground (blue 0 m to red
/// [`HEIGHT_TOP_M`]), one occupied only on the ground is olive, one seen
/// only free light grey, the unseen dark; the plans and the flown path over
/// it.
pub fn voxel_top_down(stage: &DoorStage, episode: &Episode, true_drop: Option<Vec3>) -> RgbImage {
    let frame = MapFrame {
        center: stage.house_center(),
        metres_per_px: 0.05,
        size_px: 600,
    };
    let n = frame.size_px as usize;
    let mut top = vec![f32::NEG_INFINITY; n * n];
    let mut free = vec![false; n * n];
    let voxels = &stage.voxels;
    for (key, state, _) in voxels.known_voxels() {
        let c = voxels.voxel_center(key);
        let half = 0.5 * voxels.resolution_m();
        let (u0, v0) = frame.to_px(c.truncate() + Vec2::new(-half, half));
        let (u1, v1) = frame.to_px(c.truncate() + Vec2::new(half, -half));
        let clamp = |x: f32| x.max(0.0).min(n as f32) as usize;
        for v in clamp(v0.round())..clamp(v1.round()) {
            for u in clamp(u0.round())..clamp(u1.round()) {
                let i = v * n + u;
                match state {
                    VoxelState::Occupied => top[i] = top[i].max(c.z - stage.ground_z),
                    _ => free[i] = true,
                }
            }
        }
    }
    let mut img = RgbImage::from_fn(frame.size_px, frame.size_px, |u, v| {
        let i = v as usize * n + u as usize;
        if top[i] > GROUND_BAND_M {
            Rgb(ramp(top[i] / HEIGHT_TOP_M))
        } else if top[i].is_finite() {
            Rgb([120, 120, 70])
        } else if free[i] {
            Rgb([200, 200, 200])
        } else {
            Rgb([40, 40, 40])
        }
    });
    let to_px = |p: Vec3| Some(frame.to_px(p.truncate()));
    overlay(&mut img, stage, episode, true_drop, &to_px);
    img
}

/// The aerial image the route was planned on (the spot's view, else the
/// arrival's), with the footprint, the plans and the flown path projected
/// through its estimated pose.
pub fn route_over_aerial(stage: &DoorStage, episode: &Episode) -> Option<RgbImage> {
    let snaps = &episode.trace.snapshots;
    let snap = snaps
        .iter()
        .find(|s| s.name == "safe-spot")
        .or_else(|| snaps.iter().find(|s| s.name == "arrival"))?;
    let mut img = snap.frame.image.clone();
    let (w, h) = img.dimensions();
    let k = snap.frame.intrinsics.scaled_to(w, h);
    let t = snap.frame.t_world_cam_est();
    let to_px = |p: Vec3| to_image(p, &t, &k);
    overlay(&mut img, stage, episode, None, &to_px);
    Some(img)
}
