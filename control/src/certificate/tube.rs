//! The sampled-data tube certificate (`sampled-tube`): from the model quantities of a tube
//! ([`TubeQuantities`]), the plant's declared bounds, the loop's timing and the gains, the chain
//! of DERIVATION.md §3–§7 — `a0, A1, A2` (3.7), the held feedforward's `ε0, E_ė, E_e` (4.4), the
//! a-priori acceleration bound `ā` (4.5), the hold's `θ, κ, D_N` (4.6), `ℓ0, L, g_ℓ` (5.3), the
//! functional's `c_W, damp, k_ℓ` (5.6), the quadratic form `Q̃` and `β, η` (5.7), `γ` and the
//! decay `α` (6.1), `V_f`, the level `c`, the envelope — and the checks that close the argument
//! (§7: tube invariance, torque, joint and velocity limits). Pure arithmetic: the expensive
//! part, the model quantities, is computed once per tube in `quantities.rs`; the gain design
//! calls [`assemble`] many times.
use nalgebra::{DMatrix, DVector};

/// The model quantities of DERIVATION.md §8 for one tube radius, suprema over the trajectory,
/// the tube `q ∈ q_d + [−r, r]` and Θ ∈ Ψ (entrywise for matrices, componentwise for vectors).
#[derive(Clone, Debug, PartialEq)]
pub struct TubeQuantities {
    /// Joints.
    pub n: usize,
    /// Tube half-widths `r_i` (rad or m).
    pub r: Vec<f64>,
    /// `p_ID`: parametric `|ID(q_d;Θ0) − ID(q_d;Θ)|` (N·m).
    pub p_id: Vec<f64>,
    /// `L_ID`: `|∂ID/∂q|` with velocity `q̇_d`, acceleration `q̈_d` (N·m/rad).
    pub l_id: DMatrix<f64>,
    /// The signed range `[lo_i, hi_i]` of the diagonal `∂ID_i/∂q_i` over the same set
    /// (N·m/rad; `−L_ID,ii ≤ lo_i ≤ hi_i ≤ L_ID,ii`): the stiffness joint i's own error meets,
    /// with its sign, in the cross term of `V̇` (DERIVATION.md (3.1s)). `(−L_ii, L_ii)` credits
    /// nothing.
    pub l_id_diag: Vec<(f64, f64)>,
    /// `D_M`: `|M(q;Θ) − M0(q_d;Θ0)|` (kg·m²).
    pub d_m: DMatrix<f64>,
    /// `D_C`: `|C(q, q̇_d;Θ) − C0(q_d, q̇_d;Θ0)|` (N·m·s/rad).
    pub d_c: DMatrix<f64>,
    /// `B_C`: `|C(q, q̇_d;Θ)|` (N·m·s/rad).
    pub b_c: DMatrix<f64>,
    /// `C̄_k`: `|C_k(q;Θ)|` for each k (`C(q, v) = Σ_k v_k C_k`), kg·m².
    pub c_k: Vec<DMatrix<f64>>,
    /// `M̄`: `|M(q;Θ)|` (kg·m²).
    pub m_bar: DMatrix<f64>,
    /// `N̄`: `|M(q;Θ)⁻¹|` (1/(kg·m²)); its diagonal is `m̂`.
    pub m_inv: DMatrix<f64>,
    /// `𝒩̄`: the entrywise maximum over the trajectory of `|𝒩_j|`, where `𝒩_j ⪰ M(q;Θ)⁻¹` in
    /// the positive semi-definite order on segment j (DERIVATION.md §4, the main hold term).
    pub m_inv_psd: DMatrix<f64>,
    /// Lower bound of `λ_min(M(q;Θ))` (kg·m²).
    pub sigma_min: f64,
    /// `Ḡ`: `|G(q;Θ)|` (N·m).
    pub g_bar: Vec<f64>,
    /// `φ̄`: `|ID0(q_d; q̇_d, q̈_d)|` along the trajectory (N·m).
    pub phi_bar: Vec<f64>,
    /// `M̄0 = |M0(q_d)|` along the trajectory.
    pub m0_bar: DMatrix<f64>,
    /// `C̄0 = |C0(q_d, q̇_d)|` along the trajectory.
    pub c0_bar: DMatrix<f64>,
    /// `ω_φ`: oscillation of `ID0(q_d)` over any window of length `h` (N·m).
    pub omega_phi: Vec<f64>,
    /// `ω_M`: oscillation of `M0(q_d)` over `h`.
    pub omega_m: DMatrix<f64>,
    /// `ω_C`: oscillation of `C0(q_d, q̇_d)` over `h`.
    pub omega_c: DMatrix<f64>,
    /// `b̄1 = sup |q̇_d|`, `b̄2 = sup |q̈_d|` per joint.
    pub qd_bar: Vec<f64>,
    /// `b̄2`.
    pub qdd_bar: Vec<f64>,
    /// The range of `q_d` along the trajectory, per joint: `(min, max)` (rad or m).
    pub q_range: Vec<(f64, f64)>,
    /// The window the oscillations were taken over (s): must be ≥ the loop's `h`.
    pub h: f64,
    /// Every quantity comes from rigorous enclosures.
    pub guaranteed: bool,
    /// How they were obtained.
    pub method: String,
    /// The quantities refined by adaptive bisection ([`super::refine`]) and how each search
    /// ended (converged within the tolerance of the sampled supremum, or the budget ended).
    pub refined: Vec<(&'static str, super::refine::Refinement)>,
}

/// The plant's declared bounds, per joint.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantBounds {
    /// `|τ_f,i(q̇)| ≤ f0_i + f1_i |q̇_i|` (N·m, N·m·s/rad).
    pub f0: Vec<f64>,
    /// See `f0`.
    pub f1: Vec<f64>,
    /// `s_i`: the smallest viscous coefficient of the box (`τ_f,i = c_i q̇_i + τ_dry,i`,
    /// `c_i ∈ [s_i, f1_i]`, `|τ_dry,i| ≤ f0_i`; `FrictionBox::viscous_slope_lower`): the
    /// dissipation credited in `V̇` (DERIVATION.md (3.8)). Zeros credit nothing.
    pub friction_slope: Vec<f64>,
    /// `|τ_d,i| ≤ δ_i` (N·m).
    pub delta: Vec<f64>,
    /// Position noise `|ν_q,i| ≤ n_q,i` (rad), quantization included.
    pub n_q: Vec<f64>,
    /// Velocity noise `|ν_v,i| ≤ n_v,i` (rad/s).
    pub n_v: Vec<f64>,
    /// Torque limits (N·m): the smaller of the daemon's and the plant's.
    pub tau_max: Vec<f64>,
    /// A torque-rate limit is configured (not covered by the certificate).
    pub rate_limited: bool,
    /// Joint position limits `(lo, hi)` where the model has them (rad or m).
    pub position_limits: Vec<Option<(f64, f64)>>,
    /// The daemon's velocity fault threshold per joint (rad/s; infinite: none).
    pub velocity_fault: Vec<f64>,
}

/// Diagonal gains of the law (per joint).
#[derive(Clone, Debug, PartialEq)]
pub struct DiagGains {
    /// `k_a,i` (N·m·s/rad).
    pub k_a: Vec<f64>,
    /// `k_c,i` (N·m·s/rad³).
    pub k_c: Vec<f64>,
    /// `μ_i` (1/s).
    pub mu: Vec<f64>,
}

/// The free weights of the proof: `B` of V, the Young weights `D_a`, `D_g` (diagonal), and the
/// hold's split parameters `z0, ζ, ξ` (DERIVATION.md §5).
#[derive(Clone, Debug, PartialEq)]
pub struct Weights {
    /// `b_i` (N·m/rad).
    pub b: Vec<f64>,
    /// `d_a,i`.
    pub d_a: Vec<f64>,
    /// `d_g,i`.
    pub d_g: Vec<f64>,
    /// `z0 > 0`: `e_sᵀK_R z ≤ (1/2z0) e_sᵀK̄ e_s + (z0/2) zᵀK̄ z`.
    pub z0: f64,
    /// `ζ > 0`: the split of `(K_a(z − e_s) + ℓ)ᵀ𝒩(…)`.
    pub zeta: f64,
    /// `ξ > 0`: the split of `(z − e_s)ᵀK_a(z − e_s)`.
    pub xi: f64,
    /// `(w_0, w_x, w_g) > 0`, `w_0 + w_x + w_g ≤ 1` (normalized when larger): the split of
    /// `|ℓ|ᵀD_N|ℓ| ≤ ℓ0ᵀD_Nℓ0/w_0 + xᵀLᵀD_NLx/w_x + pU g_ℓᵀD_Ng_ℓ/w_g` (5.5); `(¼, ¼, ½)`
    /// was the fixed choice.
    pub ell_split: [f64; 3],
    /// `Some((z2, ζ'))`, both `> 0`: the held feedforward's `M0(t)Λz` is absorbed by the
    /// functional (DERIVATION.md (4.7)–(5.8)) instead of bounded with `ā`; `None`: the bound
    /// `M̄0Λhā` of (4.4).
    pub ff_absorb: Option<(f64, f64)>,
}

impl Weights {
    /// Every free weight positive and finite: `b`, `D_a`, `D_g`, `z0`, `ζ`, `ξ`, the split of
    /// (5.5) and, when the feedforward is absorbed, `z2`, `ζ'`.
    pub fn positive(&self) -> bool {
        let ok = |x: f64| x > 0.0 && x.is_finite();
        self.b.iter().chain(&self.d_a).chain(&self.d_g).all(|x| ok(*x))
            && [self.z0, self.zeta, self.xi].into_iter().all(ok)
            && self.ell_split.into_iter().all(ok)
            && self.ff_absorb.is_none_or(|(z2, zp)| ok(z2) && ok(zp))
    }
    /// `(1/w_0, 1/w_x, 1/w_g)` of (5.5) after normalizing `w_0 + w_x + w_g ≤ 1`; infinite for a
    /// weight that is not positive.
    fn ell_factors(&self) -> [f64; 3] {
        let s = self.ell_split.iter().sum::<f64>().max(1.0);
        self.ell_split.map(|w| if w > 0.0 { s / w } else { f64::INFINITY })
    }
}

