//! `doorstep scene`: render a neighborhood the way the drone sees it on arrival.

use anyhow::{Context, Result};
use clap::Args;
use doorstep::pictures::{MapFrame, depth_to_rgb, save_png, top_down_map};
use doorstep::scenes::{SceneSource, parse_seed_range, parse_xy};
use doorstep_core::{Pose, Vec2, Vec3};
use doorstep_sim::osm::stamp_attribution;
use doorstep_sim::render::{CameraView, Renderer};
use doorstep_sim::world::Scene;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// Metres per pixel of the top-down map.
const MAP_RESOLUTION_M: f32 = 0.1;
/// Side of the top-down map (pixels): 70 m at 0.1 m/px.
const MAP_SIZE_PX: u32 = 700;

/// Arguments of `doorstep scene`.
#[derive(Args, Debug)]
pub struct SceneArgs {
    /// Generator seed (the standard suite paper-20 is seeds 1..20). Default: the built-in house.
    #[arg(long, conflicts_with_all = ["scene", "seeds"])]
    pub seed: Option<u64>,
    /// Several seeds at once, `A..B` inclusive (rendered in parallel, one folder each).
    #[arg(long, conflicts_with_all = ["scene", "osm"])]
    pub seeds: Option<String>,
    /// A scene file (JSON) instead of a seed.
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// An OpenStreetMap extract (.osm.pbf): simulate one of its real houses
    /// (pick it with --house or --near; --seed seeds what OSM does not say).
    #[arg(long)]
    pub osm: Option<PathBuf>,
    /// With --osm: the house index from `doorstep osm list`, or way/ID.
    #[arg(long)]
    pub house: Option<String>,
    /// With --osm: the usable house nearest LAT,LON (degrees).
    #[arg(long, value_name = "LAT,LON", allow_hyphen_values = true)]
    pub near: Option<String>,
    /// Camera height above the ground (m).
    #[arg(long, default_value_t = 25.0)]
    pub height: f32,
    /// Camera offset from the recipient's house centre, `X,Y` in metres (east, north).
    #[arg(long, default_value = "0,0", allow_hyphen_values = true)]
    pub offset: String,
    /// Output folder.
    #[arg(long, default_value = "out/scene")]
    pub out: PathBuf,
}

/// Runs `doorstep scene`.
pub fn run(args: &SceneArgs) -> Result<()> {
    if !(args.height.is_finite() && args.height > 1.0 && args.height < 200.0) {
        anyhow::bail!(
            "--height {} is out of range: give a height between 1 and 200 m",
            args.height
        );
    }
    let offset = parse_xy(&args.offset).context("--offset")?;
    let sources: Vec<(SceneSource, PathBuf)> = match &args.seeds {
        Some(range) => parse_seed_range(range)
            .context("--seeds")?
            .map(|s| (SceneSource::Seed(s), args.out.join(format!("seed-{s}"))))
            .collect(),
        None => {
            vec![(
                SceneSource::from_cli(
                    args.seed,
                    args.scene.as_deref(),
                    args.osm.as_deref(),
                    args.house.as_deref(),
                    args.near.as_deref(),
                )?,
                args.out.clone(),
            )]
        }
    };
    // Several scenes render in parallel (both cores); one scene renders its views
    // one after the other.
    let written: Vec<Vec<PathBuf>> = sources
        .par_iter()
        .map(|(src, dir)| {
            let scene = src.load()?;
            render_scene(&scene, args.height, offset, dir)
                .with_context(|| format!("rendering {}", src.label()))
        })
        .collect::<Result<_>>()?;
    for (files, (src, _)) in written.iter().zip(&sources) {
        println!("{}:", src.label());
        for f in files {
            println!("  wrote {}", f.display());
        }
    }
    Ok(())
}

/// Renders one scene's pictures into `dir` and returns the files written.
pub fn render_scene(
    scene: &Scene,
    height_m: f32,
    offset: (f32, f32),
    dir: &Path,
) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("could not create {}", dir.display()))?;
    let center = scene
        .house_center(scene.recipient())
        .context("the scene's recipient lot has no house")?;
    let renderer = Renderer::new(&scene.build_geometry());
    // Yaw 90 deg: body forward = north, so the aerial image is north-up like the map.
    let pose = Pose::new(
        Vec3::new(center.x + offset.0, center.y + offset.1, height_m),
        std::f32::consts::FRAC_PI_2,
    );
    let out = renderer.render(&CameraView::down(&pose));

    let mut files = Vec::new();
    let mut save = |name: &str, img: &image::RgbImage| -> Result<()> {
        let p = dir.join(name);
        // Pictures of OpenStreetMap places carry the ODbL attribution.
        let mut img = img.clone();
        stamp_attribution(&mut img, scene.attribution.as_deref());
        save_png(&img, &p)?;
        files.push(p);
        Ok(())
    };
    save("aerial.png", &out.rgb)?;
    save("labels.png", &out.labels.to_rgb())?;
    save("depth.png", &depth_to_rgb(&out.depth))?;
    save("overlay.png", &out.labels.overlay(&out.rgb, 0.45))?;
    let frame = MapFrame {
        center: Vec2::new(center.x, center.y),
        metres_per_px: MAP_RESOLUTION_M,
        size_px: MAP_SIZE_PX,
    };
    save("map.png", &top_down_map(scene, &frame))?;
    let json = dir.join("scene.json");
    std::fs::write(&json, scene.to_json_pretty())
        .with_context(|| format!("could not write {}", json.display()))?;
    files.push(json);
    Ok(files)
}
