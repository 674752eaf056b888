#![allow(clippy::unwrap_used, clippy::expect_used)]
use super::*;
use crate::geometry::Lighting;
use doorstep_core::{Intrinsics, Pose};

/// The hit as comparable bits: `(primitive or u32::MAX for ground, t)`.
fn key(h: Option<Hit>) -> Option<(u32, u32)> {
    h.map(|h| match h {
        Hit::Prim { i, t } => (i, t.to_bits()),
        Hit::Ground { t } => (u32::MAX, t.to_bits()),
    })
}

#[test]
fn screen_bins_find_the_same_hits_as_the_bvh() {
    let geo = demo::demo_geometry(6, 3, Lighting::default());
    let r = Renderer::new(&geo);
    let intr = Intrinsics::default_down().scaled_to(96, 80);
    let mut views = Vec::new();
    for (k, (x, y, z, yaw)) in [
        (0.0f32, 0.0f32, 25.0f32, 0.0f32),
        (7.0, -3.0, 60.0, 0.3),
        (-12.0, 9.0, 6.0, 1.9),
        (2.0, 2.0, 2.5, -0.7),
        (30.0, -40.0, 1.2, 2.8),
    ]
    .into_iter()
    .enumerate()
    {
        let pose = Pose::new(Vec3::new(x, y, z), yaw);
        views.push(CameraView::down_with(&pose, intr));
        views.push(CameraView::front(&pose, intr));
        // Tilted and rolled, with a quaternion that is not quite unit.
        let tilt = glam::Quat::from_euler(glam::EulerRot::XYZ, 0.4 * k as f32, -0.3, 0.2);
        let mut v = CameraView::down_with(&pose, intr);
        v.t_world_cam.rotation = (v.t_world_cam.rotation * tilt) * 1.0005;
        views.push(v);
    }
    let mut hits = 0;
    for view in &views {
        let bins = ScreenBins::new(&r.boxes, view).expect("invertible camera");
        let o = view.t_world_cam.translation;
        for v in 0..intr.height as usize {
            for u in 0..intr.width as usize {
                let dc = intr.ray(u as f32 + 0.5, v as f32 + 0.5);
                let d = view.t_world_cam.rotation * dc;
                let fast = key(r.trace_primary(&bins, u, v, o, d));
                let slow = key(r.trace(o, d, f32::INFINITY));
                assert_eq!(fast, slow, "pixel ({u}, {v}) of {view:?}");
                hits += matches!(fast, Some((i, _)) if i != u32::MAX) as u32;
            }
        }
    }
    assert!(hits > 10_000, "{hits} primitive hits");
}

#[test]
fn sun_grid_shadows_match_the_bvh_shadows() {
    for (elev, az) in [(50f32, 2.3f32), (20.0, 0.4), (75.0, -2.0), (12.0, 3.5)] {
        let lighting = Lighting {
            sun_elevation_rad: elev.to_radians(),
            sun_azimuth_rad: az,
            ..Lighting::default()
        };
        let geo = demo::demo_geometry(6, 3, lighting);
        let r = Renderer::new(&geo);
        assert!(r.sun_grid.is_some());
        let mut shadowed = 0;
        for i in 0..20_000u32 {
            let h = noise::mix32(i);
            let p = Vec3::new(
                noise::unit(h) * 90.0 - 45.0,
                noise::unit(noise::mix32(h)) * 100.0 - 50.0,
                if i % 3 == 0 {
                    0.0
                } else {
                    noise::unit(noise::mix32(h ^ 7)) * 8.0
                },
            );
            let a = r.sun_visibility(p);
            let b = r.sun_visibility_bvh(p);
            assert_eq!(a, b, "at {p} (elevation {elev})");
            shadowed += (a == 0.0) as u32;
        }
        assert!(shadowed > 500, "elevation {elev}: {shadowed} shadowed");
    }
}
