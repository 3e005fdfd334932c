//! Planning with learned modes (paper section III): breadth-first search
//! over mode sequences; each node is a trajectory optimisation with the
//! initial state, the goals, the node's modes on equal-length segments (or,
//! with [`SegmentLengths::Demonstrated`], segments as long as the modes
//! lasted in the demonstrations), the
//! models' fixed constraints and the obstacles; the first feasible node in
//! breadth-first order wins.
use std::time::{Duration, Instant};

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::backends::{self, BackendId};
use crate::io::demos::CostSpec;
use crate::io::problem::{Obstacle, PlanningProblem, Search};
use crate::learn::qp::{Segment, TrajectoryQp};
use crate::learn::ModeModel;
use crate::solver::{Settings, SolveError, Status, WarmStart};
pub use crate::traj::SegmentLengths;
use crate::traj::{self, Layout};

mod lift;
pub use lift::lift;

/// Largest constraint violation of a feasible node's trajectory (in the
/// features' own units).
pub const FEASIBILITY_TOL: f64 = 1e-5;

/// Rounds of lazy obstacle constraints per node.
pub const MAX_OBSTACLE_ROUNDS: usize = 8;

/// Largest number of mode sequences the breadth-first search builds for
/// one depth (`m (m - 1)^(d - 1)` for `m` modes at depth `d`); a deeper or
/// wider search is refused with [`PlanError::SearchTooLarge`].
pub const MAX_SEQUENCES_PER_DEPTH: usize = 100_000;

/// Format tag of a plan file.
pub const PLAN_FORMAT: &str = "modeplan.plan/1";

/// Why planning failed.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum PlanError {
    /// Bad models, problem or settings.
    #[error("{0}")]
    Invalid(String),
    /// A model could not be lifted.
    #[error("lifting: {0}")]
    Lift(String),
    /// Every node up to the depth limit is infeasible.
    #[error("no feasible plan up to depth {depth} ({nodes} nodes tried; the last: {last})")]
    NoFeasiblePlan {
        /// The depth limit.
        depth: usize,
        /// Nodes tried.
        nodes: usize,
        /// Why the last node tried was infeasible.
        last: String,
    },
    /// The node budget ran out before a feasible node was found.
    #[error("node budget of {budget} nodes exhausted (depth {depth} reached)")]
    NodeBudget {
        /// The budget.
        budget: usize,
        /// Deepest depth searched.
        depth: usize,
    },
    /// The time budget ran out before a feasible node was found.
    #[error("time budget of {budget_ms} ms exhausted after {nodes} nodes (depth {depth} reached)")]
    TimeBudget {
        /// The budget.
        budget_ms: u128,
        /// Nodes tried.
        nodes: usize,
        /// Deepest depth searched.
        depth: usize,
    },
    /// The breadth-first search would build more than
    /// [`MAX_SEQUENCES_PER_DEPTH`] mode sequences at one depth.
    #[error("search too large: {sequences} mode sequences at depth {depth} (limit {limit})")]
    SearchTooLarge {
        /// The depth.
        depth: usize,
        /// Sequences at that depth (saturated at `usize::MAX`).
        sequences: usize,
        /// The limit.
        limit: usize,
    },
    /// A node's problem could not be set up.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// A term could not be built.
    #[error(transparent)]
    Traj(#[from] crate::traj::TrajError),
    /// An obstacle could not be built.
    #[error(transparent)]
    Obstacle(#[from] crate::traj::ObstacleError),
}

impl From<crate::learn::LearnError> for PlanError {
    fn from(e: crate::learn::LearnError) -> Self {
        PlanError::Invalid(e.to_string())
    }
}

/// How obstacles enter a node's problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ObstacleForm {
    /// Non-convex quadratic constraints (solved by SQP, warm-started from the obstacle-free solution).
    Nonconvex,
    /// Big-M disjunctions with binaries (solved by branch and bound).
    Disjunctive,
    /// One linear half-space per point inside an obstacle: the face of a
    /// box (the tangent plane of a sphere) the point is nearest to leaving
    /// through (see [`traj::separating_halfspace`]); for a point between
    /// two steps it holds at both steps, so the whole straight move stays
    /// outside. Faces are chosen when a point first lands inside and kept;
    /// when that makes a round infeasible, all are chosen again, one per
    /// pass through the obstacle. Every node stays a convex QP, so it is
    /// fast, and exact on the chosen face (objects can touch a face, as a
    /// pushing gripper touches a block); it is a local choice, so a point
    /// that should pass on the far side of an obstacle is not found.
    Faces,
}

