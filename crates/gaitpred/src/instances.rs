//! The generic entry points of this crate, compiled here for the two built-in models.
//!
//! Every function of this crate is generic over the model's parts (skeleton, muscle, path,
//! contact), and Rust compiles a generic function in the crate that names its concrete types.
//! Without this module each test binary, example and the CLI compiled its own copy of the
//! prediction, simulation and analysis code for [`gait::GaitModel`] and
//! [`gait::model::ToesModel`]: the whole solver stack with the models' hyper-dual second
//! derivatives, tens of seconds each. Unoptimised and lightly optimised builds (rustc's
//! default at `opt-level` 0 and 1, which the workspace's dev and test profiles use for its own
//! crates) share generic instances between crates: a crate that uses an instance one of its
//! dependencies compiled links to it instead of compiling its own. Naming the instances here
//! compiles them once. Nothing changes at run time. The module is compiled in builds with debug
//! assertions only (the dev and test profiles): optimised builds (`--release`) do not share
//! instances, compile their own where they are used as before, and would only pay for these.
//!
//! Measured: docs/performance.md, "Build and test time (CI)".

use crate::{analyze, lqr, opensim, predict, results, simulate};

/// The entry points' instances for the model `GaitModel<$s, $mu, $p, $c>`, as addresses.
macro_rules! instances {
    ($s:ty, $mu:ty, $p:ty, $c:ty) => {
        [
            predict::builtin_guess::<$s, $mu, $p, $c> as *const (),
            predict::build_ocp::<$s, $mu, $p, $c> as *const (),
            predict::solve_half_cycle::<$s, $mu, $p, $c> as *const (),
            predict::solve_multistart::<$s, $mu, $p, $c> as *const (),
            simulate::simulate::<$s, $mu, $p, $c> as *const (),
            simulate::simulate_observed::<$s, $mu, $p, $c> as *const (),
            simulate::simulate_plant_observed::<$s, $mu, $p, $c, $c> as *const (),
            simulate::push_state::<$s, $mu, $p, $c> as *const (),
            simulate::write_simulation::<$s, $mu, $p, $c> as *const (),
            simulate::figure_cycles::<$s, $mu, $p, $c> as *const (),
            simulate::feedback::<f64, $s, $mu, $p, $c> as *const (),
            lqr::LqrController::design::<$s, $mu, $p, $c> as *const (),
            opensim::storages::<$s, $mu, $p, $c> as *const (),
            opensim::write_opensim::<$s, $mu, $p, $c> as *const (),
            opensim::osim_model::<$s, $mu, $p, $c> as *const (),
            results::full_cycle::<$s, $mu, $p, $c> as *const (),
            results::derive::<$s, $mu, $p, $c> as *const (),
            results::hidden_bound_warnings::<$s, $mu, $p, $c> as *const (),
            results::muscle_short_names::<$s, $mu, $p, $c> as *const (),
            results::summarize::<$s, $mu, $p, $c> as *const (),
            results::emg_timing::<$s, $mu, $p, $c> as *const (),
            results::coordinate_columns::<$s, $mu, $p, $c> as *const (),
            results::motion_columns::<$s, $mu, $p, $c> as *const (),
            results::trajectory_csv::<$s, $mu, $p, $c> as *const (),
            results::read_trajectory::<$s, $mu, $p, $c> as *const (),
            results::load_guess::<$s, $mu, $p, $c> as *const (),
            results::check_skeleton::<$s, $mu, $p, $c> as *const (),
            results::write_outputs::<$s, $mu, $p, $c> as *const (),
            analyze::read_measured::<$s, $mu, $p, $c> as *const (),
            analyze::inverse_dynamics::<$s, $mu, $p, $c> as *const (),
            analyze::static_optimisation::<$s, $mu, $p, $c> as *const (),
            analyze::summarise::<$s, $mu, $p, $c> as *const (),
            analyze::right_heel_strikes::<$s, $mu, $p, $c> as *const (),
            analyze::emg_timing::<$s, $mu, $p, $c> as *const (),
            analyze::analysis_csv::<$s, $mu, $p, $c> as *const (),
        ]
    };
}

/// The addresses of the instances this module compiles (see the module's documentation); the
/// count is the only use, and calling it is never needed.
#[doc(hidden)]
pub fn builtin_model_instances() -> usize {
    let paper = instances!(
        lowlimb_dyn::SevenSegment,
        musculo_core::HillMuscle,
        musculo_core::LinearPath,
        contact::SoleContact
    );
    let toes = instances!(
        lowlimb_dyn::FootWithToes,
        musculo_core::HillMuscle,
        musculo_core::LinearPath,
        contact::SplitContact<contact::SoleContact>
    );
    // Every address is read (none is null), so that no optimisation can drop the references
    // as dead code, and the instances with them.
    paper
        .iter()
        .chain(toes.iter())
        .filter(|p| !p.is_null())
        .count()
}
