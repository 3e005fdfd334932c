//! Disjunctions in branch and bound: rows "at least one of these binaries
//! is 1" whose binaries each switch indicator rows on (a point outside at
//! least one face of a box: `crate::traj::add_obstacle_bigm_at`).
//!
//! The binaries of a disjunction need not be in the cost, and then an
//! interior-point relaxation leaves them anywhere in their box (often near
//! 1/2), so the most fractional binary says nothing about which
//! disjunction the relaxed point breaks. Branch and bound reads each
//! disjunction off the relaxed point instead:
//! - it is **met** when a member not fixed to 0 has its rows met by the
//!   point (within the feasibility tolerance), or a member is fixed to 1
//!   (its rows are then in the relaxation): rounding that member to 1 and
//!   the others to 0 keeps the point;
//! - otherwise it is **broken**, at a *depth*: the least violation of a
//!   member's rows (how far the point is from leaving through its nearest
//!   face).
//!
//! A node branches on the deepest broken disjunction, one child per
//! member not fixed to 0, each fixing that member to 1, the nearest first
//! (the children cover the node: some member is 1 in every point of it).
//! In each child the point leaves through one face, so every child's
//! relaxation moves, where a binary branch's "member is 0" child keeps the
//! point inside. With none broken, the rounding is the node's candidate
//! point: when no other binary is fractional and it meets every row, it is
//! feasible at the relaxation's value and the node is solved.
use crate::ir::{Problem, VarKind};

/// The disjunctions of a problem.
#[derive(Debug, Clone, Default)]
pub(super) struct Disjunctions {
    /// Member binaries of each disjunction.
    groups: Vec<Vec<usize>>,
    /// Per variable: whether it is a member of one.
    member: Vec<bool>,
    /// Per variable: its indicators that value 1 switches on.
    rows: Vec<Vec<usize>>,
}

/// What a relaxed point says of the disjunctions.
#[derive(Debug, Clone, PartialEq)]
pub(super) enum Reading {
    /// The deepest broken disjunction's members not fixed to 0, nearest first.
    Broken(Vec<usize>),
    /// Every disjunction met: each member's rounded value.
    Met(Vec<(usize, f64)>),
}

impl Disjunctions {
    /// The rows `sum z >= l` (`0 < l <= 1`, no upper bound) over at least
    /// two binaries with coefficient 1 that the cost does not see, each of
    /// which switches on at least one indicator at value 1. A binary is a
    /// member of one disjunction at most (the first row that has it).
    ///
    /// A binary in the cost is left out: rounding it would change the
    /// objective, so the relaxation's value would no longer be the
    /// rounded point's.
    pub(super) fn find(p: &Problem) -> Disjunctions {
        let n = p.num_vars();
        let o = p.objective();
        let mut in_cost: Vec<bool> = (0..n).map(|i| o.q.get(i).is_some_and(|&q| q != 0.0)).collect();
        for &(i, j, v) in &o.p_upper {
            if v != 0.0 {
                in_cost[i] = true;
                in_cost[j] = true;
            }
        }
        let mut rows = vec![Vec::new(); n];
        for (k, ind) in p.indicators().iter().enumerate() {
            if ind.active_value {
                rows[ind.binary].push(k);
            }
        }
        let mut member = vec![false; n];
        let mut groups = Vec::new();
        for row in p.linear() {
            let cover = row.lower > 0.0
                && row.lower <= 1.0
                && row.upper == f64::INFINITY
                && row.coeffs.len() >= 2
                && row.coeffs.iter().all(|&(i, c)| {
                    c == 1.0
                        && p.vars()[i].kind == VarKind::Binary
                        && !rows[i].is_empty()
                        && !member[i]
                        && !in_cost[i]
                });
            if cover {
                let g: Vec<usize> = row.coeffs.iter().map(|&(i, _)| i).collect();
                for &i in &g {
                    member[i] = true;
                }
                groups.push(g);
            }
        }
        Disjunctions { groups, member, rows }
    }

    /// Whether binary `i` belongs to a disjunction.
    pub(super) fn is_member(&self, i: usize) -> bool {
        self.member.get(i).copied().unwrap_or(false)
    }

