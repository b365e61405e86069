//! LQR against closed forms: the scalar discrete algebraic Riccati equation, the continuous
//! double integrator's gains as the step goes to zero, the cost identity `J = x0^T P_0 x0` of
//! the finite horizon; the backward-Euler step linearisation against finite differences of the
//! integrator's own step map.
use collocation::*;
use nalgebra::DMatrix;
use num_dual::DualNum;

fn scalar(a: f64, b: f64) -> StepLinearization {
    StepLinearization {
        a: DMatrix::from_element(1, 1, a),
        b: DMatrix::from_element(1, 1, b),
    }
}

/// `x+ = a x + b u`, cost `q x^2 + r u^2`: `P` is the positive root of
/// `b^2 P^2 + (r - q b^2 - a^2 r) P - q r = 0`, `K = a b P / (r + b^2 P)`.
#[test]
fn periodic_sweep_of_a_constant_system_solves_the_scalar_dare() {
    for &(a, b, q, r) in &[
        (1.2, 0.5, 1.0, 0.3),
        (0.9, 2.0, 0.1, 4.0),
        (-1.5, 1.0, 2.0, 1.0),
    ] {
        let c = r - q * b * b - a * a * r;
        let p = (-c + (c * c + 4.0 * b * b * q * r).sqrt()) / (2.0 * b * b);
        let k = a * b * p / (r + b * b * p);
        let steps = vec![scalar(a, b); 7];
        let q_m = DMatrix::from_element(1, 1, q);
        let r_m = DMatrix::from_element(1, 1, r);
        let sol = periodic_lqr(&steps, &q_m, &r_m, &PeriodicLqrSettings::default()).unwrap();
        assert!(sol.converged, "{a} {b}: change {}", sol.change);
        for kk in &sol.gains {
            assert!(
                (kk[(0, 0)] - k).abs() < 1e-8 * (1.0 + k.abs()),
                "{} vs {k}",
                kk[(0, 0)]
            );
        }
        assert!((sol.cost_to_go[0][(0, 0)] - p).abs() < 1e-8 * (1.0 + p));
        // the closed loop is stable
        let rho = spectral_radius(&closed_loop_monodromy(&steps, &sol.gains));
        let expected = (a - b * k).abs().powi(7);
        assert!(
            rho < 1.0 && (rho - expected).abs() < 1e-8 * expected,
            "{rho} vs {expected}"
        );
    }
}

/// `x'' = u` with cost `int q1 x^2 + q2 v^2 + r u^2 dt`: the continuous algebraic Riccati
/// equation gives `K = [sqrt(q1/r), sqrt(q2/r + 2 sqrt(q1/r))]`. The exact zero-order-hold
/// discretisation with `Q h`, `R h` approaches it as `h -> 0` (error O(h)).
#[test]
fn double_integrator_gains_approach_the_continuous_closed_form() {
    let (q1, q2, r) = (4.0, 1.0, 0.25);
    let k_exact = [(q1 / r).sqrt(), (q2 / r + 2.0 * (q1 / r).sqrt()).sqrt()];
    let mut errors = Vec::new();
    for h in [4e-3, 1e-3] {
        let step = StepLinearization {
            a: DMatrix::from_row_slice(2, 2, &[1.0, h, 0.0, 1.0]),
            b: DMatrix::from_row_slice(2, 1, &[0.5 * h * h, h]),
        };
        let n = (2.0 / h) as usize; // one "period" of 2 s of a constant system
        let steps = vec![step; n];
        let q = DMatrix::from_row_slice(2, 2, &[q1 * h, 0.0, 0.0, q2 * h]);
        let rr = DMatrix::from_element(1, 1, r * h);
        let sol = periodic_lqr(&steps, &q, &rr, &PeriodicLqrSettings::default()).unwrap();
        assert!(sol.converged);
        let k = &sol.gains[0];
        let err = (0..2)
            .map(|j| ((k[(0, j)] - k_exact[j]) / k_exact[j]).abs())
            .fold(0.0, f64::max);
        errors.push(err);
    }
    assert!(errors[1] < 5e-3, "relative gain error {errors:?}");
    // first order in h: four times smaller step, about four times smaller error
    let ratio = errors[0] / errors[1];
    assert!((3.0..5.0).contains(&ratio), "error ratio {ratio}");
}

