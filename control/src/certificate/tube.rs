//! The sampled-data tube certificate (`sampled-tube`): from the model quantities of a tube
//! ([`TubeQuantities`]), the plant's declared bounds, the loop's timing and the gains, the chain
//! of DERIVATION.md §3–§7 — `a0, A1, A2` (3.7), the held feedforward's `ε0, E_ė, E_e` (4.4), the
//! a-priori acceleration bound `ā` (4.5), the hold's `θ, κ, D_N` (4.6), `ℓ0, L, g_ℓ` (5.3), the
//! functional's `c_W, damp, k_ℓ` (5.6), the quadratic form `Q̃` and `β, η` (5.7), `γ` and the
//! decay `α` (6.1), `V_f`, the level `c`, the envelope — and the checks that close the argument
//! (§7: tube invariance, torque, joint and velocity limits). Pure arithmetic: the expensive
//! part, the model quantities, is computed once per tube in `quantities.rs`; the gain design
//! calls [`assemble`] many times.
//!
//! **Floating point** (DERIVATION.md §6 "Floating point"). Every claim holds in exact arithmetic
//! for the f64 inputs: the chains of non-negative bounds (`a0` … `ā`, `ℓ0`, `L`, `g_ℓ`, `β`, `η`,
//! `V_f`, the reach, the torque peak, the envelope) are rounded upward step by step (`add_up`,
//! `mul_up`, …), their dot products raised by a forward-error bound (`nonneg_bounds`); the
//! expressions with a difference (`c_W`'s denominator, `λ_p`, `Q̃`) are interval enclosures
//! ([`Interval`], with [`Interval::exp`]); `θ` and `γ` are verified by an interval Cholesky
//! (`verified_gamma`). The search quantities that claim nothing (`q_margin`, the level's and
//! `γ_W`'s iteration, the bisection for `α`) stay in plain floating point.
use nalgebra::{DMatrix, DVector};
use rmc_enclosure::round::{abs_diff_up, add_up, div_up, half_up, mul_up, norm_up, sqrt_up, sub_down, sub_up, sum_up};
use rmc_enclosure::{IMatrix, Interval, is_positive_definite, symmetric_eigen_bounds};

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
    /// `true`: the held feedforward's state-dependent error at the current state (DERIVATION.md
    /// (4.8): into `A1`, `A2` and `ℓ0` with `ā`; no window term, `η = 0`, `D_g` unused); `false`:
    /// over the window of `h` (the window hypothesis, `g_ℓ`, `η`).
    pub ff_current: bool,
}

impl Weights {
    /// How these weights treat the held feedforward.
    fn treatment(&self) -> FfTreatment {
        FfTreatment { absorb: self.ff_absorb.is_some(), current: self.ff_current }
    }

    /// Every free weight positive and finite: `b`, `D_a`, `D_g`, `z0`, `ζ`, `ξ`, the split of
    /// (5.5) and, when the feedforward is absorbed, `z2`, `ζ'`.
    pub fn positive(&self) -> bool {
        let ok = |x: f64| x > 0.0 && x.is_finite();
        self.b.iter().chain(&self.d_a).chain(&self.d_g).all(|x| ok(*x))
            && [self.z0, self.zeta, self.xi].into_iter().all(ok)
            && self.ell_split.into_iter().all(ok)
            && self.ff_absorb.is_none_or(|(z2, zp)| ok(z2) && ok(zp))
    }
    /// Upper bounds of `(1/w_0, 1/w_x, 1/w_g)` of (5.5) after normalizing `w_0 + w_x + w_g ≤ 1`
    /// (the sum and the quotients rounded up, so the normalized weights' exact sum is at most 1);
    /// infinite for a weight that is not positive.
    fn ell_factors(&self) -> [f64; 3] {
        let s = self.ell_split.iter().fold(0.0, |s, w| add_up(s, *w)).max(1.0);
        self.ell_split.map(|w| if w > 0.0 { div_up(s, w) } else { f64::INFINITY })
    }
}

impl DiagGains {
    /// The law's gains as the derivation takes them (§1): `k_a,i > 0`, `μ_i > 0`, `k_c,i ≥ 0`,
    /// finite. The upward-rounded chains of bounds are monotone only for such gains.
    pub fn admissible(&self) -> bool {
        let fin = |x: &f64| x.is_finite();
        self.k_a.iter().all(|k| *k > 0.0 && fin(k))
            && self.mu.iter().all(|m| *m > 0.0 && fin(m))
            && self.k_c.iter().all(|k| *k >= 0.0 && fin(k))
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
    /// `[t0 − h, t0]` before the envelope's clock starts (§6 "The start"), rounded up.
    /// Allocates nothing.
    pub fn w0_of(&self, es_rate: &[f64]) -> f64 {
        let mut w = 0.0;
        for i in 0..self.n.min(es_rate.len()) {
            w = add_up(w, mul_up(self.k_bar[i], mul_up(es_rate[i], es_rate[i])));
        }
        mul_up(self.w_coef, w)
    }
    /// Re-bases the envelope on a start in motion (§6 "The start", case 2):
    /// `V̄0 := v0_of(e, es) + w0_of(es_rate)`, a bound of `V + W` at `t0` (rounded up), and
    /// `covered := V̄0 ≤ c_level`. Allocates nothing.
    pub fn rebase(&mut self, e: &[f64], es: &[f64], es_rate: &[f64]) {
        self.v0 = add_up(self.v0_of(e, es), self.w0_of(es_rate));
        self.covered = self.v0 <= self.c_level;
    }
    /// `V̄0` from per-joint `|e(t0)|`, `|e_s(t0)|`: `½ Σ m̂_i es_i² + ½ Σ b_i e_i²` (the diagonal
    /// bound of §6), rounded up. Allocates nothing.
    pub fn v0_of(&self, e: &[f64], es: &[f64]) -> f64 {
        let mut v = 0.0;
        for i in 0..self.n.min(e.len()).min(es.len()) {
            let s = mul_up(self.m_hat_diag[i], mul_up(es[i], es[i]));
            let p = mul_up(self.b[i], mul_up(e[i], e[i]));
            v = add_up(v, mul_up(0.5, add_up(s, p)));
        }
        v
    }
    /// `E(t)` (J), for `V̄0 ≥ V_f`, rounded up (`e^(−αt)` enclosed, [`Interval::exp`]).
    pub fn v_bound(&self, t: f64) -> f64 {
        let v0 = self.v0.max(self.v_f);
        let Some(decay) = super::decay_factor(self.alpha, t) else { return f64::INFINITY };
        let decay = decay.hi();
        add_up(self.v_f, mul_up(sub_up(v0, self.v_f), decay))
    }
    /// The bound on `‖e(t)‖` (rad), rounded up.
    pub fn envelope(&self, t: f64) -> f64 {
        sqrt_up(div_up(mul_up(2.0, self.v_bound(t)), self.b_min))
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
    /// Ultimate `‖e‖` bound `√(2V_f/b_min)` (rad). This and every bound below: upper bounds in
    /// exact arithmetic (rounded up).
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
    /// `κ = h θ`, `θ ≥ λmax(K̄^½ 𝒩̄ K̄^½)` verified (4.6), rounded up: the hold against the gains
    /// and inertias.
    pub kappa: f64,
    /// `γ`: a verified lower bound of `λ_min(P̄^(−½) Q̃ P̄^(−½))` (`Q̃ − γP̄ ⪰ 0`, §6 "The decay").
    pub gamma: f64,
    /// `η` (5.7), an upper bound.
    pub eta: f64,
    /// `β` (5.7), an upper bound.
    pub beta: f64,
    /// `λ_1 = γ − η`, rounded down.
    pub lambda: f64,
    /// How far `Q̃` is from positive definite, independent of scale: `λ_min` of `Q̃` scaled to a
    /// unit diagonal (in `(−∞, 1]`; positive when `Q̃ ≻ 0`). What the gain search climbs while
    /// no gains give a decrease. Floating point (no claim).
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
    /// The right side of (4.5) without `ā` (rad/s²): `|ë(s)| ≤ accel_rhs + G sup |ë|` over the
    /// window of `s`, for every `s` where a law torque acts (§6 "The start", the settling of `ā`).
    pub accel_rhs: Vec<f64>,
    /// `G = N̄ M̄0 Λ h` of (4.5) (dimensionless, `n × n`, non-negative).
    pub accel_gain: DMatrix<f64>,
    /// Whether `ℓ0` uses `ā` for `|ë|` on the windows (the held feedforward's `M̄0Λhā` when not
    /// absorbed, (4.4); `H_a ā` at the current state, (4.8)). When it does not, a start needs no
    /// bound of `|ë|` before `t0` beyond the widened errors ([`TubeCertificate::accel_settling_holds`]).
    pub accel_in_l0: bool,
}

/// The relative slack of the certificate's `ā` over the Neumann bound of (4.5): `ā := min(ā_lim,
/// (1 + 2⁻¹⁰) ā_N)`. It costs `ℓ0` at most 0.1 % of its `ā` part and lets a start whose
/// acceleration before the law acts exceeds `ā_N` settle below `ā` within finitely many holds
/// (§6 "The start", [`TubeCertificate::accel_settling_holds`]).
pub const ACCEL_SLACK: f64 = 1.0 + 1.0 / 1024.0;

/// The most holds [`TubeCertificate::accel_settling_holds`] iterates before it gives up.
pub const MAX_SETTLING_HOLDS: usize = 10_000;

impl TubeCertificate {
    /// `j*`, the number of holds after the law's torques act everywhere (`t_law`) until the
    /// acceleration error on every window is within the certificate's `ā` (DERIVATION.md §6 "The
    /// start", the settling of `ā`), given `a_pre ≥ |ë|` on `[t_a, t_law]`, before the law acts:
    /// the windows of `t ≥ t0` are then covered when `t0 ≥ t_law + j* h`.
    ///
    /// - `Some(0)` when `ℓ0` does not use `ā` ([`TubeCertificate::accel_in_l0`]), or when
    ///   `a_pre ≤ ā` and `ā` is a verified super-solution of (4.5) (`accel_rhs + G ā ≤ ā` where
    ///   `ā < ā_lim`, rounded up): then `|ë| ≤ ā` on `[t_law, ∞)` already.
    /// - Otherwise the iterates `a_0 := max(a_pre, ā_lim)` (a bound of `|ë|` on `[t_a, ∞)`),
    ///   `a_{j+1} := min(ā_lim, accel_rhs + G a_j)` (rounded up; a bound on `[t_law + jh, ∞)`),
    ///   and `Some(j)` for the first `j ≥ 1` with `a_j ≤ ā`.
    /// - `None` when that takes more than [`MAX_SETTLING_HOLDS`], or a bound is not finite.
    pub fn accel_settling_holds(&self, a_pre: &[f64]) -> Option<usize> {
        if !self.accel_in_l0 {
            return Some(0);
        }
        let n = self.a_bar.len();
        if a_pre.len() != n || a_pre.iter().any(|a| !a.is_finite()) {
            return None;
        }
        let step = |a: &[f64]| -> Vec<f64> {
            (0..n)
                .map(|i| {
                    let ga = sum_up((0..n).map(|k| mul_up(self.accel_gain[(i, k)], a[k])));
                    add_up(self.accel_rhs[i], ga).min(self.a_lim[i])
                })
                .collect()
        };
        let within = |a: &[f64]| a.iter().zip(&self.a_bar).all(|(x, y)| x <= y);
        if within(a_pre) {
            let t = step(&self.a_bar);
            let sup = (0..n).all(|i| self.a_bar[i] >= self.a_lim[i] || t[i] <= self.a_bar[i]);
            if sup {
                return Some(0);
            }
        }
        let mut a: Vec<f64> = a_pre.iter().zip(&self.a_lim).map(|(x, y)| x.max(*y)).collect();
        for j in 1..=MAX_SETTLING_HOLDS {
            a = step(&a);
            if a.iter().any(|v| !v.is_finite()) {
                return None;
            }
            if within(&a) {
                return Some(j);
            }
        }
        None
    }
}

// ---- Directed rounding ---------------------------------------------------------------------
//
// The scalar helpers (`add_up`, `mul_up`, `sqrt_up`, …) are `rmc_enclosure::round`'s
// (DERIVATION.md §6 "Floating point"); the sums of products below are this module's.

/// Bounds `[lo, hi]` of the exact value of a formula of non-negative floats evaluated in
/// round-to-nearest to `s`, every term of which went through at most `k` roundings (products
/// and the sums after them): `[s(1 − ε), s(1 + ε)]`, `ε = 2(k + 1)u`, `u = 2⁻⁵³`, rounded outward.
/// Without underflow, `s = Σ t_j (1 + θ_j)` with `|θ_j| ≤ γ_k = ku/(1 − ku)` (Higham, *Accuracy
/// and Stability of Numerical Algorithms*, Lemma 3.1; every `t_j ≥ 0`), so the exact `Σ t_j` lies
/// within `s/(1 ± γ_k)`, inside `s(1 ± 2ku)` for `ku ≤ ¼`; a product that underflows adds at most
/// `2⁻¹⁰⁷⁵` absolutely (a sum none), less than `2u·s` for `s ≥ 2⁻⁹⁰⁰` — the extra `2u`. `None`
/// below `2⁻⁹⁰⁰` (zero included) or past `k = 2⁴⁰`: the caller rounds each step instead.
#[inline]
fn nonneg_bounds(s: f64, k: usize) -> Option<(f64, f64)> {
    /// `2⁻⁹⁰⁰`.
    const TINY: f64 = f64::from_bits(123 << 52);
    if !(s >= TINY && s.is_finite() && k < (1 << 40)) {
        return None;
    }
    let eps = (k as f64 + 1.0) * (1.0 / (1u64 << 52) as f64);
    Some(((s * (1.0 - eps)).next_down(), (s * (1.0 + eps)).next_up()))
}

/// `A B` for non-negative `A`, `B`, an upper bound entrywise.
fn mm_up(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    DMatrix::from_fn(a.nrows(), b.ncols(), |i, j| row_up(a, i, |k| b[(k, j)]))
}

/// `A x` for non-negative `A`, `x`, an upper bound.
#[cfg(test)]
fn mv_up(a: &DMatrix<f64>, x: &DVector<f64>) -> DVector<f64> {
    DVector::from_fn(a.nrows(), |i, _| row_up(a, i, |k| x[k]))
}

/// `Σ_k a_ik x(k)` for non-negative entries, an upper bound: the dot product in round-to-nearest
/// raised by its forward-error bound ([`nonneg_bounds`]; each term one product and at most
/// `ncols − 1` sums), or, near underflow, every step rounded up.
#[inline]
fn row_up(a: &DMatrix<f64>, i: usize, x: impl Fn(usize) -> f64) -> f64 {
    let m = a.ncols();
    let s = (0..m).fold(0.0, |s, k| s + a[(i, k)] * x(k));
    match nonneg_bounds(s, m) {
        Some((_, hi)) => hi,
        None => (0..m).fold(0.0, |s, k| add_up(s, mul_up(a[(i, k)], x(k)))),
    }
}

/// `A diag(d)` (column `j` times `d_j`), rounded up.
fn cols_up(a: &DMatrix<f64>, d: &[f64]) -> DMatrix<f64> {
    DMatrix::from_fn(a.nrows(), a.ncols(), |i, j| mul_up(a[(i, j)], d[j]))
}

/// Floating-point estimate of the smallest generalized eigenvalue of `(Q, P)` for symmetric `Q`
/// and positive definite `P`: `λ_min(L⁻¹ Q L⁻ᵀ)` with `P = L Lᵀ`, with the largest entry of
/// `L⁻¹ Q L⁻ᵀ` (its scale). Not a bound: [`verified_gamma`] makes one of it. `None` when `P` is
/// not positive definite (in floating point).
fn min_generalized_eigenvalue(q: &DMatrix<f64>, p: &DMatrix<f64>) -> Option<(f64, f64)> {
    let l = p.clone().cholesky()?.l();
    let li = l.try_inverse()?;
    let s = &li * q * li.transpose();
    let s = (&s + s.transpose()) * 0.5;
    let scale = s.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let lambda = s.symmetric_eigenvalues().min();
    (lambda.is_finite() && scale.is_finite()).then_some((lambda, scale))
}

/// A verified lower bound `γ` of the smallest generalized eigenvalue of `(Q, P)` for every
/// symmetric `Q` of the interval matrix `[Q]` (`P` symmetric, its floats exact): `Q − γP ⪰ 0`
/// (DERIVATION.md §6 "The decay"). From the floating-point estimate `est = (λ, scale)` (of the
/// midpoint, [`min_generalized_eigenvalue`]), `γ := λ − δ` with `[Q] − γP` (`γP` enclosed)
/// proved positive definite by an interval Cholesky ([`is_positive_definite`]), `δ =
/// 2⁻⁴⁴·scale`, raised 4-fold up to 15 times (the shift needed grows with the condition of `P`:
/// about `10⁻¹⁶·cond(P)` of the scale). Failing that, from verified eigenvalue bounds
/// ([`symmetric_eigen_bounds`]) with `P ≻ 0`: `xᵀQx ≥ λ_min(Q)‖x‖²` and `λ_min(P)‖x‖² ≤ xᵀPx ≤
/// λ_max(P)‖x‖²` give `γ := λ_min(Q)/λ_max(P)` when `λ_min(Q) ≥ 0`, else `λ_min(Q)/λ_min(P)`
/// (rounded down); `−∞` when `P ≻ 0` is not verified.
fn verified_gamma(qt: &IMatrix, p: &DMatrix<f64>, est: Option<(f64, f64)>) -> f64 {
    let m = qt.nrows();
    if let Some((lambda, scale)) = est {
        let mut delta = scale * (1.0 / (1u64 << 44) as f64);
        for _ in 0..16 {
            let g = lambda - delta;
            let shifted = IMatrix::from_fn(m, m, |i, j| qt[(i, j)] - Interval::point(p[(i, j)]).mul_f(g));
            if is_positive_definite(&shifted) {
                return g;
            }
            delta *= 4.0;
        }
    }
    let pb = symmetric_eigen_bounds(&p.map(Interval::point));
    let ql = symmetric_eigen_bounds(qt).min_lower;
    if !(pb.min_lower > 0.0 && pb.max_upper.is_finite() && ql.is_finite()) {
        return f64::NEG_INFINITY;
    }
    if ql >= 0.0 { (ql / pb.max_upper).next_down() } else { (ql / pb.min_lower).next_down() }
}

/// `M̂`: `M̄` when positive definite (a floating-point Cholesky decides: a choice, not a claim —
/// any entrywise majorant of `|M|` bounds `e_sᵀMe_s ≤ uᵀM̂u`), else its row-sum diagonal,
/// rounded up (DERIVATION.md §6).
fn m_hat(m_bar: &DMatrix<f64>) -> DMatrix<f64> {
    if m_bar.clone().cholesky().is_some() {
        return m_bar.clone();
    }
    let n = m_bar.nrows();
    DMatrix::from_fn(n, n, |i, j| if i == j { sum_up(m_bar.row(i).iter().cloned()) } else { 0.0 })
}

/// The pieces of §3–§5 at level `c` (J): upper bounds, each rounded up.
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
    e_hat: DVector<f64>,
    e_dot: DVector<f64>,
    k_bar: Vec<f64>,
    a_bar: DVector<f64>,
    a_lim: DVector<f64>,
    /// (4.5) without `ā`, and its `G`.
    accel_rhs: DVector<f64>,
    accel_gain: DMatrix<f64>,
}

/// An upper bound of `(I − G)⁻¹ x` for a non-negative `G` with spectral radius below 1 and
/// `x ≥ 0` (a Neumann series, every term and partial sum rounded up, plus a bound of its tail);
/// `None` otherwise.
fn neumann(g: &DMatrix<f64>, x: &DVector<f64>) -> Option<DVector<f64>> {
    let n = g.nrows();
    // ρ(G) < 1 ⟸ ‖G‖∞ < 1 or ‖G‖₁ < 1 (any induced norm bounds ρ); both rounded up.
    let inf = (0..n).map(|i| sum_up(g.row(i).iter().cloned())).fold(0.0, f64::max);
    let one = (0..n).map(|j| sum_up(g.column(j).iter().cloned())).fold(0.0, f64::max);
    let r = inf.min(one);
    if !(r < 0.999) {
        return None;
    }
    // Each computed term is at least the exact Gʲx (G ≥ 0 is monotone on non-negative vectors).
    // In place (no allocation per term): `term ← G term`, `acc ← acc + term`, rounded up.
    let mut acc = x.clone();
    let mut term = x.clone();
    let mut next = x.clone();
    for _ in 0..200 {
        for i in 0..n {
            next[i] = row_up(g, i, |k| term[k]);
        }
        std::mem::swap(&mut term, &mut next);
        for (a, t) in acc.iter_mut().zip(term.iter()) {
            *a = add_up(*a, *t);
        }
        if term.amax() <= 1e-15 * acc.amax() {
            break;
        }
    }
    // The tail beyond the last term, Σ_{j≥1} Gʲ term: its norm (the one r was taken in) is at
    // most r/(1 − r) ‖term‖, and every component of a vector is at most its ‖·‖∞ ≤ ‖·‖₁.
    let term_norm = if inf <= one { term.amax() } else { sum_up(term.iter().map(|v| v.abs())) };
    let tail = mul_up(div_up(r, sub_down(1.0, r)), term_norm);
    Some(acc.map(|v| add_up(v, tail)))
}

/// `K̄_i = k_a,i + (ρ + ‖n_q‖)² k_c,i` (4.3), rounded up, and `(ρ + ‖n_q‖)²`: the bound of the
/// held gain `K_R` and the weight of `W` (5.4) — the same floats in the hold, `Q̃` and the
/// envelope.
fn k_bar(q: &TubeQuantities, pb: &PlantBounds, g: &DiagGains) -> (Vec<f64>, f64) {
    let rho_t = add_up(norm_up(q.r.iter().copied()), norm_up(pb.n_q.iter().copied()));
    let rho_t2 = mul_up(rho_t, rho_t);
    ((0..q.n).map(|i| add_up(g.k_a[i], mul_up(rho_t2, g.k_c[i]))).collect(), rho_t2)
}

/// The constants of §3–§5 at the level `c` (the tests' entry; the chain forms the
/// level-independent parts once, [`gain_pieces`] per gains and [`weight_pieces`] per `B`, and
/// settles the level with [`pieces_at`]).
#[cfg(test)]
fn pieces(q: &TubeQuantities, pb: &PlantBounds, h: f64, g: &DiagGains, b: &[f64], c: f64, ff: FfTreatment) -> Pieces {
    let gp = gain_pieces(q, pb, h, g, ff);
    let wp = weight_pieces(q, g, &gp, b);
    pieces_at(q, pb, h, g, (&gp, &wp), c)
}

/// The parts of the pieces of §3–§5 ([`pieces_at`]) fixed by the quantities, the plant's bounds, the hold, the gains and
/// the held feedforward's treatment — not by `B`, the other weights or the level `c`: formed
/// once per gains by a weight search ([`GainParts`]).
#[derive(Clone, Debug)]
struct GainPieces {
    /// The held feedforward's treatment these parts are for.
    ff: FfTreatment,
    s_hat: DVector<f64>,
    a0: DVector<f64>,
    a1: DMatrix<f64>,
    a1_rest: DMatrix<f64>,
    a2: DMatrix<f64>,
    a2_v: DMatrix<f64>,
    k_bar: Vec<f64>,
    m0_l: DMatrix<f64>,
    l0_rest: DVector<f64>,
    e_edot: DMatrix<f64>,
    gmat: DMatrix<f64>,
    /// With the held feedforward at the current state (4.8).
    current: Option<AtCurrent>,
    /// The torque check's gains' part.
    torque: TorqueGains,
}

/// The parts of the pieces of §3–§5 that `B` fixes beside the gains (not the level): the extents `ê`,
/// `ė̂` and the window coefficient `g_ℓ`.
#[derive(Clone, Debug)]
struct WeightPieces {
    e_hat: DVector<f64>,
    edot_hat: DVector<f64>,
    g_l: DVector<f64>,
}

/// `A1`, `A1` without `L_ID`, `A2` and `A2^V` with the coefficients of (4.8) added, and its `H_a`.
#[derive(Clone, Debug)]
struct AtCurrent {
    a1: DMatrix<f64>,
    a1_rest: DMatrix<f64>,
    a2: DMatrix<f64>,
    a2_v: DMatrix<f64>,
    h_a: DMatrix<f64>,
}

fn gain_pieces(q: &TubeQuantities, pb: &PlantBounds, h: f64, g: &DiagGains, ff: FfTreatment) -> GainPieces {
    let absorb = ff.absorb;
    let n = q.n;
    let (mu, f1) = (&g.mu, &pb.f1);
    let diag_f1 = |i: usize, j: usize| if i == j { f1[i] } else { 0.0 };
    // Level-set extents (§6): |e_s| ≤ √V ŝ (and |e| ≤ √V ê, [`weight_pieces`]).
    let s_hat = DVector::from_fn(n, |i, _| sqrt_up(mul_up(2.0, q.m_inv[(i, i)])));
    // (3.5): R, column k = C̄_k Λ r.
    let lr: Vec<f64> = (0..n).map(|i| mul_up(mu[i], q.r[i])).collect();
    let rmat = DMatrix::from_fn(n, n, |i, k| row_up(&q.c_k[k], i, |j| lr[j]));
    // (3.7)
    let a0 = DVector::from_fn(n, |i, _| sum_up([q.p_id[i], pb.f0[i], mul_up(f1[i], q.qd_bar[i]), pb.delta[i]]));
    // A1 = L_ID + D_MΛ² + D_CΛ + B_CΛ + RΛ + F1Λ; without L_ID kept for the cross block's
    // diagonal (3.1s).
    let a1_rest = DMatrix::from_fn(n, n, |i, j| {
        let m = mu[j];
        sum_up([
            mul_up(mul_up(q.d_m[(i, j)], m), m),
            mul_up(q.d_c[(i, j)], m),
            mul_up(q.b_c[(i, j)], m),
            mul_up(rmat[(i, j)], m),
            mul_up(diag_f1(i, j), m),
        ])
    });
    let a1 = q.l_id.zip_map(&a1_rest, add_up);
    // A2 = D_MΛ + B_C + R + F1.
    let a2 = DMatrix::from_fn(n, n, |i, j| {
        sum_up([mul_up(q.d_m[(i, j)], mu[j]), q.b_c[(i, j)], rmat[(i, j)], diag_f1(i, j)])
    });
    // (3.8): e_sᵀW6 ≤ uᵀ(f0 + F1 b̄1 + δ) + uᵀF1Λv − uᵀ diag(s) u, the viscous part's smallest
    // coefficient credited: in V̇ the |e_s|-coefficient is A2 − F1 − diag(s) (not A2).
    let a2_v = DMatrix::from_fn(n, n, |i, j| {
        if i == j { sub_up(sub_up(a2[(i, i)], f1[i]), pb.friction_slope[i]) } else { a2[(i, j)] }
    });
    // §4: noise, the held feedforward, the robust term's share of the held feedback.
    let n_s: Vec<f64> = (0..n).map(|i| add_up(pb.n_v[i], mul_up(mu[i], pb.n_q[i]))).collect();
    let (k_bar, rho_t2) = k_bar(q, pb, g);
    // (4.4); absorbed (4.7): the held ė's M0(t)Λ(e(t) − e_k) part joins the window, M̄0Λ²h.
    let m0_l = cols_up(&q.m0_bar, mu);
    let e_edot = DMatrix::from_fn(n, n, |i, j| {
        let held = if absorb { mul_up(mul_up(m0_l[(i, j)], mu[j]), h) } else { 0.0 };
        sum_up([mul_up(q.omega_m[(i, j)], mu[j]), mul_up(mul_up(q.c0_bar[(i, j)], mu[j]), h), held])
    });
    // (5.3): ℓ' = w + ε_ff − K_a ν_s − K_c‖ẽ‖²ẽ_s (the rest of M ė_s + C e_s beside
    // −K_a e_s + K_a z), |ℓ'| ≤ ℓ0 + A2|e_s| + A1|e| + √(pV) g_ℓ; and ℓ = ℓ' − C e_s.
    // (The robust term −K_c‖ẽ_k‖²ẽ_s,k = −K_c‖ẽ_k‖²e_s + K_c‖ẽ_k‖²z − K_c‖ẽ_k‖²ν_s: dissipative,
    // then with the hold's z (weight K̄), then noise in ℓ0 — no window part.)
    let l0_rest = DVector::from_fn(n, |i, _| {
        sum_up([
            a0[i],
            row_up(&m0_l, i, |j| pb.n_v[j]),
            row_up(&q.c0_bar, i, |j| mul_up(mu[j], pb.n_q[j])),
            q.omega_phi[i],
            mul_up(g.k_a[i], n_s[i]),
            mul_up(mul_up(rho_t2, g.k_c[i]), n_s[i]),
        ])
    });
    // (4.5)'s gain of ā in ℓ0, N̄ M̄0 Λ h.
    let gmat = DMatrix::from_fn(n, n, |i, j| mul_up(row_up(&q.m_inv, i, |k| m0_l[(k, j)]), h));
    // (4.8): F_ė joins A2 (and A2^V), F_ėΛ + F_e joins A1.
    let current = ff.current.then(|| {
        let HeldAtCurrent { f_edot, f_e, h_a } = held_ff_at_current_state(q, mu, h, absorb);
        let a2 = a2.zip_map(&f_edot, add_up);
        let a2_v = a2_v.zip_map(&f_edot, add_up);
        let a1_rest =
            DMatrix::from_fn(n, n, |i, j| sum_up([a1_rest[(i, j)], mul_up(f_edot[(i, j)], mu[j]), f_e[(i, j)]]));
        let a1 = q.l_id.zip_map(&a1_rest, add_up);
        AtCurrent { a1, a1_rest, a2, a2_v, h_a }
    });
    let torque = torque_gains(q, pb, mu, (&k_bar, &n_s), &s_hat);
    GainPieces { ff, s_hat, a0, a1, a1_rest, a2, a2_v, k_bar, m0_l, l0_rest, e_edot, gmat, current, torque }
}

/// [`WeightPieces`] for `B = diag(b)`: `ê_i = √(2/b_i)`, `ė̂ = ŝ + Λê`, `g_ℓ = E_ė ė̂ + E_e ê` (5.3).
fn weight_pieces(q: &TubeQuantities, g: &DiagGains, gp: &GainPieces, b: &[f64]) -> WeightPieces {
    let (n, mu, s_hat) = (q.n, &g.mu, &gp.s_hat);
    let e_hat = DVector::from_fn(n, |i, _| sqrt_up(div_up(2.0, b[i])));
    let edot_hat = DVector::from_fn(n, |i, _| add_up(s_hat[i], mul_up(mu[i], e_hat[i])));
    let g_l = DVector::from_fn(n, |i, _| {
        add_up(row_up(&gp.e_edot, i, |j| edot_hat[j]), row_up(&q.omega_c, i, |j| mul_up(mu[j], e_hat[j])))
    });
    WeightPieces { e_hat, edot_hat, g_l }
}

/// The pieces of §3–§5 at the level `c` from their level-independent parts ([`gain_pieces`],
/// [`weight_pieces`]).
fn pieces_at(
    q: &TubeQuantities,
    pb: &PlantBounds,
    h: f64,
    g: &DiagGains,
    (gp, wp): (&GainPieces, &WeightPieces),
    c: f64,
) -> Pieces {
    let absorb = gp.ff.absorb;
    let n = q.n;
    let (mu, f1) = (&g.mu, &pb.f1);
    let GainPieces { s_hat, a0, a1, a2, k_bar, m0_l, l0_rest, gmat, .. } = gp;
    let WeightPieces { e_hat, edot_hat, g_l } = wp;
    let sc = sqrt_up(c);
    let e_dot = edot_hat.map(|x| mul_up(x, sc));
    let v_bar: Vec<f64> = (0..n).map(|i| add_up(q.qd_bar[i], e_dot[i])).collect();
    let c_q = DMatrix::from_fn(n, n, |i, j| {
        let s = (0..n).fold(0.0, |s, k| s + q.c_k[k][(i, j)] * v_bar[k]);
        match nonneg_bounds(s, n) {
            Some((_, hi)) => hi,
            None => sum_up((0..n).map(|k| mul_up(q.c_k[k][(i, j)], v_bar[k]))),
        }
    });
    let l_mat = DMatrix::from_fn(n, 2 * n, |i, j| if j < n { add_up(a2[(i, j)], c_q[(i, j)]) } else { a1[(i, j - n)] });
    // (4.5) ā: |ë| ≤ |ė_s| + Λ|ė|, |ė_s| = |M⁻¹ y| ≤ N̄ (K_a |e_s,k| + |ℓ|) with the held state
    // in the certified set (x_c = √c (ŝ, ê)); ā enters ℓ0 through M̄0 Λ h ā (gain N̄ M̄0 Λ h):
    // the fixed point of that contraction; and the torque-limit bound; the smaller.
    let x_c = |j: usize| mul_up(if j < n { s_hat[j] } else { e_hat[j - n] }, sc);
    let inner: Vec<f64> = (0..n)
        .map(|i| {
            sum_up([mul_up(mul_up(k_bar[i], s_hat[i]), sc), l0_rest[i], row_up(&l_mat, i, x_c), mul_up(g_l[i], sc)])
        })
        .collect();
    let rhs = DVector::from_fn(n, |i, _| add_up(row_up(&q.m_inv, i, |k| inner[k]), mul_up(mu[i], e_dot[i])));
    let lim: Vec<f64> = (0..n)
        .map(|i| {
            let cq_v = row_up(&c_q, i, |k| v_bar[k]);
            sum_up([pb.tau_max[i], cq_v, q.g_bar[i], pb.f0[i], mul_up(f1[i], v_bar[i]), pb.delta[i]])
        })
        .collect();
    let a_lim = DVector::from_fn(n, |i, _| add_up(row_up(&q.m_inv, i, |k| lim[k]), q.qdd_bar[i]));
    let a_bar = match neumann(gmat, &rhs) {
        Some(x) => x.map(|v| mul_up(v, ACCEL_SLACK)).zip_map(&a_lim, f64::min),
        None => a_lim.clone(),
    };
    // Absorbed (4.7): no M̄0Λhā in ℓ0 (ā is still the bound of (4.5), for the report and the start).
    let l0 = if absorb {
        l0_rest.clone()
    } else {
        DVector::from_fn(n, |i, _| add_up(l0_rest[i], mul_up(row_up(m0_l, i, |k| a_bar[k]), h)))
    };
    // (4.8) The held feedforward at the current state: every window state of (4.4)/(4.7) written
    // as the state at t less its change over [t_k, t] (|ė_k| ≤ |ė| + hā, |e_k − e| ≤ h|ė| + ½h²ā,
    // |ė| ≤ |e_s| + Λ|e|): no window term (g_ℓ = 0, so η = 0), F_ė joins A2, F_ėΛ + F_e joins A1,
    // and H_a ā joins ℓ0 — ā the bound of (4.5) just formed (from the window form, valid on the
    // certified set whichever form V̇ uses).
    let (a1, a1_rest, a2, a2_v, l0, l_mat, g_l) = match &gp.current {
        Some(AtCurrent { a1, a1_rest, a2, a2_v, h_a }) => {
            let l_mat =
                DMatrix::from_fn(n, 2 * n, |i, j| if j < n { add_up(a2[(i, j)], c_q[(i, j)]) } else { a1[(i, j - n)] });
            let l0 = DVector::from_fn(n, |i, _| add_up(l0[i], row_up(h_a, i, |k| a_bar[k])));
            (a1.clone(), a1_rest.clone(), a2.clone(), a2_v.clone(), l0, l_mat, DVector::zeros(n))
        }
        None => (a1.clone(), gp.a1_rest.clone(), a2.clone(), gp.a2_v.clone(), l0, l_mat, g_l.clone()),
    };
    Pieces {
        a0: a0.clone(),
        a1,
        a1_rest,
        a2,
        a2_v,
        l0,
        l_mat,
        g_l,
        e_hat: e_hat.clone(),
        e_dot,
        k_bar: k_bar.clone(),
        a_bar,
        a_lim,
        accel_rhs: rhs,
        accel_gain: gmat.clone(),
    }
}

/// The coefficients of (4.8), rounded up: the state-dependent part of the held feedforward's
/// error at the current state, `|ε_ff − ε_ff,const| ≤ F_ė|ė(t)| + F_e|e(t)| + H_a ā` with
/// `F_ė = ω_MΛ + C̄0Λh + ω_CΛh (+ M̄0Λ²h absorbed)`, `F_e = ω_CΛ`,
/// `H_a = ω_MΛh + (C̄0Λ + ω_CΛ)h²/2 (+ M̄0Λ²h²/2 absorbed)` — beside the constant part
/// `ε0' = ω_φ + M̄0Λn_v + C̄0Λn_q` and, not absorbed, `M̄0Λhā`; absorbed, less `M0(t)Λz`.
struct HeldAtCurrent {
    f_edot: DMatrix<f64>,
    f_e: DMatrix<f64>,
    h_a: DMatrix<f64>,
}

fn held_ff_at_current_state(q: &TubeQuantities, mu: &[f64], h: f64, absorb: bool) -> HeldAtCurrent {
    let n = q.n;
    let hh = mul_up(0.5, mul_up(h, h));
    let m0_l = cols_up(&q.m0_bar, mu);
    let f_edot = DMatrix::from_fn(n, n, |i, j| {
        let m = mu[j];
        let held = if absorb { mul_up(mul_up(m0_l[(i, j)], m), h) } else { 0.0 };
        sum_up([
            mul_up(q.omega_m[(i, j)], m),
            mul_up(mul_up(q.c0_bar[(i, j)], m), h),
            mul_up(mul_up(q.omega_c[(i, j)], m), h),
            held,
        ])
    });
    let f_e = DMatrix::from_fn(n, n, |i, j| mul_up(q.omega_c[(i, j)], mu[j]));
    let h_a = DMatrix::from_fn(n, n, |i, j| {
        let m = mu[j];
        let held = if absorb { mul_up(mul_up(m0_l[(i, j)], m), hh) } else { 0.0 };
        sum_up([
            mul_up(mul_up(q.omega_m[(i, j)], m), h),
            mul_up(mul_up(q.c0_bar[(i, j)], m), hh),
            mul_up(mul_up(q.omega_c[(i, j)], m), hh),
            held,
        ])
    });
    HeldAtCurrent { f_edot, f_e, h_a }
}

/// How the held feedforward's error `ε_ff` (4.2) enters: `absorb` its `M0(t)Λz` into the
/// functional (4.7) or bound it with `ā` (4.4); `current`: its state-dependent rest at the
/// current state (4.8), or over the window (Razumikhin, `g_ℓ`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct FfTreatment {
    absorb: bool,
    current: bool,
}

