//! The implicit integrator against closed-form solutions: order 1 (backward Euler) and order 2
//! (BDF2), stability far above the explicit step limit on a stiff problem, named errors.
use collocation::*;
use num_dual::DualNum;

/// `x'' = -w^2 x + u` as `[x, v]`, implicit form; `u = 0` unless given.
struct Oscillator(f64);
impl Dynamics for Oscillator {
    fn n_states(&self) -> usize {
        2
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn state_names(&self) -> Vec<String> {
        vec!["x".into(), "v".into()]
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
        out[1] = xd[1] + x[0] * (self.0 * self.0) - u[0];
    }
}

/// `x' = lambda x` (stiff for large negative `lambda`), written with a nonlinear identity
/// `exp(ln(...))`-free form but an implicit mass factor `(1 + x^2) x' = lambda x (1 + x^2)`.
struct Decay(f64);
impl Dynamics for Decay {
    fn n_states(&self) -> usize {
        1
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn state_names(&self) -> Vec<String> {
        vec!["x".into()]
    }
    fn control_names(&self) -> Vec<String> {
        vec!["u".into()]
    }
    fn residual<D: DualNum<Primitive = f64> + Copy>(
        &self,
        x: &[D],
        xd: &[D],
        _u: &[D],
        _p: &[D],
        out: &mut [D],
    ) {
        let w = x[0] * x[0] + 1.0;
        out[0] = (xd[0] - x[0] * self.0) * w;
    }
}

fn run<M: Dynamics>(model: &M, x0: &[f64], t_end: f64, h: f64, order: BdfOrder) -> Integration {
    let s = IntegratorSettings {
        step: h,
        order,
        ..IntegratorSettings::default()
    };
    integrate(
        model,
        x0,
        &[],
        0.0,
        t_end,
        &s,
        &mut |_, _| vec![0.0],
        &mut |_, _| None,
    )
    .unwrap()
}

#[test]
fn converges_at_order_one_and_two() {
    for (order, want) in [(BdfOrder::One, 2.0), (BdfOrder::Two, 4.0)] {
        // decay: x(1) = e^-1
        let err = |h: f64| {
            let r = run(&Decay(-1.0), &[1.0], 1.0, h, order);
            assert_eq!(r.stop, StopReason::Completed);
            (r.states.last().unwrap()[0] - (-1.0f64).exp()).abs()
        };
        let (e1, e2) = (err(0.01), err(0.005));
        let ratio = e1 / e2;
        assert!(
            (ratio - want).abs() < 0.15 * want,
            "{order:?} decay ratio {ratio}"
        );
        // oscillator: x(t) = cos(w t)
        let w = 2.0;
        let err = |h: f64| {
            let r = run(&Oscillator(w), &[1.0, 0.0], 1.0, h, order);
            (r.states.last().unwrap()[0] - (w * 1.0f64).cos()).abs()
        };
        let ratio = err(0.01) / err(0.005);
        assert!(
            (ratio - want).abs() < 0.15 * want,
            "{order:?} oscillator ratio {ratio}"
        );
    }
}

#[test]
fn stiff_decay_is_stable_far_above_the_explicit_limit() {
    // lambda = -1e4: explicit Euler needs h < 2e-4; take h = 1e-2 (50x).
    for order in [BdfOrder::One, BdfOrder::Two] {
        let r = run(&Decay(-1e4), &[1.0], 0.5, 1e-2, order);
        assert_eq!(r.stop, StopReason::Completed);
        let mut prev = 1.0f64;
        for x in &r.states[1..] {
            assert!(
                x[0].abs() <= prev.abs() + 1e-12,
                "{order:?}: growth to {}",
                x[0]
            );
            prev = x[0];
        }
        assert!(prev.abs() < 1e-3, "{order:?}: x(0.5) = {prev}");
    }
}

#[test]
fn bad_input_is_a_named_error() {
    let s = IntegratorSettings {
        step: -1.0,
        ..IntegratorSettings::default()
    };
    let e = integrate(
        &Decay(-1.0),
        &[1.0],
        &[],
        0.0,
        1.0,
        &s,
        &mut |_, _| vec![0.0],
        &mut |_, _| None,
    )
    .unwrap_err();
    assert!(
        matches!(&e, CollocationError::InvalidSetting { field, value, .. } if field == "step" && *value == -1.0),
        "{e}"
    );
    let e = integrate(
        &Decay(-1.0),
        &[f64::NAN],
        &[],
        0.0,
        1.0,
        &IntegratorSettings::default(),
        &mut |_, _| vec![0.0],
        &mut |_, _| None,
    )
    .unwrap_err();
    assert!(
        matches!(&e, CollocationError::InvalidSetting { field, value, .. } if field == "x0" && value.is_nan()),
        "{e}"
    );
    let e = integrate(
        &Decay(-1.0),
        &[1.0, 2.0],
        &[],
        0.0,
        1.0,
        &IntegratorSettings::default(),
        &mut |_, _| vec![0.0],
        &mut |_, _| None,
    )
    .unwrap_err();
    assert!(
        matches!(&e, CollocationError::DimensionMismatch { field, expected: 1, got: 2 } if field == "x0"),
        "{e}"
    );
}

#[test]
fn stop_condition_ends_the_run_and_keeps_the_states() {
    let r = integrate(
        &Decay(-1.0),
        &[1.0],
        &[],
        0.0,
        10.0,
        &IntegratorSettings {
            step: 0.01,
            ..IntegratorSettings::default()
        },
        &mut |_, _| vec![0.0],
        &mut |_, x| (x[0] < 0.5).then(|| "below half".to_string()),
    )
    .unwrap();
    assert_eq!(r.stop, StopReason::Condition("below half".into()));
    let t = *r.times.last().unwrap();
    assert!((t - 2f64.ln()).abs() < 0.02, "stopped at {t}");
}

/// `x' = -x` for `x >= 0.5`; below, the residual is not a number (a model evaluated outside its
/// domain, like a muscle at a negative fibre length).
struct NanBelowHalf;
impl Dynamics for NanBelowHalf {
    fn n_states(&self) -> usize {
        2
    }
    fn n_controls(&self) -> usize {
        1
    }
    fn state_names(&self) -> Vec<String> {
        vec!["x".into(), "y".into()]
    }
    fn control_names(&self) -> Vec<String> {
        vec!["u".into()]
    }
    fn residual<D: DualNum<Primitive = f64> + Copy>(
        &self,
        x: &[D],
        xd: &[D],
        _u: &[D],
        _p: &[D],
        out: &mut [D],
    ) {
        out[0] = xd[0] + x[0];
        // Finite when x >= 0.5, NaN (sqrt of a negative number) below.
        out[1] = xd[1] + x[1] + (x[0] - 0.5).sqrt() * 0.0;
    }
}

#[test]
fn a_residual_that_is_not_a_number_ends_the_run_as_a_failure() {
    let r = integrate(
        &NanBelowHalf,
        &[1.0, 1.0],
        &[],
        0.0,
        2.0,
        &IntegratorSettings {
            step: 0.01,
            ..IntegratorSettings::default()
        },
        &mut |_, _| vec![0.0],
        &mut |_, _| None,
    )
    .unwrap();
    // x(t) = exp(-t) reaches 0.5 at t = ln 2: the run must stop there as a failure, never count
    // the NaN residual as zero and go on.
    assert!(
        matches!(r.stop, StopReason::NewtonFailure { .. }),
        "{:?}",
        r.stop
    );
    let t_end = *r.times.last().unwrap();
    assert!((t_end - 2f64.ln()).abs() < 0.02, "stopped at {t_end}");
    assert!(r.states.iter().flatten().all(|v| v.is_finite()));
    assert!(r.max_residual.is_finite());
}
