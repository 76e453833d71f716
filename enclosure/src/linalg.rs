//! Rigorous bounds on interval matrices: eigenvalues of symmetric ones, spectral norms, and
//! the entrywise magnitude of the inverse.
//!
//! Floating-point steps whose results are claimed as bounds round upward (`next_up` after each
//! operation on non-negative numbers) or run in interval arithmetic; approximate steps (an
//! eigen-decomposition, a power iteration, an approximate inverse) only choose where to look,
//! and each claim is then verified: a Cholesky factorisation in interval arithmetic proves a
//! shifted matrix positive definite, the Collatz–Wielandt inequality
//! `ρ(B) ≤ max_i (Bx)_i / x_i` (`B ≥ 0`, `x > 0`) bounds a Perron root for any positive `x`.

use crate::boxes::{IMatrix, IVector};
use crate::interval::Interval;
use crate::round::{add_up, mul_up, sqrt_up};
use nalgebra::DMatrix;

/// `B x` for `B, x ≥ 0`, rounded up.
fn mat_vec_up(b: &DMatrix<f64>, x: &[f64], transpose: bool) -> Vec<f64> {
    let (r, c) = if transpose { (b.ncols(), b.nrows()) } else { (b.nrows(), b.ncols()) };
    (0..r)
        .map(|i| {
            let mut s = 0.0;
            for j in 0..c {
                let bij = if transpose { b[(j, i)] } else { b[(i, j)] };
                s = add_up(s, mul_up(bij, x[j]));
            }
            s
        })
        .collect()
}

/// Upper bound of `‖B‖₂` for a matrix with non-negative entries: the Collatz–Wielandt bound of
/// the Perron root of `BᵀB` at a power-iteration vector, and `√(‖B‖₁ ‖B‖∞)`, whichever is
/// smaller. `+∞` for non-finite or negative input.
pub fn nonneg_spectral_upper(b: &DMatrix<f64>) -> f64 {
    if b.iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
        return f64::INFINITY;
    }
    let (r, c) = b.shape();
    if r == 0 || c == 0 {
        return 0.0;
    }
    let row_sum = (0..r).map(|i| (0..c).fold(0.0, |s, j| add_up(s, b[(i, j)]))).fold(0.0, f64::max);
    let col_sum = (0..c).map(|j| (0..r).fold(0.0, |s, i| add_up(s, b[(i, j)]))).fold(0.0, f64::max);
    let crude = sqrt_up(mul_up(row_sum, col_sum));
    if crude == 0.0 {
        return 0.0;
    }
    // Power iteration on BᵀB (approximate), then the verified bound.
    let mut x = vec![1.0; c];
    for _ in 0..12 {
        let y = mat_vec_up(b, &x, false);
        let z = mat_vec_up(b, &y, true);
        let mx = z.iter().copied().fold(0.0, f64::max);
        if !(mx > 0.0 && mx.is_finite()) {
            break;
        }
        x = z.iter().map(|v| v / mx).collect();
    }
    let floor = 1e-6;
    for v in &mut x {
        *v = v.max(floor);
    }
    let y = mat_vec_up(b, &x, false);
    let z = mat_vec_up(b, &y, true);
    let rho = z.iter().zip(&x).map(|(zi, xi)| (zi / xi).next_up()).fold(0.0, f64::max);
    let cw = sqrt_up(rho);
    if cw.is_finite() { cw.min(crude) } else { crude }
}

/// Rigorous bounds of the eigenvalues of every symmetric matrix in an interval matrix.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EigenBounds {
    /// `≤ λmin(A)` for every symmetric `A` in the box.
    pub min_lower: f64,
    /// `≥ λmax(A)` for every symmetric `A` in the box.
    pub max_upper: f64,
}

/// Each symmetric pair of entries replaced by the intersection of both enclosures (the true
/// matrices are symmetric, so both contain the same value).
fn symmetrised(a: &IMatrix) -> IMatrix {
    let n = a.nrows();
    DMatrix::from_fn(n, n, |i, j| a[(i, j)].intersect_or_self(a[(j, i)]))
}

/// Whether the exact symmetric matrix enclosed by `a` (every matrix in it, in fact) is positive
/// definite: Cholesky in interval arithmetic, every pivot's lower bound positive.
pub fn is_positive_definite(a: &IMatrix) -> bool {
    let n = a.nrows();
    if a.ncols() != n {
        return false;
    }
    let mut l = DMatrix::from_element(n, n, Interval::ZERO);
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= l[(j, k)].sqr();
        }
        if !(d.lo() > 0.0) {
            return false;
        }
        let ljj = d.sqrt();
        l[(j, j)] = ljj;
        for i in j + 1..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= l[(i, k)] * l[(j, k)];
            }
            l[(i, j)] = s / ljj;
        }
    }
    true
}

