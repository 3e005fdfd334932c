//! Segmentation speed at the size: T = 500 steps, k = 7 features,
//! K = 5 segments, 1% noise. Each measurement includes building the prefix
//! sums from the raw signal.
use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use modeplan::segment::synth::{piecewise_linear, SynthSpec};
use modeplan::segment::{bottom_up, optimal, segment_set, top_down, SegmentCost, SegmentSettings};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn bench(c: &mut Criterion) {
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let spec = SynthSpec {
        len: 500,
        features: 7,
        segments: 5,
        min_len: 5,
        noise: 0.01,
    };
    let signal = piecewise_linear(&mut rng, &spec)
        .map(|s| s.signal)
        .unwrap_or_default();
    let mut group = c.benchmark_group("segment T=500 k=7 K=5");
    group.bench_function("prefix sums", |b| {
        b.iter(|| SegmentCost::new(black_box(&signal)).map(|c| c.total()))
    });
    group.bench_function("top-down", |b| {
        b.iter(|| SegmentCost::new(black_box(&signal)).map(|c| top_down(&c, 5, 2)))
    });
    group.bench_function("bottom-up", |b| {
        b.iter(|| SegmentCost::new(black_box(&signal)).map(|c| bottom_up(&c, 5, 2)))
    });
    group.bench_function("optimal (DP)", |b| {
        b.iter(|| SegmentCost::new(black_box(&signal)).map(|c| optimal(&c, 5, 2)))
    });
    group.bench_function("auto K (DP up to 12, BIC)", |b| {
        let settings = SegmentSettings::default();
        b.iter(|| segment_set(&[black_box(&signal)], &settings).map(|r| r.num_segments))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
