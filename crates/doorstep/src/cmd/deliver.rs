//! `doorstep deliver`: fly one delivery episode and show what happened.

use anyhow::{Context, Result};
use clap::Args;
use doorstep::episode::{EpisodeSpec, Method, Recorder, SegmenterKind, run_episode_via};
use doorstep::pictures::{self, save_png};
use doorstep::vehicle_link::VehicleChoice;
use doorstep_core::DeliveryTarget;
use doorstep_sim::osm::stamp_attribution;
use std::path::PathBuf;
use std::sync::Arc;

/// Arguments of `doorstep deliver`.
#[derive(Args, Debug)]
pub struct DeliverArgs {
    /// The scene, the start and the flight's errors.
    #[command(flatten)]
    pub world: super::world::WorldArgs,
    /// Where the recipient wants the package: front-door, front-paved, front-yard, back-yard.
    #[arg(long, default_value = "back-yard", value_parser = parse_target)]
    pub target: DeliveryTarget,
    /// Which segmenter the autonomy sees through: the learned U-Net by default;
    /// `oracle` reads the simulator's ground-truth labels (reports say so).
    #[arg(long, value_enum, default_value_t = SegmenterKind::Unet)]
    pub segmenter: SegmenterKind,
    /// Fly the U-Net weights in this directory (what `doorstep train segmenter
    /// --out` wrote) instead of the shipped ones; reports name it `unet:DIR`.
    #[arg(long, value_name = "DIR")]
    pub segmenter_model: Option<std::path::PathBuf>,
    /// How the front door is found: `doorstep` (the door prior, the search
    /// and the route), `frontier` (the paper's baseline: frontier
    /// exploration) or `oracle` (knows the true drop point; reports say so).
    /// Frontier and the oracle fly `--target front-door` only.
    #[arg(long, value_enum, default_value_t = Method::Doorstep)]
    pub method: Method,
    /// The front-door stage.
    #[command(flatten)]
    pub door: super::DoorArgs,
    /// The vehicle: `sim` (the simulator in this process) or
    /// `mavlink:udp:HOST:PORT` (an autopilot-side endpoint; today
    /// `doorstep sim-vehicle` started with the same scene and start flags,
    /// whose true pose the cameras here render at).
    #[arg(long, default_value = "sim")]
    pub vehicle: String,
    /// With `--vehicle mavlink:...`: `lockstep` (one simulation step per
    /// exchange; reproducible) or `real-time`; the same as the endpoint's.
    #[arg(long, value_enum, default_value_t = super::world::PacingArg::Lockstep)]
    pub pacing: super::world::PacingArg,
    /// Mission configuration (JSON; missing fields take the paper's defaults).
    #[arg(long)]
    pub mission_config: Option<PathBuf>,
    /// Output folder for pictures, the trace and the log (delivery.mcap).
    #[arg(long, default_value = "out/deliver")]
    pub out: PathBuf,
    /// Print the episode's result as one JSON object on stdout (and nothing else).
    #[arg(long)]
    pub json: bool,
    /// Write no pictures (faster).
    #[arg(long)]
    pub no_pictures: bool,
    /// Write no MCAP log (delivery.mcap: the camera frames, segmentation,
    /// poses, paths, voxel map, door and phases, for Foxglove); without
    /// it the episode keeps no frames.
    #[arg(long)]
    pub no_mcap: bool,
}

fn parse_target(s: &str) -> Result<DeliveryTarget, String> {
    s.parse()
        .map_err(|e: doorstep_core::ParseTargetError| e.to_string())
}

