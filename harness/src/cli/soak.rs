//! `rmc soak`: the pair for a long time, every cycle accounted, memory at start and end.
use anyhow::Result;
use clap::Args;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// Arguments of `rmc soak`.
#[derive(Debug, Args)]
pub struct SoakArgs {
    /// Scenario file; default: the built-in scenario (1 kHz).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Plant time to run (s), e.g. 600 for ten minutes.
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    pub duration: f64,
    /// Output folder (the processes' records and soak-summary.json).
    #[arg(long, default_value = "out/soak", value_name = "DIR")]
    pub out: PathBuf,
    /// Print the account as JSON.
    #[arg(long)]
    pub json: bool,
    /// No progress line.
    #[arg(long)]
    pub quiet: bool,
    /// The verdict fails when more than this fraction of the states published miss their
    /// deadline (0.001: one in a thousand).
    #[arg(long, default_value_t = rmc_harness::soak::DEFAULT_MAX_MISS_RATE, value_name = "FRACTION")]
    pub max_miss_rate: f64,
}

/// Runs `rmc soak`; Ok(false) when a cycle is unaccounted, a fault happened or memory grew.
pub fn run(a: &SoakArgs) -> Result<bool> {
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, stop.clone())?;
    }
    let o = rmc_harness::soak::SoakOptions {
        config: a.config.clone(),
        duration_s: a.duration,
        out: a.out.clone(),
        quiet: a.quiet || a.json,
        max_miss_rate: a.max_miss_rate,
    };
    let acc = rmc_harness::soak::soak(&o, stop)?;
    if a.json {
        println!("{}", serde_json::to_string(&acc)?);
    } else {
        print_account(&acc, a);
    }
    Ok(acc.ok)
}

/// The account in three lines for a person, and where the files are.
fn print_account(acc: &rmc_summary::SoakSummary, a: &SoakArgs) {
    let f = |v: Option<f64>| v.map(|x| format!("{x:.1}")).unwrap_or_else(|| "–".into());
    let null = |v: Option<f64>| v.map_or_else(|| "null".to_string(), |x| x.to_string());
    println!(
        "soak {} s: {} states published, {} answered in time, {} misses ({:.3} %, limit {:.3} %), {} late; every cycle accounted: {}; the daemon's {} answers agree: {}; faults {}",
        a.duration,
        acc.states_published,
        acc.answered_in_time,
        acc.misses,
        acc.miss_rate.unwrap_or(f64::NAN) * 100.0,
        a.max_miss_rate * 100.0,
        acc.late_answers,
        acc.every_cycle_accounted,
        acc.daemon_cycles,
        acc.daemon_answers_agree,
        acc.faults
    );
    let (r, t) = (&acc.response_us, &acc.rtt_us);
    println!(
        "response p50 {} µs, p99 {} µs, p99.99 {} µs, max {} µs; round trip p99 {} µs, max {} µs",
        f(r.p50),
        f(r.p99),
        f(r.p9999),
        f(r.max),
        f(t.p99),
        f(t.max)
    );
    let m = &acc.rss_kb;
    println!(
        "resident memory: rmcd {} → {} kB ({:+} kB), rmc-sim {} → {} kB ({:+} kB); no growth: {}; page faults/cycle {}, allocations/cycle {}",
        m.rmcd.start,
        m.rmcd.end,
        m.rmcd.growth,
        m.rmc_sim.start,
        m.rmc_sim.end,
        m.rmc_sim.growth,
        acc.no_memory_growth,
        acc.page_faults_per_cycle,
        null(acc.allocations_per_cycle)
    );
    println!("files: {}/soak-summary.json, serve/, plant/", a.out.display());
}
