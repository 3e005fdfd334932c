//! Training settings and outcomes.
use super::init::NullRule;
use super::model::{ModeConstraints, ModeModel};
use super::select::{Selection, SelectionReport};
use super::LearnError;
use crate::traj::CONSTRAINT_WEIGHT;

/// How constraints start (written in model files as `data-driven` or `random`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Init {
    /// Smallest right singular vectors of each mode's stacked scaled pairs.
    DataDriven,
    /// Random unit rows (seeded).
    Random,
}

/// The optimiser of the gradient descent through the argmin
/// (`src/learn/optimise.rs` describes both).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Optimiser {
    /// Adam with step size [`TrainSettings::learning_rate`] (the default:
    /// the shipped models).
    #[default]
    Adam,
    /// L-BFGS with a backtracking line search, on argmin's executor
    /// (`learning_rate` unused). It lowers the training and held-out
    /// losses where Adam does not, and the models it gives plan worse on
    /// multireach (docs/RESULTS.md).
    Lbfgs,
}

/// Trainer settings.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainSettings {
    /// Largest number of epochs.
    pub epochs: usize,
    /// Adam step size (on unit-norm rows in scaled feature space).
    pub learning_rate: f64,
    /// The optimiser (default Adam).
    pub optimiser: Optimiser,
    /// Constraints per mode; `None`: chosen from the singular-value gap, and
    /// none beyond the fixed rows for a mode with fewer step pairs (over
    /// all demonstrations) than the `2k` coefficients of a row, which its
    /// data cannot identify.
    pub constraints_per_mode: Option<usize>,
    /// Weight of the smoothness regulariser ([`super::qp::add_smoothness`]).
    pub regularization: f64,
    /// Initialiser.
    pub init: Init,
    /// Seed (random initialiser).
    pub seed: u64,
    /// Stop after this many epochs without a relative improvement of `min_improvement`.
    pub patience: usize,
    /// Relative loss improvement that counts as progress.
    pub min_improvement: f64,
    /// Constraints given, holding at every step (e.g. continuity).
    pub fixed: Vec<ModeConstraints>,
    /// Show a progress bar on stderr (when it is a terminal).
    pub progress: bool,
    /// How mode rows enter the training QPs: `Some(weight)` as a stiff
    /// penalty (default [`CONSTRAINT_WEIGHT`]), `None` as hard equalities
    /// (see [`TrajectoryQp::weight`]).
    pub constraint_weight: Option<f64>,
    /// With the counts read off the spectra, remove the row directions that
    /// keep a mode from re-planning its own demonstrated segments with the
    /// segment lengths the planner will use ([`Self::segment_lengths`]).
    pub plan_compatible: bool,
    /// Groups of features the task is unchanged by shifting together (e.g.
    /// the gripper's and the block's `x` on a flat table): no learned
    /// relation may change when all features of a group move by the same
    /// amount. With few demonstrations this removes the relations that
    /// only tie each demonstration's start to its own goal (the paper's
    /// footnote 2). Default: none.
    pub invariances: Vec<Vec<usize>>,
    /// How each mode's rows are chosen (default: the sparse relations,
    /// [`NullRule::Noise`]; or read off its spectrum).
    pub null_rule: NullRule,
    /// The planner's segment lengths the model is made compatible with
    /// (default: equal, the planner's default).
    pub segment_lengths: crate::traj::SegmentLengths,
    /// Learn each mode's `W` from its interior pairs and, for a mode another
    /// follows, separate boundary rows for its last pair (the rows every
    /// pair of the mode obeys, that one included); see
    /// `ModeConstraints::boundary`. Off: one `W` from all pairs.
    pub boundary_rows: bool,
    /// Add, to [`Self::invariances`], one group per axis of the position
    /// features ([`crate::task::features::axis_groups`]): a learned relation
    /// may not change when the whole scene shifts along an axis. It keeps
    /// relations between objects and between steps, and drops those that
    /// tie a demonstration to where it happened. Default: off (the
    /// shipped models are trained without it).
    pub translation_invariance: bool,
    /// How each mode's number of rows is chosen (default: read off the
    /// spectrum; see [`Selection`]). Used with the data-driven start
    /// and no fixed `constraints_per_mode`.
    pub selection: Selection,
    /// Smallest feature scale, as a fraction of the largest (0: none). A
    /// feature that the data holds at a constant up to simulator noise (a
    /// block resting on the floor at `0 +- 1e-7`) has an RMS scale of that
    /// noise, which blows the noise up to unit size and hides the relations
    /// the feature is in; a floor keeps them.
    pub scale_floor: f64,
    /// Weight of the acceleration term in every trajectory QP
    /// (`crate::traj::add_acceleration`); `None` (the default): fitted to
    /// the demonstrations ([`super::accel`]).
    pub acceleration: Option<f64>,
}

