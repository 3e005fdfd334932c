//! Fixtures shared by the integration tests.
use modeplan::backends::BackendId;
use modeplan::learn::ModeModel;
use modeplan::task::CostSpec;

/// A 1-D point mass (features `p`, `v`) with mode 0 "stay" (`p' = p`,
/// `v' = 0`) and mode 1 "move" (`p' = p + v`), cost `sum v^2`.
pub fn point_mass() -> ModeModel {
    ModeModel::from_rows(
        vec!["p".into(), "v".into()],
        vec![
            (
                "stay".into(),
                vec![vec![1.0, 0.0, -1.0, 0.0], vec![0.0, 0.0, 0.0, 1.0]],
            ),
            ("move".into(), vec![vec![1.0, 1.0, -1.0, 0.0]]),
        ],
        Some(CostSpec {
            squared: vec![1],
            differences: vec![],
        }),
    )
}

/// A free 2-D point: `p_{t+1} = p_t + v_t` on both axes (features x, y,
/// vx, vy), with the squared velocities as cost.
pub fn free_point() -> ModeModel {
    let k = 4;
    let cont = |a: usize| {
        let mut r = vec![0.0; 2 * k];
        r[a] = 1.0;
        r[a + 2] = 1.0;
        r[k + a] = -1.0;
        r
    };
    let m = ModeModel::from_rows(
        vec!["x".into(), "y".into(), "vx".into(), "vy".into()],
        vec![("free".into(), vec![cont(0), cont(1)])],
        Some(CostSpec {
            squared: vec![2, 3],
            differences: vec![],
        }),
    );
    m.validate().unwrap();
    m
}

/// Runs the `modeplan` binary with `args` (in `dir` when given, with the
/// environment variables `env` set) and returns its output.
pub fn modeplan(
    dir: Option<&std::path::Path>,
    env: &[(&str, String)],
    args: &[&str],
) -> std::process::Output {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_modeplan"));
    cmd.args(args);
    if let Some(dir) = dir {
        cmd.current_dir(dir);
    }
    for (k, v) in env {
        cmd.env(k, v);
    }
    cmd.output().expect("the binary runs")
}

/// The convex backend that `sqp` and `bnb` should run on in this build:
/// clarabel when it is compiled in, else osqp.
#[allow(dead_code)] // not every feature set compiles the modules that use it
pub fn convex_backend_of_this_build() -> BackendId {
    if cfg!(feature = "clarabel") {
        BackendId::Clarabel
    } else {
        BackendId::Osqp
    }
}

/// `(b_{t+1} - b_t) - (g_{t+1} - g_t) = 0` on each axis of Pick's features
/// (gripper xyz, block xyz, opening): the carried block moves with the
/// gripper.
#[cfg(feature = "sim")]
pub fn pick_carry_relation() -> Vec<Vec<f64>> {
    (0..3)
        .map(|a| {
            let mut r = vec![0.0; 14];
            r[a] = 1.0;
            r[3 + a] = -1.0;
            r[7 + a] = -1.0;
            r[10 + a] = 1.0;
            r
        })
        .collect()
}

/// Mean per-step distance (every feature) between the demonstrations of
/// `held` and the model's reconstructions of them, each with its own
/// switch times.
#[cfg(feature = "sim")]
pub fn mean_step_error(m: &ModeModel, held: &modeplan::task::DemoSet) -> f64 {
    let reg = modeplan::learn::TrainSettings::default().regularization;
    let per_demo = held.demos.iter().map(|d| {
        let r = modeplan::learn::reconstruct(m, d, &held.cost, reg).unwrap();
        r.iter()
            .zip(&d.states)
            .map(|(a, b)| a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt())
            .sum::<f64>()
            / r.len() as f64
    });
    per_demo.sum::<f64>() / held.demos.len() as f64
}
