//! Skeleton tests: mass matrix and bias forces against the kinetic energy (Lagrange's route),
//! energy conservation, kinematics against finite differences, exact derivatives, bad input.

use approx::assert_relative_eq;
use lowlimb_dyn::{
    BodyParams, PassiveJointParams, Permuted, SevenSegment, Skeleton, SkeletonError, MOON_GRAVITY,
    N_DOF,
};
use num_dual::Dual64;
use proptest::prelude::*;

fn passive_free() -> SevenSegment {
    SevenSegment::paper_default()
        .with_passive(PassiveJointParams::none())
        .unwrap()
}

/// A coordinate order unlike the paper's (roots, legs and trunk interleaved): the generic
/// checks below run on both numberings, and [`Permuted`] is itself checked against the
/// paper's skeleton.
const ORDER: [usize; 9] = [4, 0, 8, 2, 6, 1, 3, 7, 5];

fn permuted(s: SevenSegment) -> Permuted<SevenSegment> {
    Permuted::new(s, ORDER.to_vec()).unwrap()
}

fn arb_state() -> impl Strategy<Value = (Vec<f64>, Vec<f64>)> {
    (
        proptest::collection::vec(-1.5f64..1.5, N_DOF),
        proptest::collection::vec(-3.0f64..3.0, N_DOF),
    )
}

fn unit_n(n: usize, i: usize) -> Vec<f64> {
    let mut e = vec![0.0; n];
    e[i] = 1.0;
    e
}

fn add(a: &[f64], b: &[f64], s: f64) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x + s * y).collect()
}

/// `(D(q) qd)_i` from the kinetic energy alone: K is quadratic in qd, so
/// `K(qd + e_i) - K(qd) - K(e_i) = e_i^T D qd` exactly.
fn momentum_from_energy<S: Skeleton>(m: &S, q: &[f64], qd: &[f64]) -> Vec<f64> {
    let n = m.n_dof();
    (0..n)
        .map(|i| {
            m.kinetic_energy(q, &add(qd, &unit_n(n, i), 1.0))
                - m.kinetic_energy(q, qd)
                - m.kinetic_energy(q, &unit_n(n, i))
        })
        .collect()
}

/// D(q) is symmetric positive definite and equals the Hessian of the kinetic energy in qd.
fn check_mass_matrix<S: Skeleton>(m: &S, q: &[f64]) -> Result<(), TestCaseError> {
    let n = m.n_dof();
    let mut d = vec![0.0; n * n];
    m.mass_matrix(q, &mut d);
    for i in 0..n {
        for j in 0..n {
            prop_assert!((d[i * n + j] - d[j * n + i]).abs() < 1e-12);
            // K(e_i + e_j) - K(e_i) - K(e_j) = D_ij (exact for a quadratic form)
            let eij = add(&unit_n(n, i), &unit_n(n, j), 1.0);
            let dij = if i == j {
                2.0 * m.kinetic_energy(q, &unit_n(n, i))
            } else {
                m.kinetic_energy(q, &eij)
                    - m.kinetic_energy(q, &unit_n(n, i))
                    - m.kinetic_energy(q, &unit_n(n, j))
            };
            prop_assert!((d[i * n + j] - dij).abs() < 1e-10 * (1.0 + dij.abs()));
        }
    }
    let dm = nalgebra::DMatrix::from_row_slice(n, n, &d);
    let eig = dm.symmetric_eigen();
    prop_assert!(
        eig.eigenvalues.min() > 1e-4,
        "min eigenvalue {}",
        eig.eigenvalues.min()
    );
    Ok(())
}

