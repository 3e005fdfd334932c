//! Which mode may follow which in a searched sequence
//! ([`PlanSettings::transitions`](super::PlanSettings::transitions)).
//!
//! The paper's breadth-first search ([`Transitions::Any`]) tries every
//! sequence with no mode twice in a row: `m (m - 1)^(d - 1)` sequences at
//! depth `d`, which is 134,456 at depth 6 over the eight lifted stacking
//! modes. [`Transitions::Demonstrated`] follows the order the
//! demonstrations went, as each model's `mode_sequence` records it:
//!
//! - within a model, mode `b` may follow mode `a` when `b` followed `a` in
//!   its training sequence (a mode repeated there may repeat);
//! - the last mode of any model's sequence may be followed by the first
//!   mode of any model's sequence (one demonstrated task after another);
//! - a plan starts with the first mode of some model's sequence, as every
//!   demonstration did; a replan from an observed state may start with any
//!   mode (it resumes a task in the middle);
//! - a plan ends with the last mode of some model's sequence, as every
//!   demonstration did. A mode's rows tie each state to the next one, and
//!   a plan's last state has no next one: a plan that stopped in the
//!   middle of a task (a carry) would leave what its last state's rows
//!   reach through the next state free, and the planner would move the
//!   carried block to its goal in the last step.
//!
//! [`Transitions::Approaches`] (the default) adds one rule to these: a first mode (the
//! approach that began a demonstration, before it touched anything) may
//! hand over to any first mode, itself included (a repeat is a change of
//! velocity). Recombinations that approach one task, do it, back off and
//! approach another (push, then pick) need it.
//!
//! A lifted model ([`super::lift`]) has one copy of its source's modes
//! per object and keeps its source's `mode_sequence` (the first copy's
//! indices): the rule applies to each copy. Modes that no sequence names
//! are never searched.
use crate::learn::ModeModel;

/// Which mode may follow which (module docs).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Transitions {
    /// Any mode after any other, never the same twice in a row (the paper's).
    Any,
    /// In the order the demonstrations went (module docs).
    Demonstrated,
    /// As demonstrated, and any first mode after any first mode (module
    /// docs); the default.
    #[default]
    Approaches,
}

impl Transitions {
    /// The name used on the command line: `any`, `demonstrated` or `approaches`.
    pub fn name(self) -> &'static str {
        match self {
            Transitions::Any => "any",
            Transitions::Demonstrated => "demonstrated",
            Transitions::Approaches => "approaches",
        }
    }
}

/// The modes a sequence may start with and each mode's successors, over
/// the union of the models' modes (model 1's modes after model 0's, ...).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Graph {
    /// The modes a sequence may start with, ascending.
    pub starts: Vec<usize>,
    /// `next[a]`: the modes that may follow `a`, ascending.
    pub next: Vec<Vec<usize>>,
    /// The modes a sequence may end with, ascending.
    pub ends: Vec<usize>,
}

impl Graph {
    /// The graph of `rule` over `models`; with `any_start`, every mode may
    /// start a sequence.
    pub fn new(models: &[ModeModel], rule: Transitions, any_start: bool) -> Graph {
        let m: usize = models.iter().map(|md| md.modes.len()).sum();
        let (mut starts, mut next, mut ends) = match rule {
            Transitions::Any => (
                (0..m).collect(),
                (0..m).map(|a| (0..m).filter(|&b| b != a).collect()).collect(),
                (0..m).collect(),
            ),
            Transitions::Demonstrated => demonstrated(models, m),
            Transitions::Approaches => {
                let (starts, mut next, ends) = demonstrated(models, m);
                for &a in &starts {
                    next[a].extend(starts.iter().copied());
                }
                (starts, next, ends)
            }
        };
        if any_start {
            starts = (0..m).collect();
        }
        for n in &mut next {
            n.sort_unstable();
            n.dedup();
        }
        starts.sort_unstable();
        starts.dedup();
        ends.sort_unstable();
        ends.dedup();
        Graph { starts, next, ends }
    }

