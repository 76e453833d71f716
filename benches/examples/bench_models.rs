//! rmc's side of the Pinocchio comparison (`benches/pinocchio/run.sh`): for every model of the
//! dynamics benchmarks, the benchmark state (`rmc_benches::bench_state`, the same for both
//! libraries) and rmc's values there — M, C, G, the RNEA torque and ABA's q̈ (torque = the
//! state's q̈, as the criterion bench calls it) — as JSON on stdout, so that the harness can
//! check that Pinocchio's model is the same arm before it times it.
//!
//! ```sh
//! cargo run --release -p rmc-benches --example bench_models > out/pinocchio/rmc-models.json
//! ```
use rmc_benches::{BENCH_MODELS, bench_state};
use rmc_dynamics::*;
use serde_json::json;

fn main() {
    let mut models = Vec::new();
    for name in BENCH_MODELS {
        let model = match builtin(name) {
            Ok(m) => m,
            Err(e) => {
                eprintln!("bench_models: built-in {name}: {e}");
                std::process::exit(2);
            }
        };
        let n = model.dof();
        let (q, qd, qdd) = bench_state(&model);
        let mut ws = Workspace::new();
        let (mut m, mut c) = (JointMatrix::zeros(), JointMatrix::zeros());
        crba(&model, &mut ws, &q, &mut m);
        coriolis_matrix(&model, &mut ws, &q, &qd, &mut c);
        let g = gravity(&model, &mut ws, &q);
        let tau = rnea(&model, &mut ws, &q, &qd, &qdd);
        let aba = forward_dynamics_aba(&model, &mut ws, &q, &qd, &qdd);
        let v = |x: &JointVector| x.as_slice()[..n].to_vec();
        let rows =
            |a: &JointMatrix| (0..n).map(|i| (0..n).map(|j| a[(i, j)]).collect::<Vec<f64>>()).collect::<Vec<_>>();
        models.push(json!({
            "name": name,
            "dof": n,
            "joints": model.joint_names(),
            "armature": v(model.armature()),
            "gravity": [model.gravity()[0], model.gravity()[1], model.gravity()[2]],
            "q": v(&q), "qd": v(&qd), "qdd": v(&qdd),
            "M": rows(&m), "C": rows(&c), "G": v(&g), "rnea": v(&tau), "aba": v(&aba),
        }));
    }
    println!(
        "{}",
        serde_json::to_string_pretty(&json!({"generator": "rmc bench_models", "models": models})).unwrap_or_default()
    );
}
