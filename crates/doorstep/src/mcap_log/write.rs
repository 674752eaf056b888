//! Writes one episode's log ([`super`] says what is in it).
//!
//! The messages are gathered first, each with its simulated time, sorted by
//! time (those at the same time in the order gathered), and only then
//! logged, so that the file is in time order whichever source a message
//! came from.

use super::recorder::Recording;
use super::schema::{
    calibration, door_boxes, door_entity, jpeg, path, pose, safe_spot, sphere, stamp, transform,
};
use super::{frames, sim_nanos, topics};
use crate::episode::{Episode, EpisodeSpec};
use anyhow::{Context, Result};
use doorstep_autonomy::{MissionConfig, TraceEvent};
use doorstep_core::{Quat, T_BODY_DOWNCAM, T_BODY_FRONTCAM, Transform, Vec3};
use doorstep_mapping::voxel::VoxelState;
use foxglove::schemas::{
    CameraCalibration, CompressedImage, FrameTransforms, ImageAnnotations, Log, PackedElementField,
    PointCloud, PosesInFrame, SceneUpdate, log, packed_element_field,
};
use foxglove::{Channel, Context as FoxgloveContext, Encode};
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

/// The flown paths are published this often (simulated s)...
const FLOWN_PUBLISH_S: f64 = 1.0;
/// ... with a pose every this many simulated seconds.
const FLOWN_POSE_S: f64 = 0.25;

/// What [`write_log`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct LogSummary {
    /// Messages per topic (topics with none left out).
    pub messages: BTreeMap<String, usize>,
    /// The file's size (bytes).
    pub bytes: u64,
}

/// One message for one topic.
enum Message {
    Tf(FrameTransforms),
    TfStatic(FrameTransforms),
    DownImage(CompressedImage),
    DownCalibration(CameraCalibration),
    DownSegmentation(CompressedImage),
    FrontImage(CompressedImage),
    FrontCalibration(CameraCalibration),
    FrontDoorBoxes(ImageAnnotations),
    PlannedPath(PosesInFrame),
    FlownTrue(PosesInFrame),
    FlownEst(PosesInFrame),
    SafeSpot(SceneUpdate),
    Voxels(PointCloud),
    Door(SceneUpdate),
    Log(Log),
}

/// One typed channel per topic, in one context of the file's own (so that
/// episodes logged at once, as `bench` flies them, never share a channel).
struct Channels {
    tf: Channel<FrameTransforms>,
    tf_static: Channel<FrameTransforms>,
    down_image: Channel<CompressedImage>,
    down_calibration: Channel<CameraCalibration>,
    down_segmentation: Channel<CompressedImage>,
    front_image: Channel<CompressedImage>,
    front_calibration: Channel<CameraCalibration>,
    front_door_boxes: Channel<ImageAnnotations>,
    planned_path: Channel<PosesInFrame>,
    flown_true: Channel<PosesInFrame>,
    flown_est: Channel<PosesInFrame>,
    safe_spot: Channel<SceneUpdate>,
    voxels: Channel<PointCloud>,
    door: Channel<SceneUpdate>,
    log: Channel<Log>,
}

impl Channels {
    fn new(ctx: &Arc<FoxgloveContext>) -> Self {
        fn channel<T: Encode>(ctx: &Arc<FoxgloveContext>, topic: &str) -> Channel<T> {
            ctx.channel_builder(topic).build::<T>()
        }
        Self {
            tf: channel(ctx, topics::TF),
            tf_static: channel(ctx, topics::TF_STATIC),
            down_image: channel(ctx, topics::DOWN_IMAGE),
            down_calibration: channel(ctx, topics::DOWN_CALIBRATION),
            down_segmentation: channel(ctx, topics::DOWN_SEGMENTATION),
            front_image: channel(ctx, topics::FRONT_IMAGE),
            front_calibration: channel(ctx, topics::FRONT_CALIBRATION),
            front_door_boxes: channel(ctx, topics::FRONT_DOOR_BOXES),
            planned_path: channel(ctx, topics::PLANNED_PATH),
            flown_true: channel(ctx, topics::FLOWN_TRUE),
            flown_est: channel(ctx, topics::FLOWN_EST),
            safe_spot: channel(ctx, topics::SAFE_SPOT),
            voxels: channel(ctx, topics::VOXELS),
            door: channel(ctx, topics::DOOR),
            log: channel(ctx, topics::LOG),
        }
    }

