//! Whether a per-joint comparison certificate can exist for a scenario (DERIVATION.md §12
//! "A per-joint comparison system"): along the trajectory, the nominal `N = M(q_d)⁻¹` and the
//! spectral radius `ρ(D⁻¹|O|)` of its off-diagonal part `O` scaled by its diagonal `D`. Below 1
//! everywhere, `N` is an H-matrix and the componentwise comparison system of
//! `ė_s = −N K e_s + …` can be Hurwitz for some diagonal `K`; at 1 or above somewhere, for none.
//! `cargo run --release -p rmcd --example inverse_coupling -- [scenario.toml …]`
use nalgebra::DMatrix;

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
