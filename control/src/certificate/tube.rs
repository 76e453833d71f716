//! The sampled-data tube certificate (`sampled-tube`): from the model quantities of a tube
//! ([`TubeQuantities`]), the plant's declared bounds, the loop's timing and the gains, the chain
//! of DERIVATION.md §3–§7 — `a0, A1, A2` (3.7), the hold `δ0, H_s, H_e` (4.4), the quadratic
//! form `Q̃` and `γ, η, β` (6.1), the decay `α`, `V_f`, the envelope — and the checks that close
//! the argument (tube invariance, torque limits). Pure arithmetic: the expensive part, the model
//! quantities, is computed once per tube in `quantities.rs`; the gain design calls
//! [`assemble`] many times.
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
}

/// The plant's declared bounds, per joint.
#[derive(Clone, Debug, PartialEq)]
pub struct PlantBounds {
    /// `|τ_f,i(q̇)| ≤ f0_i + f1_i |q̇_i|` (N·m, N·m·s/rad).
    pub f0: Vec<f64>,
    /// See `f0`.
    pub f1: Vec<f64>,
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
    /// `z0 > 0`: `e_sᵀK_a z ≤ (1/2z0) e_sᵀK_a e_s + (z0/2) zᵀK_a z`.
    pub z0: f64,
    /// `ζ > 0`: the split of `(K_a(z − e_s) + ℓ)ᵀ𝒩(…)`.
    pub zeta: f64,
    /// `ξ > 0`: the split of `(z − e_s)ᵀK_a(z − e_s)`.
    pub xi: f64,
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
    pub b: [f64; dynamics::MAX_JOINTS],
    /// Diagonal of `M̂`, for `V̄0` from the errors at activation.
    pub m_hat_diag: [f64; dynamics::MAX_JOINTS],
    /// `c_W h²/2`: the functional `W` at activation is at most this times
    /// `Σ k_a,i sup|ė_s,i|²` over the window before it (zero when the law acts from the start).
    pub w_coef: f64,
    /// `k_a,i`, for `W` at activation.
    pub k_a: [f64; dynamics::MAX_JOINTS],
}

