//! The shipped scenarios' `plant.substeps` resolve their closed loops: against 16 substeps, on
//! the lowest and highest corners of Ψ and one draw, 1 s of the loop differs by less than
//! 1 µrad in position and 1 mrad/s in velocity (the scenarios' own figures, from the example
//! `integrator_error`, are 1e-7 rad and below; an encoder count of a 20-bit encoder is 6 µrad).
use rmc_config::Scenario;
use rmc_harness::integrator::{closed_loop_states, largest_difference};
use std::path::Path;

#[test]
fn the_scenarios_substeps_resolve_their_closed_loops() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    for file in ["config/default-scenario.toml", "examples/kelly.toml", "examples/panda.toml", "examples/ur5.toml"] {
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
