//! Frontier exploration (Yamauchi, "A frontier-based approach for autonomous
//! exploration", CIRA 1997): the paper's baseline for finding the front door.
//!
//! The stereo voxel map is projected onto the planning grid: a column is
//! *occupied* when a voxel the drone's sphere would sweep at its flight
//! height (`FrontierConfig::obstacle_band_m` above the ground) is occupied,
//! *free* when a voxel of the wider `band_m` was seen free and none is
//! occupied, *unknown* otherwise. The bands differ because the front camera
//! at 1.5 m sees most columns only low down, on its rays to the ground, and
//! because stereo's noise on a lawn stands a few decimetres up: counted as
//! obstacles it walls the drone in. A *frontier* cell is a free cell beside an unknown
//! one; 8-connected frontier cells form a cluster; clusters smaller than
//! `min_cluster_cells` are noise. The goal is the cluster nearest the drone
//! by path length on the grid (aerial obstacles and the map's occupied
//! columns, inflated), at its cell nearest the cluster's centroid, and only
//! frontiers within `radius_m` of the descent spot count.
//!
//! Two failures of ROS's `explore_lite` are designed out:
//! * **Stopping with "no frontiers" while reachable unknown space remains.**
//!   The drone's own column and every column it has flown through are free
//!   ([`Explorer::flown`]), so an empty map round the drone is a frontier,
//!   not the end; a frontier is never dropped for being small when it is
//!   the only one left ([`Explorer::next_goal`] falls back to any size);
//!   and at each goal the drone looks along the frontier's outward
//!   direction ([`ExploreStep::Goal`]'s `facing`) before the goal counts
//!   as served, so a frontier beside or behind a narrow camera's view is
//!   looked at, not passed.
//! * **Oscillating between two goals.** A goal is kept (following its
//!   cluster as the map grows) until it is reached, its frontier is seen on
//!   the way, or the mission gives up on it; a served or abandoned goal is
//!   blacklisted (`blacklist_radius_m`), so the drone never turns back
//!   toward a frontier it has already served.

use crate::descent::components::Connectivity;
use crate::route::grid::{GridCell, PlanningGrid};
use crate::route::search::successors;
use doorstep_mapping::{VoxelMap, VoxelState};
use glam::Vec2;
use serde::{Deserialize, Serialize};

/// The explorer's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct FrontierConfig {
    /// Only frontiers within this distance of the descent spot count (m).
    /// The paper's baseline explores "within a fixed radius"; 15 m covers
    /// the front of a house 20 m wide and its sides from a spot in front.
    pub radius_m: f32,
    /// The heights above the ground whose free voxels make a column free
    /// (m): from above the ground to above the drone's top.
    pub band_m: (f32, f32),
    /// The heights above the ground whose occupied voxels make a column
    /// occupied (m): the drone's sphere (0.4 m) and the grid's margin
    /// (0.3 m) round the route's 1.5 m.
    pub obstacle_band_m: (f32, f32),
    /// Clusters smaller than this many cells are noise, unless no other
    /// cluster is left.
    pub min_cluster_cells: usize,
    /// A goal this near the drone is reached (m); the mission's test.
    pub reached_m: f32,
    /// A goal stays while a frontier cell is this near it (m).
    pub keep_m: f32,
    /// No new goal this near a blacklisted one (m).
    pub blacklist_radius_m: f32,
}

impl Default for FrontierConfig {
    fn default() -> Self {
        Self {
            radius_m: 15.0,
            band_m: (0.3, 2.2),
            obstacle_band_m: (0.8, 2.2),
            min_cluster_cells: 4,
            reached_m: 0.6,
            keep_m: 0.8,
            blacklist_radius_m: 1.0,
        }
    }
}

impl FrontierConfig {
    /// Checks the values; the message names the bad field.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("frontier.radius_m", self.radius_m),
            ("frontier.reached_m", self.reached_m),
            ("frontier.keep_m", self.keep_m),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be positive, got {v}"));
            }
        }
        if !(self.blacklist_radius_m.is_finite() && self.blacklist_radius_m >= 0.0) {
            return Err(format!(
                "frontier.blacklist_radius_m must be at least 0, got {}",
                self.blacklist_radius_m
            ));
        }
        for (name, (lo, hi)) in [
            ("band_m", self.band_m),
            ("obstacle_band_m", self.obstacle_band_m),
        ] {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(format!(
                    "frontier.{name} must be two finite heights, low first, got ({lo}, {hi})"
                ));
            }
        }
        Ok(())
    }
}

