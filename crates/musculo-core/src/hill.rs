//! The paper's three-element Hill muscle with an elastic tendon (Eq. 2-4).

use crate::curves::CurveParams;
use crate::error::{check_positive, MuscleError};
use crate::{Muscle, Scalar};
use serde::{Deserialize, Serialize};

/// Parameters of a [`HillMuscle`] (Table 2 plus the gait2d constants of model-notes section 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HillParams {
    /// Muscle name.
    pub name: String,
    /// Maximal isometric force `F_max` (N).
    pub max_isometric_force_n: f64,
    /// Optimal CE length `L_ceopt` (m).
    pub optimal_fiber_length_m: f64,
    /// Series elastic element (tendon) slack length `L_slack` (m).
    pub tendon_slack_length_m: f64,
    /// Tendon strain at `F_max` (dimensionless); gait2d default 0.04.
    pub tendon_strain_at_fmax: f64,
    /// CE, PEE and activation parameters.
    pub curves: CurveParams,
}

/// Three-element Hill muscle: contractile element (CE) and parallel elastic element (PEE) in
/// series with an elastic tendon (SEE), paper Eq. 2-4, in gait2d's implicit form.
///
/// * Tendon: `x = L_mt - L_CE - L_slack` (m), `F_SEE/F_max = (x / (u_max L_slack))^2` for `x > 0`,
///   zero when slack, so `F_SEE = F_max` at strain `u_max` (gait2d).
/// * Equilibrium (Eq. 3): `F_SEE = F_CE + F_PEE`, with `F_CE = max{a_min, a} f(L) g(v)` (Eq. 2)
///   plus a small linear damping.
/// * Force on the skeleton (Eq. 4): `F_m = F_SEE(L_mt - L_CE)`.
#[derive(Debug, Clone, PartialEq)]
pub struct HillMuscle {
    p: HillParams,
}

impl HillMuscle {
    /// Validates the parameters: positive, finite `F_max`, `L_ceopt`, `L_slack`, tendon strain,
    /// and the curve parameters.
    pub fn new(p: HillParams) -> Result<Self, MuscleError> {
        if p.name.trim().is_empty() {
            return Err(MuscleError::EmptyName);
        }
        check_positive(&p.name, "max_isometric_force_n", p.max_isometric_force_n)?;
        check_positive(&p.name, "optimal_fiber_length_m", p.optimal_fiber_length_m)?;
        check_positive(&p.name, "tendon_slack_length_m", p.tendon_slack_length_m)?;
        check_positive(&p.name, "tendon_strain_at_fmax", p.tendon_strain_at_fmax)?;
        p.curves.validate(&p.name)?;
        Ok(Self { p })
    }

    /// The parameters.
    pub fn params(&self) -> &HillParams {
        &self.p
    }

    /// The curves.
    pub fn curves(&self) -> &CurveParams {
        &self.p.curves
    }

    /// Tendon force in units of `F_max` for normalised fibre length `lce` and muscle-tendon
    /// length `lmt` (m). Zero while the tendon is slack.
    pub fn tendon_force_normalised<D: Scalar>(&self, lce: D, lmt: D) -> D {
        let x = lmt - lce * self.p.optimal_fiber_length_m - self.p.tendon_slack_length_m;
        if x.re() > 0.0 {
            let s = x / (self.p.tendon_strain_at_fmax * self.p.tendon_slack_length_m);
            s * s
        } else {
            D::from(0.0)
        }
    }
}

impl Muscle for HillMuscle {
    fn name(&self) -> &str {
        &self.p.name
    }
    fn max_isometric_force_n(&self) -> f64 {
        self.p.max_isometric_force_n
    }
    fn optimal_fiber_length_m(&self) -> f64 {
        self.p.optimal_fiber_length_m
    }
    fn tendon_slack_length_m(&self) -> f64 {
        self.p.tendon_slack_length_m
    }

    /// Tendon force `F_SEE` (N), paper Eq. 4; `lce_dot` and `a` do not enter.
    fn force<D: Scalar>(&self, lce: D, _lce_dot: D, lmt: D, _a: D) -> D {
        self.tendon_force_normalised(lce, lmt) * self.p.max_isometric_force_n
    }

    /// `F_SEE - (F_CE + F_PEE)` in units of `F_max` (paper Eq. 3).
    fn contraction_residual<D: Scalar>(&self, lce: D, lce_dot: D, lmt: D, a: D) -> D {
        self.tendon_force_normalised(lce, lmt) - self.p.curves.fiber_force(lce, lce_dot, a)
    }

    fn activation_rate<D: Scalar>(&self, a: D, u: D) -> D {
        self.p.curves.activation_rate(a, u)
    }

    fn fiber_force_parts<D: Scalar>(
        &self,
        lce: D,
        lce_dot: D,
        a: D,
    ) -> Option<crate::FiberForces<D>> {
        Some(self.p.curves.fiber_force_parts(lce, lce_dot, a))
    }
}
