//! Planner settings and the obstacle formulations.
use std::time::Duration;

use super::{PlanError, Transitions};
use crate::backends::BackendId;
use crate::solver::Settings;
use crate::traj::{self, SegmentLengths};

/// How obstacles enter a node's problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ObstacleForm {
    /// Chosen from each problem's obstacles ([`ObstacleForm::for_obstacles`]):
    /// [`ObstacleForm::Faces`] when one of them moves with an object,
    /// [`ObstacleForm::Nonconvex`] otherwise (default).
    #[default]
    Auto,
    /// Non-convex quadratic constraints (solved by SQP, warm-started from the obstacle-free solution).
    Nonconvex,
    /// Big-M disjunctions with binaries (solved by branch and bound).
    Disjunctive,
    /// One linear half-space per point inside an obstacle: the face of a
    /// box (the tangent plane of a sphere) the point is nearest to leaving
    /// through (see [`crate::task::Obstacle::separating_halfspace`]); for a point between
    /// two steps it holds at both steps, so the whole straight move stays
    /// outside. Faces are chosen when a point first lands inside and kept;
    /// when that makes a round infeasible, all are chosen again, one per
    /// pass through the obstacle. Every node stays a convex QP, so it is
    /// fast, and exact on the chosen face (objects can touch a face, as a
    /// pushing gripper touches a block); it is a local choice, so a point
    /// that should pass on the far side of an obstacle is not found.
    Faces,
}

impl ObstacleForm {
    /// The name used on the command line and in results: `auto` (the
    /// command line only: results name the form it chose), `nonconvex`,
    /// `disjunctive` or `faces`.
    pub fn name(self) -> &'static str {
        match self {
            ObstacleForm::Auto => "auto",
            ObstacleForm::Nonconvex => "nonconvex",
            ObstacleForm::Disjunctive => "disjunctive",
            ObstacleForm::Faces => "faces",
        }
    }
}

impl ObstacleForm {
    /// The form a problem with these obstacles is solved in: this one,
    /// unless it is [`ObstacleForm::Auto`], which takes
    /// - [`ObstacleForm::Faces`] when an obstacle moves with an object
    ///   (`relative_to`: a gripper kept out of a block it pushes or
    ///   grasps). Plans touch those faces exactly, and each node stays one
    ///   convex QP.
    /// - [`ObstacleForm::Nonconvex`] (SQP) otherwise: a fixed obstacle to go
    ///   round, where a local face choice misses the way past the far side
    ///   (pick-obstacle in the face form: 0.82 over 100 trials, 1.00
    ///   non-convex; docs/RESULTS.md).
    pub fn for_obstacles(self, obstacles: &[crate::task::Obstacle]) -> ObstacleForm {
        match self {
            ObstacleForm::Auto if obstacles.iter().any(|o| !o.relative_to().is_empty()) => {
                ObstacleForm::Faces
            }
            ObstacleForm::Auto => ObstacleForm::Nonconvex,
            form => form,
        }
    }
}

/// In which order the sequences of one depth are solved; depths are
/// always taken shortest first, and the first certified node in the order
/// wins.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SearchOrder {
    /// The paper's order: the sequences of a depth as
    /// [`Graph::sequences`](super::Graph::sequences) lists them
    /// (lexicographic).
    BreadthFirst,
    /// The sequences of a depth by the objective of their equality
    /// relaxation (the node without inequality goals and obstacles, one
    /// direct KKT solve; see [`PlanSettings::screen`]), cheapest first, ties
    /// in breadth-first order. With [`PlanSettings::screen`] off the
    /// relaxation is solved for the order alone.
    #[default]
    BestFirst,
}

impl SearchOrder {
    /// The name used on the command line and in results: `breadth-first`
    /// or `best-first`.
    pub fn name(self) -> &'static str {
        match self {
            SearchOrder::BreadthFirst => "breadth-first",
            SearchOrder::BestFirst => "best-first",
        }
    }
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
    /// Obstacle formulation (default [`ObstacleForm::Auto`]: chosen from
    /// each problem's obstacles).
    pub obstacle_form: ObstacleForm,
    /// Points checked against the obstacles on every move between two
    /// steps, evenly spaced (1: the midpoint; 3, the default: the quarter
    /// points). A move more than `checks_per_move + 1` times longer than an
    /// obstacle is thick can still pass it with every checked point
    /// outside; with the midpoints only, fast carrying moves cut a thin
    /// box's corner (stacking: 0.65 on 20 seeds, docs/RESULTS.md).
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
    /// [`crate::traj::MODE_TOL`] either way.
    pub constraint_weight: Option<f64>,
    /// How long each mode's segment is (default: equal, as FORMATS.md says).
    pub segment_lengths: SegmentLengths,
    /// Relative optimality gap at which branch and bound stops (the
    /// disjunctive form's nodes; default 1 %).
    pub mip_gap: f64,
    /// Most relaxations branch and bound solves per node problem (default
    /// 200); a stopped tree returns its incumbent with status `node_limit`.
    pub mip_node_limit: usize,
    /// When the non-convex form's SQP ends a node without a point that
    /// passes the planner's check, solve the node again in the disjunctive
    /// form (branch and bound over the obstacles' faces, global where the
    /// SQP is local) and take its point if that one passes (default on).
    /// Off: the SQP's point and its reason stand.
    pub disjunctive_fallback: bool,
    /// Which mode may follow which in a searched sequence (default: as the
    /// demonstrations went, and any approach after an approach,
    /// [`Transitions::Approaches`]; [`Transitions::Any`] is the paper's search).
    pub transitions: Transitions,
    /// In which order a depth's sequences are solved (default best-first).
    pub order: SearchOrder,
    /// Skip, before its full solve, a node whose equality relaxation (the
    /// same node without the problem's inequality goals and obstacles,
    /// solved directly) already breaks a mode row beyond
    /// [`traj::MODE_TOL`]: such a node is almost never feasible, because
    /// the goals, obstacles and floor it lacks only add constraints. It is
    /// a screen, not a proof: with mode rows as stiff penalties the full
    /// node can meet the tolerance where the relaxation does not, so the
    /// search may pass over a node breadth-first search would take
    /// (docs/RESULTS.md measures how often). Only problems with obstacles
    /// or inequality goals are screened (otherwise the relaxation is the
    /// node). Default on; off is the paper's search.
    pub screen: bool,
    /// Solve only the first of the sequences of a depth that differ only
    /// by modes with the same relations (rows and boundary rows that span
    /// the same spaces, every principal angle at most
    /// [`SAME_MODE_ANGLE`](super::SAME_MODE_ANGLE): a pick and a push
    /// approach learned apart, each lifted to every object): their nodes
    /// have the same constraints, and only the
    /// demonstrated durations of the modes can tell them apart. The others
    /// count as screened. Default on; off is the paper's search.
    pub merge_same_modes: bool,
}

