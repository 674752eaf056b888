//! The benchmark suites of `EVALUATION.md`, defined once, in code.
//!
//! * `paper-20`: the houses of seeds 1..=20 with the generator's defaults.
//! * `empirical`: paper-20 x targets x three GPS starts per house: over the
//!   house centre, and two offsets of up to 40% of the footprint's half-size
//!   (drawn per house and start from the suite seed), heights drawn in 20-30 m.
//! * `edge80`: paper-20, one start 80% of the way from the house centre to the
//!   edge of its footprint toward a neighbor (the paper's failure case).
//! * `dev`: the empirical layout on the development houses (`DEV_20`, seeds
//!   101..=120): where variants are compared, so paper-20 stays unseen.
//! * `fresh`: the same layout on the held-out development houses
//!   (`FRESH_40`, seeds 121..=160): the tie-breaker between an incumbent
//!   tuned on dev and a challenger (EVALUATION.md logs each use).
//! * `tune`: the same layout on the tuning houses (`TUNE_60`, seeds
//!   201..=260): where region-planning work is tuned from 2026-12-18 on.
//! * `holdout`: the same layout on the second held-out houses
//!   (`HOLDOUT_40`, seeds 261..=300), for planner changes that `fresh`
//!   prompted and so cannot judge (EVALUATION.md logs each use).
//! * `osm`: houses drawn from an OpenStreetMap extract, one start over the
//!   house centre each, heights drawn in 20-30 m.

use doorstep_core::rng::derive_seed;
use doorstep_core::{DeliveryTarget, Vec2};
use doorstep_sim::generate::{DEV_20, FRESH_40, HOLDOUT_40, PAPER_20, TUNE_60};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// Largest start offset of the empirical suite, as a share of the half-size.
pub const EMPIRICAL_MAX_OFFSET: f32 = 0.4;
/// The edge suite's start, as a share of the half-size toward the neighbor.
pub const EDGE_OFFSET: f32 = 0.8;
/// Start heights of the suites (m), as in the paper.
pub const START_HEIGHT_RANGE_M: std::ops::Range<f32> = 20.0..30.0;

/// A named suite.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Suite {
    /// paper-20 x targets x 3 GPS starts.
    Empirical,
    /// paper-20, one start near the edge toward the neighbor.
    Edge80,
    /// Houses of an OpenStreetMap extract (`--osm FILE`), one centre start each.
    Osm,
    /// The empirical layout on the development houses (seeds 101..=120), for
    /// choosing between variants without looking at paper-20.
    Dev,
    /// The same layout on the held-out development houses (seeds
    /// 121..=160): an incumbent against a challenger when dev has tuned
    /// the incumbent.
    Fresh,
    /// The same layout on the tuning houses (seeds 201..=260), where planner
    /// work is tuned: sixty houses, so that a rule fits a kind of house
    /// rather than one house's failure.
    Tune,
    /// The same layout on the second held-out houses (seeds 261..=300):
    /// the judge of a change that a `fresh` episode prompted.
    Holdout,
}

/// Where one episode of a suite starts, relative to the house.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SuiteStart {
    /// Index of the start within the house (0 = centre).
    pub index: u32,
    /// Offset along the house's front direction, as a share of its half-depth.
    pub front_share: f32,
    /// Offset along the house's side direction, as a share of its half-width.
    pub side_share: f32,
    /// Start height (m).
    pub height_m: f32,
}

impl SuiteStart {
    /// The world xy offset from the house centre, given the house's axes and half-size.
    pub fn offset_m(&self, front_dir: Vec2, side_dir: Vec2, half_size: Vec2) -> Vec2 {
        front_dir * (self.front_share * half_size.x) + side_dir * (self.side_share * half_size.y)
    }
}

/// One episode of a suite, before the scene is built.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SuiteEpisode {
    /// The house (generator seed).
    pub house_seed: u64,
    /// The target.
    pub target: DeliveryTarget,
    /// The start.
    pub start: SuiteStart,
    /// The episode seed (sensor noise, wind).
    pub episode_seed: u64,
}

