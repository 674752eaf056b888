//! The generator over many seeds: every scene validates, nothing overlaps,
//! output is deterministic, facing can be forced, yards have open spots, and
//! the paper-20 suite covers every door placement and both open and
//! cluttered fronts.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use doorstep_sim::generate::{
    DEFAULT_SEED, FrontClutter, GeneratorParams, PAPER_20, generate, paper20_table, summarize,
};
use doorstep_sim::world::{DoorKind, DoorPlacement, Region, Scene, plane};
use glam::Vec2;

/// The descent needs 2.5 m clearance (paper); ask for half a metre more.
const OPEN_SPOT_CLEARANCE_M: f32 = 3.0;

#[test]
fn seeds_1_to_200_validate_and_nothing_overlaps() {
    let params = GeneratorParams::default();
    for seed in 1..=200 {
        let scene = generate(seed, &params);
        if let Err(e) = scene.validate() {
            panic!("seed {seed}: {e}");
        }
        for (i, lot) in scene.lots.iter().enumerate() {
            let parts: Vec<Vec<Vec2>> = lot
                .house
                .body_parts()
                .into_iter()
                .map(|p| p.polygon)
                .collect();
            for c in &lot.cars {
                for p in &parts {
                    assert!(
                        !plane::polygons_overlap(&c.polygon(), p, 0.01),
                        "seed {seed} lot {i}: a car overlaps the house"
                    );
                }
                let hit = scene.region_at(c.position);
                assert_eq!(
                    hit.region,
                    Region::FrontPaved,
                    "seed {seed} lot {i}: car off the driveway"
                );
            }
            for t in &lot.trees {
                assert!(
                    parts
                        .iter()
                        .all(|p| plane::dist_point_polygon(t.position, p) > t.trunk_radius_m),
                    "seed {seed} lot {i}: a trunk inside the house"
                );
                assert_ne!(
                    scene.region_at(t.position).region,
                    Region::FrontPaved,
                    "seed {seed}: trunk on paving"
                );
            }
            for b in &lot.bushes {
                assert!(
                    parts
                        .iter()
                        .all(|p| plane::dist_point_polygon(b.position, p) >= b.radius_m),
                    "seed {seed} lot {i}: a bush inside the house"
                );
            }
            let drop = scene.drop_point(i as u32).unwrap().truncate();
            let region = scene.region_at(drop).region;
            assert!(
                !matches!(region, Region::House | Region::Road),
                "seed {seed} lot {i}: drop point in {region:?}"
            );
        }
        for c in &scene.street_cars {
            assert_eq!(
                scene.region_at(c.position).region,
                Region::Road,
                "seed {seed}: street car off the road"
            );
        }
    }
}

#[test]
fn same_seed_same_json_other_seed_other_scene() {
    let params = GeneratorParams::default();
    for seed in [1, 7, 123] {
        assert_eq!(
            generate(seed, &params).to_json_pretty(),
            generate(seed, &params).to_json_pretty()
        );
    }
    assert_ne!(generate(1, &params), generate(2, &params));
}

#[test]
fn json_round_trip_is_exact() {
    for seed in PAPER_20 {
        let scene = generate(seed, &GeneratorParams::default());
        let back = Scene::from_json_str(&scene.to_json_pretty(), "round-trip").unwrap();
        assert_eq!(back, scene, "seed {seed}");
    }
}

#[test]
fn paper20_covers_every_door_placement_and_both_front_kinds() {
    let params = GeneratorParams::default();
    let summaries: Vec<_> = PAPER_20
        .map(|seed| {
            let s = generate(seed, &params);
            summarize(&s, s.recipient()).unwrap()
        })
        .collect();
    for p in DoorPlacement::ALL {
        assert!(
            summaries.iter().any(|s| s.placement == Some(p)),
            "paper-20 lacks {p:?}"
        );
    }
    assert!(
        summaries.iter().any(|s| s.clutter == FrontClutter::Open),
        "no open front"
    );
    assert!(
        summaries
            .iter()
            .any(|s| s.clutter == FrontClutter::Cluttered),
        "no cluttered front"
    );
    assert!(
        summaries.iter().any(|s| s.shape == "L")
            && summaries.iter().any(|s| s.shape == "rectangle")
    );
}

#[test]
fn default_seed_has_a_plainly_visible_door() {
    let s = generate(DEFAULT_SEED, &GeneratorParams::default());
    let d = s.front_door(s.recipient()).unwrap();
    assert_eq!(d.placement, Some(DoorPlacement::PlainSight));
    let (front, _) = s.house_axes(s.recipient()).unwrap();
    assert!(d.outward_normal.truncate().dot(front) > 0.99);
}

#[test]
fn forced_facing_turns_the_whole_neighborhood() {
    for k in 0..4 {
        let facing = k as f32 * std::f32::consts::FRAC_PI_2;
        for seed in [3, 9] {
            let s = generate(seed, &GeneratorParams::facing(facing));
            let r = s.recipient();
            let (front, side) = s.house_axes(r).unwrap();
            assert!(
                front.distance(Vec2::from_angle(facing)) < 1e-4,
                "seed {seed} facing {facing}"
            );
            assert!(front.dot(side).abs() < 1e-5);
            // The street is in front: stepping from the house centre along the
            // front direction reaches the road.
            let c = s.house_center(r).unwrap();
            let reaches_road =
                (0..120).any(|i| s.region_at(c + front * (i as f32 * 0.5)).region == Region::Road);
            assert!(reaches_road, "seed {seed}: no road in front");
            for d in s.doors(r) {
                if d.kind == DoorKind::Garage || d.placement == Some(DoorPlacement::PlainSight) {
                    assert!(d.outward_normal.truncate().dot(front) > 0.99);
                }
            }
        }
    }
}

