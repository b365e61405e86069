//! Optimal-control problems and their direct transcription into a sparse [`Nlp`].
//!
//! Variables are ordered node by node, `[x_0, u_0, x_1, u_1, ..., x_N, u_N, p, T]`, so that the
//! KKT matrix is banded up to the few parameter/duration columns. Constraint rows are ordered
//! node by node too (`[defect_k, path_k]`), then the endpoint rows.
//!
//! Each node `k` is one *element*: all its defect rows, path rows and its share of the running
//! cost are one vector function of the local inputs `[x_{k-1}, (u_{k-1}), x_k, u_k, p, T]`. Its
//! Jacobian comes from forward-mode dual numbers in chunks of 8 directions (`DualSVec64<8>`),
//! its exact Hessian from `HyperDualSVec64<8, 8>` chunk pairs; the Lagrangian Hessian is then the
//! sum of dense element blocks, which is also the structure the partitioned quasi-Newton method
//! of the solver uses.

use std::cell::RefCell;

use num_dual::{DualNum, DualSVec64, HyperDualSVec64};

use crate::dynamics::{Dynamics, EndpointConstraint, EndpointCost, PathConstraint, RunningCost};
use crate::error::{check_finite, check_len, CollocationError};
use crate::nlp::{
    largest_violations, Bounds, Nlp, NlpSolution, NlpSolver, Observer, SolveStatus, Violation,
};

const CH: usize = 8;
type D1 = DualSVec64<CH>;
type D2 = HyperDualSVec64<CH, CH>;

// ---------------------------------------------------------------------------------------------
// Type erasure of the user's generic cost/constraint traits for the three scalar types used.

trait ErasedRunning {
    fn deps(&self) -> Option<Vec<usize>>;
    fn f0(&self, x: &[f64], u: &[f64], p: &[f64]) -> f64;
    fn f1(&self, x: &[D1], u: &[D1], p: &[D1]) -> D1;
    fn f2(&self, x: &[D2], u: &[D2], p: &[D2]) -> D2;
}
impl<T: RunningCost> ErasedRunning for T {
    fn deps(&self) -> Option<Vec<usize>> {
        self.dependencies()
    }
    fn f0(&self, x: &[f64], u: &[f64], p: &[f64]) -> f64 {
        self.eval(x, u, p)
    }
    fn f1(&self, x: &[D1], u: &[D1], p: &[D1]) -> D1 {
        self.eval(x, u, p)
    }
    fn f2(&self, x: &[D2], u: &[D2], p: &[D2]) -> D2 {
        self.eval(x, u, p)
    }
}
trait ErasedEndCost {
    fn deps(&self) -> Option<Vec<usize>>;
    fn f0(&self, a: &[f64], b: &[f64], p: &[f64], t: f64) -> f64;
    fn f1(&self, a: &[D1], b: &[D1], p: &[D1], t: D1) -> D1;
    fn f2(&self, a: &[D2], b: &[D2], p: &[D2], t: D2) -> D2;
}
impl<T: EndpointCost> ErasedEndCost for T {
    fn deps(&self) -> Option<Vec<usize>> {
        self.dependencies()
    }
    fn f0(&self, a: &[f64], b: &[f64], p: &[f64], t: f64) -> f64 {
        self.eval(a, b, p, t)
    }
    fn f1(&self, a: &[D1], b: &[D1], p: &[D1], t: D1) -> D1 {
        self.eval(a, b, p, t)
    }
    fn f2(&self, a: &[D2], b: &[D2], p: &[D2], t: D2) -> D2 {
        self.eval(a, b, p, t)
    }
}
trait ErasedPath {
    fn deps(&self) -> Option<Vec<usize>>;
    fn n_rows(&self) -> usize;
    fn row_names(&self) -> Vec<String>;
    fn bounds(&self) -> Bounds;
    fn f0(&self, x: &[f64], u: &[f64], p: &[f64], o: &mut [f64]);
    fn f1(&self, x: &[D1], u: &[D1], p: &[D1], o: &mut [D1]);
    fn f2(&self, x: &[D2], u: &[D2], p: &[D2], o: &mut [D2]);
}
impl<T: PathConstraint> ErasedPath for T {
    fn deps(&self) -> Option<Vec<usize>> {
        self.dependencies()
    }
    fn n_rows(&self) -> usize {
        PathConstraint::n_rows(self)
    }
    fn row_names(&self) -> Vec<String> {
        PathConstraint::row_names(self)
    }
    fn bounds(&self) -> Bounds {
        PathConstraint::bounds(self)
    }
    fn f0(&self, x: &[f64], u: &[f64], p: &[f64], o: &mut [f64]) {
        self.eval(x, u, p, o)
    }
    fn f1(&self, x: &[D1], u: &[D1], p: &[D1], o: &mut [D1]) {
        self.eval(x, u, p, o)
    }
    fn f2(&self, x: &[D2], u: &[D2], p: &[D2], o: &mut [D2]) {
        self.eval(x, u, p, o)
    }
}
trait ErasedEndCon {
    fn deps(&self) -> Option<Vec<usize>>;
    fn n_rows(&self) -> usize;
    fn row_names(&self) -> Vec<String>;
    fn bounds(&self) -> Bounds;
    fn f0(&self, a: &[f64], b: &[f64], p: &[f64], t: f64, o: &mut [f64]);
    fn f1(&self, a: &[D1], b: &[D1], p: &[D1], t: D1, o: &mut [D1]);
    fn f2(&self, a: &[D2], b: &[D2], p: &[D2], t: D2, o: &mut [D2]);
}
impl<T: EndpointConstraint> ErasedEndCon for T {
    fn deps(&self) -> Option<Vec<usize>> {
        self.dependencies()
    }
    fn n_rows(&self) -> usize {
        EndpointConstraint::n_rows(self)
    }
    fn row_names(&self) -> Vec<String> {
        EndpointConstraint::row_names(self)
    }
    fn bounds(&self) -> Bounds {
        EndpointConstraint::bounds(self)
    }
    fn f0(&self, a: &[f64], b: &[f64], p: &[f64], t: f64, o: &mut [f64]) {
        self.eval(a, b, p, t, o)
    }
    fn f1(&self, a: &[D1], b: &[D1], p: &[D1], t: D1, o: &mut [D1]) {
        self.eval(a, b, p, t, o)
    }
    fn f2(&self, a: &[D2], b: &[D2], p: &[D2], t: D2, o: &mut [D2]) {
        self.eval(a, b, p, t, o)
    }
}

/// The scalar types the transcription evaluates with (f64, first- and second-order duals).
trait Ad: DualNum<Primitive = f64> + Copy {
    fn running(c: &dyn ErasedRunning, x: &[Self], u: &[Self], p: &[Self]) -> Self;
    fn end_cost(c: &dyn ErasedEndCost, a: &[Self], b: &[Self], p: &[Self], t: Self) -> Self;
    fn path(c: &dyn ErasedPath, x: &[Self], u: &[Self], p: &[Self], o: &mut [Self]);
    fn end_con(c: &dyn ErasedEndCon, a: &[Self], b: &[Self], p: &[Self], t: Self, o: &mut [Self]);
}
macro_rules! impl_ad {
    ($t:ty, $f:ident) => {
        impl Ad for $t {
            fn running(c: &dyn ErasedRunning, x: &[Self], u: &[Self], p: &[Self]) -> Self {
                c.$f(x, u, p)
            }
            fn end_cost(
                c: &dyn ErasedEndCost,
                a: &[Self],
                b: &[Self],
                p: &[Self],
                t: Self,
            ) -> Self {
                c.$f(a, b, p, t)
            }
            fn path(c: &dyn ErasedPath, x: &[Self], u: &[Self], p: &[Self], o: &mut [Self]) {
                c.$f(x, u, p, o)
            }
            fn end_con(
                c: &dyn ErasedEndCon,
                a: &[Self],
                b: &[Self],
                p: &[Self],
                t: Self,
                o: &mut [Self],
            ) {
                c.$f(a, b, p, t, o)
            }
        }
    };
}
impl_ad!(f64, f0);
impl_ad!(D1, f1);
impl_ad!(D2, f2);

// ---------------------------------------------------------------------------------------------
// Transcription schemes.

