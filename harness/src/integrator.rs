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

#[cfg(test)]
mod tests {
    //! The shipped scenarios' `plant.substeps` resolve their closed loops: against 16 substeps,
    //! on the lowest and highest corners of Ψ and one draw, 1 s of the loop differs by less than
    //! 1 µrad in position and 1 mrad/s in velocity (the scenarios' own figures, from the example
    //! `integrator_error`, are 9·10⁻⁷ rad and below; a count of a 20-bit encoder is 6 µrad).
    use super::*;
    use std::path::Path;

    #[test]
    fn the_scenarios_substeps_resolve_their_closed_loops() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        for file in ["config/default-scenario.toml", "examples/kelly.toml", "examples/panda.toml", "examples/ur5.toml"]
        {
            let s = Scenario::load(&root.join(file)).unwrap();
            for label in ["corner lower", "corner upper", "seed 1"] {
                let (x, _) = closed_loop_states(&s, label, s.plant().substeps, 1.0).unwrap();
                let (reference, _) = closed_loop_states(&s, label, 16, 1.0).unwrap();
                let (dq, dv) = largest_difference(&x, &reference);
                assert!(dq < 1e-6 && dv < 1e-3, "{file}, {label}: |Δq| {dq:.3e} rad, |Δq̇| {dv:.3e} rad/s");
                // Not vacuous: the loop moved.
                let moved = x.iter().map(|(q, _)| (q[0] - x[0].0[0]).abs()).fold(0.0, f64::max);
                assert!(moved > 1e-3, "{file}, {label}: joint 1 moved {moved:.3e} rad only");
            }
        }
    }

    #[test]
    fn a_coarse_step_is_caught() {
        // The same comparison sees RK4's error where it is large: 1 substep at 20 ms (50 Hz) on the
        // built-in arm, against 16.
        let mut s = Scenario::default_scenario();
        s.file.plant.period_s = 0.02;
        let (x, _) = closed_loop_states(&s, "seed 1", 1, 1.0).unwrap();
        let (reference, _) = closed_loop_states(&s, "seed 1", 16, 1.0).unwrap();
        let (dq, _) = largest_difference(&x, &reference);
        assert!(dq > 1e-6, "|Δq| {dq:.3e} rad");
    }
}
