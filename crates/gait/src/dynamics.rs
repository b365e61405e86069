//! The gait model as a [`collocation::Dynamics`]: what the optimal-control problem of the paper's
//! section 3.2 transcribes. The bounds below are generous boxes that keep the optimiser in the
//! region where the model is meaningful; they are not meant to be active at a walking solution.

use crate::model::{GaitModel, ACT, LCE, N_MUSCLES, N_STATES, QD};
use collocation::{Bounds, Dynamics};
use contact::ContactModel;
use lowlimb_dyn::{Body, Skeleton};
use musculo_core::{Muscle, MusclePath, Scalar};
use num_dual::{DualNum, DualSVec64, HyperDualSVec64};

/// Offsets in the model input `z = [x | xdot | u]` (no parameters).
const ZQDOT: usize = N_STATES;
const ZQDD: usize = N_STATES + QD;
const ZLCED: usize = N_STATES + LCE;
const ZACTD: usize = N_STATES + ACT;
const ZU: usize = 2 * N_STATES;

/// The `z` indices of a muscle's inputs: fibre length, its rate, activation and the three angles
/// of its leg (in this order).
fn muscle_inputs(i: usize) -> [usize; 6] {
    let o = if i < N_MUSCLES / 2 { 3 } else { 6 };
    [LCE + i, ZLCED + i, ACT + i, o, o + 1, o + 2]
}

/// The `z` indices of an activation row's inputs: activation, its rate, excitation.
fn activation_inputs(i: usize) -> [usize; 3] {
    [ACT + i, ZACTD + i, ZU + i]
}

