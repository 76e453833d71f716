//! The kernel's real-time bandwidth, and how a spinning SCHED_FIFO thread stays inside it.
//!
//! Linux lets the SCHED_FIFO/RR tasks of a CPU run `sched_rt_runtime_us` out of every
//! `sched_rt_period_us` (950 000 of 1 000 000 by default). A thread that busy-polls for longer
//! is **throttled**: it is taken off the CPU until the next second begins — a stall of ~50 ms
//! in the middle of whatever period it was serving (102 ms seen in a 1 kHz run). The kernel's
//! accounting is a bucket that fills with the CPU's real-time run time and empties by the
//! runtime once a second, so what matters is the share of busy time over each second, not how
//! it is spread within it.
//!
//! [`RtBudget`] reads the two values and says what they allow; [`SpinLedger`] keeps a thread's
//! busy share at most [`RtBudget::busy_fraction`] (the kernel's share less a margin of
//! [`MARGIN`]) by asking for rests — sleeps — before it spins: `r = debt + (1 − f)·T` before a
//! spin of `T`, where the debt grows by `(1 − f)` per ns busy and shrinks by `f` per ns at rest.
//! A thread that spins most of every period therefore sleeps `(1 − f)` of it first, right after
//! its answer, when the next input is furthest away; one that already sleeps most of the
//! period (a hybrid wait) never has to. With throttling off (`sched_rt_runtime_us = -1`, on an
//! isolated CPU) the fraction is 1 and no rest is ever asked: the thread may own its core.
use std::fmt;

/// Points of the CPU kept free below the kernel's share, for the CPU's other real-time work
/// (interrupt threads, a second FIFO task), the cost of the sleeps themselves and the kernel's
/// accounting granularity (a tick).
pub const MARGIN: f64 = 0.05;

/// The shortest rest a spinning thread takes (ns), unless a quarter of its period is shorter
/// ([`min_rest_ns`]): rests owed below it are deferred and paid together. Few long rests rather
/// than many short ones, because in lockstep either side's rest stalls the other, and each rest
/// costs the other side its [`lockstep::LATE_NS`] of spinning before it rests along and the
/// overshoot of its last sleep: with 50 µs rests the Panda's lockstep lost an estimated 16 % of its
/// wall time to rests where 10 % is owed (`rmc-bench --quick`, 2026-12-24: 130k–144k cycles/s;
/// 145k–159k with 200 µs).
pub const MIN_REST_NS: u64 = 200_000;

/// The shortest rest at period `period_ns` (0: lockstep, no period): [`MIN_REST_NS`], at most a
/// quarter of the period (a rest is taken right after an answer, so it ends well before the
/// next state is due).
pub fn min_rest_ns(period_ns: u64) -> u64 {
    if period_ns == 0 { MIN_REST_NS } else { (period_ns / 4).min(MIN_REST_NS) }
}

/// How the two sides of a lockstep pair (the plant and its controller, each spinning on its
/// CPU for the other's message) rest together. The controller (rmcd, the floor's pong) rests
/// on its own ledger, in rests of [`MIN_REST_NS`]; the plant (rmc-sim, the floor's ping),
/// waiting longer than [`LATE_NS`](lockstep::LATE_NS) for an answer, finds the controller
/// resting (or slow) and rests with it, in sleeps of [`REST_PIECE_NS`](lockstep::REST_PIECE_NS),
/// while it owes rest; what it still owes past [`REST_CAP_NS`](lockstep::REST_CAP_NS) it rests
/// at once — and then the controller, past its spin window, blocks on the state's event, which
/// its ledger counts as rest too. The floor uses the same constants, so that it rests as rmc
/// does.
pub mod lockstep {
    /// An answer later than this (ns) finds the other side resting or slow (a lockstep round
    /// trip takes 1–3 µs on the development guest).
    pub const LATE_NS: u64 = 5_000;
    /// The sleeps of a side that rests with the other (ns).
    pub const REST_PIECE_NS: u64 = 20_000;
    /// Owing more rest than this (ns), a side rests at once.
    pub const REST_CAP_NS: u64 = 400_000;
    // A late answer is shorter than a piece, a piece than a rest; and a side rests along with
    // the other (up to a whole rest) before it rests alone.
    const _: () = assert!(LATE_NS < REST_PIECE_NS && REST_PIECE_NS < super::MIN_REST_NS);
    const _: () = assert!(REST_CAP_NS > super::MIN_REST_NS);
}

