//! Real neighbourhoods from OpenStreetMap.
//!
//! [`OsmMap::load`] reads an `.osm.pbf` extract ([`read`]), projects it to a
//! local metric frame around the extract's centre ([`projection`]: local
//! equirectangular on WGS84, error documented there), cleans building
//! outlines, streets, paths, land cover and trees ([`features`]), and picks
//! the usable houses with a lot, front door, driveway and walkway for each
//! ([`select`]). Whatever cannot be used is counted by reason
//! ([`OsmMap::skipped`]), never fatal. [`OsmMap::scene_for_house`] turns one
//! house and its neighbours within [`NEIGHBOURHOOD_RADIUS_M`] into a scene.
//!
//! Map data is (c) OpenStreetMap contributors, ODbL 1.0: every scene built
//! from it carries [`OSM_ATTRIBUTION`] in [`Scene::attribution`], and
//! [`stamp_attribution`] writes it onto any picture rendered from it.

pub mod features;
pub mod polygon;
pub mod projection;
pub mod read;
pub mod scene;
pub mod select;
pub mod stamp;

use std::path::{Path, PathBuf};

use glam::DVec2;

use crate::world::Scene;

pub use features::{
    Building, ElementKind, LandArea, LandCover, MapFeatures, SkipCounts, SkipReason, Street,
    TreeNode,
};
pub use projection::LocalFrame;
pub use select::{HousePlan, OsmHouse};
pub use stamp::stamp_attribution;

/// The attribution that OpenStreetMap's licence requires wherever its data, or
/// a picture made from it, is shown.
pub const OSM_ATTRIBUTION: &str = "(c) OpenStreetMap contributors, ODbL";

/// Neighbouring houses whose centroid lies within this distance of the chosen
/// house join its scene (m).
pub const NEIGHBOURHOOD_RADIUS_M: f64 = 60.0;

/// Errors from reading a map or building a scene from it.
#[derive(Debug, thiserror::Error)]
pub enum OsmError {
    /// The file could not be read.
    #[error("cannot read OpenStreetMap file {path}: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        message: String,
    },
    /// The file is not a valid `.osm.pbf` (truncated, corrupt, or another format).
    #[error(
        "{path} is not a valid OpenStreetMap PBF file (truncated or corrupt?): {message}; \
         download the extract again or check it with `osmium fileinfo`"
    )]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What the decoder said.
        message: String,
    },
    /// The file decoded but holds nothing to build on.
    #[error("{path} holds no usable map data: {what}; is it an extract of a populated area?")]
    Empty {
        /// The file.
        path: PathBuf,
        /// What is missing.
        what: String,
    },
    /// The scene built for a house failed validation (a bug in the map
    /// builder, not in the data: please report it with the house id).
    #[error("the scene built for house {key} is invalid: {message}")]
    InvalidScene {
        /// The house.
        key: String,
        /// What validation said.
        message: String,
    },
    /// No usable house matches the request.
    #[error(
        "no usable house {key} in this map; run `doorstep osm list FILE` to see the usable ones"
    )]
    NoSuchHouse {
        /// The index or id that was asked for.
        key: String,
    },
}

/// How a house is picked: by its position in [`OsmMap::houses`] or by OSM id.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HouseKey {
    /// Index into [`OsmMap::houses`].
    Index(usize),
    /// OSM way (or relation) id of the footprint.
    OsmId(i64),
}

impl From<usize> for HouseKey {
    fn from(i: usize) -> Self {
        HouseKey::Index(i)
    }
}

impl std::str::FromStr for HouseKey {
    type Err = String;

