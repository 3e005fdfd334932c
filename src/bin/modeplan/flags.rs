//! The planning flags `plan` and `serve` share ([`PlanFlags`]), and how they
//! become [`PlanSettings`].
use modeplan::backends::BackendId;
use modeplan::plan::{ObstacleForm, PlanSettings, SearchOrder, Transitions};

use crate::common::{CliError, SegmentLengthsArg};

/// `--obstacle-form`: how obstacles enter a node's problem.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ObstacleFormArg {
    /// Faces when an obstacle moves with an object, non-convex otherwise.
    Auto,
    /// Non-convex quadratic constraints, solved by SQP.
    Nonconvex,
    /// Big-M disjunctions with binaries, solved by branch and bound.
    Disjunctive,
    /// The face each point is nearest to leaving through (one convex QP per round).
    Faces,
}

impl From<ObstacleFormArg> for ObstacleForm {
    fn from(a: ObstacleFormArg) -> Self {
        match a {
            ObstacleFormArg::Auto => ObstacleForm::Auto,
            ObstacleFormArg::Nonconvex => ObstacleForm::Nonconvex,
            ObstacleFormArg::Disjunctive => ObstacleForm::Disjunctive,
            ObstacleFormArg::Faces => ObstacleForm::Faces,
        }
    }
}

/// The planning options of `plan` and `serve` (`#[command(flatten)]`).
#[derive(clap::Args, Debug)]
pub struct PlanFlags {
    /// Backend for every node [default: chosen from each node's attributes].
    #[arg(long)]
    backend: Option<String>,
    /// Time budget of the search for one problem, in seconds.
    #[arg(long)]
    time_budget: Option<f64>,
    #[command(flatten)]
    obstacles: ObstacleFlags,
    #[command(flatten)]
    search: SearchFlags,
}

/// How obstacles enter a node: `--obstacle-form` (or a shorthand),
/// `--checks-per-move` and `--disjunctive-fallback`, shared by `plan`,
/// `serve` and `eval`.
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct ObstacleFlags {
    /// How obstacles enter a node: chosen from the problem's obstacles
    /// (default: faces when one moves with an object, non-convex
    /// otherwise), non-convex constraints (SQP), disjunctions with
    /// binaries (branch and bound), or the face each point is nearest to
    /// leaving through (one convex QP per round).
    #[arg(long, value_enum, default_value_t = ObstacleFormArg::Auto)]
    obstacle_form: ObstacleFormArg,
    /// Shorthand for `--obstacle-form disjunctive`.
    #[arg(long, conflicts_with_all = ["face_obstacles", "obstacle_form"])]
    disjunctive_obstacles: bool,
    /// Shorthand for `--obstacle-form faces`.
    #[arg(long, conflicts_with = "obstacle_form")]
    face_obstacles: bool,
    /// Points checked against the obstacles between two steps, evenly
    /// spaced (a straight move between two clear steps can cut a corner).
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..=16))]
    checks_per_move: u64,
    /// When the non-convex form's SQP leaves a node without a plan that
    /// passes the check, solve it again by branch and bound over the
    /// obstacles' faces: on (default) or off.
    #[arg(long, value_enum, default_value_t = OnOff::On)]
    disjunctive_fallback: OnOff,
}

impl ObstacleFlags {
    /// Sets the obstacle form, the checks per move and the fallback of
    /// `settings`.
    pub fn apply(self, settings: &mut PlanSettings) {
        // clap refuses a shorthand together with `--obstacle-form` or the
        // other shorthand.
        let form = if self.disjunctive_obstacles {
            ObstacleFormArg::Disjunctive
        } else if self.face_obstacles {
            ObstacleFormArg::Faces
        } else {
            self.obstacle_form
        };
        settings.obstacle_form = form.into();
        settings.checks_per_move = self.checks_per_move as usize;
        settings.disjunctive_fallback = self.disjunctive_fallback == OnOff::On;
    }
}

