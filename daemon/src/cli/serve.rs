//! `rmcd serve`: run the daemon.
//!
//! The string choices (`--trigger`, `--wait`, `--law`) are clap [`ValueEnum`]s mirroring the
//! scenario's enums (rmc-config does not depend on clap), so a bad value is clap's error with
//! the possible values listed.
use anyhow::Result;
use clap::{Args, ValueEnum};
use rmc_config::{LawName, Trigger, WaitStrategy};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// Arguments of `rmcd serve`.
#[derive(Debug, Args)]
pub struct ServeArgs {
    /// Scenario file; default: the built-in scenario.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// What starts a cycle (overrides [timing] trigger).
    #[arg(long, value_enum)]
    pub trigger: Option<TriggerArg>,
    /// How the control thread waits (overrides [timing] wait).
    #[arg(long, value_enum)]
    pub wait: Option<WaitArg>,
    /// Warm the law's answer path this long before each expected state (µs; 0: never;
    /// overrides [timing] warm_us).
    #[arg(long, value_name = "US")]
    pub warm_us: Option<u64>,
    /// Control law (overrides [controller] law).
    #[arg(long, value_enum)]
    pub law: Option<LawArg>,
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

/// `--trigger`: [`Trigger`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum TriggerArg {
    /// Answer each state as it arrives (the plant is the clock).
    Event,
    /// The daemon's own absolute-time clock; each cycle reads the newest state.
    Periodic,
}

impl From<TriggerArg> for Trigger {
    fn from(t: TriggerArg) -> Trigger {
        match t {
            TriggerArg::Event => Trigger::Event,
            TriggerArg::Periodic => Trigger::Periodic,
        }
    }
}

/// `--wait`: [`WaitStrategy`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum WaitArg {
    /// Block on the state's event (or the clock).
    Block,
    /// Busy-poll, in windows bounded by one period.
    Spin,
    /// Sleep until just before the expected arrival, spin a bounded window, then block.
    Hybrid,
}

impl From<WaitArg> for WaitStrategy {
    fn from(w: WaitArg) -> WaitStrategy {
        match w {
            WaitArg::Block => WaitStrategy::Block,
            WaitArg::Spin => WaitStrategy::Spin,
            WaitArg::Hybrid => WaitStrategy::Hybrid,
        }
    }
}

/// `--law`: [`LawName`] (the same kebab-case names as the scenario's `[controller] law`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum LawArg {
    /// The paper's law: nominal feedforward on the desired trajectory, PD on e_s, −k_c‖e‖² e_s.
    Paper,
    /// PD on e_s plus nominal gravity G0(q).
    PdGravity,
    /// The paper's law with k_c = 0.
    PdFeedforward,
    /// Computed torque with the nominal model.
    ComputedTorque,
    /// Slotine–Li passivity-based law with fixed nominal parameters.
    SlotineLi,
    /// Sliding mode with a boundary layer.
    SlidingMode,
    /// Adaptive Slotine–Li (regressor, projection onto Ψ).
    Adaptive,
}

impl From<LawArg> for LawName {
    fn from(l: LawArg) -> LawName {
        match l {
            LawArg::Paper => LawName::Paper,
            LawArg::PdGravity => LawName::PdGravity,
            LawArg::PdFeedforward => LawName::PdFeedforward,
            LawArg::ComputedTorque => LawName::ComputedTorque,
            LawArg::SlotineLi => LawName::SlotineLi,
            LawArg::SlidingMode => LawName::SlidingMode,
            LawArg::Adaptive => LawName::Adaptive,
        }
    }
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
        trigger: a.trigger.map(Trigger::from),
        wait: a.wait.map(WaitStrategy::from),
        law: a.law.map(LawName::from),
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
        warm_us: a.warm_us,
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

#[cfg(test)]
mod tests {
    use super::{LawArg, TriggerArg, WaitArg};
    use clap::ValueEnum;
    use rmc_config::{LawName, Trigger, WaitStrategy};

    /// The command line's names are the scenario's (serde) names of the same choice.
    #[test]
    fn choices_are_spelled_as_in_the_scenario() {
        fn name<T: ValueEnum>(v: &T) -> serde_json::Value {
            v.to_possible_value().map(|p| p.get_name().to_string()).into()
        }
        for a in LawArg::value_variants() {
            assert_eq!(serde_json::to_value(LawName::from(*a)).unwrap(), name(a));
        }
        for a in TriggerArg::value_variants() {
            assert_eq!(serde_json::to_value(Trigger::from(*a)).unwrap(), name(a));
        }
        for a in WaitArg::value_variants() {
            assert_eq!(serde_json::to_value(WaitStrategy::from(*a)).unwrap(), name(a));
        }
    }
}
