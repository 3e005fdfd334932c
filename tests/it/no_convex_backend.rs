//! Without a convex backend compiled in, `sqp` and `bnb` (always compiled)
//! are typed "not compiled" errors naming the feature that would enable them.
#![cfg(not(any(feature = "clarabel", feature = "osqp", feature = "highs")))]

use modeplan::backends::{self, BackendId};
use modeplan::ir::{Problem, QuadExpr};
use modeplan::solver::SolveError;

#[test]
fn sqp_and_bnb_need_a_convex_backend() {
    for (id, name) in [(BackendId::Sqp, "sqp"), (BackendId::Bnb, "bnb")] {
        assert!(!id.is_compiled());
        let e = backends::backend(id).err().unwrap();
        assert_eq!(
            e,
            SolveError::NotCompiled {
                backend: name,
                feature: "clarabel"
            }
        );
    }
    // A MIQP needs bnb over a convex backend.
    let mut p = Problem::new();
    let z = p.add_binary("z");
    p.add_squared_cost(z - 0.5, 1.0);
    assert_eq!(
        backends::choose(&p).unwrap_err(),
        SolveError::NotCompiled {
            backend: "bnb",
            feature: "clarabel"
        }
    );
    // A MILP is HiGHS's first (bnb would take it too).
    let mut p = Problem::new();
    p.add_binary("z");
    assert_eq!(
        backends::choose(&p).unwrap_err(),
        SolveError::NotCompiled {
            backend: "highs",
            feature: "highs"
        }
    );
    let mut p = Problem::new();
    let x = p.add_free_var();
    let mut q = QuadExpr::new();
    q.add_quad(x, x, -1.0);
    p.add_quadratic_constraint(&q, -1.0);
    assert_eq!(
        backends::choose(&p).unwrap_err(),
        SolveError::NotCompiled {
            backend: "sqp",
            feature: "clarabel"
        }
    );
}
