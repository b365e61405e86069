//! Dual numbers on fixed arrays: [`Dual`] (first derivatives in `N` directions) and
//! [`HyperDual`] (first derivatives in `A` and `B` directions and the `A x B` mixed second
//! derivatives), drop-in [`DualNum`] scalars for the model code.
//!
//! They compute the same numbers as num-dual's `DualSVec64<N>` and `HyperDualSVec64<A, B>`, to
//! the bit (the same formulas in the same order of operations; Fike & Alonso 2011 for the
//! hyper-dual numbers), so a solve gives the same iterates with either. They hold their parts
//! in plain arrays instead of `Option`s of nalgebra matrices: num-dual's representation skips
//! the derivative parts of constants, but every operation on it branches on the `Option`s and
//! moves the whole value through memory (`docs/performance.md`, "Where the exact Hessian's time
//! goes"); here the parts are always present and every operation is a short loop the compiler
//! unrolls and vectorises. A node's exact Hessian costs half as much. Comparisons look at the
//! real part only, as num-dual's do, so the code takes the same branches as in `f64`.
//!
//! Every elementary function is written as its value and first and second derivatives
//! (`chain`), checked against num-dual's types, to the bit (up to the sign of zero), in
//! `tests/suite/dual.rs`. Two deliberate differences: `atan2(y, x)` with `|x| < |y|` differentiates
//! `-atan(x / y)`, finite at `x = 0`, where num-dual differentiates `atan(y / x)`; and where
//! `f'` or `f''` is not finite (`sqrt` at 0) a zero derivative part stays zero, where
//! num-dual's present-but-zero parts become NaN. The remainder `%`, which num-dual does not
//! implement, is `f64`'s with the derivatives of `x - trunc(x / y) y`.
use num_dual::{DualNum, DualStruct, Mappable};
use num_traits::{FromPrimitive, Inv, Num, One, Signed, Zero};
use std::fmt;
use std::iter::{Product, Sum};
use std::ops::{
    Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Rem, RemAssign, Sub, SubAssign,
};

/// A first-order dual number `re + sum_k eps[k] e_k` with `N` independent directions.
#[derive(Clone, Copy, Debug)]
pub struct Dual<const N: usize> {
    /// The value.
    pub re: f64,
    /// The derivatives in the `N` directions.
    pub eps: [f64; N],
}

/// A hyper-dual number: value, first derivatives in `A` directions (`eps1`) and in `B`
/// directions (`eps2`), and the mixed second derivatives `eps1eps2[i][j]`, the derivative in
/// direction `i` of the first set and `j` of the second.
///
/// Seeding the same variable in both sets ([`HyperDual::derivative1`],
/// [`HyperDual::derivative2`]) gives a block of the Hessian; seeding different ones an
/// off-diagonal block.
#[derive(Clone, Copy, Debug)]
pub struct HyperDual<const A: usize, const B: usize> {
    /// The value.
    pub re: f64,
    /// First derivatives in the `A` directions of the first set.
    pub eps1: [f64; A],
    /// First derivatives in the `B` directions of the second set.
    pub eps2: [f64; B],
    /// Mixed second derivatives, `A x B`.
    pub eps1eps2: [[f64; B]; A],
}

impl<const N: usize> Dual<N> {
    /// A constant (all derivatives zero).
    #[inline]
    pub const fn constant(re: f64) -> Self {
        Dual { re, eps: [0.0; N] }
    }

    /// The same value, seeded as variable `k` (`eps = e_k`).
    #[inline]
    pub fn derivative(mut self, k: usize) -> Self {
        self.eps = [0.0; N];
        self.eps[k] = 1.0;
        self
    }

    /// `f(self)` from `f0 = f(re)` and `f1 = f'(re)`; `_f2` (the second derivative) is unused.
    /// A zero derivative stays zero even where `f1` is not finite (`sqrt` at 0), as num-dual's
    /// absent derivatives do (num-dual's present but zero ones become NaN there).
    #[inline]
    fn chain(&self, f0: f64, f1: f64, _f2: f64) -> Self {
        let mut r = Self::constant(f0);
        if f1.is_finite() {
            for k in 0..N {
                r.eps[k] = self.eps[k] * f1;
            }
        } else {
            for k in 0..N {
                r.eps[k] = nonzero_times(self.eps[k], f1);
            }
        }
        r
    }

