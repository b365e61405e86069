//! The gait model: a skeleton, muscles on each leg and a ground contact model composed into one
//! implicit dynamical system (paper section 3.2, Eq. 25-28). The physics crates below know
//! nothing of each other; this module is where they meet.
//!
//! The composition is generic over the [`Skeleton`]: the skeleton describes its legs
//! ([`Skeleton::legs`]: which coordinates are the hip, knee and ankle of which side, which
//! bodies touch the ground), and the model's [`Layout`] follows from it. With the paper's
//! skeleton ([`SevenSegment`]) the state `x` has 50 entries: `q` (9,
//! [`lowlimb_dyn::COORDINATE_NAMES`]), `q'` (9), normalised fibre lengths `lce` (16),
//! activations `a` (16); the controls `u` are the 16 excitations. Muscles are ordered leg by
//! leg (right, then left), each in the order of the leg's muscle list
//! ([`musculo_core::builtin::MUSCLE_NAMES`] for the paper's).

use contact::{ContactModel, SoleContact, SoleContactParams};
use lowlimb_dyn::{Leg, SevenSegment, Skeleton};
use musculo_core::builtin::{paper_leg, MuscleOverride, MUSCLE_NAMES};
use musculo_core::{HillMuscle, LinearPath, Muscle, MusclePath, PathedMuscle, Scalar};
use thiserror::Error;

use crate::foot::{FootOverride, FootParam};
use crate::joints::{JointOverride, PassiveJoints};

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
    /// No muscles on a leg.
    #[error("a leg needs at least one muscle")]
    NoMuscles,
    /// A skeleton whose legs the composition cannot use.
    #[error("skeleton legs: {0}")]
    Legs(String),
    /// A foot parameter override ([`crate::foot::FootOverride`]) that does not read or apply.
    #[error("foot parameter '{text}': {reason}")]
    Foot {
        /// The override as given.
        text: String,
        /// What is wrong.
        reason: String,
    },
    /// A passive joint parameter override ([`crate::joints::JointOverride`]) that does not
    /// read or apply.
    #[error("joint parameter '{text}': {reason}")]
    Joint {
        /// The override as given.
        text: String,
        /// What is wrong.
        reason: String,
    },
}

/// Where the parts of the state and controls are, from the skeleton's description.
///
/// `x = [q (n_dof) | q' (n_dof) | lce (n_muscles) | a (n_muscles)]`, `u = excitations
/// (n_muscles)`; muscle `i` belongs to leg `i / muscles_per_leg`.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// Generalised coordinates.
    pub n_dof: usize,
    /// Muscles per leg (the same set on every leg).
    pub muscles_per_leg: usize,
    /// The skeleton's legs.
    pub legs: Vec<Leg>,
    /// The skeleton's root translations ([`Skeleton::root_translations`]).
    pub root_translations: Vec<usize>,
    /// For every contact body, the coordinates that move it.
    pub contact_body_coordinates: Vec<(usize, Vec<usize>)>,
}

