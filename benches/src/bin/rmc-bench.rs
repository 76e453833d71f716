//! `rmc-bench`: how close to the machine's floors is rmc, and how does its cost grow?
//!
//! Runs back to back, on the same CPUs and priorities and with rmc's own message types: the
//! iceoryx2 ping-pong floor per wait strategy, a unix-socket ping-pong, cyclictest; then
//! `rmc-sim` + `rmcd serve` in real time (1 kHz and 10 kHz; every wait strategy, event and
//! periodic trigger) and in lockstep; then the scaling questions. Prints one table per
//! question with rmc/floor ratios and writes `bench-summary.json`, `.hgrm` files and PNGs.
use anyhow::{Context, Result, anyhow};
use clap::{Parser, Subcommand};
use hdrhistogram::Histogram;
use rmc_benches::floors::{self, FloorRun, PingWait, Wait};
use rmc_benches::summary::{
    self, BenchSummary, Cyclictest, FloorFigures, Floors, JointsRun, KEYS, Lockstep, LockstepRun, Machine, MissShare,
    PairsRun, Percentiles, PhysicalFloor, RateSummary, Ratios, RunFigures, Stalls, Target, Window,
};
use rmc_benches::{cyclictest, scaling};
use rmc_harness::demo::pair::{self, PairOptions, PairOutcome};
use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// rmc-bench — rmc's latency and throughput against the machine's floors, measured in one run.
#[derive(Debug, Parser)]
#[command(name = "rmc-bench", version, about, long_about = None)]
struct Args {
    #[command(subcommand)]
    peer: Option<Peer>,
    /// Under a minute (CI): 1 kHz only, 2 s per measurement, fewer variants.
    #[arg(long)]
    quick: bool,
    /// Seconds per real-time measurement (default 10, quick 2).
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
    /// Output folder.
    #[arg(long, default_value = "out/bench", value_name = "DIR")]
    out: PathBuf,
    /// CPU of the daemon's control thread, the pong and cyclictest (default: the last CPU).
    #[arg(long)]
    cpu: Option<usize>,
    /// CPU of the plant and the ping (default: CPU 0).
    #[arg(long)]
    plant_cpu: Option<usize>,
    /// SCHED_FIFO priority of the daemon side (the plant side gets 10 less).
    #[arg(long, default_value_t = 80)]
    priority: u8,
    /// Skip the in-process scaling measurements.
    #[arg(long)]
    no_scaling: bool,
    /// Also run the pair and cyclictest side by side for this long at 1 kHz (s) and compare
    /// rmc's misses with the host's stalls in the same window.
    #[arg(long, value_name = "S")]
    window: Option<f64>,
}

#[derive(Debug, Subcommand)]
enum Peer {
    /// (internal) The answering side of the iceoryx2 ping-pong.
    #[command(name = "__pong", hide = true)]
    Pong {
        #[arg(long)]
        robot: String,
        #[arg(long)]
        wait: String,
        #[arg(long)]
        period_ns: u64,
        #[arg(long)]
        cpu: Option<usize>,
        #[arg(long)]
        priority: u8,
    },
    /// (internal) The answering side of the unix-socket ping-pong.
    #[command(name = "__uds-pong", hide = true)]
    UdsPong {
        #[arg(long)]
        path: PathBuf,
        #[arg(long)]
        cpu: Option<usize>,
        #[arg(long)]
        priority: u8,
    },
}

fn realtime(cpu: Option<usize>, priority: u8) -> rmc_rt::RealtimeGrant {
    rmc_rt::request_realtime(&rmc_rt::RealtimeRequest { fifo_priority: Some(priority), cpu, lock_memory: true })
}

