//! Optimal-control problems and their direct transcription into a sparse [`Nlp`](crate::Nlp).
//!
//! Variables are ordered node by node, `[x_0, u_0, x_1, u_1, ..., x_N, u_N, p, T]`, so that the
//! KKT matrix is banded up to the few parameter/duration columns. Constraint rows are ordered
//! node by node too (`[defect_k, path_k]`), then the endpoint rows.
//!
//! Each node `k` is one *element*: all its defect rows, path rows and its share of the running
//! cost are one vector function of the local inputs `[x_{k-1}, (u_{k-1}), x_k, u_k, p, T]`.
//!
//! * [`scheme`]: the [`Transcription`] trait and its schemes;
//! * `erased`: type erasure of the user's generic costs and constraints;
//! * `structure`: the sparsity of the transcribed problem (elements, Jacobian, Hessian);
//! * `eval`: values and exact derivatives of one element;
//! * `transcribed`: [`TranscribedOcp`], the problem as an [`Nlp`](crate::Nlp), evaluated in parallel.

mod erased;
mod eval;
pub mod scheme;
mod structure;
mod transcribed;

pub use scheme::{BackwardEuler, Midpoint, Transcription};
pub use transcribed::TranscribedOcp;

use crate::dynamics::{Dynamics, EndpointConstraint, EndpointCost, PathConstraint, RunningCost};
use crate::error::CollocationError;
use crate::nlp::{Bounds, NlpSolution, NlpSolver, Observer, SolveStatus, Violation};
use erased::{ErasedEndCon, ErasedEndCost, ErasedPath, ErasedRunning};

/// Linear endpoint constraint `x_N[target] = sign * x_0[source] + offset + offset_per_duration * T`
/// for a list of entries: `x_N = P x_0 + c0 + c1 T` with a signed permutation `P`. Covers
/// periodicity, a horizontal shift `speed * T` and left/right swapped half cycles.
#[derive(Clone, Debug, PartialEq)]
pub struct LinearEndpointConstraint {
    /// Label prefix of the rows, e.g. "periodicity".
    pub name: String,
    /// `(target, source, sign)` per row.
    pub map: Vec<(usize, usize, f64)>,
    /// Constant offset `c0` per row.
    pub offset: Vec<f64>,
    /// Offset per unit duration `c1` per row.
    pub offset_per_duration: Vec<f64>,
}

impl LinearEndpointConstraint {
    /// Full periodicity `x_N = x_0` of `n_states` states.
    pub fn periodic(n_states: usize) -> Self {
        Self::signed_permutation("periodicity", (0..n_states).map(|i| (i, i, 1.0)).collect())
    }
    /// Rows `x_N[target] = sign x_0[source]` (no offsets).
    pub fn signed_permutation(name: &str, map: Vec<(usize, usize, f64)>) -> Self {
        let n = map.len();
        Self {
            name: name.to_string(),
            map,
            offset: vec![0.0; n],
            offset_per_duration: vec![0.0; n],
        }
    }
    /// Sets `c0` and `c1` for the row whose target is `target` (e.g. `c1 = speed` for the
    /// horizontal position of a gait cycle).
    pub fn with_shift(mut self, target: usize, offset: f64, offset_per_duration: f64) -> Self {
        for (k, &(t, _, _)) in self.map.iter().enumerate() {
            if t == target {
                self.offset[k] = offset;
                self.offset_per_duration[k] = offset_per_duration;
            }
        }
        self
    }
}

/// The duration `T` of the trajectory, in the model's time unit (s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Duration {
    /// Fixed `T`.
    Fixed(f64),
    /// Free `T` in `[lower, upper]` (an NLP variable).
    Free {
        /// Lower bound (> 0).
        lower: f64,
        /// Upper bound.
        upper: f64,
    },
}

/// An initial guess: states and controls per node, duration, parameters.
#[derive(Clone, Debug, PartialEq)]
pub struct Guess {
    /// `states[k]` = `x_k`, `k = 0..=N`.
    pub states: Vec<Vec<f64>>,
    /// `controls[k]` = `u_k`.
    pub controls: Vec<Vec<f64>>,
    /// Duration `T`.
    pub duration: f64,
    /// Parameters.
    pub parameters: Vec<f64>,
}

