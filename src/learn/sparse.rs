//! Sparse relations ([`NullRule::Noise`](super::NullRule::Noise)): a mode's
//! candidate rows are the linear relations among few columns of
//! `[x_t; x_{t+1}]` that its step pairs meet to within their observation
//! noise.
//!
//! A spectrum's smallest directions span the data's near-null space in an
//! arbitrary basis: where several features are constant in a mode (a
//! gripper's height, the block's, the fingers' opening during a carry),
//! every combination of them is a null direction, and a basis vector that
//! mixes the moving gripper with the resting block is as small as "the
//! block stays still". Relations that the physics imposes are exact on few
//! features (a block at rest, a gripper holding a block, a constant
//! opening), so they are found one support at a time: every set of at most
//! [`MAX_SUPPORT`] columns, its least-squares relation (the smallest right
//! singular vector of those columns) kept when its residual is what the
//! noise alone leaves, smallest supports first, and none that the rows
//! already kept (or the fixed rows and invariances) imply, and none that
//! with the rows kept before it does not explain the demonstrated paths
//! jointly ([`super::joint`]). Each mode's supports are enumerated once
//! ([`candidates`]) and its rows chosen from them ([`select`]).
//!
//! What a relation may be ([`Rules`]), each rule general, from the
//! features' names, the cost and the demonstrations:
//!
//! - *Not the moved object's law.* Relations (almost) all on the features
//!   of the object the cost moves are left out ([`actuated`],
//!   [`OTHER_SHARE`], shares of the noise each column brings): the cost and
//!   the goals decide its path. A position at both steps with its own
//!   velocity (continuity) is kinematics and stays.
//! - *Not where the scene is.* Along a position axis where the
//!   demonstrations' scenes differ ([`scene_axes`]: blocks at different `x`
//!   and `y`), a relation may not change when everything shifts along it;
//!   along the others (every block at the table's height) it may.
//! - *One kind.* A relation joins one axis's positions and velocities, or
//!   one other feature across the steps ([`kinds`]); a world constant (a
//!   feature every state holds at one value, such as a block always at the
//!   table's height, or the 2-D world's `one`) may join any as its offset
//!   (the fingers' opening as twice the block's resting height).
//! - *Both steps.* A relation among one step's features holds at every
//!   state of the mode, so its twin on the other step is kept too: without
//!   it the mode's last state escapes the relation.
//!
//! A mode's rows hold at its last pair as at the others: the tests below
//! take the median over a mode's pairs, so the few pairs a segmentation
//! puts across a switch do not decide them, and a boundary relaxation
//! would leave the switching state free to the planner.
//!
//! The noise of each feature is estimated from the demonstrations
//! ([`noise_sigmas`]: its third differences, pooled over the modes), at least
//! [`NOISE_FLOOR`] of its scale (noise-free data still carry a
//! simulator's jitter and rounding). A
//! relation `w` (unit norm in scaled units) over columns with noise
//! deviations `sigma_c` leaves a residual of deviation
//! `sqrt(sum w_c^2 sigma_c^2)` on noise; it is kept when the robust
//! deviation of its residuals (median absolute value / 0.6745, which the
//! few pairs a segmentation puts on the wrong side of a switch do not move)
//! is at most [`NOISE_FACTOR`] times that.
use crate::linalg::small::{median_abs, norm, outside_span, svd_right};

/// Largest number of columns of `[x_t; x_{t+1}]` a relation may involve.
pub const MAX_SUPPORT: usize = 4;
/// How many predicted noise deviations a relation's residual may reach.
pub const NOISE_FACTOR: f64 = 2.0;
/// Smallest share of the noise a relation carries (`w_c sigma_c`, squared)
/// that must come from features of objects the cost does not move.
pub const OTHER_SHARE: f64 = 0.1;
/// Smallest noise deviation of a feature, as a fraction of its scale.
pub const NOISE_FLOOR: f64 = 1e-5;
/// A candidate whose part outside the span of the rows already kept is
/// shorter than this (unit rows) is implied by them.
const IMPLIED: f64 = 0.1;

