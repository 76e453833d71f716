//! `rmc-sim`: plays an uncertain manipulator over iceoryx2 shared memory, as a hardware
//! driver would, so that `rmcd` cannot tell it from a real arm.
use anyhow::{Context, Result, anyhow};
use clap::Parser;
use rmc_config::Scenario;
use rmc_plant_sim::Plant;
use serde_json::json;
use sim::faults::{Faults, seq_value};
use sim::record::Recorder;
use sim::runner::{LockstepEnd, Mode, PlantWait, Sim};
use sim::stats::Stats;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

mod sim;

/// Counts allocations per thread, so that the summary can say what the plant loop allocates.
#[global_allocator]
static ALLOC: rmc_rt::alloc::CountingAlloc = rmc_rt::alloc::CountingAlloc;

/// rmc-sim — the uncertain robot, played over iceoryx2 for rmcd (hardware-in-the-loop stand-in).
///
/// Publishes JointState on rmc/<robot>/state and applies the TorqueCommand answering each state
/// from rmc/<robot>/command. Nothing is sent until a controller is connected. On exit (end of
/// --duration, SIGINT or SIGTERM) it prints a summary; SIGUSR1 prints one on request.
#[derive(Debug, Parser)]
#[command(name = "rmc-sim", version, about, long_about)]
struct Args {
    /// Scenario file (TOML); default: the built-in scenario (--print-default-config shows it).
    #[arg(long, value_name = "FILE")]
    config: Option<PathBuf>,
    /// lockstep: wait for every answer, no wall clock (same seed ⇒ bit-identical run);
    /// realtime: absolute-time periods with the scenario's deadline.
    #[arg(long, value_enum, default_value = "realtime")]
    mode: Mode,
    /// Seed of every random draw (overrides plant.seed).
    #[arg(long)]
    seed: Option<u64>,
    /// Plant time to run (s).
    #[arg(long, default_value_t = 10.0, value_name = "S", allow_hyphen_values = true)]
    duration: f64,
    /// Write ground truth (truth.csv: t, q, q̇, applied τ per period; theta.json: the true Θ),
    /// the round-trip and wake-up distributions (rtt.hgrm, wake_lateness.hgrm, µs) and the
    /// summary (sim-summary.json) to this folder.
    #[arg(long, value_name = "DIR")]
    record: Option<PathBuf>,
    /// Print the summary as one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Also write the JSON summary to this file.
    #[arg(long, value_name = "FILE")]
    summary: Option<PathBuf>,
    /// Robot name (overrides robot.name): the services are rmc/<robot>/….
    #[arg(long)]
    robot: Option<String>,
    /// Give up (exit 4) if no controller connects within this many seconds; default: wait.
    #[arg(long, value_name = "S")]
    connect_timeout: Option<f64>,
    /// How to wait for each answer. block: poll --spin-us, then block on the command event
    /// (a driver that sleeps between its I/O). spin: poll, never block, as a fieldbus master or
    /// a hardware-in-the-loop rig does: in real time it wakes --wake-early-us before each
    /// period and spins to it (its states go out on time), then polls until the answer or the
    /// deadline; its states say so (ANSWER_POLLED), and the controller leaves out its
    /// notification. In lockstep it rests within the kernel's real-time budget.
    #[arg(long, value_enum, default_value = "block")]
    wait: PlantWait,
    /// --wait block: busy-poll for the torque this long after publishing before blocking (µs);
    /// default 50 in lockstep (it sets the pace), 0 in real time.
    #[arg(long, value_name = "US")]
    spin_us: Option<u64>,
    /// --wait spin, real time: wake this long before each period and spin to its start (µs;
    /// at most a quarter of the period).
    #[arg(long, default_value_t = 30, value_name = "US")]
    wake_early_us: u64,
    /// Lockstep mode: send the state again after this long without an answer (ms).
    #[arg(long, default_value_t = 200, value_name = "MS")]
    resend_ms: u64,
    /// Lockstep mode: end the run (exit 5) after this long without an answer, when the
    /// controller died or hangs (s).
    #[arg(long, default_value_t = 10.0, value_name = "S")]
    give_up_s: f64,
    /// Run the loop under SCHED_FIFO at this priority (a refusal is a warning).
    #[arg(long, value_name = "PRIO")]
    fifo: Option<u8>,
    /// Pin the loop to this CPU, and the recorder's thread with it (so that rmc-sim leaves the
    /// other CPUs, the controller's, alone).
    #[arg(long, value_name = "CPU")]
    cpu: Option<usize>,
    /// Fault injection: do not publish state SEQ (repeatable).
    #[arg(long, value_name = "SEQ")]
    drop_state: Vec<u64>,
    /// Fault injection: publish state SEQ with q[0] = NaN (repeatable).
    #[arg(long, value_name = "SEQ")]
    nan_state: Vec<u64>,
    /// Fault injection: see the torques answering SEQ only US µs after publishing it.
    #[arg(long, value_name = "SEQ:US")]
    delay_torque: Vec<String>,
    /// Fault injection: freeze (publish nothing) for MS ms from state SEQ.
    #[arg(long, value_name = "SEQ:MS")]
    freeze: Vec<String>,
    /// Real time: each torque takes effect when it arrived (the period's physics runs the
    /// previous torque until then; a miss takes effect at the deadline), as on the robot.
    /// Default: from the period's start, which is what the sampled-data certificate's envelope
    /// for a start at the first state assumes (with it the envelope's start is the delayed one,
    /// DERIVATION.md §6, and may not be covered).
    #[arg(long)]
    torque_at_arrival: bool,
    /// No progress lines on stderr.
    #[arg(long)]
    quiet: bool,
    /// Print the default scenario, every key commented, and exit.
    #[arg(long)]
    print_default_config: bool,
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("rmc-sim: {e:#}");
            ExitCode::from(2)
        }
    }
}

