//! `serve-summary.json`: what `rmcd serve` did, written when it stops.
use crate::{Percentiles, Realtime};
use serde::{Deserialize, Serialize};

/// The summary of one `rmcd serve` run (counts since start; times in µs unless the key says).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ServeSummary {
    /// Robot name.
    pub robot: String,
    /// Law (`paper`, `pd-gravity`, …).
    pub law: String,
    /// Trigger (`event`, `periodic`).
    pub trigger: String,
    /// Wait strategy (`block`, `spin`, `hybrid`).
    pub wait: String,
    /// Control period (µs).
    pub period_us: f64,
    /// Deadline (µs).
    pub deadline_us: f64,
    /// States answered.
    pub cycles: u64,
    /// Cycles with the law active.
    pub active_cycles: u64,
    /// Responses later than the deadline, by the daemon's clock.
    pub deadline_misses: u64,
    /// Faults entered.
    pub faults: u64,
    /// Lifecycle at the end: `inactive`, `active` or `fault`.
    pub state: String,
    /// The fault's cause at the end, in words (`none` without one).
    pub fault_cause: String,
    /// States skipped (a newer one was waiting).
    pub skipped_states: u64,
    /// Plant runs that ended (their last state announced).
    pub plant_runs_ended: u64,
    /// Plant runs that started (a new publisher).
    pub new_runs: u64,
    /// Screened: duplicates.
    pub duplicate_states: u64,
    /// Screened: replays.
    pub replayed_states: u64,
    /// Screened: unknown flag bits.
    pub unknown_flag_states: u64,
    /// Screened: stamps from the future.
    pub future_stamp_states: u64,
    /// Seqs skipped by the plant.
    pub seq_gaps: u64,
    /// Periods skipped by the periodic trigger.
    pub periods_skipped: u64,
    /// Periods in which the periodic trigger waited for the state.
    pub periodic_waited_for_state: u64,
    /// Stale faults cleared by a new plant run.
    pub stale_recoveries: u64,
    /// The control thread's allocations.
    pub allocations: Allocations,
    /// Screened: non-finite or out-of-range states.
    pub invalid_states: u64,
    /// Cycles whose torque was saturated or rate-limited.
    pub shaped_cycles: u64,
    /// Envelope checks made.
    pub envelope_checks: u64,
    /// Activations whose start the certificate does not cover.
    pub envelope_uncovered_starts: u64,
    /// The certificate whose envelope is checked.
    pub certificate: CertificateRef,
    /// Active cycles without a covering envelope.
    pub uncertified_cycles: u64,
    /// Per-cycle records lost (the writer fell behind).
    pub records_dropped: u64,
    /// Lifecycle requests, by origin and outcome.
    pub control_requests: ControlRequests,
    /// Minor + major page faults of the control thread per cycle.
    pub page_faults_per_cycle: f64,
    /// The control thread's page faults.
    pub page_faults: PageFaults,
    /// The latency percentiles of every metric, `<name>_us` (response, state age, compute, …).
    pub metrics: ServeMetrics,
    /// Every real-time request granted.
    pub realtime_granted: bool,
    /// The kernel's real-time budget (none where unreadable).
    pub rt_budget: Option<RtBudgetSummary>,
    /// The dedicated control core.
    pub dedicated_core: DedicatedCore,
    /// How the control thread found each state.
    pub wait_outcomes: WaitOutcomes,
    /// Notifications skipped (a lockstep plant does not need them).
    pub notifies_skipped: u64,
    /// Stalls of the control thread.
    pub stalls: Stalls,
    /// What the OS granted.
    pub realtime: Realtime,
    /// Records written (with `--out` and recording on).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub recorded_cycles: Option<u64>,
    /// The last states before the fault (with a fault).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fault_last_states: Option<Vec<FaultState>>,
}

/// `allocations` of [`ServeSummary`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Allocations {
    /// Every allocation of the control thread.
    pub control_thread_total: u64,
    /// Cycles counted from the 100th on.
    pub steady_state_cycles: u64,
    /// Allocations per steady cycle (none before the 100th cycle).
    pub steady_state_per_cycle: Option<f64>,
    /// What is counted.
    pub note: String,
}

/// `certificate` of [`ServeSummary`]: the certified envelope's certificate, or why there is none.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct CertificateRef {
    /// Its name (`paper`, `sampled-tube`); none: no envelope check.
    pub name: Option<String>,
    /// Its ultimate bound on ‖e‖ (rad).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub e_bound_rad: Option<f64>,
    /// Guaranteed (else estimated).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub guaranteed: Option<bool>,
    /// Sampling inside the proof.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sampled_data: Option<bool>,
    /// The envelope's margin (`[safety] envelope_margin`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub envelope_margin: Option<f64>,
    /// Why there is no envelope check.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

