//! Sparse symmetric indefinite linear algebra for the KKT systems of the interior-point method.
//!
//! [`SymmetricFactorization`] is the interface the solver needs from a sparse `LDL^T`: analyse
//! a pattern once, then factorise numerically (returning the inertia, as the inertia-correcting
//! interior-point method requires: Wachter & Biegler 2006, Section 3.1) and solve. The default,
//! [`FaerLblt`], orders by AMD (or a KKT matrix by AMD over matched variable/constraint
//! pairs, [`KktOrdering`]) and runs faer's supernodal intranode Bunch-Kaufman `LBL^T`; the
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
    /// Symbolic analysis of a saddle-point (KKT) pattern whose first `n_primal` rows and
    /// columns are the primal block and whose others are constraint rows. The default ignores
    /// the split and calls [`analyse`](Self::analyse).
    fn analyse_saddle_point(
        &mut self,
        pattern: &LowerPattern,
        n_primal: usize,
    ) -> Result<(), String> {
        let _ = n_primal;
        self.analyse(pattern)
    }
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

    /// [`FaerLblt`] with the given ordering of saddle-point matrices.
    pub fn faer_with_ordering(ordering: KktOrdering) -> Self {
        Self::new(move || Box::new(FaerLblt::with_ordering(ordering)))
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

/// How [`FaerLblt`] orders a saddle-point (KKT) matrix before factorising it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum KktOrdering {
    /// AMD on the whole matrix, constraint rows treated like any other row. The default.
    #[default]
    Amd,
    /// AMD on the graph of matched (variable, constraint row) pairs, each constraint row
    /// ordered right after its variable ([`FaerLblt`]'s doc): a far more accurate first solve
    /// (half the triangular solves of the gait problem) for a factor a third larger; not the
    /// default because it changes the solver's path (docs/performance.md).
    PairedAmd,
}

/// faer's supernodal intranode Bunch-Kaufman `LBL^T`, ordered by AMD.
///
/// faer pivots only inside a supernode, so a row whose diagonal is (nearly) zero and that the
/// ordering puts ahead of every row it couples to is taken as a tiny 1x1 pivot. Plain AMD
/// does that to most constraint rows of a KKT matrix (on the 100-node gait problem about
/// 1,400 of its 2,500 rows, with factor entries up to 1e13-1e15), and the first solve is then
/// accurate to only 1e-6 to 1e-3 (iterative refinement repairs it). Given the
/// primal/constraint split ([`SymmetricFactorization::analyse_saddle_point`]),
/// [`KktOrdering::PairedAmd`] orders each constraint row right after a variable of its own,
/// so that the two can form a 2x2 pivot; [`FaerLblt::with_ordering`] chooses, the default
/// being plain AMD ([`KktOrdering::Amd`]).
#[derive(Default)]
pub struct FaerLblt {
    state: Option<FaerState>,
    ordering: KktOrdering,
}

impl FaerLblt {
    /// A factorisation that orders saddle-point matrices by `ordering`.
    pub fn with_ordering(ordering: KktOrdering) -> Self {
        Self {
            state: None,
            ordering,
        }
    }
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

impl FaerLblt {
    fn analyse_with(
        &mut self,
        pattern: &LowerPattern,
        ordering: Option<(Vec<usize>, Vec<usize>)>,
    ) -> Result<(), String> {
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
            match &ordering {
                Some((fwd, inv)) => SymmetricOrdering::Custom(PermRef::new_checked(fwd, inv, dim)),
                None => SymmetricOrdering::Amd,
            },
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
}

impl SymmetricFactorization for FaerLblt {
    fn analyse(&mut self, pattern: &LowerPattern) -> Result<(), String> {
        self.analyse_with(pattern, None)
    }

