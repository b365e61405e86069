//! The gait constraints change the gait where the free optimum is another one: at Earth
//! gravity and 1.1 m/s the free optimum is a walk, so `Run` must create a flight phase; at the
//! Moon it is a run, so `Walk` (with the paper's 1 s cycle) must keep load on the feet at every
//! node. The support is recomputed here from the contact forces of the solved states.

use gaitpred::model::paper_model;
use gaitpred::predict::{
    solve_half_cycle, GaitConstraint, PredictOptions, RUN_MAX_SUPPORT_BW, WALK_MIN_SUPPORT_BW,
};
use gaitpred::results::{derive, full_cycle, summarize, GaitType};

/// Total vertical force of both feet over body weight at each node of the full cycle.
fn support_bw(g: f64, opts: &PredictOptions) -> (Vec<f64>, gaitpred::results::Summary) {
    let model = paper_model(g).unwrap();
    let half = solve_half_cycle(&model, opts, None, &mut collocation::NoObserver).unwrap();
    assert!(
        half.solution.status.is_success(),
        "{:?}",
        half.solution.status
    );
    let c = full_cycle(&model, &half).unwrap();
    let d = derive(&model, &c);
    let s = summarize(&model, &half, &c, &d);
    let n = model.layout().n_dof;
    let bw = 70.0 * g;
    let support = c
        .states
        .iter()
        .map(|x| {
            let f = model.foot_forces(&x[..n], &x[n..2 * n]);
            (f[0].total[1] + f[1].total[1]) / bw
        })
        .collect();
    (support, s)
}

#[test]
fn the_run_constraint_makes_a_flight_phase_at_earth_gravity() {
    let g = lowlimb_dyn::EARTH_GRAVITY;
    let opts = PredictOptions {
        nodes: 24,
        gravity_m_s2: g,
        gait: GaitConstraint::Run,
        ..PredictOptions::default()
    };
    let (support, s) = support_bw(g, &opts);
    let least = support.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(
        least <= RUN_MAX_SUPPORT_BW + 1e-4,
        "least support {least} BW"
    );
    assert_eq!(s.gait, GaitType::Run, "flight {}", s.flight_fraction);
    assert!(s.flight_fraction > 0.0);
}

#[test]
fn the_walk_constraint_keeps_load_on_the_feet_on_the_moon() {
    let g = lowlimb_dyn::MOON_GRAVITY;
    let opts = PredictOptions {
        nodes: 24,
        gravity_m_s2: g,
        gait: GaitConstraint::Walk,
        cycle_duration_s: Some(1.0),
        ..PredictOptions::default()
    };
    let (support, s) = support_bw(g, &opts);
    for (k, f) in support.iter().enumerate() {
        assert!(*f >= WALK_MIN_SUPPORT_BW - 1e-4, "node {k}: {f} BW");
    }
    assert_eq!(s.flight_fraction, 0.0);
    assert!(
        (s.cycle_duration_s - 1.0).abs() < 1e-12,
        "T = {}",
        s.cycle_duration_s
    );
}

#[test]
fn without_imposed_symmetry_the_symmetric_walk_is_an_optimum_at_earth_gravity() {
    use gaitpred::predict::Symmetry;
    let g = lowlimb_dyn::EARTH_GRAVITY;
    let model = paper_model(g).unwrap();
    // From the symmetric optimum (the half cycle with the mirror condition, 24 nodes), the full
    // cycle without it: the symmetric gait is found again as an optimum of the problem that
    // does not impose it. (Straight from the built-in sketch the 24-node full-cycle solve
    // depends on its path: it converged to a symmetric walk, then, with second derivatives
    // that differ only by rounding, stopped at the iteration limit; from a 12-node coarse start
    // it found an asymmetric optimum.)
    let symmetric = PredictOptions {
        nodes: 24,
        coarse_nodes: 0,
        gravity_m_s2: g,
        ..PredictOptions::default()
    };
    let sym = solve_half_cycle(&model, &symmetric, None, &mut collocation::NoObserver).unwrap();
    assert!(
        sym.solution.status.is_success(),
        "{:?}",
        sym.solution.status
    );
    let sc = full_cycle(&model, &sym).unwrap();
    let guess = gaitpred::predict::guess_from_full_cycle(
        model.layout(),
        &sc.states,
        &sc.controls,
        sc.duration_s,
        Symmetry::None,
    )
    .unwrap();
    let opts = PredictOptions {
        symmetry: Symmetry::None,
        ..symmetric
    };
    let half = solve_half_cycle(&model, &opts, Some(guess), &mut collocation::NoObserver).unwrap();
    assert!(
        half.solution.status.is_success(),
        "{:?}",
        half.solution.status
    );
    // The full cycle is solved: 24 intervals, not 12.
    assert_eq!(half.solution.states.len(), 25);
    let c = full_cycle(&model, &half).unwrap();
    let d = derive(&model, &c);
    let s = summarize(&model, &half, &c, &d);
    assert_eq!(s.gait, GaitType::Walk);
    let lag = s.contact.phase_lag.expect("one contact per foot");
    assert!((lag - 0.5).abs() <= 1.0 / 24.0 + 1e-12, "phase lag {lag}");
    // Symmetry emerged: each right joint angle repeats as the left one half a cycle later.
    let l = model.layout();
    let mut worst: f64 = 0.0;
    for k in 0..24 {
        let (x, y) = (&c.states[k], &c.states[(k + 12) % 24]);
        for (jr, jl) in [
            (l.legs[0].hip, l.legs[1].hip),
            (l.legs[0].knee, l.legs[1].knee),
            (l.legs[0].ankle, l.legs[1].ankle),
        ] {
            worst = worst.max((x[jr] - y[jl]).abs().to_degrees());
        }
    }
    assert!(worst < 2.0, "largest left/right difference {worst} deg");
}
