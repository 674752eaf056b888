//! Training views of a letterboxed sample: a random zoom (in or out) and
//! shift, a horizontal flip, and brightness, contrast and colour jitter,
//! with the boxes moved alongside. A box the view cuts to less than
//! [`MIN_VISIBLE`] of itself is no longer a door to learn but is not
//! background either: it becomes an ignored box.

use super::data::DetectorSample;
use super::loss::{HeadTargets, TargetBox};
use crate::door::ImageBox;
use crate::image_ops::INPUT_OFFSET;
use crate::segment::engine::FeatureMap;
use rand::Rng;

/// How far a view zooms: the input is scaled by `e^U(-ln Z, ln Z)`.
const MAX_ZOOM: f32 = 1.45;
/// The largest shift of the view's centre, as a fraction of the input side.
const MAX_SHIFT: f32 = 0.15;
/// Brightness gain range (`1 +- this`).
const BRIGHTNESS: f32 = 0.35;
/// Contrast gain range about mid-grey (`1 +- this`).
const CONTRAST: f32 = 0.25;
/// Per-channel gain range (`1 +- this`): white balance.
const COLOUR: f32 = 0.1;
/// The fraction of a box that must stay in view for it to stay a target.
pub const MIN_VISIBLE: f32 = 0.5;
/// The smallest box side kept (input px).
const MIN_SIDE_PX: f32 = 2.0;

/// A random training view of `s` (the input size), as a planar network
/// input and its targets.
pub fn augment<R: Rng>(s: &DetectorSample, rng: &mut R) -> (FeatureMap, HeadTargets) {
    let (w, h) = (s.image.width() as usize, s.image.height() as usize);
    let zoom = rng.random_range(-MAX_ZOOM.ln()..MAX_ZOOM.ln()).exp();
    let tx = (1.0 - zoom) * w as f32 / 2.0 + rng.random_range(-MAX_SHIFT..MAX_SHIFT) * w as f32;
    let ty = (1.0 - zoom) * h as f32 / 2.0 + rng.random_range(-MAX_SHIFT..MAX_SHIFT) * h as f32;
    let flip = rng.random_bool(0.5);
    let brightness = 1.0 + rng.random_range(-BRIGHTNESS..BRIGHTNESS);
    let contrast = 1.0 + rng.random_range(-CONTRAST..CONTRAST);
    let gains: [f32; 3] = std::array::from_fn(|_| 1.0 + rng.random_range(-COLOUR..COLOUR));
    // Output pixel centre (u, v) reads the source at ((u - t) / zoom), mirrored when flipped.
    let n = w * h;
    let mut data = vec![0.0f32; 3 * n];
    let src = &s.image;
    for v in 0..h {
        let sy = (v as f32 + 0.5 - ty) / zoom - 0.5;
        for u in 0..w {
            let ud = if flip { w - 1 - u } else { u };
            let sx = (ud as f32 + 0.5 - tx) / zoom - 0.5;
            let px = bilinear(src, sx, sy);
            for (c, (&p, &gain)) in px.iter().zip(&gains).enumerate() {
                let x = (p / 255.0 - 0.5) * contrast + 0.5;
                data[c * n + v * w + u] = x * brightness * gain - INPUT_OFFSET;
            }
        }
    }
    let map = |b: &ImageBox| {
        let (a, z) = (b.u_min * zoom + tx, b.u_max * zoom + tx);
        let (u_min, u_max) = if flip {
            (w as f32 - z, w as f32 - a)
        } else {
            (a, z)
        };
        ImageBox {
            u_min,
            v_min: b.v_min * zoom + ty,
            u_max,
            v_max: b.v_max * zoom + ty,
        }
    };
    let clip = |b: &ImageBox| ImageBox {
        u_min: b.u_min.clamp(0.0, w as f32),
        v_min: b.v_min.clamp(0.0, h as f32),
        u_max: b.u_max.clamp(0.0, w as f32),
        v_max: b.v_max.clamp(0.0, h as f32),
    };
    let mut boxes = Vec::new();
    let mut ignored: Vec<ImageBox> = s.ignored.iter().map(|b| clip(&map(b))).collect();
    for t in &s.boxes {
        let moved = map(&t.bbox);
        let seen = clip(&moved);
        let full = moved.width() * moved.height();
        let visible = seen.width().max(0.0) * seen.height().max(0.0);
        if full > 0.0
            && visible >= MIN_VISIBLE * full
            && seen.width() >= MIN_SIDE_PX
            && seen.height() >= MIN_SIDE_PX
        {
            boxes.push(TargetBox {
                class: t.class,
                bbox: seen,
            });
        } else if visible > 0.0 {
            ignored.push(seen);
        }
    }
    let targets = HeadTargets::new(&boxes, &ignored, w, h);
    (
        FeatureMap {
            channels: 3,
            height: h,
            width: w,
            data,
        },
        targets,
    )
}

/// The image at continuous source position `(x, y)` (pixel centres at
/// integers), mid-grey outside it.
fn bilinear(img: &doorstep_core::RgbImage, x: f32, y: f32) -> [f32; 3] {
    let (w, h) = (img.width() as i64, img.height() as i64);
    let (x0, y0) = (x.floor(), y.floor());
    let (fx, fy) = (x - x0, y - y0);
    let (x0, y0) = (x0 as i64, y0 as i64);
    let mut out = [0.0f32; 3];
    for (dy, wy) in [(0, 1.0 - fy), (1, fy)] {
        for (dx, wx) in [(0, 1.0 - fx), (1, fx)] {
            let (xi, yi) = (x0 + dx, y0 + dy);
            let p = if xi >= 0 && yi >= 0 && xi < w && yi < h {
                img.get_pixel(xi as u32, yi as u32).0.map(f32::from)
            } else {
                [128.0; 3]
            };
            for (o, &v) in out.iter_mut().zip(&p) {
                *o += wx * wy * v;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn a_view_keeps_its_box_on_the_bright_pixels() {
        // A bright box on black: after any view, the kept box still covers
        // mostly bright pixels.
        let mut img = doorstep_core::RgbImage::new(64, 48);
        for y in 10..40 {
            for x in 20..34 {
                img.put_pixel(x, y, image::Rgb([255, 255, 255]));
            }
        }
        let s = DetectorSample {
            path: "x".into(),
            image: img,
            boxes: vec![TargetBox {
                class: 0,
                bbox: ImageBox {
                    u_min: 20.0,
                    v_min: 10.0,
                    u_max: 34.0,
                    v_max: 40.0,
                },
            }],
            ignored: vec![],
        };
        let mut rng = ChaCha8Rng::seed_from_u64(4);
        for _ in 0..20 {
            let (x, t) = augment(&s, &mut rng);
            let Some(c) = t.centres.first() else {
                continue;
            };
            let (cx, cy) = (c.cell % t.width, c.cell / t.width);
            let u = ((cx as f32 + c.offset[0]) * 8.0) as usize;
            let v = ((cy as f32 + c.offset[1]) * 8.0) as usize;
            let mean = x.data[..64 * 48].iter().sum::<f32>() / (64.0 * 48.0);
            assert!(x.data[v * 64 + u] > mean, "the centre lands on the box");
        }
    }
}
