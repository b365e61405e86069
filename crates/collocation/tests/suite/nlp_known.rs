//! Nonlinear programs with published optima.
#![allow(clippy::needless_range_loop)]
use collocation::*;

/// Hock & Schittkowski problem 71: min x1 x4 (x1+x2+x3) + x3 s.t. x1x2x3x4 >= 25,
/// sum x_i^2 = 40, 1 <= x <= 5; x0 = (1,5,5,1); f* = 17.0140173.
struct Hs071;
impl Nlp for Hs071 {
    fn n_variables(&self) -> usize {
        4
    }
    fn n_constraints(&self) -> usize {
        2
    }
    fn variable_bounds(&self) -> Bounds {
        Bounds::uniform(4, 1.0, 5.0)
    }
    fn constraint_bounds(&self) -> Bounds {
        Bounds {
            lower: vec![25.0, 40.0],
            upper: vec![f64::INFINITY, 40.0],
        }
    }
    fn initial_point(&self) -> Vec<f64> {
        vec![1.0, 5.0, 5.0, 1.0]
    }
    fn objective(&self, x: &[f64]) -> f64 {
        x[0] * x[3] * (x[0] + x[1] + x[2]) + x[2]
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        g[0] = x[3] * (2.0 * x[0] + x[1] + x[2]);
        g[1] = x[0] * x[3];
        g[2] = x[0] * x[3] + 1.0;
        g[3] = x[0] * (x[0] + x[1] + x[2]);
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) {
        c[0] = x[0] * x[1] * x[2] * x[3];
        c[1] = x.iter().map(|v| v * v).sum();
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        (0..2).flat_map(|r| (0..4).map(move |c| (r, c))).collect()
    }
    fn jacobian_values(&self, x: &[f64], v: &mut [f64]) {
        v[0] = x[1] * x[2] * x[3];
        v[1] = x[0] * x[2] * x[3];
        v[2] = x[0] * x[1] * x[3];
        v[3] = x[0] * x[1] * x[2];
        for i in 0..4 {
            v[4 + i] = 2.0 * x[i];
        }
    }
    fn hessian_structure(&self) -> Option<Vec<(usize, usize)>> {
        Some((0..4).flat_map(|r| (0..=r).map(move |c| (r, c))).collect())
    }
    fn hessian_values(&self, x: &[f64], s: f64, l: &[f64], v: &mut [f64]) {
        // order: (0,0) (1,0) (1,1) (2,0) (2,1) (2,2) (3,0) (3,1) (3,2) (3,3)
        v[0] = s * 2.0 * x[3] + l[1] * 2.0;
        v[1] = s * x[3] + l[0] * x[2] * x[3];
        v[2] = l[1] * 2.0;
        v[3] = s * x[3] + l[0] * x[1] * x[3];
        v[4] = l[0] * x[0] * x[3];
        v[5] = l[1] * 2.0;
        v[6] = s * (2.0 * x[0] + x[1] + x[2]) + l[0] * x[1] * x[2];
        v[7] = s * x[0] + l[0] * x[0] * x[2];
        v[8] = s * x[0] + l[0] * x[0] * x[1];
        v[9] = l[1] * 2.0;
    }
}

fn solve(nlp: &dyn Nlp, hessian: HessianMode) -> NlpSolution {
    let s = InteriorPoint::new(IpmSettings {
        hessian,
        ..Default::default()
    })
    .unwrap();
    s.solve(nlp, &mut NoObserver).unwrap()
}

#[test]
fn hs071_exact_hessian() {
    let sol = solve(&Hs071, HessianMode::Exact);
    assert_eq!(
        sol.status,
        SolveStatus::Converged,
        "{:?}",
        sol.history.last()
    );
    assert!(
        (sol.objective - 17.0140173).abs() < 1e-6,
        "f = {}",
        sol.objective
    );
    let x_ref = [1.0, 4.7429994, 3.8211503, 1.3794082];
    for i in 0..4 {
        assert!((sol.x[i] - x_ref[i]).abs() < 1e-5, "x = {:?}", sol.x);
    }
    // Active lower bound on x1 at the optimum: its multiplier must be positive.
    assert!(sol.z_lower[0] > 0.1, "z_L = {:?}", sol.z_lower);
    assert!(sol.iterations < 30);
}

#[test]
fn hs071_bfgs() {
    let sol = solve(&Hs071, HessianMode::PartitionedBfgs);
    assert!(sol.status.is_success(), "{:?}", sol.status);
    assert!(
        (sol.objective - 17.0140173).abs() < 1e-5,
        "f = {}",
        sol.objective
    );
    // The published optimum (Hock & Schittkowski 1981, problem 71).
    let x_ref = [1.0, 4.7429994, 3.8211503, 1.3794082];
    for i in 0..4 {
        assert!((sol.x[i] - x_ref[i]).abs() < 1e-4, "x = {:?}", sol.x);
    }
}

