//! A closed real interval `[lo, hi]` with outward rounding.
//!
//! **Rounding argument.** IEEE 754 `+ − × ÷ √` in round-to-nearest return the exact result
//! rounded to a neighbouring float, so the exact result lies in `[next_down(r), next_up(r)]`.
//! Every operation here computes its endpoint candidates in round-to-nearest and then moves the
//! lower endpoint one float down and the upper one float up (`f64::next_down`/`next_up`), so the
//! exact real result of the operation on any reals inside the operands lies inside the returned
//! interval. For a product the four endpoint products are formed first and only the smallest is
//! moved down and the largest up: `min_i pred(p_i) = pred(min_i p_i)`, since
//! `pred` is monotone.
//!
//! `exp` is monotone: the C library's value at each endpoint, widened by `4 ulp` (relative
//! `2⁻⁵⁰`) plus four of the smallest subnormal, then moved one float outward (glibc documents
//! less than 1 ulp for `exp`; a test checks 20 000 arguments against a double-double reference).
//!
//! `sin` and `cos` of an endpoint come from the C library; glibc documents at most 1 ulp of
//! error on x86-64 and a test here checks 20 000 arguments against a double-double reference.
//! Each such value is widened by `4 ulp + 2⁻⁶⁰` (relative `2⁻⁵⁰` plus an absolute floor, so
//! values near the zeros of sin and cos are covered too). Between endpoints the range is the
//! hull of the endpoint values and of ±1 wherever a critical point `π/2 + kπ` (sin) or `kπ`
//! (cos) may lie inside; "may" is decided with a tolerance of `10⁻⁹ (1 + |t|)` on
//! `t = (x − offset)/period`, far above the floating-point error of `t`, so a critical point
//! is never missed (one just outside only loosens the result).
//!
//! Intervals contain reals only: `0 · ∞` is taken as 0 (the NaN it produces in floating point
//! is skipped by `min`/`max`). An interval with a NaN endpoint is never built by the
//! constructors; the public functions of this crate check their inputs for finiteness.

use core::fmt;
use core::ops::{Add, AddAssign, Div, Mul, Neg, Sub, SubAssign};

/// `[lo, hi]` with `lo ≤ hi`, both finite or infinite, never NaN (see the module doc).
#[derive(Clone, Copy, PartialEq, Default)]
pub struct Interval {
    lo: f64,
    hi: f64,
}

impl fmt::Debug for Interval {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "[{:e}, {:e}]", self.lo, self.hi)
    }
}

impl fmt::Display for Interval {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "[{}, {}]", self.lo, self.hi)
    }
}

/// `φ = u (1 + 2u)`, `u = 2⁻⁵³` (Rump, Zimmermann, Boldo & Melquiond 2009).
const PHI: f64 = 1.0 / (1u64 << 53) as f64 * (1.0 + 2.0 / (1u64 << 53) as f64);
/// The smallest positive subnormal, `2⁻¹⁰⁷⁴`.
const ETA: f64 = f64::from_bits(1);

/// A float `≤ pred(x)`: `x − (φ|x| + η)` in round-to-nearest (Rump, Zimmermann, Boldo &
/// Melquiond, "Computing predecessor and successor in rounding to nearest", BIT 49, 2009:
/// the result is `pred(x)` or `pred(pred(x))`). Branch-free, unlike `f64::next_down`.
#[inline(always)]
fn down(x: f64) -> f64 {
    x - (x.abs() * PHI + ETA)
}

/// A float `≥ succ(x)`: `x + (φ|x| + η)` (see [`down`]).
#[inline(always)]
fn up(x: f64) -> f64 {
    x + (x.abs() * PHI + ETA)
}

/// `min` of two non-NaN floats (one compare; `f64::min`'s NaN handling is not needed).
#[inline(always)]
fn min2(a: f64, b: f64) -> f64 {
    if a < b { a } else { b }
}

/// `max` of two non-NaN floats.
#[inline(always)]
fn max2(a: f64, b: f64) -> f64 {
    if a > b { a } else { b }
}

