//! Derivatives of the transcribed NLP against central finite differences.
#![allow(clippy::needless_range_loop)]
use collocation::*;
use num_dual::DualNum;

struct Cart;
impl Dynamics for Cart {
    fn n_states(&self) -> usize {
        3
    }
    fn n_controls(&self) -> usize {
        2
    }
    fn n_parameters(&self) -> usize {
        1
    }
    fn state_names(&self) -> Vec<String> {
        vec!["a".into(), "b".into(), "c".into()]
    }
    fn control_names(&self) -> Vec<String> {
        vec!["u".into(), "v".into()]
    }
    fn residual<D: DualNum<Primitive = f64> + Copy>(
        &self,
        x: &[D],
        xd: &[D],
        u: &[D],
        p: &[D],
        out: &mut [D],
    ) {
        out[0] = xd[0] * (x[1] * x[1] + 1.0) - x[2].sin() * u[0];
        out[1] = xd[1] - x[0] * x[2] * p[0] + u[1].exp();
        out[2] = xd[2] * x[0].cos() + (xd[1] * u[0]).tanh() - p[0] * p[0];
    }
    fn sparsity(&self) -> Option<Vec<(usize, usize)>> {
        // columns [x0 x1 x2 | xd0 xd1 xd2 | u0 u1 | p0]
        Some(vec![
            (0, 1),
            (0, 2),
            (0, 3),
            (0, 6),
            (1, 0),
            (1, 2),
            (1, 4),
            (1, 7),
            (1, 8),
            (2, 0),
            (2, 5),
            (2, 4),
            (2, 6),
            (2, 8),
        ])
    }
}
/// [`Cart`] with its residual Jacobian supplied (by dual numbers, entry by entry of its
/// sparsity): the transcription then takes the defect's derivatives from the model and only
/// the node part (path rows, costs) by its own dual passes, term by term.
struct CartWithJacobian;
impl Dynamics for CartWithJacobian {
    fn n_states(&self) -> usize {
        Cart.n_states()
    }
    fn n_controls(&self) -> usize {
        Cart.n_controls()
    }
    fn n_parameters(&self) -> usize {
        Cart.n_parameters()
    }
    fn state_names(&self) -> Vec<String> {
        Cart.state_names()
    }
    fn control_names(&self) -> Vec<String> {
        Cart.control_names()
    }
    fn residual<D: DualNum<Primitive = f64> + Copy>(
        &self,
        x: &[D],
        xd: &[D],
        u: &[D],
        p: &[D],
        out: &mut [D],
    ) {
        Cart.residual(x, xd, u, p, out)
    }
    fn sparsity(&self) -> Option<Vec<(usize, usize)>> {
        Cart.sparsity()
    }
    fn residual_jacobian(
        &self,
        x: &[f64],
        xdot: &[f64],
        u: &[f64],
        p: &[f64],
        values: &mut [f64],
    ) -> bool {
        use num_dual::Dual64;
        let z: Vec<f64> = x.iter().chain(xdot).chain(u).chain(p).copied().collect();
        for (v, &(r, c)) in values.iter_mut().zip(&Cart.sparsity().unwrap()) {
            let zd: Vec<Dual64> = z
                .iter()
                .enumerate()
                .map(|(i, &w)| {
                    if i == c {
                        Dual64::from(w).derivative()
                    } else {
                        Dual64::from(w)
                    }
                })
                .collect();
            let mut out = vec![Dual64::from(0.0); 3];
            Cart.residual(&zd[0..3], &zd[3..6], &zd[6..8], &zd[8..9], &mut out);
            *v = out[r].eps;
        }
        true
    }
}
struct Cost;
impl RunningCost for Cost {
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, x: &[D], u: &[D], p: &[D]) -> D {
        u[0] * u[0] * x[1] + (u[1] * x[0]).sin() + p[0] * x[2]
    }
}
/// A running cost that declares its dependencies (`x1`, `u0`, `p0` of `[x | u | p]`): its
/// Hessian is a block of those inputs only, overlapping the dense cost's.
struct SparseCost;
impl RunningCost for SparseCost {
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, x: &[D], u: &[D], p: &[D]) -> D {
        x[1] * x[1] * u[0] + (p[0] * u[0]).sin()
    }
    fn dependencies(&self) -> Option<Vec<usize>> {
        Some(vec![1, 3, 5])
    }
}
/// A running cost of the state derivatives `xdot_0`, `xdot_2` (the backward difference
/// quotient, through both nodes and the free duration) besides `x1` and `u1`.
struct RateCost;
impl RunningCost for RateCost {
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, _x: &[D], _u: &[D], _p: &[D]) -> D {
        unreachable!("a cost with rate dependencies is evaluated by eval_with_rates")
    }
    fn dependencies(&self) -> Option<Vec<usize>> {
        Some(vec![1, 4])
    }
    fn rate_dependencies(&self) -> Vec<usize> {
        vec![0, 2]
    }
    fn eval_with_rates<D: DualNum<Primitive = f64> + Copy>(
        &self,
        _node: usize,
        _n_intervals: usize,
        x: &[D],
        xdot: &[D],
        u: &[D],
        _p: &[D],
    ) -> D {
        xdot[0] * xdot[0] * x[1] + (xdot[2] * u[1]).sin() + xdot[2] * 0.3
    }
}
struct Path;
impl PathConstraint for Path {
    fn n_rows(&self) -> usize {
        1
    }
    fn bounds(&self) -> Bounds {
        Bounds::uniform(1, -1.0, 1.0)
    }
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, x: &[D], u: &[D], _p: &[D], out: &mut [D]) {
        out[0] = x[0] * u[1] + x[2] * x[2];
    }
}
struct End;
impl EndpointConstraint for End {
    fn n_rows(&self) -> usize {
        1
    }
    fn bounds(&self) -> Bounds {
        Bounds::uniform(1, 0.0, 0.0)
    }
    fn eval<D: DualNum<Primitive = f64> + Copy>(
        &self,
        a: &[D],
        b: &[D],
        p: &[D],
        t: D,
        out: &mut [D],
    ) {
        out[0] = a[0] * b[1] - t * p[0];
    }
}
struct EndCost;
impl EndpointCost for EndCost {
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, a: &[D], b: &[D], _p: &[D], t: D) -> D {
        (b[2] - a[1]).powi(2) * t
    }
}

