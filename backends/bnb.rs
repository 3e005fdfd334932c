//! Branch and bound over binary variables, complementarity pairs and
//! indicator constraints, with convex relaxations solved by any convex
//! backend.
//!
//! # Method
//!
//! - **Relaxation of a node.** Binaries become continuous in their bounds
//!   (or fixed by the node's branching decisions); a complementarity pair
//!   `0 <= f ⊥ g >= 0` becomes `f >= 0, g >= 0`, plus `f = 0` or `g = 0`
//!   once branched; an indicator `z = v ⇒ l <= a'x <= u` is imposed when `z`
//!   is fixed to `v`, dropped when fixed to `1 - v`, and otherwise relaxed
//!   by big-M with `M` from the variable bounds (`max a'x - u`, `l - min a'x`;
//!   dropped while `M` is infinite, then enforced by branching on `z`).
//! - **Branching.** First the disjunctions (rows "at least one of these
//!   binaries is 1" over binaries that switch indicators on and that the
//!   cost does not see, such as a point outside one face of a box): the
//!   deepest one the relaxed point breaks, one child per member not fixed
//!   to 0, each fixing it to 1, the nearest first (`disjunctions`); a
//!   disjunction the point meets is rounded to the member it meets,
//!   whatever the relaxation's value of the binaries
//!   ([`BnbOptions::disjunctions`]). Then the most fractional other
//!   binary (`|x - round x| > int_tol`); else the complementarity pair with
//!   the largest `min(f, g) > feas_tol`; else the binary of a violated
//!   indicator. The preferred child follows the relaxation (round `x`;
//!   zero the smaller of `f`, `g`).
//! - **Node selection.** Best bound (smallest relaxation value of the
//!   parent, ties by creation order) with depth-first dives: after a node is
//!   branched, its preferred child is processed next and the other
//!   children queued, until the dive is pruned, infeasible or integral.
//! - **Pruning and gap.** A node is pruned when its bound is
//!   `>= incumbent - max(mip_gap_abs, mip_gap_rel |incumbent|)`
//!   ([`BnbOptions`]).
//! - **Limits.** At most [`BnbOptions::node_limit`] relaxations; the
//!   shared `Settings::max_iter` is not used by the tree (relaxations run
//!   with their backend's own iteration limit).
//! - **Result.** `Optimal` only when the tree is exhausted (the incumbent is
//!   proven within the gap); `NodeLimit` / `TimeLimit` with the incumbent
//!   (empty `x` when there is none) otherwise; `PrimalInfeasible` when the
//!   tree is exhausted without an incumbent; `DualInfeasible` when a fully
//!   branched relaxation is unbounded. [`Solution::bound`] (in
//!   [`SolutionDetails::BranchAndBound`]) is the smallest bound of the open
//!   and pruned nodes and the incumbent; `iterations` is the number of
//!   relaxations solved. No duals are returned. If a
//!   relaxation fails numerically, the result is at best `AlmostOptimal`.
use std::cmp::Ordering;
use std::collections::BinaryHeap;
use std::rc::Rc;
use std::time::Instant;

mod disjunctions;

use crate::ir::{Attribute, Attributes, Problem, VarKind};
use crate::solver::{
    check_problem, Capabilities, Duals, Settings, Solution, SolutionDetails, SolveError, Solver, Status,
    WarmStart,
};
use disjunctions::{Disjunctions, Reading};

const NAME: &str = "bnb";

/// Options of the branch-and-bound backend.
#[derive(Debug, Clone, PartialEq)]
pub struct BnbOptions {
    /// A binary is integral when within this distance of 0 or 1.
    pub int_tol: f64,
    /// Feasibility tolerance for complementarity, indicators and incumbents.
    pub feas_tol: f64,
    /// Largest number of relaxations solved (status `NodeLimit` beyond).
    pub node_limit: usize,
    /// Absolute optimality gap.
    pub mip_gap_abs: f64,
    /// Relative optimality gap.
    pub mip_gap_rel: f64,
    /// Read disjunctions off the relaxed point and branch on the deepest
    /// one (module docs; default). Off: their binaries are branched on as
    /// any binary is, most fractional first.
    pub disjunctions: bool,
}

