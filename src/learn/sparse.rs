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
//! already kept (or the fixed rows and invariances) imply. Relations (almost)
//! all on the features of the object the cost moves are left out
//! ([`actuated`], [`OTHER_SHARE`]). Each mode's supports are enumerated
//! once ([`candidates`]); its rows and its boundary rows are both chosen
//! from them ([`select`]).
//!
//! The noise of each feature is estimated from the demonstrations
//! ([`noise_sigmas`]: its steps in the mode where it rests), at least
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
/// How many predicted noise deviations one pair may leave on a boundary
/// row ([`select`]'s `each`).
pub const EACH_FACTOR: f64 = 3.0;
/// Smallest share of a relation's squared weight (scaled units) on
/// features of objects the cost does not move.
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

/// Each feature's observation-noise deviation in scaled units: over the
/// modes, the least robust deviation of its steps `x_{t+1} - x_t` (median
/// absolute step / 0.6745, over `sqrt(2)`): in a mode where a feature
/// rests, its steps are its noise alone; a feature that moves in every
/// mode gets an upper bound. At least [`NOISE_FLOOR`].
pub(super) fn noise_sigmas(
    demos: &[crate::task::Demo],
    segs: &[Vec<crate::traj::Segment>],
    scales: &[f64],
) -> Vec<f64> {
    let modes = segs.iter().map(|s| s.len()).max().unwrap_or(0);
    (0..scales.len())
        .map(|j| {
            let quietest = (0..modes)
                .filter_map(|m| {
                    let steps: Vec<f64> = demos
                        .iter()
                        .zip(segs)
                        .filter_map(|(d, s)| s.get(m).map(|g| (d, g.pairs.clone())))
                        .flat_map(|(d, r)| r.map(move |t| (d.states[t + 1][j] - d.states[t][j]) / scales[j]))
                        .collect();
                    (steps.len() >= 4).then(|| median_abs(steps) / 0.6745 / std::f64::consts::SQRT_2)
                })
                .fold(f64::INFINITY, f64::min);
            if quietest.is_finite() {
                quietest.max(NOISE_FLOOR)
            } else {
                NOISE_FLOOR
            }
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
}

/// Every support's relation that a mode's scaled step pairs (`pairs`, rows
/// of `2k`) meet to within the noise `sigma` (scaled, per feature) and that
/// weighs the features of objects the cost does not move: smallest
/// supports first, best ratio first within a size.
///
/// Each relation is orthogonal to every row of `normals` (the invariance
/// normals, scaled: a relation may not change when a group of features
/// shifts together); a support on which none is, has none.
pub(super) fn candidates(
    pairs: &[Vec<f64>],
    sigma: &[f64],
    actuated: &[bool],
    normals: &[Vec<f64>],
) -> Vec<Candidate> {
    let k = sigma.len();
    let n = 2 * k;
    let mut all = Vec::new();
    // A support needs at least twice as many pairs as columns for its
    // residual to say anything.
    for size in (1..=MAX_SUPPORT.min(n)).filter(|s| pairs.len() >= 2 * s) {
        let mut found: Vec<Candidate> = supports(n, size)
            .into_iter()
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
                // forbid any other path (a detour) in a new one.
                let other: f64 = w
                    .iter()
                    .enumerate()
                    .filter(|(c, _)| !actuated.get(c % k).copied().unwrap_or(false))
                    .map(|(_, v)| v * v)
                    .sum();
                if other < OTHER_SHARE * w.iter().map(|v| v * v).sum::<f64>() {
                    return None;
                }
                let ratio = noise_ratio(&w, pairs, sigma);
                (ratio <= NOISE_FACTOR).then_some(Candidate { ratio, w })
            })
            .collect();
        found.sort_by(|a, b| a.ratio.total_cmp(&b.ratio));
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

/// The rows chosen from a mode's `candidates` (in their order): each kept
/// unless the rows already kept and `excluded` (the fixed rows and the
/// invariance normals, scaled) imply it, what it adds to them is not
/// itself a relation the noise explains over the pairs (a small
/// perturbation of a kept row by moving features is not), or it and the
/// rows kept before it do not jointly explain the demonstrated paths
/// ([`super::joint::explains`]: each may hold alone while together they
/// imply a law the paths break). With `each` non-empty, only
/// candidates that every pair of `each` meets to within [`EACH_FACTOR`]
/// predicted noise deviations are considered (a mode's boundary rows: what
/// its last pairs obey too). Unit rows in scaled units.
pub(super) fn select(
    candidates: &[Candidate],
    data: &ModeData,
    excluded: &[Vec<f64>],
    sigma: &[f64],
    each: &[Vec<f64>],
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
    candidates
        .iter()
        .filter(|c| holds_at_each(&c.w, each, sigma))
        .filter(|c| keep(&mut basis, &c.w, true))
        .map(|c| c.w.clone())
        .collect()
}

/// A mode's demonstrated data in scaled units: its step pairs (rows of
/// `2k`) and, per demonstration, the consecutive states those pairs come
/// from (the rows kept must explain them jointly, [`super::joint`]).
pub(super) struct ModeData<'a> {
    pub pairs: &'a [Vec<f64>],
    pub paths: &'a [Vec<Vec<f64>>],
}

/// Whether every pair of `pairs` meets `w` to within [`EACH_FACTOR`]
/// predicted noise deviations.
fn holds_at_each(w: &[f64], pairs: &[Vec<f64>], sigma: &[f64]) -> bool {
    let tol = EACH_FACTOR * predicted_noise(w, sigma) * norm(w);
    pairs
        .iter()
        .all(|p| p.iter().zip(w).map(|(a, b)| a * b).sum::<f64>().abs() <= tol)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sparse_relations(
        pairs: &[Vec<f64>],
        excluded: &[Vec<f64>],
        sigma: &[f64],
        each: &[Vec<f64>],
        actuated: &[bool],
    ) -> Vec<Vec<f64>> {
        let data = ModeData { pairs, paths: &[] };
        select(
            &candidates(pairs, sigma, actuated, &[]),
            &data,
            excluded,
            sigma,
            each,
        )
    }

    #[test]
    fn supports_are_every_subset_once() {
        assert_eq!(supports(4, 2).len(), 6);
        assert_eq!(supports(14, 4).len(), 1001);
        assert_eq!(supports(3, 3), vec![vec![0, 1, 2]]);
        assert!(supports(2, 3).is_empty());
    }

    /// Pairs of (gripper, block) positions: the gripper moves freely, the
    /// block rests (with observation noise of deviation 0.01).
    fn resting_block() -> Vec<Vec<f64>> {
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut noise = move || {
            // A deterministic bell-shaped draw of deviation ~0.01.
            (0..4)
                .map(|_| {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
                })
                .sum::<f64>()
                * 0.01
                / (4.0f64 / 12.0).sqrt()
        };
        let mut pairs = Vec::new();
        for d in 0..4 {
            let b = 0.3 * d as f64 - 0.4;
            for t in 0..12 {
                let g = |t: f64| (0.7 * t + d as f64).sin();
                pairs.push(vec![
                    g(t as f64) + noise(),
                    b + noise(),
                    g(t as f64 + 1.0) + noise(),
                    b + noise(),
                ]);
            }
        }
        pairs
    }

    #[test]
    fn a_resting_block_gives_one_relation_and_the_gripper_none() {
        let pairs = resting_block();
        let w = sparse_relations(&pairs, &[], &[0.01, 0.01], &[], &[true, false]);
        assert_eq!(w.len(), 1, "{w:?}");
        // block' - block = 0 (either sign).
        let r = &w[0];
        assert!(r[0].abs() < 1e-9 && r[2].abs() < 1e-9, "{r:?}");
        assert!((r[1] + r[3]).abs() < 1e-2, "{r:?}");
        // With noise four times smaller than the data's, no relation.
        assert!(sparse_relations(&pairs, &[], &[0.0025, 0.0025], &[], &[true, false]).is_empty());
        // A relation already given is not found again.
        let given = vec![0.0, -1.0, 0.0, 1.0];
        assert!(sparse_relations(&pairs, &[given], &[0.01, 0.01], &[], &[true, false]).is_empty());
    }

    #[test]
    fn relations_of_the_moved_object_alone_are_left_to_the_cost() {
        // The gripper rests too in every second pair: "gripper still"
        // holds there, but it is the cost's to decide.
        let pairs: Vec<Vec<f64>> = resting_block()
            .into_iter()
            .map(|mut p| {
                p[2] = p[0] + 1e-4 * p[3];
                p
            })
            .collect();
        let moved = sparse_relations(&pairs, &[], &[0.01, 0.01], &[], &[true, false]);
        assert_eq!(moved.len(), 1, "{moved:?}");
        let free = sparse_relations(&pairs, &[], &[0.01, 0.01], &[], &[false, false]);
        assert_eq!(free.len(), 2, "{free:?}");
        // Only relations every `each` pair meets are candidates.
        let mut broken = pairs[0].clone();
        broken[3] += 0.5;
        assert!(sparse_relations(&pairs, &[], &[0.01, 0.01], &[broken], &[true, false]).is_empty());
    }

    #[test]
    fn the_cost_names_the_moved_objects() {
        let f: Vec<String> = ["grip_x", "grip_vx", "block_x", "grasp"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let cost = crate::task::CostSpec {
            squared: vec![1],
            differences: vec![],
        };
        assert_eq!(actuated(&f, &cost), vec![true, true, false, false]);
    }
}
