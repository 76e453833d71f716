//! The certificate of Theorem 1 (DESIGN.md, with the paper's typos repaired): from the model,
//! Θ0, the box Ψ, the friction and disturbance bounds, the trajectory and the gains, the chain
//! `ρ → c, d → A → γ → V_f` and the ultimate bounds on ‖e‖ and ‖e_s‖, plus the envelope
//! `‖e(t)‖ ≤ √(2V(t)/ε)` that holds at every instant.
//!
//! How the suprema over Θ ∈ Ψ and all configurations are obtained:
//!
//! * **Θ**: M, C and G are linear in the standard parameters, `M(q;Θ) = Σ_p Θ_p A_p(q)`, and Ψ
//!   lies in an interval box `Θ_c ± ΔΘ` (interval arithmetic, `ParameterBox::theta_interval`),
//!   so `‖M(q;Θ) − M(q;Θ_c)‖ ≤ Σ_p ΔΘ_p ‖A_p(q)‖` — rigorous, no sampling.
//! * **q, all-revolute chains of ≤ 2 joints — guaranteed**: every entry of M and C_k is a
//!   trigonometric polynomial of degree ≤ 2 in each q_i, of G of degree ≤ 1; by Bernstein's
//!   inequality `‖∂F/∂q_i‖ ≤ D sup‖F‖`, so the maximum over a grid of spacing h on the torus
//!   `[−π, π)ⁿ` is short of the supremum by at most `n (h/2) D sup‖F‖`, which is added.
//! * **q, otherwise — estimate**: 4000 random configurations within the joint limits, local
//!   refinement of the worst ones, then a 10 % margin.
//! * **q_d**: every control sample of the trajectory, with the same Bernstein correction for the
//!   motion between samples (`≤ b1·P/2`).
use crate::gains::Gains;
use crate::trajectory::{Trajectory, TrajectoryBounds};
use nalgebra::DMatrix;
use rmc_dynamics::{JointVector, Model, ParameterBox, Workspace, coriolis_matrix, crba, gravity, regressor};
use rmc_enclosure::Interval;

/// The model-mismatch bounds and the range of M over Ψ and all configurations.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelBounds {
    /// ρ11 = sup‖M(q;Θ) − M0(q_d;Θ0)‖ (kg·m²).
    pub rho11: f64,
    /// ρ12 = sup Σ_k ‖C_k(q;Θ)‖ (kg·m²).
    pub rho12: f64,
    /// ρ13 = sup Σ_k ‖C0_k(q_d;Θ0)‖ (kg·m²).
    pub rho13: f64,
    /// ρ14 = sup‖G(q;Θ) − G0(q_d;Θ0)‖ (N·m).
    pub rho14: f64,
    /// σmax(M) over Ψ and q (kg·m²).
    pub sigma_max: f64,
    /// σmin(M) over Ψ and q (kg·m²).
    pub sigma_min: f64,
    /// Whether these are guaranteed bounds (else estimates).
    pub guaranteed: bool,
    /// How they were obtained.
    pub method: String,
}

/// The scalar gains Theorem 1 is evaluated with: for scalar gains the paper's exactly; for
/// per-joint gains the conservative reduction of DERIVATION.md §10 — dissipation with the
/// smallest `k_a,i`, `k_c,i`, `μ_i`, coupling with the largest `μ_i`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScalarGains {
    /// k_a (N·m·s/rad).
    pub k_a: f64,
    /// k_c (N·m·s/rad³).
    pub k_c: f64,
    /// μ where it dissipates (`εμ‖e‖²`), 1/s.
    pub mu_lo: f64,
    /// μ where it couples (`c1, c2, c3, A2 μ, A3² μ²`), 1/s.
    pub mu_hi: f64,
}

impl ScalarGains {
    /// The reduction of per-joint gains.
    pub fn of(g: &Gains) -> ScalarGains {
        ScalarGains { k_a: g.k_a_min(), k_c: g.k_c_min(), mu_lo: g.mu_min(), mu_hi: g.mu_max() }
    }
}

/// The whole chain of constants and the verdict.
#[derive(Clone, Debug, PartialEq)]
pub struct Certificate {
    /// [ρ11, ρ12, ρ13, ρ14].
    pub rho: [f64; 4],
    /// [c0, c1, c2, c3].
    pub c: [f64; 4],
    /// [d0, d1, d2, d3]: ‖T_u‖ ≤ d0 + d1‖e‖ + d2‖ė‖ + d3‖e‖‖ė‖.
    pub d: [f64; 4],
    /// [A0..A3] = c + d.
    pub a: [f64; 4],
    /// [γ0, γ1, γ2, γ3] at the chosen ε.
    pub gamma: [f64; 4],
    /// ε (chosen to minimise the bound).
    pub epsilon: f64,
    /// The admissible interval of ε (γ1, γ2 > 0), empty when infeasible.
    pub epsilon_range: (f64, f64),
    /// V_f = γ3/γ0.
    pub v_f: f64,
    /// V(0) bound from the initial error.
    pub v0: f64,
    /// Ultimate bound on ‖e‖: √(2V_f/ε) (rad).
    pub e_bound: f64,
    /// Ultimate bound on ‖e_s‖: √(2V_f/σmin(M)) (rad/s).
    pub es_bound: f64,
    /// γ1, γ2 > 0 for some ε.
    pub feasible: bool,
    /// The bounds on the model are guaranteed, not estimated.
    pub guaranteed: bool,
    /// σmin, σmax of M.
    pub sigma: (f64, f64),
    /// The gains it was computed for.
    pub gains: Gains,
    /// Trajectory bounds used.
    pub b: [f64; 3],
    /// What the user should know: infeasibility causes and fixes, sampling-rate limits.
    pub warnings: Vec<String>,
}

