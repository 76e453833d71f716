//! The sampled loop linearised along the trajectory, exactly discretised with its hold, for a
//! common quadratic Lyapunov function and an invariant ellipsoid (DERIVATION.md §12, "The
//! linearised sampled loop and an invariant ellipsoid"): an estimate by sampling, not a
//! certificate. This program writes the loop's matrices at sampled plants and times as JSON;
//! `daemon/examples/sampled_lmi.py` solves the LMIs (cvxpy).
//!
//! Around `q_d(t_k)` with the plant `Θ` the arm is `M ë + D_v ė + S_q e = T_k − ID(q_d(t); Θ) − f − d`
//! (`S_q = ∂ID/∂q`, `D_v = ∂ID/∂q̇` at `(q_d, q̇_d, q̈_d; Θ)`, `M = M(q_d; Θ)`, central differences),
//! and the law's torque of sample `k` is `T_k = T_0(t_k) − F x_k − F n_k` with
//! `F = −∂T/∂(e, ė)` of the law as implemented (`K_a Λ + C0 Λ`, `K_a + M0 Λ`) and `x = (e, ė)`.
//! The torque of sample `k` acts from `t_k + D` to `t_{k+1} + D` (`D = h − P`, `h` the certificate's
//! hold). Over one period, with `ξ_k = (x_k, u_{k−1})`, `u_k = −F x_k`:
//! `ξ_{k+1} = A_cl ξ_k + [Γ_w; 0] w_k + [−Γ_0; −I] ν_k`, `A_cl = [[Φ − Γ_0 F, Γ_1], [−F, 0]]`,
//! `Φ = e^{AP}`, `Γ_0 = ∫_0^{P−D} e^{As} ds B`, `Γ_1 = e^{A(P−D)} ∫_0^D e^{As} ds B`,
//! `Γ_w = ∫_0^P e^{As} ds B` (`A = [[0, I], [−M⁻¹S_q, −M⁻¹D_v]]`, `B = [0; M⁻¹]`), `w` the torque
//! the linear loop does not see (`ℓ_p = ID(q_d; Θ0) − ID(q_d; Θ)`, the held feedforward's change,
//! friction, disturbance), `ν = F n` the sensor noise through the law.
//!
//! Per vertex it also writes the frozen loop's steady state under `ℓ_p(t_k)`,
//! `ξ* = (I − A_cl)⁻¹ [Γ_w; 0] ℓ_p(t_k)`, and its change over one period, so that the LMI can
//! be posed around it (the quasi-static coordinates of `quasi_static.rs`).
//!
//! `cargo run --release -p rmcd --example sampled_lmi -- scenario.toml out.json`; `RMC_LMI_PLANTS`
//! (uniform draws beside Ψ's two corners and centre, default 12), `RMC_LMI_TIMES` (samples of
//! the trajectory, default 40), `RMC_LMI_D` (another `D`, s), `RMC_LMI_TUBE` (a tube radius in
//! rad: each time also linearised at a random vertex of the tube, default none), `RMC_LMI_KA`,
//! `RMC_LMI_MU` (comma-separated per-joint gains in place of the scenario's),
//! `RMC_LMI_FOLLOW_FRICTION` (the plant's friction at `q̇_d` in `ℓ_p`, its slope in `D_v`, only
//! the remainder over `|ė_i| ≤ RMC_LMI_VR` rad/s, default 0.2, as an input).
//!
//! With `RMC_LMI_X=x.json` (an ellipsoid `sampled_lmi.py --save-x` found on this program's
//! output with the same settings) it also steps the **arm itself** one period from states on the
//! ellipsoid's boundary, at every plant and time (a falsification test of the linearisation, not
//! a proof): the plant's own `M(q)q̈ + C q̇ + G + f(q̇) + d = T` (RK4), the torque of `t_{k−1}`
//! until `t_k + D` and then the law's torque at the state with sensor noise (robust term
//! included, clipped to the limits), friction as the plant has it, the disturbance at `±δ`. It
//! reports the largest `(ξ_{k+1} − c_{k+1})ᵀX(ξ_{k+1} − c_{k+1})` (≤ 1 where the ellipsoid holds
//! for the arm; `c` the steady state of `--quasi-static`, else 0): the boundary sampled by
//! `RMC_LMI_DIRS` random directions (default 48) plus the whitened loop's leading singular
//! directions and each `±e_i`'s extreme, then a local search from the worst.
//!
//! With `RMC_LMI_X` and `RMC_LMI_SEARCH=S` it searches Ψ's corners instead (coordinate ascent,
//! at most `S` sweeps, from the worst of the plants above) for the plant whose arm leaves the
//! ellipsoid most, and writes the plants it found to OUT.json; `RMC_LMI_EXTRA_PLANTS=file` adds
//! such plants to the vertices. `RMC_LMI_AFFINE=j:N` writes the vertices of Ψ's affine model
//! instead (coordinate `j` cut into `N` boxes; [`AffineLayout`]) for `sampled_lmi.py --robust`.
use nalgebra::{DMatrix, DVector};
use rmc_control::Controller;
use rmc_dynamics::JointVector;
use serde_json::json;

mod sampling;

fn env_f(name: &str) -> Option<f64> {
    std::env::var(name).ok().and_then(|v| v.parse().ok())
}

fn env_list(name: &str, n: usize) -> anyhow::Result<Option<Vec<f64>>> {
    let Ok(v) = std::env::var(name) else { return Ok(None) };
    let xs: Vec<f64> = v.split(',').map(|x| x.trim().parse::<f64>()).collect::<Result<_, _>>()?;
    match xs.len() {
        1 => Ok(Some(vec![xs[0]; n])),
        k if k == n => Ok(Some(xs)),
        k => Err(anyhow::anyhow!("{name}: {k} values, expected 1 or {n}")),
    }
}