impl CertificateRef {
    /// No envelope check, and why.
    pub fn none(note: &str) -> Self {
        CertificateRef { note: Some(note.to_string()), ..Default::default() }
    }
}

/// `control_requests` of [`ServeSummary`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ControlRequests {
    /// From this host.
    pub local: u64,
    /// From the fleet, forwarded.
    pub remote_forwarded: u64,
    /// From the fleet, refused.
    pub remote_refused: u64,
    /// `[service] remote_control`.
    pub remote_control_enabled: bool,
}

/// `page_faults` of [`ServeSummary`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PageFaults {
    /// Minor faults.
    pub minor: u64,
    /// Major faults.
    pub major: u64,
}

/// `metrics` of [`ServeSummary`]: one percentile set per metric (µs), keyed `<metric>_us`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ServeMetrics {
    /// State publish to the control thread's wake-up.
    pub state_age_us: Percentiles,
    /// Wake-up to the torque stamped.
    pub compute_us: Percentiles,
    /// Torque stamped to sent and notified.
    pub publish_us: Percentiles,
    /// State publish to torque sent: the deadline's measure.
    pub response_us: Percentiles,
    /// Lateness of the wake-up against its target.
    pub wake_lateness_us: Percentiles,
    /// Period-to-period jitter.
    pub period_jitter_us: Percentiles,
    /// The send of the torque.
    pub send_us: Percentiles,
    /// The notification.
    pub notify_us: Percentiles,
    /// The cycle's bookkeeping (metrics, record, status).
    pub bookkeeping_us: Percentiles,
}

impl ServeMetrics {
    /// The metric names, in the daemon's order (`rmcd serve`'s histograms and `.hgrm` files).
    pub const NAMES: [&'static str; 9] = [
        "state_age",
        "compute",
        "publish",
        "response",
        "wake_lateness",
        "period_jitter",
        "send",
        "notify",
        "bookkeeping",
    ];

    /// The set with `of(name)` for each of [`Self::NAMES`].
    pub fn from_fn(mut of: impl FnMut(&str) -> Percentiles) -> Self {
        ServeMetrics {
            state_age_us: of("state_age"),
            compute_us: of("compute"),
            publish_us: of("publish"),
            response_us: of("response"),
            wake_lateness_us: of("wake_lateness"),
            period_jitter_us: of("period_jitter"),
            send_us: of("send"),
            notify_us: of("notify"),
            bookkeeping_us: of("bookkeeping"),
        }
    }
}

/// `rt_budget` of [`ServeSummary`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RtBudgetSummary {
    /// `/proc/sys/kernel/sched_rt_runtime_us`.
    pub sched_rt_runtime_us: i64,
    /// `/proc/sys/kernel/sched_rt_period_us`.
    pub sched_rt_period_us: i64,
    /// The kernel's share of each period kept from real-time threads.
    pub kernel_share: f64,
    /// The fraction of a period the control thread may stay busy.
    pub busy_fraction: f64,
    /// No throttling.
    pub unlimited: bool,
    /// In words.
    pub text: String,
}

/// `dedicated_core` of [`ServeSummary`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct DedicatedCore {
    /// `[controller.timing] dedicated_core`.
    pub on: bool,
    /// The control CPU.
    pub cpu: usize,
    /// In `isolcpus`.
    pub isolcpus: bool,
    /// In `nohz_full`.
    pub nohz_full: bool,
}

/// `wait_outcomes` of [`ServeSummary`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct WaitOutcomes {
    /// The state was there at once.
    pub found_at_once: u64,
    /// Found while spinning.
    pub found_spinning: u64,
    /// Found after blocking.
    pub found_blocked: u64,
    /// Runs of the law's answer path before an expected state (`[timing] warm_us`).
    #[serde(default)]
    pub warm_ups: u64,
    /// Rests for the kernel's real-time budget.
    pub budget_rests: u64,
    /// Their total (ms).
    pub budget_rest_ms: f64,
}

/// `stalls` of [`ServeSummary`].
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Stalls {
    /// What counts as a stall (ms).
    pub threshold_ms: f64,
    /// Gaps in the spin longer than that.
    pub spin_gaps: u64,
    /// The longest (ms).
    pub longest_spin_gap_ms: f64,
    /// Responses longer than that.
    pub responses_over: u64,
}

/// One entry of `fault_last_states`: a state before the fault.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FaultState {
    /// Its seq.
    pub seq: u64,
    /// The lifecycle then.
    pub state: u32,
    /// q (rad or m).
    pub q: Vec<f64>,
    /// q̇ (rad/s or m/s).
    pub qd: Vec<f64>,
    /// τ sent (N·m or N).
    pub tau: Vec<f64>,
}