/// Planner settings.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanSettings {
    /// Overrides the problem's `max_depth` when set.
    pub max_depth: Option<usize>,
    /// Total time budget for the search: no node starts once it is spent
    /// (the search then fails with [`PlanError::TimeBudget`]), and no single
    /// solve gets a longer time limit, so only the nodes already started
    /// can overrun it.
    pub time_budget: Option<Duration>,
    /// Largest number of nodes the search solves, in breadth-first order
    /// (unlike the time budget, the same on every machine; the search then
    /// fails with [`PlanError::NodeBudget`]).
    pub node_budget: Option<usize>,
    /// Backend for every node; `None`: chosen from each node's attributes.
    pub backend: Option<BackendId>,
    /// Obstacle formulation.
    pub obstacle_form: ObstacleForm,
    /// Points checked against the obstacles on every move between two
    /// steps, evenly spaced (1: the midpoint; 3: the quarter points). A
    /// move more than `checks_per_move + 1` times longer than an obstacle
    /// is thick can still pass it with every checked point outside.
    pub checks_per_move: usize,
    /// Smoothness regulariser weight (as in training).
    pub regularization: f64,
    /// Solver settings for each node.
    pub solver: Settings,
    /// Evaluate the nodes of one depth in parallel (same result as sequential).
    pub parallel: bool,
    /// How mode rows enter a node's problem: `Some(weight)` as a stiff
    /// penalty (default, as in training), `None` as hard equalities; a node
    /// is feasible only if every mode row is met to
    /// [`crate::learn::qp::MODE_TOL`] either way.
    pub constraint_weight: Option<f64>,
    /// How long each mode's segment is (default: equal, as FORMATS.md says).
    pub segment_lengths: SegmentLengths,
}

impl Default for PlanSettings {
    fn default() -> Self {
        PlanSettings {
            max_depth: None,
            time_budget: None,
            node_budget: None,
            backend: None,
            obstacle_form: ObstacleForm::Nonconvex,
            checks_per_move: 1,
            regularization: 1e-4,
            solver: Settings {
                eps_abs: 1e-6,
                eps_rel: 1e-6,
                ..Settings::default()
            },
            parallel: true,
            constraint_weight: Some(crate::learn::qp::CONSTRAINT_WEIGHT),
            segment_lengths: SegmentLengths::Equal,
        }
    }
}

/// Search statistics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanStats {
    /// Nodes expanded in breadth-first order up to and including the winner.
    pub nodes_expanded: usize,
    /// Total solve time of those nodes, in milliseconds.
    pub solve_ms: f64,
    /// Backend of the winning node.
    pub backend: String,
    /// Solve time of each expanded node, in milliseconds.
    #[serde(default)]
    pub node_ms: Vec<f64>,
}

/// A plan, as written to `modeplan.plan/1`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    /// Always [`PLAN_FORMAT`].
    pub format: String,
    /// Status of the winning node's solve.
    pub status: String,
    /// Mode indices (into the union of the models' modes).
    pub mode_sequence: Vec<usize>,
    /// First step of each mode after the first.
    pub switch_times: Vec<usize>,
    /// `horizon` rows of `k` numbers.
    pub states: Vec<Vec<f64>>,
    /// Objective value.
    pub objective: f64,
    /// Statistics.
    pub stats: PlanStats,
}

struct Context<'a> {
    problem: &'a PlanningProblem,
    modes: Vec<Vec<Vec<f64>>>,
    boundary: Vec<Option<Vec<Vec<f64>>>>,
    /// Each mode's demonstrated share (for [`SegmentLengths::Demonstrated`]).
    durations: Vec<Option<f64>>,
    fixed: Vec<Vec<Vec<f64>>>,
    cost: CostSpec,
    scales: Vec<f64>,
    settings: &'a PlanSettings,
    layout: Layout,
    /// End of the time budget.
    deadline: Option<Instant>,
}

struct NodeResult {
    feasible: bool,
    /// Why the node is infeasible (empty when feasible).
    reason: String,
    ms: f64,
    states: Vec<f64>,
    objective: f64,
    status: Status,
    backend: &'static str,
}

