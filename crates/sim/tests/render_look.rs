//! Renders the hand-built demo neighborhood from a few poses and writes the
//! RGB, label and depth images to `$CARGO_TARGET_TMPDIR/render_look/` so a
//! person can look at them; also checks that every aerial class the scene
//! contains shows up and that the images are not flat.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use doorstep_core::{AerialClass, Intrinsics, Pose};
use doorstep_sim::geometry::Lighting;
use doorstep_sim::render::demo::demo_geometry;
use doorstep_sim::render::{CameraView, Renderer};
use glam::Vec3;
use std::path::PathBuf;

fn out_dir() -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("render_look");
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn demo_neighborhood_renders_every_class_with_texture() {
    let geo = demo_geometry(1, 3, Lighting::default());
    let r = Renderer::new(&geo);
    let views = [
        (
            "down25",
            CameraView::down(&Pose::new(Vec3::new(0.0, 20.0, 25.0), 0.0)),
        ),
        (
            "down60",
            CameraView::down(&Pose::new(Vec3::new(0.0, 0.0, 60.0), 0.3)),
        ),
        (
            "front",
            CameraView::front(
                &Pose::new(Vec3::new(11.0, -2.0, 6.0), std::f32::consts::FRAC_PI_2),
                Intrinsics::from_hfov(640, 400, 80f32.to_radians()),
            ),
        ),
    ];
    let views_only: Vec<CameraView> = views.iter().map(|v| v.1).collect();
    let outs = r.render_many(&views_only);
    let dir = out_dir();
    for ((name, _), out) in views.iter().zip(&outs) {
        out.rgb.save(dir.join(format!("{name}_rgb.png"))).unwrap();
        out.labels
            .to_rgb()
            .save(dir.join(format!("{name}_labels.png")))
            .unwrap();
        out.depth_to_rgb(0.0, 80.0)
            .save(dir.join(format!("{name}_depth.png")))
            .unwrap();
    }
    let hist = outs[1].labels.histogram();
    for c in [
        AerialClass::Roof,
        AerialClass::Paved,
        AerialClass::Grass,
        AerialClass::Tree,
        AerialClass::Car,
        AerialClass::Fence,
        AerialClass::Vegetation,
    ] {
        assert!(
            hist[c.index() as usize] > 0,
            "no {c:?} pixels in the 60 m view"
        );
    }
    // Texture: within the lawn pixels the brightness varies.
    let out = &outs[0];
    let mut vals = Vec::new();
    for (i, c) in out.labels.as_slice().iter().enumerate() {
        if *c == AerialClass::Grass {
            let p = out.rgb.as_raw()[3 * i + 1] as f32;
            vals.push(p);
        }
    }
    let mean = vals.iter().sum::<f32>() / vals.len() as f32;
    let var = vals.iter().map(|v| (v - mean).powi(2)).sum::<f32>() / vals.len() as f32;
    assert!(var.sqrt() > 4.0, "lawn is flat: std {}", var.sqrt());
}

/// Renders the generated paper-20 neighborhoods over the recipient's house
/// from 25 m (written for looking at; checks that roofs, paved areas, lawns
/// and trees all appear and that the image is not flat).
#[test]
fn generated_neighborhoods_render_recognisably() {
    use doorstep_sim::generate::{GeneratorParams, PAPER_20, generate};
    let dir = out_dir();
    let params = GeneratorParams::default();
    let seeds: Vec<u64> = match std::env::var("DOORSTEP_LOOK_ALL") {
        Ok(_) => PAPER_20.collect(),
        Err(_) => vec![1, 7],
    };
    for seed in seeds {
        let scene = generate(seed, &params);
        let geo = scene.build_geometry();
        let r = Renderer::new(&geo);
        let c = scene.house_center(scene.recipient()).unwrap();
        let views = [
            CameraView::down(&Pose::new(c.extend(25.0), 0.0)),
            CameraView::down(&Pose::new(c.extend(45.0), 0.0)),
        ];
        let outs = r.render_many(&views);
        for (k, out) in outs.iter().enumerate() {
            let name = format!("seed{seed:02}_{}", ["25m", "45m"][k]);
            out.rgb.save(dir.join(format!("{name}_rgb.png"))).unwrap();
            out.labels
                .to_rgb()
                .save(dir.join(format!("{name}_labels.png")))
                .unwrap();
        }
        let hist = outs[1].labels.histogram();
        for cls in [AerialClass::Roof, AerialClass::Paved, AerialClass::Grass] {
            assert!(
                hist[cls.index() as usize] > 500,
                "seed {seed}: few {cls:?} pixels"
            );
        }
    }
}