/// Error allowance of a C-library `sin`/`cos` value `s`: 4 ulp (relative `2⁻⁵⁰`) plus `2⁻⁶⁰`.
#[inline]
fn trig_slack(s: f64) -> f64 {
    s.abs() * (1.0 / (1u64 << 50) as f64) + 1.0 / (1u64 << 60) as f64
}

/// Error allowance of a C-library `exp` value `v ≥ 0`: 4 ulp (relative `2⁻⁵⁰`) plus `4·2⁻¹⁰⁷⁴`
/// (the ulp of a subnormal result).
#[inline]
fn exp_slack(v: f64) -> f64 {
    v * (1.0 / (1u64 << 50) as f64) + 4.0 * ETA
}

/// Whether a point `offset + k·period` (k integer) may lie in `[lo, hi]`.
#[inline]
fn may_contain_critical(lo: f64, hi: f64, offset: f64, period: f64) -> bool {
    let tl = (lo - offset) / period;
    let th = (hi - offset) / period;
    let tol = 1e-9 * (1.0 + tl.abs().max(th.abs()));
    (tl - tol).ceil() <= (th + tol).floor()
}

/// Beyond this magnitude sin and cos return `[−1, 1]`.
const TRIG_LIMIT: f64 = 1.0e8;

impl Interval {
    /// `[0, 0]`.
    pub const ZERO: Interval = Interval { lo: 0.0, hi: 0.0 };
    /// `[1, 1]`.
    pub const ONE: Interval = Interval { lo: 1.0, hi: 1.0 };
    /// `[−∞, ∞]`.
    pub const ENTIRE: Interval = Interval { lo: f64::NEG_INFINITY, hi: f64::INFINITY };

