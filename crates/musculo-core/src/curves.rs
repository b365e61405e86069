//! The Hill-type curves shared by [`crate::HillMuscle`] and [`crate::RigidTendonHill`].
//!
//! Forms follow van den Bogert's gait2d (`gait2d.c`, see model-notes section 2), which the paper
//! re-implements; all forces are in units of `F_max`, lengths in units of `L_ceopt`.

use crate::error::{check_finite, check_positive, check_range, MuscleError};
use crate::Scalar;
use serde::{Deserialize, Serialize};

/// Half width (L_ceopt/s) of the velocity band in which the concentric and eccentric branches of
/// the force-velocity curve are blended (see [`CurveParams::force_velocity`]).
pub const FV_BLEND: f64 = 0.05;

/// Dimensionless parameters of the contractile element (CE), parallel elastic element (PEE) and
/// activation dynamics. Defaults are gait2d's (model-notes section 2); `width` has no default
/// (Table 2 gives it per muscle).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CurveParams {
    /// Half width `W` of the Gaussian CE force-length curve, as a fraction of `L_ceopt`
    /// (Table 2 "Width" / 100): `f(L) = exp(-((L - 1)/W)^2)`.
    pub width: f64,
    /// Maximal shortening velocity `V_max` (`L_ceopt/s`); default 10.
    pub vmax: f64,
    /// Hill's curvature constant `A = a/F_max` of the concentric branch; default 0.25.
    pub arel: f64,
    /// Eccentric force asymptote `g_max` (units of isometric force); default 1.5.
    pub gmax: f64,
    /// PEE slack length (units of `L_ceopt`); default 1.2 (gait2d uses 1.4 for RF and vasti).
    pub pee_slack: f64,
    /// PEE stiffness `k_PEE` (`F_max / L_ceopt^2`): `F_PEE = k_PEE (L - L_slack,PEE)^2` above slack;
    /// default 1.
    pub k_pee: f64,
    /// Linear CE damping (`F_max s / L_ceopt`), keeps the contraction residual invertible in the
    /// fibre velocity (gait2d); default 0.001.
    pub damping: f64,
    /// Minimum activation `a_min` of the paper's Eq. 2 (`max{a_min, a}`); default 0.01.
    pub a_min: f64,
    /// Activation time constant (s); default 0.01.
    pub t_act: f64,
    /// Deactivation time constant (s); default 0.04.
    pub t_deact: f64,
}

impl CurveParams {
    /// gait2d defaults with the given force-length half width.
    pub fn with_width(width: f64) -> Self {
        Self {
            width,
            vmax: 10.0,
            arel: 0.25,
            gmax: 1.5,
            pee_slack: 1.2,
            k_pee: 1.0,
            damping: 0.001,
            a_min: 0.01,
            t_act: 0.01,
            t_deact: 0.04,
        }
    }

    /// Checks every field; `name` is used in the error message.
    pub fn validate(&self, name: &str) -> Result<(), MuscleError> {
        check_positive(name, "width", self.width)?;
        check_positive(name, "vmax", self.vmax)?;
        check_positive(name, "arel", self.arel)?;
        check_finite(name, "gmax", self.gmax)?;
        if self.gmax <= 1.0 {
            return Err(MuscleError::OutOfRange {
                muscle: name.to_string(),
                field: "gmax",
                range: "(1, inf)",
                value: self.gmax,
            });
        }
        check_positive(name, "pee_slack", self.pee_slack)?;
        check_range(name, "k_pee", self.k_pee, 0.0, f64::INFINITY, "[0, inf)")?;
        check_range(
            name,
            "damping",
            self.damping,
            0.0,
            f64::INFINITY,
            "[0, inf)",
        )?;
        check_range(name, "a_min", self.a_min, 0.0, 1.0, "[0, 1)")?;
        check_positive(name, "t_act", self.t_act)?;
        check_positive(name, "t_deact", self.t_deact)?;
        Ok(())
    }

    /// CE force-length relation `f(L_CE) = exp(-((L - 1)/W)^2)` (paper Eq. 2, Gaussian as in gait2d).
    pub fn force_length<D: Scalar>(&self, lce: D) -> D {
        let x = (lce - 1.0) / self.width;
        (-(x * x)).exp()
    }

