//! # contact: foot-ground contact models
//!
//! * [`ContactModel`]: a set of body-fixed contact points on a foot and the force law that acts
//!   at each of them, written once, generic over the scalar type (values and exact derivatives).
//! * [`SoleContact`]: the paper's sole, `N` spring-dampers uniformly spread from heel to toe
//!   (default 10), normal force Eq. 29 and friction Eq. 30 **with physically correct signs**.
//! * [`HeelToeContact`]: a two-point (heel, toe) Hunt-Crossley contact, the layout of gait2d;
//!   a second, swappable [`ContactModel`].
//! * [`GroundStep`]: any model on ground with one step up or down (for robustness tests).
//!
//! ## Conventions
//! The ground is the line `y = 0`; `y` is up, `x` forward. A point's penetration is
//! `d = max(0, -y)` (m). Forces (N) are those the ground exerts **on the foot**, in world axes:
//! `f_y >= 0` pushes up, `f_x` opposes the horizontal slip velocity `v_x` of the point.
//! Contact points are given in the foot frame (origin at the ankle, `x` forward, `y` up when the
//! foot is flat), in metres.
//!
//! ```
//! use contact::{ContactModel, SoleContact, SoleContactParams};
//! let sole = SoleContact::new(SoleContactParams::paper(-0.065, 0.196, -0.076)).unwrap();
//! assert_eq!(sole.points().len(), 10);
//! // a point 5 mm below ground, sliding forward at 0.1 m/s, not moving vertically
//! let f = sole.point_force(0, [0.0, -0.005], [0.1, 0.0]);
//! assert!((f[1] - 5e7 * 0.005f64.powi(3)).abs() < 1e-9); // Eq. 29 at zero rate
//! assert!(f[0] < 0.0);                                    // friction opposes slip
//! ```

use num_dual::DualNum;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// The scalar type all physics is written over: `f64` or any `num-dual` dual number.
pub trait Scalar: DualNum<Primitive = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + Copy> Scalar for T {}

/// Invalid contact data; names the field and value.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ContactError {
    /// A field that must be finite is not.
    #[error("{field} must be finite, got {value}")]
    NotFinite {
        /// Field name.
        field: &'static str,
        /// Value given.
        value: f64,
    },
    /// A field that must be > 0 is not.
    #[error("{field} must be > 0, got {value}")]
    NotPositive {
        /// Field name.
        field: &'static str,
        /// Value given.
        value: f64,
    },
    /// A field that must be >= 0 is negative.
    #[error("{field} must be >= 0, got {value}")]
    Negative {
        /// Field name.
        field: &'static str,
        /// Value given.
        value: f64,
    },
    /// Fewer than one contact point.
    #[error("n_points must be at least 1, got {0}")]
    NoPoints(usize),
    /// Heel not behind the toe.
    #[error("heel_x_m ({heel}) must be behind toe_x_m ({toe})")]
    HeelToe {
        /// Heel x.
        heel: f64,
        /// Toe x.
        toe: f64,
    },
}

fn finite(field: &'static str, value: f64) -> Result<(), ContactError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ContactError::NotFinite { field, value })
    }
}
fn positive(field: &'static str, value: f64) -> Result<(), ContactError> {
    finite(field, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(ContactError::NotPositive { field, value })
    }
}
fn non_negative(field: &'static str, value: f64) -> Result<(), ContactError> {
    finite(field, value)?;
    if value >= 0.0 {
        Ok(())
    } else {
        Err(ContactError::Negative { field, value })
    }
}