    fn analyse_saddle_point(
        &mut self,
        pattern: &LowerPattern,
        n_primal: usize,
    ) -> Result<(), String> {
        let ordering = match self.ordering {
            KktOrdering::PairedAmd => saddle_point_ordering(pattern, n_primal),
            KktOrdering::Amd => None,
        };
        self.analyse_with(pattern, ordering)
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

/// A fill-reducing ordering of a saddle-point pattern that keeps every constraint row next to
/// a primal variable of its own (Duff & Pralet's compressed-graph approach to ordering KKT
/// systems for `LDL^T` with restricted pivoting).
///
/// Plain AMD sees a constraint row (zero diagonal, few entries) as the cheapest vertex and
/// orders it ahead of its variables; a supernodal `LBL^T` that pivots only inside a
/// supernode then has to take its tiny diagonal as a 1x1 pivot, with entries of the factor of
/// order `1 / pivot` and a first solve that iterative refinement must repair. Here each
/// constraint row is matched to one of its variables (a maximum matching of the Jacobian's
/// structure, low-degree variables first), the matched pairs and the unmatched rows and
/// variables become the vertices of a compressed graph, AMD orders that graph, and each pair
/// is expanded to the variable followed by its row: the 2x2 block `[h j; j 0]`, whose pivot
/// is nonsingular whatever `h`, sits inside one elimination step.
///
/// Returns `(fwd, inv)` in faer's convention (`fwd[k]` is the original index of pivot `k`),
/// or `None` if AMD fails on the compressed graph (the caller then orders by plain AMD).
pub(crate) fn saddle_point_ordering(
    pattern: &LowerPattern,
    n_primal: usize,
) -> Option<(Vec<usize>, Vec<usize>)> {
    let dim = pattern.dim;
    let n_primal = n_primal.min(dim);
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); dim];
    for c in 0..dim {
        for &r in &pattern.row_idx[pattern.col_ptr[c]..pattern.col_ptr[c + 1]] {
            if r != c {
                adj[c].push(r);
                adj[r].push(c);
            }
        }
    }
    // Maximum matching of constraint rows to primal variables (augmenting paths, breadth
    // first), greedy start preferring the variable of lowest degree.
    let mut var_mate = vec![usize::MAX; n_primal];
    let mut con_mate = vec![usize::MAX; dim - n_primal];
    let vars_of = |r: usize| adj[r].iter().copied().filter(|&v| v < n_primal);
    for r in n_primal..dim {
        if let Some(v) = vars_of(r)
            .filter(|&v| var_mate[v] == usize::MAX)
            .min_by_key(|&v| (adj[v].len(), v))
        {
            var_mate[v] = r;
            con_mate[r - n_primal] = v;
        }
    }
    let mut seen = vec![usize::MAX; n_primal];
    let mut parent = vec![usize::MAX; n_primal];
    for r0 in n_primal..dim {
        if con_mate[r0 - n_primal] != usize::MAX {
            continue;
        }
        let mut queue = std::collections::VecDeque::from([r0]);
        let mut end = None;
        'bfs: while let Some(r) = queue.pop_front() {
            for v in vars_of(r) {
                if seen[v] == r0 {
                    continue;
                }
                seen[v] = r0;
                parent[v] = r;
                match var_mate[v] {
                    usize::MAX => {
                        end = Some(v);
                        break 'bfs;
                    }
                    next => queue.push_back(next),
                }
            }
        }
        // Flip the augmenting path from its free variable back to r0.
        let mut v = match end {
            Some(v) => v,
            None => continue,
        };
        loop {
            let r = parent[v];
            let prev = con_mate[r - n_primal];
            var_mate[v] = r;
            con_mate[r - n_primal] = v;
            if r == r0 {
                break;
            }
            v = prev;
        }
    }
    // Compressed graph: a vertex per pair, unmatched variable or unmatched row.
    let mut vertex = vec![usize::MAX; dim];
    let mut members: Vec<[usize; 2]> = Vec::new();
    for i in 0..dim {
        if vertex[i] != usize::MAX {
            continue;
        }
        let mate = if i < n_primal {
            var_mate[i]
        } else {
            con_mate[i - n_primal]
        };
        let id = members.len();
        vertex[i] = id;
        if mate == usize::MAX {
            members.push([i, usize::MAX]);
        } else {
            vertex[mate] = id;
            let (v, r) = if i < n_primal { (i, mate) } else { (mate, i) };
            members.push([v, r]);
        }
    }
    let nv = members.len();
    let mut col_ptr = Vec::with_capacity(nv + 1);
    let mut row_idx = Vec::new();
    col_ptr.push(0usize);
    let mut mark = vec![usize::MAX; nv];
    for (id, m) in members.iter().enumerate() {
        let start = row_idx.len();
        mark[id] = id;
        for &i in m.iter().filter(|&&i| i != usize::MAX) {
            for &j in &adj[i] {
                let w = vertex[j];
                if mark[w] != id {
                    mark[w] = id;
                    row_idx.push(w);
                }
            }
        }
        row_idx[start..].sort_unstable();
        col_ptr.push(row_idx.len());
    }
    let compressed = SymbolicSparseColMat::new_checked(nv, nv, col_ptr, None, row_idx);
    let mut order = vec![0usize; nv];
    let mut order_inv = vec![0usize; nv];
    let nnz = compressed.compute_nnz();
    let mut mem = MemBuffer::new(faer::sparse::linalg::amd::order_scratch::<usize>(nv, nnz));
    faer::sparse::linalg::amd::order(
        &mut order,
        &mut order_inv,
        compressed.as_ref(),
        faer::sparse::linalg::amd::Control::default(),
        MemStack::new(&mut mem),
    )
    .ok()?;
    let mut fwd = Vec::with_capacity(dim);
    for &id in &order {
        fwd.extend(members[id].iter().copied().filter(|&i| i != usize::MAX));
    }
    let mut inv = vec![0usize; dim];
    for (k, &i) in fwd.iter().enumerate() {
        inv[i] = k;
    }
    Some((fwd, inv))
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
    #[cfg(test)]
    pub fn new(
        dim: usize,
        entries: &[(usize, usize)],
        factor: Box<dyn SymmetricFactorization>,
    ) -> Result<(Self, Vec<usize>), String> {
        Self::new_saddle_point(dim, dim, entries, factor)
    }

