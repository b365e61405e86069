//! # gaitpred: gait prediction from a muscle-driven model
//!
//! The library behind the `gaitpred` command: it composes the physics crates
//! (`musculo-core`, `lowlimb-dyn`, `contact`) into the gait model of Wang et al. (section 3.2)
//! and, with `collocation`, predicts gait. See `README.md` and `docs/`.
//!
//! * [`model`]: the composed gait model ([`model::GaitModel`], [`model::paper_model`]).
//! * [`gait`]: the gait model as a `collocation::Dynamics`.
//! * [`report`]: the model description printed by `gaitpred model`.

pub mod gait;
pub mod model;
pub mod predict;
pub mod report;
