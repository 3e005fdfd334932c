//! Gradient descent through the argmin of the trajectory QPs
//! ([`Optimiser`]): Adam (the default), or L-BFGS on argmin's executor.
//! Either way a starting row the demonstrations hold exactly
//! ([`Problem::exact_rows`]: an identity of the recording) gets no
//! gradient and stays where it is.
//!
//! # Adam
//!
//! Adam steps on the scaled rows, each row renormalised after a step; a
//! step that makes a training QP infeasible is undone and the step size
//! cut tenfold (the moments restart), until it falls below 1e-6 of
//! `learning_rate`; `patience` epochs without a relative improvement of
//! `min_improvement` stop it; the best iterate is kept.
//!
//! # L-BFGS
//!
//! L-BFGS with a backtracking (Armijo) line search over the modes' rows in
//! scaled feature space, each row used at unit norm.
//!
//! - **Parameters.** Every learned row of every mode, scaled (`w_i *
//!   scale_i`), flattened in mode order. The loss sees each row divided by
//!   its norm (a row and its multiples are the same constraint), so the
//!   gradient is projected off the row's own direction.
//! - **Loss.** [`Problem::total`]: the reconstruction error of every
//!   demonstration through its trajectory QP. A step that makes a QP
//!   infeasible costs `+inf`, which the line search backs off from.
//! - **Stopping.** `epochs` L-BFGS iterations at most; `patience`
//!   iterations without a relative improvement of `min_improvement`
//!   ([`Patient`]); argmin's own tests (gradient and cost change at
//!   machine precision); a line search that finds no decrease in
//!   [`LINE_SEARCH_STEPS`] halvings.
//! - **Result.** The best point evaluated (by the line searches included),
//!   whatever ended the run; a run also ends after an iteration that did
//!   not lower the loss. The loss curve has the starting loss, then one
//!   entry per iteration (the loss at the iterate it accepted).
use std::sync::{Arc, Mutex};

use argmin::core::observers::{Observe, ObserverMode};
use argmin::core::{
    CostFunction, Error, Executor, Gradient, IterState, LineSearch, Problem as ArgminProblem, Solver, State,
    TerminationReason, TerminationStatus, KV,
};
use argmin::solver::linesearch::condition::ArmijoCondition;
use argmin::solver::linesearch::BacktrackingLineSearch;
use argmin::solver::quasinewton::LBFGS;
use indicatif::ProgressBar;

use super::loss::Problem;
use super::settings::{Optimiser, TrainSettings};
use super::train::unscale;
use super::LearnError;

/// Halvings of the step a line search tries before it gives up.
pub(super) const LINE_SEARCH_STEPS: u64 = 30;

/// Correction pairs L-BFGS keeps.
const MEMORY: usize = 7;

/// Armijo's sufficient-decrease constant.
const ARMIJO_C: f64 = 1e-4;

type Param = Vec<f64>;
type St = IterState<Param, Param, (), (), (), f64>;
/// Rows per mode.
type Rows = Vec<Vec<Vec<f64>>>;

/// What a descent ends with.
pub(super) struct Descent {
    /// The best rows found (scaled, unit norm), per mode.
    pub(super) rows: Vec<Vec<Vec<f64>>>,
    /// Their loss.
    pub(super) loss: f64,
    /// Starting loss, then the loss of each iteration's iterate.
    pub(super) curve: Vec<f64>,
    /// Demonstration gradients the diff layer could not certify, left out
    /// of the steps they were asked for (summed over the descent).
    pub(super) uncertified: usize,
}

/// The training loss as argmin sees it.
struct Loss<'a, 'b> {
    prob: &'a Problem<'b>,
    /// Rows per mode.
    shape: Vec<usize>,
    /// Per mode and row: held where it is.
    frozen: Vec<Vec<bool>>,
    /// `2k`.
    width: usize,
    /// The best point evaluated and its loss.
    best: &'a Mutex<(f64, Param)>,
    /// The first error that is not an infeasible QP (reported as such).
    failure: &'a Mutex<Option<LearnError>>,
    /// Demonstration gradients left out, uncertified.
    uncertified: &'a Mutex<usize>,
}

