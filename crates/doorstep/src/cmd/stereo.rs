//! `doorstep stereo`: semi-global matching of a rectified pair, scored
//! against a true disparity, and (for a simulated pair) the point cloud it
//! gives and the voxel map built from it.
//!
//! A pair comes from two image files (`--left`, `--right`), or from the
//! simulator (`--sim-seed N`): the front stereo pair of house `N` of the
//! generator, seen from a hover at 2 m, `--distance` metres in front of its
//! front door, with the renderer's true disparity `f B / z` (sky has none).
//! The matching runs on one thread; `--repeat` times it several times with
//! one [`StereoMatcher`] (its buffers are allocated by the first run and
//! reused, as OpenCV's StereoSGBM object reuses its own) and reports the
//! median of the wall-clock times, and the thread's CPU time per run where
//! the OS reports it (on a shared machine the CPU time leaves out the time
//! the thread waited for a core). The CPU time is the mean over all runs:
//! Linux charges it in scheduler ticks (4 ms on the project's VM), too
//! coarse for one run.

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use doorstep_core::{Intrinsics, Pose, StereoFrame, T_BODY_FRONTCAM, Vec3};
use doorstep_mapping::{VoxelMap, VoxelMapConfig, VoxelState};
use doorstep_perception::data::read_rgb;
use doorstep_perception::plots::save_png;
use doorstep_perception::stereo::{
    DISPARITY_LANES, DisparityMap, SgmConfig, StereoCloud, StereoMatcher, colour,
    disparity_to_points_world, pfm, score_disparity, to_gray,
};
use doorstep_sim::flight::FlightConfig;
use doorstep_sim::generate::{GeneratorParams, generate};
use doorstep_sim::render::{CameraView, Renderer};
use serde_json::json;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The hover height of the front-door stage (m).
const HOVER_HEIGHT_M: f32 = 2.0;
/// Where a sky pixel's true-depth point is put (m along its ray): beyond any
/// sensible maximum range, so it clears its ray and marks nothing.
const SKY_RANGE_M: f32 = 1000.0;

/// Which cloud `--cloud-out` and `--voxels-out` use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum CloudSource {
    /// The stereo matcher's disparity.
    Stereo,
    /// The renderer's true depth, every pixel (sky as a far point).
    Truth,
}

/// Arguments of `doorstep stereo`.
#[derive(Args, Debug)]
pub struct StereoArgs {
    /// Left image (rectified).
    #[arg(long, required_unless_present = "sim_seed")]
    pub left: Option<PathBuf>,
    /// Right image (rectified, same size).
    #[arg(long, required_unless_present = "sim_seed")]
    pub right: Option<PathBuf>,
    /// Disparities searched, 0..N (rounded up to a multiple of 16).
    #[arg(long, default_value_t = 64)]
    pub max_disp: usize,
    /// True disparity (PFM, Middlebury's convention) to score against.
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// Output directory: disparity.pfm, disparity.png (and, for a simulated
    /// pair, left.png, right.png, truth.pfm).
    #[arg(long, default_value = "out/stereo")]
    pub out: PathBuf,
    /// Print one JSON object with the timings and scores.
    #[arg(long)]
    pub json: bool,
    /// Time the matching this many times and report the median.
    #[arg(long, default_value_t = 1)]
    pub repeat: usize,
    /// Render the pair of this generator seed instead of reading files.
    #[arg(long, conflicts_with_all = ["left", "right", "truth"])]
    pub sim_seed: Option<u64>,
    /// With `--sim-seed`: distance from the front door (m).
    #[arg(long, default_value_t = 5.0)]
    pub distance: f32,
    /// With `--sim-seed`: write the world cloud here (text: an `origin x y z`
    /// line, then one `x y z` point a line).
    #[arg(long, requires = "sim_seed")]
    pub cloud_out: Option<PathBuf>,
    /// With `--sim-seed`: the cloud for `--cloud-out` and `--voxels-out`.
    #[arg(long, value_enum, default_value_t = CloudSource::Stereo)]
    pub cloud_source: CloudSource,
    /// With `--sim-seed`: insert the cloud into a voxel map and write its
    /// observed voxels here (`ix iy iz state` a line, 1 occupied, 0 free).
    #[arg(long, requires = "sim_seed")]
    pub voxels_out: Option<PathBuf>,
    /// Voxel edge (m).
    #[arg(long, default_value_t = 0.1)]
    pub voxel_res: f32,
    /// Rays longer than this are cut there and mark nothing occupied (m).
    #[arg(long, default_value_t = 25.0)]
    pub max_range: f32,
}

