//! The `modeplan.demos/1` reader: no panic; an accepted file is
//! consistent (k numbers per row, finite, goals inside the demo) and
//! survives writing and reading back unchanged.
#![no_main]
use libfuzzer_sys::fuzz_target;
use modeplan::task::DemoSet;
use modeplan_fuzz::assert_finite;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(set) = DemoSet::from_json(text) else {
        return;
    };
    let k = set.num_features();
    assert!(k >= 1 && !set.demos.is_empty());
    for d in &set.demos {
        assert!(d.len() >= 2);
        for row in &d.states {
            assert_eq!(row.len(), k);
            assert_finite("state", row);
        }
        for g in &d.goals {
            assert!(g.resolved_step(d.len()).is_some());
        }
    }
    let written = set.to_json().expect("an accepted set can be written");
    let back = DemoSet::from_json(&written).expect("a written set can be read");
    assert_eq!(back, set);
});