/// `λ_min(S Q S)` with `S = diag(Q)^(−½)`: how far a symmetric matrix is from positive
/// definite, independent of the scale of its rows (below −1 when a diagonal entry is not
/// positive, the more so the larger it is). For the search only (floating point, no claim).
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
/// keeping the end where `f ≤ 0` (floating point: a choice); then verified: `λ_p`, a lower bound
/// of `r − e^(ατ)η` (enclosed, [`Interval::exp`]), with `0 < α < λ_p` (`α` halved, at most three
/// times, when the check fails at the boundary). `Some((α, λ_p))` only then. `r` is a lower bound
/// of the rate, `η` an upper bound.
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
    let lambda_p = |a: f64| (Interval::point(r) - Interval::point(a).mul_f(tau).exp() * Interval::point(eta)).lo();
    let mut alpha = lo;
    for _ in 0..4 {
        let lp = lambda_p(alpha);
        if alpha > 0.0 && alpha < lp {
            return Some((alpha, lp));
        }
        alpha *= 0.5;
    }
    None
}

/// `P̄ = diag(½M̂, ½B)` (2n × 2n), so that `V ≤ xᵀP̄x` for `x = (|e_s|, |e|)` (§6 "The decay");
/// the halves rounded up (exact for normal floats).
fn p_bar(mhat: &DMatrix<f64>, b: &[f64]) -> DMatrix<f64> {
    let n = mhat.nrows();
    let mut p = DMatrix::zeros(2 * n, 2 * n);
    p.view_mut((0, 0), (n, n)).copy_from(&mhat.map(half_up));
    for i in 0..n {
        p[(n + i, n + i)] = half_up(b[i]);
    }
    p
}

/// The hold's constants (4.6), independent of the level; upper bounds.
struct Hold {
    /// `θ ≥ λmax(K̄^½ 𝒩̄ K̄^½)`, verified.
    theta: f64,
    /// `κ = hθ`.
    kappa: f64,
    /// `ψ = κ²(1 + ζ)(1 + 1/ξ)` (5.6) (plus the absorbed feedforward's share (5.8)).
    psi: f64,
    /// `D_N = diag(row sums of 𝒩̄)` (its diagonal).
    dn: Vec<f64>,
    /// Absorbed feedforward (4.7)–(5.8): `D_F = diag_i(Σ_j A_ij a_j/k̄_j)`, `A = M̄0Λ`,
    /// `a_j = Σ_i A_ij` (zeros when not absorbed).
    d_f: Vec<f64>,
}

/// The hold (4.6): `θ ≥ λmax(K̄^½ 𝒩̄ K̄^½)` bounds `λmax(M^(−½)K̄ M^(−½))` on the tube
/// (`𝒩̄ ≥ |𝒩_j|` entrywise, `𝒩_j ⪰ M⁻¹`), `κ = hθ`, `ψ = κ²(1 + ζ)(1 + 1/ξ)`;
/// `D_N = diag(row sums of 𝒩̄)` majorises the quadratic form of `𝒩̄` on nonnegative vectors.
/// `K̄ = K_a + (ρ + ‖n_q‖)²K_c` (4.3) bounds the held gain `K_R = K_a + K_c‖ẽ_k‖²` the hold's
/// `z` enters with (the robust term's share included). `𝒩̄` is taken symmetrised by the smaller
/// of each pair (`|𝒩_j|` is symmetric and below both); `θ` is the floating-point `λmax` of
/// `K̄^½𝒩̄K̄^½` (enclosed) raised until `θI − K̄^½𝒩̄K̄^½ ≻ 0` is verified ([`verified_gamma`] on
/// its negative); the rest rounded up. (The tests' entry: the chain forms the gains' part once,
/// [`hold_gains`], and the weights' with [`hold_of`].)
#[cfg(test)]
fn hold(q: &TubeQuantities, pb: &PlantBounds, hold_s: f64, g: &DiagGains, w: &Weights) -> Hold {
    hold_of(&hold_gains(q, pb, hold_s, g, w.ff_absorb.is_some()), hold_s, w)
}

/// What the hold (4.6) takes from the gains alone: `θ`, `κ`, `D_N` and, with the absorbed
/// feedforward, `D_F` and `ν`.
#[derive(Clone, Debug)]
struct HoldGains {
    theta: f64,
    kappa: f64,
    dn: Vec<f64>,
    d_f: Vec<f64>,
    /// `ν` of (5.8), when absorbed.
    nu: Option<f64>,
}

fn hold_gains(q: &TubeQuantities, pb: &PlantBounds, hold_s: f64, g: &DiagGains, absorb: bool) -> HoldGains {
    let n = q.n;
    let (kb, _) = k_bar(q, pb, g);
    let nb = DMatrix::from_fn(n, n, |i, j| q.m_inv_psd[(i, j)].min(q.m_inv_psd[(j, i)]));
    // θ: λmax of the enclosed −K̄^½𝒩̄K̄^½ negated, i.e. θI − K̄^½𝒩̄K̄^½ ≻ 0 verified.
    let ks: Vec<Interval> = kb.iter().map(|k| Interval::point(*k).sqrt()).collect();
    let neg_kn = IMatrix::from_fn(n, n, |i, j| -(ks[i] * ks[j] * Interval::point(nb[(i, j)])));
    let t = if neg_kn.iter().all(|x| x.is_finite()) {
        let mid = neg_kn.map(|x| x.mid());
        let scale = mid.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let est = (scale.is_finite()).then(|| (mid.symmetric_eigenvalues().min(), scale));
        -verified_gamma(&neg_kn, &DMatrix::identity(n, n), est)
    } else {
        f64::INFINITY
    };
    let theta = if t.is_nan() { f64::INFINITY } else { t.max(0.0) };
    let kappa = mul_up(hold_s, theta);
    let dn: Vec<f64> = (0..n).map(|i| sum_up(nb.row(i).iter().cloned())).collect();
    // (5.8): ν = max_j (Σ_l H_jl)/k̄_j, H = ΛM̄0ᵀ𝒩̄M̄0Λ, and D_F, with the absorbed feedforward.
    let (d_f, nu) = if absorb {
        let a = cols_up(&q.m0_bar, &g.mu);
        let col: Vec<f64> = (0..n).map(|j| sum_up(a.column(j).iter().cloned())).collect();
        let d_f = (0..n).map(|i| sum_up((0..n).map(|j| div_up(mul_up(a[(i, j)], col[j]), kb[j])))).collect();
        let hm = mm_up(&mm_up(&a.transpose(), &nb), &a);
        let nu = (0..n).map(|j| div_up(sum_up(hm.row(j).iter().cloned()), kb[j])).fold(0.0f64, f64::max);
        (d_f, Some(nu))
    } else {
        (vec![0.0; n], None)
    };
    HoldGains { theta, kappa, dn, d_f, nu }
}

