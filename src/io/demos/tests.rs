//! Unit tests of the demonstrations reader: one per rejection.
use super::*;
use serde_json::json;

fn good() -> Value {
    json!({
        "format": "modeplan.demos/1",
        "task": "reach",
        "features": ["x", "y", "vx"],
        "dt": 0.04,
        "cost": {"squared": [2]},
        "demos": [
            {
                "states": [[0.0, 0.0, 1.0], [0.1, 0.0, 1.0], [0.2, 0.0, 1.0], [0.3, 0.0, 0.0]],
                "goals": [
                    {"t": -1, "features": [0, 1], "value": [0.3, 0.0]},
                    {"t": 3, "terms": [[0, 1.0], [1, -1.0]], "lower": 0.0, "upper": 1.0}
                ],
                "switch_times": [3]
            },
            {"states": [[0.0, 0.0, 1.0], [0.1, 0.0, 1.0]]}
        ]
    })
}

fn reject(v: Value, expected: &str) {
    let text = v.to_string();
    match DemoSet::from_json(&text) {
        Ok(_) => panic!("accepted, expected `{expected}`"),
        Err(e) => {
            let msg = e.to_string();
            assert!(!msg.contains('\n'), "multi-line message: {msg}");
            assert_eq!(msg, expected);
        }
    }
}

fn with(path: &str, x: Value) -> Value {
    let mut v = good();
    *v.pointer_mut(path).unwrap() = x;
    v
}

fn without(key: &str) -> Value {
    let mut v = good();
    v.as_object_mut().unwrap().remove(key);
    v
}

#[test]
fn accepts_a_good_file_and_round_trips() {
    let set = DemoSet::from_json(&good().to_string()).unwrap();
    assert_eq!(set.num_features(), 3);
    assert_eq!(set.demos[0].switch_times, Some(vec![3]));
    assert_eq!(set.demos[1].switch_times, None);
    assert_eq!(set.demos[0].goals[0].resolved_step(4), Some(3));
    let text = set.to_json().unwrap();
    assert!(
        text.starts_with("{\n  \"format\": \"modeplan.demos/1\""),
        "{text}"
    );
    assert!(text.contains("[0.1, 0.0, 1.0]"), "{text}");
    assert_eq!(DemoSet::from_json(&text).unwrap(), set);
}

#[test]
fn rejects_malformed_json_and_wrong_types() {
    let e = DemoSet::from_json("{\"format\": ").unwrap_err().to_string();
    assert!(e.starts_with("not valid JSON: EOF while parsing"), "{e}");
    let e = DemoSet::from_json("[1, 2]").unwrap_err().to_string();
    assert_eq!(e, "(top level): expected an object, got an array");
    let e = DemoSet::from_json("{\"dt\": 1e999}").unwrap_err().to_string();
    assert!(e.contains("number out of range"), "{e}");
    reject(with("/dt", json!("fast")), "dt: expected a number, got a string");
    reject(
        with("/demos/0/states/1/2", json!(null)),
        "demos[0].states[1][2]: expected a number, got null",
    );
    reject(
        with("/demos/0/states/1", json!(3)),
        "demos[0].states[1]: expected an array, got a number",
    );
    reject(
        with("/demos/0/switch_times/0", json!(-1)),
        "demos[0].switch_times[0]: expected a non-negative integer, got -1",
    );
    reject(
        with("/demos/0/goals/0/t", json!(1.5)),
        "demos[0].goals[0].t: expected an integer, got 1.5",
    );
    reject(
        with("/demos/0/goals/1/terms/0", json!([0, 1.0, 2.0])),
        "demos[0].goals[1].terms[0]: expected a [feature, coefficient] pair, got 3 values",
    );
    reject(
        with("/demos/0/goals/0", json!({"t": 0})),
        "demos[0].goals[0]: expected `features` and `value` (a point goal) or `terms` (a linear goal)",
    );
}

#[test]
fn rejects_bad_top_level_fields() {
    reject(without("format"), "format: required field is missing");
    reject(
        with("/format", json!("modeplan.model/1")),
        "format: expected \"modeplan.demos/1\", got \"modeplan.model/1\"",
    );
    reject(without("task"), "task: required field is missing");
    reject(
        with("/features", json!([])),
        "features: must name at least one feature",
    );
    reject(
        with("/features", json!(["x", "y", "x"])),
        "features[2]: duplicate feature name \"x\"",
    );
    reject(
        with("/dt", json!(0.0)),
        "dt: expected a positive finite time step, got 0",
    );
    reject(
        with("/dt", json!(-0.1)),
        "dt: expected a positive finite time step, got -0.1",
    );
    reject(
        with("/demos", json!([])),
        "demos: expected at least one demonstration",
    );
}

