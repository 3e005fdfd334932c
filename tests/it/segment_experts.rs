//! Automatic segmentation of the built-in idealised experts'
//! demonstrations: the number of segments is the expert's number of modes
//! and every switch time is the expert's own, within one step. (On the
//! realistic demonstrations, whose speed ramps break piecewise-linear fits,
//! it does not hold yet: see docs/RESULTS.md.)
#![cfg(feature = "sim")]
use modeplan::envs::{make_demos_with, ExpertStyle};
use modeplan::segment::{segment_set, SegmentSettings};

fn check(task: &str, modes: usize, seed: u64) {
    let set = make_demos_with(task, 5, seed, &ExpertStyle::ideal()).unwrap();
    let states: Vec<&[Vec<f64>]> = set.demos.iter().map(|d| d.states.as_slice()).collect();
    let found = segment_set(&states, &SegmentSettings::default()).unwrap();
    let truth: Vec<Vec<usize>> = set
        .demos
        .iter()
        .map(|d| d.expert_switch_times.clone().unwrap())
        .collect();
    let what = format!(
        "{task}, seed {seed}: found {:?}, expert {truth:?}",
        found.switch_times
    );
    assert_eq!(
        found.num_segments, modes,
        "{what}; criterion {:?}",
        found.criterion
    );
    for (f, t) in found.switch_times.iter().zip(&truth) {
        assert_eq!(t.len(), modes - 1, "{what}");
        assert_eq!(f.len(), t.len(), "{what}");
        for (a, b) in f.iter().zip(t) {
            assert!(a.abs_diff(*b) <= 1, "{what}");
        }
    }
}

#[test]
fn pick_demos_give_the_five_modes_at_the_expert_switch_times() {
    for seed in [0, 1, 2] {
        check("pick", 5, seed);
    }
}

#[test]
fn block2d_pick_demos_give_the_two_modes_at_the_expert_switch_time() {
    for seed in [0, 1, 2] {
        check("block2d-pick", 2, seed);
    }
}

#[test]
fn block2d_push_demos_give_the_two_modes_at_the_expert_switch_time() {
    for seed in [0, 1, 2] {
        check("block2d-push", 2, seed);
    }
}