impl TubeEnvelope {
    /// `W̄0` from a bound of `|ė_s|` per joint over the window before activation (§6).
    pub fn w0_of(&self, es_rate: &[f64]) -> f64 {
        let mut w = 0.0;
        for i in 0..self.n.min(es_rate.len()) {
            w += self.k_a[i] * es_rate[i] * es_rate[i];
        }
        self.w_coef * w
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
    /// The level the bounds were computed at (`≥ max(V̄0, V_f)`), J.
    pub c_level: f64,
    /// `κ = h λmax(K_a^½ 𝒩̄ K_a^½)`: the hold against the gains and inertias.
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
    /// `ā`: the a-priori bound of the acceleration error on the certified set (rad/s²), §4.
    pub a_bar: Vec<f64>,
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
    a2: DMatrix<f64>,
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
    // The tail beyond the last term: at most r/(1 − r) of it, added.
    Some(acc.map(|v| v * (1.0 + 1e-12) + 1e-300) + term * (r / (1.0 - r)))
}

fn pieces(q: &TubeQuantities, pb: &PlantBounds, h: f64, g: &DiagGains, b: &[f64], c: f64) -> Pieces {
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
    let a1 = &q.l_id + &q.d_m * &lam * &lam + &q.d_c * &lam + &q.b_c * &lam + &rmat * &lam + &f1 * &lam;
    let a2 = &q.d_m * &lam + &q.b_c + &rmat + &f1;
    // §4: noise, the held feedforward, the robust term's share of the held feedback.
    let n_s = vecd(&pb.n_v) + &lam * vecd(&pb.n_q);
    let k_bar = DVector::from_fn(n, |i, _| g.k_a[i] + (rho + nq_norm).powi(2) * g.k_c[i]);
    let kc_fb = diag(&(0..n).map(|i| (rho + nq_norm).powi(2) * g.k_c[i]).collect::<Vec<_>>());
    let v_bar = vecd(&q.qd_bar) + &e_dot;
    let mut c_q = DMatrix::zeros(n, n);
    for k in 0..n {
        c_q += &q.c_k[k] * v_bar[k];
    }
    let e_edot = &q.omega_m * &lam + &q.c0_bar * &lam * h;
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
        None => a_lim,
    };
    let l0 = l0_of(&a_bar);
    Pieces { a0, a1, a2, l0, l_mat, g_l, s_hat, e_hat, e_dot, k_bar, a_bar }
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

/// Assembles the certificate for the gains and weights (DERIVATION.md §3–§7). `hold_s` is
/// `h = P + D`; `start` the errors when the law takes over.
pub fn assemble(
    q: &TubeQuantities,
    pb: &PlantBounds,
    hold_s: f64,
    g: &DiagGains,
    w: &Weights,
    start: &Start,
) -> TubeCertificate {
    let n = q.n;
    let b = &w.b;
    let lam = diag(&g.mu);
    let mhat = m_hat(&q.m_bar);
    let p_bar = {
        let mut p = DMatrix::zeros(2 * n, 2 * n);
        p.view_mut((0, 0), (n, n)).copy_from(&(&mhat * 0.5));
        for i in 0..n {
            p[(n + i, n + i)] = 0.5 * b[i];
        }
        p
    };
    // The hold (DERIVATION.md §5): θ = λmax(K_a^½ 𝒩̄ K_a^½) bounds λmax(M^(−½)K_a M^(−½)) on
    // the tube (𝒩̄ ≥ |𝒩_j| entrywise, 𝒩_j ⪰ M⁻¹), κ = hθ; D_N = diag(row sums of 𝒩̄) majorises
    // the quadratic form of 𝒩̄ on nonnegative vectors.
    // The hold's z enters with K_R = K_a + K_c‖ẽ_k‖² ≤ K̄ (the robust term's share included).
    let rho_t = norm(&q.r) + norm(&pb.n_q);
    let k_bar0 = DVector::from_fn(n, |i, _| g.k_a[i] + rho_t * rho_t * g.k_c[i]);
    let ksq = DMatrix::from_diagonal(&k_bar0.map(|k| k.sqrt()));
    let kn = &ksq * &q.m_inv_psd * &ksq;
    let theta = ((&kn + kn.transpose()) * 0.5).symmetric_eigenvalues().max().max(0.0) * (1.0 + 1e-9);
    let kappa = hold_s * theta;
    let (z0, zeta, xi) = (w.z0, w.zeta, w.xi);
    let psi = kappa * kappa * (1.0 + zeta) * (1.0 + 1.0 / xi);
    let d_n = DVector::from_fn(n, |i, _| q.m_inv_psd.row(i).sum());
    let dn = DMatrix::from_diagonal(&d_n);
    let v0 = 0.5 * (vecd(&start.es).transpose() * &mhat * vecd(&start.es))[(0, 0)]
        + 0.5 * (0..n).map(|i| b[i] * start.e[i] * start.e[i]).sum::<f64>();
    let mut reasons = Vec::new();
    // The remaining window terms (the held feedforward, the robust term) refer to the state the
    // acting torque was computed from: a window of h.
    let tau_bar = hold_s;
    // The level c (the bounds hold on {V_K ≤ c}; consistent once max(V̄0, V_f(c)) ≤ c) and the
    // functional's decay weight γ_W (≤ the form's γ; the rate is min(γ, γ_W) − pη).
    let mut c = v0.max(1e-12);
    let mut gamma_w = 0.0f64;
    let mut last = None;
    let mut cw_last = f64::INFINITY;
    let mut margin = f64::NEG_INFINITY;
    for _ in 0..60 {
        let pc = pieces(q, pb, hold_s, g, b, c);
        let denom = (-gamma_w * hold_s).exp() - psi;
        let cw = if denom > 0.0 { z0 * hold_s / 2.0 / denom } else { f64::INFINITY };
        cw_last = cw;
        // (5.6): the share of K_a the hold takes, and the coefficient of |ℓ|ᵀD_N|ℓ|.
        let damp = 1.0 / (2.0 * z0) + cw * hold_s * theta * theta * (1.0 + zeta) * (1.0 + xi);
        let kl = cw * hold_s * theta * (1.0 + 1.0 / zeta);
        // (5.7) Q̃ = [[K_a(1 − damp) − sym(A2) − ½(D_a + D_g), −½(A1 + B)], [·, BΛ]] − 4 kl Lᵀ D_N L.
        let mut qt = DMatrix::zeros(2 * n, 2 * n);
        let a2s = (&pc.a2 + pc.a2.transpose()) * 0.5;
        for i in 0..n {
            for j in 0..n {
                let kd = if i == j { g.k_a[i] - damp * pc.k_bar[i] - 0.5 * w.d_a[i] - 0.5 * w.d_g[i] } else { 0.0 };
                qt[(i, j)] = kd - a2s[(i, j)];
                let off = -0.5 * (pc.a1[(i, j)] + if i == j { b[i] } else { 0.0 });
                qt[(i, n + j)] = off;
                qt[(n + j, i)] = off;
            }
            qt[(n + i, n + i)] = b[i] * g.mu[i];
        }
        let lnl = pc.l_mat.transpose() * &dn * &pc.l_mat;
        let qt = qt - lnl * (4.0 * kl);
        let gamma = if cw.is_finite() {
            min_generalized_eigenvalue(&qt, &p_bar).unwrap_or(f64::NEG_INFINITY)
        } else {
            f64::NEG_INFINITY
        };
        // Scale-free distance from Q̃ ≻ 0: λ_min of Q̃ scaled to a unit diagonal.
        margin = if cw.is_finite() { unit_diagonal_min_eigenvalue(&qt) } else { -1e3 - psi };
        let gl = &pc.g_l;
        let eta = 0.5 * (0..n).map(|i| gl[i] * gl[i] / w.d_g[i]).sum::<f64>()
            + 2.0 * kl * (gl.transpose() * &dn * gl)[(0, 0)];
        let l0 = &pc.l0;
        let beta = 0.5 * (0..n).map(|i| l0[i] * l0[i] / w.d_a[i]).sum::<f64>()
            + 4.0 * kl * (l0.transpose() * &dn * l0)[(0, 0)];
        let rate = gamma.min(gamma_w.max(0.0));
        let lambda = gamma - eta;
        // α = (1 − 1e-9)(min(γ, γ_W) − e^{ατ̄} η): a fixed point, decreasing in α on the right.
        let mut alpha = (rate - eta).max(0.0);
        for _ in 0..50 {
            alpha = ((rate - (alpha * tau_bar).exp() * eta) * (1.0 - 1e-9)).max(0.0);
        }
        let lambda_p = rate - (alpha * tau_bar).exp() * eta;
        let v_f = if lambda_p > 0.0 && alpha > 0.0 { beta / lambda_p } else { f64::INFINITY };
        let need = v0.max(v_f);
        let settled_w = gamma_w >= gamma * (1.0 - 1e-6) || gamma <= 0.0;
        last = Some((pc, gamma, eta, beta, lambda, alpha, v_f));
        // First settle the functional's weight on the form's γ (a few steps: e^{−γh} ≈ 1).
        if !settled_w {
            gamma_w = gamma.max(0.0);
            continue;
        }
        if !(need.is_finite()) {
            break;
        }
        if need <= c * (1.0 + 1e-12) {
            break;
        }
        c = need * 1.0001;
    }
    let (pc, gamma, eta, beta, lambda, alpha, v_f) = last.expect("one iteration");
    let decreasing = lambda > 0.0 && alpha > 0.0 && v_f.is_finite();
    let consistent = v0.max(v_f) <= c * (1.0 + 1e-9);
    if !cw_last.is_finite() {
        reasons.push(format!(
            "the hold is too long for these gains: κ = h·λmax(K_a^½ M⁻¹ K_a^½) = {kappa:.3} (h = {:.2} ms) leaves no room for the functional (κ²(1 + ζ)(1 + 1/ξ) = {psi:.3} ≥ 1): lower k_a on the light joints",
            hold_s * 1e3
        ));
    } else if !decreasing {
        reasons.push(format!(
            "no Lyapunov decrease: γ − η = {gamma:.4} − {eta:.4} = {lambda:.4} ≤ 0 (γ: the gains against the couplings A1, A2 and the hold's share of K_a at κ = {kappa:.3}; η: the window terms)"
        ));
    } else if !consistent {
        reasons.push("the bounds grow faster than the level they are computed at (no consistent level)".into());
    }
    let b_min = b.iter().cloned().fold(f64::INFINITY, f64::min);
    let e_bound = (2.0 * v_f / b_min).sqrt();
    let e_bound_per_joint: Vec<f64> = b.iter().map(|bi| (2.0 * v_f / bi).sqrt()).collect();
    let m_hat_sum: f64 = (0..n).map(|i| q.m_inv[(i, i)]).sum();
    let es_bound = (2.0 * v_f * m_hat_sum).sqrt().min(if q.sigma_min > 0.0 {
        (2.0 * v_f / q.sigma_min).sqrt()
    } else {
        f64::INFINITY
    });
    // §7: tube invariance, torque, joint and velocity limits on {V ≤ c'}, c' = c (1 + 1e-6).
    let sc = (c * (1.0 + 1e-6)).sqrt();
    let e_dot = &pc.e_dot * (1.0 + 1e-6f64).sqrt();
    let mut tube_ok = true;
    for i in 0..n {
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
    let n_s = vecd(&pb.n_v) + &lam * vecd(&pb.n_q);
    let peak = vecd(&q.phi_bar)
        + &q.m0_bar * &lam * (&e_dot + vecd(&pb.n_v))
        + &q.c0_bar * &lam * (&pc.e_hat * sc + vecd(&pb.n_q))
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
    let mut limits_ok = true;
    for i in 0..n {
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
    let mut env = TubeEnvelope {
        v_f,
        v0,
        alpha,
        b_min,
        n,
        b: [0.0; dynamics::MAX_JOINTS],
        m_hat_diag: [0.0; dynamics::MAX_JOINTS],
        w_coef: if cw_last.is_finite() { cw_last * hold_s * hold_s / 2.0 } else { 0.0 },
        k_a: [0.0; dynamics::MAX_JOINTS],
    };
    for i in 0..n {
        env.b[i] = b[i];
        env.m_hat_diag[i] = mhat.row(i).sum();
        env.k_a[i] = g.k_a[i];
    }
    TubeCertificate {
        feasible: decreasing && consistent && tube_ok && torque_limits_ok && limits_ok,
        decreasing,
        tube_ok,
        torque_limits_ok,
        limits_ok,
        reasons,
        e_bound,
        e_bound_per_joint,
        es_bound,
        envelope: env,
        c_level: c,
        kappa,
        gamma,
        eta,
        beta,
        lambda,
        q_margin: margin,
        hold_s,
        torque_peak: peak.iter().cloned().collect(),
        a0: pc.a0.iter().cloned().collect(),
        l0: pc.l0.iter().cloned().collect(),
        a1: pc.a1,
        a2: pc.a2,
        l_mat: pc.l_mat,
        gains: g.clone(),
        weights: w.clone(),
        tube_radius: q.r.clone(),
        a_bar: pc.a_bar.iter().cloned().collect(),
    }
}
