//! modeplan: learn constraint-based planning models from demonstrations.
pub mod io;
pub mod ir;
pub mod segment;
