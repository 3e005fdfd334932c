//! The planner on a hand-made two-mode model of a 1-D point mass
//! (features: position p, velocity v).
use crate::common::{self, free_point};
use modeplan::learn::ModeModel;
use modeplan::plan::{plan, PlanError, PlanSettings, SegmentLengths};
use modeplan::task::{CostSpec, Goal};
use modeplan::task::{PlanningProblem, Search, PROBLEM_FORMAT};

/// Mode 0 "stay": p_{t+1} = p_t, v_{t+1} = 0. Mode 1 "move": p_{t+1} = p_t + v_t.
fn model() -> ModeModel {
    common::point_mass()
}

fn problem(goal: f64, search: Search) -> PlanningProblem {
    PlanningProblem {
        free_initial: Vec::new(),
        format: PROBLEM_FORMAT.into(),
        horizon: 21,
        initial: vec![0.0, 0.0],
        goals: vec![Goal::Point {
            t: -1,
            features: vec![0],
            value: vec![goal],
        }],
        obstacles: vec![],
        search,
        cost: None,
        warm_start: None,
        features: None,
        lift: None,
    }
}

/// The paper's search: any mode after any other.
fn papers() -> PlanSettings {
    PlanSettings {
        ..PlanSettings::paper()
    }
}

#[test]
fn bfs_returns_the_shortest_feasible_sequence() {
    let m = [model()];
    // Reaching p = 1 needs the move mode: [0] alone cannot, [1] can.
    let p = plan(&m, &problem(1.0, Search::Bfs { max_depth: 3 }), &papers()).unwrap();
    assert_eq!(p.mode_sequence, vec![1]);
    assert_eq!(p.stats.nodes_expanded, 2); // [0] tried first, then [1]
    assert!((p.states[20][0] - 1.0).abs() < 1e-6);
    // Staying at 0 is feasible with the first node already.
    let p = plan(&m, &problem(0.0, Search::Bfs { max_depth: 3 }), &papers()).unwrap();
    assert_eq!(p.mode_sequence, vec![0]);
    assert_eq!(p.stats.nodes_expanded, 1);
}

#[test]
fn the_default_search_starts_as_the_demonstrations_did() {
    let m = [model()];
    assert_eq!(m[0].mode_sequence, vec![0, 1]);
    // The model was trained on stay then move ([0, 1]): a plan starts with
    // stay and ends with move, as the demonstration did, so [0, 1] is the
    // first sequence, and the only one up to depth 2 ([0] and [0, 0] end
    // in stay).
    let pr = problem(1.0, Search::Bfs { max_depth: 3 });
    let p = plan(&m, &pr, &PlanSettings::default()).unwrap();
    assert_eq!(p.mode_sequence, vec![0, 1]);
    assert_eq!((p.stats.nodes_expanded, p.stats.nodes_screened), (1, 0));
    assert!((p.states[20][0] - 1.0).abs() < 1e-6);
    let unscreened = PlanSettings {
        screen: false,
        ..PlanSettings::default()
    };
    let q = plan(&m, &pr, &unscreened).unwrap();
    assert_eq!(q.mode_sequence, vec![0, 1]);
    assert_eq!((q.stats.nodes_expanded, q.stats.nodes_screened), (1, 0));
    // The paper's transitions start and end anywhere: depth 1 holds [0],
    // which cannot move p (the screen skips it), and [1], move alone,
    // which the best-first order solves first without the screen too.
    let any = |screen| PlanSettings {
        transitions: modeplan::plan::Transitions::Any,
        screen,
        ..PlanSettings::default()
    };
    let a = plan(&m, &pr, &any(true)).unwrap();
    assert_eq!(a.mode_sequence, vec![1]);
    assert_eq!((a.stats.nodes_expanded, a.stats.nodes_screened), (1, 1));
    let b = plan(&m, &pr, &any(false)).unwrap();
    assert_eq!(b.mode_sequence, vec![1]);
    assert_eq!((b.stats.nodes_expanded, b.stats.nodes_screened), (1, 0));
    assert_eq!(p.states, q.states);
}

/// The screens (the inequality goal needs a convex backend for the full nodes).
#[cfg(feature = "clarabel")]
mod screens {
    use super::*;
    use modeplan::plan::{SearchOrder, Transitions};

