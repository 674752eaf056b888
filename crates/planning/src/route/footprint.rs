//! The chosen roof's footprint in world (x, y), and its outline offset
//! outward by the route's clearance.
//!
//! The roof's cells (from the descent's roof mask, or the occupied cells of
//! the aerial grid connected to a seed point) are placed in the world through
//! the aerial grid's Eq. 7 geometry and rasterised on a fine world-aligned
//! raster ([`RouteConfig::raster_resolution_m`]). The largest 8-connected
//! piece is kept and its holes filled (a courtyard is not a way round). The
//! offset region is every raster cell within the clearance of the roof (the
//! exact distance transform, [`crate::descent::edt`]): the roof's Minkowski
//! sum with a disk, rounded outside corners and sharp inside ones, no
//! self-intersection at an L's inner corner. Each region's boundary is traced
//! along the cell edges (crack following, inside on the left, so it comes out
//! counter-clockwise; at a diagonal pinch it turns right, joining the
//! 8-connected pieces) and simplified with Douglas-Peucker
//! ([`Polygon::simplified`]).

use super::config::RouteConfig;
use super::error::RouteError;
use super::grid::splat_points;
use super::polygon::Polygon;
use crate::descent::components::{Connectivity, connected_components};
use crate::descent::edt::{PixelSpacing, distance_transform};
use crate::descent::mask::PixelMask;
use doorstep_mapping::{AerialOccupancyGrid, Cell, Occupancy};
use glam::{IVec2, Vec2};
use std::collections::HashMap;

/// The roof's outline and the route's outline around it, world (x, y).
#[derive(Debug, Clone, PartialEq)]
pub struct RoofFootprint {
    /// The roof's outline (eaves included: what the aerial image sees).
    pub outline: Polygon,
    /// The outline grown outward by [`Self::clearance_m`]: where the route runs.
    pub offset: Polygon,
    /// The clearance the offset was grown by (m).
    pub clearance_m: f32,
}

/// The footprint of the roof given as a mask over the aerial grid's cells
/// (the descent's roof segment, `segment.to_mask(w, h)` of the label map the
/// grid was built from).
pub fn footprint_from_roof_mask(
    aerial: &AerialOccupancyGrid,
    roof: &PixelMask,
    config: &RouteConfig,
) -> Result<RoofFootprint, RouteError> {
    if roof.width() != aerial.width() || roof.height() != aerial.height() {
        return Err(RouteError::MaskSizeMismatch {
            mask_width: roof.width(),
            mask_height: roof.height(),
            grid_width: aerial.width(),
            grid_height: aerial.height(),
        });
    }
    let cells = roof.pixels().map(|p| Cell::new(p.u, p.v));
    let points = splat_points(aerial, cells, config.raster_resolution_m);
    footprint_from_points(&points, config)
}

/// The footprint of the occupied region of the aerial grid that holds
/// `seed_world` (x, y), for when no roof mask is at hand: the 4-connected
/// occupied cells from the seed's cell. A tree or car touching the roof in
/// the image becomes part of it, which only makes the route wider.
pub fn footprint_from_grid(
    aerial: &AerialOccupancyGrid,
    seed_world: Vec2,
    config: &RouteConfig,
) -> Result<RoofFootprint, RouteError> {
    let seed = aerial
        .world_to_cell(seed_world.extend(aerial.ground_z_m()))
        .ok_or_else(|| RouteError::NoRoof("the seed point is outside the aerial grid".into()))?;
    if aerial.occupancy(seed) != Some(Occupancy::Occupied) {
        return Err(RouteError::NoRoof("the seed point's cell is free".into()));
    }
    let (w, h) = (aerial.width(), aerial.height());
    let mut seen = PixelMask::new(w, h);
    let mut stack = vec![seed];
    let mut cells = Vec::new();
    seen.set(seed.i as usize, seed.j as usize, true);
    while let Some(c) = stack.pop() {
        cells.push(c);
        let (i, j) = (c.i as i64, c.j as i64);
        for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            let (ni, nj) = (i + di, j + dj);
            if ni < 0 || nj < 0 || ni as usize >= w || nj as usize >= h {
                continue;
            }
            let n = Cell::new(ni as u32, nj as u32);
            if !seen.get(ni as usize, nj as usize)
                && aerial.occupancy(n) == Some(Occupancy::Occupied)
            {
                seen.set(ni as usize, nj as usize, true);
                stack.push(n);
            }
        }
    }
    let points = splat_points(aerial, cells.into_iter(), config.raster_resolution_m);
    footprint_from_points(&points, config)
}