fn main() -> std::process::ExitCode {
    let args = Args::parse();
    let r = match &args.peer {
        Some(Peer::Pong { robot, wait, period_ns, cpu, priority }) => {
            realtime(*cpu, *priority);
            Wait::parse(wait).and_then(|w| floors::pong(robot, w, *period_ns))
        }
        Some(Peer::UdsPong { path, cpu, priority }) => {
            realtime(*cpu, *priority);
            floors::uds_pong(path)
        }
        None => bench(&args),
    };
    match r {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("rmc-bench: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}

/// Percentiles of a histogram of ns, in µs.
fn pct(h: &Histogram<u64>) -> Percentiles {
    Percentiles::of(h)
}

/// The table cells of [`KEYS`] (µs, `–` where absent).
fn cells(v: &Percentiles) -> String {
    KEYS.iter()
        .map(|k| v.get(k).map(|x| format!("{x:>10.1}")).unwrap_or_else(|| format!("{:>10}", "–")))
        .collect::<Vec<_>>()
        .join(" ")
}

/// The table cells of ratios, `×1.23` (`–` where absent).
fn ratio_cells(v: &Ratios) -> String {
    KEYS.iter()
        .map(|k| v.get(k).map(|x| format!("{:>10}", format!("×{x:.2}"))).unwrap_or_else(|| format!("{:>10}", "–")))
        .collect::<Vec<_>>()
        .join(" ")
}

/// A table's title line and column heads.
fn header(title: &str) -> String {
    format!("\n{title}\n{:<34} {:>10} {:>10} {:>10} {:>10} {:>10}\n", "(µs)", "p50", "p99", "p99.9", "p99.99", "max")
}

/// Progress: the step, the elapsed and the planned total.
struct Progress {
    start: Instant,
    planned_s: f64,
    step: usize,
    steps: usize,
}

impl Progress {
    /// Prints the next step: `[ k/n]  elapsed s of ~planned s  what`.
    fn next(&mut self, what: &str) {
        self.step += 1;
        eprintln!(
            "[{:>2}/{}] {:>5.0} s of ~{:.0} s  {what}",
            self.step,
            self.steps,
            self.start.elapsed().as_secs_f64(),
            self.planned_s
        );
    }
}

/// Where and how every measurement runs: the output folder, the two sides' CPUs and
/// priorities, the measurement length, the binaries, and unique robot names.
struct Ctx {
    out: PathBuf,
    cpu: usize,
    plant_cpu: usize,
    priority: u8,
    duration: f64,
    me: PathBuf,
    rmcd: PathBuf,
    run_id: u32,
    counter: std::cell::Cell<u32>,
}

impl Ctx {
    /// A robot name no other run of this bench uses: `bench<pid>-<tag>-<k>`.
    fn robot(&self, tag: &str) -> String {
        let c = self.counter.get();
        self.counter.set(c + 1);
        format!("bench{}-{tag}-{c}", self.run_id)
    }

    /// Writes `<out>/<name>.hgrm`.
    fn write_hgrm(&self, name: &str, h: &Histogram<u64>) -> Result<()> {
        std::fs::write(self.out.join(format!("{name}.hgrm")), rmc_latency::hgrm(h))
            .with_context(|| format!("writing {name}.hgrm"))
    }

    /// Runs a ping side on its own thread, on the plant's CPU at the plant side's priority
    /// (this thread stays as it is, so the processes it spawns later inherit nothing).
    fn on_plant_side(&self, ping: impl FnOnce() -> Result<FloorRun> + Send + 'static) -> Result<FloorRun> {
        let (cpu, prio) = (self.plant_cpu, self.priority.saturating_sub(10));
        std::thread::spawn(move || {
            rmc_rt::request_realtime(&rmc_rt::RealtimeRequest {
                fifo_priority: Some(prio),
                cpu: Some(cpu),
                lock_memory: false,
            });
            ping()
        })
        .join()
        .map_err(|_| anyhow!("the ping thread panicked"))?
    }

    /// An iceoryx2 ping-pong floor: pong (a process) on the daemon's CPU and priority, waiting
    /// by `wait`; ping on the plant's, waiting by `how`, at `period_ns` (0: lockstep).
    fn iox_floor(&self, wait: Wait, how: PingWait, period_ns: u64, deadline_ns: u64) -> Result<FloorRun> {
        let robot = self.robot("iox");
        let mut pong = Command::new(&self.me)
            .args(["__pong", "--robot", &robot, "--wait", wait.name(), "--period-ns", &period_ns.to_string()])
            .args(["--cpu", &self.cpu.to_string(), "--priority", &self.priority.to_string()])
            .stdout(Stdio::null())
            .spawn()
            .context("starting the pong process")?;
        let dur = self.duration;
        let r = self.on_plant_side(move || floors::ping(&robot, period_ns, deadline_ns, dur, 2, how));
        let deadline = Instant::now() + std::time::Duration::from_secs(15);
        while pong.try_wait()?.is_none() && Instant::now() < deadline {
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        let _ = pong.kill();
        let _ = pong.wait();
        r
    }

    /// The unix-socket ping-pong floor: pong (a process) on the daemon's CPU and priority,
    /// ping on the plant's, at `period_ns`.
    fn uds_floor(&self, period_ns: u64, deadline_ns: u64) -> Result<FloorRun> {
        let dir = std::env::temp_dir();
        let peer = dir.join(format!("rmc-bench-{}-pong.sock", self.run_id));
        let own = dir.join(format!("rmc-bench-{}-ping.sock", self.run_id));
        let _ = std::fs::remove_file(&peer);
        let mut pong = Command::new(&self.me)
            .arg("__uds-pong")
            .arg("--path")
            .arg(&peer)
            .args(["--cpu", &self.cpu.to_string(), "--priority", &self.priority.to_string()])
            .spawn()
            .context("starting the unix-socket pong")?;
        let dur = self.duration;
        let r = self.on_plant_side(move || floors::uds_ping(&own, &peer, period_ns, deadline_ns, dur));
        let _ = pong.kill();
        let _ = pong.wait();
        r
    }

    /// rmc-sim (waiting for its answers by `plant_wait`: `block` or `spin`) + rmcd serve.
    fn rmc(
        &self,
        tag: &str,
        config: Option<&Path>,
        mode: &str,
        serve_args: &[&str],
        plant_wait: &str,
        duration: f64,
    ) -> Result<PairOutcome> {
        let dir = self.out.join("runs").join(tag);
        std::fs::create_dir_all(&dir)?;
        let s = match config {
            Some(p) => rmc_config::Scenario::load(p)?,
            None => rmc_config::Scenario::default_scenario(),
        };
        let mut o = PairOptions::new(&self.robot("rmc"), "paper", duration, &dir, s.plant().period_s);
        o.config = config.map(Path::to_path_buf);
        o.mode = mode.into();
        o.rmcd = Some(self.rmcd.clone());
        o.sim_cpu = Some(self.plant_cpu);
        o.serve_args = serve_args.iter().map(|s| s.to_string()).collect();
        o.serve_args.extend(["--cpu".into(), self.cpu.to_string(), "--priority".into(), self.priority.to_string()]);
        o.sim_args.extend(["--wait".into(), plant_wait.into()]);
        if mode == "lockstep" {
            o.record = false;
            // Plant time for about `duration` of wall time at the expected ~100–250 k cycles/s.
            o.duration_s = duration * 150.0 * s.plant().period_s * 1000.0;
        }
        pair::run_pair(&o, tag, &Arc::new(AtomicBool::new(false)))
    }
}

/// A scenario file at `rate_hz` (the default scenario with period and deadline replaced).
fn scenario_at(out: &Path, rate_hz: f64) -> Result<PathBuf> {
    let period = 1.0 / rate_hz;
    let text = rmc_config::DEFAULT_SCENARIO
        .replace("period_s = 0.001 ", &format!("period_s = {period} "))
        .replace("deadline_s = 0.0008 ", &format!("deadline_s = {} ", 0.8 * period))
        .replace("stale_periods = 200 ", &format!("stale_periods = {} ", (0.2 * rate_hz) as u64));
    let path = out.join(format!("scenario-{rate_hz:.0}hz.toml"));
    std::fs::write(&path, text)?;
    rmc_config::Scenario::load(&path).map_err(|e| anyhow!("{e}"))?;
    Ok(path)
}

/// The machine: CPU model, kernel, cores, and whether the daemon side's real-time request
/// (SCHED_FIFO `priority` on `cpu`) is granted, asked from a thread of its own.
fn machine(cpu: usize, priority: u8) -> Machine {
    let cpuinfo = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let model = cpuinfo
        .lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split(':').nth(1))
        .unwrap_or("?")
        .trim()
        .to_string();
    let kernel = std::fs::read_to_string("/proc/sys/kernel/osrelease").unwrap_or_default().trim().to_string();
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let grant = std::thread::spawn(move || {
        let req = rmc_rt::RealtimeRequest { fifo_priority: Some(priority), cpu: Some(cpu), lock_memory: false };
        let g = rmc_rt::request_realtime(&req);
        (g.complete(&req), g.to_string())
    })
    .join()
    .unwrap_or((false, "?".into()));
    Machine {
        cpu_model: model,
        kernel,
        cores,
        sched_fifo_granted: grant.0,
        grant: grant.1,
        sched_rt_runtime_us: std::fs::read_to_string("/proc/sys/kernel/sched_rt_runtime_us")
            .unwrap_or_default()
            .trim()
            .to_string(),
    }
}

/// The summary's figures of a floor run: round trips, misses, sent, and `sent / wall`.
fn floor_figures(r: &FloorRun) -> FloorFigures {
    FloorFigures { rtt_us: pct(&r.rtt), misses: r.misses, sent: r.sent, rate_per_s: r.sent as f64 / r.wall_s.max(1e-9) }
}

/// The kernel's real-time budget as the summary has it.
fn budget_summary(budget: Option<&rmc_rt::budget::RtBudget>) -> summary::RtBudget {
    match budget {
        Some(b) => summary::RtBudget::Known {
            sched_rt_runtime_us: b.runtime_us,
            sched_rt_period_us: b.period_us,
            kernel_share: b.kernel_share(),
            busy_fraction: b.busy_fraction(),
            unlimited: b.unlimited(),
            text: b.describe(),
        },
        None => summary::RtBudget::Unknown("unknown: /proc/sys/kernel/sched_rt_runtime_us not readable".into()),
    }
}

/// One rmc run of the tables: its tag (folder under `runs/`), the plant's and the daemon's wait.
struct RunSpec {
    key: String,
    plant: &'static str,
    wait: &'static str,
}

/// A run's row name: `rmc <wait>, spinning|blocking plant`.
fn label(r: &RunSpec) -> String {
    format!("rmc {}, {} plant", r.wait, if r.plant == "spin" { "spinning" } else { "blocking" })
}

/// `100 m / n` (NaN without samples).
fn share(m: u64, n: u64) -> f64 {
    if n > 0 { 100.0 * m as f64 / n as f64 } else { f64::NAN }
}

/// `Some(x)` when finite (a NaN or infinite share is written `null`).
fn finite(x: f64) -> Option<f64> {
    x.is_finite().then_some(x)
}

/// What one bench run measures and about how long it takes.
struct Plan {
    quick: bool,
    duration: f64,
    rates: Vec<f64>,
    waits: [Wait; 3],
    periodic_waits: Vec<Wait>,
    /// The spinning plant against each wait of the daemon (quick: the spin wait, target 3's).
    spinning_plant_waits: Vec<Wait>,
    ct_bin: Option<PathBuf>,
    planned_s: f64,
    steps: usize,
}

impl Plan {
    /// The plan for `a` with measurements of `duration` s: the rates, the waits, the planned
    /// wall time (each rmc run adds ~2 s of start-up) and the number of steps.
    fn new(a: &Args, duration: f64, ct_bin: Option<PathBuf>) -> Plan {
        let quick = a.quick;
        let rates: Vec<f64> = if quick { vec![1000.0] } else { vec![1000.0, 10_000.0] };
        let waits = [Wait::Spin, Wait::Block, Wait::Hybrid];
        let periodic_waits: Vec<Wait> = if quick { vec![Wait::Hybrid] } else { waits.to_vec() };
        let spinning_plant_waits: Vec<Wait> =
            if quick { vec![Wait::Spin] } else { vec![Wait::Spin, Wait::Hybrid, Wait::Block] };
        let startup = 2.0; // daemon start (certificate) and process spawn, per rmc run
        let rmc_runs = waits.len() + spinning_plant_waits.len() + periodic_waits.len();
        let per_rate = (2 + waits.len()) as f64 * duration
            + if ct_bin.is_some() { duration.ceil() } else { 0.0 }
            + rmc_runs as f64 * (duration + startup);
        let lockstep = 2.0 * (duration + startup) + duration + 2.0;
        let joints = if quick { 0.0 } else { 2.0 * (duration + startup) };
        let pairs = if quick { 0.0 } else { 3.0 * (duration + startup) };
        let scaling_s = if a.no_scaling {
            0.0
        } else if quick {
            3.0
        } else {
            15.0
        };
        let window = a.window.map(|w| w + startup).unwrap_or(0.0);
        let planned_s = rates.len() as f64 * per_rate + lockstep + joints + pairs + scaling_s + window;
        let steps = rates.len() * (4 + waits.len() + rmc_runs)
            + 4
            + if quick { 0 } else { 5 }
            + usize::from(!a.no_scaling)
            + usize::from(a.window.is_some());
        Plan { quick, duration, rates, waits, periodic_waits, spinning_plant_waits, ct_bin, planned_s, steps }
    }
}

/// The bench's context from the arguments: the measurement length (checked), the CPUs
/// (daemon side: the last CPU by default; plant side: CPU 0), the output folder, the binaries.
fn context(a: &Args) -> Result<Ctx> {
    let duration = a.duration.unwrap_or(if a.quick { 2.0 } else { 10.0 });
    if !(duration > 0.0 && duration.is_finite()) {
        return Err(anyhow!("--duration: expected a positive number of seconds, got {duration}"));
    }
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    std::fs::create_dir_all(&a.out).with_context(|| format!("--out {}", a.out.display()))?;
    let me = std::env::current_exe()?;
    let rmcd = pair::find_binary("rmcd")?;
    pair::find_binary("rmc-sim")?;
    Ok(Ctx {
        out: a.out.clone(),
        cpu: a.cpu.unwrap_or(cores - 1),
        plant_cpu: a.plant_cpu.unwrap_or(0),
        priority: a.priority,
        duration,
        me,
        rmcd,
        run_id: std::process::id(),
        counter: std::cell::Cell::new(0),
    })
}

/// Prints what the bench will do: the measurements, the planned time, the CPUs and
/// priorities, the real-time grant and budget, and whether cyclictest is missing.
fn announce(ctx: &Ctx, plan: &Plan, mach: &Machine, budget: Option<&rmc_rt::budget::RtBudget>) {
    eprintln!(
        "rmc-bench: {} measurements of {} s, about {:.0} s in all{}; daemon side on CPU {} at SCHED_FIFO {}, plant side on CPU {} at {} (rmc-sim: 70); {}",
        plan.steps,
        plan.duration,
        plan.planned_s,
        if plan.quick { " (--quick)" } else { "" },
        ctx.cpu,
        ctx.priority,
        ctx.plant_cpu,
        ctx.priority.saturating_sub(10),
        mach.grant
    );
    eprintln!(
        "rmc-bench: real-time budget: {}",
        budget.map_or("unknown (no /proc/sys/kernel/sched_rt_runtime_us)".to_string(), |b| b.describe())
    );
    if plan.ct_bin.is_none() {
        eprintln!(
            "rmc-bench: cyclictest not found: the wake-up floor is SKIPPED (install it: apt-get install rt-tests)"
        );
    }
}

/// Measures everything `a` asks for, prints the tables and writes `bench-summary.json`,
/// `bench-report.txt`, the `.hgrm` files and the PNGs. In order: per rate the floors, the rmc
/// runs and their tables (Q0–Q2); lockstep (Q3); joints and pairs (Q4, Q5, not quick); stalls
/// and memory (Q6); the scaling of the math (Q7); the shared window (Q8); the targets.
fn bench(a: &Args) -> Result<()> {
    let ctx = context(a)?;
    let plan = Plan::new(a, ctx.duration, cyclictest::find());
    let mach = machine(ctx.cpu, a.priority);
    let budget = rmc_rt::budget::RtBudget::read();
    announce(&ctx, &plan, &mach, budget.as_ref());
    let mut b = Bench::new(ctx, plan);
    let (mut at_1khz, mut at_10khz) = (None, None);
    for rate in b.plan.rates.clone() {
        let r = b.rate(rate)?;
        if rate == 1000.0 { at_1khz = Some(r) } else { at_10khz = Some(r) }
    }
    b.text = std::mem::take(&mut b.physical_text) + &b.text;
    let lockstep = b.lockstep()?;
    let (mut by_joints, mut by_pairs) = (None, None);
    if !b.plan.quick {
        let one = at_1khz.as_ref().ok_or_else(|| anyhow!("no 1 kHz figures"))?;
        by_joints = Some(b.by_joints(one)?);
        by_pairs = Some(b.by_pairs(one)?);
    }
    let stalls = b.stalls_table();
    b.memory_table(at_1khz.as_ref());
    let scaling_ns = if a.no_scaling { None } else { Some(b.scaling()?) };
    let window = match a.window {
        Some(w) => b.window(w)?,
        None => None,
    };
    b.finish_report()?;
    let summary = BenchSummary {
        machine: mach,
        duration_s: b.plan.duration,
        quick: b.plan.quick,
        cpu: b.ctx.cpu,
        plant_cpu: b.ctx.plant_cpu,
        priority: a.priority,
        rt_budget: budget_summary(budget.as_ref()),
        physical_floor: b.physical_floor.take(),
        at_1khz,
        at_10khz,
        lockstep,
        by_joints,
        by_pairs,
        stalls,
        scaling_ns,
        window,
        targets: std::mem::take(&mut b.targets),
        wall_s: b.p.start.elapsed().as_secs_f64(),
    };
    write_outputs(a, &summary, &b.text)
}

/// Writes the summary and the report, and prints the report with a line on the machine.
fn write_outputs(a: &Args, summary: &BenchSummary, text: &str) -> Result<()> {
    std::fs::write(a.out.join(summary::FILE), serde_json::to_string_pretty(summary)?)?;
    std::fs::write(a.out.join("bench-report.txt"), text)?;
    println!("{text}");
    let m = &summary.machine;
    println!(
        "machine: {} ({} cores, kernel {}); SCHED_FIFO granted: {}. Files: {}/bench-summary.json, bench-report.txt, *.hgrm, latency.png{}, runs/",
        m.cpu_model,
        m.cores,
        m.kernel,
        m.sched_fifo_granted,
        a.out.display(),
        if a.no_scaling { "" } else { ", scaling.png" }
    );
    Ok(())
}

/// The bench as it runs: the context and plan, the progress, the report so far (the Q0 table
/// apart: it goes first), the 1 kHz overlay of distributions, the targets, and the runs for
/// the stall and memory tables.
struct Bench {
    ctx: Ctx,
    plan: Plan,
    p: Progress,
    text: String,
    physical_text: String,
    physical_floor: Option<PhysicalFloor>,
    overlay: Vec<rmc_plots::Distribution>,
    targets: Vec<Target>,
    stall_rows: Vec<(String, RunFigures)>,
    memory: Vec<(String, RunFigures)>,
}

/// The floors of one rate, and cyclictest's latency with its sample count when installed.
struct RateFloors {
    floor: Floors,
    ct: Option<(Percentiles, u64, u64)>,
}

/// A target: a name, whether it is met, the figures.
fn target_of(target: String, met: bool, figure: String) -> Target {
    Target { target, met, figure }
}

/// The run of `r` at one rate: spinning-plant runs by wait, else event runs by wait.
fn run_of<'s>(rs: &'s RateSummary, r: &RunSpec) -> &'s RunFigures {
    if r.plant == "spin" { &rs.rmc_spinning_plant[r.wait] } else { &rs.rmc_event[r.wait] }
}

/// The same, to fill in.
fn run_of_mut<'s>(rs: &'s mut RateSummary, r: &RunSpec) -> &'s mut RunFigures {
    let m = if r.plant == "spin" { &mut rs.rmc_spinning_plant } else { &mut rs.rmc_event };
    m.get_mut(r.wait).expect("every run of the rate is measured")
}

