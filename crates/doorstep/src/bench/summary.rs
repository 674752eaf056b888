//! The figures of `EVALUATION.md` ("The headline figures") from a run's
//! results: per method and target the success rate, the mean, standard
//! deviation and median time (an episode without a release counts the 180 s
//! cap), the failures split by kind and by house, and over all the speed-up
//! over frontier and the optimality against the oracle. [`summarize`] is the
//! only place they are computed; `bench` and `bench merge` both call it.

use super::RunMeta;
use crate::episode::{EpisodeResult, Method};
use doorstep_autonomy::Phase;
use doorstep_core::DeliveryTarget;
use doorstep_sim::scoring::LotRelation;
use serde::{Deserialize, Serialize};
use std::collections::{BTreeMap, BTreeSet};

/// The figures of one method on one target.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TargetSummary {
    /// Flights of this method to this target.
    pub episodes: usize,
    /// Of them, delivered where asked, safely.
    pub successes: usize,
    /// `successes / episodes`.
    pub success_rate: f64,
    /// Mean time to release (s), the 180 s cap where there was none.
    pub mean_time_s: f64,
    /// Standard deviation of the times (s, of the population).
    pub std_time_s: f64,
    /// The middle time (s; of an even count, the upper of the two middle ones).
    pub median_time_s: f64,
    /// Flights that touched something.
    pub collisions: usize,
    /// Flights whose arrival picked the recipient's roof (ground truth).
    pub roof_on_recipient: usize,
    /// Flights whose requested region has no spot the mission's clearance
    /// from everything (ground truth): there holding is right.
    pub no_room: usize,
    /// Of those, the ones held.
    pub no_room_held: usize,
    /// Successes among the flights whose region has room.
    pub successes_where_room: usize,
    /// Failures that left the parcel somewhere it was not asked to go.
    pub wrong_releases: usize,
    /// Failures that kept the parcel (held or aborted).
    pub holds: usize,
    /// Houses flown.
    pub houses: usize,
    /// The houses with at least one failure, by name.
    pub houses_with_a_failure: Vec<String>,
    /// Flights that released the parcel.
    pub releases: usize,
    /// Releases under the mission's clearance from an obstacle by ground
    /// truth, scored successes included (the scoring asks 1.0 m).
    pub releases_under_mission_clearance: usize,
    /// The closest of all releases to an obstacle (m).
    pub closest_release_m: Option<f32>,
    /// What the releases under the mission's clearance came closest to.
    pub under_mission_clearance_nearest: BTreeMap<String, usize>,
    /// Flights that reached the door approach with an estimate of the
    /// door (front door only; the door pose's figure counts these).
    #[serde(default)]
    pub door_estimates: usize,
    /// Of them, those whose estimated drop point lay within
    /// [`DOOR_POSE_TOLERANCE_M`] of the true one
    /// (`EpisodeResult::drop_estimate_error_m`).
    #[serde(default)]
    pub door_estimates_within_tolerance: usize,
    /// Mean time of the successes with the transit left out (s): the
    /// flight at cruise height from the start toward the descent region.
    /// Not the paper's measure: its 89.45 s runs from the top of the house
    /// and takes in that flight, as `mean_time_s` does. `None` without a
    /// success.
    #[serde(default)]
    pub from_above_mean_s: Option<f64>,
    /// Their standard deviation (s, of the population).
    #[serde(default)]
    pub from_above_std_s: Option<f64>,
}

/// The door pose's tolerance (m): the drop point estimated within this of
/// the true one (issue 30 asks it of 95 % of the flights that reach the
/// approach).
pub const DOOR_POSE_TOLERANCE_M: f32 = 0.3;

