//! From the head's outputs to boxes: the heatmap's local maxima (a 3x3 max
//! pool, CenterNet's stand-in for non-maximum suppression) above the
//! threshold, each with the size and offset read at its cell.

use super::net::{CLASSES, HEAD_CHANNELS, OUTPUT_STRIDE};
use crate::door::ImageBox;
use crate::door::metrics::iou;
use crate::segment::engine::FeatureMap;

/// The smallest box side decoded (cells): a negative or zero size read
/// from the head still gives a box with an area.
const MIN_SIDE_CELLS: f32 = 0.25;
/// A box that overlaps a better box of the other class this much is the
/// same object read twice (a door and a garage door at one place) and is
/// dropped.
pub const CROSS_CLASS_IOU: f32 = 0.5;

/// One decoded peak, in input pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    /// Heatmap class: 0 door, 1 garage door.
    pub class: usize,
    /// Sigmoid of the heatmap's logit.
    pub score: f32,
    /// The box, in the network's input pixels.
    pub bbox: ImageBox,
}

fn sigmoid(z: f32) -> f32 {
    1.0 / (1.0 + (-z).exp())
}

/// The peaks of `out` (the head's [`HEAD_CHANNELS`] planes) scoring at
/// least `threshold`, best first (ties: class, then cell), at most `max`.
/// A cell is a peak when no 3x3 neighbour of its class beats it; of equal
/// neighbours the first in row order wins, so a plateau gives one box.
pub fn decode_peaks(out: &FeatureMap, threshold: f32, max: usize) -> Vec<Peak> {
    let (h, w) = (out.height, out.width);
    let n = h * w;
    if out.channels != HEAD_CHANNELS || out.data.len() != HEAD_CHANNELS * n {
        return Vec::new();
    }
    let s = OUTPUT_STRIDE as f32;
    let mut peaks = Vec::new();
    for class in 0..CLASSES {
        let plane = &out.data[class * n..(class + 1) * n];
        for y in 0..h {
            for x in 0..w {
                let i = y * w + x;
                let v = plane[i];
                let mut is_peak = true;
                'around: for ny in y.saturating_sub(1)..=(y + 1).min(h - 1) {
                    for nx in x.saturating_sub(1)..=(x + 1).min(w - 1) {
                        let j = ny * w + nx;
                        if (j < i && plane[j] >= v) || (j > i && plane[j] > v) {
                            is_peak = false;
                            break 'around;
                        }
                    }
                }
                let score = sigmoid(v);
                if !is_peak || score.is_nan() || score < threshold {
                    continue;
                }
                let at = |c: usize| out.data[c * n + i];
                let bw = at(CLASSES).max(MIN_SIDE_CELLS) * s;
                let bh = at(CLASSES + 1).max(MIN_SIDE_CELLS) * s;
                let cx = (x as f32 + at(CLASSES + 2)) * s;
                let cy = (y as f32 + at(CLASSES + 3)) * s;
                peaks.push((
                    i,
                    Peak {
                        class,
                        score,
                        bbox: ImageBox {
                            u_min: cx - 0.5 * bw,
                            v_min: cy - 0.5 * bh,
                            u_max: cx + 0.5 * bw,
                            v_max: cy + 0.5 * bh,
                        },
                    },
                ));
            }
        }
    }
    peaks.sort_by(|a, b| {
        b.1.score
            .total_cmp(&a.1.score)
            .then(a.1.class.cmp(&b.1.class))
            .then(a.0.cmp(&b.0))
    });
    let mut kept: Vec<Peak> = Vec::new();
    for (_, p) in peaks {
        if kept.len() >= max {
            break;
        }
        let same_object = kept
            .iter()
            .any(|k| k.class != p.class && iou(&k.bbox, &p.bbox) >= CROSS_CLASS_IOU);
        if !same_object {
            kept.push(p);
        }
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A head output of `w x h` cells, every heatmap logit at -6 (0.25 %).
    fn blank(w: usize, h: usize) -> FeatureMap {
        let mut data = vec![0.0; HEAD_CHANNELS * w * h];
        data[..CLASSES * w * h].fill(-6.0);
        FeatureMap {
            channels: HEAD_CHANNELS,
            height: h,
            width: w,
            data,
        }
    }

    fn set(o: &mut FeatureMap, c: usize, x: usize, y: usize, v: f32) {
        let i = c * o.width * o.height + y * o.width + x;
        o.data[i] = v;
    }

    #[test]
    fn a_synthetic_heatmap_decodes_to_its_peaks_best_first() {
        let mut o = blank(10, 8);
        // A door at cell (2, 3): logit 2 (0.88), its neighbour lower (0.5).
        set(&mut o, 0, 2, 3, 2.0);
        set(&mut o, 0, 3, 3, 0.0);
        set(&mut o, CLASSES, 2, 3, 2.0); // 2 cells wide
        set(&mut o, CLASSES + 1, 2, 3, 4.0); // 4 cells tall
        set(&mut o, CLASSES + 2, 2, 3, 0.5);
        set(&mut o, CLASSES + 3, 2, 3, 0.25);
        // A garage door elsewhere, surer (logit 3).
        set(&mut o, 1, 7, 5, 3.0);
        set(&mut o, CLASSES, 7, 5, 4.0);
        set(&mut o, CLASSES + 1, 7, 5, 2.0);
        // A weak door below the threshold.
        set(&mut o, 0, 8, 1, -1.0);
        let peaks = decode_peaks(&o, 0.3, 10);
        assert_eq!(peaks.len(), 2, "{peaks:?}");
        assert_eq!(peaks[0].class, 1);
        assert!((peaks[0].score - sigmoid(3.0)).abs() < 1e-6);
        let d = peaks[1];
        assert_eq!(d.class, 0);
        // Centre ((2 + 0.5) * 8, (3 + 0.25) * 8) = (20, 26), 16 x 32 px.
        let want = ImageBox {
            u_min: 12.0,
            v_min: 10.0,
            u_max: 28.0,
            v_max: 42.0,
        };
        assert_eq!(d.bbox, want);
        assert_eq!(decode_peaks(&o, 0.3, 1).len(), 1, "at most max");
    }

    #[test]
    fn a_plateau_is_one_peak_and_a_door_on_a_garage_door_is_dropped() {
        let mut o = blank(6, 6);
        set(&mut o, 0, 2, 2, 1.0);
        set(&mut o, 0, 3, 2, 1.0);
        assert_eq!(decode_peaks(&o, 0.5, 10).len(), 1);
        // The same place read as a garage door, more surely: the door goes.
        set(&mut o, 1, 2, 2, 2.0);
        let peaks = decode_peaks(&o, 0.5, 10);
        assert_eq!(peaks.len(), 1);
        assert_eq!(peaks[0].class, 1);
    }

    #[test]
    fn a_malformed_output_decodes_to_nothing() {
        let mut o = blank(4, 4);
        o.channels = 3;
        assert!(decode_peaks(&o, 0.0, 10).is_empty());
    }
}
