//! Segmentation settings.
use super::SegmentError;

/// The segmentation algorithm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Method {
    /// Greedy top-down splitting, the paper's method (Keogh et al.):
    /// `O(K T k)`, not always optimal.
    TopDown,
    /// Greedy bottom-up merging from segments of the minimum length:
    /// `O(T² + T k)`, not always optimal.
    BottomUp,
    /// Exact minimum total error for each number of segments, by dynamic
    /// programming: `O(K T² k)`.
    #[default]
    Optimal,
}

/// How the (shared) number of segments is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub enum SegmentCount {
    /// Exactly this many segments in every demo (at least 1).
    Fixed(usize),
    /// The smallest number of segments (at most
    /// [`SegmentSettings::max_segments`]) for which every demo's
    /// root-mean-square residual, `sqrt(E / (T · k))` in normalised units
    /// (`k` counting the features that vary, see
    /// [`super::FeatureScales::active`]), is at most this value. For `Method::TopDown` this is the paper's
    /// stopping rule; taking the largest count over the demos makes the
    /// count shared.
    Threshold(f64),
    /// Chosen by the penalised criterion of [`super::choose_count`]
    /// (BIC-like), summed over the demos, up to
    /// [`SegmentSettings::max_segments`].
    #[default]
    Auto,
}

/// What each segment's lines are drawn against.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[non_exhaustive]
pub enum Abscissa {
    /// The length of the path travelled so far (the sum of the scaled
    /// features' step lengths): a straight motion is one line whatever its
    /// speed profile, so a phase that speeds up and slows down (a robot
    /// under a real controller) stays one segment; segments break where the
    /// direction of motion changes. The default.
    #[default]
    Path,
    /// Time (the step index): the paper's piecewise-linear fit, which also
    /// breaks where a motion only changes speed.
    Time,
}

/// How features are scaled before fitting.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[non_exhaustive]
pub enum Normalisation {
    /// Divide each feature by its range (max − min) over all demos, with
    /// the range floored at `min_scale_ratio` times the largest feature
    /// range so that a constant feature with numerical jitter is not blown
    /// up to full scale. See [`super::feature_scales`].
    #[default]
    Range,
    /// Use the features as they are.
    None,
}

/// Settings of [`super::segment_set`]. Construct with `Default` and
/// override fields; [`SegmentSettings::validate`] checks them.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentSettings {
    /// The algorithm (default: [`Method::Optimal`]).
    pub method: Method,
    /// How the number of segments is chosen (default: [`SegmentCount::Auto`]).
    pub count: SegmentCount,
    /// Minimum number of steps per segment, at least 2 (default 2): a line
    /// through one point fits anything.
    pub min_len: usize,
    /// Largest number of segments considered by `Threshold` and `Auto` (default 12).
    pub max_segments: usize,
    /// Multiplier of the BIC penalty in `Auto` (default 1.0; larger gives fewer segments).
    pub penalty: f64,
    /// What the lines are drawn against (default: [`Abscissa::Path`]).
    pub abscissa: Abscissa,
    /// Feature scaling (default: [`Normalisation::Range`]).
    pub normalisation: Normalisation,
    /// Floor of a feature's scale relative to the largest feature range
    /// under [`Normalisation::Range`] (default 1e-3).
    pub min_scale_ratio: f64,
    /// After a greedy method, move each switch time to its best position
    /// between its neighbours until none moves (default true; never raises
    /// the error). Without it `TopDown` is exactly Keogh's algorithm.
    pub refine: bool,
    /// Whether each demo's last row is fitted (default false: it is left
    /// out of the fits and the feature scales but still belongs to the last
    /// segment, because with forward velocities it begins no step and its
    /// velocities are placeholders; see the [module docs](super)).
    pub fit_last_row: bool,
}

impl Default for SegmentSettings {
    fn default() -> Self {
        SegmentSettings {
            method: Method::Optimal,
            count: SegmentCount::Auto,
            min_len: 2,
            max_segments: 12,
            penalty: 1.0,
            abscissa: Abscissa::Path,
            normalisation: Normalisation::Range,
            min_scale_ratio: 1e-3,
            refine: true,
            fit_last_row: false,
        }
    }
}

impl SegmentSettings {
    /// Checks every setting; the error names the first bad one.
    pub fn validate(&self) -> Result<(), SegmentError> {
        let bad = |field, reason: &str| {
            Err(SegmentError::InvalidSettings {
                field,
                reason: reason.to_string(),
            })
        };
        if self.min_len < 2 {
            return bad(
                "min_len",
                "must be at least 2 (a line through one point is meaningless)",
            );
        }
        if self.max_segments < 1 {
            return bad("max_segments", "must be at least 1");
        }
        if !(self.penalty.is_finite() && self.penalty > 0.0) {
            return bad("penalty", "must be positive and finite");
        }
        if !(self.min_scale_ratio.is_finite() && self.min_scale_ratio > 0.0 && self.min_scale_ratio <= 1.0) {
            return bad("min_scale_ratio", "must be in (0, 1]");
        }
        match self.count {
            SegmentCount::Fixed(0) => bad("count", "the number of segments must be at least 1"),
            SegmentCount::Threshold(e) if !(e.is_finite() && e >= 0.0) => {
                bad("count", "the threshold must be finite and non-negative")
            }
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_values_are_named() {
        assert!(SegmentSettings::default().validate().is_ok());
        let check = |s: SegmentSettings, field: &str| {
            let e = s.validate().unwrap_err().to_string();
            assert!(e.contains(&format!("`{field}`")), "{e}");
        };
        check(
            SegmentSettings {
                min_len: 1,
                ..Default::default()
            },
            "min_len",
        );
        check(
            SegmentSettings {
                max_segments: 0,
                ..Default::default()
            },
            "max_segments",
        );
        check(
            SegmentSettings {
                penalty: f64::NAN,
                ..Default::default()
            },
            "penalty",
        );
        check(
            SegmentSettings {
                min_scale_ratio: 0.0,
                ..Default::default()
            },
            "min_scale_ratio",
        );
        check(
            SegmentSettings {
                count: SegmentCount::Fixed(0),
                ..Default::default()
            },
            "count",
        );
        check(
            SegmentSettings {
                count: SegmentCount::Threshold(-1.0),
                ..Default::default()
            },
            "count",
        );
    }
}
