//! # lowlimb-dyn: the planar 7-segment lower-limb skeleton
//!
//! The skeleton of the paper (Wang et al., section 2.2, Eq. 5-17 and 22, Appendix A; Table 1):
//! trunk, two thighs, two shanks and two feet in the sagittal plane, 9 generalised coordinates,
//! and the Lagrangian equations of motion
//!
//! ```text
//! D(q) q'' + C(q, q') q' + G(q) = Q        (paper Eq. 17 / 22)
//! ```
//!
//! with `Q` the generalised forces of muscles, contact and passive joint structures.
//!
//! * [`Skeleton`]: the trait a skeleton model implements (mass matrix, velocity-product and
//!   gravity terms, kinematics of any body-fixed point with its Jacobian, passive joint moments,
//!   energies).
//! * [`SevenSegment`]: the paper's model with [`BodyParams::paper_default`] (70 kg).
//!
//! ## Coordinates and signs
//! `q = [hip_x, hip_y, trunk_angle, hip_flexion_r, knee_flexion_r, ankle_dorsiflexion_r,
//! hip_flexion_l, knee_flexion_l, ankle_dorsiflexion_l]` ([`COORDINATE_NAMES`]):
//! * `hip_x`, `hip_y` (m): the hip joint in the world, `x` forward (walking direction), `y` up,
//!   ground at `y = 0` for the contact model.
//! * `trunk_angle` (rad): absolute, counter-clockwise positive = leaning **backward**; 0 upright.
//! * Joint angles (rad) are the clinical angles: hip flexion +, knee flexion +, ankle
//!   dorsiflexion +; all zero is upright standing with the feet flat. Absolute segment angles
//!   (counter-clockwise) follow as thigh = trunk + hip, shank = thigh - knee, foot = shank + ankle.
//!   This differs from the paper's Appendix, which uses absolute segment angles from the vertical
//!   and the top of the trunk as reference point; the dynamics are the same (docs/model.md).
//!
//! Because the joint coordinates are relative joint angles, a joint moment `M` (N m) about joint
//! `j` is simply the generalised force `Q_j = M`.
//!
//! ## Exact derivatives
//! Every method is generic over [`Scalar`] (f64 or a `num-dual` number).
//!
//! ```
//! use lowlimb_dyn::{SevenSegment, Skeleton, BodyParams};
//! let model = SevenSegment::paper_default();
//! assert!((model.total_mass_kg() - 70.0).abs() < 1e-9);
//! let q = model.standing_pose();
//! let mut tau = vec![0.0; 9];
//! model.bias_forces(&q, &[0.0; 9], &mut tau); // gravity only: G(q)
//! assert!((tau[1] - 70.0 * 9.81).abs() < 1e-9); // vertical generalised force = body weight
//! ```

mod error;
mod kinematics;
mod params;
mod permuted;
mod toes;

pub use error::SkeletonError;
pub use kinematics::{BodyState, BodyVelocity, PointKinematics};
pub use params::{table1, winter, BodyParams, PassiveJointParams, SegmentParams, SoleGeometry};
pub use permuted::Permuted;
pub use toes::{FootWithToes, ToeParams, TOES_BODY_NAMES, TOES_COORDINATE_NAMES, TOES_N_DOF};

use num_dual::DualNum;

/// The scalar type all physics is written over: `f64` or any `num-dual` dual number.
pub trait Scalar: DualNum<Primitive = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + Copy> Scalar for T {}

/// Number of generalised coordinates of [`SevenSegment`].
pub const N_DOF: usize = 9;

/// Names of the generalised coordinates of [`SevenSegment`], in order.
pub const COORDINATE_NAMES: [&str; N_DOF] = [
    "hip_x",
    "hip_y",
    "trunk_angle",
    "hip_flexion_r",
    "knee_flexion_r",
    "ankle_dorsiflexion_r",
    "hip_flexion_l",
    "knee_flexion_l",
    "ankle_dorsiflexion_l",
];

/// Bodies of [`SevenSegment`], usable as indices into [`Skeleton::body_states`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Body {
    /// Head-arms-trunk.
    Trunk = 0,
    /// Right thigh.
    ThighR = 1,
    /// Right shank.
    ShankR = 2,
    /// Right foot.
    FootR = 3,
    /// Left thigh.
    ThighL = 4,
    /// Left shank.
    ShankL = 5,
    /// Left foot.
    FootL = 6,
}

/// Names of the bodies, in [`Body`] order.
pub const BODY_NAMES: [&str; 7] = [
    "trunk", "thigh_r", "shank_r", "foot_r", "thigh_l", "shank_l", "foot_l",
];

