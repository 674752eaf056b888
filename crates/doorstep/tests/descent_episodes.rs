//! Whole deliveries on generated scenes (paper Sec. IV flown end to end), scored
//! by the simulator.

#![allow(clippy::unwrap_used)] // test helpers: a failed unwrap is a failed test

use doorstep::episode::{EpisodeSpec, SegmenterKind, run_episode};
use doorstep_autonomy::{MissionConfig, MissionOutcome};
use doorstep_core::{DeliveryTarget, Pose, T_BODY_DOWNCAM, Vec2, Vec3};
use doorstep_planning::descent::{AerialView, DescentConfig, DescentPlanner, RoofTracker};
use doorstep_sim::flight::FlightConfig;
use doorstep_sim::generate::{DEFAULT_SEED, GeneratorParams, PAPER_20, generate};
use doorstep_sim::render::{CameraView, Renderer};
use doorstep_sim::scoring::LotRelation;
use doorstep_sim::world::{Bush, Region, Scene};
use std::sync::Arc;

fn spec(
    scene: Scene,
    seed: u64,
    target: DeliveryTarget,
    offset: Vec2,
    height_m: f32,
) -> EpisodeSpec {
    EpisodeSpec {
        scene: Arc::new(scene),
        scene_label: format!("seed-{seed}"),
        seed,
        target,
        start_offset_m: offset,
        start_height_m: height_m,
        start_yaw_rad: std::f32::consts::FRAC_PI_2,
        flight: FlightConfig::noiseless(),
        mission: MissionConfig::default(),
        method: doorstep::episode::Method::Doorstep,
        segmenter: SegmenterKind::Oracle,
        segmenter_model: None,
        door_detector: None,
        depth: Default::default(),
        obstacle_after_photo: false,
    }
}

#[test]
fn the_default_house_gets_its_back_yard_delivery() {
    let scene = generate(DEFAULT_SEED, &GeneratorParams::default());
    let ep = run_episode(&spec(
        scene,
        DEFAULT_SEED,
        DeliveryTarget::BackYard,
        Vec2::ZERO,
        25.0,
    ))
    .unwrap();
    let r = &ep.result;
    assert!(r.success, "{r:#?}");
    assert_eq!(r.lot, Some(LotRelation::Recipient));
    assert_eq!(r.region, Some(Region::BackYard));
    assert!(!r.collision);
    assert!(r.release_clearance_m.unwrap() >= 1.0);
    // 25 m of descent at 0.5 m/s alone takes 46 s: the clock must show the limit.
    assert!(r.time_s > 45.0 && r.time_s < 180.0, "time {}", r.time_s);
    assert_eq!(r.segmenter, "oracle");
    assert!(r.oracle_used);
}

#[test]
fn a_back_yard_full_of_bushes_gives_no_safe_spot_not_a_landing() {
    let mut scene = generate(DEFAULT_SEED, &GeneratorParams::default());
    let lot = scene.recipient();
    let c = scene.house_center(lot).unwrap();
    // Plant a bush every 2 m over everything behind the house on its lot.
    let mut bushes = Vec::new();
    for i in -40..=40 {
        for j in -40..=40 {
            let p = c + Vec2::new(i as f32, j as f32) * 1.0;
            if (i + j) % 2 == 0
                && scene.region_at(p)
                    == (doorstep_sim::world::RegionHit {
                        lot: Some(lot),
                        region: Region::BackYard,
                    })
            {
                bushes.push(Bush {
                    position: p,
                    radius_m: 0.7,
                    height_m: 1.2,
                });
            }
        }
    }
    assert!(
        bushes.len() > 20,
        "the back yard should have room for bushes"
    );
    if let Some(l) = scene.lots.get_mut(lot as usize) {
        l.bushes.extend(bushes);
    }
    let ep = run_episode(&spec(
        scene,
        DEFAULT_SEED,
        DeliveryTarget::BackYard,
        Vec2::ZERO,
        25.0,
    ))
    .unwrap();
    let r = &ep.result;
    for e in &ep.trace.events {
        if let doorstep_autonomy::TraceEvent::Perceived { time_s, plan, .. } = e {
            eprintln!(
                "t {time_s:.1} over {} area {} motion {:?}",
                plan.over_region,
                plan.region_area_px,
                plan.motion.map(|m| (m.goal_px, plan.p_drone_px))
            );
        }
    }
    assert!(!r.success);
    assert!(r.release_point.is_none(), "it must not land: {r:#?}");
    assert!(
        matches!(r.mission_outcome, Some(MissionOutcome::NoSafeSpot { .. })),
        "{r:#?}"
    );
    assert!(!r.collision);
}

