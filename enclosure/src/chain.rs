//! The chain algorithms written once over a [`Scalar`], in **regressor form**: every quantity is
//! accumulated as `Σ_k K_k(q)·θ_k`, a sum over bodies of 10 coefficients (functions of the
//! joint coordinates only) dotted with the body's 10 standard parameters
//! `θ_k = [m, m cx, m cy, m cz, Ixx, Ixy, Ixz, Iyy, Iyz, Izz]` (about body k's origin, in its
//! frame). M, C, G and the inverse dynamics are linear in Θ, and this is where that is
//! exploited: each parameter enters each output once, multiplied by an enclosure of its exact
//! coefficient, so an interval Θ box costs no overestimation beyond that of the coefficients,
//! and non-physical boxes (`Θ − Θ0`, negative masses) are as valid as physical ones.
//!
//! Notation (Featherstone 2008): `S_i` is joint i's motion subspace, `s_i⁽ᵏ⁾ = ᵏX_i S_i` its
//! expression in body k's frame (`k ≥ i`), built by transporting through the joint transforms
//! `ᵏX_{k−1} = X_J(q_k) X_T`. For motions `u, w` and a body inertia `I(θ)`,
//! `uᵀ I(θ) w = K(u, w)·θ` with
//! `K = [v_u·v_w, v_w×ω_u + v_u×ω_w, ω_uxω_wx, ω_uxω_wy+ω_uyω_wx, ω_uxω_wz+ω_uzω_wx, ω_uyω_wy,
//! ω_uyω_wz+ω_uzω_wy, ω_uzω_wz]` (from `I(ω, v) = (Īω + h×v, m v − h×ω)`).
//!
//! * `M_ij = Σ_{k ≥ max(i,j)} K(s_i⁽ᵏ⁾, s_j⁽ᵏ⁾)·θ_k` (+ armature `a_i` on the diagonal): the
//!   CRBA's `M_ij = S_jᵀ Iᶜ_i S_i` with the composite inertia opened into its bodies.
//! * `C_m = C(q, e_m)`, the Christoffel Coriolis matrix, from the modified RNEA of
//!   Echeandia & Wensing (2021) with `q̇ = e_m`, `x = e_j`: for `m ≤ j`,
//!   `C_m[i][j] = ½ Σ_{k ≥ max(i,j)} [K(s_i, s_m×s_j) − K(s_m×s_i, s_j) − K(s_j×s_i, s_m)]·θ_k`
//!   (all in frame k), and `C_j[i][m] = C_m[i][j]` (`C(q,u)w = C(q,w)u`).
//! * `G_i` in body i's own frame: see [`gravity`] (the chain's frames, `Σ_{k ≥ i} K(s_i⁽ᵏ⁾, a_k)·θ_k`
//!   with `a_k = ᵏX_0 (0, −g)`, give the same value but multiply two turned vectors: a wider
//!   enclosure).
//! * RNEA: `v_k = X_k v_{k−1} + S_k q̇_k`, `a_k = X_k a_{k−1} + S_k q̈_k + v_k × S_k q̇_k`
//!   (`a_0 = 0`, gravity added as [`gravity`]), `τ_i = Σ_{k ≥ i} [K(s_i, a_k) + K(−v_k × s_i, v_k)]·θ_k + a_i q̈_i`
//!   (the body force `I a + v ×* I v` paired with `s_i`, using `u·(v ×* f) = −(v × u)·f`).
//!
//! The model's numbers (axes, joint origins, gravity) are floats and are taken as exact: the
//! enclosures are of the exact real evaluation of the same formulas `dynamics` evaluates in
//! floating point. Rounding in the scalar type does the rest.
//!
//! The functions check lengths (an error, never a panic); finiteness is checked by the interval
//! entry points of [`crate::boxes`].

use crate::boxes::EnclosureError;
use crate::scalar::Scalar;
use rmc_dynamics::{JointKind, Model};

/// Number of standard parameters per body.
pub const P: usize = 10;

/// A 3-vector over `S`.
pub type V3<S> = [S; 3];

