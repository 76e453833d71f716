//! One demo run: `rmc-sim` and `rmcd serve` as two processes over iceoryx2, a progress line
//! fed by the daemon's 10 Hz status, and a clean stop (SIGTERM to the daemon as soon as the
//! plant has played its duration).
use anyhow::{Context, Result, anyhow, bail};
use rmc_ipc_types::DaemonStatus;
use rmc_ipc_types::ports::SupervisorServices;
use rmc_summary::{ServeSummary, SimSummary};
use serde_json::Value;
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// What to run.
#[derive(Debug, Clone)]
pub struct PairOptions {
    /// Scenario file (none: the built-in default).
    pub config: Option<PathBuf>,
    /// `--law` of `rmcd serve`.
    pub law: String,
    /// Plant time to play (s).
    pub duration_s: f64,
    /// Output folder of this run; `serve/` and `plant/` go below it.
    pub dir: PathBuf,
    /// Robot name (unique per run, so that a running service is never disturbed).
    pub robot: String,
    /// Control period (s), for the progress line.
    pub period_s: f64,
    /// Extra arguments for `rmcd serve` (wait strategy, trigger…).
    pub serve_args: Vec<String>,
    /// Seed of the plant (none: the scenario's).
    pub seed: Option<u64>,
    /// No progress line.
    pub quiet: bool,
    /// `--mode` of rmc-sim: `realtime` (the demo) or `lockstep`.
    pub mode: String,
    /// Extra arguments for rmc-sim.
    pub sim_args: Vec<String>,
    /// The rmcd binary (none: `rmcd` next to the running `rmc`, else on `PATH`).
    pub rmcd: Option<PathBuf>,
    /// CPU for the plant (none: CPU 0 when there are two or more).
    pub sim_cpu: Option<usize>,
    /// Record every cycle (rmcd's cycles.csv, rmc-sim's truth.csv); off for throughput runs,
    /// where the writers would compete with two spinning loops for two CPUs.
    pub record: bool,
}

impl PairOptions {
    /// A real-time run of `law` for `duration_s` into `dir`, everything else by default.
    pub fn new(robot: &str, law: &str, duration_s: f64, dir: &Path, period_s: f64) -> Self {
        Self {
            config: None,
            law: law.into(),
            duration_s,
            dir: dir.to_path_buf(),
            robot: robot.into(),
            period_s,
            serve_args: Vec::new(),
            seed: None,
            quiet: true,
            mode: "realtime".into(),
            sim_args: Vec::new(),
            rmcd: None,
            sim_cpu: None,
            record: true,
        }
    }
}

/// Resident and peak resident memory of a process (kB), from `/proc/<pid>/status`.
pub fn memory_kb(pid: u32) -> Option<(u64, u64)> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let field = |name: &str| {
        text.lines()
            .find(|l| l.starts_with(name))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|v| v.parse().ok())
    };
    Some((field("VmRSS:")?, field("VmHWM:")?))
}

/// What the two processes reported.
#[derive(Debug, Clone)]
pub struct PairOutcome {
    /// `serve-summary.json` of the daemon.
    pub serve: ServeSummary,
    /// `sim-summary.json` of the plant.
    pub sim: SimSummary,
    /// The run was cut short by SIGINT/SIGTERM of the demo.
    pub interrupted: bool,
    /// Wall time of the run (s).
    pub wall_s: f64,
    /// Resident memory (kB) of rmcd at its first sample after READY and at the end, and its
    /// peak.
    pub serve_rss_kb: (u64, u64, u64),
    /// The same for rmc-sim.
    pub sim_rss_kb: (u64, u64, u64),
}

/// Finds a sibling binary of the running `rmc` (same target folder), else on `PATH`.
pub fn find_binary(name: &str) -> Result<PathBuf> {
    rmcd::sibling::find_binary(name).ok_or_else(|| {
        anyhow!(
            "{name} not found next to rmc nor on PATH; build the three binaries: `cargo build --release -p rmcd -p rmc-plant-sim -p rmc-harness` (then run ./target/release/rmc demo)"
        )
    })
}

