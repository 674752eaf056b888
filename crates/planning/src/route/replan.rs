//! Replanning the remaining path against the stereo voxel map, so that
//! something the aerial image did not show is flown around, not into.
//!
//! The paper hands this to the ROS navigation stack over its OctoMap. Here:
//! every segment of the remaining path is swept with the drone's sphere
//! through the [`VoxelMap`] ([`VoxelMap::segment_collides`]). When all are
//! clear the path stands ([`Replan::Clear`]). Otherwise the occupied voxels
//! whose centres lie in the drone's height band (the path's heights
//! +- [`ReplanConfig::band_half_height_m`]; the ground and what hangs above stay
//! out) are projected onto the 2D planning grid, which is inflated again, and
//! A* finds a detour from the last clear point before the first blocked
//! segment to the first clear waypoint after it; the detour's shortcuts must
//! pass the voxel check too. The rest of the path is kept, so the route round
//! the house still covers what it covered. This repeats until every segment
//! is clear or [`ReplanConfig::max_detours`] detours have been spliced in.
//!
//! Unknown voxels do not block. Stereo sees only what the front camera has
//! looked at; requiring observed free space would close the route round the
//! corner of every house. The aerial grid stands in for the unseen (its
//! obstacles are already in the planning grid), and the mission replans at
//! 2 Hz or more as the stereo map grows, so a hidden obstacle blocks as soon
//! as it is seen.

use super::config::ReplanConfig;
use super::error::RouteError;
use super::grid::PlanningGrid;
use super::search::find_path_with;
use doorstep_mapping::voxel::{VoxelMap, VoxelState};
use glam::{Vec2, Vec3};

/// What [`replan_path`] decided.
#[derive(Debug, Clone, PartialEq)]
pub enum Replan {
    /// Every segment is clear: keep flying the path as it is.
    Clear,
    /// The path with detours round what the voxel map shows occupied;
    /// every segment of it is clear of the voxel map.
    Detoured {
        /// The new remaining path, from the same first point.
        path: Vec<Vec3>,
        /// How many detours were spliced in.
        detours: usize,
    },
}

/// Checks `remaining` (world, m; the drone's position first) against the
/// voxel map and detours round what blocks it (see the module docs).
/// `grid` is the planning grid the path was planned on: the aerial grid's
/// obstacles, or [`PlanningGrid::open`] to plan on the voxel map alone (the
/// last metres to a door, under the eaves the aerial image calls roof).
pub fn replan_path(
    remaining: &[Vec3],
    voxels: &VoxelMap,
    grid: &PlanningGrid,
    config: &ReplanConfig,
) -> Result<Replan, RouteError> {
    config.validate()?;
    if let Some(bad) = remaining.iter().find(|p| !p.is_finite()) {
        return Err(RouteError::BadConfig(format!(
            "the path has a non-finite point {bad}"
        )));
    }
    let radius = config.drone_radius_m;
    let hits = |a: Vec3, b: Vec3| voxels.segment_collides(a, b, radius);
    let Some(first_hit) = first_blocked_segment(remaining, &hits) else {
        return Ok(Replan::Clear);
    };
    if let Some(&p0) = remaining.first()
        && hits(p0, p0)
    {
        return Err(RouteError::StartInCollision {
            point: p0,
            radius_m: radius,
        });
    }
    let (z_lo, z_hi) = remaining
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.z), hi.max(p.z))
        });
    let band = (z_lo - config.band_half_height_m)..=(z_hi + config.band_half_height_m);
    let half = 0.5 * voxels.resolution_m();
    let in_band = voxels
        .known_voxels()
        .filter(|&(_, state, _)| state == VoxelState::Occupied)
        .map(|(key, _, _)| voxels.voxel_center(key))
        .filter(|c| band.contains(&c.z))
        .map(|c| c.truncate());
    let grid = grid.with_obstacles(in_band, half);

    let mut path = remaining.to_vec();
    let mut detours = 0;
    let mut next_hit = Some(first_hit);
    while let Some(k) = next_hit {
        if detours == config.max_detours {
            return Err(blocked(
                &path,
                k,
                "too many obstacles to detour round one by one",
            ));
        }
        // The detour starts at the last point before the hit that is clear
        // (the first point is: it was checked above).
        let from = (0..=k)
            .rev()
            .find(|&i| !hits(path[i], path[i]))
            .unwrap_or(0);
        let to = (k + 1..path.len())
            .find(|&i| !hits(path[i], path[i]))
            .ok_or_else(|| {
                blocked(
                    &path,
                    k,
                    "the goal is inside what the voxel map shows occupied",
                )
            })?;
        let (a, b) = (path[from], path[to]);
        let height = |t: Vec2| -> f32 {
            let total = a.truncate().distance(b.truncate());
            let f = if total > 0.0 {
                a.truncate().distance(t) / total
            } else {
                0.0
            };
            a.z + (b.z - a.z) * f.clamp(0.0, 1.0)
        };
        let flat = find_path_with(
            &grid,
            a.truncate(),
            b.truncate(),
            config.snap_radius_m,
            |p, q| !hits(p.extend(height(p)), q.extend(height(q))),
        )
        .map_err(|e| match e {
            RouteError::PathBlocked { .. } => {
                blocked(&path, k, "the voxel map's obstacles close every way round")
            }
            other => other,
        })?;
        let mut detour: Vec<Vec3> = flat.iter().map(|&p| p.extend(height(p))).collect();
        if let Some(first) = detour.first_mut() {
            *first = a;
        }
        if detour.last().is_some_and(|l| l.truncate() == b.truncate()) {
            detour.pop();
        }
        if let Some(w) = detour.windows(2).find(|w| hits(w[0], w[1])) {
            return Err(RouteError::PathBlocked {
                from: w[0].truncate(),
                to: w[1].truncate(),
                reason: "the detour on the grid still touches an occupied voxel".into(),
            });
        }
        if detour.last().is_some_and(|&l| hits(l, b)) {
            return Err(blocked(
                &path,
                k,
                "the detour cannot rejoin the path clear of the voxels",
            ));
        }
        let tail = path.split_off(to);
        path.truncate(from);
        path.extend(detour);
        path.extend(tail);
        detours += 1;
        next_hit = first_blocked_segment(&path, &hits);
    }
    Ok(Replan::Detoured { path, detours })
}

