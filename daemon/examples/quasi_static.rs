//! Whether a discrete-time comparison of the sampled loop in quasi-static coordinates could
//! certify a scenario at its period (DERIVATION.md §12 "The sampled loop in quasi-static
//! coordinates"): an estimate by sampling, not a certificate.
//!
//! The idea. With `ℓ_p(t; Θ) := ID(q_d; Θ0) − ID(q_d; Θ)` (the model mismatch along the
//! trajectory: smooth in `t`, most of the uncertainty on a real arm) the loop's quasi-static
//! error is `e_s* = K_a⁻¹ ℓ_p`, and `δ := e_s − e_s*` obeys, with the torque of sample `j` acting,
//! `δ̇ = N (−K_a δ_j + [ℓ_p(t) − ℓ_p(t_j)] + r) − K_a⁻¹ ℓ̇_p`, `N = M(q; Θ)⁻¹`, `r` the residual
//! (the Lipschitz parts in `e`, `C(q, q̇)e_s`, friction, disturbance, noise, the held
//! feedforward, the robust term). Over one period, `y := K_a^½ δ` at the samples:
//! `y_{k+1} = (I − G) y_k + G_a (y_k − y_{k−1}) + ρ_k`, `G = K_a^½ (∫N) K_a^½` with eigenvalues
//! in `[P λmin, P λmax]` (`λ` of `K_a^½ N K_a^½` over the tube and Ψ), `G_a` the part of the
//! period before the new torque acts (`‖G_a‖ ≤ D λmax`), `‖ρ_k‖ ≤ P λmax ‖K_a^(−½)(r̄ + b_p h)‖ +
//! P ‖K_a^(−½) b_p‖` (`b_p ≥ |ℓ̇_p|`). So `a_k = ‖y_k‖` obeys
//! `a_{k+1} ≤ α a_k + D λmax (P λmax max(a_{k−1}, a_{k−2}) + c) + c`,
//! `α = max(|1 − P λmin|, |1 − P λmax|)`, and `a ≤ Y := c (1 + D λmax)/(1 − α − D P λmax²)`
//! ultimately when the denominator is positive. Then per joint `|e_s,i| ≤ ℓ̄_p,i/k_i + Ŷ/√k_i`,
//! `|e_i| ≤ |e_s,i|/μ_i`, and the law's torque is `ID(q_d; Θ) − K_a δ + …`: the feedback only
//! fights `δ`, not the whole mismatch. The residual depends on the bounds: a fixed point.
//!
//! Sampled: `N` over plants of Ψ (its corners and uniform draws) × samples of `q_d` × states of
//! the tube; `ℓ_p`, `ℓ̇_p` (central differences) and `ID(q_d; Θ)` over plants × samples; the
//! residual's matrices from the sampled tube quantities (`RMC_ESTIMATE` states per segment,
//! default 4). Gains `k_i = κ/(P max N_ii)`, `μ_i = μ`, over a grid of `κ` and `μ`, and the
//! scenario's own. `RMC_TUBE_RAD`: the tube (default 0.05 rad); `RMC_QS_D`: another latency bound
//! `D` (s); `RMC_QS_NO_FRICTION`, `RMC_QS_NO_STIFFNESS`: optimistic variants (not sound) that
//! leave friction and disturbance, or the stiffness `L_ID|e|`, out of the residual;
//! `RMC_QS_DEBUG`: the contraction's parts and the fixed point's iterates.
//! `cargo run --release -p rmcd --example quasi_static -- [scenario.toml …]`
use nalgebra::DMatrix;

mod sampling;

