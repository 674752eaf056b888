//! One delivery episode: the autonomy flies the simulated drone, the simulator
//! scores it. This is the only place the two meet (besides the benchmark).

mod choices;

pub use crate::flown::FlownDrone;
use crate::mcap_log::Recording;
use crate::mcap_log::recorder::{
    RecordingDetector, RecordingSegmenter, RecordingSensors, SharedRecording,
};
use crate::oracles::{DoorOracleAdapter, OracleAdapter, OracleDepth, TrueDoor};
use crate::vehicle_link::{MavlinkDrone, VehicleChoice};
use anyhow::{Context, Result, bail};
pub use choices::{
    DepthKind, DoorDetectorKind, Method, SegmenterKind, door_detector_dir, load_door_detector,
    load_mission_config, load_unet,
};
use doorstep_autonomy::mission::DoorExploration;
use doorstep_autonomy::mission::door::{DoorSenses, FrontDepth, KnownDoor};
use doorstep_autonomy::{Mission, MissionConfig, MissionOutcome, MissionTrace, Phase};
use doorstep_core::{Command, DeliveryTarget, Pose, T_BODY_DOWNCAM, Vec2, Vec3, VehicleError};
use doorstep_perception::Segmenter;
use doorstep_perception::door::DoorDetector;
use doorstep_sim::flight::{FlightConfig, SimDrone, TrajectorySample};
use doorstep_sim::oracle::doors::{DoorOracle, DoorOracleConfig};
use doorstep_sim::oracle::{ConfusionModel, OracleSegmenter};
use doorstep_sim::render::{CameraView, Renderer};
use doorstep_sim::scoring::{
    EPISODE_CAP_S, EpisodeRecord, EpisodeScore, LotRelation, best_room_in_region, required_region,
    score,
};
use doorstep_sim::world::{Bush, ObstacleKind, Region, Scene};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Everything that defines one episode: (scene, seed, config).
#[derive(Debug, Clone)]
pub struct EpisodeSpec {
    /// The world.
    pub scene: Arc<Scene>,
    /// A name for the scene in reports (`seed-7`, a file stem).
    pub scene_label: String,
    /// Seed of every random stream in the episode.
    pub seed: u64,
    /// What the recipient asked for.
    pub target: DeliveryTarget,
    /// GPS start relative to the recipient's house centre, world xy (m).
    pub start_offset_m: Vec2,
    /// Start height (m).
    pub start_height_m: f32,
    /// Start yaw (rad).
    pub start_yaw_rad: f32,
    /// Sensors and vehicle.
    pub flight: FlightConfig,
    /// The mission's parameters.
    pub mission: MissionConfig,
    /// How the front door is found.
    pub method: Method,
    /// The segmenter.
    pub segmenter: SegmenterKind,
    /// With [`SegmenterKind::Unet`]: a model directory to fly instead of the
    /// weights compiled into the binary (e.g. one `doorstep train segmenter`
    /// just wrote). `None`: the shipped weights.
    pub segmenter_model: Option<std::path::PathBuf>,
    /// The front-door stage's door detector; `None`: none, and a front-door
    /// mission fails after the descent, saying so.
    pub door_detector: Option<DoorDetectorKind>,
    /// The front-door stage's depth.
    pub depth: DepthKind,
    /// Put a shrub (1.2 m) on the way to the front door once the drone is down
    /// at the hover height, after every aerial image: something only the
    /// front stereo camera can see.
    pub obstacle_after_photo: bool,
}

/// A world point as JSON `{x, y, z}`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Point3 {
    /// East (m).
    pub x: f32,
    /// North (m).
    pub y: f32,
    /// Up (m).
    pub z: f32,
}

impl From<Vec3> for Point3 {
    fn from(v: Vec3) -> Self {
        Self {
            x: v.x,
            y: v.y,
            z: v.z,
        }
    }
}