/// The footprint of a roof given by world (x, y) points that cover it
/// densely: no more than half a [`RouteConfig::raster_resolution_m`] apart,
/// so that every raster cell under the roof holds one.
pub fn footprint_from_points(
    points: &[Vec2],
    config: &RouteConfig,
) -> Result<RoofFootprint, RouteError> {
    config.validate()?;
    let points: Vec<Vec2> = points.iter().copied().filter(|p| p.is_finite()).collect();
    if points.is_empty() {
        return Err(RouteError::NoRoof("the roof has no cells".into()));
    }
    let r = config.raster_resolution_m;
    let lo = points
        .iter()
        .fold(Vec2::splat(f32::INFINITY), |a, &p| a.min(p));
    let hi = points
        .iter()
        .fold(Vec2::splat(f32::NEG_INFINITY), |a, &p| a.max(p));
    let pad = config.clearance_m + 3.0 * r;
    let origin = lo - Vec2::splat(pad);
    let size = ((hi - lo + Vec2::splat(2.0 * pad)) / r).ceil();
    let (w, h) = (size.x as usize + 1, size.y as usize + 1);
    const MAX_RASTER_CELLS: usize = 16_000_000;
    if w.saturating_mul(h) > MAX_RASTER_CELLS {
        return Err(RouteError::GridTooLarge {
            width: w,
            height: h,
            resolution_m: r,
            max_cells: MAX_RASTER_CELLS,
        });
    }
    let mut raster = PixelMask::new(w, h);
    for p in &points {
        let q = ((*p - origin) / r).floor();
        raster.set(q.x as usize, q.y as usize, true);
    }
    let roof = fill_holes(&largest_piece(&raster));
    let spacing = PixelSpacing {
        along_u: f64::from(r),
        along_v: f64::from(r),
    };
    let d = distance_transform(&roof, spacing);
    let grown = PixelMask::from_fn(w, h, |i, j| {
        d.get(i, j).is_some_and(|x| x <= config.clearance_m)
    });
    let to_polygon = |mask: &PixelMask| -> Result<Polygon, RouteError> {
        let ring = trace_outer_boundary(mask)
            .ok_or_else(|| RouteError::NoRoof("the roof raster has no boundary".into()))?;
        let world = ring.iter().map(|v| origin + v.as_vec2() * r).collect();
        Polygon::new(world)
            .map(|p| p.simplified(config.simplify_tolerance_m))
            .ok_or_else(|| RouteError::NoRoof("the roof's outline has no area".into()))
    };
    Ok(RoofFootprint {
        outline: to_polygon(&roof)?,
        offset: to_polygon(&grown)?,
        clearance_m: config.clearance_m,
    })
}

/// The largest 8-connected piece of a mask.
fn largest_piece(mask: &PixelMask) -> PixelMask {
    let parts = connected_components(mask, Connectivity::Eight, 1);
    match parts.segments.first() {
        Some(s) => s.to_mask(mask.width(), mask.height()),
        None => PixelMask::new(mask.width(), mask.height()),
    }
}

/// The mask with every cleared region that does not reach the border set.
fn fill_holes(mask: &PixelMask) -> PixelMask {
    let (w, h) = (mask.width(), mask.height());
    let mut outside = PixelMask::new(w, h);
    let mut stack = Vec::new();
    for i in 0..w {
        stack.push((i, 0));
        stack.push((i, h.saturating_sub(1)));
    }
    for j in 0..h {
        stack.push((0, j));
        stack.push((w.saturating_sub(1), j));
    }
    while let Some((i, j)) = stack.pop() {
        if i >= w || j >= h || mask.get(i, j) || outside.get(i, j) {
            continue;
        }
        outside.set(i, j, true);
        if i > 0 {
            stack.push((i - 1, j));
        }
        if j > 0 {
            stack.push((i, j - 1));
        }
        stack.push((i + 1, j));
        stack.push((i, j + 1));
    }
    PixelMask::from_fn(w, h, |i, j| !outside.get(i, j))
}

