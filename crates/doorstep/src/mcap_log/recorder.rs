//! What a delivery's log needs that an episode does not keep: every camera
//! frame, every segmentation and every door detector's boxes.
//!
//! Three thin wrappers forward to the real thing and keep a compressed copy
//! on the side: [`RecordingSensors`] round the simulated drone's sensors,
//! [`RecordingSegmenter`] round the segmenter and [`RecordingDetector`]
//! round the door detector. They hand back exactly what they were handed,
//! so the mission decides the same whether a log is kept or not (the
//! `mcap_log` test flies one episode both ways and compares). An episode
//! flown without a log never builds them.

use doorstep_core::{
    CameraFrame, Intrinsics, LabelMap, Odometry, RangeReading, RgbImage, SensorError, Sensors,
    StereoFrame,
};
use doorstep_perception::door::{DoorDetection, DoorDetector};
use doorstep_perception::{PerceptionError, Segmenter};
use std::sync::{Arc, Mutex, PoisonError};

/// JPEG quality of the logged frames: the simulator's textures show no
/// blocks at it, and a 512^2 down frame takes some 60 kB.
const JPEG_QUALITY: u8 = 85;

/// How strongly the segmentation's colours cover the down image.
const OVERLAY_ALPHA: f32 = 0.5;

/// One camera image as the log keeps it.
#[derive(Debug, Clone)]
pub struct LoggedImage {
    /// The capture's id (the frame the image came from).
    pub frame_id: u64,
    /// Simulated time of the capture (s).
    pub stamp_s: f64,
    /// The camera's intrinsics at the image's size.
    pub intrinsics: Intrinsics,
    /// The image, JPEG-compressed.
    pub jpeg: Vec<u8>,
}

/// The door detector's boxes in one front frame.
#[derive(Debug, Clone)]
pub struct LoggedDetections {
    /// The stereo frame's capture id.
    pub frame_id: u64,
    /// Simulated time of the frame (s).
    pub stamp_s: f64,
    /// The boxes, as the detector gave them to the mission.
    pub detections: Vec<DoorDetection>,
}

/// Everything the wrappers kept, in the order it happened.
#[derive(Debug, Clone, Default)]
pub struct Recording {
    /// Every down camera frame.
    pub down: Vec<LoggedImage>,
    /// Every segmentation, drawn over its down frame (the labels' colours
    /// as `pictures` draws them), at the frame's stamp.
    pub segmentation: Vec<LoggedImage>,
    /// The left image of every front stereo pair (the right one is left
    /// out: it is the left seen 0.12 m aside).
    pub front_left: Vec<LoggedImage>,
    /// The door detector's boxes for every front frame it was run on.
    pub door_boxes: Vec<LoggedDetections>,
    /// Images the JPEG encoder refused (none is expected; counted so that a
    /// log missing frames says so).
    pub unencoded: usize,
}

/// The recording the wrappers of one episode share.
pub type SharedRecording = Arc<Mutex<Recording>>;

/// Runs `f` on the shared recording. A wrapper never panics while holding
/// it, so a poisoned lock (a panic elsewhere, caught by the mission) still
/// holds a whole recording: it is used as it is.
fn with_recording(recording: &SharedRecording, f: impl FnOnce(&mut Recording)) {
    let mut guard = recording.lock().unwrap_or_else(PoisonError::into_inner);
    f(&mut guard);
}

/// `image` as JPEG bytes, `None` when the encoder refuses it.
pub fn encode_jpeg(image: &RgbImage) -> Option<Vec<u8>> {
    let mut out = Vec::new();
    image::codecs::jpeg::JpegEncoder::new_with_quality(&mut out, JPEG_QUALITY)
        .encode_image(image)
        .ok()?;
    Some(out)
}

/// Keeps `image` in `list`, or counts it as unencoded.
fn keep(
    recording: &mut Recording,
    list: fn(&mut Recording) -> &mut Vec<LoggedImage>,
    frame_id: u64,
    stamp_s: f64,
    intrinsics: Intrinsics,
    image: &RgbImage,
) {
    match encode_jpeg(image) {
        Some(jpeg) => list(recording).push(LoggedImage {
            frame_id,
            stamp_s,
            intrinsics: intrinsics.scaled_to(image.width(), image.height()),
            jpeg,
        }),
        None => recording.unencoded += 1,
    }
}

