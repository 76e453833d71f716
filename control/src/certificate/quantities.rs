//! The model quantities of the sampled-data tube certificate (DERIVATION.md §8), from interval
//! enclosures (crate `enclosure`): over every time segment of the trajectory, the tube box
//! `q_d([t_j, t_j + δ]) + [−r, r]` and the interval hull of Ψ in the standard parameters, with
//! outward rounding — so every `t`, every configuration of the tube and every plant of the box
//! is covered, not only samples. The suprema over the segments are taken entry by entry.
//!
//! Per segment: the parametric part `p_ID` (the inverse dynamics at `q_d` with the mismatch
//! box `Θ − Θ0`, linear in Θ, so exact in Θ), the Lipschitz matrix `L_ID` (the q-Jacobian of the
//! inverse dynamics over the tube; on merged segments, each valid for every box inside it),
//! `M` (centred form) and its bounds (`|M|`, `|M⁻¹|`, `λ_min`), the Christoffel `C_k`,
//! `C(q, q̇_d)`, `G`; along the trajectory the nominal `ID0`, `M0`, `C0`, and their
//! oscillations over any window of length `h` (widths of their enclosures over time boxes of
//! `2h`: both values of any pair `t, t'` with `|t − t'| ≤ h` lie in one such box).
use super::refine::{self, Cell, CellBoxes, RefineOptions, Refinement};
use super::tube::TubeQuantities;
use crate::trajectory::Trajectory;
use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;
use rmc_dynamics::{Gravity, Model};
use rmc_enclosure::{
    IMatrix, IVector, Interval, ThetaBox, christoffel, christoffel_affine_and_natural, coriolis, coriolis_of,
    gravity_affine, inverse_dynamics, inverse_dynamics_jacobian_q, mag, mag_vector, mass_matrix, mass_matrix_affine,
    mass_matrix_centered,
};
use std::time::Instant;

/// A physical lower bound of the mass matrix over Ψ: `M(q;Θ) ⪰ M(q;Θ_floor)` for every
/// physical Θ ∈ Ψ (DERIVATION.md §8). The interval hull of Ψ in the standard parameters treats
/// a body's mass, first moment and inertia as independent, so over it `M` is not even positive
/// definite; the floor keeps the structure. Per body, the kinetic energy of its point-mass part
/// is `½ m ‖v − c × ω‖²` with `c = c0 + δ`, and `‖a − b‖² ≥ (1 − 1/t)‖a‖² + (1 − t)‖b‖²`
/// (`t > 1`) gives `m ‖v − c×ω‖² ≥ m_lo (1 − 1/t) ‖v − c0×ω‖² − m_hi (t − 1) ‖δ‖² ‖ω‖²`; with
/// the rotational part `s_lo I_c ⪰ λ_min(s_lo I_c) I`, the body's spatial inertia is at least
/// a point mass `m_lo (1 − 1/t)` at `c0` plus the rotational inertia
/// `s_lo I_c − m_hi (t − 1) ‖δ‖²_max I` (positive semi-definite by the choice of `t`). The
/// payload adds a positive semi-definite term (left out unless its mass is bounded away from
/// 0); the armature its lower bound. Any `t > 1` gives a valid floor (it is chosen in floating
/// point); the floor's parameters for that `t` — the point mass, its first moment and the
/// inertia about the body origin `Ī = I_rot + m_pt [c0]×[c0]×ᵀ` — are evaluated in interval
/// arithmetic, so the returned Θ box contains the exact floor (DERIVATION.md §8).
pub fn physical_floor(model: &Model, psi: &rmc_dynamics::ParameterBox) -> Result<ThetaBox, QuantityError> {
    let n = model.dof();
    let c = Interval::point;
    let mut lo = vec![0.0; 10 * (n + 1) + n];
    let mut hi = lo.clone();
    for (i, b) in psi.bodies.iter().enumerate().take(n) {
        let s_lo = c(b.inertia_scale.0.max(0.0));
        let lam = (b.inertia_com * b.inertia_scale.0.max(0.0)).symmetric_eigenvalues().min().max(0.0);
        let d2f = 3.0 * b.com_half * b.com_half;
        // The largest t that keeps the rotational part ⪰ 0, capped (t = 20: 95 % of the mass).
        let t = if d2f * b.mass.1 > 0.0 { (1.0 + 0.9 * lam / (b.mass.1 * d2f)).min(20.0) } else { 20.0 };
        let t = c(t);
        let d2 = c(3.0) * c(b.com_half).sqr();
        let m_pt = c(b.mass.0) * (Interval::ONE - Interval::ONE / t);
        let shrink = c(b.mass.1) * (t - Interval::ONE) * d2;
        // I_rot = s_lo I_c − m_hi (t − 1) ‖δ‖²_max 1 about c0.
        let p = point_mass_parameters(m_pt, &b.com_center, |r, k| {
            s_lo * c(b.inertia_com[(r, k)]) - if r == k { shrink } else { Interval::ZERO }
        });
        for (k, v) in p.iter().enumerate() {
            lo[10 * i + k] = v.lo();
            hi[10 * i + k] = v.hi();
        }
    }
    for (i, j) in psi.joints.iter().enumerate().take(n) {
        lo[10 * (n + 1) + i] = j.armature.0.max(0.0);
        hi[10 * (n + 1) + i] = j.armature.0.max(0.0);
    }
    ThetaBox::from_bounds(model, &lo, &hi).map_err(qerr)
}

/// The weakest floor: massless links, the armature at its lower end (`M(q;Θ) ⪰ diag(a_lo)`, the
/// links' part being positive semi-definite), for when [`physical_floor`] cannot be formed.
pub fn armature_floor(model: &Model, psi: &rmc_dynamics::ParameterBox) -> Result<ThetaBox, QuantityError> {
    let n = model.dof();
    let mut lo = vec![0.0; 10 * (n + 1) + n];
    for (i, j) in psi.joints.iter().enumerate().take(n) {
        lo[10 * (n + 1) + i] = j.armature.0.max(0.0);
    }
    ThetaBox::from_bounds(model, &lo, &lo).map_err(qerr)
}

/// The ceiling's parameters of one rigid body whose mass lies in `mass`, centre of mass in
/// `c0 ± half` (each axis) and inertia about the centre of mass `scale_hi · ic` at most: a
/// point mass `m_hi (1 + τ)` at `c0` with the rotational inertia `s_hi I_c + m_hi (1 + 1/τ)
/// 3 half² 1` about it (DERIVATION.md §8 "The sandwich of M⁻¹"), as `(m, m c0, Ī)` about the
/// body origin, enclosed.
fn ceiling_body(
    mass_hi: f64,
    c0: &rmc_dynamics::Vec3,
    half: f64,
    ic: &rmc_dynamics::Mat3,
    scale_hi: f64,
) -> [Interval; 10] {
    let c = Interval::point;
    let norm_c0 = c0.norm();
    // τ balances the two shares (m τ ‖c0‖² against 3 m half²/τ); any τ > 0 is valid.
    let tau = if half > 0.0 { ((3.0f64).sqrt() * half / norm_c0.max(1e-3)).clamp(1e-3, 1.0) } else { 0.0 };
    let m_pt = c(mass_hi) * (Interval::ONE + c(tau));
    let grow = if half > 0.0 {
        c(mass_hi) * (Interval::ONE + Interval::ONE / c(tau)) * c(3.0) * c(half).sqr()
    } else {
        Interval::ZERO
    };
    point_mass_parameters(m_pt, c0, |r, k| {
        c(scale_hi.max(0.0)) * c(ic[(r, k)]) + if r == k { grow } else { Interval::ZERO }
    })
}

