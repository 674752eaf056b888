//! `doorstep osm`: look inside an OpenStreetMap extract.
//!
//! `doorstep osm list FILE` lists the houses the simulator can build a scene
//! around (index, OSM id, footprint size, position, distance to the street
//! they face) and how many buildings it skipped, and why. The helpers
//! [`load_map`] and [`pick_house`] serve `doorstep scene --osm FILE --house N
//! | --near LAT,LON` and the benchmark's `--osm` suite.

use std::path::{Path, PathBuf};

use anyhow::Context;
use doorstep_sim::osm::{HouseKey, OSM_ATTRIBUTION, OsmMap};

/// Arguments of `doorstep osm`.
#[derive(clap::Args, Debug)]
pub struct OsmArgs {
    /// What to do.
    #[command(subcommand)]
    pub command: OsmCommand,
}

/// `doorstep osm` subcommands.
#[derive(clap::Subcommand, Debug)]
pub enum OsmCommand {
    /// List the usable houses of an .osm.pbf extract and what was skipped.
    List {
        /// The .osm.pbf file.
        file: PathBuf,
        /// Print at most this many houses (all when absent).
        #[arg(long)]
        limit: Option<usize>,
    },
    /// Show one usable house (lot, door, driveway) and optionally write its scene.
    Show {
        /// The .osm.pbf file.
        file: PathBuf,
        /// House index from `doorstep osm list`, or its OSM id as way/ID.
        #[arg(long)]
        house: Option<String>,
        /// Pick the usable house nearest to LAT,LON (degrees).
        #[arg(long, value_name = "LAT,LON", allow_hyphen_values = true)]
        near: Option<String>,
        /// Seed for what OSM does not say (heights, roofs, clutter, light).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Write the scene JSON here.
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// Loads an extract, with the file named in any error.
pub fn load_map(path: &Path) -> anyhow::Result<OsmMap> {
    OsmMap::load(path).with_context(|| format!("loading OpenStreetMap extract {}", path.display()))
}

/// The house index for `--house N|way/ID` or `--near LAT,LON` (exactly one).
pub fn pick_house(map: &OsmMap, house: Option<&str>, near: Option<&str>) -> anyhow::Result<usize> {
    match (house, near) {
        (Some(h), None) => {
            let key: HouseKey = h.parse().map_err(anyhow::Error::msg)?;
            Ok(map.house_index(key)?)
        }
        (None, Some(n)) => {
            let (lat, lon) = OsmMap::parse_lat_lon(n).map_err(anyhow::Error::msg)?;
            let (i, d) = map
                .nearest_house(lat, lon)
                .context("the extract has no usable house")?;
            if d > 200.0 {
                eprintln!("note: the nearest usable house is {d:.0} m from {lat},{lon}");
            }
            Ok(i)
        }
        (Some(_), Some(_)) => anyhow::bail!("give either --house or --near, not both"),
        (None, None) => anyhow::bail!(
            "say which house: --house N (see `doorstep osm list FILE`) or --near LAT,LON"
        ),
    }
}

/// Runs `doorstep osm`.
pub fn run(args: &OsmArgs) -> anyhow::Result<()> {
    match &args.command {
        OsmCommand::List { file, limit } => list(file, *limit),
        OsmCommand::Show {
            file,
            house,
            near,
            seed,
            out,
        } => show(
            file,
            house.as_deref(),
            near.as_deref(),
            *seed,
            out.as_deref(),
        ),
    }
}

fn show(
    file: &Path,
    house: Option<&str>,
    near: Option<&str>,
    seed: u64,
    out: Option<&Path>,
) -> anyhow::Result<()> {
    let map = load_map(file)?;
    let i = pick_house(&map, house, near)?;
    let h = &map.houses()[i];
    let p = &h.plan;
    println!(
        "house {i}: OSM way {} (building={}), map data {OSM_ATTRIBUTION}",
        h.osm_id, h.building_tag
    );
    println!(
        "  at {:.6},{:.6}; footprint {:.1} m2, {} vertices",
        h.lat_deg,
        h.lon_deg,
        h.area_m2,
        h.footprint_m.len()
    );
    println!(
        "  lot {:.0} m2 (front yard {:.0} m2, back yard {:.0} m2); front door on wall {} facing {:.0} deg from east, {:.1} m from the street",
        doorstep_sim::osm::polygon::signed_area(&p.lot),
        p.front_yard_m2,
        p.back_yard_m2,
        p.door_wall,
        p.door_normal.y.atan2(p.door_normal.x).to_degrees(),
        p.street_distance_m
    );
    let scene = map.scene_for_house(i, seed)?;
    println!(
        "  scene: {} lots, {} streets, recipient lot {}",
        scene.lots.len(),
        scene.streets.len(),
        scene.recipient()
    );
    if let Some(out) = out {
        std::fs::write(out, scene.to_json_pretty())
            .with_context(|| format!("writing {}", out.display()))?;
        println!("wrote {}", out.display());
    }
    Ok(())
}

fn list(file: &Path, limit: Option<usize>) -> anyhow::Result<()> {
    let t0 = std::time::Instant::now();
    let map = load_map(file)?;
    let elapsed = t0.elapsed();
    let houses = map.houses();
    let f = map.features();
    println!("{}: map data {OSM_ATTRIBUTION}", file.display());
    println!(
        "{} buildings, {} streets and paths ({} drivable), {} land areas, {} tree nodes; loaded in {:.2} s",
        f.buildings.len() + f.building_skips.total(),
        f.streets.len(),
        f.streets.iter().filter(|s| s.drivable).count(),
        f.land.len(),
        f.trees.len(),
        elapsed.as_secs_f64()
    );
    println!("{} usable houses", houses.len());
    println!(
        "{:>5}  {:>12}  {:>8}  {:>11}  {:>11}  {:>8}  {:<18}  address",
        "index", "osm id", "area m2", "lat", "lon", "street m", "building"
    );
    for (i, h) in houses.iter().enumerate().take(limit.unwrap_or(usize::MAX)) {
        println!(
            "{i:>5}  {:>12}  {:>8.1}  {:>11.6}  {:>11.6}  {:>8.1}  {:<18}  {}",
            h.osm_id,
            h.area_m2,
            h.lat_deg,
            h.lon_deg,
            h.plan.street_distance_m,
            h.building_tag,
            h.address.as_deref().unwrap_or("-")
        );
    }
    if let Some(l) = limit
        && l < houses.len()
    {
        println!("... {} more (drop --limit to see all)", houses.len() - l);
    }
    println!("skipped {} buildings:", map.skipped().total());
    for (reason, count) in map.skipped().iter() {
        println!("  {count:6}  {:<26} {}", reason.key(), reason.describe());
    }
    if map.skipped_other().total() > 0 {
        println!(
            "skipped {} streets and land areas:",
            map.skipped_other().total()
        );
        for (reason, count) in map.skipped_other().iter() {
            println!("  {count:6}  {:<26} {}", reason.key(), reason.describe());
        }
    }
    Ok(())
}
