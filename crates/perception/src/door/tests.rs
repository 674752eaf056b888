//! The door's pose and its fusion on synthetic walls with known answers.

use super::*;
use crate::stereo::DisparityMap;
use doorstep_core::{DepthImage, Intrinsics, Pose, T_BODY_FRONTCAM, Transform};
use glam::{Quat, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const W: usize = 320;
const H: usize = 240;

fn intrinsics() -> Intrinsics {
    Intrinsics::from_hfov(W as u32, H as u32, 90f32.to_radians())
}

fn camera() -> Transform {
    Pose::new(Vec3::new(0.0, 0.0, 2.0), 0.0)
        .to_transform()
        .compose(&T_BODY_FRONTCAM)
}

/// A wall through `wall_point` with outward normal `normal`, flat ground at
/// z = 0, a 1 m x 2 m door flush in the wall centred `along` m to its side.
struct Scene {
    wall_point: Vec3,
    normal: Vec3,
    door_center: Vec3,
}

impl Scene {
    fn new(distance_m: f32, yaw_deg: f32, along: f32) -> Self {
        let normal = Quat::from_rotation_z(yaw_deg.to_radians()) * -Vec3::X;
        let wall_point = Vec3::new(distance_m, 0.0, 0.0);
        let tangent = Vec3::Z.cross(normal);
        Self {
            wall_point,
            normal,
            door_center: wall_point + tangent * along + Vec3::Z,
        }
    }

    /// Depth along the optical axis of every pixel: `noise_m` of Gaussian
    /// noise, and `outliers` of the pixels replaced by anything in 0.5-8 m.
    fn depth(&self, t: &Transform, noise_m: f32, outliers: f64, seed: u64) -> DepthImage {
        let k = intrinsics();
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let origin = t.translation;
        let mut data = Vec::with_capacity(W * H);
        for v in 0..H {
            for u in 0..W {
                let d = t.transform_vector(k.back_project(u as f32 + 0.5, v as f32 + 0.5, 1.0));
                let along_normal = self.normal.dot(d);
                let t_wall = if along_normal < 0.0 {
                    self.normal.dot(self.wall_point - origin) / along_normal
                } else {
                    f32::INFINITY
                };
                let t_ground = if d.z < 0.0 {
                    -origin.z / d.z
                } else {
                    f32::INFINITY
                };
                let mut z = t_wall.min(t_ground);
                // Box-Muller.
                let (a, b): (f32, f32) = (rng.random_range(1e-7..1.0), rng.random_range(0.0..1.0));
                z += noise_m * (-2.0 * a.ln()).sqrt() * (std::f32::consts::TAU * b).cos();
                if rng.random_bool(outliers) {
                    z = rng.random_range(0.5..8.0);
                }
                data.push(z);
            }
        }
        DepthImage {
            width: W,
            height: H,
            data,
        }
    }

    /// The door's box in the image.
    fn door_box(&self, t: &Transform) -> ImageBox {
        let k = intrinsics();
        let tangent = Vec3::Z.cross(self.normal);
        let mut b = ImageBox {
            u_min: f32::INFINITY,
            v_min: f32::INFINITY,
            u_max: f32::NEG_INFINITY,
            v_max: f32::NEG_INFINITY,
        };
        for (s, h) in [(-0.5, -1.0), (0.5, -1.0), (-0.5, 1.0), (0.5, 1.0)] {
            let p = self.door_center + tangent * s + Vec3::Z * h;
            let (u, v) = k
                .project(t.inverse().transform_point(p))
                .unwrap_or((f32::NAN, f32::NAN));
            b.u_min = b.u_min.min(u);
            b.v_min = b.v_min.min(v);
            b.u_max = b.u_max.max(u);
            b.v_max = b.v_max.max(v);
        }
        b
    }

    /// Where the ray through the box centre meets the wall.
    fn expected_point(&self, t: &Transform, bbox: &ImageBox) -> Vec3 {
        let c = bbox.center();
        let d = t.transform_vector(intrinsics().ray(c.x, c.y));
        let s = self.normal.dot(self.wall_point - t.translation) / self.normal.dot(d);
        t.translation + d * s
    }
}

#[test]
fn a_noisy_wall_with_outliers_gives_the_door_within_3_deg_and_5_cm() {
    let t = camera();
    for (i, (dist, yaw, along)) in [(3.0, 0.0, 0.0), (3.5, 25.0, 0.4), (2.5, -30.0, -0.3)]
        .into_iter()
        .enumerate()
    {
        let scene = Scene::new(dist, yaw, along);
        let depth = scene.depth(&t, 0.015, 0.2, 7 + i as u64);
        let bbox = scene.door_box(&t);
        let pose = estimate_door_pose(&bbox, &depth, &intrinsics(), &t, &DoorPoseConfig::default())
            .unwrap();
        let angle = pose.normal_world.angle_between(scene.normal).to_degrees();
        let want = scene.expected_point(&t, &bbox);
        let err = pose.point_world.distance(want);
        assert!(angle < 3.0, "scene {i}: normal off by {angle} deg");
        assert!(
            err < 0.05,
            "scene {i}: point off by {err} m ({} vs {want})",
            pose.point_world
        );
        // The box's centre is the door's centre up to perspective.
        let off_centre = (pose.point_world - scene.door_center).length();
        assert!(
            off_centre < 0.15,
            "scene {i}: {off_centre} m from the door's centre"
        );
        assert!(
            pose.tilt_deg < 3.0 && pose.fit.inliers * 10 >= pose.fit.points * 7,
            "scene {i}"
        );
    }
}

#[test]
fn the_ground_sparse_depth_and_bad_boxes_are_refused_by_name() {
    let t = camera();
    let scene = Scene::new(4.0, 0.0, 0.0);
    let depth = scene.depth(&t, 0.01, 0.0, 1);
    let config = DoorPoseConfig::default();
    // A box on the lawn below the wall: the fitted plane is the ground.
    let lawn = ImageBox {
        u_min: 120.0,
        v_min: 200.0,
        u_max: 200.0,
        v_max: 240.0,
    };
    let e = estimate_door_pose(&lawn, &depth, &intrinsics(), &t, &config).unwrap_err();
    assert!(
        matches!(e, DoorError::NotVertical { tilt_deg, .. } if tilt_deg > 80.0),
        "{e}"
    );
    let none = DepthImage {
        width: W,
        height: H,
        data: vec![f32::NAN; W * H],
    };
    let bbox = scene.door_box(&t);
    assert!(matches!(
        estimate_door_pose(&bbox, &none, &intrinsics(), &t, &config),
        Err(DoorError::TooFewPoints { found: 0, .. })
    ));
    let off = ImageBox {
        u_min: 400.0,
        v_min: 10.0,
        u_max: 420.0,
        v_max: 40.0,
    };
    assert!(matches!(
        estimate_door_pose(&off, &depth, &intrinsics(), &t, &config),
        Err(DoorError::BadBox { .. })
    ));
    let inverted = ImageBox { u_max: 0.0, ..bbox };
    assert!(matches!(
        estimate_door_pose(&inverted, &depth, &intrinsics(), &t, &config),
        Err(DoorError::BadBox { .. })
    ));
    let half = Intrinsics::from_hfov(W as u32 / 2, H as u32 / 2, 90f32.to_radians());
    assert!(matches!(
        estimate_door_pose(&bbox, &depth, &half, &t, &config),
        Err(DoorError::SizeMismatch { .. })
    ));
    // Pure noise: no plane holds enough of it.
    let noise = scene.depth(&t, 0.0, 1.0, 2);
    let e = estimate_door_pose(&bbox, &noise, &intrinsics(), &t, &config).unwrap_err();
    assert!(
        matches!(e, DoorError::NoPlane { .. } | DoorError::NotVertical { .. }),
        "{e}"
    );
}

#[test]
fn disparity_reads_as_depth() {
    let disparity = DisparityMap {
        width: 2,
        height: 1,
        data: vec![8.0, f32::NAN],
    };
    let d = DisparityDepth {
        disparity: &disparity,
        fx_baseline: 160.0 * 0.12,
    };
    assert_eq!(d.size(), (2, 1));
    assert!((d.depth_m(0, 0).unwrap() - 2.4).abs() < 1e-6);
    assert_eq!(d.depth_m(1, 0), None);
    assert_eq!(d.depth_m(5, 0), None);
}

fn observation(rng: &mut ChaCha8Rng, point: Vec3, normal: Vec3, spread_m: f32) -> DoorObservation {
    let mut jitter = || rng.random_range(-spread_m..spread_m);
    let p = point + Vec3::new(jitter(), jitter(), jitter());
    let turn = Quat::from_rotation_z(jitter() * 0.3);
    DoorObservation {
        stamp_s: 0.0,
        point_world: p,
        normal_world: turn * normal,
        // The camera 3 m out in front of the door: every frame weighs 1.
        viewpoint_world: point + normal * NEAR_RANGE_M,
    }
}

#[test]
fn one_bad_frame_does_not_move_the_fused_door() {
    let (point, normal) = (Vec3::new(4.0, 1.0, 1.0), -Vec3::X);
    let bad = DoorObservation {
        stamp_s: 0.0,
        point_world: point + Vec3::new(0.9, -0.6, 0.4),
        normal_world: normal,
        viewpoint_world: Vec3::ZERO,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut track = DoorTrack::new(DoorTrackConfig::default()).unwrap();
    for _ in 0..5 {
        assert_eq!(
            track
                .observe(observation(&mut rng, point, normal, 0.03))
                .unwrap(),
            TrackDecision::Accepted
        );
    }
    let before = track.estimate().unwrap();
    let decision = track.observe(bad).unwrap();
    assert!(
        matches!(decision, TrackDecision::RejectedPoint { distance_m, .. } if distance_m > 1.0),
        "{decision:?}"
    );
    let after = track.estimate().unwrap();
    assert!(after.point_world.distance(before.point_world) < 0.03);
    assert_eq!((after.kept, after.rejected), (5, 1));
    // A frame whose normal swung round is refused too.
    let swung = DoorObservation {
        normal_world: Quat::from_rotation_z(0.8) * normal,
        ..observation(&mut rng, point, normal, 0.01)
    };
    assert!(matches!(
        track.observe(swung).unwrap(),
        TrackDecision::RejectedNormal { .. }
    ));
    for _ in 0..5 {
        track
            .observe(observation(&mut rng, point, normal, 0.03))
            .unwrap();
    }
    let e = track.estimate().unwrap();
    assert!(e.point_world.distance(point) < 0.03, "{}", e.point_world);
    assert!(e.normal_world.angle_between(normal).to_degrees() < 2.0);
    assert_eq!(e.agreeing, 10);
    // The drop point: 1 m out along the normal, on the ground.
    let drop = e.drop_point(DROP_OFFSET_M, 0.0).unwrap();
    assert!((drop - Vec3::new(e.point_world.x - 1.0, e.point_world.y, 0.0)).length() < 0.01);
}

#[test]
fn a_bad_first_frame_is_outvoted() {
    let (point, normal) = (Vec3::new(-2.0, 5.0, 1.0), Vec3::Y);
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut track = DoorTrack::new(DoorTrackConfig::default()).unwrap();
    track
        .observe(DoorObservation {
            stamp_s: 0.0,
            point_world: point + Vec3::new(1.5, 0.7, 0.0),
            normal_world: normal,
            viewpoint_world: Vec3::ZERO,
        })
        .unwrap();
    for _ in 0..6 {
        track
            .observe(observation(&mut rng, point, normal, 0.03))
            .unwrap();
    }
    let e = track.estimate().unwrap();
    assert!(e.point_world.distance(point) < 0.03, "{}", e.point_world);
    assert_eq!((e.kept, e.agreeing), (7, 6));
    assert!(
        track
            .observe(DoorObservation {
                point_world: Vec3::NAN,
                ..bad_obs()
            })
            .is_err()
    );
    assert!(
        DoorTrack::new(DoorTrackConfig {
            min_gate_m: 0.0,
            ..DoorTrackConfig::default()
        })
        .is_err()
    );
}

#[test]
fn a_track_seeded_wrong_by_its_first_frames_starts_again_from_the_nearer_ones() {
    // The first three frames, from far away, agree on a point 1 m off; every
    // frame since says the door is elsewhere (seen this way on paper-20
    // house 16 before the track could start again).
    let (point, normal) = (Vec3::new(-18.0, 8.3, 1.05), Vec3::X);
    let wrong = point + Vec3::new(1.0, -0.15, 0.1);
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    let mut track = DoorTrack::new(DoorTrackConfig::default()).unwrap();
    for _ in 0..3 {
        track
            .observe(observation(&mut rng, wrong, normal, 0.02))
            .unwrap();
    }
    let mut decisions = Vec::new();
    for _ in 0..8 {
        decisions.push(
            track
                .observe(observation(&mut rng, point, normal, 0.05))
                .unwrap(),
        );
    }
    assert!(
        matches!(decisions[0], TrackDecision::RejectedPoint { .. }),
        "the gate holds at first: {decisions:?}"
    );
    let e = track.estimate().unwrap();
    assert!(e.point_world.distance(point) < 0.08, "{}", e.point_world);
    // Once moved, the wrong ones are the outliers.
    assert!(matches!(
        track
            .observe(observation(&mut rng, wrong, normal, 0.02))
            .unwrap(),
        TrackDecision::RejectedPoint { .. }
    ));
}

#[test]
fn a_cleared_track_forgets_its_door_and_takes_the_next_one_from_nothing() {
    let (wrong, normal) = (Vec3::new(3.0, -1.0, 1.4), Vec3::Y);
    let point = Vec3::new(-4.0, 2.0, 1.0);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut track = DoorTrack::new(DoorTrackConfig::default()).unwrap();
    for _ in 0..4 {
        track
            .observe(observation(&mut rng, wrong, normal, 0.02))
            .unwrap();
    }
    assert!(matches!(
        track
            .observe(observation(&mut rng, point, normal, 0.02))
            .unwrap(),
        TrackDecision::RejectedPoint { .. }
    ));
    track.clear();
    assert!(track.is_empty() && track.estimate().is_none());
    // The next door is not gated against the forgotten one.
    assert_eq!(
        track
            .observe(observation(&mut rng, point, normal, 0.02))
            .unwrap(),
        TrackDecision::Accepted
    );
    let e = track.estimate().unwrap();
    assert!(e.point_world.distance(point) < 0.05, "{}", e.point_world);
    assert_eq!((e.kept, e.rejected), (1, 0));
}

#[test]
fn nearer_frames_outweigh_more_frames_from_farther() {
    // Four frames from 6.3-8.8 m agree on a patch of siding; two from
    // 5.0 and 5.8 m see the door 3.7 m away (door-8441's house 8454).
    let (door, normal) = (
        Vec3::new(13.9, -17.1, 1.0),
        Vec3::new(-0.7, 0.7, 0.0).normalize(),
    );
    let patch = Vec3::new(10.0, -15.4, 0.8);
    let mut rng = ChaCha8Rng::seed_from_u64(8454);
    let mut track = DoorTrack::new(DoorTrackConfig::default()).unwrap();
    let at = |o: DoorObservation, range_m: f32| DoorObservation {
        viewpoint_world: o.point_world + normal * range_m,
        ..o
    };
    for range in [7.9, 8.8, 6.8, 6.3] {
        let o = observation(&mut rng, patch, normal, 0.05);
        track.observe(at(o, range)).unwrap();
    }
    let mut decisions = Vec::new();
    for range in [5.0, 5.8] {
        let o = observation(&mut rng, door, normal, 0.05);
        decisions.push(track.observe(at(o, range)).unwrap());
    }
    assert!(
        matches!(decisions[0], TrackDecision::RejectedPoint { .. }),
        "the gate holds at first: {decisions:?}"
    );
    let e = track.estimate().unwrap();
    assert!(e.point_world.distance(door) < 0.1, "{}", e.point_world);
    // By count alone (every frame from near) the four hold.
    let mut by_count = DoorTrack::new(DoorTrackConfig::default()).unwrap();
    for _ in 0..4 {
        let o = observation(&mut rng, patch, normal, 0.05);
        by_count.observe(at(o, 2.0)).unwrap();
    }
    for _ in 0..2 {
        let o = observation(&mut rng, door, normal, 0.05);
        by_count.observe(at(o, 2.0)).unwrap();
    }
    let e = by_count.estimate().unwrap();
    assert!(e.point_world.distance(patch) < 0.1, "{}", e.point_world);
    let six_m = DoorObservation {
        viewpoint_world: Vec3::new(6.0, 0.0, 0.0),
        ..bad_obs()
    };
    assert!((six_m.weight() - 0.0625).abs() < 1e-6);
}

#[test]
fn the_estimate_says_how_far_apart_its_viewpoints_were() {
    let (point, normal) = (Vec3::new(4.0, 1.0, 1.0), -Vec3::X);
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let mut track = DoorTrack::new(DoorTrackConfig::default()).unwrap();
    let from = |o: DoorObservation, x: f32, y: f32| DoorObservation {
        viewpoint_world: Vec3::new(x, y, 1.5),
        ..o
    };
    // Three frames from one place (0.1 m of drift between them).
    for dx in [0.0, 0.05, 0.1] {
        let o = observation(&mut rng, point, normal, 0.02);
        track.observe(from(o, dx, 0.0)).unwrap();
    }
    let e = track.estimate().unwrap();
    assert!(
        (e.viewpoint_spread_m - 0.1).abs() < 1e-5,
        "{}",
        e.viewpoint_spread_m
    );
    // One more from 0.8 m to the side.
    let o = observation(&mut rng, point, normal, 0.02);
    track.observe(from(o, 0.0, 0.8)).unwrap();
    let e = track.estimate().unwrap();
    assert!((e.viewpoint_spread_m - 0.1f32.hypot(0.8)).abs() < 1e-4);
    // A rejected frame's place does not count.
    let far = observation(&mut rng, point + Vec3::new(0.0, 3.0, 0.0), normal, 0.02);
    track.observe(from(far, 0.0, -5.0)).unwrap();
    assert!((track.estimate().unwrap().viewpoint_spread_m - 0.1f32.hypot(0.8)).abs() < 1e-4);
    // A viewpoint that is not finite is refused.
    let o = observation(&mut rng, point, normal, 0.02);
    assert!(track.observe(from(o, f32::NAN, 0.0)).is_err());
}

fn bad_obs() -> DoorObservation {
    DoorObservation {
        stamp_s: 0.0,
        point_world: Vec3::ZERO,
        normal_world: Vec3::X,
        viewpoint_world: Vec3::ZERO,
    }
}