/// The kernel's real-time bandwidth limit (`/proc/sys/kernel/sched_rt_*`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RtBudget {
    /// `sched_rt_runtime_us`: real-time run time allowed per period (µs); −1: unlimited.
    pub runtime_us: i64,
    /// `sched_rt_period_us`: the accounting period (µs).
    pub period_us: i64,
}

impl RtBudget {
    /// Reads the machine's values; `None` where `/proc` does not have them (not Linux).
    pub fn read() -> Option<RtBudget> {
        crate::rt_throttling().map(|(runtime_us, period_us)| RtBudget { runtime_us, period_us })
    }

    /// Throttling is off: `runtime < 0` (−1) or `runtime ≥ period`.
    pub fn unlimited(&self) -> bool {
        self.runtime_us < 0 || self.period_us <= 0 || self.runtime_us >= self.period_us
    }

    /// The share of each period the kernel lets a CPU's real-time tasks run (1 when unlimited).
    pub fn kernel_share(&self) -> f64 {
        if self.unlimited() { 1.0 } else { self.runtime_us as f64 / self.period_us as f64 }
    }

    /// The busy share rmc allows a spinning thread: the kernel's less [`MARGIN`] (at least a
    /// tenth), 1 when throttling is off.
    pub fn busy_fraction(&self) -> f64 {
        if self.unlimited() { 1.0 } else { (self.kernel_share() - MARGIN).max(0.1) }
    }

    /// What the limit allows, in one sentence (printed at start and kept in the summaries).
    pub fn describe(&self) -> String {
        if self.unlimited() {
            format!(
                "sched_rt_runtime_us = {} (sched_rt_period_us = {}): real-time throttling is off; a spinning thread may keep its CPU busy all the time (dedicated-core mode allowed)",
                self.runtime_us, self.period_us
            )
        } else {
            format!(
                "sched_rt_runtime_us = {} of sched_rt_period_us = {}: SCHED_FIFO may use {:.0} % of each CPU per {:.0} ms, a thread that spins longer is throttled (stalled) for the rest of it; spin waits keep the control thread busy at most {:.0} % (they rest ≥ {:.0} % of every period)",
                self.runtime_us,
                self.period_us,
                100.0 * self.kernel_share(),
                self.period_us as f64 / 1000.0,
                100.0 * self.busy_fraction(),
                100.0 * (1.0 - self.busy_fraction())
            )
        }
    }
}

impl fmt::Display for RtBudget {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.describe())
    }
}

/// Whether a CPU is set apart for real-time work: `isolcpus=` (no scheduler load balancing,
/// nothing placed there by default) and `nohz_full=` (no scheduler tick while one task runs),
/// as the kernel lists them in `/sys/devices/system/cpu/{isolated,nohz_full}`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CpuIsolation {
    /// In `isolcpus=`.
    pub isolated: bool,
    /// In `nohz_full=`.
    pub nohz_full: bool,
}

impl CpuIsolation {
    /// Reads the kernel's lists for `cpu` (both false where they are absent).
    pub fn of(cpu: usize) -> CpuIsolation {
        let has = |p: &str| std::fs::read_to_string(p).map(|t| cpu_list_contains(t.trim(), cpu)).unwrap_or(false);
        CpuIsolation {
            isolated: has("/sys/devices/system/cpu/isolated"),
            nohz_full: has("/sys/devices/system/cpu/nohz_full"),
        }
    }
}

/// Whether a kernel CPU list (`0-2,5,7-8`; empty or `(null)`: none) contains `cpu`.
pub fn cpu_list_contains(list: &str, cpu: usize) -> bool {
    list.split(',').any(|part| {
        let mut ends = part.trim().splitn(2, '-').map(|x| x.trim().parse::<usize>());
        match (ends.next(), ends.next()) {
            (Some(Ok(a)), None) => a == cpu,
            (Some(Ok(a)), Some(Ok(b))) => (a..=b).contains(&cpu),
            _ => false,
        }
    })
}

