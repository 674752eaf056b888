//! The simulated drone in its world: dynamics, clock, sensors and their errors,
//! collisions, and the package.
//!
//! [`SimDrone`] implements the autonomy's two windows on the world,
//! [`doorstep_core::Sensors`] and [`doorstep_core::Vehicle`], and keeps the truth
//! to itself. Error sources, each seeded from the episode seed:
//! * **GPS start noise**: the drone really starts `N(0, gps_sigma_m)` away (per
//!   horizontal axis) from where its estimate says it is.
//! * **Odometry drift**: the estimate drifts with a constant random velocity of
//!   `odometry_drift_mps` (a visual-inertial estimate's slow walk).
//! * **Wind during descent**: an unobserved push in a random direction that
//!   builds up linearly with the height descended, reaching `wind_drift_m`
//!   after [`WIND_REFERENCE_DESCENT_M`] of descent (the paper cites up to 2 m;
//!   the default is 1 m). The controller holds its *estimate*, so the truth
//!   moves by the accumulated push.
//! * **Range noise**: `N(0, range_sigma_m)` on every range reading, drawn from
//!   the step's own random stream (see [`SimDrone::range_down`]), and the
//!   reading reported in whole centimetres ([`RANGE_COUNTS_PER_M`]).

use crate::geometry::ObjectInfo;
use crate::render::Renderer;
use crate::vehicle::{Multirotor, VehicleConfig};
use crate::witness::{TruthSample, Witness};
use doorstep_core::rng::derive_seed;
use doorstep_core::{
    CameraFrame, Command, DepthImage, Intrinsics, LabelMap, Odometry, Pose, RangeReading,
    SensorError, Sensors, StereoFrame, Vec3, Vehicle, VehicleError,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

/// Height of descent over which the wind push reaches `wind_drift_m` (m).
pub const WIND_REFERENCE_DESCENT_M: f32 = 20.0;
/// Height of the body centre above the surface at which a landing drone is down (m).
pub const TOUCHDOWN_HEIGHT_M: f32 = 0.1;
/// Range finder maximum range (m).
pub const RANGE_MAX_M: f32 = 100.0;
/// How many recent frames' ground truth the simulator keeps for oracles.
const GROUND_TRUTH_FRAMES_KEPT: usize = 8;

/// Sensor and error model of one flight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FlightConfig {
    /// Vehicle limits.
    pub vehicle: VehicleConfig,
    /// Simulation / control step (s).
    pub dt_s: f32,
    /// GPS error of the start, standard deviation per horizontal axis (m).
    pub gps_sigma_m: f32,
    /// Odometry drift speed (m/s).
    pub odometry_drift_mps: f32,
    /// Wind drift accumulated over a 20 m descent (m).
    pub wind_drift_m: f32,
    /// Range finder noise, standard deviation (m).
    pub range_sigma_m: f32,
    /// Downward camera.
    pub down_camera: Intrinsics,
    /// Front stereo camera (each view).
    pub front_camera: Intrinsics,
    /// Front stereo baseline (m).
    pub stereo_baseline_m: f32,
}

impl Default for FlightConfig {
    fn default() -> Self {
        Self {
            vehicle: VehicleConfig::default(),
            dt_s: 0.05,
            gps_sigma_m: 0.5,
            odometry_drift_mps: 0.005,
            wind_drift_m: 1.0,
            range_sigma_m: 0.02,
            down_camera: Intrinsics::default_down(),
            front_camera: Intrinsics::from_hfov(320, 240, 90f32.to_radians()),
            stereo_baseline_m: 0.12,
        }
    }
}

impl FlightConfig {
    /// A flight with no noise at all (for tests with exact answers).
    pub fn noiseless() -> Self {
        Self {
            gps_sigma_m: 0.0,
            odometry_drift_mps: 0.0,
            wind_drift_m: 0.0,
            range_sigma_m: 0.0,
            ..Self::default()
        }
    }

