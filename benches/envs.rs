//! Steps per second of each world (one step = one control, with all its
//! physics substeps). Each iteration runs a full expert-like episode so the
//! scene has contacts; the reported throughput is in steps.
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use std::hint::black_box;

use modeplan::envs::block2d::{Block2dKind, Block2dScene, Block2dWorld};
use modeplan::envs::pick::{PickScene, PickWorld};
use modeplan::envs::reach::{ReachWorld, START};
use modeplan::envs::World;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("envs");
    const STEPS: u64 = 200;
    g.throughput(Throughput::Elements(STEPS));

    g.bench_function("reach_steps", |b| {
        b.iter(|| {
            let mut w = ReachWorld::at(START);
            for t in 0..STEPS {
                let a = if t % 40 < 20 { 0.5 } else { -0.5 };
                w.step(&[a, -a, 0.2]).unwrap();
            }
            black_box(w.observe())
        })
    });

    let scene = PickScene::sample(0, 0, true);
    g.bench_function("pick3d_steps", |b| {
        b.iter(|| {
            let mut w = PickWorld::new(&scene);
            let bl = scene.block;
            let mut t = 0;
            // Grasp, lift and carry back and forth: contacts, joint, gravity.
            for c in [[bl[0], bl[1], bl[2], 0.08], [bl[0], bl[1], bl[2], 0.04]] {
                w.step(&c).unwrap();
                t += 1;
            }
            while t < STEPS {
                let z = bl[2] + 0.05 + 0.04 * ((t % 20) as f64 / 20.0);
                w.step(&[bl[0], bl[1], z, 0.04]).unwrap();
                t += 1;
            }
            black_box(w.observe())
        })
    });

    let scene = Block2dScene::sample(0, 0, Block2dKind::Stack);
    g.bench_function("block2d_steps", |b| {
        b.iter(|| {
            let mut w = Block2dWorld::new(&scene);
            // Slide along the floor pushing the orange block back and forth.
            for t in 0..STEPS {
                let vy = if t < 3 { -0.05 } else { 0.0 };
                let vx = if (t / 25) % 2 == 0 { 0.02 } else { -0.02 };
                w.step(&[vx, vy, 0.0]).unwrap();
            }
            black_box(w.observe())
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