impl Layout {
    /// Number of muscles.
    pub fn n_muscles(&self) -> usize {
        self.legs.len() * self.muscles_per_leg
    }
    /// Number of states.
    pub fn n_states(&self) -> usize {
        2 * self.n_dof + 2 * self.n_muscles()
    }
    /// Offset of the generalised velocities in the state.
    pub fn qd(&self) -> usize {
        self.n_dof
    }
    /// Offset of the normalised fibre lengths.
    pub fn lce(&self) -> usize {
        2 * self.n_dof
    }
    /// Offset of the activations.
    pub fn act(&self) -> usize {
        2 * self.n_dof + self.n_muscles()
    }
    /// The leg of muscle `i`.
    pub fn leg_of(&self, muscle: usize) -> &Leg {
        &self.legs[muscle / self.muscles_per_leg]
    }
    /// Hip, knee and ankle coordinates of the leg of muscle `i` (the inputs of its path).
    pub fn angles_of(&self, muscle: usize) -> [usize; 3] {
        let l = self.leg_of(muscle);
        [l.hip, l.knee, l.ankle]
    }
    /// The slot of contact body `body` in its leg's [`Leg::contact_bodies`] (0 if it is not
    /// a contact body): which of the contact model's point sets it carries
    /// ([`contact::ContactModel::points_on`]).
    pub fn contact_slot(&self, body: usize) -> usize {
        self.legs
            .iter()
            .find_map(|l| l.contact_bodies.iter().position(|&b| b == body))
            .unwrap_or(0)
    }
    /// The horizontal (forward) root translation, if the skeleton declares it.
    pub fn forward(&self) -> Option<usize> {
        self.root_translations.first().copied()
    }
    /// The vertical root translation, if the skeleton declares it.
    pub fn vertical(&self) -> Option<usize> {
        self.root_translations.get(1).copied()
    }
    /// The trunk angle: the first coordinate that is neither a root translation nor a leg
    /// joint (coordinate 2 of the paper's skeleton), if there is one.
    pub fn trunk(&self) -> Option<usize> {
        (0..self.n_dof).find(|j| {
            !self.root_translations.contains(j) && !self.legs.iter().any(|l| l.joints().contains(j))
        })
    }
    /// The left/right twin of coordinate `j` (itself for the root and trunk).
    pub fn mirror_coordinate(&self, j: usize) -> usize {
        let (a, b) = (self.legs[0].joints(), self.legs[1].joints());
        if let Some(k) = a.iter().position(|&c| c == j) {
            b[k]
        } else if let Some(k) = b.iter().position(|&c| c == j) {
            a[k]
        } else {
            j
        }
    }
    /// The left/right twin of muscle (or excitation) `i`.
    pub fn mirror_muscle(&self, i: usize) -> usize {
        (i + self.muscles_per_leg) % self.n_muscles()
    }
    /// The left/right twin of state `i`.
    pub fn mirror_state(&self, i: usize) -> usize {
        let n = self.n_dof;
        if i < n {
            self.mirror_coordinate(i)
        } else if i < 2 * n {
            n + self.mirror_coordinate(i - n)
        } else if i < self.act() {
            self.lce() + self.mirror_muscle(i - self.lce())
        } else {
            self.act() + self.mirror_muscle(i - self.act())
        }
    }
}

