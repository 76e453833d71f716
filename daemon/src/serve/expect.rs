//! When the event trigger's spin and hybrid waits expect the next state.
//!
//! A real-time plant publishes once a period, at its tick plus its wake-up's lateness. A
//! lockstep plant publishes a few µs after it has our torque: expecting its state a period on
//! would put the control thread to sleep while the state arrives (at 1 kHz that capped a
//! lockstep run near 1,100 cycles/s). The plant's **reaction** — its next stamp minus the stamp
//! of our last command — tells the two apart: under a quarter of a period, the plant answers
//! our commands and its next state is expected that long after our latest command; otherwise
//! at the plant's next tick after its last state (its earliest publication phase,
//! [`super::phase::PhaseLock::next_after`]; a period after the last stamp while no phase is
//! known), so that a state published late does not make the next one expected late. The
//! reaction is the plant's own time, whatever this thread did, so the rule cannot feed on our
//! own sleeps.

/// The plant's reaction to our last command (ns), or `None` when unknown: no command sent yet,
/// or a state stamped before our command (a real-time plant's next period).
#[inline]
pub fn reaction(state_stamp_ns: u64, last_command_ns: u64) -> Option<u64> {
    (last_command_ns > 0 && state_stamp_ns >= last_command_ns).then(|| state_stamp_ns - last_command_ns)
}

/// The time (ns) the next state is expected: `now` when nothing is known yet, our last command
/// plus the plant's reaction where that reaction is under `period / 4`, else `periodic` — the
/// plant's next earliest publication after the last state ([`super::phase::PhaseLock::next_after`],
/// so that a state the plant published late does not make its successor expected late), or,
/// without it, the last state's stamp plus a period. Saturating: a hostile stamp cannot overflow
/// it.
#[inline]
pub fn next_state_at(
    now: u64,
    last_stamp: u64,
    last_command_ns: u64,
    reaction: Option<u64>,
    period_ns: u64,
    periodic: Option<u64>,
) -> u64 {
    if last_stamp == 0 {
        return now;
    }
    match reaction {
        Some(r) if r < period_ns / 4 => last_command_ns.saturating_add(r),
        _ => periodic.unwrap_or_else(|| last_stamp.saturating_add(period_ns)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const P: u64 = 1_000_000;

    #[test]
    fn a_lockstep_plant_is_expected_right_after_our_command() {
        // Our command at 10.000 ms, the plant's next state 4 µs later: reaction 4 µs; the next
        // one is expected 4 µs after our next command, not a period after the state.
        let r = reaction(10_004_000, 10_000_000);
        assert_eq!(r, Some(4_000));
        assert_eq!(next_state_at(10_010_000, 10_004_000, 10_009_000, r, P, None), 10_013_000);
    }

    #[test]
    fn a_real_time_plant_is_expected_a_period_after_its_last_state() {
        // The plant's state comes 990 µs after our command (its next period): a period on.
        let r = reaction(11_000_000, 10_010_000);
        assert_eq!(r, Some(990_000));
        assert_eq!(next_state_at(11_000_100, 11_000_000, 11_000_050, r, P, None), 12_000_000);
        // A state stamped before our command (we answered late): unknown, a period on.
        assert_eq!(reaction(10_000_000, 10_000_500), None);
        assert_eq!(next_state_at(10_001_000, 10_000_000, 10_000_500, None, P, None), 11_000_000);
        // Nothing sent yet, nothing known: now.
        assert_eq!(reaction(5, 0), None);
        assert_eq!(next_state_at(42, 0, 0, None, P, None), 42);
    }

    #[test]
    fn a_real_time_plant_is_expected_at_its_next_earliest_phase_when_known() {
        // The last state 35 µs late; the phase lock says the next is due 65 µs after it.
        let r = reaction(11_035_000, 10_010_000);
        assert_eq!(next_state_at(11_035_100, 11_035_000, 11_035_050, r, P, Some(12_000_000)), 12_000_000);
        // A lockstep plant keeps its reaction rule whatever the lock says.
        let r = reaction(10_004_000, 10_000_000);
        assert_eq!(next_state_at(10_010_000, 10_004_000, 10_009_000, r, P, Some(11_000_000)), 10_013_000);
    }

    #[test]
    fn the_quarter_period_is_the_boundary() {
        assert_eq!(next_state_at(0, 1, 100, Some(P / 4 - 1), P, None), 100 + P / 4 - 1);
        assert_eq!(next_state_at(0, 1, 100, Some(P / 4), P, None), 1 + P);
    }

    #[test]
    fn hostile_stamps_saturate() {
        assert_eq!(next_state_at(0, u64::MAX - 3, 0, None, P, None), u64::MAX);
        assert_eq!(next_state_at(0, 7, u64::MAX - 1, Some(10), P, None), u64::MAX);
        assert_eq!(reaction(u64::MAX, 1), Some(u64::MAX - 1));
    }
}