/// A pair to match, with what is known of it.
struct Pair {
    left: image::RgbImage,
    right: image::RgbImage,
    truth: Option<DisparityMap>,
    /// A simulated pair: the frame and its true-depth cloud.
    sim: Option<(StereoFrame, StereoCloud)>,
}

/// Runs `doorstep stereo`.
pub fn run(a: &StereoArgs) -> Result<()> {
    if a.repeat == 0 {
        bail!("--repeat must be at least 1");
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let pair = match a.sim_seed {
        Some(seed) => simulated_pair(seed, a.distance, &a.out)?,
        None => {
            let (Some(l), Some(r)) = (&a.left, &a.right) else {
                bail!("give --left and --right, or --sim-seed");
            };
            let truth = match &a.truth {
                Some(p) => Some(pfm::read_pfm(p)?),
                None => None,
            };
            Pair {
                left: read_rgb(l)?,
                right: read_rgb(r)?,
                truth,
                sim: None,
            }
        }
    };
    let num_disparities = a.max_disp.max(1).div_ceil(DISPARITY_LANES) * DISPARITY_LANES;
    let config = SgmConfig {
        num_disparities,
        ..SgmConfig::default()
    };
    // Grey conversion is part of the timed work, as OpenCV's is.
    let mut matcher = StereoMatcher::new(config)?;
    let mut times_ms = Vec::with_capacity(a.repeat);
    let mut disparity = None;
    let cpu_start = thread_cpu_ns();
    for _ in 0..a.repeat {
        let t0 = Instant::now();
        let d = matcher.match_pair(&to_gray(&pair.left), &to_gray(&pair.right))?;
        times_ms.push(t0.elapsed().as_secs_f64() * 1e3);
        disparity = Some(d);
    }
    let match_cpu_ms = cpu_ms_per_run(cpu_start, a.repeat);
    let Some(disparity) = disparity else {
        bail!("no matching was run");
    };
    let match_ms = median(&mut times_ms);

    pfm::write_pfm(&a.out.join("disparity.pfm"), &disparity)?;
    let scale = pair
        .truth
        .as_ref()
        .map_or(disparity.max_valid(), DisparityMap::max_valid)
        .max(1.0);
    save_png(
        &colour::disparity_to_rgb(&disparity, scale),
        &a.out.join("disparity.png"),
    )?;
    let score = match &pair.truth {
        Some(t) => Some(score_disparity(&disparity, t)?),
        None => None,
    };

    let mut mapping = serde_json::Value::Null;
    if let Some((frame, truth_cloud)) = &pair.sim {
        let cloud = match a.cloud_source {
            CloudSource::Stereo => disparity_to_points_world(&disparity, frame, a.max_range),
            CloudSource::Truth => truth_cloud.clone(),
        };
        if let Some(p) = &a.cloud_out {
            write_cloud(p, &cloud)?;
        }
        if let Some(p) = &a.voxels_out {
            mapping = insert_and_dump(&cloud, a, p)?;
        }
    }

    let total = disparity.width * disparity.height;
    let valid = disparity.valid_count();
    if a.json {
        let report = json!({
            "width": disparity.width,
            "height": disparity.height,
            "num_disparities": num_disparities,
            "threads": 1,
            "match_ms": match_ms,
            "match_ms_all": times_ms,
            "match_cpu_ms": match_cpu_ms,
            "valid_pixels": valid,
            "valid_share": valid as f64 / total.max(1) as f64,
            "score": score,
            "mapping": mapping,
            "out": a.out,
        });
        println!("{report}");
    } else {
        println!(
            "{}x{}, {num_disparities} disparities: {match_ms:.1} ms on one thread (median of {}), \
             {valid} of {total} pixels valid",
            disparity.width, disparity.height, a.repeat
        );
        if let Some(s) = &score {
            println!(
                "bad-1.0 {:.2} %, bad-2.0 {:.2} % (all {} pixels with truth; missing counts as bad), \
                 mean abs error {:.3} px, density {:.3}; bad-2.0 over estimated pixels {:.2} %",
                100.0 * s.bad1_all,
                100.0 * s.bad2_all,
                s.truth_pixels,
                s.mae_px,
                s.density,
                100.0 * s.bad2_estimated
            );
        }
        if !mapping.is_null() {
            println!("voxel map: {mapping}");
        }
        println!("wrote {}", a.out.display());
    }
    Ok(())
}

/// The front stereo pair of generator house `seed` from a hover at
/// [`HOVER_HEIGHT_M`], `distance_m` in front of its front door, facing it;
/// writes left.png, right.png and truth.pfm into `dir`.
fn simulated_pair(seed: u64, distance_m: f32, dir: &Path) -> Result<Pair> {
    if !(distance_m.is_finite() && distance_m > 0.0) {
        bail!("--distance must be a positive number of metres");
    }
    let scene = generate(seed, &GeneratorParams::default());
    let door = scene
        .front_door(scene.recipient())
        .with_context(|| format!("house {seed} has no front door"))?;
    let n = door.outward_normal;
    let at = door.center + n * distance_m;
    let pose = Pose::new(Vec3::new(at.x, at.y, HOVER_HEIGHT_M), (-n.y).atan2(-n.x));
    let sim = FlightConfig::default();
    let intrinsics: Intrinsics = sim.front_camera;
    let baseline_m = sim.stereo_baseline_m;
    let renderer = Renderer::new(&scene.build_geometry());
    let (lv, rv) = CameraView::stereo_pair(&pose, intrinsics, baseline_m);
    let mut outs = renderer.render_many(&[lv, rv]).into_iter();
    let (Some(left), Some(right)) = (outs.next(), outs.next()) else {
        bail!("the renderer returned fewer views than asked");
    };
    let (w, h) = (left.width(), left.height());
    let fb = intrinsics.fx * baseline_m;
    let truth = DisparityMap {
        width: w,
        height: h,
        data: left
            .depth
            .data
            .iter()
            .map(|&z| {
                if z.is_finite() && z > 0.0 {
                    fb / z
                } else {
                    f32::NAN
                }
            })
            .collect(),
    };
    // The true-depth cloud: every pixel, sky far along its ray.
    let t_world_cam = lv.t_world_cam;
    let points_world = left
        .depth
        .data
        .iter()
        .enumerate()
        .map(|(i, &z)| {
            let (u, v) = ((i % w) as f32 + 0.5, (i / w) as f32 + 0.5);
            let p_cam = if z.is_finite() && z > 0.0 {
                intrinsics.back_project(u, v, z)
            } else {
                intrinsics.ray(u, v) * SKY_RANGE_M
            };
            t_world_cam.transform_point(p_cam)
        })
        .collect();
    let truth_cloud = StereoCloud {
        origin_world: t_world_cam.translation,
        points_world,
    };
    save_png(&left.rgb, &dir.join("left.png"))?;
    save_png(&right.rgb, &dir.join("right.png"))?;
    pfm::write_pfm(&dir.join("truth.pfm"), &truth)?;
    let frame = StereoFrame {
        id: seed,
        stamp_s: 0.0,
        intrinsics,
        baseline_m,
        t_body_left: T_BODY_FRONTCAM,
        pose_est: pose,
        left: left.rgb.clone(),
        right: right.rgb.clone(),
    };
    Ok(Pair {
        left: left.rgb,
        right: right.rgb,
        truth: Some(truth),
        sim: Some((frame, truth_cloud)),
    })
}

/// The median of `v` (sorted in place); 0 for none.
fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(0.0)
}

