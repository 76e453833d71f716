//! `sin θ` and `cos θ` together, for joint angles.
//!
//! Every transform of a revolute joint needs both. The C library computes them as two calls
//! with a general argument reduction; joint angles are small, so this module reduces by
//! `θ = k π/2 + r` (Cody–Waite, π/2 split in three 33-bit parts, exact for `|k| < 2²⁰`) and
//! evaluates the fdlibm minimax kernels on `|r| ≤ π/4` once for both. Over the fast range `|θ| ≤ 1e5`
//! the results are within 2 ulp of the C library's (or 2e-16 absolute near the zeros of sin
//! and cos; tested below); outside it, and for non-finite angles, it is the C library's
//! `sin_cos`.
//!
//! The constants are fdlibm's, written with all the digits fdlibm prints (each rounds to the
//! bit pattern fdlibm gives in hex, which a test checks), hence the `excessive_precision`
//! allowance.
#![allow(clippy::excessive_precision)]

/// `2/π`.
const INV_PIO2: f64 = core::f64::consts::FRAC_2_PI;
/// First 33 bits of `π/2`.
const PIO2_1: f64 = 1.570_796_326_734_125_614_17;
/// Next 33 bits of `π/2`.
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
/// `π/2 − PIO2_1 − PIO2_2`.
const PIO2_2T: f64 = 2.022_266_248_795_950_631_54e-21;
/// `1.5·2⁵²`: adding and subtracting it rounds to the nearest integer (|x| < 2⁵¹).
const ROUNDER: f64 = 6_755_399_441_055_744.0;
/// Largest |θ| that takes the fast path.
const FAST_LIMIT: f64 = 1.0e5;

// fdlibm k_sin.c / k_cos.c minimax coefficients on [−π/4, π/4].
const S1: f64 = -1.666_666_666_666_663_243_48e-1;
const S2: f64 = 8.333_333_333_322_489_461_24e-3;
const S3: f64 = -1.984_126_982_985_794_931_34e-4;
const S4: f64 = 2.755_731_370_707_006_767_89e-6;
const S5: f64 = -2.505_076_025_340_686_341_95e-8;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;
const C1: f64 = 4.166_666_666_666_660_190_37e-2;
const C2: f64 = -1.388_888_888_887_410_957_49e-3;
const C3: f64 = 2.480_158_728_947_672_941_78e-5;
const C4: f64 = -2.755_731_435_139_066_330_35e-7;
const C5: f64 = 2.087_572_321_298_174_827_90e-9;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// `(sin θ, cos θ)`.
#[inline]
pub fn sin_cos(theta: f64) -> (f64, f64) {
    // The comparison is false for NaN, so NaN and ±∞ go to the library too.
    if theta.abs() <= FAST_LIMIT { fast_sin_cos(theta) } else { theta.sin_cos() }
}

