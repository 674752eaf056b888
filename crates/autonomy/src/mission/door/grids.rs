//! The stage's planning grids from the aerial view the spot was chosen
//! in: the roofs without their eaves (the approach flies under them), the
//! trees without their canopies, the occupied cells of a later, lower
//! look, and the chosen roof's footprint.

use super::super::config::DoorConfig;
use crate::trace::Snapshot;
use doorstep_core::{LabelMap, Vec2};
use doorstep_mapping::AerialOccupancyGrid;
use doorstep_planning::route::{RoofFootprint, footprint_from_roof_mask};

/// The approach's grid inflates obstacles by the drone's radius and this
/// (m), less than the route's margin: it flies slowly, near the house, with
/// the front camera mapping what is ahead into the voxel map.
pub const APPROACH_MARGIN_M: f32 = 0.1;

/// A roof's edge overhangs its walls by this much at least (m): pitched
/// roofs' eaves stand out 0.3-0.7 m, and the approach's grid takes this off
/// every roof seen from above.
pub const EAVES_M: f32 = 0.3;

/// The label map with every roof pixel within [`EAVES_M`] of a non-roof
/// pixel relabelled `Grass` (free ground at the approach's
/// height); `fx` and `height_m` give the pixels' size on the ground.
pub(super) fn without_eaves(labels: &LabelMap, fx: f32, height_m: f32) -> LabelMap {
    use doorstep_core::AerialClass;
    use doorstep_planning::descent::{PixelMask, PixelSpacing, edt::distance_transform};
    let (w, h) = (labels.width(), labels.height());
    let not_roof = PixelMask::from_fn(w, h, |u, v| labels.get(u, v) != Some(AerialClass::Roof));
    let m = f64::from(height_m / fx);
    let d = distance_transform(
        &not_roof,
        PixelSpacing {
            along_u: m,
            along_v: m,
        },
    );
    let mut out = labels.clone();
    for v in 0..h {
        for u in 0..w {
            if labels.get(u, v) == Some(AerialClass::Roof)
                && d.get(u, v).is_some_and(|x| x <= EAVES_M)
            {
                out.set(u, v, AerialClass::Grass);
            }
        }
    }
    out
}

/// `labels` with every tree relabelled grass: the approach flies at the
/// final height, under most canopies (their undersides stand 1.8-3.5 m up),
/// where only the trunk and what hangs low are in the way, and those the
/// voxel map holds.
pub(super) fn under_canopies(labels: &LabelMap) -> LabelMap {
    use doorstep_core::AerialClass;
    let mut out = labels.clone();
    for v in 0..labels.height() {
        for u in 0..labels.width() {
            if labels.get(u, v) == Some(AerialClass::Tree) {
                out.set(u, v, AerialClass::Grass);
            }
        }
    }
    out
}

/// The world (x, y) centres of an aerial grid's occupied cells.
pub(super) fn occupied_points(aerial: &AerialOccupancyGrid) -> Vec<Vec2> {
    use doorstep_mapping::aerial_grid::{Cell, Occupancy};
    let (w, h) = (aerial.width() as u32, aerial.height() as u32);
    (0..h)
        .flat_map(|j| (0..w).map(move |i| Cell::new(i, j)))
        .filter(|&c| aerial.occupancy(c) == Some(Occupancy::Occupied))
        .map(|c| aerial.cell_to_world(c).truncate())
        .collect()
}

/// The chosen roof's footprint in `view` (ground `ground_z`); `None` when
/// the view gives none.
pub(super) fn roof_footprint(
    view: &Snapshot,
    ground_z: f32,
    config: &DoorConfig,
) -> Option<RoofFootprint> {
    let labels = &view.labels;
    let (w, h) = (labels.width(), labels.height());
    let intrinsics = view.frame.intrinsics.scaled_to(w as u32, h as u32);
    let t_world_cam = view.frame.t_world_cam_est();
    let height_m = t_world_cam.translation.z - ground_z;
    let aerial =
        AerialOccupancyGrid::from_labels(labels, &intrinsics, height_m, &t_world_cam).ok()?;
    footprint_from_roof_mask(&aerial, &view.plan.roof.to_mask(w, h), &config.route).ok()
}