fn check<S: Transcription>(scheme: S, averaged: bool, rates: bool) {
    check_model(Cart, scheme, averaged, rates);
}

fn check_model<M: Dynamics, S: Transcription>(model: M, scheme: S, averaged: bool, rates: bool) {
    let n = 4;
    let mut ocp = Ocp::new(model, scheme, n);
    if rates {
        ocp = ocp.add_running_cost(0.9, RateCost);
    }
    let ocp = ocp
        .with_duration(Duration::Free {
            lower: 0.5,
            upper: 2.0,
        })
        .add_running_cost(0.7, Cost)
        .add_running_cost(0.4, SparseCost)
        .with_time_averaged_running_cost(averaged)
        .add_path_constraint(Path)
        .add_endpoint_constraint(End)
        .add_endpoint_cost(1.3, EndCost)
        .add_linear_endpoint_constraint(
            LinearEndpointConstraint::periodic(3).with_shift(0, 0.2, 0.5),
        );
    let nlp = ocp.transcribe().unwrap();
    let nv = nlp.n_variables();
    let nc = nlp.n_constraints();
    // A deterministic "random" point.
    let x: Vec<f64> = (0..nv)
        .map(|i| 0.3 + 0.5 * ((i as f64) * 1.7).sin())
        .collect();
    let lam: Vec<f64> = (0..nc)
        .map(|j| 0.4 * ((j as f64) * 0.9 + 0.3).cos())
        .collect();
    let sigma = 0.8;
    let eps = 1e-6;
    // Gradient.
    let mut g = vec![0.0; nv];
    nlp.gradient(&x, &mut g);
    for i in 0..nv {
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[i] += eps;
        xm[i] -= eps;
        let fd = (nlp.objective(&xp) - nlp.objective(&xm)) / (2.0 * eps);
        assert!(
            (fd - g[i]).abs() < 1e-6 * (1.0 + fd.abs()),
            "grad {i}: {fd} vs {}",
            g[i]
        );
    }
    // Jacobian (dense comparison, including structural zeros).
    let js = nlp.jacobian_structure();
    let mut jv = vec![0.0; js.len()];
    nlp.jacobian_values(&x, &mut jv);
    let mut jd = vec![vec![0.0; nv]; nc];
    for (k, &(r, c)) in js.iter().enumerate() {
        jd[r][c] += jv[k];
    }
    for i in 0..nv {
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[i] += eps;
        xm[i] -= eps;
        let (mut cp, mut cm) = (vec![0.0; nc], vec![0.0; nc]);
        nlp.constraints(&xp, &mut cp);
        nlp.constraints(&xm, &mut cm);
        for r in 0..nc {
            let fd = (cp[r] - cm[r]) / (2.0 * eps);
            assert!(
                (fd - jd[r][i]).abs() < 1e-6 * (1.0 + fd.abs()),
                "J[{r}][{i}] ({}): {fd} vs {}",
                nlp.constraint_names()[r],
                jd[r][i]
            );
        }
    }
    // Hessian of the Lagrangian vs differences of its gradient.
    let hs = nlp.hessian_structure().unwrap();
    let mut hv = vec![0.0; hs.len()];
    nlp.hessian_values(&x, sigma, &lam, &mut hv);
    let mut hd = vec![vec![0.0; nv]; nv];
    for (k, &(r, c)) in hs.iter().enumerate() {
        hd[r][c] += hv[k];
        if r != c {
            hd[c][r] += hv[k];
        }
    }
    let lag_grad = |x: &[f64]| {
        let mut g = vec![0.0; nv];
        nlp.gradient(x, &mut g);
        g.iter_mut().for_each(|v| *v *= sigma);
        let mut jv = vec![0.0; js.len()];
        nlp.jacobian_values(x, &mut jv);
        for (k, &(r, c)) in js.iter().enumerate() {
            g[c] += jv[k] * lam[r];
        }
        g
    };
    for i in 0..nv {
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[i] += eps;
        xm[i] -= eps;
        let (gp, gm) = (lag_grad(&xp), lag_grad(&xm));
        for j in 0..nv {
            let fd = (gp[j] - gm[j]) / (2.0 * eps);
            assert!(
                (fd - hd[j][i]).abs() < 2e-5 * (1.0 + fd.abs()),
                "H[{j}][{i}]: {fd} vs {}",
                hd[j][i]
            );
        }
    }
    // Element gradients sum to the Lagrangian gradient minus the (constant) linear rows.
    let elements = nlp.elements().unwrap();
    let mut out: Vec<Vec<f64>> = elements.iter().map(|e| vec![0.0; e.len()]).collect();
    nlp.element_gradients(&x, sigma, &lam, &mut out);
    let mut total = vec![0.0; nv];
    for (e, g) in elements.iter().zip(&out) {
        for (q, &v) in e.iter().enumerate() {
            total[v] += g[q];
        }
    }
    let full = lag_grad(&x);
    let mut linear_part = vec![0.0; nv];
    for (k, &(r, c)) in js.iter().enumerate() {
        if nlp.constraint_names()[r].starts_with("periodicity") {
            linear_part[c] += jv[k] * lam[r];
        }
    }
    for i in 0..nv {
        assert!(
            (total[i] + linear_part[i] - full[i]).abs() < 1e-10 * (1.0 + full[i].abs()),
            "element gradient {i}"
        );
    }
}

