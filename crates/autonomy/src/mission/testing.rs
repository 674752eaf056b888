//! Test doubles for the phases' unit tests: sensors that report a pose the
//! test sets, and a segmenter that labels a hand-made house seen from that
//! pose, so that each phase can be stepped on its own.
//!
//! The house (world ENU, metres): a 14 x 10 m roof centred at the origin,
//! its front toward +y (north), a driveway from the facade to the street at
//! x = 1.75..5.25, a sidewalk at y = 13..14.5 and the street at y = 16..24,
//! neighbours' roofs at x = +-20, a back fence at y = -20, grass elsewhere.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers

use super::Tick;
use super::config::MissionConfig;
use super::context::MissionContext;
use doorstep_core::{
    AerialClass, CameraFrame, DeliveryTarget, Intrinsics, LabelMap, Odometry, Pose, RangeReading,
    RgbImage, SensorError, Sensors, StereoFrame, T_BODY_DOWNCAM, T_BODY_FRONTCAM, Vec2, Vec3,
};
use doorstep_perception::{PerceptionError, Segmenter};

/// Side of the test camera's square image (px): small, so tests are fast.
pub const IMAGE_PX: u32 = 160;

/// The hand-made house's class at world point `p` (see the module docs).
pub fn class_at(p: Vec2) -> AerialClass {
    use AerialClass::*;
    let roof = |x0: f32| (p.x - x0).abs() <= 7.0 && p.y.abs() <= 5.0;
    if [0.0, -20.0, 20.0].iter().any(|&x| roof(x)) {
        return Roof;
    }
    let driveway = (1.75..=5.25).contains(&p.x) && (5.0..=16.0).contains(&p.y);
    if driveway || (13.0..=14.5).contains(&p.y) || (16.0..=24.0).contains(&p.y) {
        return Paved;
    }
    if (p.y + 20.0).abs() <= 0.15 || ((p.x.abs() - 10.0).abs() <= 0.15 && p.y < -5.0) {
        return Fence;
    }
    Grass
}

/// A segmenter that labels the hand-made house exactly, from the frame's
/// estimated pose (or fails every frame, to test failure handling).
pub struct SceneSegmenter {
    /// Fail instead of labelling.
    pub fail: bool,
}

impl Segmenter for SceneSegmenter {
    fn segment(&mut self, frame: &CameraFrame) -> Result<LabelMap, PerceptionError> {
        if self.fail {
            return Err(PerceptionError::BadFrame("the test segmenter fails".into()));
        }
        let t = frame.t_world_cam_est();
        let h = t.translation.z;
        let k = frame.intrinsics;
        let (w, hh) = (k.width as usize, k.height as usize);
        Ok(LabelMap::from_fn(w, hh, |u, v| {
            let g = t.transform_point(k.back_project(u as f32 + 0.5, v as f32 + 0.5, h));
            class_at(Vec2::new(g.x, g.y))
        }))
    }

    fn name(&self) -> &str {
        "test-scene"
    }
}

/// A context for `target` with the default configuration, seeing the
/// hand-made house.
pub fn context(target: DeliveryTarget) -> MissionContext {
    context_with(target, MissionConfig::default())
}

/// [`context`] with another configuration.
pub fn context_with(target: DeliveryTarget, config: MissionConfig) -> MissionContext {
    with_segmenter(target, config, SceneSegmenter { fail: false })
}

fn with_segmenter(
    target: DeliveryTarget,
    config: MissionConfig,
    segmenter: SceneSegmenter,
) -> MissionContext {
    MissionContext::new(target, config, Box::new(segmenter))
        .expect("the test configuration is valid")
}

/// A context whose segmenter fails on every frame.
pub fn failing_context(target: DeliveryTarget) -> MissionContext {
    with_segmenter(
        target,
        MissionConfig::default(),
        SceneSegmenter { fail: true },
    )
}

/// Sensors that report a pose the test sets, over flat ground at z = 0.
pub struct FakeSensors {
    /// The estimated (and true) pose.
    pub pose: Pose,
    /// The velocity.
    pub velocity: Vec3,
    /// Whether the range finder answers.
    pub range_ok: bool,
    /// Whether there is a front stereo camera (blank images).
    pub front_camera: bool,
    /// What the range finder reads instead of the height over the ground
    /// (z = 0): the top of something under the drone.
    pub range_m: Option<f32>,
    frames: u64,
}

