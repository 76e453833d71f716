//! Directed rounding of single floating-point operations: upper (`_up`) and lower (`_down`)
//! bounds of the exact result of `+ − × ÷ √` on float operands.
//!
//! IEEE 754 `+ − × ÷ √` in round-to-nearest return the exact result of the operation on their
//! float operands rounded to an adjacent float, so the next float up (`f64::next_up`) is at least
//! the exact result and the next float down at most it. A zero term makes `+ −` exact, a zero
//! factor `×` and a zero dividend `÷` (the helpers return 0 for those whatever the other operand,
//! NaN and ∞ included: `0·∞` is taken as 0, as in [`crate::Interval`]), and a sum's and a quotient's rounding error is computed exactly (TwoSum; the remainder of a
//! quotient with a fused multiply-add, itself an IEEE 754 operation), so an exact result is kept
//! as it is. A chain of such steps on non-negative numbers is monotone in each of them, so its
//! last float bounds the exact value of the whole formula at the float inputs from that side.
//!
//! These are the scalar companions of [`crate::Interval`] for formulas whose terms are known to be
//! non-negative (norms, sums of bounds), where an interval would carry an end nobody needs.

/// `a + b`, rounded up: the rounding error of `s = a + b` is `(a − (s − b')) + (b − b')`,
/// `b' = s − a`, exactly (Knuth's TwoSum, for finite `s`).
#[inline]
pub fn add_up(a: f64, b: f64) -> f64 {
    let s = a + b;
    if !s.is_finite() {
        return s.next_up();
    }
    let bb = s - a;
    let err = (a - (s - bb)) + (b - bb);
    // (A NaN error can only come from an overflow inside the sum's error: one float up.)
    if err > 0.0 || err.is_nan() { s.next_up() } else { s }
}

/// `a + b`, rounded down.
#[inline]
pub fn add_down(a: f64, b: f64) -> f64 {
    -add_up(-a, -b)
}

/// `a − b`, rounded up.
#[inline]
pub fn sub_up(a: f64, b: f64) -> f64 {
    add_up(a, -b)
}

/// `a − b`, rounded down.
#[inline]
pub fn sub_down(a: f64, b: f64) -> f64 {
    -add_up(-a, b)
}

/// `a b`, rounded up (0 when a factor is 0, whatever the other).
#[inline]
pub fn mul_up(a: f64, b: f64) -> f64 {
    if a == 0.0 || b == 0.0 { 0.0 } else { (a * b).next_up() }
}

/// `a b`, rounded down (0 when a factor is 0, whatever the other).
#[inline]
pub fn mul_down(a: f64, b: f64) -> f64 {
    if a == 0.0 || b == 0.0 { 0.0 } else { (a * b).next_down() }
}

/// `a / b`, rounded up (0 when `a` is 0): the remainder `a − q b` of `q = a / b` is exact with
/// a fused multiply-add, and `a/b > q` exactly when it has the sign of `b`.
#[inline]
pub fn div_up(a: f64, b: f64) -> f64 {
    if a == 0.0 {
        return 0.0;
    }
    let q = a / b;
    // Far from the subnormals, where the remainder could underflow (then: one float up).
    if !(q.is_finite() && q.abs() > 1e-280 && a.abs() > 1e-280) {
        return q.next_up();
    }
    let rem = (-q).mul_add(b, a);
    if rem != 0.0 && (rem > 0.0) == (b > 0.0) { q.next_up() } else { q }
}

/// `√a`, rounded up.
#[inline]
pub fn sqrt_up(a: f64) -> f64 {
    if a == 0.0 { 0.0 } else { a.sqrt().next_up() }
}

/// `|a − b|`, rounded up.
#[inline]
pub fn abs_diff_up(a: f64, b: f64) -> f64 {
    if a == b { 0.0 } else { (a - b).abs().next_up() }
}

/// `x/2`, rounded up (exact unless `x` is subnormal; `h + h` is exact).
#[inline]
pub fn half_up(x: f64) -> f64 {
    let h = 0.5 * x;
    if h + h >= x { h } else { h.next_up() }
}

/// The sum of the terms, rounded up.
pub fn sum_up(terms: impl IntoIterator<Item = f64>) -> f64 {
    terms.into_iter().fold(0.0, add_up)
}