/// Finite horizon on a time-varying system: the closed loop's cost from `x0` equals
/// `x0^T P_0 x0`, and any perturbation of the gains costs more (optimality).
#[test]
fn finite_horizon_cost_identity_and_optimality() {
    let steps: Vec<StepLinearization> = (0..12)
        .map(|k| {
            let t = k as f64 * 0.3;
            StepLinearization {
                a: DMatrix::from_row_slice(2, 2, &[1.0 + 0.1 * t.sin(), 0.2, -0.3, 0.95]),
                b: DMatrix::from_row_slice(2, 1, &[0.0, 0.5 + 0.2 * t.cos()]),
            }
        })
        .collect();
    let q = DMatrix::from_row_slice(2, 2, &[2.0, 0.3, 0.3, 1.0]);
    let r = DMatrix::from_element(1, 1, 0.7);
    let terminal = DMatrix::from_row_slice(2, 2, &[5.0, 0.0, 0.0, 3.0]);
    let sol = finite_horizon_lqr(&steps, &q, &r, &terminal).unwrap();
    let x0 = nalgebra::DVector::from_vec(vec![1.0, -0.5]);
    let cost = |gains: &[DMatrix<f64>]| {
        let mut x = x0.clone();
        let mut j = 0.0;
        for (s, k) in steps.iter().zip(gains) {
            let u = -(k * &x);
            j += (x.transpose() * &q * &x)[0] + (u.transpose() * &r * &u)[0];
            x = &s.a * &x + &s.b * u;
        }
        j + (x.transpose() * &terminal * &x)[0]
    };
    let predicted = (x0.transpose() * &sol.cost_to_go[0] * &x0)[0];
    let j = cost(&sol.gains);
    assert!(
        (j - predicted).abs() < 1e-10 * predicted,
        "{j} vs {predicted}"
    );
    for k in 0..steps.len() {
        for d in [-0.05, 0.05] {
            let mut g = sol.gains.clone();
            g[k][(0, 1)] += d;
            assert!(cost(&g) > j, "perturbing gain {k} lowered the cost");
        }
    }
}