/// Contact between one foot and the ground, as forces at body-fixed points.
pub trait ContactModel: Send + Sync {
    /// Name, e.g. `"sole-10"`.
    fn name(&self) -> &str;
    /// Contact points in the foot frame (m).
    fn points(&self) -> &[[f64; 2]];
    /// Force (N) of the ground on the foot at point `index`, given that point's world position
    /// (m) and velocity (m/s).
    fn point_force<D: Scalar>(&self, index: usize, position: [D; 2], velocity: [D; 2]) -> [D; 2];
    /// The points on the `slot`-th contact body of a leg (`Leg::contact_bodies[slot]`), in
    /// that body's frame (m). Default: [`ContactModel::points`] on every contact body.
    fn points_on(&self, slot: usize) -> &[[f64; 2]] {
        let _ = slot;
        self.points()
    }
    /// The force at point `index` of [`ContactModel::points_on`]`(slot)`. Default:
    /// [`ContactModel::point_force`].
    fn point_force_on<D: Scalar>(
        &self,
        slot: usize,
        index: usize,
        position: [D; 2],
        velocity: [D; 2],
    ) -> [D; 2] {
        let _ = slot;
        self.point_force(index, position, velocity)
    }
    /// Whether the force at point `index` of [`ContactModel::points_on`]`(slot)` is zero
    /// together with all its derivatives at this state, so that a caller may skip
    /// differentiating it (the gait model's exact Hessian skips a foot whose points are all
    /// inactive). A model that returns `true` must make [`ContactModel::point_force_on`] return
    /// constant zeros there (no dependence on the inputs at all). Default `false`: always
    /// differentiated, which is right for every model.
    fn point_is_inactive(
        &self,
        slot: usize,
        index: usize,
        position: [f64; 2],
        velocity: [f64; 2],
    ) -> bool {
        let _ = (slot, index, position, velocity);
        false
    }
}

/// A contact model whose points are shared out over several bodies of a leg (e.g. a sole over
/// hindfoot and toes): each of the inner model's points goes to one slot (a contact body of
/// the leg) with its coordinates in that body's frame; forces are the inner model's.
#[derive(Debug, Clone, PartialEq)]
pub struct SplitContact<C> {
    inner: C,
    /// Per slot: (index in the inner model, point in the slot body's frame).
    slots: Vec<Vec<(usize, [f64; 2])>>,
    local: Vec<Vec<[f64; 2]>>,
    name: String,
}

impl<C: ContactModel> SplitContact<C> {
    /// Shares out `inner`'s points: `assign(point)` gives the slot (`< n_slots`) and the point
    /// in that slot's body frame. An error if a slot is out of range.
    pub fn new(
        inner: C,
        n_slots: usize,
        assign: impl Fn([f64; 2]) -> (usize, [f64; 2]),
    ) -> Result<Self, ContactError> {
        let mut slots = vec![Vec::new(); n_slots];
        for (i, &p) in inner.points().iter().enumerate() {
            let (slot, local) = assign(p);
            if slot >= n_slots {
                return Err(ContactError::NoPoints(slot));
            }
            slots[slot].push((i, local));
        }
        let local = slots
            .iter()
            .map(|v| v.iter().map(|(_, p)| *p).collect())
            .collect();
        let name = format!("{}-split{n_slots}", inner.name());
        Ok(Self {
            inner,
            slots,
            local,
            name,
        })
    }
    /// The model whose points were shared out.
    pub fn inner(&self) -> &C {
        &self.inner
    }
}

impl<C: ContactModel> ContactModel for SplitContact<C> {
    fn name(&self) -> &str {
        &self.name
    }
    /// All points, slot by slot, each in its own body's frame.
    fn points(&self) -> &[[f64; 2]] {
        self.inner.points()
    }
    fn point_force<D: Scalar>(&self, index: usize, position: [D; 2], velocity: [D; 2]) -> [D; 2] {
        self.inner.point_force(index, position, velocity)
    }
    fn points_on(&self, slot: usize) -> &[[f64; 2]] {
        self.local.get(slot).map_or(&[], |v| v.as_slice())
    }
    fn point_force_on<D: Scalar>(
        &self,
        slot: usize,
        index: usize,
        position: [D; 2],
        velocity: [D; 2],
    ) -> [D; 2] {
        let i = self.slots[slot][index].0;
        self.inner.point_force(i, position, velocity)
    }
    fn point_is_inactive(
        &self,
        slot: usize,
        index: usize,
        position: [f64; 2],
        velocity: [f64; 2],
    ) -> bool {
        let i = self.slots[slot][index].0;
        self.inner.point_is_inactive(0, i, position, velocity)
    }
}

