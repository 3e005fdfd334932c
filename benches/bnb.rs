//! Branch and bound on random convex MIQPs with 12, 16 and 20 binaries
//! (`tests/it/miqp.rs`, the problems of `tests/it/bnb.rs`): time per solve,
//! and the node counts printed once per problem.
//!
//! `bnb/relaxations`: the same tree over each compiled convex backend
//! (clarabel; HiGHS with `--features highs`) on the 16-binary problems,
//! the node count printed per backend: nodes per second is that count over
//! the median time.
//!
//! `bnb/box_path`: paths of 8, 12 and 16 points around a box, each interior
//! point outside it by a disjunction over the four faces (24 to 56
//! binaries), with the disjunction branching (`BnbOptions::disjunctions`,
//! the default) and, as the same run's baseline, without it (most
//! fractional binary first); the node counts printed once per problem.
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use modeplan::backends::{backend, BackendId, BackendOptions, BnbOptions, BranchAndBound, SolveRequest};
use modeplan::solver::{Settings, Solver};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[path = "../tests/it/miqp.rs"]
mod miqp;

fn bench(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(19);
    let mut g = c.benchmark_group("bnb/random_miqp");
    g.sample_size(10);
    for nb in [12, 16, 20] {
        for case in 0..3 {
            let p = miqp::build(&miqp::random_data(&mut rng, nb, 0, 0), None, None);
            let solve = || SolveRequest::new(&p).backend(BackendId::Bnb).solve();
            match solve() {
                Ok(s) => eprintln!("{nb} binaries, case {case}: {} {} nodes", s.status, s.iterations),
                Err(e) => eprintln!("{nb} binaries, case {case}: {e}"),
            }
            g.bench_function(BenchmarkId::new(format!("{nb}_binaries"), case), |b| {
                b.iter(|| black_box(solve()))
            });
        }
    }
    g.finish();
}

fn relaxations(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(16);
    let problems: Vec<_> = (0..3)
        .map(|_| miqp::build(&miqp::random_data(&mut rng, 16, 0, 0), None, None))
        .collect();
    let inner: Vec<BackendId> = [BackendId::Clarabel, BackendId::Highs]
        .into_iter()
        .filter(|b| b.is_compiled())
        .collect();
    let mut g = c.benchmark_group("bnb/relaxations");
    g.sample_size(10);
    let settings = Settings::default();
    for id in inner {
        let tree = BranchAndBound::new(backend(id).expect("compiled"));
        for (case, p) in problems.iter().enumerate() {
            match tree.solve(p, &settings, None) {
                Ok(s) => eprintln!(
                    "over {id}, case {case}: {} {} nodes, objective {:.6}",
                    s.status, s.iterations, s.objective
                ),
                Err(e) => eprintln!("over {id}, case {case}: {e}"),
            }
            g.bench_function(BenchmarkId::new(id.name(), case), |b| {
                b.iter(|| black_box(tree.solve(p, &settings, None)))
            });
        }
    }
    g.finish();
}

fn box_path(c: &mut Criterion) {
    let mut g = c.benchmark_group("bnb/box_path");
    g.sample_size(10);
    for t in [8, 12, 16] {
        let (p, _) = miqp::box_path([-1.0, 0.1], [1.0, 0.1], [0.0, 0.0], [0.3, 0.3], t, None);
        for (name, disjunctions) in [("disjunctions", true), ("most_fractional", false)] {
            let options = BackendOptions {
                bnb: BnbOptions {
                    disjunctions,
                    ..BnbOptions::default()
                },
                ..BackendOptions::default()
            };
            let solve = || {
                SolveRequest::new(&p)
                    .backend(BackendId::Bnb)
                    .options(&options)
                    .solve()
            };
            match solve() {
                Ok(s) => eprintln!(
                    "{t} points, {name}: {} {} nodes, objective {:.6}",
                    s.status, s.iterations, s.objective
                ),
                Err(e) => eprintln!("{t} points, {name}: {e}"),
            }
            g.bench_function(BenchmarkId::new(name, t), |b| b.iter(|| black_box(solve())));
        }
    }
    g.finish();
}

criterion_group!(benches, bench, relaxations, box_path);
criterion_main!(benches);
