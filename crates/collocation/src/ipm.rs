//! A primal-dual interior-point method with a filter line search, in the style of IPOPT.
//!
//! Reference: A. Wachter and L. T. Biegler (2006), "On the implementation of an interior-point
//! filter line-search algorithm for large-scale nonlinear programming", Math. Program. 106:25-57.
//! Equation numbers in comments refer to that paper ("WB Eq. n").
//!
//! Internally the problem is transformed to
//! `min f~(w)  s.t.  r(w) = 0,  w_L <= w <= w_U`
//! with `w = [x_free (scaled); slacks]`: fixed variables (`x_L == x_U`) are removed, variables are
//! scaled from their bounds, the objective and every constraint row are scaled from their
//! gradients at the starting point (WB Section 3.8), and every inequality row gets a slack
//! `c_j(x) - s_j = 0` with the row's bounds on `s_j`.

use std::time::Instant;

use crate::error::{check_finite, check_len, CollocationError};
use crate::kkt::{Inertia, SymmetricKkt};
use crate::nlp::{
    bound_violation, IterationRecord, Nlp, NlpSolution, NlpSolver, Observer, SolveStatus,
    SolveTimings,
};
use crate::qn::PartitionedBfgs;

/// Which second derivatives the interior-point method uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HessianMode {
    /// The exact Lagrangian Hessian from [`Nlp::hessian_values`] (falls back to
    /// [`HessianMode::PartitionedBfgs`] when the problem provides none).
    Exact,
    /// Element-wise damped BFGS on the structure given by [`Nlp::elements`].
    PartitionedBfgs,
    /// Exact if the problem provides it, partitioned BFGS otherwise. Measured at gait size
    /// (`examples/bench_chain.rs`, docs/collocation.md): exact needed 11 iterations / 4 s,
    /// partitioned BFGS 423 iterations / 60 s, so exact is the default at every size.
    Auto,
}

/// Settings of [`InteriorPoint`]. Defaults follow IPOPT where it has an equivalent option.
#[derive(Clone, Debug, PartialEq)]
pub struct IpmSettings {
    /// Tolerance on the scaled optimality error `E_0` (WB Eq. 5). Default `1e-8`.
    pub tol: f64,
    /// Tolerance on the unscaled constraint violation for `Converged`. Default `1e-6`.
    pub constr_viol_tol: f64,
    /// Scaled optimality error for `Acceptable`. Default `1e-5`.
    pub acceptable_tol: f64,
    /// Unscaled constraint violation for `Acceptable`. Default `1e-4`.
    pub acceptable_constr_viol_tol: f64,
    /// Consecutive acceptable iterations that end the solve as `Acceptable`. Default `15`.
    pub acceptable_iter: usize,
    /// Iteration limit (restoration iterations included). Default `3000`.
    pub max_iter: usize,
    /// Initial barrier parameter. Default `0.1`.
    pub mu_init: f64,
    /// Monotone (Fiacco-McCormick) decrease factor `kappa_mu` (WB Eq. 7). Default `0.2`.
    pub mu_linear_decrease: f64,
    /// Superlinear decrease power `theta_mu` (WB Eq. 7). Default `1.5`.
    pub mu_superlinear_power: f64,
    /// Second derivatives. Default [`HessianMode::Auto`].
    pub hessian: HessianMode,
    /// Gradient-based scaling of the objective and constraint rows (WB Section 3.8). Default true.
    pub gradient_scaling: bool,
    /// Largest scaled gradient entry `g_max` (WB Section 3.8). Default `100`.
    pub scaling_max_gradient: f64,
    /// Scale each variable with both bounds finite by `max(|x_L|, |x_U|)` (clamped to
    /// `[1e-3, 1e3]`). Default true.
    pub variable_scaling: bool,
    /// Relative relaxation of the bounds (IPOPT `bound_relax_factor`). Default `1e-8`.
    pub bound_relax_factor: f64,
    /// Absolute push of the starting point into the interior `kappa_1` (WB Section 3.6). Default `1e-2`.
    pub bound_push: f64,
    /// Relative push `kappa_2` (WB Section 3.6). Default `1e-2`.
    pub bound_frac: f64,
    /// Maximum number of second-order corrections per iteration (WB Section 2.4). Default `4`.
    pub max_soc: usize,
    /// Always-present regularisation of the constraint block of the KKT matrix, removed again by
    /// iterative refinement (see `docs/collocation.md`). Default `1e-9`.
    pub kkt_dual_regularization: f64,
    /// Maximum number of iterative-refinement steps per KKT solve. Default `5`.
    pub max_refinement_steps: usize,
    /// Print one line per iteration to stderr. Default false.
    pub print: bool,
    /// Stall detection (0 = off, the default): if over this many consecutive iterations at one
    /// barrier parameter the objective changes by less than `stall_relative_change` (relative)
    /// while the constraint violation is within `acceptable_constr_viol_tol`, the barrier
    /// subproblem is taken as solved as far as the conditioning allows: the barrier parameter is
    /// decreased, or, at its smallest value, the solve ends as [`SolveStatus::Stalled`].
    pub stall_iterations: usize,
    /// Relative objective change that counts as a stall. Default `1e-7`.
    pub stall_relative_change: f64,
    /// When the exact Hessian gives a KKT matrix of wrong inertia (and the constraints are not
    /// rank deficient), first retry with [`Nlp::convexified_hessian_values`] if the problem
    /// provides it, before the `delta_w` shifts of WB Algorithm IC. Default true.
    pub convexified_fallback: bool,
}

impl Default for IpmSettings {
    fn default() -> Self {
        Self {
            tol: 1e-8,
            constr_viol_tol: 1e-6,
            acceptable_tol: 1e-5,
            acceptable_constr_viol_tol: 1e-4,
            acceptable_iter: 15,
            max_iter: 3000,
            mu_init: 0.1,
            mu_linear_decrease: 0.2,
            mu_superlinear_power: 1.5,
            hessian: HessianMode::Auto,
            gradient_scaling: true,
            scaling_max_gradient: 100.0,
            variable_scaling: true,
            bound_relax_factor: 1e-8,
            bound_push: 1e-2,
            bound_frac: 1e-2,
            max_soc: 4,
            kkt_dual_regularization: 1e-9,
            max_refinement_steps: 5,
            print: false,
            convexified_fallback: true,
            stall_iterations: 0,
            stall_relative_change: 1e-7,
        }
    }
}

impl IpmSettings {
    /// Checks every setting.
    pub fn validate(&self) -> Result<(), CollocationError> {
        let pos = |field: &str, v: f64| {
            if v > 0.0 && v.is_finite() {
                Ok(())
            } else {
                Err(CollocationError::InvalidSetting {
                    field: field.to_string(),
                    value: v,
                    reason: "must be positive and finite".into(),
                })
            }
        };
        pos("tol", self.tol)?;
        pos("constr_viol_tol", self.constr_viol_tol)?;
        pos("acceptable_tol", self.acceptable_tol)?;
        pos(
            "acceptable_constr_viol_tol",
            self.acceptable_constr_viol_tol,
        )?;
        pos("mu_init", self.mu_init)?;
        pos("scaling_max_gradient", self.scaling_max_gradient)?;
        pos("bound_push", self.bound_push)?;
        pos("bound_frac", self.bound_frac)?;
        if !(self.mu_linear_decrease > 0.0 && self.mu_linear_decrease < 1.0) {
            return Err(CollocationError::InvalidSetting {
                field: "mu_linear_decrease".into(),
                value: self.mu_linear_decrease,
                reason: "must be in (0, 1)".into(),
            });
        }
        if !(self.mu_superlinear_power > 1.0 && self.mu_superlinear_power < 2.0) {
            return Err(CollocationError::InvalidSetting {
                field: "mu_superlinear_power".into(),
                value: self.mu_superlinear_power,
                reason: "must be in (1, 2)".into(),
            });
        }
        if !(self.bound_relax_factor >= 0.0 && self.kkt_dual_regularization >= 0.0) {
            return Err(CollocationError::InvalidSetting {
                field: "bound_relax_factor/kkt_dual_regularization".into(),
                value: self.bound_relax_factor.min(self.kkt_dual_regularization),
                reason: "must be non-negative".into(),
            });
        }
        Ok(())
    }
}

