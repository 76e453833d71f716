//! Screening of every received state before the cycle uses it: what is answered, what ends a
//! plant run, and what is ignored and counted.
//!
//! A state comes from a plant process through iceoryx2; the daemon must survive a hostile or
//! buggy one, so nothing here can overflow or panic whatever the fields hold. The rules, in
//! order:
//!
//! 1. **Unknown flag bits** ([`state_flags::KNOWN`]): a newer or broken protocol: ignored.
//! 2. **A stamp in the future**: `stamp_ns` is the plant's `CLOCK_MONOTONIC` at publication, the
//!    same clock as the daemon's, so it cannot be ahead of the daemon's clock at receipt. One
//!    that is (by more than [`FUTURE_STAMP_TOLERANCE_NS`]) would hide every deadline miss and
//!    blind the stale-state detection: ignored.
//! 3. **A new plant run**: a state from another publisher (iceoryx2's unique publisher id: a
//!    restarted plant process is a new publisher), or seq 0 after a higher seq from the same one
//!    (a driver that restarts its count). Seq screening starts afresh. A restarted plant's first
//!    states may be lost while iceoryx2 connects the new publisher, so a new run is never
//!    recognised by its seq 0 alone (that took a whole run's states for replays).
//! 4. **End of run** ([`state_flags::END_OF_RUN`]): the plant's last state, which wants no answer.
//! 5. **Duplicates and replays** from the same run: the seq just answered again, not flagged as
//!    a resend; or an older one. Ignored. A jump forward is answered, and the seqs skipped are
//!    counted.
use rmc_ipc_types::state_flags;

/// How far a state's stamp may be ahead of the daemon's clock at receipt before it is ignored
/// (ns). Both read the same `CLOCK_MONOTONIC`; the margin covers nothing but a driver that
/// stamps with a slightly different clock source.
pub const FUTURE_STAMP_TOLERANCE_NS: u64 = 1_000_000;

/// What to do with a received state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// Answer it. `new_run`: it starts a new plant run; `skipped`: seqs jumped over.
    Answer {
        /// The first state of a new plant run (not the first run ever).
        new_run: bool,
        /// Seqs the plant skipped since the last answered one.
        skipped: u64,
    },
    /// The plant's run is over; no answer.
    EndOfRun {
        /// It is also the first state of a new run (a plant that ended at once).
        new_run: bool,
    },
    /// Flag bits outside [`state_flags::KNOWN`].
    UnknownFlags,
    /// `stamp_ns` ahead of the daemon's clock.
    FutureStamp,
    /// The seq just answered, again, without the resend flag.
    Duplicate,
    /// An older seq of the same run.
    Replay,
}

/// The screen's memory of the current plant run.
#[derive(Clone, Copy, Debug, Default)]
pub struct Intake {
    last_seq: Option<u64>,
    origin: Option<u128>,
}

impl Intake {
    /// A screen that has seen nothing.
    pub fn new() -> Intake {
        Intake::default()
    }

    /// The last seq answered in the current run.
    pub fn last_seq(&self) -> Option<u64> {
        self.last_seq
    }

