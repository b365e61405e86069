//! The KKT factorisation is pluggable: the solver runs on a dense `LDL^T` stand-in written
//! here (inertia from a symmetric eigendecomposition, solves by LU: nothing shared with faer's
//! sparse `LBL^T`) and finds the same solutions as with the default.
#![allow(clippy::needless_range_loop)]
use collocation::*;
use nalgebra::{DMatrix, DVector};
use num_dual::DualNum;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// Dense symmetric factorisation for tests: counts its numeric factorisations.
struct Dense {
    pattern: Option<LowerPattern>,
    lu: Option<nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>>,
    calls: Arc<AtomicUsize>,
}

impl SymmetricFactorization for Dense {
    fn analyse(&mut self, pattern: &LowerPattern) -> Result<(), String> {
        if pattern.col_ptr.len() != pattern.dim + 1 {
            return Err("bad column pointers".into());
        }
        self.pattern = Some(pattern.clone());
        Ok(())
    }

    fn factorize(&mut self, values: &[f64]) -> Inertia {
        self.calls.fetch_add(1, Ordering::Relaxed);
        let p = self.pattern.as_ref().expect("analysed");
        let mut a = DMatrix::<f64>::zeros(p.dim, p.dim);
        for c in 0..p.dim {
            for q in p.col_ptr[c]..p.col_ptr[c + 1] {
                let r = p.row_idx[q];
                a[(r, c)] = values[q];
                a[(c, r)] = values[q];
            }
        }
        let eig = a.clone().symmetric_eigen().eigenvalues;
        // Zero below 1e-15 of the largest eigenvalue: the solver keeps a floor of 1e-9 on the
        // constraint block, whose eigenvalues must keep their sign.
        let scale = eig.amax().max(1.0);
        let mut inertia = Inertia::default();
        for &l in eig.iter() {
            if !l.is_finite() || l.abs() <= 1e-15 * scale {
                inertia.zero += 1;
            } else if l > 0.0 {
                inertia.positive += 1;
            } else {
                inertia.negative += 1;
            }
        }
        self.lu = Some(a.lu());
        inertia
    }

    fn solve_in_place(&mut self, rhs: &mut [f64]) {
        let b = DVector::from_column_slice(rhs);
        let x = self
            .lu
            .as_ref()
            .and_then(|lu| lu.solve(&b))
            .unwrap_or_else(|| DVector::from_element(rhs.len(), f64::NAN));
        rhs.copy_from_slice(x.as_slice());
    }
}

fn dense(calls: &Arc<AtomicUsize>) -> Factorization {
    let calls = calls.clone();
    Factorization::new(move || {
        Box::new(Dense {
            pattern: None,
            lu: None,
            calls: calls.clone(),
        })
    })
}

/// Pendulum theta'' = -g sin(theta) + u.
struct Pendulum;
impl ExplicitDynamics for Pendulum {
    fn n_states(&self) -> usize {
        2
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn state_names(&self) -> Vec<String> {
        vec!["theta".into(), "omega".into()]
    }
    fn control_names(&self) -> Vec<String> {
        vec!["torque".into()]
    }
    fn rhs<D: DualNum<Primitive = f64> + Copy>(&self, x: &[D], u: &[D], _p: &[D], out: &mut [D]) {
        out[0] = x[1];
        out[1] = -x[0].sin() * 9.81 + u[0];
    }
}

struct Effort;
impl RunningCost for Effort {
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, _x: &[D], u: &[D], _p: &[D]) -> D {
        u[0] * u[0]
    }
}

/// A pendulum swing-up in 5 s with torque limits: nonconvex.
fn swing_up() -> Ocp<Explicit<Pendulum>, BackwardEuler> {
    let n = 30;
    let pi = std::f64::consts::PI;
    Ocp::new(Explicit(Pendulum), BackwardEuler, n)
        .with_control_bounds(Bounds::uniform(1, -5.0, 5.0))
        .with_duration(Duration::Fixed(5.0))
        .add_running_cost(1.0, Effort)
        .with_node_state(0, &[0.0, 0.0])
        .with_node_state(n, &[pi, 0.0])
        .with_guess(Guess::constant(&[0.0, 0.0], &[0.0], 5.0, &[], n))
}