    /// Features p, v and the constant `one`: mode 0 "stay" (`p' = p`, `v' =
    /// 0`), mode 1 "move" (`p' = p + v`, `v' = v`), mode 2 "kick" (`v = 1`); each keeps
    /// `one' = one`.
    fn kick_model() -> ModeModel {
        let one = vec![0.0, 0.0, 1.0, 0.0, 0.0, -1.0];
        ModeModel::from_rows(
            vec!["p".into(), "v".into(), "one".into()],
            vec![
                (
                    "stay".into(),
                    vec![
                        vec![1.0, 0.0, 0.0, -1.0, 0.0, 0.0],
                        vec![0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
                        one.clone(),
                    ],
                ),
                (
                    "move".into(),
                    vec![
                        vec![1.0, 1.0, 0.0, -1.0, 0.0, 0.0],
                        vec![0.0, 1.0, 0.0, 0.0, -1.0, 0.0],
                        one.clone(),
                    ],
                ),
                ("kick".into(), vec![vec![0.0, 1.0, -1.0, 0.0, 0.0, 0.0], one]),
            ],
            Some(CostSpec {
                squared: vec![1],
                differences: vec![],
            }),
        )
    }

    #[test]
    fn the_screens_skip_only_nodes_that_fail() {
        // Any transition, breadth-first, depth 3; the plan chooses the initial
        // velocity; goals p = 5 at the end and v = 1 at step 10, p <= 5 there (an
        // inequality goal, so the relaxation screen applies too). "stay" alone
        // cannot move p (goal relevance), "move" alone must keep v = 1 and
        // overshoots (its relaxation fails), and "kick" alone (p free) is the plan.
        // "stay" then "kick" cannot switch (stay leaves v = 0, kick needs v = 1
        // at its first step).
        let m = [kick_model()];
        let mut pr = problem(5.0, Search::Bfs { max_depth: 3 });
        pr.initial = vec![0.0, 0.0, 1.0];
        pr.free_initial = vec![1];
        pr.goals.push(Goal::Point {
            t: 10,
            features: vec![1],
            value: vec![1.0],
        });
        pr.goals.push(Goal::Linear {
            t: 10,
            terms: vec![(0, 1.0)],
            equals: None,
            lower: None,
            upper: Some(5.0),
        });
        let base = PlanSettings {
            order: SearchOrder::BreadthFirst,
            ..PlanSettings::paper()
        };
        let unscreened = plan(&m, &pr, &base).unwrap();
        let screened = plan(
            &m,
            &pr,
            &PlanSettings {
                screen: true,
                ..base.clone()
            },
        )
        .unwrap();
        // The same plan, and every node either solved or screened.
        assert_eq!(screened.mode_sequence, unscreened.mode_sequence);
        assert_eq!(screened.states, unscreened.states);
        assert_eq!(
            screened.stats.nodes_expanded + screened.stats.nodes_screened,
            unscreened.stats.nodes_expanded
        );
        assert_eq!(screened.mode_sequence, vec![2], "{:?}", screened.states);
        assert_eq!(
            (screened.stats.nodes_expanded, screened.stats.nodes_screened),
            (1, 2)
        );
        assert_eq!(unscreened.stats.nodes_screened, 0);
        // A search with nothing but blocked and goal-less sequences says why.
        let mut stuck = pr.clone();
        stuck.search = Search::Bfs { max_depth: 2 };
        let only_stay_kick = [ModeModel {
            mode_sequence: vec![0, 2],
            ..kick_model()
        }];
        let e = plan(
            &only_stay_kick,
            &stuck,
            &PlanSettings {
                transitions: Transitions::Demonstrated,
                screen: true,
                ..base
            },
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("[0, 2]: screened out (a transition no window can take"),
            "{e}"
        );
    }
}

#[test]
fn fixed_sequence_agrees_with_bfs() {
    let m = [model()];
    let bfs = plan(&m, &problem(1.0, Search::Bfs { max_depth: 2 }), &papers()).unwrap();
    let fixed = plan(
        &m,
        &problem(1.0, Search::Sequence { sequence: vec![1] }),
        &papers(),
    )
    .unwrap();
    assert_eq!(bfs.mode_sequence, fixed.mode_sequence);
    for (a, b) in bfs.states.iter().zip(&fixed.states) {
        assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9);
    }
    // Parallel and sequential evaluation give the same plan.
    let seq = plan(
        &m,
        &problem(1.0, Search::Bfs { max_depth: 2 }),
        &PlanSettings {
            parallel: false,
            ..papers()
        },
    )
    .unwrap();
    assert_eq!(seq.states, bfs.states);
    assert_eq!(seq.stats.nodes_expanded, bfs.stats.nodes_expanded);
}