/// A verified bound `μ` with `s (A_c − μ I) ≻ 0` near the approximate extreme eigenvalue
/// `approx` (`s = +1`: lower bound of λmin; `s = −1`: upper bound of λmax), or the Gershgorin
/// bound when verification fails.
fn verified_shift(ac: &DMatrix<f64>, approx: f64, sign: f64) -> f64 {
    let n = ac.nrows();
    let scale = ac.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(f64::MIN_POSITIVE);
    let mut delta = 1e-14 * scale * n as f64;
    for _ in 0..12 {
        let mu = approx - sign * delta;
        let shifted = DMatrix::from_fn(n, n, |i, j| {
            let a = Interval::point(ac[(i, j)]);
            let v = if i == j { a - Interval::point(mu) } else { a };
            if sign > 0.0 { v } else { -v }
        });
        if is_positive_definite(&shifted) {
            return mu;
        }
        delta *= 8.0;
    }
    // Gershgorin: λ ∈ ∪ [a_ii − r_i, a_ii + r_i].
    (0..n)
        .map(|i| {
            let r = (0..n).filter(|&j| j != i).fold(0.0, |s, j| add_up(s, ac[(i, j)].abs()));
            let c = Interval::point(ac[(i, i)]);
            if sign > 0.0 { (c - Interval::point(r)).lo() } else { (c + Interval::point(r)).hi() }
        })
        .fold(
            if sign > 0.0 { f64::INFINITY } else { f64::NEG_INFINITY },
            |m, v| if sign > 0.0 { m.min(v) } else { m.max(v) },
        )
}

/// Bounds of λmin and λmax over the symmetric matrices of an interval matrix: Weyl's
/// inequality `|λ(A) − λ(A_c)| ≤ ‖A − A_c‖₂ ≤ ‖R‖₂` (`A_c` midpoint, `R` radius of the
/// symmetrised enclosure, `‖R‖₂` bounded by [`nonneg_spectral_upper`]), with the eigenvalues of
/// `A_c` made rigorous by an interval Cholesky of `±(A_c − μ I)`. Infinite bounds for a
/// non-square or non-finite input.
pub fn symmetric_eigen_bounds(a: &IMatrix) -> EigenBounds {
    let n = a.nrows();
    let bad = EigenBounds { min_lower: f64::NEG_INFINITY, max_upper: f64::INFINITY };
    if n == 0 || a.ncols() != n || a.iter().any(|x| !x.is_finite()) {
        return bad;
    }
    let s = symmetrised(a);
    let ac = s.map(|x| x.mid());
    let ac = (&ac + ac.transpose()) * 0.5;
    // ac may now differ from the entries' midpoints by rounding: the radius is taken about ac.
    let r = DMatrix::from_fn(n, n, |i, j| {
        let x = s[(i, j)];
        (x.hi() - ac[(i, j)]).next_up().max((ac[(i, j)] - x.lo()).next_up()).max(0.0)
    });
    let rn = nonneg_spectral_upper(&r);
    let ev = ac.clone().symmetric_eigenvalues();
    if ev.iter().any(|x| !x.is_finite()) {
        return bad;
    }
    let lo = verified_shift(&ac, ev.min(), 1.0);
    let hi = verified_shift(&ac, ev.max(), -1.0);
    EigenBounds { min_lower: (lo - rn).next_down(), max_upper: (hi + rn).next_up() }
}

