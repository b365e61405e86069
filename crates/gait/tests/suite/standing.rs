//! The composed model: standing on the soles at Earth and lunar gravity, and exact derivatives of
//! the 50-row implicit dynamics.

use gait::model::{paper_model, GaitModel};
use lowlimb_dyn::{BodyParams, Permuted, SevenSegment, Skeleton, EARTH_GRAVITY, MOON_GRAVITY};
use num_dual::Dual64;

/// A coordinate order unlike the paper's: the checks also run on the paper's model renumbered,
/// so the composition cannot rely on the paper's numbering.
const ORDER: [usize; 9] = [4, 0, 8, 2, 6, 1, 3, 7, 5];

/// The paper's model renumbered by [`ORDER`], with the skeleton `body` (the paper's when `None`).
fn permuted_model(g: f64, body: Option<BodyParams>) -> GaitModel<Permuted<SevenSegment>> {
    let paper = paper_model(g).unwrap();
    let inner = match body {
        Some(b) => SevenSegment::new(b, paper.skeleton.passive().clone(), g).unwrap(),
        None => paper.skeleton.clone(),
    };
    let skeleton = Permuted::new(inner, ORDER.to_vec()).unwrap();
    GaitModel::new(skeleton, paper.leg_muscles, paper.contact).unwrap()
}

/// A paper-numbered configuration, state or state derivative in the permuted model's numbering.
fn permute_state(x: &[f64]) -> Vec<f64> {
    let mut out = x.to_vec();
    for k in 0..9 {
        out[k] = x[ORDER[k]];
        if x.len() > 9 {
            out[9 + k] = x[9 + ORDER[k]];
        }
    }
    out
}

/// Lets the skeleton settle on its soles, posture held by stiff joint springs standing in for the
/// muscles (no muscle forces), and returns (sum of vertical sole forces, sum of fore-aft forces,
/// both averaged over the last second, largest speed at the end).
///
/// The posture leans forward over the ankles by `LEAN` (ankle dorsiflexed, trunk upright relative
/// to the legs) so that the whole-body CM lies above the middle of the feet, as in human quiet
/// standing; with the CM straight above the ankle (all angles zero) this compliant sole lets the
/// body roll back onto the heels.
const LEAN: f64 = 0.06;

/// The leaning start posture, paper numbering, for a body of weight `weight` (N).
fn lean_pose(body: &BodyParams, weight: f64) -> Vec<f64> {
    let leg = body.thigh.length_m + body.shank.length_m;
    // static sole penetration estimate: body weight shared by 20 points (Eq. 29 at rest)
    let depth = (weight / 20.0 / 5.0e7f64).cbrt();
    let mut q = vec![0.0; 9];
    q[0] = leg * LEAN.sin();
    q[1] = leg * LEAN.cos() - body.sole.sole_y_m - depth;
    q[2] = -LEAN;
    q[5] = LEAN;
    q[8] = LEAN;
    q
}

