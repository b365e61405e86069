//! The gait prediction of the paper's section 3.2 as an optimal-control problem.
//!
//! * Dynamics: the 50-state implicit gait model ([`crate::model`]), backward Euler
//!   (paper Eq. 24) on equal intervals of a free duration.
//! * Symmetry: one **half** gait cycle is solved, from a state `x_0` to `x_{N/2}`, with the left
//!   and right sides swapped at the end: `x_{N/2} = S x_0 + (v T/2) e_x`, where `S` swaps every
//!   right-side state (joint angles and speeds, fibre lengths, activations) with its left twin
//!   and `e_x` is the horizontal hip position. The mirrored half then completes the full cycle,
//!   which satisfies the paper's periodicity (Eq. 33-34) by construction, with `N` intervals
//!   of `h = T/N` over the full cycle as in the paper (100 by default). This halves the problem
//!   (the gait2d and opty codes do the same, `docs/predict.md`).
//! * Objective: Eq. 35, the volume-weighted mean over the cycle of `a_i^e` (`e = 2` in the
//!   paper; other exponents as in Ackermann & van den Bogert 2010), with `V_i ~ F_max L_ceopt`.
//!   No term tracks measured data.
//! * Speed: the average speed is imposed through the shift `v T/2` of the hip over the half cycle.

use collocation::{
    BackwardEuler, Duration, Dynamics, EndpointConstraint, Guess, HessianMode, InteriorPoint,
    IpmSettings, IterationRecord, LinearEndpointConstraint, NlpSolution, Observer, Ocp,
    OcpSolution, RunningCost, SolveStatus,
};
use contact::ContactModel;
use gait::model::{GaitModel, ACT, LCE, N_MUSCLES, N_STATES, QD};
use lowlimb_dyn::{Body, Skeleton};
use musculo_core::{Muscle, MusclePath};
use num_dual::DualNum;
use std::f64::consts::PI;
use thiserror::Error;