    /// Logs `message` at `nanos`; returns its topic.
    fn log(&self, nanos: u64, message: &Message) -> &'static str {
        match message {
            Message::Tf(m) => {
                self.tf.log_with_time(m, nanos);
                topics::TF
            }
            Message::TfStatic(m) => {
                self.tf_static.log_with_time(m, nanos);
                topics::TF_STATIC
            }
            Message::DownImage(m) => {
                self.down_image.log_with_time(m, nanos);
                topics::DOWN_IMAGE
            }
            Message::DownCalibration(m) => {
                self.down_calibration.log_with_time(m, nanos);
                topics::DOWN_CALIBRATION
            }
            Message::DownSegmentation(m) => {
                self.down_segmentation.log_with_time(m, nanos);
                topics::DOWN_SEGMENTATION
            }
            Message::FrontImage(m) => {
                self.front_image.log_with_time(m, nanos);
                topics::FRONT_IMAGE
            }
            Message::FrontCalibration(m) => {
                self.front_calibration.log_with_time(m, nanos);
                topics::FRONT_CALIBRATION
            }
            Message::FrontDoorBoxes(m) => {
                self.front_door_boxes.log_with_time(m, nanos);
                topics::FRONT_DOOR_BOXES
            }
            Message::PlannedPath(m) => {
                self.planned_path.log_with_time(m, nanos);
                topics::PLANNED_PATH
            }
            Message::FlownTrue(m) => {
                self.flown_true.log_with_time(m, nanos);
                topics::FLOWN_TRUE
            }
            Message::FlownEst(m) => {
                self.flown_est.log_with_time(m, nanos);
                topics::FLOWN_EST
            }
            Message::SafeSpot(m) => {
                self.safe_spot.log_with_time(m, nanos);
                topics::SAFE_SPOT
            }
            Message::Voxels(m) => {
                self.voxels.log_with_time(m, nanos);
                topics::VOXELS
            }
            Message::Door(m) => {
                self.door.log_with_time(m, nanos);
                topics::DOOR
            }
            Message::Log(m) => {
                self.log.log_with_time(m, nanos);
                topics::LOG
            }
        }
    }
}

/// The messages of one episode, each with its time (ns), not yet in order.
#[derive(Default)]
struct Messages(Vec<(u64, Message)>);

impl Messages {
    fn push(&mut self, time_s: f64, message: Message) {
        self.0.push((sim_nanos(time_s), message));
    }
}

/// The flown paths (true and estimated) so far, once every [`FLOWN_PUBLISH_S`]
/// and at the end.
fn flown_paths(episode: &Episode, out: &mut Messages) {
    let mut truth = Vec::new();
    let mut est = Vec::new();
    let mut next_pose_s = 0.0;
    let mut next_publish_s = FLOWN_PUBLISH_S;
    let last = episode.trajectory.len().saturating_sub(1);
    for (i, s) in episode.trajectory.iter().enumerate() {
        if s.time_s >= next_pose_s || i == last {
            truth.push(s.p_true);
            est.push(s.p_est);
            next_pose_s += FLOWN_POSE_S;
        }
        if s.time_s >= next_publish_s || i == last {
            out.push(s.time_s, Message::FlownTrue(path(s.time_s, &truth)));
            out.push(s.time_s, Message::FlownEst(path(s.time_s, &est)));
            next_publish_s += FLOWN_PUBLISH_S;
        }
    }
}

/// The time of a trace event (s).
fn event_time(e: &TraceEvent) -> f64 {
    match e {
        TraceEvent::Phase { time_s, .. }
        | TraceEvent::Perceived { time_s, .. }
        | TraceEvent::PerceptionFailed { time_s, .. }
        | TraceEvent::SafeSpotChosen { time_s, .. }
        | TraceEvent::LandCheck { time_s, .. }
        | TraceEvent::DescentLook { time_s, .. }
        | TraceEvent::DoorLook { time_s, .. }
        | TraceEvent::DoorPath { time_s, .. }
        | TraceEvent::Released { time_s, .. }
        | TraceEvent::Failed { time_s, .. } => *time_s,
    }
}

/// The log line of a phase change.
pub fn phase_line(from: impl std::fmt::Debug, to: impl std::fmt::Debug) -> String {
    format!("phase {from:?} -> {to:?}")
}

fn log_line(time_s: f64, level: log::Level, name: &str, message: String) -> Log {
    Log {
        timestamp: stamp(time_s),
        level: level as i32,
        message,
        name: name.into(),
        ..Default::default()
    }
}

