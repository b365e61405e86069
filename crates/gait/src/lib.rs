//! # gait: the muscle-driven gait model
//!
//! Composes the physics crates (`musculo-core`, `lowlimb-dyn`, `contact`) into the gait model
//! of Wang et al. (section 3.2): the skeleton, 16 Hill muscles and two soles as one implicit
//! dynamical system `f(x, x', u) = 0` that `collocation` can transcribe.
//!
//! * [`model`]: the composed model ([`model::GaitModel`], [`model::paper_model`]).
//! * [`foot`]: changed parameters of the built-in feet (sole contact law, MTP joint).
//! * [`dynamics`]: the model as a `collocation::Dynamics`, with its sparsity and structured
//!   first and second derivatives.
//! * [`report`]: the model's description (segments, muscles, standing lengths, moment arms).
#![warn(missing_docs)]

pub mod dynamics;
pub mod foot;
pub mod joints;
pub mod model;
pub mod report;

pub use foot::{FootOverride, FootParam};
pub use joints::{JointOverride, JointParam, PassiveJoints};
pub use model::{paper_model, GaitModel, Gravity, ModelError};
