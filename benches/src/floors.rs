//! The machine's floors, measured the way rmc is measured: a minimal two-process iceoryx2
//! ping-pong with rmc's own message types and QoS (`JointState` out, `TorqueCommand` back) in
//! each wait strategy, and a unix-datagram ping-pong (the floor of a blocking wake-up).
//!
//! The "ping" side runs in the calling process and plays the plant: a state every period at an
//! absolute time, the answer awaited until the deadline either as `rmc-sim --wait block` does
//! (blocking on the listener: the **blocking-plant floors**, which include the plant's own
//! wake-up) or as `rmc-sim --wait spin` does (polling, its states flagged ANSWER_POLLED). The
//! "pong" side is a second process (`rmc-bench __pong`) that answers each state at once with a
//! fixed torque, waiting as rmcd's wait strategies do (the spin within the real-time budget):
//! rmc minus the control law, the lifecycle, the metrics and the recording. Both spinning is
//! the **physical floor**: shared memory and two cores, nothing else.
use anyhow::{Context, Result, anyhow};
use hdrhistogram::Histogram;
use rmc_ipc_types::ports::{RobotServices, wait_event_until};
use rmc_ipc_types::{JointState, MAX_JOINTS, TorqueCommand, state_flags};
use rmc_rt::budget::{RtBudget, SpinLedger, lockstep};
use rmc_rt::now_ns;
use std::os::unix::net::UnixDatagram;
use std::path::Path;
use std::time::Duration;

/// How the answering side waits (as `[timing] wait`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wait {
    /// Block on the listener.
    Block,
    /// Busy-poll, bounded by a period.
    Spin,
    /// Sleep until just before the expected arrival, spin a bounded window, then block.
    Hybrid,
}

impl Wait {
    /// Parses `block`, `spin`, `hybrid`.
    pub fn parse(s: &str) -> Result<Wait> {
        match s {
            "block" => Ok(Wait::Block),
            "spin" => Ok(Wait::Spin),
            "hybrid" => Ok(Wait::Hybrid),
            _ => Err(anyhow!("wait: expected block, spin or hybrid, got {s:?}")),
        }
    }
    /// The name.
    pub fn name(self) -> &'static str {
        match self {
            Wait::Block => "block",
            Wait::Spin => "spin",
            Wait::Hybrid => "hybrid",
        }
    }
}

/// One floor measurement.
#[derive(Debug)]
pub struct FloorRun {
    /// Round trips (ns).
    pub rtt: Histogram<u64>,
    /// Pings with no answer by the deadline.
    pub misses: u64,
    /// Pings sent.
    pub sent: u64,
    /// Wall time (s).
    pub wall_s: f64,
}

