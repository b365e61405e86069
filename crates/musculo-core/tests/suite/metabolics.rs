//! The Bhargava (2004) energy model against its equations evaluated by hand for published
//! constants (isometric, shortening, lengthening, rest), its derivatives against finite
//! differences, non-negative heat and total rates; the implicit fibre velocity against the
//! contraction residual, with first and second derivatives against finite differences.

use musculo_core::metabolics::{
    muscle_mass_kg, slow_twitch_fraction, Bhargava2004, EnergyInput, POWER_BAND_W_KG,
    VELOCITY_BAND_M_S,
};
use musculo_core::{builtin, Muscle, MusclePath};
use num_dual::{Dual64, HyperDual64};
use proptest::prelude::*;

fn input(u: f64, l: f64, v: f64, fa: f64, fp: f64, fiso: f64) -> EnergyInput<f64> {
    EnergyInput {
        excitation: u,
        normalised_fiber_length: l,
        fiber_velocity_m_s: v,
        active_force_n: fa,
        passive_force_n: fp,
        isometric_force_n: fiso,
    }
}

#[test]
fn published_constants_give_the_hand_computed_rates() {
    let (m, fst) = (0.5, 0.5);
    let model = Bhargava2004::new(m, fst);
    // isometric, full excitation, l = 0.8 (away from the kinks of L): A + M, no S, no W
    let r = model.rates(&input(1.0, 0.8, 0.0, 800.0, 0.0, 800.0));
    let a = m * (40.0 * fst + 133.0 * (1.0 - fst));
    let mm = m * 0.8 * (74.0 * fst + 111.0 * (1.0 - fst));
    assert!((r.activation - a).abs() < 1e-12, "{r:?}");
    // the smoothed kinks of L(l) are 0.2 away: below 1e-4 relative
    assert!((r.maintenance - mm).abs() < 1e-4 * mm, "{r:?}");
    // at v = 0 the smoothed positive part of -v is half the band: 800 N times 0.005 m/s
    let w0 = 800.0 * VELOCITY_BAND_M_S / 2.0;
    assert!(
        (r.total - (a + mm + w0)).abs() < 1e-3 + 1e-4 * mm,
        "{} vs {}",
        r.total,
        a + mm + w0
    );
    // shortening at 0.3 m/s, half excitation: S = (0.16 F_iso + 0.18 F) 0.3, W = F_CE 0.3
    let (fa, fp, fiso) = (300.0, 20.0, 500.0);
    let r = model.rates(&input(0.5, 0.8, -0.3, fa, fp, fiso));
    let s45 = std::f64::consts::FRAC_PI_4;
    let a = m * (40.0 * fst * s45.sin() + 133.0 * (1.0 - fst) * (1.0 - s45.cos()));
    let mm = m * 0.8 * (74.0 * fst * s45.sin() + 111.0 * (1.0 - fst) * (1.0 - s45.cos()));
    let s = (0.16 * fiso + 0.18 * (fa + fp)) * 0.3;
    let w = fa * 0.3;
    // the floors are far away: their smoothing adds band^2 / (4 total), 1.2e-6 relative
    assert!(
        (r.shortening - s).abs() < 2e-6 * s,
        "{} vs {s}",
        r.shortening
    );
    // smoothing: band^2 / (4 |v|) = 8.3e-5 m/s on 0.3 m/s
    assert!((r.work - w).abs() < 3e-4 * w, "{} vs {w}", r.work);
    assert!((r.total - (a + mm + s + w)).abs() < 3e-4 * (s + w) + 1e-4 * mm);
    // lengthening at 0.1 m/s: S = -0.157 F 0.1, no work; the heat stays above 1 W/kg
    let r = model.rates(&input(1.0, 0.8, 0.1, 900.0, 100.0, 600.0));
    let a = m * (40.0 * fst + 133.0 * (1.0 - fst));
    let mm = m * 0.8 * (74.0 * fst + 111.0 * (1.0 - fst));
    let s = -0.157 * 1000.0 * 0.1;
    // smoothing: F band^2 / (4 v) = 900 N 1e-4 / 0.4 = 0.225 W
    assert!(r.work.abs() < 0.23, "{r:?}");
    assert!(
        (r.total - (a + mm + s)).abs() < 1e-4 * mm + 0.23,
        "{} vs {}",
        r.total,
        a + mm + s
    );
    // at rest: only the least heat rate, 1 W/kg, plus half the floor's band at its kink
    let r = model.rates(&input(0.0, 1.0, 0.0, 0.0, 0.0, 0.0));
    assert!(
        r.total >= m && r.total <= m * (1.0 + POWER_BAND_W_KG / 2.0),
        "{r:?}"
    );
    // strong lengthening: raw total negative, floored to the least heat rate
    let r = model.rates(&input(0.1, 1.0, 0.5, 2000.0, 0.0, 2000.0));
    // (plus the smoothed work of 2000 N at 0.5 m/s lengthening, F band^2 / (4 v) = 0.1 W)
    assert!(
        r.total >= m && r.total < m * (1.0 + POWER_BAND_W_KG) + 2000.0 * 1e-4 / 2.0,
        "{r:?}"
    );
}

#[test]
fn maintenance_length_dependence_is_opensims_piecewise_line() {
    for (l, want) in [(0.3, 0.5), (0.7, 0.7), (1.25, 0.5), (1.7, 0.0)] {
        let got: f64 = Bhargava2004::length_dependence(l);
        assert!((got - want).abs() < 1e-3, "L({l}) = {got}, want {want}");
    }
    // the kink at l = 1 is smoothed by less than 1 %
    assert!((Bhargava2004::length_dependence(1.0f64) - 1.0).abs() < 0.01);
}