/// Every trace event as a log line, and what it shows in 3D.
fn trace_messages(episode: &Episode, out: &mut Messages) -> Result<()> {
    for e in &episode.trace.events {
        let t = event_time(e);
        let (level, text) = match e {
            TraceEvent::Phase { from, to, .. } => (log::Level::Info, phase_line(from, to)),
            TraceEvent::PerceptionFailed { .. } => (
                log::Level::Warning,
                serde_json::to_string(e).context("internal: a trace event as JSON")?,
            ),
            TraceEvent::Failed { .. } => (
                log::Level::Error,
                serde_json::to_string(e).context("internal: a trace event as JSON")?,
            ),
            _ => (
                log::Level::Info,
                serde_json::to_string(e).context("internal: a trace event as JSON")?,
            ),
        };
        out.push(t, Message::Log(log_line(t, level, "mission", text)));
        match e {
            TraceEvent::DoorPath { points, .. } => {
                out.push(t, Message::PlannedPath(path(t, points)));
            }
            TraceEvent::SafeSpotChosen {
                ground_world_est,
                clearance_m,
                ..
            } => out.push(
                t,
                Message::SafeSpot(safe_spot(t, *ground_world_est, *clearance_m)),
            ),
            _ => {}
        }
    }
    Ok(())
}

/// The door: every fix the trace kept, when it was made, and the track's
/// fused door with its drop point at the end.
fn door_messages(episode: &Episode, drop_offset_m: f32, end_s: f64, out: &mut Messages) {
    let trace = &episode.trace;
    let mut last_time = f64::NEG_INFINITY;
    for shot in trace.door_shots.iter().chain(trace.last_door_shot.as_ref()) {
        if shot.time_s <= last_time {
            continue;
        }
        last_time = shot.time_s;
        if let Some((p, n)) = shot.fix {
            out.push(
                shot.time_s,
                Message::Door(SceneUpdate {
                    entities: vec![door_entity(shot.time_s, "door-fix", p, n, [230, 30, 30])],
                    ..Default::default()
                }),
            );
        }
    }
    let Some(stage) = &episode.door_stage else {
        return;
    };
    let Some(est) = stage.track.estimate() else {
        return;
    };
    let mut fused = door_entity(
        end_s,
        "door",
        est.point_world,
        est.normal_world,
        [250, 230, 40],
    );
    // The drop point, out along the horizontal normal on the ground, as the
    // approach aims at it.
    if let Ok(drop) = est.drop_point(drop_offset_m, stage.ground_z) {
        fused.spheres.push(sphere(drop, 0.25, [255, 140, 0]));
    }
    out.push(
        end_s,
        Message::Door(SceneUpdate {
            entities: vec![fused],
            ..Default::default()
        }),
    );
}

/// The voxel map's occupied voxel centres (x, y, z float32).
fn voxel_cloud(episode: &Episode, end_s: f64, out: &mut Messages) {
    let Some(stage) = &episode.door_stage else {
        return;
    };
    let voxels = &stage.voxels;
    let mut data = Vec::new();
    for (key, state, _) in voxels.known_voxels() {
        if matches!(state, VoxelState::Occupied) {
            let c = voxels.voxel_center(key);
            for x in [c.x, c.y, c.z] {
                data.extend_from_slice(&x.to_le_bytes());
            }
        }
    }
    let field = |name: &str, offset: u32| PackedElementField {
        name: name.into(),
        offset,
        r#type: packed_element_field::NumericType::Float32 as i32,
    };
    out.push(
        end_s,
        Message::Voxels(PointCloud {
            timestamp: stamp(end_s),
            frame_id: frames::WORLD.into(),
            pose: pose(Vec3::ZERO, Quat::IDENTITY),
            point_stride: 12,
            fields: vec![field("x", 0), field("y", 4), field("z", 8)],
            data: data.into(),
        }),
    );
}

