//! `rmcd serve`: the real-time control daemon.
//!
//! The main thread loads the scenario, builds the law (and its certificate), locks memory and
//! spawns the control thread, which pins itself, asks for SCHED_FIFO, opens the iceoryx2 ports
//! and runs [`rt_loop::ControlLoop`]. The main thread then only handles signals and the
//! metrics the control thread hands over once a second.
pub mod envelope;
pub mod expect;
pub mod exposition;
pub mod http;
pub mod intake;
pub mod metrics;
pub mod phase;
pub mod rt_loop;
pub mod safety;

use anyhow::{Context, Result, anyhow};
use metrics::{Metrics, NAMES, hgrm};
use rmc_config::{LawName, Scenario, Trigger, WaitStrategy};
use rt_loop::{ControlLoop, Counters, LoopConfig, Shared};
use serde_json::{Value, json};
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::sync::mpsc::sync_channel;
use std::time::Duration;

/// What the control thread returns: its counters, the last metrics, the fault history.
type ControlOutcome = (Counters, Box<Metrics>, Option<Box<rt_loop::History>>);

/// Options of `rmcd serve` beyond the scenario.
#[derive(Debug, Clone, Default)]
pub struct ServeOptions {
    /// Scenario file (default: the built-in one).
    pub config: Option<PathBuf>,
    /// Override `[timing] trigger`.
    pub trigger: Option<Trigger>,
    /// Override `[timing] wait`.
    pub wait: Option<WaitStrategy>,
    /// Override `[controller] law`.
    pub law: Option<LawName>,
    /// Override the robot name.
    pub robot: Option<String>,
    /// Stop after this long (s); default: until SIGTERM/SIGINT.
    pub duration: Option<f64>,
    /// Write `serve-summary.json`, the `*.hgrm` files, `intervals.hlog` and the per-cycle record here.
    pub out: Option<PathBuf>,
    /// Override `[timing] cpu`.
    pub cpu: Option<usize>,
    /// Override `[timing] priority` (0: no SCHED_FIFO).
    pub priority: Option<u8>,
    /// Quiet: no progress lines.
    pub quiet: bool,
    /// Fault injection: hang the control loop after this many seconds.
    pub stall_after: Option<f64>,
    /// Run as root even with scenario or model files that others can change.
    pub allow_insecure_config: bool,
    /// No per-cycle recording (`cycles.csv`, `cycles.mcap`), even with `out`.
    pub no_record: bool,
    /// Serve Prometheus metrics here (`--metrics`; overrides `[service] metrics`).
    pub metrics: Option<String>,
    /// Override `[timing] dedicated_core` (with `wait = spin`).
    pub dedicated_core: bool,
    /// Override `[timing] warm_us`.
    pub warm_us: Option<u64>,
}

/// What a run produced.
#[derive(Debug)]
pub struct ServeReport {
    /// The summary as JSON.
    pub summary: Value,
    /// Exit code: 0 fine, 3 another controller drives the robot.
    pub code: u8,
}

fn per_joint(s: &Scenario, key: &str, v: &Option<Vec<f64>>, default: &[f64]) -> Result<rmc_dynamics::JointVector> {
    Ok(rmc_dynamics::joint_vector(&match v {
        Some(v) => s.per_joint(key, v)?,
        None => default.to_vec(),
    }))
}

/// The daemon's envelope check from the scenario's certificates: the best feasible one (None
/// when none is), with the sensor noise, the margin and — for the sampled-data certificate —
/// the start inflation of DERIVATION.md §6.
pub fn envelope_check(
    s: &Scenario,
    certs: &crate::setup::Certificates,
    margin: f64,
) -> Option<envelope::EnvelopeCheck> {
    let best = certs.best()?;
    let n = s.model.dof();
    let pb = &certs.plant_bounds;
    // Until t0 (L = D + 2h after the first state) only the torque-limit bound of the
    // acceleration error holds, not the law-based part of the certificate's ā — and only the
    // plant's own limit bounds the torque in force before the law's, not the daemon's clamp.
    // The windows after t0 need |ë| ≤ ā, which holds j* holds after the law's torques act
    // everywhere (by t_a + h): t0 = t_a + max(D + 2h, h + j*h) (§6, the settling of ā). A start
    // that never settles is not covered (infinite acceleration).
    let (accel, lead) = match (&best.envelope, &certs.tube) {
        (rmc_control::certificate::Envelope::Tube(_), Ok(t)) => {
            let a = envelope::start_accel(&t.certificate.a_lim, &t.quantities.m_inv, &s.torque_limit, &pb.tau_max);
            let base = s.deadline_s + 2.0 * certs.hold_s;
            match t.certificate.accel_settling_holds(&a) {
                Some(j) => (rmc_dynamics::joint_vector(&a), base.max(settled_lead(certs.hold_s, j, certs.hold_s))),
                None => (rmc_dynamics::JointVector::repeat(f64::INFINITY), base),
            }
        }
        _ => (rmc_dynamics::JointVector::zeros(), 0.0),
    };
    Some(envelope::EnvelopeCheck {
        envelope: best.envelope,
        margin,
        noise_q: rmc_dynamics::joint_vector(&pb.n_q),
        noise_v: rmc_dynamics::joint_vector(&pb.n_v),
        mu: rmc_dynamics::joint_vector(&s.mu),
        accel,
        lead_s: lead,
        n,
    })
}

/// The envelope check for a plant that starts with no torque in force and applies the law's
/// first torque late — the in-process campaign with a torque delay, and rmc-sim in real time,
/// where each torque acts at its measured response plus the arm's actuation delay
/// (DERIVATION.md §6 "The start", case 3). Until the first law torque acts, at the latest at
/// `t_a + L`, `L = mP + D + δ_a = h − P`, the torque in force is zero (the plant's initial
/// torque; a missed answer holds it or applies zero), so the acceleration error is bounded by
/// the certificate's `ā_lim` at zero torque, `ā_0 = ā_lim − N̄ τ_max` (outward rounded); with
/// the `damp` miss policy, by the plant's own limit ([`envelope::start_accel`]). Theorem 1's
/// envelope is returned as [`envelope_check`] gives it (it does not model the sampling). The
/// caller re-bases it with [`envelope::EnvelopeCheck::start`].
///
/// The windows just after the first law torque reach back into the zero-torque interval, where
/// the certificate's own `ā` (`a_bar`, which the held feedforward's terms use) must still bound
/// `|ë|`: where the bound at zero torque exceeds `ā`, `t0` moves `j*` holds past the first law
/// torque ([`TubeCertificate::accel_settling_holds`](rmc_control::certificate::tube::TubeCertificate::accel_settling_holds)),
/// and the widening over them takes `ā_lim` (the law's torque acts there); a start that never
/// settles gets an infinite acceleration, so that the re-based start is not covered. `L` is
/// rounded up and at least the scenario's own actuation delay (which in the campaign carries the
/// response). (With `[service] autostart` off the daemon's safe torque acts before activation:
/// that is case 2, not this.)
pub fn envelope_check_delayed_start(
    s: &Scenario,
    certs: &crate::setup::Certificates,
) -> Option<envelope::EnvelopeCheck> {
    use rmc_enclosure::Interval;
    let mut c = envelope_check(s, certs, 0.0)?;
    if let (rmc_control::certificate::Envelope::Tube(_), Ok(t)) = (&c.envelope, &certs.tube) {
        let (a_lim, n_bar, tau_max) = (&t.certificate.a_lim, &t.quantities.m_inv, &certs.plant_bounds.tau_max);
        let n = a_lim.len();
        let a: Vec<f64> = if s.plant().miss_policy == rmc_config::MissPolicy::Damp {
            envelope::start_accel(a_lim, n_bar, &s.torque_limit, tau_max)
        } else {
            (0..n)
                .map(|i| {
                    let mut acc = Interval::point(a_lim[i]);
                    for j in 0..n {
                        acc -= Interval::point(n_bar[(i, j)]) * Interval::point(tau_max[j]);
                    }
                    if acc.hi().is_nan() { f64::INFINITY } else { acc.hi().max(0.0) }
                })
                .collect()
        };
        let l = (Interval::point(certs.hold_s) - Interval::point(s.plant().period_s)).hi();
        let base = l.max(s.plant().actuation_delay_s);
        (c.accel, c.lead_s) = match t.certificate.accel_settling_holds(&a) {
            Some(0) => (rmc_dynamics::joint_vector(&a), base),
            // Over the j* holds after the first law torque only ā_lim bounds |ë| (≥ the zero-torque
            // bound; with `damp`, ā_start ≥ ā_lim already).
            Some(j) => {
                let a: Vec<f64> = a.iter().zip(a_lim).map(|(x, y)| x.max(*y)).collect();
                (rmc_dynamics::joint_vector(&a), settled_lead(base, j, certs.hold_s))
            }
            None => (rmc_dynamics::JointVector::repeat(f64::INFINITY), base),
        };
    }
    Some(c)
}

