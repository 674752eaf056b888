//! Loading bad scene files: each kind of mistake gives one line naming the
//! file, the field path and the value, and nothing a file contains panics.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use doorstep_sim::generate::{GeneratorParams, generate};
use doorstep_sim::world::{Scene, SceneError};
use proptest::prelude::*;
use serde_json::{Value, json};

const FIXTURE: &str = include_str!("fixtures/one_house.json");
const FILE: &str = "bad.json";

fn fixture() -> Value {
    serde_json::from_str(FIXTURE).unwrap()
}

/// Loads an edited fixture and returns the error's one-line message.
fn error_of(v: &Value) -> (SceneError, String) {
    let err = Scene::from_json_str(&v.to_string(), FILE).expect_err("the scene should be rejected");
    let msg = err.to_string();
    assert!(!msg.contains('\n'), "not one line: {msg}");
    assert!(msg.starts_with(FILE), "no file name: {msg}");
    (err, msg)
}

fn assert_invalid(v: &Value, path: &str, needle: &str) {
    let (err, msg) = error_of(v);
    match err {
        SceneError::Invalid { path: p, .. } => assert_eq!(p, path, "{msg}"),
        other => panic!("expected a validation error, got {other:?}"),
    }
    assert!(msg.contains(needle), "{msg} lacks {needle:?}");
}

fn assert_parse(v: &Value, path: &str, needle: &str) {
    let (err, msg) = error_of(v);
    match err {
        SceneError::Parse { path: p, .. } => assert_eq!(p, path, "{msg}"),
        other => panic!("expected a parse error, got {other:?}"),
    }
    assert!(msg.contains(needle), "{msg} lacks {needle:?}");
}

#[test]
fn the_fixture_is_valid() {
    Scene::from_json_str(FIXTURE, "one_house.json").unwrap();
}

#[test]
fn wrong_type() {
    let mut v = fixture();
    v["lots"][0]["house"]["wall_height_m"] = json!("tall");
    assert_parse(
        &v,
        "lots[0].house.wall_height_m",
        "invalid type: string \"tall\"",
    );
    let mut v = fixture();
    v["lots"][0]["house"]["roof"]["kind"] = json!("dome");
    assert_parse(&v, "lots[0].house.roof.kind", "unknown variant `dome`");
}

#[test]
fn missing_and_unknown_fields() {
    let mut v = fixture();
    v["lots"][0]["house"]
        .as_object_mut()
        .unwrap()
        .remove("wall_height_m");
    assert_parse(&v, "lots[0].house", "missing field `wall_height_m`");
    let mut v = fixture();
    v["lots"][0]["house"]["colour"] = json!("red");
    assert_parse(&v, "lots[0].house.colour", "unknown field `colour`");
}

#[test]
fn broken_json() {
    let err = Scene::from_json_str("{\"name\": \"x\",", FILE).unwrap_err();
    assert!(matches!(err, SceneError::Parse { .. }), "{err}");
    let err = Scene::from_json_str("", FILE).unwrap_err();
    assert!(err.to_string().starts_with(FILE));
    let err = Scene::from_json_str(&format!("{FIXTURE} trailing"), FILE).unwrap_err();
    assert!(matches!(err, SceneError::Parse { .. }), "{err}");
}

#[test]
fn negative_and_zero_sizes() {
    let mut v = fixture();
    v["lots"][0]["house"]["footprint"]["wings"][0]["half_width_m"] = json!(-6.0);
    assert_invalid(
        &v,
        "lots[0].house.footprint.wings[0].half_width_m",
        "= -6: must be greater than zero",
    );
    let mut v = fixture();
    v["streets"][0]["road_width_m"] = json!(0.0);
    assert_invalid(&v, "streets[0].road_width_m", "must be greater than zero");
    let mut v = fixture();
    v["lots"][0]["trees"][0]["canopy_radius_m"] = json!(-1.0);
    assert_invalid(
        &v,
        "lots[0].trees[0].canopy_radius_m",
        "must be greater than zero",
    );
    let mut v = fixture();
    v["lots"][0]["house"]["roof"]["overhang_m"] = json!(-0.5);
    assert_invalid(&v, "lots[0].house.roof.overhang_m", "must not be negative");
}

#[test]
fn non_finite_numbers() {
    // 1e39 parses as an f64 but overflows f32 to infinity.
    let text = FIXTURE.replace("\"wall_height_m\": 3.0", "\"wall_height_m\": 1e39");
    let err = Scene::from_json_str(&text, FILE).unwrap_err();
    let msg = err.to_string();
    assert!(
        msg.contains("lots[0].house.wall_height_m")
            && msg.contains("inf")
            && msg.contains("finite"),
        "{msg}"
    );
    let text = FIXTURE.replace("\"position\": [-8.0, 8.0]", "\"position\": [-8.0, -1e39]");
    let msg = Scene::from_json_str(&text, FILE).unwrap_err().to_string();
    assert!(
        msg.contains("lots[0].trees[0].position") && msg.contains("finite"),
        "{msg}"
    );
}