/// A run's `summary.json`: what it was, and its figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// The run.
    #[serde(flatten)]
    pub run: RunMeta,
    /// Flights in this folder (a shard's: its slice's).
    pub episodes: usize,
    /// Wall-clock seconds the flights took (a merge: its shards' sum).
    pub wall_s: f64,
    /// Mean frontier time / mean doorstep time to the front door (the paper:
    /// 144 / 89.45 = 1.61); `None` without both methods' front-door flights.
    pub speedup_vs_frontier: Option<f64>,
    /// Mean doorstep time / mean oracle time to the front door (1.0 is
    /// perfect); `None` without both methods' front-door flights.
    pub optimality_vs_oracle: Option<f64>,
    /// Method name, then target name, for each pair flown.
    pub per_method: BTreeMap<String, BTreeMap<String, TargetSummary>>,
}

impl Summary {
    /// The figures of `method` on `target`, when it flew there.
    pub fn get(&self, method: Method, target: DeliveryTarget) -> Option<&TargetSummary> {
        self.per_method.get(method.cli_name())?.get(target.name())
    }
}

/// The mean and the standard deviation (of the population) of `xs`;
/// `None` when it is empty.
fn mean_std(xs: &[f64]) -> Option<(f64, f64)> {
    if xs.is_empty() {
        return None;
    }
    let k = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / k;
    let std = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / k).sqrt();
    Some((mean, std))
}

/// The figures of `results` (all of one method and target).
fn target_summary(results: &[&EpisodeResult], clearance_m: f32) -> TargetSummary {
    let n = results.len();
    let ok = results.iter().filter(|r| r.success).count();
    let mut times: Vec<f64> = results.iter().map(|r| r.time_s).collect();
    times.sort_by(f64::total_cmp);
    let (mean, std) = mean_std(&times).unwrap_or((0.0, 0.0));
    // Ground truth: where the region has no spot with the mission's
    // clearance, holding (no release) is the right outcome.
    let no_room: Vec<&&EpisodeResult> = results
        .iter()
        .filter(|r| r.target_room_m.is_some_and(|m| m < clearance_m))
        .collect();
    // A hold keeps the parcel and reports; a wrong release leaves it where
    // nobody asked.
    let failed: Vec<&&EpisodeResult> = results.iter().filter(|r| !r.success).collect();
    let wrong_releases = failed.iter().filter(|r| r.release_point.is_some()).count();
    // Episodes of one house share its hard parts: the houses say how many
    // different places the failures come from.
    let houses: BTreeSet<&str> = results.iter().map(|r| r.scene.as_str()).collect();
    let failed_houses: BTreeSet<&str> = failed.iter().map(|r| r.scene.as_str()).collect();
    let clearances: Vec<f32> = results
        .iter()
        .filter_map(|r| r.release_clearance_m)
        .collect();
    let mut nearest: BTreeMap<String, usize> = BTreeMap::new();
    for r in results {
        if let (Some(c), Some(k)) = (r.release_clearance_m, r.release_nearest)
            && c < clearance_m
        {
            *nearest.entry(k.name().to_string()).or_default() += 1;
        }
    }
    let door_errors: Vec<f32> = results
        .iter()
        .filter(|r| {
            r.phase_times_s
                .iter()
                .any(|(p, _)| *p == Phase::DoorApproach)
        })
        .filter_map(|r| r.drop_estimate_error_m)
        .collect();
    let from_above: Vec<f64> = results
        .iter()
        .filter(|r| r.success)
        .map(|r| {
            let transit: f64 = r
                .phase_times_s
                .iter()
                .filter(|(p, _)| *p == Phase::Transit)
                .map(|(_, t)| t)
                .sum();
            r.time_s - transit
        })
        .collect();
    let (from_above_mean_s, from_above_std_s) = mean_std(&from_above).unzip();
    TargetSummary {
        episodes: n,
        successes: ok,
        success_rate: ok as f64 / n.max(1) as f64,
        mean_time_s: mean,
        std_time_s: std,
        median_time_s: times.get(n / 2).copied().unwrap_or(f64::NAN),
        collisions: results.iter().filter(|r| r.collision).count(),
        roof_on_recipient: results
            .iter()
            .filter(|r| r.roof_lot == Some(LotRelation::Recipient))
            .count(),
        no_room: no_room.len(),
        no_room_held: no_room.iter().filter(|r| r.release_point.is_none()).count(),
        successes_where_room: ok - no_room.iter().filter(|r| r.success).count(),
        wrong_releases,
        holds: failed.len() - wrong_releases,
        houses: houses.len(),
        houses_with_a_failure: failed_houses.into_iter().map(String::from).collect(),
        releases: clearances.len(),
        releases_under_mission_clearance: clearances.iter().filter(|&&c| c < clearance_m).count(),
        closest_release_m: clearances.iter().copied().reduce(f32::min),
        under_mission_clearance_nearest: nearest,
        door_estimates: door_errors.len(),
        door_estimates_within_tolerance: door_errors
            .iter()
            .filter(|&&e| e <= DOOR_POSE_TOLERANCE_M)
            .count(),
        from_above_mean_s,
        from_above_std_s,
    }
}