/// Errors of the prediction (bad options or guesses; a failed solve is not an error but a
/// [`SolveStatus`] on the result).
#[derive(Debug, Error)]
pub enum PredictError {
    /// An option out of range.
    #[error("invalid option {field} = {value}: {reason}")]
    InvalidOption {
        /// Option name.
        field: String,
        /// Given value.
        value: String,
        /// Why.
        reason: String,
    },
    /// A guess that does not fit the model.
    #[error("invalid initial guess: {0}")]
    InvalidGuess(String),
    /// The transcription rejected the problem.
    #[error(transparent)]
    Collocation(#[from] collocation::CollocationError),
}

/// Options of a prediction. Units: m/s, m/s^2, s.
#[derive(Clone, Debug, PartialEq)]
pub struct PredictOptions {
    /// Prescribed average walking speed (m/s). Default 1.1 (the paper's).
    pub speed_m_s: f64,
    /// Gravity (m/s^2). Default 1.62 (the Moon, the paper's headline case).
    pub gravity_m_s2: f64,
    /// Backward-Euler intervals over the full gait cycle (even; half of them are solved).
    /// Default 100 (the paper's).
    pub nodes: usize,
    /// Exponent `e` of the activations in the objective. Default 2 (paper Eq. 35).
    pub exponent: f64,
    /// Solver tolerance on the scaled optimality error (WB Eq. 5). Default 1e-6.
    pub tolerance: f64,
    /// Solver tolerance on the constraint violation (N, N m, rad/s, 1/s). Default 1e-4.
    pub constraint_tolerance: f64,
    /// Wall-clock limit of the whole prediction (s), all stages together; the solve then ends
    /// with status `time limit` and its best iterate. Default: none (infinite).
    pub time_limit_s: f64,
    /// Iteration limit per solve stage. Default 3000.
    pub max_iterations: usize,
    /// Bounds of the full cycle duration (s). Default 0.4 .. 4.
    pub duration_bounds_s: (f64, f64),
    /// Second derivatives for the solver. Default [`HessianMode::ExactConvexifiedFallback`].
    pub hessian: HessianMode,
    /// Factor on the objective inside the solver (the reported objective is Eq. 35 itself).
    /// Eq. 35 is of order 1e-2 while the dynamics rows are of order 1..1e3; scaling it up keeps
    /// the optimality test meaningful. Default 1000.
    pub objective_scale: f64,
    /// Initial barrier parameter of the interior-point method. Default 0.01.
    pub mu_init: f64,
    /// Seed of a random perturbation of the built-in guess (robustness studies); `None`
    /// (default): the unperturbed guess.
    pub guess_seed: Option<u64>,
    /// Intervals of the coarse first solve from the built-in guess (0 = none). Default 24.
    pub coarse_nodes: usize,
    /// Add the [`PhaseAnchor`] (legs crossing at the start). Default false: in our runs the
    /// unanchored problem converged at least as well (docs/prediction.md).
    pub anchor_phase: bool,
    /// Lower bound of the excitations (default 0, paper Eq. 32).
    pub min_excitation: f64,
    /// Lower bound of the excitations in the coarse first solve only (default 0.02; see
    /// docs/prediction.md): it keeps the multipliers of the excitation bounds away from zero
    /// while the solver looks for a gait from the built-in sketch; the requested solve then
    /// has [`PredictOptions::min_excitation`].
    pub coarse_min_excitation: f64,
}

impl Default for PredictOptions {
    fn default() -> Self {
        Self {
            speed_m_s: 1.1,
            gravity_m_s2: lowlimb_dyn::MOON_GRAVITY,
            nodes: 100,
            exponent: 2.0,
            tolerance: 1e-6,
            constraint_tolerance: 1e-4,
            time_limit_s: f64::INFINITY,
            max_iterations: 3000,
            duration_bounds_s: (0.4, 4.0),
            hessian: HessianMode::ExactConvexifiedFallback,
            objective_scale: 1000.0,
            anchor_phase: false,
            coarse_nodes: 24,
            guess_seed: None,
            mu_init: 0.01,
            min_excitation: 0.0,
            coarse_min_excitation: 0.02,
        }
    }
}

fn invalid(field: &str, value: impl ToString, reason: &str) -> PredictError {
    PredictError::InvalidOption {
        field: field.into(),
        value: value.to_string(),
        reason: reason.into(),
    }
}

impl PredictOptions {
    /// Checks every option; the error names the option and its value.
    pub fn validate(&self) -> Result<(), PredictError> {
        let s = self.speed_m_s;
        if !(s.is_finite() && s > 0.0 && s <= 5.0) {
            return Err(invalid(
                "speed",
                s,
                "must be a walking or running speed in (0, 5] m/s",
            ));
        }
        let g = self.gravity_m_s2;
        if !(g.is_finite() && g > 0.0 && g <= 30.0) {
            return Err(invalid("gravity", g, "must be in (0, 30] m/s^2"));
        }
        if self.nodes < 4 || !self.nodes.is_multiple_of(2) || self.nodes > 2000 {
            return Err(invalid(
                "nodes",
                self.nodes,
                "must be an even number from 4 to 2000 (a half cycle is solved)",
            ));
        }
        let e = self.exponent;
        if !(e.is_finite() && (1.0..=20.0).contains(&e)) {
            return Err(invalid("exponent", e, "must be in [1, 20]"));
        }
        for (f, v) in [
            ("tolerance", self.tolerance),
            ("constraint_tolerance", self.constraint_tolerance),
            ("objective_scale", self.objective_scale),
            ("mu_init", self.mu_init),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(f, v, "must be positive"));
            }
        }
        for (f, v) in [
            ("min_excitation", self.min_excitation),
            ("coarse_min_excitation", self.coarse_min_excitation),
        ] {
            if !(v.is_finite() && (0.0..0.5).contains(&v)) {
                return Err(invalid(f, v, "must be in [0, 0.5)"));
            }
        }
        if self.coarse_nodes != 0 && (self.coarse_nodes < 4 || !self.coarse_nodes.is_multiple_of(2))
        {
            return Err(invalid(
                "coarse_nodes",
                self.coarse_nodes,
                "must be 0 (no coarse start) or an even number >= 4",
            ));
        }
        if self.time_limit_s.is_nan() || self.time_limit_s < 0.0 {
            return Err(invalid(
                "time_limit",
                self.time_limit_s,
                "must be a non-negative number of seconds",
            ));
        }
        if self.max_iterations == 0 {
            return Err(invalid("max_iterations", 0, "must be at least 1"));
        }
        let (lo, hi) = self.duration_bounds_s;
        if !(lo.is_finite() && hi.is_finite() && lo > 0.0 && lo < hi) {
            return Err(invalid(
                "duration_bounds",
                format!("{lo}..{hi}"),
                "need 0 < lower < upper (s)",
            ));
        }
        Ok(())
    }

    /// Intervals of the solved half cycle.
    pub fn half_intervals(&self) -> usize {
        self.nodes / 2
    }
}