/// `max(0, z)`, exact for `z >= eps` and continued below by the exponential tail
/// `eps exp(z/eps - 1)` (same value and slope at `eps`, positive, tending to 0); keeps the damping
/// factor from pulling a fast-separating foot into the ground while staying differentiable.
fn smooth_positive<D: Scalar>(z: D, eps: f64) -> D {
    if z.re() >= eps {
        z
    } else {
        (z / eps - 1.0).exp() * eps
    }
}

/// Friction of Eq. 30, `f_x = -mu f_y (1 - e^(-v/vc)) / (1 + e^(-v/vc)) = -mu f_y tanh(v / (2 vc))`.
/// The leading minus is the physical sign: friction opposes slip (model-notes section 1).
fn friction<D: Scalar>(fy: D, vx: D, mu: f64, vc: f64) -> D {
    -(fy * mu * (vx / (2.0 * vc)).tanh())
}

/// Where [`damped_point_force`] is the constant zero: at or above the ground (`y >= 0`), which is
/// also where the built-in models' points are inactive ([`ContactModel::point_is_inactive`]).
fn off_the_ground(y: f64) -> bool {
    y >= 0.0
}

/// The force law shared by both models: with penetration `d = -y > 0`, normal force
/// `elastic(d) * max(0, 1 - b y')` (damping resists compression, never pulls) and the friction of
/// Eq. 30; no force at or above the ground.
fn damped_point_force<D: Scalar>(
    position: [D; 2],
    velocity: [D; 2],
    elastic: impl Fn(D) -> D,
    damping_s_per_m: f64,
    mu: f64,
    vc: f64,
) -> [D; 2] {
    let y = position[1];
    if off_the_ground(y.re()) {
        return [D::from(0.0); 2];
    }
    let damping = smooth_positive(-(velocity[1] * damping_s_per_m) + 1.0, 0.01);
    let fy = elastic(-y) * damping;
    [friction(fy, velocity[0], mu, vc), fy]
}

/// Parameters of the paper's sole contact (Eq. 29-30).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SoleContactParams {
    /// Number of spring-dampers, uniformly spread from heel to toe (paper: 10).
    pub n_points: usize,
    /// Heel `x` in the foot frame (m).
    pub heel_x_m: f64,
    /// Toe `x` in the foot frame (m).
    pub toe_x_m: f64,
    /// Sole `y` in the foot frame (m), minus the ankle height.
    pub sole_y_m: f64,
    /// Stiffness `a` (N/m^3), paper 5.0e7.
    pub stiffness_n_per_m3: f64,
    /// Damping `b` (s/m), paper 1.0.
    pub damping_s_per_m: f64,
    /// Friction coefficient `mu`, paper 1.
    pub friction_coefficient: f64,
    /// Friction velocity scale `v_c` (m/s), paper 0.05.
    pub slip_velocity_m_s: f64,
    /// Stiffness `a` (N/m^3) of the heel's points (those within [`Self::heel_length_m`] of the
    /// heel), if it differs from [`Self::stiffness_n_per_m3`]; paper: `None` (one stiffness for
    /// the whole sole). A stiffer heel pad is one of the properties D'Hondt, De Groote &
    /// Afschrift (PLoS Comput Biol 2024) found their predictions needed (docs/objectives.md).
    #[serde(default)]
    pub heel_stiffness_n_per_m3: Option<f64>,
    /// How far from the heel (m, along the sole) [`Self::heel_stiffness_n_per_m3`] applies;
    /// default 0.06, the rearmost 3 of the paper's 10 points (spaced 29 mm).
    #[serde(default = "default_heel_length")]
    pub heel_length_m: f64,
}

fn default_heel_length() -> f64 {
    0.06
}