/// Which features belong to an object the cost moves: the objects (the
/// name before the first `_`) of the cost's features.
pub(super) fn actuated(features: &[String], cost: &crate::task::CostSpec) -> Vec<bool> {
    let object = |f: &str| f.split('_').next().unwrap_or(f).to_string();
    let moved: Vec<String> = cost
        .squared
        .iter()
        .chain(&cost.differences)
        .filter_map(|&i| features.get(i))
        .map(|f| object(f))
        .collect();
    features
        .iter()
        .map(|f| f.contains('_') && moved.contains(&object(f)))
        .collect()
}

/// Order of the finite differences whose robust deviation estimates a
/// feature's noise (see [`noise_sigmas`]).
pub const NOISE_ORDER: usize = 3;

/// Each feature's observation-noise deviation in scaled units: the robust
/// deviation (median absolute value / 0.6745) of its [`NOISE_ORDER`]-th
/// differences, pooled over every segment of every demonstration (each
/// difference within one segment), over `sqrt(binom(2n, n))`, the factor
/// white noise grows by. A motion's own part shrinks with each order
/// (`dt^n` times its `n`-th derivative) while the noise's grows only by
/// that factor, so the estimate holds for a feature that rests and for
/// one that moves smoothly in every mode (a gripper under a controller,
/// which may never rest); pooled, it is not biased low as the least of
/// several small samples is. At least [`NOISE_FLOOR`].
pub(super) fn noise_sigmas(
    demos: &[crate::task::Demo],
    segs: &[Vec<crate::traj::Segment>],
    scales: &[f64],
) -> Vec<f64> {
    let n = NOISE_ORDER;
    let growth = (binomial(2 * n, n) as f64).sqrt();
    (0..scales.len())
        .map(|j| {
            let diffs: Vec<f64> = demos
                .iter()
                .zip(segs)
                .flat_map(|(d, s)| s.iter().map(move |g| (d, g.pairs.clone())))
                .flat_map(|(d, r)| {
                    // States r.start ..= r.end belong to the segment.
                    let x: Vec<f64> = (r.start..=r.end)
                        .filter_map(|t| d.states.get(t).map(|s| s[j] / scales[j]))
                        .collect();
                    difference(&x, n)
                })
                .collect();
            if diffs.len() >= 4 {
                (median_abs(diffs) / 0.6745 / growth).max(NOISE_FLOOR)
            } else {
                NOISE_FLOOR
            }
        })
        .collect()
}

/// The `n`-th finite differences of `x` (empty when `x` is too short).
fn difference(x: &[f64], n: usize) -> Vec<f64> {
    let mut d = x.to_vec();
    for _ in 0..n {
        d = d.windows(2).map(|w| w[1] - w[0]).collect();
    }
    d
}

fn binomial(n: usize, k: usize) -> usize {
    (0..k).fold(1, |acc, i| acc * (n - i) / (i + 1))
}

/// Each feature's kind for the sparse relations
/// ([`crate::task::features::feature_kinds`]), and `None` for a feature
/// that every state of every demonstration holds at one value to within
/// [`NOISE_FACTOR`] noise deviations (`sigma`, scaled): such a feature is
/// a constant of the world (a block that always rests at the table's
/// height, the 2-D world's `one`), and it may join a relation of any kind
/// as its offset.
pub(super) fn kinds(
    demos: &[crate::task::Demo],
    features: &[String],
    sigma: &[f64],
    scales: &[f64],
) -> Vec<Option<usize>> {
    let mut kinds = crate::task::features::feature_kinds(features);
    for (i, kind) in kinds.iter_mut().enumerate() {
        let values: Vec<f64> = demos
            .iter()
            .flat_map(|d| d.states.iter().map(move |s| s[i] / scales[i]))
            .collect();
        if values.is_empty() {
            continue;
        }
        let mut sorted = values.clone();
        sorted.sort_by(f64::total_cmp);
        let median = sorted[sorted.len() / 2];
        let spread = median_abs(values.iter().map(|v| v - median).collect()) / 0.6745;
        if spread <= NOISE_FACTOR * sigma[i] {
            *kind = None;
        }
    }
    kinds
}