/// A transcription scheme: how interval `k` (from node `k-1` to node `k`, step `h = T/N`) turns
/// the implicit dynamics into defect rows, and how the running cost is integrated.
/// (Following Moco's split of a scheme into quadrature weights, mesh indices and defects.)
pub trait Transcription {
    /// Name for reports.
    fn name(&self) -> &'static str;
    /// Order of accuracy of the defects (1 or 2).
    fn order(&self) -> usize;
    /// Running-cost quadrature weights of nodes `0..=N`, in units of `h`.
    fn quadrature_weights(&self, n_intervals: usize) -> Vec<f64>;
    /// Where the defect evaluates the residual, as coefficients `[a, b, c, d]`:
    /// `x = a x_k + b x_{k-1}`, `u = c u_k + d u_{k-1}`, always with `xdot = (x_k - x_{k-1})/h`
    /// and the parameters `p`. The defect, the Jacobian pattern and the exact Hessian's chain
    /// rule all follow from it.
    fn stencil(&self) -> [f64; 4];
    /// Whether the defect of interval `k` depends on `u_{k-1}` (`d != 0`).
    fn uses_previous_control(&self) -> bool {
        self.stencil()[3] != 0.0
    }
    /// Defect rows (length `n_states`) of one interval: the residual at the stencil's point.
    #[allow(clippy::too_many_arguments)]
    fn defect<M: Dynamics, D: DualNum<Primitive = f64> + Copy>(
        &self,
        model: &M,
        x_prev: &[D],
        u_prev: &[D],
        x: &[D],
        u: &[D],
        p: &[D],
        h: D,
        out: &mut [D],
    ) {
        let (xs, xdot, us) = stencil_point(self.stencil(), x_prev, u_prev, x, u, h);
        model.residual(&xs, &xdot, &us, p, out);
    }
}

/// `a y + b y_prev`, without arithmetic where a coefficient is 0 or 1.
fn combine<D: DualNum<Primitive = f64> + Copy>(a: f64, y: &[D], b: f64, y_prev: &[D]) -> Vec<D> {
    if b == 0.0 {
        if a == 1.0 {
            y.to_vec()
        } else {
            y.iter().map(|v| *v * a).collect()
        }
    } else {
        y.iter().zip(y_prev).map(|(v, w)| *v * a + *w * b).collect()
    }
}

/// The model's inputs `(x, xdot, u)` on an interval under `stencil` (see
/// [`Transcription::stencil`]).
fn stencil_point<D: DualNum<Primitive = f64> + Copy>(
    stencil: [f64; 4],
    x_prev: &[D],
    u_prev: &[D],
    x: &[D],
    u: &[D],
    h: D,
) -> (Vec<D>, Vec<D>, Vec<D>) {
    let [a, b, c, d] = stencil;
    let hinv = h.recip();
    let xdot = x
        .iter()
        .zip(x_prev)
        .map(|(v, w)| (*v - *w) * hinv)
        .collect();
    (combine(a, x, b, x_prev), xdot, combine(c, u, d, u_prev))
}

/// Which local inputs of an interval element the model input `z[a]`, `z = [x | xdot | u | p]`,
/// is made of under the stencil, with coefficients `dz_a/dw`: `x` and `u` from the current and
/// previous node (coefficients of the stencil), `xdot` from both states (`+-1/h`) and the
/// duration (`-xdot_a/T`), `p` from itself. Serves the Jacobian pattern, the Hessian pattern
/// and the Hessian's chain rule.
struct StencilMap {
    stencil: [f64; 4],
    /// Local offsets of `[x_prev, u_prev, x, u, p]` (`usize::MAX` if absent).
    blk: [usize; 5],
    t_local: usize,
    n: usize,
    m: usize,
}

impl StencilMap {
    /// Up to three `(local index, coefficient)`; for the pattern alone pass `hinv = 1` and a
    /// nonzero `dxdot_dt`.
    fn columns(&self, a: usize, hinv: f64, dxdot_dt: f64) -> ([(usize, f64); 3], usize) {
        let (n, m, b) = (self.n, self.m, &self.blk);
        let [sa, sb, sc, sd] = self.stencil;
        let mut v = [(0, 0.0); 3];
        let mut c = 0;
        let mut push = |i: usize, f: f64| {
            v[c] = (i, f);
            c += 1;
        };
        if a < n {
            if sa != 0.0 {
                push(b[2] + a, sa);
            }
            if sb != 0.0 {
                push(b[0] + a, sb);
            }
        } else if a < 2 * n {
            push(b[2] + a - n, hinv);
            push(b[0] + a - n, -hinv);
            push(self.t_local, dxdot_dt);
        } else if a < 2 * n + m {
            if sc != 0.0 {
                push(b[3] + a - 2 * n, sc);
            }
            if sd != 0.0 && b[1] != usize::MAX {
                push(b[1] + a - 2 * n, sd);
            }
        } else {
            push(b[4] + a - 2 * n - m, 1.0);
        }
        (v, c)
    }
}

/// Backward Euler: `f(x_k, (x_k - x_{k-1})/h, u_k, p) = 0` for `k = 1..N` (van den Bogert et al.
/// 2011; the paper's Eq. 24); running cost by the right rectangle rule `h sum_{k=1}^N L_k`.
/// First order.
#[derive(Clone, Copy, Debug, Default)]
pub struct BackwardEuler;

impl Transcription for BackwardEuler {
    fn name(&self) -> &'static str {
        "backward Euler"
    }
    fn order(&self) -> usize {
        1
    }
    fn quadrature_weights(&self, n: usize) -> Vec<f64> {
        (0..=n).map(|k| if k == 0 { 0.0 } else { 1.0 }).collect()
    }
    fn stencil(&self) -> [f64; 4] {
        [1.0, 0.0, 1.0, 0.0]
    }
}

/// Implicit midpoint rule: `f((x_{k-1}+x_k)/2, (x_k - x_{k-1})/h, (u_{k-1}+u_k)/2, p) = 0`
/// (Hairer, Norsett & Wanner, "Solving ODEs I", Section II.7: the one-stage Gauss collocation
/// method, order 2); running cost by the trapezoidal rule. It is the second-order scheme that
/// works directly on the implicit residual: trapezoidal and Hermite-Simpson collocation need
/// `xdot` at the nodes, which an implicit `f(x, xdot, u) = 0` does not give without extra
/// variables.
#[derive(Clone, Copy, Debug, Default)]
pub struct Midpoint;

impl Transcription for Midpoint {
    fn name(&self) -> &'static str {
        "implicit midpoint"
    }
    fn order(&self) -> usize {
        2
    }
    fn quadrature_weights(&self, n: usize) -> Vec<f64> {
        (0..=n)
            .map(|k| if k == 0 || k == n { 0.5 } else { 1.0 })
            .collect()
    }
    fn stencil(&self) -> [f64; 4] {
        [0.5, 0.5, 0.5, 0.5]
    }
}

