//! Contact tests: no force above ground, monotone stiffness, energy loss in a drop, friction sign
//! and oddness, exact derivatives, bad input. Each runs on both models.

use contact::{
    ContactError, ContactModel, HeelToeContact, HeelToeParams, SoleContact, SoleContactParams,
};
use num_dual::Dual64;
use proptest::prelude::*;

const HEEL: f64 = -0.065;
const TOE: f64 = 0.196;
const SOLE: f64 = -0.076;

fn sole() -> SoleContact {
    SoleContact::new(SoleContactParams::paper(HEEL, TOE, SOLE)).unwrap()
}
fn heel_toe() -> HeelToeContact {
    HeelToeContact::new(HeelToeParams::new(HEEL, TOE, SOLE)).unwrap()
}

/// Drops a flat, non-rotating foot of mass `m` from height `h0` (lowest point above ground) and
/// returns the apex height after the first rebound (semi-implicit Euler, fine step).
fn rebound_height<C: ContactModel>(c: &C, m: f64, h0: f64) -> f64 {
    let g = 9.81;
    let (mut y, mut v, dt) = (h0, 0.0f64, 1e-6);
    let mut touched = false;
    loop {
        let f: f64 = (0..c.points().len())
            .map(|i| c.point_force(i, [0.0, y], [0.0, v])[1])
            .sum();
        v += dt * (f / m - g);
        y += dt * v;
        if y < 0.0 {
            touched = true;
        }
        if touched && v <= 0.0 && y > 0.0 {
            return y;
        }
        assert!(y > -0.2, "fell through the ground");
    }
}

fn check_models(f: impl Fn(&dyn Fn(usize, [f64; 2], [f64; 2]) -> [f64; 2], usize)) {
    let s = sole();
    let h = heel_toe();
    f(&|i, p, v| s.point_force(i, p, v), s.points().len());
    f(&|i, p, v| h.point_force(i, p, v), h.points().len());
}

#[test]
fn sole_points_uniform_heel_to_toe() {
    let s = sole();
    let p = s.points();
    assert_eq!(p.len(), 10);
    assert_eq!(p[0], [HEEL, SOLE]);
    assert!((p[9][0] - TOE).abs() < 1e-15);
    for w in p.windows(2) {
        assert!(((w[1][0] - w[0][0]) - (TOE - HEEL) / 9.0).abs() < 1e-15);
    }
    let one = SoleContact::new(SoleContactParams {
        n_points: 1,
        ..SoleContactParams::paper(HEEL, TOE, SOLE)
    })
    .unwrap();
    assert_eq!(one.points()[0][0], 0.5 * (HEEL + TOE));
}

#[test]
fn paper_normal_force_closed_form() {
    // Eq. 29 with the damping resisting compression: f = a d^3 (1 - b y')
    let s = sole();
    let d: f64 = 0.008;
    let f0 = s.point_force(0, [0.0, -d], [0.0, 0.0])[1];
    assert!((f0 - 5e7 * d.powi(3)).abs() < 1e-9);
    let compressing = s.point_force(0, [0.0, -d], [0.0, -0.3])[1];
    assert!((compressing - 5e7 * d.powi(3) * 1.3).abs() < 1e-6 * compressing);
    let separating = s.point_force(0, [0.0, -d], [0.0, 0.3])[1];
    assert!((separating - 5e7 * d.powi(3) * 0.7).abs() < 1e-6 * separating);
    // never pulls, even separating fast
    assert!(s.point_force(0, [0.0, -d], [0.0, 5.0])[1] >= 0.0);
}

proptest! {
    #[test]
    fn no_force_above_ground(y in 0.0f64..1.0, vx in -3.0f64..3.0, vy in -3.0f64..3.0) {
        check_models(|f, n| for i in 0..n {
            assert_eq!(f(i, [0.1, y], [vx, vy]), [0.0, 0.0]);
        });
    }

    #[test]
    fn normal_force_increases_with_depth(d1 in 1e-5f64..0.03, extra in 1e-6f64..0.01, vy in -1.0f64..0.9) {
        check_models(|f, _| {
            let a = f(0, [0.0, -d1], [0.0, vy])[1];
            let b = f(0, [0.0, -d1 - extra], [0.0, vy])[1];
            assert!(b > a && a > 0.0);
        });
    }

    #[test]
    fn friction_opposes_slip_and_is_odd(d in 1e-4f64..0.02, vx in 1e-4f64..3.0, vy in -0.5f64..0.5) {
        check_models(|f, _| {
            let fwd = f(0, [0.0, -d], [vx, vy]);
            let back = f(0, [0.0, -d], [-vx, vy]);
            assert!(fwd[0] < 0.0 && back[0] > 0.0);
            assert!((fwd[0] + back[0]).abs() <= 1e-12 * fwd[0].abs());
            assert!(fwd[0].abs() <= fwd[1]); // |f_x| <= mu f_y with mu = 1
            assert_eq!(f(0, [0.0, -d], [0.0, vy])[0], 0.0);
        });
    }

    /// Dual-number derivatives equal central differences (relative 1e-6).
    #[test]
    fn dual_derivatives_match_fd(d in 1e-3f64..0.02, vx in -1.0f64..1.0, vy in -0.8f64..0.8) {
        check_models_dual(d, vx, vy);
    }
}

