//! The gait classifier and the heel-rise measure on hand-made patterns with known answers
//! (100 nodes a cycle), and the foot pitch against the kinematic chain's closed form.

use gaitpred::results::{classify, heel_rise_percent, GaitType, HEEL_RISE_PITCH_DEG};

/// A foot loaded on the node intervals `[a, b)` (fractions of the cycle, wrapping).
fn foot(intervals: &[(f64, f64)]) -> Vec<bool> {
    (0..100)
        .map(|k| {
            let t = k as f64 / 100.0;
            intervals.iter().any(|&(a, b)| {
                if a <= b {
                    t >= a && t < b
                } else {
                    t >= a || t < b
                }
            })
        })
        .collect()
}

#[test]
fn walk_run_skip_gallop_and_others() {
    // Walk: each foot 60 % of the cycle, half a cycle apart: 10 % double support twice.
    let (g, p) = classify([&foot(&[(0.0, 0.6)]), &foot(&[(0.5, 0.1)])]);
    assert_eq!(g, GaitType::Walk);
    assert_eq!(p.contacts, [1, 1]);
    assert!((p.double_support - 0.2).abs() < 1e-12 && p.flight == 0.0);
    assert!((p.phase_lag.unwrap() - 0.5).abs() < 1e-12);
    // Run: each foot 30 %, half a cycle apart: two flights of 20 %.
    let (g, p) = classify([&foot(&[(0.0, 0.3)]), &foot(&[(0.5, 0.8)])]);
    assert_eq!(g, GaitType::Run);
    assert_eq!(p.flight_phases, 2);
    assert!((p.flight - 0.4).abs() < 1e-12);
    // Skip (bilateral): right, right, left, left with flights between the contacts.
    let (g, p) = classify([
        &foot(&[(0.0, 0.15), (0.25, 0.4)]),
        &foot(&[(0.5, 0.65), (0.75, 0.9)]),
    ]);
    assert_eq!(g, GaitType::Skip);
    assert_eq!(p.contacts, [2, 2]);
    assert_eq!(p.phase_lag, None);
    // Gallop (unilateral skip): right then left a fifth of a cycle later, then one long flight.
    let (g, p) = classify([&foot(&[(0.0, 0.25)]), &foot(&[(0.2, 0.45)])]);
    assert_eq!(g, GaitType::Gallop);
    assert_eq!(p.flight_phases, 1);
    assert!((p.phase_lag.unwrap() - 0.2).abs() < 1e-12);
    // Flight and double support in one cycle, the feet nearly half a cycle apart: other.
    let (g, p) = classify([&foot(&[(0.0, 0.5)]), &foot(&[(0.45, 0.9)])]);
    assert_eq!(g, GaitType::Other);
    assert!(p.double_support > 0.0 && p.flight > 0.0);
    // A foot that never lifts: no touch-down at all.
    let (g, p) = classify([&[true; 100], &foot(&[(0.5, 0.8)])]);
    assert_eq!(g, GaitType::Other);
    assert_eq!(p.contacts, [0, 1]);
}

#[test]
fn alternating_double_contacts_are_not_a_skip() {
    // Two strides in one cycle (right, left, right, left with flights): two contacts per foot,
    // but alternating, so not bilateral skipping.
    let (g, p) = classify([
        &foot(&[(0.0, 0.15), (0.5, 0.65)]),
        &foot(&[(0.25, 0.4), (0.75, 0.9)]),
    ]);
    assert_eq!(p.contacts, [2, 2]);
    assert_ne!(g, GaitType::Skip);
    // A run whose stance dips below the threshold for one node: two contacts per foot without
    // a flight before the second, not a skip either.
    let (g, _) = classify([
        &foot(&[(0.0, 0.14), (0.15, 0.3)]),
        &foot(&[(0.5, 0.64), (0.65, 0.8)]),
    ]);
    assert_ne!(g, GaitType::Skip);
}

