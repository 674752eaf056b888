//! The safe descent spot (paper Sec. IV-A, "Safe Descending", with Eq. 7).
//!
//! The paper back-projects pixels with the range-finder height (Eq. 7,
//! `U = h (u - O_x) / f_x`, `V = h (v - O_y) / f_y`, `W = h`), measures the distance
//! from the drone to the closest point of the roof and of every obstacle, and if
//! any is under 2.5 m searches the neighbouring pixels of the descent region for
//! one that is not. We compute the same quantity for every pixel at once:
//!
//! * the **clearance map** is the exact Euclidean distance transform
//!   ([`super::edt`]) of the obstacle mask (roof, vegetation, tree, car, fence,
//!   other), with Eq. 7's metres per pixel (`h / f_x` along `u`, `h / f_y` along
//!   `v`) as the spacing. The image border counts as an obstacle: what lies
//!   beyond it is unknown, so a spot near the edge is not trusted. Distances
//!   are between pixel centres, as the paper measures them in the image (the
//!   true edge of an obstacle may be up to half a pixel nearer, a few
//!   centimetres, well inside the 2.5 m that covers the 2 m drift).
//! * **Obstacles stand up from the ground** ([`elevated_obstacle_mask`]). The
//!   paper back-projects every pixel onto the ground, but what a downward
//!   camera sees of an eave, a crown or a car is its top, `z` above the
//!   ground, and the ray through that top meets the ground farther from the
//!   point under the camera than the obstacle stands: a top `d` from the
//!   nadir is drawn at `d h / (h - z)`. From 20 m, straight above a spot, an
//!   eave 3 m up and 2.1 m away is drawn 2.5 m away, just clear; and a spot
//!   is always confirmed from straight above it, so this error is there at
//!   every release (see docs/descent.md, 'Obstacles that stand up from the
//!   ground', for what it measured). The planner's map
//!   therefore marks, for each obstacle pixel, the ray's ground track from
//!   where it meets the ground up to where it passes the class's outline
//!   height ([`super::config::ObstacleHeights`]): the obstacle is somewhere
//!   on that ray, at most that high, so the track covers its footprint
//!   whatever its height below the prior, and the ground behind it, which the
//!   camera cannot see.
//! * the **spot** is the region pixel nearest the recipient's roof footprint among
//!   those whose clearance is at least `clearance_m + wind_margin_m` (a little
//!   extra against drift when the region offers it), else at least
//!   `clearance_m`; ties go to the pixel nearest the drone, then row-major
//!   order. With no such pixel the answer is [`NoSafeSpot`]: the mission hovers
//!   and reports, it never guesses.
//! * "nearest the footprint" is measured with a lateral penalty when the
//!   house's axis is known ([`HouseAxis`]): the cost is the distance to the roof
//!   plus `spot_lateral_weight` times the distance from the line through the
//!   roof centroid along the front vector. The paper leaves the choice among
//!   the many pixels at the same distance from the roof open; we take the one
//!   straight in front of (or behind) the house, because lot lines cannot be
//!   seen from above and they run along the sides of the house: a spot beside
//!   the house is where a yard meets the neighbor's, and where a few degrees
//!   of error in the front vector turn the front yard into a side yard.

use super::config::{DescentConfig, ObstacleHeights};
use super::edt::{DistanceField, PixelSpacing, distance_transform, distance_transform_with_border};
use super::error::{DescentError, NoSafeSpot};
use super::mask::{Pixel, PixelMask};
use super::region::{DescentRegion, RANDOM_SPOT_CELL_M, RegionKind, SpotRule};
use super::roof::CameraGround;
use doorstep_core::{Intrinsics, LabelMap};
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// Metres between pixel centres on flat ground `height_m` below a downward
/// camera (Eq. 7: `h / f_x` along `u`, `h / f_y` along `v`).
pub fn ground_spacing(intrinsics: &Intrinsics, height_m: f32) -> PixelSpacing {
    PixelSpacing {
        along_u: (height_m / intrinsics.fx) as f64,
        along_v: (height_m / intrinsics.fy) as f64,
    }
}

/// The clearance map: for every pixel, the ground distance (m, between pixel
/// centres) to the nearest obstacle pixel or the image border (see the module
/// docs).
pub fn clearance_map(labels: &LabelMap, intrinsics: &Intrinsics, height_m: f32) -> DistanceField {
    let spacing = ground_spacing(intrinsics, height_m);
    distance_transform_with_border(&PixelMask::obstacles(labels), spacing)
}

