//! Fast lookup of the ground patch under a world xy point.
//!
//! The ground is the plane `z = 0`, covered by [`GroundPatch`] polygons; where
//! several overlap the highest `priority` wins (ties: the later patch in the
//! list). A uniform 2D grid stores, per cell, the patches whose bounding boxes
//! touch it, already sorted by precedence, so a query is one cell look-up and a
//! few point-in-polygon tests.

use crate::geometry::GroundPatch;
use glam::Vec2;

/// Target cell size of the candidate grid (m).
const CELL_SIZE_M: f32 = 1.0;
/// Upper bound on the number of grid cells (memory guard for huge worlds).
const MAX_CELLS: usize = 1 << 20;

/// A patch prepared for queries.
#[derive(Debug, Clone)]
pub struct PreparedPatch {
    /// Polygon vertices.
    pub polygon: Vec<Vec2>,
    /// Bounding box minimum.
    pub lo: Vec2,
    /// Bounding box maximum.
    pub hi: Vec2,
    /// Unit direction of the polygon's longest edge: the texture frame's `u`
    /// axis (concrete joints, mowing stripes follow the patch, not the world).
    pub axis_u: Vec2,
    /// Texture frame origin (first vertex).
    pub origin: Vec2,
}

impl PreparedPatch {
    /// Texture coordinates of a world point in the patch frame.
    pub fn frame_uv(&self, p: Vec2) -> Vec2 {
        let d = p - self.origin;
        Vec2::new(d.dot(self.axis_u), d.dot(self.axis_u.perp()))
    }
}

/// The candidate grid.
#[derive(Debug, Clone)]
pub struct GroundIndex {
    patches: Vec<PreparedPatch>,
    origin: Vec2,
    cell_m: f32,
    nx: usize,
    ny: usize,
    /// CSR offsets, `nx * ny + 1` entries.
    offsets: Vec<u32>,
    /// Patch indices per cell, best first; lists stop at the first patch
    /// that covers the whole cell (nothing below it can win there).
    items: Vec<u32>,
    /// Whether the last patch of a cell's list covers all of it (it wins
    /// without a polygon test when no patch before it contains the point).
    sure: Vec<bool>,
}

/// Whether segments `ab` and `cd` intersect or touch.
fn segments_touch(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> bool {
    let orient = |p: Vec2, q: Vec2, r: Vec2| (q - p).perp_dot(r - p);
    let (d1, d2) = (orient(c, d, a), orient(c, d, b));
    let (d3, d4) = (orient(a, b, c), orient(a, b, d));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |p: Vec2, q: Vec2, r: Vec2, o: f32| {
        o == 0.0
            && r.x >= p.x.min(q.x)
            && r.x <= p.x.max(q.x)
            && r.y >= p.y.min(q.y)
            && r.y <= p.y.max(q.y)
    };
    on(c, d, a, d1) || on(c, d, b, d2) || on(a, b, c, d3) || on(a, b, d, d4)
}

/// Whether the polygon and the axis-aligned rectangle `[lo, hi]` overlap
/// (touching counts).
fn touches_rect(poly: &[Vec2], lo: Vec2, hi: Vec2) -> bool {
    let corners = [lo, Vec2::new(hi.x, lo.y), hi, Vec2::new(lo.x, hi.y)];
    if corners.iter().any(|&c| point_in_polygon(c, poly)) {
        return true;
    }
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if a.cmpge(lo).all() && a.cmple(hi).all() {
            return true;
        }
        for k in 0..4 {
            if segments_touch(a, b, corners[k], corners[(k + 1) % 4]) {
                return true;
            }
        }
    }
    false
}

/// Whether the polygon contains the whole axis-aligned rectangle `[lo, hi]`:
/// its corners are inside and no polygon edge reaches into it.
fn covers_rect(poly: &[Vec2], lo: Vec2, hi: Vec2) -> bool {
    let corners = [lo, Vec2::new(hi.x, lo.y), hi, Vec2::new(lo.x, hi.y)];
    if !corners.iter().all(|&c| point_in_polygon(c, poly)) {
        return false;
    }
    let n = poly.len();
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if a.cmpge(lo).all() && a.cmple(hi).all() {
            return false;
        }
        for k in 0..4 {
            if segments_touch(a, b, corners[k], corners[(k + 1) % 4]) {
                return false;
            }
        }
    }
    true
}

