//! What a render returns (the image and its per-pixel ground truth) and a
//! ray cast finds, and the buffers a render fills.

use super::{NO_LOT, NO_OBJECT, SKY_CLASS};
use crate::geometry::{ObjectId, Surface};
use doorstep_core::{AerialClass, DepthImage, LabelMap};
use glam::Vec3;
use image::RgbImage;

/// One rendered view with per-pixel ground truth (all row-major, `v * width + u`).
#[derive(Debug, Clone, PartialEq)]
pub struct RenderOutput {
    /// The camera image (sRGB).
    pub rgb: RgbImage,
    /// Ground-truth aerial class ([`SKY_CLASS`] for sky).
    pub labels: LabelMap,
    /// Depth along the optical axis (m); `f32::INFINITY` for sky.
    pub depth: DepthImage,
    /// Object id per pixel ([`NO_OBJECT`] for sky).
    pub object: Vec<u32>,
    /// Lot id per pixel ([`NO_LOT`] for none).
    pub lot: Vec<u32>,
}

impl RenderOutput {
    /// Width (pixels).
    pub fn width(&self) -> usize {
        self.depth.width
    }

    /// Height (pixels).
    pub fn height(&self) -> usize {
        self.depth.height
    }

    /// The object seen at `(u, v)`; `None` outside the image or for sky.
    pub fn object_at(&self, u: usize, v: usize) -> Option<ObjectId> {
        if u >= self.width() || v >= self.height() {
            return None;
        }
        self.object
            .get(v * self.width() + u)
            .copied()
            .filter(|&o| o != NO_OBJECT)
    }

    /// The lot seen at `(u, v)`; `None` outside the image or where no lot.
    pub fn lot_at(&self, u: usize, v: usize) -> Option<u32> {
        if u >= self.width() || v >= self.height() {
            return None;
        }
        self.lot
            .get(v * self.width() + u)
            .copied()
            .filter(|&o| o != NO_LOT)
    }

    /// A grey-scale picture of the depth: white at `near_m`, black at `far_m`
    /// and beyond; sky is drawn dark blue.
    pub fn depth_to_rgb(&self, near_m: f32, far_m: f32) -> RgbImage {
        let span = (far_m - near_m).max(1e-3);
        RgbImage::from_fn(self.width() as u32, self.height() as u32, |u, v| {
            let d = self
                .depth
                .get(u as usize, v as usize)
                .unwrap_or(f32::INFINITY);
            if !d.is_finite() {
                return image::Rgb([10, 20, 60]);
            }
            let g = (1.0 - (d - near_m) / span).clamp(0.0, 1.0);
            let g = (g * 255.0 + 0.5) as u8;
            image::Rgb([g, g, g])
        })
    }
}

/// The first surface along a ray.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// Distance from the origin along the unit direction (m).
    pub distance: f32,
    /// World point hit.
    pub point: Vec3,
    /// Unit surface normal, facing the ray's origin.
    pub normal: Vec3,
    /// What was hit.
    pub surface: Surface,
}

/// Output buffers of one render.
pub(super) struct Buffers {
    pub(super) rgb: Vec<u8>,
    pub(super) depth: Vec<f32>,
    pub(super) object: Vec<u32>,
    pub(super) lot: Vec<u32>,
    pub(super) class: Vec<u8>,
}

impl Buffers {
    pub(super) fn new(w: usize, h: usize) -> Buffers {
        Buffers {
            rgb: vec![0; w * h * 3],
            depth: vec![f32::INFINITY; w * h],
            object: vec![NO_OBJECT; w * h],
            lot: vec![NO_LOT; w * h],
            class: vec![SKY_CLASS.index(); w * h],
        }
    }

    pub(super) fn finish(self, w: usize, h: usize) -> RenderOutput {
        let classes = self.class;
        let labels = LabelMap::from_fn(w, h, |u, v| {
            AerialClass::from_index(classes[v * w + u]).unwrap_or(SKY_CLASS)
        });
        let rgb = RgbImage::from_raw(w as u32, h as u32, self.rgb)
            .unwrap_or_else(|| RgbImage::new(w as u32, h as u32));
        RenderOutput {
            rgb,
            labels,
            depth: DepthImage {
                width: w,
                height: h,
                data: self.depth,
            },
            object: self.object,
            lot: self.lot,
        }
    }
}