#[test]
fn backward_euler_derivatives_match_finite_differences() {
    check(BackwardEuler, false, true);
    check(BackwardEuler, true, true);
    check_model(CartWithJacobian, BackwardEuler, false, true);
    check_model(CartWithJacobian, BackwardEuler, true, true);
}

#[test]
fn midpoint_derivatives_match_finite_differences() {
    check(Midpoint, true, false);
    check_model(CartWithJacobian, Midpoint, true, false);
}

/// A running cost of the state derivatives needs a scheme that gives node 0 no weight: the
/// midpoint rule's trapezoidal quadrature weights it, so the transcription says why it refuses.
#[test]
fn a_rate_cost_under_the_midpoint_rule_is_refused_with_the_reason() {
    let err = Ocp::new(Cart, Midpoint, 4)
        .add_running_cost(1.0, RateCost)
        .transcribe()
        .err()
        .expect("refused");
    let text = err.to_string();
    assert!(
        text.contains("running cost 0 rate dependencies") && text.contains("node 0"),
        "{text}"
    );
}

/// The convexified Hessian is positive semidefinite (the exact one of this nonconvex problem is
/// not), and for a problem whose curvature is already convex it equals the exact Hessian.
#[test]
fn convexified_hessian_is_psd_and_exact_where_convex() {
    let dense = |nlp: &dyn Nlp, x: &[f64], lam: &[f64], cvx: bool| {
        let nv = nlp.n_variables();
        let hs = nlp.hessian_structure().unwrap();
        let mut hv = vec![0.0; hs.len()];
        if cvx {
            assert!(nlp.convexified_hessian_values(x, 1.0, lam, &mut hv));
        } else {
            nlp.hessian_values(x, 1.0, lam, &mut hv);
        }
        let mut m = nalgebra::DMatrix::<f64>::zeros(nv, nv);
        for (k, &(r, c)) in hs.iter().enumerate() {
            m[(r, c)] += hv[k];
            if r != c {
                m[(c, r)] += hv[k];
            }
        }
        m
    };
    let ocp = Ocp::new(Cart, BackwardEuler, 4)
        .with_duration(Duration::Free {
            lower: 0.5,
            upper: 2.0,
        })
        .add_running_cost(0.7, Cost)
        .add_path_constraint(Path)
        .add_endpoint_constraint(End)
        .add_endpoint_cost(1.3, EndCost);
    let nlp = ocp.transcribe().unwrap();
    let x: Vec<f64> = (0..nlp.n_variables())
        .map(|i| 0.3 + 0.5 * ((i as f64) * 1.7).sin())
        .collect();
    let lam: Vec<f64> = (0..nlp.n_constraints())
        .map(|j| ((j as f64) * 0.9).cos())
        .collect();
    let exact_min = dense(&nlp, &x, &lam, false).symmetric_eigenvalues().min();
    let cvx = dense(&nlp, &x, &lam, true);
    let cvx_min = cvx.symmetric_eigenvalues().min();
    assert!(
        exact_min < -1e-3,
        "exact Hessian unexpectedly convex: {exact_min}"
    );
    assert!(
        cvx_min > -1e-9 * cvx.norm(),
        "convexified Hessian has eigenvalue {cvx_min}"
    );

    // Linear dynamics with a convex cost, fixed duration: nothing to convexify.
    struct Di;
    impl Dynamics for Di {
        fn n_states(&self) -> usize {
            2
        }
        fn n_controls(&self) -> usize {
            1
        }
        fn state_names(&self) -> Vec<String> {
            vec!["p".into(), "v".into()]
        }
        fn control_names(&self) -> Vec<String> {
            vec!["u".into()]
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
            out[1] = xd[1] - u[0];
        }
    }
    struct Effort;
    impl RunningCost for Effort {
        fn eval<D: DualNum<Primitive = f64> + Copy>(&self, x: &[D], u: &[D], _p: &[D]) -> D {
            u[0] * u[0] + (x[0] * x[0]) * 0.1
        }
    }
    let ocp = Ocp::new(Di, BackwardEuler, 5)
        .with_duration(Duration::Fixed(1.0))
        .add_running_cost(1.0, Effort)
        .with_time_averaged_running_cost(true);
    let nlp = ocp.transcribe().unwrap();
    let x: Vec<f64> = (0..nlp.n_variables()).map(|i| (i as f64).sin()).collect();
    let lam: Vec<f64> = (0..nlp.n_constraints()).map(|j| (j as f64).cos()).collect();
    let mut d = dense(&nlp, &x, &lam, false) - dense(&nlp, &x, &lam, true);
    // The duration is fixed (a variable with equal bounds that the solver removes); the
    // convexified Hessian drops its coupling with the states, so compare without it.
    let t = nlp
        .variable_names()
        .iter()
        .position(|v| v == "duration")
        .unwrap();
    d.row_mut(t).fill(0.0);
    d.column_mut(t).fill(0.0);
    assert!(
        d.amax() < 1e-12,
        "convexified differs from exact by {}",
        d.amax()
    );
}
