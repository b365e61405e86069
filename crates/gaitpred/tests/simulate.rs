//! Forward simulation: a passive model falls onto its soles without sinking through them;
//! replaying a prediction open loop follows it better the finer the prediction's mesh (the
//! collocation error); bad input files give named errors.

use gaitpred::model::{paper_model, ACT, LCE, N_MUSCLES, N_STATES};
use gaitpred::predict::{solve_half_cycle, PredictOptions};
use gaitpred::results::{full_cycle, Trajectory};
use gaitpred::simulate::{simulate, Reference, SimulateOptions};
use lowlimb_dyn::{Body, Skeleton};
use musculo_core::Muscle;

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
    let c = full_cycle(&model, &half);
    let tr = Trajectory {
        times: c.times.clone(),
        states: c.states.clone(),
        controls: c.controls.clone(),
    };
    let r = Reference::new(&tr).unwrap();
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
    // (The closed loop is reported, not asserted: its default gains were chosen on the
    // 100-node Earth prediction, and on this 32-node one it does not track better; see
    // docs/simulation.md.)
    assert!(fine_closed.is_finite());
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
    assert!(e.contains("--step"), "{e}");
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
    assert!(e.contains("--strides"), "{e}");
    let short = Trajectory {
        times: vec![0.0],
        states: vec![vec![0.0; N_STATES]],
        controls: vec![vec![0.0; N_MUSCLES]],
    };
    let e = simulate(&model, &short, &SimulateOptions::default())
        .err()
        .unwrap();
    assert!(e.contains("at least 2 rows"), "{e}");
    let ragged = Trajectory {
        times: vec![0.0, 1.0],
        states: vec![vec![0.0; N_STATES], vec![0.0; 3]],
        controls: vec![vec![0.0; N_MUSCLES]; 2],
    };
    let e = simulate(&model, &ragged, &SimulateOptions::default())
        .err()
        .unwrap();
    assert!(e.contains("row 1"), "{e}");
    // CSV problems: a valid file written by the CSV writer, then corrupted.
    let dir = std::env::temp_dir().join(format!("gaitpred-sim-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let g = gaitpred::predict::builtin_guess(&model, &PredictOptions::default());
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
    };
    let d = gaitpred::results::derive(&model, &cyc);
    let text = gaitpred::results::trajectory_csv(&model, &cyc, &d);
    let p = dir.join("t.csv");
    std::fs::write(&p, &text).unwrap();
    assert!(gaitpred::results::read_trajectory(&model, &p).is_ok());
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "excitation_vasti_r")
        .unwrap();
    let corrupt = |f: &dyn Fn(&mut Vec<String>)| -> String {
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        let mut cells: Vec<String> = lines[2].split(',').map(String::from).collect();
        f(&mut cells);
        lines[2] = cells.join(",");
        std::fs::write(&p, lines.join("\n")).unwrap();
        gaitpred::results::read_trajectory(&model, &p).unwrap_err()
    };
    let e = corrupt(&|c| {
        c.pop();
    });
    assert!(e.contains("row 2") && e.contains("fields"), "{e}");
    let e = corrupt(&|c| c[col] = "1.5".into());
    assert!(
        e.contains("excitation_vasti_r") && e.contains("outside [0, 1]"),
        "{e}"
    );
    let e = corrupt(&|c| c[col] = "NaN".into());
    assert!(
        e.contains("excitation_vasti_r") && e.contains("non-finite"),
        "{e}"
    );
    let e = corrupt(&|c| c[col] = "abc".into());
    assert!(e.contains("not a number"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The headline of docs/simulation.md: the default Earth prediction (100 nodes, 1.1 m/s) falls
/// within two cycles open loop, and walks 10 strides closed loop with the default gains, each
/// stride within 5 deg RMS of the prediction over the six joint angles.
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
    let c = full_cycle(&model, &half);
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
    assert!(
        open.summary.strides_completed < 2,
        "open loop walked {}",
        open.summary.strides_completed
    );
    let closed = simulate(
        &model,
        &tr,
        &SimulateOptions {
            strides: 10,
            closed_loop: true,
            ..SimulateOptions::default()
        },
    )
    .unwrap();
    let s = &closed.summary;
    assert_eq!(s.outcome, "completed", "{}", s.outcome_detail);
    assert_eq!(s.strides_completed, 10);
    for d in &s.deviation {
        assert!(
            d.joint_rms_all_deg < 5.0,
            "stride {}: joint-angle RMS {:.2} deg",
            d.cycle,
            d.joint_rms_all_deg
        );
    }
}