/// The errors at the start, per joint: `|e(t0)|` (rad) and `|e_s(t0)|` (rad/s).
#[derive(Clone, Debug, PartialEq)]
pub struct Start {
    /// `|e(t0)|`.
    pub e: Vec<f64>,
    /// `|e_s(t0)|`.
    pub es: Vec<f64>,
}

/// Everything the daemon needs to evaluate the envelope without allocating:
/// `E(t) = V_f + (V̄0 − V_f) e^(−α t)`, `‖e(t)‖ ≤ √(2E(t)/b_min)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TubeEnvelope {
    /// `V_f` (J).
    pub v_f: f64,
    /// `V̄0` (J).
    pub v0: f64,
    /// `α` (1/s).
    pub alpha: f64,
    /// `b_min` (N·m/rad).
    pub b_min: f64,
    /// Joints.
    pub n: usize,
    /// `b_i`.
    pub b: [f64; rmc_dynamics::MAX_JOINTS],
    /// Diagonal of `M̂`, for `V̄0` from the errors at activation.
    pub m_hat_diag: [f64; rmc_dynamics::MAX_JOINTS],
    /// `c_W h²/2`: the functional `W` at activation is at most this times
    /// `Σ K̄_i sup|ė_s,i|²` over the window before it (5.4; zero when the law acts from the start).
    pub w_coef: f64,
    /// `K̄_i = k_a,i + (ρ + ‖n_q‖)² k_c,i` (4.3): the weight of `W` (5.4), for `W` at activation.
    pub k_bar: [f64; rmc_dynamics::MAX_JOINTS],
    /// The level `c` the certificate's constants and checks were made at (J, `c_level`): the
    /// envelope covers a start only with `V̄0 ≤ c` (DERIVATION.md §6 "The level", "The start").
    pub c_level: f64,
    /// `V̄0 ≤ c_level`: the start lies in the certified set. When a re-based start does not, the
    /// envelope says nothing about that activation.
    pub covered: bool,
}

impl TubeEnvelope {
    /// `W̄0 = c_W (h²/2) Σ K̄_i ė_s,i²` (5.4) from a bound of `|ė_s,i|` per joint over the window
    /// `[t0 − h, t0]` before the envelope's clock starts (§6 "The start"). Allocates nothing.
    pub fn w0_of(&self, es_rate: &[f64]) -> f64 {
        let mut w = 0.0;
        for i in 0..self.n.min(es_rate.len()) {
            w += self.k_bar[i] * es_rate[i] * es_rate[i];
        }
        self.w_coef * w
    }
    /// Re-bases the envelope on a start in motion (§6 "The start", case 2):
    /// `V̄0 := v0_of(e, es) + w0_of(es_rate)`, a bound of `V + W` at `t0`, and
    /// `covered := V̄0 ≤ c_level`. Allocates nothing.
    pub fn rebase(&mut self, e: &[f64], es: &[f64], es_rate: &[f64]) {
        self.v0 = self.v0_of(e, es) + self.w0_of(es_rate);
        self.covered = self.v0 <= self.c_level;
    }
    /// `V̄0` from per-joint `|e(t0)|`, `|e_s(t0)|`: `½ Σ m̂_i es_i² + ½ Σ b_i e_i²` (the diagonal
    /// bound of §6). Allocates nothing.
    pub fn v0_of(&self, e: &[f64], es: &[f64]) -> f64 {
        let mut v = 0.0;
        for i in 0..self.n.min(e.len()).min(es.len()) {
            v += 0.5 * self.m_hat_diag[i] * es[i] * es[i] + 0.5 * self.b[i] * e[i] * e[i];
        }
        v
    }
    /// `E(t)` (J), for `V̄0 ≥ V_f`.
    pub fn v_bound(&self, t: f64) -> f64 {
        let v0 = self.v0.max(self.v_f);
        self.v_f + (v0 - self.v_f) * (-self.alpha * t.max(0.0)).exp()
    }
    /// The bound on `‖e(t)‖` (rad).
    pub fn envelope(&self, t: f64) -> f64 {
        (2.0 * self.v_bound(t) / self.b_min).sqrt()
    }
}

/// The certificate and its whole chain of constants.
#[derive(Clone, Debug, PartialEq)]
pub struct TubeCertificate {
    /// `λ_1 = γ − η > 0`, the tube holds and the torques stay within the limits.
    pub feasible: bool,
    /// `λ_1 > 0` (the Lyapunov decrease), whatever the checks.
    pub decreasing: bool,
    /// The certified set lies in the tube.
    pub tube_ok: bool,
    /// The law's torque stays within the limits on the certified set (and no rate limit).
    pub torque_limits_ok: bool,
    /// The level is consistent: `max(V̄0, V_f) ≤ c_level`, with the constants computed at
    /// `c' = c_level (1 + 10⁻⁶)` (§6 "The level").
    pub consistent: bool,
    /// The oscillations of the quantities were taken over a window `TubeQuantities::h ≥ h`.
    pub window_ok: bool,
    /// The tube lies within the joint position limits, the velocities below the daemon's
    /// fault threshold.
    pub limits_ok: bool,
    /// What failed, or what the user should know.
    pub reasons: Vec<String>,
    /// Ultimate `‖e‖` bound `√(2V_f/b_min)` (rad).
    pub e_bound: f64,
    /// Ultimate `|e_i|` bounds `√(2V_f/b_i)` (rad).
    pub e_bound_per_joint: Vec<f64>,
    /// Ultimate `‖e_s‖` bound (rad/s).
    pub es_bound: f64,
    /// The envelope.
    pub envelope: TubeEnvelope,
    /// The level `c` (J): the constants were computed at `c' = c (1 + 10⁻⁶)`, and when
    /// `consistent`, `max(V̄0, V_f) ≤ c`.
    pub c_level: f64,
    /// `κ = h θ`, `θ = λmax(K̄^½ 𝒩̄ K̄^½)(1 + 10⁻⁹)` (4.6): the hold against the gains and inertias.
    pub kappa: f64,
    /// `γ, η, β, λ_1, α`.
    pub gamma: f64,
    /// `η`.
    pub eta: f64,
    /// `β`.
    pub beta: f64,
    /// `λ_1 = γ − η`.
    pub lambda: f64,
    /// How far `Q̃` is from positive definite, independent of scale: `λ_min` of `Q̃` scaled to a
    /// unit diagonal (in `(−∞, 1]`; positive when `Q̃ ≻ 0`). What the gain search climbs while
    /// no gains give a decrease.
    pub q_margin: f64,
    /// The loop's hold `h = P + D` (s).
    pub hold_s: f64,
    /// Per joint: the largest torque the law can ask for on the certified set (N·m).
    pub torque_peak: Vec<f64>,
    /// `a0` (3.7), N·m.
    pub a0: Vec<f64>,
    /// `ℓ0` (5.3), N·m: `a0` plus the held feedforward, the noise and the robust term's share.
    pub l0: Vec<f64>,
    /// `A1` (3.7), N·m/rad.
    pub a1: DMatrix<f64>,
    /// `X`, the cross block of `V̇` (`uᵀXv`, (3.1s)): `A1 + B` with each joint's own stiffness
    /// taken with its sign against `b_i`, N·m/rad.
    pub cross: DMatrix<f64>,
    /// `A2` (3.7), N·m·s/rad.
    pub a2: DMatrix<f64>,
    /// `L = [A2 + C̄_q, A1]` (5.3).
    pub l_mat: DMatrix<f64>,
    /// The gains.
    pub gains: DiagGains,
    /// The weights.
    pub weights: Weights,
    /// Tube radii (rad).
    pub tube_radius: Vec<f64>,
    /// `ā`: the a-priori bound of the acceleration error on the certified set (rad/s²), (4.5):
    /// the smaller of the law-based bound and `a_lim`.
    pub a_bar: Vec<f64>,
    /// `ā_lim` (§4): the torque-limit bound of the acceleration error alone (rad/s²), which holds
    /// whatever torque acts within the limits — the one for the time before the law's torques
    /// act (§6 "The start", case 2).
    pub a_lim: Vec<f64>,
}