/// Busy-time accounting of one thread against a busy fraction `f` (see the module
/// documentation). Pure arithmetic on `CLOCK_MONOTONIC` times; no allocation, no syscall.
#[derive(Debug, Clone, Copy)]
pub struct SpinLedger {
    f: f64,
    /// Rest owed (ns; negative: rest banked), as of `mark`.
    debt: f64,
    /// Time of the last change between busy and resting.
    mark: u64,
    resting: bool,
    /// Rests shorter than this are deferred (the debt carries to a later, longer one).
    min_rest: u64,
    /// Banked rest is capped at this (ns): the kernel empties its bucket once a second, so
    /// idle time does not carry far.
    max_credit: f64,
    rests: u64,
    rested_ns: u64,
}

impl SpinLedger {
    /// A ledger for busy fraction `f` (clamped to (0, 1]) that defers rests shorter than
    /// `min_rest_ns`, starting busy at `now`.
    pub fn new(f: f64, min_rest_ns: u64, now: u64) -> SpinLedger {
        let f = if f > 0.0 { f.min(1.0) } else { 1.0 };
        SpinLedger {
            f,
            debt: 0.0,
            mark: now,
            resting: false,
            min_rest: min_rest_ns,
            max_credit: 2.0 * min_rest_ns as f64,
            rests: 0,
            rested_ns: 0,
        }
    }

    /// The busy fraction kept.
    pub fn fraction(&self) -> f64 {
        self.f
    }

    /// The thread stops being busy at `now` (it sleeps, or blocks on an event).
    #[inline]
    pub fn rest_begins(&mut self, now: u64) {
        if !self.resting {
            self.debt += (1.0 - self.f) * now.saturating_sub(self.mark) as f64;
            self.mark = now;
            self.resting = true;
        }
    }

    /// The thread is busy again from `now`.
    #[inline]
    pub fn rest_ends(&mut self, now: u64) {
        if self.resting {
            let r = now.saturating_sub(self.mark);
            self.debt = (self.debt - self.f * r as f64).max(-self.max_credit);
            self.mark = now;
            self.resting = false;
            self.rests += 1;
            self.rested_ns += r;
        }
    }

    /// Rest owed at `now` (ns, negative: banked).
    #[inline]
    pub fn debt_at(&self, now: u64) -> f64 {
        if self.resting {
            (self.debt - self.f * now.saturating_sub(self.mark) as f64).max(-self.max_credit)
        } else {
            self.debt + (1.0 - self.f) * now.saturating_sub(self.mark) as f64
        }
    }

    /// The rest (ns) to take at `now` before spinning until `spin_end`, so that the debt is
    /// not positive when the spin ends: `debt + (1 − f)(spin_end − now)`; 0 when that is
    /// under the minimum rest (deferred) or nothing is owed.
    #[inline]
    pub fn rest_before(&self, now: u64, spin_end: u64) -> u64 {
        if self.f >= 1.0 {
            return 0;
        }
        let r = self.debt_at(now) + (1.0 - self.f) * spin_end.saturating_sub(now) as f64;
        if r < self.min_rest as f64 { 0 } else { r as u64 }
    }

