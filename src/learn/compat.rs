//! The plan-compatibility pass ([`TrainSettings::plan_compatible`]): rows
//! that hold only at the demonstrated durations are dropped.
use rayon::prelude::*;

use super::loss::Problem;
use super::qp::solve_equality;
use super::settings::TrainSettings;
use super::train::unscale;
use super::LearnError;
use crate::task::Demo;
use crate::traj::{Layout, Segment, TrajectoryQp, CONSTRAINT_WEIGHT};

/// The planner puts a sequence's modes on equal-length segments by default,
/// but the data-driven rows include every relation the demonstrations obey, also
/// those that only hold at the demonstrated durations (a finger closing at
/// the same rate over the same four steps in every demonstration is, with
/// a feature that is constant in the mode, an exact linear relation).
/// Such rows make every plan with other durations infeasible. So each
/// demonstration's own problem (initial state, goals) is solved on the
/// segments the planner will use (equal, or the modes' mean demonstrated
/// shares, as [`TrainSettings::segment_lengths`] says), and while some row
/// is violated by more than [`crate::traj::MODE_TOL`] the most violated row
/// (over all demonstrations) is dropped, never a mode's last one.
pub(super) fn drop_timing_rows(
    prob: &Problem<'_>,
    w_s: &mut [Vec<Vec<f64>>],
    scales: &[f64],
    sigma: &[f64],
    durations: &[Option<f64>],
    settings: &TrainSettings,
) -> Result<(), LearnError> {
    let weight = Some(settings.constraint_weight.unwrap_or(CONSTRAINT_WEIGHT));
    loop {
        let modes: Vec<Vec<Vec<f64>>> = w_s.iter().map(|w| unscale(w, scales)).collect();
        let per_demo: Vec<Result<Vec<Vec<f64>>, LearnError>> = prob
            .demos
            .par_iter()
            .map(|demo| {
                let ranges = settings
                    .segment_lengths
                    .ranges(demo.states.len(), durations)
                    .unwrap_or_else(|_| crate::traj::equal_segments(demo.states.len(), durations.len()));
                replanned_residuals(prob, demo, ranges, &modes, scales, weight)
            })
            .collect();
        let mut worst: Option<(f64, usize, usize)> = None;
        for res in per_demo {
            for (j, rows) in res?.iter().enumerate() {
                if w_s[j].len() < 2 {
                    continue;
                }
                for (c, &r) in rows.iter().enumerate() {
                    // Measured against what the noise of the demonstration's
                    // own initial state and goals explains.
                    let tol = crate::traj::MODE_TOL
                        .max(super::sparse::NOISE_FACTOR * super::sparse::predicted_noise(&w_s[j][c], sigma));
                    let r = r / tol;
                    if worst.is_none_or(|(b, _, _)| r > b) {
                        worst = Some((r, j, c));
                    }
                }
            }
        }
        match worst {
            Some((r, j, c)) if r > 1.0 => {
                w_s[j].remove(c);
            }
            _ => return Ok(()),
        }
    }
}

/// Per mode and row, the largest residual of a demonstration's problem
/// solved on the given segments of the training sequence.
fn replanned_residuals(
    prob: &Problem<'_>,
    demo: &Demo,
    ranges: Vec<std::ops::Range<usize>>,
    modes: &[Vec<Vec<f64>>],
    scales: &[f64],
    weight: Option<f64>,
) -> Result<Vec<Vec<f64>>, LearnError> {
    let t_len = demo.states.len();
    let segments: Vec<Segment> = ranges
        .into_iter()
        .enumerate()
        .map(|(mode, pairs)| Segment { mode, pairs })
        .collect();
    let layout = Layout::new(t_len, scales.len());
    let qp = TrajectoryQp::new(layout, &demo.states[0], &demo.goals, &prob.set.cost, scales)
        .with_regularization(prob.reg)
        .with_modes(modes, &segments)
        .with_fixed(&prob.fixed)
        .with_boundary(&prob.boundary)
        .with_weight(weight);
    let (p, _) = qp.build()?;
    let sol = solve_equality(&p)?;
    Ok(qp.row_residuals(&sol.z))
}