fn diag(v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&DVector::from_row_slice(v))
}
fn vecd(v: &[f64]) -> DVector<f64> {
    DVector::from_row_slice(v)
}
fn norm(v: &[f64]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Smallest generalized eigenvalue of `(Q, P)` for symmetric `Q` and positive definite `P`:
/// `λ_min(L⁻¹ Q L⁻ᵀ)` with `P = L Lᵀ`, less a relative rounding margin. `None` when `P` is not
/// positive definite.
fn min_generalized_eigenvalue(q: &DMatrix<f64>, p: &DMatrix<f64>) -> Option<f64> {
    let l = p.clone().cholesky()?.l();
    let li = l.clone().try_inverse()?;
    let s = &li * q * li.transpose();
    let s = (&s + s.transpose()) * 0.5;
    let ev = s.clone().symmetric_eigenvalues();
    let scale = s.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    Some(ev.min() - 1e-9 * scale.max(1e-300))
}

/// `M̂`: `|M̄|` when positive definite, else its row-sum diagonal (DERIVATION.md §6).
fn m_hat(m_bar: &DMatrix<f64>) -> DMatrix<f64> {
    if m_bar.clone().cholesky().is_some() {
        return m_bar.clone();
    }
    let n = m_bar.nrows();
    DMatrix::from_fn(n, n, |i, j| if i == j { m_bar.row(i).sum() } else { 0.0 })
}

/// The pieces of §3–§5 at level `c` (J).
struct Pieces {
    a0: DVector<f64>,
    a1: DMatrix<f64>,
    /// `A1` without `L_ID` (the cross block's diagonal (3.1s) adds the signed stiffness).
    a1_rest: DMatrix<f64>,
    a2: DMatrix<f64>,
    /// `A2^V = A2 − F1 − diag(s)` (3.8): the `|e_s|`-coefficient of `e_sᵀℓ'` in `V̇`, the
    /// friction's `+F1` of `A2` replaced by its credited dissipation `−diag(s)`.
    a2_v: DMatrix<f64>,
    /// `ℓ0` (5.3): the constant part of the rest of the rate equation.
    l0: DVector<f64>,
    /// `L = [A2 + C̄_q, A1]` (n × 2n), `|ℓ| ≤ ℓ0 + L x + √(pV) g_ℓ`.
    l_mat: DMatrix<f64>,
    /// `g_ℓ`: the window part's coefficient.
    g_l: DVector<f64>,
    s_hat: DVector<f64>,
    e_hat: DVector<f64>,
    e_dot: DVector<f64>,
    k_bar: DVector<f64>,
    a_bar: DVector<f64>,
    a_lim: DVector<f64>,
}

/// `(I − G)⁻¹ x` for a nonnegative `G` with spectral radius below 1 (a Neumann series, which
/// is then ≥ 0 entrywise); `None` otherwise.
fn neumann(g: &DMatrix<f64>, x: &DVector<f64>) -> Option<DVector<f64>> {
    let n = g.nrows();
    // ρ(G) < 1 ⟸ ‖G‖∞ < 1 or ‖G‖₁ < 1 (any induced norm bounds ρ).
    let inf = (0..n).map(|i| g.row(i).sum()).fold(0.0, f64::max);
    let one = (0..n).map(|j| g.column(j).sum()).fold(0.0, f64::max);
    let r = inf.min(one);
    if r >= 0.999 {
        return None;
    }
    let mut acc = x.clone();
    let mut term = x.clone();
    for _ in 0..200 {
        term = g * term;
        acc += &term;
        if term.amax() <= 1e-15 * acc.amax() {
            break;
        }
    }
    // The tail beyond the last term, Σ_{j≥1} Gʲ term: its norm (the one r was taken in) is at
    // most r/(1 − r) ‖term‖, and every component of a vector is at most its ‖·‖∞ ≤ ‖·‖₁.
    let term_norm = if inf <= one { term.amax() } else { term.iter().map(|v| v.abs()).sum::<f64>() };
    let tail = r / (1.0 - r) * term_norm;
    Some(acc.map(|v| v * (1.0 + 1e-12) + 1e-300 + tail * (1.0 + 1e-12)))
}

fn pieces(q: &TubeQuantities, pb: &PlantBounds, h: f64, g: &DiagGains, b: &[f64], c: f64, absorb: bool) -> Pieces {
    let n = q.n;
    let lam = diag(&g.mu);
    let ka = diag(&g.k_a);
    let f1 = diag(&pb.f1);
    let rho = norm(&q.r);
    let nq_norm = norm(&pb.n_q);
    let sc = c.sqrt();
    // Level-set extents (§6): |e_s| ≤ √V ŝ, |e| ≤ √V ê; on {V ≤ c}: ē = √c (ŝ + Λê).
    let s_hat = DVector::from_fn(n, |i, _| (2.0 * q.m_inv[(i, i)]).sqrt());
    let e_hat = DVector::from_fn(n, |i, _| (2.0 / b[i]).sqrt());
    let edot_hat = &s_hat + &lam * &e_hat;
    let e_dot = &edot_hat * sc;
    // (3.5): R, column k = C̄_k Λ r.
    let lr = &lam * vecd(&q.r);
    let mut rmat = DMatrix::zeros(n, n);
    for k in 0..n {
        rmat.set_column(k, &(&q.c_k[k] * &lr));
    }
    // (3.7)
    let a0 = vecd(&q.p_id) + vecd(&pb.f0) + &f1 * vecd(&q.qd_bar) + vecd(&pb.delta);
    // A1 without L_ID, kept for the cross block's diagonal (3.1s).
    let a1_rest = &q.d_m * &lam * &lam + &q.d_c * &lam + &q.b_c * &lam + &rmat * &lam + &f1 * &lam;
    let a1 = &q.l_id + &a1_rest;
    let a2 = &q.d_m * &lam + &q.b_c + &rmat + &f1;
    // (3.8): e_sᵀW6 ≤ uᵀ(f0 + F1 b̄1 + δ) + uᵀF1Λv − uᵀ diag(s) u, the viscous part's smallest
    // coefficient credited: in V̇ the |e_s|-coefficient is A2 − F1 − diag(s) (not A2).
    let a2_v = &a2 - &f1 - diag(&pb.friction_slope);
    // §4: noise, the held feedforward, the robust term's share of the held feedback.
    let n_s = vecd(&pb.n_v) + &lam * vecd(&pb.n_q);
    let k_bar = DVector::from_fn(n, |i, _| g.k_a[i] + (rho + nq_norm).powi(2) * g.k_c[i]);
    let kc_fb = diag(&(0..n).map(|i| (rho + nq_norm).powi(2) * g.k_c[i]).collect::<Vec<_>>());
    let v_bar = vecd(&q.qd_bar) + &e_dot;
    let mut c_q = DMatrix::zeros(n, n);
    for k in 0..n {
        c_q += &q.c_k[k] * v_bar[k];
    }
    // (4.4); absorbed (4.7): the held ė's M0(t)Λ(e(t) − e_k) part joins the window, M̄0Λ²h.
    let e_edot = if absorb {
        &q.omega_m * &lam + &q.c0_bar * &lam * h + &q.m0_bar * &lam * &lam * h
    } else {
        &q.omega_m * &lam + &q.c0_bar * &lam * h
    };
    let e_e = &q.omega_c * &lam;
    // (5.3): ℓ' = w + ε_ff − K_a ν_s − K_c‖ẽ‖²ẽ_s (the rest of M ė_s + C e_s beside
    // −K_a e_s + K_a z), |ℓ'| ≤ ℓ0 + A2|e_s| + A1|e| + √(pV) g_ℓ; and ℓ = ℓ' − C e_s.
    let l0_of = |a_bar: &DVector<f64>| {
        &a0 + &q.m0_bar * &lam * vecd(&pb.n_v)
            + &q.c0_bar * &lam * vecd(&pb.n_q)
            + vecd(&q.omega_phi)
            + &q.m0_bar * &lam * a_bar * h
            + &ka * &n_s
            + &kc_fb * &n_s
    };
    // (The robust term −K_c‖ẽ_k‖²ẽ_s,k = −K_c‖ẽ_k‖²e_s + K_c‖ẽ_k‖²z − K_c‖ẽ_k‖²ν_s: dissipative,
    // then with the hold's z (weight K̄), then noise in ℓ0 — no window part.)
    let g_l = &e_edot * &edot_hat + &e_e * &e_hat;
    let mut l_mat = DMatrix::zeros(n, 2 * n);
    l_mat.view_mut((0, 0), (n, n)).copy_from(&(&a2 + &c_q));
    l_mat.view_mut((0, n), (n, n)).copy_from(&a1);
    // (4.5) ā: |ë| ≤ |ė_s| + Λ|ė|, |ė_s| = |M⁻¹ y| ≤ N̄ (K_a |e_s,k| + |ℓ|) with the held state
    // in the certified set; ā enters ℓ0 through M̄0 Λ h ā (gain N̄ M̄0 Λ h): the fixed point of
    // that contraction; and the torque-limit bound; the smaller.
    let x_c = {
        let mut x = DVector::zeros(2 * n);
        x.rows_mut(0, n).copy_from(&(&s_hat * sc));
        x.rows_mut(n, n).copy_from(&(&e_hat * sc));
        x
    };
    let zero = DVector::zeros(n);
    let gmat = &q.m_inv * &q.m0_bar * &lam * h;
    let rhs = &q.m_inv * (DMatrix::from_diagonal(&k_bar) * &s_hat * sc + l0_of(&zero) + &l_mat * &x_c + &g_l * sc)
        + &lam * &e_dot;
    let a_lim = &q.m_inv
        * (vecd(&pb.tau_max) + &c_q * &v_bar + vecd(&q.g_bar) + vecd(&pb.f0) + &f1 * &v_bar + vecd(&pb.delta))
        + vecd(&q.qdd_bar);
    let a_bar = match neumann(&gmat, &rhs) {
        Some(x) => x.zip_map(&a_lim, f64::min),
        None => a_lim.clone(),
    };
    // Absorbed (4.7): no M̄0Λhā in ℓ0 (ā is still the bound of (4.5), for the report and the start).
    let l0 = if absorb { l0_of(&zero) } else { l0_of(&a_bar) };
    Pieces { a0, a1, a1_rest, a2, a2_v, l0, l_mat, g_l, s_hat, e_hat, e_dot, k_bar, a_bar, a_lim }
}

/// `λ_min(S Q S)` with `S = diag(Q)^(−½)`: how far a symmetric matrix is from positive
/// definite, independent of the scale of its rows (below −1 when a diagonal entry is not
/// positive, the more so the larger it is).
fn unit_diagonal_min_eigenvalue(q: &DMatrix<f64>) -> f64 {
    let n = q.nrows();
    if (0..n).any(|i| !(q[(i, i)] > 0.0)) {
        let worst = (0..n).map(|i| q[(i, i)]).fold(f64::INFINITY, f64::min);
        return -1.0 - worst.abs().min(1e3) / (1.0 + worst.abs().min(1e3)) * 1e2;
    }
    let s: Vec<f64> = (0..n).map(|i| 1.0 / q[(i, i)].sqrt()).collect();
    let m = DMatrix::from_fn(n, n, |i, j| q[(i, j)] * s[i] * s[j]);
    let m = (&m + m.transpose()) * 0.5;
    m.symmetric_eigenvalues().min()
}

/// The decay rate of (6.1) (DERIVATION.md §6 "Rate and ultimate level"): `α` with
/// `α ≤ (1 − 10⁻⁹)(r − e^(ατ)η)`, found by bisection of the increasing
/// `f(α) := α − (1 − 10⁻⁹)(r − e^(ατ)η)` on `[0, r − η]` (`f(0) < 0 < f(r − η)` when `r > η ≥ 0`),
/// keeping the end where `f ≤ 0`; and `λ_p := r − e^(ατ)η`. `Some((α, λ_p))` only when
/// `0 < α < λ_p`, checked.
fn decay_rate(r: f64, eta: f64, tau: f64) -> Option<(f64, f64)> {
    if !(r.is_finite() && eta >= 0.0 && eta.is_finite() && tau >= 0.0 && r - eta > 0.0) {
        return None;
    }
    let f = |a: f64| a - (1.0 - 1e-9) * (r - (a * tau).exp() * eta);
    let (mut lo, mut hi) = (0.0f64, r - eta);
    if f(hi) <= 0.0 {
        lo = hi;
    } else {
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if !(mid > lo && mid < hi) {
                break;
            }
            if f(mid) <= 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
    }
    let lambda_p = r - (lo * tau).exp() * eta;
    (lo > 0.0 && lo < lambda_p).then_some((lo, lambda_p))
}

/// `P̄ = diag(½M̂, ½B)` (2n × 2n), so that `V = xᵀP̄x` for `x = (e_s, e)` (§6 "The decay").
fn p_bar(mhat: &DMatrix<f64>, b: &[f64]) -> DMatrix<f64> {
    let n = mhat.nrows();
    let mut p = DMatrix::zeros(2 * n, 2 * n);
    p.view_mut((0, 0), (n, n)).copy_from(&(mhat * 0.5));
    for i in 0..n {
        p[(n + i, n + i)] = 0.5 * b[i];
    }
    p
}

/// The hold's constants (4.6), independent of the level.
struct Hold {
    /// `θ = λmax(K̄^½ 𝒩̄ K̄^½)(1 + 10⁻⁹)`.
    theta: f64,
    /// `κ = hθ`.
    kappa: f64,
    /// `ψ = κ²(1 + ζ)(1 + 1/ξ)` (5.6).
    psi: f64,
    /// `D_N = diag(row sums of 𝒩̄)`.
    dn: DMatrix<f64>,
    /// Absorbed feedforward (4.7)–(5.8): `D_F = diag_i(Σ_j A_ij a_j/k̄_j)`, `A = M̄0Λ`,
    /// `a_j = Σ_i A_ij` (zeros when not absorbed).
    d_f: DVector<f64>,
}

/// The hold (4.6): `θ = λmax(K̄^½ 𝒩̄ K̄^½)(1 + 10⁻⁹)` bounds `λmax(M^(−½)K̄ M^(−½))` on the tube
/// (`𝒩̄ ≥ |𝒩_j|` entrywise, `𝒩_j ⪰ M⁻¹`), `κ = hθ`, `ψ = κ²(1 + ζ)(1 + 1/ξ)`;
/// `D_N = diag(row sums of 𝒩̄)` majorises the quadratic form of `𝒩̄` on nonnegative vectors.
/// `K̄ = K_a + (ρ + ‖n_q‖)²K_c` (4.3) bounds the held gain `K_R = K_a + K_c‖ẽ_k‖²` the hold's
/// `z` enters with (the robust term's share included).
fn hold(q: &TubeQuantities, pb: &PlantBounds, hold_s: f64, g: &DiagGains, w: &Weights) -> Hold {
    let n = q.n;
    let rho_t = norm(&q.r) + norm(&pb.n_q);
    let k_bar0 = DVector::from_fn(n, |i, _| g.k_a[i] + rho_t * rho_t * g.k_c[i]);
    let ksq = DMatrix::from_diagonal(&k_bar0.map(|k| k.sqrt()));
    let kn = &ksq * &q.m_inv_psd * &ksq;
    let theta = ((&kn + kn.transpose()) * 0.5).symmetric_eigenvalues().max().max(0.0) * (1.0 + 1e-9);
    let kappa = hold_s * theta;
    let d_n = DVector::from_fn(n, |i, _| q.m_inv_psd.row(i).sum());
    // (5.8): ψ = κ²(1 + ζ)(1 + 1/ξ) + κh(1 + 1/ζ)(1 + ζ')ν with the absorbed feedforward.
    // ν = max_j (Σ_l H_jl)/k̄_j, H = ΛM̄0ᵀ𝒩̄M̄0Λ.
    let (d_f, psi_f) = match w.ff_absorb {
        Some((_, zp)) => {
            let lam = diag(&g.mu);
            let a = &q.m0_bar * &lam;
            let col: Vec<f64> = (0..n).map(|j| a.column(j).sum()).collect();
            let d_f = DVector::from_fn(n, |i, _| (0..n).map(|j| a[(i, j)] * col[j] / k_bar0[j]).sum::<f64>());
            let hm = a.transpose() * &q.m_inv_psd * &a;
            let nu = (0..n).map(|j| hm.row(j).sum() / k_bar0[j]).fold(0.0f64, f64::max);
            (d_f, kappa * hold_s * (1.0 + 1.0 / w.zeta) * (1.0 + zp) * nu)
        }
        None => (DVector::zeros(n), 0.0),
    };
    let psi = kappa * kappa * (1.0 + w.zeta) * (1.0 + 1.0 / w.xi) + psi_f;
    Hold { theta, kappa, psi, dn: DMatrix::from_diagonal(&d_n), d_f }
}

/// `V̄0 = ½ e_s(t0)ᵀ M̂ e_s(t0) + ½ Σ b_i e_i(t0)²` (§6 "The start").
fn start_value(start: &Start, mhat: &DMatrix<f64>, b: &[f64]) -> f64 {
    let n = mhat.nrows();
    0.5 * (vecd(&start.es).transpose() * mhat * vecd(&start.es))[(0, 0)]
        + 0.5 * (0..n).map(|i| b[i] * start.e[i] * start.e[i]).sum::<f64>()
}

/// The constants of §5–§6 at one level `c`, computed on `{V ≤ c'}`, `c' = c(1 + 10⁻⁶)`.
struct Level {
    /// The level `c` (J).
    c: f64,
    /// The pieces of §3–§5 at `c'`.
    pc: Pieces,
    /// `c_W` (5.6), infinite when the hold leaves no room for the functional.
    cw: f64,
    /// `γ = λ_min(P̄^(−½) Q̃ P̄^(−½))`.
    gamma: f64,
    /// `η` (5.7).
    eta: f64,
    /// `β` (5.7).
    beta: f64,
    /// `λ_1 = γ − η`.
    lambda: f64,
    /// `α` (6.1), 0 without a decay rate.
    alpha: f64,
    /// A decay rate `0 < α < λ_p` exists.
    alpha_ok: bool,
    /// `V_f = β/λ_p` (infinite without a decay rate).
    v_f: f64,
    /// `λ_min` of `Q̃` scaled to a unit diagonal.
    margin: f64,
}

/// The coefficient matrix `X` of the cross term `e_sᵀ(B e + W) ≤ uᵀ X v` of `V̇` (DERIVATION.md
/// (3.1s), (5.7)): `A1` off the diagonal; on it `A1_ii − L_ID,ii + max(|b_i − lo_i|, |b_i −
/// hi_i|)`, the joint's own stiffness `∂ID_i/∂q_i ∈ [lo_i, hi_i]` taken with its sign against
/// `B`'s `b_i` (with `[lo, hi] = [−L_ii, L_ii]` this is `A1 + B`).
fn cross_block(a1: &DMatrix<f64>, a1_rest: &DMatrix<f64>, q: &TubeQuantities, b: &[f64]) -> DMatrix<f64> {
    let mut x = a1.clone();
    for i in 0..q.n {
        // Both bounds hold: the range within [−L_ii, L_ii].
        let l = q.l_id[(i, i)];
        let (lo, hi) = (q.l_id_diag[i].0.max(-l), q.l_id_diag[i].1.min(l));
        let own = (b[i] - lo).abs().max((b[i] - hi).abs());
        x[(i, i)] = a1_rest[(i, i)] + own;
    }
    x
}

/// `Q̃ = [[K_a − damp·K̄ − ½(D_a + D_g) − sym(A2^V), −½X], [·, BΛ]] − (k_ℓ/w_x) Lᵀ D_N L`
/// (5.7) with the split of (5.5), 2n × 2n (`A2^V` of (3.8): `A2` less the monotone friction's
/// dissipation; `X` the cross block of [`cross_block`], `A1 + B` without the stiffness's sign).
fn q_tilde(q: &TubeQuantities, pc: &Pieces, g: &DiagGains, w: &Weights, damp: f64, kl: f64, hd: &Hold) -> DMatrix<f64> {
    let fx = w.ell_factors()[1];
    let dn = &hd.dn;
    // (5.8): the absorbed feedforward's Young share, D_F/(2 z2), on the u-block.
    let z2 = w.ff_absorb.map_or(f64::INFINITY, |(z2, _)| z2);
    let n = pc.a1.nrows();
    let b = &w.b;
    let mut qt = DMatrix::zeros(2 * n, 2 * n);
    let a2s = (&pc.a2_v + pc.a2_v.transpose()) * 0.5;
    let x = cross_block(&pc.a1, &pc.a1_rest, q, b);
    for i in 0..n {
        for j in 0..n {
            let kd = if i == j {
                g.k_a[i] - damp * pc.k_bar[i] - 0.5 * w.d_a[i] - 0.5 * w.d_g[i] - hd.d_f[i] / (2.0 * z2)
            } else {
                0.0
            };
            qt[(i, j)] = kd - a2s[(i, j)];
            let off = -0.5 * x[(i, j)];
            qt[(i, n + j)] = off;
            qt[(n + j, i)] = off;
        }
        qt[(n + i, n + i)] = b[i] * g.mu[i];
    }
    let lnl = pc.l_mat.transpose() * dn * &pc.l_mat;
    qt - lnl * (fx * kl)
}

/// The inputs of the chain that do not change with the level.
struct Chain<'a> {
    q: &'a TubeQuantities,
    pb: &'a PlantBounds,
    /// `h = P + D` (s).
    hold_s: f64,
    g: &'a DiagGains,
    w: &'a Weights,
    hd: Hold,
    /// `P̄` of `V = xᵀP̄x`.
    p_bar: DMatrix<f64>,
}

