//! The gait model: the 7-segment skeleton, 16 muscles and two soles composed into one implicit
//! dynamical system (paper section 3.2, Eq. 25-28). The physics crates below know nothing of each
//! other; this module is where they meet.
//!
//! State `x` (50): `q` (9, [`lowlimb_dyn::COORDINATE_NAMES`]), `q'` (9), normalised fibre lengths
//! `lce` (16), activations `a` (16); controls `u` (16 excitations). Muscles are ordered right leg
//! then left leg, each in [`musculo_core::builtin::MUSCLE_NAMES`] order.

use contact::{ContactModel, SoleContact, SoleContactParams};
use lowlimb_dyn::{Body, SevenSegment, Skeleton};
use musculo_core::builtin::{paper_leg, MUSCLE_NAMES};
use musculo_core::{HillMuscle, LinearPath, Muscle, MusclePath, PathedMuscle, Scalar};
use thiserror::Error;

/// Number of muscles (8 per leg).
pub const N_MUSCLES: usize = 16;
/// Number of states.
pub const N_STATES: usize = 2 * lowlimb_dyn::N_DOF + 2 * N_MUSCLES;
/// Offsets of the state blocks.
pub const Q: usize = 0;
/// Offset of the generalised velocities.
pub const QD: usize = 9;
/// Offset of the normalised fibre lengths.
pub const LCE: usize = 18;
/// Offset of the activations.
pub const ACT: usize = 34;

