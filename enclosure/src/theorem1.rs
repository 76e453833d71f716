//! Theorem 1's global model quantities, rigorously, with the same definitions (and the same
//! split into a part over Ψ × configurations and a part along the trajectory) as today's
//! `rmc_control::certificate::model_bounds`:
//!
//! * `σmax = sup λmax(M(q;Θ))` over the configuration box and the Θ box (hull of Ψ);
//! * `σmin ≥ inf max(λmin(M(q;Θ)), λmin(M(q;Θ_floor)))`, where `M(q;Θ) ⪰ M(q;Θ_floor)` for every
//!   Θ ∈ Ψ (each body cut to its smallest rotational inertia, mass and first moment dropped,
//!   which removes only positive semi-definite terms; see [`theta_floor`]);
//! * `ρ11 = max(σmax − inf λmin(M0), sup λmax(M0) − σmin)` with M0 = M(q_d;Θ0) over the
//!   trajectory boxes (the eigenvalues of `M − M0` lie in that range);
//! * `ρ12 = sup Σ_k ‖C_k(q;Θ)‖₂` (configuration box × Θ box);
//! * `ρ13 = sup Σ_k ‖C_k(q_d;Θ0)‖₂` (trajectory boxes);
//! * `ρ14 = sup ‖G(q;Θ)‖ + sup ‖G(q_d;Θ0)‖` (triangle inequality, as today).
//!
//! Every supremum is a [`crate::bnb::maximize`] over interval enclosures (Θ enters exactly, see
//! [`crate::chain`]), so every returned value is a rigorous bound. Each search stops at the
//! relative tolerance or at its share of the time budget; `converged` says which. The sampled
//! values are attained: for σmax and ‖G‖ at the vertex of the Θ box that maximises the
//! linearised quantity at that configuration (greedy), for Σ‖C_k‖ at the best of Θ's midpoint
//! and eight fixed vertices — all points of the Θ box, the hull of Ψ the bounds range over; for
//! σmin at Θ0, a point of Ψ.

use crate::bnb::{BoundResult, SearchOptions, Split, maximize, minimize};
use crate::boxes::{EnclosureError, IMatrix, ThetaBox, christoffel, gravity, mass_matrix, mass_matrix_centered};
use crate::chain::{self, Chain, P, Params};
use crate::interval::Interval;
use crate::linalg::{spectral_norm_upper, symmetric_eigen_bounds, vector_norm_upper};
use nalgebra::DMatrix;
use rmc_dynamics::{JointKind, Model, ParameterBox};
use std::time::{Duration, Instant};

/// Boxes narrower than this (rad or m, every coordinate) get the centred form of M.
const CENTRED_BELOW: f64 = 0.25;

/// The desired trajectory over one time segment `[t_j, t_j + δ]`: boxes containing `q_d`,
/// `q̇_d`, `q̈_d` over the segment (Theorem 1 uses `q`).
#[derive(Clone, Debug, PartialEq)]
pub struct TrajectoryBox {
    /// `q_d([t_j, t_j + δ])`.
    pub q: Vec<Interval>,
    /// `q̇_d([t_j, t_j + δ])`.
    pub qd: Vec<Interval>,
    /// `q̈_d([t_j, t_j + δ])`.
    pub qdd: Vec<Interval>,
}

/// How long to search and how close to get.
#[derive(Clone, Debug)]
pub struct Theorem1Options {
    /// Relative tolerance of each supremum against its best sampled value.
    pub tol: f64,
    /// Total wall-clock budget, shared by the eight searches.
    pub time_budget: Duration,
    /// Evaluate boxes in parallel (rayon).
    pub parallel: bool,
    /// Print a progress line per search (stderr).
    pub progress: bool,
}

impl Default for Theorem1Options {
    fn default() -> Self {
        Theorem1Options { tol: 0.02, time_budget: Duration::from_secs(5), parallel: true, progress: false }
    }
}

