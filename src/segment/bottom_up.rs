//! Greedy bottom-up segmentation (Keogh et al.).
use super::{SegmentCost, SegmentPath};

/// Bottom-up segmentations of `cost`'s signal into `1, …, min(max_segments,
/// T / min_len)` segments of at least `min_len` steps (`min_len` below 2
/// is taken as 2).
///
/// Starts from `T / min_len` segments of `min_len` steps (the last one
/// takes the remainder) and repeatedly merges the adjacent pair whose
/// merge raises the total error least. Greedy: switch times can only be
/// multiples of `min_len` unless [`super::refine`] moves them afterwards,
/// and an early merge across a true switch is never undone, so short
/// segments next to each other can come out wrong even without noise.
/// `O(T² / min_len²)` comparisons and `O(T k)` cost evaluations.
pub fn bottom_up(cost: &SegmentCost, max_segments: usize, min_len: usize) -> SegmentPath {
    let t_len = cost.len();
    let m = min_len.max(2);
    let initial = t_len / m;
    let keep = max_segments.min(initial);
    let mut path = SegmentPath {
        errors: vec![0.0; keep],
        switch_times: vec![Vec::new(); keep],
    };
    if keep == 0 {
        return path;
    }
    // bounds[i]..bounds[i + 1] is segment i.
    let mut bounds: Vec<usize> = (0..initial).map(|i| i * m).collect();
    bounds.push(t_len);
    let mut seg_cost: Vec<f64> = bounds.windows(2).map(|w| cost.cost(w[0], w[1])).collect();
    let merge_cost = |bounds: &[usize], seg_cost: &[f64], i: usize| {
        cost.cost(bounds[i], bounds[i + 2]) - seg_cost[i] - seg_cost[i + 1]
    };
    let mut merges: Vec<f64> = (0..initial.saturating_sub(1))
        .map(|i| merge_cost(&bounds, &seg_cost, i))
        .collect();
    loop {
        let count = seg_cost.len();
        if count <= keep {
            path.errors[count - 1] = seg_cost.iter().sum::<f64>().max(0.0);
            path.switch_times[count - 1] = bounds[1..count].to_vec();
        }
        if count == 1 {
            break;
        }
        let mut i = 0;
        for (j, &c) in merges.iter().enumerate() {
            if c < merges[i] {
                i = j;
            }
        }
        // Merge segments i and i + 1.
        bounds.remove(i + 1);
        seg_cost[i] = cost.cost(bounds[i], bounds[i + 1]);
        seg_cost.remove(i + 1);
        merges.remove(i);
        if i + 1 < seg_cost.len() {
            merges[i] = merge_cost(&bounds, &seg_cost, i);
        }
        if i > 0 {
            merges[i - 1] = merge_cost(&bounds, &seg_cost, i - 1);
        }
    }
    path
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_a_kink_at_an_even_step() {
        let signal: Vec<Vec<f64>> = (0..30)
            .map(|t| vec![if t < 12 { t as f64 } else { 24.0 - t as f64 }])
            .collect();
        let cost = SegmentCost::new(&signal).unwrap();
        let path = bottom_up(&cost, 3, 2);
        assert_eq!(path.errors.len(), 3);
        assert_eq!(path.switch_times[1], vec![12]);
        assert!(path.errors[1] < 1e-9);
        assert!(path.errors[0] > 1.0);
    }
}
