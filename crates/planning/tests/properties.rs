//! Property tests: on any label map the planner either returns a safe spot that
//! is inside the descent region and at least the clearance from every roof and
//! obstacle pixel (checked by brute force after Eq. 7's back-projection), or a
//! clear error; it never panics.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use doorstep_core::{
    AerialClass, DeliveryTarget, Intrinsics, LabelMap, Pose, T_BODY_DOWNCAM, Vec3,
};
use doorstep_planning::descent::{
    AerialView, DescentConfig, DescentError, DescentPlanner, RoofTracker,
};
use proptest::prelude::*;

fn view(labels: &LabelMap, height_m: f32, hfov_deg: f32) -> AerialView<'_> {
    let w = labels.width().max(1) as u32;
    let h = labels.height().max(1) as u32;
    AerialView {
        labels,
        intrinsics: Intrinsics::from_hfov(w, h, hfov_deg.to_radians()),
        height_m,
        t_world_cam: Pose::new(Vec3::new(0.0, 0.0, height_m), 0.0)
            .to_transform()
            .compose(&T_BODY_DOWNCAM),
    }
}

/// Runs the planner and checks the safe-spot contract by brute force.
fn check(
    labels: &LabelMap,
    height_m: f32,
    hfov_deg: f32,
    target: DeliveryTarget,
) -> Result<bool, TestCaseError> {
    let v = view(labels, height_m, hfov_deg);
    let planner = DescentPlanner::new(DescentConfig::default()).unwrap();
    let plan = match planner.plan(&v, target, &mut RoofTracker::new()) {
        Ok(p) => p,
        Err(
            DescentError::NoRoof { .. } | DescentError::NoPavedArea | DescentError::InvalidInput(_),
        ) => return Ok(false),
        Err(e) => return Err(TestCaseError::fail(format!("unexpected error {e}"))),
    };
    let Ok(spot) = plan.safe_spot() else {
        return Ok(false);
    };
    prop_assert!(
        plan.region.mask.contains(spot.pixel),
        "spot outside the region"
    );
    let k = v.intrinsics;
    let p = k.back_project(spot.center_px.x, spot.center_px.y, height_m);
    for vv in 0..labels.height() {
        for u in 0..labels.width() {
            if labels.get(u, vv).is_some_and(AerialClass::is_obstacle) {
                let q = k.back_project(u as f32 + 0.5, vv as f32 + 0.5, height_m);
                let d = (p - q).length();
                prop_assert!(
                    d >= 2.5,
                    "obstacle pixel ({u}, {vv}) only {d} m from the spot"
                );
            }
        }
    }
    prop_assert!(spot.clearance_m >= 2.5);
    Ok(true)
}

fn class() -> impl Strategy<Value = AerialClass> {
    (0u8..8).prop_map(|i| AerialClass::from_index(i).unwrap_or(AerialClass::Other))
}

fn target() -> impl Strategy<Value = DeliveryTarget> {
    (0usize..4).prop_map(|i| DeliveryTarget::ALL[i])
}

/// Blocky maps: a background class and rectangles of random classes.
fn blocky() -> impl Strategy<Value = LabelMap> {
    (
        1usize..72,
        1usize..72,
        class(),
        proptest::collection::vec(
            (class(), 0usize..72, 0usize..72, 1usize..40, 1usize..40),
            0..14,
        ),
    )
        .prop_map(|(w, h, bg, rects)| {
            LabelMap::from_fn(w, h, |u, v| {
                rects
                    .iter()
                    .rev()
                    .find(|(_, u0, v0, rw, rh)| {
                        (*u0..u0 + rw).contains(&u) && (*v0..v0 + rh).contains(&v)
                    })
                    .map_or(bg, |r| r.0)
            })
        })
}