#[test]
fn rejects_missing_or_bad_cost() {
    let e = DemoSet::from_json(&without("cost").to_string())
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("cost: required field is missing: the trajectory cost"),
        "{e}"
    );
    reject(
        with("/cost", json!({})),
        "cost: names no feature: give `squared` and/or `differences`",
    );
    reject(
        with("/cost", json!({"squared": [2], "differences": [0, 3]})),
        "cost.differences[1]: feature index 3 out of range (k = 3)",
    );
}

#[test]
fn rejects_bad_states() {
    reject(
        with("/demos/0/states/2", json!([0.2, 0.0])),
        "demos[0].states[2]: expected 3 numbers, got 2",
    );
    reject(
        with("/demos/1/states", json!([[0.0, 0.0, 1.0]])),
        "demos[1].states: expected at least 2 rows, got 1",
    );
    reject(without_states(), "demos[0].states: required field is missing");
    let mut set = DemoSet::from_json(&good().to_string()).unwrap();
    set.demos[1].states[1][2] = f64::NAN;
    assert_eq!(
        set.to_json().unwrap_err().to_string(),
        "demos[1].states[1][2]: number is not finite"
    );
}

fn without_states() -> Value {
    let mut v = good();
    v.pointer_mut("/demos/0")
        .unwrap()
        .as_object_mut()
        .unwrap()
        .remove("states");
    v
}

#[test]
fn rejects_bad_goals() {
    reject(
        with("/demos/0/goals/0/t", json!(4)),
        "demos[0].goals[0].t: step 4 outside [-4, 4)",
    );
    reject(
        with("/demos/0/goals/0/t", json!(-5)),
        "demos[0].goals[0].t: step -5 outside [-4, 4)",
    );
    reject(
        with("/demos/0/goals/0/features", json!([0, 3])),
        "demos[0].goals[0].features[1]: feature index 3 out of range (k = 3)",
    );
    reject(
        with("/demos/0/goals/0/value", json!([0.3])),
        "demos[0].goals[0].value: expected 2 numbers (one per feature), got 1",
    );
    reject(
        with("/demos/0/goals/0/features", json!([])),
        "demos[0].goals[0].features: must name at least one feature",
    );
    reject(
        with("/demos/0/goals/1/terms/1/0", json!(7)),
        "demos[0].goals[1].terms[1][0]: feature index 7 out of range (k = 3)",
    );
    reject(
        with("/demos/0/goals/1/lower", json!(2.0)),
        "demos[0].goals[1].lower: lower bound 2 is above upper bound 1",
    );
    reject(
        with("/demos/0/goals/1", json!({"t": 0, "terms": [[0, 1.0]]})),
        "demos[0].goals[1]: a linear goal needs `equals`, `lower` or `upper`",
    );
    reject(
        with(
            "/demos/0/goals/1",
            json!({"t": 0, "terms": [[0, 1.0]], "equals": 0.0, "upper": 1.0}),
        ),
        "demos[0].goals[1].equals: cannot be combined with `lower` or `upper`",
    );
}

#[test]
fn rejects_bad_switch_times() {
    reject(
        with("/demos/0/switch_times", json!([0])),
        "demos[0].switch_times[0]: switch time 0 is not inside (0, 4)",
    );
    reject(
        with("/demos/0/switch_times", json!([4])),
        "demos[0].switch_times[0]: switch time 4 is not inside (0, 4)",
    );
    reject(
        with("/demos/0/switch_times", json!([2, 2])),
        "demos[0].switch_times[1]: switch time 2 is not after the previous one (2): switch times must be strictly increasing",
    );
    let mut v = good();
    v.pointer_mut("/demos/0")
        .unwrap()
        .as_object_mut()
        .unwrap()
        .insert("expert_switch_times".into(), json!([3, 1]));
    reject(
        v,
        "demos[0].expert_switch_times[1]: switch time 1 is not after the previous one (3): switch times must be strictly increasing",
    );
    // `[]` is one mode, `null` is "to be inferred".
    let set = DemoSet::from_json(&with("/demos/0/switch_times", json!([])).to_string()).unwrap();
    assert_eq!(set.demos[0].switch_times, Some(vec![]));
    let set = DemoSet::from_json(&with("/demos/0/switch_times", json!(null)).to_string()).unwrap();
    assert_eq!(set.demos[0].switch_times, None);
}
