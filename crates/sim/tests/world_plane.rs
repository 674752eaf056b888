//! Property tests of the plane geometry under the scene queries, against
//! slow, obviously-correct references for oriented rectangles.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use doorstep_sim::world::plane::{
    dist_point_polygon, is_simple, offset_polygon, point_in_polygon, polygons_overlap,
    rect_corners, signed_area,
};
use glam::Vec2;
use proptest::prelude::*;

#[derive(Debug, Clone, Copy)]
struct Rect {
    c: Vec2,
    angle: f32,
    hu: f32,
    hv: f32,
}

impl Rect {
    fn axes(&self) -> (Vec2, Vec2) {
        let u = Vec2::from_angle(self.angle);
        (u, u.perp())
    }
    fn poly(&self) -> Vec<Vec2> {
        let (u, v) = self.axes();
        rect_corners(self.c, u, v, self.hu, self.hv)
    }
    /// Reference distance: in the rectangle's own frame.
    fn dist(&self, p: Vec2) -> f32 {
        let (u, v) = self.axes();
        let d = p - self.c;
        let q = Vec2::new(d.dot(u).abs() - self.hu, d.dot(v).abs() - self.hv);
        q.max(Vec2::ZERO).length()
    }
    /// Signed gap along the best separating axis (> 0 apart, < 0 overlapping).
    fn sat_gap(&self, o: &Rect) -> f32 {
        let (a, b) = (self.poly(), o.poly());
        let (u1, v1) = self.axes();
        let (u2, v2) = o.axes();
        [u1, v1, u2, v2]
            .iter()
            .map(|ax| {
                let (lo_a, hi_a) = a.iter().fold((f32::MAX, f32::MIN), |(l, h), p| {
                    (l.min(p.dot(*ax)), h.max(p.dot(*ax)))
                });
                let (lo_b, hi_b) = b.iter().fold((f32::MAX, f32::MIN), |(l, h), p| {
                    (l.min(p.dot(*ax)), h.max(p.dot(*ax)))
                });
                (lo_b - hi_a).max(lo_a - hi_b)
            })
            .fold(f32::MIN, f32::max)
    }
}

fn rect() -> impl Strategy<Value = Rect> {
    (
        -20.0f32..20.0,
        -20.0f32..20.0,
        0.0f32..6.3,
        0.3f32..8.0,
        0.3f32..8.0,
    )
        .prop_map(|(x, y, angle, hu, hv)| Rect {
            c: Vec2::new(x, y),
            angle,
            hu,
            hv,
        })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn polygon_distance_matches_the_rectangle_formula(r in rect(), x in -30.0f32..30.0, y in -30.0f32..30.0) {
        let p = Vec2::new(x, y);
        let poly = r.poly();
        prop_assert!(signed_area(&poly) > 0.0 && is_simple(&poly));
        let want = r.dist(p);
        let got = dist_point_polygon(p, &poly);
        prop_assert!((want - got).abs() < 1e-3, "want {want} got {got}");
        if want > 1e-3 {
            prop_assert!(!point_in_polygon(p, &poly));
        }
    }

    #[test]
    fn offset_of_a_rectangle_is_the_grown_rectangle(r in rect(), d in 0.0f32..2.0) {
        let grown = Rect { hu: r.hu + d, hv: r.hv + d, ..r };
        let got = offset_polygon(&r.poly(), d);
        prop_assert!((signed_area(&got) - signed_area(&grown.poly())).abs() < 1e-2 * (1.0 + signed_area(&got)));
        for q in got {
            prop_assert!(grown.dist(q) < 1e-3);
        }
    }

    #[test]
    fn overlap_agrees_with_separating_axes(a in rect(), b in rect()) {
        let gap = a.sat_gap(&b);
        let tol = 0.01;
        let got = polygons_overlap(&a.poly(), &b.poly(), tol);
        prop_assert_eq!(got, polygons_overlap(&b.poly(), &a.poly(), tol), "not symmetric");
        if gap > 0.05 {
            prop_assert!(!got, "apart by {gap} but reported overlapping");
        } else if gap < -0.05 {
            prop_assert!(got, "overlapping by {} but not reported", -gap);
        }
    }
}
