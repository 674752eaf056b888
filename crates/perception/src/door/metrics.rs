//! How a door detector is scored (issue 30's `eval doors`): average
//! precision at IoU 0.5 for the class `door`, precision and recall at an
//! operating threshold, and the `door` detections that lie on a garage door
//! (the confusion the mission cannot afford), over images with their true
//! boxes. The true boxes come from the simulator's door dataset
//! (`doorstep dataset doors`) or any folder of YOLO-format labels
//! ([`read_yolo_labels`]), so the same numbers are computed on simulated and
//! real photographs.
//!
//! AP follows PASCAL VOC 2010 onwards: detections of all images sorted by
//! score, each matched greedily to the unmatched true door of its image with
//! the highest IoU of at least the threshold (a second detection of a matched
//! door is a false positive), and the precision-recall curve's area with
//! precision made monotone from the right (every point, not VOC 2007's
//! eleven).

use super::{DoorDetection, DoorKind, ImageBox};
use serde::{Deserialize, Serialize};

/// The true boxes of one image.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct TrueBoxes {
    /// Boxes of kind `door`.
    pub doors: Vec<ImageBox>,
    /// Boxes of kind `garage door`.
    pub garage_doors: Vec<ImageBox>,
}

/// The scores of a detector over a set of images.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DetectionScores {
    /// Average precision of `door` at the IoU threshold.
    pub ap50: f32,
    /// Precision of `door` at the operating threshold.
    pub precision: f32,
    /// Recall of `door` at the operating threshold.
    pub recall: f32,
    /// `door` detections at the operating threshold that match no true door
    /// but overlap a garage door by the IoU threshold.
    pub garage_false_positives: usize,
    /// Images scored.
    pub images: usize,
    /// True doors over all images.
    pub true_doors: usize,
}

/// Intersection over union of two boxes (0 for a box with no area).
pub fn iou(a: &ImageBox, b: &ImageBox) -> f32 {
    let w = (a.u_max.min(b.u_max) - a.u_min.max(b.u_min)).max(0.0);
    let h = (a.v_max.min(b.v_max) - a.v_min.max(b.v_min)).max(0.0);
    let inter = w * h;
    let union =
        a.width().max(0.0) * a.height().max(0.0) + b.width().max(0.0) * b.height().max(0.0) - inter;
    if union > 0.0 { inter / union } else { 0.0 }
}

/// Scores `detections[i]` against `truth[i]` for every image `i` (the two
/// must be as long as each other), matching at `iou_threshold` and counting
/// precision, recall and garage false positives from `score_threshold` up.
pub fn score_detections(
    detections: &[Vec<DoorDetection>],
    truth: &[TrueBoxes],
    iou_threshold: f32,
    score_threshold: f32,
) -> Result<DetectionScores, String> {
    if detections.len() != truth.len() {
        return Err(format!(
            "{} images of detections against {} of true boxes: give one list per image",
            detections.len(),
            truth.len()
        ));
    }
    // (score, image, box) of every `door` detection, best first; ties by
    // image and order, so the curve is the same on every run.
    let mut all: Vec<(f32, usize, ImageBox)> = detections
        .iter()
        .enumerate()
        .flat_map(|(i, ds)| {
            ds.iter()
                .filter(|d| d.kind == DoorKind::Door && d.bbox.is_valid() && d.score.is_finite())
                .map(move |d| (d.score, i, d.bbox))
        })
        .collect();
    all.sort_by(|a, b| b.0.total_cmp(&a.0).then(a.1.cmp(&b.1)));
    let true_doors: usize = truth.iter().map(|t| t.doors.len()).sum();
    let mut matched: Vec<Vec<bool>> = truth.iter().map(|t| vec![false; t.doors.len()]).collect();
    let (mut tp, mut fp) = (0usize, 0usize);
    let (mut tp_at, mut fp_at, mut garage_fp) = (0usize, 0usize, 0usize);
    let mut curve: Vec<(f32, f32)> = Vec::with_capacity(all.len());
    for (score, i, b) in &all {
        let best = truth[*i]
            .doors
            .iter()
            .enumerate()
            .filter(|(k, _)| !matched[*i][*k])
            .map(|(k, t)| (k, iou(b, t)))
            .filter(|(_, o)| *o >= iou_threshold)
            .max_by(|x, y| x.1.total_cmp(&y.1));
        let hit = match best {
            Some((k, _)) => {
                matched[*i][k] = true;
                tp += 1;
                true
            }
            None => {
                fp += 1;
                false
            }
        };
        if *score >= score_threshold {
            if hit {
                tp_at += 1;
            } else {
                fp_at += 1;
                if truth[*i]
                    .garage_doors
                    .iter()
                    .any(|g| iou(b, g) >= iou_threshold)
                {
                    garage_fp += 1;
                }
            }
        }
        let recall = if true_doors > 0 {
            tp as f32 / true_doors as f32
        } else {
            0.0
        };
        curve.push((recall, tp as f32 / (tp + fp) as f32));
    }
    Ok(DetectionScores {
        ap50: area_under(&curve),
        precision: if tp_at + fp_at > 0 {
            tp_at as f32 / (tp_at + fp_at) as f32
        } else {
            0.0
        },
        recall: if true_doors > 0 {
            tp_at as f32 / true_doors as f32
        } else {
            0.0
        },
        garage_false_positives: garage_fp,
        images: truth.len(),
        true_doors,
    })
}