/// The sensors `inner` with every camera frame kept in the recording.
pub struct RecordingSensors<'a, S: Sensors> {
    inner: &'a mut S,
    recording: &'a SharedRecording,
}

impl<'a, S: Sensors> RecordingSensors<'a, S> {
    /// Wraps `inner` for one mission step.
    pub fn new(inner: &'a mut S, recording: &'a SharedRecording) -> Self {
        Self { inner, recording }
    }
}

impl<S: Sensors> Sensors for RecordingSensors<'_, S> {
    fn odometry(&self) -> Odometry {
        self.inner.odometry()
    }

    fn capture_down(&mut self) -> Result<CameraFrame, SensorError> {
        let frame = self.inner.capture_down()?;
        with_recording(self.recording, |r| {
            keep(
                r,
                |r| &mut r.down,
                frame.id,
                frame.stamp_s,
                frame.intrinsics,
                &frame.image,
            )
        });
        Ok(frame)
    }

    fn range_down(&mut self) -> Result<RangeReading, SensorError> {
        self.inner.range_down()
    }

    fn capture_front_stereo(&mut self) -> Result<StereoFrame, SensorError> {
        let frame = self.inner.capture_front_stereo()?;
        with_recording(self.recording, |r| {
            keep(
                r,
                |r| &mut r.front_left,
                frame.id,
                frame.stamp_s,
                frame.intrinsics,
                &frame.left,
            )
        });
        Ok(frame)
    }
}

/// A segmenter whose every label map is also kept, drawn over its frame.
pub struct RecordingSegmenter {
    inner: Box<dyn Segmenter + Send>,
    recording: SharedRecording,
}

impl RecordingSegmenter {
    /// Wraps `inner`, keeping into `recording`.
    pub fn new(inner: Box<dyn Segmenter + Send>, recording: SharedRecording) -> Self {
        Self { inner, recording }
    }

    fn keep(&self, frame: &CameraFrame, labels: &LabelMap) {
        let (w, h) = frame.image.dimensions();
        // Label maps may come at the network's resolution: drawn at the image's.
        let overlay = crate::pictures::resample_labels(labels, w as usize, h as usize)
            .overlay(&frame.image, OVERLAY_ALPHA);
        with_recording(&self.recording, |r| {
            keep(
                r,
                |r| &mut r.segmentation,
                frame.id,
                frame.stamp_s,
                frame.intrinsics,
                &overlay,
            )
        });
    }
}

impl Segmenter for RecordingSegmenter {
    fn segment(&mut self, frame: &CameraFrame) -> Result<LabelMap, PerceptionError> {
        let labels = self.inner.segment(frame)?;
        self.keep(frame, &labels);
        Ok(labels)
    }

    fn segment_at_height(
        &mut self,
        frame: &CameraFrame,
        height_m: f32,
    ) -> Result<LabelMap, PerceptionError> {
        let labels = self.inner.segment_at_height(frame, height_m)?;
        self.keep(frame, &labels);
        Ok(labels)
    }

    fn name(&self) -> &str {
        self.inner.name()
    }
}

/// A door detector whose every answer is also kept.
pub struct RecordingDetector {
    inner: Box<dyn DoorDetector + Send>,
    recording: SharedRecording,
}

impl RecordingDetector {
    /// Wraps `inner`, keeping into `recording`.
    pub fn new(inner: Box<dyn DoorDetector + Send>, recording: SharedRecording) -> Self {
        Self { inner, recording }
    }
}

impl DoorDetector for RecordingDetector {
    fn detect(&mut self, frame: &StereoFrame) -> Result<Vec<DoorDetection>, PerceptionError> {
        let detections = self.inner.detect(frame)?;
        with_recording(&self.recording, |r| {
            r.door_boxes.push(LoggedDetections {
                frame_id: frame.id,
                stamp_s: frame.stamp_s,
                detections: detections.clone(),
            })
        });
        Ok(detections)
    }

    fn name(&self) -> &str {
        self.inner.name()
    }
}
