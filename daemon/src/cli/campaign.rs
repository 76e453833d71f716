//! `rmcd campaign`: the Monte Carlo check of the certificate, in-process, with a table per law.
use anyhow::{Result, anyhow};
use clap::Args;
use config::{LawName, Scenario};
use serde_json::json;
use std::path::PathBuf;

/// Arguments of `rmcd campaign`.
#[derive(Debug, Args)]
pub struct CampaignArgs {
    /// Scenario file; default: the built-in scenario.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Plants drawn uniformly from Ψ (the corners that matter are added: all low, all high, and
    /// each body and the payload high against the rest low, and the reverse).
    #[arg(long, default_value_t = 200)]
    pub plants: usize,
    /// Simulated time per run (s).
    #[arg(long, default_value_t = 5.0)]
    pub duration: f64,
    /// "After settling" starts here (s).
    #[arg(long, default_value_t = 1.0)]
    pub settle: f64,
    /// Laws to run, comma-separated (paper, pd-gravity, pd-feedforward, computed-torque,
    /// slotine-li, sliding-mode, adaptive); default: the scenario's.
    #[arg(long, value_delimiter = ',')]
    pub laws: Vec<String>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Parses a law name.
pub fn law(name: &str) -> Result<LawName> {
    let v = serde_json::Value::String(name.trim().to_string());
    serde_json::from_value(v).map_err(|_| {
        anyhow!("unknown law '{name}': expected paper, pd-gravity, pd-feedforward, computed-torque, slotine-li, sliding-mode or adaptive")
    })
}

/// Runs `rmcd campaign`.
pub fn run(a: &CampaignArgs) -> Result<bool> {
    if !(a.duration > 0.0 && a.duration.is_finite()) {
        return Err(anyhow!("--duration: expected a positive number of seconds, got {}", a.duration));
    }
    let s = match &a.config {
        Some(p) => Scenario::load(p)?,
        None => Scenario::default_scenario(),
    };
    let laws: Vec<LawName> = if a.laws.is_empty() {
        vec![s.controller().law]
    } else {
        a.laws.iter().map(|l| law(l)).collect::<Result<_>>()?
    };
    let (_, cert, _) = rmcd::setup::certificate(&s)?;
    eprintln!(
        "campaign: {} plants ({} uniform draws + corners of Ψ) × {} laws, {} s each at {} Hz; certificate {} (‖e‖ ≤ {:.4} rad)",
        rmcd::campaign::plant_labels(&s, a.plants).len(),
        a.plants,
        laws.len(),
        a.duration,
        1.0 / s.plant().period_s,
        if cert.feasible { "feasible" } else { "INFEASIBLE: the envelope is ∞" },
        cert.e_bound
    );
    let res = rmcd::campaign::run(&s, &laws, a.plants, a.duration, a.settle, &cert, true)?;
    if a.json {
        let v: Vec<_> = res
            .iter()
            .map(|r| json!({"law": r.law, "plants": r.runs.len(), "rms_error": r.mean_rms_error(), "max_error_settled": r.worst_settled(), "peak_torque": r.peak_torque(), "rms_torque": r.mean_rms_torque(), "envelope_violations": r.violations(), "worst_ratio_to_envelope": r.worst_ratio()}))
            .collect();
        println!("{}", json!({"e_bound": cert.e_bound, "feasible": cert.feasible, "laws": v}));
    } else {
        println!(
            "{:<16} {:>7} {:>14} {:>18} {:>14} {:>14} {:>11} {:>12}",
            "law",
            "plants",
            "RMS ‖e‖ (rad)",
            "max ‖e‖ settled",
            "peak τ (N·m)",
            "RMS τ (N·m)",
            "violations",
            "max e/env"
        );
        for r in &res {
            println!(
                "{:<16} {:>7} {:>14.6} {:>18.6} {:>14.3} {:>14.3} {:>11} {:>12.2e}",
                r.law,
                r.runs.len(),
                r.mean_rms_error(),
                r.worst_settled(),
                r.peak_torque(),
                r.mean_rms_torque(),
                r.violations(),
                r.worst_ratio()
            );
        }
    }
    Ok(res.iter().all(|r| r.violations() == 0))
}
