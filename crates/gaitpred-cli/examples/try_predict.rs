//! Development driver: `cargo run --release -p gaitpred-cli --example try_predict NODES GRAVITY SPEED`
use gaitpred::model::paper_model;
use gaitpred::predict::*;
use std::time::Instant;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    let nodes: usize = a.get(1).map_or(20, |s| s.parse().unwrap());
    let g: f64 = a.get(2).map_or(9.81, |s| s.parse().unwrap());
    let v: f64 = a.get(3).map_or(1.1, |s| s.parse().unwrap());
    let model = paper_model(g).unwrap();
    let opts = PredictOptions {
        nodes,
        gravity_m_s2: g,
        speed_m_s: v,
        max_iterations: std::env::var("MAXIT").map_or(500, |v| v.parse().unwrap()),
        convexify: std::env::var("NOCVX").is_err(),
        hessian: if std::env::var("BFGS").is_ok() {
            collocation::HessianMode::PartitionedBfgs
        } else {
            collocation::HessianMode::Exact
        },
        ..Default::default()
    };
    let t = Instant::now();
    let r = solve_half_cycle(
        &model,
        &opts,
        None,
        &mut Progress {
            every: 1,
            quiet: false,
        },
    )
    .unwrap();
    let s = &r.solution;
    println!(
        "status {:?} it {} obj {:.5e} T {:.3} time {:.1}s",
        s.status,
        s.nlp.iterations,
        s.objective,
        2.0 * s.duration,
        t.elapsed().as_secs_f64()
    );
    println!("timings {:?}", s.nlp.timings);
    for v in s.worst_violations.iter().take(3) {
        println!("  {} = {:.3e}", v.label, v.value);
    }
}