/// `--order`, `--screen` and `--merge-same-modes`, shared by `plan`, `serve` and `eval`.
#[derive(clap::Args, Debug, Clone, Copy)]
pub struct SearchFlags {
    /// In which order a depth's mode sequences are solved: as listed (the
    /// paper's breadth-first search) or cheapest equality relaxation first.
    #[arg(long, value_enum, default_value_t = OrderArg::BestFirst)]
    order: OrderArg,
    /// Skip a node whose equality relaxation (no inequality goals, no
    /// obstacles) already breaks a mode row: on (default) or off (the
    /// paper's search).
    #[arg(long, value_enum, default_value_t = OnOff::On)]
    screen: OnOff,
    /// Solve one sequence of those that differ only by modes with the same
    /// rows (a pick and a push approach): on (default) or off (the paper's
    /// search).
    #[arg(long, value_enum, default_value_t = OnOff::On)]
    merge_same_modes: OnOff,
    /// Which mode may follow which in a searched sequence: as the
    /// demonstrations went (each model's training order, one model's last
    /// mode before any model's first) and any approach after an approach
    /// (default), as the demonstrations went only, or any other mode (the
    /// paper's search).
    #[arg(long, value_enum, default_value_t = TransitionsArg::Approaches)]
    transitions: TransitionsArg,
    /// Segment lengths: equal (as FORMATS.md says), or each mode as long as
    /// it lasted in the demonstrations (models trained with durations).
    #[arg(long, value_enum, default_value_t = SegmentLengthsArg::Equal)]
    segment_lengths: SegmentLengthsArg,
}

impl SearchFlags {
    /// Sets the order, the screen, the merging, the transitions and the
    /// segment lengths of `settings`.
    pub fn apply(self, settings: &mut PlanSettings) {
        settings.order = match self.order {
            OrderArg::BreadthFirst => SearchOrder::BreadthFirst,
            OrderArg::BestFirst => SearchOrder::BestFirst,
        };
        settings.screen = self.screen == OnOff::On;
        settings.merge_same_modes = self.merge_same_modes == OnOff::On;
        settings.transitions = self.transitions.into();
        settings.segment_lengths = self.segment_lengths.into();
    }
}

/// `--order`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OrderArg {
    /// As the sequences are listed (lexicographic).
    BreadthFirst,
    /// Cheapest equality relaxation first.
    BestFirst,
}

/// A switch given as `on` or `off`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OnOff {
    /// On.
    On,
    /// Off.
    Off,
}

/// `--transitions`: which mode may follow which in a searched sequence.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum TransitionsArg {
    /// Any mode after any other, never the same twice in a row.
    Any,
    /// In the order the demonstrations went.
    Demonstrated,
    /// As demonstrated, and any first mode after any first mode.
    Approaches,
}

impl From<TransitionsArg> for Transitions {
    fn from(a: TransitionsArg) -> Self {
        match a {
            TransitionsArg::Any => Transitions::Any,
            TransitionsArg::Demonstrated => Transitions::Demonstrated,
            TransitionsArg::Approaches => Transitions::Approaches,
        }
    }
}

impl PlanFlags {
    /// The planner settings these flags ask for; a bad backend name or time
    /// budget is a one-line error.
    pub fn settings(&self) -> Result<PlanSettings, CliError> {
        let backend = self
            .backend
            .as_deref()
            .map(str::parse::<BackendId>)
            .transpose()
            .map_err(CliError::msg)?;
        let time_budget = match self.time_budget {
            Some(s) if s.is_finite() && s > 0.0 => Some(std::time::Duration::from_secs_f64(s)),
            Some(s) => {
                return Err(CliError::msg(format!(
                    "--time-budget must be a positive number of seconds, got {s}"
                )))
            }
            None => None,
        };
        let mut settings = PlanSettings {
            backend,
            time_budget,
            ..PlanSettings::default()
        };
        self.obstacles.apply(&mut settings);
        self.search.apply(&mut settings);
        Ok(settings)
    }
}
