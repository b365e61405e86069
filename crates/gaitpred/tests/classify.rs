//! The gait classifier on hand-made contact patterns with known answers (100 nodes a cycle).

use gaitpred::results::{classify, GaitType};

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
