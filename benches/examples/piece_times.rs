//! The pieces of the plant's RK4 step, each timed alone on a scenario's true model (best of 30
//! batches of 2000 calls, ns): ABA (and beside it ABA with dense transforms, the reference of
//! the aligned path, `rmc_dynamics::aligned`), the bias `C q̇ + G` by RNEA and gravity (each
//! beside its dense-transform reference too), CRBA, CRBA +
//! Cholesky, the Cholesky solve, forward dynamics by CRBA + Cholesky, and the friction torque — what
//! `plant_profile`'s critical path is made of (a prepared step: two solves, one bias, two ABAs,
//! three friction evaluations).
//! `cargo run --release -p rmc-benches --example piece_times -- [scenario.toml]`
use rmc_dynamics::forward::{cholesky_factor_in_place, cholesky_solve_factored, forward_dynamics_aba_dense};
use rmc_dynamics::{
    JointMatrix, JointVector, Workspace, bias, crba, forward_dynamics, forward_dynamics_cholesky, gravity,
    gravity_dense, rnea_dense,
};
use std::hint::black_box;
use std::time::Instant;

fn time(name: &str, mut f: impl FnMut() -> f64) {
    let (mut best, mut sink) = (f64::MAX, 0.0);
    for _ in 0..30 {
        let t0 = Instant::now();
        for _ in 0..2000 {
            sink += f();
        }
        best = best.min(t0.elapsed().as_nanos() as f64 / 2000.0);
    }
    println!("{name:<34} {best:7.0} ns  [{sink:.1e}]");
}

fn main() {
    let s = match std::env::args().nth(1) {
        Some(p) => rmc_config::Scenario::load(std::path::Path::new(&p)).expect("scenario"),
        None => rmc_config::Scenario::default_scenario(),
    };
    let plant = rmc_plant_sim::Plant::from_scenario(&s, 1).expect("plant");
    let m = plant.true_model().clone();
    let n = m.dof();
    println!("{}: {n} joints", s.model.name());
    let mut ws = Workspace::new();
    let (mut q, mut qd) = (JointVector::zeros(), JointVector::zeros());
    for i in 0..n {
        q[i] = 0.3 + 0.1 * i as f64;
        qd[i] = 0.2 - 0.05 * i as f64;
    }
    let tau = JointVector::repeat(1.0);
    let mut mm = JointMatrix::zeros();
    time("ABA", || forward_dynamics(&m, &mut ws, black_box(&q), &qd, &tau)[0]);
    time("ABA, dense transforms", || forward_dynamics_aba_dense(&m, &mut ws, black_box(&q), &qd, &tau)[0]);
    time("bias (RNEA, q̈ = 0)", || bias(&m, &mut ws, black_box(&q), &qd)[0]);
    let zero = JointVector::zeros();
    time("bias, dense transforms", || rnea_dense(&m, &mut ws, black_box(&q), &qd, &zero)[0]);
    time("gravity", || gravity(&m, &mut ws, black_box(&q))[0]);
    time("gravity, dense transforms", || gravity_dense(&m, &mut ws, black_box(&q))[0]);
    time("CRBA", || {
        crba(&m, &mut ws, black_box(&q), &mut mm);
        mm[(0, 0)]
    });
    time("CRBA + Cholesky factor", || {
        crba(&m, &mut ws, black_box(&q), &mut mm);
        cholesky_factor_in_place(&mut mm, n);
        mm[(0, 0)]
    });
    let mut l = JointMatrix::zeros();
    crba(&m, &mut ws, &q, &mut l);
    assert!(cholesky_factor_in_place(&mut l, n), "M(q) not positive definite");
    time("Cholesky solve", || {
        let mut r = black_box(tau);
        cholesky_solve_factored(&l, n, &mut r);
        r[0]
    });
    time("forward dynamics, CRBA + Cholesky", || forward_dynamics_cholesky(&m, &mut ws, black_box(&q), &qd, &tau)[0]);
    let friction = plant.friction().clone();
    time("friction torque", || friction.torque(black_box(&qd))[0]);
}
