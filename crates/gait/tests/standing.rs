//! The composed model: standing on the soles at Earth and lunar gravity, and exact derivatives of
//! the 50-row implicit dynamics.

use gait::model::{paper_model, GaitModel, ACT, LCE, N_STATES, QD};
use lowlimb_dyn::{Skeleton, EARTH_GRAVITY, MOON_GRAVITY};
use musculo_core::{HillMuscle, LinearPath};
use num_dual::Dual64;

/// Lets the skeleton settle on its soles, posture held by stiff joint springs standing in for the
/// muscles (no muscle forces), and returns (sum of vertical sole forces, sum of fore-aft forces,
/// both averaged over the last second, largest speed at the end).
///
/// The posture leans forward over the ankles by `LEAN` (ankle dorsiflexed, trunk upright relative
/// to the legs) so that the whole-body CM lies above the middle of the feet, as in human quiet
/// standing; with the CM straight above the ankle (all angles zero) this compliant sole lets the
/// body roll back onto the heels.
fn settle(model: &GaitModel<HillMuscle, LinearPath>, seconds: f64) -> (f64, f64, f64) {
    const LEAN: f64 = 0.06;
    let sk = &model.skeleton;
    let body = sk.body();
    let leg = body.thigh.length_m + body.shank.length_m;
    let weight = sk.total_mass_kg() * sk.gravity_m_s2();
    // static sole penetration estimate: body weight shared by 20 points (Eq. 29 at rest)
    let depth = (weight / 20.0 / 5.0e7f64).cbrt();
    let target = [0.0, 0.0, LEAN, 0.0, 0.0, LEAN];
    let mut q = vec![0.0; 9];
    q[0] = leg * LEAN.sin();
    q[1] = leg * LEAN.cos() - body.sole.sole_y_m - depth;
    q[2] = -LEAN;
    q[5] = LEAN;
    q[8] = LEAN;
    let mut x: Vec<f64> = q.into_iter().chain([0.0; 9]).collect();
    let rhs = |x: &[f64]| -> Vec<f64> {
        let (q, qd) = (&x[..9], &x[9..]);
        let mut applied = vec![0.0; 9];
        for j in 3..9 {
            applied[j] = -3000.0 * (q[j] - target[j - 3]) - 100.0 * qd[j];
        }
        model.add_contact_generalised_forces(q, qd, &mut applied);
        let acc = sk.forward_dynamics(q, qd, &applied).unwrap();
        qd.iter().copied().chain(acc).collect()
    };
    let dt = 1e-4;
    let steps = (seconds / dt) as usize;
    let (mut mean_fy, mut mean_fx, mut n_avg) = (0.0, 0.0, 0.0);
    for step in 0..steps {
        if step >= steps - (1.0 / dt) as usize {
            // average over the last second: the sway averages out
            let feet = model.foot_forces(&x[..9], &x[9..]);
            mean_fy += feet[0].total[1] + feet[1].total[1];
            mean_fx += feet[0].total[0] + feet[1].total[0];
            n_avg += 1.0;
        }
        let k1 = rhs(&x);
        let x2: Vec<f64> = x.iter().zip(&k1).map(|(a, k)| a + 0.5 * dt * k).collect();
        let k2 = rhs(&x2);
        let x3: Vec<f64> = x.iter().zip(&k2).map(|(a, k)| a + 0.5 * dt * k).collect();
        let k3 = rhs(&x3);
        let x4: Vec<f64> = x.iter().zip(&k3).map(|(a, k)| a + dt * k).collect();
        let k4 = rhs(&x4);
        for i in 0..18 {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    let (fy, fx) = (mean_fy / n_avg, mean_fx / n_avg);
    let vmax = x[9..].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    (fy, fx, vmax)
}

#[test]
fn sole_forces_carry_body_weight_on_earth_and_moon() {
    for g in [EARTH_GRAVITY, MOON_GRAVITY] {
        let model = paper_model(g).unwrap();
        let weight = 70.0 * g;
        let (fy, fx, vmax) = settle(&model, 4.0);
        eprintln!("g = {g}: vertical {fy:.3} N, weight {weight:.3} N, fore-aft {fx:.3} N, max speed {vmax:.2e}");
        // the rigid-body rocking mode on the compliant soles is lightly damped: it still sways at a
        // few mm/s after 4 s, but the model stands (a fall reaches m/s within a second)
        assert!(vmax < 0.05, "g = {g}: moving at {vmax} m/s or rad/s: fell?");
        assert!(
            (fy / weight - 1.0).abs() < 1e-3,
            "g = {g}: vertical {fy} N vs weight {weight} N"
        );
        assert!(fx.abs() < 5e-3 * weight, "g = {g}: fore-aft {fx} N");
    }
}

#[test]
fn implicit_dynamics_dual_jacobian_matches_fd() {
    let model = paper_model(EARTH_GRAVITY).unwrap();
    // a mid-stance-like state: right foot on the ground slightly loaded, left in swing
    let mut x = vec![0.0; N_STATES];
    x[1] = model.skeleton.body().standing_hip_height_m() - 0.004;
    x[3] = 0.1;
    x[4] = 0.1;
    x[5] = 0.05;
    x[6] = -0.2;
    x[7] = 0.6;
    x[8] = -0.1;
    for i in 0..9 {
        x[QD + i] = 0.1 * ((i as f64) - 4.0);
    }
    for i in 0..16 {
        x[LCE + i] = 0.8 + 0.02 * i as f64;
        x[ACT + i] = 0.05 + 0.03 * i as f64;
    }
    let xdot: Vec<f64> = (0..N_STATES)
        .map(|i| 0.3 * ((i * 7 % 11) as f64 - 5.0))
        .collect();
    let u: Vec<f64> = (0..16).map(|i| (i as f64) / 20.0).collect();
    let eval = |x: &[f64], xd: &[f64], u: &[f64]| {
        let mut r = vec![0.0; N_STATES];
        model.residual(x, xd, u, &mut r);
        r
    };
    let base = eval(&x, &xdot, &u);
    assert!(base.iter().all(|v| v.is_finite()));
    let lift = |v: &[f64]| v.iter().map(|&a| Dual64::from(a)).collect::<Vec<_>>();
    let mut worst = 0.0f64;
    for block in 0..3 {
        let len = if block == 2 { 16 } else { N_STATES };
        for k in 0..len {
            let (mut xs, mut xds, mut us) = (lift(&x), lift(&xdot), lift(&u));
            let v = [&x, &xdot, &u][block][k];
            [&mut xs, &mut xds, &mut us][block][k] = Dual64::new(v, 1.0);
            let mut r = vec![Dual64::from(0.0); N_STATES];
            model.residual(&xs, &xds, &us, &mut r);
            let h = 1e-6 * v.abs().max(1.0);
            let mut p = [x.clone(), xdot.clone(), u.clone()];
            let mut m = p.clone();
            p[block][k] += h;
            m[block][k] -= h;
            let (rp, rm) = (eval(&p[0], &p[1], &p[2]), eval(&m[0], &m[1], &m[2]));
            for i in 0..N_STATES {
                let fd = (rp[i] - rm[i]) / (2.0 * h);
                let d = r[i].eps;
                let tol = 1e-6 * d.abs().max(fd.abs()).max(1.0) + 1e-15 * rp[i].abs() / h;
                assert!(
                    (d - fd).abs() <= tol,
                    "d r{i} / d {block}:{k}: dual {d} fd {fd}"
                );
                worst = worst.max((d - fd).abs() / d.abs().max(1.0));
            }
        }
    }
    assert!(worst < 1e-6);
}