/// The run: checks the arguments, makes the plant, opens the ports, waits for a controller,
/// plays the loop and reports. `Ok` carries the exit code of an orderly end (0; 3 robot
/// already played; 4 no controller; 5 controller lost).
fn run(args: Args) -> Result<ExitCode> {
    if !(args.give_up_s > 0.0 && args.give_up_s.is_finite()) {
        return Err(anyhow!("--give-up-s: expected a positive number of seconds, got {}", args.give_up_s));
    }
    if args.torque_at_arrival && args.mode == Mode::Lockstep {
        return Err(anyhow!("--torque-at-arrival: real time only (in lockstep plant time does not follow the clock)"));
    }
    if args.print_default_config {
        print!("{}", rmc_config::DEFAULT_SCENARIO);
        return Ok(ExitCode::SUCCESS);
    }
    if !(args.duration > 0.0 && args.duration.is_finite()) {
        return Err(anyhow!("--duration: expected a positive number of seconds, got {}", args.duration));
    }
    let (scenario, seed) = scenario(&args)?;
    let mut plant = Plant::from_scenario(&scenario, seed).map_err(|e| anyhow!("{}: {e}", scenario.origin))?;
    if let Some(w) = plant.substep_warning() {
        eprintln!("rmc-sim: warning: {}: {w}", scenario.origin);
    }
    let faults = faults(&args)?;
    let robot = scenario.robot().to_string();
    let Some(Ports { services, state_pub, state_notifier, cmd_sub, cmd_listener }) = open_ports(&robot)? else {
        eprintln!("rmc-sim: another plant already publishes rmc/{robot}/state; stop it or use --robot");
        return Ok(ExitCode::from(3));
    };
    let stop = Arc::new(AtomicBool::new(false));
    let report = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, stop.clone()).context("installing the signal handlers")?;
    }
    signal_hook::flag::register(signal_hook::consts::SIGUSR1, report.clone())?;
    // The recorder (spawned next) inherits the loop's CPU: rmc-sim's threads keep to it, and
    // the controller's CPU sees none of them (a writer thread queued there behind a spinning
    // SCHED_FIFO controller waits for the kernel's fair server, which then preempts the
    // controller), as rmcd keeps its own helpers off its control CPU.
    if let Some(cpu) = args.cpu
        && let Err(e) = rmc_rt::pin_to_cpu(cpu)
    {
        eprintln!("rmc-sim: warning: keeping the recorder on CPU {cpu}: {e}");
    }
    let recorder = match &args.record {
        Some(dir) => Some(start_recording(dir, &plant, &robot, seed)?),
        None => None,
    };
    let req = rmc_rt::RealtimeRequest { fifo_priority: args.fifo, cpu: args.cpu, lock_memory: args.fifo.is_some() };
    let grant = rmc_rt::request_realtime(&req);
    for r in &grant.refusals {
        eprintln!("rmc-sim: warning: {r}");
    }
    let p = scenario.plant();
    let budget = rmc_rt::budget::RtBudget::read();
    let mut sim = Sim {
        plant,
        services,
        state_pub,
        state_notifier,
        cmd_sub,
        cmd_listener,
        stats: Stats::default(),
        recorder,
        faults,
        stop,
        report,
        duration_s: args.duration,
        deadline_ns: (scenario.deadline_s * 1e9).round() as u64,
        spin_ns: args.spin_us.unwrap_or(if args.mode == Mode::Lockstep { 50 } else { 0 }) * 1000,
        wait: args.wait,
        wake_early_ns: (args.wake_early_us * 1000).min((p.period_s * 1e9 / 4.0) as u64),
        busy_fraction: budget.map_or(1.0, |b| b.busy_fraction()),
        resend_ns: args.resend_ms * 1_000_000,
        give_up_ns: (args.give_up_s * 1e9) as u64,
        quiet: args.quiet,
        torque_at_arrival: args.torque_at_arrival,
    };
    if !args.quiet {
        eprintln!(
            "rmc-sim: robot '{robot}' ({}, {} joints), {:?} mode, {:?} wait, period {} µs, deadline {} µs, seed {seed}; {grant}",
            sim.plant.true_model().name(),
            sim.plant.dof(),
            args.mode,
            args.wait,
            p.period_s * 1e6,
            scenario.deadline_s * 1e6,
        );
    }
    if let Some(code) = await_controller(&sim, &args, &robot) {
        return Ok(code);
    }
    let played = play(&mut sim, args.mode)?;
    let realtime = rmc_summary::SimRealtime {
        granted: grant.complete(&req),
        grant: rmc_summary::Realtime {
            fifo_priority: grant.fifo_priority,
            cpu: grant.cpu,
            memory_locked: grant.memory_locked,
            cpu_dma_latency_zero: grant.cpu_dma_latency_zero,
            refusals: grant.refusals.clone(),
        },
    };
    let summary = summary(&sim, &args, &scenario, seed, &played, realtime, budget.map(|b| b.describe()));
    finish(&sim, &args, summary, played)
}