/// How many noise deviations the demonstrations' initial values of a
/// feature must spread over for its axis to be one along which the scenes
/// differ ([`scene_axes`]).
pub const SCENE_SPREAD: f64 = 10.0;

/// The position axes ([`crate::task::features::axis_groups`]) along which
/// the demonstrations' scenes differ: some feature of the group that the
/// cost does not move starts, over the demonstrations, at values spread
/// over more than [`SCENE_SPREAD`] noise deviations (`sigma`, scaled).
/// Along such an axis a relation may not depend on where the scene is
/// (blocks lie at different `x` and `y` on a table); along the others
/// (every block rests at the table's height) it may.
pub(super) fn scene_axes(
    demos: &[crate::task::Demo],
    features: &[String],
    actuated: &[bool],
    sigma: &[f64],
    scales: &[f64],
) -> Vec<Vec<usize>> {
    crate::task::features::axis_groups(features)
        .into_iter()
        .filter(|g| {
            g.iter().filter(|&&i| !actuated[i]).any(|&i| {
                let starts = demos.iter().filter_map(|d| d.states.first().map(|s| s[i]));
                let (lo, hi) = starts.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(v), b.max(v))
                });
                hi - lo > SCENE_SPREAD * sigma[i] * scales[i]
            })
        })
        .collect()
}

/// The noise deviation a row `w` (any norm, scaled units over `2k`
/// columns) leaves on data whose features have deviations `sigma`, for a
/// unit row.
pub(super) fn predicted_noise(w: &[f64], sigma: &[f64]) -> f64 {
    let k = sigma.len();
    let n = norm(w).max(f64::MIN_POSITIVE);
    w.iter()
        .enumerate()
        .map(|(c, v)| (v / n * sigma[c % k]).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The robust deviation of `w`'s residuals over `pairs` (median absolute
/// value / 0.6745) in predicted noise deviations.
fn noise_ratio(w: &[f64], pairs: &[Vec<f64>], sigma: &[f64]) -> f64 {
    let nw = norm(w).max(f64::MIN_POSITIVE);
    let residuals: Vec<f64> = pairs
        .iter()
        .map(|p| p.iter().zip(w).map(|(a, b)| a * b).sum::<f64>() / nw)
        .collect();
    median_abs(residuals) / 0.6745 / predicted_noise(w, sigma)
}

/// Every subset of `0..n` of size `s`, in lexicographic order.
fn supports(n: usize, s: usize) -> Vec<Vec<usize>> {
    let mut out = Vec::new();
    let mut c: Vec<usize> = (0..s).collect();
    if s == 0 || s > n {
        return out;
    }
    loop {
        out.push(c.clone());
        let Some(i) = (0..s).rev().find(|&i| c[i] < n - s + i) else {
            return out;
        };
        c[i] += 1;
        for j in i + 1..s {
            c[j] = c[j - 1] + 1;
        }
    }
}

/// A support's relation: its unit row (scaled units, `2k` wide) and its
/// residual's robust deviation in predicted noise deviations.
pub(super) struct Candidate {
    ratio: f64,
    w: Vec<f64>,
    /// Continuity of one position: exempt from the moved-object rule.
    kinematic: bool,
}

/// What a relation may be, from the features' names, the cost and the
/// demonstrations (module docs); every slice is per feature or scaled.
pub(super) struct Rules<'a> {
    /// Whether the cost moves the feature's object ([`actuated`]).
    pub actuated: &'a [bool],
    /// Invariance normals (the axes the scenes differ along, and any
    /// given): a relation may not change when a group shifts together.
    pub normals: &'a [Vec<f64>],
    /// Per feature, its kind ([`kinds`]); `None`: any kind may join.
    pub kinds: Option<&'a [Option<usize>]>,
    /// The (position, velocity) feature pairs
    /// ([`crate::task::features::position_velocity_pairs`]): a relation of
    /// one pair's position at both steps and its velocity is kinematics
    /// (continuity) and exempt from the moved-object rule.
    pub kinematics: &'a [(usize, usize)],
}

impl Rules<'_> {
    /// No rules but the moved object's.
    #[cfg(test)]
    pub fn moved(actuated: &[bool]) -> Rules<'_> {
        Rules {
            actuated,
            normals: &[],
            kinds: None,
            kinematics: &[],
        }
    }
}