/// Standard gravity (m/s^2), Earth.
pub const EARTH_GRAVITY: f64 = 9.81;
/// Lunar surface gravity (m/s^2), as used by the paper's low-gravity case.
pub const MOON_GRAVITY: f64 = 1.62;
/// Martian surface gravity (m/s^2).
pub const MARS_GRAVITY: f64 = 3.71;

/// One leg of a skeleton, as the composition of a gait model needs to know it: which
/// generalised coordinates are its hip flexion, knee flexion and ankle dorsiflexion (the angles
/// the muscle paths of Eq. 1 read, in that order), its further joints (e.g. a toe joint), and
/// which bodies carry its ground contact. Legs are listed right first; the left-right mirror of
/// a gait swaps the coordinates of the legs in this order.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Leg {
    /// Side suffix used in names (`"r"`, `"l"`).
    pub side: String,
    /// Hip flexion coordinate (rad, flexion positive).
    pub hip: usize,
    /// Knee flexion coordinate (rad, flexion positive).
    pub knee: usize,
    /// Ankle dorsiflexion coordinate (rad, dorsiflexion positive).
    pub ankle: usize,
    /// Further joint coordinates of the leg, mirrored with the other leg's in this order.
    pub other_joints: Vec<usize>,
    /// Bodies (indices of [`Skeleton::body_names`]) that touch the ground.
    pub contact_bodies: Vec<usize>,
}

impl Leg {
    /// All joint coordinates of the leg: hip, knee, ankle, then the others.
    pub fn joints(&self) -> Vec<usize> {
        let mut j = vec![self.hip, self.knee, self.ankle];
        j.extend(&self.other_joints);
        j
    }
}

/// A planar multibody skeleton in minimal coordinates.
///
/// Required methods compute the kinematics of every body and the inertial data; the equations of
/// motion are provided from them (paper Eq. 9-17): `D = sum_b m_b J_b^T J_b + I_b a_b^T a_b`,
/// `C q' + G = sum_b J_b^T m_b (J_b' q' + g e_y)` with `J_b` the CM Jacobian and `a_b` the
/// angle row of body `b`.
pub trait Skeleton: Send + Sync {
    /// Number of generalised coordinates.
    fn n_dof(&self) -> usize;
    /// Names of the generalised coordinates.
    fn coordinate_names(&self) -> Vec<String>;
    /// Names of the bodies.
    fn body_names(&self) -> Vec<String>;
    /// Gravitational acceleration (m/s^2, acting along -y).
    fn gravity_m_s2(&self) -> f64;
    /// The same skeleton under gravity `gravity_m_s2` (m/s^2, finite and >= 0), if it can make
    /// one; default `None`. A prediction uses it to start from the optimum at another gravity
    /// (`gaitpred`'s gravity continuation); without it that prediction starts from its
    /// built-in guess directly.
    fn at_gravity(&self, gravity_m_s2: f64) -> Option<Self>
    where
        Self: Sized,
    {
        let _ = gravity_m_s2;
        None
    }
    /// Mass (kg), CM in the body frame (m) and moment of inertia about the CM (kg m^2) of body `b`.
    fn body_inertia(&self, b: usize) -> (f64, [f64; 2], f64);
    /// Kinematic state of every body at `(q, q')`.
    fn body_states<D: Scalar>(&self, q: &[D], qd: &[D]) -> Vec<BodyState<D>>;
    /// [`Skeleton::body_states`] without the Jacobian rows (their vectors, and the angle rows
    /// `angle_jacobian`, may be empty):
    /// positions, velocities `J q'` and velocity-product accelerations `J' q'` only. A
    /// skeleton can override it to skip the Jacobians, which is what makes
    /// [`Skeleton::virtual_power`] cheap. Default: [`Skeleton::body_states`].
    fn body_motion<D: Scalar>(&self, q: &[D], qd: &[D]) -> Vec<BodyState<D>> {
        self.body_states(q, qd)
    }
    /// The bodies' velocities for the rates `rates` at the configuration of `motion` (the
    /// [`Skeleton::body_motion`] at `q`, for any rates): the velocities of
    /// `body_motion(q, rates)`, which is the default. A skeleton can override it to reuse
    /// `motion`'s angles and offsets, since velocities are linear in the rates; that is what
    /// makes [`Skeleton::virtual_power`] cheap.
    fn body_velocities<D: Scalar>(
        &self,
        motion: &[BodyState<D>],
        q: &[D],
        rates: &[D],
    ) -> Vec<BodyVelocity<D>> {
        let _ = motion;
        self.body_motion(q, rates)
            .iter()
            .map(BodyState::velocity)
            .collect()
    }
    /// [`Skeleton::body_motion_of`] body `b` at `(q, qd)` with, from the same chain, the body's
    /// velocity for the rates `rates` (what a contact force's virtual power needs). Default: two
    /// [`Skeleton::body_motion_of`] calls.
    fn body_motion_and_velocity_of<D: Scalar>(
        &self,
        b: usize,
        q: &[D],
        qd: &[D],
        rates: &[D],
    ) -> (BodyState<D>, BodyVelocity<D>) {
        (
            self.body_motion_of(b, q, qd),
            self.body_motion_of(b, q, rates).velocity(),
        )
    }
    /// [`Skeleton::body_motion`] of body `b` alone. A skeleton can override it to compute only
    /// the chain from the root to `b`, which is what makes the second derivatives of a foot's
    /// contact forces cheap. Default: the whole [`Skeleton::body_motion`]'s entry `b`.
    fn body_motion_of<D: Scalar>(&self, b: usize, q: &[D], qd: &[D]) -> BodyState<D> {
        self.body_motion(q, qd).swap_remove(b)
    }
    /// Passive joint moments as generalised forces (N m), added to `out`.
    fn add_passive_forces<D: Scalar>(&self, q: &[D], qd: &[D], out: &mut [D]);
    /// The legs, right first ([`Leg`]).
    fn legs(&self) -> Vec<Leg>;
    /// A generous box of each coordinate and of its rate, `[(q_min, q_max), (v_min, v_max)]`
    /// (m or rad, m/s or rad/s), for optimisers: wide enough not to be active in walking or
    /// running, narrow enough to keep the model where it is meaningful.
    fn coordinate_bounds(&self) -> Vec<[(f64, f64); 2]>;
    /// Coordinates that translate the whole skeleton rigidly in the plane, in the order
    /// `[horizontal (forward, m), vertical (up, m)]` of the root. Nothing in the equations of
    /// motion depends on them or their rates except linearly through gravity and applied
    /// forces, so their second derivatives vanish, which an optimiser can exploit; a gait
    /// prediction shifts the horizontal one by a step length between the half cycles, and
    /// needs it declared. Default: none declared.
    fn root_translations(&self) -> Vec<usize> {
        Vec::new()
    }

