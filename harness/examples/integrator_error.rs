//! How many RK4 substeps a scenario's plant needs: its closed loop run with 1, 2, 4 and 8
//! substeps per period against 64, on Ψ's corners and 4 random draws (the campaign's plants),
//! printing the largest difference of the true joint positions (rad) and velocities (rad/s)
//! over the run and the plant's step time (µs per period).
//! `cargo run --release -p rmc-harness --example integrator_error -- [scenario.toml …] [--seconds S]`
use rmc_config::Scenario;
use rmc_harness::campaign::plant_labels;
use rmc_harness::integrator::{closed_loop_states, largest_difference};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seconds = match args.iter().position(|a| a == "--seconds") {
        Some(i) => args
            .get(i + 1)
            .and_then(|x| x.parse::<f64>().ok())
            .filter(|x| *x > 0.0)
            .ok_or_else(|| anyhow::anyhow!("--seconds: expected a positive number of seconds"))?,
        None => 5.0,
    };
    let mut files: Vec<Option<&String>> = args.iter().filter(|a| a.ends_with(".toml")).map(Some).collect();
    if files.is_empty() {
        files.push(None);
    }
    for f in files {
        let s = match f {
            Some(p) => Scenario::load(std::path::Path::new(p))?,
            None => Scenario::default_scenario(),
        };
        let labels = plant_labels(&s, 4);
        eprintln!("{}: the 64-substep references of {} plants…", s.model.name(), labels.len());
        let refs =
            labels.iter().map(|l| Ok(closed_loop_states(&s, l, 64, seconds)?.0)).collect::<anyhow::Result<Vec<_>>>()?;
        println!(
            "{} ({}, {seconds} s at {} Hz; the scenario has {} substeps), {} plants (Ψ's corners and 4 draws), against 64 substeps:",
            s.model.name(),
            f.map_or("built-in", |p| p.as_str()),
            (1.0 / s.plant().period_s).round(),
            s.plant().substeps,
            labels.len()
        );
        println!("  substeps | max |Δq| (rad) | max |Δq̇| (rad/s) | plant step (µs/period)");
        for n in [1u32, 2, 4, 8] {
            let (mut dq, mut dv, mut us) = (0.0f64, 0.0f64, 0.0);
            for (l, reference) in labels.iter().zip(&refs) {
                let (x, t) = closed_loop_states(&s, l, n, seconds)?;
                let (a, b) = largest_difference(&x, reference);
                (dq, dv, us) = (dq.max(a), dv.max(b), us + t * 1e6 / labels.len() as f64);
            }
            println!("  {n:>8} | {dq:>14.3e} | {dv:>16.3e} | {us:>8.2}");
        }
    }
    Ok(())
}
