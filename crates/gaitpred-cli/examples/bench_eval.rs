//! Cost of one gait residual evaluation in f64, first-order (8 directions) and second-order
//! (8 x 8) dual numbers. Run: `cargo run --release -p gaitpred-cli --example bench_eval`
use gaitpred::model::{paper_model, N_MUSCLES, N_STATES};
use lowlimb_dyn::Skeleton;
use num_dual::{DualNum, DualSVec64, HyperDualSVec64};
use std::time::Instant;

fn time<D: DualNum<Primitive = f64> + Copy>(
    label: &str,
    m: &gaitpred::model::GaitModel,
    x: &[f64],
    xd: &[f64],
    u: &[f64],
) {
    let x: Vec<D> = x.iter().map(|&v| D::from(v)).collect();
    let xd: Vec<D> = xd.iter().map(|&v| D::from(v)).collect();
    let u: Vec<D> = u.iter().map(|&v| D::from(v)).collect();
    let mut out = vec![D::from(0.0); N_STATES];
    let n = 2000;
    let t = Instant::now();
    for _ in 0..n {
        m.residual(&x, &xd, &u, &mut out);
    }
    println!(
        "{label}: {:.2} us per residual",
        t.elapsed().as_secs_f64() / n as f64 * 1e6
    );
}

fn main() {
    let m = paper_model(9.81).unwrap();
    let q = m.skeleton.standing_pose();
    let mut x = vec![0.0; N_STATES];
    x[..9].copy_from_slice(&q);
    for i in 0..N_MUSCLES {
        x[18 + i] = 1.0;
        x[34 + i] = 0.1;
    }
    let xd = vec![0.01; N_STATES];
    let u = vec![0.1; N_MUSCLES];
    let _ = m.skeleton.n_dof();
    time::<f64>("f64", &m, &x, &xd, &u);
    time::<DualSVec64<8>>("dual 8", &m, &x, &xd, &u);
    time::<HyperDualSVec64<8, 8>>("hyperdual 8x8", &m, &x, &xd, &u);
    // seeded: q[0..8] in both directions
    type H = HyperDualSVec64<8, 8>;
    let mut xs: Vec<H> = x.iter().map(|&v| H::from(v)).collect();
    for i in 0..8 {
        xs[i] = xs[i].derivative1(i).derivative2(i);
    }
    let xds: Vec<H> = xd.iter().map(|&v| H::from(v)).collect();
    let us: Vec<H> = u.iter().map(|&v| H::from(v)).collect();
    let mut out = vec![H::from(0.0); N_STATES];
    let t = Instant::now();
    for _ in 0..500 {
        m.residual(&xs, &xds, &us, &mut out);
    }
    println!(
        "hyperdual seeded q: {:.2} us",
        t.elapsed().as_secs_f64() / 500.0 * 1e6
    );
    let mut xs: Vec<H> = x.iter().map(|&v| H::from(v)).collect();
    for i in 0..8 {
        xs[18 + i] = xs[18 + i].derivative1(i).derivative2(i);
    }
    let t = Instant::now();
    for _ in 0..500 {
        m.residual(&xs, &xds, &us, &mut out);
    }
    println!(
        "hyperdual seeded lce: {:.2} us",
        t.elapsed().as_secs_f64() / 500.0 * 1e6
    );
    type G = DualSVec64<8>;
    let mut xs: Vec<G> = x.iter().map(|&v| G::from(v)).collect();
    for i in 0..8 {
        xs[i] = xs[i].derivative(i);
    }
    let xds: Vec<G> = xd.iter().map(|&v| G::from(v)).collect();
    let us: Vec<G> = u.iter().map(|&v| G::from(v)).collect();
    let mut out = vec![G::from(0.0); N_STATES];
    let t = Instant::now();
    for _ in 0..500 {
        m.residual(&xs, &xds, &us, &mut out);
    }
    println!(
        "dual seeded q: {:.2} us",
        t.elapsed().as_secs_f64() / 500.0 * 1e6
    );
}
