//! `rmcd status` and `rmcd ctl`: talk to running daemons through their iceoryx2 services.
//!
//! `rmcd status --all` lists every robot whose status service this host's iceoryx2 holds: the
//! daemons of this host and, with `rmcd tunnel` running, those of the other hosts of the site.
//! Status is read-only. Lifecycle requests go to `rmc/<robot>/control` on the daemon's own
//! host; from another host (`rmcd ctl --remote`) to `rmc/<robot>/remote-control`, which a
//! daemon refuses unless it was started with `[service] remote_control = true`.
use anyhow::{Result, anyhow};
use clap::{Args, ValueEnum};
use rmc_ipc_types::ports::{Role, SupervisorServices, open_status, robots_with_status, supervisor_node};
use rmc_ipc_types::{ControlRequest, DaemonStatus};
use rmcd::serve::rt_loop::Request;
use rmcd::serve::safety::Lifecycle;
use serde_json::{Value, json};
use std::time::{Duration, Instant};

/// Arguments of `rmcd status`.
#[derive(Debug, Args)]
pub struct StatusArgs {
    /// Robot name.
    #[arg(long, default_value = "arm0")]
    pub robot: String,
    /// Every robot whose status this host can read: its own daemons and, with the tunnel
    /// (`rmcd tunnel`), those of other hosts. Exit code 1 when one is gone or in fault.
    #[arg(long, conflicts_with = "robot")]
    pub all: bool,
    /// Print JSON (one object; with --all, an array).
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
    /// The robot's daemon runs on another host (reached through the tunnel): send on
    /// rmc/<robot>/remote-control, which it accepts only with [service] remote_control = true.
    #[arg(long)]
    pub remote: bool,
}

/// The name of a status's lifecycle number ([`Lifecycle::from_u32`]).
fn state_name(state: u32) -> &'static str {
    Lifecycle::from_u32(state).name()
}

impl From<CtlCommand> for Request {
    fn from(c: CtlCommand) -> Request {
        match c {
            CtlCommand::Activate => Request::Activate,
            CtlCommand::Deactivate => Request::Deactivate,
            CtlCommand::Reset => Request::Reset,
        }
    }
}

impl CtlCommand {
    /// The state the daemon is in once the request took effect.
    fn target(self) -> Lifecycle {
        match self {
            CtlCommand::Activate => Lifecycle::Active,
            CtlCommand::Deactivate | CtlCommand::Reset => Lifecycle::Inactive,
        }
    }
}

fn node() -> Result<iceoryx2::node::Node<rmc_ipc_types::ports::Ipc>> {
    rmc_ipc_types::ports::quiet_iceoryx_logs();
    Ok(supervisor_node(&format!("rmcd-cli-{}", std::process::id()))?)
}

/// A status as judged by its reader.
#[derive(Debug, Clone, Copy)]
pub struct Reading {
    /// The newest status received.
    pub status: DaemonStatus,
    /// From this host (same boot: the same `CLOCK_MONOTONIC`).
    pub local: bool,
    /// Its daemon is running: a local status younger than [`rmc_ipc_types::STATUS_STALE_NS`], or a
    /// remote one that was seen to update.
    pub fresh: bool,
}

/// Follows one robot's status stream, sample by sample.
#[derive(Debug)]
struct Follower {
    me: [u8; 16],
    first_remote_stamp: Option<u64>,
    last: Option<Reading>,
}

impl Follower {
    fn new(me: [u8; 16]) -> Follower {
        Follower { me, first_remote_stamp: None, last: None }
    }
    /// Takes one sample; returns true once the reading is final (a fresh status, or a local one
    /// that is stale: a running daemon's history sample is at most 100 ms old).
    fn take(&mut self, s: DaemonStatus, now_ns: u64) -> bool {
        let local = s.boot_id == self.me && s.boot_id != [0; 16];
        let fresh = if local {
            now_ns.saturating_sub(s.stamp_ns) <= rmc_ipc_types::STATUS_STALE_NS
        } else {
            // Another host's clock: alive when its stamps move.
            match self.first_remote_stamp {
                None => {
                    self.first_remote_stamp = Some(s.stamp_ns);
                    false
                }
                Some(f) => f != s.stamp_ns,
            }
        };
        self.last = Some(Reading { status: s, local, fresh });
        fresh || local
    }
}

