//! Planar rigid-body kinematics written once, generic over the scalar type.

use crate::Scalar;

/// Position, velocity, Jacobian and velocity-product acceleration of a body-fixed point.
#[derive(Debug, Clone)]
pub struct PointKinematics<D> {
    /// World position `(x, y)` (m); `y` up, `x` forward.
    pub position: [D; 2],
    /// World velocity (m/s), `J(q) q'`.
    pub velocity: [D; 2],
    /// Jacobian rows `d position / d q` (`[x row, y row]`, each of length n_dof).
    pub jacobian: [Vec<D>; 2],
    /// Velocity-product acceleration `J'(q, q') q'` (m/s^2): the point's acceleration is
    /// `J q'' + bias_acceleration`.
    pub bias_acceleration: [D; 2],
}

/// The velocity of a rigid body for some rates at a known configuration: its origin's
/// velocity (m/s) and its angular velocity (rad/s). Velocities are linear in the rates, so the
/// body motion of one configuration gives them for any other rates cheaply
/// ([`crate::Skeleton::body_velocities`]).
#[derive(Debug, Clone, Copy)]
pub struct BodyVelocity<D> {
    /// Velocity of the frame origin (m/s).
    pub origin: [D; 2],
    /// Angular velocity (rad/s).
    pub angular: D,
}

impl<D: Scalar> BodyVelocity<D> {
    /// The velocity `v_o + w (-r_y, r_x)` (m/s) of the point at the world-frame offset `r`
    /// ([`BodyState::offset`]) from the origin.
    pub fn at(&self, [rx, ry]: [D; 2]) -> [D; 2] {
        let (o, w) = (&self.origin, self.angular);
        [o[0] - w * ry, o[1] + w * rx]
    }
}

/// Kinematic state of one rigid body: its frame origin as a [`PointKinematics`], its absolute
/// angle (rad, counter-clockwise positive, zero in standing) and angular velocity, and the
/// constant row `d angle / d q`.
#[derive(Debug, Clone)]
pub struct BodyState<D> {
    /// The frame origin (proximal joint).
    pub origin: PointKinematics<D>,
    /// Absolute angle (rad).
    pub angle: D,
    /// Angular velocity (rad/s).
    pub angular_velocity: D,
    /// `d angle / d q` (constant for the chain's coordinates).
    pub angle_jacobian: Vec<f64>,
    /// `(sin, cos)` of the angle, computed once.
    sin_cos: (D, D),
}

impl<D: Scalar> BodyState<D> {
    /// A body state; the sine and cosine of `angle` are computed here once for all points.
    pub fn new(
        origin: PointKinematics<D>,
        angle: D,
        angular_velocity: D,
        angle_jacobian: Vec<f64>,
    ) -> Self {
        Self {
            sin_cos: angle.sin_cos(),
            origin,
            angle,
            angular_velocity,
            angle_jacobian,
        }
    }

    /// The world-frame offset `r = R(angle) local` (m) of the point at `local` from the origin.
    pub fn offset(&self, local: [f64; 2]) -> [D; 2] {
        let (s, c) = self.sin_cos;
        [c * local[0] - s * local[1], s * local[0] + c * local[1]]
    }

    /// Only the velocity `v_o + w (-r_y, r_x)` (m/s) of the point at `local`: with a body
    /// motion for other rates (`Skeleton::body_motion` of `q''` or of a virtual velocity) this
    /// is `J q''` or `J dq`.
    pub fn point_velocity(&self, local: [f64; 2]) -> [D; 2] {
        self.velocity().at(self.offset(local))
    }

    /// The body's velocity: its origin's velocity and its angular velocity.
    pub fn velocity(&self) -> BodyVelocity<D> {
        BodyVelocity {
            origin: self.origin.velocity,
            angular: self.angular_velocity,
        }
    }

    /// The velocity-product acceleration `J_o' q' - w^2 r` (m/s^2) of the point at the
    /// world-frame offset `r` from the origin.
    pub fn bias_acceleration_at(&self, [rx, ry]: [D; 2]) -> [D; 2] {
        let w2 = self.angular_velocity * self.angular_velocity;
        let b = &self.origin.bias_acceleration;
        [b[0] - w2 * rx, b[1] - w2 * ry]
    }

    /// Kinematics of the point at `local` (m) in this body's frame.
    ///
    /// With `r = R(angle) local`: `p = o + r`, `v = v_o + w (-r_y, r_x)`,
    /// `J = J_o + (-r_y, r_x)^T dangle/dq`, `J'q' = J_o' q' - w^2 r` (planar rigid-body kinematics).
    pub fn point(&self, local: [f64; 2]) -> PointKinematics<D> {
        let [rx, ry] = self.offset(local);
        let w = self.angular_velocity;
        let o = &self.origin;
        let n = self.angle_jacobian.len();
        let mut jx = o.jacobian[0].clone();
        let mut jy = o.jacobian[1].clone();
        // Without Jacobian rows (`Skeleton::body_motion`) there is nothing to propagate.
        let n = if jx.is_empty() { 0 } else { n };
        for k in 0..n {
            let a = self.angle_jacobian[k];
            if a != 0.0 {
                jx[k] -= ry * a;
                jy[k] += rx * a;
            }
        }
        let w2 = w * w;
        PointKinematics {
            position: [o.position[0] + rx, o.position[1] + ry],
            velocity: [o.velocity[0] - w * ry, o.velocity[1] + w * rx],
            jacobian: [jx, jy],
            bias_acceleration: [
                o.bias_acceleration[0] - w2 * rx,
                o.bias_acceleration[1] - w2 * ry,
            ],
        }
    }
}