/// What the sampling gives (independent of the gains).
struct Sampled {
    n: usize,
    /// `N = M(q; Θ)⁻¹` at every sampled state.
    inv: Vec<DMatrix<f64>>,
    /// `max |N_ij|`.
    n_abs: DMatrix<f64>,
    /// `max |ℓ_p,i|`, `max |ℓ̇_p,i|`, `max |ID_i(q_d; Θ)|`.
    lp: Vec<f64>,
    lp_rate: Vec<f64>,
    id_true: Vec<f64>,
    /// `|ℓ_p,i(0)|` over the plants (the start at rest on the trajectory: `e_s(0) = 0`).
    lp0: Vec<f64>,
}

fn sample(s: &rmc_config::Scenario, traj: &rmc_control::Trajectory, span: f64, r: f64) -> anyhow::Result<Sampled> {
    let nominal = rmcd::setup::nominal_model(s)?;
    let n = nominal.dof();
    let mut unit = sampling::unit_stream();
    let plants = sampling::plants(&s.psi, 30, &mut unit);
    let (samples, offsets) = (400, 4);
    let mut ws = rmc_dynamics::Workspace::new();
    let mut out = Sampled {
        n,
        inv: Vec::new(),
        n_abs: DMatrix::zeros(n, n),
        lp: vec![0.0; n],
        lp_rate: vec![0.0; n],
        id_true: vec![0.0; n],
        lp0: vec![0.0; n],
    };
    let dt = 1e-4;
    for u in &plants {
        let plant = s.psi.at(&s.model, u)?;
        let lp_at = |t: f64, ws: &mut rmc_dynamics::Workspace| {
            let d = traj.sample(t);
            let a = rmc_dynamics::rnea(&nominal, ws, &d.q, &d.qd, &d.qdd);
            let b = rmc_dynamics::rnea(&plant, ws, &d.q, &d.qd, &d.qdd);
            (a - b, b)
        };
        let (l0, _) = lp_at(0.0, &mut ws);
        for i in 0..n {
            out.lp0[i] = out.lp0[i].max(l0[i].abs());
        }
        for j in 0..samples {
            let t = span * j as f64 / samples as f64;
            let (lp, idt) = lp_at(t, &mut ws);
            let (lp_a, _) = lp_at(t + dt, &mut ws);
            let (lp_b, _) = lp_at((t - dt).max(0.0), &mut ws);
            let h = if t - dt < 0.0 { dt } else { 2.0 * dt };
            for i in 0..n {
                out.lp[i] = out.lp[i].max(lp[i].abs());
                out.id_true[i] = out.id_true[i].max(idt[i].abs());
                out.lp_rate[i] = out.lp_rate[i].max(((lp_a[i] - lp_b[i]) / h).abs());
            }
            let d = traj.sample(t);
            for o in 0..=offsets {
                let q = sampling::tube_state(&d.q, n, r, o, &mut unit);
                let Some(ni) = sampling::inverse_inertia(&plant, &mut ws, &q) else { continue };
                out.n_abs = out.n_abs.zip_map(&ni, |a, b| a.max(b.abs()));
                out.inv.push(ni);
            }
        }
    }
    Ok(out)
}

/// `λmin`, `λmax` of `K^½ N K^½` over the sampled `N`.
fn lambdas(sm: &Sampled, k: &[f64]) -> (f64, f64) {
    let n = sm.n;
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for ni in &sm.inv {
        let g = DMatrix::from_fn(n, n, |i, j| k[i].sqrt() * ni[(i, j)] * k[j].sqrt());
        let e = g.symmetric_eigenvalues();
        lo = lo.min(e.min());
        hi = hi.max(e.max());
    }
    (lo, hi)
}

