//! The enclosures over boxes: the algorithms of [`crate::chain`] run in interval arithmetic
//! (values) and in `Dual<Interval, N>` arithmetic (q-Jacobians), with input checks.
//!
//! Every function returns, for every `q ∈ q_box` (and `q̇ ∈ qd_box`, `q̈ ∈ qdd_box`) and every
//! parameter vector in the [`ThetaBox`], an interval matrix/vector that contains the exact
//! value. A `ThetaBox` may be non-physical (the dynamics are linear in Θ), so
//! `mass_matrix(model, q, &theta.minus_point(&theta0))` encloses the mismatch
//! `M(q;Θ) − M(q;Θ0)` directly.

use crate::affine::Affine;
use crate::chain::{self, Chain, P, Params};
use crate::interval::Interval;
use crate::scalar::Dual;
use nalgebra::{DMatrix, DVector};
use rmc_dynamics::{Gravity, Model};

/// An interval matrix.
pub type IMatrix = DMatrix<Interval>;
/// An interval vector.
pub type IVector = DVector<Interval>;
/// The box of parameters: per body 10 standard-parameter intervals and per joint an armature
/// interval.
pub type ThetaBox = Params<Interval>;

/// What was wrong with the input.
#[derive(Clone, Debug, PartialEq)]
pub enum EnclosureError {
    /// A vector had the wrong length.
    Length {
        /// Which input.
        what: &'static str,
        /// Expected length(s).
        expected: String,
        /// Length given.
        got: usize,
    },
    /// An input was NaN, infinite, or had `lo > hi`.
    NotFinite {
        /// Which input.
        what: &'static str,
        /// Index of the first bad entry.
        index: usize,
    },
    /// A joint without position limits where a bounded box is needed.
    Unbounded {
        /// Joint index.
        joint: usize,
    },
}

impl core::fmt::Display for EnclosureError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            EnclosureError::Length { what, expected, got } => {
                write!(f, "{what}: expected {expected} entries, got {got}")
            }
            EnclosureError::NotFinite { what, index } => {
                write!(f, "{what}: entry {index} is not a finite interval")
            }
            EnclosureError::Unbounded { joint } => {
                write!(f, "joint {joint} is prismatic without position limits: no bounded configuration box")
            }
        }
    }
}

impl std::error::Error for EnclosureError {}

fn check(what: &'static str, v: &[Interval], n: usize) -> Result<(), EnclosureError> {
    if v.len() != n {
        return Err(EnclosureError::Length { what, expected: n.to_string(), got: v.len() });
    }
    match v.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(EnclosureError::NotFinite { what, index }),
        None => Ok(()),
    }
}

fn check_theta(model: &Model, theta: &ThetaBox) -> Result<(), EnclosureError> {
    let n = model.dof();
    if theta.bodies.len() != n {
        return Err(EnclosureError::Length { what: "theta bodies", expected: n.to_string(), got: theta.bodies.len() });
    }
    check("armature", &theta.armature, n)?;
    for (i, b) in theta.bodies.iter().enumerate() {
        if let Some(p) = b.iter().position(|x| !x.is_finite()) {
            return Err(EnclosureError::NotFinite { what: "theta", index: P * i + p });
        }
    }
    Ok(())
}

/// The lengths of a state `(q, q̇, q̈)` and of the Θ box.
fn check_state(
    model: &Model,
    q: &[Interval],
    qd: &[Interval],
    qdd: &[Interval],
    theta: &ThetaBox,
) -> Result<(), EnclosureError> {
    let n = model.dof();
    check("q", q, n)?;
    check("qd", qd, n)?;
    check("qdd", qdd, n)?;
    check_theta(model, theta)
}

