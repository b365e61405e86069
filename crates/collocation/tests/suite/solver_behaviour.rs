//! Behaviour of the interior-point method on problems built to exercise one feature each:
//! degenerate bounds, dependent equality rows, the time limit and interrupts, the local
//! convergence rate and the wrong-inertia diagnostic; plus parallel evaluation of a transcribed
//! problem.
#![allow(clippy::needless_range_loop)]
use collocation::*;

/// `min sum_i (x_i - c_i)^2` over `x >= 0` with `c = (-1, 0, 1, 2)`: at the solution `x_0` and
/// `x_1` sit at their bound 0. `x_1`'s bound multiplier is zero (the unconstrained minimiser
/// is exactly on the bound: no strict complementarity), `x_0`'s is 2.
struct DegenerateBound;
const C: [f64; 4] = [-1.0, 0.0, 1.0, 2.0];
impl Nlp for DegenerateBound {
    fn n_variables(&self) -> usize {
        4
    }
    fn n_constraints(&self) -> usize {
        0
    }
    fn variable_bounds(&self) -> Bounds {
        Bounds::uniform(4, 0.0, f64::INFINITY)
    }
    fn constraint_bounds(&self) -> Bounds {
        Bounds::uniform(0, 0.0, 0.0)
    }
    fn initial_point(&self) -> Vec<f64> {
        vec![1.0; 4]
    }
    fn objective(&self, x: &[f64]) -> f64 {
        (0..4).map(|i| (x[i] - C[i]).powi(2)).sum()
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        for i in 0..4 {
            g[i] = 2.0 * (x[i] - C[i]);
        }
    }
    fn constraints(&self, _x: &[f64], _c: &mut [f64]) {}
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        Vec::new()
    }
    fn jacobian_values(&self, _x: &[f64], _v: &mut [f64]) {}
    fn hessian_structure(&self) -> Option<Vec<(usize, usize)>> {
        Some((0..4).map(|i| (i, i)).collect())
    }
    fn hessian_values(&self, _x: &[f64], s: f64, _l: &[f64], v: &mut [f64]) {
        v.iter_mut().for_each(|h| *h = 2.0 * s);
    }
}

#[test]
fn degenerate_bound_converges_in_a_bounded_number_of_iterations() {
    let sol = InteriorPoint::default()
        .solve(&DegenerateBound, &mut NoObserver)
        .unwrap();
    assert_eq!(sol.status, SolveStatus::Converged);
    // Known optimum: x = (0, 0, 1, 2), f = 1, z_L = (2, 0, 0, 0).
    let want = [0.0, 0.0, 1.0, 2.0];
    for i in 0..4 {
        assert!((sol.x[i] - want[i]).abs() < 1e-4, "x[{i}] = {}", sol.x[i]);
    }
    assert!((sol.objective - 1.0).abs() < 1e-6);
    assert!((sol.z_lower[0] - 2.0).abs() < 1e-5);
    // The degenerate bound slows the local rate (x_1 ~ sqrt(mu)) but not without limit: the
    // monotone barrier decrease reaches tol = 1e-8 in a fixed number of barrier problems.
    assert!(sol.iterations <= 40, "{} iterations", sol.iterations);
}

/// `min x0^2 + x1^2 + x2^2` subject to `x0 + x1 + x2 = 3` written twice (rows 0 and 2, the
/// second scaled by 2) and `x0 - x1 = 0`: the equality rows are linearly dependent but
/// consistent, so the problem has the solution `(1, 1, 1)`; the KKT matrix is singular.
struct DependentRows;
impl Nlp for DependentRows {
    fn n_variables(&self) -> usize {
        3
    }
    fn n_constraints(&self) -> usize {
        3
    }
    fn variable_bounds(&self) -> Bounds {
        Bounds::unbounded(3)
    }
    fn constraint_bounds(&self) -> Bounds {
        Bounds::fixed(&[3.0, 0.0, 6.0])
    }
    fn initial_point(&self) -> Vec<f64> {
        vec![0.0, 2.0, -1.0]
    }
    fn objective(&self, x: &[f64]) -> f64 {
        x.iter().map(|v| v * v).sum()
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        for i in 0..3 {
            g[i] = 2.0 * x[i];
        }
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) {
        c[0] = x[0] + x[1] + x[2];
        c[1] = x[0] - x[1];
        c[2] = 2.0 * (x[0] + x[1] + x[2]);
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![
            (0, 0),
            (0, 1),
            (0, 2),
            (1, 0),
            (1, 1),
            (2, 0),
            (2, 1),
            (2, 2),
        ]
    }
    fn jacobian_values(&self, _x: &[f64], v: &mut [f64]) {
        v.copy_from_slice(&[1.0, 1.0, 1.0, 1.0, -1.0, 2.0, 2.0, 2.0]);
    }
    fn hessian_structure(&self) -> Option<Vec<(usize, usize)>> {
        Some(vec![(0, 0), (1, 1), (2, 2)])
    }
    fn hessian_values(&self, _x: &[f64], s: f64, _l: &[f64], v: &mut [f64]) {
        v.iter_mut().for_each(|h| *h = 2.0 * s);
    }
    fn constraint_names(&self) -> Vec<String> {
        vec!["sum".into(), "difference".into(), "twice the sum".into()]
    }
}