/// Spectral norm of a small dense matrix.
fn spectral_norm(a: &DMatrix<f64>) -> f64 {
    if a.nrows() == 2 && a.ncols() == 2 {
        let f2 = a.iter().map(|x| x * x).sum::<f64>();
        let det = a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)];
        let disc = (f2 * f2 - 4.0 * det * det).max(0.0);
        return ((f2 + disc.sqrt()) / 2.0).max(0.0).sqrt();
    }
    let ata = a.transpose() * a;
    ata.symmetric_eigenvalues().max().max(0.0).sqrt()
}

fn sym_eig_range(a: &DMatrix<f64>) -> (f64, f64) {
    let ev = a.clone().symmetric_eigenvalues();
    (ev.min(), ev.max())
}

/// Per-configuration quantities, with `Θ ∈ Θ_c ± ΔΘ` folded in, and the deviations from the
/// reference configuration that Bernstein's correction needs.
#[derive(Clone, Debug, Default)]
struct AtQ {
    lmax: f64,
    lmin: f64,
    lmin_rot: f64,
    c_sum: f64,
    g_sup: f64,
    /// ‖M_c − M_c(ref)‖, ‖M_rot − M_rot(ref)‖, Σ_k‖C_k,c − ref‖, ‖G_c − ref‖.
    dev: [f64; 4],
    /// Per parameter p: ‖A_p^M − ref‖, Σ_k ‖A_p^{C_k} − ref‖, ‖A_p^G − ref‖.
    dev_p: Vec<[f64; 3]>,
}

/// The matrices at the reference configuration (whole, then per parameter).
type ReferenceMatrices = (Vec<DMatrix<f64>>, Vec<Vec<DMatrix<f64>>>);

struct Evaluator {
    n: usize,
    ws: Workspace,
    y0: DMatrix<f64>,
    yj: DMatrix<f64>,
    ym: Vec<DMatrix<f64>>,
    yc: Vec<Vec<DMatrix<f64>>>,
    theta_c: Vec<f64>,
    dtheta: Vec<f64>,
    theta_rot: Vec<f64>,
    /// The matrices at the reference configuration: [M_c, M_rot, C_k,c…, G_c], and per p
    /// [A_p^M, A_p^{C_k}…, A_p^G].
    reference: Option<ReferenceMatrices>,
}

impl Evaluator {
    fn new(model: &Model, lo: &[f64], hi: &[f64], theta_rot: Vec<f64>) -> Self {
        let n = model.dof();
        let p = model.parameter_count();
        let z = || DMatrix::zeros(n, p);
        Evaluator {
            n,
            ws: Workspace::new(),
            y0: z(),
            yj: z(),
            ym: (0..n).map(|_| z()).collect(),
            yc: (0..n).map(|_| (0..n).map(|_| z()).collect()).collect(),
            theta_c: lo.iter().zip(hi).map(|(a, b)| 0.5 * (a + b)).collect(),
            dtheta: lo.iter().zip(hi).map(|(a, b)| 0.5 * (b - a)).collect(),
            theta_rot,
            reference: None,
        }
    }

