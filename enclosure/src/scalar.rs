//! The number types the chain algorithms are written over: `f64` (to test against `dynamics`),
//! [`Interval`] (enclosures) and the forward-mode [`Dual`] over either (Jacobians: a
//! `Dual<Interval, N>` carries an enclosure of the value and of its `N` partial derivatives
//! over the whole box).

use crate::interval::Interval;
use core::fmt::Debug;
use core::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// A commutative ring with `sin_cos`, as the recursions need it.
///
/// `Base` is the type of what enters the recursions linearly and does not depend on the joint
/// coordinates: the inertial parameters Θ and the armature (`f64` for `f64`, [`Interval`] for
/// intervals and for duals over intervals).
pub trait Scalar:
    Copy
    + Debug
    + Send
    + Sync
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
{
    /// The coefficient type (see the trait doc).
    type Base: Copy + Debug + Send + Sync + Default;
    /// 0.
    fn zero() -> Self;
    /// The constant `c` (exact).
    fn from_f64(c: f64) -> Self;
    /// The constant `b`.
    fn from_base(b: Self::Base) -> Self;
    /// `c · self` for an exact constant `c`.
    fn mul_f(self, c: f64) -> Self;
    /// `b · self` for a coefficient `b`.
    fn mul_base(self, b: Self::Base) -> Self;
    /// `self²` (tighter than `self · self` for intervals).
    fn sqr(self) -> Self {
        self * self
    }
    /// `(sin self, cos self)`.
    fn sin_cos(self) -> (Self, Self);
}

impl Scalar for f64 {
    type Base = f64;
    #[inline(always)]
    fn zero() -> f64 {
        0.0
    }
    #[inline(always)]
    fn from_f64(c: f64) -> f64 {
        c
    }
    #[inline(always)]
    fn from_base(b: f64) -> f64 {
        b
    }
    #[inline(always)]
    fn mul_f(self, c: f64) -> f64 {
        self * c
    }
    #[inline(always)]
    fn mul_base(self, b: f64) -> f64 {
        self * b
    }
    #[inline(always)]
    fn sin_cos(self) -> (f64, f64) {
        f64::sin_cos(self)
    }
}

impl Scalar for Interval {
    type Base = Interval;
    #[inline(always)]
    fn zero() -> Interval {
        Interval::ZERO
    }
    #[inline(always)]
    fn from_f64(c: f64) -> Interval {
        Interval::point(c)
    }
    #[inline(always)]
    fn from_base(b: Interval) -> Interval {
        b
    }
    #[inline(always)]
    fn mul_f(self, c: f64) -> Interval {
        Interval::mul_f(self, c)
    }
    #[inline(always)]
    fn mul_base(self, b: Interval) -> Interval {
        self * b
    }
    #[inline(always)]
    fn sqr(self) -> Interval {
        Interval::sqr(self)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Interval, Interval) {
        Interval::sin_cos(self)
    }
}

/// `v + Σ_i d_i ε_i` with `ε_i ε_j = 0`: a value and its `N` partial derivatives.
///
/// Over intervals, `d_i` encloses `∂f/∂x_i` over the whole box, because every operation's
/// derivative rule (`(ab)' = a'b + ab'`, `sin' = cos`, …) is evaluated in interval arithmetic on
/// enclosures of the operands and of their derivatives.
///
/// The derivatives outside `lo..hi` are exactly zero and are skipped: in a serial chain a
/// quantity of body k depends only on a run of joint coordinates, and constants (the joint
/// axes, q̇ and q̈ in a q-Jacobian) have none, so most products touch a few derivatives.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dual<S, const N: usize> {
    /// The value.
    pub v: S,
    /// `∂v/∂x_i` (zero outside `lo..hi`).
    pub d: [S; N],
    lo: u8,
    hi: u8,
}

impl<S: Scalar, const N: usize> Dual<S, N> {
    /// A constant (zero derivatives).
    #[inline]
    pub fn constant(v: S) -> Self {
        Dual { v, d: [S::zero(); N], lo: 0, hi: 0 }
    }
    /// The independent variable `x_i = v` (a constant when `i ≥ N`).
    #[inline]
    pub fn variable(v: S, i: usize) -> Self {
        let mut x = Dual::constant(v);
        if i < N {
            x.d[i] = S::from_f64(1.0);
            x.lo = i as u8;
            x.hi = i as u8 + 1;
        }
        x
    }
    #[inline(always)]
    fn is_constant(&self) -> bool {
        self.lo >= self.hi
    }
    /// The union of both supports.
    #[inline(always)]
    fn span(&self, o: &Self) -> (u8, u8) {
        match (self.is_constant(), o.is_constant()) {
            (true, _) => (o.lo, o.hi),
            (_, true) => (self.lo, self.hi),
            _ => (self.lo.min(o.lo), self.hi.max(o.hi)),
        }
    }
    #[inline(always)]
    fn map_d(self, f: impl Fn(S) -> S, v: S) -> Self {
        let mut d = [S::zero(); N];
        for j in self.lo as usize..self.hi as usize {
            d[j] = f(self.d[j]);
        }
        Dual { v, d, lo: self.lo, hi: self.hi }
    }
}