// ---------------------------------------------------------------------------------------------
// Problem definition.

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
    guess: Option<Guess>,
    convexify: bool,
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
            guess: None,
            convexify: false,
        }
    }
    /// Convexified exact Hessian (default false): every block of the model's Hessian
    /// ([`Dynamics::hessian_blocks`]) and every node's path/cost block is replaced by its
    /// "mirror" `V |Lambda| V^T` (the modification `MIRROR` of acados; Verschueren et al. 2021,
    /// Section 5.3), and the curvature of `xdot = (x_k - x_{k-1}) N / T` in `T` is dropped
    /// except for its nonnegative `T`-`T` part. The Lagrangian Hessian is then positive
    /// semidefinite, so the interior-point method needs no inertia correction, at the price of
    /// losing second-order accuracy where the true curvature is negative. Helps problems whose
    /// exact Hessian is strongly indefinite far from the solution (contact-rich gait).
    pub fn with_convexified_hessian(mut self, on: bool) -> Self {
        self.convexify = on;
        self
    }
    /// Sets the duration (default `Fixed(1.0)`).
    pub fn with_duration(mut self, duration: Duration) -> Self {
        self.duration = duration;
        self
    }
    /// Adds `weight * integral L dt`.
    pub fn add_running_cost(mut self, weight: f64, cost: impl RunningCost + 'static) -> Self {
        self.running.push((weight, Box::new(cost)));
        self
    }
    /// Divide the integrated running cost by `T` (time average; default false).
    pub fn with_time_averaged_running_cost(mut self, averaged: bool) -> Self {
        self.time_averaged = averaged;
        self
    }
    /// Adds `weight * phi(x_0, x_N, p, T)`.
    pub fn add_endpoint_cost(mut self, weight: f64, cost: impl EndpointCost + 'static) -> Self {
        self.endpoint_costs.push((weight, Box::new(cost)));
        self
    }
    /// Adds a path constraint imposed at every node.
    pub fn add_path_constraint(mut self, c: impl PathConstraint + 'static) -> Self {
        self.path.push(Box::new(c));
        self
    }
    /// Adds a general endpoint constraint.
    pub fn add_endpoint_constraint(mut self, c: impl EndpointConstraint + 'static) -> Self {
        self.endpoint_cons.push(Box::new(c));
        self
    }
    /// Adds a linear endpoint constraint `x_N = P x_0 + c0 + c1 T`.
    pub fn add_linear_endpoint_constraint(mut self, c: LinearEndpointConstraint) -> Self {
        self.linear.push(c);
        self
    }
    /// Replaces the state bounds at node `node` (e.g. `0` for initial, `N` for final states);
    /// intersected with nothing: these bounds replace the model's bounds there.
    pub fn with_node_state_bounds(mut self, node: usize, bounds: Bounds) -> Self {
        self.node_state_bounds.push((node, bounds));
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

// ---------------------------------------------------------------------------------------------
// The transcribed NLP.

/// `V |Lambda| V^T` of a symmetric matrix (the "mirror" modification: eigenvalues replaced by
/// their absolute values), positive semidefinite with the magnitudes of the curvature kept.
fn mirror_psd(m: nalgebra::DMatrix<f64>) -> nalgebra::DMatrix<f64> {
    let n = m.nrows();
    if n == 1 {
        return m.abs();
    }
    if m.iter().all(|v| *v == 0.0) {
        return m;
    }
    let eig = m.symmetric_eigen();
    let v = &eig.eigenvectors;
    let mut d = v.clone();
    for j in 0..n {
        let l = eig.eigenvalues[j].abs();
        for i in 0..n {
            d[(i, j)] *= l;
        }
    }
    d * v.transpose()
}

/// The vertices that appear in the symmetric pattern `entries` (of an `n x n` matrix), in
/// reverse Cuthill-McKee order (Cuthill & McKee 1969; George 1971): breadth-first from a
/// vertex of least degree, neighbours by increasing degree, reversed. Interacting variables end
/// up close together, so that few 8-chunk pairs of the ordered list hold entries.
fn cuthill_mckee(n: usize, entries: &[(usize, usize)]) -> Vec<usize> {
    let mut adj = vec![std::collections::BTreeSet::new(); n];
    let mut present = vec![false; n];
    for &(a, b) in entries {
        present[a] = true;
        present[b] = true;
        if a != b {
            adj[a].insert(b);
            adj[b].insert(a);
        }
    }
    let deg: Vec<usize> = adj.iter().map(|s| s.len()).collect();
    let mut seen = vec![false; n];
    let mut order = Vec::new();
    loop {
        let start = (0..n)
            .filter(|&v| present[v] && !seen[v])
            .min_by_key(|&v| (deg[v], v));
        let Some(start) = start else { break };
        let mut queue = std::collections::VecDeque::from([start]);
        seen[start] = true;
        while let Some(v) = queue.pop_front() {
            order.push(v);
            let mut nb: Vec<usize> = adj[v].iter().copied().filter(|&w| !seen[w]).collect();
            nb.sort_by_key(|&w| (deg[w], w));
            for w in nb {
                seen[w] = true;
                queue.push_back(w);
            }
        }
    }
    order.reverse();
    order
}

struct Element {
    /// Global variable index of each local input.
    vars: Vec<usize>,
    /// Global row of each constraint output (cost is the extra last output).
    rows: Vec<usize>,
    /// Jacobian entries `(local output, local input, global nz index)`.
    jac: Vec<(usize, usize, usize)>,
    /// Node index, or `None` for the endpoint element.
    node: Option<usize>,
    /// Local offsets of `[x_prev, u_prev, x, u, p]` (`usize::MAX` if absent).
    blk: [usize; 5],
    /// Local index of the duration `T`.
    t_local: usize,
    /// Structural nonzeros `(a, b)`, `a >= b`, of the element's Lagrangian Hessian, local indices.
    hess: Vec<(usize, usize)>,
    /// Local inputs of the part evaluated by generic hyper-dual passes: the path constraints and
    /// running cost of a node (its defect is handled by the model Hessian and the chain rule), or
    /// all inputs of the endpoint element.
    node_active: Vec<usize>,
    /// Defect Jacobian entries on the current and previous state: `(row, state, previous?, nz)`.
    defect_state_jac: Vec<(usize, usize, bool, usize)>,
}

/// Second-derivative values at one `(x, sigma, lambda)`: per element, the model Hessian entries
/// and the node-part block.
struct HessCache {
    x: Vec<f64>,
    sigma: f64,
    lambda: Vec<f64>,
    hz: Vec<Vec<f64>>,
    node: Vec<Option<nalgebra::DMatrix<f64>>>,
}

struct Cache {
    x: Vec<f64>,
    grad: Vec<f64>,
    jac: Vec<f64>,
}

/// An [`Ocp`] transcribed into a sparse [`Nlp`] (borrowing the problem).
pub struct TranscribedOcp<'a, M: Dynamics, S: Transcription> {
    ocp: &'a Ocp<M, S>,
    n: usize,
    m: usize,
    np: usize,
    n_vars: usize,
    n_rows: usize,
    elements: Vec<Element>,
    jac_structure: Vec<(usize, usize)>,
    /// Linear rows: (row, [(var, coefficient)]) with constant right-hand side in bounds.
    linear_rows: Vec<(usize, Vec<(usize, f64, usize)>)>,
    var_bounds: Bounds,
    con_bounds: Bounds,
    row_names: Vec<String>,
    var_names: Vec<String>,
    x0: Vec<f64>,
    quad: Vec<f64>,
    cache: RefCell<Option<Cache>>,
    hess_cache: RefCell<Option<HessCache>>,
    /// Hessian pattern of `mu^T f(z)`, `z = [x | xdot | u | p]`, as given or derived.
    model_pattern: Vec<(usize, usize)>,
    /// Whether each pattern entry is the first of its kind (repeats get no value when the
    /// Hessian is computed generically).
    model_first: Vec<bool>,
    /// The `z` indices that appear in the pattern, and the pairs of 8-chunks of them that hold
    /// pattern entries (evaluated by hyper-dual passes in the generic case).
    model_active: Vec<usize>,
    model_pairs: Vec<(usize, usize)>,
    stencil: [f64; 4],
    /// Blocks of the model Hessian (z indices) and, per pattern entry, `(block, i, j)`.
    blocks: Vec<Vec<usize>>,
    entry_block: Vec<(usize, usize, usize)>,
    /// Convexified Hessian ([`Ocp::with_convexified_hessian`]).
    convexify: bool,
}