/// The per-joint (box) form: `|δ_{k+1}| ≤ A_b |δ_k| + A_a |δ_{k−1}| + …` with
/// `A_b = max |I − ℓ N K|` entrywise over the sampled `N` and `ℓ ∈ {P − D, P}` (the part of the
/// period the new torque acts), `A_a = D N̄ K` (the part the previous one still acts).
fn box_matrices(sm: &Sampled, p: f64, dl: f64, k: &[f64]) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = sm.n;
    let mut ab = DMatrix::<f64>::zeros(n, n);
    for ni in &sm.inv {
        for i in 0..n {
            for j in 0..n {
                let id = if i == j { 1.0 } else { 0.0 };
                let v = (id - (p - dl) * ni[(i, j)] * k[j]).abs().max((id - p * ni[(i, j)] * k[j]).abs());
                ab[(i, j)] = ab[(i, j)].max(v);
            }
        }
    }
    let aa = DMatrix::from_fn(n, n, |i, j| dl * sm.n_abs[(i, j)] * k[j]);
    (ab, aa)
}

/// The spectral radius of the stacked comparison matrix `[[A_b, A_a], [I, 0]]` (below 1 iff that
/// of `A_b + A_a` is: non-negative matrices).
fn box_radius(ab: &DMatrix<f64>, aa: &DMatrix<f64>) -> f64 {
    let n = ab.nrows();
    let m = DMatrix::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => ab[(i, j)],
        (true, false) => aa[(i, j - n)],
        (false, true) => f64::from(u8::from(i - n == j)),
        (false, false) => 0.0,
    });
    m.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max)
}

/// The outcome for one choice of gains.
#[derive(Debug)]
struct Outcome {
    name: &'static str,
    contraction: f64,
    e_norm: f64,
    torque: Vec<f64>,
    e_all: f64,
    torque_all: Vec<f64>,
}

