//! The plant's summary: `rmc-sim --summary FILE`, written when it stops.
use crate::{Percentiles, Realtime};
use serde::{Deserialize, Serialize};

/// What the OS granted `rmc-sim` ([`Realtime`] and whether every request was granted).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SimRealtime {
    /// Every real-time request granted.
    pub granted: bool,
    /// The grant.
    #[serde(flatten)]
    pub grant: Realtime,
}

/// The summary of one `rmc-sim` run: each state published is counted once, as answered in
/// time, a miss, late, out of order or invalid (times in µs unless the key says).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SimSummary {
    /// States published.
    pub cycles: u64,
    /// Answered in time (a valid torque before the deadline).
    pub answered: u64,
    /// Deadline misses.
    pub misses: u64,
    /// Of those, misses of states the plant itself published late: less than
    /// `LATE_STATE_WINDOW_US` (10 µs) before the deadline, by its own wake-up's lateness (a
    /// host stall on the plant's CPU), not the controller's.
    #[serde(default)]
    pub misses_late_state: u64,
    /// Answers after the deadline.
    pub late: u64,
    /// Answers to an older state than the last.
    pub out_of_order: u64,
    /// Invalid answers.
    pub invalid: u64,
    /// States published again (lockstep).
    pub resends: u64,
    /// States dropped (`--drop-states`).
    pub dropped_states: u64,
    /// Periods frozen (`--freeze`).
    pub frozen_periods: u64,
    /// Periods the plant itself overran.
    pub plant_overruns: u64,
    /// Ground-truth records lost.
    pub record_dropped: u64,
    /// Rests for the kernel's real-time budget.
    pub budget_rests: u64,
    /// Their total (ms).
    pub budget_rest_ms: f64,
    /// State publish to torque received, by the plant's clock.
    pub rtt_us: Percentiles,
    /// Lateness of the plant's wake-ups.
    pub wake_lateness_us: Percentiles,
    /// Robot name.
    pub robot: String,
    /// `realtime` or `lockstep`.
    pub mode: String,
    /// The plant's wait strategy.
    pub wait: String,
    /// The kernel's real-time budget in words (none where unreadable).
    pub rt_budget: Option<String>,
    /// Seed of the draw from Ψ.
    pub seed: u64,
    /// Joints.
    pub joints: usize,
    /// Period (µs).
    pub period_us: f64,
    /// Deadline (µs).
    pub deadline_us: f64,
    /// Plant time at the end (s).
    pub plant_time_s: f64,
    /// Wall time of the loop (s).
    pub wall_s: f64,
    /// States published per wall second.
    pub cycles_per_s: f64,
    /// Periods with a torque at its limit.
    pub saturated_periods: u64,
    /// The loop thread's allocations per cycle.
    pub allocations_per_cycle: f64,
    /// What the OS granted.
    pub realtime: SimRealtime,
    /// Ground-truth rows written (with `--record`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recorded_rows: Option<u64>,
    /// How the run ended: `done`, `controller silent` or `controller gone`.
    pub ended: String,
}