/// Best clearance of a grid point in the recipient's `region` (0.25 m grid).
fn best_spot(scene: &Scene, region: Region) -> f32 {
    let r = scene.recipient();
    let lot = &scene.lots[r as usize];
    let obstacles = scene.obstacle_footprints();
    let (lo, hi) = lot.boundary.iter().fold(
        (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN)),
        |(a, b), p| (a.min(*p), b.max(*p)),
    );
    let mut best = 0.0f32;
    let step = 0.25;
    let (nx, ny) = (
        ((hi.x - lo.x) / step) as usize,
        ((hi.y - lo.y) / step) as usize,
    );
    for i in 0..=nx {
        for j in 0..=ny {
            let p = lo + Vec2::new(i as f32, j as f32) * step;
            let hit = scene.region_at(p);
            if hit.lot == Some(r) && hit.region == region {
                let c = obstacles
                    .iter()
                    .map(|o| o.distance(p))
                    .fold(f32::INFINITY, f32::min);
                best = best.max(c);
            }
        }
    }
    best
}

#[test]
fn most_front_and_back_yards_have_an_open_spot() {
    let params = GeneratorParams::default();
    let seeds = 1..=100u64;
    let n = seeds.clone().count() as f32;
    let (mut front_ok, mut back_ok) = (0, 0);
    let mut front_fail = Vec::new();
    for seed in seeds {
        let s = generate(seed, &params);
        if best_spot(&s, Region::FrontYard) >= OPEN_SPOT_CLEARANCE_M {
            front_ok += 1;
        } else {
            front_fail.push(seed);
        }
        if best_spot(&s, Region::BackYard) >= OPEN_SPOT_CLEARANCE_M {
            back_ok += 1;
        }
    }
    println!(
        "open spot >= {OPEN_SPOT_CLEARANCE_M} m: front {front_ok}/{n}, back {back_ok}/{n}; front without: {front_fail:?}"
    );
    assert!(
        front_ok as f32 >= 0.85 * n,
        "front {front_ok}/{n}: {front_fail:?}"
    );
    assert!(back_ok as f32 >= 0.85 * n, "back {back_ok}/{n}");
}

#[test]
fn paper20_doc_is_current() {
    let doc = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/paper-20.md"
    ))
    .unwrap();
    assert!(
        doc.contains(&paper20_table()),
        "docs/paper-20.md is stale: regenerate it with `cargo run -p doorstep-sim --example paper20_table`"
    );
}

#[test]
fn generator_params_validate_and_bad_ones_never_panic() {
    assert!(GeneratorParams::default().validate().is_ok());
    let bad = [
        GeneratorParams {
            lot_width_m: [26.0, 16.0],
            ..Default::default()
        },
        GeneratorParams {
            p_fence: 1.5,
            ..Default::default()
        },
        GeneratorParams {
            door_placement_weights: [0.0; 4],
            ..Default::default()
        },
        GeneratorParams {
            road_width_m: [f32::NAN, 8.0],
            ..Default::default()
        },
        GeneratorParams {
            lots_per_side: 0,
            ..Default::default()
        },
        GeneratorParams {
            front_facing_rad: Some(f32::INFINITY),
            ..Default::default()
        },
        GeneratorParams {
            house_width_m: [-3.0, 40.0],
            wall_height_m: [0.0, 0.0],
            ..Default::default()
        },
    ];
    for p in &bad {
        let err = p.validate().unwrap_err();
        assert!(
            err.to_string().starts_with("generator parameter `"),
            "{err}"
        );
        // generate clamps instead of panicking.
        let _ = generate(4, p);
    }
    // Params round-trip through JSON and a file may leave fields out.
    let p: GeneratorParams = serde_json::from_str(r#"{"p_front_cluttered": 1.0}"#).unwrap();
    assert_eq!(p.p_front_cluttered, 1.0);
    assert_eq!(p.lot_width_m, GeneratorParams::default().lot_width_m);
}

#[test]
fn clutter_and_door_parameters_steer_the_generator() {
    let count = |params: &GeneratorParams, want: FrontClutter| {
        (1..=30u64)
            .filter(|s| {
                let sc = generate(*s, params);
                summarize(&sc, sc.recipient()).unwrap().clutter == want
            })
            .count()
    };
    let cluttered = GeneratorParams {
        p_front_cluttered: 1.0,
        ..Default::default()
    };
    let open = GeneratorParams {
        p_front_cluttered: 0.0,
        p_car_open_front: 0.0,
        ..Default::default()
    };
    assert_eq!(count(&open, FrontClutter::Open), 30);
    assert!(count(&cluttered, FrontClutter::Open) == 0);
    for (i, p) in DoorPlacement::ALL.iter().enumerate() {
        let mut w = [0.0; 4];
        w[i] = 1.0;
        let params = GeneratorParams {
            door_placement_weights: w,
            ..Default::default()
        };
        for seed in 1..=10 {
            let s = generate(seed, &params);
            assert_eq!(s.front_door(s.recipient()).unwrap().placement, Some(*p));
            s.validate().unwrap();
        }
    }
}
