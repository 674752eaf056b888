//! The explorer on a small ray-cast world: a house in a fenced lot, a camera
//! with the front camera's 90 deg view, the voxel map filled as the mission
//! fills it.

use super::*;
use crate::route::{GridConfig, find_path};
use doorstep_mapping::VoxelMapConfig;
use glam::Vec3;

/// An axis-aligned box standing on the ground (x, y extents, height).
#[derive(Clone, Copy)]
struct Block {
    lo: Vec2,
    hi: Vec2,
    top: f32,
}

/// The distance along a ray to the first box or the ground, if any.
fn hit(blocks: &[Block], o: Vec3, d: Vec3) -> Option<f32> {
    let mut best = (d.z < 0.0).then(|| -o.z / d.z);
    for b in blocks {
        let (lo, hi) = (b.lo.extend(0.0), b.hi.extend(b.top));
        let (mut t0, mut t1) = (0.0f32, f32::INFINITY);
        for a in 0..3 {
            if d[a].abs() < 1e-9 {
                if o[a] < lo[a] || o[a] > hi[a] {
                    t1 = -1.0;
                }
                continue;
            }
            let (ta, tb) = ((lo[a] - o[a]) / d[a], (hi[a] - o[a]) / d[a]);
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
        if t0 <= t1 && t1 > 0.0 && best.is_none_or(|b| t0 < b) {
            best = Some(t0);
        }
    }
    best
}

const RANGE_M: f32 = 6.0;

/// One look of a 90 deg camera at 1.5 m, yaw `yaw`, into `voxels`.
fn look(voxels: &mut VoxelMap, blocks: &[Block], at: Vec2, yaw: f32) {
    let o = at.extend(1.5);
    let mut cloud = Vec::new();
    for ia in 0..31 {
        let az = yaw + (ia as f32 / 30.0 - 0.5) * std::f32::consts::FRAC_PI_2;
        for ie in 0..7 {
            let el = (ie as f32 / 6.0 - 0.5) * 40f32.to_radians();
            let d = Vec3::new(az.cos() * el.cos(), az.sin() * el.cos(), el.sin());
            let t = hit(blocks, o, d).unwrap_or(2.0 * RANGE_M);
            cloud.push(o + d * t);
        }
    }
    voxels.insert_point_cloud(o, &cloud, RANGE_M);
}

fn yaw_of(v: Vec2) -> f32 {
    v.y.atan2(v.x)
}

/// A 10 x 8 m house at the origin in a 24 x 22 m fenced lot.
fn lot() -> Vec<Block> {
    let wall = |lo: (f32, f32), hi: (f32, f32)| Block {
        lo: Vec2::new(lo.0, lo.1),
        hi: Vec2::new(hi.0, hi.1),
        top: 2.0,
    };
    vec![
        Block {
            lo: Vec2::new(-5.0, -4.0),
            hi: Vec2::new(5.0, 4.0),
            top: 4.0,
        },
        wall((-12.0, -11.0), (12.0, -10.8)),
        wall((-12.0, 10.8), (12.0, 11.0)),
        wall((-12.0, -11.0), (-11.8, 11.0)),
        wall((11.8, -11.0), (12.0, 11.0)),
    ]
}

/// The planning grid with the blocks as obstacles seen from above.
fn grid_of(blocks: &[Block]) -> PlanningGrid {
    let open =
        PlanningGrid::open(Vec2::new(-13.0, -12.0), 130, 120, GridConfig::default()).expect("grid");
    let mut points = Vec::new();
    for b in blocks {
        let mut x = b.lo.x;
        while x <= b.hi.x {
            let mut y = b.lo.y;
            while y <= b.hi.y {
                points.push(Vec2::new(x, y));
                y += 0.1;
            }
            x += 0.1;
        }
    }
    open.with_obstacles(points, 0.1)
}

fn voxels() -> VoxelMap {
    VoxelMap::new(VoxelMapConfig::default()).expect("voxel map")
}

/// Flies the explorer from `start` until it says the area is explored or
/// `max_goals` goals are served; returns the goals in order and whether
/// `watch` (a world point) was mapped occupied, and when (goal index).
fn explore(start: Vec2, watch: Vec3, max_goals: usize) -> (Vec<Vec2>, Option<usize>, bool) {
    let blocks = lot();
    let grid = grid_of(&blocks);
    let mut map = voxels();
    let mut explorer = Explorer::new(start, FrontierConfig::default()).expect("config");
    let mut here = start;
    for k in 0..4 {
        look(
            &mut map,
            &blocks,
            here,
            k as f32 * std::f32::consts::FRAC_PI_2,
        );
    }
    let mut goals = Vec::new();
    let mut seen_at = None;
    for _ in 0..max_goals {
        explorer.flown(here);
        let projected = project(&map, &grid, 0.0, &FrontierConfig::default());
        let (point, facing) = match explorer.next_goal(&projected, &grid, here) {
            ExploreStep::Goal { point, facing } => (point, facing),
            ExploreStep::Explored => return (goals, seen_at, true),
            ExploreStep::Stuck => panic!("stuck at {here} with nothing in the way"),
        };
        goals.push(point);
        let Ok(path) = find_path(&grid, here, point, 1.0) else {
            explorer.abandon();
            continue;
        };
        for w in path.windows(2) {
            let (a, b) = (w[0], w[1]);
            let n = ((b - a).length() / 0.5).ceil().max(1.0) as usize;
            for s in 1..=n {
                here = a.lerp(b, s as f32 / n as f32);
                explorer.flown(here);
                look(&mut map, &blocks, here, yaw_of(b - a));
            }
        }
        look(&mut map, &blocks, here, yaw_of(facing));
        explorer.reached();
        if seen_at.is_none() && map.state(watch) == VoxelState::Occupied {
            seen_at = Some(goals.len());
        }
    }
    (goals, seen_at, false)
}

#[test]
fn it_explores_round_the_house_and_sees_the_back_wall_then_stops() {
    // From the front of the house, the back wall's middle is out of sight.
    let start = Vec2::new(0.0, 7.0);
    let back_wall = Vec3::new(0.0, -3.95, 1.5);
    let (goals, seen_at, explored) = explore(start, back_wall, 200);
    assert!(
        seen_at.is_some(),
        "the back wall was never mapped ({} goals: {goals:?})",
        goals.len()
    );
    assert!(explored, "no end after {} goals", goals.len());
    // No goal is chosen twice (the blacklist), so no A-B-A oscillation.
    for (i, a) in goals.iter().enumerate() {
        for b in &goals[..i] {
            assert!(
                a.distance(*b) > FrontierConfig::default().blacklist_radius_m,
                "goal {a} repeats {b}"
            );
        }
    }
}

#[test]
fn an_empty_map_round_the_drone_is_a_frontier_not_the_end() {
    // explore_lite's failure: nothing mapped yet reads as "no frontiers".
    let grid = grid_of(&[]);
    let map = project(&voxels(), &grid, 0.0, &FrontierConfig::default());
    let here = Vec2::new(1.0, 2.0);
    let mut explorer = Explorer::new(here, FrontierConfig::default()).expect("config");
    explorer.flown(here);
    match explorer.next_goal(&map, &grid, here) {
        ExploreStep::Goal { point, .. } => assert!(point.distance(here) < 0.5, "{point}"),
        other => panic!("stopped with the whole map unknown: {other:?}"),
    }
}

#[test]
fn a_goal_is_kept_while_another_frontier_comes_nearer() {
    // A mapped yard walled at 6 m, two unknown pockets 4.5 m either side
    // of the drone.
    let grid = grid_of(&[]);
    let mut projected = ProjectedMap {
        width: grid.width(),
        height: grid.height(),
        columns: vec![Column::Occupied; grid.width() * grid.height()],
    };
    for j in 0..grid.height() as u32 {
        for i in 0..grid.width() as u32 {
            let c = GridCell::new(i, j);
            let p = grid.cell_center(c);
            let pocket = (p - Vec2::new(4.5, 0.0)).length() < 1.0
                || (p - Vec2::new(-4.5, 0.0)).length() < 1.0;
            if p.length() < 6.0 {
                projected.set(
                    c,
                    if pocket {
                        Column::Unknown
                    } else {
                        Column::Free
                    },
                );
            }
        }
    }
    let cfg = FrontierConfig::default();
    let mut explorer = Explorer::new(Vec2::ZERO, cfg).expect("config");
    let first = match explorer.next_goal(&projected, &grid, Vec2::new(0.0, 0.0)) {
        ExploreStep::Goal { point, .. } => point,
        other => panic!("two pockets are unexplored: {other:?}"),
    };
    // The drone drifts 1.5 m toward the other pocket: the goal stays.
    let other_side = Vec2::new(-first.x.signum() * 1.5, 0.0);
    match explorer.next_goal(&projected, &grid, other_side) {
        ExploreStep::Goal { point, .. } => assert_eq!(point, first),
        other => panic!("the pockets are still there: {other:?}"),
    }
    // Served, it is never chosen again: the other pocket is next.
    explorer.reached();
    match explorer.next_goal(&projected, &grid, other_side) {
        ExploreStep::Goal { point, .. } => {
            assert!(point.x * first.x < 0.0, "{point} after {first}")
        }
        other => panic!("the other pocket is unexplored: {other:?}"),
    }
}

#[test]
fn a_drone_walled_in_by_the_map_is_stuck_not_done() {
    // Occupied columns all round, 4 m out and more: no free cell within
    // the start's snap radius once inflated.
    let grid = grid_of(&[]);
    let mut map = ProjectedMap {
        width: grid.width(),
        height: grid.height(),
        columns: vec![Column::Occupied; grid.width() * grid.height()],
    };
    let here = Vec2::new(0.3, 0.0);
    let mut explorer = Explorer::new(here, FrontierConfig::default()).expect("config");
    assert_eq!(explorer.next_goal(&map, &grid, here), ExploreStep::Stuck);
    // The drone's own column is never an obstacle: once flown, it is free.
    explorer.flown(here);
    map.set(grid.cell_of(here).expect("in the grid"), Column::Occupied);
    let prepared = explorer.prepare(&map, &grid).map;
    assert_eq!(
        prepared.get(grid.cell_of(here).expect("in the grid")),
        Column::Free
    );
}

#[test]
fn frontiers_beyond_the_radius_do_not_count() {
    let grid = grid_of(&[]);
    let map = project(&voxels(), &grid, 0.0, &FrontierConfig::default());
    let cfg = FrontierConfig {
        radius_m: 2.0,
        ..FrontierConfig::default()
    };
    let mut explorer = Explorer::new(Vec2::new(-10.0, -10.0), cfg).expect("config");
    // The drone's own column is a frontier, but 14 m from the spot.
    explorer.flown(Vec2::ZERO);
    assert_eq!(
        explorer.next_goal(&map, &grid, Vec2::ZERO),
        ExploreStep::Explored
    );
}

#[test]
fn bad_configs_are_named() {
    let cfg = FrontierConfig {
        band_m: (2.0, 1.0),
        ..FrontierConfig::default()
    };
    let e = Explorer::new(Vec2::ZERO, cfg).expect_err("band upside down");
    assert!(e.contains("band_m"), "{e}");
}
