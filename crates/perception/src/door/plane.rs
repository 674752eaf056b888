//! Robust plane fitting: RANSAC, then least squares on the inliers.
//!
//! RANSAC (Fischler and Bolles 1981, "Random sample consensus: a paradigm
//! for model fitting with applications to image analysis and automated
//! cartography"): draw three points, take the plane through them, count the
//! points within [`RansacConfig::inlier_distance_m`]; keep the plane with the
//! most. The number of draws adapts to the best inlier fraction `w` seen so
//! far, `N = log(1 - p) / log(1 - w^3)` for the confidence `p` (Hartley and
//! Zisserman, "Multiple View Geometry", Sec. 4.7), capped by
//! [`RansacConfig::max_iterations`]. The draws come from a ChaCha8 stream
//! seeded by [`RansacConfig::seed`], so a fit replays bit for bit.
//!
//! The winner is refined by total least squares on its inliers: the plane
//! through their centroid whose normal is the eigenvector of the smallest
//! eigenvalue of their scatter matrix (cyclic Jacobi rotations on the 3x3
//! symmetric matrix, in f64). Inliers are recounted against the refined
//! plane and the fit repeated [`RansacConfig::refine_rounds`] times.

use super::error::DoorError;
use glam::{DMat3, DVec3, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// A plane `normal . p = offset`, `normal` a unit vector.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Plane {
    /// Unit normal.
    pub normal: Vec3,
    /// `normal . p` for every point `p` of the plane (m).
    pub offset: f32,
}

impl Plane {
    /// The plane through three points; `None` when they are (nearly) collinear.
    pub fn through(a: Vec3, b: Vec3, c: Vec3) -> Option<Self> {
        let n = (b - a).cross(c - a);
        let len = n.length();
        let scale = (b - a).length() * (c - a).length();
        if !(len.is_finite() && len > 1e-6 * scale.max(f32::MIN_POSITIVE)) {
            return None;
        }
        let normal = n / len;
        Some(Self {
            normal,
            offset: normal.dot(a),
        })
    }

    /// Signed distance of `p` (positive on the normal's side) (m).
    pub fn signed_distance(&self, p: Vec3) -> f32 {
        self.normal.dot(p) - self.offset
    }

    /// The same plane with the normal reversed.
    pub fn flipped(&self) -> Self {
        Self {
            normal: -self.normal,
            offset: -self.offset,
        }
    }
}

/// RANSAC's settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RansacConfig {
    /// A point within this distance of a plane supports it (m). Stereo at the
    /// front rig's 160 px focal length and 0.12 m baseline has about 5 cm of
    /// depth noise at 3 m for a quarter-pixel disparity error.
    pub inlier_distance_m: f32,
    /// The most draws.
    pub max_iterations: usize,
    /// Probability that one draw of three inliers is among the draws.
    pub confidence: f64,
    /// Least-squares refits on the recounted inliers.
    pub refine_rounds: usize,
    /// Seed of the draws.
    pub seed: u64,
}

impl Default for RansacConfig {
    fn default() -> Self {
        Self {
            inlier_distance_m: 0.06,
            max_iterations: 400,
            confidence: 0.999,
            refine_rounds: 2,
            seed: 0x5eed_d00e,
        }
    }
}

impl RansacConfig {
    /// Checks the ranges.
    pub fn validate(&self) -> Result<(), DoorError> {
        if !(self.inlier_distance_m.is_finite() && self.inlier_distance_m > 0.0) {
            return Err(DoorError::BadConfig(format!(
                "ransac.inlier_distance_m is {}: it must be a finite number > 0",
                self.inlier_distance_m
            )));
        }
        if self.max_iterations == 0 || !(self.confidence > 0.0 && self.confidence < 1.0) {
            return Err(DoorError::BadConfig(format!(
                "ransac needs max_iterations >= 1 and 0 < confidence < 1, got {} and {}",
                self.max_iterations, self.confidence
            )));
        }
        Ok(())
    }
}

/// A fitted plane and how well it fits.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlaneFit {
    /// The plane.
    pub plane: Plane,
    /// Points within the inlier distance of it.
    pub inliers: usize,
    /// Points given.
    pub points: usize,
    /// Root mean square distance of the inliers (m).
    pub rms_m: f32,
    /// RANSAC draws made.
    pub iterations: usize,
}