/// Waits for a controller (up to `--connect-timeout`); the exit code when none came: 0 when a
/// signal stopped the wait, 4 after the timeout.
fn await_controller(sim: &Sim, args: &Args, robot: &str) -> Option<ExitCode> {
    if sim.wait_for_controller(args.connect_timeout.map(Duration::from_secs_f64)) {
        return None;
    }
    if sim.stop.load(std::sync::atomic::Ordering::Relaxed) {
        eprintln!("rmc-sim: stopped before a controller connected");
        return Some(ExitCode::SUCCESS);
    }
    eprintln!("rmc-sim: no controller connected to rmc/{robot}/command within --connect-timeout");
    Some(ExitCode::from(4))
}

/// The plant's side of a robot's services.
struct Ports {
    services: rmc_ipc_types::ports::RobotServices,
    state_pub: rmc_ipc_types::ports::StatePublisher,
    state_notifier: iceoryx2::port::notifier::Notifier<rmc_ipc_types::ports::Ipc>,
    cmd_sub: rmc_ipc_types::ports::CommandSubscriber,
    cmd_listener: iceoryx2::port::listener::Listener<rmc_ipc_types::ports::Ipc>,
}

/// Opens the plant's ports of `robot`; `None` when another plant already publishes its state
/// (the state service has one publisher). Another user's shared memory, or any other failure
/// of iceoryx2, is an error that says so ([`rmc_ipc_types::ports::PortError`]).
fn open_ports(robot: &str) -> Result<Option<Ports>> {
    rmc_ipc_types::ports::quiet_iceoryx_logs();
    let services = rmc_ipc_types::ports::RobotServices::open(&format!("rmc-sim-{robot}"), robot)?;
    let state_pub = match services.state_publisher(Duration::from_secs(2)) {
        Ok(p) => p,
        Err(rmc_ipc_types::ports::PortError::AlreadyDriven { .. }) => return Ok(None),
        Err(e) => return Err(e.into()),
    };
    let (state_notifier, cmd_sub, cmd_listener) =
        (services.state_notifier()?, services.command_subscriber()?, services.command_listener()?);
    Ok(Some(Ports { services, state_pub, state_notifier, cmd_sub, cmd_listener }))
}