    #[inline]
    fn add_in(&mut self, o: &Self) {
        self.re += o.re;
        for k in 0..N {
            self.eps[k] += o.eps[k];
        }
    }

    #[inline]
    fn sub_in(&mut self, o: &Self) {
        self.re -= o.re;
        for k in 0..N {
            self.eps[k] -= o.eps[k];
        }
    }

    #[inline]
    fn scale_in(&mut self, s: f64) {
        self.re *= s;
        for k in 0..N {
            self.eps[k] *= s;
        }
    }

    /// The product rule, in num-dual's order of operations.
    #[inline]
    fn product(&self, o: &Self) -> Self {
        let mut r = Self::constant(self.re * o.re);
        for k in 0..N {
            r.eps[k] = self.eps[k] * o.re + o.eps[k] * self.re;
        }
        r
    }

    /// The quotient rule, in num-dual's order of operations.
    #[inline]
    fn quotient(&self, o: &Self) -> Self {
        let inv = 1.0 / o.re;
        let mut r = Self::constant(self.re * inv);
        for k in 0..N {
            r.eps[k] = (self.eps[k] * o.re - o.eps[k] * self.re) * inv * inv;
        }
        r
    }

    #[inline]
    fn divide_in(&mut self, s: f64) {
        self.re /= s;
        for k in 0..N {
            self.eps[k] /= s;
        }
    }

    #[inline]
    fn negate(mut self) -> Self {
        self.re = -self.re;
        for k in 0..N {
            self.eps[k] = -self.eps[k];
        }
        self
    }
}

/// `e * f` for `e != 0`, and 0 for `e == 0` whatever `f` (an absent derivative stays absent).
#[inline]
fn nonzero_times(e: f64, f: f64) -> f64 {
    if e == 0.0 {
        0.0
    } else {
        e * f
    }
}

impl<const A: usize, const B: usize> HyperDual<A, B> {
    /// A constant (all derivatives zero).
    #[inline]
    pub const fn constant(re: f64) -> Self {
        HyperDual {
            re,
            eps1: [0.0; A],
            eps2: [0.0; B],
            eps1eps2: [[0.0; B]; A],
        }
    }

    /// The same value, seeded as variable `k` of the first set (`eps1 = e_k`).
    #[inline]
    pub fn derivative1(mut self, k: usize) -> Self {
        self.eps1 = [0.0; A];
        self.eps1[k] = 1.0;
        self
    }

    /// The same value, seeded as variable `k` of the second set (`eps2 = e_k`).
    #[inline]
    pub fn derivative2(mut self, k: usize) -> Self {
        self.eps2 = [0.0; B];
        self.eps2[k] = 1.0;
        self
    }

    /// `f(self)` from `f0 = f(re)`, `f1 = f'(re)` and `f2 = f''(re)`, in num-dual's order of
    /// operations (`eps1eps2 f1 + (eps1 eps2^T) f2`). A zero derivative stays zero even where
    /// `f1` or `f2` is not finite (`sqrt` at 0), as num-dual's absent derivatives do (num-dual's
    /// present but zero ones become NaN there).
    #[inline]
    fn chain(&self, f0: f64, f1: f64, f2: f64) -> Self {
        let mut r = Self::constant(f0);
        if f1.is_finite() && f2.is_finite() {
            for i in 0..A {
                r.eps1[i] = self.eps1[i] * f1;
            }
            for j in 0..B {
                r.eps2[j] = self.eps2[j] * f1;
            }
            for i in 0..A {
                for j in 0..B {
                    r.eps1eps2[i][j] = self.eps1eps2[i][j] * f1 + self.eps1[i] * self.eps2[j] * f2;
                }
            }
        } else {
            for i in 0..A {
                r.eps1[i] = nonzero_times(self.eps1[i], f1);
            }
            for j in 0..B {
                r.eps2[j] = nonzero_times(self.eps2[j], f1);
            }
            for i in 0..A {
                for j in 0..B {
                    r.eps1eps2[i][j] = nonzero_times(self.eps1eps2[i][j], f1)
                        + nonzero_times(self.eps1[i] * self.eps2[j], f2);
                }
            }
        }
        r
    }