/// Every support's relation that a mode's scaled step pairs (`pairs`, rows
/// of `2k`) meet to within the noise `sigma` (scaled, per feature) and that
/// `rules` allow: smallest supports first, within a size those within one
/// step first, then the best ratio.
/// Each relation is orthogonal to every one of the rules' normals; a
/// support on which none is, has none. A support joins features of one
/// kind only (a world constant joins any).
pub(super) fn candidates(pairs: &[Vec<f64>], sigma: &[f64], rules: &Rules<'_>) -> Vec<Candidate> {
    let Rules {
        actuated,
        normals,
        kinds,
        kinematics,
    } = *rules;
    let k = sigma.len();
    let n = 2 * k;
    let mut all = Vec::new();
    // A support needs at least twice as many pairs as columns for its
    // residual to say anything.
    let one_kind = |cols: &[usize]| {
        kinds.is_none_or(|kinds| {
            let mut of = cols.iter().filter_map(|&c| kinds.get(c % k).copied().flatten());
            of.next().is_none_or(|first| of.all(|x| x == first))
        })
    };
    for size in (1..=MAX_SUPPORT.min(n)).filter(|s| pairs.len() >= 2 * s) {
        let mut found: Vec<Candidate> = supports(n, size)
            .into_iter()
            .filter(|cols| one_kind(cols))
            .filter_map(|cols| {
                let sub: Vec<Vec<f64>> = pairs
                    .iter()
                    .map(|p| cols.iter().map(|&c| p[c]).collect())
                    .collect();
                let v = &constrained_null(&sub, &cols, normals)?;
                // A relation with a negligible weight on a column belongs
                // to a smaller support.
                if v.iter().any(|x| x.abs() < 1e-3) {
                    return None;
                }
                let mut w = vec![0.0; n];
                cols.iter().zip(v).for_each(|(&c, &x)| w[c] = x);
                // The cost decides how the actuated object moves: a
                // relation (almost) all on its features is a path or a
                // time law of the expert's, which the cost and the goals
                // explain in the demonstrations' scenes and which would
                // forbid any other path (a detour) in a new one. Shares
                // are of the noise each column brings (`w_c sigma_c`, the
                // same in raw and scaled units): by scaled weight alone,
                // "gripper and block at one height" lies 98 % on the
                // gripper, whose height varies far more than the block's.
                // A position at both steps and its own velocity
                // (continuity: x' = x + dt v) are kinematics, not an
                // expert's law, whoever moves them.
                let kinematic = kinematics.iter().any(|&(p, v)| {
                    cols.iter().all(|&c| c % k == p || c % k == v)
                        && cols.contains(&p)
                        && cols.contains(&(p + k))
                        && (cols.contains(&v) || cols.contains(&(v + k)))
                });
                if !kinematic && moved_only(&w, sigma, actuated) {
                    return None;
                }
                let ratio = noise_ratio(&w, pairs, sigma);
                (ratio <= NOISE_FACTOR).then_some(Candidate { ratio, w, kinematic })
            })
            .collect();
        // Within a size, relations within one step first (with their
        // twins they hold at every state; "the block's height is a sixth
        // of the opening" before "the block's next height is a sixth of
        // this opening", which says the same only while both rest), then
        // the best ratio.
        let across = |c: &Candidate| twin(&c.w, k).is_none();
        found.sort_by(|a, b| across(a).cmp(&across(b)).then(a.ratio.total_cmp(&b.ratio)));
        all.append(&mut found);
    }
    all
}