fn check_models_dual(d: f64, vx: f64, vy: f64) {
    fn run<C: ContactModel>(c: &C, d: f64, vx: f64, vy: f64) {
        let x0 = [0.0, -d, vx, vy];
        for k in 1..4 {
            let mut xd = x0.map(Dual64::from);
            xd[k] = Dual64::new(x0[k], 1.0);
            let fdual = c.point_force(0, [xd[0], xd[1]], [xd[2], xd[3]]);
            let h = 1e-7;
            let (mut xp, mut xm) = (x0, x0);
            xp[k] += h;
            xm[k] -= h;
            let fp = c.point_force(0, [xp[0], xp[1]], [xp[2], xp[3]]);
            let fm = c.point_force(0, [xm[0], xm[1]], [xm[2], xm[3]]);
            for comp in 0..2 {
                let fd = (fp[comp] - fm[comp]) / (2.0 * h);
                let du = fdual[comp].eps;
                let scale = du.abs().max(fd.abs()).max(1e-3);
                assert!(
                    (du - fd).abs() <= 1e-6 * scale + 1e-15 * fp[comp].abs() / h,
                    "{} comp {comp} wrt {k}: {du} vs {fd}",
                    c.name()
                );
            }
        }
    }
    run(&sole(), d, vx, vy);
    run(&heel_toe(), d, vx, vy);
}

#[test]
fn damping_removes_energy_in_a_drop() {
    let m = 1.05; // the paper's foot
    for h0 in [0.02, 0.05] {
        let r = rebound_height(&sole(), m, h0);
        assert!(r < 0.9 * h0, "sole rebound {r} from {h0}");
        let r2 = rebound_height(&heel_toe(), m, h0);
        assert!(r2 < 0.9 * h0, "heel-toe rebound {r2} from {h0}");
    }
    // without damping the spring returns (almost) all the energy: the loss above is the damping's
    let undamped = SoleContact::new(SoleContactParams {
        damping_s_per_m: 0.0,
        ..SoleContactParams::paper(HEEL, TOE, SOLE)
    })
    .unwrap();
    let r = rebound_height(&undamped, m, 0.05);
    assert!((r - 0.05).abs() < 1e-3 * 0.05, "undamped rebound {r}");
}

/// A heel stiffness applies to the points within `heel_length_m` of the heel and to no
/// other: Eq. 29 in closed form per point (`a d^3` at zero vertical velocity), for the
/// default length (the rearmost 3 of 10 points, spaced 29 mm), a length that takes only the
/// heel point, and none; bad values are errors naming the field.
#[test]
fn a_heel_stiffness_acts_on_the_heel_points_only() {
    let d: f64 = 0.006;
    let y = -d;
    for (length, n_heel) in [(0.06, 3), (0.0, 1), (0.3, 10)] {
        let c = SoleContact::new(SoleContactParams {
            heel_stiffness_n_per_m3: Some(3.5e8),
            heel_length_m: length,
            ..SoleContactParams::paper(HEEL, TOE, SOLE)
        })
        .unwrap();
        for i in 0..10 {
            let x = c.points()[i][0];
            let a = if x - HEEL <= length + 1e-12 {
                3.5e8
            } else {
                5e7
            };
            assert_eq!(a == 3.5e8, i < n_heel, "length {length}: point {i} at {x}");
            let f = c.point_force(i, [0.0, y], [0.0, 0.0]);
            assert!(
                (f[1] / (a * d * d * d) - 1.0).abs() < 1e-12,
                "point {i}: {}",
                f[1]
            );
        }
    }
    // without a heel stiffness the length changes nothing
    let plain = SoleContact::new(SoleContactParams {
        heel_length_m: 0.3,
        ..SoleContactParams::paper(HEEL, TOE, SOLE)
    })
    .unwrap();
    for i in 0..10 {
        assert_eq!(plain.stiffness_at(i), 5e7);
    }
    for (p, field) in [
        (
            SoleContactParams {
                heel_stiffness_n_per_m3: Some(0.0),
                ..SoleContactParams::paper(HEEL, TOE, SOLE)
            },
            "heel_stiffness_n_per_m3",
        ),
        (
            SoleContactParams {
                heel_length_m: -0.01,
                ..SoleContactParams::paper(HEEL, TOE, SOLE)
            },
            "heel_length_m",
        ),
    ] {
        let e = SoleContact::new(p).unwrap_err().to_string();
        assert!(e.contains(field), "{e}");
    }
}