impl Chain<'_> {
    /// The constants at level `c` with the functional's decay weight `γ_W`: the pieces at
    /// `c' = c(1 + 10⁻⁶)`; (5.6) `c_W = z0 h / 2 / (e^(−γ_W h) − ψ)`, `damp = 1/(2z0) + c_W h θ²(1 +
    /// ζ)(1 + ξ)`, `k_ℓ = c_W h θ(1 + 1/ζ)`; `Q̃` (5.7) and `γ` (§6 "The decay"); (5.7)
    /// `η = ½ Σ g_ℓ,i²/d_g,i + (k_ℓ/w_g) g_ℓᵀD_N g_ℓ`, `β = ½ Σ ℓ0,i²/d_a,i + (k_ℓ/w_0) ℓ0ᵀD_N ℓ0`
    /// (the split of (5.5); `(¼, ¼, ½)` gives the `4k_ℓ`, `2k_ℓ` of the text); the decay
    /// `α` of (6.1) at the rate `min(γ, γ_W)` and `V_f = β/λ_p` (§6 "Rate and ultimate level").
    fn at_level(&self, c: f64, gamma_w: f64) -> Level {
        let Chain { q, pb, hold_s, g, w, ref hd, ref p_bar } = *self;
        let n = q.n;
        let (z0, zeta, xi, theta) = (w.z0, w.zeta, w.xi, hd.theta);
        let c_p = c * (1.0 + 1e-6);
        let pc = pieces(q, pb, hold_s, g, &w.b, c_p, w.ff_absorb.is_some());
        let denom = (-gamma_w * hold_s).exp() - hd.psi;
        // (5.6), absorbed (5.8): the z-terms (z0 + z2)/2, ℓ's weight (1 + 1/ζ)(1 + 1/ζ').
        let (z2, zp_inv) = w.ff_absorb.map_or((0.0, 0.0), |(z2, zp)| (z2, 1.0 / zp));
        let cw = if denom > 0.0 { (z0 + z2) * hold_s / 2.0 / denom } else { f64::INFINITY };
        let damp = 1.0 / (2.0 * z0) + cw * hold_s * theta * theta * (1.0 + zeta) * (1.0 + xi);
        let kl = cw * hold_s * theta * (1.0 + 1.0 / zeta) * (1.0 + zp_inv);
        let qt = q_tilde(q, &pc, g, w, damp, kl, hd);
        let gamma = if cw.is_finite() {
            min_generalized_eigenvalue(&qt, p_bar).unwrap_or(f64::NEG_INFINITY)
        } else {
            f64::NEG_INFINITY
        };
        let margin = if cw.is_finite() { unit_diagonal_min_eigenvalue(&qt) } else { -1e3 - hd.psi };
        let (gl, l0, dn) = (&pc.g_l, &pc.l0, &hd.dn);
        let [f0, _, fg] = w.ell_factors();
        let eta =
            0.5 * (0..n).map(|i| gl[i] * gl[i] / w.d_g[i]).sum::<f64>() + fg * kl * (gl.transpose() * dn * gl)[(0, 0)];
        let beta =
            0.5 * (0..n).map(|i| l0[i] * l0[i] / w.d_a[i]).sum::<f64>() + f0 * kl * (l0.transpose() * dn * l0)[(0, 0)];
        let rate = gamma.min(gamma_w.max(0.0));
        // The remaining window terms (the held feedforward, the robust term) refer to the state the
        // acting torque was computed from: a window of h.
        let decay = decay_rate(rate, eta, hold_s);
        let (alpha, v_f) = match decay {
            Some((alpha, lambda_p)) => (alpha, beta / lambda_p),
            None => (0.0, f64::INFINITY),
        };
        Level { c, pc, cw, gamma, eta, beta, lambda: gamma - eta, alpha, alpha_ok: decay.is_some(), v_f, margin }
    }

    /// The level `c` (§6 "The level"): from `c = max(V̄0, 10⁻¹²)`, first the functional's weight
    /// `γ_W` is settled on the form's `γ` (a few steps: `e^{−γh} ≈ 1`), then `c := 1.0001·max(V̄0,
    /// V_f(c'))` until `max(V̄0, V_f) ≤ c` (consistent) or 60 rounds; the constants of the last
    /// round, with the level they were computed at.
    fn settle_level(&self, v0: f64) -> Level {
        let mut c = v0.max(1e-12);
        let mut gamma_w = 0.0f64;
        let mut last = None;
        for _ in 0..60 {
            let lv = self.at_level(c, gamma_w);
            let need = v0.max(lv.v_f);
            let gamma = lv.gamma;
            let settled_w = gamma_w >= gamma * (1.0 - 1e-6) || gamma <= 0.0;
            last = Some(lv);
            if !settled_w {
                gamma_w = gamma.max(0.0);
                continue;
            }
            if !(need.is_finite()) {
                break;
            }
            if need <= c {
                break;
            }
            c = need * 1.0001;
        }
        last.expect("one iteration")
    }
}

