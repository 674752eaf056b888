//! `doorstep osm list` and `doorstep osm show` on the vendored OpenStreetMap
//! fixture (map data (c) OpenStreetMap contributors, ODbL), and their errors on
//! damaged input.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::PathBuf;
use std::process::{Command, Output};

fn fixture() -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../sim/tests/fixtures/osm/test.osm.pbf")
        .to_str()
        .unwrap()
        .to_string()
}

fn doorstep(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_doorstep"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn osm_list_reports_houses_and_skips() {
    let out = doorstep(&["osm", "list", &fixture()]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("(c) OpenStreetMap contributors, ODbL"));
    let usable: usize = text
        .lines()
        .find_map(|l| l.strip_suffix(" usable houses"))
        .unwrap()
        .trim()
        .parse()
        .unwrap();
    assert!(usable >= 500, "{usable} usable houses");
    // One row per usable house, then the skip table.
    let rows = text
        .lines()
        .filter(|l| {
            l.trim_start()
                .chars()
                .next()
                .is_some_and(|c| c.is_ascii_digit())
                && l.contains("  ")
        })
        .count();
    assert!(rows >= usable, "{rows} rows for {usable} houses");
    assert!(text.contains("skipped ") && text.contains("missing-nodes"));
}

#[test]
fn osm_show_writes_a_scene_with_attribution() {
    let dir = std::env::temp_dir().join(format!("doorstep-osm-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("scene.json");
    let out = doorstep(&[
        "osm",
        "show",
        &fixture(),
        "--near",
        "60.5241,26.9470",
        "--out",
        json.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let scene = doorstep_sim::world::Scene::load(&json).unwrap();
    assert_eq!(
        scene.attribution.as_deref(),
        Some("(c) OpenStreetMap contributors, ODbL")
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn scene_renders_the_real_house_not_a_generated_one() {
    let dir = std::env::temp_dir().join(format!("doorstep-osm-scene-{}", std::process::id()));
    let out = doorstep(&[
        "scene",
        "--osm",
        &fixture(),
        "--house",
        "0",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let scene = doorstep_sim::world::Scene::load(&dir.join("scene.json")).unwrap();
    assert_eq!(
        scene.attribution.as_deref(),
        Some("(c) OpenStreetMap contributors, ODbL"),
        "{}",
        scene.name
    );
    assert!(dir.join("aerial.png").is_file());
    // --house without --osm is a usage error, not a silently generated scene.
    let out = doorstep(&["scene", "--house", "0", "--out", dir.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--osm"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn osm_errors_are_clear() {
    let dir = std::env::temp_dir().join(format!("doorstep-osm-cli-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cut = dir.join("cut.osm.pbf");
    let bytes = std::fs::read(fixture()).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let out = doorstep(&["osm", "list", cut.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("truncated or corrupt") && !err.contains("panicked"),
        "{err}"
    );
    let out = doorstep(&["osm", "show", &fixture(), "--house", "999999"]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("doorstep osm list"));
    let _ = std::fs::remove_dir_all(&dir);
}
