//! Cost of one node's model evaluations: the residual in f64, its structured Jacobian
//! (`Dynamics::residual_jacobian`) against a dense dual-number Jacobian, and the structured
//! Lagrangian Hessian (`Dynamics::lagrangian_hessian`), at a node of the built-in guess.
//!
//! Run: `cargo run --release -p gaitpred --example bench_model`
use collocation::Dynamics;
use gaitpred::model::paper_model;
use gaitpred::predict::{builtin_guess, PredictOptions};
use num_dual::DualSVec64;
use std::time::Instant;

fn time(label: &str, reps: usize, mut f: impl FnMut()) -> f64 {
    let t = Instant::now();
    for _ in 0..reps {
        f();
    }
    let us = 1e6 * t.elapsed().as_secs_f64() / reps as f64;
    println!("{label:<58} {us:9.2} us");
    us
}

fn main() {
    let model = paper_model(9.81).unwrap();
    let opts = PredictOptions {
        gravity_m_s2: 9.81,
        nodes: 24,
        ..PredictOptions::default()
    };
    let g = builtin_guess(&model, &opts).unwrap();
    let (n_states, n_muscles) = (model.n_states(), model.n_muscles());
    let x = g.states[3].clone();
    let xd: Vec<f64> = g.states[4]
        .iter()
        .zip(&g.states[3])
        .map(|(a, b)| (a - b) / 0.05)
        .collect();
    let u = g.controls[3].clone();
    let mut out = vec![0.0; n_states];
    time("residual, f64", 20000, || {
        Dynamics::residual(&model, &x, &xd, &u, &[], &mut out)
    });
    let nz = 2 * n_states + n_muscles;
    type D8 = DualSVec64<8>;
    let mut o8 = vec![D8::from(0.0); n_states];
    let z: Vec<f64> = x.iter().chain(&xd).chain(&u).copied().collect();
    time("Jacobian, dense (15 passes of 8 directions)", 500, || {
        for c0 in (0..nz).step_by(8) {
            let zz: Vec<D8> = (0..nz)
                .map(|k| {
                    let d = D8::from(z[k]);
                    if k >= c0 && k < c0 + 8 {
                        d.derivative(k - c0)
                    } else {
                        d
                    }
                })
                .collect();
            Dynamics::residual(
                &model,
                &zz[..n_states],
                &zz[n_states..2 * n_states],
                &zz[2 * n_states..],
                &[],
                &mut o8,
            );
        }
    });
    let mut jv = vec![0.0; model.sparsity().unwrap().len()];
    time("Jacobian, structured (residual_jacobian)", 2000, || {
        model.residual_jacobian(&x, &xd, &u, &[], &mut jv);
    });
    let mu: Vec<f64> = (0..n_states).map(|i| 1.0 + 0.01 * i as f64).collect();
    let mut hv = vec![0.0; model.hessian_sparsity().unwrap().len()];
    time(
        "Hessian of mu^T f, structured (lagrangian_hessian)",
        500,
        || {
            model.lagrangian_hessian(&x, &xd, &u, &[], &mu, &mut hv);
        },
    );
    // The same with the body lifted 0.5 m: no contact point on the ground (the structured
    // Hessian skips feet whose points are all off the ground).
    let mut lifted = x.clone();
    lifted[1] += 0.5;
    time(
        "Hessian of mu^T f, structured, both feet off the ground",
        500,
        || {
            model.lagrangian_hessian(&lifted, &xd, &u, &[], &mu, &mut hv);
        },
    );
}
