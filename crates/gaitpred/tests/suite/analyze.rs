//! Inverse dynamics against the forward model (a simulation's own muscle moments), static
//! optimisation against closed forms and clarabel's own KKT conditions, named errors.

use gaitpred::analyze::{
    inverse_dynamics, read_measured, solve_frame, static_optimisation, FrameProblem,
    StaticOptimisationSettings,
};
use gaitpred::model::paper_model;
use gaitpred::model::GaitModel;
use gaitpred::predict::{solve_half_cycle, PredictOptions};
use gaitpred::results::{derive, full_cycle, Trajectory};
use gaitpred::simulate::{simulate, SimulateOptions};
use gaitpred::Error;

fn scratch(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("gaitpred-analyze-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Inverse dynamics of a forward simulation (open loop, 0.5 s of a 24-node prediction's
/// excitations, integration step `step`) written as OpenSim files and read back as a measured
/// motion: the joint-moment RMS against the muscle moments that drove it, their peak, the root
/// residuals (RMS: horizontal, vertical force, trunk moment), and the static optimisation.
fn replay_and_analyse(step: f64) -> (f64, f64, Vec<f64>, gaitpred::analyze::StaticOptimisation) {
    replay_and_analyse_with(&paper_model(9.81).unwrap(), 0, step)
}

/// [`replay_and_analyse`] with any gait model; `coarse_nodes` of the prediction's coarse start.
fn replay_and_analyse_with<S, M, P, C>(
    model: &GaitModel<S, M, P, C>,
    coarse_nodes: usize,
    step: f64,
) -> (f64, f64, Vec<f64>, gaitpred::analyze::StaticOptimisation)
where
    S: lowlimb_dyn::Skeleton + Clone + 'static,
    M: musculo_core::Muscle + Clone + 'static,
    P: musculo_core::MusclePath + Clone + 'static,
    C: contact::ContactModel + Clone + 'static,
{
    let opts = PredictOptions {
        nodes: 24,
        coarse_nodes,
        gravity_m_s2: 9.81,
        max_iterations: 1000,
        ..PredictOptions::default()
    };
    let half = solve_half_cycle(model, &opts, None, &mut collocation::NoObserver).unwrap();
    let c = full_cycle(model, &half).unwrap();
    let tr = Trajectory {
        times: c.times.clone(),
        states: c.states.clone(),
        controls: c.controls.clone(),
    };
    let sim_opts = SimulateOptions {
        step_s: step,
        ..SimulateOptions::default()
    };
    let sim = simulate(model, &tr, &sim_opts).unwrap();
    let n_keep = (0.5 / step).round() as usize + 1;
    assert!(
        sim.run.states.len() >= n_keep,
        "the simulation covers 0.5 s"
    );
    let mut run = sim.run.clone();
    run.times.truncate(n_keep);
    run.states.truncate(n_keep);
    run.controls.truncate(n_keep);
    let d = derive(model, &run);
    let n = model.layout().n_dof;
    let dir = scratch(&format!("id{}-{n}", (step * 1e6) as usize));
    gaitpred::opensim::write_opensim(model, &run, &dir).unwrap();
    let m = read_measured(model, &dir.join("motion.mot"), Some(&dir.join("grf.mot"))).unwrap();
    assert_eq!(m.times.len(), n_keep);
    let id = inverse_dynamics(model, &m);
    let l = model.layout();
    let (mut sq, mut count, mut peak, mut root_sq) = (0.0, 0usize, 0.0f64, [0.0f64; 3]);
    let skip = (0.005 / step) as usize; // one-sided differences at the ends
    for k in skip..n_keep - skip {
        for (side, leg) in l.legs.iter().enumerate() {
            for (j, c) in [leg.hip, leg.knee, leg.ankle].into_iter().enumerate() {
                let want = d.muscle_moment_nm[k][side][j];
                sq += (id.muscle_generalised_force[k][c] - want).powi(2);
                count += 1;
                peak = peak.max(want.abs());
            }
        }
        let trunk = l.trunk().unwrap();
        for (r, &c) in l.root_translations.iter().chain(&[trunk]).enumerate() {
            root_sq[r] += id.muscle_generalised_force[k][c].powi(2);
        }
    }
    let frames = (n_keep - 2 * skip) as f64;
    let root: Vec<f64> = root_sq.iter().map(|s| (s / frames).sqrt()).collect();
    // net = muscle + passive
    let mut passive = vec![0.0; n];
    let k = n_keep / 2;
    lowlimb_dyn::Skeleton::add_passive_forces(&model.skeleton, &m.q[k], &id.qd[k], &mut passive);
    for (j, p) in passive.iter().enumerate() {
        let diff = id.net_generalised_force[k][j] - id.muscle_generalised_force[k][j];
        assert!((diff - p).abs() < 1e-9);
    }
    let so = static_optimisation(model, &m, &id, &StaticOptimisationSettings::default()).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    ((sq / count as f64).sqrt(), peak, root, so)
}

/// Inverse dynamics returns the muscle moments that drove a simulation, to integration
/// accuracy: the difference shrinks with the integration step (the central differences of the
/// samples against the integrator's own formula), below 2 % of the peak moment at 0.5 ms, with
/// root residuals below 1 % of body weight; static optimisation explains the motion with every
/// frame solved, activations in bounds and reserves small.
#[test]
fn inverse_dynamics_returns_the_moments_that_drove_a_simulation() {
    let (coarse, _, _, _) = replay_and_analyse(1e-3);
    let (fine, peak, root, so) = replay_and_analyse(5e-4);
    eprintln!("inverse dynamics: joint RMS {coarse:.3} N m at 1 ms, {fine:.3} N m at 0.5 ms (peak {peak:.1}); root RMS {root:?}");
    assert!(fine < 0.6 * coarse, "no convergence: {coarse} -> {fine}");
    assert_moments_recovered(fine, peak, &root, &so);
    let a_ok = so
        .activations
        .iter()
        .flatten()
        .all(|a| (-1e-6..=1.0 + 1e-6).contains(a));
    assert!(a_ok);
    let reserve_rms = (so.reserves.iter().flatten().map(|r| r * r).sum::<f64>()
        / (so.reserves.len() * 6) as f64)
        .sqrt();
    eprintln!("static optimisation: reserve RMS {reserve_rms:.4} N m");
    assert!(reserve_rms < 0.02 * peak, "reserves {reserve_rms} N m");
}

/// The same for the foot with toes (11 coordinates, the sole split over hindfoot and toes):
/// the hip, knee and ankle moments that drove a simulation are recovered from its OpenSim files,
/// where each foot's load is a resultant (force, centre of pressure, free torque) applied to the
/// hindfoot. That is exact for every coordinate but the MTP joint: a point of the toes and the
/// point of the hindfoot at the same place move alike under the ankle and every joint above
/// it. (The MTP joint itself is not analysed: which part of a measured load acts on the toes is
/// not known.)
#[test]
fn inverse_dynamics_of_the_foot_with_toes_returns_the_moments_that_drove_a_simulation() {
    let model = gaitpred::model::toes_model(9.81).unwrap();
    let (fine, peak, root, so) = replay_and_analyse_with(&model, 12, 5e-4);
    eprintln!("toes inverse dynamics: joint RMS {fine:.3} N m at 0.5 ms (peak {peak:.1}); root RMS {root:?}");
    assert_moments_recovered(fine, peak, &root, &so);
}

/// The joint moments of a replayed simulation within 2 % of their peak (a motion with real
/// moments, peak above 20 N m), root forces below 1 % of body weight, the trunk moment below
/// 5 % of the peak, every static-optimisation frame solved.
fn assert_moments_recovered(
    fine: f64,
    peak: f64,
    root: &[f64],
    so: &gaitpred::analyze::StaticOptimisation,
) {
    let bw = 9.81 * 70.0;
    assert!(
        peak > 20.0,
        "a motion with real muscle moments (peak {peak})"
    );
    assert!(
        fine < 0.02 * peak,
        "joint moments: RMS {fine} N m against peak {peak}"
    );
    assert!(
        root[0] < 0.01 * bw && root[1] < 0.01 * bw,
        "root forces {root:?}"
    );
    assert!(root[2] < 0.05 * peak, "trunk moment {root:?}");
    assert!(so.unsolved_frames.is_empty(), "{:?}", so.unsolved_frames);
}

/// One joint, one muscle: `min w a^2 + c r^2` s.t. `R (F_p + a F_a) + r = M` has the closed form
/// `a = lambda R F_a / (2 w)`, `r = lambda / (2 c)`, `lambda = (M - R F_p) / (R^2 F_a^2/(2w) +
/// 1/(2c))`; with `M` beyond the muscle's reach `a = 1` and the reserve takes the rest.
#[test]
fn single_muscle_frame_has_the_closed_form_solution() {
    let (r, fa, fp, w, c) = (0.05, 2000.0, 30.0, 0.3, 1.0);
    for m_target in [10.0, 40.0] {
        let p = FrameProblem {
            arms: vec![vec![r]],
            active: vec![fa],
            passive: vec![fp],
            weights: vec![w],
            moments: vec![m_target],
        };
        let s = solve_frame(&p, c).unwrap();
        assert!(s.solved, "{}", s.status);
        let lambda = (m_target - r * fp) / (r * r * fa * fa / (2.0 * w) + 1.0 / (2.0 * c));
        let (a, res) = (lambda * r * fa / (2.0 * w), lambda / (2.0 * c));
        if a <= 1.0 {
            assert!(
                (s.activations[0] - a).abs() < 1e-6,
                "{} vs {a}",
                s.activations[0]
            );
            assert!(
                (s.reserves[0] - res).abs() < 1e-5,
                "{} vs {res}",
                s.reserves[0]
            );
        } else {
            // bound active: a = 1, reserve = the rest
            assert!((s.activations[0] - 1.0).abs() < 1e-6);
            let rest = m_target - r * (fp + fa);
            assert!(
                (s.reserves[0] - rest).abs() < 1e-5,
                "{} vs {rest}",
                s.reserves[0]
            );
        }
    }
}

/// A frame with several muscles and joints: clarabel's primal and dual solution satisfy the
/// QP's KKT conditions (stationarity `P x + A^T z = 0`, the moment equalities, bounds and
/// complementarity), recomputed here from the problem data.
#[test]
fn frame_solution_satisfies_the_kkt_conditions() {
    let arms = vec![
        vec![0.05, -0.04, 0.03, 0.0, 0.0],
        vec![0.0, 0.03, -0.05, 0.04, 0.0],
        vec![0.0, 0.0, 0.0, -0.04, 0.05],
    ];
    let p = FrameProblem {
        arms: arms.clone(),
        active: vec![1500.0, 3000.0, 800.0, 2500.0, 1200.0],
        passive: vec![10.0, 0.0, 40.0, 5.0, 0.0],
        weights: vec![0.2, 0.4, 0.1, 0.35, 0.15],
        moments: vec![30.0, -20.0, 45.0],
    };
    let c = 1.0;
    let s = solve_frame(&p, c).unwrap();
    assert!(s.solved);
    let (nj, nm) = (3, 5);
    let x: Vec<f64> = s.activations.iter().chain(&s.reserves).copied().collect();
    let z = &s.duals;
    // stationarity per variable
    for i in 0..nm {
        let mut g = 2.0 * p.weights[i] * x[i];
        for j in 0..nj {
            g += arms[j][i] * p.active[i] * z[j];
        }
        g += -z[nj + i] + z[nj + nm + i];
        assert!(g.abs() < 1e-6, "muscle {i}: {g}");
    }
    for j in 0..nj {
        assert!((2.0 * c * x[nm + j] + z[j]).abs() < 1e-6);
        let produced: f64 = (0..nm)
            .map(|i| arms[j][i] * (p.passive[i] + x[i] * p.active[i]))
            .sum::<f64>()
            + x[nm + j];
        assert!((produced - p.moments[j]).abs() < 1e-6, "joint {j}");
    }
    for i in 0..nm {
        assert!(x[i] > -1e-8 && x[i] < 1.0 + 1e-8);
        assert!(z[nj + i] >= -1e-9 && z[nj + nm + i] >= -1e-9);
        assert!((z[nj + i] * x[i]).abs() < 1e-6);
        assert!((z[nj + nm + i] * (1.0 - x[i])).abs() < 1e-6);
    }
    // some muscle is at a bound, so the bounds mattered
    assert!(
        x[..nm].iter().any(|a| *a < 1e-6 || *a > 1.0 - 1e-6),
        "{x:?}"
    );
}

#[test]
fn bad_input_is_named() {
    let model = paper_model(9.81).unwrap();
    let dir = scratch("bad");
    let p = dir.join("m.mot");
    std::fs::write(
        &p,
        "motion\nversion=1\nnRows=3\nnColumns=2\ninDegrees=yes\nendheader\ntime\thip_x\n0\t0\n0.1\t0.1\n0.2\t0.2\n",
    )
    .unwrap();
    match read_measured(&model, &p, None).unwrap_err() {
        Error::Data { column, .. } => assert_eq!(column.as_deref(), Some("hip_y")),
        e => panic!("{e}"),
    }
    let e = static_optimisation(
        &model,
        &gaitpred::analyze::Measured {
            times: vec![],
            q: vec![],
            loads: vec![],
        },
        &gaitpred::analyze::InverseDynamics {
            times: vec![],
            qd: vec![],
            muscle_generalised_force: vec![],
            net_generalised_force: vec![],
        },
        &StaticOptimisationSettings {
            reserve_weight: -1.0,
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("reserve-weight"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Heel strikes are the upward crossings of 2 % body weight, interpolated between frames; the
/// cycle percent runs 0-100 % between consecutive strikes and is absent outside them.
#[test]
fn heel_strikes_and_cycle_percent_follow_the_vertical_force() {
    use gaitpred::analyze::{cycle_percent, heel_strikes, FootLoad, Measured};
    let bw = 700.0;
    // vertical force of the right foot: 100 N ramps rising from 0 at t = 0.1 and t = 1.1, off
    // in between (a square-ish wave), sampled every 0.05 s
    let times: Vec<f64> = (0..=40).map(|k| 0.05 * k as f64).collect();
    let fy = |t: f64| {
        let p = t.rem_euclid(1.0);
        if (0.1..0.6).contains(&p) {
            1000.0 * (p - 0.1)
        } else {
            0.0
        }
    };
    let m = Measured {
        times: times.clone(),
        q: vec![vec![0.0; 9]; times.len()],
        loads: times
            .iter()
            .map(|&t| {
                vec![
                    FootLoad {
                        force: [0.0, fy(t)],
                        ..FootLoad::default()
                    },
                    FootLoad::default(),
                ]
            })
            .collect(),
    };
    // 2 % of 700 N = 14 N, reached 0.014 s after each ramp starts; the samples at 0.10 (0 N)
    // and 0.15 (50 N) bracket it, and linear interpolation of the linear ramp is exact
    let s = heel_strikes(&m, 0, bw);
    assert_eq!(s.len(), 2, "{s:?}");
    for (got, want) in s.iter().zip([0.114, 1.114]) {
        assert!((got - want).abs() < 1e-9, "{got} vs {want}");
    }
    assert!(heel_strikes(&m, 1, bw).is_empty());
    let pct = cycle_percent(&times, &s);
    assert_eq!(pct[0], None);
    assert!((pct[12].unwrap() - 100.0 * (0.6 - 0.114)).abs() < 1e-9);
    assert_eq!(pct[30], None);
}
