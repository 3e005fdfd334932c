//! Segmenting a set of demonstrations with one shared number of segments.
use super::{
    bottom_up, check_signal, choose_count, feature_scales, optimal, refine, top_down, Abscissa, Method,
    SegmentCost, SegmentCount, SegmentError, SegmentSettings, NOISE_FLOOR,
};

/// The segmentation found for each number of segments `1, 2, …` of one signal.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SegmentPath {
    /// `errors[K - 1]`: total least-squares error with `K` segments.
    pub errors: Vec<f64>,
    /// `switch_times[K - 1]`: the `K − 1` switch times.
    pub switch_times: Vec<Vec<usize>>,
}

impl SegmentPath {
    /// The largest number of segments in the path.
    pub fn max_segments(&self) -> usize {
        self.errors.len()
    }
}

/// The result of [`segment_set`].
#[derive(Debug, Clone, PartialEq)]
pub struct Segmentation {
    /// The number of segments `K` shared by every demo.
    pub num_segments: usize,
    /// Per demo, the `K − 1` switch times (first step of each segment after the first).
    pub switch_times: Vec<Vec<usize>>,
    /// Per demo, the root-mean-square residual `sqrt(E / (T · k))` of the
    /// fit, in normalised units (`k` = the number of active features).
    pub rms: Vec<f64>,
    /// For [`SegmentCount::Auto`], the criterion of each candidate `K = 1, 2, …`
    /// (see [`super::choose_count`]); empty otherwise.
    pub criterion: Vec<f64>,
    /// The divisor applied to each feature (see [`super::feature_scales`]).
    pub scales: Vec<f64>,
}

/// Runs `method`; greedy paths are refined entry by entry when `refine` is set.
fn run(
    method: Method,
    cost: &SegmentCost,
    max_segments: usize,
    min_len: usize,
    refine_greedy: bool,
) -> SegmentPath {
    let mut path = match method {
        Method::TopDown => top_down(cost, max_segments, min_len),
        Method::BottomUp => bottom_up(cost, max_segments, min_len),
        Method::Optimal => return optimal(cost, max_segments, min_len),
    };
    if refine_greedy {
        for (times, error) in path.switch_times.iter_mut().zip(&mut path.errors) {
            if refine(cost, times, min_len) > 0 {
                *error = cost.cost_of(times);
            }
        }
    }
    path
}

/// A path that stops short of `segments`: either the demo is too short or
/// top-down splitting got stuck.
fn short_path_error(
    demo: usize,
    segments: usize,
    len: usize,
    min_len: usize,
    reached: usize,
) -> SegmentError {
    if segments > len / min_len {
        SegmentError::TooManySegments {
            demo,
            requested: segments,
            max: len / min_len,
            len,
            min_len,
        }
    } else {
        SegmentError::TopDownStuck {
            demo,
            requested: segments,
            reached,
        }
    }
}

