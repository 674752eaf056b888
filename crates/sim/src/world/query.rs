//! Ground-truth queries on a scene: which region a point is in, where the
//! doors and the drop point are, the house's frame, and how far a point is
//! from the nearest obstacle. The scoring (`EVALUATION.md`) is defined on
//! these, so each is kept simple enough to check by hand.

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use super::model::{DoorKind, DoorPlacement, FENCE_THICKNESS_M, House, Scene};
use super::plane::{
    dist_point_polygon, dist_point_polyline, dist_point_segment, offset_polygon,
    outward_normal_ccw, point_in_polygon,
};
use crate::geometry::LotId;

/// Distance from the front door's centre to the drop point along the door's
/// outward normal (m, EVALUATION.md: "drop point 1 m in front of the door").
pub const DROP_POINT_OFFSET_M: f32 = 1.0;

/// Most a door or window position may be off its wall line (m).
pub const ON_WALL_TOLERANCE_M: f32 = 0.1;

/// Probe distance used to tell the outside of a wall from the inside (m).
const WALL_SIDE_PROBE_M: f32 = 0.05;

/// A ground-truth region of the ground plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Region {
    /// Roadway (curb to curb).
    Road,
    /// Public sidewalk.
    Sidewalk,
    /// Driveway, walkway or porch slab on a lot.
    FrontPaved,
    /// Lot grass in front of the house's front facade line.
    FrontYard,
    /// Lot grass behind the house's back facade line.
    BackYard,
    /// Lot grass between the front and back facade lines.
    SideYard,
    /// Inside the house or garage footprint (walls, not roof overhang).
    House,
    /// Anything else: verges, flower beds, off-lot ground.
    Other,
}

/// The answer of [`Scene::region_at`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct RegionHit {
    /// The lot the point is on, if any.
    pub lot: Option<LotId>,
    /// The region.
    pub region: Region,
}

/// A door as the scoring sees it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DoorInfo {
    /// Which door.
    pub kind: DoorKind,
    /// Centre of the door leaf (recess applied), world, z = half its height.
    pub center: Vec3,
    /// Unit outward normal of its wall (horizontal).
    pub outward_normal: Vec3,
    /// Width (m).
    pub width_m: f32,
    /// Height (m).
    pub height_m: f32,
    /// Visibility case (front doors).
    pub placement: Option<DoorPlacement>,
}

/// The wall a point lies on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallHit {
    /// Unit outward normal.
    pub normal: Vec2,
    /// Unit direction along the wall.
    pub along: Vec2,
    /// Wall start and end.
    pub ends: (Vec2, Vec2),
    /// Height of the wall (m).
    pub wall_height_m: f32,
    /// Whether the wall belongs to the garage.
    pub is_garage: bool,
}

/// The outside wall of `house` that `p` lies on (within
/// [`ON_WALL_TOLERANCE_M`]), if any. A wall is outside when a point just
/// beyond it is in no part of the house.
pub fn wall_at(house: &House, p: Vec2) -> Option<WallHit> {
    let parts = house.body_parts();
    let mut best: Option<(f32, WallHit)> = None;
    for part in &parts {
        let poly = &part.polygon;
        let n = poly.len();
        for i in 0..n {
            let (a, b) = (poly[i], poly[(i + 1) % n]);
            let d = dist_point_segment(p, a, b);
            if d > ON_WALL_TOLERANCE_M || best.is_some_and(|(bd, _)| bd <= d) {
                continue;
            }
            let normal = outward_normal_ccw(a, b);
            let outside = p + normal * WALL_SIDE_PROBE_M;
            let inside = p - normal * WALL_SIDE_PROBE_M;
            let out_clear = parts.iter().all(|q| !point_in_polygon(outside, &q.polygon));
            if out_clear && point_in_polygon(inside, poly) {
                best = Some((
                    d,
                    WallHit {
                        normal,
                        along: (b - a).normalize_or_zero(),
                        ends: (a, b),
                        wall_height_m: part.wall_height_m,
                        is_garage: part.is_garage,
                    },
                ));
            }
        }
    }
    best.map(|(_, w)| w)
}

/// What an obstacle footprint belongs to (for reports: which kind of thing a
/// release came closest to).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ObstacleKind {
    /// A house body or garage, its walls grown by the roof's overhang.
    Roof,
    /// A porch roof.
    Porch,
    /// A tree (canopy or trunk, whichever is wider).
    Tree,
    /// A bush or flower-bed plant.
    Bush,
    /// A car, on a lot or the street.
    Car,
    /// A fence.
    Fence,
}

impl ObstacleKind {
    /// Lower-case name, as serialized.
    pub fn name(self) -> &'static str {
        match self {
            ObstacleKind::Roof => "roof",
            ObstacleKind::Porch => "porch",
            ObstacleKind::Tree => "tree",
            ObstacleKind::Bush => "bush",
            ObstacleKind::Car => "car",
            ObstacleKind::Fence => "fence",
        }
    }
}

