//! The learned model: modes with their constraint matrices, fixed
//! constraints, the training mode sequence; saved as `modeplan.model/1`.
use std::collections::HashMap;

use serde::{Deserialize, Serialize};

use crate::task::CostSpec;
use crate::task::FormatError;

/// Format tag of a model file.
pub const MODEL_FORMAT: &str = "modeplan.model/1";

/// The constraints of one mode (or one fixed constraint set):
/// `W [x_t; x_{t+1}] = 0`, `W` with `2k` columns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeConstraints {
    /// Name (`m0`, `continuity`, ...).
    pub name: String,
    /// Rows of `2k` numbers: weights on `x_t` then `x_{t+1}`.
    #[serde(rename = "W")]
    pub w: Vec<Vec<f64>>,
    /// Singular values of the mode's stacked scaled pairs (ascending), when learned from data.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub spectrum: Option<Vec<f64>>,
    /// Rows that hold on the mode's last step pair when another mode
    /// follows (the pair into the switch step), in place of `W`; `None`:
    /// `W` holds there too. A state that carries its controls (velocities,
    /// a grasp flag) already shows the next mode's at the switch step, so
    /// that pair obeys only part of the mode's relations.
    #[serde(default, rename = "W_boundary", skip_serializing_if = "Option::is_none")]
    pub boundary: Option<Vec<Vec<f64>>>,
    /// The share of a demonstration the mode lasted (mean over the
    /// training demonstrations, in `(0, 1]`), when learned from data; the
    /// planner's [`crate::plan::SegmentLengths::Demonstrated`] sizes
    /// segments by it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration: Option<f64>,
}

/// How a model was trained.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingInfo {
    /// Number of demonstrations.
    pub demos: usize,
    /// Epochs run.
    pub epochs: usize,
    /// Loss of the returned (best) model.
    pub final_loss: f64,
    /// Seed.
    pub seed: u64,
    /// The initialiser (absent in files that do not say).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub init: Option<super::Init>,
    /// Loss per epoch.
    #[serde(default)]
    pub loss_curve: Vec<f64>,
}

/// A mode-based planning model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeModel {
    /// Always [`MODEL_FORMAT`].
    pub format: String,
    /// Feature names (`k` of them).
    pub features: Vec<String>,
    /// The modes.
    pub modes: Vec<ModeConstraints>,
    /// Constraints that hold at every step.
    #[serde(default)]
    pub fixed: Vec<ModeConstraints>,
    /// The order of modes seen in training.
    pub mode_sequence: Vec<usize>,
    /// The trajectory cost (copied from the demonstrations).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cost: Option<CostSpec>,
    /// Per-feature scales (RMS over the training states), used by the
    /// smoothness regulariser at planning time.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scales: Option<Vec<f64>>,
    /// Weight of the acceleration term added to the cost in every
    /// trajectory QP of the model (`crate::traj::add_acceleration`), fitted
    /// to the demonstrations; absent: 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub acceleration: Option<f64>,
    /// Training record.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub training: Option<TrainingInfo>,
}

fn err(field: String, reason: impl Into<String>) -> FormatError {
    FormatError::invalid(field, reason)
}

impl ModeModel {
    /// A hand-written model: named modes of rows (`2k` numbers each), the
    /// training sequence `0, 1, ...`, no fixed constraints, the given cost;
    /// no scales, spectra, boundary rows or durations. Check it with
    /// [`ModeModel::validate`].
    pub fn from_rows(
        features: Vec<String>,
        modes: Vec<(String, Vec<Vec<f64>>)>,
        cost: Option<CostSpec>,
    ) -> ModeModel {
        let n = modes.len();
        ModeModel {
            format: MODEL_FORMAT.to_string(),
            features,
            modes: modes
                .into_iter()
                .map(|(name, w)| ModeConstraints {
                    name,
                    w,
                    spectrum: None,
                    boundary: None,
                    duration: None,
                })
                .collect(),
            fixed: Vec::new(),
            mode_sequence: (0..n).collect(),
            cost,
            scales: None,
            acceleration: None,
            training: None,
        }
    }

    /// Number of features `k`.
    pub fn k(&self) -> usize {
        self.features.len()
    }

    /// Checks every field (see FORMATS.md).
    pub fn validate(&self) -> Result<(), FormatError> {
        if self.format != MODEL_FORMAT {
            return Err(err(
                "format".into(),
                format!("expected \"{MODEL_FORMAT}\", got \"{}\"", self.format),
            ));
        }
        let k = self.features.len();
        if k == 0 {
            return Err(err("features".into(), "must not be empty"));
        }
        if self.modes.is_empty() {
            return Err(err("modes".into(), "a model needs at least one mode"));
        }
        for (i, m) in self.modes.iter().enumerate() {
            if let Some(d) = m.duration {
                if !(d.is_finite() && d > 0.0 && d <= 1.0) {
                    return Err(err(
                        format!("modes[{i}].duration"),
                        format!("must be in (0, 1], got {d}"),
                    ));
                }
            }
        }
        for (list, name) in [(&self.modes, "modes"), (&self.fixed, "fixed")] {
            for (i, m) in list.iter().enumerate() {
                for (rows, field) in [(Some(&m.w), "W"), (m.boundary.as_ref(), "W_boundary")] {
                    let Some(rows) = rows else { continue };
                    let mut seen: HashMap<Vec<u64>, usize> = HashMap::new();
                    for (r, row) in rows.iter().enumerate() {
                        let f = format!("{name}[{i}].{field}[{r}]");
                        if row.len() != 2 * k {
                            return Err(err(
                                f,
                                format!("expected {} numbers (2k), got {}", 2 * k, row.len()),
                            ));
                        }
                        if row.iter().any(|v| !v.is_finite()) {
                            return Err(err(f, "non-finite number"));
                        }
                        if row.iter().all(|&v| v == 0.0) {
                            return Err(err(f, "an all-zero row constrains nothing"));
                        }
                        // Bit patterns (with -0 as +0) find exact duplicates in O(rows).
                        let bits = row.iter().map(|&v| (v + 0.0).to_bits()).collect();
                        if let Some(j) = seen.insert(bits, r) {
                            return Err(err(f, format!("duplicates row {j}")));
                        }
                    }
                }
            }
        }
        for (i, &m) in self.mode_sequence.iter().enumerate() {
            if m >= self.modes.len() {
                return Err(err(
                    format!("mode_sequence[{i}]"),
                    format!("mode {m} does not exist ({} modes)", self.modes.len()),
                ));
            }
        }
        if let Some(s) = &self.scales {
            if s.len() != k || s.iter().any(|v| !(v.is_finite() && *v > 0.0)) {
                return Err(err(
                    "scales".into(),
                    format!("expected {k} finite positive numbers"),
                ));
            }
        }
        if let Some(a) = self.acceleration {
            // A negative weight would make the trajectory cost non-convex.
            if !(a.is_finite() && a >= 0.0) {
                return Err(err(
                    "acceleration".into(),
                    format!("must be finite and >= 0, got {a}"),
                ));
            }
        }
        if let Some(c) = &self.cost {
            for &i in c.squared.iter().chain(&c.differences) {
                if i >= k {
                    return Err(err("cost".into(), format!("feature {i} out of range (k = {k})")));
                }
            }
        }
        Ok(())
    }
}