/// A column of the projected map.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Column {
    /// Nothing in the band observed.
    Unknown,
    /// Observed free in the band, nothing occupied.
    Free,
    /// Something occupied in the band.
    Occupied,
}

/// The voxel map projected onto the planning grid's cells.
#[derive(Debug, Clone, PartialEq)]
pub struct ProjectedMap {
    width: usize,
    height: usize,
    columns: Vec<Column>,
}

impl ProjectedMap {
    /// The column of cell `c`; outside the grid, unknown.
    pub fn get(&self, c: GridCell) -> Column {
        let (i, j) = (c.i as usize, c.j as usize);
        if i >= self.width || j >= self.height {
            return Column::Unknown;
        }
        self.columns[j * self.width + i]
    }

    fn set(&mut self, c: GridCell, col: Column) {
        let (i, j) = (c.i as usize, c.j as usize);
        if i < self.width && j < self.height {
            self.columns[j * self.width + i] = col;
        }
    }

    /// How many columns are in each state: (unknown, free, occupied).
    pub fn counts(&self) -> (usize, usize, usize) {
        let n = |s| self.columns.iter().filter(|&&c| c == s).count();
        (n(Column::Unknown), n(Column::Free), n(Column::Occupied))
    }
}

/// Projects the voxels of the bands above `ground_z` onto `grid`'s cells
/// (see the module docs).
pub fn project(
    voxels: &VoxelMap,
    grid: &PlanningGrid,
    ground_z: f32,
    config: &FrontierConfig,
) -> ProjectedMap {
    let mut map = ProjectedMap {
        width: grid.width(),
        height: grid.height(),
        columns: vec![Column::Unknown; grid.width() * grid.height()],
    };
    let band = |(lo, hi): (f32, f32)| (ground_z + lo)..=(ground_z + hi);
    let (free_band, obstacle_band) = (band(config.band_m), band(config.obstacle_band_m));
    for (key, state, _) in voxels.known_voxels() {
        let p = voxels.voxel_center(key);
        let Some(c) = grid.cell_of(p.truncate()) else {
            continue;
        };
        match (state, map.get(c)) {
            (VoxelState::Occupied, _) if obstacle_band.contains(&p.z) => {
                map.set(c, Column::Occupied)
            }
            (VoxelState::Free, Column::Unknown) if free_band.contains(&p.z) => {
                map.set(c, Column::Free)
            }
            _ => {}
        }
    }
    map
}

/// One cluster of frontier cells.
#[derive(Debug, Clone, PartialEq)]
pub struct Frontier {
    /// Its cells.
    pub cells: Vec<GridCell>,
    /// Where to fly: its cell nearest its centroid (world x, y).
    pub goal: Vec2,
    /// Which way the unknown lies from it (unit, world x, y): the mean
    /// direction from its cells to their unknown neighbours.
    pub facing: Vec2,
    /// Path length from the drone to the goal on the grid (m).
    pub distance_m: f32,
}

/// A start this far from the drone at most, when its own cell is blocked (m).
pub const START_SNAP_M: f32 = 3.0;

