//! The prediction end to end on a reduced problem (fewer nodes than the paper's 100), from the
//! built-in guess: it must converge and pass the physics checks that do not depend on any
//! data: the stride-averaged vertical ground reaction force equals body weight (a consequence of
//! periodicity and the equations of motion, not imposed anywhere), the average speed is the
//! prescribed one, the cycle is periodic. Also: outputs complete, bad input named.

use gaitpred::model::{paper_model, N_MUSCLES, N_STATES};
use gaitpred::predict::{mirror, solve_half_cycle, PredictError, PredictOptions};
use gaitpred::results::{full_cycle, read_trajectory, write_outputs};

fn tmpdir(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("gaitpred-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn reduced_earth_prediction_passes_physics_checks() {
    let g = lowlimb_dyn::EARTH_GRAVITY;
    let model = paper_model(g).unwrap();
    let opts = PredictOptions {
        nodes: 24,
        gravity_m_s2: g,
        speed_m_s: 1.1,
        max_iterations: 2000,
        ..PredictOptions::default()
    };
    let half =
        solve_half_cycle(&model, &opts, None, &mut collocation::NoObserver).expect("valid problem");
    assert_eq!(
        half.solution.status,
        collocation::SolveStatus::Converged,
        "after {} iterations",
        half.solution.nlp.iterations
    );
    // Newton near the solution: over the last iterations the dual infeasibility falls by at
    // least a factor of ten in one step (a linearly converging solver, as this one was before,
    // reduced it by about 1 % per iteration).
    let du: Vec<f64> = half
        .solution
        .nlp
        .history
        .iter()
        .rev()
        .take(4)
        .map(|r| r.dual_infeasibility)
        .collect();
    let best_ratio = du
        .windows(2)
        .map(|w| w[0] / w[1].max(f64::MIN_POSITIVE))
        .fold(f64::INFINITY, f64::min);
    assert!(
        best_ratio <= 0.1,
        "last dual infeasibilities (newest first) {du:?}"
    );
    let dir = tmpdir("reduced");
    let s = write_outputs(&model, &half, &dir).unwrap().summary;
    // Physics checks (docs/validation.md).
    assert!(
        (s.physics.mean_vertical_grf_bw - 1.0).abs() <= 0.02,
        "mean vertical GRF {} BW",
        s.physics.mean_vertical_grf_bw
    );
    assert!(
        (s.physics.average_speed_m_s - 1.1).abs() < 1e-6,
        "average speed {}",
        s.physics.average_speed_m_s
    );
    assert!(s.physics.periodicity_residual < 1e-6);
    assert!(s.max_constraint_violation <= 10.0 * opts.constraint_tolerance);
    assert!(s.cycle_duration_s > 0.4 && s.cycle_duration_s < 4.0);
    // Every activation within its bounds, the feet touch the ground at some point.
    assert!(s.peak_activation.values().all(|a| (0.0..=1.0).contains(a)));
    assert!(s.duty_factor > 0.0 && s.peak_vertical_grf_bw > 0.5);
    // The second half of the full cycle is the mirror image of the first.
    let c = full_cycle(&model, &half);
    let n = c.states.len() - 1;
    let dx = 1.1 * c.duration_s / 2.0;
    for k in 0..=n / 2 {
        let m = mirror(&c.states[k], dx);
        for (i, (a, b)) in m.iter().zip(&c.states[k + n / 2]).enumerate() {
            assert!((a - b).abs() < 1e-9, "node {k} state {i}");
        }
    }
    // trajectory.csv: one row per node, read back equal to the solution.
    let tr = read_trajectory(&model, &dir.join("trajectory.csv")).unwrap();
    assert_eq!(tr.states.len(), opts.nodes + 1);
    for k in 0..=n {
        for i in 0..N_STATES {
            assert!(
                (tr.states[k][i] - c.states[k][i]).abs() <= 1e-8 * (1.0 + c.states[k][i].abs())
            );
        }
        assert_eq!(tr.controls[k].len(), N_MUSCLES);
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert!(json["winter_agreement"]["knee_flexion"]["correlation"].is_number());
    assert_eq!(json["status"], s.status.as_str());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_options_are_named_errors() {
    let model = paper_model(9.81).unwrap();
    let cases: [(PredictOptions, &str); 5] = [
        (
            PredictOptions {
                speed_m_s: -1.0,
                ..Default::default()
            },
            "speed",
        ),
        (
            PredictOptions {
                speed_m_s: f64::NAN,
                ..Default::default()
            },
            "speed",
        ),
        (
            PredictOptions {
                nodes: 31,
                ..Default::default()
            },
            "nodes",
        ),
        (
            PredictOptions {
                exponent: 0.0,
                ..Default::default()
            },
            "exponent",
        ),
        (
            PredictOptions {
                gravity_m_s2: f64::INFINITY,
                ..Default::default()
            },
            "gravity",
        ),
    ];
    for (opts, field) in cases {
        match solve_half_cycle(&model, &opts, None, &mut collocation::NoObserver) {
            Err(e @ PredictError::InvalidOption { .. }) => {
                let msg = e.to_string();
                assert!(msg.contains(field), "{msg}");
            }
            other => panic!(
                "{field}: expected InvalidOption, got {:?}",
                other.map(|_| ())
            ),
        }
    }
}

#[test]
fn malformed_trajectory_files_are_named_errors() {
    let model = paper_model(9.81).unwrap();
    let dir = tmpdir("malformed");
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("t.csv");
    std::fs::write(&p, "time_s,hip_x\n0,0\n").unwrap();
    let e = read_trajectory(&model, &p).unwrap_err();
    assert!(e.contains("missing column"), "{e}");
    let e = read_trajectory(&model, &dir.join("absent.csv")).unwrap_err();
    assert!(e.contains("cannot read"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