/// Paper Eq. 35 integrand: `sum_i w_i a_i^e` with `w_i = V_i / sum V`.
#[derive(Clone, Debug)]
pub struct Effort {
    /// Normalised volume weights, one per muscle (sum 1).
    pub weights: Vec<f64>,
    /// Exponent `e`.
    pub exponent: f64,
}

impl Effort {
    /// Weights from the model's muscle volumes (`Muscle::volume_weight`, `F_max L_ceopt`).
    pub fn new<M: Muscle, P: MusclePath, C: ContactModel>(
        model: &GaitModel<M, P, C>,
        exponent: f64,
    ) -> Self {
        let v: Vec<f64> = (0..N_MUSCLES)
            .map(|i| model.muscle(i).muscle.volume_weight())
            .collect();
        let total: f64 = v.iter().sum();
        Self {
            weights: v.iter().map(|w| w / total).collect(),
            exponent,
        }
    }
    /// The integrand for activations `a` (f64).
    pub fn value(&self, a: &[f64]) -> f64 {
        a.iter()
            .zip(&self.weights)
            .map(|(a, w)| w * a.powf(self.exponent))
            .sum()
    }
}

impl RunningCost for Effort {
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, x: &[D], _u: &[D], _p: &[D]) -> D {
        let int = self.exponent.fract() == 0.0;
        let mut s = D::from(0.0);
        for (i, w) in self.weights.iter().enumerate() {
            let a = x[ACT + i];
            let p = if int {
                a.powi(self.exponent as i32)
            } else {
                a.powf(self.exponent)
            };
            s += p * *w;
        }
        s
    }
    fn dependencies(&self) -> Option<Vec<usize>> {
        Some((ACT..ACT + N_MUSCLES).collect())
    }
}

/// The left/right twin of state `i` (itself for hip position, height and trunk).
pub fn mirror_state(i: usize) -> usize {
    let side = |j: usize| -> usize {
        // j within a 9-coordinate block
        match j {
            3..=5 => j + 3,
            6..=8 => j - 3,
            _ => j,
        }
    };
    if i < QD {
        side(i)
    } else if i < LCE {
        QD + side(i - QD)
    } else if i < ACT {
        LCE + (i - LCE + N_MUSCLES / 2) % N_MUSCLES
    } else {
        ACT + (i - ACT + N_MUSCLES / 2) % N_MUSCLES
    }
}

/// The left/right twin of muscle (or control) `i`.
pub fn mirror_muscle(i: usize) -> usize {
    (i + N_MUSCLES / 2) % N_MUSCLES
}

/// The mirror image of a state, shifted forward by `dx` (m).
pub fn mirror(x: &[f64], dx: f64) -> Vec<f64> {
    let mut y: Vec<f64> = (0..N_STATES).map(|i| x[mirror_state(i)]).collect();
    y[0] += dx;
    y
}

/// The symmetry constraint of the half cycle: `x_{N/2} = S x_0 + (v T_half) e_x`.
pub fn symmetry_constraint(speed_m_s: f64) -> LinearEndpointConstraint {
    LinearEndpointConstraint::signed_permutation(
        "symmetry",
        (0..N_STATES).map(|i| (i, mirror_state(i), 1.0)).collect(),
    )
    .with_shift(0, 0.0, speed_m_s)
}