impl FakeSensors {
    /// Hovering over the house's centre at `height_m`, north up.
    pub fn at_height(height_m: f32) -> Self {
        Self::at(Vec3::new(0.0, 0.0, height_m))
    }

    /// Hovering at `p`, north up.
    pub fn at(p: Vec3) -> Self {
        Self {
            pose: Pose::new(p, std::f32::consts::FRAC_PI_2),
            velocity: Vec3::ZERO,
            range_ok: true,
            front_camera: false,
            range_m: None,
            frames: 0,
        }
    }

    /// One step's view at time `now`, `in_phase_s` after the phase began.
    pub fn tick_at(&mut self, now: f64, in_phase_s: f64) -> Tick<'_> {
        Tick {
            now,
            in_phase_s,
            odo: self.odometry(),
            sensors: self,
        }
    }

    /// One step's view at time `now`, the phase begun at 0.
    pub fn tick(&mut self, now: f64) -> Tick<'_> {
        self.tick_at(now, now)
    }
}

impl Sensors for FakeSensors {
    fn odometry(&self) -> Odometry {
        Odometry {
            stamp_s: 0.0,
            pose: self.pose,
            velocity: self.velocity,
        }
    }

    fn capture_down(&mut self) -> Result<CameraFrame, SensorError> {
        self.frames += 1;
        Ok(CameraFrame {
            id: self.frames,
            stamp_s: 0.0,
            intrinsics: Intrinsics::from_hfov(IMAGE_PX, IMAGE_PX, 90f32.to_radians()),
            t_body_cam: T_BODY_DOWNCAM,
            pose_est: self.pose,
            image: RgbImage::new(IMAGE_PX, IMAGE_PX),
        })
    }

    fn range_down(&mut self) -> Result<RangeReading, SensorError> {
        if !self.range_ok {
            return Err(SensorError::NoReading("downward range finder"));
        }
        Ok(RangeReading {
            stamp_s: 0.0,
            distance_m: self.range_m.unwrap_or(self.pose.position.z),
        })
    }

    fn capture_front_stereo(&mut self) -> Result<StereoFrame, SensorError> {
        if !self.front_camera {
            return Err(SensorError::Unavailable("front stereo camera"));
        }
        self.frames += 1;
        Ok(StereoFrame {
            id: self.frames,
            stamp_s: 0.0,
            intrinsics: Intrinsics::from_hfov(FRONT_PX.0, FRONT_PX.1, 90f32.to_radians()),
            baseline_m: 0.12,
            t_body_left: T_BODY_FRONTCAM,
            pose_est: self.pose,
            left: RgbImage::new(FRONT_PX.0, FRONT_PX.1),
            right: RgbImage::new(FRONT_PX.0, FRONT_PX.1),
        })
    }
}

/// The fake front camera's image size (px).
const FRONT_PX: (u32, u32) = (32, 24);

/// A door detector that never sees a door.
pub struct NoDoors;

impl doorstep_perception::door::DoorDetector for NoDoors {
    fn detect(
        &mut self,
        _: &StereoFrame,
    ) -> Result<Vec<doorstep_perception::door::DoorDetection>, PerceptionError> {
        Ok(Vec::new())
    }

    fn name(&self) -> &str {
        "none"
    }
}

/// A front-door mission over the hand-made house: perceived from 25 m over
/// its driveway at (3.5, 9), the spot there, and [`NoDoors`] as its
/// detector; the door stage not begun yet.
pub fn door_context() -> MissionContext {
    let mut ctx = context(DeliveryTarget::FrontDoor);
    let mut high = FakeSensors::at(Vec3::new(3.5, 9.0, 25.0));
    assert!(ctx.perceive(0.0, &mut high, false).is_some());
    ctx.spot_view = ctx.last.clone();
    ctx.spot = Some(super::context::Spot {
        ground: Vec3::new(3.5, 9.0, 0.0),
        verified: true,
    });
    ctx.door_senses = Some(super::door::DoorSenses {
        known_door: None,
        detector: Box::new(NoDoors),
        depth: None,
    });
    ctx
}
