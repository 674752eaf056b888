//! The scene file format: plain serde structs a user can read and write.
//!
//! Coordinates are world ENU metres (x east, y north); angles are radians
//! counter-clockwise from east unless a name says `_deg`. A house has its own
//! axes: `front` (unit, from `facing_rad`, pointing toward the street) and
//! `side` (`front` turned +90 deg). Wings, garages and porches are rectangles
//! on those axes: `half_depth_m` along `front`, `half_width_m` along `side`.

use crate::geometry::{Lighting, LotId};
use glam::Vec2;
use serde::{Deserialize, Serialize};

use super::plane::rect_corners;

/// A whole neighborhood: streets, lots with houses, and the recipient.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Human-readable name (e.g. `paper-20 seed 7`).
    pub name: String,
    /// Sun and sky.
    pub lighting: Lighting,
    /// Streets (road with sidewalks on both sides).
    pub streets: Vec<Street>,
    /// Lots; a [`LotId`] indexes this list.
    pub lots: Vec<Lot>,
    /// The lot whose front door receives the package.
    pub recipient: LotId,
    /// Trees not on any lot (street trees in the verge).
    #[serde(default)]
    pub street_trees: Vec<Tree>,
    /// Cars parked on the street.
    #[serde(default)]
    pub street_cars: Vec<Car>,
    /// Data attribution that every picture rendered from this scene must show
    /// (e.g. `(c) OpenStreetMap contributors, ODbL` for scenes built from
    /// OpenStreetMap); `None` for generated scenes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attribution: Option<String>,
}

/// A street: a road along a centre line, then a grass verge and a sidewalk on
/// both sides.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Street {
    /// Centre line (at least two points).
    pub centerline: Vec<Vec2>,
    /// Curb-to-curb road width (m).
    pub road_width_m: f32,
    /// Grass strip between curb and sidewalk (m, may be 0).
    #[serde(default)]
    pub verge_width_m: f32,
    /// Sidewalk width (m, may be 0 for none).
    pub sidewalk_width_m: f32,
}

/// One lot: its boundary and everything that stands on it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lot {
    /// Simple polygon (either orientation), world xy.
    pub boundary: Vec<Vec2>,
    /// The house.
    pub house: House,
    /// Driveways and walkways.
    #[serde(default)]
    pub paved: Vec<PavedArea>,
    /// Flower beds (mulch with low plants).
    #[serde(default)]
    pub flower_beds: Vec<FlowerBed>,
    /// Trees.
    #[serde(default)]
    pub trees: Vec<Tree>,
    /// Bushes.
    #[serde(default)]
    pub bushes: Vec<Bush>,
    /// Parked cars (on the driveway).
    #[serde(default)]
    pub cars: Vec<Car>,
    /// Fences (polylines).
    #[serde(default)]
    pub fences: Vec<Fence>,
}

/// A single-unit house.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct House {
    /// Direction the front faces (outward normal of the front facade, toward
    /// the street), rad CCW from east.
    pub facing_rad: f32,
    /// The ground plan of the living part (the garage is separate).
    pub footprint: Footprint,
    /// Eave height of the walls (m).
    pub wall_height_m: f32,
    /// The roof over the footprint.
    pub roof: Roof,
    /// Wall finish.
    #[serde(default)]
    pub wall_material: WallMaterial,
    /// Wall colour (linear RGB); derived from the lot if absent.
    #[serde(default)]
    pub wall_color: Option<[f32; 3]>,
    /// An attached garage.
    #[serde(default)]
    pub garage: Option<Garage>,
    /// A porch (slab + roof on posts) in front of a door.
    #[serde(default)]
    pub porch: Option<Porch>,
    /// Doors: each must lie on an outside wall of the footprint or garage.
    pub doors: Vec<Door>,
    /// Windows: each must lie on an outside wall.
    #[serde(default)]
    pub windows: Vec<Window>,
}

/// A house ground plan.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Footprint {
    /// Rectangles on the house axes: one is a plain box, two an L.
    Wings {
        /// The rectangles (they may touch or overlap each other).
        wings: Vec<Wing>,
    },
    /// An arbitrary simple polygon (OSM building outlines).
    Polygon {
        /// Vertices, either orientation.
        points: Vec<Vec2>,
    },
}

/// A rectangle on the house axes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Wing {
    /// Centre, world xy.
    pub center: Vec2,
    /// Half size along the house's front axis (m).
    pub half_depth_m: f32,
    /// Half size along the house's side axis (m).
    pub half_width_m: f32,
}