impl<'a, M: Dynamics, S: Transcription> TranscribedOcp<'a, M, S> {
    fn new(ocp: &'a Ocp<M, S>) -> Result<Self, CollocationError> {
        let model = &ocp.model;
        let (n, m, np) = (model.n_states(), model.n_controls(), model.n_parameters());
        let nn = ocp.n_intervals;
        if nn == 0 {
            return Err(CollocationError::InvalidSetting {
                field: "n_intervals".into(),
                value: 0.0,
                reason: "must be at least 1".into(),
            });
        }
        let sb = model.state_bounds();
        sb.validate("state_bounds", n)?;
        let cb = model.control_bounds();
        cb.validate("control_bounds", m)?;
        let pb = model.parameter_bounds();
        pb.validate("parameter_bounds", np)?;
        let state_names = model.state_names();
        check_len("state_names", n, state_names.len())?;
        let control_names = model.control_names();
        check_len("control_names", m, control_names.len())?;
        let res_names = model.residual_names();
        check_len("residual_names", n, res_names.len())?;
        let par_names = model.parameter_names();
        check_len("parameter_names", np, par_names.len())?;
        let (t_lo, t_hi) = match ocp.duration {
            Duration::Fixed(t) => (t, t),
            Duration::Free { lower, upper } => (lower, upper),
        };
        if !(t_lo > 0.0 && t_lo <= t_hi && t_hi.is_finite()) {
            return Err(CollocationError::InvalidBounds {
                field: "duration".into(),
                index: 0,
                lower: t_lo,
                upper: t_hi,
            });
        }
        let stride = n + m;
        let xi = |k: usize| k * stride;
        let ui = |k: usize| k * stride + n;
        let pi = (nn + 1) * stride;
        let ti = pi + np;
        let n_vars = ti + 1;
        // Variable bounds and names.
        let mut vb = Bounds::unbounded(n_vars);
        let mut var_names = vec![String::new(); n_vars];
        for k in 0..=nn {
            for i in 0..n {
                vb.lower[xi(k) + i] = sb.lower[i];
                vb.upper[xi(k) + i] = sb.upper[i];
                var_names[xi(k) + i] = format!("node {k}: {}", state_names[i]);
            }
            for i in 0..m {
                vb.lower[ui(k) + i] = cb.lower[i];
                vb.upper[ui(k) + i] = cb.upper[i];
                var_names[ui(k) + i] = format!("node {k}: {}", control_names[i]);
            }
        }
        for (node, b) in &ocp.node_state_bounds {
            if *node > nn {
                return Err(CollocationError::InvalidSetting {
                    field: "node_state_bounds.node".into(),
                    value: *node as f64,
                    reason: format!("node index above N = {nn}"),
                });
            }
            b.validate(&format!("node_state_bounds[node {node}]"), n)?;
            for i in 0..n {
                vb.lower[xi(*node) + i] = b.lower[i];
                vb.upper[xi(*node) + i] = b.upper[i];
            }
        }
        for i in 0..np {
            vb.lower[pi + i] = pb.lower[i];
            vb.upper[pi + i] = pb.upper[i];
            var_names[pi + i] = format!("parameter {}", par_names[i]);
        }
        vb.lower[ti] = t_lo;
        vb.upper[ti] = t_hi;
        var_names[ti] = "duration".into();
        // Residual sparsity mapped to the defect inputs.
        let res_sp: Vec<(usize, usize)> = match model.sparsity() {
            Some(s) => {
                for &(r, c) in &s {
                    if r >= n || c >= 2 * n + m + np {
                        return Err(CollocationError::InvalidStructure {
                            field: "Dynamics::sparsity".into(),
                            reason: format!("entry ({r}, {c}) outside {n} x {}", 2 * n + m + np),
                        });
                    }
                }
                s
            }
            None => (0..n)
                .flat_map(|r| (0..2 * n + m + np).map(move |c| (r, c)))
                .collect(),
        };
        let prev_u = ocp.scheme.uses_previous_control();
        let stencil = ocp.scheme.stencil();
        let nz = 2 * n + m + np;
        // Hessian pattern of mu^T f(z).
        // The columns each residual row depends on (distinct sets): the Hessian of `mu^T f` is
        // the sum over rows of dense terms over these sets.
        let row_sets: Vec<Vec<usize>> = {
            let mut by_row = vec![std::collections::BTreeSet::new(); n];
            for &(r, c) in &res_sp {
                by_row[r].insert(c);
            }
            let distinct: std::collections::BTreeSet<Vec<usize>> = by_row
                .into_iter()
                .filter(|c| !c.is_empty())
                .map(|c| c.into_iter().collect())
                .collect();
            distinct.into_iter().collect()
        };
        let given_pattern = model.hessian_sparsity();
        let derived = given_pattern.is_none();
        let model_pattern: Vec<(usize, usize)> = match given_pattern {
            Some(h) => {
                for &(r, c) in &h {
                    if r >= nz || c >= nz {
                        return Err(CollocationError::InvalidStructure {
                            field: "Dynamics::hessian_sparsity".into(),
                            reason: format!("entry ({r}, {c}) outside {nz} x {nz}"),
                        });
                    }
                }
                h.into_iter().map(|(r, c)| (r.max(c), r.min(c))).collect()
            }
            None => {
                let mut set = std::collections::BTreeSet::new();
                for cols in &row_sets {
                    for (i, &a) in cols.iter().enumerate() {
                        for &b in &cols[..=i] {
                            set.insert((a, b));
                        }
                    }
                }
                set.into_iter().collect()
            }
        };
        let mut seen = std::collections::HashSet::new();
        let model_first: Vec<bool> = model_pattern.iter().map(|e| seen.insert(*e)).collect();
        // Blocks of the convexified Hessian: the model's, else the rows' column sets when the
        // pattern is derived from them (so that the blocks add no entries to the pattern),
        // else one block over every variable of the given pattern.
        let blocks: Vec<Vec<usize>> = match model.hessian_blocks() {
            Some(b) => b,
            None if derived => row_sets,
            None => {
                let set: std::collections::BTreeSet<usize> =
                    model_pattern.iter().flat_map(|&(a, b)| [a, b]).collect();
                vec![set.into_iter().collect()]
            }
        };
        let mut entry_block = Vec::with_capacity(model_pattern.len());
        for &(a, b) in &model_pattern {
            let found = blocks.iter().enumerate().find_map(|(q, set)| {
                let i = set.iter().position(|&v| v == a)?;
                let j = set.iter().position(|&v| v == b)?;
                Some((q, i, j))
            });
            match found {
                Some(f) => entry_block.push(f),
                None => {
                    return Err(CollocationError::InvalidStructure {
                        field: "Dynamics::hessian_blocks".into(),
                        reason: format!("pattern entry ({a}, {b}) lies in no block"),
                    })
                }
            }
        }
        for set in &blocks {
            if let Some(&bad) = set.iter().find(|&&v| v >= nz) {
                return Err(CollocationError::InvalidStructure {
                    field: "Dynamics::hessian_blocks".into(),
                    reason: format!("index {bad} outside z of length {nz}"),
                });
            }
        }
        let model_active = cuthill_mckee(nz, &model_pattern);
        let mut chunk_of = vec![usize::MAX; nz];
        for (q, &a) in model_active.iter().enumerate() {
            chunk_of[a] = q / CH;
        }
        let model_pairs: Vec<(usize, usize)> = {
            let set: std::collections::BTreeSet<(usize, usize)> = model_pattern
                .iter()
                .map(|&(a, b)| {
                    let (ca, cb) = (chunk_of[a], chunk_of[b]);
                    (ca.max(cb), ca.min(cb))
                })
                .collect();
            set.into_iter().collect()
        };
        let quad = ocp.scheme.quadrature_weights(nn);
        let mut path_deps = Vec::new();
        for (q, pc) in ocp.path.iter().enumerate() {
            let d = match pc.deps() {
                Some(d) => d,
                None => (0..n + m + np).collect(),
            };
            if let Some(&bad) = d.iter().find(|&&i| i >= n + m + np) {
                return Err(CollocationError::InvalidStructure {
                    field: format!("path constraint {q} dependencies"),
                    reason: format!("index {bad} outside [x | u | p] of length {}", n + m + np),
                });
            }
            path_deps.push(d);
        }
        let mut running_deps = std::collections::BTreeSet::new();
        for (q, (_, c)) in ocp.running.iter().enumerate() {
            let d = match c.deps() {
                Some(d) => d,
                None => (0..n + m + np).collect(),
            };
            if let Some(&bad) = d.iter().find(|&&i| i >= n + m + np) {
                return Err(CollocationError::InvalidStructure {
                    field: format!("running cost {q} dependencies"),
                    reason: format!("index {bad} outside [x | u | p] of length {}", n + m + np),
                });
            }
            running_deps.extend(d);
        }
        let mut elements = Vec::new();
        let mut jac_structure = Vec::new();
        let mut cbounds = Bounds {
            lower: Vec::new(),
            upper: Vec::new(),
        };
        let mut row_names = Vec::new();
        let path_bounds: Vec<Bounds> = ocp.path.iter().map(|p| p.bounds()).collect();
        for (q, p) in ocp.path.iter().enumerate() {
            path_bounds[q].validate(&format!("path constraint {q} bounds"), p.n_rows())?;
        }
        let n_path: usize = ocp.path.iter().map(|p| p.n_rows()).sum();
        for k in 0..=nn {
            // Local inputs.
            let mut vars = Vec::new();
            let mut blk = [usize::MAX; 5]; // offsets of x_prev, u_prev, x, u, p
            if k >= 1 {
                blk[0] = vars.len();
                vars.extend(xi(k - 1)..xi(k - 1) + n);
                if prev_u {
                    blk[1] = vars.len();
                    vars.extend(ui(k - 1)..ui(k - 1) + m);
                }
            }
            blk[2] = vars.len();
            vars.extend(xi(k)..xi(k) + n);
            blk[3] = vars.len();
            vars.extend(ui(k)..ui(k) + m);
            blk[4] = vars.len();
            vars.extend(pi..pi + np);
            let t_local = vars.len();
            vars.push(ti);
            let smap = StencilMap {
                stencil,
                blk,
                t_local,
                n,
                m,
            };
            let mut rows = Vec::new();
            let mut jac = Vec::new();
            let row0 = cbounds.lower.len();
            let mut local_out = 0;
            if k >= 1 {
                let mut entries = std::collections::BTreeSet::new();
                for &(r, c) in &res_sp {
                    let (cols, nc) = smap.columns(c, 1.0, 1.0);
                    for &(lc, _) in &cols[..nc] {
                        entries.insert((r, lc));
                    }
                }
                for (r, lc) in entries {
                    jac.push((r, lc, usize::MAX));
                }
                for r in 0..n {
                    rows.push(row0 + r);
                    cbounds.lower.push(0.0);
                    cbounds.upper.push(0.0);
                    row_names.push(format!("dynamics node {k}: {}", res_names[r]));
                }
                local_out = n;
            }
            let to_local = |d: usize| {
                if d < n {
                    blk[2] + d
                } else if d < n + m {
                    blk[3] + d - n
                } else {
                    blk[4] + d - n - m
                }
            };
            for (q, p) in ocp.path.iter().enumerate() {
                let names = p.row_names();
                for r in 0..p.n_rows() {
                    for &d in &path_deps[q] {
                        jac.push((local_out, to_local(d), usize::MAX));
                    }
                    rows.push(cbounds.lower.len());
                    cbounds.lower.push(path_bounds[q].lower[r]);
                    cbounds.upper.push(path_bounds[q].upper[r]);
                    row_names.push(format!(
                        "path node {k}: {}",
                        names
                            .get(r)
                            .cloned()
                            .unwrap_or_else(|| format!("path[{r}]"))
                    ));
                    local_out += 1;
                }
            }
            let _ = n_path;
            for e in jac.iter_mut() {
                e.2 = jac_structure.len();
                jac_structure.push((rows[e.0], vars[e.1]));
            }
            // Hessian structure: the defect through the chain rule, then the node part.
            let mut node_set = std::collections::BTreeSet::new();
            for d in path_deps.iter().flatten() {
                node_set.insert(to_local(*d));
            }
            if quad[k] != 0.0 && !ocp.running.is_empty() {
                node_set.extend(running_deps.iter().map(|&d| to_local(d)));
                if !ocp.time_averaged {
                    node_set.insert(t_local);
                }
            }
            let node_active: Vec<usize> = node_set.into_iter().collect();
            let mut hs = std::collections::BTreeSet::new();
            let mut defect_state_jac = Vec::new();
            if k >= 1 {
                let mut scatter = |a: usize, b: usize| {
                    let ((ca, na), (cb, nb)) =
                        (smap.columns(a, 1.0, 1.0), smap.columns(b, 1.0, 1.0));
                    for &(al, _) in &ca[..na] {
                        for &(be, _) in &cb[..nb] {
                            hs.insert((al.max(be), al.min(be)));
                        }
                    }
                };
                // Union of the exact pattern and the convexified blocks, so that both Hessians
                // share one structure.
                for set in &blocks {
                    for (i, &a) in set.iter().enumerate() {
                        for &b in &set[..=i] {
                            scatter(a, b);
                        }
                    }
                }
                for &(a, b) in &model_pattern {
                    scatter(a, b);
                }
                for i in 0..n {
                    hs.insert((t_local, blk[2] + i));
                    hs.insert((t_local, blk[0] + i));
                }
                hs.insert((t_local, t_local));
                for &(r, lc, nzi) in &jac {
                    if r < n {
                        if lc >= blk[2] && lc < blk[2] + n {
                            defect_state_jac.push((r, lc - blk[2], false, nzi));
                        } else if lc >= blk[0] && lc < blk[0] + n {
                            defect_state_jac.push((r, lc - blk[0], true, nzi));
                        }
                    }
                }
            }
            for &a in &node_active {
                for &b in &node_active {
                    if a >= b {
                        hs.insert((a, b));
                    }
                }
            }
            elements.push(Element {
                vars,
                rows,
                jac,
                node: Some(k),
                blk,
                t_local,
                hess: hs.into_iter().collect(),
                node_active,
                defect_state_jac,
            });
        }
        // Endpoint rows: linear first, then general.
        let mut linear_rows = Vec::new();
        for lc in &ocp.linear {
            let len = lc.map.len();
            check_len(&format!("{}.offset", lc.name), len, lc.offset.len())?;
            check_len(
                &format!("{}.offset_per_duration", lc.name),
                len,
                lc.offset_per_duration.len(),
            )?;
            check_finite(&format!("{}.offset", lc.name), &lc.offset)?;
            check_finite(
                &format!("{}.offset_per_duration", lc.name),
                &lc.offset_per_duration,
            )?;
            for (q, &(t, s, sign)) in lc.map.iter().enumerate() {
                if t >= n || s >= n || !sign.is_finite() {
                    return Err(CollocationError::InvalidStructure {
                        field: format!("{}.map[{q}]", lc.name),
                        reason: format!("({t}, {s}, {sign}) needs indices < {n} and a finite sign"),
                    });
                }
                let row = cbounds.lower.len();
                // x_N[t] - sign x_0[s] - c1 T = c0
                let mut coeffs = vec![(xi(nn) + t, 1.0, 0), (xi(0) + s, -sign, 0)];
                if lc.offset_per_duration[q] != 0.0 {
                    coeffs.push((ti, -lc.offset_per_duration[q], 0));
                }
                for c in coeffs.iter_mut() {
                    c.2 = jac_structure.len();
                    jac_structure.push((row, c.0));
                }
                linear_rows.push((row, coeffs));
                cbounds.lower.push(lc.offset[q]);
                cbounds.upper.push(lc.offset[q]);
                row_names.push(format!("{}: {}", lc.name, state_names[t]));
            }
        }
        if !ocp.endpoint_cons.is_empty() || !ocp.endpoint_costs.is_empty() {
            let mut vars: Vec<usize> = (xi(0)..xi(0) + n).collect();
            vars.extend(xi(nn)..xi(nn) + n);
            vars.extend(pi..pi + np);
            vars.push(ti);
            let mut rows = Vec::new();
            let mut jac = Vec::new();
            let mut local_out = 0;
            let ni = vars.len();
            let check_deps = |d: Option<Vec<usize>>, what: String| match d {
                None => Ok((0..ni).collect::<Vec<usize>>()),
                Some(d) => match d.iter().find(|&&i| i >= ni) {
                    Some(&bad) => Err(CollocationError::InvalidStructure {
                        field: format!("{what} dependencies"),
                        reason: format!("index {bad} outside [x_0 | x_N | p | T] of length {ni}"),
                    }),
                    None => Ok(d),
                },
            };
            let mut end_active = std::collections::BTreeSet::new();
            for (q, c) in ocp.endpoint_costs.iter().enumerate() {
                end_active.extend(check_deps(c.1.deps(), format!("endpoint cost {q}"))?);
            }
            for (q, c) in ocp.endpoint_cons.iter().enumerate() {
                let b = c.bounds();
                b.validate(&format!("endpoint constraint {q} bounds"), c.n_rows())?;
                let names = c.row_names();
                let deps = check_deps(c.deps(), format!("endpoint constraint {q}"))?;
                end_active.extend(deps.iter().copied());
                for r in 0..c.n_rows() {
                    for &lc in &deps {
                        jac.push((local_out, lc, 0));
                    }
                    rows.push(cbounds.lower.len());
                    cbounds.lower.push(b.lower[r]);
                    cbounds.upper.push(b.upper[r]);
                    row_names.push(format!(
                        "endpoint: {}",
                        names
                            .get(r)
                            .cloned()
                            .unwrap_or_else(|| format!("endpoint[{r}]"))
                    ));
                    local_out += 1;
                }
            }
            for e in jac.iter_mut() {
                e.2 = jac_structure.len();
                jac_structure.push((rows[e.0], vars[e.1]));
            }
            let node_active: Vec<usize> = end_active.into_iter().collect();
            let hess = node_active
                .iter()
                .enumerate()
                .flat_map(|(i, &a)| node_active[..=i].iter().map(move |&b| (a, b)))
                .collect();
            elements.push(Element {
                vars,
                rows,
                jac,
                node: None,
                blk: [usize::MAX; 5],
                t_local: ni - 1,
                hess,
                node_active,
                defect_state_jac: Vec::new(),
            });
        }
        let n_rows = cbounds.lower.len();
        // Initial guess.
        let guess = match &ocp.guess {
            Some(g) => {
                check_len("guess.parameters", np, g.parameters.len())?;
                check_len("guess.controls (nodes)", g.states.len(), g.controls.len())?;
                if g.states.is_empty() {
                    return Err(CollocationError::DimensionMismatch {
                        field: "guess.states".into(),
                        expected: nn + 1,
                        got: 0,
                    });
                }
                for (k, s) in g.states.iter().enumerate() {
                    check_len(&format!("guess.states[{k}]"), n, s.len())?;
                    check_finite(&format!("guess.states[{k}]"), s)?;
                }
                for (k, u) in g.controls.iter().enumerate() {
                    check_len(&format!("guess.controls[{k}]"), m, u.len())?;
                    check_finite(&format!("guess.controls[{k}]"), u)?;
                }
                check_finite("guess.parameters", &g.parameters)?;
                check_finite("guess.duration", &[g.duration])?;
                if g.states.len() == nn + 1 {
                    g.clone()
                } else {
                    g.interpolate(nn)
                }
            }
            None => {
                let mid = |l: f64, u: f64| match (l.is_finite(), u.is_finite()) {
                    (true, true) => 0.5 * (l + u),
                    (true, false) => l,
                    (false, true) => u,
                    _ => 0.0,
                };
                let x: Vec<f64> = (0..n).map(|i| mid(sb.lower[i], sb.upper[i])).collect();
                let u: Vec<f64> = (0..m).map(|i| mid(cb.lower[i], cb.upper[i])).collect();
                let p: Vec<f64> = (0..np).map(|i| mid(pb.lower[i], pb.upper[i])).collect();
                Guess::constant(&x, &u, 0.5 * (t_lo + t_hi), &p, nn)
            }
        };
        let mut x0 = vec![0.0; n_vars];
        for k in 0..=nn {
            x0[xi(k)..xi(k) + n].copy_from_slice(&guess.states[k]);
            x0[ui(k)..ui(k) + m].copy_from_slice(&guess.controls[k]);
        }
        x0[pi..pi + np].copy_from_slice(&guess.parameters);
        x0[ti] = guess.duration.clamp(t_lo, t_hi);
        Ok(Self {
            ocp,
            n,
            m,
            np,
            n_vars,
            n_rows,
            elements,
            jac_structure,
            linear_rows,
            var_bounds: vb,
            con_bounds: cbounds,
            row_names,
            var_names,
            x0,
            quad,
            cache: RefCell::new(None),
            hess_cache: RefCell::new(None),
            model_pattern,
            model_first,
            model_active,
            model_pairs,
            stencil,
            blocks,
            entry_block,
            convexify: ocp.convexify,
        })
    }

