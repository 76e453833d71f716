//! `rmc demo`: plant and daemon as two processes, a report at the end.
use anyhow::{Result, anyhow};
use clap::Args;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// Arguments of `rmc demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Scenario file; default: the built-in scenario (`rmc-sim --print-default-config`).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Plant time per run (s).
    #[arg(long, default_value_t = 20.0, value_name = "S", allow_hyphen_values = true)]
    pub duration: f64,
    /// Output folder (report.md, summary.json, PNGs, the processes' records).
    #[arg(long, default_value = "out/demo", value_name = "DIR")]
    pub out: PathBuf,
    /// Run once per law and compare: e.g. paper,pd-gravity,computed-torque,sliding-mode.
    #[arg(long, value_name = "LAW,LAW,…", value_delimiter = ',')]
    pub compare: Vec<String>,
    /// Seed of the plant's draw from Ψ (default: the scenario's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Wait strategy of the daemon (default: the scenario's).
    #[arg(long, value_parser = ["block", "spin", "hybrid"])]
    pub wait: Option<String>,
    /// Trigger of the daemon (default: the scenario's).
    #[arg(long, value_parser = ["event", "periodic"])]
    pub trigger: Option<String>,
    /// Print summary.json instead of the report.
    #[arg(long)]
    pub json: bool,
    /// No progress line.
    #[arg(long)]
    pub quiet: bool,
    /// No pictures.
    #[arg(long)]
    pub no_plots: bool,
    /// Passed to `rmcd serve`: run as root although the scenario can be changed by others.
    #[arg(long)]
    pub allow_insecure_config: bool,
    /// Passed to `rmc-sim`: each torque takes effect when it arrived, so the daemon's latency
    /// acts on the motion (the envelope's start is then the certificate's delayed one).
    #[arg(long)]
    pub torque_at_arrival: bool,
}

/// Runs `rmc demo`; Ok(false) when a run left the envelope or faulted.
pub fn run(a: &DemoArgs) -> Result<bool> {
    let compare = a
        .compare
        .iter()
        .map(|l| super::campaign::law(l).map_err(|e| anyhow!("--compare: {e}")))
        .collect::<Result<Vec<_>>>()?;
    if !a.compare.is_empty() && compare.is_empty() {
        return Err(anyhow!("--compare: expected a comma-separated list of laws"));
    }
    let mut serve_args = Vec::new();
    if let Some(w) = &a.wait {
        serve_args.extend(["--wait".to_string(), w.clone()]);
    }
    if a.allow_insecure_config {
        serve_args.push("--allow-insecure-config".to_string());
    }
    if let Some(t) = &a.trigger {
        serve_args.extend(["--trigger".to_string(), t.clone()]);
    }
    let opts = rmc_harness::demo::DemoOptions {
        config: a.config.clone(),
        duration_s: a.duration,
        out: a.out.clone(),
        compare,
        seed: a.seed,
        serve_args,
        quiet: a.quiet || a.json,
        no_plots: a.no_plots,
        torque_at_arrival: a.torque_at_arrival,
    };
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, stop.clone())?;
    }
    let out = rmc_harness::demo::run_demo(&opts, stop)?;
    if a.json {
        println!("{}", serde_json::to_string(&out.summary)?);
    } else {
        println!("{}", out.report);
    }
    Ok(out.ok)
}
