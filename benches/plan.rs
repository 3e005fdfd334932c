//! Planning time on the learned models, trained once outside the timed loop
//! exactly as `modeplan reproduce` trains them (`experiments::train_all(0)`)
//! and prepared for each task by `experiments::prepare_models` with
//! `PlanSettings::demonstrated`: Multireach with 8 goals, Pick with an
//! obstacle (SQP per node, best-first search to depth 5) and Pick+Push
//! stacking (lifted models, best-first search with the screens over
//! sequences of up to 5 modes, obstacles in the face form: convex QPs).
//! Stacking's first trial is also planned with the paper's search
//! (`PlanSettings::paper()`: any transition, breadth-first, no screen,
//! every sequence solved) as the baseline of the same run. Each iteration
//! is one `plan::plan` on a fixed trial, whether it
//! succeeds or not (a failed search is the search's real cost).
//!
//! Before timing, each case prints (outside the measurement) the outcome:
//! the error, or the nodes expanded and whether the plan works when
//! executed in the simulator.
//!
//! The `replan` group measures closed-loop replanning (`plan::replan`):
//! the replans of one closed-loop execution of trial 0 under a disturbance
//! (multireach with 8 goals pushed: one replan per step; pick-obstacle with
//! the block shifted: at the mode switches and on deviations) are recorded,
//! then replayed, warm-started from the previous plan and cold, in the same
//! run. One iteration replays every recorded replan; the per-replan time is
//! the iteration's divided by their number, and the printed line gives the
//! median of the single replans as well.
use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use modeplan::envs::{self, Task, Trial};
use modeplan::experiments;
use modeplan::learn::ModeModel;
use modeplan::plan::{self, PlanSettings, Progress};
use modeplan::task::{Plan, PlanningProblem};

const SEEDS: [u64; 3] = [0, 1, 2];

fn report(label: &str, models: &[ModeModel], trial: &Trial, settings: &PlanSettings) {
    let start = Instant::now();
    let r = plan::plan(models, &trial.problem, settings);
    let ms = start.elapsed().as_secs_f64() * 1e3;
    match r {
        Ok(p) => {
            let exec = match envs::execute(trial, &p.states) {
                Ok(o) => format!("executed: success {} (score {:.3})", o.success, o.score),
                Err(e) => format!("execution failed: {e}"),
            };
            println!(
                "{label}: plan found in {ms:.1} ms, {} nodes expanded, modes {:?}, backend {}; {exec}",
                p.stats.nodes_expanded, p.mode_sequence, p.stats.backend
            );
        }
        Err(e) => println!("{label}: no plan after {ms:.1} ms: {e}"),
    }
}

fn bench(c: &mut Criterion) {
    let trained = experiments::train_all(0);
    let mut g = c.benchmark_group("plan");
    g.sample_size(10);
    g.warm_up_time(Duration::from_millis(200));
    for (task, models) in experiments::conditions(&trained) {
        if task != (Task::Multireach { goals: 8 }) && task != Task::PickObstacle && task != Task::Block2dStack
        {
            continue;
        }
        let label = match task {
            Task::Multireach { goals } => format!("multireach x{goals}"),
            t => t.name().to_string(),
        };
        let models = match models
            .map_err(|e| format!("training failed: {e}"))
            .and_then(|m| experiments::prepare_models(task, &m).map_err(|e| e.to_string()))
        {
            Ok(m) => m,
            Err(e) => {
                println!("{label}: not run: {e}");
                continue;
            }
        };
        let settings = PlanSettings::default();
        g.measurement_time(Duration::from_secs(match task {
            Task::Block2dStack => 30,
            Task::PickObstacle => 5,
            _ => 3,
        }));
        for seed in SEEDS {
            let trial = match envs::sample_trial(task, seed) {
                Ok(t) => t,
                Err(e) => {
                    println!("{label} seed {seed}: no trial: {e}");
                    continue;
                }
            };
            report(&format!("{label} seed {seed}"), &models, &trial, &settings);
            g.bench_with_input(BenchmarkId::new(label.clone(), seed), &trial, |b, trial| {
                b.iter(|| plan::plan(black_box(&models), &trial.problem, &settings).map(|p| p.objective))
            });
            // The baseline in the same run: the paper's search (any
            // transition, breadth-first, no screen, every sequence), with
            // the task's obstacle form and segments.
            if task == Task::Block2dStack && seed == SEEDS[0] {
                let papers = PlanSettings {
                    obstacle_form: settings.obstacle_form,
                    segment_lengths: settings.segment_lengths,
                    checks_per_move: settings.checks_per_move,
                    ..PlanSettings::paper()
                };
                let name = format!("{label} paper's search");
                report(&format!("{name} seed {seed}"), &models, &trial, &papers);
                g.bench_with_input(BenchmarkId::new(name, seed), &trial, |b, trial| {
                    b.iter(|| plan::plan(black_box(&models), &trial.problem, &papers).map(|p| p.objective))
                });
            }
        }
    }
    g.finish();
}