    /// [`new`](Self::new) for a saddle-point matrix whose first `n_primal` rows and columns
    /// are the primal block.
    pub fn new_saddle_point(
        dim: usize,
        n_primal: usize,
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
        if n_primal < dim {
            factor.analyse_saddle_point(&pattern, n_primal)?;
        } else {
            factor.analyse(&pattern)?;
        }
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

    /// A collocation-like KKT pattern and values: `nodes` nodes of `ns` states and one control,
    /// `ns` constraint rows per node coupling its states to the previous node's and its
    /// control (`x_k - x_(k-1) - h f(x_k, u_k)`), a Hessian block per node, the constraint
    /// block's diagonal `-delta`. Returns the entries, their values and the primal size.
    fn chain_kkt(nodes: usize, ns: usize, delta: f64) -> (Vec<(usize, usize)>, Vec<f64>, usize) {
        let nv = ns + 1;
        let n = nodes * nv;
        let mut seed = 12345u64;
        let mut rnd = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64) / ((1u64 << 53) as f64) - 0.5
        };
        let (mut e, mut v) = (Vec::new(), Vec::new());
        for k in 0..nodes {
            // Positive diagonal from 1e-8 to 1 (tiny where a variable has no curvature) and
            // off-diagonal entries below 0.1 sqrt(d_a d_b): the block stays positive definite.
            let d: Vec<f64> = (0..nv).map(|_| 10f64.powf(-8.0 * (rnd() + 0.5))).collect();
            for a in 0..nv {
                e.push((k * nv + a, k * nv + a));
                v.push(d[a]);
                for b in 0..a {
                    e.push((k * nv + a, k * nv + b));
                    v.push(0.2 * rnd() * (d[a] * d[b]).sqrt());
                }
            }
            for i in 0..ns {
                let r = n + k * ns + i;
                e.push((r, r));
                v.push(-delta);
                for j in 0..nv {
                    e.push((r, k * nv + j));
                    v.push(if j == i {
                        1.0 + 0.1 * rnd()
                    } else {
                        0.1 * rnd()
                    });
                }
                if k > 0 {
                    e.push((r, (k - 1) * nv + i));
                    v.push(-1.0);
                }
            }
        }
        (e, v, n)
    }