/// Errors building a model.
#[derive(Debug, Error)]
pub enum ModelError {
    /// Skeleton data.
    #[error(transparent)]
    Skeleton(#[from] lowlimb_dyn::SkeletonError),
    /// Muscle data.
    #[error(transparent)]
    Muscle(#[from] musculo_core::MuscleError),
    /// Contact data.
    #[error(transparent)]
    Contact(#[from] contact::ContactError),
    /// Wrong number of muscles.
    #[error("a leg needs {expected} muscles, got {got}")]
    MuscleCount {
        /// Expected.
        expected: usize,
        /// Given.
        got: usize,
    },
}

/// Skeleton + muscles + contact. Generic over the muscle `M`, path `P` and contact `C` models so
/// that each can be swapped (docs/extending.md).
#[derive(Debug, Clone)]
pub struct GaitModel<M = HillMuscle, P = LinearPath, C = SoleContact> {
    /// The skeleton (holds gravity).
    pub skeleton: SevenSegment,
    /// The eight muscles of a leg; both legs use the same data.
    pub leg_muscles: Vec<PathedMuscle<M, P>>,
    /// Contact model of each foot (same for both).
    pub contact: C,
}

/// The default model: [`SevenSegment::paper_default`] at gravity `g` (m/s^2), the paper's 8 Hill
/// muscles per leg, the paper's 10-point soles.
pub fn paper_model(gravity_m_s2: f64) -> Result<GaitModel, ModelError> {
    let skeleton = SevenSegment::paper_default().with_gravity(gravity_m_s2)?;
    let sole = &skeleton.body().sole;
    let contact = SoleContact::new(SoleContactParams::paper(
        sole.heel_x_m,
        sole.toe_x_m,
        sole.sole_y_m,
    ))?;
    GaitModel::new(skeleton, paper_leg()?, contact)
}

/// Ground reaction of one foot: total force (N) and the point forces.
#[derive(Debug, Clone)]
pub struct FootForces<D> {
    /// Sum of the point forces `[f_x, f_y]` (N), ground on foot.
    pub total: [D; 2],
    /// Each contact point's world position (m) and force (N).
    pub points: Vec<([D; 2], [D; 2])>,
}

impl<M: Muscle, P: MusclePath, C: ContactModel> GaitModel<M, P, C> {
    /// Composes a model; each leg needs 8 muscles whose paths read 3 joint angles
    /// (hip flexion, knee flexion, ankle dorsiflexion).
    pub fn new(
        skeleton: SevenSegment,
        leg_muscles: Vec<PathedMuscle<M, P>>,
        contact: C,
    ) -> Result<Self, ModelError> {
        if leg_muscles.len() != N_MUSCLES / 2 {
            return Err(ModelError::MuscleCount {
                expected: N_MUSCLES / 2,
                got: leg_muscles.len(),
            });
        }
        Ok(Self {
            skeleton,
            leg_muscles,
            contact,
        })
    }

    /// Muscle names with side suffix, e.g. `vasti_r`, in state order.
    pub fn muscle_names(&self) -> Vec<String> {
        ["r", "l"]
            .iter()
            .flat_map(|s| {
                self.leg_muscles
                    .iter()
                    .map(move |m| format!("{}_{s}", m.muscle.name()))
            })
            .collect()
    }

    /// The muscle (mechanics and path) of global muscle index `i` (0..16).
    pub fn muscle(&self, i: usize) -> &PathedMuscle<M, P> {
        &self.leg_muscles[i % (N_MUSCLES / 2)]
    }

    /// The three joint angles of the leg of muscle `i`.
    fn leg_angles<D: Scalar>(q: &[D], i: usize) -> [D; 3] {
        let o = if i < N_MUSCLES / 2 { 3 } else { 6 };
        [q[o], q[o + 1], q[o + 2]]
    }

    /// Muscle-tendon lengths (m) of all 16 muscles (paper Eq. 1).
    pub fn muscle_lengths<D: Scalar>(&self, q: &[D]) -> Vec<D> {
        (0..N_MUSCLES)
            .map(|i| self.muscle(i).path.length(&Self::leg_angles(q, i)))
            .collect()
    }

    /// Muscle forces (N) for state `x` and fibre velocities `lce_dot` (L_ceopt/s).
    pub fn muscle_forces<D: Scalar>(&self, x: &[D], lce_dot: &[D]) -> Vec<D> {
        self.forces_at_lengths(x, lce_dot, &self.muscle_lengths(&x[Q..Q + 9]))
    }

    /// Muscle forces (N) with the muscle-tendon lengths `lmt` (m) already computed.
    fn forces_at_lengths<D: Scalar>(&self, x: &[D], lce_dot: &[D], lmt: &[D]) -> Vec<D> {
        (0..N_MUSCLES)
            .map(|i| {
                self.muscle(i)
                    .muscle
                    .force(x[LCE + i], lce_dot[i], lmt[i], x[ACT + i])
            })
            .collect()
    }

    /// Generalised forces (N m) of the muscle forces `f` (N): `Q_j = sum_i r_ij f_i` with moment
    /// arms `r_ij = -dL_i/dphi_j` (paper Eq. 19-21 for a linear path).
    pub fn muscle_generalised_forces<D: Scalar>(&self, q: &[D], f: &[D], out: &mut [D]) {
        for (i, &fi) in f.iter().enumerate() {
            let angles = Self::leg_angles(q, i);
            let mut arms = [D::from(0.0); 3];
            self.muscle(i).path.moment_arms(&angles, &mut arms);
            let o = if i < N_MUSCLES / 2 { 3 } else { 6 };
            for j in 0..3 {
                out[o + j] += arms[j] * fi;
            }
        }
    }

    /// Ground reaction forces of the right and left foot at `(q, q')`.
    pub fn foot_forces<D: Scalar>(&self, q: &[D], qd: &[D]) -> [FootForces<D>; 2] {
        let st = self.skeleton.body_states(q, qd);
        [Body::FootR, Body::FootL].map(|b| {
            let foot = &st[b as usize];
            let mut total = [D::from(0.0); 2];
            let points = self
                .contact
                .points()
                .iter()
                .enumerate()
                .map(|(k, &local)| {
                    let p = foot.point(local);
                    let f = self.contact.point_force(k, p.position, p.velocity);
                    total[0] += f[0];
                    total[1] += f[1];
                    (p.position, f)
                })
                .collect();
            FootForces { total, points }
        })
    }

    /// Generalised contact forces `sum_k J_k^T f_k` (paper Eq. 22, `E'(q) F_ext`), added to `out`.
    pub fn add_contact_generalised_forces<D: Scalar>(&self, q: &[D], qd: &[D], out: &mut [D]) {
        let st = self.skeleton.body_states(q, qd);
        self.add_contact_forces_with_states(&st, out);
    }

    /// [`GaitModel::add_contact_generalised_forces`] from precomputed body states.
    pub(crate) fn add_contact_forces_with_states<D: Scalar>(
        &self,
        st: &[lowlimb_dyn::BodyState<D>],
        out: &mut [D],
    ) {
        for b in [Body::FootR, Body::FootL] {
            let foot = &st[b as usize];
            for (k, &local) in self.contact.points().iter().enumerate() {
                let p = foot.point(local);
                let f = self.contact.point_force(k, p.position, p.velocity);
                for (o, (jx, jy)) in out.iter_mut().zip(p.jacobian[0].iter().zip(&p.jacobian[1])) {
                    *o += *jx * f[0] + *jy * f[1];
                }
            }
        }
    }

    /// The implicit dynamics `f(x, x', u) = 0` (50 rows, paper Eq. 25-28 in the implicit form of
    /// van den Bogert et al. 2011):
    /// * rows 0-8: `q' - v` (Eq. 25), in rad/s or m/s;
    /// * rows 9-17: `D(q) v' + C v + G - Q_passive - Q_muscle - Q_contact` (Eq. 22/26), N or N m;
    /// * rows 18-33: contraction residuals (Eq. 3/27), units of F_max;
    /// * rows 34-49: activation residuals `a' - g(a, u)` (Eq. 28), 1/s.
    pub fn residual<D: Scalar>(&self, x: &[D], xdot: &[D], u: &[D], out: &mut [D]) {
        let q = &x[Q..Q + 9];
        let qd = &x[QD..QD + 9];
        for i in 0..9 {
            out[i] = xdot[Q + i] - qd[i];
        }
        let lce_dot = &xdot[LCE..LCE + N_MUSCLES];
        let lmt = self.muscle_lengths(q);
        let f: Vec<D> = (0..N_MUSCLES)
            .map(|i| {
                self.muscle(i)
                    .muscle
                    .force(x[LCE + i], lce_dot[i], lmt[i], x[ACT + i])
            })
            .collect();
        let mut applied = vec![D::from(0.0); 9];
        self.muscle_generalised_forces(q, &f, &mut applied);
        let states = self.skeleton.body_states(q, qd);
        self.add_contact_forces_with_states(&states, &mut applied);
        self.skeleton.dynamics_residual_with_states(
            &states,
            q,
            qd,
            &xdot[QD..QD + 9],
            &applied,
            &mut out[9..18],
        );
        for i in 0..N_MUSCLES {
            let m = &self.muscle(i).muscle;
            out[LCE + i] = m.contraction_residual(x[LCE + i], lce_dot[i], lmt[i], x[ACT + i]);
            out[ACT + i] = m.activation_residual(x[ACT + i], xdot[ACT + i], u[i]);
        }
    }

    /// Names of the skeleton's generalised coordinates.
    pub fn skeleton_coordinate_names(&self) -> Vec<String> {
        self.skeleton.coordinate_names()
    }

    /// State names in order: coordinates, `<coordinate>_speed`, `lce_<muscle>`, `act_<muscle>`.
    pub fn state_names(&self) -> Vec<String> {
        let coords = self.skeleton.coordinate_names();
        let muscles = self.muscle_names();
        coords
            .iter()
            .cloned()
            .chain(coords.iter().map(|c| format!("{c}_speed")))
            .chain(muscles.iter().map(|m| format!("lce_{m}")))
            .chain(muscles.iter().map(|m| format!("act_{m}")))
            .collect()
    }
}

/// Built-in muscle name check (for configuration files and CLI options).
pub fn is_builtin_muscle(name: &str) -> bool {
    MUSCLE_NAMES.contains(&name)
}

/// A gravitational acceleration: a named body or a value in m/s^2. Parses from `earth`,
/// `moon`, `mars` (any case) or a finite, non-negative number.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Gravity {
    /// 9.81 m/s^2.
    Earth,
    /// 1.62 m/s^2 (the paper's low-gravity case).
    Moon,
    /// 3.71 m/s^2.
    Mars,
    /// Any other value (m/s^2).
    Custom(f64),
}

impl Gravity {
    /// The acceleration (m/s^2).
    pub fn m_s2(self) -> f64 {
        match self {
            Gravity::Earth => lowlimb_dyn::EARTH_GRAVITY,
            Gravity::Moon => lowlimb_dyn::MOON_GRAVITY,
            Gravity::Mars => lowlimb_dyn::MARS_GRAVITY,
            Gravity::Custom(g) => g,
        }
    }
}

impl std::str::FromStr for Gravity {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "earth" => Ok(Gravity::Earth),
            "moon" => Ok(Gravity::Moon),
            "mars" => Ok(Gravity::Mars),
            other => match other.parse::<f64>() {
                Ok(g) if g.is_finite() && g >= 0.0 => Ok(Gravity::Custom(g)),
                _ => Err(format!(
                    "gravity: expected earth, moon, mars or a non-negative number in m/s^2, got '{s}'"
                )),
            },
        }
    }
}

impl std::fmt::Display for Gravity {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Gravity::Earth => write!(f, "earth"),
            Gravity::Moon => write!(f, "moon"),
            Gravity::Mars => write!(f, "mars"),
            Gravity::Custom(g) => write!(f, "{g}"),
        }
    }
}