/// The ten inertial parameters `(m, m c0, Ī)` about the body origin of a point mass `m` at `c0`
/// with the rotational inertia `rot(r, k)` about `c0`: `Ī = I_rot + m (‖c0‖² 1 − c0 c0ᵀ)`
/// (parallel axes), in interval arithmetic.
fn point_mass_parameters(
    m: Interval,
    c0: &rmc_dynamics::Vec3,
    rot: impl Fn(usize, usize) -> Interval,
) -> [Interval; 10] {
    let c = Interval::point;
    let x = [c(c0.x), c(c0.y), c(c0.z)];
    let ibar = |r: usize, k: usize| {
        let cc = if r == k { x[(r + 1) % 3].sqr() + x[(r + 2) % 3].sqr() } else { -(x[r] * x[k]) };
        rot(r, k) + m * cc
    };
    [m, m * x[0], m * x[1], m * x[2], ibar(0, 0), ibar(0, 1), ibar(0, 2), ibar(1, 1), ibar(1, 2), ibar(2, 2)]
}

/// A physical upper bound of the mass matrix over Ψ: `M(q;Θ) ⪯ M(q;Θ_ceil)` for every physical
/// Θ ∈ Ψ (DERIVATION.md §8 "The sandwich of M⁻¹"), the counterpart of [`physical_floor`]. Per
/// body, with `c = c0 + δ`,
/// `‖v + ω×c‖² ≤ (1 + τ)‖v + ω×c0‖² + (1 + 1/τ)‖δ‖²‖ω‖²` (`τ > 0`), so its kinetic energy is at
/// most that of a point mass `m_hi (1 + τ)` at `c0` plus the rotational inertia `s_hi I_c +
/// m_hi (1 + 1/τ) ‖δ‖²_max 1`; the payload (a sphere, `I_c = ⅖ m r² 1`) likewise, expressed in the
/// tip body's frame; the armature its upper end. Every body's kinetic energy being at most its
/// ceiling's for every joint velocity, so is the sum's: `q̇ᵀM q̇ ≤ q̇ᵀM_ceil q̇`. The returned Θ box
/// contains the exact ceiling (interval arithmetic; the payload's transform, in floating point,
/// widened by `10⁻¹¹ (1 + ‖r‖)²` of its largest parameter, `r` the tip's offset).
pub fn physical_ceiling(model: &Model, psi: &rmc_dynamics::ParameterBox) -> Result<ThetaBox, QuantityError> {
    let n = model.dof();
    let mut lo = vec![0.0; 10 * (n + 1) + n];
    let mut hi = lo.clone();
    for (i, b) in psi.bodies.iter().enumerate().take(n) {
        let p = ceiling_body(b.mass.1, &b.com_center, b.com_half, &b.inertia_com, b.inertia_scale.1);
        for (k, v) in p.iter().enumerate() {
            lo[10 * i + k] = v.lo();
            hi[10 * i + k] = v.hi();
        }
    }
    if let Some(pl) = &psi.payload {
        let ic = rmc_dynamics::Mat3::identity() * (0.4 * pl.radius * pl.radius);
        let p = ceiling_body(pl.mass.1, &pl.com_center, pl.com_half, &ic, pl.mass.1);
        let mut tip = [0.0; 10];
        for (k, v) in p.iter().enumerate() {
            tip[k] = v.hi();
        }
        let inparent =
            rmc_dynamics::Inertia::from_parameters(&tip).expressed_in_parent(model.tip_transform()).to_parameters();
        // The transform is linear in the parameters with coefficients up to (1 + ‖r‖)² (the
        // parallel-axis terms of the tip offset r): the enclosure's width (taken at its upper
        // end) and the floating-point products and sums (a few ulps of the same magnitudes)
        // grow by at most that, which 10⁻¹² of it covers with a wide margin.
        let width = p.iter().fold(0.0f64, |m, v| m.max(v.width()));
        let big = tip.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let amp = (1.0 + model.tip_transform().trans.norm()).powi(2);
        let pad = (1e-12 * big + 16.0 * width) * 10.0 * amp + 1e-300;
        for (k, v) in inparent.iter().enumerate() {
            lo[10 * n + k] = v - pad;
            hi[10 * n + k] = v + pad;
        }
    }
    for (i, j) in psi.joints.iter().enumerate().take(n) {
        lo[10 * (n + 1) + i] = j.armature.1.max(0.0);
        hi[10 * (n + 1) + i] = j.armature.1.max(0.0);
    }
    ThetaBox::from_bounds(model, &lo, &hi).map_err(qerr)
}

/// What the quantities are computed for.
#[derive(Clone, Debug)]
pub struct TubeSetup<'a> {
    /// The model whose structure the plants share (the scenario's base model).
    pub model: &'a Model,
    /// The interval hull of Ψ in the standard parameters: `(lo, hi)` in the layout of
    /// `ParameterBox::theta_interval` (10 per body, 10 payload, one armature per joint).
    pub theta_hull: (Vec<f64>, Vec<f64>),
    /// The nominal model Θ0 (the controller's).
    pub nominal: &'a Model,
    /// [`physical_floor`] of Ψ.
    pub floor: ThetaBox,
    /// [`physical_ceiling`] of Ψ (`None` when it could not be formed: the bounds of `M⁻¹` that
    /// need it fall back to the floor's).
    pub ceiling: Option<ThetaBox>,
    /// The desired trajectory.
    pub traj: &'a Trajectory,
    /// The time span the suprema cover: one period of a periodic trajectory, the whole of a
    /// finite one (its rest after the end included), else the run's horizon (s).
    pub span: f64,
    /// Whether `span` is a period (windows wrap around it).
    pub periodic: bool,
    /// The hold `h` the oscillations are taken for (s).
    pub hold: f64,
    /// Tube half-widths `r_i` (rad or m).
    pub r: Vec<f64>,
    /// Print a progress line to stderr.
    pub progress: bool,
    /// The refinement's relative tolerance against the sampled supremum (DERIVATION.md §8).
    pub refine_tol: f64,
    /// The refinement's wall-time budget per quantity.
    pub refine_budget: std::time::Duration,
    /// The refinement's cell budget per quantity (the bound is reproducible where it ends the
    /// search before the wall-time budget).
    pub refine_cells: usize,
    /// `None`: guaranteed enclosures ([`guaranteed`]). `Some(k)`: an estimate from `k` sampled
    /// states per tube segment ([`sampled`]) — not a proof.
    pub estimate: Option<usize>,
    /// The oscillations over windows of `h` depend on the trajectory, the nominal model, the span
    /// and `h`, not on the tube: computed once and shared by the setup's clones (the design's
    /// tube rounds; `Default` for a new setup).
    pub oscillations: OscillationCache,
    /// Where [`compute`] keeps its results between processes (the daemon's on-disk cache), or
    /// `None`: always computed.
    pub store: Option<std::sync::Arc<dyn QuantityStore>>,
}

/// A place that keeps computed [`TubeQuantities`] between runs, keyed by [`store_key`] (the
/// daemon's on-disk cache, `rmcd::cache`). An entry is the result of [`compute`] for exactly the
/// inputs its key digests, so a hit returns what the computation would return (up to where a
/// wall-time budget ended a refinement: then the bound of that earlier run, as valid).
pub trait QuantityStore: Send + Sync + std::fmt::Debug {
    /// The quantities kept under `key`, if any (a damaged or foreign entry is a miss).
    fn load(&self, key: &str) -> Option<TubeQuantities>;
    /// Keeps `q` under `key` (best effort: a store that cannot write keeps nothing).
    fn save(&self, key: &str, q: &TubeQuantities);
}

/// A digest of the sources that compute the model quantities (this crate's, `rmc-enclosure`'s
/// and `rmc-dynamics`'s, at build time): part of every store key, so that no cache returns what
/// other code computed.
pub const SOURCE_DIGEST: &str = env!("RMC_QUANTITIES_SOURCE");

/// The version of what [`compute`] returns for given inputs: raise it whenever the quantities'
/// formulas change, so that no store returns a result of older formulas.
pub const QUANTITIES_VERSION: u32 = 1;

