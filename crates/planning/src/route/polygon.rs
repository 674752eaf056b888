//! A simple polygon in world (x, y): the roof's outline and the route around it.
//!
//! Vertices run counter-clockwise (the inside on the left of every edge) and
//! the last connects back to the first. Positions along the boundary are arc
//! lengths from vertex 0, counter-clockwise, in `[0, perimeter)`.
//!
//! Simplification is Douglas-Peucker (Douglas and Peucker 1973, "Algorithms
//! for the reduction of the number of points required to represent a
//! digitized line") on the closed ring: split at the leftmost vertex (a corner
//! of the convex hull, so never an artefact) and the vertex farthest from it,
//! and simplify both halves.

use glam::Vec2;

/// A counter-clockwise simple polygon with at least three vertices.
#[derive(Debug, Clone, PartialEq)]
pub struct Polygon {
    vertices: Vec<Vec2>,
}

/// Twice the signed area of a ring (positive counter-clockwise).
fn twice_signed_area(vs: &[Vec2]) -> f32 {
    let n = vs.len();
    (0..n)
        .map(|k| {
            let (a, b) = (vs[k], vs[(k + 1) % n]);
            a.perp_dot(b)
        })
        .sum()
}

/// The point of segment `ab` closest to `p`, and its parameter in `[0, 1]`.
pub(crate) fn closest_on_segment(p: Vec2, a: Vec2, b: Vec2) -> (Vec2, f32) {
    let d = b - a;
    let l2 = d.length_squared();
    let t = if l2 > 0.0 {
        ((p - a).dot(d) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (a + d * t, t)
}

impl Polygon {
    /// A polygon through `vertices` (either winding; stored counter-clockwise).
    /// `None` with fewer than three vertices, a non-finite one, or no area.
    pub fn new(mut vertices: Vec<Vec2>) -> Option<Self> {
        if vertices.len() < 3 || !vertices.iter().all(|v| v.is_finite()) {
            return None;
        }
        let a = twice_signed_area(&vertices);
        if !a.is_finite() || a.abs() <= f32::EPSILON {
            return None;
        }
        if a < 0.0 {
            vertices.reverse();
        }
        Some(Self { vertices })
    }

    /// The vertices, counter-clockwise.
    pub fn vertices(&self) -> &[Vec2] {
        &self.vertices
    }

    /// Edge `k`: from vertex `k` to the next.
    fn edge(&self, k: usize) -> (Vec2, Vec2) {
        let n = self.vertices.len();
        (self.vertices[k % n], self.vertices[(k + 1) % n])
    }

    /// Area (m^2).
    pub fn area(&self) -> f32 {
        0.5 * twice_signed_area(&self.vertices)
    }

    /// Length of the boundary (m).
    pub fn perimeter(&self) -> f32 {
        (0..self.vertices.len())
            .map(|k| {
                let (a, b) = self.edge(k);
                a.distance(b)
            })
            .sum()
    }

    /// Arc length of every vertex from vertex 0 (the first is 0).
    pub fn vertex_arcs(&self) -> Vec<f32> {
        let mut s = 0.0;
        let mut out = Vec::with_capacity(self.vertices.len());
        for k in 0..self.vertices.len() {
            out.push(s);
            let (a, b) = self.edge(k);
            s += a.distance(b);
        }
        out
    }

    /// Whether `p` lies inside (even-odd rule; the boundary may go either way).
    pub fn contains(&self, p: Vec2) -> bool {
        let mut inside = false;
        for k in 0..self.vertices.len() {
            let (a, b) = self.edge(k);
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
                if p.x < x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// Distance from `p` to the boundary (m).
    pub fn boundary_distance(&self, p: Vec2) -> f32 {
        self.project(p).2
    }

    /// Distance from `p` to the polygon's area: 0 inside (m).
    pub fn distance(&self, p: Vec2) -> f32 {
        if self.contains(p) {
            0.0
        } else {
            self.boundary_distance(p)
        }
    }

    /// The boundary point closest to `p`: its arc length, the point, and the
    /// distance to it.
    pub fn project(&self, p: Vec2) -> (f32, Vec2, f32) {
        let arcs = self.vertex_arcs();
        let mut best = (0.0, self.vertices[0], f32::INFINITY);
        for (k, &s0) in arcs.iter().enumerate() {
            let (a, b) = self.edge(k);
            let (q, t) = closest_on_segment(p, a, b);
            let d = p.distance(q);
            if d < best.2 {
                best = (s0 + t * a.distance(b), q, d);
            }
        }
        best
    }

    /// Which edge holds arc length `s` (wrapped), and how far along it.
    fn locate(&self, s: f32) -> (usize, f32) {
        let total = self.perimeter();
        let s = if total > 0.0 {
            s.rem_euclid(total)
        } else {
            0.0
        };
        let arcs = self.vertex_arcs();
        let k = arcs.partition_point(|&a| a <= s).saturating_sub(1);
        (k, s - arcs[k])
    }

    /// The boundary point at arc length `s` (wrapped round).
    pub fn point_at(&self, s: f32) -> Vec2 {
        let (k, along) = self.locate(s);
        let (a, b) = self.edge(k);
        a + (b - a).normalize_or_zero() * along
    }

    /// The unit direction of the counter-clockwise edge at arc length `s`
    /// (the way arc length grows).
    pub fn tangent_at(&self, s: f32) -> Vec2 {
        let (k, _) = self.locate(s);
        let (a, b) = self.edge(k);
        (b - a).normalize_or_zero()
    }

    /// The unit normal pointing into the polygon at arc length `s` (the left
    /// of the counter-clockwise edge there).
    pub fn inward_normal_at(&self, s: f32) -> Vec2 {
        self.tangent_at(s).perp()
    }

    /// The polygon simplified by Douglas-Peucker with `tolerance_m` (see the
    /// module docs); itself when simplification would leave no area.
    pub fn simplified(&self, tolerance_m: f32) -> Self {
        let n = self.vertices.len();
        let first = (0..n)
            .min_by(|&a, &b| self.vertices[a].x.total_cmp(&self.vertices[b].x))
            .unwrap_or(0);
        let ring: Vec<Vec2> = (0..n).map(|k| self.vertices[(first + k) % n]).collect();
        let far = (0..n)
            .max_by(|&a, &b| {
                ring[0]
                    .distance(ring[a])
                    .total_cmp(&ring[0].distance(ring[b]))
            })
            .unwrap_or(0);
        if far == 0 {
            return self.clone();
        }
        let mut closed = ring.clone();
        closed.push(ring[0]);
        let mut keep = vec![false; n + 1];
        keep[0] = true;
        keep[far] = true;
        keep[n] = true;
        douglas_peucker(&closed, 0, far, tolerance_m, &mut keep);
        douglas_peucker(&closed, far, n, tolerance_m, &mut keep);
        let kept: Vec<Vec2> = (0..n).filter(|&k| keep[k]).map(|k| ring[k]).collect();
        Self::new(kept).unwrap_or_else(|| self.clone())
    }
}

/// Marks in `keep` the points of `pts[lo..=hi]` that Douglas-Peucker keeps.
fn douglas_peucker(pts: &[Vec2], lo: usize, hi: usize, tol: f32, keep: &mut [bool]) {
    let mut stack = vec![(lo, hi)];
    while let Some((a, b)) = stack.pop() {
        if b <= a + 1 {
            continue;
        }
        let (pa, pb) = (pts[a], pts[b]);
        let (mut worst, mut worst_d) = (a, -1.0f32);
        for (k, &p) in pts.iter().enumerate().take(b).skip(a + 1) {
            let d = p.distance(closest_on_segment(p, pa, pb).0);
            if d > worst_d {
                (worst, worst_d) = (k, d);
            }
        }
        if worst_d > tol {
            keep[worst] = true;
            stack.push((a, worst));
            stack.push((worst, b));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Polygon {
        Polygon::new(vec![
            Vec2::new(0.0, 0.0),
            Vec2::new(2.0, 0.0),
            Vec2::new(2.0, 2.0),
            Vec2::new(0.0, 2.0),
        ])
        .unwrap()
    }

    #[test]
    fn measures_and_queries() {
        let s = square();
        assert_eq!(s.area(), 4.0);
        assert_eq!(s.perimeter(), 8.0);
        assert!(s.contains(Vec2::new(1.0, 1.0)) && !s.contains(Vec2::new(3.0, 1.0)));
        assert_eq!(s.distance(Vec2::new(1.0, 1.0)), 0.0);
        assert!((s.distance(Vec2::new(5.0, 2.0)) - 3.0).abs() < 1e-6);
        assert!((s.boundary_distance(Vec2::new(1.0, 1.5)) - 0.5).abs() < 1e-6);
        // Counter-clockwise from (0, 0): east along y = 0 first.
        assert_eq!(s.vertices()[0], Vec2::ZERO);
        assert_eq!(s.tangent_at(1.0), Vec2::X);
        assert_eq!(s.tangent_at(3.0), Vec2::Y);
        assert_eq!(s.inward_normal_at(1.0), Vec2::Y);
        assert!((s.point_at(1.5) - Vec2::new(1.5, 0.0)).length() < 1e-6);
        assert!((s.point_at(9.5) - Vec2::new(1.5, 0.0)).length() < 1e-6);
        assert!((s.point_at(-1.0) - Vec2::new(0.0, 1.0)).length() < 1e-6);
        assert!((s.inward_normal_at(1.0) - Vec2::Y).length() < 1e-6);
        let (arc, q, d) = s.project(Vec2::new(3.0, 1.0));
        assert!((arc - 3.0).abs() < 1e-6 && (q - Vec2::new(2.0, 1.0)).length() < 1e-6 && d == 1.0);
        assert!(Polygon::new(vec![Vec2::ZERO, Vec2::X, Vec2::X * 2.0]).is_none());
        // A clockwise ring is stored counter-clockwise.
        let mut cw = s.vertices().to_vec();
        cw.reverse();
        let p = Polygon::new(cw).unwrap();
        assert_eq!(p.area(), 4.0);
        assert!((p.inward_normal_at(p.project(Vec2::new(1.0, -1.0)).0) - Vec2::Y).length() < 1e-6);
        assert!(Polygon::new(vec![Vec2::ZERO, Vec2::X]).is_none());
    }

    #[test]
    fn simplification_removes_the_staircase_and_keeps_corners() {
        // A square's boundary sampled every 0.1 m with 0.04 m of zig-zag.
        let mut pts = Vec::new();
        let corners = [
            Vec2::ZERO,
            Vec2::new(4.0, 0.0),
            Vec2::new(4.0, 4.0),
            Vec2::new(0.0, 4.0),
        ];
        for k in 0..4 {
            let (a, b) = (corners[k], corners[(k + 1) % 4]);
            let normal = (b - a).normalize().perp();
            for t in 0..40 {
                let wiggle = if t % 2 == 0 { 0.0 } else { 0.04 };
                pts.push(a.lerp(b, t as f32 / 40.0) + normal * wiggle);
            }
        }
        let p = Polygon::new(pts).unwrap().simplified(0.1);
        assert_eq!(p.vertices().len(), 4, "{:?}", p.vertices());
        for c in corners {
            assert!(p.vertices().iter().any(|v| v.distance(c) < 0.05), "{c}");
        }
        assert!((p.area() - 16.0).abs() < 0.01);
    }
}