/// The frontier clusters within `config.radius_m` of `center` that the
/// drone at `here` can reach on `grid`, nearest first (ties: row-major
/// order of the goal cell, for determinism); `None` when no free cell is
/// within [`START_SNAP_M`] of the drone to search from.
pub fn frontiers(
    map: &ProjectedMap,
    grid: &PlanningGrid,
    here: Vec2,
    center: Vec2,
    config: &FrontierConfig,
) -> Option<Vec<Frontier>> {
    let (w, h) = (grid.width(), grid.height());
    let is_frontier = |c: GridCell| {
        map.get(c) == Column::Free
            && !grid.is_blocked(c)
            && grid.cell_center(c).distance(center) <= config.radius_m
            && neighbours(c, Connectivity::Four, w, h).any(|n| map.get(n) == Column::Unknown)
    };
    // Path lengths from the drone over the grid's free cells.
    let start = grid
        .cell_of(here)
        .and_then(|c| grid.nearest_free(c, START_SNAP_M))?;
    let reach = pathfinding::directed::dijkstra::dijkstra_all(&start, |&c| successors(grid, c));
    let cost_m = |c: GridCell| -> Option<f32> {
        if c == start {
            return Some(0.0);
        }
        reach
            .get(&c)
            .map(|&(_, cost)| cost as f32 / 1000.0 * grid.resolution_m())
    };
    let mut seen = vec![false; w * h];
    let mut out = Vec::new();
    for j in 0..h as u32 {
        for i in 0..w as u32 {
            let c = GridCell::new(i, j);
            if seen[j as usize * w + i as usize] || !is_frontier(c) {
                continue;
            }
            // Flood the 8-connected cluster.
            let mut cells = Vec::new();
            let mut stack = vec![c];
            seen[j as usize * w + i as usize] = true;
            while let Some(q) = stack.pop() {
                cells.push(q);
                for n in neighbours(q, Connectivity::Eight, w, h) {
                    let k = n.j as usize * w + n.i as usize;
                    if !seen[k] && is_frontier(n) {
                        seen[k] = true;
                        stack.push(n);
                    }
                }
            }
            let centroid =
                cells.iter().map(|&q| grid.cell_center(q)).sum::<Vec2>() / cells.len() as f32;
            // The reachable cell nearest the centroid; a cluster no cell of
            // which is reachable is not a goal.
            let goal = cells
                .iter()
                .filter_map(|&q| cost_m(q).map(|d| (q, d)))
                .min_by(|a, b| {
                    let da = grid.cell_center(a.0).distance_squared(centroid);
                    let db = grid.cell_center(b.0).distance_squared(centroid);
                    da.total_cmp(&db).then(a.0.cmp(&b.0))
                });
            if let Some((g, d)) = goal {
                cells.sort();
                let goal = grid.cell_center(g);
                let outward: Vec2 = cells
                    .iter()
                    .flat_map(|&q| {
                        neighbours(q, Connectivity::Four, w, h)
                            .filter(|&n| map.get(n) == Column::Unknown)
                            .map(move |n| grid.cell_center(n) - grid.cell_center(q))
                    })
                    .sum();
                // Unknown all round (the drone's own column in an empty
                // map): face away from the descent spot.
                let facing = if outward.length() > 1e-3 {
                    outward.normalize()
                } else {
                    (goal - center).try_normalize().unwrap_or(Vec2::X)
                };
                out.push(Frontier {
                    cells,
                    goal,
                    facing,
                    distance_m: d,
                });
            }
        }
    }
    out.sort_by(|a, b| {
        a.distance_m
            .total_cmp(&b.distance_m)
            .then(a.cells[0].cmp(&b.cells[0]))
    });
    Some(out)
}

/// The cells next to `c` inside a `w` x `h` grid, under `connectivity`
/// (the descent's segment neighbours).
fn neighbours(
    c: GridCell,
    connectivity: Connectivity,
    w: usize,
    h: usize,
) -> impl Iterator<Item = GridCell> {
    crate::descent::components::neighbours(connectivity)
        .iter()
        .filter_map(move |&(di, dj)| offset(c, (di as i64, dj as i64), w, h))
}

fn offset(c: GridCell, (di, dj): (i64, i64), w: usize, h: usize) -> Option<GridCell> {
    let (i, j) = (i64::from(c.i) + di, i64::from(c.j) + dj);
    (i >= 0 && j >= 0 && (i as usize) < w && (j as usize) < h)
        .then(|| GridCell::new(i as u32, j as u32))
}

/// What [`Explorer::prepare`] makes: the map with the flown columns free,
/// and the planning grid with its occupied columns.
#[derive(Debug, Clone, PartialEq)]
pub struct Prepared {
    /// The projected map, the drone's flown columns free.
    pub map: ProjectedMap,
    /// The planning grid with the map's occupied columns, inflated.
    pub grid: PlanningGrid,
}

/// What the explorer asks for next.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ExploreStep {
    /// Fly to `point` (world x, y), and there look along `facing` (unit),
    /// into the unknown; then say [`Explorer::reached`].
    Goal {
        /// Where.
        point: Vec2,
        /// Which way to look there.
        facing: Vec2,
    },
    /// No reachable frontier is left within the radius: the area is explored.
    Explored,
    /// No free cell near the drone to search from (the map closes round it):
    /// nothing is decided; the next look may open it.
    Stuck,
}

/// The explorer's memory: the descent spot it explores round, where the drone
/// has flown, its goal and the goals it is done with.
#[derive(Debug, Clone, PartialEq)]
pub struct Explorer {
    config: FrontierConfig,
    center: Vec2,
    goal: Option<(Vec2, Vec2)>,
    blacklist: Vec<Vec2>,
    flown: Vec<Vec2>,
}

impl Explorer {
    /// An explorer round `center` (the descent spot, world x, y).
    pub fn new(center: Vec2, config: FrontierConfig) -> Result<Self, String> {
        config.validate()?;
        Ok(Self {
            config,
            center,
            goal: None,
            blacklist: Vec::new(),
            flown: Vec::new(),
        })
    }