/// The obstacle mask with every obstacle standing up from the ground (see
/// the module docs): an obstacle pixel of class `c` marks the segment from
/// its own centre `p` toward the nadir `nadir_px` (the principal point of a
/// level camera) to `p + (nadir - p) z_c / h`, where its ray passes the
/// class's outline height `z_c` (`heights`). An outline at or above the
/// camera (`z_c >= h`) marks the whole way to the nadir. With
/// [`ObstacleHeights::GROUND`] this is [`PixelMask::obstacles`].
pub fn elevated_obstacle_mask(
    labels: &LabelMap,
    nadir_px: Vec2,
    height_m: f32,
    heights: &ObstacleHeights,
) -> PixelMask {
    let (w, h) = (labels.width(), labels.height());
    let mut mask = PixelMask::obstacles(labels);
    if !(height_m.is_finite() && height_m > 0.0 && nadir_px.is_finite()) {
        return mask;
    }
    for v in 0..h {
        for u in 0..w {
            let Some(class) = labels.get(u, v) else {
                continue;
            };
            let z = heights.of(class);
            if !(class.is_obstacle() && z > 0.0) {
                continue;
            }
            let p = Pixel::new(u as u32, v as u32).center();
            let toward = (nadir_px - p) * (z / height_m).min(1.0);
            // Steps of at most half a pixel, so the track has no gaps.
            let steps = (toward.length() * 2.0).ceil() as usize;
            for k in 1..=steps {
                let q = p + toward * (k as f32 / steps as f32);
                if let Some(px) = super::mask::pixel_containing(q, w, h) {
                    mask.set(px.u as usize, px.v as usize, true);
                }
            }
        }
    }
    mask
}

/// The clearance map with obstacles standing up from the ground
/// ([`elevated_obstacle_mask`], the nadir at the principal point): what the
/// planner uses. With [`ObstacleHeights::GROUND`] it is [`clearance_map`].
pub fn elevated_clearance_map(
    labels: &LabelMap,
    intrinsics: &Intrinsics,
    height_m: f32,
    heights: &ObstacleHeights,
) -> DistanceField {
    let spacing = ground_spacing(intrinsics, height_m);
    let nadir = Vec2::new(intrinsics.cx, intrinsics.cy);
    distance_transform_with_border(
        &elevated_obstacle_mask(labels, nadir, height_m, heights),
        spacing,
    )
}

/// A safe place to descend.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SafeSpot {
    /// The chosen pixel.
    pub pixel: Pixel,
    /// Its centre (image coordinates).
    pub center_px: Vec2,
    /// Its clearance to the nearest obstacle or the image border (m).
    pub clearance_m: f32,
    /// Ground distance from it to the recipient's roof (m).
    pub roof_distance_m: f32,
    /// Whether it has the extra wind margin on top of the required clearance.
    pub with_wind_margin: bool,
    /// Eq. 7: the ground point in the camera frame `(U, V, W)` (m).
    pub offset_cam_m: Vec3,
    /// The same point in the world frame, through the estimated camera pose (m).
    pub ground_world_est: Vec3,
}

/// The house's front-back axis in the image, for the lateral penalty of the
/// spot (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HouseAxis {
    /// A point on the axis: the roof centroid (image coordinates).
    pub origin_px: Vec2,
    /// The front vector (image coordinates, any length but zero).
    pub front_px: Vec2,
    /// Ground metres per pixel.
    pub m_per_px: f32,
}

impl HouseAxis {
    /// Ground distance (m) from the image point `p` to the axis; 0 when the
    /// axis is degenerate.
    pub fn lateral_m(&self, p: Vec2) -> f32 {
        let side = self.front_px.normalize_or_zero().perp();
        ((p - self.origin_px).dot(side) * self.m_per_px).abs()
    }
}

