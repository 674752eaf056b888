//! Scoring the detector on letterboxed samples ([`super::data`]): every
//! peak down to [`AP_SCORE_FLOOR`] for the average precision, the
//! operating threshold for precision, recall and garage false positives
//! ([`crate::door::metrics`]). Boxes are compared in input pixels, which
//! is the frame's up to one scale and shift: IoU does not change.

use super::data::DetectorSample;
use super::{LearnedDoorDetector, kind_of};
use crate::door::DoorDetection;
use crate::door::metrics::{DetectionScores, TrueBoxes, iou, score_detections};
use rayon::prelude::*;

/// The lowest score kept for the precision-recall curve.
pub const AP_SCORE_FLOOR: f32 = 0.02;
/// The IoU at which a detection matches a true box.
pub const MATCH_IOU: f32 = 0.5;

/// Every detection down to [`AP_SCORE_FLOOR`] on each sample (in parallel,
/// in sample order), less those on an ignored box: a detection that
/// matches a box of an ignored class (DoorDetect's cabinet and refrigerator
/// doors, handles) by [`MATCH_IOU`] and no true door is neither a hit nor a
/// false positive, as PASCAL VOC treats its "difficult" objects.
pub fn detect_samples(
    det: &LearnedDoorDetector,
    samples: &[DetectorSample],
) -> Vec<Vec<DoorDetection>> {
    samples
        .par_iter()
        .map(|s| {
            det.detect_input(&s.image, AP_SCORE_FLOOR)
                .into_iter()
                .map(|p| DoorDetection {
                    bbox: p.bbox,
                    kind: kind_of(p.class),
                    score: p.score,
                })
                .filter(|d| !on_ignored_box(d, s))
                .collect()
        })
        .collect()
}

/// Whether `d` lies on one of the sample's ignored boxes and on none of its doors.
fn on_ignored_box(d: &DoorDetection, s: &DetectorSample) -> bool {
    let hits = |b: &crate::door::ImageBox| iou(&d.bbox, b) >= MATCH_IOU;
    s.ignored.iter().any(hits) && !s.boxes.iter().any(|t| t.class == 0 && hits(&t.bbox))
}

/// The detector's scores on `samples` at `threshold`.
pub fn evaluate_samples(
    det: &LearnedDoorDetector,
    samples: &[DetectorSample],
    threshold: f32,
) -> DetectionScores {
    let dets = detect_samples(det, samples);
    let truth: Vec<TrueBoxes> = samples.iter().map(|s| s.truth()).collect();
    scores_of(&dets, &truth, threshold)
}

/// [`score_detections`] at [`MATCH_IOU`]; the lists are one per image by construction.
pub fn scores_of(
    dets: &[Vec<DoorDetection>],
    truth: &[TrueBoxes],
    threshold: f32,
) -> DetectionScores {
    score_detections(dets, truth, MATCH_IOU, threshold).unwrap_or(DetectionScores {
        ap50: 0.0,
        precision: 0.0,
        recall: 0.0,
        garage_false_positives: 0,
        images: truth.len(),
        true_doors: 0,
    })
}

/// The operating threshold: of 0.10, 0.15, ..., 0.90, the one with the best
/// F1 of precision and recall on these detections (the lowest of equals).
pub fn pick_threshold(dets: &[Vec<DoorDetection>], truth: &[TrueBoxes]) -> f32 {
    let mut best = (f32::MIN, 0.3);
    for k in 2..=18 {
        let t = k as f32 * 0.05;
        let s = scores_of(dets, truth, t);
        let f1 = if s.precision + s.recall > 0.0 {
            2.0 * s.precision * s.recall / (s.precision + s.recall)
        } else {
            0.0
        };
        if f1 > best.0 + 1e-6 {
            best = (f1, t);
        }
    }
    best.1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::door::detector::loss::TargetBox;
    use crate::door::{DoorKind, ImageBox};

    fn bx(u: f32, w: f32) -> ImageBox {
        ImageBox {
            u_min: u,
            v_min: 0.0,
            u_max: u + w,
            v_max: 20.0,
        }
    }

    #[test]
    fn a_detection_on_an_ignored_box_is_neither_hit_nor_miss_unless_it_is_on_a_door() {
        let s = DetectorSample {
            path: "x".into(),
            image: doorstep_core::RgbImage::new(1, 1),
            boxes: vec![TargetBox {
                class: 0,
                bbox: bx(50.0, 10.0),
            }],
            ignored: vec![bx(0.0, 10.0), bx(49.0, 10.0)],
        };
        let d = |b| DoorDetection {
            bbox: b,
            kind: DoorKind::Door,
            score: 0.9,
        };
        assert!(on_ignored_box(&d(bx(0.5, 10.0)), &s), "a cabinet door");
        assert!(!on_ignored_box(&d(bx(50.0, 10.0)), &s), "the door itself");
        assert!(!on_ignored_box(&d(bx(25.0, 10.0)), &s), "plain wall");
    }
}
