//! The 2D planning grid: the aerial occupancy grid resampled onto a
//! world-aligned metric grid, obstacles inflated by the drone's radius.
//!
//! The aerial grid ([`AerialOccupancyGrid`]) lies in the down camera's image,
//! rotated by the yaw the image was taken at; the planner wants axis-aligned
//! cells in world (x, y) so that obstacles seen later (voxels of the stereo
//! map) drop straight into them. Each planning cell takes the occupancy of
//! the aerial cell under its centre, and every occupied aerial cell also marks
//! the planning cells under it (sampled finely enough that none is missed at
//! any yaw), so a one-pixel fence survives the resampling. Cells the image
//! did not cover are "unseen" and block unless [`GridConfig::unseen_is_free`].
//!
//! A cell is *blocked* when its centre is closer than the inflation distance
//! ([`GridConfig::inflation_m`]) plus half a cell diagonal to an obstacle
//! cell's centre (the exact distance transform of Felzenszwalb and
//! Huttenlocher, [`crate::descent::edt`]): whatever inside an obstacle cell is
//! solid, a drone at a free cell's centre keeps the inflation distance from it.

use super::config::GridConfig;
use super::error::RouteError;
use crate::descent::edt::{PixelSpacing, distance_transform};
use crate::descent::mask::PixelMask;
use doorstep_mapping::{AerialOccupancyGrid, Cell, Occupancy};
use glam::{Vec2, Vec3};

/// A planning-grid cell: column `i` along world x, row `j` along world y.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct GridCell {
    /// Column (along +x).
    pub i: u32,
    /// Row (along +y).
    pub j: u32,
}

impl GridCell {
    /// The cell at column `i`, row `j`.
    pub fn new(i: u32, j: u32) -> Self {
        Self { i, j }
    }
}

/// A world-aligned occupancy grid for path search; see the module docs.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanningGrid {
    origin_m: Vec2,
    width: usize,
    height: usize,
    occupied: PixelMask,
    unseen: PixelMask,
    blocked: PixelMask,
    config: GridConfig,
}

impl PlanningGrid {
    /// A grid of free cells whose corner `(0, 0)` is at `origin_m` (world
    /// x, y): for planning on the voxel map alone, or for tests.
    pub fn open(
        origin_m: Vec2,
        width: usize,
        height: usize,
        config: GridConfig,
    ) -> Result<Self, RouteError> {
        config.validate()?;
        check_size(width, height, &config)?;
        let empty = PixelMask::new(width, height);
        Ok(Self {
            origin_m,
            width,
            height,
            occupied: empty.clone(),
            unseen: empty.clone(),
            blocked: empty,
            config,
        })
    }