    /// Total mass (kg).
    fn total_mass_kg(&self) -> f64 {
        (0..self.body_names().len())
            .map(|b| self.body_inertia(b).0)
            .sum()
    }

    /// Mass matrix `D(q)` (paper Eq. 9-10), row-major `n x n`, into `out`.
    fn mass_matrix<D: Scalar>(&self, q: &[D], out: &mut [D]) {
        let n = self.n_dof();
        let zero = vec![D::from(0.0); n];
        for o in out.iter_mut() {
            *o = D::from(0.0);
        }
        for (b, st) in self.body_states(q, &zero).iter().enumerate() {
            let (m, com, inertia) = self.body_inertia(b);
            let p = st.point(com);
            for i in 0..n {
                let (jxi, jyi) = (p.jacobian[0][i], p.jacobian[1][i]);
                let ai = st.angle_jacobian[i];
                for j in 0..n {
                    out[i * n + j] += (jxi * p.jacobian[0][j] + jyi * p.jacobian[1][j]) * m
                        + D::from(inertia * ai * st.angle_jacobian[j]);
                }
            }
        }
    }

    /// The mass matrix times a vector, `D(q) x` (paper Eq. 9-10), without forming `D`:
    /// `sum_b m_b J_b^T (J_b x) + I_b a_b (a_b . x)` over the bodies' centre-of-mass Jacobians
    /// `J_b` and angle rows `a_b`. It is the derivative of the virtual power in `q''`, which is
    /// what second derivatives of the equations of motion in `(q'', q)` need.
    fn mass_matrix_times<D: Scalar>(&self, q: &[D], x: &[D]) -> Vec<D> {
        let n = self.n_dof();
        let zero = vec![D::from(0.0); n];
        let mut out = vec![D::from(0.0); n];
        for (b, st) in self.body_states(q, &zero).iter().enumerate() {
            let (m, com, inertia) = self.body_inertia(b);
            let p = st.point(com);
            let (mut vx, mut vy, mut w) = (D::from(0.0), D::from(0.0), D::from(0.0));
            for (k, &xk) in x.iter().enumerate().take(n) {
                vx += p.jacobian[0][k] * xk;
                vy += p.jacobian[1][k] * xk;
                w += xk * st.angle_jacobian[k];
            }
            let (vx, vy, w) = (vx * m, vy * m, w * inertia);
            for (i, o) in out.iter_mut().enumerate() {
                *o += p.jacobian[0][i] * vx + p.jacobian[1][i] * vy + w * st.angle_jacobian[i];
            }
        }
        out
    }