#[inline(always)]
fn cross<S: Scalar>(a: &V3<S>, b: &V3<S>) -> V3<S> {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

#[inline(always)]
fn dot<S: Scalar>(a: &V3<S>, b: &V3<S>) -> S {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline(always)]
fn add3<S: Scalar>(a: &V3<S>, b: &V3<S>) -> V3<S> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

#[inline(always)]
fn sub3<S: Scalar>(a: &V3<S>, b: &V3<S>) -> V3<S> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// `E v` for a constant matrix.
#[inline(always)]
fn mul_const<S: Scalar>(e: &[[f64; 3]; 3], v: &V3<S>) -> V3<S> {
    let row = |r: &[f64; 3]| v[0].mul_f(r[0]) + v[1].mul_f(r[1]) + v[2].mul_f(r[2]);
    [row(&e[0]), row(&e[1]), row(&e[2])]
}

/// `c × v` for a constant `c`.
#[inline(always)]
fn cross_const<S: Scalar>(c: &[f64; 3], v: &V3<S>) -> V3<S> {
    [v[2].mul_f(c[1]) - v[1].mul_f(c[2]), v[0].mul_f(c[2]) - v[2].mul_f(c[0]), v[1].mul_f(c[0]) - v[0].mul_f(c[1])]
}

/// A spatial motion vector `(ω, v)` over `S`.
#[derive(Clone, Copy, Debug)]
pub struct Mot<S> {
    /// Angular part.
    pub ang: V3<S>,
    /// Linear part (velocity of the point at the frame origin).
    pub lin: V3<S>,
}

impl<S: Scalar> Mot<S> {
    /// Zero.
    #[inline]
    pub fn zero() -> Self {
        Mot { ang: [S::zero(); 3], lin: [S::zero(); 3] }
    }
    #[inline(always)]
    fn add(&self, o: &Mot<S>) -> Mot<S> {
        Mot { ang: add3(&self.ang, &o.ang), lin: add3(&self.lin, &o.lin) }
    }
    #[inline(always)]
    fn neg(&self) -> Mot<S> {
        Mot { ang: self.ang.map(|x| -x), lin: self.lin.map(|x| -x) }
    }
    #[inline(always)]
    fn scale(&self, s: S) -> Mot<S> {
        Mot { ang: self.ang.map(|x| x * s), lin: self.lin.map(|x| x * s) }
    }
    /// `self × m = (ω×ω', ω×v' + v×ω')`.
    #[inline(always)]
    pub fn cross(&self, m: &Mot<S>) -> Mot<S> {
        Mot { ang: cross(&self.ang, &m.ang), lin: add3(&cross(&self.ang, &m.lin), &cross(&self.lin, &m.ang)) }
    }
}

/// `K(u, w)` with `uᵀ I(θ) w = K(u, w)·θ` (module doc).
#[inline(always)]
pub fn k_coeffs<S: Scalar>(u: &Mot<S>, w: &Mot<S>) -> [S; P] {
    let (wu, vu, ww, vw) = (&u.ang, &u.lin, &w.ang, &w.lin);
    let h = add3(&cross(vw, wu), &cross(vu, ww));
    [
        dot(vu, vw),
        h[0],
        h[1],
        h[2],
        wu[0] * ww[0],
        wu[0] * ww[1] + wu[1] * ww[0],
        wu[0] * ww[2] + wu[2] * ww[0],
        wu[1] * ww[1],
        wu[1] * ww[2] + wu[2] * ww[1],
        wu[2] * ww[2],
    ]
}

/// `K(u, u)`, with squares where `K(u, w)` has products of equal factors.
#[inline(always)]
pub fn k_coeffs_sym<S: Scalar>(u: &Mot<S>) -> [S; P] {
    let (w, v) = (&u.ang, &u.lin);
    let h = cross(v, w);
    [
        v[0].sqr() + v[1].sqr() + v[2].sqr(),
        h[0].mul_f(2.0),
        h[1].mul_f(2.0),
        h[2].mul_f(2.0),
        w[0].sqr(),
        (w[0] * w[1]).mul_f(2.0),
        (w[0] * w[2]).mul_f(2.0),
        w[1].sqr(),
        (w[1] * w[2]).mul_f(2.0),
        w[2].sqr(),
    ]
}

/// `K·θ`.
#[inline(always)]
pub fn dot_theta<S: Scalar>(k: &[S; P], theta: &[S::Base; P]) -> S {
    // A pairwise sum: the rounded operations are latency-bound, a tree halves the chain.
    let t: [S; P] = core::array::from_fn(|p| k[p].mul_base(theta[p]));
    ((t[0] + t[1]) + (t[2] + t[3])) + ((t[4] + t[5]) + (t[6] + t[7])) + (t[8] + t[9])
}

/// One joint of the chain, as the algorithms read it.
#[derive(Clone, Debug, PartialEq)]
pub struct ChainJoint {
    revolute: bool,
    axis: [f64; 3],
    /// The coordinate plane turned by a revolute coordinate axis (`z: (0,1)`, `x: (1,2)`,
    /// `y: (2,0)`), as in `rmc_dynamics::model`.
    plane: Option<(usize, usize)>,
    e_t: [[f64; 3]; 3],
    r_t: [f64; 3],
}

/// The kinematic data of a [`Model`] (joint kinds, axes, origins, gravity), read once.
#[derive(Clone, Debug, PartialEq)]
pub struct Chain {
    joints: Vec<ChainJoint>,
    gravity: [f64; 3],
}

impl Chain {
    /// Reads the model.
    pub fn new(model: &Model) -> Chain {
        let joints = model
            .joints()
            .iter()
            .map(|j| {
                let a = [j.axis.x, j.axis.y, j.axis.z];
                let plane = match (a[0], a[1], a[2]) {
                    (0.0, 0.0, 1.0) => Some((0, 1)),
                    (1.0, 0.0, 0.0) => Some((1, 2)),
                    (0.0, 1.0, 0.0) => Some((2, 0)),
                    _ => None,
                };
                let e = &j.origin.rot;
                ChainJoint {
                    revolute: j.kind == JointKind::Revolute,
                    axis: a,
                    plane,
                    e_t: [
                        [e[(0, 0)], e[(0, 1)], e[(0, 2)]],
                        [e[(1, 0)], e[(1, 1)], e[(1, 2)]],
                        [e[(2, 0)], e[(2, 1)], e[(2, 2)]],
                    ],
                    r_t: [j.origin.trans.x, j.origin.trans.y, j.origin.trans.z],
                }
            })
            .collect();
        let g = model.gravity();
        Chain { joints, gravity: [g.x, g.y, g.z] }
    }
    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.joints.len()
    }
    /// Whether joint `i` is revolute.
    pub fn is_revolute(&self, i: usize) -> bool {
        self.joints.get(i).is_some_and(|j| j.revolute)
    }

    /// `S_i` in its own body frame: `(a, 0)` revolute, `(0, a)` prismatic.
    fn subspace<S: Scalar>(&self, i: usize) -> Mot<S> {
        let j = &self.joints[i];
        let a = j.axis.map(S::from_f64);
        if j.revolute { Mot { ang: a, lin: [S::zero(); 3] } } else { Mot { ang: [S::zero(); 3], lin: a } }
    }

    /// `ⁱX_λ m = X_J(q_i) X_T m`, with `sc = (sin q_i, cos q_i)` for a revolute joint.
    #[inline(always)]
    fn transport<S: Scalar>(&self, i: usize, q: S, sc: (S, S), m: &Mot<S>) -> Mot<S> {
        let j = &self.joints[i];
        // X_T: ω₁ = E_T ω, v₁ = E_T (v − r_T × ω); then X_J: revolute Rot(a, q)ᵀ on both
        // ([`Chain::rotate`]), prismatic the translation by a q: v' = v₁ − (a q) × ω₁.
        let lever = sub3(&m.lin, &cross_const(&j.r_t, &m.ang));
        let w = self.rotate(i, sc, &m.ang);
        let v = self.rotate(i, sc, &lever);
        if j.revolute {
            Mot { ang: w, lin: v }
        } else {
            let aw = cross_const(&j.axis, &w);
            Mot { ang: w, lin: [v[0] - q * aw[0], v[1] - q * aw[1], v[2] - q * aw[2]] }
        }
    }

    /// A free vector (no moment arm) carried from the parent's coordinates into body i's: the
    /// rotation of `ⁱX_λ`, `x ↦ Rot(a, q)ᵀ E_T x` (`E_T x` for a prismatic joint).
    #[inline(always)]
    fn rotate<S: Scalar>(&self, i: usize, sc: (S, S), x: &V3<S>) -> V3<S> {
        let j = &self.joints[i];
        let w = mul_const(&j.e_t, x);
        if !j.revolute {
            return w;
        }
        let (s, c) = sc;
        match j.plane {
            Some((p, r)) => {
                let mut out = w;
                out[p] = c * w[p] + s * w[r];
                out[r] = c * w[r] - s * w[p];
                out
            }
            None => {
                let ax = cross_const(&j.axis, &w);
                let ad = w[0].mul_f(j.axis[0]) + w[1].mul_f(j.axis[1]) + w[2].mul_f(j.axis[2]);
                let t = (S::from_f64(1.0) - c) * ad;
                [
                    c * w[0] - s * ax[0] + t.mul_f(j.axis[0]),
                    c * w[1] - s * ax[1] + t.mul_f(j.axis[1]),
                    c * w[2] - s * ax[2] + t.mul_f(j.axis[2]),
                ]
            }
        }
    }

    /// `(sin q_i, cos q_i)` for revolute joints (unused zeros for prismatic ones).
    fn sin_cos<S: Scalar>(&self, q: &[S]) -> Vec<(S, S)> {
        self.joints
            .iter()
            .zip(q)
            .map(|(j, &qi)| if j.revolute { qi.sin_cos() } else { (S::zero(), S::zero()) })
            .collect()
    }

    /// `sub[k][i] = s_i⁽ᵏ⁾` for `i ≤ k` (q_0 never enters).
    fn subspaces<S: Scalar>(&self, q: &[S], sc: &[(S, S)]) -> Vec<Vec<Mot<S>>> {
        let n = self.dof();
        let mut sub: Vec<Vec<Mot<S>>> = Vec::with_capacity(n);
        for k in 0..n {
            let mut row = Vec::with_capacity(k + 1);
            if k > 0 {
                for m in &sub[k - 1] {
                    row.push(self.transport(k, q[k], sc[k], m));
                }
            }
            row.push(self.subspace(k));
            sub.push(row);
        }
        sub
    }

    /// Base acceleration `(0, −g)` carried into every body frame: `a_k = ᵏX_0 (0, −g)`.
    fn gravity_accelerations<S: Scalar>(&self, q: &[S], sc: &[(S, S)]) -> Vec<Mot<S>> {
        let mut a = Mot { ang: [S::zero(); 3], lin: self.gravity.map(|g| S::from_f64(-g)) };
        (0..self.dof())
            .map(|k| {
                a = self.transport(k, q[k], sc[k], &a);
                a
            })
            .collect()
    }
}

