//! Composite-rigid-body algorithm for the joint-space inertia matrix `M(q)`.

#[cfg(target_arch = "x86_64")]
mod avx2;

use crate::model::{JointMatrix, JointVector, Model};
use crate::spatial::Inertia;
use crate::workspace::Workspace;

/// Fills the top-left n×n block of `m` with `M(q)` (both triangles).
///
/// Featherstone's CRBA (table 6.2) with every quantity expressed in one frame, as Pinocchio
/// does in the world frame — but the common frame here is body 1's, not the base's: `M` does
/// not depend on `q₁` (moving the whole chain about its first joint changes no kinetic energy),
/// so the first joint's transform is never formed. With `¹S_i` the joint axes and
/// `¹Iᶜ_i = Σ_{k≥i} ¹I_k` the composite inertias in that frame,
/// `M_ij = ¹S_jᵀ (¹Iᶜ_i ¹S_i)` for `j ≤ i`; this avoids the n²/2 force transforms of the
/// body-frame version. Each joint's armature (reflected rotor inertia) adds to the diagonal,
/// `M_ii = ¹S_iᵀ ¹Iᶜ_i ¹S_i + a_i`, as in MuJoCo (`mj_crb`) and Pinocchio (`crba`).
///
/// On x86-64 CPUs with AVX2 and FMA the same algorithm runs on vector registers
/// (`crba/avx2.rs`, picked at run time); elsewhere [`crba_portable`] runs.
pub fn crba(model: &Model, ws: &mut Workspace, q: &JointVector, m: &mut JointMatrix) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the CPU has just been checked for AVX2 and FMA.
        unsafe { avx2::crba(model, ws, q, m) };
        return;
    }
    crba_portable(model, ws, q, m);
}

/// [`crba`]'s vector kernel explicitly (AVX2 and FMA, x86-64): runs it and returns `true` where
/// the CPU has them; returns `false` and leaves `m` untouched elsewhere. For tests and benchmarks
/// that must compare the two kernels whatever [`crba`] would pick.
pub fn crba_avx2(model: &Model, ws: &mut Workspace, q: &JointVector, m: &mut JointMatrix) -> bool {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the CPU has just been checked for AVX2 and FMA.
        unsafe { avx2::crba(model, ws, q, m) };
        return true;
    }
    let _ = (model, ws, q, m);
    false
}

/// [`crba`] in scalar arithmetic, for every CPU (what [`crba`] runs without AVX2 and FMA).
pub fn crba_portable(model: &Model, ws: &mut Workspace, q: &JointVector, m: &mut JointMatrix) {
    let n = model.dof();
    let joints = model.joints();
    // Forward: ⁱX_1 = ⁱX_λ ᵏX_1, the joint axes ¹S_i and the body inertias ¹I_i.
    ws.w[0] = joints[0].motion_subspace();
    ws.ic[0] = *model.body(0);
    for i in 1..n {
        let x = joints[i].transform(q[i]);
        let x1 = if i == 1 { x } else { x.compose(&ws.x0[i - 1]) };
        ws.x0[i] = x1;
        ws.w[i] = joints[i].subspace_in_base(&x1);
        ws.ic[i] = model.body(i).expressed_in_parent(&x1);
    }
    // Backward: the composite inertia of the subtree at i, its column F_i = Iᶜ_i S_i and the
    // row M_ij = S_j·F_i for j ≤ i; the armature a_i on the diagonal.
    let armature = model.armature();
    let mut composite = Inertia::zero();
    for i in (0..n).rev() {
        composite += ws.ic[i];
        let f = composite.apply(&ws.w[i]);
        for j in 0..i {
            let mij = ws.w[j].dot(&f);
            m[(i, j)] = mij;
            m[(j, i)] = mij;
        }
        m[(i, i)] = ws.w[i].dot(&f) + armature[i];
    }
}

/// One body's axis `(ω, v)`, first moment `h` and rotational inertia columns `Ī` in body 1's
/// frame, as four-lane rows for the vector kernel.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LaneBody {
    pub(crate) mass: f64,
    /// ω, v, h, Ī₀, Ī₁, Ī₂, each `(x, y, z, 0)`.
    pub(crate) lanes: [[f64; 4]; 6],
}

impl LaneBody {
    pub(crate) const ZERO: LaneBody = LaneBody { mass: 0.0, lanes: [[0.0; 4]; 6] };
}
