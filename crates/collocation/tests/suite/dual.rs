//! `collocation::dual`'s array-backed dual numbers against num-dual's own `DualSVec64` and
//! `HyperDualSVec64` (an independent implementation of the same arithmetic): the same numbers
//! to the bit, function by function and on a composite function of several variables (so the
//! solver's iterates do not depend on which of the two the model is evaluated with), and
//! against central finite differences.
use collocation::dual::{Dual, HyperDual};
use num_dual::{DualNum, DualSVec64, HyperDualSVec64};

const A: usize = 3;
const B: usize = 2;
type Ours = HyperDual<A, B>;
type Theirs = HyperDualSVec64<A, B>;

/// Both kinds of hyper-dual number for the variables `x` (three of them), seeded so that
/// `eps1` is d/dx_0..x_2 and `eps2` d/dx_1, d/dx_2.
fn seeded(x: [f64; 3]) -> ([Ours; 3], [Theirs; 3]) {
    let mut o = x.map(Ours::from);
    let mut t = x.map(Theirs::from);
    for k in 0..3 {
        o[k] = o[k].derivative1(k);
        t[k] = t[k].derivative1(k);
    }
    for k in 1..3 {
        o[k] = o[k].derivative2(k - 1);
        t[k] = t[k].derivative2(k - 1);
    }
    (o, t)
}

/// `a == b` to the bit (`exact`), or to a relative 1e-12.
fn close(a: f64, b: f64, exact: bool, what: &str) {
    if exact {
        assert!(
            a.to_bits() == b.to_bits() || (a == 0.0 && b == 0.0),
            "{what}: {a:e} against num-dual's {b:e}, not the same to the bit"
        );
    } else {
        let tol = 1e-12 * (1.0 + a.abs().max(b.abs()));
        assert!((a - b).abs() <= tol, "{what}: {a} against num-dual's {b}");
    }
}

fn same_as(o: &Ours, t: &Theirs, exact: bool, what: &str) {
    close(o.re, t.re, exact, what);
    for i in 0..A {
        let ti = t.eps1.0.as_ref().map_or(0.0, |d| d[i]);
        close(o.eps1[i], ti, exact, &format!("{what}, eps1[{i}]"));
        for j in 0..B {
            let tij = t.eps1eps2.0.as_ref().map_or(0.0, |d| d[(i, j)]);
            close(
                o.eps1eps2[i][j],
                tij,
                exact,
                &format!("{what}, eps1eps2[{i}][{j}]"),
            );
        }
    }
    for j in 0..B {
        let tj = t.eps2.0.as_ref().map_or(0.0, |d| d[j]);
        close(o.eps2[j], tj, exact, &format!("{what}, eps2[{j}]"));
    }
}

fn same(o: &Ours, t: &Theirs, what: &str) {
    same_as(o, t, true, what)
}

/// Every elementary function of one argument, applied to a nonlinear combination of the three
/// variables so that all parts (first and mixed second derivatives) are nonzero.
macro_rules! unary_cases {
    ($($name:literal => $f:expr, [$lo:expr, $hi:expr]);* $(;)?) => {
        fn check_unary(x: [f64; 3]) {
            $(
                {
                    // the argument: inside ($lo, $hi) for x in [0, 1]^3
                    fn arg<D: DualNum<Primitive = f64> + Copy>(z: &[D; 3]) -> D {
                        let s = (z[0] * z[1] + z[2] * z[2] * 0.5 + z[0].sin() * 0.3) * (1.0 / 1.8);
                        s * ($hi - $lo) + $lo
                    }
                    fn f<D: DualNum<Primitive = f64> + Copy>(z: &[D; 3]) -> D {
                        let g = $f;
                        g(arg(z))
                    }
                    let (o, t) = seeded(x);
                    same(&f(&o), &f(&t), $name);
                }
            )*
        }
    };
}