/// The result of one episode: the schema of `deliver --json` and of every line
/// of the benchmark's JSON lines.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// Delivered where asked, safely.
    pub success: bool,
    /// The target.
    pub target: DeliveryTarget,
    /// The method (`doorstep`, `frontier`, `oracle`).
    pub method: String,
    /// The segmenter's name (`oracle`, `oracle-noisy`, `unet`).
    pub segmenter: String,
    /// Whether any oracle (ground truth) was used by the autonomy.
    pub oracle_used: bool,
    /// The front-door stage's door detector and depth (`oracle+stereo`),
    /// when it had them.
    #[serde(default)]
    pub door_perception: Option<String>,
    /// Scene name.
    pub scene: String,
    /// Episode seed.
    pub seed: u64,
    /// Simulated seconds from start to release; the cap (180 s) if none.
    pub time_s: f64,
    /// Where the package came to rest (world, m).
    pub release_point: Option<Point3>,
    /// Whose lot: `recipient`, `neighbor` or `public`.
    pub lot: Option<LotRelation>,
    /// The ground-truth region of the release point.
    pub region: Option<Region>,
    /// Smallest distance between the drone's 0.4 m sphere and anything, on the way (m).
    pub min_clearance_m: f32,
    /// Horizontal clearance of the release point from obstacles and the house (m).
    pub release_clearance_m: Option<f32>,
    /// What that clearance was measured to: `roof`, `porch`, `tree`, `bush`,
    /// `car` or `fence` (ground truth).
    #[serde(default)]
    pub release_nearest: Option<ObstacleKind>,
    /// Distance to the true front-door drop point (front-door target only, m).
    pub drop_error_m: Option<f32>,
    /// How far the door stage's last estimate of the drop point lies from
    /// the true one (m, horizontal), taken where the drone would put it: the
    /// estimate moved by the odometry's error at the end of the flight (the
    /// drone flies to it in its estimated frame). `None` when the stage had
    /// no estimate of the door.
    #[serde(default)]
    pub drop_estimate_error_m: Option<f32>,
    /// Whether the drone touched anything.
    pub collision: bool,
    /// Why it failed.
    pub failure: Option<String>,
    /// True path length (m).
    pub path_length_m: f32,
    /// The true start (m).
    pub start: Point3,
    /// Seconds per mission phase.
    pub phase_times_s: Vec<(Phase, f64)>,
    /// The mission's own verdict.
    pub mission_outcome: Option<MissionOutcome>,
    /// Whose roof the mission picked on arrival (ground truth: the lot the
    /// majority of the chosen roof's pixels really show).
    pub roof_lot: Option<LotRelation>,
    /// Ground truth, for reports: the most clearance from obstacles and the
    /// house that any point of the requested region offers (m; see
    /// `doorstep_sim::scoring::best_room_in_region`). Under the mission's
    /// clearance (2.5 m) the region has no valid spot and holding is right.
    #[serde(default)]
    pub target_room_m: Option<f32>,
    /// Where the obstacle put down after the aerial photo stood, if one was
    /// (`EpisodeSpec::obstacle_after_photo`).
    #[serde(default)]
    pub obstacle_after_photo: Option<Point3>,
}

/// An episode with everything needed for pictures.
pub struct Episode {
    /// The scored result.
    pub result: EpisodeResult,
    /// The verdict details.
    pub score: EpisodeScore,
    /// True and estimated trajectory.
    pub trajectory: Vec<TrajectorySample>,
    /// The mission's trace.
    pub trace: MissionTrace,
    /// The renderer (reuse it for pictures).
    pub renderer: Arc<Renderer>,
    /// The front-door stage's maps and door track, when it began.
    pub door_stage: Option<doorstep_autonomy::mission::door::DoorStage>,
    /// The camera frames, segmentations and door boxes, when the episode
    /// was flown with [`Recorder::On`] (for its log, [`crate::mcap_log`]).
    pub recording: Option<Recording>,
}

/// Whether an episode keeps what its MCAP log needs besides the trace
/// ([`crate::mcap_log::recorder`]): off, nothing is wrapped and nothing
/// kept; on, the flight is the same and its frames are kept too.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Recorder {
    /// Keep nothing more (`bench` without `--log`, `deliver --no-mcap`).
    #[default]
    Off,
    /// Keep every camera frame, segmentation and door box.
    On,
}

/// The shrub [`EpisodeSpec::obstacle_after_photo`] puts down (radius,
/// height, m): 1.2 m tall, above the bottom of the drone's 0.4 m sphere at
/// the approach's 1.5 m, so the approach must go round it. Taller, it hides
/// the door from a hover point straight in front of it (the spot nearest
/// the door prior usually is): 2.6 m tall, every heading of the search saw
/// under 70 % of the door, and the door was found only at the end of the
/// route round the house. Over a 1.2 m shrub the door shows 80 % of its
/// height from 2 m.
const LATE_SHRUB: (f32, f32) = (0.5, 1.2);

