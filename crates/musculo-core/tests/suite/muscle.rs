//! Muscle model tests against closed forms, finite differences and published numbers.

use approx::assert_relative_eq;
use musculo_core::builtin::{paper_leg, table2_row, TABLE2};
use musculo_core::{
    CurveParams, HillMuscle, HillParams, LinearPath, Muscle, MuscleError, MusclePath,
    RigidTendonHill,
};
use num_dual::Dual64;
use proptest::prelude::*;

fn vasti() -> HillMuscle {
    HillMuscle::new(table2_row("vasti").unwrap().hill_params()).unwrap()
}

/// Central finite difference of a scalar function.
fn fd(f: impl Fn(f64) -> f64, x: f64, h: f64) -> f64 {
    (f(x + h) - f(x - h)) / (2.0 * h)
}

/// Derivative of `f` at `x` with a dual number.
fn dual_derivative(f: impl Fn(Dual64) -> Dual64, x: f64) -> f64 {
    f(Dual64::from_re(x).derivative()).eps
}

#[test]
fn isometric_force_at_optimal_length_equals_fmax_elastic_tendon() {
    for row in TABLE2.iter() {
        let m = HillMuscle::new(row.hill_params()).unwrap();
        let p = m.params();
        // Closed form: at lce = 1, v = 0, a = 1 the fibre carries F_max (PEE slack at 1.2+), so the
        // tendon is stretched by u_max L_slack; the muscle-tendon length is then:
        let lmt =
            p.tendon_slack_length_m * (1.0 + p.tendon_strain_at_fmax) + p.optimal_fiber_length_m;
        let lce = m.static_fiber_length(lmt, 1.0).unwrap();
        assert_relative_eq!(lce, 1.0, max_relative = 1e-5);
        let f = m.force(1.0, 0.0, lmt, 1.0);
        assert_relative_eq!(f, row.fmax_n, max_relative = 1e-6);
    }
}

#[test]
fn isometric_force_at_optimal_length_equals_fmax_rigid_tendon() {
    for row in TABLE2.iter() {
        let m = RigidTendonHill::from_hill(&HillMuscle::new(row.hill_params()).unwrap());
        let lmt = row.lslack_m + row.lceopt_m;
        assert!(m.contraction_residual(1.0, 0.0, lmt, 1.0).abs() < 1e-12);
        assert_relative_eq!(m.force(1.0, 0.0, lmt, 1.0), row.fmax_n, max_relative = 1e-6);
        let lce = m.static_fiber_length(lmt, 0.3).unwrap();
        assert_relative_eq!(lce, 1.0, max_relative = 1e-9);
    }
}

#[test]
fn force_length_width_is_table2_width() {
    for row in TABLE2.iter() {
        let c = row.curves();
        let w = row.width_percent / 100.0;
        assert_relative_eq!(c.force_length(1.0), 1.0);
        assert_relative_eq!(
            c.force_length(1.0 + w),
            (-1.0f64).exp(),
            max_relative = 1e-12
        );
        assert_relative_eq!(
            c.force_length(1.0 - w),
            (-1.0f64).exp(),
            max_relative = 1e-12
        );
        assert!(c.force_length(1.0 + 0.9 * w) > (-1.0f64).exp());
    }
}

#[test]
fn force_velocity_zero_at_vmax_continuous_at_zero() {
    let c = CurveParams::with_width(0.6);
    assert!(c.force_velocity(-c.vmax).abs() < 1e-15);
    // value and slope continuous at v = 0
    let e = 1e-9;
    assert_relative_eq!(
        c.force_velocity(-e),
        c.force_velocity(e),
        max_relative = 1e-7
    );
    assert_relative_eq!(c.force_velocity(0.0), 1.0);
    let slope_left = (c.force_velocity(0.0) - c.force_velocity(-1e-6)) / 1e-6;
    let slope_right = (c.force_velocity(1e-6) - c.force_velocity(0.0)) / 1e-6;
    assert_relative_eq!(slope_left, slope_right, max_relative = 1e-4);
    // closed-form slope of Hill's hyperbola at 0: (1 + 1/A)/Vmax
    assert_relative_eq!(
        slope_left,
        (1.0 + 1.0 / c.arel) / c.vmax,
        max_relative = 1e-4
    );
    // eccentric asymptote
    assert!(c.force_velocity(1e6) < c.gmax && c.force_velocity(1e6) > c.gmax - 1e-3);
    // monotone increasing
    let mut prev = c.force_velocity(-c.vmax);
    for i in 1..200 {
        let v = -c.vmax + i as f64 * 0.1;
        let g = c.force_velocity(v);
        assert!(g > prev);
        prev = g;
    }
}

