//! Model preparation: the models' rows, scales, durations, fixed rows and
//! cost as the inputs of every node's trajectory problem.
use super::PlanError;
use crate::learn::ModeModel;
use crate::task::{CostSpec, PlanningProblem};
use crate::traj::{self, SegmentLengths};

/// The union of the models' modes (mode `i` of model 1 is mode
/// `modes(model 0) + i`, and so on), ready for node problems.
pub(super) struct Prepared {
    /// Number of features.
    pub k: usize,
    /// Each mode's rows, unit in scaled feature space.
    pub modes: Vec<Vec<Vec<f64>>>,
    /// Each mode's boundary rows, scaled as `modes`.
    pub boundary: Vec<Option<Vec<Vec<f64>>>>,
    /// Each mode's demonstrated share (for [`SegmentLengths::Demonstrated`]).
    pub durations: Vec<Option<f64>>,
    /// The fixed rows, each once.
    pub fixed: Vec<Vec<Vec<f64>>>,
    /// The problem's cost, else the first model's.
    pub cost: CostSpec,
    /// Feature scales (the first model's that records them, else 1).
    pub scales: Vec<f64>,
    /// The constant feature's index, when the models have one.
    pub constant: Option<usize>,
    /// Weight of the acceleration term (the largest of the models').
    pub acceleration: f64,
}

impl Prepared {
    /// Checks the models against each other and the problem, then gathers their rows.
    pub fn new(
        models: &[ModeModel],
        problem: &PlanningProblem,
        lengths: SegmentLengths,
        observed_start: bool,
    ) -> Result<Prepared, PlanError> {
        let k = check_inputs(models, problem, observed_start)?;
        let scales = models
            .iter()
            .find_map(|m| m.scales.clone())
            .unwrap_or_else(|| vec![1.0; k]);
        let modes: Vec<Vec<Vec<f64>>> = models
            .iter()
            .flat_map(|m| m.modes.iter().map(|c| traj::unit_scaled_rows(&c.w, &scales)))
            .collect();
        let boundary = traj::unit_scaled_boundaries(
            models
                .iter()
                .flat_map(|m| m.modes.iter().map(|c| c.boundary.as_ref())),
            &scales,
        );
        let durations: Vec<Option<f64>> = models
            .iter()
            .flat_map(|m| m.modes.iter().map(|c| c.duration))
            .collect();
        check_segment_lengths(models, lengths)?;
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
        let acceleration = models.iter().filter_map(|m| m.acceleration).fold(0.0, f64::max);
        Ok(Prepared {
            acceleration,
            k,
            modes,
            boundary,
            durations,
            fixed,
            cost,
            scales,
            constant: crate::task::features::constant_feature(&models[0].features),
        })
    }
}

/// Largest principal angle (radians) between two modes' row spaces at which
/// [`Prepared::representatives`] counts them as one mode: rounding only.
pub const SAME_MODE_ANGLE: f64 = 1e-6;

impl Prepared {
    /// Each mode's representative: the first mode (by index) with the same
    /// relations, itself when none comes before it. Two modes are the same
    /// when their rows span one space (of one rank, every principal angle
    /// at most [`SAME_MODE_ANGLE`]) and so do their boundary rows (or
    /// neither has any): a node's constraints are then the same with
    /// either. A pick and a push approach learned apart (the gripper moves
    /// freely, the blocks stay) and the copies that lifting makes of them
    /// are such modes. Their demonstrated durations may differ.
    pub fn representatives(&self) -> Vec<usize> {
        use crate::linalg::small::{orthonormal_basis, principal_angles};
        let same_rows = |a: &[Vec<f64>], b: &[Vec<f64>]| {
            let rank = orthonormal_basis(a).len();
            if rank != orthonormal_basis(b).len() {
                return false;
            }
            let angles = principal_angles(a, b);
            angles.len() == rank && angles.iter().all(|t| *t <= SAME_MODE_ANGLE)
        };
        let same = |i: usize, j: usize| {
            same_rows(&self.modes[i], &self.modes[j])
                && match (&self.boundary[i], &self.boundary[j]) {
                    (None, None) => true,
                    (Some(a), Some(b)) => same_rows(a, b),
                    _ => false,
                }
        };
        (0..self.modes.len())
            .map(|i| (0..i).find(|&j| same(i, j)).unwrap_or(i))
            .collect()
    }
}

/// Checks the models against the problem (which the search has already
/// validated on its own); an `observed_start` (a replan's
/// observed state) may lie inside an obstacle: only the steps after it are
/// planned and checked.
fn check_inputs(
    models: &[ModeModel],
    problem: &PlanningProblem,
    observed_start: bool,
) -> Result<usize, PlanError> {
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
    for (i, o) in problem.obstacles.iter().enumerate().filter(|_| !observed_start) {
        if o.contains_state(&problem.initial) {
            return Err(PlanError::Invalid(format!(
                "obstacles[{i}] contains the initial state"
            )));
        }
    }
    Ok(k)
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