/// Phase anchor: right and left hip flexion are equal at the start of the half cycle (the legs
/// cross). A periodic problem is invariant to a shift of its start in time; without an anchor
/// the optimum is a (discretely broken) continuum and the Newton steps converge slowly along
/// it. Every left/right-symmetric gait has such an instant: `d = hip_r - hip_l` changes sign
/// over a half cycle because `d(T/2) = -d(0)`.
#[derive(Clone, Copy, Debug)]
pub struct PhaseAnchor;

impl EndpointConstraint for PhaseAnchor {
    fn n_rows(&self) -> usize {
        1
    }
    fn row_names(&self) -> Vec<String> {
        vec!["phase anchor: hip_flexion_r - hip_flexion_l at node 0".into()]
    }
    fn bounds(&self) -> collocation::Bounds {
        collocation::Bounds::fixed(&[0.0])
    }
    fn eval<D: DualNum<Primitive = f64> + Copy>(
        &self,
        x0: &[D],
        _xn: &[D],
        _p: &[D],
        _t: D,
        out: &mut [D],
    ) {
        out[0] = x0[3] - x0[6];
    }
    fn dependencies(&self) -> Option<Vec<usize>> {
        Some(vec![3, 6])
    }
}

/// The built-in initial guess over the half cycle: a hand-written kinematic sketch of walking
/// (not measured data): hip angles `+-A cos(2 pi t/T)` with `A` from the step length, a knee
/// flexion bump in swing, ankles neutral, trunk upright, the hip height that puts the lower
/// sole at its static contact depth, forward speed `v`; speeds by differences; fibre lengths in
/// static equilibrium at activation 0.05; excitations 0.05. With `opts.guess_seed`, the cycle
/// duration (+-15 %), hip and knee amplitudes (+-25 %), joint offsets (+-0.08 rad), trunk angle
/// (+-0.05 rad) and activations (0.05..0.15) are perturbed by seeded uniform numbers.
pub fn builtin_guess<M: Muscle, P: MusclePath, C: ContactModel>(
    model: &GaitModel<M, P, C>,
    opts: &PredictOptions,
) -> Guess {
    // Optional seeded perturbation (robustness studies): uniform numbers in [-1, 1].
    let mut state = opts
        .guess_seed
        .map(|s| s.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1);
    let mut r = move || -> f64 {
        match state.as_mut() {
            None => 0.0,
            Some(x) => {
                *x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((*x >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
            }
        }
    };
    let t_full =
        (1.1 * (1.0 + 0.15 * r())).clamp(opts.duration_bounds_s.0, opts.duration_bounds_s.1);
    let hip_gain = 1.0 + 0.25 * r();
    let knee_gain = 1.0 + 0.25 * r();
    let offsets = [0.08 * r(), 0.08 * r(), 0.08 * r()];
    let trunk = 0.05 * r();
    let act = 0.1 + 0.05 * r();
    let nh = opts.half_intervals();
    let body = model.skeleton.body();
    let leg = body.thigh.length_m + body.shank.length_m;
    let step = opts.speed_m_s * t_full / 2.0;
    let amp = (0.5 * step / leg).clamp(0.05, 0.6).asin();
    let weight = model.skeleton.total_mass_kg() * model.skeleton.gravity_m_s2();
    let n_points = model.contact.points().len().max(1) as f64;
    // Static depth of one sole carrying the body on all its points (Eq. 29 at rest, a = 5e7).
    let depth = (weight / n_points / 5.0e7).cbrt().min(0.02);
    let angles = |phase: f64| -> [f64; 6] {
        let side = |ph: f64| -> [f64; 3] {
            let hip = hip_gain * amp * (2.0 * PI * ph).cos() + offsets[0];
            // periodic distance of the phase to mid-swing (0.73)
            let d = (ph - 0.73 + 0.5).rem_euclid(1.0) - 0.5;
            let knee = 0.1 + knee_gain * 0.9 * (-(d / 0.12).powi(2)).exp() + offsets[1];
            [hip, knee, offsets[2]]
        };
        let r = side(phase);
        let l = side(phase + 0.5);
        [r[0], r[1], r[2], l[0], l[1], l[2]]
    };
    let pose = |t: f64| -> Vec<f64> {
        let a = angles(t / t_full);
        let mut q = vec![opts.speed_m_s * t, 0.0, trunk];
        q.extend_from_slice(&a);
        // hip height: lowest contact point of either foot at -depth
        let zero = vec![0.0; 9];
        let st = model.skeleton.body_states(&q, &zero);
        let mut lowest = f64::INFINITY;
        for b in [Body::FootR, Body::FootL] {
            for &p in model.contact.points() {
                lowest = lowest.min(st[b as usize].point(p).position[1]);
            }
        }
        q[1] = -lowest - depth;
        q
    };
    let dt = 1e-4;
    let act = if opts.guess_seed.is_some() { act } else { 0.05 };
    let mut states = Vec::with_capacity(nh + 1);
    for k in 0..=nh {
        let t = t_full / 2.0 * k as f64 / nh as f64;
        let q = pose(t);
        let (qp, qm) = (pose(t + dt), pose(t - dt));
        let mut x = vec![0.0; N_STATES];
        x[..9].copy_from_slice(&q);
        for j in 0..9 {
            x[QD + j] = (qp[j] - qm[j]) / (2.0 * dt);
        }
        let lmt = model.muscle_lengths(&q);
        for i in 0..N_MUSCLES {
            let m = &model.muscle(i).muscle;
            x[LCE + i] = m.static_fiber_length(lmt[i], act).unwrap_or(1.0);
            x[ACT + i] = act;
        }
        states.push(x);
    }
    Guess {
        states,
        controls: vec![vec![act; N_MUSCLES]; nh + 1],
        duration: t_full / 2.0,
        parameters: vec![],
    }
}

/// A guess from a previous full-cycle result: its first half (`nodes/2 + 1` rows of the full
/// cycle of `states`, `controls`, duration `full_duration_s`), interpolated to the new node
/// count by the solver.
pub fn guess_from_full_cycle(
    states: &[Vec<f64>],
    controls: &[Vec<f64>],
    full_duration_s: f64,
) -> Result<Guess, PredictError> {
    let n = states.len();
    if n < 3 || n.is_multiple_of(2) || controls.len() != n {
        return Err(PredictError::InvalidGuess(format!(
            "need an odd number (>= 3) of full-cycle rows with states and controls, got {} and {}",
            n,
            controls.len()
        )));
    }
    if !(full_duration_s.is_finite() && full_duration_s > 0.0) {
        return Err(PredictError::InvalidGuess(format!(
            "cycle duration {full_duration_s} s is not positive"
        )));
    }
    for (k, (x, u)) in states.iter().zip(controls).enumerate() {
        if x.len() != N_STATES || u.len() != N_MUSCLES {
            return Err(PredictError::InvalidGuess(format!(
                "row {k}: {} states and {} controls, expected {N_STATES} and {N_MUSCLES}",
                x.len(),
                u.len()
            )));
        }
        if x.iter().chain(u).any(|v| !v.is_finite()) {
            return Err(PredictError::InvalidGuess(format!(
                "row {k} has a non-finite value"
            )));
        }
    }
    let half = (n - 1) / 2;
    Ok(Guess {
        states: states[..=half].to_vec(),
        controls: controls[..=half].to_vec(),
        duration: full_duration_s / 2.0,
        parameters: vec![],
    })
}

/// Progress printing: one line per iteration to stderr.
pub struct Progress {
    /// Print every `every`-th iteration (and the last).
    pub every: usize,
    /// Suppress all output.
    pub quiet: bool,
}

impl Observer for Progress {
    fn on_iteration(&mut self, r: &IterationRecord) {
        if self.quiet {
            return;
        }
        if r.iteration == 0 {
            eprintln!(
                "{:>5}  {:>12}  {:>9}  {:>9}  {:>8}  {:>8}  {:>8}  {:>3}",
                "iter", "objective", "inf_pr", "inf_du", "mu", "step", "reg", "ls"
            );
        }
        if r.iteration.is_multiple_of(self.every.max(1)) {
            eprintln!(
                "{:>5}  {:>12.6e}  {:>9.2e}  {:>9.2e}  {:>8.1e}  {:>8.2e}  {:>8.1e}  {:>3}{}",
                r.iteration,
                r.objective,
                r.primal_infeasibility,
                r.dual_infeasibility,
                r.mu,
                r.alpha_primal.min(r.alpha_dual),
                r.regularization,
                r.line_search_trials,
                if r.restoration {
                    "  r"
                } else if r.convexified {
                    "  c"
                } else {
                    ""
                }
            );
        }
    }
    fn on_finish(&mut self, s: &NlpSolution) {
        if !self.quiet {
            eprintln!(
                "solver finished: {:?} after {} iterations",
                s.status, s.iterations
            );
        }
    }
}

/// The solved half cycle and the options it was solved with.
#[derive(Clone, Debug)]
pub struct HalfCycle {
    /// Options.
    pub options: PredictOptions,
    /// The solver's result (best iterate whatever the status).
    pub solution: OcpSolution,
    /// The solve stages (coarse start, then the requested node count).
    pub stages: Vec<Stage>,
}

/// The optimal-control problem of a prediction, ready to transcribe or solve.
pub fn build_ocp<'a, M: Muscle, P: MusclePath, C: ContactModel>(
    model: &'a GaitModel<M, P, C>,
    opts: &PredictOptions,
    guess: Option<Guess>,
) -> Result<Ocp<&'a GaitModel<M, P, C>, BackwardEuler>, PredictError> {
    opts.validate()?;
    let nh = opts.half_intervals();
    let guess = match guess {
        Some(g) => g,
        None => builtin_guess(model, opts),
    };
    let (lo, hi) = opts.duration_bounds_s;
    // The dynamics do not depend on the horizontal position: fix it at the start (x_0 = 0),
    // or the problem has a free direction and a singular KKT matrix.
    let mut start = model.state_bounds();
    start.lower[0] = 0.0;
    start.upper[0] = 0.0;
    let ocp = Ocp::new(model, BackwardEuler, nh)
        .with_node_state_bounds(0, start)
        .with_duration(Duration::Free {
            lower: lo / 2.0,
            upper: hi / 2.0,
        })
        .add_running_cost(opts.objective_scale, Effort::new(model, opts.exponent))
        .with_time_averaged_running_cost(true)
        .add_linear_endpoint_constraint(symmetry_constraint(opts.speed_m_s))
        .with_guess(guess);
    let ocp = if opts.min_excitation > 0.0 {
        ocp.with_control_bounds(collocation::Bounds::uniform(
            N_MUSCLES,
            opts.min_excitation,
            1.0,
        ))
    } else {
        ocp
    };
    Ok(if opts.anchor_phase {
        ocp.add_endpoint_constraint(PhaseAnchor)
    } else {
        ocp
    })
}