    /// Checks every number is usable; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        self.vehicle.validate()?;
        if !(self.dt_s.is_finite() && self.dt_s > 0.0 && self.dt_s <= 0.5) {
            return Err(format!(
                "flight.dt_s = {}: must be in (0, 0.5] s",
                self.dt_s
            ));
        }
        for (name, v) in [
            ("gps_sigma_m", self.gps_sigma_m),
            ("odometry_drift_mps", self.odometry_drift_mps),
            ("wind_drift_m", self.wind_drift_m),
            ("range_sigma_m", self.range_sigma_m),
            ("stereo_baseline_m", self.stereo_baseline_m),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("flight.{name} = {v}: must be a finite number >= 0"));
            }
        }
        if self.wind_drift_m > MAX_WIND_DRIFT_M {
            return Err(format!(
                "flight.wind_drift_m = {}: at most {MAX_WIND_DRIFT_M} m of drift over a 20 m descent \
                 (the paper cites up to 2 m; stronger wind is weather no delivery flies in)",
                self.wind_drift_m
            ));
        }
        Ok(())
    }
}

/// The strongest wind a configuration may ask for, as drift over a 20 m
/// descent (m).
pub const MAX_WIND_DRIFT_M: f32 = 10.0;

/// Ground-truth label maps of recent captures, for oracle segmenters. The
/// autonomy never holds this; the binary hands it to an oracle it builds.
#[derive(Debug, Clone, Default)]
pub struct GroundTruthFrames {
    inner: Arc<Mutex<VecDeque<(u64, FrameTruth)>>>,
}

/// What the simulator knows of one capture.
#[derive(Debug, Clone)]
enum FrameTruth {
    /// A down image: its true labels.
    Down(LabelMap),
    /// A front stereo pair: the left view's truth.
    Stereo(Arc<StereoTruth>),
}

/// The truth of a front stereo pair's left view, for the oracles.
#[derive(Debug, Clone, PartialEq)]
pub struct StereoTruth {
    /// Object id per pixel, row-major ([`crate::render::NO_OBJECT`] for sky).
    pub object: Vec<u32>,
    /// Depth along the optical axis (m; `f32::INFINITY` for sky).
    pub depth: DepthImage,
    /// The left camera's true pose at capture.
    pub t_world_left: doorstep_core::Transform,
    /// The left camera's intrinsics.
    pub intrinsics: Intrinsics,
    /// The object table the ids index (the world at capture).
    pub objects: Vec<ObjectInfo>,
}

impl GroundTruthFrames {
    pub(crate) fn push_down(&self, id: u64, labels: LabelMap) {
        self.push(id, FrameTruth::Down(labels));
    }

    pub(crate) fn push_stereo(&self, id: u64, truth: Arc<StereoTruth>) {
        self.push(id, FrameTruth::Stereo(truth));
    }

    fn push(&self, id: u64, truth: FrameTruth) {
        if let Ok(mut q) = self.inner.lock() {
            q.push_back((id, truth));
            while q.len() > GROUND_TRUTH_FRAMES_KEPT {
                q.pop_front();
            }
        }
    }

    /// The true labels of down capture `id`, if still kept.
    pub fn labels(&self, id: u64) -> Option<LabelMap> {
        let q = self.inner.lock().ok()?;
        q.iter().find_map(|(i, t)| match t {
            FrameTruth::Down(l) if *i == id => Some(l.clone()),
            _ => None,
        })
    }

    /// The truth of stereo capture `id`'s left view, if still kept.
    pub fn stereo(&self, id: u64) -> Option<Arc<StereoTruth>> {
        let q = self.inner.lock().ok()?;
        q.iter().find_map(|(i, t)| match t {
            FrameTruth::Stereo(s) if *i == id => Some(Arc::clone(s)),
            _ => None,
        })
    }
}

/// A collision: what was touched, where and when.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Collision {
    /// Simulated time (s).
    pub time_s: f64,
    /// True position of the drone's centre (m).
    pub position: Vec3,
    /// What it touched (`None`: the bare ground, outside a landing).
    pub object: Option<ObjectInfo>,
}

impl Collision {
    /// What was touched, in words: `car (lots[1].cars[1])`, or `the ground
    /// (outside a landing)`.
    pub fn describe(&self) -> String {
        self.object
            .map(|o| o.describe())
            .unwrap_or_else(|| "the ground (outside a landing)".into())
    }
}

/// One sample of the true and estimated trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrajectorySample {
    /// Simulated time (s).
    pub time_s: f64,
    /// True position.
    pub p_true: Vec3,
    /// Estimated position.
    pub p_est: Vec3,
    /// True yaw (rad).
    pub yaw: f32,
}

