//! The aerial image of a house built from OpenStreetMap shows its real
//! footprint: the roof-labelled pixels of the recipient's lot match the
//! projected OSM polygon to within one pixel.
//!
//! The camera looks straight down from above the house. With zero roof
//! overhang the roof's outline is the footprint at eave height (the walls face
//! away from the camera), so the expected image is the footprint polygon at
//! `z = wall_height_m` seen through the same pinhole (Eq. 7): each pixel's ray
//! is cut with that plane and tested against the polygon.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use doorstep_core::{AerialClass, Intrinsics, Pose};
use doorstep_sim::osm::{OsmMap, polygon, scene::footprint_in_scene};
use doorstep_sim::render::{CameraView, Renderer};
use doorstep_sim::world::Scene;
use glam::{DVec2, Vec3};

/// Camera height above the ground (m).
const CAMERA_HEIGHT_M: f32 = 50.0;
/// Image side (pixels).
const IMAGE_PX: u32 = 256;
/// Horizontal field of view (deg): ~0.14 m per pixel on the ground.
const HFOV_DEG: f32 = 40.0;
/// Mismatched pixels must lie within this many pixels of the polygon's edge.
const TOLERANCE_PX: f64 = 1.0;

/// Renders the scene from above its origin and counts (roof pixels,
/// polygon pixels, pixels that disagree by more than the tolerance).
fn compare(scene: &Scene, poly: &[DVec2]) -> (usize, usize, usize) {
    let intr = Intrinsics::from_hfov(IMAGE_PX, IMAGE_PX, HFOV_DEG.to_radians());
    let r = scene.recipient();
    let eave_z = scene.lots[r as usize].house.wall_height_m as f64;
    let renderer = Renderer::new(&scene.build_geometry());
    // The scene's origin is the footprint centroid: look down on it.
    let view = CameraView::down_with(&Pose::new(Vec3::new(0.0, 0.0, CAMERA_HEIGHT_M), 0.0), intr);
    let out = renderer.render(&view);
    let m_per_px = (CAMERA_HEIGHT_M as f64 - eave_z) / intr.fx as f64;
    let (mut roof_px, mut expected_px, mut far_off) = (0, 0, 0);
    for v in 0..IMAGE_PX as usize {
        for u in 0..IMAGE_PX as usize {
            let (o, d) = view.ray(u as f32 + 0.5, v as f32 + 0.5);
            let t = (eave_z - o.z as f64) / d.z as f64;
            let p = DVec2::new(o.x as f64 + t * d.x as f64, o.y as f64 + t * d.y as f64);
            let expected = polygon::contains_point(poly, p);
            let seen =
                out.labels.get(u, v) == Some(AerialClass::Roof) && out.lot_at(u, v) == Some(r);
            roof_px += seen as usize;
            expected_px += expected as usize;
            if seen != expected && polygon::distance_to_boundary(poly, p) / m_per_px > TOLERANCE_PX
            {
                far_off += 1;
            }
        }
    }
    (roof_px, expected_px, far_off)
}

#[test]
fn aerial_roof_matches_projected_osm_polygon_within_one_pixel() {
    let map = OsmMap::load(
        &PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/osm/test.osm.pbf"),
    )
    .unwrap();
    let n_houses = map.houses().len();
    let mut checked = 0;
    for i in (0..n_houses).step_by(n_houses / 8) {
        let scene = map.scene_for_house(i, 2).unwrap();
        let poly: Vec<DVec2> =
            footprint_in_scene(&map.houses()[i].footprint_m, map.scene_origin(i).unwrap())
                .iter()
                .map(|p| p.as_dvec2())
                .collect();
        let (roof_px, expected_px, far_off) = compare(&scene, &poly);
        assert!(
            expected_px > 500,
            "house {i}: footprint covers only {expected_px} px"
        );
        assert_eq!(
            far_off,
            0,
            "house {i} (OSM {}): {far_off} pixels disagree by more than {TOLERANCE_PX} px (roof {roof_px} px, polygon {expected_px} px)",
            map.houses()[i].osm_id
        );
        if checked == 0 {
            // The check can fail: a 0.4 m overhang (~3 px) is caught.
            let mut wide = scene.clone();
            let r = wide.recipient() as usize;
            wide.lots[r].house.roof.overhang_m = 0.4;
            let (_, _, off) = compare(&wide, &poly);
            assert!(
                off > 50,
                "an overhanging roof went unnoticed ({off} px off)"
            );
        }
        checked += 1;
    }
    assert!(checked >= 8);
}
