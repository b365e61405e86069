//! The gait model as a [`collocation::Dynamics`]: what the optimal-control problem of the paper's
//! section 3.2 transcribes, with its sparsity and structured exact first and second derivatives.
//!
//! All of it follows the model's [`Layout`], so it works for any [`Skeleton`]. In the model
//! input `z = [x | x' | u]` (no parameters) with `n` coordinates, `ns` states and `m` muscles:
//! `q = z[0..n]`, `v = z[n..2n]`, `v' = z[ns+n..ns+2n]`, fibre lengths, activations and their
//! rates at `lce`, `act`, `ns+lce`, `ns+act`, excitations at `2 ns`.

use crate::model::{GaitModel, Layout};
use collocation::dual::{Dual, HyperDual};
use collocation::Dynamics;
use contact::ContactModel;
use lowlimb_dyn::{BodyState, Skeleton};
use musculo_core::{Muscle, MusclePath, Scalar};
use num_dual::DualNum;

type D7 = Dual<7>;

/// The `z` indices of muscle `i`'s inputs: fibre length, its rate, activation and the three
/// angles of its leg (in this order).
fn muscle_inputs(l: &Layout, i: usize) -> [usize; 6] {
    let ns = l.n_states();
    let [h, k, a] = l.angles_of(i);
    [l.lce() + i, ns + l.lce() + i, l.act() + i, h, k, a]
}

/// The `z` indices of an activation row's inputs: activation, its rate, excitation.
fn activation_inputs(l: &Layout, i: usize) -> [usize; 3] {
    let ns = l.n_states();
    [l.act() + i, ns + l.act() + i, 2 * ns + i]
}

/// Blocks of the mechanical part (skeleton, passive joints, contact) that can have second
/// derivatives, as `(first, second)` offsets of `n`-blocks in `z`: `(q, q)`, `(v, q)`, `(v, v)`,
/// `(v', q)`. The equations of motion are linear in `v'` with a coefficient `D(q)`, so
/// `(v', v')` and `(v', v)` vanish. Diagonal blocks hold their lower triangle.
fn mech_pairs(l: &Layout) -> [(usize, usize); 4] {
    let (n, ns) = (l.n_dof, l.n_states());
    [(0, 0), (n, 0), (n, n), (ns + n, 0)]
}

/// [`mech_pairs`] in the compact vector `[q | v | v']` of the mechanical part.
fn compact_pairs(n: usize) -> [(usize, usize); 4] {
    [(0, 0), (n, 0), (n, n), (2 * n, 0)]
}

/// `chunk`-sized pieces of `v`.
fn chunks(v: &[usize], chunk: usize) -> Vec<Vec<usize>> {
    v.chunks(chunk).map(|c| c.to_vec()).collect()
}

/// The `(q, q)`, `(v, q)` and `(v, v)` blocks (pairs 0-2 of [`compact_pairs`]) of the Hessian of
/// `lag` at `z = [q | v | v']` over the coordinates `cs` (chunks of at most `N`), by `N x N`
/// hyper-dual passes; within a diagonal block, only the lower triangle goes to
/// `add(pair, a, b, value)`.
fn position_velocity_passes<const N: usize>(
    z: &[f64],
    n: usize,
    cs: &[Vec<usize>],
    lag: impl Fn(&[HyperDual<N, N>]) -> HyperDual<N, N> + Copy,
    add: &mut dyn FnMut(usize, usize, usize, f64),
) {
    for (pair, (a, b)) in compact_pairs(n).into_iter().enumerate().take(3) {
        for (ca, qa) in cs.iter().enumerate() {
            for (cb, qb) in cs.iter().enumerate() {
                if a == b && cb > ca {
                    continue;
                }
                let ia: Vec<usize> = qa.iter().map(|&j| a + j).collect();
                let ib: Vec<usize> = qb.iter().map(|&j| b + j).collect();
                let h = hd_pass::<N, N>(z, &ia, &ib, lag);
                for (i, &ja) in qa.iter().enumerate() {
                    for (j, &jb) in qb.iter().enumerate() {
                        if a == b && ca == cb && j > i {
                            continue;
                        }
                        add(pair, ja, jb, h[i * qb.len() + j]);
                    }
                }
            }
        }
    }
}