impl Default for PlanSettings {
    fn default() -> Self {
        PlanSettings {
            max_depth: None,
            time_budget: None,
            node_budget: None,
            backend: None,
            obstacle_form: ObstacleForm::Auto,
            checks_per_move: 3,
            regularization: traj::DEFAULT_REGULARIZATION,
            solver: Settings {
                eps_abs: 1e-6,
                eps_rel: 1e-6,
                ..Settings::default()
            },
            parallel: true,
            constraint_weight: Some(traj::CONSTRAINT_WEIGHT),
            segment_lengths: SegmentLengths::Equal,
            mip_gap: 0.01,
            mip_node_limit: 200,
            disjunctive_fallback: true,
            transitions: Transitions::Approaches,
            order: SearchOrder::BestFirst,
            screen: true,
            merge_same_modes: true,
        }
    }
}

impl PlanSettings {
    /// The paper's search: every transition, breadth-first order, no
    /// screen, every sequence solved; everything else as
    /// [`PlanSettings::default`].
    pub fn paper() -> PlanSettings {
        PlanSettings {
            transitions: Transitions::Any,
            order: SearchOrder::BreadthFirst,
            screen: false,
            merge_same_modes: false,
            ..PlanSettings::default()
        }
    }
}

impl PlanSettings {
    /// Checks every setting: the solver settings, a depth override of at
    /// least 1, a node budget of at least 1, at least one point checked per
    /// move, a finite non-negative regulariser and a finite positive
    /// constraint weight.
    pub fn validate(&self) -> Result<(), PlanError> {
        let bad = |m: &str| Err(PlanError::Invalid(m.to_string()));
        self.solver.validate()?;
        if self.max_depth == Some(0) {
            return bad("max_depth must be at least 1");
        }
        if self.node_budget == Some(0) {
            return bad("node_budget must be at least 1");
        }
        if self.checks_per_move == 0 {
            return bad("checks_per_move must be at least 1");
        }
        if !(self.regularization.is_finite() && self.regularization >= 0.0) {
            return bad("regularization must be finite and >= 0");
        }
        if !(self.mip_gap.is_finite() && self.mip_gap >= 0.0) {
            return bad("mip_gap must be finite and >= 0");
        }
        if self.mip_node_limit == 0 {
            return bad("mip_node_limit must be at least 1");
        }
        if let Some(w) = self.constraint_weight {
            if !(w.is_finite() && w > 0.0) {
                return bad("constraint_weight must be finite and > 0");
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::task::Obstacle;

    #[test]
    fn the_automatic_form_follows_the_obstacles() {
        let fixed = Obstacle::cuboid(vec![0, 1], vec![0.0, 0.0], vec![1.0, 1.0]);
        let moving = fixed.clone().relative(vec![2, 3]);
        let auto = ObstacleForm::Auto;
        assert_eq!(auto.for_obstacles(&[]), ObstacleForm::Nonconvex);
        assert_eq!(
            auto.for_obstacles(std::slice::from_ref(&fixed)),
            ObstacleForm::Nonconvex
        );
        assert_eq!(
            auto.for_obstacles(&[fixed.clone(), moving.clone()]),
            ObstacleForm::Faces
        );
        // A form asked for by name is kept whatever the obstacles.
        for form in [
            ObstacleForm::Nonconvex,
            ObstacleForm::Disjunctive,
            ObstacleForm::Faces,
        ] {
            assert_eq!(form.for_obstacles(std::slice::from_ref(&moving)), form);
            assert_eq!(form.for_obstacles(&[]), form);
        }
        assert_eq!(PlanSettings::default().obstacle_form, ObstacleForm::Auto);
    }

    #[test]
    fn defaults_are_valid_and_bad_values_are_named() {
        assert!(PlanSettings::default().validate().is_ok());
        let cases: [(PlanSettings, &str); 5] = [
            (
                PlanSettings {
                    max_depth: Some(0),
                    ..Default::default()
                },
                "max_depth",
            ),
            (
                PlanSettings {
                    node_budget: Some(0),
                    ..Default::default()
                },
                "node_budget",
            ),
            (
                PlanSettings {
                    checks_per_move: 0,
                    ..Default::default()
                },
                "checks_per_move",
            ),
            (
                PlanSettings {
                    regularization: f64::NAN,
                    ..Default::default()
                },
                "regularization",
            ),
            (
                PlanSettings {
                    constraint_weight: Some(-1.0),
                    ..Default::default()
                },
                "constraint_weight",
            ),
        ];
        for (s, field) in cases {
            let e = s.validate().unwrap_err().to_string();
            assert!(e.contains(field), "{e}");
        }
    }
}