/// Finds the safe spot in `region` (see the module docs). `clearance_m` is the
/// clearance map, `roof_distance_m` the distance to the recipient's roof, both
/// in metres; `camera` the view the labels came from; `axis`, when known, adds
/// the lateral penalty.
pub fn find_safe_spot(
    region: &DescentRegion,
    clearance_m: &DistanceField,
    roof_distance_m: &DistanceField,
    camera: &CameraGround,
    p_drone: Vec2,
    axis: Option<&HouseAxis>,
    config: &DescentConfig,
) -> Result<SafeSpot, DescentError> {
    let required_m = config.clearance_m;
    let preferred_m = config.clearance_m + config.wind_margin_m;
    // Distance from each pixel to the nearest pixel outside the region: the
    // region's edge is no obstacle, but wind during the descent (about 1 m
    // per 20 m) moves the landing point, and a spot on the driveway's edge
    // then lands on the lawn.
    let inside_m = (config.region_margin_m > 0.0).then(|| {
        let (w, h) = (region.mask.width(), region.mask.height());
        let outside = PixelMask::from_fn(w, h, |u, v| !region.mask.get(u, v));
        distance_transform(
            &outside,
            ground_spacing(&camera.intrinsics, camera.height_m),
        )
    });
    let mut best_clearance = 0.0f32;
    let mut best_clearance_px: Option<Pixel> = None;
    // (preference tier, cost, drone distance, pixel, clearance, roof distance)
    let mut best: Option<(u8, f32, f32, Pixel, f32, f32)> = None;
    for p in region.mask.pixels() {
        let (u, v) = (p.u as usize, p.v as usize);
        let Some(c) = clearance_m.get(u, v) else {
            continue;
        };
        if best_clearance_px.is_none() || c > best_clearance {
            best_clearance = c;
            best_clearance_px = Some(p);
        }
        if c < required_m {
            continue;
        }
        // Preference tiers. In a yard, the wind margin on the clearance
        // first (a spot barely 2.5 m from a tree seen from 25 m is not 2.5 m
        // from it on the ground), then well inside the region. On the paved
        // area, a strip 3-5 m wide whose edge is never far, the other way
        // round: there the likely miss is the lawn beside the driveway.
        let inside_by = |m: f32| {
            inside_m
                .as_ref()
                .is_none_or(|d| d.get(u, v).is_some_and(|d| d >= m))
        };
        let inside = inside_by(config.region_margin_m);
        let clear = c >= preferred_m;
        let margin = if region.spot_rule.is_for_the_door() {
            // A spot to hover at in front of the door, not to land on: the
            // region's edge does not matter, the wind margin does.
            u8::from(clear)
        } else if region.kind == RegionKind::FrontPaved {
            // A walkway too narrow for the full margin: its middle, not its
            // edge: a spot on a 1 m walkway's edge lands on the lawn beside
            // it (see docs/descent.md, 'a walkway's middle').
            let halfway = inside_by(0.5 * config.region_margin_m);
            4 * u8::from(inside) + 2 * u8::from(halfway) + u8::from(clear)
        } else {
            2 * u8::from(clear) + u8::from(inside)
        };
        let d_roof = roof_distance_m.get(u, v).unwrap_or(f32::INFINITY);
        let cost = match region.spot_rule {
            // Nearest the door prior (m on the ground).
            SpotRule::Toward(t) => {
                let d = p.center() - t;
                let s = ground_spacing(&camera.intrinsics, camera.height_m);
                (d.x * s.along_u as f32).hypot(d.y * s.along_v as f32)
            }
            SpotRule::Random { seed } => random_draw(seed, camera, p),
            SpotRule::NearRoof => {
                d_roof
                    + axis.map_or(0.0, |a| {
                        config.spot_lateral_weight * a.lateral_m(p.center())
                    })
            }
        };
        let d_drone = p.center().distance_squared(p_drone);
        let better = match best {
            None => true,
            Some((bm, bc, bd, _, _, _)) => {
                margin > bm || (margin == bm && (cost < bc || (cost == bc && d_drone < bd)))
            }
        };
        if better {
            best = Some((margin, cost, d_drone, p, c, d_roof));
        }
    }
    let Some((tier, _, _, pixel, clearance, roof_distance_m)) = best else {
        let ground = |p: Pixel| {
            let c = p.center();
            let offset = camera.intrinsics.back_project(c.x, c.y, camera.height_m);
            camera.t_world_cam.transform_point(offset)
        };
        return Err(DescentError::NoSafeSpot(NoSafeSpot {
            region: region.kind,
            region_area_px: region.area_px,
            best_clearance_m: best_clearance,
            required_m,
            best_ground_world_est: best_clearance_px.map(ground),
        }));
    };
    let center_px = pixel.center();
    let offset_cam_m = camera
        .intrinsics
        .back_project(center_px.x, center_px.y, camera.height_m);
    Ok(SafeSpot {
        pixel,
        center_px,
        clearance_m: clearance,
        roof_distance_m,
        with_wind_margin: if region.spot_rule.is_for_the_door() {
            tier == 1
        } else if region.kind == RegionKind::FrontPaved {
            tier % 2 == 1
        } else {
            tier >= 2
        },
        offset_cam_m,
        ground_world_est: camera.t_world_cam.transform_point(offset_cam_m),
    })
}

