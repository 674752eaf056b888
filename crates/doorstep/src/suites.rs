//! The benchmark suites of `EVALUATION.md`, defined once, in code.
//!
//! * `paper-20`: the paper's experiment: the houses of seeds 1..=20 with the
//!   generator's defaults, one start each over the house centre, its height
//!   drawn in 20-30 m from the suite seed (the same start and episode seed as
//!   the empirical suite's centre start).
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
//! * `seeds:A..B`: the empirical layout on the generator seeds A to B, both
//!   included, for campaigns larger than the named suites.
//! * `osm`: houses drawn from an OpenStreetMap extract, one start over the
//!   house centre each, heights drawn in 20-30 m.
//!
//! A suite is named on the command line and in `summary.json` by the same
//! text (`paper-20`, `seeds:1..100`): [`Suite`]'s `FromStr` and `Display`
//! are each other's inverse, and its serde form is that text.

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

/// The most houses a `seeds:A..B` suite may hold: a campaign of more is
/// run as several suites (a typing error such as `seeds:1..10000000` would
/// otherwise build an episode list of tens of millions before flying one).
pub const MAX_SEEDS_SUITE_HOUSES: u64 = 100_000;

/// A suite: one of the named ones, or the empirical layout on a range of
/// generator seeds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Suite {
    /// The paper's experiment: paper-20, one start over each house's centre.
    Paper20,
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
    /// The empirical layout on the generator seeds `first..=last`.
    Seeds {
        /// The first house's generator seed.
        first: u64,
        /// The last house's generator seed (included).
        last: u64,
    },
}

impl Suite {
    /// The named suites, as the command line takes them.
    pub const NAMED: [Suite; 8] = [
        Suite::Paper20,
        Suite::Empirical,
        Suite::Edge80,
        Suite::Osm,
        Suite::Dev,
        Suite::Fresh,
        Suite::Tune,
        Suite::Holdout,
    ];

    /// The houses of the suite (generator seeds); `None` for [`Suite::Osm`],
    /// whose houses come from the extract.
    pub fn houses(self) -> Option<std::ops::RangeInclusive<u64>> {
        match self {
            Suite::Paper20 | Suite::Empirical | Suite::Edge80 => Some(PAPER_20),
            Suite::Dev => Some(DEV_20),
            Suite::Fresh => Some(FRESH_40),
            Suite::Tune => Some(TUNE_60),
            Suite::Holdout => Some(HOLDOUT_40),
            Suite::Seeds { first, last } => Some(first..=last),
            Suite::Osm => None,
        }
    }
}

impl std::fmt::Display for Suite {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Suite::Paper20 => f.write_str("paper-20"),
            Suite::Empirical => f.write_str("empirical"),
            Suite::Edge80 => f.write_str("edge80"),
            Suite::Osm => f.write_str("osm"),
            Suite::Dev => f.write_str("dev"),
            Suite::Fresh => f.write_str("fresh"),
            Suite::Tune => f.write_str("tune"),
            Suite::Holdout => f.write_str("holdout"),
            Suite::Seeds { first, last } => write!(f, "seeds:{first}..{last}"),
        }
    }
}

impl std::str::FromStr for Suite {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let s = s.trim();
        if let Some(named) = Suite::NAMED.into_iter().find(|n| n.to_string() == s) {
            return Ok(named);
        }
        let Some(range) = s.strip_prefix("seeds:") else {
            let names: Vec<String> = Suite::NAMED.iter().map(Suite::to_string).collect();
            return Err(format!(
                "unknown suite `{s}`: use one of {}, or seeds:A..B for the empirical layout on generator seeds A to B",
                names.join(", ")
            ));
        };
        let bad = |why: &str| {
            format!(
                "suite `{s}`: {why}; write seeds:A..B with whole numbers A <= B (both included), e.g. seeds:1..100"
            )
        };
        let (a, b) = range
            .split_once("..")
            .ok_or_else(|| bad("no `..` between the first and the last seed"))?;
        let first: u64 = a
            .trim()
            .parse()
            .map_err(|_| bad(&format!("the first seed `{a}` is not a whole number")))?;
        let last: u64 = b
            .trim()
            .parse()
            .map_err(|_| bad(&format!("the last seed `{b}` is not a whole number")))?;
        if first > last {
            return Err(bad(&format!(
                "the first seed {first} is after the last {last}"
            )));
        }
        if last - first >= MAX_SEEDS_SUITE_HOUSES {
            return Err(format!(
                "suite `{s}` holds {} houses, more than the {MAX_SEEDS_SUITE_HOUSES} one suite may: split the campaign into several seed ranges",
                u128::from(last - first) + 1
            ));
        }
        Ok(Suite::Seeds { first, last })
    }
}

