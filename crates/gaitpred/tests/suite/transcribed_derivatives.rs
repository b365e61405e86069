//! The transcribed gait NLP's derivatives (the model's structured Jacobian and Hessian through
//! the collocation's chain rule, free duration included) against central finite differences.

/// A deterministic pseudo-random number in [-1, 1].
fn rnd(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

/// The transcribed gait NLP (two half-cycle intervals, free duration, symmetry): its exact
/// Lagrangian Hessian against central differences of the Lagrangian gradient, at a perturbed
/// built-in guess with the feet in contact.
#[test]
fn transcribed_gait_hessian_matches_finite_differences() {
    use collocation::Nlp;
    use gaitpred::model::paper_model;
    use gaitpred::predict::{build_ocp, PredictOptions};
    let model = paper_model(9.81).unwrap();
    let opts = PredictOptions {
        nodes: 4,
        coarse_nodes: 0,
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