#[inline(always)]
fn fast_sin_cos(theta: f64) -> (f64, f64) {
    // k = round(θ·2/π); its low bits sit in the low mantissa bits of t.
    let t = theta * INV_PIO2 + ROUNDER;
    let quadrant = t.to_bits() & 3;
    let k = t - ROUNDER;
    // r = θ − k π/2: k·PIO2_1 and k·PIO2_2 are exact (33 + 17 bits), so is the first difference.
    let r = ((theta - k * PIO2_1) - k * PIO2_2) - k * PIO2_2T;
    let (s, c) = kernel(r);
    match quadrant {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// `(sin r, cos r)` for `|r| ≤ π/4` (fdlibm `__kernel_sin`, `__kernel_cos` with no tail).
#[inline(always)]
fn kernel(r: f64) -> (f64, f64) {
    let z = r * r;
    let w = z * z;
    // sin r = r + r³ (S1 + z S2 + … + z⁵ S6)
    let ps = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
    let s = r + z * r * (S1 + z * ps);
    // cos r = 1 − z/2 + z² (C1 + … + z⁵ C6), the sum ordered as fdlibm's to keep 1 ulp.
    let pc = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
    let hz = 0.5 * z;
    let one_minus = 1.0 - hz;
    let c = one_minus + (((1.0 - one_minus) - hz) + z * pc);
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constants_are_fdlibms_bit_patterns() {
        let bits = [
            (INV_PIO2, 0x3FE4_5F30_6DC9_C883_u64),
            (PIO2_1, 0x3FF9_21FB_5440_0000),
            (PIO2_2, 0x3DD0_B461_1A60_0000),
            (PIO2_2T, 0x3BA3_198A_2E03_7073),
            (S1, 0xBFC5_5555_5555_5549),
            (S2, 0x3F81_1111_1110_F8A6),
            (S3, 0xBF2A_01A0_19C1_61D5),
            (S4, 0x3EC7_1DE3_57B1_FE7D),
            (S5, 0xBE5A_E5E6_8A2B_9CEB),
            (S6, 0x3DE5_D93A_5ACF_D57C),
            (C1, 0x3FA5_5555_5555_554C),
            (C2, 0xBF56_C16C_16C1_5177),
            (C3, 0x3EFA_01A0_19CB_1590),
            (C4, 0xBE92_7E4F_809C_52AD),
            (C5, 0x3E21_EE9E_BDB4_B1C4),
            (C6, 0xBDA8_FAE9_BE88_38D4),
        ];
        for (i, (value, pattern)) in bits.iter().enumerate() {
            assert_eq!(value.to_bits(), *pattern, "constant {i}");
        }
    }

    /// Distance in units of the last place of `expect`, with an absolute floor for results
    /// near zero.
    fn ulps(got: f64, expect: f64) -> f64 {
        let ulp = (expect.abs() * f64::EPSILON).max(f64::MIN_POSITIVE);
        (got - expect).abs() / ulp
    }

    fn check(theta: f64) {
        let (s, c) = sin_cos(theta);
        let (s0, c0) = theta.sin_cos();
        // 1 ulp of the kernel plus up to 1 of the library's own rounding; absolute 2e-16
        // allowed near the zeros of sin and cos, where 1 ulp of a tiny result is meaningless.
        assert!(ulps(s, s0) <= 2.0 || (s - s0).abs() <= 2e-16, "sin({theta:e}) = {s:e}, library {s0:e}");
        assert!(ulps(c, c0) <= 2.0 || (c - c0).abs() <= 2e-16, "cos({theta:e}) = {c:e}, library {c0:e}");
    }

    #[test]
    fn matches_the_library_over_joint_angles() {
        // A dense sweep of ±20 rad and a geometric sweep out to the edge of the fast path.
        let n = 200_000;
        for i in 0..=n {
            check(-20.0 + 40.0 * i as f64 / n as f64);
        }
        let mut x = 1e-300;
        while x < 2e5 {
            check(x);
            check(-x);
            x *= 1.013;
        }
    }

    #[test]
    fn multiples_of_half_pi_and_quarter_pi() {
        for k in -400..=400 {
            check(k as f64 * core::f64::consts::FRAC_PI_2);
            check(k as f64 * core::f64::consts::FRAC_PI_4);
            check(k as f64 * core::f64::consts::FRAC_PI_4 + 1e-9);
        }
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        assert!(sin_cos(core::f64::consts::FRAC_PI_2).1.abs() < 1e-16);
    }

    #[test]
    fn non_finite_and_huge_angles_follow_the_library() {
        for theta in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e6, -3.7e12, 1e300] {
            let (s, c) = sin_cos(theta);
            let (s0, c0) = theta.sin_cos();
            assert!(s.to_bits() == s0.to_bits() || (s.is_nan() && s0.is_nan()));
            assert!(c.to_bits() == c0.to_bits() || (c.is_nan() && c0.is_nan()));
        }
    }

    #[test]
    fn pythagoras_holds_to_rounding() {
        let mut theta = -10.0;
        while theta < 10.0 {
            let (s, c) = sin_cos(theta);
            assert!((s * s + c * c - 1.0).abs() <= 4.0 * f64::EPSILON, "θ = {theta}");
            theta += 0.000_731;
        }
    }
}