/// [`EpisodeResult::drop_estimate_error_m`]: the stage's fused door
/// estimate's drop point, `offset_m` out along its normal, moved from the
/// estimated frame to the true one by the odometry's error at the last
/// trajectory sample, against the scene's true drop point (scoring only: the
/// autonomy never sees it).
fn drop_estimate_error(
    scene: &Scene,
    stage: &doorstep_autonomy::mission::door::DoorStage,
    offset_m: f32,
    trajectory: &[TrajectorySample],
) -> Option<f32> {
    let estimate = stage.track.estimate()?;
    let drop_est = estimate.drop_point(offset_m, stage.ground_z).ok()?;
    let last = trajectory.last()?;
    let drop_true_frame = drop_est - last.p_est + last.p_true;
    let truth = scene.drop_point(scene.recipient())?;
    let error = (drop_true_frame.truncate() - truth.truncate()).length();
    error.is_finite().then_some(error)
}

/// `scene` with a shrub halfway between the drone (true position,
/// world x, y) and a point 2 m in front of the recipient's front door, where
/// a straight flight to the door meets it; `None` when the drone is within
/// 3 m of that point (no room to put it between them).
fn with_obstacle_on_the_way(scene: &Scene, drone: Vec2) -> Option<(Scene, Bush)> {
    let recipient = scene.recipient();
    let door = scene.front_door(recipient)?;
    let before_door = (door.center + door.outward_normal * 2.0).truncate();
    if (before_door - drone).length() < 3.0 {
        return None;
    }
    let shrub = Bush {
        position: drone.lerp(before_door, 0.5),
        radius_m: LATE_SHRUB.0,
        height_m: LATE_SHRUB.1,
    };
    let mut world = scene.clone();
    world.lots.get_mut(recipient as usize)?.bushes.push(shrub);
    Some((world, shrub))
}

/// The farthest a GPS start may lie from the recipient's house centre (m).
/// The mission begins over the house (the paper's Sec. II): from 30 m the down
/// camera sees some 30 m either side, so a start a few hundred metres off is
/// another street, and one 10^9 m off is a typing error.
pub const MAX_START_OFFSET_M: f32 = 300.0;

/// Checks the start offset and yaw: finite, and the offset within
/// [`MAX_START_OFFSET_M`] of the house.
pub fn validate_start(offset_m: Vec2, yaw_rad: f32) -> Result<()> {
    if !(offset_m.x.is_finite() && offset_m.y.is_finite()) {
        bail!(
            "start offset ({}, {}) m is not a pair of finite numbers: give X,Y in metres from the house centre",
            offset_m.x,
            offset_m.y
        );
    }
    let d = offset_m.length();
    if d > MAX_START_OFFSET_M {
        bail!(
            "start offset ({}, {}) m is {d:.0} m from the recipient's house: use at most {MAX_START_OFFSET_M:.0} m \
             (the drone starts over the house; the paper's GPS starts lie within a few metres of it)",
            offset_m.x,
            offset_m.y
        );
    }
    if !yaw_rad.is_finite() {
        bail!("start yaw {yaw_rad} is not a finite angle: give degrees, e.g. --yaw 90");
    }
    Ok(())
}

/// The episode's world and start: the renderer of `scene` and the GPS fix
/// the drone believes it starts at (over the recipient's house, offset by
/// `start_offset_m`), after checking the flight configuration and the start.
pub fn episode_start(
    scene: &Scene,
    flight: &FlightConfig,
    start_offset_m: Vec2,
    start_height_m: f32,
    start_yaw_rad: f32,
) -> Result<(Arc<Renderer>, Pose)> {
    flight
        .validate()
        .map_err(anyhow::Error::msg)
        .context("flight configuration")?;
    if !(start_height_m.is_finite() && (5.0..=60.0).contains(&start_height_m)) {
        bail!(
            "start height {} m is out of range: use 5..60 m (the paper flies 20-30 m)",
            start_height_m
        );
    }
    validate_start(start_offset_m, start_yaw_rad)?;
    let recipient = scene.recipient();
    let center = scene
        .house_center(recipient)
        .context("the recipient's lot has no house: check the scene's `recipient` field")?;
    let renderer = Arc::new(Renderer::new(&scene.build_geometry()));
    let start_est = Pose::new(
        Vec3::new(
            center.x + start_offset_m.x,
            center.y + start_offset_m.y,
            start_height_m,
        ),
        start_yaw_rad,
    );
    Ok((renderer, start_est))
}

