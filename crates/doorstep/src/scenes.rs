//! Choosing a scene: a seed of the procedural generator, or a scene file.

use anyhow::{Context, Result, bail};
use doorstep_sim::generate::{DEFAULT_SEED, GeneratorParams, generate};
use doorstep_sim::osm::{HouseKey, OsmMap};
use doorstep_sim::world::Scene;
use std::path::{Path, PathBuf};

/// Where a scene comes from.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SceneSource {
    /// The generator with its default parameters.
    Seed(u64),
    /// A scene file (JSON).
    File(PathBuf),
    /// One house of an OpenStreetMap extract and its neighbors.
    Osm {
        /// The `.osm.pbf` file.
        path: PathBuf,
        /// `--house N|way/ID`.
        house: Option<String>,
        /// `--near LAT,LON`.
        near: Option<String>,
        /// Seed for what OSM does not say (heights, roofs, clutter, light).
        seed: u64,
    },
}

impl SceneSource {
    /// From the usual `--seed` / `--scene` / `--osm` flags; none means the
    /// built-in default house. With `--osm`, `--house` or `--near` picks the
    /// house and `--seed` seeds what OSM does not say.
    pub fn from_cli(
        seed: Option<u64>,
        scene: Option<&Path>,
        osm: Option<&Path>,
        house: Option<&str>,
        near: Option<&str>,
    ) -> Result<Self> {
        if osm.is_none() && (house.is_some() || near.is_some()) {
            bail!(
                "--house and --near pick a house of an OpenStreetMap extract: give --osm FILE too"
            );
        }
        match (seed, scene, osm) {
            (_, Some(_), Some(_)) => bail!("give either --scene or --osm, not both"),
            (Some(_), Some(_), None) => bail!("give either --seed or --scene, not both"),
            (s, None, Some(p)) => Ok(SceneSource::Osm {
                path: p.to_path_buf(),
                house: house.map(str::to_string),
                near: near.map(str::to_string),
                seed: s.unwrap_or(1),
            }),
            (None, Some(p), None) => Ok(SceneSource::File(p.to_path_buf())),
            (Some(s), None, None) => Ok(SceneSource::Seed(s)),
            (None, None, None) => Ok(SceneSource::Seed(DEFAULT_SEED)),
        }
    }

    /// Builds or loads the scene.
    pub fn load(&self) -> Result<Scene> {
        match self {
            SceneSource::Seed(s) => Ok(generate(*s, &GeneratorParams::default())),
            SceneSource::File(p) => Scene::load(p)
                .with_context(|| format!("could not load the scene file {}", p.display())),
            SceneSource::Osm {
                path,
                house,
                near,
                seed,
            } => {
                let map = load_map(path)?;
                let i = pick_house(&map, house.as_deref(), near.as_deref())?;
                Ok(map.scene_for_house(HouseKey::Index(i), *seed)?)
            }
        }
    }

    /// A short name for file names and reports.
    pub fn label(&self) -> String {
        match self {
            SceneSource::Seed(s) => format!("seed-{s}"),
            SceneSource::File(p) => p
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "scene".into()),
            SceneSource::Osm { house, near, .. } => format!(
                "osm-{}",
                house
                    .clone()
                    .or_else(|| near.clone())
                    .unwrap_or_default()
                    .replace(['/', ','], "_")
            ),
        }
    }
}

/// Loads an extract, with the file named in any error.
pub fn load_map(path: &Path) -> Result<OsmMap> {
    OsmMap::load(path).with_context(|| format!("loading OpenStreetMap extract {}", path.display()))
}

/// The house index for `--house N|way/ID` or `--near LAT,LON` (exactly one).
pub fn pick_house(map: &OsmMap, house: Option<&str>, near: Option<&str>) -> Result<usize> {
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
        (Some(_), Some(_)) => bail!("give either --house or --near, not both"),
        (None, None) => {
            bail!("say which house: --house N (see `doorstep osm list FILE`) or --near LAT,LON")
        }
    }
}

/// Parses `A..B` (inclusive of both ends, as in `1..20`) or a single number.
pub fn parse_seed_range(text: &str) -> Result<std::ops::RangeInclusive<u64>> {
    let t = text.trim();
    if let Some((a, b)) = t.split_once("..") {
        let b = b.trim_start_matches('=');
        let a: u64 = a
            .trim()
            .parse()
            .with_context(|| format!("bad seed range '{t}': start is not a number"))?;
        let b: u64 = b
            .trim()
            .parse()
            .with_context(|| format!("bad seed range '{t}': end is not a number"))?;
        if b < a {
            bail!("bad seed range '{t}': the end is before the start");
        }
        Ok(a..=b)
    } else {
        let s: u64 = t
            .parse()
            .with_context(|| format!("bad seed '{t}': expected N or A..B"))?;
        Ok(s..=s)
    }
}

/// Parses `X,Y` into two floats.
pub fn parse_xy(text: &str) -> Result<(f32, f32)> {
    let (a, b) = text
        .split_once(',')
        .with_context(|| format!("expected X,Y (two numbers and a comma), got '{text}'"))?;
    let x: f32 = a
        .trim()
        .parse()
        .with_context(|| format!("bad X in '{text}'"))?;
    let y: f32 = b
        .trim()
        .parse()
        .with_context(|| format!("bad Y in '{text}'"))?;
    if !(x.is_finite() && y.is_finite()) {
        bail!("X,Y must be finite numbers, got '{text}'");
    }
    Ok((x, y))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seed_ranges_parse_inclusively_and_reject_nonsense() {
        assert_eq!(parse_seed_range("1..20").unwrap(), 1..=20);
        assert_eq!(parse_seed_range("3..=5").unwrap(), 3..=5);
        assert_eq!(parse_seed_range("7").unwrap(), 7..=7);
        assert!(parse_seed_range("5..2").is_err());
        assert!(parse_seed_range("a..b").is_err());
    }

    #[test]
    fn xy_parses() {
        assert_eq!(parse_xy("1.5,-2").unwrap(), (1.5, -2.0));
        assert!(parse_xy("1.5").is_err());
        assert!(parse_xy("nan,1").is_err());
    }
}
