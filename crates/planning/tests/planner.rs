//! Scenario tests of the whole descent estimator on hand-made street scenes.

#![allow(clippy::unwrap_used, clippy::expect_used)]

mod scene;

use doorstep_core::{AerialClass, DeliveryTarget, Vec2};
use doorstep_planning::descent::{
    AerialView, DescentConfig, DescentError, DescentPlan, DescentPlanner, FrontMethod, MotionGoal,
    RoofChoice, RoofTracker,
};
use scene::{BACK_FENCE_Y, HOUSE_HALF, LOT_HALF_WIDTH, SIDEWALK, Scene, SceneSpec};
use std::f32::consts::{FRAC_PI_2, PI};

fn plan(s: &Scene, target: DeliveryTarget) -> DescentPlan {
    let view = AerialView {
        labels: &s.labels,
        intrinsics: s.intrinsics,
        height_m: s.spec.height_m,
        t_world_cam: s.t_world_cam,
    };
    DescentPlanner::default()
        .plan(&view, target, &mut RoofTracker::new())
        .unwrap()
}

/// Checks the spot by brute force: at least 2.5 m from every obstacle pixel.
fn brute_force_clearance_m(s: &Scene, spot_px: Vec2) -> f32 {
    let mut best = f32::INFINITY;
    let p = s
        .intrinsics
        .back_project(spot_px.x, spot_px.y, s.spec.height_m);
    for v in 0..s.labels.height() {
        for u in 0..s.labels.width() {
            if s.labels.get(u, v).is_some_and(|c| c.is_obstacle()) {
                let q = s
                    .intrinsics
                    .back_project(u as f32 + 0.5, v as f32 + 0.5, s.spec.height_m);
                best = best.min((p - q).length());
            }
        }
    }
    best
}

const DIRECTIONS: [(&str, f32); 6] = [
    ("+u", 0.0),
    ("+v", FRAC_PI_2),
    ("-u", PI),
    ("-v", -FRAC_PI_2),
    ("diagonal 35 deg", 0.6108652),
    ("diagonal -120 deg", -2.0943952),
];

#[test]
fn every_region_lands_on_the_recipients_side_for_every_facing() {
    for (name, angle) in DIRECTIONS {
        let s = Scene::new(SceneSpec {
            front_angle_rad: angle,
            ..Default::default()
        });
        for target in [
            DeliveryTarget::FrontYard,
            DeliveryTarget::BackYard,
            DeliveryTarget::FrontPaved,
            DeliveryTarget::FrontDoor,
        ] {
            let p = plan(&s, target);
            assert_eq!(p.roof_choice, RoofChoice::UnderDrone, "{name}");
            assert_eq!(p.front.method, FrontMethod::RoadNormal, "{name}");
            let (_, front_img) = s.axes();
            let err = p.front.front_px.angle_to(front_img).abs().to_degrees();
            assert!(err < 2.0, "{name} {target}: front off by {err} deg");
            let spot = p
                .safe_spot()
                .unwrap_or_else(|e| panic!("{name} {target}: {e}"));
            let h = s.to_house(spot.center_px);
            let class = s
                .labels
                .get(spot.pixel.u as usize, spot.pixel.v as usize)
                .unwrap();
            assert!(
                h.x.abs() < LOT_HALF_WIDTH,
                "{name} {target}: spot {h} not on the lot"
            );
            match target {
                DeliveryTarget::FrontYard => {
                    assert_eq!(class, AerialClass::Grass, "{name} {target}");
                    assert!(
                        h.y > HOUSE_HALF.y && h.y < SIDEWALK.0,
                        "{name} {target}: {h}"
                    );
                }
                DeliveryTarget::BackYard => {
                    assert_eq!(class, AerialClass::Grass, "{name} {target}");
                    assert!(
                        h.y < -HOUSE_HALF.y && h.y > BACK_FENCE_Y,
                        "{name} {target}: {h}"
                    );
                }
                _ => {
                    assert_eq!(class, AerialClass::Paved, "{name} {target}");
                    assert!(
                        h.y > HOUSE_HALF.y && h.y < SIDEWALK.0,
                        "{name} {target}: {h}"
                    );
                }
            }
            assert!(spot.clearance_m >= 2.5, "{name} {target}");
            let brute = brute_force_clearance_m(&s, spot.center_px);
            assert!(
                brute >= 2.5,
                "{name} {target}: brute-force clearance {brute}"
            );
            // Close to the footprint: no more than a few metres beyond the clearance.
            assert!(
                spot.roof_distance_m < 4.5,
                "{name} {target}: {} m from the roof",
                spot.roof_distance_m
            );
        }
    }
}