    fn eval(&mut self, model: &Model, q: &JointVector) -> AtQ {
        let n = self.n;
        let zero = JointVector::zeros();
        let unit = |k: usize| {
            let mut e = JointVector::zeros();
            e[k] = 1.0;
            e
        };
        let _ = regressor(model, &mut self.ws, q, &zero, &zero, &zero, &mut self.y0);
        for j in 0..n {
            let _ = regressor(model, &mut self.ws, q, &zero, &zero, &unit(j), &mut self.yj);
            self.ym[j] = &self.yj - &self.y0;
            for k in 0..n {
                let _ = regressor(model, &mut self.ws, q, &unit(k), &unit(j), &zero, &mut self.yj);
                self.yc[k][j] = &self.yj - &self.y0;
            }
        }
        let pcount = self.theta_c.len();
        let mat_of = |cols: &[DMatrix<f64>], w: &dyn Fn(usize) -> f64| {
            let mut m = DMatrix::zeros(n, n);
            for (j, y) in cols.iter().enumerate() {
                for i in 0..n {
                    m[(i, j)] = (0..pcount).map(|p| y[(i, p)] * w(p)).sum();
                }
            }
            m
        };
        let vec_of =
            |w: &dyn Fn(usize) -> f64| DMatrix::from_fn(n, 1, |i, _| (0..pcount).map(|p| self.y0[(i, p)] * w(p)).sum());
        let (tc, tr) = (&self.theta_c, &self.theta_rot);
        let mut whole = vec![mat_of(&self.ym, &|p| tc[p]), mat_of(&self.ym, &|p| tr[p])];
        for k in 0..n {
            whole.push(mat_of(&self.yc[k], &|p| tc[p]));
        }
        whole.push(vec_of(&|p| tc[p]));
        let mut per_p = Vec::with_capacity(pcount);
        for p in 0..pcount {
            let sel = |pp: usize| if pp == p { 1.0 } else { 0.0 };
            let mut v = vec![mat_of(&self.ym, &sel)];
            for k in 0..n {
                v.push(mat_of(&self.yc[k], &sel));
            }
            v.push(vec_of(&sel));
            per_p.push(v);
        }
        let sym = |m: &DMatrix<f64>| (m + m.transpose()).scale(0.5);
        let (lmin, lmax) = sym_eig_range(&sym(&whole[0]));
        let (lmin_rot, _) = sym_eig_range(&sym(&whole[1]));
        let (mut r_m, mut r_c, mut r_g) = (0.0, 0.0, 0.0);
        for (p, v) in per_p.iter().enumerate() {
            let dp = self.dtheta[p];
            if dp == 0.0 {
                continue;
            }
            r_m += dp * spectral_norm(&v[0]);
            r_c += dp * (1..=n).map(|k| spectral_norm(&v[k])).sum::<f64>();
            r_g += dp * v[n + 1].norm();
        }
        let c_center: f64 = (0..n).map(|k| spectral_norm(&whole[2 + k])).sum();
        let g_c = whole[n + 2].norm();
        if self.reference.is_none() {
            self.reference = Some((whole.clone(), per_p.clone()));
        }
        let (rw, rp) = self.reference.as_ref().expect("reference");
        let d = |a: &DMatrix<f64>, b: &DMatrix<f64>| spectral_norm(&(a - b));
        let dev = [
            d(&whole[0], &rw[0]),
            d(&whole[1], &rw[1]),
            (0..n).map(|k| d(&whole[2 + k], &rw[2 + k])).sum(),
            (&whole[n + 2] - &rw[n + 2]).norm(),
        ];
        let dev_p = per_p
            .iter()
            .zip(rp)
            .map(|(v, r)| [d(&v[0], &r[0]), (1..=n).map(|k| d(&v[k], &r[k])).sum(), (&v[n + 1] - &r[n + 1]).norm()])
            .collect();
        AtQ { lmax: lmax + r_m, lmin: lmin - r_m, lmin_rot, c_sum: c_center + r_c, g_sup: g_c + r_g, dev, dev_p }
    }
}

/// A tiny deterministic generator for the sampling (no dependency, reproducible).
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `Θ_rot`: each body's inertia cut down to its smallest rotational inertia `s_lo I_c` (mass and
/// first moment dropped, which only removes PSD terms) and each armature at the low end of its
/// interval. `M(q;Θ) = Σ_i J_iᵀ I_i J_i + diag(a) ⪰ M(q;Θ_rot)`, so `σmin(M(q;Θ_rot))` is a lower
/// bound of `σmin(M)` that does not depend on the unknown masses and centres of mass.
fn rotational_floor(base: &Model, psi: &ParameterBox) -> Vec<f64> {
    let mut theta_rot = vec![0.0; base.parameter_count()];
    for (i, b) in psi.bodies.iter().enumerate() {
        let ic = b.inertia_com * b.inertia_scale.0;
        let p = rmc_dynamics::Inertia { mass: 0.0, h: rmc_dynamics::Vec3::zeros(), ibar: ic }.to_parameters();
        theta_rot[10 * i..10 * i + 10].copy_from_slice(&p);
    }
    // The armatures add diag(a) ⪰ diag(a_lo) to M.
    let off = base.armature_offset();
    for (i, j) in psi.joints.iter().enumerate() {
        theta_rot[off + i] = j.armature.0;
    }
    theta_rot
}

/// The running suprema (and infima) of the per-configuration quantities [`AtQ`] over the
/// configurations visited, with the largest deviations from the reference configuration.
struct Extremes {
    lmax: f64,
    lmin: f64,
    lmin_rot: f64,
    c_sum: f64,
    g_sup: f64,
    dev: [f64; 4],
    dev_p: Vec<[f64; 3]>,
}

impl Extremes {
    /// Nothing visited yet (`pcount` parameters).
    fn new(pcount: usize) -> Extremes {
        Extremes {
            lmax: f64::NEG_INFINITY,
            lmin: f64::INFINITY,
            lmin_rot: f64::INFINITY,
            c_sum: 0.0,
            g_sup: 0.0,
            dev: [0.0; 4],
            dev_p: vec![[0.0; 3]; pcount],
        }
    }
    /// Folds one configuration in: maxima of `λmax`, `Σ‖C_k‖`, `‖G‖` and the deviations, minima
    /// of `λmin` and `λmin` of `M(q;Θ_rot)`.
    fn take(&mut self, a: &AtQ) {
        self.lmax = self.lmax.max(a.lmax);
        self.lmin = self.lmin.min(a.lmin);
        self.c_sum = self.c_sum.max(a.c_sum);
        self.g_sup = self.g_sup.max(a.g_sup);
        for i in 0..4 {
            self.dev[i] = self.dev[i].max(a.dev[i]);
        }
        for (acc, v) in self.dev_p.iter_mut().zip(&a.dev_p) {
            for i in 0..3 {
                acc[i] = acc[i].max(v[i]);
            }
        }
        self.lmin_rot = self.lmin_rot.min(a.lmin_rot);
    }
}

