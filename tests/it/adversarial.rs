//! Adversarial inputs, one table: each bad input with the exact error
//! message or status it gets. Every reader, the planner, the solvers and
//! the LP reader answer bad data with a typed error or a status, never a
//! panic or a silent default.
use crate::common;
use modeplan::backends::{self, BackendId, SolveRequest};
use modeplan::io::read_lp;
use modeplan::ir::{LinExpr, Problem};
use modeplan::learn::ModeModel;
use modeplan::plan::{plan, PlanSettings};
use modeplan::task::Plan;
use modeplan::task::{DemoSet, Goal};
use modeplan::task::{Obstacle, PlanningProblem, Search, PROBLEM_FORMAT};
use serde_json::{json, Value};

// ------------------------------------------------------------------ inputs

fn demos_value() -> Value {
    json!({
        "format": "modeplan.demos/1",
        "task": "t",
        "features": ["p", "v"],
        "dt": 0.1,
        "cost": {"squared": [1]},
        "demos": [{
            "states": [[0.0, 0.5], [0.5, 0.5], [1.0, 0.0], [1.0, 0.0]],
            "goals": [{"t": -1, "features": [0], "value": [1.0]}]
        }]
    })
}

fn demos_with(edit: impl FnOnce(&mut Value)) -> String {
    let mut v = demos_value();
    edit(&mut v);
    match DemoSet::from_json(&v.to_string()) {
        Ok(_) => "ok".into(),
        Err(e) => e.to_string(),
    }
}

/// 1-D point mass (p, v): mode "stay" (p' = p, v' = 0) and "move" (p' = p + v).
fn model() -> ModeModel {
    common::point_mass()
}

fn model_with(edit: impl FnOnce(&mut ModeModel)) -> String {
    let mut m = model();
    edit(&mut m);
    let text = serde_json::to_string(&m).expect("a model serialises");
    match ModeModel::from_json(&text) {
        Ok(_) => "ok".into(),
        Err(e) => e.to_string(),
    }
}

fn point(t: i64, features: Vec<usize>, value: Vec<f64>) -> Goal {
    Goal::Point { t, features, value }
}

fn problem() -> PlanningProblem {
    PlanningProblem {
        free_initial: Vec::new(),
        format: PROBLEM_FORMAT.into(),
        horizon: 11,
        initial: vec![0.0, 0.0],
        goals: vec![point(-1, vec![0], vec![1.0])],
        obstacles: vec![],
        search: Search::Bfs { max_depth: 3 },
        cost: None,
        warm_start: None,
        features: None,
        lift: None,
    }
}

fn problem_json_with(edit: impl FnOnce(&mut Value)) -> String {
    let mut v = serde_json::to_value(problem()).expect("a problem serialises");
    edit(&mut v);
    match PlanningProblem::from_json(&v.to_string()) {
        Ok(_) => "ok".into(),
        Err(e) => e.to_string(),
    }
}

/// Plans `problem()` after `edit` (sequentially, the paper's search) and
/// reports the error, or the status, mode sequence and final position.
fn plan_with(edit: impl FnOnce(&mut PlanningProblem)) -> String {
    plan_models(&[model()], edit)
}

fn plan_models(models: &[ModeModel], edit: impl FnOnce(&mut PlanningProblem)) -> String {
    let mut p = problem();
    edit(&mut p);
    // The paper's search: the counts below are its counts.
    let settings = PlanSettings {
        parallel: false,
        ..PlanSettings::paper()
    };
    match plan(models, &p, &settings) {
        Ok(r) => {
            let last = r.states.last().map_or(f64::NAN, |x| x[0]);
            format!("{} {:?} p_T={:.4}", r.status, r.mode_sequence, last + 0.0)
        }
        Err(e) => e.to_string(),
    }
}

fn plan_file_with(edit: impl FnOnce(&mut Value)) -> String {
    let mut v = json!({
        "format": "modeplan.plan/1",
        "status": "optimal",
        "mode_sequence": [0, 1],
        "switch_times": [2],
        "states": [[0.0, 0.0], [0.5, 0.5], [1.0, 0.5], [1.0, 0.0]],
        "objective": 0.42,
        "stats": {"nodes_expanded": 3, "solve_ms": 4.1, "backend": "sqp"}
    });
    edit(&mut v);
    match Plan::from_json(&v.to_string()) {
        Ok(_) => "ok".into(),
        Err(e) => e.to_string(),
    }
}

fn lp(text: &str) -> String {
    match read_lp(text) {
        Ok(m) => format!("ok ({} variables)", m.problem.num_vars()),
        Err(e) => e.to_string(),
    }
}

