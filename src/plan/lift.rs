//! Lifting a model learned with one object to a world with several (the
//! paper's footnote 3): every mode becomes one mode per object, acting on
//! that object's features while every other object is held stationary
//! (positions unchanged, velocities zero).
//!
//! Features map by name: a model feature `{prefix}_{s}` (e.g. `block_x`)
//! maps to `{object}_{s}` for each object (`orange_x`, `pink_x`); every other
//! model feature maps to the target feature of the same name. Stationary
//! objects use each target feature `{other}_{s}`: `s` naming a velocity
//! (starting with `v`) is pinned to 0 at `x_{t+1}`, anything else keeps
//! `x_{t+1} = x_t`.
//!
//! The lifted model's modes come in one block per object, in the order the
//! objects are listed, each named `<mode>@<object>`; its `mode_sequence` is
//! the source's (the first block's indices). The search's demonstrated
//! transitions ([`super::Transitions`]) read the blocks from these names.
use std::borrow::Cow;

use crate::learn::{ModeConstraints, ModeModel, MODEL_FORMAT};
use crate::task::PlanningProblem;

use super::PlanError;

fn map_row(
    row: &[f64],
    from: &[String],
    to: &[String],
    rename: &dyn Fn(&str) -> String,
) -> Result<Vec<f64>, PlanError> {
    let (k, kk) = (from.len(), to.len());
    let mut out = vec![0.0; 2 * kk];
    for (i, name) in from.iter().enumerate() {
        let target = rename(name);
        let j = to.iter().position(|f| *f == target).ok_or_else(|| {
            PlanError::Lift(format!(
                "feature `{target}` (from `{name}`) is not in the target features"
            ))
        })?;
        out[j] += row[i];
        out[kk + j] += row[k + i];
    }
    Ok(out)
}

/// The models as a problem's features name them (`modeplan.problem/1`'s
/// `features` and `lift`): without `features`, unchanged; a model whose
/// features are the problem's, unchanged; a model with a feature named
/// `{prefix}_*` for a `prefix` of the problem's `lift`, lifted to the
/// problem's features with one copy of each mode per listed object
/// ([`lift`]); any other model is an error naming the features that differ.
/// Mode indices then count the models' modes in order, each lifted model's
/// modes object by object.
pub fn match_models<'a>(
    models: &'a [ModeModel],
    problem: &PlanningProblem,
) -> Result<Cow<'a, [ModeModel]>, PlanError> {
    let Some(target) = &problem.features else {
        return Ok(Cow::Borrowed(models));
    };
    if models.iter().all(|m| m.features == *target) {
        return Ok(Cow::Borrowed(models));
    }
    let lifts = problem.lift.clone().unwrap_or_default();
    models
        .iter()
        .enumerate()
        .map(|(i, m)| {
            if m.features == *target {
                return Ok(m.clone());
            }
            let by = lifts
                .iter()
                .find(|(p, _)| m.features.iter().any(|f| f.starts_with(&format!("{p}_"))));
            match by {
                Some((prefix, objects)) => {
                    let objects: Vec<&str> = objects.iter().map(String::as_str).collect();
                    lift(m, target, prefix, &objects).map_err(|e| PlanError::Lift(format!("model {i}: {e}")))
                }
                None => {
                    let missing: Vec<&String> = m.features.iter().filter(|f| !target.contains(f)).collect();
                    Err(PlanError::Invalid(format!(
                        "model {i}'s features {missing:?} are not the problem's, and no `lift` entry names their object"
                    )))
                }
            }
        })
        .collect::<Result<Vec<_>, _>>()
        .map(Cow::Owned)
}

/// Lifts `model` (whose object features start with `prefix_`) to the
/// features `target`, one copy of each mode per object in `objects`.
pub fn lift(
    model: &ModeModel,
    target: &[String],
    prefix: &str,
    objects: &[&str],
) -> Result<ModeModel, PlanError> {
    let from = &model.features;
    let kk = target.len();
    let pre = format!("{prefix}_");
    let mut modes = Vec::new();
    let mut fixed = Vec::new();
    for &obj in objects {
        let rename = |n: &str| match n.strip_prefix(&pre) {
            Some(s) => format!("{obj}_{s}"),
            None => n.to_string(),
        };
        let mut stationary = Vec::new();
        for &other in objects.iter().filter(|&&o| o != obj) {
            for (j, f) in target.iter().enumerate() {
                if let Some(s) = f.strip_prefix(&format!("{other}_")) {
                    let mut row = vec![0.0; 2 * kk];
                    if s.starts_with('v') {
                        row[kk + j] = 1.0;
                    } else {
                        row[j] = 1.0;
                        row[kk + j] = -1.0;
                    }
                    stationary.push(row);
                }
            }
        }
        for m in &model.modes {
            let mut w: Vec<Vec<f64>> =
                m.w.iter()
                    .map(|r| map_row(r, from, target, &rename))
                    .collect::<Result<_, _>>()?;
            w.extend(stationary.iter().cloned());
            let boundary = match &m.boundary {
                Some(b) => {
                    let mut rows: Vec<Vec<f64>> = b
                        .iter()
                        .map(|r| map_row(r, from, target, &rename))
                        .collect::<Result<_, _>>()?;
                    rows.extend(stationary.iter().cloned());
                    Some(rows)
                }
                None => None,
            };
            modes.push(ModeConstraints {
                name: format!("{}@{obj}", m.name),
                w,
                spectrum: None,
                boundary,
                duration: m.duration,
            });
        }
        for f in &model.fixed {
            let w: Vec<Vec<f64>> =
                f.w.iter()
                    .map(|r| map_row(r, from, target, &rename))
                    .collect::<Result<_, _>>()?;
            fixed.push(ModeConstraints {
                name: format!("{}@{obj}", f.name),
                w,
                spectrum: None,
                boundary: None,
                duration: None,
            });
        }
    }
    Ok(ModeModel {
        format: MODEL_FORMAT.to_string(),
        features: target.to_vec(),
        modes,
        fixed,
        mode_sequence: model.mode_sequence.clone(),
        cost: match &model.cost {
            Some(c) => Some(remap_cost(c, from, target)?),
            None => None,
        },
        scales: model
            .scales
            .as_ref()
            .map(|sc| lift_scales(sc, from, target, &pre, objects)),
        acceleration: model.acceleration,
        training: model.training.clone(),
    })
}

