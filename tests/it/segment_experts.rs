//! Automatic segmentation of the built-in experts' demonstrations: the
//! number of segments is the expert's number of modes and every switch
//! time is the expert's own (where its reference changes phase), within
//! two steps on the realistic demonstrations (speed ramps, varied
//! durations, a lagging controller, 1 mm noise: the lag moves the physical
//! switch one or two steps after the reference's) and one on the
//! idealised ones.
#![cfg(feature = "sim")]
use modeplan::envs::{make_demos_with, ExpertStyle};
use modeplan::segment::{segment_demos, Abscissa, SegmentSettings};

fn check(
    task: &str,
    modes: usize,
    seed: u64,
    style: &ExpertStyle,
    settings: &SegmentSettings,
) -> Result<(), String> {
    let mut set = make_demos_with(task, 5, seed, style).unwrap();
    let found = segment_demos(&mut set, settings).unwrap();
    let tolerance = if style.realistic { 2 } else { 1 };
    let truth: Vec<Vec<usize>> = set
        .demos
        .iter()
        .map(|d| d.expert_switch_times.clone().unwrap_or_default())
        .collect();
    let what = format!(
        "{task}, seed {seed}: found {:?}, expert {truth:?}",
        found.switch_times
    );
    if found.num_segments != modes {
        return Err(format!(
            "{what}: {} segments; criterion {:?}",
            found.num_segments, found.criterion
        ));
    }
    for (f, t) in found.switch_times.iter().zip(&truth) {
        assert_eq!(t.len(), modes - 1, "{what}");
        if f.iter().zip(t).any(|(a, b)| a.abs_diff(*b) > tolerance) {
            return Err(what);
        }
    }
    Ok(())
}

fn both_styles(task: &str, modes: usize, seeds: std::ops::Range<u64>) {
    let settings = SegmentSettings::default();
    for seed in seeds {
        for style in [ExpertStyle::default(), ExpertStyle::ideal()] {
            check(task, modes, seed, &style, &settings).unwrap();
        }
    }
}

#[test]
fn pick_demos_give_the_five_modes_at_the_expert_switch_times() {
    both_styles("pick", 5, 0..5);
}

#[test]
fn block2d_pick_demos_give_the_two_modes_at_the_expert_switch_time() {
    both_styles("block2d-pick", 2, 0..3);
}

#[test]
fn block2d_push_demos_give_the_two_modes_at_the_expert_switch_time() {
    both_styles("block2d-push", 2, 0..3);
}

#[test]
fn a_realistic_reach_is_one_mode() {
    both_styles("reach", 1, 0..3);
}

#[test]
fn lines_in_time_break_at_the_speed_ramps() {
    // The paper's piecewise-linear fit in time splits ramped phases or
    // misplaces their switches (by up to 5 steps): the reason the default
    // draws its lines along the path.
    let in_time = SegmentSettings {
        abscissa: Abscissa::Time,
        ..Default::default()
    };
    for seed in 0..3 {
        // Wrong count or switches more than 2 steps off.
        check("pick", 5, seed, &ExpertStyle::default(), &in_time).unwrap_err();
        check("pick", 5, seed, &ExpertStyle::ideal(), &in_time).unwrap();
    }
}