/// The area under a precision-recall curve given in detection order, with
/// precision made monotone from the right.
fn area_under(curve: &[(f32, f32)]) -> f32 {
    let mut precision: Vec<f32> = curve.iter().map(|c| c.1).collect();
    for k in (0..precision.len().saturating_sub(1)).rev() {
        precision[k] = precision[k].max(precision[k + 1]);
    }
    let mut area = 0.0;
    let mut last_recall = 0.0;
    for (k, (recall, _)) in curve.iter().enumerate() {
        area += (recall - last_recall) * precision[k];
        last_recall = *recall;
    }
    area
}

/// Reads a YOLO label file's text (`class cx cy w h` per line, normalised)
/// for an image `width` x `height` pixels: class 0 is a door, 1 a garage
/// door; other classes (DoorDetect's handles, cabinet and refrigerator
/// doors) are left out. The message names the line that is wrong.
pub fn read_yolo_labels(text: &str, width: u32, height: u32) -> Result<TrueBoxes, String> {
    let mut out = TrueBoxes::default();
    for (class, b) in read_yolo_boxes(text, width, height)? {
        match class {
            0 => out.doors.push(b),
            1 => out.garage_doors.push(b),
            _ => {}
        }
    }
    Ok(out)
}

/// Every box of a YOLO label file's text with its class index, in pixels
/// of an image `width` x `height`, in file order (see [`read_yolo_labels`]).
pub fn read_yolo_boxes(
    text: &str,
    width: u32,
    height: u32,
) -> Result<Vec<(i64, ImageBox)>, String> {
    let (w, h) = (width as f32, height as f32);
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        let f: Vec<&str> = line.split_whitespace().collect();
        let parsed: Result<Vec<f32>, _> = f.iter().map(|x| x.parse::<f32>()).collect();
        let (Ok(v), 5) = (parsed, f.len()) else {
            return Err(format!(
                "line {}: {line:?} is not `class cx cy w h` (five numbers)",
                n + 1
            ));
        };
        if v[1..]
            .iter()
            .any(|x| !(x.is_finite() && (0.0..=1.0).contains(x)))
        {
            return Err(format!(
                "line {}: {line:?} has a centre or size outside 0..1: YOLO labels are normalised to the image",
                n + 1
            ));
        }
        let b = ImageBox {
            u_min: (v[1] - 0.5 * v[3]) * w,
            v_min: (v[2] - 0.5 * v[4]) * h,
            u_max: (v[1] + 0.5 * v[3]) * w,
            v_max: (v[2] + 0.5 * v[4]) * h,
        };
        out.push((v[0] as i64, b));
    }
    Ok(out)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn bx(u: f32, v: f32, w: f32, h: f32) -> ImageBox {
        ImageBox {
            u_min: u,
            v_min: v,
            u_max: u + w,
            v_max: v + h,
        }
    }

    fn det(b: ImageBox, score: f32) -> DoorDetection {
        DoorDetection {
            bbox: b,
            kind: DoorKind::Door,
            score,
        }
    }

    #[test]
    fn iou_of_a_box_with_itself_half_of_it_and_a_stranger() {
        let a = bx(0.0, 0.0, 10.0, 10.0);
        assert_eq!(iou(&a, &a), 1.0);
        assert!((iou(&a, &bx(0.0, 0.0, 5.0, 10.0)) - 0.5).abs() < 1e-6);
        assert_eq!(iou(&a, &bx(20.0, 0.0, 5.0, 5.0)), 0.0);
    }

    #[test]
    fn a_perfect_detector_scores_one_and_a_blind_one_zero() {
        let truth = vec![
            TrueBoxes {
                doors: vec![bx(10.0, 10.0, 20.0, 40.0)],
                garage_doors: vec![],
            },
            TrueBoxes::default(),
        ];
        let perfect = vec![vec![det(bx(10.0, 10.0, 20.0, 40.0), 0.9)], vec![]];
        let s = score_detections(&perfect, &truth, 0.5, 0.5).unwrap();
        assert_eq!((s.ap50, s.precision, s.recall), (1.0, 1.0, 1.0));
        let blind = vec![vec![], vec![]];
        let s = score_detections(&blind, &truth, 0.5, 0.5).unwrap();
        assert_eq!((s.ap50, s.recall), (0.0, 0.0));
    }

    #[test]
    fn ap_by_hand_a_false_positive_ranked_between_two_hits() {
        // Two doors; detections by score: hit, miss, hit. The curve is
        // (0.5, 1), (0.5, 0.5), (1, 2/3); made monotone, the area is
        // 0.5 * 1 + 0.5 * 2/3.
        let truth = vec![TrueBoxes {
            doors: vec![bx(0.0, 0.0, 10.0, 20.0), bx(50.0, 0.0, 10.0, 20.0)],
            garage_doors: vec![bx(100.0, 0.0, 40.0, 30.0)],
        }];
        let dets = vec![vec![
            det(bx(0.0, 0.0, 10.0, 20.0), 0.9),
            det(bx(100.0, 0.0, 40.0, 30.0), 0.8),
            det(bx(50.0, 0.0, 10.0, 20.0), 0.7),
        ]];
        let s = score_detections(&dets, &truth, 0.5, 0.75).unwrap();
        assert!((s.ap50 - (0.5 + 1.0 / 3.0)).abs() < 1e-6, "{s:?}");
        // At 0.75: the first hit and the garage door.
        assert_eq!((s.precision, s.recall), (0.5, 0.5));
        assert_eq!(s.garage_false_positives, 1);
    }

    #[test]
    fn a_door_found_twice_counts_once() {
        let truth = vec![TrueBoxes {
            doors: vec![bx(0.0, 0.0, 10.0, 20.0)],
            garage_doors: vec![],
        }];
        let dets = vec![vec![
            det(bx(0.0, 0.0, 10.0, 20.0), 0.9),
            det(bx(0.5, 0.0, 10.0, 20.0), 0.8),
        ]];
        let s = score_detections(&dets, &truth, 0.5, 0.5).unwrap();
        assert_eq!(s.precision, 0.5);
        assert_eq!(s.ap50, 1.0);
    }

    #[test]
    fn yolo_labels_read_doors_and_garage_doors_and_name_a_bad_line() {
        let t = read_yolo_labels(
            "0 0.5 0.5 0.25 0.5\n1 0.25 0.75 0.5 0.5\n3 0.1 0.1 0.1 0.1\n",
            320,
            240,
        )
        .unwrap();
        assert_eq!(t.doors, vec![bx(120.0, 60.0, 80.0, 120.0)]);
        assert_eq!(t.garage_doors.len(), 1);
        let e = read_yolo_labels("0 0.5 0.5\n", 320, 240).unwrap_err();
        assert!(e.contains("line 1"), "{e}");
        let e = read_yolo_labels("0 0.5 0.5 0.2 0.2\n0 120 60 80 120\n", 320, 240).unwrap_err();
        assert!(e.contains("line 2") && e.contains("normalised"), "{e}");
    }

    #[test]
    fn unequal_lists_are_refused() {
        let e = score_detections(&[vec![]], &[], 0.5, 0.5).unwrap_err();
        assert!(e.contains("one list per image"), "{e}");
    }
}
