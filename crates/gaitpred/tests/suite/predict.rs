//! The prediction end to end on a reduced problem (fewer nodes than the paper's 100), from the
//! built-in guess: it must converge and pass the physics checks that do not depend on any
//! data: the stride-averaged vertical ground reaction force equals body weight (a consequence of
//! periodicity and the equations of motion, not imposed anywhere), the average speed is the
//! prescribed one, the cycle is periodic (on the NLP's own symmetry rows), and the full cycle's
//! second half is the first with the legs swapped (checked against a swap table written out
//! here). Also: outputs complete, bad input named.

use collocation::Nlp;
use gaitpred::model::paper_model;
use gaitpred::predict::{build_ocp, solve_half_cycle, PredictOptions};
use gaitpred::results::{derive, full_cycle, read_trajectory, write_outputs};
use gaitpred::Error;

/// The paper's model: 50 states, 16 excitations.
const N_STATES: usize = 50;
const N_MUSCLES: usize = 16;

/// The left/right twin of each state of the paper's model, written out: hip_x, hip_y, trunk
/// and their speeds are their own twins; right hip, knee, ankle (3, 4, 5) pair with the left
/// ones (6, 7, 8), likewise their speeds (12-14 with 15-17); the 8 right muscles' fibre
/// lengths (18-25) with the left ones' (26-33), and their activations (34-41 with 42-49).
fn twin(i: usize) -> usize {
    const COORDS: [usize; 9] = [0, 1, 2, 6, 7, 8, 3, 4, 5];
    match i {
        0..=8 => COORDS[i],
        9..=17 => 9 + COORDS[i - 9],
        18..=25 | 34..=41 => i + 8,
        26..=33 | 42..=49 => i - 8,
        _ => unreachable!(),
    }
}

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
    let s = write_outputs(&model, &half, &dir, None).unwrap().summary;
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
    assert!(s.physics.periodicity_residual <= opts.constraint_tolerance);
    assert!(s.max_constraint_violation <= 10.0 * opts.constraint_tolerance);
    assert!(s.cycle_duration_s > 0.4 && s.cycle_duration_s < 4.0);
    // The cycle duration is free (inside its range); at 24 nodes the hamstrings' fibre length
    // touches its floor of 0.1 L_ceopt at one node, which the summary reports.
    assert!(
        !s.warnings.iter().any(|w| w.contains("cycle duration")),
        "{:?}",
        s.warnings
    );
    // Every activation within its bounds, the feet touch the ground at some point.
    assert!(s.peak_activation.values().all(|a| (0.0..=1.0).contains(a)));
    assert!(s.duty_factor > 0.0 && s.peak_vertical_grf_bw > 0.5);
    // Periodicity on the NLP's own rows: the symmetry rows x_{N/2} - S x_0 - (v T/2) e_x,
    // one per state, evaluated at the solver's solution vector.
    let ocp = build_ocp(&model, &opts, None).unwrap();
    let nlp = ocp.transcribe().unwrap();
    let x = &half.solution.nlp.x;
    let mut rows = vec![0.0; nlp.n_constraints()];
    nlp.constraints(x, &mut rows);
    let bounds = nlp.constraint_bounds();
    let names = nlp.constraint_names();
    let sym: Vec<usize> = (0..rows.len())
        .filter(|&r| names[r].starts_with("symmetry"))
        .collect();
    assert_eq!(sym.len(), N_STATES, "symmetry rows");
    for &r in &sym {
        assert_eq!(
            bounds.lower[r], bounds.upper[r],
            "{} is an equality",
            names[r]
        );
        assert!(
            (rows[r] - bounds.lower[r]).abs() <= opts.constraint_tolerance,
            "{}: {} vs {}",
            names[r],
            rows[r],
            bounds.lower[r]
        );
    }
    // The second half of the full cycle is the first with the legs swapped and moved on by
    // half a stride.
    let c = full_cycle(&model, &half).unwrap();
    let n = c.states.len() - 1;
    // Derived quantities against independent routes:
    let d = derive(&model, &c);
    // the centre of mass moves on by one stride per cycle (periodicity, speed condition);
    let com_speed = (d.com_m[n][0] - d.com_m[0][0]) / c.duration_s;
    assert!(
        (com_speed - 1.1).abs() < 1e-6,
        "centre of mass speed {com_speed}"
    );
    // muscle power F (-dL/dt) against backward differences of the reported elongations;
    for k in 1..=n {
        let h = c.times[k] - c.times[k - 1];
        for i in 0..N_MUSCLES {
            let dl = (d.elongation_mm[k][i] - d.elongation_mm[k - 1][i]) / 1000.0 / h;
            let fd = -d.muscle_force_n[k][i] * dl;
            let p = d.muscle_power_w[k][i];
            assert!(
                (fd - p).abs() <= 1e-3 * (1.0 + p.abs()),
                "node {k} muscle {i}: {p} W vs {fd} W"
            );
        }
    }
    // the centre of pressure of a loaded foot lies between its contact points.
    let nq = model.layout().n_dof;
    for k in 0..=n {
        let x = &c.states[k];
        let ff = model.foot_forces(&x[..nq], &x[nq..2 * nq]);
        for (s, foot) in ff.iter().enumerate() {
            let cop = d.cop_x_m[k][s];
            if cop.is_nan() {
                continue;
            }
            let xs: Vec<f64> = foot.points.iter().map(|(p, _)| p[0]).collect();
            let (lo, hi) = xs
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                    (a.min(v), b.max(v))
                });
            assert!(
                cop >= lo - 1e-9 && cop <= hi + 1e-9,
                "node {k} foot {s}: {cop} not in [{lo}, {hi}]"
            );
        }
    }
    let dx = 1.1 * c.duration_s / 2.0;
    for k in 0..=n / 2 {
        for i in 0..N_STATES {
            let want = c.states[k][twin(i)] + if i == 0 { dx } else { 0.0 };
            let got = c.states[k + n / 2][i];
            assert!(
                (want - got).abs() < 1e-9,
                "node {k} state {i}: {got} vs {want}"
            );
        }
        for i in 0..N_MUSCLES {
            let j = (i + 8) % 16;
            assert!(
                (c.controls[k][j] - c.controls[k + n / 2][i]).abs() < 1e-12,
                "node {k} excitation {i}"
            );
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
            Err(Error::InvalidOption { field: f, .. }) => assert_eq!(f, field),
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
    match read_trajectory(&model, &p).unwrap_err() {
        Error::Data {
            path,
            row: None,
            column: Some(c),
            reason,
        } => {
            assert_eq!(path, p);
            // the first column a prediction's file has and this one lacks (an old-style
            // `hip_x` is accepted; the error names the current name)
            assert_eq!(c, "hip_y_m");
            assert!(reason.contains("missing column"), "{reason}");
        }
        e => panic!("expected a data error, got {e}"),
    }
    let absent = dir.join("absent.csv");
    match read_trajectory(&model, &absent).unwrap_err() {
        Error::Io {
            action,
            path,
            source,
        } => {
            assert_eq!((action, path), ("read", absent));
            assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
        }
        e => panic!("expected an I/O error, got {e}"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_solution_on_a_bound_outside_the_paper_is_flagged() {
    // The free Earth optimum at 1.1 m/s has a cycle of about 1.3 s; capped at 1.0 s, the
    // solution sits on that cap, and the summary must say so.
    let g = lowlimb_dyn::EARTH_GRAVITY;
    let model = paper_model(g).unwrap();
    let opts = PredictOptions {
        nodes: 24,
        gravity_m_s2: g,
        speed_m_s: 1.1,
        duration_bounds_s: (0.4, 1.0),
        max_iterations: 2000,
        ..PredictOptions::default()
    };
    let half =
        solve_half_cycle(&model, &opts, None, &mut collocation::NoObserver).expect("valid problem");
    assert!(
        half.solution.status.is_success(),
        "{:?}",
        half.solution.status
    );
    let w = gaitpred::results::hidden_bound_warnings(&model, &opts, &half.solution);
    assert!(
        w.iter().any(|m| m.contains("cycle duration")),
        "T = {} s: {w:?}",
        2.0 * half.solution.duration
    );
}

/// The paper's problem at Earth gravity on 16 nodes without a coarse stage: a few seconds.
fn small_earth_problem() -> (gait::GaitModel, PredictOptions) {
    let g = lowlimb_dyn::EARTH_GRAVITY;
    let opts = PredictOptions {
        nodes: 16,
        coarse_nodes: 0,
        gravity_m_s2: g,
        ..PredictOptions::default()
    };
    (paper_model(g).unwrap(), opts)
}

#[test]
fn multistart_keeps_the_best_successful_start() {
    use gaitpred::predict::solve_multistart;
    let (model, opts) = small_earth_problem();
    let (best, starts) = solve_multistart(&model, &opts, 3, &mut collocation::NoObserver).unwrap();
    assert_eq!(
        starts.iter().map(|s| s.seed).collect::<Vec<_>>(),
        vec![None, Some(1), Some(2)]
    );
    assert!(
        best.solution.status.is_success(),
        "{:?}",
        best.solution.status
    );
    let lowest = starts
        .iter()
        .filter(|s| s.status.is_success())
        .map(|s| s.objective)
        .fold(f64::INFINITY, f64::min);
    assert_eq!(best.solution.objective, lowest);
    // Each start is the plain prediction from its own guess, to the bit (the starts run at
    // once, on fewer evaluation threads each), and the observer sees the starts' iterations
    // and stage ends in start order, as from the three solves one after another.
    let mut together = Recorder::default();
    let (again, _) = solve_multistart(&model, &opts, 3, &mut together).unwrap();
    assert_eq!(again.solution.objective, best.solution.objective);
    let mut one_by_one = Recorder::default();
    for (s, record) in starts.iter().enumerate() {
        let o = PredictOptions {
            guess_seed: (s > 0).then_some(s as u64),
            ..opts.clone()
        };
        let single = solve_half_cycle(&model, &o, None, &mut one_by_one).unwrap();
        assert_eq!(single.solution.objective, record.objective, "start {s}");
    }
    assert!(together.events.len() > 3 * 10, "{}", together.events.len());
    assert_eq!(together.events, one_by_one.events);
    assert!(solve_multistart(&model, &opts, 0, &mut collocation::NoObserver).is_err());
    let bad = PredictOptions {
        threads: Some(0),
        ..opts.clone()
    };
    let e = solve_multistart(&model, &bad, 2, &mut collocation::NoObserver).unwrap_err();
    assert!(e.to_string().contains("threads"), "{e}");
}

/// With goals, the best start is the one of lowest *minimised* objective (here Eq. 35 with
/// exponent 4), not of lowest Eq. 35 (exponent 2, which the record also reports): the two orders
/// differ between the converged starts of this case. The minimised value of the kept start is
/// also the goals' weighted sum recomputed from its trajectory.
#[test]
fn multistart_with_goals_keeps_the_lowest_minimised_objective() {
    use gaitpred::goals::GoalSpec;
    use gaitpred::predict::solve_multistart;
    let (model, opts) = small_earth_problem();
    // 18 nodes: there the four starts' two orders differ (found by trying the small cases).
    let opts = PredictOptions {
        nodes: 18,
        goals: GoalSpec::parse_list("effort^4=1").unwrap(),
        ..opts
    };
    let (best, starts) = solve_multistart(&model, &opts, 4, &mut collocation::NoObserver).unwrap();
    let ok: Vec<_> = starts.iter().filter(|s| s.status.is_success()).collect();
    assert!(!ok.is_empty(), "{starts:?}");
    let lowest = ok.iter().map(|s| s.minimised).fold(f64::INFINITY, f64::min);
    let kept = starts
        .iter()
        .find(|s| s.objective == best.solution.objective)
        .unwrap();
    assert_eq!(kept.minimised, lowest, "{starts:?}");
    // The two orders differ here, so the test tells the rules apart: the successful start of
    // lowest Eq. 35 is not the one kept.
    let lowest_eq35 = ok.iter().map(|s| s.objective).fold(f64::INFINITY, f64::min);
    assert_ne!(kept.objective, lowest_eq35, "{starts:?}");
    let sum: f64 = best.goal_values.iter().map(|v| v.weighted).sum();
    assert!(
        (sum - lowest).abs() <= 1e-9 * lowest,
        "goals {sum} against minimised {lowest}"
    );
    for s in &starts {
        assert_ne!(s.minimised, s.objective, "{s:?}");
    }
}

/// Every iteration (its number and objective) and every stage end an observer sees, and the
/// iterations' whole records.
#[derive(Default)]
struct Recorder {
    events: Vec<(usize, f64, bool)>,
    records: Vec<collocation::IterationRecord>,
}

impl collocation::Observer for Recorder {
    fn on_iteration(&mut self, r: &collocation::IterationRecord) {
        self.events.push((r.iteration, r.objective, false));
        self.records.push(r.clone());
    }
    fn on_finish(&mut self, s: &collocation::NlpSolution) {
        self.events.push((s.iterations, s.objective, true));
    }
}

/// An interrupt (the observer asking for a stop) ends every start of a multi-start with its
/// best iterate: none of them converges, and the result is still there.
#[test]
fn an_interrupt_stops_every_start() {
    use gaitpred::predict::solve_multistart;
    struct StopAt(usize, usize);
    impl collocation::Observer for StopAt {
        fn on_iteration(&mut self, _r: &collocation::IterationRecord) {
            self.0 += 1;
        }
        fn stop_requested(&mut self) -> bool {
            self.0 >= self.1
        }
    }
    let (model, opts) = small_earth_problem();
    let (best, starts) = solve_multistart(&model, &opts, 3, &mut StopAt(0, 3)).unwrap();
    assert!(!starts.is_empty());
    for r in &starts {
        assert_eq!(r.status, gaitpred::predict::Status::Interrupted, "{r:?}");
    }
    assert_eq!(
        best.solution.status,
        collocation::SolveStatus::Interrupted,
        "{:?}",
        best.solution.status
    );
    assert!(best.solution.objective.is_finite());
}

/// A time limit ends every start on its own limit: each start of a multi-start reports
/// `time_limit` (none is turned into `interrupted` by another start's limit) and every start
/// runs, also those that begin after others have ended.
#[test]
fn a_time_limit_ends_each_start_by_itself() {
    use gaitpred::predict::{solve_multistart, Status};
    let (model, opts) = small_earth_problem();
    let opts = PredictOptions {
        time_limit_s: 0.05,
        ..opts
    };
    let (best, starts) = solve_multistart(&model, &opts, 3, &mut collocation::NoObserver).unwrap();
    assert_eq!(
        starts.iter().map(|s| s.seed).collect::<Vec<_>>(),
        vec![None, Some(1), Some(2)]
    );
    for r in &starts {
        assert_eq!(r.status, Status::TimeLimit, "{r:?}");
    }
    assert_eq!(best.solution.status, collocation::SolveStatus::TimeLimit);
    assert!(best.solution.objective.is_finite());
}

/// Gravity continuation: the problem at the continuation's gravity is solved first and the
/// requested one from its optimum, exactly as solving the two by hand (Earth from the built-in
/// guess, then the Moon with that solution as `guess`); the stages say which gravity each
/// solved, and the result is the Moon's problem (its vertical GRF averages the Moon's body
/// weight). A bad continuation gravity is a named error.
#[test]
fn gravity_continuation_is_the_two_solves_in_a_row() {
    let (earth, moon) = (lowlimb_dyn::EARTH_GRAVITY, lowlimb_dyn::MOON_GRAVITY);
    let base = PredictOptions {
        nodes: 16,
        coarse_nodes: 0,
        speed_m_s: 1.1,
        ..PredictOptions::default()
    };
    let moon_model = paper_model(moon).unwrap();
    let opts = PredictOptions {
        gravity_m_s2: moon,
        gravity_continuation_m_s2: Some(earth),
        ..base.clone()
    };
    let cont = solve_half_cycle(&moon_model, &opts, None, &mut collocation::NoObserver).unwrap();
    assert!(
        cont.solution.status.is_success(),
        "{:?}",
        cont.solution.status
    );
    let gravities: Vec<f64> = cont.stages.iter().map(|s| s.gravity_m_s2).collect();
    assert_eq!(gravities, vec![earth, moon]);
    // by hand
    let earth_model = paper_model(earth).unwrap();
    let first = solve_half_cycle(
        &earth_model,
        &PredictOptions {
            gravity_m_s2: earth,
            ..base.clone()
        },
        None,
        &mut collocation::NoObserver,
    )
    .unwrap();
    let by_hand = solve_half_cycle(
        &moon_model,
        &PredictOptions {
            gravity_m_s2: moon,
            ..base.clone()
        },
        Some(first.solution.to_guess()),
        &mut collocation::NoObserver,
    )
    .unwrap();
    assert_eq!(cont.solution.objective, by_hand.solution.objective);
    assert_eq!(cont.solution.duration, by_hand.solution.duration);
    let dir = tmpdir("gravity_continuation");
    let s = write_outputs(&moon_model, &cont, &dir, None)
        .unwrap()
        .summary;
    // (on 16 nodes of a 2.6 s lunar cycle the quadrature is coarse: 5 % off; an Earth gait
    // measured in lunar body weights would be 6 BW)
    assert!(
        (s.physics.mean_vertical_grf_bw - 1.0).abs() <= 0.08,
        "mean vertical GRF {} BW",
        s.physics.mean_vertical_grf_bw
    );
    let _ = std::fs::remove_dir_all(&dir);
    let bad = PredictOptions {
        gravity_continuation_m_s2: Some(f64::NAN),
        ..opts
    };
    match solve_half_cycle(&moon_model, &bad, None, &mut collocation::NoObserver) {
        Err(Error::InvalidOption { field, .. }) => assert_eq!(field, "gravity_continuation"),
        other => panic!("expected InvalidOption, got {:?}", other.map(|_| ())),
    }
}

/// A coarse stage that fails is tried once more on `COARSE_RETRY_EXTRA` more intervals
/// instead of leaving the requested mesh to start from the built-in sketch. The case: the
/// realistic preset's model (`predict::realistic_model`) at 1.1 m/s with Eq. 35 from seed 4,
/// whose 24-node stage fails (the restoration phase finds no acceptable step) while 32 nodes
/// converge (measured 2026-12-25 in `gaitpred predict --gravity earth --speed 1.1 --preset
/// realistic --starts 1 --perturb-seed 4`, whose first stages are this problem; until the
/// restoration phase's proximity weight became IPOPT's, decision 18 of docs/prediction.md,
/// the case was the foot with toes with 8 % tendons at 1.3 m/s, whose 24-node stage now
/// converges).
#[test]
fn a_failed_coarse_stage_is_retried_on_a_finer_mesh() {
    use gaitpred::predict::{Status, COARSE_RETRY_EXTRA};
    let g = lowlimb_dyn::EARTH_GRAVITY;
    let model = gaitpred::predict::realistic_model(g).unwrap();
    let opts = PredictOptions {
        speed_m_s: 1.1,
        gravity_m_s2: g,
        nodes: 40,
        guess_seed: Some(4),
        ..PredictOptions::default()
    };
    let half = solve_half_cycle(&model, &opts, None, &mut collocation::NoObserver).unwrap();
    let stages: Vec<_> = half.stages.iter().map(|s| (s.nodes, s.status)).collect();
    assert_eq!(stages.len(), 3, "{stages:?}");
    assert_eq!(stages[0].0, opts.coarse_nodes);
    assert!(!stages[0].1.is_success(), "{stages:?}");
    assert_eq!(
        stages[1],
        (opts.coarse_nodes + COARSE_RETRY_EXTRA, Status::Converged)
    );
    assert_eq!(stages[2], (40, Status::Converged));
}

/// The longest run of iterations whose steps were taken on the convexified Hessian.
fn longest_convexified_run(records: &[collocation::IterationRecord]) -> usize {
    let (mut longest, mut run) = (0, 0);
    for r in records {
        run = if r.convexified { run + 1 } else { 0 };
        longest = longest.max(run);
    }
    longest
}

/// The convexified fallback's stall rule (`HessianMode::ExactConvexifiedFallback`'s
/// `stall_iterations`): on the coarse problem of the default Earth run (24 nodes, excitations
/// at least 0.02) the fallback without the rule takes 52 steps in a row on the convexified
/// Hessian at the first barrier parameter (measured 2026-12-22); with the rule no run is longer
/// than 30 (here the barrier error does not halve within any run, which would restart the
/// count), because the 31st iteration tries the exact Hessian with larger shifts instead.
#[test]
fn the_stall_rule_ends_a_crawl_on_the_convexified_hessian() {
    use collocation::HessianMode;
    let g = lowlimb_dyn::EARTH_GRAVITY;
    let model = paper_model(g).unwrap();
    let run = |stall_iterations: usize| {
        let opts = PredictOptions {
            nodes: 24,
            min_excitation: 0.02,
            gravity_m_s2: g,
            hessian: HessianMode::ExactConvexifiedFallback {
                above_delta_w: 1.0,
                stall_iterations,
            },
            ..PredictOptions::default()
        };
        let mut rec = Recorder::default();
        let r = solve_half_cycle(&model, &opts, None, &mut rec).unwrap();
        assert!(r.solution.status.is_success(), "{:?}", r.solution.status);
        longest_convexified_run(&rec.records)
    };
    let without = run(0);
    assert!(
        without > 30,
        "the case has no crawl to end: {without} convexified steps in a row"
    );
    let with = run(30);
    assert!(
        with <= 30,
        "{with} convexified steps in a row despite the rule"
    );
}
