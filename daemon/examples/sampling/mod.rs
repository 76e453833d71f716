//! Sampling shared by the measurement examples (`inverse_coupling`, `quasi_static`): plants of
//! Ψ, states of the tube around `q_d`, and `M⁻¹` there. Reproducible (a fixed xorshift stream),
//! no dependency.
use nalgebra::DMatrix;

/// A scenario with what the measurement examples take from it (each reads a part).
#[allow(dead_code)]
pub struct Loaded {
    pub s: rmc_config::Scenario,
    pub traj: rmc_control::Trajectory,
    pub nominal: rmc_dynamics::Model,
    pub pb: rmc_control::certificate::tube::PlantBounds,
    /// The certificate's hold `h` (s).
    pub hold: f64,
    /// The certified span of the trajectory (s).
    pub span: f64,
    /// Joints.
    pub n: usize,
    /// The control period `P` (s).
    pub p: f64,
}

/// Loads the scenario at `path` and what [`Loaded`] holds.
pub fn load(path: &str) -> anyhow::Result<Loaded> {
    let s = rmc_config::Scenario::load(std::path::Path::new(path))?;
    let traj = rmcd::setup::trajectory(&s)?;
    let nominal = rmcd::setup::nominal_model(&s)?;
    let pb = rmcd::setup::plant_bounds(&s)?;
    let hold = rmcd::setup::hold_s(&s)?;
    let (span, _, _) = rmcd::setup::certified_span(&traj);
    let (n, p) = (nominal.dof(), s.plant().period_s);
    Ok(Loaded { s, traj, nominal, pb, hold, span, n, p })
}

/// A stream of uniform numbers in `[0, 1)` (xorshift64, fixed seed).
pub fn unit_stream() -> impl FnMut() -> f64 {
    let mut x = 0x9e37_79b9_7f4a_7c15_u64;
    move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Unit coordinates of plants of Ψ: the all-low and all-high corners, the nominal (centre), then
/// `draws` uniform draws from `unit`.
pub fn plants(psi: &rmc_dynamics::ParameterBox, draws: usize, unit: &mut impl FnMut() -> f64) -> Vec<Vec<f64>> {
    let k = psi.dimension();
    let mut p: Vec<Vec<f64>> = vec![vec![0.0; k], vec![1.0; k], vec![0.5; k]];
    for _ in 0..draws {
        p.push((0..k).map(|_| unit()).collect());
    }
    p
}

/// A state of the tube `|e_i| ≤ r` around `q`: `o = 0` on `q` itself, even `o` a random vertex,
/// odd `o` a uniform point.
pub fn tube_state(
    q: &rmc_dynamics::JointVector,
    n: usize,
    r: f64,
    o: usize,
    unit: &mut impl FnMut() -> f64,
) -> rmc_dynamics::JointVector {
    let mut q = *q;
    for qi in q.iter_mut().take(n) {
        *qi += if o == 0 {
            0.0
        } else if o % 2 == 0 {
            r * if unit() < 0.5 { -1.0 } else { 1.0 }
        } else {
            r * (2.0 * unit() - 1.0)
        };
    }
    q
}

/// `M(q)⁻¹` of `model` (`None` where it does not invert).
pub fn inverse_inertia(
    model: &rmc_dynamics::Model,
    ws: &mut rmc_dynamics::Workspace,
    q: &rmc_dynamics::JointVector,
) -> Option<DMatrix<f64>> {
    let n = model.dof();
    let mut mm = rmc_dynamics::JointMatrix::zeros();
    rmc_dynamics::crba(model, ws, q, &mut mm);
    DMatrix::from_fn(n, n, |i, j| mm[(i, j)]).try_inverse()
}
