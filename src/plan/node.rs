//! Node evaluation: one mode sequence's trajectory optimisation, its
//! obstacle rounds and its [`Verdict`].
//!
//! **Certified feasible.** A node is a plan only when the planner's own,
//! independent check of the point its solver returned passes
//! ([`Verdict::Feasible`]): the solve ended with a status that leaves a
//! point ([`PlanStatus::certified`]: optimal, almost optimal, or the last
//! iterate / incumbent of a solve stopped by its iteration, time or node
//! limit), the point is a complete trajectory of finite numbers with a
//! finite objective, it meets every constraint of the node's last problem
//! (initial state, goals, fixed rows and the obstacle constraints imposed)
//! to [`FEASIBILITY_TOL`], every mode row to [`traj::MODE_TOL`], and no
//! checked point (every step after the first, `checks_per_move` points per
//! move) lies inside an obstacle beyond the tolerance. The check is the
//! certificate, whatever the solver's status; the plan's
//! [`PlanStatus`] then says how the solve ended (`iteration_limit` means
//! "stopped by its limit, and the check passed"). Nothing else is ever
//! returned as a plan.
use std::cmp::Ordering;
use std::time::Instant;

use super::prepare::Prepared;
use super::{rounds, PlanError, PlanSettings, FEASIBILITY_TOL};
use crate::backends;
use crate::ir::Problem;
use crate::solver::{Solution, Status, WarmStart};
use crate::task::{Goal, PlanStatus, PlanningProblem};
use crate::traj::{self, Layout, Segment, TrajectoryQp};

/// What a node's solve says of its mode sequence.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Verdict {
    /// Certified feasible (see the module docs): every constraint, mode row
    /// and obstacle is met by the returned point; the node is a plan.
    Feasible,
    /// The time budget was spent before the node was solved.
    OutOfTime,
    /// The solver returned no usable point (this status).
    SolverStatus(Status),
    /// The solve ended with this status but without a complete trajectory
    /// of finite numbers and a finite objective.
    NoFinitePoint(Status),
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
    /// Whether the node is a plan (certified feasible).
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
            Verdict::NoFinitePoint(s) => {
                write!(f, "solver status {} without a finite trajectory", s.as_str())
            }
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

/// What the check of a node's returned point measured.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Check {
    /// How the (last) solve ended.
    status: Status,
    /// A complete trajectory of finite numbers with a finite objective.
    finite: bool,
    /// Whether the obstacle rounds ran (the obstacle-free solution had a
    /// point that met the modes).
    base_ok: bool,
    /// Checked points inside an obstacle beyond the tolerance.
    points_inside: usize,
    /// Largest violation of a constraint of the node's last problem.
    violation: f64,
    /// Largest mode-row residual.
    mode_residual: f64,
}

impl Check {
    /// The verdict: [`Verdict::Feasible`] only when every part of the
    /// certificate passes (see the module docs); otherwise the first part
    /// that fails, in this order: status, finite point, modes without
    /// obstacles, obstacles, constraints, modes.
    fn verdict(&self) -> Verdict {
        let modes_fail = self.mode_residual.is_nan() || self.mode_residual > traj::MODE_TOL;
        if PlanStatus::certified(self.status).is_none() {
            Verdict::SolverStatus(self.status)
        } else if !self.finite {
            Verdict::NoFinitePoint(self.status)
        } else if !self.base_ok && modes_fail {
            // The obstacle rounds were skipped: no obstacle can mend the modes.
            Verdict::ModesFailWithoutObstacles(self.mode_residual)
        } else if self.points_inside > 0 {
            Verdict::InsideObstacle
        } else if self.violation.is_nan() || self.violation > FEASIBILITY_TOL {
            Verdict::ConstraintViolation(self.violation)
        } else if modes_fail {
            Verdict::ModeResidual(self.mode_residual)
        } else {
            Verdict::Feasible
        }
    }