impl SoleContactParams {
    /// The paper's values with the given sole geometry.
    pub fn paper(heel_x_m: f64, toe_x_m: f64, sole_y_m: f64) -> Self {
        Self {
            n_points: 10,
            heel_x_m,
            toe_x_m,
            sole_y_m,
            stiffness_n_per_m3: 5.0e7,
            damping_s_per_m: 1.0,
            friction_coefficient: 1.0,
            slip_velocity_m_s: 0.05,
            heel_stiffness_n_per_m3: None,
            heel_length_m: default_heel_length(),
        }
    }
}

/// The paper's sole: `N` points uniformly spread from heel to toe at the sole, each with
///
/// * normal force (Eq. 29, sign corrected): `f_y = a d^3 max(0, 1 - b y')` (`a` the heel's
///   stiffness at the points within `heel_length_m` of the heel, if one is given), where `d = max(0, -y)`
///   is the penetration and `y'` the point's vertical velocity, so that damping resists
///   compression (`y' < 0` raises the force) and never pulls (the `max` is smoothed below 0.01, exact above);
///   `d^3` makes the force twice continuously differentiable at touch-down;
/// * friction (Eq. 30, sign corrected): `f_x = -mu f_y tanh(v_x / (2 v_c))`.
#[derive(Debug, Clone, PartialEq)]
pub struct SoleContact {
    p: SoleContactParams,
    points: Vec<[f64; 2]>,
    /// The number of heel points (the first ones) that have the heel's stiffness.
    n_heel: usize,
    name: String,
}