    /// Index of state `i` at node `k` in the NLP variable vector.
    pub fn state_index(&self, k: usize, i: usize) -> usize {
        k * (self.n + self.m) + i
    }
    /// Index of control `i` at node `k`.
    pub fn control_index(&self, k: usize, i: usize) -> usize {
        k * (self.n + self.m) + self.n + i
    }
    /// Index of the duration variable.
    pub fn duration_index(&self) -> usize {
        self.n_vars - 1
    }

    /// The `k` largest constraint violations at `x`, with row labels.
    pub fn violations(&self, x: &[f64], k: usize) -> Vec<Violation> {
        let mut c = vec![0.0; self.n_rows];
        self.constraints(x, &mut c);
        largest_violations(&self.row_names, &c, &self.con_bounds, k)
    }

    /// Splits an NLP solution into the trajectory.
    pub fn unpack(&self, sol: NlpSolution) -> OcpSolution {
        let nn = self.ocp.n_intervals;
        let x = &sol.x;
        let duration = x[self.duration_index()];
        let states = (0..=nn)
            .map(|k| x[self.state_index(k, 0)..self.state_index(k, 0) + self.n].to_vec())
            .collect();
        let controls = (0..=nn)
            .map(|k| x[self.control_index(k, 0)..self.control_index(k, 0) + self.m].to_vec())
            .collect();
        let pi = (nn + 1) * (self.n + self.m);
        OcpSolution {
            status: sol.status.clone(),
            times: (0..=nn).map(|k| duration * k as f64 / nn as f64).collect(),
            states,
            controls,
            duration,
            parameters: x[pi..pi + self.np].to_vec(),
            objective: sol.objective,
            worst_violations: self.violations(x, 10),
            nlp: sol,
        }
    }

