//! Analytic ray intersection, surface normals, bounding boxes and point
//! distances for the solid [`Shape`]s of a [`crate::geometry::WorldGeometry`].
//!
//! Shapes are compiled once into [`Compiled`] form (precomputed edges, yaw
//! sines, inverse radii) so that the per-ray work is a handful of flops:
//! Möller-Trumbore for triangles, a slab test in the box's own frame for yawed
//! cuboids, a quadratic in xy plus caps for upright cylinders, and a unit
//! sphere test in scaled space for axis-aligned ellipsoids.

use crate::geometry::Shape;
use glam::{Vec2, Vec3};

/// Hits closer than this to the ray origin are ignored (self-intersection guard).
pub const T_EPSILON_M: f32 = 1e-4;

/// Iterations of the bisection for the exact point-ellipsoid distance.
const ELLIPSOID_BISECTION_STEPS: u32 = 48;

/// Smallest accepted size of a shape dimension (m); smaller ones are clamped.
const MIN_DIMENSION_M: f32 = 1e-5;

/// A shape ready for fast queries.
#[derive(Debug, Clone, Copy)]
pub enum Compiled {
    /// Triangle `v0, v0 + e1, v0 + e2` with unit normal `n` (`e1 x e2`).
    Triangle {
        /// First vertex.
        v0: Vec3,
        /// Edge to the second vertex.
        e1: Vec3,
        /// Edge to the third vertex.
        e2: Vec3,
        /// Unit normal.
        n: Vec3,
    },
    /// Box rotated by a yaw about z.
    Cuboid {
        /// Centre.
        center: Vec3,
        /// Half sizes along the box's axes.
        half: Vec3,
        /// cos(yaw).
        cos: f32,
        /// sin(yaw).
        sin: f32,
    },
    /// Upright cylinder.
    Cylinder {
        /// Axis position in xy.
        axis: Vec2,
        /// Bottom z.
        z0: f32,
        /// Top z.
        z1: f32,
        /// Radius.
        radius: f32,
    },
    /// Axis-aligned ellipsoid.
    Ellipsoid {
        /// Centre.
        center: Vec3,
        /// Semi-axes.
        radii: Vec3,
        /// 1 / semi-axes.
        inv_radii: Vec3,
    },
}

impl Compiled {
    /// Compiles a shape; `None` if it has non-finite coordinates or is a
    /// degenerate (zero-area) triangle. Negative sizes are taken by magnitude.
    pub fn new(shape: &Shape) -> Option<Compiled> {
        let c = match *shape {
            Shape::Triangle { v } => {
                let e1 = v[1] - v[0];
                let e2 = v[2] - v[0];
                let n = e1.cross(e2);
                let len = n.length();
                if len.is_nan() || len <= 1e-9 {
                    return None;
                }
                Compiled::Triangle {
                    v0: v[0],
                    e1,
                    e2,
                    n: n / len,
                }
            }
            Shape::Cuboid {
                center,
                half_extents,
                yaw,
            } => {
                let (sin, cos) = yaw.sin_cos();
                Compiled::Cuboid {
                    center,
                    half: half_extents.abs().max(Vec3::splat(MIN_DIMENSION_M)),
                    cos,
                    sin,
                }
            }
            Shape::Cylinder {
                base,
                radius,
                height,
            } => {
                let z_top = base.z + height;
                Compiled::Cylinder {
                    axis: base.truncate(),
                    z0: base.z.min(z_top),
                    z1: base.z.max(z_top),
                    radius: radius.abs().max(MIN_DIMENSION_M),
                }
            }
            Shape::Ellipsoid { center, radii } => {
                let radii = radii.abs().max(Vec3::splat(MIN_DIMENSION_M));
                Compiled::Ellipsoid {
                    center,
                    radii,
                    inv_radii: radii.recip(),
                }
            }
        };
        let (lo, hi) = c.aabb();
        (lo.is_finite() && hi.is_finite()).then_some(c)
    }

