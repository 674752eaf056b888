//! Connected components ("segments") of a class in the aerial label map.
//!
//! The paper speaks of "roof segments" and "paved area segments" (Sec. IV-A): the
//! connected regions of one class. We find them by flood fill, 4-connected by
//! default ([`Connectivity::Four`]): two roofs that touch only at a corner stay two
//! houses, and a paved path must share an edge to join the street. Each segment
//! carries its pixel list, area, centroid, bounding box and whether it touches
//! the image border (the paper's test for "extends to the boundary of the
//! image"). Segments smaller than a threshold are dropped as segmentation noise.

use super::edt::{PixelSpacing, distance_transform};
use super::mask::{Pixel, PixelMask};
use doorstep_core::{AerialClass, LabelMap};
use glam::{DVec2, Vec2};
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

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
    let mut visited = vec![false; w * h];
    let mut found: Vec<Segment> = Vec::new();
    let mut stack: Vec<(usize, usize)> = Vec::new();
    let offsets = neighbours(connectivity);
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
    Components::from_segments(w, h, found)
}

impl Components {
    /// Sorts `segments` largest first (stable: equal areas keep their order)
    /// and indexes their pixels.
    fn from_segments(w: usize, h: usize, mut segments: Vec<Segment>) -> Self {
        segments.sort_by_key(|s| std::cmp::Reverse(s.area_px()));
        let mut index = vec![NO_SEGMENT; w * h];
        for (k, s) in segments.iter().enumerate() {
            for p in &s.pixels {
                if let Some(x) = index.get_mut(p.v as usize * w + p.u as usize) {
                    *x = k as u32;
                }
            }
        }
        Components {
            width: w,
            height: h,
            segments,
            index,
        }
    }
}

/// [`connected_components`], with a component split where it narrows to less
/// than `neck_m` between two wide parts.
///
/// The mask is eroded by half the neck width (pixels farther than `neck_m / 2`
/// from every pixel outside the mask survive); each connected part of what is
/// left, of at least `min_area_px` pixels, is a core, and the cores grow back
/// over the mask breadth first, so each pixel joins the core it is nearest to
/// through the mask. A component with one core (one house, however thin its
/// porch) comes back whole; pixels no core reaches (a component thin
/// everywhere) keep their own connected components.
pub fn split_at_necks(
    mask: &PixelMask,
    spacing: PixelSpacing,
    neck_m: f32,
    connectivity: Connectivity,
    min_area_px: usize,
) -> Components {
    let (w, h) = (mask.width(), mask.height());
    if neck_m.is_nan() || neck_m <= 0.0 {
        return connected_components(mask, connectivity, min_area_px);
    }
    let outside = PixelMask::from_fn(w, h, |u, v| !mask.get(u, v));
    let depth = distance_transform(&outside, spacing);
    let r = 0.5 * neck_m;
    let core = PixelMask::from_fn(w, h, |u, v| {
        mask.get(u, v) && depth.get(u, v).is_some_and(|d| d > r)
    });
    let cores = connected_components(&core, connectivity, min_area_px);
    let whole = connected_components(mask, connectivity, min_area_px);
    // Only a component holding two cores or more changes.
    let mut cores_in = vec![0usize; whole.len()];
    for s in &cores.segments {
        if let Some(p) = s.pixels.first()
            && let Some(k) = whole.segment_at(p.u as usize, p.v as usize)
        {
            cores_in[k] += 1;
        }
    }
    if cores_in.iter().all(|&n| n < 2) {
        return whole;
    }
    let mut group = vec![NO_SEGMENT; w * h];
    let mut queue = VecDeque::new();
    for (k, s) in cores.segments.iter().enumerate() {
        for p in &s.pixels {
            group[p.v as usize * w + p.u as usize] = k as u32;
            queue.push_back((p.u as usize, p.v as usize));
        }
    }
    while let Some((u, v)) = queue.pop_front() {
        let g = group[v * w + u];
        for (du, dv) in neighbours(connectivity) {
            let (Some(nu), Some(nv)) = (u.checked_add_signed(*du), v.checked_add_signed(*dv))
            else {
                continue;
            };
            if nu < w && nv < h && mask.get(nu, nv) && group[nv * w + nu] == NO_SEGMENT {
                group[nv * w + nu] = g;
                queue.push_back((nu, nv));
            }
        }
    }
    let mut segments = Vec::new();
    for k in 0..cores.len() as u32 {
        let part = PixelMask::from_fn(w, h, |u, v| group[v * w + u] == k);
        segments.extend(connected_components(&part, connectivity, min_area_px).segments);
    }
    let rest = PixelMask::from_fn(w, h, |u, v| {
        mask.get(u, v) && group[v * w + u] == NO_SEGMENT
    });
    segments.extend(connected_components(&rest, connectivity, min_area_px).segments);
    Components::from_segments(w, h, segments)
}