fn rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows()).map(|i| m.row(i).iter().copied().collect()).collect()
}

/// `(e^{Aτ}, ∫_0^τ e^{As} ds B)` from the exponential of `[[A, B], [0, 0]] τ`.
fn zoh(a: &DMatrix<f64>, b: &DMatrix<f64>, tau: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (nx, nu) = (a.nrows(), b.ncols());
    let mut big = DMatrix::<f64>::zeros(nx + nu, nx + nu);
    big.view_mut((0, 0), (nx, nx)).copy_from(&(a * tau));
    big.view_mut((0, nx), (nx, nu)).copy_from(&(b * tau));
    let e = big.exp();
    (e.view((0, 0), (nx, nx)).into_owned(), e.view((0, nx), (nx, nu)).into_owned())
}

/// `∂ID/∂q` and `∂ID/∂q̇` at `(q, q̇, q̈)` by central differences.
fn id_jacobians(
    m: &rmc_dynamics::Model,
    ws: &mut rmc_dynamics::Workspace,
    q: &JointVector,
    qd: &JointVector,
    qdd: &JointVector,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = m.dof();
    let h = 1e-6;
    let (mut sq, mut dv) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
    for j in 0..n {
        let (mut qa, mut qb) = (*q, *q);
        qa[j] += h;
        qb[j] -= h;
        let d = (rmc_dynamics::rnea(m, ws, &qa, qd, qdd) - rmc_dynamics::rnea(m, ws, &qb, qd, qdd)) / (2.0 * h);
        let (mut va, mut vb) = (*qd, *qd);
        va[j] += h;
        vb[j] -= h;
        let g = (rmc_dynamics::rnea(m, ws, q, &va, qdd) - rmc_dynamics::rnea(m, ws, q, &vb, qdd)) / (2.0 * h);
        for i in 0..n {
            sq[(i, j)] = d[i];
            dv[(i, j)] = g[i];
        }
    }
    (sq, dv)
}

/// One vertex: the plant `u` linearised at `q` (on or near `q_d(t_k)`) at sample `k`.
struct Vertex {
    a_cl: DMatrix<f64>,
    g_w: DMatrix<f64>,
    g_0: DMatrix<f64>,
    xi_star: DVector<f64>,
    /// `ℓ_p(t_k)` (with the friction at `q̇_d` when followed).
    lp: JointVector,
}

/// An ellipsoid `{(ξ − c)ᵀX(ξ − c) ≤ 1}` of `sampled_lmi.py --save-x`, `X` in the state's own
/// units (rad, rad/s, N·m), `L` its Cholesky factor (`X = LLᵀ`), with `L⁻ᵀ` and `X⁻¹`.
struct Ellipsoid {
    l: DMatrix<f64>,
    lt_inv: DMatrix<f64>,
    x_inv: DMatrix<f64>,
    quasi_static: bool,
}

/// Where one period of the arm is stepped: the plant, its friction, the sample `k`, the period
/// `P`, the torque's delay `D` within it, the bounds (noise, disturbance, limits).
struct Step<'a> {
    plant: &'a rmc_dynamics::Model,
    fr: &'a rmc_plant_sim::Friction,
    k: u64,
    p: f64,
    dl: f64,
    pb: &'a rmc_control::certificate::tube::PlantBounds,
    n: usize,
}

/// What the arm stepped from the boundary gave: the largest `V_{k+1}` and `‖e_{k+1}‖`, the states
/// stepped, those that ended above 1, and those that needed a torque beyond a limit.
#[derive(Default)]
struct Worst {
    v: f64,
    e: f64,
    states: usize,
    above: usize,
    /// States whose new torque `T_k` (the law's at the state) is beyond a limit.
    clipped: usize,
    /// States whose held torque `T_0(t_{k−1}) + u_{k−1}` is beyond a limit (the ellipsoid's
    /// `u` extent is not what the law sends: `u_{k−1} = −F x_{k−1}` for a state inside).
    clipped_held: usize,
}

impl Worst {
    fn merge(&mut self, o: Worst) {
        self.v = self.v.max(o.v);
        self.e = self.e.max(o.e);
        self.states += o.states;
        self.above += o.above;
        self.clipped += o.clipped;
        self.clipped_held += o.clipped_held;
    }
}

impl std::fmt::Display for Worst {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "max V_(k+1) {:.4} (≤ 1 inside), {} of {} stepped states above 1; the law's torque beyond a limit at {} (the held one at {}); max ‖e_(k+1)‖ {:.4} rad",
            self.v, self.above, self.states, self.clipped, self.clipped_held, self.e
        )
    }
}

