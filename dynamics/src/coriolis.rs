//! The Christoffel Coriolis matrix `C(q, q̇)`, with `C_ij = Σ_k Γ_ijk q̇_k`, `Ṁ = C + Cᵀ`.
//!
//! Echeandia & Wensing (2021), Algorithm 1 (the approach of Pinocchio's
//! `computeCoriolisMatrix`), for a serial chain, in base-frame coordinates. With the body term
//! `B_i = ½[(v_i ×*) I_i − I_i (v_i ×) + (I_i v_i) ×̄*]`, `Ṡ_i = v_i × S_i` and the composites
//! `Iᶜ_k = Σ_{i≥k} I_i`, `Bᶜ_k = Σ_{i≥k} B_i`:
//!
//! ```text
//! C_jk = S_jᵀ (Iᶜ_k Ṡ_k + Bᶜ_k S_k)            for k ≥ j
//! C_jk = (Iᶜ_j S_j)ᵀ Ṡ_k + (Bᶜ_jᵀ S_j)ᵀ S_k    for k < j
//! ```
//!
//! which is column k of the modified RNEA with `x = e_k`, `y = 0`, gravity off.

use crate::kinematics::placements;
use crate::model::{JointMatrix, JointVector, Model};
use crate::spatial::{Force, Inertia, Mat3, Motion, Vec3, cross, mul_mtv, mul_mv, skew_mul};
#[cfg(test)]
use crate::spatial::{Transform, skew};
use crate::workspace::Workspace;

/// Fills the top-left n×n block of `c` with the Christoffel Coriolis matrix `C(q, q̇)`.
pub fn coriolis_matrix(model: &Model, ws: &mut Workspace, q: &JointVector, qd: &JointVector, c: &mut JointMatrix) {
    placements(model, ws, q);
    let n = model.dof();
    let mut v = Motion::zero();
    for i in 0..n {
        let s = model.joints()[i].subspace_in_base(&ws.x0[i]);
        v += s * qd[i];
        ws.w[i] = s; // S_i in the base frame
        ws.a[i] = v.cross_motion(&s); // Ṡ_i = v_i × S_i
        let inertia = model.body(i).expressed_in_parent(&ws.x0[i]);
        let (b11, f) = body_term(&inertia, &v);
        ws.b11[i] = b11;
        ws.bf[i] = f;
        ws.ic[i] = inertia;
    }
    for i in (1..n).rev() {
        let (ic, b11, f) = (ws.ic[i], ws.b11[i], ws.bf[i]);
        ws.ic[i - 1] += ic;
        ws.b11[i - 1] += b11;
        ws.bf[i - 1] += f;
    }
    for j in 0..n {
        let (sa, sl) = (ws.w[j].ang, ws.w[j].lin);
        let (b11, f) = (&ws.b11[j], &ws.bf[j]);
        // Bᶜ S = (B₁₁ s_ω, −f × s_ω), Bᶜᵀ S = (B₁₁ᵀ s_ω + f × s_v, 0).
        let gamma = ws.ic[j].apply(&ws.a[j]) + Force { ang: mul_mv(b11, &sa), lin: cross(&sa, f) };
        let alpha = ws.ic[j].apply(&ws.w[j]);
        let beta = Force { ang: mul_mtv(b11, &sa) + cross(f, &sl), lin: Vec3::zeros() };
        for i in 0..=j {
            c[(i, j)] = ws.w[i].dot(&gamma);
        }
        for k in 0..j {
            c[(j, k)] = ws.a[k].dot(&alpha) + ws.w[k].dot(&beta);
        }
    }
}

/// The body term `B_i = ½[(v ×*) I − I (v ×) + (I v) ×̄*]` in closed form. With `I v = (n, f)`
/// (`n = Ī ω + h × v`, `f = m v − h × ω`) and `[a]×[b]× = b aᵀ − (a·b) 1`, its blocks are
///
/// ```text
/// B = [[B₁₁, 0], [−[f]×, 0]],   B₁₁ = ½(W + Wᵀ − h vᵀ − v hᵀ + 2 (v·h) 1 − [n]×),   W = [ω]× Ī
/// ```
///
/// (the linear–linear block `½ m ([ω]× + [ω]×ᵀ)` vanishes, and so does the angular–linear one:
/// `½[ω × h + m v − f]× = 0`). Returns `(B₁₁, f)`, the two parts that the sums `Bᶜ` need.
#[inline]
fn body_term(inertia: &Inertia, v: &Motion) -> (Mat3, Vec3) {
    let iv = inertia.apply(v);
    let (w, h, lin) = (&v.ang, &inertia.h, &v.lin);
    let wi = skew_mul(w, &inertia.ibar);
    let n = &iv.ang;
    let d = 2.0 * lin.dot(h);
    let mut b = Mat3::zeros();
    for i in 0..3 {
        for j in 0..3 {
            b[(i, j)] = 0.5 * (wi[(i, j)] + wi[(j, i)] - h[i] * lin[j] - lin[i] * h[j]);
        }
        b[(i, i)] += 0.5 * d;
    }
    // − ½ [n]×
    b[(0, 1)] += 0.5 * n.z;
    b[(0, 2)] -= 0.5 * n.y;
    b[(1, 0)] -= 0.5 * n.z;
    b[(1, 2)] += 0.5 * n.x;
    b[(2, 0)] += 0.5 * n.y;
    b[(2, 1)] -= 0.5 * n.x;
    (b, iv.lin)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spatial::rpy;
    use nalgebra::Matrix6;

    #[test]
    fn the_closed_form_body_term_is_the_6x6_one() {
        let x = Transform::from_pose(&rpy(0.3, -0.2, 1.1), &Vec3::new(0.1, -0.4, 0.25));
        let inertia = crate::spatial::tests::body().expressed_in_parent(&x);
        let v = Motion::new(Vec3::new(0.2, -1.0, 0.4), Vec3::new(1.5, 0.1, -0.7));
        let p: Matrix6<f64> = v.cross_force_matrix() * inertia.to_matrix();
        let dense = (p + p.transpose() + inertia.apply(&v).cross_bar_matrix()) * 0.5;
        let (b11, f) = body_term(&inertia, &v);
        let mut blocks = Matrix6::zeros();
        blocks.fixed_view_mut::<3, 3>(0, 0).copy_from(&b11);
        blocks.fixed_view_mut::<3, 3>(3, 0).copy_from(&-skew(&f));
        assert!((blocks - dense).norm() < 1e-13 * dense.norm(), "{blocks} vs {dense}");
    }
}
