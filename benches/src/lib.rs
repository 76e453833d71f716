//! rmc's benchmarks: shared fixtures of the criterion benches, and the parts of `rmc-bench`
//! (the machine's floors, cyclictest, the scaling measurements).
pub mod cyclictest;
pub mod floors;
pub mod scaling;

use dynamics::{JointVector, Model, joint_vector};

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
