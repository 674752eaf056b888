//! Connected components ("segments") of a class in the aerial label map.
//!
//! The paper speaks of "roof segments" and "paved area segments" (Sec. IV-A): the
//! connected regions of one class. We find them by flood fill, 4-connected by
//! default ([`Connectivity::Four`]): two roofs that touch only at a corner stay two
//! houses, and a paved path must share an edge to join the street. Each segment
//! carries its pixel list, area, centroid, bounding box and whether it touches
//! the image border (the paper's test for "extends to the boundary of the
//! image"). Segments smaller than a threshold are dropped as segmentation noise.

use super::mask::{Pixel, PixelMask};
use doorstep_core::{AerialClass, LabelMap};
use glam::{DVec2, Vec2};
use serde::{Deserialize, Serialize};

/// Which neighbours join a pixel to a segment.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Connectivity {
    /// Edge neighbours only (left, right, up, down).
    #[default]
    Four,
    /// Edge and corner neighbours.
    Eight,
}

/// An inclusive pixel bounding box.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct PixelBox {
    /// Smallest column.
    pub u_min: u32,
    /// Smallest row.
    pub v_min: u32,
    /// Largest column.
    pub u_max: u32,
    /// Largest row.
    pub v_max: u32,
}

/// One connected region of a mask.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// Its pixels, in flood-fill order.
    pub pixels: Vec<Pixel>,
    /// Mean of the pixel centres (image coordinates).
    pub centroid_px: Vec2,
    /// Inclusive bounding box.
    pub bbox: PixelBox,
    /// Whether any pixel lies on the first/last row or column.
    pub touches_border: bool,
}

impl Segment {
    /// Number of pixels.
    pub fn area_px(&self) -> usize {
        self.pixels.len()
    }

    /// The segment as a mask of the given image size.
    pub fn to_mask(&self, width: usize, height: usize) -> PixelMask {
        PixelMask::from_pixels(width, height, &self.pixels)
    }

    /// Smallest distance (pixels) from `p` to the centre of any of its pixels.
    pub fn distance_to_pixels(&self, p: Vec2) -> f32 {
        self.pixels
            .iter()
            .map(|q| q.center().distance_squared(p))
            .fold(f32::INFINITY, f32::min)
            .sqrt()
    }
}

/// All segments of one mask, and which segment each pixel belongs to.
#[derive(Debug, Clone, PartialEq)]
pub struct Components {
    width: usize,
    height: usize,
    /// The kept segments (at least the minimum area), largest first.
    pub segments: Vec<Segment>,
    index: Vec<u32>,
}

/// Marks a pixel that belongs to no kept segment in [`Components`]' index.
const NO_SEGMENT: u32 = u32::MAX;

impl Components {
    /// Width of the image (pixels).
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height of the image (pixels).
    pub fn height(&self) -> usize {
        self.height
    }

    /// Index into [`Components::segments`] of the segment containing `(u, v)`.
    pub fn segment_at(&self, u: usize, v: usize) -> Option<usize> {
        if u >= self.width || v >= self.height {
            return None;
        }
        match self.index.get(v * self.width + u) {
            Some(&i) if i != NO_SEGMENT => Some(i as usize),
            _ => None,
        }
    }

    /// Number of segments.
    pub fn len(&self) -> usize {
        self.segments.len()
    }

    /// Whether there are no segments.
    pub fn is_empty(&self) -> bool {
        self.segments.is_empty()
    }
}