/// The scenario (`--config` or the built-in one, `--robot` applied) and the seed of every draw
/// (`--seed`, else `plant.seed`).
fn scenario(args: &Args) -> Result<(Scenario, u64)> {
    let mut scenario = match &args.config {
        Some(p) => Scenario::load(p)?,
        None => Scenario::default_scenario(),
    };
    if let Some(r) = &args.robot {
        rmc_ipc_types::validate_robot_name(r).map_err(|m| anyhow!("--robot {r}: expected {m}"))?;
        scenario.file.robot.name = r.clone();
    }
    let seed = args.seed.unwrap_or(scenario.plant().seed);
    Ok((scenario, seed))
}

/// The injected faults of the command line.
fn faults(args: &Args) -> Result<Faults> {
    let mut faults = Faults { drop: args.drop_state.clone(), nan: args.nan_state.clone(), ..Default::default() };
    for d in &args.delay_torque {
        let (s, v) = seq_value("--delay-torque", d)?;
        faults.delay_us.insert(s, v);
    }
    for f in &args.freeze {
        let (s, v) = seq_value("--freeze", f)?;
        faults.freeze_ms.insert(s, v);
    }
    Ok(faults)
}

/// `--record DIR`: writes the true Θ (`theta.json`) and starts the ground-truth recorder.
fn start_recording(dir: &std::path::Path, plant: &Plant, robot: &str, seed: u64) -> Result<Recorder> {
    let t = plant.truth();
    let theta = json!({
        "robot": robot,
        "seed": seed,
        "joints": t.model.joint_names(),
        "theta": t.model.parameters(),
        "theta_layout": "per body [m, m cx, m cy, m cz, Ixx, Ixy, Ixz, Iyy, Iyz, Izz] about the body origin, then the payload in the last body's frame",
        "unit_coordinates": t.u,
        "link_masses_kg": t.model.links().iter().map(|l| l.mass).collect::<Vec<_>>(),
        "payload_mass_kg": t.model.payload().mass,
        "friction": {"viscous": t.friction.viscous, "coulomb": t.friction.coulomb, "smoothing": t.friction.smoothing},
    });
    std::fs::create_dir_all(dir).with_context(|| format!("--record {}", dir.display()))?;
    std::fs::write(dir.join("theta.json"), serde_json::to_string_pretty(&theta)?)?;
    Recorder::start(dir, plant.dof(), robot, &t.model.joint_names())
}

/// What a played run left: how it ended, its wall time (s), the loop's allocations and the
/// rows recorded.
struct Played {
    end: LockstepEnd,
    wall_s: f64,
    loop_allocations: u64,
    rows: Option<u64>,
}

