//! Second derivatives for the search direction: the exact Lagrangian Hessian of the problem, its
//! convexified variant, or a partitioned quasi-Newton approximation, mapped to the internal
//! variables `w` (scaled free variables; slacks have none).

use std::time::Instant;

use crate::error::CollocationError;
use crate::qn::PartitionedBfgs;

use super::problem::Scaled;
use super::HessianMode;

enum Source {
    Exact,
    Bfgs {
        qn: PartitionedBfgs,
        x_prev: Option<Vec<f64>>,
        /// One element over all variables (the problem gave no element structure).
        generic: bool,
    },
}

/// The Hessian values of the current iteration, in the order of [`Hessian::entries`].
pub(crate) struct Hessian {
    source: Source,
    mode: HessianMode,
    /// Per structure entry: internal indices `(a, b)` and the variable-scaling factor, or
    /// `usize::MAX` for entries of fixed variables.
    src: Vec<(usize, usize, f64)>,
    /// Values of the problem's structure entries (unscaled variables).
    pub buf: Vec<f64>,
    /// Point and weights of the last evaluation (for a convexified re-evaluation).
    last: Option<(Vec<f64>, f64, Vec<f64>)>,
    /// Whether the values in `buf` are the convexified ones.
    pub convexified: bool,
}

impl Hessian {
    pub fn new(sc: &Scaled, mode: HessianMode) -> Result<Self, CollocationError> {
        let nlp = sc.nlp;
        let n = sc.n;
        let col_to_free = sc.col_to_free();
        let exact = match mode {
            HessianMode::PartitionedBfgs => None,
            _ => nlp.hessian_structure(),
        };
        let (structure, source) = match exact {
            Some(s) => (s, Source::Exact),
            None => {
                let (elements, generic) = match nlp.elements() {
                    Some(e) => (e, false),
                    None => (vec![(0..n).collect()], true),
                };
                for e in &elements {
                    if let Some(&i) = e.iter().find(|&&i| i >= n) {
                        return Err(CollocationError::InvalidStructure {
                            field: "elements".into(),
                            reason: format!("index {i} >= {n}"),
                        });
                    }
                }
                let qn = PartitionedBfgs::new(elements);
                (
                    qn.structure(),
                    Source::Bfgs {
                        qn,
                        x_prev: None,
                        generic,
                    },
                )
            }
        };
        let mut src = Vec::with_capacity(structure.len());
        for &(r, c) in &structure {
            if r >= n || c >= n {
                return Err(CollocationError::InvalidStructure {
                    field: "hessian_structure".into(),
                    reason: format!("entry ({r}, {c}) outside {n} x {n}"),
                });
            }
            let (a, b) = (col_to_free[r], col_to_free[c]);
            if a != usize::MAX && b != usize::MAX {
                src.push((a, b, sc.sx[a] * sc.sx[b]));
            } else {
                src.push((usize::MAX, usize::MAX, 0.0));
            }
        }
        Ok(Self {
            source,
            mode,
            buf: vec![0.0; structure.len()],
            src,
            last: None,
            convexified: false,
        })
    }

    /// Internal entries `(a, b)` of the structure that belong to free variables, with their
    /// position in the structure.
    pub fn entries(&self) -> Vec<(usize, usize, usize)> {
        self.src
            .iter()
            .enumerate()
            .filter(|(_, e)| e.0 != usize::MAX)
            .map(|(t, e)| (t, e.0, e.1))
            .collect()
    }

    /// Scaled value of structure entry `t` (in terms of `w`).
    #[inline]
    pub fn value(&self, t: usize) -> f64 {
        self.src[t].2 * self.buf[t]
    }

    /// Whether the exact Hessian is used (not quasi-Newton).
    pub fn is_exact(&self) -> bool {
        matches!(self.source, Source::Exact)
    }

    /// Evaluates `sigma Hess f + sum_j lambda_j Hess c_j` at the user's point `x` with the
    /// user's multipliers `lambda` (the convexified variant in [`HessianMode::Convexified`]).
    pub fn evaluate(&mut self, sc: &mut Scaled, x: &[f64], sigma: f64, lambda: &[f64]) {
        let t = Instant::now();
        let nlp = sc.nlp;
        match &mut self.source {
            Source::Exact => {
                self.convexified = self.mode == HessianMode::Convexified
                    && nlp.convexified_hessian_values(x, sigma, lambda, &mut self.buf);
                if !self.convexified {
                    nlp.hessian_values(x, sigma, lambda, &mut self.buf);
                }
                self.last = Some((x.to_vec(), sigma, lambda.to_vec()));
            }
            Source::Bfgs {
                qn,
                x_prev,
                generic,
            } => {
                if let Some(xp) = x_prev.take() {
                    let mut g_new: Vec<Vec<f64>> =
                        qn.elements.iter().map(|e| vec![0.0; e.len()]).collect();
                    let mut g_old = g_new.clone();
                    if *generic {
                        lagrangian_gradient(nlp, x, sigma, lambda, &mut g_new[0]);
                        lagrangian_gradient(nlp, &xp, sigma, lambda, &mut g_old[0]);
                    } else {
                        nlp.element_gradients(x, sigma, lambda, &mut g_new);
                        nlp.element_gradients(&xp, sigma, lambda, &mut g_old);
                    }
                    for e in 0..qn.elements.len() {
                        let idx = &qn.elements[e];
                        let s: Vec<f64> = idx.iter().map(|&i| x[i] - xp[i]).collect();
                        let y: Vec<f64> =
                            g_new[e].iter().zip(&g_old[e]).map(|(a, b)| a - b).collect();
                        if y.iter().all(|v| v.is_finite()) {
                            qn.update(e, &s, &y);
                        }
                    }
                }
                *x_prev = Some(x.to_vec());
                qn.values(&mut self.buf);
                self.convexified = false;
            }
        }
        sc.timings.evaluation_s += t.elapsed().as_secs_f64();
        sc.timings.hessian_s += t.elapsed().as_secs_f64();
    }

    /// Replaces the values by the convexified Hessian at the point of the last evaluation, if
    /// the problem provides one and they are not convexified already. Returns whether it did.
    pub fn convexify(&mut self, sc: &mut Scaled) -> bool {
        if self.convexified || !self.is_exact() {
            return false;
        }
        let Some((x, sigma, lambda)) = self.last.as_ref() else {
            return false;
        };
        let t = Instant::now();
        let ok = sc
            .nlp
            .convexified_hessian_values(x, *sigma, lambda, &mut self.buf);
        sc.timings.evaluation_s += t.elapsed().as_secs_f64();
        sc.timings.hessian_s += t.elapsed().as_secs_f64();
        if !ok {
            // The buffer may hold partial values: restore the exact ones.
            let (x, sigma, lambda) = self.last.clone().expect("checked");
            sc.nlp.hessian_values(&x, sigma, &lambda, &mut self.buf);
        }
        self.convexified = ok;
        ok
    }
}

/// `sigma grad f + J^T lambda` over all variables (the generic one-element quasi-Newton).
fn lagrangian_gradient(
    nlp: &dyn crate::nlp::Nlp,
    x: &[f64],
    sigma: f64,
    lambda: &[f64],
    out: &mut [f64],
) {
    nlp.gradient(x, out);
    out.iter_mut().for_each(|v| *v *= sigma);
    let js = nlp.jacobian_structure();
    let mut jv = vec![0.0; js.len()];
    nlp.jacobian_values(x, &mut jv);
    for (k, &(r, c)) in js.iter().enumerate() {
        out[c] += jv[k] * lambda[r];
    }
}