    /// Number of sequences of length `d` (saturating).
    pub fn count(&self, d: usize) -> usize {
        if d == 0 {
            return 1;
        }
        // ways[a]: sequences of the remaining length that start at a.
        let mut ways: Vec<usize> = (0..self.next.len())
            .map(|a| usize::from(self.ends.contains(&a)))
            .collect();
        for _ in 1..d {
            ways = self
                .next
                .iter()
                .map(|n| n.iter().fold(0usize, |acc, &b| acc.saturating_add(ways[b])))
                .collect();
        }
        self.starts
            .iter()
            .fold(0usize, |acc, &a| acc.saturating_add(ways[a]))
    }

    /// The sequences of length `d` in lexicographic order.
    pub fn sequences(&self, d: usize) -> Vec<Vec<usize>> {
        let mut out = Vec::new();
        if d == 0 {
            return out;
        }
        let mut stack: Vec<Vec<usize>> = self.starts.iter().rev().map(|&a| vec![a]).collect();
        while let Some(s) = stack.pop() {
            if s.len() == d {
                if self.ends.contains(&s[d - 1]) {
                    out.push(s);
                }
                continue;
            }
            let last = s[s.len() - 1];
            for &b in self.next[last].iter().rev() {
                let mut t = s.clone();
                t.push(b);
                stack.push(t);
            }
        }
        out
    }
}

/// How many copies of its source's modes a model holds: the number of
/// objects when it is lifted ([`super::lift`] names its modes
/// `<mode>@<object>`, one block of the source's modes per object), else 1.
fn lifted_copies(model: &ModeModel) -> usize {
    let objects: Vec<&str> = model
        .modes
        .iter()
        .filter_map(|m| m.name.rsplit_once('@').map(|(_, o)| o))
        .collect();
    let n = model.modes.len();
    if n == 0 || objects.len() != n {
        return 1;
    }
    let mut blocks: Vec<&str> = objects.clone();
    blocks.dedup();
    let copies = blocks.len();
    let mut distinct = blocks.clone();
    distinct.sort_unstable();
    distinct.dedup();
    // Contiguous, equal blocks, one per object.
    let equal = n % copies == 0
        && distinct.len() == copies
        && objects.chunks(n / copies).all(|c| c.iter().all(|o| *o == c[0]));
    if equal {
        copies
    } else {
        1
    }
}