#[test]
fn dependent_equality_rows_are_solved_and_reported() {
    let sol = InteriorPoint::new(IpmSettings {
        gradient_scaling: false,
        ..Default::default()
    })
    .unwrap()
    .solve(&DependentRows, &mut NoObserver)
    .unwrap();
    assert_eq!(sol.status, SolveStatus::Converged);
    for i in 0..3 {
        assert!((sol.x[i] - 1.0).abs() < 1e-6, "x[{i}] = {}", sol.x[i]);
    }
    // The dependency is between rows 0 and 2; row 1 is independent of them.
    let mut rows = sol.dependent_constraints.clone();
    rows.sort_unstable();
    assert_eq!(rows, vec![0, 2], "reported {:?}", sol.dependent_constraints);
}

/// `min ((x0 + x1)^2 - 1)^2 + (x0 - x1)^2 + x2^2` subject to `x2 - x0 + x1 = 0`, started at
/// `(0.1, 0.1, 0)`: a double well along `s = x0 + x1`, whose curvature `12 s^2 - 4` is negative
/// for `|s| < 0.577`. The direction `(1, 1, 0)/sqrt(2)` lies in the constraint's null space,
/// and along it the Hessian's curvature is `2 (12 s^2 - 4)` = -7.04 at the start (`s` = 0.2);
/// every other null-space direction has positive curvature. Solutions `x = +-(0.5, 0.5, 0)`.
struct DoubleWell;
impl Nlp for DoubleWell {
    fn n_variables(&self) -> usize {
        3
    }
    fn n_constraints(&self) -> usize {
        1
    }
    fn variable_bounds(&self) -> Bounds {
        Bounds::unbounded(3)
    }
    fn constraint_bounds(&self) -> Bounds {
        Bounds::fixed(&[0.0])
    }
    fn initial_point(&self) -> Vec<f64> {
        vec![0.1, 0.1, 0.0]
    }
    fn objective(&self, x: &[f64]) -> f64 {
        let s = x[0] + x[1];
        (s * s - 1.0).powi(2) + (x[0] - x[1]).powi(2) + x[2] * x[2]
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        let s = x[0] + x[1];
        let ds = 4.0 * s * (s * s - 1.0);
        let d = 2.0 * (x[0] - x[1]);
        g[0] = ds + d;
        g[1] = ds - d;
        g[2] = 2.0 * x[2];
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) {
        c[0] = x[2] - x[0] + x[1];
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (0, 1), (0, 2)]
    }
    fn jacobian_values(&self, _x: &[f64], v: &mut [f64]) {
        v.copy_from_slice(&[-1.0, 1.0, 1.0]);
    }
    fn hessian_structure(&self) -> Option<Vec<(usize, usize)>> {
        Some(vec![(0, 0), (1, 0), (1, 1), (2, 2)])
    }
    fn hessian_values(&self, x: &[f64], sf: f64, _l: &[f64], v: &mut [f64]) {
        let s = x[0] + x[1];
        let hss = 12.0 * s * s - 4.0;
        v.copy_from_slice(&[
            sf * (hss + 2.0),
            sf * (hss - 2.0),
            sf * (hss + 2.0),
            sf * 2.0,
        ]);
    }
}

