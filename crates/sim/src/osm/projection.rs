//! The local metric frame: a local equirectangular projection of WGS84 around
//! the extract's centre.
//!
//! With the centre `(phi0, lambda0)` and the WGS84 radii of curvature at
//! `phi0`,
//!
//! ```text
//!   M(phi0) = a (1 - e^2) / (1 - e^2 sin^2 phi0)^(3/2)   (meridian)
//!   N(phi0) = a / (1 - e^2 sin^2 phi0)^(1/2)             (prime vertical)
//!   x_east  = N(phi0) cos(phi0) (lambda - lambda0)
//!   y_north = M(phi0) (phi - phi0)
//! ```
//!
//! (angles in radians). The frame is east-north-up, like the simulator's world
//! frame. Its error comes from holding the scale at `phi0` fixed: the true east
//! scale at latitude `phi` is `N(phi) cos(phi)`, so distances east are off by
//! the relative amount `~ tan(phi0) (phi - phi0)`. For the test extract
//! (60.53 N, +-0.01 deg = +-1.1 km north-south) that is at most
//! `1.77 * 1.75e-4 = 3.1e-4`, i.e. up to 0.35 m of absolute east offset at the
//! extract's northern and southern edges, and 3 mm over a 10 m house. The
//! north scale error (the change of `M` with latitude) is ~1e-5, negligible.
//! A scene is a neighborhood of ~120 m, whose internal distortion is below
//! 4 cm: well under the renderer's pixel. For extracts larger than ~20 km a UTM
//! projection would be the better choice; the reader does not refuse them but
//! the error grows linearly with the north-south distance from the centre.

use glam::DVec2;

/// WGS84 semi-major axis (m).
pub const WGS84_A_M: f64 = 6_378_137.0;
/// WGS84 first eccentricity squared.
pub const WGS84_E2: f64 = 6.694_379_990_141_3e-3;

/// A local equirectangular frame around a centre point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LocalFrame {
    /// Centre latitude (deg).
    pub lat0_deg: f64,
    /// Centre longitude (deg).
    pub lon0_deg: f64,
    /// Metres per radian of longitude at the centre, `N cos(phi0)`.
    east_m_per_rad: f64,
    /// Metres per radian of latitude at the centre, `M`.
    north_m_per_rad: f64,
}

impl LocalFrame {
    /// The frame centred on `(lat0_deg, lon0_deg)`.
    pub fn new(lat0_deg: f64, lon0_deg: f64) -> Self {
        let phi0 = lat0_deg.to_radians();
        let s2 = phi0.sin() * phi0.sin();
        let w = 1.0 - WGS84_E2 * s2;
        let n = WGS84_A_M / w.sqrt();
        let m = WGS84_A_M * (1.0 - WGS84_E2) / (w * w.sqrt());
        Self {
            lat0_deg,
            lon0_deg,
            east_m_per_rad: n * phi0.cos(),
            north_m_per_rad: m,
        }
    }

    /// Projects a WGS84 point (deg) to east/north metres from the centre.
    pub fn project(&self, lat_deg: f64, lon_deg: f64) -> DVec2 {
        DVec2::new(
            (lon_deg - self.lon0_deg).to_radians() * self.east_m_per_rad,
            (lat_deg - self.lat0_deg).to_radians() * self.north_m_per_rad,
        )
    }

    /// The inverse of [`LocalFrame::project`]: `(lat_deg, lon_deg)`.
    pub fn unproject(&self, p: DVec2) -> (f64, f64) {
        (
            self.lat0_deg + (p.y / self.north_m_per_rad).to_degrees(),
            self.lon0_deg + (p.x / self.east_m_per_rad).to_degrees(),
        )
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_scale() {
        let f = LocalFrame::new(60.53, 26.95);
        let p = f.project(60.531, 26.951);
        let (lat, lon) = f.unproject(p);
        assert!((lat - 60.531).abs() < 1e-12 && (lon - 26.951).abs() < 1e-12);
        // One millidegree of latitude at 60.5 N is about 111.4 m; of longitude
        // about 54.9 m (textbook values for WGS84).
        assert!((p.y - 111.4).abs() < 0.2, "north {}", p.y);
        assert!((p.x - 54.9).abs() < 0.2, "east {}", p.x);
        assert_eq!(f.project(60.53, 26.95), DVec2::ZERO);
    }

    #[test]
    fn error_bound_matches_documentation() {
        // Compare the fixed-scale east distance with the scale at the point's
        // own latitude, 0.01 deg north of the centre.
        let f = LocalFrame::new(60.53, 26.95);
        let g = LocalFrame::new(60.54, 26.95);
        let here = f.project(60.54, 26.96).x - f.project(60.54, 26.95).x;
        let true_local = g.project(60.54, 26.96).x;
        let rel = (here - true_local).abs() / true_local;
        assert!(rel < 3.2e-4 && rel > 2.9e-4, "relative error {rel}");
    }
}