#[test]
fn overlapping_houses() {
    let mut v = fixture();
    let mut other = v["lots"][0].clone();
    // Same lot shifted 3 m east: the houses overlap.
    let shift = |p: &mut Value| {
        let x = p[0].as_f64().unwrap();
        p[0] = json!(x + 3.0);
    };
    for p in other["boundary"].as_array_mut().unwrap() {
        shift(p);
    }
    shift(&mut other["house"]["footprint"]["wings"][0]["center"]);
    shift(&mut other["house"]["garage"]["center"]);
    for d in other["house"]["doors"].as_array_mut().unwrap() {
        shift(&mut d["position"]);
    }
    for w in other["house"]["windows"].as_array_mut().unwrap() {
        shift(&mut w["position"]);
    }
    v["lots"].as_array_mut().unwrap().push(other);
    assert_invalid(&v, "lots[1].house.footprint", "overlaps lots[0].house");
}

#[test]
fn door_not_on_a_wall() {
    let mut v = fixture();
    v["lots"][0]["house"]["doors"][0]["position"] = json!([0.0, 12.0]);
    assert_invalid(
        &v,
        "lots[0].house.doors[0].position",
        "is not on an outside wall",
    );
    // On the wall between house and garage (inside): not an outside wall.
    let mut v = fixture();
    v["lots"][0]["house"]["doors"][2]["position"] = json!([6.0, 18.0]);
    assert_invalid(
        &v,
        "lots[0].house.doors[2].position",
        "is not on an outside wall",
    );
    // Wider than its wall.
    let mut v = fixture();
    v["lots"][0]["house"]["doors"][0]["width_m"] = json!(13.0);
    assert_invalid(&v, "lots[0].house.doors[0].position", "does not fit");
    // A window off the wall too.
    let mut v = fixture();
    v["lots"][0]["house"]["windows"][0]["position"] = json!([-3.5, 14.0]);
    assert_invalid(
        &v,
        "lots[0].house.windows[0].position",
        "is not on an outside wall",
    );
}

#[test]
fn recipient_out_of_range() {
    let mut v = fixture();
    v["recipient"] = json!(3);
    assert_invalid(
        &v,
        "recipient",
        "= 3: is out of range: the scene has 1 lots",
    );
}

#[test]
fn load_reports_missing_files() {
    let err = Scene::load(std::path::Path::new("/nonexistent/scene.json")).unwrap_err();
    assert!(matches!(err, SceneError::Io { .. }));
    assert!(
        err.to_string()
            .starts_with("/nonexistent/scene.json: cannot read")
    );
}

fn number_paths(v: &Value, path: &mut Vec<Value>, out: &mut Vec<Vec<Value>>) {
    match v {
        Value::Number(_) => out.push(path.clone()),
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                path.push(json!(i));
                number_paths(x, path, out);
                path.pop();
            }
        }
        Value::Object(o) => {
            for (k, x) in o {
                path.push(json!(k));
                number_paths(x, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

fn at<'a>(v: &'a mut Value, path: &[Value]) -> &'a mut Value {
    path.iter().fold(v, |v, k| match k {
        Value::Number(i) => &mut v[i.as_u64().unwrap() as usize],
        Value::String(s) => &mut v[s.as_str()],
        _ => unreachable!(),
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    /// Any number in a generated scene replaced by anything: loading returns
    /// a scene or an error, and a scene that loads can be queried and built.
    #[test]
    fn no_bad_number_panics(seed in 1u64..6, picks in proptest::collection::vec((any::<prop::sample::Index>(), prop_oneof![
        Just(-1.0f64), Just(0.0), Just(1e39), Just(-1e39), Just(1e-30), Just(1e7), Just(7.0), -100.0..100.0f64
    ]), 1..4)) {
        let scene = generate(seed, &GeneratorParams::default());
        let mut v: Value = serde_json::from_str(&scene.to_json_pretty()).unwrap();
        let mut paths = Vec::new();
        number_paths(&v, &mut Vec::new(), &mut paths);
        for (idx, x) in &picks {
            let p = &paths[idx.index(paths.len())];
            *at(&mut v, p) = json!(x);
        }
        if let Ok(s) = Scene::from_json_str(&v.to_string(), "fuzz.json") {
            let r = s.recipient();
            let _ = s.drop_point(r);
            let _ = s.region_at(glam::Vec2::new(1.0, 2.0));
            let _ = s.obstacle_clearance_2d(glam::Vec2::ZERO);
            let g = s.build_geometry();
            prop_assert!(!g.primitives.is_empty());
        }
    }
}

#[test]
fn huge_polygons_are_refused_not_ground_through() {
    let mut v = fixture();
    let ring: Vec<Value> = (0..5000)
        .map(|i| {
            let a = i as f64 / 5000.0 * std::f64::consts::TAU;
            json!([a.cos(), 20.0 + a.sin()])
        })
        .collect();
    v["lots"][0]["flower_beds"] = json!([{ "polygon": ring }]);
    assert_invalid(
        &v,
        "lots[0].flower_beds[0].polygon",
        "more than 2048 points",
    );
}
