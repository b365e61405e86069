//! Forward simulation: a passive model falls onto its soles without sinking through them;
//! replaying a prediction open loop follows it better the finer the prediction's mesh (the
//! collocation error); bad input files give named errors.

use gaitpred::model::paper_model;
use gaitpred::predict::{solve_half_cycle, PredictOptions};
use gaitpred::results::{full_cycle, Trajectory};
use gaitpred::simulate::{simulate, Controller, Outcome, Reference, SimulateOptions};
use gaitpred::Error;
use lowlimb_dyn::{Body, Skeleton};
use musculo_core::Muscle;

// The paper's model: 9 coordinates, 16 muscles (written out: these tests check the layout the
// model reports against the paper's numbers).
const N_STATES: usize = 50;
const N_MUSCLES: usize = 16;
const LCE: usize = 18;
const ACT: usize = 34;

#[test]
fn passive_model_released_from_standing_falls_onto_its_soles() {
    let model = paper_model(9.81).unwrap();
    let q = model.skeleton.standing_pose();
    let mut x = vec![0.0; N_STATES];
    x[..9].copy_from_slice(&q);
    // settle slightly into the ground (static depth of 10 points per foot)
    let depth = (model.skeleton.total_mass_kg() * 9.81 / 20.0 / 5e7f64).cbrt();
    x[1] -= depth;
    let lmt = model.muscle_lengths(&x[..9]);
    for i in 0..N_MUSCLES {
        x[LCE + i] = model
            .muscle(i)
            .muscle
            .static_fiber_length(lmt[i], 0.0)
            .unwrap_or(1.0);
        x[ACT + i] = 0.0;
    }
    let tr = Trajectory {
        times: vec![0.0, 1.5],
        states: vec![x.clone(), x.clone()],
        controls: vec![vec![0.0; N_MUSCLES]; 2],
    };
    let sim = simulate(
        &model,
        &tr,
        &SimulateOptions {
            strides: 1,
            fall_height_m: 0.3,
            ..SimulateOptions::default()
        },
    )
    .unwrap();
    let hip: Vec<f64> = sim.run.states.iter().map(|s| s[1]).collect();
    let end = *hip.last().unwrap();
    assert!(end < q[1] - 0.2, "hip only dropped from {} to {end}", q[1]);
    // no contact point sinks more than 3 cm into the ground at any time
    let mut deepest: f64 = 0.0;
    for s in &sim.run.states {
        let st = model.skeleton.body_states(&s[..9], &s[9..18]);
        for b in [Body::FootR, Body::FootL] {
            for &p in contact::ContactModel::points(&model.contact) {
                deepest = deepest.min(st[b as usize].point(p).position[1]);
            }
        }
    }
    assert!(deepest > -0.03, "a sole point reached {deepest} m");
}

/// Largest joint-angle deviation (rad) of an open-loop and of a closed-loop replay from its
/// prediction over the first `window` seconds.
fn replay_deviation(nodes: usize, window: f64) -> (f64, f64) {
    let model = paper_model(9.81).unwrap();
    let opts = PredictOptions {
        nodes,
        gravity_m_s2: 9.81,
        coarse_nodes: 0,
        max_iterations: 2000,
        ..PredictOptions::default()
    };
    let half = solve_half_cycle(&model, &opts, None, &mut collocation::NoObserver).unwrap();
    assert!(
        half.solution.status.is_success(),
        "{nodes} nodes: {:?}",
        half.solution.status
    );
    let c = full_cycle(&model, &half).unwrap();
    let tr = Trajectory {
        times: c.times.clone(),
        states: c.states.clone(),
        controls: c.controls.clone(),
    };
    let r = Reference::new(model.layout(), &tr).unwrap();
    let dev = |closed_loop: bool| {
        let opts = SimulateOptions {
            closed_loop,
            ..SimulateOptions::default()
        };
        let sim = simulate(&model, &tr, &opts).unwrap();
        let mut worst: f64 = 0.0;
        for (t, s) in sim.run.times.iter().zip(&sim.run.states) {
            if *t > window {
                break;
            }
            let xr = r.state(*t);
            for j in 3..9 {
                worst = worst.max((s[j] - xr[j]).abs());
            }
        }
        worst
    };
    (dev(false), dev(true))
}