/// Runs `doorstep deliver`.
pub fn run(args: &DeliverArgs) -> Result<()> {
    let world = args.world.load()?;
    let mission = doorstep::episode::load_mission_config(args.mission_config.as_deref())?;
    let spec = EpisodeSpec {
        scene: Arc::new(world.scene),
        scene_label: world.label,
        seed: world.seed,
        target: args.target,
        start_offset_m: world.start_offset_m,
        start_height_m: world.start_height_m,
        start_yaw_rad: world.start_yaw_rad,
        flight: world.flight,
        mission,
        method: args.method,
        segmenter: args.segmenter,
        segmenter_model: args.segmenter_model.clone(),
        door_detector: Some(args.door.door_detector),
        depth: args.door.depth,
        obstacle_after_photo: args.door.obstacle_after_photo,
    };
    let recorder = if args.no_mcap {
        Recorder::Off
    } else {
        Recorder::On
    };
    let vehicle = VehicleChoice::parse(&args.vehicle, args.pacing.into())
        .map_err(anyhow::Error::msg)
        .context("--vehicle")?;
    let episode = run_episode_via(&spec, &vehicle, recorder)?;
    let r = &episode.result;

    let mut written = Vec::new();
    let mut log_note = None;
    if !args.no_mcap {
        std::fs::create_dir_all(&args.out)
            .with_context(|| format!("could not create {}", args.out.display()))?;
        let path = args.out.join(doorstep::mcap_log::FILE_NAME);
        let log = doorstep::mcap_log::write::write_log(&path, &episode, &spec)?;
        log_note = Some(format!(
            "  log           {} ({} messages on {} topics, {:.1} MB; open it in Foxglove)",
            path.display(),
            log.messages.values().sum::<usize>(),
            log.messages.len(),
            log.bytes as f64 / 1e6
        ));
    }
    if !args.no_pictures {
        std::fs::create_dir_all(&args.out)
            .with_context(|| format!("could not create {}", args.out.display()))?;
        let attribution = spec.scene.attribution.clone();
        let save = |img: &image::RgbImage, p: &std::path::Path| -> Result<()> {
            let mut img = img.clone();
            stamp_attribution(&mut img, attribution.as_deref());
            save_png(&img, p)
        };
        for (name, img) in pictures::episode_pictures(&spec.scene, &episode) {
            let p = args.out.join(name);
            save(&img, &p)?;
            written.push(p);
        }
        let trace_path = args.out.join("trace.json");
        let trace_json = serde_json::json!({
            "result": r,
            "events": episode.trace.events,
            "trajectory": episode.trajectory.iter().step_by(10).collect::<Vec<_>>(),
        });
        std::fs::write(&trace_path, serde_json::to_string_pretty(&trace_json)?)
            .with_context(|| format!("could not write {}", trace_path.display()))?;
        written.push(trace_path);
    }

    if args.json {
        println!("{}", serde_json::to_string(r)?);
        return Ok(());
    }
    println!(
        "{} to {} on {} (segmenter: {}{})",
        if r.success { "DELIVERED" } else { "FAILED" },
        r.target,
        r.scene,
        r.segmenter,
        if r.oracle_used { ", an oracle" } else { "" }
    );
    println!("  time          {:.1} s (simulated)", r.time_s);
    if let Some(p) = r.release_point {
        println!("  released at   ({:.2}, {:.2}, {:.2}) m", p.x, p.y, p.z);
    }
    if let (Some(l), Some(g)) = (r.lot, r.region) {
        println!("  lot / region  {l:?} / {g:?}");
    }
    if let Some(c) = r.release_clearance_m {
        let what = r
            .release_nearest
            .map(|k| format!(" (nearest: {})", k.name()))
            .unwrap_or_default();
        println!(
            "  clearance     {c:.2} m at release{what}, {:.2} m minimum on the way",
            r.min_clearance_m
        );
    }
    if let Some(d) = r.drop_error_m {
        println!("  drop error    {d:.2} m from the front-door drop point");
    }
    if let Some(d) = r.drop_estimate_error_m {
        println!("  door pose     the estimated drop point {d:.2} m from the true one");
    }
    let looks: Vec<String> = episode
        .trace
        .events
        .iter()
        .filter_map(|e| match e {
            doorstep_autonomy::TraceEvent::DescentLook {
                height_m,
                method,
                moved_m,
                ..
            } => Some(format!("{height_m:.0} m {method}, moved {moved_m:.2} m")),
            _ => None,
        })
        .collect();
    if !looks.is_empty() {
        println!("  looks down    {}", looks.join("; "));
    }
    let checks: Vec<String> = episode
        .trace
        .events
        .iter()
        .filter_map(|e| match e {
            doorstep_autonomy::TraceEvent::LandCheck {
                frames,
                nearest_m,
                verdict,
                slide_m,
                ..
            } => {
                let nearest = nearest_m
                    .map(|n| format!("nearest {n:.2} m"))
                    .unwrap_or_else(|| "nothing near".into());
                let slide = if *slide_m > 0.0 {
                    format!(" {slide_m:.2} m")
                } else {
                    String::new()
                };
                Some(format!("{frames} views, {nearest}: {verdict}{slide}"))
            }
            _ => None,
        })
        .collect();
    if !checks.is_empty() {
        println!("  land check    {}", checks.join("; "));
    }
    println!("  path          {:.1} m", r.path_length_m);
    let phases: Vec<String> = r
        .phase_times_s
        .iter()
        .map(|(p, t)| format!("{p:?} {t:.1}s"))
        .collect();
    println!("  phases        {}", phases.join(", "));
    if let Some(f) = &r.failure {
        println!("  failure       {f}");
    }
    if let Some(note) = log_note {
        println!("{note}");
    }
    for p in &written {
        println!("  wrote {}", p.display());
    }
    Ok(())
}
