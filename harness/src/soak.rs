//! `rmc soak`: the pair (rmc-sim + rmcd serve) for a long time at the scenario's rate, then an
//! account of every cycle and of the memory at start and end.
use crate::demo::pair::{self, PairOptions};
use anyhow::{Result, anyhow};
use rmc_config::Scenario;
use serde_json::{Value, json};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// Options of `rmc soak`.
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
    /// The largest fraction of states published that may miss their deadline.
    pub max_miss_rate: f64,
}

/// The default of `--max-miss-rate`: one state in a thousand.
pub const DEFAULT_MAX_MISS_RATE: f64 = 0.001;

/// Resident-memory growth (kB) from the first sample to the end that still counts as none:
/// the first touches of pages already locked, kernel bookkeeping.
pub const RSS_GROWTH_LIMIT_KB: u64 = 1024;

/// The account of a soak, and whether it holds. Each side counts on its own:
/// - the plant: every state published is answered in time or a miss (`answered + misses =
///   published`), and the misses are at most `max_miss_rate` of the states published;
/// - the daemon against the plant: every state the daemon answered (its `cycles`) reached the
///   plant in time, late or as a repeated answer, but for at most the last one, which may come
///   after the plant stopped listening: `received ≤ daemon cycles ≤ received + 1`;
/// - no fault, and no memory growth in either process.
pub fn account(
    sim: &Value,
    serve: &Value,
    serve_rss: (u64, u64, u64),
    sim_rss: (u64, u64, u64),
    max_miss_rate: f64,
) -> (Value, bool) {
    let n = |v: &Value, k: &str| v[k].as_u64().unwrap_or(0);
    let published = n(sim, "cycles");
    let answered = n(sim, "answered");
    let misses = n(sim, "misses");
    let received = answered + n(sim, "late") + n(sim, "out_of_order");
    let daemon_cycles = n(serve, "cycles");
    let accounted = answered + misses == published;
    let agree = serve["cycles"].is_u64() && received <= daemon_cycles && daemon_cycles <= received + 1;
    let miss_rate = if published > 0 { misses as f64 / published as f64 } else { f64::NAN };
    let misses_ok = miss_rate <= max_miss_rate;
    let growth = |m: (u64, u64, u64)| m.1 as i64 - m.0 as i64;
    let no_growth = growth(serve_rss) <= RSS_GROWTH_LIMIT_KB as i64 && growth(sim_rss) <= RSS_GROWTH_LIMIT_KB as i64;
    let faults = n(serve, "faults");
    let ok = accounted && agree && misses_ok && no_growth && faults == 0 && published > 0;
    (
        json!({
            "states_published": published,
            "answered_in_time": answered,
            "misses": misses,
            "miss_rate": miss_rate,
            "max_miss_rate": max_miss_rate,
            "misses_within_limit": misses_ok,
            "late_answers": n(sim, "late"),
            "out_of_order": n(sim, "out_of_order"),
            "invalid": n(sim, "invalid"),
            "plant_overruns": n(sim, "plant_overruns"),
            "every_cycle_accounted": accounted,
            "daemon_cycles": daemon_cycles,
            "daemon_answers_agree": agree,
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
    if !(0.0..=1.0).contains(&o.max_miss_rate) {
        return Err(anyhow!("--max-miss-rate: expected a fraction in [0, 1], got {}", o.max_miss_rate));
    }
    let s = match &o.config {
        Some(p) => Scenario::load(p)?,
        None => Scenario::default_scenario(),
    };
    rmcd::serve::check_config_ownership(&s, false)?;
    std::fs::create_dir_all(&o.out)?;
    let mut p =
        PairOptions::new(&format!("soak-{}", std::process::id()), "paper", o.duration_s, &o.out, s.plant().period_s);
    p.config = o.config.clone();
    p.quiet = o.quiet;
    let out = pair::run_pair(&p, "[soak]", &stop)?;
    let (mut acc, ok) = account(&out.sim, &out.serve, out.serve_rss_kb, out.sim_rss_kb, o.max_miss_rate);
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
    fn the_account_catches_lost_cycles_faults_misses_and_growth() {
        let sim = json!({"cycles": 1000, "answered": 999, "misses": 1, "late": 1, "out_of_order": 0});
        let serve = json!({"cycles": 1000, "faults": 0});
        let mem = (60_000, 60_100, 60_100);
        let (a, ok) = account(&sim, &serve, mem, (15_000, 15_000, 15_000), 0.001);
        assert!(ok, "{a}");
        assert_eq!(a["rss_kb"]["rmcd"]["growth"], 100);
        let one = (1, 1, 1);
        let lost = json!({"cycles": 1000, "answered": 980, "misses": 10, "late": 0, "out_of_order": 0});
        assert!(!account(&lost, &serve, one, one, 1.0).1, "10 states unaccounted on the plant's side");
        let many = json!({"cycles": 1000, "answered": 990, "misses": 10, "late": 0, "out_of_order": 0});
        let ten_misses = account(&many, &json!({"cycles": 990, "faults": 0}), one, one, 0.001);
        assert!(!ten_misses.1 && ten_misses.0["misses_within_limit"] == false, "1 % misses over a 0.1 % limit");
        assert!(account(&many, &json!({"cycles": 990, "faults": 0}), one, one, 0.01).1, "within a 1 % limit");
        // The daemon says it answered more (or fewer) states than the plant received.
        assert!(!account(&sim, &json!({"cycles": 1002, "faults": 0}), one, one, 1.0).1, "answers lost between them");
        assert!(!account(&sim, &json!({"cycles": 998, "faults": 0}), one, one, 1.0).1, "answers the daemon never sent");
        assert!(!account(&sim, &json!({"faults": 0}), one, one, 1.0).1, "no daemon count: not agreed");
        assert!(!account(&sim, &json!({"cycles": 1000, "faults": 1}), one, one, 1.0).1, "a fault");
        assert!(!account(&sim, &serve, (60_000, 70_000, 70_000), one, 1.0).1, "10 MB growth");
    }
}