/// Skeleton + muscles + contact. Generic over the skeleton `S`, the muscle `M`, path `P` and
/// contact `C` models so that each can be swapped (docs/extending.md).
#[derive(Debug, Clone)]
pub struct GaitModel<S = SevenSegment, M = HillMuscle, P = LinearPath, C = SoleContact> {
    /// The skeleton (holds gravity).
    pub skeleton: S,
    /// The muscles of a leg; every leg uses the same data.
    pub leg_muscles: Vec<PathedMuscle<M, P>>,
    /// Contact model of every contact body.
    pub contact: C,
    layout: Layout,
    /// The parameter overrides [`GaitModel::with_muscle_overrides`] applied (recorded in a
    /// result's `summary.json`, so the commands that read it rebuild the same muscles).
    muscle_overrides: Vec<MuscleOverride>,
    /// The foot parameter overrides `with_foot_overrides` applied (recorded like the muscles').
    foot_overrides: Vec<FootOverride>,
    /// The passive joint overrides `with_joint_overrides` applied (recorded like the muscles').
    joint_overrides: Vec<JointOverride>,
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

/// The model with feet of two segments ([`lowlimb_dyn::FootWithToes`]): the paper's muscles
/// (their paths read hip, knee and ankle only: no muscle crosses the MTP joint), the paper's
/// 10-point sole shared out over hindfoot and toes at the MTP axis.
pub type ToesModel = GaitModel<
    lowlimb_dyn::FootWithToes,
    HillMuscle,
    LinearPath,
    contact::SplitContact<SoleContact>,
>;

/// [`ToesModel`] at gravity `g` (m/s^2): the paper's model with the default toes.
pub fn toes_model(gravity_m_s2: f64) -> Result<ToesModel, ModelError> {
    let skeleton = lowlimb_dyn::FootWithToes::paper_default().with_gravity(gravity_m_s2)?;
    let sole = &skeleton.base().body().sole;
    let inner = SoleContact::new(SoleContactParams::paper(
        sole.heel_x_m,
        sole.toe_x_m,
        sole.sole_y_m,
    ))?;
    let contact = split_sole(&skeleton, inner)?;
    GaitModel::new(skeleton, paper_leg()?, contact)
}

/// The sole `inner` shared out over the hindfoot (points at or behind the MTP axis) and the
/// toes of `skeleton`.
fn split_sole(
    skeleton: &lowlimb_dyn::FootWithToes,
    inner: SoleContact,
) -> Result<contact::SplitContact<SoleContact>, ModelError> {
    let mtp = skeleton.mtp_point();
    Ok(contact::SplitContact::new(inner, 2, |p| {
        if p[0] <= mtp[0] {
            (0, p)
        } else {
            (1, [p[0] - mtp[0], p[1] - mtp[1]])
        }
    })?)
}

/// Ground reaction of one contact body: total force (N) and the point forces.
#[derive(Debug, Clone)]
pub struct FootForces<D> {
    /// Sum of the point forces `[f_x, f_y]` (N), ground on body.
    pub total: [D; 2],
    /// Each contact point's world position (m) and force (N).
    pub points: Vec<([D; 2], [D; 2])>,
}

/// The coordinates that move body `b` (its origin or its angle), found from its Jacobian at a
/// generic configuration (small distinct angles, so that no entry vanishes by coincidence).
fn moving_coordinates<S: Skeleton>(skeleton: &S, b: usize) -> Vec<usize> {
    let n = skeleton.n_dof();
    let q: Vec<f64> = (0..n).map(|i| 0.1 + 0.037 * i as f64).collect();
    let st = skeleton.body_states(&q, &vec![0.0; n]);
    let body = &st[b];
    (0..n)
        .filter(|&k| {
            body.angle_jacobian[k] != 0.0
                || body.origin.jacobian[0][k] != 0.0
                || body.origin.jacobian[1][k] != 0.0
        })
        .collect()
}

impl<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel> GaitModel<S, M, P, C> {
    /// Composes a model. The skeleton must have two legs (right, left) with the same number of
    /// joints, distinct coordinates and at least one contact body each; every leg gets the
    /// muscles `leg_muscles`, whose paths read the leg's hip, knee and ankle angles.
    pub fn new(
        skeleton: S,
        leg_muscles: Vec<PathedMuscle<M, P>>,
        contact: C,
    ) -> Result<Self, ModelError> {
        if leg_muscles.is_empty() {
            return Err(ModelError::NoMuscles);
        }
        let n = skeleton.n_dof();
        let legs = skeleton.legs();
        if legs.len() != 2 {
            return Err(ModelError::Legs(format!(
                "two legs are needed (right, left), the skeleton has {}",
                legs.len()
            )));
        }
        if legs[0].joints().len() != legs[1].joints().len() {
            return Err(ModelError::Legs(
                "the legs have different numbers of joints".into(),
            ));
        }
        let mut seen = vec![false; n];
        for leg in &legs {
            for j in leg.joints() {
                if j >= n || seen[j] {
                    return Err(ModelError::Legs(format!(
                        "leg {}: coordinate {j} is out of range or used twice",
                        leg.side
                    )));
                }
                seen[j] = true;
            }
            let n_bodies = skeleton.body_names().len();
            if leg.contact_bodies.is_empty() || leg.contact_bodies.iter().any(|&b| b >= n_bodies) {
                return Err(ModelError::Legs(format!(
                    "leg {}: needs contact bodies among the {n_bodies} bodies",
                    leg.side
                )));
            }
        }
        if skeleton.coordinate_bounds().len() != n {
            return Err(ModelError::Legs(format!(
                "coordinate_bounds has {} entries for {n} coordinates",
                skeleton.coordinate_bounds().len()
            )));
        }
        let contact_body_coordinates = legs
            .iter()
            .flat_map(|l| l.contact_bodies.iter())
            .map(|&b| (b, moving_coordinates(&skeleton, b)))
            .collect();
        let layout = Layout {
            n_dof: n,
            muscles_per_leg: leg_muscles.len(),
            root_translations: skeleton.root_translations(),
            legs,
            contact_body_coordinates,
        };
        Ok(Self {
            skeleton,
            leg_muscles,
            contact,
            layout,
            muscle_overrides: Vec::new(),
            foot_overrides: Vec::new(),
            joint_overrides: Vec::new(),
        })
    }