/// A back yard planted with bushes on a 4.2 m grid: nowhere is 2.5 m from
/// every bush, but some points come within half a metre of it (about 2.3 m).
fn back_yard_of_near_misses() -> Scene {
    let mut scene = generate(DEFAULT_SEED, &GeneratorParams::default());
    let lot = scene.recipient();
    let c = scene.house_center(lot).unwrap();
    let back = doorstep_sim::world::RegionHit {
        lot: Some(lot),
        region: Region::BackYard,
    };
    let bushes: Vec<Bush> = (-12..=12)
        .flat_map(|i| (-12..=12).map(move |j| c + Vec2::new(i as f32, j as f32) * 4.2))
        .filter(|&p| scene.region_at(p) == back)
        .map(|p| Bush {
            position: p,
            radius_m: 0.7,
            height_m: 1.2,
        })
        .collect();
    assert!(
        bushes.len() > 8,
        "the back yard should have room for bushes"
    );
    if let Some(l) = scene.lots.get_mut(lot as usize) {
        l.bushes.extend(bushes);
    }
    scene
}

fn phases_entered(ep: &doorstep::episode::Episode) -> Vec<doorstep_autonomy::Phase> {
    ep.trace
        .events
        .iter()
        .filter_map(|e| match e {
            doorstep_autonomy::TraceEvent::Phase { to, .. } => Some(*to),
            _ => None,
        })
        .collect()
}

#[test]
fn a_near_miss_is_looked_at_again_from_above_and_still_held_if_it_misses() {
    use doorstep_autonomy::Phase;
    let scene = back_yard_of_near_misses();
    let run = |looks: u32| {
        let mut s = spec(
            scene.clone(),
            DEFAULT_SEED,
            DeliveryTarget::BackYard,
            Vec2::ZERO,
            25.0,
        );
        s.mission.safe_spot.near_miss_looks = looks;
        run_episode(&s).unwrap()
    };
    // With the second look: one flight over the best point, one more search,
    // and still no landing, because the bar does not drop.
    let ep = run(1);
    let r = &ep.result;
    let phases = phases_entered(&ep);
    assert_eq!(
        phases.iter().filter(|p| **p == Phase::Reposition).count(),
        1,
        "{phases:?}"
    );
    assert_eq!(phases.last(), Some(&Phase::Hold), "{phases:?}");
    assert!(r.release_point.is_none(), "it must not land: {r:#?}");
    assert!(
        matches!(r.mission_outcome, Some(MissionOutcome::NoSafeSpot { .. })),
        "{r:#?}"
    );
    assert!(!r.collision);
    // Without it, the first search's miss is the answer.
    let ep = run(0);
    let phases = phases_entered(&ep);
    assert!(!phases.contains(&Phase::Reposition), "{phases:?}");
    assert_eq!(phases.last(), Some(&Phase::Hold), "{phases:?}");
    assert!(ep.result.release_point.is_none());
}

