//! The scene model: a neighborhood a user can read and write as JSON.
//!
//! A [`Scene`] is streets (road, verge, sidewalks), lots (polygons) with one
//! house each (wings or an outline, a roof, a garage, a porch, doors and
//! windows), driveways, walkways, lawns, flower beds, trees, bushes, cars and
//! fences, plus the sun ([`crate::geometry::Lighting`]) and which lot is the
//! recipient. It is the ground truth the simulator scores against
//! ([`Scene::region_at`], [`Scene::drop_point`], [`Scene::obstacle_clearance_2d`])
//! and the source of the renderable [`crate::geometry::WorldGeometry`]
//! ([`Scene::build_geometry`]).
//!
//! Loading never panics: bad JSON, wrong types and missing fields are reported
//! with their field path; impossible values (negative sizes, non-finite
//! numbers, overlapping houses, a door off its wall, a recipient out of range)
//! by [`Scene::validate`].
//!
//! ## The file format
//!
//! JSON, field names as in the structs below; units in the names (`_m`,
//! `_rad`, `_deg`), points as `[x, y]` (world ENU metres). Optional fields
//! (`street_trees`, `paved`, `trees`, `garage`, colours, `recess_m`, ...) may be
//! left out; unknown fields are errors (so a misspelt field is reported, not
//! ignored). A house's front faces `facing_rad`; its wings, garage and porch
//! are rectangles on the house axes (`half_depth_m` along the front,
//! `half_width_m` along the side); doors and windows are placed by a point on
//! their wall line and the wall (and so the outward normal) is found from it.
//! `crates/sim/tests/fixtures/one_house.json` is a small hand-written example:
//!
//! ```json
//! { "name": "one house", "lighting": { "sun_azimuth_rad": 2.3, ... },
//!   "streets": [{ "centerline": [[-60, 0], [60, 0]], "road_width_m": 8, "sidewalk_width_m": 2 }],
//!   "lots": [{ "boundary": [[-10, 6], [10, 6], [10, 40], [-10, 40]],
//!              "house": { "facing_rad": -1.5707964,
//!                         "footprint": { "type": "wings", "wings": [{ "center": [0, 20], "half_depth_m": 5, "half_width_m": 6 }] },
//!                         "wall_height_m": 3, "roof": { "kind": "gable", "pitch_deg": 30, "overhang_m": 0.5 },
//!                         "doors": [{ "kind": "front", "placement": "plain-sight", "position": [0, 15], "width_m": 1, "height_m": 2.1 }] } }],
//!   "recipient": 0 }
//! ```
//!
//! An OSM outline uses `"footprint": { "type": "polygon", "points": [[x, y], ...] }`
//! (flat roof, or a tent roof to the centroid for `gable`/`hip`).
//!
//! ```
//! use doorstep_sim::generate::{generate, GeneratorParams};
//! use doorstep_sim::world::{Region, Scene};
//! let scene = generate(3, &GeneratorParams::default());
//! let text = scene.to_json_pretty();
//! let back = Scene::from_json_str(&text, "seed3.json").unwrap();
//! assert_eq!(back, scene);
//! let drop = scene.drop_point(scene.recipient()).unwrap();
//! assert_ne!(scene.region_at(drop.truncate()).region, Region::House);
//! ```

mod build;
mod error;
mod model;
pub mod plane;
mod query;
mod validate;

pub use build::{PORCH_ROOF_OVERHANG_M, WINDOW_PROUD_M};
pub use error::SceneError;
pub use model::{
    BodyPart, Bush, Car, Door, DoorKind, DoorPlacement, FENCE_THICKNESS_M, Fence, FlowerBed,
    Footprint, Garage, House, Lot, PavedArea, PavedKind, Paving, Porch, Roof, RoofKind,
    RoofMaterial, Scene, Street, Tree, WallMaterial, Window, Wing,
};
pub use query::{
    DROP_POINT_OFFSET_M, DoorInfo, ON_WALL_TOLERANCE_M, ObstacleFootprint, ObstacleKind, Region,
    RegionHit, WallHit, wall_at,
};
pub use validate::IN_MEMORY;

impl Scene {
    /// Parses and validates a scene; `source` names the text in errors (a
    /// file name, say).
    pub fn from_json_str(text: &str, source: &str) -> Result<Scene, SceneError> {
        let mut de = serde_json::Deserializer::from_str(text);
        let scene: Scene = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            let path = e.path().to_string();
            let inner = e.into_inner();
            SceneError::Parse {
                file: source.to_string(),
                path,
                line: inner.line(),
                column: inner.column(),
                message: without_position(&inner),
            }
        })?;
        de.end().map_err(|e| SceneError::Parse {
            file: source.to_string(),
            path: ".".to_string(),
            line: e.line(),
            column: e.column(),
            message: without_position(&e),
        })?;
        scene.validate().map_err(|e| e.in_file(source))?;
        Ok(scene)
    }

    /// Reads, parses and validates a scene file.
    pub fn load(path: &std::path::Path) -> Result<Scene, SceneError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| SceneError::Io {
            file: name.clone(),
            message: e.to_string(),
        })?;
        Scene::from_json_str(&text, &name)
    }

    /// Pretty JSON (the scene file format).
    pub fn to_json_pretty(&self) -> String {
        // Serialising plain structs of numbers, strings and vectors cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Checks everything serde cannot: sizes, finiteness, polygons, overlaps,
    /// doors and windows on walls, the recipient index.
    pub fn validate(&self) -> Result<(), SceneError> {
        validate::validate(self)
    }
}

/// serde_json's message without its trailing " at line L column C" (the
/// error names the position itself), on one line.
fn without_position(e: &serde_json::Error) -> String {
    let full = e.to_string();
    let suffix = format!(" at line {} column {}", e.line(), e.column());
    one_line(full.strip_suffix(&suffix).unwrap_or(&full))
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}