/// Kills (SIGKILL) the children still running when dropped: an error in the demo never leaves
/// a daemon or a plant behind.
struct Children(Vec<(&'static str, Child)>);

impl Drop for Children {
    fn drop(&mut self) {
        for (_, c) in &mut self.0 {
            if let Ok(None) = c.try_wait() {
                let _ = c.kill();
                let _ = c.wait();
            }
        }
    }
}

fn signal(c: &Child, sig: i32) {
    // SAFETY: kill(2) on the pid of a child we have not reaped yet.
    unsafe {
        libc::kill(c.id() as i32, sig);
    }
}

fn log_tail(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let lines: Vec<&str> = text.lines().collect();
    let tail = lines[lines.len().saturating_sub(8)..].join("\n  ");
    if tail.is_empty() { String::new() } else { format!("; its log ({}):\n  {tail}", path.display()) }
}

impl PairOutcome {
    /// The daemon's summary as JSON (for reports that pass parts of it on).
    pub fn serve_json(&self) -> Value {
        serde_json::to_value(&self.serve).unwrap_or(Value::Null)
    }

    /// The plant's summary as JSON.
    pub fn sim_json(&self) -> Value {
        serde_json::to_value(&self.sim).unwrap_or(Value::Null)
    }
}

/// A summary file of one of the processes.
fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| format!("{}: not the JSON summary expected", path.display()))
}

/// The progress line: a bar over plant time and the daemon's live figures.
fn progress_line(label: &str, done_s: f64, total_s: f64, st: Option<&DaemonStatus>) -> String {
    let frac = (done_s / total_s).clamp(0.0, 1.0);
    let width = 24;
    let full = (frac * width as f64).round() as usize;
    let bar: String = "█".repeat(full) + &"░".repeat(width - full);
    let mut s = format!("{label} ▕{bar}▏ {done_s:5.1}/{total_s:.1} s");
    match st {
        None => s += "  waiting for the daemon (certificate, ports)…",
        Some(st) => {
            let state = rmcd::serve::safety::Lifecycle::ALL.get(st.state as usize).map_or("?", |l| l.name());
            s += &format!("  cycles {}  misses {}  {state}", st.cycles, st.deadline_misses);
            if st.e_norm.is_finite() {
                s += &format!("  ‖e‖ {:.2e} rad", st.e_norm);
            }
            if st.envelope.is_finite() {
                s += &format!(" (envelope {:.2e} rad)", st.envelope);
            }
            s += &format!("  response p99 {:.0} µs", st.response_ns[1] as f64 / 1000.0);
        }
    }
    s
}

/// Runs the pair once and returns both summaries. `stop` (SIGINT/SIGTERM of the demo) ends the
/// run early, still cleanly: the daemon starts first and says READY=1, then the plant; the
/// plant's end stops the daemon (SIGTERM), and both summaries are read back.
pub fn run_pair(o: &PairOptions, label: &str, stop: &Arc<AtomicBool>) -> Result<PairOutcome> {
    let rmcd = match &o.rmcd {
        Some(p) => p.clone(),
        None => find_binary("rmcd")?,
    };
    let sim_bin = find_binary("rmc-sim")?;
    let serve_dir = o.dir.join("serve");
    let plant_dir = o.dir.join("plant");
    for d in [&serve_dir, &plant_dir] {
        if d.exists() {
            std::fs::remove_dir_all(d).with_context(|| format!("clearing {}", d.display()))?;
        }
        std::fs::create_dir_all(d).with_context(|| format!("creating {}", d.display()))?;
    }
    let serve_log = serve_dir.join("rmcd.log");
    let sim_log = plant_dir.join("rmc-sim.log");
    let file = |p: &Path| std::fs::File::create(p).with_context(|| format!("creating {}", p.display()));
    let (mut serve, mut sim) = commands(o, &rmcd, &sim_bin, &serve_dir, &plant_dir);
    let mut children = Children(Vec::new());
    let start = Instant::now();
    // The daemon says READY=1 (sd_notify, as to systemd) once its law, certificate and ports are
    // up; the plant starts then, so a slow start (a 7-joint certificate in a debug build) never
    // races the plant's connect timeout.
    let notify_path = serve_dir.join("notify.sock");
    let notify = std::os::unix::net::UnixDatagram::bind(&notify_path)
        .with_context(|| format!("creating {}", notify_path.display()))?;
    notify.set_read_timeout(Some(Duration::from_millis(100)))?;
    serve.env("NOTIFY_SOCKET", &notify_path).env_remove("WATCHDOG_USEC");
    let daemon = serve
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(file(&serve_log)?)
        .spawn()
        .with_context(|| format!("starting {}", rmcd.display()))?;
    children.0.push(("rmcd serve", daemon));
    wait_ready(&mut children, &notify, o, label, start, stop, &serve_log)?;
    drop(notify);
    let _ = std::fs::remove_file(&notify_path);
    let plant = sim
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(file(&sim_log)?)
        .spawn()
        .with_context(|| format!("starting {}", sim_bin.display()))?;
    children.0.push(("rmc-sim", plant));
    let w = watch(&mut children, o, label, stop, &serve_log)?;
    let serve_code = stop_daemon(&mut children, &serve_log)?;
    if w.tty {
        eprintln!();
    }
    let wall_s = start.elapsed().as_secs_f64();
    check_exits(o, w.sim_code, w.interrupted, serve_code, &serve_log, &sim_log)?;
    Ok(PairOutcome {
        serve: read_json(&serve_dir.join("serve-summary.json"))?,
        sim: read_json(&plant_dir.join("sim-summary.json"))?,
        interrupted: w.interrupted,
        wall_s,
        serve_rss_kb: w.serve_mem,
        sim_rss_kb: w.sim_mem,
    })
}