    /// Velocity-product and gravity terms `C(q, q') q' + G(q)` (paper Eq. 15-17), into `out`.
    fn bias_forces<D: Scalar>(&self, q: &[D], qd: &[D], out: &mut [D]) {
        let g = self.gravity_m_s2();
        for o in out.iter_mut() {
            *o = D::from(0.0);
        }
        for (b, st) in self.body_states(q, qd).iter().enumerate() {
            let (m, com, _) = self.body_inertia(b);
            let p = st.point(com);
            let fx = p.bias_acceleration[0] * m;
            let fy = (p.bias_acceleration[1] + g) * m;
            for (o, (jx, jy)) in out.iter_mut().zip(p.jacobian[0].iter().zip(&p.jacobian[1])) {
                *o += *jx * fx + *jy * fy;
            }
        }
    }

    /// Residual of the equations of motion, `D q'' + C q' + G - Q_passive - applied` (N or N m),
    /// into `out`; `applied` are the other generalised forces (muscles, contact).
    fn dynamics_residual<D: Scalar>(
        &self,
        q: &[D],
        qd: &[D],
        qdd: &[D],
        applied: &[D],
        out: &mut [D],
    ) {
        let states = self.body_states(q, qd);
        self.dynamics_residual_with_states(&states, q, qd, qdd, applied, out)
    }

    /// [`Skeleton::dynamics_residual`] with the body states of `(q, q')` already computed (so
    /// that a caller who also needs them, e.g. for contact forces, computes them once).
    fn dynamics_residual_with_states<D: Scalar>(
        &self,
        states: &[BodyState<D>],
        q: &[D],
        qd: &[D],
        qdd: &[D],
        applied: &[D],
        out: &mut [D],
    ) {
        // One kinematics pass: per body, the CM acceleration J q'' + J'q' and the angular
        // acceleration a q'' give `sum_b J_b^T m_b (acc_b + g e_y) + a_b^T I_b (a_b q'')`,
        // which is `D q'' + C q' + G` (Eq. 17) without forming D.
        let g = self.gravity_m_s2();
        for o in out.iter_mut() {
            *o = D::from(0.0);
        }
        for (b, st) in states.iter().enumerate() {
            let (m, com, inertia) = self.body_inertia(b);
            let p = st.point(com);
            let mut ax = p.bias_acceleration[0];
            let mut ay = p.bias_acceleration[1] + g;
            let mut alpha = D::from(0.0);
            for (k, &a) in qdd.iter().enumerate() {
                ax += p.jacobian[0][k] * a;
                ay += p.jacobian[1][k] * a;
                alpha += a * st.angle_jacobian[k];
            }
            let (fx, fy, torque) = (ax * m, ay * m, alpha * inertia);
            for (i, o) in out.iter_mut().enumerate() {
                *o += p.jacobian[0][i] * fx + p.jacobian[1][i] * fy + torque * st.angle_jacobian[i];
            }
        }
        let mut passive = vec![D::from(0.0); self.n_dof()];
        self.add_passive_forces(q, qd, &mut passive);
        for ((o, p), f) in out.iter_mut().zip(&passive).zip(applied) {
            *o -= *p + *f;
        }
    }

    /// Virtual power of the equations of motion, `dq^T (D q'' + C q' + G - Q_passive)` (W), for
    /// a virtual velocity `dq` (Jourdain's principle: the residual of
    /// [`Skeleton::dynamics_residual`] with no applied forces, contracted with `dq`). Computed
    /// without Jacobians or the mass matrix, from the motion at `(q, q')` and the velocities the
    /// same kinematics give for `q''` and `dq` (velocities are linear in the rates):
    /// `sum_b m_b (J_b'q' + J_b q'' + g e_y) . J_b dq + I_b (a_b q'') (a_b dq) - Q_passive . dq`.
    /// With `dq` = the multipliers of the equations of motion, this is their share of the
    /// Lagrangian, whose second derivatives an optimiser needs.
    fn virtual_power<D: Scalar>(&self, q: &[D], qd: &[D], qdd: &[D], dq: &[D]) -> D {
        let real = self.body_motion(q, qd);
        let accel = self.body_velocities(&real, q, qdd);
        let virt = self.body_velocities(&real, q, dq);
        self.virtual_power_with(&real, &accel, &virt, q, qd, dq)
    }

