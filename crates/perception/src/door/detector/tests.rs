//! The detector end to end on tiny synthetic images: a bright rectangle on
//! a dark textured wall is a door, a wide one a garage door.

use super::data::{DetectorSample, LabelScheme, load_yolo_folder};
use super::evaluate::evaluate_samples;
use super::loss::{HeadTargets, TargetBox};
use super::net::DetectorNet;
use super::spec::DetectorSpec;
use super::train::{DetectorData, DetectorTrainConfig, train_detector};
use super::{LearnedDoorDetector, load_detector};
use crate::door::ImageBox;
use crate::image_ops::rgb_to_planar;
use crate::segment::backprop::Adam;
use crate::segment::engine::FeatureMap;
use doorstep_core::RgbImage;
use std::path::{Path, PathBuf};

const W: u32 = 64;
const H: u32 = 48;

fn tiny_spec() -> DetectorSpec {
    DetectorSpec {
        input_width: W as usize,
        input_height: H as usize,
        channels: [8, 8, 12, 12, 12],
        ..DetectorSpec::default()
    }
}

/// Image `k`: a textured dark wall with a bright door (and, for odd `k`, a
/// wide orange garage door), and its YOLO label text.
fn synthetic(k: usize) -> (RgbImage, String) {
    let mut img = RgbImage::from_fn(W, H, |x, y| {
        let t = ((x * 7 + y * 13 + k as u32 * 5) % 17) as u8;
        image::Rgb([40 + t, 35 + t, 30 + t])
    });
    let (dx, dy, dw, dh) = (6 + 9 * (k as u32 % 4), 8 + 2 * (k as u32 % 3), 10, 26);
    for y in dy..dy + dh {
        for x in dx..dx + dw {
            img.put_pixel(x, y, image::Rgb([230, 220, 200]));
        }
    }
    let yolo = |c: u32, x: u32, y: u32, w: u32, h: u32| {
        format!(
            "{c} {} {} {} {}\n",
            (x as f32 + w as f32 / 2.0) / W as f32,
            (y as f32 + h as f32 / 2.0) / H as f32,
            w as f32 / W as f32,
            h as f32 / H as f32
        )
    };
    let mut text = yolo(0, dx, dy, dw, dh);
    if k % 2 == 1 {
        let (gx, gy, gw, gh) = (if dx > 30 { 2 } else { 40 }, 20, 22, 20);
        for y in gy..gy + gh {
            for x in gx..gx + gw {
                img.put_pixel(x, y, image::Rgb([220, 120, 30]));
            }
        }
        text += &yolo(1, gx, gy, gw, gh);
    }
    (img, text)
}

/// A YOLO folder of `n` synthetic images in a fresh temp directory.
fn write_folder(name: &str, n: usize) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("doorstep-detector-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    for sub in ["images", "labels"] {
        std::fs::create_dir_all(dir.join(sub)).unwrap();
    }
    for k in 0..n {
        let (img, text) = synthetic(k);
        img.save(dir.join("images").join(format!("{k:03}.png")))
            .unwrap();
        std::fs::write(dir.join("labels").join(format!("{k:03}.txt")), text).unwrap();
    }
    dir
}

fn load(dir: &Path, scheme: LabelScheme) -> Vec<DetectorSample> {
    load_yolo_folder(dir, scheme, W as usize, H as usize).unwrap()
}

#[test]
fn a_tiny_network_overfits_bright_doors_to_ap_one_and_the_folder_scores_it() {
    let dir = write_folder("overfit", 6);
    let samples = load(&dir, LabelScheme::DoorAndGarage);
    assert_eq!(samples.len(), 6);
    let spec = tiny_spec();
    let mut net = DetectorNet::seeded(&spec, 7);
    let inputs: Vec<FeatureMap> = samples
        .iter()
        .map(|s| FeatureMap {
            channels: 3,
            height: H as usize,
            width: W as usize,
            data: rgb_to_planar(&s.image),
        })
        .collect();
    let targets: Vec<HeadTargets> = samples
        .iter()
        .map(|s| HeadTargets::new(&s.boxes, &s.ignored, W as usize, H as usize))
        .collect();
    let mut adam = Adam::default();
    let first = net.forward_backward(inputs.clone(), &targets).total();
    let mut last = first;
    for _ in 0..300 {
        last = net.forward_backward(inputs.clone(), &targets).total();
        adam.step_params(net.params_mut(), 5e-3);
    }
    assert!(last < 0.2 * first, "loss {first} -> {last}");
    let det = LearnedDoorDetector::from_net(spec, &net);
    let s = evaluate_samples(&det, &samples, 0.3);
    assert_eq!(s.ap50, 1.0, "{s:?}");
    assert_eq!(s.garage_false_positives, 0, "{s:?}");
    assert_eq!((s.images, s.true_doors), (6, 6));
    // Read as a user's folder, class 1 is no garage door but ignored.
    let door_only = load(&dir, LabelScheme::DoorOnly);
    assert!(door_only[1].truth().garage_doors.is_empty());
    assert_eq!(door_only[1].ignored.len(), 1);
    assert_eq!(evaluate_samples(&det, &door_only, 0.3).ap50, 1.0);
    // The frame path (letterbox, back to frame pixels) finds the same door.
    let (img, _) = synthetic(0);
    let found = det.detect_image(&img, 0.3);
    let truth = &samples[0].boxes[0].bbox;
    assert!(
        found
            .iter()
            .any(|d| crate::door::metrics::iou(&d.bbox, truth) >= 0.5),
        "{found:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn training_writes_its_files_and_repeats_itself_from_the_seed() {
    let dir = write_folder("train", 4);
    let samples = load(&dir, LabelScheme::DoorAndGarage);
    let data = DetectorData {
        sim_train: samples.clone(),
        sim_val: samples.clone(),
        real_train: samples.clone(),
        real_val: samples,
    };
    let cfg = DetectorTrainConfig {
        steps: 6,
        batch_size: 3,
        warmup_steps: 2,
        val_every: 3,
        spec: tiny_spec(),
        ..DetectorTrainConfig::default()
    };
    let run = |name: &str| {
        let out = dir.join(name);
        let report = train_detector(&cfg, &data, &out, "test", false).unwrap();
        assert_eq!(report.steps_done, 6);
        assert_eq!(report.val.len(), 2);
        for f in ["history.json", "loss.png", "ap.png", "train-config.json"] {
            assert!(out.join(f).exists(), "{f}");
        }
        load_detector(&out).unwrap()
    };
    let (spec_a, a) = run("a");
    let (spec_b, b) = run("b");
    assert_eq!(spec_a, spec_b);
    assert_eq!(a.convs[0].weight.value, b.convs[0].weight.value);
    assert_eq!(a.head.weight.value, b.head.weight.value);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_malformed_batch_gives_a_nan_loss_not_a_panic() {
    let spec = tiny_spec();
    let mut net = DetectorNet::seeded(&spec, 1);
    assert!(net.forward_backward(Vec::new(), &[]).total().is_nan());
    let x = FeatureMap {
        channels: 3,
        height: 48,
        width: 64,
        data: vec![0.0; 3 * 48 * 64],
    };
    let wrong = HeadTargets::new(
        &[TargetBox {
            class: 0,
            bbox: ImageBox {
                u_min: 1.0,
                v_min: 1.0,
                u_max: 9.0,
                v_max: 9.0,
            },
        }],
        &[],
        32,
        32,
    );
    assert!(net.forward_backward(vec![x], &[wrong]).total().is_nan());
}