/// One supremum (or infimum): the rigorous bound, the best sampled value, and the search.
#[derive(Clone, Debug, PartialEq)]
pub struct Quantity {
    /// Rigorous bound (upper for a supremum, lower for an infimum).
    pub bound: f64,
    /// Best value attained by a sample.
    pub best_sampled: f64,
    /// Reached the tolerance.
    pub converged: bool,
    /// Boxes evaluated.
    pub boxes: usize,
    /// Time spent.
    pub elapsed: Duration,
}

impl From<BoundResult> for Quantity {
    fn from(r: BoundResult) -> Quantity {
        Quantity {
            bound: r.upper,
            best_sampled: r.best_sampled,
            converged: r.converged,
            boxes: r.boxes,
            elapsed: r.elapsed,
        }
    }
}

/// The parts each ρ is assembled from.
#[derive(Clone, Debug, PartialEq)]
pub struct Parts {
    /// `sup λmax(M(q;Θ))` over configurations × Θ box.
    pub m_max: Quantity,
    /// `inf` of the λmin lower bound (with the floor) over configurations × Ψ.
    pub m_min: Quantity,
    /// `sup Σ_k ‖C_k(q;Θ)‖₂`.
    pub c_sum: Quantity,
    /// `sup ‖G(q;Θ)‖₂`.
    pub g_sup: Quantity,
    /// `sup λmax(M(q_d;Θ0))` over the trajectory boxes.
    pub m0_max: Quantity,
    /// `inf λmin(M(q_d;Θ0))` over the trajectory boxes.
    pub m0_min: Quantity,
    /// `sup Σ_k ‖C_k(q_d;Θ0)‖₂`.
    pub c0_sum: Quantity,
    /// `sup ‖G(q_d;Θ0)‖₂`.
    pub g0_sup: Quantity,
}

/// Theorem 1's model bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct Theorem1Bounds {
    /// ρ11 (kg·m²).
    pub rho11: f64,
    /// ρ12 (kg·m²).
    pub rho12: f64,
    /// ρ13 (kg·m²).
    pub rho13: f64,
    /// ρ14 (N·m).
    pub rho14: f64,
    /// Upper bound of σmax(M) (kg·m²).
    pub sigma_max: f64,
    /// Lower bound of σmin(M) (kg·m²); ≤ 0 means none was found.
    pub sigma_min: f64,
    /// Per value `[ρ11, ρ12, ρ13, ρ14, σmax, σmin]`: every part reached the tolerance.
    pub converged: [bool; 6],
    /// All six are rigorous bounds (always true: the values come from enclosures; a search that
    /// ran out of time is looser, not invalid).
    pub guaranteed: bool,
    /// The parts.
    pub parts: Parts,
    /// How they were obtained.
    pub method: String,
    /// Total time.
    pub elapsed: Duration,
}

/// The configuration box: each joint's position limits, `[−π, π]` for a revolute joint without
/// limits (M, C, G are 2π-periodic in it); an error for a prismatic joint without limits.
pub fn configuration_box(model: &Model) -> Result<Vec<Interval>, EnclosureError> {
    model
        .joints()
        .iter()
        .enumerate()
        .map(|(i, j)| match (j.limits.position, j.kind) {
            (Some((lo, hi)), _) => Interval::new(lo, hi).ok_or(EnclosureError::NotFinite { what: "limits", index: i }),
            (None, JointKind::Revolute) => {
                Ok(Interval::new(-std::f64::consts::PI, std::f64::consts::PI).unwrap_or_default())
            }
            (None, JointKind::Prismatic) => Err(EnclosureError::Unbounded { joint: i }),
        })
        .collect()
}