/// The start's lead `L + j* h` (s), rounded up (DERIVATION.md §6, the settling of `ā`).
fn settled_lead(base: f64, holds: usize, hold_s: f64) -> f64 {
    use rmc_enclosure::Interval;
    (Interval::point(base) + Interval::point(holds as f64) * Interval::point(hold_s)).hi()
}

/// Sends one sd_notify message to `$NOTIFY_SOCKET` without ever blocking: a supervisor that
/// stops reading (its queue is full) loses messages, it never stalls the daemon (the
/// `sd-notify` crate's send blocks: a test that stopped reading hung rmcd's SIGTERM). Returns
/// whether it was sent.
pub fn notify(msg: &str) -> bool {
    use std::os::unix::net::UnixDatagram;
    let Some(path) = std::env::var_os("NOTIFY_SOCKET") else { return false };
    let Ok(sock) = UnixDatagram::unbound() else { return false };
    if sock.set_nonblocking(true).is_err() {
        return false;
    }
    let bytes = path.as_encoded_bytes();
    if let Some(abstract_name) = bytes.strip_prefix(b"@") {
        use std::os::linux::net::SocketAddrExt;
        match std::os::unix::net::SocketAddr::from_abstract_name(abstract_name) {
            Ok(addr) => sock.send_to_addr(msg.as_bytes(), &addr).is_ok(),
            Err(_) => false,
        }
    } else {
        sock.send_to(msg.as_bytes(), std::path::Path::new(&path)).is_ok()
    }
}

/// As root, the scenario decides the torques sent to a robot: refuse files that another user
/// could change, unless told otherwise (then warn).
pub fn check_config_ownership(s: &Scenario, allow: bool) -> Result<()> {
    // SAFETY: geteuid has no preconditions.
    let euid = unsafe { libc::geteuid() };
    if euid != 0 {
        return Ok(());
    }
    let bad = s.insecure_files(euid);
    if bad.is_empty() {
        return Ok(());
    }
    if allow {
        for b in &bad {
            crate::log_warn!("(--allow-insecure-config) {b}");
        }
        return Ok(());
    }
    Err(anyhow!(
        "refusing to run as root with configuration that other users can change (it decides the torques sent to the robot):\n  {}\nfix it (chmod go-w, chown root) or pass --allow-insecure-config",
        bad.join("\n  ")
    ))
}

/// Runs the daemon until stopped; `stop` may be set by the caller (signal handlers).
///
/// The steps, in order: `prepare` (scenario, overrides, output folder, metrics address),
/// `build_loop` (memory lock, law, certificate, the loop's configuration), `start` (the
/// recording writer, the control thread, its start-up verdict), `announce`, the
/// `Supervisor` (systemd, status, requests, metrics, until the control thread ends), and
/// `finish` (the summary and the `--out` files).
pub fn serve(opts: &ServeOptions, stop: Arc<std::sync::atomic::AtomicBool>) -> Result<ServeReport> {
    let mut setup = prepare(opts)?;
    let built = build_loop(&setup, opts)?;
    let certificate_json = built.certificate_json.clone();
    let run = match start(&setup, built, opts)? {
        Started::Running(r) => r,
        Started::Refused(report) => return Ok(report),
    };
    let isolation = announce(&setup, &run, opts);
    if setup.timing.require_realtime && !run.granted {
        run.shared.stop.store(true, Ordering::Relaxed);
        let _ = run.handle.join();
        return Err(anyhow!("timing.require_realtime = true and the OS refused: {}", run.grant.refusals.join("; ")));
    }
    let metrics_server = setup.metrics_server.take();
    let mut sup = Supervisor::open(&setup, &run, metrics_server)?;
    // The interval log: every second, each metric's histogram of that second, tagged, in
    // HdrHistogram's interval-log format (V2, deflate, base64), written as it comes.
    let mut hlog_file = match &opts.out {
        Some(dir) => Some(
            std::fs::File::create(dir.join("intervals.hlog")).with_context(|| format!("--out {}", dir.display()))?,
        ),
        None => None,
    };
    let mut serializer = hdrhistogram::serialization::V2DeflateSerializer::new();
    let mut intervals = Intervals::begin(hlog_file.as_mut(), &mut serializer, &setup.robot)?;
    sup.run(&run, &stop, &mut intervals, opts.quiet);
    if let Some(h) = sup.metrics_handle.take() {
        h.stop();
    }
    let (counters, rest, fault_history) = run
        .handle
        .join()
        .map_err(|_| anyhow!("the control thread panicked"))?
        .ok_or_else(|| anyhow!("the control thread stopped early"))?;
    intervals.write(&rest);
    drop(intervals);
    let mut total = std::mem::take(&mut sup.total);
    total.add(&rest);
    while let Ok(m) = run.full_rx.try_recv() {
        total.add(&m);
    }
    let ends =
        RunEnds { counters, total, fault_history, certificate_json, isolation, writer: run.writer, cpu: run.cpu };
    finish(&setup, &run.shared, &run.grant, run.granted, &sup, ends, opts)
}

/// What `serve` settled before anything runs: the scenario with the command line's
/// overrides, the real-time budget, the law, the bound metrics address.
struct Setup {
    s: Scenario,
    robot: String,
    timing: rmc_config::TimingSection,
    budget: Option<rmc_rt::budget::RtBudget>,
    law_name: LawName,
    metrics_server: Option<http::MetricsServer>,
}

/// Loads the scenario and applies the options (robot, timing overrides); checks the files'
/// ownership as root; creates the output folder and binds the metrics address, so that
/// either failing is a start-up error naming it.
fn prepare(opts: &ServeOptions) -> Result<Setup> {
    let mut s = match &opts.config {
        Some(p) => Scenario::load(p)?,
        None => Scenario::default_scenario(),
    };
    if let Some(r) = &opts.robot {
        rmc_ipc_types::validate_robot_name(r).map_err(|m| anyhow!("--robot {r}: expected {m}"))?;
        s.file.robot.name = r.clone();
    }
    check_config_ownership(&s, opts.allow_insecure_config)?;
    // The output folder before anything runs: a folder that cannot be made is a start-up
    // error, not an exit seconds into the run.
    if let Some(dir) = &opts.out {
        std::fs::create_dir_all(dir).with_context(|| format!("--out {}: cannot create the folder", dir.display()))?;
    }
    // The metrics address is bound before anything runs: one that cannot be bound is a
    // start-up error naming it, never a daemon silently without metrics.
    let metrics_server = match (&opts.metrics, &s.file.service.metrics) {
        (Some(a), _) => Some(http::MetricsServer::bind(http::parse_addr(a, "--metrics")?, "--metrics")?),
        (None, Some(a)) => {
            let origin = format!("{}: service.metrics =", s.origin);
            Some(http::MetricsServer::bind(http::parse_addr(a, &origin)?, &origin)?)
        }
        (None, None) => None,
    };
    let timing = {
        let mut t = s.file.timing.clone();
        if let Some(x) = opts.trigger {
            t.trigger = x;
        }
        if let Some(x) = opts.wait {
            t.wait = x;
        }
        if let Some(c) = opts.cpu {
            t.cpu = Some(c);
        }
        if let Some(p) = opts.priority {
            t.priority = p;
        }
        t.dedicated_core |= opts.dedicated_core;
        if let Some(w) = opts.warm_us {
            let period_us = s.plant().period_s * 1e6;
            if w as f64 >= period_us {
                return Err(anyhow!("--warm-us {w}: expected a lead shorter than the period ({period_us} µs)"));
            }
            t.warm_us = w;
        }
        t
    };
    let budget = rt_budget(&timing)?;
    let law_name = opts.law.unwrap_or(s.controller().law);
    Ok(Setup { robot: s.robot().to_string(), s, timing, budget, law_name, metrics_server })
}

