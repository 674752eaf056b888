//! Is a box the size and place of a door? A check on the detector's box
//! against the depth behind it, before the box becomes a pose.
//!
//! A door a person walks through stands on the ground (or a step or two
//! above it) and is about 2 m tall; a window is the same dark rectangle
//! with its sill 0.6-1 m up. A learned detector that reads a tall narrow
//! window as a door (paper-20 house 14, 2026-12-21: a release 12.7 m from
//! the drop point, below a window) is caught by the box's foot and height in
//! the world: the box's top and bottom rows at its centre column, back-
//! projected at the box's median depth. A box cut by the image's top or
//! bottom says nothing about that edge, so that side is not judged; one cut
//! by its left or right side is not fixed at all: its centre is not the
//! door's, and its depth may be the wall beside it (a learned detector's
//! box on a neighbour's door at the frame's edge passed for the
//! recipient's, paper-20 house 12). The oracle reports whole doors only.

use doorstep_core::{Intrinsics, Transform};
use doorstep_perception::door::ImageBox;

/// A door's foot stands at most this high above the ground (m): a porch's
/// step or two, and the box's and the depth's error.
pub const MAX_FOOT_M: f32 = 0.6;

/// A door is at least this tall (m): the generator's doors are 2.0-2.2 m,
/// real ones rarely under 1.9 m, and the box may lose a little at either
/// end.
pub const MIN_HEIGHT_M: f32 = 1.5;

/// A door farther than this (m) is not fixed: stereo's depth error there
/// (`z^2 sigma_d / (f B)`, about 1.3 m at 7 m for the simulator's 0.12 m
/// baseline, 160 px focal length and half a pixel) is as large as the
/// 1.5 m by which a door may stand off the roof's outline, so a neighbour's
/// door 12 m away can pass for the recipient's (paper-20 house 12 with the
/// learned detector). The drone flies on and sees it nearer.
pub const MAX_RANGE_M: f32 = 7.0;

/// A box row this near the image's edge (px) is cut by it.
const EDGE_PX: f32 = 2.0;

/// Whether the box is cut by the image's left or right side.
pub fn cut_by_side(bbox: &ImageBox, k: &Intrinsics) -> bool {
    bbox.u_min <= EDGE_PX || bbox.u_max >= k.width as f32 - EDGE_PX
}

/// Why a box is not a door's, in words for the trace; `None` when it may
/// be one. `z_m` is the box's median depth, `ground_z` the ground's world
/// z under the drone.
pub fn not_a_door(
    bbox: &ImageBox,
    z_m: f32,
    k: &Intrinsics,
    t_world_cam: &Transform,
    ground_z: f32,
) -> Option<String> {
    if cut_by_side(bbox, k) {
        return Some(
            "the box is cut by the image's side: its centre and depth are not the door's \
             (a door seen whole is fixed, one at the edge is looked at again)"
                .into(),
        );
    }
    if !(z_m.is_finite() && z_m > 0.0) {
        return None;
    }
    if z_m > MAX_RANGE_M {
        return Some(format!(
            "the box is {z_m:.1} m away (at most {MAX_RANGE_M} m): too far for stereo to place \
             it; come closer"
        ));
    }
    let c = bbox.center();
    let world_z = |v: f32| t_world_cam.transform_point(k.back_project(c.x, v, z_m)).z;
    let (top, foot) = (world_z(bbox.v_min), world_z(bbox.v_max));
    let cut_top = bbox.v_min <= EDGE_PX;
    let cut_foot = bbox.v_max >= k.height as f32 - EDGE_PX;
    let foot_up = foot - ground_z;
    if !cut_foot && foot_up > MAX_FOOT_M {
        return Some(format!(
            "the box's foot stands {foot_up:.2} m above the ground (a door's at most \
             {MAX_FOOT_M} m): a window, not a door"
        ));
    }
    let tall = top - foot;
    if !cut_foot && !cut_top && tall < MIN_HEIGHT_M {
        return Some(format!(
            "the box is {tall:.2} m tall (a door at least {MIN_HEIGHT_M} m): too small for a door"
        ));
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use doorstep_core::{Pose, T_BODY_FRONTCAM, Vec3};

    /// The front camera 1.5 m above the ground (z = 0), facing +x.
    fn camera() -> (Intrinsics, Transform) {
        let k = Intrinsics::from_hfov(320, 240, 90f32.to_radians());
        let t = Pose::new(Vec3::new(0.0, 0.0, 1.5), 0.0)
            .to_transform()
            .compose(&T_BODY_FRONTCAM);
        (k, t)
    }

    /// The box of a wall rectangle `z0..z1` m up, 0.9 m wide, `d` m ahead.
    fn box_of(k: &Intrinsics, d: f32, z0: f32, z1: f32) -> ImageBox {
        let v = |z: f32| k.cy + k.fy * (1.5 - z) / d;
        let u = |y: f32| k.cx + k.fx * y / d;
        ImageBox {
            u_min: u(-0.45),
            u_max: u(0.45),
            v_min: v(z1),
            v_max: v(z0),
        }
    }

    #[test]
    fn a_door_passes_and_a_window_or_a_small_box_does_not() {
        let (k, t) = camera();
        let door = box_of(&k, 4.0, 0.0, 2.05);
        assert_eq!(not_a_door(&door, 4.0, &k, &t, 0.0), None);
        // A door up two steps of a porch still stands on its floor.
        let porch = box_of(&k, 4.0, 0.35, 2.4);
        assert_eq!(not_a_door(&porch, 4.0, &k, &t, 0.0), None);
        let window = box_of(&k, 4.0, 0.9, 2.1);
        let why = not_a_door(&window, 4.0, &k, &t, 0.0).expect("a window");
        assert!(why.contains("window"), "{why}");
        let small = box_of(&k, 4.0, 0.0, 1.0);
        let why = not_a_door(&small, 4.0, &k, &t, 0.0).expect("too small");
        assert!(why.contains("too small"), "{why}");
    }

    #[test]
    fn an_edge_of_the_image_is_not_judged() {
        let (k, t) = camera();
        // 1.5 m from a door, its foot below the image: only its top is seen.
        let mut near = box_of(&k, 1.5, 0.0, 2.05);
        near.v_max = k.height as f32;
        assert_eq!(not_a_door(&near, 1.5, &k, &t, 0.0), None);
        // Without depth nothing is judged.
        let window = box_of(&k, 4.0, 0.9, 2.1);
        assert_eq!(not_a_door(&window, f32::NAN, &k, &t, 0.0), None);
        // A door 12 m away is not placed.
        let far = box_of(&k, 12.0, 0.0, 2.05);
        let why = not_a_door(&far, 12.0, &k, &t, 0.0).expect("too far");
        assert!(why.contains("too far"), "{why}");
        // A door cut by the image's right side is not fixed.
        let mut side = box_of(&k, 4.0, 0.0, 2.05);
        side.u_max = k.width as f32;
        let why = not_a_door(&side, 4.0, &k, &t, 0.0).expect("cut by the side");
        assert!(why.contains("side"), "{why}");
    }
}