/// Guaranteed suprema over q (all-revolute, ≤ 2 joints): a 256ⁿ grid on the torus `[−π, π)ⁿ`,
/// then Bernstein's correction: for a trig polynomial F of degree D, `‖∂_i F‖ ≤ D sup‖F − F(ref)‖`,
/// so within a grid cell F moves by at most `κ sup‖F − F(ref)‖`, `κ = n (h/2) D`, and the sup of
/// the deviation itself exceeds its grid maximum by at most the factor `1/(1 − κ)`; the
/// correction `κ/(1 − κ)·(grid deviation)` is added (degree 2 for M and C, 1 for G). Returns the
/// method's description.
fn over_torus_grid(ev: &mut Evaluator, base: &Model, x: &mut Extremes) -> String {
    let n = base.dof();
    let m = 256usize;
    let h = 2.0 * std::f64::consts::PI / m as f64;
    let total = m.pow(n as u32);
    for idx in 0..total {
        let mut q = JointVector::zeros();
        let mut r = idx;
        for i in 0..n {
            q[i] = -std::f64::consts::PI + h * (r % m) as f64;
            r /= m;
        }
        x.take(&ev.eval(base, &q));
    }
    let corr = |d: f64, grid_dev: f64| {
        let k = n as f64 * h / 2.0 * d;
        k / (1.0 - k) * grid_dev
    };
    let dth = &ev.dtheta;
    let spread = |i: usize| x.dev_p.iter().zip(dth).map(|(v, dp)| dp * v[i]).sum::<f64>();
    let var_m = corr(2.0, x.dev[0]) + corr(2.0, spread(0));
    let (var_c, var_g) = (corr(2.0, x.dev[2]) + corr(2.0, spread(1)), corr(1.0, x.dev[3]) + corr(1.0, spread(2)));
    let lmin_floor = x.lmin_rot - corr(2.0, x.dev[1]);
    x.lmax += var_m;
    x.lmin = (x.lmin - var_m).max(lmin_floor);
    x.c_sum += var_c;
    x.g_sup += var_g;
    format!(
        "guaranteed: interval hull of Ψ in Θ with the triangle inequality; a {m}^{n} grid on the torus with Bernstein's correction (degree 2 for M and C, 1 for G)"
    )
}

/// Estimated suprema over q: 4000 random configurations within the joint limits (±π where a
/// joint has none), a hill-climb (60 steps, shrinking by 0.93 on failure) from the 3 worst
/// configurations of each of `λmax`, `−max(λmin, λmin,rot)`, `Σ‖C_k‖`, `‖G‖`, then a 10 % margin
/// (`λmax, Σ‖C_k‖, ‖G‖ ×1.1`, `λmin := 0.9 max(λmin, λmin,rot)`). Returns the method's
/// description.
fn over_samples(ev: &mut Evaluator, base: &Model, x: &mut Extremes) -> String {
    let mut rng = Lcg(0x5eed);
    let limits: Vec<(f64, f64)> = base
        .joints()
        .iter()
        .map(|j| j.limits.position.unwrap_or((-std::f64::consts::PI, std::f64::consts::PI)))
        .collect();
    let draw = |rng: &mut Lcg| {
        let mut q = JointVector::zeros();
        for (i, (a, b)) in limits.iter().enumerate() {
            q[i] = a + (b - a) * rng.next();
        }
        q
    };
    let mut samples: Vec<(JointVector, AtQ)> = (0..4000)
        .map(|_| {
            let q = draw(&mut rng);
            let a = ev.eval(base, &q);
            (q, a)
        })
        .collect();
    for (_, a) in &samples {
        x.take(a);
    }
    let score: [fn(&AtQ) -> f64; 4] = [|a| a.lmax, |a| -a.lmin.max(a.lmin_rot), |a| a.c_sum, |a| a.g_sup];
    for f in score {
        samples.sort_by(|u, v| f(&v.1).partial_cmp(&f(&u.1)).unwrap_or(std::cmp::Ordering::Equal));
        for start in samples.iter().take(3).cloned().collect::<Vec<_>>() {
            hill_climb(ev, base, (&limits, &mut rng), start, f, x);
        }
    }
    x.lmax *= 1.1;
    x.lmin = x.lmin.max(x.lmin_rot) * 0.9;
    x.c_sum *= 1.1;
    x.g_sup *= 1.1;
    "estimate: interval hull of Ψ in Θ with the triangle inequality; 4000 random configurations within the joint limits, local refinement, then a 10 % margin".into()
}

/// Local refinement of `f` from `start`: 60 random steps of size ≤ `step` per joint (from 0.2,
/// within the limits), accepting an increase of `f` (folded into `x`), else shrinking the step by
/// 0.93.
fn hill_climb(
    ev: &mut Evaluator,
    base: &Model,
    (limits, rng): (&[(f64, f64)], &mut Lcg),
    start: (JointVector, AtQ),
    f: fn(&AtQ) -> f64,
    x: &mut Extremes,
) {
    let (mut q, mut best) = start;
    let mut step = 0.2;
    for _ in 0..60 {
        let mut cand = q;
        for (i, (a, b)) in limits.iter().enumerate() {
            cand[i] = (cand[i] + step * (2.0 * rng.next() - 1.0)).clamp(*a, *b);
        }
        let v = ev.eval(base, &cand);
        if f(&v) > f(&best) {
            q = cand;
            x.take(&v);
            best = v;
        } else {
            step *= 0.93;
        }
    }
}

