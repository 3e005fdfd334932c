//! The lazy obstacle rounds of a node: obstacles imposed only where the
//! last trajectory entered them, in the node's obstacle form.
use super::faces::{face_ends, face_of, flip_broken_faces, refit_faces, Faces};
use super::{ObstacleForm, PlanError, FEASIBILITY_TOL, MAX_OBSTACLE_ROUNDS};
use crate::ir::Problem;
use crate::solver::{Solution, Status, WarmStart};
use crate::task::Obstacle;
use crate::traj;

/// Which obstacle points are imposed: per obstacle, the steps and the
/// points between steps.
type Active<'a> = (&'a [Vec<bool>], &'a [Vec<bool>], usize);

/// Weight per unit of violation (m) of a face as an exact penalty: far above
/// any trajectory cost per metre, so a face that can be met is met.
pub const ELASTIC_WEIGHT: f64 = 1e3;

/// Times the faces are chosen again from the least-breaking trajectory in
/// one round.
pub const ELASTIC_ROUNDS: usize = 3;

/// `base` with the obstacles imposed at the active points. The face form
/// uses the faces already chosen and chooses the missing ones from the
/// trajectory `x`: per move, or per pass through the obstacle when `runs`;
/// with `elastic`, each face as an exact penalty of that weight per unit
/// of violation ([`traj::add_obstacle_halfspace_elastic_at`]). A face is
/// imposed once per step, however many of the step's points chose it.
fn with_obstacles(
    base: &Problem,
    l: &traj::Layout,
    obstacles: &[Obstacle],
    form: ObstacleForm,
    (active, active_mid, per_move): Active<'_>,
    faces: &mut Faces,
    (x, runs, elastic): (&[f64], bool, Option<f64>),
) -> Result<Problem, PlanError> {
    let mut p = base.clone();
    let mut imposed = std::collections::HashSet::new();
    for (o, obs) in obstacles.iter().enumerate() {
        for at in active_points(&active[o], &active_mid[o], per_move) {
            match form {
                // `impose_lazily` resolves `Auto`; it never reaches here.
                ObstacleForm::Nonconvex | ObstacleForm::Auto => {
                    traj::add_obstacle_nonconvex_at(&mut p, l, obs, at)?;
                }
                ObstacleForm::Disjunctive => {
                    traj::add_obstacle_bigm_at(&mut p, l, obs, at)?;
                }
                ObstacleForm::Faces => {
                    let ends = face_ends(at);
                    let h = faces.entry((o, at)).or_insert_with(|| {
                        let span = if runs {
                            run(obs, x, l.features, l.steps, per_move, at)
                        } else {
                            ends.clone()
                        };
                        face_of(obs, x, l.features, &span)
                    });
                    for end in ends {
                        // A face shared by a step and the moves on either
                        // side (and the points of one move) is one row: the
                        // same half-space twice makes the QP degenerate.
                        let key = (
                            o,
                            end,
                            h.0.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                            h.1.to_bits(),
                        );
                        if !imposed.insert(key) {
                            continue;
                        }
                        match elastic {
                            Some(w) => {
                                traj::add_obstacle_halfspace_elastic_at(&mut p, l, obs, end, h, w)?;
                            }
                            None => {
                                traj::add_obstacle_halfspace_at(&mut p, l, obs, end, h)?;
                            }
                        }
                    }
                }
            }
        }
    }
    Ok(p)
}

/// The steps of the pass through `obs` that the point `at` of `x` is part
/// of: the run of consecutive steps and moves (checked at `per_move`
/// points) around it inside `obs`.
fn run(
    obs: &Obstacle,
    x: &[f64],
    k: usize,
    steps: usize,
    per_move: usize,
    at: traj::Along,
) -> Vec<traj::Along> {
    let step_inside = |t: usize| inside_at(obs, x, k, traj::Along::Step(t));
    let move_inside =
        |t: usize| (0..per_move).any(|q| inside_at(obs, x, k, between(t * per_move + q, per_move)));
    let (mut a, mut b) = match at {
        traj::Along::Step(t) => (t, t),
        traj::Along::Between(t, ..) => (t, t + 1),
    };
    while a > 0 && (step_inside(a - 1) || move_inside(a - 1)) {
        a -= 1;
    }
    while b + 1 < steps && (step_inside(b + 1) || move_inside(b)) {
        b += 1;
    }
    (a..=b).map(traj::Along::Step).collect()
}