    /// The current goal.
    pub fn goal(&self) -> Option<Vec2> {
        self.goal.map(|(g, _)| g)
    }

    /// Goals reached or given up, in order.
    pub fn blacklist(&self) -> &[Vec2] {
        &self.blacklist
    }

    /// The drone has been at `p`: its column is free space (the drone's own
    /// sphere stood there), whatever the camera saw.
    pub fn flown(&mut self, p: Vec2) {
        if self
            .flown
            .last()
            .is_none_or(|q| q.distance(p) >= 0.5 * self.config.reached_m)
        {
            self.flown.push(p);
        }
    }

    /// The drone is at the goal and has looked along its facing: the goal
    /// is served, and never chosen again.
    pub fn reached(&mut self) {
        if let Some((g, _)) = self.goal.take() {
            self.blacklist.push(g);
        }
    }

    /// The mission gives the current goal up (no path, blocked, too long):
    /// it is never chosen again either.
    pub fn abandon(&mut self) {
        self.reached();
    }

    /// The map with every column the drone has flown through free (its
    /// sphere stood there: an occupied voxel there is stereo's noise), and
    /// `aerial` (the planning grid from above) with the map's occupied
    /// columns added and inflated: what the explorer searches and plans on.
    pub fn prepare(&self, map: &ProjectedMap, aerial: &PlanningGrid) -> Prepared {
        let mut map = map.clone();
        for &p in &self.flown {
            if let Some(c) = aerial.cell_of(p) {
                map.set(c, Column::Free);
            }
        }
        let occupied: Vec<Vec2> = (0..map.height as u32)
            .flat_map(|j| (0..map.width as u32).map(move |i| GridCell::new(i, j)))
            .filter(|&c| map.get(c) == Column::Occupied)
            .map(|c| aerial.cell_center(c))
            .collect();
        // Just under half a cell: the column's own cell, not its neighbours.
        let grid = aerial.with_obstacles(occupied, 0.45 * aerial.resolution_m());
        Prepared { map, grid }
    }

    /// The goal to fly to from `here`, given the map so far and the
    /// planning grid from above.
    pub fn next_goal(
        &mut self,
        map: &ProjectedMap,
        aerial: &PlanningGrid,
        here: Vec2,
    ) -> ExploreStep {
        let prepared = self.prepare(map, aerial);
        self.next_goal_on(&prepared, here)
    }

    /// [`Explorer::next_goal`] on a map and grid [`Explorer::prepare`] made
    /// (since the drone last flew): a caller that plans on the same grid,
    /// or asks again after giving a goal up, prepares once.
    pub fn next_goal_on(&mut self, prepared: &Prepared, here: Vec2) -> ExploreStep {
        let (map, grid) = (&prepared.map, &prepared.grid);
        let Some(all) = frontiers(map, grid, here, self.center, &self.config) else {
            return ExploreStep::Stuck;
        };
        if let Some((g, _)) = self.goal {
            // Kept while its frontier is there, moved to the frontier cell
            // nearest it as the map grows (not to its cluster's centre,
            // which jumps when clusters merge or split): no switching to
            // another goal that has come a little nearer (the oscillation).
            let nearest = all
                .iter()
                .flat_map(|f| f.cells.iter().map(move |&c| (f, grid.cell_center(c))))
                .filter(|(_, p)| p.distance(g) <= self.config.keep_m)
                .min_by(|a, b| a.1.distance(g).total_cmp(&b.1.distance(g)));
            if let Some((f, point)) = nearest {
                self.goal = Some((point, f.facing));
                return ExploreStep::Goal {
                    point,
                    facing: f.facing,
                };
            }
            // Its frontier was seen on the way: nothing left to serve there,
            // and nothing to hold against the next goal.
            self.goal = None;
        }
        let allowed = |f: &&Frontier| {
            self.blacklist
                .iter()
                .all(|b| b.distance(f.goal) > self.config.blacklist_radius_m)
        };
        let pick = all
            .iter()
            .filter(allowed)
            .find(|f| f.cells.len() >= self.config.min_cluster_cells)
            .or_else(|| all.iter().find(allowed));
        match pick {
            Some(f) => {
                self.goal = Some((f.goal, f.facing));
                ExploreStep::Goal {
                    point: f.goal,
                    facing: f.facing,
                }
            }
            None => ExploreStep::Explored,
        }
    }
}

#[cfg(test)]
mod tests;
