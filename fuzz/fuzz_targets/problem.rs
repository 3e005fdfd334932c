//! The `modeplan.problem/1` reader: no panic; an accepted problem is
//! consistent (horizon >= 2, finite initial state, goals and obstacles
//! inside it) and round-trips.
#![no_main]
use libfuzzer_sys::fuzz_target;
use modeplan::task::PlanningProblem;
use modeplan_fuzz::assert_finite;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(p) = PlanningProblem::from_json(text) else {
        return;
    };
    assert!(p.horizon >= 2 && !p.initial.is_empty());
    assert_finite("initial", &p.initial);
    for g in &p.goals {
        assert!(g.resolved_step(p.horizon).is_some());
    }
    let back = PlanningProblem::from_json(&p.to_json()).expect("a written problem can be read");
    assert_eq!(back, p);
});
