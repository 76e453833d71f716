//! The control thread: wait for (or clock) a state, compute, shape, publish, measure.
//!
//! Real-time rules (DESIGN.md): every buffer exists before the first cycle; a cycle makes no
//! heap allocation, takes no lock shared with other threads, logs nothing and does no syscall
//! but the wait and iceoryx2's send/receive/notify. Metrics leave through a bounded channel
//! swap; requests arrive through an atomic mailbox.
//!
//! The spin waits stay inside the kernel's real-time budget ([`rmc_rt::budget`]): before a spin the
//! thread rests (sleeps) what its [`SpinLedger`] says it owes, so that it is never throttled in
//! the middle of a period; with a dedicated core (throttling off) it spins all the time. The
//! command's notification is left out when the plant says it polls for the answer
//! ([`state_flags::ANSWER_POLLED`]).
use super::envelope::EnvelopeCheck;
use super::expect;
use super::intake::{Intake, Verdict};
use super::metrics::{Metrics, id};
use super::phase::PhaseLock;
use super::safety::{FaultCause, Lifecycle, Limits, safe_torque, shape};
pub use crate::record::CycleRecord;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use rmc_config::{SafeTorque, Trigger, WaitStrategy};
use rmc_control::Controller;
use rmc_dynamics::{JointVector, Model, Workspace, joint_vector};
use rmc_ipc_types::ports::{CommandPublisher, Ipc, StateSubscriber, wait_event_until};
use rmc_ipc_types::{JointState, MAX_JOINTS, TorqueCommand, command_status, state_flags};
use rmc_rt::budget::SpinLedger;
use rmc_rt::now_ns;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender};

/// Requests from other threads (`rmcd ctl`, signals), one at a time.
pub mod request {
    /// Nothing pending.
    pub const NONE: u32 = 0;
    /// Start the law.
    pub const ACTIVATE: u32 = 1;
    /// Back to the safe torque.
    pub const DEACTIVATE: u32 = 2;
    /// Leave fault.
    pub const RESET: u32 = 3;
}

/// What [`ControlLoop::take_in`] made of a received state.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Taken {
    /// Answer it.
    Answer,
    /// The plant's run ended (handled).
    EndOfRun,
    /// Ignored and counted.
    Ignored,
}

/// What the control thread shares, all atomics.
#[derive(Debug, Default)]
pub struct Shared {
    /// +1 per cycle.
    pub heartbeat: AtomicU64,
    /// +1 per loop iteration, with or without a state (the loop is not hung).
    pub alive: AtomicU64,
    /// Stop after the current cycle.
    pub stop: AtomicBool,
    /// A pending [`request`].
    pub request: AtomicU32,
    /// [`Lifecycle`] as u32.
    pub lifecycle: AtomicU32,
    /// [`FaultCause`] as u32.
    pub cause: AtomicU32,
    /// Cycles answered.
    pub cycles: AtomicU64,
    /// Deadline misses by the daemon's clock.
    pub misses: AtomicU64,
    /// Faults entered.
    pub faults: AtomicU64,
    /// Last state seq answered.
    pub last_seq: AtomicU64,
    /// ‖e‖ of the last active cycle, f64 bits.
    pub e_norm: AtomicU64,
    /// Envelope at the last active cycle, f64 bits.
    pub envelope: AtomicU64,
    /// The [`Counters`] the metrics endpoint shows, republished by relaxed stores.
    pub tallies: super::metrics::Tallies,
}