/// The nominal model along the trajectory, at every control sample `t = kP` up to `horizon`
/// (≤ 200 000): `(λmax, λmin)` of `M0(q_d)`, `Σ_k ‖C0_k(q_d)‖` and `‖G0(q_d)‖`, corrected for the
/// motion between samples (`|Δq| ≤ b1 P/2` per step, `k_t = n b1 P/2`, Bernstein degree 2 for
/// M, C and 1 for G): `λmax + 2k_t‖M0‖_F`, `λmin − 2k_t‖M0‖_F`, `(1 + 2k_t)Σ‖C0_k‖`,
/// `(1 + k_t)‖G0‖`.
fn nominal_along(nominal: &Model, n: usize, traj: &Trajectory, dt: f64, horizon: f64) -> [f64; 4] {
    let bounds = traj.bounds();
    let samples = ((horizon / dt).ceil() as usize).clamp(1, 200_000);
    let mut ws = Workspace::new();
    let (mut mm, mut cc) = (rmc_dynamics::JointMatrix::zeros(), rmc_dynamics::JointMatrix::zeros());
    let (mut l0max, mut l0min, mut m0mag, mut c0sum, mut g0sup) =
        (f64::NEG_INFINITY, f64::INFINITY, 0.0f64, 0.0f64, 0.0f64);
    for k in 0..samples {
        let d = crate::laws::Sampled::sample(traj, dt, k as u64);
        crba(nominal, &mut ws, &d.q, &mut mm);
        let m = DMatrix::from_fn(n, n, |i, j| mm[(i, j)]);
        let (a, b) = sym_eig_range(&m);
        l0min = l0min.min(a);
        l0max = l0max.max(b);
        m0mag = m0mag.max(m.norm());
        let mut s = 0.0;
        for kk in 0..n {
            let mut e = JointVector::zeros();
            e[kk] = 1.0;
            coriolis_matrix(nominal, &mut ws, &d.q, &e, &mut cc);
            s += spectral_norm(&DMatrix::from_fn(n, n, |i, j| cc[(i, j)]));
        }
        c0sum = c0sum.max(s);
        let g = gravity(nominal, &mut ws, &d.q);
        g0sup = g0sup.max((0..n).map(|i| g[i] * g[i]).sum::<f64>().sqrt());
    }
    let kt = bounds.b1 * dt / 2.0 * n as f64;
    [l0max + 2.0 * kt * m0mag, l0min - 2.0 * kt * m0mag, c0sum * (1.0 + 2.0 * kt), g0sup * (1.0 + kt)]
}

/// Computes ρ11…ρ14 and the range of M (see the module doc for the method).
/// `base` is the model whose parameters Ψ is built around; `nominal` carries Θ0:
/// `ρ11 = max(σmax − λmin(M0), λmax(M0) − σmin, 0)`, `ρ12 = sup Σ_k‖C_k‖`, `ρ13 = sup Σ_k‖C0_k(q_d)‖`,
/// `ρ14 = sup‖G‖ + sup‖G0(q_d)‖`, suprema over Ψ and q (guaranteed for all-revolute chains of
/// ≤ 2 joints, else estimated) and along the trajectory.
pub fn model_bounds(
    base: &Model,
    nominal: &Model,
    psi: &ParameterBox,
    traj: &Trajectory,
    dt: f64,
    horizon: f64,
) -> ModelBounds {
    let n = base.dof();
    let (lo, hi) = psi.theta_interval(base);
    let mut ev = Evaluator::new(base, &lo, &hi, rotational_floor(base, psi));
    let all_revolute = base.joints().iter().all(|j| j.kind == rmc_dynamics::JointKind::Revolute);
    let guaranteed = all_revolute && n <= 2;
    let mut x = Extremes::new(base.parameter_count());
    let method = if guaranteed { over_torus_grid(&mut ev, base, &mut x) } else { over_samples(&mut ev, base, &mut x) };
    let [l0max, l0min, c0sum, g0sup] = nominal_along(nominal, n, traj, dt, horizon);
    ModelBounds {
        rho11: (x.lmax - l0min).max(l0max - x.lmin).max(0.0),
        rho12: x.c_sum,
        rho13: c0sum,
        rho14: x.g_sup + g0sup,
        sigma_max: x.lmax,
        sigma_min: x.lmin,
        guaranteed,
        method,
    }
}

/// The d's from the plant's declared friction and disturbance bounds:
/// `‖τ_f‖ ≤ f0 + f1‖q̇‖ ≤ f0 + f1 (b1 + ‖ė‖)` and `‖T_d‖ ≤ δ` give
/// `d0 = f0 + f1 b1 + δ` (rounded up), `d1 = 0`, `d2 = f1`, `d3 = 0`.
pub fn disturbance_constants(f0: f64, f1: f64, disturbance_bound: f64, b1: f64) -> [f64; 4] {
    let p = Interval::point;
    [(p(f0) + p(f1) * p(b1) + p(disturbance_bound)).hi(), 0.0, f1, 0.0]
}

fn gammas(a: &[f64; 4], g: &ScalarGains, eps: f64, sigma_max: f64) -> [f64; 4] {
    let ScalarGains { k_a, k_c, mu_lo, mu_hi } = *g;
    let g1 = k_a / 2.0 - a[2] - a[3] * a[3] / (2.0 * k_c) - (a[1] + a[2] * mu_hi + eps).powi(2);
    let g2 = eps * mu_lo - a[3] * a[3] * mu_hi * mu_hi / (2.0 * k_c) - 0.25;
    let g3 = a[0] * a[0] / (2.0 * k_a);
    let g0 = (2.0 * g1 / sigma_max).min(2.0 * g2 / eps);
    [g0, g1, g2, g3]
}

