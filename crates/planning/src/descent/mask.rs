//! Binary pixel masks and the pixel-coordinate conventions of the descent estimator.
//!
//! Pixel `(u, v)` is the integer cell index (`u` right, `v` down); its centre is at
//! `(u + 0.5, v + 0.5)` in continuous image coordinates, the convention of
//! [`doorstep_core::Intrinsics`], so the paper's `p_drone = (W/2, H/2)` is the
//! optical centre of a symmetric camera.

use doorstep_core::{AerialClass, LabelMap};
use glam::Vec2;
use serde::{Deserialize, Serialize};

/// One pixel, by integer index.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Pixel {
    /// Column (pixels, to the right).
    pub u: u32,
    /// Row (pixels, down).
    pub v: u32,
}

impl Pixel {
    /// A pixel at column `u`, row `v`.
    pub fn new(u: u32, v: u32) -> Self {
        Self { u, v }
    }

    /// Continuous image coordinates of the pixel's centre, `(u + 0.5, v + 0.5)`.
    pub fn center(self) -> Vec2 {
        Vec2::new(self.u as f32 + 0.5, self.v as f32 + 0.5)
    }
}

/// The paper's drone position in the image, `p_drone = (W/2, H/2)` (Sec. IV-A).
pub fn p_drone(width: usize, height: usize) -> Vec2 {
    Vec2::new(width as f32 / 2.0, height as f32 / 2.0)
}

/// The pixel that contains the continuous point `p`, if it lies inside a
/// `width` x `height` image.
pub fn pixel_containing(p: Vec2, width: usize, height: usize) -> Option<Pixel> {
    if !(p.x.is_finite() && p.y.is_finite()) || p.x < 0.0 || p.y < 0.0 {
        return None;
    }
    let (u, v) = (p.x.floor() as usize, p.y.floor() as usize);
    (u < width && v < height).then(|| Pixel::new(u as u32, v as u32))
}

/// A binary image, row-major (`v * width + u`).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct PixelMask {
    width: usize,
    height: usize,
    data: Vec<bool>,
}

impl PixelMask {
    /// An empty (all-false) mask.
    pub fn new(width: usize, height: usize) -> Self {
        Self {
            width,
            height,
            data: vec![false; width * height],
        }
    }

    /// A mask set where `f(u, v)` holds.
    pub fn from_fn(width: usize, height: usize, mut f: impl FnMut(usize, usize) -> bool) -> Self {
        let mut data = Vec::with_capacity(width * height);
        for v in 0..height {
            for u in 0..width {
                data.push(f(u, v));
            }
        }
        Self {
            width,
            height,
            data,
        }
    }

    /// The pixels of `labels` whose class satisfies `pred`.
    pub fn from_labels(labels: &LabelMap, pred: impl Fn(AerialClass) -> bool) -> Self {
        Self {
            width: labels.width(),
            height: labels.height(),
            data: labels.as_slice().iter().map(|&c| pred(c)).collect(),
        }
    }

    /// The pixels of one class.
    pub fn of_class(labels: &LabelMap, class: AerialClass) -> Self {
        Self::from_labels(labels, |c| c == class)
    }

    /// The descent obstacles: roof, vegetation, tree, car, fence and other
    /// ([`AerialClass::is_obstacle`]).
    pub fn obstacles(labels: &LabelMap) -> Self {
        Self::from_labels(labels, AerialClass::is_obstacle)
    }

    /// A mask with exactly the given pixels set (pixels outside are ignored).
    pub fn from_pixels(width: usize, height: usize, pixels: &[Pixel]) -> Self {
        let mut m = Self::new(width, height);
        for p in pixels {
            m.set(p.u as usize, p.v as usize, true);
        }
        m
    }

    /// Width (pixels).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height (pixels).
    pub fn height(&self) -> usize {
        self.height
    }

    /// Whether `(u, v)` is set; `false` outside the mask.
    pub fn get(&self, u: usize, v: usize) -> bool {
        u < self.width
            && v < self.height
            && self.data.get(v * self.width + u).copied() == Some(true)
    }

    /// Whether pixel `p` is set.
    pub fn contains(&self, p: Pixel) -> bool {
        self.get(p.u as usize, p.v as usize)
    }