/// The two command lines: `rmcd serve` and `rmc-sim`, with the options' robot, law, duration,
/// recording, scenario, seed, CPUs and extra arguments.
fn commands(o: &PairOptions, rmcd: &Path, sim_bin: &Path, serve_dir: &Path, plant_dir: &Path) -> (Command, Command) {
    let mut serve = Command::new(rmcd);
    serve.arg("serve").args(["--robot", &o.robot, "--law", &o.law, "--quiet"]).arg("--out").arg(serve_dir);
    serve.args(&o.serve_args);
    let mut sim = Command::new(sim_bin);
    sim.args(["--robot", &o.robot, "--mode", &o.mode, "--quiet", "--connect-timeout", "60"])
        .args(["--duration", &o.duration_s.to_string()])
        .arg("--summary")
        .arg(plant_dir.join("sim-summary.json"));
    if o.record {
        sim.arg("--record").arg(plant_dir);
    } else {
        serve.arg("--no-record");
    }
    if let Some(c) = &o.config {
        serve.arg("--config").arg(c);
        sim.arg("--config").arg(c);
    }
    if let Some(seed) = o.seed {
        sim.args(["--seed", &seed.to_string()]);
    }
    // The plant on the first CPU under SCHED_FIFO 70, the daemon's control thread (by default)
    // on the last one at 80: as a driver and a controller would share a two-core box.
    let cpus = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    sim.args(["--fifo", "70"]);
    match o.sim_cpu {
        Some(c) => {
            sim.args(["--cpu", &c.to_string()]);
        }
        None if cpus >= 2 => {
            sim.args(["--cpu", "0"]);
        }
        None => {}
    }
    sim.args(&o.sim_args);
    (serve, sim)
}

/// Waits for the daemon's READY=1 on `notify`; an error when it ends first or `stop` is set.
fn wait_ready(
    children: &mut Children,
    notify: &std::os::unix::net::UnixDatagram,
    o: &PairOptions,
    label: &str,
    start: Instant,
    stop: &Arc<AtomicBool>,
    serve_log: &Path,
) -> Result<()> {
    let mut buf = [0u8; 512];
    let mut told = false;
    loop {
        if let Ok(n) = notify.recv(&mut buf)
            && String::from_utf8_lossy(&buf[..n]).lines().any(|l| l == "READY=1")
        {
            break;
        }
        if let Some(status) = children.0[0].1.try_wait()? {
            bail!("rmcd serve ended before it was ready (exit status {status}){}", log_tail(serve_log));
        }
        if stop.load(Ordering::Relaxed) {
            bail!("interrupted while rmcd serve was starting");
        }
        if !o.quiet && !told && start.elapsed() > Duration::from_secs(2) {
            eprintln!(
                "{label} waiting for rmcd serve to be ready (it computes the law's table and certificate first) …"
            );
            told = true;
        }
    }
    Ok(())
}

/// What the supervision of the running pair saw.
struct Watched {
    sim_code: std::process::ExitStatus,
    interrupted: bool,
    serve_mem: (u64, u64, u64),
    sim_mem: (u64, u64, u64),
    tty: bool,
}

