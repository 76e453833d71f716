//! How well the plant's RK4 resolves a scenario's closed loop: the same loop (the scenario's law
//! and gains, the same drawn plant, noise and disturbance — every seed equal, so that only the
//! integration differs) run with two substep counts, compared sample by sample. This is what
//! `plant.substeps` is chosen by (`cargo run --release -p rmc-harness --example
//! integrator_error -- F`).
use anyhow::Result;
use rmc_config::{LawName, Scenario};
use rmcd::setup;

/// The true joint positions (rad) and velocities (rad/s) after each period.
pub type States = Vec<(Vec<f64>, Vec<f64>)>;

/// The true state `(q, q̇)` after each period of `seconds` of the scenario's closed loop (the
/// paper law with the scenario's gains) on the campaign's plant `label`
/// ([`crate::campaign::plant_labels`]), the plant stepped with `substeps` RK4 substeps; and the
/// mean plant step (s per period).
pub fn closed_loop_states(s: &Scenario, label: &str, substeps: u32, seconds: f64) -> Result<(States, f64)> {
    let mut c = s.clone();
    c.file.plant.substeps = substeps;
    let mut plant = crate::campaign::make_plant(&c, label)?;
    let mut ctl = setup::controller_with(&c, LawName::Paper, seconds, setup::gains(&c))?;
    let n = plant.dof();
    let steps = (seconds / c.plant().period_s).round() as u64;
    let mut out = Vec::with_capacity(steps as usize);
    let mut busy = 0.0;
    for k in 0..steps {
        let (q, qd) = plant.measure();
        let tau = ctl.torque(k, &q, &qd);
        let t = std::time::Instant::now();
        plant.step(&tau);
        busy += t.elapsed().as_secs_f64();
        let (q, qd) = plant.state();
        out.push((q.iter().take(n).copied().collect(), qd.iter().take(n).copied().collect()));
    }
    Ok((out, busy / steps.max(1) as f64))
}

/// The largest `|q − q_ref|` (rad) and `|q̇ − q̇_ref|` (rad/s) over two runs of
/// [`closed_loop_states`], any joint, any sample; infinite where either is not finite.
pub fn largest_difference(x: &States, reference: &States) -> (f64, f64) {
    let (mut dq, mut dv) = (0.0f64, 0.0f64);
    let worst = |m: f64, a: f64, b: f64| if (a - b).is_finite() { m.max((a - b).abs()) } else { f64::INFINITY };
    for ((q, v), (qr, vr)) in x.iter().zip(reference) {
        for i in 0..q.len() {
            dq = worst(dq, q[i], qr[i]);
            dv = worst(dv, v[i], vr[i]);
        }
    }
    (dq, dv)
}