/// The CPU time this thread has run (ns), from Linux's
/// `/proc/thread-self/schedstat`; `None` elsewhere. OctoMap's harness times
/// its insertion the same way (`CLOCK_THREAD_CPUTIME_ID`).
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// The thread's CPU time per run since `start` (ms) over `runs` runs.
fn cpu_ms_per_run(start: Option<u64>, runs: usize) -> Option<f64> {
    let (start, now) = (start?, thread_cpu_ns()?);
    Some(now.saturating_sub(start) as f64 * 1e-6 / runs.max(1) as f64)
}

/// Writes a cloud as text: `origin x y z`, then `x y z` a line.
fn write_cloud(path: &Path, cloud: &StereoCloud) -> Result<()> {
    let f = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = std::io::BufWriter::new(f);
    let o = cloud.origin_world;
    writeln!(w, "origin {} {} {}", o.x, o.y, o.z)?;
    for p in &cloud.points_world {
        writeln!(w, "{} {} {}", p.x, p.y, p.z)?;
    }
    w.flush()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

/// Inserts the cloud into a fresh voxel map (timed on this thread), writes
/// its observed voxels to `path` and returns what it did.
fn insert_and_dump(cloud: &StereoCloud, a: &StereoArgs, path: &Path) -> Result<serde_json::Value> {
    let config = VoxelMapConfig {
        resolution_m: a.voxel_res,
        ..VoxelMapConfig::default()
    };
    let mut times_ms = Vec::with_capacity(a.repeat);
    let mut cpu_ns = Some(0u64);
    let mut built = None;
    for _ in 0..a.repeat {
        let mut map = VoxelMap::new(config)?;
        let (t0, c0) = (Instant::now(), thread_cpu_ns());
        let stats = map.insert_point_cloud(cloud.origin_world, &cloud.points_world, a.max_range);
        times_ms.push(t0.elapsed().as_secs_f64() * 1e3);
        cpu_ns = match (cpu_ns, c0, thread_cpu_ns()) {
            (Some(sum), Some(c0), Some(c1)) => Some(sum + c1.saturating_sub(c0)),
            _ => None,
        };
        built = Some((map, stats));
    }
    let Some((map, stats)) = built else {
        bail!("no insertion was run");
    };
    let insert_ms = median(&mut times_ms);
    let insert_cpu_ms = cpu_ns.map(|ns| ns as f64 * 1e-6 / a.repeat as f64);
    let f = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut w = std::io::BufWriter::new(f);
    let (mut occupied, mut free) = (0usize, 0usize);
    for (k, state, _) in map.known_voxels() {
        let s = match state {
            VoxelState::Occupied => {
                occupied += 1;
                1
            }
            VoxelState::Free => {
                free += 1;
                0
            }
            VoxelState::Unknown => continue,
        };
        writeln!(w, "{} {} {} {s}", k.x, k.y, k.z)?;
    }
    w.flush()
        .with_context(|| format!("writing {}", path.display()))?;
    Ok(json!({
        "points": stats.points,
        "resolution_m": a.voxel_res,
        "max_range_m": a.max_range,
        "insert_ms": insert_ms,
        "insert_ms_all": times_ms,
        "insert_cpu_ms": insert_cpu_ms,
        "occupied_voxels": occupied,
        "free_voxels": free,
        "blocks": map.block_count(),
        "stats": stats,
    }))
}
