//! The procedural neighborhood generator: `seed + GeneratorParams -> Scene`.
//!
//! A street runs between two rows of lots (`lots_per_side` each); the
//! recipient is the middle lot of the first row, with neighbors on both sides
//! and across the street. Every lot gets a house (rectangle or L, gable, hip
//! or flat roof, an attached garage with a driveway to the road, a front door
//! in one of the paper's four visibility cases with its walkway, a back door,
//! windows), lawns, bushes, trees, cars and a fenced back yard; the street gets
//! parked cars and street trees. The whole neighborhood is then turned by a
//! seed-drawn angle (or [`GeneratorParams::front_facing_rad`]) so fronts face
//! every direction.
//!
//! Deterministic: every random stream is a `ChaCha8Rng` seeded by
//! [`doorstep_core::rng::derive_seed`] from the seed and a stream name.
//!
//! ```
//! use doorstep_sim::generate::{generate, GeneratorParams, DEFAULT_SEED};
//! let a = generate(DEFAULT_SEED, &GeneratorParams::default());
//! let b = generate(DEFAULT_SEED, &GeneratorParams::default());
//! assert_eq!(a.to_json_pretty(), b.to_json_pretty());
//! assert!(a.validate().is_ok());
//! ```

mod lot;
mod params;
mod summary;

pub use params::{GenerateError, GeneratorParams, Range};
pub use summary::{FrontClutter, LotSummary, paper20_table, summarize};

use doorstep_core::rng::derive_seed;
use glam::{Mat2, Vec2};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::geometry::{Lighting, LotId};
use crate::world::{Car, Scene, Street, Tree};
use lot::{LotFrame, LotPlan};

/// The standard suite: seeds 1 to 20 with default parameters.
pub const PAPER_20: std::ops::RangeInclusive<u64> = 1..=20;

/// The development houses: seeds 101 to 120, default parameters. Choices
/// between variants (weights, planner settings) are made on these, so that
/// paper-20 stays a test the choices never saw. Disjoint from paper-20 and
/// from the segmenter's data (`doorstep dataset aerial` refuses both).
pub const DEV_20: std::ops::RangeInclusive<u64> = 101..=120;

/// The held-out development houses: seeds 121 to 160, default parameters.
/// The development houses have tuned the planner and chosen the shipped
/// weights, so a challenger flown there competes with an incumbent fitted
/// to their failures. These forty decide between an incumbent and a
/// challenger when dev cannot; no threshold is tuned on them, each use is
/// logged in EVALUATION.md, and `doorstep dataset aerial` refuses them too.
pub const FRESH_40: std::ops::RangeInclusive<u64> = 121..=160;

/// The tuning houses: seeds 201 to 260, default parameters. Twenty
/// development houses proved too few to tune the region planning on (it
/// came to fit their failures: 1 wrong release there, 20 on [`FRESH_40`]);
/// planner work is tuned on these sixty, and checked once on `FRESH_40`.
/// `doorstep dataset aerial` refuses them.
pub const TUNE_60: std::ops::RangeInclusive<u64> = 201..=260;

/// The second held-out houses: seeds 261 to 300, default parameters, opened
/// 2026-12-18 after [`FRESH_40`] had judged four challengers and one of its
/// episodes had shown a flaw worth fixing (a planner change prompted by a
/// `fresh` episode cannot be judged fairly on `fresh`). Used like
/// `FRESH_40`: nothing is tuned on them, each use is logged in
/// EVALUATION.md, and `doorstep dataset aerial` refuses them.
pub const HOLDOUT_40: std::ops::RangeInclusive<u64> = 261..=300;

/// The built-in default house: a rectangular house with its front door in
/// plain sight and an open front lawn (see docs/paper-20.md).
pub const DEFAULT_SEED: u64 = 11;

/// Grass strip between curb and sidewalk, when a street has one (m).
const VERGE_WIDTH_M: Range = [1.2, 2.2];
/// Probability that a street has a verge.
const P_VERGE: f64 = 0.6;
/// Sidewalk width (m).
const SIDEWALK_WIDTH_M: Range = [1.2, 1.8];
/// How far the road runs past the last lot (m).
const STREET_RUNOUT_M: f32 = 25.0;
/// Largest random shift of the far row along the street (m).
const FAR_ROW_SHIFT_M: f32 = 6.0;
/// Distance from a parked street car's centre to the curb (m).
const CURB_TO_PARKED_CAR_M: f32 = 1.1;
/// Minimum gap between parked street cars, centre to centre (m).
const PARKED_CAR_SPACING_M: f32 = 6.5;
/// Probability of a street tree in the verge in front of a lot.
const P_STREET_TREE: f64 = 0.35;

