//! Distances of the swept-sphere check.

use super::CLOSEST_APPROACH_ITERATIONS;
use glam::Vec3;

/// Distance from `p` to the segment `a`-`b` (to `a` if the two coincide,
/// where the projection below is NaN).
pub(super) fn point_segment_distance(p: Vec3, a: Vec3, b: Vec3) -> f32 {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
    let t = if t.is_nan() { 0.0 } else { t };
    (a + ab * t - p).length()
}

/// Distance from `p` to the box of centre `c` and half extents `half`.
pub(super) fn point_box_distance(p: Vec3, c: Vec3, half: Vec3) -> f32 {
    ((p - c).abs() - half).max(Vec3::ZERO).length()
}

/// Distance from the segment `a`-`b` to a box: the distance to a box is
/// convex along a line, so a ternary search over the segment finds it.
pub(super) fn segment_box_distance(a: Vec3, b: Vec3, c: Vec3, half: Vec3) -> f32 {
    let f = |t: f32| point_box_distance(a + (b - a) * t, c, half);
    let (mut lo, mut hi) = (0.0f32, 1.0f32);
    for _ in 0..CLOSEST_APPROACH_ITERATIONS {
        let m1 = lo + (hi - lo) / 3.0;
        let m2 = hi - (hi - lo) / 3.0;
        if f(m1) <= f(m2) {
            hi = m2;
        } else {
            lo = m1;
        }
    }
    f(0.5 * (lo + hi)).min(f(0.0)).min(f(1.0))
}