/// The interior-point solver. See the module documentation.
#[derive(Clone, Debug, Default)]
pub struct InteriorPoint {
    /// Settings.
    pub settings: IpmSettings,
}

impl InteriorPoint {
    /// A solver with validated settings.
    pub fn new(settings: IpmSettings) -> Result<Self, CollocationError> {
        settings.validate()?;
        Ok(Self { settings })
    }
}

impl NlpSolver for InteriorPoint {
    fn solve(
        &self,
        nlp: &dyn Nlp,
        observer: &mut dyn Observer,
    ) -> Result<NlpSolution, CollocationError> {
        self.settings.validate()?;
        let t0 = Instant::now();
        let mut ipm = Ipm::new(nlp, &self.settings)?;
        let mut sol = ipm.run(observer);
        sol.timings.total_s = t0.elapsed().as_secs_f64();
        observer.on_finish(&sol);
        Ok(sol)
    }
}

// Constants of WB, Section 2 and 3 (Table/values in the paper's numerical section).
const KAPPA_EPS: f64 = 10.0; // WB Eq. 7, kappa_epsilon
const TAU_MIN: f64 = 0.99; // WB Eq. 8
const S_MAX: f64 = 100.0; // WB Eq. 5
const KAPPA_SIGMA: f64 = 1e10; // WB Eq. 16
const GAMMA_THETA: f64 = 1e-5; // WB Eq. 18
const GAMMA_PHI: f64 = 1e-8; // WB Eq. 18
const DELTA_SW: f64 = 1.0; // WB Eq. 19
const S_THETA: f64 = 1.1; // WB Eq. 19
const S_PHI: f64 = 2.3; // WB Eq. 19
const ETA_PHI: f64 = 1e-8; // WB Eq. 20
const GAMMA_ALPHA: f64 = 0.05; // WB Eq. 23
const KAPPA_SOC: f64 = 0.99; // WB Section 2.4
const DELTA_W0: f64 = 1e-4; // WB Algorithm IC, delta_w^0
const DELTA_W_MIN: f64 = 1e-20; // WB Algorithm IC
const DELTA_W_MAX: f64 = 1e40; // WB Algorithm IC
const KAPPA_W_MINUS: f64 = 1.0 / 3.0; // WB Algorithm IC
const KAPPA_W_PLUS: f64 = 8.0; // WB Algorithm IC
const KAPPA_W_PLUS_BAR: f64 = 100.0; // WB Algorithm IC
const DELTA_C_BAR: f64 = 1e-8; // WB Algorithm IC, delta_c = delta_c_bar mu^kappa_c
const KAPPA_C: f64 = 0.25; // WB Algorithm IC
const LAMBDA_MAX: f64 = 1e3; // WB Section 3.6, Eq. 36

enum Hess {
    Exact {
        src: Vec<(usize, usize, f64)>,
        buf: Vec<f64>,
    },
    Bfgs {
        qn: PartitionedBfgs,
        src: Vec<(usize, usize, f64)>,
        buf: Vec<f64>,
        x_prev: Option<Vec<f64>>,
        generic: bool,
    },
}

struct Ipm<'a> {
    nlp: &'a dyn Nlp,
    st: &'a IpmSettings,
    n: usize,
    m: usize,
    nf: usize,
    nw: usize,
    free: Vec<usize>,
    x_base: Vec<f64>,
    sx: Vec<f64>,
    sf: f64,
    dc: Vec<f64>,
    slack: Vec<Option<usize>>,
    c_lo: Vec<f64>,
    c_hi: Vec<f64>,
    wl: Vec<f64>,
    wu: Vec<f64>,
    // Jacobian mapping: internal entry t <- orig nz src (row, w-col, factor); slacks appended.
    jac_src: Vec<(usize, usize, usize, f64)>,
    jac_rows: Vec<usize>,
    jac_cols: Vec<usize>,
    jac_buf: Vec<f64>,
    hess: Hess,
    kkt: SymmetricKkt,
    kkt_hess_slots: Vec<usize>,
    kkt_jac_slots: Vec<usize>,
    kkt_diag_slots: Vec<usize>,
    timings: SolveTimings,
    delta_w_last: f64,
    /// Point and multipliers of the last exact Hessian (for the convexified fallback).
    hess_point: Option<(Vec<f64>, Vec<f64>)>,
    /// Iterations that used the convexified Hessian.
    convexified_steps: usize,
    /// Whether the last factorisation used it.
    last_convexified: bool,
}

struct Point {
    w: Vec<f64>,
    f: f64,
    f_orig: f64,
    c_orig: Vec<f64>,
    r: Vec<f64>,
    grad: Vec<f64>,
    jac: Vec<f64>,
}

fn inf_norm(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |a, b| a.max(b.abs()))
}