impl ThetaBox {
    /// The box `[lo, hi]` in the layout of `rmc_dynamics::Model::parameters`: 10 per body, then
    /// optionally 10 for the payload in the last body's frame (added to the last body), then
    /// optionally one armature per joint — as `rmc_dynamics::ParameterBox::theta_interval` returns
    /// (`10(n+1) + n`). Without the armature entries the armature is zero.
    pub fn from_bounds(model: &Model, lo: &[f64], hi: &[f64]) -> Result<ThetaBox, EnclosureError> {
        let n = model.dof();
        let lens = [P * n, P * (n + 1), P * (n + 1) + n];
        if lo.len() != hi.len() || !lens.contains(&lo.len()) {
            return Err(EnclosureError::Length {
                what: "theta bounds",
                expected: format!("{}, {} or {} (lo and hi alike)", lens[0], lens[1], lens[2]),
                got: lo.len().max(hi.len()),
            });
        }
        let mut iv = Vec::with_capacity(lo.len());
        for (i, (&a, &b)) in lo.iter().zip(hi).enumerate() {
            match Interval::new(a, b) {
                Some(x) if x.is_finite() => iv.push(x),
                _ => return Err(EnclosureError::NotFinite { what: "theta bounds", index: i }),
            }
        }
        let mut bodies: Vec<[Interval; P]> = (0..n).map(|k| core::array::from_fn(|p| iv[P * k + p])).collect();
        if iv.len() >= P * (n + 1) {
            for p in 0..P {
                bodies[n - 1][p] += iv[P * n + p];
            }
        }
        let armature = if iv.len() == lens[2] { iv[P * (n + 1)..].to_vec() } else { vec![Interval::ZERO; n] };
        Ok(Params { bodies, armature })
    }
    /// The degenerate box of a parameter vector (same layouts as [`ThetaBox::from_bounds`]).
    pub fn from_point(model: &Model, theta: &[f64]) -> Result<ThetaBox, EnclosureError> {
        ThetaBox::from_bounds(model, theta, theta)
    }
    /// The model's own parameters (payload included) and armature.
    pub fn of_model(model: &Model) -> ThetaBox {
        let p = Params::<f64>::of_model(model);
        Params {
            bodies: p.bodies.iter().map(|b| b.map(Interval::point)).collect(),
            armature: p.armature.iter().map(|&a| Interval::point(a)).collect(),
        }
    }
    /// The same box with these armature intervals (one per joint).
    pub fn with_armature(mut self, armature: Vec<Interval>) -> Result<ThetaBox, EnclosureError> {
        check("armature", &armature, self.bodies.len())?;
        self.armature = armature;
        Ok(self)
    }
    /// `{Θ − Θ0 : Θ ∈ self}` for another box `Θ0` (every entry subtracted, outward rounded):
    /// the parametric-mismatch box.
    pub fn minus(&self, other: &ThetaBox) -> ThetaBox {
        Params {
            bodies: self.bodies.iter().zip(&other.bodies).map(|(a, b)| core::array::from_fn(|p| a[p] - b[p])).collect(),
            armature: self.armature.iter().zip(&other.armature).map(|(a, b)| *a - *b).collect(),
        }
    }
    /// The midpoint parameter vector (each entry `mid()`), as a degenerate box.
    pub fn midpoint(&self) -> ThetaBox {
        Params {
            bodies: self.bodies.iter().map(|b| b.map(|x| Interval::point(x.mid()))).collect(),
            armature: self.armature.iter().map(|x| Interval::point(x.mid())).collect(),
        }
    }
}

fn matrix(n: usize, v: Vec<Interval>) -> IMatrix {
    DMatrix::from_row_slice(n, n, &v)
}

/// Enclosure of `M(q; Θ)` over the box (n×n, symmetric; armature on the diagonal).
pub fn mass_matrix(model: &Model, q: &[Interval], theta: &ThetaBox) -> Result<IMatrix, EnclosureError> {
    let n = model.dof();
    check("q", q, n)?;
    check_theta(model, theta)?;
    Ok(matrix(n, chain::mass_matrix(&Chain::new(model), q, theta)?))
}

/// Enclosures of `C_k = C(q, e_k)`, `k = 0..n` (the Christoffel-consistent Coriolis matrix:
/// `C(q, v) = Σ_k C_k v_k`, `Ṁ = C + Cᵀ`, `∂M/∂q_k = C_k + C_kᵀ`).
pub fn christoffel(model: &Model, q: &[Interval], theta: &ThetaBox) -> Result<Vec<IMatrix>, EnclosureError> {
    let n = model.dof();
    check("q", q, n)?;
    check_theta(model, theta)?;
    Ok(chain::christoffel(&Chain::new(model), q, theta)?.into_iter().map(|c| matrix(n, c)).collect())
}

