//! Benchmark of the default prediction (100 nodes, 1.1 m/s; lunar gravity unless an argument
//! names another: `earth`, `moon`, `mars` or m/s^2): iterations, total time and the split
//! between model evaluation, derivatives and linear algebra, per solve stage, of one start
//! from the built-in guess; then the default run of `gaitpred predict` (its
//! `DEFAULT_STARTS` starts solved at once, the best kept): wall time and every start's outcome.
//!
//! Run: `cargo run --release -p gaitpred --example bench_predict [gravity] [nodes] [realistic]`
//! (`realistic`: the `--preset realistic` objective, the metabolic cost of transport solved from
//! the paper's optimum; the split is then that of the metabolic solve). Any argument `paired`
//! orders the KKT matrix by `KktOrdering::PairedAmd` instead of plain AMD.
use collocation::{Nlp, NoObserver};
use gaitpred::model::paper_model;
use gaitpred::predict::{
    build_ocp, solve_half_cycle, solve_multistart, PredictOptions, DEFAULT_STARTS,
};
use std::time::Instant;

fn main() {
    let g = match std::env::args().nth(1).as_deref() {
        None | Some("moon") => lowlimb_dyn::MOON_GRAVITY,
        Some("earth") => lowlimb_dyn::EARTH_GRAVITY,
        Some("mars") => lowlimb_dyn::MARS_GRAVITY,
        Some(s) => s.parse().expect("gravity: earth, moon, mars or a number"),
    };
    let paired = std::env::args().any(|a| a == "paired");
    let nodes: usize = std::env::args()
        .nth(2)
        .filter(|a| a != "paired")
        .map_or(100, |s| s.parse().expect("nodes"));
    let model = paper_model(g).expect("model");
    let realistic = std::env::args().nth(3).as_deref() == Some("realistic");
    let opts = PredictOptions {
        gravity_m_s2: g,
        nodes,
        max_iterations: 3000,
        goals: if realistic {
            gaitpred::predict::realistic_goals()
        } else {
            Vec::new()
        },
        paper_first: realistic,
        kkt_ordering: if paired {
            collocation::KktOrdering::PairedAmd
        } else {
            collocation::KktOrdering::Amd
        },
        max_vertical_grf_bw: realistic.then_some(gaitpred::predict::REALISTIC_MAX_VERTICAL_GRF_BW),
        ..PredictOptions::default()
    };
    let t = Instant::now();
    let half = solve_half_cycle(&model, &opts, None, &mut NoObserver).expect("problem");
    let wall = t.elapsed().as_secs_f64();
    println!(
        "prediction: g = {g} m/s^2, 1.1 m/s, {nodes} nodes (half cycle {} intervals)",
        nodes / 2
    );
    println!(
        "status {:?}, objective {:.6e}, cycle {:.3} s, wall time {wall:.1} s",
        half.solution.status,
        half.solution.objective,
        2.0 * half.solution.duration
    );
    for s in &half.stages {
        println!(
            "  stage {:>3} nodes: {:<10} {:>5} iterations {:>7.1} s",
            s.nodes, s.status, s.iterations, s.time_s
        );
    }
    let tm = &half.solution.nlp.timings;
    let it = half.solution.nlp.iterations.max(1) as f64;
    println!(
        "final stage: {} iterations, {:.1} s = {:.1} ms/iteration: evaluation {:.1} + KKT assembly {:.1} + factorisation {:.1} ({} factorisations in {} rounds, {:.2} ms per round) + solves {:.1} ms",
        half.solution.nlp.iterations,
        tm.total_s,
        1e3 * tm.total_s / it,
        1e3 * tm.evaluation_s / it,
        1e3 * tm.kkt_assembly_s / it,
        1e3 * tm.factorization_s / it,
        tm.n_factorizations,
        tm.n_factorization_rounds,
        1e3 * tm.factorization_s / tm.n_factorization_rounds.max(1) as f64,
        1e3 * tm.solve_s / it
    );
    println!(
        "  evaluation per iteration: Hessian {:.1} + gradient and Jacobian {:.1} + functions (line search) {:.1} ms",
        1e3 * tm.hessian_s / it,
        1e3 * tm.jacobian_s / it,
        1e3 * (tm.evaluation_s - tm.hessian_s - tm.jacobian_s) / it
    );
    println!(
        "KKT dimension {}, nonzeros {} (lower), factor {}",
        tm.kkt_dim, tm.kkt_nnz, tm.factor_nnz
    );
    // Split of one evaluation at the solution.
    let ocp = build_ocp(&model, &opts, Some(half.solution.to_guess())).expect("problem");
    let nlp = ocp.transcribe().expect("transcription");
    let x = half.solution.nlp.x.clone();
    let reps = 20;
    let time = |f: &mut dyn FnMut()| {
        let t = Instant::now();
        for _ in 0..reps {
            f();
        }
        1e3 * t.elapsed().as_secs_f64() / reps as f64
    };
    let mut c = vec![0.0; nlp.n_constraints()];
    let t_c = time(&mut || nlp.constraints(&x, &mut c));
    let mut jv = vec![0.0; nlp.jacobian_structure().len()];
    let mut xs = x.clone();
    let mut bump = 0.0;
    // perturb so that the derivative cache is not hit
    let t_j = time(&mut || {
        bump += 1e-12;
        xs[0] = x[0] + bump;
        nlp.jacobian_values(&xs, &mut jv)
    });
    let lam = half.solution.nlp.lambda.clone();
    let mut hv = vec![0.0; nlp.hessian_structure().map_or(0, |h| h.len())];
    let t_h = time(&mut || {
        bump += 1e-12;
        xs[0] = x[0] + bump;
        nlp.hessian_values(&xs, 1.0, &lam, &mut hv)
    });
    println!(
        "one evaluation at the solution: constraints {t_c:.2} ms, Jacobian + gradient {t_j:.2} ms, Hessian (exact, with its Jacobian) {t_h:.2} ms"
    );
    // The same Hessian on one thread: the parallel evaluation's gain.
    let ocp1 = build_ocp(&model, &opts, Some(half.solution.to_guess()))
        .expect("problem")
        .with_threads(1);
    let nlp1 = ocp1.transcribe().expect("transcription");
    let t_h1 = time(&mut || {
        bump += 1e-12;
        xs[0] = x[0] + bump;
        nlp1.hessian_values(&xs, 1.0, &lam, &mut hv)
    });
    println!("the same Hessian on one thread: {t_h1:.2} ms");
    // The default run: DEFAULT_STARTS starts at once.
    let t = Instant::now();
    let (best, starts) =
        solve_multistart(&model, &opts, DEFAULT_STARTS, &mut NoObserver).expect("problem");
    println!(
        "default run ({DEFAULT_STARTS} starts at once): {:?}, objective {:.6e}, cycle {:.3} s, wall time {:.1} s",
        best.solution.status,
        best.solution.objective,
        2.0 * best.solution.duration,
        t.elapsed().as_secs_f64()
    );
    for r in &starts {
        println!(
            "  start {:<9} {:<10} {:>5} iterations, objective {:.6e}",
            r.seed.map_or("built-in".into(), |s| format!("seed {s}")),
            r.status,
            r.iterations,
            r.objective
        );
    }
}