impl Loss<'_, '_> {
    /// The rows of `p`, per mode, each at unit norm (scaled space).
    fn rows(&self, p: &[f64]) -> Vec<Vec<Vec<f64>>> {
        let mut at = 0;
        self.shape
            .iter()
            .map(|&n| {
                (0..n)
                    .map(|_| {
                        let r = &p[at..at + self.width];
                        at += self.width;
                        let norm = r.iter().map(|v| v * v).sum::<f64>().sqrt();
                        r.iter().map(|v| v / norm).collect()
                    })
                    .collect()
            })
            .collect()
    }

    /// Loss (and gradient w.r.t. the unscaled rows) at `p`; `None` when a
    /// training QP is infeasible there or `p` is not finite.
    fn eval(&self, p: &[f64], grad: bool) -> Result<Option<(f64, Rows)>, Error> {
        if p.iter().any(|v| !v.is_finite()) {
            return Ok(None);
        }
        let rows = self.rows(p);
        if rows.iter().flatten().flatten().any(|v| !v.is_finite()) {
            return Ok(None);
        }
        let unscaled: Vec<Vec<Vec<f64>>> = rows.iter().map(|w| unscale(w, &self.prob.scales)).collect();
        match self.prob.total(&unscaled, grad) {
            Ok((l, g, u)) if l.is_finite() => {
                *self.uncertified.lock().unwrap_or_else(|e| e.into_inner()) += u;
                let mut best = self.best.lock().unwrap_or_else(|e| e.into_inner());
                if l < best.0 {
                    *best = (l, p.to_vec());
                }
                Ok(Some((l, g)))
            }
            Ok(_) | Err(LearnError::Infeasible { .. }) => Ok(None),
            Err(e) => {
                let msg = e.to_string();
                self.failure
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .get_or_insert(e);
                Err(Error::msg(msg))
            }
        }
    }
}

impl CostFunction for Loss<'_, '_> {
    type Param = Param;
    type Output = f64;

    fn cost(&self, p: &Param) -> Result<f64, Error> {
        Ok(self.eval(p, false)?.map_or(f64::INFINITY, |(l, _)| l))
    }
}

impl Gradient for Loss<'_, '_> {
    type Param = Param;
    type Gradient = Param;

    fn gradient(&self, p: &Param) -> Result<Param, Error> {
        let Some((_, mut g)) = self.eval(p, true)? else {
            return Err(Error::msg(
                "the gradient was asked where a training QP is infeasible",
            ));
        };
        freeze(&mut g, &self.frozen);
        let k = self.width / 2;
        let scales = &self.prob.scales;
        let mut out = Vec::with_capacity(p.len());
        let mut at = 0;
        for gm in &g {
            for gr in gm {
                let r = &p[at..at + self.width];
                at += self.width;
                let norm = r.iter().map(|v| v * v).sum::<f64>().sqrt();
                // The loss saw the unscaled row u_i = (r_i / |r|) / scale_i:
                // first to the unit scaled row, then off its direction.
                let gu: Vec<f64> = gr.iter().enumerate().map(|(i, g)| g / scales[i % k]).collect();
                let along: f64 = gu.iter().zip(r).map(|(g, v)| g * v / norm).sum();
                out.extend(gu.iter().zip(r).map(|(g, v)| (g - along * v / norm) / norm));
            }
        }
        Ok(out)
    }
}

/// A line search that gives up after [`LINE_SEARCH_STEPS`] halvings.
#[derive(Clone)]
struct Bounded(BacktrackingLineSearch<Param, Param, ArmijoCondition<f64>, f64>);

