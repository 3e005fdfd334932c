//! The feature schema: what a feature's name says about it, shared by the
//! simulators that name their features and the learner that reads them.
//!
//! - `<obj>_<axis>` is a position (`grip_x`, `block_y`), `<obj>_v<axis>` its
//!   forward velocity (`grip_vx`: `<obj>_<axis>` at `t + 1` is the position
//!   at `t` plus it);
//! - [`CONSTANT_FEATURE`] is 1 in every state.

/// Name of a feature that is 1 in every state (the 2-D block world has
/// one): with it the homogeneous rows `W [x_t; x_{t+1}] = 0` can hold
/// offsets (a pushing gripper 8 cm behind the block's centre, a carried
/// block 10 cm under the gripper).
pub const CONSTANT_FEATURE: &str = "one";

/// Every `(position, velocity)` pair of feature indices, by the naming
/// rule above, in the order of the velocity features.
pub fn position_velocity_pairs(features: &[String]) -> Vec<(usize, usize)> {
    let mut pairs = Vec::new();
    for (vi, name) in features.iter().enumerate() {
        let Some((obj, axis)) = name.rsplit_once('_') else {
            continue;
        };
        let Some(ax) = axis.strip_prefix('v') else {
            continue;
        };
        let pos = format!("{obj}_{ax}");
        if let Some(pi) = features.iter().position(|f| *f == pos) {
            pairs.push((pi, vi));
        }
    }
    pairs
}

/// Index of the [`CONSTANT_FEATURE`], if the features have one.
pub fn constant_feature(features: &[String]) -> Option<usize> {
    features.iter().position(|f| f == CONSTANT_FEATURE)
}

/// The position features grouped by axis: every `<obj>_<axis>` that is not
/// a velocity (by [`position_velocity_pairs`]) nor the constant, grouped by
/// `<axis>`, groups in order of their first feature. Shifting every feature
/// of one group by the same amount moves the whole scene along that axis.
pub fn axis_groups(features: &[String]) -> Vec<Vec<usize>> {
    let velocities: Vec<usize> = position_velocity_pairs(features)
        .iter()
        .map(|&(_, v)| v)
        .collect();
    let mut groups: Vec<(String, Vec<usize>)> = Vec::new();
    for (i, name) in features.iter().enumerate() {
        if velocities.contains(&i) || name == CONSTANT_FEATURE {
            continue;
        }
        let Some((obj, axis)) = name.rsplit_once('_') else {
            continue;
        };
        if obj.is_empty() || axis.is_empty() {
            continue;
        }
        match groups.iter_mut().find(|(a, _)| a == axis) {
            Some((_, g)) => g.push(i),
            None => groups.push((axis.to_string(), vec![i])),
        }
    }
    groups.into_iter().map(|(_, g)| g).collect()
}

/// Each feature's kind: the positions and velocities of one axis share a
/// kind (`grip_x`, `grip_vx` and `block_x` are all "x"), every other
/// feature is a kind of its own, and the [`CONSTANT_FEATURE`] is `None`
/// (of every kind). Kinds are numbered in order of their first feature.
pub fn feature_kinds(features: &[String]) -> Vec<Option<usize>> {
    let velocities: Vec<usize> = position_velocity_pairs(features)
        .iter()
        .map(|&(_, v)| v)
        .collect();
    let mut names: Vec<String> = Vec::new();
    features
        .iter()
        .enumerate()
        .map(|(i, name)| {
            if name == CONSTANT_FEATURE {
                return None;
            }
            let kind = match name.rsplit_once('_') {
                Some((obj, axis)) if !obj.is_empty() && !axis.is_empty() => {
                    let axis = if velocities.contains(&i) { &axis[1..] } else { axis };
                    format!("axis {axis}")
                }
                _ => format!("feature {name}"),
            };
            Some(names.iter().position(|n| *n == kind).unwrap_or_else(|| {
                names.push(kind);
                names.len() - 1
            }))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_follow_the_naming_rule() {
        let names: Vec<String> = ["grip_x", "grip_vx", "block_vy", "block_y", "one", "gripx_v"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        assert_eq!(position_velocity_pairs(&names), vec![(0, 1), (3, 2)]);
        assert_eq!(constant_feature(&names), Some(4));
        assert_eq!(constant_feature(&names[..4]), None);
    }

    #[test]
    fn kinds_join_an_axis_positions_and_velocities() {
        let names: Vec<String> = [
            "grip_x", "grip_vx", "block_x", "grip_y", "opening", "one", "grasp",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        assert_eq!(
            feature_kinds(&names),
            vec![Some(0), Some(0), Some(0), Some(1), Some(2), None, Some(3)]
        );
    }

    #[test]
    fn axis_groups_collect_positions_by_axis() {
        let names: Vec<String> = [
            "grip_x", "grip_y", "grip_vx", "block_x", "block_vx", "block_y", "opening", "one",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        assert_eq!(axis_groups(&names), vec![vec![0, 3], vec![1, 5]]);
    }
}