/// Segments every demo (`T_d` rows of `k` features; demos may differ in
/// `T_d`) into the same number of segments.
///
/// Features are scaled as [`SegmentSettings::normalisation`] says, the
/// number of segments is chosen as [`SegmentSettings::count`] says, each
/// demo is segmented by [`SegmentSettings::method`] for that number, and
/// greedy results are refined when [`SegmentSettings::refine`] is set
/// (before the count is chosen, so that the choice sees refined errors).
/// Errors: invalid settings, no demos, an empty, ragged or non-finite
/// demo, demos with different `k`, a demo too short for the requested
/// count, or a threshold no count meets.
pub fn segment_set<S: AsRef<[Vec<f64>]>>(
    demos: &[S],
    settings: &SegmentSettings,
) -> Result<Segmentation, SegmentError> {
    settings.validate()?;
    let Some(first) = demos.first() else {
        return Err(SegmentError::NoDemos);
    };
    let k = check_signal(first.as_ref(), 0)?;
    let m = settings.min_len;
    for (d, demo) in demos.iter().enumerate() {
        let demo = demo.as_ref();
        let kd = check_signal(demo, d)?;
        if kd != k {
            return Err(SegmentError::Ragged {
                demo: d,
                step: 0,
                expected: k,
                got: kd,
            });
        }
        if demo.len() < m {
            return Err(SegmentError::TooManySegments {
                demo: d,
                requested: 1,
                max: 0,
                len: demo.len(),
                min_len: m,
            });
        }
    }
    // Rows fitted per demo: all, or all but the last (it begins no step).
    let fitted = |d: &[Vec<f64>]| {
        if settings.fit_last_row {
            d.len()
        } else {
            d.len() - 1
        }
    };
    let fitted_rows: Vec<&[Vec<f64>]> = demos.iter().map(|d| &d.as_ref()[..fitted(d.as_ref())]).collect();
    let noise_span = match settings.abscissa {
        Abscissa::Path => super::NOISE_SPAN,
        Abscissa::Time => 0.0,
    };
    let scales = feature_scales(
        &fitted_rows,
        k,
        settings.normalisation,
        settings.min_scale_ratio,
        noise_span,
    );
    let costs = demos
        .iter()
        .map(|d| {
            let d = d.as_ref();
            let u = match settings.abscissa {
                Abscissa::Time => (0..d.len()).map(|t| t as f64).collect(),
                Abscissa::Path => path_length(d, &scales.scales),
            };
            SegmentCost::with_abscissa(d, &scales.scales, fitted(d), &u)
        })
        .collect::<Result<Vec<_>, _>>()?;
    let observations: Vec<usize> = costs
        .iter()
        .map(|c| c.fitted_rows().max(1) * scales.active)
        .collect();
    let rms = |d: usize, e: f64| (e.max(0.0) / observations[d] as f64).sqrt();
    let method = settings.method;
    let mut criterion = Vec::new();
    let (num_segments, paths) = match settings.count {
        SegmentCount::Fixed(segments) => {
            let mut paths = Vec::with_capacity(costs.len());
            for (d, cost) in costs.iter().enumerate() {
                if segments > cost.len() / m {
                    return Err(short_path_error(d, segments, cost.len(), m, 0));
                }
                let path = run(method, cost, segments, m, settings.refine);
                if path.max_segments() < segments {
                    return Err(short_path_error(d, segments, cost.len(), m, path.max_segments()));
                }
                paths.push(path);
            }
            (segments, paths)
        }
        SegmentCount::Threshold(threshold) => {
            let paths: Vec<SegmentPath> = costs
                .iter()
                .map(|c| run(method, c, settings.max_segments, m, settings.refine))
                .collect();
            let mut segments = 1;
            for (d, path) in paths.iter().enumerate() {
                match path.errors.iter().position(|&e| rms(d, e) <= threshold) {
                    Some(i) => segments = segments.max(i + 1),
                    None => {
                        let best = path.errors.iter().cloned().fold(f64::INFINITY, f64::min);
                        return Err(SegmentError::ThresholdNotReached {
                            demo: d,
                            threshold,
                            rms: rms(d, best),
                            max_segments: path.max_segments(),
                        });
                    }
                }
            }
            for (d, path) in paths.iter().enumerate() {
                if path.max_segments() < segments {
                    return Err(short_path_error(
                        d,
                        segments,
                        costs[d].len(),
                        m,
                        path.max_segments(),
                    ));
                }
            }
            (segments, paths)
        }
        SegmentCount::Auto => {
            let cap = costs
                .iter()
                .map(|c| c.len() / m)
                .min()
                .unwrap_or(1)
                .min(settings.max_segments);
            let paths: Vec<SegmentPath> = costs
                .iter()
                .map(|c| run(method, c, cap, m, settings.refine))
                .collect();
            let errors: Vec<&[f64]> = paths.iter().map(|p| p.errors.as_slice()).collect();
            let (segments, values) = choose_count(&errors, &observations, scales.active, settings.penalty);
            criterion = values;
            (segments, paths)
        }
    };
    let mut switch_times = Vec::with_capacity(paths.len());
    let mut residuals = Vec::with_capacity(paths.len());
    for (d, path) in paths.iter().enumerate() {
        let mut times = path.switch_times[num_segments - 1].clone();
        earliest_of_ties(
            &costs[d],
            &mut times,
            m,
            scales.active as f64 * NOISE_FLOOR * NOISE_FLOOR,
        );
        residuals.push(rms(d, costs[d].cost_of(&times)));
        switch_times.push(times);
    }
    Ok(Segmentation {
        num_segments,
        switch_times,
        rms: residuals,
        criterion,
        scales: scales.scales,
    })
}

/// The length of the path of `signal` (features divided by `scales`)
/// travelled up to each step.
fn path_length(signal: &[Vec<f64>], scales: &[f64]) -> Vec<f64> {
    let mut u = Vec::with_capacity(signal.len());
    let mut total = 0.0;
    for (t, row) in signal.iter().enumerate() {
        if t > 0 {
            let step: f64 = row
                .iter()
                .zip(&signal[t - 1])
                .zip(scales)
                .map(|((a, b), s)| ((a - b) / s).powi(2))
                .sum();
            total += step.sqrt();
        }
        u.push(total);
    }
    u
}

/// Moves each switch time one step earlier while that raises the error by
/// at most `tolerance` (the noise floor of one row) and keeps segments of at
/// least `min_len` steps. At a kink of position-like features the kink row
/// lies on both lines, so the switch fits as well there as one step later,
/// and contact jitter decides between them; the kink row is the first row
/// of the new mode (its step follows the new line), so near-ties go to the
/// earliest time. A jump (velocity-like features, a grasp flag) never ties.
fn earliest_of_ties(cost: &SegmentCost, times: &mut [usize], min_len: usize, tolerance: f64) {
    for i in 0..times.len() {
        let prev = if i == 0 { 0 } else { times[i - 1] };
        let next = times.get(i + 1).copied().unwrap_or(cost.len());
        while times[i] > prev + min_len {
            let s = times[i];
            let here = cost.cost(prev, s) + cost.cost(s, next);
            let earlier = cost.cost(prev, s - 1) + cost.cost(s - 1, next);
            if earlier - here > tolerance {
                break;
            }
            times[i] = s - 1;
        }
    }
}