/// House-like maps: grass, a roof near the centre, a street along one border
/// with a driveway to the roof, other roofs, and random clutter on top.
fn housey() -> impl Strategy<Value = LabelMap> {
    (
        24usize..96,
        (0.2f32..0.45, 0.2f32..0.45, 0.1f32..0.35, 0.1f32..0.35),
        0u8..4,
        proptest::collection::vec(
            (
                class(),
                0.0f32..1.0,
                0.0f32..1.0,
                0.02f32..0.3,
                0.02f32..0.3,
            ),
            0..10,
        ),
    )
        .prop_map(|(n, (x0, y0, rw, rh), side, clutter)| {
            let f = n as f32;
            LabelMap::from_fn(n, n, |u, v| {
                let (x, y) = ((u as f32 + 0.5) / f, (v as f32 + 0.5) / f);
                // Rotate the layout so the street is on `side`.
                let (x, y) = match side {
                    0 => (x, y),
                    1 => (1.0 - x, 1.0 - y),
                    2 => (y, 1.0 - x),
                    _ => (1.0 - y, x),
                };
                if let Some(c) = clutter
                    .iter()
                    .rev()
                    .find(|c| (c.1..c.1 + c.3).contains(&x) && (c.2..c.2 + c.4).contains(&y))
                {
                    return c.0;
                }
                let (ex, ey) = (x0 + rw, y0 + rh);
                if (x0..ex).contains(&x) && (y0..ey).contains(&y) {
                    AerialClass::Roof
                } else if y > 0.85 || ((x - (x0 + 0.5 * rw)).abs() < 0.04 && y >= ey) {
                    AerialClass::Paved
                } else if x > ex + 0.1 && (y0..ey).contains(&y) {
                    AerialClass::Roof
                } else {
                    AerialClass::Grass
                }
            })
        })
}

/// Per-pixel noise over a few classes.
fn noisy() -> impl Strategy<Value = LabelMap> {
    (1usize..32, 1usize..32).prop_flat_map(|(w, h)| {
        proptest::collection::vec(0u8..4, w * h)
            .prop_map(move |idx| LabelMap::from_indices(w, h, &idx).unwrap())
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 192, ..ProptestConfig::default() })]

    #[test]
    fn safe_spots_are_inside_the_region_and_clear_on_blocky_maps(
        m in blocky(), h in 1.0f32..40.0, fov in 40.0f32..120.0, t in target()
    ) {
        check(&m, h, fov, t)?;
    }

    #[test]
    fn safe_spots_are_inside_the_region_and_clear_on_house_like_maps(
        m in housey(), h in 5.0f32..40.0, t in target()
    ) {
        check(&m, h, 90.0, t)?;
    }

    #[test]
    fn safe_spots_are_inside_the_region_and_clear_on_noisy_maps(
        m in noisy(), h in 1.0f32..60.0, t in target()
    ) {
        check(&m, h, 90.0, t)?;
    }
}

#[test]
fn degenerate_maps_do_not_panic() {
    let planner = DescentPlanner::default();
    for (w, h) in [(0, 0), (0, 5), (1, 1), (2, 1), (1, 7), (64, 64)] {
        for c in AerialClass::ALL {
            let m = LabelMap::filled(w, h, c);
            for t in DeliveryTarget::ALL {
                for height in [f32::NAN, -1.0, 0.0, 1e-6, 20.0, 1e6] {
                    let r = planner.plan(&view(&m, height, 90.0), t, &mut RoofTracker::new());
                    if w == 0 || h == 0 || height <= 0.0 || height.is_nan() {
                        assert!(
                            matches!(r, Err(DescentError::InvalidInput(_))),
                            "{w}x{h} {height}: {r:?}"
                        );
                    }
                    if let Ok(p) = r {
                        // A map of a single class has no paved area with a roof.
                        panic!("{w}x{h} all {c:?} planned {:?}", p.summary());
                    }
                }
            }
        }
    }
}

#[test]
fn bad_intrinsics_are_rejected_not_panicked_on() {
    let m = LabelMap::filled(8, 8, AerialClass::Roof);
    let mut v = view(&m, 10.0, 90.0);
    v.intrinsics.fx = 0.0;
    assert!(matches!(
        DescentPlanner::default().plan(&v, DeliveryTarget::BackYard, &mut RoofTracker::new()),
        Err(DescentError::InvalidInput(_))
    ));
    v.intrinsics.width = 0;
    assert!(matches!(
        DescentPlanner::default().plan(&v, DeliveryTarget::BackYard, &mut RoofTracker::new()),
        Err(DescentError::InvalidInput(_))
    ));
}

#[test]
fn the_property_is_exercised_on_maps_that_have_safe_spots() {
    use proptest::strategy::ValueTree;
    use proptest::test_runner::TestRunner;
    let mut runner = TestRunner::deterministic();
    let strategy = (housey(), 10.0f32..30.0, target());
    let (mut with_spot, mut total) = (0, 0);
    for _ in 0..400 {
        let (m, h, t) = strategy.new_tree(&mut runner).unwrap().current();
        total += 1;
        if check(&m, h, 90.0, t).unwrap() {
            with_spot += 1;
        }
    }
    // Not a vacuous property: a fair share of random maps do get a spot.
    assert!(
        with_spot >= 200,
        "only {with_spot} of {total} maps had a safe spot"
    );
    eprintln!("{with_spot} of {total} random house-like maps had a safe spot");
}
