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
    ctx: &Replanning<'_, '_>,
    w_s: &mut [Vec<Vec<f64>>],
) -> Result<(), LearnError> {
    while let Some((r, j, c)) = worst_replanned(ctx, w_s, 2)? {
        if r <= 1.0 {
            break;
        }
        w_s[j].remove(c);
    }
    Ok(())
}

/// What re-planning the demonstrations needs: the training problem, the
/// feature scales and noise, the modes' demonstrated shares and the
/// settings (their segment lengths and constraint weight).
pub(super) struct Replanning<'a, 'b> {
    pub(super) prob: &'a Problem<'b>,
    pub(super) scales: &'a [f64],
    pub(super) sigma: &'a [f64],
    pub(super) durations: &'a [Option<f64>],
    pub(super) settings: &'a TrainSettings,
}

impl<'a, 'b> Replanning<'a, 'b> {
    pub(super) fn new(
        prob: &'a Problem<'b>,
        scales: &'a [f64],
        sigma: &'a [f64],
        durations: &'a [Option<f64>],
        settings: &'a TrainSettings,
    ) -> Self {
        Replanning {
            prob,
            scales,
            sigma,
            durations,
            settings,
        }
    }
}

/// Whether every demonstration, solved on the planner's segments, meets
/// every row of `w_s` (scaled rows per mode, a mode's last one too) within
/// the tolerance of [`drop_timing_rows`]: the model can re-plan its own
/// demonstrations.
pub(super) fn replans_demonstrations(
    ctx: &Replanning<'_, '_>,
    w_s: &[Vec<Vec<f64>>],
) -> Result<bool, LearnError> {
    Ok(worst_replanned(ctx, w_s, 0)?.is_none_or(|(r, _, _)| r <= 1.0))
}

/// The most violated row (residual over its tolerance, mode, row) of the
/// demonstrations re-planned on the planner's segments, among modes with
/// at least `min_rows` rows.
fn worst_replanned(
    ctx: &Replanning<'_, '_>,
    w_s: &[Vec<Vec<f64>>],
    min_rows: usize,
) -> Result<Option<(f64, usize, usize)>, LearnError> {
    let Replanning {
        prob,
        scales,
        sigma,
        durations,
        settings,
    } = *ctx;
    let weight = Some(settings.constraint_weight.unwrap_or(CONSTRAINT_WEIGHT));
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
            if w_s[j].len() < min_rows {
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
    Ok(worst)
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
    Ok(qp.row_residuals(sol.x()))
}
