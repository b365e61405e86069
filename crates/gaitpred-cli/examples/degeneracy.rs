//! Experiment (docs/collocation.md, known limitations): does a tiny linear excitation cost
//! `eps * sum u` (strict complementarity at the bound u = 0) restore fast convergence?
//! 24 nodes, Earth, 1.1 m/s, built-in guess; `EXACT=1` for the exact Hessian instead of the
//! convexified one.
//!
//! `EXACT=1 cargo run --release -p gaitpred-cli --example degeneracy [eps]`
use collocation::{NoObserver, RunningCost};
use gaitpred::model::{paper_model, N_MUSCLES};
use gaitpred::predict::{build_ocp, solver, PredictOptions};
use num_dual::DualNum;

struct Linear(f64);
impl RunningCost for Linear {
    fn eval<D: DualNum<Primitive = f64> + Copy>(&self, _x: &[D], u: &[D], _p: &[D]) -> D {
        u.iter().fold(D::from(0.0), |s, v| s + *v) * self.0
    }
    fn dependencies(&self) -> Option<Vec<usize>> {
        Some((50..50 + N_MUSCLES).collect())
    }
}

fn main() {
    let eps: f64 = std::env::args().nth(1).map_or(0.0, |s| s.parse().unwrap());
    let model = paper_model(9.81).unwrap();
    let opts = PredictOptions {
        nodes: 24,
        gravity_m_s2: 9.81,
        convexify: std::env::var("EXACT").is_err(),
        ..PredictOptions::default()
    };
    let mut ocp = build_ocp(&model, &opts, None).unwrap();
    if eps > 0.0 {
        ocp = ocp.add_running_cost(opts.objective_scale * eps, Linear(1.0));
    }
    let sol = ocp.solve(&solver(&opts).unwrap(), &mut NoObserver).unwrap();
    let h = &sol.nlp.history;
    println!(
        "eps {eps}: {:?}, {} iterations, objective {:.6e}",
        sol.status,
        sol.nlp.iterations,
        sol.objective / opts.objective_scale
    );
    for r in h.iter().rev().take(5).rev() {
        println!(
            "  {} inf_du {:.2e} mu {:.1e}",
            r.iteration, r.dual_infeasibility, r.mu
        );
    }
}