/// A lower bound of `λmin(Σ_k e_k A_k)` over the box `|e_k| ≤ ρ_k` and every symmetric matrix
/// of the interval matrices `A_k` (`ρ_k ≥ 0`; one `ρ` per matrix, at most 20 of them). `λmin` of
/// a matrix affine in `e` is concave, so its minimum over the box is at a vertex `e_k = ±ρ_k`.
/// With `A_k = C_k + E_k`, `C_k` the (exactly symmetric) midpoint of the symmetrised enclosure and
/// `|E_k| ≤ R_k`, every vertex matrix is `X_v + E`, `X_v := fl(Σ_k ±ρ_k C_k)` (floating point)
/// and `|E| ≤ R := Σ_k ρ_k R_k + 2(m + 1)u Σ_k ρ_k |C_k|` (`m` the number of matrices: the
/// rounding of the products and the sum; rounded up) — one radius for every vertex — so
/// `λmin ≥ min_v μ_v − ‖R‖₂` (Weyl; `‖R‖₂` by [`nonneg_spectral_upper`]), `μ_v` the verified lower
/// bound of `λmin(X_v)` (its floating-point estimate lowered until an interval Cholesky of
/// `X_v − μ_v I` succeeds). The same bound as [`symmetric_eigen_bounds`] of every vertex's
/// interval matrix, at a fraction of the cost (one eigenvalue estimate and one Cholesky per
/// vertex). `−∞` for non-finite input, mismatched sizes or more than 20 matrices.
pub fn vertex_min_eigen_lower(a: &[IMatrix], rho: &[f64]) -> f64 {
    let m = a.len();
    let n = a.first().map_or(0, |x| x.nrows());
    if m == 0 || m > 20 || rho.len() != m || rho.iter().any(|r| !(*r >= 0.0 && r.is_finite())) {
        return f64::NEG_INFINITY;
    }
    if a.iter().any(|x| x.nrows() != n || x.ncols() != n || x.iter().any(|y| !y.is_finite())) {
        return f64::NEG_INFINITY;
    }
    let mut c = Vec::with_capacity(m);
    let mut r = DMatrix::<f64>::zeros(n, n);
    let mut mag = DMatrix::<f64>::zeros(n, n);
    for (k, ak) in a.iter().enumerate() {
        let s = symmetrised(ak);
        let ck = DMatrix::from_fn(n, n, |i, j| if i <= j { s[(i, j)].mid() } else { s[(j, i)].mid() });
        let dev = |x: Interval, c: f64| (x.hi() - c).next_up().max((c - x.lo()).next_up()).max(0.0);
        for i in 0..n {
            for j in 0..n {
                let rk = dev(s[(i, j)], ck[(i, j)]).max(dev(s[(j, i)], ck[(i, j)]));
                r[(i, j)] = add_up(r[(i, j)], mul_up(rk, rho[k]));
                mag[(i, j)] = add_up(mag[(i, j)], mul_up(ck[(i, j)].abs(), rho[k]));
            }
        }
        c.push(ck);
    }
    // 2(m + 1)u, u = 2⁻⁵³, written upward (exact: a small integer times a power of two).
    let gamma = (2.0 * (m as f64 + 1.0)) * f64::EPSILON * 0.5;
    let rtot = r.zip_map(&mag, |x, y| add_up(x, mul_up(gamma, y)));
    let rn = nonneg_spectral_upper(&rtot);
    if !rn.is_finite() {
        return f64::NEG_INFINITY;
    }
    let mut worst = f64::INFINITY;
    let mut x = DMatrix::<f64>::zeros(n, n);
    for v in 0..(1usize << m) {
        x.fill(0.0);
        for (k, ck) in c.iter().enumerate() {
            let e = if v >> k & 1 == 1 { rho[k] } else { -rho[k] };
            for j in 0..n {
                for i in 0..n {
                    x[(i, j)] += ck[(i, j)] * e;
                }
            }
        }
        let ev = x.clone().symmetric_eigenvalues();
        if ev.iter().any(|y| !y.is_finite()) {
            return f64::NEG_INFINITY;
        }
        worst = worst.min(verified_shift(&x, ev.min(), 1.0));
    }
    (worst - rn).next_down()
}

/// Upper bound of `‖A‖₂` over every matrix of the interval matrix: the smaller of
/// `‖ |A| ‖₂` (monotonicity of the spectral norm on non-negative matrices) and
/// `‖A_c‖₂ + ‖R‖₂`, with `‖A_c‖₂² = λmax(A_cᵀA_c)` bounded by [`symmetric_eigen_bounds`] of
/// `A_cᵀA_c` formed in interval arithmetic.
pub fn spectral_norm_upper(a: &IMatrix) -> f64 {
    if a.iter().any(|x| !x.is_finite()) {
        return f64::INFINITY;
    }
    let by_mag = nonneg_spectral_upper(&a.map(|x| x.mag()));
    let ac = a.map(|x| x.mid());
    let r = DMatrix::from_fn(a.nrows(), a.ncols(), |i, j| {
        let x = a[(i, j)];
        (x.hi() - ac[(i, j)]).next_up().max((ac[(i, j)] - x.lo()).next_up()).max(0.0)
    });
    let aci = ac.map(Interval::point);
    let gram = DMatrix::from_fn(a.ncols(), a.ncols(), |i, j| {
        let mut s = Interval::ZERO;
        for k in 0..a.nrows() {
            s += aci[(k, i)] * aci[(k, j)];
        }
        s
    });
    let lmax = symmetric_eigen_bounds(&gram).max_upper.max(0.0);
    let by_center = add_up(sqrt_up(lmax), nonneg_spectral_upper(&r));
    by_mag.min(by_center)
}