#[test]
fn regions_exclude_the_street_the_neighbours_and_the_side_yards() {
    let s = Scene::new(SceneSpec::default());
    for target in [
        DeliveryTarget::FrontYard,
        DeliveryTarget::BackYard,
        DeliveryTarget::FrontPaved,
    ] {
        let p = plan(&s, target);
        assert!(p.region.area_px > 100, "{target}");
        for px in p.region.mask.pixels() {
            let h = s.to_house(px.center());
            assert!(
                h.x.abs() <= LOT_HALF_WIDTH + 0.3,
                "{target}: {h} is the neighbour's"
            );
            assert!(h.y < SIDEWALK.0, "{target}: {h} is the sidewalk or beyond");
            if target != DeliveryTarget::FrontPaved {
                assert!(
                    h.y.abs() > HOUSE_HALF.y - 0.3,
                    "{target}: {h} is a side yard"
                );
            }
        }
    }
}

#[test]
fn near_the_edge_the_paper_picks_the_neighbour_and_we_do_not() {
    // A small neighbour 1 m from our roof's edge; the drone 83% of the way to the
    // edge: the neighbour's centroid (4.2 m) is nearer than ours (5.8 m).
    let spec = SceneSpec {
        drone_house_m: Vec2::new(5.8, 0.0),
        ..Default::default()
    };
    let mut s = Scene::new(spec);
    let n = s.labels.width();
    s.labels = doorstep_core::LabelMap::from_fn(n, n, |u, v| {
        let h = s.to_house(Vec2::new(u as f32 + 0.5, v as f32 + 0.5));
        let small = (h.x - 10.0).abs() <= 2.0 && h.y.abs() <= 2.0;
        let big_neighbour = (h.x - 20.0).abs() <= 7.0 && h.y.abs() <= 5.0;
        if small {
            AerialClass::Roof
        } else if big_neighbour {
            AerialClass::Grass
        } else {
            s.labels.get(u, v).unwrap()
        }
    });
    let p = plan(&s, DeliveryTarget::BackYard);
    assert_eq!(p.roof_choice, RoofChoice::UnderDrone);
    let ours = s.to_house(p.roof.centroid_px);
    assert!(ours.length() < 0.5, "chose the roof centred at {ours}");
    let paper = s.to_house(p.paper_eq1_roof_centroid_px.unwrap());
    assert!(
        (paper - Vec2::new(10.0, 0.0)).length() < 0.5,
        "paper chose {paper}"
    );
}

#[test]
fn motion_heads_for_the_region_and_stops_over_it() {
    let s = Scene::new(SceneSpec::default());
    let p = plan(&s, DeliveryTarget::BackYard);
    assert!(!p.over_region);
    let m = p.motion.unwrap();
    assert_eq!(m.goal, MotionGoal::RegionCentroid);
    let (_, front_img) = s.axes();
    assert!(m.direction_px.dot(-front_img) > 0.9, "{m:?}");
    // Over the back yard: no motion, over the region.
    let s = Scene::new(SceneSpec {
        drone_house_m: Vec2::new(0.0, -12.0),
        ..Default::default()
    });
    let p = plan(&s, DeliveryTarget::BackYard);
    assert!(p.over_region);
    assert!(p.motion.is_none());
}