/// Counters the loop keeps for the summary.
#[derive(Debug, Default, Clone, Copy)]
pub struct Counters {
    /// States answered.
    pub cycles: u64,
    /// Responses later than the deadline.
    pub misses: u64,
    /// Faults entered.
    pub faults: u64,
    /// States that were overwritten before being read (newer one answered).
    pub skipped: u64,
    /// Cycles with saturation or rate limiting.
    pub shaped: u64,
    /// Invalid states.
    pub invalid: u64,
    /// Cycles with the law active.
    pub active_cycles: u64,
    /// Envelope checks that passed.
    pub envelope_checks: u64,
    /// Activations whose re-based start the certificate does not cover (`V̄0` above its level
    /// `c`): no envelope check (and no envelope fault) for that activation.
    pub uncovered_starts: u64,
    /// Records the writer's ring could not take.
    pub records_dropped: u64,
    /// Minor page faults of the control thread during the loop.
    pub minor_faults: u64,
    /// Major page faults.
    pub major_faults: u64,
    /// Plant runs that ended on purpose (a state flagged END_OF_RUN).
    pub plant_runs_ended: u64,
    /// New plant runs seen (seq back to 0).
    pub new_runs: u64,
    /// States with the seq just answered, not flagged as a resend (ignored).
    pub duplicates: u64,
    /// States with a seq older than the last answered, from the same run (ignored).
    pub replays: u64,
    /// States with flag bits outside the protocol's (ignored).
    pub unknown_flags: u64,
    /// States stamped ahead of the daemon's clock (ignored).
    pub future_stamps: u64,
    /// Seqs the plant skipped (jumps forward).
    pub seq_gaps: u64,
    /// Periodic trigger: periods skipped after a wake-up a whole period late.
    pub periods_skipped: u64,
    /// Periodic trigger: wake-ups that found no new state and waited for a late one.
    pub waited_for_state: u64,
    /// Stale-state faults cleared by a new plant run.
    pub recoveries: u64,
    /// Allocations of the control thread during the loop (with rmcd's counting allocator).
    pub allocations: u64,
    /// Active cycles with more deadline misses in a row than the certificate covers (outside
    /// its claim).
    pub uncertified: u64,
    /// Allocations and cycles in steady state (from the 100th cycle on).
    pub steady_allocations: u64,
    /// Cycles counted for [`Counters::steady_allocations`].
    pub steady_cycles: u64,
    /// Commands sent without the event notification (the plant polls: ANSWER_POLLED).
    pub notifies_skipped: u64,
    /// States found by the first poll of a wait (already there).
    pub found_at_once: u64,
    /// States found while spinning.
    pub found_spinning: u64,
    /// States found after blocking on the event (or after the stale deadline's wait).
    pub found_blocked: u64,
    /// Rests (sleeps) the real-time budget asked for, and their total (ns).
    pub budget_rests: u64,
    /// Total time of those rests (ns).
    pub budget_rest_ns: u64,
    /// Gaps longer than [`STALL_NS`] between two clock reads of a spin loop: the thread was
    /// off its CPU (real-time throttling, or the host took the vCPU).
    pub spin_stalls: u64,
    /// The longest such gap (ns).
    pub longest_spin_stall_ns: u64,
}

/// A gap in a spin loop longer than this is a stall (ns): 10 ms, the scale of real-time
/// throttling (the rest of a second beyond `sched_rt_runtime_us`) and of host preemption.
pub const STALL_NS: u64 = 10_000_000;

/// The loop's fixed configuration.
#[derive(Debug)]
pub struct LoopConfig {
    pub trigger: Trigger,
    pub wait: WaitStrategy,
    pub period_ns: u64,
    pub deadline_ns: u64,
    pub spin_ns: u64,
    pub early_ns: u64,
    pub stale_ns: u64,
    pub max_misses: u32,
    pub autostart: bool,
    pub safe: SafeTorque,
    pub kd: JointVector,
    pub tau_limit: JointVector,
    pub rate: Option<JointVector>,
    /// The best certificate's envelope, when one is feasible for the law that runs.
    pub envelope: Option<EnvelopeCheck>,
    /// Deadline misses in a row that the certificate covers (`[controller.design] misses`).
    pub certified_misses: u32,
    pub duration_ns: Option<u64>,
    /// Fault injection: the loop hangs (sleeps) from this many ns after start.
    pub stall_after_ns: Option<u64>,
    /// The busy share the spin waits keep within ([`rmc_rt::budget::RtBudget::busy_fraction`]);
    /// 1: no limit (a dedicated core, or throttling off).
    pub busy_fraction: f64,
    /// Dedicated core: spin waits spin the whole period and never block (needs real-time
    /// throttling off; checked at start).
    pub dedicated_core: bool,
}

impl LoopConfig {
    /// The shortest rest the budget takes (ns): 50 µs, at most a quarter of the period;
    /// shorter ones are deferred and paid together.
    pub fn min_rest_ns(&self) -> u64 {
        if self.period_ns == 0 { 50_000 } else { (self.period_ns / 4).min(50_000) }
    }
}

/// The control thread's state.
pub struct ControlLoop {
    pub cfg: LoopConfig,
    pub law: Box<dyn Controller>,
    pub nominal: Model,
    pub ws: Workspace,
    pub limits: Limits,
    pub n: usize,
    pub state_sub: StateSubscriber,
    pub state_listener: Listener<Ipc>,
    pub cmd_pub: CommandPublisher,
    pub cmd_notifier: Notifier<Ipc>,
    pub shared: Arc<Shared>,
    pub metrics: Box<Metrics>,
    pub full_tx: SyncSender<Box<Metrics>>,
    pub spare_rx: Receiver<Box<Metrics>>,
    /// Per-cycle records to the writer thread (bounded, preallocated; a full ring is counted).
    pub records: Option<SyncSender<CycleRecord>>,
    /// The last 16 cycles, for the fault report.
    pub history: [CycleRecord; 16],
    /// The history at the first fault (seq order oldest first), taken once.
    pub fault_history: Option<Box<[CycleRecord; 16]>>,
    pending_fault_snapshot: bool,
    pub counters: Counters,
    lifecycle: Lifecycle,
    ever_active: bool,
    seq0: u64,
    last_tau: JointVector,
    consecutive: u32,
    last_stamp: u64,
    /// When the last command was stamped, just before it went out (ns; 0 none yet).
    last_sent: u64,
    /// How soon after our last command the plant published the state that followed (ns;
    /// unknown: None): a few µs for a lockstep plant, most of a period for a real-time one.
    reaction: Option<u64>,
    /// Screening of received states (runs, duplicates, replays, hostile fields).
    intake: Intake,
    /// The last seq answered.
    last_seq: Option<u64>,
    /// When the last state was answered (ns), for the stale-state check while only ignored
    /// states arrive.
    last_answered_at: u64,
    last_wake: u64,
    last_swap: u64,
    /// Periodic trigger: the clock's phase against the plant's publications.
    phase: PhaseLock,
    /// The real-time budget's account of this thread's busy time.
    ledger: SpinLedger,
}