    /// Reads the disjunctions off the relaxed point `x` of a node whose
    /// variable bounds are `lower`, `upper` (module docs).
    pub(super) fn read(&self, p: &Problem, lower: &[f64], upper: &[f64], x: &[f64], tol: f64) -> Reading {
        let viol = |i: usize| {
            self.rows[i]
                .iter()
                .map(|&k| p.indicators()[k].row.violation(x))
                .fold(0.0, f64::max)
        };
        let mut deepest: Option<(Vec<(usize, f64)>, f64)> = None;
        let mut values = Vec::new();
        for g in &self.groups {
            let fixed_on = g.iter().any(|&i| lower[i] == 1.0);
            let mut open: Vec<(usize, f64)> = if fixed_on {
                Vec::new()
            } else {
                g.iter()
                    .copied()
                    .filter(|&i| upper[i] == 1.0)
                    .map(|i| (i, viol(i)))
                    .collect()
            };
            open.sort_by(|a, b| a.1.total_cmp(&b.1));
            let chosen = match open.first().copied() {
                Some((i, v)) if v <= tol => Some(i),
                Some((_, v)) => {
                    if deepest.as_ref().is_none_or(|(_, d)| v > *d) {
                        deepest = Some((open, v));
                    }
                    None
                }
                // A member fixed to 1, or every member fixed to 0 (the
                // relaxation then has no point).
                None => None,
            };
            for &i in g {
                let on = lower[i] == 1.0 || (!fixed_on && chosen == Some(i));
                values.push((i, if on { 1.0 } else { 0.0 }));
            }
        }
        match deepest {
            Some((open, _)) => Reading::Broken(open.into_iter().map(|(i, _)| i).collect()),
            None => Reading::Met(values),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{LinExpr, VarId};

    /// A point `x` outside the box `[-1, 1]` (one variable, two faces).
    fn outside_interval() -> (Problem, Vec<VarId>) {
        let mut p = Problem::new();
        let x = p.add_var("x", -10.0, 10.0);
        let lo = p.add_binary("lo");
        let hi = p.add_binary("hi");
        p.add_indicator(lo, true, LinExpr::from(x).le(-1.0));
        p.add_indicator(hi, true, LinExpr::from(x).ge(1.0));
        p.add_constraint((LinExpr::from(lo) + hi).ge(1.0));
        (p, vec![x, lo, hi])
    }

    #[test]
    fn a_point_inside_breaks_the_disjunction_nearest_face_first() {
        let (p, v) = outside_interval();
        let d = Disjunctions::find(&p);
        assert!(d.is_member(v[1].index()) && d.is_member(v[2].index()) && !d.is_member(v[0].index()));
        let (lower, upper) = (vec![-10.0, 0.0, 0.0], vec![10.0, 1.0, 1.0]);
        // x = 0.25: 1.25 from the lower face, 0.75 from the upper.
        let r = d.read(&p, &lower, &upper, &[0.25, 0.5, 0.5], 1e-6);
        assert_eq!(r, Reading::Broken(vec![v[2].index(), v[1].index()]));
        // With the upper face fixed off, the lower one is left.
        let r = d.read(&p, &lower, &[10.0, 1.0, 0.0], &[0.25, 1.0, 0.0], 1e-6);
        assert_eq!(r, Reading::Broken(vec![v[1].index()]));
    }

    #[test]
    fn a_point_outside_meets_it_through_the_face_it_is_beyond() {
        let (p, v) = outside_interval();
        let d = Disjunctions::find(&p);
        let (lower, upper) = (vec![-10.0, 0.0, 0.0], vec![10.0, 1.0, 1.0]);
        let r = d.read(&p, &lower, &upper, &[-3.0, 0.5, 0.5], 1e-6);
        assert_eq!(r, Reading::Met(vec![(v[1].index(), 1.0), (v[2].index(), 0.0)]));
        // A member fixed to 1 meets it whatever the point (its row is in
        // the relaxation).
        let r = d.read(&p, &[-10.0, 0.0, 1.0], &upper, &[0.0, 0.0, 1.0], 1e-6);
        assert_eq!(r, Reading::Met(vec![(v[1].index(), 0.0), (v[2].index(), 1.0)]));
    }

    #[test]
    fn rows_that_are_not_disjunctions_are_left_alone() {
        let mut p = Problem::new();
        let x = p.add_var("x", -10.0, 10.0);
        let a = p.add_binary("a");
        let b = p.add_binary("b");
        let c = p.add_binary("c");
        p.add_indicator(a, true, LinExpr::from(x).le(-1.0));
        p.add_indicator(b, true, LinExpr::from(x).ge(1.0));
        // Weighted, capped, and over a binary that switches nothing on.
        p.add_constraint((LinExpr::from(a) * 2.0 + b).ge(1.0));
        p.add_constraint((LinExpr::from(a) + b).le(1.0));
        p.add_constraint((LinExpr::from(a) + c).ge(1.0));
        let d = Disjunctions::find(&p);
        assert!(![a, b, c].iter().any(|z| d.is_member(z.index())));
        assert_eq!(
            d.read(&p, &[0.0; 4], &[1.0; 4], &[0.0; 4], 1e-6),
            Reading::Met(vec![])
        );
    }

    #[test]
    fn binaries_the_cost_sees_are_not_read_off_the_point() {
        let (mut p, v) = outside_interval();
        p.add_objective_q(v[2].index(), 1.0);
        let d = Disjunctions::find(&p);
        assert!(!d.is_member(v[1].index()) && !d.is_member(v[2].index()));
    }
}