#[test]
fn bad_input_is_a_named_error() {
    let p = SoleContactParams::paper(HEEL, TOE, SOLE);
    assert_eq!(
        SoleContact::new(SoleContactParams {
            n_points: 0,
            ..p.clone()
        })
        .unwrap_err(),
        ContactError::NoPoints(0)
    );
    let e = SoleContact::new(SoleContactParams {
        stiffness_n_per_m3: -1.0,
        ..p.clone()
    })
    .unwrap_err();
    assert!(e.to_string().contains("stiffness_n_per_m3") && e.to_string().contains("-1"));
    assert!(SoleContact::new(SoleContactParams {
        sole_y_m: f64::NAN,
        ..p.clone()
    })
    .is_err());
    assert!(SoleContact::new(SoleContactParams {
        heel_x_m: 0.3,
        ..p.clone()
    })
    .is_err());
    assert!(SoleContact::new(SoleContactParams {
        slip_velocity_m_s: 0.0,
        ..p.clone()
    })
    .is_err());
    assert!(SoleContact::new(SoleContactParams {
        damping_s_per_m: -0.1,
        ..p
    })
    .is_err());
    let h = HeelToeParams::new(HEEL, TOE, SOLE);
    assert!(HeelToeContact::new(HeelToeParams {
        exponent: 0.5,
        ..h.clone()
    })
    .is_err());
    assert!(HeelToeContact::new(HeelToeParams {
        stiffness: f64::INFINITY,
        ..h
    })
    .is_err());
}

/// A ground step: before the ramp the inner model's forces exactly; beyond it the inner
/// model's forces at the height above the raised ground; the ground height is C1 with the
/// closed-form smoothstep values at the ramp's quarter points; bad parameters are named.
#[test]
fn ground_step_shifts_the_ground_and_nothing_else() {
    let inner = sole();
    let step = contact::GroundStep::new(inner.clone(), 0.03, 1.0, 0.02).unwrap();
    let (y, v): (f64, [f64; 2]) = (-0.004, [0.2, -0.1]);
    for i in 0..inner.points().len() {
        assert_eq!(
            step.point_force(i, [0.5, y], v),
            inner.point_force(i, [0.5, y], v)
        );
        let f = step.point_force(i, [1.5, 0.03 + y], v);
        let g = inner.point_force(i, [1.5, y], v);
        assert!((f[0] - g[0]).abs() < 1e-9 && (f[1] - g[1]).abs() < 1e-9);
        // above the raised ground no force; 1 cm above the old ground but 2 cm into the new one
        // the inner model's force at 2 cm depth
        assert_eq!(step.point_force(i, [1.5, 0.035], v), [0.0, 0.0]);
        let deep = inner.point_force(i, [1.5, -0.02], v);
        let f = step.point_force(i, [1.5, 0.01], v);
        assert!((f[1] - deep[1]).abs() < 1e-9 * deep[1] && deep[1] > 0.0);
    }
    // s(z) = 3 z^2 - 2 z^3 at z = 1/4, 1/2, 3/4: 5/32, 1/2, 27/32
    for (z, s) in [(0.25, 5.0 / 32.0), (0.5, 0.5), (0.75, 27.0 / 32.0)] {
        let g: f64 = step.ground_height(1.0 + z * 0.02);
        assert!((g - 0.03 * s).abs() < 1e-15, "g({z}) = {g}");
    }
    // slope zero at both ends of the ramp (C1), from dual numbers
    for x in [1.0 + 1e-12, 1.02 - 1e-12] {
        let d = step.ground_height(Dual64::from(x).derivative());
        assert!(d.eps.abs() < 1e-6, "slope {} at {x}", d.eps);
    }
    let e = contact::GroundStep::new(inner.clone(), f64::NAN, 1.0, 0.02).unwrap_err();
    assert!(e.to_string().contains("height_m"));
    let e = contact::GroundStep::new(inner, 0.01, 1.0, 0.0).unwrap_err();
    assert!(e.to_string().contains("ramp_m"));
}