/// The hold (4.6) from its gains' part and the weights `ζ`, `ξ` (and `ζ'`):
/// `ψ = κ²(1 + ζ)(1 + 1/ξ) + κh(1 + 1/ζ)(1 + ζ')ν` (5.8) (the last term with the absorbed
/// feedforward only).
fn hold_of(hg: &HoldGains, hold_s: f64, w: &Weights) -> Hold {
    let HoldGains { theta, kappa, ref dn, ref d_f, nu } = *hg;
    let psi_f = match (w.ff_absorb, nu) {
        (Some((_, zp)), Some(nu)) => {
            let split = mul_up(add_up(1.0, div_up(1.0, w.zeta)), add_up(1.0, zp));
            mul_up(mul_up(mul_up(kappa, hold_s), split), nu)
        }
        _ => 0.0,
    };
    let psi = add_up(mul_up(mul_up(kappa, kappa), mul_up(add_up(1.0, w.zeta), add_up(1.0, div_up(1.0, w.xi)))), psi_f);
    Hold { theta, kappa, psi, dn: dn.clone(), d_f: d_f.clone() }
}

/// What a tube certificate's constants take from the gains alone (and from the held
/// feedforward's treatment), not from the other weights or the level: the gains' part of the
/// pieces of §3–§5, of the hold (4.6) (`θ` verified with an interval Cholesky) and `M̂`. A weight
/// search forms it once per gains and treatment and assembles every candidate with it
/// ([`assemble_quiet`] with `Some`); the certificates are the same floats as with `None`.
#[derive(Clone, Debug)]
pub(crate) struct GainParts {
    ff: FfTreatment,
    hold_s: f64,
    pieces: GainPieces,
    hold: HoldGains,
    mhat: DMatrix<f64>,
}

impl GainParts {
    /// The parts for these gains, with the held feedforward absorbed (4.7) or not, at the current
    /// state (4.8) or over the window.
    pub(crate) fn new(
        q: &TubeQuantities,
        pb: &PlantBounds,
        hold_s: f64,
        g: &DiagGains,
        absorb: bool,
        current: bool,
    ) -> Self {
        let ff = FfTreatment { absorb, current };
        GainParts {
            ff,
            hold_s,
            pieces: gain_pieces(q, pb, hold_s, g, ff),
            hold: hold_gains(q, pb, hold_s, g, absorb),
            mhat: m_hat(&q.m_bar),
        }
    }

    /// For these weights' treatment of the held feedforward and this hold.
    fn fits(&self, w: &Weights, hold_s: f64) -> bool {
        self.ff == w.treatment() && self.hold_s == hold_s
    }
}

/// `V̄0 = ½ |e_s(t0)|ᵀ M̂ |e_s(t0)| + ½ Σ b_i e_i(t0)²` (§6 "The start"), rounded up.
fn start_value(start: &Start, mhat: &DMatrix<f64>, b: &[f64]) -> f64 {
    let n = mhat.nrows();
    let es: Vec<f64> = start.es.iter().map(|x| x.abs()).collect();
    let quad = sum_up((0..n).flat_map(|i| {
        let es = &es;
        (0..n).map(move |j| mul_up(mul_up(es[i], mhat[(i, j)]), es[j]))
    }));
    let pot = sum_up((0..n).map(|i| mul_up(b[i], mul_up(start.e[i], start.e[i]))));
    mul_up(0.5, add_up(quad, pot))
}

/// The constants of §5–§6 at one level `c`, computed on `{V ≤ c'}`, `c' = c(1 + 10⁻⁶)`.
struct Level {
    /// The level `c` (J).
    c: f64,
    /// `c'`, the float `c(1 + 10⁻⁶)` (`> c`) the constants and the checks of §7 hold at.
    c_p: f64,
    /// The pieces of §3–§5 at `c'`.
    pc: Pieces,
    /// `c_W` (5.6), rounded up; infinite when the hold leaves no room for the functional.
    cw: f64,
    /// `γ`, a verified lower bound of `λ_min(P̄^(−½) Q̃ P̄^(−½))`.
    gamma: f64,
    /// `η` (5.7), rounded up.
    eta: f64,
    /// `β` (5.7), rounded up.
    beta: f64,
    /// `λ_1 = γ − η`, rounded down.
    lambda: f64,
    /// `α` (6.1), 0 without a decay rate.
    alpha: f64,
    /// A decay rate `0 < α < λ_p` exists (verified).
    alpha_ok: bool,
    /// `V_f = β/λ_p` rounded up (infinite without a decay rate).
    v_f: f64,
    /// `λ_min` of `Q̃` scaled to a unit diagonal (floating point, for the search).
    margin: f64,
}

/// The coefficient matrix `X` of the cross term `e_sᵀ(B e + W) ≤ uᵀ X v` of `V̇` (DERIVATION.md
/// (3.1s), (5.7)): `A1` off the diagonal; on it `A1_ii − L_ID,ii + max(|b_i − lo_i|, |b_i −
/// hi_i|)`, the joint's own stiffness `∂ID_i/∂q_i ∈ [lo_i, hi_i]` taken with its sign against
/// `B`'s `b_i` (with `[lo, hi] = [−L_ii, L_ii]` this is `A1 + B`); rounded up.
fn cross_block(a1: &DMatrix<f64>, a1_rest: &DMatrix<f64>, q: &TubeQuantities, b: &[f64]) -> DMatrix<f64> {
    let mut x = a1.clone();
    for i in 0..q.n {
        // Both bounds hold: the range within [−L_ii, L_ii].
        let l = q.l_id[(i, i)];
        let (lo, hi) = (q.l_id_diag[i].0.max(-l), q.l_id_diag[i].1.min(l));
        let own = abs_diff_up(b[i], lo).max(abs_diff_up(b[i], hi));
        x[(i, i)] = add_up(a1_rest[(i, i)], own);
    }
    x
}

/// `Q̃ = [[K_a − damp·K̄ − ½(D_a + D_g) − sym(A2^V), −½X], [·, BΛ]] − (k_ℓ/w_x) Lᵀ D_N L`
/// (5.7) with the split of (5.5), 2n × 2n (`A2^V` of (3.8): `A2` less the monotone friction's
/// dissipation; `X` the cross block of [`cross_block`], `A1 + B` without the stiffness's sign),
/// enclosed entry by entry in interval arithmetic: it contains the exact `Q̃` of these floats.
fn q_tilde(q: &TubeQuantities, pc: &Pieces, g: &DiagGains, w: &Weights, damp: f64, kl: f64, hd: &Hold) -> IMatrix {
    q_tilde_terms(q, pc, g, w, damp, kl, hd, Terms::ALL)
}

/// The groups of terms of `Q̃` (5.7), for [`q_tilde_terms`]: the gains' own (`K_a`, `BΛ`), the
/// hold's (`damp·K̄` and `(k_ℓ/w_x) LᵀD_N L`), the weights of the split (`½(D_a + D_g)` and the
/// absorbed feedforward's share), the couplings `sym(A2^V)` and the cross block `X`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Terms {
    gains: bool,
    hold: bool,
    weights: bool,
    a2: bool,
    cross: bool,
}

impl Terms {
    const ALL: Terms = Terms { gains: true, hold: true, weights: true, a2: true, cross: true };
    const NONE: Terms = Terms { gains: false, hold: false, weights: false, a2: false, cross: false };
    /// One group alone, with its name in [`Chain::deficit`]'s split.
    const EACH: [(&'static str, Terms); 5] = [
        ("gains (K_a, BΛ)", Terms { gains: true, ..Terms::NONE }),
        ("hold (damp·K̄, k_ℓ LᵀD_N L)", Terms { hold: true, ..Terms::NONE }),
        ("split weights (D_a, D_g, feedforward)", Terms { weights: true, ..Terms::NONE }),
        ("couplings A2", Terms { a2: true, ..Terms::NONE }),
        ("cross block X (A1 + B)", Terms { cross: true, ..Terms::NONE }),
    ];
}

/// [`q_tilde`] with only the groups `t` (the others zero): with [`Terms::ALL`] the same
/// operations on the same floats (zero intervals are added exactly), so the same enclosure.
#[allow(clippy::too_many_arguments)]
fn q_tilde_terms(
    q: &TubeQuantities,
    pc: &Pieces,
    g: &DiagGains,
    w: &Weights,
    damp: f64,
    kl: f64,
    hd: &Hold,
    t: Terms,
) -> IMatrix {
    let p = Interval::point;
    let on = |b: bool, x: Interval| if b { x } else { Interval::ZERO };
    let n = pc.a1.nrows();
    let x = cross_block(&pc.a1, &pc.a1_rest, q, &w.b);
    // (k_ℓ/w_x) LᵀD_N L = c Σ_k D_N,k (row k of L)ᵀ(row k of L), enclosed once per pair i ≤ j.
    let c = p(w.ell_factors()[1]) * p(kl);
    let l = &pc.l_mat;
    let dl = DMatrix::from_fn(n, 2 * n, |k, j| hd.dn[k] * l[(k, j)]);
    let mut lnl = IMatrix::from_element(2 * n, 2 * n, Interval::ZERO);
    for i in 0..2 * n {
        for j in i..2 * n {
            // Each term two products, then at most n − 1 sums ([`nonneg_bounds`]).
            let s = (0..n).fold(0.0, |s, k| s + l[(k, i)] * dl[(k, j)]);
            let e = match nonneg_bounds(s, n + 1) {
                Some((lo, hi)) => Interval::new(lo, hi).unwrap_or(Interval::ENTIRE),
                None => (0..n).fold(Interval::ZERO, |s, k| s + p(l[(k, i)]) * p(l[(k, j)]) * p(hd.dn[k])),
            };
            lnl[(i, j)] = e * c;
            lnl[(j, i)] = lnl[(i, j)];
        }
    }
    IMatrix::from_fn(2 * n, 2 * n, |i, j| {
        let block = if i < n && j < n {
            let a2s = (p(pc.a2_v[(i, j)]) + p(pc.a2_v[(j, i)])).mul_f(0.5);
            if i == j {
                // (5.8): the absorbed feedforward's Young share, D_F/(2 z2), on the u-block.
                let ff = match w.ff_absorb {
                    Some((z2, _)) => p(hd.d_f[i]) / p(2.0 * z2),
                    None => Interval::ZERO,
                };
                // (4.8): no window term, no Young step for it, no D_g.
                let d_g = if w.ff_current { Interval::ZERO } else { p(w.d_g[i]) };
                on(t.gains, p(g.k_a[i]))
                    - on(t.hold, p(damp) * p(pc.k_bar[i]))
                    - on(t.weights, (p(w.d_a[i]) + d_g).mul_f(0.5))
                    - on(t.weights, ff)
                    - on(t.a2, a2s)
            } else {
                -on(t.a2, a2s)
            }
        } else if i < n {
            -on(t.cross, p(x[(i, j - n)]).mul_f(0.5))
        } else if j < n {
            -on(t.cross, p(x[(j, i - n)]).mul_f(0.5))
        } else if i == j {
            on(t.gains, p(w.b[i - n]) * p(g.mu[i - n]))
        } else {
            Interval::ZERO
        };
        block - on(t.hold, lnl[(i, j)])
    })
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
    /// `P̄` of `V ≤ xᵀP̄x`.
    p_bar: DMatrix<f64>,
    /// The gains' part of the pieces ([`gain_pieces`]).
    gp: &'a GainPieces,
    /// `B`'s part of the pieces ([`weight_pieces`]).
    wp: WeightPieces,
    /// A search's candidate ([`assemble_quiet`]): `γ` is not verified where the midpoint `Q̃`
    /// is not positive definite (it cannot decrease there).
    quiet: bool,
}

impl<'a> Chain<'a> {
    /// The chain of a candidate from its gains' parts (which must fit `w` and `hold_s`).
    fn new(
        q: &'a TubeQuantities,
        pb: &'a PlantBounds,
        hold_s: f64,
        g: &'a DiagGains,
        w: &'a Weights,
        parts: &'a GainParts,
        quiet: bool,
    ) -> Self {
        debug_assert!(parts.fits(w, hold_s));
        let hd = hold_of(&parts.hold, hold_s, w);
        let p_bar = p_bar(&parts.mhat, &w.b);
        let wp = weight_pieces(q, g, &parts.pieces, &w.b);
        Chain { q, pb, hold_s, g, w, hd, p_bar, gp: &parts.pieces, wp, quiet }
    }

    /// The constants at level `c` with the functional's decay weight `γ_W`: the pieces at
    /// `c' = c(1 + 10⁻⁶)`; (5.6) `c_W = z0 h / 2 / (e^(−γ_W h) − ψ)`, `damp = 1/(2z0) + c_W h θ²(1 +
    /// ζ)(1 + ξ)`, `k_ℓ = c_W h θ(1 + 1/ζ)` (enclosed, the upper ends taken); `Q̃` (5.7) enclosed
    /// and `γ` verified (§6 "The decay"); (5.7) `η = ½ Σ g_ℓ,i²/d_g,i + (k_ℓ/w_g) g_ℓᵀD_N g_ℓ`,
    /// `β = ½ Σ ℓ0,i²/d_a,i + (k_ℓ/w_0) ℓ0ᵀD_N ℓ0` (the split of (5.5); `(¼, ¼, ½)` gives the
    /// `4k_ℓ`, `2k_ℓ` of the text), rounded up; the decay `α` of (6.1) at the rate `min(γ, γ_W)`
    /// and `V_f = β/λ_p` (§6 "Rate and ultimate level").
    fn at_level(&self, c: f64, gamma_w: f64) -> Level {
        let Chain { q, pb, hold_s, g, w, ref hd, ref p_bar, .. } = *self;
        let n = q.n;
        let p = Interval::point;
        let z0 = w.z0;
        let c_p = (c * (1.0 + 1e-6)).max(c.next_up());
        let pc = pieces_at(q, pb, hold_s, g, (self.gp, &self.wp), c_p);
        // (5.6), absorbed (5.8): the z-terms (z0 + z2)/2, ℓ's weight (1 + 1/ζ)(1 + 1/ζ').
        let z2 = w.ff_absorb.map_or(Interval::ZERO, |(z2, _)| p(z2));
        let denom = (-p(gamma_w).mul_f(hold_s)).exp() - p(hd.psi);
        let cw = if denom.lo() > 0.0 { ((p(z0) + z2).mul_f(hold_s).mul_f(0.5) / denom).hi() } else { f64::INFINITY };
        let (damp, kl) = self.damp_kl(cw);
        let qt =
            cw.is_finite().then(|| q_tilde(q, &pc, g, w, damp, kl, hd)).filter(|m| m.iter().all(|x| x.is_finite()));
        let (gamma, margin) = if let Some(qt) = qt {
            let mid = qt.map(|x| x.mid());
            let margin = unit_diagonal_min_eigenvalue(&mid);
            // A search's candidate whose midpoint `Q̃` is not positive definite has `γ ≤ 0`
            // (`γ` is at most the pencil's smallest eigenvalue at the midpoint): no decrease
            // whatever its value, and the search's score reads `q_margin` there. Its `γ` is not
            // verified (−∞); an explained certificate always verifies it.
            if self.quiet && !(margin > 0.0) {
                (f64::NEG_INFINITY, margin)
            } else {
                (verified_gamma(&qt, p_bar, min_generalized_eigenvalue(&mid, p_bar)), margin)
            }
        } else {
            (f64::NEG_INFINITY, -1e3 - hd.psi)
        };
        let [f0, _, fg] = w.ell_factors();
        let form = |v: &DVector<f64>, d: &[f64], f: f64| {
            let young = sum_up((0..n).map(|i| div_up(mul_up(v[i], v[i]), d[i])));
            let dn = sum_up((0..n).map(|i| mul_up(hd.dn[i], mul_up(v[i], v[i]))));
            add_up(mul_up(0.5, young), mul_up(mul_up(f, kl), dn))
        };
        // (4.8): no window term, η = 0 exactly (whatever w_g is).
        let eta = if w.ff_current { 0.0 } else { form(&pc.g_l, &w.d_g, fg) };
        let beta = form(&pc.l0, &w.d_a, f0);
        let rate = gamma.min(gamma_w.max(0.0));
        // The remaining window terms (the held feedforward, the robust term) refer to the state the
        // acting torque was computed from: a window of h.
        let decay = decay_rate(rate, eta, hold_s);
        let (alpha, v_f) = match decay {
            Some((alpha, lambda_p)) => (alpha, div_up(beta, lambda_p)),
            None => (0.0, f64::INFINITY),
        };
        Level {
            c,
            c_p,
            pc,
            cw,
            gamma,
            eta,
            beta,
            lambda: sub_down(gamma, eta),
            alpha,
            alpha_ok: decay.is_some(),
            v_f,
            margin,
        }
    }

    /// `damp = 1/(2z0) + c_W h θ²(1 + ζ)(1 + ξ)` and `k_ℓ = c_W h θ(1 + 1/ζ)(1 + 1/ζ')` (5.6),
    /// enclosed, the upper ends; infinite where `c_W` is.
    fn damp_kl(&self, cw: f64) -> (f64, f64) {
        let (w, hd, p) = (self.w, &self.hd, Interval::point);
        if !cw.is_finite() {
            return (f64::INFINITY, f64::INFINITY);
        }
        let zp_inv = w.ff_absorb.map_or(Interval::ZERO, |(_, zp)| Interval::ONE / p(zp));
        let (cwh, th) = (p(cw).mul_f(self.hold_s), p(hd.theta));
        let damp =
            Interval::ONE / p(2.0 * w.z0) + cwh * th.sqr() * (Interval::ONE + p(w.zeta)) * (Interval::ONE + p(w.xi));
        let kl = cwh * th * (Interval::ONE + Interval::ONE / p(w.zeta)) * (Interval::ONE + zp_inv);
        (damp.hi(), kl.hi())
    }

    /// What the margin of `Q̃` (5.7) at this level is made of, in words, in floating point at the
    /// enclosure's midpoint (no claim). Where a diagonal entry is not positive: the worst
    /// one, split by the groups of [`Terms`]. Else, with `S = diag(Q̃)^(−½)` and `v` the unit
    /// eigenvector of `λ_min(S Q̃ S)`, `u = S v` splits `λ_min = Σ_groups uᵀ Q̃_group u`, and `v`'s
    /// largest entries name the coordinates (`e_s,i`, `e_i`) it lives on. `None` where `Q̃` is
    /// not finite.
    fn deficit(&self, lv: &Level) -> Option<String> {
        let (damp, kl) = self.damp_kl(lv.cw);
        let (q, g, w, hd) = (self.q, self.g, self.w, &self.hd);
        let mid = |t: Terms| q_tilde_terms(q, &lv.pc, g, w, damp, kl, hd, t).map(|x| x.mid());
        let all = mid(Terms::ALL);
        let m = all.nrows();
        if !all.iter().all(|x| x.is_finite()) {
            return None;
        }
        let name = |i: usize| if i < q.n { format!("e_s,{}", i + 1) } else { format!("e_{}", i - q.n + 1) };
        let split = |f: &dyn Fn(&DMatrix<f64>) -> f64| {
            Terms::EACH.iter().map(|(n, t)| format!("{:+.4} {n}", f(&mid(*t)))).collect::<Vec<_>>().join(" ")
        };
        let worst = (0..m).min_by(|&a, &b| all[(a, a)].total_cmp(&all[(b, b)]))?;
        if !(all[(worst, worst)] > 0.0) {
            let unit = if worst < q.n { "N·m·s/rad" } else { "J/rad²·s" };
            return Some(format!(
                "Q̃'s diagonal at {} is {:.4e} {unit} = {}: this joint's own gain does not pay for its own terms",
                name(worst),
                all[(worst, worst)],
                split(&|x: &DMatrix<f64>| x[(worst, worst)])
            ));
        }
        let s: Vec<f64> = (0..m).map(|i| 1.0 / all[(i, i)].sqrt()).collect();
        let scaled = DMatrix::from_fn(m, m, |i, j| 0.5 * (all[(i, j)] + all[(j, i)]) * s[i] * s[j]);
        let eig = scaled.symmetric_eigen();
        let k = (0..m).min_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]))?;
        let v = eig.eigenvectors.column(k).into_owned();
        let u = DVector::from_fn(m, |i, _| v[i] * s[i]);
        let mut on: Vec<usize> = (0..m).collect();
        on.sort_by(|&a, &b| (v[b] * v[b]).total_cmp(&(v[a] * v[a])));
        let on: Vec<String> =
            on.iter().take(4).map(|&i| format!("{} ({:.0} %)", name(i), 100.0 * v[i] * v[i])).collect();
        // The cross block's share that is `V`'s own `e_sᵀBe` (from `ė = −Λe + e_s`: `−b_i u_i u_{n+i}`,
        // both off-diagonal blocks), the rest being the model's `A1` and the stiffness's sign.
        let own_b = -(0..q.n).map(|i| w.b[i] * u[i] * u[q.n + i]).sum::<f64>();
        Some(format!(
            "λ_min of the unit-diagonal Q̃ = {:.4} = {} (of the cross block, {own_b:+.4} is V's own e_sᵀBe); its eigenvector lies on {}",
            eig.eigenvalues[k],
            split(&|x: &DMatrix<f64>| u.dot(&(x * &u))),
            on.join(", ")
        ))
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
fn decrease_reason(lv: &Level, hd: &Hold, hold_s: f64, consistent: bool, reasons: &mut Reasons) {
    let (kappa, psi, gamma, eta, lambda) = (hd.kappa, hd.psi, lv.gamma, lv.eta, lv.lambda);
    if !lv.cw.is_finite() {
        reasons.add(|| format!(
            "the hold is too long for these gains: κ = h·λmax(K̄^½ M⁻¹ K̄^½) = {kappa:.3} (h = {:.2} ms) leaves no room for the functional (κ²(1 + ζ)(1 + 1/ξ) = {psi:.3} ≥ 1): lower k_a on the light joints",
            hold_s * 1e3
        ));
    } else if !(lambda > 0.0) {
        reasons.add(|| format!(
            "no Lyapunov decrease: γ − η = {gamma:.4} − {eta:.4} = {lambda:.4} ≤ 0 (γ: the gains against the couplings A1, A2 and the hold's share of K_a at κ = {kappa:.3}; η: the window terms)"
        ));
    } else if !lv.alpha_ok {
        reasons.add(|| format!(
            "no decay rate: no α with 0 < α < λ_p = min(γ, γ_W) − e^(αh)η (γ = {gamma:.4}, η = {eta:.4}, h = {:.2} ms)",
            hold_s * 1e3
        ));
    } else if !lv.v_f.is_finite() {
        reasons.add(|| "no Lyapunov decrease: the ultimate level V_f is not finite".into());
    } else if !consistent {
        reasons.add(|| "the bounds grow faster than the level they are computed at (no consistent level)".into());
    }
}

