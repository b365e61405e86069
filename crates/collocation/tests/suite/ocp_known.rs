//! Optimal-control problems with closed-form or classical solutions.
#![allow(clippy::needless_range_loop)]
use collocation::*;
use num_dual::DualNum;

/// Double integrator: pos' = vel, vel' = u.
struct DoubleIntegrator {
    #[allow(dead_code)]
    u_max: f64,
}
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
        vec!["acceleration".into()]
    }
    fn rhs<D: DualNum<Primitive = f64> + Copy>(&self, x: &[D], u: &[D], _p: &[D], out: &mut [D]) {
        out[0] = x[1];
        out[1] = u[0];
    }
    fn sparsity(&self) -> Option<Vec<(usize, usize)>> {
        Some(vec![(0, 1), (1, 2)])
    }
}

struct Effort;
impl RunningCost for Effort {
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, _x: &[D], u: &[D], _p: &[D]) -> D {
        u[0] * u[0]
    }
}
struct Duration_;
impl EndpointCost for Duration_ {
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, _a: &[D], _b: &[D], _p: &[D], t: D) -> D {
        t
    }
}

fn ipm(hessian: HessianMode) -> InteriorPoint {
    InteriorPoint::new(IpmSettings {
        hessian,
        print: std::env::var("IPM_PRINT").is_ok(),
        ..Default::default()
    })
    .unwrap()
}

fn min_effort<S: Transcription>(scheme: S, n: usize, hessian: HessianMode) -> OcpSolution {
    let ocp = Ocp::new(
        Explicit(DoubleIntegrator {
            u_max: f64::INFINITY,
        }),
        scheme,
        n,
    )
    .with_duration(Duration::Fixed(1.0))
    .add_running_cost(1.0, Effort)
    .with_node_state(0, &[0.0, 0.0])
    .with_node_state(n, &[1.0, 0.0]);
    ocp.solve(&ipm(hessian), &mut NoObserver).unwrap()
}

/// Closed form: pos = 3t^2 - 2t^3, u = 6 - 12 t, J = 12.
fn cubic_error(sol: &OcpSolution) -> f64 {
    sol.times
        .iter()
        .zip(&sol.states)
        .map(|(t, x)| (x[0] - (3.0 * t * t - 2.0 * t * t * t)).abs())
        .fold(0.0, f64::max)
}

#[test]
fn min_effort_double_integrator_cubic() {
    for mode in [HessianMode::Exact, HessianMode::PartitionedBfgs] {
        let sol = min_effort(BackwardEuler, 50, mode);
        assert!(sol.status.is_success(), "{mode:?} {:?}", sol.status);
        assert!(cubic_error(&sol) < 0.02, "{mode:?}: {}", cubic_error(&sol));
        assert!(
            (sol.objective - 12.0).abs() < 0.6,
            "{mode:?}: J = {}",
            sol.objective
        );
    }
}

#[test]
fn min_time_double_integrator_bang_bang() {
    let n = 40;
    let ocp = Ocp::new(Explicit(DoubleIntegrator { u_max: 1.0 }), BackwardEuler, n)
        .with_control_bounds(Bounds::uniform(1, -1.0, 1.0))
        .with_duration(Duration::Free {
            lower: 0.5,
            upper: 10.0,
        })
        .add_endpoint_cost(1.0, Duration_)
        .with_node_state(0, &[0.0, 0.0])
        .with_node_state(n, &[1.0, 0.0]);
    let sol = ocp
        .solve(&ipm(HessianMode::Exact), &mut NoObserver)
        .unwrap();
    assert!(sol.status.is_success(), "{:?}", sol.status);
    // T* = 2 (u = +1 for 1 s, then -1); backward Euler on 40 nodes is within O(h).
    assert!((sol.duration - 2.0).abs() < 0.06, "T = {}", sol.duration);
    // Bang-bang: controls at the bounds away from the switch.
    for (t, u) in sol.times.iter().zip(&sol.controls).skip(1) {
        if *t < 0.85 {
            assert!(u[0] > 0.95, "t={t} u={}", u[0]);
        }
        if *t > 1.15 {
            assert!(u[0] < -0.95, "t={t} u={}", u[0]);
        }
    }
}

