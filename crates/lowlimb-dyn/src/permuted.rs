//! A skeleton with its generalised coordinates in another order.

use crate::kinematics::{BodyState, BodyVelocity, PointKinematics};
use crate::{Leg, Scalar, Skeleton, SkeletonError};

/// The skeleton `S` with its generalised coordinates reordered: coordinate `k` of this
/// skeleton is coordinate `order[k]` of `S`. Everything (kinematics, equations of motion,
/// legs, bounds) follows; only the numbering changes. Useful to match another tool's
/// convention, and to check that code using a skeleton reads its layout from the skeleton
/// ([`Skeleton::legs`]) instead of assuming the paper's numbering. The root translations
/// follow the renumbering; [`Permuted::hiding_root_translations`] declares none, so that users
/// of [`Skeleton::root_translations`] take their general path.
#[derive(Debug, Clone, PartialEq)]
pub struct Permuted<S> {
    inner: S,
    /// `order[k]`: the inner index of outer coordinate `k`.
    order: Vec<usize>,
    /// `inverse[i]`: the outer index of inner coordinate `i`.
    inverse: Vec<usize>,
    /// Whether the inner root translations are declared.
    roots: bool,
}

impl<S: Skeleton> Permuted<S> {
    /// `order` must be a permutation of `0..inner.n_dof()`.
    pub fn new(inner: S, order: Vec<usize>) -> Result<Self, SkeletonError> {
        let n = inner.n_dof();
        let mut inverse = vec![usize::MAX; n];
        if order.len() != n {
            return Err(SkeletonError::Dimension {
                field: "order",
                expected: n,
                got: order.len(),
            });
        }
        for (k, &i) in order.iter().enumerate() {
            if i >= n || inverse[i] != usize::MAX {
                return Err(SkeletonError::NotPermutation { order, n });
            }
            inverse[i] = k;
        }
        Ok(Self {
            inner,
            order,
            inverse,
            roots: true,
        })
    }

    /// The same skeleton declaring no root translations.
    pub fn hiding_root_translations(mut self) -> Self {
        self.roots = false;
        self
    }

    /// The skeleton in its own numbering.
    pub fn inner(&self) -> &S {
        &self.inner
    }

    /// A vector in this skeleton's order from one in the inner order.
    pub fn from_inner<T: Clone>(&self, v: &[T]) -> Vec<T> {
        self.order.iter().map(|&i| v[i].clone()).collect()
    }

    /// A vector in the inner order from one in this skeleton's order.
    pub fn to_inner<T: Clone>(&self, v: &[T]) -> Vec<T> {
        self.inverse.iter().map(|&k| v[k].clone()).collect()
    }

    fn outer_state<D: Scalar>(&self, st: BodyState<D>) -> BodyState<D> {
        let o = &st.origin;
        // the Jacobian-free motion (`body_motion`) leaves the Jacobian rows empty
        let jac = |j: &Vec<D>| {
            if j.is_empty() {
                Vec::new()
            } else {
                self.from_inner(j)
            }
        };
        let origin = PointKinematics {
            position: o.position,
            velocity: o.velocity,
            jacobian: [jac(&o.jacobian[0]), jac(&o.jacobian[1])],
            bias_acceleration: o.bias_acceleration,
        };
        BodyState::new(
            origin,
            st.angle,
            st.angular_velocity,
            if st.angle_jacobian.is_empty() {
                Vec::new()
            } else {
                self.from_inner(&st.angle_jacobian)
            },
        )
    }
}

impl<S: Skeleton> Skeleton for Permuted<S> {
    fn n_dof(&self) -> usize {
        self.inner.n_dof()
    }
    fn coordinate_names(&self) -> Vec<String> {
        self.from_inner(&self.inner.coordinate_names())
    }
    fn body_names(&self) -> Vec<String> {
        self.inner.body_names()
    }
    fn gravity_m_s2(&self) -> f64 {
        self.inner.gravity_m_s2()
    }
    fn at_gravity(&self, gravity_m_s2: f64) -> Option<Self> {
        Some(Self {
            inner: self.inner.at_gravity(gravity_m_s2)?,
            order: self.order.clone(),
            inverse: self.inverse.clone(),
            roots: self.roots,
        })
    }
    fn body_inertia(&self, b: usize) -> (f64, [f64; 2], f64) {
        self.inner.body_inertia(b)
    }
    fn body_states<D: Scalar>(&self, q: &[D], qd: &[D]) -> Vec<BodyState<D>> {
        self.inner
            .body_states(&self.to_inner(q), &self.to_inner(qd))
            .into_iter()
            .map(|s| self.outer_state(s))
            .collect()
    }
    fn body_motion<D: Scalar>(&self, q: &[D], qd: &[D]) -> Vec<BodyState<D>> {
        self.inner
            .body_motion(&self.to_inner(q), &self.to_inner(qd))
            .into_iter()
            .map(|s| self.outer_state(s))
            .collect()
    }
    /// The inner skeleton's velocities (they use only `motion`'s offsets, which the
    /// permutation leaves unchanged).
    fn body_velocities<D: Scalar>(
        &self,
        motion: &[BodyState<D>],
        q: &[D],
        rates: &[D],
    ) -> Vec<BodyVelocity<D>> {
        self.inner
            .body_velocities(motion, &self.to_inner(q), &self.to_inner(rates))
    }
    fn body_motion_and_velocity_of<D: Scalar>(
        &self,
        b: usize,
        q: &[D],
        qd: &[D],
        rates: &[D],
    ) -> (BodyState<D>, BodyVelocity<D>) {
        let (st, v) = self.inner.body_motion_and_velocity_of(
            b,
            &self.to_inner(q),
            &self.to_inner(qd),
            &self.to_inner(rates),
        );
        (self.outer_state(st), v)
    }
    fn body_motion_of<D: Scalar>(&self, b: usize, q: &[D], qd: &[D]) -> BodyState<D> {
        self.outer_state(
            self.inner
                .body_motion_of(b, &self.to_inner(q), &self.to_inner(qd)),
        )
    }
    fn add_passive_forces<D: Scalar>(&self, q: &[D], qd: &[D], out: &mut [D]) {
        let mut inner = self.to_inner(out);
        self.inner
            .add_passive_forces(&self.to_inner(q), &self.to_inner(qd), &mut inner);
        out.clone_from_slice(&self.from_inner(&inner));
    }
    fn legs(&self) -> Vec<Leg> {
        self.inner
            .legs()
            .into_iter()
            .map(|l| Leg {
                side: l.side,
                hip: self.inverse[l.hip],
                knee: self.inverse[l.knee],
                ankle: self.inverse[l.ankle],
                other_joints: l.other_joints.iter().map(|&j| self.inverse[j]).collect(),
                contact_bodies: l.contact_bodies,
            })
            .collect()
    }
    fn coordinate_bounds(&self) -> Vec<[(f64, f64); 2]> {
        self.from_inner(&self.inner.coordinate_bounds())
    }
    fn root_translations(&self) -> Vec<usize> {
        if self.roots {
            self.inner
                .root_translations()
                .into_iter()
                .map(|i| self.inverse[i])
                .collect()
        } else {
            Vec::new()
        }
    }
}