/// `a`'s mean front-door time over `b`'s, when both flew the front door.
fn ratio_of_means(
    per_method: &BTreeMap<String, BTreeMap<String, TargetSummary>>,
    a: Method,
    b: Method,
) -> Option<f64> {
    let mean = |m: Method| {
        per_method
            .get(m.cli_name())?
            .get(DeliveryTarget::FrontDoor.name())
            .map(|t| t.mean_time_s)
    };
    Some(mean(a)? / mean(b)?)
}

/// The summary of a run's (or a shard's) results; `wall_s` is the only
/// input that is not in the results or the run's description.
pub fn summarize(run: &RunMeta, results: &[&EpisodeResult], wall_s: f64) -> Summary {
    let mut groups: BTreeMap<String, BTreeMap<String, Vec<&EpisodeResult>>> = BTreeMap::new();
    for r in results {
        groups
            .entry(r.method.clone())
            .or_default()
            .entry(r.target.name().to_string())
            .or_default()
            .push(r);
    }
    let per_method: BTreeMap<String, BTreeMap<String, TargetSummary>> = groups
        .into_iter()
        .map(|(method, targets)| {
            let figures = targets
                .into_iter()
                .map(|(t, rs)| (t, target_summary(&rs, run.mission_clearance_m)))
                .collect();
            (method, figures)
        })
        .collect();
    Summary {
        run: run.clone(),
        episodes: results.len(),
        wall_s,
        speedup_vs_frontier: ratio_of_means(&per_method, Method::Frontier, Method::Doorstep),
        optimality_vs_oracle: ratio_of_means(&per_method, Method::Doorstep, Method::Oracle),
        per_method,
    }
}