/// Second derivatives `d^2 f / dz_a dz_b` (row-major, `a.len() x b.len()`) of `f` at `z` by one
/// hyper-dual pass, `a.len() <= A`, `b.len() <= B`.
fn hd_pass<const A: usize, const B: usize>(
    z: &[f64],
    a: &[usize],
    b: &[usize],
    f: impl Fn(&[HyperDual<A, B>]) -> HyperDual<A, B>,
) -> Vec<f64> {
    type H<const A: usize, const B: usize> = HyperDual<A, B>;
    let mut zz: Vec<H<A, B>> = z.iter().map(|&v| H::<A, B>::from(v)).collect();
    for (k, &i) in a.iter().enumerate() {
        zz[i] = zz[i].derivative1(k);
    }
    for (k, &j) in b.iter().enumerate() {
        zz[j] = zz[j].derivative2(k);
    }
    let r = f(&zz);
    let mut out = vec![0.0; a.len() * b.len()];
    let d = &r.eps1eps2;
    for i in 0..a.len() {
        for j in 0..b.len() {
            out[i * b.len() + j] = d[i][j];
        }
    }
    out
}

impl<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel> Dynamics for GaitModel<S, M, P, C> {
    fn n_states(&self) -> usize {
        self.layout().n_states()
    }
    fn n_controls(&self) -> usize {
        self.n_muscles()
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
    /// Kinematic rows read `q'` and `v`; the equations of motion all of `q`, `v`, `v'` and
    /// (the rows of a leg's hip, knee and ankle) the fibre length, its rate and the activation
    /// of the leg's muscles; a muscle's contraction row its fibre length, rate, activation and
    /// leg angles; an activation row its activation, rate and excitation.
    fn sparsity(&self) -> Option<Vec<(usize, usize)>> {
        let l = self.layout();
        let (n, ns) = (l.n_dof, l.n_states());
        let mut s = Vec::new();
        for j in 0..n {
            s.push((j, ns + j));
            s.push((j, n + j));
        }
        for r in n..2 * n {
            for c in (0..2 * n).chain(ns + n..ns + 2 * n) {
                s.push((r, c));
            }
        }
        for i in 0..self.n_muscles() {
            let inputs = muscle_inputs(l, i);
            for a in l.angles_of(i) {
                s.extend(inputs[..3].iter().map(|&c| (n + a, c)));
            }
            s.extend(inputs.iter().map(|&c| (l.lce() + i, c)));
            s.extend(activation_inputs(l, i).iter().map(|&c| (l.act() + i, c)));
        }
        Some(s)
    }
    /// Separate dual-number passes over the independent parts of the model, in the order of
    /// [`Dynamics::sparsity`]: 9-direction passes of the skeleton with contact over `q`, `v`
    /// and `v'`, one 6-direction pass per muscle (its contraction row and its moments in the
    /// equations of motion; the moments' angle derivatives add to the skeleton's), one
    /// 3-direction pass per activation row. The gait tests check this against a dense
    /// dual-number Jacobian of [`GaitModel::residual`].
    fn residual_jacobian(
        &self,
        x: &[f64],
        xdot: &[f64],
        u: &[f64],
        _p: &[f64],
        values: &mut [f64],
    ) -> bool {
        let l = self.layout();
        let n = l.n_dof;
        values.iter_mut().for_each(|v| *v = 0.0);
        for j in 0..n {
            values[2 * j] = 1.0;
            values[2 * j + 1] = -1.0;
        }
        // Equations of motion without muscles: row r, column t of [q | v | v'] at
        // eom + 3 n r + t.
        let eom = 2 * n;
        type D9 = Dual<9>;
        let mech: Vec<f64> = x[..2 * n].iter().chain(&xdot[n..2 * n]).copied().collect();
        for c0 in (0..3 * n).step_by(9) {
            let z: Vec<D9> = mech
                .iter()
                .enumerate()
                .map(|(t, &v)| {
                    let d = D9::from(v);
                    if t >= c0 && t < c0 + 9 {
                        d.derivative(t - c0)
                    } else {
                        d
                    }
                })
                .collect();
            let mut out = vec![D9::from(0.0); n];
            self.mechanical_residual(&z[..n], &z[n..2 * n], &z[2 * n..], &mut out);
            for (r, o) in out.iter().enumerate() {
                let d = &o.eps;
                for t in c0..(c0 + 9).min(3 * n) {
                    values[eom + 3 * n * r + t] += d[t - c0];
                }
            }
        }
        // Muscles: 18 entries each after the equations of motion.
        type D6 = Dual<6>;
        type D3 = Dual<3>;
        let ns = l.n_states();
        for (i, &ui) in u.iter().enumerate().take(self.n_muscles()) {
            let v = muscle_inputs(l, i);
            let zz: Vec<f64> = v
                .iter()
                .map(|&k| if k < ns { x[k] } else { xdot[k - ns] })
                .collect();
            let w: Vec<D6> = (0..6).map(|k| D6::from(zz[k]).derivative(k)).collect();
            let pm = self.muscle(i);
            let angles = [w[3], w[4], w[5]];
            let lmt = pm.path.length(&angles);
            let f = pm.muscle.force(w[0], w[1], lmt, w[2]);
            let mut arms = [D6::from(0.0); 3];
            pm.path.moment_arms(&angles, &mut arms);
            let c = pm.muscle.contraction_residual(w[0], w[1], lmt, w[2]);
            let base = eom + 3 * n * n + 18 * i;
            let leg = l.angles_of(i);
            for j in 0..3 {
                let moment = -(arms[j] * f);
                let d = &moment.eps;
                for k in 0..3 {
                    values[base + 3 * j + k] += d[k];
                }
                for k in 0..3 {
                    values[eom + 3 * n * leg[j] + leg[k]] += d[3 + k];
                }
            }
            let d = &c.eps;
            for k in 0..6 {
                values[base + 9 + k] += d[k];
            }
            let act = l.act() + i;
            let a: Vec<D3> = [x[act], xdot[act], ui]
                .iter()
                .enumerate()
                .map(|(k, &val)| D3::from(val).derivative(k))
                .collect();
            let r = pm.muscle.activation_residual(a[0], a[1], a[2]);
            let d = &r.eps;
            for k in 0..3 {
                values[base + 15 + k] += d[k];
            }
        }
        true
    }
    /// The mechanical blocks (`mech_pairs`), then per muscle the 6 x 6 triangle of its inputs
    /// (fibre length, its rate, activation, the three leg angles), then per activation row the
    /// 3 x 3 triangle of activation, its rate and excitation; entries repeat across blocks and
    /// sum.
    fn hessian_sparsity(&self) -> Option<Vec<(usize, usize)>> {
        let l = self.layout();
        let n = l.n_dof;
        let mut s = Vec::new();
        for (a, b) in mech_pairs(l) {
            for i in 0..n {
                for j in 0..n {
                    if a != b || j <= i {
                        s.push((a + i, b + j));
                    }
                }
            }
        }
        for i in 0..self.n_muscles() {
            let v = muscle_inputs(l, i);
            for p in 0..6 {
                for q in 0..=p {
                    s.push((v[p].max(v[q]), v[p].min(v[q])));
                }
            }
        }
        for i in 0..self.n_muscles() {
            let v = activation_inputs(l, i);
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
        let l = self.layout();
        let (n, ns) = (l.n_dof, l.n_states());
        let mut b = vec![(0..2 * n).chain(ns + n..ns + 2 * n).collect::<Vec<_>>()];
        b.extend((0..self.n_muscles()).map(|i| muscle_inputs(l, i).to_vec()));
        b.extend((0..self.n_muscles()).map(|i| activation_inputs(l, i).to_vec()));
        Some(b)
    }
    /// Separate hyper-dual passes over the independent parts of the model, in the order of
    /// [`Dynamics::hessian_sparsity`]:
    /// * the skeleton (virtual power of its equations of motion, [`Skeleton::virtual_power`]):
    ///   its root translations and their rates enter only linearly, so the `(q, q)`, `(v, q)`
    ///   and `(v, v)` blocks need passes over the other coordinates only (chunks of 7); the
    ///   `(v', q)` block is the `q`-Jacobian of `D(q) mu` ([`Skeleton::mass_matrix_times`]),
    ///   by first-order dual passes;
    /// * each contact body: passes over the coordinates that move it (chunks of 6), through the
    ///   chain to that body only, once for its motion and virtual velocity
    ///   ([`Skeleton::body_motion_and_velocity_of`]);
    /// * one 6 x 6 pass per muscle (contraction row plus its moments), one 3 x 3 pass per
    ///   activation row.
    ///
    /// The residual is linear in the muscle and contact forces, so these parts add up to the
    /// Hessian of the whole residual; the gait tests check this against a dense hyper-dual
    /// Hessian of [`GaitModel::residual`].
    fn lagrangian_hessian(
        &self,
        x: &[f64],
        xdot: &[f64],
        u: &[f64],
        _p: &[f64],
        mu: &[f64],
        values: &mut [f64],
    ) -> bool {
        let l = self.layout();
        let (n, ns) = (l.n_dof, l.n_states());
        let mut z = Vec::with_capacity(2 * ns + u.len());
        z.extend_from_slice(x);
        z.extend_from_slice(xdot);
        z.extend_from_slice(u);
        let pairs = mech_pairs(l);
        let mut block_start = [0usize; 4];
        let mut pos = 0;
        for (k, (a, b)) in pairs.into_iter().enumerate() {
            block_start[k] = pos;
            pos += if a == b { n * (n + 1) / 2 } else { n * n };
        }
        values[..pos].iter_mut().for_each(|v| *v = 0.0);
        let slot = |pair: usize, i: usize, j: usize| {
            let (a, b) = pairs[pair];
            if a == b {
                let (i, j) = (i.max(j), i.min(j));
                block_start[pair] + i * (i + 1) / 2 + j
            } else {
                block_start[pair] + i * n + j
            }
        };
        // [q | v | v'], the mechanical part's inputs.
        let mech: Vec<f64> = z[..2 * n]
            .iter()
            .chain(&z[ns + n..ns + 2 * n])
            .copied()
            .collect();
        self.skeleton_hessian(&mech, mu, &mut |pair, i, j, v| {
            values[slot(pair, i, j)] += v
        });
        self.contact_hessian(&mech, mu, &mut |pair, i, j, v| {
            values[slot(pair, i, j)] += v
        });
        // Muscles and activations, each over its own inputs.
        let local6: Vec<usize> = (0..6).collect();
        let local3: Vec<usize> = (0..3).collect();
        for i in 0..self.n_muscles() {
            let v = muscle_inputs(l, i);
            let zi: Vec<f64> = v.iter().map(|&k| z[k]).collect();
            let h = hd_pass::<6, 6>(&zi, &local6, &local6, |w| {
                self.muscle_lagrangian(i, w[0], w[1], w[2], [w[3], w[4], w[5]], mu)
            });
            for p in 0..6 {
                for q in 0..=p {
                    values[pos] = h[p * 6 + q];
                    pos += 1;
                }
            }
        }
        for i in 0..self.n_muscles() {
            let v = activation_inputs(l, i);
            let zi: Vec<f64> = v.iter().map(|&k| z[k]).collect();
            let m = &self.muscle(i).muscle;
            let h = hd_pass::<3, 3>(&zi, &local3, &local3, |w| {
                m.activation_residual(w[0], w[1], w[2]) * mu[l.act() + i]
            });
            for p in 0..3 {
                for q in 0..=p {
                    values[pos] = h[p * 3 + q];
                    pos += 1;
                }
            }
        }
        true
    }
}

impl<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel> GaitModel<S, M, P, C> {
    /// The equations of motion without the muscles, `D v' + C v + G - Q_passive - Q_contact`
    /// (the rows `n..2n` of [`GaitModel::residual`] with zero muscle forces).
    fn mechanical_residual<D: Scalar>(&self, q: &[D], v: &[D], vd: &[D], out: &mut [D]) {
        let states = self.skeleton.body_states(q, v);
        let mut applied = vec![D::from(0.0); q.len()];
        self.add_contact_forces_with_states(&states, &mut applied);
        self.skeleton
            .dynamics_residual_with_states(&states, q, v, vd, &applied, out);
    }

    /// Second derivatives of the skeleton's Lagrangian part (see
    /// [`Dynamics::lagrangian_hessian`]) at `mech = [q | v | v']`, passed as
    /// `(pair, i, j, value)` in coordinates.
    fn skeleton_hessian(
        &self,
        mech: &[f64],
        mu: &[f64],
        add: &mut dyn FnMut(usize, usize, usize, f64),
    ) {
        let l = self.layout();
        let n = l.n_dof;
        let angles: Vec<usize> = (0..n)
            .filter(|j| !l.root_translations.contains(j))
            .collect();
        let ang = chunks(&angles, 7);
        let z = mech;
        let lag = |w: &[HyperDual<7, 7>]| {
            self.skeleton_lagrangian(&w[..n], &w[n..2 * n], &w[2 * n..], mu)
        };
        position_velocity_passes::<7>(z, n, &ang, lag, add);
        // The `(v', q)` block: the virtual power is linear in `v'` with coefficient `D(q) mu`
        // (Skeleton::mass_matrix_times), so the block is the `q`-Jacobian of `D(q) mu`, one
        // first-order dual pass per chunk of angles.
        let virt: Vec<D7> = mu[n..2 * n].iter().map(|&m| D7::from(m)).collect();
        for qb in &ang {
            let mut q: Vec<D7> = z[..n].iter().map(|&v| D7::from(v)).collect();
            for (k, &j) in qb.iter().enumerate() {
                q[j] = q[j].derivative(k);
            }
            for (i, dm) in self
                .skeleton
                .mass_matrix_times(&q, &virt)
                .iter()
                .enumerate()
            {
                let d = &dm.eps;
                for (k, &jb) in qb.iter().enumerate() {
                    add(3, i, jb, d[k]);
                }
            }
        }
    }

    /// Second derivatives of each contact body's Lagrangian part in the `(q, q)`, `(v, q)` and
    /// `(v, v)` blocks at `mech = [q | v | v']`, over the coordinates that move the body.
    fn contact_hessian(
        &self,
        mech: &[f64],
        mu: &[f64],
        add: &mut dyn FnMut(usize, usize, usize, f64),
    ) {
        let l = self.layout();
        let n = l.n_dof;
        let z = mech;
        for (body, coords) in &l.contact_body_coordinates {
            if self.contact_inactive(*body, &z[..n], &z[n..2 * n]) {
                continue; // every point's force is the constant zero: no second derivatives
            }
            let cs = chunks(coords, 6);
            let lag =
                |w: &[HyperDual<6, 6>]| self.contact_lagrangian(*body, &w[..n], &w[n..2 * n], mu);
            position_velocity_passes::<6>(z, n, &cs, lag, add);
        }
    }

    /// `sum_j mu_{n+j} (D v' + C v + G - Q_passive)_j`: the skeleton's equations of motion
    /// (without muscles and contact) contracted with their multipliers, computed as virtual
    /// power with the multipliers as virtual velocity ([`Skeleton::virtual_power`]) from
    /// Jacobian-free kinematics: the same value as contracting the residual, at a fraction of the
    /// cost in hyper-dual arithmetic.
    fn skeleton_lagrangian<D: Scalar>(&self, q: &[D], v: &[D], vd: &[D], mu: &[f64]) -> D {
        let n = q.len();
        let virt_rate: Vec<D> = mu[n..2 * n].iter().map(|&m| D::from(m)).collect();
        self.skeleton.virtual_power(q, v, vd, &virt_rate)
    }

    /// Whether every contact point of `body` is inactive at `(q, v)`
    /// ([`ContactModel::point_is_inactive`]; in f64, one kinematic chain).
    fn contact_inactive(&self, body: usize, q: &[f64], v: &[f64]) -> bool {
        let slot = self.layout().contact_slot(body);
        let points = self.contact.points_on(slot);
        if points.is_empty() {
            return true;
        }
        let real = self.skeleton.body_motion_of(body, q, v);
        points.iter().enumerate().all(|(k, &local)| {
            let (_, position, velocity) = point_motion(&real, local);
            self.contact.point_is_inactive(slot, k, position, velocity)
        })
    }

    /// `-sum_j mu_{n+j} (Q_contact of one body)_j = -sum_k F_k . J_k mu`: the body's contact
    /// forces against the virtual velocity of their points.
    fn contact_lagrangian<D: Scalar>(&self, body: usize, q: &[D], v: &[D], mu: &[f64]) -> D {
        let n = q.len();
        let virt_rate: Vec<D> = mu[n..2 * n].iter().map(|&m| D::from(m)).collect();
        let (real, virt) = self
            .skeleton
            .body_motion_and_velocity_of(body, q, v, &virt_rate);
        let mut l = D::from(0.0);
        let slot = self.layout().contact_slot(body);
        for (k, &local) in self.contact.points_on(slot).iter().enumerate() {
            // one `q`: both motions share the point's offset
            let (r, position, velocity) = point_motion(&real, local);
            let w = virt.at(r);
            let f = self.contact.point_force_on(slot, k, position, velocity);
            l -= f[0] * w[0] + f[1] * w[1];
        }
        l
    }

    /// Muscle `i`'s share: its contraction row and its moments in the equations of motion,
    /// `mu_c c_i - sum_j mu_{n+j} r_ij F_i`.
    fn muscle_lagrangian<D: Scalar>(
        &self,
        i: usize,
        lce: D,
        lce_dot: D,
        act: D,
        angles: [D; 3],
        mu: &[f64],
    ) -> D {
        let l = self.layout();
        let pm = self.muscle(i);
        let lmt = pm.path.length(&angles);
        let f = pm.muscle.force(lce, lce_dot, lmt, act);
        let mut arms = [D::from(0.0); 3];
        pm.path.moment_arms(&angles, &mut arms);
        let mut s = pm.muscle.contraction_residual(lce, lce_dot, lmt, act) * mu[l.lce() + i];
        for (j, c) in l.angles_of(i).into_iter().enumerate() {
            s -= arms[j] * f * mu[l.n_dof + c];
        }
        s
    }
}

/// The world-frame offset from the body's origin, position and velocity of the body-fixed
/// point `local` (m) of a body in motion (planar rigid-body kinematics).
fn point_motion<D: Scalar>(real: &BodyState<D>, local: [f64; 2]) -> ([D; 2], [D; 2], [D; 2]) {
    let r = real.offset(local);
    let o = &real.origin.position;
    let position = [o[0] + r[0], o[1] + r[1]];
    (r, position, real.velocity().at(r))
}

/// The model's derivatives compiled here for the two built-in models ([`crate::GaitModel`] and
/// [`crate::model::ToesModel`]), so that the crates that use them (the gait tests, `gaitpred`
/// and everything above it) link to one copy in builds that share generic instances (rustc's
/// default at `opt-level` 0 and 1: the workspace's dev and test profiles) instead of compiling
/// their own. Compiled in builds with debug assertions only; optimised builds do not share
/// instances. See `gaitpred::instances` and docs/performance.md ("Build and test time (CI)").
/// The count is the only use.
#[cfg(debug_assertions)]
#[doc(hidden)]
pub fn builtin_model_instances() -> usize {
    macro_rules! instances {
        ($m:ty) => {
            [
                <$m as Dynamics>::residual::<f64> as *const (),
                <$m as Dynamics>::residual_jacobian as *const (),
                <$m as Dynamics>::lagrangian_hessian as *const (),
                <$m>::residual::<f64> as *const (),
                <$m>::foot_forces::<f64> as *const (),
            ]
        };
    }
    let paper = instances!(crate::GaitModel);
    let toes = instances!(crate::model::ToesModel);
    // Every address is read (none is null), so that no optimisation can drop the references
    // as dead code, and the instances with them.
    paper
        .iter()
        .chain(toes.iter())
        .filter(|p| !p.is_null())
        .count()
}
