//! The last metres: is the way down from the hover clear of what the front
//! stereo pair saw standing near it, and if not, where a short slide finds
//! room.
//!
//! The aerial segmentation chooses the spot 2.5 m from everything it sees,
//! but it can miss a dark car on dark asphalt (issue 27), and the drone's
//! position estimate may be a metre off the truth by then. The front stereo
//! pair measures relative to the drone's body, so an obstacle it sees is
//! where it is, whatever the estimate's error. At the hover height the
//! mission looks round (docs/mission.md, "the land check") and hands the
//! points here:
//!
//! * points between [`ColumnConfig::min_height_m`] above the ground and
//!   [`ColumnConfig::max_height_m`] stand in the way down; they are binned
//!   into [`ColumnConfig::cell_m`] cells round the axis, and a cell with at
//!   least [`ColumnConfig::min_points`] of them is an obstacle (a stereo
//!   mismatch is a few scattered points; a car's roof is hundreds);
//! * the axis is clear when no obstacle cell lies within
//!   [`ColumnConfig::clearance_m`] (the drone's radius, the wind's push on
//!   the way down, and the cell's size);
//! * otherwise the nearest point within [`ColumnConfig::slide_radius_m`]
//!   that is clear and inside the descent region is the place to slide to,
//!   and with none the drone holds: a hold is a failed delivery, never a
//!   touch.
//!
//! The pair sees nothing nearer than its field of view allows: from 2 m, the
//! top of a 1.6 m car from about 0.5 m off the axis on, the ground from
//! 2.7 m on. So an obstacle shows here by its upper parts, and the ground
//! within the check does not show at all.

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// The column check's parameters; see the module docs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ColumnConfig {
    /// Nothing may stand nearer than this to the way down (m): the drone's
    /// 0.4 m radius, what an obstacle holds out below the part the pair
    /// sees (the simulator's car body stands 0.1-0.2 m out from its cabin
    /// at the sides, and from 2 m the pair sees 1 m up only from 1.3 m
    /// out), the push on the way down and a cell. A car's ends stand
    /// 0.8-1.4 m beyond its cabin, more than this covers: see
    /// docs/mission.md.
    pub clearance_m: f32,
    /// A slide goes where the room is at least the clearance and this (m),
    /// so that the next look round, a little off, still finds it clear.
    pub slide_margin_m: f32,
    /// Points at least this high above the ground stand in the way (m):
    /// above stereo's error on the ground a few metres out.
    pub min_height_m: f32,
    /// Points above this height over the ground are over the drone, not
    /// in its way down (m).
    pub max_height_m: f32,
    /// Cell size of the obstacle bins (m).
    pub cell_m: f32,
    /// A cell with at least this many points is an obstacle.
    pub min_points: usize,
    /// The farthest the drone slides to room (m): within the region and
    /// within what the look round saw well.
    pub slide_radius_m: f32,
}

impl Default for ColumnConfig {
    fn default() -> Self {
        Self {
            clearance_m: 1.2,
            slide_margin_m: 0.2,
            min_height_m: 0.3,
            max_height_m: 2.5,
            cell_m: 0.1,
            min_points: 3,
            slide_radius_m: 1.5,
        }
    }
}

impl ColumnConfig {
    /// How far from the axis a point can matter (m): the slide's reach and
    /// the clearance round it.
    pub fn reach_m(&self) -> f32 {
        self.slide_radius_m + self.clearance_m + self.slide_margin_m + self.cell_m
    }

    /// Checks every number is usable; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        let positive = |name: &str, v: f32| -> Result<(), String> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!(
                    "{name} is {v}: it must be a positive number of metres"
                ))
            }
        };
        positive("clearance_m", self.clearance_m)?;
        positive("max_height_m", self.max_height_m)?;
        if !(self.cell_m.is_finite() && (0.02..=1.0).contains(&self.cell_m)) {
            return Err(format!(
                "cell_m is {}: it must be 0.02-1.0 m (finer cells are noise, and cost \
                 memory as the square)",
                self.cell_m
            ));
        }
        if self.reach_m() > 10.0 {
            return Err(format!(
                "slide_radius_m + clearance_m + slide_margin_m is {:.1} m: the check looks \
                 at most 10 m round the axis",
                self.reach_m()
            ));
        }
        if !(self.slide_margin_m.is_finite() && self.slide_margin_m >= 0.0) {
            return Err(format!(
                "slide_margin_m is {}: it must be 0 or more metres",
                self.slide_margin_m
            ));
        }
        if !(self.min_height_m.is_finite() && self.min_height_m >= 0.0) {
            return Err(format!(
                "min_height_m is {}: it must be 0 or more metres",
                self.min_height_m
            ));
        }
        if self.min_height_m >= self.max_height_m {
            return Err(format!(
                "min_height_m ({}) must be below max_height_m ({})",
                self.min_height_m, self.max_height_m
            ));
        }
        if !(self.slide_radius_m.is_finite() && self.slide_radius_m >= 0.0) {
            return Err(format!(
                "slide_radius_m is {}: it must be 0 or more metres",
                self.slide_radius_m
            ));
        }
        if self.min_points == 0 {
            return Err("min_points is 0: a cell needs at least one point".into());
        }
        Ok(())
    }
}

