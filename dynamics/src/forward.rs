//! Forward dynamics `q̈ = M(q)⁻¹ (τ − C(q, q̇) q̇ − G(q))`, two ways.

use crate::aligned::{AlignedJoint, Shape, aligned_dispatch};
use crate::crba::crba;
use crate::kinematics::joint_transforms;
use crate::model::{JointMatrix, JointVector, MAX_JOINTS, Model};
use crate::rnea::bias;
use crate::spatial::{Force, Motion, SpatialInertia, Vec3};
use crate::workspace::Workspace;

/// Forward dynamics by the method the benchmarks find faster: ABA with block articulated
/// inertias (median ns per call, ABA against CRBA + Cholesky, `benches/dynamics_vs_pinocchio.sh`
/// on 2026-12-23: 2-link 287/313, UR5 848/891, Panda 998/1055; with dense 6×6 products, in
/// the same session, ABA was the slower on the UR5 and the Panda, 1196/895 and 1383/1064).
/// Chains of [`AlignedJoint`]s (every shipped arm but the classic UR5) take the aligned path:
/// best of 30 batches, `piece_times` example, 2026-12-24, aligned against dense transforms,
/// Panda 911–934 / 991–1050 ns, UR5e 801–809 / 873 ns, Kelly 220–306 / 288–389 ns. A
/// singular `M` (no physically consistent model gives one) divides by zero in both methods: the
/// answer is then not finite.
#[inline]
pub fn forward_dynamics(
    model: &Model,
    ws: &mut Workspace,
    q: &JointVector,
    qd: &JointVector,
    tau: &JointVector,
) -> JointVector {
    forward_dynamics_aba(model, ws, q, qd, tau)
}

/// Articulated-body algorithm (Featherstone table 7.1), serial chain, 1-DOF joints:
/// `U_i = Iᴬ_i S_i`, `D_i = S_iᵀ U_i + a_i` (armature `a_i`, as Pinocchio's `aba`),
/// `u_i = τ_i − S_iᵀ pᴬ_i`,
/// `Iᴬ_λ += Xᵀ (Iᴬ_i − U_i U_iᵀ / D_i) X`, `pᴬ_λ += Xᵀ (pᴬ_i + Iᵃ c_i + U_i u_i / D_i)`, then
/// `a_i = X_i a_λ + c_i`, `q̈_i = (u_i − U_iᵀ a_i) / D_i`, `a_i += S_i q̈_i` (`a_0 = −g`).
pub fn forward_dynamics_aba(
    model: &Model,
    ws: &mut Workspace,
    q: &JointVector,
    qd: &JointVector,
    tau: &JointVector,
) -> JointVector {
    match model.aligned_joints() {
        Some(aligned) => aba_aligned(model, aligned, ws, q, qd, tau),
        None => forward_dynamics_aba_dense(model, ws, q, qd, tau),
    }
}

/// [`forward_dynamics_aba`] with dense joint transforms, whatever the joints' structure (the
/// reference the aligned path is tested and timed against).
pub fn forward_dynamics_aba_dense(
    model: &Model,
    ws: &mut Workspace,
    q: &JointVector,
    qd: &JointVector,
    tau: &JointVector,
) -> JointVector {
    joint_transforms(model, ws, q);
    let n = model.dof();
    let mut v_parent = Motion::zero();
    for i in 0..n {
        let vj = ws.s[i] * qd[i];
        let v = ws.x[i].apply_motion(&v_parent) + vj;
        ws.v[i] = v;
        ws.w[i] = v.cross_motion(&vj); // c_i
        let inertia = model.body(i);
        ws.ia[i] = SpatialInertia::from_rigid(inertia);
        ws.f[i] = v.cross_force(&inertia.apply(&v)); // pᴬ_i
        v_parent = v;
    }
    for i in (0..n).rev() {
        let s = ws.s[i];
        let u6 = ws.ia[i].apply(&s);
        let d = s.dot(&u6) + model.armature()[i];
        let u = tau[i] - s.dot(&ws.f[i]);
        ws.u[i] = u6;
        ws.d[i] = d;
        ws.uu[i] = u;
        if i > 0 {
            let ia = ws.ia[i].downdate(&u6, d);
            let pa = ws.f[i] + ia.apply(&ws.w[i]) + u6 * (u / d);
            let add = ia.expressed_in_parent(&ws.x[i]);
            ws.ia[i - 1] += add;
            let fp = ws.x[i].inverse_apply_force(&pa);
            ws.f[i - 1] += fp;
        }
    }
    let mut qdd = JointVector::zeros();
    let mut a_parent = Motion { ang: Default::default(), lin: -model.gravity() };
    for i in 0..n {
        let a = ws.x[i].apply_motion(&a_parent) + ws.w[i];
        let qi = (ws.uu[i] - a.dot(&ws.u[i])) / ws.d[i];
        qdd[i] = qi;
        a_parent = a + ws.s[i] * qi;
    }
    qdd
}

