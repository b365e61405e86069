//! # musculo-core: muscle models for gait simulation
//!
//! This crate holds the muscle side of the gaitpred model (Wang et al., "Modeling and simulation of
//! musculoskeletal system of human lower limb based on tensegrity structure", sections 2.1 and 3.1,
//! Eq. 1-4 and Table 2; written as in van den Bogert's gait2d, see `docs/model.md`):
//!
//! * [`Muscle`]: the mechanics of one muscle-tendon unit in the *implicit* form direct collocation
//!   needs: a contraction residual `r(Lce, dLce/dt, L_mt, a) = 0` and an activation residual
//!   `da/dt - g(a, u) = 0`, plus the force it transmits to the skeleton.
//! * [`HillMuscle`]: the paper's three-element Hill muscle with an elastic tendon (Eq. 2-4).
//! * [`RigidTendonHill`]: the same contractile and parallel elements with an inextensible tendon
//!   (the setup of the opty/pygait2d peers); a second, swappable [`Muscle`].
//! * [`MusclePath`]: muscle-tendon length as a function of joint angles, and moment arms;
//!   [`LinearPath`] is the paper's Eq. 1.
//! * [`builtin`]: the paper's eight muscles per leg (Table 2) with their names.
//!
//! ## Units and conventions
//! * Forces in newtons, lengths in metres, time in seconds, angles in radians.
//! * Muscle state: `lce` is the contractile-element (fibre) length **normalised by the optimal
//!   fibre length** `L_ceopt` (dimensionless), `lce_dot` its rate in `L_ceopt/s` (shortening < 0),
//!   `a` the activation in `[0, 1]`; the neural excitation `u` is in `[0, 1]`.
//! * Joint angles (per leg, in this order): hip flexion +, knee flexion +, ankle dorsiflexion +.
//!   All zero is upright standing with the foot flat (see `docs/model.md` for the paper's 90 degree
//!   ankle offset).
//! * Moment arm of a muscle about joint `j` is `-dL_mt/dphi_j` (a positive moment arm means the
//!   muscle's force produces a moment that increases `phi_j`).
//!
//! ## Exact derivatives
//! Every function of the physics is generic over [`Scalar`], which `f64` and all `num-dual` dual
//! numbers implement, so the same code gives values and exact Jacobians.
//!
//! ```
//! use musculo_core::{builtin, Muscle, MusclePath};
//! let leg = builtin::paper_leg().unwrap();
//! let vasti = leg.iter().find(|m| m.muscle.name() == "vasti").unwrap();
//! // standing posture: all joint angles zero
//! let lmt = vasti.path.length(&[0.0, 0.0, 0.0]);
//! let lce = vasti.muscle.static_fiber_length(lmt, 1.0).unwrap();
//! let force = vasti.muscle.force(lce, 0.0, lmt, 1.0);
//! assert!(force > 0.0 && force < vasti.muscle.max_isometric_force_n());
//! ```

mod curves;
mod error;
mod hill;
mod path;
mod rigid;

pub mod builtin;
pub mod metabolics;

pub use curves::{smooth_max, CurveParams};
pub use error::MuscleError;
pub use hill::{HillMuscle, HillParams};
pub use path::{LinearPath, MusclePath};
pub use rigid::RigidTendonHill;

use num_dual::DualNum;

/// The scalar type all physics is written over: `f64` or any `num-dual` dual number.
pub trait Scalar: DualNum<Primitive = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + Copy> Scalar for T {}

/// Mechanics of one muscle-tendon unit, in implicit form.
///
/// State per muscle: normalised fibre length `lce` (units of `L_ceopt`) and activation `a`.
/// A model composing muscles with a skeleton (see the `gaitpred` crate) computes `lmt` from the
/// joint angles with a [`MusclePath`] and applies [`Muscle::force`] times the moment arms as joint
/// moments.
pub trait Muscle: Send + Sync {
    /// Name, e.g. `"vasti"`.
    fn name(&self) -> &str;
    /// Maximal isometric force `F_max` (N).
    fn max_isometric_force_n(&self) -> f64;
    /// Optimal contractile-element length `L_ceopt` (m).
    fn optimal_fiber_length_m(&self) -> f64;
    /// Tendon (series elastic element) slack length `L_slack` (m).
    fn tendon_slack_length_m(&self) -> f64;

    /// A quantity proportional to the muscle volume, `F_max * L_ceopt` (N m), used as weight in the
    /// effort objective (paper Eq. 35; volume = F_max L_ceopt / specific tension, gait2d).
    fn volume_weight(&self) -> f64 {
        self.max_isometric_force_n() * self.optimal_fiber_length_m()
    }

    /// Force the muscle-tendon unit transmits to its attachments (N), for fibre state
    /// (`lce`, `lce_dot`), muscle-tendon length `lmt` (m) and activation `a`.
    /// It equals the tendon force (paper Eq. 4) and, where [`Muscle::contraction_residual`] is zero,
    /// also the fibre force.
    fn force<D: Scalar>(&self, lce: D, lce_dot: D, lmt: D, a: D) -> D;

    /// Contraction residual in units of `F_max` (dimensionless); zero on the model's trajectory.
    /// For an elastic tendon this is force equilibrium `F_SEE - F_CE - F_PEE` (paper Eq. 3).
    fn contraction_residual<D: Scalar>(&self, lce: D, lce_dot: D, lmt: D, a: D) -> D;