/// The key of [`compute`]'s result for `s` and `segment_s` in a [`QuantityStore`]: a 128-bit
/// FNV-1a digest (hex) of everything the result depends on — the model, Ψ's hull, the nominal
/// model, the floor and the ceiling, the trajectory, the span, the hold, the radii, the
/// refinement's tolerance and budgets, the kind (enclosure or estimate), the segment,
/// [`QUANTITIES_VERSION`] and [`SOURCE_DIGEST`] — each in its `Debug` form (an `f64` prints the
/// shortest decimal that reads back to the same bits, so distinct inputs give distinct text).
pub fn store_key(s: &TubeSetup, segment_s: f64) -> String {
    let text = format!(
        "tube-quantities v{QUANTITIES_VERSION} {} {} | {:?} | {:?} | {:?} | {:?} | {:?} | {:?} | {:?} {:?} {:?} | {:?} | {:?} {:?} {:?} | {:?} | {:?}",
        env!("CARGO_PKG_VERSION"),
        SOURCE_DIGEST,
        s.model,
        s.theta_hull,
        s.nominal,
        s.floor,
        s.ceiling,
        s.traj,
        s.span,
        s.periodic,
        s.hold,
        s.r,
        s.refine_tol,
        s.refine_budget,
        s.refine_cells,
        s.estimate,
        segment_s,
    );
    fnv128(text.as_bytes())
}

/// FNV-1a, 128 bits, as 32 hex digits.
pub fn fnv128(bytes: &[u8]) -> String {
    const PRIME: u128 = 0x0000_0000_0100_0000_0000_0000_0000_013B;
    let mut h: u128 = 0x6c62_272e_07bb_0142_62b8_2175_6295_c58d;
    for b in bytes {
        h ^= *b as u128;
        h = h.wrapping_mul(PRIME);
    }
    format!("{h:032x}")
}

/// A cache of [`oscillations`] shared by every [`TubeSetup`] of the process (the certificate's and
/// the design's, and their clones), keyed by what they depend on — the model, the nominal model
/// and the trajectory (compared by value), the span, periodicity and `h` — so a setup with another
/// `h` or trajectory recomputes them (one entry: the last computed).
#[derive(Clone, Debug)]
pub struct OscillationCache(std::sync::Arc<std::sync::Mutex<Option<OscillationEntry>>>);

impl Default for OscillationCache {
    fn default() -> Self {
        type Shared = std::sync::Arc<std::sync::Mutex<Option<OscillationEntry>>>;
        static SHARED: std::sync::OnceLock<Shared> = std::sync::OnceLock::new();
        Self(SHARED.get_or_init(Default::default).clone())
    }
}

#[derive(Clone, Debug)]
struct OscillationEntry {
    key: OscillationKey,
    osc: Oscillation,
    windows: usize,
}

/// What the oscillations depend on.
#[derive(Clone, Debug, PartialEq)]
struct OscillationKey {
    model: Model,
    nominal: Model,
    traj: Trajectory,
    span: f64,
    periodic: bool,
    hold: f64,
}

impl OscillationCache {
    fn key(s: &TubeSetup, span: f64) -> OscillationKey {
        OscillationKey {
            model: s.model.clone(),
            nominal: s.nominal.clone(),
            traj: s.traj.clone(),
            span,
            periodic: s.periodic,
            hold: s.hold,
        }
    }

    /// The cached oscillations and their window count, when they were computed for this setup.
    fn get(&self, s: &TubeSetup, span: f64) -> Option<(Oscillation, usize)> {
        let g = self.0.lock().ok()?;
        let e = g.as_ref()?;
        let k = &e.key;
        let same = k.span.to_bits() == span.to_bits()
            && k.hold.to_bits() == s.hold.to_bits()
            && k.periodic == s.periodic
            && k.traj == *s.traj
            && k.nominal == *s.nominal
            && k.model == *s.model;
        same.then(|| (e.osc.clone(), e.windows))
    }

    fn put(&self, s: &TubeSetup, span: f64, osc: &Oscillation, windows: usize) {
        if let Ok(mut g) = self.0.lock() {
            *g = Some(OscillationEntry { key: Self::key(s, span), osc: osc.clone(), windows });
        }
    }

    /// The progress ticks [`oscillations`] will give: none when they are cached for this setup.
    fn ticks(&self, s: &TubeSetup, span: f64) -> usize {
        if self.get(s, span).is_some() { 0 } else { (span / (2.0 * s.hold)).ceil() as usize }
    }
}

/// Why the quantities could not be computed.
#[derive(Debug, Clone, PartialEq)]
pub struct QuantityError(pub String);

impl std::fmt::Display for QuantityError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for QuantityError {}

fn qerr(e: impl std::fmt::Display) -> QuantityError {
    QuantityError(e.to_string())
}

/// Entrywise maximum, in place.
fn emax(acc: &mut DMatrix<f64>, m: &DMatrix<f64>) {
    for (a, b) in acc.iter_mut().zip(m.iter()) {
        *a = a.max(*b);
    }
}
fn vmax(acc: &mut [f64], v: &DVector<f64>) {
    for (a, b) in acc.iter_mut().zip(v.iter()) {
        *a = a.max(*b);
    }
}

/// Entrywise width of an interval matrix (an upper bound: rounded up).
/// Widen the signed ranges `(lo, hi)` by others, entry by entry.
fn widen(ld: &mut [(f64, f64)], by: impl IntoIterator<Item = (f64, f64)>) {
    for (x, y) in ld.iter_mut().zip(by) {
        *x = (x.0.min(y.0), x.1.max(y.1));
    }
}

fn width(a: &IMatrix) -> DMatrix<f64> {
    a.map(|x| x.width())
}
fn width_v(a: &IVector) -> DVector<f64> {
    a.map(|x| x.width())
}

/// The per-segment maxima, merged by entrywise max.
#[derive(Clone)]
struct Acc {
    p_id: Vec<f64>,
    d_m: DMatrix<f64>,
    d_c: DMatrix<f64>,
    b_c: DMatrix<f64>,
    c_k: Vec<DMatrix<f64>>,
    m_bar: DMatrix<f64>,
    m_inv: DMatrix<f64>,
    m_inv_psd: DMatrix<f64>,
    sigma_min: f64,
    g_bar: Vec<f64>,
    phi_bar: Vec<f64>,
    m0_bar: DMatrix<f64>,
    c0_bar: DMatrix<f64>,
}

impl Acc {
    fn new(n: usize) -> Acc {
        let z = || DMatrix::zeros(n, n);
        Acc {
            p_id: vec![0.0; n],
            d_m: z(),
            d_c: z(),
            b_c: z(),
            c_k: (0..n).map(|_| z()).collect(),
            m_bar: z(),
            m_inv: z(),
            m_inv_psd: z(),
            sigma_min: f64::INFINITY,
            g_bar: vec![0.0; n],
            phi_bar: vec![0.0; n],
            m0_bar: z(),
            c0_bar: z(),
        }
    }
    fn merge(mut self, o: Acc) -> Acc {
        for (a, b) in self.p_id.iter_mut().zip(&o.p_id) {
            *a = a.max(*b);
        }
        emax(&mut self.d_m, &o.d_m);
        emax(&mut self.d_c, &o.d_c);
        emax(&mut self.b_c, &o.b_c);
        for (a, b) in self.c_k.iter_mut().zip(&o.c_k) {
            emax(a, b);
        }
        emax(&mut self.m_bar, &o.m_bar);
        emax(&mut self.m_inv, &o.m_inv);
        emax(&mut self.m_inv_psd, &o.m_inv_psd);
        self.sigma_min = self.sigma_min.min(o.sigma_min);
        for (a, b) in self.g_bar.iter_mut().zip(&o.g_bar) {
            *a = a.max(*b);
        }
        for (a, b) in self.phi_bar.iter_mut().zip(&o.phi_bar) {
            *a = a.max(*b);
        }
        emax(&mut self.m0_bar, &o.m0_bar);
        emax(&mut self.c0_bar, &o.c0_bar);
        self
    }
}

