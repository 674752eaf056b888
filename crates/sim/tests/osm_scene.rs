//! Scenes built from the OpenStreetMap fixture: every usable house gives a
//! valid scene whose recipient footprint is exactly the projected OSM polygon.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use doorstep_sim::osm::{HouseKey, OSM_ATTRIBUTION, OsmMap, scene::footprint_in_scene};
use doorstep_sim::world::{DoorKind, Footprint, Region, Scene};

fn map() -> OsmMap {
    OsmMap::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/osm/test.osm.pbf"))
        .unwrap()
}

#[test]
fn every_usable_house_builds_a_valid_scene() {
    let map = map();
    let t0 = std::time::Instant::now();
    let mut lots = 0;
    let mut scenes = 0;
    for seed in 1..=3u64 {
        for i in 0..map.houses().len() {
            let scene = map
                .scene_for_house(i, seed)
                .unwrap_or_else(|e| panic!("house {i} seed {seed}: {e}"));
            lots += scene.lots.len();
            scenes += 1;
            assert_eq!(scene.attribution.as_deref(), Some(OSM_ATTRIBUTION));
        }
    }
    eprintln!(
        "{scenes} scenes, {:.1} lots each, {:.1} ms per scene",
        lots as f64 / scenes as f64,
        t0.elapsed().as_secs_f64() * 1e3 / scenes as f64
    );
}

#[test]
fn recipient_footprint_is_the_projected_osm_polygon() {
    let map = map();
    for i in (0..map.houses().len()).step_by(23) {
        let h = &map.houses()[i];
        let scene = map.scene_for_house(HouseKey::OsmId(h.osm_id), 5).unwrap();
        let lot = &scene.lots[scene.recipient() as usize];
        let Footprint::Polygon { points } = &lot.house.footprint else {
            panic!("OSM houses use the polygon footprint");
        };
        let expected = footprint_in_scene(&h.footprint_m, map.scene_origin(i).unwrap());
        assert_eq!(points, &expected, "house {}", h.osm_id);
        // The projection itself: the first vertex is the projected OSM node.
        let origin = map.scene_origin(i).unwrap();
        let (lat, lon) = map.frame().unproject(h.footprint_m[0]);
        let again = map.project(lat, lon) - origin;
        assert!((again.as_vec2() - points[0]).length() < 1e-4);
        assert_eq!(
            lot.house.roof.overhang_m, 0.0,
            "no overhang: the roof seen from above is the footprint"
        );
    }
}

#[test]
fn scene_ground_truth_matches_the_plan() {
    let map = map();
    for i in (0..map.houses().len()).step_by(41) {
        let scene = map.scene_for_house(i, 9).unwrap();
        let r = scene.recipient();
        let door = scene.front_door(r).unwrap();
        assert_eq!(door.kind, DoorKind::Front);
        let h = &map.houses()[i];
        let n = h.plan.door_normal.as_vec2();
        assert!(
            (door.outward_normal.truncate() - n).length() < 1e-4,
            "door normal {:?} vs {n:?}",
            door.outward_normal
        );
        let drop = scene.drop_point(r).unwrap().truncate();
        let hit = scene.region_at(drop);
        assert_eq!(hit.lot, Some(r));
        assert_ne!(hit.region, Region::House);
        // Just inside the door is the house; just outside, the front yard or
        // the walkway; well behind the house, the back yard.
        let inside = h.plan.door_center - h.plan.door_normal * 0.3 - map.scene_origin(i).unwrap();
        assert_eq!(scene.region_at(inside.as_vec2()).region, Region::House);
        let outside = (h.plan.door_center + h.plan.door_normal * 0.3
            - map.scene_origin(i).unwrap())
        .as_vec2();
        assert!(matches!(
            scene.region_at(outside).region,
            Region::FrontPaved | Region::FrontYard
        ));
        let (front, _) = scene.house_axes(r).unwrap();
        assert!((front - n).length() < 1e-4);
        // JSON round trip keeps the attribution.
        let back = Scene::from_json_str(&scene.to_json_pretty(), "osm.json").unwrap();
        assert_eq!(back, scene);
    }
}

#[test]
fn scenes_are_deterministic_per_seed() {
    let map = map();
    let a = map.scene_for_house(3, 11).unwrap();
    let b = map.scene_for_house(3, 11).unwrap();
    let c = map.scene_for_house(3, 12).unwrap();
    assert_eq!(a, b);
    assert_ne!(a, c);
}