#[test]
fn the_inertia_diagnostic_finds_the_negative_curvature_and_leaves_the_iterates_alone() {
    let settings = IpmSettings {
        gradient_scaling: false,
        ..Default::default()
    };
    let plain = InteriorPoint::new(settings.clone())
        .unwrap()
        .solve(&DoubleWell, &mut NoObserver)
        .unwrap();
    assert!(plain.negative_curvature.is_empty(), "off by default");
    let diagnosed = InteriorPoint::new(IpmSettings {
        diagnose_inertia_below_mu: f64::INFINITY,
        ..settings.clone()
    })
    .unwrap()
    .solve(&DoubleWell, &mut NoObserver)
    .unwrap();
    // The same solve to the bit.
    assert_eq!(plain.status, SolveStatus::Converged);
    assert_eq!(diagnosed.status, plain.status);
    assert_eq!(diagnosed.iterations, plain.iterations);
    assert_eq!(diagnosed.x, plain.x);
    let objectives = |s: &NlpSolution| s.history.iter().map(|r| r.objective).collect::<Vec<_>>();
    assert_eq!(objectives(&diagnosed), objectives(&plain));
    // ... and the same counts: the diagnostic's factorisations are not the solve's.
    let counts = |s: &NlpSolution| {
        s.history
            .iter()
            .map(|r| (r.factorizations, r.regularization))
            .collect::<Vec<_>>()
    };
    assert_eq!(counts(&diagnosed), counts(&plain));
    assert_eq!(
        diagnosed.timings.n_factorizations,
        plain.timings.n_factorizations
    );
    assert!((plain.x[0].abs() - 0.5).abs() < 1e-6 && plain.x[2].abs() < 1e-6);
    // The first iteration's matrix has one negative eigenvalue too many, along (1, 1, 0)/sqrt 2,
    // with curvature -7.04: the right inertia from a shift of 7.04 on.
    let first = diagnosed
        .negative_curvature
        .first()
        .expect("a wrong inertia at the start");
    // The step from the start is iteration 1's; its record carries a shift at least that large.
    assert_eq!(first.iteration, 1);
    assert!(diagnosed.history[1].regularization >= first.crossing_shift / 1.01);
    assert_eq!(first.surplus_negative, 1);
    assert!(
        (first.crossing_shift - 7.04).abs() < 0.01 * 7.04,
        "crossing shift {}",
        first.crossing_shift
    );
    assert_eq!(first.slack_share, 0.0);
    let comp = |i: usize| {
        first
            .components
            .iter()
            .find(|c| c.0 == i)
            .map_or(0.0, |c| c.1)
    };
    let h = std::f64::consts::FRAC_1_SQRT_2;
    assert!((comp(0).abs() - h).abs() < 1e-6, "{:?}", first.components);
    assert!((comp(1) - comp(0)).abs() < 1e-6, "{:?}", first.components);
    assert!(comp(2).abs() < 1e-6, "{:?}", first.components);
    // Off below its barrier parameter: nothing reported under mu_init.
    let below = InteriorPoint::new(IpmSettings {
        diagnose_inertia_below_mu: 0.5 * settings.mu_init,
        ..settings.clone()
    })
    .unwrap()
    .solve(&DoubleWell, &mut NoObserver)
    .unwrap();
    assert!(below
        .negative_curvature
        .iter()
        .all(|n| n.mu <= 0.5 * settings.mu_init));
    // A negative threshold is refused by name.
    let e = InteriorPoint::new(IpmSettings {
        diagnose_inertia_below_mu: -1.0,
        ..settings
    })
    .err()
    .unwrap();
    assert!(e.to_string().contains("diagnose_inertia_below_mu"), "{e}");
}

/// `min x0^2 + x1^2` subject to `sqrt(x0) + x1 = 1` (row "reach"), both variables unbounded,
/// started at `start`: at `x0 < 0` the row's value is NaN, at `x0 = 0` its value is finite and
/// its derivative by `x0` infinite.
struct NotFinite {
    start: [f64; 2],
}
impl Nlp for NotFinite {
    fn n_variables(&self) -> usize {
        2
    }
    fn n_constraints(&self) -> usize {
        1
    }
    fn variable_bounds(&self) -> Bounds {
        Bounds::unbounded(2)
    }
    fn constraint_bounds(&self) -> Bounds {
        Bounds::fixed(&[1.0])
    }
    fn initial_point(&self) -> Vec<f64> {
        self.start.to_vec()
    }
    fn objective(&self, x: &[f64]) -> f64 {
        x[0] * x[0] + x[1] * x[1]
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * x[0];
        g[1] = 2.0 * x[1];
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) {
        c[0] = x[0].sqrt() + x[1];
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (0, 1)]
    }
    fn jacobian_values(&self, x: &[f64], v: &mut [f64]) {
        v[0] = 0.5 / x[0].sqrt();
        v[1] = 1.0;
    }
    fn variable_names(&self) -> Vec<String> {
        vec!["ankle".into(), "knee".into()]
    }
    fn constraint_names(&self) -> Vec<String> {
        vec!["reach".into()]
    }
}

