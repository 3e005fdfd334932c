//! Training: the data-driven (or random) start, the row counts, then
//! gradient descent through the argmin ([`super::optimise`]).

use super::init::{choose_count, random_rows, spectrum};
use super::loss::Problem;
use super::model::{ModeConstraints, ModeModel, TrainingInfo, MODEL_FORMAT};
use super::select::{candidates, select_counts, Selection};
use super::settings::{Init, TrainOutcome, TrainSettings};
use super::LearnError;
use crate::task::{Demo, DemoSet};
use crate::traj::{segments_from_switches, Segment};

/// RMS of each feature over all states (1 where a feature is identically 0).
pub(crate) fn feature_scales(demos: &[Demo], k: usize) -> Vec<f64> {
    let mut s = vec![0.0; k];
    let mut n = 0usize;
    for d in demos {
        for row in &d.states {
            for (a, v) in s.iter_mut().zip(row) {
                *a += v * v;
            }
            n += 1;
        }
    }
    s.iter()
        .map(|&a| {
            if a > 0.0 {
                (a / n.max(1) as f64).sqrt()
            } else {
                1.0
            }
        })
        .collect()
}

pub(super) fn unscale(w_s: &[Vec<f64>], scales: &[f64]) -> Vec<Vec<f64>> {
    let k = scales.len();
    w_s.iter()
        .map(|r| r.iter().enumerate().map(|(j, v)| v / scales[j % k]).collect())
        .collect()
}

fn scale_rows(w: &[Vec<f64>], scales: &[f64]) -> Vec<Vec<f64>> {
    let k = scales.len();
    w.iter()
        .map(|r| r.iter().enumerate().map(|(j, v)| v * scales[j % k]).collect())
        .collect()
}

fn normalise(w: &mut [Vec<f64>]) {
    for r in w {
        let n = crate::linalg::small::norm(r);
        if n > 0.0 {
            r.iter_mut().for_each(|v| *v /= n);
        }
    }
}

/// For each group of features the task is unchanged by shifting together,
/// the normal its rows must be orthogonal to in the space scaled by
/// `scales` (a shift by `delta` in raw units is `delta / scale` there).
fn invariance_normals(groups: &[Vec<usize>], scales: &[f64]) -> Vec<Vec<f64>> {
    let k = scales.len();
    groups
        .iter()
        .map(|group| {
            let mut d = vec![0.0; 2 * k];
            for &i in group {
                d[i] = 1.0 / scales[i];
                d[k + i] = 1.0 / scales[i];
            }
            d
        })
        .collect()
}

fn check_demos(set: &DemoSet) -> Result<usize, LearnError> {
    set.validate().map_err(|e| LearnError::Invalid(e.to_string()))?;
    let mut m = None;
    for (i, d) in set.demos.iter().enumerate() {
        let s = d.switch_times.as_ref().ok_or_else(|| {
            LearnError::Invalid(format!(
                "demos[{i}] has no switch_times: segment the demonstrations first"
            ))
        })?;
        match m {
            None => m = Some(s.len() + 1),
            Some(mm) if mm != s.len() + 1 => {
                return Err(LearnError::Invalid(format!(
                "demos[{i}] has {} modes, demos[0] has {mm}: all demonstrations must share the mode sequence",
                s.len() + 1
            )))
            }
            _ => {}
        }
    }
    m.ok_or_else(|| LearnError::Invalid("no demonstrations".into()))
}

