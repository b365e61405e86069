//! The gait model's structured Hessian (`Dynamics::lagrangian_hessian`, separate hyper-dual passes
//! over skeleton, muscles and activations) against a dense hyper-dual Hessian of the whole
//! residual: same values, and no second derivative outside the declared pattern. Every check runs
//! on the paper's model and on the same model with its coordinates renumbered
//! ([`lowlimb_dyn::Permuted`]), so the structured passes cannot rely on the paper's numbering.

use collocation::Dynamics;
use contact::ContactModel;
use gait::model::{paper_model, toes_model, GaitModel};
use lowlimb_dyn::{Permuted, SevenSegment, Skeleton};
use musculo_core::{Muscle, MusclePath};
use num_dual::HyperDualSVec64;

type H = HyperDualSVec64<8, 8>;

/// A deterministic pseudo-random number in [-1, 1].
fn rnd(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    ((*seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
}

/// A coordinate order unlike the paper's.
const ORDER: [usize; 9] = [4, 0, 8, 2, 6, 1, 3, 7, 5];

/// The paper's model with its coordinates renumbered by [`ORDER`]; with `hide_roots`, its
/// skeleton declares no root translations (the passes' general path).
fn permuted_model(hide_roots: bool) -> GaitModel<Permuted<SevenSegment>> {
    let paper = paper_model(9.81).unwrap();
    let mut skeleton = Permuted::new(paper.skeleton.clone(), ORDER.to_vec()).unwrap();
    if hide_roots {
        skeleton = skeleton.hiding_root_translations();
    }
    GaitModel::new(skeleton, paper.leg_muscles, paper.contact).unwrap()
}

/// `(x, x', u)` stacked: both soles pressed into the ground (so contact forces and their
/// curvature are active) from the standing pose `q` (in the model's numbering, `vertical` the
/// hip height coordinate), random speeds, fibre lengths, activations and rates; case 3 lifts
/// both feet off the ground, case 4 one (the first knee flexed), so that the structured
/// Hessian's skipping of inactive feet is compared too.
fn random_point<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel>(
    model: &GaitModel<S, M, P, C>,
    q: &[f64],
    vertical: usize,
    case: usize,
    seed: &mut u64,
) -> Vec<f64> {
    let l = model.layout();
    let (n, ns, nm) = (l.n_dof, l.n_states(), l.n_muscles());
    let mut z = vec![0.0; 2 * ns + nm];
    for j in 0..n {
        z[j] = q[j] + 0.1 * rnd(seed);
    }
    z[vertical] = q[vertical] - 0.01 - 0.005 * case as f64;
    match case {
        // both feet in the air: every contact point inactive
        3 => z[vertical] = q[vertical] + 0.5,
        // the first leg's knee flexed: that foot in the air, the other pressed in
        4 => {
            let knee = model
                .skeleton
                .coordinate_names()
                .iter()
                .position(|c| c.contains("knee"))
                .expect("a knee");
            z[knee] += 1.2;
        }
        _ => {}
    }
    for j in 0..n {
        z[l.qd() + j] = rnd(seed);
        z[ns + j] = rnd(seed);
        z[ns + l.qd() + j] = 5.0 * rnd(seed);
    }
    for i in 0..nm {
        z[l.lce() + i] = 1.0 + 0.3 * rnd(seed);
        z[l.act() + i] = 0.5 + 0.45 * rnd(seed);
        z[ns + l.lce() + i] = 2.0 * rnd(seed);
        z[ns + l.act() + i] = rnd(seed);
        z[2 * ns + i] = 0.5 + 0.5 * rnd(seed);
    }
    z
}

/// The standing pose and hip-height coordinate of the permuted model.
fn permuted_standing(m: &GaitModel<Permuted<SevenSegment>>) -> (Vec<f64>, usize) {
    let q = m.skeleton.from_inner(&m.skeleton.inner().standing_pose());
    (q, ORDER.iter().position(|&i| i == 1).unwrap())
}

#[test]
fn structured_hessian_equals_dense_hessian_of_the_residual() {
    let paper = paper_model(9.81).unwrap();
    check_hessian(&paper, &paper.skeleton.standing_pose(), 1);
    // the foot with toes: 11 coordinates (two chunks of angles), a sole split over two bodies
    let toes = toes_model(9.81).unwrap();
    check_hessian(&toes, &toes.skeleton.standing_pose(), 1);
    for hide_roots in [false, true] {
        let permuted = permuted_model(hide_roots);
        let (q, vertical) = permuted_standing(&permuted);
        check_hessian(&permuted, &q, vertical);
    }
}

fn check_hessian<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel>(
    model: &GaitModel<S, M, P, C>,
    q: &[f64],
    vertical: usize,
) {
    let ns = model.n_states();
    let nz = 2 * ns + model.n_muscles();
    let pattern = model.hessian_sparsity().unwrap();
    let mut seed = 7u64;
    for case in 0..5 {
        let z = random_point(model, q, vertical, case, &mut seed);
        let mu: Vec<f64> = (0..ns).map(|_| rnd(&mut seed)).collect();
        // Structured values, summed into a dense matrix.
        let mut values = vec![0.0; pattern.len()];
        assert!(model.lagrangian_hessian(
            &z[..ns],
            &z[ns..2 * ns],
            &z[2 * ns..],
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
                let mut out = vec![H::from(0.0); ns];
                model.residual(&zz[..ns], &zz[ns..2 * ns], &zz[2 * ns..], &mut out);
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
    let paper = paper_model(9.81).unwrap();
    check_jacobian(&paper, &paper.skeleton.standing_pose(), 1);
    // the foot with toes: 11 coordinates (two chunks of angles), a sole split over two bodies
    let toes = toes_model(9.81).unwrap();
    check_jacobian(&toes, &toes.skeleton.standing_pose(), 1);
    for hide_roots in [false, true] {
        let permuted = permuted_model(hide_roots);
        let (q, vertical) = permuted_standing(&permuted);
        check_jacobian(&permuted, &q, vertical);
    }
}

fn check_jacobian<S: Skeleton, M: Muscle, P: MusclePath, C: ContactModel>(
    model: &GaitModel<S, M, P, C>,
    q: &[f64],
    vertical: usize,
) {
    use num_dual::DualSVec64;
    type D8 = DualSVec64<8>;
    let ns = model.n_states();
    let nz = 2 * ns + model.n_muscles();
    let sparsity = model.sparsity().unwrap();
    let mut seed = 3u64;
    for case in 0..3 {
        let z = random_point(model, q, vertical, case, &mut seed);
        let mut values = vec![0.0; sparsity.len()];
        assert!(model.residual_jacobian(&z[..ns], &z[ns..2 * ns], &z[2 * ns..], &[], &mut values));
        let mut structured = vec![0.0; ns * nz];
        let mut in_pattern = vec![false; ns * nz];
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
            let mut out = vec![D8::from(0.0); ns];
            model.residual(&zz[..ns], &zz[ns..2 * ns], &zz[2 * ns..], &mut out);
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