/// The `i`-th point between steps, `per_move` of them evenly spaced on
/// every move (`per_move >= 1`).
fn between(i: usize, per_move: usize) -> traj::Along {
    traj::Along::Between(i / per_move, i % per_move + 1, per_move + 1)
}

/// Every point checked against obstacles: the steps after the fixed
/// initial one, then the points between steps.
fn checked_points(steps: usize, per_move: usize) -> impl Iterator<Item = traj::Along> {
    (1..steps)
        .map(traj::Along::Step)
        .chain((0..steps.saturating_sub(1) * per_move).map(move |i| between(i, per_move)))
}

/// The points an obstacle is imposed at: the active steps (never step 0,
/// the fixed initial state), then the active points between steps.
fn active_points(steps: &[bool], midpoints: &[bool], per_move: usize) -> Vec<traj::Along> {
    let n = steps.len();
    (1..n)
        .filter(|&t| steps[t])
        .map(traj::Along::Step)
        .chain(
            (0..midpoints.len())
                .filter(|&i| midpoints[i])
                .map(|i| between(i, per_move)),
        )
        .collect()
}

/// Moves a warm-start point off an obstacle's centre along each
/// coordinate where it sits at the centre (there the non-convex constraint
/// has no gradient), as [`Obstacle::off_centre_shifts`] says, at both ends
/// of a move for a point between steps.
fn nudge_off_centre(x: &mut [f64], k: usize, o: &Obstacle, at: traj::Along) {
    let steps = match at {
        traj::Along::Step(t) => t..t + 1,
        traj::Along::Between(t, ..) => t..t + 2,
    };
    for (feature, shift) in o.off_centre_shifts(|f| at.value(x, k, f)) {
        for t in steps.clone() {
            if let Some(v) = x.get_mut(t * k + feature) {
                *v += shift;
            }
        }
    }
}

/// Whether a point of the row-major trajectory `x` lies inside `o`.
fn inside_at(o: &Obstacle, x: &[f64], k: usize, at: traj::Along) -> bool {
    o.contains_by(|f| at.value(x, k, f), 0.0)
}

/// How close (a fraction of each of its extents) a seed's point must come
/// to an obstacle for the first round to impose it there.
pub const SEED_MARGIN: f64 = 0.25;

/// Whether a point of the row-major trajectory `x` lies inside `o` grown by
/// [`SEED_MARGIN`] of its smallest extent.
fn near_at(o: &Obstacle, x: &[f64], k: usize, at: traj::Along) -> bool {
    let (_, _, ext) = o.axes();
    let size = ext.iter().copied().fold(f64::INFINITY, f64::min);
    o.contains_by(|f| at.value(x, k, f), -SEED_MARGIN * size)
}

/// Whether a point of `x` lies deeper inside `o` than the constraints'
/// tolerance ([`FEASIBILITY_TOL`]): a point on a face (a gripper touching
/// the block it pushes) is met to the solver's tolerance, not exactly.
fn inside_beyond_tolerance(o: &Obstacle, x: &[f64], k: usize, at: traj::Along) -> bool {
    o.contains_by(|f| at.value(x, k, f), FEASIBILITY_TOL)
}

/// Whether a trajectory meets the node's mode rows.
pub(super) type ModesHold<'a> = dyn Fn(&[f64]) -> bool + 'a;

/// How a node solves one of its problems (warm-started or not).
pub(super) type SolveFn<'a> = dyn Fn(&Problem, Option<&WarmStart>) -> Result<Solution, PlanError> + 'a;