/// Rosenbrock on the unit disk: min (1-x)^2 + 100 (y-x^2)^2 s.t. x^2 + y^2 <= 1.
/// Known optimum (MATLAB fmincon documentation example): x = (0.7864, 0.6177), f = 0.045674.
struct DiskRosenbrock;
impl Nlp for DiskRosenbrock {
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
        Bounds {
            lower: vec![f64::NEG_INFINITY],
            upper: vec![1.0],
        }
    }
    fn initial_point(&self) -> Vec<f64> {
        vec![0.0, 0.0]
    }
    fn objective(&self, x: &[f64]) -> f64 {
        (1.0 - x[0]).powi(2) + 100.0 * (x[1] - x[0] * x[0]).powi(2)
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        g[0] = -2.0 * (1.0 - x[0]) - 400.0 * x[0] * (x[1] - x[0] * x[0]);
        g[1] = 200.0 * (x[1] - x[0] * x[0]);
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) {
        c[0] = x[0] * x[0] + x[1] * x[1];
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (0, 1)]
    }
    fn jacobian_values(&self, x: &[f64], v: &mut [f64]) {
        v[0] = 2.0 * x[0];
        v[1] = 2.0 * x[1];
    }
    fn hessian_structure(&self) -> Option<Vec<(usize, usize)>> {
        Some(vec![(0, 0), (1, 0), (1, 1)])
    }
    fn hessian_values(&self, x: &[f64], s: f64, l: &[f64], v: &mut [f64]) {
        v[0] = s * (2.0 - 400.0 * x[1] + 1200.0 * x[0] * x[0]) + 2.0 * l[0];
        v[1] = s * (-400.0 * x[0]);
        v[2] = s * 200.0 + 2.0 * l[0];
    }
}

#[test]
fn constrained_rosenbrock() {
    for mode in [HessianMode::Exact, HessianMode::PartitionedBfgs] {
        let sol = solve(&DiskRosenbrock, mode);
        assert!(sol.status.is_success(), "{mode:?}: {:?}", sol.status);
        assert!(
            (sol.x[0] - 0.7864).abs() < 2e-4 && (sol.x[1] - 0.6177).abs() < 2e-4,
            "{mode:?}: {:?}",
            sol.x
        );
        assert!(
            (sol.objective - 0.045674).abs() < 1e-5,
            "{mode:?}: {}",
            sol.objective
        );
        assert!(sol.lambda[0] > 0.0);
    }
}

/// x^2 + y^2 <= 1 and x + y >= 3 cannot both hold: the minimum violation is 3 - sqrt(2) > 0.
struct Infeasible;
impl Nlp for Infeasible {
    fn n_variables(&self) -> usize {
        2
    }
    fn n_constraints(&self) -> usize {
        2
    }
    fn variable_bounds(&self) -> Bounds {
        Bounds::unbounded(2)
    }
    fn constraint_bounds(&self) -> Bounds {
        Bounds {
            lower: vec![f64::NEG_INFINITY, 3.0],
            upper: vec![1.0, f64::INFINITY],
        }
    }
    fn initial_point(&self) -> Vec<f64> {
        vec![0.1, -0.3]
    }
    fn objective(&self, x: &[f64]) -> f64 {
        x[0] * x[0] + 2.0 * x[1] * x[1]
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * x[0];
        g[1] = 4.0 * x[1];
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) {
        c[0] = x[0] * x[0] + x[1] * x[1];
        c[1] = x[0] + x[1];
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![(0, 0), (0, 1), (1, 0), (1, 1)]
    }
    fn jacobian_values(&self, x: &[f64], v: &mut [f64]) {
        v[0] = 2.0 * x[0];
        v[1] = 2.0 * x[1];
        v[2] = 1.0;
        v[3] = 1.0;
    }
    fn hessian_structure(&self) -> Option<Vec<(usize, usize)>> {
        Some(vec![(0, 0), (1, 1)])
    }
    fn hessian_values(&self, _x: &[f64], s: f64, l: &[f64], v: &mut [f64]) {
        v[0] = 2.0 * s + 2.0 * l[0];
        v[1] = 4.0 * s + 2.0 * l[0];
    }
}

#[test]
fn infeasible_problem_is_reported() {
    let sol = solve(&Infeasible, HessianMode::Exact);
    assert_eq!(
        sol.status,
        SolveStatus::LocallyInfeasible,
        "{:?}",
        sol.history.last()
    );
    assert!(sol.primal_infeasibility > 0.1);
    let v = nlp_violations(&Infeasible, &sol.x, 5);
    assert!(!v.is_empty());
}