#[allow(clippy::too_many_arguments)]
fn evaluate(
    sm: &Sampled,
    q: &rmc_control::certificate::tube::TubeQuantities,
    pb: &rmc_control::certificate::tube::PlantBounds,
    p: f64,
    dl: f64,
    k: &[f64],
    kc: &[f64],
    mu: &[f64],
    tube: f64,
) -> Vec<Outcome> {
    let n = sm.n;
    let (lmin, lmax) = lambdas(sm, k);
    let alpha = (1.0 - p * lmin).abs().max((1.0 - p * lmax).abs());
    let contraction = alpha + dl * p * lmax * lmax;
    if std::env::var("RMC_QS_DEBUG").is_ok() {
        eprintln!("    P·λ ∈ [{:.3}, {:.3}], α {alpha:.3}, D·P·λmax² {:.3}", p * lmin, p * lmax, dl * p * lmax * lmax);
    }
    let h = p + dl;
    let ns: Vec<f64> = (0..n).map(|i| pb.n_v[i] + mu[i] * pb.n_q[i]).collect();
    let nq_norm = pb.n_q.iter().map(|x| x * x).sum::<f64>().sqrt();
    let kn = |v: &[f64]| (0..n).map(|i| v[i] * v[i] / k[i]).sum::<f64>().sqrt();
    let mv =
        |m: &DMatrix<f64>, v: &[f64]| -> Vec<f64> { (0..n).map(|i| (0..n).map(|j| m[(i, j)] * v[j]).sum()).collect() };
    // RMC_QS_NO_FRICTION: an optimistic variant (not sound): friction and disturbance left out
    // of the residual, as if all of them were smooth and moved into ℓ_p — to see what else limits.
    let keep = if std::env::var("RMC_QS_NO_FRICTION").is_ok() { 0.0 } else { 1.0 };
    // RMC_QS_NO_STIFFNESS: likewise (not sound) the Lipschitz part of ID in e left out, as if a
    // stiffness of known sign were credited in full.
    let keep_lid = if std::env::var("RMC_QS_NO_STIFFNESS").is_ok() { 0.0 } else { 1.0 };
    // The bounds given per-joint bounds `d̂` of |δ| at every instant: (ŝ, ē, ė̂, r̄ + b_p h).
    let bounds = |dhat: &[f64], fb: &[f64]| {
        let s_hat: Vec<f64> = (0..n).map(|i| sm.lp[i] / k[i] + dhat[i]).collect();
        let e_hat: Vec<f64> = (0..n).map(|i| s_hat[i] / mu[i]).collect();
        let ed: Vec<f64> = (0..n).map(|i| s_hat[i] + mu[i] * e_hat[i]).collect();
        let e_norm = e_hat.iter().map(|x| x * x).sum::<f64>().sqrt();
        let robust: Vec<f64> = (0..n).map(|i| kc[i] * (e_norm + nq_norm).powi(2) * (s_hat[i] + ns[i])).collect();
        let lam_e: Vec<f64> = (0..n).map(|i| mu[i] * e_hat[i]).collect();
        let lam_ed: Vec<f64> = (0..n).map(|i| mu[i] * ed[i]).collect();
        let vbar: Vec<f64> = (0..n).map(|i| q.qd_bar[i] + ed[i]).collect();
        // Everything of r̄ but the held feedforward's M̄0Λhā, which depends on ā.
        let l_id = mv(&q.l_id, &e_hat);
        let w2 = mv(&q.d_m, &lam_ed);
        let w3 = mv(&q.d_c, &lam_e);
        let w4 = mv(&q.b_c, &ed);
        let mut w5 = vec![0.0; n];
        let mut ces = vec![0.0; n];
        for kk in 0..n {
            let a = mv(&q.c_k[kk], &lam_e);
            let b = mv(&q.c_k[kk], &s_hat);
            for i in 0..n {
                w5[i] += ed[kk] * a[i];
                ces[i] += vbar[kk] * b[i];
            }
        }
        let lam_nv: Vec<f64> = (0..n).map(|i| mu[i] * pb.n_v[i]).collect();
        let lam_nq: Vec<f64> = (0..n).map(|i| mu[i] * pb.n_q[i]).collect();
        let lam_h_ed: Vec<f64> = (0..n).map(|i| mu[i] * h * ed[i]).collect();
        let (m0n, c0n, om, c0h, oc) = (
            mv(&q.m0_bar, &lam_nv),
            mv(&q.c0_bar, &lam_nq),
            mv(&q.omega_m, &lam_ed),
            mv(&q.c0_bar, &lam_h_ed),
            mv(&q.omega_c, &lam_e),
        );
        let base: Vec<f64> = (0..n)
            .map(|i| {
                let ff = q.omega_phi[i] + m0n[i] + c0n[i] + om[i] + c0h[i] + oc[i];
                keep * (pb.f0[i] + pb.f1[i] * (q.qd_bar[i] + ed[i]) + pb.delta[i])
                    + keep_lid * l_id[i]
                    + w2[i]
                    + w3[i]
                    + w4[i]
                    + w5[i]
                    + ces[i]
                    + ff
                    + k[i] * ns[i]
                    + robust[i]
            })
            .collect();
        // ā and r̄ together: r̄ = base + M̄0Λhā, |ë| ≤ |ė_s| + Λ|ė| with
        // |ė_s| ≤ N̄ (K_a |δ_j| + b_p h + r̄) (δ_j the sample's); from ā = 0 upward.
        let mut a_bar = vec![0.0; n];
        let mut rbar = base.clone();
        for _ in 0..50 {
            let lam_h_ab: Vec<f64> = (0..n).map(|i| mu[i] * h * a_bar[i]).collect();
            let m0h = mv(&q.m0_bar, &lam_h_ab);
            rbar = (0..n).map(|i| base[i] + m0h[i]).collect();
            let push: Vec<f64> = (0..n).map(|i| fb[i] + sm.lp_rate[i] * h + rbar[i]).collect();
            let esd = mv(&sm.n_abs, &push);
            let next: Vec<f64> = (0..n).map(|i| esd[i] + mu[i] * ed[i]).collect();
            let done = next.iter().zip(&a_bar).all(|(x, y)| (x - y).abs() <= 1e-9 * x.abs().max(1.0));
            a_bar = next;
            if done {
                break;
            }
        }
        let drift: Vec<f64> = (0..n).map(|i| rbar[i] + sm.lp_rate[i] * h).collect();
        (s_hat, e_hat, ed, drift)
    };
    let torque_of = |dhat: &[f64], feedback: &[f64]| -> Vec<f64> {
        let (s_hat, e_hat, ed, _) = bounds(dhat, feedback);
        let e_norm = e_hat.iter().map(|x| x * x).sum::<f64>().sqrt();
        let lam_ed: Vec<f64> = (0..n).map(|i| mu[i] * (ed[i] + pb.n_v[i])).collect();
        let lam_e: Vec<f64> = (0..n).map(|i| mu[i] * (e_hat[i] + pb.n_q[i])).collect();
        let m0 = mv(&q.m0_bar, &lam_ed);
        let c0 = mv(&q.c0_bar, &lam_e);
        (0..n)
            .map(|i| {
                sm.id_true[i]
                    + m0[i]
                    + c0[i]
                    + feedback[i]
                    + k[i] * ns[i]
                    + kc[i] * (e_norm + nq_norm).powi(2) * (s_hat[i] + ns[i])
            })
            .collect()
    };
    let debug = std::env::var("RMC_QS_DEBUG").is_ok();
    if debug {
        let (s0, e0, _, d0) = bounds(&vec![0.0; n], &vec![0.0; n]);
        eprintln!("    at δ = 0: ŝ {s0:?} rad/s, ē {e0:?} rad, r̄ + b_p h {d0:?} N·m");
        eprintln!(
            "    f0 {:?} f1 {:?} δ {:?} ω_φ {:?} K n_s {:?}",
            pb.f0,
            pb.f1,
            pb.delta,
            q.omega_phi,
            (0..n).map(|i| k[i] * ns[i]).collect::<Vec<_>>()
        );
    }
    // The K-weighted Euclidean form: a bound `a` of ‖y‖ at the samples. Between samples
    // y(t) = (I − G_b(t)) y_k − G_a(t) y_{k−1} + ρ(t), G_b(t) with eigenvalues in [0, Pλmax],
    // so ‖y(t)‖ ≤ grow·a + c, grow = max(1, Pλmax − 1) + Dλmax.
    let grow = (p * lmax - 1.0).max(1.0) + dl * lmax;
    let euclid_at = |a: f64, c_prev: f64| -> (Vec<f64>, Vec<f64>, f64) {
        let dhat: Vec<f64> = (0..n).map(|i| (grow * a + c_prev) / k[i].sqrt()).collect();
        let fb: Vec<f64> = (0..n).map(|i| k[i].sqrt() * a).collect();
        let (_, _, _, drift) = bounds(&dhat, &fb);
        let c = p * lmax * kn(&drift) + p * kn(&sm.lp_rate);
        (dhat, fb, c)
    };
    let euclid = |floor: f64| -> Option<(Vec<f64>, Vec<f64>)> {
        if contraction >= 1.0 {
            return None;
        }
        let (mut a, mut c) = (floor, 0.0);
        for _ in 0..1_000_000 {
            let (dhat, fb, c_new) = euclid_at(a, c);
            let y = c_new * (1.0 + dl * lmax) / (1.0 - contraction);
            let next = y.max(floor);
            if debug {
                eprintln!("    euclid: a {a:.4e} → c {c_new:.4e} → Y {y:.4e}");
            }
            if !next.is_finite() || next > 1e6 {
                return None;
            }
            // A super-solution (Y(a) ≤ a with c consistent) is a bound; the iteration from below
            // reaches the least one.
            if (next - a).abs() <= 1e-10 * next.max(1e-12) && (c_new - c).abs() <= 1e-10 * c_new.max(1e-12) {
                return Some((dhat, fb));
            }
            (a, c) = (next, c_new);
        }
        None
    };
    // The per-joint form: |δ_k| ≤ z with z ≥ (A_b + A_a) z + P N̄ (r̄ + b_p h) + P K⁻¹ b_p; between
    // samples |δ(t)| ≤ (B_b + A_a) z + that increment, B_b = max over ℓ ∈ [0, P] of |I − ℓ N K|.
    let (ab, aa) = box_matrices(sm, p, dl, k);
    let a_sum = &ab + &aa;
    let b_sum = &box_matrices(sm, p, p, k).0 + &aa;
    let boxed = |floor: &[f64]| -> Option<(Vec<f64>, Vec<f64>)> {
        if box_radius(&ab, &aa) >= 1.0 {
            return None;
        }
        let mut z = floor.to_vec();
        let mut rd = vec![0.0; n];
        for it in 0..1_000_000 {
            let bz = mv(&b_sum, &z);
            let dhat: Vec<f64> = (0..n).map(|i| bz[i] + rd[i]).collect();
            let fb: Vec<f64> = (0..n).map(|i| k[i] * z[i]).collect();
            let (_, _, _, drift) = bounds(&dhat, &fb);
            let rd_new: Vec<f64> =
                mv(&sm.n_abs, &drift).iter().enumerate().map(|(i, x)| p * x + p * sm.lp_rate[i] / k[i]).collect();
            let az = mv(&a_sum, &z);
            let next: Vec<f64> = (0..n).map(|i| (az[i] + rd_new[i]).max(floor[i])).collect();
            if debug && it % 1000 == 0 {
                eprintln!("    box: z {:?}", next);
            }
            if next.iter().any(|x| !x.is_finite() || *x > 1e6) {
                return None;
            }
            let still = |u: &[f64], v: &[f64]| u.iter().zip(v).all(|(a, b)| (a - b).abs() <= 1e-10 * a.max(1e-12));
            if still(&next, &z) && still(&rd_new, &rd) {
                return Some((dhat, fb));
            }
            (z, rd) = (next, rd_new);
        }
        None
    };
    // A bound outside the tube the quantities hold on is no bound.
    let outcome = |r: Option<(Vec<f64>, Vec<f64>)>| match r {
        Some((dhat, fb)) => {
            let (_, e, _, _) = bounds(&dhat, &fb);
            if e.iter().any(|x| *x > tube) {
                return (f64::NAN, vec![f64::NAN; n]);
            }
            (e.iter().map(|x| x * x).sum::<f64>().sqrt(), torque_of(&dhat, &fb))
        }
        None => (f64::INFINITY, vec![f64::INFINITY; n]),
    };
    // From rest on the trajectory: e_s(0) = 0, so δ(0) = −K⁻¹ℓ_p(0).
    let z0: Vec<f64> = (0..n).map(|i| sm.lp0[i] / k[i]).collect();
    let forms = [
        ("euclid", contraction, outcome(euclid(0.0)), outcome(euclid(kn(&sm.lp0)))),
        ("box", box_radius(&ab, &aa), outcome(boxed(&vec![0.0; n])), outcome(boxed(&z0))),
    ];
    forms
        .into_iter()
        .map(|(name, c, (e, t), (ea, ta))| Outcome {
            name,
            contraction: c,
            e_norm: e,
            torque: t,
            e_all: ea,
            torque_all: ta,
        })
        .collect()
}