/// [`SpotRule::Random`]'s draw for pixel `p`: its ground point's world
/// cell hashed with `seed`, in [0, 1). Every pixel of one cell draws the
/// same number, so the smallest marks one cell of the ground, whichever
/// view it is seen in.
fn random_draw(seed: u64, camera: &CameraGround, p: Pixel) -> f32 {
    let c = p.center();
    let g = camera
        .t_world_cam
        .transform_point(camera.intrinsics.back_project(c.x, c.y, camera.height_m));
    let cell = |x: f32| (x / RANDOM_SPOT_CELL_M).floor() as i64 as u64;
    let h = doorstep_core::rng::splitmix64(
        doorstep_core::rng::splitmix64(seed ^ cell(g.x)) ^ cell(g.y).rotate_left(32),
    );
    (h >> 40) as f32 / (1u64 << 24) as f32
}

#[cfg(test)]
mod tests {
    use super::super::edt::distance_transform;
    use super::super::region::RegionKind;
    use super::*;
    use doorstep_core::{AerialClass, Transform};

    fn camera(w: u32, h: u32, fx: f32, height_m: f32) -> CameraGround {
        CameraGround {
            intrinsics: Intrinsics {
                width: w,
                height: h,
                fx,
                fy: fx,
                cx: w as f32 / 2.0,
                cy: h as f32 / 2.0,
            },
            t_world_cam: Transform::IDENTITY,
            height_m,
        }
    }

    fn region_of(labels: &LabelMap, kind: RegionKind, class: AerialClass) -> DescentRegion {
        let mask = PixelMask::of_class(labels, class);
        DescentRegion {
            spot_rule: SpotRule::NearRoof,
            kind,
            centroid_px: mask.centroid(),
            area_px: mask.count(),
            mask,
        }
    }

    #[test]
    fn clearance_is_exact_between_pixel_centres_and_counts_the_border() {
        // 100x100 px, fx = 100, height 10 m: 0.1 m per pixel. One tree pixel.
        let mut m = LabelMap::filled(100, 100, AerialClass::Grass);
        m.set(50, 50, AerialClass::Tree);
        let cam = camera(100, 100, 100.0, 10.0);
        let c = clearance_map(&m, &cam.intrinsics, 10.0);
        assert!((c.get(50, 70).unwrap() - 2.0).abs() < 1e-5);
        assert!((c.get(53, 54).unwrap() - 0.5).abs() < 1e-5);
        assert_eq!(c.get(50, 50), Some(0.0));
        // Near the border the border is the nearest "obstacle".
        assert!((c.get(3, 20).unwrap() - 0.4).abs() < 1e-5);
    }

    #[test]
    fn with_everything_on_the_ground_the_elevated_map_is_the_papers() {
        let m = LabelMap::from_fn(80, 60, |u, v| match (u, v) {
            (10..30, 5..25) => AerialClass::Roof,
            (50..53, 40..43) => AerialClass::Tree,
            (60, _) => AerialClass::Fence,
            _ => AerialClass::Grass,
        });
        let cam = camera(80, 60, 60.0, 20.0);
        let flat = clearance_map(&m, &cam.intrinsics, 20.0);
        let same = elevated_clearance_map(&m, &cam.intrinsics, 20.0, &ObstacleHeights::GROUND);
        assert_eq!(flat.as_slice(), same.as_slice());
    }