/// The source model's feature scales on the target features: an object's
/// feature gets the scale of the source object's feature of that name, a
/// shared feature keeps its own, any other feature gets 1.
fn lift_scales(scales: &[f64], from: &[String], target: &[String], pre: &str, objects: &[&str]) -> Vec<f64> {
    target
        .iter()
        .map(|f| {
            let source = objects
                .iter()
                .find_map(|o| f.strip_prefix(&format!("{o}_")))
                .map_or_else(|| f.clone(), |rest| format!("{pre}{rest}"));
            from.iter()
                .position(|n| *n == source)
                .and_then(|i| scales.get(i).copied())
                .unwrap_or(1.0)
        })
        .collect()
}

fn remap_cost(
    c: &crate::task::CostSpec,
    from: &[String],
    to: &[String],
) -> Result<crate::task::CostSpec, PlanError> {
    let map = |v: &[usize]| -> Result<Vec<usize>, PlanError> {
        v.iter()
            .map(|&i| {
                let name = from
                    .get(i)
                    .ok_or_else(|| PlanError::Lift(format!("cost feature {i} out of range")))?;
                to.iter().position(|f| f == name).ok_or_else(|| {
                    PlanError::Lift(format!("cost feature `{name}` is not in the target features"))
                })
            })
            .collect()
    };
    Ok(crate::task::CostSpec {
        squared: map(&c.squared)?,
        differences: map(&c.differences)?,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(v: &[&str]) -> Vec<String> {
        v.iter().map(|s| s.to_string()).collect()
    }

    /// One block: the block moves with the gripper (`Δblock_x = Δgrip_x`).
    fn one_block() -> ModeModel {
        ModeModel {
            format: MODEL_FORMAT.into(),
            features: names(&["grip_x", "block_x", "block_vx"]),
            modes: vec![ModeConstraints {
                name: "carry".into(),
                w: vec![vec![1.0, -1.0, 0.0, -1.0, 1.0, 0.0]],
                spectrum: None,
                boundary: None,
                duration: Some(0.4),
            }],
            fixed: vec![],
            mode_sequence: vec![0],
            cost: None,
            scales: Some(vec![0.5, 0.2, 0.03]),
            acceleration: None,
            training: None,
        }
    }

    #[test]
    fn each_mode_acts_on_one_object_and_holds_the_others() {
        let target = names(&["grip_x", "orange_x", "orange_vx", "pink_x", "pink_vx"]);
        let m = lift(&one_block(), &target, "block", &["orange", "pink"]).unwrap();
        assert_eq!(m.features, target);
        let modes: Vec<&str> = m.modes.iter().map(|c| c.name.as_str()).collect();
        assert_eq!(modes, ["carry@orange", "carry@pink"]);
        // The learned row on the orange block, then the pink block held:
        // its position unchanged, its velocity zero.
        assert_eq!(
            m.modes[0].w,
            vec![
                vec![1.0, -1.0, 0.0, 0.0, 0.0, -1.0, 1.0, 0.0, 0.0, 0.0],
                vec![0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0],
                vec![0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
            ]
        );
        assert_eq!(
            m.modes[1].w[0],
            vec![1.0, 0.0, 0.0, -1.0, 0.0, -1.0, 0.0, 0.0, 1.0, 0.0]
        );
        // The durations and the feature scales carry over (the scales set
        // the planner's penalty weights and mode tolerance).
        assert!(m.modes.iter().all(|c| c.duration == Some(0.4)));
        assert_eq!(m.scales, Some(vec![0.5, 0.2, 0.03, 0.2, 0.03]));
    }

    #[test]
    fn a_missing_target_feature_is_an_error() {
        let target = names(&["grip_x", "orange_x", "pink_x", "pink_vx"]);
        match lift(&one_block(), &target, "block", &["orange", "pink"]) {
            Err(PlanError::Lift(m)) => assert!(m.contains("`orange_vx`"), "{m}"),
            other => panic!("expected a lift error, got {other:?}"),
        }
    }
}
