//! Gait-size benchmark: a chain of 25 coupled pendulums (50 states, 16 controls) over 100
//! backward-Euler intervals with free duration (about 6,600 variables, 5,000 equality rows).
//!
//! Run: `cargo run --release -p collocation --example bench_chain [exact|bfgs]`
#![allow(clippy::needless_range_loop)]
use collocation::*;
use num_dual::DualNum;
use std::time::Instant;

const NM: usize = 25; // masses
const NU: usize = 16; // controls

struct Chain;
impl Dynamics for Chain {
    fn n_states(&self) -> usize {
        2 * NM
    }
    fn n_controls(&self) -> usize {
        NU
    }
    fn state_names(&self) -> Vec<String> {
        (0..NM)
            .map(|i| format!("angle {i}"))
            .chain((0..NM).map(|i| format!("velocity {i}")))
            .collect()
    }
    fn control_names(&self) -> Vec<String> {
        (0..NU).map(|i| format!("torque {i}")).collect()
    }
    fn residual<D: DualNum<Primitive = f64> + Copy>(
        &self,
        x: &[D],
        xd: &[D],
        u: &[D],
        _p: &[D],
        out: &mut [D],
    ) {
        let k = 40.0; // coupling stiffness (stiff system)
        for i in 0..NM {
            out[i] = xd[i] - x[NM + i];
            let left = if i > 0 { x[i - 1] } else { D::from(0.0) };
            let right = if i + 1 < NM { x[i + 1] } else { x[i] };
            let mut acc = -(x[i] * 2.0 - left - right) * k - x[NM + i] * 0.5 - x[i].sin() * 9.81;
            let j = i * NU / NM;
            if j * NM / NU == i || (i * NU) % NM < NU {
                acc += u[j];
            }
            out[NM + i] = xd[NM + i] - acc;
        }
    }
    fn sparsity(&self) -> Option<Vec<(usize, usize)>> {
        let n = 2 * NM;
        let mut s = Vec::new();
        for i in 0..NM {
            s.push((i, n + i));
            s.push((i, NM + i));
            let r = NM + i;
            s.push((r, n + NM + i));
            if i > 0 {
                s.push((r, i - 1));
            }
            s.push((r, i));
            if i + 1 < NM {
                s.push((r, i + 1));
            }
            s.push((r, NM + i));
            s.push((r, 2 * n + i * NU / NM));
        }
        Some(s)
    }
}
struct Effort;
impl RunningCost for Effort {
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, _x: &[D], u: &[D], _p: &[D]) -> D {
        u.iter().map(|v| *v * *v).sum()
    }
    fn dependencies(&self) -> Option<Vec<usize>> {
        Some((2 * NM..2 * NM + NU).collect())
    }
}

fn main() {
    let mode = std::env::args().nth(1).unwrap_or_else(|| "exact".into());
    let hessian = if mode == "bfgs" {
        HessianMode::PartitionedBfgs
    } else {
        HessianMode::Exact
    };
    let n = 100;
    let target: Vec<f64> = (0..2 * NM)
        .map(|i| if i < NM { 0.5 } else { 0.0 })
        .collect();
    let mut states = Bounds::uniform(2 * NM, -3.0, 3.0);
    for i in NM..2 * NM {
        states.lower[i] = -50.0;
        states.upper[i] = 50.0;
    }
    let ocp = Ocp::new(Chain, BackwardEuler, n)
        .with_state_bounds(states)
        .with_control_bounds(Bounds::uniform(NU, -20.0, 20.0))
        .with_duration(Duration::Free {
            lower: 0.5,
            upper: 2.0,
        })
        .add_running_cost(1e-2, Effort)
        .with_time_averaged_running_cost(true)
        .with_node_state(0, &vec![0.0; 2 * NM])
        .with_node_state(n, &target);
    let nlp = ocp.transcribe().unwrap();
    println!(
        "variables {}, constraints {}, jacobian nnz {}",
        nlp.n_variables(),
        nlp.n_constraints(),
        nlp.jacobian_structure().len()
    );
    // Cost of one evaluation of each kind, for the split.
    let x0 = nlp.initial_point();
    let t = Instant::now();
    let mut c = vec![0.0; nlp.n_constraints()];
    nlp.constraints(&x0, &mut c);
    let t_con = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let mut jv = vec![0.0; nlp.jacobian_structure().len()];
    nlp.jacobian_values(&x0, &mut jv);
    let t_jac = t.elapsed().as_secs_f64();
    let lam = vec![0.1; nlp.n_constraints()];
    let hs = nlp.hessian_structure().unwrap();
    let mut hv = vec![0.0; hs.len()];
    let t = Instant::now();
    nlp.hessian_values(&x0, 1.0, &lam, &mut hv);
    let t_hess = t.elapsed().as_secs_f64();
    println!(
        "one evaluation: constraints {:.2} ms, jacobian+gradient {:.2} ms, exact hessian {:.1} ms",
        t_con * 1e3,
        t_jac * 1e3,
        t_hess * 1e3
    );
    let solver = InteriorPoint::new(IpmSettings {
        hessian,
        max_iter: 500,
        print: std::env::var("IPM_PRINT").is_ok(),
        ..Default::default()
    })
    .unwrap();
    let t = Instant::now();
    let sol = solver.solve(&nlp, &mut NoObserver).unwrap();
    let total = t.elapsed().as_secs_f64();
    let tm = &sol.timings;
    let it = sol.iterations.max(1) as f64;
    println!(
        "hessian {mode}: status {:?}, iterations {}, objective {:.6}, T = {:.4}",
        sol.status,
        sol.iterations,
        sol.objective,
        sol.x[nlp.duration_index()]
    );
    println!(
        "KKT dim {}, nnz(lower) {}, nnz(L) {}",
        tm.kkt_dim, tm.kkt_nnz, tm.factor_nnz
    );
    println!(
        "total {:.2} s; per iteration {:.1} ms = evaluation {:.1} + assembly {:.1} + factorisation {:.1} ({} factorisations in {} rounds, {:.1} ms per round) + solve {:.1} ms",
        total, total / it * 1e3, tm.evaluation_s / it * 1e3, tm.kkt_assembly_s / it * 1e3, tm.factorization_s / it * 1e3,
        tm.n_factorizations, tm.n_factorization_rounds, tm.factorization_s / tm.n_factorization_rounds.max(1) as f64 * 1e3, tm.solve_s / it * 1e3
    );
    println!(
        "per-iteration time / one round of factorisations = {:.2}",
        (total / it) / (tm.factorization_s / tm.n_factorization_rounds.max(1) as f64)
    );
}