/// Roof shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RoofKind {
    /// Two planes meeting at a ridge along the longer side, gable-end walls.
    Gable,
    /// Four planes (a pyramid for square wings; polygons get a tent roof).
    Hip,
    /// Flat.
    Flat,
}

/// Roofing families.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RoofMaterial {
    /// Asphalt shingles.
    #[default]
    Shingles,
    /// Standing-seam metal.
    Metal,
    /// Membrane / gravel (flat roofs).
    Membrane,
}

/// A roof.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Roof {
    /// Shape.
    pub kind: RoofKind,
    /// Slope of the roof planes (deg; ignored for flat roofs).
    pub pitch_deg: f32,
    /// Horizontal overhang past the walls (m).
    pub overhang_m: f32,
    /// Roofing.
    #[serde(default)]
    pub material: RoofMaterial,
    /// Colour (linear RGB); derived from the lot if absent.
    #[serde(default)]
    pub color: Option<[f32; 3]>,
}

/// Wall finishes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WallMaterial {
    /// Horizontal siding.
    #[default]
    Siding,
    /// Brick.
    Brick,
}

/// An attached garage (a rectangle on the house axes with its own roof).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Garage {
    /// Centre, world xy.
    pub center: Vec2,
    /// Half size along the front axis (m).
    pub half_depth_m: f32,
    /// Half size along the side axis (m).
    pub half_width_m: f32,
    /// Wall height (m).
    pub wall_height_m: f32,
    /// Roof.
    pub roof: Roof,
}

/// A porch: a paved slab with a roof on posts; its back edge is against the
/// house.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Porch {
    /// Centre of the slab, world xy.
    pub center: Vec2,
    /// Half size along the front axis (m).
    pub half_depth_m: f32,
    /// Half size along the side axis (m).
    pub half_width_m: f32,
    /// Height of the porch roof's front (lower) edge (m).
    pub roof_height_m: f32,
}

/// Which door.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DoorKind {
    /// The front door: the delivery target.
    Front,
    /// A garage door.
    Garage,
    /// A back door.
    Back,
}

/// How visible the front door is (the paper's four cases).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DoorPlacement {
    /// On the front facade, in plain sight.
    PlainSight,
    /// On the front facade, under a porch roof.
    Porch,
    /// Recessed in the inner corner of an L-shaped house.
    RecessedL,
    /// On a side wall, around the side past the garage.
    PastGarage,
}

impl DoorPlacement {
    /// All placements.
    pub const ALL: [DoorPlacement; 4] = [
        DoorPlacement::PlainSight,
        DoorPlacement::Porch,
        DoorPlacement::RecessedL,
        DoorPlacement::PastGarage,
    ];

    /// Kebab-case name as in scene files.
    pub fn name(self) -> &'static str {
        match self {
            DoorPlacement::PlainSight => "plain-sight",
            DoorPlacement::Porch => "porch",
            DoorPlacement::RecessedL => "recessed-l",
            DoorPlacement::PastGarage => "past-garage",
        }
    }
}

/// A door in a wall.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Door {
    /// Which door.
    pub kind: DoorKind,
    /// Visibility case (front doors).
    #[serde(default)]
    pub placement: Option<DoorPlacement>,
    /// Middle of the door's bottom edge on the wall line, world xy. The wall
    /// (and so the outward normal) is found from this point.
    pub position: Vec2,
    /// Width (m).
    pub width_m: f32,
    /// Height (m).
    pub height_m: f32,
    /// How far the door is set back into the wall (m, 0 = flush).
    #[serde(default)]
    pub recess_m: f32,
    /// Colour (linear RGB); derived if absent.
    #[serde(default)]
    pub color: Option<[f32; 3]>,
}

/// A window in a wall.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Window {
    /// Middle of the window's width on the wall line, world xy.
    pub position: Vec2,
    /// Height of the sill above the ground (m).
    pub sill_m: f32,
    /// Width (m).
    pub width_m: f32,
    /// Height (m).
    pub height_m: f32,
}

/// What a paved area is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PavedKind {
    /// From the garage to the road.
    Driveway,
    /// From a door to the sidewalk or driveway.
    Walkway,
}

/// Paving finishes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Paving {
    /// Concrete slabs.
    #[default]
    Concrete,
    /// Paving bricks.
    Pavers,
    /// Asphalt.
    Asphalt,
}

/// A driveway or walkway.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PavedArea {
    /// What it is.
    pub kind: PavedKind,
    /// Simple polygon, world xy.
    pub polygon: Vec<Vec2>,
    /// Finish.
    #[serde(default)]
    pub paving: Paving,
}

/// A flower bed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowerBed {
    /// Simple polygon, world xy.
    pub polygon: Vec<Vec2>,
}

