//! Segmentation on synthetic piecewise-linear signals with known switch times.
//!
//! The signals come from `modeplan::segment::synth`: every segment is at
//! least `MIN_LEN` steps long and every switch shows as a jump of at least
//! 0.3 (before normalisation) in the velocity-like features, next to a
//! slope sign change in the position-like ones. Lengths, feature counts and
//! segment counts cover T = 20..500, k = 2..9, K = 1..6 (K <= T / MIN_LEN).
//!
//! Exactness is asserted for the optimal method and the paper's top-down.
//! Bottom-up is greedy from the finest segmentation and, even refined,
//! misplaces switch times on some of these signals (signal 7 without noise,
//! signal 5 with noise): it is checked on simple signals and against the
//! optimum only.
use modeplan::segment::synth::{piecewise_linear, SynthSpec, Synthetic};
use modeplan::segment::{
    bottom_up, optimal, segment, segment_set, top_down, Abscissa, Method, Normalisation, SegmentCost,
    SegmentCount, SegmentError, SegmentSettings,
};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const MIN_LEN: usize = 5;

/// The 20 test signals: four corner cases, then random draws.
fn signals(noise: f64, seed: u64) -> Vec<Synthetic> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut shapes = vec![(20, 2, 4), (500, 9, 6), (20, 9, 1), (500, 2, 6)];
    while shapes.len() < 20 {
        let len = rng.random_range(20..=500);
        let k = rng.random_range(2..=9);
        let segments = rng.random_range(1..=6.min(len / MIN_LEN));
        shapes.push((len, k, segments));
    }
    shapes
        .into_iter()
        .map(|(len, features, segments)| {
            let spec = SynthSpec {
                len,
                features,
                segments,
                min_len: MIN_LEN,
                noise,
            };
            piecewise_linear(&mut rng, &spec).unwrap()
        })
        .collect()
}

/// The default settings with lines in time: the signals here are lines in
/// time (the paper's model), which the default path abscissa also splits
/// only where their direction changes.
fn in_time() -> SegmentSettings {
    SegmentSettings {
        abscissa: Abscissa::Time,
        ..Default::default()
    }
}

fn fixed(method: Method, segments: usize) -> SegmentSettings {
    SegmentSettings {
        method,
        count: SegmentCount::Fixed(segments),
        ..in_time()
    }
}

fn assert_within(found: &[usize], truth: &[usize], tolerance: usize, what: &str) {
    assert_eq!(found.len(), truth.len(), "{what}: {found:?} vs {truth:?}");
    for (f, t) in found.iter().zip(truth) {
        assert!(f.abs_diff(*t) <= tolerance, "{what}: {found:?} vs {truth:?}");
    }
}

#[test]
fn the_signals_cover_the_requested_ranges() {
    let s = signals(0.0, 4);
    let lens: Vec<usize> = s.iter().map(|x| x.signal.len()).collect();
    let ks: Vec<usize> = s.iter().map(|x| x.signal[0].len()).collect();
    let segs: Vec<usize> = s.iter().map(|x| x.switch_times.len() + 1).collect();
    assert_eq!((lens.iter().min(), lens.iter().max()), (Some(&20), Some(&500)));
    assert_eq!((ks.iter().min(), ks.iter().max()), (Some(&2), Some(&9)));
    assert_eq!((segs.iter().min(), segs.iter().max()), (Some(&1), Some(&6)));
}

#[test]
fn noiseless_breaks_are_exact() {
    for method in [Method::Optimal, Method::TopDown] {
        for (i, s) in signals(0.0, 4).iter().enumerate() {
            let k = s.switch_times.len() + 1;
            let found = segment(&s.signal, &fixed(method, k)).unwrap();
            assert_eq!(found, s.switch_times, "{method:?}, signal {i}");
        }
    }
}

#[test]
fn one_percent_noise_breaks_within_one_step() {
    for method in [Method::Optimal, Method::TopDown] {
        for (i, s) in signals(0.01, 4).iter().enumerate() {
            let k = s.switch_times.len() + 1;
            let found = segment(&s.signal, &fixed(method, k)).unwrap();
            assert_within(&found, &s.switch_times, 1, &format!("{method:?}, signal {i}"));
        }
    }
}