    /// Sets `(u, v)`; ignored outside the mask.
    pub fn set(&mut self, u: usize, v: usize, value: bool) {
        if u < self.width
            && v < self.height
            && let Some(x) = self.data.get_mut(v * self.width + u)
        {
            *x = value;
        }
    }

    /// Row-major values.
    pub fn as_slice(&self) -> &[bool] {
        &self.data
    }

    /// Number of set pixels.
    pub fn count(&self) -> usize {
        self.data.iter().filter(|&&b| b).count()
    }

    /// Whether no pixel is set.
    pub fn is_empty(&self) -> bool {
        !self.data.iter().any(|&b| b)
    }

    /// The set pixels, row-major.
    pub fn pixels(&self) -> impl Iterator<Item = Pixel> + '_ {
        let w = self.width.max(1);
        self.data
            .iter()
            .enumerate()
            .filter(|(_, b)| **b)
            .map(move |(i, _)| Pixel::new((i % w) as u32, (i / w) as u32))
    }

    /// Mean of the set pixels' centres, `None` when empty.
    pub fn centroid(&self) -> Option<Vec2> {
        let mut sum = glam::DVec2::ZERO;
        let mut n = 0usize;
        for p in self.pixels() {
            sum += p.center().as_dvec2();
            n += 1;
        }
        (n > 0).then(|| (sum / n as f64).as_vec2())
    }

    /// Keeps only pixels where `keep(u, v)` holds.
    pub fn retain(&mut self, keep: impl Fn(usize, usize) -> bool) {
        let w = self.width.max(1);
        for (i, x) in self.data.iter_mut().enumerate() {
            if *x && !keep(i % w, i / w) {
                *x = false;
            }
        }
    }

    /// Pixel-wise OR with a mask of the same size (other sizes give `self`).
    pub fn or(&self, other: &PixelMask) -> PixelMask {
        if self.width != other.width || self.height != other.height {
            return self.clone();
        }
        self.zip_with(other, |a, b| a || b)
    }

    /// Pixel-wise AND with a mask of the same size (other sizes give an empty mask).
    pub fn and(&self, other: &PixelMask) -> PixelMask {
        if self.width != other.width || self.height != other.height {
            return PixelMask::new(self.width, self.height);
        }
        self.zip_with(other, |a, b| a && b)
    }

    /// `op` of each pixel pair of two masks of the same size.
    fn zip_with(&self, other: &PixelMask, op: impl Fn(bool, bool) -> bool) -> PixelMask {
        PixelMask {
            width: self.width,
            height: self.height,
            data: self
                .data
                .iter()
                .zip(&other.data)
                .map(|(a, b)| op(*a, *b))
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn centres_and_p_drone_follow_the_intrinsics_convention() {
        assert_eq!(Pixel::new(0, 0).center(), Vec2::new(0.5, 0.5));
        assert_eq!(p_drone(512, 256), Vec2::new(256.0, 128.0));
        // p_drone of an even-sized image is the corner shared by four pixels: the
        // pixel below-right of it is the one "under the drone".
        assert_eq!(
            pixel_containing(p_drone(4, 4), 4, 4),
            Some(Pixel::new(2, 2))
        );
        assert_eq!(pixel_containing(Vec2::new(4.0, 0.0), 4, 4), None);
        assert_eq!(pixel_containing(Vec2::new(-0.1, 0.0), 4, 4), None);
        assert_eq!(pixel_containing(Vec2::new(f32::NAN, 0.0), 4, 4), None);
    }

    #[test]
    fn mask_counts_centroids_and_bounds() {
        let mut m = PixelMask::new(4, 3);
        assert!(m.is_empty() && m.centroid().is_none());
        m.set(1, 1, true);
        m.set(3, 1, true);
        m.set(9, 9, true); // outside: ignored
        assert_eq!(m.count(), 2);
        assert_eq!(m.centroid(), Some(Vec2::new(2.5, 1.5)));
        assert!(!m.get(9, 9));
        let px: Vec<_> = m.pixels().collect();
        assert_eq!(px, vec![Pixel::new(1, 1), Pixel::new(3, 1)]);
        m.retain(|u, _| u < 2);
        assert_eq!(m.count(), 1);
    }
}