/// The control loop's parts, built on the main thread (in locked memory).
struct Built {
    cfg: LoopConfig,
    law: Box<dyn rmc_control::Controller>,
    nominal: rmc_dynamics::Model,
    certificate_json: rmc_summary::CertificateRef,
    /// The memory lock's outcome (mlockall, asked first).
    lock: rmc_rt::RealtimeGrant,
    /// What the control thread asks for (SCHED_FIFO, its CPU).
    req: rmc_rt::RealtimeRequest,
    cpu: usize,
}

/// Locks memory (everything allocated from here on is locked, MCL_FUTURE), builds the law,
/// the nominal model and the certified envelope, and the loop's configuration; picks the
/// control thread's CPU (the last one by default).
fn build_loop(setup: &Setup, opts: &ServeOptions) -> Result<Built> {
    let (s, timing) = (&setup.s, &setup.timing);
    let lock = rmc_rt::request_realtime(&rmc_rt::RealtimeRequest { fifo_priority: None, cpu: None, lock_memory: true });
    let horizon = opts.duration.unwrap_or(600.0) + 1.0;
    let law = crate::setup::controller(s, setup.law_name, horizon)?;
    let nominal = crate::setup::nominal_model(s)?;
    let (envelope, certificate_json) = certified_envelope(s, setup.law_name)?;
    let cfg = loop_config(setup, envelope, opts)?;
    let cpu = timing.cpu.unwrap_or_else(|| std::thread::available_parallelism().map(|c| c.get() - 1).unwrap_or(0));
    let req = rmc_rt::RealtimeRequest {
        fifo_priority: (timing.priority > 0).then_some(timing.priority),
        cpu: Some(cpu),
        lock_memory: true,
    };
    Ok(Built { cfg, law, nominal, certificate_json, lock, req, cpu })
}

/// The certified envelope: the best feasible certificate of the paper's law (baselines are not
/// covered by it), and its description for the summary.
fn certified_envelope(
    s: &Scenario,
    law_name: LawName,
) -> Result<(Option<envelope::EnvelopeCheck>, rmc_summary::CertificateRef)> {
    let margin = s.file.safety.envelope_margin;
    if !matches!(law_name, LawName::Paper) {
        let none = "the certificates cover the paper's law only: no envelope check";
        return Ok((None, rmc_summary::CertificateRef::none(none)));
    }
    let certs = crate::setup::certificates(s, crate::setup::CertOptions::default())?;
    let cert = match certs.best() {
        Some(b) => rmc_summary::CertificateRef {
            name: Some(b.name.to_string()),
            e_bound_rad: Some(b.e_bound),
            guaranteed: Some(b.guaranteed),
            sampled_data: Some(b.sampled_data),
            envelope_margin: Some(margin),
            note: None,
        },
        None => rmc_summary::CertificateRef::none("no certificate is feasible for these gains: no envelope check"),
    };
    Ok((envelope_check(s, &certs, margin), cert))
}

/// The loop's fixed configuration from the scenario's timing and safety sections and the
/// options (duration, injected stall); periods and deadlines in ns.
fn loop_config(setup: &Setup, envelope: Option<envelope::EnvelopeCheck>, opts: &ServeOptions) -> Result<LoopConfig> {
    let (s, timing) = (&setup.s, &setup.timing);
    let safety = &s.file.safety;
    let kd = per_joint(s, "safety.damping", &safety.damping, &s.miss_damping)?;
    let tau_limit = per_joint(s, "safety.torque_limit", &safety.torque_limit, &s.torque_limit)?;
    let rate = match &safety.torque_rate_limit {
        Some(v) => Some(rmc_dynamics::joint_vector(&s.per_joint("safety.torque_rate_limit", v)?)),
        None => None,
    };
    let period_ns = (s.plant().period_s * 1e9).round() as u64;
    let (spin_ns, early_ns) = hybrid_windows(timing, period_ns, opts.quiet);
    Ok(LoopConfig {
        trigger: timing.trigger,
        wait: timing.wait,
        period_ns,
        deadline_ns: (s.deadline_s * 1e9).round() as u64,
        spin_ns,
        early_ns,
        warm_ns: timing.warm_us * 1000,
        stale_ns: period_ns * safety.stale_periods as u64,
        max_misses: safety.max_consecutive_misses,
        autostart: safety.autostart,
        safe: safety.safe_torque,
        kd,
        tau_limit,
        rate,
        envelope,
        certified_misses: s.controller().design.misses,
        duration_ns: opts.duration.map(|d| (d * 1e9) as u64),
        stall_after_ns: opts.stall_after.map(|d| (d * 1e9) as u64),
        busy_fraction: setup.budget.map_or(1.0, |b| b.busy_fraction()),
        dedicated_core: timing.dedicated_core,
    })
}

/// Why the control thread did not start.
#[derive(Debug)]
enum StartFailure {
    /// Another controller drives the robot (exit code 3): the message says whom to stop.
    AlreadyDriven(String),
    /// A port could not be opened (exit code 2).
    Port(rmc_ipc_types::ports::PortError),
}

/// What the control thread needs, moved into it.
struct ControlStart {
    built: Built,
    robot: String,
    shared: Arc<Shared>,
    full_tx: std::sync::mpsc::SyncSender<Box<Metrics>>,
    spare_rx: std::sync::mpsc::Receiver<Box<Metrics>>,
    records: Option<std::sync::mpsc::SyncSender<rt_loop::CycleRecord>>,
    ready: std::sync::mpsc::SyncSender<Result<rmc_rt::RealtimeGrant, StartFailure>>,
}