impl SoleContact {
    /// Validates: at least one point, heel behind toe, finite geometry, stiffness > 0, damping,
    /// friction >= 0, slip velocity > 0, the heel's stiffness (if any) > 0 and its length >= 0.
    pub fn new(p: SoleContactParams) -> Result<Self, ContactError> {
        if p.n_points < 1 {
            return Err(ContactError::NoPoints(p.n_points));
        }
        finite("heel_x_m", p.heel_x_m)?;
        finite("toe_x_m", p.toe_x_m)?;
        finite("sole_y_m", p.sole_y_m)?;
        if p.heel_x_m >= p.toe_x_m {
            return Err(ContactError::HeelToe {
                heel: p.heel_x_m,
                toe: p.toe_x_m,
            });
        }
        positive("stiffness_n_per_m3", p.stiffness_n_per_m3)?;
        non_negative("damping_s_per_m", p.damping_s_per_m)?;
        non_negative("friction_coefficient", p.friction_coefficient)?;
        positive("slip_velocity_m_s", p.slip_velocity_m_s)?;
        if let Some(a) = p.heel_stiffness_n_per_m3 {
            positive("heel_stiffness_n_per_m3", a)?;
        }
        non_negative("heel_length_m", p.heel_length_m)?;
        let n = p.n_points;
        let points = (0..n)
            .map(|i| {
                let s = if n == 1 {
                    0.5
                } else {
                    i as f64 / (n - 1) as f64
                };
                [p.heel_x_m + s * (p.toe_x_m - p.heel_x_m), p.sole_y_m]
            })
            .collect::<Vec<[f64; 2]>>();
        // points run from heel to toe; a point on the boundary (to rounding) counts as heel
        let n_heel = match p.heel_stiffness_n_per_m3 {
            None => 0,
            Some(_) => points
                .iter()
                .take_while(|q| q[0] - p.heel_x_m <= p.heel_length_m * (1.0 + 1e-12) + 1e-15)
                .count(),
        };
        Ok(Self {
            name: format!("sole-{n}"),
            p,
            points,
            n_heel,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &SoleContactParams {
        &self.p
    }

    /// The stiffness `a` (N/m^3) of point `index`: the heel's for the heel points, else the
    /// sole's.
    pub fn stiffness_at(&self, index: usize) -> f64 {
        match self.p.heel_stiffness_n_per_m3 {
            Some(a) if index < self.n_heel => a,
            _ => self.p.stiffness_n_per_m3,
        }
    }
}

impl ContactModel for SoleContact {
    fn name(&self) -> &str {
        &self.name
    }
    fn points(&self) -> &[[f64; 2]] {
        &self.points
    }
    fn point_force<D: Scalar>(&self, index: usize, position: [D; 2], velocity: [D; 2]) -> [D; 2] {
        let p = &self.p;
        let a = self.stiffness_at(index);
        damped_point_force(
            position,
            velocity,
            |d| d * d * d * a,
            p.damping_s_per_m,
            p.friction_coefficient,
            p.slip_velocity_m_s,
        )
    }
    /// At or above the ground the force is the constant zero (`damped_point_force`).
    fn point_is_inactive(&self, _: usize, _: usize, position: [f64; 2], _: [f64; 2]) -> bool {
        off_the_ground(position[1])
    }
}

/// Parameters of the two-point heel/toe contact.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HeelToeParams {
    /// Heel point in the foot frame (m).
    pub heel_m: [f64; 2],
    /// Toe point in the foot frame (m).
    pub toe_m: [f64; 2],
    /// Stiffness `k` (N/m^n); default 2.0e5 (about 1 cm penetration per point in standing).
    pub stiffness: f64,
    /// Penetration exponent `n`; default 1.5 (Hertz).
    pub exponent: f64,
    /// Hunt-Crossley damping `c = 3/2 alpha` (s/m); default 0.85 (gait2d's b).
    pub damping_s_per_m: f64,
    /// Friction coefficient; default 1.
    pub friction_coefficient: f64,
    /// Friction velocity scale (m/s); default 0.05.
    pub slip_velocity_m_s: f64,
}

impl HeelToeParams {
    /// Defaults with heel and toe points at the given sole geometry.
    pub fn new(heel_x_m: f64, toe_x_m: f64, sole_y_m: f64) -> Self {
        Self {
            heel_m: [heel_x_m, sole_y_m],
            toe_m: [toe_x_m, sole_y_m],
            stiffness: 2.0e5,
            exponent: 1.5,
            damping_s_per_m: 0.85,
            friction_coefficient: 1.0,
            slip_velocity_m_s: 0.05,
        }
    }
}

/// Two contact points, heel and toe (the layout of gait2d, model-notes section 1), each with a
/// Hunt-Crossley normal force (Hunt & Crossley 1975, J Appl Mech 42:440):
/// `f_y = k d^n max(0, 1 + c d')` with `d = max(0, -y)`, `d' = -y'`, and the friction of Eq. 30.
/// With `n > 1` the force is continuously differentiable at touch-down.
#[derive(Debug, Clone, PartialEq)]
pub struct HeelToeContact {
    p: HeelToeParams,
    points: [[f64; 2]; 2],
}

impl HeelToeContact {
    /// Validates the parameters (exponent must be >= 1).
    pub fn new(p: HeelToeParams) -> Result<Self, ContactError> {
        for (f, v) in [
            ("heel_m[0]", p.heel_m[0]),
            ("heel_m[1]", p.heel_m[1]),
            ("toe_m[0]", p.toe_m[0]),
            ("toe_m[1]", p.toe_m[1]),
        ] {
            finite(f, v)?;
        }
        if p.heel_m[0] >= p.toe_m[0] {
            return Err(ContactError::HeelToe {
                heel: p.heel_m[0],
                toe: p.toe_m[0],
            });
        }
        positive("stiffness", p.stiffness)?;
        positive("exponent", p.exponent)?;
        if p.exponent < 1.0 {
            return Err(ContactError::NotPositive {
                field: "exponent - 1",
                value: p.exponent - 1.0,
            });
        }
        non_negative("damping_s_per_m", p.damping_s_per_m)?;
        non_negative("friction_coefficient", p.friction_coefficient)?;
        positive("slip_velocity_m_s", p.slip_velocity_m_s)?;
        Ok(Self {
            points: [p.heel_m, p.toe_m],
            p,
        })
    }
}

impl ContactModel for HeelToeContact {
    fn name(&self) -> &str {
        "heel-toe"
    }
    fn points(&self) -> &[[f64; 2]] {
        &self.points
    }
    fn point_force<D: Scalar>(&self, _index: usize, position: [D; 2], velocity: [D; 2]) -> [D; 2] {
        let p = &self.p;
        damped_point_force(
            position,
            velocity,
            |d| d.powf(p.exponent) * p.stiffness,
            p.damping_s_per_m,
            p.friction_coefficient,
            p.slip_velocity_m_s,
        )
    }
    /// At or above the ground the force is the constant zero (`damped_point_force`).
    fn point_is_inactive(&self, _: usize, _: usize, position: [f64; 2], _: [f64; 2]) -> bool {
        off_the_ground(position[1])
    }
}

/// Any contact model on ground with one step in height: the ground is `y = g(x)` with
/// `g(x) = height_m * s((x - from_x_m) / ramp_m)`, `s(z) = 3 z^2 - 2 z^3` on `[0, 1]` (0 before,
/// 1 after): flat, then a smooth (C1) ramp of length `ramp_m`, then flat again `height_m`
/// higher (negative: a step down). Each point's force is the inner model's at the point's height
/// above the local ground, `[x, y - g(x)]`, with the same velocity and in world axes (on the
/// ramp the normal is not vertical; the ramp is meant to be short, a step's edge). With
/// `height_m = 0` the forces are the inner model's, exactly.
#[derive(Debug, Clone, PartialEq)]
pub struct GroundStep<C> {
    /// The contact model on flat ground.
    pub inner: C,
    /// Height of the ground beyond the step (m); negative for a step down.
    pub height_m: f64,
    /// Where the ramp starts (m, world x).
    pub from_x_m: f64,
    /// Length of the ramp (m).
    pub ramp_m: f64,
}

impl<C: ContactModel> GroundStep<C> {
    /// A step of `height_m` starting at `from_x_m` with a ramp of `ramp_m`; errors name the
    /// field and value.
    pub fn new(inner: C, height_m: f64, from_x_m: f64, ramp_m: f64) -> Result<Self, ContactError> {
        finite("height_m", height_m)?;
        finite("from_x_m", from_x_m)?;
        positive("ramp_m", ramp_m)?;
        Ok(Self {
            inner,
            height_m,
            from_x_m,
            ramp_m,
        })
    }
    /// Ground height (m) at `x`.
    pub fn ground_height<D: Scalar>(&self, x: D) -> D {
        let z = (x - self.from_x_m) * (1.0 / self.ramp_m);
        if z.re() <= 0.0 {
            D::from(0.0)
        } else if z.re() >= 1.0 {
            D::from(self.height_m)
        } else {
            z * z * (-z * 2.0 + 3.0) * self.height_m
        }
    }
}

impl<C: ContactModel> ContactModel for GroundStep<C> {
    fn name(&self) -> &str {
        self.inner.name()
    }
    fn points(&self) -> &[[f64; 2]] {
        self.inner.points()
    }
    fn point_force<D: Scalar>(&self, index: usize, position: [D; 2], velocity: [D; 2]) -> [D; 2] {
        let g = self.ground_height(position[0]);
        self.inner
            .point_force(index, [position[0], position[1] - g], velocity)
    }
    fn points_on(&self, slot: usize) -> &[[f64; 2]] {
        self.inner.points_on(slot)
    }
    fn point_force_on<D: Scalar>(
        &self,
        slot: usize,
        index: usize,
        position: [D; 2],
        velocity: [D; 2],
    ) -> [D; 2] {
        let g = self.ground_height(position[0]);
        self.inner
            .point_force_on(slot, index, [position[0], position[1] - g], velocity)
    }
    /// The inner model's answer at the height above the local ground (its zero force does not
    /// depend on the inputs, so neither does the ground's height through `x`).
    fn point_is_inactive(
        &self,
        slot: usize,
        index: usize,
        position: [f64; 2],
        velocity: [f64; 2],
    ) -> bool {
        let g: f64 = self.ground_height(position[0]);
        self.inner
            .point_is_inactive(slot, index, [position[0], position[1] - g], velocity)
    }
}
