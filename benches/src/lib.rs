//! rmc's benchmarks: shared fixtures of the criterion benches, and the parts of `rmc-bench`
//! (the machine's floors, cyclictest, the scaling measurements).
pub mod cyclictest;
pub mod floors;
pub mod scaling;
pub mod summary;

use rmc_control::{FeedforwardTable, Gains, PaperLaw, Reference, Trajectory};
use rmc_dynamics::{JointVector, Model, joint_vector};

/// A reproducible, non-trivial state `(q, q̇, q̈)` for a model (the same for every run).
pub fn bench_state(model: &Model) -> (JointVector, JointVector, JointVector) {
    let n = model.dof();
    let q: Vec<f64> = (0..n).map(|i| 0.3 + 0.17 * i as f64 * if i % 2 == 0 { 1.0 } else { -1.0 }).collect();
    let qd: Vec<f64> = (0..n).map(|i| 0.5 - 0.11 * i as f64).collect();
    let qdd: Vec<f64> = (0..n).map(|i| -1.0 + 0.37 * i as f64).collect();
    (joint_vector(&q), joint_vector(&qd), joint_vector(&qdd))
}

/// The models the dynamics benchmarks run on.
pub const BENCH_MODELS: &[&str] = &["slotine-li-2link", "ur5", "panda"];

/// The paper's law on `model` tracking a sinusoid around `q` at 1 kHz, with precomputed and
/// with online feedforward (the same gains in every benchmark): `(precomputed, online)`.
pub fn paper_laws(model: &Model, q: &JointVector) -> (PaperLaw, PaperLaw) {
    let n = model.dof();
    let traj = Trajectory::Sinusoid {
        offset: q.as_slice()[..n].to_vec(),
        amplitude: vec![0.2; n],
        omega: vec![3.0; n],
        phase: vec![0.0; n],
    };
    let dt = 0.001;
    let table = FeedforwardTable::build(model, &traj, dt, 2000, true);
    let pre = PaperLaw::new(model.clone(), Reference::Table(table), dt, Gains::scalar(50.0, 200.0, 5.0, n));
    let onl = PaperLaw::new(model.clone(), Reference::Online(traj), dt, Gains::scalar(50.0, 200.0, 5.0, n));
    (pre, onl)
}
