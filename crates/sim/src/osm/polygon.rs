//! Plane geometry for map polygons, in the local metric frame (metres, f64).
//!
//! Rings are stored open (the closing vertex is not repeated) and, once
//! cleaned, counter-clockwise. Everything here is exact-enough double
//! precision on coordinates of at most a few kilometres, so the tolerances are
//! millimetres.

use glam::DVec2;

/// Two vertices closer than this are the same vertex (m).
pub const SAME_POINT_TOLERANCE_M: f64 = 0.01;

/// Geometric tolerance for "on the line" tests (m).
pub const ON_LINE_TOLERANCE_M: f64 = 1e-6;

/// Signed area by the shoelace formula (m^2): positive when counter-clockwise.
pub fn signed_area(ring: &[DVec2]) -> f64 {
    let n = ring.len();
    if n < 3 {
        return 0.0;
    }
    let mut twice = 0.0;
    for i in 0..n {
        let a = ring[i];
        let b = ring[(i + 1) % n];
        twice += a.perp_dot(b);
    }
    0.5 * twice
}

/// Area centroid of a simple ring (falls back to the vertex mean for a ring of
/// zero area).
pub fn centroid(ring: &[DVec2]) -> DVec2 {
    let n = ring.len();
    if n == 0 {
        return DVec2::ZERO;
    }
    // Shift to the first vertex for precision.
    let o = ring[0];
    let mut acc = DVec2::ZERO;
    let mut twice_area = 0.0;
    for i in 0..n {
        let a = ring[i] - o;
        let b = ring[(i + 1) % n] - o;
        let c = a.perp_dot(b);
        acc += (a + b) * c;
        twice_area += c;
    }
    if twice_area.abs() < 1e-12 {
        let mean: DVec2 = ring.iter().copied().sum::<DVec2>() / n as f64;
        return mean;
    }
    o + acc / (3.0 * twice_area)
}

/// Why a ring could not be cleaned into a simple polygon.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RingDefect {
    /// Fewer than three distinct vertices, or no area.
    Degenerate,
    /// Two non-adjacent edges cross or touch.
    SelfIntersecting,
}

/// Minimum |area| of a ring that is not degenerate (m^2).
pub const DEGENERATE_AREA_M2: f64 = 0.5;

/// Cleans a closed ring into a simple counter-clockwise polygon: drops the
/// repeated closing vertex and consecutive duplicates, then checks it has area
/// and does not cross itself. Vertex order and positions are otherwise kept
/// exactly (the footprint must stay the real one).
pub fn clean_ring(points: &[DVec2]) -> Result<Vec<DVec2>, RingDefect> {
    let mut ring: Vec<DVec2> = Vec::with_capacity(points.len());
    for &p in points {
        if ring
            .last()
            .is_none_or(|&q: &DVec2| q.distance(p) > SAME_POINT_TOLERANCE_M)
        {
            ring.push(p);
        }
    }
    while ring.len() > 1 {
        let (first, last) = (ring[0], ring[ring.len() - 1]);
        if first.distance(last) <= SAME_POINT_TOLERANCE_M {
            ring.pop();
        } else {
            break;
        }
    }
    if ring.len() < 3 {
        return Err(RingDefect::Degenerate);
    }
    if !is_simple(&ring) {
        // A crossing outline that spans no area (all points on a line) is
        // degenerate rather than self-intersecting.
        return Err(
            if signed_area(&convex_hull(&ring)).abs() < DEGENERATE_AREA_M2 {
                RingDefect::Degenerate
            } else {
                RingDefect::SelfIntersecting
            },
        );
    }
    let area = signed_area(&ring);
    if area.abs() < DEGENERATE_AREA_M2 {
        return Err(RingDefect::Degenerate);
    }
    if area < 0.0 {
        ring.reverse();
    }
    Ok(ring)
}

/// Orientation of the triple (a, b, c): > 0 left turn, < 0 right turn.
fn orient(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    (b - a).perp_dot(c - a)
}

fn on_segment(a: DVec2, b: DVec2, p: DVec2) -> bool {
    p.x >= a.x.min(b.x) - ON_LINE_TOLERANCE_M
        && p.x <= a.x.max(b.x) + ON_LINE_TOLERANCE_M
        && p.y >= a.y.min(b.y) - ON_LINE_TOLERANCE_M
        && p.y <= a.y.max(b.y) + ON_LINE_TOLERANCE_M
}