    /// `[lo, hi]`, or `None` unless `lo ≤ hi` (NaN fails).
    #[inline]
    pub fn new(lo: f64, hi: f64) -> Option<Interval> {
        if lo <= hi { Some(Interval { lo, hi }) } else { None }
    }
    /// The degenerate interval `[x, x]` (x must not be NaN: NaN gives `[−∞, ∞]`).
    #[inline]
    pub fn point(x: f64) -> Interval {
        if x.is_nan() { Interval::ENTIRE } else { Interval { lo: x, hi: x } }
    }
    /// `[c − r, c + r]` rounded outward (`r ≥ 0`; a negative or NaN `r` is taken as 0).
    pub fn centered(c: f64, r: f64) -> Interval {
        let r = if r > 0.0 { r } else { 0.0 };
        Interval::point(c) + Interval { lo: -r, hi: r }
    }
    /// `[−r, r]` for `r ≥ 0` (else `[0, 0]`).
    pub fn symmetric(r: f64) -> Interval {
        let r = if r > 0.0 { r } else { 0.0 };
        Interval { lo: -r, hi: r }
    }
    /// The smallest interval containing both `a` and `b` (in either order, NaN-free).
    pub fn hull_of(a: f64, b: f64) -> Interval {
        Interval::point(a).hull(Interval::point(b))
    }
    /// Lower endpoint.
    #[inline]
    pub fn lo(self) -> f64 {
        self.lo
    }
    /// Upper endpoint.
    #[inline]
    pub fn hi(self) -> f64 {
        self.hi
    }
    /// A float in the interval close to its centre (exact for degenerate intervals).
    #[inline]
    pub fn mid(self) -> f64 {
        if self.lo == self.hi {
            return self.lo;
        }
        let m = 0.5 * self.lo + 0.5 * self.hi;
        if m.is_finite() { m.clamp(self.lo, self.hi) } else { 0.0f64.clamp(self.lo, self.hi) }
    }
    /// Upper bound of `hi − lo`.
    #[inline]
    pub fn width(self) -> f64 {
        up(self.hi - self.lo).max(0.0)
    }
    /// Upper bound of the radius: `max(hi − mid, mid − lo)` rounded up, so that
    /// `self ⊆ [mid − rad, mid + rad]`.
    #[inline]
    pub fn rad(self) -> f64 {
        let m = self.mid();
        up(self.hi - m).max(up(m - self.lo)).max(0.0)
    }
    /// Magnitude `max(|lo|, |hi|) = max_{x ∈ self} |x|` (exact).
    #[inline]
    pub fn mag(self) -> f64 {
        self.lo.abs().max(self.hi.abs())
    }
    /// Mignitude `min_{x ∈ self} |x|` (exact).
    #[inline]
    pub fn mig(self) -> f64 {
        if self.lo > 0.0 {
            self.lo
        } else if self.hi < 0.0 {
            -self.hi
        } else {
            0.0
        }
    }
    /// Whether `x ∈ self`.
    #[inline]
    pub fn contains(self, x: f64) -> bool {
        self.lo <= x && x <= self.hi
    }
    /// Whether `other ⊆ self`.
    #[inline]
    pub fn contains_interval(self, other: Interval) -> bool {
        self.lo <= other.lo && other.hi <= self.hi
    }
    /// Both endpoints finite.
    #[inline]
    pub fn is_finite(self) -> bool {
        self.lo.is_finite() && self.hi.is_finite()
    }
    /// The convex hull of both.
    #[inline]
    pub fn hull(self, o: Interval) -> Interval {
        Interval { lo: self.lo.min(o.lo), hi: self.hi.max(o.hi) }
    }
    /// The intersection, `None` when empty.
    #[inline]
    pub fn intersect(self, o: Interval) -> Option<Interval> {
        Interval::new(self.lo.max(o.lo), self.hi.min(o.hi))
    }
    /// The intersection where it is not empty, else `self` (both must contain the same
    /// unknown, so an empty intersection can only come from rounding slack: keep `self`).
    #[inline]
    pub fn intersect_or_self(self, o: Interval) -> Interval {
        self.intersect(o).unwrap_or(self)
    }
    /// `[lo, mid]` and `[mid, hi]`.
    pub fn bisect(self) -> (Interval, Interval) {
        let m = self.mid();
        (Interval { lo: self.lo, hi: m }, Interval { lo: m, hi: self.hi })
    }
    /// `{x²}` (tighter than `x·x` when the interval straddles 0).
    #[inline]
    pub fn sqr(self) -> Interval {
        let (a, b) = (self.lo * self.lo, self.hi * self.hi);
        if self.lo >= 0.0 {
            Interval { lo: down(a).max(0.0), hi: up(b) }
        } else if self.hi <= 0.0 {
            Interval { lo: down(b).max(0.0), hi: up(a) }
        } else {
            Interval { lo: 0.0, hi: up(a.max(b)) }
        }
    }
    /// `{√x : x ∈ self, x ≥ 0}`: the negative part is dropped (`[0, 0]` when `hi < 0`).
    pub fn sqrt(self) -> Interval {
        let lo = if self.lo > 0.0 { down(self.lo.sqrt()).max(0.0) } else { 0.0 };
        let hi = if self.hi > 0.0 { up(self.hi.sqrt()) } else { 0.0 };
        Interval { lo, hi }
    }
    /// `{|x|}`.
    #[inline]
    pub fn abs(self) -> Interval {
        Interval { lo: self.mig(), hi: self.mag() }
    }
    /// `{c x}` for a float `c` (exact), rounded outward.
    #[inline]
    pub fn mul_f(self, c: f64) -> Interval {
        let (a, b) = (self.lo * c, self.hi * c);
        if c >= 0.0 { Interval { lo: down(a), hi: up(b) } } else { Interval { lo: down(b), hi: up(a) } }
    }
    /// `{e^x}` (see the module doc): `[0, ·]` from a lower end `−∞`, `[·, ∞]` from an upper
    /// end past the overflow threshold.
    pub fn exp(self) -> Interval {
        let lo = if self.lo == f64::NEG_INFINITY {
            0.0
        } else {
            // A value that overflowed to ∞ is at least the largest float less its allowance.
            let v = self.lo.exp().min(f64::MAX);
            down(v - exp_slack(v)).max(0.0)
        };
        let hi = if self.hi == f64::INFINITY {
            f64::INFINITY
        } else {
            let v = self.hi.exp();
            if v.is_finite() { up(v + exp_slack(v)) } else { f64::INFINITY }
        };
        Interval { lo, hi }
    }
    /// `{sin x}` (see the module doc).
    pub fn sin(self) -> Interval {
        self.trig(f64::sin, core::f64::consts::FRAC_PI_2, -core::f64::consts::FRAC_PI_2)
    }
    /// `{cos x}` (see the module doc).
    pub fn cos(self) -> Interval {
        self.trig(f64::cos, 0.0, core::f64::consts::PI)
    }
    /// `({sin x}, {cos x})`.
    #[inline]
    pub fn sin_cos(self) -> (Interval, Interval) {
        if self.lo == self.hi && self.lo.is_finite() && self.lo.abs() <= TRIG_LIMIT {
            let (s, c) = self.lo.sin_cos();
            let (es, ec) = (trig_slack(s), trig_slack(c));
            let clamp = |v: f64, e: f64| Interval { lo: down(v - e).max(-1.0), hi: up(v + e).min(1.0) };
            return (clamp(s, es), clamp(c, ec));
        }
        (self.sin(), self.cos())
    }
    fn trig(self, f: fn(f64) -> f64, max_at: f64, min_at: f64) -> Interval {
        const TWO_PI: f64 = 2.0 * core::f64::consts::PI;
        let full = Interval { lo: -1.0, hi: 1.0 };
        if !self.is_finite() || self.lo.abs().max(self.hi.abs()) > TRIG_LIMIT || self.hi - self.lo >= TWO_PI {
            return full;
        }
        let (a, b) = (f(self.lo), f(self.hi));
        let mut lo = down(a.min(b) - trig_slack(a.min(b)));
        let mut hi = up(a.max(b) + trig_slack(a.max(b)));
        if may_contain_critical(self.lo, self.hi, max_at, TWO_PI) {
            hi = 1.0;
        }
        if may_contain_critical(self.lo, self.hi, min_at, TWO_PI) {
            lo = -1.0;
        }
        Interval { lo: lo.max(-1.0), hi: hi.min(1.0) }
    }
}

