//! `doorstep bench` end to end on one episode: the summary it writes accounts
//! for every episode (delivered, released in the wrong place, or held) and
//! names the houses failures come from.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::process::Command;

#[test]
fn the_bench_summary_accounts_for_every_episode() {
    let out_dir = std::env::temp_dir().join(format!("doorstep-bench-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out_dir);
    let out = Command::new(env!("CARGO_BIN_EXE_doorstep"))
        .args([
            "bench",
            "--suite",
            "dev",
            "--targets",
            "back-yard",
            "--segmenter",
            "oracle",
            "--noiseless",
            "--only",
            "101",
            "--limit",
            "1",
            "--out",
        ])
        .arg(&out_dir)
        .output()
        .expect("run doorstep");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["oracle_used"], true);
    let t = &summary["per_method"]["doorstep"]["back-yard"];
    let n = |k: &str| t[k].as_u64().unwrap_or_else(|| panic!("{k} missing: {t}"));
    assert_eq!(n("episodes"), 1);
    let rate = t["success_rate"].as_f64().unwrap();
    assert_eq!(rate, n("successes") as f64);
    assert_eq!(n("houses"), 1);
    assert_eq!(
        n("successes") + n("wrong_releases") + n("holds"),
        n("episodes"),
        "{t}"
    );
    // Every release is measured against the mission's 2.5 m by ground truth.
    assert_eq!(n("releases"), n("episodes") - n("holds"), "{t}");
    let under = n("releases_under_mission_clearance");
    assert!(under <= n("releases"), "{t}");
    if n("releases") > 0 {
        let closest = t["closest_release_m"].as_f64().unwrap();
        assert_eq!(under == 0, closest >= 2.5, "{t}");
    } else {
        assert!(t["closest_release_m"].is_null(), "{t}");
    }
    let failed_houses = t["houses_with_a_failure"].as_array().unwrap();
    assert_eq!(failed_houses.is_empty(), n("successes") == 1, "{t}");
    let _ = std::fs::remove_dir_all(&out_dir);
}