impl std::fmt::Debug for ControlLoop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ControlLoop")
            .field("law", &self.law.name())
            .field("lifecycle", &self.lifecycle)
            .field("counters", &self.counters)
            .finish()
    }
}

impl ControlLoop {
    /// Assembles the loop; nothing is allocated after this.
    pub fn new(
        cfg: LoopConfig,
        law: Box<dyn Controller>,
        nominal: Model,
        ports: (StateSubscriber, Listener<Ipc>, CommandPublisher, Notifier<Ipc>),
        shared: Arc<Shared>,
        full_tx: SyncSender<Box<Metrics>>,
        spare_rx: Receiver<Box<Metrics>>,
    ) -> ControlLoop {
        let n = nominal.dof();
        ControlLoop {
            limits: Limits::of(&nominal, 0.05),
            n,
            law,
            nominal,
            ws: Workspace::new(),
            state_sub: ports.0,
            state_listener: ports.1,
            cmd_pub: ports.2,
            cmd_notifier: ports.3,
            shared,
            metrics: Box::default(),
            full_tx,
            spare_rx,
            records: None,
            history: [CycleRecord::default(); 16],
            fault_history: Some(Box::new([CycleRecord::default(); 16])),
            pending_fault_snapshot: false,
            counters: Counters::default(),
            lifecycle: Lifecycle::Inactive,
            ever_active: false,
            seq0: 0,
            last_tau: JointVector::zeros(),
            consecutive: 0,
            last_stamp: 0,
            last_sent: 0,
            reaction: None,
            intake: Intake::new(),
            last_seq: None,
            last_answered_at: 0,
            last_wake: 0,
            last_swap: 0,
            phase: PhaseLock::new(cfg.period_ns, PhaseLock::default_lead_ns(cfg.period_ns)),
            ledger: SpinLedger::new(
                if cfg.dedicated_core { 1.0 } else { cfg.busy_fraction },
                cfg.min_rest_ns(),
                now_ns(),
            ),
            cfg,
        }
    }

    fn enter(&mut self, l: Lifecycle, cause: FaultCause) {
        if l == Lifecycle::Fault && self.lifecycle != Lifecycle::Fault {
            if self.counters.faults == 0 {
                // Snapshot now (covers faults without a further cycle, e.g. stale) and again
                // after this cycle's record (so that the faulting state is the last one).
                self.snapshot_history(self.last_seq);
                self.pending_fault_snapshot = true;
            }
            self.counters.faults += 1;
            self.shared.faults.fetch_add(1, Ordering::Relaxed);
            self.shared.cause.store(cause as u32, Ordering::Relaxed);
        }
        if l == Lifecycle::Inactive {
            self.shared.cause.store(FaultCause::None as u32, Ordering::Relaxed);
        }
        self.lifecycle = l;
        self.shared.lifecycle.store(l as u32, Ordering::Relaxed);
    }

    /// The plant said its run is over ([`state_flags::END_OF_RUN`]): no answer, the law goes
    /// inactive (a fault stays a fault), and autostart is re-armed for the plant's next run.
    fn end_of_run(&mut self) {
        self.counters.plant_runs_ended += 1;
        self.shared.tallies.publish(&self.counters);
        if self.lifecycle == Lifecycle::Active {
            self.enter(Lifecycle::Inactive, FaultCause::None);
        }
        self.ever_active = false;
        self.last_stamp = 0;
        self.last_sent = 0;
        self.reaction = None;
        self.last_answered_at = 0;
    }