/// `Θ_floor` for Ψ: per body the rotational inertia `s_lo I_c` about the centre of mass
/// (smallest scale of Ψ), as a parameter vector with zero mass and first moment (a payload
/// only adds a positive semi-definite term, so it is left out); zero armature (pass
/// `armature_lo` to keep the armature's lower bounds). `M(q;Θ) ⪰ M(q;Θ_floor)` for every Θ ∈ Ψ,
/// because a body's spatial inertia is `diag(I_c, 0) + m [c×; 1][c×; 1]ᵀ` about its origin.
pub fn theta_floor(model: &Model, psi: &ParameterBox, armature_lo: Option<&[f64]>) -> ThetaBox {
    let n = model.dof();
    let bodies = (0..n)
        .map(|i| {
            let mut p = [Interval::ZERO; P];
            if let Some(b) = psi.bodies.get(i) {
                let ic = b.inertia_com * b.inertia_scale.0.max(0.0);
                let v = [ic[(0, 0)], ic[(0, 1)], ic[(0, 2)], ic[(1, 1)], ic[(1, 2)], ic[(2, 2)]];
                for (k, x) in v.iter().enumerate() {
                    p[4 + k] = Interval::point(*x);
                }
            }
            p
        })
        .collect();
    let armature =
        (0..n).map(|i| Interval::point(armature_lo.and_then(|a| a.get(i)).copied().unwrap_or(0.0).max(0.0))).collect();
    Params { bodies, armature }
}

fn f64_params(t: &ThetaBox, mut pick: impl FnMut(usize, usize, Interval) -> f64) -> Params<f64> {
    let mut bodies = Vec::with_capacity(t.bodies.len());
    for (k, b) in t.bodies.iter().enumerate() {
        let mut out = [0.0; P];
        for p in 0..P {
            out[p] = pick(k, p, b[p]);
        }
        bodies.push(out);
    }
    let mut armature = Vec::with_capacity(t.armature.len());
    for (i, a) in t.armature.iter().enumerate() {
        armature.push(pick(usize::MAX, i, *a));
    }
    Params { bodies, armature }
}

fn dmat(n: usize, v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(n, n, v)
}

/// The vertex of the Θ box maximising a linear functional with these gradients.
fn greedy_vertex(theta: &ThetaBox, grads: &[[f64; P]], arm: &[f64], sign: f64) -> Params<f64> {
    f64_params(theta, |k, p, x| {
        let g = if k == usize::MAX { arm[p] } else { grads[k][p] };
        if g * sign >= 0.0 { x.hi() } else { x.lo() }
    })
}

fn spectral(a: &DMatrix<f64>) -> f64 {
    a.clone().svd(false, false).singular_values.max()
}

/// Checks the inputs once through the public enclosures (errors, not panics, on bad input):
/// M over the configuration box with Θ, Θ0 and the floor, and over every trajectory box with Θ0.
fn validate(
    model: &Model,
    (theta, theta0, floor): (&ThetaBox, &ThetaBox, Option<&ThetaBox>),
    configuration: &[Interval],
    trajectory: &[TrajectoryBox],
) -> Result<(), EnclosureError> {
    mass_matrix(model, configuration, theta)?;
    mass_matrix(model, configuration, theta0)?;
    if let Some(f) = floor {
        mass_matrix(model, configuration, f)?;
    }
    if trajectory.is_empty() {
        return Err(EnclosureError::Length { what: "trajectory boxes", expected: "at least 1".into(), got: 0 });
    }
    for t in trajectory {
        mass_matrix(model, &t.q, theta0)?;
    }
    Ok(())
}

/// Eight fixed vertices of the Θ box (a deterministic pattern), for sampling `Σ‖C_k‖`.
fn fixed_vertices(theta: &ThetaBox) -> Vec<Params<f64>> {
    (0..8u64)
        .map(|v| {
            let mut state = 0x9e37_79b9_7f4a_7c15u64 ^ v.wrapping_mul(0xbf58_476d_1ce4_e5b9);
            f64_params(theta, |_, _, x| {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                if state >> 63 == 1 { x.hi() } else { x.lo() }
            })
        })
        .collect()
}

/// The time budget shared by the eight searches: each gets the time left divided by the
/// number of searches left.
struct Budget<'a> {
    start: Instant,
    opts: &'a Theorem1Options,
    remaining: u32,
}

impl Budget<'_> {
    /// Runs one search with its share of the budget (branch and bound with the sensitive split,
    /// `abs_tol = 10⁻⁹`, at most 5 000 000 boxes).
    fn run(&mut self, label: &str, f: impl FnOnce(&SearchOptions) -> BoundResult) -> Quantity {
        let left = self.opts.time_budget.saturating_sub(self.start.elapsed());
        let o = SearchOptions {
            tol: self.opts.tol,
            abs_tol: 1e-9,
            time_budget: left / self.remaining.max(1),
            max_boxes: 5_000_000,
            split: Split::Sensitive,
            parallel: self.opts.parallel,
            progress: self.opts.progress.then(|| format!("theorem 1, {label}")),
        };
        self.remaining = self.remaining.saturating_sub(1);
        f(&o).into()
    }
}