#[test]
fn a_start_that_is_not_finite_fails_naming_the_value() {
    let solver = InteriorPoint::new(IpmSettings {
        gradient_scaling: false,
        ..Default::default()
    })
    .unwrap();
    let reason = |start| match solver
        .solve(&NotFinite { start }, &mut NoObserver)
        .unwrap()
        .status
    {
        SolveStatus::NumericalFailure { reason } => reason,
        other => panic!("start {start:?}: {other:?}"),
    };
    let r = reason([-1.0, 0.0]);
    assert!(r.contains("constraint reach is NaN"), "{r}");
    let r = reason([0.0, 0.0]);
    assert!(
        r.contains("the derivative of constraint reach by ankle is inf"),
        "{r}"
    );
    // from a finite start the same problem solves
    let sol = solver
        .solve(&NotFinite { start: [1.0, 0.0] }, &mut NoObserver)
        .unwrap();
    assert_eq!(sol.status, SolveStatus::Converged);
}

/// Minimum-effort double integrator, the shape of every test OCP below.
struct DoubleIntegrator;
impl ExplicitDynamics for DoubleIntegrator {
    fn n_states(&self) -> usize {
        2
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn state_names(&self) -> Vec<String> {
        vec!["position".into(), "velocity".into()]
    }
    fn control_names(&self) -> Vec<String> {
        vec!["force".into()]
    }
    fn rhs<D: num_dual::DualNum<Primitive = f64> + Copy>(
        &self,
        x: &[D],
        u: &[D],
        _p: &[D],
        out: &mut [D],
    ) {
        out[0] = x[1];
        out[1] = u[0] - x[0] * x[0] * x[1] * 0.1;
    }
}
struct Effort;
impl RunningCost for Effort {
    fn eval<D: num_dual::DualNum<Primitive = f64> + Copy>(&self, _x: &[D], u: &[D], _p: &[D]) -> D {
        u[0] * u[0]
    }
}

fn transfer(n: usize, threads: usize) -> Ocp<Explicit<DoubleIntegrator>, Midpoint> {
    Ocp::new(Explicit(DoubleIntegrator), Midpoint, n)
        .with_control_bounds(Bounds::uniform(1, -10.0, 10.0))
        .with_duration(Duration::Free {
            lower: 0.5,
            upper: 4.0,
        })
        .add_running_cost(1.0, Effort)
        .add_endpoint_cost(1.0, FinalTime)
        .with_node_state(0, &[0.0, 0.0])
        .with_node_state(n, &[1.0, 0.0])
        .with_threads(threads)
}
struct FinalTime;
impl EndpointCost for FinalTime {
    fn eval<D: num_dual::DualNum<Primitive = f64> + Copy>(
        &self,
        _a: &[D],
        _b: &[D],
        _p: &[D],
        t: D,
    ) -> D {
        t
    }
}

#[test]
fn time_limit_stops_with_its_status_and_the_best_iterate() {
    let ocp = transfer(40, 1);
    let solver = InteriorPoint::new(IpmSettings {
        time_limit_s: 0.0,
        ..Default::default()
    })
    .unwrap();
    let sol = ocp.solve(&solver, &mut NoObserver).unwrap();
    assert_eq!(sol.status, SolveStatus::TimeLimit);
    assert!(sol.states.iter().flatten().all(|v| v.is_finite()));
    assert_eq!(sol.states[0], vec![0.0, 0.0]);
    // A solve without the limit converges, so the status above came from the limit.
    let full = ocp
        .solve(&InteriorPoint::default(), &mut NoObserver)
        .unwrap();
    assert_eq!(full.status, SolveStatus::Converged);
}

struct StopAfter(usize, usize);
impl Observer for StopAfter {
    fn on_iteration(&mut self, _r: &IterationRecord) {
        self.1 += 1;
    }
    fn stop_requested(&mut self) -> bool {
        self.1 > self.0
    }
}

#[test]
fn an_interrupt_stops_at_the_next_iteration_with_the_best_iterate() {
    let ocp = transfer(40, 1);
    let sol = ocp
        .solve(&InteriorPoint::default(), &mut StopAfter(3, 0))
        .unwrap();
    assert_eq!(sol.status, SolveStatus::Interrupted);
    assert_eq!(sol.nlp.iterations, 3);
    assert!(sol.nlp.x.iter().all(|v| v.is_finite()));
}

#[test]
fn newton_converges_superlinearly_near_the_solution() {
    let ocp = transfer(40, 1);
    let sol = ocp
        .solve(&InteriorPoint::default(), &mut NoObserver)
        .unwrap();
    assert_eq!(sol.status, SolveStatus::Converged);
    // At the smallest barrier parameter the dual infeasibility falls by orders of magnitude
    // per iteration: the ratio of successive values is far below a linear rate's.
    let h = &sol.nlp.history;
    let last: Vec<f64> = h
        .iter()
        .rev()
        .take(3)
        .map(|r| r.dual_infeasibility)
        .collect();
    assert!(
        last[0] < 1e-3 * last[2].max(1e-300) || last[0] < 1e-12,
        "last dual infeasibilities {last:?}"
    );
}

#[test]
fn parallel_evaluation_is_bit_identical_to_serial() {
    let one = transfer(40, 1);
    let three = transfer(40, 3);
    let (n1, n3) = (one.transcribe().unwrap(), three.transcribe().unwrap());
    let mut x = n1.initial_point();
    for (i, v) in x.iter_mut().enumerate() {
        *v += 0.01 * ((i as f64) * 0.7).sin();
    }
    let lam: Vec<f64> = (0..n1.n_constraints())
        .map(|j| ((j as f64) * 1.3).cos())
        .collect();
    let (mut g1, mut g3) = (vec![0.0; x.len()], vec![0.0; x.len()]);
    n1.gradient(&x, &mut g1);
    n3.gradient(&x, &mut g3);
    assert_eq!(g1, g3);
    let nj = n1.jacobian_structure().len();
    let (mut j1, mut j3) = (vec![0.0; nj], vec![0.0; nj]);
    n1.jacobian_values(&x, &mut j1);
    n3.jacobian_values(&x, &mut j3);
    assert_eq!(j1, j3);
    let nh = n1.hessian_structure().unwrap().len();
    let (mut h1, mut h3) = (vec![0.0; nh], vec![0.0; nh]);
    n1.hessian_values(&x, 0.7, &lam, &mut h1);
    n3.hessian_values(&x, 0.7, &lam, &mut h3);
    assert_eq!(h1, h3);
    let s1 = one
        .solve(&InteriorPoint::default(), &mut NoObserver)
        .unwrap();
    let s3 = three
        .solve(&InteriorPoint::default(), &mut NoObserver)
        .unwrap();
    assert_eq!(s1.nlp.x, s3.nlp.x);
    assert_eq!(s1.nlp.iterations, s3.nlp.iterations);
}

/// Powell's example of the Maratos effect (Nocedal & Wright, Numerical Optimization, 2nd ed.,
/// Example 15.4): `min 2 (x0^2 + x1^2 - 1) - x0` subject to `x0^2 + x1^2 = 1`, solution
/// `(1, 0)` with multiplier `-3/2` (`f* = -1`). From a point on the circle the Newton step
/// raises both the objective and the violation, so a filter or merit function without
/// second-order corrections rejects it and shortens step after step.
struct Maratos(f64);
impl Nlp for Maratos {
    fn n_variables(&self) -> usize {
        2
    }
    fn n_constraints(&self) -> usize {
        1
    }
    fn variable_bounds(&self) -> Bounds {
        Bounds::uniform(2, f64::NEG_INFINITY, f64::INFINITY)
    }
    fn constraint_bounds(&self) -> Bounds {
        Bounds::uniform(1, 0.0, 0.0)
    }
    fn initial_point(&self) -> Vec<f64> {
        vec![self.0.cos(), self.0.sin()]
    }
    fn objective(&self, x: &[f64]) -> f64 {
        2.0 * (x[0] * x[0] + x[1] * x[1] - 1.0) - x[0]
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        g[0] = 4.0 * x[0] - 1.0;
        g[1] = 4.0 * x[1];
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) {
        c[0] = x[0] * x[0] + x[1] * x[1] - 1.0;
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (0, 1)]
    }
    fn jacobian_values(&self, x: &[f64], v: &mut [f64]) {
        v[0] = 2.0 * x[0];
        v[1] = 2.0 * x[1];
    }
    fn hessian_structure(&self) -> Option<Vec<(usize, usize)>> {
        Some(vec![(0, 0), (1, 1)])
    }
    fn hessian_values(&self, _x: &[f64], s: f64, l: &[f64], v: &mut [f64]) {
        v[0] = 4.0 * s + 2.0 * l[0];
        v[1] = 4.0 * s + 2.0 * l[0];
    }
}