impl Default for BnbOptions {
    fn default() -> Self {
        BnbOptions {
            int_tol: 1e-6,
            feas_tol: 1e-6,
            node_limit: 100_000,
            mip_gap_abs: 1e-6,
            mip_gap_rel: 1e-6,
            disjunctions: true,
        }
    }
}

impl BnbOptions {
    /// Checks that every option is in range.
    pub fn validate(&self) -> Result<(), SolveError> {
        let bad = |m: &str| Err(SolveError::InvalidSettings(format!("bnb: {m}")));
        if !(self.int_tol.is_finite()
            && self.int_tol > 0.0
            && self.int_tol < 0.5
            && self.feas_tol.is_finite()
            && self.feas_tol > 0.0)
        {
            return bad("int_tol must be in (0, 0.5), feas_tol > 0");
        }
        if self.node_limit == 0 {
            return bad("node_limit must be >= 1");
        }
        let gap_ok = |g: f64| g.is_finite() && g >= 0.0;
        if !gap_ok(self.mip_gap_abs) || !gap_ok(self.mip_gap_rel) {
            return bad("MIP gaps must be finite and >= 0");
        }
        Ok(())
    }
}

/// What branch and bound accepts over a convex backend that accepts
/// `inner`: the inner attributes plus binaries, complementarity and
/// indicators, when the inner backend takes linear equalities,
/// inequalities and bounds (which the relaxations need); nothing otherwise.
pub(crate) fn capabilities_over(inner: Capabilities) -> Capabilities {
    let needed = [
        Attribute::LinearEqualities,
        Attribute::LinearInequalities,
        Attribute::VariableBounds,
    ];
    let mut supported = Attributes::empty();
    if needed.iter().all(|a| inner.supported.contains(*a)) {
        supported = inner.supported;
        for a in DISCRETE {
            supported.insert(a);
        }
    }
    // The relaxations have no discrete attributes: what the inner backend
    // takes only with a linear cost, bnb takes with any (convex) cost.
    let mut linear_cost_only = Attributes::empty();
    for a in inner.linear_cost_only.iter() {
        if !DISCRETE.contains(&a) {
            linear_cost_only.insert(a);
        }
    }
    Capabilities {
        supported,
        needs_convex_cost: inner.needs_convex_cost,
        linear_cost_only,
    }
}

/// The attributes that branch and bound handles itself (its relaxations
/// have none of them).
const DISCRETE: [Attribute; 3] = [
    Attribute::BinaryVariables,
    Attribute::Complementarity,
    Attribute::Indicators,
];

/// Branch and bound over the convex backend `S`.
#[derive(Debug, Clone)]
pub struct BranchAndBound<S: Solver> {
    inner: S,
    options: BnbOptions,
}

impl<S: Solver> BranchAndBound<S> {
    /// Branch and bound with default options over `inner`.
    pub fn new(inner: S) -> Self {
        BranchAndBound {
            inner,
            options: BnbOptions::default(),
        }
    }

    /// Branch and bound with the given options.
    pub fn with_options(inner: S, options: BnbOptions) -> Self {
        BranchAndBound { inner, options }
    }

    /// The options.
    pub fn options(&self) -> &BnbOptions {
        &self.options
    }
}

/// The registry's constructor: over the convex backend, with its options.
pub(super) fn build(options: &super::BackendOptions) -> Result<Box<dyn Solver>, SolveError> {
    let inner = super::convex_inner(super::BackendId::Bnb, options)?;
    Ok(Box::new(BranchAndBound::with_options(inner, options.bnb.clone())))
}

/// One branching decision.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Fix {
    /// Binary `var` fixed to the value.
    Bin(usize, bool),
    /// Complementarity pair: `f = 0` (true) or `g = 0` (false).
    Comp(usize, bool),
}

