//! The plant's publication phase: where in the period the periodic trigger's own clock wakes
//! ([`PhaseLock::align`]), and when the event trigger expects the next state
//! ([`PhaseLock::next_after`]).
//!
//! Plant and daemon share `CLOCK_MONOTONIC` and the period, so only the phase has to be found.
//! A state's stamp is its publication time: the plant's tick `T₀ + seq·P` plus that tick's
//! wake-up lateness, which is never negative. So `stamp − seq·P` is `T₀` plus a lateness, with
//! no modular ambiguity however late a state is, and its minimum over a window of recent
//! states is `T₀` plus the plant's smallest lateness. The clock wakes `lead` after that phase.
//! Taking the minimum, not the latest or the mean, keeps late publications from dragging the
//! clock later (a clock that follows late states drifts through the whole period and, once
//! past the deadline, misses nearly every state); a plant that re-phases (a restart, which
//! resets the lock, or periods it drops) is followed within one window. Periods the plant
//! drops without counting shift `T₀` by whole periods, which leave the phase as it is.

/// States remembered.
pub const WINDOW: usize = 32;

/// See the module documentation.
#[derive(Clone, Debug)]
pub struct PhaseLock {
    period: i64,
    lead: i64,
    offsets: [i64; WINDOW],
    len: usize,
    next: usize,
}

impl PhaseLock {
    /// A lock for `period_ns` that wakes `lead_ns` after the plant's earliest publication.
    pub fn new(period_ns: u64, lead_ns: u64) -> Self {
        Self { period: period_ns.max(1) as i64, lead: lead_ns as i64, offsets: [0; WINDOW], len: 0, next: 0 }
    }

    /// The lead for a period: 50 µs, but at most a fifth of the period (20 µs at 10 kHz).
    pub fn default_lead_ns(period_ns: u64) -> u64 {
        (period_ns / 5).min(50_000)
    }

    /// Forgets every state (a new plant run).
    pub fn reset(&mut self) {
        self.len = 0;
        self.next = 0;
    }

    /// `x` folded into `[−P/2, P/2)`.
    #[inline]
    fn wrap(&self, x: i64) -> i64 {
        let p = self.period;
        (x + p / 2).rem_euclid(p) - p / 2
    }

    /// Records a state: its seq and publication stamp.
    #[inline]
    pub fn observe(&mut self, seq: u64, stamp_ns: u64) {
        self.offsets[self.next] = (stamp_ns as i64).wrapping_sub((seq as i64).wrapping_mul(self.period));
        self.next = (self.next + 1) % WINDOW;
        self.len = (self.len + 1).min(WINDOW);
    }

    /// The event trigger's expectation: the first time after `last_stamp` (in
    /// `(last_stamp, last_stamp + P]`) at the plant's earliest publication phase — when the
    /// next state comes if it is as early as the plant's earliest; `None` before any state.
    /// A state published late does not make the next one expected late: its successor's tick
    /// is a period after its own tick, not after its late stamp. The interval is one period
    /// long, so the answer is unique.
    #[inline]
    pub fn next_after(&self, last_stamp: u64) -> Option<u64> {
        let earliest = self.offsets[..self.len].iter().copied().min()?;
        let r = earliest.wrapping_sub(last_stamp as i64).rem_euclid(self.period) as u64;
        Some(last_stamp.saturating_add(if r == 0 { self.period as u64 } else { r }))
    }