#[test]
fn automatic_count_recovers_the_true_count() {
    for noise in [0.0, 0.01] {
        for method in [Method::Optimal, Method::TopDown] {
            let settings = SegmentSettings { method, ..in_time() };
            for (i, s) in signals(noise, 4).iter().enumerate() {
                let r = segment_set(&[&s.signal], &settings).unwrap();
                let what = format!("{method:?}, noise {noise}, signal {i}: {:?}", r.criterion);
                assert_eq!(r.num_segments, s.switch_times.len() + 1, "{what}");
                assert_within(&r.switch_times[0], &s.switch_times, 1, &what);
            }
        }
    }
}

#[test]
fn automatic_count_is_shared_by_a_set() {
    // Five demos of one task: same number of segments, own lengths and times.
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let demos: Vec<Synthetic> = (0..5)
        .map(|_| {
            let spec = SynthSpec {
                len: rng.random_range(40..=120),
                features: 7,
                segments: 5,
                min_len: MIN_LEN,
                noise: 0.01,
            };
            piecewise_linear(&mut rng, &spec).unwrap()
        })
        .collect();
    let signals: Vec<&[Vec<f64>]> = demos.iter().map(|d| d.signal.as_slice()).collect();
    let r = segment_set(&signals, &SegmentSettings::default()).unwrap();
    assert_eq!(r.num_segments, 5, "{:?}", r.criterion);
    for (found, demo) in r.switch_times.iter().zip(&demos) {
        assert_within(found, &demo.switch_times, 1, "set");
    }
    assert!(r.rms.iter().all(|&e| e < 0.02), "{:?}", r.rms);
}

#[test]
fn a_signal_without_a_break_gives_one_segment() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for noise in [0.0, 0.01] {
        for (len, k) in [(20, 2), (137, 5), (500, 9)] {
            let spec = SynthSpec {
                len,
                features: k,
                segments: 1,
                min_len: MIN_LEN,
                noise,
            };
            let s = piecewise_linear(&mut rng, &spec).unwrap();
            for method in [Method::Optimal, Method::TopDown, Method::BottomUp] {
                let settings = SegmentSettings { method, ..in_time() };
                let r = segment_set(&[&s.signal], &settings).unwrap();
                assert_eq!(
                    r.num_segments, 1,
                    "{method:?} {len} {k} {noise}: {:?}",
                    r.criterion
                );
                assert!(r.switch_times[0].is_empty());
            }
            // The paper's rule: stop when the residual is below the noise level.
            let threshold = SegmentSettings {
                method: Method::TopDown,
                count: SegmentCount::Threshold(2.0 * noise + 1e-9),
                ..in_time()
            };
            assert_eq!(segment_set(&[&s.signal], &threshold).unwrap().num_segments, 1);
        }
    }
}

#[test]
fn the_papers_threshold_rule_finds_noiseless_breaks() {
    for (i, s) in signals(0.0, 4).iter().enumerate() {
        let settings = SegmentSettings {
            method: Method::TopDown,
            count: SegmentCount::Threshold(1e-6),
            ..in_time()
        };
        let r = segment_set(&[&s.signal], &settings).unwrap();
        assert_eq!(
            r.num_segments,
            s.switch_times.len() + 1,
            "signal {i}: {:?}",
            r.rms
        );
        assert_eq!(r.switch_times[0], s.switch_times, "signal {i}");
    }
}

#[test]
fn too_many_segments_is_a_clear_error() {
    let s = &signals(0.0, 4)[0]; // T = 20
    let e = segment(&s.signal, &fixed(Method::Optimal, 11)).unwrap_err();
    assert_eq!(
        e,
        SegmentError::TooManySegments {
            demo: 0,
            requested: 11,
            max: 10,
            len: 20,
            min_len: 2
        }
    );
    assert_eq!(
        e.to_string(),
        "cannot split demo 0 (20 steps) into 11 segments of at least 2 steps: at most 10 possible"
    );
    for method in [Method::TopDown, Method::BottomUp] {
        assert!(matches!(
            segment(&s.signal, &fixed(method, 11)).unwrap_err(),
            SegmentError::TooManySegments { .. }
        ));
    }
    // Exactly T / min_len segments is possible.
    let ten = segment(&s.signal, &fixed(Method::Optimal, 10)).unwrap();
    assert_eq!(ten, (1..10).map(|i| 2 * i).collect::<Vec<_>>());
    let bad = SegmentSettings {
        min_len: 1,
        ..in_time()
    };
    assert!(matches!(
        segment(&s.signal, &bad).unwrap_err(),
        SegmentError::InvalidSettings { field: "min_len", .. }
    ));
}