impl<'a> Ipm<'a> {
    fn new(nlp: &'a dyn Nlp, st: &'a IpmSettings) -> Result<Self, CollocationError> {
        let n = nlp.n_variables();
        let m = nlp.n_constraints();
        let xb = nlp.variable_bounds();
        xb.validate("variable_bounds", n)?;
        let cb = nlp.constraint_bounds();
        cb.validate("constraint_bounds", m)?;
        let x0 = nlp.initial_point();
        check_len("initial_point", n, x0.len())?;
        check_finite("initial_point", &x0)?;
        let jstruct = nlp.jacobian_structure();
        for &(r, c) in &jstruct {
            if r >= m || c >= n {
                return Err(CollocationError::InvalidStructure {
                    field: "jacobian_structure".into(),
                    reason: format!("entry ({r}, {c}) outside {m} x {n}"),
                });
            }
        }
        // Fixed variables are removed (treated as constants).
        let mut free = Vec::new();
        let mut x_base = x0.clone();
        let mut col_to_free = vec![usize::MAX; n];
        for i in 0..n {
            if xb.lower[i] == xb.upper[i] {
                x_base[i] = xb.lower[i];
            } else {
                col_to_free[i] = free.len();
                free.push(i);
                x_base[i] = x0[i].clamp(xb.lower[i], xb.upper[i]);
            }
        }
        let nf = free.len();
        // Variable scaling from bounds.
        let sx: Vec<f64> = free
            .iter()
            .map(|&i| {
                let (l, u) = (xb.lower[i], xb.upper[i]);
                if st.variable_scaling && l.is_finite() && u.is_finite() {
                    l.abs().max(u.abs()).clamp(1e-3, 1e3)
                } else {
                    1.0
                }
            })
            .collect();
        // Gradient-based scaling at the starting point (WB Section 3.8).
        let mut g = vec![0.0; n];
        nlp.gradient(&x_base, &mut g);
        let mut jv = vec![0.0; jstruct.len()];
        nlp.jacobian_values(&x_base, &mut jv);
        let mut sf = 1.0;
        let mut dc = vec![1.0; m];
        if st.gradient_scaling {
            let gmax = free
                .iter()
                .zip(&sx)
                .fold(0.0f64, |a, (&i, s)| a.max((g[i] * s).abs()));
            if gmax.is_finite() && gmax > st.scaling_max_gradient {
                sf = (st.scaling_max_gradient / gmax).max(1e-8);
            }
            let mut rowmax = vec![0.0f64; m];
            for (k, &(r, c)) in jstruct.iter().enumerate() {
                let j = col_to_free[c];
                if j != usize::MAX {
                    rowmax[r] = rowmax[r].max((jv[k] * sx[j]).abs());
                }
            }
            for j in 0..m {
                if rowmax[j].is_finite() && rowmax[j] > st.scaling_max_gradient {
                    dc[j] = (st.scaling_max_gradient / rowmax[j]).max(1e-8);
                }
            }
        }
        // Slacks for inequality rows.
        let mut slack = vec![None; m];
        let mut ns = 0;
        for j in 0..m {
            if cb.lower[j] < cb.upper[j] {
                slack[j] = Some(nf + ns);
                ns += 1;
            }
        }
        let nw = nf + ns;
        let mut wl = vec![f64::NEG_INFINITY; nw];
        let mut wu = vec![f64::INFINITY; nw];
        for (k, &i) in free.iter().enumerate() {
            wl[k] = xb.lower[i] / sx[k];
            wu[k] = xb.upper[i] / sx[k];
        }
        for j in 0..m {
            if let Some(s) = slack[j] {
                wl[s] = cb.lower[j] * dc[j];
                wu[s] = cb.upper[j] * dc[j];
            }
        }
        // Bound relaxation (IPOPT bound_relax_factor).
        for i in 0..nw {
            if wl[i].is_finite() {
                wl[i] -= st.bound_relax_factor * wl[i].abs().max(1.0);
            }
            if wu[i].is_finite() {
                wu[i] += st.bound_relax_factor * wu[i].abs().max(1.0);
            }
        }
        // Jacobian map.
        let mut jac_src = Vec::new();
        for (k, &(r, c)) in jstruct.iter().enumerate() {
            let j = col_to_free[c];
            if j != usize::MAX {
                jac_src.push((k, r, j, dc[r] * sx[j]));
            }
        }
        let mut jac_rows: Vec<usize> = jac_src.iter().map(|e| e.1).collect();
        let mut jac_cols: Vec<usize> = jac_src.iter().map(|e| e.2).collect();
        for j in 0..m {
            if let Some(s) = slack[j] {
                jac_rows.push(j);
                jac_cols.push(s);
            }
        }
        // Hessian.
        let use_exact = match st.hessian {
            HessianMode::Exact => true,
            HessianMode::PartitionedBfgs => false,
            HessianMode::Auto => true,
        };
        let hs = if use_exact {
            nlp.hessian_structure()
        } else {
            None
        };
        let map_hess =
            |structure: &[(usize, usize)]| -> Result<Vec<(usize, usize, f64)>, CollocationError> {
                let mut src = Vec::with_capacity(structure.len());
                for &(r, c) in structure {
                    if r >= n || c >= n {
                        return Err(CollocationError::InvalidStructure {
                            field: "hessian_structure".into(),
                            reason: format!("entry ({r}, {c}) outside {n} x {n}"),
                        });
                    }
                    let (a, b) = (col_to_free[r], col_to_free[c]);
                    if a != usize::MAX && b != usize::MAX {
                        src.push((a, b, sx[a] * sx[b]));
                    } else {
                        src.push((usize::MAX, usize::MAX, 0.0));
                    }
                }
                Ok(src)
            };
        let hess = match hs {
            Some(s) => {
                let src = map_hess(&s)?;
                Hess::Exact {
                    buf: vec![0.0; s.len()],
                    src,
                }
            }
            None => {
                let (elements, generic) = match nlp.elements() {
                    Some(e) => (e, false),
                    None => (vec![(0..n).collect()], true),
                };
                for e in &elements {
                    for &i in e {
                        if i >= n {
                            return Err(CollocationError::InvalidStructure {
                                field: "elements".into(),
                                reason: format!("index {i} >= {n}"),
                            });
                        }
                    }
                }
                let qn = PartitionedBfgs::new(elements);
                let s = qn.structure();
                let src = map_hess(&s)?;
                Hess::Bfgs {
                    qn,
                    buf: vec![0.0; s.len()],
                    src,
                    x_prev: None,
                    generic,
                }
            }
        };
        let hsrc = match &hess {
            Hess::Exact { src, .. } | Hess::Bfgs { src, .. } => src,
        };
        let mut entries: Vec<(usize, usize)> = Vec::new();
        let mut hess_keep = Vec::new();
        for (t, &(a, b, _)) in hsrc.iter().enumerate() {
            if a != usize::MAX {
                entries.push((a, b));
                hess_keep.push(t);
            }
        }
        let n_h = entries.len();
        for t in 0..jac_rows.len() {
            entries.push((nw + jac_rows[t], jac_cols[t]));
        }
        let (kkt, slots) = SymmetricKkt::new(nw + m, &entries).map_err(|reason| {
            CollocationError::InvalidStructure {
                field: "kkt".into(),
                reason,
            }
        })?;
        let mut kkt_hess_slots = vec![usize::MAX; hsrc.len()];
        for (q, &t) in hess_keep.iter().enumerate() {
            kkt_hess_slots[t] = slots[q];
        }
        let kkt_jac_slots = slots[n_h..].to_vec();
        let kkt_diag_slots = (0..nw + m).map(|i| kkt.diag_slot(i)).collect();
        let timings = SolveTimings {
            kkt_dim: kkt.dim(),
            kkt_nnz: kkt.nnz(),
            factor_nnz: kkt.nnz_factor(),
            ..Default::default()
        };
        Ok(Self {
            nlp,
            st,
            n,
            m,
            nf,
            nw,
            free,
            x_base,
            sx,
            sf,
            dc,
            slack,
            c_lo: cb.lower,
            c_hi: cb.upper,
            wl,
            wu,
            jac_buf: vec![0.0; jstruct.len()],
            jac_src,
            jac_rows,
            jac_cols,
            hess,
            kkt,
            kkt_hess_slots,
            kkt_jac_slots,
            kkt_diag_slots,
            timings,
            delta_w_last: 0.0,
            hess_point: None,
            convexified_steps: 0,
            last_convexified: false,
        })
    }

    fn to_full(&self, w: &[f64]) -> Vec<f64> {
        let mut x = self.x_base.clone();
        for (k, &i) in self.free.iter().enumerate() {
            x[i] = w[k] * self.sx[k];
        }
        x
    }

    /// Evaluates objective and constraints (not derivatives). Returns None if non-finite.
    fn eval_point(&mut self, w: Vec<f64>) -> Option<Point> {
        let t = Instant::now();
        let x = self.to_full(&w);
        let f_orig = self.nlp.objective(&x);
        let mut c_orig = vec![0.0; self.m];
        self.nlp.constraints(&x, &mut c_orig);
        self.timings.evaluation_s += t.elapsed().as_secs_f64();
        if !f_orig.is_finite() || c_orig.iter().any(|v| !v.is_finite()) {
            return None;
        }
        let r = self.residual(&w, &c_orig);
        Some(Point {
            f: self.sf * f_orig,
            f_orig,
            c_orig,
            r,
            w,
            grad: Vec::new(),
            jac: Vec::new(),
        })
    }

    fn residual(&self, w: &[f64], c: &[f64]) -> Vec<f64> {
        (0..self.m)
            .map(|j| match self.slack[j] {
                Some(s) => self.dc[j] * c[j] - w[s],
                None => self.dc[j] * (c[j] - self.c_lo[j]),
            })
            .collect()
    }

    fn eval_derivatives(&mut self, p: &mut Point) -> bool {
        let t = Instant::now();
        let x = self.to_full(&p.w);
        let mut g = vec![0.0; self.n];
        self.nlp.gradient(&x, &mut g);
        let mut grad = vec![0.0; self.nw];
        for (k, &i) in self.free.iter().enumerate() {
            grad[k] = self.sf * self.sx[k] * g[i];
        }
        self.nlp.jacobian_values(&x, &mut self.jac_buf);
        let mut jac = Vec::with_capacity(self.jac_rows.len());
        for &(k, _, _, fac) in &self.jac_src {
            jac.push(self.jac_buf[k] * fac);
        }
        jac.resize(self.jac_rows.len(), -1.0);
        self.timings.evaluation_s += t.elapsed().as_secs_f64();
        p.grad = grad;
        p.jac = jac;
        p.grad.iter().all(|v| v.is_finite()) && p.jac.iter().all(|v| v.is_finite())
    }

