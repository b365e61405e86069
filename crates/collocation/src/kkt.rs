//! Sparse symmetric indefinite linear algebra for the KKT systems of the interior-point method.
//!
//! [`SymmetricFactorization`] is the interface the solver needs from a sparse `LDL^T`: analyse
//! a pattern once, then factorise numerically (returning the inertia, as the inertia-correcting
//! interior-point method requires: Wachter & Biegler 2006, Section 3.1) and solve. The default,
//! [`FaerLblt`], orders by AMD and runs faer's supernodal intranode Bunch-Kaufman `LBL^T`; the
//! inertia is read off the block-diagonal factor `B`. Another solver (for example a binding to
//! MA57 or QDLDL) plugs in with [`crate::InteriorPoint::with_factorization`].
//!
//! faer's simplicial path is an unpivoted `LDL^T`, wrong for an indefinite KKT matrix, so the
//! supernodal path is forced for every pattern.

use std::sync::Arc;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::cholesky::lblt::factor::LbltParams;
use faer::perm::PermRef;
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, supernodal::SupernodalLdltRef, CholeskySymbolicParams,
    IntranodeLbltRef, SymbolicCholesky, SymbolicCholeskyRaw, SymmetricOrdering,
};
use faer::sparse::linalg::SupernodalThreshold;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat};
use faer::{Conj, MatMut, Par, Side, Spec};

/// Inertia of a symmetric matrix: numbers of positive, negative and zero eigenvalues.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Inertia {
    /// Number of positive eigenvalues.
    pub positive: usize,
    /// Number of negative eigenvalues.
    pub negative: usize,
    /// Number of zero (or numerically zero / non-finite) pivots.
    pub zero: usize,
}

/// The lower triangle (diagonal included) of a symmetric `dim x dim` sparsity pattern in
/// compressed-column form: the rows of column `c` are `row_idx[col_ptr[c]..col_ptr[c + 1]]`,
/// sorted, the diagonal first. Values are passed in the same order.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LowerPattern {
    /// Dimension.
    pub dim: usize,
    /// Column pointers (`dim + 1` entries).
    pub col_ptr: Vec<usize>,
    /// Row indices, column by column.
    pub row_idx: Vec<usize>,
}

/// A sparse symmetric indefinite factorisation for the interior-point method's KKT systems.
///
/// The solver calls [`analyse`](Self::analyse) once per problem, then, every iteration,
/// [`factorize`](Self::factorize) (possibly several times with other diagonal shifts) and
/// [`solve_in_place`](Self::solve_in_place) with the last factorisation.
///
/// It is `Send` because the solver may factorise several inertia-correction trials at once,
/// each in its own instance on its own thread ([`crate::IpmSettings::trial_threads`]).
pub trait SymmetricFactorization: Send {
    /// Symbolic analysis of the pattern (ordering, elimination tree, storage).
    fn analyse(&mut self, pattern: &LowerPattern) -> Result<(), String>;
    /// Numeric factorisation of `values` (in the pattern's order). Returns the inertia of the
    /// matrix; a pivot that is zero, tiny or not finite counts as zero.
    fn factorize(&mut self, values: &[f64]) -> Inertia;
    /// Solves `A x = rhs` in place with the last factorisation.
    fn solve_in_place(&mut self, rhs: &mut [f64]);
    /// Stored nonzeros of the factor (a statistic; 0 if not known).
    fn factor_nnz(&self) -> usize {
        0
    }
}

/// Makes a fresh [`SymmetricFactorization`] for each solve.
#[derive(Clone)]
pub struct Factorization(Arc<dyn Fn() -> Box<dyn SymmetricFactorization> + Send + Sync>);

impl Factorization {
    /// A factorisation made by `make` for each solve.
    pub fn new(make: impl Fn() -> Box<dyn SymmetricFactorization> + Send + Sync + 'static) -> Self {
        Self(Arc::new(make))
    }

    /// faer's supernodal Bunch-Kaufman `LBL^T` ([`FaerLblt`]), the default.
    pub fn faer() -> Self {
        Self::new(|| Box::new(FaerLblt::default()))
    }