/// Pairs `(A, B)` of 9-blocks of `z` in the mechanical part (skeleton, passive joints, contact)
/// that can have second derivatives: the equations of motion are linear in `q''` with a
/// coefficient `D(q)`, so `(q'', q'')` and `(q'', q')` vanish.
const MECH_PAIRS: [(usize, usize); 4] = [(0, 0), (QD, 0), (QD, QD), (ZQDD, 0)];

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
    /// Rows 0-8 read `q'` and `v`; rows 9-17 all of `q`, `v`, `v'` and the muscles of the
    /// row's leg (the trunk rows none); a muscle's contraction row its fibre length, rate,
    /// activation and leg angles; an activation row its activation, rate and excitation.
    fn sparsity(&self) -> Option<Vec<(usize, usize)>> {
        let mut s = Vec::new();
        for j in 0..9 {
            s.push((j, ZQDOT + j));
            s.push((j, QD + j));
        }
        for r in 9..18 {
            for c in (0..18).chain(ZQDD..ZQDD + 9) {
                s.push((r, c));
            }
        }
        for i in 0..N_MUSCLES {
            let inputs = muscle_inputs(i);
            let leg_rows = if i < N_MUSCLES / 2 { 12..15 } else { 15..18 };
            for r in leg_rows {
                s.extend(inputs[..3].iter().map(|&c| (r, c)));
            }
            s.extend(inputs.iter().map(|&c| (LCE + i, c)));
            s.extend(activation_inputs(i).iter().map(|&c| (ACT + i, c)));
        }
        Some(s)
    }
    /// Separate dual-number passes over the independent parts of the model, in the order of
    /// [`Dynamics::sparsity`]: three 9-direction passes of the skeleton with contact (over `q`,
    /// `v` and `v'`), one 6-direction pass per muscle (its contraction row and its moments in
    /// the equations of motion; the moments' angle derivatives add to the skeleton's), one
    /// 3-direction pass per activation row. The gaitpred tests check this against a dense
    /// dual-number Jacobian of [`GaitModel::residual`].
    fn residual_jacobian(
        &self,
        x: &[f64],
        xdot: &[f64],
        u: &[f64],
        _p: &[f64],
        values: &mut [f64],
    ) -> bool {
        values.iter_mut().for_each(|v| *v = 0.0);
        // Kinematic rows q' - v: +1 on q', -1 on v.
        for j in 0..9 {
            values[2 * j] = 1.0;
            values[2 * j + 1] = -1.0;
        }
        // Equations of motion without muscles: rows 9..18 over (q, v, v'), 27 columns each.
        const EOM: usize = 18;
        let col = |c: usize| if c < 18 { c } else { 18 + c - ZQDD };
        type D9 = DualSVec64<9>;
        let mut z: Vec<D9> = x[..18]
            .iter()
            .chain(&xdot[QD..QD + 9])
            .map(|&v| D9::from(v))
            .collect();
        for block in 0..3 {
            for i in 0..9 {
                z[9 * block + i] = D9::from(z[9 * block + i].re).derivative(i);
                if block > 0 {
                    z[9 * (block - 1) + i] = D9::from(z[9 * (block - 1) + i].re);
                }
            }
            let mut out = [D9::from(0.0); 9];
            self.mechanical_residual(&z[..9], &z[9..18], &z[18..27], &mut out);
            for (r, o) in out.iter().enumerate() {
                if let Some(d) = o.eps.0.as_ref() {
                    for i in 0..9 {
                        let c = if block < 2 { 9 * block + i } else { ZQDD + i };
                        values[EOM + 27 * r + col(c)] += d[i];
                    }
                }
            }
        }
        // Muscles: 18 entries each after the 243 of the equations of motion.
        type D6 = DualSVec64<6>;
        type D3 = DualSVec64<3>;
        for i in 0..N_MUSCLES {
            let v = muscle_inputs(i);
            let zz: Vec<f64> = v
                .iter()
                .map(|&k| {
                    if k < N_STATES {
                        x[k]
                    } else {
                        xdot[k - N_STATES]
                    }
                })
                .collect();
            let w: Vec<D6> = (0..6).map(|k| D6::from(zz[k]).derivative(k)).collect();
            let pm = self.muscle(i);
            let angles = [w[3], w[4], w[5]];
            let lmt = pm.path.length(&angles);
            let f = pm.muscle.force(w[0], w[1], lmt, w[2]);
            let mut arms = [D6::from(0.0); 3];
            pm.path.moment_arms(&angles, &mut arms);
            let c = pm.muscle.contraction_residual(w[0], w[1], lmt, w[2]);
            let base = EOM + 243 + 18 * i;
            let o = if i < N_MUSCLES / 2 { 3 } else { 6 };
            for j in 0..3 {
                let m = -(arms[j] * f);
                if let Some(d) = m.eps.0.as_ref() {
                    // (leg row, lce / lce' / act) entries, then the angle columns of the
                    // equations of motion.
                    for k in 0..3 {
                        values[base + 3 * j + k] += d[k];
                    }
                    for k in 0..3 {
                        values[EOM + 27 * (o + j) + col(o + k)] += d[3 + k];
                    }
                }
            }
            if let Some(d) = c.eps.0.as_ref() {
                for k in 0..6 {
                    values[base + 9 + k] += d[k];
                }
            }
            let a: Vec<D3> = [x[ACT + i], xdot[ACT + i], u[i]]
                .iter()
                .enumerate()
                .map(|(k, &val)| D3::from(val).derivative(k))
                .collect();
            let r = pm.muscle.activation_residual(a[0], a[1], a[2]);
            if let Some(d) = r.eps.0.as_ref() {
                for k in 0..3 {
                    values[base + 15 + k] += d[k];
                }
            }
        }
        true
    }
    /// The mechanical block (`q`, `v`, `v'`, without the vanishing `v'`-`v'` and `v'`-`v`
    /// pairs), then per muscle the 6 x 6 triangle of its inputs (fibre length, its rate,
    /// activation, the three leg angles), then per activation
    /// row the 3 x 3 triangle of activation, its rate and excitation; entries repeat across
    /// blocks and sum.
    fn hessian_sparsity(&self) -> Option<Vec<(usize, usize)>> {
        let mut s = Vec::new();
        for (a, b) in MECH_PAIRS {
            for i in 0..9 {
                for j in 0..9 {
                    if a != b || j <= i {
                        s.push((a + i, b + j));
                    }
                }
            }
        }
        for i in 0..N_MUSCLES {
            let v = muscle_inputs(i);
            for p in 0..6 {
                for q in 0..=p {
                    s.push((v[p].max(v[q]), v[p].min(v[q])));
                }
            }
        }
        for i in 0..N_MUSCLES {
            let v = activation_inputs(i);
            for p in 0..3 {
                for q in 0..=p {
                    s.push((v[p].max(v[q]), v[p].min(v[q])));
                }
            }
        }
        Some(s)
    }
    /// The skeleton with contact (`q`, `v`, `v'`), each muscle's 6 inputs, each activation
    /// row's 3 inputs.
    fn hessian_blocks(&self) -> Option<Vec<Vec<usize>>> {
        let mut b = vec![(0..18).chain(ZQDD..ZQDD + 9).collect::<Vec<_>>()];
        b.extend((0..N_MUSCLES).map(|i| muscle_inputs(i).to_vec()));
        b.extend((0..N_MUSCLES).map(|i| activation_inputs(i).to_vec()));
        Some(b)
    }
    /// Separate hyper-dual passes over the independent parts of the model, in the order of
    /// [`Dynamics::hessian_sparsity`]: four 9 x 9 passes of the skeleton and contact, one 6 x 6
    /// pass per muscle (contraction row plus its moments in the equations of motion), one
    /// 3 x 3 pass per activation row. The residual is linear in the muscle forces, so these
    /// parts add up to the Hessian of the whole residual; the gaitpred tests check this against
    /// a dense hyper-dual Hessian of [`GaitModel::residual`].
    fn lagrangian_hessian(
        &self,
        x: &[f64],
        xdot: &[f64],
        u: &[f64],
        _p: &[f64],
        mu: &[f64],
        values: &mut [f64],
    ) -> bool {
        let mut z = Vec::with_capacity(ZU + N_MUSCLES);
        z.extend_from_slice(x);
        z.extend_from_slice(xdot);
        z.extend_from_slice(u);
        let mut pos = 0;
        // Skeleton (without contact). Its virtual power uses only accelerations and virtual
        // velocities, which the root translation (hip_x, hip_y: coordinates 0, 1) and its
        // rates do not change: their second derivatives vanish. So the (q, q), (v, q) and
        // (v, v) blocks need 7 x 7 passes over the angles (coordinates 2..9), the (v', q) block
        // a 9 x 7 pass; the entries of the translations stay zero. (The structured-Hessian test
        // checks this against a dense Hessian of the whole residual.)
        const ANG: usize = 2;
        type H7 = HyperDualSVec64<7, 7>;
        type H97 = HyperDualSVec64<9, 7>;
        let mut block_start = [0usize; 4];
        for (pair, (a, b)) in MECH_PAIRS.into_iter().enumerate() {
            block_start[pair] = pos;
            let n_entries = if a == b { 45 } else { 81 };
            values[pos..pos + n_entries]
                .iter_mut()
                .for_each(|v| *v = 0.0);
            pos += n_entries;
        }
        let slot = |pair: usize, i: usize, j: usize| {
            let (a, b) = MECH_PAIRS[pair];
            if a == b {
                let (i, j) = (i.max(j), i.min(j));
                block_start[pair] + i * (i + 1) / 2 + j
            } else {
                block_start[pair] + i * 9 + j
            }
        };
        for (pair, (a, b)) in MECH_PAIRS.into_iter().enumerate() {
            if a == ZQDD {
                let mut zz: Vec<H97> = z[..ZQDD + 9].iter().map(|&v| H97::from(v)).collect();
                for i in 0..9 {
                    zz[a + i] = zz[a + i].derivative1(i);
                }
                for j in 0..7 {
                    zz[b + ANG + j] = zz[b + ANG + j].derivative2(j);
                }
                let f = self.skeleton_lagrangian(&zz[0..9], &zz[QD..QD + 9], &zz[ZQDD..], mu);
                if let Some(d) = f.eps1eps2.0.as_ref() {
                    for i in 0..9 {
                        for j in 0..7 {
                            values[slot(pair, i, ANG + j)] = d[(i, j)];
                        }
                    }
                }
            } else {
                let mut zz: Vec<H7> = z[..ZQDD + 9].iter().map(|&v| H7::from(v)).collect();
                for i in 0..7 {
                    zz[a + ANG + i] = zz[a + ANG + i].derivative1(i);
                    zz[b + ANG + i] = zz[b + ANG + i].derivative2(i);
                }
                let f = self.skeleton_lagrangian(&zz[0..9], &zz[QD..QD + 9], &zz[ZQDD..], mu);
                if let Some(d) = f.eps1eps2.0.as_ref() {
                    for i in 0..7 {
                        for j in 0..7 {
                            if a != b || j <= i {
                                values[slot(pair, ANG + i, ANG + j)] = d[(i, j)];
                            }
                        }
                    }
                }
            }
        }
        // Contact of each foot: 6 x 6 passes over the six coordinates that move it (and their
        // rates), added into the (q, q), (v, q) and (v, v) blocks.
        type H6c = HyperDualSVec64<6, 6>;
        for (foot, o) in [(Body::FootR, 3), (Body::FootL, 6)] {
            let idx = [0, 1, 2, o, o + 1, o + 2];
            for (pair, (a, b)) in MECH_PAIRS.into_iter().enumerate().take(3) {
                let mut zz: Vec<H6c> = z[..18].iter().map(|&v| H6c::from(v)).collect();
                for (k, &c) in idx.iter().enumerate() {
                    zz[a + c] = zz[a + c].derivative1(k);
                    zz[b + c] = zz[b + c].derivative2(k);
                }
                let f = self.contact_lagrangian(foot, &zz[0..9], &zz[QD..QD + 9], mu);
                if let Some(d) = f.eps1eps2.0.as_ref() {
                    for i in 0..6 {
                        for j in 0..6 {
                            if a != b || j <= i {
                                values[slot(pair, idx[i], idx[j])] += d[(i, j)];
                            }
                        }
                    }
                }
            }
        }
        type H6 = HyperDualSVec64<6, 6>;
        for i in 0..N_MUSCLES {
            let v = muscle_inputs(i);
            let w: Vec<H6> = (0..6)
                .map(|k| H6::from(z[v[k]]).derivative1(k).derivative2(k))
                .collect();
            let f = self.muscle_lagrangian(i, w[0], w[1], w[2], [w[3], w[4], w[5]], mu);
            for p in 0..6 {
                for q in 0..=p {
                    values[pos] = f.eps1eps2.0.as_ref().map_or(0.0, |d| d[(p, q)]);
                    pos += 1;
                }
            }
        }
        type H3 = HyperDualSVec64<3, 3>;
        for i in 0..N_MUSCLES {
            let v = activation_inputs(i);
            let w: Vec<H3> = (0..3)
                .map(|k| H3::from(z[v[k]]).derivative1(k).derivative2(k))
                .collect();
            let f = self.muscle(i).muscle.activation_residual(w[0], w[1], w[2]) * mu[ACT + i];
            for p in 0..3 {
                for q in 0..=p {
                    values[pos] = f.eps1eps2.0.as_ref().map_or(0.0, |d| d[(p, q)]);
                    pos += 1;
                }
            }
        }
        true
    }
}

