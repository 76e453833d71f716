//! Affine arithmetic with rigorous rounding: `x = c + Σ_i a_i ε_i + [−e, e]`, `ε_i ∈ [−1, 1]`.
//!
//! The `N` noise symbols `ε_i` are shared by every quantity of one evaluation (here: the joint
//! coordinates of a configuration box, `q_i = mid_i + rad_i ε_i`), so the first-order
//! dependence of every intermediate on the box is kept exactly and cancels where the exact
//! values cancel — what the interval form of a chain of rotations loses (the wrapping effect)
//! and a mean-value form recovers only through an enclosure of the derivative. `e ≥ 0` collects
//! what is not tracked: the nonlinear remainders of products and of `sin`/`cos`, the widths of
//! interval coefficients (Θ), and every rounding error.
//!
//! **Rounding.** The centre and the coefficients are computed in round-to-nearest. For each,
//! the exact value of the operation on the (float) operands differs from the computed float by
//! at most `2⁻⁵² · (sum of the magnitudes of the terms formed) + 2⁻¹⁰⁷⁰` (each of at most three
//! roundings costs `u = 2⁻⁵³` of a magnitude not above that sum, plus a subnormal floor); that
//! bound is added to `e`. Every sum that forms `e` itself is rounded upward ([`up`]), so the
//! represented set always contains the exact real result: for all real points of the operands'
//! sets (the same `ε` for both, any point of each remainder), the exact result lies in the
//! returned set. `sin`/`cos` use the interval library's enclosures of `sin c`, `cos c` and
//! the Lagrange remainder `½ R² sup|sin|` (resp. `cos`) over `[c − R, c + R]`, `R` the total
//! radius.

use crate::interval::Interval;
use crate::scalar::Scalar;
use core::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// Relative allowance per operation (≥ 2u, covers up to two roundings of a magnitude).
const EPS: f64 = 1.0 / (1u64 << 52) as f64;
/// Absolute allowance per operation (subnormal underflow).
const TINY: f64 = 1.0 / (1u64 << 62) as f64 / (1u64 << 62) as f64 / (1u64 << 62) as f64 / (1u64 << 62) as f64;

/// A float `≥` the exact sum of the non-negative `x` and its rounding: `x (1 + 2⁻⁵²) + tiny`.
#[inline(always)]
fn up(x: f64) -> f64 {
    x + (x.abs() * EPS + TINY)
}

/// `c + Σ a_i ε_i + [−e, e]` (module doc).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Affine<const N: usize> {
    c: f64,
    a: [f64; N],
    e: f64,
}

impl<const N: usize> Affine<N> {
    /// The constant `c` (exact).
    #[inline]
    pub fn constant(c: f64) -> Self {
        Affine { c, a: [0.0; N], e: 0.0 }
    }
    /// The interval `x` as noise symbol `i`: `mid + rad ε_i` (a remainder only, when `i ≥ N`).
    pub fn variable(x: Interval, i: usize) -> Self {
        let c = x.mid();
        // [lo, hi] ⊆ c ± r, r rounded up.
        let r = up((x.hi() - c).max(c - x.lo()));
        let mut out = Affine::constant(c);
        if i < N {
            out.a[i] = r;
        } else {
            out.e = r;
        }
        out
    }
    /// An interval that depends on no noise symbol: `mid + [−rad, rad]`.
    pub fn from_interval(x: Interval) -> Self {
        Affine::variable(x, N)
    }
    /// `Σ |a_i| + e`, rounded up: the largest distance from the centre.
    #[inline]
    pub fn radius(&self) -> f64 {
        let mut s = self.e;
        for x in &self.a {
            s += x.abs();
        }
        up(s * (1.0 + (N + 1) as f64 * EPS))
    }
    /// The range `[c − R, c + R]`, outward rounded.
    pub fn to_interval(&self) -> Interval {
        let r = self.radius();
        Interval::centered(self.c, r)
    }
    /// `k · self` for a float `k`.
    #[inline(always)]
    fn scaled(self, k: f64) -> Self {
        let c = self.c * k;
        let mut err = c.abs();
        let mut a = [0.0; N];
        for i in 0..N {
            a[i] = self.a[i] * k;
            err += a[i].abs();
        }
        Affine { c, a, e: up(up(self.e * k.abs()) + up(err * EPS + (N + 1) as f64 * TINY)) }
    }
}

