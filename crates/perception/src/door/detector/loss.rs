//! What the detector learns: each box becomes a Gaussian splat on its
//! class's heatmap, peaked at the cell holding its centre, and that cell
//! also regresses the box's size and the centre's offset within the cell
//! (CenterNet, Zhou et al. 2019, "Objects as Points", Eqs. 1-3).
//!
//! The heatmap's loss is CenterNet's penalty-reduced focal loss (alpha 2,
//! beta 4), summed over cells and divided by the batch's objects; the size
//! (weight 0.1) and the offset (weight 1) are L1 at the centre cells only.
//! The splat's widths follow the box (TTFNet's elliptical Gaussian,
//! `sigma = 0.54 * side / 6` per axis): a tall door's heatmap is tall, so
//! the cells just above and below its centre are penalised less than
//! those beside it.

use super::net::{CLASSES, HEAD_CHANNELS, OUTPUT_STRIDE};
use crate::door::ImageBox;
use crate::segment::engine::FeatureMap;

/// CenterNet's focal exponent on the prediction.
const FOCAL_ALPHA: i32 = 2;
/// CenterNet's exponent on `1 - Y` that spares the cells near a centre.
const FOCAL_BETA: i32 = 4;
/// Weight of the size L1 term (CenterNet's `lambda_size`).
pub const SIZE_WEIGHT: f32 = 0.1;
/// Weight of the offset L1 term.
pub const OFFSET_WEIGHT: f32 = 1.0;
/// The splat's sigma per box side (TTFNet's `alpha / 6`).
const SPLAT_SIGMA_PER_SIDE: f32 = 0.54 / 6.0;
/// The smallest splat sigma (cells): a small box still marks its neighbours
/// as near misses rather than plain background.
const MIN_SPLAT_SIGMA_CELLS: f32 = 0.4;

/// One box to learn, in input pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TargetBox {
    /// Heatmap class: 0 door, 1 garage door.
    pub class: usize,
    /// The box.
    pub bbox: ImageBox,
}

/// The regression target at one centre cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CentreTarget {
    /// The cell, `y * width + x`.
    pub cell: usize,
    /// Box width and height (cells).
    pub size: [f32; 2],
    /// The centre's offset within its cell (0..1 each way).
    pub offset: [f32; 2],
}

/// An image's targets at stride [`OUTPUT_STRIDE`].
#[derive(Debug, Clone, PartialEq)]
pub struct HeadTargets {
    /// Cells across.
    pub width: usize,
    /// Cells down.
    pub height: usize,
    /// `[CLASSES, height, width]`: 1 at a centre, the splat around it.
    pub heatmap: Vec<f32>,
    /// `[CLASSES, height, width]`: the weight of each cell's negative term
    /// (0 where a box of an ignored class lies: neither door nor background).
    pub negative_weight: Vec<f32>,
    /// One per box.
    pub centres: Vec<CentreTarget>,
}