    /// The muscle parameter overrides applied by [`GaitModel::with_muscle_overrides`] (their
    /// effective set: the last value of each muscle and parameter), empty for the built-in
    /// muscles. A change made to [`GaitModel::leg_muscles`] directly is not recorded here.
    pub fn muscle_overrides(&self) -> &[MuscleOverride] {
        &self.muscle_overrides
    }

    /// The foot parameter overrides applied by `with_foot_overrides` (their effective set),
    /// empty for the built-in feet. A change made to [`GaitModel::contact`] or the skeleton
    /// directly is not recorded here.
    pub fn foot_overrides(&self) -> &[FootOverride] {
        &self.foot_overrides
    }

    /// The passive joint overrides applied by `with_joint_overrides` (their effective set),
    /// empty for the built-in joints. A change made to the skeleton directly is not recorded
    /// here.
    pub fn joint_overrides(&self) -> &[JointOverride] {
        &self.joint_overrides
    }

    /// Records `overrides` on top of those already recorded; an error if the effective set
    /// has a heel length without a heel stiffness (the length would change nothing).
    fn record_foot_overrides(&mut self, overrides: &[FootOverride]) -> Result<(), ModelError> {
        let effective =
            FootOverride::effective(&[self.foot_overrides.as_slice(), overrides].concat());
        let has = |p: FootParam| effective.iter().find(|o| o.param == p);
        if let (Some(length), None) = (has(FootParam::HeelLength), has(FootParam::HeelStiffness)) {
            return Err(length.error(
                "heel.length only says where heel.stiffness applies; give heel.stiffness too",
            ));
        }
        self.foot_overrides = effective;
        Ok(())
    }

    /// The same model under gravity `gravity_m_s2` (m/s^2), if its skeleton can make one
    /// ([`Skeleton::at_gravity`]).
    pub fn at_gravity(&self, gravity_m_s2: f64) -> Option<Self>
    where
        S: Clone,
        M: Clone,
        P: Clone,
        C: Clone,
    {
        let skeleton = self.skeleton.at_gravity(gravity_m_s2)?;
        self.recomposed(skeleton, self.contact.clone()).ok()
    }

    /// The same model with another contact model `contact` (e.g. the same sole on other
    /// ground, [`contact::GroundStep`]); the recorded muscle, foot and joint overrides are
    /// kept, since the muscles, the feet and the joints are the same.
    pub fn with_contact<C2: ContactModel>(
        &self,
        contact: C2,
    ) -> Result<GaitModel<S, M, P, C2>, ModelError>
    where
        S: Clone,
        M: Clone,
        P: Clone,
    {
        self.recomposed(self.skeleton.clone(), contact)
    }

    /// This model's muscles with `skeleton` and `contact`, keeping the override records (the
    /// muscles, feet and joints are this model's: another gravity, other ground).
    fn recomposed<C2: ContactModel>(
        &self,
        skeleton: S,
        contact: C2,
    ) -> Result<GaitModel<S, M, P, C2>, ModelError>
    where
        M: Clone,
        P: Clone,
    {
        let mut m = GaitModel::new(skeleton, self.leg_muscles.clone(), contact)?;
        m.muscle_overrides = self.muscle_overrides.clone();
        m.foot_overrides = self.foot_overrides.clone();
        m.joint_overrides = self.joint_overrides.clone();
        Ok(m)
    }

    /// The body weight (N): total mass times gravity.
    pub fn body_weight_n(&self) -> f64 {
        self.skeleton.total_mass_kg() * self.skeleton.gravity_m_s2()
    }