/// How a solve starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Start {
    /// From the built-in sketch or a coarse solution: IPOPT's defaults (barrier parameter
    /// [`PredictOptions::mu_init`], bound push 1e-2).
    Cold,
    /// From a result that (nearly) satisfies this problem's constraints already: the barrier
    /// parameter a tenth of the tolerance and a bound push of 1e-9, so that a converged guess
    /// stays where it is and converges in a few iterations.
    Refine,
    /// From the result of a nearby problem (another speed or gravity: continuation): barrier
    /// parameter and bound push 1e-3, small enough to keep the guess's structure, large enough
    /// for the interior-point steps not to stall at the bounds.
    Continuation,
}

/// The interior-point solver configured from the options, for a start of kind `start`, with
/// `time_limit_s` left.
pub fn solver(
    opts: &PredictOptions,
    start: Start,
    time_limit_s: f64,
) -> Result<InteriorPoint, PredictError> {
    let (mu_init, push) = match start {
        Start::Cold => (opts.mu_init, 1e-2),
        Start::Refine => (opts.tolerance / 10.0, 1e-9),
        Start::Continuation => (1e-3, 1e-3),
    };
    Ok(InteriorPoint::new(IpmSettings {
        tol: opts.tolerance,
        constr_viol_tol: opts.constraint_tolerance,
        acceptable_tol: 10.0 * opts.tolerance,
        acceptable_constr_viol_tol: 10.0 * opts.constraint_tolerance,
        max_iter: opts.max_iterations,
        time_limit_s: time_limit_s.max(0.0),
        hessian: opts.hessian,
        mu_init,
        bound_push: push,
        bound_frac: push,
        ..IpmSettings::default()
    })?)
}