impl Ellipsoid {
    fn load(path: &str, n: usize) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("{path}: {e}"))?;
        let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{path}: {e}"))?;
        let rows = v["x_phys"].as_array().ok_or_else(|| anyhow::anyhow!("{path}: no `x_phys` (a 3n × 3n matrix)"))?;
        let m = 3 * n;
        anyhow::ensure!(rows.len() == m, "{path}: `x_phys` has {} rows, expected {m} (3 × {n} joints)", rows.len());
        let mut x = DMatrix::zeros(m, m);
        for (i, r) in rows.iter().enumerate() {
            let r = r
                .as_array()
                .filter(|r| r.len() == m)
                .ok_or_else(|| anyhow::anyhow!("{path}: `x_phys` row {i}: expected {m} numbers"))?;
            for (j, c) in r.iter().enumerate() {
                x[(i, j)] = c
                    .as_f64()
                    .filter(|c| c.is_finite())
                    .ok_or_else(|| anyhow::anyhow!("{path}: `x_phys`[{i}][{j}]: not a finite number"))?;
            }
        }
        let x = (&x + x.transpose()) * 0.5;
        let chol = x.cholesky().ok_or_else(|| anyhow::anyhow!("{path}: `x_phys` is not positive definite"))?;
        let (l, x_inv) = (chol.l(), chol.inverse());
        let lt_inv = l.transpose().try_inverse().ok_or_else(|| anyhow::anyhow!("{path}: `x_phys` is singular"))?;
        let quasi_static = v["quasi_static"].as_bool().unwrap_or(false);
        Ok(Ellipsoid { l, lt_inv, x_inv, quasi_static })
    }

    /// The worst `V_{k+1}` of the arm stepped from the boundary at `at` (`vs`: the vertices at
    /// `k − 1`, `k`, `k + 1`, for the centres `c_k = (x*_k, −F_{k−1}x*_{k−1})`).
    fn worst_step(
        &self,
        at: &Step,
        ws: &mut rmc_dynamics::Workspace,
        law: &mut rmc_control::PaperLaw,
        vs: [&Vertex; 3],
        n_dirs: usize,
        unit: &mut impl FnMut() -> f64,
    ) -> Worst {
        let n = at.n;
        let m = 3 * n;
        let centre = |a: &Vertex, b: &Vertex| -> DVector<f64> {
            if !self.quasi_static {
                return DVector::zeros(m);
            }
            let mut c = a.xi_star.clone();
            c.rows_mut(2 * n, n).copy_from(&b.xi_star.rows(2 * n, n));
            c
        };
        let (c_k, c_next) = (centre(vs[1], vs[0]), centre(vs[2], vs[1]));
        // ξ = c + L⁻ᵀz on the boundary for ‖z‖ = 1.
        let (lt_inv, x_inv) = (&self.lt_inv, &self.x_inv);
        let mut dirs: Vec<DVector<f64>> =
            (0..n_dirs).map(|_| DVector::from_fn(m, |_, _| gauss(unit)).normalize()).collect();
        let w = self.l.transpose() * &vs[1].a_cl * lt_inv;
        let svd = w.svd(false, true);
        if let Some(vt) = svd.v_t {
            let mut order: Vec<usize> = (0..svd.singular_values.len()).collect();
            order.sort_by(|&i, &j| svd.singular_values[j].total_cmp(&svd.singular_values[i]));
            for &i in order.iter().take(3) {
                let d = vt.row(i).transpose();
                dirs.push(-&d);
                dirs.push(d);
            }
        }
        for i in 0..n {
            // ξ − c = X⁻¹eᵢ/√(X⁻¹)ᵢᵢ: z = Lᵀ(ξ − c).
            let d = self.l.transpose() * x_inv.column(i) / x_inv[(i, i)].sqrt();
            dirs.push(-&d);
            dirs.push(d);
        }
        let signs = |unit: &mut dyn FnMut() -> f64| -> Vec<f64> {
            (0..3 * n).map(|_| if unit() < 0.5 { -1.0 } else { 1.0 }).collect()
        };
        let mut out = Worst::default();
        let mut best: Option<(f64, DVector<f64>, Vec<f64>)> = None;
        let mut eval = |z: &DVector<f64>, s: &[f64], out: &mut Worst, law: &mut rmc_control::PaperLaw| -> f64 {
            let xi = &c_k + lt_inv * z;
            let (next, [clipped_held, clipped]) = step_arm(at, ws, law, &xi, s);
            let d = &next - &c_next;
            let v = (self.l.transpose() * &d).norm_squared();
            out.v = out.v.max(v);
            out.e = out.e.max(next.rows(0, n).norm());
            out.states += 1;
            out.above += usize::from(v > 1.0);
            out.clipped += usize::from(clipped);
            out.clipped_held += usize::from(clipped_held);
            v
        };
        for z in &dirs {
            let s = signs(unit);
            let v = eval(z, &s, &mut out, law);
            if best.as_ref().is_none_or(|b| v > b.0) {
                best = Some((v, z.clone(), s));
            }
        }
        // A local search from the worst: perturb the direction, flip an input's sign.
        if let Some((mut bv, mut bz, mut bs)) = best {
            for t in 0..24 {
                let mut z = &bz + DVector::from_fn(m, |_, _| 0.15 * gauss(unit));
                z.normalize_mut();
                let mut s = bs.clone();
                if t % 2 == 1 {
                    let j = ((unit() * s.len() as f64) as usize).min(s.len() - 1);
                    s[j] = -s[j];
                }
                let v = eval(&z, &s, &mut out, law);
                if v > bv {
                    (bv, bz, bs) = (v, z, s);
                }
            }
        }
        out
    }
}