/// Whether the closed segments `ab` and `cd` share a point.
pub fn segments_intersect(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> bool {
    let scale = (b - a).length().max((d - c).length()).max(1.0);
    let eps = ON_LINE_TOLERANCE_M * scale;
    let d1 = orient(c, d, a);
    let d2 = orient(c, d, b);
    let d3 = orient(a, b, c);
    let d4 = orient(a, b, d);
    if ((d1 > eps && d2 < -eps) || (d1 < -eps && d2 > eps))
        && ((d3 > eps && d4 < -eps) || (d3 < -eps && d4 > eps))
    {
        return true;
    }
    (d1.abs() <= eps && on_segment(c, d, a))
        || (d2.abs() <= eps && on_segment(c, d, b))
        || (d3.abs() <= eps && on_segment(a, b, c))
        || (d4.abs() <= eps && on_segment(a, b, d))
}

/// Whether a ring (open, >= 3 vertices) is simple: no two non-adjacent edges
/// share a point. O(n^2), fine for building outlines.
pub fn is_simple(ring: &[DVec2]) -> bool {
    let n = ring.len();
    if n < 3 {
        return false;
    }
    for i in 0..n {
        let (a, b) = (ring[i], ring[(i + 1) % n]);
        for j in (i + 1)..n {
            // Adjacent edges share a vertex by construction.
            if j == i + 1 || (i == 0 && j == n - 1) {
                continue;
            }
            let (c, d) = (ring[j], ring[(j + 1) % n]);
            if segments_intersect(a, b, c, d) {
                return false;
            }
        }
    }
    // Adjacent edges folding back onto each other (a spike) are also not simple.
    for i in 0..n {
        let a = ring[(i + n - 1) % n];
        let b = ring[i];
        let c = ring[(i + 1) % n];
        let u = a - b;
        let v = c - b;
        if u.perp_dot(v).abs() <= ON_LINE_TOLERANCE_M * u.length() * v.length() && u.dot(v) > 0.0 {
            return false;
        }
    }
    true
}

/// Even-odd point-in-polygon test (points on the boundary may go either way).
pub fn contains_point(ring: &[DVec2], p: DVec2) -> bool {
    let n = ring.len();
    let mut inside = false;
    for i in 0..n {
        let a = ring[i];
        let b = ring[(i + 1) % n];
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if p.x < x {
                inside = !inside;
            }
        }
    }
    inside
}

/// Distance from `p` to the segment `ab`, and the closest point on it.
pub fn point_segment(p: DVec2, a: DVec2, b: DVec2) -> (f64, DVec2) {
    let ab = b - a;
    let len2 = ab.length_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let q = a + ab * t;
    (p.distance(q), q)
}

/// Distance from `p` to the boundary of a ring.
pub fn distance_to_boundary(ring: &[DVec2], p: DVec2) -> f64 {
    let n = ring.len();
    (0..n)
        .map(|i| point_segment(p, ring[i], ring[(i + 1) % n]).0)
        .fold(f64::INFINITY, f64::min)
}

/// Distance from `p` to a polygon (0 inside).
pub fn distance_to_polygon(ring: &[DVec2], p: DVec2) -> f64 {
    if contains_point(ring, p) {
        0.0
    } else {
        distance_to_boundary(ring, p)
    }
}

/// Closest pair of points between two polygon boundaries (`(distance, on_a,
/// on_b)`); 0 distance when the polygons overlap or touch.
pub fn closest_points(a: &[DVec2], b: &[DVec2]) -> (f64, DVec2, DVec2) {
    let mut best = (f64::INFINITY, DVec2::ZERO, DVec2::ZERO);
    let (na, nb) = (a.len(), b.len());
    for i in 0..na {
        let (a0, a1) = (a[i], a[(i + 1) % na]);
        for j in 0..nb {
            let (b0, b1) = (b[j], b[(j + 1) % nb]);
            if segments_intersect(a0, a1, b0, b1) {
                return (0.0, a0, a0);
            }
            for (p, seg0, seg1, p_on_a) in [(a0, b0, b1, true), (b0, a0, a1, false)] {
                let (d, q) = point_segment(p, seg0, seg1);
                if d < best.0 {
                    best = if p_on_a { (d, p, q) } else { (d, q, p) };
                }
            }
        }
    }
    if contains_point(a, b[0]) || contains_point(b, a[0]) {
        return (0.0, a[0], a[0]);
    }
    best
}