unary_cases! {
    "recip" => |a: D| a.recip(), [0.3, 2.0];
    "powi(-2)" => |a: D| a.powi(-2), [0.3, 2.0];
    "powi(3)" => |a: D| a.powi(3), [-2.0, 2.0];
    "powi(5)" => |a: D| a.powi(5), [-2.0, 2.0];
    "powf(2.5)" => |a: D| a.powf(2.5), [0.3, 2.0];
    "powf(-0.7)" => |a: D| a.powf(-0.7), [0.3, 2.0];
    "sqrt" => |a: D| a.sqrt(), [0.1, 3.0];
    "cbrt" => |a: D| a.cbrt(), [0.1, 3.0];
    "exp" => |a: D| a.exp(), [-2.0, 2.0];
    "exp2" => |a: D| a.exp2(), [-2.0, 2.0];
    "exp_m1" => |a: D| a.exp_m1(), [-2.0, 2.0];
    "ln" => |a: D| a.ln(), [0.1, 3.0];
    "log(3)" => |a: D| a.log(3.0), [0.1, 3.0];
    "log2" => |a: D| a.log2(), [0.1, 3.0];
    "log10" => |a: D| a.log10(), [0.1, 3.0];
    "ln_1p" => |a: D| a.ln_1p(), [-0.5, 3.0];
    "sin" => |a: D| a.sin(), [-3.0, 3.0];
    "cos" => |a: D| a.cos(), [-3.0, 3.0];
    "tan" => |a: D| a.tan(), [-1.2, 1.2];
    "sin_cos.0" => |a: D| a.sin_cos().0, [-3.0, 3.0];
    "sin_cos.1" => |a: D| a.sin_cos().1, [-3.0, 3.0];
    "asin" => |a: D| a.asin(), [-0.9, 0.9];
    "acos" => |a: D| a.acos(), [-0.9, 0.9];
    "atan" => |a: D| a.atan(), [-3.0, 3.0];
    "sinh" => |a: D| a.sinh(), [-2.0, 2.0];
    "cosh" => |a: D| a.cosh(), [-2.0, 2.0];
    "tanh" => |a: D| a.tanh(), [-2.0, 2.0];
    "asinh" => |a: D| a.asinh(), [-2.0, 2.0];
    "acosh" => |a: D| a.acosh(), [1.2, 3.0];
    "atanh" => |a: D| a.atanh(), [-0.9, 0.9];
    "sph_j0" => |a: D| a.sph_j0(), [0.5, 3.0];
    "sph_j0 near 0" => |a: D| (a * 1e-17).sph_j0(), [-1.0, 1.0];
    "sph_j1 near 0" => |a: D| (a * 1e-17).sph_j1(), [-1.0, 1.0];
    "sph_j2 near 0" => |a: D| (a * 1e-17).sph_j2(), [-1.0, 1.0];
    "sqrt of a constant 0" => |a: D| a + D::from(0.0).sqrt() * a, [-1.0, 1.0];
    "sph_j1" => |a: D| a.sph_j1(), [0.5, 3.0];
    "sph_j2" => |a: D| a.sph_j2(), [0.5, 3.0];
    "abs" => |a: D| a.abs(), [-2.0, -0.1];
    "mul_add" => |a: D| a.mul_add(a, a.sin()), [-2.0, 2.0];
    "powd" => |a: D| a.powd(a.sin() + 2.0), [0.3, 2.0];
    "neg" => |a: D| -a, [-2.0, 2.0];
    "sum" => |a: D| [a, a * a, a.sin()].into_iter().sum::<D>(), [-2.0, 2.0];
    "product" => |a: D| [a, a * a, a.sin()].into_iter().product::<D>(), [-2.0, 2.0];
    "scalar ops" => |a: D| ((a + 2.0) * 3.0 - 1.5) / 0.7, [-2.0, 2.0];
}

fn points() -> Vec<[f64; 3]> {
    // a fixed pseudo-random sample of [0, 1]^3
    let mut s = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..25).map(|_| [next(), next(), next()]).collect()
}

#[test]
fn every_elementary_function_matches_num_dual() {
    for x in points() {
        check_unary(x);
    }
}

/// A function of several variables with every binary operation, `atan2` in all four quadrants
/// and both branches of its ratio, and a branch on a comparison.
fn composite<D: DualNum<Primitive = f64> + Copy>(z: &[D; 3], quadrant: usize) -> D {
    let (y, x) = atan2_args(z, quadrant);
    let mut r = y.atan2(x) * z[2] + z[0] / (z[1] + 1.0) - z[1] * z[2].exp();
    r += z[0] * z[1];
    r -= z[2] / (z[0] + 2.0);
    r *= z[0] + 1.5;
    r /= z[2] * z[2] + 1.0;
    if z[0] > z[1] {
        r += z[0].powi(3)
    } else {
        r -= z[1].sqrt()
    }
    r
}