    #[inline]
    fn add_in(&mut self, o: &Self) {
        self.re += o.re;
        for i in 0..A {
            self.eps1[i] += o.eps1[i];
        }
        for j in 0..B {
            self.eps2[j] += o.eps2[j];
        }
        for i in 0..A {
            for j in 0..B {
                self.eps1eps2[i][j] += o.eps1eps2[i][j];
            }
        }
    }

    #[inline]
    fn sub_in(&mut self, o: &Self) {
        self.re -= o.re;
        for i in 0..A {
            self.eps1[i] -= o.eps1[i];
        }
        for j in 0..B {
            self.eps2[j] -= o.eps2[j];
        }
        for i in 0..A {
            for j in 0..B {
                self.eps1eps2[i][j] -= o.eps1eps2[i][j];
            }
        }
    }

    #[inline]
    fn scale_in(&mut self, s: f64) {
        self.re *= s;
        for i in 0..A {
            self.eps1[i] *= s;
        }
        for j in 0..B {
            self.eps2[j] *= s;
        }
        for i in 0..A {
            for j in 0..B {
                self.eps1eps2[i][j] *= s;
            }
        }
    }

    /// The product rule, `(xy)_12 = y_12 x + x_1 y_2 + y_1 x_2 + x_12 y`, in num-dual's order of
    /// operations.
    #[inline]
    fn product(&self, o: &Self) -> Self {
        let mut r = Self::constant(self.re * o.re);
        for i in 0..A {
            r.eps1[i] = o.eps1[i] * self.re + self.eps1[i] * o.re;
        }
        for j in 0..B {
            r.eps2[j] = o.eps2[j] * self.re + self.eps2[j] * o.re;
        }
        for i in 0..A {
            let (a, b) = (self.eps1[i], o.eps1[i]);
            for j in 0..B {
                r.eps1eps2[i][j] = o.eps1eps2[i][j] * self.re
                    + a * o.eps2[j]
                    + b * self.eps2[j]
                    + self.eps1eps2[i][j] * o.re;
            }
        }
        r
    }

    /// The quotient rule, in num-dual's order of operations.
    #[inline]
    fn quotient(&self, o: &Self) -> Self {
        let inv = 1.0 / o.re;
        let inv2 = inv * inv;
        let mut r = Self::constant(self.re * inv);
        for i in 0..A {
            r.eps1[i] = (self.eps1[i] * o.re - o.eps1[i] * self.re) * inv2;
        }
        for j in 0..B {
            r.eps2[j] = (self.eps2[j] * o.re - o.eps2[j] * self.re) * inv2;
        }
        let c = 2.0 * self.re * inv2 * inv;
        for i in 0..A {
            for j in 0..B {
                r.eps1eps2[i][j] = self.eps1eps2[i][j] * inv
                    - (o.eps1eps2[i][j] * self.re
                        + self.eps1[i] * o.eps2[j]
                        + o.eps1[i] * self.eps2[j])
                        * inv2
                    + o.eps1[i] * o.eps2[j] * c;
            }
        }
        r
    }

    #[inline]
    fn divide_in(&mut self, s: f64) {
        self.re /= s;
        for i in 0..A {
            self.eps1[i] /= s;
        }
        for j in 0..B {
            self.eps2[j] /= s;
        }
        for i in 0..A {
            for j in 0..B {
                self.eps1eps2[i][j] /= s;
            }
        }
    }

    #[inline]
    fn negate(mut self) -> Self {
        self.re = -self.re;
        for i in 0..A {
            self.eps1[i] = -self.eps1[i];
        }
        for j in 0..B {
            self.eps2[j] = -self.eps2[j];
        }
        for i in 0..A {
            for j in 0..B {
                self.eps1eps2[i][j] = -self.eps1eps2[i][j];
            }
        }
        self
    }
}

