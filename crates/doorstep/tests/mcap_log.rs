//! The delivery log (`delivery.mcap`, `doorstep::mcap_log`) of a front-door
//! delivery, read back with the `mcap` crate: every channel with its
//! Foxglove schema and as many messages as the episode made; and the
//! flight is the same, bit for bit, whether it is logged or not.

#![allow(clippy::unwrap_used, clippy::expect_used)] // a failed unwrap is a failed test

use doorstep::episode::{
    DepthKind, DoorDetectorKind, EpisodeSpec, Method, Recorder, SegmenterKind, run_episode_with,
};
use doorstep::mcap_log::{frames, read, topics, write::phase_line, write::write_log};
use doorstep_autonomy::{MissionConfig, TraceEvent};
use doorstep_core::{DeliveryTarget, Vec2};
use doorstep_sim::flight::FlightConfig;
use doorstep_sim::generate::{GeneratorParams, generate};
use foxglove::schemas::{CompressedImage, ImageAnnotations, Log, PointCloud};
use prost::Message as _;
use std::collections::BTreeMap;
use std::sync::Arc;

/// A front-door delivery on a development house, every sense an oracle so
/// that the episode is quick (no U-Net, no stereo matching).
fn front_door() -> EpisodeSpec {
    EpisodeSpec {
        scene: Arc::new(generate(101, &GeneratorParams::default())),
        scene_label: "seed-101".into(),
        seed: 101,
        target: DeliveryTarget::FrontDoor,
        start_offset_m: Vec2::ZERO,
        start_height_m: 25.0,
        start_yaw_rad: std::f32::consts::FRAC_PI_2,
        flight: FlightConfig::noiseless(),
        mission: MissionConfig::default(),
        method: Method::Doorstep,
        segmenter: SegmenterKind::Oracle,
        segmenter_model: None,
        door_detector: Some(DoorDetectorKind::Oracle),
        depth: DepthKind::Oracle,
        obstacle_after_photo: false,
    }
}

/// What the file says of one channel.
#[derive(Debug, Default)]
struct Seen {
    schema: String,
    encoding: String,
    log_times: Vec<u64>,
    data: Vec<Vec<u8>>,
}