    /// Axis-aligned bounding box `(mins, maxs)`.
    pub fn aabb(&self) -> (Vec3, Vec3) {
        match *self {
            Compiled::Triangle { v0, e1, e2, .. } => {
                let (a, b) = (v0 + e1, v0 + e2);
                (v0.min(a).min(b), v0.max(a).max(b))
            }
            Compiled::Cuboid {
                center,
                half,
                cos,
                sin,
            } => {
                let ext = Vec3::new(
                    cos.abs() * half.x + sin.abs() * half.y,
                    sin.abs() * half.x + cos.abs() * half.y,
                    half.z,
                );
                (center - ext, center + ext)
            }
            Compiled::Cylinder {
                axis,
                z0,
                z1,
                radius,
            } => (
                Vec3::new(axis.x - radius, axis.y - radius, z0),
                Vec3::new(axis.x + radius, axis.y + radius, z1),
            ),
            Compiled::Ellipsoid { center, radii, .. } => (center - radii, center + radii),
        }
    }

    /// World -> box frame for cuboids (rotation by -yaw about the centre).
    #[inline(always)]
    fn to_box(center: Vec3, cos: f32, sin: f32, p: Vec3) -> Vec3 {
        let d = p - center;
        Vec3::new(cos * d.x + sin * d.y, -sin * d.x + cos * d.y, d.z)
    }

    /// Rotates a direction into the box frame.
    #[inline(always)]
    fn dir_to_box(cos: f32, sin: f32, d: Vec3) -> Vec3 {
        Vec3::new(cos * d.x + sin * d.y, -sin * d.x + cos * d.y, d.z)
    }

    /// The parameter interval `(t_in, t_out)` where the ray `o + t d` is inside
    /// the solid (for triangles `t_in == t_out`), or `None` if it misses.
    #[inline]
    pub fn span(&self, o: Vec3, d: Vec3) -> Option<(f32, f32)> {
        match *self {
            Compiled::Triangle { v0, e1, e2, .. } => {
                let p = d.cross(e2);
                let det = e1.dot(p);
                if det.abs() < 1e-12 {
                    return None;
                }
                let inv = 1.0 / det;
                let s = o - v0;
                let u = s.dot(p) * inv;
                if !(0.0..=1.0).contains(&u) {
                    return None;
                }
                let q = s.cross(e1);
                let v = d.dot(q) * inv;
                if v < 0.0 || u + v > 1.0 {
                    return None;
                }
                let t = e2.dot(q) * inv;
                Some((t, t))
            }
            Compiled::Cuboid {
                center,
                half,
                cos,
                sin,
            } => {
                let lo = Self::to_box(center, cos, sin, o);
                let ld = Self::dir_to_box(cos, sin, d);
                let inv = ld.recip();
                let t1 = (-half - lo) * inv;
                let t2 = (half - lo) * inv;
                let tn = t1.min(t2).max_element();
                let tf = t1.max(t2).min_element();
                (tn <= tf && !tn.is_nan() && !tf.is_nan()).then_some((tn, tf))
            }
            Compiled::Cylinder {
                axis,
                z0,
                z1,
                radius,
            } => {
                // Slab in z.
                let (mut tn, mut tf) = if d.z.abs() < 1e-12 {
                    if o.z < z0 || o.z > z1 {
                        return None;
                    }
                    (f32::NEG_INFINITY, f32::INFINITY)
                } else {
                    let a = (z0 - o.z) / d.z;
                    let b = (z1 - o.z) / d.z;
                    (a.min(b), a.max(b))
                };
                // Infinite cylinder in xy.
                let oc = o.truncate() - axis;
                let dxy = d.truncate();
                let a = dxy.length_squared();
                let c = oc.length_squared() - radius * radius;
                if a < 1e-12 {
                    if c > 0.0 {
                        return None;
                    }
                } else {
                    let b = oc.dot(dxy);
                    let disc = b * b - a * c;
                    if disc < 0.0 {
                        return None;
                    }
                    let sq = disc.sqrt();
                    tn = tn.max((-b - sq) / a);
                    tf = tf.min((-b + sq) / a);
                }
                (tn <= tf).then_some((tn, tf))
            }
            Compiled::Ellipsoid {
                center, inv_radii, ..
            } => {
                let lo = (o - center) * inv_radii;
                let ld = d * inv_radii;
                let a = ld.length_squared();
                let b = lo.dot(ld);
                let c = lo.length_squared() - 1.0;
                let disc = b * b - a * c;
                if disc < 0.0 || a < 1e-20 {
                    return None;
                }
                let sq = disc.sqrt();
                Some(((-b - sq) / a, (-b + sq) / a))
            }
        }
    }

