//! What a generated lot looks like, in a line: for the paper-20 table and the
//! suite-coverage test. Everything is read back from the scene (not from the
//! generator's internals), so it also describes hand-written scene files.

use glam::Vec2;
use serde::{Deserialize, Serialize};

use super::{GeneratorParams, PAPER_20, generate};
use crate::geometry::LotId;
use crate::world::{DoorPlacement, Footprint, Region, RoofKind, Scene};

/// How much stands in front of the house.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FrontClutter {
    /// No tree and no car in front of the house.
    Open,
    /// A car or a tree, not both.
    Some,
    /// Trees and a car.
    Cluttered,
}

/// One lot in a line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LotSummary {
    /// `rectangle`, `L` or `polygon`.
    pub shape: String,
    /// Roof shape.
    pub roof: RoofKind,
    /// Front-door placement.
    pub placement: Option<DoorPlacement>,
    /// Clutter class.
    pub clutter: FrontClutter,
    /// Trees whose trunk stands in the front yard or on front paving.
    pub front_trees: usize,
    /// Cars on the lot's front paving.
    pub front_cars: usize,
    /// Bushes in front of the front facade line.
    pub front_bushes: usize,
    /// Compass direction the front faces (E, NE, N, ...).
    pub facing: String,
    /// Facing angle (deg CCW from east, 0..360).
    pub facing_deg: f32,
    /// Lot width x depth (m) along the house axes (side x front).
    pub lot_size_m: (f32, f32),
    /// House + garage box (m): side x front extents.
    pub house_size_m: (f32, f32),
    /// Wall height (m).
    pub wall_height_m: f32,
}

fn compass(deg: f32) -> &'static str {
    const NAMES: [&str; 8] = ["E", "NE", "N", "NW", "W", "SW", "S", "SE"];
    let i = ((deg / 45.0).round() as i64).rem_euclid(8) as usize;
    NAMES[i]
}

fn is_front(scene: &Scene, lot: LotId, p: Vec2) -> bool {
    let hit = scene.region_at(p);
    hit.lot == Some(lot) && matches!(hit.region, Region::FrontYard | Region::FrontPaved)
}

/// Summarises a lot (`None` if the lot does not exist).
pub fn summarize(scene: &Scene, lot: LotId) -> Option<LotSummary> {
    let l = scene.lots.get(lot as usize)?;
    let h = &l.house;
    let shape = match &h.footprint {
        Footprint::Wings { wings } if wings.len() == 1 => "rectangle",
        Footprint::Wings { .. } => "L",
        Footprint::Polygon { .. } => "polygon",
    };
    let front_trees = l
        .trees
        .iter()
        .filter(|t| is_front(scene, lot, t.position))
        .count();
    let front_cars = l
        .cars
        .iter()
        .filter(|c| is_front(scene, lot, c.position))
        .count();
    let f = h.front_dir();
    let front_t = h
        .body_parts()
        .iter()
        .flat_map(|p| p.polygon.clone())
        .map(|v| v.dot(f))
        .fold(f32::NEG_INFINITY, f32::max);
    let front_bushes = l
        .bushes
        .iter()
        .filter(|b| b.position.dot(f) > front_t)
        .count();
    let clutter = match (front_trees > 0, front_cars > 0) {
        (false, false) => FrontClutter::Open,
        (true, true) => FrontClutter::Cluttered,
        _ => FrontClutter::Some,
    };
    let facing_deg = h.facing_rad.to_degrees().rem_euclid(360.0);
    let (s, _) = (h.side_dir(), 0);
    let extent = |pts: &[Vec2], axis: Vec2| {
        let (lo, hi) = pts
            .iter()
            .map(|v| v.dot(axis))
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), t| {
                (a.min(t), b.max(t))
            });
        hi - lo
    };
    let half = scene.house_half_size(lot).unwrap_or(Vec2::ZERO);
    Some(LotSummary {
        shape: shape.to_string(),
        roof: h.roof.kind,
        placement: h
            .doors
            .iter()
            .find(|d| d.kind == crate::world::DoorKind::Front)
            .and_then(|d| d.placement),
        clutter,
        front_trees,
        front_cars,
        front_bushes,
        facing: compass(facing_deg).to_string(),
        facing_deg,
        lot_size_m: (extent(&l.boundary, s), extent(&l.boundary, f)),
        house_size_m: (2.0 * half.y, 2.0 * half.x),
        wall_height_m: h.wall_height_m,
    })
}

/// The paper-20 table in Markdown: one row per seed of [`PAPER_20`], for the
/// recipient's lot.
pub fn paper20_table() -> String {
    let params = GeneratorParams::default();
    let mut out = String::from(
        "| seed | footprint | roof | front door | front clutter (trees/cars/bushes) | front faces | lot w x d (m) | house w x d (m) | walls (m) |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    for seed in PAPER_20 {
        let scene = generate(seed, &params);
        let Some(s) = summarize(&scene, scene.recipient()) else {
            continue;
        };
        let roof = match s.roof {
            RoofKind::Gable => "gable",
            RoofKind::Hip => "hip",
            RoofKind::Flat => "flat",
        };
        let clutter = match s.clutter {
            FrontClutter::Open => "open",
            FrontClutter::Some => "some",
            FrontClutter::Cluttered => "cluttered",
        };
        out.push_str(&format!(
            "| {seed} | {} | {roof} | {} | {clutter} ({}/{}/{}) | {} ({:.0} deg) | {:.1} x {:.1} | {:.1} x {:.1} | {:.1} |\n",
            s.shape,
            s.placement.map_or("none", |p| p.name()),
            s.front_trees,
            s.front_cars,
            s.front_bushes,
            s.facing,
            s.facing_deg,
            s.lot_size_m.0,
            s.lot_size_m.1,
            s.house_size_m.0,
            s.house_size_m.1,
            s.wall_height_m,
        ));
    }
    out
}