/// [`Transitions::Demonstrated`]'s starts, successors and ends over `m` modes.
fn demonstrated(models: &[ModeModel], m: usize) -> (Vec<usize>, Vec<Vec<usize>>, Vec<usize>) {
    let mut next = vec![Vec::new(); m];
    let (mut starts, mut ends) = (Vec::new(), Vec::new());
    let mut offset = 0;
    for model in models {
        let n = model.modes.len();
        let seq: Vec<usize> = model.mode_sequence.iter().copied().filter(|&a| a < n).collect();
        if let (Some(&first), Some(&last)) = (seq.first(), seq.last()) {
            let copies = lifted_copies(model);
            let base = n / copies;
            for c in 0..copies {
                let at = |a: usize| offset + c * base + a;
                for w in seq.windows(2) {
                    next[at(w[0])].push(at(w[1]));
                }
                starts.push(at(first));
                ends.push(at(last));
            }
        }
        offset += n;
    }
    for &e in &ends {
        next[e].extend(starts.iter().copied());
    }
    (starts, next, ends)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model(modes: usize, seq: Vec<usize>) -> ModeModel {
        let mut m = ModeModel::from_rows(
            vec!["x".into()],
            (0..modes).map(|i| (format!("m{i}"), Vec::new())).collect(),
            None,
        );
        m.mode_sequence = seq;
        m
    }

    /// `model`, lifted to `objects` (the names [`super::super::lift`] gives).
    fn lifted(modes: usize, seq: Vec<usize>, objects: &[&str]) -> ModeModel {
        let mut m = model(modes * objects.len(), seq);
        for (i, mode) in m.modes.iter_mut().enumerate() {
            mode.name = format!("m{}@{}", i % modes, objects[i / modes]);
        }
        m
    }

    #[test]
    fn any_is_the_papers_search() {
        let g = Graph::new(&[model(3, vec![0, 1, 2])], Transitions::Any, false);
        for d in 1..=4 {
            assert_eq!(g.sequences(d), super::super::sequences(3, d));
            assert_eq!(g.count(d), g.sequences(d).len());
        }
    }

    #[test]
    fn demonstrated_follows_the_training_order_and_chains_models() {
        // Two two-mode models, the second lifted to two objects (4 modes).
        let g = Graph::new(
            &[model(2, vec![0, 1]), lifted(2, vec![0, 1], &["a", "b"])],
            Transitions::Demonstrated,
            false,
        );
        assert_eq!(g.starts, vec![0, 2, 4]);
        assert_eq!(g.next[0], vec![1]);
        assert_eq!(g.next[1], vec![0, 2, 4]);
        assert_eq!(g.next[4], vec![5]);
        assert!(g.next[2] == vec![3] && g.next[3] == vec![0, 2, 4] && g.next[5] == vec![0, 2, 4]);
        assert_eq!(g.sequences(2), vec![vec![0, 1], vec![2, 3], vec![4, 5]]);
        assert_eq!(g.count(4), 9);
        assert_eq!(g.sequences(4).len(), 9);
        assert!(g.sequences(4).contains(&vec![4, 5, 0, 1]));
        // A replan may start anywhere; every sequence ends as a
        // demonstration did.
        let r = Graph::new(&[model(2, vec![0, 1])], Transitions::Demonstrated, true);
        assert_eq!(r.sequences(1), vec![vec![1]]);
        assert_eq!(r.sequences(2), vec![vec![0, 1]]);
        assert_eq!(g.ends, vec![1, 3, 5]);
        assert!(g.sequences(3).iter().all(|s| [1, 3, 5].contains(&s[2])));
    }

    #[test]
    fn approaches_may_hand_over_to_any_first_mode() {
        // Pick [0, 1] and push [2, 3]: approach push, push, back off,
        // approach pick, carry.
        let g = Graph::new(
            &[model(2, vec![0, 1]), model(2, vec![0, 1])],
            Transitions::Approaches,
            false,
        );
        assert_eq!(g.next[0], vec![0, 1, 2]);
        assert_eq!(g.next[2], vec![0, 2, 3]);
        assert_eq!(g.next[1], vec![0, 2]);
        assert!(g.sequences(5).contains(&vec![2, 3, 2, 0, 1]));
        let d = Graph::new(
            &[model(2, vec![0, 1]), model(2, vec![0, 1])],
            Transitions::Demonstrated,
            false,
        );
        assert!(!d.sequences(5).contains(&vec![2, 3, 2, 0, 1]));
        // Starts 2, then per depth: a start goes to 2 starts or its end, an
        // end to 2 starts; only sequences that end in an end count.
        assert_eq!((1..=4).map(|n| g.count(n)).collect::<Vec<_>>(), vec![0, 2, 4, 12]);
        for n in 1..=4 {
            assert_eq!(g.sequences(n).len(), g.count(n));
        }
    }

    #[test]
    fn only_lifted_names_make_copies() {
        // Three modes of one model, the first demonstrated alone: not copies.
        let g = Graph::new(&[model(3, vec![0])], Transitions::Demonstrated, false);
        assert_eq!(g.starts, vec![0]);
        assert_eq!(g.sequences(2), vec![vec![0, 0]]);
        // Lifted to three objects: each copy repeats.
        let g = Graph::new(
            &[lifted(1, vec![0], &["a", "b", "c"])],
            Transitions::Demonstrated,
            false,
        );
        assert_eq!(g.starts, vec![0, 1, 2]);
        assert_eq!(g.count(2), 9);
        // Names with '@' that do not form equal blocks: one copy.
        let mut m = lifted(2, vec![0, 1], &["a", "b"]);
        m.modes[1].name = "m1@b".into();
        assert_eq!(lifted_copies(&m), 1);
    }

    #[test]
    fn a_one_mode_model_may_repeat_and_unnamed_modes_are_never_searched() {
        let g = Graph::new(&[model(1, vec![0])], Transitions::Demonstrated, false);
        assert_eq!(g.sequences(3), vec![vec![0, 0, 0]]);
        let g = Graph::new(&[model(3, vec![0, 2])], Transitions::Demonstrated, false);
        assert_eq!(g.sequences(2), vec![vec![0, 2]]);
        assert!(g.sequences(3).iter().all(|s| !s.contains(&1)));
    }
}