impl HeadTargets {
    /// The targets of `boxes` on an input `width_px x height_px`; cells whose
    /// centre lies in one of `ignored` (boxes of classes the detector does
    /// not learn, such as DoorDetect's cabinet doors) do not count as door
    /// background. Boxes with no area or a centre off the input are skipped.
    pub fn new(
        boxes: &[TargetBox],
        ignored: &[ImageBox],
        width_px: usize,
        height_px: usize,
    ) -> Self {
        let (w, h) = (
            width_px.div_ceil(OUTPUT_STRIDE),
            height_px.div_ceil(OUTPUT_STRIDE),
        );
        let s = OUTPUT_STRIDE as f32;
        let mut heatmap = vec![0.0f32; CLASSES * w * h];
        let mut negative_weight = vec![1.0f32; CLASSES * w * h];
        let mut centres = Vec::new();
        for b in boxes {
            if b.class >= CLASSES || !b.bbox.is_valid() {
                continue;
            }
            let c = b.bbox.center() / s;
            let (cx, cy) = (c.x.floor(), c.y.floor());
            if cx < 0.0 || cy < 0.0 || cx >= w as f32 || cy >= h as f32 {
                continue;
            }
            let (ix, iy) = (cx as usize, cy as usize);
            let (bw, bh) = (b.bbox.width() / s, b.bbox.height() / s);
            let sx = (SPLAT_SIGMA_PER_SIDE * bw).max(MIN_SPLAT_SIGMA_CELLS);
            let sy = (SPLAT_SIGMA_PER_SIDE * bh).max(MIN_SPLAT_SIGMA_CELLS);
            let plane = &mut heatmap[b.class * w * h..(b.class + 1) * w * h];
            // Out to 3 sigma: beyond it the splat is below 0.012.
            let (rx, ry) = ((3.0 * sx).ceil() as isize, (3.0 * sy).ceil() as isize);
            for y in (iy as isize - ry).max(0)..=(iy as isize + ry).min(h as isize - 1) {
                for x in (ix as isize - rx).max(0)..=(ix as isize + rx).min(w as isize - 1) {
                    let (dx, dy) = ((x - ix as isize) as f32, (y - iy as isize) as f32);
                    let g = (-(dx * dx) / (2.0 * sx * sx) - (dy * dy) / (2.0 * sy * sy)).exp();
                    let v = &mut plane[y as usize * w + x as usize];
                    *v = v.max(g);
                }
            }
            centres.push(CentreTarget {
                cell: iy * w + ix,
                size: [bw, bh],
                offset: [c.x - cx, c.y - cy],
            });
        }
        for g in ignored {
            for y in 0..h {
                for x in 0..w {
                    let (u, v) = ((x as f32 + 0.5) * s, (y as f32 + 0.5) * s);
                    if u >= g.u_min && u <= g.u_max && v >= g.v_min && v <= g.v_max {
                        negative_weight[y * w + x] = 0.0;
                    }
                }
            }
        }
        Self {
            width: w,
            height: h,
            heatmap,
            negative_weight,
            centres,
        }
    }
}

/// `log(1 + e^x)` without overflow.
fn softplus(x: f32) -> f32 {
    if x > 0.0 {
        x + (-x).exp().ln_1p()
    } else {
        x.exp().ln_1p()
    }
}

/// The focal loss of one heatmap cell with logit `z`, target `y` and
/// negative weight `w_neg`, and its derivative in `z`. A cell with `y = 1`
/// is a centre: `-(1 - p)^2 log p`; any other is
/// `-(1 - y)^4 p^2 log(1 - p)`, times `w_neg`.
pub fn focal_loss(z: f32, y: f32, w_neg: f32) -> (f32, f32) {
    let p = 1.0 / (1.0 + (-z).exp());
    let log_p = -softplus(-z);
    let log_q = -softplus(z);
    let a = FOCAL_ALPHA;
    if y >= 1.0 {
        let q = 1.0 - p;
        let loss = -q.powi(a) * log_p;
        let grad = a as f32 * p * q.powi(a) * log_p - q.powi(a + 1);
        (loss, grad)
    } else {
        let k = (1.0 - y).powi(FOCAL_BETA) * w_neg;
        let loss = -k * p.powi(a) * log_q;
        let grad = -k * (a as f32 * p.powi(a) * (1.0 - p) * log_q - p.powi(a + 1));
        (loss, grad)
    }
}