    /// [`Skeleton::virtual_power`] from the body motion at `(q, q')` (`real`) and the bodies'
    /// velocities for `q''` (`accel`) and `dq` (`virt`) at that `q`
    /// ([`Skeleton::body_velocities`]), computed by the caller (who may need them for applied
    /// forces too).
    fn virtual_power_with<D: Scalar>(
        &self,
        real: &[BodyState<D>],
        accel: &[BodyVelocity<D>],
        virt: &[BodyVelocity<D>],
        q: &[D],
        qd: &[D],
        dq: &[D],
    ) -> D {
        let g = self.gravity_m_s2();
        let mut p = D::from(0.0);
        for b in 0..real.len() {
            let (m, com, inertia) = self.body_inertia(b);
            // one `q`: the three motions share the centre of mass's offset
            let off = real[b].offset(com);
            let r = real[b].bias_acceleration_at(off);
            let a = accel[b].at(off);
            let v = virt[b].at(off);
            let ax = r[0] + a[0];
            let ay = r[1] + a[1] + g;
            p += (ax * v[0] + ay * v[1]) * m + accel[b].angular * virt[b].angular * inertia;
        }
        let mut passive = vec![D::from(0.0); self.n_dof()];
        self.add_passive_forces(q, qd, &mut passive);
        for (f, d) in passive.iter().zip(dq) {
            p -= *f * *d;
        }
        p
    }

    /// Accelerations `q'' = D^-1 (Q_passive + applied - C q' - G)` in f64 (Cholesky of `D`).
    fn forward_dynamics(
        &self,
        q: &[f64],
        qd: &[f64],
        applied: &[f64],
    ) -> Result<Vec<f64>, SkeletonError> {
        let n = self.n_dof();
        for (field, v) in [("q", q), ("qd", qd), ("applied", applied)] {
            if v.len() != n {
                return Err(SkeletonError::Dimension {
                    field,
                    expected: n,
                    got: v.len(),
                });
            }
        }
        let mut m = vec![0.0; n * n];
        self.mass_matrix(q, &mut m);
        let mut rhs = vec![0.0; n];
        self.bias_forces(q, qd, &mut rhs);
        let mut passive = vec![0.0; n];
        self.add_passive_forces(q, qd, &mut passive);
        let b =
            nalgebra::DVector::from_iterator(n, (0..n).map(|i| passive[i] + applied[i] - rhs[i]));
        let chol = nalgebra::DMatrix::from_row_slice(n, n, &m)
            .cholesky()
            .ok_or(SkeletonError::Singular)?;
        let x = chol.solve(&b);
        if x.iter().any(|v| !v.is_finite()) {
            return Err(SkeletonError::Singular);
        }
        Ok(x.iter().copied().collect())
    }

    /// Kinetic energy `1/2 sum_b (m_b |v_b|^2 + I_b w_b^2)` (J), paper Eq. 9-10.
    fn kinetic_energy<D: Scalar>(&self, q: &[D], qd: &[D]) -> D {
        let mut k = D::from(0.0);
        for (b, st) in self.body_states(q, qd).iter().enumerate() {
            let (m, com, inertia) = self.body_inertia(b);
            let v = st.point(com).velocity;
            k += (v[0] * v[0] + v[1] * v[1]) * (0.5 * m)
                + st.angular_velocity * st.angular_velocity * (0.5 * inertia);
        }
        k
    }

    /// Gravitational potential energy `sum_b m_b g y_b` (J), paper Eq. 11-12.
    fn potential_energy<D: Scalar>(&self, q: &[D]) -> D {
        let zero = vec![D::from(0.0); self.n_dof()];
        let g = self.gravity_m_s2();
        let mut v = D::from(0.0);
        for (b, st) in self.body_states(q, &zero).iter().enumerate() {
            let (m, com, _) = self.body_inertia(b);
            v += st.point(com).position[1] * (m * g);
        }
        v
    }
}

/// The paper's 7-segment model.
#[derive(Debug, Clone, PartialEq)]
pub struct SevenSegment {
    body: BodyParams,
    passive: PassiveJointParams,
    gravity: f64,
}

impl SevenSegment {
    /// Builds a model; every parameter is validated, gravity (m/s^2) must be finite and >= 0.
    pub fn new(
        body: BodyParams,
        passive: PassiveJointParams,
        gravity_m_s2: f64,
    ) -> Result<Self, SkeletonError> {
        body.validate()?;
        passive.validate()?;
        error::non_negative("gravity_m_s2", gravity_m_s2)?;
        Ok(Self {
            body,
            passive,
            gravity: gravity_m_s2,
        })
    }

