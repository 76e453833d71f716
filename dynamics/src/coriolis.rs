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
use crate::spatial::{Force, Motion};
use crate::workspace::Workspace;
use nalgebra::Matrix6;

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
        let p: Matrix6<f64> = v.cross_force_matrix() * inertia.to_matrix();
        let iv = inertia.apply(&v);
        ws.b6[i] = (p + p.transpose() + iv.cross_bar_matrix()) * 0.5;
        ws.ic[i] = inertia;
    }
    for i in (1..n).rev() {
        let (ic, bc) = (ws.ic[i], ws.b6[i]);
        ws.ic[i - 1] += ic;
        ws.b6[i - 1] += bc;
    }
    for j in 0..n {
        let s6 = ws.w[j].to_vector6();
        let gamma = ws.ic[j].apply(&ws.a[j]) + Force::from_vector6(&(ws.b6[j] * s6));
        let alpha = ws.ic[j].apply(&ws.w[j]);
        let beta = Force::from_vector6(&(ws.b6[j].tr_mul(&s6)));
        for i in 0..=j {
            c[(i, j)] = ws.w[i].dot(&gamma);
        }
        for k in 0..j {
            c[(j, k)] = ws.a[k].dot(&alpha) + ws.w[k].dot(&beta);
        }
    }
}