/// Enclosure of `C(q, q̇) = Σ_k C_k q̇_k`.
pub fn coriolis(model: &Model, q: &[Interval], qd: &[Interval], theta: &ThetaBox) -> Result<IMatrix, EnclosureError> {
    let n = model.dof();
    check("q", q, n)?;
    check("qd", qd, n)?;
    check_theta(model, theta)?;
    Ok(matrix(n, chain::coriolis(&Chain::new(model), q, qd, theta)?))
}

/// Enclosure of `G(q; Θ)`.
pub fn gravity(model: &Model, q: &[Interval], theta: &ThetaBox) -> Result<IVector, EnclosureError> {
    let n = model.dof();
    check("q", q, n)?;
    check_theta(model, theta)?;
    Ok(DVector::from_vec(chain::gravity(&Chain::new(model), q, theta)?))
}

/// Enclosure of the inverse dynamics `M q̈ + C(q, q̇) q̇ + G` (+ armature `a_i q̈_i`; gravity per
/// `gravity`).
pub fn inverse_dynamics(
    model: &Model,
    q: &[Interval],
    qd: &[Interval],
    qdd: &[Interval],
    theta: &ThetaBox,
    gravity: Gravity,
) -> Result<IVector, EnclosureError> {
    check_state(model, q, qd, qdd, theta)?;
    let tau = chain::inverse_dynamics(&Chain::new(model), q, qd, qdd, theta, gravity == Gravity::On)?;
    Ok(DVector::from_vec(tau))
}

/// Runs `$body` with `$d` bound to the smallest supported derivative count `≥ $n`.
macro_rules! with_duals {
    ($n:expr, $d:ident => $body:expr) => {
        match $n {
            0..=2 => {
                const $d: usize = 2;
                $body
            }
            3..=4 => {
                const $d: usize = 4;
                $body
            }
            5..=8 => {
                const $d: usize = 8;
                $body
            }
            _ => {
                const $d: usize = rmc_dynamics::MAX_JOINTS;
                $body
            }
        }
    };
}

fn seeded<const D: usize>(q: &[Interval]) -> Vec<Dual<Interval, D>> {
    q.iter().enumerate().map(|(i, &x)| Dual::variable(x, i)).collect()
}

fn constants<const D: usize>(q: &[Interval]) -> Vec<Dual<Interval, D>> {
    q.iter().map(|&x| Dual::constant(x)).collect()
}

fn jacobian_of<const D: usize>(n: usize, f: &[Dual<Interval, D>]) -> IMatrix {
    DMatrix::from_fn(f.len(), n, |i, k| f[i].d[k])
}

/// Enclosure of the Jacobian `∂τ/∂q` (n×n, `J[i][k] = ∂τ_i/∂q_k`) of the inverse dynamics over
/// the box: a Lipschitz matrix in q of `M q̈ + C(q, q̇) q̇ + G` for every `q̇, q̈` of their boxes.
pub fn inverse_dynamics_jacobian_q(
    model: &Model,
    q: &[Interval],
    qd: &[Interval],
    qdd: &[Interval],
    theta: &ThetaBox,
    gravity: Gravity,
) -> Result<IMatrix, EnclosureError> {
    let n = model.dof();
    check_state(model, q, qd, qdd, theta)?;
    let chain = Chain::new(model);
    Ok(with_duals!(n, D => {
        let tau = chain::inverse_dynamics(&chain, &seeded::<D>(q), &constants::<D>(qd), &constants::<D>(qdd), theta, gravity == Gravity::On)?;
        jacobian_of(n, &tau)
    }))
}