#[test]
fn infeasible_problem_says_so() {
    // With only the stay mode, p = 1 cannot be reached.
    let mut m = model();
    m.modes.truncate(1);
    m.mode_sequence = vec![0];
    let e = plan(
        &[m],
        &problem(1.0, Search::Bfs { max_depth: 3 }),
        &PlanSettings::default(),
    )
    .unwrap_err();
    assert!(matches!(e, PlanError::NoFeasiblePlan { depth: 3, .. }), "{e}");
    assert!(e.to_string().starts_with("no feasible plan up to depth 3"), "{e}");
}

#[test]
fn bad_inputs_are_errors() {
    let m = [model()];
    let mut p = problem(1.0, Search::Bfs { max_depth: 2 });
    p.initial = vec![0.0];
    assert!(matches!(
        plan(&m, &p, &PlanSettings::default()),
        Err(PlanError::Invalid(_))
    ));
    let p = problem(1.0, Search::Sequence { sequence: vec![5] });
    let e = plan(&m, &p, &PlanSettings::default()).unwrap_err();
    assert!(e.to_string().contains("mode 5"), "{e}");
    assert!(matches!(
        plan(
            &[],
            &problem(1.0, Search::Bfs { max_depth: 1 }),
            &PlanSettings::default()
        ),
        Err(PlanError::Invalid(_))
    ));
}

#[test]
fn demonstrated_segment_lengths_follow_the_modes_durations() {
    let seq = Search::Sequence { sequence: vec![0, 1] };
    let demonstrated = PlanSettings {
        segment_lengths: SegmentLengths::Demonstrated,
        ..PlanSettings::default()
    };
    // Without durations the request is refused, naming the mode.
    match plan(&[model()], &problem(1.0, seq.clone()), &demonstrated) {
        Err(PlanError::Invalid(m)) => assert!(m.contains("mode 0 has none"), "{m}"),
        other => panic!("expected Invalid, got {other:?}"),
    }
    // Stay for a quarter of the demonstrations, move for three quarters:
    // 20 step pairs split 5 / 15, and the moving starts at step 5.
    let mut m = model();
    m.modes[0].duration = Some(0.25);
    m.modes[1].duration = Some(0.75);
    let p = plan(
        std::slice::from_ref(&m),
        &problem(1.0, seq.clone()),
        &demonstrated,
    )
    .unwrap();
    assert_eq!(p.switch_times, vec![5]);
    assert!(p.states[..=5].iter().all(|s| s[0].abs() < 1e-6), "{:?}", p.states);
    assert!((p.states[20][0] - 1.0).abs() < 1e-6);
    // Equal segments (the default) ignore the durations.
    let p = plan(&[m], &problem(1.0, seq), &PlanSettings::default()).unwrap();
    assert_eq!(p.switch_times, vec![10]);
}

/// Obstacles make the node non-convex: SQP, which needs a convex backend.
#[cfg(feature = "clarabel")]
#[test]
fn moves_between_steps_do_not_cut_through_obstacles() {
    use modeplan::task::Obstacle;
    let m = free_point();
    // From (0, 0) to (2, 0) in 4 steps past a thin wall at x = 1: the
    // straight line puts no step inside the wall (x = 2/3, 4/3), but the
    // move between them crosses it, right through the wall's centre (where
    // the obstacle constraint has no gradient).
    let wall = Obstacle::cuboid(vec![0, 1], vec![1.0, 0.0], vec![0.05, 0.5]);
    let problem = PlanningProblem {
        free_initial: Vec::new(),
        format: PROBLEM_FORMAT.into(),
        horizon: 4,
        initial: vec![0.0; 4],
        goals: vec![Goal::Point {
            t: -1,
            features: vec![0, 1],
            value: vec![2.0, 0.0],
        }],
        obstacles: vec![wall],
        search: Search::Sequence { sequence: vec![0] },
        cost: None,
        warm_start: None,
        features: None,
        lift: None,
    };
    let p = plan(&[m], &problem, &PlanSettings::default()).unwrap();
    let outside = |x: f64, y: f64| (x - 1.0).abs() >= 0.05 - 1e-6 || y.abs() >= 0.5 - 1e-6;
    for w in p.states.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        assert!(outside(b[0], b[1]), "a step inside the wall: {:?}", p.states);
        let (mx, my) = (0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]));
        assert!(outside(mx, my), "a move through the wall: {:?}", p.states);
    }
    // That is all the planner promises: a move longer than the obstacle is
    // thick can still pass it with both its ends and its midpoint outside
    // (see the README).
}