/// The control thread's life: real-time grant (pinning, SCHED_FIFO), the robot's ports, the
/// loop (prefaulted stack, warmed up), then its outcome. A port that cannot be had is said
/// through `ready` (code 3: another controller already drives the robot) and ends it.
fn control_thread(c: ControlStart) -> Option<ControlOutcome> {
    let ControlStart { built, robot: robot_rt, shared: sh, full_tx, spare_rx, records: records_tx, ready: ready_tx } =
        c;
    let Built { cfg, law, nominal, lock, req, .. } = built;
    let mut grant = rmc_rt::request_realtime(&rmc_rt::RealtimeRequest { lock_memory: false, ..req });
    grant.memory_locked = lock.memory_locked;
    grant.refusals.extend(lock.refusals.iter().cloned());
    rmc_ipc_types::ports::quiet_iceoryx_logs();
    let services = match rmc_ipc_types::ports::RobotServices::open(&format!("rmcd-{robot_rt}"), &robot_rt) {
        Ok(s) => s,
        Err(e) => {
            let _ = ready_tx.send(Err(StartFailure::Port(e)));
            return None;
        }
    };
    let cmd_pub = match services.command_publisher(Duration::from_secs(2)) {
        Ok(p) => p,
        Err(rmc_ipc_types::ports::PortError::AlreadyDriven { .. }) => {
            let msg = format!(
                "another controller already drives robot '{robot_rt}' (rmc/{robot_rt}/command has its one publisher); stop it first"
            );
            let _ = ready_tx.send(Err(StartFailure::AlreadyDriven(msg)));
            return None;
        }
        Err(e) => {
            let _ = ready_tx.send(Err(StartFailure::Port(e)));
            return None;
        }
    };
    let ports = match rt_loop::Ports::open(&services, cmd_pub) {
        Ok(p) => p,
        Err(e) => {
            let _ = ready_tx.send(Err(StartFailure::Port(e)));
            return None;
        }
    };
    let mut lp = ControlLoop::new(cfg, law, nominal, ports, sh, full_tx, spare_rx);
    lp.records = records_tx;
    rmc_rt::prefault_stack(512 * 1024);
    lp.warm_up();
    let _ = ready_tx.send(Ok(grant));
    let counters = lp.run();
    let m = lp.take_metrics();
    let fault = (counters.faults > 0).then(|| lp.fault_history.take()).flatten();
    drop(lp);
    drop(services);
    Some((counters, m, fault))
}

/// The running control thread and what the main thread keeps of it.
struct Running {
    shared: Arc<Shared>,
    handle: std::thread::JoinHandle<Option<ControlOutcome>>,
    writer: Option<std::thread::JoinHandle<Result<u64>>>,
    full_rx: std::sync::mpsc::Receiver<Box<Metrics>>,
    spare_tx: std::sync::mpsc::SyncSender<Box<Metrics>>,
    grant: rmc_rt::RealtimeGrant,
    granted: bool,
    cpu: usize,
}

/// How [`start`] ended.
enum Started {
    Running(Running),
    /// Another controller drives the robot: exit code 3, said.
    Refused(ServeReport),
}

/// Keeps the other threads off the control CPU, makes the shared atomics and the metrics'
/// double buffer, starts the recording writer and the control thread, and waits for the
/// control thread's start-up verdict.
fn start(setup: &Setup, built: Built, opts: &ServeOptions) -> Result<Started> {
    let (cpu, req) = (built.cpu, built.req);
    // The control thread gets its CPU to itself: this thread, the recording writer, the
    // metrics and status work it spawns stay on the others (the control thread pins itself).
    if let Err(e) = rmc_rt::avoid_cpu(cpu)
        && !opts.quiet
    {
        crate::log_warn!("could not keep the other threads off CPU {cpu}: {e}");
    }
    let shared = Arc::new(Shared::default());
    shared.e_norm.store(f64::NAN.to_bits(), Ordering::Relaxed);
    shared.envelope.store(f64::NAN.to_bits(), Ordering::Relaxed);
    let (full_tx, full_rx) = sync_channel::<Box<Metrics>>(1);
    let (spare_tx, spare_rx) = sync_channel::<Box<Metrics>>(1);
    let _ = spare_tx.send(Box::default());
    let (ready_tx, ready_rx) = sync_channel::<Result<rmc_rt::RealtimeGrant, StartFailure>>(1);
    let (records, writer) = start_recorder(setup, opts)?;
    let c = ControlStart {
        built,
        robot: setup.robot.clone(),
        shared: shared.clone(),
        full_tx,
        spare_rx,
        records,
        ready: ready_tx,
    };
    let handle = std::thread::Builder::new()
        .name("rmcd-control".into())
        .stack_size(4 << 20)
        .spawn(move || control_thread(c))
        .context("spawning the control thread")?;
    let grant = match ready_rx.recv() {
        Ok(Ok(g)) => g,
        Ok(Err(failure)) => {
            let _ = handle.join();
            return match failure {
                StartFailure::AlreadyDriven(msg) => {
                    crate::log_error!("{msg}");
                    Ok(Started::Refused(ServeReport { summary: json!({"error": msg}), code: 3 }))
                }
                StartFailure::Port(e) => Err(anyhow!(e)),
            };
        }
        Err(_) => return Err(anyhow!("the control thread died while starting")),
    };
    let granted = grant.complete(&req);
    Ok(Started::Running(Running { shared, handle, writer, full_rx, spare_tx, grant, granted, cpu }))
}

/// The recording writer, with `--out` and without `--no-record`: a bounded ring (64 Ki
/// records, preallocated) drained by a writer thread that never blocks on it (it polls), so
/// the control thread never meets a lock. Both files are created here: a file that cannot be
/// made is a start-up error.
#[allow(clippy::type_complexity)]
fn start_recorder(
    setup: &Setup,
    opts: &ServeOptions,
) -> Result<(Option<std::sync::mpsc::SyncSender<rt_loop::CycleRecord>>, Option<std::thread::JoinHandle<Result<u64>>>)> {
    let (s, robot, law_name) = (&setup.s, &setup.robot, setup.law_name);
    let p = s.plant();
    let n_joints = s.model.dof();
    let Some(dir) = opts.out.as_ref().filter(|_| !opts.no_record) else { return Ok((None, None)) };
    let (tx, rx) = sync_channel::<rt_loop::CycleRecord>(65536);
    let extra = std::collections::BTreeMap::from([
        ("joints".to_string(), n_joints.to_string()),
        ("joint_names".to_string(), s.model.joint_names().join(",")),
        ("law".to_string(), serde_json::to_value(law_name)?.as_str().unwrap_or("?").to_string()),
        ("period_s".to_string(), format!("{:?}", p.period_s)),
        ("deadline_s".to_string(), format!("{:?}", s.deadline_s)),
        ("writer".to_string(), concat!("rmcd serve ", env!("CARGO_PKG_VERSION")).to_string()),
    ]);
    let files = RecordFiles::create(dir, n_joints, robot, &extra)?;
    let w = std::thread::Builder::new().name("rmcd-record".into()).spawn(move || write_records(files, n_joints, rx))?;
    Ok((Some(tx), Some(w)))
}

/// Says what runs (law, trigger, wait, period, deadline, the control thread's grant), what the
/// OS refused, the real-time budget, and a dedicated core that is not isolated. Returns the
/// control CPU's isolation.
fn announce(setup: &Setup, run: &Running, opts: &ServeOptions) -> rmc_rt::budget::CpuIsolation {
    let (s, robot, timing, cpu, grant) = (&setup.s, &setup.robot, &setup.timing, run.cpu, &run.grant);
    if !opts.quiet {
        crate::log_info!(
            "serving robot '{robot}' with the {} law, {:?} trigger, {:?} wait, period {} µs, deadline {} µs; control thread: {grant}",
            law_text(setup.law_name),
            timing.trigger,
            timing.wait,
            s.plant().period_s * 1e6,
            s.deadline_s * 1e6
        );
    }
    for r in &grant.refusals {
        crate::log_warn!("{r}");
    }
    let isolation = rmc_rt::budget::CpuIsolation::of(cpu);
    if !opts.quiet {
        match setup.budget {
            Some(b) => crate::log_info!("real-time budget: {b}"),
            None => crate::log_info!("real-time budget: unknown (no /proc/sys/kernel/sched_rt_runtime_us)"),
        }
        if timing.dedicated_core && !(isolation.isolated && isolation.nohz_full) {
            crate::log_warn!(
                "dedicated core: CPU {cpu} is{} in isolcpus= and{} in nohz_full= (see README, Benchmarks: a dedicated core)",
                if isolation.isolated { "" } else { " not" },
                if isolation.nohz_full { "" } else { " not" }
            );
        }
    }
    isolation
}

