//! Kinetic and potential energy of the chain.

use crate::kinematics::{joint_transforms, placements};
use crate::model::{JointVector, Model};
use crate::spatial::Motion;
use crate::workspace::Workspace;

/// Kinetic energy `T = ½ Σ_i v_iᵀ I_i v_i = ½ q̇ᵀ M(q) q̇` (J).
pub fn kinetic_energy(model: &Model, ws: &mut Workspace, q: &JointVector, qd: &JointVector) -> f64 {
    joint_transforms(model, ws, q);
    let mut v = Motion::zero();
    let mut t = 0.0;
    for i in 0..model.dof() {
        v = ws.x[i].apply_motion(&v) + ws.s[i] * qd[i];
        t += 0.5 * v.dot(&model.body(i).apply(&v));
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