impl LineSearch<Param, f64> for Bounded {
    fn search_direction(&mut self, direction: Param) {
        self.0.search_direction(direction);
    }

    fn initial_step_length(&mut self, step_length: f64) -> Result<(), Error> {
        self.0.initial_step_length(step_length)
    }
}

impl<O> Solver<O, St> for Bounded
where
    BacktrackingLineSearch<Param, Param, ArmijoCondition<f64>, f64>: Solver<O, St>,
{
    fn name(&self) -> &str {
        "bounded backtracking"
    }

    fn init(&mut self, problem: &mut ArgminProblem<O>, state: St) -> Result<(St, Option<KV>), Error> {
        self.0.init(problem, state)
    }

    fn next_iter(&mut self, problem: &mut ArgminProblem<O>, state: St) -> Result<(St, Option<KV>), Error> {
        self.0.next_iter(problem, state)
    }

    fn terminate(&mut self, state: &St) -> TerminationStatus {
        match self.0.terminate(state) {
            TerminationStatus::NotTerminated if state.get_iter() >= LINE_SEARCH_STEPS => {
                TerminationStatus::Terminated(TerminationReason::SolverExit("no decrease".into()))
            }
            s => s,
        }
    }
}

/// L-BFGS that also stops after `patience` iterations without a relative
/// improvement of `min_improvement` over the best loss so far.
struct Patient {
    inner: LBFGS<Bounded, Param, Param, f64>,
    patience: usize,
    min_improvement: f64,
    best: f64,
    since: usize,
    /// The last iteration did not lower the loss (its line search gave up).
    stalled: bool,
}

impl<'a, 'b> Solver<Loss<'a, 'b>, St> for Patient {
    fn name(&self) -> &str {
        "L-BFGS"
    }

    fn init(
        &mut self,
        problem: &mut ArgminProblem<Loss<'a, 'b>>,
        state: St,
    ) -> Result<(St, Option<KV>), Error> {
        let (s, kv) = self.inner.init(problem, state)?;
        self.best = s.get_cost();
        Ok((s, kv))
    }

    fn next_iter(
        &mut self,
        problem: &mut ArgminProblem<Loss<'a, 'b>>,
        state: St,
    ) -> Result<(St, Option<KV>), Error> {
        let before = state.get_cost();
        let (s, kv) = self.inner.next_iter(problem, state)?;
        let cost = s.get_cost();
        self.stalled = cost.partial_cmp(&before) != Some(std::cmp::Ordering::Less);
        if cost < self.best * (1.0 - self.min_improvement) {
            self.since = 0;
        } else {
            self.since += 1;
        }
        self.best = self.best.min(cost);
        Ok((s, kv))
    }

    fn terminate(&mut self, state: &St) -> TerminationStatus {
        if self.since > self.patience {
            return TerminationStatus::Terminated(TerminationReason::SolverExit("patience".into()));
        }
        if self.stalled {
            return TerminationStatus::Terminated(TerminationReason::SolverExit("no decrease".into()));
        }
        <LBFGS<Bounded, Param, Param, f64> as Solver<Loss<'a, 'b>, St>>::terminate(&mut self.inner, state)
    }
}

/// Records each iteration's loss, and moves the progress bar.
struct Record {
    curve: Arc<Mutex<Vec<f64>>>,
    bar: Option<ProgressBar>,
}

impl Observe<St> for Record {
    fn observe_iter(&mut self, state: &St, _kv: &KV) -> Result<(), Error> {
        let loss = state.get_cost();
        self.curve.lock().unwrap_or_else(|e| e.into_inner()).push(loss);
        if let Some(b) = &self.bar {
            b.set_message(format!("loss {loss:.5}"));
            b.inc(1);
        }
        Ok(())
    }
}

