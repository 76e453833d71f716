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

/// The newest status of `robot` from a running daemon, waiting up to `timeout`. The status
/// service keeps its last sample for late readers, so a daemon that died leaves one behind:
/// a status older than [`ipc_types::STATUS_STALE_NS`] is not taken, and if that is all there
/// is the error says how old it is and which process published it.
pub fn read_status(robot: &str, timeout: f64) -> Result<DaemonStatus> {
    let sup = open(robot)?;
    let sub = sup.status.subscriber_builder().create().map_err(|e| anyhow!("rmc/{robot}/status: {e:?}"))?;
    let start = Instant::now();
    let mut stale: Option<DaemonStatus> = None;
    loop {
        let mut last = None;
        while let Ok(Some(s)) = sub.receive() {
            last = Some(*s);
        }
        if let Some(s) = last {
            if rt::now_ns().saturating_sub(s.stamp_ns) <= ipc_types::STATUS_STALE_NS {
                return Ok(s);
            }
            stale = Some(s);
        }
        if start.elapsed().as_secs_f64() >= timeout {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Err(match stale {
        Some(s) => anyhow!(
            "the last status of robot '{robot}' is {:.1} s old (from rmcd pid {}): its daemon is not running, or hangs",
            rt::now_ns().saturating_sub(s.stamp_ns) as f64 * 1e-9,
            s.pid
        ),
        None => anyhow!(
            "no status from a daemon for robot '{robot}' within {timeout} s (is `rmcd serve --robot {robot}` running?)"
        ),
    })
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
                "pid": s.pid, "age_ms": rt::now_ns().saturating_sub(s.stamp_ns) as f64 * 1e-6,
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

/// Whether `command` applies to a daemon in `state` (0 inactive, 1 active, 2 fault): `Ok(true)`
/// send it, `Ok(false)` nothing to do (already there), `Err(why)` it does not apply.
fn applies(command: CtlCommand, state: u32) -> std::result::Result<bool, &'static str> {
    match (command, state) {
        (CtlCommand::Activate, 0) | (CtlCommand::Deactivate, 1) | (CtlCommand::Reset, 2) => Ok(true),
        (CtlCommand::Activate, 1) | (CtlCommand::Deactivate, 0) => Ok(false),
        (CtlCommand::Activate | CtlCommand::Deactivate, _) => Err("it is in fault: `rmcd ctl reset` first"),
        (CtlCommand::Reset, _) => Err("it is not in fault: nothing to reset"),
    }
}

/// Runs `rmcd ctl`: checks that the request applies to the daemon's current state, sends it,
/// then waits for the status to show its effect. `Ok(false)` (exit 1): the request does not
/// apply (e.g. `reset` outside a fault), said why.
pub fn run_ctl(a: &CtlArgs) -> Result<bool> {
    let now = read_status(&a.robot, 2.0)?;
    let (code, want) = match a.command {
        CtlCommand::Activate => (1, 1),
        CtlCommand::Deactivate => (2, 0),
        CtlCommand::Reset => (3, 0),
    };
    match applies(a.command, now.state) {
        Ok(true) => {}
        Ok(false) => {
            println!("robot {}: {} (already)", a.robot, STATES[want as usize]);
            return Ok(true);
        }
        Err(why) => {
            rmcd::log_error!("robot '{}' is {}: {why}", a.robot, STATES[now.state.min(2) as usize]);
            return Ok(false);
        }
    }
    let sup = open(&a.robot)?;
    let publisher = sup.control.publisher_builder().create().map_err(|e| anyhow!("rmc/{}/control: {e:?}", a.robot))?;
    let sub = sup.status.subscriber_builder().create().map_err(|e| anyhow!("rmc/{}/status: {e:?}", a.robot))?;
    let start = Instant::now();
    let sent_at = rt::now_ns();
    let mut sent = 0;
    while start.elapsed() < Duration::from_secs(3) {
        if sent < 10 && start.elapsed() >= Duration::from_millis(200 * sent) {
            publisher
                .send_copy(ControlRequest { stamp_ns: rt::now_ns(), command: code, reserved: 0 })
                .map_err(|e| anyhow!("send: {e:?}"))?;
            sent += 1;
        }
        while let Ok(Some(s)) = sub.receive() {
            if s.state == want && s.stamp_ns > sent_at {
                println!("robot {}: {}", a.robot, STATES[want as usize]);
                return Ok(true);
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Err(anyhow!(
        "robot '{}' did not reach '{}' within 3 s (the daemon answers requests only while states flow: is the plant running?)",
        a.robot,
        STATES[want as usize]
    ))
}

#[cfg(test)]
mod tests {
    use super::{CtlCommand, applies};

    #[test]
    fn requests_apply_to_their_states_only() {
        assert_eq!(applies(CtlCommand::Activate, 0), Ok(true));
        assert_eq!(applies(CtlCommand::Activate, 1), Ok(false));
        assert!(applies(CtlCommand::Activate, 2).is_err());
        assert_eq!(applies(CtlCommand::Deactivate, 1), Ok(true));
        assert_eq!(applies(CtlCommand::Deactivate, 0), Ok(false));
        assert!(applies(CtlCommand::Deactivate, 2).is_err());
        assert_eq!(applies(CtlCommand::Reset, 2), Ok(true));
        assert!(applies(CtlCommand::Reset, 0).is_err() && applies(CtlCommand::Reset, 1).is_err());
    }
}