    /// A new plant run (a restarted plant process, or a driver that restarted its count): an
    /// active law restarts its trajectory with it; a stale-state fault (the old run's silence)
    /// clears, and autostart engages again. Any other fault stays. The periodic clock locks to
    /// the new run's phase; the event wait forgets the old run's timing.
    fn on_new_run(&mut self, seq: u64) {
        self.counters.new_runs += 1;
        match self.lifecycle {
            Lifecycle::Active => self.seq0 = seq,
            Lifecycle::Fault if self.shared.cause.load(Ordering::Relaxed) == FaultCause::StaleState as u32 => {
                self.counters.recoveries += 1;
                self.enter(Lifecycle::Inactive, FaultCause::None);
                self.ever_active = false;
            }
            _ => {}
        }
        self.phase.reset();
        self.last_stamp = 0;
        self.last_sent = 0;
        self.reaction = None;
    }

    /// Screens a received state ([`Intake`]) and applies what it decided: a new run, the end
    /// of one, or an ignored state counted by kind.
    fn take_in(&mut self, s: &JointState, origin: u128, now: u64) -> Taken {
        match self.intake.screen(s.seq, s.stamp_ns, s.flags, origin, now) {
            Verdict::Answer { new_run, skipped } => {
                if new_run {
                    self.on_new_run(s.seq);
                }
                self.counters.seq_gaps = self.counters.seq_gaps.saturating_add(skipped);
                Taken::Answer
            }
            Verdict::EndOfRun { new_run } => {
                if new_run {
                    self.on_new_run(s.seq);
                }
                self.end_of_run();
                Taken::EndOfRun
            }
            Verdict::UnknownFlags => self.ignored(|c| &mut c.unknown_flags),
            Verdict::FutureStamp => self.ignored(|c| &mut c.future_stamps),
            Verdict::Duplicate => self.ignored(|c| &mut c.duplicates),
            Verdict::Replay => self.ignored(|c| &mut c.replays),
        }
    }

    fn ignored(&mut self, counter: fn(&mut Counters) -> &mut u64) -> Taken {
        *counter(&mut self.counters) += 1;
        self.shared.tallies.publish(&self.counters);
        Taken::Ignored
    }

    /// States keep coming but none is answered (all ignored) for longer than the stale limit:
    /// as stale as silence.
    fn stale_while_ignoring(&mut self, now: u64) {
        if self.lifecycle != Lifecycle::Fault
            && self.last_answered_at > 0
            && now.saturating_sub(self.last_answered_at) > self.cfg.stale_ns
            && !self.shared.stop.load(Ordering::Relaxed)
        {
            self.enter(Lifecycle::Fault, FaultCause::StaleState);
        }
    }

    /// Takes the newest state and its publisher's unique id; counts the ones it overtook.
    #[inline]
    fn newest(&mut self) -> Option<(JointState, u128)> {
        let mut got: Option<(JointState, u128)> = None;
        while let Ok(Some(s)) = self.state_sub.receive() {
            if got.is_some() {
                self.counters.skipped += 1;
            }
            got = Some((*s, s.origin().value()));
        }
        got
    }

    /// Event trigger: the next state, by the configured wait strategy. `None` when none came
    /// before the stale deadline.
    ///
    /// Spin and hybrid first rest what the real-time budget asks for (right after the last
    /// answer, when the next state is furthest away; a hybrid wait sleeps until just before
    /// the expected arrival anyway), then poll until a window past the expected arrival, then
    /// block on the event. A dedicated core polls until the stale deadline and never rests.
    fn wait_state(&mut self) -> Option<(JointState, u128)> {
        let now = now_ns();
        let stop = self.shared.stop.load(Ordering::Relaxed);
        let stale_at = if stop { now + 2 * self.cfg.period_ns } else { now + self.cfg.stale_ns };
        if let Some(s) = self.newest() {
            self.counters.found_at_once += 1;
            return Some(s);
        }
        match self.cfg.wait {
            WaitStrategy::Block => {}
            WaitStrategy::Spin | WaitStrategy::Hybrid => {
                // When the next state is due: a period after the last, or, for a plant that
                // answers our commands (lockstep), its reaction after our last command
                // (`expect.rs`).
                let p = self.cfg.period_ns;
                let expected = expect::next_state_at(now, self.last_stamp, self.last_sent, self.reaction, p);
                // The spin window: up to `spin` past the expected arrival (at most a period),
                // never past the stale deadline (a hostile stamp cannot make this spin forever);
                // a dedicated core spins until the stale deadline.
                let spin_end = if self.cfg.dedicated_core && !stop {
                    stale_at
                } else {
                    now.max(expected.min(stale_at)).saturating_add(self.cfg.spin_ns.min(p))
                };
                let natural = if self.cfg.wait == WaitStrategy::Hybrid {
                    expected.saturating_sub(self.cfg.early_ns).max(now)
                } else {
                    now
                };
                let rest_end = now.saturating_add(self.ledger.rest_before(now, spin_end));
                if rest_end > natural {
                    self.counters.budget_rests += 1;
                    self.counters.budget_rest_ns += rest_end - natural;
                }
                let wake = natural.max(rest_end);
                if wake > now {
                    self.ledger.rest_begins(now);
                    rmc_rt::sleep_until_ns(wake.min(stale_at));
                    self.ledger.rest_ends(now_ns());
                }
                if let Some(s) = self.spin_until(spin_end) {
                    self.counters.found_spinning += 1;
                    return Some(s);
                }
            }
        }
        self.ledger.rest_begins(now_ns());
        let mut got = None;
        while now_ns() < stale_at {
            wait_event_until(&self.state_listener, stale_at.min(now_ns() + 100_000_000));
            if let Some(s) = self.newest() {
                self.counters.found_blocked += 1;
                got = Some(s);
                break;
            }
        }
        self.ledger.rest_ends(now_ns());
        got
    }

