//! `rmc tune`: gains by measurement where no certificate holds ([`rmc_harness::tune`]), then a
//! campaign on the tuned gains and the TOML lines to paste.
use anyhow::{Result, anyhow};
use clap::Args;
use rmc_config::Scenario;
use rmc_harness::tune::{self, TuneOptions};
use std::path::PathBuf;

/// Arguments of `rmc tune`.
#[derive(Debug, Args)]
pub struct TuneArgs {
    /// Scenario file; default: the built-in scenario.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Uniform draws from Ψ the search runs on, beside Ψ's corners.
    #[arg(long, default_value_t = 4)]
    pub plants: usize,
    /// Simulated time per run (s).
    #[arg(long, default_value_t = 5.0)]
    pub duration: f64,
    /// "Settled" from here (s).
    #[arg(long, default_value_t = 1.0)]
    pub settle: f64,
    /// Sweeps of the coordinate search at most.
    #[arg(long, default_value_t = 4)]
    pub sweeps: usize,
    /// The largest torque-increment flip rate (%) a tuned gain set may show on any joint and plant
    /// (the campaign flags chatter above 20 %).
    #[arg(long, default_value_t = 5.0)]
    pub max_flip: f64,
    /// Uniform draws of the campaign that checks the tuned gains afterwards (0: none).
    #[arg(long, default_value_t = 100)]
    pub validate: usize,
    /// The controller's response after each state (µs, 0 to the deadline D): every torque of the
    /// search and of the check acts this much later (on top of `plant.actuation_delay_s`).
    #[arg(long, default_value_t = 0.0)]
    pub response_us: f64,
    /// Skip the delay margin: how much extra actuation delay the tuned gains take on the
    /// search's plants before a run chatters or saturates or their error doubles.
    #[arg(long)]
    pub no_delay_margin: bool,
}

fn list(v: &[f64]) -> String {
    format!("[{}]", v.iter().map(|x| format!("{x:.4}")).collect::<Vec<_>>().join(", "))
}

