//! The primal-dual linear system of an iteration (WB Eq. 13 with the regularisation of Eq. 26):
//!
//! ```text
//! [ W + Sigma + delta_w I      J^T         ] [ dw ]   [ r_w ]
//! [ J                     -(D_c + delta_c) ] [ dl ] = [ r_c ]
//! ```
//!
//! where `W` is the (scaled) Lagrangian Hessian, `Sigma` the barrier diagonal and `D_c` an
//! optional diagonal of the constraint block (the eliminated elastic variables of the
//! restoration phase). The pattern is analysed once; each assembly only writes values.

use std::time::Instant;

use crate::error::CollocationError;
use crate::kkt::{Inertia, SymmetricFactorization, SymmetricKkt};
use crate::nlp::SolveTimings;

use super::hessian::Hessian;
use super::problem::{inf_norm, Scaled};

/// Residual ratio at which iterative refinement stops (IPOPT's `residual_ratio_max`).
const REFINEMENT_TARGET: f64 = 1e-10;

pub(crate) struct LinearSystem {
    kkt: SymmetricKkt,
    /// Further matrices with the same pattern, for trials factorised at once with `kkt`
    /// ([`LinearSystem::factorize_trials`]).
    spares: Vec<SymmetricKkt>,
    nw: usize,
    m: usize,
    /// KKT slot of each Hessian structure entry (`usize::MAX` for fixed variables).
    hess_slots: Vec<usize>,
    jac_slots: Vec<usize>,
    diag_slots: Vec<usize>,
    /// Constant regularisation of the constraint block, removed by iterative refinement.
    floor: f64,
    max_refinement: usize,
    pub timings: SolveTimings,
    /// Factorisations whose result the solver examined: those it would have done one after
    /// another (trials factorised ahead and never used are not counted), so the iteration
    /// records do not depend on the number of trial threads.
    pub examined: usize,
}

/// What goes into one assembly.
pub(crate) struct Assembly<'x> {
    /// Scale of the Hessian (0 for the least-squares multiplier system).
    pub hess_scale: f64,
    pub jac: &'x [f64],
    /// Diagonal added to the primal block (`Sigma`, possibly with proximity terms).
    pub primal_diag: &'x [f64],
    pub delta_w: f64,
    /// Diagonal subtracted in the constraint block (`None`: zero).
    pub constraint_diag: Option<&'x [f64]>,
    pub delta_c: f64,
}

impl LinearSystem {
    pub fn new(
        sc: &Scaled,
        hess: &Hessian,
        floor: f64,
        max_refinement: usize,
        factor: Box<dyn SymmetricFactorization>,
        spare_factors: Vec<Box<dyn SymmetricFactorization>>,
    ) -> Result<Self, CollocationError> {
        let (nw, m) = (sc.nw, sc.m);
        let hess_entries = hess.entries();
        let mut entries: Vec<(usize, usize)> = hess_entries.iter().map(|e| (e.1, e.2)).collect();
        let n_h = entries.len();
        for t in 0..sc.jac_rows.len() {
            entries.push((nw + sc.jac_rows[t], sc.jac_cols[t]));
        }
        let structure_error = |reason| CollocationError::InvalidStructure {
            field: "kkt".into(),
            reason,
        };
        let (kkt, slots) = SymmetricKkt::new_saddle_point(nw + m, nw, &entries, factor)
            .map_err(structure_error)?;
        let spares = spare_factors
            .into_iter()
            .map(|f| {
                Ok(SymmetricKkt::new_saddle_point(nw + m, nw, &entries, f)
                    .map_err(structure_error)?
                    .0)
            })
            .collect::<Result<Vec<_>, CollocationError>>()?;
        let mut hess_slots = vec![usize::MAX; hess.buf.len()];
        for (q, e) in hess_entries.iter().enumerate() {
            hess_slots[e.0] = slots[q];
        }
        let jac_slots = slots[n_h..].to_vec();
        let diag_slots = (0..nw + m).map(|i| kkt.diag_slot(i)).collect();
        let timings = SolveTimings {
            kkt_dim: kkt.dim(),
            kkt_nnz: kkt.nnz(),
            factor_nnz: kkt.nnz_factor(),
            ..Default::default()
        };
        Ok(Self {
            kkt,
            spares,
            nw,
            m,
            hess_slots,
            jac_slots,
            diag_slots,
            floor,
            max_refinement,
            timings,
            examined: 0,
        })
    }

    /// Writes the matrix values.
    pub fn assemble(&mut self, hess: &Hessian, a: &Assembly) {
        let t = Instant::now();
        self.write_values(None, hess, a);
        self.timings.kkt_assembly_s += t.elapsed().as_secs_f64();
    }