/// Learns one mode per segment of the (shared) mode sequence.
pub fn train(set: &DemoSet, settings: &TrainSettings) -> Result<TrainOutcome, LearnError> {
    let m = check_demos(set)?;
    let k = set.features.len();
    settings.validate_for(k)?;
    for (i, f) in settings.fixed.iter().enumerate() {
        if f.w
            .iter()
            .any(|r| r.len() != 2 * k || r.iter().any(|v| !v.is_finite()))
        {
            return Err(LearnError::Invalid(format!(
                "fixed[{i}]: rows must have 2k = {} finite numbers",
                2 * k
            )));
        }
    }
    if !(0.0..1.0).contains(&settings.scale_floor) {
        return Err(LearnError::Invalid(format!(
            "scale_floor must be in [0, 1), got {}",
            settings.scale_floor
        )));
    }
    let mut scales = feature_scales(&set.demos, k);
    let floor = settings.scale_floor * scales.iter().fold(0.0f64, |m, &v| m.max(v));
    scales.iter_mut().for_each(|v| *v = v.max(floor));
    let segs: Vec<Vec<Segment>> = set
        .demos
        .iter()
        .map(|d| {
            let st = d.switch_times.clone().unwrap_or_default();
            segments_from_switches(d.states.len(), &st)
                .into_iter()
                .enumerate()
                .map(|(j, pairs)| Segment { mode: j, pairs })
                .collect()
        })
        .collect();
    // Each mode's mean share of its demonstrations' step pairs.
    let durations: Vec<Option<f64>> = (0..m)
        .map(|j| {
            let shares: Vec<f64> = set
                .demos
                .iter()
                .zip(&segs)
                .filter(|(d, _)| d.states.len() > 1)
                .map(|(d, sg)| sg[j].pairs.len() as f64 / (d.states.len() - 1) as f64)
                .collect();
            let mean = shares.iter().sum::<f64>() / shares.len().max(1) as f64;
            (mean > 0.0 && mean.is_finite()).then_some(mean)
        })
        .collect();
    let fixed: Vec<Vec<Vec<f64>>> = settings.fixed.iter().map(|f| f.w.clone()).collect();
    let mut fixed_scaled: Vec<Vec<f64>> = fixed.iter().flat_map(|w| scale_rows(w, &scales)).collect();
    // Invariances: shifting a group of features together (a gripper and a
    // block along x) must not change any learned relation, so the shift
    // directions are kept out of the candidates, as the fixed rows are.
    let held_out = settings.selection == Selection::HeldOut
        && settings.constraints_per_mode.is_none()
        && settings.init == Init::DataDriven;
    let sparse = settings.null_rule == super::init::NullRule::Noise
        && settings.constraints_per_mode.is_none()
        && settings.init == Init::DataDriven
        && !held_out;
    let sigma = super::sparse::noise_sigmas(&set.demos, &segs, &scales);
    let actuated = super::sparse::actuated(&set.features, &set.cost);
    let mut invariances = settings.invariances.clone();
    let axes = if settings.translation_invariance {
        crate::task::features::axis_groups(&set.features)
    } else if sparse {
        // Sparse relations keep to the axes along which the scenes differ.
        super::sparse::scene_axes(&set.demos, &set.features, &actuated, &sigma, &scales)
    } else {
        Vec::new()
    };
    for g in axes {
        if !invariances.contains(&g) {
            invariances.push(g);
        }
    }
    for (g, group) in invariances.iter().enumerate() {
        if group.is_empty() || group.iter().any(|&i| i >= k) {
            return Err(LearnError::Invalid(format!(
                "invariances[{g}]: needs at least one feature index, each below k = {k}"
            )));
        }
    }
    let normals = invariance_normals(&invariances, &scales);
    fixed_scaled.extend(normals.iter().cloned());
    // Initial constraints per mode, in scaled space.
    let kinds = sparse.then(|| super::sparse::kinds(&set.demos, &set.features, &sigma, &scales));
    let kinematics = crate::task::features::position_velocity_pairs(&set.features);
    let rules = super::sparse::Rules {
        actuated: &actuated,
        normals: &normals,
        kinds: kinds.as_deref(),
        kinematics: &kinematics,
    };
    let mut w_s: Vec<Vec<Vec<f64>>> = Vec::with_capacity(m);
    let mut boundary: Vec<Option<Vec<Vec<f64>>>> = Vec::with_capacity(m);
    let mut spectra = Vec::with_capacity(m);
    #[allow(clippy::needless_range_loop)]
    for j in 0..m {
        // Sparse relations are tested at the median of a mode's pairs, so
        // the few pairs a segmentation puts across a switch do not decide
        // them, and they hold at a mode's last pair too: a boundary
        // relaxation would leave the switching state free to the planner
        // (a block moved to the gripper in one step).
        let with_boundary = settings.boundary_rows && j + 1 < m && !held_out && !sparse;
        let mut pairs = Vec::new();
        let mut last_pairs = Vec::new();
        let mut paths = Vec::new();
        for (d, demo) in set.demos.iter().enumerate() {
            let range = segs[d][j].pairs.clone();
            let scaled =
                |t: usize| -> Vec<f64> { demo.states[t].iter().zip(&scales).map(|(v, s)| v / s).collect() };
            // Sparse relations are tested on the mode's path too (every
            // pair holds them: no boundary rows), without its first and
            // last pair, which a segmentation may put a step off.
            if sparse {
                let (a, b) = if range.end >= range.start + 4 {
                    (range.start + 1, range.end - 1)
                } else {
                    (range.start, range.end)
                };
                paths.push((a..=b).map(scaled).collect::<Vec<_>>());
            }
            for t in range.clone() {
                let mut row = scaled(t);
                row.extend(scaled(t + 1));
                if with_boundary && t + 1 == range.end {
                    last_pairs.push(row);
                } else {
                    pairs.push(row);
                }
            }
        }
        // A mode with fewer pairs than the 2k coefficients of a row cannot
        // identify any: it keeps the fixed rows only (unless a count is given).
        let few = pairs.len() + last_pairs.len() < 2 * k && !held_out && !sparse;
        let with_boundary = with_boundary && !few;
        let candidates = sparse.then(|| super::sparse::candidates(&pairs, &sigma, &rules));
        let data = super::sparse::ModeData {
            pairs: &pairs,
            paths: &paths,
        };
        let sparse_rows = candidates
            .as_ref()
            .map(|c| super::sparse::select(c, &data, &fixed_scaled, &sigma, &rules));
        boundary.push(if with_boundary {
            let all: Vec<Vec<f64>> = pairs.iter().chain(&last_pairs).cloned().collect();
            let (s, v) = spectrum(&all, &fixed_scaled, 2 * k);
            let c = choose_count(&s, fixed_scaled.len(), settings.null_rule).min(2 * k);
            Some(unscale(&v[..c], &scales))
        } else {
            None
        });
        if few {
            // Every pair, the last one included, is the mode's data.
            pairs.append(&mut last_pairs);
        }
        let (s, v) = spectrum(&pairs, &fixed_scaled, 2 * k);
        // An explicit count above 2k was refused by `validate_for`.
        let c = match settings.constraints_per_mode {
            Some(c) => c,
            None if few => 0,
            None => choose_count(&s, fixed_scaled.len(), settings.null_rule),
        }
        .min(2 * k);
        let rows = match (sparse_rows, settings.init) {
            (Some(rows), _) => rows,
            (None, Init::DataDriven) => v[..c].to_vec(),
            (None, Init::Random) => random_rows(c, 2 * k, settings.seed.wrapping_add(j as u64)),
        };
        w_s.push(rows);
        spectra.push(s[..2 * k - fixed_scaled.len().min(2 * k)].to_vec());
    }
    let mut prob = Problem {
        demos: &set.demos,
        segs,
        set,
        scales: scales.clone(),
        fixed,
        reg: settings.regularization,
        weight: settings.constraint_weight,
        acceleration: settings.acceleration.unwrap_or(0.0),
        boundary: boundary.clone(),
    };
    let unscaled =
        |w_s: &[Vec<Vec<f64>>]| -> Vec<Vec<Vec<f64>>> { w_s.iter().map(|w| unscale(w, &scales)).collect() };
    let mut selection = None;
    if held_out {
        let report = select_counts(&prob, m, &fixed_scaled)?;
        let all = candidates(&prob, m, &fixed_scaled, |_| true);
        w_s = all
            .into_iter()
            .zip(&report.counts)
            .map(|(c, &n)| c.into_iter().take(n).collect())
            .collect();
        selection = Some(report);
    } else if settings.constraints_per_mode.is_none() && settings.init == Init::DataDriven {
        // With the counts read off the spectra (or the sparse relations),
        // the model must at least reproduce its own demonstrations: while a
        // training QP is infeasible, drop the least certain row (the last:
        // largest singular value, or largest support and residual) of the
        // mode with the most rows.
        while let Err(LearnError::Infeasible { .. }) = prob.total(&unscaled(&w_s), false) {
            let Some(j) = (0..m)
                .filter(|&j| w_s[j].len() > 1)
                .max_by_key(|&j| (w_s[j].len(), j))
            else {
                break;
            };
            w_s[j].pop();
        }
    }

    if settings.plan_compatible
        && !held_out
        && settings.constraints_per_mode.is_none()
        && settings.init == Init::DataDriven
    {
        let ctx = super::compat::Replanning::new(&prob, &scales, &sigma, &durations, settings);
        super::compat::drop_timing_rows(&ctx, &mut w_s)?;
    }

    let acceleration = match settings.acceleration {
        Some(_) => None,
        None => {
            let fit = super::accel::fit_acceleration(&prob, &unscaled(&w_s))?;
            prob.acceleration = fit.weight;
            Some(fit)
        }
    };
    // The starting loss (a start whose training QPs are infeasible is an
    // error), then L-BFGS through the argmin ([`super::optimise`]).
    let (start_loss, ..) = prob.total(&unscaled(&w_s), false)?;
    let start = super::optimise::Start {
        prob: &prob,
        frozen: prob.exact_rows(&unscaled(&w_s)),
        rows: w_s,
        loss: start_loss,
    };
    let start_rows = start.rows.clone();
    let descent = super::optimise::descend(start, settings, progress_bar(settings))?;
    let curve = descent.curve;
    let uncertified_gradients = descent.uncertified;
    let mut best = (descent.loss, descent.rows);
    // The descent lowers the demonstrations' loss, also by bending a
    // relation to their time law (a carried block moving at 0.96 of the
    // gripper's speed); rows the planner cannot re-plan the demonstrations
    // with are no model. A descent whose rows break what the starting rows
    // met is undone (TrainOutcome::rejected_loss says so).
    let mut rejected_loss = None;
    let ctx = super::compat::Replanning::new(&prob, &scales, &sigma, &durations, settings);
    if settings.plan_compatible
        && settings.init == Init::DataDriven
        && best.1 != start_rows
        && super::compat::replans_demonstrations(&ctx, &start_rows)?
        && !super::compat::replans_demonstrations(&ctx, &best.1)?
    {
        rejected_loss = Some(best.0);
        best = (start_loss, start_rows);
    }
    let final_w = unscaled(&best.1);
    let model = ModeModel {
        format: MODEL_FORMAT.to_string(),
        features: set.features.clone(),
        modes: final_w
            .into_iter()
            .zip(spectra)
            .enumerate()
            .map(|(j, (w, s))| {
                let mut w = w;
                normalise(&mut w);
                ModeConstraints {
                    name: format!("m{j}"),
                    w,
                    spectrum: Some(s),
                    boundary: boundary[j].clone().map(|mut b| {
                        normalise(&mut b);
                        b
                    }),
                    duration: durations[j],
                }
            })
            .collect(),
        fixed: settings.fixed.clone(),
        mode_sequence: (0..m).collect(),
        cost: Some(set.cost.clone()),
        scales: Some(scales.clone()),
        acceleration: (prob.acceleration > 0.0).then_some(prob.acceleration),
        training: Some(TrainingInfo {
            demos: set.demos.len(),
            epochs: curve.len().saturating_sub(1),
            final_loss: best.0,
            seed: settings.seed,
            init: Some(settings.init),
            loss_curve: curve.clone(),
        }),
    };
    Ok(TrainOutcome {
        model,
        loss_curve: curve,
        selection,
        acceleration,
        rejected_loss,
        uncertified_gradients,
    })
}

