//! What the plant measures, as a robot would: round trips, misses, late and odd answers.
use hdrhistogram::Histogram;
use rmc_summary::SimSummary;

/// A state published less than this before its deadline (ns) leaves the controller less
/// than the 10 µs that `rmc-bench` asks of rmcd's response at p99: its miss is counted as the
/// plant's own lateness ([`Stats::misses_late_state`]), the host's stall of the plant's CPU
/// (the plant wakes by the clock, like a fieldbus master), not the controller's.
pub const LATE_STATE_WINDOW_NS: u64 = 10_000;

/// Whether a state published at `stamp_ns` for a deadline at `deadline_ns` went out late: less
/// than [`LATE_STATE_WINDOW_NS`] before the deadline (or after it).
pub fn is_late_state(stamp_ns: u64, deadline_ns: u64) -> bool {
    deadline_ns.saturating_sub(stamp_ns) < LATE_STATE_WINDOW_NS
}

/// Counters and histograms of one run.
#[derive(Debug)]
pub struct Stats {
    /// States published (resends not included).
    pub cycles: u64,
    /// States answered in time by a valid torque.
    pub answered: u64,
    /// States with no valid answer by the deadline (the miss policy was applied).
    pub misses: u64,
    /// Of those, states the plant published less than [`LATE_STATE_WINDOW_NS`] before their
    /// deadline (its own wake-up came late): the controller had less than that for its answer.
    pub misses_late_state: u64,
    /// Answers that came after their deadline (discarded).
    pub late: u64,
    /// Answers to a seq not yet published, or a second answer to one already answered.
    pub out_of_order: u64,
    /// Answers with the wrong joint count or non-finite torques (discarded).
    pub invalid: u64,
    /// Lockstep re-publications after a silent controller.
    pub resends: u64,
    /// States dropped on purpose (fault injection).
    pub dropped: u64,
    /// Periods the plant was frozen on purpose.
    pub frozen: u64,
    /// Periods lost because the plant's own wake-up came a whole period late (host stalls).
    pub overruns: u64,
    /// Records the writer could not take (real-time mode only; lockstep never drops).
    pub record_dropped: u64,
    /// Rests the lockstep spin took for the real-time budget.
    pub rests: u64,
    /// Their total (ns).
    pub rest_ns: u64,
    /// Round trip: state publish → torque receipt (ns).
    pub rtt: Histogram<u64>,
    /// Lateness of the plant's own periodic wake-ups (ns), real-time mode.
    pub wake: Histogram<u64>,
}

impl Default for Stats {
    fn default() -> Self {
        Self {
            cycles: 0,
            answered: 0,
            misses: 0,
            misses_late_state: 0,
            late: 0,
            out_of_order: 0,
            invalid: 0,
            resends: 0,
            dropped: 0,
            frozen: 0,
            overruns: 0,
            record_dropped: 0,
            rests: 0,
            rest_ns: 0,
            rtt: rmc_latency::histogram(),
            wake: rmc_latency::histogram(),
        }
    }
}

impl Stats {
    /// The counters as the plant's summary ([`SimSummary`]); the run's other fields (robot,
    /// mode, times, grant) are left at their defaults for the caller to fill.
    pub fn to_summary(&self) -> SimSummary {
        SimSummary {
            cycles: self.cycles,
            answered: self.answered,
            misses: self.misses,
            misses_late_state: self.misses_late_state,
            late: self.late,
            out_of_order: self.out_of_order,
            invalid: self.invalid,
            resends: self.resends,
            dropped_states: self.dropped,
            frozen_periods: self.frozen,
            plant_overruns: self.overruns,
            record_dropped: self.record_dropped,
            budget_rests: self.rests,
            budget_rest_ms: self.rest_ns as f64 * 1e-6,
            rtt_us: rmc_latency::percentiles(&self.rtt),
            wake_lateness_us: rmc_latency::percentiles(&self.wake),
            ..SimSummary::default()
        }
    }

    /// A few lines for a person.
    pub fn to_text(&self) -> String {
        let p = |h: &Histogram<u64>, q: f64| h.value_at_quantile(q) as f64 / 1000.0;
        let mut s = format!(
            "cycles {} | answered {} | misses {} ({} of states the plant sent late) | late {} | out of order {} | invalid {} | resends {} | dropped {} | frozen {} | plant overruns {}\n",
            self.cycles,
            self.answered,
            self.misses,
            self.misses_late_state,
            self.late,
            self.out_of_order,
            self.invalid,
            self.resends,
            self.dropped,
            self.frozen,
            self.overruns
        );
        if !self.rtt.is_empty() {
            s += &format!(
                "round trip (state publish → torque receipt): p50 {:.1} µs, p99 {:.1} µs, p99.9 {:.1} µs, max {:.1} µs\n",
                p(&self.rtt, 0.5),
                p(&self.rtt, 0.99),
                p(&self.rtt, 0.999),
                self.rtt.max() as f64 / 1000.0
            );
        }
        if !self.wake.is_empty() {
            s += &format!(
                "plant wake-up lateness: p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs\n",
                p(&self.wake, 0.5),
                p(&self.wake, 0.99),
                self.wake.max() as f64 / 1000.0
            );
        }
        if self.record_dropped > 0 {
            s += &format!("WARNING: {} records could not be written\n", self.record_dropped);
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_state_is_late_when_it_leaves_less_than_the_window() {
        let d = 1_000_000;
        assert!(!is_late_state(0, d), "a state on time");
        assert!(!is_late_state(d - LATE_STATE_WINDOW_NS, d), "exactly the window left");
        assert!(is_late_state(d - LATE_STATE_WINDOW_NS + 1, d));
        assert!(is_late_state(d, d) && is_late_state(d + 5, d), "at or past the deadline");
        let mut s = Stats { misses: 3, misses_late_state: 2, ..Stats::default() };
        s.cycles = 10;
        let sum = s.to_summary();
        assert_eq!((sum.misses, sum.misses_late_state), (3, 2));
        assert!(s.to_text().contains("misses 3 (2 of states the plant sent late)"), "{}", s.to_text());
    }
}