/// The RANSAC plane of `points`, refined by least squares (see the module
/// docs). Needs at least three points not all on a line.
pub fn fit_plane_ransac(points: &[Vec3], config: &RansacConfig) -> Result<PlaneFit, DoorError> {
    config.validate()?;
    let n = points.len();
    if n < 3 {
        return Err(DoorError::TooFewPoints { found: n, min: 3 });
    }
    let tol = config.inlier_distance_m;
    let count = |p: &Plane| {
        points
            .iter()
            .filter(|&&q| p.signed_distance(q).abs() <= tol)
            .count()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(config.seed);
    let mut best: Option<(Plane, usize)> = None;
    let mut needed = config.max_iterations;
    let mut iterations = 0;
    while iterations < needed.min(config.max_iterations) {
        iterations += 1;
        let a = rng.random_range(0..n);
        let b = rng.random_range(0..n);
        let c = rng.random_range(0..n);
        if a == b || b == c || a == c {
            continue;
        }
        let Some(plane) = Plane::through(points[a], points[b], points[c]) else {
            continue;
        };
        let k = count(&plane);
        if best.is_none_or(|(_, bk)| k > bk) {
            best = Some((plane, k));
            let w = k as f64 / n as f64;
            let miss = 1.0 - w * w * w;
            if miss <= f64::EPSILON {
                needed = iterations;
            } else {
                let want = ((1.0 - config.confidence).ln() / miss.ln()).ceil();
                if want.is_finite() && want >= 0.0 {
                    needed = (want as usize).max(1);
                }
            }
        }
    }
    let (mut plane, mut inliers) = best.ok_or(DoorError::NoPlane {
        inliers: 0,
        points: n,
        distance_m: tol,
        min_fraction: 0.0,
    })?;
    for _ in 0..config.refine_rounds {
        let support: Vec<Vec3> = points
            .iter()
            .copied()
            .filter(|&q| plane.signed_distance(q).abs() <= tol)
            .collect();
        let Some(refined) = fit_plane_least_squares(&support) else {
            break;
        };
        // Keep the side of the RANSAC normal, so callers can orient once.
        let refined = if refined.normal.dot(plane.normal) < 0.0 {
            refined.flipped()
        } else {
            refined
        };
        let k = count(&refined);
        if k < inliers {
            break;
        }
        (plane, inliers) = (refined, k);
    }
    let (sum2, k) = points
        .iter()
        .map(|&q| plane.signed_distance(q))
        .filter(|d| d.abs() <= tol)
        .fold((0.0f64, 0usize), |(s, k), d| {
            (s + f64::from(d) * f64::from(d), k + 1)
        });
    Ok(PlaneFit {
        plane,
        inliers,
        points: n,
        rms_m: if k > 0 {
            (sum2 / k as f64).sqrt() as f32
        } else {
            0.0
        },
        iterations,
    })
}

/// The total-least-squares plane of `points` (through their centroid, the
/// normal of least scatter); `None` for fewer than three or a degenerate set.
pub fn fit_plane_least_squares(points: &[Vec3]) -> Option<Plane> {
    if points.len() < 3 {
        return None;
    }
    let centroid = points.iter().fold(DVec3::ZERO, |a, p| a + p.as_dvec3()) / points.len() as f64;
    let mut s = [[0.0f64; 3]; 3];
    for p in points {
        let d = p.as_dvec3() - centroid;
        let d = [d.x, d.y, d.z];
        for (r, row) in s.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v += d[r] * d[c];
            }
        }
    }
    let (values, vectors) = symmetric_eigen(s);
    let mut order = [0, 1, 2];
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let sorted = order.map(|i| values[i].max(0.0));
    let (k, mid, hi) = (order[0], sorted[1], sorted[2]);
    // Collinear points scatter along one axis only: no plane.
    if hi.is_nan() || hi <= 0.0 || mid <= 1e-9 * hi {
        return None;
    }
    let n = vectors.col(k).normalize();
    if !n.is_finite() {
        return None;
    }
    Some(Plane {
        normal: n.as_vec3(),
        offset: n.dot(centroid) as f32,
    })
}