impl Guess {
    /// Constant states and controls on `n_intervals + 1` nodes.
    pub fn constant(
        x: &[f64],
        u: &[f64],
        duration: f64,
        parameters: &[f64],
        n_intervals: usize,
    ) -> Self {
        Self {
            states: vec![x.to_vec(); n_intervals + 1],
            controls: vec![u.to_vec(); n_intervals + 1],
            duration,
            parameters: parameters.to_vec(),
        }
    }
    /// States linear from `x0` to `x1`, constant controls.
    pub fn linear(
        x0: &[f64],
        x1: &[f64],
        u: &[f64],
        duration: f64,
        parameters: &[f64],
        n_intervals: usize,
    ) -> Self {
        let states = (0..=n_intervals)
            .map(|k| {
                let s = k as f64 / n_intervals as f64;
                x0.iter().zip(x1).map(|(a, b)| a + s * (b - a)).collect()
            })
            .collect();
        Self {
            states,
            controls: vec![u.to_vec(); n_intervals + 1],
            duration,
            parameters: parameters.to_vec(),
        }
    }
    /// Number of intervals `N` (nodes minus one).
    pub fn n_intervals(&self) -> usize {
        self.states.len().saturating_sub(1)
    }
    /// Linear interpolation in normalised time onto `n_intervals + 1` equally spaced nodes.
    pub fn interpolate(&self, n_intervals: usize) -> Self {
        let src_n = self.n_intervals().max(1);
        let interp = |v: &Vec<Vec<f64>>| -> Vec<Vec<f64>> {
            (0..=n_intervals)
                .map(|k| {
                    if v.len() == 1 {
                        return v[0].clone();
                    }
                    let s = k as f64 / n_intervals as f64 * src_n as f64;
                    let i = (s.floor() as usize).min(src_n - 1);
                    let a = s - i as f64;
                    v[i].iter()
                        .zip(&v[i + 1])
                        .map(|(p, q)| p + a * (q - p))
                        .collect()
                })
                .collect()
        };
        Self {
            states: interp(&self.states),
            controls: interp(&self.controls),
            duration: self.duration,
            parameters: self.parameters.clone(),
        }
    }
}

/// An optimal-control problem on `N` intervals with transcription scheme `S`.
pub struct Ocp<M: Dynamics, S: Transcription = BackwardEuler> {
    model: M,
    scheme: S,
    n_intervals: usize,
    duration: Duration,
    running: Vec<(f64, Box<dyn ErasedRunning>)>,
    time_averaged: bool,
    endpoint_costs: Vec<(f64, Box<dyn ErasedEndCost>)>,
    path: Vec<Box<dyn ErasedPath>>,
    endpoint_cons: Vec<Box<dyn ErasedEndCon>>,
    linear: Vec<LinearEndpointConstraint>,
    node_state_bounds: Vec<(usize, Bounds)>,
    state_bounds: Option<Bounds>,
    control_bounds: Option<Bounds>,
    parameter_bounds: Option<Bounds>,
    guess: Option<Guess>,
    threads: usize,
    convexification: Convexification,
}

/// How the convexified Hessian ([`crate::HessianMode::Convexified`] and
/// [`crate::HessianMode::ExactConvexifiedFallback`]) makes each block of the Lagrangian Hessian
/// positive semidefinite, from its eigendecomposition `V Lambda V^T`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Convexification {
    /// `V max(Lambda, 0) V^T`: negative curvature removed, positive curvature kept exactly; the
    /// nearest positive-semidefinite matrix in the Frobenius norm (Higham 1988). The default:
    /// on the gait problem it needed fewer iterations than the mirror (docs/collocation.md).
    #[default]
    Clip,
    /// `V |Lambda| V^T`: negative curvature flipped (acados' `MIRROR`; Verschueren et al.
    /// 2021, Section 5.3).
    Mirror,
}

/// Default number of evaluation threads: the machine's available parallelism.
fn default_threads() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