    /// `12` is an index into [`OsmMap::houses`]; `way/123`, `w123` or
    /// `osm:123` an OSM id.
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let t = s.trim();
        let id = t
            .strip_prefix("way/")
            .or_else(|| t.strip_prefix("relation/"))
            .or_else(|| t.strip_prefix("osm:"))
            .or_else(|| t.strip_prefix('w'));
        match id {
            Some(rest) => rest.parse::<i64>().map(HouseKey::OsmId).map_err(|_| {
                format!("`{s}`: expected an OSM id after the prefix, like way/123456")
            }),
            None => t.parse::<usize>().map(HouseKey::Index).map_err(|_| {
                format!("`{s}`: expected a house index (0, 1, ...) or an OSM id like way/123456")
            }),
        }
    }
}

impl std::fmt::Display for HouseKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            HouseKey::Index(i) => write!(f, "#{i}"),
            HouseKey::OsmId(id) => write!(f, "with OSM id {id}"),
        }
    }
}

/// A loaded, cleaned extract with its usable houses.
#[derive(Debug, Clone)]
pub struct OsmMap {
    source: PathBuf,
    frame: LocalFrame,
    features: MapFeatures,
    houses: Vec<OsmHouse>,
    skipped: SkipCounts,
}

impl OsmMap {
    /// Reads and prepares an `.osm.pbf` extract. The whole file is decoded into
    /// memory: fine for a town, not for a country.
    pub fn load(path: &Path) -> Result<OsmMap, OsmError> {
        let bytes = std::fs::read(path).map_err(|e| OsmError::Io {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        Self::from_bytes(bytes, path)
    }

    /// Prepares an extract from its bytes; `source` names it in messages.
    pub fn from_bytes(bytes: Vec<u8>, source: &Path) -> Result<OsmMap, OsmError> {
        if bytes.is_empty() {
            return Err(OsmError::Corrupt {
                path: source.to_path_buf(),
                message: "the file is empty".to_string(),
            });
        }
        let raw = read::decode(bytes, source)?;
        if raw.node_pos.is_empty() {
            return Err(OsmError::Empty {
                path: source.to_path_buf(),
                what: "no nodes".to_string(),
            });
        }
        let (mut lat_lo, mut lat_hi, mut lon_lo, mut lon_hi) = (
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        );
        for &(lat, lon) in raw.node_pos.values() {
            lat_lo = lat_lo.min(lat);
            lat_hi = lat_hi.max(lat);
            lon_lo = lon_lo.min(lon);
            lon_hi = lon_hi.max(lon);
        }
        let frame = LocalFrame::new(0.5 * (lat_lo + lat_hi), 0.5 * (lon_lo + lon_hi));
        let features = features::build(&raw, frame);
        if features.buildings.is_empty() {
            return Err(OsmError::Empty {
                path: source.to_path_buf(),
                what: "no building polygons".to_string(),
            });
        }
        let (houses, house_skips) = select::select_houses(&features, |p| frame.unproject(p));
        let mut skipped = features.building_skips.clone();
        for (reason, count) in house_skips.iter() {
            for _ in 0..count {
                skipped.add(reason);
            }
        }
        Ok(OsmMap {
            source: source.to_path_buf(),
            frame,
            features,
            houses,
            skipped,
        })
    }

    /// The file this map came from.
    pub fn source(&self) -> &Path {
        &self.source
    }

    /// The local metric frame.
    pub fn frame(&self) -> &LocalFrame {
        &self.frame
    }

    /// All cleaned features.
    pub fn features(&self) -> &MapFeatures {
        &self.features
    }

    /// The usable houses, in OSM id order of their buildings.
    pub fn houses(&self) -> &[OsmHouse] {
        &self.houses
    }

    /// Buildings that are not usable houses, by reason (polygon defects and
    /// house selection together; every building of the file is either a
    /// usable house or counted here once).
    pub fn skipped(&self) -> &SkipCounts {
        &self.skipped
    }

    /// Streets and land areas that were dropped, by reason.
    pub fn skipped_other(&self) -> &SkipCounts {
        &self.features.other_skips
    }

    /// Index into [`OsmMap::houses`] of the usable house for `key`.
    pub fn house_index(&self, key: HouseKey) -> Result<usize, OsmError> {
        let found = match key {
            HouseKey::Index(i) => (i < self.houses.len()).then_some(i),
            HouseKey::OsmId(id) => self.houses.iter().position(|h| h.osm_id == id),
        };
        found.ok_or(OsmError::NoSuchHouse {
            key: key.to_string(),
        })
    }

    /// Index of the usable house whose footprint is nearest to a WGS84 point,
    /// with the distance (m). `None` when the map has no usable house.
    pub fn nearest_house(&self, lat_deg: f64, lon_deg: f64) -> Option<(usize, f64)> {
        let p = self.frame.project(lat_deg, lon_deg);
        self.houses
            .iter()
            .enumerate()
            .map(|(i, h)| (i, polygon::distance_to_polygon(&h.footprint_m, p)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// The usable houses whose centroids lie within
    /// [`NEIGHBOURHOOD_RADIUS_M`] of house `index`'s (itself first).
    pub fn neighbourhood(&self, index: usize) -> Vec<usize> {
        let Some(c) = self.houses.get(index).map(|h| h.centroid_m) else {
            return Vec::new();
        };
        let mut out = vec![index];
        out.extend(
            self.houses
                .iter()
                .enumerate()
                .filter(|(i, h)| *i != index && h.centroid_m.distance(c) <= NEIGHBOURHOOD_RADIUS_M)
                .map(|(i, _)| i),
        );
        out
    }

    /// `count` distinct house indices drawn from the usable houses with `seed`
    /// (all of them, shuffled, when there are fewer): a benchmark suite.
    pub fn suite(&self, count: usize, seed: u64) -> Vec<usize> {
        use rand::SeedableRng;
        use rand::seq::SliceRandom;
        let mut all: Vec<usize> = (0..self.houses.len()).collect();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(doorstep_core::rng::derive_seed(
            seed,
            "osm-suite",
        ));
        all.shuffle(&mut rng);
        all.truncate(count);
        all
    }

    /// Parses `LAT,LON` (degrees) as the command line takes it.
    pub fn parse_lat_lon(text: &str) -> Result<(f64, f64), String> {
        let parts: Vec<&str> = text.split(',').map(str::trim).collect();
        let bad = || format!("`{text}`: expected LAT,LON in degrees, like 60.5300,26.9500");
        if parts.len() != 2 {
            return Err(bad());
        }
        let lat: f64 = parts[0].parse().map_err(|_| bad())?;
        let lon: f64 = parts[1].parse().map_err(|_| bad())?;
        if !(-90.0..=90.0).contains(&lat) || !(-180.0..=180.0).contains(&lon) {
            return Err(format!(
                "`{text}`: latitude must be in -90..90 and longitude in -180..180"
            ));
        }
        Ok((lat, lon))
    }

    /// The scene around one usable house (the recipient) and its neighbours
    /// within [`NEIGHBOURHOOD_RADIUS_M`], with what OSM does not say drawn from
    /// `seed` (see [`scene`]). The scene's origin is the house's footprint
    /// centroid ([`OsmMap::scene_origin`]), it carries [`OSM_ATTRIBUTION`], and
    /// it has passed [`Scene::validate`].
    pub fn scene_for_house(&self, key: impl Into<HouseKey>, seed: u64) -> Result<Scene, OsmError> {
        let index = self.house_index(key.into())?;
        let scene = scene::build_scene(self, index, seed);
        scene.validate().map_err(|e| OsmError::InvalidScene {
            key: HouseKey::Index(index).to_string(),
            message: e.to_string(),
        })?;
        Ok(scene)
    }

    /// Where the scene of house `index` has its origin, in the map's local
    /// frame: the house's footprint centroid (m).
    pub fn scene_origin(&self, index: usize) -> Option<DVec2> {
        self.houses.get(index).map(|h| h.centroid_m)
    }

    /// Projects a WGS84 point into the map's local frame (m).
    pub fn project(&self, lat_deg: f64, lon_deg: f64) -> DVec2 {
        self.frame.project(lat_deg, lon_deg)
    }
}