/// Every message of the episode, in time order.
fn messages(
    episode: &Episode,
    recording: &Recording,
    mission: &MissionConfig,
) -> Result<Vec<(u64, Message)>> {
    let mut out = Messages::default();
    let end_s = episode.trajectory.last().map_or(0.0, |s| s.time_s);
    out.push(
        0.0,
        Message::TfStatic(FrameTransforms {
            transforms: vec![
                transform(0.0, frames::BASE_LINK, frames::CAM_DOWN, &T_BODY_DOWNCAM),
                transform(
                    0.0,
                    frames::BASE_LINK,
                    frames::CAM_FRONT_LEFT,
                    &T_BODY_FRONTCAM,
                ),
            ],
        }),
    );
    for s in &episode.trajectory {
        let rotation = Quat::from_rotation_z(s.yaw);
        let truth = Transform {
            rotation,
            translation: s.p_true,
        };
        let est = Transform {
            rotation,
            translation: s.p_est,
        };
        out.push(
            s.time_s,
            Message::Tf(FrameTransforms {
                transforms: vec![
                    transform(s.time_s, frames::WORLD, frames::BASE_LINK, &truth),
                    transform(s.time_s, frames::WORLD, frames::BASE_LINK_EST, &est),
                ],
            }),
        );
    }
    for img in &recording.down {
        out.push(img.stamp_s, Message::DownImage(jpeg(img, frames::CAM_DOWN)));
        out.push(
            img.stamp_s,
            Message::DownCalibration(calibration(img.stamp_s, frames::CAM_DOWN, &img.intrinsics)),
        );
    }
    for img in &recording.segmentation {
        out.push(
            img.stamp_s,
            Message::DownSegmentation(jpeg(img, frames::CAM_DOWN)),
        );
    }
    for img in &recording.front_left {
        out.push(
            img.stamp_s,
            Message::FrontImage(jpeg(img, frames::CAM_FRONT_LEFT)),
        );
        out.push(
            img.stamp_s,
            Message::FrontCalibration(calibration(
                img.stamp_s,
                frames::CAM_FRONT_LEFT,
                &img.intrinsics,
            )),
        );
    }
    for found in &recording.door_boxes {
        out.push(found.stamp_s, Message::FrontDoorBoxes(door_boxes(found)));
    }
    flown_paths(episode, &mut out);
    trace_messages(episode, &mut out)?;
    door_messages(episode, mission.door.drop_offset_m, end_s, &mut out);
    voxel_cloud(episode, end_s, &mut out);
    let r = &episode.result;
    let verdict = format!(
        "{} to {} on {} in {:.1} s{}",
        if r.success { "DELIVERED" } else { "FAILED" },
        r.target,
        r.scene,
        r.time_s,
        r.failure
            .as_deref()
            .map(|f| format!(": {f}"))
            .unwrap_or_default()
    );
    let level = if r.success {
        log::Level::Info
    } else {
        log::Level::Warning
    };
    out.push(
        end_s,
        Message::Log(log_line(end_s, level, "scoring", verdict)),
    );
    if recording.unencoded > 0 {
        out.push(
            end_s,
            Message::Log(log_line(
                end_s,
                log::Level::Warning,
                "log",
                format!(
                    "{} camera images could not be JPEG-encoded and are not in this log",
                    recording.unencoded
                ),
            )),
        );
    }
    let mut all = out.0;
    all.sort_by_key(|(t, _)| *t);
    Ok(all)
}

/// The episode's description in the file's metadata record `doorstep`.
fn metadata(episode: &Episode, spec: &EpisodeSpec) -> BTreeMap<String, String> {
    let r = &episode.result;
    let mut m = BTreeMap::new();
    m.insert("scene".into(), r.scene.clone());
    m.insert("seed".into(), r.seed.to_string());
    m.insert("target".into(), r.target.to_string());
    m.insert("method".into(), r.method.clone());
    m.insert("segmenter".into(), r.segmenter.clone());
    if let Some(d) = &r.door_perception {
        m.insert("door_perception".into(), d.clone());
    }
    m.insert("oracle_used".into(), r.oracle_used.to_string());
    m.insert("success".into(), r.success.to_string());
    if let Some(a) = &spec.scene.attribution {
        m.insert("attribution".into(), a.clone());
    }
    m.insert(
        "time".into(),
        "log times are simulated nanoseconds since the episode's start".into(),
    );
    m
}

/// Writes `episode`'s log to `path` (replacing a file there); `spec` is
/// what it was flown from. The episode must have been flown with a
/// recording ([`crate::episode::run_episode_with`]).
pub fn write_log(path: &Path, episode: &Episode, spec: &EpisodeSpec) -> Result<LogSummary> {
    let recording = episode.recording.as_ref().context(
        "internal: this episode was flown without a recording, so its camera frames are gone: \
         fly it with run_episode_with(.., Recorder::On)",
    )?;
    let messages = messages(episode, recording, &spec.mission)?;
    let file = std::fs::File::create(path)
        .with_context(|| format!("could not create {}", path.display()))?;
    let ctx = FoxgloveContext::new();
    let writer = ctx
        .mcap_writer()
        .create(std::io::BufWriter::new(file))
        .with_context(|| format!("could not start the MCAP log {}", path.display()))?;
    writer
        .write_metadata("doorstep", metadata(episode, spec))
        .with_context(|| format!("could not write {}", path.display()))?;
    let channels = Channels::new(&ctx);
    let mut counts: BTreeMap<String, usize> = BTreeMap::new();
    for (nanos, m) in &messages {
        *counts
            .entry(channels.log(*nanos, m).to_string())
            .or_default() += 1;
    }
    let buffered = writer
        .close()
        .with_context(|| format!("could not finish the MCAP log {}", path.display()))?;
    let file = buffered
        .into_inner()
        .map_err(|e| e.into_error())
        .with_context(|| format!("could not write {}", path.display()))?;
    drop(file);
    let bytes = std::fs::metadata(path)
        .with_context(|| format!("could not read back {}", path.display()))?
        .len();
    Ok(LogSummary {
        messages: counts,
        bytes,
    })
}