    pub(crate) fn make(&self) -> Box<dyn SymmetricFactorization> {
        (self.0)()
    }
}

impl Default for Factorization {
    fn default() -> Self {
        Self::faer()
    }
}

impl std::fmt::Debug for Factorization {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Factorization(..)")
    }
}

/// faer's supernodal intranode Bunch-Kaufman `LBL^T` with AMD ordering.
#[derive(Default)]
pub struct FaerLblt {
    state: Option<FaerState>,
}

struct FaerState {
    dim: usize,
    symbolic_a: SymbolicSparseColMat<usize>,
    symbolic: SymbolicCholesky<usize>,
    l_values: Vec<f64>,
    subdiag: Vec<f64>,
    perm_fwd: Vec<usize>,
    perm_inv: Vec<usize>,
    factor_mem: MemBuffer,
    solve_mem: MemBuffer,
}

impl SymmetricFactorization for FaerLblt {
    fn analyse(&mut self, pattern: &LowerPattern) -> Result<(), String> {
        let dim = pattern.dim;
        let symbolic_a = SymbolicSparseColMat::new_checked(
            dim,
            dim,
            pattern.col_ptr.clone(),
            None,
            pattern.row_idx.clone(),
        );
        let symbolic = factorize_symbolic_cholesky(
            symbolic_a.as_ref(),
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams {
                supernodal_flop_ratio_threshold: SupernodalThreshold::FORCE_SUPERNODAL,
                ..Default::default()
            },
        )
        .map_err(|e| format!("symbolic factorisation failed: {e:?}"))?;
        let factor_req = symbolic.factorize_numeric_intranode_lblt_scratch::<f64>(
            Par::Seq,
            Spec::<LbltParams, f64>::default(),
        );
        let solve_req = symbolic.solve_in_place_scratch::<f64>(1, Par::Seq);
        let l_len = symbolic.len_val();
        self.state = Some(FaerState {
            dim,
            symbolic_a,
            symbolic,
            l_values: vec![0.0; l_len],
            subdiag: vec![0.0; dim],
            perm_fwd: vec![0; dim],
            perm_inv: vec![0; dim],
            factor_mem: MemBuffer::new(factor_req),
            solve_mem: MemBuffer::new(solve_req),
        });
        Ok(())
    }

    fn factorize(&mut self, values: &[f64]) -> Inertia {
        let st = self.state.as_mut().expect("analyse before factorize");
        // faer writes the sub-diagonal of `B` where it finds 2x2 pivots and leaves the other
        // entries as they were, and `inertia` reads every nonzero entry as a 2x2 pivot: without
        // this, entries left from an earlier factorisation miscount the inertia (and make the
        // result depend on the factorisation's history).
        st.subdiag.iter_mut().for_each(|v| *v = 0.0);
        let a = SparseColMatRef::new(st.symbolic_a.as_ref(), values);
        let _ = st.symbolic.factorize_numeric_intranode_lblt(
            &mut st.l_values,
            &mut st.subdiag,
            &mut st.perm_fwd,
            &mut st.perm_inv,
            a,
            Side::Lower,
            Par::Seq,
            MemStack::new(&mut st.factor_mem),
            Spec::<LbltParams, f64>::default(),
        );
        st.inertia()
    }

    fn solve_in_place(&mut self, rhs: &mut [f64]) {
        let st = self.state.as_mut().expect("analyse before solve");
        let perm = PermRef::new_checked(&st.perm_fwd, &st.perm_inv, st.dim);
        let f = IntranodeLbltRef::new(&st.symbolic, &st.l_values, &st.subdiag, perm);
        let rhs_mat = MatMut::from_column_major_slice_mut(rhs, st.dim, 1);
        f.solve_in_place_with_conj(
            Conj::No,
            rhs_mat,
            Par::Seq,
            MemStack::new(&mut st.solve_mem),
        );
    }

    fn factor_nnz(&self) -> usize {
        self.state.as_ref().map_or(0, |s| s.l_values.len())
    }
}

