//! What the simulator sees of a drone whose motion is given to it: the
//! cameras rendered at the true pose, the clearance and the first collision,
//! the trajectory, and where the package fell.
//!
//! [`Witness`] is the renderer's half of [`crate::flight::SimDrone`]: the
//! drone's dynamics and error model produce a true pose each step, and the
//! witness turns it into pictures and a score. It is its own type so that a
//! drone flown somewhere else (the autopilot-side endpoint of
//! `doorstep-mavlink`, which reports the simulator's true pose on a
//! simulation-only channel) is watched by exactly the same code: the cameras
//! of the companion process render the same world, and the same rules decide
//! what a collision is.

use crate::flight::{
    Collision, FlightConfig, GroundTruthFrames, RANGE_MAX_M, StereoTruth, TOUCHDOWN_HEIGHT_M,
    TrajectorySample,
};
use crate::geometry::ObjectInfo;
use crate::render::{CameraView, Renderer};
use doorstep_core::{
    CameraFrame, Pose, SensorError, StereoFrame, T_BODY_DOWNCAM, T_BODY_FRONTCAM, Vec3,
    VehicleError,
};
use std::sync::Arc;

/// Search radius for clearance queries (m): farther obstacles do not matter.
const CLEARANCE_QUERY_M: f32 = 10.0;

/// One step of a drone's truth, as the witness needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TruthSample {
    /// Simulated time (s).
    pub time_s: f64,
    /// True pose.
    pub pose: Pose,
    /// The vehicle's estimate of its position at the same time.
    pub p_est: Vec3,
    /// A landing is in progress (touching the ground is then no collision).
    pub landing: bool,
    /// The vehicle has touched down.
    pub landed: bool,
}

/// The simulator's eyes on one drone: sensors that need the world, and the
/// record a score is made from.
pub struct Witness {
    config: FlightConfig,
    renderer: Arc<Renderer>,
    next_frame_id: u64,
    ground_truth: GroundTruthFrames,
    collision: Option<Collision>,
    release: Option<(f64, Vec3)>,
    min_clearance_m: f32,
    path_length_m: f32,
    trajectory: Vec<TrajectorySample>,
    last_position: Option<Vec3>,
}

impl Witness {
    /// A witness of `renderer`'s world, with `config`'s cameras and radius;
    /// it has seen nothing yet.
    pub fn new(renderer: Arc<Renderer>, config: FlightConfig) -> Self {
        Self {
            config,
            renderer,
            next_frame_id: 0,
            ground_truth: GroundTruthFrames::default(),
            collision: None,
            release: None,
            min_clearance_m: f32::INFINITY,
            path_length_m: 0.0,
            trajectory: Vec::new(),
            last_position: None,
        }
    }

    /// Records one step of the truth: the trajectory, the distance flown, the
    /// clearance and, the first time the sphere touches something, the
    /// collision.
    pub fn observe(&mut self, s: &TruthSample) {
        let p = s.pose.position;
        if let Some(before) = self.last_position {
            self.path_length_m += (p - before).length();
        }
        self.last_position = Some(p);
        self.trajectory.push(TrajectorySample {
            time_s: s.time_s,
            p_true: p,
            p_est: s.p_est,
            yaw: s.pose.yaw,
        });
        self.check_clearance(s);
    }

    fn check_clearance(&mut self, s: &TruthSample) {
        let p = s.pose.position;
        let r = self.config.vehicle.radius_m;
        let d = self.renderer.distance_to_nearest(p, CLEARANCE_QUERY_M);
        self.min_clearance_m = self.min_clearance_m.min(d - r);
        if self.collision.is_some() {
            return;
        }
        if d < r {
            let object = self.nearest_object(p);
            self.collision = Some(Collision {
                time_s: s.time_s,
                position: p,
                object,
            });
            return;
        }
        // The ground is only touched on purpose, under a landing command.
        if p.z < TOUCHDOWN_HEIGHT_M * 0.5 && !s.landing && !s.landed {
            self.collision = Some(Collision {
                time_s: s.time_s,
                position: p,
                object: None,
            });
        }
    }

    /// The object of the solid surface nearest `p`: the one touched, from
    /// whichever side (a car's corner meets the sphere diagonally, where no
    /// axis-aligned probe ray would find it).
    fn nearest_object(&self, p: Vec3) -> Option<ObjectInfo> {
        let (id, _) = self.renderer.nearest_object(p, CLEARANCE_QUERY_M)?;
        self.renderer.geometry().objects.get(id as usize).copied()
    }