impl Bench {
    /// A bench about to start.
    fn new(ctx: Ctx, plan: Plan) -> Bench {
        let mut physical_text = String::from(
            "\nQ0 the physical floor: two processes that both spin, back to back (rmc's JointState out, TorqueCommand back, rmc's QoS; the pong rests within the real-time budget, the ping polls until the deadline)\n",
        );
        let _ = writeln!(
            physical_text,
            "{:<34} {:>10} {:>10} {:>10} {:>10} {:>10} {:>12}",
            "(µs)", "p50", "p99", "p99.9", "p99.99", "max", "round trips"
        );
        Bench {
            p: Progress { start: Instant::now(), planned_s: plan.planned_s, step: 0, steps: plan.steps },
            ctx,
            plan,
            text: String::new(),
            physical_text,
            physical_floor: None,
            overlay: Vec::new(),
            targets: Vec::new(),
            stall_rows: Vec::new(),
            memory: Vec::new(),
        }
    }

    /// Adds a distribution to the 1 kHz overlay (when `rate` is 1 kHz).
    fn overlay_at(&mut self, rate: f64, label: String, points: impl FnOnce() -> Vec<(f64, f64)>) {
        if rate == 1000.0 {
            self.overlay.push(rmc_plots::Distribution { label, points: points() });
        }
    }

