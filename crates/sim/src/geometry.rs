//! The renderable world: what a [`crate::world::Scene`] turns into for the
//! renderer, the range finder and the collision checks.
//!
//! A scene is built once into a [`WorldGeometry`]: a list of solid
//! [`Primitive`]s (walls, roof planes, trunks, canopies, cars, fences, ...), a
//! list of flat [`GroundPatch`]es at `z = 0` (road, sidewalk, driveway, lawns,
//! flower beds), and an object table that says what each thing is and on which
//! lot it stands. Every primitive and patch carries a [`Surface`]: its material
//! (for the procedural texture), its aerial label class, and its object id.

use doorstep_core::AerialClass;
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// Index into [`WorldGeometry::objects`].
pub type ObjectId = u32;

/// Index of a lot in the scene (`Scene::lots`).
pub type LotId = u32;

/// Procedural material families; the renderer owns their textures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MaterialKind {
    /// Asphalt roof shingles, in courses.
    Shingles,
    /// Standing-seam metal roofing.
    MetalRoof,
    /// Flat-roof membrane / gravel.
    FlatRoof,
    /// Road asphalt.
    Asphalt,
    /// Concrete slabs (driveways, sidewalks, walkways), with joints.
    Concrete,
    /// Paving bricks.
    Pavers,
    /// Lawn.
    Grass,
    /// Bare soil / mulch (flower beds).
    Mulch,
    /// Tree bark.
    Bark,
    /// Leaves (tree canopies, bushes, hedges).
    Foliage,
    /// Car body paint.
    CarPaint,
    /// Car glass.
    Glass,
    /// House wall siding.
    Siding,
    /// Brick wall.
    Brick,
    /// Painted wood (porch posts, trim, fences).
    PaintedWood,
    /// Sectional garage door panels.
    GarageDoor,
    /// Window glass with frame.
    Window,
    /// Weathered wood (fences, decks).
    Wood,
    /// A house door leaf (front and back doors): casing, stiles and rails,
    /// panels, in some styles glass, and the handle
    /// (`render::door_leaf`).
    EntryDoor,
}

/// A material: a family plus its colour and a per-object variation seed.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Material {
    /// Which procedural texture.
    pub kind: MaterialKind,
    /// Base albedo, linear RGB in 0..1.
    pub albedo: [f32; 3],
    /// Seed for the texture's noise (different per object, stable per scene).
    pub seed: u32,
}

/// What a surface is made of, what it is labelled, and which object it belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Surface {
    /// Material for shading.
    pub material: Material,
    /// Ground-truth aerial class.
    pub class: AerialClass,
    /// Object id.
    pub object: ObjectId,
}

/// A solid shape in world coordinates (metres, ENU).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Shape {
    /// A triangle (roof planes, gables); both sides are visible.
    Triangle {
        /// Vertices.
        v: [Vec3; 3],
    },
    /// A box rotated by `yaw` about world z.
    Cuboid {
        /// Centre.
        center: Vec3,
        /// Half sizes along the box's own x, y, z.
        half_extents: Vec3,
        /// Rotation about world z (rad).
        yaw: f32,
    },
    /// An upright cylinder (tree trunks, posts).
    Cylinder {
        /// Centre of the bottom disc.
        base: Vec3,
        /// Radius.
        radius: f32,
        /// Height.
        height: f32,
    },
    /// An axis-aligned ellipsoid (canopies, bushes).
    Ellipsoid {
        /// Centre.
        center: Vec3,
        /// Semi-axes along world x, y, z.
        radii: Vec3,
    },
}

/// A solid primitive with its surface.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Primitive {
    /// Geometry.
    pub shape: Shape,
    /// Surface.
    pub surface: Surface,
}

/// A flat region of ground at `z = 0`: where several overlap, the highest
/// `priority` wins (a driveway over a lawn over the base ground).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GroundPatch {
    /// Simple polygon, counter-clockwise, world xy (m).
    pub polygon: Vec<Vec2>,
    /// Surface.
    pub surface: Surface,
    /// Draw order.
    pub priority: i32,
}

/// What an object is, for scoring and for the object-id image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ObjectKind {
    /// Ground not covered by any patch.
    BaseGround,
    /// A road.
    Road,
    /// A public sidewalk.
    Sidewalk,
    /// A driveway.
    Driveway,
    /// A walkway to a door.
    Walkway,
    /// A patio or other paved area in a yard.
    Patio,
    /// The front lawn of a lot.
    FrontLawn,
    /// The back lawn of a lot.
    BackLawn,
    /// A side lawn between front and back.
    SideLawn,
    /// A flower bed / mulch.
    FlowerBed,
    /// House walls.
    HouseWall,
    /// House roof.
    HouseRoof,
    /// Porch (roof, posts, floor).
    Porch,
    /// The front door (the delivery target).
    FrontDoor,
    /// A garage door.
    GarageDoor,
    /// A back door.
    BackDoor,
    /// A window.
    Window,
    /// A tree.
    Tree,
    /// A bush or hedge.
    Bush,
    /// A car.
    Car,
    /// A fence.
    Fence,
}

