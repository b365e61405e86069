//! Solver experiments on the gait prediction (not part of the product): settings from
//! environment variables, one line per iteration.
use collocation::{InteriorPoint, IpmSettings, NoObserver, Ocp};
use gaitpred::model::paper_model;
use gaitpred::predict::{build_ocp, PredictOptions};

fn env<T: std::str::FromStr>(k: &str, d: T) -> T {
    std::env::var(k)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(d)
}

fn main() {
    let g = match std::env::var("G").as_deref() {
        Ok("moon") => 1.62,
        _ => 9.81,
    };
    let model = paper_model(g).unwrap();
    let nodes: usize = env("NODES", 100);
    let coarse: usize = env("COARSE", 24);
    let opts = PredictOptions {
        gravity_m_s2: g,
        nodes,
        coarse_nodes: coarse,
        min_excitation: env("UMIN", 0.0),
        mu_init: env("MU0", 0.01),
        guess_seed: std::env::var("SEED").ok().and_then(|v| v.parse().ok()),
        ..PredictOptions::default()
    };
    let settings = |o: &PredictOptions| IpmSettings {
        tol: env("TOL", 1e-3),
        constr_viol_tol: env("CTOL", 1e-3),
        acceptable_tol: 10.0 * env("TOL", 1e-3),
        acceptable_constr_viol_tol: 10.0 * env("CTOL", 1e-3),
        max_iter: env("MAXIT", 3000),
        mu_init: env("MU0", 0.01),
        print: env("PRINT", 1) == 1,
        hessian: match if o.nodes == nodes {
            env("HESS", 0)
        } else {
            env("HESS_C", env("HESS", 0))
        } {
            1 => collocation::HessianMode::ExactConvexifiedFallback,
            2 => collocation::HessianMode::Convexified,
            _ => collocation::HessianMode::Exact,
        },
        bound_push: env("PUSH", 1e-2),
        convexify_above_delta_w: env("DWCVX", 1.0),
        variable_scaling: env("VSCALE", 0) == 1,
        bound_frac: env("PUSH", 1e-2),
        ..IpmSettings::default()
    };
    let t0 = std::time::Instant::now();
    let mut guess = None;
    if coarse > 0 && coarse < nodes {
        let o = PredictOptions {
            nodes: coarse,
            min_excitation: env("UMIN_C", opts.min_excitation),
            ..opts.clone()
        };
        let ocp: Ocp<_, _> = build_ocp(&model, &o, None)
            .unwrap()
            .with_threads(env("THREADS", 2));
        let s = InteriorPoint::new(settings(&o)).unwrap();
        let sol = ocp.solve(&s, &mut NoObserver).unwrap();
        println!(
            "coarse {coarse}: {:?} {} it, {:.1} s, J = {:.6e}",
            sol.status,
            sol.nlp.iterations,
            sol.nlp.timings.total_s,
            sol.objective / opts.objective_scale
        );
        guess = Some(sol.to_guess());
    }
    let ocp = build_ocp(&model, &opts, guess)
        .unwrap()
        .with_threads(env("THREADS", 2));
    let s = InteriorPoint::new(settings(&opts)).unwrap();
    let sol = ocp.solve(&s, &mut NoObserver).unwrap();
    let tm = &sol.nlp.timings;
    let it = sol.nlp.iterations.max(1) as f64;
    eprintln!(
        "fine stage per iteration: eval {:.1} ms, assembly {:.1}, factorisation {:.1} ({:.2} per iteration, {:.1} ms each), solves {:.1}",
        1e3 * tm.evaluation_s / it,
        1e3 * tm.kkt_assembly_s / it,
        1e3 * tm.factorization_s / it,
        tm.n_factorizations as f64 / it,
        1e3 * tm.factorization_s / tm.n_factorizations.max(1) as f64,
        1e3 * tm.solve_s / it
    );
    println!(
        "fine {nodes}: {:?} {} it, {:.1} s, J = {:.6e}, T = {:.4} s; total {:.1} s",
        sol.status,
        sol.nlp.iterations,
        sol.nlp.timings.total_s,
        sol.objective / opts.objective_scale,
        2.0 * sol.duration,
        t0.elapsed().as_secs_f64()
    );
}