    /// Everything at one rate: the floors, the rmc runs, then the tables Q1–Q2 and Q1d.
    fn rate(&mut self, rate: f64) -> Result<RateSummary> {
        let period_ns = (1e9 / rate) as u64;
        let deadline_ns = period_ns * 8 / 10;
        let tag = format!("{rate:.0}hz");
        let scen = scenario_at(&self.ctx.out, rate)?;
        let floors = self.floors(rate, period_ns, deadline_ns, &tag)?;
        let mut rs = RateSummary { floor: floors.floor, ..RateSummary::default() };
        let runs = self.rmc_runs(rate, &tag, &scen, &mut rs)?;
        self.q1_round_trip(rate, &mut rs);
        self.q1b_response(rate, &runs, &mut rs);
        self.q1c_phases(rate, &runs, &rs);
        self.q2_wake_up(rate, floors.ct.as_ref(), &mut rs);
        self.q1d_misses(rate, deadline_ns, &tag, &runs, floors.ct.as_ref(), &mut rs);
        Ok(rs)
    }

    /// The floors at one rate: physical (both spin), the blocking plant against each pong
    /// wait, the unix socket, cyclictest (when installed); their `.hgrm` files and overlay.
    fn floors(&mut self, rate: f64, period_ns: u64, deadline_ns: u64, tag: &str) -> Result<RateFloors> {
        let mut floor = Floors::default();
        // The physical floor first: both sides spin.
        self.p.next(&format!("floor: the physical floor (both spin), {rate:.0} Hz"));
        let phys = self.ctx.iox_floor(Wait::Spin, PingWait::Spin, period_ns, deadline_ns)?;
        self.ctx.write_hgrm(&format!("floor-physical-{tag}"), &phys.rtt)?;
        self.overlay_at(rate, "physical floor (both spin)".into(), || quantiles(&phys.rtt));
        if rate == 1000.0 {
            self.physical_floor =
                Some(PhysicalFloor { rate_hz: rate, rtt_us: pct(&phys.rtt), sent: phys.sent, misses: phys.misses });
        }
        let _ = writeln!(
            self.physical_text,
            "{:<34} {} {:>12}",
            format!("physical floor, {rate:.0} Hz"),
            cells(&pct(&phys.rtt)),
            phys.rtt.len()
        );
        floor.physical = floor_figures(&phys);
        for w in self.plan.waits {
            self.p.next(&format!("floor: blocking plant, pong {} wait, {rate:.0} Hz", w.name()));
            let r = self.ctx.iox_floor(w, PingWait::Block, period_ns, deadline_ns)?;
            self.ctx.write_hgrm(&format!("floor-iox-{}-{tag}", w.name()), &r.rtt)?;
            if w != Wait::Block {
                self.overlay_at(rate, format!("floor, blocking plant, {}", w.name()), || quantiles(&r.rtt));
            }
            *floor.blocking_plant_mut(w.name()) = floor_figures(&r);
        }
        self.p.next(&format!("floor: unix-socket ping-pong, {rate:.0} Hz"));
        let r = self.ctx.uds_floor(period_ns, deadline_ns)?;
        self.ctx.write_hgrm(&format!("floor-uds-{tag}"), &r.rtt)?;
        floor.unix_socket = floor_figures(&r);
        self.overlay_at(rate, "floor unix socket (blocking)".into(), || quantiles(&r.rtt));
        let (cyclictest, ct) = self.cyclictest_floor(rate, period_ns, tag)?;
        floor.cyclictest = cyclictest;
        Ok(RateFloors { floor, ct })
    }

    /// cyclictest on the daemon's CPU and priority at the rate's period, or why it is skipped;
    /// with its latency, overflows and samples for the tables.
    #[allow(clippy::type_complexity)] // the latency, overflows and samples, named in the doc
    fn cyclictest_floor(
        &mut self,
        rate: f64,
        period_ns: u64,
        tag: &str,
    ) -> Result<(Cyclictest, Option<(Percentiles, u64, u64)>)> {
        let (cpu, priority) = (self.ctx.cpu, self.ctx.priority);
        self.p.next(&format!("floor: cyclictest on CPU {cpu}, SCHED_FIFO {priority}, {} µs", period_ns / 1000));
        let Some(b) = self.plan.ct_bin.clone() else {
            return Ok((
                Cyclictest::Skipped("skipped: cyclictest not installed (apt-get install rt-tests)".into()),
                None,
            ));
        };
        let hist = self.ctx.out.join(format!("cyclictest-{tag}.hist"));
        let c = cyclictest::run(&b, cpu, priority, period_ns / 1000, self.plan.duration, &hist)?;
        self.ctx.write_hgrm(&format!("floor-cyclictest-{tag}"), &c.latency)?;
        self.overlay_at(rate, "floor cyclictest wake-up".into(), || quantiles(&c.latency));
        let latency = pct(&c.latency);
        let samples = c.latency.len();
        let measured =
            Cyclictest::Measured { latency_us: latency.clone(), overflows: c.overflows, max_us: c.max_us, samples };
        Ok((measured, Some((latency, c.overflows, samples))))
    }

    /// The rmc runs at one rate: the event trigger with the blocking plant (each wait) and the
    /// spinning plant, then the periodic trigger; returns the event runs in table order.
    fn rmc_runs(&mut self, rate: f64, tag: &str, scen: &Path, rs: &mut RateSummary) -> Result<Vec<RunSpec>> {
        let mut runs: Vec<RunSpec> = Vec::new();
        for w in self.plan.waits {
            runs.push(RunSpec { key: format!("event-{}-{tag}", w.name()), plant: "block", wait: w.name() });
        }
        for &w in &self.plan.spinning_plant_waits {
            runs.push(RunSpec { key: format!("event-{}-spinplant-{tag}", w.name()), plant: "spin", wait: w.name() });
        }
        let duration = self.plan.duration;
        for r in &runs {
            self.p.next(&format!("rmc: event trigger, {} wait, {} plant, {rate:.0} Hz", r.wait, r.plant));
            let args = ["--trigger", "event", "--wait", r.wait];
            let o = self.ctx.rmc(&r.key, Some(scen), "realtime", &args, r.plant, duration)?;
            let v = run_figures(&o);
            if r.wait != "block" && (r.plant == "block" || r.wait == "spin") {
                let hgrm = self.ctx.out.join(format!("runs/{}/plant/rtt.hgrm", r.key));
                self.overlay_at(rate, format!("{} (round trip)", label(r)), || hgrm_points(&hgrm));
            }
            self.stall_rows.push((format!("{} {rate:.0} Hz", label(r)), v.clone()));
            let m = if r.plant == "spin" { &mut rs.rmc_spinning_plant } else { &mut rs.rmc_event };
            m.insert(r.wait.into(), v);
        }
        for w in self.plan.periodic_waits.clone() {
            self.p.next(&format!("rmc: periodic trigger, {} wait, {rate:.0} Hz", w.name()));
            let args = ["--trigger", "periodic", "--wait", w.name()];
            let o = self.ctx.rmc(
                &format!("periodic-{}-{tag}", w.name()),
                Some(scen),
                "realtime",
                &args,
                "block",
                duration,
            )?;
            let v = run_figures(&o);
            self.stall_rows.push((format!("rmc periodic {}, blocking plant {rate:.0} Hz", w.name()), v.clone()));
            rs.rmc_periodic.insert(w.name().into(), v);
        }
        Ok(runs)
    }

