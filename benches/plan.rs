//! Planning time on the learned models, trained once outside the timed loop
//! exactly as `modeplan reproduce` trains them (`experiments::train_all(0)`)
//! and prepared for each task by `experiments::prepare_models` with
//! `experiments::plan_settings`: Multireach with 8 goals, Pick with an
//! obstacle (SQP per node) and Pick+Push stacking (lifted models, the fixed
//! six-mode sequence, obstacles in the face form: convex QPs).
//! Each iteration is one `plan::plan` on a fixed trial, whether it
//! succeeds or not (a failed search is the search's real cost).
//!
//! Before timing, each case prints (outside the measurement) the outcome:
//! the error, or the nodes expanded and whether the plan works when
//! executed in the simulator.
use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use modeplan::envs::{self, Task, Trial};
use modeplan::experiments;
use modeplan::learn::ModeModel;
use modeplan::plan::{self, PlanSettings};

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
        let settings = experiments::plan_settings(task);
        g.measurement_time(Duration::from_secs(match task {
            Task::Block2dStack => 15,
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
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