fn check_inputs(models: &[ModeModel], problem: &PlanningProblem) -> Result<usize, PlanError> {
    if models.is_empty() {
        return Err(PlanError::Invalid("at least one model is needed".into()));
    }
    for (i, m) in models.iter().enumerate() {
        m.validate()
            .map_err(|e| PlanError::Invalid(format!("model {i}: {e}")))?;
    }
    let k = models[0].k();
    if let Some((i, m)) = models.iter().enumerate().find(|(_, m)| m.k() != k) {
        return Err(PlanError::Invalid(format!(
            "model {i} has {} features, model 0 has {k}",
            m.k()
        )));
    }
    if problem.initial.len() != k {
        return Err(PlanError::Invalid(format!(
            "problem initial state has {} numbers, the model has {k} features",
            problem.initial.len()
        )));
    }
    if problem.horizon < 2 {
        return Err(PlanError::Invalid(format!(
            "horizon must be at least 2 steps, got {}",
            problem.horizon
        )));
    }
    if problem.initial.iter().any(|v| !v.is_finite()) {
        return Err(PlanError::Invalid(
            "problem initial state has a non-finite number".into(),
        ));
    }
    problem
        .validate()
        .map_err(|e| PlanError::Invalid(format!("problem: {e}")))?;
    for (i, o) in problem.obstacles.iter().enumerate() {
        if inside(o, &problem.initial) {
            return Err(PlanError::Invalid(format!(
                "obstacles[{i}] contains the initial state"
            )));
        }
    }
    Ok(k)
}

/// Which obstacle points are imposed: per obstacle, the steps and the
/// points between steps.
type Active<'a> = (&'a [Vec<bool>], &'a [Vec<bool>], usize);

/// Faces of the face form already chosen, per obstacle and point.
type Faces = std::collections::HashMap<(usize, traj::Along), (Vec<f64>, f64)>;

/// `base` with the obstacles imposed at the active points. The face form
/// uses the faces already chosen and chooses the missing ones from the
/// trajectory `x`: per move, or per pass through the obstacle when `runs`.
fn with_obstacles(
    base: &crate::ir::Problem,
    l: &traj::Layout,
    obstacles: &[Obstacle],
    form: ObstacleForm,
    (active, active_mid, per_move): Active<'_>,
    faces: &mut Faces,
    (x, runs): (&[f64], bool),
) -> Result<crate::ir::Problem, PlanError> {
    let mut p = base.clone();
    for (o, obs) in obstacles.iter().enumerate() {
        for at in active_points(&active[o], &active_mid[o], per_move) {
            match form {
                ObstacleForm::Nonconvex => {
                    traj::add_obstacle_nonconvex_at(&mut p, l, obs, at)?;
                }
                ObstacleForm::Disjunctive => {
                    traj::add_obstacle_bigm_at(&mut p, l, obs, at)?;
                }
                ObstacleForm::Faces => {
                    // A point between two steps puts the whole move on the
                    // free side: the face is imposed at both of its ends (the
                    // initial state only when it is already there).
                    let ends = match at {
                        traj::Along::Between(0, ..) => vec![at, traj::Along::Step(1)],
                        traj::Along::Between(t, ..) => vec![traj::Along::Step(t), traj::Along::Step(t + 1)],
                        traj::Along::Step(_) => vec![at],
                    };
                    let h = faces.entry((o, at)).or_insert_with(|| {
                        let span = if runs {
                            run(obs, x, l.features, l.steps, per_move, at)
                        } else {
                            ends.clone()
                        };
                        face_of(obs, x, l.features, &span)
                    });
                    for end in ends {
                        traj::add_obstacle_halfspace_at(&mut p, l, obs, end, h)?;
                    }
                }
            }
        }
    }
    Ok(p)
}

/// The face [`traj::separating_halfspace_of`] picks for the points `at` of
/// the trajectory `x`.
fn face_of(obs: &Obstacle, x: &[f64], k: usize, at: &[traj::Along]) -> (Vec<f64>, f64) {
    let points: Vec<Vec<f64>> = at
        .iter()
        .map(|e| obs.point(|f| e.value(x, k, f)).unwrap_or_default())
        .collect();
    let refs: Vec<&[f64]> = points.iter().map(|q| q.as_slice()).collect();
    traj::separating_halfspace_of(obs, &refs)
}