    /// Polls for a state until `end` (at least once), counting the gaps of this loop longer
    /// than [`STALL_NS`] (the thread was off its CPU: throttled, or the host's). A dedicated
    /// core's long spin also stops for a stop request.
    #[inline]
    fn spin_until(&mut self, end: u64) -> Option<(JointState, u128)> {
        let mut last = now_ns();
        loop {
            if let Some(s) = self.newest() {
                return Some(s);
            }
            let t = now_ns();
            let gap = t.saturating_sub(last);
            if gap > STALL_NS {
                self.counters.spin_stalls += 1;
                self.counters.longest_spin_stall_ns = self.counters.longest_spin_stall_ns.max(gap);
            }
            last = t;
            if t >= end || (self.cfg.dedicated_core && self.shared.stop.load(Ordering::Relaxed)) {
                return None;
            }
            std::hint::spin_loop();
        }
    }

    fn handle_requests(&mut self, seq: u64) {
        match self.shared.request.swap(request::NONE, Ordering::AcqRel) {
            request::ACTIVATE if self.lifecycle == Lifecycle::Inactive => {
                self.seq0 = seq;
                self.law.reset();
                self.ever_active = true;
                self.enter(Lifecycle::Active, FaultCause::None);
            }
            request::DEACTIVATE if self.lifecycle == Lifecycle::Active => {
                self.enter(Lifecycle::Inactive, FaultCause::None)
            }
            request::RESET if self.lifecycle == Lifecycle::Fault => {
                self.consecutive = 0;
                self.enter(Lifecycle::Inactive, FaultCause::None);
            }
            _ => {}
        }
        if self.cfg.autostart && !self.ever_active && self.lifecycle == Lifecycle::Inactive {
            self.seq0 = seq;
            self.ever_active = true;
            self.enter(Lifecycle::Active, FaultCause::None);
        }
    }

