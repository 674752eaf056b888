#![allow(clippy::unwrap_used, clippy::expect_used)]
use super::*;

#[test]
fn thin_lines_fade_with_the_footprint() {
    // Seen up close, a 1.5 cm joint is fully dark at its centre.
    assert_eq!(line_coverage(3.0, 1.5, 0.015, 0.001), 1.0);
    // From far away it covers only part of the pixel.
    let c = line_coverage(3.0, 1.5, 0.015, 0.075);
    assert!((c - 0.2).abs() < 1e-6);
    assert_eq!(line_coverage(3.5, 1.5, 0.015, 0.075), 0.0);
    // Lines a pixel apart become their mean coverage (no moire).
    let m = line_coverage(0.0, 0.1, 0.01, 0.1);
    assert!((m - 0.1).abs() < 1e-6);
    assert!((line_coverage(0.05, 0.1, 0.01, 0.1) - 0.1).abs() < 1e-6);
}

#[test]
fn worley_finds_the_nearest_feature() {
    for i in 0..500 {
        let p = Vec3::new(
            i as f32 * 0.173,
            (i % 13) as f32 * 0.41,
            (i % 7) as f32 * 0.29,
        );
        let (f1, f2, c) = worley3(p, 3);
        assert!(f1 <= f2 && f1 >= 0.0);
        assert!(((c - p).length() - f1).abs() < 1e-4);
        // Feature points are within 0.15..0.85 of their cell, so the
        // nearest is never farther than the farthest corner of the 2x2x2 block.
        assert!(f1 < 3f32.sqrt());
    }
}

fn wall_point(kind: MaterialKind, x: f32, z: f32, footprint_m: f32) -> ShadePoint {
    // The outer face of a wall slab 10 m long, 3 m tall, along world x.
    ShadePoint {
        p: Vec3::new(x, 0.0, z),
        n: -Vec3::Y,
        to_eye: -Vec3::Y,
        footprint_m,
        material: Material {
            kind,
            albedo: [0.5, 0.6, 0.55],
            seed: 7,
        },
        frame: TexFrame::Box {
            q: Vec3::new(x, -0.1, z - 1.5),
            half: Vec3::new(5.0, 0.1, 1.5),
        },
    }
}

#[test]
fn siding_varies_along_a_course_and_has_butt_joints() {
    // Along a course (the stereo pair's epipolar line, seen from a metre:
    // 5 mm pixels) the siding's brightness changes: grain and butt joints.
    let z = 1.1;
    let v: Vec<f32> = (0..1600)
        .map(|i| {
            look(&wall_point(
                MaterialKind::Siding,
                -4.0 + i as f32 * 0.005,
                z,
                0.005,
            ))
            .albedo
            .y
        })
        .collect();
    let mean = v.iter().sum::<f32>() / v.len() as f32;
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / v.len() as f32).sqrt();
    assert!(sd > 0.02 * mean, "sd {sd} mean {mean}");
    // A joint is far darker than the board beside it.
    let min = v.iter().copied().fold(f32::INFINITY, f32::min);
    assert!(min < 0.75 * mean, "min {min} mean {mean}");
    // From the air (8 cm pixels) the wall is smooth along the course: no
    // joints, the look the shipped segmenter was trained on.
    let far: Vec<f32> = (0..100)
        .map(|i| {
            look(&wall_point(
                MaterialKind::Siding,
                -4.0 + i as f32 * 0.08,
                z,
                0.08,
            ))
            .albedo
            .y
        })
        .collect();
    for w in far.windows(2) {
        assert!((w[1] - w[0]).abs() < 0.03 * mean, "{w:?}");
    }
}

#[test]
fn a_door_shows_its_panels_up_close_and_averages_out_from_far() {
    let door = |x: f32, z: f32, fp: f32| {
        let mut sp = wall_point(MaterialKind::EntryDoor, x, z, fp);
        sp.frame = TexFrame::Box {
            q: Vec3::new(x, -0.03, z - 1.02),
            half: Vec3::new(0.46, 0.03, 1.02),
        };
        look(&sp)
    };
    let near: Vec<Vec3> = (0..90)
        .map(|i| door(-0.45 + i as f32 * 0.01, 0.5, 0.01).albedo)
        .collect();
    let spread = near.iter().map(|a| a.y).fold(0.0f32, f32::max)
        - near.iter().map(|a| a.y).fold(f32::INFINITY, f32::min);
    assert!(spread > 0.05, "{spread}");
    // The same line from 30 m (15 cm pixels) is smooth.
    let far: Vec<f32> = (0..90)
        .map(|i| door(-0.45 + i as f32 * 0.01, 0.5, 0.15).albedo.y)
        .collect();
    for w in far.windows(2) {
        assert!((w[1] - w[0]).abs() < 0.05, "{w:?}");
    }
    // The same seed, the same door.
    assert_eq!(door(0.1, 0.95, 0.01).albedo, door(0.1, 0.95, 0.01).albedo);
}
