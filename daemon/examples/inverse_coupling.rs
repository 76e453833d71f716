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
//! `k_a`, and `K = diag(N)⁻¹`.
//! `cargo run --release -p rmcd --example inverse_coupling -- [scenario.toml …]`
use nalgebra::DMatrix;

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

fn main() -> anyhow::Result<()> {
    let paths: Vec<String> = std::env::args().skip(1).collect();
    let paths = if paths.is_empty() { vec!["examples/panda.toml".to_string()] } else { paths };
    for path in paths {
        let s = rmc_config::Scenario::load(std::path::Path::new(&path))?;
        let traj = rmcd::setup::trajectory(&s)?;
        let nominal = rmcd::setup::nominal_model(&s)?;
        let (span, _, _) = rmcd::setup::certified_span(&traj);
        let n = nominal.dof();
        let mut ws = rmc_dynamics::Workspace::new();
        let mut mm = rmc_dynamics::JointMatrix::zeros();
        let (mut worst, mut at, mut over) = (0.0f64, 0.0, 0usize);
        let samples = 2000;
        for k in 0..samples {
            let t = span * k as f64 / samples as f64;
            let d = traj.sample(t);
            rmc_dynamics::crba(&nominal, &mut ws, &d.q, &mut mm);
            let Some(ni) = DMatrix::from_fn(n, n, |i, j| mm[(i, j)]).try_inverse() else { continue };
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
                    rmc_dynamics::crba(&nominal, &mut ws, &d.q, &mut mm);
                    let Some(ni) = DMatrix::from_fn(n, n, |i, j| mm[(i, j)]).try_inverse() else { continue };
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
