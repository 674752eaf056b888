//! Every usable house leaves room to land a parcel in its front and back yard.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use doorstep_sim::osm::OsmMap;
use doorstep_sim::world::{Region, Scene};
use glam::Vec2;

/// Obstacle clearance a landing spot needs (m): the paper's drone is ~1 m across.
const SPOT_CLEARANCE_M: f32 = 1.5;
/// Grid step when searching the yards (m).
const STEP_M: f32 = 0.5;

/// Whether some point of `region` on the recipient's lot has the clearance.
fn has_spot(scene: &Scene, region: Region) -> bool {
    let r = scene.recipient();
    let lot = &scene.lots[r as usize].boundary;
    let (mut lo, mut hi) = (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
    for p in lot {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    let mut y = lo.y;
    while y <= hi.y {
        let mut x = lo.x;
        while x <= hi.x {
            let p = Vec2::new(x, y);
            let hit = scene.region_at(p);
            if hit.lot == Some(r)
                && hit.region == region
                && scene.obstacle_clearance_2d(p) >= SPOT_CLEARANCE_M
            {
                return true;
            }
            x += STEP_M;
        }
        y += STEP_M;
    }
    false
}

#[test]
fn front_and_back_yards_have_landing_room() {
    let map = OsmMap::load(
        &PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/osm/test.osm.pbf"),
    )
    .unwrap();
    let n = map.houses().len();
    let (mut front, mut back, mut tried) = (0, 0, 0);
    for i in (0..n).step_by(5) {
        let scene = map.scene_for_house(i, 4).unwrap();
        front += has_spot(&scene, Region::FrontYard) as usize;
        back += has_spot(&scene, Region::BackYard) as usize;
        tried += 1;
    }
    eprintln!("of {tried} houses: front yard spot {front}, back yard spot {back}");
    assert!(
        front as f64 >= 0.95 * tried as f64,
        "front yard room in {front} of {tried}"
    );
    assert!(
        back as f64 >= 0.95 * tried as f64,
        "back yard room in {back} of {tried}"
    );
}
