//! IR building, validation, the chooser and a solve with small limits on
//! arbitrary small problems: no panic, bounded work, and a solved result is
//! finite, of the right length, feasible and with a consistent objective;
//! on equality-only problems `kkt` and clarabel agree.
#![no_main]
use libfuzzer_sys::fuzz_target;
use modeplan::backends::{self, BackendId, SolveRequest};
use modeplan::ir::Problem;
use modeplan::solver::{Settings, Status};
use modeplan_fuzz::{check_solution, decode_problem, small_options, small_settings, tame, Bytes};

/// Equality-only problems with tame numbers: `kkt` and the interior-point
/// backend must agree on solvability and on the optimal value.
fn differential(p: &Problem) {
    if !BackendId::Clarabel.is_compiled() || !tame(p) {
        return;
    }
    let settings = Settings::default();
    let (Ok(a), Ok(b)) = (
        SolveRequest::new(p)
            .backend(BackendId::Kkt)
            .settings(&settings)
            .solve(),
        SolveRequest::new(p)
            .backend(BackendId::Clarabel)
            .settings(&settings)
            .solve(),
    ) else {
        return;
    };
    let verdict = |s: Status| matches!(s, Status::PrimalInfeasible | Status::DualInfeasible);
    if (a.is_solved() && verdict(b.status)) || (b.is_solved() && verdict(a.status)) {
        panic!("kkt says {}, clarabel says {}: {p:?}", a.status, b.status);
    }
    if a.status == Status::Optimal && b.status == Status::Optimal {
        let scale = 1.0 + a.objective.abs().max(b.objective.abs());
        assert!(
            (a.objective - b.objective).abs() <= 1e-4 * scale,
            "kkt objective {} vs clarabel {}",
            a.objective,
            b.objective
        );
    }
}

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes::new(data);
    let p = decode_problem(&mut b);
    let valid = p.validate().is_ok();
    let settings = small_settings();
    let options = small_options();
    let chosen = backends::choose(&p);
    if valid && matches!(chosen, Ok(BackendId::Kkt)) {
        differential(&p);
    }
    // A second, named backend (it may refuse the problem with an error).
    let named = BackendId::ALL[b.below(BackendId::ALL.len())];
    for id in chosen.ok().into_iter().chain([named]) {
        let start = std::time::Instant::now();
        let result = SolveRequest::new(&p)
            .backend(id)
            .settings(&settings)
            .options(&options)
            .solve();
        if std::env::var_os("FUZZ_DEBUG").is_some() {
            eprintln!(
                "{id}: {:?} in {:?}\n{p:?}",
                result.as_ref().map(|s| (s.status, s.iterations)),
                start.elapsed()
            );
        }
        match result {
            Ok(sol) => {
                assert!(valid, "{id} solved an invalid problem: {:?}", p.validate());
                check_solution(&p, &sol);
            }
            Err(_) => {}
        }
        assert!(
            start.elapsed().as_secs_f64() < 5.0,
            "{id} took {:?} with small limits",
            start.elapsed()
        );
    }
});
