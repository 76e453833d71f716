//! Composite-rigid-body algorithm for the joint-space inertia matrix `M(q)`.

use crate::kinematics::joint_transforms;
use crate::model::{JointMatrix, JointVector, Model};
use crate::workspace::Workspace;

/// Fills the top-left n×n block of `m` with `M(q)` (both triangles), Featherstone table 6.2:
/// `Iᶜ_i = I_i + Σ_children ᵢX*ᵀ Iᶜ_j ᵢX`, `F = Iᶜ_i S_i`, `M_ii = S_iᵀ F`, then walking to the
/// base `F = X_jᵀ F`, `M_λi = M_iλ = S_λᵀ F`.
pub fn crba(model: &Model, ws: &mut Workspace, q: &JointVector, m: &mut JointMatrix) {
    joint_transforms(model, ws, q);
    let n = model.dof();
    for i in 0..n {
        ws.ic[i] = *model.body(i);
    }
    for i in (1..n).rev() {
        let child = ws.ic[i].expressed_in_parent(&ws.x[i]);
        ws.ic[i - 1] += child;
    }
    for i in 0..n {
        let mut f = ws.ic[i].apply(&ws.s[i]);
        m[(i, i)] = ws.s[i].dot(&f);
        for j in (0..i).rev() {
            f = ws.x[j + 1].inverse_apply_force(&f);
            let mij = ws.s[j].dot(&f);
            m[(i, j)] = mij;
            m[(j, i)] = mij;
        }
    }
}
