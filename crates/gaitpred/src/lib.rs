//! # gaitpred: gait prediction from a muscle-driven model
//!
//! The library behind the `gaitpred` command: with the gait model of the `gait` crate and the
//! `collocation` crate it predicts gait (paper section 3.2), reconstructs and summarises the
//! result, compares it with measured walking and drives the model forward (section 3.3). No
//! command-line parsing, no figures (those are in `gaitpred-plot`). See `README.md` and
//! `docs/`.
//!
//! * [`analyze`]: inverse dynamics and static optimisation (clarabel) of a given motion.
//! * [`compare`]: several results side by side against Winter's measured walking.
//! * [`predict`]: the optimal-control problem of section 3.2 and its solution.
//! * [`results`]: full cycle, derived quantities, summary, comparison with measured data, files.
//! * [`simulate`]: forward simulation of a prediction, open and closed loop.
//! * [`lqr`]: the time-varying LQR derived from a prediction (the default closed loop).
//! * [`output`]: result directories written whole.
//! * [`sweep`]: predictions over speeds x gravities x gaits x symmetries, sharded, resumable.

pub mod analyze;
pub mod compare;
pub mod config;
mod error;
pub mod goals;
#[cfg(debug_assertions)]
#[doc(hidden)]
pub mod instances;
pub mod lqr;
pub mod opensim;
pub mod output;
pub mod predict;
pub mod results;
pub mod simulate;
pub mod sweep;

pub use error::Error;
pub use gait::model;