/// The summary as the lines `bench` prints: a table of method x target,
/// the headline ratios, and the failures, close releases and regions
/// without room of each pair.
pub fn report_lines(s: &Summary) -> Vec<String> {
    let mut out = vec![format!(
        "{:<9} {:<12} {:>8} {:>9} {:>8} {:>8} {:>8} {:>10} {:>10}",
        "method", "target", "success", "rate", "mean s", "std s", "median", "collisions", "roof ok"
    )];
    let mut notes = Vec::new();
    let clearance = s.run.mission_clearance_m;
    for method in &s.run.methods {
        for target in &s.run.targets {
            let Some(t) = s.get(*method, *target) else {
                continue;
            };
            let pair = format!("{:<9} {:<12}", method.cli_name(), target.name());
            out.push(format!(
                "{pair} {:>4}/{:<3} {:>8.1}% {:>8.1} {:>8.1} {:>8.1} {:>10} {:>6}/{}",
                t.successes,
                t.episodes,
                100.0 * t.success_rate,
                t.mean_time_s,
                t.std_time_s,
                t.median_time_s,
                t.collisions,
                t.roof_on_recipient,
                t.episodes
            ));
            if t.successes < t.episodes {
                notes.push(format!(
                    "{pair} failures: {} released in the wrong place, {} held or aborted; from {} of {} houses ({})",
                    t.wrong_releases,
                    t.holds,
                    t.houses_with_a_failure.len(),
                    t.houses,
                    t.houses_with_a_failure.join(", ")
                ));
            }
            // A front door's drop point is 1 m from the house by design: the
            // descent's clearance says nothing about its release.
            if let Some(closest) = t.closest_release_m
                && *target != doorstep_core::DeliveryTarget::FrontDoor
            {
                let mut kinds: Vec<(&String, &usize)> =
                    t.under_mission_clearance_nearest.iter().collect();
                kinds.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
                let what = if kinds.is_empty() {
                    String::new()
                } else {
                    let list: Vec<String> = kinds.iter().map(|(k, n)| format!("{k} {n}")).collect();
                    format!(" (nearest: {})", list.join(", "))
                };
                notes.push(format!(
                    "{pair} releases under the mission's {clearance} m from an obstacle (ground truth): {} of {}{what}, the closest {closest:.2} m",
                    t.releases_under_mission_clearance, t.releases,
                ));
            }
            if let (Some(m), Some(sd)) = (t.from_above_mean_s, t.from_above_std_s) {
                notes.push(format!(
                    "{pair} from above the house (the transit left out): {m:.1} s (std {sd:.1}) over the {} delivered",
                    t.successes,
                ));
            }
            if t.door_estimates > 0 {
                notes.push(format!(
                    "{pair} door pose: the drop point estimated within {DOOR_POSE_TOLERANCE_M} m of the true one in {} of the {} flights that reached the approach",
                    t.door_estimates_within_tolerance, t.door_estimates,
                ));
            }
            if t.no_room > 0 {
                notes.push(format!(
                    "{pair} {} of {} have no spot {clearance} m from everything in the region (ground truth): held in {}, released in {}; {}/{} delivered where there is room",
                    t.no_room,
                    t.episodes,
                    t.no_room_held,
                    t.no_room - t.no_room_held,
                    t.successes_where_room,
                    t.episodes - t.no_room,
                ));
            }
        }
    }
    if let Some(x) = s.speedup_vs_frontier {
        out.push(format!(
            "speed-up over frontier (front door, mean frontier / mean doorstep): {x:.2}x (the paper: 1.61x)"
        ));
    }
    if let Some(x) = s.optimality_vs_oracle {
        out.push(format!(
            "optimality against the oracle (front door, mean doorstep / mean oracle): {x:.2} (1.0 is perfect)"
        ));
    }
    out.extend(notes);
    out
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // a failed unwrap is a failed test
mod tests {
    use super::*;
    use crate::bench::test_data::{flight, meta};

    #[test]
    fn the_headline_ratios_are_ratios_of_front_door_means() {
        use DeliveryTarget::FrontDoor;
        let rs = [
            flight(Method::Doorstep, FrontDoor, "seed-1", 80.0, true),
            flight(Method::Doorstep, FrontDoor, "seed-2", 100.0, true),
            flight(Method::Frontier, FrontDoor, "seed-1", 140.0, true),
            // No release: the cap, as the paper counts it.
            flight(Method::Frontier, FrontDoor, "seed-2", 180.0, false),
            flight(Method::Oracle, FrontDoor, "seed-1", 70.0, true),
            flight(Method::Oracle, FrontDoor, "seed-2", 80.0, true),
        ];
        let refs: Vec<&EpisodeResult> = rs.iter().collect();
        let s = summarize(
            &meta(vec![Method::Doorstep, Method::Frontier, Method::Oracle]),
            &refs,
            1.0,
        );
        assert_eq!(s.speedup_vs_frontier, Some(160.0 / 90.0));
        assert_eq!(s.optimality_vs_oracle, Some(90.0 / 75.0));
        let f = s.get(Method::Frontier, FrontDoor).unwrap();
        assert_eq!((f.successes, f.holds, f.success_rate), (1, 1, 0.5));
        assert_eq!(f.houses_with_a_failure, ["seed-2"]);
        let d = s.get(Method::Doorstep, FrontDoor).unwrap();
        assert_eq!(
            (d.mean_time_s, d.std_time_s, d.median_time_s),
            (90.0, 10.0, 100.0)
        );
        let lines = report_lines(&s).join("\n");
        assert!(
            lines.contains("speed-up over frontier") && lines.contains("1.78x"),
            "{lines}"
        );
        assert!(
            lines.contains("frontier  front-door   failures: 0 released"),
            "{lines}"
        );
    }

    #[test]
    fn a_missing_method_leaves_its_ratio_out() {
        let rs = [flight(
            Method::Doorstep,
            DeliveryTarget::FrontDoor,
            "seed-1",
            80.0,
            true,
        )];
        let refs: Vec<&EpisodeResult> = rs.iter().collect();
        let s = summarize(&meta(vec![Method::Doorstep]), &refs, 1.0);
        assert_eq!(
            (s.speedup_vs_frontier, s.optimality_vs_oracle),
            (None, None)
        );
        let json = serde_json::to_value(&s).unwrap();
        assert!(json["speedup_vs_frontier"].is_null() && json["optimality_vs_oracle"].is_null());
        assert_eq!(
            json["per_method"]["doorstep"]["front-door"]["success_rate"],
            1.0
        );
        assert!(!report_lines(&s).join("\n").contains("speed-up"));
    }

    #[test]
    fn the_door_pose_counts_the_flights_that_reached_the_approach() {
        let door = |error: Option<f32>, approached: bool| {
            let mut r = flight(Method::Doorstep, DeliveryTarget::FrontDoor, "s", 90.0, true);
            r.drop_estimate_error_m = error;
            if approached {
                r.phase_times_s = vec![(Phase::DoorSearch, 4.0), (Phase::DoorApproach, 9.0)];
            }
            r
        };
        let rs = [
            door(Some(0.12), true),
            door(Some(0.3), true),
            door(Some(0.45), true),
            // A door fixed once and never approached is not the pose's figure.
            door(Some(2.0), false),
            // Neither is a flight with no estimate.
            door(None, true),
        ];
        let refs: Vec<&EpisodeResult> = rs.iter().collect();
        let s = summarize(&meta(vec![Method::Doorstep]), &refs, 1.0);
        let d = s.get(Method::Doorstep, DeliveryTarget::FrontDoor).unwrap();
        assert_eq!(
            (d.door_estimates, d.door_estimates_within_tolerance),
            (3, 2)
        );
        let lines = report_lines(&s).join("\n");
        assert!(
            lines.contains("within 0.3 m of the true one in 2 of the 3 flights"),
            "{lines}"
        );
    }

    #[test]
    fn from_above_the_house_leaves_the_transit_out_of_the_successes() {
        let timed = |time_s: f64, transit: f64, success: bool| {
            let mut r = flight(
                Method::Doorstep,
                DeliveryTarget::FrontDoor,
                "s",
                time_s,
                success,
            );
            r.phase_times_s = vec![(Phase::Arrive, 0.0), (Phase::Transit, transit)];
            r
        };
        // 100 - 20 and 110 - 10: 80 and 100; the failure is left out.
        let rs = [
            timed(100.0, 20.0, true),
            timed(110.0, 10.0, true),
            timed(180.0, 15.0, false),
        ];
        let refs: Vec<&EpisodeResult> = rs.iter().collect();
        let s = summarize(&meta(vec![Method::Doorstep]), &refs, 1.0);
        let d = s.get(Method::Doorstep, DeliveryTarget::FrontDoor).unwrap();
        assert_eq!(
            (d.from_above_mean_s, d.from_above_std_s),
            (Some(90.0), Some(10.0))
        );
        let lines = report_lines(&s).join("\n");
        assert!(
            lines.contains("from above the house (the transit left out): 90.0 s (std 10.0)"),
            "{lines}"
        );
        let none = summarize(&meta(vec![Method::Doorstep]), &refs[2..], 1.0);
        let d = none
            .get(Method::Doorstep, DeliveryTarget::FrontDoor)
            .unwrap();
        assert_eq!(d.from_above_mean_s, None);
    }
}
