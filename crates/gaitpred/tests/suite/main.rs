//! The integration tests of `gaitpred`, one module per file, compiled as one test binary.
//!
//! One binary instead of one per file: `cargo test --workspace` then links the crate's code and
//! compiles its generic instances once, and runs the files' tests side by side on every core
//! (docs/performance.md, "Build and test time (CI)"). A new test file goes here as a module.

mod analyze;
mod classify;
mod compare;
mod emg_timing;
mod gait_constraints;
mod goals;
mod opensim_files;
mod predict;
mod readers_fuzz;
mod simulate;
mod sweep;
mod tracking;
mod transcribed_derivatives;