/// ABA as [`forward_dynamics_aba`], for a chain whose every joint is [`AlignedJoint`]: each
/// change of frame is a plane rotation and a signed permutation, `S_i = e_axis` picks a column
/// (`U_i = Iᴬ_i e_axis`, `D_i = Iᴬ_i[axis][axis] + a_i`, `u_i = τ_i − pᴬ_i[axis]`), and the
/// joint's `(sin q_i, cos q_i)` is formed once for both passes.
fn aba_aligned(
    model: &Model,
    aligned: &[AlignedJoint],
    ws: &mut Workspace,
    q: &JointVector,
    qd: &JointVector,
    tau: &JointVector,
) -> JointVector {
    let n = model.dof();
    let joints = model.joints();
    let mut v_parent = Motion::zero();
    for i in 0..n {
        let sc = crate::trig::sin_cos(q[i]);
        ws.sc[i] = sc;
        v_parent = aligned_dispatch!(
            aligned[i],
            aba_velocity(ws, i, sc, &joints[i].origin.trans, &aligned[i], &v_parent, qd[i], model.body(i))
        );
    }
    for i in (0..n).rev() {
        aligned_dispatch!(
            aligned[i],
            aba_articulate(ws, i, &joints[i].origin.trans, &aligned[i], tau[i], model.armature()[i])
        );
    }
    let mut qdd = JointVector::zeros();
    let mut a_parent = Motion { ang: Default::default(), lin: -model.gravity() };
    for i in 0..n {
        let (qi, a) =
            aligned_dispatch!(aligned[i], aba_acceleration(ws, i, &joints[i].origin.trans, &aligned[i], &a_parent));
        qdd[i] = qi;
        a_parent = a;
    }
    qdd
}

/// ABA's first pass at an aligned joint: `v_i = X_i v_λ + e_K q̇_i`, `c_i = v_i × e_K q̇_i`,
/// `Iᴬ_i = I_i`, `pᴬ_i = v_i ×* I_i v_i`; returns `v_i`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn aba_velocity<const A: usize, const B: usize, const K: usize>(
    ws: &mut Workspace,
    i: usize,
    (s, c): (f64, f64),
    r: &Vec3,
    aj: &AlignedJoint,
    v_parent: &Motion,
    qd: f64,
    inertia: &crate::spatial::Inertia,
) -> Motion {
    let mut v = Shape::<A, B, K>::apply_motion(aj, s, c, r, v_parent);
    v.ang[K] += qd;
    ws.w[i] = Shape::<A, B, K>::cross_joint(&v, qd);
    ws.ia[i] = SpatialInertia::from_rigid(inertia);
    ws.f[i] = v.cross_force(&inertia.apply(&v));
    v
}

/// ABA's second pass at an aligned joint: `U_i = Iᴬ_i e_K`, `D_i = U_i[K] + a_i`,
/// `u_i = τ_i − pᴬ_i[K]`, and the articulated inertia and bias force passed to the parent.
#[inline(always)]
fn aba_articulate<const A: usize, const B: usize, const K: usize>(
    ws: &mut Workspace,
    i: usize,
    r: &Vec3,
    aj: &AlignedJoint,
    tau: f64,
    armature: f64,
) {
    let ia = &ws.ia[i];
    let u6 = Force {
        ang: Vec3::new(ia.a[(0, K)], ia.a[(1, K)], ia.a[(2, K)]),
        lin: Vec3::new(ia.b[(K, 0)], ia.b[(K, 1)], ia.b[(K, 2)]),
    };
    let d = ia.a[(K, K)] + armature;
    let d_inv = 1.0 / d;
    let u = tau - ws.f[i].ang[K];
    ws.u[i] = u6;
    ws.d_inv[i] = d_inv;
    ws.uu[i] = u;
    if i > 0 {
        let (s, c) = ws.sc[i];
        let ia = ws.ia[i].downdate_by_reciprocal(&u6, d_inv);
        let pa = ws.f[i] + ia.apply(&ws.w[i]) + u6 * (u * d_inv);
        let add = ia.expressed_in_parent_with(r, |y| Shape::<A, B, K>::congruence(aj, s, c, y));
        ws.ia[i - 1] += add;
        let fp = Shape::<A, B, K>::inverse_apply_force(aj, s, c, r, &pa);
        ws.f[i - 1] += fp;
    }
}