    /// Evaluates element `e` at local inputs `z`: constraint outputs then the cost (last).
    /// With `defect == false` the defect rows are left untouched (the Hessian's node part).
    fn eval_element<D: Ad>(&self, e: &Element, z: &[D], out: &mut [D], defect: bool) {
        let (n, m, np) = (self.n, self.m, self.np);
        let ocp = self.ocp;
        let t = z[z.len() - 1];
        match e.node {
            Some(k) => {
                let mut o = 0;
                let mut off = 0;
                let (xp, up): (&[D], &[D]) = if k >= 1 {
                    let xp = &z[0..n];
                    off = n;
                    let up = if ocp.scheme.uses_previous_control() {
                        off += m;
                        &z[n..n + m]
                    } else {
                        &z[0..0]
                    };
                    (xp, up)
                } else {
                    (&z[0..0], &z[0..0])
                };
                let x = &z[off..off + n];
                let u = &z[off + n..off + n + m];
                let p = &z[off + n + m..off + n + m + np];
                if k >= 1 {
                    if defect {
                        let h = t * (1.0 / ocp.n_intervals as f64);
                        ocp.scheme
                            .defect(&ocp.model, xp, up, x, u, p, h, &mut out[0..n]);
                    }
                    o = n;
                }
                for pc in &ocp.path {
                    let r = pc.n_rows();
                    D::path(pc.as_ref(), x, u, p, &mut out[o..o + r]);
                    o += r;
                }
                let w = self.quad[k];
                let mut cost = D::from(0.0);
                if w != 0.0 && !ocp.running.is_empty() {
                    let mut l = D::from(0.0);
                    for (wt, c) in &ocp.running {
                        l += D::running(c.as_ref(), x, u, p) * *wt;
                    }
                    // Quadrature: w_k h L_k with h = T/N; time-averaged: divide by T.
                    cost = if ocp.time_averaged {
                        l * (w / ocp.n_intervals as f64)
                    } else {
                        l * t * (w / ocp.n_intervals as f64)
                    };
                }
                out[o] = cost;
            }
            None => {
                let (a, b, p) = (&z[0..n], &z[n..2 * n], &z[2 * n..2 * n + np]);
                let mut o = 0;
                for c in &ocp.endpoint_cons {
                    let r = c.n_rows();
                    D::end_con(c.as_ref(), a, b, p, t, &mut out[o..o + r]);
                    o += r;
                }
                let mut cost = D::from(0.0);
                for (w, c) in &ocp.endpoint_costs {
                    cost += D::end_cost(c.as_ref(), a, b, p, t) * *w;
                }
                out[o] = cost;
            }
        }
    }

    /// Gradient and Jacobian values by chunked forward-mode duals, cached by `x`.
    fn derivatives(&self, x: &[f64]) {
        if let Some(c) = self.cache.borrow().as_ref() {
            if c.x == x {
                return;
            }
        }
        let mut grad = vec![0.0; self.n_vars];
        let mut jac = vec![0.0; self.jac_structure.len()];
        for e in &self.elements {
            let ni = e.vars.len();
            let no = e.rows.len() + 1;
            let mut out = vec![D1::from(0.0); no];
            let mut z: Vec<D1> = e.vars.iter().map(|&v| D1::from(x[v])).collect();
            for c0 in (0..ni).step_by(CH) {
                let c1 = (c0 + CH).min(ni);
                for (q, zq) in z.iter_mut().enumerate() {
                    *zq = D1::from(x[e.vars[q]]);
                    if q >= c0 && q < c1 {
                        *zq = zq.derivative(q - c0);
                    }
                }
                self.eval_element(e, &z, &mut out, true);
                if let Some(d) = out[no - 1].eps.0.as_ref() {
                    for q in c0..c1 {
                        grad[e.vars[q]] += d[q - c0];
                    }
                }
                for &(r, lc, k) in &e.jac {
                    if lc >= c0 && lc < c1 {
                        jac[k] = out[r].eps.0.as_ref().map_or(0.0, |d| d[lc - c0]);
                    }
                }
            }
        }
        for (_, coeffs) in &self.linear_rows {
            for &(_, a, k) in coeffs {
                jac[k] = a;
            }
        }
        *self.cache.borrow_mut() = Some(Cache {
            x: x.to_vec(),
            grad,
            jac,
        });
    }