/// A solve stage: node count, status, iterations, wall-clock time (s).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Stage {
    /// Intervals over the full cycle.
    pub nodes: usize,
    /// converged / acceptable / failed.
    pub status: String,
    /// Solver iterations.
    pub iterations: usize,
    /// Wall-clock time (s).
    pub time_s: f64,
    /// Objective (Eq. 35).
    pub objective: f64,
}

/// Sets up and solves the prediction from `guess`. Without a guess, the built-in one is used,
/// first on `coarse_nodes` intervals (if fewer than `nodes`), whose solution, interpolated,
/// then starts the full problem (mesh continuation: the coarse problem is cheap and forgiving,
/// and a dynamically consistent start is what the fine one needs).
pub fn solve_half_cycle<M: Muscle, P: MusclePath, C: ContactModel>(
    model: &GaitModel<M, P, C>,
    opts: &PredictOptions,
    guess: Option<Guess>,
    observer: &mut dyn Observer,
) -> Result<HalfCycle, PredictError> {
    opts.validate()?;
    let t0 = std::time::Instant::now();
    let left = |t0: std::time::Instant| opts.time_limit_s - t0.elapsed().as_secs_f64();
    let mut stages = Vec::new();
    let mut start = Start::Cold;
    if let Some(g) = &guess {
        // A guess that satisfies this problem's constraints is refined, any other one continued.
        let probe = build_ocp(model, opts, Some(g.clone()))?;
        let nlp = probe.transcribe()?;
        let x0 = collocation::Nlp::initial_point(&nlp);
        let worst = nlp.violations(&x0, 1).first().map_or(0.0, |v| v.violation);
        start = if worst <= 100.0 * opts.constraint_tolerance {
            Start::Refine
        } else {
            Start::Continuation
        };
    }
    let mut guess = guess;
    if guess.is_none() && opts.coarse_nodes >= 4 && opts.coarse_nodes < opts.nodes {
        let coarse = PredictOptions {
            nodes: opts.coarse_nodes,
            min_excitation: opts.coarse_min_excitation.max(opts.min_excitation),
            ..opts.clone()
        };
        let ocp = build_ocp(model, &coarse, None)?;
        let mut sol = ocp.solve(&solver(&coarse, Start::Cold, left(t0))?, observer)?;
        sol.objective /= opts.objective_scale;
        stages.push(Stage {
            nodes: coarse.nodes,
            status: status_word(&sol.status).into(),
            iterations: sol.nlp.iterations,
            time_s: sol.nlp.timings.total_s,
            objective: sol.objective,
        });
        if matches!(
            sol.status,
            SolveStatus::TimeLimit | SolveStatus::Interrupted
        ) {
            // Stopped by the user's limit: the coarse stage's best iterate is the result.
            return Ok(HalfCycle {
                options: coarse,
                solution: sol,
                stages,
            });
        }
        if sol.status.is_success() {
            guess = Some(sol.to_guess());
        }
    }
    let ocp = build_ocp(model, opts, guess)?;
    let mut solution = ocp.solve(&solver(opts, start, left(t0))?, observer)?;
    solution.objective /= opts.objective_scale;
    stages.push(Stage {
        nodes: opts.nodes,
        status: status_word(&solution.status).into(),
        iterations: solution.nlp.iterations,
        time_s: solution.nlp.timings.total_s,
        objective: solution.objective,
    });
    Ok(HalfCycle {
        options: opts.clone(),
        solution,
        stages,
    })
}

/// Whether a status counts as a usable prediction.
pub fn status_word(s: &SolveStatus) -> &'static str {
    match s {
        SolveStatus::Converged => "converged",
        SolveStatus::Acceptable => "acceptable",
        SolveStatus::TimeLimit => "time limit",
        SolveStatus::Interrupted => "interrupted",
        _ => "failed",
    }
}