    /// The built-in default: [`BodyParams::paper_default`] (70 kg), default passive joints,
    /// Earth gravity.
    pub fn paper_default() -> Self {
        Self::new(
            BodyParams::paper_default(),
            PassiveJointParams::default(),
            EARTH_GRAVITY,
        )
        .expect("built-in data are valid")
    }

    /// The same model at another gravity (m/s^2, finite and >= 0).
    pub fn with_gravity(mut self, gravity_m_s2: f64) -> Result<Self, SkeletonError> {
        error::non_negative("gravity_m_s2", gravity_m_s2)?;
        self.gravity = gravity_m_s2;
        Ok(self)
    }

    /// The same model with other passive joint parameters.
    pub fn with_passive(mut self, passive: PassiveJointParams) -> Result<Self, SkeletonError> {
        passive.validate()?;
        self.passive = passive;
        Ok(self)
    }

    /// Body parameters.
    pub fn body(&self) -> &BodyParams {
        &self.body
    }

    /// The segment of body `b` ([`BODY_NAMES`] order: trunk, then thigh, shank and foot of the
    /// right leg and of the left).
    pub fn segment(&self, b: usize) -> &SegmentParams {
        match b {
            0 => &self.body.trunk,
            1 | 4 => &self.body.thigh,
            2 | 5 => &self.body.shank,
            _ => &self.body.foot,
        }
    }

    /// Passive joint parameters.
    pub fn passive(&self) -> &PassiveJointParams {
        &self.passive
    }

    /// Standing posture: all angles zero, feet flat with the soles at `y = 0`.
    pub fn standing_pose(&self) -> Vec<f64> {
        let mut q = vec![0.0; N_DOF];
        q[1] = self.body.standing_hip_height_m();
        q
    }

    /// Passive moment of one joint (N m) for angle `phi` (rad), rate `phid` (rad/s), range `r`.
    pub(crate) fn joint_moment<D: Scalar>(&self, phi: D, phid: D, r: [f64; 2]) -> D {
        let p = &self.passive;
        let mut m = -(phi * p.stiffness_nm_per_rad) - phid * p.damping_nms_per_rad;
        let k2 = p.limit_stiffness_nm_per_rad2;
        if phi.re() < r[0] {
            let d = -phi + r[0];
            m += d * d * k2;
        } else if phi.re() > r[1] {
            let d = phi - r[1];
            m -= d * d * k2;
        }
        m
    }
}

pub(crate) fn fixed_origin<D: Scalar>(q: &[D], qd: &[D], jacobian: bool) -> PointKinematics<D> {
    let n = if jacobian { q.len() } else { 0 };
    let mut jx = vec![D::from(0.0); n];
    let mut jy = vec![D::from(0.0); n];
    if jacobian {
        jx[0] = D::from(1.0);
        jy[1] = D::from(1.0);
    }
    PointKinematics {
        position: [q[0], q[1]],
        velocity: [qd[0], qd[1]],
        jacobian: [jx, jy],
        bias_acceleration: [D::from(0.0), D::from(0.0)],
    }
}

pub(crate) fn body<D: Scalar>(
    origin: PointKinematics<D>,
    coeffs: &[(usize, f64)],
    q: &[D],
    qd: &[D],
) -> BodyState<D> {
    // Without Jacobian rows (`Skeleton::body_motion`) the angle row is left empty too.
    let mut a = if origin.jacobian[0].is_empty() {
        Vec::new()
    } else {
        vec![0.0; q.len()]
    };
    let mut angle = D::from(0.0);
    let mut rate = D::from(0.0);
    for &(i, c) in coeffs {
        if let Some(ai) = a.get_mut(i) {
            *ai = c;
        }
        angle += q[i] * c;
        rate += qd[i] * c;
    }
    BodyState::new(origin, angle, rate, a)
}

impl Skeleton for SevenSegment {
    fn n_dof(&self) -> usize {
        N_DOF
    }
    fn coordinate_names(&self) -> Vec<String> {
        COORDINATE_NAMES.iter().map(|s| s.to_string()).collect()
    }
    fn body_names(&self) -> Vec<String> {
        BODY_NAMES.iter().map(|s| s.to_string()).collect()
    }
    fn gravity_m_s2(&self) -> f64 {
        self.gravity
    }
    fn at_gravity(&self, gravity_m_s2: f64) -> Option<Self> {
        self.clone().with_gravity(gravity_m_s2).ok()
    }

    fn body_inertia(&self, b: usize) -> (f64, [f64; 2], f64) {
        let s = self.segment(b);
        (s.mass_kg, s.com_m, s.inertia_kg_m2)
    }