/// The magnitudes of the physical floor's second derivatives over a box `B`:
/// `H_kl = sup_B |∂_k ∂_l M_floor|` (entrywise; `∂_l ∂_k M = ∂_l C_k + (∂_l C_k)ᵀ` from the
/// enclosure of the Christoffel matrices' q-Jacobian over the box), as `out[k][l]`.
pub fn floor_hessian(
    model: &Model,
    floor: &ThetaBox,
    tube: &[Interval],
) -> Result<Vec<Vec<DMatrix<f64>>>, QuantityError> {
    let dc = rmc_enclosure::christoffel_jacobian_q(model, tube, floor).map_err(qerr)?;
    Ok(dc.iter().map(|row| row.iter().map(|d| mag(&(d + d.transpose()))).collect()).collect())
}

/// The second-order Taylor term `S2 = ½ Σ_{k,l} H_kl ρ_k ρ_l` (entrywise) for half-widths `ρ`
/// around the expansion point, with `H` from [`floor_hessian`] on a box containing every point
/// between the expansion point and the box it is used for. Rounded upward (interval sums), so
/// `S2` bounds the exact sum.
pub fn floor_second_order(h: &[Vec<DMatrix<f64>>], rho: &[f64]) -> DMatrix<f64> {
    let n = rho.len();
    let half = Interval::point(0.5);
    DMatrix::from_fn(n, n, |i, j| {
        let mut acc = Interval::ZERO;
        for (k, row) in h.iter().enumerate() {
            for (l, hkl) in row.iter().enumerate() {
                acc += half * Interval::point(hkl[(i, j)]) * Interval::point(rho[k]) * Interval::point(rho[l]);
            }
        }
        acc.hi()
    })
}

/// A lower bound of the mass matrix over a tube box `B`, for every plant of Ψ: `M ⪰ M_floor ⪰
/// F_lo := M_floor(q_m) − s S⁻²` (DERIVATION.md §8). `M_floor` is a second-order Taylor model
/// around the box's midpoint `q_m`: `M_floor(q) = M_floor(q_m) + Σ_k A_k e_k + R2`,
/// `e = q − q_m`, `|e_k| ≤ ρ_k` (`ρ_k` the box's rounded-up radius), `A_k = C_k + C_kᵀ` at the
/// point, `|R2| ≤ S2` (only the second derivatives over the box, [`floor_second_order`]). With
/// the scaling `S = diag(x)`, `x_i ≈ M_floor(q_m)_ii^(−½)` (any positive floats: the argument
/// holds for every `S`, so a light joint is not judged by a heavy one's radius),
/// `s = s_1 + ‖S S2 S‖₂`, `s_1 = −min_e λ_min(Σ_k S A_k S e_k)`: `λ_min` of a matrix affine in
/// `e` is concave, so its minimum over the box is at a vertex — for up to [`VERTEX_JOINTS`]
/// joints all `2ⁿ` vertices are evaluated (verified eigenvalue bounds of interval matrices);
/// past that, Weyl's `‖Σ_k |S A_k S| ρ_k‖₂`. Then `S(Σ A_k e_k + R2)S ⪰ −s I`, i.e. `M_floor(q)
/// ⪰ M_floor(q_m) − s S⁻²`. Every step that is claimed as a bound is outward-rounded: `M_floor(q_m)`
/// and `A_k` are interval enclosures, `s` is rounded up, and `F_lo` is returned as the interval
/// matrix `[M_floor(q_m)] − s S⁻²` that contains the exact lower bound. Returns the bounds of
/// `M⁻¹` that `F_lo` and the armature give ([`InverseBound::of_floor_box`]), or `None` when
/// neither bounds `M` away from singular.
#[allow(clippy::type_complexity)]
pub fn floor_lower(
    model: &Model,
    floor: &ThetaBox,
    tube: &[Interval],
    hess: &[Vec<DMatrix<f64>>],
    armature_lo: &[f64],
) -> Result<Option<InverseBound>, QuantityError> {
    let n = model.dof();
    let qm: Vec<Interval> = tube.iter().map(|x| Interval::point(x.mid())).collect();
    // `x.rad()` is rounded up: the box lies inside `[mid − rad, mid + rad]`.
    let rho: Vec<f64> = tube.iter().map(|x| x.rad()).collect();
    let s2 = floor_second_order(hess, &rho);
    let m = mass_matrix(model, &qm, floor).map_err(qerr)?;
    let ck = christoffel(model, &qm, floor).map_err(qerr)?;
    let fc = rmc_enclosure::midpoint(&m);
    let x: Vec<f64> = (0..n).map(|i| 1.0 / fc[(i, i)].max(1e-300).sqrt()).collect();
    let xi = |i: usize| Interval::point(x[i]);
    // ‖S S2 S‖₂ (S2 ≥ 0, entries rounded up).
    let ss2s = DMatrix::from_fn(n, n, |i, j| (xi(i) * Interval::point(s2[(i, j)]) * xi(j)).hi());
    let rest = rmc_enclosure::nonneg_spectral_upper(&ss2s);
    // S ∂_k M S, as interval matrices.
    let ak: Vec<IMatrix> = ck
        .iter()
        .map(|c| {
            let a = c + c.transpose();
            IMatrix::from_fn(n, n, |i, j| a[(i, j)] * xi(i) * xi(j))
        })
        .collect();
    let s1 = if rho.iter().all(|r| *r == 0.0) {
        // A point: the affine part vanishes.
        0.0
    } else if n <= VERTEX_JOINTS {
        // λmin of the affine Σ_k e_k S A_k S is concave: its minimum over the box is at a vertex
        // (all 2ⁿ, one shared radius; `vertex_min_eigen_lower`).
        (-rmc_enclosure::vertex_min_eigen_lower(&ak, &rho)).max(0.0)
    } else {
        let r = DMatrix::from_fn(n, n, |i, j| {
            ak.iter()
                .enumerate()
                .fold(Interval::ZERO, |acc, (k, a)| acc + Interval::point(a[(i, j)].mag()) * Interval::point(rho[k]))
                .hi()
        });
        rmc_enclosure::nonneg_spectral_upper(&r)
    };
    let shift = Interval::point(s1) + Interval::point(rest);
    let flo =
        IMatrix::from_fn(
            n,
            n,
            |i, j| {
                if i == j { m[(i, i)] - Interval::point(shift.hi()) / xi(i).sqr() } else { m[(i, j)] }
            },
        );
    Ok(InverseBound::of_floor_box(&flo, armature_lo))
}

/// Bounds of `M⁻¹` from lower bounds of `M`: with `M ⪰ F` (the Taylor floor, any symmetric
/// matrix of the interval matrix `[F]`) and `M ⪰ A = diag(armature)` (the links' part is positive
/// semi-definite), `M ⪰ F_t = t F + t' A` for every `t, t' ≥ 0` with `t + t' ≤ 1` (`M ⪰ 0`), so
/// `M⁻¹ ⪯ F_t⁻¹` for each positive definite `F_t`. Each `(F_t⁻¹)_ii` bounds `(M⁻¹)_ii` (the
/// smallest is kept, `1/a_i` among them), one `F_t⁻¹` bound is kept as the matrix bound `𝒩` (the
/// one of least coupling relative to its diagonal), `λ_min(M) ≥ max_t λ_min(F_t)`.
#[derive(Clone, Debug)]
pub struct InverseBound {
    /// A lower bound of `λ_min(M)`.
    pub sigma_min: f64,
    /// `m̂_i ≥ (M⁻¹)_ii`.
    pub m_hat: Vec<f64>,
    /// `𝒩 ⪰ M⁻¹` (symmetric).
    pub n_psd: DMatrix<f64>,
}

