//! Muscle-tendon length as a function of joint angles (paper Eq. 1).

use crate::error::{check_finite, check_positive, MuscleError};
use crate::Scalar;
use serde::{Deserialize, Serialize};

/// Geometry of a muscle-tendon path: its length from the joint angles and its moment arms.
///
/// Angles are the leg's clinical joint angles in radians, in the order the model documents
/// (for the built-in leg: hip flexion +, knee flexion +, ankle dorsiflexion +).
pub trait MusclePath: Send + Sync {
    /// How many joint angles the path reads.
    fn n_angles(&self) -> usize;
    /// Muscle-tendon length `L_mt` (m).
    fn length<D: Scalar>(&self, angles: &[D]) -> D;
    /// Moment arms `-dL_mt/dphi_j` (m) into `out` (length [`MusclePath::n_angles`]); the joint
    /// moment of a muscle force `F` (N) about joint `j` is `out[j] * F` (N m).
    fn moment_arms<D: Scalar>(&self, angles: &[D], out: &mut [D]);
}

/// The paper's Eq. 1: `L_mt = a0 + sum_j c_j phi_j`, with `a0` the length in standing (all
/// angles zero) and `c_j = dL/dphi_j` (Table 2's `a_hip`, `a_knee`, `a_ankle`, m/rad).
/// Moment arms are constant, `-c_j`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinearPath {
    /// Length at all angles zero (m).
    pub length_at_zero_m: f64,
    /// `dL/dphi_j` per joint (m/rad).
    pub length_coefficients_m: Vec<f64>,
}

impl LinearPath {
    /// Validates: `length_at_zero_m > 0`, all coefficients finite.
    pub fn new(
        muscle: &str,
        length_at_zero_m: f64,
        length_coefficients_m: Vec<f64>,
    ) -> Result<Self, MuscleError> {
        check_positive(muscle, "length_at_zero_m", length_at_zero_m)?;
        for &c in &length_coefficients_m {
            check_finite(muscle, "length_coefficients_m", c)?;
        }
        Ok(Self {
            length_at_zero_m,
            length_coefficients_m,
        })
    }
}

impl MusclePath for LinearPath {
    fn n_angles(&self) -> usize {
        self.length_coefficients_m.len()
    }

    fn length<D: Scalar>(&self, angles: &[D]) -> D {
        debug_assert_eq!(angles.len(), self.length_coefficients_m.len());
        let mut l = D::from(self.length_at_zero_m);
        for (phi, c) in angles.iter().zip(&self.length_coefficients_m) {
            l += *phi * *c;
        }
        l
    }

    fn moment_arms<D: Scalar>(&self, _angles: &[D], out: &mut [D]) {
        for (o, c) in out.iter_mut().zip(&self.length_coefficients_m) {
            *o = D::from(-*c);
        }
    }
}
