//! EMG-on periods (Perry 1992) and the timing measure of activations against them: checked
//! against closed-form integrals of piecewise-linear activations.

use gaitpred::results::{emg_on_periods, emg_timing_of, parse_emg_periods};

#[test]
fn every_builtin_muscle_has_periods_inside_the_cycle() {
    let p = emg_on_periods();
    for m in musculo_core::builtin::MUSCLE_NAMES {
        let bursts = p.get(m).unwrap_or_else(|| panic!("{m}: no EMG periods"));
        for &(on, off) in bursts {
            assert!(
                (0.0..100.0).contains(&on) && on < off && off <= 100.0,
                "{m}"
            );
        }
    }
    // Perry's tibialis anterior: loading response and all of swing, 0-9 % and 54-100 %
    assert_eq!(p["tibialis_anterior"], vec![(0.0, 9.0), (54.0, 100.0)]);
}

#[test]
fn constant_activation_scores_the_periods_share_of_the_cycle() {
    let pct = [0.0, 100.0];
    let t = emg_timing_of(&pct, &[0.3, 0.3], &[(0.0, 9.0), (54.0, 100.0)]);
    assert!((t.periods_share_of_cycle - 0.55).abs() < 1e-12, "{t:?}");
    assert!(
        (t.activation_share_in_periods - 0.55).abs() < 1e-12,
        "{t:?}"
    );
}

#[test]
fn activation_inside_or_outside_the_periods_scores_one_or_zero() {
    // a triangle on 20-40 %, inside the period 10-50 %
    let pct = [0.0, 20.0, 30.0, 40.0, 100.0];
    let a = [0.0, 0.0, 1.0, 0.0, 0.0];
    let inside = emg_timing_of(&pct, &a, &[(10.0, 50.0)]);
    assert!((inside.activation_share_in_periods - 1.0).abs() < 1e-12);
    let outside = emg_timing_of(&pct, &a, &[(60.0, 90.0)]);
    assert_eq!(outside.activation_share_in_periods, 0.0);
    // the period 30-100 % holds exactly half of the symmetric triangle
    let half = emg_timing_of(&pct, &a, &[(30.0, 100.0)]);
    assert!(
        (half.activation_share_in_periods - 0.5).abs() < 1e-12,
        "{half:?}"
    );
}

#[test]
fn malformed_period_files_get_named_errors() {
    let e = parse_emg_periods("muscle,on_percent,off_percent\nsoleus,52,3\n").unwrap_err();
    assert!(e.to_string().contains("52-3"), "{e}");
    let e = parse_emg_periods("muscle,on_percent,off_percent\nsoleus,x,3\n").unwrap_err();
    assert!(e.to_string().contains("on_percent"), "{e}");
    let e = parse_emg_periods("muscle,on,off\n").unwrap_err();
    assert!(e.to_string().contains("header"), "{e}");
}