/// What the searches share: the model and its chain, the Θ boxes, and the points of them the
/// samples are taken at (Θ0's and Θ's midpoints, eight fixed vertices of Θ).
struct Searches<'a> {
    model: &'a Model,
    chain: Chain,
    n: usize,
    theta: &'a ThetaBox,
    theta0: &'a ThetaBox,
    floor: Option<&'a ThetaBox>,
    th0: Params<f64>,
    thc: Params<f64>,
    vertices: Vec<Params<f64>>,
}

impl Searches<'_> {
    /// `M(q;Θ)` at a point (f64). The inputs were validated, so an error cannot occur; it would
    /// give "no sample" (−∞ in a maximisation, +∞ in a minimisation), never a panic.
    fn m_pt(&self, q: &[f64], t: &Params<f64>) -> Option<DMatrix<f64>> {
        chain::mass_matrix(&self.chain, q, t).ok().map(|v| dmat(self.n, &v))
    }
    /// M over a box: the centred form (∩ natural) once the box is narrow, where its quadratic
    /// convergence pays for its cost (~4× the natural form); the natural form on wide boxes.
    fn m_enc(&self, b: &[Interval], t: &ThetaBox) -> IMatrix {
        let narrow = b.iter().all(|x| x.width() <= CENTRED_BELOW);
        let m = if narrow { mass_matrix_centered(self.model, b, t) } else { mass_matrix(self.model, b, t) };
        m.unwrap_or_default()
    }
    /// An upper bound of `Σ_k ‖C_k‖₂` over a box (rounded up; +∞ on error).
    fn c_enclosure(&self, b: &[Interval], t: &ThetaBox) -> f64 {
        match christoffel(self.model, b, t) {
            Ok(c) => c.iter().fold(0.0, |s, ck| (s + spectral_norm_upper(ck)).next_up()),
            Err(_) => f64::INFINITY,
        }
    }
    /// `Σ_k ‖C_k(q;Θ)‖₂` at a point.
    fn c_sample(&self, q: &[f64], t: &Params<f64>) -> f64 {
        chain::christoffel(&self.chain, q, t)
            .map_or(f64::NEG_INFINITY, |c| c.iter().map(|ck| spectral(&dmat(self.n, ck))).sum())
    }
    /// An upper bound of `‖G‖` over a box (+∞ on error).
    fn g_enclosure(&self, b: &[Interval], t: &ThetaBox) -> f64 {
        gravity(self.model, b, t).map_or(f64::INFINITY, |g| vector_norm_upper(&g))
    }
    /// `‖G(q;Θ)‖` at a point.
    fn g_norm(&self, q: &[f64], t: &Params<f64>) -> f64 {
        chain::gravity(&self.chain, q, t).map_or(f64::NEG_INFINITY, |g| g.iter().map(|x| x * x).sum::<f64>().sqrt())
    }
    /// `λmax M(q;Θ_v)` at the vertex `Θ_v` of the Θ box that maximises `vᵀM(q;Θ)v` for the top
    /// eigenvector `v` of `M(q;Θ_c)` (greedy on the gradient): an attained value.
    fn m_max_sample(&self, q: &[f64]) -> f64 {
        let Some(m) = self.m_pt(q, &self.thc) else { return f64::NEG_INFINITY };
        let e = m.symmetric_eigen();
        let (imax, _) = e.eigenvalues.argmax();
        let v: Vec<f64> = e.eigenvectors.column(imax).iter().copied().collect();
        let Ok((g, a)) = chain::mass_form_gradient(&self.chain, q, &v, &v) else { return f64::NEG_INFINITY };
        let th = greedy_vertex(self.theta, &g, &a, 1.0);
        self.m_pt(q, &th).map_or(f64::NEG_INFINITY, |m| m.symmetric_eigenvalues().max())
    }
    /// `max(‖G(q;Θ_v)‖, ‖G(q;Θ_c)‖)` with `Θ_v` the vertex maximising `G(q;Θ_c)ᵀG(q;Θ)`.
    fn g_sup_sample(&self, q: &[f64]) -> f64 {
        let Ok(g) = chain::gravity(&self.chain, q, &self.thc) else { return f64::NEG_INFINITY };
        let Ok(sub_grad) = chain::gravity_form_gradient(&self.chain, q, &g) else { return f64::NEG_INFINITY };
        let th = greedy_vertex(self.theta, &sub_grad, &vec![0.0; self.n], 1.0);
        self.g_norm(q, &th).max(self.g_norm(q, &self.thc))
    }
    /// Along the trajectory boxes with Θ0: `[sup λmax M0, inf λmin M0, sup Σ‖C0_k‖, sup ‖G0‖]`.
    fn along_trajectory(&self, budget: &mut Budget, traj: &[Vec<Interval>]) -> [Quantity; 4] {
        let (theta0, th0) = (self.theta0, &self.th0);
        let m0_max = budget.run("λmax M0", |o| {
            maximize(
                traj.to_vec(),
                |b| symmetric_eigen_bounds(&self.m_enc(b, theta0)).max_upper,
                |q| self.m_pt(q, th0).map_or(f64::NEG_INFINITY, |m| m.symmetric_eigenvalues().max()),
                o,
            )
        });
        let m0_min = budget.run("λmin M0", |o| {
            minimize(
                traj.to_vec(),
                |b| symmetric_eigen_bounds(&self.m_enc(b, theta0)).min_lower,
                |q| self.m_pt(q, th0).map_or(f64::INFINITY, |m| m.symmetric_eigenvalues().min()),
                o,
            )
        });
        let c0_sum = budget.run("Σ‖C0_k‖", |o| {
            maximize(traj.to_vec(), |b| self.c_enclosure(b, theta0), |q| self.c_sample(q, th0), o)
        });
        let g0_sup = budget
            .run("‖G0‖", |o| maximize(traj.to_vec(), |b| self.g_enclosure(b, theta0), |q| self.g_norm(q, th0), o));
        [m0_max, m0_min, c0_sum, g0_sup]
    }
    /// Over the configuration box and Θ: `[σmax, σmin, sup Σ‖C_k‖, sup ‖G‖]`, σmin with the floor
    /// (`max` of the two lower bounds) when there is one, sampled at Θ0.
    fn over_configuration(&self, budget: &mut Budget, configuration: &[Interval]) -> [Quantity; 4] {
        let (theta, floor) = (self.theta, self.floor);
        let config = vec![configuration.to_vec()];
        let m_max = budget.run("λmax M", |o| {
            maximize(
                config.clone(),
                |b| symmetric_eigen_bounds(&self.m_enc(b, theta)).max_upper,
                |q| self.m_max_sample(q),
                o,
            )
        });
        let m_min = budget.run("λmin M", |o| {
            minimize(
                config.clone(),
                |b| {
                    let a = symmetric_eigen_bounds(&self.m_enc(b, theta)).min_lower;
                    let f = floor.map_or(f64::NEG_INFINITY, |f| symmetric_eigen_bounds(&self.m_enc(b, f)).min_lower);
                    a.max(f)
                },
                |q| self.m_pt(q, &self.th0).map_or(f64::INFINITY, |m| m.symmetric_eigenvalues().min()),
                o,
            )
        });
        let c_sum = budget.run("Σ‖C_k‖", |o| {
            maximize(
                config.clone(),
                |b| self.c_enclosure(b, theta),
                |q| {
                    let points = self.vertices.iter().chain(std::iter::once(&self.thc));
                    points.map(|t| self.c_sample(q, t)).fold(f64::NEG_INFINITY, f64::max)
                },
                o,
            )
        });
        let g_sup = budget
            .run("‖G‖", |o| maximize(config.clone(), |b| self.g_enclosure(b, theta), |q| self.g_sup_sample(q), o));
        [m_max, m_min, c_sum, g_sup]
    }
}