/// The pong side of the iceoryx2 ping-pong: answers every state of `robot` until a state
/// flagged END_OF_RUN, or 10 s of silence.
pub fn pong(robot: &str, wait: Wait, period_ns: u64) -> Result<()> {
    rmc_ipc_types::ports::quiet_iceoryx_logs();
    let services = RobotServices::open(&format!("bench-pong-{}", std::process::id()), robot)?;
    let sub = services.state_subscriber()?;
    let listener = services.state_listener()?;
    let publisher = services.command_publisher(Duration::from_secs(2)).map_err(|e| anyhow!("{e}"))?;
    let notifier = services.command_notifier()?;
    let mut last_stamp = 0u64;
    let mut last_seen = now_ns();
    // rmcd's default windows, cut for the period as rmcd cuts them (the same wait, like for like).
    let (spin, early) = if wait == Wait::Hybrid {
        rmc_rt::hybrid_spin_windows(period_ns, 50_000, 100_000)
    } else {
        (50_000u64, 100_000u64)
    };
    // rmcd's real-time budget: rest what is owed before a spin.
    let f = RtBudget::read().map_or(1.0, |b| b.busy_fraction());
    let mut ledger = SpinLedger::new(f, rmc_rt::budget::min_rest_ns(period_ns), now_ns());
    loop {
        let now = now_ns();
        if now > last_seen + 10_000_000_000 {
            return Ok(());
        }
        let mut got: Option<JointState> = None;
        let take = |got: &mut Option<JointState>| {
            while let Ok(Some(s)) = sub.receive() {
                *got = Some(*s);
            }
            got.is_some()
        };
        if !take(&mut got) {
            if wait != Wait::Block {
                let expected = if last_stamp > 0 { last_stamp + period_ns } else { now };
                // Lockstep (no period): spin a window after each answer, as rmcd does.
                let window = if period_ns == 0 { spin } else { spin.min(period_ns) };
                let end = now.max(expected) + window;
                let mut wake = now + ledger.rest_before(now, end);
                if wait == Wait::Hybrid {
                    wake = wake.max(expected.saturating_sub(early));
                }
                if wake > now {
                    ledger.rest_begins(now);
                    rmc_rt::sleep_until_ns(wake);
                    ledger.rest_ends(now_ns());
                }
                while !take(&mut got) && now_ns() < end {
                    std::hint::spin_loop();
                }
            }
            ledger.rest_begins(now_ns());
            while got.is_none() && now_ns() < last_seen + 10_000_000_000 {
                wait_event_until(&listener, now_ns() + 100_000_000);
                take(&mut got);
            }
            ledger.rest_ends(now_ns());
        }
        let Some(s) = got else { continue };
        last_seen = now_ns();
        if s.flags & state_flags::END_OF_RUN != 0 {
            return Ok(());
        }
        last_stamp = s.stamp_ns;
        let cmd = TorqueCommand {
            seq: s.seq,
            state_stamp_ns: s.stamp_ns,
            stamp_ns: now_ns(),
            joint_count: s.joint_count,
            status: 0,
            tau: [0.0; MAX_JOINTS],
        };
        let _ = publisher.send_copy(cmd);
        // A ping that polls needs no event (as rmcd leaves it out).
        if s.flags & state_flags::ANSWER_POLLED == 0 {
            let _ = notifier.notify();
        }
    }
}

fn state(seq: u64, joints: u32, flags: u32) -> JointState {
    JointState {
        seq,
        plant_time_ns: 0,
        stamp_ns: now_ns(),
        joint_count: joints,
        flags,
        q: [0.1; MAX_JOINTS],
        qd: [0.0; MAX_JOINTS],
    }
}

/// How the ping (the plant side) waits for its answers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PingWait {
    /// Block on the listener until the deadline (`rmc-sim --wait block`).
    Block,
    /// Wake early and spin to the period's start, then poll until the deadline, the states
    /// flagged ANSWER_POLLED (`rmc-sim --wait spin`).
    Spin,
}

/// Spinning ping: wake this long before each period's start (ns), as `rmc-sim --wait spin`.
pub const PING_WAKE_EARLY_NS: u64 = 30_000;