#[test]
fn a_dense_factorisation_plugged_in_finds_the_same_swing_up() {
    // A swing-up with torque limits: nonconvex, so the inertia correction is exercised.
    let ocp = swing_up();
    let faer = ocp
        .solve(&InteriorPoint::default(), &mut NoObserver)
        .unwrap();
    let calls = Arc::new(AtomicUsize::new(0));
    let solver = InteriorPoint::default().with_factorization(dense(&calls));
    let other = ocp.solve(&solver, &mut NoObserver).unwrap();
    assert_eq!(faer.status, SolveStatus::Converged, "{:?}", faer.status);
    assert_eq!(other.status, SolveStatus::Converged, "{:?}", other.status);
    // Every factorisation of the solve went through the plugged-in solver.
    assert_eq!(
        calls.load(Ordering::Relaxed),
        other.nlp.timings.n_factorizations
    );
    assert!(calls.load(Ordering::Relaxed) >= other.nlp.iterations);
    assert!(
        (faer.objective - other.objective).abs() < 1e-7 * faer.objective.abs(),
        "{} vs {}",
        faer.objective,
        other.objective
    );
    for (a, b) in faer.nlp.x.iter().zip(&other.nlp.x) {
        assert!((a - b).abs() < 1e-5, "{a} vs {b}");
    }
}

#[test]
fn trials_factorised_at_once_give_the_same_iterates_to_the_bit() {
    // The swing-up's inertia correction needs shifts in streaks. Factorising the next trials
    // of the sequence at once (each in its own instance, on its own thread) must pick the same
    // trial as trying them one after another: same iterates, shifts and multipliers to the
    // bit, in fewer rounds of factorisations.
    let ocp = swing_up();
    let solve = |trial_threads: usize, calls: &Arc<AtomicUsize>| {
        let settings = IpmSettings {
            trial_threads,
            ..IpmSettings::default()
        };
        let solver = InteriorPoint::new(settings)
            .unwrap()
            .with_factorization(dense(calls));
        ocp.solve(&solver, &mut NoObserver).unwrap()
    };
    let (one_calls, three_calls) = (Arc::new(AtomicUsize::new(0)), Arc::new(AtomicUsize::new(0)));
    let one = solve(1, &one_calls);
    let three = solve(3, &three_calls);
    assert_eq!(one.status, SolveStatus::Converged, "{:?}", one.status);
    let shifted = one
        .nlp
        .history
        .iter()
        .filter(|r| r.regularization > 0.0)
        .count();
    assert!(
        shifted >= 3,
        "only {shifted} shifted iterations: not a test of the trials"
    );
    assert_eq!(one.nlp.iterations, three.nlp.iterations);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&one.nlp.x), bits(&three.nlp.x));
    assert_eq!(bits(&one.nlp.lambda), bits(&three.nlp.lambda));
    assert_eq!(bits(&one.nlp.z_lower), bits(&three.nlp.z_lower));
    let shifts = |s: &OcpSolution| {
        s.nlp
            .history
            .iter()
            .map(|r| r.regularization.to_bits())
            .collect::<Vec<_>>()
    };
    assert_eq!(shifts(&one), shifts(&three));
    // The records count the trials examined, as one after another.
    let counts = |s: &OcpSolution| {
        s.nlp
            .history
            .iter()
            .map(|r| r.factorizations)
            .collect::<Vec<_>>()
    };
    assert_eq!(counts(&one), counts(&three));
    // One after another: one factorisation per round. At once: every factorisation still went
    // through the plugged-in solver, in fewer rounds than the sequential solve's count.
    let (t1, t3) = (&one.nlp.timings, &three.nlp.timings);
    assert_eq!(t1.n_factorization_rounds, t1.n_factorizations);
    assert_eq!(one_calls.load(Ordering::Relaxed), t1.n_factorizations);
    assert_eq!(three_calls.load(Ordering::Relaxed), t3.n_factorizations);
    assert!(
        t3.n_factorization_rounds < t1.n_factorizations,
        "{} rounds at once against {} factorisations one after another",
        t3.n_factorization_rounds,
        t1.n_factorizations
    );
}

#[test]
fn zero_trial_threads_is_refused_naming_the_setting() {
    let err = InteriorPoint::new(IpmSettings {
        trial_threads: 0,
        ..IpmSettings::default()
    })
    .unwrap_err()
    .to_string();
    assert!(err.contains("trial_threads"), "{err}");
}