/// Enclosure of `∂τ/∂q̇` of the inverse dynamics over the box (`J[i][k] = ∂τ_i/∂q̇_k`).
pub fn inverse_dynamics_jacobian_qd(
    model: &Model,
    q: &[Interval],
    qd: &[Interval],
    qdd: &[Interval],
    theta: &ThetaBox,
    gravity: Gravity,
) -> Result<IMatrix, EnclosureError> {
    let n = model.dof();
    check_state(model, q, qd, qdd, theta)?;
    let chain = Chain::new(model);
    Ok(with_duals!(n, D => {
        let tau = chain::inverse_dynamics(&chain, &constants::<D>(q), &seeded::<D>(qd), &constants::<D>(qdd), theta, gravity == Gravity::On)?;
        jacobian_of(n, &tau)
    }))
}

/// Enclosure of `∂G/∂q` over the box (`J[i][k] = ∂G_i/∂q_k`).
pub fn gravity_jacobian_q(model: &Model, q: &[Interval], theta: &ThetaBox) -> Result<IMatrix, EnclosureError> {
    let (n, chain) = checked_chain(model, q, theta)?;
    Ok(with_duals!(n, D => jacobian_of(n, &chain::gravity(&chain, &seeded::<D>(q), theta)?)))
}

/// Enclosures of `∂M/∂q_k`, `k = 0..n`, over the box.
pub fn mass_matrix_jacobian_q(model: &Model, q: &[Interval], theta: &ThetaBox) -> Result<Vec<IMatrix>, EnclosureError> {
    let (n, chain) = checked_chain(model, q, theta)?;
    Ok(with_duals!(n, D => {
        let m = chain::mass_matrix(&chain, &seeded::<D>(q), theta)?;
        (0..n).map(|k| DMatrix::from_fn(n, n, |i, j| m[i * n + j].d[k])).collect()
    }))
}

/// Enclosures of `∂C_m/∂q_k` as `out[m][k]`, over the box (second derivatives of M).
pub fn christoffel_jacobian_q(
    model: &Model,
    q: &[Interval],
    theta: &ThetaBox,
) -> Result<Vec<Vec<IMatrix>>, EnclosureError> {
    let (n, chain) = checked_chain(model, q, theta)?;
    Ok(with_duals!(n, D => {
        let c = chain::christoffel(&chain, &seeded::<D>(q), theta)?;
        c.iter().map(|cm| (0..n).map(|k| DMatrix::from_fn(n, n, |i, j| cm[i * n + j].d[k])).collect()).collect()
    }))
}

/// The checks of a configuration box and a Θ box, and the chain: `(n, chain)`.
fn checked_chain(model: &Model, q: &[Interval], theta: &ThetaBox) -> Result<(usize, Chain), EnclosureError> {
    let n = model.dof();
    check("q", q, n)?;
    check_theta(model, theta)?;
    Ok((n, Chain::new(model)))
}

/// The mean-value (centred) form of M over the box, intersected with the natural one:
/// `M(Q) ⊆ M(q_c) + Σ_k ∂M/∂q_k(Q) (Q_k − q_c,k)` (mean-value theorem per entry, `q_c` the
/// midpoint). Its overestimation shrinks like the square of the box width, the natural form's
/// only like the width; it costs one dual evaluation.
pub fn mass_matrix_centered(model: &Model, q: &[Interval], theta: &ThetaBox) -> Result<IMatrix, EnclosureError> {
    let (n, chain) = checked_chain(model, q, theta)?;
    let qc: Vec<Interval> = q.iter().map(|x| Interval::point(x.mid())).collect();
    let dq: Vec<Interval> = q.iter().zip(&qc).map(|(x, c)| *x - *c).collect();
    let at_c = chain::mass_matrix(&chain, &qc, theta)?;
    Ok(with_duals!(n, D => {
        let m = chain::mass_matrix(&chain, &seeded::<D>(q), theta)?;
        DMatrix::from_fn(n, n, |i, j| {
            let e = &m[i * n + j];
            let mut mv = at_c[i * n + j];
            for k in 0..n {
                mv += e.d[k] * dq[k];
            }
            mv.intersect_or_self(e.v)
        })
    }))
}