/// The parameters entering linearly: per body `θ_k` (the payload folded into the last body)
/// and per joint the armature `a_i` (reflected rotor inertia: `M_ii += a_i`, `τ_i += a_i q̈_i`).
#[derive(Clone, Debug, PartialEq)]
pub struct Params<B> {
    /// `θ_k = [m, m cx, m cy, m cz, Ixx, Ixy, Ixz, Iyy, Iyz, Izz]`, body frame, about its origin.
    pub bodies: Vec<[B; P]>,
    /// Armature per joint.
    pub armature: Vec<B>,
}

impl Params<f64> {
    /// A model's own parameters (payload included in the last body) and its joints' armature.
    pub fn of_model(model: &Model) -> Params<f64> {
        Params {
            bodies: (0..model.dof()).map(|i| model.body(i).to_parameters()).collect(),
            armature: model.joints().iter().map(|j| j.dynamics.armature).collect(),
        }
    }
}

/// Lengths: every joint vector `n` entries, Θ `n` bodies and `n` armature entries.
fn check_lengths<S: Scalar>(
    chain: &Chain,
    vectors: &[(&'static str, &[S])],
    theta: Option<&Params<S::Base>>,
) -> Result<(), EnclosureError> {
    let n = chain.dof();
    for (what, v) in vectors {
        if v.len() != n {
            return Err(EnclosureError::Length { what, expected: n.to_string(), got: v.len() });
        }
    }
    if let Some(t) = theta {
        if t.bodies.len() != n {
            return Err(EnclosureError::Length { what: "theta bodies", expected: n.to_string(), got: t.bodies.len() });
        }
        if t.armature.len() != n {
            return Err(EnclosureError::Length { what: "armature", expected: n.to_string(), got: t.armature.len() });
        }
    }
    Ok(())
}

/// `M(q; Θ)` (row-major n×n, both triangles, armature on the diagonal).
pub fn mass_matrix<S: Scalar>(chain: &Chain, q: &[S], theta: &Params<S::Base>) -> Result<Vec<S>, EnclosureError> {
    check_lengths(chain, &[("q", q)], Some(theta))?;
    let n = chain.dof();
    let sc = chain.sin_cos(q);
    let sub = chain.subspaces(q, &sc);
    let mut m = vec![S::zero(); n * n];
    for k in 0..n {
        let th = &theta.bodies[k];
        for i in 0..=k {
            m[i * n + i] += dot_theta(&k_coeffs_sym(&sub[k][i]), th);
            for j in i + 1..=k {
                m[i * n + j] += dot_theta(&k_coeffs(&sub[k][i], &sub[k][j]), th);
            }
        }
    }
    for i in 0..n {
        m[i * n + i] += S::from_base(theta.armature[i]);
        for j in i + 1..n {
            m[j * n + i] = m[i * n + j];
        }
    }
    Ok(m)
}

/// `[C_0, …, C_{n−1}]` with `C_m = C(q, e_m)` (each row-major n×n), so that
/// `C(q, q̇) = Σ_m C_m q̇_m`, `∂M/∂q_m = C_m + C_mᵀ`.
pub fn christoffel<S: Scalar>(chain: &Chain, q: &[S], theta: &Params<S::Base>) -> Result<Vec<Vec<S>>, EnclosureError> {
    check_lengths(chain, &[("q", q)], Some(theta))?;
    let n = chain.dof();
    let sc = chain.sin_cos(q);
    let sub = chain.subspaces(q, &sc);
    let mut c = vec![vec![S::zero(); n * n]; n];
    // T(a, b, c) = K(s_a × s_b, s_c) for a < b (antisymmetric in a, b), per body frame k.
    let mut t: Vec<[S; P]> = vec![[S::zero(); P]; n * n * n];
    let idx = |a: usize, b: usize, c: usize| (a * n + b) * n + c;
    for k in 0..n {
        let s = &sub[k];
        let th = &theta.bodies[k];
        for a in 0..=k {
            for b in a + 1..=k {
                let x = s[a].cross(&s[b]);
                for (cc, sc) in s.iter().enumerate() {
                    t[idx(a, b, cc)] = k_coeffs(&x, sc);
                }
            }
        }
        let tt = |a: usize, b: usize, cc: usize, out: &mut [S; P], sign: f64| {
            if a == b {
                return;
            }
            let (x, neg) = if a < b { (&t[idx(a, b, cc)], false) } else { (&t[idx(b, a, cc)], true) };
            if (sign < 0.0) != neg {
                for p in 0..P {
                    out[p] -= x[p];
                }
            } else {
                for p in 0..P {
                    out[p] += x[p];
                }
            }
        };
        for i in 0..=k {
            for j in 0..=k {
                for m in 0..=j {
                    // K(s_i, s_m×s_j) − K(s_m×s_i, s_j) − K(s_j×s_i, s_m)
                    //   = T(m, j, i) − T(m, i, j) − T(j, i, m)
                    let mut kk = [S::zero(); P];
                    tt(m, j, i, &mut kk, 1.0);
                    tt(m, i, j, &mut kk, -1.0);
                    tt(j, i, m, &mut kk, -1.0);
                    let v = dot_theta(&kk, th).mul_f(0.5);
                    c[m][i * n + j] += v;
                    if m != j {
                        c[j][i * n + m] += v;
                    }
                }
            }
        }
    }
    Ok(c)
}

/// `C(q, q̇) = Σ_m C_m q̇_m`.
pub fn coriolis<S: Scalar>(
    chain: &Chain,
    q: &[S],
    qd: &[S],
    theta: &Params<S::Base>,
) -> Result<Vec<S>, EnclosureError> {
    check_lengths(chain, &[("q", q), ("qd", qd)], Some(theta))?;
    let n = chain.dof();
    let ck = christoffel(chain, q, theta)?;
    let mut c = vec![S::zero(); n * n];
    for (m, cm) in ck.iter().enumerate() {
        for (dst, src) in c.iter_mut().zip(cm) {
            *dst += *src * qd[m];
        }
    }
    Ok(c)
}

/// `G(q; Θ)`, each joint's row in its own frame (so that structure the chain's frames would
/// blur survives interval arithmetic: a joint whose axis is parallel to gravity gets an exact 0).
///
/// With `g⁽ⁱ⁾` the gravity vector in body i's coordinates, `ⁱp_k` body k's origin and `ⁱR_k` its
/// orientation seen from body i, `h_k = m_k c_k` (body k's frame):
/// revolute `G_i = Σ_{k ≥ i} (m_k ⁱp_k + ⁱR_k h_k)·w_i` with `w_i := a_i × g⁽ⁱ⁾` (the torque about
/// the axis of the subtree's weight, `−a_i·Σ (c_k − o_i) × m_k g`); prismatic
/// `G_i = −(a_i·g⁽ⁱ⁾) Σ_{k ≥ i} m_k`. In regressor form the coefficient of `m_k` is
/// `s_k := ⁱp_k·w_i` and that of `h_k` is `u_k := ᵏR_i w_i`, carried outward one joint at a
/// time: `u_{k+1} = ᵏ⁺¹R_k u_k`, `s_{k+1} = s_k + u_k·r_T,k+1 (+ (u_{k+1}·a_{k+1}) q_{k+1}`
/// for a prismatic joint k+1), `s_i = 0`, `u_i = w_i`: every coefficient is one vector turned
/// through the joints, never a product of two turned vectors. The rotational inertia has no
/// coefficient.
pub fn gravity<S: Scalar>(chain: &Chain, q: &[S], theta: &Params<S::Base>) -> Result<Vec<S>, EnclosureError> {
    check_lengths(chain, &[("q", q)], Some(theta))?;
    let n = chain.dof();
    let sc = chain.sin_cos(q);
    // g⁽ⁱ⁾: the gravity vector carried into every body's coordinates.
    let mut gv: V3<S> = chain.gravity.map(S::from_f64);
    let g_in: Vec<V3<S>> = (0..n)
        .map(|i| {
            gv = chain.rotate(i, sc[i], &gv);
            gv
        })
        .collect();
    let mut g = vec![S::zero(); n];
    for i in 0..n {
        let a = chain.joints[i].axis;
        if !chain.joints[i].revolute {
            let ag = -(g_in[i][0].mul_f(a[0]) + g_in[i][1].mul_f(a[1]) + g_in[i][2].mul_f(a[2]));
            for k in i..n {
                g[i] += ag.mul_base(theta.bodies[k][0]);
            }
            continue;
        }
        let mut u: V3<S> = cross_const(&a, &g_in[i]);
        let mut s = S::zero();
        for k in i..n {
            let th = &theta.bodies[k];
            g[i] += (s.mul_base(th[0]) + u[0].mul_base(th[1])) + (u[1].mul_base(th[2]) + u[2].mul_base(th[3]));
            if k + 1 < n {
                let jn = &chain.joints[k + 1];
                let r = jn.r_t;
                s += (u[0].mul_f(r[0]) + u[1].mul_f(r[1])) + u[2].mul_f(r[2]);
                u = chain.rotate(k + 1, sc[k + 1], &u);
                if !jn.revolute {
                    let ua = (u[0].mul_f(jn.axis[0]) + u[1].mul_f(jn.axis[1])) + u[2].mul_f(jn.axis[2]);
                    s += ua * q[k + 1];
                }
            }
        }
    }
    Ok(g)
}

/// Inverse dynamics `M(q) q̈ + C(q, q̇) q̇ + G(q)` (+ armature `a_i q̈_i`), gravity when
/// `with_gravity`.
pub fn inverse_dynamics<S: Scalar>(
    chain: &Chain,
    q: &[S],
    qd: &[S],
    qdd: &[S],
    theta: &Params<S::Base>,
    with_gravity: bool,
) -> Result<Vec<S>, EnclosureError> {
    check_lengths(chain, &[("q", q), ("qd", qd), ("qdd", qdd)], Some(theta))?;
    let n = chain.dof();
    let sc = chain.sin_cos(q);
    let sub = chain.subspaces(q, &sc);
    let mut v = Mot::zero();
    // Gravity is not the base's acceleration here (the classic `a_0 = −g`) but [`gravity`]'s
    // joint-frame form, added at the end: the same value, a tighter enclosure.
    let mut a = Mot::zero();
    let mut tau: Vec<S> = if with_gravity {
        let g = gravity(chain, q, theta)?;
        (0..n).map(|i| qdd[i].mul_base(theta.armature[i]) + g[i]).collect()
    } else {
        (0..n).map(|i| qdd[i].mul_base(theta.armature[i])).collect()
    };
    for k in 0..n {
        let s = chain.subspace::<S>(k);
        let vj = s.scale(qd[k]);
        v = chain.transport(k, q[k], sc[k], &v).add(&vj);
        a = chain.transport(k, q[k], sc[k], &a).add(&s.scale(qdd[k])).add(&v.cross(&vj));
        let th = &theta.bodies[k];
        for i in 0..=k {
            let si = &sub[k][i];
            let mut kk = k_coeffs(si, &a);
            let k2 = k_coeffs(&v.cross(si).neg(), &v);
            for p in 0..P {
                kk[p] += k2[p];
            }
            tau[i] += dot_theta(&kk, th);
        }
    }
    Ok(tau)
}

fn combine<S: Scalar>(sub_k: &[Mot<S>], u: &[S]) -> Mot<S> {
    let mut acc = Mot::zero();
    for (s, &ui) in sub_k.iter().zip(u) {
        acc = acc.add(&s.scale(ui));
    }
    acc
}

/// The Θ-gradient of `uᵀ M(q;Θ) w`: per body `K(U_k, W_k)` with `U_k = Σ_{i≤k} u_i s_i⁽ᵏ⁾`
/// (bilinearity of K), and per joint `u_i w_i` for the armature; O(n²).
pub fn mass_form_gradient<S: Scalar>(
    chain: &Chain,
    q: &[S],
    u: &[S],
    w: &[S],
) -> Result<(Vec<[S; P]>, Vec<S>), EnclosureError> {
    check_lengths::<S>(chain, &[("q", q), ("u", u), ("w", w)], None)?;
    let n = chain.dof();
    let sc = chain.sin_cos(q);
    let sub = chain.subspaces(q, &sc);
    let g = (0..n).map(|k| k_coeffs(&combine(&sub[k], u), &combine(&sub[k], w))).collect();
    Ok((g, (0..n).map(|i| u[i] * w[i]).collect()))
}

/// The Θ-gradient of `uᵀ G(q;Θ)`: per body `K(U_k, a_k)`.
pub fn gravity_form_gradient<S: Scalar>(chain: &Chain, q: &[S], u: &[S]) -> Result<Vec<[S; P]>, EnclosureError> {
    check_lengths::<S>(chain, &[("q", q), ("u", u)], None)?;
    let n = chain.dof();
    let sc = chain.sin_cos(q);
    let sub = chain.subspaces(q, &sc);
    let ag = chain.gravity_accelerations(q, &sc);
    Ok((0..n).map(|k| k_coeffs(&combine(&sub[k], u), &ag[k])).collect())
}