/// A node's branching decisions, shared with its ancestors (constant
/// memory per node).
#[derive(Debug)]
struct Chain {
    fix: Fix,
    parent: Option<Rc<Chain>>,
}

#[derive(Debug, Clone)]
struct Node {
    fixes: Option<Rc<Chain>>,
    bound: f64,
    id: u64,
}

impl PartialEq for Node {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == Ordering::Equal
    }
}
impl Eq for Node {}
impl PartialOrd for Node {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Node {
    /// Reversed, so that the max-heap pops the smallest bound (then the oldest node).
    fn cmp(&self, o: &Self) -> Ordering {
        o.bound.total_cmp(&self.bound).then(o.id.cmp(&self.id))
    }
}

/// The node's view of the problem: variable bounds and branched pairs.
struct NodeState {
    lower: Vec<f64>,
    upper: Vec<f64>,
    /// Per complementarity pair: `None` unbranched, `Some(true)` f = 0, `Some(false)` g = 0.
    comp: Vec<Option<bool>>,
}

fn node_state(p: &Problem, fixes: Option<&Rc<Chain>>) -> NodeState {
    let mut s = NodeState {
        lower: p.vars().iter().map(|v| v.lower).collect(),
        upper: p.vars().iter().map(|v| v.upper).collect(),
        comp: vec![None; p.complementarity().len()],
    };
    // Walks from the node to the root; each variable / pair is fixed once on a path.
    let mut link = fixes;
    while let Some(c) = link {
        link = c.parent.as_ref();
        match c.fix {
            Fix::Bin(i, v) => {
                let b = if v { 1.0 } else { 0.0 };
                s.lower[i] = b;
                s.upper[i] = b;
            }
            Fix::Comp(k, f_zero) => s.comp[k] = Some(f_zero),
        }
    }
    s
}

/// Min and max of `a'x` over the box.
fn row_range(coeffs: &[(usize, f64)], lower: &[f64], upper: &[f64]) -> (f64, f64) {
    let mut lo = 0.0;
    let mut hi = 0.0;
    for &(i, c) in coeffs {
        let (a, b) = (c * lower[i], c * upper[i]);
        let (mn, mx) = if c >= 0.0 { (a, b) } else { (b, a) };
        lo += if mn.is_nan() { f64::NEG_INFINITY } else { mn };
        hi += if mx.is_nan() { f64::INFINITY } else { mx };
    }
    (lo, hi)
}

/// The convex relaxation of a node.
fn relaxation(p: &Problem, s: &NodeState) -> Problem {
    let mut r = Problem::new();
    for i in 0..p.num_vars() {
        r.add_var("", s.lower[i], s.upper[i]);
    }
    let o = p.objective();
    for &(i, j, v) in &o.p_upper {
        r.add_objective_p(i, j, v);
    }
    for (i, &q) in o.q.iter().enumerate() {
        r.add_objective_q(i, q);
    }
    r.add_objective_constant(o.c);
    r.objective.psd_by_construction = o.psd_by_construction;
    for row in p.linear() {
        r.add_linear_raw(row.coeffs.clone(), row.lower, row.upper);
    }
    r.quadratic = p.quadratic().to_vec();
    for q in &r.quadratic.clone() {
        r.attributes.insert(if q.convex {
            Attribute::ConvexQuadraticConstraints
        } else {
            Attribute::NonconvexQuadraticConstraints
        });
    }
    for (k, c) in p.complementarity().iter().enumerate() {
        let (fz, gz) = match s.comp[k] {
            Some(true) => (true, false),
            Some(false) => (false, true),
            None => (false, false),
        };
        for (a, zero) in [(&c.f, fz), (&c.g, gz)] {
            let up = if zero { -a.constant } else { f64::INFINITY };
            r.add_linear_raw(a.coeffs.clone(), -a.constant, up);
        }
    }
    for ind in p.indicators() {
        let z = ind.binary;
        let (lo, hi) = (s.lower[z], s.upper[z]);
        let row = &ind.row;
        if lo == hi {
            if (lo == 1.0) == ind.active_value {
                r.add_linear_raw(row.coeffs.clone(), row.lower, row.upper);
            }
            continue;
        }
        let (amin, amax) = row_range(&row.coeffs, &s.lower, &s.upper);
        let act = ind.active_value;
        if row.upper.is_finite() && amax.is_finite() && amax > row.upper {
            // a'x <= u + M (1 - z) (active 1) or a'x <= u + M z (active 0).
            let m = amax - row.upper;
            let mut coeffs = row.coeffs.clone();
            coeffs.push((z, if act { m } else { -m }));
            r.add_linear_raw(coeffs, f64::NEG_INFINITY, row.upper + if act { m } else { 0.0 });
        }
        if row.lower.is_finite() && amin.is_finite() && amin < row.lower {
            // a'x >= l - M (1 - z) (active 1) or a'x >= l - M z (active 0).
            let m = row.lower - amin;
            let mut coeffs = row.coeffs.clone();
            coeffs.push((z, if act { -m } else { m }));
            r.add_linear_raw(coeffs, row.lower - if act { m } else { 0.0 }, f64::INFINITY);
        }
    }
    r
}

/// What to do with a node's relaxation result.
enum Decision {
    /// Branch: preferred child first.
    Branch(Fix, Fix),
    /// A broken disjunction: one child per listed binary, fixing it to 1
    /// (preferred first).
    Cover(Vec<usize>),
    /// Integral and feasible: a candidate incumbent (point, objective).
    Feasible(Vec<f64>, f64),
    /// Nothing left to branch on but the point is not feasible.
    Stuck,
}

impl<S: Solver> BranchAndBound<S> {
    fn first_unfixed(p: &Problem, s: &NodeState) -> Option<Decision> {
        if let Some(i) =
            (0..p.num_vars()).find(|&i| p.vars()[i].kind == VarKind::Binary && s.lower[i] < s.upper[i])
        {
            return Some(Decision::Branch(Fix::Bin(i, false), Fix::Bin(i, true)));
        }
        s.comp
            .iter()
            .position(Option::is_none)
            .map(|k| Decision::Branch(Fix::Comp(k, true), Fix::Comp(k, false)))
    }

