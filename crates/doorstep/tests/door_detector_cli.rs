//! The learned door detector through the binary, with the shipped weights:
//! `eval doors --yolo` on a hand-made YOLO folder (`--json` and its fields),
//! `detect-door` writing its picture, and a model directory without a
//! sidecar refused by name.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn doorstep(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_doorstep"))
        .args(args)
        .output()
        .expect("run doorstep")
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("doorstep-door-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn shipped() -> String {
    concat!(env!("CARGO_MANIFEST_DIR"), "/../../models/door-detector").to_string()
}

/// A YOLO folder: the simulator's front view of house 5001 (the stereo
/// fixture) with a hand-drawn door label, and a blank wall with no label file.
fn hand_made_folder(dir: &Path) {
    std::fs::create_dir_all(dir.join("images")).unwrap();
    std::fs::create_dir_all(dir.join("labels")).unwrap();
    let fixture = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../perception/tests/fixtures/sim-front-5001/left.png"
    );
    std::fs::copy(fixture, dir.join("images/front.png")).unwrap();
    std::fs::write(
        dir.join("labels/front.txt"),
        "0 0.5 0.6 0.08 0.3\n3 0.1 0.1 0.05 0.05\n",
    )
    .unwrap();
    image::RgbImage::from_pixel(200, 150, image::Rgb([180, 170, 160]))
        .save(dir.join("images/wall.png"))
        .unwrap();
}

#[test]
fn eval_doors_scores_a_hand_made_yolo_folder_as_one_json_object() {
    let dir = temp("eval");
    hand_made_folder(&dir);
    let out = doorstep(&[
        "eval",
        "doors",
        "--yolo",
        dir.to_str().unwrap(),
        "--model",
        &shipped(),
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for key in ["ap50", "precision", "recall", "garage_false_positives"] {
        let x = v[key].as_f64().unwrap_or(-1.0);
        assert!(
            (0.0..=1.0).contains(&x) || key == "garage_false_positives",
            "{key}: {v}"
        );
    }
    assert_eq!(v["images"], 2, "{v}");
    assert_eq!(
        v["garage_false_positives"], 0,
        "a YOLO folder has no garage doors"
    );
    // detect-door draws the photo with its boxes.
    let png = dir.join("front-doors.png");
    let out = doorstep(&[
        "detect-door",
        "--image",
        dir.join("images/front.png").to_str().unwrap(),
        "--out",
        png.to_str().unwrap(),
        "--model",
        &shipped(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let drawn = image::open(&png).unwrap();
    assert_eq!((drawn.width(), drawn.height()), (320, 240));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_model_directory_without_a_sidecar_is_refused_by_name() {
    let dir = temp("nomodel");
    std::fs::create_dir_all(&dir).unwrap();
    let out = doorstep(&[
        "eval",
        "doors",
        "--yolo",
        dir.to_str().unwrap(),
        "--model",
        dir.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("door-detector.json") && err.contains("doorstep train door-detector"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