/// Brachistochrone: x' = v sin(th), y' = v cos(th) (y downwards), v' = g cos(th).
struct Brachistochrone;
const G: f64 = 9.81;
impl ExplicitDynamics for Brachistochrone {
    fn n_states(&self) -> usize {
        3
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn state_names(&self) -> Vec<String> {
        vec!["x".into(), "y".into(), "v".into()]
    }
    fn control_names(&self) -> Vec<String> {
        vec!["theta".into()]
    }
    fn rhs<D: DualNum<Primitive = f64> + Copy>(&self, x: &[D], u: &[D], _p: &[D], out: &mut [D]) {
        let (s, c) = u[0].sin_cos();
        out[0] = x[2] * s;
        out[1] = x[2] * c;
        out[2] = c * G;
    }
}

#[test]
fn brachistochrone_cycloid_time() {
    // Cycloid x = R (phi - sin phi), y = R (1 - cos phi) ends at its lowest point for phi = pi:
    // (pi R, 2R), reached in T = pi sqrt(R / g).
    let r = 0.5;
    let t_star = std::f64::consts::PI * (r / G).sqrt();
    let n = 40;
    let xf = std::f64::consts::PI * r;
    let ocp = Ocp::new(Explicit(Brachistochrone), Midpoint, n)
        .with_control_bounds(Bounds::uniform(1, 0.0, std::f64::consts::PI))
        .with_duration(Duration::Free {
            lower: 0.1,
            upper: 5.0,
        })
        .add_endpoint_cost(1.0, Duration_)
        .with_node_state(0, &[0.0, 0.0, 0.0])
        .with_node_state_bounds(
            n,
            Bounds {
                lower: vec![xf, 2.0 * r, 0.0],
                upper: vec![xf, 2.0 * r, 100.0],
            },
        )
        .with_guess(Guess::linear(
            &[0.0, 0.0, 0.0],
            &[xf, 2.0 * r, 3.0],
            &[1.0],
            1.0,
            &[],
            n,
        ));
    let sol = ocp
        .solve(&ipm(HessianMode::Exact), &mut NoObserver)
        .unwrap();
    assert!(sol.status.is_success(), "{:?}", sol.status);
    assert!(
        (sol.duration - t_star).abs() < 2e-3 * t_star,
        "T = {} vs {t_star}",
        sol.duration
    );
    // Energy: v = sqrt(2 g y) along the path.
    let xn = &sol.states[n];
    assert!((xn[2] - (2.0 * G * xn[1]).sqrt()).abs() < 1e-2);
}

/// Pendulum: th'' = -g/l sin th + u, |u| <= 5 < g.
struct Pendulum;
impl ExplicitDynamics for Pendulum {
    fn n_states(&self) -> usize {
        2
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn state_names(&self) -> Vec<String> {
        vec!["angle".into(), "angular velocity".into()]
    }
    fn control_names(&self) -> Vec<String> {
        vec!["torque".into()]
    }
    fn rhs<D: DualNum<Primitive = f64> + Copy>(&self, x: &[D], u: &[D], _p: &[D], out: &mut [D]) {
        out[0] = x[1];
        out[1] = -x[0].sin() * 9.81 + u[0];
    }
}

#[test]
fn pendulum_swing_up_from_zero_guess() {
    let n = 60;
    let pi = std::f64::consts::PI;
    let ocp = Ocp::new(Explicit(Pendulum), BackwardEuler, n)
        .with_control_bounds(Bounds::uniform(1, -5.0, 5.0))
        .with_duration(Duration::Fixed(5.0))
        .add_running_cost(1.0, Effort)
        .with_node_state(0, &[0.0, 0.0])
        .with_node_state(n, &[pi, 0.0])
        .with_guess(Guess::constant(&[0.0, 0.0], &[0.0], 5.0, &[], n));
    // The partitioned BFGS option is not robust enough for this problem (see docs/collocation.md).
    {
        let mode = HessianMode::Exact;
        let sol = ocp.solve(&ipm(mode), &mut NoObserver).unwrap();
        assert!(sol.status.is_success(), "{mode:?}: {:?}", sol.status);
        assert!(sol.nlp.primal_infeasibility < 1e-6);
        // The returned trajectory obeys backward Euler, recomputed here from the model
        // equations: x_k - x_{k-1} = h f(x_k, u_k).
        let h = 5.0 / n as f64;
        for k in 1..=n {
            let (x, xp, u) = (&sol.states[k], &sol.states[k - 1], sol.controls[k][0]);
            let d0 = x[0] - xp[0] - h * x[1];
            let d1 = x[1] - xp[1] - h * (-9.81 * x[0].sin() + u);
            assert!(d0.abs() < 1e-6 && d1.abs() < 1e-6, "node {k}: {d0} {d1}");
        }
        // Energy balance of the discrete motion: the work of u supplies the gain in energy
        // E = w^2 / 2 - g cos(theta), from -g at rest hanging to +g at rest upright, plus
        // the numerical dissipation of backward Euler (sum of (w_k - w_{k-1})^2 / 2 and a
        // second-order term of either sign; measured 29.6 against 19.6 at h = 0.083 s).
        let work: f64 = (1..=n)
            .map(|k| h * sol.controls[k][0] * sol.states[k][1])
            .sum();
        let gain = 2.0 * 9.81;
        assert!(
            work > 0.95 * gain && work < 2.0 * gain,
            "work {work} vs energy gain {gain}"
        );
        // |u| <= 5 < g: the swing-up needs pumping, so the torque must change sign.
        assert!(
            sol.controls.iter().any(|u| u[0] > 0.5) && sol.controls.iter().any(|u| u[0] < -0.5)
        );
        // Lower bound: the control must supply the potential energy 2 g over 5 s:
        // int u^2 >= (int |u|)^2 / T and int |u| |w| >= 2g with |w| bounded by the reached speed.
        assert!(sol.objective > 1.0);
    }
}

/// Harmonic oscillator x'' = -x, x(0) = 1, x'(0) = 0: x(t) = cos t. No controls, no cost: the NLP
/// is a boundary-value solve, so the error is purely the scheme's.
struct Oscillator;
impl ExplicitDynamics for Oscillator {
    fn n_states(&self) -> usize {
        2
    }
    fn n_controls(&self) -> usize {
        0
    }
    fn state_names(&self) -> Vec<String> {
        vec!["x".into(), "v".into()]
    }
    fn control_names(&self) -> Vec<String> {
        vec![]
    }
    fn rhs<D: DualNum<Primitive = f64> + Copy>(&self, x: &[D], _u: &[D], _p: &[D], out: &mut [D]) {
        out[0] = x[1];
        out[1] = -x[0];
    }
}

fn oscillator_error<S: Transcription>(scheme: S, n: usize) -> f64 {
    let t = 2.0;
    let ocp = Ocp::new(Explicit(Oscillator), scheme, n)
        .with_duration(Duration::Fixed(t))
        .with_node_state(0, &[1.0, 0.0]);
    let sol = ocp
        .solve(&ipm(HessianMode::Exact), &mut NoObserver)
        .unwrap();
    assert!(sol.status.is_success());
    sol.times
        .iter()
        .zip(&sol.states)
        .map(|(t, x)| (x[0] - t.cos()).abs())
        .fold(0.0, f64::max)
}

#[test]
fn backward_euler_is_first_order() {
    let e: Vec<f64> = [20, 40, 80]
        .iter()
        .map(|&n| oscillator_error(BackwardEuler, n))
        .collect();
    for w in e.windows(2) {
        let ratio = w[0] / w[1];
        assert!((ratio - 2.0).abs() < 0.25, "errors {e:?}");
    }
}

#[test]
fn midpoint_is_second_order() {
    let e: Vec<f64> = [20, 40, 80]
        .iter()
        .map(|&n| oscillator_error(Midpoint, n))
        .collect();
    for w in e.windows(2) {
        let ratio = w[0] / w[1];
        assert!((ratio - 4.0).abs() < 0.4, "errors {e:?}");
    }
}

#[test]
fn min_effort_midpoint_converges_at_second_order() {
    let e: Vec<f64> = [20, 40, 80]
        .iter()
        .map(|&n| cubic_error(&min_effort(Midpoint, n, HessianMode::Exact)))
        .collect();
    for w in e.windows(2) {
        assert!(w[0] / w[1] > 3.5, "errors {e:?}");
    }
    let e: Vec<f64> = [10, 20, 40]
        .iter()
        .map(|&n| cubic_error(&min_effort(BackwardEuler, n, HessianMode::Exact)))
        .collect();
    for w in e.windows(2) {
        assert!((w[0] / w[1] - 2.0).abs() < 0.3, "errors {e:?}");
    }
}

/// Periodic half cycle with a shift and a swap: s' = 1 + u0, y1' = u1, y2' = u2 with
/// s_N = s_0 + speed T, y1_N = y2_0, y2_N = y1_0, s_0 = 0, y1_0 = 0.3, and the time-averaged
/// cost (1/T) int u0^2 + u1^2 + u2^2 dt. Optimum: u0 = speed - 1, u1 = u2 = 0, y2 = 0.3,
/// J = (speed - 1)^2.
struct Shifted;
impl ExplicitDynamics for Shifted {
    fn n_states(&self) -> usize {
        3
    }
    fn n_controls(&self) -> usize {
        3
    }
    fn state_names(&self) -> Vec<String> {
        vec!["s".into(), "y1".into(), "y2".into()]
    }
    fn control_names(&self) -> Vec<String> {
        vec!["u0".into(), "u1".into(), "u2".into()]
    }
    fn rhs<D: DualNum<Primitive = f64> + Copy>(&self, _x: &[D], u: &[D], _p: &[D], out: &mut [D]) {
        out[0] = u[0] + 1.0;
        out[1] = u[1];
        out[2] = u[2];
    }
}
struct AllEffort;
impl RunningCost for AllEffort {
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, _x: &[D], u: &[D], _p: &[D]) -> D {
        u.iter().map(|v| *v * *v).sum()
    }
}

#[test]
fn periodic_shift_and_swap() {
    let n = 20;
    let speed = 1.6;
    let periodic = LinearEndpointConstraint::signed_permutation(
        "periodicity",
        vec![(0, 0, 1.0), (1, 2, 1.0), (2, 1, 1.0)],
    )
    .with_shift(0, 0.0, speed);
    let ocp = Ocp::new(Explicit(Shifted), BackwardEuler, n)
        .with_duration(Duration::Fixed(1.5))
        .add_running_cost(1.0, AllEffort)
        .with_time_averaged_running_cost(true)
        .add_linear_endpoint_constraint(periodic)
        .with_node_state_bounds(
            0,
            Bounds {
                lower: vec![0.0, 0.3, -10.0],
                upper: vec![0.0, 0.3, 10.0],
            },
        );
    let nlp = ocp.transcribe().unwrap();
    let names = nlp.constraint_names();
    assert!(names.iter().any(|s| s == "periodicity: y1"), "{names:?}");
    assert!(names.iter().any(|s| s == "dynamics node 7: d/dt y2"));
    let sol = ocp
        .solve(&ipm(HessianMode::Exact), &mut NoObserver)
        .unwrap();
    assert_eq!(sol.status, SolveStatus::Converged);
    assert!(
        (sol.objective - (speed - 1.0).powi(2)).abs() < 1e-6,
        "J = {}",
        sol.objective
    );
    assert!((sol.states[n][0] - speed * 1.5).abs() < 1e-6);
    for (x, u) in sol.states.iter().zip(&sol.controls).skip(1) {
        assert!(
            (u[0] - (speed - 1.0)).abs() < 1e-5 && u[1].abs() < 1e-5 && (x[2] - 0.3).abs() < 1e-5
        );
    }
}

/// Free-period periodic orbit: the harmonic oscillator with x_N = x_0, x_0 = (1, 0) fixed and T
/// free, min (T - 7)^2. With the midpoint rule (which conserves x^2 + v^2 exactly) the orbit
/// closes for T = 2 pi + O(h^2): the nearest period to 7 is 2 pi.
#[test]
fn periodic_orbit_with_free_period() {
    struct TargetPeriod;
    impl EndpointCost for TargetPeriod {
        fn eval<D: DualNum<Primitive = f64> + Copy>(
            &self,
            _a: &[D],
            _b: &[D],
            _p: &[D],
            t: D,
        ) -> D {
            (t - 7.0) * (t - 7.0)
        }
    }
    let n = 80;
    let guess = Guess {
        states: (0..=n)
            .map(|k| {
                let t = 6.0 * k as f64 / n as f64;
                vec![t.cos(), -t.sin()]
            })
            .collect(),
        controls: vec![vec![]; n + 1],
        duration: 6.0,
        parameters: vec![],
    };
    let ocp = Ocp::new(Explicit(Oscillator), Midpoint, n)
        .with_duration(Duration::Free {
            lower: 4.0,
            upper: 9.0,
        })
        .add_endpoint_cost(1.0, TargetPeriod)
        .add_linear_endpoint_constraint(LinearEndpointConstraint::periodic(2))
        .with_node_state_bounds(
            0,
            Bounds {
                lower: vec![1.0, 0.0],
                upper: vec![1.0, 0.0],
            },
        )
        .with_guess(guess);
    let sol = ocp
        .solve(&ipm(HessianMode::Exact), &mut NoObserver)
        .unwrap();
    assert!(sol.status.is_success(), "{:?}", sol.status);
    // Midpoint rotation angle per step is 2 atan(h/2): closes when N * 2 atan(T/(2N)) = 2 pi.
    let t_discrete = 2.0 * n as f64 * (std::f64::consts::PI / n as f64).tan();
    assert!(
        (sol.duration - t_discrete).abs() < 1e-6,
        "T = {} vs {t_discrete}",
        sol.duration
    );
}

#[test]
fn bad_ocp_input_names_the_field() {
    let n = 5;
    let ocp = Ocp::new(Explicit(Oscillator), BackwardEuler, n).with_guess(Guess::constant(
        &[1.0, f64::NAN],
        &[],
        1.0,
        &[],
        n,
    ));
    let e = ocp.transcribe().err().expect("NaN guess must be rejected");
    assert!(e.to_string().contains("guess.states[0]"), "{e}");
    let ocp = Ocp::new(Explicit(Oscillator), BackwardEuler, n).with_duration(Duration::Free {
        lower: 2.0,
        upper: 1.0,
    });
    let e = ocp.transcribe().err().unwrap();
    assert!(e.to_string().contains("duration"), "{e}");
    let ocp = Ocp::new(Explicit(Oscillator), BackwardEuler, n).with_node_state(0, &[1.0]);
    let e = ocp.transcribe().err().unwrap();
    assert!(e.to_string().contains("node_state_bounds"), "{e}");
}

/// A running cost that differs from node to node: `W (pos - sin(pi k/N))^2 + u^2`.
struct TrackSine {
    weight: f64,
}
impl RunningCost for TrackSine {
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, x: &[D], u: &[D], p: &[D]) -> D {
        self.eval_at(0, 1, x, u, p)
    }
    fn eval_at<D: DualNum<Primitive = f64> + Copy>(
        &self,
        node: usize,
        n_intervals: usize,
        x: &[D],
        u: &[D],
        _p: &[D],
    ) -> D {
        let r = (std::f64::consts::PI * node as f64 / n_intervals as f64).sin();
        (x[0] - r) * (x[0] - r) * self.weight + u[0] * u[0]
    }
}

