//! Scene validation: everything serde cannot check (sizes, finiteness,
//! polygons, overlaps, doors on walls). The first problem found is reported
//! with its field path and value.

use std::fmt::Display;

use glam::Vec2;

use super::error::SceneError;
use super::model::{DoorKind, Footprint, House, Lot, Roof, Scene, Street, Tree};
use super::plane::{is_simple, point_in_polygon, polygons_overlap};
use super::query::wall_at;

/// Source name used for scenes validated in memory.
pub const IN_MEMORY: &str = "<scene>";

/// Steepest roof pitch accepted (deg).
pub const MAX_ROOF_PITCH_DEG: f32 = 75.0;
/// Largest roof overhang accepted (m).
pub const MAX_OVERHANG_M: f32 = 3.0;
/// Tallest wall accepted (m).
pub const MAX_WALL_HEIGHT_M: f32 = 40.0;
/// Deepest door recess accepted (m).
pub const MAX_RECESS_M: f32 = 3.0;
/// Houses of different lots may touch up to this much before they overlap (m).
pub const OVERLAP_TOLERANCE_M: f32 = 0.01;
/// Most vertices a polygon may have (simplicity checks are quadratic).
pub const MAX_POLYGON_VERTICES: usize = 2048;
/// Most lobes a canopy may have.
pub const MAX_CANOPY_LOBES: u8 = 3;

type Result<T = ()> = std::result::Result<T, SceneError>;

fn bad(path: impl Into<String>, value: impl Display, problem: impl Into<String>) -> SceneError {
    SceneError::Invalid {
        file: IN_MEMORY.to_string(),
        path: path.into(),
        value: value.to_string(),
        problem: problem.into(),
    }
}

fn finite(path: &str, v: f32) -> Result {
    if v.is_finite() {
        Ok(())
    } else {
        Err(bad(
            path,
            v,
            "must be a finite number (32-bit: magnitude below 3.4e38)",
        ))
    }
}

fn positive(path: &str, v: f32) -> Result {
    finite(path, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(bad(path, v, "must be greater than zero"))
    }
}

fn non_negative(path: &str, v: f32) -> Result {
    finite(path, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(bad(path, v, "must not be negative"))
    }
}

fn at_most(path: &str, v: f32, max: f32) -> Result {
    if v <= max {
        Ok(())
    } else {
        Err(bad(path, v, format!("must be at most {max}")))
    }
}

fn point(path: &str, p: Vec2) -> Result {
    if p.is_finite() {
        Ok(())
    } else {
        Err(bad(
            path,
            format!("[{}, {}]", p.x, p.y),
            "must be finite coordinates",
        ))
    }
}

fn color(path: &str, c: Option<[f32; 3]>) -> Result {
    if let Some(c) = c
        && !c.iter().all(|x| x.is_finite() && (0.0..=1.0).contains(x))
    {
        return Err(bad(
            path,
            format!("{c:?}"),
            "colour channels must be in 0..1",
        ));
    }
    Ok(())
}

fn polygon(path: &str, pts: &[Vec2]) -> Result {
    if pts.len() > MAX_POLYGON_VERTICES {
        return Err(bad(
            path,
            format!("{} points", pts.len()),
            format!("has more than {MAX_POLYGON_VERTICES} points: simplify the outline"),
        ));
    }
    for (i, p) in pts.iter().enumerate() {
        point(&format!("{path}[{i}]"), *p)?;
    }
    if !is_simple(pts) {
        return Err(bad(
            path,
            format!("{} points", pts.len()),
            "must be a simple polygon: at least 3 distinct points, non-zero area, no crossing edges",
        ));
    }
    Ok(())
}

fn roof(path: &str, r: &Roof) -> Result {
    let pitch = format!("{path}.pitch_deg");
    non_negative(&pitch, r.pitch_deg)?;
    at_most(&pitch, r.pitch_deg, MAX_ROOF_PITCH_DEG)?;
    let over = format!("{path}.overhang_m");
    non_negative(&over, r.overhang_m)?;
    at_most(&over, r.overhang_m, MAX_OVERHANG_M)?;
    color(&format!("{path}.color"), r.color)
}