/// The neighbour offsets `(du, dv)` of a pixel under `connectivity`.
pub(crate) fn neighbours(connectivity: Connectivity) -> &'static [(isize, isize)] {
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
    match connectivity {
        Connectivity::Four => &FOUR,
        Connectivity::Eight => &EIGHT,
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

    /// Two 8x8 houses whose gap a segmenter bridged with a 2-pixel strip.
    fn bridged(bridge_rows: std::ops::Range<usize>) -> PixelMask {
        PixelMask::from_fn(22, 10, |u, v| {
            let house = (1..9).contains(&v) && ((1..9).contains(&u) || (13..21).contains(&u));
            let strip = (9..13).contains(&u) && bridge_rows.contains(&v);
            house || strip
        })
    }

    #[test]
    fn a_thin_bridge_between_two_roofs_is_cut_and_each_keeps_its_pixels() {
        let mask = bridged(4..6);
        let unit = PixelSpacing {
            along_u: 1.0,
            along_v: 1.0,
        };
        let plain = connected_components(&mask, Connectivity::Four, 1);
        assert_eq!(plain.len(), 1, "flood fill sees one roof");
        let split = split_at_necks(&mask, unit, 4.0, Connectivity::Four, 1);
        assert_eq!(split.len(), 2);
        assert_eq!(
            split.segments.iter().map(Segment::area_px).sum::<usize>(),
            mask.count(),
            "every pixel stays on a roof"
        );
        let left = split.segment_at(2, 2);
        let right = split.segment_at(19, 7);
        assert!(left.is_some() && right.is_some() && left != right);
        // The bridge is shared out by nearness: its left end joins the left house.
        assert_eq!(split.segment_at(9, 4), left);
        assert_eq!(split.segment_at(12, 5), right);
    }

    #[test]
    fn a_wide_join_and_a_thin_porch_are_left_alone() {
        let unit = PixelSpacing {
            along_u: 1.0,
            along_v: 1.0,
        };
        // The same two blocks joined over 6 rows: one L-ish house.
        let wide = bridged(2..8);
        assert_eq!(
            split_at_necks(&wide, unit, 4.0, Connectivity::Four, 1).len(),
            1
        );
        // One house with a 1-pixel porch sticking out: one core, one roof.
        let porch = PixelMask::from_fn(14, 10, |u, v| {
            ((1..9).contains(&v) && (1..9).contains(&u)) || (v == 4 && (9..13).contains(&u))
        });
        let split = split_at_necks(&porch, unit, 4.0, Connectivity::Four, 1);
        assert_eq!(split.len(), 1);
        assert_eq!(split.segments[0].area_px(), porch.count());
        // Off (0) is plain flood fill.
        assert_eq!(
            split_at_necks(&bridged(4..6), unit, 0.0, Connectivity::Four, 1),
            connected_components(&bridged(4..6), Connectivity::Four, 1)
        );
    }
}