/// What the check found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ColumnVerdict {
    /// Nothing stands within the clearance.
    Clear {
        /// The nearest obstacle cell's distance from the axis (m; infinite
        /// with none seen).
        nearest_m: f32,
    },
    /// Something stands within the clearance, and a slide finds room.
    Slide {
        /// The nearest obstacle cell's distance from the axis (m).
        nearest_m: f32,
        /// Where to slide to (world x, y).
        to: Vec2,
        /// The nearest obstacle cell's distance from there (m).
        nearest_after_m: f32,
    },
    /// Something stands within the clearance and no point within the slide
    /// radius and the region has room.
    Blocked {
        /// The nearest obstacle cell's distance from the axis (m).
        nearest_m: f32,
    },
}

impl ColumnVerdict {
    /// The nearest obstacle's distance from the axis (m).
    pub fn nearest_m(&self) -> f32 {
        match *self {
            ColumnVerdict::Clear { nearest_m }
            | ColumnVerdict::Slide { nearest_m, .. }
            | ColumnVerdict::Blocked { nearest_m } => nearest_m,
        }
    }
}

/// The obstacle cells round an axis, from points in the world frame.
#[derive(Debug, Clone, PartialEq)]
pub struct ObstacleCells {
    /// Centres of the cells with enough points (world x, y).
    pub cells: Vec<Vec2>,
    /// Points that stood in the way, obstacle cells or not.
    pub standing_points: usize,
}

impl ObstacleCells {
    /// Bins the `points` (world frame) that stand between the config's
    /// heights over `ground_z`, within `extent_m` of `axis`.
    pub fn from_points(
        points: &[Vec3],
        axis: Vec2,
        ground_z: f32,
        extent_m: f32,
        config: &ColumnConfig,
    ) -> Self {
        let n = ((2.0 * extent_m / config.cell_m).ceil() as usize).max(1);
        let origin = axis - Vec2::splat(extent_m);
        let mut counts = vec![0usize; n * n];
        let mut standing_points = 0;
        for p in points {
            let up = p.z - ground_z;
            if !(up >= config.min_height_m && up <= config.max_height_m) {
                continue;
            }
            let rel = (p.truncate() - origin) / config.cell_m;
            if !(rel.x >= 0.0 && rel.y >= 0.0) {
                continue;
            }
            let (i, j) = (rel.x as usize, rel.y as usize);
            if i >= n || j >= n {
                continue;
            }
            standing_points += 1;
            counts[j * n + i] += 1;
        }
        let cells = counts
            .iter()
            .enumerate()
            .filter(|&(_, &c)| c >= config.min_points)
            .map(|(k, _)| {
                let (i, j) = (k % n, k / n);
                origin + (Vec2::new(i as f32, j as f32) + 0.5) * config.cell_m
            })
            .collect();
        Self {
            cells,
            standing_points,
        }
    }

    /// Distance from `p` to the nearest obstacle cell's centre (m;
    /// infinite with none).
    pub fn nearest(&self, p: Vec2) -> f32 {
        self.cells
            .iter()
            .map(|c| c.distance(p))
            .fold(f32::INFINITY, f32::min)
    }
}

/// The check itself (see the module docs): `points` from the look round
/// (world frame), the axis the drone hovers on, the ground's height, and
/// `in_region`, which says whether a ground point (world x, y) is still
/// where the package may go.
pub fn check_column(
    points: &[Vec3],
    axis: Vec2,
    ground_z: f32,
    config: &ColumnConfig,
    in_region: &dyn Fn(Vec2) -> bool,
) -> ColumnVerdict {
    let cells = ObstacleCells::from_points(points, axis, ground_z, config.reach_m(), config);
    check_cells(&cells, axis, config, in_region)
}