/// The watchdog ([`IpmSettings::watchdog_shortened_iter_trigger`]) on the Maratos example
/// without second-order corrections, where the filter shortens the Newton steps: started after
/// every shortened step, it takes whole steps, never more than `watchdog_trial_iter_max` in a
/// row, returns where they are not acceptable, and the solve still ends at the known optimum.
#[test]
fn the_watchdog_takes_at_most_its_whole_steps_and_keeps_the_optimum() {
    for max in [1, 2, 3] {
        let (mut longest, mut returns) = (0, 0);
        for theta in [0.3, 0.8, 1.5, 2.5] {
            let solve = |trigger: usize| {
                InteriorPoint::new(IpmSettings {
                    max_soc: 0,
                    watchdog_shortened_iter_trigger: trigger,
                    watchdog_trial_iter_max: max,
                    ..Default::default()
                })
                .unwrap()
                .solve(&Maratos(theta), &mut NoObserver)
                .unwrap()
            };
            let off = solve(0);
            assert!(off.history.iter().all(|r| !r.watchdog));
            assert!(
                off.history.iter().any(|r| r.line_search_trials > 1),
                "theta {theta}: the case must shorten steps"
            );
            let sol = solve(1);
            assert_eq!(
                sol.status,
                SolveStatus::Converged,
                "theta {theta}, max {max}"
            );
            // Known optimum (1, 0) with multiplier -3/2.
            assert!(
                (sol.x[0] - 1.0).abs() < 1e-6 && sol.x[1].abs() < 1e-6,
                "x = {:?}",
                sol.x
            );
            assert!(
                (sol.lambda[0] + 1.5).abs() < 1e-6,
                "lambda = {:?}",
                sol.lambda
            );
            assert!((sol.objective + 1.0).abs() < 1e-7, "f = {}", sol.objective);
            let mut run = 0;
            for r in &sol.history {
                if !r.watchdog && run == max && r.line_search_trials >= 2 {
                    // After `max` whole steps none acceptable: back to the start, backtracking
                    // from half its step (the whole one counts as the first trial).
                    returns += 1;
                }
                run = if r.watchdog { run + 1 } else { 0 };
                assert!(
                    run <= max,
                    "theta {theta}: {run} whole steps in a row, at most {max}"
                );
                longest = longest.max(run);
            }
        }
        assert_eq!(
            longest, max,
            "max {max}: the watchdog never took all its whole steps"
        );
        assert!(returns > 0, "max {max}: the watchdog never returned");
    }
}

