//! Synthetic aerial-like scenes for the tests: a grass lot, a paved road strip,
//! a grey roof rectangle (half of it darkened, as if in shadow) and a tree blob.

use doorstep_core::dataset::{SampleInfo, Split};
use doorstep_core::{AerialClass, LabelMap, RgbImage};
use doorstep_perception::data::Sample;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// One synthetic sample of side `n`.
#[allow(dead_code)]
pub fn synthetic_sample(seed: u64, n: usize, split: Split) -> Sample {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let road_v = rng.random_range(0..n / 4);
    let (rx, ry) = (
        rng.random_range(n / 4..n / 2),
        rng.random_range(n / 3..n / 2),
    );
    let (rw, rh) = (
        rng.random_range(n / 5..n / 3),
        rng.random_range(n / 5..n / 3),
    );
    let (tx, ty, tr) = (
        rng.random_range(0..n) as f32,
        rng.random_range(n / 2..n) as f32,
        rng.random_range(2..n / 6 + 3) as f32,
    );
    let class_at = |u: usize, v: usize| {
        let (fu, fv) = (u as f32, v as f32);
        if ((fu - tx).powi(2) + (fv - ty).powi(2)).sqrt() < tr {
            AerialClass::Tree
        } else if u >= rx && u < rx + rw && v >= ry && v < ry + rh {
            AerialClass::Roof
        } else if v >= road_v && v < road_v + n / 8 {
            AerialClass::Paved
        } else {
            AerialClass::Grass
        }
    };
    let labels = LabelMap::from_fn(n, n, class_at);
    let mut shadow = vec![false; n * n];
    let image = RgbImage::from_fn(n as u32, n as u32, |u, v| {
        let (u, v) = (u as usize, v as usize);
        let base: [f32; 3] = match class_at(u, v) {
            AerialClass::Roof => [120.0, 110.0, 105.0],
            AerialClass::Paved => [150.0, 150.0, 155.0],
            AerialClass::Tree => [30.0, 75.0, 25.0],
            _ => [70.0, 140.0, 60.0],
        };
        let shaded = class_at(u, v) == AerialClass::Roof && u < rx + rw / 2;
        shadow[v * n + u] = shaded;
        let k = if shaded { 0.55 } else { 1.0 };
        let jitter: f32 = rng.random_range(-12.0..12.0);
        image::Rgb(base.map(|c| (c * k + jitter).clamp(0.0, 255.0) as u8))
    });
    Sample {
        image,
        labels,
        shadow: Some(shadow),
        image_full: None,
        labels_full: None,
        info: SampleInfo {
            image: String::new(),
            label: String::new(),
            shadow: None,
            image_full: None,
            label_full: None,
            split,
            seed,
            height_m: 25.0,
            hfov_deg: 90.0,
            yaw_rad: 0.0,
            sun_elevation_rad: 0.8,
        },
    }
}

/// A fresh temporary directory for one test.
#[allow(dead_code)]
pub fn temp_dir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("doorstep-perception-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}