/// `‖v‖₂ = √Σ v_i²`, rounded up.
pub fn norm_up(v: impl IntoIterator<Item = f64>) -> f64 {
    sqrt_up(sum_up(v.into_iter().map(|x| mul_up(x, x))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::interval::two_sum;

    /// Each helper's result lies on its side of the exact result, and within one float of the
    /// round-to-nearest one; exact operations stay exact.
    #[test]
    fn directed_results_bound_the_exact_ones() {
        let mut x = 0x2545_f491_4f6c_dd1d_u64;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let m = (x >> 11) as f64 / (1u64 << 53) as f64;
            // Exponents across the whole range: subnormal results, and sums and products that
            // overflow.
            let e = ((x & 0x7ff) as i32) - 1074;
            (m - 0.5) * 2f64.powi(e.clamp(-1074, 1023))
        };
        for _ in 0..20_000 {
            let (a, b) = (next(), next());
            // The exact sum is s + err (TwoSum).
            let (s, err) = two_sum(a, b);
            let (u, d) = (add_up(a, b), add_down(a, b));
            assert!(u >= s && (u > s || err <= 0.0) && u <= s.next_up(), "{a} + {b}");
            assert!(d <= s && (d < s || err >= 0.0) && d >= s.next_down(), "{a} + {b}");
            assert_eq!(sub_up(a, b), add_up(a, -b));
            assert_eq!(sub_down(a, b), add_down(a, -b));
            // The exact product is p + e (an fma gives the error exactly).
            let p = a * b;
            let e = a.mul_add(b, -p);
            let (mu, md) = (mul_up(a, b), mul_down(a, b));
            assert!(mu >= p && (mu > p || e <= 0.0) && md <= p && (md < p || e >= 0.0), "{a} × {b}");
            if b != 0.0 {
                // a/b ≤ q exactly when a − q b ≤ 0 for b > 0 (the remainder is exact).
                let q = div_up(a, b);
                assert!(q >= a / b && q <= (a / b).next_up(), "{a} / {b}");
                if q.abs() > 1e-280 && a.abs() > 1e-280 && q.is_finite() {
                    let rem = (-q).mul_add(b, a);
                    assert!(if b > 0.0 { rem <= 0.0 } else { rem >= 0.0 }, "{a} / {b}: q too low");
                }
            }
            let r = sqrt_up(a.abs());
            // r² ≥ |a| exactly (the fma's result has the sign of the exact r² − |a|).
            assert!(r.mul_add(r, -a.abs()) >= 0.0 || r.is_infinite(), "√{a}");
            assert!(half_up(a) * 2.0 >= a);
        }
        // Exact cases.
        assert_eq!(add_up(1.0, 2.0), 3.0);
        assert_eq!(add_down(1.0, 2.0), 3.0);
        assert_eq!(mul_up(0.0, f64::INFINITY), 0.0);
        assert_eq!(div_up(1.0, 4.0), 0.25);
        assert_eq!(sqrt_up(4.0), 2.0f64.next_up());
        // (`mul_up` moves a product one float up even when it is exact.)
        let five = norm_up([3.0, 4.0]);
        assert!((5.0..=5.0f64.next_up().next_up()).contains(&five), "{five}");
        // 0.1 + 0.2 rounds up in round-to-nearest: the exact sum is below it.
        assert_eq!(add_up(0.1, 0.2), 0.1 + 0.2);
        assert_eq!(add_down(0.1, 0.2), (0.1f64 + 0.2).next_down());
    }

    /// `norm_up` holds the exact norm: `Σ v_i² ≤ norm_up²`, checked with the squares' errors.
    #[test]
    fn the_norm_rounded_up_holds_the_exact_norm() {
        let v = [0.1, 0.7, 1e-3, 2.0 / 3.0, 5.5];
        let n = norm_up(v);
        let n2 = n * n;
        // Exact Σ v_i² below n² − (n² rounding error): compare in double-double.
        let (mut hi, mut lo) = (0.0f64, 0.0f64);
        for x in v {
            let p = x * x;
            let e = x.mul_add(x, -p);
            let (s, t) = two_sum(hi, p);
            hi = s;
            lo += t + e;
        }
        let n2_err = n.mul_add(n, -n2);
        assert!(n2 - hi + (n2_err - lo) >= 0.0, "norm_up({v:?}) = {n} below the exact norm");
        assert!(n <= v.iter().map(|x| x * x).sum::<f64>().sqrt() * (1.0 + 1e-15));
    }
}
