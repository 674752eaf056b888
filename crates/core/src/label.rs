//! Aerial label classes and label maps.
//!
//! The classes are the paper's subset of the Semantic Drone Dataset (SDD), and the
//! palette is SDD's own colours, so masks look familiar to anyone who has used it.

use image::{Rgb, RgbImage};
use serde::{Deserialize, Serialize};

/// One aerial semantic class.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[repr(u8)]
pub enum AerialClass {
    /// Roofs of houses, garages and porches.
    Roof = 0,
    /// Paved area: roads, sidewalks, driveways, walkways, patios.
    Paved = 1,
    /// Lawn.
    Grass = 2,
    /// Low vegetation: bushes, hedges, flower beds.
    Vegetation = 3,
    /// Trees (trunk and canopy).
    Tree = 4,
    /// Cars.
    Car = 5,
    /// Fences.
    Fence = 6,
    /// Anything else (walls seen obliquely, bins, ...).
    Other = 7,
}

impl AerialClass {
    /// Number of classes.
    pub const COUNT: usize = 8;

    /// All classes in index order.
    pub const ALL: [AerialClass; Self::COUNT] = [
        AerialClass::Roof,
        AerialClass::Paved,
        AerialClass::Grass,
        AerialClass::Vegetation,
        AerialClass::Tree,
        AerialClass::Car,
        AerialClass::Fence,
        AerialClass::Other,
    ];

    /// The class with this index, if any.
    pub fn from_index(i: u8) -> Option<Self> {
        Self::ALL.get(i as usize).copied()
    }

    /// Index used in label maps and network outputs.
    pub fn index(self) -> u8 {
        self as u8
    }

    /// Lower-case name (`roof`, `paved`, ...).
    pub fn name(self) -> &'static str {
        match self {
            AerialClass::Roof => "roof",
            AerialClass::Paved => "paved",
            AerialClass::Grass => "grass",
            AerialClass::Vegetation => "vegetation",
            AerialClass::Tree => "tree",
            AerialClass::Car => "car",
            AerialClass::Fence => "fence",
            AerialClass::Other => "other",
        }
    }

    /// Display colour (the Semantic Drone Dataset palette).
    pub fn color(self) -> [u8; 3] {
        match self {
            AerialClass::Roof => [70, 70, 70],
            AerialClass::Paved => [128, 64, 128],
            AerialClass::Grass => [0, 102, 0],
            AerialClass::Vegetation => [107, 142, 35],
            AerialClass::Tree => [51, 51, 0],
            AerialClass::Car => [9, 143, 150],
            AerialClass::Fence => [190, 153, 153],
            AerialClass::Other => [0, 0, 0],
        }
    }

    /// Whether the drone must keep its clearance from this class when descending
    /// (roof, vegetation, tree, car, fence, other); paved and grass are open.
    pub fn is_obstacle(self) -> bool {
        !matches!(self, AerialClass::Paved | AerialClass::Grass)
    }
}

/// Why a label map could not be built.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LabelMapError {
    /// The data length does not match width x height.
    #[error("label map data has {len} entries but {width}x{height} needs {}", width * height)]
    SizeMismatch {
        /// Width (pixels).
        width: usize,
        /// Height (pixels).
        height: usize,
        /// Given length.
        len: usize,
    },
    /// A label index is not a class.
    #[error(
        "label index {index} at pixel {pixel} is not a class (0..{})",
        AerialClass::COUNT
    )]
    BadIndex {
        /// The bad value.
        index: u8,
        /// Its linear pixel index.
        pixel: usize,
    },
}

/// A per-pixel class image, row-major, `v * width + u`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LabelMap {
    width: usize,
    height: usize,
    data: Vec<AerialClass>,
}

impl LabelMap {
    /// A map filled with one class.
    pub fn filled(width: usize, height: usize, class: AerialClass) -> Self {
        Self {
            width,
            height,
            data: vec![class; width * height],
        }
    }

    /// Builds a map from class indices.
    pub fn from_indices(width: usize, height: usize, idx: &[u8]) -> Result<Self, LabelMapError> {
        if idx.len() != width * height {
            return Err(LabelMapError::SizeMismatch {
                width,
                height,
                len: idx.len(),
            });
        }
        let data = idx
            .iter()
            .enumerate()
            .map(|(pixel, &index)| {
                AerialClass::from_index(index).ok_or(LabelMapError::BadIndex { index, pixel })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            width,
            height,
            data,
        })
    }