/// Eigenvalues and eigenvectors (the columns) of a symmetric 3x3 matrix by
/// cyclic Jacobi rotations.
fn symmetric_eigen(m: [[f64; 3]; 3]) -> ([f64; 3], DMat3) {
    let mut a = m;
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    for _sweep in 0..50 {
        let off = a[0][1].abs() + a[0][2].abs() + a[1][2].abs();
        let scale = a[0][0].abs() + a[1][1].abs() + a[2][2].abs();
        if off <= 1e-15 * scale.max(f64::MIN_POSITIVE) {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q].abs() <= f64::MIN_POSITIVE {
                continue;
            }
            let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
            let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
            let t = if theta == 0.0 { 1.0 } else { t };
            let c = 1.0 / (t * t + 1.0).sqrt();
            let s = t * c;
            // a <- J^T a J with the rotation J in the (p, q) plane.
            for row in &mut a {
                let (akp, akq) = (row[p], row[q]);
                row[p] = c * akp - s * akq;
                row[q] = s * akp + c * akq;
            }
            let (row_p, row_q) = (a[p], a[q]);
            a[p] = std::array::from_fn(|k| c * row_p[k] - s * row_q[k]);
            a[q] = std::array::from_fn(|k| s * row_p[k] + c * row_q[k]);
            for row in &mut v {
                let (vkp, vkq) = (row[p], row[q]);
                row[p] = c * vkp - s * vkq;
                row[q] = s * vkp + c * vkq;
            }
        }
    }
    let vectors = DMat3::from_cols(
        DVec3::new(v[0][0], v[1][0], v[2][0]),
        DVec3::new(v[0][1], v[1][1], v[2][1]),
        DVec3::new(v[0][2], v[1][2], v[2][2]),
    );
    ([a[0][0], a[1][1], a[2][2]], vectors)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn jacobi_diagonalises() {
        let m = [[4.0, 1.0, 0.5], [1.0, 3.0, 0.2], [0.5, 0.2, 1.0]];
        let (vals, vecs) = symmetric_eigen(m);
        let a = DMat3::from_cols_array_2d(&m);
        for (k, &value) in vals.iter().enumerate() {
            let v = vecs.col(k);
            assert!((a * v - v * value).length() < 1e-9, "{k}");
            assert!((v.length() - 1.0).abs() < 1e-9);
        }
        assert!(((vals[0] + vals[1] + vals[2]) - 8.0).abs() < 1e-9);
    }

    #[test]
    fn ransac_ignores_outliers_and_replays() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let truth = Plane {
            normal: Vec3::new(0.3, -0.9, 0.1).normalize(),
            offset: 2.0,
        };
        let (u, v) = (
            truth.normal.any_orthonormal_pair().0,
            truth.normal.any_orthonormal_pair().1,
        );
        let mut pts: Vec<Vec3> = (0..800)
            .map(|_| {
                truth.normal * truth.offset
                    + u * rng.random_range(-1.0..1.0)
                    + v * rng.random_range(-1.0..1.0)
                    + truth.normal * rng.random_range(-0.01..0.01)
            })
            .collect();
        for _ in 0..400 {
            pts.push(Vec3::new(
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
            ));
        }
        let fit = fit_plane_ransac(&pts, &RansacConfig::default()).unwrap();
        let n = if fit.plane.normal.dot(truth.normal) < 0.0 {
            fit.plane.flipped()
        } else {
            fit.plane
        };
        assert!(n.normal.angle_between(truth.normal).to_degrees() < 0.5);
        assert!((n.offset - truth.offset).abs() < 0.01);
        assert!(fit.inliers >= 800 && fit.inliers < 900, "{}", fit.inliers);
        assert!(fit.rms_m < 0.02);
        assert_eq!(
            fit,
            fit_plane_ransac(&pts, &RansacConfig::default()).unwrap()
        );
        assert!(matches!(
            fit_plane_ransac(&pts[..2], &RansacConfig::default()),
            Err(DoorError::TooFewPoints { .. })
        ));
        let line: Vec<Vec3> = (0..10).map(|k| Vec3::X * k as f32).collect();
        assert!(fit_plane_least_squares(&line).is_none());
        assert!(fit_plane_ransac(&line, &RansacConfig::default()).is_err());
    }
}