    /// First surface crossing of the ray strictly inside `(t_min, t_max)`:
    /// the entry point, or the exit point when the origin is inside.
    #[inline]
    pub fn intersect(&self, o: Vec3, d: Vec3, t_min: f32, t_max: f32) -> Option<f32> {
        let (tn, tf) = self.span(o, d)?;
        let t = if tn > t_min { tn } else { tf };
        (t > t_min && t < t_max).then_some(t)
    }

    /// Outward unit normal at a surface point (for triangles the `e1 x e2` side).
    pub fn normal_at(&self, p: Vec3) -> Vec3 {
        match *self {
            Compiled::Triangle { n, .. } => n,
            Compiled::Cuboid {
                center,
                half,
                cos,
                sin,
            } => {
                let q = Self::to_box(center, cos, sin, p) / half;
                let a = q.abs();
                let local = if a.x >= a.y && a.x >= a.z {
                    Vec3::new(q.x.signum(), 0.0, 0.0)
                } else if a.y >= a.z {
                    Vec3::new(0.0, q.y.signum(), 0.0)
                } else {
                    Vec3::new(0.0, 0.0, q.z.signum())
                };
                Vec3::new(
                    cos * local.x - sin * local.y,
                    sin * local.x + cos * local.y,
                    local.z,
                )
            }
            Compiled::Cylinder {
                axis,
                z0,
                z1,
                radius,
            } => {
                let r = p.truncate() - axis;
                let side_gap = (radius - r.length()).abs();
                let cap_gap = (p.z - z1).abs().min((p.z - z0).abs());
                if cap_gap < side_gap {
                    if (p.z - z1).abs() < (p.z - z0).abs() {
                        Vec3::Z
                    } else {
                        -Vec3::Z
                    }
                } else {
                    r.normalize_or_zero().extend(0.0)
                }
            }
            Compiled::Ellipsoid {
                center, inv_radii, ..
            } => ((p - center) * inv_radii * inv_radii).normalize_or(Vec3::Z),
        }
    }

    /// Euclidean distance from `p` to the solid (0 inside; triangles are thin).
    pub fn distance(&self, p: Vec3) -> f32 {
        match *self {
            Compiled::Triangle { v0, e1, e2, .. } => {
                (closest_point_on_triangle(p, v0, v0 + e1, v0 + e2) - p).length()
            }
            Compiled::Cuboid {
                center,
                half,
                cos,
                sin,
            } => {
                let q = Self::to_box(center, cos, sin, p);
                (q.abs() - half).max(Vec3::ZERO).length()
            }
            Compiled::Cylinder {
                axis,
                z0,
                z1,
                radius,
            } => {
                let dr = ((p.truncate() - axis).length() - radius).max(0.0);
                let dz = (z0 - p.z).max(p.z - z1).max(0.0);
                dr.hypot(dz)
            }
            Compiled::Ellipsoid { center, radii, .. } => {
                point_ellipsoid_distance(p - center, radii)
            }
        }
    }
}

/// Closest point of triangle `abc` to `p` (Voronoi-region case analysis).
pub fn closest_point_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        return a + ab * (d1 / (d1 - d3));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        return a + ac * (d2 / (d2 - d6));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    let denom = 1.0 / (va + vb + vc);
    a + ab * (vb * denom) + ac * (vc * denom)
}

