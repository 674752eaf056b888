//! Shortest paths on the planning grid: A* (Hart, Nilsson and Raphael 1968)
//! with the `pathfinding` crate, 8-connected, then shortened by line of sight.
//!
//! Moves go to the 8 neighbours at cost 1 or sqrt 2 cells (integers: 1000 and
//! 1414), never through a blocked cell and never across the corner of one
//! (a diagonal move needs both cells beside it free). The octile distance is
//! the heuristic: admissible and consistent on this graph, so the path is a
//! shortest one. A start or goal inside an inflated obstacle moves to the
//! nearest free cell within the snap radius first ([`PlanningGrid::nearest_free`]).
//!
//! The cell path is then pulled tight: from each kept point, the farthest
//! later point reachable in a straight line that the caller accepts
//! (free cells on the grid, and for replanning no voxel hit either).

use super::error::RouteError;
use super::grid::{GridCell, PlanningGrid};
use glam::Vec2;
use pathfinding::directed::astar::astar;

/// Cost of a move to an edge neighbour.
const STRAIGHT_COST: u32 = 1000;
/// Cost of a move to a corner neighbour (sqrt 2, rounded down, so the
/// octile heuristic stays a lower bound).
const DIAGONAL_COST: u32 = 1414;

/// The octile distance between two cells, in move-cost units.
fn octile(a: GridCell, b: GridCell) -> u32 {
    let dx = a.i.abs_diff(b.i);
    let dy = a.j.abs_diff(b.j);
    let (lo, hi) = (dx.min(dy), dx.max(dy));
    STRAIGHT_COST * (hi - lo) + DIAGONAL_COST * lo
}

/// The free neighbours of a cell and the cost of moving to each.
pub(crate) fn successors(grid: &PlanningGrid, c: GridCell) -> Vec<(GridCell, u32)> {
    let free = |di: i64, dj: i64| -> Option<GridCell> {
        let (i, j) = (i64::from(c.i) + di, i64::from(c.j) + dj);
        if i < 0 || j < 0 {
            return None;
        }
        let n = GridCell::new(i as u32, j as u32);
        (!grid.is_blocked(n)).then_some(n)
    };
    let mut out = Vec::with_capacity(8);
    for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
        if let Some(n) = free(di, dj) {
            out.push((n, STRAIGHT_COST));
        }
    }
    for (di, dj) in [(1, 1), (1, -1), (-1, 1), (-1, -1)] {
        if free(di, 0).is_some()
            && free(0, dj).is_some()
            && let Some(n) = free(di, dj)
        {
            out.push((n, DIAGONAL_COST));
        }
    }
    out
}

/// The cell of `p`, moved to the nearest free cell within `snap_radius_m`.
fn free_cell(
    grid: &PlanningGrid,
    p: Vec2,
    snap_radius_m: f32,
    what: &'static str,
) -> Result<GridCell, RouteError> {
    let c = grid
        .cell_of(p)
        .ok_or(RouteError::OutsideGrid { what, point: p })?;
    grid.nearest_free(c, snap_radius_m).ok_or(match what {
        "goal" => RouteError::GoalBlocked {
            point: p,
            snap_radius_m,
        },
        _ => RouteError::StartBlocked {
            point: p,
            snap_radius_m,
        },
    })
}

/// The cells of a shortest 8-connected path from `start` to `goal`
/// (both free cells), inclusive.
pub fn astar_cells(grid: &PlanningGrid, start: GridCell, goal: GridCell) -> Option<Vec<GridCell>> {
    astar(
        &start,
        |&c| successors(grid, c),
        |&c| octile(c, goal),
        |&c| c == goal,
    )
    .map(|(cells, _)| cells)
}

/// A path from `start` to `goal` (world x, y) through free cells: the start,
/// the corners of the tightened cell path, the goal. Ends inside an inflated
/// obstacle are snapped (see the module docs); the path then begins at the
/// true start and ends at the snapped goal's cell centre only when the goal
/// itself is blocked.
pub fn find_path(
    grid: &PlanningGrid,
    start: Vec2,
    goal: Vec2,
    snap_radius_m: f32,
) -> Result<Vec<Vec2>, RouteError> {
    find_path_with(grid, start, goal, snap_radius_m, |a, b| {
        grid.segment_is_free(a, b)
    })
}

/// [`find_path`] with the caller's test of a straight shortcut (the grid's
/// own test is always applied too).
pub fn find_path_with(
    grid: &PlanningGrid,
    start: Vec2,
    goal: Vec2,
    snap_radius_m: f32,
    mut clear: impl FnMut(Vec2, Vec2) -> bool,
) -> Result<Vec<Vec2>, RouteError> {
    if !(start.is_finite() && goal.is_finite()) {
        return Err(RouteError::BadConfig(format!(
            "the path's ends {start} and {goal} must be finite"
        )));
    }
    let s = free_cell(grid, start, snap_radius_m, "start")?;
    let g = free_cell(grid, goal, snap_radius_m, "goal")?;
    let cells = astar_cells(grid, s, g).ok_or_else(|| RouteError::PathBlocked {
        from: start,
        to: goal,
        reason: "the obstacles on the grid separate them".into(),
    })?;
    let mut raw = Vec::with_capacity(cells.len() + 2);
    raw.push(start);
    raw.extend(cells.iter().map(|&c| grid.cell_center(c)));
    if grid.is_free_at(goal) {
        raw.push(goal);
    }
    Ok(shortcut(&raw, |a, b| {
        grid.segment_is_free(a, b) && clear(a, b)
    }))
}

