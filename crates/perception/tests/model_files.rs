//! Loading weights: round trip, and clear errors for every kind of mismatch.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::temp_dir;
use doorstep_core::{AerialClass, CameraFrame, Intrinsics, Pose, RgbImage, T_BODY_DOWNCAM};
use doorstep_perception::segment::{ModelSpec, SPEC_FILE, Unet, WEIGHTS_FILE, cpu_device};
use doorstep_perception::{PerceptionError, Segmenter, UnetSegmenter};

fn saved_model(name: &str) -> (std::path::PathBuf, UnetSegmenter) {
    let dir = temp_dir(name);
    let spec = ModelSpec::new(32, 32, 4, 4);
    let seg = UnetSegmenter::from_model(Unet::new(spec.shape(), &cpu_device()), spec).unwrap();
    seg.save(&dir).unwrap();
    (dir, seg)
}

#[test]
fn saved_weights_load_back_bit_identically() {
    let (dir, seg) = saved_model("roundtrip");
    let back = UnetSegmenter::load(&dir).unwrap();
    let img = RgbImage::from_fn(32, 32, |u, v| image::Rgb([u as u8 * 8, v as u8 * 8, 77]));
    assert_eq!(
        seg.segment_image(&img).unwrap(),
        back.segment_image(&img).unwrap()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn weights_of_the_wrong_shape_fail_with_a_clear_message() {
    let (dir, _) = saved_model("shape");
    let mut spec = ModelSpec::new(32, 32, 6, 4);
    spec.provenance = "edited".into();
    std::fs::write(dir.join(SPEC_FILE), spec.to_json_pretty()).unwrap();
    let err = UnetSegmenter::load(&dir).unwrap_err();
    assert!(
        matches!(err, PerceptionError::WeightsMismatch { .. }),
        "{err}"
    );
    let msg = err.to_string();
    assert!(
        msg.contains("Shape mismatch") && msg.contains("same training run"),
        "{msg}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_sidecar_with_the_wrong_class_count_is_rejected() {
    let (dir, _) = saved_model("classes");
    let mut spec = ModelSpec::new(32, 32, 4, 4);
    spec.classes.truncate(6);
    std::fs::write(dir.join(SPEC_FILE), spec.to_json_pretty()).unwrap();
    let msg = UnetSegmenter::load(&dir).unwrap_err().to_string();
    assert!(
        msg.contains("predicts 6 classes") && msg.contains("retrain"),
        "{msg}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn corrupt_or_missing_files_are_errors_not_panics() {
    let (dir, _) = saved_model("corrupt");
    std::fs::write(dir.join(WEIGHTS_FILE), b"not a safetensors file").unwrap();
    assert!(UnetSegmenter::load(&dir).is_err());
    std::fs::remove_file(dir.join(WEIGHTS_FILE)).unwrap();
    let msg = UnetSegmenter::load(&dir).unwrap_err().to_string();
    assert!(msg.contains(WEIGHTS_FILE), "{msg}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn frames_of_any_size_come_back_labelled_at_their_own_size() {
    let (dir, mut seg) = saved_model("sizes");
    for (w, h) in [(32, 32), (77, 45), (640, 480)] {
        let frame = CameraFrame {
            id: 1,
            stamp_s: 0.0,
            intrinsics: Intrinsics::from_hfov(w, h, 1.5),
            t_body_cam: T_BODY_DOWNCAM,
            pose_est: Pose::default(),
            image: RgbImage::from_pixel(w, h, image::Rgb([90, 140, 60])),
        };
        let m = seg.segment(&frame).unwrap();
        assert_eq!((m.width(), m.height()), (w as usize, h as usize));
        // A uniform image gets one label everywhere away from the borders.
        let c = m.get(w as usize / 2, h as usize / 2).unwrap();
        assert!(AerialClass::ALL.contains(&c));
    }
    assert_eq!(seg.name(), "unet");
    let empty = RgbImage::new(0, 0);
    assert!(seg.segment_image(&empty).is_err());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_shipped_weights_load_and_label_a_frame_at_its_size() {
    let seg = UnetSegmenter::load_default().unwrap();
    assert_eq!(seg.spec().classes.len(), AerialClass::COUNT);
    // A uniform lawn-green image should come out mostly grass.
    let img = RgbImage::from_pixel(300, 200, image::Rgb([88, 128, 60]));
    let m = seg.segment_image(&img).unwrap();
    assert_eq!((m.width(), m.height()), (300, 200));
    let grass = m.histogram()[AerialClass::Grass.index() as usize];
    assert!(grass > 300 * 200 / 2, "only {grass} grass pixels");
}

/// A deterministic textured test input (planar, normalised like a photo).
fn textured_input(w: usize, h: usize) -> Vec<f32> {
    let img = RgbImage::from_fn(w as u32, h as u32, |u, v| {
        let n = (u.wrapping_mul(73_856_093) ^ v.wrapping_mul(19_349_663)) % 61;
        image::Rgb([
            (u * 255 / w as u32) as u8,
            (v * 255 / h as u32) as u8,
            (90 + n * 2) as u8,
        ])
    });
    doorstep_perception::image_ops::rgb_to_planar(&img)
}

/// Largest |engine - burn| over all logits, and the largest |burn| for scale.
fn engine_vs_burn(seg: &UnetSegmenter, w: usize, h: usize) -> (f32, f32) {
    let s = seg.spec().full_res_scale;
    let x = vec![textured_input(s * w, s * h)];
    let fast = seg.predict_logits_sized(&x, w, h).unwrap();
    let slow = seg.predict_logits_reference(&x, w, h).unwrap();
    assert_eq!(fast.len(), slow.len());
    let diff = fast
        .iter()
        .zip(&slow)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);
    let scale = slow.iter().map(|v| v.abs()).fold(0.0, f32::max);
    (diff, scale)
}

/// Asserts that the engine's logits are burn's within 1e-4 of their scale,
/// and that the logits are not all near zero (`min_scale`), which would test nothing.
fn assert_engine_matches_burn(seg: &UnetSegmenter, w: usize, h: usize, what: &str, min_scale: f32) {
    let (diff, scale) = engine_vs_burn(seg, w, h);
    assert!(
        scale > min_scale,
        "{what}: logits of scale {scale} test nothing"
    );
    assert!(
        diff <= 1e-4 * scale.max(1.0),
        "{what}: engine differs from burn by {diff} (scale {scale})"
    );
}

/// A freshly initialised network of this spec.
/// A network drawn from a fixed seed: an unseeded draw made the mirror
/// test below fail once in a workspace run (a draw that happened to be
/// mirror-symmetric), and every RNG here is seeded. Some draws are: seed
/// 20261218 gives logits that do not change when the frame is mirrored at
/// all, which that test's own check of its fixture catches.
fn random_network(spec: ModelSpec) -> UnetSegmenter {
    UnetSegmenter::from_model(Unet::seeded(spec.shape(), &cpu_device(), 2026), spec).unwrap()
}

#[test]
fn the_engine_computes_what_burn_computes() {
    // The shipped weights carry real batch-norm statistics; a non-square input
    // catches a swapped width and height.
    let shipped = UnetSegmenter::load_default().unwrap();
    assert_engine_matches_burn(&shipped, 96, 64, "shipped weights", 1.0);
    // Without the full-resolution branch the logits are up-sampled instead.
    let no_branch = random_network(ModelSpec::new(32, 32, 4, 0));
    assert_engine_matches_burn(&no_branch, 48, 32, "no branch", 0.0);
    // A branch that reads the frame at twice the output size (stride 2), the
    // trunk reading it halved: 96 x 64 in, 48 x 32 logits out.
    let mut spec = ModelSpec::new(32, 32, 4, 4);
    spec.full_res_scale = 2;
    let seg = random_network(spec.clone());
    assert_engine_matches_burn(&seg, 48, 32, "scale 2", 0.0);
    // A second convolution in that branch, at the output's resolution.
    spec.full_res_depth = 2;
    assert_engine_matches_burn(&random_network(spec.clone()), 48, 32, "branch depth 2", 0.0);
    // A 3x3 convolution in the head, with the branch and without it.
    spec.full_res_depth = 1;
    spec.head_depth = 2;
    assert_engine_matches_burn(&random_network(spec), 48, 32, "head depth 2", 0.0);
    let mut spec = ModelSpec::new(32, 32, 4, 0);
    spec.head_depth = 2;
    assert_engine_matches_burn(
        &random_network(spec),
        48,
        32,
        "head depth 2, no branch",
        0.0,
    );
    let labels = seg.segment_image(&RgbImage::from_pixel(100, 60, image::Rgb([90, 130, 60])));
    let labels = labels.unwrap();
    assert_eq!((labels.width(), labels.height()), (100, 60));
    // The wrong input size is refused with the sizes in the message.
    let e = seg
        .predict_logits_sized(&[textured_input(48, 32)], 48, 32)
        .unwrap_err()
        .to_string();
    assert!(e.contains("reads 96x64 frames"), "{e}");
}

#[test]
fn every_experiment_kept_in_the_tree_still_loads_and_segments() {
    // `models/experiments/*` are weights the docs compare against the shipped
    // ones (and `--segmenter-model` flies); a format change that orphaned
    // them would make those comparisons unrepeatable.
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/experiments");
    let mut dirs: Vec<_> = std::fs::read_dir(&root)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.join(SPEC_FILE).exists())
        .collect();
    dirs.sort();
    assert!(!dirs.is_empty(), "no experiments under {}", root.display());
    for dir in dirs {
        let seg = UnetSegmenter::load(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
        let labels = seg
            .segment_image(&RgbImage::from_pixel(96, 64, image::Rgb([90, 130, 60])))
            .unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
        assert_eq!(
            (labels.width(), labels.height()),
            (96, 64),
            "{}",
            dir.display()
        );
    }
}

#[test]
fn averaged_views_make_the_logits_follow_the_frame_when_it_is_flipped_or_turned() {
    use doorstep_perception::image_ops::{d4_unview, d4_view};
    // A network that reads the frame at twice its output (as the shipped one
    // does), on a non-square frame so a quarter turn swaps the sides.
    let mut spec = ModelSpec::new(32, 32, 4, 4);
    spec.full_res_scale = 2;
    let mut seg = random_network(spec);
    let (w, h) = (48, 32);
    let x = textured_input(2 * w, 2 * h);
    let classes = AerialClass::COUNT;
    let single = seg
        .predict_logits_sized(std::slice::from_ref(&x), w, h)
        .unwrap();
    // One view: a random network is not symmetric, so the mirror's logits
    // are not the logits mirrored (else the checks below test nothing).
    let (mx, _, _) = d4_view(&x, 3, 2 * h, 2 * w, 1);
    let of_mirror = seg
        .predict_logits_sized(std::slice::from_ref(&mx), w, h)
        .unwrap();
    let asym = d4_unview(&of_mirror, classes, h, w, 1)
        .iter()
        .zip(&single)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);
    assert!(
        asym > 1e-3,
        "the random network is mirror-symmetric ({asym})"
    );
    let scale = single.iter().map(|v| v.abs()).fold(0.0, f32::max);
    // With 2 views the logits follow a mirrored frame; with 8, any flip or turn.
    for (views, view) in [(2usize, 1u8), (8, 1), (8, 6), (8, 7)] {
        seg.set_test_time_views(views).unwrap();
        let avg = seg
            .predict_logits_sized(std::slice::from_ref(&x), w, h)
            .unwrap();
        let (vx, vh2, vw2) = d4_view(&x, 3, 2 * h, 2 * w, view);
        let (vh, vw) = (vh2 / 2, vw2 / 2);
        let of_view = seg.predict_logits_sized(&[vx], vw, vh).unwrap();
        let back = d4_unview(&of_view, classes, vh, vw, view);
        let diff = back
            .iter()
            .zip(&avg)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        assert!(
            diff <= 1e-4 * scale.max(1.0),
            "{views} views, view {view}: off by {diff} (scale {scale})"
        );
    }
    // Labels come back at the frame's size, and a bad count is refused.
    let labels = seg
        .segment_image(&RgbImage::from_pixel(100, 60, image::Rgb([90, 130, 60])))
        .unwrap();
    assert_eq!((labels.width(), labels.height()), (100, 60));
    let e = seg.set_test_time_views(3).unwrap_err().to_string();
    assert!(e.contains("test_time_views 3 must be 1, 2, 4 or 8"), "{e}");
}

#[test]
fn scoring_at_the_camera_resolution_reads_the_frames_own_labels() {
    use doorstep_core::dataset::Split;
    use doorstep_perception::eval::{EvalMode, evaluate_with};
    let (dir, seg) = saved_model("camera-resolution");
    // A 32 px sample (the network's size) with a 64 px frame and its labels.
    let mut s = common::synthetic_sample(5, 32, Split::Test);
    let (n, m) = (32usize, 64usize);
    s.image_full = Some(image::imageops::resize(
        &s.image,
        m as u32,
        m as u32,
        image::imageops::FilterType::Nearest,
    ));
    let full = doorstep_core::LabelMap::from_fn(m, m, |u, v| {
        s.labels.get(u / 2, v / 2).unwrap_or(AerialClass::Grass)
    });
    // Without the frame's labels the mode is a clear error, not a silent
    // fall-back to the stored ones.
    let err = evaluate_with(&seg, std::slice::from_ref(&s), EvalMode::CameraResolution)
        .unwrap_err()
        .to_string();
    assert!(err.contains("label_full"), "{err}");
    s.labels_full = Some(full);
    let (at_frame, preds) =
        evaluate_with(&seg, std::slice::from_ref(&s), EvalMode::CameraResolution).unwrap();
    let (stored, _) =
        evaluate_with(&seg, std::slice::from_ref(&s), EvalMode::NetworkInput).unwrap();
    assert_eq!(at_frame.confusion.total(), (m * m) as u64);
    assert_eq!(stored.confusion.total(), (n * n) as u64);
    assert_eq!((preds[0].width(), preds[0].height()), (m, m));
    // A frame of the network's own size is labelled exactly as `segment_sample`
    // labels it: the up-sampling is then the identity.
    let mut same = s.clone();
    same.image_full = Some(s.image.clone());
    assert_eq!(
        seg.segment_sample_at_frame(&same).unwrap(),
        seg.segment_sample(&same).unwrap()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_fingerprint_names_the_files_built_in_and_changes_with_any_byte() {
    use doorstep_perception::segment::{dir_fingerprint, model_fingerprint, shipped_fingerprint};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/segmenter");
    // The build tracks the included files, so the binary's weights are the ones on disk.
    assert_eq!(dir_fingerprint(&dir), Some(shipped_fingerprint()));
    assert_eq!(dir_fingerprint(&dir.join("no-such-dir")), None);
    let a = model_fingerprint(b"{\"x\":1}", &[1, 2, 3]);
    assert_eq!(a.len(), 16);
    assert_ne!(a, model_fingerprint(b"{\"x\":2}", &[1, 2, 3]));
    assert_ne!(a, model_fingerprint(b"{\"x\":1}", &[1, 2, 4]));
    assert_eq!(a, model_fingerprint(b"{\"x\":1}", &[1, 2, 3]));
}
