//! Ground-truth queries on a hand-made scene (tests/fixtures/one_house.json)
//! whose answers can be worked out on paper: a street along x at y = 0 (road
//! 8 m, sidewalks 2 m), one lot x in [-10, 10], y in [6, 40], a 12 x 10 m house
//! facing south (front facade y = 15), a garage at x in [6, 9.5], y in [15, 21].

#![allow(clippy::unwrap_used, clippy::expect_used)]

use doorstep_sim::world::{DoorKind, Region, RegionHit, Scene};
use glam::{Vec2, Vec3};

const FIXTURE: &str = include_str!("fixtures/one_house.json");

fn scene() -> Scene {
    Scene::from_json_str(FIXTURE, "one_house.json").unwrap()
}

fn region(s: &Scene, x: f32, y: f32) -> RegionHit {
    s.region_at(Vec2::new(x, y))
}

#[test]
fn regions_have_known_answers() {
    let s = scene();
    let on_lot = |region| RegionHit {
        lot: Some(0),
        region,
    };
    let off = |region| RegionHit { lot: None, region };
    assert_eq!(region(&s, 0.0, 0.0), off(Region::Road));
    assert_eq!(region(&s, 30.0, -3.9), off(Region::Road));
    assert_eq!(region(&s, 0.0, 5.0), off(Region::Sidewalk));
    assert_eq!(region(&s, 8.0, -5.5), off(Region::Sidewalk));
    assert_eq!(region(&s, 0.0, 10.0), on_lot(Region::FrontPaved)); // walkway
    assert_eq!(region(&s, 8.0, 12.0), on_lot(Region::FrontPaved)); // driveway
    assert_eq!(region(&s, -5.0, 10.0), on_lot(Region::FrontYard));
    // Under the roof overhang in front of the facade is still front yard.
    assert_eq!(region(&s, -5.0, 14.8), on_lot(Region::FrontYard));
    assert_eq!(region(&s, 0.0, 20.0), on_lot(Region::House));
    assert_eq!(region(&s, 8.0, 18.0), on_lot(Region::House)); // garage
    assert_eq!(region(&s, -8.0, 20.0), on_lot(Region::SideYard));
    assert_eq!(region(&s, 8.0, 23.0), on_lot(Region::SideYard)); // behind the garage
    assert_eq!(region(&s, -5.0, 30.0), on_lot(Region::BackYard));
    assert_eq!(region(&s, 50.0, 20.0), off(Region::Other));
    assert_eq!(region(&s, 0.0, 41.0), off(Region::Other));
}

#[test]
fn doors_and_drop_point() {
    let s = scene();
    let doors = s.doors(0);
    assert_eq!(doors.len(), 3);
    let front = s.front_door(0).unwrap();
    assert_eq!(front.kind, DoorKind::Front);
    assert!(
        front.center.distance(Vec3::new(0.0, 15.0, 1.05)) < 1e-5,
        "{}",
        front.center
    );
    assert!(front.outward_normal.distance(Vec3::new(0.0, -1.0, 0.0)) < 1e-5);
    let garage = doors.iter().find(|d| d.kind == DoorKind::Garage).unwrap();
    assert!(garage.outward_normal.distance(Vec3::new(0.0, -1.0, 0.0)) < 1e-5);
    let back = doors.iter().find(|d| d.kind == DoorKind::Back).unwrap();
    assert!(back.outward_normal.distance(Vec3::new(0.0, 1.0, 0.0)) < 1e-5);
    let drop = s.drop_point(0).unwrap();
    assert!(drop.distance(Vec3::new(0.0, 14.0, 0.0)) < 1e-5, "{drop}");
    assert!(s.drop_point(7).is_none());
    assert!(s.doors(7).is_empty());
}

#[test]
fn a_recessed_door_moves_centre_and_drop_point_in() {
    let text = FIXTURE.replace(
        r#""position": [0.0, 15.0], "width_m": 1.0,"#,
        r#""position": [0.0, 15.0], "recess_m": 0.5, "width_m": 1.0,"#,
    );
    let s = Scene::from_json_str(&text, "recessed").unwrap();
    let d = s.front_door(0).unwrap();
    assert!(d.center.distance(Vec3::new(0.0, 15.5, 1.05)) < 1e-5);
    assert!(s.drop_point(0).unwrap().distance(Vec3::new(0.0, 14.5, 0.0)) < 1e-5);
}