/// Whether two polygons share any point (boundaries cross or one contains the other).
pub fn polygons_overlap(a: &[DVec2], b: &[DVec2]) -> bool {
    closest_points(a, b).0 <= 0.0
}

/// Convex hull (Andrew's monotone chain), counter-clockwise, no collinear points.
pub fn convex_hull(points: &[DVec2]) -> Vec<DVec2> {
    let mut pts: Vec<DVec2> = points.to_vec();
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup_by(|a, b| a.distance(*b) <= SAME_POINT_TOLERANCE_M);
    if pts.len() < 3 {
        return pts;
    }
    let mut hull: Vec<DVec2> = Vec::with_capacity(pts.len() * 2);
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &DVec2>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in iter {
            while hull.len() >= start + 2
                && orient(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

/// A half-plane `{ x : normal . x <= offset }`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HalfPlane {
    /// Outward unit normal (points out of the kept side).
    pub normal: DVec2,
    /// Offset along the normal.
    pub offset: f64,
}

impl HalfPlane {
    /// The half-plane whose boundary passes through `point` and whose kept side
    /// is opposite to `outward`.
    pub fn through(point: DVec2, outward: DVec2) -> Self {
        let normal = outward.normalize_or_zero();
        Self {
            normal,
            offset: normal.dot(point),
        }
    }

    /// Signed distance of `p` outside the half-plane (negative inside).
    pub fn signed_distance(&self, p: DVec2) -> f64 {
        self.normal.dot(p) - self.offset
    }
}

/// Clips a polygon by a half-plane (Sutherland-Hodgman for one edge). A convex
/// input stays convex; the output may be empty.
pub fn clip_half_plane(poly: &[DVec2], h: HalfPlane) -> Vec<DVec2> {
    let n = poly.len();
    let mut out = Vec::with_capacity(n + 2);
    for i in 0..n {
        let a = poly[i];
        let b = poly[(i + 1) % n];
        let da = h.signed_distance(a);
        let db = h.signed_distance(b);
        if da <= 0.0 {
            out.push(a);
        }
        if (da < 0.0 && db > 0.0) || (da > 0.0 && db < 0.0) {
            let t = da / (da - db);
            out.push(a + (b - a) * t);
        }
    }
    let mut cleaned: Vec<DVec2> = Vec::with_capacity(out.len());
    for p in out {
        if cleaned
            .last()
            .is_none_or(|&q: &DVec2| q.distance(p) > SAME_POINT_TOLERANCE_M)
        {
            cleaned.push(p);
        }
    }
    while cleaned.len() > 1
        && cleaned[0].distance(cleaned[cleaned.len() - 1]) <= SAME_POINT_TOLERANCE_M
    {
        cleaned.pop();
    }
    if cleaned.len() < 3 {
        return Vec::new();
    }
    cleaned
}

/// Intersection of two polygons where `clip` is convex (counter-clockwise).
pub fn clip_convex(subject: &[DVec2], clip: &[DVec2]) -> Vec<DVec2> {
    let n = clip.len();
    let mut out = subject.to_vec();
    for i in 0..n {
        if out.is_empty() {
            break;
        }
        let a = clip[i];
        let b = clip[(i + 1) % n];
        let edge = b - a;
        // Outward normal of a CCW edge is (dy, -dx).
        let outward = DVec2::new(edge.y, -edge.x);
        out = clip_half_plane(&out, HalfPlane::through(a, outward));
    }
    out
}

/// The rectangle `[min, max]` in the frame (origin, u, v) as a CCW ring.
pub fn frame_rect(origin: DVec2, u: DVec2, v: DVec2, min: DVec2, max: DVec2) -> Vec<DVec2> {
    let at = |s: f64, t: f64| origin + u * s + v * t;
    let ring = vec![
        at(min.x, min.y),
        at(max.x, min.y),
        at(max.x, max.y),
        at(min.x, max.y),
    ];
    if signed_area(&ring) < 0.0 {
        ring.into_iter().rev().collect()
    } else {
        ring
    }
}

/// A quad covering the segment `ab` widened by `half_width` to each side (CCW).
pub fn segment_quad(a: DVec2, b: DVec2, half_width: f64) -> Vec<DVec2> {
    let dir = (b - a).normalize_or_zero();
    let side = dir.perp() * half_width;
    vec![a - side, b - side, b + side, a + side]
}

/// A regular polygon approximating a disc (CCW).
pub fn disc(center: DVec2, radius: f64, sides: usize) -> Vec<DVec2> {
    (0..sides)
        .map(|k| {
            let t = std::f64::consts::TAU * k as f64 / sides as f64;
            center + DVec2::new(t.cos(), t.sin()) * radius
        })
        .collect()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn square(s: f64) -> Vec<DVec2> {
        vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(s, 0.0),
            DVec2::new(s, s),
            DVec2::new(0.0, s),
        ]
    }

    #[test]
    fn area_and_centroid_of_square() {
        let sq = square(2.0);
        assert!((signed_area(&sq) - 4.0).abs() < 1e-12);
        assert!(centroid(&sq).distance(DVec2::new(1.0, 1.0)) < 1e-12);
        let cw: Vec<_> = sq.iter().rev().copied().collect();
        assert!((signed_area(&cw) + 4.0).abs() < 1e-12);
    }

    #[test]
    fn clean_ring_orients_and_rejects_defects() {
        let mut closed = square(5.0);
        closed.reverse();
        closed.push(closed[0]);
        let ring = clean_ring(&closed).unwrap();
        assert_eq!(ring.len(), 4);
        assert!(signed_area(&ring) > 0.0);
        let bowtie = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(4.0, 4.0),
            DVec2::new(4.0, 0.0),
            DVec2::new(0.0, 4.0),
        ];
        assert_eq!(clean_ring(&bowtie), Err(RingDefect::SelfIntersecting));
        let line = vec![DVec2::ZERO, DVec2::X, DVec2::X * 2.0];
        assert_eq!(clean_ring(&line), Err(RingDefect::Degenerate));
        assert_eq!(
            clean_ring(&[DVec2::ZERO, DVec2::X]),
            Err(RingDefect::Degenerate)
        );
    }

    #[test]
    fn half_plane_clip_halves_square() {
        let sq = square(2.0);
        let h = HalfPlane::through(DVec2::new(1.0, 0.0), DVec2::X);
        let left = clip_half_plane(&sq, h);
        assert!((signed_area(&left) - 2.0).abs() < 1e-9);
        let far = HalfPlane::through(DVec2::new(-1.0, 0.0), DVec2::X);
        assert!(clip_half_plane(&sq, far).is_empty());
    }

    #[test]
    fn hull_and_distances() {
        let pts = vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(1.0, 0.5),
            DVec2::new(2.0, 0.0),
            DVec2::new(2.0, 2.0),
            DVec2::new(0.0, 2.0),
        ];
        let hull = convex_hull(&pts);
        assert_eq!(hull.len(), 4);
        assert!((signed_area(&hull) - 4.0).abs() < 1e-12);
        let a = square(1.0);
        let b: Vec<_> = square(1.0)
            .iter()
            .map(|p| *p + DVec2::new(3.0, 0.0))
            .collect();
        let (d, pa, pb) = closest_points(&a, &b);
        assert!((d - 2.0).abs() < 1e-12);
        assert!((pa.x - 1.0).abs() < 1e-12 && (pb.x - 3.0).abs() < 1e-12);
        assert!(contains_point(&a, DVec2::new(0.5, 0.5)));
        assert!(!contains_point(&a, DVec2::new(1.5, 0.5)));
        assert!((distance_to_polygon(&a, DVec2::new(1.5, 0.5)) - 0.5).abs() < 1e-12);
        let inner: Vec<_> = square(0.2).iter().map(|p| *p + DVec2::splat(0.4)).collect();
        assert!(polygons_overlap(&a, &inner));
        assert!(!polygons_overlap(&a, &b));
    }

    #[test]
    fn segment_intersection_cases() {
        let (a, b) = (DVec2::new(0.0, 0.0), DVec2::new(2.0, 2.0));
        assert!(segments_intersect(
            a,
            b,
            DVec2::new(0.0, 2.0),
            DVec2::new(2.0, 0.0)
        ));
        assert!(!segments_intersect(
            a,
            b,
            DVec2::new(3.0, 0.0),
            DVec2::new(4.0, 0.0)
        ));
        // Touching at an endpoint counts.
        assert!(segments_intersect(a, b, b, DVec2::new(3.0, 0.0)));
    }
}