    /// Q1: rmc's round trip (event trigger) against the physical and the blocking-plant floors,
    /// the ratios stored in the runs, with the target `p50, p99 ≤ 1.2 ×` the blocking-plant floor.
    fn q1_round_trip(&mut self, rate: f64, rs: &mut RateSummary) {
        let pf = rs.floor.physical.rtt_us.clone();
        let text = &mut self.text;
        *text += &header(&format!(
            "Q1 round trip, rmc (rmc-sim → rmcd → rmc-sim, event trigger) against the physical floor and the blocking-plant floors, {rate:.0} Hz"
        ));
        let _ = writeln!(text, "{:<34} {}", "physical floor (both spin)", cells(&pf));
        for w in self.plan.waits {
            let f = &rs.floor.blocking_plant(w.name()).rtt_us;
            let run = rs.rmc_event.get_mut(w.name()).expect("measured");
            let (qb, qp) = (run.rtt_us.ratio(f), run.rtt_us.ratio(&pf));
            let _ = writeln!(text, "{:<34} {}", format!("blocking-plant floor, {}", w.name()), cells(f));
            let _ = writeln!(text, "{:<34} {}", format!("rmc {}, blocking plant", w.name()), cells(&run.rtt_us));
            let _ = writeln!(text, "{:<34} {}", "  / blocking-plant floor", ratio_cells(&qb));
            let _ = writeln!(text, "{:<34} {}", "  / physical floor", ratio_cells(&qp));
            self.targets.push(target(
                format!(
                    "{rate:.0} Hz {}, blocking plant: round trip p50 and p99 ≤ 1.2 × blocking-plant floor",
                    w.name()
                ),
                &qb,
                ["p50", "p99"],
                1.2,
            ));
            run.ratio_to_floor = Some(qb);
            run.ratio_to_physical_floor = Some(qp);
        }
        for &w in &self.plan.spinning_plant_waits {
            let f = &rs.floor.blocking_plant(w.name()).rtt_us;
            let run = rs.rmc_spinning_plant.get_mut(w.name()).expect("measured");
            let qp = run.rtt_us.ratio(&pf);
            let _ = writeln!(text, "{:<34} {}", format!("rmc {}, spinning plant", w.name()), cells(&run.rtt_us));
            let _ = writeln!(text, "{:<34} {}", "  / physical floor", ratio_cells(&qp));
            let _ = writeln!(text, "{:<34} {}", "  / blocking-plant floor", ratio_cells(&run.rtt_us.ratio(f)));
            run.ratio_to_physical_floor = Some(qp);
        }
        let uds = &rs.floor.unix_socket.rtt_us;
        let _ = writeln!(text, "{:<34} {}", "unix socket (blocking) floor", cells(uds));
        let block = &rs.rmc_event["block"].rtt_us;
        let _ = writeln!(text, "{:<34} {}", "rmc block / unix socket", ratio_cells(&block.ratio(uds)));
    }

    /// Q1b: rmcd's response (state published → torque published) against the physical floor's
    /// round trip; at 1 kHz the target on the spinning plant's spin run.
    fn q1b_response(&mut self, rate: f64, runs: &[RunSpec], rs: &mut RateSummary) {
        let pf = rs.floor.physical.rtt_us.clone();
        self.text += &header(&format!(
            "Q1b rmcd's response (state published → torque published) against the physical floor's round trip, {rate:.0} Hz"
        ));
        let _ = writeln!(self.text, "{:<34} {}", "physical floor, round trip", cells(&pf));
        for r in runs {
            let run = run_of_mut(rs, r);
            let _ = writeln!(self.text, "{:<34} {}", label(r), cells(&run.response_us));
            let q = run.response_us.ratio(&pf);
            let _ = writeln!(self.text, "{:<34} {}", "  / physical floor", ratio_cells(&q));
            run.response_ratio_to_physical_floor = Some(q);
        }
        if rate == 1000.0 {
            let resp = &rs.rmc_spinning_plant["spin"].response_us;
            let (p50, p99) = (resp.p50.unwrap_or(f64::NAN), resp.p99.unwrap_or(f64::NAN));
            let fp50 = pf.p50.unwrap_or(f64::NAN);
            self.targets.push(target_of(
                "1 kHz event/spin, spinning plant: response p50 ≤ 2 × physical floor's p50 round trip, p99 ≤ 10 µs"
                    .into(),
                p50 <= 2.0 * fp50 && p99 <= 10.0,
                format!("p50 {p50:.2} µs (×{:.2} of {fp50:.2} µs), p99 {p99:.2} µs", p50 / fp50),
            ));
        }
    }

    /// Q1c: where the response goes, phase by phase, for every event run.
    fn q1c_phases(&mut self, rate: f64, runs: &[RunSpec], rs: &RateSummary) {
        self.text += &format!(
            "\nQ1c where the response goes, per phase (µs; state_age: the plant's send and the wait's detection; compute: screening, law, shaping; send: iceoryx2 loan + copy + delivery; notify: the command event, none for a polling plant; bookkeeping: after the torque is out), {rate:.0} Hz\n{:<34} {:>10} {:>10} {:>10} {:>10} {:>10}\n",
            "", "p50", "p99", "p99.9", "p99.99", "max"
        );
        for r in runs {
            let v = run_of(rs, r);
            let _ = writeln!(self.text, "{}", label(r));
            for (ph, c) in v.phases_us.named() {
                if c.count.unwrap_or(0) > 0 {
                    let _ = writeln!(self.text, "{:<34} {}", format!("  {ph}"), cells(c));
                } else {
                    let _ = writeln!(self.text, "{:<34} {:>10}", format!("  {ph}"), "none");
                }
            }
        }
    }

    /// Q2: the periodic trigger's wake-up lateness against cyclictest's, with the target
    /// `p99, p99.9 ≤` cyclictest's.
    fn q2_wake_up(&mut self, rate: f64, ct: Option<&(Percentiles, u64, u64)>, rs: &mut RateSummary) {
        self.text += &header(&format!("Q2 periodic trigger: rmcd's wake-up lateness against cyclictest, {rate:.0} Hz"));
        match ct {
            Some((latency, _, _)) => {
                let _ = writeln!(self.text, "{:<34} {}", "cyclictest (floor)", cells(latency));
            }
            None => {
                let _ = writeln!(self.text, "{:<34} skipped: cyclictest not installed", "cyclictest (floor)");
            }
        }
        for &w in &self.plan.periodic_waits {
            let run = rs.rmc_periodic.get_mut(w.name()).expect("measured");
            let l = &run.wake_lateness_us;
            let _ = writeln!(self.text, "{:<34} {}", format!("rmcd periodic {}", w.name()), cells(l));
            if let Some((latency, _, _)) = ct {
                let q = l.ratio(latency);
                let _ = writeln!(self.text, "{:<34} {}", format!("{} / cyclictest", w.name()), ratio_cells(&q));
                self.targets.push(target(
                    format!("{rate:.0} Hz periodic {}: wake-up p99 and p99.9 ≤ cyclictest's", w.name()),
                    &q,
                    ["p99", "p999"],
                    1.0,
                ));
                run.ratio_to_cyclictest = Some(q);
            }
        }
    }

    /// Q1d: rmc's misses per run against the host's wake-ups later than the deadline
    /// (cyclictest, same CPU, priority and period); at 10 kHz the targets `misses ≤ 0.1 %`.
    fn q1d_misses(
        &mut self,
        rate: f64,
        deadline_ns: u64,
        tag: &str,
        runs: &[RunSpec],
        ct: Option<&(Percentiles, u64, u64)>,
        rs: &mut RateSummary,
    ) {
        let deadline_us = deadline_ns / 1000;
        let host = ct.map(|(_, overflows, samples)| {
            (over(&self.ctx.out.join(format!("cyclictest-{tag}.hist")), deadline_us, *overflows), *samples)
        });
        let text = &mut self.text;
        *text += &format!(
            "\nQ1d misses at {rate:.0} Hz (plant side: states without a torque by the {deadline_us} µs deadline), against the host's wake-ups later than the deadline (cyclictest, same CPU, priority and period, the same bench run); of the misses, those of states the plant itself sent less than 10 µs before the deadline (its wake-up late on its own CPU, as its wake-up lateness shows) and the controller's\n"
        );
        let _ = writeln!(
            text,
            "{:<34} {:>8}    {:>8}  {:>9}  {:>16}  {:>14}  {:>17}",
            "", "misses", "states", "share", "plant sent late", "controller's", "plant woke p99.9"
        );
        if let Some((m, n)) = host {
            let _ =
                writeln!(text, "{:<34} {:>8} of {:>8}  {:>7.3} %", "host: cyclictest over deadline", m, n, share(m, n));
        }
        let mut rows: Vec<(String, &RunFigures)> = runs.iter().map(|r| (label(r), run_of(rs, r))).collect();
        for &w in &self.plan.periodic_waits {
            rows.push((format!("rmc periodic {}, blocking plant", w.name()), &rs.rmc_periodic[w.name()]));
        }
        let mut misses = summary::Misses::default();
        for (name, v) in rows {
            let (m, n, l) = (v.misses, v.plant_cycles, v.misses_late_state.min(v.misses));
            let woke = v.plant_wake_lateness_us.p999.map_or("—".to_string(), |x| format!("{x:.1} µs"));
            let _ = writeln!(
                text,
                "{:<34} {:>8} of {:>8}  {:>7.3} %  {:>16}  {:>12.3} %  {:>17}",
                name,
                m,
                n,
                share(m, n),
                l,
                share(m - l, n),
                woke
            );
            misses.runs.insert(
                name,
                MissShare {
                    misses: m,
                    states: n,
                    percent: finite(share(m, n)),
                    plant_late_states: l,
                    controller_percent: finite(share(m - l, n)),
                },
            );
        }
        misses.host_cyclictest_over_deadline =
            host.map(|(m, n)| summary::HostShare { samples: m, of: n, percent: finite(share(m, n)) });
        if rate == 10_000.0 {
            for (name, v) in [
                ("10 kHz event/hybrid, blocking plant: misses ≤ 0.1 %", &rs.rmc_event["hybrid"]),
                ("10 kHz event/spin, spinning plant: misses ≤ 0.1 %", &rs.rmc_spinning_plant["spin"]),
            ] {
                let x = share(v.misses, v.plant_cycles);
                let late = v.misses_late_state.min(v.misses);
                let ours = share(v.misses - late, v.plant_cycles);
                let h = host
                    .map(|(m, n)| format!("; host (cyclictest over {deadline_us} µs) {:.3} %", share(m, n)))
                    .unwrap_or_default();
                self.targets.push(target_of(
                    name.into(),
                    x <= 0.1,
                    format!(
                        "{x:.3} % (the plant's own late states {:.3} %, the controller's {ours:.3} %){h}",
                        share(late, v.plant_cycles)
                    ),
                ));
            }
        }
        rs.misses = misses;
    }

