//! End-to-end training time of each experiment's models, on the
//! demonstrations `modeplan reproduce` trains on (seed 0), generated and
//! segmented once outside the timed loop (`experiments::training_demos`):
//! Reach (5 realistic demos, one mode) and Pick (5 realistic demos,
//! segmented automatically), both with the default settings, and the 2-D
//! pick and push models of Pick+Push (5 realistic demos each, segmented
//! automatically, the defaults and continuity:
//! `experiments::block2d_train_settings`, as `reproduce` trains them; both
//! models per iteration). Each iteration is one `experiments::train` per
//! model.
//!
//! Before timing, each case prints (outside the measurement) the
//! segments per demo, the epochs run, and the initial and best loss.
use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use modeplan::experiments;
use modeplan::learn::TrainSettings;
use modeplan::task::DemoSet;

fn segments(set: &DemoSet) -> Vec<usize> {
    set.demos
        .iter()
        .map(|d| d.switch_times.as_ref().map_or(0, |s| s.len() + 1))
        .collect()
}

fn report(name: &str, set: &DemoSet, settings: &TrainSettings) {
    match experiments::train(set, settings) {
        Ok(o) => {
            let first = o.loss_curve.first().copied().unwrap_or(f64::NAN);
            let (best_epoch, best) = o
                .loss_curve
                .iter()
                .copied()
                .enumerate()
                .fold((0, f64::INFINITY), |a, (i, l)| if l < a.1 { (i, l) } else { a });
            println!(
                "{name}: {} demos, segments per demo {:?}, {} modes, {} epochs, \
                 loss {first:.6e} initially, best {best:.6e} at epoch {best_epoch}",
                set.demos.len(),
                segments(set),
                o.model.modes.len(),
                o.loss_curve.len().saturating_sub(1),
            )
        }
        Err(e) => println!("{name}: training failed: {e}"),
    }
}

fn bench(c: &mut Criterion) {
    let demos = |task| experiments::training_demos(task, 0).expect(task);
    let (reach, pick) = (demos("reach"), demos("pick"));
    let (pick2d, push2d) = (demos("block2d-pick"), demos("block2d-push"));
    let default = TrainSettings::default();
    let s2d = experiments::block2d_train_settings(&pick2d.features);
    report("reach", &reach, &default);
    report("pick", &pick, &default);
    report("block2d-pick", &pick2d, &s2d);
    report("block2d-push", &push2d, &s2d);

    let mut g = c.benchmark_group("learn");
    g.sample_size(10);
    g.warm_up_time(Duration::from_millis(500));
    g.measurement_time(Duration::from_secs(5));
    g.bench_function("reach (5 demos, 1 mode)", |b| {
        b.iter(|| experiments::train(black_box(&reach), &default).map(|o| o.model))
    });
    g.measurement_time(Duration::from_secs(20));
    g.bench_function("pick (5 demos, 5 modes)", |b| {
        b.iter(|| experiments::train(black_box(&pick), &default).map(|o| o.model))
    });
    g.bench_function("pick+push (5 + 5 demos, 2-D pick and push)", |b| {
        b.iter(|| {
            let a = experiments::train(black_box(&pick2d), &s2d).map(|o| o.model);
            let p = experiments::train(black_box(&push2d), &s2d).map(|o| o.model);
            (a, p)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