/// The least-squares relation of the columns `cols` of the data `sub`
/// (its rows restricted to `cols`) among those orthogonal to `normals`
/// restricted to `cols`: the smallest right singular vector of `sub N`,
/// mapped back by `N`, a basis of the normals' null space. `None` when
/// the normals leave no direction.
fn constrained_null(sub: &[Vec<f64>], cols: &[usize], normals: &[Vec<f64>]) -> Option<Vec<f64>> {
    let size = cols.len();
    let restricted: Vec<Vec<f64>> = normals
        .iter()
        .map(|d| cols.iter().map(|&c| d[c]).collect::<Vec<f64>>())
        .filter(|d| norm(d) > 0.0)
        .collect();
    if restricted.is_empty() {
        let (_, vs) = svd_right(sub, size);
        return vs.last().cloned();
    }
    let (s, vs) = svd_right(&restricted, size);
    let top = s.first().copied().unwrap_or(0.0);
    let basis: Vec<&Vec<f64>> = vs
        .iter()
        .zip(&s)
        .filter(|(_, &sv)| sv <= 1e-9 * top)
        .map(|(v, _)| v)
        .collect();
    if basis.is_empty() {
        return None;
    }
    let projected: Vec<Vec<f64>> = sub
        .iter()
        .map(|r| {
            basis
                .iter()
                .map(|b| r.iter().zip(b.iter()).map(|(x, y)| x * y).sum())
                .collect()
        })
        .collect();
    let (_, zs) = svd_right(&projected, basis.len());
    let z = zs.last()?;
    Some(
        (0..size)
            .map(|i| basis.iter().zip(z).map(|(b, zj)| b[i] * zj).sum())
            .collect(),
    )
}

/// Whether less than [`OTHER_SHARE`] of the noise `w` brings (`w_c
/// sigma_c` per column, the same in raw and scaled units) comes from
/// features of objects the cost does not move.
fn moved_only(w: &[f64], sigma: &[f64], actuated: &[bool]) -> bool {
    let k = sigma.len();
    let share = |c: usize, v: f64| (v * sigma[c % k]).powi(2);
    let other: f64 = w
        .iter()
        .enumerate()
        .filter(|(c, _)| !actuated.get(c % k).copied().unwrap_or(false))
        .map(|(c, &v)| share(c, v))
        .sum();
    other < OTHER_SHARE * w.iter().enumerate().map(|(c, &v)| share(c, v)).sum::<f64>()
}