impl ObjectKind {
    /// Lower-case words, for messages (`house wall`, `car`).
    pub fn name(self) -> &'static str {
        match self {
            ObjectKind::BaseGround => "ground",
            ObjectKind::Road => "road",
            ObjectKind::Sidewalk => "sidewalk",
            ObjectKind::Driveway => "driveway",
            ObjectKind::Walkway => "walkway",
            ObjectKind::Patio => "patio",
            ObjectKind::FrontLawn => "front lawn",
            ObjectKind::BackLawn => "back lawn",
            ObjectKind::SideLawn => "side lawn",
            ObjectKind::FlowerBed => "flower bed",
            ObjectKind::HouseWall => "house wall",
            ObjectKind::HouseRoof => "roof",
            ObjectKind::Porch => "porch",
            ObjectKind::FrontDoor => "front door",
            ObjectKind::GarageDoor => "garage door",
            ObjectKind::BackDoor => "back door",
            ObjectKind::Window => "window",
            ObjectKind::Tree => "tree",
            ObjectKind::Bush => "bush",
            ObjectKind::Car => "car",
            ObjectKind::Fence => "fence",
        }
    }

    /// Whether the drone must keep clear of it (everything standing above the
    /// ground; lawns and pavement are open).
    pub fn is_obstacle(self) -> bool {
        !matches!(
            self,
            ObjectKind::BaseGround
                | ObjectKind::Road
                | ObjectKind::Sidewalk
                | ObjectKind::Driveway
                | ObjectKind::Walkway
                | ObjectKind::Patio
                | ObjectKind::FrontLawn
                | ObjectKind::BackLawn
                | ObjectKind::SideLawn
                | ObjectKind::FlowerBed
        )
    }
}

/// One entry of the object table.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ObjectInfo {
    /// What it is.
    pub kind: ObjectKind,
    /// The lot it stands on (`None` for roads, street trees, street cars).
    pub lot: Option<LotId>,
    /// Its position in its list in the scene (a lot's `cars[i]`, the
    /// street's `street_trees[i]`), for trees, bushes, cars and fences.
    #[serde(default)]
    pub index: Option<u32>,
}

impl ObjectInfo {
    /// Where the scene file holds this object, e.g. `lots[1].cars[1]` or
    /// `street_trees[3]`; `None` for objects the scene does not list one by
    /// one (ground, walls, roofs).
    pub fn scene_path(&self) -> Option<String> {
        let list = match self.kind {
            ObjectKind::Tree => "trees",
            ObjectKind::Bush => "bushes",
            ObjectKind::Car => "cars",
            ObjectKind::Fence => "fences",
            _ => return self.lot.map(|l| format!("lots[{l}].house")),
        };
        let i = self.index?;
        Some(match self.lot {
            Some(l) => format!("lots[{l}].{list}[{i}]"),
            None => format!("street_{list}[{i}]"),
        })
    }

    /// What it is and where the scene holds it, for messages: `car
    /// (lots[1].cars[1])`.
    pub fn describe(&self) -> String {
        let kind = self.kind.name();
        match self.scene_path() {
            Some(p) => format!("{kind} ({p})"),
            None => kind.to_string(),
        }
    }
}

/// Everything the renderer needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WorldGeometry {
    /// Solid primitives.
    pub primitives: Vec<Primitive>,
    /// Flat ground regions.
    pub ground: Vec<GroundPatch>,
    /// Ground where no patch applies.
    pub base_ground: Surface,
    /// Sun and sky.
    pub lighting: Lighting,
    /// Object table, indexed by [`ObjectId`].
    pub objects: Vec<ObjectInfo>,
}

/// Sun and sky for one scene: per-scene variation is part of what makes
/// segmentation a real problem.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Lighting {
    /// Sun azimuth, counter-clockwise from east (rad).
    pub sun_azimuth_rad: f32,
    /// Sun elevation above the horizon (rad); low sun, long shadows.
    pub sun_elevation_rad: f32,
    /// Direct sunlight intensity (linear, ~1).
    pub sun_intensity: f32,
    /// Sun colour (linear RGB multiplier).
    pub sun_color: [f32; 3],
    /// Sky (ambient) light intensity (linear, ~0.3).
    pub ambient_intensity: f32,
    /// Sky colour (linear RGB multiplier).
    pub sky_color: [f32; 3],
    /// Camera exposure multiplier.
    pub exposure: f32,
}

impl Lighting {
    /// Unit vector from the ground toward the sun.
    pub fn to_sun(&self) -> Vec3 {
        let (se, ce) = self.sun_elevation_rad.sin_cos();
        let (sa, ca) = self.sun_azimuth_rad.sin_cos();
        Vec3::new(ce * ca, ce * sa, se)
    }
}

impl Default for Lighting {
    fn default() -> Self {
        Self {
            sun_azimuth_rad: 2.3,
            sun_elevation_rad: 50f32.to_radians(),
            sun_intensity: 1.0,
            sun_color: [1.0, 0.97, 0.9],
            ambient_intensity: 0.35,
            sky_color: [0.85, 0.9, 1.0],
            exposure: 1.0,
        }
    }
}
