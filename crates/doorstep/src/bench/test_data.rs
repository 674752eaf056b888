//! Results and runs made up for the unit tests of summaries and pictures.
#![allow(clippy::unwrap_used)] // a failed unwrap is a failed test

use super::RunMeta;
use crate::episode::{EpisodeResult, Method};
use doorstep_core::DeliveryTarget;

/// A flight of `method` to `target` at `scene` taking `time_s`.
pub fn flight(
    method: Method,
    target: DeliveryTarget,
    scene: &str,
    time_s: f64,
    success: bool,
) -> EpisodeResult {
    let text = serde_json::json!({
        "success": success, "target": target, "method": method.cli_name(),
        "segmenter": "oracle", "oracle_used": true, "scene": scene, "seed": 1,
        "time_s": time_s,
        "release_point": if success { serde_json::json!({"x": 0.0, "y": 0.0, "z": 0.0}) } else { serde_json::Value::Null },
        "lot": null, "region": null, "min_clearance_m": 1.0, "release_clearance_m": null,
        "drop_error_m": null, "collision": false, "failure": null, "path_length_m": 10.0,
        "start": {"x": 0.0, "y": 0.0, "z": 25.0}, "phase_times_s": [], "mission_outcome": null,
        "roof_lot": null,
    });
    serde_json::from_value(text).unwrap()
}

/// A run of `methods` on paper-20's front doors.
pub fn meta(methods: Vec<Method>) -> RunMeta {
    serde_json::from_value(serde_json::json!({
        "suite": "paper-20", "suite_seed": 0, "targets": ["front-door"], "methods": methods,
        "only": [], "limit": null, "osm_houses": null, "segmenter": "oracle",
        "segmenter_weights": null, "oracle_used": true, "noiseless": true,
        "door_detector": "oracle", "depth": "stereo", "mission_clearance_m": 2.5,
        "config_hash": "0", "revision": "test", "run_episodes": 2, "run_flights": 6,
        "shard": null,
    }))
    .unwrap()
}