/// A standard normal number (Box–Muller) from the uniform stream.
fn gauss(unit: &mut impl FnMut() -> f64) -> f64 {
    let (a, b) = (unit().max(1e-300), unit());
    (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
}

/// One period of the arm from `ξ = (e, ė, u_{k−1})` at `t_k`:
/// `M(q)q̈ + C(q, q̇)q̇ + G(q) + f(q̇) + d = T` with `T = T_0(t_{k−1}) + u_{k−1}` until `t_k + D`,
/// then `T_k`, the law's torque at `(q + n_q, q̇ + n_v)` (`T_0(t) = T(q_d(t), q̇_d(t))`, both
/// clipped to `±τ_max`); `s` the signs of `n_q`, `n_v` and `d = ±δ`. RK4, 8 substeps a piece.
/// Returns `ξ_{k+1} = (e, ė at t_{k+1}, T_k − T_0(t_k))` and whether the held torque and `T_k`
/// were clipped.
fn step_arm(
    at: &Step,
    ws: &mut rmc_dynamics::Workspace,
    law: &mut rmc_control::PaperLaw,
    xi: &DVector<f64>,
    s: &[f64],
) -> (DVector<f64>, [bool; 2]) {
    let (n, k, pb) = (at.n, at.k, at.pb);
    let (dp, dk) = (law.desired(k - 1), law.desired(k));
    let (mut q, mut v) = (dk.q, dk.qd);
    let (mut nq, mut nv, mut d) = (JointVector::zeros(), JointVector::zeros(), JointVector::zeros());
    let mut u_prev = JointVector::zeros();
    for i in 0..n {
        q[i] += xi[i];
        v[i] += xi[n + i];
        u_prev[i] = xi[2 * n + i];
        nq[i] = s[i] * pb.n_q[i];
        nv[i] = s[n + i] * pb.n_v[i];
        d[i] = s[2 * n + i] * pb.delta[i];
    }
    let t0_prev = law.torque(k - 1, &dp.q, &dp.qd);
    let t0 = law.torque(k, &dk.q, &dk.qd);
    let clip = |t: JointVector| {
        let (mut t, mut clipped) = (t, false);
        for i in 0..n {
            let lim = pb.tau_max[i];
            clipped |= t[i].abs() > lim;
            t[i] = t[i].clamp(-lim, lim);
        }
        (t, clipped)
    };
    let (held, clipped_held) = clip(t0_prev + u_prev);
    let (t_k, clipped) = clip(law.torque(k, &(q + nq), &(v + nv)));
    let mut acc = |q: &JointVector, v: &JointVector, tau: &JointVector| {
        rmc_dynamics::forward_dynamics(at.plant, ws, q, v, &(tau - at.fr.torque(v) - d))
    };
    for (tau, span) in [(held, at.dl), (t_k, at.p - at.dl)] {
        if span <= 0.0 {
            continue;
        }
        let h = span / 8.0;
        for _ in 0..8 {
            let a1 = acc(&q, &v, &tau);
            let (q2, v2) = (q + v * (h / 2.0), v + a1 * (h / 2.0));
            let a2 = acc(&q2, &v2, &tau);
            let (q3, v3) = (q + v2 * (h / 2.0), v + a2 * (h / 2.0));
            let a3 = acc(&q3, &v3, &tau);
            let (q4, v4) = (q + v3 * h, v + a3 * h);
            let a4 = acc(&q4, &v4, &tau);
            q += (v + v2 * 2.0 + v3 * 2.0 + v4) * (h / 6.0);
            v += (a1 + a2 * 2.0 + a3 * 2.0 + a4) * (h / 6.0);
        }
    }
    let dn = law.desired(k + 1);
    let mut next = DVector::zeros(3 * n);
    for i in 0..n {
        next[i] = q[i] - dn.q[i];
        next[n + i] = v[i] - dn.qd[i];
        next[2 * n + i] = t_k[i] - t0[i];
    }
    (next, [clipped_held, clipped])
}

/// Plants written by a search (`{"plants": [{"u": [...], "friction": f}, ...]}`), `k` unit
/// coordinates each.
fn load_plants(path: &str, k: usize) -> anyhow::Result<Vec<PlantAt>> {
    let text = std::fs::read_to_string(path).map_err(|e| anyhow::anyhow!("{path}: {e}"))?;
    let v: serde_json::Value = serde_json::from_str(&text).map_err(|e| anyhow::anyhow!("{path}: {e}"))?;
    let list = v["plants"].as_array().ok_or_else(|| anyhow::anyhow!("{path}: no `plants` list"))?;
    let unit = |x: &serde_json::Value, what: &str| -> anyhow::Result<f64> {
        x.as_f64()
            .filter(|x| (0.0..=1.0).contains(x))
            .ok_or_else(|| anyhow::anyhow!("{path}: {what}: expected a number in [0, 1]"))
    };
    list.iter()
        .enumerate()
        .map(|(i, pl)| {
            let u = pl["u"]
                .as_array()
                .filter(|u| u.len() == k)
                .ok_or_else(|| anyhow::anyhow!("{path}: plants[{i}].u: expected {k} unit coordinates"))?;
            let u =
                u.iter().enumerate().map(|(j, x)| unit(x, &format!("plants[{i}].u[{j}]"))).collect::<Result<_, _>>()?;
            Ok((u, unit(&pl["friction"], &format!("plants[{i}].friction"))?))
        })
        .collect()
}

/// A plant: its unit coordinates in Ψ and its friction factor's coordinate in `[0, 1]`.
type PlantAt = (Vec<f64>, f64);

/// The plants of Ψ's affine model in its unit coordinates `δ = 2u − 1` (and the friction
/// factor's), for `sampled_lmi.py --robust`: the coordinate `split` cut into `boxes` equal
/// boxes; per box its centre `c` (every other coordinate at ½), then for each coordinate `j` (Ψ's
/// `k`, then the friction's) the two plants with `j` at the low and the high end of the box (of
/// `[0, 1]` for the others) and the rest at `c`, then `corners` random corners of the box (to
/// measure the affine model's miss). So `[Ā B̄](δ) ≈ G(c) + Σ_j δ_j (G(hi_j) − G(lo_j))/2`.
struct AffineLayout {
    split: usize,
    boxes: usize,
    k: usize,
    corners: usize,
}

impl AffineLayout {
    /// `j:N` (coordinate `j` of Ψ's `k` in `N` boxes; `N = 1` no split).
    fn parse(spec: &str, k: usize, corners: usize) -> anyhow::Result<Self> {
        let err = || anyhow::anyhow!("RMC_LMI_AFFINE={spec}: expected `j:N`, j < {k} a coordinate of Ψ, N ≥ 1 boxes");
        let (j, nb) = spec.split_once(':').ok_or_else(err)?;
        let (split, boxes): (usize, usize) =
            (j.trim().parse().map_err(|_| err())?, nb.trim().parse().map_err(|_| err())?);
        anyhow::ensure!(split < k && boxes >= 1, err());
        Ok(AffineLayout { split, boxes, k, corners })
    }

    /// Plants per box: the centre, two per coordinate, the corners.
    fn per_box(&self) -> usize {
        1 + 2 * (self.k + 1) + self.corners
    }

    /// The plants, and per box the corners' `δ` (Ψ's `k` coordinates, then the friction's).
    fn plants(&self, unit: &mut impl FnMut() -> f64) -> (Vec<PlantAt>, Vec<Vec<Vec<f64>>>) {
        let (mut out, mut deltas) = (Vec::new(), Vec::new());
        for b in 0..self.boxes {
            let (lo, hi) = (b as f64 / self.boxes as f64, (b + 1) as f64 / self.boxes as f64);
            let mut centre = vec![0.5; self.k];
            centre[self.split] = 0.5 * (lo + hi);
            out.push((centre.clone(), 0.5));
            for j in 0..=self.k {
                for end in [0, 1] {
                    let (mut u, mut f) = (centre.clone(), 0.5);
                    let at = |a: f64, b: f64| if end == 0 { a } else { b };
                    if j == self.split {
                        u[j] = at(lo, hi);
                    } else if j < self.k {
                        u[j] = at(0.0, 1.0);
                    } else {
                        f = at(0.0, 1.0);
                    }
                    out.push((u, f));
                }
            }
            let mut box_deltas = Vec::new();
            for _ in 0..self.corners {
                let delta: Vec<f64> = (0..=self.k).map(|_| if unit() < 0.5 { -1.0 } else { 1.0 }).collect();
                let mut u: Vec<f64> = delta[..self.k].iter().map(|d| 0.5 * (1.0 + d)).collect();
                u[self.split] = if delta[self.split] < 0.0 { lo } else { hi };
                out.push((u, 0.5 * (1.0 + delta[self.k])));
                box_deltas.push(delta);
            }
            deltas.push(box_deltas);
        }
        (out, deltas)
    }
}

/// An adversarial search over Ψ's corners for the plant whose arm leaves the ellipsoid most:
/// from the worst of `start`, coordinate ascent: each coordinate (and the friction's) in turn set
/// to the other end of its range, kept where the largest `V_{k+1}` of `arm` grows; at most
/// `sweeps` sweeps, fewer when one changes nothing. Returns the start's worst and each sweep's
/// best, `(u, f, max V_{k+1})`.
fn search_plants(
    start: &[PlantAt],
    sweeps: usize,
    arm: &mut impl FnMut(&[f64], f64) -> anyhow::Result<Worst>,
) -> anyhow::Result<Vec<(Vec<f64>, f64, f64)>> {
    let mut best: Option<(Vec<f64>, f64, f64)> = None;
    for (i, (u, f)) in start.iter().enumerate() {
        let w = arm(u, *f)?;
        eprintln!("  start plant {}/{}: {w}", i + 1, start.len());
        if best.as_ref().is_none_or(|b| w.v > b.2) {
            best = Some((u.clone(), *f, w.v));
        }
    }
    let Some(mut best) = best else { anyhow::bail!("no plant to start the search from") };
    let mut found = vec![best.clone()];
    let k = best.0.len();
    for sweep in 0..sweeps {
        let before = best.2;
        for j in 0..=k {
            let (mut u, mut f) = (best.0.clone(), best.1);
            // The other end of the range (from inside: the farther end).
            let flip = |x: f64| if x < 0.5 { 1.0 } else { 0.0 };
            if j < k {
                u[j] = flip(u[j]);
            } else {
                f = flip(f);
            }
            let w = arm(&u, f)?;
            if w.v > best.2 {
                best = (u, f, w.v);
            }
        }
        eprintln!("  sweep {}/{sweeps}: max V_(k+1) {:.5} (was {before:.5})", sweep + 1, best.2);
        found.push(best.clone());
        if best.2 <= before {
            break;
        }
    }
    Ok(found)
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [path, out] = args.as_slice() else {
        anyhow::bail!("usage: sampled_lmi SCENARIO.toml OUT.json");
    };
    let sampling::Loaded { s, traj, nominal, pb, hold, span, n, p } = sampling::load(path)?;
    let dl = env_f("RMC_LMI_D").unwrap_or(hold - p);
    anyhow::ensure!((0.0..p).contains(&dl), "D = {dl} s: this measurement covers 0 ≤ D < P = {p} s");
    let mut gains = rmcd::setup::gains(&s);
    if let Some(k) = env_list("RMC_LMI_KA", n)? {
        for i in 0..n {
            gains.k_a[i] = k[i];
        }
    }
    if let Some(m) = env_list("RMC_LMI_MU", n)? {
        for i in 0..n {
            gains.mu[i] = m[i];
        }
    }
    let (k_a, mu): (Vec<f64>, Vec<f64>) =
        (gains.k_a.iter().take(n).copied().collect(), gains.mu.iter().take(n).copied().collect());
    let k_c: Vec<f64> = gains.k_c.iter().take(n).copied().collect();
    let mut law = rmc_control::PaperLaw::new(nominal.clone(), rmc_control::Reference::Online(traj.clone()), p, gains);
    let n_plants: usize = env_f("RMC_LMI_PLANTS").map_or(12, |x| x as usize);
    let n_times: usize = env_f("RMC_LMI_TIMES").map_or(40, |x| x as usize);
    let tube = env_f("RMC_LMI_TUBE");
    let mut unit = sampling::unit_stream();
    // Each plant: its unit coordinates in Ψ and its friction factor's coordinate in [0, 1] (low
    // and high on Ψ's corners, nominal at its centre; on the draws `None`, drawn uniformly when
    // the plant's turn comes, so that the stream — and every figure of DERIVATION.md §12 — stays
    // as it was; then any of RMC_LMI_EXTRA_PLANTS, the output of a search).
    let mut plants: Vec<(Vec<f64>, Option<f64>)> = sampling::plants(&s.psi, n_plants, &mut unit)
        .into_iter()
        .enumerate()
        .map(|(i, u)| (u, [Some(0.0), Some(1.0), Some(0.5)].get(i).copied().flatten()))
        .collect();
    if let Ok(path) = std::env::var("RMC_LMI_EXTRA_PLANTS") {
        plants.extend(load_plants(&path, s.psi.dimension())?.into_iter().map(|(u, f)| (u, Some(f))));
    }
    // RMC_LMI_AFFINE=j:N: instead, the plants of Ψ's affine model for `sampled_lmi.py --robust`.
    let affine = match std::env::var("RMC_LMI_AFFINE") {
        Ok(spec) => {
            let corners = env_f("RMC_LMI_AFFINE_CORNERS").map_or(10, |x| x as usize);
            let layout = AffineLayout::parse(&spec, s.psi.dimension(), corners)?;
            let (p, deltas) = layout.plants(&mut unit);
            plants = p.into_iter().map(|(u, f)| (u, Some(f))).collect();
            Some((layout, deltas))
        }
        Err(_) => None,
    };
    let mut ws = rmc_dynamics::Workspace::new();
    let steps = (span / p).floor() as u64;
    // F = −∂T/∂(e, ė) of the law at sample k (linear in the state at e = 0: the robust term is cubic).
    let mut feedback = |k: u64| -> DMatrix<f64> {
        let d = law.desired(k);
        let h = 1e-6;
        let mut f = DMatrix::zeros(n, 2 * n);
        for j in 0..n {
            for (col, pos) in [(j, true), (n + j, false)] {
                let (mut qa, mut qb, mut va, mut vb) = (d.q, d.q, d.qd, d.qd);
                if pos {
                    qa[j] += h;
                    qb[j] -= h;
                } else {
                    va[j] += h;
                    vb[j] -= h;
                }
                let t = (law.torque(k, &qa, &va) - law.torque(k, &qb, &vb)) / (2.0 * h);
                for i in 0..n {
                    f[(i, col)] = -t[i];
                }
            }
        }
        f
    };
    let mut vertices: Vec<Vertex> = Vec::new();
    // With RMC_LMI_FOLLOW_FRICTION the plant's friction at q̇_d is part of ℓ_p (smooth along the
    // trajectory: Gaz's sigmoids, the damping), its slope there part of D_v, and only its
    // linearisation's remainder over |ė_i| ≤ v_r (RMC_LMI_VR, default 0.2 rad/s) is an input.
    let follow = std::env::var("RMC_LMI_FOLLOW_FRICTION").is_ok();
    let v_r = env_f("RMC_LMI_VR").unwrap_or(0.2);
    let fr_at = |fr: &rmc_plant_sim::Friction, qd: &JointVector| -> (JointVector, JointVector) {
        let h = 1e-6;
        let (mut slope, t0) = (JointVector::zeros(), fr.torque(qd));
        for j in 0..n {
            let (mut a, mut b) = (*qd, *qd);
            a[j] += h;
            b[j] -= h;
            slope[j] = (fr.torque(&a)[j] - fr.torque(&b)[j]) / (2.0 * h);
        }
        (t0, slope)
    };
    let vertex_at = |plant: &rmc_dynamics::Model,
                     fr: &rmc_plant_sim::Friction,
                     ws: &mut rmc_dynamics::Workspace,
                     k: u64,
                     q: &JointVector,
                     f: &DMatrix<f64>|
     -> Option<Vertex> {
        let d = traj.sample(k as f64 * p);
        let minv = sampling::inverse_inertia(plant, ws, q)?;
        let (sq, mut dv) = id_jacobians(plant, ws, q, &d.qd, &d.qdd);
        let (f_d, f_slope) = fr_at(fr, &d.qd);
        if follow {
            for j in 0..n {
                dv[(j, j)] += f_slope[j];
            }
        }
        let mut a = DMatrix::<f64>::zeros(2 * n, 2 * n);
        a.view_mut((0, n), (n, n)).copy_from(&DMatrix::identity(n, n));
        a.view_mut((n, 0), (n, n)).copy_from(&(-&minv * &sq));
        a.view_mut((n, n), (n, n)).copy_from(&(-&minv * &dv));
        let mut b = DMatrix::<f64>::zeros(2 * n, n);
        b.view_mut((n, 0), (n, n)).copy_from(&minv);
        let (phi, g_w) = zoh(&a, &b, p);
        let (phi_a, g_0) = zoh(&a, &b, p - dl);
        let (_, g_d) = zoh(&a, &b, dl);
        let g_1 = &phi_a * g_d;
        let mut a_cl = DMatrix::<f64>::zeros(3 * n, 3 * n);
        a_cl.view_mut((0, 0), (2 * n, 2 * n)).copy_from(&(&phi - &g_0 * f));
        a_cl.view_mut((0, 2 * n), (2 * n, n)).copy_from(&g_1);
        a_cl.view_mut((2 * n, 0), (n, 2 * n)).copy_from(&(-f));
        let mut lp =
            rmc_dynamics::rnea(&nominal, ws, &d.q, &d.qd, &d.qdd) - rmc_dynamics::rnea(plant, ws, &d.q, &d.qd, &d.qdd);
        if follow {
            lp -= f_d;
        }
        let mut bw = DMatrix::<f64>::zeros(3 * n, n);
        bw.view_mut((0, 0), (2 * n, n)).copy_from(&g_w);
        let lpv = DVector::from_fn(n, |i, _| lp[i]);
        let xi_star = (DMatrix::identity(3 * n, 3 * n) - &a_cl).try_inverse()? * (bw * lpv);
        Some(Vertex { a_cl, g_w, g_0, xi_star, lp })
    };
    let mut out_vertices = Vec::new();
    let mut delta_star = vec![0.0f64; 3 * n];
    let mut e_star_norm = 0.0f64;
    let mut held_rate = vec![0.0f64; n];
    let mut lp_max = vec![0.0f64; n];
    let mut qd_max = vec![0.0f64; n];
    // max |T_0,i| = max |ID(q_d; Θ0)|: the law's torque at e = 0.
    let mut ff_max = vec![0.0f64; n];
    let mut spectral = (f64::INFINITY, 0.0f64);
    // Per sampled time: k and the law's F at k − 1, k, k + 1.
    type Feedbacks = (u64, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);
    let fb: Vec<Feedbacks> = (0..n_times)
        .map(|j| {
            let k = ((steps * j as u64) / n_times as u64).max(1);
            (k, feedback(k - 1), feedback(k), feedback(k + 1))
        })
        .collect();
    let ellipsoid = match std::env::var("RMC_LMI_X") {
        Ok(path) => Some(Ellipsoid::load(&path, n)?),
        Err(_) => None,
    };
    let n_dirs: usize = env_f("RMC_LMI_DIRS").map_or(48, |x| x as usize);
    let mut worst = Worst::default();
    let mut friction_rem = vec![0.0f64; n];
    // The plant at `(u, f)`: Ψ at `u`, and its friction: the model's damping and frictionloss,
    // the scenario's viscous, Coulomb and Gaz levels scaled by one factor `1 + r(2f − 1)` in
    // [1 − r, 1 + r], as `rmc-sim` draws it.
    let plant_of = |u: &[f64], f: f64| -> anyhow::Result<(rmc_dynamics::Model, rmc_plant_sim::Friction)> {
        let plant = s.psi.at(&s.model, u)?;
        let x = 2.0 * f.clamp(0.0, 1.0) - 1.0;
        let fr = rmc_plant_sim::plant_friction(&s, &plant, &mut |r: f64| 1.0 + r * x);
        Ok((plant, fr))
    };
    if let Some(sweeps) = env_f("RMC_LMI_SEARCH") {
        let el = ellipsoid.as_ref().ok_or_else(|| anyhow::anyhow!("RMC_LMI_SEARCH needs RMC_LMI_X (the ellipsoid)"))?;
        // The arm stepped from the boundary at every sampled time, for the plant at `(u, f)`,
        // with the same directions and signs for every plant (a fresh stream each time).
        let mut arm = |u: &[f64], f: f64, ws: &mut rmc_dynamics::Workspace| -> anyhow::Result<Worst> {
            let (plant, fr) = plant_of(u, f)?;
            let mut unit = sampling::unit_stream();
            let mut worst = Worst::default();
            for (k, f_prev, f, f_next) in &fb {
                let (dp, d, dn) =
                    (traj.sample((*k - 1) as f64 * p), traj.sample(*k as f64 * p), traj.sample((*k + 1) as f64 * p));
                let (Some(vp), Some(v), Some(vn)) = (
                    vertex_at(&plant, &fr, ws, *k - 1, &dp.q, f_prev),
                    vertex_at(&plant, &fr, ws, *k, &d.q, f),
                    vertex_at(&plant, &fr, ws, *k + 1, &dn.q, f_next),
                ) else {
                    continue;
                };
                let at = Step { plant: &plant, fr: &fr, k: *k, p, dl, pb: &pb, n };
                worst.merge(el.worst_step(&at, ws, &mut law, [&vp, &v, &vn], n_dirs, &mut unit));
            }
            Ok(worst)
        };
        let start: Vec<PlantAt> = plants.iter().map(|(u, f)| (u.clone(), f.unwrap_or_else(&mut unit))).collect();
        let found = search_plants(&start, sweeps as usize, &mut |u, f| arm(u, f, &mut ws))?;
        let doc = json!({
            "scenario": path,
            "ellipsoid": std::env::var("RMC_LMI_X").unwrap_or_default(),
            "n_times": n_times,
            "plants": found.iter().map(|(u, f, v)| json!({"u": u, "friction": f, "max_v": v})).collect::<Vec<_>>(),
        });
        std::fs::write(out, serde_json::to_string(&doc)?)?;
        eprintln!("{path}: the plants the search found → {out} (RMC_LMI_EXTRA_PLANTS={out} adds them to the vertices)");
        return Ok(());
    }
    for (pi, (u, f)) in plants.iter().enumerate() {
        let (plant, fr) = plant_of(u, f.unwrap_or_else(&mut unit))?;
        for (k, f_prev, f, f_next) in &fb {
            let d = traj.sample(*k as f64 * p);
            let dn = traj.sample((*k + 1) as f64 * p);
            let Some(v) = vertex_at(&plant, &fr, &mut ws, *k, &d.q, f) else { continue };
            let Some(vn) = vertex_at(&plant, &fr, &mut ws, *k + 1, &dn.q, f_next) else { continue };
            for i in 0..3 * n {
                delta_star[i] = delta_star[i].max((vn.xi_star[i] - v.xi_star[i]).abs());
            }
            e_star_norm = e_star_norm.max(v.xi_star.rows(0, n).norm());
            // The plant's torque along q_d (with its friction there when followed), and its
            // change over one period: what the held feedforward misses.
            let (f_d, f_slope) = fr_at(&fr, &d.qd);
            let mut id_a = rmc_dynamics::rnea(&plant, &mut ws, &d.q, &d.qd, &d.qdd);
            let mut id_b = rmc_dynamics::rnea(&plant, &mut ws, &dn.q, &dn.qd, &dn.qdd);
            if follow {
                id_a += f_d;
                id_b += fr.torque(&dn.qd);
            }
            let id0 = rmc_dynamics::rnea(&nominal, &mut ws, &d.q, &d.qd, &d.qdd);
            for c in [-1.0, -0.5, 0.5, 1.0] {
                let qv = d.qd.add_scalar(c * v_r);
                let t = fr.torque(&qv);
                for i in 0..n {
                    friction_rem[i] = friction_rem[i].max((t[i] - f_d[i] - f_slope[i] * c * v_r).abs());
                }
            }
            for i in 0..n {
                held_rate[i] = held_rate[i].max((id_b[i] - id_a[i]).abs() / p);
                lp_max[i] = lp_max[i].max(v.lp[i].abs());
                ff_max[i] = ff_max[i].max(id0[i].abs());
                qd_max[i] = qd_max[i].max(d.qd[i].abs());
            }
            let mut push = |v: Vertex, vertices: &mut Vec<Vertex>| {
                let sr = v.a_cl.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max);
                spectral = (spectral.0.min(sr), spectral.1.max(sr));
                vertices.push(v);
            };
            if let Some(el) = &ellipsoid {
                let dp = traj.sample((*k - 1) as f64 * p);
                let Some(vp) = vertex_at(&plant, &fr, &mut ws, *k - 1, &dp.q, f_prev) else { continue };
                let at = Step { plant: &plant, fr: &fr, k: *k, p, dl, pb: &pb, n };
                let w = el.worst_step(&at, &mut ws, &mut law, [&vp, &v, &vn], n_dirs, &mut unit);
                worst.merge(w);
            }
            push(v, &mut vertices);
            if let Some(r) = tube {
                let q = sampling::tube_state(&d.q, n, r, 2, &mut unit);
                if let Some(v) = vertex_at(&plant, &fr, &mut ws, *k, &q, f) {
                    push(v, &mut vertices);
                }
            }
        }
        eprintln!("  plant {}/{}: {} vertices", pi + 1, plants.len(), vertices.len());
        if ellipsoid.is_some() {
            eprintln!("    the arm stepped from the ellipsoid's boundary so far: {worst}");
        }
    }
    for v in &vertices {
        out_vertices.push(json!({
            "a_cl": rows(&v.a_cl),
            "g_w": rows(&v.g_w),
            "g_0": rows(&v.g_0),
            "xi_star": v.xi_star.iter().copied().collect::<Vec<_>>(),
        }));
    }
    // The torque the linear loop does not see, per joint: friction at the trajectory's speed
    // (|f_i| ≤ f0_i + f1_i |q̇_i|), the disturbance, and the held feedforward's change over the
    // torque's age (at most h).
    // (Followed: only the remainder, sampled at q̇_d ± v_r/2, ± v_r.)
    let friction: Vec<f64> =
        if follow { friction_rem } else { (0..n).map(|i| pb.f0[i] + pb.f1[i] * qd_max[i]).collect() };
    let held: Vec<f64> = (0..n).map(|i| held_rate[i] * hold).collect();
    let doc = json!({
        "scenario": path,
        "n": n,
        "period_s": p,
        "latency_s": dl,
        "hold_s": hold,
        "tube_rad": tube,
        "n_plants": plants.len(),
        "affine": affine.as_ref().map(|(l, deltas)| json!({
            "split": l.split, "boxes": l.boxes, "coordinates": l.k + 1, "corners": l.corners,
            "per_box": l.per_box(), "corners_delta": deltas,
        })),
        "n_times": n_times,
        "k_a": k_a,
        "mu": mu,
        "k_c": k_c,
        "ff_max": ff_max,
        "tau_max": pb.tau_max,
        "lp_max": lp_max,
        "friction": friction,
        "follow_friction": follow,
        "v_r": v_r,
        "disturbance": pb.delta,
        "held": held,
        "n_q": pb.n_q,
        "n_v": pb.n_v,
        "delta_star": delta_star,
        "e_star_norm": e_star_norm,
        "spectral_radius": [spectral.0, spectral.1],
        "vertices": out_vertices,
    });
    std::fs::write(out, serde_json::to_string(&doc)?)?;
    if ellipsoid.is_some() {
        println!("the arm itself, one period from the ellipsoid's boundary ({path}): {worst}");
    }
    eprintln!(
        "{path}: {} vertices, spectral radius of A_cl {:.5}–{:.5}, max ‖e*‖ {:.4} rad → {out}",
        vertices.len(),
        spectral.0,
        spectral.1,
        e_star_norm
    );
    Ok(())
}