    /// Chain of Appendix A (Eq. A-1...A-3) in relative joint coordinates: thigh origin at the hip,
    /// knee at `(0, -L_thigh)` in the thigh frame, ankle at `(0, -L_shank)` in the shank frame.
    fn body_states<D: Scalar>(&self, q: &[D], qd: &[D]) -> Vec<BodyState<D>> {
        self.chain(q, qd, true)
    }

    fn body_motion<D: Scalar>(&self, q: &[D], qd: &[D]) -> Vec<BodyState<D>> {
        self.chain(q, qd, false)
    }

    /// The chain of [`Skeleton::body_states`] for velocities only, on `motion`'s offsets.
    fn body_velocities<D: Scalar>(
        &self,
        motion: &[BodyState<D>],
        _q: &[D],
        rates: &[D],
    ) -> Vec<BodyVelocity<D>> {
        let hip = [rates[0], rates[1]];
        let mut out = Vec::with_capacity(7);
        out.push(trunk_velocity(rates));
        for side in 0..2 {
            let o = 3 + 3 * side;
            let leg = &motion[1 + 3 * side..4 + 3 * side];
            out.extend(leg_velocities(
                &self.body,
                leg,
                hip,
                rates,
                [o, o + 1, o + 2],
            ));
        }
        out
    }

    /// The trunk, or the leg chain up to body `b` only.
    fn body_motion_of<D: Scalar>(&self, b: usize, q: &[D], qd: &[D]) -> BodyState<D> {
        let hip = fixed_origin(q, qd, false);
        if b == 0 {
            return body(hip, &[(2, 1.0)], q, qd);
        }
        let o = 3 + 3 * ((b - 1) / 3);
        let [thigh, shank, foot] = leg_chain(&self.body, &hip, [o, o + 1, o + 2], q, qd);
        match (b - 1) % 3 {
            0 => thigh,
            1 => shank,
            _ => foot,
        }
    }

    /// The leg chain up to body `b` once, its velocities for `rates` on its offsets.
    fn body_motion_and_velocity_of<D: Scalar>(
        &self,
        b: usize,
        q: &[D],
        qd: &[D],
        rates: &[D],
    ) -> (BodyState<D>, BodyVelocity<D>) {
        if b == 0 {
            return trunk_motion_and_velocity(q, qd, rates);
        }
        let o = 3 + 3 * ((b - 1) / 3);
        let ([thigh, shank, foot], v) =
            leg_motion_and_velocities(&self.body, [o, o + 1, o + 2], q, qd, rates);
        match (b - 1) % 3 {
            0 => (thigh, v[0]),
            1 => (shank, v[1]),
            _ => (foot, v[2]),
        }
    }

    fn legs(&self) -> Vec<Leg> {
        [("r", 3, Body::FootR), ("l", 6, Body::FootL)]
            .into_iter()
            .map(|(side, o, foot)| Leg {
                side: side.into(),
                hip: o,
                knee: o + 1,
                ankle: o + 2,
                other_joints: Vec::new(),
                contact_bodies: vec![foot as usize],
            })
            .collect()
    }

    /// hip_x -5..10 m, hip_y 0.5..1.5 m, trunk +-0.8 rad, hip -1..1.6 rad, knee -0.2..2.4 rad,
    /// ankle +-1.2 rad; rates: hip -2..8 m/s forward, +-3 m/s vertical, trunk +-10 rad/s,
    /// joints +-30 rad/s.
    fn coordinate_bounds(&self) -> Vec<[(f64, f64); 2]> {
        let mut b = vec![
            [(-5.0, 10.0), (-2.0, 8.0)],
            [(0.5, 1.5), (-3.0, 3.0)],
            [(-0.8, 0.8), (-10.0, 10.0)],
        ];
        for _ in 0..2 {
            b.push([(-1.0, 1.6), (-30.0, 30.0)]);
            b.push([(-0.2, 2.4), (-30.0, 30.0)]);
            b.push([(-1.2, 1.2), (-30.0, 30.0)]);
        }
        b
    }

    fn root_translations(&self) -> Vec<usize> {
        vec![0, 1]
    }

    fn add_passive_forces<D: Scalar>(&self, q: &[D], qd: &[D], out: &mut [D]) {
        let p = &self.passive;
        for side in 0..2 {
            let o = 3 + 3 * side;
            out[o] += self.joint_moment(q[o], qd[o], p.hip_range_rad);
            out[o + 1] += self.joint_moment(q[o + 1], qd[o + 1], p.knee_range_rad);
            out[o + 2] += self.joint_moment(q[o + 2], qd[o + 2], p.ankle_range_rad);
        }
    }
}