    /// One cycle for state `s` woken at `t_wake`.
    #[inline]
    fn answer(&mut self, s: &JointState, t_wake: u64) {
        let n = self.n;
        self.metrics.record(id::STATE_AGE, t_wake.saturating_sub(s.stamp_ns));
        let valid = s.validate(n).is_ok();
        let (q, qd) = if valid {
            (joint_vector(&s.q[..n]), joint_vector(&s.qd[..n]))
        } else {
            self.counters.invalid += 1;
            (JointVector::zeros(), JointVector::zeros())
        };
        let was_active = self.lifecycle == Lifecycle::Active;
        self.handle_requests(s.seq);
        if !was_active && self.lifecycle == Lifecycle::Active && valid {
            // The law takes over now, from whatever state the plant is in: the envelope starts
            // from the errors actually present, not from the scenario's initial state.
            let d = self.law.desired(0);
            if let Some(env) = self.cfg.envelope.as_mut() {
                env.start(&(q - d.q), &(qd - d.qd));
                // Outside the certificate's level: the envelope claims nothing for this
                // activation. Counted here (no logging on the control thread); the summary
                // reports it.
                if !env.covered() {
                    self.counters.uncovered_starts += 1;
                }
            }
        }
        if !valid {
            self.enter(Lifecycle::Fault, FaultCause::InvalidState);
        } else if let Some(c) = self.limits.check(&q, &qd) {
            self.enter(Lifecycle::Fault, c);
        }
        // The desired state of this cycle, evaluated once, when the envelope check or the
        // recording needs it.
        let mut q_des: Option<JointVector> = None;
        let mut tau = if self.lifecycle == Lifecycle::Active {
            let k = s.seq.saturating_sub(self.seq0);
            let t = self.law.torque(k, &q, &qd);
            if self.cfg.envelope.is_some() || self.records.is_some() {
                q_des = Some(self.law.desired(k).q);
            }
            if let (Some(check), Some(d)) = (&self.cfg.envelope, &q_des) {
                let e = (0..n).map(|i| (q[i] - d[i]).powi(2)).sum::<f64>().sqrt();
                let t = k as f64 * self.cfg.period_ns as f64 * 1e-9;
                self.shared.e_norm.store(e.to_bits(), Ordering::Relaxed);
                // An uncovered start has no envelope (NaN, as before any activation).
                let bound = if check.covered() { check.bound(t) } else { f64::NAN };
                self.shared.envelope.store(bound.to_bits(), Ordering::Relaxed);
                if check.covered() {
                    self.counters.envelope_checks += 1;
                }
                // A measured error that is not a number is outside the envelope too; an
                // uncovered start never faults on it.
                if check.exceeded(e, t) {
                    self.enter(Lifecycle::Fault, FaultCause::EnvelopeExceeded);
                }
            }
            if t.as_slice()[..n].iter().any(|x| !x.is_finite()) {
                self.enter(Lifecycle::Fault, FaultCause::NonFiniteTorque);
            }
            t
        } else {
            JointVector::zeros()
        };
        if self.lifecycle != Lifecycle::Active {
            tau = safe_torque(self.cfg.safe, &self.nominal, &mut self.ws, &self.cfg.kd, &q, &qd);
            // Last resort: a safe torque of absurd states that overflowed is no torque.
            if tau.as_slice()[..n].iter().any(|x| !x.is_finite()) {
                tau = JointVector::zeros();
            }
        } else {
            self.counters.active_cycles += 1;
        }
        let dt = self.cfg.period_ns as f64 * 1e-9;
        let shaped = shape(&mut tau, &self.last_tau, &self.cfg.tau_limit, self.cfg.rate.as_ref(), dt, n);
        if shaped {
            self.counters.shaped += 1;
        }
        self.last_tau = tau;
        let status = match self.lifecycle {
            Lifecycle::Active => command_status::ACTIVE,
            Lifecycle::Inactive => command_status::SAFE,
            Lifecycle::Fault => command_status::SAFE | command_status::FAULT,
        } | if shaped { command_status::SATURATED } else { 0 };
        let mut cmd = TorqueCommand {
            seq: s.seq,
            state_stamp_ns: s.stamp_ns,
            stamp_ns: 0,
            joint_count: n as u32,
            status,
            tau: [0.0; MAX_JOINTS],
        };
        cmd.tau[..n].copy_from_slice(&tau.as_slice()[..n]);
        let t_c = now_ns();
        cmd.stamp_ns = t_c;
        let _ = self.cmd_pub.send_copy(cmd);
        let t_s = now_ns();
        // A plant that polls for its answer needs no event: leave out the notification (a
        // syscall, and the interrupt that wakes a plant blocked on it).
        let t_p = if s.flags & state_flags::ANSWER_POLLED != 0 {
            self.counters.notifies_skipped += 1;
            t_s
        } else {
            let _ = self.cmd_notifier.notify();
            let t = now_ns();
            self.metrics.record(id::NOTIFY, t - t_s);
            t
        };
        self.metrics.record(id::COMPUTE, t_c - t_wake);
        self.metrics.record(id::SEND, t_s - t_c);
        self.metrics.record(id::PUBLISH, t_p - t_c);
        let response = t_p.saturating_sub(s.stamp_ns);
        self.metrics.record(id::RESPONSE, response);
        let mut rec = CycleRecord {
            seq: s.seq,
            stamp_ns: s.stamp_ns,
            state: self.lifecycle as u32,
            q: s.q,
            qd: s.qd,
            q_des: [f64::NAN; MAX_JOINTS],
            tau: cmd.tau,
            timing_ns: [t_wake.saturating_sub(s.stamp_ns), t_c - t_wake, t_p - t_c, response],
        };
        if let Some(d) = &q_des {
            rec.q_des[..n].copy_from_slice(&d.as_slice()[..n]);
        }
        self.history[(s.seq % 16) as usize] = rec;
        if self.pending_fault_snapshot {
            self.snapshot_history(Some(s.seq));
            self.pending_fault_snapshot = false;
        }
        if let Some(tx) = &self.records
            && tx.try_send(rec).is_err()
        {
            self.counters.records_dropped += 1;
        }
        if response > self.cfg.deadline_ns {
            self.counters.misses += 1;
            self.shared.misses.fetch_add(1, Ordering::Relaxed);
            self.consecutive += 1;
            // More misses in a row than the certificate covers, with the law on: this cycle
            // is outside the certificate's claim (counted; the envelope check goes on).
            if self.consecutive > self.cfg.certified_misses && self.lifecycle == Lifecycle::Active {
                self.counters.uncertified += 1;
            }
            if self.consecutive >= self.cfg.max_misses && self.lifecycle == Lifecycle::Active {
                self.enter(Lifecycle::Fault, FaultCause::DeadlineMisses);
            }
        } else {
            self.consecutive = 0;
        }
        self.counters.cycles += 1;
        self.reaction = expect::reaction(s.stamp_ns, self.last_sent);
        self.last_sent = t_c;
        self.last_answered_at = t_p;
        self.last_stamp = s.stamp_ns;
        self.last_seq = Some(s.seq);
        self.shared.cycles.store(self.counters.cycles, Ordering::Relaxed);
        self.shared.tallies.publish(&self.counters);
        self.shared.last_seq.store(s.seq, Ordering::Relaxed);
        self.shared.heartbeat.fetch_add(1, Ordering::Release);
        self.metrics.record(id::BOOKKEEPING, now_ns().saturating_sub(t_p));
        if t_p > self.last_swap + 1_000_000_000 {
            self.swap_metrics(t_p);
        }
    }