/// The rows chosen from a mode's `candidates` (in their order): each kept
/// unless the rows already kept and `excluded` (the fixed rows and the
/// invariance normals, scaled) imply it, what it adds to them is not
/// itself a relation the noise explains over the pairs (a small
/// perturbation of a kept row by moving features is not), or it and the
/// rows kept before it do not jointly explain the demonstrated paths
/// ([`super::joint::explains`]: each may hold alone while together they
/// imply a law the paths break). Unit rows in scaled units.
pub(super) fn select(
    candidates: &[Candidate],
    data: &ModeData,
    excluded: &[Vec<f64>],
    sigma: &[f64],
    rules: &Rules<'_>,
) -> Vec<Vec<f64>> {
    let pairs = data.pairs;
    let mut basis: Vec<Vec<f64>> = Vec::new();
    let mut kept: Vec<Vec<f64>> = Vec::new();
    let mut keep = |basis: &mut Vec<Vec<f64>>, v: &[f64], check: bool| {
        let new = outside_span(basis, v);
        let len = norm(&new);
        let mut ok = len >= IMPLIED * norm(v) && (!check || noise_ratio(&new, pairs, sigma) <= NOISE_FACTOR);
        if ok && check {
            kept.push(v.to_vec());
            ok = super::joint::explains(&kept, data.paths, sigma);
            if !ok {
                kept.pop();
            }
        }
        if ok {
            basis.push(new.iter().map(|x| x / len).collect());
        }
        ok
    };
    for e in excluded {
        keep(&mut basis, e, false);
    }
    let k = sigma.len();
    let mut rows = Vec::new();
    // Features of the moved object, and of what it carries in this mode
    // (`candidates` already left out the moved object's own laws).
    let mut moved = rules.actuated.to_vec();
    moved.resize(k, false);
    let mut carrying = false;
    for c in candidates {
        if carrying && !c.kinematic && moved_only(&c.w, sigma, &moved) {
            continue;
        }
        if !keep(&mut basis, &c.w, true) {
            continue;
        }
        rows.push(c.w.clone());
        if let Some(f) = carried(&c.w, &moved, rules) {
            moved[f] = true;
            carrying = true;
        }
        // A relation among one step's features holds at every state of the
        // mode, so on both sides of each pair; its twin on the other side
        // adds only the condition at the mode's first or last state, where
        // the next mode's rows may not reach (a carry's "block beside the
        // gripper" on x_t alone leaves the last state's block free).
        if let Some(twin) = twin(&c.w, k) {
            if keep(&mut basis, &twin, false) {
                rows.push(twin);
            }
        }
    }
    rows
}

/// The feature a kept row says moves with the moved object, if it says so:
/// a relation of motion (on velocities only, or on steps only: its weights
/// at `x_t` and `x_{t+1}` cancel feature by feature) between features of
/// the moved object and exactly one other feature (world constants aside).
/// In the mode, that feature is then carried (a held block's velocity, a
/// pushed block's step): a later relation almost all on it and the moved
/// object is the expert's time law carried along, which the cost decides
/// as it does the moved object's own.
fn carried(w: &[f64], moved: &[bool], rules: &Rules<'_>) -> Option<usize> {
    let k = moved.len();
    let constant = |j: usize| {
        rules
            .kinds
            .is_some_and(|kinds| kinds.get(j).is_some_and(|x| x.is_none()))
    };
    let mut support: Vec<usize> = (0..2 * k).filter(|&c| w[c] != 0.0).map(|c| c % k).collect();
    support.sort_unstable();
    support.dedup();
    let scale = w.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let velocities = support
        .iter()
        .all(|&j| rules.kinematics.iter().any(|&(_, v)| v == j));
    let steps = (0..k).all(|j| (w[j] + w[k + j]).abs() <= 1e-9 * scale);
    let others: Vec<usize> = support
        .iter()
        .copied()
        .filter(|&j| !moved[j] && !constant(j))
        .collect();
    let any_moved = support.iter().any(|&j| moved[j]);
    match others[..] {
        [f] if any_moved && (velocities || steps) => Some(f),
        _ => None,
    }
}

/// The same relation on the other step, when `w` weighs one step only.
fn twin(w: &[f64], k: usize) -> Option<Vec<f64>> {
    let (now, next) = w.split_at(k);
    let zero = |v: &[f64]| v.iter().all(|x| *x == 0.0);
    (zero(now) != zero(next)).then(|| next.iter().chain(now).copied().collect())
}

/// A mode's demonstrated data in scaled units: its step pairs (rows of
/// `2k`) and, per demonstration, the consecutive states those pairs come
/// from (the rows kept must explain them jointly, [`super::joint`]).
pub(super) struct ModeData<'a> {
    pub pairs: &'a [Vec<f64>],
    pub paths: &'a [Vec<Vec<f64>>],
}

#[cfg(test)]
mod tests;