/// A split sole: every inner point lands on one slot, in that slot's frame; forces are the inner
/// model's at the same world state; a ground step over a split sole shifts the ground for the
/// points of every slot (it forwards the slots, not the unsplit point list).
#[test]
fn split_contact_shares_out_the_points_and_keeps_their_forces() {
    let inner = sole();
    let mid = 0.5 * (inner.points()[0][0] + inner.points()[inner.points().len() - 1][0]);
    let split = contact::SplitContact::new(inner.clone(), 2, |p| {
        if p[0] <= mid {
            (0, p)
        } else {
            (1, [p[0] - mid, p[1]])
        }
    })
    .unwrap();
    let (a, b) = (split.points_on(0), split.points_on(1));
    assert_eq!(a.len() + b.len(), inner.points().len());
    assert!(!a.is_empty() && !b.is_empty());
    for (k, p) in b.iter().enumerate() {
        let original = inner.points()[a.len() + k];
        assert_eq!([p[0] + mid, p[1]], original);
        let (y, v): (f64, [f64; 2]) = (-0.003, [0.1, -0.2]);
        assert_eq!(
            split.point_force_on(1, k, [0.3, y], v),
            inner.point_force(a.len() + k, [0.3, y], v)
        );
    }
    assert!(contact::SplitContact::new(inner, 2, |p| (2, p)).is_err());
    let stepped = contact::GroundStep::new(split.clone(), 0.03, 1.0, 0.02).unwrap();
    assert_eq!(stepped.points_on(1), split.points_on(1));
    let deep: [f64; 2] = split.point_force_on(1, 0, [1.5, -0.01], [0.0, 0.0]);
    let f: [f64; 2] = stepped.point_force_on(1, 0, [1.5, 0.02], [0.0, 0.0]);
    assert!((f[1] - deep[1]).abs() < 1e-9 * deep[1] && deep[1] > 0.0);
}

/// `point_is_inactive` claims a force that is the constant zero: wherever a model (or a ground
/// step or split sole over it) says so, the force and its dual-number derivatives in all four
/// inputs vanish; in the ground it must not say so (there the force is positive).
#[test]
fn an_inactive_point_has_zero_force_and_zero_derivatives() {
    fn run<C: ContactModel>(c: &C, ground: f64) {
        for slot in 0..2 {
            for k in 0..c.points_on(slot).len() {
                for (dy, vx, vy) in [(0.0, 0.3, -0.2), (0.01, -1.0, 0.5), (0.2, 0.0, -2.0)] {
                    let (p, v) = ([1.5, ground + dy], [vx, vy]);
                    assert!(c.point_is_inactive(slot, k, p, v), "{} above", c.name());
                    for dir in 0..4 {
                        let seed = |i: usize, x: f64| {
                            if i == dir {
                                Dual64::from(x).derivative()
                            } else {
                                Dual64::from(x)
                            }
                        };
                        let f = c.point_force_on(
                            slot,
                            k,
                            [seed(0, p[0]), seed(1, p[1])],
                            [seed(2, v[0]), seed(3, v[1])],
                        );
                        for fi in f {
                            assert_eq!((fi.re, fi.eps), (0.0, 0.0), "{} dir {dir}", c.name());
                        }
                    }
                }
                let (p, v) = ([1.5, ground - 0.005], [0.1, -0.1]);
                assert!(
                    !c.point_is_inactive(slot, k, p, v),
                    "{} in the ground",
                    c.name()
                );
                assert!(c.point_force_on(slot, k, p, v)[1] > 0.0);
            }
        }
    }
    let split = |c: SoleContact| {
        contact::SplitContact::new(c, 2, |p| if p[0] <= 0.05 { (0, p) } else { (1, p) }).unwrap()
    };
    run(&sole(), 0.0);
    run(&heel_toe(), 0.0);
    run(&split(sole()), 0.0);
    run(
        &contact::GroundStep::new(split(sole()), 0.03, 1.0, 0.02).unwrap(),
        0.03,
    );
    run(
        &contact::GroundStep::new(heel_toe(), -0.02, 1.4, 0.2).unwrap(),
        contact::GroundStep::new(heel_toe(), -0.02, 1.4, 0.2)
            .unwrap()
            .ground_height(1.5),
    );
}
