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

/// The free weights of the proof: `B` of V and the Young weights `D_a`, `D_g` (all diagonal).
#[derive(Clone, Debug, PartialEq)]
pub struct Weights {
    /// `b_i` (N·m/rad).
    pub b: Vec<f64>,
    /// `d_a,i`.
    pub d_a: Vec<f64>,
    /// `d_g,i`.
    pub d_g: Vec<f64>,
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
}

impl TubeEnvelope {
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
    /// `γ, η, β, λ_1, α`.
    pub gamma: f64,
    /// `η`.
    pub eta: f64,
    /// `β`.
    pub beta: f64,
    /// `λ_1 = γ − η`.
    pub lambda: f64,
    /// The loop's hold `h = P + D` (s).
    pub hold_s: f64,
    /// Per joint: the largest torque the law can ask for on the certified set (N·m).
    pub torque_peak: Vec<f64>,
    /// `a0` (3.7), N·m.
    pub a0: Vec<f64>,
    /// `δ0` (4.4), N·m.
    pub delta0: Vec<f64>,
    /// `A1` (3.7), N·m/rad.
    pub a1: DMatrix<f64>,
    /// `A2` (3.7), N·m·s/rad.
    pub a2: DMatrix<f64>,
    /// `H_s` (4.4).
    pub h_s: DMatrix<f64>,
    /// `H_e` (4.4).
    pub h_e: DMatrix<f64>,
    /// The gains.
    pub gains: DiagGains,
    /// The weights.
    pub weights: Weights,
    /// Tube radii (rad).
    pub tube_radius: Vec<f64>,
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

/// The pieces of §3–§4 at level `c` (J): `a0, A1, A2, δ0, H_s, H_e`, the level-set extents
/// `ŝ, ê`, and the velocity bound `ē`.
struct Pieces {
    a0: DVector<f64>,
    a1: DMatrix<f64>,
    a2: DMatrix<f64>,
    delta0: DVector<f64>,
    h_s: DMatrix<f64>,
    h_e: DMatrix<f64>,
    s_hat: DVector<f64>,
    e_hat: DVector<f64>,
    e_dot: DVector<f64>,
    k_bar: DVector<f64>,
}

fn pieces(q: &TubeQuantities, pb: &PlantBounds, h: f64, g: &DiagGains, b: &[f64], c: f64) -> Pieces {
    let n = q.n;
    let lam = diag(&g.mu);
    let ka = diag(&g.k_a);
    let f1 = diag(&pb.f1);
    let rho = norm(&q.r);
    let nq_norm = norm(&pb.n_q);
    // Level-set extents (§6): |e_s| ≤ √c ŝ, |e| ≤ √c ê, ē = √c (ŝ + Λê).
    let s_hat = DVector::from_fn(n, |i, _| (2.0 * q.m_inv[(i, i)]).sqrt());
    let e_hat = DVector::from_fn(n, |i, _| (2.0 / b[i]).sqrt());
    let e_dot = (&s_hat + &lam * &e_hat) * c.sqrt();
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
    // §4: noise.
    let n_s = vecd(&pb.n_v) + &lam * vecd(&pb.n_q);
    let kc_noise = (2.0 * rho + nq_norm) * nq_norm;
    let nu0 = &q.m0_bar * &lam * vecd(&pb.n_v)
        + &q.c0_bar * &lam * vecd(&pb.n_q)
        + &ka * &n_s
        + DVector::from_fn(n, |i, _| g.k_c[i] * (kc_noise + rho * rho) * n_s[i]);
    let n_mat = diag(&g.k_c.iter().map(|k| k * kc_noise).collect::<Vec<_>>());
    // K̄ = K_a + (ρ + ‖n_q‖)² K_c, K_h = h (K_a + ρ² K_c).
    let k_bar = DVector::from_fn(n, |i, _| g.k_a[i] + (rho + nq_norm).powi(2) * g.k_c[i]);
    let k_h = diag(&(0..n).map(|i| h * (g.k_a[i] + rho * rho * g.k_c[i])).collect::<Vec<_>>());
    // C̄_q = Σ_k (b̄1_k + ē_k) C̄_k.
    let v_bar = vecd(&q.qd_bar) + &e_dot;
    let mut c_q = DMatrix::zeros(n, n);
    for k in 0..n {
        c_q += &q.c_k[k] * v_bar[k];
    }
    // ā = N̄ (τ_max + Σ_k v̄_k C̄_k v̄ + Ḡ + f0 + F1 v̄ + δ) + b̄2.
    let a_bar = &q.m_inv
        * (vecd(&pb.tau_max) + &c_q * &v_bar + vecd(&q.g_bar) + vecd(&pb.f0) + &f1 * &v_bar + vecd(&pb.delta))
        + vecd(&q.qdd_bar);
    // ε0, E_ė, E_e.
    let eps0 = &q.m0_bar * &lam * vecd(&pb.n_v)
        + &q.c0_bar * &lam * vecd(&pb.n_q)
        + vecd(&q.omega_phi)
        + &q.m0_bar * &lam * &a_bar * h;
    let e_edot = &q.omega_m * &lam + &q.c0_bar * &lam * h;
    let e_e = &q.omega_c * &lam;
    let kb = DMatrix::from_diagonal(&k_bar);
    // (4.4)
    let edot_norm = e_dot.norm();
    let delta0 =
        &nu0 + vecd(&q.omega_phi) + &q.m0_bar * &lam * &a_bar * h + &k_h * &q.m_inv * (&a0 + &eps0 + &kb * &n_s);
    let h_s = &n_mat
        + &e_edot
        + diag(&g.k_c.iter().map(|k| 2.0 * rho * h * k * edot_norm).collect::<Vec<_>>())
        + &k_h * &q.m_inv * (&a2 + &c_q + &kb + &e_edot);
    let h_e = &e_edot * &lam + &e_e + &k_h * &q.m_inv * (&a1 + &e_edot * &lam + &e_e);
    Pieces { a0, a1, a2, delta0, h_s, h_e, s_hat, e_hat, e_dot, k_bar }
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
    let v0 = 0.5 * (vecd(&start.es).transpose() * &mhat * vecd(&start.es))[(0, 0)]
        + 0.5 * (0..n).map(|i| b[i] * start.e[i] * start.e[i]).sum::<f64>();
    let mut reasons = Vec::new();
    let tau_bar = 2.0 * hold_s;
    // The level c: the bounds hold on {V ≤ c}; consistent once max(V̄0, V_f(c)) ≤ c.
    let mut c = v0.max(1e-12);
    let mut last = None;
    for _ in 0..60 {
        let pc = pieces(q, pb, hold_s, g, b, c);
        // (6.1)
        let mut qt = DMatrix::zeros(2 * n, 2 * n);
        let a2s = (&pc.a2 + pc.a2.transpose()) * 0.5;
        for i in 0..n {
            for j in 0..n {
                let kd = if i == j { g.k_a[i] - 0.5 * w.d_a[i] - 0.5 * w.d_g[i] } else { 0.0 };
                qt[(i, j)] = kd - a2s[(i, j)];
                let off = -0.5 * (pc.a1[(i, j)] + if i == j { b[i] } else { 0.0 });
                qt[(i, n + j)] = off;
                qt[(n + j, i)] = off;
            }
            qt[(n + i, n + i)] = b[i] * g.mu[i];
        }
        let gamma = min_generalized_eigenvalue(&qt, &p_bar).unwrap_or(f64::NEG_INFINITY);
        let gv = &pc.h_s * &pc.s_hat + &pc.h_e * &pc.e_hat;
        let eta = 0.5 * (0..n).map(|i| gv[i] * gv[i] / w.d_g[i]).sum::<f64>();
        let a = &pc.a0 + &pc.delta0;
        let beta = 0.5 * (0..n).map(|i| a[i] * a[i] / w.d_a[i]).sum::<f64>();
        let lambda = gamma - eta;
        // α = (1 − 1e-9)(γ − e^{ατ̄} η): a fixed point, decreasing in α on the right.
        let mut alpha = lambda.max(0.0);
        for _ in 0..50 {
            alpha = ((gamma - (alpha * tau_bar).exp() * eta) * (1.0 - 1e-9)).max(0.0);
        }
        let lambda_p = gamma - (alpha * tau_bar).exp() * eta;
        let v_f = if lambda_p > 0.0 && alpha > 0.0 { beta / lambda_p } else { f64::INFINITY };
        let need = v0.max(v_f);
        last = Some((pc, gamma, eta, beta, lambda, alpha, v_f));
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
    if !decreasing {
        reasons.push(format!(
            "no Lyapunov decrease: γ − η = {gamma:.4} − {eta:.4} = {lambda:.4} ≤ 0 (γ: gains against the couplings A1, A2; η: the hold over h = {:.2} ms)",
            hold_s * 1e3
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
    };
    for i in 0..n {
        env.b[i] = b[i];
        env.m_hat_diag[i] = mhat.row(i).sum();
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
        gamma,
        eta,
        beta,
        lambda,
        hold_s,
        torque_peak: peak.iter().cloned().collect(),
        a0: pc.a0.iter().cloned().collect(),
        delta0: pc.delta0.iter().cloned().collect(),
        a1: pc.a1,
        a2: pc.a2,
        h_s: pc.h_s,
        h_e: pc.h_e,
        gains: g.clone(),
        weights: w.clone(),
        tube_radius: q.r.clone(),
    }
}