/// The steps of the pass through `obs` that the point `at` of `x` is part
/// of: the run of consecutive steps and moves (checked at `per_move`
/// points) around it inside `obs`.
fn run(
    obs: &Obstacle,
    x: &[f64],
    k: usize,
    steps: usize,
    per_move: usize,
    at: traj::Along,
) -> Vec<traj::Along> {
    let step_inside = |t: usize| inside_at(obs, x, k, traj::Along::Step(t));
    let move_inside =
        |t: usize| (0..per_move).any(|q| inside_at(obs, x, k, between(t * per_move + q, per_move)));
    let (mut a, mut b) = match at {
        traj::Along::Step(t) => (t, t),
        traj::Along::Between(t, ..) => (t, t + 1),
    };
    while a > 0 && (step_inside(a - 1) || move_inside(a - 1)) {
        a -= 1;
    }
    while b + 1 < steps && (step_inside(b + 1) || move_inside(b)) {
        b += 1;
    }
    (a..=b).map(traj::Along::Step).collect()
}

/// The `i`-th point between steps, `per_move` of them evenly spaced on
/// every move (`per_move >= 1`).
fn between(i: usize, per_move: usize) -> traj::Along {
    traj::Along::Between(i / per_move, i % per_move + 1, per_move + 1)
}

/// Every point checked against obstacles: the steps after the fixed
/// initial one, then the points between steps.
fn checked_points(steps: usize, per_move: usize) -> impl Iterator<Item = traj::Along> {
    (1..steps)
        .map(traj::Along::Step)
        .chain((0..steps.saturating_sub(1) * per_move).map(move |i| between(i, per_move)))
}

/// The points an obstacle is imposed at: the active steps (never step 0,
/// the fixed initial state), then the active points between steps.
fn active_points(steps: &[bool], midpoints: &[bool], per_move: usize) -> Vec<traj::Along> {
    let n = steps.len();
    (1..n)
        .filter(|&t| steps[t])
        .map(traj::Along::Step)
        .chain(
            (0..midpoints.len())
                .filter(|&i| midpoints[i])
                .map(|i| between(i, per_move)),
        )
        .collect()
}

/// At an obstacle's centre its non-convex constraint has no gradient, and
/// SQP cannot tell which way out (a straight move through the middle of a
/// symmetric scene stops there as locally infeasible). A warm-start point
/// within a thousandth of the extents of the centre is moved a tenth of the
/// way out along the obstacle's shortest axis (on the side it already
/// leans to).
fn nudge_off_centre(x: &mut [f64], k: usize, o: &Obstacle, at: traj::Along) {
    let (features, center, half) = o.axes();
    let Some(p) = o.point(|f| at.value(x, k, f)) else {
        return;
    };
    let at_centre = p
        .iter()
        .zip(center.iter().zip(&half))
        .all(|(v, (c, h))| (v - c).abs() <= 1e-3 * h);
    let axis = (0..half.len()).min_by(|&a, &b| half[a].total_cmp(&half[b]));
    if let (true, Some(j)) = (at_centre, axis) {
        let side = if p[j] < center[j] { -1.0 } else { 1.0 };
        let steps = match at {
            traj::Along::Step(t) => t..t + 1,
            traj::Along::Between(t, ..) => t..t + 2,
        };
        for t in steps {
            if let Some(v) = x.get_mut(t * k + features[j]) {
                *v += side * 0.1 * half[j];
            }
        }
    }
}

/// Whether the state `x` (one row of `k` features) lies inside `o`.
fn inside(o: &Obstacle, x: &[f64]) -> bool {
    inside_by(o, |f| x.get(f).copied(), 0.0)
}

/// Whether a point of the row-major trajectory `x` lies inside `o`.
fn inside_at(o: &Obstacle, x: &[f64], k: usize, at: traj::Along) -> bool {
    inside_by(o, |f| at.value(x, k, f), 0.0)
}

/// Whether a point of `x` lies deeper inside `o` than the constraints'
/// tolerance ([`FEASIBILITY_TOL`]): a point on a face (a gripper touching
/// the block it pushes) is met to the solver's tolerance, not exactly.
fn inside_beyond_tolerance(o: &Obstacle, x: &[f64], k: usize, at: traj::Along) -> bool {
    inside_by(o, |f| at.value(x, k, f), FEASIBILITY_TOL)
}

/// Whether the point whose feature `f` is `value(f)` lies more than `tol`
/// inside `o` (a missing feature: outside).
fn inside_by(o: &Obstacle, value: impl Fn(usize) -> Option<f64>, tol: f64) -> bool {
    let (features, center, half) = o.axes();
    let d = (0..features.len()).map(|j| o.coordinate(j, &value).map(|v| v - center[j]));
    match o {
        Obstacle::Box { .. } => d.zip(&half).all(|(v, h)| v.is_some_and(|v| v.abs() < *h - tol)),
        Obstacle::Sphere { radius, .. } => {
            let r = (radius - tol).max(0.0);
            d.map(|v| v.map_or(f64::INFINITY, |v| v * v)).sum::<f64>() < r * r
        }
    }
}

