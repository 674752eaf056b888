//! Writes a top-down ground-truth map of a scene built from an OpenStreetMap
//! extract: `cargo run -p doorstep-sim --example osm_region_map -- FILE.osm.pbf HOUSE SEED OUT.png [AERIAL.png]`
//! (HOUSE: an index from `doorstep osm list`, or way/ID). Map data (c)
//! OpenStreetMap contributors, ODbL.

use std::path::PathBuf;

use doorstep_sim::osm::{HouseKey, OsmMap};
use doorstep_sim::world::Region;
use glam::Vec2;

/// Metres per pixel.
const RES_M: f32 = 0.2;
/// Half the map's side (m).
const HALF_M: f32 = 50.0;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let file = PathBuf::from(
        args.next()
            .ok_or("usage: FILE.osm.pbf HOUSE SEED OUT.png")?,
    );
    let key: HouseKey = args.next().unwrap_or_else(|| "0".into()).parse()?;
    let seed: u64 = args.next().unwrap_or_else(|| "1".into()).parse()?;
    let out = args.next().unwrap_or_else(|| "osm_region_map.png".into());
    let map = OsmMap::load(&file)?;
    let scene = map.scene_for_house(key, seed)?;
    let r = scene.recipient();
    let drop = scene.drop_point(r).ok_or("no drop point")?.truncate();
    let obstacles = scene.obstacle_footprints();
    let n = (2.0 * HALF_M / RES_M) as u32;
    let img = image::RgbImage::from_fn(n, n, |i, j| {
        let p = Vec2::new(i as f32 * RES_M - HALF_M, HALF_M - j as f32 * RES_M);
        let hit = scene.region_at(p);
        let mut col = match hit.region {
            Region::Road => [60, 60, 60],
            Region::Sidewalk => [170, 170, 170],
            Region::FrontPaved => [200, 190, 150],
            Region::FrontYard => [60, 170, 60],
            Region::BackYard => [30, 110, 30],
            Region::SideYard => [110, 150, 60],
            Region::House => [170, 60, 50],
            Region::Other => [120, 100, 80],
        };
        if obstacles.iter().any(|o| o.distance(p) == 0.0) {
            col = [col[0] / 2, col[1] / 2, col[2] / 2 + 100];
        }
        if hit.lot == Some(r) && j % 10 == 0 {
            col = [255, 255, 255];
        }
        if p.distance(drop) < 0.4 {
            col = [255, 0, 255];
        }
        image::Rgb(col)
    });
    let mut img = img;
    doorstep_sim::osm::stamp_attribution(&mut img, scene.attribution.as_deref());
    img.save(&out)?;
    if let Some(aerial) = args.next() {
        // The aerial view from 60 m straight above the house.
        let renderer = doorstep_sim::render::Renderer::new(&scene.build_geometry());
        let pose = doorstep_core::Pose::new(glam::Vec3::new(0.0, 0.0, 60.0), 0.0);
        let view = doorstep_sim::render::CameraView::down(&pose);
        let mut rgb = renderer.render_parallel(&view).rgb;
        doorstep_sim::osm::stamp_attribution(&mut rgb, scene.attribution.as_deref());
        rgb.save(&aerial)?;
        println!("wrote {aerial}");
    }
    println!(
        "wrote {out} ({})",
        scene.attribution.as_deref().unwrap_or("")
    );
    Ok(())
}
