//! Local refinement of switch times.
use super::SegmentCost;

/// Moves each switch time to the position between its neighbours that
/// minimises the error of its two segments (keeping segments at least
/// `min_len` steps long, `min_len` below 2 taken as 2), sweeping until no
/// switch time moves (at most 100 sweeps). The total error never rises;
/// an optimal segmentation is left unchanged. Returns the number of moves.
pub fn refine(cost: &SegmentCost, switch_times: &mut [usize], min_len: usize) -> usize {
    let m = min_len.max(2);
    let n = switch_times.len();
    let mut moves = 0;
    for _ in 0..100 {
        let mut moved = false;
        for i in 0..n {
            let prev = if i == 0 { 0 } else { switch_times[i - 1] };
            let next = if i + 1 < n {
                switch_times[i + 1]
            } else {
                cost.len()
            };
            if next < prev + 2 * m {
                continue;
            }
            let here = switch_times[i];
            let current = cost.cost(prev, here) + cost.cost(here, next);
            let mut best = (here, current);
            for s in prev + m..=next - m {
                let c = cost.cost(prev, s) + cost.cost(s, next);
                if c < best.1 - 1e-12 * (1.0 + current) {
                    best = (s, c);
                }
            }
            if best.0 != here {
                switch_times[i] = best.0;
                moved = true;
                moves += 1;
            }
        }
        if !moved {
            break;
        }
    }
    moves
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn moves_an_off_by_one_break() {
        let signal: Vec<Vec<f64>> = (0..20)
            .map(|t| vec![if t < 9 { 0.0 } else { 1.0 }, t as f64])
            .collect();
        let cost = SegmentCost::new(&signal).unwrap();
        let mut times = vec![10];
        assert_eq!(refine(&cost, &mut times, 2), 1);
        assert_eq!(times, vec![9]);
        assert_eq!(refine(&cost, &mut times, 2), 0);
    }
}