/// The law's name as the scenario spells it (`paper`, `pd-gravity`, …).
fn law_text(law: LawName) -> String {
    serde_json::to_value(law).ok().and_then(|v| v.as_str().map(str::to_string)).unwrap_or_else(|| "?".into())
}

/// The interval log (`intervals.hlog`, with `--out`): each hand-over of metrics as one interval
/// per metric, tagged with its name.
struct Intervals<'a, 'b> {
    log: Option<
        hdrhistogram::serialization::interval_log::IntervalLogWriter<
            'a,
            'b,
            std::fs::File,
            hdrhistogram::serialization::V2DeflateSerializer,
        >,
    >,
    tags: Vec<hdrhistogram::serialization::interval_log::Tag<'static>>,
    started: std::time::Instant,
    last: std::time::Instant,
}

impl<'a, 'b> Intervals<'a, 'b> {
    /// Writes the log's header (a comment naming the metrics, the start and base time).
    fn begin(
        file: Option<&'a mut std::fs::File>,
        serializer: &'b mut hdrhistogram::serialization::V2DeflateSerializer,
        robot: &str,
    ) -> Result<Intervals<'a, 'b>> {
        let epoch = std::time::SystemTime::now();
        let log = match file {
            Some(f) => Some(
                hdrhistogram::serialization::interval_log::IntervalLogWriterBuilder::new()
                    .add_comment(&format!(
                        "rmcd serve, robot {robot}: per-second histograms of {} (ns)",
                        NAMES.join(", ")
                    ))
                    .with_start_time(epoch)
                    .with_base_time(epoch)
                    .begin_log_with(f, serializer)?,
            ),
            None => None,
        };
        let tags = NAMES.into_iter().filter_map(hdrhistogram::serialization::interval_log::Tag::new).collect();
        let now = std::time::Instant::now();
        Ok(Intervals { log, tags, started: now, last: now })
    }

    /// One interval, from the last one until now, of every metric that has values.
    fn write(&mut self, m: &Metrics) {
        let now = std::time::Instant::now();
        if let Some(log) = self.log.as_mut() {
            let start = self.last.duration_since(self.started);
            let dur = now.duration_since(self.last);
            for (h, tag) in m.h.iter().zip(&self.tags) {
                if !h.is_empty() {
                    let _ = log.write_histogram(h, start, dur, Some(*tag));
                }
            }
        }
        self.last = now;
    }
}

/// The main thread while the control thread runs: systemd (watchdog, status), the status
/// service (10 Hz), lifecycle requests into the mailbox, the metrics hand-over (into the
/// totals, the interval log and the Prometheus histograms) and progress lines.
struct Supervisor {
    /// As sd_watchdog_enabled(3): WATCHDOG_USEC enables it, unless WATCHDOG_PID names another
    /// process.
    watchdog: bool,
    ping_every: Duration,
    last_ping: std::time::Instant,
    last_alive: u64,
    last_status: std::time::Instant,
    last_status_pub: std::time::Instant,
    started_ns: u64,
    status_pub: iceoryx2::port::publisher::Publisher<rmc_ipc_types::ports::Ipc, rmc_ipc_types::DaemonStatus, ()>,
    control_sub: iceoryx2::port::subscriber::Subscriber<rmc_ipc_types::ports::Ipc, rmc_ipc_types::ControlRequest, ()>,
    remote_sub: iceoryx2::port::subscriber::Subscriber<rmc_ipc_types::ports::Ipc, rmc_ipc_types::ControlRequest, ()>,
    remote_control: bool,
    control_tally: Arc<exposition::ControlTally>,
    boot_id: [u8; 16],
    host: [u8; rmc_ipc_types::HOST_NAME_BYTES],
    histograms: Arc<std::sync::Mutex<exposition::Histograms>>,
    metrics_handle: Option<http::ServerHandle>,
    robot: String,
    joint_count: u32,
    /// Every hand-over so far.
    total: Metrics,
    _services: rmc_ipc_types::ports::SupervisorServices,
}

impl Supervisor {
    /// Opens the status, control and remote-control services, starts the metrics endpoint, and
    /// says READY to systemd.
    fn open(setup: &Setup, run: &Running, metrics_server: Option<http::MetricsServer>) -> Result<Supervisor> {
        let robot = setup.robot.clone();
        let wd_usec: u64 = std::env::var("WATCHDOG_USEC").ok().and_then(|v| v.parse().ok()).unwrap_or(0);
        let pid_ok = std::env::var("WATCHDOG_PID")
            .ok()
            .and_then(|v| v.parse::<u32>().ok())
            .is_none_or(|p| p == std::process::id());
        // Status (10 Hz) and lifecycle requests go through iceoryx2 services of their own,
        // handled here, never in the control thread's memory except through the atomic mailbox.
        let sup = rmc_ipc_types::ports::SupervisorServices::open(&format!("rmcd-{robot}-supervisor"), &robot)?;
        let status_pub = sup.status.publisher_builder().create().map_err(|e| anyhow!("rmc/{robot}/status: {e:?}"))?;
        let control_sub =
            sup.control.subscriber_builder().create().map_err(|e| anyhow!("rmc/{robot}/control: {e:?}"))?;
        // Requests from other hosts arrive on a service of their own (the only control service
        // the tunnel bridges): forwarded only with `[service] remote_control = true`, else refused.
        let remote_sub = sup
            .remote_control
            .subscriber_builder()
            .create()
            .map_err(|e| anyhow!("rmc/{robot}/remote-control: {e:?}"))?;
        let control_tally = Arc::new(exposition::ControlTally::default());
        let histograms = Arc::new(std::sync::Mutex::new(exposition::Histograms::default()));
        let (boot_id, host) = host_identity();
        let mut me = Supervisor {
            watchdog: wd_usec > 0 && pid_ok,
            ping_every: Duration::from_micros((wd_usec / 2).max(1000)),
            last_ping: std::time::Instant::now(),
            last_alive: run.shared.alive.load(Ordering::Acquire),
            last_status: std::time::Instant::now(),
            last_status_pub: std::time::Instant::now(),
            started_ns: rmc_rt::now_ns(),
            status_pub,
            control_sub,
            remote_sub,
            remote_control: setup.s.file.service.remote_control,
            control_tally,
            boot_id,
            host,
            histograms,
            metrics_handle: None,
            robot: robot.clone(),
            joint_count: setup.s.model.dof() as u32,
            total: Metrics::default(),
            _services: sup,
        };
        me.metrics_handle = match metrics_server {
            Some(server) => Some(me.start_metrics(server, setup, run)?),
            None => None,
        };
        // systemd: READY once the ports are up, the control thread runs and status, control
        // and metrics are served.
        let _ = notify(&format!("READY=1\nSTATUS=serving robot {robot}\n"));
        Ok(me)
    }

    /// Prometheus metrics, with an address: a thread of its own, fed by the atomics and by the
    /// histograms this thread accumulates.
    fn start_metrics(&self, server: http::MetricsServer, setup: &Setup, run: &Running) -> Result<http::ServerHandle> {
        let (s, timing, grant) = (&setup.s, &setup.timing, &run.grant);
        let exporter = exposition::Exporter {
            shared: run.shared.clone(),
            histograms: self.histograms.clone(),
            control: self.control_tally.clone(),
            fixed: exposition::Static {
                law: law_text(setup.law_name),
                trigger: format!("{:?}", timing.trigger).to_lowercase(),
                wait: format!("{:?}", timing.wait).to_lowercase(),
                period_s: s.plant().period_s,
                deadline_s: s.deadline_s,
                fifo_priority: grant.fifo_priority.unwrap_or(0) as u32,
                cpu: grant.cpu.map_or(-1, |c| c as i64),
                memory_locked: grant.memory_locked,
                realtime_granted: run.granted,
                start_time_s: std::time::SystemTime::now()
                    .duration_since(std::time::UNIX_EPOCH)
                    .map_or(0.0, |d| d.as_secs_f64()),
                remote_control: self.remote_control,
            },
        };
        let reg = exposition::registry(&self.robot, exporter);
        let addr = server.local_addr();
        let h = server.spawn(Arc::new(move |accept: Option<&str>| exposition::render(&reg, accept)))?;
        crate::log_info!("metrics on http://{addr}/metrics");
        if !addr.ip().is_loopback() {
            crate::log_notice!(
                "metrics listen on {addr}, beyond this host's loopback: anyone who reaches it can read them (read-only)"
            );
        }
        Ok(h)
    }

