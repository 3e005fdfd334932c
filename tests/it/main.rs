//! The integration tests, one crate (one link of the library and the
//! simulators instead of one per file). Each module is one subject; run one
//! with `cargo test --release --test it MODULE::`.
mod adversarial;
mod bnb;
mod bounded;
mod cli;
mod cli_segment;
mod common;
mod conformance;
mod determinism;
mod diff_dense;
mod diff_fd;
mod diff_reference;
mod envs;
mod experiments;
mod fuzz_regressions;
mod goal_linear;
mod headline;
mod learn_block2d;
mod learn_init;
mod learn_pick;
mod learn_reach;
mod lift_cli;
mod lp;
mod miqp;
mod no_convex_backend;
mod plan_status;
mod planner;
mod realistic;
mod replan;
mod segment;
mod segment_experts;
mod serve;
mod sparse_pick;
mod sqp;
mod train_progress;