/// The simulated drone of an episode, as `run_episode` builds it (for the
/// autopilot-side endpoint, `doorstep sim-vehicle`).
pub fn episode_drone(
    scene: &Scene,
    flight: &FlightConfig,
    seed: u64,
    start_offset_m: Vec2,
    start_height_m: f32,
    start_yaw_rad: f32,
) -> Result<SimDrone> {
    let (renderer, start_est) =
        episode_start(scene, flight, start_offset_m, start_height_m, start_yaw_rad)?;
    Ok(SimDrone::new(renderer, *flight, start_est, seed))
}

/// Runs one episode to its end (release, failure, collision or the cap) on
/// the simulator in this process.
pub fn run_episode(spec: &EpisodeSpec) -> Result<Episode> {
    run_episode_via(spec, &VehicleChoice::Sim, Recorder::Off)
}

/// Runs one episode on the simulator in this process, keeping its frames
/// for a log when `recorder` is [`Recorder::On`]; the flight is the same
/// either way.
pub fn run_episode_with(spec: &EpisodeSpec, recorder: Recorder) -> Result<Episode> {
    run_episode_via(spec, &VehicleChoice::Sim, recorder)
}

/// Runs one episode on `vehicle`: the simulator in this process, or a
/// `doorstep sim-vehicle` over MAVLink flying the same scene.
pub fn run_episode_on(spec: &EpisodeSpec, vehicle: &VehicleChoice) -> Result<Episode> {
    run_episode_via(spec, vehicle, Recorder::Off)
}

/// Runs one episode on `vehicle`, keeping its frames for a log when
/// `recorder` is [`Recorder::On`].
pub fn run_episode_via(
    spec: &EpisodeSpec,
    vehicle: &VehicleChoice,
    recorder: Recorder,
) -> Result<Episode> {
    if !spec.method.flies(spec.target) {
        bail!(
            "the {} method finds a front door; it does not fly --target {} (use --method doorstep)",
            spec.method.cli_name(),
            spec.target
        );
    }
    let (renderer, start_est) = episode_start(
        &spec.scene,
        &spec.flight,
        spec.start_offset_m,
        spec.start_height_m,
        spec.start_yaw_rad,
    )?;
    match vehicle {
        VehicleChoice::Sim => {
            let drone = SimDrone::new(renderer.clone(), spec.flight, start_est, spec.seed);
            fly(spec, drone, renderer, recorder)
        }
        VehicleChoice::Mavlink { address, pacing } => {
            if spec.obstacle_after_photo {
                bail!(
                    "--obstacle-after-photo changes the world in the middle of the flight, which                      the simulator behind the MAVLink link does not see: fly it with --vehicle sim"
                );
            }
            let drone = MavlinkDrone::connect(address, *pacing, renderer.clone(), spec.flight)?;
            fly(spec, drone, renderer, recorder)
        }
    }
}