/// The batch's loss (each term divided by the batch's objects, at least
/// one) and its gradient in each head output.
pub fn head_loss_and_grad(
    outputs: &[FeatureMap],
    targets: &[HeadTargets],
) -> (super::net::DetectorStepStats, Vec<FeatureMap>) {
    let objects: usize = targets.iter().map(|t| t.centres.len()).sum();
    let norm = 1.0 / objects.max(1) as f32;
    let (mut heat, mut size, mut offset) = (0.0f64, 0.0f64, 0.0f64);
    let mut grads = Vec::with_capacity(outputs.len());
    for (o, t) in outputs.iter().zip(targets) {
        let n = o.height * o.width;
        let mut g = vec![0.0f32; HEAD_CHANNELS * n];
        if o.channels != HEAD_CHANNELS || n != t.width * t.height {
            heat = f64::NAN;
        } else {
            let cells = o.data.iter().zip(&t.heatmap).zip(&t.negative_weight);
            for (gi, ((&z, &y), &w_neg)) in g[..CLASSES * n].iter_mut().zip(cells) {
                let (l, d) = focal_loss(z, y, w_neg);
                heat += l as f64;
                *gi = d * norm;
            }
            for c in &t.centres {
                for k in 0..2 {
                    let si = (CLASSES + k) * n + c.cell;
                    let e = o.data[si] - c.size[k];
                    size += (SIZE_WEIGHT * e.abs()) as f64;
                    g[si] += SIZE_WEIGHT * e.signum() * norm;
                    let oi = (CLASSES + 2 + k) * n + c.cell;
                    let e = o.data[oi] - c.offset[k];
                    offset += (OFFSET_WEIGHT * e.abs()) as f64;
                    g[oi] += OFFSET_WEIGHT * e.signum() * norm;
                }
            }
        }
        grads.push(FeatureMap {
            channels: HEAD_CHANNELS,
            height: o.height,
            width: o.width,
            data: g,
        });
    }
    let n = norm as f64;
    (
        super::net::DetectorStepStats {
            heatmap: (heat * n) as f32,
            size: (size * n) as f32,
            offset: (offset * n) as f32,
        },
        grads,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_focal_gradient_matches_finite_differences() {
        let eps = 1e-3f32;
        for &(y, w) in &[(1.0, 1.0), (0.0, 1.0), (0.6, 1.0), (0.3, 0.5)] {
            for &z in &[-4.0f32, -1.0, -0.2, 0.0, 0.7, 2.5] {
                let (_, g) = focal_loss(z, y, w);
                let num = (focal_loss(z + eps, y, w).0 - focal_loss(z - eps, y, w).0) / (2.0 * eps);
                assert!(
                    (g - num).abs() < 2e-3 * (1.0 + num.abs()),
                    "y {y} z {z}: analytic {g}, numeric {num}"
                );
            }
        }
        // An ignored background cell costs nothing.
        assert_eq!(focal_loss(3.0, 0.0, 0.0), (0.0, 0.0));
    }

    #[test]
    fn the_whole_head_loss_gradient_matches_finite_differences() {
        let b = TargetBox {
            class: 0,
            bbox: ImageBox {
                u_min: 4.0,
                v_min: 2.0,
                u_max: 20.0,
                v_max: 30.0,
            },
        };
        let t = HeadTargets::new(&[b], &[], 32, 32);
        let n = t.width * t.height;
        let data: Vec<f32> = (0..HEAD_CHANNELS * n)
            .map(|i| ((i * 37) % 19) as f32 / 7.0 - 1.3)
            .collect();
        let fm = |d: Vec<f32>| FeatureMap {
            channels: HEAD_CHANNELS,
            height: t.height,
            width: t.width,
            data: d,
        };
        let (_, g) = head_loss_and_grad(&[fm(data.clone())], std::slice::from_ref(&t));
        let eps = 1e-3;
        for i in (0..data.len()).step_by(5) {
            let mut up = data.clone();
            up[i] += eps;
            let mut down = data.clone();
            down[i] -= eps;
            let lu = head_loss_and_grad(&[fm(up)], std::slice::from_ref(&t))
                .0
                .total();
            let ld = head_loss_and_grad(&[fm(down)], std::slice::from_ref(&t))
                .0
                .total();
            let num = (lu - ld) / (2.0 * eps);
            assert!(
                (g[0].data[i] - num).abs() < 5e-3,
                "output {i}: {} vs {num}",
                g[0].data[i]
            );
        }
    }

    #[test]
    fn a_box_peaks_at_its_centre_cell_and_an_ignored_box_clears_the_background() {
        let door = ImageBox {
            u_min: 16.0,
            v_min: 8.0,
            u_max: 40.0,
            v_max: 56.0,
        };
        let cabinet = ImageBox {
            u_min: 48.0,
            v_min: 0.0,
            u_max: 64.0,
            v_max: 16.0,
        };
        let t = HeadTargets::new(
            &[TargetBox {
                class: 0,
                bbox: door,
            }],
            &[cabinet],
            64,
            64,
        );
        assert_eq!((t.width, t.height), (8, 8));
        // Centre (28, 32) px is cell (3, 4), offset (0.5, 0).
        assert_eq!(t.centres[0].cell, 4 * 8 + 3);
        assert_eq!(t.centres[0].offset, [0.5, 0.0]);
        assert_eq!(t.centres[0].size, [3.0, 6.0]);
        assert_eq!(t.heatmap[4 * 8 + 3], 1.0);
        // Taller than wide: the splat falls off slower up than sideways.
        assert!(t.heatmap[3 * 8 + 3] > t.heatmap[4 * 8 + 2]);
        assert!(t.heatmap[64..].iter().all(|&v| v == 0.0), "no garage door");
        assert_eq!(t.negative_weight[6], 0.0);
        assert_eq!(
            t.negative_weight[64 + 6],
            1.0,
            "only the door class ignores it"
        );
    }
}
