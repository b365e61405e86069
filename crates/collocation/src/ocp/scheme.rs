//! Transcription schemes: how an interval turns the implicit dynamics into defect rows.

use num_dual::DualNum;

use crate::dynamics::Dynamics;

/// A transcription scheme: how interval `k` (from node `k-1` to node `k`, step `h = T/N`) turns
/// the implicit dynamics into defect rows, and how the running cost is integrated.
/// (Following Moco's split of a scheme into quadrature weights, mesh indices and defects.)
pub trait Transcription: Sync {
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
pub(crate) fn combine<D: DualNum<Primitive = f64> + Copy>(
    a: f64,
    y: &[D],
    b: f64,
    y_prev: &[D],
) -> Vec<D> {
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
pub(crate) fn stencil_point<D: DualNum<Primitive = f64> + Copy>(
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
pub(crate) struct StencilMap {
    pub stencil: [f64; 4],
    /// Local offsets of `[x_prev, u_prev, x, u, p]` (`usize::MAX` if absent).
    pub blk: [usize; 5],
    pub t_local: usize,
    pub n: usize,
    pub m: usize,
}

impl StencilMap {
    /// Up to three `(local index, coefficient)`; for the pattern alone pass `hinv = 1` and a
    /// nonzero `dxdot_dt`.
    pub fn columns(&self, a: usize, hinv: f64, dxdot_dt: f64) -> ([(usize, f64); 3], usize) {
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