#[test]
fn a_front_door_delivery_heads_for_its_spot_and_the_paved_area_for_its_centroid() {
    let s = Scene::new(SceneSpec::default());
    let door = plan(&s, DeliveryTarget::FrontDoor);
    let m = door.motion.unwrap();
    assert_eq!(m.goal, MotionGoal::Spot);
    let spot = door.safe_spot().unwrap();
    assert_eq!(m.goal_px, spot.center_px);
    let toward_spot = (spot.center_px - door.p_drone_px).normalize();
    assert!(m.direction_px.dot(toward_spot) > 0.999, "{m:?}");
    // The front paved area, the same region, keeps Eq. 6: its centroid.
    let paved = plan(&s, DeliveryTarget::FrontPaved);
    let m = paved.motion.unwrap();
    assert_eq!(m.goal, MotionGoal::RegionCentroid);
    assert_eq!(Some(m.goal_px), paved.region.centroid_px);
}

fn plan_with(s: &Scene, target: DeliveryTarget, config: DescentConfig) -> DescentPlan {
    let view = AerialView {
        labels: &s.labels,
        intrinsics: s.intrinsics,
        height_m: s.spec.height_m,
        t_world_cam: s.t_world_cam,
    };
    DescentPlanner::new(config)
        .unwrap()
        .plan(&view, target, &mut RoofTracker::new())
        .unwrap()
}

#[test]
fn a_planted_front_yard_falls_back_to_the_lawn_beside_the_house_only_well_inside_its_lot() {
    let alone = Scene::new(SceneSpec {
        planted_front: true,
        no_neighbours: true,
        ..Default::default()
    });
    // Within the house's width the bushes leave no 2.5 m spot.
    let narrow = DescentConfig {
        yard_fallback_lateral_m: 0.0,
        ..DescentConfig::default()
    };
    assert!(matches!(
        plan_with(&alone, DeliveryTarget::FrontYard, narrow).safe_spot(),
        Err(DescentError::NoSafeSpot(_))
    ));
    // The fallback finds the lawn in front of the house, beside it.
    let p = plan(&alone, DeliveryTarget::FrontYard);
    let spot = p.safe_spot().unwrap();
    let h = alone.to_house(spot.center_px);
    assert!(h.x.abs() > HOUSE_HALF.x, "{h} is not beside the house");
    assert!(h.x.abs() <= HOUSE_HALF.x + 4.0 + 0.3, "{h} is past the 4 m");
    assert!(
        h.y > HOUSE_HALF.y && h.y < SIDEWALK.0,
        "{h} is not in front"
    );
    let clear = brute_force_clearance_m(&alone, spot.center_px);
    assert!(clear >= 2.5 - 0.15, "{h}: {clear} m from an obstacle");

    // With neighbours 6 m beside it, the presumed lot line (the bisector,
    // |x| = 10) leaves no pixel 2.5 m inside it that is also 2.5 m from the
    // bushes: the planner holds rather than guess whose lawn it is.
    let row = Scene::new(SceneSpec {
        planted_front: true,
        ..Default::default()
    });
    let p = plan(&row, DeliveryTarget::FrontYard);
    assert!(
        matches!(p.safe_spot(), Err(DescentError::NoSafeSpot(_))),
        "{:?}",
        p.safe_spot().map(|s| row.to_house(s.center_px))
    );
    // It is that rule which holds it: without it the spot is on the lot line.
    let blind = DescentConfig {
        fallback_lot_line_clearance_m: 0.0,
        ..DescentConfig::default()
    };
    let p = plan_with(&row, DeliveryTarget::FrontYard, blind);
    let h = row.to_house(p.safe_spot().unwrap().center_px);
    assert!((h.x.abs() - LOT_HALF_WIDTH).abs() < 1.5, "{h}");
}

