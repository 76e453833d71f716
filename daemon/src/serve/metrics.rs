//! What the control thread measures, in fixed-bound hdrhistograms (recording never
//! allocates), double-buffered through a pair of bounded channels: the control thread swaps
//! its full set for an empty one, never waiting, and a normal thread accumulates and writes.
//!
//! The response of a cycle (state published → torque published) is cut into phases, so that
//! a slow answer says where its time went: `state_age` (the plant's publication until the
//! control thread has the state: the plant's own send, the wait's detection), `compute` (the
//! screening, the law, the shaping), `send` (iceoryx2's loan, copy and delivery) and `notify`
//! (the command event's notification: a syscall, and on a virtual machine the interrupt that
//! wakes a blocked plant; none when the plant polls). `bookkeeping` is what the cycle does
//! after its torque is out (these histograms, the fault history, the record ring).
use hdrhistogram::Histogram;
use std::sync::atomic::{AtomicU64, Ordering};

/// The metrics of the control loop, all in ns, in [`Metric`] order.
pub const NAMES: [&str; Metric::COUNT] =
    ["state_age", "compute", "publish", "response", "wake_lateness", "period_jitter", "send", "notify", "bookkeeping"];

/// One metric of the control loop: an index into [`NAMES`] and [`Metrics::h`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
pub enum Metric {
    /// State publication → the control thread has it.
    StateAge = 0,
    /// Has the state → the command is stamped.
    Compute = 1,
    /// Stamped → sent and notified (`send + notify`).
    Publish = 2,
    /// State publication → command sent and notified.
    Response = 3,
    /// Periodic trigger: wake-up lateness against the clock.
    WakeLateness = 4,
    /// Periodic trigger: period jitter between wake-ups.
    PeriodJitter = 5,
    /// iceoryx2's loan + copy + delivery of the command.
    Send = 6,
    /// The command event's notification (when the plant does not poll).
    Notify = 7,
    /// After the command is out: metrics, history, record ring.
    Bookkeeping = 8,
}

impl Metric {
    /// How many metrics there are.
    pub const COUNT: usize = 9;
    /// Every metric, in index order.
    pub const ALL: [Metric; Metric::COUNT] = [
        Metric::StateAge,
        Metric::Compute,
        Metric::Publish,
        Metric::Response,
        Metric::WakeLateness,
        Metric::PeriodJitter,
        Metric::Send,
        Metric::Notify,
        Metric::Bookkeeping,
    ];
    /// Its name in files and summaries (`response` → `response.hgrm`, `response_us`).
    pub fn name(self) -> &'static str {
        NAMES[self as usize]
    }
}

/// One set of histograms.
#[derive(Debug, Clone)]
pub struct Metrics {
    /// Indexed like [`NAMES`].
    pub h: [Histogram<u64>; NAMES.len()],
    /// The exact sum of the values recorded into each histogram (ns; the histograms keep
    /// counts per bucket only): the `_sum` of the Prometheus histograms.
    pub sum_ns: [u64; NAMES.len()],
}

impl Default for Metrics {
    fn default() -> Self {
        Metrics { h: std::array::from_fn(|_| rmc_latency::histogram()), sum_ns: [0; NAMES.len()] }
    }
}

impl Metrics {
    /// Records `v` ns (at least 1) into metric `m` (saturating at the bounds, no allocation).
    #[inline]
    pub fn record(&mut self, m: Metric, v: u64) {
        let i = m as usize;
        self.h[i].saturating_record(v.max(1));
        self.sum_ns[i] = self.sum_ns[i].saturating_add(v.max(1));
    }
    /// The histogram of metric `m`.
    pub fn get(&self, m: Metric) -> &Histogram<u64> {
        &self.h[m as usize]
    }
    /// Adds another set.
    pub fn add(&mut self, o: &Metrics) {
        for (a, b) in self.h.iter_mut().zip(&o.h) {
            let _ = a.add(b);
        }
        for (a, b) in self.sum_ns.iter_mut().zip(&o.sum_ns) {
            *a = a.saturating_add(*b);
        }
    }
    /// Empties every histogram.
    pub fn reset(&mut self) {
        for h in &mut self.h {
            h.reset();
        }
        self.sum_ns = [0; NAMES.len()];
    }
}

/// The control thread's [`super::rt_loop::Counters`] that the metrics endpoint shows, copied
/// by relaxed stores after each cycle and each ignored state (plain moves on x86, no lock, no
/// allocation) and read by the HTTP thread at a scrape.
#[derive(Debug, Default)]
pub struct Tallies {
    /// States with the seq just answered, not flagged as a resend (ignored).
    pub duplicates: AtomicU64,
    /// States older than the last answered, from the same run (ignored).
    pub replays: AtomicU64,
    /// Seqs the plant skipped (jumps forward).
    pub seq_gaps: AtomicU64,
    /// Invalid states (wrong joint count, NaN/Inf): answered with the safe torque, faulted.
    pub invalid: AtomicU64,
    /// States with flag bits outside the protocol's (ignored).
    pub unknown_flags: AtomicU64,
    /// States stamped ahead of the daemon's clock (ignored).
    pub future_stamps: AtomicU64,
    /// States overwritten by a newer one before they were read.
    pub overtaken: AtomicU64,
    /// Cycles with the law active.
    pub active_cycles: AtomicU64,
    /// Cycles whose torque was saturated or rate-limited.
    pub shaped: AtomicU64,
    /// Records the recording ring could not take.
    pub records_dropped: AtomicU64,
    /// New plant runs seen.
    pub new_runs: AtomicU64,
    /// Plant runs that ended on purpose (END_OF_RUN).
    pub plant_runs_ended: AtomicU64,
    /// Stale-state faults cleared by a new plant run.
    pub recoveries: AtomicU64,
}

impl Tallies {
    /// Copies the counters (relaxed stores).
    #[inline]
    pub fn publish(&self, c: &super::rt_loop::Counters) {
        let r = Ordering::Relaxed;
        self.duplicates.store(c.duplicates, r);
        self.replays.store(c.replays, r);
        self.seq_gaps.store(c.seq_gaps, r);
        self.invalid.store(c.invalid, r);
        self.unknown_flags.store(c.unknown_flags, r);
        self.future_stamps.store(c.future_stamps, r);
        self.overtaken.store(c.skipped, r);
        self.active_cycles.store(c.active_cycles, r);
        self.shaped.store(c.shaped, r);
        self.records_dropped.store(c.records_dropped, r);
        self.new_runs.store(c.new_runs, r);
        self.plant_runs_ended.store(c.plant_runs_ended, r);
        self.recoveries.store(c.recoveries, r);
    }
}

pub use rmc_latency::{hgrm, percentiles_us};