    /// Where the parts of the state are.
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// Number of muscles (all legs).
    pub fn n_muscles(&self) -> usize {
        self.layout.n_muscles()
    }

    /// Number of states.
    pub fn n_states(&self) -> usize {
        self.layout.n_states()
    }

    /// Muscle names with side suffix, e.g. `vasti_r`, in state order.
    pub fn muscle_names(&self) -> Vec<String> {
        self.layout
            .legs
            .iter()
            .flat_map(|leg| {
                self.leg_muscles
                    .iter()
                    .map(move |m| format!("{}_{}", m.muscle.name(), leg.side))
            })
            .collect()
    }

    /// The muscle (mechanics and path) of global muscle index `i`.
    pub fn muscle(&self, i: usize) -> &PathedMuscle<M, P> {
        &self.leg_muscles[i % self.layout.muscles_per_leg]
    }

    /// The three joint angles of the leg of muscle `i`.
    fn leg_angles<D: Scalar>(&self, q: &[D], i: usize) -> [D; 3] {
        self.layout.angles_of(i).map(|j| q[j])
    }

    /// Muscle-tendon lengths (m) of all muscles (paper Eq. 1).
    pub fn muscle_lengths<D: Scalar>(&self, q: &[D]) -> Vec<D> {
        (0..self.n_muscles())
            .map(|i| self.muscle(i).path.length(&self.leg_angles(q, i)))
            .collect()
    }

    /// Muscle forces (N) for state `x` and fibre velocities `lce_dot` (L_ceopt/s).
    pub fn muscle_forces<D: Scalar>(&self, x: &[D], lce_dot: &[D]) -> Vec<D> {
        let lmt = self.muscle_lengths(&x[..self.layout.n_dof]);
        let (lce, act) = (self.layout.lce(), self.layout.act());
        (0..self.n_muscles())
            .map(|i| {
                self.muscle(i)
                    .muscle
                    .force(x[lce + i], lce_dot[i], lmt[i], x[act + i])
            })
            .collect()
    }

    /// Generalised forces (N m) of the muscle forces `f` (N): `Q_j = sum_i r_ij f_i` with moment
    /// arms `r_ij = -dL_i/dphi_j` (paper Eq. 19-21 for a linear path), added to `out`.
    pub fn muscle_generalised_forces<D: Scalar>(&self, q: &[D], f: &[D], out: &mut [D]) {
        for (i, &fi) in f.iter().enumerate() {
            let angles = self.leg_angles(q, i);
            let mut arms = [D::from(0.0); 3];
            self.muscle(i).path.moment_arms(&angles, &mut arms);
            for (j, c) in self.layout.angles_of(i).into_iter().enumerate() {
                out[c] += arms[j] * fi;
            }
        }
    }

    /// Ground reaction forces of each leg's contact bodies (summed per leg: right, left) at
    /// `(q, q')`.
    pub fn foot_forces<D: Scalar>(&self, q: &[D], qd: &[D]) -> Vec<FootForces<D>> {
        let st = self.skeleton.body_states(q, qd);
        self.layout
            .legs
            .iter()
            .map(|leg| {
                let mut total = [D::from(0.0); 2];
                let mut points = Vec::new();
                for (slot, &b) in leg.contact_bodies.iter().enumerate() {
                    for (k, &local) in self.contact.points_on(slot).iter().enumerate() {
                        let p = st[b].point(local);
                        let f = self.contact.point_force_on(slot, k, p.position, p.velocity);
                        total[0] += f[0];
                        total[1] += f[1];
                        points.push((p.position, f));
                    }
                }
                FootForces { total, points }
            })
            .collect()
    }

    /// The feet's summed vertical ground reaction force over the body weight at `(q, q')`
    /// (body weights; the sum of [`GaitModel::foot_forces`]' vertical totals).
    pub fn vertical_grf_bw<D: Scalar>(&self, q: &[D], qd: &[D]) -> D {
        let mut s = D::from(0.0);
        for f in self.foot_forces(q, qd) {
            s += f.total[1];
        }
        s * (1.0 / self.body_weight_n())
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
        for &(b, _) in &self.layout.contact_body_coordinates {
            let slot = self.layout.contact_slot(b);
            for (k, &local) in self.contact.points_on(slot).iter().enumerate() {
                let p = st[b].point(local);
                let f = self.contact.point_force_on(slot, k, p.position, p.velocity);
                for (o, (jx, jy)) in out.iter_mut().zip(p.jacobian[0].iter().zip(&p.jacobian[1])) {
                    *o += *jx * f[0] + *jy * f[1];
                }
            }
        }
    }

