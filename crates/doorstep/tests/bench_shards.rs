//! `bench --shard K/N` and `bench merge`: the shards of a small suite merge
//! into what one unsharded run writes, byte for byte but its wall-clock
//! times, and a merge refuses folders that do not make up one run.
#![allow(clippy::unwrap_used, clippy::expect_used)] // a failed unwrap is a failed test

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Two episodes of one house's back yard, noiseless, through the oracle
/// segmenter: a few seconds each.
const SUITE: [&str; 10] = [
    "--suite",
    "seeds:1..1",
    "--targets",
    "back-yard",
    "--limit",
    "2",
    "--noiseless",
    "--segmenter",
    "oracle",
    "--suite-seed=3",
];

fn doorstep(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_doorstep"))
        .args(args)
        .output()
        .expect("run doorstep")
}

/// `doorstep bench` on [`SUITE`] with `extra`, into `out`; it must succeed.
fn bench(extra: &[&str], out: &Path) {
    let mut args = vec!["bench"];
    args.extend(SUITE);
    args.extend(extra);
    args.extend(["--out", out.to_str().unwrap()]);
    let o = doorstep(&args);
    assert!(
        o.status.success(),
        "doorstep {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// `doorstep bench merge DIRS --out OUT`: its stderr, and whether it succeeded.
fn merge(dirs: &[&Path], out: &Path) -> (bool, String) {
    let mut args = vec!["bench", "merge"];
    args.extend(dirs.iter().map(|d| d.to_str().unwrap()));
    args.extend(["--out", out.to_str().unwrap()]);
    let o = doorstep(&args);
    (
        o.status.success(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// `dir/summary.json` without its wall-clock time.
fn summary_without_wall_clock(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let wall = v.as_object_mut().unwrap().remove("wall_s");
    assert!(wall.is_some_and(|w| w.is_f64()), "{text}");
    v
}

/// The PNG files of `dir`, by name.
fn pictures(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".png"))
        .collect();
    names.sort();
    names
}

#[test]
fn the_shards_of_a_suite_merge_into_the_unsharded_run() {
    let root: PathBuf =
        std::env::temp_dir().join(format!("doorstep-bench-shards-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&root);
    let (whole, one, two, merged) = (
        root.join("whole"),
        root.join("shard-1"),
        root.join("shard-2"),
        root.join("merged"),
    );
    bench(&[], &whole);
    bench(&["--shard", "1/2"], &one);
    bench(&["--shard", "2/2"], &two);
    let (ok, err) = merge(&[&two, &one], &merged);
    assert!(ok, "{err}");

    for file in ["results.jsonl", "results.csv"] {
        let a = std::fs::read_to_string(whole.join(file)).unwrap();
        let b = std::fs::read_to_string(merged.join(file)).unwrap();
        assert_eq!(a, b, "{file} differs between the whole run and the merge");
    }
    assert_eq!(
        std::fs::read_to_string(whole.join("results.jsonl"))
            .unwrap()
            .lines()
            .count(),
        2
    );
    let summary = summary_without_wall_clock(&whole);
    assert_eq!(summary, summary_without_wall_clock(&merged));
    assert_eq!(summary["suite"], "seeds:1..1");
    assert!(summary["shard"].is_null());
    assert_eq!(
        summary["per_method"]["doorstep"]["back-yard"]["episodes"],
        2
    );
    assert!(summary["speedup_vs_frontier"].is_null(), "{summary}");
    let revision = summary["revision"].as_str().unwrap();
    assert!(!revision.is_empty(), "{summary}");
    assert_eq!(summary["config_hash"].as_str().unwrap().len(), 16);

    let drawn = pictures(&whole);
    assert_eq!(drawn, ["house-times-back-yard.png", "success-rates.png"]);
    assert_eq!(drawn, pictures(&merged));
    for p in &drawn {
        let a = std::fs::read(whole.join(p)).unwrap();
        assert!(a == std::fs::read(merged.join(p)).unwrap(), "{p} differs");
    }
    // A shard holds its slice and draws nothing.
    for (dir, k) in [(&one, "1/2"), (&two, "2/2")] {
        let s = summary_without_wall_clock(dir);
        assert_eq!(
            (s["shard"].as_str(), s["episodes"].as_u64()),
            (Some(k), Some(1))
        );
        assert_eq!(s["run_flights"], 2);
        assert!(pictures(dir).is_empty(), "{}", dir.display());
    }

    // What a merge refuses, without flying again.
    let elsewhere = root.join("refused");
    let (ok, err) = merge(&[&one], &elsewhere);
    assert!(!ok && err.contains("missing shards: 2/2"), "{err}");
    let (ok, err) = merge(&[&one, &one, &two], &elsewhere);
    assert!(!ok && err.contains("shard 1/2 is given twice"), "{err}");
    let (ok, err) = merge(&[&whole, &one], &elsewhere);
    assert!(!ok && err.contains("holds a whole run"), "{err}");
    let (ok, err) = merge(&[&one, &two], &one);
    assert!(!ok && err.contains("one of the shards' folders"), "{err}");
    // A shard of another configuration: its summary's hash changed.
    let other = root.join("other-config");
    std::fs::create_dir_all(&other).unwrap();
    for f in ["results.jsonl", "summary.json"] {
        std::fs::copy(two.join(f), other.join(f)).unwrap();
    }
    let text = std::fs::read_to_string(other.join("summary.json")).unwrap();
    let hash = summary["config_hash"].as_str().unwrap();
    std::fs::write(
        other.join("summary.json"),
        text.replace(hash, "0123456789abcdef"),
    )
    .unwrap();
    let (ok, err) = merge(&[&one, &other], &elsewhere);
    assert!(!ok && err.contains("differs in config_hash"), "{err}");
    // A shard whose results lost a line.
    std::fs::copy(two.join("summary.json"), other.join("summary.json")).unwrap();
    std::fs::write(other.join("results.jsonl"), "").unwrap();
    let (ok, err) = merge(&[&one, &other], &elsewhere);
    assert!(
        !ok && err.contains("has 0 result lines but its summary counts 1"),
        "{err}"
    );
    assert!(!elsewhere.exists(), "a refused merge writes nothing");
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn bad_suites_shards_and_methods_are_refused_before_any_flight() {
    for (args, says) in [
        (vec!["--shard", "0/2"], "slices count from 1"),
        (vec!["--shard", "3/2"], "no slice 3 of 2"),
        (
            vec!["--suite", "seeds:9..3"],
            "first seed 9 is after the last 3",
        ),
        (vec!["--suite", "paper20"], "unknown suite `paper20`"),
        (
            vec!["--methods", "frontier,oracle", "--targets", "back-yard"],
            "no method asked for flies these targets",
        ),
    ] {
        let mut all = vec!["bench", "--out", "/nonexistent/never-written"];
        all.extend(&args);
        let o = doorstep(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(says), "{args:?}: {err}");
    }
}
