//! Whether a per-joint comparison certificate can exist for a scenario (DERIVATION.md §12
//! "A per-joint comparison system"): along the trajectory, the nominal `N = M(q_d)⁻¹` and the
//! spectral radius `ρ(D⁻¹|O|)` of its off-diagonal part `O` scaled by its diagonal `D`. Below 1
//! everywhere, `N` is an H-matrix and the componentwise comparison system of
//! `ė_s = −N K e_s + …` can be Hurwitz for some diagonal `K`; at 1 or above somewhere, for none.
//!
//! Then the same question for block comparison systems (7 joints: a partition into blocks): with
//! `y = K^½ e_s`, `ẏ = −S y + …`, `S = K^½ N K^½`, and per block
//! `D⁺‖y_I‖ ≤ −λmin(S_II)‖y_I‖ + Σ_J ‖S_IJ‖‖y_J‖ + …`, the block comparison matrix is an
//! M-matrix iff `ρ` of its off-diagonal part scaled by its diagonal is below 1. Unlike the
//! per-joint case the gains' ratios within a block matter; printed for `K = I`, the scenario's
//! `k_a`, and `K = diag(N)⁻¹`. For the shoulder–wrist split `{1234}{567}` also over plants of Ψ
//! (its corners and uniform draws) and states of the tube `|e_i| ≤ r` around `q_d` (`RMC_TUBE_RAD`,
//! default 0.025 rad), where a certificate would need it.
//! `cargo run --release -p rmcd --example inverse_coupling -- [scenario.toml …]`
use nalgebra::DMatrix;

mod sampling;

/// `ρ(D⁻¹|O|)` of the block comparison matrix of `S` for a partition into blocks.
fn block_ratio(s: &DMatrix<f64>, blocks: &[&[usize]]) -> f64 {
    let sub = |a: &[usize], b: &[usize]| DMatrix::from_fn(a.len(), b.len(), |i, j| s[(a[i], b[j])]);
    let nb = blocks.len();
    let diag: Vec<f64> = blocks.iter().map(|b| sub(b, b).symmetric_eigenvalues().min()).collect();
    if diag.iter().any(|d| *d <= 0.0) {
        return f64::INFINITY;
    }
    let norm2 = |m: DMatrix<f64>| m.singular_values().max();
    let j = DMatrix::from_fn(nb, nb, |i, l| if i == l { 0.0 } else { norm2(sub(blocks[i], blocks[l])) / diag[i] });
    j.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max)
}

/// The split `{1234}{567}` with `K = I` over plants of Ψ and states of the tube around `q_d`.
fn shoulder_wrist_over_psi(s: &rmc_config::Scenario, traj: &rmc_control::Trajectory, span: f64) -> anyhow::Result<()> {
    let blocks: [&[usize]; 2] = [&[0, 1, 2, 3], &[4, 5, 6]];
    let r: f64 = std::env::var("RMC_TUBE_RAD").ok().and_then(|v| v.parse().ok()).unwrap_or(0.025);
    let n = s.model.dof();
    let mut unit = sampling::unit_stream();
    let plants = sampling::plants(&s.psi, 60, &mut unit);
    let (samples, offsets) = (400, 6);
    let mut ws = rmc_dynamics::Workspace::new();
    let (mut worst_q_d, mut worst_tube, mut over, mut states) = (0.0f64, 0.0f64, 0usize, 0usize);
    let mut corners = [0.0f64; 3];
    for (p, u) in plants.iter().enumerate() {
        let model = s.psi.at(&s.model, u)?;
        for j in 0..samples {
            let d = traj.sample(span * j as f64 / samples as f64);
            for o in 0..=offsets {
                // o = 0: on q_d; else a random state of the tube (a vertex half the time).
                let q = sampling::tube_state(&d.q, n, r, o, &mut unit);
                let Some(ni) = sampling::inverse_inertia(&model, &mut ws, &q) else { continue };
                let rho = block_ratio(&ni, &blocks);
                states += 1;
                over += usize::from(rho >= 1.0);
                if o == 0 {
                    worst_q_d = worst_q_d.max(rho);
                    if p < 3 {
                        corners[p] = corners[p].max(rho);
                    }
                } else {
                    worst_tube = worst_tube.max(rho);
                }
            }
        }
    }
    let (np, [lo, hi, nom], origin) = (plants.len(), corners, &s.origin);
    println!(
        "{origin}: blocks {{1234}}{{567}}, K = I, over {np} plants of Ψ (corners all-low, all-high, nominal, {} uniform draws) × {samples} samples of q_d × {offsets} tube states (|e_i| ≤ {r} rad): max ρ on q_d {worst_q_d:.3} (all-low {lo:.3}, all-high {hi:.3}, nominal {nom:.3}), in the tube {worst_tube:.3}; ≥ 1 at {over} of {states} states",
        np - 3
    );
    Ok(())
}

