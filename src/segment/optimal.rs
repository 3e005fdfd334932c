//! Optimal segmentation for every number of segments, by dynamic programming.
use super::{SegmentCost, SegmentPath};

/// The minimum-error segmentations of `cost`'s signal into `1, 2, …,
/// min(max_segments, T / min_len)` segments of at least `min_len` steps
/// (`min_len` below 2 is taken as 2).
///
/// `D[j][b]`, the least error of `j` segments covering steps `0..b`, is
/// `min_a D[j-1][a] + E(a, b)`; one sweep over the pairs `a < b` fills all
/// `j` at once, evaluating each segment cost once: `O(T² k + K T²)` time,
/// `O(K T)` memory. Ties go to the earliest switch time.
pub fn optimal(cost: &SegmentCost, max_segments: usize, min_len: usize) -> SegmentPath {
    let t_len = cost.len();
    let m = min_len.max(2);
    let kmax = max_segments.min(t_len / m);
    if kmax == 0 {
        return SegmentPath::default();
    }
    let w = t_len + 1;
    let mut best = vec![f64::INFINITY; (kmax + 1) * w];
    let mut arg = vec![0usize; (kmax + 1) * w];
    let mut row = vec![0.0; w];
    best[0] = 0.0;
    for b in m..=t_len {
        best[w + b] = cost.cost(0, b);
        // The top layer is only read at b = T; the others only where a
        // further segment of at least m steps fits after b.
        let jmax = if b == t_len {
            (b / m).min(kmax)
        } else if b + m <= t_len {
            (b / m).min(kmax - 1)
        } else {
            1
        };
        if jmax < 2 {
            continue;
        }
        // row[a - m] = E(a, b) for the last segment a..b, a in m..=b-m.
        cost.costs_ending_at(b, m..b - m + 1, &mut row);
        for j in 2..=jmax {
            // `j - 1` segments fit in `0..a` only if a >= (j - 1) m.
            let first = (j - 1) * m;
            let prev = &best[(j - 1) * w..j * w];
            let mut value = f64::INFINITY;
            let mut at = 0;
            for a in first..=b - m {
                let cand = prev[a] + row[a - m];
                if cand < value {
                    value = cand;
                    at = a;
                }
            }
            best[j * w + b] = value;
            arg[j * w + b] = at;
        }
    }
    let mut path = SegmentPath::default();
    for segments in 1..=kmax {
        let mut times = Vec::with_capacity(segments - 1);
        let mut b = t_len;
        for j in (2..=segments).rev() {
            b = arg[j * w + b];
            times.push(b);
        }
        times.reverse();
        path.errors.push(best[segments * w + t_len]);
        path.switch_times.push(times);
    }
    path
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every segmentation of `0..t` into `segments` pieces of at least `m` steps.
    fn all(
        t: usize,
        segments: usize,
        m: usize,
        start: usize,
        acc: &mut Vec<usize>,
        out: &mut Vec<Vec<usize>>,
    ) {
        if segments == 1 {
            if t - start >= m {
                out.push(acc.clone());
            }
            return;
        }
        for s in start + m..=t.saturating_sub(m) {
            acc.push(s);
            all(t, segments - 1, m, s, acc, out);
            acc.pop();
        }
    }

    #[test]
    fn matches_exhaustive_search() {
        let signal: Vec<Vec<f64>> = (0..13)
            .map(|t| {
                let x = t as f64;
                vec![(x * 0.7).sin(), (x * x * 0.05).cos() + 0.1 * x]
            })
            .collect();
        let cost = SegmentCost::new(&signal).unwrap();
        for m in 2..=3 {
            let path = optimal(&cost, 5, m);
            assert_eq!(path.errors.len(), 5.min(13 / m));
            for (i, err) in path.errors.iter().enumerate() {
                let mut out = Vec::new();
                all(13, i + 1, m, 0, &mut Vec::new(), &mut out);
                let brute = out.iter().map(|s| cost.cost_of(s)).fold(f64::INFINITY, f64::min);
                assert!((err - brute).abs() <= 1e-12 * (1.0 + brute), "{err} vs {brute}");
                assert!((cost.cost_of(&path.switch_times[i]) - err).abs() <= 1e-12 * (1.0 + brute));
                assert!(path.switch_times[i].windows(2).all(|w| w[1] - w[0] >= m));
            }
        }
    }

    #[test]
    fn too_short_gives_an_empty_path() {
        let cost = SegmentCost::new(&[vec![1.0]]).unwrap();
        assert!(optimal(&cost, 3, 2).errors.is_empty());
    }
}
