//! Plane (2D, world xy) geometry used by the scene model: polygons, segments,
//! distances and overlap tests.
//!
//! Polygons are `&[Vec2]` vertex lists without a repeated closing vertex; either
//! orientation is accepted unless a function says otherwise. Everything here is
//! plain, obviously-correct O(n) or O(n*m) code: scenes hold a few hundred
//! vertices, and the scoring calls these a few thousand times per episode.

use glam::Vec2;

/// Below this (m^2) a polygon counts as degenerate.
pub const MIN_POLYGON_AREA_M2: f32 = 1e-4;

/// Most a mitred offset corner may stick out, as a multiple of the offset.
const MITER_LIMIT: f32 = 4.0;

/// Signed area (positive for counter-clockwise).
pub fn signed_area(poly: &[Vec2]) -> f32 {
    let n = poly.len();
    let mut a = 0.0;
    for i in 0..n {
        let p = poly[i];
        let q = poly[(i + 1) % n];
        a += p.perp_dot(q);
    }
    0.5 * a
}

/// The polygon in counter-clockwise order (a copy, reversed if needed).
pub fn ccw(poly: &[Vec2]) -> Vec<Vec2> {
    let mut v = poly.to_vec();
    if signed_area(&v) < 0.0 {
        v.reverse();
    }
    v
}

/// Area centroid (falls back to the vertex mean for degenerate polygons).
pub fn centroid(poly: &[Vec2]) -> Vec2 {
    let n = poly.len();
    if n == 0 {
        return Vec2::ZERO;
    }
    let a = signed_area(poly);
    if a.abs() < MIN_POLYGON_AREA_M2 {
        return poly.iter().copied().sum::<Vec2>() / n as f32;
    }
    let mut c = Vec2::ZERO;
    for i in 0..n {
        let p = poly[i];
        let q = poly[(i + 1) % n];
        c += (p + q) * p.perp_dot(q);
    }
    c / (6.0 * a)
}