/// Plans on the true labels of one rendered image over the recipient's house.
fn plan_over(
    scene: &Scene,
    offset: Vec2,
    height_m: f32,
    target: DeliveryTarget,
) -> (
    doorstep_planning::descent::DescentPlan,
    doorstep_core::Transform,
    Vec<u32>,
) {
    let renderer = Renderer::new(&scene.build_geometry());
    let c = scene.house_center(scene.recipient()).unwrap() + offset;
    let pose = Pose::new(Vec3::new(c.x, c.y, height_m), std::f32::consts::FRAC_PI_2);
    let view = CameraView::down(&pose);
    let out = renderer.render(&view);
    let t_world_cam = pose.to_transform().compose(&T_BODY_DOWNCAM);
    let planner = DescentPlanner::new(DescentConfig::default()).unwrap();
    let aerial = AerialView {
        labels: &out.labels,
        intrinsics: view.intrinsics,
        height_m,
        t_world_cam,
    };
    let plan = planner
        .plan(&aerial, target, &mut RoofTracker::new())
        .unwrap();
    (plan, t_world_cam, out.lot)
}

#[test]
fn the_front_vector_points_to_the_street_whichever_way_the_house_faces() {
    for deg in [0.0f32, 90.0, 180.0, 270.0, 35.0] {
        let params = GeneratorParams {
            front_facing_rad: Some(deg.to_radians()),
            ..Default::default()
        };
        let scene = generate(3, &params);
        let (front_true, _) = scene.house_axes(scene.recipient()).unwrap();
        let (plan, t_world_cam, _) = plan_over(&scene, Vec2::ZERO, 25.0, DeliveryTarget::FrontYard);
        let d = t_world_cam.transform_vector(Vec3::new(
            plan.front.front_px.x,
            plan.front.front_px.y,
            0.0,
        ));
        let est = Vec2::new(d.x, d.y).normalize();
        let err_deg = est.dot(front_true).clamp(-1.0, 1.0).acos().to_degrees();
        assert!(
            err_deg < 15.0,
            "facing {deg} deg: estimate off by {err_deg:.1} deg"
        );
    }
}

#[test]
fn a_start_near_the_edge_toward_the_neighbor_still_finds_the_right_roof() {
    let mut right = 0;
    let mut paper_eq1_right = 0;
    for seed in PAPER_20 {
        let scene = generate(seed, &GeneratorParams::default());
        let lot = scene.recipient();
        let (_, side) = scene.house_axes(lot).unwrap();
        let half = scene.house_half_size(lot).unwrap();
        let sign = if seed % 2 == 0 { 1.0 } else { -1.0 };
        let (plan, _, lots) = plan_over(
            &scene,
            side * (0.8 * half.y * sign),
            25.0,
            DeliveryTarget::BackYard,
        );
        let w = 512usize;
        let majority = |pixels: &mut dyn Iterator<Item = (u32, u32)>| {
            let mut votes = std::collections::HashMap::<u32, usize>::new();
            for (u, v) in pixels {
                if let Some(&l) = lots.get(v as usize * w + u as usize) {
                    *votes.entry(l).or_default() += 1;
                }
            }
            votes.into_iter().max_by_key(|(_, n)| *n).map(|(l, _)| l)
        };
        if majority(&mut plan.roof.pixels.iter().map(|p| (p.u, p.v))) == Some(lot) {
            right += 1;
        }
        // The paper's Eq. 1: the roof whose centroid is nearest the image centre.
        if let Some(c) = plan.paper_eq1_roof_centroid_px
            && lots.get(c.y as usize * w + c.x as usize) == Some(&lot)
        {
            paper_eq1_right += 1;
        }
    }
    eprintln!(
        "edge starts: ours {right}/20, paper Eq. 1 (centroid pixel on the recipient's lot) {paper_eq1_right}/20"
    );
    assert!(right >= 18, "right roof on only {right} of 20 houses");
}