/// Even-odd point-in-polygon test (crossing number).
pub fn point_in_polygon(p: Vec2, poly: &[Vec2]) -> bool {
    let n = poly.len();
    if n < 3 {
        return false;
    }
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
            if p.x < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

impl GroundIndex {
    /// Builds the index. Patches with fewer than three finite vertices are
    /// kept in the list (so indices match `patches`) but never found.
    pub fn new(patches: &[GroundPatch]) -> GroundIndex {
        let prepared: Vec<PreparedPatch> = patches.iter().map(prepare).collect();
        let valid: Vec<usize> = (0..prepared.len())
            .filter(|&i| patches[i].polygon.len() >= 3 && prepared[i].lo.is_finite())
            .collect();
        let mut lo = Vec2::splat(f32::INFINITY);
        let mut hi = Vec2::splat(f32::NEG_INFINITY);
        for &i in &valid {
            lo = lo.min(prepared[i].lo);
            hi = hi.max(prepared[i].hi);
        }
        if valid.is_empty() {
            return GroundIndex {
                patches: prepared,
                origin: Vec2::ZERO,
                cell_m: CELL_SIZE_M,
                nx: 0,
                ny: 0,
                offsets: vec![0],
                items: Vec::new(),
                sure: Vec::new(),
            };
        }
        let size = (hi - lo).max(Vec2::splat(1e-3));
        let mut cell_m = CELL_SIZE_M;
        while ((size.x / cell_m).ceil() as usize).saturating_mul((size.y / cell_m).ceil() as usize)
            > MAX_CELLS
        {
            cell_m *= 2.0;
        }
        let nx = ((size.x / cell_m).ceil() as usize).max(1);
        let ny = ((size.y / cell_m).ceil() as usize).max(1);
        // Precedence: priority descending, then later index first.
        let mut order = valid.clone();
        order.sort_by(|&a, &b| {
            patches[b]
                .priority
                .cmp(&patches[a].priority)
                .then(b.cmp(&a))
        });
        let mut cells: Vec<Vec<u32>> = vec![Vec::new(); nx * ny];
        for &i in &order {
            let p = &prepared[i];
            let (x0, y0) = cell_of(lo, cell_m, p.lo, nx, ny);
            let (x1, y1) = cell_of(lo, cell_m, p.hi, nx, ny);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    cells[y * nx + x].push(i as u32);
                }
            }
        }
        let mut offsets = Vec::with_capacity(nx * ny + 1);
        let mut items = Vec::new();
        let mut sure = vec![false; nx * ny];
        offsets.push(0u32);
        for (ci, mut c) in cells.into_iter().enumerate() {
            let cell_lo = lo + Vec2::new((ci % nx) as f32, (ci / nx) as f32) * cell_m;
            let cell_hi = cell_lo + Vec2::splat(cell_m);
            // Slightly grown so that float noise at the borders is covered.
            let (glo, ghi) = (cell_lo - Vec2::splat(1e-3), cell_hi + Vec2::splat(1e-3));
            c.retain(|&i| touches_rect(&prepared[i as usize].polygon, glo, ghi));
            if let Some(k) = c
                .iter()
                .position(|&i| covers_rect(&prepared[i as usize].polygon, glo, ghi))
            {
                c.truncate(k + 1);
                sure[ci] = true;
            }
            items.extend_from_slice(&c);
            offsets.push(items.len() as u32);
        }
        GroundIndex {
            patches: prepared,
            origin: lo,
            cell_m,
            nx,
            ny,
            offsets,
            items,
            sure,
        }
    }

    /// The winning patch at `p`, if any.
    #[inline]
    pub fn lookup(&self, p: Vec2) -> Option<usize> {
        let rel = (p - self.origin) / self.cell_m;
        if !(rel.x >= 0.0 && rel.y >= 0.0) {
            return None;
        }
        let (x, y) = (rel.x as usize, rel.y as usize);
        if x >= self.nx || y >= self.ny {
            return None;
        }
        let c = y * self.nx + x;
        let (a, b) = (self.offsets[c] as usize, self.offsets[c + 1] as usize);
        let (tested, last) = if self.sure[c] && b > a {
            (&self.items[a..b - 1], Some(self.items[b - 1] as usize))
        } else {
            (&self.items[a..b], None)
        };
        tested
            .iter()
            .map(|&i| i as usize)
            .find(|&i| {
                let q = &self.patches[i];
                p.x >= q.lo.x
                    && p.y >= q.lo.y
                    && p.x <= q.hi.x
                    && p.y <= q.hi.y
                    && point_in_polygon(p, &q.polygon)
            })
            .or(last)
    }

    /// The prepared patch `i`.
    pub fn patch(&self, i: usize) -> &PreparedPatch {
        &self.patches[i]
    }

    /// Reference implementation: scan every patch (for tests).
    pub fn lookup_slow(patches: &[GroundPatch], p: Vec2) -> Option<usize> {
        let mut best: Option<usize> = None;
        for (i, g) in patches.iter().enumerate() {
            if point_in_polygon(p, &g.polygon)
                && best.is_none_or(|b| g.priority >= patches[b].priority)
            {
                best = Some(i);
            }
        }
        best
    }
}

fn cell_of(origin: Vec2, cell_m: f32, p: Vec2, nx: usize, ny: usize) -> (usize, usize) {
    let rel = ((p - origin) / cell_m).max(Vec2::ZERO);
    ((rel.x as usize).min(nx - 1), (rel.y as usize).min(ny - 1))
}

