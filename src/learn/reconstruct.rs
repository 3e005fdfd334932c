//! A model's reconstruction of a demonstration through the trajectory QP.
use super::model::ModeModel;
use super::qp::solve_equality;
use super::train::feature_scales;
use super::LearnError;
use crate::task::{CostSpec, Demo};
use crate::traj::{
    segments_from_switches, unit_scaled_rows, Layout, Segment, TrajectoryQp, CONSTRAINT_WEIGHT,
};

/// The model's reconstruction of a demonstration: the trajectory QP with
/// the demo's initial state, goals and switch times (`None`: equal segments
/// over the model's training sequence). Returns `T` rows of `k` numbers.
pub fn reconstruct(
    model: &ModeModel,
    demo: &Demo,
    cost: &CostSpec,
    reg: f64,
) -> Result<Vec<Vec<f64>>, LearnError> {
    reconstruct_with(model, demo, cost, reg, Some(CONSTRAINT_WEIGHT))
}

/// [`reconstruct`] with the mode rows entering as `weight` says
/// ([`TrajectoryQp::weight`]).
pub fn reconstruct_with(
    model: &ModeModel,
    demo: &Demo,
    cost: &CostSpec,
    reg: f64,
    weight: Option<f64>,
) -> Result<Vec<Vec<f64>>, LearnError> {
    let k = model.k();
    let t_len = demo.states.len();
    let scales = match &model.scales {
        Some(s) => s.clone(),
        None => feature_scales(std::slice::from_ref(demo), k),
    };
    let ranges = match &demo.switch_times {
        Some(s) if s.len() + 1 == model.mode_sequence.len() => segments_from_switches(t_len, s),
        _ => crate::traj::equal_segments(t_len, model.mode_sequence.len()),
    };
    let segments: Vec<Segment> = ranges
        .into_iter()
        .zip(&model.mode_sequence)
        .map(|(pairs, &mode)| Segment { mode, pairs })
        .collect();
    let modes: Vec<Vec<Vec<f64>>> = model
        .modes
        .iter()
        .map(|m| unit_scaled_rows(&m.w, &scales))
        .collect();
    let fixed: Vec<Vec<Vec<f64>>> = model.fixed.iter().map(|m| m.w.clone()).collect();
    let boundary =
        crate::traj::unit_scaled_boundaries(model.modes.iter().map(|m| m.boundary.as_ref()), &scales);
    let qp = TrajectoryQp::new(Layout::new(t_len, k), &demo.states[0], &demo.goals, cost, &scales)
        .with_regularization(reg)
        .with_modes(&modes, &segments)
        .with_fixed(&fixed)
        .with_boundary(&boundary)
        .with_acceleration(model.acceleration.unwrap_or(0.0))
        .with_weight(weight);
    let (p, _) = qp.build()?;
    let sol = solve_equality(&p)?;
    Ok(Layout::new(t_len, k).to_rows(sol.x()))
}