/// A tree: an upright trunk and a canopy of 1-3 ellipsoid lobes inside a
/// circle of `canopy_radius_m` around the trunk.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Tree {
    /// Trunk position, world xy.
    pub position: Vec2,
    /// Trunk radius (m).
    pub trunk_radius_m: f32,
    /// Height of the canopy's underside (m).
    pub canopy_base_m: f32,
    /// Total height (m).
    pub height_m: f32,
    /// Horizontal radius of the canopy (m).
    pub canopy_radius_m: f32,
    /// Number of canopy lobes, 1-3.
    #[serde(default = "one_lobe")]
    pub lobes: u8,
}

fn one_lobe() -> u8 {
    1
}

/// A bush: an ellipsoid on the ground.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bush {
    /// Centre, world xy.
    pub position: Vec2,
    /// Horizontal radius (m).
    pub radius_m: f32,
    /// Height (m).
    pub height_m: f32,
}

/// A parked car.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Car {
    /// Centre, world xy.
    pub position: Vec2,
    /// Direction of the car's length (rad).
    pub heading_rad: f32,
    /// Length (m).
    pub length_m: f32,
    /// Width (m).
    pub width_m: f32,
    /// Height (m).
    pub height_m: f32,
    /// Paint (linear RGB); derived if absent.
    #[serde(default)]
    pub color: Option<[f32; 3]>,
}

/// A fence along a polyline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Fence {
    /// Polyline, at least two points, world xy.
    pub points: Vec<Vec2>,
    /// Height (m).
    pub height_m: f32,
}

/// Thickness of fences (m).
pub const FENCE_THICKNESS_M: f32 = 0.1;

impl House {
    /// Unit vector the front faces (toward the street).
    pub fn front_dir(&self) -> Vec2 {
        Vec2::from_angle(self.facing_rad)
    }

    /// Unit side vector (`front` turned +90 deg).
    pub fn side_dir(&self) -> Vec2 {
        self.front_dir().perp()
    }

    /// Corners of a rectangle on the house axes.
    pub fn rect(&self, center: Vec2, half_depth_m: f32, half_width_m: f32) -> Vec<Vec2> {
        rect_corners(
            center,
            self.front_dir(),
            self.side_dir(),
            half_depth_m,
            half_width_m,
        )
    }

    /// The living-part polygons (one per wing, or the outline), counter-clockwise.
    pub fn footprint_polygons(&self) -> Vec<Vec<Vec2>> {
        match &self.footprint {
            Footprint::Wings { wings } => wings
                .iter()
                .map(|w| self.rect(w.center, w.half_depth_m, w.half_width_m))
                .collect(),
            Footprint::Polygon { points } => vec![super::plane::ccw(points)],
        }
    }

    /// The garage polygon, counter-clockwise.
    pub fn garage_polygon(&self) -> Option<Vec<Vec2>> {
        self.garage
            .map(|g| self.rect(g.center, g.half_depth_m, g.half_width_m))
    }

    /// The porch slab polygon, counter-clockwise.
    pub fn porch_polygon(&self) -> Option<Vec<Vec2>> {
        self.porch
            .map(|p| self.rect(p.center, p.half_depth_m, p.half_width_m))
    }

    /// Every enclosed part (wings or outline, then the garage), with its wall
    /// height and roof.
    pub fn body_parts(&self) -> Vec<BodyPart> {
        let mut parts: Vec<BodyPart> = self
            .footprint_polygons()
            .into_iter()
            .map(|polygon| BodyPart {
                polygon,
                wall_height_m: self.wall_height_m,
                roof: self.roof,
                is_garage: false,
            })
            .collect();
        if let (Some(g), Some(polygon)) = (self.garage, self.garage_polygon()) {
            parts.push(BodyPart {
                polygon,
                wall_height_m: g.wall_height_m,
                roof: g.roof,
                is_garage: true,
            });
        }
        parts
    }
}

/// One enclosed part of a house: a wing, an outline, or the garage.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyPart {
    /// Counter-clockwise polygon.
    pub polygon: Vec<Vec2>,
    /// Wall height (m).
    pub wall_height_m: f32,
    /// Its roof.
    pub roof: Roof,
    /// Whether this is the garage.
    pub is_garage: bool,
}

impl Car {
    /// Unit vector along the car's length.
    pub fn dir(&self) -> Vec2 {
        Vec2::from_angle(self.heading_rad)
    }

    /// Footprint corners, counter-clockwise.
    pub fn polygon(&self) -> Vec<Vec2> {
        let d = self.dir();
        rect_corners(
            self.position,
            d,
            d.perp(),
            0.5 * self.length_m,
            0.5 * self.width_m,
        )
    }
}
