//! Recursive Newton–Euler: inverse dynamics, the modified (Christoffel-consistent) pass
//! `M y + C(q, q̇) x + G`, and gravity alone.

use crate::aligned::{AlignedJoint, Shape, aligned_dispatch};
use crate::kinematics::joint_transforms;
use crate::model::{JointVector, Model};
use crate::spatial::{Force, Inertia, Motion, Vec3};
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
///
/// Through aligned joint frames ([`crate::aligned`], `S_i = e_K`: a plane rotation and a signed
/// permutation per change of frame) when every joint has them, else [`rnea_dense`].
pub fn rnea(model: &Model, ws: &mut Workspace, q: &JointVector, qd: &JointVector, qdd: &JointVector) -> JointVector {
    match model.aligned_joints() {
        Some(aligned) => rnea_aligned::<true>(model, aligned, ws, q, qd, Some(qdd), Gravity::On),
        None => rnea_dense(model, ws, q, qd, qdd),
    }
}

/// [`rnea`] with dense joint transforms `ⁱX_λ` for every chain (the path of a chain whose
/// frames are not aligned; kept public to measure and test the aligned one against).
pub fn rnea_dense(
    model: &Model,
    ws: &mut Workspace,
    q: &JointVector,
    qd: &JointVector,
    qdd: &JointVector,
) -> JointVector {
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
/// Through aligned joint frames when every joint has them, as [`rnea`].
pub fn modified_rnea(
    model: &Model,
    ws: &mut Workspace,
    q: &JointVector,
    qd: &JointVector,
    x: &JointVector,
    y: &JointVector,
    gravity: Gravity,
) -> JointVector {
    let body = |ws: &mut Workspace, i: usize, m: &BodyMotion| {
        let inertia = model.body(i);
        let iv = inertia.apply(&m.v);
        let iw = inertia.apply(&m.w);
        let sym: Force = m.v.cross_force(&iw) + m.w.cross_force(&iv) - inertia.apply(&m.v.cross_motion(&m.w));
        ws.f[i] = inertia.apply(&m.a) + sym * 0.5;
    };
    match model.aligned_joints() {
        Some(aligned) => {
            let joints = model.joints();
            let mut parent = BodyMotion { v: Motion::zero(), w: Motion::zero(), a: base_acceleration(model, gravity) };
            for i in 0..model.dof() {
                let sc = crate::trig::sin_cos(q[i]);
                ws.sc[i] = sc;
                let r = &joints[i].origin.trans;
                parent = aligned_dispatch!(
                    aligned[i],
                    modified_forward_step(sc, r, &aligned[i], &parent, (qd[i], x[i], y[i]))
                );
                body(ws, i, &parent);
            }
            backward_aligned(model, aligned, ws, Some(y))
        }
        None => {
            modified_forward(model, ws, q, qd, x, y, gravity, body);
            backward(model, ws, Some(y))
        }
    }
}

/// The modified RNEA's forward step at an aligned joint: `v_i = X_i v_λ + e_K q̇_i`,
/// `w_i = X_i w_λ + e_K x_i`, `a_i = X_i a_λ + e_K y_i + v_i × e_K x_i`.
#[inline(always)]
fn modified_forward_step<const A: usize, const B: usize, const K: usize>(
    (s, c): (f64, f64),
    r: &Vec3,
    aj: &AlignedJoint,
    parent: &BodyMotion,
    (qd, x, y): (f64, f64, f64),
) -> BodyMotion {
    let mut v = Shape::<A, B, K>::apply_motion(aj, s, c, r, &parent.v);
    v.ang[K] += qd;
    let mut w = Shape::<A, B, K>::apply_motion(aj, s, c, r, &parent.w);
    w.ang[K] += x;
    let mut a = Shape::<A, B, K>::apply_motion(aj, s, c, r, &parent.a) + Shape::<A, B, K>::cross_joint(&v, x);
    a.ang[K] += y;
    BodyMotion { v, w, a }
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
/// `f_i = I_i a_i`. Through aligned joint frames when every joint has them, else
/// [`gravity_dense`].
pub fn gravity(model: &Model, ws: &mut Workspace, q: &JointVector) -> JointVector {
    match model.aligned_joints() {
        Some(aligned) => rnea_aligned::<false>(model, aligned, ws, q, &JointVector::zeros(), None, Gravity::On),
        None => gravity_dense(model, ws, q),
    }
}

/// [`gravity`] with dense joint transforms for every chain.
pub fn gravity_dense(model: &Model, ws: &mut Workspace, q: &JointVector) -> JointVector {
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

/// RNEA through aligned joint frames (every joint revolute about `e_K` of its own frame, with a
/// right-angle tree rotation: [`AlignedJoint`]): the recursion of [`rnea`] with
/// `X_i m` and `X_iᵀ f` as plane rotations and signed permutations, `S_i = e_K` (so
/// `S_i q̇_i` adds to one coordinate and `S_iᵀ f_i` reads one). `qdd = None`: `q̈ = 0` without
/// its terms; `VEL = false`: `q̇ = 0` without its terms (gravity alone, `f_i = I_i a_i`).
fn rnea_aligned<const VEL: bool>(
    model: &Model,
    aligned: &[AlignedJoint],
    ws: &mut Workspace,
    q: &JointVector,
    qd: &JointVector,
    qdd: Option<&JointVector>,
    gravity: Gravity,
) -> JointVector {
    let n = model.dof();
    let joints = model.joints();
    let mut v_parent = Motion::zero();
    let mut a_parent = base_acceleration(model, gravity);
    for i in 0..n {
        let sc = crate::trig::sin_cos(q[i]);
        ws.sc[i] = sc;
        let y = qdd.map_or(0.0, |y| y[i]);
        let r = &joints[i].origin.trans;
        if VEL {
            (v_parent, a_parent) = aligned_dispatch!(
                aligned[i],
                rnea_forward_step(ws, i, sc, r, &aligned[i], (&v_parent, &a_parent), (qd[i], y), model.body(i))
            );
        } else {
            a_parent = aligned_dispatch!(
                aligned[i],
                gravity_forward_step(ws, i, sc, r, &aligned[i], &a_parent, y, model.body(i))
            );
        }
    }
    backward_aligned(model, aligned, ws, qdd)
}

/// [`backward`] through aligned joint frames (`ws.sc` from the forward pass):
/// `τ_i = f_i[K] + a_i y_i`, `f_λ += X_iᵀ f_i`.
#[inline]
fn backward_aligned(
    model: &Model,
    aligned: &[AlignedJoint],
    ws: &mut Workspace,
    acceleration: Option<&JointVector>,
) -> JointVector {
    let joints = model.joints();
    let mut tau = JointVector::zeros();
    let armature = model.armature();
    for i in (0..model.dof()).rev() {
        tau[i] = aligned_dispatch!(aligned[i], rnea_backward_step(ws, i, &joints[i].origin.trans, &aligned[i]));
        if let Some(y) = acceleration {
            tau[i] += armature[i] * y[i];
        }
    }
    tau
}

/// RNEA's forward step at an aligned joint: `v_i = X_i v_λ + e_K q̇_i`,
/// `a_i = X_i a_λ + e_K q̈_i + v_i × e_K q̇_i`, `f_i = I_i a_i + v_i ×* I_i v_i`; returns
/// `(v_i, a_i)`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn rnea_forward_step<const A: usize, const B: usize, const K: usize>(
    ws: &mut Workspace,
    i: usize,
    (s, c): (f64, f64),
    r: &Vec3,
    aj: &AlignedJoint,
    (v_parent, a_parent): (&Motion, &Motion),
    (qd, qdd): (f64, f64),
    inertia: &Inertia,
) -> (Motion, Motion) {
    let mut v = Shape::<A, B, K>::apply_motion(aj, s, c, r, v_parent);
    v.ang[K] += qd;
    let mut a = Shape::<A, B, K>::apply_motion(aj, s, c, r, a_parent) + Shape::<A, B, K>::cross_joint(&v, qd);
    a.ang[K] += qdd;
    ws.f[i] = inertia.apply(&a) + v.cross_force(&inertia.apply(&v));
    (v, a)
}

/// The forward step without velocities (`q̇ = 0`): `a_i = X_i a_λ + e_K q̈_i`, `f_i = I_i a_i`.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn gravity_forward_step<const A: usize, const B: usize, const K: usize>(
    ws: &mut Workspace,
    i: usize,
    (s, c): (f64, f64),
    r: &Vec3,
    aj: &AlignedJoint,
    a_parent: &Motion,
    qdd: f64,
    inertia: &Inertia,
) -> Motion {
    let mut a = Shape::<A, B, K>::apply_motion(aj, s, c, r, a_parent);
    a.ang[K] += qdd;
    ws.f[i] = inertia.apply(&a);
    a
}

/// RNEA's backward step at an aligned joint: returns `S_iᵀ f_i = f_i[K]` and adds
/// `X_iᵀ f_i` to the parent's force.
#[inline(always)]
fn rnea_backward_step<const A: usize, const B: usize, const K: usize>(
    ws: &mut Workspace,
    i: usize,
    r: &Vec3,
    aj: &AlignedJoint,
) -> f64 {
    if i > 0 {
        let (s, c) = ws.sc[i];
        let fp = Shape::<A, B, K>::inverse_apply_force(aj, s, c, r, &ws.f[i]);
        ws.f[i - 1] += fp;
    }
    ws.f[i].ang[K]
}

#[cfg(test)]
mod aligned_tests {
    use super::*;
    use crate::builtin::{BUILTIN_NAMES, builtin};

    /// On every built-in arm with aligned frames (all but the classic UR5), RNEA, the bias and
    /// gravity through the aligned frames agree with the dense recursions to rounding, over a
    /// spread of states (and RNEA less the bias with CRBA's `M q̈`); the classic UR5 takes the
    /// dense path and equals it bit for bit.
    #[test]
    fn the_aligned_rnea_equals_the_dense_one_on_every_builtin() {
        let mut ws = Workspace::new();
        for name in BUILTIN_NAMES {
            let model = builtin(name).unwrap();
            let n = model.dof();
            for k in 0..20 {
                let (q, qd, qdd) = crate::aligned::spread_state(n, k);
                let pairs = [
                    ("rnea", rnea(&model, &mut ws, &q, &qd, &qdd), rnea_dense(&model, &mut ws, &q, &qd, &qdd)),
                    (
                        "bias",
                        bias(&model, &mut ws, &q, &qd),
                        rnea_dense(&model, &mut ws, &q, &qd, &JointVector::zeros()),
                    ),
                    ("gravity", gravity(&model, &mut ws, &q), gravity_dense(&model, &mut ws, &q)),
                ];
                for (what, fast, dense) in pairs {
                    let scale = 1.0 + dense.amax();
                    assert!((fast - dense).amax() <= 1e-12 * scale, "{name} {what}, state {k}: {fast} against {dense}");
                    if model.aligned_joints().is_none() {
                        assert_eq!(fast, dense, "{name} {what}: the dense path is the dense recursion");
                    }
                }
                // The modified RNEA (`x`, `y` another pair) against its dense recursion.
                let (x, y) = (qdd * 0.3, qd * 1.7);
                for g in [Gravity::On, Gravity::Off] {
                    let fast = modified_rnea(&model, &mut ws, &q, &qd, &x, &y, g);
                    modified_forward(&model, &mut ws, &q, &qd, &x, &y, g, |ws, i, m| {
                        let inertia = model.body(i);
                        let (iv, iw) = (inertia.apply(&m.v), inertia.apply(&m.w));
                        let sym = m.v.cross_force(&iw) + m.w.cross_force(&iv) - inertia.apply(&m.v.cross_motion(&m.w));
                        ws.f[i] = inertia.apply(&m.a) + sym * 0.5;
                    });
                    let dense = backward(&model, &mut ws, Some(&y));
                    let scale = 1.0 + dense.amax();
                    assert!((fast - dense).amax() <= 1e-12 * scale, "{name} modified RNEA {g:?}, state {k}");
                }
                // Gravity is the bias at rest, and the bias RNEA without acceleration.
                let g = gravity(&model, &mut ws, &q);
                let b0 = bias(&model, &mut ws, &q, &JointVector::zeros());
                assert!((g - b0).amax() <= 1e-12 * (1.0 + g.amax()), "{name}: {g} against {b0}");
                // RNEA less the bias is `M q̈` (CRBA, its own recursion).
                let b = bias(&model, &mut ws, &q, &qd);
                let tau = rnea(&model, &mut ws, &q, &qd, &qdd);
                let mut m = crate::model::JointMatrix::zeros();
                crate::crba(&model, &mut ws, &q, &mut m);
                let mq = m * qdd;
                assert!((tau - b - mq).amax() <= 1e-11 * (1.0 + mq.amax()), "{name}: RNEA − bias against M q̈");
            }
        }
    }
}
