//! A small controller for tests: answers every JointState with a PD torque toward q = 0, and can
//! misbehave on purpose (skip, delay, wrong seq, NaN) at chosen seqs.
use anyhow::{Result, anyhow};
use clap::Parser;
use rmc_ipc_types::ports::{RobotServices, quiet_iceoryx_logs};
use rmc_ipc_types::{JointState, MAX_JOINTS, TorqueCommand, command_status, state_flags};
use std::io::Write;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

#[derive(Debug, Parser)]
#[command(name = "rmc-test-controller", about = "PD test controller for rmc-sim")]
struct Args {
    /// Robot name.
    #[arg(long)]
    robot: String,
    /// Proportional gain (N·m/rad).
    #[arg(long, default_value_t = 50.0)]
    kp: f64,
    /// Derivative gain (N·m·s/rad).
    #[arg(long, default_value_t = 5.0)]
    kd: f64,
    /// Do not answer these seqs.
    #[arg(long)]
    skip: Vec<u64>,
    /// Sleep SEQ:US before answering SEQ.
    #[arg(long)]
    delay: Vec<String>,
    /// Answer SEQ with seq + 1000.
    #[arg(long)]
    wrong_seq: Vec<u64>,
    /// Answer SEQ with a NaN torque.
    #[arg(long)]
    nan: Vec<u64>,
    /// Write one line "seq stamp_ns q0" per received state to this file.
    #[arg(long)]
    log: Option<std::path::PathBuf>,
    /// Exit after this long without a state once states have flowed (s).
    #[arg(long, default_value_t = 2.0)]
    idle_exit: f64,
    /// Busy-poll for states this long before blocking (µs).
    #[arg(long, default_value_t = 0)]
    spin_us: u64,
    /// Exit if the command publisher cannot be had within this long (s).
    #[arg(long, default_value_t = 1.0)]
    claim_timeout: f64,
}

fn main() -> ExitCode {
    match run() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("rmc-test-controller: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run() -> Result<ExitCode> {
    let a = Args::parse();
    let delays: Vec<(u64, u64)> = a
        .delay
        .iter()
        .map(|d| {
            let (s, v) = d.split_once(':').ok_or_else(|| anyhow!("--delay SEQ:US"))?;
            Ok((s.parse()?, v.parse()?))
        })
        .collect::<Result<_>>()?;
    quiet_iceoryx_logs();
    let svc = RobotServices::open(&format!("rmc-test-controller-{}", std::process::id()), &a.robot)?;
    let publisher = match svc.command_publisher(Duration::from_secs_f64(a.claim_timeout)) {
        Ok(p) => p,
        Err(e @ rmc_ipc_types::ports::PortError::AlreadyDriven { .. }) => {
            eprintln!("rmc-test-controller: refused: {e}");
            return Ok(ExitCode::from(3));
        }
        Err(e) => return Err(e.into()),
    };
    let notifier = svc.command_notifier()?;
    let sub = svc.state_subscriber()?;
    let listener = svc.state_listener()?;
    let stop = Arc::new(AtomicBool::new(false));
    signal_hook::flag::register(signal_hook::consts::SIGTERM, stop.clone())?;
    signal_hook::flag::register(signal_hook::consts::SIGINT, stop.clone())?;
    let mut log = a.log.as_ref().map(|p| std::io::BufWriter::new(std::fs::File::create(p).expect("log file")));
    let mut last_state: Option<Instant> = None;
    let started = Instant::now();
    let mut answered = 0u64;
    while !stop.load(Ordering::Relaxed) {
        let spin_end = Instant::now() + Duration::from_micros(a.spin_us);
        while !sub.has_samples().unwrap_or(false) && Instant::now() < spin_end {
            std::hint::spin_loop();
        }
        if !sub.has_samples().unwrap_or(false) {
            rmc_ipc_types::ports::wait_event_until(&listener, rmc_rt::now_ns() + 50_000_000);
        }
        while let Ok(Some(sample)) = sub.receive() {
            let s: JointState = *sample;
            last_state = Some(Instant::now());
            if s.flags & state_flags::END_OF_RUN != 0 {
                continue; // the plant's goodbye wants no answer
            }
            if let Some(l) = &mut log {
                let _ = writeln!(l, "{} {} {:?}", s.seq, s.stamp_ns, s.q[0]);
            }
            if a.skip.contains(&s.seq) {
                continue;
            }
            if let Some((_, us)) = delays.iter().find(|(q, _)| *q == s.seq) {
                std::thread::sleep(Duration::from_micros(*us));
            }
            let n = s.joint_count as usize;
            let mut c = TorqueCommand {
                seq: if a.wrong_seq.contains(&s.seq) { s.seq + 1000 } else { s.seq },
                state_stamp_ns: s.stamp_ns,
                stamp_ns: 0,
                joint_count: s.joint_count,
                status: command_status::ACTIVE,
                tau: [0.0; MAX_JOINTS],
            };
            for i in 0..n.min(MAX_JOINTS) {
                c.tau[i] = -a.kp * s.q[i] - a.kd * s.qd[i];
            }
            if a.nan.contains(&s.seq) {
                c.tau[0] = f64::NAN;
            }
            c.stamp_ns = rmc_rt::now_ns();
            publisher.send_copy(c).map_err(|e| anyhow!("send: {e:?}"))?;
            let _ = notifier.notify();
            answered += 1;
        }
        let idle = match last_state {
            Some(t) => t.elapsed().as_secs_f64() > a.idle_exit,
            None => started.elapsed().as_secs_f64() > 30.0,
        };
        if idle {
            break;
        }
    }
    if let Some(l) = &mut log {
        l.flush()?;
    }
    eprintln!("rmc-test-controller: answered {answered} states");
    Ok(ExitCode::SUCCESS)
}