#[test]
fn a_watchdog_without_whole_steps_is_an_invalid_setting() {
    let err = InteriorPoint::new(IpmSettings {
        watchdog_shortened_iter_trigger: 10,
        watchdog_trial_iter_max: 0,
        ..Default::default()
    })
    .unwrap_err();
    assert!(err.to_string().contains("watchdog_trial_iter_max"), "{err}");
    // Off, the maximum does not matter.
    assert!(InteriorPoint::new(IpmSettings {
        watchdog_shortened_iter_trigger: 0,
        watchdog_trial_iter_max: 0,
        ..Default::default()
    })
    .is_ok());
}

/// Wachter & Biegler's counterexample (Math. Program. 88, 2000, "Failure of global convergence
/// for a class of interior point methods for nonlinear programming"):
/// `min x_0` s.t. `x_0^2 - x_1 - 1 = 0`, `x_0 - x_2 - 0.5 = 0`, `x_1, x_2 >= 0`, from
/// `(-2, 1, 1)`; its solution is `(1, 0, 0.5)`. Interior-point methods whose steps satisfy the
/// linearised constraints stall there at `x_0` about -1.5 with ever shorter steps.
struct WachterBiegler;
impl Nlp for WachterBiegler {
    fn n_variables(&self) -> usize {
        3
    }
    fn n_constraints(&self) -> usize {
        2
    }
    fn variable_bounds(&self) -> Bounds {
        Bounds {
            lower: vec![f64::NEG_INFINITY, 0.0, 0.0],
            upper: vec![f64::INFINITY; 3],
        }
    }
    fn constraint_bounds(&self) -> Bounds {
        Bounds::uniform(2, 0.0, 0.0)
    }
    fn initial_point(&self) -> Vec<f64> {
        vec![-2.0, 1.0, 1.0]
    }
    fn objective(&self, x: &[f64]) -> f64 {
        x[0]
    }
    fn gradient(&self, _x: &[f64], g: &mut [f64]) {
        g.copy_from_slice(&[1.0, 0.0, 0.0]);
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) {
        c[0] = x[0] * x[0] - x[1] - 1.0;
        c[1] = x[0] - x[2] - 0.5;
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (0, 1), (1, 0), (1, 2)]
    }
    fn jacobian_values(&self, x: &[f64], v: &mut [f64]) {
        v.copy_from_slice(&[2.0 * x[0], -1.0, 1.0, -1.0]);
    }
    fn hessian_structure(&self) -> Option<Vec<(usize, usize)>> {
        Some(vec![(0, 0)])
    }
    fn hessian_values(&self, _x: &[f64], _s: f64, l: &[f64], v: &mut [f64]) {
        v[0] = 2.0 * l[0];
    }
}

