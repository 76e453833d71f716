//! `rmc soak`: the pair (rmc-sim + rmcd serve) for a long time at the scenario's rate, then an
//! account of every cycle and of the memory at start and end.
use crate::demo::pair::{self, PairOptions};
use anyhow::{Result, anyhow};
use rmc_config::Scenario;
use rmc_summary::{Rss, RssKb, ServeSummary, SimSummary, SoakSummary};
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

/// The account of a soak, its verdict in `ok`. Each side counts on its own:
/// - the plant: every state published is answered in time or a miss (`answered + misses =
///   published`), and the misses are at most `max_miss_rate` of the states published;
/// - the daemon against the plant: every state the daemon answered (its `cycles`) reached the
///   plant in time, late or as a repeated answer, but for at most the last one, which may come
///   after the plant stopped listening: `received ≤ daemon cycles ≤ received + 1`;
/// - no fault, and no memory growth in either process.
pub fn account(
    sim: &SimSummary,
    serve: &ServeSummary,
    serve_rss: (u64, u64, u64),
    sim_rss: (u64, u64, u64),
    max_miss_rate: f64,
) -> SoakSummary {
    let published = sim.cycles;
    let received = sim.answered + sim.late + sim.out_of_order;
    let accounted = sim.answered + sim.misses == published;
    let agree = received <= serve.cycles && serve.cycles <= received + 1;
    let miss_rate = if published > 0 { sim.misses as f64 / published as f64 } else { f64::NAN };
    let misses_ok = miss_rate <= max_miss_rate;
    let rss = |m: (u64, u64, u64)| Rss { start: m.0, end: m.1, peak: m.2, growth: m.1 as i64 - m.0 as i64 };
    let rss_kb = RssKb { rmcd: rss(serve_rss), rmc_sim: rss(sim_rss), growth_limit: RSS_GROWTH_LIMIT_KB };
    let no_growth =
        rss_kb.rmcd.growth <= RSS_GROWTH_LIMIT_KB as i64 && rss_kb.rmc_sim.growth <= RSS_GROWTH_LIMIT_KB as i64;
    let ok = accounted && agree && misses_ok && no_growth && serve.faults == 0 && published > 0;
    SoakSummary {
        states_published: published,
        answered_in_time: sim.answered,
        misses: sim.misses,
        miss_rate: miss_rate.is_finite().then_some(miss_rate),
        max_miss_rate,
        misses_within_limit: misses_ok,
        late_answers: sim.late,
        out_of_order: sim.out_of_order,
        invalid: sim.invalid,
        plant_overruns: sim.plant_overruns,
        every_cycle_accounted: accounted,
        daemon_cycles: serve.cycles,
        daemon_answers_agree: agree,
        daemon_deadline_misses: serve.deadline_misses,
        daemon_skipped_states: serve.skipped_states,
        faults: serve.faults,
        response_us: serve.metrics.response_us.clone(),
        rtt_us: sim.rtt_us.clone(),
        rss_kb,
        no_memory_growth: no_growth,
        page_faults_per_cycle: serve.page_faults_per_cycle,
        allocations_per_cycle: serve.allocations.steady_state_per_cycle,
        realtime_granted: serve.realtime_granted,
        ok,
        ..SoakSummary::default()
    }
}

/// Runs the soak; returns its account and whether it holds.
pub fn soak(o: &SoakOptions, stop: Arc<AtomicBool>) -> Result<SoakSummary> {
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
    let acc = SoakSummary {
        duration_s: o.duration_s,
        wall_s: out.wall_s,
        interrupted: out.interrupted,
        ..account(&out.sim, &out.serve, out.serve_rss_kb, out.sim_rss_kb, o.max_miss_rate)
    };
    std::fs::write(o.out.join("soak-summary.json"), serde_json::to_string_pretty(&acc)?)?;
    Ok(acc)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sim(cycles: u64, answered: u64, misses: u64, late: u64) -> SimSummary {
        SimSummary { cycles, answered, misses, late, ..SimSummary::default() }
    }

    fn serve(cycles: u64, faults: u64) -> ServeSummary {
        ServeSummary { cycles, faults, ..ServeSummary::default() }
    }

    #[test]
    fn the_account_catches_lost_cycles_faults_misses_and_growth() {
        let ok_sim = sim(1000, 999, 1, 1);
        let mem = (60_000, 60_100, 60_100);
        let a = account(&ok_sim, &serve(1000, 0), mem, (15_000, 15_000, 15_000), 0.001);
        assert!(a.ok, "{a:?}");
        assert_eq!(a.rss_kb.rmcd.growth, 100);
        let one = (1, 1, 1);
        assert!(
            !account(&sim(1000, 980, 10, 0), &serve(1000, 0), one, one, 1.0).ok,
            "10 states unaccounted on the plant's side"
        );
        let many = sim(1000, 990, 10, 0);
        let ten_misses = account(&many, &serve(990, 0), one, one, 0.001);
        assert!(!ten_misses.ok && !ten_misses.misses_within_limit, "1 % misses over a 0.1 % limit");
        assert!(account(&many, &serve(990, 0), one, one, 0.01).ok, "within a 1 % limit");
        // The daemon says it answered more (or fewer) states than the plant received.
        assert!(!account(&ok_sim, &serve(1002, 0), one, one, 1.0).ok, "answers lost between them");
        assert!(!account(&ok_sim, &serve(998, 0), one, one, 1.0).ok, "answers the daemon never sent");
        assert!(!account(&ok_sim, &serve(1000, 1), one, one, 1.0).ok, "a fault");
        assert!(!account(&ok_sim, &serve(1000, 0), (60_000, 70_000, 70_000), one, 1.0).ok, "10 MB growth");
        // The JSON keeps the documented keys.
        let v = serde_json::to_value(&a).unwrap();
        assert_eq!(v["rss_kb"]["rmcd"]["growth"], 100);
        assert!(v["every_cycle_accounted"].as_bool().unwrap() && v["daemon_answers_agree"].as_bool().unwrap());
    }
}