/// The mean-value form of every `C_k` intersected with the natural one (see
/// [`mass_matrix_centered`]).
pub fn christoffel_centered(model: &Model, q: &[Interval], theta: &ThetaBox) -> Result<Vec<IMatrix>, EnclosureError> {
    let (n, chain) = checked_chain(model, q, theta)?;
    let qc: Vec<Interval> = q.iter().map(|x| Interval::point(x.mid())).collect();
    let dq: Vec<Interval> = q.iter().zip(&qc).map(|(x, c)| *x - *c).collect();
    let at_c = chain::christoffel(&chain, &qc, theta)?;
    Ok(with_duals!(n, D => {
        let c = chain::christoffel(&chain, &seeded::<D>(q), theta)?;
        c.iter().zip(&at_c).map(|(cm, cc)| DMatrix::from_fn(n, n, |i, j| {
            let e = &cm[i * n + j];
            let mut mv = cc[i * n + j];
            for k in 0..n {
                mv += e.d[k] * dq[k];
            }
            mv.intersect_or_self(e.v)
        })).collect()
    }))
}

/// The mean-value form of G intersected with the natural one (see [`mass_matrix_centered`]).
pub fn gravity_centered(model: &Model, q: &[Interval], theta: &ThetaBox) -> Result<IVector, EnclosureError> {
    let (n, chain) = checked_chain(model, q, theta)?;
    let qc: Vec<Interval> = q.iter().map(|x| Interval::point(x.mid())).collect();
    let dq: Vec<Interval> = q.iter().zip(&qc).map(|(x, c)| *x - *c).collect();
    let at_c = chain::gravity(&chain, &qc, theta)?;
    Ok(with_duals!(n, D => {
        let g = chain::gravity(&chain, &seeded::<D>(q), theta)?;
        DVector::from_fn(n, |i, _| {
            let mut mv = at_c[i];
            for k in 0..n {
                mv += g[i].d[k] * dq[k];
            }
            mv.intersect_or_self(g[i].v)
        })
    }))
}

fn affine_seeds<const D: usize>(q: &[Interval]) -> Vec<Affine<D>> {
    q.iter().enumerate().map(|(i, &x)| Affine::variable(x, i)).collect()
}

fn affine_constants<const D: usize>(q: &[Interval]) -> Vec<Affine<D>> {
    q.iter().map(|&x| Affine::from_interval(x)).collect()
}

/// The affine-arithmetic enclosure of M over the box ([`crate::affine`]: every joint
/// coordinate a noise symbol), intersected with the natural one. The interval and centred forms
/// lose the correlations of the chain's rotations: on the Panda's 0.1 rad tube the affine `M̄`
/// and `D_M` row sums are 1.0–1.6× smaller than the centred form's, `D_C` 1.7–2.1×
/// (DERIVATION.md §8), at less cost.
pub fn mass_matrix_affine(model: &Model, q: &[Interval], theta: &ThetaBox) -> Result<IMatrix, EnclosureError> {
    let (n, chain) = checked_chain(model, q, theta)?;
    let natural = chain::mass_matrix(&chain, q, theta)?;
    Ok(with_duals!(n, D => {
        let m = chain::mass_matrix(&chain, &affine_seeds::<D>(q), theta)?;
        DMatrix::from_fn(n, n, |i, j| m[i * n + j].to_interval().intersect_or_self(natural[i * n + j]))
    }))
}

/// The affine enclosures of every `C_k`, intersected with the natural ones (see
/// [`mass_matrix_affine`]).
pub fn christoffel_affine(model: &Model, q: &[Interval], theta: &ThetaBox) -> Result<Vec<IMatrix>, EnclosureError> {
    Ok(christoffel_affine_and_natural(model, q, theta)?.0)
}