    fn decide(&self, p: &Problem, groups: &Disjunctions, s: &NodeState, x: &[f64]) -> Decision {
        let o = &self.options;
        let unfixed_bin = |i: usize| p.vars()[i].kind == VarKind::Binary && s.lower[i] < s.upper[i];
        let frac = |i: usize| (x[i] - x[i].round()).abs();
        let bin_branch = |i: usize| {
            let up = x[i] >= 0.5;
            Decision::Branch(Fix::Bin(i, up), Fix::Bin(i, !up))
        };
        // Disjunctions first, read off the point (see `disjunctions`).
        let rounded = match groups.read(p, &s.lower, &s.upper, x, o.feas_tol) {
            Reading::Broken(members) => return Decision::Cover(members),
            Reading::Met(values) => values,
        };
        let mut best: Option<(usize, f64)> = None;
        for i in (0..p.num_vars()).filter(|&i| unfixed_bin(i) && !groups.is_member(i)) {
            let f = frac(i);
            if f > o.int_tol && best.is_none_or(|(_, b)| f > b) {
                best = Some((i, f));
            }
        }
        if let Some((i, _)) = best {
            return bin_branch(i);
        }
        let mut best: Option<(usize, f64, bool)> = None;
        for (k, c) in p.complementarity().iter().enumerate() {
            if s.comp[k].is_some() {
                continue;
            }
            let (f, g) = (c.f.eval(x), c.g.eval(x));
            let m = f.min(g);
            if m > o.feas_tol && best.is_none_or(|(_, b, _)| m > b) {
                best = Some((k, m, f <= g));
            }
        }
        if let Some((k, _, f_first)) = best {
            return Decision::Branch(Fix::Comp(k, f_first), Fix::Comp(k, !f_first));
        }
        for ind in p.indicators() {
            let z = ind.binary;
            if unfixed_bin(z)
                && !groups.is_member(z)
                && (x[z] > 0.5) == ind.active_value
                && ind.row.violation(x) > o.feas_tol
            {
                return bin_branch(z);
            }
        }
        let mut xr = x.to_vec();
        for (i, v) in p.vars().iter().enumerate() {
            if v.kind == VarKind::Binary {
                xr[i] = xr[i].round().clamp(0.0, 1.0);
            }
        }
        for (i, v) in rounded {
            xr[i] = v;
        }
        if p.max_violation(&xr) <= o.feas_tol {
            let obj = p.objective_value(&xr);
            return Decision::Feasible(xr, obj);
        }
        // Rounding broke feasibility: branch on the most fractional unfixed binary left.
        let mut best: Option<(usize, f64)> = None;
        for i in (0..p.num_vars()).filter(|&i| unfixed_bin(i)) {
            if best.is_none_or(|(_, b)| frac(i) > b) {
                best = Some((i, frac(i)));
            }
        }
        match best {
            Some((i, _)) => bin_branch(i),
            None => Decision::Stuck,
        }
    }
}

/// The children of `node` (relaxation value `bound`), one per fix: the
/// first is returned (the dive goes on with it), the others are queued.
fn children(
    heap: &mut BinaryHeap<Node>,
    next_id: &mut u64,
    node: &Node,
    bound: f64,
    fixes: &[Fix],
) -> Option<Node> {
    let mut first = None;
    for &fix in fixes {
        *next_id += 1;
        let child = Node {
            fixes: Some(Rc::new(Chain {
                fix,
                parent: node.fixes.clone(),
            })),
            bound,
            id: *next_id,
        };
        if first.is_none() {
            first = Some(child);
        } else {
            heap.push(child);
        }
    }
    first
}

impl<S: Solver> Solver for BranchAndBound<S> {
    fn name(&self) -> &'static str {
        NAME
    }

