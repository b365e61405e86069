//! A Hill muscle with an inextensible tendon: the second [`Muscle`] implementation.

use crate::curves::CurveParams;
use crate::error::{check_positive, MuscleError};
use crate::{Muscle, Scalar};

/// Hill muscle with a rigid tendon: the fibre length follows the muscle-tendon length exactly,
/// `L_CE = L_mt - L_slack`, and the force is the fibre force `F_max (F_CE + F_PEE)` with the same
/// curves as [`crate::HillMuscle`]. This is the muscle of the opty/pygait2d peers (rigid-tendon
/// muscles, model-notes section 6); cheaper and less stiff, but it cannot store elastic energy.
///
/// It keeps the same state layout (`lce`, `a`) so that a model can swap it for the elastic one:
/// its contraction "residual" is the kinematic constraint
/// `(L_slack + lce L_ceopt - L_mt) / L_ceopt = 0`, an algebraic equation that implicit
/// integrators and backward-Euler collocation handle like any other residual.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidTendonHill {
    name: String,
    fmax: f64,
    lceopt: f64,
    lslack: f64,
    curves: CurveParams,
}

impl RigidTendonHill {
    /// Validates as [`crate::HillMuscle::new`] does.
    pub fn new(
        name: &str,
        max_isometric_force_n: f64,
        optimal_fiber_length_m: f64,
        tendon_slack_length_m: f64,
        curves: CurveParams,
    ) -> Result<Self, MuscleError> {
        if name.trim().is_empty() {
            return Err(MuscleError::EmptyName);
        }
        check_positive(name, "max_isometric_force_n", max_isometric_force_n)?;
        check_positive(name, "optimal_fiber_length_m", optimal_fiber_length_m)?;
        check_positive(name, "tendon_slack_length_m", tendon_slack_length_m)?;
        curves.validate(name)?;
        Ok(Self {
            name: name.to_string(),
            fmax: max_isometric_force_n,
            lceopt: optimal_fiber_length_m,
            lslack: tendon_slack_length_m,
            curves,
        })
    }

    /// Builds the rigid-tendon twin of an elastic [`crate::HillMuscle`] (same parameters).
    pub fn from_hill(m: &crate::HillMuscle) -> Self {
        let p = m.params();
        Self {
            name: p.name.clone(),
            fmax: p.max_isometric_force_n,
            lceopt: p.optimal_fiber_length_m,
            lslack: p.tendon_slack_length_m,
            curves: p.curves.clone(),
        }
    }

    /// The curves.
    pub fn curves(&self) -> &CurveParams {
        &self.curves
    }
}

impl Muscle for RigidTendonHill {
    fn name(&self) -> &str {
        &self.name
    }
    fn max_isometric_force_n(&self) -> f64 {
        self.fmax
    }
    fn optimal_fiber_length_m(&self) -> f64 {
        self.lceopt
    }
    fn tendon_slack_length_m(&self) -> f64 {
        self.lslack
    }

    /// Fibre force `F_max (F_CE + F_PEE)` (N), which a rigid tendon passes on unchanged.
    fn force<D: Scalar>(&self, lce: D, lce_dot: D, _lmt: D, a: D) -> D {
        self.curves.fiber_force(lce, lce_dot, a) * self.fmax
    }

    /// Kinematic constraint `(L_slack + lce L_ceopt - L_mt) / L_ceopt` (dimensionless).
    fn contraction_residual<D: Scalar>(&self, lce: D, _lce_dot: D, lmt: D, _a: D) -> D {
        (lce * self.lceopt + self.lslack - lmt) / self.lceopt
    }

    fn activation_rate<D: Scalar>(&self, a: D, u: D) -> D {
        self.curves.activation_rate(a, u)
    }

    fn fiber_force_parts<D: Scalar>(
        &self,
        lce: D,
        lce_dot: D,
        a: D,
    ) -> Option<crate::FiberForces<D>> {
        Some(self.curves.fiber_force_parts(lce, lce_dot, a))
    }
}