    /// Writes the values of `a` into the current matrix (`spare: None`) or a spare one.
    fn write_values(&mut self, spare: Option<usize>, hess: &Hessian, a: &Assembly) {
        let v = match spare {
            None => &mut self.kkt.values,
            Some(k) => &mut self.spares[k].values,
        };
        v.iter_mut().for_each(|x| *x = 0.0);
        if a.hess_scale != 0.0 {
            for (t, &slot) in self.hess_slots.iter().enumerate() {
                if slot != usize::MAX {
                    v[slot] += a.hess_scale * hess.value(t);
                }
            }
        }
        for i in 0..self.nw {
            v[self.diag_slots[i]] += a.primal_diag[i] + a.delta_w;
        }
        for (t, &jv) in a.jac.iter().enumerate() {
            v[self.jac_slots[t]] += jv;
        }
        for j in 0..self.m {
            let d = a.constraint_diag.map_or(0.0, |d| d[j]);
            v[self.diag_slots[self.nw + j]] -= d + a.delta_c + self.floor;
        }
    }

    pub fn factorize(&mut self) -> Inertia {
        let t = Instant::now();
        let i = self.kkt.factorize();
        self.timings.factorization_s += t.elapsed().as_secs_f64();
        self.timings.n_factorizations += 1;
        self.timings.n_factorization_rounds += 1;
        self.examined += 1;
        i
    }

    /// How many trials [`factorize_trials`](Self::factorize_trials) can factorise at once.
    pub fn trial_capacity(&self) -> usize {
        1 + self.spares.len()
    }

    /// Assembles and factorises the matrices of `trials` (at most
    /// [`trial_capacity`](Self::trial_capacity)) at once, each on its own thread: the first
    /// into the current matrix, trial `k > 0` into a spare one until [`use_trial`](Self::use_trial)
    /// makes it current. Returns their inertias. Each trial's factorisation is the one a lone
    /// [`factorize`](Self::factorize) of the same values gives, to the bit.
    pub fn factorize_trials(&mut self, hess: &Hessian, trials: &[Assembly]) -> Vec<Inertia> {
        debug_assert!(!trials.is_empty() && trials.len() <= self.trial_capacity());
        if trials.len() == 1 {
            self.assemble(hess, &trials[0]);
            return vec![self.factorize()];
        }
        let t = Instant::now();
        for (k, a) in trials.iter().enumerate() {
            self.write_values(k.checked_sub(1), hess, a);
        }
        self.timings.kkt_assembly_s += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let n = trials.len();
        let (kkt, spares) = (&mut self.kkt, &mut self.spares[..n - 1]);
        let inertias = std::thread::scope(|s| {
            let others: Vec<_> = spares
                .iter_mut()
                .map(|k| s.spawn(move || k.factorize()))
                .collect();
            let mut all = vec![kkt.factorize()];
            for h in others {
                all.push(h.join().expect("a factorisation thread panicked"));
            }
            all
        });
        self.timings.factorization_s += t.elapsed().as_secs_f64();
        self.timings.n_factorizations += n;
        self.timings.n_factorization_rounds += 1;
        self.examined += 1;
        inertias
    }

    /// Makes trial `k > 0` of the last [`factorize_trials`](Self::factorize_trials) the current
    /// matrix (the current one takes its place among the spares).
    pub fn use_trial(&mut self, k: usize) {
        self.examined += 1;
        std::mem::swap(&mut self.kkt, &mut self.spares[k - 1]);
    }

    /// `K x` with the current matrix.
    pub fn multiply(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; x.len()];
        self.kkt.multiply(x, &mut y);
        y
    }

    /// Whether the inertia is the one a descent direction needs: `nw` positive, `m` negative.
    pub fn inertia_ok(&self, i: Inertia) -> bool {
        i.positive == self.nw && i.negative == self.m && i.zero == 0
    }

    /// Solves with iterative refinement against the matrix without the constant floor of the
    /// constraint block. Returns the solution and the residual ratio
    /// `||K x - b||_inf / (||b||_inf + ||x||_inf)` (IPOPT's measure of the solve's quality; a
    /// ratio that refinement cannot bring down means a singular matrix).
    pub fn solve(&mut self, rhs: &[f64]) -> (Vec<f64>, f64) {
        let t = Instant::now();
        let dim = self.kkt.dim();
        let mut x = rhs.to_vec();
        self.kkt.solve_in_place(&mut x);
        self.timings.n_linear_solves += 1;
        self.timings.n_triangular_solves += 1;
        let bn = inf_norm(rhs);
        let mut best = x.clone();
        let mut best_ratio = f64::INFINITY;
        let mut kx = vec![0.0; dim];
        for it in 0..=self.max_refinement {
            self.kkt.multiply(&x, &mut kx);
            let mut res: Vec<f64> = (0..dim).map(|i| rhs[i] - kx[i]).collect();
            for j in 0..self.m {
                res[self.nw + j] -= self.floor * x[self.nw + j];
            }
            let rnorm = inf_norm(&res);
            let ratio = rnorm / (bn + inf_norm(&x)).max(f64::MIN_POSITIVE);
            if !ratio.is_finite() {
                break;
            }
            if ratio < best_ratio {
                best_ratio = ratio;
                best.copy_from_slice(&x);
            } else {
                break;
            }
            if ratio <= REFINEMENT_TARGET || it == self.max_refinement {
                break;
            }
            self.kkt.solve_in_place(&mut res);
            self.timings.n_triangular_solves += 1;
            for i in 0..dim {
                x[i] += res[i];
            }
        }
        self.timings.solve_s += t.elapsed().as_secs_f64();
        (best, best_ratio)
    }
}