/// The ultimate bounds (§6), rounded up: `b_min`, `‖e‖ ≤ √(2V_f/b_min)`, `|e_i| ≤ √(2V_f/b_i)`,
/// and `‖e_s‖ ≤ min(√(2V_f Σ m̂_i), √(2V_f/σ_min))`.
fn ultimate_bounds(q: &TubeQuantities, b: &[f64], v_f: f64) -> (f64, f64, Vec<f64>, f64) {
    let n = q.n;
    let b_min = b.iter().cloned().fold(f64::INFINITY, f64::min);
    let v2 = mul_up(2.0, v_f);
    let e_bound = sqrt_up(div_up(v2, b_min));
    let e_bound_per_joint: Vec<f64> = b.iter().map(|bi| sqrt_up(div_up(v2, *bi))).collect();
    let m_hat_sum = sum_up((0..n).map(|i| q.m_inv[(i, i)]));
    let es_bound = sqrt_up(mul_up(v2, m_hat_sum)).min(if q.sigma_min > 0.0 {
        sqrt_up(div_up(v2, q.sigma_min))
    } else {
        f64::INFINITY
    });
    (b_min, e_bound, e_bound_per_joint, es_bound)
}

/// The reasons a certificate fails, or what the user should know: formatted only when
/// `explain` (the search assembles thousands of candidates and only counts them, [`assemble_quiet`]);
/// otherwise every reason is an empty string, so the count is the same.
struct Reasons {
    explain: bool,
    list: Vec<String>,
}

impl Reasons {
    fn add(&mut self, text: impl FnOnce() -> String) {
        self.list.push(if self.explain { text() } else { String::new() });
    }
}

/// §7 tube invariance: the certified set `{V ≤ c'}` reaches `|e_i| ≤ √c' ê_i ≤ r_i`
/// (`sc ≥ √c'`, the reach rounded up). Pushes a reason per joint that leaves the tube.
fn tube_check(q: &TubeQuantities, pc: &Pieces, sc: f64, reasons: &mut Reasons) -> bool {
    let mut tube_ok = true;
    for i in 0..q.n {
        let reach = mul_up(sc, pc.e_hat[i]);
        if !(reach <= q.r[i]) {
            tube_ok = false;
            reasons.add(|| {
                format!(
                    "joint {}: the certified set reaches |e| = {reach:.4} rad, outside the tube of {:.4} rad",
                    i + 1,
                    q.r[i]
                )
            });
        }
    }
    tube_ok
}

/// What the torque check (7.1) takes from the gains alone, per joint `i`: `φ̄_i + ν_i`,
/// `min(S1, S2)` and the row `ḡ_e,i·` (the level set's extents `ê` and the level are the
/// candidate's). The same floats as formed inside the check before.
#[derive(Clone, Debug)]
struct TorqueGains {
    base: Vec<f64>,
    s12: Vec<f64>,
    ge: DMatrix<f64>,
}

/// `n_s = n_v + Λn_q` (rounded up) as [`gain_pieces`] formed it.
fn torque_gains(
    q: &TubeQuantities,
    pb: &PlantBounds,
    mu: &[f64],
    (k_bar, n_s): (&[f64], &[f64]),
    s_hat: &DVector<f64>,
) -> TorqueGains {
    let n = q.n;
    let n_bar = DMatrix::from_fn(n, n, |j, k| q.m_inv_psd[(j, k)].abs().max(q.m_inv_psd[(k, j)].abs()));
    let mut base = vec![0.0; n];
    let mut s12 = vec![0.0; n];
    let mut ge = DMatrix::zeros(n, n);
    for i in 0..n {
        let noise = sum_up([
            row_up(&q.m0_bar, i, |j| mul_up(mu[j], pb.n_v[j])),
            row_up(&q.c0_bar, i, |j| mul_up(mu[j], pb.n_q[j])),
            mul_up(k_bar[i], n_s[i]),
        ]);
        let gs: Vec<f64> =
            (0..n).map(|j| add_up(mul_up(q.m0_bar[(i, j)], mu[j]), if i == j { k_bar[i] } else { 0.0 })).collect();
        for j in 0..n {
            ge[(i, j)] = add_up(mul_up(mul_up(q.m0_bar[(i, j)], mu[j]), mu[j]), mul_up(q.c0_bar[(i, j)], mu[j]));
        }
        let s1 = sum_up((0..n).map(|j| mul_up(gs[j], s_hat[j])));
        let s1 = mul_up(s1, s1);
        let s2 = mul_up(2.0, sum_up((0..n).map(|j| mul_up(gs[j], row_up(&n_bar, j, |k| gs[k])))));
        base[i] = add_up(q.phi_bar[i], noise);
        s12[i] = s1.min(s2);
    }
    TorqueGains { base, s12, ge }
}

/// §7 torque limits (7.1): the peak torque of the law on `{V ≤ c'}` (`sc ≥ √c'`), per joint,
/// `φ̄_i + ν_i + √c' √(min(S1, S2) + Σ_j (ḡ_e,j ê_j)²)`: the noise `ν = M̄0Λn_v + C̄0Λn_q + K̄n_s`
/// (`n_s = n_v + Λn_q`), and the part linear in the state, `g_sᵀe_s + g_eᵀe` with `|g_s,j| ≤
/// ḡ_s,j := M̄0_ij μ_j + δ_ij K̄_i`, `|g_e,j| ≤ ḡ_e,j := M̄0_ij μ_j² + C̄0_ij μ_j`, bounded by the
/// level set's support function, `S1 = (Σ_j ḡ_s,j ŝ_j)²`, `S2 = 2 ḡ_sᵀ𝒩̄ḡ_s` (DERIVATION.md §7;
/// never above the extents taken one by one, `√c' (Σ_j ḡ_s,j ŝ_j + Σ_j ḡ_e,j ê_j)`); rounded
/// up, against `τ_max` (and no rate limit). Pushes the reasons; returns the peak and the
/// verdict.
fn torque_check(
    q: &TubeQuantities,
    pb: &PlantBounds,
    tg: &TorqueGains,
    pc: &Pieces,
    sc: f64,
    reasons: &mut Reasons,
) -> (DVector<f64>, bool) {
    let n = q.n;
    let peak = DVector::from_fn(n, |i, _| {
        let se = sum_up((0..n).map(|j| {
            let x = mul_up(tg.ge[(i, j)], pc.e_hat[j]);
            mul_up(x, x)
        }));
        add_up(tg.base[i], mul_up(sc, sqrt_up(add_up(tg.s12[i], se))))
    });
    let mut torque_limits_ok = !pb.rate_limited;
    if pb.rate_limited {
        reasons.add(|| "a torque-rate limit is configured: the certificate does not cover it".into());
    }
    for i in 0..n {
        if !(peak[i] <= pb.tau_max[i]) {
            torque_limits_ok = false;
            reasons.add(|| {
                format!(
                    "joint {}: the law may ask for {:.2} N·m on the certified set, over the {:.2} N·m limit",
                    i + 1,
                    peak[i],
                    pb.tau_max[i]
                )
            });
        }
    }
    (peak, torque_limits_ok)
}

/// §7 joint and velocity limits: the tube `[min q_d − r, max q_d + r]` (its ends rounded
/// outward) within the position limits, and `b̄1 + ē + n_v` (rounded up) below the daemon's
/// velocity fault threshold. Pushes the reasons.
fn limits_check(q: &TubeQuantities, pb: &PlantBounds, e_dot: &DVector<f64>, reasons: &mut Reasons) -> bool {
    let mut limits_ok = true;
    for i in 0..q.n {
        if let Some((lo, hi)) = pb.position_limits.get(i).copied().flatten() {
            let (a, z) = q.q_range[i];
            let (low, high) = (sub_down(a, q.r[i]), add_up(z, q.r[i]));
            if !(low >= lo && high <= hi) {
                limits_ok = false;
                reasons.add(|| {
                    format!(
                        "joint {}: the tube [{low:.3}, {high:.3}] rad leaves the position limits [{lo:.3}, {hi:.3}] rad",
                        i + 1,
                    )
                });
            }
        }
        let v = add_up(add_up(q.qd_bar[i], e_dot[i]), pb.n_v[i]);
        if !(v < pb.velocity_fault.get(i).copied().unwrap_or(f64::INFINITY)) {
            limits_ok = false;
            reasons.add(|| {
                format!(
                    "joint {}: the velocity may reach {v:.3} rad/s on the certified set, the daemon's fault threshold is {:.3}",
                    i + 1,
                    pb.velocity_fault[i]
                )
            });
        }
    }
    limits_ok
}

/// The envelope `E(t) = V_f + (V̄0 − V_f) e^(−αt)` at the settled level, with what the daemon
/// needs to re-base it: `b_i`, `m̂_i = Σ_j M̂_ij`, `K̄_i`, `c_W h²/2` (5.4) (rounded up).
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
        w_coef: if lv.cw.is_finite() { mul_up(mul_up(lv.cw, mul_up(hold_s, hold_s)), 0.5) } else { 0.0 },
        k_bar: [0.0; rmc_dynamics::MAX_JOINTS],
        c_level: lv.c,
        covered: v0 <= lv.c,
    };
    for i in 0..n {
        env.b[i] = b[i];
        env.m_hat_diag[i] = sum_up(mhat.row(i).iter().cloned());
        env.k_bar[i] = lv.pc.k_bar[i];
    }
    env
}

/// Assembles the certificate for the gains and weights (DERIVATION.md §3–§7). `hold_s` is
/// `h = P + D`; `start` the errors when the law takes over. The steps: the hold (4.6), `V̄0`,
/// the level and its constants (§5–§6), the verdict on the decrease, the ultimate bounds, the
/// §7 checks on `{V ≤ c'}`, `c' = c(1 + 10⁻⁶)` (the level the constants were computed at, so
/// `pc.e_dot` is `ē' = √c' ė̂`), the envelope. Every claim holds in exact arithmetic for the f64
/// inputs (module doc, "Floating point").
pub fn assemble(
    q: &TubeQuantities,
    pb: &PlantBounds,
    hold_s: f64,
    g: &DiagGains,
    w: &Weights,
    start: &Start,
) -> TubeCertificate {
    assemble_explained(q, pb, hold_s, g, w, start, true, None)
}

/// [`assemble`] without the text of the reasons: `reasons` holds one empty string per reason
/// (the count is the same), every verdict and every number the search reads is the same; where
/// the midpoint `Q̃` is not positive definite (`q_margin ≤ 0`, no decrease possible) `γ` and
/// `λ` are `−∞` instead of a verified negative bound. For searches that assemble
/// thousands of candidates and explain only the one they keep (formatting was ~6 % of
/// `rmcd bound`'s time on the Panda, by perf). `parts`: the gains' parts formed beforehand
/// ([`GainParts::new`] for the same quantities, plant bounds, hold and gains, and `w`'s treatment
/// of the held feedforward; parts that do not fit `w` or `hold_s` are formed afresh, as `None`
/// is) — the same certificate, float for float.
pub(crate) fn assemble_quiet(
    q: &TubeQuantities,
    pb: &PlantBounds,
    hold_s: f64,
    g: &DiagGains,
    w: &Weights,
    start: &Start,
    parts: Option<&GainParts>,
) -> TubeCertificate {
    assemble_explained(q, pb, hold_s, g, w, start, false, parts)
}