fn main() -> anyhow::Result<()> {
    let paths: Vec<String> = std::env::args().skip(1).collect();
    let paths = if paths.is_empty() { vec!["examples/kelly.toml".to_string()] } else { paths };
    let r: f64 = std::env::var("RMC_TUBE_RAD").ok().and_then(|v| v.parse().ok()).unwrap_or(0.05);
    let est: usize = std::env::var("RMC_ESTIMATE").ok().and_then(|v| v.parse().ok()).unwrap_or(4);
    for path in paths {
        let sampling::Loaded { s, traj, nominal, pb, hold, span, n, p } = sampling::load(&path)?;
        // RMC_QS_D: another latency bound D (s), to see what the delay costs.
        let dl = std::env::var("RMC_QS_D").ok().and_then(|v| v.parse().ok()).unwrap_or(hold - p);
        // The hold the oscillations are taken over: P + D (with D as given).
        let mut st = rmcd::setup::tube_setup(&s, &nominal, &traj, p + dl, false);
        st.estimate = Some(est);
        st.r = vec![r; n];
        let q = rmc_control::certificate::quantities::compute(&st, rmcd::setup::tube_segment(&s, span))?;
        let sm = sample(&s, &traj, span, r)?;
        let f = |v: &[f64]| v.iter().map(|x| format!("{x:.3}")).collect::<Vec<_>>().join(", ");
        println!(
            "{path}: P = {:.3} ms, D = {:.3} ms, tube {r} rad, {} sampled states of N",
            p * 1e3,
            dl * 1e3,
            sm.inv.len()
        );
        println!(
            "  max|ℓ_p| = [{}] N·m, max|ℓ̇_p| = [{}] N·m/s, max|ID(q_d;Θ)| = [{}] N·m, |ℓ_p(0)| ≤ [{}] N·m",
            f(&sm.lp),
            f(&sm.lp_rate),
            f(&sm.id_true),
            f(&sm.lp0)
        );
        println!(
            "  max N_ii = [{}], torque limits [{}] N·m, n_q [{}] rad, n_v [{}] rad/s",
            f(&(0..n).map(|i| sm.n_abs[(i, i)]).collect::<Vec<_>>()),
            f(&pb.tau_max),
            f(&pb.n_q),
            f(&pb.n_v)
        );
        let mut cases: Vec<(String, Vec<f64>, Vec<f64>)> = vec![("scenario".into(), s.k_a.clone(), s.mu.clone())];
        for kappa in [0.3, 0.5, 0.6, 0.7, 0.8, 1.0] {
            for mu in [2.0, 5.0, 10.0, 20.0] {
                let k: Vec<f64> = (0..n).map(|i| kappa / (p * sm.n_abs[(i, i)])).collect();
                cases.push((format!("κ {kappa}, μ {mu}"), k, vec![mu; n]));
            }
        }
        let zero_kc = vec![0.0; n];
        for (name, k, mu) in &cases {
            for (kc_name, kc) in [("k_c as the scenario", &s.k_c), ("k_c = 0", &zero_kc)] {
                if name != "scenario" && kc_name != "k_c = 0" {
                    continue;
                }
                for o in evaluate(&sm, &q, &pb, p, dl, k, kc, mu, r) {
                    let pct = |t: &[f64]| {
                        (0..n).map(|i| format!("{:.0}", 100.0 * t[i] / pb.tau_max[i])).collect::<Vec<_>>().join(", ")
                    };
                    if o.e_norm.is_finite() {
                        println!(
                            "  {name} ({kc_name}), {} form, k_a [{}]: contraction {:.3}; settled ‖e‖ ≤ {:.4} rad, torque [{}] % of the limits; from rest ‖e‖ ≤ {:.4} rad, torque [{}] %",
                            o.name,
                            f(k),
                            o.contraction,
                            o.e_norm,
                            pct(&o.torque),
                            o.e_all,
                            pct(&o.torque_all)
                        );
                    } else if o.e_norm.is_nan() {
                        println!(
                            "  {name} ({kc_name}), {} form: contraction {:.3}; its fixed point leaves the {r} rad tube (no bound)",
                            o.name, o.contraction
                        );
                    } else if o.contraction >= 1.0 {
                        println!(
                            "  {name} ({kc_name}), {} form: contraction {:.3} ≥ 1: no bound",
                            o.name, o.contraction
                        );
                    } else {
                        println!(
                            "  {name} ({kc_name}), {} form: contraction {:.3}, but no fixed point (the residual's loop gain ≥ 1)",
                            o.name, o.contraction
                        );
                    }
                }
            }
        }
    }
    Ok(())
}