/// The lazy obstacle rounds of a node: from the obstacle-free solution
/// `sol` of `base`, impose each obstacle at the steps (and their
/// neighbours) whose point lies inside it, and at the points between
/// consecutive steps (`per_move` per move) that lie inside it (a straight
/// move between two clear steps can cut through an obstacle), and solve
/// again, warm-starting from the last trajectory, until no point is inside
/// any obstacle (at most [`MAX_OBSTACLE_ROUNDS`] rounds). Returns the last
/// problem and its solution.
///
/// With a `seed` (a warm-start trajectory, row-major), the first round also
/// imposes every obstacle at the points where the seed passes within
/// [`SEED_MARGIN`] of its extents (where a previous plan went round it),
/// and the non-convex form starts from the seed rather than from the
/// obstacle-free solution: a replan from a plan that already avoided the
/// obstacles then needs one round.
///
/// With a seed, the non-convex form first tries the face form with the
/// faces the seed's points chose (the seed's side of every obstacle: a
/// convex QP per round, exact on those faces); only when its point is not
/// clear of the obstacles, breaks a constraint or breaks the modes
/// (`modes_hold` false) does it run its own rounds, from the seed.
///
/// With `fallback` ([`PlanSettings::disjunctive_fallback`](super::PlanSettings::disjunctive_fallback)),
/// when the non-convex rounds end without a point that would be certified
/// (the SQP is local: round a box across the path it can stall, locally
/// infeasible, where the way round is far from its start), the node is
/// solved again in the disjunctive form (branch and bound over the
/// faces); its point is taken only if it would be certified, and
/// otherwise the SQP's point, with its reason, stands.
pub(super) fn impose_lazily(
    base: &Problem,
    sol: Solution,
    l: &traj::Layout,
    obstacles: &[Obstacle],
    (form, per_move, fallback): (ObstacleForm, usize, bool),
    solve: &SolveFn<'_>,
    (seed, modes_hold): (Option<&[f64]>, &ModesHold<'_>),
) -> Result<(Problem, Solution), PlanError> {
    let form = form.for_obstacles(obstacles);
    match form {
        ObstacleForm::Disjunctive => {
            return disjunctive(base, sol, l, obstacles, per_move, solve, (seed, modes_hold));
        }
        ObstacleForm::Faces => {
            return rounds(
                base,
                sol,
                l,
                obstacles,
                (form, per_move),
                solve,
                (seed, modes_hold),
            );
        }
        ObstacleForm::Nonconvex | ObstacleForm::Auto => {}
    }
    if let Some(x) = seed.filter(|x| x.len() >= l.len()) {
        let faces = (ObstacleForm::Faces, per_move);
        let (p, s) = rounds(
            base,
            sol.clone(),
            l,
            obstacles,
            faces,
            solve,
            (Some(x), modes_hold),
        )?;
        if passes(&p, &s, l, obstacles, per_move, modes_hold) {
            return Ok((p, s));
        }
    }
    let nonconvex = (ObstacleForm::Nonconvex, per_move);
    let again = fallback.then(|| sol.clone());
    let (p, s) = rounds(base, sol, l, obstacles, nonconvex, solve, (seed, modes_hold))?;
    let Some(sol) = again.filter(|_| !passes(&p, &s, l, obstacles, per_move, modes_hold)) else {
        return Ok((p, s));
    };
    // The SQP is local: it can stall, locally infeasible, where the
    // way round an obstacle is far from where it started. Branch and
    // bound over the faces is not; its plan is taken only if it passes,
    // and otherwise the SQP's point (and its reason) stands.
    match disjunctive(base, sol, l, obstacles, per_move, solve, (seed, modes_hold)) {
        Ok((pd, sd)) if passes(&pd, &sd, l, obstacles, per_move, modes_hold) => Ok((pd, sd)),
        _ => Ok((p, s)),
    }
}

/// Whether `s` (a solve of `p`) would be certified: a status that leaves a
/// point, a complete finite point clear of the obstacles that meets every
/// constraint and the modes.
fn passes(
    p: &Problem,
    s: &Solution,
    l: &traj::Layout,
    obstacles: &[Obstacle],
    per_move: usize,
    modes_hold: &ModesHold<'_>,
) -> bool {
    let clear = s.x.len() >= l.len()
        && s.x.iter().all(|v| v.is_finite())
        && points_inside(obstacles, &s.x, l, per_move) == 0;
    crate::task::PlanStatus::certified(s.status).is_some()
        && clear
        && p.max_violation(&s.x) <= FEASIBILITY_TOL
        && modes_hold(&s.x)
}

/// The disjunctive form, seeded by the face form: the face rounds give a
/// clear trajectory; the disjunctions (one binary per face) are imposed at
/// every checked point that trajectory passes within [`SEED_MARGIN`] of an
/// obstacle, on the workspace box ([`bound_workspace`]: finite big-M), and
/// branch and bound starts from that trajectory with the faces it took as
/// its incumbent, so it only improves on it and states its gap. When the
/// face form finds no certified point, the lazy disjunctive rounds run
/// as before.
fn disjunctive(
    base: &Problem,
    sol: Solution,
    l: &traj::Layout,
    obstacles: &[Obstacle],
    per_move: usize,
    solve: &SolveFn<'_>,
    (seed, modes_hold): (Option<&[f64]>, &ModesHold<'_>),
) -> Result<(Problem, Solution), PlanError> {
    let faces = (ObstacleForm::Faces, per_move);
    let (pf, sf) = rounds(base, sol.clone(), l, obstacles, faces, solve, (seed, modes_hold))?;
    if !passes(&pf, &sf, l, obstacles, per_move, modes_hold) {
        return rounds(
            base,
            sol,
            l,
            obstacles,
            (ObstacleForm::Disjunctive, per_move),
            solve,
            (seed, modes_hold),
        );
    }
    let x = &sf.x[..l.len()];
    let mut p = base.clone();
    bound_workspace(&mut p, l, obstacles, x);
    // Every imposed point's binaries, and the face of each that `x` takes.
    type Chosen = (
        std::collections::HashSet<(usize, traj::Along)>,
        Vec<(crate::ir::VarId, f64)>,
    );
    let mut chosen: Chosen = Default::default();
    let impose = |p: &mut Problem,
                  (imposed, chosen): &mut Chosen,
                  o: usize,
                  at: traj::Along|
     -> Result<(), PlanError> {
        if !imposed.insert((o, at)) {
            return Ok(());
        }
        let obs = &obstacles[o];
        let (_, center, half) = obs.axes();
        let (zs, _) = traj::add_obstacle_bigm_at(p, l, obs, at)?;
        let q = obs.point(|f| at.value(x, l.features, f)).unwrap_or_default();
        // The face the trajectory is furthest outside of: z = 1 there.
        let margin = |i: usize| {
            let (j, side) = (i / 2, if i % 2 == 0 { -1.0 } else { 1.0 });
            side * (q.get(j).copied().unwrap_or(0.0) - center[j]) - half[j]
        };
        let best = (0..zs.len())
            .max_by(|&a, &b| margin(a).total_cmp(&margin(b)))
            .unwrap_or(0);
        chosen.extend(
            zs.iter()
                .enumerate()
                .map(|(i, z)| (*z, if i == best { 1.0 } else { 0.0 })),
        );
        Ok(())
    };
    for (o, obs) in obstacles.iter().enumerate() {
        for at in checked_points(l.steps, per_move).filter(|&at| near_at(obs, x, l.features, at)) {
            impose(&mut p, &mut chosen, o, at)?;
        }
    }
    let mut s;
    let mut round = 0;
    loop {
        // The incumbent: the face trajectory with the faces it takes.
        let mut warm = x.to_vec();
        warm.resize(p.num_vars(), 0.0);
        for &(z, v) in &chosen.1 {
            warm[z.index()] = v;
        }
        let start = WarmStart {
            x: warm,
            duals: Default::default(),
        };
        s = solve(&p, Some(&start))?;
        round += 1;
        if s.x.len() < l.len() || round >= MAX_OBSTACLE_ROUNDS {
            break;
        }
        // Points the improved trajectory moved into an obstacle get their
        // disjunctions too, and the tree runs again.
        let inside: Vec<(usize, traj::Along)> = obstacles
            .iter()
            .enumerate()
            .flat_map(|(o, obs)| {
                let sx = &s.x;
                checked_points(l.steps, per_move)
                    .filter(move |&at| inside_beyond_tolerance(obs, sx, l.features, at))
                    .map(move |at| (o, at))
            })
            .collect();
        if inside.is_empty() {
            break;
        }
        for (o, at) in inside {
            impose(&mut p, &mut chosen, o, at)?;
        }
    }
    Ok((p, s))
}

/// Bounds every variable of a feature that an obstacle's point uses
/// (its features and those it is relative to) by the workspace box: the
/// range of `x` over the steps, grown by half its size and by twice the
/// obstacles' largest extent on each side. The disjunctive form's big-M
/// then come out finite and tight.
pub(super) fn bound_workspace(p: &mut Problem, l: &traj::Layout, obstacles: &[Obstacle], x: &[f64]) {
    let grow = 2.0 * obstacles.iter().flat_map(|o| o.axes().2).fold(0.0, f64::max);
    let mut features: Vec<usize> = obstacles
        .iter()
        .flat_map(|o| {
            o.axes()
                .0
                .iter()
                .chain(o.relative_to())
                .copied()
                .collect::<Vec<_>>()
        })
        .collect();
    features.sort_unstable();
    features.dedup();
    for f in features.into_iter().filter(|&f| f < l.features) {
        let values = (0..l.steps).filter_map(|t| x.get(t * l.features + f).copied());
        let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        if !(lo.is_finite() && hi.is_finite()) {
            continue;
        }
        let pad = 0.5 * (hi - lo) + grow;
        for t in 0..l.steps {
            p.set_bounds(crate::ir::VarId(t * l.features + f), lo - pad, hi + pad);
        }
    }
}

/// [`impose_lazily`]'s rounds in one form; the seed's points choose the
/// first round's faces.
fn rounds(
    base: &Problem,
    mut sol: Solution,
    l: &traj::Layout,
    obstacles: &[Obstacle],
    (form, per_move): (ObstacleForm, usize),
    solve: &SolveFn<'_>,
    (mut seed, modes_hold): (Option<&[f64]>, &ModesHold<'_>),
) -> Result<(Problem, Solution), PlanError> {
    let mut p = base.clone();
    // Obstacles are added lazily: solve without them, then impose each
    // obstacle at the steps (and their neighbours) whose point lies inside
    // it, and at the points between consecutive steps
    // (`checks_per_move` per move) that lie inside it (a straight move
    // between two clear steps can cut through an obstacle),
    // warm-starting from the last trajectory, until no point is inside
    // any obstacle (at most `MAX_OBSTACLE_ROUNDS` rounds).
    let n_obs = obstacles.len();
    let mut active: Vec<Vec<bool>> = vec![vec![false; l.steps]; n_obs];
    let mut active_mid: Vec<Vec<bool>> = vec![vec![false; l.steps.saturating_sub(1) * per_move]; n_obs];
    let mut faces = Faces::default();
    let mut refitted = false;
    for _round in 0..MAX_OBSTACLE_ROUNDS {
        if sol.x.len() < l.len() {
            break;
        }
        let mut added = refitted;
        let seed_now = seed.take().filter(|x| x.len() >= l.len());
        for (o, obs) in obstacles.iter().enumerate() {
            for t in 1..l.steps {
                if inside_at(obs, &sol.x, l.features, traj::Along::Step(t)) {
                    let (lo, hi) = (t.saturating_sub(1).max(1), (t + 2).min(l.steps));
                    for a in &mut active[o][lo..hi] {
                        added |= !*a;
                        *a = true;
                    }
                }
            }
            for (i, a) in active_mid[o].iter_mut().enumerate() {
                if inside_at(obs, &sol.x, l.features, between(i, per_move)) {
                    added |= !*a;
                    *a = true;
                }
            }
        }
        if !added {
            break;
        }
        // A seed adds the points where it went round an obstacle (only
        // when the rounds run at all: a clear obstacle-free solution is optimal).
        if let Some(x) = seed_now {
            for (o, obs) in obstacles.iter().enumerate() {
                for (t, a) in active[o].iter_mut().enumerate().skip(1) {
                    *a |= near_at(obs, x, l.features, traj::Along::Step(t));
                }
                for (i, a) in active_mid[o].iter_mut().enumerate() {
                    *a |= near_at(obs, x, l.features, between(i, per_move));
                }
            }
        }
        let impose = |faces: &mut Faces, x: &[f64], runs: bool, elastic: Option<f64>| {
            with_obstacles(
                base,
                l,
                obstacles,
                form,
                (&active, &active_mid, per_move),
                faces,
                (x, runs, elastic),
            )
        };
        let from = seed_now.unwrap_or(&sol.x);
        p = impose(&mut faces, from, false, None)?;
        let warm = (form == ObstacleForm::Nonconvex && from.len() >= l.len()).then(|| {
            let mut x = from[..l.len()].to_vec();
            for (o, obs) in obstacles.iter().enumerate() {
                for at in active_points(&active[o], &active_mid[o], per_move) {
                    nudge_off_centre(&mut x, l.features, obs, at);
                }
            }
            WarmStart {
                x,
                duals: Default::default(),
            }
        });
        let prev = std::mem::take(&mut sol.x);
        sol = solve(&p, warm.as_ref())?;
        // Faces chosen one move at a time can put the two moves next to a
        // step on opposite sides of an obstacle (a straight path through
        // its middle); then every face is chosen again, one per pass
        // through the obstacle, from the last trajectory.
        if form == ObstacleForm::Faces && sol.status == Status::PrimalInfeasible && prev.len() >= l.len() {
            faces.clear();
            p = impose(&mut faces, &prev, true, None)?;
            sol = solve(&p, None)?;
        }
        // Faces that no trajectory meets together (a point held below an
        // overhang on one face and on top of a block on another at the
        // next step) are chosen again from the trajectory that breaks the
        // faces least: the same faces as exact penalties
        // ([`ELASTIC_WEIGHT`]), which keep every other constraint.
        let mut elastic = 0;
        let stuck = |sol: &Solution| {
            matches!(sol.status, Status::PrimalInfeasible | Status::NumericalError)
                || (sol.is_solved() && sol.x.len() >= l.len() && !modes_hold(&sol.x))
        };
        while form == ObstacleForm::Faces && prev.len() >= l.len() && stuck(&sol) && elastic < ELASTIC_ROUNDS
        {
            elastic += 1;
            let soft = impose(&mut faces, &prev, false, Some(ELASTIC_WEIGHT))?;
            let near = solve(&soft, None)?;
            if !near.is_solved() || near.x.len() < l.len() {
                break;
            }
            if !flip_broken_faces(&mut faces, obstacles, &near.x, l.features) {
                break;
            }
            p = impose(&mut faces, &near.x, false, None)?;
            sol = solve(&p, None)?;
        }
        refitted = form == ObstacleForm::Faces
            && sol.is_solved()
            && sol.x.len() >= l.len()
            && refit_faces(&mut faces, obstacles, &sol.x, l.features);
    }
    Ok((p, sol))
}

/// How many checked points of the trajectory `x` (per obstacle) lie deeper
/// inside an obstacle than the constraints' tolerance; 0 when it is clear.
pub(super) fn points_inside(obstacles: &[Obstacle], x: &[f64], l: &traj::Layout, per_move: usize) -> usize {
    obstacles
        .iter()
        .map(|obs| {
            checked_points(l.steps, per_move)
                .filter(|&at| inside_beyond_tolerance(obs, x, l.features, at))
                .count()
        })
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_point_on_a_face_is_clear_within_the_tolerance() {
        let b = Obstacle::cuboid(vec![0, 1], vec![0.0, 0.0], vec![0.08, 0.1]);
        let s = Obstacle::sphere(vec![0, 1], vec![0.0, 0.0], 0.08);
        // A contact met to the solver's tolerance (2e-12 inside) ...
        let touching = [-0.08 + 2e-12, 0.0];
        for o in [&b, &s] {
            assert!(o.contains_by(|f| touching.get(f).copied(), 0.0));
            assert!(!inside_at(o, &[0.0, 0.0, -0.2, 0.0], 2, traj::Along::Step(1)));
            assert!(!inside_beyond_tolerance(o, &touching, 2, traj::Along::Step(0)));
            // ... but not a point 1e-4 inside.
            let deeper = [-0.08 + 1e-4, 0.0];
            assert!(inside_beyond_tolerance(o, &deeper, 2, traj::Along::Step(0)));
        }
    }

    #[test]
    fn a_face_chosen_by_a_step_and_the_moves_around_it_is_one_row() {
        // A point moving along x = -0.5 under a box at the origin: every
        // step and every checked point between steps is inside it and
        // leaves it through the face x <= -0.1.
        let (steps, k, per_move) = (4, 2, 3);
        let l = traj::Layout::new(steps, k);
        let obs = Obstacle::cuboid(vec![0, 1], vec![0.0, 0.0], vec![0.1, 1.0]);
        let x: Vec<f64> = (0..steps).flat_map(|t| [-0.09, 0.1 * t as f64]).collect();
        let active = vec![vec![true; steps]];
        let active_mid = vec![vec![true; (steps - 1) * per_move]];
        let base = l.new_problem();
        let mut faces = Faces::default();
        let p = with_obstacles(
            &base,
            &l,
            std::slice::from_ref(&obs),
            ObstacleForm::Faces,
            (&active, &active_mid, per_move),
            &mut faces,
            (&x, false, None),
        )
        .unwrap();
        // 3 steps and 9 points between them all chose one face ...
        assert_eq!(faces.len(), 3 + 9);
        assert!(faces.values().all(|h| h == faces.values().next().unwrap()));
        // ... which holds once at each of the steps 1, 2 and 3, and at the
        // points of the first move (its start is the fixed initial state).
        assert_eq!(p.linear().len() - base.linear().len(), 3 + 3);
        // Every step still meets it: on the face, nothing is broken; one
        // step back inside breaks it by its depth.
        let on_face: Vec<f64> = (0..steps).flat_map(|t| [-0.1, 0.1 * t as f64]).collect();
        assert!(p.max_violation(&on_face) < 1e-12);
        let mut moved = on_face.clone();
        moved[2 * k] = -0.05;
        assert!((p.max_violation(&moved) - 0.05).abs() < 1e-9);
    }
}
