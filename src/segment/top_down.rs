//! Greedy top-down segmentation (Keogh et al.), the paper's method.
use super::{SegmentCost, SegmentPath};

struct Piece {
    start: usize,
    end: usize,
    /// Best split `(s, gain)`; `None` if the piece is too short to split.
    split: Option<(usize, f64)>,
}

fn best_split(cost: &SegmentCost, start: usize, end: usize, m: usize) -> Option<(usize, f64)> {
    if end - start < 2 * m {
        return None;
    }
    let whole = cost.cost(start, end);
    let mut best: Option<(usize, f64)> = None;
    for s in start + m..=end - m {
        let gain = whole - cost.cost(start, s) - cost.cost(s, end);
        if best.is_none_or(|(_, g)| gain > g) {
            best = Some((s, gain));
        }
    }
    best
}

/// Top-down segmentations of `cost`'s signal into `1, 2, …` segments of at
/// least `min_len` steps (`min_len` below 2 is taken as 2), up to
/// `max_segments` or until no piece can be split.
///
/// Starting from one segment, each step adds the split (over every piece
/// and position) that lowers the total error most; the segmentations are
/// nested. Each step costs `O(T k)` for the two new pieces. Greedy: the
/// result may be worse than [`super::optimal`], and it can stop short of
/// `T / min_len` segments when earlier splits leave pieces that cannot be
/// split further.
pub fn top_down(cost: &SegmentCost, max_segments: usize, min_len: usize) -> SegmentPath {
    let t_len = cost.len();
    let m = min_len.max(2);
    let mut path = SegmentPath::default();
    if t_len < m || max_segments == 0 {
        return path;
    }
    let mut pieces = vec![Piece {
        start: 0,
        end: t_len,
        split: best_split(cost, 0, t_len, m),
    }];
    let mut times: Vec<usize> = Vec::new();
    let mut total = cost.total();
    loop {
        path.errors.push(total.max(0.0));
        path.switch_times.push(times.clone());
        if pieces.len() >= max_segments {
            break;
        }
        let mut chosen: Option<(usize, usize, f64)> = None;
        for (i, piece) in pieces.iter().enumerate() {
            if let Some((s, gain)) = piece.split {
                if chosen.is_none_or(|(_, _, g)| gain > g) {
                    chosen = Some((i, s, gain));
                }
            }
        }
        let Some((i, s, gain)) = chosen else { break };
        let (start, end) = (pieces[i].start, pieces[i].end);
        pieces[i] = Piece {
            start,
            end: s,
            split: best_split(cost, start, s, m),
        };
        pieces.insert(
            i + 1,
            Piece {
                start: s,
                end,
                split: best_split(cost, s, end, m),
            },
        );
        total -= gain;
        let at = times.partition_point(|&x| x < s);
        times.insert(at, s);
        // Recompute the total now and then to stop drift.
        if pieces.len() % 8 == 0 {
            total = cost.cost_of(&times);
        }
    }
    path
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_a_single_kink_and_nests() {
        let signal: Vec<Vec<f64>> = (0..30)
            .map(|t| vec![if t < 11 { t as f64 } else { 22.0 - t as f64 }])
            .collect();
        let cost = SegmentCost::new(&signal).unwrap();
        let path = top_down(&cost, 4, 2);
        assert_eq!(path.switch_times[1], vec![11]);
        assert!(path.errors[1] < 1e-9);
        assert_eq!(path.errors.len(), 4);
        assert!(path.switch_times[3].contains(&11));
        assert!(path.errors.windows(2).all(|w| w[1] <= w[0] + 1e-12));
    }

    #[test]
    fn stops_when_nothing_can_be_split() {
        let signal: Vec<Vec<f64>> = (0..5).map(|t| vec![t as f64]).collect();
        let cost = SegmentCost::new(&signal).unwrap();
        assert_eq!(top_down(&cost, 10, 2).errors.len(), 2);
    }
}