    /// A scene seen by a pinhole camera `h` above the ground: an eave at
    /// height `z_roof` along the line `x = x_eave` (roof for `x >= x_eave`)
    /// and a tree crown, a disc of radius `r` at height `z_tree` around
    /// `tree`. A pixel shows what its ray meets first, coming down.
    fn seen_from_above(
        cam: &CameraGround,
        (x_eave, z_roof): (f32, f32),
        (tree, r, z_tree): (Vec2, f32, f32),
    ) -> LabelMap {
        let (w, hgt) = (
            cam.intrinsics.width as usize,
            cam.intrinsics.height as usize,
        );
        LabelMap::from_fn(w, hgt, |u, v| {
            let g = cam
                .intrinsics
                .back_project(u as f32 + 0.5, v as f32 + 0.5, cam.height_m);
            // Where the ray is at height z: its ground point scaled toward the nadir.
            let at = |z: f32| Vec2::new(g.x, g.y) * (1.0 - z / cam.height_m);
            if at(z_tree).distance(tree) <= r {
                AerialClass::Tree
            } else if at(z_roof).x >= x_eave {
                AerialClass::Roof
            } else {
                AerialClass::Grass
            }
        })
    }

    #[test]
    fn an_eave_and_a_crown_are_drawn_too_far_out_and_the_elevated_map_puts_them_back() {
        // 20 m up, 0.05 m a pixel. The eave 2.1 m from the nadir at 3 m,
        // a crown's edge 3.0 m from it (radius 2 m at 5 m, centre 5 m away).
        let (h, fx) = (20.0, 400.0);
        let cam = camera(320, 320, fx, h);
        let heights = ObstacleHeights::default();
        let labels = seen_from_above(
            &cam,
            (2.1, heights.roof_m),
            (Vec2::new(0.0, -5.0), 2.0, heights.tree_m),
        );
        let nadir = (160, 160);
        let px = h / fx;
        let flat = clearance_map(&labels, &cam.intrinsics, h);
        let elevated = elevated_clearance_map(&labels, &cam.intrinsics, h, &heights);
        let flat_nadir = flat.get(nadir.0, nadir.1).unwrap();
        let true_nadir = 2.1; // the eave; the crown's edge is 3.0 m away
        // Flat: the eave appears at 2.1 * 20 / 17 = 2.47 m, the room overstated.
        assert!(
            (flat_nadir - 2.1 * h / (h - 3.0)).abs() < 1.5 * px,
            "{flat_nadir}"
        );
        let got = elevated.get(nadir.0, nadir.1).unwrap();
        assert!(
            (got - true_nadir).abs() < 1.5 * px,
            "elevated {got} vs {true_nadir}"
        );
        // 1 m from the nadir toward the crown: 2.0 m from the crown's edge in
        // truth (2.1 m from the eave). Flat, the crown's edge is drawn
        // 3 * 20 / 15 = 4 m from the nadir, so the eave (2.47 m) looks nearest.
        let (u, v) = (nadir.0, nadir.1 - (1.0 / px) as usize);
        let truth = 2.0;
        let got = elevated.get(u, v).unwrap();
        assert!((got - truth).abs() < 2.0 * px, "elevated {got} vs {truth}");
        let flat_there = flat.get(u, v).unwrap();
        assert!(
            flat_there > truth + 0.4,
            "flat {flat_there} should overstate {truth}"
        );
        // Elevated obstacles only ever add occupied pixels.
        let fm = PixelMask::obstacles(&labels);
        let em = elevated_obstacle_mask(
            &labels,
            Vec2::new(cam.intrinsics.cx, cam.intrinsics.cy),
            h,
            &heights,
        );
        assert!(fm.pixels().all(|p| em.contains(p)));
        assert!(em.count() > fm.count());
    }

    #[test]
    fn an_outline_above_the_camera_closes_the_way_to_the_nadir() {
        let mut m = LabelMap::filled(41, 41, AerialClass::Grass);
        m.set(40, 20, AerialClass::Tree);
        let heights = ObstacleHeights {
            tree_m: 30.0,
            ..ObstacleHeights::GROUND
        };
        let mask = elevated_obstacle_mask(&m, Vec2::new(20.5, 20.5), 10.0, &heights);
        assert!((20..=40).all(|u| mask.get(u, 20)));
        assert!(!mask.get(19, 20) && !mask.get(30, 10));
    }

