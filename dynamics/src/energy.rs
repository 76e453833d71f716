//! Kinetic and potential energy of the chain.

use crate::kinematics::{joint_transforms, placements};
use crate::model::{JointVector, Model};
use crate::spatial::Motion;
use crate::workspace::Workspace;

/// Kinetic energy `T = ½ Σ_i v_iᵀ I_i v_i + ½ Σ_i a_i q̇_i² = ½ q̇ᵀ M(q) q̇` (J), the rotors'
/// energy (armature `a_i`) included — as MuJoCo's energy (`½ q̇ᵀ qM q̇`) and Pinocchio 4's
/// `computeKineticEnergy` (checked: it adds `½ Σ a_i q̇_i²`) count it.
pub fn kinetic_energy(model: &Model, ws: &mut Workspace, q: &JointVector, qd: &JointVector) -> f64 {
    joint_transforms(model, ws, q);
    let mut v = Motion::zero();
    let mut t = 0.0;
    let armature = model.armature();
    for i in 0..model.dof() {
        v = ws.x[i].apply_motion(&v) + ws.s[i] * qd[i];
        t += 0.5 * (v.dot(&model.body(i).apply(&v)) + armature[i] * qd[i] * qd[i]);
    }
    t
}

/// Potential energy `U = −Σ_i m_i gᵀ c_i` (J, zero at the base origin), `c_i` the body's centre
/// of mass in the base frame, so that `∂U/∂q = G(q)`.
pub fn potential_energy(model: &Model, ws: &mut Workspace, q: &JointVector) -> f64 {
    placements(model, ws, q);
    let g = model.gravity();
    (0..model.dof())
        .map(|i| {
            let b = model.body(i).expressed_in_parent(&ws.x0[i]);
            -g.dot(&b.h)
        })
        .sum()
}