fn assemble_explained(
    q: &TubeQuantities,
    pb: &PlantBounds,
    hold_s: f64,
    g: &DiagGains,
    w: &Weights,
    start: &Start,
    explain: bool,
    parts: Option<&GainParts>,
) -> TubeCertificate {
    let b = &w.b;
    let own;
    let parts = match parts.filter(|p| p.fits(w, hold_s)) {
        Some(p) => p,
        None => {
            own = GainParts::new(q, pb, hold_s, g, w.ff_absorb.is_some(), w.ff_current);
            &own
        }
    };
    let mhat = &parts.mhat;
    let v0 = start_value(start, mhat, b);
    let chain = Chain::new(q, pb, hold_s, g, w, parts, !explain);
    let lv = chain.settle_level(v0);
    // Without a decrease (and with room for the functional), what Q̃'s margin is made of, in words.
    let short = !(lv.lambda > 0.0) && lv.cw.is_finite();
    let deficit = (explain && short).then(|| chain.deficit(&lv)).flatten();
    let hd = chain.hd;
    // The proof needs every free weight positive (§5) and the gains of §1; the search only makes
    // such ones, a caller of the API might not.
    let weights_ok = w.positive();
    let gains_ok = g.admissible();
    let decreasing = weights_ok && gains_ok && lv.lambda > 0.0 && lv.alpha_ok && lv.v_f.is_finite();
    // Against the level the last constants were computed for (not a level raised after them).
    let consistent = v0.max(lv.v_f) <= lv.c;
    let mut reasons = Reasons { explain, list: Vec::new() };
    decrease_reason(&lv, &hd, hold_s, consistent, &mut reasons);
    if short {
        reasons.add(|| {
            let d = deficit.unwrap_or_else(|| "Q̃ is not finite".into());
            format!("what Q̃'s margin is made of (floating point, at the midpoint): {d}")
        });
    }
    if !weights_ok {
        reasons.add(|| format!("a free weight of the proof is not positive and finite (§5): {w:?}"));
    }
    if !gains_ok {
        reasons.add(|| format!("the gains are not those of the law (k_a, μ > 0, k_c ≥ 0, finite; §1): {g:?}"));
    }
    let window_ok = q.h >= hold_s;
    if !window_ok {
        reasons.add(|| {
            format!(
                "the model quantities' oscillations were taken over windows of {:.3} ms, shorter than the hold h = {:.3} ms (§8): recompute them for this loop",
                q.h * 1e3,
                hold_s * 1e3
            )
        });
    }
    let (b_min, e_bound, e_bound_per_joint, es_bound) = ultimate_bounds(q, b, lv.v_f);
    let sc = sqrt_up(lv.c_p);
    let tube_ok = tube_check(q, &lv.pc, sc, &mut reasons);
    let (peak, torque_limits_ok) = torque_check(q, pb, &parts.pieces.torque, &lv.pc, sc, &mut reasons);
    let limits_ok = limits_check(q, pb, &lv.pc.e_dot, &mut reasons);
    let reasons = reasons.list;
    let envelope = envelope(&lv, v0, b, b_min, mhat, hold_s);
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
        accel_rhs: pc.accel_rhs.iter().cloned().collect(),
        accel_gain: pc.accel_gain,
        accel_in_l0: w.ff_absorb.is_none() || w.ff_current,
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
            ff_current: false,
        }
    }

    fn at_rest(n: usize) -> Start {
        Start { e: vec![0.0; n], es: vec![0.0; n] }
    }

    const H: f64 = 1e-3;

    /// A small deterministic generator (tests only).
    struct Lcg(u64);
    impl Lcg {
        fn unit(&mut self) -> f64 {
            self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, a: f64, b: f64) -> f64 {
            a + (b - a) * self.unit()
        }
    }

    /// Case `k` of a random family of small certificates (1–3 joints, couplings, friction, the
    /// robust term, both treatments of the held feedforward, starts at rest and in motion).
    fn family(k: u64) -> (TubeQuantities, PlantBounds, f64, DiagGains, Weights, Start) {
        let mut r = Lcg(0x5eed_0000 + 7919 * k);
        let n = 1 + (k % 3) as usize;
        let h = [1e-3, 2e-3][(k / 3 % 2) as usize];
        let mut q = quantities(n, h);
        let sym = |r: &mut Lcg, d: (f64, f64), o: (f64, f64)| {
            let mut m = DMatrix::zeros(n, n);
            for i in 0..n {
                m[(i, i)] = r.range(d.0, d.1);
                for j in 0..i {
                    let v = r.range(o.0, o.1);
                    m[(i, j)] = v;
                    m[(j, i)] = v;
                }
            }
            m
        };
        let full = |r: &mut Lcg, a: f64, b: f64| DMatrix::from_fn(n, n, |_, _| r.range(a, b));
        q.r = (0..n).map(|_| r.range(0.05, 0.3)).collect();
        q.p_id = (0..n).map(|_| r.range(0.01, 0.2)).collect();
        q.l_id = full(&mut r, 0.0, 0.5);
        for i in 0..n {
            q.l_id[(i, i)] = r.range(0.05, 5.0);
        }
        q.l_id_diag = (0..n)
            .map(|i| {
                let l = q.l_id[(i, i)];
                let lo = -l + l * r.unit();
                (lo, lo + (l - lo) * r.unit())
            })
            .collect();
        q.d_m = full(&mut r, 0.0, 0.05);
        for i in 0..n {
            q.d_m[(i, i)] = r.range(0.01, 0.2);
        }
        q.d_c = full(&mut r, 0.0, 0.05);
        q.b_c = full(&mut r, 0.0, 0.05);
        q.c_k = (0..n).map(|_| full(&mut r, 0.0, 0.05)).collect();
        q.m_bar = sym(&mut r, (0.5, 2.0), (0.0, 0.3));
        let m_inv_diag: Vec<f64> = (0..n).map(|i| r.range(1.0, 1.5) / q.m_bar[(i, i)]).collect();
        q.m_inv = DMatrix::from_fn(n, n, |i, j| (m_inv_diag[i] * m_inv_diag[j]).sqrt());
        q.m_inv_psd = sym(&mut r, (0.0, 0.0), (0.0, 0.2));
        for i in 0..n {
            q.m_inv_psd[(i, i)] = m_inv_diag[i];
        }
        q.sigma_min = r.range(0.2, 0.5);
        q.g_bar = (0..n).map(|_| r.range(1.0, 10.0)).collect();
        q.phi_bar = (0..n).map(|_| r.range(1.0, 10.0)).collect();
        q.m0_bar = sym(&mut r, (0.5, 2.0), (0.0, 0.3));
        q.c0_bar = full(&mut r, 0.0, 0.05);
        q.omega_phi = (0..n).map(|_| r.range(1e-4, 1e-2)).collect();
        q.omega_m = full(&mut r, 0.0, 1e-3);
        q.omega_c = full(&mut r, 0.0, 1e-3);
        q.qd_bar = (0..n).map(|_| r.range(0.1, 1.0)).collect();
        q.qdd_bar = (0..n).map(|_| r.range(0.1, 1.0)).collect();
        let mut pb = plant(n);
        pb.f0 = (0..n).map(|_| r.range(0.0, 0.1)).collect();
        pb.f1 = (0..n).map(|_| r.range(0.0, 0.5)).collect();
        pb.friction_slope = pb.f1.iter().map(|f| f * r.unit()).collect();
        pb.delta = (0..n).map(|_| r.range(0.0, 0.05)).collect();
        pb.n_q = (0..n).map(|_| r.range(1e-6, 1e-4)).collect();
        pb.n_v = (0..n).map(|_| r.range(1e-5, 1e-3)).collect();
        pb.tau_max = (0..n).map(|_| r.range(50.0, 200.0)).collect();
        let k_c = if r.unit() < 0.5 { 0.0 } else { r.range(0.0, 30.0) };
        let g = DiagGains {
            k_a: (0..n).map(|_| r.range(5.0, 50.0)).collect(),
            k_c: vec![k_c; n],
            mu: (0..n).map(|_| r.range(1.0, 10.0)).collect(),
        };
        let w = Weights {
            b: (0..n).map(|i| g.k_a[i] * g.mu[i] * r.range(0.5, 1.5)).collect(),
            d_a: (0..n).map(|i| g.k_a[i] * r.range(0.1, 0.5)).collect(),
            d_g: (0..n).map(|i| g.k_a[i] * r.range(0.05, 0.3)).collect(),
            z0: r.range(1.0, 6.0),
            zeta: r.range(0.3, 3.0),
            xi: r.range(0.3, 3.0),
            ell_split: [r.range(0.1, 0.5), r.range(0.1, 0.5), r.range(0.1, 0.6)],
            ff_absorb: if r.unit() < 0.5 { Some((r.range(0.5, 5.0), r.range(1.0, 10.0))) } else { None },
            ff_current: false,
        };
        let start = if r.unit() < 0.5 {
            at_rest(n)
        } else {
            Start { e: (0..n).map(|_| r.range(0.0, 0.02)).collect(), es: (0..n).map(|_| r.range(0.0, 0.1)).collect() }
        };
        (q, pb, h, g, w, start)
    }

    /// §7's torque peak at the worst state of the level set: for `M = 𝒩⁻¹` (so `M⁻¹ ⪯ 𝒩̄` and
    /// `(M⁻¹)_ii ≤ m̂_i`), coefficients `M0`, `C0` of either sign within `M̄0`, `C̄0`, the held
    /// gain at `K̄`, the noise and `φ` at their bounds with the worst signs, the law's torque
    /// `φ + g_sᵀe_s + g_eᵀe + ν` at the maximiser of the linear part on `{½e_sᵀMe_s + ½eᵀBe ≤ c}`
    /// (`x* ∝ (M⁻¹g_s, B⁻¹g_e)`) stays below `torque_check`'s peak, which is at most the
    /// extent-by-extent bound and, with couplings, below it.
    #[test]
    fn the_torque_peak_bounds_the_law_at_the_worst_state_of_the_level_set() {
        let mut strictly_below = 0;
        for k in 0..300u64 {
            let (mut q, pb, h, g, w, _) = family(k);
            let n = q.n;
            let mut r = Lcg(0xc0ffee + k);
            // A positive definite 𝒩 with the family's diagonal: M := 𝒩⁻¹.
            let diag: Vec<f64> = (0..n).map(|i| q.m_inv[(i, i)]).collect();
            let dmin = diag.iter().cloned().fold(f64::INFINITY, f64::min);
            let mut nn = DMatrix::from_diagonal(&DVector::from_vec(diag.clone()));
            for i in 0..n {
                for j in 0..i {
                    let v = r.range(-0.9, 0.9) * dmin / n as f64;
                    nn[(i, j)] = v;
                    nn[(j, i)] = v;
                }
            }
            q.m_inv_psd = nn.clone();
            let c = r.range(1e-4, 1e-1);
            let pc = pieces(&q, &pb, h, &g, &w.b, c, FfTreatment { absorb: false, current: false });
            let sc = c.sqrt().next_up();
            let mut reasons = Reasons { explain: false, list: Vec::new() };
            let gp = gain_pieces(&q, &pb, h, &g, FfTreatment { absorb: false, current: false });
            let (tg, s_hat) = (&gp.torque, &gp.s_hat);
            let (peak, _) = torque_check(&q, &pb, tg, &pc, sc, &mut reasons);
            let mu = &g.mu;
            for i in 0..n {
                let sign = |r: &mut Lcg| if r.unit() < 0.5 { -1.0 } else { 1.0 };
                let m0: Vec<f64> =
                    (0..n).map(|j| q.m0_bar[(i, j)] * if k % 2 == 0 { 1.0 } else { sign(&mut r) }).collect();
                let c0: Vec<f64> = (0..n).map(|j| q.c0_bar[(i, j)] * sign(&mut r)).collect();
                // τ_i − φ_i − ν_i = −Σ_j (M0_ij μ_j + δ_ij K̄_i) e_s,j + Σ_j (M0_ij μ_j² − C0_ij μ_j) e_j.
                let gs = DVector::from_fn(n, |j, _| -(m0[j] * mu[j] + if i == j { pc.k_bar[i] } else { 0.0 }));
                let ge = DVector::from_fn(n, |j, _| m0[j] * mu[j] * mu[j] - c0[j] * mu[j]);
                let quad = (gs.transpose() * &nn * &gs)[(0, 0)] + (0..n).map(|j| ge[j] * ge[j] / w.b[j]).sum::<f64>();
                let linear = (2.0 * c * quad).sqrt();
                // The maximiser really lies on the level set and attains the value.
                let es = &nn * &gs * ((2.0 * c).sqrt() / quad.sqrt());
                let e = DVector::from_fn(n, |j, _| ge[j] / w.b[j] * ((2.0 * c).sqrt() / quad.sqrt()));
                let m = nn.clone().try_inverse().expect("𝒩 is positive definite");
                let v =
                    0.5 * (es.transpose() * &m * &es)[(0, 0)] + 0.5 * (0..n).map(|j| w.b[j] * e[j] * e[j]).sum::<f64>();
                assert!(v <= c * (1.0 + 1e-9), "case {k}: the maximiser lies on the level set ({v} vs {c})");
                assert!((gs.dot(&es) + ge.dot(&e) - linear).abs() <= 1e-9 * (1.0 + linear), "case {k}");
                let n_s: Vec<f64> = (0..n).map(|j| pb.n_v[j] + mu[j] * pb.n_q[j]).collect();
                let noise: f64 = (0..n)
                    .map(|j| q.m0_bar[(i, j)] * mu[j] * pb.n_v[j] + q.c0_bar[(i, j)] * mu[j] * pb.n_q[j])
                    .sum::<f64>()
                    + pc.k_bar[i] * n_s[i];
                let tau = q.phi_bar[i] + noise + linear;
                assert!(tau <= peak[i], "case {k}, joint {i}: the law asks {tau} above the peak {}", peak[i]);
                // The extent-by-extent bound (the form before the support function).
                let l1 = q.phi_bar[i]
                    + noise
                    + sc * ((0..n)
                        .map(|j| (q.m0_bar[(i, j)] * mu[j] + if i == j { pc.k_bar[i] } else { 0.0 }) * s_hat[j])
                        .sum::<f64>()
                        + (0..n)
                            .map(|j| (q.m0_bar[(i, j)] * mu[j] * mu[j] + q.c0_bar[(i, j)] * mu[j]) * pc.e_hat[j])
                            .sum::<f64>());
                assert!(
                    peak[i] <= l1 * (1.0 + 1e-12),
                    "case {k}, joint {i}: {} above the extent-by-extent {l1}",
                    peak[i]
                );
                if peak[i] < 0.99 * l1 {
                    strictly_below += 1;
                }
            }
        }
        assert!(
            strictly_below > 100,
            "the support function tightens the peak ({strictly_below} joints 1 % or more below)"
        );
    }

    /// The outputs compared with the round-to-nearest assembly's: the verdicts as bits
    /// (feasible, decreasing, consistent, tube_ok, torque_limits_ok, limits_ok), then
    /// `γ, η, β, λ, α, V_f, V̄0, c, ‖e‖, ‖e_s‖, κ, w_coef, max torque_peak, max ā`.
    fn outputs(c: &TubeCertificate) -> (u32, [f64; 14]) {
        let bits = [c.feasible, c.decreasing, c.consistent, c.tube_ok, c.torque_limits_ok, c.limits_ok]
            .iter()
            .enumerate()
            .map(|(i, b)| (*b as u32) << i)
            .sum();
        let mx = |v: &[f64]| v.iter().cloned().fold(0.0f64, f64::max);
        (
            bits,
            [
                c.gamma,
                c.eta,
                c.beta,
                c.lambda,
                c.envelope.alpha,
                c.envelope.v_f,
                c.envelope.v0,
                c.c_level,
                c.e_bound,
                c.es_bound,
                c.kappa,
                c.envelope.w_coef,
                mx(&c.torque_peak),
                mx(&c.a_bar),
            ],
        )
    }

    /// Case `k` of the comparison: 0 the fixture, 1 the fixture with the robust term and a start
    /// in motion, then [`family`].
    fn case(k: u64) -> (TubeQuantities, PlantBounds, f64, DiagGains, Weights, Start) {
        if k >= 2 {
            return family(k);
        }
        let g = gains(2, 20.0, [0.0, 40.0][k as usize], 5.0);
        let start = if k == 0 { at_rest(2) } else { Start { e: vec![0.01, 0.01], es: vec![0.05, 0.05] } };
        (quantities(2, H), plant(2), H, g.clone(), weights(&g), start)
    }

    /// Prints [`outputs`] of every [`case`] as the rows of [`ROUND_TO_NEAREST`] and
    /// [`WITH_MARGINS`] (`inf` to be written `f64::INFINITY`): run on the assembly of commit
    /// 444a237, with and without its margins, it made those tables
    /// (`cargo test -p rmc-control --lib print_the_family -- --ignored --nocapture`).
    #[test]
    #[ignore]
    fn print_the_family() {
        let mut fe = 0;
        for k in 0..FAMILY {
            let (q, pb, h, g, w, s) = case(k);
            let c = assemble(&q, &pb, h, &g, &w, &s);
            fe += c.feasible as u32;
            let (bits, v) = outputs(&c);
            let vs: Vec<String> = v.iter().map(|x| format!("{x:e}")).collect();
            println!("    ({bits}, [{}]),", vs.join(", "));
        }
        println!("feasible {fe} / {FAMILY}");
    }

    /// The cases compared with the round-to-nearest assembly: the fixture twice, 48 random ones.
    const FAMILY: u64 = 50;

    /// A search's assembly with the gains' parts formed once is the same certificate, bit for
    /// bit (compared as their `Debug` text, which tells −0 from 0 and prints NaN), as the
    /// assembly that forms them itself — for every treatment of the held feedforward, with one
    /// set of parts reused across several weights (as the search does), and with parts that do
    /// not fit the weights or the hold (formed afresh then). Parts of the wrong treatment or hold,
    /// if they were used, change the certificate: checked too.
    #[test]
    fn assembling_with_the_gains_parts_gives_the_same_certificate() {
        let bits = |c: &TubeCertificate| format!("{c:?}");
        let mut wrong_differs = 0;
        for k in 0..FAMILY {
            let (q, pb, h, g, w0, start) = case(k);
            for (absorb, current) in [(false, false), (true, false), (true, true), (false, true)] {
                let parts = GainParts::new(&q, &pb, h, &g, absorb, current);
                for (m, f) in [1.0, 0.5, 2.0, 3.7].into_iter().enumerate() {
                    let w = Weights {
                        b: w0.b.iter().map(|x| x * f).collect(),
                        d_a: w0.d_a.iter().map(|x| x / f.sqrt()).collect(),
                        z0: w0.z0 * f,
                        zeta: w0.zeta * (1.0 + m as f64),
                        xi: w0.xi / f,
                        ff_absorb: absorb.then_some(w0.ff_absorb.unwrap_or((3.0, 4.0 * f))),
                        ff_current: current,
                        ..w0.clone()
                    };
                    let direct = bits(&assemble_quiet(&q, &pb, h, &g, &w, &start, None));
                    assert_eq!(bits(&assemble_quiet(&q, &pb, h, &g, &w, &start, Some(&parts))), direct, "case {k}");
                    for other in [
                        GainParts::new(&q, &pb, h, &g, !absorb, current),
                        GainParts::new(&q, &pb, h, &g, absorb, !current),
                        GainParts::new(&q, &pb, 2.0 * h, &g, absorb, current),
                    ] {
                        assert_eq!(bits(&assemble_quiet(&q, &pb, h, &g, &w, &start, Some(&other))), direct, "case {k}");
                        // The same parts forced on the chain (what a `fits` that let them through
                        // would do) give another certificate, as a rule.
                        let own = GainParts { ff: parts.ff, hold_s: parts.hold_s, ..other.clone() };
                        let forced = assemble_explained(&q, &pb, h, &g, &w, &start, false, Some(&own));
                        wrong_differs += usize::from(bits(&forced) != direct);
                    }
                }
            }
        }
        assert!(wrong_differs > FAMILY as usize, "{wrong_differs}");
    }

    /// `Q̃`'s groups of terms ([`Terms`]) add up to `Q̃` (so the split that `deficit` reports is
    /// exact up to rounding), and every certificate of the family without a decrease says what
    /// `Q̃`'s margin is made of.
    #[test]
    fn q_tildes_groups_add_up_and_a_failing_decrease_says_where() {
        let (mut said, mut compared) = (0, 0);
        for k in 0..FAMILY {
            let (q, pb, h, g, w, start) = case(k);
            let parts = GainParts::new(&q, &pb, h, &g, w.ff_absorb.is_some(), w.ff_current);
            let chain = Chain::new(&q, &pb, h, &g, &w, &parts, false);
            let lv = chain.settle_level(start_value(&start, &parts.mhat, &w.b));
            if lv.cw.is_finite() {
                let (damp, kl) = chain.damp_kl(lv.cw);
                let part = |t: Terms| q_tilde_terms(&q, &lv.pc, &g, &w, damp, kl, &chain.hd, t).map(|x| x.mid());
                let all = q_tilde(&q, &lv.pc, &g, &w, damp, kl, &chain.hd).map(|x| x.mid());
                assert_eq!(part(Terms::ALL), all);
                let sum = Terms::EACH.iter().fold(all.map(|_| 0.0), |s, (_, t)| s + part(*t));
                let scale = all.iter().fold(0.0f64, |m, x| m.max(x.abs()));
                for (a, b) in all.iter().zip(sum.iter()) {
                    assert!((a - b).abs() <= 1e-12 * scale, "case {k}: {a} vs {b}");
                }
                compared += 1;
            }
            let c = assemble(&q, &pb, h, &g, &w, &start);
            if !(c.lambda > 0.0) && lv.cw.is_finite() {
                assert!(
                    c.reasons.iter().any(|r| r.contains("what Q̃'s margin is made of")),
                    "case {k}: {:?}",
                    c.reasons
                );
                said += 1;
            }
        }
        assert!(compared > 10 && said > 0, "compared {compared}, said {said}");
    }

    #[test]
    fn the_fixture_is_feasible() {
        let (q, pb, g) = (quantities(2, H), plant(2), gains(2, 20.0, 0.0, 5.0));
        let c = assemble(&q, &pb, H, &g, &weights(&g), &at_rest(2));
        assert!(c.feasible, "{:?}", c.reasons);
        assert!(c.consistent && c.window_ok && c.envelope.covered);
    }

    /// (4.8): the held feedforward at the current state leaves no window term (`η = 0`, no
    /// `D_g` in `Q̃`); its couplings and constant are the window form's plus the current-state
    /// coefficients (never less), and on the fixture, whose window terms are a real share of
    /// the decay, it certifies a smaller bound.
    #[test]
    fn the_feedforward_at_the_current_state_has_no_window_term() {
        let (mut q, pb, g) = (quantities(2, H), plant(2), gains(2, 20.0, 0.0, 5.0));
        q.omega_m = DMatrix::from_element(2, 2, 0.1);
        q.omega_c = DMatrix::from_element(2, 2, 0.1);
        let window = assemble(&q, &pb, H, &g, &weights(&g), &at_rest(2));
        let current = assemble(&q, &pb, H, &g, &Weights { ff_current: true, ..weights(&g) }, &at_rest(2));
        assert!(window.eta > 0.05 * window.gamma, "η {} γ {}", window.eta, window.gamma);
        assert_eq!(current.eta, 0.0);
        for (c, w) in [(&current.a1, &window.a1), (&current.a2, &window.a2)] {
            assert!(c.iter().zip(w.iter()).all(|(c, w)| c >= w) && c != w);
        }
        assert!(current.l0.iter().zip(&window.l0).all(|(c, w)| c > w));
        assert!(current.feasible && window.feasible, "{:?} {:?}", current.reasons, window.reasons);
        assert!(current.e_bound < window.e_bound, "{} vs {}", current.e_bound, window.e_bound);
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
    fn a_quiet_assembly_is_the_explained_one_without_the_text() {
        // The family has feasible and failing cases (tube, torque, decrease, level), some with
        // a midpoint Q̃ that is not positive definite, where the quiet γ is not verified.
        let (mut failing, mut not_pd) = (0, 0);
        for k in 0..48 {
            let (q, pb, h, g, w, s) = case(k);
            let loud = assemble(&q, &pb, h, &g, &w, &s);
            let quiet = assemble_quiet(&q, &pb, h, &g, &w, &s, None);
            assert_eq!(loud.reasons.len(), quiet.reasons.len(), "case {k}");
            assert!(loud.reasons.iter().all(|r| !r.is_empty()) && quiet.reasons.iter().all(|r| r.is_empty()));
            failing += usize::from(!loud.reasons.is_empty());
            let quiet = if loud.q_margin > 0.0 {
                quiet
            } else {
                // No decrease either way: the verified γ is not positive, the quiet one −∞.
                not_pd += 1;
                assert!(loud.gamma <= 0.0 && !loud.decreasing && !loud.feasible, "case {k}: {}", loud.gamma);
                assert!(quiet.gamma == f64::NEG_INFINITY && quiet.lambda == f64::NEG_INFINITY, "case {k}");
                TubeCertificate { gamma: loud.gamma, lambda: loud.lambda, ..quiet }
            };
            assert_eq!(
                TubeCertificate { reasons: vec![], ..loud },
                TubeCertificate { reasons: vec![], ..quiet },
                "case {k}"
            );
        }
        assert!(failing > 0, "no case with a reason");
        assert!(not_pd > 0 && not_pd < 48, "cases with Q̃ not positive definite: {not_pd} of 48");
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
    fn gains_outside_the_law_void_the_certificate() {
        // The chains of bounds are rounded upward for k_a, μ > 0, k_c ≥ 0 (§1): other gains
        // void the certificate instead of making it claim something rounding reversed.
        let (q, pb) = (quantities(2, H), plant(2));
        let w = weights(&gains(2, 20.0, 0.0, 5.0));
        for g in [
            gains(2, 20.0, 0.0, -5.0),
            gains(2, -20.0, 0.0, 5.0),
            gains(2, 20.0, -1.0, 5.0),
            gains(2, f64::NAN, 0.0, 5.0),
        ] {
            let c = assemble(&q, &pb, H, &g, &w, &at_rest(2));
            assert!(!c.feasible && !c.decreasing, "{g:?}");
            assert!(c.reasons.iter().any(|r| r.contains("not those of the law")), "{:?}", c.reasons);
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
        // The §7 checks are made at that level: the reach reported is √(2c'/b) (rounded up).
        let reach = (2.0 * c.c_level * (1.0 + 1e-6) / c.weights.b[0]).sqrt();
        let reported = c.reasons.iter().find_map(|r| {
            let tail = r.split("reaches |e| = ").nth(1)?;
            tail.split(' ').next()?.parse::<f64>().ok()
        });
        assert!(reported.is_some_and(|x| (x - reach).abs() <= 1e-9 * reach), "{reach} {:?}", c.reasons);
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
        let above =
            pieces(&q, &pb, H, &g, &w.b, c.c_level * (1.0 + 1e-6), FfTreatment { absorb: false, current: false });
        for i in 0..2 {
            assert!(above.a_bar[i] < above.a_lim[i], "the law-based ā is the one that binds");
            assert!(c.a_bar[i] >= above.a_bar[i], "ā = {} below ā(c') = {}", c.a_bar[i], above.a_bar[i]);
            assert!(c.l0[i] >= above.l0[i]);
        }
    }

    #[test]
    fn the_acceleration_before_the_law_settles_below_a_bar_in_finitely_many_holds() {
        // The large nominal inertia of the test above, at a finite torque limit: ā is the
        // law-based bound (G ≠ 0), below ā_lim.
        let mut q = quantities(2, H);
        q.m0_bar = DMatrix::from_diagonal_element(2, 2, 5.0);
        let (pb, g) = (plant(2), gains(2, 20.0, 0.0, 5.0));
        let c = assemble(&q, &pb, H, &g, &weights(&g), &at_rest(2));
        assert!(c.accel_in_l0);
        assert!(c.accel_gain.iter().all(|&x| x >= 0.0) && c.accel_gain[(0, 0)] > 0.0, "{}", c.accel_gain);
        for i in 0..2 {
            assert!(c.a_bar[i] < c.a_lim[i], "{:?} {:?}", c.a_bar, c.a_lim);
            // ā is the Neumann bound with its slack: a super-solution of (4.5).
            let t = c.accel_rhs[i] + (0..2).map(|k| c.accel_gain[(i, k)] * c.a_bar[k]).sum::<f64>();
            assert!(t < c.a_bar[i], "{t} {:?}", c.a_bar);
        }
        // Within ā before the law acts: nothing to settle.
        assert_eq!(c.accel_settling_holds(&[0.0, 0.0]), Some(0));
        assert_eq!(c.accel_settling_holds(&c.a_bar), Some(0));
        // Above it: the round-to-nearest iterates a_{j+1} = min(ā_lim, rhs + G a_j) from
        // max(a_pre, ā_lim) reach ā after the number of holds returned (the rounded-up ones may
        // take one more), and not one hold sooner.
        let nearest = |a_pre: &[f64]| {
            let mut a: Vec<f64> = a_pre.iter().zip(&c.a_lim).map(|(x, y)| x.max(*y)).collect();
            (1..).find(|_| {
                a = (0..2)
                    .map(|i| {
                        (c.accel_rhs[i] + (0..2).map(|k| c.accel_gain[(i, k)] * a[k]).sum::<f64>()).min(c.a_lim[i])
                    })
                    .collect();
                a.iter().zip(&c.a_bar).all(|(x, y)| x <= y)
            })
        };
        let mut last = 0;
        for scale in [2.0, 10.0, 1e3, 1e6] {
            let a_pre: Vec<f64> = c.a_lim.iter().map(|a| a * scale).collect();
            let j = c.accel_settling_holds(&a_pre).expect("settles");
            let e = nearest(&a_pre).unwrap();
            assert!(j >= 1 && (j == e || j == e + 1), "{scale}: {j} holds, round-to-nearest {e}");
            assert!(j >= last, "more acceleration before the law never settles sooner");
            last = j;
        }
        assert!(last > 1, "a large start takes several holds: {last}");
        // Where ā is the torque-limit bound itself (the series refused, or ā_lim the smaller),
        // the law's torque gives |ë| ≤ ā_lim one hold after it acts everywhere: within ā before
        // the law, nothing to settle; above it, one hold.
        let capped = TubeCertificate { a_bar: c.a_lim.clone(), ..c.clone() };
        assert_eq!(capped.accel_settling_holds(&c.a_lim), Some(0));
        assert_eq!(capped.accel_settling_holds(&[c.a_lim[0] * 3.0, c.a_lim[1]]), Some(1));
        // An unbounded acceleration before the law (no finite plant limit) never settles.
        assert_eq!(c.accel_settling_holds(&[f64::INFINITY, 0.0]), None);
        assert_eq!(c.accel_settling_holds(&[1.0]), None, "wrong size");
        // A certificate whose ℓ0 does not use ā (the held feedforward absorbed, window form)
        // needs no settling, whatever came before.
        let w = Weights { ff_absorb: Some((1.0, 1.0)), ff_current: false, ..weights(&g) };
        let absorbed = assemble(&q, &pb, H, &g, &w, &at_rest(2));
        assert!(!absorbed.accel_in_l0);
        assert_eq!(absorbed.accel_settling_holds(&[1e9, 1e9]), Some(0));
        // At the current state (4.8) H_a ā joins ℓ0 even when absorbed.
        let current = assemble(&q, &pb, H, &g, &Weights { ff_current: true, ..w }, &at_rest(2));
        assert!(current.accel_in_l0);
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
        let pc = pieces(&q, &pb, H, &g, &w.b, 1e-3, FfTreatment { absorb: true, current: false });
        let pc0 = pieces(&q, &pb, H, &g, &w.b, 1e-3, FfTreatment { absorb: false, current: false });
        assert!(pc.l0[0] < pc0.l0[0] && pc.g_l[0] > pc0.g_l[0]);
        let hd = hold(&q, &pb, H, &g, &w);
        let mut w0 = w.clone();
        w0.ff_absorb = None;
        assert!(hd.psi > hold(&q, &pb, H, &g, &w0).psi && hd.d_f[0] > 0.0);
        let new = assemble(&q, &pb, H, &g, &w, &at_rest(1));
        assert!(new.l0[0] < old.l0[0], "{} vs {}", new.l0[0], old.l0[0]);
    }

    /// (4.8) on closed-form signals: one joint with `M0(t) = 2 + ½ sin 3t`, `C0(t) = 0.7 cos 2t`
    /// along the trajectory and an error `e(t) = a sin(ωt + 0.3)` (so `|ë| ≤ aω² =: ā`); at
    /// every sample time `t_k` and every `t ∈ [t_k, t_k + h]`, the state-dependent part of the
    /// held feedforward's error, `−[M0(t_k)Λė_k − M0(t)Λė(t)] − [C0(t_k)Λe_k − C0(t)Λe(t)]`
    /// (absorbed: less `M0(t)Λz`, `z = e_s(t) − e_s,k`), lies within the current-state bound
    /// `F_ė|ė(t)| + F_e|e(t)| + H_a ā` (not absorbed: plus `M̄0Λhā`), which comes within 2× of it
    /// somewhere (measured: 0.998 and 0.872 of it).
    #[test]
    fn the_held_feedforward_at_the_current_state_bounds_its_error() {
        let (h, mu, a, w) = (1.2e-3, 5.0, 0.05, 40.0);
        let m0 = |t: f64| 2.0 + 0.5 * (3.0 * t).sin();
        let c0 = |t: f64| 0.7 * (2.0 * t).cos();
        let e = |t: f64| a * (w * t + 0.3).sin();
        let ed = |t: f64| a * w * (w * t + 0.3).cos();
        let a_bar = a * w * w;
        let mut q = quantities(1, h);
        // Suprema and oscillations over windows of h (|d/dt M0| ≤ 1.5, |d/dt C0| ≤ 1.4).
        q.m0_bar = DMatrix::from_element(1, 1, 2.5);
        q.c0_bar = DMatrix::from_element(1, 1, 0.7);
        q.omega_m = DMatrix::from_element(1, 1, 1.5 * h);
        q.omega_c = DMatrix::from_element(1, 1, 1.4 * h);
        for absorb in [false, true] {
            let hc = held_ff_at_current_state(&q, &[mu], h, absorb);
            let mut worst = 0.0f64;
            for k in 0..4000 {
                let tk = k as f64 * 0.37e-3;
                for frac in [0.0, 0.2, 0.5, 0.8, 1.0] {
                    let t = tk + frac * h;
                    let mut s =
                        -(m0(tk) * mu * ed(tk) - m0(t) * mu * ed(t)) - (c0(tk) * mu * e(tk) - c0(t) * mu * e(t));
                    if absorb {
                        s -= m0(t) * mu * ((ed(t) + mu * e(t)) - (ed(tk) + mu * e(tk)));
                    }
                    let held = if absorb { 0.0 } else { 2.5 * mu * h * a_bar };
                    let bound =
                        held + hc.f_edot[(0, 0)] * ed(t).abs() + hc.f_e[(0, 0)] * e(t).abs() + hc.h_a[(0, 0)] * a_bar;
                    assert!(s.abs() <= bound * (1.0 + 1e-9), "absorb {absorb}, t_k {tk}, t {t}: |{s}| > {bound}");
                    worst = worst.max(s.abs() / bound);
                }
            }
            println!("absorb {absorb}: worst |ε|/bound = {worst:.3}");
            assert!(worst > 0.5, "absorb {absorb}: the bound is {:.1}× the largest error", 1.0 / worst);
        }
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
            ff_current: false,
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
        let pc = pieces(&q, &pb, H, &g, &w.b, 1e-3, FfTreatment { absorb: false, current: false });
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

    // ---- Floating point: the claims hold in exact arithmetic ----------------------------------

    use rmc_enclosure::interval::{two_prod, two_sum};

    /// The sign of the exact sum of the floats: Shewchuk's grow-expansion keeps the partial sums
    /// as a non-overlapping expansion (increasing magnitudes), whose last non-zero component
    /// has the sign of the sum.
    fn exact_sign(terms: &[f64]) -> std::cmp::Ordering {
        let mut e: Vec<f64> = Vec::new();
        for &t in terms {
            let mut q = t;
            let mut h = Vec::with_capacity(e.len() + 1);
            for &x in &e {
                let (s, err) = two_sum(q, x);
                if err != 0.0 {
                    h.push(err);
                }
                q = s;
            }
            h.push(q);
            e = h;
        }
        e.iter().rev().find(|x| **x != 0.0).map_or(std::cmp::Ordering::Equal, |x| x.total_cmp(&0.0))
    }

    /// The exact products of every pair of terms (`Σa · Σb` as a list of floats).
    fn exact_product(a: &[f64], b: &[f64]) -> Vec<f64> {
        a.iter().flat_map(|x| b.iter().flat_map(move |y| <[f64; 2]>::from(two_prod(*x, *y)))).collect()
    }

    /// Whether the symmetric 2×2 matrix with entries given as exact sums of floats is positive
    /// semi-definite, decided exactly (both diagonal entries and the determinant non-negative).
    fn exactly_psd(a11: &[f64], a12: &[f64], a22: &[f64]) -> bool {
        use std::cmp::Ordering::Less;
        let mut det = exact_product(a11, a22);
        det.extend(exact_product(a12, a12).iter().map(|x| -x));
        exact_sign(a11) != Less && exact_sign(a22) != Less && exact_sign(&det) != Less
    }

    #[test]
    fn the_directed_roundings_bound_the_exact_results() {
        use std::cmp::Ordering::{Greater, Less};
        let mut r = Lcg(77);
        let float = |r: &mut Lcg| r.range(-1.0, 1.0) * 2f64.powi(r.range(-150.0, 150.0) as i32);
        for _ in 0..20_000 {
            let (a, b) = (float(&mut r), float(&mut r));
            let up = add_up(a, b);
            assert!(exact_sign(&[up, -a, -b]) != Less && up <= (a + b).next_up(), "{a} + {b}");
            assert!(exact_sign(&[sub_up(a, b), -a, b]) != Less, "{a} − {b}");
            assert!(exact_sign(&[sub_down(a, b), -a, b]) != Greater, "{a} − {b}");
            let (p, e) = two_prod(a, b);
            assert!(exact_sign(&[mul_up(a, b), -p, -e]) != Less, "{a} · {b}");
            // q ≥ a/b ⟺ q b ≥ a for b > 0, q b ≤ a for b < 0.
            let q = div_up(a, b);
            let (p, e) = two_prod(q, b);
            let s = exact_sign(&[p, e, -a]);
            assert!(if b > 0.0 { s != Less } else { s != Greater }, "{a} / {b}");
            let sq = sqrt_up(a.abs());
            let (p, e) = two_prod(sq, sq);
            assert!(exact_sign(&[p, e, -a.abs()]) != Less, "√{a}");
            let d = abs_diff_up(a, b);
            assert!(exact_sign(&[d, -a, b]) != Less && exact_sign(&[d, a, -b]) != Less, "|{a} − {b}|");
            assert!(exact_sign(&[half_up(a.abs()), half_up(a.abs()), -a.abs()]) != Less);
        }
        // Exact operations stay exact; a zero factor gives zero.
        assert_eq!((add_up(0.25, 0.75), sub_down(1.0, 0.5), div_up(1.0, 0.25), half_up(3.0)), (1.0, 0.5, 4.0, 1.5));
        assert_eq!(mul_up(0.0, f64::INFINITY), 0.0);
        assert_eq!(half_up(f64::from_bits(3)), f64::from_bits(2));
        // The forward-error bounds of a round-to-nearest sum of products of non-negative floats
        // (two or three factors a term), across magnitudes down to the underflow guard.
        let mut checked = 0;
        for case in 0..4000 {
            let m = 1 + case % 15;
            let mag = |r: &mut Lcg| r.range(0.0, 1.0) * 2f64.powi(r.range(-300.0, 300.0) as i32);
            let a: Vec<f64> = (0..m).map(|_| mag(&mut r)).collect();
            let b: Vec<f64> = (0..m).map(|_| mag(&mut r)).collect();
            let c: Vec<f64> = (0..m).map(|_| if case % 2 == 0 { 1.0 } else { r.range(0.0, 4.0) }).collect();
            let s = (0..m).fold(0.0, |s, k| s + a[k] * (b[k] * c[k]));
            let Some((lo, hi)) = nonneg_bounds(s, if case % 2 == 0 { m } else { m + 1 }) else {
                continue;
            };
            let exact: Vec<f64> =
                (0..m).flat_map(|k| exact_product(&[a[k]], &<[f64; 2]>::from(two_prod(b[k], c[k])))).collect();
            let minus = |v: f64| exact.iter().map(|t| -t).chain([v]).collect::<Vec<f64>>();
            // (Products below 2⁻¹⁰²² make two_prod inexact: those terms are far below s here.)
            if (0..m).all(|k| a[k] * b[k] * c[k] == 0.0 || a[k] * b[k] * c[k] > 1e-290) {
                assert!(exact_sign(&minus(lo)) != Greater && exact_sign(&minus(hi)) != Less, "case {case}");
                checked += 1;
            }
        }
        assert!(checked > 3000, "{checked}");
        assert!(nonneg_bounds(0.0, 3).is_none() && nonneg_bounds(1e-280, 3).is_none());
        // The matrix products: every entry at least the exact Σ_k a_ik b_kj.
        for _ in 0..200 {
            let a = DMatrix::from_fn(3, 3, |_, _| r.range(0.0, 10.0));
            let b = DMatrix::from_fn(3, 2, |_, _| r.range(0.0, 10.0));
            let ab = mm_up(&a, &b);
            let x = DVector::from_fn(3, |_, _| r.range(0.0, 10.0));
            let ax = mv_up(&a, &x);
            for i in 0..3 {
                let mut terms: Vec<f64> = (0..3).flat_map(|k| <[f64; 2]>::from(two_prod(a[(i, k)], x[k]))).collect();
                terms.iter_mut().for_each(|t| *t = -*t);
                terms.push(ax[i]);
                assert!(exact_sign(&terms) != Less);
                for j in 0..2 {
                    let mut terms: Vec<f64> =
                        (0..3).flat_map(|k| <[f64; 2]>::from(two_prod(a[(i, k)], b[(k, j)]))).map(|t| -t).collect();
                    terms.push(ab[(i, j)]);
                    assert!(exact_sign(&terms) != Less);
                }
            }
        }
    }

    /// `Q − γP` for a 2×2 pencil, entries as exact sums.
    fn shifted(q: &DMatrix<f64>, p: &DMatrix<f64>, g: f64, i: usize, j: usize) -> Vec<f64> {
        let (x, xe) = two_prod(g, p[(i, j)]);
        vec![q[(i, j)], -x, -xe]
    }

    #[test]
    fn the_verified_gamma_and_theta_bracket_the_exact_eigenvalues() {
        let mut r = Lcg(31);
        let int = |r: &mut Lcg, a: f64, b: f64| r.range(a, b).round();
        for case in 0..400 {
            let q11 = int(&mut r, -20.0, 40.0);
            let q22 = int(&mut r, -20.0, 40.0);
            let q12 = int(&mut r, -20.0, 20.0);
            let q = DMatrix::from_row_slice(2, 2, &[q11, q12, q12, q22]);
            let p = if case % 4 == 3 {
                // Ill-conditioned: λ_min(P) = 2⁻²⁰ of the other.
                let c = 1.0 - 2f64.powi(-20);
                DMatrix::from_row_slice(2, 2, &[1.0, c, c, 1.0])
            } else {
                let (a, d) = (int(&mut r, 1.0, 10.0), int(&mut r, 1.0, 10.0));
                let o = (r.range(-0.9, 0.9) * (a * d).sqrt() * 4.0).round() / 4.0;
                DMatrix::from_row_slice(2, 2, &[a, o, o, d])
            };
            let est = min_generalized_eigenvalue(&q, &p).expect("P ≻ 0");
            let (lambda, scale) = est;
            let ev = p.clone().symmetric_eigenvalues();
            let cond = ev.max() / ev.min();
            let qi = q.map(Interval::point);
            let g = verified_gamma(&qi, &p, Some(est));
            let at =
                |g: f64| exactly_psd(&shifted(&q, &p, g, 0, 0), &shifted(&q, &p, g, 0, 1), &shifted(&q, &p, g, 1, 1));
            // Q − γP ⪰ 0 exactly, and γ within 10⁻¹² cond(P) of the pencil's scale of λ_min: above
            // it, Q − (γ + δ)P is not (the ill-conditioned P, cond ≈ 2·10⁶, costs ≈ 4·10⁻⁹ of it).
            assert!(at(g), "case {case}: Q − γP is not ⪰ 0 at γ = {g} (≈ {lambda})");
            assert!(!at(g + 1e-12 * cond * scale.max(1.0)), "case {case}: γ = {g} is far below λ_min ≈ {lambda}");
            // Without an estimate, the eigenvalue bounds: cruder, still below λ_min.
            let crude = verified_gamma(&qi, &p, None);
            assert!(at(crude) && crude <= g + 1e-12 * scale, "case {case}: {crude} vs {g}");
        }
        // θ ≥ λmax(K̄^½𝒩̄K̄^½) ⟺ θK̄ − K̄𝒩̄K̄ ⪰ 0 (a congruence), decided exactly; tight within 10⁻¹¹.
        for case in 0..200 {
            let mut q = quantities(2, H);
            let (n11, n22, n12) =
                (int(&mut r, 1.0, 40.0) / 4.0, int(&mut r, 1.0, 40.0) / 4.0, int(&mut r, 0.0, 20.0) / 4.0);
            q.m_inv_psd = DMatrix::from_row_slice(2, 2, &[n11, n12, n12, n22]);
            let g = DiagGains {
                k_a: vec![int(&mut r, 1.0, 60.0), int(&mut r, 1.0, 60.0)],
                k_c: vec![0.0; 2],
                mu: vec![5.0; 2],
            };
            let hd = hold(&q, &plant(2), H, &g, &weights(&g));
            let k = &g.k_a;
            let entry = |t: f64, i: usize, j: usize| {
                let (x, xe) = if i == j { two_prod(t, k[i]) } else { (0.0, 0.0) };
                vec![x, xe, -(k[i] * q.m_inv_psd[(i, j)] * k[j])]
            };
            let psd = |t: f64| exactly_psd(&entry(t, 0, 0), &entry(t, 0, 1), &entry(t, 1, 1));
            assert!(psd(hd.theta), "case {case}: θ = {} below λmax", hd.theta);
            assert!(!psd(hd.theta * (1.0 - 1e-11)), "case {case}: θ = {} not tight", hd.theta);
            assert!(hd.kappa >= H * hd.theta);
        }
    }

    #[test]
    fn round_to_nearest_puts_a_start_inside_the_level_that_exact_arithmetic_puts_outside() {
        // The old assembly summed V̄0 = ½ e_s² m̂ + ½ b e² in round-to-nearest and started the
        // level at that float: when the start dominates (V̄0 > V_f), the level was V̄0 rounded,
        // below the exact V̄0 about half the time — the certificate claimed max(V̄0, V_f) ≤ c
        // (consistent), which exact arithmetic refutes. Now V̄0 is rounded up.
        let (q, pb, g) = (quantities(1, H), plant(1), gains(1, 20.0, 0.0, 5.0));
        let w = weights(&g);
        let b = w.b[0];
        let mut r = Lcg(5);
        let mut found = 0;
        for _ in 0..200 {
            let (e, es) = (0.01 * r.range(1.0, 1.1), 0.05 * r.range(1.0, 1.1));
            // The old start_value for one joint (M̂ = M̄ = 1): ½ (e_s·1)·e_s + ½ (b e) e.
            let old = 0.5 * (es * 1.0 * es) + 0.5 * (b * e * e);
            // The exact V̄0, as a sum of floats.
            let (p1, e1) = two_prod(es, es);
            let (p2, e2) = two_prod(b, e);
            let mut exact: Vec<f64> =
                [p1, e1].into_iter().chain(exact_product(&[p2, e2], &[e])).map(|x| 0.5 * x).collect();
            let minus = |v: f64, t: &Vec<f64>| t.iter().cloned().chain([-v]).collect::<Vec<f64>>();
            if exact_sign(&minus(old, &exact)) != std::cmp::Ordering::Greater {
                continue;
            }
            found += 1;
            let c = assemble(&q, &pb, H, &g, &w, &Start { e: vec![e], es: vec![es] });
            assert!(c.feasible && c.consistent, "{:?}", c.reasons);
            assert!(c.envelope.v_f < old, "the start dominates: the old level was V̄0 rounded to nearest, {old}");
            // The level and the envelope's V̄0 bound the exact V̄0.
            exact.iter_mut().for_each(|x| *x = -*x);
            for v in [c.c_level, c.envelope.v0] {
                let mut t = exact.clone();
                t.push(v);
                assert!(exact_sign(&t) != std::cmp::Ordering::Less, "{v} below the exact V̄0 (old {old})");
            }
        }
        assert!(found > 20, "round-to-nearest rounded V̄0 down in {found} of 200 starts");
    }

    #[test]
    fn round_to_nearest_claims_a_tube_that_exact_arithmetic_refutes() {
        // The old tube check: √(c(1 + 10⁻⁶)) · √(2/b) ≤ r_i in round-to-nearest. With b = 128
        // (ê = 1/8 exactly) and a tube radius equal to that float, the old check passes whenever
        // the square root was rounded down, while the exact reach √(2c'/b) exceeds the radius.
        // Without the robust term and the Coriolis matrices the radius enters nothing else, so
        // the level does not move with it.
        let (mut q, pb, g) = (quantities(1, H), plant(1), gains(1, 20.0, 0.0, 5.0));
        let w = Weights { b: vec![128.0], ..weights(&g) };
        let mut r = Lcg(9);
        let mut refuted = 0;
        for _ in 0..100 {
            q.r = vec![0.2];
            let start = Start { e: vec![0.01 * r.range(1.0, 1.5)], es: vec![0.05 * r.range(1.0, 1.5)] };
            let wide = assemble(&q, &pb, H, &g, &w, &start);
            assert!(wide.feasible, "{:?}", wide.reasons);
            let c_p = wide.c_level * (1.0 + 1e-6);
            let old_reach = c_p.sqrt() * (2.0 / 128.0f64).sqrt();
            let (p, e) = two_prod(c_p.sqrt(), c_p.sqrt());
            if exact_sign(&[p, e, -c_p]) != std::cmp::Ordering::Less {
                continue; // √c' rounded up: the old check was right
            }
            q.r = vec![old_reach];
            let tight = assemble(&q, &pb, H, &g, &w, &start);
            assert_eq!(tight.c_level, wide.c_level);
            // Old: reach ≤ r holds in floating point; exact: (8r)² < c', so √(2c'/b) > r.
            assert!(old_reach <= q.r[0]);
            assert!(!tight.tube_ok && !tight.feasible, "the tube claim exact arithmetic refutes");
            assert!(tight.reasons.iter().any(|x| x.contains("outside the tube")), "{:?}", tight.reasons);
            refuted += 1;
        }
        assert!(refuted > 10, "{refuted}");
    }

    #[test]
    fn the_envelope_evaluations_round_up() {
        use std::cmp::Ordering::Less;
        let (q, pb, g) = (quantities(2, H), plant(2), gains(2, 20.0, 40.0, 5.0));
        let c = assemble(&q, &pb, H, &g, &weights(&g), &at_rest(2));
        let mut env = c.envelope;
        let mut r = Lcg(3);
        for _ in 0..2000 {
            let e = [r.range(0.0, 0.02), r.range(0.0, 0.02)];
            let es = [r.range(0.0, 0.1), r.range(0.0, 0.1)];
            let rate = [r.range(0.0, 50.0), r.range(0.0, 50.0)];
            // ½ Σ m̂_i e_s,i² + ½ Σ b_i e_i² + w_coef Σ K̄_i rate_i², exactly, against the float.
            let mut terms = Vec::new();
            for i in 0..2 {
                terms.extend(exact_product(&<[f64; 2]>::from(two_prod(env.m_hat_diag[i], es[i])), &[es[i]]));
                terms.extend(exact_product(&<[f64; 2]>::from(two_prod(env.b[i], e[i])), &[e[i]]));
            }
            terms.iter_mut().for_each(|x| *x *= -0.5);
            let mut v = terms.clone();
            v.push(env.v0_of(&e, &es));
            assert!(exact_sign(&v) != Less);
            for i in 0..2 {
                let kr = exact_product(&<[f64; 2]>::from(two_prod(env.k_bar[i], rate[i])), &[rate[i]]);
                terms.extend(exact_product(&kr, &[-env.w_coef]));
            }
            env.rebase(&e, &es, &rate);
            terms.push(env.v0);
            assert!(exact_sign(&terms) != Less);
            assert_eq!(env.covered, env.v0 <= env.c_level);
            // E(t) and the envelope at least their round-to-nearest values, within a few ulps.
            let t = r.range(0.0, 5.0);
            let rn = env.v_f + (env.v0.max(env.v_f) - env.v_f) * (-env.alpha * t).exp();
            assert!(env.v_bound(t) >= rn && env.v_bound(t) <= rn * (1.0 + 1e-14));
            let rn_env = (2.0 * env.v_bound(t) / env.b_min).sqrt();
            assert!(env.envelope(t) >= rn_env && env.envelope(t) <= rn_env * (1.0 + 1e-15));
        }
    }

    /// The outputs of [`case`] `k` from the round-to-nearest assembly this file had before it
    /// was made rigorous (commit 444a237, [`print_the_family`]), its relative margins removed
    /// (`γ` without `10⁻⁹` of the pencil's scale, `θ` without its `1 + 10⁻⁹`, the Neumann sum
    /// without its `10⁻¹²`): the floating-point values of the same formulas.
    #[rustfmt::skip]
    const ROUND_TO_NEAREST: [(u32, [f64; 14]); FAMILY as usize] = [
    (63, [3.8852057148830683e0, 3.8318202416755424e-7, 2.1125251165955024e-3, 3.885205331701044e0, 3.8852053263242023e0, 5.437357712267012e-4, 0e0, 5.437426588523923e-4, 3.297683342065157e-3, 3.2976833420651566e-2, 2.0000000000000004e-2, 7.54130954191823e-10, 5.910534501498071e0, 1.0500042009376085e0]),
    (63, [3.57553668743922e0, 3.832412593808238e-7, 2.8373097968337796e-3, 3.5755363041979606e0, 3.5755362992496784e0, 7.93534048190722e-4, 1.25e-2, 1.25e-2, 3.983802324891941e-3, 3.983802324891941e-2, 2.3200320008000003e-2, 7.543164441146504e-10, 9.85892035095026e0, 5.068647523108747e0]),
    (38, [1.4708044691305164e0, 3.0666910633638975e-4, 4.215359977602843e0, 1.47049780002418e0, 1.470497347265848e0, 2.866621950202946e0, 7.059994754289163e-2, 2.8668165006029e0, 2.143025695735038e-1, 4.266312535977577e0, 5.95728625999698e-2, 8.487947236096349e-10, 1.7980389708143593e2, 4.5685025274510616e2]),
    (63, [8.593088773826713e-1, 1.6682746255227455e-6, 2.4905866021889422e-1, 8.593072091080457e-1, 8.593072053791526e-1, 2.8983657813033614e-1, 1.174037887576129e-2, 2.8983937726033043e-1, 3.957831383206461e-2, 9.673153598578222e-1, 1.5920567103127328e-1, 9.782951826258528e-9, 5.902672039280102e1, 8.808955962858566e1]),
    (56, [-1.5326802049235895e0, 3.295442841668253e-2, 3.856927709935706e-2, -1.565634633340272e0, 0e0, f64::INFINITY, 5.502429604274378e-3, 5.502429604274378e-3, f64::INFINITY, f64::INFINITY, 7.547265186368247e-2, 1.811597126242226e-8, 1.031885261879287e1, 6.652421311174562e0]),
    (56, [-2.678303827247652e1, 1.1236050976209302e0, 6.615965994331358e-2, -2.7906643370097452e1, 0e0, f64::INFINITY, 1.0934088718649988e-2, 1.0934088718649988e-2, f64::INFINITY, f64::INFINITY, 1.5955665907931496e-1, 1.8913199559266387e-8, 1.8025474485815685e1, 4.568728877741922e1]),
    (63, [4.875577112692023e0, 4.211012285657622e-5, 9.062824825309974e-3, 4.875535002569166e0, 4.875534791882951e0, 1.8588370718501323e-3, 2.4134706268592328e-2, 2.4134706268592328e-2, 4.961799675337342e-3, 7.682642035786691e-2, 3.334406431873695e-2, 1.4209586753946636e-9, 9.983306313054076e0, 1.3004996458584825e1]),
    (63, [1.4902371663133107e0, 1.32848789525494e-4, 1.2490818682312463e-1, 1.4901043175237851e0, 1.4901041179275902e0, 8.382514026733681e-2, 9.260003852688261e-3, 8.38267012014244e-2, 5.684975709614937e-2, 5.824073891931711e-1, 1.341167286274854e-2, 1.2763176538740351e-9, 1.8781975655104958e1, 1.862906961485278e1]),
    (63, [1.2024741907955092e0, 4.390704152876644e-3, 4.353258414275509e-2, 1.1980834866426326e0, 1.1980782218850818e0, 3.633534380645649e-2, 0e0, 3.633673655378623e-2, 2.738092585810874e-2, 4.5443990586758154e-1, 6.8994444005428e-2, 2.08558316543333e-9, 2.6773038519458346e1, 5.137727009930013e1]),
    (63, [3.3926412952291667e0, 1.232527578843803e-3, 4.4167283195960125e-2, 3.391408767650323e0, 3.3914003758536535e0, 1.302331728988956e-2, 5.623959951776547e-3, 1.3024580268374265e-2, 2.8656315619190794e-2, 1.697902166778985e-1, 3.673742384145633e-2, 1.3757631449142664e-8, 6.835210682741142e0, 4.920213236683568e0]),
    (56, [-4.844545315118764e0, 6.093467244354286e-5, 1.1921885277049881e-2, -4.844606249791208e0, 0e0, f64::INFINITY, 0e0, 1e-12, f64::INFINITY, f64::INFINITY, 1.352535212352074e-1, 1.0271180687067803e-8, 9.552758482317332e0, 9.358262501640331e-1]),
    (56, [-4.793948676239294e0, 4.9194470374228455e-1, 1.1079659786466074e-1, -5.285893379981578e0, 0e0, f64::INFINITY, 0e0, 1e-12, f64::INFINITY, f64::INFINITY, 1.096227975260092e-1, 1.3281435843385463e-8, 8.535702780454676e0, 2.2095222144353883e0]),
    (63, [1.7748408788673227e0, 3.648036368374881e-5, 2.325725147006006e-3, 1.774804398503639e0, 1.7748043319258378e0, 1.3104121411269263e-3, 0e0, 1.3105426731313847e-3, 4.5151546086866536e-3, 5.484925392676444e-2, 4.620247810115282e-2, 2.4361955833711234e-9, 5.96283199188909e0, 3.008778430900302e0]),
    (56, [-4.436490668995976e0, 5.523304291559743e-3, 5.586044538191038e-3, -4.442013973287536e0, 0e0, f64::INFINITY, 0e0, 1e-12, f64::INFINITY, f64::INFINITY, 8.40599615706596e-2, 1.6976889684245217e-9, 7.527974300016473e0, 8.891688374071253e-1]),
    (56, [-6.0724359233681815e0, 1.5348180068471183e-2, 2.896987728134285e-2, -6.087784103436653e0, 0e0, f64::INFINITY, 0e0, 1e-12, f64::INFINITY, f64::INFINITY, 3.457895650249779e-2, 9.762818904436995e-10, 7.213500520741359e0, 9.416833268984391e-1]),
    (63, [1.29099471036306e0, 5.379629748496584e-5, 4.4556647877486505e-2, 1.290940914065575e0, 1.290940773699506e0, 3.4514866011429716e-2, 1.4505566410084765e-3, 3.451830617536581e-2, 8.215485590292519e-2, 2.3762434750070316e-1, 1.1824720310757778e-2, 1.3846015879399784e-8, 5.967001613462023e0, 2.462240399233192e0]),
    (63, [2.264623958256858e0, 3.088843566521582e-2, 1.3440595022440693e-2, 2.233735522591642e0, 2.2335972270479716e0, 6.017465837725733e-3, 1.2321794459826577e-2, 1.2321794459826577e-2, 1.0289255399272994e-2, 1.6476623999051912e-1, 1.0069730475361799e-1, 1.7042397521908286e-8, 1.3082276839166466e1, 1.9282437472562606e1]),
    (56, [-3.6852979478610797e0, 6.75555392529781e-2, 8.686030409121417e-2, -3.752853487114058e0, 0e0, f64::INFINITY, 0e0, 1e-12, f64::INFINITY, f64::INFINITY, 6.937957449349082e-2, 1.2738645909210114e-8, 8.904636755984846e0, 1.4576630641735198e0]),
    (63, [2.2735396644485513e0, 9.396064023686166e-6, 8.424267910632702e-3, 2.2735302683845275e0, 2.2735302447244594e0, 3.705368741742608e-3, 5.874816084748914e-3, 5.874816084748914e-3, 8.089936013839135e-3, 8.071706007270371e-2, 4.236519908367648e-2, 1.5532168731868496e-9, 9.462020759348766e0, 4.9029274422234534e0]),
    (63, [6.244065969601754e0, 1.1122306901939865e-2, 1.5567822449278037e-2, 6.232943662699815e0, 6.232874116034891e0, 2.497695628676334e-3, 0e0, 2.497913409898872e-3, 9.068122243094497e-3, 1.195528791511747e-1, 4.0289118060863945e-2, 1.1568732702519088e-9, 7.252851244197577e0, 1.087324161960859e1]),
    (56, [-2.5293124313392155e0, 2.562047030511245e-2, 1.705537031033299e-2, -2.554932901644328e0, 0e0, f64::INFINITY, 5.737471529402771e-2, 5.737471529402771e-2, f64::INFINITY, f64::INFINITY, 7.28931409387185e-2, 2.390751481832786e-9, 3.44425752690982e1, 7.220318279424525e1]),
    (63, [8.501050842987691e0, 2.1835041099526238e-5, 8.953783432671522e-3, 8.501029007946592e0, 8.501028625031054e0, 1.0532588253324496e-3, 9.327496065658228e-3, 9.327496065658228e-3, 3.1005067389411915e-3, 3.647347310895062e-2, 5.432218284837953e-2, 1.1518119921407325e-8, 1.2071325546652998e1, 4.884942361694345e0]),
    (56, [-1.937772874000507e-1, 1.0884746315648319e-4, 2.6617053456614765e-2, -1.938861348632072e-1, 0e0, f64::INFINITY, 0e0, 1e-12, f64::INFINITY, f64::INFINITY, 1.013764886230573e-1, 3.6955450919571287e-9, 4.118983795226278e0, 8.882348864089332e-1]),
    (56, [-2.6201204800735085e0, 9.41426670206377e-3, 4.187348335680499e-2, -2.629534746775572e0, 0e0, f64::INFINITY, 4.904770168425539e-2, 4.904770168425539e-2, f64::INFINITY, f64::INFINITY, 1.1624249405369638e-1, 1.4793041966424395e-8, 2.397319585757993e1, 6.334089884710793e1]),
    (63, [6.278077240345997e0, 3.8214029263176117e-7, 3.6958569611490097e-3, 6.278076858205704e0, 6.278076849520975e0, 5.886925321303053e-4, 5.3645138312501214e-2, 5.3645138312501214e-2, 2.011995518619693e-3, 2.8665625185443196e-2, 3.012420098371845e-2, 1.2246310411283687e-9, 2.0258053890872887e1, 1.2151562158332986e1]),
    (63, [1.8618911304369625e0, 8.590807876671929e-4, 8.742465222669554e-3, 1.8610320496492954e0, 1.861030447524154e0, 4.6976475992414534e-3, 0e0, 4.6980445274538785e-3, 1.4821528143372625e-2, 1.426223984785574e-1, 8.757292259006098e-2, 7.142488176771116e-10, 1.4486809438483222e1, 2.0037620816538915e1]),
    (63, [5.388426088562644e-1, 3.5695539581557722e-3, 2.4937785484600843e-2, 5.352730548981087e-1, 5.352711431721527e-1, 4.658907131043046e-2, 2.2456225975987874e-2, 4.6593727348291834e-2, 3.184578387354405e-2, 4.488053907579473e-1, 3.815727956428996e-2, 1.2300236083568833e-9, 1.7616090834255182e1, 4.183776800538167e1]),
    (63, [2.3839568420198365e0, 5.291534515477719e-5, 1.587910507294202e-1, 2.3839039266746815e0, 2.3839036713982145e0, 6.660967574981523e-2, 0e0, 6.661428305690778e-2, 6.1868547714789786e-2, 3.170012520770902e-1, 1.5299531315887722e-2, 7.131608775051177e-9, 1.674575342710801e1, 8.993645676019995e0]),
    (63, [9.881800013123059e-1, 2.4453520251725433e-5, 1.7587630441315602e-2, 9.881555477920542e-1, 9.881554984283509e-1, 1.779844412311714e-2, 1.3592243726343697e-2, 1.7799782301224053e-2, 4.035733946970459e-2, 2.300402992559748e-1, 5.6918956085787016e-2, 4.697416172918742e-9, 1.3839786601670014e1, 7.989270184513442e0]),
    (56, [-3.3397225264860144e0, 4.880728012491534e-2, 3.719394483898475e-2, -3.3885298066109297e0, 0e0, f64::INFINITY, 1.9540947739401807e-2, 1.9540947739401807e-2, f64::INFINITY, f64::INFINITY, 6.271835941743097e-2, 5.616931791846617e-9, 1.367421072864759e1, 2.0014260424839453e1]),
    (63, [4.952774425656437e-1, 1.3117825997549962e-3, 1.754004693499021e-3, 4.939656599658887e-1, 4.939650113371522e-1, 3.550868283154236e-3, 1.2045752454189055e-3, 3.5511642708088535e-3, 5.53633766427316e-3, 1.1711602416882932e-1, 5.708441092011501e-2, 8.886177615001898e-10, 9.917754829694463e0, 8.361312455169154e0]),
    (63, [2.3336247878077487e0, 2.5834689814217707e-5, 5.997076946047954e-2, 2.3335989531179346e0, 2.333598890426134e0, 2.5698833525566865e-2, 5.606459877864578e-2, 5.606459877864578e-2, 2.178433535404065e-2, 3.170630058026477e-1, 5.186152081198425e-2, 6.450097092641273e-10, 2.9287042908507424e1, 3.5207660744298686e1]),
    (63, [1.8166532189154452e0, 4.2829502693975043e-4, 7.113519864432234e-2, 1.8162249238885055e0, 1.816224143485683e0, 3.916653064454095e-2, 0e0, 3.9166751784175655e-2, 5.94449416270698e-2, 3.960117262076599e-1, 7.038901375639965e-2, 1.2125603776638387e-9, 2.277121502885076e1, 4.295043787034622e1]),
    (63, [3.5816437148960336e0, 5.292431625468101e-6, 6.624213780944782e-3, 3.5816384224644082e0, 3.581638380835509e0, 1.849492625990707e-3, 5.0430092457992275e-3, 5.0430092457992275e-3, 8.02942101902615e-3, 8.24596625933859e-2, 9.406516904536505e-2, 6.849328535767883e-9, 1.0348543421744179e1, 7.898249770982773e0]),
    (56, [-6.380531648972759e0, 1.913134291781882e-2, 1.1646075282988904e-2, -6.399662991890578e0, 0e0, f64::INFINITY, 0e0, 1e-12, f64::INFINITY, f64::INFINITY, 1.3901225909101078e-1, 1.507375392638318e-8, 3.4843023954548555e0, 1.0466162238839798e0]),
    (54, [1.741303369958781e0, 5.000203781079871e-5, 1.9341207171591923e-1, 1.7412533679209703e0, 1.7412531917437404e0, 1.110763629549008e-1, 1.0952223315184154e-2, 1.110786233250237e-1, 6.336423859405166e-2, 8.728785449112428e-1, 1.0821712488791613e-1, 7.398661933527509e-9, 2.7723996460944036e1, 7.986616584085519e1]),
    (63, [1.452012421286159e0, 2.219523505058514e-4, 3.507496014161277e-3, 1.4517904689356531e0, 1.4517901450216109e0, 2.4159800386312513e-3, 2.0215261123977184e-2, 2.0215261123977184e-2, 4.333517971455118e-3, 7.717025883532286e-2, 5.678769375371676e-2, 1.7544398002899813e-9, 1.8822379070859718e1, 1.4569006271265302e1]),
    (63, [2.9982936430946365e0, 3.2181894098266495e-2, 3.1049018825720164e-2, 2.96611174899637e0, 2.966016152316477e0, 1.0468256813241449e-2, 0e0, 1.0469085828348837e-2, 1.679937975521094e-2, 1.679612208943398e-1, 1.4451065842274352e-2, 2.057576883558708e-9, 1.2965990585360315e1, 7.2122219502561995e0]),
    (38, [7.734387472936205e-1, 1.5645554147140388e-4, 3.577430678540475e-1, 7.732822917521491e-1, 7.732821699477969e-1, 4.626294015293993e-1, 1.2422526052916157e-2, 4.626396489756764e-1, 1.9225488011875805e-1, 1.8067697990958862e0, 5.2163264512800976e-2, 5.242320927218896e-10, 5.5914264581385126e1, 1.232998245340028e2]),
    (63, [2.5673383690598723e0, 5.451478289203704e-4, 2.238832114508185e-2, 2.566793221230952e0, 2.566790412908094e0, 8.722301988547733e-3, 0e0, 8.723136274295093e-3, 2.0561154790144625e-2, 1.4839339609131422e-1, 3.2958164405725396e-2, 8.407986519038484e-9, 9.368654678261866e0, 3.818902714639761e0]),
    (63, [8.149024906099195e-1, 1.6288634971376057e-3, 3.242312020251446e-3, 8.132736271127818e-1, 8.132709747288419e-1, 3.986754867392354e-3, 4.4681367881752324e-2, 4.4681367881752324e-2, 1.884786745209701e-2, 1.3003093273342575e-1, 7.113835041609712e-2, 1.0237146958019465e-8, 2.1060547308087166e1, 1.7801029013113595e1]),
    (54, [1.6796381443658868e0, 4.0126618229441416e-4, 7.257220918069867e-1, 1.6792368781835922e0, 1.679235526597957e0, 4.3217409326227124e-1, 3.0605929366373717e-2, 4.3218132544880605e-1, 2.1097964416074252e-1, 1.4936386694880326e0, 6.469016291820898e-2, 1.1947217348436951e-8, 4.670305589691003e1, 7.767150454068644e1]),
    (63, [1.8412123362706816e0, 2.9410553225072398e-6, 2.0293297412346943e-2, 1.841209395215359e0, 1.8412093879540627e0, 1.102172166013307e-2, 0e0, 1.1022572891118403e-2, 2.64989686094311e-2, 1.388503078846793e-1, 9.56896807506171e-3, 1.063326405923525e-9, 9.447119987671275e0, 2.2623503934990263e0]),
    (63, [1.766566486089903e0, 3.5160592893181574e-5, 3.1837329590066e-2, 1.7665313254970099e0, 1.7665312615632982e0, 1.8022511263148615e-2, 1.6601723279105918e-2, 1.8022858626827676e-2, 1.8032656974848116e-2, 2.687542243074157e-1, 5.974970866450649e-2, 7.983492281977112e-10, 1.4140402415337562e1, 1.83948086149818e1]),
    (63, [2.319953443203938e0, 3.2079410896532215e-5, 3.752512092794151e-1, 2.3199213637930414e0, 2.319921286965019e0, 1.6175169865141295e-1, 0e0, 1.6175693960728768e-1, 8.289966694964805e-2, 1.0316004888277486e0, 6.252286549546478e-2, 1.109388509526823e-9, 3.898270084708989e1, 9.793983983617673e1]),
    (56, [-3.734401616613315e0, 2.648133345647764e-2, 1.8123657824149147e-1, -3.7608829500697927e0, 0e0, f64::INFINITY, 8.06380442753069e-3, 8.06380442753069e-3, f64::INFINITY, f64::INFINITY, 1.254668424168555e-2, 7.685384744737199e-9, 9.890472553792394e0, 4.498906492109504e0]),
    (63, [2.1269881563901722e0, 1.2336484070532094e-4, 3.47430514834406e-2, 2.1268647915494667e0, 2.126864263544382e0, 1.633534026792987e-2, 0e0, 1.6335515941734255e-2, 2.0423008856486527e-2, 2.839406229754015e-1, 9.489543603688126e-2, 8.364459590704072e-9, 1.3872178440538017e1, 1.9459913812744087e1]),
    (56, [-7.365918527664045e-2, 1.83108758687795e-5, 1.3866492364144345e-1, -7.367749615250922e-2, 0e0, f64::INFINITY, 0e0, 1e-12, f64::INFINITY, f64::INFINITY, 9.993304323585203e-2, 6.333995243417851e-9, 5.215099823721855e0, 2.347508819525418e0]),
    (63, [8.250471271285162e0, 5.348006238254566e-3, 4.149608651656942e-3, 8.245123265046908e0, 8.245078979785093e0, 5.032830683224689e-4, 0e0, 5.033333289168058e-4, 1.5500102768628112e-3, 3.151837246176798e-2, 4.83492348497346e-2, 1.4042412025986734e-9, 1.0023947041866007e1, 2.4010442358525066e0]),
    (56, [-1.6912601814345036e0, 1.0843126478261212e-2, 2.514058370947473e-2, -1.7021033079127648e0, 0e0, f64::INFINITY, 1.113777173756057e-2, 1.113777173756057e-2, f64::INFINITY, f64::INFINITY, 1.4809986592163447e-2, 1.4135638728699065e-9, 6.329599456019575e0, 8.986494293628327e0]),
    ];

    /// The same, with the old relative margins.
    #[rustfmt::skip]
    const WITH_MARGINS: [(u32, [f64; 14]); FAMILY as usize] = [
    (63, [3.8852056941152715e0, 3.831820241679173e-7, 2.1125251170212383e-3, 3.885205310933247e0, 3.8852053055564055e0, 5.4373577424274e-4, 0e0, 5.437426618680927e-4, 3.297683351211089e-3, 3.297683351211089e-2, 2.0000000020000006e-2, 7.541309541785623e-10, 5.910534504013363e0, 1.0500042035034336e0]),
    (63, [3.5755366677577554e0, 3.8324125938124593e-7, 2.8373097968471964e-3, 3.575536284516496e0, 3.575536279568214e0, 7.935340525624658e-4, 1.25e-2, 1.25e-2, 3.983802335865739e-3, 3.983802335865739e-2, 2.3200320031200324e-2, 7.543164441030382e-10, 9.85892035095026e0, 5.068647523113816e0]),
    (38, [1.4708044230110784e0, 3.066691063377315e-4, 4.215359988941618e0, 1.4704977539047406e0, 1.4704973011464226e0, 2.8666220478200795e0, 7.059994754289163e-2, 2.866816598371479e0, 2.143025732223286e-1, 4.266312608617988e0, 5.9572862659542675e-2, 8.487947235956979e-10, 1.7980390004042093e2, 4.5685025343415094e2]),
    (63, [8.593088124250792e-1, 1.6682746258143834e-6, 2.490587162679125e-1, 8.593071441504534e-1, 8.593071404215605e-1, 2.898366652657746e-1, 1.174037887576129e-2, 2.898394643695846e-1, 3.957831978140595e-2, 9.673155052629369e-1, 1.5920567119047896e-1, 9.782951828885672e-9, 5.90267289053965e1, 8.80895727688943e1]),
    (56, [-1.5326802363273486e0, 3.2954428417143064e-2, 3.856927710008983e-2, -1.5656346647444916e0, 0e0, f64::INFINITY, 5.502429604274378e-3, 5.502429604274378e-3, f64::INFINITY, f64::INFINITY, 7.547265193915513e-2, 1.8115971263979174e-8, 1.031885261879287e1, 6.652421311181215e0]),
    (56, [-2.6783038454882647e1, 1.1236050976751086e0, 6.615965999229288e-2, -2.7906643552557757e1, 0e0, f64::INFINITY, 1.0934088718649988e-2, 1.0934088718649988e-2, f64::INFINITY, f64::INFINITY, 1.5955665923887163e-1, 1.8913199577596775e-8, 1.8025474485815685e1, 4.568728877746491e1]),
    (63, [4.875577084033595e0, 4.211012285672911e-5, 9.062824825398896e-3, 4.875534973910738e0, 4.8755347632245245e0, 1.8588370827946276e-3, 2.4134706268592328e-2, 2.4134706268592328e-2, 4.961799689944429e-3, 7.682642058403692e-2, 3.3344064352081024e-2, 1.4209586753702363e-9, 9.983306313054076e0, 1.3004996458597832e1]),
    (63, [1.4902371512023969e0, 1.3284878952567e-4, 1.2490818739680895e-1, 1.4901043024128713e0, 1.4901041028166782e0, 8.382514150239055e-2, 9.260003852688261e-3, 8.382670243621206e-2, 5.684975751495275e-2, 5.824073934836765e-1, 1.3411672876160215e-2, 1.2763176538557486e-9, 1.8781975757268462e1, 1.8629069747347522e1]),
    (63, [1.2024741394912717e0, 4.390704152944653e-3, 4.353258414521396e-2, 1.198083435338327e0, 1.1980781705810017e0, 3.633534536446022e-2, 0e0, 3.633673811170769e-2, 2.7380926445134755e-2, 4.54439915610424e-1, 6.899444407442244e-2, 2.085583165428821e-9, 2.677303892371402e1, 5.137727116426171e1]),
    (63, [3.3926412772873378e0, 1.2325275788498847e-3, 4.4167283196840774e-2, 3.391408749708488e0, 3.3914003579118632e0, 1.3023317359047507e-2, 5.623959951776547e-3, 1.3024580337538429e-2, 2.8656315695277854e-2, 1.6979021712871847e-1, 3.673742387819376e-2, 1.3757631448840973e-8, 6.83521069265e0, 4.920213248074782e0]),
    (56, [-4.844545366380851e0, 6.093467244885551e-5, 1.1921885279024285e-2, -4.8446063010533e0, 0e0, f64::INFINITY, 0e0, 1e-12, f64::INFINITY, f64::INFINITY, 1.3525352137046093e-1, 1.027118068961732e-8, 9.552758482317332e0, 9.35826250164969e-1]),
    (56, [-4.793948703674108e0, 4.9194470376411864e-1, 1.1079659787274003e-1, -5.285893407438226e0, 0e0, f64::INFINITY, 0e0, 1e-12, f64::INFINITY, f64::INFINITY, 1.09622797635632e-1, 1.3281435845886518e-8, 8.535702780454676e0, 2.209522214437598e0]),
    (63, [1.77484084026177e0, 3.6480363684152404e-5, 2.325725147242811e-3, 1.7748043598980858e0, 1.774804293320286e0, 1.3104121697644436e-3, 0e0, 1.310542701771735e-3, 4.5151546580233515e-3, 5.484925452609743e-2, 4.62024781473553e-2, 2.4361955833308835e-9, 5.962832018946536e0, 3.0087784606982977e0]),
    (56, [-4.436490756867755e0, 5.523304292240865e-3, 5.586044538632383e-3, -4.442014061159996e0, 0e0, f64::INFINITY, 0e0, 1e-12, f64::INFINITY, f64::INFINITY, 8.405996165471957e-2, 1.6976889685600652e-9, 7.527974300016473e0, 8.891688374080146e-1]),
    (56, [-6.072435946768736e0, 1.5348180068486646e-2, 2.8969877281505726e-2, -6.087784126837223e0, 0e0, f64::INFINITY, 0e0, 1e-12, f64::INFINITY, f64::INFINITY, 3.457895653707675e-2, 9.762818904602261e-10, 7.213500520741359e0, 9.41683326899381e-1]),
    (63, [1.2909947027125936e0, 5.379629748502646e-5, 4.4556647877543626e-2, 1.2909409064151087e0, 1.2909407660490404e0, 3.451486621601843e-2, 1.4505566410084765e-3, 3.451830637997483e-2, 8.215485614641385e-2, 2.376243482049687e-1, 1.18247203225825e-2, 1.3846015879200393e-8, 5.967001619805032e0, 2.4622404057568414e0]),
    (63, [2.264623923285297e0, 3.0888435668015503e-2, 1.3440595028149432e-2, 2.2337354876172815e0, 2.2335971920757682e0, 6.017465934499126e-3, 1.2321794459826577e-2, 1.2321794459826577e-2, 1.028925548200933e-2, 1.6476624131541137e-1, 1.0069730485431529e-1, 1.7042397522624985e-8, 1.3082276839166466e1, 1.928243747258189e1]),
    (56, [-3.6852979749488326e0, 6.755553925518139e-2, 8.686030409442598e-2, -3.752853514204014e0, 0e0, f64::INFINITY, 0e0, 1e-12, f64::INFINITY, f64::INFINITY, 6.93795745628704e-2, 1.2738645909666989e-8, 8.904636755984846e0, 1.4576630641749775e0]),
    (63, [2.273539620425206e0, 9.396064024199917e-6, 8.424267911007111e-3, 2.2735302243611817e0, 2.273530200701114e0, 3.7053688136559422e-3, 5.874816084748914e-3, 5.874816084748914e-3, 8.08993609234337e-3, 8.071706085597702e-2, 4.236519912604168e-2, 1.5532168731323862e-9, 9.462020759348766e0, 4.902927442228357e0]),
    (63, [6.244065927575816e0, 1.112230690199344e-2, 1.5567822449571314e-2, 6.232943620673823e0, 6.232874074009369e0, 2.4976956455642478e-3, 0e0, 2.4979134267879167e-3, 9.06812227375109e-3, 1.1955287955534698e-1, 4.0289118101153064e-2, 1.1568732702151834e-9, 7.252851257047157e0, 1.0873241652646911e1]),
    (56, [-2.529312474337579e0, 2.5620470305667113e-2, 1.7055370311092305e-2, -2.5549329446432463e0, 0e0, f64::INFINITY, 5.737471529402771e-2, 5.737471529402771e-2, f64::INFINITY, f64::INFINITY, 7.289314101161165e-2, 2.3907514820463264e-9, 3.44425752690982e1, 7.220318279431746e1]),
    (63, [8.501050812579164e0, 2.183504109957909e-5, 8.95378343343457e-3, 8.501028977538065e0, 8.501028594622529e0, 1.0532588291897588e-3, 9.327496065658228e-3, 9.327496065658228e-3, 3.100506744618625e-3, 3.647347317573831e-2, 5.4322182902701716e-2, 1.1518119921508709e-8, 1.2071325546652998e1, 4.88494236169923e0]),
    (56, [-1.9377731155503752e-1, 1.0884746315694015e-4, 2.6617053457154875e-2, -1.9388615901819448e-1, 0e0, f64::INFINITY, 0e0, 1e-12, f64::INFINITY, f64::INFINITY, 1.013764887244338e-1, 3.695545092928244e-9, 4.118983795226278e0, 8.882348864098215e-1]),
    (56, [-2.620120525562197e0, 9.414266703029547e-3, 4.187348337201223e-2, -2.6295347922652264e0, 0e0, f64::INFINITY, 4.904770168425539e-2, 4.904770168425539e-2, f64::INFINITY, f64::INFINITY, 1.1624249416993888e-1, 1.4793041968062116e-8, 2.397319585757993e1, 6.3340898847171275e1]),
    (63, [6.2780772146184365e0, 3.82140292633406e-7, 3.6958569611818537e-3, 6.278076832478144e0, 6.278076823793414e0, 5.886925345479991e-4, 5.3645138312501214e-2, 5.3645138312501214e-2, 2.011995522751212e-3, 2.866562524430644e-2, 3.0124201013842652e-2, 1.2246310411036916e-9, 2.0258053890872887e1, 1.2151562158345138e1]),
    (63, [1.86189107119508e0, 8.590807876733411e-4, 8.742465222983888e-3, 1.8610319904074066e0, 1.8610303882823163e0, 4.697647748949707e-3, 0e0, 4.698044677171402e-3, 1.4821528379544563e-2, 1.4262240075115762e-1, 8.757292267763392e-2, 7.142488176747572e-10, 1.4486809535242624e1, 2.0037621121127113e1]),
    (63, [5.38842565434099e-1, 3.5695539581850535e-3, 2.4937785485860023e-2, 5.35273011475914e-1, 5.352710997501132e-1, 4.658907509216215e-2, 2.2456225975987874e-2, 4.659373113040035e-2, 3.184578516603824e-2, 4.488054089731798e-1, 3.815727960244724e-2, 1.2300236083214295e-9, 1.761609141858091e1, 4.1837769653258654e1]),
    (63, [2.383956828462235e0, 5.2915345154830245e-5, 1.5879105104684693e-1, 2.38390391311708e0, 2.383903657840614e0, 6.660967626178814e-2, 0e0, 6.661428356887135e-2, 6.18685479525557e-2, 3.17001253295352e-1, 1.5299531331187255e-2, 7.1316087748752475e-9, 1.6745753471027697e1, 8.993645709013867e0]),
    (63, [9.881799756062717e-1, 2.4453520251742305e-5, 1.7587630530971128e-2, 9.8815552208602e-1, 9.88155472722318e-1, 1.7798444676858868e-2, 1.3592243726343697e-2, 1.7799782854931858e-2, 4.0357340097499424e-2, 2.3004030283445923e-1, 5.691895614270598e-2, 4.697416173067488e-9, 1.3839786717675356e1, 7.989270302938858e0]),
    (56, [-3.3397225460969797e0, 4.8807280125181624e-2, 3.7193944839847864e-2, -3.3885298262221615e0, 0e0, f64::INFINITY, 1.9540947739401807e-2, 1.9540947739401807e-2, f64::INFINITY, f64::INFINITY, 6.271835948014934e-2, 5.616931792073194e-9, 1.367421072864759e1, 2.001426042485947e1]),
    (63, [4.9527741011910065e-1, 1.3117825997694583e-3, 1.754004693558419e-3, 4.939656275193312e-1, 4.9396497889063723e-1, 3.550868516516324e-3, 1.2045752454189055e-3, 3.551164504181861e-3, 5.536337846196451e-3, 1.1711602801724573e-1, 5.708441097719942e-2, 8.886177614867521e-10, 9.917754968611991e0, 8.36131271744056e0]),
    (63, [2.333624755019329e0, 2.583468981443458e-5, 5.997076946120458e-2, 2.3335989203295147e0, 2.333598857637715e0, 2.56988338869611e-2, 5.606459877864578e-2, 5.606459877864578e-2, 2.178433550721362e-2, 3.1706300803202403e-1, 5.1861520863845774e-2, 6.450097092520691e-10, 2.9287042908507424e1, 3.520766074433389e1]),
    (63, [1.8166531545573577e0, 4.2829502694161894e-4, 7.11352002534047e-2, 1.816224859530416e0, 1.8162240791276212e0, 3.916653291835969e-2, 0e0, 3.916675405737769e-2, 5.9444943352612224e-2, 3.960117377029195e-1, 7.038901382678867e-2, 1.2125603776108578e-9, 2.277121564228613e1, 4.295043907124924e1]),
    (63, [3.581643684671179e0, 5.292431625949385e-6, 6.6242137815499275e-3, 3.581638392239553e0, 3.581638350610654e0, 1.8494926417672276e-3, 5.0430092457992275e-3, 5.0430092457992275e-3, 8.029421053272387e-3, 8.245966294508413e-2, 9.406516913943022e-2, 6.849328535597148e-9, 1.0348543421744179e1, 7.898249770990671e0]),
    (56, [-6.3805316933482805e0, 1.913134292182148e-2, 1.16460752851952e-2, -6.399663036270102e0, 0e0, f64::INFINITY, 0e0, 1e-12, f64::INFINITY, f64::INFINITY, 1.3901225923002303e-1, 1.507375392889782e-8, 3.4843023954548555e0, 1.0466162238850265e0]),
    (54, [1.7413033204592303e0, 5.0002037811355656e-5, 1.9341208251104497e-1, 1.741253318421419e0, 1.741253142244194e0, 1.1107637231215903e-1, 1.0952223315184154e-2, 1.1107863267982218e-1, 6.336424126300622e-2, 8.728785816776149e-1, 1.0821712499613327e-1, 7.3986619338217455e-9, 2.7723997404093033e1, 7.986616916225022e1]),
    (63, [1.4520123720970872e0, 2.2195235050872887e-4, 3.5074960144235185e-3, 1.4517904197465785e0, 1.4517900958325471e0, 2.4159801206693073e-3, 2.0215261123977184e-2, 2.0215261123977184e-2, 4.333518045030516e-3, 7.717026014553609e-2, 5.6787693810504455e-2, 1.7544398002627981e-9, 1.8822379070859718e1, 1.4569006271279871e1]),
    (63, [2.9982936228646824e0, 3.2181894098314394e-2, 3.104901882590215e-2, 2.966111728766368e0, 2.9660161320871277e0, 1.0468256884700268e-2, 0e0, 1.0469085899810888e-2, 1.6799379812549226e-2, 1.6796122146761147e-1, 1.4451065856725419e-2, 2.0575768835219084e-9, 1.2965990597980655e1, 7.212221972852723e0]),
    (38, [7.734387054817762e-1, 1.5645554147166731e-4, 3.5774309764488293e-1, 7.732822499403045e-1, 7.732821281359588e-1, 4.626294650692371e-1, 1.2422526052916157e-2, 4.6263971249914093e-1, 1.922548933213814e-1, 1.8067699231712862e0, 5.216326456496424e-2, 5.242320927073522e-10, 5.591426780008825e1, 1.2329983297134319e2]),
    (63, [2.5673383538810994e0, 5.451478289252598e-4, 2.2388321145252757e-2, 2.566793206052174e0, 2.5667903977293327e0, 8.72230204019381e-3, 0e0, 8.7231363259458e-3, 2.0561154851017487e-2, 1.4839339653064415e-1, 3.295816443868357e-2, 8.407986518840589e-9, 9.368654685885097e0, 3.818902724739465e0]),
    (63, [8.149024650844572e-1, 1.6288634971631443e-3, 3.2423120203379572e-3, 8.13273601587294e-1, 8.132709492034375e-1, 3.986754992627421e-3, 4.4681367881752324e-2, 4.4681367881752324e-2, 1.8847867748128997e-2, 1.300309347757425e-1, 7.113835048723548e-2, 1.0237146958066593e-8, 2.1060547308087166e1, 1.7801029013131398e1]),
    (54, [1.6796381088442234e0, 4.012661822961117e-4, 7.257221123355049e-1, 1.6792368426619273e0, 1.6792354910763205e0, 4.321741146291667e-1, 3.0605929366373717e-2, 4.321813468098032e-1, 2.109796493762101e-1, 1.4936387064111398e0, 6.469016298289915e-2, 1.1947217348507768e-8, 4.670305695864482e1, 7.767150645589746e1]),
    (63, [1.8412123243999876e0, 2.9410553225081177e-6, 2.0293297415391563e-2, 1.841209383344665e0, 1.8412093760833688e0, 1.1021721732846204e-2, 0e0, 1.1022572963834739e-2, 2.6498968696841357e-2, 1.388503083426949e-1, 9.56896808463068e-3, 1.0633264059116222e-9, 9.447119995217973e0, 2.262350400032043e0]),
    (63, [1.7665664256720441e0, 3.51605928932692e-5, 3.183732998721303e-2, 1.766531265079151e0, 1.7665312011454413e0, 1.8022512104361347e-2, 1.6601723279105918e-2, 1.8022859467130056e-2, 1.8032657395691255e-2, 2.6875423057955694e-1, 5.97497087242562e-2, 7.9834922817299e-10, 1.4140402674861196e1, 1.839480902852327e1]),
    (63, [2.3199533911391077e0, 3.207941089698988e-5, 3.752512246079557e-1, 2.3199213117282107e0, 2.31992123490019e0, 1.6175170888887913e-1, 0e0, 1.6175694984258174e-1, 8.289966957305951e-2, 1.031600521473387e0, 6.252286555798765e-2, 1.1093885094971094e-9, 3.898270187482609e1, 9.793984289153677e1]),
    (56, [-3.7344016328123155e0, 2.648133345654154e-2, 1.8123657824165287e-1, -3.760882966268857e0, 0e0, f64::INFINITY, 8.06380442753069e-3, 8.06380442753069e-3, f64::INFINITY, f64::INFINITY, 1.2546684254232237e-2, 7.685384744763103e-9, 9.890472553792394e0, 4.498906492114004e0]),
    (63, [2.1269881182683723e0, 1.233648407075761e-4, 3.474305229544388e-2, 2.1268647534276646e0, 2.1268642254225893e0, 1.6335340942507832e-2, 0e0, 1.6335516616120774e-2, 2.04230092781769e-2, 2.8394062883815313e-1, 9.48954361317767e-2, 8.364459590344892e-9, 1.3872178668181023e1, 1.945991420246045e1]),
    (56, [-7.36592169220006e-2, 1.831087586892131e-5, 1.386649236460289e-1, -7.367752779786953e-2, 0e0, f64::INFINITY, 0e0, 1e-12, f64::INFINITY, f64::INFINITY, 9.993304333578508e-2, 6.333995244053868e-9, 5.215099823721855e0, 2.347508819527766e0]),
    (63, [8.250471233403642e0, 5.348006238349786e-3, 4.149608651750856e-3, 8.245123227165292e0, 8.245078941903682e0, 5.032830706461564e-4, 0e0, 5.033333312407246e-4, 1.5500102804410557e-3, 3.151837253452907e-2, 4.8349234898083834e-2, 1.4042412025697225e-9, 1.002394704664271e1, 2.401044240495656e0]),
    (56, [-1.6912601959070772e0, 1.0843126478267408e-2, 2.514058370950627e-2, -1.7021033223853446e0, 0e0, f64::INFINITY, 1.113777173756057e-2, 1.113777173756057e-2, f64::INFINITY, f64::INFINITY, 1.4809986606973436e-2, 1.4135638728752702e-9, 6.329599456019575e0, 8.986494293637314e0]),
    ];

    #[test]
    fn rigour_costs_nothing_visible() {
        // On the fixture and the random family (1–3 joints): the same verdicts, every output
        // within 10⁻⁹ (relative) of the round-to-nearest values of the same formulas, and within
        // 10⁻⁶ of the old assembly's, whose margins on γ (10⁻⁹ of the pencil's scale, up to
        // 4·10⁻⁷ of γ here) and θ the verification replaces: γ is now at least the old one, κ
        // at most.
        let close = |a: f64, b: f64, tol: f64| a == b || (a - b).abs() <= tol * b.abs();
        let names = ["γ", "η", "β", "λ", "α", "V_f", "V̄0", "c", "‖e‖", "‖e_s‖", "κ", "w_coef", "torque", "ā"];
        for k in 0..FAMILY {
            let (q, pb, h, g, w, s) = case(k);
            let (bits, v) = outputs(&assemble(&q, &pb, h, &g, &w, &s));
            let ((rn_bits, rn), (old_bits, old)) = (ROUND_TO_NEAREST[k as usize], WITH_MARGINS[k as usize]);
            // The tighter torque peak (7.1) may turn `torque_limits_ok` (bit 4), and with it
            // `feasible` (bit 0), from false to true; never the other way, and nothing else.
            let freed = (1 << 4) | 1;
            for t in [rn_bits, old_bits] {
                assert!(
                    bits & !freed == t & !freed && bits & t == t,
                    "case {k}: verdicts {bits:b} vs {rn_bits:b}, {old_bits:b}"
                );
            }
            // The slack of ā over its Neumann bound (ACCEL_SLACK, §6 the settling of ā) came
            // after the tables: ā is 2⁻¹⁰ above them, and where ℓ0 uses ā (the held feedforward
            // not absorbed) every output downstream of ℓ0 moves with it (measured: at most
            // 0.6 % on V_f, 0.3 % on ‖e‖; the level's iteration, a choice, may land either side).
            let uses_a = w.ff_absorb.is_none();
            for i in 0..14 {
                if i == 13 {
                    for t in [rn[i], old[i]] {
                        assert!(
                            v[i] >= t * if uses_a { 1.0 - 1e-4 } else { 1.0 - 1e-6 }
                                && v[i] <= t * ACCEL_SLACK * if uses_a { 1.01 } else { 1.0 + 1e-6 },
                            "case {k}: ā = {} vs {t}",
                            v[i]
                        );
                    }
                    continue;
                }
                if uses_a && i != 10 && i != 12 {
                    assert!(
                        close(v[i], rn[i], 0.01),
                        "case {k}: {} = {} vs {} round-to-nearest",
                        names[i],
                        v[i],
                        rn[i]
                    );
                    continue;
                }
                if i == 12 {
                    // The torque peak is now the support function's (7.1), never above the
                    // extent-by-extent bound the tables hold.
                    assert!(v[i] <= rn[i] * (1.0 + 1e-9), "case {k}: torque {} above {} round-to-nearest", v[i], rn[i]);
                    assert!(v[i] <= old[i] * (1.0 + 1e-6), "case {k}: torque {} above {} before", v[i], old[i]);
                    continue;
                }
                assert!(close(v[i], rn[i], 1e-9), "case {k}: {} = {} vs {} round-to-nearest", names[i], v[i], rn[i]);
                assert!(close(v[i], old[i], 1e-6), "case {k}: {} = {} vs {} before", names[i], v[i], old[i]);
            }
            // (γ depends on the level, which the slack may raise where ℓ0 uses ā.)
            assert!(
                (uses_a || v[0] >= old[0]) && v[10] <= old[10],
                "case {k}: γ {} vs {}, κ {} vs {}",
                v[0],
                old[0],
                v[10],
                old[10]
            );
        }
    }
}