    /// Values of the Hessian of `mu^T f(z)` at the model pattern entries: from the model if it
    /// provides them, else by hyper-dual passes over the chunk pairs holding entries.
    fn model_hessian(&self, z: &[f64], mu: &[f64], hz: &mut [f64], dense: &mut [f64]) {
        let (n, m, np) = (self.n, self.m, self.np);
        let model = &self.ocp.model;
        let (zx, rest) = z.split_at(n);
        let (zv, rest) = rest.split_at(n);
        let (zu, zp) = rest.split_at(m);
        if model.lagrangian_hessian(zx, zv, zu, zp, mu, hz) {
            return;
        }
        let nz = z.len();
        let act = &self.model_active;
        let mut zz: Vec<D2> = z.iter().map(|&v| D2::from(v)).collect();
        let mut out = vec![D2::from(0.0); n];
        for &(ca, cb) in &self.model_pairs {
            let (a0, a1) = (ca * CH, (ca * CH + CH).min(act.len()));
            let (b0, b1) = (cb * CH, (cb * CH + CH).min(act.len()));
            for (q, zq) in zz.iter_mut().enumerate() {
                *zq = D2::from(z[q]);
            }
            for q in a0..a1 {
                zz[act[q]] = zz[act[q]].derivative1(q - a0);
            }
            for q in b0..b1 {
                zz[act[q]] = zz[act[q]].derivative2(q - b0);
            }
            let (x, rest) = zz.split_at(n);
            let (v, rest) = rest.split_at(n);
            let (u, p) = rest.split_at(m);
            model.residual(x, v, u, &p[..np], &mut out);
            let mut sum = D2::from(0.0);
            for (o, &w) in out.iter().zip(mu) {
                if w != 0.0 {
                    sum += *o * w;
                }
            }
            if let Some(d) = sum.eps1eps2.0.as_ref() {
                for ia in a0..a1 {
                    for ib in b0..b1 {
                        let v = d[(ia - a0, ib - b0)];
                        dense[act[ia] * nz + act[ib]] = v;
                        dense[act[ib] * nz + act[ia]] = v;
                    }
                }
            } else {
                for ia in a0..a1 {
                    for ib in b0..b1 {
                        dense[act[ia] * nz + act[ib]] = 0.0;
                        dense[act[ib] * nz + act[ia]] = 0.0;
                    }
                }
            }
        }
        for (q, &(a, b)) in self.model_pattern.iter().enumerate() {
            hz[q] = if self.model_first[q] {
                dense[a * nz + b]
            } else {
                0.0
            };
        }
    }

    /// Exact (or, with `cvx`, convexified) Lagrangian Hessian values; see
    /// [`Nlp::hessian_values`] of this type.
    fn hessian_impl(&self, x: &[f64], sigma: f64, lambda: &[f64], values: &mut [f64], cvx: bool) {
        self.derivatives(x);

        let cache = self.cache.borrow();
        let jac = &cache.as_ref().expect("cache").jac;
        let (n, m, np) = (self.n, self.m, self.np);
        let nz = 2 * n + m + np;
        let nn = self.ocp.n_intervals as f64;

        let mut hz = vec![0.0; self.model_pattern.len()];
        let mut dense_z = vec![0.0; nz * nz];
        let mut pos = 0;
        // Second-derivative passes are reused between the exact and the convexified Hessian
        // at the same point and multipliers.
        let mut hc = self.hess_cache.borrow_mut();
        let hit =
            matches!(hc.as_ref(), Some(c) if c.x == x && c.sigma == sigma && c.lambda == lambda);
        if !hit {
            *hc = Some(HessCache {
                x: x.to_vec(),
                sigma,
                lambda: lambda.to_vec(),
                hz: vec![Vec::new(); self.elements.len()],
                node: vec![None; self.elements.len()],
            });
        }
        let hc = hc.as_mut().expect("hessian cache");
        for (ei, e) in self.elements.iter().enumerate() {
            let ni = e.vars.len();
            let w = self.weights(e, sigma, lambda);
            let mut h = vec![0.0; ni * ni];
            let xl: Vec<f64> = e.vars.iter().map(|&v| x[v]).collect();
            if let Some(k) = e.node {
                if k >= 1 {
                    let b = e.blk;
                    let t = xl[e.t_local];
                    let hstep = t / nn;
                    let mu = &w[0..n];
                    // Model point z by the stencil (as `stencil_point`, in f64).
                    let [sa, sb, sc, sd] = self.stencil;
                    let mut z = vec![0.0; nz];
                    for i in 0..n {
                        let (xc, xp) = (xl[b[2] + i], xl[b[0] + i]);
                        z[i] = sa * xc + sb * xp;
                        z[n + i] = (xc - xp) / hstep;
                    }
                    for i in 0..m {
                        let up = if b[1] != usize::MAX {
                            xl[b[1] + i]
                        } else {
                            0.0
                        };
                        z[2 * n + i] = sc * xl[b[3] + i] + sd * up;
                    }
                    z[2 * n + m..].copy_from_slice(&xl[b[4]..b[4] + np]);
                    if hit {
                        hz.copy_from_slice(&hc.hz[ei]);
                    } else {
                        self.model_hessian(&z, mu, &mut hz, &mut dense_z);
                        hc.hz[ei] = hz.clone();
                    }
                    // Chain rule: columns of J = dz/dw.
                    let smap = StencilMap {
                        stencil: self.stencil,
                        blk: b,
                        t_local: e.t_local,
                        n,
                        m,
                    };
                    let jc = |a: usize| {
                        let dxdot_dt = if a >= n && a < 2 * n { -z[a] / t } else { 0.0 };
                        smap.columns(a, 1.0 / hstep, dxdot_dt)
                    };
                    let mut add = |ra: usize, rb: usize, val: f64| {
                        if val == 0.0 {
                            return;
                        }
                        let (ja, ca) = jc(ra);
                        let (jb, cb) = jc(rb);
                        for &(al, fa) in &ja[..ca] {
                            for &(be, fb) in &jb[..cb] {
                                let c = val * fa * fb;
                                h[al * ni + be] += c;
                                if ra != rb {
                                    h[be * ni + al] += c;
                                }
                            }
                        }
                    };
                    if cvx {
                        let mut mats: Vec<nalgebra::DMatrix<f64>> = self
                            .blocks
                            .iter()
                            .map(|s| nalgebra::DMatrix::zeros(s.len(), s.len()))
                            .collect();
                        for (q, &(bq, i, j)) in self.entry_block.iter().enumerate() {
                            mats[bq][(i, j)] += hz[q];
                            if i != j {
                                mats[bq][(j, i)] += hz[q];
                            }
                        }
                        for (set, mat) in self.blocks.iter().zip(mats) {
                            let mp = mirror_psd(mat);
                            for (i, &a) in set.iter().enumerate() {
                                for (j, &b) in set.iter().enumerate().take(i + 1) {
                                    add(a.max(b), a.min(b), mp[(i, j)]);
                                }
                            }
                        }
                    } else {
                        for (q, &(ra, rb)) in self.model_pattern.iter().enumerate() {
                            add(ra, rb, hz[q]);
                        }
                    }
                    // Curvature of xdot(w): needs g_v = d mu^T f / d xdot, recovered from the
                    // defect Jacobian: J_x = a f_x + f_v / h, J_xp = b f_x - f_v / h.
                    let mut jx = vec![0.0; n];
                    let mut jxp = vec![0.0; n];
                    for &(r, i, prev, nzi) in &e.defect_state_jac {
                        if prev {
                            jxp[i] += mu[r] * jac[nzi];
                        } else {
                            jx[i] += mu[r] * jac[nzi];
                        }
                    }
                    let mut tt = 0.0;
                    for i in 0..n {
                        let gv = hstep * (sb * jx[i] - sa * jxp[i]) / (sa + sb);
                        tt += 2.0 * gv * z[n + i] / (t * t);
                        if cvx {
                            continue;
                        }
                        let cx = -gv / (hstep * t);
                        let (ic, ip) = (b[2] + i, b[0] + i);
                        h[ic * ni + e.t_local] += cx;
                        h[e.t_local * ni + ic] += cx;
                        h[ip * ni + e.t_local] -= cx;
                        h[e.t_local * ni + ip] -= cx;
                    }
                    if cvx {
                        tt = tt.max(0.0);
                    }
                    h[e.t_local * ni + e.t_local] += tt;
                }
            }
            // Node part (path, running cost) or endpoint element: hyper-dual passes.
            if !e.node_active.is_empty() {
                let mut wn = w.clone();
                if matches!(e.node, Some(k) if k >= 1) {
                    wn[0..n].iter_mut().for_each(|v| *v = 0.0);
                }
                let act = &e.node_active;
                let na = act.len();
                let cached = if hit { hc.node[ei].clone() } else { None };
                let mut hn = cached
                    .clone()
                    .unwrap_or_else(|| nalgebra::DMatrix::<f64>::zeros(na, na));
                let mut out = vec![D2::from(0.0); wn.len()];
                let mut zz: Vec<D2> = xl.iter().map(|&v| D2::from(v)).collect();
                if cached.is_none() {
                    for a0 in (0..na).step_by(CH) {
                        let a1 = (a0 + CH).min(na);
                        for b0 in (0..=a0).step_by(CH) {
                            let b1 = (b0 + CH).min(na);
                            for (q, zq) in zz.iter_mut().enumerate() {
                                *zq = D2::from(xl[q]);
                            }
                            for (qa, &li) in act.iter().enumerate().take(a1).skip(a0) {
                                zz[li] = zz[li].derivative1(qa - a0);
                            }
                            for (qb, &li) in act.iter().enumerate().take(b1).skip(b0) {
                                zz[li] = zz[li].derivative2(qb - b0);
                            }
                            self.eval_element(e, &zz, &mut out, false);
                            let mut sum = D2::from(0.0);
                            for (o, &wq) in out.iter().zip(&wn) {
                                if wq != 0.0 {
                                    sum += *o * wq;
                                }
                            }
                            if let Some(d) = sum.eps1eps2.0.as_ref() {
                                for ia in a0..a1 {
                                    for ib in b0..b1 {
                                        if ib > ia && b0 == a0 {
                                            continue;
                                        }
                                        let v = d[(ia - a0, ib - b0)];
                                        hn[(ia, ib)] += v;
                                        if ia != ib {
                                            hn[(ib, ia)] += v;
                                        }
                                    }
                                }
                            }
                        }
                    }
                    hc.node[ei] = Some(hn.clone());
                }
                if cvx {
                    hn = mirror_psd(hn);
                }
                for ia in 0..na {
                    for ib in 0..na {
                        h[act[ia] * ni + act[ib]] += hn[(ia, ib)];
                    }
                }
            }
            for &(a, b) in &e.hess {
                values[pos] = h[a * ni + b];
                pos += 1;
            }
        }
    }