    /// Rate of activation `da/dt` (1/s) for activation `a` and excitation `u` (paper Eq. 28).
    fn activation_rate<D: Scalar>(&self, a: D, u: D) -> D;

    /// Activation residual `da/dt - activation_rate(a, u)` (1/s); zero on the trajectory.
    fn activation_residual<D: Scalar>(&self, a: D, a_dot: D, u: D) -> D {
        a_dot - self.activation_rate(a, u)
    }

    /// The parts of the fibre force (units of `F_max`) for energy models: `None` (the default)
    /// for a muscle that does not expose them. See [`FiberForces`].
    fn fiber_force_parts<D: Scalar>(&self, lce: D, lce_dot: D, a: D) -> Option<FiberForces<D>> {
        let _ = (lce, lce_dot, a);
        None
    }

    /// The fibre velocity `lce_dot` (`L_ceopt/s`, shortening < 0) at which the contraction
    /// residual vanishes for the state (`lce`, `a`) and muscle-tendon length `lmt`: the
    /// velocity the implicit contraction dynamics imply. `None` if the residual does not
    /// depend on the velocity (a rigid tendon) or has no root within +-1000 `L_ceopt/s`.
    ///
    /// The root is found in `f64` (Newton steps with the exact slope, safeguarded by
    /// bisection); then two chord steps `v <- v - r(v)/r'(v*)` in `D` carry the derivatives:
    /// from the exact real root, the first step makes the first derivatives exact (implicit
    /// function theorem) and the second the second derivatives, so hyper-dual numbers give the
    /// exact Hessian of anything computed from the velocity.
    fn fiber_velocity<D: Scalar>(&self, lce: D, lmt: D, a: D) -> Option<D> {
        use num_dual::Dual64;
        let (l, m, act) = (lce.re(), lmt.re(), a.re());
        let r = |v: f64| self.contraction_residual(l, v, m, act);
        let slope = |v: f64| {
            self.contraction_residual(
                Dual64::from(l),
                Dual64::from(v).derivative(),
                Dual64::from(m),
                Dual64::from(act),
            )
            .eps
        };
        // the residual falls with the velocity (the fibre force rises with it): bracket
        let (mut lo, mut hi) = (-1.0, 1.0);
        let mut grow = 0;
        while r(lo) < 0.0 || r(hi) > 0.0 {
            lo *= 2.0;
            hi *= 2.0;
            grow += 1;
            if grow > 10 || !(r(lo).is_finite() && r(hi).is_finite()) {
                return None;
            }
        }
        let mut v = 0.0f64.clamp(lo, hi);
        for _ in 0..100 {
            let (rv, sv) = (r(v), slope(v));
            if rv == 0.0 {
                break;
            }
            if rv > 0.0 {
                lo = v;
            } else {
                hi = v;
            }
            let newton = if sv < 0.0 { v - rv / sv } else { f64::NAN };
            let next = if newton > lo && newton < hi {
                newton
            } else {
                0.5 * (lo + hi)
            };
            let done = (next - v).abs() <= 1e-13 * (1.0 + v.abs());
            v = next;
            if done {
                break;
            }
        }
        let c = slope(v);
        if c.is_nan() || c >= 0.0 || !v.is_finite() {
            return None;
        }
        let mut vd = D::from(v);
        for _ in 0..2 {
            vd = vd - self.contraction_residual(lce, vd, lmt, a) / c;
        }
        Some(vd)
    }

    /// Normalised fibre length at static equilibrium (`lce_dot = 0`) for a muscle-tendon length
    /// `lmt` and activation `a`: the root of the contraction residual, found by bracketing and
    /// bisection on `lce` in `(0, 3)`. Used for initial states and for reporting.
    ///
    /// Returns `None` when no root lies in the bracket (e.g. a muscle so stretched that even a
    /// fibre of three optimal lengths cannot balance its tendon).
    fn static_fiber_length(&self, lmt: f64, a: f64) -> Option<f64> {
        let r = |l: f64| self.contraction_residual(l, 0.0, lmt, a);
        let (mut lo, mut hi) = (1e-3, 3.0);
        let (mut rlo, rhi) = (r(lo), r(hi));
        if !(rlo.is_finite() && rhi.is_finite()) || rlo * rhi > 0.0 {
            return None;
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            let rm = r(mid);
            if rm == 0.0 || hi - lo < 1e-13 {
                return Some(mid);
            }
            if rm * rlo > 0.0 {
                lo = mid;
                rlo = rm;
            } else {
                hi = mid;
            }
        }
        Some(0.5 * (lo + hi))
    }
}

/// The parts of a fibre's force, in units of `F_max`, as energy models need them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FiberForces<D> {
    /// Contractile element: `a_eff f(L) g(v)` plus its damping `b v`.
    pub active: D,
    /// Parallel elastic element.
    pub passive: D,
    /// The isometric force at this activation and length, `a_eff f(L)`.
    pub isometric: D,
}

/// One muscle with its path: what a model needs to attach a muscle to a leg.
#[derive(Debug, Clone)]
pub struct PathedMuscle<M, P> {
    /// The mechanics.
    pub muscle: M,
    /// The geometry (length as a function of the joint angles).
    pub path: P,
}