    /// Builds a map from a function of the pixel.
    pub fn from_fn(width: usize, height: usize, f: impl Fn(usize, usize) -> AerialClass) -> Self {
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

    /// Width (pixels).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height (pixels).
    pub fn height(&self) -> usize {
        self.height
    }

    /// The class at `(u, v)`, or `None` outside the map.
    pub fn get(&self, u: usize, v: usize) -> Option<AerialClass> {
        if u < self.width && v < self.height {
            self.data.get(v * self.width + u).copied()
        } else {
            None
        }
    }

    /// Sets the class at `(u, v)`; ignored outside the map.
    pub fn set(&mut self, u: usize, v: usize, class: AerialClass) {
        if u < self.width
            && v < self.height
            && let Some(c) = self.data.get_mut(v * self.width + u)
        {
            *c = class;
        }
    }

    /// All pixels, row-major.
    pub fn as_slice(&self) -> &[AerialClass] {
        &self.data
    }

    /// Class indices, row-major.
    pub fn to_indices(&self) -> Vec<u8> {
        self.data.iter().map(|c| c.index()).collect()
    }

    /// Number of pixels of each class, by index.
    pub fn histogram(&self) -> [usize; AerialClass::COUNT] {
        let mut h = [0; AerialClass::COUNT];
        for c in &self.data {
            h[c.index() as usize] += 1;
        }
        h
    }

    /// The colour-coded mask.
    pub fn to_rgb(&self) -> RgbImage {
        RgbImage::from_fn(self.width as u32, self.height as u32, |u, v| {
            Rgb(self
                .get(u as usize, v as usize)
                .unwrap_or(AerialClass::Other)
                .color())
        })
    }

    /// Reads a colour-coded mask back, mapping each pixel to the nearest palette colour.
    pub fn from_rgb(img: &RgbImage) -> Self {
        Self::from_fn(img.width() as usize, img.height() as usize, |u, v| {
            let p = img.get_pixel(u as u32, v as u32).0;
            let mut best = (u32::MAX, AerialClass::Other);
            for c in AerialClass::ALL {
                let q = c.color();
                let d: u32 = (0..3)
                    .map(|i| (p[i] as i32 - q[i] as i32).unsigned_abs().pow(2))
                    .sum();
                if d < best.0 {
                    best = (d, c);
                }
            }
            best.1
        })
    }

    /// The map as an 8-bit grey image whose values are class indices (the
    /// dataset label format, see [`crate::dataset`]).
    pub fn to_index_image(&self) -> image::GrayImage {
        image::GrayImage::from_fn(self.width as u32, self.height as u32, |u, v| {
            image::Luma([self
                .get(u as usize, v as usize)
                .unwrap_or(AerialClass::Other)
                .index()])
        })
    }

    /// Reads a class-index grey image back; a value that is no class is an error.
    pub fn from_index_image(img: &image::GrayImage) -> Result<Self, LabelMapError> {
        Self::from_indices(img.width() as usize, img.height() as usize, img.as_raw())
    }

    /// Alpha-blends the colour mask over `rgb` (same size; `alpha` in 0..1).
    pub fn overlay(&self, rgb: &RgbImage, alpha: f32) -> RgbImage {
        let a = alpha.clamp(0.0, 1.0);
        RgbImage::from_fn(rgb.width(), rgb.height(), |u, v| {
            let base = rgb.get_pixel(u, v).0;
            let c = self
                .get(u as usize, v as usize)
                .unwrap_or(AerialClass::Other)
                .color();
            Rgb([0, 1, 2].map(|i| (base[i] as f32 * (1.0 - a) + c[i] as f32 * a).round() as u8))
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn indices_round_trip_and_bad_ones_are_reported() {
        let m = LabelMap::from_indices(2, 2, &[0, 1, 2, 7]).unwrap();
        assert_eq!(m.get(1, 1), Some(AerialClass::Other));
        assert_eq!(m.to_indices(), vec![0, 1, 2, 7]);
        assert_eq!(m.get(2, 0), None);
        let e = LabelMap::from_indices(2, 1, &[0, 9]).unwrap_err();
        assert_eq!(e, LabelMapError::BadIndex { index: 9, pixel: 1 });
        assert!(LabelMap::from_indices(3, 3, &[0]).is_err());
    }

    #[test]
    fn index_image_round_trips_and_rejects_non_classes() {
        let m = LabelMap::from_fn(8, 2, |u, v| AerialClass::ALL[(u + v) % 8]);
        let img = m.to_index_image();
        assert_eq!(img.get_pixel(3, 1).0[0], 4);
        assert_eq!(LabelMap::from_index_image(&img).unwrap(), m);
        let bad = image::GrayImage::from_pixel(2, 2, image::Luma([200]));
        assert!(LabelMap::from_index_image(&bad).is_err());
    }

    #[test]
    fn colour_mask_round_trips() {
        let m = LabelMap::from_fn(8, 1, |u, _| AerialClass::ALL[u]);
        assert_eq!(LabelMap::from_rgb(&m.to_rgb()), m);
    }

    #[test]
    fn palette_colours_are_distinct_and_obstacles_are_as_the_paper_says() {
        for a in AerialClass::ALL {
            for b in AerialClass::ALL {
                if a != b {
                    assert_ne!(a.color(), b.color());
                }
            }
        }
        let open: Vec<_> = AerialClass::ALL
            .iter()
            .filter(|c| !c.is_obstacle())
            .collect();
        assert_eq!(open, vec![&AerialClass::Paved, &AerialClass::Grass]);
    }
}
