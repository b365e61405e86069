//! The structure of a transcribed problem: variable layout and bounds, the elements (one per node
//! plus one for the endpoint terms), the Jacobian pattern, the model's Hessian pattern and the
//! element Hessian patterns, the linear endpoint rows and the starting point.

use std::collections::{BTreeSet, HashSet, VecDeque};

use crate::dynamics::Dynamics;
use crate::error::{check_finite, check_len, CollocationError};
use crate::nlp::Bounds;

use super::erased::CH;
use super::scheme::{StencilMap, Transcription};
use super::{Duration, Guess, Ocp};

/// One element: a node's defect, path rows and cost share, or the endpoint terms.
pub(crate) struct Element {
    /// Global variable index of each local input.
    pub vars: Vec<usize>,
    /// Global row of each constraint output (cost is the extra last output).
    pub rows: Vec<usize>,
    /// Jacobian entries `(local output, local input, global nz index)`.
    pub jac: Vec<(usize, usize, usize)>,
    /// The element's Jacobian entries are the global nonzeros `jac_range.0..jac_range.1`.
    pub jac_range: (usize, usize),
    /// Node index, or `None` for the endpoint element.
    pub node: Option<usize>,
    /// Local offsets of `[x_prev, u_prev, x, u, p]` (`usize::MAX` if absent).
    pub blk: [usize; 5],
    /// Local index of the duration `T`.
    pub t_local: usize,
    /// Structural nonzeros `(a, b)`, `a >= b`, of the element's Lagrangian Hessian, local indices.
    pub hess: Vec<(usize, usize)>,
    /// Position in `hess` of local entry `(a, b)`, `a >= b`, at `a * n_inputs + b`
    /// (`u32::MAX` where there is none).
    pub hess_index: Vec<u32>,
    /// Local inputs of the part evaluated by generic hyper-dual passes: the path constraints and
    /// running cost of a node (its defect is handled by the model Hessian and the chain rule), or
    /// all inputs of the endpoint element.
    pub node_active: Vec<usize>,
    /// The node part's Hessian as a sum of dense blocks, each over the local inputs (sorted) of
    /// one term: the path constraints together, each running cost alone (they are separable:
    /// a cost of a few inputs is differentiated in those only), or, for the endpoint element,
    /// everything. The Hessian pattern holds the dense block over `node_active`.
    pub node_blocks: Vec<(NodeTerm, Vec<usize>)>,
    /// Defect Jacobian entries on the current and previous state: `(row, state, previous?, nz)`.
    pub defect_state_jac: Vec<(usize, usize, bool, usize)>,
    /// For a model-provided residual Jacobian ([`Dynamics::residual_jacobian`]): per residual
    /// sparsity entry, the global nonzero each of its (up to three) stencil columns adds to.
    pub defect_scatter: Vec<[usize; 3]>,
}

/// Which terms of an element a block of its node Hessian ([`Element::node_blocks`]) holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum NodeTerm {
    /// All path constraints of a node.
    Path,
    /// Running cost `q` of a node (its share in the quadrature).
    Cost(usize),
    /// Everything an endpoint element has.
    All,
}

/// Sizes and index arithmetic of the variable vector `[x_0, u_0, ..., x_N, u_N, p, T]`.
#[derive(Clone, Copy)]
pub(crate) struct Layout {
    pub n: usize,
    pub m: usize,
    pub np: usize,
    pub nn: usize,
    pub n_vars: usize,
}

impl Layout {
    pub fn xi(&self, k: usize) -> usize {
        k * (self.n + self.m)
    }
    pub fn ui(&self, k: usize) -> usize {
        k * (self.n + self.m) + self.n
    }
    pub fn pi(&self) -> usize {
        (self.nn + 1) * (self.n + self.m)
    }
    pub fn ti(&self) -> usize {
        self.pi() + self.np
    }
}