    fn new_frame_id(&mut self) -> u64 {
        let id = self.next_frame_id;
        self.next_frame_id += 1;
        id
    }

    /// Takes a picture with the downward camera at the true pose `pose`;
    /// the frame carries the estimate `pose_est`, as a real drone's would.
    pub fn capture_down(&mut self, time_s: f64, pose: Pose, pose_est: Pose) -> CameraFrame {
        let view = CameraView {
            intrinsics: self.config.down_camera,
            t_world_cam: pose.to_transform().compose(&T_BODY_DOWNCAM),
        };
        let out = self.renderer.render(&view);
        let id = self.new_frame_id();
        self.ground_truth.push_down(id, out.labels);
        CameraFrame {
            id,
            stamp_s: time_s,
            intrinsics: self.config.down_camera,
            t_body_cam: T_BODY_DOWNCAM,
            pose_est,
            image: out.rgb,
        }
    }

    /// Takes a rectified pair with the front stereo camera at the true pose
    /// `pose`; the frame carries the estimate `pose_est`.
    pub fn capture_front_stereo(
        &mut self,
        time_s: f64,
        pose: Pose,
        pose_est: Pose,
    ) -> Result<StereoFrame, SensorError> {
        let intr = self.config.front_camera;
        let t_left = pose.to_transform().compose(&T_BODY_FRONTCAM);
        let b = self.config.stereo_baseline_m;
        let t_right = doorstep_core::Transform {
            rotation: t_left.rotation,
            translation: t_left.transform_point(Vec3::new(b, 0.0, 0.0)),
        };
        let outs = self.renderer.render_many(&[
            CameraView {
                intrinsics: intr,
                t_world_cam: t_left,
            },
            CameraView {
                intrinsics: intr,
                t_world_cam: t_right,
            },
        ]);
        let mut it = outs.into_iter();
        let (Some(left), Some(right)) = (it.next(), it.next()) else {
            return Err(SensorError::Failed {
                sensor: "front stereo camera",
                reason: "renderer returned fewer views than asked".into(),
            });
        };
        let id = self.new_frame_id();
        let truth = StereoTruth {
            object: left.object,
            depth: left.depth,
            t_world_left: t_left,
            intrinsics: intr,
            objects: self.renderer.geometry().objects.clone(),
        };
        self.ground_truth.push_stereo(id, Arc::new(truth));
        Ok(StereoFrame {
            id,
            stamp_s: time_s,
            intrinsics: intr,
            baseline_m: b,
            t_body_left: T_BODY_FRONTCAM,
            pose_est,
            left: left.rgb,
            right: right.rgb,
        })
    }

    /// Releases the package from the true position of `pose`: it falls
    /// straight down onto whatever is below.
    pub fn release(&mut self, time_s: f64, pose: Pose) -> Result<(), VehicleError> {
        if self.release.is_some() {
            return Err(VehicleError::Rejected(
                "the package was already released".into(),
            ));
        }
        let p = pose.position;
        let ground = self
            .renderer
            .cast_ray(p, -Vec3::Z, RANGE_MAX_M)
            .map(|h| h.point)
            .unwrap_or(Vec3::new(p.x, p.y, 0.0));
        self.release = Some((time_s, ground));
        Ok(())
    }

    /// The first collision, if any.
    pub fn collision(&self) -> Option<Collision> {
        self.collision
    }

    /// Where and when the package was released.
    pub fn release_point(&self) -> Option<(f64, Vec3)> {
        self.release
    }

    /// Smallest distance between the drone's sphere and any solid so far (m).
    pub fn min_clearance_m(&self) -> f32 {
        self.min_clearance_m
    }

    /// True distance flown (m).
    pub fn path_length_m(&self) -> f32 {
        self.path_length_m
    }

    /// The trajectory so far, one sample per observed step.
    pub fn trajectory(&self) -> &[TrajectorySample] {
        &self.trajectory
    }

    /// The ground truth of recent captures (hand it to an oracle, never to
    /// the autonomy).
    pub fn ground_truth(&self) -> GroundTruthFrames {
        self.ground_truth.clone()
    }

    /// The renderer of this world.
    pub fn renderer(&self) -> &Arc<Renderer> {
        &self.renderer
    }

    /// Changes the world: every capture, collision and clearance from now on
    /// sees `renderer`'s world.
    pub fn set_renderer(&mut self, renderer: Arc<Renderer>) {
        self.renderer = renderer;
    }
}