    /// The implicit dynamics `f(x, x', u) = 0` (paper Eq. 25-28 in the implicit form of van den
    /// Bogert et al. 2011), with `n` coordinates and `m` muscles (50 rows for the paper's model):
    /// * rows `0..n`: `q' - v` (Eq. 25), in rad/s or m/s;
    /// * rows `n..2n`: `D(q) v' + C v + G - Q_passive - Q_muscle - Q_contact` (Eq. 22/26), N or
    ///   N m;
    /// * rows `2n..2n+m`: contraction residuals (Eq. 3/27), units of F_max;
    /// * rows `2n+m..2n+2m`: activation residuals `a' - g(a, u)` (Eq. 28), 1/s.
    pub fn residual<D: Scalar>(&self, x: &[D], xdot: &[D], u: &[D], out: &mut [D]) {
        let l = &self.layout;
        let (n, nm, lce, act) = (l.n_dof, l.n_muscles(), l.lce(), l.act());
        let q = &x[..n];
        let qd = &x[n..2 * n];
        for i in 0..n {
            out[i] = xdot[i] - qd[i];
        }
        let lce_dot = &xdot[lce..lce + nm];
        let lmt = self.muscle_lengths(q);
        let f: Vec<D> = (0..nm)
            .map(|i| {
                self.muscle(i)
                    .muscle
                    .force(x[lce + i], lce_dot[i], lmt[i], x[act + i])
            })
            .collect();
        let mut applied = vec![D::from(0.0); n];
        self.muscle_generalised_forces(q, &f, &mut applied);
        let states = self.skeleton.body_states(q, qd);
        self.add_contact_forces_with_states(&states, &mut applied);
        self.skeleton.dynamics_residual_with_states(
            &states,
            q,
            qd,
            &xdot[n..2 * n],
            &applied,
            &mut out[n..2 * n],
        );
        for i in 0..nm {
            let m = &self.muscle(i).muscle;
            out[lce + i] = m.contraction_residual(x[lce + i], lce_dot[i], lmt[i], x[act + i]);
            out[act + i] = m.activation_residual(x[act + i], xdot[act + i], u[i]);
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

    /// The model's natural state bounds for an optimiser: the skeleton's coordinate and rate
    /// boxes ([`Skeleton::coordinate_bounds`]), fibre lengths in [0.1, 2.5] `L_ceopt`,
    /// activations in [0, 1].
    pub fn state_bounds(&self) -> collocation::Bounds {
        let b = self.skeleton.coordinate_bounds();
        let nm = self.n_muscles();
        let mut lower: Vec<f64> = b.iter().map(|c| c[0].0).collect();
        let mut upper: Vec<f64> = b.iter().map(|c| c[0].1).collect();
        lower.extend(b.iter().map(|c| c[1].0));
        upper.extend(b.iter().map(|c| c[1].1));
        lower.extend(std::iter::repeat_n(FIBER_LENGTH_BOUNDS.0, nm));
        upper.extend(std::iter::repeat_n(FIBER_LENGTH_BOUNDS.1, nm));
        lower.extend(std::iter::repeat_n(0.0, nm));
        upper.extend(std::iter::repeat_n(1.0, nm));
        collocation::Bounds { lower, upper }
    }

    /// Excitations in [0, 1] (paper Eq. 32).
    pub fn excitation_bounds(&self) -> collocation::Bounds {
        collocation::Bounds::uniform(self.n_muscles(), 0.0, 1.0)
    }
}

impl<S: Skeleton, C: ContactModel> GaitModel<S, HillMuscle, LinearPath, C> {
    /// The model with some of its Hill muscles' parameters changed, on both legs (a weaker
    /// muscle, a more compliant tendon, ...; [`MuscleOverride`]). Applied in order on top of
    /// the overrides already applied (a later value for the same muscle and parameter wins);
    /// every changed muscle is validated, so a bad value is an error naming the muscle and
    /// the field. The effective set is recorded ([`GaitModel::muscle_overrides`]).
    pub fn with_muscle_overrides(
        mut self,
        overrides: &[MuscleOverride],
    ) -> Result<Self, ModelError> {
        MuscleOverride::apply_all(overrides, &mut self.leg_muscles)?;
        self.muscle_overrides =
            MuscleOverride::effective(&[self.muscle_overrides.as_slice(), overrides].concat());
        Ok(self)
    }
}

impl<M: Muscle, P: MusclePath> GaitModel<SevenSegment, M, P, SoleContact> {
    /// The model with some of its sole's contact parameters changed, on both feet
    /// ([`FootOverride`], `sole.*`), applied in order on top of those already applied; the
    /// changed sole is validated, so a bad value is an error naming the override and the
    /// field. The paper's foot has no MTP joint: an `mtp.*` override is an error. The
    /// effective set is recorded ([`GaitModel::foot_overrides`]).
    pub fn with_foot_overrides(mut self, overrides: &[FootOverride]) -> Result<Self, ModelError> {
        for o in overrides {
            if o.param.is_mtp() {
                return Err(o.error(
                    "the paper's foot has no MTP joint (the foot with toes has one: --foot toes)",
                ));
            }
            self.contact = o.apply_to_sole(self.contact.params())?;
        }
        self.record_foot_overrides(overrides)?;
        Ok(self)
    }
}

impl<M: Muscle, P: MusclePath>
    GaitModel<lowlimb_dyn::FootWithToes, M, P, contact::SplitContact<SoleContact>>
{
    /// The model with some of its feet's parameters changed, on both feet ([`FootOverride`]:
    /// the sole's contact law, `sole.*`, and the MTP joint's passive moment, `mtp.*`),
    /// applied in order on top of those already applied; every change is validated, so a bad
    /// value is an error naming the override and the field. The effective set is recorded
    /// ([`GaitModel::foot_overrides`]).
    pub fn with_foot_overrides(mut self, overrides: &[FootOverride]) -> Result<Self, ModelError> {
        for o in overrides {
            if o.param.is_mtp() {
                let mut t = self.skeleton.toes().clone();
                o.param.set_toes(&mut t, o.value);
                self.skeleton = lowlimb_dyn::FootWithToes::new(self.skeleton.base().clone(), t)
                    .map_err(|e| o.error(e))?;
            } else {
                let sole = o.apply_to_sole(self.contact.inner().params())?;
                self.contact = split_sole(&self.skeleton, sole)?;
            }
        }
        self.record_foot_overrides(overrides)?;
        Ok(self)
    }
}

impl<S: Skeleton + PassiveJoints, M: Muscle, P: MusclePath, C: ContactModel> GaitModel<S, M, P, C> {
    /// The model with some of its passive joint parameters changed, on the hip, knee and
    /// ankle of both legs ([`JointOverride`], `joints.*`; the MTP joint's of the foot with toes
    /// are `mtp.*` of [`FootOverride`]), applied in order on top of those already applied; the
    /// changed parameters are validated, so a bad value is an error naming the override and
    /// the field. The effective set is recorded ([`GaitModel::joint_overrides`]).
    pub fn with_joint_overrides(mut self, overrides: &[JointOverride]) -> Result<Self, ModelError> {
        let p = JointOverride::apply_all(overrides, self.skeleton.passive_joints())?;
        self.skeleton = self.skeleton.with_passive_joints(p)?;
        self.joint_overrides =
            JointOverride::effective(&[self.joint_overrides.as_slice(), overrides].concat());
        Ok(self)
    }
}

/// Normalised fibre length bounds (units of `L_ceopt`).
const FIBER_LENGTH_BOUNDS: (f64, f64) = (0.1, 2.5);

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
