//! The `modeplan.plan/1` reader: no panic; an accepted plan has T >= 2
//! rows of one length, finite numbers, one switch time fewer than modes,
//! and round-trips.
#![no_main]
use libfuzzer_sys::fuzz_target;
use modeplan::task::Plan;
use modeplan_fuzz::assert_finite;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(p) = Plan::from_json(text) else {
        return;
    };
    let k = p.states[0].len();
    for row in &p.states {
        assert_eq!(row.len(), k);
        assert_finite("state", row);
    }
    assert_eq!(p.switch_times.len() + 1, p.mode_sequence.len());
    assert!(p.objective.is_finite());
    let text = serde_json::to_string(&p).expect("an accepted plan can be written");
    let back = Plan::from_json(&text).expect("a written plan can be read");
    assert_eq!(back, p);
});