    /// Rests taken and their total length (ns).
    pub fn rests(&self) -> (u64, u64) {
        (self.rests, self.rested_ns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;
    const US: u64 = 1_000;

    #[test]
    fn rests_are_long_but_end_well_inside_a_period() {
        assert_eq!(min_rest_ns(0), MIN_REST_NS, "lockstep: no period to fit");
        assert_eq!(min_rest_ns(MS), MIN_REST_NS, "1 kHz: 200 µs, under a quarter period");
        assert_eq!(min_rest_ns(100 * US), 25 * US, "10 kHz: a quarter period");
    }

    #[test]
    fn the_default_limit_allows_ninety_percent() {
        let b = RtBudget { runtime_us: 950_000, period_us: 1_000_000 };
        assert!(!b.unlimited());
        assert!((b.kernel_share() - 0.95).abs() < 1e-12);
        assert!((b.busy_fraction() - 0.90).abs() < 1e-12);
        let t = b.describe();
        assert!(t.contains("95 %") && t.contains("90 %") && t.contains("throttled"), "{t}");
        for off in [
            RtBudget { runtime_us: -1, period_us: 1_000_000 },
            RtBudget { runtime_us: 1_000_000, period_us: 1_000_000 },
        ] {
            assert!(off.unlimited());
            assert_eq!(off.busy_fraction(), 1.0);
            assert!(off.describe().contains("dedicated-core mode allowed"));
        }
        // A tiny runtime still leaves something to spin in.
        assert!((RtBudget { runtime_us: 10_000, period_us: 1_000_000 }.busy_fraction() - 0.1).abs() < 1e-12);
    }

    #[test]
    fn cpu_lists_parse_as_the_kernel_writes_them() {
        assert!(cpu_list_contains("1", 1) && !cpu_list_contains("1", 0));
        assert!(cpu_list_contains("0-2,5,7-8", 8) && cpu_list_contains("0-2,5,7-8", 5));
        assert!(!cpu_list_contains("0-2,5,7-8", 6) && !cpu_list_contains("", 0) && !cpu_list_contains("(null)", 0));
    }

    #[test]
    fn a_thread_that_spins_each_period_rests_a_tenth_of_it_first() {
        // 1 kHz: answer at t, the next state a period later; spin until 50 µs past it.
        let mut l = SpinLedger::new(0.9, 50 * US, 0);
        let mut t = 0;
        let mut busy = 0;
        for _ in 0..1000 {
            let spin_end = t + 1050 * US;
            let r = l.rest_before(t, spin_end);
            l.rest_begins(t);
            l.rest_ends(t + r);
            // The state comes a period after the last answer, 2 µs of work, next answer.
            let next = t + MS + 2 * US;
            busy += next - (t + r);
            t = next;
        }
        let share = busy as f64 / t as f64;
        assert!(share <= 0.9 + 1e-3 && share > 0.85, "busy share {share}");
        let (n, ns) = l.rests();
        assert_eq!(n, 1000, "one rest per period");
        assert!((ns / n) > 90 * US && (ns / n) < 120 * US, "{} µs per rest", ns / n / US);
    }

    #[test]
    fn short_rests_are_deferred_and_paid_in_one() {
        // Lockstep: a state 5 µs after each answer; rests come in ≥ 50 µs pieces, and the
        // busy share still stays at 90 % over the run.
        let mut l = SpinLedger::new(0.9, 50 * US, 0);
        let (mut t, mut rested, mut rests) = (0u64, 0u64, 0);
        while t < 100 * MS {
            let r = l.rest_before(t, t + 5 * US);
            if r > 0 {
                assert!(r >= 50 * US);
                l.rest_begins(t);
                t += r;
                l.rest_ends(t);
                rested += r;
                rests += 1;
            }
            t += 5 * US;
        }
        let share = 1.0 - rested as f64 / t as f64;
        assert!((0.89..=0.905).contains(&share), "busy share {share}");
        assert!(rests < t / (300 * US), "{rests} rests: not one per cycle");
    }

    #[test]
    fn a_mostly_sleeping_thread_never_rests_and_unlimited_never_does() {
        // Hybrid at 1 kHz: sleeps 900 µs of each period by itself.
        let mut l = SpinLedger::new(0.9, 20 * US, 0);
        let mut t = 0;
        for _ in 0..100 {
            l.rest_begins(t);
            t += 900 * US;
            l.rest_ends(t);
            assert_eq!(l.rest_before(t, t + 100 * US), 0);
            t += 100 * US;
        }
        let free = SpinLedger::new(1.0, 20 * US, 0);
        assert_eq!(free.rest_before(10 * MS, 20 * MS), 0);
        // Banked rest is capped: a long sleep does not buy a long spin.
        let mut l = SpinLedger::new(0.9, 20 * US, 0);
        l.rest_begins(0);
        l.rest_ends(1000 * MS);
        assert!(l.debt_at(1000 * MS) >= -40_000.0);
        assert!(l.rest_before(1000 * MS, 1001 * MS) > 0);
    }
}