impl<M: Muscle, P: MusclePath, C: ContactModel> GaitModel<M, P, C> {
    /// The equations of motion without the muscles, `D v' + C v + G - Q_passive - Q_contact`
    /// (rows 9..18 of [`GaitModel::residual`] with zero muscle forces).
    fn mechanical_residual<D: Scalar>(&self, q: &[D], v: &[D], vd: &[D], out: &mut [D]) {
        let states = self.skeleton.body_states(q, v);
        let mut applied = vec![D::from(0.0); 9];
        self.add_contact_forces_with_states(&states, &mut applied);
        self.skeleton
            .dynamics_residual_with_states(&states, q, v, vd, &applied, out);
    }

    /// `sum_j mu_{9+j} (D v' + C v + G - Q_passive)_j`: the skeleton's equations of motion
    /// (without muscles and contact) contracted with their multipliers, computed as virtual
    /// power with the multipliers as virtual velocity ([`Skeleton::virtual_power`]) from
    /// Jacobian-free kinematics: the same value as contracting the residual, at a fraction of the
    /// cost in hyper-dual arithmetic.
    fn skeleton_lagrangian<D: Scalar>(&self, q: &[D], v: &[D], vd: &[D], mu: &[f64]) -> D {
        let virt_rate: Vec<D> = mu[QD..QD + 9].iter().map(|&m| D::from(m)).collect();
        self.skeleton.virtual_power(q, v, vd, &virt_rate)
    }