    /// Q3: lockstep throughput, the physical floor's and rmc's (kelly-2link, panda) with the
    /// cycle split into plant physics, the floor's round trip and the rest.
    fn lockstep(&mut self) -> Result<Lockstep> {
        self.p.next("floor: the physical floor in lockstep (both spin, as fast as answers come)");
        let lf = self.ctx.iox_floor(Wait::Spin, PingWait::Spin, 0, 100_000_000)?;
        let floor_rate = lf.sent as f64 / lf.wall_s.max(1e-9);
        let floor_rtt_us = pct(&lf.rtt);
        self.text += "\nQ3 lockstep throughput (rmc-sim --mode lockstep --wait spin, rmcd --wait spin; each side rests within the real-time budget)\n";
        let _ = writeln!(
            self.text,
            "{:<34} {:>12.0} round trips/s (round trip p50 {:.2} µs)",
            "physical floor, lockstep",
            floor_rate,
            floor_rtt_us.p50.unwrap_or(f64::NAN)
        );
        let panda = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/panda.toml");
        let mut rmc = std::collections::BTreeMap::new();
        for (name, cfg, target_rate) in [("kelly-2link", None, 250_000.0), ("panda", Some(panda.as_path()), 150_000.0)]
        {
            rmc.insert(name.to_string(), self.lockstep_run(name, cfg, target_rate, floor_rate)?);
        }
        Ok(Lockstep { floor_round_trips_per_s: floor_rate, floor_rtt_us, rmc })
    }

    /// One lockstep run of rmc on `name` (scenario `cfg`, the default when none): cycles per
    /// second against `target_rate` and the floor's `floor_rate`; the cycle is
    /// `1/r = physics + 1/floor_rate + rest`, and the ceiling `1 / (physics + 1/floor_rate)`.
    fn lockstep_run(
        &mut self,
        name: &str,
        cfg: Option<&Path>,
        target_rate: f64,
        floor_rate: f64,
    ) -> Result<LockstepRun> {
        self.p.next(&format!("rmc: lockstep, {name}"));
        let s = match cfg {
            Some(c) => rmc_config::Scenario::load(c)?,
            None => rmc_config::Scenario::default_scenario(),
        };
        let batches = if self.plan.quick { 5 } else { 15 };
        let pc = scaling::plant_cycle_ns(&s, 2000, batches).map_err(|e| anyhow!("{e}"))?;
        let physics_ns = pc.critical_ns();
        let o = self.ctx.rmc(
            &format!("lockstep-{name}"),
            cfg,
            "lockstep",
            &["--wait", "spin"],
            "spin",
            self.plan.duration,
        )?;
        let run = run_figures(&o);
        let r = run.cycles_per_s;
        let cycle_ns = 1e9 / r.max(1e-9);
        let floor_cycle_ns = 1e9 / floor_rate.max(1e-9);
        let ceiling = 1e9 / (physics_ns + floor_cycle_ns);
        let wall = o.sim.wall_s.max(1e-9);
        let rest_share = o.sim.budget_rest_ms * 1e-3 / wall;
        let daemon_rest_share = run.wait_outcomes.budget_rest_ms * 1e-3 / wall;
        let _ = writeln!(
            self.text,
            "{:<34} {:>12.0} cycles/s  (target ≥ {target_rate:.0}; ×{:.2} of the floor's round trips/s)",
            name,
            r,
            r / floor_rate
        );
        let _ = writeln!(
            self.text,
            "{:<34} cycle {:.2} µs = plant physics {:.2} µs (Plant::step + measure, {} substeps, in process, less the {:.2} µs of Plant::prepare done while rmcd computes) + floor round trip {:.2} µs + the rest {:.2} µs (rests for the budget: plant {:.1} %, daemon {:.1} % of the time); ceiling with this physics {:.0} cycles/s",
            "",
            cycle_ns * 1e-3,
            physics_ns * 1e-3,
            s.plant().substeps,
            pc.prepare_ns * 1e-3,
            floor_cycle_ns * 1e-3,
            (cycle_ns - physics_ns - floor_cycle_ns) * 1e-3,
            100.0 * rest_share,
            100.0 * daemon_rest_share,
            ceiling
        );
        self.targets.push(target_of(
            format!("lockstep {name} ≥ {target_rate:.0} cycles/s"),
            r >= target_rate,
            format!("{r:.0} cycles/s (physics alone {:.2} µs a cycle)", physics_ns * 1e-3),
        ));
        self.stall_rows.push((format!("lockstep {name}"), run.clone()));
        Ok(LockstepRun {
            cycles_per_s: r,
            target: target_rate,
            ratio_to_floor: r / floor_rate,
            cycle_us: cycle_ns * 1e-3,
            physics_us: physics_ns * 1e-3,
            prepare_us: pc.prepare_ns * 1e-3,
            substeps: s.plant().substeps,
            ceiling_with_physics_cycles_per_s: ceiling,
            plant_rest_share: rest_share,
            daemon_rest_share,
            run,
        })
    }

    /// Q4: the round trip against joint count (2: the 1 kHz event hybrid run; 6: UR5; 7: Panda)
    /// over the blocking-plant hybrid and the physical floors.
    fn by_joints(&mut self, one: &RateSummary) -> Result<Vec<JointsRun>> {
        let mut by_joints = vec![(2usize, one.rmc_event["hybrid"].clone())];
        let (pf, bf) = (&one.floor.physical.rtt_us, &one.floor.blocking_plant_hybrid.rtt_us);
        self.text += &header("Q4 round trip against joint count (1 kHz, event, hybrid, blocking plant)");
        for (n, file) in [(6usize, "ur5.toml"), (7, "panda.toml")] {
            self.p.next(&format!("rmc: {n} joints ({file}), 1 kHz"));
            let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples").join(file);
            let (tag, d) = (format!("joints-{n}"), self.plan.duration);
            let o = self.ctx.rmc(&tag, Some(&cfg), "realtime", &["--wait", "hybrid"], "block", d)?;
            by_joints.push((n, run_figures(&o)));
        }
        for (n, r) in &by_joints {
            let text = &mut self.text;
            let _ = writeln!(text, "{:<34} {}", format!("{n} joints, round trip"), cells(&r.rtt_us));
            let _ = writeln!(text, "{:<34} {}", "  / blocking-plant hybrid floor", ratio_cells(&r.rtt_us.ratio(bf)));
            let _ = writeln!(text, "{:<34} {}", "  / physical floor", ratio_cells(&r.rtt_us.ratio(pf)));
            let _ = writeln!(text, "{:<34} {}", format!("{n} joints, rmcd compute"), cells(&r.compute_us));
            self.memory.push((format!("{n} joints"), r.clone()));
        }
        Ok(by_joints.into_iter().map(|(joints, run)| JointsRun { joints, run }).collect())
    }