/// Connected components of `mask`, dropping those under `min_area_px` pixels.
/// Segments are sorted by decreasing area (ties: by first pixel, row-major), so
/// the order is deterministic.
pub fn connected_components(
    mask: &PixelMask,
    connectivity: Connectivity,
    min_area_px: usize,
) -> Components {
    let (w, h) = (mask.width(), mask.height());
    let mut index = vec![NO_SEGMENT; w * h];
    let mut visited = vec![false; w * h];
    let mut found: Vec<Segment> = Vec::new();
    let mut stack: Vec<(usize, usize)> = Vec::new();
    const FOUR: [(isize, isize); 4] = [(1, 0), (-1, 0), (0, 1), (0, -1)];
    const EIGHT: [(isize, isize); 8] = [
        (1, 0),
        (-1, 0),
        (0, 1),
        (0, -1),
        (1, 1),
        (1, -1),
        (-1, 1),
        (-1, -1),
    ];
    let offsets: &[(isize, isize)] = match connectivity {
        Connectivity::Four => &FOUR,
        Connectivity::Eight => &EIGHT,
    };
    for v0 in 0..h {
        for u0 in 0..w {
            let i0 = v0 * w + u0;
            if !mask.get(u0, v0) || visited.get(i0).copied().unwrap_or(true) {
                continue;
            }
            if let Some(x) = visited.get_mut(i0) {
                *x = true;
            }
            stack.push((u0, v0));
            let mut pixels = Vec::new();
            let mut sum = DVec2::ZERO;
            let mut bbox = PixelBox {
                u_min: u0 as u32,
                v_min: v0 as u32,
                u_max: u0 as u32,
                v_max: v0 as u32,
            };
            let mut touches_border = false;
            while let Some((u, v)) = stack.pop() {
                let p = Pixel::new(u as u32, v as u32);
                pixels.push(p);
                sum += p.center().as_dvec2();
                bbox.u_min = bbox.u_min.min(p.u);
                bbox.v_min = bbox.v_min.min(p.v);
                bbox.u_max = bbox.u_max.max(p.u);
                bbox.v_max = bbox.v_max.max(p.v);
                touches_border |= u == 0 || v == 0 || u + 1 == w || v + 1 == h;
                for &(du, dv) in offsets {
                    let (Some(nu), Some(nv)) = (u.checked_add_signed(du), v.checked_add_signed(dv))
                    else {
                        continue;
                    };
                    if nu >= w || nv >= h || !mask.get(nu, nv) {
                        continue;
                    }
                    if let Some(seen) = visited.get_mut(nv * w + nu)
                        && !*seen
                    {
                        *seen = true;
                        stack.push((nu, nv));
                    }
                }
            }
            if pixels.len() >= min_area_px.max(1) {
                let centroid_px = (sum / pixels.len() as f64).as_vec2();
                found.push(Segment {
                    pixels,
                    centroid_px,
                    bbox,
                    touches_border,
                });
            }
        }
    }
    // Largest first; flood fill visits seeds row-major, so the stable sort keeps
    // equal areas in row-major order of their first pixel.
    found.sort_by_key(|s| std::cmp::Reverse(s.area_px()));
    for (k, s) in found.iter().enumerate() {
        for p in &s.pixels {
            if let Some(x) = index.get_mut(p.v as usize * w + p.u as usize) {
                *x = k as u32;
            }
        }
    }
    Components {
        width: w,
        height: h,
        segments: found,
        index,
    }
}

/// Connected components of one class of a label map.
pub fn class_segments(
    labels: &LabelMap,
    class: AerialClass,
    connectivity: Connectivity,
    min_area_px: usize,
) -> Components {
    connected_components(
        &PixelMask::of_class(labels, class),
        connectivity,
        min_area_px,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use AerialClass::{Grass as G, Roof as R};

    fn map(rows: &[&str]) -> LabelMap {
        LabelMap::from_fn(rows[0].len(), rows.len(), |u, v| {
            if rows[v].as_bytes()[u] == b'R' { R } else { G }
        })
    }

    #[test]
    fn diagonal_neighbours_join_only_with_eight_connectivity() {
        let m = map(&["R...", ".R..", "....", "..RR"]);
        let four = class_segments(&m, R, Connectivity::Four, 1);
        assert_eq!(four.len(), 3);
        let eight = class_segments(&m, R, Connectivity::Eight, 1);
        assert_eq!(eight.len(), 2);
        // Largest first: the two-pixel segments lead.
        assert_eq!(eight.segments[0].area_px(), 2);
        assert_eq!(four.segments[0].area_px(), 2);
        assert_eq!(four.segments[0].pixels[0], Pixel::new(2, 3));
    }

    #[test]
    fn centroid_bbox_border_and_index_are_right() {
        let m = map(&["......", ".RRR..", ".RRR..", "......", ".....R"]);
        let c = class_segments(&m, R, Connectivity::Four, 1);
        assert_eq!(c.len(), 2);
        let s = &c.segments[0];
        assert_eq!(s.area_px(), 6);
        assert_eq!(s.centroid_px, Vec2::new(2.5, 2.0));
        assert_eq!(
            s.bbox,
            PixelBox {
                u_min: 1,
                v_min: 1,
                u_max: 3,
                v_max: 2
            }
        );
        assert!(!s.touches_border);
        assert!(c.segments[1].touches_border);
        assert_eq!(c.segment_at(2, 2), Some(0));
        assert_eq!(c.segment_at(5, 4), Some(1));
        assert_eq!(c.segment_at(0, 0), None);
        assert_eq!(c.segment_at(60, 0), None);
        assert!((s.distance_to_pixels(Vec2::new(0.5, 1.5)) - 1.0).abs() < 1e-6);
    }

    #[test]
    fn tiny_segments_are_dropped_and_degenerate_maps_work() {
        let m = map(&["R....", "..RRR"]);
        let c = class_segments(&m, R, Connectivity::Four, 2);
        assert_eq!(c.len(), 1);
        assert_eq!(c.segment_at(0, 0), None);
        let empty = class_segments(&LabelMap::filled(0, 0, G), R, Connectivity::Eight, 1);
        assert!(empty.is_empty());
        let one = class_segments(&LabelMap::filled(1, 1, R), R, Connectivity::Four, 1);
        assert_eq!(one.len(), 1);
        assert!(one.segments[0].touches_border);
    }
}
