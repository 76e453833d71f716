//! The CRBA of [`super::crba`] on AVX2 + FMA registers: a 3-vector is one `__m256d`
//! `(x, y, z, 0)`, a 3×3 matrix its three columns, so a matrix product is nine broadcast
//! multiply-adds. The pad lane stays zero through every operation used here.
//!
//! Same algorithm and frames as the portable version; the fused multiply-adds round
//! differently, so the two agree to rounding, not bit for bit (tested).

use super::LaneBody;
use crate::model::{JointKind, JointMatrix, JointVector, MAX_JOINTS, Model, coordinate_plane};
use crate::spatial::{Vec3, axis_angle};
use crate::workspace::Workspace;
use core::arch::x86_64::*;

type V = __m256d;

/// Broadcast of one `f64`.
#[target_feature(enable = "avx2,fma")]
#[inline]
fn splat(x: f64) -> V {
    _mm256_set1_pd(x)
}

/// `(v.x, v.y, v.z, 0)`.
#[target_feature(enable = "avx2,fma")]
#[inline]
fn vec3(v: &Vec3) -> V {
    _mm256_set_pd(0.0, v.z, v.y, v.x)
}

/// `a b + c`, fused.
#[target_feature(enable = "avx2,fma")]
#[inline]
fn fma(a: V, b: V, c: V) -> V {
    _mm256_fmadd_pd(a, b, c)
}

/// `c₀ x + c₁ y + c₂ z` for the columns `c` of a matrix: the product with `(x, y, z)`.
#[target_feature(enable = "avx2,fma")]
#[inline]
fn mat_vec(c: &[V; 3], x: f64, y: f64, z: f64) -> V {
    fma(c[2], splat(z), fma(c[1], splat(y), _mm256_mul_pd(c[0], splat(x))))
}

/// `a × b = (a ⊙ b_yzx − a_yzx ⊙ b)_yzx`.
#[target_feature(enable = "avx2,fma")]
#[inline]
fn cross(a: V, b: V) -> V {
    const YZX: i32 = 0b11_00_10_01;
    let a_yzx = _mm256_permute4x64_pd::<YZX>(a);
    let b_yzx = _mm256_permute4x64_pd::<YZX>(b);
    _mm256_permute4x64_pd::<YZX>(_mm256_fmsub_pd(a, b_yzx, _mm256_mul_pd(a_yzx, b)))
}

/// The sum of the four lanes.
#[target_feature(enable = "avx2,fma")]
#[inline]
fn sum(a: V) -> f64 {
    let s = _mm_add_pd(_mm256_castpd256_pd128(a), _mm256_extractf128_pd::<1>(a));
    _mm_cvtsd_f64(_mm_add_sd(s, _mm_unpackhi_pd(s, s)))
}

/// The lanes as an array.
#[target_feature(enable = "avx2,fma")]
#[inline]
fn lanes(a: V) -> [f64; 4] {
    let mut out = [0.0; 4];
    // SAFETY: `out` holds four f64; the unaligned store has no alignment requirement.
    unsafe { _mm256_storeu_pd(out.as_mut_ptr(), a) };
    out
}

/// Loads four lanes.
#[target_feature(enable = "avx2,fma")]
#[inline]
fn load(a: &[f64; 4]) -> V {
    // SAFETY: `a` holds four f64; the unaligned load has no alignment requirement.
    unsafe { _mm256_loadu_pd(a.as_ptr()) }
}