fn settle<S: Skeleton>(model: &GaitModel<S>, q0: Vec<f64>, seconds: f64) -> (f64, f64, f64) {
    let sk = &model.skeleton;
    let n = sk.n_dof();
    // joint springs towards the leaning posture, on the joints the skeleton names as leg joints
    let targets: Vec<(usize, f64)> = model
        .layout()
        .legs
        .iter()
        .flat_map(|l| [(l.hip, 0.0), (l.knee, 0.0), (l.ankle, LEAN)])
        .collect();
    let mut x: Vec<f64> = q0.into_iter().chain(vec![0.0; n]).collect();
    let rhs = |x: &[f64]| -> Vec<f64> {
        let (q, qd) = (&x[..n], &x[n..]);
        let mut applied = vec![0.0; n];
        for &(j, target) in &targets {
            applied[j] = -3000.0 * (q[j] - target) - 100.0 * qd[j];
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
            for foot in model.foot_forces(&x[..n], &x[n..]) {
                mean_fy += foot.total[1];
                mean_fx += foot.total[0];
            }
            n_avg += 1.0;
        }
        let k1 = rhs(&x);
        let x2: Vec<f64> = x.iter().zip(&k1).map(|(a, k)| a + 0.5 * dt * k).collect();
        let k2 = rhs(&x2);
        let x3: Vec<f64> = x.iter().zip(&k2).map(|(a, k)| a + 0.5 * dt * k).collect();
        let k3 = rhs(&x3);
        let x4: Vec<f64> = x.iter().zip(&k3).map(|(a, k)| a + dt * k).collect();
        let k4 = rhs(&x4);
        for i in 0..2 * n {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    let (fy, fx) = (mean_fy / n_avg, mean_fx / n_avg);
    let vmax = x[n..].iter().fold(0.0f64, |m, v| m.max(v.abs()));
    (fy, fx, vmax)
}

#[test]
fn sole_forces_carry_body_weight_on_earth_and_moon() {
    for g in [EARTH_GRAVITY, MOON_GRAVITY] {
        let model = paper_model(g).unwrap();
        let weight = 70.0 * g;
        let q0 = lean_pose(model.skeleton.body(), weight);
        let (fy, fx, vmax) = settle(&model, q0.clone(), 4.0);
        if g == EARTH_GRAVITY {
            // a second skeleton: renumbered, with heavier thighs and longer shanks
            let mut body = BodyParams::paper_default();
            body.thigh.mass_kg += 4.0;
            body.shank.length_m += 0.03;
            let permuted = permuted_model(g, Some(body.clone()));
            let w = permuted.skeleton.total_mass_kg() * g;
            assert!((w - 78.0 * g).abs() < 1e-9, "{w}");
            let (pfy, pfx, pv) = settle(&permuted, permute_state(&lean_pose(&body, w)), 4.0);
            eprintln!("second skeleton: vertical {pfy:.3} N, weight {w:.3} N, fore-aft {pfx:.3} N");
            assert!(pv < 0.05, "second skeleton: moving at {pv}: fell?");
            assert!(
                (pfy / w - 1.0).abs() < 1e-3,
                "second skeleton: {pfy} N vs {w} N"
            );
            assert!(pfx.abs() < 5e-3 * w, "second skeleton: fore-aft {pfx} N");
        }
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
    const N_STATES: usize = 50;
    const QD: usize = 9;
    const LCE: usize = 18;
    const ACT: usize = 34;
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
    check_jacobian_fd(&model, &x, &xdot, &u);
    // the renumbered model: the same residual rows, renumbered, and the same derivative check
    let permuted = permuted_model(EARTH_GRAVITY, None);
    let (px, pxdot) = (permute_state(&x), permute_state(&xdot));
    let mut r = vec![0.0; N_STATES];
    model.residual(&x, &xdot, &u, &mut r);
    let mut pr = vec![0.0; N_STATES];
    permuted.residual(&px, &pxdot, &u, &mut pr);
    let want = permute_state(&r);
    for i in 0..N_STATES {
        assert!(
            (pr[i] - want[i]).abs() <= 1e-10 * (1.0 + want[i].abs()),
            "row {i}: {} vs {}",
            pr[i],
            want[i]
        );
    }
    check_jacobian_fd(&permuted, &px, &pxdot, &u);
}

fn check_jacobian_fd<S: Skeleton>(model: &GaitModel<S>, x: &[f64], xdot: &[f64], u: &[f64]) {
    let ns = model.n_states();
    let (x, xdot, u) = (x.to_vec(), xdot.to_vec(), u.to_vec());
    let eval = |x: &[f64], xd: &[f64], u: &[f64]| {
        let mut r = vec![0.0; ns];
        model.residual(x, xd, u, &mut r);
        r
    };
    let base = eval(&x, &xdot, &u);
    assert!(base.iter().all(|v| v.is_finite()));
    let lift = |v: &[f64]| v.iter().map(|&a| Dual64::from(a)).collect::<Vec<_>>();
    let mut worst = 0.0f64;
    for block in 0..3 {
        let len = if block == 2 { u.len() } else { ns };
        for k in 0..len {
            let (mut xs, mut xds, mut us) = (lift(&x), lift(&xdot), lift(&u));
            let v = [&x, &xdot, &u][block][k];
            [&mut xs, &mut xds, &mut us][block][k] = Dual64::new(v, 1.0);
            let mut r = vec![Dual64::from(0.0); ns];
            model.residual(&xs, &xds, &us, &mut r);
            let h = 1e-6 * v.abs().max(1.0);
            let mut p = [x.clone(), xdot.clone(), u.clone()];
            let mut m = p.clone();
            p[block][k] += h;
            m[block][k] -= h;
            let (rp, rm) = (eval(&p[0], &p[1], &p[2]), eval(&m[0], &m[1], &m[2]));
            for i in 0..ns {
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

/// `GaitModel::with_muscle_overrides`: the changed muscle's Eq. 35 weight follows its volume
/// `F_max L_ceopt` (the weights' closed form), the record survives a change of gravity, and a
/// later override of the same field replaces the earlier one.
#[test]
fn muscle_overrides_change_the_volume_weights_and_are_recorded() {
    use musculo_core::builtin::{MuscleOverride, TABLE2};
    let parse =
        |t: &[&str]| -> Vec<MuscleOverride> { t.iter().map(|s| s.parse().unwrap()).collect() };
    let model = paper_model(EARTH_GRAVITY)
        .unwrap()
        .with_muscle_overrides(&parse(&["vasti.fmax=1000", "soleus.lceopt=0.04"]))
        .unwrap()
        .with_muscle_overrides(&parse(&["vasti.fmax=3701.5"]))
        .unwrap();
    let volume = |name: &str, f: f64, l: f64| match name {
        "vasti" => 3701.5 * l,
        "soleus" => f * 0.04,
        _ => f * l,
    };
    let total: f64 = TABLE2
        .iter()
        .map(|r| volume(r.name, r.fmax_n, r.lceopt_m))
        .sum();
    let report = gait::report::ModelReport::new(&model);
    for (r, m) in TABLE2.iter().zip(&report.muscles) {
        assert_eq!(r.name, m.name);
        let w = volume(r.name, r.fmax_n, r.lceopt_m) / total;
        assert!(
            (m.volume_weight - w).abs() < 1e-14,
            "{}: {} vs {w}",
            r.name,
            m.volume_weight
        );
    }
    // the vasti's weight halved relative to the paper's 0.387 (F_max 7403 -> 3701.5)
    assert!(report.muscles[4].volume_weight < 0.3);
    let recorded = texts(model.muscle_overrides());
    assert_eq!(recorded, ["vasti.fmax=3701.5", "soleus.lceopt=0.04"]);
    let moon = model.at_gravity(MOON_GRAVITY).unwrap();
    assert_eq!(moon.muscle_overrides(), model.muscle_overrides());
    assert_eq!(
        moon.leg_muscles[6].muscle.params().optimal_fiber_length_m,
        0.04
    );
    // the foot with toes takes the same overrides
    let toes = gait::model::toes_model(EARTH_GRAVITY)
        .unwrap()
        .with_muscle_overrides(&parse(&["soleus.tendon_strain=0.066"]))
        .unwrap();
    assert_eq!(
        toes.leg_muscles[6].muscle.params().tendon_strain_at_fmax,
        0.066
    );
    assert_eq!(
        toes.leg_muscles[5].muscle.params().tendon_strain_at_fmax,
        0.04
    );
}

/// `with_foot_overrides`: the changed sole follows Eq. 29-30 with the new values (closed form
/// at a flat foot `d` deep, moving down and forward: `f_y = a d^3 (1 + b |y'|)` per point,
/// `f_x = -mu f_y tanh(v / (2 v_c))`), on the paper's foot and on the foot with toes (whose
/// sole is shared out over hindfoot and toes); the MTP joint's passive moment is
/// `-(k q + c q')` with the new `k`, `c`; the record keeps the last value per parameter and
/// survives a change of gravity; bad values and an MTP change on the paper's foot are errors
/// naming the override.
#[test]
fn foot_overrides_change_the_sole_law_and_the_mtp_moment_and_are_recorded() {
    use gait::FootOverride;
    let parse =
        |t: &[&str]| -> Vec<FootOverride> { t.iter().map(|s| s.parse().unwrap()).collect() };
    let (a, b, mu, vc): (f64, f64, f64, f64) = (4.0e8, 0.5, 0.6, 0.1);
    let (d, vy, vx): (f64, f64, f64) = (0.004, -0.1, 0.05);
    let sole = [
        "sole.stiffness=1e9",
        "sole.damping=0.5",
        "sole.friction=0.6",
        "sole.slip_velocity=0.1",
        "sole.stiffness=4e8",
    ];
    let per_point_fy = a * d * d * d * (1.0 - b * vy);
    let per_point_fx = -mu * per_point_fy * (vx / (2.0 * vc)).tanh();
    // a flat, upright pose with the soles `d` below the ground, moving down and forward
    let pose = |n_dof: usize| -> (Vec<f64>, Vec<f64>) {
        let body = BodyParams::paper_default();
        let mut q = vec![0.0; n_dof];
        q[1] = body.thigh.length_m + body.shank.length_m - body.sole.sole_y_m - d;
        let mut qd = vec![0.0; n_dof];
        qd[0] = vx;
        qd[1] = vy;
        (q, qd)
    };
    let check = |forces: Vec<gait::model::FootForces<f64>>, what: &str| {
        let n_points: usize = forces.iter().map(|f| f.points.len()).sum();
        assert_eq!(n_points, 20, "{what}");
        let fy: f64 = forces.iter().map(|f| f.total[1]).sum();
        let fx: f64 = forces.iter().map(|f| f.total[0]).sum();
        assert!(
            (fy / (20.0 * per_point_fy) - 1.0).abs() < 1e-9,
            "{what}: {fy}"
        );
        assert!(
            (fx / (20.0 * per_point_fx) - 1.0).abs() < 1e-9,
            "{what}: {fx}"
        );
    };
    let model = paper_model(EARTH_GRAVITY)
        .unwrap()
        .with_foot_overrides(&parse(&sole))
        .unwrap();
    let (q, qd) = pose(9);
    check(model.foot_forces(&q, &qd), "paper's foot");
    // the built-in sole does not give these forces (the test can fail)
    let plain = paper_model(EARTH_GRAVITY).unwrap();
    let fy_plain: f64 = plain.foot_forces(&q, &qd).iter().map(|f| f.total[1]).sum();
    assert!((fy_plain / (20.0 * per_point_fy) - 1.0).abs() > 0.5);
    let recorded = texts(model.foot_overrides());
    assert_eq!(
        recorded,
        [
            "sole.stiffness=400000000",
            "sole.damping=0.5",
            "sole.friction=0.6",
            "sole.slip_velocity=0.1"
        ]
    );
    let moon = model.at_gravity(MOON_GRAVITY).unwrap();
    assert_eq!(moon.foot_overrides(), model.foot_overrides());
    assert_eq!(moon.contact.params().stiffness_n_per_m3, a);
    // a heel stiffness on top: the rearmost three points, the others keep the sole's
    let heel = model
        .clone()
        .with_foot_overrides(&parse(&["heel.stiffness=1.2e9"]))
        .unwrap();
    let stiff: Vec<f64> = (0..10).map(|i| heel.contact.stiffness_at(i)).collect();
    assert_eq!(stiff[..3], [1.2e9; 3]);
    assert_eq!(stiff[3..], [a; 7]);
    assert_eq!(heel.foot_overrides().len(), 5);

    // the foot with toes: the same sole law over both of its bodies, and the MTP moment
    let (k, c): (f64, f64) = (100.0, 0.4);
    let toes = gait::model::toes_model(EARTH_GRAVITY)
        .unwrap()
        .with_foot_overrides(&parse(&sole))
        .unwrap()
        .with_foot_overrides(&parse(&["mtp.stiffness=100", "mtp.damping=0.4"]))
        .unwrap();
    let (q, qd) = pose(11);
    check(toes.foot_forces(&q, &qd), "foot with toes");
    // a heel stiffness on the foot with toes: the hindfoot's three rearmost points take it
    let heel_toes = toes
        .clone()
        .with_foot_overrides(&parse(&["heel.stiffness=1.2e9"]))
        .unwrap();
    // per leg the points come hindfoot first (7, heel to MTP), then toes (3)
    for foot in heel_toes.foot_forces(&q, &qd) {
        assert_eq!(foot.points.len(), 10);
        for (i, (_, f)) in foot.points.iter().enumerate() {
            let a_i = if i < 3 { 1.2e9 } else { a };
            let expected = a_i * d * d * d * (1.0 - b * vy);
            assert!((f[1] / expected - 1.0).abs() < 1e-9, "point {i}: {}", f[1]);
        }
    }
    assert_eq!(toes.foot_overrides().len(), 6);
    let (mut q, mut qd) = (vec![0.0; 11], vec![0.0; 11]);
    let (th, om): (f64, f64) = (0.2, 0.5);
    for mtp in [6, 10] {
        q[mtp] = th;
        qd[mtp] = om;
    }
    let mut moment = vec![0.0; 11];
    toes.skeleton.add_passive_forces(&q, &qd, &mut moment);
    for mtp in [6, 10] {
        assert!(
            (moment[mtp] + k * th + c * om).abs() < 1e-12,
            "{}",
            moment[mtp]
        );
    }

    // named errors, never a silently built-in foot
    let err = |model: Result<GaitModel, gait::ModelError>| model.unwrap_err().to_string();
    for (text, names) in [
        ("sole.stiffness=-1", "stiffness_n_per_m3"),
        ("sole.slip_velocity=0", "slip_velocity_m_s"),
        ("heel.stiffness=0", "heel_stiffness_n_per_m3"),
        ("heel.length=-0.1", "heel_length_m"),
        ("heel.length=0.1", "give heel.stiffness too"),
        ("mtp.stiffness=10", "MTP"),
    ] {
        let e = err(paper_model(EARTH_GRAVITY)
            .unwrap()
            .with_foot_overrides(&parse(&[text])));
        assert!(e.contains(text) && e.contains(names), "{text}: {e}");
    }
    let e = gait::model::toes_model(EARTH_GRAVITY)
        .unwrap()
        .with_foot_overrides(&parse(&["mtp.damping=-0.1"]))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("mtp.damping=-0.1") && e.contains("mtp_damping_nms_per_rad"),
        "{e}"
    );
    for text in [
        "sole.stifness=1",
        "heel.points=3",
        "sole.stiffness",
        "sole.damping=x",
    ] {
        let e = text.parse::<FootOverride>().unwrap_err().to_string();
        assert!(e.contains(text), "{text}: {e}");
    }
    let e = "sole.damping=NaN"
        .parse::<FootOverride>()
        .unwrap_err()
        .to_string();
    assert!(e.contains("finite"), "{e}");
}

/// `--joint-param`: the passive moments of the hip, knee and ankle (docs/model.md, "Passive
/// joint moments") take the new `k`, `b` and `K2` on both skeletons, the equations of motion
/// see them, the record keeps the last value per parameter through a change of gravity and
/// of ground, and a bad value is an error naming the override and the field.
#[test]
fn joint_overrides_change_the_passive_joint_moments_and_are_recorded() {
    use gait::JointOverride;
    let parse = joint_overrides;
    // the damping given twice: the last value counts
    let given = parse(&[
        "joints.damping=0.7",
        "joints.stiffness=2.5",
        "joints.limit_stiffness=500",
        "joints.damping=0.1",
    ]);
    let (k, b, k2) = (2.5, 0.1, 500.0);
    // the knees inside their range, the hips below theirs (-40 deg, range -30..160) and the
    // ankles above theirs (70 deg of dorsiflexion, range -60..60)
    let angle = |j: usize| match j {
        0 => (-40f64).to_radians(),
        1 => 0.5,
        _ => 70f64.to_radians(),
    };
    let rate = |j: usize, side: usize| 1.5 - 0.7 * j as f64 + 0.3 * side as f64;
    // the range-of-motion term of joint j at the stiffness kk: the hip's lower limit pushes
    // it up, the ankle's upper limit down
    let limit = |j: usize, kk: f64| {
        let phi = angle(j);
        match j {
            0 => kk * ((-30f64).to_radians() - phi).powi(2),
            2 => -kk * (phi - 60f64.to_radians()).powi(2),
            _ => 0.0,
        }
    };

    let paper = paper_model(EARTH_GRAVITY).unwrap();
    let changed = paper.clone().with_joint_overrides(&given).unwrap();
    let toes = gait::model::toes_model(EARTH_GRAVITY)
        .unwrap()
        .with_joint_overrides(&given)
        .unwrap();
    for (name, layout, moment) in [
        ("paper's foot", changed.layout().clone(), {
            let (q, qd) = joint_state(changed.layout(), 9, angle, rate);
            let mut m = vec![0.0; 9];
            changed.skeleton.add_passive_forces(&q, &qd, &mut m);
            m
        }),
        ("foot with toes", toes.layout().clone(), {
            let (q, qd) = joint_state(toes.layout(), 11, angle, rate);
            let mut m = vec![0.0; 11];
            toes.skeleton.add_passive_forces(&q, &qd, &mut m);
            m
        }),
    ] {
        for (side, leg) in layout.legs.iter().enumerate() {
            for (j, c) in [leg.hip, leg.knee, leg.ankle].into_iter().enumerate() {
                let expected = -k * angle(j) - b * rate(j, side) + limit(j, k2);
                assert!(
                    (moment[c] - expected).abs() < 1e-9,
                    "{name}, leg {side}, joint {j}: {} against {expected}",
                    moment[c]
                );
            }
        }
    }

    // the equations of motion (rows n..2n, D v' + C v + G - Q_passive - ...) differ from the
    // built-in model's by exactly the change of the passive moments: (k - 1) phi + (b - 1) phi'
    // (the limit term is in both, at K2 = 500 and 10000)
    let n = 9;
    let (q, qd) = joint_state(paper.layout(), n, angle, rate);
    let mut x: Vec<f64> = q.iter().chain(&qd).copied().collect();
    x.extend([1.0; 16]); // lce
    x.extend([0.1; 16]); // a
    let xdot = vec![0.0; x.len()];
    let u = vec![0.1; 16];
    let (mut r0, mut r1) = (vec![0.0; x.len()], vec![0.0; x.len()]);
    paper.residual(&x, &xdot, &u, &mut r0);
    changed.residual(&x, &xdot, &u, &mut r1);
    for (side, leg) in paper.layout().legs.iter().enumerate() {
        for (j, c) in [leg.hip, leg.knee, leg.ankle].into_iter().enumerate() {
            let expected =
                (k - 1.0) * angle(j) + (b - 1.0) * rate(j, side) - limit(j, k2) + limit(j, 1e4);
            let got = r1[n + c] - r0[n + c];
            assert!(
                (got - expected).abs() < 1e-7,
                "residual row of coordinate {c}: {got} against {expected}"
            );
        }
    }
    for c in [0, 1, 2] {
        assert!((r1[n + c] - r0[n + c]).abs() < 1e-9, "root row {c} changed");
    }

    // the record: the last value per parameter, in the parameters' order, kept at another
    // gravity and on other ground
    let recorded = texts(changed.joint_overrides());
    assert_eq!(
        recorded,
        [
            "joints.stiffness=2.5",
            "joints.damping=0.1",
            "joints.limit_stiffness=500"
        ]
    );
    let moon = changed.at_gravity(MOON_GRAVITY).unwrap();
    assert_eq!(moon.joint_overrides(), changed.joint_overrides());
    assert_eq!(moon.skeleton.passive().damping_nms_per_rad, b);
    let toes_moon = toes.at_gravity(MOON_GRAVITY).unwrap();
    assert_eq!(toes_moon.joint_overrides(), toes.joint_overrides());
    assert_eq!(
        toes_moon.skeleton.base().passive(),
        toes.skeleton.base().passive()
    );
    assert_eq!(
        toes.skeleton.base().passive().limit_stiffness_nm_per_rad2,
        k2
    );
    let step = contact::GroundStep::new(changed.contact.clone(), 0.05, 1.0, 0.1).unwrap();
    assert_eq!(
        changed.with_contact(step).unwrap().joint_overrides(),
        changed.joint_overrides()
    );
    assert!(paper.joint_overrides().is_empty());

    // named errors, never silently the built-in joints
    for (text, names) in [
        ("joints.damping=-0.1", "damping_nms_per_rad"),
        ("joints.stiffness=-1", "stiffness_nm_per_rad"),
        ("joints.limit_stiffness=-5", "limit_stiffness_nm_per_rad2"),
        (
            "joints.knee_min=170",
            "knee_range_rad: the range would be 170.000000 to 160.000000 deg",
        ),
        (
            "joints.ankle_max=-70",
            "ankle_range_rad: the range would be -60.000000 to -70.000000 deg",
        ),
    ] {
        let e = paper
            .clone()
            .with_joint_overrides(&parse(&[text]))
            .unwrap_err()
            .to_string();
        assert!(e.contains(text) && e.contains(names), "{e}");
    }
    for (text, names) in [
        ("knee.damping=0.1", "unknown joint parameter"),
        ("joints.damping", "joints.PARAM=VALUE"),
        ("joints.damping=fast", "not a number"),
        ("joints.damping=inf", "finite"),
    ] {
        let e = text.parse::<JointOverride>().unwrap_err().to_string();
        assert!(e.contains(text) && e.contains(names), "{e}");
    }
}

/// `--joint-param joints.knee_min=5` and the other range ends (deg): the range-of-motion term
/// of that joint moves to the new end, `K2 (phi_min - phi)^2` against its closed form, and the
/// other joints keep theirs (an end past the other one is among the named errors of the test
/// above). Both ends moved past the built-in other end (ankle 70..80 deg) are checked as one
/// range, in either order, and the record rebuilds the same range.
#[test]
fn joint_range_overrides_move_the_range_of_motion_in_degrees() {
    let parse = joint_overrides;
    let given = parse(&[
        "joints.knee_min=5",
        "joints.hip_max=100",
        "joints.ankle_min=-20",
    ]);
    let paper = paper_model(EARTH_GRAVITY).unwrap();
    let changed = paper.clone().with_joint_overrides(&given).unwrap();
    let p = changed.skeleton.passive();
    assert_eq!(p.knee_range_rad, [5f64.to_radians(), 160f64.to_radians()]);
    assert_eq!(
        p.hip_range_rad,
        [(-30f64).to_radians(), 100f64.to_radians()]
    );
    assert_eq!(
        p.ankle_range_rad,
        [(-20f64).to_radians(), 60f64.to_radians()]
    );
    // knee at 2 deg (inside the built-in range, 3 deg below the new end), hip at 110 deg
    // (10 deg above the new end), ankle at -25 deg (5 deg below the new end); no speeds
    let deg = |j: usize| [110.0f64, 2.0, -25.0][j];
    let (q, qd) = joint_state(changed.layout(), 9, |j| deg(j).to_radians(), |_, _| 0.0);
    let (mut m0, mut m1) = (vec![0.0; 9], vec![0.0; 9]);
    paper.skeleton.add_passive_forces(&q, &qd, &mut m0);
    changed.skeleton.add_passive_forces(&q, &qd, &mut m1);
    let k2 = 10_000.0;
    let r = |d: f64| d.to_radians();
    // the built-in joints: none of the three outside its range (hip 110 < 160, knee 2 > 0,
    // ankle -25 > -60), so only the linear stiffness
    // the changed joints: hip pushed down, knee and ankle up
    let expected = [
        -r(110.0) - k2 * (r(110.0) - r(100.0)).powi(2),
        -r(2.0) + k2 * (r(5.0) - r(2.0)).powi(2),
        -r(-25.0) + k2 * (r(-20.0) - r(-25.0)).powi(2),
    ];
    for leg in &changed.layout().legs {
        for (j, c) in [leg.hip, leg.knee, leg.ankle].into_iter().enumerate() {
            assert!(
                (m0[c] + r(deg(j))).abs() < 1e-12,
                "built-in joint {j}: {}",
                m0[c]
            );
            assert!(
                (m1[c] - expected[j]).abs() < 1e-9,
                "joint {j}: {} against {}",
                m1[c],
                expected[j]
            );
        }
    }
    let recorded = texts(changed.joint_overrides());
    assert_eq!(
        recorded,
        [
            "joints.hip_max=100",
            "joints.knee_min=5",
            "joints.ankle_min=-20"
        ]
    );
    let ankle_70_80 = [70f64.to_radians(), 80f64.to_radians()];
    for given in [
        ["joints.ankle_max=80", "joints.ankle_min=70"],
        ["joints.ankle_min=70", "joints.ankle_max=80"],
    ] {
        let m = paper.clone().with_joint_overrides(&parse(&given)).unwrap();
        assert_eq!(
            m.skeleton.passive().ankle_range_rad,
            ankle_70_80,
            "{given:?}"
        );
        let rebuilt = paper
            .clone()
            .with_joint_overrides(m.joint_overrides())
            .unwrap();
        assert_eq!(
            rebuilt.skeleton.passive(),
            m.skeleton.passive(),
            "{given:?}"
        );
    }
}

/// The texts of recorded overrides (muscle, foot or joint), as `summary.json` writes them.
fn texts<T: ToString>(overrides: &[T]) -> Vec<String> {
    overrides.iter().map(T::to_string).collect()
}

/// Parsed `joints.PARAM=VALUE` texts (known to be well formed).
fn joint_overrides(texts: &[&str]) -> Vec<gait::JointOverride> {
    texts.iter().map(|s| s.parse().unwrap()).collect()
}

/// Coordinates of `layout` (of `n`): every leg's hip, knee and ankle (joint `j` = 0, 1, 2) at
/// `angle(j)` with rate `rate(j, leg)`, the rest zero but the hip height.
fn joint_state(
    layout: &gait::model::Layout,
    n: usize,
    angle: impl Fn(usize) -> f64,
    rate: impl Fn(usize, usize) -> f64,
) -> (Vec<f64>, Vec<f64>) {
    let (mut q, mut qd) = (vec![0.0; n], vec![0.0; n]);
    q[1] = 0.9;
    for (side, leg) in layout.legs.iter().enumerate() {
        for (j, c) in [leg.hip, leg.knee, leg.ankle].into_iter().enumerate() {
            q[c] = angle(j);
            qd[c] = rate(j, side);
        }
    }
    (q, qd)
}