impl Serialize for Suite {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl<'de> Deserialize<'de> for Suite {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
    }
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
/// usable houses (`OsmMap::suite`); the other suites name their own
/// ([`Suite::houses`]). The order is houses, then targets, then starts.
pub fn episodes(
    suite: Suite,
    targets: &[DeliveryTarget],
    suite_seed: u64,
    osm_houses: &[usize],
) -> Vec<SuiteEpisode> {
    let mut out = Vec::new();
    let houses: Vec<u64> = match suite.houses() {
        Some(seeds) => seeds.collect(),
        None => osm_houses.iter().map(|&i| i as u64).collect(),
    };
    for house in houses {
        let mut rng = ChaCha8Rng::seed_from_u64(derive_seed(suite_seed ^ house, "suite-starts"));
        let starts: Vec<SuiteStart> = match suite {
            Suite::Empirical
            | Suite::Dev
            | Suite::Fresh
            | Suite::Tune
            | Suite::Holdout
            | Suite::Seeds { .. } => (0..3)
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
            Suite::Paper20 | Suite::Osm => vec![SuiteStart {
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
#[allow(clippy::unwrap_used)] // a failed unwrap is a failed test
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
    fn paper_20_is_the_empirical_suites_centre_starts() {
        let t = [DeliveryTarget::FrontDoor, DeliveryTarget::BackYard];
        let paper = episodes(Suite::Paper20, &t, 7, &[]);
        assert_eq!(paper.len(), 20 * 2);
        let centres: Vec<SuiteEpisode> = episodes(Suite::Empirical, &t, 7, &[])
            .into_iter()
            .filter(|e| e.start.index == 0)
            .collect();
        assert_eq!(paper, centres);
        assert!(paper.iter().all(|e| e.start.front_share == 0.0
            && e.start.side_share == 0.0
            && START_HEIGHT_RANGE_M.contains(&e.start.height_m)));
        assert_ne!(
            paper,
            episodes(Suite::Paper20, &t, 8, &[]),
            "the heights and noise follow the suite seed"
        );
    }

    #[test]
    fn a_seeds_suite_is_the_empirical_layout_on_its_seeds() {
        let t = [DeliveryTarget::FrontYard];
        let seeds = episodes(Suite::Seeds { first: 1, last: 20 }, &t, 0, &[]);
        assert_eq!(seeds, episodes(Suite::Empirical, &t, 0, &[]));
        let one = episodes(
            Suite::Seeds {
                first: 500,
                last: 500,
            },
            &t,
            0,
            &[],
        );
        assert_eq!(one.len(), 3);
        assert!(one.iter().all(|e| e.house_seed == 500));
    }

    #[test]
    fn suite_names_parse_print_and_serialise_as_the_same_text() {
        let mut all = Suite::NAMED.to_vec();
        all.push(Suite::Seeds { first: 3, last: 40 });
        for suite in all {
            let text = suite.to_string();
            assert_eq!(text.parse::<Suite>(), Ok(suite), "{text}");
            let json = serde_json::to_string(&suite).unwrap();
            assert_eq!(json, format!("\"{text}\""));
            assert_eq!(serde_json::from_str::<Suite>(&json).unwrap(), suite);
        }
        // The names of earlier summaries still read.
        for (old, suite) in [
            ("\"empirical\"", Suite::Empirical),
            ("\"edge80\"", Suite::Edge80),
        ] {
            assert_eq!(serde_json::from_str::<Suite>(old).unwrap(), suite);
        }
        assert_eq!(
            " seeds: 7 .. 9 ".parse(),
            Ok(Suite::Seeds { first: 7, last: 9 })
        );
    }

    #[test]
    fn a_bad_suite_says_what_is_wrong_and_what_to_write() {
        let err = |s: &str| s.parse::<Suite>().unwrap_err();
        assert!(
            err("paper20").contains("unknown suite `paper20`"),
            "{}",
            err("paper20")
        );
        assert!(
            err("paper20").contains("paper-20, empirical"),
            "{}",
            err("paper20")
        );
        assert!(err("seeds:5").contains("no `..`"), "{}", err("seeds:5"));
        assert!(
            err("seeds:a..9").contains("first seed `a`"),
            "{}",
            err("seeds:a..9")
        );
        assert!(
            err("seeds:1..-2").contains("last seed `-2`"),
            "{}",
            err("seeds:1..-2")
        );
        assert!(
            err("seeds:9..3").contains("first seed 9 is after the last 3"),
            "{}",
            err("seeds:9..3")
        );
        assert!(
            err("seeds:1..").contains("e.g. seeds:1..100"),
            "{}",
            err("seeds:1..")
        );
        let huge = err("seeds:0..18446744073709551615");
        assert!(huge.contains("18446744073709551616 houses"), "{huge}");
        assert!(huge.contains("split the campaign"), "{huge}");
        let data = serde_json::from_str::<Suite>("\"seeds:2..1\"")
            .unwrap_err()
            .to_string();
        assert!(data.contains("after the last"), "{data}");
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