#[test]
fn a_cluttered_back_yard_gives_no_safe_spot_but_the_front_still_works() {
    let s = Scene::new(SceneSpec {
        cluttered_back: true,
        ..Default::default()
    });
    let p = plan(&s, DeliveryTarget::BackYard);
    match p.safe_spot() {
        Err(DescentError::NoSafeSpot(n)) => {
            assert!(n.region_area_px > 100);
            assert!(n.best_clearance_m < 2.5);
        }
        other => panic!("expected NoSafeSpot, got {other:?}"),
    }
    assert!(p.summary().no_safe_spot.is_some());
    assert!(plan(&s, DeliveryTarget::FrontYard).safe_spot().is_ok());
}

#[test]
fn a_car_on_the_driveway_pushes_the_paved_spot_away_from_it() {
    let s = Scene::new(SceneSpec {
        car_on_driveway: true,
        ..Default::default()
    });
    let p = plan(&s, DeliveryTarget::FrontPaved);
    let spot = p.safe_spot().unwrap();
    assert!(brute_force_clearance_m(&s, spot.center_px) >= 2.5);
    let h = s.to_house(spot.center_px);
    assert!(h.y > HOUSE_HALF.y && h.y < SIDEWALK.0, "{h}");
}

#[test]
fn the_tracker_keeps_the_roof_while_flying_to_the_back_yard() {
    let planner = DescentPlanner::new(DescentConfig::default()).unwrap();
    let mut tracker = RoofTracker::new();
    let mut roof_house = Vec::new();
    for step in 0..6 {
        // Fly from over the house's edge near the neighbour toward the back yard.
        let drone = Vec2::new(6.0 + step as f32 * 1.5, -2.0 * step as f32);
        let mut s = Scene::new(SceneSpec {
            drone_house_m: drone,
            front_angle_rad: 0.3,
            ..Default::default()
        });
        // World = house coordinates: the camera pose follows the drone, with the
        // house's +y (front) at image angle 0.3 rad.
        let (ax, ay) = s.axes();
        // Camera x (image u) and y (image v) axes in house coordinates.
        let cam_x = Vec2::new(ax.x, ay.x);
        let cam_y = Vec2::new(ax.y, ay.y);
        s.t_world_cam = doorstep_core::Transform::from_axes(
            doorstep_core::Vec3::new(cam_x.x, cam_x.y, 0.0),
            doorstep_core::Vec3::new(cam_y.x, cam_y.y, 0.0),
            -doorstep_core::Vec3::Z,
            doorstep_core::Vec3::new(drone.x, drone.y, s.spec.height_m),
        );
        let view = AerialView {
            labels: &s.labels,
            intrinsics: s.intrinsics,
            height_m: s.spec.height_m,
            t_world_cam: s.t_world_cam,
        };
        let p = planner
            .plan(&view, DeliveryTarget::BackYard, &mut tracker)
            .unwrap();
        if step > 0 {
            assert!(
                matches!(p.roof_choice, RoofChoice::Tracked { .. }),
                "step {step}: {:?}",
                p.roof_choice
            );
        }
        roof_house.push(s.to_house(p.roof.centroid_px));
        if let Ok(spot) = p.safe_spot() {
            // Eq. 7 + pose: the world point is the house-coordinate spot.
            let want = s.to_house(spot.center_px);
            assert!((spot.ground_world_est.truncate() - want).length() < 0.05);
        }
    }
    for c in roof_house {
        assert!(c.x.abs() < 1.0, "tracked roof centred at {c}");
    }
}

