//! `soak-summary.json`: the account of `rmc soak`.
use crate::Percentiles;
use serde::{Deserialize, Serialize};

/// Resident memory of one process (kB).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Rss {
    /// At the first sample.
    pub start: u64,
    /// At the end.
    pub end: u64,
    /// The largest sample.
    pub peak: u64,
    /// `end − start`.
    pub growth: i64,
}

/// `rss_kb` of [`SoakSummary`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct RssKb {
    /// The daemon.
    pub rmcd: Rss,
    /// The plant.
    pub rmc_sim: Rss,
    /// The growth that still counts as none (kB).
    pub growth_limit: u64,
}

/// The account of a soak: each side counts on its own, and the verdict `ok`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SoakSummary {
    /// States the plant published.
    pub states_published: u64,
    /// Answered in time.
    pub answered_in_time: u64,
    /// Deadline misses (the plant's count).
    pub misses: u64,
    /// `misses / states_published` (none without states).
    pub miss_rate: Option<f64>,
    /// `--max-miss-rate`.
    pub max_miss_rate: f64,
    /// `miss_rate ≤ max_miss_rate`.
    pub misses_within_limit: bool,
    /// Answers after the deadline.
    pub late_answers: u64,
    /// Answers to an older state.
    pub out_of_order: u64,
    /// Invalid answers.
    pub invalid: u64,
    /// Periods the plant overran.
    pub plant_overruns: u64,
    /// `answered + misses = published`.
    pub every_cycle_accounted: bool,
    /// States the daemon answered.
    pub daemon_cycles: u64,
    /// `received ≤ daemon cycles ≤ received + 1`.
    pub daemon_answers_agree: bool,
    /// Deadline misses by the daemon's clock.
    pub daemon_deadline_misses: u64,
    /// States the daemon skipped.
    pub daemon_skipped_states: u64,
    /// Faults the daemon entered.
    pub faults: u64,
    /// The daemon's response time.
    pub response_us: Percentiles,
    /// The plant's round trip.
    pub rtt_us: Percentiles,
    /// Resident memory of both processes.
    pub rss_kb: RssKb,
    /// Neither grew by more than the limit.
    pub no_memory_growth: bool,
    /// The daemon's page faults per cycle.
    pub page_faults_per_cycle: f64,
    /// The daemon's steady-state allocations per cycle.
    pub allocations_per_cycle: Option<f64>,
    /// The daemon got every real-time request.
    pub realtime_granted: bool,
    /// The verdict.
    pub ok: bool,
    /// Plant time asked (s).
    pub duration_s: f64,
    /// Wall time (s).
    pub wall_s: f64,
    /// Stopped early by SIGINT/SIGTERM.
    pub interrupted: bool,
}