impl<const N: usize> Add for Affine<N> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        let c = self.c + o.c;
        let mut err = self.c.abs() + o.c.abs();
        let mut a = [0.0; N];
        for i in 0..N {
            a[i] = self.a[i] + o.a[i];
            err += self.a[i].abs() + o.a[i].abs();
        }
        Affine { c, a, e: up(up(self.e + o.e) + up(err * EPS + (N + 1) as f64 * TINY)) }
    }
}

impl<const N: usize> Neg for Affine<N> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Affine { c: -self.c, a: self.a.map(|x| -x), e: self.e }
    }
}

impl<const N: usize> Sub for Affine<N> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        self + (-o)
    }
}

impl<const N: usize> Mul for Affine<N> {
    type Output = Self;
    /// `(c + X + E)(c' + Y + E') = cc' + cY + c'X + [cE' + c'E + (X + E)(Y + E')]`, the bracket
    /// bounded by `|c| e' + |c'| e + R R'`.
    #[inline(always)]
    fn mul(self, o: Self) -> Self {
        let c = self.c * o.c;
        let mut err = c.abs();
        let mut a = [0.0; N];
        for i in 0..N {
            let (p, q) = (self.c * o.a[i], o.c * self.a[i]);
            a[i] = p + q;
            err += p.abs() + q.abs();
        }
        let (r, ro) = (self.radius(), o.radius());
        let quad = up(up(self.c.abs() * o.e) + up(o.c.abs() * self.e)) + up(r * ro);
        Affine { c, a, e: up(up(quad) + up(err * EPS + (N + 1) as f64 * TINY)) }
    }
}

