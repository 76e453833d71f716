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
//! `exp`, `sin` and `cos` use no C library: a point `x` is reduced, `r = x − k·c` with `c = ln 2`
//! or `π/2` held as a float plus an enclosed remainder (`c_hi + [c_lo]`, from 100 digits) and
//! the product `k·c_hi` split exactly (Dekker), so `r` is an interval that holds the exact
//! reduced argument. The Taylor polynomial is then evaluated by Horner's rule in this interval
//! arithmetic and the Lagrange remainder (`|r|^(n+1)/(n+1)!`, times `e^|r|` for `exp`) is added:
//! the exact value lies inside, by the rounding argument above and nothing else. `exp` scales by
//! `2^k` (exact powers of two, outward rounding for subnormal results) and is monotone, so an
//! interval's image is that of its ends.
//!
//! Between the ends of an interval `sin` and `cos` take the hull of the ends' enclosures and of
//! ±1 wherever a critical point `π/2 + kπ` (sin) or `kπ` (cos) may lie inside; "may" is decided
//! with a tolerance of `10⁻⁹ (1 + |t|)` on `t = (x − offset)/period`, far above the
//! floating-point error of `t`, so a critical point is never missed (one just outside only
//! loosens the result).
//!
//! Intervals contain reals only: an end at `±∞` stands for reals beyond every float (an
//! overflow gives `[MAX, ∞]`), and `0 · ∞` is taken as 0 (a product maps the NaN it produces in
//! floating point to 0; a quotient's `min`/`max` skip it). An interval with a NaN endpoint is
//! never built by the constructors; the public functions of this crate check their inputs for
//! finiteness.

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
/// the result is `pred(x)` or `pred(pred(x))`). A lower end that overflowed to `+∞` stands for
/// a real above the largest float, so it becomes `MAX` (the formula would give `∞ − ∞`, NaN).
/// One well-predicted compare, unlike `f64::next_down`'s classification.
#[inline(always)]
const fn down(x: f64) -> f64 {
    if x == f64::INFINITY { f64::MAX } else { x - (x.abs() * PHI + ETA) }
}

/// A float `≥ succ(x)`: `x + (φ|x| + η)`; `−∞` becomes `−MAX` (see [`down`]).
#[inline(always)]
const fn up(x: f64) -> f64 {
    if x == f64::NEG_INFINITY { -f64::MAX } else { x + (x.abs() * PHI + ETA) }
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

/// `π/2 = FRAC_PI_2 + t`, `t ∈ [PIO2_LO.0, PIO2_LO.1]` (the two floats around the exact
/// remainder `6.1232339957367658e-17 − 1.5e-33`).
const PIO2_LO: (f64, f64) = (6.123233995736765e-17, 6.123233995736766e-17);
/// `ln 2 = LN_2 + t`, `t ∈ [LN2_LO.0, LN2_LO.1]` (around `2.3190468138462996e-17 + 5.7e-34`).
const LN2_LO: (f64, f64) = (2.3190468138462996e-17, 2.3190468138463e-17);

/// `a = h + l` exactly with `h` holding the upper 26 bits (Veltkamp; `|a| < 2⁹⁹⁵`).
#[inline]
fn split(a: f64) -> (f64, f64) {
    let c = 134_217_729.0 * a; // 2²⁷ + 1
    let h = c - (c - a);
    (h, a - h)
}

/// `a b = p + e` exactly, `p = fl(a b)`, with `+ − ×` only (Dekker 1971; no overflow, and
/// no underflow: `|a b| ≥ 2⁻⁹⁶⁹` or `a b = 0`).
#[inline]
fn dekker_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    let (ah, al) = split(a);
    let (bh, bl) = split(b);
    (p, ((ah * bh - p) + ah * bl + al * bh) + al * bl)
}

/// The enclosure of `x − k c` for `c = c_hi + [c_lo]` and an integer `k`, `|k| < 2²⁶`:
/// `k c_hi = p + e` and `x − p = s + f` exactly, so `x − k c ∈ s + (f − e) − k [c_lo]`.
#[inline]
fn reduce(x: f64, k: f64, c_hi: f64, (c_lo, c_lo_up): (f64, f64)) -> Interval {
    if k == 0.0 {
        return Interval::point(x);
    }
    let (p, e) = dekker_prod(k, c_hi);
    let (s, f) = two_sum(x, -p);
    // The small parts first, so that only one rounding falls at the magnitude of `s`.
    let tail = (Interval::point(f) - Interval::point(e)) - Interval { lo: c_lo, hi: c_lo_up }.mul_f(k);
    Interval::point(s) + tail
}

/// A float `≥ m^n` for `m ≥ 0` (each product rounded up).
#[inline]
fn pow_up(m: f64, n: u32) -> f64 {
    (0..n).fold(1.0, |acc, _| up(acc * m))
}