#[test]
fn elastic_elements_carry_no_force_below_slack() {
    let m = vasti();
    let p = m.params().clone();
    // tendon: lmt - lce*Lceopt below L_slack -> no force
    let lce = 1.0;
    let lmt_slack = p.tendon_slack_length_m + lce * p.optimal_fiber_length_m;
    assert_eq!(m.tendon_force_normalised(lce, lmt_slack - 1e-4), 0.0);
    assert_eq!(m.tendon_force_normalised(lce, lmt_slack), 0.0);
    assert!(m.tendon_force_normalised(lce, lmt_slack + 1e-4) > 0.0);
    // PEE
    let c = m.curves();
    assert_eq!(c.parallel_elastic(c.pee_slack - 1e-3), 0.0);
    assert_eq!(c.parallel_elastic(0.5), 0.0);
    assert!(c.parallel_elastic(c.pee_slack + 1e-3) > 0.0);
    // closed form above slack
    let s = 0.02;
    let want = (s / (p.tendon_strain_at_fmax * p.tendon_slack_length_m)).powi(2);
    assert_relative_eq!(
        m.tendon_force_normalised(lce, lmt_slack + s),
        want,
        max_relative = 1e-12
    );
    // tendon force at strain u_max is F_max
    let lmt = lmt_slack + p.tendon_strain_at_fmax * p.tendon_slack_length_m;
    assert_relative_eq!(
        m.force(lce, 0.0, lmt, 0.0),
        p.max_isometric_force_n,
        max_relative = 1e-12
    );
}

#[test]
fn activation_dynamics_closed_form_rates() {
    let c = CurveParams::with_width(1.0);
    // full excitation from rest: da/dt = 1/T_act
    assert_relative_eq!(c.activation_rate(0.0, 1.0), 1.0 / c.t_act);
    // zero excitation: da/dt = -a/T_deact
    assert_relative_eq!(c.activation_rate(0.5, 0.0), -0.5 / c.t_deact);
    // equilibrium a = u
    assert_eq!(c.activation_rate(0.37, 0.37), 0.0);
    // step response, integrated finely, follows 1 - exp(-t/T_act) for u = 1
    let (mut a, dt) = (0.0f64, 1e-6);
    for _ in 0..20_000 {
        a += dt * c.activation_rate(a, 1.0);
    }
    assert_relative_eq!(a, 1.0 - (-0.02f64 / c.t_act).exp(), max_relative = 1e-4);
}

#[test]
fn joint_moments_are_minus_length_derivative_times_force() {
    for pm in paper_leg().unwrap() {
        let angles = [0.3, 0.6, -0.2];
        let mut arms = [0.0; 3];
        pm.path.moment_arms(&angles, &mut arms);
        for j in 0..3 {
            let dl = fd(
                |x| {
                    let mut a = angles;
                    a[j] = x;
                    pm.path.length(&a)
                },
                angles[j],
                1e-6,
            );
            assert_relative_eq!(arms[j], -dl, epsilon = 1e-9);
        }
    }
    // psoas is a hip flexor: positive hip moment arm; hamstrings flex the knee (positive knee arm)
    // and extend the hip (negative hip arm); tibialis anterior dorsiflexes.
    let leg = paper_leg().unwrap();
    let arm = |name: &str, j: usize| {
        let pm = leg.iter().find(|m| m.muscle.name() == name).unwrap();
        let mut a = [0.0; 3];
        pm.path.moment_arms(&[0.0; 3], &mut a);
        a[j]
    };
    assert!(arm("psoas", 0) > 0.0);
    assert!(arm("hamstrings", 1) > 0.0 && arm("hamstrings", 0) < 0.0);
    assert!(arm("vasti", 1) < 0.0);
    assert!(arm("soleus", 2) < 0.0 && arm("tibialis_anterior", 2) > 0.0);
}