/// Why the decrease fails, if it does: the first of a hold too long for the functional
/// (`c_W` infinite), `λ_1 ≤ 0`, no decay rate, an infinite `V_f`, an inconsistent level.
fn decrease_reason(lv: &Level, hd: &Hold, hold_s: f64, consistent: bool) -> Option<String> {
    let (kappa, psi, gamma, eta, lambda) = (hd.kappa, hd.psi, lv.gamma, lv.eta, lv.lambda);
    if !lv.cw.is_finite() {
        Some(format!(
            "the hold is too long for these gains: κ = h·λmax(K̄^½ M⁻¹ K̄^½) = {kappa:.3} (h = {:.2} ms) leaves no room for the functional (κ²(1 + ζ)(1 + 1/ξ) = {psi:.3} ≥ 1): lower k_a on the light joints",
            hold_s * 1e3
        ))
    } else if !(lambda > 0.0) {
        Some(format!(
            "no Lyapunov decrease: γ − η = {gamma:.4} − {eta:.4} = {lambda:.4} ≤ 0 (γ: the gains against the couplings A1, A2 and the hold's share of K_a at κ = {kappa:.3}; η: the window terms)"
        ))
    } else if !lv.alpha_ok {
        Some(format!(
            "no decay rate: no α with 0 < α < λ_p = min(γ, γ_W) − e^(αh)η (γ = {gamma:.4}, η = {eta:.4}, h = {:.2} ms)",
            hold_s * 1e3
        ))
    } else if !lv.v_f.is_finite() {
        Some("no Lyapunov decrease: the ultimate level V_f is not finite".into())
    } else if !consistent {
        Some("the bounds grow faster than the level they are computed at (no consistent level)".into())
    } else {
        None
    }
}

/// The ultimate bounds (§6): `b_min`, `‖e‖ ≤ √(2V_f/b_min)`, `|e_i| ≤ √(2V_f/b_i)`, and
/// `‖e_s‖ ≤ min(√(2V_f Σ m̂_i), √(2V_f/σ_min))`.
fn ultimate_bounds(q: &TubeQuantities, b: &[f64], v_f: f64) -> (f64, f64, Vec<f64>, f64) {
    let n = q.n;
    let b_min = b.iter().cloned().fold(f64::INFINITY, f64::min);
    let e_bound = (2.0 * v_f / b_min).sqrt();
    let e_bound_per_joint: Vec<f64> = b.iter().map(|bi| (2.0 * v_f / bi).sqrt()).collect();
    let m_hat_sum: f64 = (0..n).map(|i| q.m_inv[(i, i)]).sum();
    let es_bound = (2.0 * v_f * m_hat_sum).sqrt().min(if q.sigma_min > 0.0 {
        (2.0 * v_f / q.sigma_min).sqrt()
    } else {
        f64::INFINITY
    });
    (b_min, e_bound, e_bound_per_joint, es_bound)
}

/// §7 tube invariance: the certified set `{V ≤ c'}` reaches `|e_i| ≤ √c' ê_i ≤ r_i`
/// (`sc = √c'`). Pushes a reason per joint that leaves the tube.
fn tube_check(q: &TubeQuantities, pc: &Pieces, sc: f64, reasons: &mut Vec<String>) -> bool {
    let mut tube_ok = true;
    for i in 0..q.n {
        let reach = sc * pc.e_hat[i];
        if !(reach <= q.r[i]) {
            tube_ok = false;
            reasons.push(format!(
                "joint {}: the certified set reaches |e| = {reach:.4} rad, outside the tube of {:.4} rad",
                i + 1,
                q.r[i]
            ));
        }
    }
    tube_ok
}

/// §7 torque limits: the peak torque of the law on `{V ≤ c'}` (`sc = √c'`), per joint,
/// `φ̄ + M̄0 Λ(ē + n_v) + C̄0 Λ(√c' ê + n_q) + K̄(√c' ŝ + n_s)`, `n_s = n_v + Λ n_q`, against
/// `τ_max` (and no rate limit). Pushes the reasons; returns the peak and the verdict.
fn torque_check(
    q: &TubeQuantities,
    pb: &PlantBounds,
    lam: &DMatrix<f64>,
    pc: &Pieces,
    sc: f64,
    reasons: &mut Vec<String>,
) -> (DVector<f64>, bool) {
    let n = q.n;
    let n_s = vecd(&pb.n_v) + lam * vecd(&pb.n_q);
    let peak = vecd(&q.phi_bar)
        + &q.m0_bar * lam * (&pc.e_dot + vecd(&pb.n_v))
        + &q.c0_bar * lam * (&pc.e_hat * sc + vecd(&pb.n_q))
        + DVector::from_fn(n, |i, _| pc.k_bar[i] * (sc * pc.s_hat[i] + n_s[i]));
    let mut torque_limits_ok = !pb.rate_limited;
    if pb.rate_limited {
        reasons.push("a torque-rate limit is configured: the certificate does not cover it".into());
    }
    for i in 0..n {
        if !(peak[i] <= pb.tau_max[i]) {
            torque_limits_ok = false;
            reasons.push(format!(
                "joint {}: the law may ask for {:.2} N·m on the certified set, over the {:.2} N·m limit",
                i + 1,
                peak[i],
                pb.tau_max[i]
            ));
        }
    }
    (peak, torque_limits_ok)
}

