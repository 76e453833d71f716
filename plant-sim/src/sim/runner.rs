//! The two loops: lockstep (the plant waits for every answer) and real time (absolute-time
//! periods with a deadline), each waiting for its answers in one of two ways ([`PlantWait`]):
//! blocking on the command event, as an ordinary driver does, or polling, as a fieldbus master
//! or a hardware-in-the-loop rig does.
use super::faults::Faults;
use super::record::{Recorder, Row};
use super::stats::Stats;
use crate::Plant;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use rmc_dynamics::JointVector;
use rmc_ipc_types::ports::{CommandSubscriber, Ipc, RobotServices, StatePublisher};
use rmc_ipc_types::{JointState, MAX_JOINTS, TorqueCommand, state_flags};
use rmc_rt::budget::lockstep;
use rmc_rt::now_ns;
use std::io::IsTerminal;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// How the plant keeps time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// No wall clock: publish state k, wait for its torque, step. Bit-identical per seed.
    Lockstep,
    /// Absolute-time periods; a torque must arrive within the deadline.
    Realtime,
}

/// How the plant waits for the torque that answers its state.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlantWait {
    /// Poll `--spin-us` after publishing, then block on the command event until the deadline
    /// (real time) or the answer (lockstep): a driver that sleeps between its I/O.
    Block,
    /// Poll, never block: the plant spins from just before each period's start (so that its
    /// state goes out on time, not a wake-up late) until the answer or the deadline, as a
    /// fieldbus master's cycle or a hardware-in-the-loop rig does, and flags its states
    /// `ANSWER_POLLED` so that the controller leaves out its notification. In lockstep the
    /// spin rests within the kernel's real-time budget ([`rmc_rt::budget`]), preferably while an
    /// answer is late.
    Spin,
}

/// Everything a run needs.
pub struct Sim {
    pub plant: Plant,
    pub services: RobotServices,
    pub state_pub: StatePublisher,
    pub state_notifier: Notifier<Ipc>,
    pub cmd_sub: CommandSubscriber,
    pub cmd_listener: Listener<Ipc>,
    pub stats: Stats,
    pub recorder: Option<Recorder>,
    pub faults: Faults,
    pub stop: Arc<AtomicBool>,
    pub report: Arc<AtomicBool>,
    pub duration_s: f64,
    pub deadline_ns: u64,
    pub spin_ns: u64,
    pub resend_ns: u64,
    /// Lockstep: give up after this long without an answer (ns).
    pub give_up_ns: u64,
    pub quiet: bool,
    /// How the answers are awaited.
    pub wait: PlantWait,
    /// Spin wait in real time: wake this long before each period's start and spin to it (ns).
    pub wake_early_ns: u64,
    /// Spin wait in lockstep: the busy share to keep within (the real-time budget's).
    pub busy_fraction: f64,
    /// Real time: each torque takes effect when it arrived, not from the period's start.
    pub torque_at_arrival: bool,
}

/// How a lockstep run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LockstepEnd {
    /// The plant time ran out, or the run was stopped (signal).
    Done,
    /// No answer to `seq` within the give-up time; `connected`: a controller still held the
    /// command publisher (silent), else it had gone.
    ControllerLost {
        /// The seq left unanswered.
        seq: u64,
        /// Whether a controller was still connected.
        connected: bool,
    },
}

impl std::fmt::Debug for Sim {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sim").field("robot", &self.services.robot()).finish()
    }
}

/// The outcome of draining the command queue for state `k`.
#[derive(Debug, Default, Clone, Copy)]
struct Answer {
    tau: Option<JointVector>,
    /// The state went out less than [`super::stats::LATE_STATE_WINDOW_NS`] before its deadline.
    late_state: bool,
    /// When the answer arrived (ns, the plant's clock), when answered.
    recv_ns: u64,
}