    /// Hands the full histograms over and takes the spare set, if the writer gave it back.
    fn swap_metrics(&mut self, now: u64) {
        if let Ok(spare) = self.spare_rx.try_recv() {
            let full = std::mem::replace(&mut self.metrics, spare);
            if let Err(e) = self.full_tx.try_send(full) {
                // The writer is gone or busy: keep recording into the set we had.
                let back = match e {
                    std::sync::mpsc::TrySendError::Full(m) | std::sync::mpsc::TrySendError::Disconnected(m) => m,
                };
                let spare = std::mem::replace(&mut self.metrics, back);
                drop(spare);
            }
        }
        self.last_swap = now;
    }

    /// Copies the last 16 cycles, oldest first, into the preallocated fault report.
    fn snapshot_history(&mut self, newest: Option<u64>) {
        let next = newest.map_or(0, |q| q + 1);
        if let Some(h) = self.fault_history.as_mut() {
            for (i, slot) in h.iter_mut().enumerate() {
                *slot = self.history[((next + i as u64) % 16) as usize];
            }
        }
    }

    /// Warms the caches and the law before the first real cycle.
    pub fn warm_up(&mut self) {
        let z = JointVector::zeros();
        for k in 0..200 {
            std::hint::black_box(self.law.torque(k, &z, &z));
            std::hint::black_box(self.law.desired(k));
        }
        self.law.reset();
    }

