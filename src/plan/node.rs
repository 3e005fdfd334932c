//! Node evaluation: one mode sequence's trajectory optimisation, its
//! obstacle rounds and its [`Verdict`].
use std::time::Instant;

use super::prepare::Prepared;
use super::{rounds, PlanError, PlanSettings, FEASIBILITY_TOL};
use crate::backends;
use crate::ir::Problem;
use crate::solver::{Solution, Status, WarmStart};
use crate::task::PlanningProblem;
use crate::traj::{self, Layout, Segment, TrajectoryQp};

/// What a node's solve says of its mode sequence.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Verdict {
    /// Every constraint, mode row and obstacle is met: the node is a plan.
    Feasible,
    /// The time budget was spent before the node was solved.
    OutOfTime,
    /// The solver returned no usable point (this status).
    SolverStatus(Status),
    /// The obstacle-free solution already breaks the modes by this residual
    /// (the obstacle rounds were skipped: obstacles only add constraints).
    ModesFailWithoutObstacles(f64),
    /// A checked point of the trajectory is inside an obstacle.
    InsideObstacle,
    /// The trajectory breaks a constraint by this much (above [`FEASIBILITY_TOL`]).
    ConstraintViolation(f64),
    /// The trajectory breaks a mode row by this residual (above [`traj::MODE_TOL`]).
    ModeResidual(f64),
}

impl Verdict {
    /// Whether the node is a plan.
    pub fn is_feasible(self) -> bool {
        self == Verdict::Feasible
    }
}

impl std::fmt::Display for Verdict {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Verdict::Feasible => f.write_str("feasible"),
            Verdict::OutOfTime => f.write_str("not solved: time budget exhausted"),
            Verdict::SolverStatus(s) => write!(f, "solver status {}", s.as_str()),
            Verdict::ModesFailWithoutObstacles(r) => write!(
                f,
                "mode residual {r:.1e} above {:.0e} (already without obstacles)",
                traj::MODE_TOL
            ),
            Verdict::InsideObstacle => f.write_str("trajectory inside an obstacle"),
            Verdict::ConstraintViolation(v) => write!(f, "constraint violation {v:.1e}"),
            Verdict::ModeResidual(r) => write!(f, "mode residual {r:.1e} above {:.0e}", traj::MODE_TOL),
        }
    }
}

/// What the search needs to evaluate nodes.
pub(super) struct Context<'a> {
    pub problem: &'a PlanningProblem,
    pub prep: Prepared,
    pub settings: &'a PlanSettings,
    pub layout: Layout,
    /// End of the time budget.
    pub deadline: Option<Instant>,
}

/// One evaluated node.
pub(super) struct NodeResult {
    pub verdict: Verdict,
    pub ms: f64,
    pub states: Vec<f64>,
    pub objective: f64,
    pub status: Status,
    pub backend: &'static str,
}

impl Context<'_> {
    /// The pair ranges of a sequence's segments.
    pub(super) fn ranges(&self, seq: &[usize]) -> Vec<std::ops::Range<usize>> {
        let d: Vec<Option<f64>> = seq
            .iter()
            .map(|&m| self.prep.durations.get(m).copied().flatten())
            .collect();
        // Every mode's duration was checked when the search started.
        self.settings
            .segment_lengths
            .ranges(self.layout.steps, &d)
            .unwrap_or_else(|_| traj::equal_segments(self.layout.steps, seq.len()))
    }

    pub(super) fn eval(&self, seq: &[usize]) -> Result<NodeResult, PlanError> {
        let start = Instant::now();
        // Past the budget a node is not solved; within it, its solves get
        // at most the time left.
        let mut solver = self.settings.solver.clone();
        if let Some(d) = self.deadline {
            let left = d.saturating_duration_since(start);
            if left.is_zero() {
                return Ok(NodeResult {
                    verdict: Verdict::OutOfTime,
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
        let prep = &self.prep;
        let problem = self.problem;
        let qp = TrajectoryQp::new(l, &problem.initial, &problem.goals, &prep.cost, &prep.scales)
            .with_free_initial(&problem.free_initial)
            .with_regularization(self.settings.regularization)
            .with_modes(&prep.modes, &segments)
            .with_fixed(&prep.fixed)
            .with_boundary(&prep.boundary)
            .with_weight(self.settings.constraint_weight);
        let (mut p, _) = qp.build()?;
        let solve = |p: &Problem, warm: Option<&WarmStart>| -> Result<Solution, PlanError> {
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
        let base = p.clone();
        let mut sol = solve(&p, None)?;
        // Obstacles only add constraints: a node whose obstacle-free
        // solution already fails its modes (or has no usable point) is
        // not worth the obstacle rounds.
        let base_ok = sol.x.len() >= l.len()
            && (sol.is_solved() || matches!(sol.status, Status::IterationLimit | Status::TimeLimit))
            && qp.mode_residual(&sol.x) <= traj::MODE_TOL;
        let per_move = self.settings.checks_per_move.max(1);
        if base_ok && !self.problem.obstacles.is_empty() {
            (p, sol) = rounds::impose_lazily(
                &base,
                sol,
                &l,
                &self.problem.obstacles,
                (self.settings.obstacle_form, per_move),
                &solve,
            )?;
        }
        let clear = sol.x.len() >= l.len() && rounds::clear(&self.problem.obstacles, &sol.x, &l, per_move);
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
        let modes_fail = mode_residual.is_nan() || mode_residual > traj::MODE_TOL;
        let verdict = if !usable {
            Verdict::SolverStatus(sol.status)
        } else if !base_ok && modes_fail {
            // The obstacle rounds were skipped: no obstacle can mend the modes.
            Verdict::ModesFailWithoutObstacles(mode_residual)
        } else if !clear {
            Verdict::InsideObstacle
        } else if violation.is_nan() || violation > FEASIBILITY_TOL {
            Verdict::ConstraintViolation(violation)
        } else if modes_fail {
            Verdict::ModeResidual(mode_residual)
        } else {
            Verdict::Feasible
        };
        let mut states = sol.x;
        states.truncate(l.len());
        Ok(NodeResult {
            verdict,
            ms: start.elapsed().as_secs_f64() * 1e3,
            states,
            objective: sol.objective,
            status: sol.status,
            backend: sol.backend,
        })
    }
}
