//! Branch and bound on random convex MIQPs with 12, 16 and 20 binaries
//! (`tests/it/miqp.rs`, the problems of `tests/it/bnb.rs`): time per solve,
//! and the node counts printed once per problem.
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use modeplan::backends::{BackendId, SolveRequest};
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

criterion_group!(benches, bench);
criterion_main!(benches);