/// Even-odd point-in-polygon test (points exactly on an edge may go either way).
pub fn point_in_polygon(p: Vec2, poly: &[Vec2]) -> bool {
    let n = poly.len();
    let mut inside = false;
    let mut j = n.wrapping_sub(1);
    for i in 0..n {
        let a = poly[i];
        let b = poly[j];
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
            if p.x < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// Distance from `p` to the segment `a..b`.
pub fn dist_point_segment(p: Vec2, a: Vec2, b: Vec2) -> f32 {
    let ab = b - a;
    let len2 = ab.length_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance(a + ab * t)
}

/// Distance from `p` to a polyline (open chain of segments).
pub fn dist_point_polyline(p: Vec2, line: &[Vec2]) -> f32 {
    match line {
        [] => f32::INFINITY,
        [a] => p.distance(*a),
        _ => line
            .windows(2)
            .map(|w| dist_point_segment(p, w[0], w[1]))
            .fold(f32::INFINITY, f32::min),
    }
}

/// Distance from `p` to the boundary of a polygon.
pub fn dist_point_boundary(p: Vec2, poly: &[Vec2]) -> f32 {
    let n = poly.len();
    (0..n)
        .map(|i| dist_point_segment(p, poly[i], poly[(i + 1) % n]))
        .fold(f32::INFINITY, f32::min)
}

/// Distance from `p` to the polygon's area: 0 inside, else to the boundary.
pub fn dist_point_polygon(p: Vec2, poly: &[Vec2]) -> f32 {
    if point_in_polygon(p, poly) {
        0.0
    } else {
        dist_point_boundary(p, poly)
    }
}

/// Whether segments `a..b` and `c..d` cross at a single interior point of both
/// (touching at end points or collinear overlap does not count).
pub fn segments_cross(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> bool {
    let d1 = (b - a).perp_dot(c - a);
    let d2 = (b - a).perp_dot(d - a);
    let d3 = (d - c).perp_dot(a - c);
    let d4 = (d - c).perp_dot(b - c);
    let eps = 1e-6 * (1.0 + (b - a).length() * (d - c).length());
    ((d1 > eps && d2 < -eps) || (d1 < -eps && d2 > eps))
        && ((d3 > eps && d4 < -eps) || (d3 < -eps && d4 > eps))
}

/// Whether the polygon is simple: at least 3 vertices, non-zero area, and no
/// two non-adjacent edges crossing.
pub fn is_simple(poly: &[Vec2]) -> bool {
    let n = poly.len();
    if n < 3 || signed_area(poly).abs() < MIN_POLYGON_AREA_M2 {
        return false;
    }
    for i in 0..n {
        let (a, b) = (poly[i], poly[(i + 1) % n]);
        if a.distance_squared(b) == 0.0 {
            return false;
        }
        for j in (i + 2)..n {
            if i == 0 && j == n - 1 {
                continue;
            }
            let (c, d) = (poly[j], poly[(j + 1) % n]);
            if segments_cross(a, b, c, d) {
                return false;
            }
        }
    }
    true
}

/// Whether the interiors of two simple polygons overlap by more than `tol_m`:
/// some edges cross, or a vertex of one lies inside the other farther than
/// `tol_m` from its boundary. Polygons that only touch do not overlap.
pub fn polygons_overlap(a: &[Vec2], b: &[Vec2], tol_m: f32) -> bool {
    let deep_inside =
        |p: Vec2, poly: &[Vec2]| point_in_polygon(p, poly) && dist_point_boundary(p, poly) > tol_m;
    if a.iter().any(|&p| deep_inside(p, b)) || b.iter().any(|&p| deep_inside(p, a)) {
        return true;
    }
    if deep_inside(centroid(a), b) || deep_inside(centroid(b), a) {
        return true;
    }
    let (na, nb) = (a.len(), b.len());
    for i in 0..na {
        let (p, q) = (a[i], a[(i + 1) % na]);
        for j in 0..nb {
            let (r, s) = (b[j], b[(j + 1) % nb]);
            if segments_cross(p, q, r, s) {
                // Crossing edges of polygons that merely share a boundary run
                // are collinear and excluded by `segments_cross`; a real
                // crossing still might be a graze within the tolerance.
                let mid = crossing_point(p, q, r, s);
                let inward = [p, q, r, s]
                    .iter()
                    .map(|v| v.distance(mid))
                    .fold(f32::INFINITY, f32::min);
                if inward > tol_m {
                    return true;
                }
            }
        }
    }
    false
}

fn crossing_point(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> Vec2 {
    let r = b - a;
    let s = d - c;
    let den = r.perp_dot(s);
    if den.abs() < f32::EPSILON {
        return a;
    }
    let t = (c - a).perp_dot(s) / den;
    a + r * t
}

/// Outward unit normal of the edge `a -> b` of a counter-clockwise polygon.
pub fn outward_normal_ccw(a: Vec2, b: Vec2) -> Vec2 {
    let e = (b - a).normalize_or_zero();
    Vec2::new(e.y, -e.x)
}

/// The polygon grown outward by `d_m` with mitred corners (limited to
/// `MITER_LIMIT * d_m`); the result is counter-clockwise. For a rectangle it
/// is exactly the rectangle with every half size plus `d_m`.
pub fn offset_polygon(poly: &[Vec2], d_m: f32) -> Vec<Vec2> {
    let p = ccw(poly);
    let n = p.len();
    if n < 3 || d_m == 0.0 {
        return p;
    }
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let prev = p[(i + n - 1) % n];
        let cur = p[i];
        let next = p[(i + 1) % n];
        let n1 = outward_normal_ccw(prev, cur);
        let n2 = outward_normal_ccw(cur, next);
        let bis = n1 + n2;
        let cos_half = if bis.length_squared() > 1e-12 {
            bis.normalize().dot(n1)
        } else {
            0.0
        };
        let miter = if cos_half > 1.0 / MITER_LIMIT {
            bis.normalize() * (d_m / cos_half)
        } else {
            (n1 + n2).normalize_or_zero() * (d_m * MITER_LIMIT)
        };
        out.push(cur + miter);
    }
    out
}

/// The four corners (counter-clockwise) of a rectangle with centre `c`, unit
/// axes `u`, `v` (with `u x v > 0`) and half sizes `hu`, `hv`.
pub fn rect_corners(c: Vec2, u: Vec2, v: Vec2, hu: f32, hv: f32) -> Vec<Vec2> {
    let mut r = vec![
        c - u * hu - v * hv,
        c + u * hu - v * hv,
        c + u * hu + v * hv,
        c - u * hu + v * hv,
    ];
    if signed_area(&r) < 0.0 {
        r.reverse();
    }
    r
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(c: Vec2, h: f32) -> Vec<Vec2> {
        rect_corners(c, Vec2::X, Vec2::Y, h, h)
    }

    #[test]
    fn area_and_inside() {
        let s = square(Vec2::ZERO, 1.0);
        assert!((signed_area(&s) - 4.0).abs() < 1e-6);
        assert!(point_in_polygon(Vec2::new(0.5, -0.5), &s));
        assert!(!point_in_polygon(Vec2::new(1.5, 0.0), &s));
        assert!((dist_point_polygon(Vec2::new(3.0, 0.0), &s) - 2.0).abs() < 1e-6);
        assert_eq!(dist_point_polygon(Vec2::ZERO, &s), 0.0);
    }

    #[test]
    fn overlap_and_touch() {
        let a = square(Vec2::ZERO, 1.0);
        let touching = square(Vec2::new(2.0, 0.0), 1.0);
        let overlapping = square(Vec2::new(1.5, 0.5), 1.0);
        let inside = square(Vec2::ZERO, 0.3);
        assert!(!polygons_overlap(&a, &touching, 0.01));
        assert!(polygons_overlap(&a, &overlapping, 0.01));
        assert!(polygons_overlap(&a, &inside, 0.01));
        // A cross shape: no vertex of either inside the other, edges cross.
        let wide = rect_corners(Vec2::ZERO, Vec2::X, Vec2::Y, 3.0, 0.5);
        let tall = rect_corners(Vec2::ZERO, Vec2::X, Vec2::Y, 0.5, 3.0);
        assert!(polygons_overlap(&wide, &tall, 0.01));
    }

    #[test]
    fn simple_polygons() {
        assert!(is_simple(&square(Vec2::ZERO, 1.0)));
        let bowtie = vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(1.0, 1.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(0.0, 1.0),
        ];
        assert!(!is_simple(&bowtie));
        assert!(!is_simple(&[Vec2::ZERO, Vec2::X]));
    }

    #[test]
    fn offset_rectangle_is_exact() {
        let r = rect_corners(Vec2::new(1.0, 2.0), Vec2::X, Vec2::Y, 2.0, 1.0);
        let o = offset_polygon(&r, 0.5);
        let expect = rect_corners(Vec2::new(1.0, 2.0), Vec2::X, Vec2::Y, 2.5, 1.5);
        for (a, b) in o.iter().zip(expect.iter()) {
            assert!(a.distance(*b) < 1e-5, "{a} vs {b}");
        }
    }
}