/// Draws uniformly from `r` (swapped if reversed; a non-finite range gives
/// its finite end, or 0).
pub(crate) fn draw(rng: &mut ChaCha8Rng, r: Range) -> f32 {
    let (lo, hi) = (r[0].min(r[1]), r[0].max(r[1]));
    match (lo.is_finite(), hi.is_finite()) {
        (true, true) if hi > lo => rng.random_range(lo..=hi),
        (true, _) => lo,
        (false, true) => hi,
        (false, false) => 0.0,
    }
}

/// A probability clamped to 0..1 (non-finite -> 0).
pub(crate) fn prob(p: f32) -> f64 {
    if p.is_finite() {
        f64::from(p.clamp(0.0, 1.0))
    } else {
        0.0
    }
}

/// Index drawn with the given relative weights (negative or non-finite
/// weights count as 0; all-zero draws uniformly).
pub(crate) fn weighted(rng: &mut ChaCha8Rng, weights: &[f32]) -> usize {
    let clean: Vec<f32> = weights
        .iter()
        .map(|w| if w.is_finite() && *w > 0.0 { *w } else { 0.0 })
        .collect();
    let total: f32 = clean.iter().sum();
    if clean.is_empty() {
        return 0;
    }
    if total <= 0.0 {
        return rng.random_range(0..clean.len());
    }
    let mut x = rng.random_range(0.0..total);
    for (i, w) in clean.iter().enumerate() {
        if x < *w {
            return i;
        }
        x -= w;
    }
    clean.len() - 1
}

fn rng_for(seed: u64, stream: &str) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(derive_seed(seed, stream))
}

fn lighting(rng: &mut ChaCha8Rng) -> Lighting {
    let warm = rng.random_range(0.0..0.15f32);
    let haze = rng.random_range(0.0..0.1f32);
    Lighting {
        sun_azimuth_rad: rng.random_range(0.0..std::f32::consts::TAU),
        sun_elevation_rad: rng.random_range(25f32..70.0).to_radians(),
        sun_intensity: rng.random_range(0.8..1.2),
        sun_color: [1.0, 1.0 - 0.4 * warm, 1.0 - warm],
        ambient_intensity: rng.random_range(0.25..0.45),
        sky_color: [0.8 + haze, 0.87 + 0.5 * haze, 1.0],
        exposure: rng.random_range(0.9..1.1),
    }
}