/// The simulated drone: the truth, the errors and the sensors.
pub struct SimDrone {
    config: FlightConfig,
    vehicle: Multirotor,
    time_s: f64,
    estimate_error: Vec3,
    drift_velocity: Vec3,
    wind_dir: Vec3,
    descended_m: f32,
    /// Steps taken since the start; the range noise of a step is drawn from
    /// stream `steps` of the range seed.
    steps: u64,
    range_seed: u64,
    witness: Witness,
}

impl SimDrone {
    /// A drone whose *estimate* says it hovers at `start_est` (the GPS fix); its
    /// true position is off by the seeded GPS error.
    pub fn new(renderer: Arc<Renderer>, config: FlightConfig, start_est: Pose, seed: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, "flight-errors"));
        let gps = Vec3::new(
            gaussian(&mut rng) * config.gps_sigma_m,
            gaussian(&mut rng) * config.gps_sigma_m,
            0.0,
        );
        let drift_angle = rng.random_range(0.0..std::f32::consts::TAU);
        let wind_angle = rng.random_range(0.0..std::f32::consts::TAU);
        let true_pose = Pose::new(start_est.position - gps, start_est.yaw);
        let mut drone = Self {
            config,
            vehicle: Multirotor::new(config.vehicle, true_pose),
            time_s: 0.0,
            estimate_error: gps,
            drift_velocity: Vec3::new(drift_angle.cos(), drift_angle.sin(), 0.0)
                * config.odometry_drift_mps,
            wind_dir: Vec3::new(wind_angle.cos(), wind_angle.sin(), 0.0),
            descended_m: 0.0,
            steps: 0,
            range_seed: derive_seed(seed, "range-noise"),
            witness: Witness::new(renderer, config),
        };
        drone.observe();
        drone
    }

    /// Simulated time (s).
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// The true pose (for scoring and pictures only).
    pub fn true_pose(&self) -> Pose {
        self.vehicle.state().pose
    }

    /// The true velocity, world frame (for scoring and the simulation-only
    /// truth channel).
    pub fn true_velocity(&self) -> Vec3 {
        self.vehicle.state().velocity
    }

    /// Whether the drone has touched down.
    pub fn landed(&self) -> bool {
        self.vehicle.state().landed
    }

    /// The first collision, if any.
    pub fn collision(&self) -> Option<Collision> {
        self.witness.collision()
    }

    /// Where and when the package was released.
    pub fn release(&self) -> Option<(f64, Vec3)> {
        self.witness.release_point()
    }

    /// Smallest distance between the drone's sphere and any solid so far (m).
    pub fn min_clearance_m(&self) -> f32 {
        self.witness.min_clearance_m()
    }

    /// True distance flown (m).
    pub fn path_length_m(&self) -> f32 {
        self.witness.path_length_m()
    }

    /// The trajectory so far, one sample per step.
    pub fn trajectory(&self) -> &[TrajectorySample] {
        self.witness.trajectory()
    }

    /// Changes the world under the drone (an obstacle put down after the
    /// aerial photo was taken): every sensor, collision and clearance from
    /// now on sees `renderer`'s world.
    pub fn set_renderer(&mut self, renderer: Arc<Renderer>) {
        self.witness.set_renderer(renderer);
    }

    /// The ground truth of recent captures (hand it to an oracle, never to the autonomy).
    pub fn ground_truth(&self) -> GroundTruthFrames {
        self.witness.ground_truth()
    }

    /// The renderer of this world.
    pub fn renderer(&self) -> &Arc<Renderer> {
        self.witness.renderer()
    }

    /// The configuration in force.
    pub fn config(&self) -> &FlightConfig {
        &self.config
    }

    /// Advances the world by one step (`config.dt_s`).
    pub fn step(&mut self) {
        if self.witness.collision().is_some() {
            return;
        }
        let dt = self.config.dt_s;
        let before = self.vehicle.state().pose.position;
        // The landing gear touches down with the body centre TOUCHDOWN_HEIGHT_M up.
        let gear_clearance = self.true_height_agl() - TOUCHDOWN_HEIGHT_M;
        self.vehicle
            .step(dt, self.estimate_error, gear_clearance, Vec3::ZERO);
        let after = self.vehicle.state().pose.position;
        self.time_s += dt as f64;
        self.steps += 1;

        // Errors evolve: odometry drift and the wind push during descent.
        self.estimate_error += self.drift_velocity * dt;
        let down = (before.z - after.z).max(0.0);
        if self.config.wind_drift_m > 0.0 {
            let cap = self.config.wind_drift_m;
            let new_descended = self.descended_m + down;
            let push_before = (self.descended_m / WIND_REFERENCE_DESCENT_M * cap).min(cap);
            let push_after = (new_descended / WIND_REFERENCE_DESCENT_M * cap).min(cap);
            self.estimate_error += self.wind_dir * (push_after - push_before);
            self.descended_m = new_descended;
        }
        self.observe();
    }

    /// Hands the witness this step's truth.
    fn observe(&mut self) {
        let s = self.vehicle.state();
        let sample = TruthSample {
            time_s: self.time_s,
            pose: s.pose,
            p_est: s.pose.position + self.estimate_error,
            landing: matches!(self.vehicle.command(), Command::Land),
            landed: s.landed,
        };
        self.witness.observe(&sample);
    }

    /// True height of the body centre above the first surface below (m).
    fn true_height_agl(&self) -> f32 {
        let p = self.vehicle.state().pose.position;
        self.witness
            .renderer()
            .cast_ray(p, -Vec3::Z, RANGE_MAX_M)
            .map(|h| h.distance)
            .unwrap_or(p.z)
    }

    fn estimated_pose(&self) -> Pose {
        let s = self.vehicle.state();
        Pose::new(s.pose.position + self.estimate_error, s.pose.yaw)
    }
}

