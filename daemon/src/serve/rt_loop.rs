//! The control thread: wait for (or clock) a state, compute, shape, publish, measure.
//!
//! **Real-time rules** (DESIGN.md): every buffer exists before the first cycle
//! ([`ControlLoop::new`]); a cycle makes no heap allocation, takes no lock shared with other
//! threads, logs nothing, does no syscall but the wait and iceoryx2's send/receive/notify, and
//! never panics on input. Metrics leave through a bounded channel swap, records through a
//! bounded ring, counters through relaxed atomics ([`Shared`]); requests arrive through an
//! atomic mailbox ([`Request`]).
//!
//! **One cycle** ([`ControlLoop::run`], then its `answer`), in this order:
//!
//! | phase | function | what |
//! |---|---|---|
//! | 0 wait | `wait_state` / `wait_period` | the next state (event), or the clock's tick and the newest state (periodic) |
//! | 1 screen | `take_in`, `screen_values` | seq, stamp, flags ([`Intake`]: new run, end of run, duplicates, replays); joint count and finiteness |
//! | 2 lifecycle | `update_lifecycle` | requests, autostart, envelope start, joint limits → [`Lifecycle`] |
//! | 3 torque | `compute_torque` | the law and the envelope check while active, else the safe torque |
//! | 4 shape | `shape_and_limit` | torque limit and rate limit |
//! | 5 publish | `publish` | iceoryx2 send, then the notification (left out when the plant polls) |
//! | 6 account | `account` | metrics, history and record ring, deadline misses, status atomics, heartbeat |
//!
//! The spin waits stay inside the kernel's real-time budget ([`rmc_rt::budget`]): before a spin the
//! thread rests (sleeps) what its [`SpinLedger`] says it owes, so that it is never throttled in
//! the middle of a period; with a dedicated core (throttling off) it spins all the time. The
//! command's notification is left out when the plant says it polls for the answer
//! ([`state_flags::ANSWER_POLLED`]).
use super::envelope::EnvelopeCheck;
use super::expect;
use super::intake::{Intake, Verdict};
use super::metrics::{Metric, Metrics};
use super::phase::PhaseLock;
use super::safety::{FaultCause, Lifecycle, Limits, safe_torque, shape};
pub use crate::record::CycleRecord;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use rmc_config::{SafeTorque, Trigger, WaitStrategy};
use rmc_control::Controller;
use rmc_dynamics::{JointVector, Model, Workspace, joint_vector};
use rmc_ipc_types::ports::{CommandPublisher, Ipc, PortError, RobotServices, StateSubscriber, wait_event_until};
use rmc_ipc_types::{JointState, MAX_JOINTS, TorqueCommand, command_status, state_flags};
use rmc_rt::budget::SpinLedger;
use rmc_rt::now_ns;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender};

/// A request from another thread (`rmcd ctl`, signals), one at a time, through the
/// [`Shared::request`] mailbox (as its `u32`; the wire's `ControlRequest::command`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Request {
    /// Nothing pending.
    None = 0,
    /// Start the law (from inactive).
    Activate = 1,
    /// Back to the safe torque (from active).
    Deactivate = 2,
    /// Leave fault (to inactive).
    Reset = 3,
}

impl Request {
    /// From its number; an unknown number is no request.
    pub fn from_u32(v: u32) -> Request {
        match v {
            1 => Request::Activate,
            2 => Request::Deactivate,
            3 => Request::Reset,
            _ => Request::None,
        }
    }
    /// Its number (the mailbox's and the wire's).
    pub fn as_u32(self) -> u32 {
        self as u32
    }
}

/// How many cycles the fault report keeps (the last ones before the first fault).
pub const HISTORY: usize = 16;

/// The last [`HISTORY`] cycles.
pub type History = [CycleRecord; HISTORY];

/// The control thread's iceoryx2 ports: states in (with their event), commands out (with
/// theirs).
pub struct Ports {
    /// `rmc/<robot>/state` samples.
    pub state_sub: StateSubscriber,
    /// The state's event: a new state was published.
    pub state_listener: Listener<Ipc>,
    /// `rmc/<robot>/command`, the one publisher.
    pub cmd_pub: CommandPublisher,
    /// The command's event.
    pub cmd_notifier: Notifier<Ipc>,
}

