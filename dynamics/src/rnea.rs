//! Recursive Newton–Euler: inverse dynamics, the modified (Christoffel-consistent) pass
//! `M y + C(q, q̇) x + G`, and gravity alone.

use crate::kinematics::joint_transforms;
use crate::model::{JointVector, Model};
use crate::spatial::{Force, Motion};
use crate::workspace::Workspace;

/// Whether a pass includes gravity.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Gravity {
    /// Include `G(q)` (base acceleration `a_0 = −g`).
    On,
    /// Leave gravity out (`a_0 = 0`).
    Off,
}

#[inline]
fn base_acceleration(model: &Model, gravity: Gravity) -> Motion {
    match gravity {
        Gravity::On => Motion { ang: Default::default(), lin: -model.gravity() },
        Gravity::Off => Motion::zero(),
    }
}

/// Backward pass shared by every RNEA variant: `τ_i = S_iᵀ f_i + a_i y_i`, `f_λ += ᵢX*_λ f_i`,
/// with `a_i` the joint's armature and `y` the acceleration argument (none for gravity alone).
/// The armature term is the rotor's own inertial torque: it adds `diag(a) y` to `M y`.
#[inline]
fn backward(model: &Model, ws: &mut Workspace, acceleration: Option<&JointVector>) -> JointVector {
    let mut tau = JointVector::zeros();
    let armature = model.armature();
    for i in (0..model.dof()).rev() {
        tau[i] = ws.s[i].dot(&ws.f[i]);
        if let Some(y) = acceleration {
            tau[i] += armature[i] * y[i];
        }
        if i > 0 {
            let fp = ws.x[i].inverse_apply_force(&ws.f[i]);
            ws.f[i - 1] += fp;
        }
    }
    tau
}

/// Inverse dynamics `τ = M(q) q̈ + C(q, q̇) q̇ + G(q)` (Featherstone, RNEA, table 5.1):
/// `v_i = X_i v_λ + S_i q̇_i`, `a_i = X_i a_λ + S_i q̈_i + v_i × S_i q̇_i` (`a_0 = −g`),
/// `f_i = I_i a_i + v_i ×* I_i v_i`, then `τ_i = S_iᵀ f_i + a_i q̈_i` (armature `a_i`, as
/// Pinocchio's `rnea` and MuJoCo's `M` have it), `f_λ += X_iᵀ f_i`.
pub fn rnea(model: &Model, ws: &mut Workspace, q: &JointVector, qd: &JointVector, qdd: &JointVector) -> JointVector {
    joint_transforms(model, ws, q);
    let mut v_parent = Motion::zero();
    let mut a_parent = base_acceleration(model, Gravity::On);
    for i in 0..model.dof() {
        let s = ws.s[i];
        let vj = s * qd[i];
        let v = ws.x[i].apply_motion(&v_parent) + vj;
        let a = ws.x[i].apply_motion(&a_parent) + s * qdd[i] + v.cross_motion(&vj);
        let inertia = model.body(i);
        ws.f[i] = inertia.apply(&a) + v.cross_force(&inertia.apply(&v));
        v_parent = v;
        a_parent = a;
    }
    backward(model, ws, Some(qdd))
}

/// The modified RNEA of Slotine–Li / Niemeyer–Slotine with the Christoffel-consistent body
/// term of Echeandia & Wensing (2021): returns `M(q) y + C(q, q̇) x + G(q)` (gravity per
/// `gravity`), where `C` is the Christoffel Coriolis matrix.
///
/// `v_i = X_i v_λ + S_i q̇_i`, `w_i = X_i w_λ + S_i x_i`, `a_i = X_i a_λ + S_i y_i + v_i × (S_i x_i)`,
/// `f_i = I_i a_i + ½[v_i ×* (I_i w_i) + w_i ×* (I_i v_i) − I_i (v_i × w_i)]`,
/// `τ_i = S_iᵀ f_i + a_i y_i` (armature `a_i`: `M` includes `diag(a)`, `C` and `G` do not
/// depend on it). With `x = q̇` it is [`rnea`]; the paper's feedforward is `(q_d, q̇_d, ė_r, ë_r)`.
pub fn modified_rnea(
    model: &Model,
    ws: &mut Workspace,
    q: &JointVector,
    qd: &JointVector,
    x: &JointVector,
    y: &JointVector,
    gravity: Gravity,
) -> JointVector {
    modified_forward(model, ws, q, qd, x, y, gravity, |ws, i, m| {
        let inertia = model.body(i);
        let iv = inertia.apply(&m.v);
        let iw = inertia.apply(&m.w);
        let sym: Force = m.v.cross_force(&iw) + m.w.cross_force(&iv) - inertia.apply(&m.v.cross_motion(&m.w));
        ws.f[i] = inertia.apply(&m.a) + sym * 0.5;
    });
    backward(model, ws, Some(y))
}

/// The motion of one body in the forward pass of the modified RNEA: the velocity `v_i`, the
/// auxiliary velocity `w_i` (of the argument `x`) and the acceleration `a_i`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct BodyMotion {
    pub(crate) v: Motion,
    pub(crate) w: Motion,
    pub(crate) a: Motion,
}

/// The forward recursion of the modified RNEA, shared by [`modified_rnea`] and the regressor:
/// fills the joint transforms, then for each body `i` in chain order computes
/// `v_i = X_i v_λ + S_i q̇_i`, `w_i = X_i w_λ + S_i x_i`, `a_i = X_i a_λ + S_i y_i + v_i × (S_i x_i)`
/// (`v_0 = w_0 = 0`, `a_0 = −g` or 0 per `gravity`) and hands them to `body(ws, i, motion)`,
/// which computes that body's force term. Inlined, so each caller's loop is the hand-written one.
#[inline(always)]
pub(crate) fn modified_forward(
    model: &Model,
    ws: &mut Workspace,
    q: &JointVector,
    qd: &JointVector,
    x: &JointVector,
    y: &JointVector,
    gravity: Gravity,
    mut body: impl FnMut(&mut Workspace, usize, &BodyMotion),
) {
    joint_transforms(model, ws, q);
    let mut parent = BodyMotion { v: Motion::zero(), w: Motion::zero(), a: base_acceleration(model, gravity) };
    for i in 0..model.dof() {
        let s = ws.s[i];
        let xi = ws.x[i];
        let sx = s * x[i];
        let v = xi.apply_motion(&parent.v) + s * qd[i];
        let w = xi.apply_motion(&parent.w) + sx;
        let a = xi.apply_motion(&parent.a) + s * y[i] + v.cross_motion(&sx);
        parent = BodyMotion { v, w, a };
        body(ws, i, &parent);
    }
}

/// Gravity torque `G(q)`: RNEA with `q̇ = q̈ = 0`, i.e. `a_i = X_i a_λ` (`a_0 = −g`),
/// `f_i = I_i a_i`.
pub fn gravity(model: &Model, ws: &mut Workspace, q: &JointVector) -> JointVector {
    joint_transforms(model, ws, q);
    let mut a_parent = base_acceleration(model, Gravity::On);
    for i in 0..model.dof() {
        let a = ws.x[i].apply_motion(&a_parent);
        ws.f[i] = model.body(i).apply(&a);
        a_parent = a;
    }
    backward(model, ws, None)
}

/// Bias torque `C(q, q̇) q̇ + G(q)` (RNEA with `q̈ = 0`).
pub fn bias(model: &Model, ws: &mut Workspace, q: &JointVector, qd: &JointVector) -> JointVector {
    rnea(model, ws, q, qd, &JointVector::zeros())
}
