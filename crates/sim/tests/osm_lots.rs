//! Lots, doors and driveways of the fixture's usable houses.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use doorstep_sim::osm::{OsmMap, polygon};

fn map() -> OsmMap {
    OsmMap::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/osm/test.osm.pbf"))
        .unwrap()
}

#[test]
fn lots_hold_their_house_and_do_not_overlap() {
    let map = map();
    let houses = map.houses();
    for h in houses {
        let lot = &h.plan.lot;
        assert!(
            polygon::signed_area(lot) > h.area_m2,
            "house {} lot smaller than house",
            h.osm_id
        );
        assert!(polygon::is_simple(lot));
        for v in &h.footprint_m {
            assert!(
                polygon::contains_point(lot, *v) || polygon::distance_to_boundary(lot, *v) < 1e-6,
                "house {} sticks out of its lot",
                h.osm_id
            );
        }
    }
    let mut overlaps = 0;
    for (i, a) in houses.iter().enumerate() {
        for b in &houses[i + 1..] {
            if a.centroid_m.distance(b.centroid_m) > 120.0 {
                continue;
            }
            let shared = polygon::clip_convex(&a.plan.lot, &b.plan.lot);
            if polygon::signed_area(&shared) > 0.01 {
                overlaps += 1;
            }
            // A neighbour's house never stands on this lot.
            assert!(
                !polygon::polygons_overlap(&a.plan.lot, &b.footprint_m)
                    || b.footprint_m
                        .iter()
                        .all(|v| !polygon::contains_point(&a.plan.lot, *v)),
                "house {} stands on the lot of {}",
                b.osm_id,
                a.osm_id
            );
        }
    }
    assert_eq!(overlaps, 0, "{overlaps} pairs of lots overlap");
}

#[test]
fn front_door_is_mid_wall_facing_a_street() {
    let map = map();
    let streets = &map.features().streets;
    for h in map.houses() {
        let p = &h.plan;
        let n = h.footprint_m.len();
        let (a, b) = (
            h.footprint_m[p.door_wall],
            h.footprint_m[(p.door_wall + 1) % n],
        );
        assert!(p.door_center.distance((a + b) * 0.5) < 1e-9);
        let e = (b - a).normalize();
        assert!((p.door_normal.dot(e)).abs() < 1e-9);
        // Outward: just outside the door is outside the house.
        assert!(!polygon::contains_point(
            &h.footprint_m,
            p.door_center + p.door_normal * 0.05
        ));
        assert!(polygon::contains_point(
            &h.footprint_m,
            p.door_center - p.door_normal * 0.05
        ));
        // The street it faces is drivable and within reach.
        let s = &streets[p.street];
        assert!(s.drivable);
        assert!(p.street_distance_m <= doorstep_sim::osm::select::MAX_STREET_DISTANCE_M);
        // The driveway reaches the street's carriageway and touches no house.
        let d = &p.driveway;
        let end = 0.5 * (d[1] + d[2]);
        let to_street = s
            .points
            .windows(2)
            .map(|w| polygon::point_segment(end, w[0], w[1]).0)
            .fold(f64::INFINITY, f64::min);
        assert!(
            to_street <= 0.5 * s.width_m,
            "house {}: driveway ends {to_street} m from the centreline",
            h.osm_id
        );
        assert!(p.front_yard_m2 >= doorstep_sim::osm::select::MIN_FRONT_YARD_M2);
        assert!(p.back_yard_m2 >= doorstep_sim::osm::select::MIN_BACK_YARD_M2);
    }
}

#[test]
fn nearest_house_finds_each_house_by_its_own_centroid() {
    let map = map();
    for (i, h) in map.houses().iter().enumerate().step_by(37) {
        let (j, d) = map.nearest_house(h.lat_deg, h.lon_deg).unwrap();
        assert_eq!(j, i);
        assert_eq!(d, 0.0, "centroid of house {} lies outside it", h.osm_id);
    }
}