/// Plays the loop of `mode` to its end and closes the recording.
fn play(sim: &mut Sim, mode: Mode) -> Result<Played> {
    let wall = std::time::Instant::now();
    let alloc0 = rmc_rt::alloc::thread_allocations();
    let end = match mode {
        Mode::Lockstep => sim.run_lockstep(),
        Mode::Realtime => {
            sim.run_realtime();
            LockstepEnd::Done
        }
    };
    let wall_s = wall.elapsed().as_secs_f64();
    let loop_allocations = rmc_rt::alloc::thread_allocations() - alloc0;
    let rows = match sim.recorder.take() {
        Some(r) => Some(r.finish()?),
        None => None,
    };
    Ok(Played { end, wall_s, loop_allocations, rows })
}

/// The run's summary (`sim-summary.json`, `--json`): the counters of [`Stats`], the run's
/// settings and rates, and the real-time grant.
fn summary(
    sim: &Sim,
    args: &Args,
    scenario: &Scenario,
    seed: u64,
    played: &Played,
    realtime: rmc_summary::SimRealtime,
    rt_budget: Option<String>,
) -> rmc_summary::SimSummary {
    let p = scenario.plant();
    rmc_summary::SimSummary {
        robot: scenario.robot().to_string(),
        mode: format!("{:?}", args.mode).to_lowercase(),
        wait: format!("{:?}", args.wait).to_lowercase(),
        rt_budget,
        seed,
        joints: sim.plant.dof(),
        period_us: p.period_s * 1e6,
        deadline_us: scenario.deadline_s * 1e6,
        plant_time_s: sim.plant.time(),
        wall_s: played.wall_s,
        cycles_per_s: sim.stats.cycles as f64 / played.wall_s.max(1e-9),
        saturated_periods: sim.plant.saturations(),
        allocations_per_cycle: played.loop_allocations as f64 / sim.stats.cycles.max(1) as f64,
        realtime,
        recorded_rows: played.rows,
        ..sim.stats.to_summary()
    }
}

/// Says how the run ended (exit 5 when the controller was lost), writes the summary and the
/// distributions where asked, and prints the summary.
fn finish(sim: &Sim, args: &Args, mut summary: rmc_summary::SimSummary, played: Played) -> Result<ExitCode> {
    let code = match played.end {
        LockstepEnd::Done => {
            summary.ended = "done".into();
            ExitCode::SUCCESS
        }
        LockstepEnd::ControllerLost { seq, connected } => {
            let why = if connected {
                "the controller is connected but does not answer"
            } else {
                "the controller disconnected"
            };
            eprintln!(
                "rmc-sim: no answer to seq {seq} for {} s ({why}): giving up (--give-up-s), exit 5",
                args.give_up_s
            );
            summary.ended = if connected { "controller silent" } else { "controller gone" }.into();
            ExitCode::from(5)
        }
    };
    if let Some(f) = &args.summary {
        std::fs::write(f, serde_json::to_string_pretty(&summary)?)
            .with_context(|| format!("--summary {}", f.display()))?;
    }
    if let Some(dir) = &args.record {
        std::fs::write(dir.join("rtt.hgrm"), rmc_latency::hgrm(&sim.stats.rtt))?;
        std::fs::write(dir.join("wake_lateness.hgrm"), rmc_latency::hgrm(&sim.stats.wake))?;
        std::fs::write(dir.join("sim-summary.json"), serde_json::to_string_pretty(&summary)?)?;
    }
    if args.json {
        println!("{}", serde_json::to_string(&summary)?);
    } else {
        print!("{}", sim.stats.to_text());
        println!(
            "plant time {:.3} s in {:.3} s wall ({:.0} cycles/s)",
            sim.plant.time(),
            played.wall_s,
            sim.stats.cycles as f64 / played.wall_s.max(1e-9)
        );
    }
    Ok(code)
}
