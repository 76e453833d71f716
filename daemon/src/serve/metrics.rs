//! What the control thread measures, in fixed-bound hdrhistograms (recording never
//! allocates), double-buffered through a pair of bounded channels: the control thread swaps
//! its full set for an empty one, never waiting, and a normal thread accumulates and writes.
use hdrhistogram::Histogram;
use std::sync::atomic::{AtomicU64, Ordering};

/// The metrics of the control loop, all in ns.
pub const NAMES: [&str; 6] = ["state_age", "compute", "publish", "response", "wake_lateness", "period_jitter"];

/// One set of histograms.
#[derive(Debug, Clone)]
pub struct Metrics {
    /// Indexed like [`NAMES`].
    pub h: [Histogram<u64>; 6],
    /// The exact sum of the values recorded into each histogram (ns; the histograms keep
    /// counts per bucket only): the `_sum` of the Prometheus histograms.
    pub sum_ns: [u64; 6],
}

impl Default for Metrics {
    fn default() -> Self {
        let mk = latency::histogram;
        Metrics { h: [mk(), mk(), mk(), mk(), mk(), mk()], sum_ns: [0; 6] }
    }
}

impl Metrics {
    /// Records `v` ns into metric `i` (saturating at the bounds, no allocation).
    #[inline]
    pub fn record(&mut self, i: usize, v: u64) {
        self.h[i].saturating_record(v.max(1));
        self.sum_ns[i] = self.sum_ns[i].saturating_add(v.max(1));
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
        self.sum_ns = [0; 6];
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

pub use latency::{hgrm, percentiles_us};