    /// How far the point is from certified; `None` without a finite point
    /// (such a node is never a best-effort plan).
    fn shortfall(&self) -> Option<Shortfall> {
        // NaN is infinitely bad (`f64::max` would drop it).
        let ratio = |v: f64, tol: f64| if v.is_nan() { f64::INFINITY } else { v / tol };
        let excess = ratio(self.violation, FEASIBILITY_TOL).max(ratio(self.mode_residual, traj::MODE_TOL));
        self.finite.then_some(Shortfall {
            points_inside: self.points_inside,
            excess,
        })
    }
}

/// How far a node's trajectory is from certified feasible, to pick the
/// least-bad node of a failed search: first the number of checked points
/// inside an obstacle beyond the tolerance, then the larger of the
/// constraint violation over [`FEASIBILITY_TOL`] and the mode residual over
/// [`traj::MODE_TOL`] (at most 1 for a certified node). Smaller is better,
/// compared in that order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Shortfall {
    points_inside: usize,
    excess: f64,
}

impl Shortfall {
    /// The total order: fewer points inside, then the smaller excess.
    pub(super) fn cmp(&self, other: &Shortfall) -> Ordering {
        self.points_inside
            .cmp(&other.points_inside)
            .then(self.excess.total_cmp(&other.excess))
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
    /// The problem's warm start, row-major, when it gives one.
    pub seed: Option<Vec<f64>>,
    /// Pair ranges given for a fixed sequence (a replan's held switch times).
    pub given: Option<Vec<std::ops::Range<usize>>>,
    /// The problem's equality goals (the screen's relaxation keeps only these).
    pub equality_goals: Vec<Goal>,
}

/// One evaluated node.
pub(super) struct NodeResult {
    pub verdict: Verdict,
    /// The plan status: `Some` exactly when the verdict is [`Verdict::Feasible`].
    pub certified: Option<PlanStatus>,
    /// How far from certified; `None` without a finite trajectory.
    pub shortfall: Option<Shortfall>,
    pub ms: f64,
    pub states: Vec<f64>,
    pub objective: f64,
    pub status: Status,
    pub backend: &'static str,
    /// Branch and bound's relative gap, when the last solve was one.
    pub mip_gap: Option<f64>,
}

impl Context<'_> {
    /// The pair ranges of a sequence's segments.
    pub(super) fn ranges(&self, seq: &[usize]) -> Vec<std::ops::Range<usize>> {
        if let Some(g) = self.given.as_ref().filter(|g| g.len() == seq.len()) {
            return g.clone();
        }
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

    /// The segments of a sequence.
    fn segments(&self, seq: &[usize]) -> Vec<Segment> {
        self.ranges(seq)
            .into_iter()
            .zip(seq)
            .map(|(pairs, &mode)| Segment { mode, pairs })
            .collect()
    }

    /// A trajectory problem over the node's models and settings (without
    /// obstacles): `layout`'s steps from the problem's initial state, these
    /// segments and goals, `free` initial features left to the plan.
    pub(super) fn trajectory_qp<'b>(
        &'b self,
        layout: Layout,
        segments: &'b [Segment],
        goals: &'b [Goal],
        free: &'b [usize],
    ) -> TrajectoryQp<'b> {
        let prep = &self.prep;
        TrajectoryQp::new(layout, &self.problem.initial, goals, &prep.cost, &prep.scales)
            .with_free_initial(free)
            .with_regularization(self.settings.regularization)
            .with_modes(&prep.modes, segments)
            .with_fixed(&prep.fixed)
            .with_boundary(&prep.boundary)
            .with_acceleration(prep.acceleration)
            .with_weight(self.settings.constraint_weight)
    }

    /// Whether the screen applies: the problem has obstacles or inequality
    /// goals, so the equality relaxation differs from the node.
    pub(super) fn has_relaxation(&self) -> bool {
        !self.problem.obstacles.is_empty() || self.problem.goals.len() != self.equality_goals.len()
    }

    /// The equality relaxation of a node (no inequality goals, no
    /// obstacles; see [`PlanSettings::screen`]): its objective when its
    /// point meets every mode row to [`traj::MODE_TOL`], `None` when it
    /// does not or the solve leaves no usable point.
    pub(super) fn relax(&self, seq: &[usize]) -> Result<Option<f64>, PlanError> {
        let segments = self.segments(seq);
        let qp = self.trajectory_qp(
            self.layout,
            &segments,
            &self.equality_goals,
            &self.problem.free_initial,
        );
        let (p, _) = qp.build()?;
        let sol = backends::SolveRequest::new(&p)
            .backend(self.settings.backend)
            .settings(&self.settings.solver)
            .fallback(backends::Fallback::ConvexAfterKkt)
            .solve()?;
        let usable = sol.x.len() >= self.layout.len()
            && (sol.is_solved() || matches!(sol.status, Status::IterationLimit | Status::TimeLimit))
            && sol.objective.is_finite();
        Ok((usable && qp.mode_residual(&sol.x) <= traj::MODE_TOL).then_some(sol.objective))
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
                    certified: None,
                    shortfall: None,
                    ms: 0.0,
                    states: Vec::new(),
                    objective: f64::NAN,
                    status: Status::TimeLimit,
                    backend: "none",
                    mip_gap: None,
                });
            }
            solver.time_limit = Some(solver.time_limit.map_or(left, |t| t.min(left)));
        }
        let l = self.layout;
        let segments = self.segments(seq);
        let qp = self.trajectory_qp(l, &segments, &self.problem.goals, &self.problem.free_initial);
        let (mut p, _) = qp.build()?;
        let options = backends::BackendOptions {
            bnb: backends::BnbOptions {
                mip_gap_rel: self.settings.mip_gap,
                node_limit: self.settings.mip_node_limit,
                ..Default::default()
            },
            ..Default::default()
        };
        let solve = |p: &Problem, warm: Option<&WarmStart>| -> Result<Solution, PlanError> {
            // Every solve (each obstacle round's) gets at most the time left.
            let mut solver = solver.clone();
            if let Some(d) = self.deadline {
                let left = d
                    .saturating_duration_since(Instant::now())
                    .max(std::time::Duration::from_micros(1));
                solver.time_limit = Some(solver.time_limit.map_or(left, |t| t.min(left)));
            }
            // The direct KKT solve is the fast path of equality-only nodes;
            // when its factorisation cannot settle a node (numerical error)
            // and no backend was named, the convex backend decides.
            Ok(backends::SolveRequest::new(p)
                .backend(self.settings.backend)
                .settings(&solver)
                .options(&options)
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
                (
                    self.settings.obstacle_form,
                    per_move,
                    self.settings.disjunctive_fallback,
                ),
                &solve,
                (self.seed.as_deref(), &|x: &[f64]| {
                    qp.mode_residual(x) <= traj::MODE_TOL
                }),
            )?;
        }
        // The certificate: our own check of the returned point, whatever
        // the solver's status (see the module docs).
        let finite =
            sol.x.len() >= l.len() && sol.x.iter().all(|v| v.is_finite()) && sol.objective.is_finite();
        let check = Check {
            status: sol.status,
            finite,
            base_ok,
            points_inside: if finite {
                rounds::points_inside(&self.problem.obstacles, &sol.x, &l, per_move)
            } else {
                usize::MAX
            },
            violation: p.max_violation(&sol.x),
            mode_residual: qp.mode_residual(&sol.x),
        };
        let verdict = check.verdict();
        let certified = PlanStatus::certified(sol.status).filter(|_| verdict.is_feasible());
        let mip_gap = match sol.details {
            crate::solver::SolutionDetails::BranchAndBound { gap: Some(g), .. } => {
                Some(g.max(0.0) / sol.objective.abs().max(1e-12))
            }
            _ => None,
        };
        let mut states = sol.x;
        states.truncate(l.len());
        Ok(NodeResult {
            verdict,
            certified,
            shortfall: check.shortfall(),
            ms: start.elapsed().as_secs_f64() * 1e3,
            states,
            objective: sol.objective,
            status: sol.status,
            backend: sol.backend,
            mip_gap,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A check that passes: every measure within its tolerance.
    fn passing(status: Status) -> Check {
        Check {
            status,
            finite: true,
            base_ok: true,
            points_inside: 0,
            violation: 0.5 * FEASIBILITY_TOL,
            mode_residual: 0.5 * traj::MODE_TOL,
        }
    }

    #[test]
    fn a_point_is_certified_only_when_every_part_of_the_check_passes() {
        // Stopped by a limit, and the check passes: certified.
        for s in [
            Status::Optimal,
            Status::AlmostOptimal,
            Status::IterationLimit,
            Status::TimeLimit,
            Status::NodeLimit,
        ] {
            assert_eq!(passing(s).verdict(), Verdict::Feasible, "{s}");
        }
        let it = Status::IterationLimit;
        let cases = [
            (
                Check {
                    status: Status::PrimalInfeasible,
                    ..passing(it)
                },
                Verdict::SolverStatus(Status::PrimalInfeasible),
            ),
            (
                Check {
                    status: Status::NumericalError,
                    ..passing(it)
                },
                Verdict::SolverStatus(Status::NumericalError),
            ),
            (
                Check {
                    finite: false,
                    ..passing(it)
                },
                Verdict::NoFinitePoint(it),
            ),
            (
                Check {
                    base_ok: false,
                    mode_residual: 1.0,
                    ..passing(it)
                },
                Verdict::ModesFailWithoutObstacles(1.0),
            ),
            (
                Check {
                    points_inside: 1,
                    ..passing(it)
                },
                Verdict::InsideObstacle,
            ),
            (
                Check {
                    violation: 2.0 * FEASIBILITY_TOL,
                    ..passing(it)
                },
                Verdict::ConstraintViolation(2.0 * FEASIBILITY_TOL),
            ),
            (
                Check {
                    mode_residual: 2.0 * traj::MODE_TOL,
                    ..passing(it)
                },
                Verdict::ModeResidual(2.0 * traj::MODE_TOL),
            ),
        ];
        for (c, v) in cases {
            assert_eq!(c.verdict(), v, "{c:?}");
            assert!(!c.verdict().is_feasible());
        }
        let nan = Check {
            violation: f64::NAN,
            ..passing(it)
        };
        assert!(matches!(nan.verdict(), Verdict::ConstraintViolation(v) if v.is_nan()));
        let nan = Check {
            mode_residual: f64::NAN,
            ..passing(it)
        };
        assert!(matches!(nan.verdict(), Verdict::ModeResidual(r) if r.is_nan()));
    }

    #[test]
    fn the_least_bad_point_has_fewer_points_inside_then_the_smaller_excess() {
        let c = |points_inside, violation: f64, mode_residual: f64| {
            Check {
                points_inside,
                violation,
                mode_residual,
                status: Status::IterationLimit,
                ..passing(Status::IterationLimit)
            }
            .shortfall()
            .expect("a finite point has a shortfall")
        };
        // Violation and residual count relative to their tolerances.
        let a = c(0, 10.0 * FEASIBILITY_TOL, 0.0);
        let b = c(0, 0.0, 20.0 * traj::MODE_TOL);
        assert!(a.cmp(&b).is_lt());
        // A point inside an obstacle is worse than any violation outside.
        assert!(c(0, 1e9, 1e9).cmp(&c(1, 0.0, 0.0)).is_lt());
        // NaN counts as infinitely bad.
        assert!(c(0, 1e9, 0.0).cmp(&c(0, f64::NAN, 0.0)).is_lt());
        // No finite point: never a best-effort plan.
        let none = Check {
            finite: false,
            ..passing(Status::IterationLimit)
        };
        assert_eq!(none.shortfall(), None);
    }
}