/// Upper bound of `‖v‖₂` over the interval vector (`√Σ mag(v_i)²`, rounded up; exact for a box
/// up to rounding).
pub fn vector_norm_upper(v: &IVector) -> f64 {
    if v.iter().any(|x| !x.is_finite()) {
        return f64::INFINITY;
    }
    sqrt_up(v.iter().fold(0.0, |s, x| add_up(s, mul_up(x.mag(), x.mag()))))
}

/// Entrywise upper bound `Y ≥ |A⁻¹|` over every symmetric matrix `A` of the interval matrix,
/// or `None` when it cannot be bounded (an enclosed matrix may be singular, or the bound below
/// fails to apply).
///
/// With `X ≈ A_c⁻¹` (floating point) and `F ≥ |I − X A|` for every `A` in the box (`I − X[A]` in
/// interval arithmetic): if `φ = ‖F‖∞ < 1`, then `A⁻¹ = (I − E)⁻¹ X` with `|E| ≤ F`, so
/// `|A⁻¹| ≤ Σ_k F^k |X| = Y*`, the fixed point of `T(Y) = |X| + F Y`. Its columns obey
/// `max_i Y*_ij ≤ max_i |X|_ij / (1 − φ)`, a first upper bound `Y₀ ≥ Y*`; `T` is monotone, so
/// `T^k(Y₀) ≥ Y*` for all k, and a few upward-rounded steps tighten it. `|A⁻¹|` is symmetric,
/// so `min(Y, Yᵀ)` is returned. This is the Neumann bound
/// `(I − |A_c⁻¹| R)⁻¹ |A_c⁻¹|` with the midpoint inverse's own error folded into `F`.
pub fn inverse_magnitude_upper(a: &IMatrix) -> Option<DMatrix<f64>> {
    inverse_residual_bound(a).map(|(_, _, y)| y)
}

/// An interval enclosure of `A⁻¹` for every symmetric matrix `A` of the interval matrix, or
/// `None` as [`inverse_magnitude_upper`]. With `X`, `F ≥ |I − X A|` and `Y ≥ |A⁻¹|` of that
/// function: `A⁻¹ = (XA)⁻¹X = X + E A⁻¹` (`E = I − XA`), so `|A⁻¹ − X| ≤ F Y` entrywise and
/// `A⁻¹ ∈ X ± F Y` (the radius rounded up, the ends outward): its diagonal's lower ends bound
/// `(A⁻¹)_ii` from below.
pub fn inverse_enclosure(a: &IMatrix) -> Option<IMatrix> {
    let (x, f, y) = inverse_residual_bound(a)?;
    let n = x.nrows();
    Some(DMatrix::from_fn(n, n, |i, j| {
        let rad = (0..n).fold(0.0, |acc, k| add_up(acc, mul_up(f[(i, k)], y[(k, j)])));
        Interval::point(x[(i, j)]) + Interval::new(-rad, rad).expect("a non-negative radius")
    }))
}

/// `(X, F, Y)` of [`inverse_magnitude_upper`]: the midpoint inverse, the residual's magnitude
/// bound and the bound `Y ≥ |A⁻¹|`.
fn inverse_residual_bound(a: &IMatrix) -> Option<(DMatrix<f64>, DMatrix<f64>, DMatrix<f64>)> {
    let n = a.nrows();
    if n == 0 || a.ncols() != n || a.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let s = symmetrised(a);
    let ac = s.map(|x| x.mid());
    let x = ac.clone().try_inverse()?;
    if x.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let f = identity_minus_product(&x, &s).map(|e| e.mag());
    let phi = (0..n).map(|i| (0..n).fold(0.0, |acc, j| add_up(acc, f[(i, j)]))).fold(0.0, f64::max);
    if !(phi < 1.0) {
        return None;
    }
    let ax = x.abs();
    let one_minus = (1.0 - phi).next_down();
    let mut y = DMatrix::from_fn(n, n, |_, j| {
        let c = (0..n).fold(0.0f64, |m, i| m.max(ax[(i, j)]));
        (c / one_minus).next_up()
    });
    for _ in 0..6 {
        y = DMatrix::from_fn(n, n, |i, j| {
            let mut acc = ax[(i, j)];
            for k in 0..n {
                acc = add_up(acc, mul_up(f[(i, k)], y[(k, j)]));
            }
            acc
        });
    }
    let y = DMatrix::from_fn(n, n, |i, j| y[(i, j)].min(y[(j, i)]));
    Some((x, f, y))
}

/// `I − X [A]` in interval arithmetic: it contains `I − X A` for every `A` of the box (the
/// residual of an approximate inverse `X`).
fn identity_minus_product(x: &DMatrix<f64>, a: &IMatrix) -> IMatrix {
    let n = a.nrows();
    DMatrix::from_fn(n, n, |i, j| {
        let mut e = if i == j { Interval::ONE } else { Interval::ZERO };
        for k in 0..n {
            e -= a[(k, j)].mul_f(x[(i, k)]);
        }
        e
    })
}