    #[test]
    fn spot_is_nearest_the_roof_with_the_clearance_and_the_margin() {
        // 0.1 m/px. Roof in rows 0..20 (a band along the top, touching the border
        // only at the top), grass below; the border counts as an obstacle.
        let m = LabelMap::from_fn(200, 200, |_, v| {
            if v < 20 {
                AerialClass::Roof
            } else {
                AerialClass::Grass
            }
        });
        let cam = camera(200, 200, 100.0, 10.0);
        let clear = clearance_map(&m, &cam.intrinsics, 10.0);
        let roof = PixelMask::of_class(&m, AerialClass::Roof);
        let d_roof = distance_transform(&roof, ground_spacing(&cam.intrinsics, 10.0));
        let region = region_of(&m, RegionKind::BackYard, AerialClass::Grass);
        let cfg = DescentConfig::default();
        let s = find_safe_spot(
            &region,
            &clear,
            &d_roof,
            &cam,
            Vec2::new(100.5, 100.5),
            None,
            &cfg,
        )
        .unwrap();
        assert!(s.with_wind_margin);
        assert!(s.clearance_m >= 3.0 && s.clearance_m < 3.1, "{s:?}");
        // Nearest the roof: the first row with 3.0 m, and under the drone's column.
        assert_eq!(s.pixel.u, 100);
        assert!((s.roof_distance_m - (s.pixel.v as f32 - 19.0) * 0.1).abs() < 1e-4);
        let h = 10.0;
        assert!(
            (s.offset_cam_m - Vec3::new(0.05, (s.pixel.v as f32 + 0.5 - 100.0) * 0.1, h)).length()
                < 1e-4
        );
        // Without the margin the spot moves closer to the roof: exactly 2.5 m.
        let cfg0 = DescentConfig {
            wind_margin_m: 0.0,
            ..cfg.clone()
        };
        let s0 = find_safe_spot(
            &region,
            &clear,
            &d_roof,
            &cam,
            Vec2::new(100.0, 100.0),
            None,
            &cfg0,
        )
        .unwrap();
        assert!(s0.clearance_m >= 2.5 && s0.clearance_m < 2.6);
        assert!(s0.pixel.v < s.pixel.v);
    }

    #[test]
    fn a_yard_full_of_obstacles_has_no_safe_spot() {
        // Grass with a bush every 3 m: nowhere 2.5 m from everything.
        let m = LabelMap::from_fn(200, 200, |u, v| {
            if v < 20 {
                AerialClass::Roof
            } else if u % 30 == 0 && v % 30 == 0 {
                AerialClass::Vegetation
            } else {
                AerialClass::Grass
            }
        });
        let cam = camera(200, 200, 100.0, 10.0);
        let clear = clearance_map(&m, &cam.intrinsics, 10.0);
        let d_roof = distance_transform(
            &PixelMask::of_class(&m, AerialClass::Roof),
            ground_spacing(&cam.intrinsics, 10.0),
        );
        let region = region_of(&m, RegionKind::BackYard, AerialClass::Grass);
        match find_safe_spot(
            &region,
            &clear,
            &d_roof,
            &cam,
            Vec2::splat(100.0),
            None,
            &DescentConfig::default(),
        ) {
            Err(DescentError::NoSafeSpot(n)) => {
                assert_eq!(n.region, RegionKind::BackYard);
                assert!(
                    n.best_clearance_m > 1.5 && n.best_clearance_m < 2.5,
                    "{n:?}"
                );
                assert_eq!(n.required_m, 2.5);
                // The best point is reported where the clearance map has its
                // maximum over the region (identity camera pose: the camera
                // frame, 0.1 m per pixel, centre at pixel 100).
                let g = n.best_ground_world_est.expect("a best point");
                let (u, v) = (g.x / 0.1 + 100.0 - 0.5, g.y / 0.1 + 100.0 - 0.5);
                assert!((g.z - 10.0).abs() < 1e-4, "{g:?}");
                let at = clear.get(u.round() as usize, v.round() as usize).unwrap();
                assert!((at - n.best_clearance_m).abs() < 1e-5, "{at} at ({u}, {v})");
            }
            other => panic!("expected NoSafeSpot, got {other:?}"),
        }
        let empty = DescentRegion {
            spot_rule: SpotRule::NearRoof,
            kind: RegionKind::FrontYard,
            mask: PixelMask::new(200, 200),
            centroid_px: None,
            area_px: 0,
        };
        assert!(matches!(
            find_safe_spot(
                &empty,
                &clear,
                &d_roof,
                &cam,
                Vec2::splat(100.0),
                None,
                &DescentConfig::default()
            ),
            Err(DescentError::NoSafeSpot(NoSafeSpot {
                region_area_px: 0,
                ..
            }))
        ));
    }