    #[test]
    fn the_paired_ordering_puts_every_constraint_row_right_after_a_variable_of_its_own() {
        let (entries, _, n) = chain_kkt(40, 4, 1e-9);
        let dim = n + 40 * 4;
        let (k, _) = SymmetricKkt::new(dim, &entries, Factorization::faer().make()).unwrap();
        let (fwd, inv) = saddle_point_ordering(&k.pattern, n).unwrap();
        let mut sorted = fwd.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..dim).collect::<Vec<_>>(), "not a permutation");
        for (p, &i) in fwd.iter().enumerate() {
            assert_eq!(inv[i], p);
        }
        let couples = |a: usize, b: usize| {
            let (r, c) = if a >= b { (a, b) } else { (b, a) };
            k.pattern.row_idx[k.pattern.col_ptr[c]..k.pattern.col_ptr[c + 1]].contains(&r)
        };
        // The Jacobian has full structural rank, so every row is matched: it follows a primal
        // variable it couples to, and no variable is the mate of two rows.
        for (p, &i) in fwd.iter().enumerate().filter(|(_, &i)| i >= n) {
            assert!(p > 0, "row {i} ordered first");
            let mate = fwd[p - 1];
            assert!(mate < n && couples(i, mate), "row {i} follows {mate}");
        }
    }

    /// The first solve (no refinement) of a collocation-like KKT system whose constraint block
    /// has the solver's `-1e-9` floor: accurate with the pairs, not with plain AMD.
    #[test]
    fn the_paired_ordering_solves_a_kkt_system_accurately_without_refinement() {
        let nodes = 60;
        let ns = 4;
        let (entries, vals, n) = chain_kkt(nodes, ns, 1e-9);
        let dim = n + nodes * ns;
        let mut ratios = Vec::new();
        for ordering in [KktOrdering::Amd, KktOrdering::PairedAmd] {
            let make = Factorization::faer_with_ordering(ordering).make();
            let (mut k, slots) = SymmetricKkt::new_saddle_point(dim, n, &entries, make).unwrap();
            for (s, v) in slots.iter().zip(&vals) {
                k.values[*s] += v;
            }
            // Positive definite primal block, full-rank constraints: n positive and m
            // negative eigenvalues (Gould 1985), whatever the ordering.
            let inertia = k.factorize();
            assert_eq!(
                (inertia.positive, inertia.negative, inertia.zero),
                (n, nodes * ns, 0),
                "{ordering:?}"
            );
            let x_true: Vec<f64> = (0..dim).map(|i| ((i * 7 % 13) as f64) - 6.0).collect();
            let mut b = vec![0.0; dim];
            k.multiply(&x_true, &mut b);
            let mut x = b.clone();
            k.solve_in_place(&mut x);
            let mut kx = vec![0.0; dim];
            k.multiply(&x, &mut kx);
            let res = kx
                .iter()
                .zip(&b)
                .map(|(a, c)| (a - c).abs())
                .fold(0.0, f64::max);
            let scale = b.iter().chain(&x).map(|v| v.abs()).fold(0.0, f64::max);
            ratios.push(res / scale);
        }
        // Measured: 1.6e-7 with plain AMD (constraint rows taken as 1x1 pivots of -1e-9),
        // 4.8e-12 with the pairs.
        let (amd, paired) = (ratios[0], ratios[1]);
        assert!(paired < 1e-10, "paired ordering: residual ratio {paired:e}");
        assert!(
            paired * 100.0 < amd,
            "paired {paired:e} against plain AMD {amd:e}"
        );
    }
}