#[test]
fn standing_lengths_match_slack_plus_optimal_with_ankle_offset() {
    // Decision in docs/model.md: the paper's a0 refer to a 90 degree ankle angle in standing.
    for row in TABLE2.iter() {
        let reference = row.lslack_m + row.lceopt_m;
        if row.a_ankle_m != 0.0 {
            // with the offset, every ankle muscle is within 6 % (soleus 5.2 %) of L_slack + L_ceopt ...
            assert!(
                (row.standing_length_m() / reference - 1.0).abs() < 0.06,
                "{}",
                row.name
            );
        }
    }
    // ... while read literally, gastrocnemius and soleus would be shorter than their tendons
    // (slack in standing) and tibialis anterior 16 % too long.
    for name in ["gastrocnemius", "soleus"] {
        let r = table2_row(name).unwrap();
        assert!(r.a0_m < r.lslack_m);
    }
}

#[test]
fn volume_weights_match_model_notes() {
    // normalised F_max * L_ceopt weights listed in model-notes section 1
    let want = [0.047, 0.192, 0.103, 0.030, 0.387, 0.051, 0.120, 0.070];
    let leg = paper_leg().unwrap();
    let total: f64 = leg.iter().map(|m| m.muscle.volume_weight()).sum();
    for (m, w) in leg.iter().zip(want) {
        assert!(
            (m.muscle.volume_weight() / total - w).abs() < 0.0015,
            "{}",
            m.muscle.name()
        );
    }
}

#[test]
fn bad_input_is_a_named_error() {
    let mut p = table2_row("glutei").unwrap().hill_params();
    p.max_isometric_force_n = 0.0;
    let e = HillMuscle::new(p.clone()).unwrap_err();
    assert!(matches!(
        e,
        MuscleError::NotPositive {
            field: "max_isometric_force_n",
            ..
        }
    ));
    assert!(e.to_string().contains("glutei") && e.to_string().contains("max_isometric_force_n"));
    p.max_isometric_force_n = -5.0;
    assert!(HillMuscle::new(p.clone()).is_err());
    p.max_isometric_force_n = 100.0;
    p.curves.width = f64::NAN;
    let e = HillMuscle::new(p.clone()).unwrap_err();
    assert!(matches!(e, MuscleError::NotFinite { field: "width", .. }));
    p.curves.width = 0.5;
    p.curves.a_min = 1.0;
    assert!(matches!(
        HillMuscle::new(p.clone()).unwrap_err(),
        MuscleError::OutOfRange { field: "a_min", .. }
    ));
    p.curves.a_min = 0.0;
    p.name = " ".into();
    assert_eq!(HillMuscle::new(p).unwrap_err(), MuscleError::EmptyName);
    assert!(LinearPath::new("x", -0.1, vec![0.0]).is_err());
    assert!(LinearPath::new("x", 0.1, vec![f64::INFINITY]).is_err());
    assert!(RigidTendonHill::new("x", 1.0, 0.0, 0.1, CurveParams::with_width(0.5)).is_err());
    let e = table2_row("biceps").unwrap_err();
    assert!(e.to_string().contains("biceps") && e.to_string().contains("vasti"));
}

fn hill_for_proptest() -> HillParams {
    table2_row("gastrocnemius").unwrap().hill_params()
}