impl<const N: usize> AddAssign for Affine<N> {
    #[inline(always)]
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

impl<const N: usize> SubAssign for Affine<N> {
    #[inline(always)]
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}

impl<const N: usize> Scalar for Affine<N> {
    type Base = Interval;
    #[inline(always)]
    fn zero() -> Self {
        Affine::constant(0.0)
    }
    #[inline(always)]
    fn from_f64(c: f64) -> Self {
        Affine::constant(c)
    }
    #[inline(always)]
    fn from_base(b: Interval) -> Self {
        Affine::from_interval(b)
    }
    #[inline(always)]
    fn mul_f(self, c: f64) -> Self {
        self.scaled(c)
    }
    /// `x · [b_m − b_r, b_m + b_r] ⊆ x b_m + [−(|c| + R) b_r, (|c| + R) b_r]`.
    #[inline(always)]
    fn mul_base(self, b: Interval) -> Self {
        let bm = b.mid();
        let br = up((b.hi() - bm).max(bm - b.lo()));
        let mut out = self.scaled(bm);
        if br > 0.0 {
            out.e = up(out.e + up(up(self.c.abs() + self.radius()) * br));
        }
        out
    }
    /// `(c + D)² = c² + 2cD + D²` with `D² ∈ [0, R²]`: centred, `c² + R²/2 + 2cD ± R²/2`.
    fn sqr(self) -> Self {
        let r = self.radius();
        let half = up(up(r * r) * 0.5);
        let d2 = Affine { c: 0.0, a: self.a, e: self.e }.scaled(2.0 * self.c);
        let c2 = self.c * self.c;
        let c = c2 + half;
        let err = up((c2.abs() + half + c.abs()) * EPS + 2.0 * TINY);
        Affine { c, a: d2.a, e: up(up(d2.e + half) + err) }
    }
    fn sin_cos(self) -> (Self, Self) {
        let r = self.radius();
        let (s, c) = Interval::point(self.c).sin_cos();
        let range = Interval::centered(self.c, r);
        let (sr, cr) = range.sin_cos();
        // x − c = D (centre 0, the coefficients and remainder of self).
        let d = Affine { c: 0.0, a: self.a, e: self.e };
        let lag = |bound: f64| up(up(r * r) * 0.5 * bound);
        // sin x = sin c + cos c · D − ½ sin ξ D²;  cos x = cos c − sin c · D − ½ cos ξ D².
        let sin = d.mul_base(c) + Affine::from_interval(s);
        let cos = (-d).mul_base(s) + Affine::from_interval(c);
        let sin = Affine { e: up(sin.e + lag(sr.mag())), ..sin };
        let cos = Affine { e: up(cos.e + lag(cr.mag())), ..cos };
        (sin, cos)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::interval::tests::Lcg;
    impl Lcg {
        fn sym(&mut self) -> f64 {
            2.0 * self.unit() - 1.0
        }
    }

    /// A composition of every operation, for the interval and the affine forms ([`f_f64`]: the
    /// same in f64).
    fn f<S: Scalar<Base = Interval>>(x: &[S; 3], b: Interval) -> S {
        let (s0, c0) = x[0].sin_cos();
        let (s1, c1) = (x[1] + x[2].mul_f(0.5)).sin_cos();
        let p = s0 * c1 - c0.mul_f(3.0) * s1 + x[2].sqr();
        let q = (p * x[1] - x[0]).mul_base(b) + S::from_base(b);
        let (s2, _) = (q * s0).sin_cos();
        q - s2 + p.sqr() * c0
    }

    /// Every value at points of the box (and of the coefficient's interval) lies in the affine
    /// enclosure's range, up to the f64 reference's own rounding.
    #[test]
    fn affine_enclosures_contain_the_values_at_every_point() {
        let mut rng = Lcg(7);
        for case in 0..400 {
            let half = [1e-6, 1e-3, 0.05, 0.3, 1.0, 2.5][case % 6];
            let mid: Vec<f64> = (0..3).map(|_| 3.0 * rng.sym()).collect();
            let boxes: Vec<Interval> = mid.iter().map(|m| Interval::centered(*m, half)).collect();
            let b = Interval::centered(rng.sym(), 0.2 * rng.unit());
            let xa: [Affine<3>; 3] = core::array::from_fn(|i| Affine::variable(boxes[i], i));
            let enc = f(&xa, b).to_interval();
            let xi: [Interval; 3] = core::array::from_fn(|i| boxes[i]);
            let natural = f(&xi, b);
            for _ in 0..200 {
                let x: [f64; 3] =
                    core::array::from_fn(|i| boxes[i].lo() + (boxes[i].hi() - boxes[i].lo()) * rng.unit());
                let bv = b.lo() + (b.hi() - b.lo()) * rng.unit();
                let v = f_f64(&x, bv);
                let tol = 1e-12 * (1.0 + v.abs());
                assert!(enc.lo() - tol <= v && v <= enc.hi() + tol, "case {case}: {v} outside {enc:?}");
                assert!(natural.lo() - tol <= v && v <= natural.hi() + tol);
            }
        }
    }

    fn f_f64(x: &[f64; 3], b: f64) -> f64 {
        let (s0, c0) = x[0].sin_cos();
        let (s1, c1) = (x[1] + x[2] * 0.5).sin_cos();
        let p = s0 * c1 - c0 * 3.0 * s1 + x[2] * x[2];
        let q = (p * x[1] - x[0]) * b + b;
        let (s2, _) = (q * s0).sin_cos();
        q - s2 + p * p * c0
    }

    /// On small boxes affine arithmetic keeps the first-order dependence: where the interval
    /// form's width stays of the box's order however small the box (wrapping of `x − x`,
    /// `sin²x + cos²x`), the affine width shrinks with the box squared or vanishes.
    #[test]
    fn affine_forms_cancel_what_intervals_cannot() {
        let x = Interval::centered(0.7, 1e-3);
        let xa = Affine::<1>::variable(x, 0);
        assert!((xa - xa).to_interval().width() < 1e-15);
        assert!((x - x).width() > 1.9e-3);
        let (s, c) = xa.sin_cos();
        let one = s.sqr() + c.sqr();
        assert!(one.to_interval().width() < 1e-5, "{:?}", one.to_interval());
        let (si, ci) = x.sin_cos();
        assert!((si.sqr() + ci.sqr()).width() > 1e-3);
        // A rotation's wrapping: turning (1, 0) by q and back by q returns (1, 0).
        let (sq, cq) = xa.sin_cos();
        let (u, v) = (cq, sq);
        let back = u * cq + v * sq;
        assert!(back.to_interval().width() < 1e-5 && back.to_interval().contains(1.0));
    }

    /// Rounding: sums of many tiny and huge terms stay enclosed (the exact sum of the floats).
    #[test]
    fn rounding_errors_are_carried() {
        let mut x = Affine::<2>::constant(1e16);
        for _ in 0..1000 {
            x += Affine::constant(1.0);
        }
        // The exact result is 1e16 + 1000; the centre alone would say 1e16.
        assert!(x.to_interval().contains(1e16 + 1000.0), "{:?}", x.to_interval());
        let y = Affine::<2>::constant(0.1) * Affine::constant(3.0);
        assert!(y.to_interval().contains(0.30000000000000004) && y.to_interval().lo() < 0.3 + 1e-16);
    }
}