    /// Screens a state with `seq`, `stamp_ns` and `flags`, published by `origin` (iceoryx2's
    /// unique publisher id), received at `now` (ns, `CLOCK_MONOTONIC`). A state to answer
    /// becomes the run's last seq.
    pub fn screen(&mut self, seq: u64, stamp_ns: u64, flags: u32, origin: u128, now: u64) -> Verdict {
        if flags & !state_flags::KNOWN != 0 {
            return Verdict::UnknownFlags;
        }
        if stamp_ns > now.saturating_add(FUTURE_STAMP_TOLERANCE_NS) {
            return Verdict::FutureStamp;
        }
        let other_publisher = self.origin.is_some_and(|o| o != origin);
        let restarted_count = seq == 0 && self.last_seq.is_some_and(|p| p > 0);
        let new_run = other_publisher || restarted_count;
        if new_run {
            self.last_seq = None;
        }
        self.origin = Some(origin);
        if flags & state_flags::END_OF_RUN != 0 {
            return Verdict::EndOfRun { new_run };
        }
        let mut skipped = 0;
        if let Some(prev) = self.last_seq {
            if seq == prev && flags & state_flags::RESEND == 0 {
                return Verdict::Duplicate;
            }
            if seq < prev {
                return Verdict::Replay;
            }
            // seq > prev here, so prev < u64::MAX and `prev + 1` cannot overflow.
            skipped = seq.saturating_sub(prev).saturating_sub(1);
        }
        self.last_seq = Some(seq);
        Verdict::Answer { new_run, skipped }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const A: u128 = 0xa;
    const B: u128 = 0xb;
    const NOW: u64 = 5_000_000_000;

    fn answer(new_run: bool, skipped: u64) -> Verdict {
        Verdict::Answer { new_run, skipped }
    }

    #[test]
    fn a_run_is_answered_in_order_and_jumps_are_counted() {
        let mut i = Intake::new();
        assert_eq!(i.screen(0, NOW, 0, A, NOW), answer(false, 0), "the first run is not a new one");
        assert_eq!(i.screen(1, NOW, 0, A, NOW), answer(false, 0));
        assert_eq!(i.screen(11, NOW, 0, A, NOW), answer(false, 9));
        assert_eq!(i.last_seq(), Some(11));
    }

    #[test]
    fn duplicates_and_replays_are_ignored_but_resends_answered() {
        let mut i = Intake::new();
        i.screen(49, NOW, 0, A, NOW);
        assert_eq!(i.screen(49, NOW, 0, A, NOW), Verdict::Duplicate);
        assert_eq!(i.screen(49, NOW, state_flags::RESEND, A, NOW), answer(false, 0));
        assert_eq!(i.screen(40, NOW, 0, A, NOW), Verdict::Replay);
        assert_eq!(i.last_seq(), Some(49), "ignored states change nothing");
    }

    #[test]
    fn a_restarted_plant_is_a_new_run_even_when_its_first_states_are_lost() {
        let mut i = Intake::new();
        for k in 0..500 {
            i.screen(k, NOW, 0, A, NOW);
        }
        // The new process's seqs 0..2 never arrived: seq 3 from a new publisher is a new run,
        // not a replay of the old run's seq 3.
        assert_eq!(i.screen(3, NOW, 0, B, NOW), answer(true, 0));
        assert_eq!(i.screen(4, NOW, 0, B, NOW), answer(false, 0));
        // Seq 0 from the same publisher after a higher one: a driver that restarts its count.
        assert_eq!(i.screen(0, NOW, 0, B, NOW), answer(true, 0));
    }

    #[test]
    fn end_of_run_is_not_answered_and_may_start_a_run() {
        let mut i = Intake::new();
        i.screen(7, NOW, 0, A, NOW);
        assert_eq!(i.screen(8, NOW, state_flags::END_OF_RUN, A, NOW), Verdict::EndOfRun { new_run: false });
        assert_eq!(i.screen(0, NOW, state_flags::END_OF_RUN, B, NOW), Verdict::EndOfRun { new_run: true });
    }

    #[test]
    fn hostile_fields_never_overflow() {
        let mut i = Intake::new();
        assert_eq!(i.screen(u64::MAX, NOW, 0, A, NOW), answer(false, 0));
        assert_eq!(i.screen(u64::MAX, NOW, state_flags::RESEND, A, NOW), answer(false, 0));
        assert_eq!(i.screen(u64::MAX, NOW, 0, A, NOW), Verdict::Duplicate);
        assert_eq!(i.screen(0, NOW, 0, A, NOW), answer(true, 0), "seq 0 after u64::MAX: a new count");
        assert_eq!(i.screen(u64::MAX, NOW, 0, A, NOW), answer(false, u64::MAX - 1));
        // Stamps: the daemon's clock near its end, and a stamp at u64::MAX.
        let mut j = Intake::new();
        assert_eq!(j.screen(0, u64::MAX, 0, A, u64::MAX - 10), answer(false, 0), "within the tolerance");
        assert_eq!(j.screen(1, u64::MAX, 0, A, 0), Verdict::FutureStamp);
    }

    #[test]
    fn future_stamps_and_unknown_flags_are_rejected_and_change_nothing() {
        let mut i = Intake::new();
        i.screen(3, NOW, 0, A, NOW);
        assert_eq!(i.screen(4, NOW + FUTURE_STAMP_TOLERANCE_NS + 1, 0, A, NOW), Verdict::FutureStamp);
        assert_eq!(i.screen(4, NOW + FUTURE_STAMP_TOLERANCE_NS, 0, A, NOW), answer(false, 0), "at the tolerance");
        assert_eq!(i.screen(5, NOW, 1 << 31, A, NOW), Verdict::UnknownFlags);
        assert_eq!(i.screen(5, NOW, 1 << 31, B, NOW), Verdict::UnknownFlags, "not even a new run");
        assert_eq!(i.screen(5, NOW, state_flags::KNOWN & !state_flags::END_OF_RUN, A, NOW), answer(false, 0));
    }
}