#[test]
fn a_node_whose_modes_fail_without_obstacles_says_so() {
    use modeplan::task::Obstacle;
    // The mode keeps the point still; the goal asks it to move, through a box.
    let mut stay = vec![0.0; 4];
    stay[0] = 1.0;
    stay[2] = -1.0;
    let mut stay_y = vec![0.0; 4];
    stay_y[1] = 1.0;
    stay_y[3] = -1.0;
    let m = ModeModel::from_rows(
        vec!["x".into(), "y".into()],
        vec![("stay".into(), vec![stay, stay_y])],
        Some(CostSpec {
            squared: vec![],
            differences: vec![0, 1],
        }),
    );
    let problem = PlanningProblem::new(
        5,
        vec![0.0, 0.0],
        vec![Goal::Point {
            t: -1,
            features: vec![0, 1],
            value: vec![2.0, 0.0],
        }],
        vec![Obstacle::cuboid(vec![0, 1], vec![1.0, 0.2], vec![0.5, 0.5])],
        Search::Sequence { sequence: vec![0] },
    );
    match plan(&[m], &problem, &PlanSettings::default()) {
        Err(PlanError::NoFeasiblePlan { last, .. }) => {
            assert!(
                last.contains("mode residual") && last.contains("already without obstacles"),
                "{last}"
            )
        }
        other => panic!("expected no feasible plan, got {other:?}"),
    }
}

/// The face form keeps whole moves out of a box, also a box given relative
/// to another object's position, and also when the obstacle-free path goes
/// straight through the middle of the box.
#[cfg(feature = "clarabel")]
#[test]
fn face_form_keeps_whole_moves_out_of_boxes_also_relative_ones() {
    use modeplan::plan::ObstacleForm;
    use modeplan::task::Obstacle;
    // A free point (x, y, vx, vy) and a block at rest (bx, by).
    let k = 6;
    let row = |terms: &[(usize, f64)]| {
        let mut r = vec![0.0; 2 * k];
        terms.iter().for_each(|&(i, c)| r[i] = c);
        r
    };
    let rows = vec![
        row(&[(0, 1.0), (2, 1.0), (k, -1.0)]),
        row(&[(1, 1.0), (3, 1.0), (k + 1, -1.0)]),
        row(&[(4, 1.0), (k + 4, -1.0)]),
        row(&[(5, 1.0), (k + 5, -1.0)]),
    ];
    let names = ["x", "y", "vx", "vy", "bx", "by"].map(String::from).to_vec();
    let m = ModeModel::from_rows(
        names,
        vec![("free".into(), rows)],
        Some(CostSpec {
            squared: vec![2, 3],
            differences: vec![],
        }),
    );
    m.validate().unwrap();
    let settings = PlanSettings {
        obstacle_form: ObstacleForm::Faces,
        checks_per_move: 3,
        ..PlanSettings::default()
    };
    // A wall 0.4 thick at x = 1 crossed in 4 moves of about 0.5 (a move
    // shorter than 4 times the wall's thickness has a quarter point inside
    // when it crosses): once fixed, once around the block at (1, 0).
    for relative in [false, true] {
        let wall = if relative {
            Obstacle::cuboid(vec![0, 1], vec![0.0, 0.0], vec![0.2, 0.5]).relative(vec![4, 5])
        } else {
            Obstacle::cuboid(vec![0, 1], vec![1.0, 0.0], vec![0.2, 0.5])
        };
        let problem = PlanningProblem {
            // The first move is the plan's too.
            free_initial: vec![2, 3],
            format: PROBLEM_FORMAT.into(),
            horizon: 5,
            initial: vec![0.0, 0.0, 0.0, 0.0, 1.0, 0.0],
            goals: vec![Goal::Point {
                t: -1,
                features: vec![0, 1],
                value: vec![2.0, 0.0],
            }],
            obstacles: vec![wall.clone()],
            search: Search::Sequence { sequence: vec![0] },
            cost: None,
            warm_start: None,
            features: None,
            lift: None,
        };
        let p = plan(std::slice::from_ref(&m), &problem, &settings)
            .unwrap_or_else(|e| panic!("relative {relative}: {e}"));
        assert!(
            !["sqp", "bnb"].contains(&p.stats.backend.name()),
            "one convex QP per round"
        );
        for w in p.states.windows(2) {
            // (Mode rows are stiff penalties: met to about 1e-6.)
            assert!(
                (w[1][4] - 1.0).abs() < 1e-5 && w[1][5].abs() < 1e-5,
                "the block stays: {:?}",
                w[1]
            );
            // Dense samples of every straight move.
            for i in 0..=20 {
                let f = i as f64 / 20.0;
                let (x, y) = (
                    w[0][0] + f * (w[1][0] - w[0][0]),
                    w[0][1] + f * (w[1][1] - w[0][1]),
                );
                let outside = (x - 1.0).abs() >= 0.2 - 1e-5 || y.abs() >= 0.5 - 1e-5;
                assert!(
                    outside,
                    "relative {relative}: a move through the wall: {:?}",
                    p.states
                );
            }
        }
    }
}