impl FaerState {
    /// Inertia from the block-diagonal factor: 1x1 pivots by sign, 2x2 pivots (nonzero
    /// sub-diagonal) by the sign of the determinant (Sylvester's law of inertia).
    fn inertia(&self) -> Inertia {
        let mut diag = vec![0.0; self.dim];
        match self.symbolic.raw() {
            SymbolicCholeskyRaw::Supernodal(s) => {
                let l = SupernodalLdltRef::new(s, &self.l_values);
                for k in 0..s.n_supernodes() {
                    let sn = l.supernode(k);
                    let start = sn.start();
                    let v = sn.val();
                    for j in 0..v.ncols() {
                        diag[start + j] = v[(j, j)];
                    }
                }
            }
            SymbolicCholeskyRaw::Simplicial(s) => {
                // faer keeps the simplicial path for matrices without off-diagonal coupling
                // (e.g. a diagonal matrix) even when supernodal is forced; there the unpivoted
                // LDL^T is exact and D is stored on the diagonal of each column.
                let (cp, ri) = (s.col_ptr(), s.row_idx());
                for (j, d) in diag.iter_mut().enumerate() {
                    for p in cp[j]..cp[j + 1] {
                        if ri[p] == j {
                            *d = self.l_values[p];
                        }
                    }
                }
            }
        }
        let mut inertia = Inertia::default();
        let mut j = 0;
        while j < self.dim {
            let s = self.subdiag[j];
            if s != 0.0 && j + 1 < self.dim {
                let (a, c) = (diag[j], diag[j + 1]);
                let det = a * c - s * s;
                if !det.is_finite() || det == 0.0 {
                    inertia.zero += 2;
                } else if det < 0.0 {
                    inertia.positive += 1;
                    inertia.negative += 1;
                } else if a + c > 0.0 {
                    inertia.positive += 2;
                } else {
                    inertia.negative += 2;
                }
                j += 2;
            } else {
                let d = diag[j];
                if !d.is_finite() || d.abs() < 1e-300 {
                    inertia.zero += 1;
                } else if d > 0.0 {
                    inertia.positive += 1;
                } else {
                    inertia.negative += 1;
                }
                j += 1;
            }
        }
        inertia
    }
}

/// A symmetric sparse matrix stored as its lower triangle, with a factorisation.
pub(crate) struct SymmetricKkt {
    pattern: LowerPattern,
    /// Values of the lower triangle, in the pattern's order.
    pub values: Vec<f64>,
    factor: Box<dyn SymmetricFactorization>,
    factorised: bool,
}