fn progress_bar(settings: &TrainSettings) -> Option<indicatif::ProgressBar> {
    use std::io::IsTerminal;
    if !settings.progress || !std::io::stderr().is_terminal() {
        return None;
    }
    let b = indicatif::ProgressBar::new(settings.epochs as u64 + 1);
    if let Ok(style) = indicatif::ProgressStyle::with_template("training {bar:30} {pos}/{len} {msg}") {
        b.set_style(style);
    }
    Some(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two demos of 12 steps, 3 features, two modes switching at step 6.
    fn set() -> DemoSet {
        let demo = |a: f64| {
            let states: Vec<Vec<f64>> = (0..12)
                .map(|t| {
                    let t = t as f64;
                    vec![a * t + 0.1 * t * t, 0.3 - 0.02 * t * a, (0.4 * t).sin() + a]
                })
                .collect();
            let last = states[11].clone();
            serde_json::json!({"states": states, "switch_times": [6],
                "goals": [{"features": [0, 2], "t": -1, "value": [last[0], last[2]]}]})
        };
        let j = serde_json::json!({"format": "modeplan.demos/1", "task": "t", "features": ["a", "b", "c"],
            "dt": 0.1, "cost": {"differences": [0, 1, 2]}, "demos": [demo(0.5), demo(-0.3)]});
        DemoSet::from_json(&j.to_string()).unwrap()
    }

    /// The training problem of `set` on `segs`, no fixed or boundary rows.
    fn problem(
        set: &DemoSet,
        segs: Vec<Vec<Segment>>,
        weight: Option<f64>,
        acceleration: f64,
    ) -> Problem<'_> {
        Problem {
            demos: &set.demos,
            segs,
            set,
            scales: feature_scales(&set.demos, set.features.len()),
            fixed: Vec::new(),
            reg: 1e-3,
            weight,
            acceleration,
            boundary: Vec::new(),
        }
    }

    fn check_gradient(weight: Option<f64>, acceleration: f64) {
        let set = set();
        let k = 3;
        let segs: Vec<Vec<Segment>> = set
            .demos
            .iter()
            .map(|d| {
                segments_from_switches(d.states.len(), d.switch_times.as_deref().unwrap())
                    .into_iter()
                    .enumerate()
                    .map(|(j, pairs)| Segment { mode: j, pairs })
                    .collect()
            })
            .collect();
        let prob = problem(&set, segs, weight, acceleration);
        let mut modes = vec![random_rows(2, 2 * k, 3), random_rows(1, 2 * k, 4)];
        let (_, g, uncertified) = prob.total(&modes, true).unwrap();
        assert_eq!(uncertified, 0, "{weight:?}: every gradient certified");
        let h = 1e-6;
        let mut worst = 0.0f64;
        for m in 0..modes.len() {
            for c in 0..modes[m].len() {
                for j in 0..2 * k {
                    let v = modes[m][c][j];
                    modes[m][c][j] = v + h;
                    let lp = prob.total(&modes, false).unwrap().0;
                    modes[m][c][j] = v - h;
                    let lm = prob.total(&modes, false).unwrap().0;
                    modes[m][c][j] = v;
                    let fd = (lp - lm) / (2.0 * h);
                    let err = (fd - g[m][c][j]).abs() / (1.0 + fd.abs());
                    worst = worst.max(err);
                }
            }
        }
        assert!(worst < 1e-6, "{weight:?}: worst relative error {worst:e}");
    }

    #[test]
    fn a_mode_too_short_to_identify_a_row_keeps_the_fixed_rows_only() {
        // Mode 1 has 1 step pair per demonstration: 2 < 2k = 6. Feature
        // `b` rests (exactly: the data have no noise), which mode 0 has
        // the pairs to learn.
        let mut few = set();
        few.demos.iter_mut().for_each(|d| {
            d.switch_times = Some(vec![10]);
            d.states.iter_mut().for_each(|s| s[1] = 0.3);
        });
        let o = train(&few, &TrainSettings::default()).unwrap();
        assert!(!o.model.modes[0].w.is_empty());
        assert!(o.model.modes[1].w.is_empty(), "{:?}", o.model.modes[1].w);
        // A count that is asked for is kept.
        let one = TrainSettings {
            constraints_per_mode: Some(1),
            ..TrainSettings::default()
        };
        assert_eq!(train(&few, &one).unwrap().model.modes[1].w.len(), 1);
    }

    #[test]
    fn lbfgs_lowers_the_training_loss_and_keeps_the_best_iterate() {
        let settings = TrainSettings {
            optimiser: super::super::Optimiser::Lbfgs,
            constraints_per_mode: Some(2),
            epochs: 30,
            // The descent alone (a fitted acceleration term already lowers
            // this set's starting loss).
            acceleration: Some(0.0),
            ..TrainSettings::default()
        };
        let o = train(&set(), &settings).unwrap();
        let c = &o.loss_curve;
        assert!(c.len() > 2, "{c:?}");
        // Every accepted iterate lowers the loss (Armijo), but perhaps the last.
        assert!(c[..c.len() - 1].windows(2).all(|w| w[1] < w[0]), "{c:?}");
        let best = c.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(best < 0.5 * c[0], "{c:?}");
        assert_eq!(o.model.training.as_ref().unwrap().final_loss, best);
        // Deterministic.
        assert_eq!(train(&set(), &settings).unwrap().model, o.model);
    }

    #[test]
    fn the_acceleration_weight_is_fitted_to_the_demonstrations() {
        // Features quadratic in time: the cheapest motion with some
        // acceleration cost is closer to them than one constant velocity.
        let two = TrainSettings {
            constraints_per_mode: Some(2),
            epochs: 0,
            ..TrainSettings::default()
        };
        let fitted = train(&set(), &two).unwrap();
        let fit = fitted.acceleration.unwrap();
        assert!(fit.weight > 0.0, "{fit:?}");
        let at =
            |w: f64| fit.losses[super::super::accel::WEIGHTS.iter().position(|&x| x == w).unwrap()].unwrap();
        assert!(at(fit.weight) < at(0.0), "{fit:?}");
        assert_eq!(fitted.model.acceleration, Some(fit.weight));
        // Straight lines at constant velocity keep 0 (and no field).
        let mut lines = set();
        for d in lines.demos.iter_mut() {
            let a = d.states[1][0] - d.states[0][0];
            for (t, row) in d.states.iter_mut().enumerate() {
                *row = vec![a * t as f64, 0.3 - 0.02 * t as f64, 1.0 + 0.05 * a * t as f64];
            }
            let last = d.states.last().unwrap().clone();
            if let crate::task::Goal::Point { value, .. } = &mut d.goals[0] {
                *value = vec![last[0], last[2]];
            }
        }
        let o = train(&lines, &two).unwrap();
        assert_eq!(
            o.acceleration.as_ref().unwrap().weight,
            0.0,
            "{:?}",
            o.acceleration
        );
        assert_eq!(o.model.acceleration, None);
        // A given weight is used as it is.
        let given = TrainSettings {
            acceleration: Some(2.0),
            ..two.clone()
        };
        let o = train(&set(), &given).unwrap();
        assert!(o.acceleration.is_none());
        assert_eq!(o.model.acceleration, Some(2.0));
    }

    #[test]
    fn exact_rows_are_the_ones_the_demonstrations_hold_to_rounding() {
        // Feature b held at 2 in every demonstration: "b stays" is exact;
        // "a stays" is not, nor is "b stays" bent by 1e-7 towards it.
        let mut set = set();
        for d in &mut set.demos {
            d.states.iter_mut().for_each(|r| r[1] = 2.0);
        }
        let k = 3;
        let segs: Vec<Vec<Segment>> = set
            .demos
            .iter()
            .map(|d| {
                vec![Segment {
                    mode: 0,
                    pairs: 0..d.states.len() - 1,
                }]
            })
            .collect();
        let prob = problem(&set, segs, None, 0.0);
        let stays = |i: usize, c: f64| {
            let mut r = vec![0.0; 2 * k];
            r[i] = c;
            r[k + i] = -c;
            r
        };
        let bent: Vec<f64> = stays(1, 3.0)
            .iter()
            .zip(stays(0, 1e-7))
            .map(|(a, b)| a + b)
            .collect();
        let exact = prob.exact_rows(&[vec![stays(1, 3.0), stays(0, 1.0), bent]]);
        assert_eq!(exact, vec![vec![true, false, false]]);
    }

    #[test]
    fn hard_training_gradient_matches_finite_differences() {
        check_gradient(None, 0.0);
        check_gradient(None, 3.0);
    }

    #[test]
    fn penalty_training_gradient_matches_finite_differences() {
        check_gradient(Some(10.0), 0.0);
        check_gradient(Some(10.0), 3.0);
    }
}
