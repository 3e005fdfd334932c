//! The `modeplan.model/1` reader: no panic; an accepted model has modes,
//! rows of 2k finite numbers and valid mode indices, and round-trips.
#![no_main]
use libfuzzer_sys::fuzz_target;
use modeplan::learn::ModeModel;
use modeplan_fuzz::assert_finite;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(m) = ModeModel::from_json(text) else {
        return;
    };
    let k = m.k();
    assert!(k >= 1 && !m.modes.is_empty());
    for c in m.modes.iter().chain(&m.fixed) {
        for row in &c.w {
            assert_eq!(row.len(), 2 * k);
            assert_finite("W", row);
        }
    }
    assert!(m.mode_sequence.iter().all(|&i| i < m.modes.len()));
    let back = ModeModel::from_json(&m.to_json()).expect("a written model can be read");
    assert_eq!(back, m);
});
