//! Composite-rigid-body algorithm for the joint-space inertia matrix `M(q)`.

use crate::kinematics::placements;
use crate::model::{JointMatrix, JointVector, Model};
use crate::workspace::Workspace;

/// Fills the top-left n×n block of `m` with `M(q)` (both triangles).
///
/// Featherstone's CRBA (table 6.2) in base-frame coordinates, as Pinocchio does it: with
/// `⁰S_i` the joint axes and `⁰Iᶜ_i = Σ_{k≥i} ⁰I_k` the composite inertias in the base frame,
/// `M_ij = ⁰S_jᵀ (⁰Iᶜ_i ⁰S_i)` for `j ≤ i`. This avoids the n²/2 force transforms of the
/// body-frame version.
pub fn crba(model: &Model, ws: &mut Workspace, q: &JointVector, m: &mut JointMatrix) {
    placements(model, ws, q);
    let n = model.dof();
    for i in 0..n {
        ws.w[i] = model.joints()[i].subspace_in_base(&ws.x0[i]);
        ws.ic[i] = model.body(i).expressed_in_parent(&ws.x0[i]);
    }
    for i in (1..n).rev() {
        let child = ws.ic[i];
        ws.ic[i - 1] += child;
    }
    for i in 0..n {
        let f = ws.ic[i].apply(&ws.w[i]);
        for j in 0..=i {
            let mij = ws.w[j].dot(&f);
            m[(i, j)] = mij;
            m[(j, i)] = mij;
        }
    }
}