/// The outer boundary of the set cells as a ring of cell corners (corner
/// `(i, j)` is the lower-left corner of cell `(i, j)`), counter-clockwise;
/// `None` for an empty mask. See the module docs.
fn trace_outer_boundary(mask: &PixelMask) -> Option<Vec<IVec2>> {
    let (w, h) = (mask.width() as i32, mask.height() as i32);
    let set =
        |i: i32, j: i32| i >= 0 && j >= 0 && i < w && j < h && mask.get(i as usize, j as usize);
    // Directed edges with the set cell on their left, keyed by start corner.
    let mut edges: HashMap<IVec2, Vec<IVec2>> = HashMap::new();
    let mut count = 0usize;
    for j in 0..h {
        for i in 0..w {
            if !set(i, j) {
                continue;
            }
            let c = IVec2::new(i, j);
            let mut add = |a: IVec2, b: IVec2| {
                edges.entry(a).or_default().push(b);
                count += 1;
            };
            if !set(i, j - 1) {
                add(c, c + IVec2::X);
            }
            if !set(i + 1, j) {
                add(c + IVec2::X, c + IVec2::ONE);
            }
            if !set(i, j + 1) {
                add(c + IVec2::ONE, c + IVec2::Y);
            }
            if !set(i - 1, j) {
                add(c + IVec2::Y, c);
            }
        }
    }
    let mut starts: Vec<IVec2> = edges.keys().copied().collect();
    starts.sort_by_key(|v| (v.y, v.x));
    let mut best: Option<(i64, Vec<IVec2>)> = None;
    for s in starts {
        while let Some(first) = edges.get_mut(&s).and_then(|v| v.pop()) {
            let mut ring = vec![s];
            let (mut prev, mut cur) = (s, first);
            for _ in 0..=count {
                if cur == s {
                    break;
                }
                ring.push(cur);
                let dir_in = cur - prev;
                let Some(outs) = edges.get_mut(&cur) else {
                    break;
                };
                // Prefer the right turn at a pinch (two ways out).
                let pick = (0..outs.len())
                    .min_by_key(|&k| dir_in.perp_dot(outs[k] - cur))
                    .unwrap_or(0);
                if outs.is_empty() {
                    break;
                }
                let next = outs.swap_remove(pick);
                (prev, cur) = (cur, next);
            }
            let n = ring.len();
            let area2: i64 = (0..n)
                .map(|k| {
                    let (a, b) = (ring[k], ring[(k + 1) % n]);
                    i64::from(a.x) * i64::from(b.y) - i64::from(b.x) * i64::from(a.y)
                })
                .sum();
            if best.as_ref().is_none_or(|(b, _)| area2 > *b) {
                best = Some((area2, ring));
            }
        }
    }
    best.filter(|(a, _)| *a > 0).map(|(_, r)| r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::route::test_scenes::{in_l_house, roof_mask, scene};

    fn square_points(lo: Vec2, hi: Vec2, step: f32) -> Vec<Vec2> {
        let n = ((hi - lo) / step).ceil();
        (0..=n.y as usize)
            .flat_map(|j| {
                (0..=n.x as usize).map(move |i| lo + Vec2::new(i as f32, j as f32) * step)
            })
            .filter(|p| p.x <= hi.x && p.y <= hi.y)
            .collect()
    }

    #[test]
    fn a_rectangle_comes_back_as_four_corners_and_a_rounded_offset() {
        let pts = square_points(Vec2::new(0.02, 0.02), Vec2::new(9.98, 5.98), 0.05);
        let f = footprint_from_points(&pts, &RouteConfig::default()).unwrap();
        assert_eq!(f.outline.vertices().len(), 4, "{:?}", f.outline.vertices());
        assert!(
            (f.outline.area() - 60.0).abs() < 1.0,
            "{}",
            f.outline.area()
        );
        // The offset runs 2.5 m out along every side, rounded at the corners:
        // area = 60 + perimeter * 2.5 + pi 2.5^2.
        let want = 60.0 + 32.0 * 2.5 + std::f32::consts::PI * 6.25;
        assert!(
            (f.offset.area() - want).abs() < 0.03 * want,
            "{} vs {want}",
            f.offset.area()
        );
        for v in f.offset.vertices() {
            let d = f.outline.boundary_distance(*v);
            assert!((d - 2.5).abs() < 0.3, "{v}: {d}");
        }
    }

    #[test]
    fn the_l_house_outline_and_offset_follow_the_l() {
        let (labels, aerial) = scene(0.3);
        let f = footprint_from_roof_mask(&aerial, &roof_mask(&labels), &RouteConfig::default())
            .unwrap();
        // Six corners, the inner one at (6, 6) included.
        assert_eq!(f.outline.vertices().len(), 6, "{:?}", f.outline.vertices());
        for c in [
            (0.0, 0.0),
            (12.0, 0.0),
            (12.0, 6.0),
            (6.0, 6.0),
            (6.0, 12.0),
            (0.0, 12.0),
        ] {
            let c = Vec2::new(c.0, c.1);
            assert!(
                f.outline.vertices().iter().any(|v| v.distance(c) < 0.35),
                "{c}"
            );
        }
        assert!(
            (f.outline.area() - 108.0).abs() < 4.0,
            "{}",
            f.outline.area()
        );
        // The offset keeps its clearance all round, the inner corner too.
        for k in 0..200 {
            let p = f.offset.point_at(f.offset.perimeter() * k as f32 / 200.0);
            let d = f.outline.boundary_distance(p);
            assert!(!in_l_house(p) && (d - 2.5).abs() < 0.35, "{p}: {d}");
        }
        assert!(f.offset.contains(Vec2::new(7.0, 7.0)) && !f.offset.contains(Vec2::new(9.0, 9.0)));
        // The grid-only footprint, seeded in the house, is the same house.
        let g = footprint_from_grid(&aerial, Vec2::new(2.0, 2.0), &RouteConfig::default()).unwrap();
        assert!((g.outline.area() - f.outline.area()).abs() < 1.0);
        assert!(matches!(
            footprint_from_grid(&aerial, Vec2::new(9.0, 9.0), &RouteConfig::default()),
            Err(RouteError::NoRoof(_))
        ));
    }

    #[test]
    fn bad_inputs_are_named_errors() {
        let (_, aerial) = scene(0.0);
        let e = footprint_from_roof_mask(&aerial, &PixelMask::new(3, 3), &RouteConfig::default());
        assert!(matches!(e, Err(RouteError::MaskSizeMismatch { .. })));
        let e = footprint_from_roof_mask(
            &aerial,
            &PixelMask::new(aerial.width(), aerial.height()),
            &RouteConfig::default(),
        );
        assert!(matches!(e, Err(RouteError::NoRoof(_))));
        assert!(footprint_from_points(&[Vec2::NAN], &RouteConfig::default()).is_err());
    }

    #[test]
    fn tracing_a_pinch_and_a_hole() {
        // Two cells touching at a corner: one ring of 8 corners (right turns join them).
        let m = PixelMask::from_fn(4, 4, |i, j| (i, j) == (1, 1) || (i, j) == (2, 2));
        let ring = trace_outer_boundary(&m).unwrap();
        assert_eq!(ring.len(), 8, "{ring:?}");
        // A ring of cells: the outer boundary only.
        let m = PixelMask::from_fn(5, 5, |i, j| {
            (1..4).contains(&i) && (1..4).contains(&j) && (i, j) != (2, 2)
        });
        let ring = trace_outer_boundary(&m).unwrap();
        assert_eq!(ring.len(), 12);
        assert!(fill_holes(&m).get(2, 2));
    }
}