impl std::fmt::Debug for Ports {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ports").finish_non_exhaustive()
    }
}

impl Ports {
    /// The state subscriber and listener and the command notifier of `services`, around the
    /// command publisher already taken (its error says whether another controller drives).
    pub fn open(services: &RobotServices, cmd_pub: CommandPublisher) -> Result<Ports, PortError> {
        Ok(Ports {
            state_sub: services.state_subscriber()?,
            state_listener: services.state_listener()?,
            cmd_pub,
            cmd_notifier: services.command_notifier()?,
        })
    }
}

/// A state's measured values as the cycle uses them (phase 1).
struct Measured {
    /// Positions (zeros when invalid).
    q: JointVector,
    /// Velocities (zeros when invalid).
    qd: JointVector,
    /// The joint count matched and every value was finite.
    valid: bool,
}

/// What phase 5 sent, and when (ns, CLOCK_MONOTONIC).
struct Sent {
    /// The torque as sent (zero beyond the joints).
    tau: [f64; MAX_JOINTS],
    /// The command stamped, just before the send.
    stamped: u64,
    /// iceoryx2's send returned.
    sent: u64,
    /// Sent and notified (`sent` when the plant polls).
    published: u64,
    /// The event was notified.
    notified: bool,
}

/// The run's pacing between cycles.
struct Pace {
    /// When the run started (ns).
    start: u64,
    /// Periodic trigger: the next wake-up (ns).
    next_wake: u64,
    /// A state was answered in this plant run (silence after it is stale).
    had_state: bool,
    /// After a stop request: leave at this time (ns).
    stop_by: Option<u64>,
}

/// The control thread's allocation and page-fault counts at the start of the run.
struct RunMarks {
    minor: u64,
    major: u64,
    allocations: u64,
}

impl RunMarks {
    fn take() -> RunMarks {
        let (minor, major) = rmc_rt::thread_page_faults();
        RunMarks { minor, major, allocations: rmc_rt::alloc::thread_allocations() }
    }
    /// Writes what the run added (allocations in all and from `steady` = (allocations,
    /// cycles) at the 100th cycle on; page faults) into `c`.
    fn settle(&self, c: &mut Counters, steady: Option<(u64, u64)>) {
        let alloc1 = rmc_rt::alloc::thread_allocations();
        c.allocations = alloc1 - self.allocations;
        if let Some((a, cycles)) = steady {
            c.steady_allocations = alloc1 - a;
            c.steady_cycles = c.cycles - cycles;
        }
        let (min1, maj1) = rmc_rt::thread_page_faults();
        c.minor_faults = min1 - self.minor;
        c.major_faults = maj1 - self.major;
    }
}