    /// Supervises until the control thread ends (a stop, the duration, or an error): passes
    /// `stop` on, and each turn pings the watchdog, updates systemd's status, forwards requests,
    /// publishes the status and takes the metrics handed over (waiting up to 100 ms for them).
    fn run(&mut self, run: &Running, stop: &std::sync::atomic::AtomicBool, intervals: &mut Intervals, quiet: bool) {
        let shared = &run.shared;
        let started = std::time::Instant::now();
        let mut last_beat = 0;
        loop {
            if stop.load(Ordering::Relaxed) {
                shared.stop.store(true, Ordering::Relaxed);
            }
            if run.handle.is_finished() {
                break;
            }
            self.ping_watchdog(shared);
            self.systemd_status(shared);
            self.forward_requests(shared);
            if self.last_status_pub.elapsed() >= Duration::from_millis(100) {
                self.publish_status(run);
                self.last_status_pub = std::time::Instant::now();
            }
            let wait = if self.watchdog {
                self.ping_every.min(Duration::from_millis(100))
            } else {
                Duration::from_millis(100)
            };
            if let Ok(mut m) = run.full_rx.recv_timeout(wait) {
                intervals.write(&m);
                self.total.add(&m);
                if self.metrics_handle.is_some()
                    && let Ok(mut h) = self.histograms.lock()
                {
                    h.add(&m);
                }
                m.reset();
                let _ = run.spare_tx.try_send(m);
                let beat = shared.heartbeat.load(Ordering::Acquire);
                if !quiet {
                    crate::log_info!(
                        "{:.0} s, {} cycles (+{}), {} misses, state {}",
                        started.elapsed().as_secs_f64(),
                        shared.cycles.load(Ordering::Relaxed),
                        beat - last_beat,
                        shared.misses.load(Ordering::Relaxed),
                        shared.lifecycle().name()
                    );
                }
                last_beat = beat;
            }
        }
    }

    /// systemd's WATCHDOG=1, every half watchdog period, only while the loop is alive and
    /// deadlines hold.
    fn ping_watchdog(&mut self, shared: &Shared) {
        if !self.watchdog || self.last_ping.elapsed() < self.ping_every {
            return;
        }
        let alive = shared.alive.load(Ordering::Acquire);
        let deadlines_hold = shared.cause.load(Ordering::Relaxed) != safety::FaultCause::DeadlineMisses as u32;
        if alive != self.last_alive && deadlines_hold {
            let _ = notify("WATCHDOG=1\n");
        }
        self.last_alive = alive;
        self.last_ping = std::time::Instant::now();
    }

    /// systemd's STATUS= line, once a second: state, cycles, misses, faults.
    fn systemd_status(&mut self, shared: &Shared) {
        if self.last_status.elapsed() < Duration::from_secs(1) {
            return;
        }
        let st = format!(
            "state {}, {} cycles, {} deadline misses, {} faults",
            shared.lifecycle().name(),
            shared.cycles.load(Ordering::Relaxed),
            shared.misses.load(Ordering::Relaxed),
            shared.faults.load(Ordering::Relaxed)
        );
        let _ = notify(&format!("STATUS={st}\n"));
        self.last_status = std::time::Instant::now();
    }

    /// Local requests into the mailbox; remote ones too with `[service] remote_control =
    /// true`, else refused (warned at the 1st, 2nd, 4th, … refusal).
    fn forward_requests(&mut self, shared: &Shared) {
        while let Ok(Some(r)) = self.control_sub.receive() {
            self.control_tally.local.fetch_add(1, Ordering::Relaxed);
            shared.post(rt_loop::Request::from_u32(r.command));
        }
        while let Ok(Some(r)) = self.remote_sub.receive() {
            if self.remote_control {
                self.control_tally.remote_forwarded.fetch_add(1, Ordering::Relaxed);
                shared.post(rt_loop::Request::from_u32(r.command));
            } else {
                let refused = self.control_tally.remote_refused.fetch_add(1, Ordering::Relaxed) + 1;
                if refused.is_power_of_two() {
                    crate::log_warn!(
                        "refused a lifecycle request from another host (rmc/{}/remote-control; {refused} so far): remote control needs [service] remote_control = true",
                        self.robot
                    );
                }
            }
        }
    }

    /// The [`rmc_ipc_types::DaemonStatus`] on `rmc/<robot>/status`.
    fn publish_status(&self, run: &Running) {
        let (shared, grant) = (&run.shared, &run.grant);
        let r = self.total.get(metrics::Metric::Response);
        let q = |x: f64| if r.is_empty() { 0 } else { r.value_at_quantile(x) };
        let msg = rmc_ipc_types::DaemonStatus {
            stamp_ns: rmc_rt::now_ns(),
            cycles: shared.cycles.load(Ordering::Relaxed),
            deadline_misses: shared.misses.load(Ordering::Relaxed),
            faults: shared.faults.load(Ordering::Relaxed),
            last_seq: shared.last_seq.load(Ordering::Relaxed),
            response_ns: [q(0.5), q(0.99), q(0.999), r.max()],
            e_norm: f64::from_bits(shared.e_norm.load(Ordering::Relaxed)),
            envelope: f64::from_bits(shared.envelope.load(Ordering::Relaxed)),
            state: shared.lifecycle.load(Ordering::Relaxed),
            fault_cause: shared.cause.load(Ordering::Relaxed),
            fifo_priority: grant.fifo_priority.unwrap_or(0) as u32,
            cpu: grant.cpu.map_or(-1, |c| c as i32),
            realtime_granted: run.granted as u32,
            joint_count: self.joint_count,
            pid: std::process::id(),
            reserved: 0,
            started_ns: self.started_ns,
            boot_id: self.boot_id,
            host: self.host,
            remote_control: self.remote_control as u32,
            remote_refused: self.control_tally.remote_refused.load(Ordering::Relaxed).min(u32::MAX as u64) as u32,
        };
        let _ = self.status_pub.send_copy(msg);
    }
}

/// What the run left: the control thread's counters, every metric, the fault history, the
/// certificate's description, the CPU's isolation, the recording writer.
struct RunEnds {
    counters: Counters,
    total: Metrics,
    fault_history: Option<Box<rt_loop::History>>,
    certificate_json: rmc_summary::CertificateRef,
    isolation: rmc_rt::budget::CpuIsolation,
    writer: Option<std::thread::JoinHandle<Result<u64>>>,
    /// The control thread's CPU (as asked).
    cpu: usize,
}

/// The summary (`serve-summary.json`) and, with `--out`, the files: every metric's `.hgrm`
/// and the summary.
fn finish(
    setup: &Setup,
    shared: &Shared,
    grant: &rmc_rt::RealtimeGrant,
    granted: bool,
    sup: &Supervisor,
    mut ends: RunEnds,
    opts: &ServeOptions,
) -> Result<ServeReport> {
    let rows = match ends.writer.take() {
        Some(w) => Some(w.join().map_err(|_| anyhow!("the record writer panicked"))??),
        None => None,
    };
    let summary = summary(setup, shared, grant, granted, sup, &ends, rows)?;
    if let Some(dir) = &opts.out {
        std::fs::create_dir_all(dir).with_context(|| format!("--out {}", dir.display()))?;
        for (i, name) in NAMES.iter().enumerate() {
            std::fs::write(dir.join(format!("{name}.hgrm")), hgrm(&ends.total.h[i]))?;
        }
        std::fs::write(dir.join("serve-summary.json"), serde_json::to_string_pretty(&summary)?)?;
    }
    Ok(ServeReport { summary: serde_json::to_value(&summary)?, code: 0 })
}

