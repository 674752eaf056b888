//! Loading the vendored OpenStreetMap fixture: house selection and skip counts.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;

use doorstep_sim::osm::{OsmMap, SkipReason};

fn fixture() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/osm/test.osm.pbf")
}

#[test]
fn fixture_has_enough_usable_houses() {
    let t0 = std::time::Instant::now();
    let map = OsmMap::load(&fixture()).unwrap();
    let dt = t0.elapsed();
    let f = map.features();
    eprintln!(
        "buildings {} streets {} (drivable {}) land {} trees {} houses {} in {:?}",
        f.buildings.len(),
        f.streets.len(),
        f.streets.iter().filter(|s| s.drivable).count(),
        f.land.len(),
        f.trees.len(),
        map.houses().len(),
        dt
    );
    for (r, c) in map.skipped().iter() {
        eprintln!("  skipped {c:5} {}", r);
    }
    for (r, c) in map.skipped_other().iter() {
        eprintln!("  other skipped {c:5} {}", r);
    }
    assert!(
        map.houses().len() >= 500,
        "only {} usable houses",
        map.houses().len()
    );
    assert_eq!(
        map.houses().len() + map.skipped().total(),
        f.buildings.len() + f.building_skips.total()
    );
    // The fixture's known defects: ways cut at the extract's border.
    assert!(map.skipped().get(SkipReason::MissingNodes) > 0);
    assert!(dt.as_secs_f64() < 30.0, "loading took {dt:?}");
}
