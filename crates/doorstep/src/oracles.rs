//! The simulator's oracles seen through the autonomy's traits: the
//! segmenter, the door detector, the front view's depth and the known door
//! of the oracle method. Only the episode runner builds them; every report
//! names them.

use doorstep_autonomy::mission::door::{FrontDepth, KnownDoor};
use doorstep_core::{CameraFrame, DepthImage, LabelMap, Pose, StereoFrame, Vec3};
use doorstep_perception::door::{DoorDetection, DoorDetector, DoorKind, ImageBox};
use doorstep_perception::{PerceptionError, Segmenter};
use doorstep_sim::flight::GroundTruthFrames;
use doorstep_sim::oracle::OracleSegmenter;
use doorstep_sim::oracle::doors::{DoorClass, DoorOracle};
use std::sync::Arc;

/// The simulator's door oracle, seen through the autonomy's `DoorDetector`.
pub(crate) struct DoorOracleAdapter(pub(crate) DoorOracle);

impl DoorDetector for DoorOracleAdapter {
    fn detect(&mut self, frame: &StereoFrame) -> Result<Vec<DoorDetection>, PerceptionError> {
        let boxes = self
            .0
            .detect(frame.id)
            .map_err(|e| PerceptionError::BadFrame(e.to_string()))?;
        Ok(boxes
            .into_iter()
            .map(|b| DoorDetection {
                bbox: ImageBox {
                    u_min: b.u_min as f32,
                    v_min: b.v_min as f32,
                    u_max: (b.u_max + 1) as f32,
                    v_max: (b.v_max + 1) as f32,
                },
                kind: match b.class {
                    DoorClass::Door => DoorKind::Door,
                    DoorClass::GarageDoor => DoorKind::GarageDoor,
                },
                score: 1.0,
            })
            .collect())
    }

    fn name(&self) -> &str {
        "oracle"
    }
}

/// The renderer's depth of the left view, seen through `FrontDepth`.
pub(crate) struct OracleDepth(pub(crate) GroundTruthFrames);

impl FrontDepth for OracleDepth {
    fn depth(&mut self, frame: &StereoFrame) -> Result<DepthImage, String> {
        self.0
            .stereo(frame.id)
            .map(|t| t.depth.clone())
            .ok_or_else(|| format!("no ground truth kept for stereo capture {}", frame.id))
    }

    fn name(&self) -> &str {
        "oracle-depth"
    }
}

/// The simulator's oracle, seen through the autonomy's `Segmenter` trait.
pub(crate) struct OracleAdapter(pub(crate) OracleSegmenter);

impl Segmenter for OracleAdapter {
    fn segment(&mut self, frame: &CameraFrame) -> Result<LabelMap, PerceptionError> {
        self.0
            .segment(frame)
            .map_err(|e| PerceptionError::BadFrame(e.to_string()))
    }

    fn name(&self) -> &str {
        self.0.name()
    }
}

/// The recipient's true front door, given to the oracle method in the
/// mission's estimated frame: the truth seen from the drone's true pose,
/// re-expressed from its estimated one, as a perfect relative sensor
/// would report it. The episode loop writes the true pose each step.
pub(crate) struct TrueDoor {
    pub(crate) center: Vec3,
    pub(crate) normal: Vec3,
    pub(crate) true_pose: Arc<std::sync::Mutex<Pose>>,
}

impl KnownDoor for TrueDoor {
    fn door(&mut self, pose_est: &Pose) -> Option<(Vec3, Vec3)> {
        let truth = *self.true_pose.lock().ok()?;
        let est_from_true = pose_est
            .to_transform()
            .compose(&truth.to_transform().inverse());
        Some((
            est_from_true.transform_point(self.center),
            est_from_true.transform_vector(self.normal),
        ))
    }
}