    /// The wake-up time closest to `nominal` (within half a period) that sits `lead` after
    /// the plant's earliest publication phase; `nominal` itself before any state.
    #[inline]
    pub fn align(&self, nominal: u64) -> u64 {
        let Some(earliest) = self.offsets[..self.len].iter().copied().min() else { return nominal };
        let shift = self.wrap(earliest.wrapping_add(self.lead).wrapping_sub(nominal as i64));
        (nominal as i64 + shift) as u64
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: u64 = 100_000; // 10 kHz
    const T0: u64 = 7_000_000;

    #[test]
    fn wakes_lead_after_the_earliest_publication() {
        let mut lock = PhaseLock::new(P, 20_000);
        // The plant ticks at T0 + seq P; its publications are late by 1–40 µs.
        for (seq, late) in [3_000u64, 1_000, 40_000, 2_500, 15_000, 1_200].iter().enumerate() {
            lock.observe(seq as u64, T0 + seq as u64 * P + late);
        }
        // Any nominal time moves to tick + 1 µs (the earliest) + 20 µs, by at most P/2.
        for nominal in [17_000_000u64, 17_030_000, 16_960_000, 20_049_000] {
            let t = lock.align(nominal);
            assert_eq!((t - T0) % P, 21_000, "nominal {nominal} → {t}");
            assert!(t.abs_diff(nominal) <= P / 2);
        }
    }

    #[test]
    fn the_next_state_is_expected_at_the_next_earliest_phase() {
        let mut lock = PhaseLock::new(P, 20_000);
        assert_eq!(lock.next_after(T0), None, "nothing known yet");
        // Ticks at T0 + seq P, publications 2–60 µs late.
        for (seq, late) in [(0u64, 60_000u64), (1, 2_000), (2, 35_000), (3, 5_000)] {
            lock.observe(seq, T0 + seq * P + late);
        }
        // After an on-time state (seq 1, 2 µs late), the next is expected a period on.
        assert_eq!(lock.next_after(T0 + P + 2_000), Some(T0 + 2 * P + 2_000));
        // After a state 35 µs late (seq 2), the next is still expected at its tick + 2 µs,
        // 65 µs after that late stamp, not a whole period after it.
        assert_eq!(lock.next_after(T0 + 2 * P + 35_000), Some(T0 + 3 * P + 2_000));
        // After one nearly a period late, within the period that follows it (never at or
        // before the stamp itself).
        let late = T0 + 3 * P + 99_000;
        assert_eq!(lock.next_after(late), Some(T0 + 4 * P + 2_000));
        assert_eq!(lock.next_after(T0 + 4 * P + 2_000), Some(T0 + 5 * P + 2_000), "exactly at the phase: a period on");
        lock.reset();
        assert_eq!(lock.next_after(T0), None, "a new run forgets the phase");
    }

    #[test]
    fn late_states_do_not_move_the_clock() {
        let mut lock = PhaseLock::new(P, 20_000);
        let mut t = T0;
        for seq in 0..1000u64 {
            // The very first and every seventh publication 60–95 µs late; from the first
            // on-time ones on, the clock sits at tick + 0.5 µs + 20 µs and stays there.
            let late = if seq % 7 == 0 { 60_000 + seq * 37 % 35_000 } else { 500 + seq % 3 };
            lock.observe(seq, T0 + seq * P + late);
            t = lock.align(t + P);
            if seq >= 3 {
                assert_eq!((t - T0) % P, 20_500, "seq {seq}: drifted");
            }
        }
    }

    #[test]
    fn follows_a_plant_that_re_phases() {
        let mut lock = PhaseLock::new(P, 20_000);
        for seq in 0..100u64 {
            lock.observe(seq, T0 + seq * P + 1_000);
        }
        // The plant drops three periods without counting them: same phase.
        for seq in 100..200u64 {
            lock.observe(seq, T0 + (seq + 3) * P + 1_000);
        }
        assert_eq!((lock.align(T0 + 300 * P) - T0) % P, 21_000);
        // It restarts 37 µs later in the period: followed once the window is through.
        lock.reset();
        assert_eq!(lock.align(12_345), 12_345, "no state since the reset: the clock as it is");
        for seq in 0..WINDOW as u64 {
            lock.observe(seq, T0 + 900 * P + seq * P + 38_000);
        }
        assert_eq!((lock.align(T0 + 2000 * P) - T0) % P, 58_000);
    }

    #[test]
    fn lead_scales_with_the_period() {
        assert_eq!(PhaseLock::default_lead_ns(1_000_000), 50_000);
        assert_eq!(PhaseLock::default_lead_ns(100_000), 20_000);
        // A phase at the end of the period wraps into the next one.
        let mut lock = PhaseLock::new(P, 20_000);
        lock.observe(0, T0 + 90_000);
        assert_eq!(lock.align(T0 + 10 * P + 5_000), T0 + 10 * P + 10_000);
    }
}