/// Supervises the pair until the plant ends: forwards `stop` to the plant (SIGTERM), follows the
/// daemon's status for the progress line, samples both processes' memory.
fn watch(
    children: &mut Children,
    o: &PairOptions,
    label: &str,
    stop: &Arc<AtomicBool>,
    serve_log: &Path,
) -> Result<Watched> {
    rmc_ipc_types::ports::quiet_iceoryx_logs();
    let sup = SupervisorServices::open(&format!("rmcd-demo-{}", std::process::id()), &o.robot)?;
    let status_sub = sup.status.subscriber_builder().create().map_err(|e| anyhow!("rmc/{}/status: {e:?}", o.robot))?;
    let tty = std::io::stderr().is_terminal() && !o.quiet;
    let mut last_status: Option<DaemonStatus> = None;
    let mut next_line = 0.0;
    let mut interrupted = false;
    let mut sim_code = None;
    let (mut serve_mem, mut sim_mem) = ((0, 0, 0), (0, 0, 0));
    let sample = |pid: u32, m: &mut (u64, u64, u64)| {
        if let Some((rss, hwm)) = memory_kb(pid) {
            if m.0 == 0 {
                m.0 = rss;
            }
            m.1 = rss;
            m.2 = m.2.max(hwm);
        }
    };
    while sim_code.is_none() {
        if stop.load(Ordering::Relaxed) && !interrupted {
            interrupted = true;
            signal(&children.0[1].1, libc::SIGTERM);
        }
        if let Some(status) = children.0[1].1.try_wait()? {
            sim_code = Some(status);
            break;
        }
        if let Some(status) = children.0[0].1.try_wait()? {
            bail!("rmcd serve ended before the plant (exit status {status}){}", log_tail(serve_log));
        }
        while let Ok(Some(s)) = status_sub.receive() {
            last_status = Some(*s);
        }
        if last_status.is_some() {
            sample(children.0[0].1.id(), &mut serve_mem);
            sample(children.0[1].1.id(), &mut sim_mem);
        }
        let done = last_status.as_ref().map(|s| (s.last_seq + 1) as f64 * o.period_s).unwrap_or(0.0);
        if !o.quiet {
            let line = progress_line(label, done.min(o.duration_s), o.duration_s, last_status.as_ref());
            if tty {
                eprint!("\r\x1b[2K{line}");
                let _ = std::io::stderr().flush();
            } else if done >= next_line {
                eprintln!("{line}");
                next_line += (o.duration_s / 10.0).max(1.0);
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let sim_code = sim_code.expect("loop ends with the plant's status");
    Ok(Watched { sim_code, interrupted, serve_mem, sim_mem, tty })
}

/// Stops the daemon (SIGTERM) now that the plant is done, before it calls the silence a
/// stale-state fault; its exit status, or an error after 15 s.
fn stop_daemon(children: &mut Children, serve_log: &Path) -> Result<std::process::ExitStatus> {
    signal(&children.0[0].1, libc::SIGTERM);
    let deadline = Instant::now() + Duration::from_secs(15);
    let code = loop {
        if let Some(s) = children.0[0].1.try_wait()? {
            break s;
        }
        if Instant::now() > deadline {
            bail!("rmcd serve did not stop within 15 s of SIGTERM{}", log_tail(serve_log));
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    Ok(code)
}

/// An error naming the process that failed, with its log's tail (an interrupted plant's exit
/// is not a failure).
fn check_exits(
    o: &PairOptions,
    sim_code: std::process::ExitStatus,
    interrupted: bool,
    serve_code: std::process::ExitStatus,
    serve_log: &Path,
    sim_log: &Path,
) -> Result<()> {
    if !sim_code.success() && !interrupted {
        let why = match sim_code.code() {
            Some(4) => " — no controller connected within 60 s".to_string(),
            Some(3) => format!(" — another plant already publishes rmc/{}/state", o.robot),
            _ => String::new(),
        };
        bail!("rmc-sim failed (exit status {sim_code}){why}{}", log_tail(sim_log));
    }
    if !serve_code.success() {
        bail!("rmcd serve failed (exit status {serve_code}){}", log_tail(serve_log));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn progress_line_says_units_and_state() {
        let l = progress_line("[demo]", 5.0, 20.0, None);
        assert!(l.contains(" 5.0/20.0 s") && l.contains("waiting"), "{l}");
        let st = DaemonStatus {
            stamp_ns: 0,
            cycles: 5000,
            deadline_misses: 2,
            faults: 0,
            last_seq: 4999,
            response_ns: [10_000, 80_000, 200_000, 900_000],
            e_norm: 1.5e-3,
            envelope: 0.1,
            state: 1,
            fault_cause: 0,
            fifo_priority: 80,
            cpu: 1,
            realtime_granted: 1,
            joint_count: 2,
            pid: 42,
            ..DaemonStatus::default()
        };
        let l = progress_line("[demo]", 5.0, 20.0, Some(&st));
        for want in ["cycles 5000", "misses 2", "active", "1.50e-3 rad", "envelope 1.00e-1 rad", "p99 80 µs", "██████"]
        {
            assert!(l.contains(want), "{want} in {l}");
        }
    }
}