/// `[1/d]`, rounded outward (at compile time: Rust's constant evaluation rounds IEEE
/// arithmetic to nearest, as at run time).
const fn recip(d: f64) -> Interval {
    Interval { lo: down(1.0 / d), hi: up(1.0 / d) }
}

/// `[1/((2j)(2j+1))]` and `[1/((2j−1)(2j))]`, `j = 1…8`: the Horner divisors of sin and cos.
const SIN_COS_DIV: [(Interval, Interval); 8] = {
    let mut a = [(Interval::ZERO, Interval::ZERO); 8];
    let mut j = 0;
    while j < 8 {
        let k = (j + 1) as f64;
        a[j] = (recip((2.0 * k) * (2.0 * k + 1.0)), recip((2.0 * k - 1.0) * (2.0 * k)));
        j += 1;
    }
    a
};

/// `[1/j]`, `j = 1…14`: the Horner divisors of exp.
const EXP_DIV: [Interval; 14] = {
    let mut a = [Interval::ZERO; 14];
    let mut j = 0;
    while j < 14 {
        a[j] = recip((j + 1) as f64);
        j += 1;
    }
    a
};

/// `{x y}` for `y ≥ 0` and `x` of any sign (two products instead of four), rounded outward:
/// the smallest product is `x_lo y_lo` or `x_lo y_hi` by the sign of `x_lo`, the largest
/// `x_hi y_hi` or `x_hi y_lo` by the sign of `x_hi`.
#[inline(always)]
fn mul_by_nonneg(x: Interval, y: Interval) -> Interval {
    debug_assert!(!(y.lo < 0.0));
    let lo = x.lo * if x.lo >= 0.0 { y.lo } else { y.hi };
    let hi = x.hi * if x.hi >= 0.0 { y.hi } else { y.lo };
    Interval { lo: down(lo), hi: up(hi) }
}

/// `{x y}` for `x, y ≥ 0` (two products instead of four), rounded outward.
#[inline(always)]
fn mul_nonneg(x: Interval, y: Interval) -> Interval {
    debug_assert!(!(x.lo < 0.0 || y.lo < 0.0));
    Interval { lo: down(x.lo * y.lo).max(0.0), hi: up(x.hi * y.hi) }
}

/// `(sin r, cos r)` on an interval `r`: Horner's rule on the Taylor polynomials of degree 17
/// and 16, `r (1 − r²/(2·3) (1 − r²/(4·5) (… (1 − r²/(16·17)))))` and
/// `1 − r²/(1·2) (1 − r²/(3·4) (… (1 − r²/(15·16))))`, plus the Lagrange remainders `|r|¹⁹/19!`
/// and `|r|¹⁸/18!` (every derivative of sin and cos is at most 1 in magnitude). For `|r| ≤ 0.8`
/// (always, after the reduction: `|r| ≤ π/4 + 10⁻⁸`) they are at most `1.49·10⁻¹⁹ |r|` and
/// `2.82·10⁻¹⁸` (`0.8¹⁸/19!`, `0.8¹⁸/18!`, both below 0.03 ulp of the value), and every partial
/// sum lies in `[0.68, 1]`, so the products are of non-negative intervals.
fn sin_cos_taylor(r: Interval) -> (Interval, Interval) {
    let r2 = r.sqr();
    let m = r.mag();
    let (mut s, mut c) = (Interval::ONE, Interval::ONE);
    let (rem_s, rem_c) = if m <= 0.8 {
        for (ds, dc) in SIN_COS_DIV.iter().rev() {
            s = Interval::ONE - mul_nonneg(mul_nonneg(r2, s), *ds);
            c = Interval::ONE - mul_nonneg(mul_nonneg(r2, c), *dc);
        }
        (up(m * 1.49e-19), 2.82e-18)
    } else {
        for (ds, dc) in SIN_COS_DIV.iter().rev() {
            s = Interval::ONE - r2 * s * *ds;
            c = Interval::ONE - r2 * c * *dc;
        }
        // 19! > 1.216e17, 18! > 6.402e15.
        (up(pow_up(m, 19) / 1.216e17), up(pow_up(m, 18) / 6.402e15))
    };
    (r * s + Interval::symmetric(rem_s), c + Interval::symmetric(rem_c))
}

/// `({sin x}, {cos x})` of a finite float, `|x| ≤ TRIG_LIMIT`: `x = k π/2 + r` (`|r| ≤ π/4 +
/// 10⁻⁸`), the Taylor enclosure of `r`, the quadrant `k mod 4`; clamped to `[−1, 1]`.
fn sin_cos_point(x: f64) -> (Interval, Interval) {
    let k = (x / core::f64::consts::FRAC_PI_2).round();
    let r = reduce(x, k, core::f64::consts::FRAC_PI_2, PIO2_LO);
    let (s, c) = sin_cos_taylor(r);
    let clamp = |v: Interval| Interval { lo: v.lo.max(-1.0), hi: v.hi.min(1.0) };
    let (s, c) = match (k as i64).rem_euclid(4) {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    };
    (clamp(s), clamp(c))
}