impl InverseBound {
    /// From the Taylor floor `[F]` (an interval matrix holding a lower bound of `M`, possibly
    /// not positive definite) and the armature's lower bounds; `None` when no `F_t` is verified
    /// positive definite. Every bound comes from [`rmc_enclosure::inverse_loewner_upper`]; the diagonal is also
    /// tightened by [`rmc_enclosure::inverse_magnitude_upper`] (`(F⁻¹)_ii ≤ |F⁻¹|_ii`).
    pub fn of_floor_box(f: &IMatrix, armature_lo: &[f64]) -> Option<InverseBound> {
        let n = f.nrows();
        let arm = |i: usize| Interval::point(armature_lo.get(i).copied().unwrap_or(0.0).max(0.0));
        let mut cands: Vec<(DMatrix<f64>, f64, Vec<f64>)> = Vec::new();
        for t in [1.0, 0.9, 0.75, 0.5, 0.25, 0.1, 0.0] {
            // t' ≤ 1 − t exactly (rounded down), so t + t' ≤ 1.
            let t2 = (Interval::ONE - Interval::point(t)).lo().max(0.0);
            let ft = IMatrix::from_fn(n, n, |i, j| {
                let a = if i == j { arm(i).mul_f(t2) } else { Interval::ZERO };
                f[(i, j)].mul_f(t) + a
            });
            if let Some((sigma, upper)) = rmc_enclosure::inverse_loewner_upper(&ft) {
                let mag = rmc_enclosure::inverse_magnitude_upper(&ft);
                let diag: Vec<f64> =
                    (0..n).map(|i| mag.as_ref().map_or(upper[(i, i)], |y| y[(i, i)].min(upper[(i, i)]))).collect();
                cands.push((upper, sigma, diag));
            }
        }
        if cands.is_empty() {
            return None;
        }
        let m_hat: Vec<f64> =
            (0..n).map(|i| cands.iter().map(|(_, _, d)| d[i]).fold(f64::INFINITY, f64::min)).collect();
        let sigma_min = cands.iter().map(|(_, s, _)| *s).fold(f64::NEG_INFINITY, f64::max);
        // Least coupling: λmax of |F_t⁻¹| scaled by the kept diagonal (a choice, not a claim).
        let coupling = |c: &DMatrix<f64>| {
            let m = DMatrix::from_fn(n, n, |i, j| c[(i, j)].abs() / (m_hat[i] * m_hat[j]).sqrt());
            m.symmetric_eigenvalues().max()
        };
        let n_psd = cands
            .iter()
            .map(|(c, _, _)| (coupling(c), c))
            .min_by(|x, y| x.0.total_cmp(&y.0))
            .map(|(_, c)| c.clone())
            .expect("one candidate");
        Some(InverseBound { sigma_min, m_hat, n_psd })
    }
}

/// A bound of `|N|`, `N = M⁻¹`, from enclosures `[U] ∋ M_floor(q)⁻¹` and `[L] ∋ M_ceil(q)⁻¹` over a
/// box of `q` (DERIVATION.md §8 "The sandwich of M⁻¹"): `L(q) ⪯ N ⪯ U(q)` at the same `q`, so
/// `N_ii ≤ hi([U]_ii)`, and as the positive semi-definite `N − L` and `U − N` have their
/// off-diagonal entries bounded by the geometric mean of their diagonals, both at most
/// `g_i := hi([U]_ii) − lo([L]_ii)`: `|N_ij| ≤ min(|L|_ij, |U|_ij) + √(g_i g_j)`. Rounded up.
pub fn inverse_sandwich(u: &IMatrix, l: &IMatrix) -> DMatrix<f64> {
    let n = u.nrows();
    let gap: Vec<f64> =
        (0..n).map(|i| (Interval::point(u[(i, i)].hi()) - Interval::point(l[(i, i)].lo())).hi().max(0.0)).collect();
    DMatrix::from_fn(n, n, |i, j| {
        if i == j {
            u[(i, i)].hi().max(0.0)
        } else {
            let g = (Interval::point(gap[i]) * Interval::point(gap[j])).sqrt();
            (Interval::point(l[(i, j)].mag().min(u[(i, j)].mag())) + g).hi()
        }
    })
}

/// Tube segments per box the floor's second derivatives are enclosed on.
pub const FLOOR_MERGE: usize = 1;

/// Joints up to which [`floor_lower`] evaluates every vertex of the tube box (`2ⁿ` verified
/// eigenvalue bounds).
pub const VERTEX_JOINTS: usize = 10;

/// The quantities of one tube segment `[t0, t1]`; `hess` bounds the floor's second derivatives
/// on a box containing the segment's tube.
fn segment(
    s: &TubeSetup,
    hull: &ThetaBox,
    delta: &ThetaBox,
    th0: &ThetaBox,
    t0: f64,
    t1: f64,
    hess: &[Vec<DMatrix<f64>>],
) -> Result<Acc, QuantityError> {
    let [qd_box, v_box, a_box] = s.traj.enclose(t0, t1);
    let tube = tube_box(s, &qd_box);
    on_boxes(s, hull, delta, th0, [&qd_box, &v_box, &a_box], &tube, hess, (t0, t1))
}