/// C(q, qd) qd + G(q) equals Lagrange's d/dt(dK/dqd) - dK/dq + dV/dq, computed from the
/// energies only by finite differences (an independent route to Eq. 13-17).
fn check_bias_forces<S: Skeleton>(m: &S, q: &[f64], qd: &[f64]) -> Result<(), TestCaseError> {
    let n = m.n_dof();
    let mut bias = vec![0.0; n];
    m.bias_forces(q, qd, &mut bias);
    let h = 1e-5;
    // d/dt (D qd) at constant qd (qdd = 0): derivative along q' = qd
    let pp = momentum_from_energy(m, &add(q, qd, h), qd);
    let pm = momentum_from_energy(m, &add(q, qd, -h), qd);
    for i in 0..n {
        let dp_dt = (pp[i] - pm[i]) / (2.0 * h);
        let dk_dq = (m.kinetic_energy(&add(q, &unit_n(n, i), h), qd)
            - m.kinetic_energy(&add(q, &unit_n(n, i), -h), qd))
            / (2.0 * h);
        let dv_dq = (m.potential_energy(&add(q, &unit_n(n, i), h))
            - m.potential_energy(&add(q, &unit_n(n, i), -h)))
            / (2.0 * h);
        let lagrange = dp_dt - dk_dq + dv_dq;
        prop_assert!(
            (bias[i] - lagrange).abs() < 1e-5 * (1.0 + lagrange.abs()),
            "coord {i}: {} vs {}",
            bias[i],
            lagrange
        );
    }
    Ok(())
}

/// Point kinematics: velocity = J qd, J = d position/dq, bias acceleration = J' qd.
fn check_point_kinematics<S: Skeleton>(
    m: &S,
    q: &[f64],
    qd: &[f64],
    l: [f64; 2],
) -> Result<(), TestCaseError> {
    let n = m.n_dof();
    let h = 1e-6;
    for b in 0..m.body_names().len() {
        let p = m.body_states(q, qd)[b].point(l);
        for c in 0..2 {
            let v: f64 = (0..n).map(|k| p.jacobian[c][k] * qd[k]).sum();
            prop_assert!((v - p.velocity[c]).abs() < 1e-12);
            for k in 0..n {
                let fp = m.body_states(&add(q, &unit_n(n, k), h), qd)[b]
                    .point(l)
                    .position[c];
                let fm = m.body_states(&add(q, &unit_n(n, k), -h), qd)[b]
                    .point(l)
                    .position[c];
                prop_assert!((p.jacobian[c][k] - (fp - fm) / (2.0 * h)).abs() < 1e-7);
            }
            // J' qd = d/dt(J) qd along q' = qd
            let vp = m.body_states(&add(q, qd, h), qd)[b].point(l).velocity[c];
            let vm = m.body_states(&add(q, qd, -h), qd)[b].point(l).velocity[c];
            prop_assert!(
                (p.bias_acceleration[c] - (vp - vm) / (2.0 * h)).abs()
                    < 1e-6 * (1.0 + p.bias_acceleration[c].abs())
            );
        }
    }
    Ok(())
}