    /// `-sum_j mu_{9+j} (Q_contact of one foot)_j = -sum_k F_k . J_k mu`: the foot's contact
    /// forces against the virtual velocity of their points.
    fn contact_lagrangian<D: Scalar>(&self, foot: Body, q: &[D], v: &[D], mu: &[f64]) -> D {
        let virt_rate: Vec<D> = mu[QD..QD + 9].iter().map(|&m| D::from(m)).collect();
        let real = self.skeleton.body_motion(q, v);
        let virt = self.skeleton.body_motion(q, &virt_rate);
        let mut l = D::from(0.0);
        for (k, &local) in self.contact.points().iter().enumerate() {
            let p = real[foot as usize].point(local);
            let w = virt[foot as usize].point_velocity(local);
            let f = self.contact.point_force(k, p.position, p.velocity);
            l -= f[0] * w[0] + f[1] * w[1];
        }
        l
    }

    /// Muscle `i`'s share: its contraction row and its moments in the equations of motion,
    /// `mu_c c_i - sum_j mu_{9+j} r_ij F_i`.
    fn muscle_lagrangian<D: Scalar>(
        &self,
        i: usize,
        lce: D,
        lce_dot: D,
        act: D,
        angles: [D; 3],
        mu: &[f64],
    ) -> D {
        let pm = self.muscle(i);
        let lmt = pm.path.length(&angles);
        let f = pm.muscle.force(lce, lce_dot, lmt, act);
        let mut arms = [D::from(0.0); 3];
        pm.path.moment_arms(&angles, &mut arms);
        let o = if i < N_MUSCLES / 2 { 3 } else { 6 };
        let mut s = pm.muscle.contraction_residual(lce, lce_dot, lmt, act) * mu[LCE + i];
        for j in 0..3 {
            s -= arms[j] * f * mu[QD + o + j];
        }
        s
    }
}