/// Whether the first `n` entries of `v` are all finite.
#[inline]
fn all_finite(v: &JointVector, n: usize) -> bool {
    v.as_slice()[..n].iter().all(|x| x.is_finite())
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
    /// A pending [`Request`], as its `u32` ([`Shared::post`]).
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

impl Shared {
    /// Leaves `r` in the mailbox (a later request replaces one not yet taken).
    pub fn post(&self, r: Request) {
        self.request.store(r.as_u32(), Ordering::Release);
    }
    /// The current [`Lifecycle`].
    pub fn lifecycle(&self) -> Lifecycle {
        Lifecycle::from_u32(self.lifecycle.load(Ordering::Relaxed))
    }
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
    /// Warm runs of the law's answer path before an expected state ([`LoopConfig::warm_ns`]).
    pub warm_ups: u64,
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
    /// How long before an expected state the law's answer path is warmed (ns; 0: never).
    pub warm_ns: u64,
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
    /// The shortest rest the budget takes (ns): [`rmc_rt::budget::min_rest_ns`] of the period
    /// (200 µs, at most a quarter of it); shorter ones are deferred and paid together.
    pub fn min_rest_ns(&self) -> u64 {
        rmc_rt::budget::min_rest_ns(self.period_ns)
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
    pub ports: Ports,
    pub shared: Arc<Shared>,
    pub metrics: Box<Metrics>,
    pub full_tx: SyncSender<Box<Metrics>>,
    pub spare_rx: Receiver<Box<Metrics>>,
    /// Per-cycle records to the writer thread (bounded, preallocated; a full ring is counted).
    pub records: Option<SyncSender<CycleRecord>>,
    /// The last [`HISTORY`] cycles, for the fault report (slot `seq mod HISTORY`).
    pub history: History,
    /// The history at the first fault (seq order oldest first), taken once.
    pub fault_history: Option<Box<History>>,
    pending_fault_snapshot: bool,
    pub counters: Counters,
    lifecycle: Lifecycle,
    ever_active: bool,
    seq0: u64,
    last_tau: JointVector,
    /// The last valid measured state, for [`Self::warm_before`].
    last_q: JointVector,
    last_qd: JointVector,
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
    /// The plant's publication phase: the periodic trigger's clock locks to it, the event
    /// trigger's spin and hybrid waits expect the next state by it.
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
        ports: Ports,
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
            ports,
            shared,
            metrics: Box::default(),
            full_tx,
            spare_rx,
            records: None,
            history: [CycleRecord::default(); HISTORY],
            fault_history: Some(Box::new([CycleRecord::default(); HISTORY])),
            pending_fault_snapshot: false,
            counters: Counters::default(),
            lifecycle: Lifecycle::Inactive,
            ever_active: false,
            seq0: 0,
            last_tau: JointVector::zeros(),
            last_q: JointVector::zeros(),
            last_qd: JointVector::zeros(),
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

    /// Enters lifecycle `l` (published to [`Shared`]). Entering fault counts it, records
    /// `cause` and, at the first fault, snapshots the history; inactive clears the cause.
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
        while let Ok(Some(s)) = self.ports.state_sub.receive() {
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
                let periodic = self.phase.next_after(self.last_stamp);
                let expected = expect::next_state_at(now, self.last_stamp, self.last_sent, self.reaction, p, periodic);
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
                if let Some(s) = self.warm_before(expected, spin_end) {
                    self.counters.found_spinning += 1;
                    return Some(s);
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
            wait_event_until(&self.ports.state_listener, stale_at.min(now_ns() + 100_000_000));
            if let Some(s) = self.newest() {
                self.counters.found_blocked += 1;
                got = Some(s);
                break;
            }
        }
        self.ledger.rest_ends(now_ns());
        got
    }

    /// While active, with the state due at `expected` more than [`LoopConfig::warm_ns`] from
    /// now: spins until `warm_ns` before it (returning a state that comes earlier), then runs
    /// the law's answer path for the next sample on the last measured state and keeps nothing
    /// ([`Controller::warm`]), so that the answer finds its code and data in the caches after
    /// the idle part of the period. Lockstep (the state follows the command at once) never
    /// has the lead.
    fn warm_before(&mut self, expected: u64, spin_end: u64) -> Option<(JointState, u128)> {
        let warm_at = expected.saturating_sub(self.cfg.warm_ns).min(spin_end);
        if self.cfg.warm_ns == 0 || self.lifecycle != Lifecycle::Active || warm_at <= now_ns() {
            return None;
        }
        if let Some(s) = self.spin_until(warm_at) {
            return Some(s);
        }
        self.warm_law();
        None
    }

    /// The law's answer path for the next sample on the last measured state, nothing kept
    /// ([`Controller::warm`]), counted.
    fn warm_law(&mut self) {
        let k = self.last_seq.map_or(0, |s| (s + 1).saturating_sub(self.seq0));
        self.law.warm(k, &self.last_q, &self.last_qd);
        self.counters.warm_ups += 1;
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

    /// Applies the pending [`Request`] (if it fits the lifecycle: activate from inactive,
    /// deactivate from active, reset from fault), then autostart: the first time the daemon
    /// is inactive with `autostart`, the law starts. An activation starts the trajectory at
    /// sample `seq`.
    fn handle_requests(&mut self, seq: u64) {
        match Request::from_u32(self.shared.request.swap(Request::None.as_u32(), Ordering::AcqRel)) {
            Request::Activate if self.lifecycle == Lifecycle::Inactive => {
                self.seq0 = seq;
                self.law.reset();
                self.ever_active = true;
                self.enter(Lifecycle::Active, FaultCause::None);
            }
            Request::Deactivate if self.lifecycle == Lifecycle::Active => {
                self.enter(Lifecycle::Inactive, FaultCause::None)
            }
            Request::Reset if self.lifecycle == Lifecycle::Fault => {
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

    /// One cycle for state `s` woken at `t_wake`, phase by phase (the module doc's order).
    #[inline]
    fn answer(&mut self, s: &JointState, t_wake: u64) {
        self.metrics.record(Metric::StateAge, t_wake.saturating_sub(s.stamp_ns));
        let m = self.screen_values(s);
        if m.valid {
            (self.last_q, self.last_qd) = (m.q, m.qd);
        }
        self.update_lifecycle(s.seq, &m);
        let (tau, q_des) = self.compute_torque(s.seq, &m);
        let (tau, shaped) = self.shape_and_limit(tau);
        let sent = self.publish(s, &tau, shaped);
        self.account(s, &sent, q_des.as_ref(), t_wake);
    }

    /// Phase 1b, the values (the seq, stamp and flags were screened by [`Self::take_in`]): the
    /// joint count and finiteness ([`JointState::validate`]). An invalid state reads as zeros
    /// and is counted.
    #[inline]
    fn screen_values(&mut self, s: &JointState) -> Measured {
        let n = self.n;
        if s.validate(n).is_ok() {
            Measured { q: joint_vector(&s.q[..n]), qd: joint_vector(&s.qd[..n]), valid: true }
        } else {
            self.counters.invalid += 1;
            Measured { q: JointVector::zeros(), qd: JointVector::zeros(), valid: false }
        }
    }

    /// Phase 2, the lifecycle: requests and autostart ([`Self::handle_requests`]); a new
    /// activation starts the envelope from the errors present; an invalid state or a joint
    /// beyond its limits faults.
    #[inline]
    fn update_lifecycle(&mut self, seq: u64, m: &Measured) {
        let was_active = self.lifecycle == Lifecycle::Active;
        self.handle_requests(seq);
        if !was_active && self.lifecycle == Lifecycle::Active && m.valid {
            self.start_envelope(m);
        }
        if !m.valid {
            self.enter(Lifecycle::Fault, FaultCause::InvalidState);
        } else if let Some(c) = self.limits.check(&m.q, &m.qd) {
            self.enter(Lifecycle::Fault, c);
        }
    }

    /// The law takes over now, from whatever state the plant is in: the envelope starts from
    /// the errors actually present `(q − q_d(0), q̇ − q̇_d(0))`, not from the scenario's
    /// initial state.
    fn start_envelope(&mut self, m: &Measured) {
        let d = self.law.desired(0);
        if let Some(env) = self.cfg.envelope.as_mut() {
            env.start(&(m.q - d.q), &(m.qd - d.qd));
            // Outside the certificate's level: the envelope claims nothing for this
            // activation. Counted here (no logging on the control thread); the summary
            // reports it.
            if !env.covered() {
                self.counters.uncovered_starts += 1;
            }
        }
    }

    /// Phase 3, the torque: the law's at sample `k = seq − seq0` while active (with the
    /// envelope check; a non-finite torque faults), else — or once this cycle faulted — the
    /// safe torque (zero where even that is not finite). Returns the torque and, when the
    /// envelope or the recording needs it, the desired position `q_d(k)`.
    #[inline]
    fn compute_torque(&mut self, seq: u64, m: &Measured) -> (JointVector, Option<JointVector>) {
        let mut q_des = None;
        let mut tau = JointVector::zeros();
        if self.lifecycle == Lifecycle::Active {
            let k = seq.saturating_sub(self.seq0);
            tau = self.law.torque(k, &m.q, &m.qd);
            if self.cfg.envelope.is_some() || self.records.is_some() {
                q_des = Some(self.law.desired(k).q);
            }
            if let Some(d) = &q_des {
                self.check_envelope(k, &m.q, d);
            }
            if !all_finite(&tau, self.n) {
                self.enter(Lifecycle::Fault, FaultCause::NonFiniteTorque);
            }
        }
        if self.lifecycle != Lifecycle::Active {
            tau = safe_torque(self.cfg.safe, &self.nominal, &mut self.ws, &self.cfg.kd, &m.q, &m.qd);
            // Last resort: a safe torque of absurd states that overflowed is no torque.
            if !all_finite(&tau, self.n) {
                tau = JointVector::zeros();
            }
        } else {
            self.counters.active_cycles += 1;
        }
        (tau, q_des)
    }

    /// The envelope check at sample `k` (time `t = kP`): publishes `‖e‖ = ‖q − q_d‖` and the
    /// bound (NaN for an uncovered start), counts the check, and faults when `‖e‖` is above
    /// the envelope (or not a number). No envelope: nothing.
    #[inline]
    fn check_envelope(&mut self, k: u64, q: &JointVector, q_d: &JointVector) {
        let Some(check) = &self.cfg.envelope else { return };
        let n = self.n;
        let e = rmc_control::laws::error_norm(&q.as_slice()[..n], &q_d.as_slice()[..n]);
        let t = k as f64 * self.cfg.period_ns as f64 * 1e-9;
        self.shared.e_norm.store(e.to_bits(), Ordering::Relaxed);
        // An uncovered start has no envelope (NaN, as before any activation).
        let bound = if check.covered() { check.bound(t) } else { f64::NAN };
        self.shared.envelope.store(bound.to_bits(), Ordering::Relaxed);
        if check.covered() {
            self.counters.envelope_checks += 1;
        }
        // A measured error that is not a number is outside the envelope too; an uncovered
        // start never faults on it.
        if check.exceeded_with(e, bound) {
            self.enter(Lifecycle::Fault, FaultCause::EnvelopeExceeded);
        }
    }

    /// Phase 4, shape and limit ([`shape`]): saturation at the torque limit and the rate limit
    /// against the last torque over one period. Returns the torque sent and whether it was cut.
    #[inline]
    fn shape_and_limit(&mut self, mut tau: JointVector) -> (JointVector, bool) {
        let dt = self.cfg.period_ns as f64 * 1e-9;
        let shaped = shape(&mut tau, &self.last_tau, &self.cfg.tau_limit, self.cfg.rate.as_ref(), dt, self.n);
        if shaped {
            self.counters.shaped += 1;
        }
        self.last_tau = tau;
        (tau, shaped)
    }

    /// Phase 5, publish: the command answering `s` (its seq and stamp, the lifecycle's status
    /// bits), stamped just before iceoryx2's send; then the event's notification, left out
    /// for a plant that polls ([`state_flags::ANSWER_POLLED`]).
    #[inline]
    fn publish(&mut self, s: &JointState, tau: &JointVector, shaped: bool) -> Sent {
        let n = self.n;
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
        let stamped = now_ns();
        cmd.stamp_ns = stamped;
        let _ = self.ports.cmd_pub.send_copy(cmd);
        let sent = now_ns();
        // A plant that polls for its answer needs no event: leave out the notification (a
        // syscall, and the interrupt that wakes a plant blocked on it).
        let polled = s.flags & state_flags::ANSWER_POLLED != 0;
        let published = if polled {
            self.counters.notifies_skipped += 1;
            sent
        } else {
            let _ = self.ports.cmd_notifier.notify();
            now_ns()
        };
        Sent { tau: cmd.tau, stamped, sent, published, notified: !polled }
    }

    /// Phase 6, account: the timing metrics, the record (history and ring), the deadline,
    /// the atomics others read (status, heartbeat), and the metrics hand-over once a second.
    #[inline]
    fn account(&mut self, s: &JointState, out: &Sent, q_des: Option<&JointVector>, t_wake: u64) {
        let response = out.published.saturating_sub(s.stamp_ns);
        if out.notified {
            self.metrics.record(Metric::Notify, out.published - out.sent);
        }
        self.metrics.record(Metric::Compute, out.stamped - t_wake);
        self.metrics.record(Metric::Send, out.sent - out.stamped);
        self.metrics.record(Metric::Publish, out.published - out.stamped);
        self.metrics.record(Metric::Response, response);
        let timing_ns =
            [t_wake.saturating_sub(s.stamp_ns), out.stamped - t_wake, out.published - out.stamped, response];
        self.keep_record(s, out, q_des, timing_ns);
        self.count_deadline(response);
        self.counters.cycles += 1;
        self.reaction = expect::reaction(s.stamp_ns, self.last_sent);
        self.last_sent = out.stamped;
        self.last_answered_at = out.published;
        self.last_stamp = s.stamp_ns;
        self.last_seq = Some(s.seq);
        self.shared.cycles.store(self.counters.cycles, Ordering::Relaxed);
        self.shared.tallies.publish(&self.counters);
        self.shared.last_seq.store(s.seq, Ordering::Relaxed);
        self.shared.heartbeat.fetch_add(1, Ordering::Release);
        self.metrics.record(Metric::Bookkeeping, now_ns().saturating_sub(out.published));
        if out.published > self.last_swap + 1_000_000_000 {
            self.swap_metrics(out.published);
        }
    }

    /// The cycle's record: into the history (slot `seq mod HISTORY`; the fault report's
    /// snapshot when a fault is pending) and onto the writer's ring (a full ring is counted).
    #[inline]
    fn keep_record(&mut self, s: &JointState, out: &Sent, q_des: Option<&JointVector>, timing_ns: [u64; 4]) {
        let n = self.n;
        let mut rec = CycleRecord {
            seq: s.seq,
            stamp_ns: s.stamp_ns,
            state: self.lifecycle as u32,
            q: s.q,
            qd: s.qd,
            q_des: [f64::NAN; MAX_JOINTS],
            tau: out.tau,
            timing_ns,
        };
        if let Some(d) = q_des {
            rec.q_des[..n].copy_from_slice(&d.as_slice()[..n]);
        }
        self.history[(s.seq % HISTORY as u64) as usize] = rec;
        if self.pending_fault_snapshot {
            self.snapshot_history(Some(s.seq));
            self.pending_fault_snapshot = false;
        }
        if let Some(tx) = &self.records
            && tx.try_send(rec).is_err()
        {
            self.counters.records_dropped += 1;
        }
    }

    /// The deadline: a response above it is a miss; with the law on, more misses in a row than
    /// the certificate covers are uncertified cycles, and `max_misses` in a row fault.
    #[inline]
    fn count_deadline(&mut self, response: u64) {
        if response <= self.cfg.deadline_ns {
            self.consecutive = 0;
            return;
        }
        self.counters.misses += 1;
        self.shared.misses.fetch_add(1, Ordering::Relaxed);
        self.consecutive += 1;
        // More misses in a row than the certificate covers, with the law on: this cycle is
        // outside the certificate's claim (counted; the envelope check goes on).
        if self.consecutive > self.cfg.certified_misses && self.lifecycle == Lifecycle::Active {
            self.counters.uncertified += 1;
        }
        if self.consecutive >= self.cfg.max_misses && self.lifecycle == Lifecycle::Active {
            self.enter(Lifecycle::Fault, FaultCause::DeadlineMisses);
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

    /// Copies the last [`HISTORY`] cycles, oldest first, into the preallocated fault report.
    fn snapshot_history(&mut self, newest: Option<u64>) {
        let next = newest.map_or(0, |q| q + 1);
        if let Some(h) = self.fault_history.as_mut() {
            for (i, slot) in h.iter_mut().enumerate() {
                *slot = self.history[((next + i as u64) % HISTORY as u64) as usize];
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

    /// Runs until stopped (or `duration`); returns the counters. Each turn of the loop is one
    /// cycle: `event_cycle` or `periodic_cycle`, after the checks that end the
    /// loop (`stop_due`, `out_of_time`).
    pub fn run(&mut self) -> Counters {
        let marks = RunMarks::take();
        let start = now_ns();
        self.last_swap = start;
        let mut pace = Pace { start, next_wake: start + self.cfg.period_ns, had_state: false, stop_by: None };
        if self.cfg.trigger == Trigger::Periodic {
            self.lock_phase(&mut pace);
        }
        let mut steady_mark: Option<(u64, u64)> = None;
        loop {
            if self.stop_due(&mut pace) {
                break;
            }
            self.shared.alive.fetch_add(1, Ordering::Release);
            if steady_mark.is_none() && self.counters.cycles >= 100 {
                steady_mark = Some((rmc_rt::alloc::thread_allocations(), self.counters.cycles));
            }
            if self.out_of_time(&pace) {
                break;
            }
            match self.cfg.trigger {
                Trigger::Event => self.event_cycle(&mut pace),
                Trigger::Periodic => self.periodic_cycle(&mut pace),
            }
        }
        marks.settle(&mut self.counters, steady_mark);
        self.counters
    }

    /// Periodic trigger, before the first cycle: wake a lead after the plant publishes (same
    /// CLOCK_MONOTONIC, same period; `phase.rs`), locked from the first state on (answered);
    /// without a plant (100 periods, at least 100 ms) the clock just runs.
    fn lock_phase(&mut self, pace: &mut Pace) {
        let p = self.cfg.period_ns;
        let until = pace.start + 100 * p.max(1_000_000);
        while now_ns() < until && !self.shared.stop.load(Ordering::Relaxed) {
            wait_event_until(&self.ports.state_listener, (now_ns() + 10_000_000).min(until));
            if let Some((s, origin)) = self.newest() {
                let woke = now_ns();
                if self.take_in(&s, origin, woke) != Taken::Answer {
                    continue;
                }
                pace.had_state = true;
                self.phase.observe(s.seq, s.stamp_ns);
                self.answer(&s, woke);
                // Within half a period of `now + p`, so in the future.
                pace.next_wake = self.phase.align(now_ns() + p);
                break;
            }
        }
    }

    /// Whether a stop request (SIGTERM/SIGINT) has run its course: at the request the law goes
    /// to the safe torque and autostart is off; the loop keeps answering for 5 periods (at
    /// least 5 ms), so that the robot's last commands are safe ones, then leaves.
    fn stop_due(&mut self, pace: &mut Pace) -> bool {
        if !self.shared.stop.load(Ordering::Relaxed) {
            return false;
        }
        let now = now_ns();
        match pace.stop_by {
            None => {
                if self.lifecycle == Lifecycle::Active {
                    self.enter(Lifecycle::Inactive, FaultCause::None);
                }
                self.cfg.autostart = false;
                pace.stop_by = Some(now + (5 * self.cfg.period_ns).max(5_000_000));
                false
            }
            Some(t) => now >= t,
        }
    }

    /// Whether the run is over by time: past `duration`, or at the injected stall, which hangs
    /// here (no cycles, no heartbeat) until stopped.
    fn out_of_time(&self, pace: &Pace) -> bool {
        if let Some(st) = self.cfg.stall_after_ns
            && now_ns() > pace.start + st
        {
            while !self.shared.stop.load(Ordering::Relaxed) {
                std::thread::sleep(std::time::Duration::from_millis(10));
            }
            return true;
        }
        self.cfg.duration_ns.is_some_and(|d| now_ns() > pace.start + d)
    }

    /// Event trigger, one cycle: the next state ([`Self::wait_state`]), screened, answered;
    /// none before the stale deadline (after a first state, not stopping) faults as stale.
    fn event_cycle(&mut self, pace: &mut Pace) {
        match self.wait_state() {
            Some((s, origin)) => {
                let t_wake = now_ns();
                match self.take_in(&s, origin, t_wake) {
                    Taken::Answer => {
                        pace.had_state = true;
                        // The plant's publication phase, for the next expectation (a state
                        // published late does not move it).
                        self.phase.observe(s.seq, s.stamp_ns);
                        self.answer(&s, t_wake);
                    }
                    Taken::EndOfRun => pace.had_state = false,
                    Taken::Ignored => self.stale_while_ignoring(t_wake),
                }
            }
            None => {
                if pace.had_state && self.lifecycle != Lifecycle::Fault && !self.shared.stop.load(Ordering::Relaxed) {
                    self.enter(Lifecycle::Fault, FaultCause::StaleState);
                }
            }
        }
    }

    /// Periodic trigger, one cycle: wake at `t_k` ([`Self::wait_period`]), skip the periods a
    /// host stall lost, take the newest state (waiting up to half a period for a late one),
    /// lock the phase on it and answer it; no state for longer than the stale limit faults.
    fn periodic_cycle(&mut self, pace: &mut Pace) {
        let p = self.cfg.period_ns;
        let t_k = pace.next_wake;
        let woke = self.wait_period(t_k);
        self.metrics.record(Metric::WakeLateness, woke.saturating_sub(t_k));
        // Woken a whole period late or more (a host stall): skip the lost periods instead of
        // running them back to back, late, and count them.
        let mut nominal = t_k + p;
        if woke >= t_k + p {
            let lost = (woke - t_k) / p;
            nominal += lost * p;
            self.counters.periods_skipped += lost;
        }
        if self.last_wake > 0 {
            self.metrics.record(Metric::PeriodJitter, (woke - self.last_wake).abs_diff(p));
        }
        self.last_wake = woke;
        let got = self.state_of_period(t_k, pace.had_state);
        let taken = got.map(|(s, origin)| (s, self.take_in(&s, origin, now_ns())));
        if let Some((s, Taken::Answer)) = &taken {
            self.phase.observe(s.seq, s.stamp_ns);
        }
        // The next wake-up: a period on, at the phase the lock has found (within half a period
        // of `nominal`, so after this one).
        pace.next_wake = self.phase.align(nominal);
        match taken {
            Some((s, Taken::Answer)) => {
                pace.had_state = true;
                self.answer(&s, woke);
            }
            Some((_, Taken::EndOfRun)) => pace.had_state = false,
            _ => {
                if pace.had_state
                    && self.lifecycle != Lifecycle::Fault
                    && woke.saturating_sub(self.last_stamp) > self.cfg.stale_ns
                {
                    self.enter(Lifecycle::Fault, FaultCause::StaleState);
                }
            }
        }
    }

    /// Periodic trigger: sleeps (block) or rests and spins (spin, hybrid) until `t_k`; returns
    /// the wake-up time. The budget's rest comes first (a spin window of most of the period
    /// would otherwise be throttled); it may make this wake-up late. While active, a spin that
    /// starts more than [`LoopConfig::warm_ns`] before `t_k` warms the law at that lead.
    fn wait_period(&mut self, t_k: u64) -> u64 {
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
                let natural = t_k.saturating_sub(early);
                let rest_end = now.saturating_add(self.ledger.rest_before(now, t_k));
                if rest_end > natural.max(now) {
                    self.counters.budget_rests += 1;
                    self.counters.budget_rest_ns += rest_end - natural.max(now);
                }
                rmc_rt::sleep_until_ns(natural.max(rest_end));
                self.ledger.rest_ends(now_ns());
                let warm_at = t_k.saturating_sub(self.cfg.warm_ns);
                if self.cfg.warm_ns > 0 && self.lifecycle == Lifecycle::Active && now_ns() < warm_at {
                    while now_ns() < warm_at {
                        std::hint::spin_loop();
                    }
                    self.warm_law();
                }
                while now_ns() < t_k {
                    std::hint::spin_loop();
                }
            }
        }
        self.ledger.rest_ends(now_ns());
        now_ns()
    }

    /// Periodic trigger: the newest state; none yet after a first one (the plant's own
    /// wake-ups jitter), wait for it up to half a period past `t_k`. The phase stays where the
    /// lock has it; following late states would drift the clock past the deadline.
    fn state_of_period(&mut self, t_k: u64, had_state: bool) -> Option<(JointState, u128)> {
        let mut got = self.newest();
        if got.is_none() && had_state {
            self.counters.waited_for_state += 1;
            let until = t_k + self.cfg.period_ns / 2;
            self.ledger.rest_begins(now_ns());
            while got.is_none() && now_ns() < until {
                wait_event_until(&self.ports.state_listener, until);
                got = self.newest();
            }
            self.ledger.rest_ends(now_ns());
        }
        got
    }

    /// The current (unsent) metrics.
    pub fn take_metrics(&mut self) -> Box<Metrics> {
        std::mem::take(&mut self.metrics)
    }
}

#[cfg(test)]
mod tests {
    use super::super::metrics::{Metric, NAMES};
    use super::super::safety::Lifecycle;
    use super::Request;

    #[test]
    fn requests_keep_their_numbers_and_unknown_ones_are_none() {
        for r in [Request::None, Request::Activate, Request::Deactivate, Request::Reset] {
            assert_eq!(Request::from_u32(r.as_u32()), r);
        }
        assert_eq!(Request::Activate.as_u32(), 1, "the wire's ControlRequest::command: 1 activate");
        assert_eq!(Request::Reset.as_u32(), 3);
        assert_eq!(Request::from_u32(99), Request::None);
    }

    #[test]
    fn states_and_metrics_are_named_in_one_place() {
        let names: Vec<&str> = Lifecycle::ALL.iter().map(|l| l.name()).collect();
        assert_eq!(names, ["inactive", "active", "fault"]);
        for l in Lifecycle::ALL {
            assert_eq!(Lifecycle::from_u32(l as u32), l);
        }
        assert_eq!(Lifecycle::from_u32(7), Lifecycle::Fault, "past the last state reads as fault");
        for (i, m) in Metric::ALL.iter().enumerate() {
            assert_eq!(*m as usize, i);
            assert_eq!(m.name(), NAMES[i]);
        }
        assert_eq!(Metric::Response.name(), "response");
    }
}
