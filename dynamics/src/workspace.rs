//! Scratch buffers for the algorithms: allocated once, reused by every call.

use crate::model::{JointMatrix, MAX_JOINTS};
use crate::spatial::{Force, Inertia, Mat3, Motion, SpatialInertia, Transform, Vec3};

/// Per-call scratch space for every algorithm of this crate, sized for [`MAX_JOINTS`].
/// One workspace serves any model; create it once (about 20 KiB) and keep it, so the calls
/// themselves allocate nothing.
#[derive(Clone, Debug)]
pub struct Workspace {
    /// `ⁱX_λ`: parent → body transforms of the last kinematics pass.
    pub(crate) x: [Transform; MAX_JOINTS],
    /// `ⁱX_0`: base → body transforms.
    pub(crate) x0: [Transform; MAX_JOINTS],
    pub(crate) s: [Motion; MAX_JOINTS],
    pub(crate) v: [Motion; MAX_JOINTS],
    pub(crate) w: [Motion; MAX_JOINTS],
    pub(crate) a: [Motion; MAX_JOINTS],
    pub(crate) f: [Force; MAX_JOINTS],
    pub(crate) ic: [Inertia; MAX_JOINTS],
    /// ABA's articulated-body inertias `Iᴬ_i`.
    pub(crate) ia: [SpatialInertia; MAX_JOINTS],
    /// The Coriolis matrix's composite body terms: the block `B₁₁` and the force `f`.
    pub(crate) b11: [Mat3; MAX_JOINTS],
    pub(crate) bf: [Vec3; MAX_JOINTS],
    pub(crate) u: [Force; MAX_JOINTS],
    pub(crate) d: [f64; MAX_JOINTS],
    /// `1/D_i`, which the aligned ABA multiplies by on its last pass (no division on its chain).
    pub(crate) d_inv: [f64; MAX_JOINTS],
    pub(crate) uu: [f64; MAX_JOINTS],
    /// `(sin q_i, cos q_i)` of the aligned ABA's two passes.
    pub(crate) sc: [(f64, f64); MAX_JOINTS],
    pub(crate) mm: JointMatrix,
    /// Bodies in body 1's frame, for the vector [`crate::crba`].
    pub(crate) lane_bodies: [crate::crba::LaneBody; MAX_JOINTS],
}

impl Default for Workspace {
    fn default() -> Self {
        Self::new()
    }
}

impl Workspace {
    /// A zeroed workspace.
    pub fn new() -> Self {
        Self {
            x: [Transform::identity(); MAX_JOINTS],
            x0: [Transform::identity(); MAX_JOINTS],
            s: [Motion::zero(); MAX_JOINTS],
            v: [Motion::zero(); MAX_JOINTS],
            w: [Motion::zero(); MAX_JOINTS],
            a: [Motion::zero(); MAX_JOINTS],
            f: [Force::zero(); MAX_JOINTS],
            ic: [Inertia::zero(); MAX_JOINTS],
            ia: [SpatialInertia::ZERO; MAX_JOINTS],
            b11: [Mat3::zeros(); MAX_JOINTS],
            bf: [Vec3::zeros(); MAX_JOINTS],
            u: [Force::zero(); MAX_JOINTS],
            d: [0.0; MAX_JOINTS],
            d_inv: [0.0; MAX_JOINTS],
            uu: [0.0; MAX_JOINTS],
            sc: [(0.0, 1.0); MAX_JOINTS],
            mm: JointMatrix::zeros(),
            lane_bodies: [crate::crba::LaneBody::ZERO; MAX_JOINTS],
        }
    }
}
