//! The library's integration tests, in one test binary: one link of the optimised build
//! instead of one per file. `cargo test --release -p dfibsph --test suite NAME` runs
//! those whose path holds NAME (`dam_break`, `hydrostatic::`, ...).

mod case_fuzz;
mod checkpoint_cost;
mod dam_break;
mod determinism;
mod divergence;
mod hydrostatic;
mod oscillating_cylinder;
mod outputs;
mod settling;
mod sound_in_the_column;
mod study;
mod tank_at_rest;