#[test]
fn range_normalisation_keeps_a_small_flag_visible() {
    // Feature 0: a large noisy ramp with no break (range 1000, noise 1%);
    // feature 1: a 0/1 grasp flag switching at 30 and 60.
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let signal: Vec<Vec<f64>> = (0..90)
        .map(|t| {
            let u1: f64 = 1.0 - rng.random::<f64>();
            let u2: f64 = rng.random();
            let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
            let flag = if (30..60).contains(&t) { 1.0 } else { 0.0 };
            vec![1000.0 * t as f64 / 89.0 + 10.0 * z, flag]
        })
        .collect();
    let normalised = segment(&signal, &fixed(Method::Optimal, 3)).unwrap();
    assert_eq!(normalised, vec![30, 60]);
    let raw = SegmentSettings {
        normalisation: Normalisation::None,
        ..fixed(Method::Optimal, 3)
    };
    assert_ne!(segment(&signal, &raw).unwrap(), vec![30, 60]);
}

#[test]
fn optimal_is_never_worse_than_the_greedy_methods() {
    for s in signals(0.01, 9).iter() {
        let cost = SegmentCost::new(&s.signal).unwrap();
        let best = optimal(&cost, 6, 2);
        for greedy in [top_down(&cost, 6, 2), bottom_up(&cost, 6, 2)] {
            for (b, g) in best.errors.iter().zip(&greedy.errors) {
                assert!(*b <= g + 1e-9 * (1.0 + g), "{b} > {g}");
            }
        }
    }
}

/// Least squares of each feature against `[t, 1]` on `a..b`, fitted directly.
fn direct_fit(signal: &[Vec<f64>], a: usize, b: usize) -> f64 {
    let k = signal[0].len();
    let rows = &signal[a..b];
    let times: Vec<f64> = (a..b).map(|t| t as f64).collect();
    let n = rows.len() as f64;
    let t_mean = times.iter().sum::<f64>() / n;
    let sxx: f64 = times.iter().map(|t| (t - t_mean).powi(2)).sum();
    let mut total = 0.0;
    for j in 0..k {
        let y: Vec<f64> = rows.iter().map(|r| r[j]).collect();
        let y_mean = y.iter().sum::<f64>() / n;
        let sxy: f64 = times
            .iter()
            .zip(&y)
            .map(|(t, y)| (t - t_mean) * (y - y_mean))
            .sum();
        let slope = if sxx > 0.0 { sxy / sxx } else { 0.0 };
        let intercept = y_mean - slope * t_mean;
        total += times
            .iter()
            .zip(&y)
            .map(|(t, y)| (y - intercept - slope * t).powi(2))
            .sum::<f64>();
    }
    total
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, rng_seed: proptest::test_runner::RngSeed::Fixed(7), ..ProptestConfig::default() })]

    #[test]
    fn prefix_sum_cost_matches_a_direct_fit(
        (signal, a, b) in (2usize..80, 1usize..6)
            .prop_flat_map(|(len, k)| (
                prop::collection::vec(prop::collection::vec(-1e3f64..1e3, k), len),
                0..len,
                0..len,
                -1e6f64..1e6,
            ))
            .prop_map(|(mut signal, a, b, offset)| {
                for row in &mut signal {
                    row[0] += offset;
                }
                let (a, b) = if a < b { (a, b + 1) } else { (b, a + 1) };
                (signal, a, b)
            })
    ) {
        let cost = SegmentCost::new(&signal).unwrap();
        let fast = cost.cost(a, b);
        let direct = direct_fit(&signal, a, b);
        // Rounding bound of the prefix sums: eps * T * max |y - mean|^2 per
        // feature, with generous constant.
        let k = signal[0].len();
        let len = signal.len() as f64;
        let scale: f64 = (0..k)
            .map(|j| {
                let mean = signal.iter().map(|r| r[j]).sum::<f64>() / len;
                signal.iter().map(|r| (r[j] - mean).powi(2)).fold(0.0, f64::max)
            })
            .sum();
        let tolerance = 1e3 * f64::EPSILON * len * scale * (1.0 + len.log2()) + 1e-300;
        prop_assert!((fast - direct).abs() <= tolerance, "fast {fast}, direct {direct}, tolerance {tolerance}");
    }
}