fn street(path: &str, s: &Street) -> Result {
    if s.centerline.len() < 2 {
        return Err(bad(
            format!("{path}.centerline"),
            format!("{} points", s.centerline.len()),
            "a street needs at least two centre-line points",
        ));
    }
    for (i, p) in s.centerline.iter().enumerate() {
        point(&format!("{path}.centerline[{i}]"), *p)?;
    }
    positive(&format!("{path}.road_width_m"), s.road_width_m)?;
    non_negative(&format!("{path}.verge_width_m"), s.verge_width_m)?;
    non_negative(&format!("{path}.sidewalk_width_m"), s.sidewalk_width_m)
}

fn tree(path: &str, t: &Tree) -> Result {
    point(&format!("{path}.position"), t.position)?;
    positive(&format!("{path}.trunk_radius_m"), t.trunk_radius_m)?;
    positive(&format!("{path}.canopy_radius_m"), t.canopy_radius_m)?;
    non_negative(&format!("{path}.canopy_base_m"), t.canopy_base_m)?;
    positive(&format!("{path}.height_m"), t.height_m)?;
    if t.canopy_base_m >= t.height_m {
        return Err(bad(
            format!("{path}.canopy_base_m"),
            t.canopy_base_m,
            format!("must be below the tree's height_m ({})", t.height_m),
        ));
    }
    if t.lobes == 0 || t.lobes > MAX_CANOPY_LOBES {
        return Err(bad(format!("{path}.lobes"), t.lobes, "must be 1, 2 or 3"));
    }
    Ok(())
}

fn house(path: &str, h: &House) -> Result {
    finite(&format!("{path}.facing_rad"), h.facing_rad)?;
    match &h.footprint {
        Footprint::Wings { wings } => {
            if wings.is_empty() {
                return Err(bad(
                    format!("{path}.footprint.wings"),
                    "[]",
                    "a house needs at least one wing",
                ));
            }
            for (i, w) in wings.iter().enumerate() {
                let wp = format!("{path}.footprint.wings[{i}]");
                point(&format!("{wp}.center"), w.center)?;
                positive(&format!("{wp}.half_depth_m"), w.half_depth_m)?;
                positive(&format!("{wp}.half_width_m"), w.half_width_m)?;
            }
        }
        Footprint::Polygon { points } => polygon(&format!("{path}.footprint.points"), points)?,
    }
    let wh = format!("{path}.wall_height_m");
    positive(&wh, h.wall_height_m)?;
    at_most(&wh, h.wall_height_m, MAX_WALL_HEIGHT_M)?;
    roof(&format!("{path}.roof"), &h.roof)?;
    color(&format!("{path}.wall_color"), h.wall_color)?;
    if let Some(g) = &h.garage {
        let gp = format!("{path}.garage");
        point(&format!("{gp}.center"), g.center)?;
        positive(&format!("{gp}.half_depth_m"), g.half_depth_m)?;
        positive(&format!("{gp}.half_width_m"), g.half_width_m)?;
        let gh = format!("{gp}.wall_height_m");
        positive(&gh, g.wall_height_m)?;
        at_most(&gh, g.wall_height_m, MAX_WALL_HEIGHT_M)?;
        roof(&format!("{gp}.roof"), &g.roof)?;
    }
    if let Some(p) = &h.porch {
        let pp = format!("{path}.porch");
        point(&format!("{pp}.center"), p.center)?;
        positive(&format!("{pp}.half_depth_m"), p.half_depth_m)?;
        positive(&format!("{pp}.half_width_m"), p.half_width_m)?;
        positive(&format!("{pp}.roof_height_m"), p.roof_height_m)?;
    }
    let mut fronts = 0;
    for (i, d) in h.doors.iter().enumerate() {
        let dp = format!("{path}.doors[{i}]");
        point(&format!("{dp}.position"), d.position)?;
        positive(&format!("{dp}.width_m"), d.width_m)?;
        positive(&format!("{dp}.height_m"), d.height_m)?;
        let rp = format!("{dp}.recess_m");
        non_negative(&rp, d.recess_m)?;
        at_most(&rp, d.recess_m, MAX_RECESS_M)?;
        color(&format!("{dp}.color"), d.color)?;
        let wall = on_wall(&format!("{dp}.position"), h, d.position, d.width_m)?;
        at_most(&format!("{dp}.height_m"), d.height_m, wall.wall_height_m)?;
        if d.kind == DoorKind::Front {
            fronts += 1;
            if fronts > 1 {
                return Err(bad(
                    format!("{dp}.kind"),
                    "front",
                    "a house has at most one front door; make the others back doors",
                ));
            }
        }
    }
    for (i, w) in h.windows.iter().enumerate() {
        let wp = format!("{path}.windows[{i}]");
        point(&format!("{wp}.position"), w.position)?;
        non_negative(&format!("{wp}.sill_m"), w.sill_m)?;
        positive(&format!("{wp}.width_m"), w.width_m)?;
        positive(&format!("{wp}.height_m"), w.height_m)?;
        let wall = on_wall(&format!("{wp}.position"), h, w.position, w.width_m)?;
        at_most(
            &format!("{wp}.height_m"),
            w.sill_m + w.height_m,
            wall.wall_height_m,
        )
        .map_err(|_| {
            bad(
                format!("{wp}.height_m"),
                w.height_m,
                format!(
                    "sill_m + height_m must fit below the wall's {} m",
                    wall.wall_height_m
                ),
            )
        })?;
    }
    Ok(())
}