/// Regressions found by the empirical and edge suites: each once released
/// somewhere wrong. Seed 16, front paved area, from near the house's edge:
/// a street tree's canopy stands 7 m up and, seen from beside the spot, its
/// parallax hid it 2.8 m away; released 0.27 m from it until the spot was
/// confirmed from straight above. Seed 9, back yard: over the back yard a
/// side driveway looked like the way to the street and turned the front
/// vector by 90 deg; released on the neighbor's lot until the tracker kept
/// the confident front. Seed 16, front yard: the house stands 0.5 m from
/// its lot line and a 1 m lateral margin put the spot on the neighbor's lawn.
#[test]
fn past_wrong_releases_now_land_in_the_right_place() {
    let cases = [
        (
            16,
            DeliveryTarget::FrontPaved,
            Vec2::new(2.029, 4.678),
            26.803,
        ),
        (
            9,
            DeliveryTarget::BackYard,
            Vec2::new(-2.538, -0.610),
            25.445,
        ),
        (16, DeliveryTarget::FrontYard, Vec2::ZERO, 26.981),
    ];
    for (seed, target, offset, height) in cases {
        let scene = generate(seed, &GeneratorParams::default());
        let r = run_episode(&spec(scene, seed, target, offset, height))
            .unwrap()
            .result;
        assert!(r.success, "seed {seed} {target}: {r:#?}");
        assert_eq!(r.lot, Some(LotRelation::Recipient), "seed {seed} {target}");
        assert!(
            r.release_clearance_m.unwrap() >= 1.0,
            "seed {seed} {target}: {r:#?}"
        );
    }
}

/// The paper's worst wind (2 m of push over a 20 m descent), nothing else
/// noisy: the looks on the way down see the push and slide back to room.
#[test]
fn looks_on_the_way_down_undo_the_winds_push() {
    let scene = generate(DEFAULT_SEED, &GeneratorParams::default());
    let windy = FlightConfig {
        wind_drift_m: 2.0,
        ..FlightConfig::noiseless()
    };
    let mut blind = MissionConfig::default();
    blind.descend.descent_look_heights_m = Vec::new();
    let mut worst_blind = f32::INFINITY;
    let mut worst_looking = f32::INFINITY;
    for seed in 1..=4u64 {
        let mut s = spec(
            scene.clone(),
            seed,
            DeliveryTarget::BackYard,
            Vec2::ZERO,
            25.0,
        );
        s.flight = windy;
        let looking = run_episode(&s).unwrap();
        s.mission = blind.clone();
        let without = run_episode(&s).unwrap();
        let c_look = looking.result.release_clearance_m.unwrap();
        let c_blind = without.result.release_clearance_m.unwrap();
        assert!(looking.result.success, "{:#?}", looking.result);
        eprintln!(
            "wind seed {seed}: release {c_blind:.2} m from everything blind, {c_look:.2} m looking"
        );
        let looks = looking
            .trace
            .events
            .iter()
            .filter(|e| matches!(e, doorstep_autonomy::TraceEvent::DescentLook { method, .. } if method != "parallax"))
            .count();
        assert_eq!(looks, 2, "two looks by default, at 15 m and 8 m");
        worst_blind = worst_blind.min(c_blind);
        worst_looking = worst_looking.min(c_look);
    }
    // Blind, some wind direction pushes the drone well inside the 2.5 m;
    // looking, no release is under 2.0 m, and the worst is better.
    assert!(
        worst_blind < 2.0,
        "the test needs a harmful wind: {worst_blind}"
    );
    assert!(worst_looking >= 2.0, "looking: {worst_looking} m");
    assert!(worst_looking > worst_blind + 0.4);
}

/// On the paved area only the look from 15 m is taken (`paved_look_min_height_m`):
/// from 8 m the room beside a crown is misjudged, and the strip is narrow.
#[test]
fn the_paved_area_is_looked_at_from_15_m_only() {
    let scene = generate(DEFAULT_SEED, &GeneratorParams::default());
    let mut s = spec(
        scene,
        DEFAULT_SEED,
        DeliveryTarget::FrontPaved,
        Vec2::ZERO,
        25.0,
    );
    s.flight = FlightConfig {
        wind_drift_m: 1.0,
        ..FlightConfig::noiseless()
    };
    let ep = run_episode(&s).unwrap();
    assert!(ep.result.success, "{:#?}", ep.result);
    let heights: Vec<f32> = ep
        .trace
        .events
        .iter()
        .filter_map(|e| match e {
            doorstep_autonomy::TraceEvent::DescentLook {
                height_m, method, ..
            } if method != "parallax" => Some(*height_m),
            _ => None,
        })
        .collect();
    assert_eq!(heights.len(), 1, "{heights:?}");
    assert!((heights[0] - 15.0).abs() < 0.3, "{heights:?}");
}