/// On the counterexample the filter method does what IPOPT does: the same first steps into the
/// stall, then the feasibility restoration phase, which ends at `(-1, 0, 0)`, a local minimiser
/// of the l1 violation `|x_0^2 - x_1 - 1| + |x_0 - x_2 - 0.5|` over the bounds (there
/// `x_1 = 0`, and on `-1 < x_0 < 0.5` the violation `1.5 - x_0 - x_0^2` rises to the right;
/// for `x_0 < -1` the second term rises to the left): reported as locally infeasible, not as a
/// solution. IPOPT 3.11 (Debian's coinor-libipopt, default options, C interface) from the
/// same start: objective -1.7918891, -1.5096091, -1.5043463, -1.5040106 at iterations 1-4,
/// restoration from iteration 5, "Converged to a point of local infeasibility" at
/// `(-1, 0, 0)` after 16 iterations. (The solution returned is the least infeasible iterate,
/// as after every unsuccessful solve, here one with `x_0` about -0.94 and violation 1.44 in
/// the max-norm; the test checks where the iteration stopped.)
#[test]
fn the_wachter_biegler_counterexample_ends_where_ipopt_does() {
    let sol = InteriorPoint::new(IpmSettings::default())
        .unwrap()
        .solve(&WachterBiegler, &mut NoObserver)
        .unwrap();
    assert_eq!(sol.status, SolveStatus::LocallyInfeasible);
    let ipopt = [-1.7918891, -1.5096091, -1.5043463, -1.5040106];
    for (k, f) in ipopt.iter().enumerate() {
        let ours = sol.history[k + 1].objective;
        assert!(
            (ours - f).abs() < 2e-7,
            "iteration {}: {ours} against IPOPT's {f}",
            k + 1
        );
        assert!(!sol.history[k + 1].restoration);
    }
    assert!(
        sol.history.iter().any(|r| r.restoration),
        "the case must enter the restoration phase"
    );
    // The last iterate is IPOPT's point: x_0 = -1 (the objective) with violation 1.5 (the
    // residual (0, -1.5) of (-1, 0, 0)).
    let last = sol.history.last().unwrap();
    assert!(last.restoration);
    assert!((last.objective + 1.0).abs() < 1e-6, "{}", last.objective);
    assert!(
        (last.primal_infeasibility - 1.5).abs() < 1e-6,
        "{}",
        last.primal_infeasibility
    );
    assert!(sol.history.len() < 50, "{} iterations", sol.history.len());
}