impl<M: Dynamics, S: Transcription> Ocp<M, S> {
    /// A problem with fixed duration 1 and no costs or constraints; configure with the `with_*`
    /// and `add_*` methods.
    pub fn new(model: M, scheme: S, n_intervals: usize) -> Self {
        Self {
            model,
            scheme,
            n_intervals,
            duration: Duration::Fixed(1.0),
            running: Vec::new(),
            time_averaged: false,
            endpoint_costs: Vec::new(),
            path: Vec::new(),
            endpoint_cons: Vec::new(),
            linear: Vec::new(),
            node_state_bounds: Vec::new(),
            state_bounds: None,
            control_bounds: None,
            parameter_bounds: None,
            guess: None,
            threads: default_threads(),
            convexification: Convexification::default(),
        }
    }
    /// Number of threads that evaluate the nodes (default: the machine's available
    /// parallelism). Results are the same to the bit for any number.
    pub fn with_threads(mut self, threads: usize) -> Self {
        self.threads = threads;
        self
    }
    /// How the convexified Hessian is formed (default [`Convexification::Clip`]).
    pub fn with_convexification(mut self, how: Convexification) -> Self {
        self.convexification = how;
        self
    }
    /// Sets the duration (default `Fixed(1.0)`).
    pub fn with_duration(mut self, duration: Duration) -> Self {
        self.duration = duration;
        self
    }
    /// Adds `weight * integral L dt`.
    pub fn add_running_cost(
        mut self,
        weight: f64,
        cost: impl RunningCost + Send + Sync + 'static,
    ) -> Self {
        self.running.push((weight, Box::new(cost)));
        self
    }
    /// Divide the integrated running cost by `T` (time average; default false).
    pub fn with_time_averaged_running_cost(mut self, averaged: bool) -> Self {
        self.time_averaged = averaged;
        self
    }
    /// Adds `weight * phi(x_0, x_N, p, T)`.
    pub fn add_endpoint_cost(
        mut self,
        weight: f64,
        cost: impl EndpointCost + Send + Sync + 'static,
    ) -> Self {
        self.endpoint_costs.push((weight, Box::new(cost)));
        self
    }
    /// Adds a path constraint imposed at every node.
    pub fn add_path_constraint(mut self, c: impl PathConstraint + Send + Sync + 'static) -> Self {
        self.path.push(Box::new(c));
        self
    }
    /// Adds a general endpoint constraint.
    pub fn add_endpoint_constraint(
        mut self,
        c: impl EndpointConstraint + Send + Sync + 'static,
    ) -> Self {
        self.endpoint_cons.push(Box::new(c));
        self
    }
    /// Adds a linear endpoint constraint `x_N = P x_0 + c0 + c1 T`.
    pub fn add_linear_endpoint_constraint(mut self, c: LinearEndpointConstraint) -> Self {
        self.linear.push(c);
        self
    }
    /// Replaces the state bounds at node `node` (e.g. `0` for initial, `N` for final states);
    /// intersected with nothing: these bounds replace [`Ocp::with_state_bounds`] there.
    pub fn with_node_state_bounds(mut self, node: usize, bounds: Bounds) -> Self {
        self.node_state_bounds.push((node, bounds));
        self
    }
    /// Bounds of the states at every node (default: none). The bounds are part of the
    /// problem, not of the model: the same dynamics serve problems with different boxes.
    pub fn with_state_bounds(mut self, bounds: Bounds) -> Self {
        self.state_bounds = Some(bounds);
        self
    }
    /// Bounds of the controls at every node (default: none).
    pub fn with_control_bounds(mut self, bounds: Bounds) -> Self {
        self.control_bounds = Some(bounds);
        self
    }
    /// Bounds of the static parameters (default: none).
    pub fn with_parameter_bounds(mut self, bounds: Bounds) -> Self {
        self.parameter_bounds = Some(bounds);
        self
    }
    /// Fixes the state at node `node` to `x`.
    pub fn with_node_state(self, node: usize, x: &[f64]) -> Self {
        self.with_node_state_bounds(node, Bounds::fixed(x))
    }
    /// Sets the initial guess; interpolated if its node count differs.
    pub fn with_guess(mut self, guess: Guess) -> Self {
        self.guess = Some(guess);
        self
    }
    /// The model.
    pub fn model(&self) -> &M {
        &self.model
    }
    /// Number of intervals `N`.
    pub fn n_intervals(&self) -> usize {
        self.n_intervals
    }

    /// Builds the NLP (validating all input).
    pub fn transcribe(&self) -> Result<TranscribedOcp<'_, M, S>, CollocationError> {
        TranscribedOcp::new(self)
    }

    /// Transcribes and solves; the result holds the best trajectory found whatever the status.
    pub fn solve(
        &self,
        solver: &dyn NlpSolver,
        observer: &mut dyn Observer,
    ) -> Result<OcpSolution, CollocationError> {
        let nlp = self.transcribe()?;
        let sol = solver.solve(&nlp, observer)?;
        Ok(nlp.unpack(sol))
    }
}

/// The solved trajectory.
#[derive(Clone, Debug)]
pub struct OcpSolution {
    /// Solver status.
    pub status: SolveStatus,
    /// Node times `t_k = k T / N`.
    pub times: Vec<f64>,
    /// States per node.
    pub states: Vec<Vec<f64>>,
    /// Controls per node.
    pub controls: Vec<Vec<f64>>,
    /// Duration `T`.
    pub duration: f64,
    /// Parameters.
    pub parameters: Vec<f64>,
    /// Objective value.
    pub objective: f64,
    /// Largest constraint violations with labels (at most 10).
    pub worst_violations: Vec<Violation>,
    /// Labels of the rows the solver found linearly dependent
    /// ([`NlpSolution::dependent_constraints`]).
    pub dependent_constraints: Vec<String>,
    /// The raw NLP solution (multipliers `lambda` in row order, history, timings).
    pub nlp: NlpSolution,
}

impl OcpSolution {
    /// The solution as a guess (for warm starts or continuation).
    pub fn to_guess(&self) -> Guess {
        Guess {
            states: self.states.clone(),
            controls: self.controls.clone(),
            duration: self.duration,
            parameters: self.parameters.clone(),
        }
    }
}