    /// Resamples an aerial occupancy grid (see the module docs).
    pub fn from_aerial(
        aerial: &AerialOccupancyGrid,
        config: GridConfig,
    ) -> Result<Self, RouteError> {
        config.validate()?;
        let (aw, ah) = (aerial.width() as u32, aerial.height() as u32);
        let r = config.resolution_m;
        let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
        for (i, j) in [(0, 0), (aw, 0), (0, ah), (aw, ah)] {
            let p = aerial.cell_to_world(Cell::new(i, j)).truncate();
            lo = lo.min(p);
            hi = hi.max(p);
        }
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(RouteError::BadConfig(
                "the aerial grid's corners are not finite: check its pose and height".into(),
            ));
        }
        let a_res = aerial.resolution_m();
        lo -= Vec2::splat(a_res);
        hi += Vec2::splat(a_res);
        let size = ((hi - lo) / r).ceil();
        let (width, height) = (size.x.max(1.0) as usize, size.y.max(1.0) as usize);
        check_size(width, height, &config)?;
        let mut grid = Self::open(lo, width, height, config)?;
        let z = aerial.ground_z_m();
        for j in 0..height {
            for i in 0..width {
                let c = grid.cell_center(GridCell::new(i as u32, j as u32));
                match aerial.world_to_cell(c.extend(z)) {
                    None => grid.unseen.set(i, j, true),
                    Some(a) => {
                        if aerial.occupancy(a) == Some(Occupancy::Occupied) {
                            grid.occupied.set(i, j, true);
                        }
                    }
                }
            }
        }
        let occupied_cells = (0..ah).flat_map(|j| (0..aw).map(move |i| Cell::new(i, j)));
        let occupied_cells =
            occupied_cells.filter(|&c| aerial.occupancy(c) == Some(Occupancy::Occupied));
        for p in splat_points(aerial, occupied_cells, r) {
            if let Some(c) = grid.cell_of(p) {
                grid.occupied.set(c.i as usize, c.j as usize, true);
            }
        }
        grid.inflate();
        Ok(grid)
    }

    /// The same grid with more obstacles: every cell that a square of side
    /// `2 half_side_m` centred on one of `points` (world x, y) overlaps
    /// becomes occupied, and the inflation is redone.
    pub fn with_obstacles(&self, points: impl IntoIterator<Item = Vec2>, half_side_m: f32) -> Self {
        let mut out = self.clone();
        let h = half_side_m.max(0.0);
        let r = self.config.resolution_m;
        for p in points {
            if !p.is_finite() {
                continue;
            }
            let lo = ((p - Vec2::splat(h) - self.origin_m) / r).floor();
            let hi = ((p + Vec2::splat(h) - self.origin_m) / r).floor();
            let (i0, j0) = (lo.x.max(0.0) as usize, lo.y.max(0.0) as usize);
            if hi.x < 0.0 || hi.y < 0.0 {
                continue;
            }
            let i1 = (hi.x as usize).min(self.width.saturating_sub(1));
            let j1 = (hi.y as usize).min(self.height.saturating_sub(1));
            for j in j0..=j1 {
                for i in i0..=i1 {
                    out.occupied.set(i, j, true);
                }
            }
        }
        out.inflate();
        out
    }

    /// The same grid with the obstacles within `radius_m` of `center`
    /// (world x, y) taken out and the inflation redone: the last metres to
    /// a door lie under eaves or a porch roof that the aerial image calls
    /// roof, and are planned on the voxel map instead.
    pub fn without_obstacles_near(&self, center: Vec2, radius_m: f32) -> Self {
        if !(center.is_finite() && radius_m > 0.0) {
            return self.clone();
        }
        self.without_obstacles_where(|c| c.distance(center) <= radius_m)
    }

    /// The same grid with the obstacles whose cell centre (world x, y)
    /// `open` accepts taken out, and the inflation redone once.
    pub fn without_obstacles_where(&self, open: impl Fn(Vec2) -> bool) -> Self {
        let mut out = self.clone();
        for j in 0..self.height {
            for i in 0..self.width {
                if open(self.cell_center(GridCell::new(i as u32, j as u32))) {
                    out.occupied.set(i, j, false);
                }
            }
        }
        out.inflate();
        out
    }

    fn inflate(&mut self) {
        let r = f64::from(self.config.resolution_m);
        let obstacles = if self.config.unseen_is_free {
            self.occupied.clone()
        } else {
            PixelMask::from_fn(self.width, self.height, |i, j| {
                self.occupied.get(i, j) || self.unseen.get(i, j)
            })
        };
        let d = distance_transform(
            &obstacles,
            PixelSpacing {
                along_u: r,
                along_v: r,
            },
        );
        let limit =
            self.config.inflation_m() + self.config.resolution_m * std::f32::consts::FRAC_1_SQRT_2;
        self.blocked = PixelMask::from_fn(self.width, self.height, |i, j| {
            d.get(i, j).is_some_and(|x| x < limit)
        });
    }

    /// Columns.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Cell side (m).
    pub fn resolution_m(&self) -> f32 {
        self.config.resolution_m
    }

    /// World (x, y) of the corner of cell `(0, 0)`.
    pub fn origin_m(&self) -> Vec2 {
        self.origin_m
    }

    /// The configuration the grid was built with.
    pub fn config(&self) -> &GridConfig {
        &self.config
    }

    /// The cell holding the world point (x, y), `None` outside.
    pub fn cell_of(&self, p: Vec2) -> Option<GridCell> {
        let q = ((p - self.origin_m) / self.config.resolution_m).floor();
        if !q.is_finite() || q.x < 0.0 || q.y < 0.0 {
            return None;
        }
        let (i, j) = (q.x as usize, q.y as usize);
        (i < self.width && j < self.height).then(|| GridCell::new(i as u32, j as u32))
    }

    /// World (x, y) of a cell's centre.
    pub fn cell_center(&self, c: GridCell) -> Vec2 {
        self.origin_m + (Vec2::new(c.i as f32, c.j as f32) + 0.5) * self.config.resolution_m
    }

    /// Whether the cell holds an obstacle (seen from above or added).
    pub fn is_occupied(&self, c: GridCell) -> bool {
        self.occupied.get(c.i as usize, c.j as usize)
    }

    /// Whether the aerial image did not cover the cell.
    pub fn is_unseen(&self, c: GridCell) -> bool {
        self.unseen.get(c.i as usize, c.j as usize)
    }

    /// Whether the drone's centre may not be in the cell (inflated obstacle,
    /// or outside the grid).
    pub fn is_blocked(&self, c: GridCell) -> bool {
        (c.i as usize) >= self.width
            || (c.j as usize) >= self.height
            || self.blocked.get(c.i as usize, c.j as usize)
    }

    /// Whether the world point's cell is free (inside the grid, not blocked).
    pub fn is_free_at(&self, p: Vec2) -> bool {
        self.cell_of(p).is_some_and(|c| !self.is_blocked(c))
    }

    /// The free cell nearest to `c` (by centre distance) within `radius_m`,
    /// `c` itself when it is free.
    pub fn nearest_free(&self, c: GridCell, radius_m: f32) -> Option<GridCell> {
        if !self.is_blocked(c) {
            return Some(c);
        }
        let n = (radius_m / self.config.resolution_m).floor().max(0.0) as i64;
        let mut best: Option<(i64, GridCell)> = None;
        for dj in -n..=n {
            for di in -n..=n {
                let d2 = di * di + dj * dj;
                if d2 > n * n || best.is_some_and(|(b, _)| b <= d2) {
                    continue;
                }
                let (i, j) = (i64::from(c.i) + di, i64::from(c.j) + dj);
                if i < 0 || j < 0 {
                    continue;
                }
                let q = GridCell::new(i as u32, j as u32);
                if !self.is_blocked(q) {
                    best = Some((d2, q));
                }
            }
        }
        best.map(|(_, q)| q)
    }

    /// Whether the straight segment between two world points crosses only
    /// free cells (sampled at a quarter cell).
    pub fn segment_is_free(&self, a: Vec2, b: Vec2) -> bool {
        let steps = ((b - a).length() / (0.25 * self.config.resolution_m)).ceil() as usize;
        (0..=steps.max(1)).all(|k| self.is_free_at(a.lerp(b, k as f32 / steps.max(1) as f32)))
    }
}