/// ABA's third pass at an aligned joint: `a_i = X_i a_λ + c_i`, `q̈_i = (u_i − U_iᵀ a_i) D_i⁻¹`;
/// returns `(q̈_i, a_i + e_K q̈_i)`.
#[inline(always)]
fn aba_acceleration<const A: usize, const B: usize, const K: usize>(
    ws: &Workspace,
    i: usize,
    r: &Vec3,
    aj: &AlignedJoint,
    a_parent: &Motion,
) -> (f64, Motion) {
    let (s, c) = ws.sc[i];
    let mut a = Shape::<A, B, K>::apply_motion(aj, s, c, r, a_parent) + ws.w[i];
    let qi = (ws.uu[i] - a.dot(&ws.u[i])) * ws.d_inv[i];
    a.ang[K] += qi;
    (qi, a)
}

/// Forward dynamics by CRBA and an in-place Cholesky factorisation `M = L Lᵀ`:
/// `q̈ = L⁻ᵀ L⁻¹ (τ − b)`, `b = C q̇ + G` from RNEA with `q̈ = 0`. (Not a number where `M` is
/// not positive definite.)
pub fn forward_dynamics_cholesky(
    model: &Model,
    ws: &mut Workspace,
    q: &JointVector,
    qd: &JointVector,
    tau: &JointVector,
) -> JointVector {
    let mut m = ws.mm;
    crba(model, ws, q, &mut m);
    let b = bias(model, ws, q, qd);
    let mut rhs = tau - b;
    let ok = cholesky_solve_in_place(&mut m, model.dof(), &mut rhs);
    ws.mm = m;
    if ok { rhs } else { JointVector::repeat(f64::NAN) }
}

/// Solves `A x = b` for symmetric positive-definite `A` (top-left n×n block), overwriting the
/// lower triangle of `a` with `L` (`A = L Lᵀ`) and `b` with `x`. Returns `false` (leaving
/// garbage) if `A` is not positive definite.
pub fn cholesky_solve_in_place(a: &mut JointMatrix, n: usize, b: &mut JointVector) -> bool {
    if !cholesky_factor_in_place(a, n) {
        return false;
    }
    cholesky_solve_factored(a, n, b);
    true
}

/// Overwrites the lower triangle of the top-left n×n block of symmetric `a` with `L`,
/// `A = L Lᵀ`. Returns `false` (leaving garbage) if `A` is not positive definite.
/// `L_jj = √(A_jj − Σ_{k<j} L_jk²)`, `L_ij = (A_ij − Σ_{k<j} L_ik L_jk) / L_jj` (`i > j`), the
/// sums taken in the order `k = 0, 1, …` — column by column (left-looking), so that the inner
/// loops run down contiguous columns of the column-major storage.
#[inline]
pub fn cholesky_factor_in_place(a: &mut JointMatrix, n: usize) -> bool {
    const S: usize = MAX_JOINTS;
    let n = n.min(S);
    let x = a.as_mut_slice();
    for j in 0..n {
        let (left, right) = x.split_at_mut(j * S);
        let col_j = &mut right[j..n];
        for k in 0..j {
            let col_k = &left[k * S + j..k * S + n];
            let l_jk = col_k[0];
            for (c, l) in col_j.iter_mut().zip(col_k) {
                *c -= l * l_jk;
            }
        }
        let d = col_j[0];
        if !(d > 0.0) {
            return false;
        }
        let d = d.sqrt();
        col_j[0] = d;
        for c in &mut col_j[1..] {
            *c /= d;
        }
    }
    true
}