    fn capabilities(&self) -> Capabilities {
        capabilities_over(self.inner.capabilities())
    }

    fn solve(
        &self,
        problem: &Problem,
        settings: &Settings,
        warm: Option<&WarmStart>,
    ) -> Result<Solution, SolveError> {
        check_problem(self, problem, settings, warm)?;
        let o = &self.options;
        o.validate()?;
        crate::solver::check_binary_bounds(problem, NAME)?;
        let start = Instant::now();
        let deadline = settings.time_limit.map(|t| start + t);
        let mut base = problem.clone();
        if self.inner.capabilities().needs_convex_cost {
            base.validate_convex_cost()?;
            base.objective.psd_by_construction = true;
        }
        let mut inner_settings = settings.clone();
        inner_settings.max_iter = Settings::default().max_iter;
        inner_settings.verbose = false;
        let gap = |inc: f64| o.mip_gap_abs.max(o.mip_gap_rel * inc.abs());
        let groups = if o.disjunctions {
            Disjunctions::find(&base)
        } else {
            Disjunctions::default()
        };

        let mut incumbent: Option<(Vec<f64>, f64)> = None;
        if let Some(w) = warm {
            if w.x.len() == problem.num_vars() && problem.max_violation(&w.x) <= o.feas_tol {
                incumbent = Some((w.x.clone(), problem.objective_value(&w.x)));
            }
        }
        let mut heap = BinaryHeap::new();
        let mut next_id = 0u64;
        let mut dive = Some(Node {
            fixes: None,
            bound: f64::NEG_INFINITY,
            id: 0,
        });
        let mut pruned_min = f64::INFINITY;
        let mut nodes = 0usize;
        let mut trouble = false;
        let mut stop: Option<Status> = None;
        let mut unbounded = false;
        while let Some(node) = dive.take().or_else(|| heap.pop()) {
            if let Some((_, inc)) = &incumbent {
                if node.bound >= inc - gap(*inc) {
                    pruned_min = pruned_min.min(node.bound);
                    continue;
                }
            }
            if nodes >= o.node_limit {
                stop = Some(Status::NodeLimit);
                heap.push(node);
                break;
            }
            let left = match deadline {
                Some(d) => match d.checked_duration_since(Instant::now()) {
                    Some(l) if !l.is_zero() => Some(l),
                    _ => {
                        stop = Some(Status::TimeLimit);
                        heap.push(node);
                        break;
                    }
                },
                None => None,
            };
            inner_settings.time_limit = left;
            nodes += 1;
            let state = node_state(&base, node.fixes.as_ref());
            let relax = relaxation(&base, &state);
            let sol = self.inner.solve(&relax, &inner_settings, None)?;
            let (decision, bound) = match sol.status {
                Status::PrimalInfeasible => continue,
                Status::TimeLimit => {
                    stop = Some(Status::TimeLimit);
                    heap.push(node);
                    break;
                }
                st if st.is_solved() && sol.x.len() == base.num_vars() && sol.objective.is_finite() => {
                    let bound = sol.objective.max(node.bound);
                    if let Some((_, inc)) = &incumbent {
                        if bound >= inc - gap(*inc) {
                            pruned_min = pruned_min.min(bound);
                            continue;
                        }
                    }
                    (self.decide(&base, &groups, &state, &sol.x), bound)
                }
                Status::DualInfeasible => match Self::first_unfixed(&base, &state) {
                    Some(d) => (d, f64::NEG_INFINITY),
                    None => {
                        unbounded = true;
                        break;
                    }
                },
                _ => match Self::first_unfixed(&base, &state) {
                    Some(d) => (d, node.bound),
                    None => {
                        trouble = true;
                        continue;
                    }
                },
            };
            match decision {
                Decision::Branch(first, second) => {
                    let fixes = [first, second];
                    dive = children(&mut heap, &mut next_id, &node, bound, &fixes);
                }
                Decision::Cover(members) => {
                    let fixes: Vec<Fix> = members.into_iter().map(|i| Fix::Bin(i, true)).collect();
                    dive = children(&mut heap, &mut next_id, &node, bound, &fixes);
                }
                Decision::Feasible(x, obj) => {
                    if incumbent.as_ref().is_none_or(|(_, inc)| obj < *inc) {
                        incumbent = Some((x, obj));
                    }
                    pruned_min = pruned_min.min(bound);
                }
                Decision::Stuck => trouble = true,
            }
        }
        let open_min = heap
            .iter()
            .chain(dive.iter())
            .map(|n| n.bound)
            .fold(f64::INFINITY, f64::min);
        let inc_obj = incumbent.as_ref().map_or(f64::INFINITY, |(_, v)| *v);
        let bound = open_min.min(pruned_min).min(inc_obj);
        let status = if unbounded {
            Status::DualInfeasible
        } else if let Some(s) = stop {
            s
        } else if incumbent.is_some() {
            if trouble {
                Status::AlmostOptimal
            } else {
                Status::Optimal
            }
        } else if trouble {
            Status::NumericalError
        } else {
            Status::PrimalInfeasible
        };
        let (x, objective) = match (&incumbent, status) {
            (_, Status::DualInfeasible) => (Vec::new(), f64::NAN),
            (Some((x, v)), _) => (x.clone(), *v),
            (None, _) => (Vec::new(), f64::NAN),
        };
        let bound = (bound.is_finite() && status != Status::DualInfeasible).then_some(bound);
        let gap = match bound {
            Some(b) if objective.is_finite() => Some(objective - b),
            _ => None,
        };
        Ok(Solution {
            status,
            x,
            duals: Duals::default(),
            objective,
            iterations: nodes,
            solve_time: start.elapsed(),
            backend: NAME,
            details: SolutionDetails::BranchAndBound { bound, nodes, gap },
        })
    }
}