impl Sensors for SimDrone {
    fn odometry(&self) -> Odometry {
        Odometry {
            stamp_s: self.time_s,
            pose: self.estimated_pose(),
            velocity: self.vehicle.state().velocity,
        }
    }

    fn capture_down(&mut self) -> Result<CameraFrame, SensorError> {
        let (time_s, pose, pose_est) = (self.time_s, self.true_pose(), self.estimated_pose());
        Ok(self.witness.capture_down(time_s, pose, pose_est))
    }

    fn range_down(&mut self) -> Result<RangeReading, SensorError> {
        let p = self.vehicle.state().pose.position;
        let hit = self
            .witness
            .renderer()
            .cast_ray(p, -Vec3::Z, RANGE_MAX_M)
            .ok_or(SensorError::NoReading("downward range finder"))?;
        // The noise is a function of (seed, step), not of how many readings came
        // before: a mission that reads the range once per step and one that reads
        // it three times (or a MAVLink endpoint publishing it every step) see the
        // same value at the same step.
        let mut rng = ChaCha8Rng::seed_from_u64(self.range_seed);
        rng.set_stream(self.steps);
        let noise = gaussian(&mut rng) * self.config.range_sigma_m;
        Ok(RangeReading {
            stamp_s: self.time_s,
            distance_m: to_range_resolution((hit.distance + noise).max(0.0)),
        })
    }

    fn capture_front_stereo(&mut self) -> Result<StereoFrame, SensorError> {
        let (time_s, pose, pose_est) = (self.time_s, self.true_pose(), self.estimated_pose());
        self.witness.capture_front_stereo(time_s, pose, pose_est)
    }
}

impl Vehicle for SimDrone {
    fn send(&mut self, cmd: &Command) -> Result<(), VehicleError> {
        if self.witness.collision().is_some() {
            return Err(VehicleError::Rejected("the vehicle has crashed".into()));
        }
        if let Command::Release = cmd {
            let (time_s, pose) = (self.time_s, self.true_pose());
            self.witness.release(time_s, pose)?;
        }
        self.vehicle.set_command(*cmd);
        Ok(())
    }
}

/// The range finder's resolution: it reports whole centimetres, as common
/// laser range finders (LightWare, TFmini) do and as MAVLink's DISTANCE_SENSOR
/// carries them, so a reading is the same in process and over the link.
pub const RANGE_COUNTS_PER_M: f32 = 100.0;

/// `distance_m` rounded to the range finder's resolution. Divides by the
/// count (not multiplies by 0.01, which f32 cannot hold exactly) so that the
/// value equals a DISTANCE_SENSOR reading decoded as `cm / 100`.
fn to_range_resolution(distance_m: f32) -> f32 {
    (distance_m * RANGE_COUNTS_PER_M).round() / RANGE_COUNTS_PER_M
}

/// A standard normal sample (Box-Muller; deterministic given the RNG).
pub fn gaussian(rng: &mut ChaCha8Rng) -> f32 {
    let u1: f32 = rng.random_range(f32::EPSILON..1.0);
    let u2: f32 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (std::f32::consts::TAU * u2).cos()
}