/// The run's summary ([`rmc_summary::ServeSummary`], `serve-summary.json`), built here in one
/// piece. Longer than 80 lines: it is one struct literal, a line per field.
fn summary(
    setup: &Setup,
    shared: &Shared,
    grant: &rmc_rt::RealtimeGrant,
    granted: bool,
    sup: &Supervisor,
    ends: &RunEnds,
    rows: Option<u64>,
) -> Result<rmc_summary::ServeSummary> {
    let (s, robot, law_name, timing, budget) = (&setup.s, &setup.robot, setup.law_name, &setup.timing, setup.budget);
    let p = s.plant();
    let RunEnds { counters, total, certificate_json, isolation, cpu, fault_history, .. } = ends;
    let n_joints = s.model.dof();
    let (cpu, isolation) = (*cpu, *isolation);
    let (control_tally, remote_control) = (&sup.control_tally, sup.remote_control);
    let lifecycle = shared.lifecycle().name();
    let cause = safety::FaultCause::from_u32(shared.cause.load(Ordering::Relaxed));
    let metrics = rmc_summary::ServeMetrics::from_fn(|name| {
        NAMES.iter().position(|n| *n == name).map(|i| rmc_latency::percentiles(&total.h[i])).unwrap_or_default()
    });
    let cycles = counters.cycles.max(1) as f64;
    let summary = rmc_summary::ServeSummary {
        robot: robot.to_string(),
        law: serde_json::to_value(law_name)?.as_str().unwrap_or_default().to_string(),
        trigger: format!("{:?}", timing.trigger).to_lowercase(),
        wait: format!("{:?}", timing.wait).to_lowercase(),
        period_us: p.period_s * 1e6,
        deadline_us: s.deadline_s * 1e6,
        cycles: counters.cycles,
        active_cycles: counters.active_cycles,
        deadline_misses: counters.misses,
        faults: counters.faults,
        state: lifecycle.to_string(),
        fault_cause: cause.text().to_string(),
        skipped_states: counters.skipped,
        plant_runs_ended: counters.plant_runs_ended,
        new_runs: counters.new_runs,
        duplicate_states: counters.duplicates,
        replayed_states: counters.replays,
        unknown_flag_states: counters.unknown_flags,
        future_stamp_states: counters.future_stamps,
        seq_gaps: counters.seq_gaps,
        periods_skipped: counters.periods_skipped,
        periodic_waited_for_state: counters.waited_for_state,
        stale_recoveries: counters.recoveries,
        allocations: rmc_summary::Allocations {
            control_thread_total: counters.allocations,
            steady_state_cycles: counters.steady_cycles,
            steady_state_per_cycle: (counters.steady_cycles > 0)
                .then(|| counters.steady_allocations as f64 / counters.steady_cycles as f64),
            note: "counted by rmcd's allocator on the control thread from the 100th cycle on; iceoryx2 0.10's publisher allocates once per sample sent (its loan), the law and the loop nothing".into(),
        },
        invalid_states: counters.invalid,
        shaped_cycles: counters.shaped,
        envelope_checks: counters.envelope_checks,
        envelope_uncovered_starts: counters.uncovered_starts,
        certificate: certificate_json.clone(),
        uncertified_cycles: counters.uncertified,
        records_dropped: counters.records_dropped,
        control_requests: rmc_summary::ControlRequests {
            local: control_tally.local.load(Ordering::Relaxed),
            remote_forwarded: control_tally.remote_forwarded.load(Ordering::Relaxed),
            remote_refused: control_tally.remote_refused.load(Ordering::Relaxed),
            remote_control_enabled: remote_control,
        },
        page_faults_per_cycle: (counters.minor_faults + counters.major_faults) as f64 / cycles,
        page_faults: rmc_summary::PageFaults { minor: counters.minor_faults, major: counters.major_faults },
        metrics,
        realtime_granted: granted,
        rt_budget: budget.map(|b| rmc_summary::RtBudgetSummary {
            sched_rt_runtime_us: b.runtime_us,
            sched_rt_period_us: b.period_us,
            kernel_share: b.kernel_share(),
            busy_fraction: if timing.dedicated_core { 1.0 } else { b.busy_fraction() },
            unlimited: b.unlimited(),
            text: b.describe(),
        }),
        dedicated_core: rmc_summary::DedicatedCore {
            on: timing.dedicated_core,
            cpu,
            isolcpus: isolation.isolated,
            nohz_full: isolation.nohz_full,
        },
        wait_outcomes: rmc_summary::WaitOutcomes {
            found_at_once: counters.found_at_once,
            found_spinning: counters.found_spinning,
            found_blocked: counters.found_blocked,
            warm_ups: counters.warm_ups,
            budget_rests: counters.budget_rests,
            budget_rest_ms: counters.budget_rest_ns as f64 * 1e-6,
        },
        notifies_skipped: counters.notifies_skipped,
        stalls: rmc_summary::Stalls {
            threshold_ms: rt_loop::STALL_NS as f64 * 1e-6,
            spin_gaps: counters.spin_stalls,
            longest_spin_gap_ms: counters.longest_spin_stall_ns as f64 * 1e-6,
            responses_over: total.get(metrics::Metric::Response).count_between(rt_loop::STALL_NS, u64::MAX),
        },
        realtime: rmc_summary::Realtime {
            fifo_priority: grant.fifo_priority,
            cpu: grant.cpu,
            memory_locked: grant.memory_locked,
            cpu_dma_latency_zero: grant.cpu_dma_latency_zero,
            refusals: grant.refusals.clone(),
        },
        recorded_cycles: rows,
        fault_last_states: fault_history.as_deref().map(|h| {
            h.iter()
                .filter(|r| r.stamp_ns > 0)
                .map(|r| rmc_summary::FaultState {
                    seq: r.seq,
                    state: r.state,
                    q: r.q[..n_joints].to_vec(),
                    qd: r.qd[..n_joints].to_vec(),
                    tau: r.tau[..n_joints].to_vec(),
                })
                .collect()
        }),
    };
    Ok(summary)
}

/// This host's identity for the status: its boot id (`/proc/sys/kernel/random/boot_id` as 16
/// bytes; zeros when unreadable) and its host name (NUL-padded, cut at
/// [`rmc_ipc_types::HOST_NAME_BYTES`]).
pub fn host_identity() -> ([u8; 16], [u8; rmc_ipc_types::HOST_NAME_BYTES]) {
    let mut boot = [0u8; 16];
    if let Ok(text) = std::fs::read_to_string("/proc/sys/kernel/random/boot_id") {
        let hex: Vec<u8> = text.bytes().filter(u8::is_ascii_hexdigit).collect();
        for (i, pair) in hex.chunks_exact(2).take(16).enumerate() {
            boot[i] = u8::from_str_radix(std::str::from_utf8(pair).unwrap_or("0"), 16).unwrap_or(0);
        }
    }
    let mut host = [0u8; rmc_ipc_types::HOST_NAME_BYTES];
    let mut buf = [0u8; 256];
    // SAFETY: gethostname writes at most buf.len() bytes into the buffer we own.
    if unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len()) } == 0 {
        let len = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
        // Cut at a character boundary.
        let name = String::from_utf8_lossy(&buf[..len]);
        let mut end = name.len().min(host.len());
        while !name.is_char_boundary(end) {
            end -= 1;
        }
        host[..end].copy_from_slice(&name.as_bytes()[..end]);
    }
    (boot, host)
}