fn check_size(width: usize, height: usize, config: &GridConfig) -> Result<(), RouteError> {
    if width == 0 || height == 0 || width.saturating_mul(height) > config.max_cells {
        return Err(RouteError::GridTooLarge {
            width,
            height,
            resolution_m: config.resolution_m,
            max_cells: config.max_cells,
        });
    }
    Ok(())
}

/// World (x, y) points covering each of the aerial `cells`, dense enough that
/// every square of side `spacing_m` they overlap holds one: the cell centre
/// when the aerial cells are fine, a k x k lattice inside each when coarse.
pub(crate) fn splat_points(
    aerial: &AerialOccupancyGrid,
    cells: impl Iterator<Item = Cell>,
    spacing_m: f32,
) -> Vec<Vec2> {
    let k = ((aerial.resolution_m() * std::f32::consts::SQRT_2 / spacing_m).ceil() as usize).max(1);
    let mut out = Vec::new();
    for c in cells {
        let p: Vec3 = aerial.cell_to_world(c);
        if k == 1 {
            out.push(p.truncate());
            continue;
        }
        // The cell's sides in the world: the steps to its neighbours (the
        // grid extrapolates past its last column and row).
        let ei = (aerial.cell_to_world(Cell::new(c.i + 1, c.j)) - p).truncate();
        let ej = (aerial.cell_to_world(Cell::new(c.i, c.j + 1)) - p).truncate();
        for b in 0..k {
            for a in 0..k {
                let (fa, fb) = (
                    (a as f32 + 0.5) / k as f32 - 0.5,
                    (b as f32 + 0.5) / k as f32 - 0.5,
                );
                out.push(p.truncate() + ei * fa + ej * fb);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::route::test_scenes::scene;

    #[test]
    fn resampling_keeps_obstacles_and_the_view_at_any_yaw() {
        for yaw in [0.0f32, 0.4, 1.3] {
            let (_, aerial) = scene(yaw);
            let g = PlanningGrid::from_aerial(&aerial, GridConfig::default()).unwrap();
            // The house's corner block (world (0..6, 0..6)) is occupied and blocked.
            let c = g.cell_of(Vec2::new(2.0, 2.0)).unwrap();
            assert!(g.is_occupied(c) && g.is_blocked(c), "yaw {yaw}");
            // The inner corner of the L is open ground.
            let free = g.cell_of(Vec2::new(9.0, 9.0)).unwrap();
            assert!(!g.is_occupied(free) && !g.is_blocked(free), "yaw {yaw}");
            // Just outside the inflation of the wall at x = 12 (house 0..12 along y 0..6).
            let near = g.cell_of(Vec2::new(12.5, 3.0)).unwrap();
            let clear = g.cell_of(Vec2::new(13.2, 3.0)).unwrap();
            assert!(g.is_blocked(near) && !g.is_blocked(clear), "yaw {yaw}");
            // The one-pixel tree survives.
            let tree = g.cell_of(Vec2::new(-6.0, 9.0)).unwrap();
            assert!(g.is_occupied(tree), "yaw {yaw}");
            // Far outside the aerial image: unseen and blocked.
            let out = g.cell_of(g.origin_m() + Vec2::splat(0.1)).unwrap();
            assert!(g.is_unseen(out) && g.is_blocked(out), "yaw {yaw}");
        }
    }

    #[test]
    fn obstacles_near_a_point_come_out_and_the_rest_stay() {
        let (_, aerial) = scene(0.3);
        let g = PlanningGrid::from_aerial(&aerial, GridConfig::default()).unwrap();
        // Open 1.5 m round a point on the wall x = 12 of the house (0..12, 0..6).
        let opened = g.without_obstacles_near(Vec2::new(12.0, 3.0), 1.5);
        let at =
            |g: &PlanningGrid, x: f32, y: f32| g.is_blocked(g.cell_of(Vec2::new(x, y)).unwrap());
        assert!(at(&g, 12.5, 3.0) && !at(&opened, 12.5, 3.0));
        assert!(at(&g, 11.5, 3.0) && !at(&opened, 11.5, 3.0));
        // Outside the disc the house still blocks, its inflation redone.
        assert!(at(&opened, 12.5, 0.5) && at(&opened, 8.0, 3.0));
        assert!(
            at(&opened, 10.7, 3.0),
            "the house beyond the disc is still inflated into it"
        );
    }

    #[test]
    fn a_strip_opened_through_a_block_is_a_way_through_it() {
        // A 4 m wide block across the grid; a strip 0.9 m either side of
        // x = 5 opened through it (the door approach's grid: 0.1 m margin).
        let config = GridConfig {
            inflation_margin_m: 0.1,
            ..GridConfig::default()
        };
        let g = PlanningGrid::open(Vec2::ZERO, 50, 50, config).unwrap();
        let block: Vec<Vec2> = (0..50)
            .flat_map(|i| (20..40).map(move |j| Vec2::new(i as f32 * 0.2, j as f32 * 0.2)))
            .collect();
        let walled = g.with_obstacles(block, 0.1);
        let (a, b) = (Vec2::new(5.0, 1.0), Vec2::new(5.0, 9.0));
        assert!(crate::route::find_path(&walled, a, b, 0.5).is_err());
        let opened = walled.without_obstacles_where(|c| (c.x - 5.0).abs() <= 0.9);
        let path = crate::route::find_path(&opened, a, b, 0.5).unwrap();
        assert!(path.iter().all(|p| (p.x - 5.0).abs() < 0.3), "{path:?}");
        // Beside the strip the block still stands, inflated.
        assert!(!opened.is_free_at(Vec2::new(3.0, 6.0)));
    }

    #[test]
    fn added_obstacles_and_nearest_free() {
        let g = PlanningGrid::open(Vec2::ZERO, 50, 50, GridConfig::default()).unwrap();
        assert!(g.segment_is_free(Vec2::new(1.0, 5.0), Vec2::new(9.0, 5.0)));
        let h = g.with_obstacles([Vec2::new(5.0, 5.0)], 0.05);
        assert!(h.is_occupied(h.cell_of(Vec2::new(5.0, 5.0)).unwrap()));
        assert!(!h.segment_is_free(Vec2::new(1.0, 5.0), Vec2::new(9.0, 5.0)));
        // 0.7 m inflation (+ half a diagonal): 5.8 m is blocked, 6.0 m is not.
        assert!(!h.is_free_at(Vec2::new(5.7, 5.1)) && h.is_free_at(Vec2::new(6.0, 5.1)));
        let c = h.cell_of(Vec2::new(5.1, 5.1)).unwrap();
        let f = h.nearest_free(c, 1.5).unwrap();
        assert!(!h.is_blocked(f));
        assert!((h.cell_center(f) - Vec2::new(5.1, 5.1)).length() <= 1.0);
        assert_eq!(h.nearest_free(c, 0.3), None);
        assert!(h.cell_of(Vec2::new(-0.1, 3.0)).is_none());
        assert!(PlanningGrid::open(Vec2::ZERO, 0, 5, GridConfig::default()).is_err());
    }
}