#[test]
fn a_front_door_log_holds_every_channel_and_logging_changes_nothing() {
    let spec = front_door();
    let plain = run_episode_with(&spec, Recorder::Off).unwrap();
    let logged = run_episode_with(&spec, Recorder::On).unwrap();
    assert!(logged.result.success, "{:#?}", logged.result);
    // The recorder only looks: the same flight, bit for bit.
    assert_eq!(plain.result, logged.result);
    assert_eq!(plain.trajectory, logged.trajectory);
    assert_eq!(plain.trace.events, logged.trace.events);
    assert!(plain.recording.is_none(), "no recording unless asked");
    let rec = logged.recording.as_ref().unwrap();
    assert_eq!(rec.unencoded, 0);

    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("mcap_log-front-door.mcap");
    let summary = write_log(&path, &logged, &spec).unwrap();
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(summary.bytes, bytes.len() as u64);

    let mut seen: BTreeMap<String, Seen> = BTreeMap::new();
    let mut last_time = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        assert_eq!(m.log_time, m.publish_time);
        assert!(m.log_time >= last_time, "the file is in time order");
        last_time = m.log_time;
        let s = seen.entry(m.channel.topic.clone()).or_default();
        s.schema = m
            .channel
            .schema
            .as_ref()
            .map(|s| s.name.clone())
            .unwrap_or_default();
        s.encoding = m.channel.message_encoding.clone();
        s.log_times.push(m.log_time);
        s.data.push(m.data.to_vec());
    }
    for (topic, schema) in topics::ALL {
        let s = seen
            .get(topic)
            .unwrap_or_else(|| panic!("no {topic} in the log: {:?}", seen.keys()));
        assert_eq!(s.schema, schema, "{topic}");
        assert_eq!(s.encoding, "protobuf", "{topic}");
        assert_eq!(
            summary.messages.get(topic).copied(),
            Some(s.log_times.len()),
            "{topic}: the writer's count"
        );
    }
    // The summary a viewer seeks with: statistics, channels, the metadata.
    let index = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("a summary section");
    let stats = index.stats.expect("statistics");
    let total: usize = seen.values().map(|s| s.log_times.len()).sum();
    assert_eq!(stats.message_count, total as u64);
    assert_eq!(stats.channel_count as usize, topics::ALL.len());
    assert_eq!(stats.metadata_count, 1);
    assert!(stats.chunk_count >= 1);
    let meta = read::metadata(&bytes, "doorstep").unwrap();
    assert_eq!(meta.get("target").map(String::as_str), Some("front-door"));
    assert_eq!(meta.get("scene").map(String::as_str), Some("seed-101"));
    let count = |topic: &str| seen.get(topic).map_or(0, |s| s.log_times.len());
    let events = &logged.trace.events;
    let n_events = |f: fn(&TraceEvent) -> bool| events.iter().filter(|e| f(e)).count();

    // One transform message per simulator step, the mounts once.
    assert_eq!(count(topics::TF), logged.trajectory.len());
    assert_eq!(count(topics::TF_STATIC), 1);
    let end_ns = (logged.trajectory.last().unwrap().time_s * 1e9).round() as u64;
    assert_eq!(seen[topics::TF].log_times.last().copied(), Some(end_ns));

    // Every camera frame, and a calibration with each.
    assert!(!rec.down.is_empty() && !rec.front_left.is_empty());
    assert_eq!(count(topics::DOWN_IMAGE), rec.down.len());
    assert_eq!(count(topics::DOWN_CALIBRATION), rec.down.len());
    assert_eq!(count(topics::FRONT_IMAGE), rec.front_left.len());
    assert_eq!(count(topics::FRONT_CALIBRATION), rec.front_left.len());
    let perceived = n_events(|e| matches!(e, TraceEvent::Perceived { .. }));
    assert!(
        count(topics::DOWN_SEGMENTATION) >= perceived.max(1),
        "a segmentation for every down image planned on"
    );
    let down = CompressedImage::decode(&seen[topics::DOWN_IMAGE].data[0][..]).unwrap();
    assert_eq!(
        (down.format.as_str(), down.frame_id.as_str()),
        ("jpeg", frames::CAM_DOWN)
    );
    let pixels = image::load_from_memory(&down.data).unwrap();
    let k = spec.flight.down_camera;
    assert_eq!((pixels.width(), pixels.height()), (k.width, k.height));

    // The detector's boxes on the frames it saw, a door among them.
    assert_eq!(count(topics::FRONT_DOOR_BOXES), rec.door_boxes.len());
    let boxes: usize = seen[topics::FRONT_DOOR_BOXES]
        .data
        .iter()
        .map(|d| ImageAnnotations::decode(&d[..]).unwrap().points.len())
        .sum();
    assert!(boxes >= 1, "no door box in the whole log");

    // Plans, the flown paths, the map, the door.
    let door_paths = n_events(|e| matches!(e, TraceEvent::DoorPath { .. }));
    assert!(door_paths >= 1);
    assert_eq!(count(topics::PLANNED_PATH), door_paths);
    assert_eq!(
        count(topics::SAFE_SPOT),
        n_events(|e| matches!(e, TraceEvent::SafeSpotChosen { .. }))
    );
    let flown_s = logged.trajectory.last().unwrap().time_s;
    assert_eq!(count(topics::FLOWN_TRUE), count(topics::FLOWN_EST));
    assert!(
        count(topics::FLOWN_TRUE) >= flown_s.floor() as usize,
        "a flown path every second"
    );
    assert_eq!(count(topics::VOXELS), 1);
    let cloud = PointCloud::decode(&seen[topics::VOXELS].data[0][..]).unwrap();
    assert!(
        cloud.data.len() / 12 > 100,
        "the voxel map has {} points",
        cloud.data.len() / 12
    );
    assert!(count(topics::DOOR) >= 1);

    // Every trace event as a log line, the phases word for word, and the score.
    assert_eq!(count(topics::LOG), events.len() + 1);
    let logs: Vec<(u64, Log)> = seen[topics::LOG]
        .log_times
        .iter()
        .zip(&seen[topics::LOG].data)
        .map(|(t, d)| (*t, Log::decode(&d[..]).unwrap()))
        .collect();
    let logged_phases: Vec<(u64, String)> = logs
        .iter()
        .filter(|(_, l)| l.message.starts_with("phase "))
        .map(|(t, l)| (*t, l.message.clone()))
        .collect();
    let trace_phases: Vec<(u64, String)> = events
        .iter()
        .filter_map(|e| match e {
            TraceEvent::Phase { time_s, from, to } => {
                Some(((time_s * 1e9).round() as u64, phase_line(from, to)))
            }
            _ => None,
        })
        .collect();
    assert!(trace_phases.len() >= 5);
    assert_eq!(logged_phases, trace_phases);
    assert!(logs.iter().any(|(_, l)| l.message.starts_with("DELIVERED")));

    // The picture drawn from the file alone.
    let picture = read::picture(&bytes).unwrap();
    assert!(picture.width() > 500 && picture.height() > 400);
    let phases = read::phases(&bytes).unwrap();
    assert_eq!(phases.len(), trace_phases.len() + 1);
}
