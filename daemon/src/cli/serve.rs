//! `rmcd serve`: run the daemon.
use anyhow::Result;
use clap::Args;
use rmc_config::{Trigger, WaitStrategy};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// Arguments of `rmcd serve`.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Scenario file; default: the built-in scenario.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// event: answer each state as it arrives; periodic: own absolute-time clock.
    #[arg(long, value_parser = ["event", "periodic"])]
    pub trigger: Option<String>,
    /// block | spin | hybrid.
    #[arg(long, value_parser = ["block", "spin", "hybrid"])]
    pub wait: Option<String>,
    /// Control law (overrides [controller] law).
    #[arg(long)]
    pub law: Option<String>,
    /// Robot name (overrides robot.name).
    #[arg(long)]
    pub robot: Option<String>,
    /// Stop after this many seconds (default: run until SIGTERM/SIGINT).
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Write serve-summary.json, the .hgrm percentile files, intervals.hlog, cycles.csv and cycles.mcap here.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// CPU of the control thread.
    #[arg(long)]
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority (0: none).
    #[arg(long)]
    pub priority: Option<u8>,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    pub json: bool,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
    /// Fault injection for tests: hang the control loop after S seconds (the watchdog stops).
    #[arg(long, value_name = "S")]
    pub inject_stall: Option<f64>,
    /// Run as root although the scenario or model files can be changed by other users.
    #[arg(long)]
    pub allow_insecure_config: bool,
    /// No per-cycle recording (cycles.csv, cycles.mcap) in --out; the summary and histograms stay.
    #[arg(long)]
    pub no_record: bool,
    /// Serve Prometheus metrics (GET /metrics) on ADDR: HOST:PORT, or a port (on 127.0.0.1);
    /// overrides [service] metrics.
    #[arg(long, value_name = "ADDR")]
    pub metrics: Option<String>,
    /// The control thread owns its CPU: spin the whole period, never rest or block (with
    /// --wait spin; needs sched_rt_runtime_us = -1, refused otherwise). As [timing]
    /// dedicated_core = true.
    #[arg(long)]
    pub dedicated_core: bool,
}

/// Runs `rmcd serve`; returns the exit code.
pub fn run(a: &ServeArgs) -> Result<u8> {
    if let Some(d) = a.duration
        && !(d > 0.0 && d.is_finite())
    {
        anyhow::bail!("--duration: expected a positive number of seconds, got {d}");
    }
    let opts = rmcd::serve::ServeOptions {
        config: a.config.clone(),
        trigger: a.trigger.as_deref().map(|t| if t == "periodic" { Trigger::Periodic } else { Trigger::Event }),
        wait: a.wait.as_deref().map(|w| match w {
            "block" => WaitStrategy::Block,
            "spin" => WaitStrategy::Spin,
            _ => WaitStrategy::Hybrid,
        }),
        law: a.law.as_deref().map(rmcd::setup::law).transpose()?,
        robot: a.robot.clone(),
        duration: a.duration,
        out: a.out.clone(),
        cpu: a.cpu,
        priority: a.priority,
        quiet: a.quiet,
        stall_after: a.inject_stall,
        allow_insecure_config: a.allow_insecure_config,
        no_record: a.no_record,
        metrics: a.metrics.clone(),
        dedicated_core: a.dedicated_core,
    };
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, stop.clone())?;
    }
    let report = rmcd::serve::serve(&opts, stop)?;
    if report.code != 0 {
        return Ok(report.code);
    }
    if a.json {
        println!("{}", report.summary);
    } else {
        let s = &report.summary;
        let r = &s["metrics"]["response_us"];
        println!(
            "rmcd: {} cycles, {} deadline misses, {} faults (state {}, cause: {}); response p50 {} µs, p99 {} µs, max {} µs; real time granted: {}",
            s["cycles"],
            s["deadline_misses"],
            s["faults"],
            s["state"].as_str().unwrap_or("?"),
            s["fault_cause"].as_str().unwrap_or("?"),
            r["p50"],
            r["p99"],
            r["max"],
            s["realtime_granted"]
        );
    }
    Ok(0)
}