/// Segments one signal: [`segment_set`] with a set of one; returns its switch times.
pub fn segment(signal: &[Vec<f64>], settings: &SegmentSettings) -> Result<Vec<usize>, SegmentError> {
    let mut result = segment_set(&[signal], settings)?;
    Ok(result.switch_times.pop().unwrap_or_default())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn zigzag(len: usize, at: usize) -> Vec<Vec<f64>> {
        (0..len)
            .map(|t| {
                let x = t as f64;
                vec![if t < at { x } else { 2.0 * at as f64 - x }, 1000.0 * x]
            })
            .collect()
    }

    #[test]
    fn each_demo_gets_its_own_times_and_errors_name_the_demo() {
        let demos = vec![zigzag(20, 7), zigzag(30, 18)];
        let s = SegmentSettings {
            count: SegmentCount::Fixed(2),
            ..Default::default()
        };
        let r = segment_set(&demos, &s).unwrap();
        assert_eq!(r.switch_times, vec![vec![7], vec![18]]);
        assert_eq!(r.num_segments, 2);

        let too_many = SegmentSettings {
            count: SegmentCount::Fixed(11),
            ..Default::default()
        };
        assert_eq!(
            segment_set(&demos, &too_many).unwrap_err().to_string(),
            "cannot split demo 0 (20 steps) into 11 segments of at least 2 steps: at most 10 possible"
        );
        let empty: Vec<Vec<Vec<f64>>> = Vec::new();
        assert_eq!(segment_set(&empty, &s).unwrap_err(), SegmentError::NoDemos);
        let mut bad = demos.clone();
        bad[1][4][1] = f64::NAN;
        assert_eq!(
            segment_set(&bad, &s).unwrap_err().to_string(),
            "demo 1, step 4, feature 1: value is not finite"
        );
        let mut ragged = demos.clone();
        ragged[1][3].pop();
        assert_eq!(
            segment_set(&ragged, &s).unwrap_err().to_string(),
            "demo 1, step 3: expected 2 features, got 1"
        );
        let other_k = vec![zigzag(20, 7), vec![vec![1.0]; 10]];
        assert!(matches!(
            segment_set(&other_k, &s).unwrap_err(),
            SegmentError::Ragged { demo: 1, step: 0, .. }
        ));
        let short = vec![vec![vec![1.0, 2.0]]];
        assert!(matches!(
            segment_set(&short, &s).unwrap_err(),
            SegmentError::TooManySegments { demo: 0, len: 1, .. }
        ));
    }

    #[test]
    fn edge_cases_do_not_fail() {
        let constant = vec![vec![3.0, -1.0]; 50];
        for method in [Method::Optimal, Method::TopDown, Method::BottomUp] {
            let s = SegmentSettings {
                method,
                ..Default::default()
            };
            let r = segment_set(&[&constant], &s).unwrap();
            assert_eq!(r.num_segments, 1);
            assert_eq!(r.rms, vec![0.0]);
            for len in 2..6 {
                let short: Vec<Vec<f64>> = (0..len).map(|t| vec![(t * t) as f64]).collect();
                let r = segment_set(&[&short], &s).unwrap();
                assert_eq!(r.num_segments, 1, "{method:?} {len}");
                let two = SegmentSettings {
                    count: SegmentCount::Fixed(2),
                    ..s.clone()
                };
                match segment_set(&[&short], &two) {
                    Ok(r) => assert!(len >= 4 && r.switch_times[0].len() == 1),
                    Err(e) => assert!(len < 4, "{e}"),
                }
            }
        }
    }

    #[test]
    fn threshold_takes_the_largest_count_needed() {
        let demos = vec![zigzag(20, 7), (0..20).map(|t| vec![t as f64, 0.0]).collect()];
        let s = SegmentSettings {
            count: SegmentCount::Threshold(1e-6),
            ..Default::default()
        };
        let r = segment_set(&demos, &s).unwrap();
        assert_eq!(r.num_segments, 2);
        assert_eq!(r.switch_times[0], vec![7]);
        // A smooth curve never gets below a tiny threshold with few segments.
        let curve: Vec<Vec<f64>> = (0..40).map(|t| vec![(t as f64 * 0.3).sin()]).collect();
        let s = SegmentSettings {
            count: SegmentCount::Threshold(1e-9),
            max_segments: 3,
            ..Default::default()
        };
        assert!(matches!(
            segment_set(&[curve], &s).unwrap_err(),
            SegmentError::ThresholdNotReached {
                demo: 0,
                max_segments: 3,
                ..
            }
        ));
    }
}
