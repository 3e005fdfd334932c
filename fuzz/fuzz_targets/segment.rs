//! Segmentation of arbitrary small arrays (ragged rows, NaN and infinities
//! included) with arbitrary settings: no panic; an accepted set gives each
//! demo K - 1 strictly increasing switch times inside (0, T), segments of
//! at least `min_len` steps, and finite residuals.
#![no_main]
use libfuzzer_sys::fuzz_target;
use modeplan::segment::{segment_set, Method, SegmentCount, SegmentSettings};
use modeplan_fuzz::{assert_finite, Bytes};

fuzz_target!(|data: &[u8]| {
    let mut b = Bytes::new(data);
    let settings = SegmentSettings {
        method: [Method::Optimal, Method::TopDown, Method::BottomUp][b.below(3)],
        count: match b.below(3) {
            0 => SegmentCount::Fixed(b.below(7)),
            1 => SegmentCount::Threshold(b.f64()),
            _ => SegmentCount::Auto,
        },
        min_len: b.below(6),
        max_segments: b.below(14),
        penalty: if b.below(8) == 0 { b.f64() } else { 1.0 },
        refine: b.bool(),
        fit_last_row: b.bool(),
        ..SegmentSettings::default()
    };
    let k = 1 + b.below(4);
    let demos: Vec<Vec<Vec<f64>>> = (0..b.below(4))
        .map(|_| {
            (0..b.below(48))
                .map(|_| {
                    let kk = if b.below(32) == 0 { b.below(5) } else { k };
                    (0..kk).map(|_| b.f64()).collect()
                })
                .collect()
        })
        .collect();
    let Ok(seg) = segment_set(&demos, &settings) else {
        return;
    };
    assert_eq!(seg.switch_times.len(), demos.len());
    assert!(seg.num_segments >= 1);
    assert_finite("rms", &seg.rms);
    for (d, times) in seg.switch_times.iter().enumerate() {
        let t_len = demos[d].len();
        assert_eq!(times.len() + 1, seg.num_segments, "demo {d}");
        let mut prev = 0;
        for &s in times {
            assert!(
                s > prev && s < t_len,
                "demo {d}: switch {s} after {prev}, T = {t_len}"
            );
            assert!(s - prev >= settings.min_len, "demo {d}: short segment");
            prev = s;
        }
        assert!(t_len - prev >= settings.min_len, "demo {d}: short last segment");
    }
});
