//! `rmcd soak`: the pair (rmc-sim + rmcd serve) for a long time at the scenario's rate, then an
//! account of every cycle and of the memory at start and end.
use crate::demo::pair::{self, PairOptions};
use anyhow::{Result, anyhow};
use config::Scenario;
use serde_json::{Value, json};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// Options of `rmcd soak`.
#[derive(Debug, Clone)]
pub struct SoakOptions {
    /// Scenario (none: the built-in default).
    pub config: Option<PathBuf>,
    /// Plant time (s).
    pub duration_s: f64,
    /// Output folder.
    pub out: PathBuf,
    /// No progress line.
    pub quiet: bool,
}

/// Resident-memory growth (kB) from the first sample to the end that still counts as none:
/// the first touches of pages already locked, kernel bookkeeping.
pub const RSS_GROWTH_LIMIT_KB: u64 = 1024;

/// The account of a soak, and whether it holds: every state published is answered in time or
/// counted as a miss, the daemon answered every state it saw, no fault, no memory growth.
pub fn account(sim: &Value, serve: &Value, serve_rss: (u64, u64, u64), sim_rss: (u64, u64, u64)) -> (Value, bool) {
    let n = |v: &Value, k: &str| v[k].as_u64().unwrap_or(0);
    let published = n(sim, "cycles");
    let answered = n(sim, "answered");
    let misses = n(sim, "misses");
    let accounted = answered + misses == published;
    let growth = |m: (u64, u64, u64)| m.1 as i64 - m.0 as i64;
    let no_growth = growth(serve_rss) <= RSS_GROWTH_LIMIT_KB as i64 && growth(sim_rss) <= RSS_GROWTH_LIMIT_KB as i64;
    let faults = n(serve, "faults");
    let ok = accounted && no_growth && faults == 0 && published > 0;
    (
        json!({
            "states_published": published,
            "answered_in_time": answered,
            "misses": misses,
            "late_answers": n(sim, "late"),
            "out_of_order": n(sim, "out_of_order"),
            "invalid": n(sim, "invalid"),
            "plant_overruns": n(sim, "plant_overruns"),
            "every_cycle_accounted": accounted,
            "daemon_cycles": n(serve, "cycles"),
            "daemon_deadline_misses": n(serve, "deadline_misses"),
            "daemon_skipped_states": n(serve, "skipped_states"),
            "faults": faults,
            "response_us": serve["metrics"]["response_us"],
            "rtt_us": sim["rtt_us"],
            "rss_kb": {
                "rmcd": {"start": serve_rss.0, "end": serve_rss.1, "peak": serve_rss.2, "growth": growth(serve_rss)},
                "rmc_sim": {"start": sim_rss.0, "end": sim_rss.1, "peak": sim_rss.2, "growth": growth(sim_rss)},
                "growth_limit": RSS_GROWTH_LIMIT_KB,
            },
            "no_memory_growth": no_growth,
            "page_faults_per_cycle": serve["page_faults_per_cycle"],
            "allocations_per_cycle": serve["allocations"]["steady_state_per_cycle"],
            "realtime_granted": serve["realtime_granted"],
            "ok": ok,
        }),
        ok,
    )
}

/// Runs the soak; returns its account and whether it holds.
pub fn soak(o: &SoakOptions, stop: Arc<AtomicBool>) -> Result<(Value, bool)> {
    if !(o.duration_s > 0.0 && o.duration_s.is_finite()) {
        return Err(anyhow!("--duration: expected a positive number of seconds, got {}", o.duration_s));
    }
    let s = match &o.config {
        Some(p) => Scenario::load(p)?,
        None => Scenario::default_scenario(),
    };
    crate::serve::check_config_ownership(&s, false)?;
    std::fs::create_dir_all(&o.out)?;
    let mut p =
        PairOptions::new(&format!("soak-{}", std::process::id()), "paper", o.duration_s, &o.out, s.plant().period_s);
    p.config = o.config.clone();
    p.quiet = o.quiet;
    let out = pair::run_pair(&p, "[soak]", &stop)?;
    let (mut acc, ok) = account(&out.sim, &out.serve, out.serve_rss_kb, out.sim_rss_kb);
    acc["duration_s"] = json!(o.duration_s);
    acc["wall_s"] = json!(out.wall_s);
    acc["interrupted"] = json!(out.interrupted);
    std::fs::write(o.out.join("soak-summary.json"), serde_json::to_string_pretty(&acc)?)?;
    Ok((acc, ok))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_account_catches_lost_cycles_faults_and_growth() {
        let sim = json!({"cycles": 1000, "answered": 990, "misses": 10, "late": 3});
        let serve = json!({"cycles": 993, "faults": 0});
        let (a, ok) = account(&sim, &serve, (60_000, 60_100, 60_100), (15_000, 15_000, 15_000));
        assert!(ok, "{a}");
        assert_eq!(a["rss_kb"]["rmcd"]["growth"], 100);
        let lost = json!({"cycles": 1000, "answered": 980, "misses": 10});
        assert!(!account(&lost, &serve, (1, 1, 1), (1, 1, 1)).1, "10 states unaccounted");
        assert!(!account(&sim, &json!({"faults": 1}), (1, 1, 1), (1, 1, 1)).1, "a fault");
        assert!(!account(&sim, &serve, (60_000, 70_000, 70_000), (1, 1, 1)).1, "10 MB growth");
    }
}