    /// `out = J^T lam` (length nw).
    fn jt_mul(&self, jac: &[f64], lam: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.nw];
        for t in 0..jac.len() {
            out[self.jac_cols[t]] += jac[t] * lam[self.jac_rows[t]];
        }
        out
    }

    fn theta(r: &[f64]) -> f64 {
        r.iter().map(|v| v.abs()).sum()
    }

    /// Barrier function phi_mu (WB Eq. 3a / 11).
    fn barrier(&self, p: &Point, mu: f64) -> f64 {
        let mut phi = p.f;
        for i in 0..self.nw {
            if self.wl[i].is_finite() {
                phi -= mu * (p.w[i] - self.wl[i]).ln();
            }
            if self.wu[i].is_finite() {
                phi -= mu * (self.wu[i] - p.w[i]).ln();
            }
        }
        phi
    }

    fn primal_inf_orig(&self, c: &[f64]) -> f64 {
        (0..self.m).fold(0.0f64, |a, j| {
            a.max(bound_violation(c[j], self.c_lo[j], self.c_hi[j]))
        })
    }

    /// Fraction-to-the-boundary rule (WB Eq. 15) for the primal variables.
    fn ftb_primal(&self, w: &[f64], dw: &[f64], tau: f64) -> f64 {
        let mut a = 1.0f64;
        for i in 0..self.nw {
            if dw[i] < 0.0 && self.wl[i].is_finite() {
                a = a.min(-tau * (w[i] - self.wl[i]) / dw[i]);
            }
            if dw[i] > 0.0 && self.wu[i].is_finite() {
                a = a.min(tau * (self.wu[i] - w[i]) / dw[i]);
            }
        }
        a
    }

    /// Exact Hessian or quasi-Newton values into the KKT-ordered buffer.
    fn update_hessian(&mut self, p: &Point, lam: &[f64]) {
        let t = Instant::now();
        let x = self.to_full(&p.w);
        let lam_full: Vec<f64> = (0..self.m).map(|j| lam[j] * self.dc[j]).collect();
        let sf = self.sf;
        match &mut self.hess {
            Hess::Exact { buf, .. } => {
                self.nlp.hessian_values(&x, sf, &lam_full, buf);
                self.hess_point = Some((x, lam_full));
            }
            Hess::Bfgs {
                qn,
                buf,
                x_prev,
                generic,
                ..
            } => {
                if let Some(xp) = x_prev.take() {
                    let ne = qn.elements.len();
                    let mut g_new: Vec<Vec<f64>> =
                        qn.elements.iter().map(|e| vec![0.0; e.len()]).collect();
                    let mut g_old = g_new.clone();
                    if *generic {
                        lagrangian_gradient(
                            self.nlp,
                            &x,
                            sf,
                            &lam_full,
                            &mut g_new[0],
                            &mut self.jac_buf,
                        );
                        lagrangian_gradient(
                            self.nlp,
                            &xp,
                            sf,
                            &lam_full,
                            &mut g_old[0],
                            &mut self.jac_buf,
                        );
                    } else {
                        self.nlp.element_gradients(&x, sf, &lam_full, &mut g_new);
                        self.nlp.element_gradients(&xp, sf, &lam_full, &mut g_old);
                    }
                    for e in 0..ne {
                        let idx = &qn.elements[e];
                        let s: Vec<f64> = idx.iter().map(|&i| x[i] - xp[i]).collect();
                        let y: Vec<f64> =
                            g_new[e].iter().zip(&g_old[e]).map(|(a, b)| a - b).collect();
                        if y.iter().all(|v| v.is_finite()) {
                            qn.update(e, &s, &y);
                        }
                    }
                }
                *x_prev = Some(x);
                qn.values(buf);
            }
        }
        self.timings.evaluation_s += t.elapsed().as_secs_f64();
    }

    /// Assembles the KKT matrix (WB Eq. 13 with the regularisation of Eq. 26).
    fn assemble(
        &mut self,
        jac: &[f64],
        sigma: &[f64],
        delta_w: f64,
        delta_c: f64,
        hess_scale: f64,
    ) {
        let t = Instant::now();
        let v = &mut self.kkt.values;
        v.iter_mut().for_each(|x| *x = 0.0);
        let (src, buf) = match &self.hess {
            Hess::Exact { src, buf } | Hess::Bfgs { src, buf, .. } => (src, buf),
        };
        if hess_scale != 0.0 {
            for (t, &(a, _, fac)) in src.iter().enumerate() {
                if a != usize::MAX {
                    v[self.kkt_hess_slots[t]] += hess_scale * fac * buf[t];
                }
            }
        }
        for i in 0..self.nw {
            v[self.kkt_diag_slots[i]] += sigma[i] + delta_w;
        }
        for (t, &jv) in jac.iter().enumerate() {
            v[self.kkt_jac_slots[t]] += jv;
        }
        let floor = self.st.kkt_dual_regularization;
        for j in 0..self.m {
            v[self.kkt_diag_slots[self.nw + j]] -= delta_c + floor;
        }
        self.timings.kkt_assembly_s += t.elapsed().as_secs_f64();
    }

    fn factorize(&mut self) -> Inertia {
        let t = Instant::now();
        let i = self.kkt.factorize();
        self.timings.factorization_s += t.elapsed().as_secs_f64();
        self.timings.n_factorizations += 1;
        i
    }

    /// Solves with iterative refinement against the matrix without the constant floor
    /// regularisation of the constraint block.
    fn solve(&mut self, rhs: &[f64]) -> Vec<f64> {
        let t = Instant::now();
        let dim = self.kkt.dim();
        let floor = self.st.kkt_dual_regularization;
        let mut x = rhs.to_vec();
        self.kkt.solve_in_place(&mut x);
        let rn = inf_norm(rhs).max(1.0);
        let mut best = x.clone();
        let mut best_res = f64::INFINITY;
        let mut kx = vec![0.0; dim];
        for it in 0..=self.st.max_refinement_steps {
            self.kkt.multiply(&x, &mut kx);
            let mut res: Vec<f64> = (0..dim).map(|i| rhs[i] - kx[i]).collect();
            for j in 0..self.m {
                res[self.nw + j] -= floor * x[self.nw + j];
            }
            let rnorm = inf_norm(&res);
            if !rnorm.is_finite() {
                break;
            }
            if rnorm < best_res {
                best_res = rnorm;
                best.copy_from_slice(&x);
            } else {
                break;
            }
            if rnorm <= 1e-14 * rn || it == self.st.max_refinement_steps {
                break;
            }
            self.kkt.solve_in_place(&mut res);
            for i in 0..dim {
                x[i] += res[i];
            }
        }
        self.timings.solve_s += t.elapsed().as_secs_f64();
        best
    }

    /// Least-squares multiplier estimate (WB Eq. 36).
    fn ls_multipliers(&mut self, p: &Point, zl: &[f64], zu: &[f64]) -> Vec<f64> {
        let zero = vec![0.0; self.nw];
        self.assemble(&p.jac, &zero, 1.0, 0.0, 0.0);
        let inertia = self.factorize();
        if inertia.zero > 0 {
            return vec![0.0; self.m];
        }
        let mut rhs = vec![0.0; self.nw + self.m];
        for i in 0..self.nw {
            rhs[i] = -(p.grad[i] - zl[i] + zu[i]);
        }
        let sol = self.solve(&rhs);
        let lam = sol[self.nw..].to_vec();
        if lam.iter().all(|v| v.is_finite()) && inf_norm(&lam) <= LAMBDA_MAX {
            lam
        } else {
            vec![0.0; self.m]
        }
    }

    fn sigma(&self, w: &[f64], zl: &[f64], zu: &[f64]) -> Vec<f64> {
        (0..self.nw)
            .map(|i| {
                let mut s = 0.0;
                if self.wl[i].is_finite() {
                    s += zl[i] / (w[i] - self.wl[i]);
                }
                if self.wu[i].is_finite() {
                    s += zu[i] / (self.wu[i] - w[i]);
                }
                s
            })
            .collect()
    }

    /// Inertia-correcting factorisation (WB Algorithm IC). Returns (delta_w, delta_c) or None.
    fn factorize_with_correction(
        &mut self,
        jac: &[f64],
        sigma: &[f64],
        mu: f64,
    ) -> Option<(f64, f64)> {
        let want =
            |i: Inertia, nw: usize, m: usize| i.positive == nw && i.negative == m && i.zero == 0;
        // IC-1
        self.last_convexified = false;
        self.assemble(jac, sigma, 0.0, 0.0, 1.0);
        let mut i = self.factorize();
        if want(i, self.nw, self.m) {
            return Some((0.0, 0.0));
        }
        // Convexified fallback (before any shift), if the problem provides one.
        if i.zero == 0 && self.st.convexified_fallback {
            if let (Some((x, lam)), Hess::Exact { buf, .. }) =
                (self.hess_point.take(), &mut self.hess)
            {
                let t = Instant::now();
                let ok = self.nlp.convexified_hessian_values(&x, self.sf, &lam, buf);
                self.timings.evaluation_s += t.elapsed().as_secs_f64();
                if ok {
                    self.convexified_steps += 1;
                    self.last_convexified = true;
                    self.assemble(jac, sigma, 0.0, 0.0, 1.0);
                    i = self.factorize();
                    if want(i, self.nw, self.m) {
                        return Some((0.0, 0.0));
                    }
                }
            }
        }
        // IC-2
        let delta_c = if i.zero > 0 {
            DELTA_C_BAR * mu.powf(KAPPA_C)
        } else {
            0.0
        };
        // IC-3
        let mut delta_w = if self.delta_w_last == 0.0 {
            DELTA_W0
        } else {
            DELTA_W_MIN.max(KAPPA_W_MINUS * self.delta_w_last)
        };
        loop {
            // IC-4
            self.assemble(jac, sigma, delta_w, delta_c, 1.0);
            let i = self.factorize();
            if want(i, self.nw, self.m) {
                self.delta_w_last = delta_w;
                return Some((delta_w, delta_c));
            }
            // IC-5
            delta_w *= if self.delta_w_last == 0.0 {
                KAPPA_W_PLUS_BAR
            } else {
                KAPPA_W_PLUS
            };
            // IC-6
            if delta_w > DELTA_W_MAX {
                return None;
            }
        }
    }

    fn run(&mut self, observer: &mut dyn Observer) -> NlpSolution {
        let st = self.st;
        let nw = self.nw;
        let m = self.m;
        // Starting point (WB Section 3.6): push into the interior.
        let mut w0 = vec![0.0; nw];
        for k in 0..self.nf {
            w0[k] = self.x_base[self.free[k]] / self.sx[k];
        }
        {
            let x = self.x_base.clone();
            let mut c = vec![0.0; m];
            self.nlp.constraints(&x, &mut c);
            for j in 0..m {
                if let Some(s) = self.slack[j] {
                    w0[s] = if c[j].is_finite() {
                        c[j] * self.dc[j]
                    } else {
                        0.0
                    };
                }
            }
        }
        for i in 0..nw {
            let (l, u) = (self.wl[i], self.wu[i]);
            let pl = (st.bound_push * l.abs().max(1.0)).min(st.bound_frac * (u - l));
            let pu = (st.bound_push * u.abs().max(1.0)).min(st.bound_frac * (u - l));
            if l.is_finite() {
                w0[i] = w0[i].max(l + pl);
            }
            if u.is_finite() {
                w0[i] = w0[i].min(u - pu);
            }
            if l.is_finite() && u.is_finite() && w0[i] <= l {
                w0[i] = 0.5 * (l + u);
            }
        }
        let mut history = Vec::new();
        let fail = |this: &mut Self, reason: &str, history: Vec<IterationRecord>| {
            this.make_solution(
                SolveStatus::NumericalFailure {
                    reason: reason.to_string(),
                },
                None,
                history,
            )
        };
        let Some(mut p) = self.eval_point(w0.clone()) else {
            return fail(
                self,
                "objective or constraints not finite at the starting point",
                history,
            );
        };
        if !self.eval_derivatives(&mut p) {
            return fail(
                self,
                "derivatives not finite at the starting point",
                history,
            );
        }
        let mut zl: Vec<f64> = (0..nw)
            .map(|i| if self.wl[i].is_finite() { 1.0 } else { 0.0 })
            .collect();
        let mut zu: Vec<f64> = (0..nw)
            .map(|i| if self.wu[i].is_finite() { 1.0 } else { 0.0 })
            .collect();
        let mut lam = if m > 0 {
            self.ls_multipliers(&p, &zl, &zu)
        } else {
            Vec::new()
        };
        let mut mu = st.mu_init;
        let theta0 = Self::theta(&p.r);
        let theta_max = 1e4 * theta0.max(1.0); // WB Section 2.5 / A-1
        let theta_min = 1e-4 * theta0.max(1.0);
        let mut filter: Vec<(f64, f64)> = Vec::new();
        let mut best: Option<(Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>, (u8, f64))> = None;
        let mut acceptable_count = 0usize;
        let mut iter = 0usize;
        let mut alpha_pr = 0.0;
        let mut alpha_du = 0.0;
        let mut reg = 0.0;
        let mut trials = 0usize;
        let mut restoration_flag = false;
        let mut stall_hist: std::collections::VecDeque<f64> = std::collections::VecDeque::new();
        let mut stall_mu = f64::NAN;
        let status;
        loop {
            // Optimality measures (WB Eq. 5).
            let gl = {
                let jtl = self.jt_mul(&p.jac, &lam);
                (0..nw)
                    .map(|i| p.grad[i] + jtl[i] - zl[i] + zu[i])
                    .collect::<Vec<_>>()
            };
            let zsum: f64 = zl.iter().chain(&zu).map(|v| v.abs()).sum();
            let nz = zl.iter().chain(&zu).filter(|v| **v != 0.0).count().max(1);
            let lsum: f64 = lam.iter().map(|v| v.abs()).sum();
            let s_d = S_MAX.max((lsum + zsum) / ((m + nz) as f64)) / S_MAX;
            let s_c = S_MAX.max(zsum / nz as f64) / S_MAX;
            let dual_inf = inf_norm(&gl);
            let compl = |mu: f64| {
                let mut e = 0.0f64;
                for i in 0..nw {
                    if self.wl[i].is_finite() {
                        e = e.max(((p.w[i] - self.wl[i]) * zl[i] - mu).abs());
                    }
                    if self.wu[i].is_finite() {
                        e = e.max(((self.wu[i] - p.w[i]) * zu[i] - mu).abs());
                    }
                }
                e
            };
            let prim_scaled = inf_norm(&p.r);
            let e0 = (dual_inf / s_d).max(prim_scaled).max(compl(0.0) / s_c);
            let prim = self.primal_inf_orig(&p.c_orig);
            let rec = IterationRecord {
                iteration: iter,
                objective: p.f_orig,
                primal_infeasibility: prim,
                dual_infeasibility: dual_inf,
                complementarity: compl(0.0),
                mu,
                alpha_primal: alpha_pr,
                alpha_dual: alpha_du,
                regularization: reg,
                line_search_trials: trials,
                restoration: restoration_flag,
                convexified: self.last_convexified,
            };
            if st.print {
                eprintln!(
                    "{:4} {:14.7e} {:9.2e} {:9.2e} {:9.2e} {:8.1e} {:8.2e} {:8.2e} {:7.1e} {}{}",
                    iter,
                    p.f_orig,
                    prim,
                    dual_inf,
                    rec.complementarity,
                    mu,
                    alpha_pr,
                    alpha_du,
                    reg,
                    trials,
                    if restoration_flag { "r" } else { "" }
                );
            }
            observer.on_iteration(&rec);
            history.push(rec);
            // Best iterate: feasible ones first by optimality error, others by infeasibility.
            let key = if prim <= st.constr_viol_tol {
                (0u8, e0)
            } else {
                (1u8, prim)
            };
            if best.as_ref().is_none_or(|b| key < b.4) {
                best = Some((p.w.clone(), lam.clone(), zl.clone(), zu.clone(), key));
            }
            if e0 <= st.tol && prim <= st.constr_viol_tol {
                status = SolveStatus::Converged;
                best = Some((p.w.clone(), lam.clone(), zl.clone(), zu.clone(), key));
                break;
            }
            if e0 <= st.acceptable_tol && prim <= st.acceptable_constr_viol_tol {
                acceptable_count += 1;
                if acceptable_count >= st.acceptable_iter {
                    status = SolveStatus::Acceptable;
                    best = Some((p.w.clone(), lam.clone(), zl.clone(), zu.clone(), key));
                    break;
                }
            } else {
                acceptable_count = 0;
            }
            if iter >= st.max_iter {
                status = SolveStatus::MaxIterations;
                break;
            }
            iter += 1;
            let mu_min = st.tol / 10.0;
            // Stall detection (see `IpmSettings::stall_iterations`).
            let mut stalled = false;
            if st.stall_iterations > 0 {
                if stall_mu != mu {
                    stall_hist.clear();
                    stall_mu = mu;
                }
                stall_hist.push_back(p.f_orig);
                if stall_hist.len() > st.stall_iterations {
                    let old = stall_hist.pop_front().unwrap_or(p.f_orig);
                    stalled = (p.f_orig - old).abs()
                        <= st.stall_relative_change * p.f_orig.abs().max(1.0)
                        && prim <= st.acceptable_constr_viol_tol;
                }
            }
            if stalled && mu <= mu_min {
                status = SolveStatus::Stalled;
                best = Some((p.w.clone(), lam.clone(), zl.clone(), zu.clone(), key));
                break;
            }
            // Barrier parameter update (WB Eq. 7, Algorithm A-3).
            loop {
                let e_mu = (dual_inf / s_d).max(prim_scaled).max(compl(mu) / s_c);
                if (e_mu <= KAPPA_EPS * mu || stalled) && mu > mu_min {
                    mu = mu_min
                        .max((st.mu_linear_decrease * mu).min(mu.powf(st.mu_superlinear_power)));
                    filter.clear();
                    stalled = false;
                } else {
                    break;
                }
            }
            let tau = TAU_MIN.max(1.0 - mu); // WB Eq. 8
                                             // Search direction (WB Eq. 13 with 11).
            self.update_hessian(&p, &lam);
            let sigma = self.sigma(&p.w, &zl, &zu);
            let Some((dw_reg, _dc_reg)) =
                self.factorize_with_correction(&p.jac.clone(), &sigma, mu)
            else {
                status = SolveStatus::NumericalFailure {
                    reason: "KKT matrix could not be regularised".into(),
                };
                break;
            };
            reg = dw_reg;
            let jtl = self.jt_mul(&p.jac, &lam);
            let mut grad_phi = vec![0.0; nw];
            for i in 0..nw {
                let mut g = p.grad[i];
                if self.wl[i].is_finite() {
                    g -= mu / (p.w[i] - self.wl[i]);
                }
                if self.wu[i].is_finite() {
                    g += mu / (self.wu[i] - p.w[i]);
                }
                grad_phi[i] = g;
            }
            let mut rhs = vec![0.0; nw + m];
            for i in 0..nw {
                rhs[i] = -(grad_phi[i] + jtl[i]);
            }
            for j in 0..m {
                rhs[nw + j] = -p.r[j];
            }
            let sol = self.solve(&rhs);
            if sol.iter().any(|v| !v.is_finite()) {
                status = SolveStatus::NumericalFailure {
                    reason: "KKT solve produced non-finite values".into(),
                };
                break;
            }
            let mut dw = sol[..nw].to_vec();
            let mut dl = sol[nw..].to_vec();
            // Filter line search (WB Section 2.3, Algorithm A-5).
            let theta = Self::theta(&p.r);
            let phi = self.barrier(&p, mu);
            let gphi_d: f64 = grad_phi.iter().zip(&dw).map(|(a, b)| a * b).sum();
            let alpha_max = self.ftb_primal(&p.w, &dw, tau);
            // WB Eq. 23.
            let alpha_min = GAMMA_ALPHA
                * if gphi_d < 0.0 {
                    if theta <= theta_min {
                        GAMMA_THETA
                            .min(GAMMA_PHI * theta / (-gphi_d))
                            .min(DELTA_SW * theta.powf(S_THETA) / (-gphi_d).powf(S_PHI))
                    } else {
                        GAMMA_THETA.min(GAMMA_PHI * theta / (-gphi_d))
                    }
                } else {
                    GAMMA_THETA
                };
            let in_filter = |filter: &[(f64, f64)], th: f64, ph: f64| {
                filter.iter().any(|&(ft, fp)| th >= ft && ph >= fp)
            };
            let acceptable =
                |th_t: f64, ph_t: f64, alpha: f64, filter: &[(f64, f64)]| -> Option<bool> {
                    if th_t > theta_max || in_filter(filter, th_t, ph_t) {
                        return None;
                    }
                    let switching = gphi_d < 0.0
                        && alpha * (-gphi_d).powf(S_PHI) > DELTA_SW * theta.powf(S_THETA);
                    if theta <= theta_min && switching {
                        // Armijo (WB Eq. 20): an f-type step.
                        if ph_t <= phi + ETA_PHI * alpha * gphi_d {
                            return Some(true);
                        }
                        None
                    } else if th_t <= (1.0 - GAMMA_THETA) * theta || ph_t <= phi - GAMMA_PHI * theta
                    {
                        // Sufficient decrease with respect to the current iterate (WB Eq. 18).
                        Some(false)
                    } else {
                        None
                    }
                };
            let mut alpha = alpha_max;
            trials = 0;
            let mut accepted: Option<(Point, bool, f64)> = None;
            while alpha >= alpha_min {
                trials += 1;
                let wt: Vec<f64> = (0..nw).map(|i| p.w[i] + alpha * dw[i]).collect();
                let Some(pt) = self.eval_point(wt) else {
                    alpha *= 0.5;
                    continue;
                };
                let th_t = Self::theta(&pt.r);
                let ph_t = self.barrier(&pt, mu);
                if let Some(f_type) = acceptable(th_t, ph_t, alpha, &filter) {
                    accepted = Some((pt, f_type, alpha));
                    break;
                }
                // Second-order correction (WB Section 2.4, Algorithm A-5.5-5.10).
                if trials == 1 && th_t >= theta && st.max_soc > 0 && m > 0 {
                    let mut c_soc: Vec<f64> = (0..m).map(|j| alpha * p.r[j] + pt.r[j]).collect();
                    let mut theta_old = th_t;
                    let mut done = false;
                    for _ in 0..st.max_soc {
                        let mut rhs_soc = rhs.clone();
                        for j in 0..m {
                            rhs_soc[nw + j] = -c_soc[j];
                        }
                        let sol_soc = self.solve(&rhs_soc);
                        if sol_soc.iter().any(|v| !v.is_finite()) {
                            break;
                        }
                        let dws = &sol_soc[..nw];
                        let a_soc = self.ftb_primal(&p.w, dws, tau);
                        let ws: Vec<f64> = (0..nw).map(|i| p.w[i] + a_soc * dws[i]).collect();
                        let Some(ps) = self.eval_point(ws) else { break };
                        let th_s = Self::theta(&ps.r);
                        let ph_s = self.barrier(&ps, mu);
                        if let Some(f_type) = acceptable(th_s, ph_s, alpha, &filter) {
                            dw = dws.to_vec();
                            dl = sol_soc[nw..].to_vec();
                            accepted = Some((ps, f_type, a_soc));
                            done = true;
                            break;
                        }
                        if th_s > KAPPA_SOC * theta_old {
                            break;
                        }
                        theta_old = th_s;
                        c_soc = (0..m).map(|j| a_soc * c_soc[j] + ps.r[j]).collect();
                    }
                    if done {
                        break;
                    }
                }
                alpha *= 0.5;
            }
            restoration_flag = false;
            match accepted {
                Some((mut pt, f_type, a)) => {
                    if !f_type {
                        // Augment the filter (WB Eq. 22).
                        filter.push(((1.0 - GAMMA_THETA) * theta, phi - GAMMA_PHI * theta));
                    }
                    if !self.eval_derivatives(&mut pt) {
                        status = SolveStatus::NumericalFailure {
                            reason: "derivatives not finite".into(),
                        };
                        break;
                    }
                    // Bound multiplier step (WB Eq. 11 c,d) with its own step size (WB Eq. 15b).
                    let mut dzl = vec![0.0; nw];
                    let mut dzu = vec![0.0; nw];
                    let mut a_z = 1.0f64;
                    for i in 0..nw {
                        if self.wl[i].is_finite() {
                            let s = p.w[i] - self.wl[i];
                            dzl[i] = mu / s - zl[i] - zl[i] / s * dw[i];
                            if dzl[i] < 0.0 {
                                a_z = a_z.min(-tau * zl[i] / dzl[i]);
                            }
                        }
                        if self.wu[i].is_finite() {
                            let s = self.wu[i] - p.w[i];
                            dzu[i] = mu / s - zu[i] + zu[i] / s * dw[i];
                            if dzu[i] < 0.0 {
                                a_z = a_z.min(-tau * zu[i] / dzu[i]);
                            }
                        }
                    }
                    for j in 0..m {
                        lam[j] += a * dl[j];
                    }
                    for i in 0..nw {
                        // Multiplier safeguard (WB Eq. 16).
                        if self.wl[i].is_finite() {
                            let s = pt.w[i] - self.wl[i];
                            zl[i] = (zl[i] + a_z * dzl[i])
                                .min(KAPPA_SIGMA * mu / s)
                                .max(mu / (KAPPA_SIGMA * s));
                        }
                        if self.wu[i].is_finite() {
                            let s = self.wu[i] - pt.w[i];
                            zu[i] = (zu[i] + a_z * dzu[i])
                                .min(KAPPA_SIGMA * mu / s)
                                .max(mu / (KAPPA_SIGMA * s));
                        }
                    }
                    alpha_pr = a;
                    alpha_du = a_z;
                    p = pt;
                }
                None => {
                    // Feasibility restoration (WB Section 3.3), simplified; see docs.
                    let prim = self.primal_inf_orig(&p.c_orig);
                    if prim <= st.constr_viol_tol {
                        // Feasible but no acceptable step: a tiny step is taken (WB Section 3.9) by
                        // accepting the full step if it does not increase the infeasibility much.
                        let wt: Vec<f64> = (0..nw).map(|i| p.w[i] + alpha_max * dw[i]).collect();
                        let step_small = (0..nw)
                            .all(|i| (alpha_max * dw[i]).abs() <= 1e-12 * (1.0 + p.w[i].abs()));
                        if step_small {
                            if let Some(mut pt) = self.eval_point(wt) {
                                if self.eval_derivatives(&mut pt) {
                                    for j in 0..m {
                                        lam[j] += alpha_max * dl[j];
                                    }
                                    p = pt;
                                    alpha_pr = alpha_max;
                                    continue;
                                }
                            }
                        }
                        if e0 <= st.acceptable_tol {
                            status = SolveStatus::Acceptable;
                        } else {
                            status = SolveStatus::NumericalFailure {
                                reason: "line search failed at a feasible point".into(),
                            };
                        }
                        break;
                    }
                    filter.push((theta, phi)); // WB Algorithm A-9: augment filter with the current iterate
                    match self.restoration(&mut p, mu, &filter, &mut iter, &mut history, observer) {
                        Resto::Success => {
                            restoration_flag = true;
                            for i in 0..nw {
                                if self.wl[i].is_finite() {
                                    zl[i] = (mu / (p.w[i] - self.wl[i])).min(1e3);
                                }
                                if self.wu[i].is_finite() {
                                    zu[i] = (mu / (self.wu[i] - p.w[i])).min(1e3);
                                }
                            }
                            lam = self.ls_multipliers(&p, &zl, &zu);
                            alpha_pr = 1.0;
                            alpha_du = 1.0;
                        }
                        Resto::Infeasible => {
                            status = SolveStatus::LocallyInfeasible;
                            if self.primal_inf_orig(&p.c_orig)
                                < best.as_ref().map_or(f64::INFINITY, |b| {
                                    if b.4 .0 == 1 {
                                        b.4 .1
                                    } else {
                                        0.0
                                    }
                                })
                            {
                                best = Some((
                                    p.w.clone(),
                                    lam.clone(),
                                    zl.clone(),
                                    zu.clone(),
                                    (1, self.primal_inf_orig(&p.c_orig)),
                                ));
                            }
                            break;
                        }
                        Resto::MaxIter => {
                            status = SolveStatus::MaxIterations;
                            break;
                        }
                        Resto::Failed(reason) => {
                            status = SolveStatus::NumericalFailure { reason };
                            break;
                        }
                    }
                }
            }
        }
        self.make_solution(status, best.map(|b| (b.0, b.1, b.2, b.3)), history)
    }

    /// Simplified restoration phase: a Levenberg-Marquardt / Gauss-Newton method on
    /// `1/2 ||r(w)||^2 - mu_R sum ln(bound slacks)`, with the same sparse KKT structure
    /// (`[rho I + Sigma, J^T; J, -I]`). It returns when the point is acceptable to the filter and
    /// has reduced `theta` by 10% (WB Section 3.3 exit test), and reports local infeasibility when
    /// the gradient `J^T r` of the violation vanishes (relative to `||r||`) or the violation stalls.
    fn restoration(
        &mut self,
        p: &mut Point,
        mu: f64,
        filter: &[(f64, f64)],
        iter: &mut usize,
        history: &mut Vec<IterationRecord>,
        observer: &mut dyn Observer,
    ) -> Resto {
        let nw = self.nw;
        let m = self.m;
        let theta_r0 = Self::theta(&p.r);
        let mut mu_r = mu.max(inf_norm(&p.r).min(1.0) * 1e-2).max(1e-9);
        let mut rho = 1e-4f64;
        let mut stall_ref = theta_r0;
        let mut stall_count = 0usize;
        loop {
            if *iter >= self.st.max_iter {
                return Resto::MaxIter;
            }
            *iter += 1;
            // Gradient of the violation measure and barrier terms.
            let jtr = self.jt_mul(&p.jac, &p.r);
            let mut g = jtr.clone();
            let mut sigma = vec![0.0; nw];
            for i in 0..nw {
                if self.wl[i].is_finite() {
                    let s = p.w[i] - self.wl[i];
                    g[i] -= mu_r / s;
                    sigma[i] += mu_r / (s * s);
                }
                if self.wu[i].is_finite() {
                    let s = self.wu[i] - p.w[i];
                    g[i] += mu_r / s;
                    sigma[i] += mu_r / (s * s);
                }
            }
            // Projected stationarity of 1/2||r||^2 (barrier terms act as bound multipliers).
            let mut stat = 0.0f64;
            for i in 0..nw {
                let mut gi = jtr[i];
                let at_l = self.wl[i].is_finite()
                    && (p.w[i] - self.wl[i]) <= 1e-6 * (1.0 + self.wl[i].abs());
                let at_u = self.wu[i].is_finite()
                    && (self.wu[i] - p.w[i]) <= 1e-6 * (1.0 + self.wu[i].abs());
                if (at_l && gi > 0.0) || (at_u && gi < 0.0) {
                    gi = 0.0;
                }
                stat = stat.max(gi.abs());
            }
            let rnorm2: f64 = p.r.iter().map(|v| v * v).sum::<f64>().sqrt();
            let prim = self.primal_inf_orig(&p.c_orig);
            let rec = IterationRecord {
                iteration: *iter,
                objective: p.f_orig,
                primal_infeasibility: prim,
                dual_infeasibility: stat,
                complementarity: 0.0,
                mu: mu_r,
                alpha_primal: 0.0,
                alpha_dual: 0.0,
                regularization: rho,
                line_search_trials: 0,
                restoration: true,
                convexified: false,
            };
            observer.on_iteration(&rec);
            history.push(rec);
            if prim > self.st.constr_viol_tol && stat <= 1e-7 * rnorm2.max(1e-8) && mu_r <= 1e-7 {
                return Resto::Infeasible;
            }
            if inf_norm(&g) <= 10.0 * mu_r {
                mu_r = (0.2 * mu_r).max(1e-10);
            }
            // Step: [rho I + Sigma, J^T; J, -I] [d; y] = [-g_barrier; -r].
            let mut gb = vec![0.0; nw];
            for i in 0..nw {
                gb[i] = g[i] - jtr[i];
            }
            let jac = p.jac.clone();
            let t = Instant::now();
            {
                let v = &mut self.kkt.values;
                v.iter_mut().for_each(|x| *x = 0.0);
                for i in 0..nw {
                    v[self.kkt_diag_slots[i]] += sigma[i] + rho;
                }
                for (t, &jv) in jac.iter().enumerate() {
                    v[self.kkt_jac_slots[t]] += jv;
                }
                for j in 0..m {
                    v[self.kkt_diag_slots[nw + j]] -= 1.0 + self.st.kkt_dual_regularization;
                }
            }
            self.timings.kkt_assembly_s += t.elapsed().as_secs_f64();
            self.factorize();
            let mut rhs = vec![0.0; nw + m];
            for i in 0..nw {
                rhs[i] = -gb[i];
            }
            for j in 0..m {
                rhs[nw + j] = -p.r[j];
            }
            let sol = self.solve(&rhs);
            if sol.iter().any(|v| !v.is_finite()) {
                return Resto::Failed("restoration step not finite".into());
            }
            let d = &sol[..nw];
            let psi = |this: &Self, q: &Point| -> f64 {
                let mut v = 0.5 * q.r.iter().map(|x| x * x).sum::<f64>();
                for i in 0..this.nw {
                    if this.wl[i].is_finite() {
                        v -= mu_r * (q.w[i] - this.wl[i]).ln();
                    }
                    if this.wu[i].is_finite() {
                        v -= mu_r * (this.wu[i] - q.w[i]).ln();
                    }
                }
                v
            };
            let psi0 = psi(self, p);
            let dpsi: f64 = g.iter().zip(d).map(|(a, b)| a * b).sum();
            let mut alpha = self.ftb_primal(&p.w, d, 0.99);
            let mut new_p = None;
            for _ in 0..40 {
                let wt: Vec<f64> = (0..nw).map(|i| p.w[i] + alpha * d[i]).collect();
                if let Some(pt) = self.eval_point(wt) {
                    if psi(self, &pt) <= psi0 + 1e-4 * alpha * dpsi.min(0.0) {
                        new_p = Some(pt);
                        break;
                    }
                }
                alpha *= 0.5;
            }
            let Some(mut pt) = new_p else {
                // No progress possible along the regularised Gauss-Newton direction.
                rho *= 100.0;
                if rho > 1e10 {
                    return if prim > self.st.constr_viol_tol {
                        Resto::Infeasible
                    } else {
                        Resto::Failed("restoration failed".into())
                    };
                }
                continue;
            };
            rho = if alpha >= 0.99 {
                (rho * 0.1).max(1e-10)
            } else {
                (rho * 10.0).min(1e6)
            };
            if !self.eval_derivatives(&mut pt) {
                return Resto::Failed("derivatives not finite in restoration".into());
            }
            *p = pt;
            let th = Self::theta(&p.r);
            let ph = self.barrier(p, mu);
            let ok_filter = !filter.iter().any(|&(ft, fp)| th >= ft && ph >= fp);
            if th <= 0.9 * theta_r0 && ok_filter {
                return Resto::Success;
            }
            // Stall detection over windows of 25 iterations.
            stall_count += 1;
            if stall_count >= 25 {
                if th > (1.0 - 1e-6) * stall_ref
                    && self.primal_inf_orig(&p.c_orig) > self.st.constr_viol_tol
                {
                    return Resto::Infeasible;
                }
                stall_ref = th;
                stall_count = 0;
            }
        }
    }

    fn make_solution(
        &mut self,
        status: SolveStatus,
        best: Option<(Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>)>,
        history: Vec<IterationRecord>,
    ) -> NlpSolution {
        let nw = self.nw;
        let (w, lam_s, zl_s, zu_s) = match best {
            Some(b) => b,
            None => {
                let w = (0..nw)
                    .map(|k| {
                        if k < self.nf {
                            self.x_base[self.free[k]] / self.sx[k]
                        } else {
                            0.0
                        }
                    })
                    .collect();
                (w, vec![0.0; self.m], vec![0.0; nw], vec![0.0; nw])
            }
        };
        let mut x = self.to_full(&w);
        let xb = self.nlp.variable_bounds();
        for i in 0..self.n {
            x[i] = x[i].clamp(xb.lower[i], xb.upper[i]);
        }
        let objective = self.nlp.objective(&x);
        let mut c = vec![0.0; self.m];
        self.nlp.constraints(&x, &mut c);
        let lambda: Vec<f64> = (0..self.m)
            .map(|j| lam_s[j] * self.dc[j] / self.sf)
            .collect();
        let mut z_lower = vec![0.0; self.n];
        let mut z_upper = vec![0.0; self.n];
        for (k, &i) in self.free.iter().enumerate() {
            z_lower[i] = zl_s[k] / (self.sx[k] * self.sf);
            z_upper[i] = zu_s[k] / (self.sx[k] * self.sf);
        }
        // Multipliers of fixed variables from stationarity: grad f + J^T lambda = z_L - z_U.
        if self.nf < self.n {
            let mut g = vec![0.0; self.n];
            self.nlp.gradient(&x, &mut g);
            let js = self.nlp.jacobian_structure();
            let mut jv = vec![0.0; js.len()];
            self.nlp.jacobian_values(&x, &mut jv);
            for (k, &(r, col)) in js.iter().enumerate() {
                g[col] += jv[k] * lambda[r];
            }
            for i in 0..self.n {
                if xb.lower[i] == xb.upper[i] {
                    if g[i] >= 0.0 {
                        z_lower[i] = g[i];
                    } else {
                        z_upper[i] = -g[i];
                    }
                }
            }
        }
        let last = history.last().cloned();
        let primal_infeasibility = self.primal_inf_orig(&c);
        NlpSolution {
            status,
            objective,
            constraints: c,
            lambda,
            z_lower,
            z_upper,
            iterations: last.as_ref().map_or(0, |r| r.iteration),
            primal_infeasibility,
            dual_infeasibility: last.as_ref().map_or(f64::NAN, |r| r.dual_infeasibility),
            complementarity: last.as_ref().map_or(f64::NAN, |r| r.complementarity),
            x,
            history,
            timings: self.timings.clone(),
        }
    }
}

enum Resto {
    Success,
    Infeasible,
    MaxIter,
    Failed(String),
}

/// `sigma grad f + J^T lambda` over all variables (generic single-element quasi-Newton).
fn lagrangian_gradient(
    nlp: &dyn Nlp,
    x: &[f64],
    sigma: f64,
    lambda: &[f64],
    out: &mut [f64],
    jbuf: &mut [f64],
) {
    nlp.gradient(x, out);
    out.iter_mut().for_each(|v| *v *= sigma);
    nlp.jacobian_values(x, jbuf);
    for (k, &(r, c)) in nlp.jacobian_structure().iter().enumerate() {
        out[c] += jbuf[k] * lambda[r];
    }
}
