//! The gait model's structured Hessian (`Dynamics::lagrangian_hessian`, separate hyper-dual passes
//! over skeleton, muscles and activations) against a dense hyper-dual Hessian of the whole
//! residual: same values, and no second derivative outside the declared pattern.

use collocation::Dynamics;
use gait::model::{paper_model, ACT, LCE, N_MUSCLES, N_STATES, QD};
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