/// Computes the bounds (see the module doc). `theta` is the Θ box (hull of Ψ, with the
/// armature box), `theta0` the nominal parameters (degenerate), `floor` the Θ_floor of
/// [`theta_floor`] (or `None`), `configuration` the box of q ([`configuration_box`]),
/// `trajectory` the desired trajectory's boxes (at least one). The eight suprema are searched
/// in turn, then `ρ11 = max(σmax − inf λmin M0, sup λmax M0 − σmin, 0)`, `ρ12 = sup Σ‖C_k‖`,
/// `ρ13 = sup Σ‖C0_k‖`, `ρ14 = sup‖G‖ + sup‖G0‖`, rounded up.
pub fn theorem1_bounds(
    model: &Model,
    theta: &ThetaBox,
    theta0: &ThetaBox,
    floor: Option<&ThetaBox>,
    configuration: &[Interval],
    trajectory: &[TrajectoryBox],
    opts: &Theorem1Options,
) -> Result<Theorem1Bounds, EnclosureError> {
    let start = Instant::now();
    let n = model.dof();
    let chain = Chain::new(model);
    validate(model, (theta, theta0, floor), configuration, trajectory)?;
    let th0 = f64_params(theta0, |_, _, x| x.mid());
    let thc = f64_params(theta, |_, _, x| x.mid());
    let vertices = fixed_vertices(theta);
    let s = Searches { model, chain, n, theta, theta0, floor, th0, thc, vertices };
    let mut budget = Budget { start, opts, remaining: 8 };
    let traj: Vec<Vec<Interval>> = trajectory.iter().map(|t| t.q.clone()).collect();
    let [m0_max, m0_min, c0_sum, g0_sup] = s.along_trajectory(&mut budget, &traj);
    let [m_max, m_min, c_sum, g_sup] = s.over_configuration(&mut budget, configuration);
    let parts = Parts { m_max, m_min, c_sum, g_sup, m0_max, m0_min, c0_sum, g0_sup };
    let up = |x: f64| x.next_up();
    let rho11 = up(parts.m_max.bound - parts.m0_min.bound).max(up(parts.m0_max.bound - parts.m_min.bound)).max(0.0);
    let converged = converged(&parts);
    let method = method(&parts, floor.is_some(), opts, converged);
    Ok(Theorem1Bounds {
        rho11,
        rho12: parts.c_sum.bound,
        rho13: parts.c0_sum.bound,
        rho14: up(parts.g_sup.bound + parts.g0_sup.bound),
        sigma_max: parts.m_max.bound,
        sigma_min: parts.m_min.bound,
        converged,
        guaranteed: true,
        parts,
        method,
        elapsed: start.elapsed(),
    })
}