    /// CE force-velocity relation `g(V_CE)` at full activation, `v` in `L_ceopt/s`
    /// (shortening < 0). Concentric: Hill's hyperbola `(V_max + v)/(V_max - v/A)`, zero at
    /// `v = -V_max`; eccentric: `(g_max v + c)/(v + c)` with `c = V_max A (g_max - 1)/(A + 1)`,
    /// which makes value and slope continuous at `v = 0` (gait2d, Eq. 2's `g`).
    ///
    /// The two branches differ in curvature at `v = 0`, a jump in the second derivative that
    /// stalls Newton-type solvers whenever a fibre velocity sits near zero. Within
    /// `|v| < FV_BLEND` (0.05 L_ceopt/s) the branches are therefore blended with the quintic
    /// smoothstep `6t^5 - 15t^4 + 10t^3`, `t = (v + w)/(2w)`, which makes the curve C2; the
    /// value changes by less than 2e-4 (docs/model.md).
    pub fn force_velocity<D: Scalar>(&self, v: D) -> D {
        let w = FV_BLEND;
        let concentric = |v: D| (v + self.vmax) / (-(v / self.arel) + self.vmax);
        let eccentric = |v: D| {
            let c = self.vmax * self.arel * (self.gmax - 1.0) / (self.arel + 1.0);
            (v * self.gmax + c) / (v + c)
        };
        if v.re() <= -w {
            concentric(v)
        } else if v.re() >= w {
            eccentric(v)
        } else {
            let t = (v + w) / (2.0 * w);
            let s = t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
            concentric(v) * (-s + 1.0) + eccentric(v) * s
        }
    }

    /// PEE force (units of `F_max`): `k_PEE (L - L_slack)^2` above its slack length, zero below.
    pub fn parallel_elastic<D: Scalar>(&self, lce: D) -> D {
        let x = lce - self.pee_slack;
        if x.re() > 0.0 {
            x * x * self.k_pee
        } else {
            D::from(0.0)
        }
    }

    /// Effective activation `max{a_min, a}` of Eq. 2, smoothed over a band of 1e-3 so that it is
    /// differentiable (see [`smooth_max`]).
    pub fn effective_activation<D: Scalar>(&self, a: D) -> D {
        smooth_max(a, D::from(self.a_min), 1e-3)
    }

    /// Fibre force along the tendon (units of `F_max`): `a_eff f(L) g(v) + damping v + F_PEE(L)`
    /// (right-hand side of paper Eq. 3).
    pub fn fiber_force<D: Scalar>(&self, lce: D, lce_dot: D, a: D) -> D {
        self.effective_activation(a) * self.force_length(lce) * self.force_velocity(lce_dot)
            + lce_dot * self.damping
            + self.parallel_elastic(lce)
    }

    /// The parts of [`CurveParams::fiber_force`]: contractile (with damping), parallel
    /// elastic, and isometric `a_eff f(L)`.
    pub fn fiber_force_parts<D: Scalar>(&self, lce: D, lce_dot: D, a: D) -> crate::FiberForces<D> {
        let iso = self.effective_activation(a) * self.force_length(lce);
        crate::FiberForces {
            active: iso * self.force_velocity(lce_dot) + lce_dot * self.damping,
            passive: self.parallel_elastic(lce),
            isometric: iso,
        }
    }

    /// Activation dynamics (paper Eq. 28, form of gait2d / He et al. 1991):
    /// `da/dt = (u - a) (u / T_act + (1 - u) / T_deact)`.
    pub fn activation_rate<D: Scalar>(&self, a: D, u: D) -> D {
        (u - a) * (u / self.t_act + (-u + 1.0) / self.t_deact)
    }
}

/// Smooth maximum `0.5 (x + y + sqrt((x - y)^2 + eps^2))`: differentiable everywhere, at most
/// `eps/2` above `max(x, y)` (at `x = y`) and within `eps^2 / (4 |x - y|)` of it elsewhere.
pub fn smooth_max<D: Scalar>(x: D, y: D, eps: f64) -> D {
    let d = x - y;
    (x + y + (d * d + eps * eps).sqrt()) * 0.5
}