/// Exact distance from `q` (relative to the centre) to the solid ellipsoid
/// with semi-axes `radii`: the closest surface point is
/// `x_i = r_i^2 q_i / (r_i^2 + t)` where `t > 0` solves
/// `sum (r_i q_i / (r_i^2 + t))^2 = 1`, found by bisection (the left side
/// falls monotonically in `t`).
pub fn point_ellipsoid_distance(q: Vec3, radii: Vec3) -> f32 {
    let k2 = (q / radii).length_squared();
    if k2 <= 1.0 {
        return 0.0;
    }
    let r2 = radii * radii;
    let f = |t: f32| ((radii * q) / (r2 + Vec3::splat(t))).length_squared() - 1.0;
    let mut lo = 0.0f32;
    let mut hi = radii.max_element() * q.length();
    for _ in 0..ELLIPSOID_BISECTION_STEPS {
        let mid = 0.5 * (lo + hi);
        if f(mid) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let t = 0.5 * (lo + hi);
    let x = r2 * q / (r2 + Vec3::splat(t));
    (x - q).length()
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    fn close(a: f32, b: f32, tol: f32) -> bool {
        (a - b).abs() <= tol
    }

    #[test]
    fn triangle_hit_and_miss() {
        let t = Compiled::new(&Shape::Triangle {
            v: [
                Vec3::new(0.0, 0.0, 2.0),
                Vec3::new(4.0, 0.0, 2.0),
                Vec3::new(0.0, 4.0, 2.0),
            ],
        })
        .unwrap();
        let hit = t.intersect(Vec3::new(1.0, 1.0, 10.0), -Vec3::Z, 0.0, 100.0);
        assert!(close(hit.unwrap(), 8.0, 1e-5));
        assert!(
            t.intersect(Vec3::new(3.0, 3.0, 10.0), -Vec3::Z, 0.0, 100.0)
                .is_none()
        );
        // Both sides are visible.
        let up = t.intersect(Vec3::new(1.0, 1.0, -1.0), Vec3::Z, 0.0, 100.0);
        assert!(close(up.unwrap(), 3.0, 1e-5));
        assert!(close(t.distance(Vec3::new(1.0, 1.0, 5.0)), 3.0, 1e-5));
        // Nearest is the hypotenuse edge midpoint region.
        let d = t.distance(Vec3::new(3.0, 3.0, 2.0));
        assert!(close(d, (2.0f32).sqrt(), 1e-5));
    }

    #[test]
    fn yawed_cuboid_matches_its_rotated_extent() {
        let b = Compiled::new(&Shape::Cuboid {
            center: Vec3::new(10.0, 0.0, 1.0),
            half_extents: Vec3::new(2.0, 1.0, 1.0),
            yaw: std::f32::consts::FRAC_PI_2,
        })
        .unwrap();
        // Rotated 90 deg: extends +-1 in x, +-2 in y.
        let (lo, hi) = b.aabb();
        assert!((lo - Vec3::new(9.0, -2.0, 0.0)).length() < 1e-5);
        assert!((hi - Vec3::new(11.0, 2.0, 2.0)).length() < 1e-5);
        let t = b
            .intersect(Vec3::new(0.0, 1.5, 1.0), Vec3::X, 0.0, 100.0)
            .unwrap();
        assert!(close(t, 9.0, 1e-5));
        let n = b.normal_at(Vec3::new(9.0, 1.5, 1.0));
        assert!((n + Vec3::X).length() < 1e-5);
        // Inside: the exit is reported.
        let t = b
            .intersect(Vec3::new(10.0, 0.0, 1.0), Vec3::Y, 0.0, 100.0)
            .unwrap();
        assert!(close(t, 2.0, 1e-5));
        assert!(close(b.distance(Vec3::new(10.0, 5.0, 1.0)), 3.0, 1e-5));
        assert_eq!(b.distance(Vec3::new(10.0, 0.5, 1.0)), 0.0);
    }

    #[test]
    fn cylinder_side_and_cap() {
        let c = Compiled::new(&Shape::Cylinder {
            base: Vec3::new(0.0, 0.0, 0.0),
            radius: 0.5,
            height: 3.0,
        })
        .unwrap();
        let t = c
            .intersect(Vec3::new(-5.0, 0.0, 1.0), Vec3::X, 0.0, 100.0)
            .unwrap();
        assert!(close(t, 4.5, 1e-5));
        let t = c
            .intersect(Vec3::new(0.1, 0.1, 10.0), -Vec3::Z, 0.0, 100.0)
            .unwrap();
        assert!(close(t, 7.0, 1e-5));
        assert!((c.normal_at(Vec3::new(0.1, 0.1, 3.0)) - Vec3::Z).length() < 1e-6);
        assert!(close(
            c.distance(Vec3::new(3.5, 0.0, 4.0)),
            10f32.sqrt(),
            1e-5
        ));
        assert!(
            c.intersect(Vec3::new(0.6, 0.0, 10.0), -Vec3::Z, 0.0, 100.0)
                .is_none()
        );
    }

    #[test]
    fn ellipsoid_hits_and_exact_distance() {
        let e = Compiled::new(&Shape::Ellipsoid {
            center: Vec3::new(0.0, 0.0, 5.0),
            radii: Vec3::new(3.0, 2.0, 1.0),
        })
        .unwrap();
        let t = e
            .intersect(Vec3::new(0.0, 0.0, 20.0), -Vec3::Z, 0.0, 100.0)
            .unwrap();
        assert!(close(t, 14.0, 1e-4));
        let t = e
            .intersect(Vec3::new(-10.0, 0.0, 5.0), Vec3::X, 0.0, 100.0)
            .unwrap();
        assert!(close(t, 7.0, 1e-4));
        // Along an axis the distance is exact and easy.
        assert!(close(e.distance(Vec3::new(0.0, 0.0, 9.0)), 3.0, 1e-4));
        assert!(close(e.distance(Vec3::new(5.0, 0.0, 5.0)), 2.0, 1e-4));
        assert_eq!(e.distance(Vec3::new(1.0, 0.5, 5.2)), 0.0);
        // Off-axis: the distance lies between the inner and outer bounds
        // (k - 1) r_min <= d <= |q| (1 - 1/k).
        let q = Vec3::new(2.5, 2.0, 1.5);
        let k = (q / Vec3::new(3.0, 2.0, 1.0)).length();
        let d = e.distance(Vec3::new(0.0, 0.0, 5.0) + q);
        assert!(d >= (k - 1.0) * 1.0 - 1e-4 && d <= q.length() * (1.0 - 1.0 / k) + 1e-4);
        // And no sampled surface point is nearer.
        let mut best = f32::INFINITY;
        for i in 0..200 {
            for j in 0..100 {
                let th = i as f32 / 200.0 * std::f32::consts::TAU;
                let ph = j as f32 / 99.0 * std::f32::consts::PI;
                let s = Vec3::new(
                    3.0 * ph.sin() * th.cos(),
                    2.0 * ph.sin() * th.sin(),
                    ph.cos(),
                );
                best = best.min((s - q).length());
            }
        }
        assert!(d <= best + 1e-4 && d > best - 0.02, "{d} vs sampled {best}");
    }

    #[test]
    fn degenerate_shapes_are_rejected() {
        assert!(
            Compiled::new(&Shape::Triangle {
                v: [Vec3::ZERO, Vec3::X, Vec3::X * 2.0]
            })
            .is_none()
        );
        assert!(
            Compiled::new(&Shape::Ellipsoid {
                center: Vec3::new(f32::NAN, 0.0, 0.0),
                radii: Vec3::ONE
            })
            .is_none()
        );
    }
}