#[test]
fn house_frame() {
    let s = scene();
    let (front, side) = s.house_axes(0).unwrap();
    assert!(front.distance(Vec2::new(0.0, -1.0)) < 1e-6);
    assert!(side.distance(Vec2::new(1.0, 0.0)) < 1e-6);
    // Box over the house (x -6..6, y 15..25) and garage (x 6..9.5, y 15..21).
    assert!(s.house_center(0).unwrap().distance(Vec2::new(1.75, 20.0)) < 1e-4);
    assert!(s.house_half_size(0).unwrap().distance(Vec2::new(5.0, 7.75)) < 1e-4);
    assert!(s.house_center(3).is_none());
}

#[test]
fn obstacle_clearance_has_known_answers() {
    let s = scene();
    let c = |x: f32, y: f32| s.obstacle_clearance_2d(Vec2::new(x, y));
    // Nearest: the tree canopy (centre (-8, 8), r 1): sqrt(13) - 1.
    assert!((c(-5.0, 10.0) - (13f32.sqrt() - 1.0)).abs() < 1e-4);
    // In the middle of the front lawn, the roof edge (y = 14.5) is 3.5 m away.
    assert!((c(-3.0, 11.0) - 3.5).abs() < 1e-4, "{}", c(-3.0, 11.0));
    // Under the overhang, inside the house, on the car: zero.
    assert_eq!(c(-3.0, 14.8), 0.0);
    assert_eq!(c(0.0, 20.0), 0.0);
    assert_eq!(c(7.75, 10.0), 0.0);
    // Beside the car (half width 0.9 around x = 7.75): 1 m from its side.
    assert!((c(5.85, 10.0) - 1.0).abs() < 1e-4, "{}", c(5.85, 10.0));
    // Bush at (5, 35) r 0.8; the fence at y = 39.9 is farther.
    assert!((c(5.0, 37.0) - 1.2).abs() < 1e-4, "{}", c(5.0, 37.0));
    // Fence (x = -9.9, half thickness 0.05).
    assert!((c(-8.0, 32.0) - 1.85).abs() < 1e-4, "{}", c(-8.0, 32.0));
    // Garage roof: overhang 0.3 past x = 9.5.
    assert!((c(9.95, 18.0) - 0.15).abs() < 1e-4, "{}", c(9.95, 18.0));
}

#[test]
fn generated_drop_points_are_in_front_of_their_doors() {
    use doorstep_sim::generate::{GeneratorParams, generate};
    for seed in 1..=40 {
        let s = generate(seed, &GeneratorParams::default());
        for lot in 0..s.lots.len() as u32 {
            let d = s.front_door(lot).unwrap();
            let drop = s.drop_point(lot).unwrap();
            assert_eq!(drop.z, 0.0);
            let v = drop - Vec3::new(d.center.x, d.center.y, 0.0);
            assert!((v.length() - 1.0).abs() < 1e-4);
            assert!(v.normalize().dot(d.outward_normal) > 0.9999);
            // A step back from the door centre is inside the house.
            let inside = d.center.truncate() - d.outward_normal.truncate() * 0.3;
            assert_eq!(
                s.region_at(inside).region,
                Region::House,
                "seed {seed} lot {lot}"
            );
        }
    }
}

#[test]
fn room_in_a_region_is_bounded_by_the_house_the_fences_and_the_trees() {
    use doorstep_sim::scoring::{ROOM_GRID_M, best_room_in_region};
    use doorstep_sim::world::Tree;
    let mut s = scene();
    // The back yard is y in (25, 40) between fences at x = +-9.9 and
    // y = 39.9: no point is more than half its 14.9 m depth from the house
    // or the back fence.
    let back = best_room_in_region(&s, Region::BackYard).unwrap();
    assert!(back > 6.0 && back <= 7.45 + ROOM_GRID_M, "{back}");
    let front = best_room_in_region(&s, Region::FrontYard).unwrap();
    assert!((2.5..=9.0 + ROOM_GRID_M).contains(&front), "{front}");
    // Trees every 3 m with 1 m canopies leave no point 2.5 m from everything.
    for i in 0..7 {
        for j in 0..5 {
            s.lots[0].trees.push(Tree {
                position: Vec2::new(-9.0 + 3.0 * i as f32, 27.0 + 3.0 * j as f32),
                trunk_radius_m: 0.2,
                canopy_base_m: 2.0,
                height_m: 6.0,
                canopy_radius_m: 1.0,
                lobes: 1,
            });
        }
    }
    let crowded = best_room_in_region(&s, Region::BackYard).unwrap();
    assert!(crowded < 2.5, "{crowded}");
    // A region the lot does not have.
    assert_eq!(best_room_in_region(&s, Region::Road), None);
}