/// Features named in `free_initial` are not held at their `initial`
/// numbers: the first velocity is the plan's to choose.
#[test]
fn free_initial_features_are_chosen_by_the_plan() {
    let m = free_point();
    let mut problem = PlanningProblem {
        free_initial: Vec::new(),
        format: PROBLEM_FORMAT.into(),
        horizon: 5,
        initial: vec![0.0, 0.0, 3.0, 0.0],
        goals: vec![Goal::Point {
            t: -1,
            features: vec![0, 1],
            value: vec![1.0, 0.0],
        }],
        obstacles: vec![],
        search: Search::Sequence { sequence: vec![0] },
        cost: None,
        warm_start: None,
        features: None,
        lift: None,
    };
    let fixed = plan(std::slice::from_ref(&m), &problem, &PlanSettings::default()).unwrap();
    assert!((fixed.states[0][2] - 3.0).abs() < 1e-6);
    problem.free_initial = vec![2, 3];
    let free = plan(std::slice::from_ref(&m), &problem, &PlanSettings::default()).unwrap();
    // The cheapest plan moves at 0.25 per step from the start.
    assert!((free.states[0][2] - 0.25).abs() < 1e-4, "{:?}", free.states[0]);
    assert!(free.objective < fixed.objective);
    problem.free_initial = vec![4];
    let e = plan(&[m], &problem, &PlanSettings::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("free_initial"), "{e}");
}

#[test]
fn sequences_that_differ_only_by_the_same_mode_are_solved_once() {
    // Two copies of the stay-move model: modes 2 and 3 have the relations
    // of 0 and 1 (rows scaled differently), so [2] is [0], [0, 3] is
    // [0, 1], and so on.
    let a = model();
    let mut b = model();
    for m in &mut b.modes {
        for r in &mut m.w {
            r.iter_mut().for_each(|v| *v *= -3.0);
        }
    }
    let m = [a, b];
    let merged = PlanSettings {
        merge_same_modes: true,
        ..papers()
    };
    assert!(!papers().merge_same_modes && PlanSettings::default().merge_same_modes);
    // The same plan either way.
    let pr = problem(1.0, Search::Bfs { max_depth: 3 });
    let p = plan(&m, &pr, &merged).unwrap();
    let q = plan(&m, &pr, &papers()).unwrap();
    assert_eq!(
        (p.mode_sequence.clone(), p.states.clone()),
        (q.mode_sequence, q.states)
    );
    assert_eq!(p.mode_sequence, vec![1]);
    // Goals that no node meets (p = 1 and p = 2 at the end): every
    // sequence up to depth 2 is tried. The paper's search solves all 4 + 12;
    // merged, [0] [1], then [0, 1] [0, 0] [1, 0] [1, 1] (as [0, 2], ...).
    let mut pr = problem(1.0, Search::Bfs { max_depth: 2 });
    pr.goals.push(Goal::Point {
        t: -1,
        features: vec![0],
        value: vec![2.0],
    });
    let tried = |s: &PlanSettings| match plan(&m, &pr, s).unwrap_err() {
        PlanError::NoFeasiblePlan { nodes, .. } => nodes,
        e => panic!("{e}"),
    };
    assert_eq!(tried(&papers()), 16);
    assert_eq!(tried(&merged), 6);
}