impl Context<'_> {
    /// The pair ranges of a sequence's segments.
    fn ranges(&self, seq: &[usize]) -> Vec<std::ops::Range<usize>> {
        let d: Vec<Option<f64>> = seq
            .iter()
            .map(|&m| self.durations.get(m).copied().flatten())
            .collect();
        // Every mode's duration was checked when the search started.
        self.settings
            .segment_lengths
            .ranges(self.layout.steps, &d)
            .unwrap_or_else(|_| traj::equal_segments(self.layout.steps, seq.len()))
    }

    fn eval(&self, seq: &[usize]) -> Result<NodeResult, PlanError> {
        let start = Instant::now();
        // Past the budget a node is not solved; within it, its solves get
        // at most the time left.
        let mut solver = self.settings.solver.clone();
        if let Some(d) = self.deadline {
            let left = d.saturating_duration_since(start);
            if left.is_zero() {
                return Ok(NodeResult {
                    feasible: false,
                    reason: "not solved: time budget exhausted".into(),
                    ms: 0.0,
                    states: Vec::new(),
                    objective: f64::NAN,
                    status: Status::TimeLimit,
                    backend: "none",
                });
            }
            solver.time_limit = Some(solver.time_limit.map_or(left, |t| t.min(left)));
        }
        let l = self.layout;
        let segments: Vec<Segment> = self
            .ranges(seq)
            .into_iter()
            .zip(seq)
            .map(|(pairs, &mode)| Segment { mode, pairs })
            .collect();
        let qp = TrajectoryQp {
            free_initial: &self.problem.free_initial,
            layout: l,
            x0: &self.problem.initial,
            goals: &self.problem.goals,
            cost: &self.cost,
            reg: self.settings.regularization,
            scales: &self.scales,
            modes: &self.modes,
            fixed: &self.fixed,
            segments: &segments,
            weight: self.settings.constraint_weight,
            boundary: &self.boundary,
        };
        let (mut p, _) = qp.build()?;
        let solve = |p: &crate::ir::Problem,
                     warm: Option<&WarmStart>|
         -> Result<crate::solver::Solution, PlanError> {
            // The direct KKT solve is the fast path of equality-only nodes;
            // when its factorisation cannot settle a node (numerical error)
            // and no backend was named, the convex backend decides.
            Ok(backends::SolveRequest::new(p)
                .backend(self.settings.backend)
                .settings(&solver)
                .warm_start(warm)
                .fallback(backends::Fallback::ConvexAfterKkt)
                .solve()?)
        };
        // Obstacles are added lazily: solve without them, then impose each
        // obstacle at the steps (and their neighbours) whose point lies inside
        // it, and at the points between consecutive steps
        // (`checks_per_move` per move) that lie inside it (a straight move
        // between two clear steps can cut through an obstacle),
        // warm-starting from the last trajectory, until no point is inside
        // any obstacle (at most `MAX_OBSTACLE_ROUNDS` rounds).
        let base = p.clone();
        let mut sol = solve(&p, None)?;
        let n_obs = self.problem.obstacles.len();
        let per_move = self.settings.checks_per_move.max(1);
        let mut active: Vec<Vec<bool>> = vec![vec![false; l.steps]; n_obs];
        let mut active_mid: Vec<Vec<bool>> = vec![vec![false; l.steps.saturating_sub(1) * per_move]; n_obs];
        let mut faces = Faces::default();
        // Obstacles only add constraints: a node whose obstacle-free
        // solution already fails its modes (or has no usable point) is
        // not worth the non-convex rounds.
        let base_ok = sol.x.len() >= l.len()
            && (sol.is_solved() || matches!(sol.status, Status::IterationLimit | Status::TimeLimit))
            && qp.mode_residual(&sol.x) <= crate::learn::qp::MODE_TOL;
        for _round in 0..MAX_OBSTACLE_ROUNDS {
            if self.problem.obstacles.is_empty() || !base_ok || sol.x.len() < l.len() {
                break;
            }
            let mut added = false;
            for (o, obs) in self.problem.obstacles.iter().enumerate() {
                for t in 1..l.steps {
                    if inside_at(obs, &sol.x, l.features, traj::Along::Step(t)) {
                        let (lo, hi) = (t.saturating_sub(1).max(1), (t + 2).min(l.steps));
                        for a in &mut active[o][lo..hi] {
                            added |= !*a;
                            *a = true;
                        }
                    }
                }
                for (i, a) in active_mid[o].iter_mut().enumerate() {
                    if inside_at(obs, &sol.x, l.features, between(i, per_move)) {
                        added |= !*a;
                        *a = true;
                    }
                }
            }
            if !added {
                break;
            }
            let impose = |faces: &mut Faces, x: &[f64], runs: bool| {
                with_obstacles(
                    &base,
                    &l,
                    &self.problem.obstacles,
                    self.settings.obstacle_form,
                    (&active, &active_mid, per_move),
                    faces,
                    (x, runs),
                )
            };
            p = impose(&mut faces, &sol.x, false)?;
            let warm =
                (self.settings.obstacle_form == ObstacleForm::Nonconvex && !sol.x.is_empty()).then(|| {
                    let mut x = sol.x[..l.len()].to_vec();
                    for (o, obs) in self.problem.obstacles.iter().enumerate() {
                        for at in active_points(&active[o], &active_mid[o], per_move) {
                            nudge_off_centre(&mut x, l.features, obs, at);
                        }
                    }
                    WarmStart {
                        x,
                        duals: Default::default(),
                    }
                });
            let prev = std::mem::take(&mut sol.x);
            sol = solve(&p, warm.as_ref())?;
            // Faces chosen one move at a time can put the two moves next to a
            // step on opposite sides of an obstacle (a straight path through
            // its middle); then every face is chosen again, one per pass
            // through the obstacle, from the last trajectory.
            if self.settings.obstacle_form == ObstacleForm::Faces
                && sol.status == Status::PrimalInfeasible
                && prev.len() >= l.len()
            {
                faces.clear();
                p = impose(&mut faces, &prev, true)?;
                sol = solve(&p, None)?;
            }
        }
        let clear = sol.x.len() >= l.len()
            && self.problem.obstacles.iter().all(|obs| {
                checked_points(l.steps, per_move)
                    .all(|at| !inside_beyond_tolerance(obs, &sol.x, l.features, at))
            });
        // A node is feasible when the solver returns a point that meets every
        // constraint: an optimum, or the incumbent / last iterate of a solve
        // stopped by a limit (the plan's status then says which).
        let usable = sol.is_solved()
            || matches!(
                sol.status,
                Status::IterationLimit | Status::TimeLimit | Status::NodeLimit
            );
        let mode_residual = qp.mode_residual(&sol.x);
        let violation = p.max_violation(&sol.x);
        let modes_fail = mode_residual.is_nan() || mode_residual > crate::learn::qp::MODE_TOL;
        let reason = if !usable {
            format!("solver status {}", sol.status.as_str())
        } else if !base_ok && modes_fail {
            // The obstacle rounds were skipped: no obstacle can mend the modes.
            format!(
                "mode residual {mode_residual:.1e} above {:.0e} (already without obstacles)",
                crate::learn::qp::MODE_TOL
            )
        } else if !clear {
            "trajectory inside an obstacle".to_string()
        } else if violation.is_nan() || violation > FEASIBILITY_TOL {
            format!("constraint violation {violation:.1e}")
        } else if modes_fail {
            format!(
                "mode residual {mode_residual:.1e} above {:.0e}",
                crate::learn::qp::MODE_TOL
            )
        } else {
            String::new()
        };
        let feasible = reason.is_empty();
        let mut states = sol.x;
        states.truncate(l.len());
        Ok(NodeResult {
            feasible,
            reason,
            ms: start.elapsed().as_secs_f64() * 1e3,
            states,
            objective: sol.objective,
            status: sol.status,
            backend: sol.backend,
        })
    }
}

