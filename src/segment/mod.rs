//! Segmentation of demonstrations into modes.
//!
//! A demonstration is a signal of `T` steps × `k` features. Segmenting it
//! into `K` modes means choosing switch times `0 < s_1 < … < s_{K-1} < T`
//! (the first step of each mode after the first) so that every feature is
//! close to a line on every segment `[s_{i-1}, s_i)`: the total
//! least-squares error of these fits ([`SegmentCost`]) is what all the
//! methods minimise.
//!
//! **Lines along the path.** By default ([`Abscissa::Path`]) the lines are
//! drawn against the length of the path travelled so far, not against
//! time: a phase that moves in one direction is one line whatever its
//! speed profile, so a robot that ramps up and down under its controller
//! gives one segment per phase, and segments break where the direction of
//! motion in feature space changes (a gripper stops and its fingers start
//! closing; a block starts moving with it). Velocity features are left out
//! by [`segment_demos`] (they are differences of positions, and along a
//! ramp not lines in the path), and each feature's scale spans at least
//! [`NOISE_SPAN`] deviations of its estimated noise, so that a feature the
//! data holds constant up to noise does not become a random walk of unit
//! size. [`Abscissa::Time`] is the paper's piecewise-linear fit in time
//! (Keogh et al.), which also breaks where a motion only changes speed.
//! Measured on the realistic pick demonstrations of `modeplan demos`
//! (seeds 0 to 19, 5 demos each): lines along the path find the expert's
//! 5 phases with every switch within 2 steps of the expert's; lines in
//! time (seeds 0 to 4) find 3 phases, or 5 with switches 4 to 6 steps off.
//!
//! - [`Method::TopDown`]: the paper's greedy top-down splitting (Keogh et
//!   al.): repeatedly add the split that lowers the total error most.
//! - [`Method::BottomUp`]: start from segments of the minimum length and
//!   repeatedly merge the adjacent pair whose merge raises the error least.
//! - [`Method::Optimal`] (the default): the exact minimum-error segmentation
//!   for each `K` by dynamic programming, `O(K T² k)` with `O(k)` segment
//!   costs (`T = 500`, `k = 7`, `K = 5`: about 2 ms of CPU time; see
//!   `benches/segment.rs`).
//!
//! **Minimum segment length.** Every segment has at least
//! [`SegmentSettings::min_len`] steps, 2 by default and never fewer: a line
//! through a single point is meaningless (it fits anything), and a mode
//! needs at least one step pair `(x_t, x_{t+1})` for its constraints.
//!
//! **The last row.** Segments are ranges of steps: a mode's constraints
//! bind its step pairs `(x_t, x_{t+1})` for `t` in `[s_j, s_{j+1})`, and
//! each step is fitted by its first row `x_t`. Demonstrations store forward
//! velocities (`v_t = p_{t+1} - p_t`), so the velocity of the last row,
//! which begins no step, is a placeholder (0), not an observation; fitting
//! it would make every demo end with a one-row jump and buy a spurious last
//! segment. So by default each demo's last row is left out of the fits and
//! of the feature scales; it still belongs to the last segment (a last
//! segment of `min_len` rows thus fits `min_len - 1` of them). Signals
//! whose last row is a real observation lose one point of their last line;
//! [`SegmentSettings::fit_last_row`] fits it.
//!
//! **One K for a set.** All demonstrations of a task share the mode
//! sequence, so [`segment_set`] gives every demo the same number of
//! segments (each demo gets its own switch times). The number is fixed
//! ([`SegmentCount::Fixed`]), the smallest meeting an error threshold in
//! every demo ([`SegmentCount::Threshold`]) or chosen by a BIC criterion
//! summed over the demos ([`SegmentCount::Auto`], see [`choose_count`]).
//!
//! **Normalisation.** Features on different scales (metres, a finger
//! opening, a 0/1 grasp flag) are each divided by their range over the
//! whole set before fitting ([`Normalisation::Range`], see
//! [`feature_scales`]), so each spans about `[0, 1]` and none drowns the
//! others; thresholds are in these normalised units.
//!
//! ```
//! use modeplan::segment::{segment_set, Abscissa, SegmentCount, SegmentSettings};
//! // One feature going up from 0 to 5 in rows 0..6, then down from 5 again.
//! let demo: Vec<Vec<f64>> = (0..12)
//!     .map(|t| vec![if t < 6 { t as f64 } else { 11.0 - t as f64 }])
//!     .collect();
//! let in_time = SegmentSettings {
//!     count: SegmentCount::Fixed(2),
//!     abscissa: Abscissa::Time,
//!     ..Default::default()
//! };
//! let result = segment_set(&[&demo], &in_time).unwrap();
//! assert_eq!(result.switch_times, vec![vec![6]]);
//! // Along the path, rows 5 and 6 are one point, on both lines: the tie
//! // goes to the earlier switch.
//! let along = SegmentSettings { count: SegmentCount::Fixed(2), ..Default::default() };
//! assert_eq!(segment_set(&[&demo], &along).unwrap().switch_times, vec![vec![5]]);
//! ```
#![warn(missing_docs)]
mod auto;
mod bottom_up;
mod cost;
mod demos;
mod normalise;
mod optimal;
mod refine;
mod set;
mod settings;
pub mod synth;
mod top_down;

