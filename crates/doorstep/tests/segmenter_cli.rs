//! End to end through the binary: render a tiny aerial dataset with the
//! simulator, train a tiny U-Net on it for a few steps (the loss must fall),
//! evaluate it (`--json`), and segment one of its images with `doorstep segment`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Path, PathBuf};
use std::process::Command;

fn doorstep(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_doorstep"))
        .args(args)
        .output()
        .expect("run doorstep");
    assert!(
        out.status.success(),
        "doorstep {args:?} failed:\n{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// Runs doorstep expecting it to fail; returns its stderr.
fn doorstep_fails(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_doorstep"))
        .args(args)
        .output()
        .expect("run doorstep");
    assert!(
        !out.status.success(),
        "doorstep {args:?} should have failed:\n{}",
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("doorstep-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn dataset_train_eval_segment_round_trip() {
    let root = temp("segmenter");
    let data = root.join("data");
    let model = root.join("model");
    doorstep(&[
        "dataset",
        "aerial",
        "--seeds",
        "3001..3004",
        "--out",
        s(&data),
        "--image-px",
        "64",
        "--suns",
        "1",
        "--views",
        "3",
        "--val-fraction",
        "0.25",
        "--test-fraction",
        "0.25",
    ]);
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(data.join("manifest.json")).unwrap())
            .unwrap();
    assert_eq!(manifest["samples"].as_array().unwrap().len(), 12);
    assert_eq!(manifest["seeds"]["test"]["first"], 3004);
    // Each view is also kept as rendered (128 px), which the network below
    // reads through its full-resolution branch (`full_res_scale` 2).
    let full = manifest["samples"][0]["image_full"].as_str().unwrap();
    let full = image::open(data.join(full)).unwrap();
    assert_eq!((full.width(), full.height()), (128, 128));

    let cfg = root.join("tiny.json");
    std::fs::write(
        &cfg,
        r#"{"steps": 40, "batch_size": 4, "crop_px": 48, "input_px": 64, "base_channels": 4,
            "full_res_channels": 4, "full_res_scale": 2, "weight_init": "engine", "learning_rate": 0.01,
            "warmup_steps": 4, "val_every": 20, "log_every": 5}"#,
    )
    .unwrap();
    doorstep(&[
        "train",
        "segmenter",
        "--data",
        s(&data),
        "--out",
        s(&model),
        "--config",
        s(&cfg),
    ]);
    let history: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(model.join("history.json")).unwrap())
            .unwrap();
    let losses: Vec<f64> = history["train"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["loss"].as_f64().unwrap())
        .collect();
    let (first, last) = (losses[0], *losses.last().unwrap());
    // From this crate's own initialisation (`weight_init` engine, so the
    // test builds without burn) these 40 steps take the loss down by about
    // a tenth; `train_tiny` holds the stronger bar on a longer run.
    assert!(last < 0.95 * first, "loss did not fall: {losses:?}");
    assert!(model.join("loss.png").exists() && model.join("iou.png").exists());
    // Refitting the offsets with the shadowed-roof floor and blob margins.
    let calibrate = [
        "train",
        "calibrate",
        "--data",
        s(&data),
        "--model",
        s(&model),
    ];
    let out = doorstep(
        &[
            &calibrate[..],
            &[
                "--heights",
                "0",
                "100",
                "--min-shadowed-roof",
                "0.5",
                "--blob-margins",
            ],
        ]
        .concat(),
    );
    assert!(out.contains("class bias fitted"), "{out}");
    // The removed calibration options are refused by name.
    for flag in [
        "--test-time-views",
        "--shadowed-roof-confidence",
        "--shadow-roof-boost",
    ] {
        let err = doorstep_fails(&[&calibrate[..], &[flag]].concat());
        assert!(err.contains(flag), "{err}");
    }

    let eval_out = root.join("eval");
    let json = doorstep(&[
        "eval",
        "segmenter",
        "--data",
        s(&data),
        "--model",
        s(&model),
        "--out",
        s(&eval_out),
        "--min-height",
        "0",
        "--max-height",
        "100",
        "--json",
    ]);
    let v: serde_json::Value = serde_json::from_str(json.trim()).unwrap();
    for key in ["iou", "mean_iou", "pixel_accuracy", "ms_per_frame", "seeds"] {
        assert!(v.get(key).is_some(), "{key} missing from {json}");
    }
    assert_eq!(v["seeds"], serde_json::json!([3004]));
    // It segmented the camera's frames (128 px), which this network reads.
    assert_eq!(v["frame_px"], serde_json::json!([128, 128]));
    let acc = v["pixel_accuracy"].as_f64().unwrap();
    assert!(acc > 0.0 && acc <= 1.0);
    assert!(eval_out.join("confusion.png").exists());
    assert!(eval_out.join("triptych_0.png").exists());

    let image = data.join(manifest["samples"][0]["image"].as_str().unwrap());
    let seg_out = root.join("seg");
    doorstep(&[
        "segment",
        "--image",
        s(&image),
        "--height",
        "25",
        "--hfov",
        "90",
        "--out",
        s(&seg_out),
        "--model",
        s(&model),
    ]);
    for f in ["mask.png", "overlay.png", "labels.png", "summary.json"] {
        assert!(seg_out.join(f).exists(), "{f} missing");
    }

    // The freshly trained weights fly without a rebuild, and the report says
    // which weights flew (a 40-step network finds no paved area: that is fine,
    // the name is what is checked here).
    let flown = doorstep(&[
        "deliver",
        "--seed",
        "7",
        "--target",
        "back-yard",
        "--noiseless",
        "--no-pictures",
        "--no-mcap",
        "--segmenter-model",
        s(&model),
    ]);
    assert!(
        flown.contains(&format!("segmenter: unet:{}", model.display())),
        "the report does not name the weights flown:\n{flown}"
    );
    let missing = root.join("no-such-model");
    let err = doorstep_fails(&["deliver", "--segmenter-model", s(&missing)]);
    assert!(
        err.contains("loading the segmenter in") && err.contains("no-such-model"),
        "{err}"
    );
    let err = doorstep_fails(&[
        "deliver",
        "--segmenter",
        "oracle",
        "--segmenter-model",
        s(&model),
    ]);
    assert!(err.contains("only applies to the U-Net"), "{err}");
    let _ = std::fs::remove_dir_all(&root);
}

/// The shipped weights against today's renderer. The renderer can change
/// under a frozen model without anything failing: the weights shipped before
/// 2026-12-16 had been trained before the grass got its mottling, and on fresh
/// renders of these seeds they scored pixel accuracy 0.854 and mean IoU 0.619
/// (they read the dark grass as trees); the retrained ones score 0.957 and
/// 0.757. Seeds 1217..1240 are the held-out test range of the shipped model.
#[test]
fn the_shipped_segmenter_still_reads_todays_renders() {
    let root = temp("shipped");
    let data = root.join("data");
    doorstep(&[
        "dataset",
        "aerial",
        "--seeds",
        "1217..1240",
        "--suns",
        "1",
        "--views",
        "1",
        "--out",
        s(&data),
    ]);
    let out = doorstep(&[
        "eval",
        "segmenter",
        "--data",
        s(&data),
        "--split",
        "train",
        "--min-height",
        "5",
        "--max-height",
        "40",
        "--threads",
        "2",
        "--out",
        s(&root.join("eval")),
        "--json",
    ]);
    let report: serde_json::Value = serde_json::from_str(&out).unwrap();
    let acc = report["pixel_accuracy"].as_f64().unwrap();
    let miou = report["mean_iou"].as_f64().unwrap();
    assert!(
        acc >= 0.93 && miou >= 0.70,
        "the shipped segmenter scores pixel accuracy {acc:.3}, mean IoU {miou:.3} on fresh \
         renders: retrain it (docs/segmenter.md) if the renderer changed"
    );
    let _ = std::fs::remove_dir_all(&root);
}