/// A verified upper bound of the inverse of every symmetric positive definite matrix of an
/// interval matrix `[F]`, in the Loewner order, with a verified lower bound of `λ_min`:
/// `(σ, 𝒩)` with `σ ≤ λ_min(F)` and `𝒩 ⪰ F⁻¹` for every symmetric `F ∈ [F]`, or `None` when
/// positive definiteness or the residual bound cannot be verified.
///
/// `σ` is [`symmetric_eigen_bounds`]' lower bound (Weyl plus an interval
/// Cholesky), required `> 0`. `X` is the floating-point inverse of the midpoint, made exactly
/// symmetric; `[R] := I − X [F]` in interval arithmetic ([`identity_minus_product`]) and `r ≥ ‖R‖₂` for every `R ∈ [R]`
/// ([`spectral_norm_upper`]), required `< 1`. Then for the true `F`: `X F = I − R`,
/// `F⁻¹ = (I − R)⁻¹ X`, `F⁻¹ − X = (I − R)⁻¹ R X`, so `‖F⁻¹ − X‖₂ ≤ ‖X‖₂ r / (1 − r) =: ε`
/// (rounded up), and since `F⁻¹ − X` is symmetric, `F⁻¹ ⪯ X + ε I =: 𝒩` (diagonal rounded up).
pub fn inverse_loewner_upper(f: &IMatrix) -> Option<(f64, DMatrix<f64>)> {
    let n = f.nrows();
    if n == 0 || f.ncols() != n || f.iter().any(|x| !x.is_finite()) {
        return None;
    }
    let sigma = symmetric_eigen_bounds(f).min_lower;
    if !(sigma > 0.0) {
        return None;
    }
    let fc = f.map(|v| v.mid());
    let fc = (&fc + fc.transpose()) * 0.5;
    let x = fc.cholesky()?.inverse();
    // Exactly symmetric: ½(a + b) is commutative in floating point.
    let x = (&x + x.transpose()) * 0.5;
    if x.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let r = identity_minus_product(&x, &symmetrised(f));
    let rn = spectral_norm_upper(&r);
    if !(rn < 1.0) {
        return None;
    }
    let xn = spectral_norm_upper(&x.map(Interval::point));
    let eps = (Interval::point(xn) * Interval::point(rn) / (Interval::ONE - Interval::point(rn))).hi();
    if !eps.is_finite() {
        return None;
    }
    let upper = DMatrix::from_fn(n, n, |i, j| {
        if i == j { (Interval::point(x[(i, i)]) + Interval::point(eps)).hi() } else { x[(i, j)] }
    });
    Some((sigma, upper))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lcg(seed: &mut u64) -> f64 {
        *seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (*seed >> 11) as f64 / (1u64 << 53) as f64
    }

    fn random_spd(n: usize, seed: &mut u64) -> DMatrix<f64> {
        let b = DMatrix::from_fn(n, n, |_, _| 2.0 * lcg(seed) - 1.0);
        &b * b.transpose() + DMatrix::identity(n, n) * 0.05
    }

    fn inflate(a: &DMatrix<f64>, r: f64) -> IMatrix {
        DMatrix::from_fn(a.nrows(), a.ncols(), |i, j| {
            let (i, j) = if i <= j { (i, j) } else { (j, i) };
            Interval::centered(a[(i, j)], r * (1.0 + ((i * 7 + j * 3) % 5) as f64) / 5.0)
        })
    }

    /// Random symmetric matrices (not definite), inflated to interval matrices.
    fn random_symmetric(n: usize, r: f64, seed: &mut u64) -> IMatrix {
        let b = DMatrix::from_fn(n, n, |_, _| 2.0 * lcg(seed) - 1.0);
        inflate(&(&b + b.transpose()), r)
    }

    /// `inverse_enclosure` contains the inverse of every symmetric member of the box (random
    /// members, corner values as often as interiors), which also lie within
    /// `inverse_magnitude_upper`'s bound; on a point box it is a few ulps wide (not vacuous).
    #[test]
    fn the_inverse_enclosure_contains_every_members_inverse() {
        let mut seed = 23;
        let mut formed = 0;
        for trial in 0..80 {
            let n = 1 + trial % 7;
            let c = random_spd(n, &mut seed);
            let r = if trial % 6 == 0 { 0.0 } else { 0.002 * (1 + trial % 5) as f64 };
            let a = inflate(&c, r);
            let Some(inv) = inverse_enclosure(&a) else { continue };
            formed += 1;
            if r == 0.0 {
                let x = c.clone().try_inverse().unwrap();
                let scale = x.amax();
                for (e, v) in inv.iter().zip(x.iter()) {
                    assert!(e.width() <= 1e-9 * scale && e.contains(*v), "trial {trial}: {e:?} at a point, {v}");
                }
            }
            let mag = inverse_magnitude_upper(&a).unwrap();
            for _ in 0..30 {
                let m = DMatrix::from_fn(n, n, |i, j| {
                    let (i, j) = if i <= j { (i, j) } else { (j, i) };
                    let x = a[(i, j)];
                    let u = lcg(&mut seed);
                    if u < 0.3 {
                        if u < 0.15 { x.lo() } else { x.hi() }
                    } else {
                        x.lo() + (x.hi() - x.lo()) * lcg(&mut seed)
                    }
                });
                let Some(mi) = m.clone().try_inverse() else { continue };
                for i in 0..n {
                    for j in 0..n {
                        let e = inv[(i, j)];
                        let tol = 1e-9 * (1.0 + mi[(i, j)].abs());
                        assert!(
                            e.lo() - tol <= mi[(i, j)] && mi[(i, j)] <= e.hi() + tol,
                            "trial {trial}: {e:?} ∌ {}",
                            mi[(i, j)]
                        );
                        assert!(mi[(i, j)].abs() <= mag[(i, j)] + tol);
                    }
                }
            }
        }
        assert!(formed >= 60, "the enclosure formed on {formed} of 80 narrow boxes");
        // A box that contains a singular matrix has none.
        let sing = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0]);
        assert!(inverse_enclosure(&inflate(&sing, 0.01)).is_none());
    }

    #[test]
    fn the_vertex_bound_lies_below_every_member_of_the_box_and_matches_the_vertexwise_bounds() {
        let mut seed = 11;
        for trial in 0..60 {
            let n = 1 + trial % 7;
            let m = 1 + trial % 5;
            let r = if trial % 3 == 0 { 0.0 } else { 0.01 * lcg(&mut seed) };
            let a: Vec<IMatrix> = (0..m).map(|_| random_symmetric(n, r, &mut seed)).collect();
            let rho: Vec<f64> =
                (0..m).map(|k| if trial % 4 == 1 && k == 0 { 0.0 } else { 0.05 + lcg(&mut seed) }).collect();
            let lo = vertex_min_eigen_lower(&a, &rho);
            assert!(lo.is_finite(), "trial {trial}");
            // Every member: a point e of the box, a symmetric matrix of each enclosure.
            for _ in 0..200 {
                // A corner of the box as often as an interior point.
                let e: Vec<f64> = rho
                    .iter()
                    .map(|r| {
                        let t = 2.0 * lcg(&mut seed) - 1.0;
                        r * if lcg(&mut seed) < 0.5 { t.signum() } else { t }
                    })
                    .collect();
                let members: Vec<DMatrix<f64>> = a
                    .iter()
                    .map(|ak| {
                        let mut x = DMatrix::zeros(n, n);
                        for i in 0..n {
                            for j in i..n {
                                let y = ak[(i, j)];
                                x[(i, j)] = y.lo() + lcg(&mut seed) * (y.hi() - y.lo());
                                x[(j, i)] = x[(i, j)];
                            }
                        }
                        x
                    })
                    .collect();
                let x = members.iter().zip(&e).fold(DMatrix::zeros(n, n), |s, (mk, ek)| s + mk * *ek);
                let lmin = x.symmetric_eigenvalues().min();
                assert!(lo <= lmin + 1e-12 * (1.0 + lmin.abs()), "trial {trial}: {lo} > {lmin}");
            }
            // The vertex-wise interval eigenvalue bounds, as `floor_lower` used to compute them.
            let mut old = f64::INFINITY;
            for v in 0..(1usize << m) {
                let mut xs = IMatrix::from_element(n, n, Interval::ZERO);
                for (k, ak) in a.iter().enumerate() {
                    let e = Interval::point(if v >> k & 1 == 1 { rho[k] } else { -rho[k] });
                    xs += ak.map(|y| y * e);
                }
                old = old.min(symmetric_eigen_bounds(&xs).min_lower);
            }
            let scale =
                a.iter().zip(&rho).map(|(ak, r)| ak.iter().fold(0.0f64, |s, x| s.max(x.mag())) * r).sum::<f64>();
            assert!(
                (lo - old).abs() <= 1e-9 * scale * n as f64 + 2.0 * r * scale + 1e-150,
                "trial {trial}: {lo} vs {old}"
            );
            // The minimum is reached at a vertex: the bound is tight for point matrices.
            if r == 0.0 {
                let exact = (0..(1usize << m))
                    .map(|v| {
                        let x = DMatrix::from_fn(n, n, |i, j| {
                            (0..m)
                                .map(|k| if v >> k & 1 == 1 { rho[k] } else { -rho[k] } * a[k][(i, j)].mid())
                                .sum::<f64>()
                        });
                        x.symmetric_eigenvalues().min()
                    })
                    .fold(f64::INFINITY, f64::min);
                assert!(lo <= exact && exact - lo <= 1e-10 * (1.0 + scale), "trial {trial}: {lo:e} vs {exact:e}");
            }
        }
        assert_eq!(vertex_min_eigen_lower(&[], &[]), f64::NEG_INFINITY);
        let one = IMatrix::from_element(2, 2, Interval::ONE);
        assert_eq!(vertex_min_eigen_lower(std::slice::from_ref(&one), &[f64::NAN]), f64::NEG_INFINITY);
        assert_eq!(vertex_min_eigen_lower(&[one], &[1.0, 2.0]), f64::NEG_INFINITY);
    }

    #[test]
    fn eigen_bounds_hold_for_sampled_members_and_are_tight_for_points() {
        let mut seed = 7;
        for trial in 0..200 {
            let n = 1 + trial % 7;
            let a = random_spd(n, &mut seed);
            let r = if trial % 4 == 0 { 0.0 } else { 0.02 * lcg(&mut seed) };
            let ia = inflate(&a, r);
            let eb = symmetric_eigen_bounds(&ia);
            let ev = a.clone().symmetric_eigenvalues();
            if r == 0.0 {
                assert!(eb.min_lower <= ev.min() && ev.min() - eb.min_lower < 1e-12 * (1.0 + ev.max()));
                assert!(eb.max_upper >= ev.max() && eb.max_upper - ev.max() < 1e-12 * (1.0 + ev.max()));
            }
            for _ in 0..20 {
                // A symmetric member of the box.
                let mut m = DMatrix::zeros(n, n);
                for i in 0..n {
                    for j in i..n {
                        let x = ia[(i, j)];
                        let v = x.lo() + (x.hi() - x.lo()) * lcg(&mut seed);
                        m[(i, j)] = v;
                        m[(j, i)] = v;
                    }
                }
                let e = m.clone().symmetric_eigenvalues();
                assert!(e.min() >= eb.min_lower && e.max() <= eb.max_upper, "{e} vs {eb:?}");
                let s = m.clone().svd(false, false).singular_values.max();
                assert!(s <= spectral_norm_upper(&ia), "{s} vs {}", spectral_norm_upper(&ia));
                if let Some(y) = inverse_magnitude_upper(&ia) {
                    let inv = m.clone().try_inverse().unwrap();
                    for (u, v) in inv.iter().zip(y.iter()) {
                        assert!(u.abs() <= *v, "{inv} vs {y}");
                    }
                }
            }
            if r == 0.0 {
                let y = inverse_magnitude_upper(&ia).unwrap();
                let inv = a.clone().try_inverse().unwrap();
                assert!((y - inv.abs()).abs().max() < 1e-9 * inv.abs().max());
            }
        }
    }

    #[test]
    fn nonneg_norm_is_an_upper_bound_close_to_the_true_value() {
        let mut seed = 11;
        for n in 1..9 {
            let b = DMatrix::from_fn(n, n + 1, |_, _| lcg(&mut seed));
            let s = b.clone().svd(false, false).singular_values.max();
            let u = nonneg_spectral_upper(&b);
            assert!(u >= s && u <= s * (1.0 + 1e-6), "{u} vs {s}");
        }
        assert_eq!(nonneg_spectral_upper(&DMatrix::zeros(3, 3)), 0.0);
        assert_eq!(nonneg_spectral_upper(&DMatrix::from_element(2, 2, -1.0)), f64::INFINITY);
    }

    #[test]
    fn singular_or_wide_boxes_give_no_inverse_bound() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0]);
        assert!(inverse_magnitude_upper(&inflate(&a, 0.0)).is_none());
        let b = DMatrix::identity(2, 2);
        assert!(inverse_magnitude_upper(&inflate(&b, 2.0)).is_none());
        assert!(!is_positive_definite(&inflate(&a, 0.0)));
        assert!(is_positive_definite(&inflate(&b, 0.1)));
    }

    /// A small deterministic generator (xorshift), uniform in [−1, 1).
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
    }

    fn point(f: &DMatrix<f64>) -> IMatrix {
        f.map(Interval::point)
    }

    /// `F = L D Lᵀ` with `L` unit lower triangular with integer entries up to `big`: `F` and
    /// `F⁻¹` are exact in floating point, and `F` is ill-conditioned (condition ~ big^(2n)).
    fn unimodular(n: usize, big: f64, rng: &mut Rng) -> (DMatrix<f64>, DMatrix<f64>) {
        let l = DMatrix::from_fn(n, n, |i, j| {
            if i == j {
                1.0
            } else if i > j {
                (rng.next() * big).round()
            } else {
                0.0
            }
        });
        // L⁻¹ by forward substitution, exact in integers.
        let mut li = DMatrix::<f64>::identity(n, n);
        for i in 0..n {
            for j in 0..i {
                let s: f64 = (j..i).map(|k| l[(i, k)] * li[(k, j)]).sum();
                li[(i, j)] = -s;
            }
        }
        // D = diag(d) with d_i ∈ {2, ½, 8}: the Cholesky factor has √2 in it (rounded), while F =
        // L D Lᵀ and F⁻¹ = L⁻ᵀ D⁻¹ L⁻¹ stay dyadic, exact in floating point.
        let d: Vec<f64> = (0..n).map(|_| [2.0, 0.5, 8.0][((rng.next() + 1.0) * 1.5) as usize % 3]).collect();
        let dm = DMatrix::from_fn(n, n, |i, j| if i == j { d[i] } else { 0.0 });
        let di = DMatrix::from_fn(n, n, |i, j| if i == j { 1.0 / d[i] } else { 0.0 });
        (&l * dm * l.transpose(), li.transpose() * di * &li)
    }

    #[test]
    fn the_inverse_bound_holds_on_ill_conditioned_exact_matrices() {
        // The previous bound (the floating-point Cholesky inverse plus 10⁻⁹ of its largest
        // entry) is below the exact diagonal of F⁻¹ on 194 of these 399 matrices (measured when
        // it was replaced); the verified one must never be.
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let mut checked = 0;
        for case in 0..400 {
            let n = 2 + case % 4;
            let (f, finv) = unimodular(n, 100.0, &mut rng);
            if f.iter().chain(finv.iter()).any(|x| x.abs() > 2f64.powi(50)) {
                continue;
            }
            let Some((sigma, upper)) = inverse_loewner_upper(&point(&f)) else { continue };
            checked += 1;
            for i in 0..n {
                assert!(
                    upper[(i, i)] >= finv[(i, i)],
                    "case {case}: 𝒩_ii {} < (F⁻¹)_ii {}",
                    upper[(i, i)],
                    finv[(i, i)]
                );
            }
            assert!(sigma > 0.0 && sigma <= f.clone().symmetric_eigenvalues().min() * (1.0 + 1e-9), "case {case}");
        }
        assert!(checked >= 200, "the verification succeeds on most such matrices: {checked}");
    }

    #[test]
    fn the_inverse_bound_is_a_loewner_bound_over_an_interval_matrix_and_tight() {
        let mut rng = Rng(0x2545_f491_4f6c_dd1d);
        for case in 0..300 {
            let n = 1 + case % 7;
            let b = DMatrix::from_fn(n, n, |_, _| rng.next());
            let c = &b * b.transpose() + DMatrix::identity(n, n) * (0.05 + rng.next().abs());
            let rad = 1e-3 * (1.0 + rng.next());
            let fbox = c.map(|x| Interval::centered(x, rad * x.abs().max(0.1)));
            let (sigma, upper) = inverse_loewner_upper(&fbox).expect("well-conditioned: verified");
            // Random symmetric members of the box: 𝒩 − F⁻¹ ⪰ 0, λ_min(F) ≥ σ.
            for _ in 0..5 {
                let mut f = c.clone();
                for i in 0..n {
                    for j in 0..=i {
                        let w = fbox[(i, j)].rad() * rng.next() * 0.999;
                        f[(i, j)] = c[(i, j)] + w;
                        f[(j, i)] = c[(i, j)] + w;
                    }
                }
                let finv = f.clone().try_inverse().unwrap();
                let gap = (&upper - &finv).symmetric_eigenvalues().min();
                let scale = upper.norm();
                assert!(gap >= -1e-12 * scale, "case {case}: λ_min(𝒩 − F⁻¹) = {gap}");
                assert!(sigma <= f.symmetric_eigenvalues().min() + 1e-12, "case {case}");
            }
            // Tight for a point matrix: within 10⁻⁸ of the inverse's diagonal.
            let (_, pu) = inverse_loewner_upper(&point(&c)).unwrap();
            let ci = c.clone().try_inverse().unwrap();
            for i in 0..n {
                assert!(
                    (pu[(i, i)] - ci[(i, i)]).abs()
                        <= 1e-8 * ci[(i, i)].abs().max(1e-300) * (1.0 + ci.norm() / ci[(i, i)]),
                    "case {case}"
                );
            }
        }
    }
}