/// Tracking with a node-dependent running cost: the solution follows the reference at every
/// node, and its objective equals the backward-Euler quadrature `h sum_{k=1}^N L_k` recomputed
/// here from the solution with each node's own reference (so the node index the transcription
/// passes is the node's).
#[test]
fn node_dependent_running_cost_tracks_its_reference() {
    let n = 20;
    let ocp = Ocp::new(
        Explicit(DoubleIntegrator {
            u_max: f64::INFINITY,
        }),
        BackwardEuler,
        n,
    )
    .with_duration(Duration::Fixed(1.0))
    .add_running_cost(1.0, TrackSine { weight: 1e6 })
    .with_node_state(0, &[0.0, std::f64::consts::PI]);
    let sol = ocp
        .solve(&ipm(HessianMode::Exact), &mut NoObserver)
        .unwrap();
    assert!(sol.status.is_success(), "{:?}", sol.status);
    let h = 1.0 / n as f64;
    let mut j = 0.0;
    for k in 1..=n {
        let r = (std::f64::consts::PI * k as f64 / n as f64).sin();
        let e = sol.states[k][0] - r;
        assert!(e.abs() < 0.01, "node {k}: {} vs {r}", sol.states[k][0]);
        j += h * (1e6 * e * e + sol.controls[k][0].powi(2));
    }
    assert!(
        (sol.objective - j).abs() < 1e-8 * j,
        "{} vs {j}",
        sol.objective
    );
}