/// §7 joint and velocity limits: the tube `[min q_d − r, max q_d + r]` within the position
/// limits, and `b̄1 + ē + n_v` below the daemon's velocity fault threshold. Pushes the reasons.
fn limits_check(q: &TubeQuantities, pb: &PlantBounds, e_dot: &DVector<f64>, reasons: &mut Vec<String>) -> bool {
    let mut limits_ok = true;
    for i in 0..q.n {
        if let Some((lo, hi)) = pb.position_limits.get(i).copied().flatten() {
            let (a, z) = q.q_range[i];
            if !(a - q.r[i] >= lo && z + q.r[i] <= hi) {
                limits_ok = false;
                reasons.push(format!(
                    "joint {}: the tube [{:.3}, {:.3}] rad leaves the position limits [{lo:.3}, {hi:.3}] rad",
                    i + 1,
                    a - q.r[i],
                    z + q.r[i]
                ));
            }
        }
        let v = q.qd_bar[i] + e_dot[i] + pb.n_v[i];
        if !(v < pb.velocity_fault.get(i).copied().unwrap_or(f64::INFINITY)) {
            limits_ok = false;
            reasons.push(format!(
                "joint {}: the velocity may reach {v:.3} rad/s on the certified set, the daemon's fault threshold is {:.3}",
                i + 1,
                pb.velocity_fault[i]
            ));
        }
    }
    limits_ok
}

/// The envelope `E(t) = V_f + (V̄0 − V_f) e^(−αt)` at the settled level, with what the daemon
/// needs to re-base it: `b_i`, `m̂_i = Σ_j M̂_ij`, `K̄_i`, `c_W h²/2` (5.4).
fn envelope(lv: &Level, v0: f64, b: &[f64], b_min: f64, mhat: &DMatrix<f64>, hold_s: f64) -> TubeEnvelope {
    let n = mhat.nrows();
    let mut env = TubeEnvelope {
        v_f: lv.v_f,
        v0,
        alpha: lv.alpha,
        b_min,
        n,
        b: [0.0; rmc_dynamics::MAX_JOINTS],
        m_hat_diag: [0.0; rmc_dynamics::MAX_JOINTS],
        w_coef: if lv.cw.is_finite() { lv.cw * hold_s * hold_s / 2.0 } else { 0.0 },
        k_bar: [0.0; rmc_dynamics::MAX_JOINTS],
        c_level: lv.c,
        covered: v0 <= lv.c,
    };
    for i in 0..n {
        env.b[i] = b[i];
        env.m_hat_diag[i] = mhat.row(i).sum();
        env.k_bar[i] = lv.pc.k_bar[i];
    }
    env
}