/// The episodes of a suite for the given targets, deterministically from `suite_seed`.
///
/// For [`Suite::Osm`] the houses are the given indices into the extract's
/// usable houses (`OsmMap::suite`); the other suites use paper-20.
pub fn episodes(
    suite: Suite,
    targets: &[DeliveryTarget],
    suite_seed: u64,
    osm_houses: &[usize],
) -> Vec<SuiteEpisode> {
    let mut out = Vec::new();
    let houses: Vec<u64> = match suite {
        Suite::Osm => osm_houses.iter().map(|&i| i as u64).collect(),
        Suite::Dev => DEV_20.collect(),
        Suite::Fresh => FRESH_40.collect(),
        Suite::Tune => TUNE_60.collect(),
        Suite::Holdout => HOLDOUT_40.collect(),
        Suite::Empirical | Suite::Edge80 => PAPER_20.collect(),
    };
    for house in houses {
        let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(suite_seed ^ house, "suite-starts"));
        let starts: Vec<SuiteStart> = match suite {
            Suite::Empirical | Suite::Dev | Suite::Fresh | Suite::Tune | Suite::Holdout => (0..3)
                .map(|i| {
                    let (f, s) = if i == 0 {
                        (0.0, 0.0)
                    } else {
                        (
                            rng.random_range(-EMPIRICAL_MAX_OFFSET..=EMPIRICAL_MAX_OFFSET),
                            rng.random_range(-EMPIRICAL_MAX_OFFSET..=EMPIRICAL_MAX_OFFSET),
                        )
                    };
                    SuiteStart {
                        index: i,
                        front_share: f,
                        side_share: s,
                        height_m: rng.random_range(START_HEIGHT_RANGE_M),
                    }
                })
                .collect(),
            Suite::Osm => vec![SuiteStart {
                index: 0,
                front_share: 0.0,
                side_share: 0.0,
                height_m: rng.random_range(START_HEIGHT_RANGE_M),
            }],
            Suite::Edge80 => {
                // Toward one neighbor or the other, drawn per house.
                let side = if rng.random_bool(0.5) {
                    EDGE_OFFSET
                } else {
                    -EDGE_OFFSET
                };
                vec![SuiteStart {
                    index: 0,
                    front_share: 0.0,
                    side_share: side,
                    height_m: rng.random_range(START_HEIGHT_RANGE_M),
                }]
            }
        };
        for target in targets {
            for start in &starts {
                out.push(SuiteEpisode {
                    house_seed: house,
                    target: *target,
                    start: *start,
                    episode_seed: derive_seed(
                        suite_seed,
                        &format!("{house}-{}-{}", target, start.index),
                    ),
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empirical_suite_has_twenty_houses_three_starts_per_target() {
        let t = [DeliveryTarget::FrontPaved, DeliveryTarget::BackYard];
        let e = episodes(Suite::Empirical, &t, 0, &[]);
        assert_eq!(e.len(), 20 * 3 * 2);
        for ep in &e {
            assert!(ep.start.front_share.abs() <= EMPIRICAL_MAX_OFFSET);
            assert!(ep.start.side_share.abs() <= EMPIRICAL_MAX_OFFSET);
            assert!(START_HEIGHT_RANGE_M.contains(&ep.start.height_m));
        }
        assert_eq!(
            e.iter()
                .filter(|x| x.start.index == 0 && x.start.front_share == 0.0)
                .count(),
            40
        );
        assert_eq!(
            e,
            episodes(Suite::Empirical, &t, 0, &[]),
            "suites are deterministic"
        );
    }

    #[test]
    fn the_dev_suite_flies_other_houses_than_paper_20() {
        let t = [DeliveryTarget::FrontYard];
        let dev = episodes(Suite::Dev, &t, 0, &[]);
        assert_eq!(dev.len(), 20 * 3);
        assert!(dev.iter().all(|e| DEV_20.contains(&e.house_seed)));
        assert!(dev.iter().all(|e| !PAPER_20.contains(&e.house_seed)));
        let fresh = episodes(Suite::Fresh, &t, 0, &[]);
        assert_eq!(fresh.len(), 40 * 3);
        assert!(fresh.iter().all(|e| FRESH_40.contains(&e.house_seed)));
        assert!(
            fresh
                .iter()
                .all(|e| !DEV_20.contains(&e.house_seed) && !PAPER_20.contains(&e.house_seed))
        );
        let tune = episodes(Suite::Tune, &t, 0, &[]);
        assert_eq!(tune.len(), 60 * 3);
        assert!(tune.iter().all(|e| TUNE_60.contains(&e.house_seed)));
        assert!(tune.iter().all(|e| !FRESH_40.contains(&e.house_seed)));
        let holdout = episodes(Suite::Holdout, &t, 0, &[]);
        assert_eq!(holdout.len(), 40 * 3);
        assert!(holdout.iter().all(|e| HOLDOUT_40.contains(&e.house_seed)));
        assert!(holdout.iter().all(|e| !TUNE_60.contains(&e.house_seed)
            && !FRESH_40.contains(&e.house_seed)
            && !DEV_20.contains(&e.house_seed)
            && !PAPER_20.contains(&e.house_seed)));
    }

    #[test]
    fn edge_suite_starts_at_eighty_percent_toward_a_neighbor() {
        let e = episodes(Suite::Edge80, &[DeliveryTarget::BackYard], 0, &[]);
        assert_eq!(e.len(), 20);
        assert!(
            e.iter()
                .all(|x| (x.start.side_share.abs() - EDGE_OFFSET).abs() < 1e-6)
        );
    }
}