fn main() -> anyhow::Result<()> {
    let paths: Vec<String> = std::env::args().skip(1).collect();
    let paths = if paths.is_empty() { vec!["examples/panda.toml".to_string()] } else { paths };
    for path in paths {
        let sampling::Loaded { s, traj, nominal, span, n, .. } = sampling::load(&path)?;
        let mut ws = rmc_dynamics::Workspace::new();
        let (mut worst, mut at, mut over) = (0.0f64, 0.0, 0usize);
        let samples = 2000;
        for k in 0..samples {
            let t = span * k as f64 / samples as f64;
            let d = traj.sample(t);
            let Some(ni) = sampling::inverse_inertia(&nominal, &mut ws, &d.q) else { continue };
            let j = DMatrix::from_fn(n, n, |i, l| if i == l { 0.0 } else { ni[(i, l)].abs() / ni[(i, i)] });
            let rho = j.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max);
            over += usize::from(rho >= 1.0);
            if rho > worst {
                (worst, at) = (rho, t);
            }
        }
        if n == 7 {
            let parts: [(&str, Vec<&[usize]>); 5] = [
                ("{1234}{567}", vec![&[0, 1, 2, 3], &[4, 5, 6]]),
                ("{12}{34}{567}", vec![&[0, 1], &[2, 3], &[4, 5, 6]]),
                ("{1234}{5}{6}{7}", vec![&[0, 1, 2, 3], &[4], &[5], &[6]]),
                ("{1}{2}{3}{4}{567}", vec![&[0], &[1], &[2], &[3], &[4, 5, 6]]),
                ("{123}{4567}", vec![&[0, 1, 2], &[3, 4, 5, 6]]),
            ];
            for (name, blocks) in &parts {
                let mut worst = [0.0f64; 3];
                for k in 0..samples {
                    let t = span * k as f64 / samples as f64;
                    let d = traj.sample(t);
                    let Some(ni) = sampling::inverse_inertia(&nominal, &mut ws, &d.q) else { continue };
                    let gains = [vec![1.0; n], s.k_a.clone(), (0..n).map(|i| 1.0 / ni[(i, i)]).collect::<Vec<_>>()];
                    for (w, kk) in worst.iter_mut().zip(&gains) {
                        let sm = DMatrix::from_fn(n, n, |i, j| kk[i].sqrt() * ni[(i, j)] * kk[j].sqrt());
                        *w = w.max(block_ratio(&sm, blocks));
                    }
                }
                println!(
                    "{path}: blocks {name}: max ρ of the block comparison over {samples} samples: K = I {:.3}, K = k_a {:.3}, K = diag(N)⁻¹ {:.3}",
                    worst[0], worst[1], worst[2]
                );
            }
            shoulder_wrist_over_psi(&s, &traj, span)?;
        }
        println!(
            "{path}: max ρ(D⁻¹|O|) of M(q_d)⁻¹ over {samples} samples of {span:.2} s = {worst:.3} (at t = {at:.3} s); ≥ 1 at {over} samples: {}",
            if worst < 1.0 {
                "an H-matrix everywhere"
            } else {
                "not an H-matrix: no diagonal gains make the comparison system Hurwitz"
            }
        );
    }
    Ok(())
}