/// [`check_column`] on cells already binned (over at least
/// [`ColumnConfig::reach_m`] round `axis`).
pub fn check_cells(
    cells: &ObstacleCells,
    axis: Vec2,
    config: &ColumnConfig,
    in_region: &dyn Fn(Vec2) -> bool,
) -> ColumnVerdict {
    let nearest_m = cells.nearest(axis);
    if nearest_m >= config.clearance_m {
        return ColumnVerdict::Clear { nearest_m };
    }
    // Candidates on the cell lattice about the axis, nearest first; the
    // first with room wins (the shortest slide, so the spot stays where
    // the planner put it as far as it can).
    let steps = (config.slide_radius_m / config.cell_m).floor() as i32;
    let mut candidates: Vec<Vec2> = (-steps..=steps)
        .flat_map(|j| (-steps..=steps).map(move |i| (i, j)))
        .map(|(i, j)| axis + Vec2::new(i as f32, j as f32) * config.cell_m)
        .filter(|p| p.distance(axis) <= config.slide_radius_m + 1e-4)
        .collect();
    candidates.sort_by(|a, b| {
        a.distance(axis)
            .total_cmp(&b.distance(axis))
            .then(a.x.total_cmp(&b.x))
            .then(a.y.total_cmp(&b.y))
    });
    for p in candidates {
        let room = cells.nearest(p);
        if room >= config.clearance_m + config.slide_margin_m && in_region(p) {
            return ColumnVerdict::Slide {
                nearest_m,
                to: p,
                nearest_after_m: room,
            };
        }
    }
    ColumnVerdict::Blocked { nearest_m }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A box's top face as a stereo pair sees it: points every 5 cm over
    /// `[x0, x1] x [y0, y1]` at height `h`.
    fn top_face(x0: f32, x1: f32, y0: f32, y1: f32, h: f32) -> Vec<Vec3> {
        let mut pts = Vec::new();
        let mut x = x0;
        while x <= x1 {
            let mut y = y0;
            while y <= y1 {
                pts.push(Vec3::new(x, y, h));
                y += 0.05;
            }
            x += 0.05;
        }
        pts
    }

    fn anywhere(_: Vec2) -> bool {
        true
    }

    #[test]
    fn open_ground_is_clear() {
        let cfg = ColumnConfig::default();
        // Ground points (0.1 m of stereo noise) and a few stray mismatches.
        let mut pts: Vec<Vec3> = top_face(-3.0, 3.0, -3.0, 3.0, 0.1);
        pts.push(Vec3::new(0.3, 0.2, 1.0));
        pts.push(Vec3::new(-0.4, 0.1, 0.8));
        let v = check_column(&pts, Vec2::ZERO, 0.0, &cfg, &anywhere);
        assert!(matches!(v, ColumnVerdict::Clear { nearest_m } if nearest_m.is_infinite()));
    }

    #[test]
    fn a_car_beside_the_axis_is_slid_away_from() {
        let cfg = ColumnConfig::default();
        // A car's roof 1.6 m up, its edge 0.5 m east of the axis.
        let pts = top_face(0.5, 2.3, -2.0, 2.0, 1.6);
        let v = check_column(&pts, Vec2::ZERO, 0.0, &cfg, &anywhere);
        let ColumnVerdict::Slide {
            nearest_m,
            to,
            nearest_after_m,
        } = v
        else {
            panic!("expected a slide, got {v:?}");
        };
        assert!((0.4..0.6).contains(&nearest_m), "{nearest_m}");
        assert!(to.x < -0.2, "slides away from the car: {to}");
        assert!(nearest_after_m >= cfg.clearance_m + cfg.slide_margin_m);
        assert!(to.length() <= cfg.slide_radius_m + 1e-3);
    }

    #[test]
    fn no_room_in_the_region_holds() {
        let cfg = ColumnConfig::default();
        let pts = top_face(0.5, 2.3, -2.0, 2.0, 1.6);
        // The region ends 0.1 m west of the axis: the slide would leave it.
        let v = check_column(&pts, Vec2::ZERO, 0.0, &cfg, &|p: Vec2| p.x > -0.1);
        assert!(matches!(v, ColumnVerdict::Blocked { nearest_m } if nearest_m < 0.6));
        // With no region at all, nowhere is a place to slide to.
        let v = check_column(&pts, Vec2::ZERO, 0.0, &cfg, &|_| false);
        assert!(matches!(v, ColumnVerdict::Blocked { .. }));
    }

    #[test]
    fn what_stands_over_the_drone_does_not_block_its_way_down() {
        let cfg = ColumnConfig::default();
        // A tree's canopy 3 m up over the axis.
        let pts = top_face(-1.0, 1.0, -1.0, 1.0, 3.0);
        let v = check_column(&pts, Vec2::ZERO, 0.0, &cfg, &anywhere);
        assert!(matches!(v, ColumnVerdict::Clear { .. }), "{v:?}");
    }

    #[test]
    fn heights_count_from_the_ground_not_from_zero() {
        let cfg = ColumnConfig::default();
        // Ground at z = 5 (a raised lot), the car's roof at 6.6.
        let pts = top_face(0.5, 2.3, -2.0, 2.0, 6.6);
        let v = check_column(&pts, Vec2::ZERO, 5.0, &cfg, &anywhere);
        assert!(matches!(v, ColumnVerdict::Slide { .. }), "{v:?}");
        let v = check_column(&pts, Vec2::ZERO, 6.5, &cfg, &anywhere);
        assert!(matches!(v, ColumnVerdict::Clear { .. }), "{v:?}");
    }

    #[test]
    fn bad_numbers_are_named() {
        let cfg = ColumnConfig {
            cell_m: 0.0,
            ..ColumnConfig::default()
        };
        assert!(cfg.validate().unwrap_err().contains("cell_m"));
        let cfg = ColumnConfig {
            min_height_m: 3.0,
            ..ColumnConfig::default()
        };
        assert!(cfg.validate().unwrap_err().contains("max_height_m"));
        assert!(ColumnConfig::default().validate().is_ok());
    }
}
