//! `rmcd status` and `rmcd ctl`: talk to a running daemon through its iceoryx2 services.
use anyhow::{Result, anyhow};
use clap::{Args, ValueEnum};
use ipc_types::ports::SupervisorServices;
use ipc_types::{ControlRequest, DaemonStatus};
use serde_json::json;
use std::time::{Duration, Instant};

/// Arguments of `rmcd status`.
#[derive(Debug, Args)]
pub struct StatusArgs {
    /// Robot name.
    #[arg(long, default_value = "arm0")]
    pub robot: String,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Give up after this long without a status (s).
    #[arg(long, default_value_t = 2.0)]
    pub timeout: f64,
}

/// What `rmcd ctl` asks for.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum CtlCommand {
    /// inactive → active.
    Activate,
    /// active → inactive (safe torque).
    Deactivate,
    /// fault → inactive.
    Reset,
}

/// Arguments of `rmcd ctl`.
#[derive(Debug, Args)]
pub struct CtlArgs {
    /// The request.
    #[arg(value_enum)]
    pub command: CtlCommand,
    /// Robot name.
    #[arg(long, default_value = "arm0")]
    pub robot: String,
}

const STATES: [&str; 3] = ["inactive", "active", "fault"];

fn open(robot: &str) -> Result<SupervisorServices> {
    ipc_types::ports::quiet_iceoryx_logs();
    Ok(SupervisorServices::open(&format!("rmcd-cli-{}", std::process::id()), robot)?)
}

/// The newest status of `robot`, waiting up to `timeout`.
pub fn read_status(robot: &str, timeout: f64) -> Result<DaemonStatus> {
    let sup = open(robot)?;
    let sub = sup.status.subscriber_builder().create().map_err(|e| anyhow!("rmc/{robot}/status: {e:?}"))?;
    let start = Instant::now();
    while start.elapsed().as_secs_f64() < timeout {
        let mut last = None;
        while let Ok(Some(s)) = sub.receive() {
            last = Some(*s);
        }
        if let Some(s) = last {
            return Ok(s);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Err(anyhow!(
        "no status from a daemon for robot '{robot}' within {timeout} s (is `rmcd serve --robot {robot}` running?)"
    ))
}

/// Runs `rmcd status`.
pub fn run_status(a: &StatusArgs) -> Result<()> {
    let s = read_status(&a.robot, a.timeout)?;
    let us = |v: u64| v as f64 / 1000.0;
    let state = STATES[s.state.min(2) as usize];
    let cause = rmcd::serve::safety::FaultCause::from_u32(s.fault_cause).text();
    if a.json {
        println!(
            "{}",
            json!({
                "robot": a.robot, "state": state, "fault_cause": cause, "cycles": s.cycles,
                "deadline_misses": s.deadline_misses, "faults": s.faults, "last_seq": s.last_seq,
                "response_us": {"p50": us(s.response_ns[0]), "p99": us(s.response_ns[1]), "p999": us(s.response_ns[2]), "max": us(s.response_ns[3])},
                "e_norm_rad": if s.e_norm.is_finite() { json!(s.e_norm) } else { json!(null) },
                "envelope_rad": if s.envelope.is_finite() { json!(s.envelope) } else { json!(null) },
                "realtime_granted": s.realtime_granted == 1, "fifo_priority": s.fifo_priority, "cpu": s.cpu, "joints": s.joint_count,
            })
        );
    } else {
        println!("robot {} — {state} (fault cause: {cause})", a.robot);
        println!(
            "  cycles {}, deadline misses {}, faults {}, last seq {}",
            s.cycles, s.deadline_misses, s.faults, s.last_seq
        );
        println!(
            "  response p50 {:.1} µs, p99 {:.1} µs, p99.9 {:.1} µs, max {:.1} µs",
            us(s.response_ns[0]),
            us(s.response_ns[1]),
            us(s.response_ns[2]),
            us(s.response_ns[3])
        );
        if s.e_norm.is_finite() {
            println!("  ‖e‖ {:.6} rad, certified envelope {:.6} rad", s.e_norm, s.envelope);
        } else {
            println!("  ‖e‖ not tracked (no certified envelope for this scenario's gains)");
        }
        println!("  real time granted: {} (SCHED_FIFO {}, CPU {})", s.realtime_granted == 1, s.fifo_priority, s.cpu);
    }
    Ok(())
}

/// Runs `rmcd ctl`: sends the request, then waits for the status to show its effect.
pub fn run_ctl(a: &CtlArgs) -> Result<()> {
    let sup = open(&a.robot)?;
    let publisher = sup.control.publisher_builder().create().map_err(|e| anyhow!("rmc/{}/control: {e:?}", a.robot))?;
    let (code, want) = match a.command {
        CtlCommand::Activate => (1, 1),
        CtlCommand::Deactivate => (2, 0),
        CtlCommand::Reset => (3, 0),
    };
    let sub = sup.status.subscriber_builder().create().map_err(|e| anyhow!("rmc/{}/status: {e:?}", a.robot))?;
    let start = Instant::now();
    let mut sent = 0;
    while start.elapsed() < Duration::from_secs(3) {
        if sent < 10 && start.elapsed() >= Duration::from_millis(200 * sent) {
            publisher
                .send_copy(ControlRequest { stamp_ns: rt::now_ns(), command: code, reserved: 0 })
                .map_err(|e| anyhow!("send: {e:?}"))?;
            sent += 1;
        }
        while let Ok(Some(s)) = sub.receive() {
            if s.state == want && s.stamp_ns > rt::now_ns().saturating_sub(start.elapsed().as_nanos() as u64) {
                println!("robot {}: {}", a.robot, STATES[want as usize]);
                return Ok(());
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Err(anyhow!(
        "robot '{}' did not reach '{}' within 3 s (is the daemon running, and was the request valid in its state?)",
        a.robot,
        STATES[want as usize]
    ))
}