/// The episode loop and its score, on any drone.
fn fly<D: FlownDrone>(
    spec: &EpisodeSpec,
    mut drone: D,
    renderer: Arc<Renderer>,
    recorder: Recorder,
) -> Result<Episode> {
    let scene = &spec.scene;
    let recipient = scene.recipient();
    let true_start = drone.true_pose().position;

    if spec.segmenter_model.is_some() && spec.segmenter != SegmenterKind::Unet {
        bail!(
            "a segmenter model directory was given with --segmenter {}: it only applies to the U-Net",
            spec.segmenter.cli_name()
        );
    }
    let segmenter: Box<dyn Segmenter + Send> = match spec.segmenter {
        SegmenterKind::Unet => Box::new(load_unet(spec.segmenter_model.as_deref())?),
        SegmenterKind::Oracle => Box::new(OracleAdapter(OracleSegmenter::new(
            drone.ground_truth(),
            ConfusionModel::default(),
            spec.seed,
        ))),
        SegmenterKind::OracleNoisy => Box::new(OracleAdapter(OracleSegmenter::new(
            drone.ground_truth(),
            ConfusionModel::paper_like(),
            spec.seed,
        ))),
    };
    let recording: Option<SharedRecording> = match recorder {
        Recorder::Off => None,
        Recorder::On => Some(SharedRecording::default()),
    };
    let segmenter: Box<dyn Segmenter + Send> = match &recording {
        Some(r) => Box::new(RecordingSegmenter::new(segmenter, r.clone())),
        None => segmenter,
    };
    let mut mission_config = spec.mission.clone();
    if spec.method == Method::Frontier {
        mission_config.door.explore = DoorExploration::Frontier;
        mission_config.door.random_spot_seed =
            doorstep_core::rng::derive_seed(spec.seed, "frontier-spot");
    }
    let mut mission =
        Mission::new(spec.target, mission_config, segmenter).context("mission configuration")?;
    let true_pose = Arc::new(std::sync::Mutex::new(drone.true_pose()));
    let known_door: Option<Box<dyn KnownDoor + Send>> = match spec.method {
        Method::Oracle => {
            let door = scene.front_door(recipient).context(
                "the oracle method needs the recipient's front door, and this scene has none",
            )?;
            Some(Box::new(TrueDoor {
                center: door.center,
                normal: door.outward_normal,
                true_pose: true_pose.clone(),
            }))
        }
        Method::Doorstep | Method::Frontier => None,
    };
    // Only the front door has a door stage. The oracle method finds the
    // door by knowing it; its stage still needs a detector to exist, and
    // the simulator's is the one at hand.
    let door_detector = match (spec.method, spec.door_detector) {
        _ if spec.target != DeliveryTarget::FrontDoor => None,
        (Method::Oracle, None) => Some(DoorDetectorKind::Oracle),
        (_, d) => d,
    };
    let detector: Option<Box<dyn DoorDetector + Send>> = match door_detector {
        Some(DoorDetectorKind::Oracle) => Some(Box::new(DoorOracleAdapter(DoorOracle::new(
            drone.ground_truth(),
            spec.scene.clone(),
            DoorOracleConfig::default(),
        )))),
        Some(DoorDetectorKind::Learned) => Some(Box::new(load_door_detector(None)?)),
        None => None,
    };
    let detector = match (detector, &recording) {
        (Some(d), Some(r)) => {
            let d: Box<dyn DoorDetector + Send> = Box::new(RecordingDetector::new(d, r.clone()));
            Some(d)
        }
        (d, _) => d,
    };
    if let Some(detector) = detector {
        let depth: Option<Box<dyn FrontDepth + Send>> = match spec.depth {
            DepthKind::Stereo => None,
            DepthKind::Oracle => Some(Box::new(OracleDepth(drone.ground_truth()))),
        };
        mission = mission.with_door_senses(DoorSenses {
            detector,
            depth,
            known_door,
        });
    }
    let segmenter_name = mission.segmenter_name().to_string();

    let mut abort: Option<String> = None;
    let mut late_obstacle: Option<Vec3> = None;
    while drone.time_s() < EPISODE_CAP_S && drone.collision().is_none() {
        let now = drone.time_s();
        if let Ok(mut p) = true_pose.lock() {
            *p = drone.true_pose();
        }
        let cmd = match &recording {
            Some(r) => mission.step(now, &mut RecordingSensors::new(&mut drone, r)),
            None => mission.step(now, &mut drone),
        };
        if let Err(e) = drone.send(&cmd) {
            abort = Some(match e {
                VehicleError::Link(_) => format!("{e} (while sending {cmd:?})"),
                VehicleError::Rejected(_) => format!("vehicle refused {cmd:?}: {e}"),
            });
            break;
        }
        match mission.outcome() {
            Some(MissionOutcome::Released { .. }) => break,
            Some(MissionOutcome::NoSafeSpot { detail }) => {
                abort = Some(format!("no safe spot: {detail}"));
                break;
            }
            Some(MissionOutcome::Failed { reason }) => {
                abort = Some(reason.clone());
                break;
            }
            None => {}
        }
        if matches!(cmd, Command::Release) {
            break;
        }
        if spec.obstacle_after_photo
            && late_obstacle.is_none()
            && mission.phase() == Phase::DoorSearch
        {
            let p = drone.true_pose().position;
            if let Some((world, shrub)) = with_obstacle_on_the_way(scene, p.truncate()) {
                drone
                    .set_renderer(Arc::new(Renderer::new(&world.build_geometry())))
                    .map_err(anyhow::Error::msg)?;
                late_obstacle = Some(shrub.position.extend(shrub.height_m));
            }
        }
        if let Err(e) = drone.advance() {
            abort = Some(e);
            break;
        }
    }
    let end = drone.time_s();
    let record = EpisodeRecord {
        target: spec.target,
        release: drone.release(),
        collision: drone.collision(),
        abort_reason: abort,
        end_time_s: end,
    };
    let s = score(scene, &record);
    let trace = mission.trace().clone();
    let door_stage = mission.take_door_stage();
    let drop_estimate_error_m = door_stage.as_ref().and_then(|stage| {
        drop_estimate_error(
            scene,
            stage,
            spec.mission.door.drop_offset_m,
            drone.trajectory(),
        )
    });
    let result = EpisodeResult {
        success: s.success,
        target: spec.target,
        method: spec.method.cli_name().into(),
        segmenter: segmenter_name,
        oracle_used: spec.segmenter.is_oracle()
            || spec.method == Method::Oracle
            || (spec.target == DeliveryTarget::FrontDoor
                && (door_detector == Some(DoorDetectorKind::Oracle)
                    || spec.depth == DepthKind::Oracle)),
        door_perception: mission.door_senses_name(),
        scene: spec.scene_label.clone(),
        seed: spec.seed,
        time_s: s.time_s,
        release_point: s.release_point.map(Point3::from),
        lot: s.lot,
        region: s.region,
        min_clearance_m: drone.min_clearance_m(),
        release_clearance_m: s.release_clearance_m,
        release_nearest: s.release_nearest,
        drop_error_m: s.drop_error_m,
        drop_estimate_error_m,
        collision: s.collision,
        failure: s.failure.clone(),
        path_length_m: drone.path_length_m(),
        start: true_start.into(),
        phase_times_s: trace.phase_durations(end),
        mission_outcome: mission.outcome().cloned(),
        roof_lot: chosen_roof_lot(scene, &renderer, &trace, drone.trajectory(), &spec.flight),
        target_room_m: required_region(spec.target).and_then(|r| best_room_in_region(scene, r)),
        obstacle_after_photo: late_obstacle.map(Point3::from),
    };
    Ok(Episode {
        result,
        score: s,
        trajectory: drone.trajectory().to_vec(),
        trace,
        renderer,
        door_stage,
        recording: recording.map(|r| {
            // The mission still holds the segmenter's and detector's handles.
            std::mem::take(&mut *r.lock().unwrap_or_else(std::sync::PoisonError::into_inner))
        }),
    })
}