#[test]
fn heel_rise_is_the_first_loaded_node_pitched_heel_up() {
    // Loaded 0-60 %, flat until 30 %, then heel up 1 deg per node: -5 deg is passed at 36 %
    // (pitch -6 deg), not at 35 % (-5 deg is not beyond the threshold).
    let vertical: Vec<f64> = (0..100).map(|k| if k < 60 { 1.0 } else { 0.0 }).collect();
    let pitch: Vec<f64> = (0..100)
        .map(|k| if k < 30 { 0.0 } else { -((k - 30) as f64) })
        .collect();
    assert_eq!(HEEL_RISE_PITCH_DEG, 5.0);
    assert_eq!(heel_rise_percent(&pitch, &vertical), Some(36.0));
    // Heel up only in swing (the foot unloaded from 35 %): no heel rise while loaded.
    let early_off: Vec<f64> = (0..100).map(|k| if k < 35 { 1.0 } else { 0.0 }).collect();
    assert_eq!(heel_rise_percent(&pitch, &early_off), None);
    // A foot landing heel-up (toe strike) rises at once; one below the contact threshold
    // (0.01 BW) is not loaded.
    assert_eq!(heel_rise_percent(&[-10.0; 100], &vertical), Some(0.0));
    assert_eq!(heel_rise_percent(&[-10.0; 100], &[0.01; 100]), None);
    // Toes up (positive pitch, the foot landing on its heel) is not a heel rise.
    assert_eq!(heel_rise_percent(&[10.0; 100], &vertical), None);
}

/// The derived foot pitch of both legs at standing and at a pose whose foot angle follows from
/// the chain foot = trunk + hip - knee + ankle (lowlimb_dyn's sign conventions).
fn check_foot_pitch<S, M, P, C>(model: &gaitpred::model::GaitModel<S, M, P, C>, stand: Vec<f64>)
where
    S: lowlimb_dyn::Skeleton,
    M: musculo_core::Muscle,
    P: musculo_core::MusclePath,
    C: contact::ContactModel,
{
    let layout = model.layout().clone();
    let legs = model.skeleton.legs();
    let mut bent = stand.clone();
    bent[2] += 0.1; // trunk leaning back
    let (r, l) = (&legs[0], &legs[1]);
    bent[r.hip] -= 0.05;
    bent[r.knee] += 0.2;
    bent[r.ankle] -= 0.1;
    bent[l.ankle] += 0.3;
    let state = |q: &Vec<f64>| {
        let mut x = vec![0.0; layout.n_states()];
        x[..q.len()].copy_from_slice(q);
        x
    };
    let states = vec![state(&stand), state(&bent), state(&stand)];
    let cycle = gaitpred::results::FullCycle {
        duration_s: 1.0,
        times: vec![0.0, 0.5, 1.0],
        controls: vec![vec![0.0; layout.n_muscles()]; 3],
        states,
        speed_m_s: 1.1,
        rotated_by: 0,
        periodic: true,
        layout,
    };
    let d = gaitpred::results::derive(model, &cycle);
    for leg in 0..2 {
        assert!(
            d.foot_pitch_deg[0][leg].abs() < 1e-9,
            "{:?}",
            d.foot_pitch_deg[0]
        );
    }
    let want_r = (0.1f64 - 0.05 - 0.2 - 0.1).to_degrees();
    let want_l = (0.1f64 + 0.3).to_degrees();
    assert!(
        (d.foot_pitch_deg[1][0] - want_r).abs() < 1e-9,
        "{:?}",
        d.foot_pitch_deg[1]
    );
    assert!(
        (d.foot_pitch_deg[1][1] - want_l).abs() < 1e-9,
        "{:?}",
        d.foot_pitch_deg[1]
    );
}

#[test]
fn the_foot_pitch_follows_the_kinematic_chain_with_either_foot() {
    let paper = gaitpred::model::paper_model(9.81).unwrap();
    check_foot_pitch(&paper, paper.skeleton.standing_pose());
    let toes = gaitpred::model::toes_model(9.81).unwrap();
    check_foot_pitch(&toes, toes.skeleton.standing_pose());
}