impl Add for Interval {
    type Output = Interval;
    #[inline(always)]
    fn add(self, o: Interval) -> Interval {
        Interval { lo: down(self.lo + o.lo), hi: up(self.hi + o.hi) }
    }
}

impl Sub for Interval {
    type Output = Interval;
    #[inline(always)]
    fn sub(self, o: Interval) -> Interval {
        Interval { lo: down(self.lo - o.hi), hi: up(self.hi - o.lo) }
    }
}

impl Neg for Interval {
    type Output = Interval;
    #[inline(always)]
    fn neg(self) -> Interval {
        Interval { lo: -self.hi, hi: -self.lo }
    }
}

impl Mul for Interval {
    type Output = Interval;
    #[inline(always)]
    fn mul(self, o: Interval) -> Interval {
        let p1 = self.lo * o.lo;
        let p2 = self.lo * o.hi;
        let p3 = self.hi * o.lo;
        let p4 = self.hi * o.hi;
        // 0·∞ = NaN can only arise from an infinite endpoint; with finite operands (what the
        // public functions accept) every product is a number.
        Interval { lo: down(min2(min2(p1, p2), min2(p3, p4))), hi: up(max2(max2(p1, p2), max2(p3, p4))) }
    }
}

impl Div for Interval {
    type Output = Interval;
    /// `{x / y}`; `[−∞, ∞]` when the divisor contains 0.
    fn div(self, o: Interval) -> Interval {
        if o.lo <= 0.0 && o.hi >= 0.0 {
            return Interval::ENTIRE;
        }
        let p1 = self.lo / o.lo;
        let p2 = self.lo / o.hi;
        let p3 = self.hi / o.lo;
        let p4 = self.hi / o.hi;
        Interval { lo: down(p1.min(p2).min(p3.min(p4))), hi: up(p1.max(p2).max(p3.max(p4))) }
    }
}

impl AddAssign for Interval {
    #[inline(always)]
    fn add_assign(&mut self, o: Interval) {
        *self = *self + o;
    }
}

impl SubAssign for Interval {
    #[inline(always)]
    fn sub_assign(&mut self, o: Interval) {
        *self = *self - o;
    }
}

impl From<f64> for Interval {
    fn from(x: f64) -> Interval {
        Interval::point(x)
    }
}