/// The CRBA `M(q)` with four lanes per AVX2 register (the algorithm of [`super`], bodies in
/// body 1's frame).
///
/// One function on purpose (about 110 lines, over the ~80 of the rest of the crate): it is an
/// unrolled SIMD kernel whose passes share the lane values they load, and it reads against
/// the portable CRBA step by step; helpers passing `__m256d` triples between them would add
/// signatures, not clarity. Its small operations are the `#[inline]` helpers above.
///
/// # Safety
/// The CPU must support AVX2 and FMA.
#[target_feature(enable = "avx2,fma")]
pub(super) fn crba(model: &Model, ws: &mut Workspace, q: &JointVector, m: &mut JointMatrix) {
    let n = model.dof();
    assert!(n <= MAX_JOINTS);
    let joints = model.joints();
    let bodies = &mut ws.lane_bodies;
    let zero = _mm256_setzero_pd();

    // Body 1's frame is the common frame: its inertia and axis as they are.
    let b0 = model.body(0);
    let a0 = vec3(&joints[0].axis);
    let (w0, v0) = match joints[0].kind {
        JointKind::Revolute => (a0, zero),
        JointKind::Prismatic => (zero, a0),
    };
    let c0 = |j: usize| vec3(&b0.ibar.column(j).into_owned());
    bodies[0] = LaneBody {
        mass: b0.mass,
        lanes: [lanes(w0), lanes(v0), lanes(vec3(&b0.h)), lanes(c0(0)), lanes(c0(1)), lanes(c0(2))],
    };

    // Forward: pose (R, p) of body i in body 1's frame, its axis there and its inertia there.
    let mut rot =
        [_mm256_set_pd(0.0, 0.0, 0.0, 1.0), _mm256_set_pd(0.0, 0.0, 1.0, 0.0), _mm256_set_pd(0.0, 1.0, 0.0, 0.0)];
    let mut pos = zero;
    for i in 1..n {
        let joint = &joints[i];
        let e = &joint.origin.rot; // E_T; the parent-frame pose of the joint frame is R_T = E_Tᵀ
        let t = &joint.origin.trans;
        // p_i = p_λ + R_λ p_T;  U = R_λ R_T (column j: Σ_k R_λ,k E_T[j][k]).
        let mut p = fma(rot[2], splat(t.z), fma(rot[1], splat(t.y), fma(rot[0], splat(t.x), pos)));
        let u = [
            mat_vec(&rot, e[(0, 0)], e[(0, 1)], e[(0, 2)]),
            mat_vec(&rot, e[(1, 0)], e[(1, 1)], e[(1, 2)]),
            mat_vec(&rot, e[(2, 0)], e[(2, 1)], e[(2, 2)]),
        ];
        let a = &joint.axis;
        // R_i = U Rot(a, q) (revolute) or U (prismatic); the axis in body 1's frame is U a.
        let (r, w, v) = match joint.kind {
            JointKind::Prismatic => {
                let ua = mat_vec(&u, a.x, a.y, a.z);
                p = fma(ua, splat(q[i]), p);
                (u, zero, ua)
            }
            JointKind::Revolute => {
                let (r, w) = if let Some((ia, ib)) = coordinate_plane(a) {
                    // About a coordinate axis: columns a, b of U become
                    // (c·U_a + s·U_b, c·U_b − s·U_a); the axis column is kept and is U a.
                    let (s, c) = crate::trig::sin_cos(q[i]);
                    let (s, c) = (splat(s), splat(c));
                    let mut r = u;
                    r[ia] = fma(u[ib], s, _mm256_mul_pd(u[ia], c));
                    r[ib] = _mm256_fmsub_pd(u[ib], c, _mm256_mul_pd(u[ia], s));
                    (r, u[3 - ia - ib])
                } else {
                    let k = axis_angle(a, q[i]);
                    let col = |j: usize| mat_vec(&u, k[(0, j)], k[(1, j)], k[(2, j)]);
                    ([col(0), col(1), col(2)], mat_vec(&u, a.x, a.y, a.z))
                };
                (r, w, cross(p, w))
            }
        };
        rot = r;
        pos = p;
        // The body inertia at pose (R, p): y = R h, h' = y + m p,
        // Ī' = R Ī Rᵀ + (p·(y + h')) 1 − y pᵀ − p h'ᵀ.
        let b = model.body(i);
        let y = mat_vec(&rot, b.h.x, b.h.y, b.h.z);
        let h = fma(pos, splat(b.mass), y);
        let ib = &b.ibar;
        let tcol = |j: usize| mat_vec(&rot, ib[(0, j)], ib[(1, j)], ib[(2, j)]);
        let tm = [tcol(0), tcol(1), tcol(2)];
        let (r0, r1, r2) = (lanes(rot[0]), lanes(rot[1]), lanes(rot[2]));
        let (pl, hl) = (lanes(pos), lanes(h));
        let d = splat(sum(_mm256_mul_pd(pos, _mm256_add_pd(y, h))));
        let col = |j: usize, rj: [f64; 3]| {
            let rr = mat_vec(&tm, rj[0], rj[1], rj[2]);
            _mm256_sub_pd(rr, fma(y, splat(pl[j]), _mm256_mul_pd(pos, splat(hl[j]))))
        };
        let i0 = _mm256_add_pd(col(0, [r0[0], r1[0], r2[0]]), _mm256_blend_pd::<0b0001>(zero, d));
        let i1 = _mm256_add_pd(col(1, [r0[1], r1[1], r2[1]]), _mm256_blend_pd::<0b0010>(zero, d));
        let i2 = _mm256_add_pd(col(2, [r0[2], r1[2], r2[2]]), _mm256_blend_pd::<0b0100>(zero, d));
        bodies[i] = LaneBody { mass: b.mass, lanes: [lanes(w), lanes(v), hl, lanes(i0), lanes(i1), lanes(i2)] };
    }

    // Backward: composite inertia of the subtree, F_i = Iᶜ_i S_i, M_ij = S_j·F_i (j ≤ i),
    // M_ii += a_i (armature).
    let armature = model.armature();
    let (mut cm, mut ch, mut ci) = (0.0, zero, [zero; 3]);
    for i in (0..n).rev() {
        let b = &bodies[i];
        cm += b.mass;
        ch = _mm256_add_pd(ch, load(&b.lanes[2]));
        for k in 0..3 {
            ci[k] = _mm256_add_pd(ci[k], load(&b.lanes[3 + k]));
        }
        let (w, v) = (load(&b.lanes[0]), load(&b.lanes[1]));
        let wl = &b.lanes[0];
        let fn_ = _mm256_add_pd(mat_vec(&ci, wl[0], wl[1], wl[2]), cross(ch, v));
        let ff = _mm256_sub_pd(_mm256_mul_pd(v, splat(cm)), cross(ch, w));
        for j in 0..=i {
            let bj = &bodies[j];
            let mij = sum(fma(load(&bj.lanes[0]), fn_, _mm256_mul_pd(load(&bj.lanes[1]), ff)));
            m[(i, j)] = mij;
            m[(j, i)] = mij;
        }
        m[(i, i)] += armature[i];
    }
}
