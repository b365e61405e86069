//! The integration tests of `musculo-core`, one module per file, compiled as one test binary.
//!
//! One binary instead of one per file: `cargo test --workspace` then links the crate's code and
//! compiles its generic instances once, and runs the files' tests side by side on every core
//! (docs/performance.md, "Build and test time (CI)"). A new test file goes here as a module.

mod metabolics;
mod muscle;