/// Scores the roof choice of the arrival image against the truth: renders the
/// lot-id image at the true pose of that capture and takes the majority lot
/// under the chosen roof's pixels.
fn chosen_roof_lot(
    scene: &Scene,
    renderer: &Renderer,
    trace: &MissionTrace,
    trajectory: &[TrajectorySample],
    flight: &FlightConfig,
) -> Option<LotRelation> {
    let snap = trace.snapshots.iter().find(|s| s.name == "arrival")?;
    let sample = trajectory.iter().min_by(|a, b| {
        (a.time_s - snap.frame.stamp_s)
            .abs()
            .total_cmp(&(b.time_s - snap.frame.stamp_s).abs())
    })?;
    let pose = Pose::new(sample.p_true, sample.yaw);
    let view = CameraView {
        intrinsics: flight.down_camera,
        t_world_cam: pose.to_transform().compose(&T_BODY_DOWNCAM),
    };
    let truth = renderer.render(&view);
    let (lw, lh) = (snap.labels.width().max(1), snap.labels.height().max(1));
    let (iw, ih) = (
        flight.down_camera.width as usize,
        flight.down_camera.height as usize,
    );
    let mut votes: std::collections::HashMap<u32, usize> = std::collections::HashMap::new();
    for p in &snap.plan.roof.pixels {
        let u = (p.u as usize * iw / lw).min(iw.saturating_sub(1));
        let v = (p.v as usize * ih / lh).min(ih.saturating_sub(1));
        if let Some(&lot) = truth.lot.get(v * iw + u) {
            *votes.entry(lot).or_default() += 1;
        }
    }
    let (lot, _) = votes
        .into_iter()
        .max_by_key(|(l, n)| (*n, std::cmp::Reverse(*l)))?;
    Some(if lot == scene.recipient() {
        LotRelation::Recipient
    } else if lot == u32::MAX {
        LotRelation::Public
    } else {
        LotRelation::Neighbor
    })
}