/// Pulls a polyline tight: keeps the first point, then repeatedly the
/// farthest later point that `clear` accepts a straight segment to (the next
/// point when none is accepted), down to the last.
pub fn shortcut(points: &[Vec2], mut clear: impl FnMut(Vec2, Vec2) -> bool) -> Vec<Vec2> {
    let Some(&first) = points.first() else {
        return Vec::new();
    };
    let mut out = vec![first];
    let mut k = 0;
    while k + 1 < points.len() {
        let mut next = k + 1;
        for m in (k + 2..points.len()).rev() {
            if clear(points[k], points[m]) {
                next = m;
                break;
            }
        }
        out.push(points[next]);
        k = next;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::route::config::GridConfig;

    fn walled() -> PlanningGrid {
        // 20 x 10 m; a wall at x = 10 from y = 0 to 8: the way round is north.
        let g = PlanningGrid::open(Vec2::ZERO, 100, 50, GridConfig::default()).unwrap();
        g.with_obstacles((0..80).map(|k| Vec2::new(10.0, 0.1 * k as f32)), 0.05)
    }

    #[test]
    fn astar_finds_the_shortest_way_round_and_keeps_clear() {
        let g = walled();
        let (a, b) = (Vec2::new(5.0, 2.0), Vec2::new(15.0, 2.0));
        let path = find_path(&g, a, b, 1.0).unwrap();
        assert_eq!(path.first(), Some(&a));
        assert_eq!(path.last(), Some(&b));
        for p in path.windows(2) {
            assert!(g.segment_is_free(p[0], p[1]), "{} -> {}", p[0], p[1]);
        }
        // Round the wall's north end (8 m + the 0.7 m inflation).
        assert!(path.iter().any(|p| p.y > 8.7));
        let len: f32 = path.windows(2).map(|p| p[0].distance(p[1])).sum();
        let ideal = 2.0 * ((5.0f32).powi(2) + (6.9f32).powi(2)).sqrt();
        assert!(len < ideal * 1.05 && len > ideal * 0.95, "{len} vs {ideal}");
        // Open space: the straight line.
        let open = PlanningGrid::open(Vec2::ZERO, 100, 50, GridConfig::default()).unwrap();
        assert_eq!(find_path(&open, a, b, 1.0).unwrap(), vec![a, b]);
    }

    #[test]
    fn ends_in_or_out_of_the_grid_are_named() {
        let g = walled();
        assert!(matches!(
            find_path(&g, Vec2::new(-1.0, 2.0), Vec2::new(15.0, 2.0), 1.0),
            Err(RouteError::OutsideGrid { what: "start", .. })
        ));
        assert!(matches!(
            find_path(&g, Vec2::new(5.0, 2.0), Vec2::new(10.0, 2.0), 0.2),
            Err(RouteError::GoalBlocked { .. })
        ));
        // A start just inside the inflation snaps out.
        let p = find_path(&g, Vec2::new(9.5, 2.0), Vec2::new(5.0, 2.0), 1.0).unwrap();
        assert_eq!(p.first(), Some(&Vec2::new(9.5, 2.0)));
        // Sealed off: a box round the goal.
        let ring = (0..400).map(|k| {
            let t = k as f32 / 400.0 * std::f32::consts::TAU;
            Vec2::new(15.0, 5.0) + Vec2::new(t.cos(), t.sin()) * 2.0
        });
        let boxed = g.with_obstacles(ring, 0.05);
        let e = find_path(&boxed, Vec2::new(5.0, 2.0), Vec2::new(15.0, 5.0), 1.0).unwrap_err();
        assert!(matches!(e, RouteError::PathBlocked { .. }));
        assert!(e.to_string().starts_with("path blocked"), "{e}");
    }

    proptest::proptest! {
        #[test]
        fn any_obstacles_any_ends_a_clear_path_or_a_named_error(
            blobs in proptest::collection::vec((0.0f32..12.0, 0.0f32..12.0, 0.0f32..1.5), 0..12),
            a in (-1.0f32..13.0, -1.0f32..13.0),
            b in (-1.0f32..13.0, -1.0f32..13.0),
        ) {
            let open = PlanningGrid::open(Vec2::ZERO, 60, 60, GridConfig::default()).unwrap();
            let points = blobs.iter().flat_map(|&(x, y, r)| {
                (0..16).map(move |k| {
                    let t = k as f32 / 16.0 * std::f32::consts::TAU;
                    Vec2::new(x, y) + Vec2::new(t.cos(), t.sin()) * r
                })
            });
            let g = open.with_obstacles(points, 0.1);
            let (a, b) = (Vec2::new(a.0, a.1), Vec2::new(b.0, b.1));
            match find_path(&g, a, b, 1.0) {
                Ok(path) => {
                    proptest::prop_assert_eq!(path.first(), Some(&a));
                    // Past the first point (the start may be snapped out of an
                    // obstacle) every segment crosses free cells only.
                    for w in path.windows(2).skip(1) {
                        proptest::prop_assert!(g.segment_is_free(w[0], w[1]));
                    }
                    let end = path.last().copied().unwrap_or(a);
                    proptest::prop_assert!(end == b || (end.distance(b) <= 1.0 + g.resolution_m()));
                }
                Err(e) => {
                    let named = matches!(
                        e,
                        RouteError::OutsideGrid { .. }
                            | RouteError::StartBlocked { .. }
                            | RouteError::GoalBlocked { .. }
                            | RouteError::PathBlocked { .. }
                    );
                    proptest::prop_assert!(named, "unexpected error: {}", e);
                }
            }
        }
    }

    #[test]
    fn octile_is_a_lower_bound_of_the_move_costs() {
        let (a, b) = (GridCell::new(0, 0), GridCell::new(3, 1));
        assert_eq!(octile(a, b), 2 * STRAIGHT_COST + DIAGONAL_COST);
        assert!(DIAGONAL_COST as f32 <= STRAIGHT_COST as f32 * std::f32::consts::SQRT_2);
    }
}