/// The wall under `p`, or an error saying the opening is not on a wall.
fn on_wall(path: &str, h: &House, p: Vec2, width_m: f32) -> Result<super::query::WallHit> {
    let Some(wall) = wall_at(h, p) else {
        return Err(bad(
            path,
            format!("[{}, {}]", p.x, p.y),
            "is not on an outside wall of the house or garage: put the position on a wall line",
        ));
    };
    // Both ends must be on an outside wall facing the same way (collinear
    // walls of two wings count as one facade).
    let half = 0.5 * width_m;
    let fits = [p - wall.along * half, p + wall.along * half]
        .iter()
        .all(|e| wall_at(h, *e).is_some_and(|w| w.normal.dot(wall.normal) > 0.99));
    if !fits {
        let (a, b) = wall.ends;
        return Err(bad(
            path,
            format!("[{}, {}]", p.x, p.y),
            format!(
                "an opening {width_m} m wide does not fit on its {:.2} m wall: move it or make it narrower",
                a.distance(b)
            ),
        ));
    }
    Ok(wall)
}

fn lot(path: &str, l: &Lot) -> Result {
    polygon(&format!("{path}.boundary"), &l.boundary)?;
    house(&format!("{path}.house"), &l.house)?;
    let inside = l
        .house
        .footprint_polygons()
        .first()
        .map(|p| point_in_polygon(super::plane::centroid(p), &l.boundary));
    if inside == Some(false) {
        return Err(bad(
            format!("{path}.house.footprint"),
            "outside",
            "the house must stand on its lot (its centre is outside the lot boundary)",
        ));
    }
    for (i, a) in l.paved.iter().enumerate() {
        polygon(&format!("{path}.paved[{i}].polygon"), &a.polygon)?;
    }
    for (i, b) in l.flower_beds.iter().enumerate() {
        polygon(&format!("{path}.flower_beds[{i}].polygon"), &b.polygon)?;
    }
    for (i, t) in l.trees.iter().enumerate() {
        tree(&format!("{path}.trees[{i}]"), t)?;
    }
    for (i, b) in l.bushes.iter().enumerate() {
        let bp = format!("{path}.bushes[{i}]");
        point(&format!("{bp}.position"), b.position)?;
        positive(&format!("{bp}.radius_m"), b.radius_m)?;
        positive(&format!("{bp}.height_m"), b.height_m)?;
    }
    for (i, c) in l.cars.iter().enumerate() {
        car(&format!("{path}.cars[{i}]"), c)?;
    }
    for (i, f) in l.fences.iter().enumerate() {
        let fp = format!("{path}.fences[{i}]");
        if f.points.len() < 2 {
            return Err(bad(
                format!("{fp}.points"),
                format!("{} points", f.points.len()),
                "a fence needs at least two points",
            ));
        }
        for (j, p) in f.points.iter().enumerate() {
            point(&format!("{fp}.points[{j}]"), *p)?;
        }
        positive(&format!("{fp}.height_m"), f.height_m)?;
    }
    Ok(())
}