/// `[γ0, γ1, γ2, γ3]` at a float `ε` in outward-rounded interval arithmetic, each on its safe
/// side: `γ0`, `γ1`, `γ2` rounded down, `γ3` up (the `A_i ≥ 0` enter `γ1`, `γ2` with a minus
/// sign and `γ3` with a plus, so their upper bounds are the worst case). `V̇ ≤ −γ0 V + γ3` holds
/// with any `γ0` below the exact one and `γ3` above it, so the whole chain downstream is sound.
fn gammas_verified(a: &[f64; 4], g: &ScalarGains, eps: f64, sigma_max: f64) -> [f64; 4] {
    let p = Interval::point;
    let ScalarGains { k_a, k_c, mu_lo, mu_hi } = *g;
    let (a0, a1, a2, a3) = (p(a[0]), p(a[1]), p(a[2]), p(a[3]));
    let kc_term = |x: Interval| if k_c > 0.0 { x / p(2.0 * k_c) } else { Interval::ENTIRE };
    let lin = a1 + a2 * p(mu_hi) + p(eps);
    let g1 = p(k_a).mul_f(0.5) - a2 - kc_term(a3.sqr()) - lin.sqr();
    let g2 = p(eps) * p(mu_lo) - kc_term(a3.sqr() * p(mu_hi).sqr()) - p(0.25);
    let g3 = a0.sqr() / p(2.0 * k_a);
    let g0 = ((g1 * p(2.0)) / p(sigma_max)).lo().min(((g2 * p(2.0)) / p(eps)).lo());
    [g0, g1.lo(), g2.lo(), g3.hi()]
}

/// `V(t) ≤ e^(−γ0 t)(V(0) − V_f) + V_f` (J), rounded up (the decay enclosed, [`Interval::exp`]);
/// `V_f` at `t = ∞`. Allocates nothing: the daemon evaluates it every cycle.
pub fn v_bound_at(gamma0: f64, v_f: f64, v0: f64, t: f64) -> f64 {
    if !v_f.is_finite() || !v0.is_finite() {
        return f64::INFINITY;
    }
    let p = Interval::point;
    let Some(decay) = super::decay_factor(gamma0, t) else { return f64::INFINITY };
    (p(v_f) + (p(v0) - p(v_f)) * decay).hi()
}

/// `‖e(t)‖ ≤ √(2V(t)/ε)` (rad) from [`v_bound_at`], rounded up.
pub fn envelope_at(gamma0: f64, v_f: f64, v0: f64, eps: f64, t: f64) -> f64 {
    let v = v_bound_at(gamma0, v_f, v0, t).max(0.0);
    (Interval::point(v).mul_f(2.0) / Interval::point(eps)).sqrt().hi()
}

/// The admissible range of ε (Theorem 1, DESIGN.md): `γ2 > 0 ⟺ ε > ε_lo = (¼ + A3²μ²/(2k_c))/μ_lo`
/// and `γ1 > 0 ⟺ ε < ε_hi = √(k_a/2 − A2 − A3²/(2k_c)) − A1 − A2μ` (−∞ when the root's argument
/// is not positive; both infinite without the robust term, `k_c = 0`). Returns `(ε_lo, ε_hi,
/// A3²/(2k_c))`.
fn epsilon_range(a: &[f64; 4], sg: &ScalarGains) -> (f64, f64, f64) {
    let ScalarGains { k_a, k_c, mu_lo, mu_hi: mu } = *sg;
    let kc_term = if k_c > 0.0 { a[3] * a[3] / (2.0 * k_c) } else { f64::INFINITY };
    let eps_lo = (0.25 + if k_c > 0.0 { a[3] * a[3] * mu * mu / (2.0 * k_c) } else { f64::INFINITY }) / mu_lo;
    let room = k_a / 2.0 - a[2] - kc_term;
    let eps_hi = if room > 0.0 { room.sqrt() - a[1] - a[2] * mu } else { f64::NEG_INFINITY };
    (eps_lo, eps_hi, kc_term)
}

/// ε and `γ0…γ3` at it: when feasible, the ε of 399 equally spaced points inside
/// `(ε_lo, ε_hi)` that maximises `γ0 ε` (minimising `√(2V_f/ε) = √(A0²/(k_a γ0 ε))`); otherwise
/// `1.01 ε_lo` (1 when `ε_lo` is infinite), for the warnings.
fn choose_epsilon(
    a: &[f64; 4],
    sg: &ScalarGains,
    sigma_max: f64,
    (eps_lo, eps_hi): (f64, f64),
    feasible: bool,
) -> (f64, [f64; 4]) {
    if !feasible {
        let e = if eps_lo.is_finite() { eps_lo * 1.01 } else { 1.0 };
        return (e, gammas(a, sg, e, sigma_max));
    }
    let f = |e: f64| {
        let g = gammas(a, sg, e, sigma_max);
        g[0] * e
    };
    let (mut best, mut best_v) = (eps_lo, f64::NEG_INFINITY);
    for i in 1..400 {
        let e = eps_lo + (eps_hi - eps_lo) * i as f64 / 400.0;
        let v = f(e);
        if v > best_v {
            best = e;
            best_v = v;
        }
    }
    (best, gammas(a, sg, best, sigma_max))
}