impl<S: Scalar, const N: usize> Add for Dual<S, N> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        let (lo, hi) = self.span(&o);
        let mut d = [S::zero(); N];
        for j in lo as usize..hi as usize {
            d[j] = self.d[j] + o.d[j];
        }
        Dual { v: self.v + o.v, d, lo, hi }
    }
}

impl<S: Scalar, const N: usize> Sub for Dual<S, N> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        let (lo, hi) = self.span(&o);
        let mut d = [S::zero(); N];
        for j in lo as usize..hi as usize {
            d[j] = self.d[j] - o.d[j];
        }
        Dual { v: self.v - o.v, d, lo, hi }
    }
}

impl<S: Scalar, const N: usize> Neg for Dual<S, N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        self.map_d(|x| -x, -self.v)
    }
}

impl<S: Scalar, const N: usize> Mul for Dual<S, N> {
    type Output = Self;
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let v = self.v * o.v;
        match (self.is_constant(), o.is_constant()) {
            (true, true) => Dual::constant(v),
            (true, false) => o.map_d(|x| self.v * x, v),
            (false, true) => self.map_d(|x| x * o.v, v),
            (false, false) => {
                let (lo, hi) = self.span(&o);
                let mut d = [S::zero(); N];
                for j in lo as usize..hi as usize {
                    d[j] = self.v * o.d[j] + self.d[j] * o.v;
                }
                Dual { v, d, lo, hi }
            }
        }
    }
}

impl<S: Scalar, const N: usize> AddAssign for Dual<S, N> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

impl<S: Scalar, const N: usize> SubAssign for Dual<S, N> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}

impl<S: Scalar, const N: usize> Scalar for Dual<S, N> {
    type Base = S::Base;
    #[inline(always)]
    fn zero() -> Self {
        Dual::constant(S::zero())
    }
    #[inline(always)]
    fn from_f64(c: f64) -> Self {
        Dual::constant(S::from_f64(c))
    }
    #[inline(always)]
    fn from_base(b: S::Base) -> Self {
        Dual::constant(S::from_base(b))
    }
    #[inline(always)]
    fn mul_f(self, c: f64) -> Self {
        self.map_d(|x| x.mul_f(c), self.v.mul_f(c))
    }
    #[inline(always)]
    fn mul_base(self, b: S::Base) -> Self {
        self.map_d(|x| x.mul_base(b), self.v.mul_base(b))
    }
    #[inline(always)]
    fn sqr(self) -> Self {
        let two_v = self.v.mul_f(2.0);
        self.map_d(|x| two_v * x, self.v.sqr())
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        let (s, c) = self.v.sin_cos();
        (self.map_d(|x| c * x, s), self.map_d(|x| -(s * x), c))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dual_derivatives_match_calculus() {
        // f(x, y) = sin(x) y² + 3 x y at (0.7, -1.3).
        let (x0, y0) = (0.7f64, -1.3f64);
        let x = Dual::<f64, 2>::variable(x0, 0);
        let y = Dual::<f64, 2>::variable(y0, 1);
        let (s, _) = x.sin_cos();
        let f = s * y.sqr() + (x * y).mul_f(3.0);
        assert!((f.v - (x0.sin() * y0 * y0 + 3.0 * x0 * y0)).abs() < 1e-15);
        assert!((f.d[0] - (x0.cos() * y0 * y0 + 3.0 * y0)).abs() < 1e-14);
        assert!((f.d[1] - (2.0 * x0.sin() * y0 + 3.0 * x0)).abs() < 1e-14);
        // Over an interval box the derivative encloses every pointwise derivative.
        let xi = Dual::<Interval, 2>::variable(Interval::new(0.6, 0.8).unwrap(), 0);
        let yi = Dual::<Interval, 2>::variable(Interval::new(-1.4, -1.2).unwrap(), 1);
        let (si, _) = xi.sin_cos();
        let fi = si * yi.sqr() + (xi * yi).mul_f(3.0);
        for a in [0.6f64, 0.7, 0.8] {
            for b in [-1.4, -1.3, -1.2] {
                assert!(fi.d[0].contains(a.cos() * b * b + 3.0 * b));
                assert!(fi.d[1].contains(2.0 * a.sin() * b + 3.0 * a));
            }
        }
    }
}