impl Default for TrainSettings {
    fn default() -> Self {
        TrainSettings {
            epochs: 300,
            learning_rate: 2e-3,
            optimiser: Optimiser::Adam,
            constraints_per_mode: None,
            regularization: crate::traj::DEFAULT_REGULARIZATION,
            init: Init::DataDriven,
            seed: 0,
            patience: 40,
            min_improvement: 1e-4,
            fixed: Vec::new(),
            progress: false,
            constraint_weight: Some(CONSTRAINT_WEIGHT),
            plan_compatible: true,
            segment_lengths: crate::traj::SegmentLengths::Equal,
            invariances: Vec::new(),
            null_rule: NullRule::Noise,
            boundary_rows: true,
            scale_floor: 0.0,
            selection: Selection::Spectrum,
            translation_invariance: false,
            acceleration: None,
        }
    }
}

impl TrainSettings {
    /// Checks the settings.
    pub fn validate(&self) -> Result<(), LearnError> {
        let bad = |m: &str| Err(LearnError::Invalid(m.to_string()));
        if !(self.learning_rate.is_finite() && self.learning_rate >= 0.0) {
            return bad("learning rate must be finite and >= 0");
        }
        if !(self.regularization.is_finite() && self.regularization > 0.0) {
            return bad("regularization must be finite and > 0 (it keeps training QPs strictly convex)");
        }
        if self.constraints_per_mode == Some(0) {
            return bad("constraints per mode must be >= 1");
        }
        if !(self.min_improvement.is_finite() && self.min_improvement >= 0.0) {
            return bad("min_improvement must be finite and >= 0");
        }
        if let Some(a) = self.acceleration {
            if !(a.is_finite() && a >= 0.0) {
                return bad("acceleration weight must be finite and >= 0");
            }
        }
        if let Some(w) = self.constraint_weight {
            if !(w.is_finite() && w > 0.0) {
                return bad("constraint weight must be finite and > 0");
            }
        }
        Ok(())
    }

    /// [`TrainSettings::validate`], and a constraint count per mode of at
    /// most `2k` (the width of a row) for demonstrations of `k` features.
    pub fn validate_for(&self, k: usize) -> Result<(), LearnError> {
        self.validate()?;
        match self.constraints_per_mode {
            Some(c) if c > 2 * k => Err(LearnError::Invalid(format!(
                "{c} constraints per mode asked for, a mode over {k} features has at most 2k = {}",
                2 * k
            ))),
            _ => Ok(()),
        }
    }
}

/// A trained model and its loss curve.
#[derive(Debug, Clone, PartialEq)]
pub struct TrainOutcome {
    /// The model (best loss seen).
    pub model: ModeModel,
    /// Loss per epoch (`loss_curve[0]` is the initial model's).
    pub loss_curve: Vec<f64>,
    /// What the held-out row selection measured (when it ran).
    pub selection: Option<SelectionReport>,
    /// How the acceleration weight was fitted (when it was).
    pub acceleration: Option<super::accel::AccelerationFit>,
    /// The loss the descent reached when its rows were undone because the
    /// planner could not re-plan the demonstrations with them, while it
    /// could with the starting rows (the model then keeps the starting
    /// rows and loss; see [`TrainSettings::plan_compatible`]).
    pub rejected_loss: Option<f64>,
    /// Demonstration gradients the diff layer could not certify (the
    /// training QP's solution is not unique along a direction the loss
    /// sees), left out of the steps they were asked for, summed over the
    /// descent; 0 when every step used every demonstration.
    pub uncertified_gradients: usize,
}