    /// Runs until stopped (or `duration`); returns the counters.
    pub fn run(&mut self) -> Counters {
        let (min0, maj0) = rmc_rt::thread_page_faults();
        let alloc0 = rmc_rt::alloc::thread_allocations();
        let mut steady_mark: Option<(u64, u64)> = None;
        let start = now_ns();
        self.last_swap = start;
        let mut had_state = false;
        let p = self.cfg.period_ns;
        let mut next_wake = start + p;
        if self.cfg.trigger == Trigger::Periodic {
            // Phase: wake a lead after the plant publishes (same CLOCK_MONOTONIC, same period;
            // `phase.rs`), locked from the first state on; without a plant the clock just runs.
            let until = start + 100 * self.cfg.period_ns.max(1_000_000);
            while now_ns() < until && !self.shared.stop.load(Ordering::Relaxed) {
                wait_event_until(&self.state_listener, (now_ns() + 10_000_000).min(until));
                if let Some((s, origin)) = self.newest() {
                    let woke = now_ns();
                    if self.take_in(&s, origin, woke) != Taken::Answer {
                        continue;
                    }
                    had_state = true;
                    self.phase.observe(s.seq, s.stamp_ns);
                    self.answer(&s, woke);
                    // Within half a period of `now + p`, so in the future.
                    next_wake = self.phase.align(now_ns() + p);
                    break;
                }
            }
        }
        let mut stop_by: Option<u64> = None;
        loop {
            // SIGTERM/SIGINT: go to the safe torque and keep answering for a few periods, so
            // that the robot's last commands are safe ones, then leave.
            if self.shared.stop.load(Ordering::Relaxed) {
                let now = now_ns();
                match stop_by {
                    None => {
                        if self.lifecycle == Lifecycle::Active {
                            self.enter(Lifecycle::Inactive, FaultCause::None);
                        }
                        self.cfg.autostart = false;
                        stop_by = Some(now + (5 * self.cfg.period_ns).max(5_000_000));
                    }
                    Some(t) if now >= t => break,
                    Some(_) => {}
                }
            }
            self.shared.alive.fetch_add(1, Ordering::Release);
            if steady_mark.is_none() && self.counters.cycles >= 100 {
                steady_mark = Some((rmc_rt::alloc::thread_allocations(), self.counters.cycles));
            }
            if let Some(st) = self.cfg.stall_after_ns
                && now_ns() > start + st
            {
                // Injected hang: no cycles, no heartbeat, until stopped.
                while !self.shared.stop.load(Ordering::Relaxed) {
                    std::thread::sleep(std::time::Duration::from_millis(10));
                }
                break;
            }
            if let Some(d) = self.cfg.duration_ns
                && now_ns() > start + d
            {
                break;
            }
            match self.cfg.trigger {
                Trigger::Event => match self.wait_state() {
                    Some((s, origin)) => {
                        let t_wake = now_ns();
                        match self.take_in(&s, origin, t_wake) {
                            Taken::Answer => {
                                had_state = true;
                                self.answer(&s, t_wake);
                            }
                            Taken::EndOfRun => had_state = false,
                            Taken::Ignored => self.stale_while_ignoring(t_wake),
                        }
                    }
                    None => {
                        if had_state && self.lifecycle != Lifecycle::Fault && !self.shared.stop.load(Ordering::Relaxed)
                        {
                            self.enter(Lifecycle::Fault, FaultCause::StaleState);
                        }
                    }
                },
                Trigger::Periodic => {
                    let t_k = next_wake;
                    let now = now_ns();
                    self.ledger.rest_begins(now);
                    match self.cfg.wait {
                        WaitStrategy::Block => rmc_rt::sleep_until_ns(t_k),
                        WaitStrategy::Spin | WaitStrategy::Hybrid => {
                            let early = if self.cfg.dedicated_core {
                                u64::MAX
                            } else if self.cfg.wait == WaitStrategy::Hybrid {
                                self.cfg.early_ns
                            } else {
                                self.cfg.spin_ns
                            };
                            // The budget's rest first (a spin window of most of the period
                            // would otherwise be throttled); it may make this wake-up late.
                            let natural = t_k.saturating_sub(early);
                            let rest_end = now.saturating_add(self.ledger.rest_before(now, t_k));
                            if rest_end > natural.max(now) {
                                self.counters.budget_rests += 1;
                                self.counters.budget_rest_ns += rest_end - natural.max(now);
                            }
                            rmc_rt::sleep_until_ns(natural.max(rest_end));
                            self.ledger.rest_ends(now_ns());
                            while now_ns() < t_k {
                                std::hint::spin_loop();
                            }
                        }
                    }
                    self.ledger.rest_ends(now_ns());
                    let woke = now_ns();
                    self.metrics.record(id::WAKE_LATENESS, woke.saturating_sub(t_k));
                    // Woken a whole period late or more (a host stall): skip the lost periods
                    // instead of running them back to back, late, and count them.
                    let mut nominal = t_k + p;
                    if woke >= t_k + p {
                        let lost = (woke - t_k) / p;
                        nominal += lost * p;
                        self.counters.periods_skipped += lost;
                    }
                    if self.last_wake > 0 {
                        let p = woke - self.last_wake;
                        self.metrics.record(id::PERIOD_JITTER, p.abs_diff(self.cfg.period_ns));
                    }
                    self.last_wake = woke;
                    let mut got = self.newest();
                    if got.is_none() && had_state {
                        // The plant's state is late against our clock (its own wake-ups jitter):
                        // wait for it up to half a period. The phase stays where the lock has
                        // it; following late states would drift the clock past the deadline.
                        self.counters.waited_for_state += 1;
                        let until = t_k + p / 2;
                        self.ledger.rest_begins(now_ns());
                        while got.is_none() && now_ns() < until {
                            wait_event_until(&self.state_listener, until);
                            got = self.newest();
                        }
                        self.ledger.rest_ends(now_ns());
                    }
                    let taken = got.map(|(s, origin)| (s, self.take_in(&s, origin, now_ns())));
                    if let Some((s, Taken::Answer)) = &taken {
                        self.phase.observe(s.seq, s.stamp_ns);
                    }
                    // The next wake-up: a period on, at the phase the lock has found (within half
                    // a period of `nominal`, so after this one).
                    next_wake = self.phase.align(nominal);
                    match taken {
                        Some((s, Taken::Answer)) => {
                            had_state = true;
                            self.answer(&s, woke);
                        }
                        Some((_, Taken::EndOfRun)) => had_state = false,
                        _ => {
                            if had_state
                                && self.lifecycle != Lifecycle::Fault
                                && woke.saturating_sub(self.last_stamp) > self.cfg.stale_ns
                            {
                                self.enter(Lifecycle::Fault, FaultCause::StaleState);
                            }
                        }
                    }
                }
            }
        }
        let alloc1 = rmc_rt::alloc::thread_allocations();
        self.counters.allocations = alloc1 - alloc0;
        if let Some((a, c)) = steady_mark {
            self.counters.steady_allocations = alloc1 - a;
            self.counters.steady_cycles = self.counters.cycles - c;
        }
        let (min1, maj1) = rmc_rt::thread_page_faults();
        self.counters.minor_faults = min1 - min0;
        self.counters.major_faults = maj1 - maj0;
        self.counters
    }

    /// The current (unsent) metrics.
    pub fn take_metrics(&mut self) -> Box<Metrics> {
        std::mem::take(&mut self.metrics)
    }
}