/// The quantities of [`segment`] for given boxes: `(q_d, q̇_d, q̈_d)` over the segment and the
/// tube box `tube ⊇ q_d + [−r, r]` (point boxes for [`sampled`]); `span` names the time span in
/// errors.
#[allow(clippy::too_many_arguments)]
fn on_boxes(
    s: &TubeSetup,
    hull: &ThetaBox,
    delta: &ThetaBox,
    th0: &ThetaBox,
    [qd_box, v_box, a_box]: [&[Interval]; 3],
    tube: &[Interval],
    hess: &[Vec<DMatrix<f64>>],
    (t0, t1): (f64, f64),
) -> Result<Acc, QuantityError> {
    let model = s.model;
    let n = model.dof();
    let mut acc = Acc::new(n);
    // Parametric part at q_d: ID(q_d; Θ − Θ0), exact in Θ (linear).
    let p = inverse_dynamics(model, qd_box, v_box, a_box, delta, Gravity::On).map_err(qerr)?;
    acc.p_id = mag_vector(&p).iter().cloned().collect();
    // M over the tube and the hull of Ψ (affine form, the joint coordinates its noise symbols;
    // intersected with the natural one), entrywise: linear in Θ.
    let m = mass_matrix_affine(model, tube, hull).map_err(qerr)?;
    acc.m_bar = mag(&m);
    // The physical floor over the tube (a second-order Taylor model): see [`floor_lower`].
    let arm: Vec<f64> = (0..n).map(|i| s.theta_hull.0[10 * (n + 1) + i]).collect();
    let ib = floor_lower(s.model, &s.floor, tube, hess, &arm)?.ok_or_else(|| {
        QuantityError(format!(
            "the mass matrix's physical floor is not bounded away from singular on the tube at t ∈ [{t0:.3}, {t1:.3}] s (a tube too wide for the enclosure, or a body without rotational inertia or mass bound)"
        ))
    })?;
    acc.sigma_min = ib.sigma_min;
    // √(m̂_i m̂_j), rounded up.
    acc.m_inv =
        DMatrix::from_fn(n, n, |i, j| (Interval::point(ib.m_hat[i]) * Interval::point(ib.m_hat[j])).sqrt().hi());
    acc.m_inv_psd = ib.n_psd.abs();
    // The Loewner sandwich M_ceil(q)⁻¹ ⪯ M(q;Θ)⁻¹ ⪯ M_floor(q)⁻¹ with both inverses enclosed
    // over the tube box (DERIVATION.md §8 "The sandwich of M⁻¹"): a tighter |M⁻¹| where both
    // enclosures form (the box narrow enough to invert), the floor's bounds elsewhere.
    if let Some(ceil) = &s.ceiling {
        let u = rmc_enclosure::inverse_enclosure(&mass_matrix_affine(model, tube, &s.floor).map_err(qerr)?);
        let l = match &u {
            Some(_) => rmc_enclosure::inverse_enclosure(&mass_matrix_affine(model, tube, ceil).map_err(qerr)?),
            None => None,
        };
        if let (Some(u), Some(l)) = (u, l) {
            let m = acc.m_inv.zip_map(&inverse_sandwich(&u, &l), f64::min);
            // |N_ij| ≤ √(N_ii N_jj) with the (possibly lowered) diagonal, rounded up.
            acc.m_inv = DMatrix::from_fn(n, n, |i, j| {
                m[(i, j)].min((Interval::point(m[(i, i)]) * Interval::point(m[(j, j)])).sqrt().hi())
            });
        }
    }
    // The nominal along the trajectory.
    let m0 = mass_matrix(model, qd_box, th0).map_err(qerr)?;
    acc.m0_bar = mag(&m0);
    let c0 = coriolis(model, qd_box, v_box, th0).map_err(qerr)?;
    acc.c0_bar = mag(&c0);
    let phi = inverse_dynamics(model, qd_box, v_box, a_box, th0, Gravity::On).map_err(qerr)?;
    acc.phi_bar = mag_vector(&phi).iter().cloned().collect();
    // D_M = |M(q;Θ) − M0(q_d;Θ0)|: the direct difference of the enclosures, or the split
    // |M(q_d;Θ − Θ0)| + Σ_k |C_k + C_kᵀ| r_k (∂M/∂q_k = C_k + C_kᵀ), whichever is smaller.
    let direct = mag(&(&m - &m0));
    let pm = mag(&mass_matrix(model, qd_box, delta).map_err(qerr)?);
    // The Christoffel matrices over the tube in the affine form (intersected with the natural
    // one: never wider).
    let (ck, ck_natural) = christoffel_affine_and_natural(model, tube, hull).map_err(qerr)?;
    let mut split = pm;
    for (k, c) in ck.iter().enumerate() {
        let dk = mag(&(c + c.transpose()));
        split += dk * s.r[k];
        acc.c_k[k] = mag(c);
    }
    acc.d_m = direct.zip_map(&split, f64::min);
    // C(q, q̇_d; Θ) over the tube and its difference from C0(q_d, q̇_d; Θ0).
    // C(q, v) = Σ_k v_k C_k(q) (DERIVATION.md §1) from the affine C_k, intersected with the
    // natural enclosure of C over the tube.
    let natural = coriolis_of(&ck_natural, v_box);
    let c = IMatrix::from_fn(n, n, |i, j| {
        let sum = (0..n).fold(Interval::ZERO, |acc, k| acc + v_box[k] * ck[k][(i, j)]);
        sum.intersect_or_self(natural[(i, j)])
    });
    acc.b_c = mag(&c);
    acc.d_c = mag(&(&c - &c0));
    acc.g_bar = mag_vector(&gravity_affine(model, tube, hull).map_err(qerr)?).iter().cloned().collect();
    Ok(acc)
}

/// Widths of the enclosures of `ID0`, `M0` and `C0` over a time box.
type Oscillation = (DVector<f64>, DMatrix<f64>, DMatrix<f64>);

/// Oscillation of `ID0`, `M0`, `C0` over a time box `[t0, t1]` (widths of their enclosures).
fn oscillation(s: &TubeSetup, th0: &ThetaBox, t0: f64, t1: f64) -> Result<Oscillation, QuantityError> {
    let model = s.model;
    let [q, v, a] = s.traj.enclose(t0, t1);
    let phi = inverse_dynamics(model, &q, &v, &a, th0, Gravity::On).map_err(qerr)?;
    let m0 = mass_matrix_centered(model, &q, th0).map_err(qerr)?;
    let c0 = coriolis(model, &q, &v, th0).map_err(qerr)?;
    Ok((width_v(&phi), width(&m0), width(&c0)))
}

/// The interval hull of Ψ widened by a few ulps (its corners come from floating-point
/// products): `[lo − 4·10⁻¹⁶|lo| − 10⁻³⁰⁰, hi + 4·10⁻¹⁶|hi| + 10⁻³⁰⁰]`.
fn widened_hull(s: &TubeSetup) -> Result<ThetaBox, QuantityError> {
    let (lo, hi): (Vec<f64>, Vec<f64>) = s
        .theta_hull
        .0
        .iter()
        .zip(&s.theta_hull.1)
        .map(|(a, b)| (a - a.abs() * 4e-16 - 1e-300, b + b.abs() * 4e-16 + 1e-300))
        .unzip();
    ThetaBox::from_bounds(s.model, &lo, &hi).map_err(qerr)
}

/// The time segments of the tube: `segs` segments `[jδ, (j + 1)δ]` of `δ = segment_s`.
#[derive(Clone, Copy)]
struct Segments {
    segs: usize,
    segment_s: f64,
}

impl Segments {
    /// `[jδ, (j + 1)δ]`.
    fn at(&self, j: usize) -> (f64, f64) {
        (j as f64 * self.segment_s, (j + 1) as f64 * self.segment_s)
    }
    /// The span of the merged segments `m·j … m·j + m − 1` (the last one clipped).
    fn merged(&self, m: usize, j: usize) -> (f64, f64) {
        (self.at(m * j).0, self.at((m * j + m - 1).min(self.segs - 1)).1)
    }
}

/// The progress line on stderr: boxes done out of `total`, every 50 and at the end.
struct Progress {
    start: Instant,
    done: std::sync::atomic::AtomicUsize,
    total: usize,
    on: bool,
    /// An estimate ([`sampled`]): says "sampling", not "enclosing".
    sampled: bool,
}

impl Progress {
    /// Nothing done yet of `total` boxes, printing as `s` asks.
    fn new(s: &TubeSetup, start: Instant, total: usize) -> Progress {
        Progress {
            start,
            done: std::sync::atomic::AtomicUsize::new(0),
            total,
            on: s.progress,
            sampled: s.estimate.is_some(),
        }
    }
    /// One more box of kind `what` done.
    fn tick(&self, what: &str) {
        let d = self.done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
        if self.on && (d % 50 == 0 || d == self.total) && d <= self.total {
            eprint!(
                "\rcertificate: {} the tube ({what}) {d}/{total} boxes, {:.1} s   ",
                if self.sampled { "sampling" } else { "enclosing" },
                self.start.elapsed().as_secs_f64(),
                total = self.total
            );
        }
    }
}

/// The tube box `q_d([a, b]) + [−r, r]`.
fn tube_box(s: &TubeSetup, qd_box: &[Interval]) -> Vec<Interval> {
    qd_box.iter().zip(&s.r).map(|(x, r)| *x + Interval::symmetric(*r)).collect()
}

/// The floor's second derivatives ([`floor_hessian`]) on merged boxes of [`FLOOR_MERGE`]
/// segments, in parallel, one progress tick each.
fn floor_hessians(
    s: &TubeSetup,
    sg: Segments,
    progress: &Progress,
) -> Result<Vec<Vec<Vec<DMatrix<f64>>>>, QuantityError> {
    let fm = FLOOR_MERGE;
    (0..sg.segs.div_ceil(fm))
        .into_par_iter()
        .map(|j| {
            let (a, b) = sg.merged(fm, j);
            let [qd_box, _, _] = s.traj.enclose(a, b);
            let h = floor_hessian(s.model, &s.floor, &tube_box(s, &qd_box));
            progress.tick("floor");
            h
        })
        .collect()
}

