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
use crate::learn::{ModeConstraints, ModeModel, MODEL_FORMAT};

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
        scales: None,
        training: model.training.clone(),
    })
}

fn remap_cost(
    c: &crate::io::demos::CostSpec,
    from: &[String],
    to: &[String],
) -> Result<crate::io::demos::CostSpec, PlanError> {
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
    Ok(crate::io::demos::CostSpec {
        squared: map(&c.squared)?,
        differences: map(&c.differences)?,
    })
}