    /// Q5: the round trip of 1, 2 and 4 sim/daemon pairs at once (all their round trips
    /// merged) over the blocking-plant hybrid and the physical floors.
    fn by_pairs(&mut self, one: &RateSummary) -> Result<Vec<PairsRun>> {
        let (pf, bf) = (&one.floor.physical.rtt_us, &one.floor.blocking_plant_hybrid.rtt_us);
        self.text += &header(
            "Q5 round trip against sim/daemon pairs on one host (1 kHz, event, hybrid, blocking plant, 2 joints)",
        );
        let mut by_pairs = Vec::new();
        for k in [1usize, 2, 4] {
            self.p.next(&format!("rmc: {k} pair(s) at once"));
            let outs = pairs_at_once(&self.ctx, k, &scenario_at(&self.ctx.out, 1000.0)?)?;
            let mut h = rmc_latency::histogram();
            let mut misses = 0;
            for (i, o) in outs.iter().enumerate() {
                merge_hgrm(&mut h, &self.ctx.out.join(format!("runs/pairs{k}-{i}/plant/rtt.hgrm")));
                misses += o.sim.misses;
            }
            let v = PairsRun { pairs: k, rtt_us: pct(&h), misses };
            let text = &mut self.text;
            let _ = writeln!(
                text,
                "{:<34} {}   misses {misses}",
                format!("{k} pair(s), all round trips"),
                cells(&v.rtt_us)
            );
            let _ = writeln!(text, "{:<34} {}", "  / blocking-plant hybrid floor", ratio_cells(&v.rtt_us.ratio(bf)));
            let _ = writeln!(text, "{:<34} {}", "  / physical floor", ratio_cells(&v.rtt_us.ratio(pf)));
            by_pairs.push(v);
        }
        Ok(by_pairs)
    }

    /// Q6a: real-time throttling and stalls per run (the daemon's spin gaps > 10 ms, responses
    /// > 10 ms, its rests for the budget per second and as a share of the plant's wall time).
    fn stalls_table(&mut self) -> std::collections::BTreeMap<String, Stalls> {
        let text = &mut self.text;
        *text += "\nQ6a real-time throttling and stalls per run (daemon: gaps > 10 ms in its spin loops, i.e. off its CPU, and responses > 10 ms; rests the budget asked for)\n";
        let _ = writeln!(
            text,
            "{:<44} {:>10} {:>12} {:>12} {:>12} {:>10}",
            "", "spin gaps", "longest ms", "resp >10 ms", "rests /s", "rest %"
        );
        let mut stalls = std::collections::BTreeMap::new();
        for (name, r) in &self.stall_rows {
            let st = &r.stalls;
            let wall = r.plant_wall_s.max(1e-9);
            let (rests, rest_ms) = (r.wait_outcomes.budget_rests as f64, r.wait_outcomes.budget_rest_ms);
            let _ = writeln!(
                text,
                "{:<44} {:>10} {:>12.1} {:>12} {:>12.0} {:>10.1}",
                name,
                st.spin_gaps,
                st.longest_spin_gap_ms,
                st.responses_over,
                rests / wall,
                100.0 * rest_ms * 1e-3 / wall
            );
            stalls.insert(name.clone(), st.clone());
        }
        stalls
    }

    /// Q6: memory and real-time hygiene per run: resident memory at start, end and peak, page
    /// faults and allocations per cycle (1 kHz event hybrid, the spinning plant, the joints runs).
    fn memory_table(&mut self, one: Option<&RateSummary>) {
        self.text +=
            "\nQ6 memory and real-time hygiene per run (resident kB at start → end, peak; per cycle in steady state)\n";
        let mut rows = Vec::new();
        if let Some(one) = one {
            rows.push(("1 kHz event hybrid".to_string(), one.rmc_event["hybrid"].clone()));
            rows.push(("1 kHz event spin, spinning plant".to_string(), one.rmc_spinning_plant["spin"].clone()));
        }
        rows.append(&mut self.memory);
        let opt = |x: Option<f64>| x.map_or("null".to_string(), |x| Value::from(x).to_string());
        for (name, r) in &rows {
            let (d, s) = (&r.rss_kb.rmcd, &r.rss_kb.rmc_sim);
            let _ = writeln!(
                self.text,
                "{:<22} rmcd {} → {} kB (peak {}), rmc-sim {} → {} kB (peak {}); rmcd page faults/cycle {}, allocations/cycle {} (iceoryx2's publisher loan), rmc-sim allocations/cycle {}",
                name,
                d[0],
                d[1],
                d[2],
                s[0],
                s[1],
                s[2],
                Value::from(r.page_faults_per_cycle),
                opt(r.allocations_per_cycle),
                Value::from(r.sim_allocations_per_cycle)
            );
        }
    }

    /// Q7: the in-process cost of the control step and the dynamics against joint count
    /// (synthetic chains of 2–16 joints and the built-in arms), with `scaling.png`.
    fn scaling(&mut self) -> Result<Vec<scaling::Row>> {
        self.p.next("in process: control step and dynamics against joint count");
        let (per, batches) = if self.plan.quick { (200, 5) } else { (2000, 15) };
        let mut rows = Vec::new();
        for n in [2usize, 4, 6, 8, 10, 12, 14, 16] {
            let m = rmc_dynamics::toml_model::from_str(&scaling::synthetic_chain_toml(n), "synthetic")
                .map_err(|e| anyhow!("{e}"))?;
            rows.push(scaling::measure(&m, per, batches));
        }
        for name in ["kelly-2link", "ur5", "panda"] {
            rows.push(scaling::measure(&rmc_dynamics::builtin(name).map_err(|e| anyhow!("{e}"))?, per, batches));
        }
        self.text += "\nQ7 cost against joint count (ns per call, median)\n";
        let _ = writeln!(
            self.text,
            "{:<14} {:>6} {:>12} {:>12} {:>9} {:>9} {:>9} {:>9} {:>9}",
            "model", "joints", "step pre", "step online", "RNEA", "CRBA", "Coriolis", "ABA", "CRBA+Chol"
        );
        for r in &rows {
            let _ = writeln!(
                self.text,
                "{:<14} {:>6} {:>12.0} {:>12.0} {:>9.0} {:>9.0} {:>9.0} {:>9.0} {:>9.0}",
                r.model,
                r.joints,
                r.step_precomputed_ns,
                r.step_online_ns,
                r.rnea_ns,
                r.crba_ns,
                r.coriolis_ns,
                r.aba_ns,
                r.cholesky_ns
            );
        }
        scaling_chart(&self.ctx.out.join("scaling.png"), &rows)?;
        Ok(rows)
    }

    /// Q8: the pair at 1 kHz and cyclictest side by side for `w` s (cyclictest one priority
    /// below the daemon): rmc's misses against the host's wake-ups later than 800 µs.
    fn window(&mut self, w: f64) -> Result<Option<Window>> {
        let Some(b) = self.plan.ct_bin.clone() else { return Ok(None) };
        self.p.next(&format!("window: the pair at 1 kHz and cyclictest side by side for {w} s"));
        let (out, cpu) = (self.ctx.out.clone(), self.ctx.cpu);
        let scen = scenario_at(&out, 1000.0)?;
        let hist = out.join("window-cyclictest.hist");
        let prio = self.ctx.priority.saturating_sub(1);
        let ct = std::thread::spawn(move || cyclictest::run(&b, cpu, prio, 1000, w, &hist));
        let o = self.ctx.rmc("window", Some(&scen), "realtime", &["--wait", "hybrid"], "block", w)?;
        let c = ct.join().map_err(|_| anyhow!("cyclictest thread panicked"))??;
        let stalls = over(&out.join("window-cyclictest.hist"), 800, c.overflows);
        let _ = writeln!(
            self.text,
            "\nQ8 the same {w} s window at 1 kHz: rmc misses {} of {} states; cyclictest (CPU {cpu}, SCHED_FIFO {prio}) wake-ups later than 800 µs: {stalls} of {}",
            o.sim.misses,
            o.sim.cycles,
            c.latency.len()
        );
        Ok(Some(Window {
            seconds: w,
            rmc: run_figures(&o),
            cyclictest_latency_us: pct(&c.latency),
            cyclictest_over_deadline: stalls,
        }))
    }

    /// `latency.png` (the 1 kHz overlay) and the targets table.
    fn finish_report(&mut self) -> Result<()> {
        if !self.overlay.is_empty() {
            rmc_plots::percentiles(
                &self.ctx.out.join("latency.png"),
                "round trip at 1 kHz: rmc against the physical floor and the blocking-plant floors",
                "µs",
                &self.overlay,
            )?;
        }
        self.text += "\nTargets\n";
        for t in &self.targets {
            let _ = writeln!(self.text, "  {} {}: {}", if t.met { "MET   " } else { "MISSED" }, t.target, t.figure);
        }
        Ok(())
    }
}