/// One recorded replan: the problem, the plan in force, the step and the observation.
type Call = (PlanningProblem, Plan, usize, Vec<f64>);

fn replay(models: &[ModeModel], calls: &[Call], settings: &PlanSettings, warm: bool) -> usize {
    calls
        .iter()
        .filter(|(problem, prev, t, observed)| {
            let progress = Progress {
                plan: prev,
                t: *t,
                observed,
                warm_start: warm,
            };
            plan::replan(models, problem, progress, settings).is_ok()
        })
        .count()
}

fn bench_replan(c: &mut Criterion) {
    let trained = experiments::train_all(0);
    let mut g = c.benchmark_group("replan");
    g.sample_size(10);
    g.warm_up_time(Duration::from_millis(200));
    g.measurement_time(Duration::from_secs(5));
    let cases = [
        (Task::Multireach { goals: 8 }, envs::Disturbance::Push),
        (Task::PickObstacle, envs::Disturbance::BlockShift),
    ];
    for (task, disturbance) in cases {
        let label = format!("{} {}", task.name(), disturbance.name());
        let Some(models) = experiments::conditions(&trained)
            .into_iter()
            .find(|(t, _)| *t == task)
            .and_then(|(_, m)| m.ok())
            .and_then(|m| experiments::prepare_models(task, &m).ok())
        else {
            println!("{label}: not run: no model");
            continue;
        };
        let settings = PlanSettings {
            time_budget: Some(experiments::REPLAN_BUDGET),
            ..PlanSettings::default()
        };
        let trial = envs::sample_trial(task, 0).expect("trial 0");
        let Ok(first) = plan::plan(&models, &trial.problem, &settings) else {
            println!("{label}: not run: the first plan failed");
            continue;
        };
        let mut calls: Vec<Call> = Vec::new();
        let mut record = |problem: &PlanningProblem, prev: &Plan, t: usize, observed: &[f64]| {
            calls.push((problem.clone(), prev.clone(), t, observed.to_vec()));
            let progress = Progress::warm(prev, t, observed);
            plan::replan(&models, problem, progress, &settings).ok()
        };
        let loop_settings = envs::LoopSettings::for_task(task);
        let out = envs::execute_loop(
            &trial,
            &first,
            Some(disturbance),
            0,
            &loop_settings,
            Some(&mut record),
        )
        .expect("closed loop");
        for warm in [true, false] {
            let single: Vec<f64> = calls
                .iter()
                .map(|c| {
                    let start = Instant::now();
                    replay(&models, std::slice::from_ref(c), &settings, warm);
                    start.elapsed().as_secs_f64() * 1e3
                })
                .collect();
            let mut sorted = single.clone();
            sorted.sort_by(f64::total_cmp);
            println!(
                "{label} ({}): {} replans, {} certified, median single replan {:.2} ms; closed loop success {}",
                if warm { "warm" } else { "cold" },
                calls.len(),
                replay(&models, &calls, &settings, warm),
                sorted.get(sorted.len() / 2).copied().unwrap_or(f64::NAN),
                out.outcome.success
            );
            let name = if warm { "warm" } else { "cold" };
            g.bench_with_input(BenchmarkId::new(label.clone(), name), &calls, |b, calls| {
                b.iter(|| replay(black_box(&models), calls, &settings, warm))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench, bench_replan);
criterion_main!(benches);
