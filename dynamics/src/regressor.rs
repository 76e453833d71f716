//! The joint-torque regressor `Y(q, q̇, x, y)` with `Y Θ = M(q) y + C(q, q̇) x + G(q)`
//! (property P2 of the paper: the dynamics are linear in the parameters Θ — the inertial
//! parameters of every body and the payload, and the joint armatures).

use crate::error::ModelError;
use crate::model::{JointVector, Model, PARAMS_PER_BODY};
use crate::rnea::{Gravity, modified_forward};
use crate::spatial::{Force, Motion, Vec3};
use crate::workspace::Workspace;
use nalgebra::DMatrix;

/// `K(u)`: the 10 columns with `I u = Σ_p K_p(u) θ_p` for
/// `θ = [m, hx, hy, hz, Ixx, Ixy, Ixz, Iyy, Iyz, Izz]`, from
/// `I (ω, ν) = (Ī ω + h × ν, m ν − h × ω)`.
#[inline]
fn k_columns(u: &Motion) -> [Force; PARAMS_PER_BODY] {
    let (w, v) = (u.ang, u.lin);
    let z = Vec3::zeros();
    let e = |x: f64, y: f64, zz: f64| Vec3::new(x, y, zz);
    [
        Force::new(z, v),
        // h × ν = −ν × h ; −h × ω = ω × h
        Force::new(-v.cross(&Vec3::x()), w.cross(&Vec3::x())),
        Force::new(-v.cross(&Vec3::y()), w.cross(&Vec3::y())),
        Force::new(-v.cross(&Vec3::z()), w.cross(&Vec3::z())),
        Force::new(e(w.x, 0.0, 0.0), z),
        Force::new(e(w.y, w.x, 0.0), z),
        Force::new(e(w.z, 0.0, w.x), z),
        Force::new(e(0.0, w.y, 0.0), z),
        Force::new(e(0.0, w.z, w.y), z),
        Force::new(e(0.0, 0.0, w.z), z),
    ]
}

/// Fills `out` (n × (10(n+1) + n)) with `Y(q, q̇, x, y)`, so that `Y Θ = M y + C(q, q̇) x + G` for the
/// parameter vector Θ of [`Model::parameters`]. The body force of the modified RNEA is linear in
/// `θ_i`: `f_i = [K(a_i) + ½((v_i×*) K(w_i) + (w_i×*) K(v_i) − K(v_i × w_i))] θ_i`, and
/// `Y_{j,i} = S_jᵀ ʲX*_i f_i` for every body `i ≥ j`. The payload's columns equal the last body's.
/// The armature columns (the last n) are `Y_{i, 10(n+1)+i} = y_i`, zero elsewhere: the rotor
/// torque `a_i y_i` is linear in `a_i`.
pub fn regressor(
    model: &Model,
    ws: &mut Workspace,
    q: &JointVector,
    qd: &JointVector,
    x: &JointVector,
    y: &JointVector,
    out: &mut DMatrix<f64>,
) -> Result<(), ModelError> {
    let n = model.dof();
    let cols = model.parameter_count();
    if out.nrows() != n || out.ncols() != cols {
        return Err(ModelError::new(
            "regressor output",
            format!("a {n}×{cols} matrix, got {}×{}", out.nrows(), out.ncols()),
        ));
    }
    out.fill(0.0);
    modified_forward(model, ws, q, qd, x, y, Gravity::On, |ws, i, m| {
        let (v, w) = (m.v, m.w);
        let ka = k_columns(&m.a);
        let kw = k_columns(&w);
        let kv = k_columns(&v);
        let kvw = k_columns(&v.cross_motion(&w));
        let mut f = [Force::zero(); PARAMS_PER_BODY];
        for p in 0..PARAMS_PER_BODY {
            f[p] = ka[p] + (v.cross_force(&kw[p]) + w.cross_force(&kv[p]) - kvw[p]) * 0.5;
        }
        for j in (0..=i).rev() {
            for p in 0..PARAMS_PER_BODY {
                out[(j, PARAMS_PER_BODY * i + p)] = ws.s[j].dot(&f[p]);
                if j > 0 {
                    f[p] = ws.x[j].inverse_apply_force(&f[p]);
                }
            }
        }
    });
    for j in 0..n {
        for p in 0..PARAMS_PER_BODY {
            out[(j, PARAMS_PER_BODY * n + p)] = out[(j, PARAMS_PER_BODY * (n - 1) + p)];
        }
        out[(j, model.armature_offset() + j)] = y[j];
    }
    Ok(())
}
