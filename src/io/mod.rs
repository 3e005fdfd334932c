//! File formats of `../shared/FORMATS.md`: demonstrations, models, problems, plans.
pub mod demos;
pub mod problem;