/// `a + b = s + e` exactly, `s = fl(a + b)` (Knuth's TwoSum; finite operands): an error-free
/// transformation, for exact decisions in tests and references.
pub fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// `a b = p + e` exactly, `p = fl(a b)` (a fused multiply-add; no underflow).
pub fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A small deterministic generator (tests only).
    pub(crate) struct Lcg(pub(crate) u64);
    impl Lcg {
        pub(crate) fn unit(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, a: f64, b: f64) -> f64 {
            a + (b - a) * self.unit()
        }
        fn interval(&mut self, scale: f64) -> Interval {
            let a = self.range(-scale, scale);
            let w = if self.unit() < 0.2 { 0.0 } else { self.range(0.0, scale) };
            Interval::new(a, a + w).unwrap()
        }
    }

    /// `lo ≤ s + e ≤ hi` decided exactly for a double-double.
    fn dd_inside(iv: Interval, (s, e): (f64, f64)) -> bool {
        let lo_ok = iv.lo < s || (iv.lo == s && e >= 0.0);
        let hi_ok = s < iv.hi || (s == iv.hi && e <= 0.0);
        lo_ok && hi_ok
    }

    #[test]
    fn arithmetic_contains_every_exact_result() {
        let mut r = Lcg(1);
        for _ in 0..20_000 {
            let scale = 10f64.powf(r.range(-8.0, 8.0));
            let (x, y) = (r.interval(scale), r.interval(scale));
            for _ in 0..4 {
                let a = if r.unit() < 0.3 { x.lo } else { r.range(x.lo, x.hi) };
                let b = if r.unit() < 0.3 { y.hi } else { r.range(y.lo, y.hi) };
                assert!(dd_inside(x + y, two_sum(a, b)), "{x:?}+{y:?} at {a} {b}");
                assert!(dd_inside(x - y, two_sum(a, -b)), "{x:?}-{y:?}");
                assert!(dd_inside(x * y, two_prod(a, b)), "{x:?}*{y:?} at {a} {b}");
                assert!(dd_inside(x.sqr(), two_prod(a, a)), "{x:?}²");
                assert!(dd_inside(x.mul_f(b), two_prod(a, b)), "{x:?}·{b}");
                if !y.contains(0.0) {
                    // a/b: q = RN(a/b), the remainder a − q b is exact with an fma.
                    let q = a / b;
                    let rem = (-q).mul_add(b, a);
                    let e = rem / b; // sign of the error is the sign of rem/b
                    assert!(dd_inside(x / y, (q, e)), "{x:?}/{y:?}");
                }
                let s = a.abs().sqrt();
                let rem = (-s).mul_add(s, a.abs());
                assert!(dd_inside(x.abs().sqrt(), (s, rem / (2.0 * s + f64::MIN_POSITIVE))), "√{x:?}");
            }
        }
    }

    #[test]
    fn degenerate_intervals_are_the_float_result_within_rounding() {
        let mut r = Lcg(2);
        for _ in 0..10_000 {
            let (a, b) = (r.range(-100.0, 100.0), r.range(-100.0, 100.0));
            let (x, y) = (Interval::point(a), Interval::point(b));
            for (iv, v) in [(x + y, a + b), (x - y, a - b), (x * y, a * b), (x.sin(), a.sin()), (x.cos(), a.cos())] {
                assert!(iv.contains(v));
                assert!(iv.width() <= 1e-14 * (1.0 + v.abs()), "{iv:?} for {v}");
            }
            let (s, c) = x.sin_cos();
            assert!(s.contains(a.sin()) && c.contains(a.cos()) && s.width() < 4e-15 && c.width() < 4e-15);
        }
    }

    /// Double-double product, sum, and quotient by a float (`(hi, lo)` pairs).
    fn mul((a, ae): (f64, f64), (b, be): (f64, f64)) -> (f64, f64) {
        let (p, e) = two_prod(a, b);
        two_sum(p, e + a * be + ae * b)
    }
    fn add((a, ae): (f64, f64), (b, be): (f64, f64)) -> (f64, f64) {
        let (s, e) = two_sum(a, b);
        two_sum(s, e + ae + be)
    }
    /// The remainder of the leading quotient is exact.
    fn div((a, ae): (f64, f64), d: f64) -> (f64, f64) {
        let q = a / d;
        let (p, e) = two_prod(q, d);
        two_sum(q, (((a - p) - e) + ae) / d)
    }

    /// sin and cos of `x` in double-double: reduction by 2π in double-double, then Taylor.
    fn dd_sin_cos(x: f64) -> (f64, f64) {
        // 2π = TP_HI + TP_LO (+ 1e-32).
        const TP_HI: f64 = core::f64::consts::TAU;
        const TP_LO: f64 = 2.4492935982947064e-16;
        let k = (x / TP_HI).round();
        let (p, pe) = two_prod(k, TP_HI);
        let (r, re) = two_sum(x, -p);
        let r_lo = re - pe - k * TP_LO;
        let (r, r_lo) = two_sum(r, r_lo);
        // Taylor in double-double arithmetic (|r| ≤ π): 40 terms.
        let rr = (r, r_lo);
        let r2 = mul(rr, rr);
        let (mut sin, mut cos) = ((0.0, 0.0), (0.0, 0.0));
        let mut term_s = rr;
        let mut term_c = (1.0, 0.0);
        for n in 0..40 {
            sin = add(sin, term_s);
            cos = add(cos, term_c);
            let ds = ((2 * n + 2) * (2 * n + 3)) as f64;
            let dc = ((2 * n + 1) * (2 * n + 2)) as f64;
            let ts = mul(term_s, r2);
            let tc = mul(term_c, r2);
            term_s = div(ts, -ds);
            term_c = div(tc, -dc);
        }
        (sin.0 + sin.1, cos.0 + cos.1)
    }

    #[test]
    fn the_c_library_trig_is_within_the_allowance() {
        let mut r = Lcg(3);
        for i in 0..20_000 {
            let x = if i % 2 == 0 {
                r.range(-20.0, 20.0)
            } else {
                // Near the zeros and extrema: k π/2 + tiny.
                (r.range(-12.0, 12.0)).round() * core::f64::consts::FRAC_PI_2 + r.range(-1e-6, 1e-6)
            };
            let (s, c) = dd_sin_cos(x);
            assert!((x.sin() - s).abs() <= trig_slack(s) / 4.0, "sin {x}: {} vs {s}", x.sin());
            assert!((x.cos() - c).abs() <= trig_slack(c) / 4.0, "cos {x}: {} vs {c}", x.cos());
        }
    }

    #[test]
    fn sin_cos_contain_every_point_of_wide_and_critical_intervals() {
        let mut r = Lcg(4);
        for i in 0..20_000 {
            let x = if i % 3 == 0 {
                let k = r.range(-10.0, 10.0).round() * core::f64::consts::FRAC_PI_2;
                let a = k + r.range(-1e-6, 1e-6);
                Interval::hull_of(a, a + r.range(0.0, 1e-6))
            } else {
                let s = r.range(0.0, 8.0);
                r.interval(s)
            };
            let (s, c) = x.sin_cos();
            assert!(s == x.sin() || x.lo() == x.hi());
            for k in 0..=8 {
                let a = x.lo + (x.hi - x.lo) * k as f64 / 8.0;
                let (es, ec) = dd_sin_cos(a);
                assert!(s.contains(es) && c.contains(ec), "{x:?}: {s:?} {c:?} at {a}");
            }
        }
        // A critical point inside: the extremum is reached; one just outside: it is not.
        let pio2 = core::f64::consts::FRAC_PI_2;
        assert_eq!(Interval::hull_of(pio2 - 1e-12, pio2 + 1e-12).sin().hi(), 1.0);
        assert_eq!(Interval::hull_of(-1e-12, 1e-12).cos().hi(), 1.0);
        assert_eq!(Interval::hull_of(3.0, 3.3).cos().lo(), -1.0);
        assert!(Interval::hull_of(pio2 + 1e-6, pio2 + 0.1).sin().hi() < 1.0 - 1e-13);
        assert!(Interval::hull_of(0.1, 0.2).sin().width() < 0.1);
        assert_eq!(Interval::hull_of(-10.0, 10.0).sin(), Interval::new(-1.0, 1.0).unwrap());
    }

    /// `e^x` in double-double: `x = k ln 2 + r` in double-double, Taylor in `r` (`|r| ≤ 0.35`),
    /// then `2^k` (exact). For `|x| ≤ 700`, so that `2^k` is a normal float.
    fn dd_exp(x: f64) -> (f64, f64) {
        // ln 2 = LN2_HI + LN2_LO (+ 6e-34).
        const LN2_HI: f64 = core::f64::consts::LN_2;
        const LN2_LO: f64 = 2.3190468138462996e-17;
        let k = (x / LN2_HI).round();
        let (p, pe) = two_prod(k, LN2_HI);
        let (r, re) = two_sum(x, -p);
        let (r, r_lo) = two_sum(r, re - pe - k * LN2_LO);
        let (mut sum, mut term) = ((0.0, 0.0), (1.0, 0.0));
        for n in 1..40 {
            sum = add(sum, term);
            term = div(mul(term, (r, r_lo)), n as f64);
        }
        let scale = 2f64.powi(k as i32);
        (sum.0 * scale, sum.1 * scale)
    }

    #[test]
    fn exp_contains_the_exact_value_and_the_c_library_is_within_the_allowance() {
        let mut r = Lcg(5);
        for i in 0..20_000 {
            let x = match i % 4 {
                0 => r.range(-700.0, 700.0),
                1 => r.range(-1.0, 1.0),
                2 => r.range(-1e-6, 1e-6),
                _ => r.range(-40.0, 40.0),
            };
            let e = dd_exp(x);
            assert!((x.exp() - e.0).abs() <= exp_slack(e.0) / 4.0, "exp {x}: {} vs {e:?}", x.exp());
            let iv = Interval::point(x).exp();
            assert!(dd_inside(iv, e), "{iv:?} for e^{x} = {e:?}");
            assert!(iv.width() <= 1e-14 * e.0, "{iv:?}");
            // Wide intervals: monotone, the end points' values.
            let y = r.interval(1.0 + x.abs().min(300.0));
            let ey = y.exp();
            for k in 0..=4 {
                let a = y.lo + (y.hi - y.lo) * k as f64 / 4.0;
                if a.abs() <= 700.0 {
                    assert!(dd_inside(ey, dd_exp(a)), "{ey:?} at {a}");
                }
            }
        }
        assert!(Interval::point(0.0).exp().contains(1.0));
        // The extremes: no NaN, a lower end of 0 below the subnormals, ∞ above the floats.
        let huge = Interval::new(-1e308, 1e308).unwrap().exp();
        assert_eq!((huge.lo(), huge.hi()), (0.0, f64::INFINITY));
        let big = Interval::point(710.0).exp();
        assert!(big.lo() > 1e308 && big.hi() == f64::INFINITY);
        let tiny = Interval::point(-744.0).exp();
        assert!(tiny.lo() >= 0.0 && tiny.hi() > 0.0 && tiny.hi() < 1e-320);
        assert_eq!(Interval::new(f64::NEG_INFINITY, 0.0).unwrap().exp().lo(), 0.0);
    }

    #[test]
    fn set_operations() {
        let a = Interval::new(-1.0, 2.0).unwrap();
        let b = Interval::new(1.5, 3.0).unwrap();
        assert_eq!(a.hull(b), Interval::new(-1.0, 3.0).unwrap());
        assert_eq!(a.intersect(b), Interval::new(1.5, 2.0));
        assert!(a.intersect(Interval::point(5.0)).is_none());
        assert_eq!(a.mag(), 2.0);
        assert_eq!(a.mig(), 0.0);
        assert_eq!(b.mig(), 1.5);
        assert!(Interval::new(1.0, 0.0).is_none() && Interval::new(f64::NAN, 0.0).is_none());
        let (l, r) = a.bisect();
        assert_eq!((l.lo(), l.hi(), r.lo(), r.hi()), (-1.0, 0.5, 0.5, 2.0));
        assert!(a.rad() >= 1.5 && Interval::centered(a.mid(), a.rad()).contains_interval(a));
        assert_eq!(a / Interval::new(-1.0, 1.0).unwrap(), Interval::ENTIRE);
        assert_eq!(Interval::new(-4.0, 9.0).unwrap().sqrt().lo(), 0.0);
        assert_eq!(Interval::new(-2.0, 3.0).unwrap().sqr().lo(), 0.0);
    }
}