fn prepare(g: &GroundPatch) -> PreparedPatch {
    let mut lo = Vec2::splat(f32::INFINITY);
    let mut hi = Vec2::splat(f32::NEG_INFINITY);
    for v in &g.polygon {
        lo = lo.min(*v);
        hi = hi.max(*v);
    }
    if !(lo.is_finite() && hi.is_finite()) {
        lo = Vec2::splat(f32::NAN);
        hi = Vec2::splat(f32::NAN);
    }
    let n = g.polygon.len();
    let mut axis_u = Vec2::X;
    let mut best = 0.0;
    for i in 0..n {
        let e = g.polygon[(i + 1) % n] - g.polygon[i];
        let l = e.length_squared();
        if l > best && l.is_finite() {
            best = l;
            axis_u = e / l.sqrt();
        }
    }
    PreparedPatch {
        polygon: g.polygon.clone(),
        lo,
        hi,
        axis_u,
        origin: g.polygon.first().copied().unwrap_or(Vec2::ZERO),
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::geometry::{Material, MaterialKind, Surface};
    use doorstep_core::AerialClass;

    fn patch(poly: &[(f32, f32)], priority: i32) -> GroundPatch {
        GroundPatch {
            polygon: poly.iter().map(|&(x, y)| Vec2::new(x, y)).collect(),
            surface: Surface {
                material: Material {
                    kind: MaterialKind::Grass,
                    albedo: [0.1, 0.2, 0.1],
                    seed: 0,
                },
                class: AerialClass::Grass,
                object: 0,
            },
            priority,
        }
    }

    #[test]
    fn grid_lookup_matches_the_brute_force_scan() {
        let patches = vec![
            patch(
                &[(-50.0, -50.0), (50.0, -50.0), (50.0, 50.0), (-50.0, 50.0)],
                0,
            ),
            patch(&[(-3.0, -20.0), (3.0, -20.0), (3.0, 5.0), (-3.0, 5.0)], 2),
            // L-shaped (non-convex) lawn.
            patch(
                &[
                    (5.0, 5.0),
                    (25.0, 5.0),
                    (25.0, 10.0),
                    (10.0, 10.0),
                    (10.0, 30.0),
                    (5.0, 30.0),
                ],
                1,
            ),
            // Same priority as the driveway, later: wins on the overlap.
            patch(&[(0.0, 0.0), (6.0, 0.0), (6.0, 2.0), (0.0, 2.0)], 2),
        ];
        let idx = GroundIndex::new(&patches);
        for i in 0..4000 {
            let p = Vec2::new((i % 71) as f32 * 1.37 - 48.0, (i / 71) as f32 * 1.71 - 49.0);
            assert_eq!(
                idx.lookup(p),
                GroundIndex::lookup_slow(&patches, p),
                "at {p:?}"
            );
        }
        assert_eq!(idx.lookup(Vec2::new(1.0, 1.0)), Some(3));
        assert_eq!(idx.lookup(Vec2::new(-1.0, -10.0)), Some(1));
        assert_eq!(idx.lookup(Vec2::new(15.0, 20.0)), Some(0)); // in the L's notch
        assert_eq!(idx.lookup(Vec2::new(7.0, 20.0)), Some(2));
        assert_eq!(idx.lookup(Vec2::new(80.0, 0.0)), None);
        // Most cells end in a patch that covers them.
        assert!(idx.sure.iter().filter(|&&s| s).count() > idx.sure.len() / 2);
    }

    #[test]
    fn rectangle_cover_test() {
        let sq = [
            Vec2::new(0.0, 0.0),
            Vec2::new(10.0, 0.0),
            Vec2::new(10.0, 10.0),
            Vec2::new(0.0, 10.0),
        ];
        assert!(covers_rect(&sq, Vec2::new(1.0, 1.0), Vec2::new(3.0, 3.0)));
        assert!(!covers_rect(&sq, Vec2::new(9.0, 1.0), Vec2::new(11.0, 3.0)));
        // A notch whose vertex pokes into the cell while the corners stay inside.
        let notched = [
            Vec2::new(0.0, 0.0),
            Vec2::new(10.0, 0.0),
            Vec2::new(10.0, 10.0),
            Vec2::new(2.0, 10.0),
            Vec2::new(2.0, 2.5),
            Vec2::new(1.5, 10.0),
            Vec2::new(0.0, 10.0),
        ];
        assert!(!covers_rect(
            &notched,
            Vec2::new(1.0, 1.0),
            Vec2::new(3.0, 3.0)
        ));
    }

    #[test]
    fn empty_and_degenerate_inputs_do_not_panic() {
        let idx = GroundIndex::new(&[]);
        assert_eq!(idx.lookup(Vec2::ZERO), None);
        let idx = GroundIndex::new(&[patch(&[(0.0, 0.0), (1.0, 1.0)], 0)]);
        assert_eq!(idx.lookup(Vec2::new(0.5, 0.5)), None);
        let idx = GroundIndex::new(&[patch(&[(0.0, 0.0), (f32::NAN, 1.0), (1.0, 0.0)], 0)]);
        assert_eq!(idx.lookup(Vec2::new(0.5, 0.1)), None);
    }
}