proptest! {
    /// Dual-number derivatives of every residual equal central finite differences (rel. 1e-6).
    #[test]
    fn dual_jacobians_match_finite_differences(
        lce in 0.3f64..1.8, v in -9.0f64..9.0, a in 0.0f64..1.0, u in 0.0f64..1.0,
        stretch in 0.0005f64..0.03,
    ) {
        prop_assume!(v.abs() > 1e-3);
        let m = HillMuscle::new(hill_for_proptest()).unwrap();
        let rigid = RigidTendonHill::from_hill(&m);
        let p = m.params().clone();
        // Central differences straddling the parallel element's slack length, where the curve
        // is only C1 (its curvature jumps from 0 to 2 k), are off by O(h); keep away from it.
        prop_assume!((lce - p.curves.pee_slack).abs() > 1e-3);
        // Rounding error of a central difference: about 1e-16 |r| / h, for residuals r of
        // order 1e3 and steps h of order 1e-6 a few 1e-8; allowed for in `check_fd`.
        let check_fd = |d: f64, f: f64, r0: f64, h: f64| {
            let scale = d.abs().max(f.abs()).max(1e-3);
            let rounding = 1e-14 * (1.0 + r0.abs()) / h;
            assert!(
                (d - f).abs() <= 1e-6 * scale + rounding,
                "dual {d} fd {f} (rounding allowance {rounding:.1e})"
            );
        };
        let lmt = p.tendon_slack_length_m + lce * p.optimal_fiber_length_m + stretch;
        // contraction residuals wrt each argument
        for muscle_is_rigid in [false, true] {
            let r = |x: [Dual64; 4]| if muscle_is_rigid {
                rigid.contraction_residual(x[0], x[1], x[2], x[3])
            } else {
                m.contraction_residual(x[0], x[1], x[2], x[3])
            };
            let x0 = [lce, v, lmt, a];
            for i in 0..4 {
                let mut xd = x0.map(Dual64::from);
                xd[i] = Dual64::from_re(x0[i]).derivative();
                let d = r(xd).eps;
                let r0 = r(x0.map(Dual64::from)).re;
                let h = 1e-5 * x0[i].abs().max(0.1);
                let f = fd(|t| { let mut x = x0.map(Dual64::from); x[i] = Dual64::from(t); r(x).re }, x0[i], h);
                check_fd(d, f, r0, h);
            }
        }
        // activation rate and forces
        let h = 1e-6;
        check_fd(dual_derivative(|x| m.activation_rate(x, Dual64::from(u)), a),
              fd(|x| m.activation_rate(x, u), a, h), m.activation_rate(a, u), h);
        check_fd(dual_derivative(|x| m.activation_rate(Dual64::from(a), x), u),
              fd(|x| m.activation_rate(a, x), u, h), m.activation_rate(a, u), h);
        let h = 1e-7;
        check_fd(dual_derivative(|x| m.force(x, Dual64::from(v), Dual64::from(lmt), Dual64::from(a)), lce),
              fd(|x| m.force(x, v, lmt, a), lce, h), m.force(lce, v, lmt, a), h);
        check_fd(dual_derivative(|x| rigid.force(x, Dual64::from(v), Dual64::from(lmt), Dual64::from(a)), lce),
              fd(|x| rigid.force(x, v, lmt, a), lce, h), rigid.force(lce, v, lmt, a), h);
    }

    /// The contraction residual decreases with fibre velocity (damping > 0): invertible in v.
    #[test]
    fn residual_monotone_in_velocity(lce in 0.4f64..1.6, v in -9.0f64..9.0, a in 0.0f64..1.0) {
        let m = HillMuscle::new(hill_for_proptest()).unwrap();
        let lmt = 0.5;
        let d = dual_derivative(|x| m.contraction_residual(Dual64::from(lce), x, Dual64::from(lmt), Dual64::from(a)), v);
        prop_assert!(d < 0.0);
    }
}

/// The case proptest once found (CI, session 2): the dual derivative is right, the central
/// difference is off by its rounding error (residual of order 1e2..1e3 N over h = 1e-5).
#[test]
fn dual_jacobian_regression_case_from_proptest() {
    let m = HillMuscle::new(hill_for_proptest()).unwrap();
    let p = m.params().clone();
    let (lce, v, a, stretch) = (
        1.2560526567309107,
        -4.189582379169024,
        0.8639036389626544,
        0.0005,
    );
    let lmt = p.tendon_slack_length_m + lce * p.optimal_fiber_length_m + stretch;
    let x0 = [lce, v, lmt, a];
    for i in 0..4 {
        let mut xd = x0.map(Dual64::from);
        xd[i] = Dual64::from_re(x0[i]).derivative();
        let d = m.contraction_residual(xd[0], xd[1], xd[2], xd[3]).eps;
        let r = |t: f64| {
            let mut x = x0;
            x[i] = t;
            m.contraction_residual(x[0], x[1], x[2], x[3])
        };
        // Richardson-extrapolated central differences (fourth order) with a larger step
        // are accurate to about 1e-9 relative here.
        let h = 1e-3 * x0[i].abs().max(0.1);
        let d1 = (r(x0[i] + h) - r(x0[i] - h)) / (2.0 * h);
        let d2 = (r(x0[i] + h / 2.0) - r(x0[i] - h / 2.0)) / h;
        let f = (4.0 * d2 - d1) / 3.0;
        assert!(
            (d - f).abs() <= 1e-7 * d.abs().max(f.abs()).max(1e-3),
            "argument {i}: dual {d} vs Richardson {f}"
        );
    }
}

