//! Shadow-ray candidates by sun-swept footprints.
//!
//! The sun direction `s` is fixed per scene. A primitive can only block the
//! sun from a point `p` with `p.z >= 0` if `p`'s xy lies in the primitive's
//! footprint swept away from the sun: a point `q` of the primitive's box shades
//! `p` when `p.xy = q.xy - s.xy (q.z - p.z) / s.z` with `0 <= q.z - p.z <= q.z`.
//! So a uniform 2D grid that lists, per cell, every primitive whose swept box
//! touches the cell gives a complete candidate list for shadow rays from any
//! point above the ground with one cell look-up, no tree traversal. Points
//! outside the grid are lit. The exact blocking test is the caller's.

use glam::{Vec2, Vec3};

/// Cell size of the candidate grid (m).
const CELL_M: f32 = 0.5;
/// Upper bound on the number of cells (memory guard).
const MAX_CELLS: usize = 1 << 21;
/// Below this sun elevation sine the sweeps get too long; callers fall back
/// to the BVH.
pub const MIN_SUN_SIN: f32 = 0.1;
/// Slack added around every swept box (m), for rounding.
const SLACK_M: f32 = 0.01;

/// The candidate grid.
#[derive(Debug, Clone)]
pub struct SunGrid {
    origin: Vec2,
    cell_m: f32,
    nx: usize,
    ny: usize,
    offsets: Vec<u32>,
    items: Vec<u32>,
}

impl SunGrid {
    /// Builds the grid for primitive boxes `(mins, maxs)` and the unit vector
    /// toward the sun; `None` if the sun is too low (see [`MIN_SUN_SIN`]).
    pub fn new(boxes: &[(Vec3, Vec3)], to_sun: Vec3) -> Option<SunGrid> {
        if to_sun.z.is_nan() || to_sun.z < MIN_SUN_SIN {
            return None;
        }
        // Shift of the footprint per metre of height, away from the sun.
        let per_m = -to_sun.truncate() / to_sun.z;
        let sweeps: Vec<Option<(Vec2, Vec2, Vec2)>> = boxes
            .iter()
            .map(|&(lo, hi)| {
                if hi.z < 0.0 {
                    return None;
                }
                let shift = per_m * hi.z;
                Some((lo.truncate(), hi.truncate(), shift))
            })
            .collect();
        let mut lo = Vec2::splat(f32::INFINITY);
        let mut hi = Vec2::splat(f32::NEG_INFINITY);
        for (a, b, sh) in sweeps.iter().flatten() {
            lo = lo.min(*a).min(*a + *sh);
            hi = hi.max(*b).max(*b + *sh);
        }
        lo -= Vec2::splat(SLACK_M);
        hi += Vec2::splat(SLACK_M);
        if !(lo.is_finite() && hi.is_finite()) {
            // No primitive can cast a shadow: an empty grid (everything lit).
            return Some(SunGrid {
                origin: Vec2::ZERO,
                cell_m: CELL_M,
                nx: 0,
                ny: 0,
                offsets: vec![0],
                items: Vec::new(),
            });
        }
        let size = hi - lo;
        let mut cell_m = CELL_M;
        while ((size.x / cell_m).ceil() as usize).saturating_mul((size.y / cell_m).ceil() as usize)
            > MAX_CELLS
        {
            cell_m *= 2.0;
        }
        let nx = ((size.x / cell_m).ceil() as usize).max(1);
        let ny = ((size.y / cell_m).ceil() as usize).max(1);
        let mut cells: Vec<Vec<u32>> = vec![Vec::new(); nx * ny];
        let mut touched: Vec<usize> = Vec::new();
        for (i, sw) in sweeps.iter().enumerate() {
            let Some((a, b, sh)) = *sw else { continue };
            // Step the footprint along the sweep no further than one cell at
            // a time, growing each copy by half a step: a conservative cover.
            let steps = ((sh.length() / cell_m).ceil() as usize).max(1);
            let grow = Vec2::splat(0.5 * sh.length() / steps as f32 + SLACK_M);
            touched.clear();
            for k in 0..=steps {
                let off = sh * (k as f32 / steps as f32);
                let (ca, cb) = (a + off - grow, b + off + grow);
                let (x0, y0) = cell_of(lo, cell_m, ca, nx, ny);
                let (x1, y1) = cell_of(lo, cell_m, cb, nx, ny);
                for y in y0..=y1 {
                    for x in x0..=x1 {
                        touched.push(y * nx + x);
                    }
                }
            }
            touched.sort_unstable();
            touched.dedup();
            for &c in &touched {
                cells[c].push(i as u32);
            }
        }
        let mut offsets = Vec::with_capacity(nx * ny + 1);
        let mut items = Vec::new();
        offsets.push(0u32);
        for c in cells {
            items.extend_from_slice(&c);
            offsets.push(items.len() as u32);
        }
        Some(SunGrid {
            origin: lo,
            cell_m,
            nx,
            ny,
            offsets,
            items,
        })
    }

    /// The primitives that may block the sun from `p` (`p.z >= 0`; callers
    /// use the BVH below ground). Empty outside the grid.
    #[inline]
    pub fn candidates(&self, p: Vec3) -> &[u32] {
        let rel = (p.truncate() - self.origin) / self.cell_m;
        if !(rel.x >= 0.0 && rel.y >= 0.0) {
            return &[];
        }
        let (x, y) = (rel.x as usize, rel.y as usize);
        if x >= self.nx || y >= self.ny {
            return &[];
        }
        let c = y * self.nx + x;
        &self.items[self.offsets[c] as usize..self.offsets[c + 1] as usize]
    }
}

fn cell_of(origin: Vec2, cell_m: f32, p: Vec2, nx: usize, ny: usize) -> (usize, usize) {
    let rel = ((p - origin) / cell_m).max(Vec2::ZERO);
    ((rel.x as usize).min(nx - 1), (rel.y as usize).min(ny - 1))
}