/// Whether the models can be planned with `lengths`: demonstrated segment
/// lengths need every mode's duration.
pub fn check_segment_lengths(models: &[ModeModel], lengths: SegmentLengths) -> Result<(), PlanError> {
    if lengths == SegmentLengths::Demonstrated {
        let modes = models.iter().flat_map(|m| m.modes.iter());
        if let Some((i, _)) = modes.enumerate().find(|(_, c)| c.duration.is_none()) {
            return Err(PlanError::Invalid(format!(
                "demonstrated segment lengths need every mode's duration; mode {i} has none \
                 (train the model again, or plan with equal segments)"
            )));
        }
    }
    Ok(())
}

/// Mode sequences of length `d` over `m` modes, no mode twice in a row, in lexicographic order.
pub fn sequences(m: usize, d: usize) -> Vec<Vec<usize>> {
    let mut out: Vec<Vec<usize>> = vec![Vec::new()];
    for _ in 0..d {
        let mut next = Vec::with_capacity(out.len() * m);
        for s in &out {
            for j in 0..m {
                if s.last() != Some(&j) {
                    let mut t = s.clone();
                    t.push(j);
                    next.push(t);
                }
            }
        }
        out = next;
    }
    out
}

/// Plans for `problem` with the union of the models' modes (mode `i` of
/// model 1 is mode `modes(model 0) + i`, and so on).
pub fn plan(
    models: &[ModeModel],
    problem: &PlanningProblem,
    settings: &PlanSettings,
) -> Result<Plan, PlanError> {
    let k = check_inputs(models, problem)?;
    settings.solver.validate()?;
    let scales = models
        .iter()
        .find_map(|m| m.scales.clone())
        .unwrap_or_else(|| vec![1.0; k]);
    let modes: Vec<Vec<Vec<f64>>> = models
        .iter()
        .flat_map(|m| {
            m.modes
                .iter()
                .map(|c| crate::learn::qp::unit_scaled_rows(&c.w, &scales))
        })
        .collect();
    let boundary: Vec<Option<Vec<Vec<f64>>>> = models
        .iter()
        .flat_map(|m| crate::learn::qp::unit_scaled_boundaries(&m.modes, &scales))
        .collect();
    let durations: Vec<Option<f64>> = models
        .iter()
        .flat_map(|m| m.modes.iter().map(|c| c.duration))
        .collect();
    check_segment_lengths(models, settings.segment_lengths)?;
    // Fixed rows, each once (lifted models repeat the gripper's rows for
    // every object; duplicated hard rows only make the KKT system singular).
    let mut fixed_rows: Vec<Vec<f64>> = Vec::new();
    for row in models
        .iter()
        .flat_map(|m| m.fixed.iter())
        .flat_map(|f| f.w.iter())
    {
        if !fixed_rows.contains(row) {
            fixed_rows.push(row.clone());
        }
    }
    let fixed: Vec<Vec<Vec<f64>>> = if fixed_rows.is_empty() {
        Vec::new()
    } else {
        vec![fixed_rows]
    };
    let cost = problem
        .cost
        .clone()
        .or_else(|| models[0].cost.clone())
        .ok_or_else(|| PlanError::Invalid("neither the problem nor the model gives a cost".into()))?;
    // No single solve may outlast the whole budget.
    let mut node_settings = settings.clone();
    if let Some(b) = settings.time_budget {
        node_settings.solver.time_limit = Some(settings.solver.time_limit.map_or(b, |t| t.min(b)));
    }
    let ctx = Context {
        problem,
        modes,
        boundary,
        durations,
        fixed,
        cost,
        scales,
        settings: &node_settings,
        layout: Layout::new(problem.horizon, k),
        deadline: settings.time_budget.map(|b| Instant::now() + b),
    };
    let start = Instant::now();
    let (depths, fixed_seq): (Vec<usize>, Option<Vec<usize>>) = match &problem.search {
        Search::Sequence { sequence } => {
            if sequence.is_empty() {
                return Err(PlanError::Invalid("search.sequence is empty".into()));
            }
            if let Some(&bad) = sequence.iter().find(|&&m| m >= ctx.modes.len()) {
                return Err(PlanError::Invalid(format!(
                    "search.sequence names mode {bad}, the models have {}",
                    ctx.modes.len()
                )));
            }
            if sequence.len() >= problem.horizon {
                return Err(PlanError::Invalid(format!(
                    "search.sequence has {} modes, a horizon of {} steps allows at most {}",
                    sequence.len(),
                    problem.horizon,
                    problem.horizon - 1
                )));
            }
            (vec![sequence.len()], Some(sequence.clone()))
        }
        Search::Bfs { max_depth } => {
            let d = settings.max_depth.unwrap_or(*max_depth);
            if d == 0 {
                return Err(PlanError::Invalid("max_depth must be at least 1".into()));
            }
            // A segment needs at least one step pair: deeper is never searched.
            let d = d.min(problem.horizon - 1);
            let (m, mut count) = (ctx.modes.len(), ctx.modes.len());
            for depth in 1..=d {
                if depth > 1 {
                    count = count.saturating_mul(m - 1);
                }
                if count > MAX_SEQUENCES_PER_DEPTH {
                    return Err(PlanError::SearchTooLarge {
                        depth,
                        sequences: count,
                        limit: MAX_SEQUENCES_PER_DEPTH,
                    });
                }
            }
            ((1..=d).collect(), None)
        }
    };
    let max_depth = *depths.last().unwrap_or(&1);
    let mut node_ms = Vec::new();
    let mut last = String::from("none (horizon too short)");
    for d in depths {
        if d + 1 > problem.horizon {
            break; // a segment needs at least one step pair
        }
        let mut seqs = match &fixed_seq {
            Some(s) => vec![s.clone()],
            None => sequences(ctx.modes.len(), d),
        };
        let capped = settings.node_budget.is_some_and(|b| {
            let left = b.saturating_sub(node_ms.len());
            let cut = seqs.len() > left;
            seqs.truncate(left);
            cut
        });
        // Nodes are not started once the budget is spent; only the nodes
        // before the first unstarted one count (breadth-first order).
        let over = || settings.time_budget.is_some_and(|b| start.elapsed() > b);
        let results: Vec<Result<NodeResult, PlanError>> = if settings.parallel {
            let all: Vec<Option<Result<NodeResult, PlanError>>> =
                seqs.par_iter().map(|s| (!over()).then(|| ctx.eval(s))).collect();
            all.into_iter().map_while(|r| r).collect()
        } else {
            let mut v = Vec::new();
            for s in &seqs {
                if over() {
                    break;
                }
                let r = ctx.eval(s);
                let stop = matches!(&r, Ok(n) if n.feasible);
                v.push(r);
                if stop {
                    break;
                }
            }
            v
        };
        for (s, r) in seqs.iter().zip(results) {
            let r = r?;
            node_ms.push(r.ms);
            last = format!("{s:?}: {}", r.reason);
            if r.feasible {
                let switch_times = ctx.ranges(s).iter().skip(1).map(|r| r.start).collect();
                return Ok(Plan {
                    format: PLAN_FORMAT.to_string(),
                    status: r.status.as_str().to_string(),
                    mode_sequence: s.clone(),
                    switch_times,
                    states: ctx.layout.to_rows(&r.states),
                    objective: r.objective,
                    stats: PlanStats {
                        nodes_expanded: node_ms.len(),
                        solve_ms: node_ms.iter().sum(),
                        backend: r.backend.to_string(),
                        node_ms,
                    },
                });
            }
        }
        if capped {
            return Err(PlanError::NodeBudget {
                budget: settings.node_budget.unwrap_or(0),
                depth: d,
            });
        }
        if let Some(b) = settings.time_budget {
            if over() {
                return Err(PlanError::TimeBudget {
                    budget_ms: b.as_millis(),
                    nodes: node_ms.len(),
                    depth: d,
                });
            }
        }
    }
    Err(PlanError::NoFeasiblePlan {
        depth: max_depth,
        nodes: node_ms.len(),
        last,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sequences_skip_repeats() {
        assert_eq!(sequences(2, 3), vec![vec![0, 1, 0], vec![1, 0, 1]]);
        assert_eq!(sequences(3, 2).len(), 6);
        assert_eq!(sequences(3, 1).len(), 3);
    }

    #[test]
    fn a_point_on_a_face_is_clear_within_the_tolerance() {
        let b = Obstacle::cuboid(vec![0, 1], vec![0.0, 0.0], vec![0.08, 0.1]);
        let s = Obstacle::sphere(vec![0, 1], vec![0.0, 0.0], 0.08);
        // A contact met to the solver's tolerance (2e-12 inside) ...
        let touching = [-0.08 + 2e-12, 0.0];
        for o in [&b, &s] {
            assert!(inside_by(o, |f| touching.get(f).copied(), 0.0));
            assert!(!inside_at(o, &[0.0, 0.0, -0.2, 0.0], 2, traj::Along::Step(1)));
            assert!(!inside_beyond_tolerance(o, &touching, 2, traj::Along::Step(0)));
            // ... but not a point 1e-4 inside.
            let deeper = [-0.08 + 1e-4, 0.0];
            assert!(inside_beyond_tolerance(o, &deeper, 2, traj::Along::Step(0)));
        }
    }
}