/// A look from straight above a spot that finds it not clear re-targets only
/// within the region as planned where the spot was chosen
/// (`ConfirmConfig::retarget_within_region`). On this tuning house's front
/// yard, through the shipped U-Net, the lawn spot is rejected from above it
/// and the new image's best spot lies 8.3 m away, past the lot's front line:
/// without the rule the drone flies there and releases on public land; with
/// it the mission holds and says why (the case's history: docs/descent.md).
/// New weights can move the case: when the first assertion fails, find
/// another with `bench`'s "as planned where the spot was chosen" holds and
/// `--mission-config` `{"confirm": {"retarget_within_region": false}}`.
#[test]
fn a_spot_rejected_from_above_is_not_swapped_for_one_off_the_lot() {
    let seed = 230;
    let mut s = spec(
        generate(seed, &GeneratorParams::default()),
        seed,
        DeliveryTarget::FrontYard,
        Vec2::new(0.77555907, 1.8212149),
        24.969082,
    );
    s.seed = 8834259029050304083;
    s.segmenter = SegmenterKind::Unet;
    s.mission.confirm.retarget_within_region = false;
    let free = run_episode(&s).unwrap().result;
    assert_eq!(
        free.lot,
        Some(LotRelation::Public),
        "the case no longer re-targets off the lot: {free:#?}"
    );
    s.mission.confirm.retarget_within_region =
        MissionConfig::default().confirm.retarget_within_region;
    let r = run_episode(&s).unwrap().result;
    match &r.mission_outcome {
        Some(MissionOutcome::NoSafeSpot { detail }) => {
            assert!(
                detail.contains("as planned where the spot was chosen"),
                "{detail}"
            );
            assert!(r.release_point.is_none(), "{r:#?}");
        }
        _ => assert!(r.success && r.lot == Some(LotRelation::Recipient), "{r:#?}"),
    }
}

/// A black car parked beside a driveway spot, with the default sensor
/// noise (issue 27): the segmenter draws the car short from 25 m and misses
/// it from 4 m, the estimate has drifted 0.97 m, and the spot it flies to
/// is 0.8 m from the car's roof. The land check's look round with the front
/// stereo pair sees the roof, finds no room in the driveway within its
/// slide, and holds: a failed delivery, never a touch.
fn black_car_episode(check: bool) -> doorstep::episode::EpisodeResult {
    let seed = 90028;
    let mut s = spec(
        generate(seed, &GeneratorParams::default()),
        seed,
        DeliveryTarget::FrontPaved,
        Vec2::ZERO,
        25.0,
    );
    s.flight = FlightConfig::default();
    s.segmenter = SegmenterKind::Unet;
    s.mission.land.check = check;
    run_episode(&s).unwrap().result
}

#[test]
fn the_land_check_holds_beside_the_black_car_it_sees() {
    let r = black_car_episode(true);
    assert!(!r.collision, "{r:#?}");
    match &r.mission_outcome {
        Some(MissionOutcome::NoSafeSpot { detail }) => {
            assert!(detail.contains("the land check"), "{detail}");
            assert!(r.release_point.is_none(), "{r:#?}");
        }
        _ => assert!(r.success, "neither a hold nor a delivery: {r:#?}"),
    }
}

/// The same flight without the check touches the car, and the report
/// names it as the scene file holds it, not "the ground" it stands on.
#[test]
fn without_the_land_check_the_black_car_is_touched_and_named() {
    let r = black_car_episode(false);
    assert!(r.collision, "the case no longer touches the car: {r:#?}");
    let failure = r.failure.clone().unwrap_or_default();
    assert!(
        failure.contains("collision with car (lots[1].cars[1])"),
        "{failure}"
    );
}