    /// Local Lagrangian weights of element `e`: multiplier per output, `sigma` for the cost.
    fn weights(&self, e: &Element, sigma: f64, lambda: &[f64]) -> Vec<f64> {
        let mut w: Vec<f64> = e.rows.iter().map(|&r| lambda[r]).collect();
        w.push(sigma);
        w
    }
}

impl<M: Dynamics, S: Transcription> Nlp for TranscribedOcp<'_, M, S> {
    fn n_variables(&self) -> usize {
        self.n_vars
    }
    fn n_constraints(&self) -> usize {
        self.n_rows
    }
    fn variable_bounds(&self) -> Bounds {
        self.var_bounds.clone()
    }
    fn constraint_bounds(&self) -> Bounds {
        self.con_bounds.clone()
    }
    fn initial_point(&self) -> Vec<f64> {
        self.x0.clone()
    }
    fn objective(&self, x: &[f64]) -> f64 {
        let mut f = 0.0;
        for e in &self.elements {
            let z: Vec<f64> = e.vars.iter().map(|&v| x[v]).collect();
            let mut out = vec![0.0; e.rows.len() + 1];
            self.eval_element(e, &z, &mut out, true);
            f += out[e.rows.len()];
        }
        f
    }
    fn gradient(&self, x: &[f64], grad: &mut [f64]) {
        self.derivatives(x);
        grad.copy_from_slice(&self.cache.borrow().as_ref().expect("cache").grad);
    }
    fn constraints(&self, x: &[f64], c: &mut [f64]) {
        for e in &self.elements {
            let z: Vec<f64> = e.vars.iter().map(|&v| x[v]).collect();
            let mut out = vec![0.0; e.rows.len() + 1];
            self.eval_element(e, &z, &mut out, true);
            for (q, &r) in e.rows.iter().enumerate() {
                c[r] = out[q];
            }
        }
        for (row, coeffs) in &self.linear_rows {
            c[*row] = coeffs.iter().map(|&(v, a, _)| a * x[v]).sum();
        }
    }
    fn jacobian_structure(&self) -> Vec<(usize, usize)> {
        self.jac_structure.clone()
    }
    fn jacobian_values(&self, x: &[f64], values: &mut [f64]) {
        self.derivatives(x);
        values.copy_from_slice(&self.cache.borrow().as_ref().expect("cache").jac);
    }
    fn hessian_structure(&self) -> Option<Vec<(usize, usize)>> {
        let mut s = Vec::new();
        for e in &self.elements {
            s.extend(e.hess.iter().map(|&(a, b)| (e.vars[a], e.vars[b])));
        }
        Some(s)
    }
    /// Exact Hessian, element by element. A node's defect `f(z(w))` goes through the chain rule
    /// `J^T H_z J + sum_i (d mu^T f / d z_i) d^2 z_i / dw^2` from the Hessian `H_z` of
    /// `mu^T f` with respect to the model's own inputs `z = [x | xdot | u | p]` (given by
    /// [`Dynamics::lagrangian_hessian`] or computed by `HyperDualSVec64<8, 8>` passes over the
    /// 8-chunk pairs of [`Dynamics::hessian_sparsity`] that hold entries); the map `z(w)` of the
    /// scheme ([`Transcription::stencil`]) is linear except for `xdot = (x_k - x_{k-1}) N / T`.
    /// Path constraints, running cost and endpoint terms get hyper-dual passes over the inputs
    /// they depend on.
    fn hessian_values(&self, x: &[f64], sigma: f64, lambda: &[f64], values: &mut [f64]) {
        self.hessian_impl(x, sigma, lambda, values, self.convexify);
    }
    /// The convexified Hessian of [`Ocp::with_convexified_hessian`].
    fn convexified_hessian_values(
        &self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        values: &mut [f64],
    ) -> bool {
        self.hessian_impl(x, sigma, lambda, values, true);
        true
    }
    fn elements(&self) -> Option<Vec<Vec<usize>>> {
        Some(self.elements.iter().map(|e| e.vars.clone()).collect())
    }
    fn element_gradients(&self, x: &[f64], sigma: f64, lambda: &[f64], out: &mut [Vec<f64>]) {
        for (e, g) in self.elements.iter().zip(out.iter_mut()) {
            let ni = e.vars.len();
            let w = self.weights(e, sigma, lambda);
            let mut o = vec![D1::from(0.0); w.len()];
            let mut z: Vec<D1> = vec![D1::from(0.0); ni];
            for c0 in (0..ni).step_by(CH) {
                let c1 = (c0 + CH).min(ni);
                for q in 0..ni {
                    z[q] = D1::from(x[e.vars[q]]);
                    if q >= c0 && q < c1 {
                        z[q] = z[q].derivative(q - c0);
                    }
                }
                self.eval_element(e, &z, &mut o, true);
                let mut s = D1::from(0.0);
                for (oq, &wq) in o.iter().zip(&w) {
                    if wq != 0.0 {
                        s += *oq * wq;
                    }
                }
                for q in c0..c1 {
                    g[q] = s.eps.0.as_ref().map_or(0.0, |d| d[q - c0]);
                }
            }
        }
    }
    fn variable_names(&self) -> Vec<String> {
        self.var_names.clone()
    }
    fn constraint_names(&self) -> Vec<String> {
        self.row_names.clone()
    }
}