/// What to change when no ε makes `γ1, γ2 > 0`: the robust term when `k_c = 0`, else the `k_a`
/// that would make `γ1 > 0` at `1.05 ε_lo`: `k_a ≥ 2(A2 + A3²/(2k_c) + (A1 + A2μ + 1.05 ε_lo)²)`.
fn infeasibility_warnings(
    a: &[f64; 4],
    sg: &ScalarGains,
    (kc_term, eps_lo): (f64, f64),
    gamma: &[f64; 4],
    warnings: &mut Vec<String>,
) {
    let ScalarGains { k_a, k_c, mu_hi: mu, .. } = *sg;
    if k_c <= 0.0 {
        warnings.push("k_c = 0: the certificate needs the robust term (k_c > 0)".into());
        return;
    }
    let need = 2.0 * (a[2] + kc_term + (a[1] + a[2] * mu + eps_lo * 1.05).powi(2));
    let fig = super::figure;
    if gamma[2] <= 0.0 {
        warnings.push(format!(
            "γ2 = {} ≤ 0 at the smallest admissible ε; ε must exceed {}",
            fig(gamma[2], 4),
            fig(eps_lo, 4)
        ));
    }
    warnings.push(format!(
        "γ1 = {} ≤ 0 for every ε > {} that makes γ2 > 0: raise k_a from {k_a} to at least {} N·m·s/rad (or lower μ, which shrinks A2 μ = {})",
        fig(gamma[1], 4),
        fig(eps_lo, 4),
        fig(need, 1),
        fig(a[2] * mu, 3)
    ));
}

/// The theorem is continuous-time: the fastest closed-loop mode `ω = (k_a + k_c min(e_bound,
/// 1)²)/σmin` must be slow against the rate; warns when `ωP > 1` (not realisable) or `ωP > 0.2`.
fn sampling_warning(sg: &ScalarGains, sigma_min: f64, e_bound: f64, dt: f64) -> Option<String> {
    let omega = (sg.k_a + sg.k_c * e_bound.min(1.0).powi(2)) / sigma_min;
    let ratio = omega * dt;
    if ratio > 1.0 {
        Some(format!(
            "the fastest closed-loop mode (≈ {omega:.0} rad/s = (k_a + k_c‖e‖²)/σmin) times the period {dt} s is {ratio:.2} > 1: these gains cannot be realised at {:.0} Hz",
            1.0 / dt
        ))
    } else if ratio > 0.2 {
        Some(format!(
            "the fastest closed-loop mode (≈ {omega:.0} rad/s) times the period is {ratio:.2} > 0.2: the sampled loop departs from the continuous-time theorem"
        ))
    } else {
        None
    }
}

/// Certifies gains: the chain of constants, ε chosen to minimise √(2V_f/ε), the verdict and
/// what to change when infeasible. `e0`, `es0` are the initial ‖e(0)‖ and ‖e_s(0)‖.
/// `c = [ρ11 b2 + (ρ12 + ρ13) b1² + ρ14, (ρ12 + ρ13) μ b1, ρ11 μ + ρ12 b1, μ ρ12]`, `A = c + d`,
/// `V_f = γ3/γ0`, `V0 = ½σmax‖e_s(0)‖² + ½ε‖e(0)‖²`, `‖e‖ ≤ √(2V_f/ε)`, `‖e_s‖ ≤ √(2V_f/σmin)`.
pub fn certify(
    mb: &ModelBounds,
    tb: &TrajectoryBounds,
    d: [f64; 4],
    gains: Gains,
    e0: f64,
    es0: f64,
    dt: f64,
) -> Certificate {
    let sg = ScalarGains::of(&gains);
    let mu = sg.mu_hi;
    let [r11, r12, r13, r14] = [mb.rho11, mb.rho12, mb.rho13, mb.rho14];
    let (b1, b2) = (tb.b1, tb.b2);
    // The constants in outward-rounded interval arithmetic, kept at their upper ends: every
    // later step is monotone in them in the safe direction (`gammas_verified`).
    let p = Interval::point;
    let r1213 = p(r12) + p(r13);
    let c = [
        (p(r11) * p(b2) + r1213 * p(b1).sqr() + p(r14)).hi(),
        (r1213 * p(mu) * p(b1)).hi(),
        (p(r11) * p(mu) + p(r12) * p(b1)).hi(),
        (p(mu) * p(r12)).hi(),
    ];
    let a = [0, 1, 2, 3].map(|i| (p(c[i]) + p(d[i])).hi());
    let mut warnings = Vec::new();
    let (eps_lo, eps_hi, kc_term) = epsilon_range(&a, &sg);
    let admissible = eps_hi > eps_lo && eps_lo.is_finite();
    let (eps, gamma_rn) = choose_epsilon(&a, &sg, mb.sigma_max, (eps_lo, eps_hi), admissible);
    // The verdict on the verified γ's at the chosen ε (round-to-nearest only picked ε).
    let gamma_v = gammas_verified(&a, &sg, eps, mb.sigma_max);
    let feasible = admissible && gamma_v[1] > 0.0 && gamma_v[2] > 0.0 && gamma_v[0] > 0.0;
    if admissible && !feasible {
        warnings.push(format!(
            "γ1, γ2 > 0 only in round-to-nearest: outward rounded at ε = {eps:.6e} they are {:.3e}, {:.3e} (the gains are at the edge of the admissible set)",
            gamma_v[1], gamma_v[2]
        ));
    }
    let gamma = if feasible { gamma_v } else { gamma_rn };
    if !admissible {
        infeasibility_warnings(&a, &sg, (kc_term, eps_lo), &gamma, &mut warnings);
    }
    let v_f = if feasible { (p(gamma[3]) / p(gamma[0])).hi() } else { f64::INFINITY };
    let v0 = (p(mb.sigma_max) * p(es0).sqr() + p(eps) * p(e0).sqr()).mul_f(0.5).hi();
    let e_bound = (p(v_f).mul_f(2.0) / p(eps)).sqrt().hi();
    let es_bound = if mb.sigma_min > 0.0 { (p(v_f).mul_f(2.0) / p(mb.sigma_min)).sqrt().hi() } else { f64::INFINITY };
    if mb.sigma_min <= 0.0 {
        warnings.push(
            "no positive lower bound of σmin(M) over Ψ was found: ‖e_s‖ is not bounded by the certificate".into(),
        );
    }
    if !mb.guaranteed {
        warnings.push("the model bounds are estimates (sampling with refinement and a margin), not guaranteed".into());
    }
    if feasible && mb.sigma_min > 0.0 {
        warnings.extend(sampling_warning(&sg, mb.sigma_min, e_bound, dt));
    }
    Certificate {
        rho: [r11, r12, r13, r14],
        c,
        d,
        a,
        gamma,
        epsilon: eps,
        epsilon_range: if feasible { (eps_lo, eps_hi) } else { (f64::NAN, f64::NAN) },
        v_f,
        v0,
        e_bound,
        es_bound,
        feasible,
        guaranteed: mb.guaranteed && feasible,
        sigma: (mb.sigma_min, mb.sigma_max),
        gains,
        b: [tb.b0, tb.b1, tb.b2],
        warnings,
    }
}