/// Runs `rmc tune`: succeeds when the tuned gains are smooth on every plant of the search and of
/// the check.
pub fn run(a: &TuneArgs) -> Result<bool> {
    if !(a.max_flip > 0.0 && a.max_flip <= 100.0) {
        return Err(anyhow!("--max-flip: expected a percentage in (0, 100], got {}", a.max_flip));
    }
    if a.sweeps == 0 {
        return Err(anyhow!("--sweeps: expected at least 1"));
    }
    if !(a.duration > 0.0 && a.duration.is_finite()) {
        return Err(anyhow!("--duration: expected a positive number of seconds, got {}", a.duration));
    }
    if !(a.settle >= 0.0 && a.settle < a.duration) {
        return Err(anyhow!("--settle: expected seconds in [0, --duration = {}), got {}", a.duration, a.settle));
    }
    let s = match &a.config {
        Some(p) => Scenario::load(p)?,
        None => Scenario::default_scenario(),
    };
    let o = TuneOptions {
        plants: a.plants,
        duration_s: a.duration,
        settle_s: a.settle,
        sweeps: a.sweeps,
        max_flip_rate: a.max_flip / 100.0,
        response_us: a.response_us,
        progress: true,
    };
    let sim = rmc_harness::campaign::with_response(&s, a.response_us)?;
    let name = a.config.as_ref().map(|p| p.display().to_string()).unwrap_or_else(|| "the built-in scenario".into());
    eprintln!(
        "tune: {name}, law {:?}: per-joint k_a and μ by measurement on {} plants of Ψ ({} uniform draws + corners), {} s each at {} Hz, each torque acting {:.0} µs after its state, smooth with a margin (flip rate ≤ {} % after {} s, torque below 99.5 % of the limits throughout); NOT a proof",
        s.controller().law,
        rmc_harness::campaign::plant_labels(&s, a.plants).len(),
        a.plants,
        a.duration,
        1.0 / s.plant().period_s,
        sim.plant().actuation_delay_s * 1e6,
        a.max_flip,
        a.settle
    );
    let t = tune::tune(&s, &o)?;
    let n = t.best.gains.n;
    let v = |x: &rmc_dynamics::JointVector| x.iter().take(n).copied().collect::<Vec<f64>>();
    println!(
        "search: {} gain sets on {} plants; k_a capped at {} N·m·s/rad (k_a,i·h·max (M0⁻¹)_ii ≤ {}, h = {:.2} ms: the torque's worst age)",
        t.evaluations,
        t.plants,
        list(&t.k_a_caps),
        tune::KAPPA_MAX,
        1e3 * rmcd::setup::hold_s(&s)?
    );
    println!(
        "  scenario's gains  k_a = {} N·m·s/rad, μ = {} 1/s: {}",
        list(&v(&t.start.gains.k_a)),
        list(&v(&t.start.gains.mu)),
        tune::describe(&t.start)
    );
    println!(
        "  tuned gains       k_a = {} N·m·s/rad, μ = {} 1/s: {}",
        list(&v(&t.best.gains.k_a)),
        list(&v(&t.best.gains.mu)),
        tune::describe(&t.best)
    );
    let mut smooth = t.best.smooth;
    if a.validate > 0 {
        let mut c = sim.clone();
        c.k_a = v(&t.best.gains.k_a);
        c.mu = v(&t.best.gains.mu);
        let labels = tune::check_labels(&c, a.plants, a.validate);
        eprintln!(
            "tune: checking the tuned gains for {} s on Ψ's corners again and {} draws the search did not see (seeds {}–{})",
            2.0 * a.duration,
            a.validate,
            a.plants + 1,
            a.plants + a.validate
        );
        let runs = rmc_harness::campaign::run_plants(
            &c,
            &labels,
            c.controller().law,
            rmcd::setup::gains(&c),
            None,
            (2.0 * a.duration, a.settle),
            &|| {},
        )?;
        let r = &rmc_harness::campaign::LawSummary { law: String::new(), checked: false, gain_scale: 1.0, runs };
        println!(
            "check: {} plants, {} s each: worst settled ‖e‖ {:.3e} rad, RMS ‖e‖ {:.3e} rad, peak τ {:.2} N·m, worst flip rate {:.1} %, chatter {}/{}, saturate {}/{}",
            r.runs.len(),
            2.0 * a.duration,
            r.worst_settled(),
            r.mean_rms_error(),
            r.peak_torque(),
            100.0 * r.worst_flip_rate(),
            r.chattering_runs(),
            r.runs.len(),
            r.saturating_runs(),
            r.runs.len()
        );
        smooth &= r.chattering_runs() == 0 && r.saturating_runs() == 0;
    }
    if !a.no_delay_margin && t.best.smooth {
        let labels = rmc_harness::campaign::plant_labels(&s, a.plants);
        eprintln!("tune: the delay margin of the tuned gains: {} (the search's)", tune::margin_plan(&s, labels.len()));
        let m = tune::delay_margin(&s, &labels, (s.controller().law, t.best.gains), t.best.worst_settled, &o)?;
        let why = m.outcome(s.plant().period_s);
        println!(
            "delay margin: {:.3} ms of extra actuation delay keeps the tuned gains unflagged (no chatter, no saturation) and within {}× their settled ‖e‖ ({why}); {} gain sets on the search's plants: a measurement, not a bound",
            m.passed_s * 1e3,
            tune::MARGIN_ERROR_GROWTH,
            m.evaluations
        );
    }
    println!("\n[controller]   # tuned by `rmc tune` (measured, not certified)");
    println!("k_a = {}", list(&v(&t.best.gains.k_a)));
    println!("mu = {}", list(&v(&t.best.gains.mu)));
    if !t.best.smooth {
        eprintln!("tune: no gains found that are smooth with the margin on every plant of the search");
    }
    Ok(smooth)
}