/// Why a reading is not fresh, for the user.
fn not_fresh(robot: &str, r: &Reading, timeout: f64) -> String {
    let s = &r.status;
    if r.local {
        format!(
            "the last status of robot '{robot}' is {:.1} s old (from rmcd pid {}): its daemon is not running, or hangs",
            rmc_rt::now_ns().saturating_sub(s.stamp_ns) as f64 * 1e-9,
            s.pid
        )
    } else {
        format!(
            "the status of robot '{robot}' from host {} (rmcd pid {} there) did not change within {timeout} s: its daemon is not running or hangs, or the tunnel is down",
            s.host_name(),
            s.pid
        )
    }
}

/// Reads the statuses of `robots` at once, waiting up to `timeout` for each to be decided; the
/// last reading of each (`None`: no status at all).
pub fn read_statuses(robots: &[String], timeout: f64) -> Result<Vec<Option<Reading>>> {
    let node = node()?;
    let (me, _) = rmcd::serve::host_identity();
    let mut subs = Vec::new();
    for r in robots {
        let svc = open_status(&node, r, Role::Client)?;
        let sub = svc.subscriber_builder().create().map_err(|e| anyhow!("rmc/{r}/status: {e:?}"))?;
        subs.push((svc, sub, Follower::new(me), false));
    }
    let start = Instant::now();
    loop {
        for (_, sub, f, done) in subs.iter_mut().filter(|s| !s.3) {
            while let Ok(Some(s)) = sub.receive() {
                if f.take(*s, rmc_rt::now_ns()) {
                    *done = true;
                }
            }
        }
        if subs.iter().all(|s| s.3) || start.elapsed().as_secs_f64() >= timeout {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Ok(subs.into_iter().map(|(_, _, f, _)| f.last).collect())
}

/// The newest status of `robot` from a running daemon, waiting up to `timeout`. The status
/// service keeps its last sample for late readers, so a daemon that died leaves one behind: a
/// local status older than [`rmc_ipc_types::STATUS_STALE_NS`] is not taken, nor a remote one that
/// does not change, and the error says so and names the process that published it.
pub fn read_status(robot: &str, timeout: f64) -> Result<Reading> {
    let r = read_statuses(&[robot.to_string()], timeout)?.pop().flatten();
    match r {
        Some(r) if r.fresh => Ok(r),
        Some(r) => Err(anyhow!(not_fresh(robot, &r, timeout))),
        None => Err(anyhow!(
            "no status from a daemon for robot '{robot}' within {timeout} s (is `rmcd serve --robot {robot}` running?)"
        )),
    }
}

fn opt(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

/// The JSON object of a status.
fn status_json(robot: &str, r: &Reading) -> Value {
    let s = &r.status;
    let us = |v: u64| v as f64 / 1000.0;
    json!({
        "robot": robot, "host": s.host_name(), "local": r.local, "fresh": r.fresh,
        "state": state_name(s.state),
        "fault_cause": rmcd::serve::safety::FaultCause::from_u32(s.fault_cause).text(), "cycles": s.cycles,
        "deadline_misses": s.deadline_misses, "faults": s.faults, "last_seq": s.last_seq,
        "response_us": {"p50": us(s.response_ns[0]), "p99": us(s.response_ns[1]), "p999": us(s.response_ns[2]), "max": us(s.response_ns[3])},
        "e_norm_rad": opt(s.e_norm), "envelope_rad": opt(s.envelope),
        "realtime_granted": s.realtime_granted == 1, "fifo_priority": s.fifo_priority, "cpu": s.cpu, "joints": s.joint_count,
        "remote_control": s.remote_control == 1, "remote_requests_refused": s.remote_refused,
        "pid": s.pid,
        "age_ms": if r.local { json!(rmc_rt::now_ns().saturating_sub(s.stamp_ns) as f64 * 1e-6) } else { Value::Null },
    })
}

/// Runs `rmcd status`. `Ok(false)` (exit 1): with `--all`, a robot is gone or in fault, or
/// there is none.
pub fn run_status(a: &StatusArgs) -> Result<bool> {
    if a.all {
        return run_all(a);
    }
    let r = read_status(&a.robot, a.timeout)?;
    let s = &r.status;
    let us = |v: u64| v as f64 / 1000.0;
    let state = state_name(s.state);
    let cause = rmcd::serve::safety::FaultCause::from_u32(s.fault_cause).text();
    if a.json {
        println!("{}", status_json(&a.robot, &r));
    } else {
        let host = if r.local { String::new() } else { format!(" on host {}", s.host_name()) };
        println!("robot {}{host} — {state} (fault cause: {cause})", a.robot);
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
        println!(
            "  remote control: {}",
            if s.remote_control == 1 { "accepted" } else { "refused (read-only from other hosts)" }
        );
    }
    Ok(true)
}

/// One line of the fleet table.
fn table_line(robot: &str, r: &Reading) -> String {
    let s = &r.status;
    let e = |x: f64| if x.is_finite() { format!("{x:.2e}") } else { "-".into() };
    let state = if r.fresh { state_name(s.state).to_string() } else { "gone".to_string() };
    format!(
        "{robot:<24} {:<16} {state:<9} {:>10} {:>7} {:>6} {:>9} {:>9} {:>9.1} {:<3} {:>7}",
        s.host_name(),
        s.cycles,
        s.deadline_misses,
        s.faults,
        e(s.e_norm),
        e(s.envelope),
        s.response_ns[1] as f64 / 1000.0,
        if s.realtime_granted == 1 { "yes" } else { "no" },
        s.pid
    )
}

fn run_all(a: &StatusArgs) -> Result<bool> {
    rmc_ipc_types::ports::quiet_iceoryx_logs();
    let robots = robots_with_status()?;
    let readings = read_statuses(&robots, a.timeout)?;
    let mut ok = !robots.is_empty();
    let mut rows = Vec::new();
    let mut lines = Vec::new();
    let mut notes = Vec::new();
    for (robot, r) in robots.iter().zip(&readings) {
        match r {
            Some(r) => {
                ok &= r.fresh && r.status.state != 2;
                rows.push(status_json(robot, r));
                lines.push(table_line(robot, r));
                if !r.fresh {
                    notes.push(format!("  {robot}: {}", not_fresh(robot, r, a.timeout)));
                }
            }
            None => {
                ok = false;
                rows.push(json!({"robot": robot, "fresh": false, "state": null}));
                lines.push(format!(
                    "{robot:<24} {:<16} {:<9} (no status: its daemon died, or has not published yet)",
                    "?", "gone"
                ));
            }
        }
    }
    if a.json {
        println!("{}", Value::Array(rows));
    } else if robots.is_empty() {
        println!("no rmcd status on this host (no rmc/<robot>/status service; with the tunnel, none from other hosts)");
    } else {
        println!(
            "{:<24} {:<16} {:<9} {:>10} {:>7} {:>6} {:>9} {:>9} {:>9} {:<3} {:>7}",
            "ROBOT", "HOST", "STATE", "CYCLES", "MISSES", "FAULTS", "‖e‖ rad", "ENVELOPE", "p99 µs", "RT", "PID"
        );
        for l in &lines {
            println!("{l}");
        }
        for n in &notes {
            println!("{n}");
        }
    }
    Ok(ok)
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

/// Runs `rmcd ctl`: checks that the request applies to the daemon's current state (and, for a
/// daemon on another host, that `--remote` was given and the daemon accepts remote requests),
/// sends it, then waits for the status to show its effect. `Ok(false)` (exit 1): the request
/// does not apply or would be refused, said why.
pub fn run_ctl(a: &CtlArgs) -> Result<bool> {
    let now = read_status(&a.robot, 2.0)?;
    let code = Request::from(a.command).as_u32();
    let want = a.command.target();
    if !now.local && !a.remote {
        rmcd::log_error!(
            "robot '{}' runs on host {}: a request from here goes with `rmcd ctl --remote` (and its daemon must allow it)",
            a.robot,
            now.status.host_name()
        );
        return Ok(false);
    }
    if a.remote && now.status.remote_control != 1 {
        rmcd::log_error!(
            "robot '{}' (host {}) refuses lifecycle requests from other hosts: its daemon runs without [service] remote_control = true",
            a.robot,
            now.status.host_name()
        );
        return Ok(false);
    }
    match applies(a.command, now.status.state) {
        Ok(true) => {}
        Ok(false) => {
            println!("robot {}: {} (already)", a.robot, want.name());
            return Ok(true);
        }
        Err(why) => {
            rmcd::log_error!("robot '{}' is {}: {why}", a.robot, state_name(now.status.state));
            return Ok(false);
        }
    }
    rmc_ipc_types::ports::quiet_iceoryx_logs();
    let sup = SupervisorServices::open_as(&format!("rmcd-cli-{}", std::process::id()), &a.robot, Role::Client)?;
    let (port, service) = if a.remote { (&sup.remote_control, "remote-control") } else { (&sup.control, "control") };
    use iceoryx2::service::port_factory::PortFactory as _;
    let publisher = port.publisher_builder().create().map_err(|e| {
        anyhow!(
            "rmc/{}/{service}: {e:?} ({} of {} publishers taken)",
            a.robot,
            port.dynamic_config().number_of_publishers(),
            port.static_config().max_publishers()
        )
    })?;
    let sub = sup.status.subscriber_builder().create().map_err(|e| anyhow!("rmc/{}/status: {e:?}", a.robot))?;
    let start = Instant::now();
    let mut seen_stamp = now.status.stamp_ns;
    let mut sent = 0;
    // A remote status updates on the other host's clock: wait for newer stamps, not a time.
    let limit = if a.remote { Duration::from_secs(6) } else { Duration::from_secs(3) };
    while start.elapsed() < limit {
        if sent < 10 && start.elapsed() >= Duration::from_millis(200 * sent) {
            publisher
                .send_copy(ControlRequest { stamp_ns: rmc_rt::now_ns(), command: code, reserved: 0 })
                .map_err(|e| anyhow!("send: {e:?}"))?;
            sent += 1;
        }
        while let Ok(Some(s)) = sub.receive() {
            if s.stamp_ns > seen_stamp && s.state == want as u32 {
                println!("robot {}: {}", a.robot, want.name());
                return Ok(true);
            }
            seen_stamp = seen_stamp.max(s.stamp_ns);
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Err(anyhow!(
        "robot '{}' did not reach '{}' within {} s (the daemon answers requests only while states flow: is the plant running?)",
        a.robot,
        want.name(),
        limit.as_secs()
    ))
}

#[cfg(test)]
mod tests {
    use super::{CtlCommand, Follower, applies};
    use rmc_ipc_types::DaemonStatus;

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

    #[test]
    fn local_statuses_age_by_the_clock_and_remote_ones_by_their_updates() {
        let me = [7u8; 16];
        let now = 50_000_000_000;
        let local = |stamp| DaemonStatus { boot_id: me, stamp_ns: stamp, ..Default::default() };
        let mut f = Follower::new(me);
        assert!(f.take(local(now - 100_000_000), now) && f.last.unwrap().fresh, "100 ms old: running");
        let mut f = Follower::new(me);
        assert!(f.take(local(now - 3_000_000_000), now), "a stale local status is final at once");
        assert!(!f.last.unwrap().fresh);
        // Another host: its stamps are on its own clock, meaningless here.
        let remote = |stamp| DaemonStatus { boot_id: [9; 16], stamp_ns: stamp, ..Default::default() };
        let mut f = Follower::new(me);
        assert!(!f.take(remote(1), now), "one sample says nothing");
        assert!(!f.take(remote(1), now), "the same sample again: not updating");
        assert!(f.take(remote(2), now) && f.last.unwrap().fresh && !f.last.unwrap().local);
        // A status without a boot id is never taken for this host's.
        let mut f = Follower::new([0; 16]);
        assert!(!f.take(DaemonStatus { stamp_ns: now, ..Default::default() }, now));
    }
}