fn car(path: &str, c: &super::model::Car) -> Result {
    point(&format!("{path}.position"), c.position)?;
    finite(&format!("{path}.heading_rad"), c.heading_rad)?;
    positive(&format!("{path}.length_m"), c.length_m)?;
    positive(&format!("{path}.width_m"), c.width_m)?;
    positive(&format!("{path}.height_m"), c.height_m)?;
    color(&format!("{path}.color"), c.color)
}

/// Validates a scene (see [`Scene::validate`]).
pub fn validate(scene: &Scene) -> Result {
    let l = &scene.lighting;
    for (name, v) in [
        ("sun_azimuth_rad", l.sun_azimuth_rad),
        ("sun_intensity", l.sun_intensity),
        ("ambient_intensity", l.ambient_intensity),
    ] {
        finite(&format!("lighting.{name}"), v)?;
    }
    non_negative("lighting.sun_intensity", l.sun_intensity)?;
    non_negative("lighting.ambient_intensity", l.ambient_intensity)?;
    positive("lighting.exposure", l.exposure)?;
    positive("lighting.sun_elevation_rad", l.sun_elevation_rad)?;
    at_most(
        "lighting.sun_elevation_rad",
        l.sun_elevation_rad,
        std::f32::consts::FRAC_PI_2,
    )?;
    for (name, c) in [("sun_color", l.sun_color), ("sky_color", l.sky_color)] {
        if !c.iter().all(|x| x.is_finite() && *x >= 0.0) {
            return Err(bad(
                format!("lighting.{name}"),
                format!("{c:?}"),
                "colour multipliers must be finite and not negative",
            ));
        }
    }
    for (i, s) in scene.streets.iter().enumerate() {
        street(&format!("streets[{i}]"), s)?;
    }
    for (i, t) in scene.street_trees.iter().enumerate() {
        tree(&format!("street_trees[{i}]"), t)?;
    }
    for (i, c) in scene.street_cars.iter().enumerate() {
        car(&format!("street_cars[{i}]"), c)?;
    }
    if scene.lots.is_empty() {
        return Err(bad("lots", "[]", "a scene needs at least one lot"));
    }
    for (i, l) in scene.lots.iter().enumerate() {
        lot(&format!("lots[{i}]"), l)?;
    }
    if scene.recipient as usize >= scene.lots.len() {
        return Err(bad(
            "recipient",
            scene.recipient,
            format!(
                "is out of range: the scene has {} lots (valid: 0..={})",
                scene.lots.len(),
                scene.lots.len() - 1
            ),
        ));
    }
    let parts: Vec<Vec<Vec<Vec2>>> = scene
        .lots
        .iter()
        .map(|l| {
            l.house
                .body_parts()
                .into_iter()
                .map(|p| p.polygon)
                .collect()
        })
        .collect();
    // Bounding boxes first: OSM scenes can hold hundreds of lots.
    let boxes: Vec<(Vec2, Vec2)> = parts
        .iter()
        .map(|ps| {
            ps.iter().flatten().fold(
                (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)),
                |(lo, hi), p| (lo.min(*p), hi.max(*p)),
            )
        })
        .collect();
    for i in 0..parts.len() {
        for j in (i + 1)..parts.len() {
            let (a, b) = (boxes[i], boxes[j]);
            if a.1.x < b.0.x || b.1.x < a.0.x || a.1.y < b.0.y || b.1.y < a.0.y {
                continue;
            }
            let hit = parts[i].iter().any(|a| {
                parts[j]
                    .iter()
                    .any(|b| polygons_overlap(a, b, OVERLAP_TOLERANCE_M))
            });
            if hit {
                return Err(bad(
                    format!("lots[{j}].house.footprint"),
                    format!("overlaps lots[{i}].house"),
                    "houses of different lots must not overlap: move or shrink one",
                ));
            }
        }
    }
    let r = scene.recipient as usize;
    let has_front = scene
        .lots
        .get(r)
        .is_some_and(|l| l.house.doors.iter().any(|d| d.kind == DoorKind::Front));
    if !has_front {
        return Err(bad(
            format!("lots[{r}].house.doors"),
            "no front door",
            "the recipient's house needs a door of kind \"front\"",
        ));
    }
    Ok(())
}