/// Dual-number Jacobian of the equations-of-motion residual equals central differences.
/// `limits` are the passive range-of-motion limits of (hip, knee, ankle): the penalty is C1
/// (not C2) there, so the central differences are kept off those kinks.
fn check_residual_derivatives<S: Skeleton>(
    m: &S,
    limits: [[f64; 2]; 3],
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> Result<(), TestCaseError> {
    let n = m.n_dof();
    for leg in m.legs() {
        for (j, c) in [leg.hip, leg.knee, leg.ankle].into_iter().enumerate() {
            prop_assume!(limits[j].iter().all(|l| (q[c] - l).abs() > 1e-4));
        }
    }
    let tau = vec![0.0; n];
    let f = |q: &[f64], qd: &[f64], qdd: &[f64]| {
        let mut r = vec![0.0; n];
        m.dynamics_residual(q, qd, qdd, &tau, &mut r);
        r
    };
    let lift = |v: &[f64]| v.iter().map(|&x| Dual64::from(x)).collect::<Vec<_>>();
    let (q, qd, qdd) = (q.to_vec(), qd.to_vec(), qdd.to_vec());
    for which in 0..3 {
        for k in 0..n {
            let (mut qq, mut vv, mut aa) = (lift(&q), lift(&qd), lift(&qdd));
            let target = [&mut qq, &mut vv, &mut aa];
            let base = [&q, &qd, &qdd][which][k];
            target[which][k] = Dual64::from_re(base).derivative();
            let mut r = vec![Dual64::from(0.0); n];
            m.dynamics_residual(&qq, &vv, &aa, &lift(&tau), &mut r);
            let h = 1e-6;
            let mut plus = [q.clone(), qd.clone(), qdd.clone()];
            let mut minus = plus.clone();
            plus[which][k] += h;
            minus[which][k] -= h;
            let fp = f(&plus[0], &plus[1], &plus[2]);
            let fm = f(&minus[0], &minus[1], &minus[2]);
            for i in 0..n {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                let d = r[i].eps;
                // relative 1e-6, plus the round-off of the difference quotient (|f| eps / h)
                let roundoff = 1e-15 * fp[i].abs().max(fm[i].abs()) / h;
                prop_assert!(
                    (d - fd).abs() <= 1e-6 * d.abs().max(fd.abs()).max(1.0) + roundoff,
                    "d r{i}/d x{which},{k}: {d} vs {fd}"
                );
            }
            // the value part is the f64 residual
            prop_assert!((r[0].re - f(&q, &qd, &qdd)[0]).abs() < 1e-12);
        }
    }
    Ok(())
}

/// The one-pass residual equals `D q'' + C q' + G - Q_passive - applied` assembled from the
/// separately tested mass matrix and bias forces.
fn check_residual_assembly<S: Skeleton>(
    m: &S,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    tau: &[f64],
) -> Result<(), TestCaseError> {
    let n = m.n_dof();
    let mut d = vec![0.0; n * n];
    m.mass_matrix(q, &mut d);
    let mut bias = vec![0.0; n];
    m.bias_forces(q, qd, &mut bias);
    let mut passive = vec![0.0; n];
    m.add_passive_forces(q, qd, &mut passive);
    let mut r = vec![0.0; n];
    m.dynamics_residual(q, qd, qdd, tau, &mut r);
    for i in 0..n {
        let want: f64 =
            (0..n).map(|j| d[i * n + j] * qdd[j]).sum::<f64>() + bias[i] - passive[i] - tau[i];
        prop_assert!(
            (r[i] - want).abs() < 1e-9 * (1.0 + want.abs()),
            "row {i}: {} vs {want}",
            r[i]
        );
    }
    Ok(())
}

/// The virtual power, computed without Jacobians or the mass matrix, equals the virtual
/// velocity times the residual assembled from the mass matrix and bias forces; the
/// Jacobian-free body motion (of all bodies, and of each alone) has the same positions,
/// velocities and accelerations; `D(q) x` without the mass matrix equals the product with it
/// and the change of the virtual power with `q''`.
fn check_virtual_power<S: Skeleton>(
    m: &S,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
    dq: &[f64],
) -> Result<(), TestCaseError> {
    let n = m.n_dof();
    let mut d = vec![0.0; n * n];
    m.mass_matrix(q, &mut d);
    let mut bias = vec![0.0; n];
    m.bias_forces(q, qd, &mut bias);
    let mut passive = vec![0.0; n];
    m.add_passive_forces(q, qd, &mut passive);
    let want: f64 = (0..n)
        .map(|i| {
            dq[i] * ((0..n).map(|j| d[i * n + j] * qdd[j]).sum::<f64>() + bias[i] - passive[i])
        })
        .sum();
    let p = m.virtual_power(q, qd, qdd, dq);
    prop_assert!(
        (p - want).abs() < 1e-9 * (1.0 + want.abs()),
        "{p} vs {want}"
    );
    for (i, (a, b)) in m
        .body_states(q, qd)
        .iter()
        .zip(m.body_motion(q, qd).iter())
        .enumerate()
    {
        let (pa, pb) = (a.point([0.05, -0.1]), b.point([0.05, -0.1]));
        // one body's motion alone
        let c = m.body_motion_of(i, q, qd);
        // with, from the same chain, its velocity for other rates: those of the motion at dq
        let (c2, v2) = m.body_motion_and_velocity_of(i, q, qd, dq);
        let at_dq = m.body_motion(q, dq)[i].velocity();
        prop_assert_eq!(c2.angle, c.angle);
        prop_assert_eq!(c2.origin.velocity, c.origin.velocity);
        prop_assert_eq!(v2.angular, at_dq.angular);
        for k in 0..2 {
            prop_assert!(
                (v2.origin[k] - at_dq.origin[k]).abs() < 1e-12 * (1.0 + at_dq.origin[k].abs())
            );
        }
        let pc = c.point([0.05, -0.1]);
        prop_assert_eq!(a.angle, c.angle);
        prop_assert_eq!(a.angular_velocity, c.angular_velocity);
        for k in 0..2 {
            prop_assert_eq!(pa.position[k], pb.position[k]);
            prop_assert_eq!(pa.velocity[k], pb.velocity[k]);
            prop_assert_eq!(pa.bias_acceleration[k], pb.bias_acceleration[k]);
            prop_assert_eq!(pa.position[k], pc.position[k]);
            prop_assert_eq!(pa.velocity[k], pc.velocity[k]);
            prop_assert_eq!(pa.bias_acceleration[k], pc.bias_acceleration[k]);
        }
    }
    // D(q) x against the mass matrix, and against the virtual power, which is linear in q''
    // with coefficient D(q) dq (no Jacobian is formed on that route).
    let dx = m.mass_matrix_times(q, dq);
    let zero = vec![0.0; n];
    let p0 = m.virtual_power(q, qd, &zero, dq);
    for i in 0..n {
        let from_d: f64 = (0..n).map(|j| d[i * n + j] * dq[j]).sum();
        let from_power = m.virtual_power(q, qd, &unit_n(n, i), dq) - p0;
        prop_assert!(
            (dx[i] - from_d).abs() < 1e-10 * (1.0 + from_d.abs()),
            "{} vs {from_d}",
            dx[i]
        );
        prop_assert!(
            (dx[i] - from_power).abs() < 1e-9 * (1.0 + from_power.abs()),
            "{} vs {from_power}",
            dx[i]
        );
    }
    Ok(())
}

fn limits(m: &SevenSegment) -> [[f64; 2]; 3] {
    let p = m.passive();
    [p.hip_range_rad, p.knee_range_rad, p.ankle_range_rad]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn mass_matrix_spd_and_equal_to_energy_hessian((q, _qd) in arb_state()) {
        check_mass_matrix(&passive_free(), &q)?;
        check_mass_matrix(&permuted(passive_free()), &q)?;
    }

    #[test]
    fn bias_forces_match_lagrange_route((q, qd) in arb_state()) {
        check_bias_forces(&passive_free(), &q, &qd)?;
        check_bias_forces(&permuted(passive_free()), &q, &qd)?;
    }

    #[test]
    fn point_kinematics_consistent((q, qd) in arb_state(), lx in -0.2f64..0.2, ly in -0.3f64..0.3) {
        check_point_kinematics(&passive_free(), &q, &qd, [lx, ly])?;
        check_point_kinematics(&permuted(passive_free()), &q, &qd, [lx, ly])?;
    }

    #[test]
    fn dynamics_residual_dual_jacobian_matches_fd((q, qd) in arb_state(), qdd in proptest::collection::vec(-5.0f64..5.0, 9)) {
        let m = SevenSegment::paper_default();
        check_residual_derivatives(&m, limits(&m), &q, &qd, &qdd)?;
        check_residual_derivatives(&permuted(m.clone()), limits(&m), &q, &qd, &qdd)?;
    }

    #[test]
    fn dynamics_residual_equals_assembled_equations((q, qd) in arb_state(),
        qdd in proptest::collection::vec(-5.0f64..5.0, 9), tau in proptest::collection::vec(-50.0f64..50.0, 9)) {
        check_residual_assembly(&SevenSegment::paper_default(), &q, &qd, &qdd, &tau)?;
        check_residual_assembly(&permuted(SevenSegment::paper_default()), &q, &qd, &qdd, &tau)?;
    }

    #[test]
    fn virtual_power_equals_virtual_velocity_times_equations((q, qd) in arb_state(),
        qdd in proptest::collection::vec(-5.0f64..5.0, 9), dq in proptest::collection::vec(-3.0f64..3.0, 9)) {
        check_virtual_power(&SevenSegment::paper_default(), &q, &qd, &qdd, &dq)?;
        check_virtual_power(&permuted(SevenSegment::paper_default()), &q, &qd, &qdd, &dq)?;
    }

    /// The permuted skeleton is the same mechanism: its residual at permuted arguments is the
    /// permuted residual of the paper's skeleton, its legs name the same coordinates, and a
    /// body's position does not depend on the numbering.
    #[test]
    fn permuted_skeleton_is_the_same_mechanism((q, qd) in arb_state(),
        qdd in proptest::collection::vec(-5.0f64..5.0, 9), tau in proptest::collection::vec(-50.0f64..50.0, 9)) {
        let inner = SevenSegment::paper_default();
        let outer = permuted(inner.clone());
        let mut r_in = vec![0.0; 9];
        inner.dynamics_residual(&q, &qd, &qdd, &tau, &mut r_in);
        // outer coordinate k is inner coordinate ORDER[k]
        let pick = |v: &[f64]| ORDER.iter().map(|&i| v[i]).collect::<Vec<_>>();
        let mut r_out = vec![0.0; 9];
        outer.dynamics_residual(&pick(&q), &pick(&qd), &pick(&qdd), &pick(&tau), &mut r_out);
        for k in 0..9 {
            prop_assert!((r_out[k] - r_in[ORDER[k]]).abs() < 1e-10 * (1.0 + r_in[ORDER[k]].abs()));
        }
        let (a, b) = (inner.body_states(&q, &qd), outer.body_states(&pick(&q), &pick(&qd)));
        for (sa, sb) in a.iter().zip(&b) {
            prop_assert_eq!(sa.origin.position, sb.origin.position);
            prop_assert_eq!(sa.angle, sb.angle);
        }
        for (li, lo) in inner.legs().iter().zip(outer.legs()) {
            prop_assert_eq!(ORDER[lo.hip], li.hip);
            prop_assert_eq!(ORDER[lo.knee], li.knee);
            prop_assert_eq!(ORDER[lo.ankle], li.ankle);
        }
        let roots = outer.root_translations();
        prop_assert_eq!(roots.len(), 2);
        for (ri, ro) in inner.root_translations().iter().zip(roots) {
            prop_assert_eq!(ORDER[ro], *ri);
        }
        prop_assert!(outer.clone().hiding_root_translations().root_translations().is_empty());
        prop_assert_eq!(outer.coordinate_names()[0].clone(), inner.coordinate_names()[ORDER[0]].clone());
    }
}

fn rk4_energy_drift<S: Skeleton>(m: &S, q0: Vec<f64>, qd0: Vec<f64>, t_end: f64, dt: f64) -> f64 {
    let n = m.n_dof();
    let rhs = |x: &[f64]| -> Vec<f64> {
        let a = m.forward_dynamics(&x[..n], &x[n..], &vec![0.0; n]).unwrap();
        x[n..].iter().copied().chain(a).collect()
    };
    let energy = |x: &[f64]| m.kinetic_energy(&x[..n], &x[n..]) + m.potential_energy(&x[..n]);
    let mut x: Vec<f64> = q0.into_iter().chain(qd0).collect();
    let e0 = energy(&x);
    let scale = e0.abs().max(m.kinetic_energy(&x[..n], &x[n..]));
    let mut worst = 0.0f64;
    let steps = (t_end / dt).round() as usize;
    for _ in 0..steps {
        let k1 = rhs(&x);
        let k2 = rhs(&add(&x, &k1, dt / 2.0));
        let k3 = rhs(&add(&x, &k2, dt / 2.0));
        let k4 = rhs(&add(&x, &k3, dt));
        for i in 0..2 * n {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        worst = worst.max((energy(&x) - e0).abs() / scale);
    }
    worst
}

#[test]
fn passive_skeleton_conserves_energy() {
    // no muscles, no contact, no damping, no passive moments: K + V constant (Earth and Moon)
    let m = passive_free();
    let q0 = vec![0.1, 1.0, 0.2, 0.5, 0.8, -0.3, -0.4, 0.2, 0.4];
    let qd0 = vec![1.0, 0.5, -1.0, 2.0, -3.0, 4.0, 1.0, 2.0, -2.0];
    let drift = rk4_energy_drift(&m, q0.clone(), qd0.clone(), 1.0, 1e-4);
    assert!(drift < 1e-8, "relative energy drift {drift}");
    let moon = m.clone().with_gravity(MOON_GRAVITY).unwrap();
    assert!(rk4_energy_drift(&moon, q0.clone(), qd0.clone(), 1.0, 1e-4) < 1e-8);
    // the second skeleton: the same motion in permuted coordinates
    let p = permuted(m.clone());
    let drift = rk4_energy_drift(&p, p.from_inner(&q0), p.from_inner(&qd0), 1.0, 1e-4);
    assert!(drift < 1e-8, "permuted: relative energy drift {drift}");
    // a real check that the test can fail: with joint damping, energy is not conserved
    let damped = SevenSegment::paper_default();
    assert!(rk4_energy_drift(&damped, q0, qd0, 1.0, 1e-4) > 1e-3);
}

#[test]
fn gravity_term_is_weight_and_total_mass_is_70kg() {
    let m = SevenSegment::paper_default();
    assert_relative_eq!(m.total_mass_kg(), 70.0, max_relative = 1e-12);
    let lit = SevenSegment::new(
        BodyParams::paper_table1_literal(),
        PassiveJointParams::default(),
        9.81,
    )
    .unwrap();
    assert_relative_eq!(lit.total_mass_kg(), 57.12, max_relative = 1e-9);
    let q = m.standing_pose();
    let mut g = vec![0.0; 9];
    m.bias_forces(&q, &[0.0; 9], &mut g);
    assert_relative_eq!(g[1], 70.0 * 9.81, max_relative = 1e-12);
    assert!(g[0].abs() < 1e-12);
    // free fall: the hip accelerates at -g when nothing acts (posture-independent)
    let free = passive_free().with_gravity(MOON_GRAVITY).unwrap();
    let a = free
        .forward_dynamics(
            &[0.0, 1.0, 0.3, 0.2, 0.5, 0.1, -0.2, 0.1, 0.0],
            &[0.0; 9],
            &[0.0; 9],
        )
        .unwrap();
    // the whole-body CM falls at g; check with the CM acceleration J_cm qdd (qd = 0)
    let qq = [0.0, 1.0, 0.3, 0.2, 0.5, 0.1, -0.2, 0.1, 0.0];
    let st = free.body_states(&qq, &[0.0; 9]);
    let mut acc_y = 0.0;
    for (b, s) in st.iter().enumerate() {
        let (mass, com, _) = free.body_inertia(b);
        let p = s.point(com);
        acc_y += mass * (0..9).map(|k| p.jacobian[1][k] * a[k]).sum::<f64>();
    }
    assert_relative_eq!(
        acc_y / free.total_mass_kg(),
        -MOON_GRAVITY,
        max_relative = 1e-9
    );
}

#[test]
fn standing_pose_puts_soles_on_ground() {
    let m = SevenSegment::paper_default();
    let q = m.standing_pose();
    let st = m.body_states(&q, &[0.0; 9]);
    let sole = &m.body().sole;
    for foot in [3, 6] {
        for x in [sole.heel_x_m, sole.toe_x_m] {
            assert!(st[foot].point([x, sole.sole_y_m]).position[1].abs() < 1e-12);
        }
    }
    // knee flexion moves the ankle backward (relative to a straight leg) and up
    let mut qf = q.clone();
    qf[4] = 0.5;
    let ankle = m.body_states(&qf, &[0.0; 9])[2].origin.position;
    let knee_ankle = m.body_states(&qf, &[0.0; 9])[3].origin.position;
    assert!(
        knee_ankle[0] < 0.0 && knee_ankle[1] > q[1] - 0.495 - 0.397,
        "{ankle:?}"
    );
}

#[test]
fn passive_moments_push_back_into_range() {
    let m = SevenSegment::paper_default();
    let mut out = vec![0.0; 9];
    let mut q = vec![0.0; 9];
    q[4] = -0.1; // knee hyperextended
    q[5] = 1.2; // ankle beyond 60 deg dorsiflexion
    m.add_passive_forces(&q, &[0.0; 9], &mut out);
    assert!(out[4] > 0.0 && out[5] < 0.0);
    let want = 10_000.0 * 0.1f64.powi(2) + 0.1; // limit + linear stiffness
    assert_relative_eq!(out[4], want, max_relative = 1e-12);
    assert_eq!(out[0], 0.0);
}

#[test]
fn bad_input_is_a_named_error() {
    let mut b = BodyParams::paper_default();
    b.thigh.mass_kg = -1.0;
    let e = SevenSegment::new(b, PassiveJointParams::default(), 9.81).unwrap_err();
    assert!(e.to_string().contains("thigh.mass_kg"), "{e}");
    let mut b = BodyParams::paper_default();
    b.shank.length_m = f64::NAN;
    assert!(matches!(
        SevenSegment::new(b, PassiveJointParams::default(), 9.81),
        Err(SkeletonError::NotFinite { .. })
    ));
    let mut b = BodyParams::paper_default();
    b.foot.inertia_kg_m2 = 0.0;
    assert!(SevenSegment::new(b, PassiveJointParams::default(), 9.81).is_err());
    let e = SevenSegment::paper_default()
        .with_gravity(-1.0)
        .unwrap_err();
    assert!(e.to_string().contains("gravity_m_s2"));
    assert!(SevenSegment::paper_default()
        .with_gravity(f64::INFINITY)
        .is_err());
    let p = PassiveJointParams {
        knee_range_rad: [1.0, 0.5],
        ..Default::default()
    };
    assert!(matches!(
        SevenSegment::paper_default().with_passive(p),
        Err(SkeletonError::BadRange { .. })
    ));
    let e = SevenSegment::paper_default()
        .forward_dynamics(&[0.0; 3], &[0.0; 9], &[0.0; 9])
        .unwrap_err();
    assert!(matches!(e, SkeletonError::Dimension { field: "q", .. }));
    let mut q = SevenSegment::paper_default().standing_pose();
    q[2] = f64::NAN;
    assert!(SevenSegment::paper_default()
        .forward_dynamics(&q, &[0.0; 9], &[0.0; 9])
        .is_err());
}

#[test]
fn permuted_rejects_an_order_that_is_not_a_permutation() {
    let e = Permuted::new(SevenSegment::paper_default(), vec![0, 1, 2]).unwrap_err();
    assert!(matches!(
        e,
        SkeletonError::Dimension {
            field: "order",
            expected: 9,
            got: 3
        }
    ));
    let e = Permuted::new(
        SevenSegment::paper_default(),
        vec![0, 1, 2, 3, 4, 5, 6, 7, 7],
    )
    .unwrap_err();
    assert!(
        matches!(e, SkeletonError::NotPermutation { n: 9, .. }),
        "{e}"
    );
    assert!(e.to_string().contains("[0, 1, 2, 3, 4, 5, 6, 7, 7]"), "{e}");
}

// ---- the second skeleton: feet with toes (issue 12) ----

fn toes_free() -> lowlimb_dyn::FootWithToes {
    lowlimb_dyn::FootWithToes::new(
        passive_free(),
        lowlimb_dyn::ToeParams {
            mtp_stiffness_nm_per_rad: 0.0,
            mtp_damping_nms_per_rad: 0.0,
            ..lowlimb_dyn::ToeParams::default()
        },
    )
    .unwrap()
}

fn arb_toes_state() -> impl Strategy<Value = (Vec<f64>, Vec<f64>)> {
    (
        proptest::collection::vec(-1.5f64..1.5, 11),
        proptest::collection::vec(-3.0f64..3.0, 11),
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn toes_skeleton_passes_the_skeleton_checks((q, qd) in arb_toes_state(),
        qdd in proptest::collection::vec(-5.0f64..5.0, 11),
        tau in proptest::collection::vec(-50.0f64..50.0, 11),
        lx in -0.2f64..0.2, ly in -0.3f64..0.3) {
        let free = toes_free();
        check_mass_matrix(&free, &q)?;
        check_bias_forces(&free, &q, &qd)?;
        check_point_kinematics(&free, &q, &qd, [lx, ly])?;
        let full = lowlimb_dyn::FootWithToes::paper_default();
        check_residual_derivatives(&full, limits(full.base()), &q, &qd, &qdd)?;
        check_residual_assembly(&full, &q, &qd, &qdd, &tau)?;
        check_virtual_power(&full, &q, &qd, &qdd, &tau)?;
    }
}

#[test]
fn toes_skeleton_conserves_energy_and_keeps_the_70kg_subject() {
    let m = toes_free();
    let q0 = vec![0.1, 1.0, 0.2, 0.5, 0.8, -0.3, 0.4, -0.4, 0.2, 0.4, -0.2];
    let qd0 = vec![1.0, 0.5, -1.0, 2.0, -3.0, 4.0, 3.0, 1.0, 2.0, -2.0, -4.0];
    let drift = rk4_energy_drift(&m, q0.clone(), qd0.clone(), 1.0, 1e-4);
    assert!(drift < 1e-8, "relative energy drift {drift}");
    // the MTP spring-damper dissipates: energy is then not conserved
    let damped =
        lowlimb_dyn::FootWithToes::new(passive_free(), lowlimb_dyn::ToeParams::default()).unwrap();
    assert!(rk4_energy_drift(&damped, q0, qd0, 1.0, 1e-4) > 1e-6);
    // same total mass as the paper's model; the hindfoot and toes make up its foot
    let seven = SevenSegment::paper_default();
    assert_relative_eq!(
        m.total_mass_kg(),
        seven.total_mass_kg(),
        max_relative = 1e-12
    );
    assert_relative_eq!(m.total_mass_kg(), 70.0, max_relative = 1e-9);
    let (h, t) = m.segments();
    assert_relative_eq!(
        h.mass_kg + t.mass_kg,
        seven.body().foot.mass_kg,
        max_relative = 1e-12
    );
    // standing: soles (hindfoot and toes) on the ground line
    let q = m.standing_pose();
    let st = m.body_states(&q, &[0.0; 11]);
    let sole = seven.body().sole.clone();
    let heel = st[3].point([sole.heel_x_m, sole.sole_y_m]).position;
    let tip = st[4].point([sole.toe_x_m - m.mtp_point()[0], 0.0]).position;
    assert!(
        heel[1].abs() < 1e-12 && tip[1].abs() < 1e-12,
        "{heel:?} {tip:?}"
    );
    // with the toes straight, the toe tip is where the paper's foot has it
    let seven_tip = seven.body_states(&seven.standing_pose(), &[0.0; 9])[3]
        .point([sole.toe_x_m, sole.sole_y_m])
        .position;
    assert!((tip[0] - seven_tip[0]).abs() < 1e-12);
    // a positive MTP angle lifts the toe tip (dorsiflexion)
    let mut qq = q.clone();
    qq[6] = 0.3;
    let lifted = m.body_states(&qq, &[0.0; 11])[4]
        .point([sole.toe_x_m - m.mtp_point()[0], 0.0])
        .position;
    assert!(lifted[1] > 0.01, "{lifted:?}");
    // the passive MTP moment opposes the angle: 25 N m/rad
    let full = lowlimb_dyn::FootWithToes::paper_default();
    let mut out = vec![0.0; 11];
    full.add_passive_forces(&qq, &[0.0; 11], &mut out);
    assert_relative_eq!(out[6], -25.0 * 0.3, max_relative = 1e-12);
    // bad toes data are named errors
    let bad = lowlimb_dyn::FootWithToes::new(
        SevenSegment::paper_default(),
        lowlimb_dyn::ToeParams {
            toe_mass_fraction: 1.5,
            ..lowlimb_dyn::ToeParams::default()
        },
    )
    .unwrap_err();
    assert!(bad.to_string().contains("toe_mass_fraction"), "{bad}");
}

/// `at_gravity` changes gravity and nothing else: at rest the bias forces are `G(q)`, linear in
/// `g`, so they scale by `g'/g`; the mass matrix is unchanged (every skeleton, including the
/// permuted one and the foot with toes). A negative gravity is refused.
#[test]
fn at_gravity_scales_the_gravity_forces_only() {
    fn check<S: Skeleton>(s: &S) {
        let g = s.gravity_m_s2();
        let other = s.at_gravity(MOON_GRAVITY).expect("built-in skeletons can");
        assert_eq!(other.gravity_m_s2(), MOON_GRAVITY);
        let n = s.n_dof();
        let q: Vec<f64> = (0..n).map(|j| 0.1 + 0.07 * j as f64).collect();
        let rest = vec![0.0; n];
        let (mut b1, mut b2) = (vec![0.0; n], vec![0.0; n]);
        s.bias_forces(&q, &rest, &mut b1);
        other.bias_forces(&q, &rest, &mut b2);
        let scale = b1.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        assert!(scale > 1.0);
        for (a, b) in b1.iter().zip(&b2) {
            assert!(
                (b - a * MOON_GRAVITY / g).abs() <= 1e-12 * scale,
                "{b} vs {a}"
            );
        }
        let (mut m1, mut m2) = (vec![0.0; n * n], vec![0.0; n * n]);
        s.mass_matrix(&q, &mut m1);
        other.mass_matrix(&q, &mut m2);
        assert_eq!(m1, m2);
        assert!(s.at_gravity(-1.0).is_none());
    }
    check(&SevenSegment::paper_default());
    check(&permuted(SevenSegment::paper_default()));
    check(&lowlimb_dyn::FootWithToes::paper_default());
}