/// Solves `L Lᵀ x = b` in place (`b` becomes `x`) with `L` from [`cholesky_factor_in_place`]:
/// `y_i = (b_i − Σ_{k<i} L_ik y_k) · d_i`, then `x_i = (y_i − Σ_{k>i} L_ki x_k) · d_i`, with
/// `d_i = 1/L_ii` formed first (independent of `b`, so the divisions run beside the dependent
/// chain of substitutions instead of on it), each sum in increasing `k` — by columns of `L`
/// (contiguous in memory).
#[inline]
pub fn cholesky_solve_factored(a: &JointMatrix, n: usize, b: &mut JointVector) {
    const S: usize = MAX_JOINTS;
    let n = n.min(S);
    let x = a.as_slice();
    let mut d = [0.0f64; S];
    for (k, dk) in d[..n].iter_mut().enumerate() {
        *dk = 1.0 / x[k * S + k];
    }
    let b = &mut b.as_mut_slice()[..n];
    for k in 0..n {
        let col = &x[k * S..k * S + n];
        b[k] *= d[k];
        let y = b[k];
        for (bi, l) in b[k + 1..].iter_mut().zip(&col[k + 1..]) {
            *bi -= l * y;
        }
    }
    for i in (0..n).rev() {
        let col = &x[i * S..i * S + n];
        let mut s = b[i];
        for (l, bk) in col[i + 1..].iter().zip(&b[i + 1..]) {
            s -= l * bk;
        }
        b[i] = s * d[i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The textbook (row-oriented) Cholesky solve the column-oriented one replaced (the
    /// substitutions multiply by `1/L_ii`, as the column-oriented one does).
    fn reference(a: &mut JointMatrix, n: usize, b: &mut JointVector) -> bool {
        for j in 0..n {
            let mut d = a[(j, j)];
            for k in 0..j {
                d -= a[(j, k)] * a[(j, k)];
            }
            if !(d > 0.0) {
                return false;
            }
            let d = d.sqrt();
            a[(j, j)] = d;
            for i in (j + 1)..n {
                let mut s = a[(i, j)];
                for k in 0..j {
                    s -= a[(i, k)] * a[(j, k)];
                }
                a[(i, j)] = s / d;
            }
        }
        for i in 0..n {
            let mut s = b[i];
            for k in 0..i {
                s -= a[(i, k)] * b[k];
            }
            b[i] = s * (1.0 / a[(i, i)]);
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for k in (i + 1)..n {
                s -= a[(k, i)] * b[k];
            }
            b[i] = s * (1.0 / a[(i, i)]);
        }
        true
    }

    #[test]
    fn the_column_cholesky_equals_the_textbook_one_bit_for_bit() {
        let mut x = 0x0123_4567_89AB_CDEFu64;
        let mut u = || {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for n in 1..=MAX_JOINTS {
            for _ in 0..20 {
                let g = JointMatrix::from_fn(|_, _| u());
                let a = g * g.transpose() + JointMatrix::identity() * 0.01;
                let b = JointVector::from_fn(|_, _| u());
                let (mut a1, mut b1, mut a2, mut b2) = (a, b, a, b);
                assert!(cholesky_solve_in_place(&mut a1, n, &mut b1));
                assert!(reference(&mut a2, n, &mut b2));
                for i in 0..n {
                    assert_eq!(b1[i].to_bits(), b2[i].to_bits(), "n = {n}, x[{i}]");
                    for j in 0..=i {
                        assert_eq!(a1[(i, j)].to_bits(), a2[(i, j)].to_bits(), "n = {n}, L[{i},{j}]");
                    }
                }
            }
        }
        // Not positive definite: both say so.
        let mut a = JointMatrix::identity();
        a[(1, 1)] = -1.0;
        assert!(!cholesky_solve_in_place(&mut a, 2, &mut JointVector::zeros()));
    }
}

#[cfg(test)]
mod aligned_tests {
    use super::*;
    use crate::builtin::{BUILTIN_NAMES, builtin};
    use crate::spatial::{Mat3, rpy};

    /// Every built-in arm but the classic UR5 takes the aligned path, and it agrees with the dense ABA to rounding
    /// over a spread of states, payloads included.
    #[test]
    fn the_aligned_aba_equals_the_dense_one_on_every_builtin() {
        let mut ws = Workspace::new();
        for name in BUILTIN_NAMES {
            let model = builtin(name).unwrap();
            // The classic UR5's URDF turns its frames by rpy 1.570796325, 4.9e-12 rad from π/2:
            // kept as written (no right angle), so it takes the dense path.
            assert_eq!(model.aligned_joints().is_some(), *name != "ur5", "{name}");
            let n = model.dof();
            for k in 0..20 {
                let (q, qd, tau) = crate::aligned::spread_state(n, k);
                let fast = forward_dynamics(&model, &mut ws, &q, &qd, &tau);
                let dense = forward_dynamics_aba_dense(&model, &mut ws, &q, &qd, &tau);
                let scale = 1.0 + dense.amax();
                assert!((fast - dense).amax() <= 1e-11 * scale, "{name}, state {k}: {fast} against {dense}");
            }
        }
    }

    /// A joint about a skew axis, or a tree rotation that is no right angle, sends the whole
    /// chain down the dense path.
    #[test]
    fn a_chain_with_one_unaligned_joint_takes_the_dense_path() {
        let model = builtin("kelly-2link").unwrap();
        let mut segments: Vec<crate::Segment> = model
            .joints()
            .iter()
            .zip(model.links())
            .map(|(j, l)| crate::Segment {
                joint: j.name.clone(),
                kind: crate::SegmentJoint::Revolute(j.axis),
                origin: j.origin,
                link: j.link.clone(),
                inertia: *l,
                limits: j.limits,
                dynamics: j.dynamics,
            })
            .collect();
        let rebuilt = Model::from_segments("k", "base", &segments, model.gravity()).unwrap();
        assert!(rebuilt.aligned_joints().is_some());
        segments[1].origin.rot = rpy(0.2, 0.0, 0.0);
        assert!(Model::from_segments("k", "base", &segments, model.gravity()).unwrap().aligned_joints().is_none());
        segments[1].origin.rot = Mat3::identity();
        segments[1].kind = crate::SegmentJoint::Revolute(crate::Vec3::new(0.0, 0.6, 0.8));
        assert!(Model::from_segments("k", "base", &segments, model.gravity()).unwrap().aligned_joints().is_none());
    }
}
