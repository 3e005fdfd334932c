//! modeplan: learn constraint-based planning models from demonstrations.
#[cfg(feature = "sim")]
pub mod envs;
pub mod io;
pub mod ir;