/// The index of the first segment `(p[k], p[k + 1])` that collides.
fn first_blocked_segment(path: &[Vec3], hits: &impl Fn(Vec3, Vec3) -> bool) -> Option<usize> {
    path.windows(2).position(|w| hits(w[0], w[1]))
}

fn blocked(path: &[Vec3], k: usize, reason: &str) -> RouteError {
    let at = |i: usize| path.get(i).map_or(Vec2::ZERO, |p| p.truncate());
    RouteError::PathBlocked {
        from: at(k),
        to: path.last().map_or(at(k + 1), |p| p.truncate()),
        reason: reason.into(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::route::config::{GridConfig, RouteConfig};
    use crate::route::footprint::footprint_from_roof_mask;
    use crate::route::test_scenes::{at, roof_mask, scene};
    use crate::route::tour::footprint_route;
    use crate::route::{plan_route_path, to_flight_height};
    use doorstep_mapping::voxel::VoxelMapConfig;

    /// A stereo-seen obstacle: a box of points, inserted from a viewpoint.
    fn insert_box(map: &mut VoxelMap, from: Vec3, lo: Vec3, hi: Vec3) {
        let r = 0.05;
        let n = ((hi - lo) / r).ceil();
        let mut pts = Vec::new();
        for k in 0..=n.z as usize {
            for j in 0..=n.y as usize {
                for i in 0..=n.x as usize {
                    pts.push(lo + Vec3::new(i as f32, j as f32, k as f32) * r);
                }
            }
        }
        map.insert_point_cloud(from, &pts, 20.0);
        map.insert_point_cloud(from, &pts, 20.0);
    }

    fn assert_clear(path: &[Vec3], map: &VoxelMap, radius: f32) {
        for w in path.windows(2) {
            assert!(
                !map.segment_collides(w[0], w[1], radius),
                "{} -> {} collides",
                w[0],
                w[1]
            );
        }
    }

    #[test]
    fn a_clear_path_stands() {
        let g = PlanningGrid::open(Vec2::ZERO, 100, 100, GridConfig::default()).unwrap();
        let map = VoxelMap::new(VoxelMapConfig::default()).unwrap();
        let path = [at(2.0, 2.0), at(8.0, 2.0), at(8.0, 8.0)];
        assert_eq!(
            replan_path(&path, &map, &g, &ReplanConfig::default()),
            Ok(Replan::Clear)
        );
        assert_eq!(
            replan_path(&[], &map, &g, &ReplanConfig::default()),
            Ok(Replan::Clear)
        );
    }

    #[test]
    fn an_obstacle_placed_after_planning_is_flown_around() {
        // Plan the route round the L-house on the aerial grid, as the mission would.
        let (labels, aerial) = scene(0.0);
        let grid = PlanningGrid::from_aerial(&aerial, GridConfig::default()).unwrap();
        let f = footprint_from_roof_mask(&aerial, &roof_mask(&labels), &RouteConfig::default())
            .unwrap();
        let spot = Vec2::new(3.0, -4.0);
        let route = footprint_route(
            &f,
            spot,
            Some(Vec2::new(10.0, 0.0)),
            &RouteConfig::default(),
        )
        .unwrap();
        let planned = to_flight_height(
            &plan_route_path(&grid, spot, &route, &RouteConfig::default())
                .unwrap()
                .points,
            2.0,
        );
        let mut map = VoxelMap::new(VoxelMapConfig::default()).unwrap();
        assert_eq!(
            replan_path(&planned, &map, &grid, &ReplanConfig::default()),
            Ok(Replan::Clear)
        );
        // A stepladder on the route in front of the east wing, 0.6 m square,
        // 0 to 2.5 m tall: the aerial image never saw it.
        insert_box(
            &mut map,
            at(3.0, -4.0),
            Vec3::new(6.7, -2.8, 0.0),
            Vec3::new(7.3, -2.2, 2.5),
        );
        assert!(
            planned
                .windows(2)
                .any(|w| map.segment_collides(w[0], w[1], 0.4))
        );
        let Replan::Detoured { path, detours } =
            replan_path(&planned, &map, &grid, &ReplanConfig::default()).unwrap()
        else {
            panic!("the stepladder was not seen");
        };
        assert!(detours >= 1);
        assert_eq!(path.first(), planned.first());
        assert_eq!(path.last(), planned.last());
        assert_clear(&path, &map, 0.4);
        // It still goes round the house: the east and north sides are on it.
        for side in [Vec2::new(14.5, 3.0), Vec2::new(3.0, 14.5)] {
            assert!(
                path.iter().any(|p| p.truncate().distance(side) < 1.0),
                "{side}"
            );
        }
        // And not through the house.
        assert!(
            path.iter()
                .all(|p| grid.is_free_at(p.truncate()) || p.truncate() == spot)
        );
    }

    #[test]
    fn a_boxed_in_goal_is_path_blocked() {
        let g = PlanningGrid::open(Vec2::ZERO, 100, 100, GridConfig::default()).unwrap();
        let mut map = VoxelMap::new(VoxelMapConfig::default()).unwrap();
        // Four walls round (15, 10), 2 m out, seen from inside.
        let c = Vec3::new(15.0, 10.0, 0.0);
        for (lo, hi) in [
            (Vec3::new(-2.0, -2.0, 0.0), Vec3::new(2.0, -1.9, 3.0)),
            (Vec3::new(-2.0, 1.9, 0.0), Vec3::new(2.0, 2.0, 3.0)),
            (Vec3::new(-2.0, -2.0, 0.0), Vec3::new(-1.9, 2.0, 3.0)),
            (Vec3::new(1.9, -2.0, 0.0), Vec3::new(2.0, 2.0, 3.0)),
        ] {
            insert_box(&mut map, c + Vec3::Z * 2.0, c + lo, c + hi);
        }
        let path = [at(3.0, 10.0), at(15.0, 10.0)];
        let e = replan_path(&path, &map, &g, &ReplanConfig::default()).unwrap_err();
        assert!(matches!(e, RouteError::PathBlocked { .. }), "{e}");
        assert!(e.to_string().starts_with("path blocked"), "{e}");
        // A goal inside an obstacle is blocked too, and so is a drone inside one.
        let e = replan_path(
            &[at(3.0, 10.0), at(15.0, 8.05)],
            &map,
            &g,
            &ReplanConfig::default(),
        );
        assert!(matches!(e, Err(RouteError::PathBlocked { .. })), "{e:?}");
        let e = replan_path(
            &[at(15.0, 8.05), at(3.0, 10.0)],
            &map,
            &g,
            &ReplanConfig::default(),
        );
        assert!(
            matches!(e, Err(RouteError::StartInCollision { .. })),
            "{e:?}"
        );
    }

    #[test]
    fn ground_and_overhangs_out_of_the_band_do_not_block() {
        let g = PlanningGrid::open(Vec2::ZERO, 100, 100, GridConfig::default()).unwrap();
        let mut map = VoxelMap::new(VoxelMapConfig::default()).unwrap();
        // The lawn under the path and a pole across it; the ground alone
        // does not touch the 0.4 m sphere at 2 m.
        insert_box(
            &mut map,
            at(1.0, 1.0) + Vec3::Z * 3.0,
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(19.0, 19.0, 0.05),
        );
        insert_box(
            &mut map,
            at(1.0, 1.0),
            Vec3::new(9.9, 4.0, 0.0),
            Vec3::new(10.1, 4.2, 2.4),
        );
        let path = [at(2.0, 4.1), at(18.0, 4.1)];
        let Replan::Detoured { path: p, .. } =
            replan_path(&path, &map, &g, &ReplanConfig::default()).unwrap()
        else {
            panic!("the pole was not seen");
        };
        assert_clear(&p, &map, 0.4);
        // A short detour: the ground did not close the grid.
        let len: f32 = p.windows(2).map(|w| w[0].distance(w[1])).sum();
        assert!(len < 17.5, "{len}");
    }
}