/// Solves with a named backend and reports the status or the error.
fn solve(id: BackendId, p: &Problem) -> String {
    match SolveRequest::new(p).backend(id).solve() {
        Ok(s) => s.status.to_string(),
        Err(e) => e.to_string(),
    }
}

fn two_var_problem(edit: impl FnOnce(&mut Problem)) -> Problem {
    let mut p = Problem::new();
    let x = p.add_free_var();
    let y = p.add_free_var();
    p.add_squared_cost(&(x - 1.0), 1.0);
    p.add_squared_cost(&(y - 2.0), 1.0);
    edit(&mut p);
    p
}

// ------------------------------------------------------------------ table

type Case = (&'static str, Box<dyn Fn() -> String>, &'static str);

fn cases() -> Vec<Case> {
    let nan = f64::NAN;
    let inf = f64::INFINITY;
    vec![
        // NaN / Inf anywhere.
        (
            "demos: a number beyond f64 (1e400)",
            Box::new(|| DemoSet::from_json(&demos_value().to_string().replace("0.5]", "1e400]")).map_or_else(|e| e.to_string(), |_| "ok".into())),
            "not valid JSON: number out of range at line 1 column 102",
        ),
        (
            "demos: NaN in a state (built in code)",
            Box::new(move || {
                let mut s = DemoSet::from_json(&demos_value().to_string()).unwrap();
                s.demos[0].states[2][1] = nan;
                s.validate().map_or_else(|e| e.to_string(), |_| "ok".into())
            }),
            "demos[0].states[2][1]: number is not finite",
        ),
        (
            "demos: infinite goal value (built in code)",
            Box::new(move || {
                let mut s = DemoSet::from_json(&demos_value().to_string()).unwrap();
                s.demos[0].goals[0] = point(-1, vec![0], vec![inf]);
                s.validate().map_or_else(|e| e.to_string(), |_| "ok".into())
            }),
            "demos[0].goals[0].value[0]: number is not finite",
        ),
        (
            "problem: NaN initial state (built in code)",
            Box::new(move || plan_with(|p| p.initial[1] = nan)),
            "problem: initial[1]: number is not finite",
        ),
        (
            "problem file: 1e400 in the initial state",
            Box::new(|| {
                let text = serde_json::to_string(&problem())
                    .unwrap()
                    .replace("\"initial\":[0.0", "\"initial\":[1e400");
                PlanningProblem::from_json(&text).map_or_else(|e| e.to_string(), |_| "ok".into())
            }),
            "not valid JSON: number out of range at line 1 column 60",
        ),
        (
            "model file: a NaN literal in W",
            Box::new(|| {
                let text = serde_json::to_string(&model()).unwrap().replacen("-1.0", "NaN", 1);
                ModeModel::from_json(&text).map_or_else(|e| e.to_string(), |_| "ok".into())
            }),
            "not valid JSON: expected value at line 1 column 89",
        ),
        (
            "problem: infinite obstacle centre",
            Box::new(move || {
                plan_with(|p| {
                    p.obstacles = vec![Obstacle::sphere(vec![0, 1], vec![inf, 0.0], 0.1)]
                })
            }),
            "problem: obstacles[0].center: centre must be finite and sizes finite and > 0",
        ),
        (
            "model: NaN in W",
            Box::new(move || model_with(|m| m.modes[1].w[0][2] = nan)),
            "not valid JSON: invalid type: null, expected f64 at line 1 column 151",
        ),
        (
            "model: NaN in W (built in code)",
            Box::new(move || {
                let mut m = model();
                m.modes[1].w[0][2] = nan;
                m.validate().map_or_else(|e| e.to_string(), |_| "ok".into())
            }),
            "modes[1].W[0]: non-finite number",
        ),
        (
            "LP: NaN coefficient",
            Box::new(|| lp("Minimize\n obj: nan x\nEnd\n")),
            "line 2: expected `+` or `-` between terms (or an unknown section keyword)",
        ),
        (
            "LP: coefficient beyond f64",
            Box::new(|| lp("Minimize\n obj: x\nSubject To\n c: 1e400 x <= 1\nEnd\n")),
            "line 4: malformed number `1e400`",
        ),
        (
            "LP: infinite right-hand side of an equality",
            Box::new(|| lp("Minimize\n obj: x\nSubject To\n c: x = inf\nEnd\n")),
            "line 4: infinite right-hand side",
        ),
        (
            "IR: NaN cost coefficient",
            Box::new(move || solve(BackendId::Kkt, &two_var_problem(|p| p.add_linear_objective(nan * p.var(0).unwrap())))),
            "invalid problem: objective q 0: non-finite number NaN",
        ),
        // Empty and too short.
        (
            "demos: empty list",
            Box::new(|| demos_with(|v| v["demos"] = json!([]))),
            "demos: expected at least one demonstration",
        ),
        (
            "demos: T = 1",
            Box::new(|| demos_with(|v| v["demos"][0]["states"] = json!([[0.0, 0.0]]))),
            "demos[0].states: expected at least 2 rows, got 1",
        ),
        (
            "problem file: horizon 1",
            Box::new(|| problem_json_with(|v| v["horizon"] = json!(1))),
            "horizon: must be at least 2, got 1",
        ),
        (
            "plan file: one state row",
            Box::new(|| plan_file_with(|v| v["states"] = json!([[0.0, 0.0]]))),
            "states: expected at least 2 rows, got 1",
        ),
        // Dimensions.
        (
            "model with 2 features, problem with 3",
            Box::new(|| plan_with(|p| p.initial = vec![0.0, 0.0, 0.0])),
            "problem initial state has 3 numbers, the model has 2 features",
        ),
        (
            "two models with different feature counts",
            Box::new(|| {
                let mut m3 = model();
                m3.features.push("w".into());
                for c in &mut m3.modes {
                    for row in &mut c.w {
                        row.insert(2, 0.0);
                        row.push(0.0);
                    }
                }
                plan_models(&[model(), m3], |_| {})
            }),
            "model 1 has 3 features, model 0 has 2",
        ),
        (
            "demos: a row with one number too few",
            Box::new(|| demos_with(|v| v["demos"][0]["states"][1] = json!([0.5]))),
            "demos[0].states[1]: expected 2 numbers, got 1",
        ),
        (
            "plan file: ragged states",
            Box::new(|| plan_file_with(|v| v["states"][2] = json!([1.0]))),
            "states[2]: expected 2 numbers, got 1",
        ),
        (
            "plan file: switch times do not match the modes",
            Box::new(|| plan_file_with(|v| v["switch_times"] = json!([]))),
            "switch_times: expected 1 switch times (one fewer than modes), got 0",
        ),
        // Goal steps.
        (
            "demos: goal at t = T",
            Box::new(|| demos_with(|v| v["demos"][0]["goals"][0]["t"] = json!(4))),
            "demos[0].goals[0].t: step 4 outside [-4, 4)",
        ),
        (
            "demos: goal at t = -T - 1",
            Box::new(|| demos_with(|v| v["demos"][0]["goals"][0]["t"] = json!(-5))),
            "demos[0].goals[0].t: step -5 outside [-4, 4)",
        ),
        (
            "problem file: goal at t = T",
            Box::new(|| problem_json_with(|v| v["goals"][0]["t"] = json!(11))),
            "goals[0].t: step 11 outside [-11, 11)",
        ),
        (
            "planner: goal at t = -T - 1 (built in code)",
            Box::new(|| plan_with(|p| p.goals[0] = point(-12, vec![0], vec![1.0]))),
            "problem: goals[0].t: step -12 outside [-11, 11)",
        ),
        (
            "planner: obstacle naming a feature the model lacks",
            Box::new(|| {
                plan_with(|p| {
                    p.obstacles = vec![Obstacle::sphere(vec![0, 2], vec![5.0, 5.0], 0.1)]
                })
            }),
            "problem: obstacles[0].features: feature index 2 out of range (k = 2)",
        ),
        (
            "problem: relative obstacle with too few reference features",
            Box::new(|| {
                problem_json_with(|v| {
                    v["obstacles"] = json!([{"shape": "sphere", "features": [0, 1], "center": [0.0, 0.0],
                                             "radius": 0.1, "relative_to": [1]}])
                })
            }),
            "obstacles[0].relative_to: expected 2 numbers, got 1",
        ),
        (
            "problem: obstacle with one feature",
            Box::new(|| {
                problem_json_with(|v| {
                    v["obstacles"] = json!([{"shape": "box", "features": [0], "center": [5.0],
                                             "half_extents": [0.1], "relative_to": [0]}])
                })
            }),
            "obstacles[0].features: needs 2 or 3 features, got 1",
        ),
        (
            // Four features, so that every check before this one passes: two
            // obstacle features, two references in range, one shared.
            "problem: obstacle relative to one of its own features",
            Box::new(|| {
                problem_json_with(|v| {
                    v["initial"] = json!([0.0, 0.0, 0.0, 0.0]);
                    v["obstacles"] = json!([{"shape": "box", "features": [0, 1], "center": [5.0, 5.0],
                                             "half_extents": [0.1, 0.1], "relative_to": [2, 1]}])
                })
            }),
            "obstacles[0].relative_to: feature 1 is also one of the obstacle's features",
        ),
        (
            "planner: obstacle relative to itself",
            Box::new(|| {
                plan_with(|p| {
                    p.obstacles = vec![Obstacle::sphere(vec![0, 1], vec![5.0, 5.0], 0.1).relative(vec![1, 0])]
                })
            }),
            "problem: obstacles[0].relative_to: feature 1 is also one of the obstacle's features",
        ),
        (
            "problem: free initial feature out of range",
            Box::new(|| problem_json_with(|v| v["free_initial"] = json!([0, 7]))),
            "free_initial: feature index 7 out of range (k = 2)",
        ),
        // Infeasible and degenerate tasks.
        (
            "planner: contradictory goals",
            Box::new(|| {
                plan_with(|p| {
                    p.goals.push(point(-1, vec![0], vec![2.0]));
                })
            }),
            // The direct KKT solve cannot certify these goals contradictory; the
            // planner then asks the convex backend, when one is compiled in.
            if cfg!(any(feature = "clarabel", feature = "osqp")) {
                "no feasible plan up to depth 3 (6 nodes tried; the last: [1, 0, 1]: solver status primal_infeasible)"
            } else {
                "no feasible plan up to depth 3 (6 nodes tried; the last: [1, 0, 1]: solver status numerical_error)"
            },
        ),
        (
            "planner: goal at t = 0 other than the initial state",
            Box::new(|| plan_with(|p| p.goals.push(point(0, vec![0], vec![0.5])))),
            "no feasible plan up to depth 3 (6 nodes tried; the last: [1, 0, 1]: solver status primal_infeasible)",
        ),
        (
            "planner: start inside the goal (goal = initial state)",
            Box::new(|| plan_with(|p| p.goals = vec![point(-1, vec![0, 1], vec![0.0, 0.0])])),
            "optimal [0] p_T=0.0000",
        ),
        (
            "planner: start on a goal at t = 0 (redundant with the initial state)",
            Box::new(|| plan_with(|p| p.goals.push(point(0, vec![0, 1], vec![0.0, 0.0])))),
            "optimal [1] p_T=1.0000",
        ),
        (
            "planner: obstacle containing the initial state",
            Box::new(|| {
                plan_with(|p| {
                    p.obstacles = vec![Obstacle::cuboid(vec![0, 1], vec![0.0, 0.0], vec![0.1, 0.1])]
                })
            }),
            "obstacles[0] contains the initial state",
        ),
        (
            "kkt: contradictory equalities",
            Box::new(|| {
                solve(
                    BackendId::Kkt,
                    &two_var_problem(|p| {
                        let (x, y) = (p.var(0).unwrap(), p.var(1).unwrap());
                        p.add_constraint((x + y).eq(1.0));
                        p.add_constraint((x + y).eq(2.0));
                    }),
                )
            }),
            "primal_infeasible",
        ),
        (
            "chooser: contradictory inequalities",
            Box::new(|| {
                let p = two_var_problem(|p| {
                    let x = p.var(0).unwrap();
                    p.add_constraint(LinExpr::from(x).ge(1.0));
                    p.add_constraint(LinExpr::from(x).le(0.0));
                });
                match backends::choose(&p) {
                    Ok(id) => format!("{id}: {}", solve(id, &p)),
                    Err(e) => e.to_string(),
                }
            }),
            if cfg!(feature = "clarabel") {
                "clarabel: primal_infeasible"
            } else {
                "backend `clarabel` is not compiled in (enable cargo feature `clarabel`)"
            },
        ),
        // Models.
        (
            "model: an all-zero W row",
            Box::new(|| model_with(|m| m.modes[0].w.push(vec![0.0; 4]))),
            "modes[0].W[2]: an all-zero row constrains nothing",
        ),
        (
            "model: a duplicated W row",
            Box::new(|| model_with(|m| m.modes[0].w.push(vec![1.0, 0.0, -1.0, 0.0]))),
            "modes[0].W[2]: duplicates row 0",
        ),
        (
            "model: a duration outside (0, 1]",
            Box::new(|| model_with(|m| m.modes[1].duration = Some(1.5))),
            "modes[1].duration: must be in (0, 1], got 1.5",
        ),
        (
            "model: a zero duration",
            Box::new(|| model_with(|m| m.modes[0].duration = Some(0.0))),
            "modes[0].duration: must be in (0, 1], got 0",
        ),
        (
            "model: a negative acceleration weight",
            Box::new(|| model_with(|m| m.acceleration = Some(-1.0))),
            "acceleration: must be finite and >= 0, got -1",
        ),
        (
            "model: no modes",
            Box::new(|| model_with(|m| m.modes.clear())),
            "modes: a model needs at least one mode",
        ),
        (
            "model: W with the wrong width",
            Box::new(|| model_with(|m| m.modes[1].w[0].pop().map_or((), |_| ()))),
            "modes[1].W[0]: expected 4 numbers (2k), got 3",
        ),
        (
            "model: mode_sequence naming a missing mode",
            Box::new(|| model_with(|m| m.mode_sequence = vec![0, 2])),
            "mode_sequence[1]: mode 2 does not exist (2 modes)",
        ),
        (
            "planner: sequence naming a missing mode",
            Box::new(|| plan_with(|p| p.search = Search::Sequence { sequence: vec![0, 5] })),
            "search.sequence names mode 5, the models have 2",
        ),
        // LP files.
        (
            "LP: unknown section",
            Box::new(|| lp("Minimize\n obj: x\nSubject To\n c: x >= 1\nFoo\n x <= 3\nEnd\n")),
            "line 5: unknown section `Foo`",
        ),
        (
            "LP: general integers",
            Box::new(|| lp("Minimize\n obj: x\nGenerals\n x\nEnd\n")),
            "line 3: general integer variables (`Generals`) are not supported",
        ),
        (
            "LP: duplicate row name",
            Box::new(|| lp("Minimize\n obj: x + y\nSubject To\n c: x + y >= 1\n c: x - y <= 2\nEnd\n")),
            "line 5: duplicate row name `c`",
        ),
        (
            "LP: binary with bounds [0, 5]",
            Box::new(|| lp("Minimize\n obj: x + b\nBounds\n b <= 5\nBinaries\n b\nEnd\n")),
            "line 4: binary variable `b` has bounds [0, 5] (must be 0 or 1)",
        ),
        (
            "LP: no objective",
            Box::new(|| lp("Subject To\n c: x >= 1\nEnd\n")),
            "no objective section (Minimize or Maximize)",
        ),
        // Huge dimensions.
        (
            "problem file: horizon 10^12",
            Box::new(|| problem_json_with(|v| v["horizon"] = json!(1_000_000_000_000u64))),
            "horizon: problem too large: horizon 1000000000000 × 2 features = 2000000000000 values (limit 1000000)",
        ),
        (
            "planner: max_depth 10^12 (clamped to horizon - 1 = 10)",
            Box::new(|| {
                plan_with(|p| {
                    p.goals.push(point(-1, vec![0], vec![2.0]));
                    p.search = Search::Bfs {
                        max_depth: 1_000_000_000_000,
                    };
                })
            }),
            "no feasible plan up to depth 10 (20 nodes tried; the last: [1, 0, 1, 0, 1, 0, 1, 0, 1, 0]: solver status primal_infeasible)",
        ),
        (
            "planner: 40 modes to depth 5 (too many sequences)",
            Box::new(|| {
                let mut m = model();
                for i in 0..38 {
                    let mut c = m.modes[0].clone();
                    c.name = format!("s{i}");
                    c.w[0][0] = 1.0 + f64::from(i);
                    m.modes.push(c);
                }
                plan_models(&[m], |p| {
                    p.goals.push(point(-1, vec![0], vec![2.0]));
                    p.search = Search::Bfs { max_depth: 5 };
                })
            }),
            "search too large: 2372760 mode sequences at depth 4 (limit 100000)",
        ),
        (
            "LP: text over the size limit",
            Box::new(|| {
                let big = "\\".repeat(modeplan::io::lp::MAX_LP_BYTES + 1);
                lp(&big)
            }),
            "LP text too large: 268435457 bytes (limit 268435456)",
        ),
    ]
}

#[test]
fn every_bad_input_gets_its_exact_error_or_status() {
    let mut wrong = Vec::new();
    for (name, run, expected) in cases() {
        let got = run();
        if got != expected {
            wrong.push(format!("{name}:\n   expected: {expected}\n        got: {got}"));
        }
    }
    assert!(
        wrong.is_empty(),
        "{} cases differ:\n{}",
        wrong.len(),
        wrong.join("\n")
    );
}