pub use auto::{choose_count, NOISE_FLOOR};
pub use bottom_up::bottom_up;
pub use cost::SegmentCost;
pub use demos::{segment_demos, segmented_features};
pub use normalise::{feature_scales, noise_level, FeatureScales, NOISE_SPAN};
pub use optimal::optimal;
pub use refine::refine;
pub use set::{segment, segment_set, SegmentPath, Segmentation};
pub use settings::{Abscissa, Method, Normalisation, SegmentCount, SegmentSettings};
pub use top_down::top_down;

/// Why a set of signals could not be segmented.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SegmentError {
    /// A setting is out of its range.
    #[error("invalid segmentation setting `{field}`: {reason}")]
    InvalidSettings {
        /// The setting.
        field: &'static str,
        /// What is wrong with it.
        reason: String,
    },
    /// No demonstrations were given.
    #[error("no demonstrations to segment")]
    NoDemos,
    /// A demonstration has no steps.
    #[error("demo {demo} has no steps")]
    Empty {
        /// Index of the demonstration.
        demo: usize,
    },
    /// A demonstration has rows without features.
    #[error("demo {demo}: rows have no features")]
    NoFeatures {
        /// Index of the demonstration.
        demo: usize,
    },
    /// A row has a different number of features than the first row of the first demo.
    #[error("demo {demo}, step {step}: expected {expected} features, got {got}")]
    Ragged {
        /// Index of the demonstration.
        demo: usize,
        /// Index of the step.
        step: usize,
        /// Number of features of the first row.
        expected: usize,
        /// Number of features of this row.
        got: usize,
    },
    /// A value is NaN or infinite.
    #[error("demo {demo}, step {step}, feature {feature}: value is not finite")]
    NotFinite {
        /// Index of the demonstration.
        demo: usize,
        /// Index of the step.
        step: usize,
        /// Index of the feature.
        feature: usize,
    },
    /// More segments were asked for than the demo's length allows.
    #[error(
        "cannot split demo {demo} ({len} steps) into {requested} segments of at least \
         {min_len} steps: at most {max} possible"
    )]
    TooManySegments {
        /// Index of the demonstration.
        demo: usize,
        /// Number of segments asked for.
        requested: usize,
        /// The largest possible number, `len / min_len`.
        max: usize,
        /// Number of steps of the demonstration.
        len: usize,
        /// The minimum segment length.
        min_len: usize,
    },
    /// Greedy top-down splitting ran out of splittable segments before `requested`.
    #[error(
        "top-down splitting of demo {demo} stopped at {reached} segments (no segment left \
         that can be split), {requested} asked for; the optimal method can reach it"
    )]
    TopDownStuck {
        /// Index of the demonstration.
        demo: usize,
        /// Number of segments asked for.
        requested: usize,
        /// Number of segments reached.
        reached: usize,
    },
    /// No number of segments up to the maximum meets the error threshold.
    #[error(
        "demo {demo}: no segmentation into at most {max_segments} segments has a residual \
         below {threshold} (best: {rms:.3e} in normalised units)"
    )]
    ThresholdNotReached {
        /// Index of the demonstration.
        demo: usize,
        /// The threshold asked for.
        threshold: f64,
        /// The smallest root-mean-square residual reached.
        rms: f64,
        /// The largest number of segments tried.
        max_segments: usize,
    },
}

/// Checks that `signal` (demo number `demo`) is non-empty, rectangular,
/// has features and is finite; returns the number of features.
pub(crate) fn check_signal(signal: &[Vec<f64>], demo: usize) -> Result<usize, SegmentError> {
    let Some(first) = signal.first() else {
        return Err(SegmentError::Empty { demo });
    };
    let k = first.len();
    if k == 0 {
        return Err(SegmentError::NoFeatures { demo });
    }
    for (step, row) in signal.iter().enumerate() {
        if row.len() != k {
            return Err(SegmentError::Ragged {
                demo,
                step,
                expected: k,
                got: row.len(),
            });
        }
        if let Some(feature) = row.iter().position(|x| !x.is_finite()) {
            return Err(SegmentError::NotFinite { demo, step, feature });
        }
    }
    Ok(k)
}