/// A 2D obstacle footprint (what [`Scene::obstacle_clearance_2d`] measures to).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum ObstacleFootprint {
    /// A polygon (house roof outline incl. overhang, garage, porch roof, car).
    Polygon(Vec<Vec2>),
    /// A disc (tree canopy, bush).
    Disc {
        /// Centre.
        center: Vec2,
        /// Radius (m).
        radius_m: f32,
    },
    /// A thick polyline (fence).
    Polyline {
        /// Points.
        points: Vec<Vec2>,
        /// Half thickness (m).
        half_thickness_m: f32,
    },
}

impl ObstacleFootprint {
    /// Horizontal distance from `p` (0 inside).
    pub fn distance(&self, p: Vec2) -> f32 {
        match self {
            ObstacleFootprint::Polygon(poly) => dist_point_polygon(p, poly),
            ObstacleFootprint::Disc { center, radius_m } => {
                (p.distance(*center) - radius_m).max(0.0)
            }
            ObstacleFootprint::Polyline {
                points,
                half_thickness_m,
            } => (dist_point_polyline(p, points) - half_thickness_m).max(0.0),
        }
    }
}

impl Scene {
    /// The recipient's lot.
    pub fn recipient(&self) -> LotId {
        self.recipient
    }

    fn house(&self, lot: LotId) -> Option<&House> {
        self.lots.get(lot as usize).map(|l| &l.house)
    }