/// The traits that make a type a [`DualNum`], written once for both types from their `constant`,
/// `chain`, `add_in`, `sub_in`, `scale_in` and `product`.
macro_rules! impl_dual_num {
    ([$($g:tt)*], $t:ty, $nderiv:expr) => {
        impl<$($g)*> Add for $t {
            type Output = Self;
            #[inline]
            fn add(mut self, o: Self) -> Self {
                self.add_in(&o);
                self
            }
        }
        impl<'r, $($g)*> Add<&'r $t> for $t {
            type Output = Self;
            #[inline]
            fn add(mut self, o: &Self) -> Self {
                self.add_in(o);
                self
            }
        }
        impl<$($g)*> Add<f64> for $t {
            type Output = Self;
            #[inline]
            fn add(mut self, o: f64) -> Self {
                self.re += o;
                self
            }
        }
        impl<$($g)*> Sub for $t {
            type Output = Self;
            #[inline]
            fn sub(mut self, o: Self) -> Self {
                self.sub_in(&o);
                self
            }
        }
        impl<'r, $($g)*> Sub<&'r $t> for $t {
            type Output = Self;
            #[inline]
            fn sub(mut self, o: &Self) -> Self {
                self.sub_in(o);
                self
            }
        }
        impl<$($g)*> Sub<f64> for $t {
            type Output = Self;
            #[inline]
            fn sub(mut self, o: f64) -> Self {
                self.re -= o;
                self
            }
        }
        impl<$($g)*> Mul for $t {
            type Output = Self;
            #[inline]
            fn mul(self, o: Self) -> Self {
                self.product(&o)
            }
        }
        impl<'r, $($g)*> Mul<&'r $t> for $t {
            type Output = Self;
            #[inline]
            fn mul(self, o: &Self) -> Self {
                self.product(o)
            }
        }
        impl<$($g)*> Mul<f64> for $t {
            type Output = Self;
            #[inline]
            fn mul(mut self, o: f64) -> Self {
                self.scale_in(o);
                self
            }
        }
        impl<$($g)*> Div for $t {
            type Output = Self;
            #[inline]
            fn div(self, o: Self) -> Self {
                self.quotient(&o)
            }
        }
        impl<'r, $($g)*> Div<&'r $t> for $t {
            type Output = Self;
            #[inline]
            fn div(self, o: &Self) -> Self {
                self.quotient(&o)
            }
        }
        impl<$($g)*> Div<f64> for $t {
            type Output = Self;
            #[inline]
            fn div(mut self, o: f64) -> Self {
                self.divide_in(o);
                self
            }
        }
        /// `x % y` (as `f64`), differentiated as `x - trunc(x / y) y` with `trunc(x / y)`
        /// locally constant (num-dual has no remainder).
        impl<$($g)*> Rem for $t {
            type Output = Self;
            #[inline]
            fn rem(self, o: Self) -> Self {
                let k = (self.re / o.re).trunc();
                let mut r = self - o * k;
                r.re = self.re % o.re;
                r
            }
        }
        impl<'r, $($g)*> Rem<&'r $t> for $t {
            type Output = Self;
            #[inline]
            fn rem(self, o: &Self) -> Self {
                self % *o
            }
        }
        impl<$($g)*> Rem<f64> for $t {
            type Output = Self;
            #[inline]
            fn rem(mut self, o: f64) -> Self {
                self.re %= o;
                self
            }
        }
        impl<$($g)*> AddAssign for $t {
            #[inline]
            fn add_assign(&mut self, o: Self) {
                self.add_in(&o);
            }
        }
        impl<$($g)*> AddAssign<f64> for $t {
            #[inline]
            fn add_assign(&mut self, o: f64) {
                self.re += o;
            }
        }
        impl<$($g)*> SubAssign for $t {
            #[inline]
            fn sub_assign(&mut self, o: Self) {
                self.sub_in(&o);
            }
        }
        impl<$($g)*> SubAssign<f64> for $t {
            #[inline]
            fn sub_assign(&mut self, o: f64) {
                self.re -= o;
            }
        }
        impl<$($g)*> MulAssign for $t {
            #[inline]
            fn mul_assign(&mut self, o: Self) {
                *self = self.product(&o);
            }
        }
        impl<$($g)*> MulAssign<f64> for $t {
            #[inline]
            fn mul_assign(&mut self, o: f64) {
                self.scale_in(o);
            }
        }
        impl<$($g)*> DivAssign for $t {
            #[inline]
            fn div_assign(&mut self, o: Self) {
                *self = self.quotient(&o);
            }
        }
        impl<$($g)*> DivAssign<f64> for $t {
            #[inline]
            fn div_assign(&mut self, o: f64) {
                self.divide_in(o);
            }
        }
        impl<$($g)*> RemAssign for $t {
            #[inline]
            fn rem_assign(&mut self, o: Self) {
                *self = *self % o;
            }
        }
        impl<$($g)*> RemAssign<f64> for $t {
            #[inline]
            fn rem_assign(&mut self, o: f64) {
                self.re %= o;
            }
        }
        impl<$($g)*> Neg for $t {
            type Output = Self;
            #[inline]
            fn neg(self) -> Self {
                self.negate()
            }
        }
        impl<$($g)*> Zero for $t {
            #[inline]
            fn zero() -> Self {
                Self::constant(0.0)
            }
            #[inline]
            fn is_zero(&self) -> bool {
                self.re == 0.0
            }
        }
        impl<$($g)*> One for $t {
            #[inline]
            fn one() -> Self {
                Self::constant(1.0)
            }
        }
        impl<$($g)*> Num for $t {
            type FromStrRadixErr = <f64 as Num>::FromStrRadixErr;
            fn from_str_radix(s: &str, radix: u32) -> Result<Self, Self::FromStrRadixErr> {
                f64::from_str_radix(s, radix).map(Self::constant)
            }
        }
        impl<$($g)*> Signed for $t {
            #[inline]
            fn abs(&self) -> Self {
                if self.is_positive() { *self } else { self.negate() }
            }
            #[inline]
            fn abs_sub(&self, o: &Self) -> Self {
                if self.re > o.re { *self - *o } else { Self::zero() }
            }
            #[inline]
            fn signum(&self) -> Self {
                if self.is_positive() {
                    Self::one()
                } else if self.re == 0.0 {
                    Self::zero()
                } else {
                    Self::constant(-1.0)
                }
            }
            #[inline]
            fn is_positive(&self) -> bool {
                Signed::is_positive(&self.re)
            }
            #[inline]
            fn is_negative(&self) -> bool {
                Signed::is_negative(&self.re)
            }
        }
        impl<$($g)*> Inv for $t {
            type Output = Self;
            #[inline]
            fn inv(self) -> Self {
                self.recip()
            }
        }
        impl<$($g)*> Sum for $t {
            fn sum<I: Iterator<Item = Self>>(iter: I) -> Self {
                iter.fold(Self::zero(), |a, b| a + b)
            }
        }
        impl<$($g)*> Product for $t {
            fn product<I: Iterator<Item = Self>>(iter: I) -> Self {
                iter.fold(Self::one(), |a, b| a * b)
            }
        }
        impl<$($g)*> FromPrimitive for $t {
            fn from_i64(n: i64) -> Option<Self> {
                f64::from_i64(n).map(Self::constant)
            }
            fn from_u64(n: u64) -> Option<Self> {
                f64::from_u64(n).map(Self::constant)
            }
            fn from_f64(n: f64) -> Option<Self> {
                Some(Self::constant(n))
            }
        }
        impl<$($g)*> From<f64> for $t {
            #[inline]
            fn from(re: f64) -> Self {
                Self::constant(re)
            }
        }
        impl<$($g)*> DualStruct for $t {
            type Real = f64;
            type Inner = f64;
            #[inline]
            fn re(&self) -> f64 {
                self.re
            }
            #[inline]
            fn from_inner(inner: &f64) -> Self {
                Self::constant(*inner)
            }
        }
        impl<$($g)*> Mappable<Self> for $t {
            type Output<O> = O;
            #[inline]
            fn map_dual<G: Fn(Self) -> O, O>(self, g: G) -> O {
                g(self)
            }
        }
        impl<$($g)*> fmt::Display for $t {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                fmt::Debug::fmt(self, f)
            }
        }
        /// Comparisons look at the real part only (as num-dual's do).
        impl<$($g)*> PartialEq for $t {
            #[inline]
            fn eq(&self, o: &Self) -> bool {
                self.re == o.re
            }
        }
        impl<$($g)*> PartialOrd for $t {
            #[inline]
            fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
                self.re.partial_cmp(&o.re)
            }
        }
        impl<$($g)*> PartialEq<f64> for $t {
            #[inline]
            fn eq(&self, o: &f64) -> bool {
                self.re == *o
            }
        }
        impl<$($g)*> PartialOrd<f64> for $t {
            #[inline]
            fn partial_cmp(&self, o: &f64) -> Option<std::cmp::Ordering> {
                self.re.partial_cmp(o)
            }
        }
        impl<$($g)*> DualNum for $t {
            type Primitive = f64;
            const NDERIV: usize = $nderiv;
            type InnerDual = f64;
            #[inline]
            fn from_re(re: f64) -> Self {
                Self::constant(re)
            }
            #[inline]
            fn scale(mut self, factor: &f64) -> Self {
                self.scale_in(*factor);
                self
            }
            #[inline]
            fn recip(&self) -> Self {
                let rec = 1.0 / self.re;
                let f1 = -rec * rec;
                self.chain(rec, f1, -f1 * rec * 2.0)
            }
            #[inline]
            fn powi(&self, n: i32) -> Self {
                match n {
                    0 => Self::one(),
                    1 => *self,
                    2 => self.product(self),
                    _ => {
                        let x = self.re;
                        let p3 = x.powi(n - 3);
                        self.chain(
                            p3 * x * x * x,
                            p3 * x * x * f64::from(n),
                            p3 * x * f64::from(n * (n - 1)),
                        )
                    }
                }
            }
            #[inline]
            fn powf(&self, n: f64) -> Self {
                if n == 0.0 {
                    Self::one()
                } else if n == 1.0 {
                    *self
                } else if (n - 1.0 - 1.0).abs() < f64::EPSILON {
                    self.product(self)
                } else {
                    let (n1, x) = (n - 1.0, self.re);
                    let p3 = x.powf(n1 - 1.0 - 1.0);
                    self.chain(p3 * x * x * x, p3 * x * x * n, p3 * x * n * n1)
                }
            }
            #[inline]
            fn sqrt(&self) -> Self {
                let rec = 1.0 / self.re;
                let f0 = self.re.sqrt();
                let f1 = f0 * rec * 0.5;
                self.chain(f0, f1, -f1 * rec * 0.5)
            }
            #[inline]
            fn cbrt(&self) -> Self {
                let rec = 1.0 / self.re;
                let third = 1.0 / 3.0;
                let f0 = self.re.cbrt();
                let f1 = f0 * rec * third;
                self.chain(f0, f1, f1 * rec * (third - 1.0))
            }
            #[inline]
            fn exp(&self) -> Self {
                let e = self.re.exp();
                self.chain(e, e, e)
            }
            #[inline]
            fn exp2(&self) -> Self {
                let ln2 = 2.0f64.ln();
                let f0 = self.re.exp2();
                let f1 = f0 * ln2;
                self.chain(f0, f1, f1 * ln2)
            }
            #[inline]
            fn exp_m1(&self) -> Self {
                let e = self.re.exp();
                self.chain(self.re.exp_m1(), e, e)
            }
            #[inline]
            fn ln(&self) -> Self {
                let rec = 1.0 / self.re;
                self.chain(self.re.ln(), rec, -rec * rec)
            }
            #[inline]
            fn log(&self, base: f64) -> Self {
                let rec = 1.0 / self.re;
                let f1 = rec / base.ln();
                self.chain(self.re.log(base), f1, -f1 * rec)
            }
            #[inline]
            fn log2(&self) -> Self {
                let rec = 1.0 / self.re;
                let f1 = rec / (1.0f64 + 1.0).ln();
                self.chain(self.re.log2(), f1, -f1 * rec)
            }
            #[inline]
            fn log10(&self) -> Self {
                let rec = 1.0 / self.re;
                let f1 = rec / std::f64::consts::LN_10;
                self.chain(self.re.log10(), f1, -f1 * rec)
            }
            #[inline]
            fn ln_1p(&self) -> Self {
                let rec = 1.0 / (self.re + 1.0);
                self.chain(self.re.ln_1p(), rec, -rec * rec)
            }
            #[inline]
            fn sin(&self) -> Self {
                let (s, c) = self.re.sin_cos();
                self.chain(s, c, -s)
            }
            #[inline]
            fn cos(&self) -> Self {
                let (s, c) = self.re.sin_cos();
                self.chain(c, -s, -c)
            }
            #[inline]
            fn tan(&self) -> Self {
                let (s, c) = self.sin_cos();
                s.quotient(&c)
            }
            #[inline]
            fn sin_cos(&self) -> (Self, Self) {
                let (s, c) = self.re.sin_cos();
                (self.chain(s, c, -s), self.chain(c, -s, -c))
            }
            #[inline]
            fn asin(&self) -> Self {
                let x = self.re;
                let rec = 1.0 / (1.0 - x * x);
                let f1 = rec.sqrt();
                self.chain(x.asin(), f1, x * f1 * rec)
            }
            #[inline]
            fn acos(&self) -> Self {
                let x = self.re;
                let rec = 1.0 / (1.0 - x * x);
                let f1 = -rec.sqrt();
                self.chain(x.acos(), f1, x * f1 * rec)
            }
            #[inline]
            fn atan(&self) -> Self {
                let x = self.re;
                let rec = 1.0 / (1.0 + x * x);
                self.chain(x.atan(), rec, -x * rec * rec * 2.0)
            }
            /// `atan2(self, x)`: the derivatives of `atan(self / x)` (num-dual's), or of
            /// `-atan(x / self)` where `|x| < |self|` (finite at `x = 0`); both differ from
            /// `atan2` by a constant.
            #[inline]
            fn atan2(&self, x: Self) -> Self {
                let mut r = if x.re.abs() >= self.re.abs() {
                    self.quotient(&x).atan()
                } else {
                    x.quotient(self).atan().negate()
                };
                r.re = self.re.atan2(x.re);
                r
            }
            #[inline]
            fn sinh(&self) -> Self {
                let (s, c) = (self.re.sinh(), self.re.cosh());
                self.chain(s, c, s)
            }
            #[inline]
            fn cosh(&self) -> Self {
                let (s, c) = (self.re.sinh(), self.re.cosh());
                self.chain(c, s, c)
            }
            #[inline]
            fn tanh(&self) -> Self {
                self.sinh().quotient(&self.cosh())
            }
            #[inline]
            fn asinh(&self) -> Self {
                let x = self.re;
                let rec = 1.0 / (1.0 + x * x);
                let f1 = rec.sqrt();
                self.chain(x.asinh(), f1, -x * f1 * rec)
            }
            #[inline]
            fn acosh(&self) -> Self {
                let x = self.re;
                let rec = 1.0 / (x * x - 1.0);
                let f1 = rec.sqrt();
                self.chain(x.acosh(), f1, -x * f1 * rec)
            }
            #[inline]
            fn atanh(&self) -> Self {
                let x = self.re;
                let rec = 1.0 / (1.0 - x * x);
                self.chain(x.atanh(), rec, x * rec * rec * 2.0)
            }
            /// `sin x / x` (`1 - x^2 / 6` at `|x| < f64::EPSILON`, as num-dual).
            fn sph_j0(&self) -> Self {
                if self.re.abs() < f64::EPSILON {
                    Self::one() - self.product(self) / 6.0
                } else {
                    self.sin().quotient(self)
                }
            }
            /// `(sin x - x cos x) / x^2` (`x / 3` at `|x| < f64::EPSILON`, as num-dual).
            fn sph_j1(&self) -> Self {
                if self.re.abs() < f64::EPSILON {
                    *self / 3.0
                } else {
                    let (s, c) = self.sin_cos();
                    (s - self.product(&c)).quotient(&self.product(self))
                }
            }
            /// `((sin x - x cos x) 3 - x^2 sin x) / x^3` (`x^2 / 15` at `|x| < f64::EPSILON`,
            /// as num-dual).
            fn sph_j2(&self) -> Self {
                if self.re.abs() < f64::EPSILON {
                    self.product(self) / 15.0
                } else {
                    let (s, c) = self.sin_cos();
                    let s2 = self.product(self);
                    ((s - self.product(&c)) * 3.0 - s2.product(&s)).quotient(&s2.product(self))
                }
            }
        }
    };
}

impl_dual_num!([const N: usize], Dual<N>, 1);
impl_dual_num!([const A: usize, const B: usize], HyperDual<A, B>, 2);