/// The model's residual sparsity and Hessian pattern, in `z = [x | xdot | u | p]`.
pub(crate) struct ModelPatterns {
    /// Residual sparsity `(row, z column)`.
    pub res_sp: Vec<(usize, usize)>,
    /// Hessian pattern of `mu^T f(z)`, as given or derived.
    pub pattern: Vec<(usize, usize)>,
    /// Whether each pattern entry is the first of its kind (repeats get no value when the
    /// Hessian is computed generically).
    pub first: Vec<bool>,
    /// The `z` indices that appear in the pattern (RCM order), and the pairs of 8-chunks of them
    /// that hold pattern entries (evaluated by hyper-dual passes in the generic case).
    pub active: Vec<usize>,
    pub pairs: Vec<(usize, usize)>,
    /// Blocks of the model Hessian (z indices) and, per pattern entry, `(block, i, j)`.
    pub blocks: Vec<Vec<usize>>,
    pub entry_block: Vec<(usize, usize, usize)>,
}

/// The model's patterns, validated.
pub(crate) fn model_patterns<M: Dynamics>(
    model: &M,
    n: usize,
    m: usize,
    np: usize,
) -> Result<ModelPatterns, CollocationError> {
    let nz = 2 * n + m + np;
    let res_sp: Vec<(usize, usize)> = match model.sparsity() {
        Some(s) => {
            if let Some(&(r, c)) = s.iter().find(|&&(r, c)| r >= n || c >= nz) {
                return Err(CollocationError::InvalidStructure {
                    field: "Dynamics::sparsity".into(),
                    reason: format!("entry ({r}, {c}) outside {n} x {nz}"),
                });
            }
            s
        }
        None => (0..n).flat_map(|r| (0..nz).map(move |c| (r, c))).collect(),
    };
    // The columns each residual row depends on (distinct sets): the Hessian of `mu^T f` is the
    // sum over rows of dense terms over these sets.
    let row_sets: Vec<Vec<usize>> = {
        let mut by_row = vec![BTreeSet::new(); n];
        for &(r, c) in &res_sp {
            by_row[r].insert(c);
        }
        let distinct: BTreeSet<Vec<usize>> = by_row
            .into_iter()
            .filter(|c| !c.is_empty())
            .map(|c| c.into_iter().collect())
            .collect();
        distinct.into_iter().collect()
    };
    let given = model.hessian_sparsity();
    let derived = given.is_none();
    let pattern: Vec<(usize, usize)> = match given {
        Some(h) => {
            if let Some(&(r, c)) = h.iter().find(|&&(r, c)| r >= nz || c >= nz) {
                return Err(CollocationError::InvalidStructure {
                    field: "Dynamics::hessian_sparsity".into(),
                    reason: format!("entry ({r}, {c}) outside {nz} x {nz}"),
                });
            }
            h.into_iter().map(|(r, c)| (r.max(c), r.min(c))).collect()
        }
        None => {
            let mut set = BTreeSet::new();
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
    let mut seen = HashSet::new();
    let first: Vec<bool> = pattern.iter().map(|e| seen.insert(*e)).collect();
    // Blocks of the convexified Hessian: the model's, else the rows' column sets when the
    // pattern is derived from them (so that the blocks add no entries to the pattern), else one
    // block over every variable of the given pattern.
    let blocks: Vec<Vec<usize>> = match model.hessian_blocks() {
        Some(b) => b,
        None if derived => row_sets,
        None => {
            let set: BTreeSet<usize> = pattern.iter().flat_map(|&(a, b)| [a, b]).collect();
            vec![set.into_iter().collect()]
        }
    };
    for set in &blocks {
        if let Some(&bad) = set.iter().find(|&&v| v >= nz) {
            return Err(CollocationError::InvalidStructure {
                field: "Dynamics::hessian_blocks".into(),
                reason: format!("index {bad} outside z of length {nz}"),
            });
        }
    }
    let mut entry_block = Vec::with_capacity(pattern.len());
    for &(a, b) in &pattern {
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
    let active = cuthill_mckee(nz, &pattern);
    let mut chunk_of = vec![usize::MAX; nz];
    for (q, &a) in active.iter().enumerate() {
        chunk_of[a] = q / CH;
    }
    let pairs: Vec<(usize, usize)> = {
        let set: BTreeSet<(usize, usize)> = pattern
            .iter()
            .map(|&(a, b)| {
                let (ca, cb) = (chunk_of[a], chunk_of[b]);
                (ca.max(cb), ca.min(cb))
            })
            .collect();
        set.into_iter().collect()
    };
    Ok(ModelPatterns {
        res_sp,
        pattern,
        first,
        active,
        pairs,
        blocks,
        entry_block,
    })
}

/// The vertices that appear in the symmetric pattern `entries` (of an `n x n` matrix), in
/// reverse Cuthill-McKee order (Cuthill & McKee 1969; George 1971): breadth-first from a
/// vertex of least degree, neighbours by increasing degree, reversed. Interacting variables end
/// up close together, so that few 8-chunk pairs of the ordered list hold entries.
fn cuthill_mckee(n: usize, entries: &[(usize, usize)]) -> Vec<usize> {
    let mut adj = vec![BTreeSet::new(); n];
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
        let mut queue = VecDeque::from([start]);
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

/// Variable bounds and names; validates the model's and the problem's bounds.
pub(crate) fn variables<M: Dynamics, S: Transcription>(
    ocp: &Ocp<M, S>,
    l: Layout,
) -> Result<(Bounds, Vec<String>), CollocationError> {
    let model = &ocp.model;
    let (n, m, np, nn) = (l.n, l.m, l.np, l.nn);
    let (sb, cb, pb) = problem_bounds(ocp, l);
    sb.validate("state_bounds", n)?;
    cb.validate("control_bounds", m)?;
    pb.validate("parameter_bounds", np)?;
    let state_names = model.state_names();
    check_len("state_names", n, state_names.len())?;
    let control_names = model.control_names();
    check_len("control_names", m, control_names.len())?;
    let par_names = model.parameter_names();
    check_len("parameter_names", np, par_names.len())?;
    let (t_lo, t_hi) = duration_bounds(ocp.duration)?;
    let mut vb = Bounds::unbounded(l.n_vars);
    let mut names = vec![String::new(); l.n_vars];
    for k in 0..=nn {
        for i in 0..n {
            vb.lower[l.xi(k) + i] = sb.lower[i];
            vb.upper[l.xi(k) + i] = sb.upper[i];
            names[l.xi(k) + i] = format!("node {k}: {}", state_names[i]);
        }
        for i in 0..m {
            vb.lower[l.ui(k) + i] = cb.lower[i];
            vb.upper[l.ui(k) + i] = cb.upper[i];
            names[l.ui(k) + i] = format!("node {k}: {}", control_names[i]);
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
            vb.lower[l.xi(*node) + i] = b.lower[i];
            vb.upper[l.xi(*node) + i] = b.upper[i];
        }
    }
    for i in 0..np {
        vb.lower[l.pi() + i] = pb.lower[i];
        vb.upper[l.pi() + i] = pb.upper[i];
        names[l.pi() + i] = format!("parameter {}", par_names[i]);
    }
    vb.lower[l.ti()] = t_lo;
    vb.upper[l.ti()] = t_hi;
    names[l.ti()] = "duration".into();
    Ok((vb, names))
}

/// The problem's state, control and parameter bounds (unbounded where none were given).
fn problem_bounds<M: Dynamics, S: Transcription>(
    ocp: &Ocp<M, S>,
    l: Layout,
) -> (Bounds, Bounds, Bounds) {
    let or = |b: &Option<Bounds>, n: usize| b.clone().unwrap_or_else(|| Bounds::unbounded(n));
    (
        or(&ocp.state_bounds, l.n),
        or(&ocp.control_bounds, l.m),
        or(&ocp.parameter_bounds, l.np),
    )
}

/// `(lower, upper)` of the duration, validated.
pub(crate) fn duration_bounds(d: Duration) -> Result<(f64, f64), CollocationError> {
    let (t_lo, t_hi) = match d {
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
    Ok((t_lo, t_hi))
}

/// Rows, bounds, names and Jacobian entries appended while the elements are built.
pub(crate) struct Rows {
    pub bounds: Bounds,
    pub names: Vec<String>,
    pub jac_structure: Vec<(usize, usize)>,
}

/// The dependencies `d` of a path or cost term, validated against `len` (dense if `None`).
fn deps_or_dense(
    d: Option<Vec<usize>>,
    len: usize,
    what: &str,
) -> Result<Vec<usize>, CollocationError> {
    let d = d.unwrap_or_else(|| (0..len).collect());
    if let Some(&bad) = d.iter().find(|&&i| i >= len) {
        return Err(CollocationError::InvalidStructure {
            field: format!("{what} dependencies"),
            reason: format!("index {bad} outside its inputs of length {len}"),
        });
    }
    Ok(d)
}

/// The dependencies of the path constraints and the running cost on `[x | u | p]`, and the
/// path constraints' bounds, validated once for all nodes.
struct NodeTerms {
    path_deps: Vec<Vec<usize>>,
    /// The dependencies of each running cost.
    running_each: Vec<Vec<usize>>,
    /// The state-rate dependencies of each running cost (indices into `xdot`).
    rates_each: Vec<Vec<usize>>,
    path_bounds: Vec<Bounds>,
}

fn node_terms<M: Dynamics, S: Transcription>(
    ocp: &Ocp<M, S>,
    n_inputs: usize,
    quad_first: f64,
) -> Result<NodeTerms, CollocationError> {
    let mut path_deps = Vec::new();
    for (q, pc) in ocp.path.iter().enumerate() {
        path_deps.push(deps_or_dense(
            pc.deps(),
            n_inputs,
            &format!("path constraint {q}"),
        )?);
    }
    let mut running_each = Vec::new();
    let mut rates_each = Vec::new();
    for (q, (_, c)) in ocp.running.iter().enumerate() {
        let what = format!("running cost {q}");
        running_each.push(deps_or_dense(c.deps(), n_inputs, &what)?);
        let rates = deps_or_dense(
            Some(c.rate_deps()),
            ocp.model.n_states(),
            &format!("{what} rate"),
        )?;
        if !rates.is_empty() && quad_first != 0.0 {
            return Err(CollocationError::InvalidStructure {
                field: format!("{what} rate dependencies"),
                reason: format!(
                    "the {} scheme weights node 0, where no state derivative is defined; \
                     use backward Euler",
                    ocp.scheme.name()
                ),
            });
        }
        rates_each.push(rates);
    }
    let path_bounds: Vec<Bounds> = ocp.path.iter().map(|p| p.bounds()).collect();
    for (q, p) in ocp.path.iter().enumerate() {
        path_bounds[q].validate(&format!("path constraint {q} bounds"), p.n_rows())?;
    }
    Ok(NodeTerms {
        path_deps,
        running_each,
        rates_each,
        path_bounds,
    })
}

/// The local inputs of node element `k`: the global variables, the local offsets of
/// `[x_prev, u_prev, x, u, p]` and the local index of `T`.
fn node_inputs(l: Layout, k: usize, prev_u: bool) -> (Vec<usize>, [usize; 5], usize) {
    let (n, m, np) = (l.n, l.m, l.np);
    let mut vars = Vec::new();
    let mut blk = [usize::MAX; 5];
    if k >= 1 {
        blk[0] = vars.len();
        vars.extend(l.xi(k - 1)..l.xi(k - 1) + n);
        if prev_u {
            blk[1] = vars.len();
            vars.extend(l.ui(k - 1)..l.ui(k - 1) + m);
        }
    }
    blk[2] = vars.len();
    vars.extend(l.xi(k)..l.xi(k) + n);
    blk[3] = vars.len();
    vars.extend(l.ui(k)..l.ui(k) + m);
    blk[4] = vars.len();
    vars.extend(l.pi()..l.pi() + np);
    let t_local = vars.len();
    vars.push(l.ti());
    (vars, blk, t_local)
}

/// Appends a row with bounds `[lower, upper]` and its name; returns its global index.
fn push_row(rows: &mut Rows, lower: f64, upper: f64, name: String) -> usize {
    rows.bounds.lower.push(lower);
    rows.bounds.upper.push(upper);
    rows.names.push(name);
    rows.bounds.lower.len() - 1
}

/// The defect rows of node `k >= 1` and their Jacobian entries `(row, local input, -)`: the
/// model's residual sparsity pushed through the stencil.
fn defect_rows(
    k: usize,
    smap: &StencilMap,
    pat: &ModelPatterns,
    res_names: &[String],
    rows: &mut Rows,
    erows: &mut Vec<usize>,
    jac: &mut Vec<(usize, usize, usize)>,
) {
    let mut entries = BTreeSet::new();
    for &(r, c) in &pat.res_sp {
        let (cols, nc) = smap.columns(c, 1.0, 1.0);
        for &(lc, _) in &cols[..nc] {
            entries.insert((r, lc));
        }
    }
    for (r, lc) in entries {
        jac.push((r, lc, usize::MAX));
    }
    for name in res_names {
        erows.push(push_row(
            rows,
            0.0,
            0.0,
            format!("dynamics node {k}: {name}"),
        ));
    }
}

/// The Hessian pattern of a node's defect through the chain rule (union of the exact pattern
/// and the convexified blocks, so both Hessians share one structure, plus the `T` couplings),
/// and the defect's Jacobian bookkeeping: entries on the current and previous state, and the
/// global nonzeros each residual-sparsity entry scatters into.
#[allow(clippy::type_complexity)]
fn defect_hessian_pattern(
    smap: &StencilMap,
    pat: &ModelPatterns,
    jac: &[(usize, usize, usize)],
    hs: &mut BTreeSet<(usize, usize)>,
) -> (Vec<(usize, usize, bool, usize)>, Vec<[usize; 3]>) {
    let (n, blk, t_local) = (smap.n, smap.blk, smap.t_local);
    let mut scatter = |a: usize, b: usize| {
        let ((ca, na), (cb, nb)) = (smap.columns(a, 1.0, 1.0), smap.columns(b, 1.0, 1.0));
        for &(al, _) in &ca[..na] {
            for &(be, _) in &cb[..nb] {
                hs.insert((al.max(be), al.min(be)));
            }
        }
    };
    for set in &pat.blocks {
        for (i, &a) in set.iter().enumerate() {
            for &b in &set[..=i] {
                scatter(a, b);
            }
        }
    }
    for &(a, b) in &pat.pattern {
        scatter(a, b);
    }
    for i in 0..n {
        hs.insert((t_local, blk[2] + i));
        hs.insert((t_local, blk[0] + i));
    }
    hs.insert((t_local, t_local));
    let mut defect_state_jac = Vec::new();
    for &(r, lc, nzi) in jac {
        if r < n {
            if lc >= blk[2] && lc < blk[2] + n {
                defect_state_jac.push((r, lc - blk[2], false, nzi));
            } else if lc >= blk[0] && lc < blk[0] + n {
                defect_state_jac.push((r, lc - blk[0], true, nzi));
            }
        }
    }
    let index: std::collections::HashMap<(usize, usize), usize> =
        jac.iter().map(|e| ((e.0, e.1), e.2)).collect();
    let mut defect_scatter = Vec::new();
    for &(r, c) in &pat.res_sp {
        let (cols, nc) = smap.columns(c, 1.0, 1.0);
        let mut t = [usize::MAX; 3];
        for (q, &(lc, _)) in cols[..nc].iter().enumerate() {
            t[q] = index.get(&(r, lc)).copied().unwrap_or(usize::MAX);
        }
        defect_scatter.push(t);
    }
    (defect_state_jac, defect_scatter)
}

/// The node elements `k = 0..=N`: local inputs, rows, Jacobian and Hessian patterns; and the
/// validated state-rate dependencies of each running cost (for the evaluator).
pub(crate) fn node_elements<M: Dynamics, S: Transcription>(
    ocp: &Ocp<M, S>,
    l: Layout,
    pat: &ModelPatterns,
    quad: &[f64],
    rows: &mut Rows,
) -> Result<(Vec<Element>, Vec<Vec<usize>>), CollocationError> {
    let (n, m, np, nn) = (l.n, l.m, l.np, l.nn);
    let res_names = ocp.model.residual_names();
    check_len("residual_names", n, res_names.len())?;
    let prev_u = ocp.scheme.uses_previous_control();
    let stencil = ocp.scheme.stencil();
    let terms = node_terms(ocp, n + m + np, quad[0])?;
    let mut elements = Vec::with_capacity(nn + 1);
    for k in 0..=nn {
        let (vars, blk, t_local) = node_inputs(l, k, prev_u);
        let smap = StencilMap {
            stencil,
            blk,
            t_local,
            n,
            m,
        };
        let mut erows = Vec::new();
        let mut jac = Vec::new();
        if k >= 1 {
            defect_rows(k, &smap, pat, &res_names, rows, &mut erows, &mut jac);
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
        let mut local_out = erows.len();
        for (q, p) in ocp.path.iter().enumerate() {
            let names = p.row_names();
            let bounds = &terms.path_bounds[q];
            for r in 0..p.n_rows() {
                for &d in &terms.path_deps[q] {
                    jac.push((local_out, to_local(d), usize::MAX));
                }
                let name = names
                    .get(r)
                    .cloned()
                    .unwrap_or_else(|| format!("path[{r}]"));
                let row = push_row(
                    rows,
                    bounds.lower[r],
                    bounds.upper[r],
                    format!("path node {k}: {name}"),
                );
                erows.push(row);
                local_out += 1;
            }
        }
        let jac_start = rows.jac_structure.len();
        for e in jac.iter_mut() {
            e.2 = rows.jac_structure.len();
            rows.jac_structure.push((erows[e.0], vars[e.1]));
        }
        let jac_range = (jac_start, rows.jac_structure.len());
        // Hessian structure: the defect through the chain rule, then the node part.
        let mut node_blocks: Vec<(NodeTerm, Vec<usize>)> = Vec::new();
        if !ocp.path.is_empty() {
            let set: BTreeSet<usize> = terms
                .path_deps
                .iter()
                .flatten()
                .map(|&d| to_local(d))
                .collect();
            node_blocks.push((NodeTerm::Path, set.into_iter().collect()));
        }
        if quad[k] != 0.0 {
            for (q, deps) in terms.running_each.iter().enumerate() {
                let mut set: BTreeSet<usize> = deps.iter().map(|&d| to_local(d)).collect();
                let rates = &terms.rates_each[q];
                // xdot = (x - x_prev) N / T: both states and the duration.
                for &i in rates {
                    set.insert(blk[2] + i);
                    set.insert(blk[0] + i);
                }
                if !ocp.time_averaged || !rates.is_empty() {
                    set.insert(t_local);
                }
                node_blocks.push((NodeTerm::Cost(q), set.into_iter().collect()));
            }
        }
        let node_active: Vec<usize> = node_blocks
            .iter()
            .flat_map(|(_, inputs)| inputs.iter().copied())
            .collect::<BTreeSet<usize>>()
            .into_iter()
            .collect();
        let mut hs = BTreeSet::new();
        let (defect_state_jac, defect_scatter) = if k >= 1 {
            defect_hessian_pattern(&smap, pat, &jac, &mut hs)
        } else {
            (Vec::new(), Vec::new())
        };
        // Dense over the node part's inputs: the convexified Hessian modifies that block as a
        // whole (blocks convexified one by one would be sparser but, measured on the metabolic
        // gait problem, changed the iterations for the worse).
        for &a in &node_active {
            for &b in &node_active {
                if a >= b {
                    hs.insert((a, b));
                }
            }
        }
        let hess: Vec<(usize, usize)> = hs.into_iter().collect();
        let hess_index = hess_index(vars.len(), &hess);
        elements.push(Element {
            vars,
            rows: erows,
            jac,
            jac_range,
            node: Some(k),
            blk,
            t_local,
            hess,
            hess_index,
            node_active,
            node_blocks,
            defect_state_jac,
            defect_scatter,
        });
    }
    Ok((elements, terms.rates_each))
}

/// The index of [`Element::hess_index`] for entries `hess` of an element with `ni` inputs.
fn hess_index(ni: usize, hess: &[(usize, usize)]) -> Vec<u32> {
    let mut idx = vec![u32::MAX; ni * ni];
    for (q, &(a, b)) in hess.iter().enumerate() {
        idx[a * ni + b] = q as u32;
    }
    idx
}

/// Linear endpoint rows `x_N[t] - sign x_0[s] - c1 T = c0`: `(row, [(var, coefficient, nz)])`.
pub(crate) fn linear_rows<M: Dynamics, S: Transcription>(
    ocp: &Ocp<M, S>,
    l: Layout,
    rows: &mut Rows,
) -> Result<Vec<(usize, Vec<(usize, f64, usize)>)>, CollocationError> {
    let n = l.n;
    let state_names = ocp.model.state_names();
    let mut out = Vec::new();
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
            let row = rows.bounds.lower.len();
            let mut coeffs = vec![(l.xi(l.nn) + t, 1.0, 0), (l.xi(0) + s, -sign, 0)];
            if lc.offset_per_duration[q] != 0.0 {
                coeffs.push((l.ti(), -lc.offset_per_duration[q], 0));
            }
            for c in coeffs.iter_mut() {
                c.2 = rows.jac_structure.len();
                rows.jac_structure.push((row, c.0));
            }
            out.push((row, coeffs));
            rows.bounds.lower.push(lc.offset[q]);
            rows.bounds.upper.push(lc.offset[q]);
            rows.names.push(format!("{}: {}", lc.name, state_names[t]));
        }
    }
    Ok(out)
}

/// The endpoint element (general endpoint constraints and costs), if there are any.
pub(crate) fn endpoint_element<M: Dynamics, S: Transcription>(
    ocp: &Ocp<M, S>,
    l: Layout,
    rows: &mut Rows,
) -> Result<Option<Element>, CollocationError> {
    if ocp.endpoint_cons.is_empty() && ocp.endpoint_costs.is_empty() {
        return Ok(None);
    }
    let n = l.n;
    let mut vars: Vec<usize> = (l.xi(0)..l.xi(0) + n).collect();
    vars.extend(l.xi(l.nn)..l.xi(l.nn) + n);
    vars.extend(l.pi()..l.pi() + l.np);
    vars.push(l.ti());
    let ni = vars.len();
    let mut erows = Vec::new();
    let mut jac = Vec::new();
    let mut local_out = 0;
    let mut active = BTreeSet::new();
    for (q, c) in ocp.endpoint_costs.iter().enumerate() {
        active.extend(deps_or_dense(
            c.1.deps(),
            ni,
            &format!("endpoint cost {q}"),
        )?);
    }
    for (q, c) in ocp.endpoint_cons.iter().enumerate() {
        let b = c.bounds();
        b.validate(&format!("endpoint constraint {q} bounds"), c.n_rows())?;
        let names = c.row_names();
        let deps = deps_or_dense(c.deps(), ni, &format!("endpoint constraint {q}"))?;
        active.extend(deps.iter().copied());
        for r in 0..c.n_rows() {
            for &lc in &deps {
                jac.push((local_out, lc, 0));
            }
            erows.push(rows.bounds.lower.len());
            rows.bounds.lower.push(b.lower[r]);
            rows.bounds.upper.push(b.upper[r]);
            rows.names.push(format!(
                "endpoint: {}",
                names
                    .get(r)
                    .cloned()
                    .unwrap_or_else(|| format!("endpoint[{r}]"))
            ));
            local_out += 1;
        }
    }
    let jac_start = rows.jac_structure.len();
    for e in jac.iter_mut() {
        e.2 = rows.jac_structure.len();
        rows.jac_structure.push((erows[e.0], vars[e.1]));
    }
    let jac_range = (jac_start, rows.jac_structure.len());
    let node_active: Vec<usize> = active.into_iter().collect();
    let hess: Vec<(usize, usize)> = node_active
        .iter()
        .enumerate()
        .flat_map(|(i, &a)| node_active[..=i].iter().map(move |&b| (a, b)))
        .collect();
    let hess_index = hess_index(ni, &hess);
    Ok(Some(Element {
        vars,
        rows: erows,
        jac,
        jac_range,
        node: None,
        blk: [usize::MAX; 5],
        t_local: ni - 1,
        hess,
        hess_index,
        node_blocks: vec![(NodeTerm::All, node_active.clone())],
        node_active,
        defect_state_jac: Vec::new(),
        defect_scatter: Vec::new(),
    }))
}

/// The starting point: the guess (interpolated to the mesh), or the middle of the bounds.
pub(crate) fn initial_point<M: Dynamics, S: Transcription>(
    ocp: &Ocp<M, S>,
    l: Layout,
) -> Result<Vec<f64>, CollocationError> {
    let (n, m, np, nn) = (l.n, l.m, l.np, l.nn);
    let (t_lo, t_hi) = duration_bounds(ocp.duration)?;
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
            let (sb, cb, pb) = problem_bounds(ocp, l);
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
    let mut x0 = vec![0.0; l.n_vars];
    for k in 0..=nn {
        x0[l.xi(k)..l.xi(k) + n].copy_from_slice(&guess.states[k]);
        x0[l.ui(k)..l.ui(k) + m].copy_from_slice(&guess.controls[k]);
    }
    x0[l.pi()..l.pi() + np].copy_from_slice(&guess.parameters);
    x0[l.ti()] = guess.duration.clamp(t_lo, t_hi);
    Ok(x0)
}
