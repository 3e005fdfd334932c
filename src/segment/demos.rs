//! Segmenting a demonstration set by its features' names.
use super::{segment_set, SegmentError, SegmentSettings, Segmentation};
use crate::task::demos::DemoSet;
use crate::task::features::position_velocity_pairs;

/// The features a segmentation fits: every feature but the velocities
/// (`<obj>_v<axis>` with a matching position, see
/// [`crate::task::features`]). A velocity is the difference of its
/// position's rows, so it adds nothing to where the motion goes, and along
/// a speed ramp it is not a line in the path's length.
pub fn segmented_features(features: &[String]) -> Vec<usize> {
    let velocities: Vec<usize> = position_velocity_pairs(features)
        .iter()
        .map(|&(_, v)| v)
        .collect();
    (0..features.len()).filter(|i| !velocities.contains(i)).collect()
}

/// Segments every demonstration of `set` into one shared number of
/// segments ([`segment_set`] on the [`segmented_features`]) and writes
/// each demo's switch times into it. The returned scales are those of the
/// segmented features.
pub fn segment_demos(set: &mut DemoSet, settings: &SegmentSettings) -> Result<Segmentation, SegmentError> {
    let keep = segmented_features(&set.features);
    let signals: Vec<Vec<Vec<f64>>> = set
        .demos
        .iter()
        .map(|d| {
            d.states
                .iter()
                // A row of the wrong width is passed on whole: the
                // segmentation's own check names it.
                .map(|row| match row.len() == set.features.len() {
                    true => keep.iter().map(|&i| row[i]).collect(),
                    false => row.clone(),
                })
                .collect()
        })
        .collect();
    let seg = segment_set(&signals, settings)?;
    for (d, s) in set.demos.iter_mut().zip(&seg.switch_times) {
        d.switch_times = Some(s.clone());
    }
    Ok(seg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn velocities_are_left_out() {
        let names: Vec<String> = ["grip_x", "grip_vx", "block_x", "grasp", "one"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        assert_eq!(segmented_features(&names), vec![0, 2, 3, 4]);
    }
}