/// Assembles the certificate for the gains and weights (DERIVATION.md §3–§7). `hold_s` is
/// `h = P + D`; `start` the errors when the law takes over. The steps: the hold (4.6), `V̄0`,
/// the level and its constants (§5–§6), the verdict on the decrease, the ultimate bounds, the
/// §7 checks on `{V ≤ c'}`, `c' = c(1 + 10⁻⁶)` (the level the constants were computed at, so
/// `pc.e_dot` is `ē' = √c' ė̂`), the envelope.
pub fn assemble(
    q: &TubeQuantities,
    pb: &PlantBounds,
    hold_s: f64,
    g: &DiagGains,
    w: &Weights,
    start: &Start,
) -> TubeCertificate {
    let b = &w.b;
    let lam = diag(&g.mu);
    let mhat = m_hat(&q.m_bar);
    let v0 = start_value(start, &mhat, b);
    let chain = Chain { q, pb, hold_s, g, w, hd: hold(q, pb, hold_s, g, w), p_bar: p_bar(&mhat, b) };
    let lv = chain.settle_level(v0);
    let hd = chain.hd;
    // The proof needs every free weight positive (§5); the search only makes positive ones, a
    // caller of the API might not.
    let weights_ok = w.positive();
    let decreasing = weights_ok && lv.lambda > 0.0 && lv.alpha_ok && lv.v_f.is_finite();
    // Against the level the last constants were computed for (not a level raised after them).
    let consistent = v0.max(lv.v_f) <= lv.c;
    let mut reasons: Vec<String> = decrease_reason(&lv, &hd, hold_s, consistent).into_iter().collect();
    if !weights_ok {
        reasons.push(format!("a free weight of the proof is not positive and finite (§5): {w:?}"));
    }
    let window_ok = q.h >= hold_s;
    if !window_ok {
        reasons.push(format!(
            "the model quantities' oscillations were taken over windows of {:.3} ms, shorter than the hold h = {:.3} ms (§8): recompute them for this loop",
            q.h * 1e3,
            hold_s * 1e3
        ));
    }
    let (b_min, e_bound, e_bound_per_joint, es_bound) = ultimate_bounds(q, b, lv.v_f);
    let sc = (lv.c * (1.0 + 1e-6)).sqrt();
    let tube_ok = tube_check(q, &lv.pc, sc, &mut reasons);
    let (peak, torque_limits_ok) = torque_check(q, pb, &lam, &lv.pc, sc, &mut reasons);
    let limits_ok = limits_check(q, pb, &lv.pc.e_dot, &mut reasons);
    let envelope = envelope(&lv, v0, b, b_min, &mhat, hold_s);
    let Level { c, pc, gamma, eta, beta, lambda, margin, .. } = lv;
    TubeCertificate {
        feasible: decreasing && consistent && window_ok && tube_ok && torque_limits_ok && limits_ok,
        decreasing,
        tube_ok,
        torque_limits_ok,
        consistent,
        window_ok,
        limits_ok,
        reasons,
        e_bound,
        e_bound_per_joint,
        es_bound,
        envelope,
        c_level: c,
        kappa: hd.kappa,
        gamma,
        eta,
        beta,
        lambda,
        q_margin: margin,
        hold_s,
        torque_peak: peak.iter().cloned().collect(),
        a0: pc.a0.iter().cloned().collect(),
        l0: pc.l0.iter().cloned().collect(),
        cross: cross_block(&pc.a1, &pc.a1_rest, q, b),
        a1: pc.a1,
        a2: pc.a2,
        l_mat: pc.l_mat,
        gains: g.clone(),
        weights: w.clone(),
        tube_radius: q.r.clone(),
        a_bar: pc.a_bar.iter().cloned().collect(),
        a_lim: pc.a_lim.iter().cloned().collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A one- or two-joint arm with diagonal, mild quantities (no Coriolis, no viscous friction).
    fn quantities(n: usize, h: f64) -> TubeQuantities {
        let d = |x: f64| DMatrix::from_diagonal_element(n, n, x);
        TubeQuantities {
            n,
            r: vec![0.2; n],
            p_id: vec![0.05; n],
            l_id: d(0.1),
            l_id_diag: vec![(-0.1, 0.1); n],
            d_m: d(0.05),
            d_c: d(0.01),
            b_c: d(0.01),
            c_k: vec![DMatrix::zeros(n, n); n],
            m_bar: d(1.0),
            m_inv: d(1.0),
            m_inv_psd: d(1.0),
            sigma_min: 1.0,
            g_bar: vec![5.0; n],
            phi_bar: vec![5.0; n],
            m0_bar: d(1.0),
            c0_bar: d(0.01),
            omega_phi: vec![1e-3; n],
            omega_m: d(1e-4),
            omega_c: d(1e-4),
            qd_bar: vec![0.3; n],
            qdd_bar: vec![0.2; n],
            q_range: vec![(-0.5, 0.5); n],
            h,
            guaranteed: true,
            method: "test".into(),
            refined: Vec::new(),
        }
    }

    fn plant(n: usize) -> PlantBounds {
        PlantBounds {
            f0: vec![0.05; n],
            f1: vec![0.0; n],
            friction_slope: vec![0.0; n],
            delta: vec![0.02; n],
            n_q: vec![1e-5; n],
            n_v: vec![1e-4; n],
            tau_max: vec![100.0; n],
            rate_limited: false,
            position_limits: vec![None; n],
            velocity_fault: vec![f64::INFINITY; n],
        }
    }

    fn gains(n: usize, k_a: f64, k_c: f64, mu: f64) -> DiagGains {
        DiagGains { k_a: vec![k_a; n], k_c: vec![k_c; n], mu: vec![mu; n] }
    }

    fn weights(g: &DiagGains) -> Weights {
        Weights {
            b: g.k_a.iter().zip(&g.mu).map(|(k, m)| k * m).collect(),
            d_a: g.k_a.iter().map(|k| 0.4 * k).collect(),
            d_g: g.k_a.iter().map(|k| 0.2 * k).collect(),
            z0: 3.0,
            zeta: 1.0,
            xi: 1.0,
            ell_split: [0.25, 0.25, 0.5],
            ff_absorb: None,
        }
    }

    fn at_rest(n: usize) -> Start {
        Start { e: vec![0.0; n], es: vec![0.0; n] }
    }

    const H: f64 = 1e-3;

    #[test]
    fn the_fixture_is_feasible() {
        let (q, pb, g) = (quantities(2, H), plant(2), gains(2, 20.0, 0.0, 5.0));
        let c = assemble(&q, &pb, H, &g, &weights(&g), &at_rest(2));
        assert!(c.feasible, "{:?}", c.reasons);
        assert!(c.consistent && c.window_ok && c.envelope.covered);
    }

    /// (3.1s): a joint's own stiffness `∂ID_i/∂q_i ∈ [lo, hi]` meets `b_i` with its sign in the
    /// cross term. Unsigned (`[−L, L]`) the cross block is `A1 + B` exactly, the bound without
    /// the credit; a stabilizing range (`lo > 0`, as a joint hanging under gravity has) with
    /// `b` near it shrinks the block and gives a decrease the unsigned bound cannot give; a
    /// destabilizing range (`hi < 0`) gives `b + |lo|`, no better than the unsigned bound.
    #[test]
    fn a_joints_own_stiffness_is_credited_with_its_sign() {
        let mut q = quantities(1, H);
        q.l_id = DMatrix::from_diagonal_element(1, 1, 60.0);
        q.l_id_diag = vec![(-60.0, 60.0)];
        let (pb, g) = (plant(1), gains(1, 8.0, 0.0, 2.0));
        let mut w = weights(&g);
        w.b = vec![50.0];
        let unsigned = assemble(&q, &pb, H, &g, &w, &at_rest(1));
        assert!((unsigned.cross[(0, 0)] - (unsigned.a1[(0, 0)] + 50.0)).abs() < 1e-12, "{}", unsigned.cross);
        assert!(!unsigned.decreasing, "{:?}", unsigned.reasons);
        q.l_id_diag = vec![(40.0, 60.0)];
        let signed = assemble(&q, &pb, H, &g, &w, &at_rest(1));
        // X = A1 − L + max(|50 − 40|, |50 − 60|) = A1 − 60 + 10.
        assert!((signed.cross[(0, 0)] - (signed.a1[(0, 0)] - 50.0)).abs() < 1e-12, "{}", signed.cross);
        assert!(signed.decreasing && signed.gamma > unsigned.gamma, "{:?}", signed.reasons);
        q.l_id_diag = vec![(-60.0, -40.0)];
        let adverse = assemble(&q, &pb, H, &g, &w, &at_rest(1));
        assert!((adverse.cross[(0, 0)] - (adverse.a1[(0, 0)] + 50.0)).abs() < 1e-12);
        assert!(!adverse.decreasing);
        // The inequality itself: e_s (b − J) e ≤ |e_s| max(|b − lo|, |b − hi|) |e| for J ∈ [lo, hi].
        let (lo, hi, b) = (40.0f64, 60.0f64, 50.0f64);
        let x = (b - lo).abs().max((b - hi).abs());
        for k in 0..1000 {
            let t = k as f64 / 999.0;
            let j = lo + (hi - lo) * t;
            let (es, e) = ((t * 7.3).sin(), (t * 3.1).cos());
            assert!(es * (b - j) * e <= es.abs() * x * e.abs() + 1e-12);
        }
    }

    #[test]
    fn a_weight_that_is_not_positive_voids_the_certificate() {
        // A negative z2 would add D_F/(2|z2|) with the wrong sign and shrink c_W; a zero split
        // weight would make its factor infinite: the proof needs them positive (§5).
        let (q, pb, g) = (quantities(2, H), plant(2), gains(2, 20.0, 0.0, 5.0));
        let bad = [
            Weights { z0: -3.0, ..weights(&g) },
            Weights { ff_absorb: Some((-1.0, 1.0)), ..weights(&g) },
            Weights { ell_split: [0.0, 0.5, 0.5], ..weights(&g) },
            Weights { zeta: f64::NAN, ..weights(&g) },
        ];
        for w in bad {
            let c = assemble(&q, &pb, H, &g, &w, &at_rest(2));
            assert!(!c.feasible && !c.decreasing, "{w:?}");
            assert!(c.reasons.iter().any(|r| r.contains("not positive")), "{:?}", c.reasons);
        }
    }

    #[test]
    fn a_level_that_never_settles_is_not_consistent() {
        // A large nominal inertia makes ℓ0 ∋ M̄0Λhā grow with the level (ā ∝ √c, a torque limit
        // too high to cap it): V_f(c) > c at every level of the 60 rounds. The level reported is
        // the one the last constants were computed at, and the bounds exceed it (before: the
        // level had just been raised past V_f, and the check passed).
        let mut q = quantities(1, H);
        q.m0_bar = DMatrix::from_diagonal_element(1, 1, 50.0);
        let mut pb = plant(1);
        pb.tau_max = vec![1e30];
        let g = gains(1, 20.0, 0.0, 5.0);
        let c = assemble(&q, &pb, H, &g, &weights(&g), &at_rest(1));
        assert!(c.decreasing && c.envelope.v_f.is_finite(), "{:?}", c.reasons);
        assert!(c.envelope.v_f > c.c_level, "V_f = {} vs c = {}", c.envelope.v_f, c.c_level);
        assert!(!c.consistent && !c.feasible);
        assert!(c.reasons.iter().any(|r| r.contains("no consistent level")), "{:?}", c.reasons);
        // The §7 checks are made at that level: the reach reported is √(2c'/b).
        let reach = (2.0 * c.c_level * (1.0 + 1e-6) / c.weights.b[0]).sqrt();
        assert!(c.reasons.iter().any(|r| r.contains(&format!("|e| = {reach:.4} rad"))), "{reach} {:?}", c.reasons);
    }

    #[test]
    fn the_constants_hold_slightly_above_the_level() {
        // Start errors dominate (V̄0 > V_f): the level is V̄0 itself, and the constants must hold
        // on {V ≤ c'}, c' = c(1 + 10⁻⁶), not only on {V ≤ c} (before: computed at c).
        let (q, pb, g) = (quantities(2, H), plant(2), gains(2, 20.0, 0.0, 5.0));
        let w = weights(&g);
        let start = Start { e: vec![0.01, 0.01], es: vec![0.05, 0.05] };
        let c = assemble(&q, &pb, H, &g, &w, &start);
        assert!(c.feasible, "{:?}", c.reasons);
        assert!(c.envelope.v0 > c.envelope.v_f && c.c_level == c.envelope.v0);
        // Accepted only with max(V̄0, V_f) ≤ c, no slack above it.
        assert!(c.envelope.v0.max(c.envelope.v_f) <= c.c_level);
        let above = pieces(&q, &pb, H, &g, &w.b, c.c_level * (1.0 + 1e-6), false);
        for i in 0..2 {
            assert!(above.a_bar[i] < above.a_lim[i], "the law-based ā is the one that binds");
            assert!(c.a_bar[i] >= above.a_bar[i], "ā = {} below ā(c') = {}", c.a_bar[i], above.a_bar[i]);
            assert!(c.l0[i] >= above.l0[i]);
        }
    }

    /// The iteration `assemble` used for α before the bisection.
    fn old_alpha(rate: f64, eta: f64, tau: f64) -> (f64, f64) {
        let mut alpha = (rate - eta).max(0.0);
        for _ in 0..50 {
            alpha = ((rate - (alpha * tau).exp() * eta) * (1.0 - 1e-9)).max(0.0);
        }
        (alpha, rate - (alpha * tau).exp() * eta)
    }

    #[test]
    fn the_decay_rate_lies_below_lambda_p() {
        let f = |a: f64, r: f64, eta: f64, tau: f64| a - (1.0 - 1e-9) * (r - (a * tau).exp() * eta);
        // hηe^(αh) ≈ 0.98 near the fixed point: the old iteration alternates slowly and stops
        // on the wrong side, α > λ_p; hηe^(αh) ≈ 9: it oscillates between 0 and r − η, leaving
        // λ_p < 0 although α ≈ 5 decays.
        for (r, eta, tau) in [(108.0, 98.0 / 0.1f64.exp(), 0.01), (1000.0, 900.0, 0.01)] {
            let (a_old, lp_old) = old_alpha(r, eta, tau);
            assert!(!(a_old > 0.0 && a_old < lp_old), "the old iteration happened to work: {a_old} {lp_old}");
            let (a, lp) = decay_rate(r, eta, tau).expect("a decay rate exists");
            assert!(a > 0.0 && a < lp, "{a} {lp}");
            assert!(f(a, r, eta, tau) <= 0.0 && f(a, r, eta, tau) > -1e-9 * r, "not the fixed point: {a}");
        }
        // No decay without r > η.
        assert!(decay_rate(1.0, 1.0, 0.01).is_none());
        assert!(decay_rate(1.0, f64::INFINITY, 0.01).is_none());
        assert!(decay_rate(f64::NEG_INFINITY, 0.0, 0.01).is_none());
    }

    #[test]
    fn the_neumann_tail_bounds_the_rest_of_the_series() {
        // G swaps the components: Gʲx alternates between them, and after 200 terms the last one
        // has a zero second component, while the second component's remaining sum is not small
        // (r = 0.998: 0.998²⁰⁰ ≈ 0.67). The result must bound (I − G)⁻¹x componentwise.
        let a = 0.998;
        let g = DMatrix::from_row_slice(2, 2, &[0.0, a, a, 0.0]);
        let x = DVector::from_row_slice(&[1.0, 0.0]);
        let exact = DVector::from_row_slice(&[1.0, a]) / (1.0 - a * a);
        let got = neumann(&g, &x).unwrap();
        for i in 0..2 {
            assert!(got[i] >= exact[i], "component {i}: {} < {}", got[i], exact[i]);
        }
        // A contraction that converges: the tail is negligible and the sum close to exact.
        let g = DMatrix::from_row_slice(2, 2, &[0.1, 0.2, 0.3, 0.1]);
        let x = DVector::from_row_slice(&[1.0, 2.0]);
        let exact = (DMatrix::identity(2, 2) - &g).try_inverse().unwrap() * &x;
        let got = neumann(&g, &x).unwrap();
        for i in 0..2 {
            assert!(got[i] >= exact[i] && got[i] <= exact[i] * (1.0 + 1e-9), "{} vs {}", got[i], exact[i]);
        }
    }

    #[test]
    fn oscillations_over_a_shorter_window_than_the_hold_are_refused() {
        let (pb, g) = (plant(2), gains(2, 20.0, 0.0, 5.0));
        let c = assemble(&quantities(2, H / 2.0), &pb, H, &g, &weights(&g), &at_rest(2));
        assert!(!c.window_ok && !c.feasible);
        assert!(c.reasons.iter().any(|r| r.contains("oscillations")), "{:?}", c.reasons);
        let c = assemble(&quantities(2, 2.0 * H), &pb, H, &g, &weights(&g), &at_rest(2));
        assert!(c.window_ok && c.feasible, "{:?}", c.reasons);
    }

    #[test]
    fn the_torque_limit_bound_of_the_acceleration_is_exported() {
        // No Coriolis, no viscous friction: ā_lim = N̄(τ_max + Ḡ + f0 + δ) + b̄2, whatever the law.
        let (q, pb) = (quantities(2, H), plant(2));
        for k_a in [5.0, 20.0] {
            let g = gains(2, k_a, 0.0, 5.0);
            let c = assemble(&q, &pb, H, &g, &weights(&g), &at_rest(2));
            for i in 0..2 {
                assert!((c.a_lim[i] - (100.0 + 5.0 + 0.05 + 0.02 + 0.2)).abs() < 1e-9, "{:?}", c.a_lim);
                assert!(c.a_bar[i] < c.a_lim[i]);
            }
        }
    }

    #[test]
    fn the_absorbed_feedforward_young_bound_holds_and_is_tight_enough() {
        // (5.9): uᵀA|z| ≤ (1/2z2) uᵀD_F u + (z2/2) zᵀK̄z, D_F = diag_i(Σ_j A_ij a_j/k̄_j),
        // a_j = Σ_i A_ij, for nonnegative A, u, |z|; half of D_F is not enough.
        let a = DMatrix::from_row_slice(2, 2, &[3.0, 0.5, 0.4, 0.3]);
        let kb = [80.0, 6.0];
        let col: Vec<f64> = (0..2).map(|j| a.column(j).sum()).collect();
        let d_f: Vec<f64> = (0..2).map(|i| (0..2).map(|j| a[(i, j)] * col[j] / kb[j]).sum()).collect();
        let mut violated_half = false;
        for z2 in [0.1, 1.0, 7.0] {
            for (u0, u1, z0, z1) in
                [(1.0, 0.0, 1.0, 0.0), (0.2, 1.0, 0.7, 0.05), (1.0, 1.0, 1.0, 1.0), (0.0, 2.0, 0.0, 3.0)]
            {
                let (u, z) = ([u0, u1], [z0, z1]);
                let lhs: f64 = (0..2).map(|i| (0..2).map(|j| u[i] * a[(i, j)] * z[j]).sum::<f64>()).sum();
                let qz: f64 = (0..2).map(|j| kb[j] * z[j] * z[j]).sum();
                let rhs = |f: f64| (0..2).map(|i| f * d_f[i] * u[i] * u[i]).sum::<f64>() / (2.0 * z2) + z2 / 2.0 * qz;
                assert!(lhs <= rhs(1.0) + 1e-12, "z2 {z2} u {u:?} z {z:?}: {lhs} > {}", rhs(1.0));
                // The optimal z for this u makes the half D_F fail.
                let zs: Vec<f64> =
                    (0..2).map(|j| (0..2).map(|i| u[i] * a[(i, j)]).sum::<f64>() / (z2 * kb[j])).collect();
                let lhs_s: f64 = (0..2).map(|i| (0..2).map(|j| u[i] * a[(i, j)] * zs[j]).sum::<f64>()).sum();
                let qs: f64 = (0..2).map(|j| kb[j] * zs[j] * zs[j]).sum();
                let half = (0..2).map(|i| 0.5 * d_f[i] * u[i] * u[i]).sum::<f64>() / (2.0 * z2) + z2 / 2.0 * qs;
                violated_half |= lhs_s > half + 1e-12;
            }
        }
        assert!(violated_half, "half of D_F should not bound the product");
        // In the certificate: ℓ0 loses M̄0Λhā, the window gains M̄0Λ²h, the functional's ψ grows.
        let mut q = quantities(1, H);
        q.m0_bar = DMatrix::from_diagonal_element(1, 1, 50.0);
        let mut pb = plant(1);
        pb.tau_max = vec![1e30];
        let g = gains(1, 20.0, 0.0, 5.0);
        let mut w = weights(&g);
        let old = assemble(&q, &pb, H, &g, &w, &at_rest(1));
        assert!(!old.consistent, "the fixture of a_level_that_never_settles_is_not_consistent");
        w.ff_absorb = Some((3.0, 4.0));
        let pc = pieces(&q, &pb, H, &g, &w.b, 1e-3, true);
        let pc0 = pieces(&q, &pb, H, &g, &w.b, 1e-3, false);
        assert!(pc.l0[0] < pc0.l0[0] && pc.g_l[0] > pc0.g_l[0]);
        let hd = hold(&q, &pb, H, &g, &w);
        let mut w0 = w.clone();
        w0.ff_absorb = None;
        assert!(hd.psi > hold(&q, &pb, H, &g, &w0).psi && hd.d_f[0] > 0.0);
        let new = assemble(&q, &pb, H, &g, &w, &at_rest(1));
        assert!(new.l0[0] < old.l0[0], "{} vs {}", new.l0[0], old.l0[0]);
    }

    #[test]
    fn the_split_of_the_rate_bound_is_normalized() {
        // (5.5): (a + b + c)² ≤ a²/w_0 + b²/w_x + c²/w_g needs w_0 + w_x + w_g ≤ 1. At a = b = c
        // the split (½, ½, ½) taken as it stands would give 6a² < 9a²; normalized, 9a².
        let w = |s: [f64; 3]| Weights {
            b: vec![],
            d_a: vec![],
            d_g: vec![],
            z0: 1.0,
            zeta: 1.0,
            xi: 1.0,
            ell_split: s,
            ff_absorb: None,
        };
        let lhs = 9.0f64;
        let raw: f64 = [0.5, 0.5, 0.5].iter().map(|x| 1.0 / x).sum();
        assert!(raw < lhs, "the unnormalized split is violated");
        let f = w([0.5, 0.5, 0.5]).ell_factors();
        assert!(f.iter().sum::<f64>() >= lhs - 1e-12, "{f:?}");
        assert_eq!(w([0.25, 0.25, 0.5]).ell_factors(), [4.0, 4.0, 2.0]);
        // Any split with sum ≤ 1 bounds (a + b + c)² for nonnegative a, b, c.
        for s in [[0.1, 0.8, 0.1], [0.6, 0.2, 0.2], [0.2, 0.3, 0.4]] {
            let f = w(s).ell_factors();
            for (a, b, c) in [(1.0, 0.0, 0.0), (0.3, 2.0, 0.5), (1.0, 1.0, 1.0), (0.0, 0.1, 5.0)] {
                let l: f64 = a + b + c;
                assert!(l * l <= f[0] * a * a + f[1] * b * b + f[2] * c * c + 1e-12, "{s:?} {a} {b} {c}");
            }
        }
        assert!(w([0.0, 0.5, 0.5]).ell_factors()[0].is_infinite());
    }

    #[test]
    fn the_viscous_frictions_smallest_slope_is_credited_in_the_decrease() {
        // (3.8): A2^V = A2 − F1 − diag(s). A viscous friction of slope in [2.4, 3] against
        // k_a = 4: without the credit its +F1 in A2 leaves no decrease; crediting s makes it one.
        let q = quantities(1, H);
        let mut pb = plant(1);
        pb.f1 = vec![3.0];
        let g = gains(1, 4.0, 0.0, 5.0);
        let w = weights(&g);
        let plain = assemble(&q, &pb, H, &g, &w, &at_rest(1));
        assert!(!plain.decreasing, "{:?}", plain.reasons);
        pb.friction_slope = vec![2.4];
        let pc = pieces(&q, &pb, H, &g, &w.b, 1e-3, false);
        assert!((pc.a2_v[(0, 0)] - (pc.a2[(0, 0)] - 3.0 - 2.4)).abs() < 1e-12);
        let credited = assemble(&q, &pb, H, &g, &w, &at_rest(1));
        assert!(credited.decreasing && credited.gamma > plain.gamma, "{:?}", credited.reasons);
        // The bound of |ℓ| (the rate of e_s, ā) keeps the whole F1: the reported A2 is unchanged.
        assert_eq!(credited.a2, plain.a2);
    }

    #[test]
    fn the_envelope_carries_the_level_and_the_functionals_weight() {
        let (q, pb, g) = (quantities(2, H), plant(2), gains(2, 20.0, 40.0, 5.0));
        let c = assemble(&q, &pb, H, &g, &weights(&g), &at_rest(2));
        assert!(c.feasible, "{:?}", c.reasons);
        let env = c.envelope;
        assert!(env.c_level == c.c_level && env.covered && env.w_coef > 0.0);
        // W weighs K̄ = K_a + (ρ + ‖n_q‖)²K_c (5.4), not K_a.
        let rho = (2.0 * 0.2f64 * 0.2).sqrt() + (2.0 * 1e-10f64).sqrt();
        let k_bar = 20.0 + rho * rho * 40.0;
        for i in 0..2 {
            assert!((env.k_bar[i] - k_bar).abs() < 1e-9 * k_bar, "{} vs {k_bar}", env.k_bar[i]);
        }
        assert!((env.w0_of(&[1.0, 2.0]) - env.w_coef * k_bar * 5.0).abs() < 1e-12 * k_bar);
        // Re-basing adds W̄0 and tests the level.
        let mut e = env;
        e.rebase(&[0.0, 0.0], &[0.0, 0.0], &[1.0, 2.0]);
        assert!((e.v0 - env.w_coef * k_bar * 5.0).abs() < 1e-15 && e.covered == (e.v0 <= c.c_level));
        e.rebase(&[0.15, 0.0], &[0.0, 0.0], &[0.0, 0.0]);
        assert!(e.v0 > c.c_level && !e.covered);
    }
}