impl Certificate {
    /// `V(t) ≤ e^(−γ0 t)(V(0) − V_f) + V_f`.
    pub fn v_bound(&self, t: f64) -> f64 {
        v_bound_at(self.gamma[0], self.v_f, self.v0, t)
    }
    /// The envelope `‖e(t)‖ ≤ √(2V(t)/ε)` (rad).
    /// Re-bases the envelope on the errors actually present when the law takes over (a daemon
    /// that starts on a plant already in motion): V(0) = ½ σmax ‖e_s(0)‖² + ½ ε ‖e(0)‖², the
    /// bound of Theorem 1 for any initial state. Allocates nothing.
    pub fn set_initial_errors(&mut self, e0: f64, es0: f64) {
        let p = Interval::point;
        self.v0 = (p(self.sigma.1) * p(es0).sqr() + p(self.epsilon) * p(e0).sqr()).mul_f(0.5).hi();
    }

    /// The certified bound on ‖e(t)‖ at `t` (s) after activation.
    pub fn envelope(&self, t: f64) -> f64 {
        envelope_at(self.gamma[0], self.v_f, self.v0, self.epsilon, t)
    }
}

/// Gain design: the gains within the limits that reach `e_target` with the smallest feedback
/// torque at the bound, `(k_a + k_c e²) ‖e_s‖`. Searches μ and k_c on log grids and, for each,
/// the smallest k_a by bisection.
pub fn design(
    mb: &ModelBounds,
    tb: &TrajectoryBounds,
    d: [f64; 4],
    e_target: f64,
    limits: ScalarGains,
    e0: f64,
    es0: f64,
    dt: f64,
    n: usize,
) -> Option<Certificate> {
    let logspace = |lo: f64, hi: f64, k: usize| -> Vec<f64> {
        (0..k).map(|i| lo * (hi / lo).powf(i as f64 / (k - 1).max(1) as f64)).collect()
    };
    let realisable = |c: &Certificate| !c.warnings.iter().any(|w| w.contains("cannot be realised"));
    // Beyond k_a = σmin/P the fastest mode cannot be realised at the rate.
    let ka_hi = limits.k_a.min(if mb.sigma_min > 0.0 { 0.9 * mb.sigma_min / dt } else { limits.k_a });
    let mut best: Option<(f64, Certificate)> = None;
    for mu in logspace(0.05, limits.mu_hi.max(0.06), 24) {
        for k_c in logspace(1.0, limits.k_c.max(1.1), 12) {
            let ok = |k_a: f64| {
                let c = certify(mb, tb, d, Gains::scalar(k_a, k_c, mu, n), e0, es0, dt);
                (c.feasible && c.e_bound <= e_target && realisable(&c), c)
            };
            let (score, c) = if e_target.is_finite() {
                if !ok(ka_hi).0 {
                    continue;
                }
                let (mut lo, mut hi) = (1e-3f64, ka_hi);
                for _ in 0..50 {
                    let mid = (lo * hi).sqrt();
                    if ok(mid).0 { hi = mid } else { lo = mid }
                }
                let (_, c) = ok(hi);
                ((hi + k_c * e_target * e_target) * c.es_bound, c)
            } else {
                // No target: the smallest bound among realisable gains.
                let mut found: Option<Certificate> = None;
                for k_a in logspace(1.0, ka_hi.max(1.1), 24) {
                    let (good, c) = ok(k_a);
                    if good && found.as_ref().is_none_or(|f| c.e_bound < f.e_bound) {
                        found = Some(c);
                    }
                }
                match found {
                    Some(c) => (c.e_bound, c),
                    None => continue,
                }
            };
            if best.as_ref().is_none_or(|(s, _)| score < *s) {
                best = Some((score, c));
            }
        }
    }
    best.map(|(_, c)| c)
}
