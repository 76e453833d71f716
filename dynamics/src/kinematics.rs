//! Forward kinematics of the chain: joint transforms and body placements.

use crate::model::{JointVector, Model};
use crate::spatial::{Mat3, Vec3};
use crate::workspace::Workspace;

/// Fills `ⁱX_λ(q_i)` and the motion subspaces `S_i` for every joint.
#[inline]
pub(crate) fn joint_transforms(model: &Model, ws: &mut Workspace, q: &JointVector) {
    for (i, j) in model.joints().iter().enumerate() {
        ws.x[i] = j.transform(q[i]);
        ws.s[i] = j.motion_subspace();
    }
}

/// Fills `ⁱX_λ`, `S_i` and `ⁱX_0 = ⁱX_λ ^λX_0` (base → body).
#[inline]
pub(crate) fn placements(model: &Model, ws: &mut Workspace, q: &JointVector) {
    joint_transforms(model, ws, q);
    ws.x0[0] = ws.x[0];
    for i in 1..model.dof() {
        ws.x0[i] = ws.x[i].compose(&ws.x0[i - 1]);
    }
}

/// Pose (rotation, position) of the tip link frame in the base frame.
pub fn tip_pose(model: &Model, ws: &mut Workspace, q: &JointVector) -> (Mat3, Vec3) {
    placements(model, ws, q);
    model.tip_transform().compose(&ws.x0[model.dof() - 1]).pose()
}

/// Pose of every moving body frame in the base frame, in chain order.
pub fn body_poses(model: &Model, ws: &mut Workspace, q: &JointVector) -> Vec<(Mat3, Vec3)> {
    placements(model, ws, q);
    (0..model.dof()).map(|i| ws.x0[i].pose()).collect()
}