#[test]
fn a_parameter_override_reads_back_and_changes_only_its_muscle_and_field() {
    use musculo_core::builtin::{HillParam, MuscleOverride, MUSCLE_NAMES};
    // Every muscle and parameter reads back from its own text to the same value.
    for name in MUSCLE_NAMES {
        for param in HillParam::ALL {
            let o = MuscleOverride {
                muscle: name.to_string(),
                param,
                value: 0.1 + 1.0 / 3.0,
            };
            let back: MuscleOverride = o.to_string().parse().unwrap();
            assert_eq!(back, o, "{o}");
        }
    }
    // Applied to the paper's leg: the named field of the named muscle takes the value, every
    // other number of every muscle stays the paper's (Table 2 and the gait2d defaults).
    let paper = paper_leg().unwrap();
    let mut leg = paper_leg().unwrap();
    let overrides: Vec<MuscleOverride> =
        ["soleus.tendon_strain=0.066", " gastrocnemius . fmax = 820 "]
            .iter()
            .map(|t| t.parse().unwrap())
            .collect();
    MuscleOverride::apply_all(&overrides, &mut leg).unwrap();
    for (a, b) in paper.iter().zip(&leg) {
        let (pa, pb) = (a.muscle.params(), b.muscle.params());
        for param in HillParam::ALL {
            let expected = match (pa.name.as_str(), param) {
                ("soleus", HillParam::TendonStrain) => 0.066,
                ("gastrocnemius", HillParam::Fmax) => 820.0,
                _ => param.get(pa),
            };
            assert_eq!(param.get(pb), expected, "{} {}", pa.name, param.name());
        }
        assert_eq!(pa.curves.a_min, pb.curves.a_min);
        assert_eq!(a.path, b.path);
    }
    // The soleus tendon reaches F_max at the new strain: F_SEE/F_max = (x / (S L_slack))^2.
    let sol = leg.iter().find(|m| m.muscle.name() == "soleus").unwrap();
    let ls = sol.muscle.params().tendon_slack_length_m;
    let lmt = ls * 1.066 + 0.055;
    assert_relative_eq!(
        sol.muscle.tendon_force_normalised(1.0, lmt),
        1.0,
        max_relative = 1e-12
    );
    // A later value for the same muscle and field wins; the record is sorted by muscle.
    let all: Vec<MuscleOverride> = [
        "tibialis_anterior.t_act=0.02",
        "soleus.fmax=1000",
        "psoas.width=0.9",
        "soleus.fmax=2000",
    ]
    .iter()
    .map(|t| t.parse().unwrap())
    .collect();
    let texts: Vec<String> = MuscleOverride::effective(&all)
        .iter()
        .map(|o| o.to_string())
        .collect();
    assert_eq!(
        texts,
        [
            "psoas.width=0.9",
            "soleus.fmax=2000",
            "tibialis_anterior.t_act=0.02"
        ]
    );
}

#[test]
fn a_bad_parameter_override_names_what_is_wrong() {
    use musculo_core::builtin::MuscleOverride;
    for (text, needle) in [
        ("soleus.tendon_strain", "NAME.PARAM=VALUE"),
        ("soleus=0.1", "NAME.PARAM=VALUE"),
        ("solius.fmax=100", "unknown muscle 'solius'"),
        ("soleus.fmaxx=100", "unknown parameter 'fmaxx'"),
        ("soleus.fmax=lots", "'lots' is not a number"),
        (
            "soleus.fmax=-5",
            "fmax must be a finite number > 0 (N), got -5",
        ),
        (
            "soleus.t_deact=0",
            "t_deact must be a finite number > 0 (s), got 0",
        ),
        ("soleus.vmax=inf", "vmax must be a finite number > 0"),
        (
            "soleus.lslack=NaN",
            "lslack must be a finite number > 0 (m), got NaN",
        ),
    ] {
        let e = text.parse::<MuscleOverride>().unwrap_err();
        assert!(matches!(e, MuscleError::Override { .. }), "{text}: {e:?}");
        let msg = e.to_string();
        assert!(msg.contains(text) && msg.contains(needle), "{text}: {msg}");
    }
    // A value the parser accepts but the muscle does not: HillMuscle's own validation names it.
    let mut leg = paper_leg().unwrap();
    let o = MuscleOverride {
        muscle: "soleus".into(),
        param: musculo_core::builtin::HillParam::Fmax,
        value: f64::NAN,
    };
    let e = MuscleOverride::apply_all(&[o], &mut leg).unwrap_err();
    assert!(
        e.to_string().contains("soleus") && e.to_string().contains("max_isometric_force_n"),
        "{e}"
    );
}