    #[test]
    fn the_lateral_penalty_picks_the_spot_straight_in_front_of_the_house() {
        // 0.1 m/px. A roof 6 m wide (columns 70..130) along the top; grass
        // below. Every column under the roof has a pixel 3 m from it; the
        // drone hovers off to the right, over column 160.
        let m = LabelMap::from_fn(200, 200, |u, v| {
            if v < 20 && (70..130).contains(&u) {
                AerialClass::Roof
            } else {
                AerialClass::Grass
            }
        });
        let cam = camera(200, 200, 100.0, 10.0);
        let clear = clearance_map(&m, &cam.intrinsics, 10.0);
        let roof = PixelMask::of_class(&m, AerialClass::Roof);
        let d_roof = distance_transform(&roof, ground_spacing(&cam.intrinsics, 10.0));
        let region = DescentRegion {
            spot_rule: SpotRule::NearRoof,
            kind: RegionKind::FrontYard,
            ..region_of(&m, RegionKind::FrontYard, AerialClass::Grass)
        };
        let cfg = DescentConfig::default();
        let drone = Vec2::new(160.5, 60.5);
        let plain = find_safe_spot(&region, &clear, &d_roof, &cam, drone, None, &cfg).unwrap();
        let axis = HouseAxis {
            origin_px: Vec2::new(100.0, 10.0),
            front_px: Vec2::new(0.0, 3.0),
            m_per_px: 0.1,
        };
        assert!((axis.lateral_m(Vec2::new(130.0, 50.0)) - 3.0).abs() < 1e-5);
        let centred =
            find_safe_spot(&region, &clear, &d_roof, &cam, drone, Some(&axis), &cfg).unwrap();
        // Both are as near the roof as the clearance allows ...
        assert!((plain.roof_distance_m - centred.roof_distance_m).abs() < 0.11);
        // ... but without the axis the tie goes toward the drone, with it to
        // the house's centre line.
        assert!(plain.pixel.u > 115, "{plain:?}");
        assert!((99..=100).contains(&centred.pixel.u), "{centred:?}");
        assert!(centred.clearance_m >= cfg.clearance_m);
        // A zero weight is the plain rule.
        let cfg0 = DescentConfig {
            spot_lateral_weight: 0.0,
            ..cfg
        };
        let zero =
            find_safe_spot(&region, &clear, &d_roof, &cam, drone, Some(&axis), &cfg0).unwrap();
        assert_eq!(zero.pixel, plain.pixel);
    }

    #[test]
    fn the_spot_keeps_the_wind_drift_inside_its_region() {
        // 0.1 m/px. Roof along the top (rows 0..20); below it a 4 m wide
        // paved strip (columns 80..120) is the region, grass on both sides.
        // Nearest the roof, the plain rule may take a pixel on the strip's
        // edge; with the margin it stays 1 m inside.
        let m = LabelMap::from_fn(200, 200, |u, v| {
            if v < 20 {
                AerialClass::Roof
            } else if (80..120).contains(&u) {
                AerialClass::Paved
            } else {
                AerialClass::Grass
            }
        });
        let cam = camera(200, 200, 100.0, 10.0);
        let clear = clearance_map(&m, &cam.intrinsics, 10.0);
        let roof = PixelMask::of_class(&m, AerialClass::Roof);
        let d_roof = distance_transform(&roof, ground_spacing(&cam.intrinsics, 10.0));
        let region = region_of(&m, RegionKind::FrontPaved, AerialClass::Paved);
        // The drone hovers over the strip's left edge.
        let drone = Vec2::new(80.5, 100.5);
        let off = DescentConfig {
            region_margin_m: 0.0,
            ..DescentConfig::default()
        };
        let plain = find_safe_spot(&region, &clear, &d_roof, &cam, drone, None, &off).unwrap();
        assert_eq!(plain.pixel.u, 80, "{plain:?}");
        let cfg = DescentConfig::default();
        let s = find_safe_spot(&region, &clear, &d_roof, &cam, drone, None, &cfg).unwrap();
        // 1 m inside: at least 10 px between pixel centres from column 79
        // (the last grass column on the left) and column 120 (on the right).
        assert!((89..=110).contains(&s.pixel.u), "{s:?}");
        assert_eq!(s.pixel.v, plain.pixel.v);
        assert!(s.clearance_m >= cfg.clearance_m);
    }
}
