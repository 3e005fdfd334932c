//! The CPLEX LP reader: no panic; an accepted file gives a valid problem
//! with one name per variable and row, which writes and reads back with the
//! same dimensions; small ones are solved with small limits and checked.
#![no_main]
use libfuzzer_sys::fuzz_target;
use modeplan::backends;
use modeplan::io::read_lp;
use modeplan_fuzz::{check_solution, small_options, small_settings};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(m) = read_lp(text) else {
        return;
    };
    let p = &m.problem;
    if let Err(e) = p.validate() {
        panic!("read_lp accepted an invalid problem: {e}");
    }
    assert_eq!(m.var_names.len(), p.num_vars());
    assert_eq!(m.linear_names.len(), p.linear().len());
    assert_eq!(m.quadratic_names.len(), p.quadratic().len());
    let written = p.write_lp();
    let back = match read_lp(&written) {
        Ok(b) => b,
        Err(e) => panic!("written LP does not read back: {e}\n{written}"),
    };
    // A quadratic row whose quadratic part cancels is written (and read
    // back) as a linear row: the same constraint.
    let rows = |p: &modeplan::ir::Problem| p.linear().len() + p.quadratic().len();
    let curved = |p: &modeplan::ir::Problem| p.quadratic().iter().filter(|q| !q.q_upper.is_empty()).count();
    assert_eq!(back.problem.num_vars(), p.num_vars());
    assert_eq!(rows(&back.problem), rows(p));
    assert_eq!(curved(&back.problem), curved(p));
    if p.num_vars() <= 8 {
        if let Ok(id) = backends::choose(p) {
            let (settings, options) = (small_settings(), small_options());
            let request = backends::SolveRequest::new(p)
                .backend(id)
                .settings(&settings)
                .options(&options);
            if let Ok(sol) = request.solve() {
                check_solution(p, &sol);
            }
        }
    }
});