impl SevenSegment {
    /// The body states, with or without the Jacobian rows.
    fn chain<D: Scalar>(&self, q: &[D], qd: &[D], jacobian: bool) -> Vec<BodyState<D>> {
        let hip = fixed_origin(q, qd, jacobian);
        let trunk = body(hip.clone(), &[(2, 1.0)], q, qd);
        let mut out = Vec::with_capacity(7);
        out.push(trunk);
        for side in 0..2 {
            let o = 3 + 3 * side;
            out.extend(leg_chain(&self.body, &hip, [o, o + 1, o + 2], q, qd));
        }
        out
    }
}

/// Thigh, shank and foot of one leg (Appendix A, Eq. A-1...A-3, relative joint coordinates):
/// thigh origin at the hip, knee at `(0, -L_thigh)` in the thigh frame, ankle at
/// `(0, -L_shank)` in the shank frame; `[hip, knee, ankle]` are the leg's coordinates and
/// coordinate 2 the trunk angle.
pub(crate) fn leg_chain<D: Scalar>(
    b: &BodyParams,
    hip: &PointKinematics<D>,
    [ih, ik, ia]: [usize; 3],
    q: &[D],
    qd: &[D],
) -> [BodyState<D>; 3] {
    let thigh = body(hip.clone(), &[(2, 1.0), (ih, 1.0)], q, qd);
    let knee = thigh.point([0.0, -b.thigh.length_m]);
    let shank = body(knee, &[(2, 1.0), (ih, 1.0), (ik, -1.0)], q, qd);
    let ankle = shank.point([0.0, -b.shank.length_m]);
    let foot = body(ankle, &[(2, 1.0), (ih, 1.0), (ik, -1.0), (ia, 1.0)], q, qd);
    [thigh, shank, foot]
}

/// [`leg_chain`] from the hip at `(q, qd)` and, on its offsets, the bodies' velocities for the
/// rates `rates` ([`leg_velocities`], the hip moving with `rates[0..2]`): what
/// [`Skeleton::body_motion_and_velocity_of`] needs for a leg body.
pub(crate) fn leg_motion_and_velocities<D: Scalar>(
    b: &BodyParams,
    coords: [usize; 3],
    q: &[D],
    qd: &[D],
    rates: &[D],
) -> ([BodyState<D>; 3], [BodyVelocity<D>; 3]) {
    let hip = fixed_origin(q, qd, false);
    let leg = leg_chain(b, &hip, coords, q, qd);
    let v = leg_velocities(b, &leg, [rates[0], rates[1]], rates, coords);
    (leg, v)
}

/// The trunk's motion (origin at the hip, angle coordinate 2) at `(q, qd)` and its velocity for
/// the rates `rates`.
pub(crate) fn trunk_motion_and_velocity<D: Scalar>(
    q: &[D],
    qd: &[D],
    rates: &[D],
) -> (BodyState<D>, BodyVelocity<D>) {
    (
        body(fixed_origin(q, qd, false), &[(2, 1.0)], q, qd),
        trunk_velocity(rates),
    )
}

/// The trunk's velocity for the rates `rates`: origin at the hip (coordinates 0 and 1), angle
/// coordinate 2.
pub(crate) fn trunk_velocity<D: Scalar>(rates: &[D]) -> BodyVelocity<D> {
    BodyVelocity {
        origin: [rates[0], rates[1]],
        angular: rates[2],
    }
}

/// The velocities of [`leg_chain`]'s bodies for the rates `r`, on the offsets of that chain's
/// bodies `leg` (thigh, shank, foot) at the same configuration; `hip` is the hip's velocity.
/// The angular velocities sum the rates in the order [`body`] does, so they are the same to
/// the bit as a chain computed with these rates.
pub(crate) fn leg_velocities<D: Scalar>(
    b: &BodyParams,
    leg: &[BodyState<D>],
    hip: [D; 2],
    r: &[D],
    [ih, ik, ia]: [usize; 3],
) -> [BodyVelocity<D>; 3] {
    let zero = D::from(0.0);
    let thigh = BodyVelocity {
        origin: hip,
        angular: zero + r[2] * 1.0 + r[ih] * 1.0,
    };
    let shank = BodyVelocity {
        origin: thigh.at(leg[0].offset([0.0, -b.thigh.length_m])),
        angular: zero + r[2] * 1.0 + r[ih] * 1.0 + r[ik] * -1.0,
    };
    let foot = BodyVelocity {
        origin: shank.at(leg[1].offset([0.0, -b.shank.length_m])),
        angular: zero + r[2] * 1.0 + r[ih] * 1.0 + r[ik] * -1.0 + r[ia] * 1.0,
    };
    [thigh, shank, foot]
}