/// The two per-cycle files of a `--out` folder: `cycles.csv` and `cycles.mcap`
/// ([`crate::record`]), created (and their headers written) before the control thread starts.
struct RecordFiles {
    csv: std::io::BufWriter<std::fs::File>,
    mcap: rmc_recording::McapWriter,
}

impl RecordFiles {
    fn create(
        dir: &std::path::Path,
        n: usize,
        robot: &str,
        extra: &std::collections::BTreeMap<String, String>,
    ) -> Result<RecordFiles> {
        use std::io::Write;
        let path = dir.join(crate::record::CSV_FILE);
        let mut csv = std::io::BufWriter::with_capacity(
            1 << 16,
            std::fs::File::create(&path).with_context(|| format!("{}: cannot create the file", path.display()))?,
        );
        writeln!(csv, "{}", crate::record::csv_header(n)).with_context(|| format!("{}", path.display()))?;
        let mcap =
            rmc_recording::McapWriter::create(&dir.join(crate::record::MCAP_FILE), &crate::record::SPEC, robot, extra)?;
        Ok(RecordFiles { csv, mcap })
    }
}

/// The machine's real-time budget, and the dedicated-core check: a control thread that spins
/// the whole period is throttled (stalled for ~50 ms a second) unless `sched_rt_runtime_us` is
/// −1, so that mode is refused with the reason while the kernel throttles.
fn rt_budget(timing: &rmc_config::TimingSection) -> Result<Option<rmc_rt::budget::RtBudget>> {
    let budget = rmc_rt::budget::RtBudget::read();
    if timing.dedicated_core {
        if timing.wait != WaitStrategy::Spin {
            return Err(anyhow!("timing.dedicated_core spins the whole period: it needs wait = spin"));
        }
        match budget {
            Some(b) if b.unlimited() => {}
            Some(b) => {
                return Err(anyhow!(
                    "dedicated core refused: the kernel throttles real-time threads ({}), so a control thread that spins the whole period would stall ~{} ms every second; set sched_rt_runtime_us = -1 (sysctl -w kernel.sched_rt_runtime_us=-1) on a CPU set apart (isolcpus=, nohz_full=), or use wait = spin without dedicated_core, which rests within the budget",
                    format_args!("sched_rt_runtime_us = {} of sched_rt_period_us = {}", b.runtime_us, b.period_us),
                    (b.period_us - b.runtime_us).max(0) / 1000
                ));
            }
            None => {
                return Err(anyhow!(
                    "dedicated core refused: /proc/sys/kernel/sched_rt_runtime_us is not readable, so real-time throttling cannot be known to be off"
                ));
            }
        }
    }
    Ok(budget)
}

/// The writer of `cycles.csv` and `cycles.mcap` ([`crate::record`]): polls the ring (never
/// blocks on it); the CSV is flushed every 64 KiB, the MCAP chunk finished and written through
/// every second (so a `kill -9` loses at most the last second of MCAP). Runs until the control
/// thread has dropped its sender and every record is written, then finishes the MCAP file
/// (summary, footer). Returns the rows written.
fn write_records(mut f: RecordFiles, n: usize, rx: std::sync::mpsc::Receiver<rt_loop::CycleRecord>) -> Result<u64> {
    use std::io::Write;
    use std::sync::mpsc::TryRecvError;
    let mut rows = 0u64;
    let mut line = String::with_capacity(64 * (4 * n + 8));
    // Only the control thread's end (its sender dropped: `Disconnected`, which comes once the
    // channel is empty) ends the recording. `stop` is set before its last cycles, and a check
    // by a second `try_recv` would consume a record that arrived meanwhile.
    loop {
        match rx.try_recv() {
            Ok(r) => {
                line.clear();
                crate::record::format_csv_line(&r, n, &mut line);
                f.csv.write_all(line.as_bytes())?;
                let t = f.mcap.unix_ns(r.stamp_ns);
                f.mcap.write(&r.values(n), t)?;
                rows += 1;
                f.mcap.flush_if_due(Duration::from_secs(1))?;
            }
            Err(TryRecvError::Empty) => {
                f.mcap.flush_if_due(Duration::from_secs(1))?;
                std::thread::sleep(Duration::from_millis(5));
            }
            Err(TryRecvError::Disconnected) => break,
        }
    }
    f.csv.flush()?;
    f.mcap.finish()?;
    Ok(rows)
}

/// The hybrid wait's spin windows `(spin after, wake before)` the expected state, in ns: the
/// scenario's, cut by [`rmc_rt::hybrid_spin_windows`] (at most half and a quarter of the period;
/// the default 100 µs early wake-up is a whole period at 10 kHz). Says so when it cuts them.
/// The spin strategy spins by definition and is left as asked.
fn hybrid_windows(timing: &rmc_config::TimingSection, period_ns: u64, quiet: bool) -> (u64, u64) {
    let asked = (timing.spin_us * 1000, timing.wake_early_us * 1000);
    if timing.wait != rmc_config::WaitStrategy::Hybrid {
        return asked;
    }
    let cut = rmc_rt::hybrid_spin_windows(period_ns, asked.0, asked.1);
    if cut != asked && !quiet {
        crate::log_notice!(
            "timing.spin_us / wake_early_us {} / {} µs cut to {} / {} µs, half and a quarter of the {} µs period (a SCHED_FIFO thread that spins nearly all of every period is throttled)",
            timing.spin_us,
            timing.wake_early_us,
            cut.0 as f64 / 1000.0,
            cut.1 as f64 / 1000.0,
            period_ns as f64 / 1000.0
        );
    }
    cut
}

#[cfg(test)]
mod tests {
    use super::hybrid_windows;
    use rmc_config::{TimingSection, WaitStrategy};

    /// The recording ends when the control thread drops its sender, not before: records sent
    /// after pauses longer than the writer's poll, and the last one just before the sender is
    /// dropped, are all written (the serve test once saw 999 rows for 1000 cycles when the
    /// writer stopped on the stop flag while the control thread ran its last cycle).
    #[test]
    fn the_writer_keeps_every_record_until_the_sender_is_dropped() {
        let dir = std::env::temp_dir().join(format!("rmc-writer-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let files = super::RecordFiles::create(&dir, 2, "writer-test", &Default::default()).unwrap();
        let (tx, rx) = std::sync::mpsc::sync_channel::<crate::record::CycleRecord>(16);
        let w = std::thread::spawn(move || super::write_records(files, 2, rx));
        for seq in 0..6u64 {
            if seq % 2 == 0 {
                std::thread::sleep(std::time::Duration::from_millis(30)); // the writer idles
            }
            tx.send(crate::record::CycleRecord { seq, stamp_ns: seq + 1, ..Default::default() }).unwrap();
        }
        drop(tx);
        assert_eq!(w.join().unwrap().unwrap(), 6);
        let csv = std::fs::read_to_string(dir.join("cycles.csv")).unwrap();
        assert_eq!(csv.lines().count(), 7, "a header and six rows: {csv}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn hybrid_spin_windows_fit_the_period() {
        let t = TimingSection::default(); // hybrid, spin 50 µs, wake 100 µs early
        assert_eq!(hybrid_windows(&t, 1_000_000, true), (50_000, 100_000), "1 kHz: as asked");
        assert_eq!(hybrid_windows(&t, 100_000, true), (50_000, 25_000), "10 kHz: early cut to a quarter");
        assert_eq!(hybrid_windows(&t, 40_000, true), (20_000, 10_000), "25 kHz: half and a quarter");
        let spin = TimingSection { wait: WaitStrategy::Spin, ..TimingSection::default() };
        assert_eq!(hybrid_windows(&spin, 100_000, true), (50_000, 100_000), "spin spins as asked");
    }
}
