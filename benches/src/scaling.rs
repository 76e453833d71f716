//! How the cost of one control step and of the dynamics grows with the number of joints:
//! synthetic serial chains of 2 to 16 revolute joints and the real models, timed in process
//! (median over batches of ns per call).
use rmc_control::Controller;
use rmc_dynamics::{JointMatrix, Model, Workspace};
use std::hint::black_box;
use std::time::Instant;

/// A synthetic chain of `n` revolute joints (axes alternating z, y, x), 0.25 m links, masses
/// falling from 5 kg, in rmc's TOML model format.
pub fn synthetic_chain_toml(n: usize) -> String {
    let mut s = format!("name = \"chain-{n}\"\nbase = \"base\"\ngravity = [0.0, 0.0, -9.81]\n");
    for i in 0..n {
        let axis = ["[0.0, 0.0, 1.0]", "[0.0, 1.0, 0.0]", "[1.0, 0.0, 0.0]"][i % 3];
        let m = 5.0 * 0.85f64.powi(i as i32);
        let xyz = if i == 0 { "[0.0, 0.0, 0.1]" } else { "[0.25, 0.0, 0.0]" };
        s += &format!(
            "\n[[joint]]\nname = \"j{i}\"\ntype = \"revolute\"\nlink = \"l{i}\"\nxyz = {xyz}\naxis = {axis}\n\
             inertial = {{ mass = {m:.4}, com = [0.12, 0.01, 0.0], inertia = {{ ixx = 0.01, iyy = 0.02, izz = 0.02 }} }}\n"
        );
    }
    s
}

/// Median ns per call of `f` over `batches` batches of `per_batch` calls (after a warm-up).
pub fn time_ns(per_batch: usize, batches: usize, mut f: impl FnMut(usize) -> f64) -> f64 {
    let mut sink = 0.0;
    for i in 0..per_batch {
        sink += f(i);
    }
    let mut v: Vec<f64> = (0..batches)
        .map(|_| {
            let t = Instant::now();
            for i in 0..per_batch {
                sink += f(i);
            }
            t.elapsed().as_nanos() as f64 / per_batch as f64
        })
        .collect();
    black_box(sink);
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// The plant's own share of a lockstep cycle (ns, medians): `Plant::step` (RK4 over one period
/// with the scenario's substeps) and `Plant::measure` (the sensor model), in process, on the
/// scenario's seeded plant with a held torque — what `rmc-sim` computes per cycle, without the
/// IPC — and the part of it that `Plant::prepare` does while the controller computes.
#[derive(Debug, Clone, Copy)]
pub struct PlantCycle {
    /// `step` + `measure`, prepared inside (ns).
    pub whole_ns: f64,
    /// `prepare` alone (ns, a clock read included): off the critical path in rmc-sim.
    pub prepare_ns: f64,
}

impl PlantCycle {
    /// What is left between an answer and the next state: `whole − prepare` (ns).
    pub fn critical_ns(&self) -> f64 {
        (self.whole_ns - self.prepare_ns).max(0.0)
    }
}

/// [`PlantCycle`] of a scenario.
pub fn plant_cycle_ns(s: &rmc_config::Scenario, per_batch: usize, batches: usize) -> Result<PlantCycle, String> {
    let mut plant = rmc_plant_sim::Plant::from_scenario(s, s.plant().seed).map_err(|e| e.to_string())?;
    let tau = rmc_dynamics::JointVector::zeros();
    let whole_ns = time_ns(per_batch, batches, |_| {
        plant.step(black_box(&tau));
        plant.measure().0[0]
    });
    let mut prepare = Vec::with_capacity(batches);
    for _ in 0..batches {
        let mut ns = 0u128;
        for _ in 0..per_batch {
            let t = Instant::now();
            plant.prepare();
            ns += t.elapsed().as_nanos();
            plant.step(black_box(&tau));
        }
        prepare.push(ns as f64 / per_batch as f64);
    }
    prepare.sort_by(f64::total_cmp);
    Ok(PlantCycle { whole_ns, prepare_ns: prepare[prepare.len() / 2] })
}

/// One row of the scaling table (ns per call).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Row {
    /// Model name.
    pub model: String,
    /// Joints.
    pub joints: usize,
    /// Paper law, precomputed feedforward.
    pub step_precomputed_ns: f64,
    /// Paper law, online feedforward (one modified RNEA).
    pub step_online_ns: f64,
    /// RNEA.
    pub rnea_ns: f64,
    /// CRBA.
    pub crba_ns: f64,
    /// Christoffel Coriolis matrix.
    pub coriolis_ns: f64,
    /// ABA forward dynamics.
    pub aba_ns: f64,
    /// CRBA + Cholesky forward dynamics.
    pub cholesky_ns: f64,
}

/// Times the step and the algorithms on one model.
pub fn measure(model: &Model, per_batch: usize, batches: usize) -> Row {
    let n = model.dof();
    let q = rmc_dynamics::joint_vector(&(0..n).map(|i| 0.3 - 0.1 * i as f64).collect::<Vec<_>>());
    let qd = rmc_dynamics::joint_vector(&(0..n).map(|i| 0.5 - 0.07 * i as f64).collect::<Vec<_>>());
    let (mut pre, mut onl) = crate::paper_laws(model, &q);
    let mut ws = Workspace::new();
    let mut m = JointMatrix::zeros();
    let mut c = JointMatrix::zeros();
    let k = |i: usize| (i % 2000) as u64;
    Row {
        model: model.name().to_string(),
        joints: n,
        step_precomputed_ns: time_ns(per_batch, batches, |i| pre.torque(black_box(k(i)), &q, &qd)[0]),
        step_online_ns: time_ns(per_batch, batches, |i| onl.torque(black_box(k(i)), &q, &qd)[0]),
        rnea_ns: time_ns(per_batch, batches, |_| rmc_dynamics::rnea(model, &mut ws, black_box(&q), &qd, &qd)[0]),
        crba_ns: time_ns(per_batch, batches, |_| {
            rmc_dynamics::crba(model, &mut ws, black_box(&q), &mut m);
            m[(0, 0)]
        }),
        coriolis_ns: time_ns(per_batch, batches, |_| {
            rmc_dynamics::coriolis_matrix(model, &mut ws, black_box(&q), &qd, &mut c);
            c[(0, 0)]
        }),
        aba_ns: time_ns(per_batch, batches, |_| {
            rmc_dynamics::forward_dynamics_aba(model, &mut ws, black_box(&q), &qd, &qd)[0]
        }),
        cholesky_ns: time_ns(per_batch, batches, |_| {
            rmc_dynamics::forward_dynamics_cholesky(model, &mut ws, black_box(&q), &qd, &qd)[0]
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn synthetic_chains_load_with_the_asked_joint_count() {
        for n in [2, 7, 16] {
            let m = rmc_dynamics::toml_model::from_str(&synthetic_chain_toml(n), "chain").unwrap();
            assert_eq!(m.dof(), n);
        }
        let r = measure(&rmc_dynamics::builtin("kelly-2link").unwrap(), 20, 3);
        assert!(r.step_precomputed_ns > 0.0 && r.step_online_ns > r.step_precomputed_ns);
    }
}