fn atan2_args<D: DualNum<Primitive = f64> + Copy>(z: &[D; 3], quadrant: usize) -> (D, D) {
    let (sx, sy) = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)][quadrant];
    let y = ((z[0] - 0.5) * 2.0 + z[1] * z[2] * 0.5 + 0.05) * sy;
    let x = (z[1] - 0.4 + z[0] * z[0] * 0.3) * sx;
    (y, x)
}

#[test]
fn a_composite_function_matches_num_dual_in_every_atan2_quadrant() {
    let mut branches = [0; 2];
    for x in points() {
        for quadrant in 0..4 {
            let (o, t) = seeded(x);
            // `atan2(y, x)` takes num-dual's `atan(y / x)` where `|x| >= |y|` (then the same
            // to the bit), and `-atan(x / y)` elsewhere (the same derivatives up to round-off)
            let (y, xx) = atan2_args(&x, quadrant);
            let exact = xx.abs() >= y.abs();
            branches[exact as usize] += 1;
            same_as(
                &composite(&o, quadrant),
                &composite(&t, quadrant),
                exact,
                &format!("composite at {x:?}, quadrant {quadrant}"),
            );
        }
    }
    assert!(
        branches[0] > 0 && branches[1] > 0,
        "both branches of atan2: {branches:?}"
    );
}

#[test]
fn first_order_duals_match_num_dual_and_finite_differences() {
    for x in points() {
        for quadrant in 0..4 {
            let mut o = x.map(Dual::<3>::from);
            let mut t = x.map(DualSVec64::<3>::from);
            for k in 0..3 {
                o[k] = o[k].derivative(k);
                t[k] = t[k].derivative(k);
            }
            let (ro, rt) = (composite(&o, quadrant), composite(&t, quadrant));
            let (y, xx) = atan2_args(&x, quadrant);
            let exact = xx.abs() >= y.abs();
            close(ro.re, rt.re, exact, "value");
            for k in 0..3 {
                let tk = rt.eps.0.as_ref().map_or(0.0, |d| d[k]);
                close(ro.eps[k], tk, exact, &format!("d/dx_{k}"));
                // and a central difference, independent of any dual arithmetic
                let h = 1e-6;
                let (mut xp, mut xm) = (x, x);
                xp[k] += h;
                xm[k] -= h;
                let fd = (composite(&xp, quadrant) - composite(&xm, quadrant)) / (2.0 * h);
                assert!(
                    (ro.eps[k] - fd).abs() < 1e-6 * (1.0 + fd.abs()),
                    "d/dx_{k} at {x:?}: {} against the central difference {fd}",
                    ro.eps[k]
                );
            }
        }
    }
}

#[test]
fn mixed_second_derivatives_match_central_differences_of_first_derivatives() {
    // d/dx_1 (d f / dx_0) by a central difference of the first-order duals' d/dx_0
    for x in points() {
        let (o, _) = seeded(x);
        let r = composite(&o, 1);
        let d0 = |x: [f64; 3]| {
            let mut z = x.map(Dual::<1>::from);
            z[0] = z[0].derivative(0);
            composite(&z, 1).eps[0]
        };
        let h = 1e-6;
        let (mut xp, mut xm) = (x, x);
        xp[1] += h;
        xm[1] -= h;
        let fd = (d0(xp) - d0(xm)) / (2.0 * h);
        assert!(
            (r.eps1eps2[0][0] - fd).abs() < 1e-5 * (1.0 + fd.abs()),
            "d2f/dx0dx1 at {x:?}: {} against {fd}",
            r.eps1eps2[0][0]
        );
    }
}

#[test]
fn comparisons_look_at_the_real_part_only() {
    let a = Ours::from(1.0).derivative1(0);
    let b = Ours::from(1.0);
    assert!(
        a == b,
        "equal values with different derivatives compare equal"
    );
    assert!(a < 2.0 && a > 0.5 && a == 1.0);
    assert!(num_traits::Signed::abs(&Ours::from(-0.5)) == 0.5);
    assert_eq!((Ours::from(7.5) % Ours::from(2.0)).re, 1.5);
}