/// `scaling.png`: ns per call against joints for the synthetic chains, log scale.
fn scaling_chart(path: &Path, rows: &[scaling::Row]) -> Result<()> {
    let synth: Vec<&scaling::Row> = rows.iter().filter(|r| r.model.starts_with("chain")).collect();
    let series = |label: &str, f: fn(&scaling::Row) -> f64, c: usize| {
        rmc_plots::Series::new(label, synth.iter().map(|r| (r.joints as f64, f(r))).collect(), c)
    };
    rmc_plots::chart(
        path,
        &rmc_plots::Chart {
            title: "cost against joint count (synthetic chains)".into(),
            x_label: "joints".into(),
            y_label: "ns per call (median)".into(),
            y_scale: rmc_plots::Scale::Log,
            series: vec![
                series("control step, precomputed", |r| r.step_precomputed_ns, 0),
                series("control step, online", |r| r.step_online_ns, 1),
                series("RNEA", |r| r.rnea_ns, 2),
                series("CRBA", |r| r.crba_ns, 3),
                series("Coriolis matrix", |r| r.coriolis_ns, 4),
                series("ABA", |r| r.aba_ns, 5),
                series("CRBA + Cholesky", |r| r.cholesky_ns, 6),
            ],
        },
    )?;
    Ok(())
}

/// A ratio target: both percentiles `keys` of the ratios `q` at most `limit`.
fn target(what: String, q: &Ratios, keys: [&str; 2], limit: f64) -> Target {
    let r = |k: &str| q.get(k).unwrap_or(f64::NAN);
    let ok = keys.iter().all(|k| r(k) <= limit);
    let name = |k: &str| if k == "p999" { "p99.9".to_string() } else { k.to_string() };
    target_of(what, ok, format!("{} ×{:.2}, {} ×{:.2}", name(keys[0]), r(keys[0]), name(keys[1]), r(keys[1])))
}

/// Samples of cyclictest's histogram above `limit_us`, plus its `overflows`.
fn over(hist: &Path, limit_us: u64, overflows: u64) -> u64 {
    let text = std::fs::read_to_string(hist).unwrap_or_default();
    let mut n = 0;
    for l in text.lines().filter(|l| !l.starts_with('#')) {
        let mut f = l.split_whitespace();
        if let (Some(Ok(us)), Some(Ok(k))) = (f.next().map(str::parse::<u64>), f.next().map(str::parse::<u64>))
            && us > limit_us
        {
            n += k;
        }
    }
    n + overflows
}

/// The (quantile, µs) points of a histogram of ns, five per half-distance to 1.
fn quantiles(h: &Histogram<u64>) -> Vec<(f64, f64)> {
    if h.is_empty() {
        return Vec::new();
    }
    h.iter_quantiles(5).map(|v| (v.quantile_iterated_to(), v.value_iterated_to() as f64 / 1000.0)).collect()
}

/// The (quantile, µs) points of a `.hgrm` file (none when unreadable).
fn hgrm_points(path: &Path) -> Vec<(f64, f64)> {
    std::fs::read_to_string(path)
        .ok()
        .and_then(|t| rmc_latency::parse_hgrm(&t).ok())
        .map(|rows| rows.iter().map(|r| (r.quantile, r.value)).collect())
        .unwrap_or_default()
}

/// Adds the samples of a `.hgrm` (µs) into a histogram of ns: each row's new samples (its total
/// count less the previous row's) at the row's value.
fn merge_hgrm(h: &mut Histogram<u64>, path: &Path) {
    let mut seen = 0u64;
    for r in std::fs::read_to_string(path).ok().and_then(|t| rmc_latency::parse_hgrm(&t).ok()).unwrap_or_default() {
        if r.count > seen {
            h.saturating_record_n((r.value * 1000.0) as u64, r.count - seen);
            seen = r.count;
        }
    }
}

/// The figures of one rmc run that the tables use, read from rmcd's and rmc-sim's summaries
/// (absent figures read as zero or empty).
fn run_figures(o: &PairOutcome) -> RunFigures {
    let (serve, sim) = (o.serve_json(), o.sim_json());
    let (serve, sim) = (&serve, &sim);
    let m = &serve["metrics"];
    let p = |v: &Value| Percentiles::from_value(v);
    let u = |v: &Value| v.as_u64().unwrap_or(0);
    let f = |v: &Value| v.as_f64().unwrap_or(0.0);
    fn typed<T: serde::de::DeserializeOwned + Default>(v: &Value) -> T {
        serde_json::from_value(v.clone()).unwrap_or_default()
    }
    RunFigures {
        rtt_us: p(&sim["rtt_us"]),
        response_us: p(&m["response_us"]),
        phases_us: summary::Phases {
            state_age: p(&m["state_age_us"]),
            compute: p(&m["compute_us"]),
            send: p(&m["send_us"]),
            notify: p(&m["notify_us"]),
            bookkeeping: p(&m["bookkeeping_us"]),
            response: p(&m["response_us"]),
        },
        notifies_skipped: u(&serve["notifies_skipped"]),
        wait_outcomes: typed(&serve["wait_outcomes"]),
        stalls: typed(&serve["stalls"]),
        rt_budget: serve["rt_budget"].clone(),
        plant_wait: sim["wait"].as_str().unwrap_or("").to_string(),
        plant_wall_s: f(&sim["wall_s"]),
        plant_budget_rests: u(&sim["budget_rests"]),
        compute_us: p(&m["compute_us"]),
        wake_lateness_us: p(&m["wake_lateness_us"]),
        plant_wake_lateness_us: p(&sim["wake_lateness_us"]),
        misses: u(&sim["misses"]),
        misses_late_state: u(&sim["misses_late_state"]),
        late: u(&sim["late"]),
        plant_cycles: u(&sim["cycles"]),
        plant_overruns: u(&sim["plant_overruns"]),
        cycles_per_s: f(&sim["cycles_per_s"]),
        daemon_cycles: u(&serve["cycles"]),
        daemon_misses: u(&serve["deadline_misses"]),
        faults: u(&serve["faults"]),
        realtime_granted: serve["realtime_granted"].as_bool().unwrap_or(false)
            && sim["realtime"]["granted"].as_bool().unwrap_or(false),
        page_faults_per_cycle: f(&serve["page_faults_per_cycle"]),
        allocations_per_cycle: serve["allocations"]["steady_state_per_cycle"].as_f64(),
        sim_allocations_per_cycle: f(&sim["allocations_per_cycle"]),
        rss_kb: summary::Rss {
            rmcd: [o.serve_rss_kb.0, o.serve_rss_kb.1, o.serve_rss_kb.2],
            rmc_sim: [o.sim_rss_kb.0, o.sim_rss_kb.1, o.sim_rss_kb.2],
        },
        ratio_to_floor: None,
        ratio_to_physical_floor: None,
        response_ratio_to_physical_floor: None,
        ratio_to_cyclictest: None,
    }
}

/// `k` sim/daemon pairs at once with separate robot names, daemons spread over the CPUs.
fn pairs_at_once(ctx: &Ctx, k: usize, scen: &Path) -> Result<Vec<PairOutcome>> {
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let period = rmc_config::Scenario::load(scen).map_err(|e| anyhow!("{e}"))?.plant().period_s;
    let handles: Vec<_> = (0..k)
        .map(|i| {
            let dir = ctx.out.join("runs").join(format!("pairs{k}-{i}"));
            let mut o = PairOptions::new(&ctx.robot(&format!("pair{i}")), "paper", ctx.duration, &dir, period);
            o.config = Some(scen.to_path_buf());
            o.rmcd = Some(ctx.rmcd.clone());
            let (dcpu, pcpu) = ((ctx.cpu + i) % cores, (ctx.plant_cpu + i) % cores);
            o.sim_cpu = Some(pcpu);
            o.serve_args = ["--wait", "hybrid", "--cpu", &dcpu.to_string(), "--priority", &ctx.priority.to_string()]
                .iter()
                .map(|s| s.to_string())
                .collect();
            std::thread::spawn(move || {
                std::fs::create_dir_all(&o.dir)?;
                pair::run_pair(&o, "pair", &Arc::new(AtomicBool::new(false)))
            })
        })
        .collect();
    handles.into_iter().map(|h| h.join().map_err(|_| anyhow!("a pair thread panicked"))?).collect()
}