impl SymmetricKkt {
    /// Builds the pattern from `(row, col)` entries (either triangle, duplicates allowed; they are
    /// summed) and analyses it with `factor`. Returns the matrix and, for every input entry, its
    /// slot in `values`. The diagonal is always included.
    pub fn new(
        dim: usize,
        entries: &[(usize, usize)],
        mut factor: Box<dyn SymmetricFactorization>,
    ) -> Result<(Self, Vec<usize>), String> {
        let mut cols: Vec<Vec<usize>> = vec![Vec::new(); dim];
        for (i, col) in cols.iter_mut().enumerate() {
            col.push(i);
        }
        for &(r, c) in entries {
            let (r, c) = if r >= c { (r, c) } else { (c, r) };
            cols[c].push(r);
        }
        let mut col_ptr = Vec::with_capacity(dim + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for col in cols.iter_mut() {
            col.sort_unstable();
            col.dedup();
            row_idx.extend_from_slice(col);
            col_ptr.push(row_idx.len());
        }
        let slots = entries
            .iter()
            .map(|&(r, c)| {
                let (r, c) = if r >= c { (r, c) } else { (c, r) };
                let s = &row_idx[col_ptr[c]..col_ptr[c + 1]];
                col_ptr[c] + s.binary_search(&r).expect("entry present")
            })
            .collect();
        let nnz = row_idx.len();
        let pattern = LowerPattern {
            dim,
            col_ptr,
            row_idx,
        };
        factor.analyse(&pattern)?;
        Ok((
            Self {
                pattern,
                values: vec![0.0; nnz],
                factor,
                factorised: false,
            },
            slots,
        ))
    }

    /// Dimension of the matrix.
    pub fn dim(&self) -> usize {
        self.pattern.dim
    }

    /// Number of stored nonzeros of the lower triangle.
    pub fn nnz(&self) -> usize {
        self.values.len()
    }

    /// Number of stored nonzeros of the factor.
    pub fn nnz_factor(&self) -> usize {
        self.factor.factor_nnz()
    }

    /// Slot of the diagonal entry `i` in `values`.
    pub fn diag_slot(&self, i: usize) -> usize {
        // The diagonal is the first row index of column i (rows are sorted, lower triangle).
        self.pattern.col_ptr[i]
    }

    /// Numeric factorisation of the current `values`; returns the inertia.
    pub fn factorize(&mut self) -> Inertia {
        self.factorised = true;
        self.factor.factorize(&self.values)
    }

    /// Solves `A x = rhs` in place with the current factorisation.
    pub fn solve_in_place(&mut self, rhs: &mut [f64]) {
        debug_assert!(self.factorised);
        self.factor.solve_in_place(rhs);
    }

    /// `y = A x` using the stored lower triangle.
    pub fn multiply(&self, x: &[f64], y: &mut [f64]) {
        y.iter_mut().for_each(|v| *v = 0.0);
        let (cp, ri) = (&self.pattern.col_ptr, &self.pattern.row_idx);
        for c in 0..self.pattern.dim {
            for p in cp[c]..cp[c + 1] {
                let r = ri[p];
                let v = self.values[p];
                y[r] += v * x[c];
                if r != c {
                    y[c] += v * x[r];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn saddle_point_inertia_and_solve() {
        // [2 0 1; 0 -3 1; 1 1 0]: inertia computed independently by hand below.
        let entries = [(0, 0), (1, 1), (2, 0), (2, 1), (2, 2)];
        let (mut k, slots) = SymmetricKkt::new(3, &entries, Factorization::faer().make()).unwrap();
        let vals = [2.0, -3.0, 1.0, 1.0, 0.0];
        for (s, v) in slots.iter().zip(vals) {
            k.values[*s] += v;
        }
        let inertia = k.factorize();
        // Leading principal minors 1, 2, -6, 1 change sign twice (Sylvester/Jacobi rule):
        // two negative eigenvalues, one positive.
        assert_eq!(
            inertia,
            Inertia {
                positive: 1,
                negative: 2,
                zero: 0
            }
        );
        let x_true = [1.0, -2.0, 0.5];
        let mut b = [0.0; 3];
        k.multiply(&x_true, &mut b);
        k.solve_in_place(&mut b);
        for i in 0..3 {
            assert!((b[i] - x_true[i]).abs() < 1e-12);
        }
    }

    #[test]
    fn the_inertia_does_not_depend_on_earlier_factorisations() {
        // [0 1; 1 0] needs a 2x2 pivot (eigenvalues +-1); then diag(0.5, 0.5) in the same
        // pattern and the same instance has two 1x1 pivots and two positive eigenvalues. A
        // sub-diagonal entry left from the first factorisation must not be read as a 2x2
        // pivot of the second (det 0.25 - 1 < 0 would give one negative eigenvalue).
        let entries = [(0, 0), (1, 0), (1, 1)];
        let (mut k, slots) = SymmetricKkt::new(2, &entries, Factorization::faer().make()).unwrap();
        let set = |k: &mut SymmetricKkt, vals: [f64; 3]| {
            k.values.iter_mut().for_each(|v| *v = 0.0);
            for (s, v) in slots.iter().zip(vals) {
                k.values[*s] += v;
            }
        };
        set(&mut k, [0.0, 1.0, 0.0]);
        let saddle = k.factorize();
        assert_eq!((saddle.positive, saddle.negative, saddle.zero), (1, 1, 0));
        set(&mut k, [0.5, 0.0, 0.5]);
        let definite = k.factorize();
        assert_eq!(
            (definite.positive, definite.negative, definite.zero),
            (2, 0, 0)
        );
        let mut b = [1.0, -2.0];
        k.solve_in_place(&mut b);
        assert!(
            (b[0] - 2.0).abs() < 1e-14 && (b[1] + 4.0).abs() < 1e-14,
            "{b:?}"
        );
    }
}