/// `2^k` for `−1022 ≤ k ≤ 1023` (exact: the float with that exponent field).
#[inline]
fn pow2(k: i64) -> f64 {
    f64::from_bits(((k + 1023) as u64) << 52)
}

/// `{e^x}` of a finite float: `x = k ln 2 + r` (`|r| ≤ ln 2/2 + 10⁻¹³`), Horner's rule on the
/// Taylor polynomial of degree 14, `1 + r (1 + r/2 (1 + r/3 (… (1 + r/14))))`, plus the
/// remainder `|r|¹⁵/15! · e^|r|`, at most `2.5·10⁻¹⁹` for `|r| ≤ 0.36` (`0.36¹⁵ e^0.36/15!`,
/// 0.002 ulp of `e^r ≥ 0.7`; `|r|¹⁵/15! · 2` up to 0.69, never reached), then `2^k` as two
/// exact powers of two (the second product rounded outward: a subnormal result loses bits). Beyond the float range: `[MAX, ∞]`
/// above `709.79` (`ln MAX = 709.7827…`), `[0, 2⁻¹⁰⁷⁴]` below `−745.2` (`ln 2⁻¹⁰⁷⁴ = −744.44…`).
fn exp_point(x: f64) -> Interval {
    if x > 709.79 {
        return Interval { lo: f64::MAX, hi: f64::INFINITY };
    }
    if x < -745.2 {
        return Interval { lo: 0.0, hi: ETA };
    }
    let k = (x / core::f64::consts::LN_2).round();
    let r = reduce(x, k, core::f64::consts::LN_2, LN2_LO);
    let mut p = Interval::ONE;
    // Every partial sum is positive (in [0.7, 1.5] for |r| ≤ 0.36), as are the divisors.
    for d in EXP_DIV.iter().rev() {
        p = Interval::ONE + mul_by_nonneg(mul_by_nonneg(r, *d), p);
    }
    let m = r.mag();
    debug_assert!(!(m > 0.36), "the reduction gives |r| ≤ 0.3466…");
    // 15! > 1.307e12; e^|r| ≤ 2 for |r| ≤ 0.69 < ln 2. Wider (never) only `[0, ∞]` is claimed.
    let rem = if m <= 0.36 {
        2.5e-19
    } else if m <= 0.69 {
        up(up(pow_up(m, 15) / 1.307e12) * 2.0)
    } else {
        return Interval { lo: 0.0, hi: f64::INFINITY };
    };
    let p = p + Interval::symmetric(rem);
    let k = k as i64; // −1076 ≤ k ≤ 1025
    let (k1, k2) = (k / 2, k - k / 2);
    let v = p.mul_f(pow2(k1));
    let (lo, hi) = (v.lo * pow2(k2), v.hi * pow2(k2));
    let lo = if lo.is_finite() { down(lo).max(0.0) } else { f64::MAX };
    let hi = if hi.is_finite() { up(hi) } else { f64::INFINITY };
    Interval { lo, hi }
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
        let lo = if self.lo == f64::NEG_INFINITY { 0.0 } else { exp_point(self.lo).lo };
        let hi = if self.hi == f64::INFINITY { f64::INFINITY } else { exp_point(self.hi).hi };
        Interval { lo, hi }
    }
    /// `{sin x}` (see the module doc).
    pub fn sin(self) -> Interval {
        self.trig(true)
    }
    /// `{cos x}` (see the module doc).
    pub fn cos(self) -> Interval {
        self.trig(false)
    }
    /// `({sin x}, {cos x})`.
    #[inline]
    pub fn sin_cos(self) -> (Interval, Interval) {
        if self.lo == self.hi && self.lo.is_finite() && self.lo.abs() <= TRIG_LIMIT {
            return sin_cos_point(self.lo);
        }
        match self.trig_ends() {
            Some(ends) => (self.trig_range(true, ends), self.trig_range(false, ends)),
            None => (Interval { lo: -1.0, hi: 1.0 }, Interval { lo: -1.0, hi: 1.0 }),
        }
    }
    fn trig(self, sine: bool) -> Interval {
        match self.trig_ends() {
            Some(ends) => self.trig_range(sine, ends),
            None => Interval { lo: -1.0, hi: 1.0 },
        }
    }
    /// `(sin, cos)` of both ends, or `None` when the range is all of `[−1, 1]` anyway
    /// (non-finite, beyond `TRIG_LIMIT`, or a full period wide).
    fn trig_ends(self) -> Option<[(Interval, Interval); 2]> {
        let wide = self.hi - self.lo >= core::f64::consts::TAU;
        if !self.is_finite() || self.lo.abs().max(self.hi.abs()) > TRIG_LIMIT || wide {
            return None;
        }
        Some([sin_cos_point(self.lo), sin_cos_point(self.hi)])
    }
    /// The range of sin (`sine`) or cos over `self` from its ends' enclosures.
    fn trig_range(self, sine: bool, [a, b]: [(Interval, Interval); 2]) -> Interval {
        use core::f64::consts::{FRAC_PI_2, PI, TAU};
        let ends = if sine { a.0.hull(b.0) } else { a.1.hull(b.1) };
        let (max_at, min_at) = if sine { (FRAC_PI_2, -FRAC_PI_2) } else { (0.0, PI) };
        let hi = if may_contain_critical(self.lo, self.hi, max_at, TAU) { 1.0 } else { ends.hi };
        let lo = if may_contain_critical(self.lo, self.hi, min_at, TAU) { -1.0 } else { ends.lo };
        Interval { lo, hi }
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
        // 0·∞ (NaN in floating point) is 0 for intervals of reals: an end at ±∞ stands for
        // reals beyond every float (an overflow of finite operations, `[MAX, ∞]`), and 0 times
        // any of them is 0. Without this `[0, 1]·[1, ∞]` lost its 0.
        let z = |p: f64| if p.is_nan() { 0.0 } else { p };
        let p1 = z(self.lo * o.lo);
        let p2 = z(self.lo * o.hi);
        let p3 = z(self.hi * o.lo);
        let p4 = z(self.hi * o.hi);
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
    fn sin_cos_of_a_point_hold_the_exact_value_within_a_few_ulp() {
        let mut r = Lcg(3);
        let mut widest: f64 = 0.0;
        for i in 0..40_000 {
            let x = match i % 4 {
                0 => r.range(-20.0, 20.0),
                // Near the zeros and extrema: k π/2 + tiny, where the reduction cancels.
                1 => (r.range(-12.0, 12.0)).round() * core::f64::consts::FRAC_PI_2 + r.range(-1e-6, 1e-6),
                2 => r.range(-1e-3, 1e-3),
                _ => r.range(-1e6, 1e6),
            };
            let (s, c) = Interval::point(x).sin_cos();
            let (es, ec) = dd_sin_cos(x);
            assert!(dd_inside(s, (es, 0.0)) && dd_inside(c, (ec, 0.0)), "{x}: {s:?} {c:?} vs {es} {ec}");
            // Tight: a few ulp of the value, an absolute 2⁻⁵⁰ only for the reduction of large x.
            let tol = |v: f64| 16.0 * f64::EPSILON * v.abs() + x.abs() * 4.0 * f64::EPSILON * f64::EPSILON + 1e-300;
            assert!(s.width() <= tol(es) && c.width() <= tol(ec), "{x}: {s:?} {c:?}");
            widest = widest.max(s.width() / (f64::EPSILON * es.abs().max(1e-300)));
        }
        // Exactly representable checks: sin 0 = 0, cos 0 = 1, and the sign of sin at ±π.
        let (s0, c0) = Interval::point(0.0).sin_cos();
        assert!(s0.contains(0.0) && c0.contains(1.0) && c0.hi() == 1.0);
        let pi = core::f64::consts::PI; // below π by 1.2e-16: sin(pi) > 0
        assert!(Interval::point(pi).sin().lo() > 0.0 && Interval::point(-pi).sin().hi() < 0.0);
        assert!(widest <= 16.0, "{widest} ulp");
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
    fn exp_contains_the_exact_value_within_a_few_ulp() {
        let mut r = Lcg(5);
        for i in 0..20_000 {
            let x = match i % 4 {
                0 => r.range(-700.0, 700.0),
                1 => r.range(-1.0, 1.0),
                2 => r.range(-1e-6, 1e-6),
                _ => r.range(-40.0, 40.0),
            };
            let e = dd_exp(x);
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
    fn products_with_an_overflowed_end_keep_their_zero() {
        let over = Interval::point(1e200) * Interval::point(1e200);
        assert_eq!((over.lo(), over.hi()), (f64::MAX, f64::INFINITY), "an overflow is [MAX, ∞], no NaN");
        let unit = Interval::new(0.0, 1.0).unwrap();
        for x in [
            unit * Interval::new(1.0, f64::INFINITY).unwrap(),
            unit * over,
            over * unit,
            unit * Interval::point(710.0).exp(),
        ] {
            assert!(x.contains(0.0) && x.hi() == f64::INFINITY, "{x:?}");
        }
        let neg = Interval::new(-1.0, 0.0).unwrap() * Interval::ENTIRE;
        assert_eq!(neg, Interval::ENTIRE);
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