#[test]
fn a_front_door_delivery_falls_back_to_the_front_yard_when_the_paths_are_lined() {
    let s = Scene::new(SceneSpec {
        lined_paths: true,
        ..Default::default()
    });
    let paved = plan(&s, DeliveryTarget::FrontPaved);
    assert!(matches!(
        paved.safe_spot(),
        Err(DescentError::NoSafeSpot(_))
    ));
    let door = plan(&s, DeliveryTarget::FrontDoor);
    let spot = door.safe_spot().unwrap();
    let h = s.to_house(spot.center_px);
    assert!(
        h.y > HOUSE_HALF.y && h.y < SIDEWALK.0 && h.x.abs() < LOT_HALF_WIDTH,
        "{h}"
    );
    assert!(brute_force_clearance_m(&s, spot.center_px) >= 2.5);

    // Without the fallback the door delivery reports the paved area's NoSafeSpot.
    let cfg = DescentConfig {
        front_door_yard_fallback: false,
        ..DescentConfig::default()
    };
    let view = AerialView {
        labels: &s.labels,
        intrinsics: s.intrinsics,
        height_m: s.spec.height_m,
        t_world_cam: s.t_world_cam,
    };
    let strict = DescentPlanner::new(cfg)
        .unwrap()
        .plan(&view, DeliveryTarget::FrontDoor, &mut RoofTracker::new())
        .unwrap();
    assert!(strict.safe_spot().is_err());
}

#[test]
fn a_front_door_spot_crowded_on_the_walkway_is_taken_on_the_lawn_beside_it() {
    let s = Scene::new(SceneSpec {
        bush_by_walkway: true,
        ..Default::default()
    });
    // The walkway meets the house at x = -1.5: the door prior.
    let contact = Vec2::new(-1.5, HOUSE_HALF.y);
    let door = plan(&s, DeliveryTarget::FrontDoor);
    assert!(door.door_prior.is_some());
    let spot = door.safe_spot().unwrap();
    let h = s.to_house(spot.center_px);
    assert!(brute_force_clearance_m(&s, spot.center_px) >= 2.5);
    // The bush keeps the walkway's end by the door from being 2.5 m clear,
    // so the paved area's nearest spot is the driveway's edge, 3 m east of
    // the walkway; the lawn between them is clear 2.5 m out from the roof,
    // nearer the door.
    let paved_only = plan_with(
        &s,
        DeliveryTarget::FrontDoor,
        DescentConfig {
            front_door_yard_fallback: false,
            ..DescentConfig::default()
        },
    );
    let p = s.to_house(paved_only.safe_spot().unwrap().center_px);
    assert!(
        h.distance(contact) + 0.5 < p.distance(contact),
        "lawn {h} against paved {p}"
    );
    let (u, v) = (spot.center_px.x as usize, spot.center_px.y as usize);
    assert_eq!(s.labels.get(u, v), Some(AerialClass::Grass), "{h}");
}

#[test]
fn a_back_yard_ends_at_its_fence() {
    // No room inside the back fence; open lawn beyond it, within the 25 m
    // the yards are searched. The lawn beyond is another lot.
    let s = Scene::new(SceneSpec {
        packed_back_yard: true,
        ..Default::default()
    });
    let view = AerialView {
        labels: &s.labels,
        intrinsics: s.intrinsics,
        height_m: s.spec.height_m,
        t_world_cam: s.t_world_cam,
    };
    let with = |fences_bound_yards: bool| {
        let planner = DescentPlanner::new(DescentConfig {
            fences_bound_yards,
            ..Default::default()
        })
        .unwrap();
        planner
            .plan(&view, DeliveryTarget::BackYard, &mut RoofTracker::new())
            .unwrap()
    };
    let bounded = with(true);
    let region_beyond = bounded
        .region
        .mask
        .pixels()
        .filter(|p| s.to_house(p.center()).y < BACK_FENCE_Y)
        .count();
    assert_eq!(region_beyond, 0, "the region reaches past the back fence");
    assert!(
        bounded.region.area_px > 0,
        "the yard inside the fence was lost"
    );
    match bounded.safe_spot() {
        Err(DescentError::NoSafeSpot(_)) => {}
        Ok(spot) => panic!(
            "a spot at {:?} in a yard with no room",
            s.to_house(spot.center_px)
        ),
        Err(e) => panic!("{e}"),
    }
    // Without the rule the same yard sends the drone over the fence.
    let unbounded = with(false);
    let spot = unbounded.safe_spot().unwrap();
    assert!(s.to_house(spot.center_px).y < BACK_FENCE_Y);
}