/// Which of `[ρ11, ρ12, ρ13, ρ14, σmax, σmin]` converged (every search it is made of did).
fn converged(p: &Parts) -> [bool; 6] {
    [
        p.m_max.converged && p.m0_min.converged && p.m0_max.converged && p.m_min.converged,
        p.c_sum.converged,
        p.c0_sum.converged,
        p.g_sup.converged && p.g0_sup.converged,
        p.m_max.converged,
        p.m_min.converged,
    ]
}

/// How the bounds were obtained: the method, the tolerance, the budget, the boxes searched
/// and what converged.
fn method(p: &Parts, with_floor: bool, opts: &Theorem1Options, converged: [bool; 6]) -> String {
    format!(
        "guaranteed: interval enclosures (outward rounding) of M, C_k, G in regressor form over boxes of q and the Θ box{}, verified eigenvalue and spectral-norm bounds, branch and bound to a relative tolerance {} within {:.1} s ({} boxes); converged [ρ11, ρ12, ρ13, ρ14, σmax, σmin] = {:?}",
        if with_floor { " (σmin with the rotational-inertia floor of Ψ)" } else { "" },
        opts.tol,
        opts.time_budget.as_secs_f64(),
        [&p.m_max, &p.m_min, &p.c_sum, &p.g_sup, &p.m0_max, &p.m0_min, &p.c0_sum, &p.g0_sup]
            .iter()
            .map(|q| q.boxes)
            .sum::<usize>(),
        converged
    )
}