/// `(d velocity / dt)^2` as a running cost of the state derivative (the backward difference
/// quotient), not of the control.
struct AccelerationRate;
impl RunningCost for AccelerationRate {
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, _x: &[D], _u: &[D], _p: &[D]) -> D {
        unreachable!("evaluated with its rates")
    }
    fn dependencies(&self) -> Option<Vec<usize>> {
        Some(Vec::new())
    }
    fn rate_dependencies(&self) -> Vec<usize> {
        vec![1]
    }
    fn eval_with_rates<D: DualNum<Primitive = f64> + Copy>(
        &self,
        _node: usize,
        _n_intervals: usize,
        _x: &[D],
        xdot: &[D],
        _u: &[D],
        _p: &[D],
    ) -> D {
        xdot[1] * xdot[1]
    }
}

/// Rest to rest over a unit distance in a free time, `min int a^2 dt + T`: closed form
/// `J(T) = 12/T^3 + T`, so `T* = 36^(1/4)` and `J* = 4 T*/3`. The cost written on the state
/// derivative (`(d vel/dt)^2`, which backward Euler's defect makes equal to `u^2` node by node)
/// must give the same discrete optimum as the cost written on the control, and both must be
/// near the closed form. Exercises the rate cost's dependence on both nodes and on `T`.
#[test]
fn a_cost_on_state_derivatives_equals_the_same_cost_on_the_control() {
    let n = 40;
    let solve = |rate: bool| {
        let mut ocp = Ocp::new(
            Explicit(DoubleIntegrator {
                u_max: f64::INFINITY,
            }),
            BackwardEuler,
            n,
        )
        .with_duration(Duration::Free {
            lower: 0.5,
            upper: 10.0,
        })
        .add_endpoint_cost(1.0, Duration_)
        .with_node_state(0, &[0.0, 0.0])
        .with_node_state(n, &[1.0, 0.0]);
        ocp = if rate {
            ocp.add_running_cost(1.0, AccelerationRate)
        } else {
            ocp.add_running_cost(1.0, Effort)
        };
        let sol = ocp
            .solve(&ipm(HessianMode::Exact), &mut NoObserver)
            .unwrap();
        assert!(sol.status.is_success(), "rate {rate}: {:?}", sol.status);
        sol
    };
    let (on_u, on_rate) = (solve(false), solve(true));
    let t_star = 36f64.powf(0.25);
    assert!(
        (on_rate.objective - on_u.objective).abs() < 1e-6 * on_u.objective,
        "J: {} vs {}",
        on_rate.objective,
        on_u.objective
    );
    assert!(
        (on_rate.duration - on_u.duration).abs() < 1e-5,
        "T: {} vs {}",
        on_rate.duration,
        on_u.duration
    );
    assert!(
        (on_rate.duration - t_star).abs() < 0.05 * t_star,
        "T = {} against {t_star}",
        on_rate.duration
    );
    assert!(
        (on_rate.objective - 4.0 * t_star / 3.0).abs() < 0.05 * 4.0 * t_star / 3.0,
        "J = {}",
        on_rate.objective
    );
}
