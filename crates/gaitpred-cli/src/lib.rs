//! # gaitpred: gait prediction from a muscle-driven model
//!
//! The library behind the `gaitpred` command: it composes the physics crates
//! (`musculo-core`, `lowlimb-dyn`, `contact`) into the gait model of Wang et al. (section 3.2)
//! and, with `collocation`, predicts gait. See `README.md` and `docs/`.
//!
//! * [`model`]: the composed gait model ([`model::GaitModel`], [`model::paper_model`]).
//! * [`gait`]: the gait model as a `collocation::Dynamics`.
//! * [`report`]: the model description printed by `gaitpred model`.
//! * [`predict`]: the optimal-control problem of section 3.2 and its solution.
//! * [`results`]: full cycle, derived quantities, summary, comparison with measured data, files.
//! * [`figures`]: SVG and PNG figures.
//! * [`simulate`]: forward simulation of a prediction, open and closed loop.

pub mod figures;
pub mod gait;
pub mod model;
pub mod predict;
pub mod report;
pub mod results;
pub mod simulate;