/// min (x-2)^2 + (y+1)^2 with 0 <= x <= 1, y >= 0: optimum (1, 0), f = 2, z_U[x] = 2, z_L[y] = 2.
struct ActiveBounds;
impl Nlp for ActiveBounds {
    fn n_variables(&self) -> usize {
        2
    }
    fn n_constraints(&self) -> usize {
        0
    }
    fn variable_bounds(&self) -> Bounds {
        Bounds {
            lower: vec![0.0, 0.0],
            upper: vec![1.0, f64::INFINITY],
        }
    }
    fn constraint_bounds(&self) -> Bounds {
        Bounds::unbounded(0)
    }
    fn initial_point(&self) -> Vec<f64> {
        vec![0.5, 3.0]
    }
    fn objective(&self, x: &[f64]) -> f64 {
        (x[0] - 2.0).powi(2) + (x[1] + 1.0).powi(2)
    }
    fn gradient(&self, x: &[f64], g: &mut [f64]) {
        g[0] = 2.0 * (x[0] - 2.0);
        g[1] = 2.0 * (x[1] + 1.0);
    }
    fn constraints(&self, _x: &[f64], _c: &mut [f64]) {}
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![]
    }
    fn jacobian_values(&self, _x: &[f64], _v: &mut [f64]) {}
    fn hessian_structure(&self) -> Option<Vec<(usize, usize)>> {
        Some(vec![(0, 0), (1, 1)])
    }
    fn hessian_values(&self, _x: &[f64], s: f64, _l: &[f64], v: &mut [f64]) {
        v[0] = 2.0 * s;
        v[1] = 2.0 * s;
    }
}

#[test]
fn bounds_active_at_optimum() {
    let sol = solve(&ActiveBounds, HessianMode::Exact);
    assert_eq!(sol.status, SolveStatus::Converged);
    assert!(
        (sol.x[0] - 1.0).abs() < 1e-7 && sol.x[1].abs() < 1e-7,
        "{:?}",
        sol.x
    );
    assert!((sol.objective - 2.0).abs() < 1e-7);
    assert!(
        (sol.z_upper[0] - 2.0).abs() < 1e-5 && (sol.z_lower[1] - 2.0).abs() < 1e-5,
        "{:?} {:?}",
        sol.z_lower,
        sol.z_upper
    );
}

struct BadGuess;
impl Nlp for BadGuess {
    fn n_variables(&self) -> usize {
        2
    }
    fn n_constraints(&self) -> usize {
        0
    }
    fn variable_bounds(&self) -> Bounds {
        Bounds {
            lower: vec![0.0, 2.0],
            upper: vec![1.0, 1.0],
        }
    }
    fn constraint_bounds(&self) -> Bounds {
        Bounds::unbounded(0)
    }
    fn initial_point(&self) -> Vec<f64> {
        vec![f64::NAN, 0.0]
    }
    fn objective(&self, _x: &[f64]) -> f64 {
        0.0
    }
    fn gradient(&self, _x: &[f64], _g: &mut [f64]) {}
    fn constraints(&self, _x: &[f64], _c: &mut [f64]) {}
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        vec![]
    }
    fn jacobian_values(&self, _x: &[f64], _v: &mut [f64]) {}
}

#[test]
fn bad_input_is_an_error_naming_the_field() {
    let e = InteriorPoint::default()
        .solve(&BadGuess, &mut NoObserver)
        .unwrap_err();
    assert!(
        matches!(&e, CollocationError::InvalidBounds { field, index: 1, .. } if field == "variable_bounds"),
        "{e}"
    );
    let e = InteriorPoint::new(IpmSettings {
        tol: -1.0,
        ..Default::default()
    })
    .unwrap_err();
    assert!(
        matches!(&e, CollocationError::InvalidSetting { field, value, .. } if field == "tol" && *value == -1.0),
        "{e}"
    );
    let e = InteriorPoint::new(IpmSettings {
        hessian: HessianMode::ExactConvexifiedFallback {
            above_delta_w: f64::NAN,
            stall_iterations: 30,
        },
        ..Default::default()
    })
    .unwrap_err();
    assert!(
        matches!(&e, CollocationError::InvalidSetting { field, .. } if field == "hessian.above_delta_w"),
        "{e}"
    );
    for stall_iterations in [1, 2] {
        let e = InteriorPoint::new(IpmSettings {
            hessian: HessianMode::ExactConvexifiedFallback {
                above_delta_w: 1.0,
                stall_iterations,
            },
            ..Default::default()
        })
        .unwrap_err();
        assert!(
            matches!(&e, CollocationError::InvalidSetting { field, value, .. } if field == "hessian.stall_iterations" && *value == stall_iterations as f64),
            "{e}"
        );
    }
    for stall_iterations in [0, 3, 30] {
        let ok = InteriorPoint::new(IpmSettings {
            hessian: HessianMode::ExactConvexifiedFallback {
                above_delta_w: 1.0,
                stall_iterations,
            },
            ..Default::default()
        });
        assert!(ok.is_ok(), "stall_iterations {stall_iterations}");
    }
}