#[test]
fn muscle_masses_and_fibre_types_of_the_built_in_muscles() {
    for m in builtin::MUSCLE_NAMES {
        let f = slow_twitch_fraction(m).unwrap();
        assert!((0.0..=1.0).contains(&f));
    }
    assert_eq!(slow_twitch_fraction("deltoid"), None);
    // 1000 N over 0.25 MPa is 40 cm^2; times 0.1 m and 1059.7 kg/m^3 is 0.42388 kg
    assert!((muscle_mass_kg(1000.0, 0.1) - 0.42388).abs() < 1e-12);
}

/// Total rate as a function of one input, in any scalar type.
fn total_along<D: musculo_core::Scalar>(which: usize, x: D, base: [f64; 6]) -> D {
    let model = Bhargava2004::new(0.4, 0.6);
    let mut v: Vec<D> = base.iter().map(|&b| D::from(b)).collect();
    v[which] = x;
    model
        .rates(&EnergyInput {
            excitation: v[0],
            normalised_fiber_length: v[1],
            fiber_velocity_m_s: v[2],
            active_force_n: v[3],
            passive_force_n: v[4],
            isometric_force_n: v[5],
        })
        .total
}

proptest! {
    #[test]
    fn derivatives_match_central_differences(
        u in 0.05f64..0.95, l in 0.4f64..1.6, v in -0.5f64..0.5,
        fa in 0.0f64..1500.0, fp in 0.0f64..300.0, fiso in 0.0f64..1500.0,
    ) {
        let base = [u, l, v, fa, fp, fiso];
        let h = [1e-6, 1e-6, 1e-7, 1e-3, 1e-3, 1e-3];
        for which in 0..6 {
            let exact = total_along(which, Dual64::from(base[which]).derivative(), base).eps;
            let f = |x: f64| total_along(which, x, base);
            let fd = (f(base[which] + h[which]) - f(base[which] - h[which])) / (2.0 * h[which]);
            let scale = 1.0 + exact.abs();
            prop_assert!((exact - fd).abs() < 2e-4 * scale, "input {}: {} vs {}", which, exact, fd);
        }
    }

    #[test]
    fn heat_and_total_rates_are_never_negative(
        u in 0.0f64..1.0, l in 0.2f64..2.0, v in -1.0f64..1.0,
        fa in 0.0f64..3000.0, fp in 0.0f64..1000.0, fiso in 0.0f64..3000.0,
    ) {
        let m = 0.4;
        let r = Bhargava2004::new(m, 0.6).rates(&input(u, l, v, fa, fp, fiso));
        prop_assert!(r.activation >= 0.0 && r.maintenance >= 0.0 && r.work >= 0.0);
        let heat = r.activation + r.maintenance + r.shortening;
        prop_assert!(heat >= m * (1.0 - 1e-9), "heat {}", heat);
        prop_assert!(r.total >= m * (1.0 - 1e-9), "total {}", r.total);
    }
}

#[test]
fn fibre_velocity_solves_the_contraction_residual_with_exact_derivatives() {
    let leg = builtin::paper_leg().unwrap();
    for pm in &leg {
        let mus = &pm.muscle;
        let lmt0 = pm.path.length(&[0.2, 0.3, 0.1]);
        let lce = mus.static_fiber_length(lmt0, 0.3).unwrap();
        // stretch the unit by 2 mm: the fibre must move to balance the tendon
        for (lmt, a) in [(lmt0 + 0.002, 0.3), (lmt0 - 0.001, 0.6), (lmt0, 0.05)] {
            let v: f64 = mus.fiber_velocity(lce, lmt, a).unwrap();
            let r = mus.contraction_residual(lce, v, lmt, a);
            assert!(r.abs() < 1e-12, "{}: residual {r} at v {v}", mus.name());
            // dv/dlmt and d2v/dlmt2 against central differences of the f64 solution
            let vf = |x: f64| mus.fiber_velocity(lce, x, a).unwrap();
            let h = 1e-6;
            let d1 = mus
                .fiber_velocity(
                    Dual64::from(lce),
                    Dual64::from(lmt).derivative(),
                    Dual64::from(a),
                )
                .unwrap()
                .eps;
            let fd1 = (vf(lmt + h) - vf(lmt - h)) / (2.0 * h);
            assert!(
                (d1 - fd1).abs() < 1e-5 * (1.0 + d1.abs()),
                "{}: {d1} vs {fd1}",
                mus.name()
            );
            let hd = mus
                .fiber_velocity(
                    HyperDual64::from(lce),
                    HyperDual64::from(lmt).derivative1().derivative2(),
                    HyperDual64::from(a),
                )
                .unwrap();
            let h2 = 2e-5;
            let fd2 = (vf(lmt + h2) - 2.0 * vf(lmt) + vf(lmt - h2)) / (h2 * h2);
            assert!(
                (hd.eps1eps2 - fd2).abs() < 1e-3 * (1.0 + hd.eps1eps2.abs()),
                "{}: {} vs {fd2}",
                mus.name(),
                hd.eps1eps2
            );
        }
    }
    // a rigid tendon's residual does not involve the velocity
    let rigid = musculo_core::RigidTendonHill::from_hill(&leg[0].muscle);
    assert!(rigid.fiber_velocity(1.0, 0.3, 0.5).is_none());
}
