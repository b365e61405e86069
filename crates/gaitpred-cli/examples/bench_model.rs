//! Cost of one node's model evaluations (f64 residual, Jacobian passes, Hessian passes).
//! `cargo run --release -p gaitpred-cli --example bench_model`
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
    println!("{label:<48} {us:9.2} us");
    us
}

fn main() {
    let model = paper_model(9.81).unwrap();
    let opts = PredictOptions {
        gravity_m_s2: 9.81,
        nodes: 24,
        ..PredictOptions::default()
    };
    let g = builtin_guess(&model, &opts);
    let x = g.states[3].clone();
    let xd: Vec<f64> = g.states[4]
        .iter()
        .zip(&g.states[3])
        .map(|(a, b)| (a - b) / 0.05)
        .collect();
    let u = g.controls[3].clone();
    let mut out = vec![0.0; 50];
    time("f64 residual", 20000, || {
        Dynamics::residual(&model, &x, &xd, &u, &[], &mut out)
    });
    type D8 = DualSVec64<8>;
    let mut o8 = vec![D8::from(0.0); 50];
    time("DualSVec64<8> residual (one pass)", 5000, || {
        let xs: Vec<D8> = x
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                let d = D8::from(v);
                if i < 8 {
                    d.derivative(i)
                } else {
                    d
                }
            })
            .collect();
        let xds: Vec<D8> = xd.iter().map(|&v| D8::from(v)).collect();
        let us: Vec<D8> = u.iter().map(|&v| D8::from(v)).collect();
        Dynamics::residual(&model, &xs, &xds, &us, &[], &mut o8)
    });
    let mu: Vec<f64> = (0..50).map(|i| 1.0 + 0.01 * i as f64).collect();
    let n = model.hessian_sparsity().unwrap().len();
    let mut hv = vec![0.0; n];
    parts();
    time("lagrangian_hessian (all passes)", 500, || {
        model.lagrangian_hessian(&x, &xd, &u, &[], &mu, &mut hv);
    });
}

#[allow(dead_code)]
fn parts() {
    use lowlimb_dyn::Skeleton;
    use num_dual::HyperDualSVec64;
    type H9 = HyperDualSVec64<9, 9>;
    let model = paper_model(9.81).unwrap();
    let opts = PredictOptions {
        gravity_m_s2: 9.81,
        nodes: 24,
        ..PredictOptions::default()
    };
    let g = builtin_guess(&model, &opts);
    let x = g.states[3].clone();
    let q: Vec<H9> = (0..9)
        .map(|i| H9::from(x[i]).derivative1(i).derivative2(i))
        .collect();
    let v: Vec<H9> = (0..9).map(|i| H9::from(x[9 + i])).collect();
    let vd: Vec<H9> = (0..9).map(|_| H9::from(0.1)).collect();
    time("HD9 body_states", 2000, || {
        let _ = model.skeleton.body_states(&q, &v);
    });
    let st = model.skeleton.body_states(&q, &v);
    let app = vec![H9::from(0.0); 9];
    let mut out = vec![H9::from(0.0); 9];
    time("HD9 dynamics_residual_with_states", 2000, || {
        model
            .skeleton
            .dynamics_residual_with_states(&st, &q, &v, &vd, &app, &mut out)
    });
    let mut o2 = vec![H9::from(0.0); 9];
    time(
        "HD9 contact generalised forces (incl. states)",
        2000,
        || model.add_contact_generalised_forces(&q, &v, &mut o2),
    );
    let qf: Vec<f64> = x[..9].to_vec();
    let vf: Vec<f64> = x[9..18].to_vec();
    time("f64 body_states", 20000, || {
        let _ = model.skeleton.body_states(&qf, &vf);
    });
    let mut o3 = vec![0.0; 9];
    time(
        "f64 contact generalised forces (incl. states)",
        20000,
        || model.add_contact_generalised_forces(&qf, &vf, &mut o3),
    );
}