    /// The ground-truth region of world point `p` (see [`Region`]). Streets
    /// take precedence over lots; on a lot: house footprint, then paved areas
    /// and the porch slab, then flower beds, then grass split by the house's
    /// front and back facade lines (the extreme extents of the house and
    /// garage along the front axis).
    pub fn region_at(&self, p: Vec2) -> RegionHit {
        for s in &self.streets {
            let d = dist_point_polyline(p, &s.centerline);
            let half_road = 0.5 * s.road_width_m;
            let region = if d <= half_road {
                Some(Region::Road)
            } else if d <= half_road + s.verge_width_m {
                Some(Region::Other)
            } else if d <= half_road + s.verge_width_m + s.sidewalk_width_m {
                Some(Region::Sidewalk)
            } else {
                None
            };
            if let Some(region) = region {
                return RegionHit { lot: None, region };
            }
        }
        for (i, lot) in self.lots.iter().enumerate() {
            if !point_in_polygon(p, &lot.boundary) {
                continue;
            }
            let id = Some(i as LotId);
            let house = &lot.house;
            let parts = house.body_parts();
            let hit = |region| RegionHit { lot: id, region };
            if parts.iter().any(|q| point_in_polygon(p, &q.polygon)) {
                return hit(Region::House);
            }
            let on_porch = house
                .porch_polygon()
                .is_some_and(|q| point_in_polygon(p, &q));
            if on_porch || lot.paved.iter().any(|a| point_in_polygon(p, &a.polygon)) {
                return hit(Region::FrontPaved);
            }
            if lot
                .flower_beds
                .iter()
                .any(|b| point_in_polygon(p, &b.polygon))
            {
                return hit(Region::Other);
            }
            let f = house.front_dir();
            let (t_back, t_front) = parts
                .iter()
                .flat_map(|q| q.polygon.iter())
                .map(|v| v.dot(f))
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), t| {
                    (lo.min(t), hi.max(t))
                });
            let t = p.dot(f);
            return hit(if t > t_front {
                Region::FrontYard
            } else if t < t_back {
                Region::BackYard
            } else {
                Region::SideYard
            });
        }
        RegionHit {
            lot: None,
            region: Region::Other,
        }
    }

    /// Every door of the lot's house (front, garage, back), with the centre
    /// moved into its recess and the outward normal of its wall. Doors not on
    /// a wall (only possible in an unvalidated scene) are left out.
    pub fn doors(&self, lot: LotId) -> Vec<DoorInfo> {
        let Some(house) = self.house(lot) else {
            return Vec::new();
        };
        house
            .doors
            .iter()
            .filter_map(|d| {
                let wall = wall_at(house, d.position)?;
                let c = d.position - wall.normal * d.recess_m;
                Some(DoorInfo {
                    kind: d.kind,
                    center: c.extend(0.5 * d.height_m),
                    outward_normal: wall.normal.extend(0.0),
                    width_m: d.width_m,
                    height_m: d.height_m,
                    placement: d.placement,
                })
            })
            .collect()
    }

    /// The lot's front door.
    pub fn front_door(&self, lot: LotId) -> Option<DoorInfo> {
        self.doors(lot)
            .into_iter()
            .find(|d| d.kind == DoorKind::Front)
    }

    /// The true drop point: front door centre + [`DROP_POINT_OFFSET_M`] along
    /// its outward normal, on the ground (z = 0).
    pub fn drop_point(&self, lot: LotId) -> Option<Vec3> {
        let d = self.front_door(lot)?;
        let p = d.center.truncate() + d.outward_normal.truncate() * DROP_POINT_OFFSET_M;
        Some(p.extend(0.0))
    }

    fn house_box(&self, lot: LotId) -> Option<(Vec2, Vec2)> {
        let house = self.house(lot)?;
        let (f, s) = (house.front_dir(), house.side_dir());
        let mut lo = Vec2::splat(f32::INFINITY);
        let mut hi = Vec2::splat(f32::NEG_INFINITY);
        for part in house.body_parts() {
            for v in part.polygon {
                let q = Vec2::new(v.dot(f), v.dot(s));
                lo = lo.min(q);
                hi = hi.max(q);
            }
        }
        if !lo.is_finite() || !hi.is_finite() {
            return None;
        }
        Some((lo, hi))
    }

    /// Centre of the house's bounding box on its own axes (living part and
    /// garage, walls not overhang), world xy.
    pub fn house_center(&self, lot: LotId) -> Option<Vec2> {
        let house = self.house(lot)?;
        let (lo, hi) = self.house_box(lot)?;
        let m = 0.5 * (lo + hi);
        Some(house.front_dir() * m.x + house.side_dir() * m.y)
    }

    /// Half extents of that box: `x` along the front axis, `y` along the side
    /// axis (the order of [`Scene::house_axes`]).
    pub fn house_half_size(&self, lot: LotId) -> Option<Vec2> {
        let (lo, hi) = self.house_box(lot)?;
        Some(0.5 * (hi - lo))
    }

    /// (unit front direction toward the street, unit side direction).
    pub fn house_axes(&self, lot: LotId) -> Option<(Vec2, Vec2)> {
        let house = self.house(lot)?;
        Some((house.front_dir(), house.side_dir()))
    }

    /// Footprints of everything that stands above the ground: every house's
    /// roof outline (walls grown by the roof overhang) and garage, porch
    /// roofs, tree canopies, bushes, cars and fences, on lots and the street.
    pub fn obstacle_footprints(&self) -> Vec<ObstacleFootprint> {
        self.labelled_obstacle_footprints()
            .into_iter()
            .map(|(_, f)| f)
            .collect()
    }

    /// [`Scene::obstacle_footprints`], each with what it belongs to.
    pub fn labelled_obstacle_footprints(&self) -> Vec<(ObstacleKind, ObstacleFootprint)> {
        let mut out = Vec::new();
        let trees = self
            .street_trees
            .iter()
            .chain(self.lots.iter().flat_map(|l| l.trees.iter()));
        for t in trees {
            out.push((
                ObstacleKind::Tree,
                ObstacleFootprint::Disc {
                    center: t.position,
                    radius_m: t.canopy_radius_m.max(t.trunk_radius_m),
                },
            ));
        }
        let cars = self
            .street_cars
            .iter()
            .chain(self.lots.iter().flat_map(|l| l.cars.iter()));
        for c in cars {
            out.push((ObstacleKind::Car, ObstacleFootprint::Polygon(c.polygon())));
        }
        for lot in &self.lots {
            for part in lot.house.body_parts() {
                out.push((
                    ObstacleKind::Roof,
                    ObstacleFootprint::Polygon(offset_polygon(&part.polygon, part.roof.overhang_m)),
                ));
            }
            if let Some(p) = lot.house.porch_polygon() {
                out.push((
                    ObstacleKind::Porch,
                    ObstacleFootprint::Polygon(offset_polygon(
                        &p,
                        super::build::PORCH_ROOF_OVERHANG_M,
                    )),
                ));
            }
            for b in &lot.bushes {
                out.push((
                    ObstacleKind::Bush,
                    ObstacleFootprint::Disc {
                        center: b.position,
                        radius_m: b.radius_m,
                    },
                ));
            }
            for f in &lot.fences {
                out.push((
                    ObstacleKind::Fence,
                    ObstacleFootprint::Polyline {
                        points: f.points.clone(),
                        half_thickness_m: 0.5 * FENCE_THICKNESS_M,
                    },
                ));
            }
        }
        out
    }

    /// The obstacle footprint nearest `p` horizontally: what it belongs to
    /// and how far (m, 0 inside). `None` in an empty scene.
    pub fn nearest_obstacle(&self, p: Vec2) -> Option<(ObstacleKind, f32)> {
        self.labelled_obstacle_footprints()
            .iter()
            .map(|(k, o)| (*k, o.distance(p)))
            .min_by(|a, b| a.1.total_cmp(&b.1))
    }

    /// Horizontal distance from `p` to the nearest obstacle footprint (0
    /// inside one; `f32::INFINITY` in an empty scene).
    pub fn obstacle_clearance_2d(&self, p: Vec2) -> f32 {
        self.obstacle_footprints()
            .iter()
            .map(|o| o.distance(p))
            .fold(f32::INFINITY, f32::min)
    }
}