/// `L_ID = sup |∂ID/∂q|` over the tube with `q̇_d`, `q̈_d` and the hull: the interval
/// q-Jacobian on merged segments of 5, each cell then refined by bisection ([`refine::sup`],
/// DERIVATION.md §8 "Refinement") until within `s.refine_tol` of the sampled supremum or the
/// budget ends; the entrywise maximum over the cells.
fn lipschitz(
    s: &TubeSetup,
    sg: Segments,
    hull: &ThetaBox,
    p: &Progress,
) -> Result<(Stiffness, Refinement), QuantityError> {
    let n = s.model.dof();
    let off: Vec<Interval> = s.r.iter().map(|r| Interval::symmetric(*r)).collect();
    let start: Vec<Cell> = (0..sg.segs.div_ceil(5))
        .map(|j| {
            let (a, b) = sg.merged(5, j);
            Cell { a, b, off: off.clone() }
        })
        .collect();
    // The natural interval form of the q-Jacobian, over a cell (the enclosure) and at its
    // centre (a point: the Jacobian itself). (A mean-value form with duals of duals was tighter
    // on 2 joints but cost minutes of release compile time.)
    // Past the n² magnitudes, carried along (not refined for themselves): `sup ∂ID_i/∂q_i` and
    // `sup(−∂ID_i/∂q_i)`, the signed range of each joint's own stiffness over the same cover.
    let jacobian = |b: &CellBoxes| -> Result<Vec<f64>, QuantityError> {
        let jac = inverse_dynamics_jacobian_q(s.model, &b[0], &b[1], &b[2], hull, Gravity::On).map_err(qerr)?;
        let mut v = mag(&jac).as_slice().to_vec();
        v.extend((0..n).map(|i| jac[(i, i)].hi()));
        v.extend((0..n).map(|i| -jac[(i, i)].lo()));
        Ok(v)
    };
    let upper = |b: &CellBoxes| {
        p.tick("Lipschitz");
        jacobian(b)
    };
    let o = RefineOptions {
        tol: s.refine_tol,
        budget: s.refine_budget,
        max_cells: s.refine_cells,
        rows: n,
        tracked: n * n,
    };
    let (v, info) = refine::sup(s.traj, start, upper, jacobian, o)?;
    let diag = (0..n).map(|i| (-v[n * n + n + i], v[n * n + i])).collect();
    Ok(((DMatrix::from_column_slice(n, n, &v[..n * n]), diag), info))
}

/// `ω_φ, ω_M, ω_C`: the oscillations over windows of h, as the entrywise maxima of the
/// [`oscillation`]s over the time boxes `[jh, jh + 2h]`, `j < ⌈span/h⌉`, in parallel.
fn oscillations(s: &TubeSetup, span: f64, th0: &ThetaBox, p: &Progress) -> Result<(Oscillation, usize), QuantityError> {
    if let Some(r) = s.oscillations.get(s, span) {
        return Ok(r);
    }
    let r = oscillations_of(s, span, th0, p)?;
    s.oscillations.put(s, span, &r.0, r.1);
    Ok(r)
}

fn oscillations_of(
    s: &TubeSetup,
    span: f64,
    th0: &ThetaBox,
    p: &Progress,
) -> Result<(Oscillation, usize), QuantityError> {
    let n = s.model.dof();
    let osc_n = (span / s.hold).ceil().max(1.0) as usize;
    let osc = (0..osc_n)
        .into_par_iter()
        .map(|j| {
            let t0 = j as f64 * s.hold;
            let r = oscillation(s, th0, t0, t0 + 2.0 * s.hold);
            if j % 2 == 0 {
                p.tick("oscillation");
            }
            r
        })
        .try_reduce(
            || (DVector::zeros(n), DMatrix::zeros(n, n), DMatrix::zeros(n, n)),
            |(mut p, mut m, mut c), (p2, m2, c2)| {
                for (x, y) in p.iter_mut().zip(p2.iter()) {
                    *x = x.max(*y);
                }
                emax(&mut m, &m2);
                emax(&mut c, &c2);
                Ok((p, m, c))
            },
        )?;
    Ok((osc, osc_n))
}

/// What [`guaranteed`] and [`sampled`] share: the widened hull of Ψ, Θ0, the mismatch box
/// `Θ − Θ0`, the span covered and its segments.
struct Common {
    hull: ThetaBox,
    th0: ThetaBox,
    delta: ThetaBox,
    span: f64,
    sg: Segments,
}

/// [`Common`] of a setup, after checking the tube radii.
fn common(s: &TubeSetup, segment_s: f64) -> Result<Common, QuantityError> {
    let n = s.model.dof();
    if s.r.len() != n || s.r.iter().any(|r| !(*r > 0.0 && r.is_finite())) {
        return Err(QuantityError(format!("tube radii: {n} positive numbers, got {:?}", s.r)));
    }
    let hull = widened_hull(s)?;
    let th0 = ThetaBox::of_model(s.nominal);
    let delta = hull.minus(&th0);
    let span = s.span.max(segment_s);
    // A finite trajectory: one more segment past its end, where it rests at its last point.
    let segs = (span / segment_s).ceil().max(1.0) as usize + usize::from(!s.periodic);
    Ok(Common { hull, th0, delta, span, sg: Segments { segs, segment_s } })
}

/// Computes the quantities (DERIVATION.md §8), guaranteed: interval enclosures throughout.
/// Segments of `segment_s` seconds (tube terms, [`segment`], merged by [`FLOOR_MERGE`] for the
/// floor's second derivatives), merged segments of 5 for the Lipschitz matrix ([`lipschitz`]),
/// windows of `2h` every `h` for the oscillations ([`oscillations`]); the suprema over them
/// entry by entry, and the trajectory's extrema.
pub fn guaranteed(s: &TubeSetup, segment_s: f64) -> Result<TubeQuantities, QuantityError> {
    let start = Instant::now();
    let n = s.model.dof();
    let Common { hull, th0, delta, span, sg } = common(s, segment_s)?;
    let segs = sg.segs;
    let total = segs.div_ceil(FLOOR_MERGE) + segs + segs.div_ceil(5) + s.oscillations.ticks(s, span);
    let progress = Progress::new(s, start, total);
    let hess = floor_hessians(s, sg, &progress)?;
    let acc = (0..segs)
        .into_par_iter()
        .map(|j| {
            let (a, b) = sg.at(j);
            let r = segment(s, &hull, &delta, &th0, a, b, &hess[j / FLOOR_MERGE]);
            progress.tick("model");
            r
        })
        .try_reduce(|| Acc::new(n), |a, b| Ok(a.merge(b)))?;
    let (l_id, l_id_refine) = lipschitz(s, sg, &hull, &progress)?;
    let ((omega_phi, omega_m, omega_c), osc_n) = oscillations(s, span, &th0, &progress)?;
    if s.progress {
        eprintln!();
    }
    let method = format!(
        "guaranteed: interval enclosures (outward rounding) over {segs} tube boxes of {:.0} ms × the hull of Ψ, the Lipschitz matrix on {} cells refined by bisection ({}), {osc_n} windows of 2h for the oscillations; {:.2} s",
        segment_s * 1e3,
        l_id_refine.cells,
        l_id_refine.describe(s.refine_tol),
        start.elapsed().as_secs_f64()
    );
    let mut q = finish(s, acc, l_id, (omega_phi, omega_m, omega_c), method);
    q.refined = vec![("l_id", l_id_refine)];
    Ok(q)
}

/// `L_ID` and the signed range of its diagonal `(lo_i, hi_i)`.
type Stiffness = (DMatrix<f64>, Vec<(f64, f64)>);

