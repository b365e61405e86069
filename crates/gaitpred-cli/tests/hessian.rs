//! The gait model's structured Hessian (`Dynamics::lagrangian_hessian`, separate hyper-dual passes
//! over skeleton, muscles and activations) against a dense hyper-dual Hessian of the whole
//! residual: same values, and no second derivative outside the declared pattern.

use collocation::Dynamics;
use gaitpred::model::{paper_model, ACT, LCE, N_MUSCLES, N_STATES, QD};
use num_dual::HyperDualSVec64;

type H = HyperDualSVec64<8, 8>;

/// A deterministic pseudo-random number in [-1, 1].
fn rnd(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

#[test]
fn structured_hessian_equals_dense_hessian_of_the_residual() {
    let model = paper_model(9.81).unwrap();
    let nz = 2 * N_STATES + N_MUSCLES;
    let pattern = model.hessian_sparsity().unwrap();
    let mut seed = 7u64;
    for case in 0..3 {
        // A state with both soles pressed into the ground (so contact forces and their
        // curvature are active), random speeds, fibre lengths, activations and rates.
        let mut z = vec![0.0; nz];
        let q = model.skeleton.standing_pose();
        for j in 0..9 {
            z[j] = q[j] + 0.1 * rnd(&mut seed);
        }
        z[1] = q[1] - 0.01 - 0.005 * case as f64;
        for j in 0..9 {
            z[QD + j] = rnd(&mut seed);
            z[N_STATES + j] = rnd(&mut seed);
            z[N_STATES + QD + j] = 5.0 * rnd(&mut seed);
        }
        for i in 0..N_MUSCLES {
            z[LCE + i] = 1.0 + 0.3 * rnd(&mut seed);
            z[ACT + i] = 0.5 + 0.45 * rnd(&mut seed);
            z[N_STATES + LCE + i] = 2.0 * rnd(&mut seed);
            z[N_STATES + ACT + i] = rnd(&mut seed);
            z[2 * N_STATES + i] = 0.5 + 0.5 * rnd(&mut seed);
        }
        let mu: Vec<f64> = (0..N_STATES).map(|_| rnd(&mut seed)).collect();
        // Structured values, summed into a dense matrix.
        let mut values = vec![0.0; pattern.len()];
        assert!(model.lagrangian_hessian(
            &z[..N_STATES],
            &z[N_STATES..2 * N_STATES],
            &z[2 * N_STATES..],
            &[],
            &mu,
            &mut values
        ));
        let mut structured = vec![0.0; nz * nz];
        let mut in_pattern = vec![false; nz * nz];
        for (&(r, c), v) in pattern.iter().zip(&values) {
            assert!(r >= c, "pattern entry ({r}, {c}) not in the lower triangle");
            structured[r * nz + c] += v;
            in_pattern[r * nz + c] = true;
        }
        // Dense reference: all 8-chunk pairs of the whole residual.
        let mut worst: f64 = 0.0;
        let mut scale: f64 = 0.0;
        for a0 in (0..nz).step_by(8) {
            for b0 in (0..=a0).step_by(8) {
                let zz: Vec<H> = (0..nz)
                    .map(|k| {
                        let mut v = H::from(z[k]);
                        if k >= a0 && k < a0 + 8 {
                            v = v.derivative1(k - a0);
                        }
                        if k >= b0 && k < b0 + 8 {
                            v = v.derivative2(k - b0);
                        }
                        v
                    })
                    .collect();
                let mut out = vec![H::from(0.0); N_STATES];
                model.residual(
                    &zz[..N_STATES],
                    &zz[N_STATES..2 * N_STATES],
                    &zz[2 * N_STATES..],
                    &mut out,
                );
                let s = out
                    .iter()
                    .zip(&mu)
                    .fold(H::from(0.0), |s, (o, &m)| s + *o * m);
                let Some(d) = s.eps1eps2.0.as_ref() else {
                    continue;
                };
                for r in a0..(a0 + 8).min(nz) {
                    for c in b0..(b0 + 8).min(nz) {
                        if c > r {
                            continue;
                        }
                        let dense = d[(r - a0, c - b0)];
                        scale = scale.max(dense.abs());
                        if dense != 0.0 {
                            assert!(
                                in_pattern[r * nz + c],
                                "case {case}: entry ({r}, {c}) = {dense} outside the pattern"
                            );
                        }
                        worst = worst.max((dense - structured[r * nz + c]).abs());
                    }
                }
            }
        }
        assert!(
            scale > 1.0,
            "case {case}: Hessian unexpectedly small ({scale})"
        );
        assert!(
            worst <= 1e-9 * scale,
            "case {case}: largest difference {worst} (scale {scale})"
        );
    }
}

/// The transcribed gait NLP (two half-cycle intervals, free duration, symmetry): its exact
/// Lagrangian Hessian against central differences of the Lagrangian gradient, at a perturbed
/// built-in guess with the feet in contact.
#[test]
fn transcribed_gait_hessian_matches_finite_differences() {
    use collocation::Nlp;
    use gaitpred::predict::{build_ocp, PredictOptions};
    let model = paper_model(9.81).unwrap();
    let opts = PredictOptions {
        nodes: 4,
        gravity_m_s2: 9.81,
        ..PredictOptions::default()
    };
    let ocp = build_ocp(&model, &opts, None).unwrap();
    let nlp = ocp.transcribe().unwrap();
    let nv = nlp.n_variables();
    let nc = nlp.n_constraints();
    let mut seed = 11u64;
    let mut x = nlp.initial_point();
    for v in x.iter_mut() {
        *v += 1e-3 * rnd(&mut seed);
    }
    let lam: Vec<f64> = (0..nc).map(|_| rnd(&mut seed)).collect();
    let sigma = 0.7;
    let js = nlp.jacobian_structure();
    let lag_grad = |x: &[f64]| {
        let mut g = vec![0.0; nv];
        nlp.gradient(x, &mut g);
        g.iter_mut().for_each(|v| *v *= sigma);
        let mut jv = vec![0.0; js.len()];
        nlp.jacobian_values(x, &mut jv);
        for (k, &(r, c)) in js.iter().enumerate() {
            g[c] += jv[k] * lam[r];
        }
        g
    };
    let hs = nlp.hessian_structure().unwrap();
    let mut hv = vec![0.0; hs.len()];
    nlp.hessian_values(&x, sigma, &lam, &mut hv);
    let mut hd = vec![vec![0.0; nv]; nv];
    for (k, &(r, c)) in hs.iter().enumerate() {
        hd[r][c] += hv[k];
        if r != c {
            hd[c][r] += hv[k];
        }
    }
    let mut worst: f64 = 0.0;
    for i in 0..nv {
        let eps = 1e-6 * (1.0 + x[i].abs());
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[i] += eps;
        xm[i] -= eps;
        let (gp, gm) = (lag_grad(&xp), lag_grad(&xm));
        for j in 0..nv {
            let fd = (gp[j] - gm[j]) / (2.0 * eps);
            let err = (fd - hd[j][i]).abs() / (1.0 + fd.abs());
            worst = worst.max(err);
            assert!(
                err < 1e-4,
                "H[{j}][{i}] ({} / {}): FD {fd} vs exact {}",
                nlp.variable_names()[j],
                nlp.variable_names()[i],
                hd[j][i]
            );
        }
    }
    assert!(worst.is_finite());
    // The constraint Jacobian (the model's structured residual Jacobian through the stencil's
    // chain rule, free T included) and the gradient against central differences.
    let mut jv = vec![0.0; js.len()];
    nlp.jacobian_values(&x, &mut jv);
    let mut jd = vec![vec![0.0; nv]; nc];
    for (k, &(r, c)) in js.iter().enumerate() {
        jd[r][c] += jv[k];
    }
    let mut g = vec![0.0; nv];
    nlp.gradient(&x, &mut g);
    for i in 0..nv {
        let eps = 1e-6 * (1.0 + x[i].abs());
        let (mut xp, mut xm) = (x.clone(), x.clone());
        xp[i] += eps;
        xm[i] -= eps;
        let (mut cp, mut cm) = (vec![0.0; nc], vec![0.0; nc]);
        nlp.constraints(&xp, &mut cp);
        nlp.constraints(&xm, &mut cm);
        for r in 0..nc {
            let fd = (cp[r] - cm[r]) / (2.0 * eps);
            assert!(
                (fd - jd[r][i]).abs() < 1e-5 * (1.0 + fd.abs()),
                "J[{r}][{i}] ({} / {}): FD {fd} vs exact {}",
                nlp.constraint_names()[r],
                nlp.variable_names()[i],
                jd[r][i]
            );
        }
        let fd = (nlp.objective(&xp) - nlp.objective(&xm)) / (2.0 * eps);
        assert!(
            (fd - g[i]).abs() < 1e-6 * (1.0 + fd.abs()),
            "grad {i}: FD {fd} vs {}",
            g[i]
        );
    }
}

/// The structured residual Jacobian (`Dynamics::residual_jacobian`: separate dual passes over
/// skeleton with contact, muscles and activations) against a dense dual-number Jacobian of the
/// whole residual: same values, and no derivative outside the declared sparsity.
#[test]
fn structured_jacobian_equals_dense_jacobian_of_the_residual() {
    use num_dual::DualSVec64;
    type D8 = DualSVec64<8>;
    let model = paper_model(9.81).unwrap();
    let nz = 2 * N_STATES + N_MUSCLES;
    let sparsity = model.sparsity().unwrap();
    let mut seed = 3u64;
    for case in 0..3 {
        let mut z = vec![0.0; nz];
        let q = model.skeleton.standing_pose();
        for j in 0..9 {
            z[j] = q[j] + 0.1 * rnd(&mut seed);
        }
        z[1] = q[1] - 0.01 - 0.005 * case as f64;
        for j in 0..9 {
            z[QD + j] = rnd(&mut seed);
            z[N_STATES + j] = rnd(&mut seed);
            z[N_STATES + QD + j] = 5.0 * rnd(&mut seed);
        }
        for i in 0..N_MUSCLES {
            z[LCE + i] = 1.0 + 0.3 * rnd(&mut seed);
            z[ACT + i] = 0.5 + 0.45 * rnd(&mut seed);
            z[N_STATES + LCE + i] = 2.0 * rnd(&mut seed);
            z[N_STATES + ACT + i] = rnd(&mut seed);
            z[2 * N_STATES + i] = 0.5 + 0.5 * rnd(&mut seed);
        }
        let mut values = vec![0.0; sparsity.len()];
        assert!(model.residual_jacobian(
            &z[..N_STATES],
            &z[N_STATES..2 * N_STATES],
            &z[2 * N_STATES..],
            &[],
            &mut values
        ));
        let mut structured = vec![0.0; N_STATES * nz];
        let mut in_pattern = vec![false; N_STATES * nz];
        for (&(r, c), v) in sparsity.iter().zip(&values) {
            structured[r * nz + c] += v;
            in_pattern[r * nz + c] = true;
        }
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
            let mut out = vec![D8::from(0.0); N_STATES];
            model.residual(
                &zz[..N_STATES],
                &zz[N_STATES..2 * N_STATES],
                &zz[2 * N_STATES..],
                &mut out,
            );
            for (r, o) in out.iter().enumerate() {
                for k in c0..(c0 + 8).min(nz) {
                    let dense = o.eps.0.as_ref().map_or(0.0, |d| d[k - c0]);
                    let s = structured[r * nz + k];
                    assert!(
                        (dense - s).abs() <= 1e-10 * (1.0 + dense.abs()),
                        "case {case}: d row {r} / d z[{k}]: dense {dense} vs structured {s}"
                    );
                    assert!(
                        dense == 0.0 || in_pattern[r * nz + k],
                        "case {case}: d row {r} / d z[{k}] = {dense} outside the sparsity"
                    );
                }
            }
        }
    }
}