#[test]
fn open_loop_replay_deviation_shrinks_with_the_mesh() {
    let window = 0.3;
    let (coarse, _) = replay_deviation(16, window);
    let (fine, fine_closed) = replay_deviation(32, window);
    eprintln!(
        "deviation over {window} s: open loop 16 nodes {coarse:.4} rad, 32 nodes {fine:.4} rad; \
         closed loop 32 nodes {fine_closed:.4} rad"
    );
    assert!(
        fine < 0.8 * coarse,
        "deviation over {window} s: {coarse:.4} rad at 16 nodes, {fine:.4} rad at 32"
    );
    // (The closed loop over this window is reported, not asserted: the LQR's weights were
    // chosen on 100-node Earth predictions; lqr_walks_ten_strides_... runs it on predictions
    // they were not chosen on.)
}

#[test]
fn bad_input_is_a_named_error() {
    let model = paper_model(9.81).unwrap();
    let tr = Trajectory {
        times: vec![0.0, 1.0],
        states: vec![vec![0.0; N_STATES]; 2],
        controls: vec![vec![0.0; N_MUSCLES]; 2],
    };
    let e = simulate(
        &model,
        &tr,
        &SimulateOptions {
            step_s: -1.0,
            ..SimulateOptions::default()
        },
    )
    .err()
    .unwrap();
    assert!(
        matches!(&e, Error::InvalidOption { field, value, .. } if field == "step" && value == "-1"),
        "{e}"
    );
    let e = simulate(
        &model,
        &tr,
        &SimulateOptions {
            strides: 0,
            ..SimulateOptions::default()
        },
    )
    .err()
    .unwrap();
    assert!(
        matches!(&e, Error::InvalidOption { field, value, .. } if field == "strides" && value == "0"),
        "{e}"
    );
    let short = Trajectory {
        times: vec![0.0],
        states: vec![vec![0.0; N_STATES]],
        controls: vec![vec![0.0; N_MUSCLES]],
    };
    let e = simulate(&model, &short, &SimulateOptions::default())
        .err()
        .unwrap();
    assert!(
        matches!(&e, Error::InvalidTrajectory(m) if m.contains("at least 2 rows")),
        "{e}"
    );
    let ragged = Trajectory {
        times: vec![0.0, 1.0],
        states: vec![vec![0.0; N_STATES], vec![0.0; 3]],
        controls: vec![vec![0.0; N_MUSCLES]; 2],
    };
    let e = simulate(&model, &ragged, &SimulateOptions::default())
        .err()
        .unwrap();
    assert!(
        matches!(&e, Error::InvalidTrajectory(m) if m.contains("row 1: 3 states")),
        "{e}"
    );
    // CSV problems: a valid file written by the CSV writer, then corrupted.
    let dir = std::env::temp_dir().join(format!("gaitpred-sim-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let g = gaitpred::predict::builtin_guess(&model, &PredictOptions::default()).unwrap();
    let cyc = gaitpred::results::FullCycle {
        duration_s: 2.0 * g.duration,
        times: (0..g.states.len())
            .map(|k| g.duration * k as f64 / (g.states.len() - 1) as f64)
            .collect(),
        states: g.states.clone(),
        controls: g.controls.clone(),
        speed_m_s: 1.1,
        rotated_by: 0,
        periodic: false,
        layout: model.layout().clone(),
    };
    let d = gaitpred::results::derive(&model, &cyc);
    let text = gaitpred::results::trajectory_csv(&model, &cyc, &d);
    let p = dir.join("t.csv");
    std::fs::write(&p, &text).unwrap();
    let new = gaitpred::results::read_trajectory(&model, &p).unwrap();
    // A file of an earlier version, whose names had no units, reads to the same trajectory.
    let (q_cols, qd_cols) = gaitpred::results::coordinate_columns(&model);
    assert_eq!(q_cols[0], "hip_x_m");
    assert_eq!(qd_cols[3], "hip_flexion_r_speed_rad_s");
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    let mut old_head: Vec<String> = lines[0].split(',').map(String::from).collect();
    for h in old_head.iter_mut() {
        let old = if let Some(base) = h.strip_suffix("_frac").or(h.strip_suffix("_lceopt")) {
            base.to_string()
        } else if let Some(base) = h
            .strip_suffix("_speed_rad_s")
            .or(h.strip_suffix("_speed_m_s"))
        {
            format!("{base}_speed")
        } else if q_cols.contains(h) {
            h.rsplit_once('_').unwrap().0.to_string()
        } else {
            continue;
        };
        *h = old;
    }
    assert!(
        old_head.contains(&"hip_x".to_string())
            && old_head.contains(&"fiber_length_vasti_r".to_string())
    );
    assert!(old_head.contains(&"knee_flexion_l_speed".to_string()));
    lines[0] = old_head.join(",");
    let old_p = dir.join("old.csv");
    std::fs::write(&old_p, lines.join("\n")).unwrap();
    let old = gaitpred::results::read_trajectory(&model, &old_p).unwrap();
    assert_eq!(old.states, new.states);
    assert_eq!(old.controls, new.controls);
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "excitation_vasti_r_frac")
        .unwrap();
    let corrupt = |f: &dyn Fn(&mut Vec<String>)| -> Error {
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        let mut cells: Vec<String> = lines[2].split(',').map(String::from).collect();
        f(&mut cells);
        lines[2] = cells.join(",");
        std::fs::write(&p, lines.join("\n")).unwrap();
        gaitpred::results::read_trajectory(&model, &p).unwrap_err()
    };
    let data = |e: &Error| match e {
        Error::Data {
            path,
            row,
            column,
            reason,
        } => {
            assert_eq!(path, &p);
            (*row, column.clone(), reason.clone())
        }
        e => panic!("not a data error: {e}"),
    };
    let (row, column, reason) = data(&corrupt(&|c| {
        c.pop();
    }));
    assert_eq!((row, column), (Some(2), None));
    assert!(reason.contains("fields"), "{reason}");
    let vasti = Some("excitation_vasti_r_frac".to_string());
    let (row, column, reason) = data(&corrupt(&|c| c[col] = "1.5".into()));
    assert_eq!((row, &column), (Some(2), &vasti));
    assert!(reason.contains("outside [0, 1]"), "{reason}");
    let (row, column, reason) = data(&corrupt(&|c| c[col] = "NaN".into()));
    assert_eq!((row, &column), (Some(2), &vasti));
    assert!(reason.contains("non-finite"), "{reason}");
    let e = corrupt(&|c| c[col] = "abc".into());
    let (_, column, reason) = data(&e);
    assert_eq!(column, vasti);
    assert!(reason.contains("'abc' is not a number"), "{reason}");
    // the message names file, row and column
    let m = e.to_string();
    assert!(
        m.contains("t.csv row 2 column 'excitation_vasti_r_frac'"),
        "{m}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The headline of docs/simulation.md: the default Earth prediction (100 nodes, 1.1 m/s) falls
/// within two cycles open loop, and walks 10 strides closed loop, with the LQR and with the PD
/// feedback (whose gains were chosen on this prediction), each stride within 5 deg RMS of the
/// prediction over the six joint angles.
#[test]
fn closed_loop_walks_ten_strides_of_the_earth_prediction() {
    let model = paper_model(9.81).unwrap();
    let opts = PredictOptions {
        gravity_m_s2: 9.81,
        ..PredictOptions::default()
    };
    let half = solve_half_cycle(&model, &opts, None, &mut collocation::NoObserver).unwrap();
    assert!(
        half.solution.status.is_success(),
        "{:?}",
        half.solution.status
    );
    let c = full_cycle(&model, &half).unwrap();
    let tr = Trajectory {
        times: c.times.clone(),
        states: c.states.clone(),
        controls: c.controls.clone(),
    };
    let open = simulate(
        &model,
        &tr,
        &SimulateOptions {
            strides: 10,
            ..SimulateOptions::default()
        },
    )
    .unwrap();
    // it falls, after walking (not an integrator failure at the start)
    let o = &open.summary;
    assert_eq!(o.outcome, Outcome::Fell, "{}", o.outcome_detail);
    assert!(
        o.strides_completed < 2 && o.simulated_s > 0.25 * c.duration_s,
        "open loop: {} strides, {:.3} s",
        o.strides_completed,
        o.simulated_s
    );
    for controller in [Controller::Lqr, Controller::Pd] {
        let closed = simulate(
            &model,
            &tr,
            &SimulateOptions {
                strides: 10,
                closed_loop: true,
                controller,
                ..SimulateOptions::default()
            },
        )
        .unwrap();
        let s = &closed.summary;
        assert_eq!(s.controller, Some(controller));
        assert_eq!(s.gains.is_some(), controller == Controller::Pd);
        assert_eq!(s.lqr.is_some(), controller == Controller::Lqr);
        assert_eq!(
            s.outcome,
            Outcome::Completed,
            "{controller}: {}",
            s.outcome_detail
        );
        assert_eq!(s.strides_completed, 10);
        for d in &s.deviation {
            assert!(
                d.joint_rms_all_deg < 5.0,
                "{controller}, stride {}: joint-angle RMS {:.2} deg",
                d.cycle,
                d.joint_rms_all_deg
            );
        }
    }
}

/// A 100-node prediction as a simulation reference.
fn prediction(gravity_m_s2: f64, speed_m_s: f64) -> (gaitpred::model::GaitModel, Trajectory) {
    let model = paper_model(gravity_m_s2).unwrap();
    let opts = PredictOptions {
        gravity_m_s2,
        speed_m_s,
        ..PredictOptions::default()
    };
    let half = solve_half_cycle(&model, &opts, None, &mut collocation::NoObserver).unwrap();
    assert!(
        half.solution.status.is_success(),
        "{:?}",
        half.solution.status
    );
    let c = full_cycle(&model, &half).unwrap();
    let tr = Trajectory {
        times: c.times.clone(),
        states: c.states.clone(),
        controls: c.controls.clone(),
    };
    (model, tr)
}

/// The LQR's default weights were chosen on the Earth 1.1 and 1.3 m/s predictions
/// (docs/simulation.md). Here it drives two predictions no weight was chosen on, the Earth
/// prediction at 1.2 m/s and the paper's lunar prediction (a double hop): each walks 10
/// strides, each stride within 5 deg RMS of the prediction over the six joint angles, and the
/// design stabilises the linearised cycle (spectral radius below 1) while the open loop's is
/// above 1 (the open loop falls).
#[test]
fn lqr_walks_ten_strides_of_predictions_its_weights_were_not_chosen_on() {
    for (g, v) in [(9.81, 1.2), (1.62, 1.1)] {
        let (model, tr) = prediction(g, v);
        let s = simulate(
            &model,
            &tr,
            &SimulateOptions {
                strides: 10,
                closed_loop: true,
                ..SimulateOptions::default()
            },
        )
        .unwrap()
        .summary;
        let lqr = s.lqr.as_ref().expect("the default controller is the LQR");
        assert!(
            lqr.converged && lqr.closed_loop_spectral_radius < 1.0,
            "{lqr:?}"
        );
        assert!(lqr.open_loop_spectral_radius > 1.0, "{lqr:?}");
        assert_eq!(s.outcome, Outcome::Completed, "g {g}: {}", s.outcome_detail);
        assert_eq!(s.strides_completed, 10);
        for d in &s.deviation {
            assert!(
                d.joint_rms_all_deg < 5.0,
                "g {g}, stride {}: joint-angle RMS {:.2} deg",
                d.cycle,
                d.joint_rms_all_deg
            );
        }
    }
}

/// The linearisation the LQR is designed on, for the gait model with feet in contact (the
/// stiffest part): `A` and `B` of the backward-Euler step against central differences of the
/// integrator's own step map, every column.
#[test]
fn gait_step_linearisation_matches_finite_differences_of_the_step_map() {
    let model = paper_model(9.81).unwrap();
    let q = model.skeleton.standing_pose();
    let mut x0 = vec![0.0; N_STATES];
    x0[..9].copy_from_slice(&q);
    x0[1] -= 0.006; // soles in the ground
    x0[9] = 1.0; // walking forward
    x0[9 + 3] = 0.5; // right hip flexing
    let lmt = model.muscle_lengths(&x0[..9]);
    for i in 0..N_MUSCLES {
        x0[LCE + i] = model
            .muscle(i)
            .muscle
            .static_fiber_length(lmt[i], 0.2)
            .unwrap_or(1.0);
        x0[ACT + i] = 0.2;
    }
    let u: Vec<f64> = (0..N_MUSCLES).map(|i| 0.1 + 0.03 * i as f64).collect();
    let h = 0.01;
    let settings = collocation::IntegratorSettings {
        step: h,
        order: collocation::BdfOrder::One,
        residual_tolerance: 1e-11,
        step_tolerance: 1e-14,
        ..Default::default()
    };
    let step = |x: &[f64], u: &[f64]| -> Vec<f64> {
        let r = collocation::integrate(
            &model,
            x,
            &[],
            0.0,
            h,
            &settings,
            &mut |_, _| u.to_vec(),
            &mut |_, _| None,
        )
        .unwrap();
        assert_eq!(r.steps, 1, "{:?}", r.stop);
        r.states[1].clone()
    };
    let x1 = step(&x0, &u);
    let lin = collocation::backward_euler_step(&model, &x0, &x1, &u, &[], h).unwrap();
    let check = |fd: Vec<f64>, col: &dyn Fn(usize) -> f64, what: String| {
        for (i, d) in fd.iter().enumerate() {
            let e = col(i);
            assert!(
                (e - d).abs() < 1e-5 * (1.0 + d.abs()),
                "{what}, row {i}: linearisation {e:.6e}, finite difference {d:.6e}"
            );
        }
    };
    for j in 0..N_STATES {
        let e = 1e-6 * (1.0 + x0[j].abs());
        let (mut xp, mut xm) = (x0.clone(), x0.clone());
        xp[j] += e;
        xm[j] -= e;
        let (fp, fm) = (step(&xp, &u), step(&xm, &u));
        let fd = (0..N_STATES).map(|i| (fp[i] - fm[i]) / (2.0 * e)).collect();
        check(fd, &|i| lin.a[(i, j)], format!("A column {j}"));
    }
    for j in 0..N_MUSCLES {
        let e = 1e-6;
        let (mut up, mut um) = (u.clone(), u.clone());
        up[j] += e;
        um[j] -= e;
        let (fp, fm) = (step(&x0, &up), step(&x0, &um));
        let fd = (0..N_STATES).map(|i| (fp[i] - fm[i]) / (2.0 * e)).collect();
        check(fd, &|i| lin.b[(i, j)], format!("B column {j}"));
    }
}

/// A push is an impulse: the speeds jump so that the total horizontal momentum grows by the
/// impulse and the vertical momentum and the coordinates do not change.
#[test]
fn a_push_changes_the_momentum_by_the_impulse() {
    let model = paper_model(9.81).unwrap();
    let mut x = vec![0.0; N_STATES];
    x[..9].copy_from_slice(&model.skeleton.standing_pose());
    x[9] = 1.1;
    x[12] = 0.7;
    x[15] = -0.4;
    let momentum = |x: &[f64]| {
        let st = model.skeleton.body_states(&x[..9], &x[9..18]);
        let mut p = [0.0; 2];
        for (b, s) in st.iter().enumerate() {
            let (m, com, _) = model.skeleton.body_inertia(b);
            let v = s.point(com).velocity;
            p[0] += m * v[0];
            p[1] += m * v[1];
        }
        p
    };
    let y = gaitpred::simulate::push_state(&model, &x, 15.0).unwrap();
    let (p0, p1) = (momentum(&x), momentum(&y));
    assert!((p1[0] - p0[0] - 15.0).abs() < 1e-9, "{p0:?} -> {p1:?}");
    assert!((p1[1] - p0[1]).abs() < 1e-9, "{p0:?} -> {p1:?}");
    assert_eq!(&x[..9], &y[..9]);
    assert_eq!(&x[18..], &y[18..]);
}