/// The quantities from their parts, with the trajectory's extrema; `guaranteed` as
/// [`TubeSetup::estimate`] says.
fn finish(s: &TubeSetup, acc: Acc, l_id: Stiffness, osc: Oscillation, method: String) -> TubeQuantities {
    let (l_id, l_id_diag) = l_id;
    let n = s.model.dof();
    let (omega_phi, omega_m, omega_c) = osc;
    let ext = s.traj.joint_extrema();
    let mut omega_phi_v = vec![0.0; n];
    vmax(&mut omega_phi_v, &omega_phi);
    TubeQuantities {
        n,
        r: s.r.clone(),
        p_id: acc.p_id,
        l_id,
        l_id_diag,
        d_m: acc.d_m,
        d_c: acc.d_c,
        b_c: acc.b_c,
        c_k: acc.c_k,
        m_bar: acc.m_bar,
        m_inv: acc.m_inv,
        m_inv_psd: acc.m_inv_psd,
        sigma_min: acc.sigma_min,
        g_bar: acc.g_bar,
        phi_bar: acc.phi_bar,
        m0_bar: acc.m0_bar,
        c0_bar: acc.c0_bar,
        omega_phi: omega_phi_v,
        omega_m,
        omega_c,
        qd_bar: ext.iter().map(|e| e[1]).collect(),
        qdd_bar: ext.iter().map(|e| e[2]).collect(),
        q_range: ext.iter().map(|e| (e[3], e[4])).collect(),
        h: s.hold,
        guaranteed: s.estimate.is_none(),
        method,
        refined: Vec::new(),
    }
}

/// The quantities as [`TubeSetup::estimate`] asks: [`guaranteed`] or [`sampled`].
pub fn compute(s: &TubeSetup, segment_s: f64) -> Result<TubeQuantities, QuantityError> {
    let key = s.store.as_ref().map(|_| store_key(s, segment_s));
    if let (Some(st), Some(k)) = (&s.store, &key) {
        // An entry must be for this setup's joints, radii, hold and kind (the key says so; this
        // checks it once more, bit for bit).
        let fits = |q: &TubeQuantities| {
            let same =
                |a: &[f64], b: &[f64]| a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.to_bits() == y.to_bits());
            q.n == s.model.dof()
                && same(&q.r, &s.r)
                && q.h.to_bits() == s.hold.to_bits()
                && q.guaranteed == s.estimate.is_none()
        };
        if let Some(q) = st.load(k).filter(fits) {
            if s.progress {
                eprint!(
                    "\rcertificate: the tube's quantities ({:.4} rad) from the cache, not recomputed   ",
                    q.r.iter().cloned().fold(0.0, f64::max)
                );
            }
            return Ok(q);
        }
    }
    let q = match s.estimate {
        None => guaranteed(s, segment_s),
        Some(k) => sampled(s, segment_s, k),
    }?;
    if let (Some(st), Some(k)) = (&s.store, &key) {
        st.save(k, &q);
    }
    Ok(q)
}

/// SplitMix64: the sampler's deterministic stream (no dependency for a few random numbers).
fn splitmix(x: &mut u64) -> f64 {
    *x = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *x;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
}

/// An **estimate, not a proof**: the quantities of [`guaranteed`] with every supremum over the
/// tube replaced by the largest value at `k` sampled states per tube segment (the segment's
/// start on `q_d`, then random times with offsets at random corners of `[−r, r]` and, every
/// other one, uniform inside it; deterministic). At a state the quantities are still exact over
/// the hull of Ψ (they are linear in Θ), so the estimate is what enclosures that lost nothing
/// to the dependency problem in `q` would give at best: the gap between it and the guaranteed
/// certificate is the enclosures' cost, and an estimate that fails says tighter enclosures
/// cannot help. The oscillations over windows of `h` (along `q_d` only) and the extrema stay as
/// in [`guaranteed`].
pub fn sampled(s: &TubeSetup, segment_s: f64, k: usize) -> Result<TubeQuantities, QuantityError> {
    let start = Instant::now();
    let n = s.model.dof();
    let Common { hull, th0, delta, span, sg } = common(s, segment_s)?;
    let segs = sg.segs;
    let k = k.max(1);
    let total = segs + s.oscillations.ticks(s, span);
    let progress = Progress::new(s, start, total);
    let zero_hess = vec![vec![DMatrix::zeros(n, n); n]; n];
    let pt = |v: &rmc_dynamics::JointVector| -> Vec<Interval> { (0..n).map(|i| Interval::point(v[i])).collect() };
    let (acc, l_id, l_diag) = (0..segs)
        .into_par_iter()
        .map(|j| {
            let (a, b) = sg.at(j);
            let mut rng = 0x5A3D_0000_0000_0000u64 ^ (j as u64).wrapping_mul(0x2545_F491_4F6C_DD1D);
            let mut acc = Acc::new(n);
            let mut l = DMatrix::zeros(n, n);
            let mut ld = vec![(f64::INFINITY, f64::NEG_INFINITY); n];
            for i in 0..k {
                let t = if i == 0 { a } else { a + (b - a) * splitmix(&mut rng) };
                let d = s.traj.sample(t);
                let off: Vec<f64> = (0..n)
                    .map(|m| {
                        let u = splitmix(&mut rng);
                        match i {
                            0 => 0.0,
                            _ if i % 2 == 1 => s.r[m] * if u < 0.5 { -1.0 } else { 1.0 },
                            _ => s.r[m] * (2.0 * u - 1.0),
                        }
                    })
                    .collect();
                let (qd, v, acc_d) = (pt(&d.q), pt(&d.qd), pt(&d.qdd));
                let q: Vec<Interval> = (0..n).map(|m| Interval::point(d.q[m] + off[m])).collect();
                acc = acc.merge(on_boxes(s, &hull, &delta, &th0, [&qd, &v, &acc_d], &q, &zero_hess, (t, t))?);
                let jac = inverse_dynamics_jacobian_q(s.model, &q, &v, &acc_d, &hull, Gravity::On).map_err(qerr)?;
                emax(&mut l, &mag(&jac));
                widen(&mut ld, (0..n).map(|i| (jac[(i, i)].lo(), jac[(i, i)].hi())));
            }
            progress.tick("sampled model");
            Ok((acc, l, ld))
        })
        .try_reduce(
            || (Acc::new(n), DMatrix::zeros(n, n), vec![(f64::INFINITY, f64::NEG_INFINITY); n]),
            |(a, mut l, mut ld), (b, l2, ld2)| {
                emax(&mut l, &l2);
                widen(&mut ld, ld2);
                Ok((a.merge(b), l, ld))
            },
        )?;
    let (osc, osc_n) = oscillations(s, span, &th0, &progress)?;
    if s.progress {
        eprintln!();
    }
    let method = format!(
        "ESTIMATE, not a proof: the largest values at {} sampled states ({k} per tube segment of {:.0} ms: random times, corners and interior points of the tube), each exact over the hull of Ψ; {osc_n} windows of 2h for the oscillations (enclosures); {:.2} s",
        segs * k,
        segment_s * 1e3,
        start.elapsed().as_secs_f64()
    );
    Ok(finish(s, acc, (l_id, l_diag), osc, method))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn point(f: &DMatrix<f64>) -> IMatrix {
        f.map(Interval::point)
    }

    #[test]
    fn the_floor_blend_bounds_the_inverse_with_armature() {
        // [F] not positive definite (a singular link part), armature 0.1: only the blends with
        // the armature are; m̂ is at most 1/a and at least the true inverse's diagonal.
        let f = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 1.0, 1.0]);
        let ib = InverseBound::of_floor_box(&point(&f), &[0.1, 0.1]).expect("the armature bounds it");
        let m = &f + DMatrix::identity(2, 2) * 0.1;
        let mi = m.clone().try_inverse().unwrap();
        for i in 0..2 {
            assert!(ib.m_hat[i] >= mi[(i, i)] && ib.m_hat[i] <= 10.0 * (1.0 + 1e-12), "{:?}", ib.m_hat);
        }
        assert!(ib.sigma_min > 0.0 && ib.sigma_min <= 0.1 * (1.0 + 1e-12));
        assert!(InverseBound::of_floor_box(&point(&f), &[0.0, 0.0]).is_none(), "singular, no armature: no bound");
    }
}