impl Sim {
    fn publish(&mut self, k: u64, flags: u32) -> u64 {
        let (q, qd) = self.plant.measure();
        let n = self.plant.dof();
        let mut msg = JointState {
            seq: k,
            plant_time_ns: (self.plant.time() * 1e9).round() as u64,
            stamp_ns: 0,
            joint_count: n as u32,
            flags: flags | state_flags::SIMULATED,
            q: [0.0; MAX_JOINTS],
            qd: [0.0; MAX_JOINTS],
        };
        msg.q[..n].copy_from_slice(&q.as_slice()[..n]);
        msg.qd[..n].copy_from_slice(&qd.as_slice()[..n]);
        if self.faults.nan.contains(&k) {
            msg.q[0] = f64::NAN;
            msg.flags |= state_flags::FAULT_INJECTED;
        }
        msg.stamp_ns = now_ns();
        let _ = self.state_pub.send_copy(msg);
        let _ = self.state_notifier.notify();
        msg.stamp_ns
    }

    /// Says goodbye as a driver that shuts down would: one last state, seq `k`, flagged
    /// [`state_flags::END_OF_RUN`], which wants no answer (and is not counted as a cycle), so that
    /// the controller knows the silence that follows is not a fault.
    fn end_of_run(&mut self, k: u64) {
        self.publish(k, state_flags::END_OF_RUN);
    }

    /// Takes every queued command; an answer to `k` is kept, the others counted.
    fn drain(&mut self, k: u64, answer: &mut Answer) {
        let n = self.plant.dof();
        while let Ok(Some(sample)) = self.cmd_sub.receive() {
            let c: TorqueCommand = *sample;
            let recv = now_ns();
            if c.validate(n).is_err() {
                self.stats.invalid += 1;
                continue;
            }
            if c.seq == k {
                if answer.tau.is_some() {
                    self.stats.out_of_order += 1;
                } else {
                    answer.tau = Some(rmc_dynamics::joint_vector(&c.tau[..n]));
                    answer.recv_ns = recv;
                    self.stats.answered += 1;
                    self.stats.rtt.saturating_record(recv.saturating_sub(c.state_stamp_ns).max(1));
                }
            } else if c.seq < k {
                self.stats.late += 1;
            } else {
                self.stats.out_of_order += 1;
            }
        }
    }

    /// Steps the period with the answer's torque (or the miss policy's), the torque taking effect
    /// `response_s` after the period's start plus the arm's actuation delay
    /// ([`Plant::step_after`]). Lockstep records blocking (nothing lost), real time never blocks.
    fn step_and_record(&mut self, k: u64, answer: Answer, blocking_record: bool, response_s: f64) {
        let (q, qd) = self.plant.state();
        let t = self.plant.time();
        let tau = match answer.tau {
            Some(t) => t,
            None => {
                self.stats.misses += 1;
                self.stats.misses_late_state += u64::from(answer.late_state);
                self.plant.miss_torque()
            }
        };
        let applied = self.plant.step_after(&tau, response_s);
        if let Some(r) = &self.recorder {
            let mut row =
                Row { t, seq: k, q: [0.0; 16], qd: [0.0; 16], tau: [0.0; 16], answered: answer.tau.is_some() };
            row.q.copy_from_slice(q.as_slice());
            row.qd.copy_from_slice(qd.as_slice());
            row.tau.copy_from_slice(applied.as_slice());
            if !r.push(row, blocking_record) {
                self.stats.record_dropped += 1;
            }
        }
    }

    fn done(&self) -> bool {
        self.stop.load(Ordering::Relaxed) || self.plant.time() >= self.duration_s - 1e-12
    }

    fn progress(&mut self, last: &mut Instant, tty: bool) {
        if self.report.swap(false, Ordering::Relaxed) {
            eprint!("{}", self.stats.to_text());
        }
        if self.quiet || last.elapsed() < Duration::from_secs(1) {
            return;
        }
        *last = Instant::now();
        let line = format!(
            "rmc-sim: t = {:.1}/{:.1} s, {} cycles, {} misses, {} late",
            self.plant.time(),
            self.duration_s,
            self.stats.cycles,
            self.stats.misses,
            self.stats.late
        );
        if tty {
            eprint!("\r{line}   ");
        } else {
            eprintln!("{line}");
        }
    }