/// The ping side: `duration_s` of states every `period_ns` (0: lockstep, as fast as answers
/// come, spinning), each answer awaited until `deadline_ns` as `how` says. State `k` is due at
/// `t_k = t_0 + k · period_ns`; a wake-up a whole period late skips the lost periods.
pub fn ping(
    robot: &str,
    period_ns: u64,
    deadline_ns: u64,
    duration_s: f64,
    joints: u32,
    how: PingWait,
) -> Result<FloorRun> {
    rmc_ipc_types::ports::quiet_iceoryx_logs();
    let services = RobotServices::open(&format!("bench-ping-{}", std::process::id()), robot)?;
    let publisher = services.state_publisher(Duration::from_secs(2)).map_err(|e| anyhow!("{e}"))?;
    let notifier = services.state_notifier()?;
    let sub = services.command_subscriber()?;
    let listener = services.command_listener()?;
    await_pong(&services)?;
    let mut h = rmc_latency::histogram();
    let (mut misses, mut sent) = (0u64, 0u64);
    let start = now_ns();
    let end = start + (duration_s * 1e9) as u64;
    let mut k = 0u64;
    let t0 = start + 1_000_000;
    let mut ledger =
        SpinLedger::new(RtBudget::read().map_or(1.0, |b| b.busy_fraction()), rmc_rt::budget::min_rest_ns(0), start);
    let polls = how == PingWait::Spin || period_ns == 0;
    loop {
        let t_k = if period_ns > 0 { t0 + k * period_ns } else { now_ns() };
        if t_k >= end {
            break;
        }
        if period_ns > 0 {
            let lost = wait_for_period(t_k, period_ns, how);
            if lost > 0 {
                k += lost;
                continue;
            }
        }
        let s = state(k, joints, if polls { state_flags::ANSWER_POLLED } else { 0 });
        let stamp = s.stamp_ns;
        let _ = publisher.send_copy(s);
        let _ = notifier.notify();
        sent += 1;
        let drain = || {
            let mut answered = false;
            while let Ok(Some(c)) = sub.receive() {
                if c.seq == k {
                    h.saturating_record((now_ns() - stamp).max(1));
                    answered = true;
                }
            }
            answered
        };
        let block = |deadline: u64| {
            wait_event_until(&listener, deadline);
        };
        let wait = AnswerWait { stamp, deadline: stamp + deadline_ns, polls, lockstep: period_ns == 0 };
        if !await_answer(&wait, &mut ledger, drain, block) {
            misses += 1;
        }
        if period_ns == 0 {
            lockstep_rest(&mut ledger);
        }
        k += 1;
    }
    let wall_s = (now_ns() - start) as f64 * 1e-9;
    let _ = publisher.send_copy(state(k, joints, state_flags::END_OF_RUN));
    let _ = notifier.notify();
    Ok(FloorRun { rtt: h, misses, sent, wall_s })
}