/// A pendulum with a nonlinear implicit mass term, torque input.
struct Pendulum;
impl Dynamics for Pendulum {
    fn n_states(&self) -> usize {
        2
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn state_names(&self) -> Vec<String> {
        vec!["angle".into(), "speed".into()]
    }
    fn control_names(&self) -> Vec<String> {
        vec!["torque".into()]
    }
    fn residual<D: DualNum<Primitive = f64> + Copy>(
        &self,
        x: &[D],
        xd: &[D],
        u: &[D],
        _p: &[D],
        out: &mut [D],
    ) {
        out[0] = xd[0] - x[1];
        out[1] = xd[1] * (x[0].cos() * 0.3 + 1.0) + x[0].sin() * 9.81 + x[1] * 0.2 - u[0];
    }
}

/// The integrator's backward-Euler step map from `x0` under `u` over `h`.
fn step_map(x0: &[f64], u: f64, h: f64) -> Vec<f64> {
    let settings = IntegratorSettings {
        step: h,
        order: BdfOrder::One,
        residual_tolerance: 1e-13,
        step_tolerance: 1e-15,
        ..Default::default()
    };
    let res = integrate(
        &Pendulum,
        x0,
        &[],
        0.0,
        h,
        &settings,
        &mut |_, _| vec![u],
        &mut |_, _| None,
    )
    .unwrap();
    assert_eq!(res.steps, 1);
    res.states[1].clone()
}

#[test]
fn step_linearization_matches_finite_differences_of_the_step_map() {
    let (x0, u, h) = ([0.7, -1.3], 0.4, 0.02);
    let x1 = step_map(&x0, u, h);
    let lin = backward_euler_step(&Pendulum, &x0, &x1, &[u], &[], h).unwrap();
    let e = 1e-6;
    for j in 0..2 {
        let (mut xp, mut xm) = (x0, x0);
        xp[j] += e;
        xm[j] -= e;
        let (fp, fm) = (step_map(&xp, u, h), step_map(&xm, u, h));
        for i in 0..2 {
            let fd = (fp[i] - fm[i]) / (2.0 * e);
            assert!(
                (lin.a[(i, j)] - fd).abs() < 1e-7,
                "A[{i},{j}] {} vs {fd}",
                lin.a[(i, j)]
            );
        }
    }
    let (fp, fm) = (step_map(&x0, u + e, h), step_map(&x0, u - e, h));
    for i in 0..2 {
        let fd = (fp[i] - fm[i]) / (2.0 * e);
        assert!(
            (lin.b[(i, 0)] - fd).abs() < 1e-7,
            "B[{i}] {} vs {fd}",
            lin.b[(i, 0)]
        );
    }
    // the Jacobians themselves against central differences of the residual
    let xd = [(x1[0] - x0[0]) / h, (x1[1] - x0[1]) / h];
    let jac = residual_jacobians(&Pendulum, &x1, &xd, &[u], &[]).unwrap();
    let f = |x: &[f64], xd: &[f64], u: f64| {
        let mut out = [0.0; 2];
        Pendulum.residual(x, xd, &[u], &[], &mut out);
        out
    };
    for j in 0..2 {
        let mut xp = x1.clone();
        let mut xm = x1.clone();
        xp[j] += e;
        xm[j] -= e;
        let (a, b) = (f(&xp, &xd, u), f(&xm, &xd, u));
        for i in 0..2 {
            assert!((jac.x[(i, j)] - (a[i] - b[i]) / (2.0 * e)).abs() < 1e-7);
        }
    }
    assert!((jac.u[(1, 0)] + 1.0).abs() < 1e-14 && jac.u[(0, 0)] == 0.0);
}

#[test]
fn step_linearization_errors_are_named() {
    let e = backward_euler_step(&Pendulum, &[0.0, 0.0], &[0.0, 0.0], &[0.0], &[], 0.0).unwrap_err();
    assert!(e.to_string().contains('h'));
    let e = backward_euler_step(&Pendulum, &[0.0], &[0.0, 0.0], &[0.0], &[], 0.1).unwrap_err();
    assert!(e.to_string().contains("x_prev"));
    let e = residual_jacobians(&Pendulum, &[f64::NAN, 0.0], &[0.0, 0.0], &[0.0], &[]).unwrap_err();
    assert!(e.to_string().contains("x[0]"));
}

/// An unstabilisable system (an unstable mode no input reaches, with cost on it) is an error,
/// not a silently divergent gain.
#[test]
fn unstabilisable_system_is_reported() {
    let step = StepLinearization {
        a: DMatrix::from_row_slice(2, 2, &[2.0, 0.0, 0.0, 0.5]),
        b: DMatrix::from_row_slice(2, 1, &[0.0, 1.0]),
    };
    let q = DMatrix::identity(2, 2);
    let r = DMatrix::from_element(1, 1, 1.0);
    let settings = PeriodicLqrSettings {
        max_sweeps: 2000,
        ..Default::default()
    };
    match periodic_lqr(&vec![step; 5], &q, &r, &settings) {
        Err(e) => {
            assert!(e.to_string().contains("stabilisable") || e.to_string().contains("diverged"))
        }
        Ok(sol) => assert!(!sol.converged, "converged on an unstabilisable system"),
    }
}
