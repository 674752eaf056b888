//! Hand-made aerial scenes for the route's tests, drawn in world (x, y).

use crate::descent::mask::PixelMask;
use doorstep_core::{AerialClass, Intrinsics, LabelMap, Pose, T_BODY_DOWNCAM, Transform};
use doorstep_mapping::AerialOccupancyGrid;
use glam::{Vec2, Vec3};

/// The down camera of the scenes: 256 px, 90 deg, 20 m up over (6, 6).
pub const SIZE: usize = 256;
pub const HEIGHT_M: f32 = 20.0;
pub const CAMERA_XY: Vec2 = Vec2::new(6.0, 6.0);
/// The one-pixel tree.
pub const TREE_XY: Vec2 = Vec2::new(-6.0, 9.0);

pub fn intrinsics() -> Intrinsics {
    Intrinsics::from_hfov(SIZE as u32, SIZE as u32, 90f32.to_radians())
}

pub fn t_world_cam(yaw: f32) -> Transform {
    Pose::new(CAMERA_XY.extend(HEIGHT_M), yaw)
        .to_transform()
        .compose(&T_BODY_DOWNCAM)
}

/// The L-shaped house: [0, 12] x [0, 6] and [0, 6] x [0, 12]; its inner
/// corner at (6, 6) faces north-east; the street is to the south (-y).
pub fn in_l_house(p: Vec2) -> bool {
    let a = (0.0..=12.0).contains(&p.x) && (0.0..=6.0).contains(&p.y);
    let b = (0.0..=6.0).contains(&p.x) && (0.0..=12.0).contains(&p.y);
    a || b
}

/// The scene seen from the camera at `yaw`: the L-house roof, a one-pixel
/// tree, paved ground south of y = -5, grass elsewhere.
pub fn l_house_labels_at(yaw: f32) -> LabelMap {
    let k = intrinsics();
    let t = t_world_cam(yaw);
    let tree_px = k
        .project(t.inverse().transform_point(TREE_XY.extend(0.0)))
        .map(|(u, v)| (u.floor() as usize, v.floor() as usize));
    LabelMap::from_fn(SIZE, SIZE, |u, v| {
        let p = t
            .transform_point(k.back_project(u as f32 + 0.5, v as f32 + 0.5, HEIGHT_M))
            .truncate();
        if in_l_house(p) {
            AerialClass::Roof
        } else if tree_px == Some((u, v)) {
            AerialClass::Tree
        } else if p.y < -5.0 {
            AerialClass::Paved
        } else {
            AerialClass::Grass
        }
    })
}

/// The labels and the aerial grid of the L-house scene seen at `yaw`.
pub fn scene(yaw: f32) -> (LabelMap, AerialOccupancyGrid) {
    let labels = l_house_labels_at(yaw);
    let aerial =
        AerialOccupancyGrid::from_labels(&labels, &intrinsics(), HEIGHT_M, &t_world_cam(yaw))
            .unwrap_or_else(|e| panic!("test scene: {e}"));
    (labels, aerial)
}

/// The roof pixels of a label map.
pub fn roof_mask(labels: &LabelMap) -> PixelMask {
    PixelMask::of_class(labels, AerialClass::Roof)
}

/// A point at flight height.
pub fn at(x: f32, y: f32) -> Vec3 {
    Vec3::new(x, y, 2.0)
}