/// [`christoffel_affine`] and the natural enclosures it was intersected with (those of
/// [`christoffel`]), from one evaluation of each: a caller that needs both (the natural
/// `C(q, q̇) = Σ_k q̇_k C_k` too) does not evaluate the natural recursion twice.
#[allow(clippy::type_complexity)]
pub fn christoffel_affine_and_natural(
    model: &Model,
    q: &[Interval],
    theta: &ThetaBox,
) -> Result<(Vec<IMatrix>, Vec<IMatrix>), EnclosureError> {
    let (n, chain) = checked_chain(model, q, theta)?;
    let natural = chain::christoffel(&chain, q, theta)?;
    let affine = with_duals!(n, D => {
        let c = chain::christoffel(&chain, &affine_seeds::<D>(q), theta)?;
        c.iter().zip(&natural).map(|(cm, nm)| DMatrix::from_fn(n, n, |i, j| {
            cm[i * n + j].to_interval().intersect_or_self(nm[i * n + j])
        })).collect::<Vec<IMatrix>>()
    });
    Ok((affine, natural.into_iter().map(|m| matrix(n, m)).collect()))
}

/// `C(q, q̇) = Σ_k q̇_k C_k` from enclosures of the `C_k` (as [`coriolis`] forms it from the
/// natural ones: the same operations in the same order, so the same enclosure).
pub fn coriolis_of(ck: &[IMatrix], qd: &[Interval]) -> IMatrix {
    let n = qd.len();
    debug_assert_eq!(ck.len(), n, "one C_k per joint velocity");
    let mut c = IMatrix::from_element(n, n, Interval::ZERO);
    for (cm, v) in ck.iter().zip(qd) {
        for (dst, src) in c.iter_mut().zip(cm.iter()) {
            *dst += *src * *v;
        }
    }
    c
}

/// The affine enclosure of G, intersected with the natural one (see [`mass_matrix_affine`]).
pub fn gravity_affine(model: &Model, q: &[Interval], theta: &ThetaBox) -> Result<IVector, EnclosureError> {
    let (n, chain) = checked_chain(model, q, theta)?;
    let natural = chain::gravity(&chain, q, theta)?;
    Ok(with_duals!(n, D => {
        let g = chain::gravity(&chain, &affine_seeds::<D>(q), theta)?;
        DVector::from_fn(n, |i, _| g[i].to_interval().intersect_or_self(natural[i]))
    }))
}

/// The affine enclosure of the inverse dynamics (q the noise symbols; q̇ and q̈ enter as
/// intervals), intersected with the natural one (see [`mass_matrix_affine`]).
pub fn inverse_dynamics_affine(
    model: &Model,
    q: &[Interval],
    qd: &[Interval],
    qdd: &[Interval],
    theta: &ThetaBox,
    gravity: Gravity,
) -> Result<IVector, EnclosureError> {
    check_state(model, q, qd, qdd, theta)?;
    let n = model.dof();
    let chain = Chain::new(model);
    let on = gravity == Gravity::On;
    let natural = chain::inverse_dynamics(&chain, q, qd, qdd, theta, on)?;
    Ok(with_duals!(n, D => {
        let tau = chain::inverse_dynamics(&chain, &affine_seeds::<D>(q), &affine_constants::<D>(qd), &affine_constants::<D>(qdd), theta, on)?;
        DVector::from_fn(n, |i, _| tau[i].to_interval().intersect_or_self(natural[i]))
    }))
}

/// Entrywise magnitude `|A|` (`max |a|` over each entry's interval).
pub fn mag(a: &IMatrix) -> DMatrix<f64> {
    a.map(|x| x.mag())
}

/// Entrywise magnitude of a vector.
pub fn mag_vector(v: &IVector) -> DVector<f64> {
    v.map(|x| x.mag())
}

/// Midpoint matrix.
pub fn midpoint(a: &IMatrix) -> DMatrix<f64> {
    a.map(|x| x.mid())
}

/// Radius matrix (upper bounds), so that `a ⊆ midpoint(a) ± radius(a)`.
pub fn radius(a: &IMatrix) -> DMatrix<f64> {
    a.map(|x| x.rad())
}

/// A point as a degenerate box.
pub fn point_box(x: &[f64]) -> Vec<Interval> {
    x.iter().map(|&v| Interval::point(v)).collect()
}

/// `[x − r, x + r]` per entry.
pub fn box_around(x: &[f64], r: &[f64]) -> Vec<Interval> {
    x.iter().zip(r).map(|(&c, &r)| Interval::centered(c, r)).collect()
}
