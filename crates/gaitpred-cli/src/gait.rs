//! The gait model as a [`collocation::Dynamics`]: what the optimal-control problem of the paper's
//! section 3.2 transcribes. The bounds below are generous boxes that keep the optimiser in the
//! region where the model is meaningful; they are not meant to be active at a walking solution.

use crate::model::{GaitModel, N_MUSCLES, N_STATES};
use collocation::{Bounds, Dynamics};
use contact::ContactModel;
use musculo_core::{Muscle, MusclePath};
use num_dual::DualNum;

/// State bounds (lower, upper) per coordinate: m, rad.
const Q_BOUNDS: [(f64, f64); 9] = [
    (-5.0, 10.0), // hip_x
    (0.5, 1.5),   // hip_y
    (-0.8, 0.8),  // trunk angle
    (-1.0, 1.6),  // hip flexion r
    (-0.2, 2.4),  // knee flexion r
    (-1.2, 1.2),  // ankle dorsiflexion r
    (-1.0, 1.6),  // hip flexion l
    (-0.2, 2.4),  // knee flexion l
    (-1.2, 1.2),  // ankle dorsiflexion l
];

/// Speed bounds: m/s for the hip, rad/s for the angles.
const QD_BOUNDS: [(f64, f64); 9] = [
    (-2.0, 8.0),
    (-3.0, 3.0),
    (-10.0, 10.0),
    (-30.0, 30.0),
    (-30.0, 30.0),
    (-30.0, 30.0),
    (-30.0, 30.0),
    (-30.0, 30.0),
    (-30.0, 30.0),
];

/// Normalised fibre length bounds.
const LCE_BOUNDS: (f64, f64) = (0.1, 2.5);

impl<M: Muscle, P: MusclePath, C: ContactModel> Dynamics for GaitModel<M, P, C> {
    fn n_states(&self) -> usize {
        N_STATES
    }
    fn n_controls(&self) -> usize {
        N_MUSCLES
    }
    fn state_names(&self) -> Vec<String> {
        GaitModel::state_names(self)
    }
    fn control_names(&self) -> Vec<String> {
        self.muscle_names()
            .iter()
            .map(|m| format!("excitation_{m}"))
            .collect()
    }
    fn state_bounds(&self) -> Bounds {
        let mut lower = Vec::with_capacity(N_STATES);
        let mut upper = Vec::with_capacity(N_STATES);
        for &(l, u) in Q_BOUNDS.iter().chain(&QD_BOUNDS) {
            lower.push(l);
            upper.push(u);
        }
        for _ in 0..N_MUSCLES {
            lower.push(LCE_BOUNDS.0);
            upper.push(LCE_BOUNDS.1);
        }
        for _ in 0..N_MUSCLES {
            lower.push(0.0);
            upper.push(1.0);
        }
        Bounds { lower, upper }
    }
    /// Excitations in [0, 1] (paper Eq. 32).
    fn control_bounds(&self) -> Bounds {
        Bounds {
            lower: vec![0.0; N_MUSCLES],
            upper: vec![1.0; N_MUSCLES],
        }
    }
    fn residual_names(&self) -> Vec<String> {
        let coords = self.skeleton_coordinate_names();
        let muscles = self.muscle_names();
        coords
            .iter()
            .map(|c| format!("kinematics: {c}"))
            .chain(coords.iter().map(|c| format!("equation of motion: {c}")))
            .chain(muscles.iter().map(|m| format!("contraction: {m}")))
            .chain(muscles.iter().map(|m| format!("activation: {m}")))
            .collect()
    }
    fn residual<D: DualNum<Primitive = f64> + Copy>(
        &self,
        x: &[D],
        xdot: &[D],
        u: &[D],
        _p: &[D],
        out: &mut [D],
    ) {
        GaitModel::residual(self, x, xdot, u, out)
    }
}