/// Waits (up to 20 s) for the pong process to connect its command publisher and state
/// subscriber, then 50 ms more for it to settle.
fn await_pong(services: &RobotServices) -> Result<()> {
    let t_connect = now_ns() + 20_000_000_000;
    while services.command_publishers() == 0 || services.state_subscribers() == 0 {
        if now_ns() > t_connect {
            return Err(anyhow!("the pong process did not connect within 20 s"));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    std::thread::sleep(Duration::from_millis(50));
    Ok(())
}

/// Sleeps to the period's start `t_k` (a spinning ping wakes [`PING_WAKE_EARLY_NS`] early,
/// at most a quarter period, and spins to it); returns the whole periods lost when the
/// wake-up came a period or more late (a host stall, skipped as rmc-sim skips them), else 0.
#[inline]
fn wait_for_period(t_k: u64, period_ns: u64, how: PingWait) -> u64 {
    if how == PingWait::Spin {
        rmc_rt::sleep_until_ns(t_k.saturating_sub(PING_WAKE_EARLY_NS.min(period_ns / 4)));
        while now_ns() < t_k {
            std::hint::spin_loop();
        }
    } else {
        rmc_rt::sleep_until_ns(t_k);
    }
    let now = now_ns();
    if now >= t_k + period_ns { (now - t_k) / period_ns } else { 0 }
}

/// How one answer is awaited: the state's stamp and deadline (ns), whether the ping polls
/// (else it blocks on the listener), and whether the run is lockstep.
struct AnswerWait {
    stamp: u64,
    deadline: u64,
    polls: bool,
    lockstep: bool,
}

/// Awaits the answer to one state until `w.deadline`: `drain` takes every command received
/// and says whether the answer was among them; between drains the ping spins (lockstep:
/// resting in pieces within the budget while an answer is late, by [`lockstep`]'s constants, as
/// rmc-sim's lockstep spin does) or `block`s on the listener until the deadline. Whether it came.
#[inline]
fn await_answer(
    w: &AnswerWait,
    ledger: &mut SpinLedger,
    mut drain: impl FnMut() -> bool,
    mut block: impl FnMut(u64),
) -> bool {
    loop {
        let answered = drain();
        let now = now_ns();
        if answered || now >= w.deadline {
            return answered;
        }
        if w.polls {
            if w.lockstep && now - w.stamp > lockstep::LATE_NS && ledger.debt_at(now) > 0.0 {
                ledger.rest_begins(now);
                rmc_rt::sleep_until_ns(now + lockstep::REST_PIECE_NS);
                ledger.rest_ends(now_ns());
            }
            std::hint::spin_loop();
        } else {
            block(w.deadline);
        }
    }
}

/// Lockstep: after a round trip, rests off the debt to the real-time budget once it passes
/// [`lockstep::REST_CAP_NS`] (for `debt / fraction` ns), as rmc-sim does.
#[inline]
fn lockstep_rest(ledger: &mut SpinLedger) {
    let now = now_ns();
    if ledger.debt_at(now) > lockstep::REST_CAP_NS as f64 {
        ledger.rest_begins(now);
        rmc_rt::sleep_until_ns(now + (ledger.debt_at(now) / ledger.fraction()) as u64);
        ledger.rest_ends(now_ns());
    }
}

/// The pong side of the unix-datagram ping-pong: echoes a 160-byte answer to every 288-byte
/// datagram on `path`, until an empty datagram.
pub fn uds_pong(path: &Path) -> Result<()> {
    let _ = std::fs::remove_file(path);
    let sock = UnixDatagram::bind(path).with_context(|| format!("binding {}", path.display()))?;
    sock.set_read_timeout(Some(Duration::from_secs(20)))?;
    let mut buf = [0u8; 512];
    loop {
        let (n, from) = sock.recv_from(&mut buf)?;
        if n == 0 {
            break;
        }
        if let Some(p) = from.as_pathname() {
            let _ = sock.send_to(&buf[..std::mem::size_of::<TorqueCommand>()], p);
        }
    }
    let _ = std::fs::remove_file(path);
    Ok(())
}

/// The ping side of the unix-datagram ping-pong (blocking receive with the deadline as timeout).
pub fn uds_ping(own: &Path, peer: &Path, period_ns: u64, deadline_ns: u64, duration_s: f64) -> Result<FloorRun> {
    let _ = std::fs::remove_file(own);
    let sock = UnixDatagram::bind(own).with_context(|| format!("binding {}", own.display()))?;
    let t_connect = now_ns() + 20_000_000_000;
    while !peer.exists() {
        if now_ns() > t_connect {
            return Err(anyhow!("the unix-socket pong did not bind {} within 20 s", peer.display()));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let msg = [7u8; std::mem::size_of::<JointState>()];
    let mut buf = [0u8; 512];
    let mut h = rmc_latency::histogram();
    let (mut misses, mut sent) = (0u64, 0u64);
    let start = now_ns();
    let end = start + (duration_s * 1e9) as u64;
    let t0 = start + 1_000_000;
    let mut k = 0u64;
    loop {
        let t_k = t0 + k * period_ns;
        if t_k >= end {
            break;
        }
        rmc_rt::sleep_until_ns(t_k);
        let now = now_ns();
        if now >= t_k + period_ns {
            k += (now - t_k) / period_ns;
            continue;
        }
        let stamp = now_ns();
        sock.send_to(&msg, peer)?;
        sent += 1;
        sock.set_read_timeout(Some(Duration::from_nanos(deadline_ns.max(1000))))?;
        match sock.recv(&mut buf) {
            Ok(_) => {
                h.saturating_record((now_ns() - stamp).max(1));
            }
            Err(_) => misses += 1,
        }
        // Drain a late answer so that it is not taken for the next one.
        sock.set_nonblocking(true)?;
        while sock.recv(&mut buf).is_ok() {}
        sock.set_nonblocking(false)?;
        k += 1;
    }
    let wall_s = (now_ns() - start) as f64 * 1e-9;
    let _ = sock.send_to(&[], peer);
    let _ = std::fs::remove_file(own);
    Ok(FloorRun { rtt: h, misses, sent, wall_s })
}