/// Where a descent starts: the training problem, the scaled rows per mode
/// and their loss.
pub(super) struct Start<'p, 'a> {
    pub(super) prob: &'p Problem<'a>,
    pub(super) rows: Rows,
    pub(super) loss: f64,
    /// Per mode and row: held where it is ([`Problem::exact_rows`]).
    pub(super) frozen: Vec<Vec<bool>>,
}

/// Zeroes the gradient of every frozen row.
fn freeze(g: &mut Rows, frozen: &[Vec<bool>]) {
    for (gm, fm) in g.iter_mut().zip(frozen) {
        for (gr, &f) in gm.iter_mut().zip(fm) {
            if f {
                gr.iter_mut().for_each(|v| *v = 0.0);
            }
        }
    }
}

/// Descends from `start` with the settings' optimiser.
pub(super) fn descend(
    start: Start<'_, '_>,
    settings: &TrainSettings,
    bar: Option<ProgressBar>,
) -> Result<Descent, LearnError> {
    match settings.optimiser {
        Optimiser::Adam => adam(start, settings, bar),
        Optimiser::Lbfgs => lbfgs(start, settings, bar),
    }
}

/// Adam (module docs).
fn adam(
    start: Start<'_, '_>,
    settings: &TrainSettings,
    bar: Option<ProgressBar>,
) -> Result<Descent, LearnError> {
    let (prob, frozen, start, start_loss) = (start.prob, start.frozen, start.rows, start.loss);
    let scales = &prob.scales;
    let k = scales.len();
    let unscaled = |w_s: &[Vec<Vec<f64>>]| -> Rows { w_s.iter().map(|w| unscale(w, scales)).collect() };
    let mut w_s = start;
    let (b1, b2, eps) = (0.9, 0.999, 1e-8);
    let mut mom: Rows = w_s
        .iter()
        .map(|w| w.iter().map(|r| vec![0.0; r.len()]).collect())
        .collect();
    let mut vel = mom.clone();
    let mut curve = Vec::new();
    let mut best = (f64::INFINITY, w_s.clone());
    let mut since_best = 0;
    let mut uncertified = 0;
    let mut lr = settings.learning_rate;
    for epoch in 0..=settings.epochs {
        let (loss, g) = if epoch == 0 && settings.epochs == 0 {
            (start_loss, Vec::new())
        } else {
            match prob.total(&unscaled(&w_s), epoch < settings.epochs) {
                Ok((l, mut g, u)) => {
                    uncertified += u;
                    freeze(&mut g, &frozen);
                    (l, g)
                }
                Err(LearnError::Infeasible { .. }) if epoch > 0 => {
                    w_s = best.1.clone();
                    lr *= 0.1;
                    mom.iter_mut()
                        .chain(vel.iter_mut())
                        .flatten()
                        .flatten()
                        .for_each(|v| *v = 0.0);
                    if lr < 1e-6 * settings.learning_rate {
                        break;
                    }
                    continue;
                }
                Err(e) => return Err(e),
            }
        };
        curve.push(loss);
        if let Some(b) = &bar {
            b.set_message(format!("loss {loss:.5}"));
            b.inc(1);
        }
        if loss < best.0 * (1.0 - settings.min_improvement) {
            best = (loss, w_s.clone());
            since_best = 0;
        } else {
            since_best += 1;
            if loss < best.0 {
                best = (loss, w_s.clone());
            }
        }
        if epoch == settings.epochs || since_best > settings.patience || !loss.is_finite() {
            break;
        }
        let t = (epoch + 1) as i32;
        for (j, gm) in g.iter().enumerate() {
            for (c, gr) in gm.iter().enumerate() {
                for (i, &gi) in gr.iter().enumerate() {
                    let gs = gi / scales[i % k]; // chain to the scaled rows
                    mom[j][c][i] = b1 * mom[j][c][i] + (1.0 - b1) * gs;
                    vel[j][c][i] = b2 * vel[j][c][i] + (1.0 - b2) * gs * gs;
                    let mh = mom[j][c][i] / (1.0 - b1.powi(t));
                    let vh = vel[j][c][i] / (1.0 - b2.powi(t));
                    w_s[j][c][i] -= lr * mh / (vh.sqrt() + eps);
                }
            }
            w_s[j] = unit(std::mem::take(&mut w_s[j]));
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(Descent {
        rows: best.1,
        loss: best.0,
        curve,
        uncertified,
    })
}

/// Each row of `w` at unit norm (zero rows stay zero).
fn unit(w: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
    w.into_iter()
        .map(|r| {
            let n = r.iter().map(|v| v * v).sum::<f64>().sqrt();
            if n > 0.0 {
                r.iter().map(|v| v / n).collect()
            } else {
                r
            }
        })
        .collect()
}

/// L-BFGS (module docs).
fn lbfgs(
    start: Start<'_, '_>,
    settings: &TrainSettings,
    bar: Option<ProgressBar>,
) -> Result<Descent, LearnError> {
    let (prob, frozen, start, start_loss) = (start.prob, start.frozen, start.rows, start.loss);
    let width = 2 * prob.scales.len();
    let shape: Vec<usize> = start.iter().map(|w| w.len()).collect();
    let x0: Param = start.iter().flatten().flatten().copied().collect();
    let unit = |rows: Rows| -> Rows { rows.into_iter().map(unit).collect() };
    if settings.epochs == 0 || x0.is_empty() || !start_loss.is_finite() || start_loss == 0.0 {
        return Ok(Descent {
            rows: unit(start),
            loss: start_loss,
            curve: vec![start_loss],
            uncertified: 0,
        });
    }
    let best = Mutex::new((start_loss, x0.clone()));
    let failure = Mutex::new(None);
    let uncertified = Mutex::new(0);
    let loss = Loss {
        prob,
        shape,
        frozen,
        width,
        best: &best,
        failure: &failure,
        uncertified: &uncertified,
    };
    let curve = Arc::new(Mutex::new(vec![start_loss]));
    let line = BacktrackingLineSearch::new(ArmijoCondition::new(ARMIJO_C).map_err(argmin_error)?)
        .rho(0.5)
        .map_err(argmin_error)?;
    let solver = Patient {
        inner: LBFGS::new(Bounded(line), MEMORY),
        patience: settings.patience,
        min_improvement: settings.min_improvement,
        best: start_loss,
        since: 0,
        stalled: false,
    };
    let record = Record {
        curve: Arc::clone(&curve),
        bar: bar.clone(),
    };
    let run = Executor::new(loss, solver)
        .configure(|s| s.param(x0).max_iters(settings.epochs as u64))
        .add_observer(record, ObserverMode::Always)
        .run();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    // A run that ends in an error of argmin's (a gradient asked where the
    // last line search left an infeasible point) still has its best point;
    // an error of the loss's own is the training's error.
    drop(run);
    if let Some(e) = failure.into_inner().unwrap_or_else(|e| e.into_inner()) {
        return Err(e);
    }
    let (best_loss, best) = best.into_inner().unwrap_or_else(|e| e.into_inner());
    let curve = curve.lock().unwrap_or_else(|e| e.into_inner()).clone();
    let rows = unit(split(&best, &start, width));
    Ok(Descent {
        rows,
        loss: best_loss,
        curve,
        uncertified: uncertified.into_inner().unwrap_or_else(|e| e.into_inner()),
    })
}

/// `flat` cut into `like`'s shape.
fn split(flat: &[f64], like: &[Vec<Vec<f64>>], width: usize) -> Vec<Vec<Vec<f64>>> {
    let mut it = flat.chunks(width);
    like.iter()
        .map(|w| w.iter().filter_map(|_| it.next().map(<[f64]>::to_vec)).collect())
        .collect()
}

fn argmin_error(e: Error) -> LearnError {
    LearnError::Invalid(format!("optimiser settings: {e}"))
}