/// Generates the neighborhood for `seed`.
pub fn generate(seed: u64, params: &GeneratorParams) -> Scene {
    let mut rng = rng_for(seed, "neighborhood");
    let light = lighting(&mut rng_for(seed, "lighting"));
    let per_side = params.lots_per_side.clamp(1, 15) as usize;

    let road_w = draw(&mut rng, params.road_width_m).max(4.0);
    let verge = if rng.random_bool(P_VERGE) {
        draw(&mut rng, VERGE_WIDTH_M)
    } else {
        0.0
    };
    let sidewalk = draw(&mut rng, SIDEWALK_WIDTH_M);
    let front_line = 0.5 * road_w + verge + sidewalk;

    // The recipient faces -y in the neighborhood frame; turn it to the wanted facing.
    let facing = match params.front_facing_rad {
        Some(a) if a.is_finite() => a,
        _ => rng.random_range(0.0..std::f32::consts::TAU),
    };
    let theta = facing + std::f32::consts::FRAC_PI_2;
    let rot = Mat2::from_angle(theta);

    let mut lots = Vec::new();
    let mut aprons: Vec<(f32, f32)> = Vec::new();
    let mut street_trees = Vec::new();
    let mut x_extent = (0.0f32, 0.0f32);
    for row in 0..2 {
        let widths: Vec<f32> = (0..per_side)
            .map(|_| draw(&mut rng, params.lot_width_m).max(8.0))
            .collect();
        let mid = per_side / 2;
        let shift = if row == 0 {
            0.0
        } else {
            rng.random_range(-FAR_ROW_SHIFT_M..FAR_ROW_SHIFT_M)
        };
        let left_of_mid: f32 = widths[..mid].iter().sum::<f32>() + 0.5 * widths[mid];
        let mut x = shift - left_of_mid;
        for (k, w) in widths.iter().enumerate() {
            let xc = x + 0.5 * w;
            x += w;
            x_extent = (x_extent.0.min(xc - 0.5 * w), x_extent.1.max(xc + 0.5 * w));
            let (origin_n, f_n) = if row == 0 {
                (Vec2::new(xc, front_line), Vec2::new(0.0, -1.0))
            } else {
                (Vec2::new(xc, -front_line), Vec2::new(0.0, 1.0))
            };
            let frame = LotFrame {
                origin: rot * origin_n,
                f: rot * f_n,
            };
            let lot_seed = derive_seed(seed, &format!("lot-{row}-{k}"));
            let plan = LotPlan::draw(lot_seed, params, *w, sidewalk + verge);
            let (lot, apron) = plan.build(&frame, lot_seed, params);
            lots.push(lot);
            // Driveway apron as an interval along the street (neighborhood x).
            let sign = if row == 0 { 1.0 } else { -1.0 };
            aprons.push((xc + sign * apron.0, xc + sign * apron.1));
            let mut trng = rng_for(lot_seed, "street-tree");
            if verge >= 1.2 && trng.random_bool(P_STREET_TREE) {
                let tx = xc + trng.random_range(-0.35..0.35) * w;
                let apron_hit = aprons
                    .last()
                    .is_some_and(|(a, b)| tx > a.min(*b) - 1.5 && tx < a.max(*b) + 1.5);
                if !apron_hit {
                    let ty = if row == 0 { 1.0 } else { -1.0 } * (0.5 * road_w + 0.5 * verge);
                    let height = trng.random_range(6.0..11.0);
                    street_trees.push(Tree {
                        position: rot * Vec2::new(tx, ty),
                        trunk_radius_m: trng.random_range(0.15..0.25),
                        canopy_base_m: trng.random_range(2.2..3.2),
                        height_m: height,
                        canopy_radius_m: trng.random_range(2.0..3.5),
                        lobes: trng.random_range(1..=3),
                    });
                }
            }
        }
    }

    // Cars parked along both curbs, clear of driveway aprons and each other.
    let mut crng = rng_for(seed, "street-cars");
    let n_lots = lots.len() as f32;
    let want = (params.street_cars_per_lot.max(0.0) * n_lots * crng.random_range(0.5..1.5)).round()
        as usize;
    let mut parked: Vec<(f32, f32)> = Vec::new();
    for _ in 0..want.min(4 * lots.len()) {
        for _try in 0..20 {
            let side = if crng.random_bool(0.5) { 1.0 } else { -1.0 };
            let x = crng.random_range(x_extent.0..x_extent.1);
            let clear_apron = aprons
                .iter()
                .all(|(a, b)| x < a.min(*b) - 3.0 || x > a.max(*b) + 3.0);
            let clear_cars = parked
                .iter()
                .all(|(s, px)| *s != side || (x - px).abs() > PARKED_CAR_SPACING_M);
            if clear_apron && clear_cars {
                parked.push((side, x));
                break;
            }
        }
    }
    let street_cars: Vec<Car> = parked
        .iter()
        .map(|(side, x)| {
            let y = side * (0.5 * road_w - CURB_TO_PARKED_CAR_M);
            let heading = if *side > 0.0 {
                0.0
            } else {
                std::f32::consts::PI
            };
            Car {
                position: rot * Vec2::new(*x, y),
                heading_rad: heading + theta,
                length_m: crng.random_range(4.2..5.0),
                width_m: crng.random_range(1.75..1.95),
                height_m: crng.random_range(1.4..1.85),
                color: None,
            }
        })
        .collect();

    let streets = vec![Street {
        centerline: vec![
            rot * Vec2::new(x_extent.0 - STREET_RUNOUT_M, 0.0),
            rot * Vec2::new(x_extent.1 + STREET_RUNOUT_M, 0.0),
        ],
        road_width_m: road_w,
        verge_width_m: verge,
        sidewalk_width_m: sidewalk,
    }];

    Scene {
        name: format!("generated seed {seed}"),
        lighting: light,
        streets,
        lots,
        recipient: (per_side / 2) as LotId,
        street_trees,
        street_cars,
        attribution: None,
    }
}