    /// Waits until a controller has subscribed to the state and can publish commands.
    pub fn wait_for_controller(&self, timeout: Option<Duration>) -> bool {
        let start = Instant::now();
        let mut told = false;
        while !self.stop.load(Ordering::Relaxed) {
            if self.services.state_subscribers() > 0 && self.services.command_publishers() > 0 {
                return true;
            }
            if timeout.is_some_and(|t| start.elapsed() >= t) {
                return false;
            }
            if !told && !self.quiet && start.elapsed() > Duration::from_secs(1) {
                eprintln!("rmc-sim: waiting for a controller on rmc/{}/command ...", self.services.robot());
                told = true;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        false
    }

    /// Lockstep: publish k, wait (without a clock) for its answer, step. A silent controller
    /// gets the state again every `resend` (each counted as a miss of that attempt); after
    /// `give_up` without an answer (the controller died, or hangs) the run ends.
    ///
    /// The spin wait polls for every answer; it rests (sleeps) within the real-time budget,
    /// in short pieces while an answer is late (the controller resting or slow, so that the two
    /// rest together), and all at once when it owes more than [`lockstep::REST_CAP_NS`].
    pub fn run_lockstep(&mut self) -> LockstepEnd {
        let mut end = LockstepEnd::Done;
        let mut last = (Instant::now(), std::io::stderr().is_terminal());
        let mut k = 0u64;
        let spin = self.wait == PlantWait::Spin;
        let polled = if spin { state_flags::ANSWER_POLLED } else { 0 };
        let mut ledger = rmc_rt::budget::SpinLedger::new(self.busy_fraction, rmc_rt::budget::min_rest_ns(0), now_ns());
        while !self.done() {
            if let Some(ms) = self.faults.freeze_ms.get(&k) {
                std::thread::sleep(Duration::from_millis(*ms));
            }
            if self.faults.drop.contains(&k) {
                self.stats.dropped += 1;
            } else {
                self.publish(k, polled);
            }
            self.stats.cycles += 1;
            // The next step's torque-independent work, while the controller computes.
            self.plant.prepare();
            let (answer, lost) = if spin {
                self.lockstep_spin_wait(k, &mut ledger, &mut last)
            } else {
                self.lockstep_block_wait(k, &mut last)
            };
            if let Some(lost) = lost {
                end = lost;
            }
            if answer.tau.is_none() {
                break; // stopped while waiting, or given up
            }
            self.step_and_record(k, answer, true, 0.0);
            if spin {
                // Owing too much (the controller did not rest enough with us): rest now.
                let t = now_ns();
                if ledger.debt_at(t) > lockstep::REST_CAP_NS as f64 {
                    ledger.rest_begins(t);
                    rmc_rt::sleep_until_ns(t + (ledger.debt_at(t) / ledger.fraction()) as u64);
                    ledger.rest_ends(now_ns());
                }
            }
            k += 1;
            if k % 1024 == 0 {
                self.progress(&mut last.0, last.1);
            }
        }
        if last.1 && !self.quiet {
            eprintln!();
        }
        let (rests, rested) = ledger.rests();
        self.stats.rests = rests;
        self.stats.rest_ns = rested;
        self.end_of_run(k);
        end
    }

    /// Lockstep, spin wait for the answer to `k` (published just now): polls; while the answer
    /// is later than [`lockstep::LATE_NS`] and rest is owed, rests in pieces; resends every
    /// `resend_ns`; gives up after `give_up_ns` (the second value says how the controller was
    /// lost). `last`: the progress line's clock and whether stderr is a terminal.
    fn lockstep_spin_wait(
        &mut self,
        k: u64,
        ledger: &mut rmc_rt::budget::SpinLedger,
        last: &mut (Instant, bool),
    ) -> (Answer, Option<LockstepEnd>) {
        let mut answer = Answer::default();
        let first_sent = now_ns();
        let mut sent_at = first_sent;
        loop {
            self.drain(k, &mut answer);
            if answer.tau.is_some() || self.stop.load(Ordering::Relaxed) {
                return (answer, None);
            }
            let t = now_ns();
            let waited = t - sent_at;
            if waited > lockstep::LATE_NS && ledger.debt_at(t) > 0.0 {
                ledger.rest_begins(t);
                rmc_rt::sleep_until_ns(t + lockstep::REST_PIECE_NS);
                ledger.rest_ends(now_ns());
            }
            if t - first_sent >= self.give_up_ns {
                let lost = LockstepEnd::ControllerLost { seq: k, connected: self.services.command_publishers() > 0 };
                return (answer, Some(lost));
            }
            if waited >= self.resend_ns {
                self.stats.resends += 1;
                self.publish(k, state_flags::ANSWER_POLLED | state_flags::RESEND);
                sent_at = now_ns();
            }
            if waited > 1_000_000 {
                self.progress(&mut last.0, last.1);
            }
            std::hint::spin_loop();
        }
    }

    /// Lockstep, blocking wait for the answer to `k` (published just now): polls `spin_ns`,
    /// then blocks on the command event in 20 ms slices, resending every `resend_ns` and giving
    /// up after `give_up_ns`, as [`Sim::lockstep_spin_wait`].
    fn lockstep_block_wait(&mut self, k: u64, last: &mut (Instant, bool)) -> (Answer, Option<LockstepEnd>) {
        let mut answer = Answer::default();
        let first_sent = now_ns();
        let mut sent_at = first_sent;
        let spin_end = first_sent + self.spin_ns;
        while answer.tau.is_none() && now_ns() < spin_end {
            self.drain(k, &mut answer);
            std::hint::spin_loop();
        }
        while answer.tau.is_none() && !self.stop.load(Ordering::Relaxed) {
            rmc_ipc_types::ports::wait_event_until(&self.cmd_listener, now_ns() + 20_000_000);
            self.drain(k, &mut answer);
            let t = now_ns();
            if answer.tau.is_none() && t - first_sent >= self.give_up_ns {
                let lost = LockstepEnd::ControllerLost { seq: k, connected: self.services.command_publishers() > 0 };
                return (answer, Some(lost));
            }
            if answer.tau.is_none() && t - sent_at >= self.resend_ns {
                self.stats.resends += 1;
                self.publish(k, state_flags::RESEND);
                sent_at = now_ns();
            }
            self.progress(&mut last.0, last.1);
        }
        (answer, None)
    }

    /// Real time: state k at `t0 + kP`, its torque accepted until `+ D`; a miss applies the
    /// policy; a late torque is discarded and counted.
    pub fn run_realtime(&mut self) {
        let tty = std::io::stderr().is_terminal();
        let mut last = Instant::now();
        let period_ns = (self.plant.period() * 1e9).round() as u64;
        let t0 = now_ns() + 1_000_000;
        let mut k = 0u64;
        let mut frozen_until = 0u64;
        while !self.done() {
            let t_k = t0 + k * period_ns;
            let woke = self.wait_for_tick(t_k);
            self.stats.wake.saturating_record(woke.saturating_sub(t_k).max(1));
            // The plant itself woke a whole period late (a host stall): the robot kept moving
            // on the miss torque through the lost periods, which are counted as the plant's
            // overruns (not the controller's misses), and the schedule goes on from now.
            if woke >= t_k + period_ns && !self.done() {
                for _ in 0..(woke - t_k) / period_ns {
                    let hold = self.plant.miss_torque();
                    let r = self.response_s(&Answer::default(), t_k);
                    self.plant.step_after(&hold, r);
                    self.stats.overruns += 1;
                    k += 1;
                }
                self.drain(k, &mut Answer::default());
                continue;
            }
            if let Some(ms) = self.faults.freeze_ms.get(&k) {
                frozen_until = t_k + ms * 1_000_000;
            }
            if t_k < frozen_until {
                self.stats.frozen += 1;
                self.drain(k, &mut Answer::default());
                let hold = self.plant.miss_torque();
                let r = self.response_s(&Answer::default(), t_k);
                self.plant.step_after(&hold, r);
                k += 1;
                continue;
            }
            self.stats.cycles += 1;
            let answer = if self.faults.drop.contains(&k) {
                self.stats.dropped += 1;
                rmc_rt::sleep_until_ns(t_k + self.deadline_ns);
                self.drain(k, &mut Answer::default());
                Answer::default()
            } else {
                self.realtime_exchange(k, t_k)
            };
            let response_s = self.response_s(&answer, t_k);
            self.step_and_record(k, answer, false, response_s);
            k += 1;
            self.progress(&mut last, tty);
        }
        if tty && !self.quiet {
            eprintln!();
        }
        self.end_of_run(k);
    }

    /// Sleeps until the period's start `t_k` (the spin wait, as a fieldbus master's cycle
    /// start, wakes `wake_early_ns` before it and spins to it, so that the state goes out at
    /// `t_k`, not a wake-up late); returns when it woke (ns).
    fn wait_for_tick(&self, t_k: u64) -> u64 {
        if self.wait == PlantWait::Spin {
            rmc_rt::sleep_until_ns(t_k.saturating_sub(self.wake_early_ns));
            while now_ns() < t_k {
                std::hint::spin_loop();
            }
        } else {
            rmc_rt::sleep_until_ns(t_k);
        }
        now_ns()
    }

    /// When the period's torque takes effect after its start `t_k` (s), in real time: with
    /// `torque_at_arrival`, the answer's arrival (by the plant's own clock, at most the
    /// deadline), or the deadline for a miss (when the plant learns of it); otherwise 0 (the torque
    /// acts over the whole period, as the certificate's undelayed start assumes).
    fn response_s(&self, answer: &Answer, t_k: u64) -> f64 {
        if !self.torque_at_arrival {
            return 0.0;
        }
        let ns = if answer.tau.is_some() {
            answer.recv_ns.saturating_sub(t_k).min(self.deadline_ns)
        } else {
            self.deadline_ns
        };
        ns as f64 * 1e-9
    }

    /// Real time, period `k` starting at `t_k`: publishes the state and waits for its torque
    /// until the deadline `t_k + D` (seen only `delay_us` after publishing under that fault):
    /// polls `spin_ns` (the spin wait: until the deadline, as its ANSWER_POLLED flag promised),
    /// then blocks on the command event.
    fn realtime_exchange(&mut self, k: u64, t_k: u64) -> Answer {
        let spin = self.wait == PlantWait::Spin;
        let mut answer = Answer::default();
        let stamp = self.publish(k, if spin { state_flags::ANSWER_POLLED } else { 0 });
        // The next step's torque-independent work, while the controller computes.
        self.plant.prepare();
        let deadline = t_k + self.deadline_ns;
        answer.late_state = super::stats::is_late_state(stamp, deadline);
        let visible = stamp + self.faults.delay_us.get(&k).copied().unwrap_or(0) * 1000;
        let spin_end = if spin { deadline } else { stamp + self.spin_ns };
        loop {
            let now = now_ns();
            if now >= visible {
                self.drain(k, &mut answer);
                if answer.tau.is_some() {
                    return answer;
                }
            }
            if now >= deadline {
                return answer;
            }
            if now < spin_end && now >= visible {
                std::hint::spin_loop();
                continue;
            }
            let until = if now < visible { visible.min(deadline) } else { deadline };
            if spin {
                // Only a delayed torque path (fault injection) gets here.
                rmc_rt::sleep_until_ns(until);
            } else {
                rmc_ipc_types::ports::wait_event_until(&self.cmd_listener, until);
            }
        }
    }
}
