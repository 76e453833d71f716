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
use rmc_benches::{cyclictest, scaling};
use rmc_harness::demo::pair::{self, PairOptions, PairOutcome};
use serde_json::{Value, json};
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
fn pct(h: &Histogram<u64>) -> Value {
    rmc_latency::percentiles_us(h)
}

const KEYS: [&str; 5] = ["p50", "p99", "p999", "p9999", "max"];

fn ratio(a: &Value, b: &Value) -> Value {
    let mut m = serde_json::Map::new();
    for k in KEYS {
        if let (Some(x), Some(y)) = (a[k].as_f64(), b[k].as_f64())
            && y > 0.0
        {
            m.insert(k.into(), json!(x / y));
        }
    }
    Value::Object(m)
}

fn cells(v: &Value) -> String {
    KEYS.iter()
        .map(|k| v[*k].as_f64().map(|x| format!("{x:>10.1}")).unwrap_or_else(|| format!("{:>10}", "–")))
        .collect::<Vec<_>>()
        .join(" ")
}

fn ratio_cells(v: &Value) -> String {
    KEYS.iter()
        .map(|k| {
            v[*k].as_f64().map(|x| format!("{:>10}", format!("×{x:.2}"))).unwrap_or_else(|| format!("{:>10}", "–"))
        })
        .collect::<Vec<_>>()
        .join(" ")
}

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
    fn robot(&self, tag: &str) -> String {
        let c = self.counter.get();
        self.counter.set(c + 1);
        format!("bench{}-{tag}-{c}", self.run_id)
    }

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

fn machine(cpu: usize, priority: u8) -> Value {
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
    json!({
        "cpu_model": model, "kernel": kernel, "cores": cores,
        "sched_fifo_granted": grant.0, "grant": grant.1,
        "sched_rt_runtime_us": std::fs::read_to_string("/proc/sys/kernel/sched_rt_runtime_us").unwrap_or_default().trim(),
    })
}

fn floor_json(r: &FloorRun) -> Value {
    json!({"rtt_us": pct(&r.rtt), "misses": r.misses, "sent": r.sent, "rate_per_s": r.sent as f64 / r.wall_s.max(1e-9)})
}

/// One rmc run of the tables: its tag (folder under `runs/`), the plant's and the daemon's wait.
struct RunSpec {
    key: String,
    plant: &'static str,
    wait: &'static str,
}

fn label(r: &RunSpec) -> String {
    format!("rmc {}, {} plant", r.wait, if r.plant == "spin" { "spinning" } else { "blocking" })
}

fn bench(a: &Args) -> Result<()> {
    let quick = a.quick;
    let duration = a.duration.unwrap_or(if quick { 2.0 } else { 10.0 });
    if !(duration > 0.0 && duration.is_finite()) {
        return Err(anyhow!("--duration: expected a positive number of seconds, got {duration}"));
    }
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let cpu = a.cpu.unwrap_or(cores - 1);
    let plant_cpu = a.plant_cpu.unwrap_or(0);
    std::fs::create_dir_all(&a.out).with_context(|| format!("--out {}", a.out.display()))?;
    let me = std::env::current_exe()?;
    let rmcd = pair::find_binary("rmcd")?;
    pair::find_binary("rmc-sim")?;
    let ctx = Ctx {
        out: a.out.clone(),
        cpu,
        plant_cpu,
        priority: a.priority,
        duration,
        me,
        rmcd,
        run_id: std::process::id(),
        counter: std::cell::Cell::new(0),
    };
    let ct_bin = cyclictest::find();
    let rates: Vec<f64> = if quick { vec![1000.0] } else { vec![1000.0, 10_000.0] };
    let waits = [Wait::Spin, Wait::Block, Wait::Hybrid];
    let periodic_waits: Vec<Wait> = if quick { vec![Wait::Hybrid] } else { waits.to_vec() };
    // The spinning plant against each wait of the daemon (quick: the spin wait, target 3's).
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
    let planned = rates.len() as f64 * per_rate + lockstep + joints + pairs + scaling_s + window;
    let steps = rates.len() * (4 + waits.len() + rmc_runs)
        + 4
        + if quick { 0 } else { 5 }
        + usize::from(!a.no_scaling)
        + usize::from(a.window.is_some());
    let mach = machine(cpu, a.priority);
    let budget = rmc_rt::budget::RtBudget::read();
    eprintln!(
        "rmc-bench: {} measurements of {duration} s, about {:.0} s in all{}; daemon side on CPU {cpu} at SCHED_FIFO {}, plant side on CPU {plant_cpu} at {} (rmc-sim: 70); {}",
        steps,
        planned,
        if quick { " (--quick)" } else { "" },
        a.priority,
        a.priority.saturating_sub(10),
        mach["grant"].as_str().unwrap_or("")
    );
    eprintln!(
        "rmc-bench: real-time budget: {}",
        budget.map_or("unknown (no /proc/sys/kernel/sched_rt_runtime_us)".to_string(), |b| b.describe())
    );
    if ct_bin.is_none() {
        eprintln!(
            "rmc-bench: cyclictest not found: the wake-up floor is SKIPPED (install it: apt-get install rt-tests)"
        );
    }
    let mut p = Progress { start: Instant::now(), planned_s: planned, step: 0, steps };
    let mut text = String::new();
    let mut summary = json!({"machine": mach, "duration_s": duration, "quick": quick, "cpu": cpu, "plant_cpu": plant_cpu, "priority": a.priority});
    summary["rt_budget"] = match budget {
        Some(b) => {
            json!({"sched_rt_runtime_us": b.runtime_us, "sched_rt_period_us": b.period_us, "kernel_share": b.kernel_share(), "busy_fraction": b.busy_fraction(), "unlimited": b.unlimited(), "text": b.describe()})
        }
        None => json!("unknown: /proc/sys/kernel/sched_rt_runtime_us not readable"),
    };
    let mut overlay: Vec<rmc_plots::Distribution> = Vec::new();
    let mut targets: Vec<(String, bool, String)> = Vec::new();
    let mut physical_text = String::from(
        "\nQ0 the physical floor: two processes that both spin, back to back (rmc's JointState out, TorqueCommand back, rmc's QoS; the pong rests within the real-time budget, the ping polls until the deadline)\n",
    );
    let _ = writeln!(
        physical_text,
        "{:<34} {:>10} {:>10} {:>10} {:>10} {:>10} {:>12}",
        "(µs)", "p50", "p99", "p99.9", "p99.99", "max", "round trips"
    );
    let mut stall_rows: Vec<(String, Value)> = Vec::new();

    for &rate in &rates {
        let period_ns = (1e9 / rate) as u64;
        let deadline_ns = period_ns * 8 / 10;
        let tag = format!("{rate:.0}hz");
        let scen = scenario_at(&a.out, rate)?;
        let mut floor = serde_json::Map::new();
        let mut rmc_event = serde_json::Map::new();
        let mut rmc_spinning = serde_json::Map::new();
        let mut rmc_periodic = serde_json::Map::new();
        // The physical floor first: both sides spin.
        p.next(&format!("floor: the physical floor (both spin), {rate:.0} Hz"));
        let phys = ctx.iox_floor(Wait::Spin, PingWait::Spin, period_ns, deadline_ns)?;
        ctx.write_hgrm(&format!("floor-physical-{tag}"), &phys.rtt)?;
        if rate == 1000.0 {
            overlay.push(rmc_plots::Distribution {
                label: "physical floor (both spin)".into(),
                points: quantiles(&phys.rtt),
            });
            summary["physical_floor"] =
                json!({"rate_hz": rate, "rtt_us": pct(&phys.rtt), "sent": phys.sent, "misses": phys.misses});
        }
        let _ = writeln!(
            physical_text,
            "{:<34} {} {:>12}",
            format!("physical floor, {rate:.0} Hz"),
            cells(&pct(&phys.rtt)),
            phys.rtt.len()
        );
        floor.insert("physical".into(), floor_json(&phys));
        let pf = pct(&phys.rtt);
        for w in waits {
            p.next(&format!("floor: blocking plant, pong {} wait, {rate:.0} Hz", w.name()));
            let r = ctx.iox_floor(w, PingWait::Block, period_ns, deadline_ns)?;
            ctx.write_hgrm(&format!("floor-iox-{}-{tag}", w.name()), &r.rtt)?;
            if rate == 1000.0 && w != Wait::Block {
                overlay.push(rmc_plots::Distribution {
                    label: format!("floor, blocking plant, {}", w.name()),
                    points: quantiles(&r.rtt),
                });
            }
            floor.insert(format!("blocking_plant_{}", w.name()), floor_json(&r));
        }
        p.next(&format!("floor: unix-socket ping-pong, {rate:.0} Hz"));
        let r = ctx.uds_floor(period_ns, deadline_ns)?;
        ctx.write_hgrm(&format!("floor-uds-{tag}"), &r.rtt)?;
        floor.insert("unix_socket".into(), floor_json(&r));
        if rate == 1000.0 {
            overlay.push(rmc_plots::Distribution {
                label: "floor unix socket (blocking)".into(),
                points: quantiles(&r.rtt),
            });
        }
        p.next(&format!("floor: cyclictest on CPU {cpu}, SCHED_FIFO {}, {} µs", a.priority, period_ns / 1000));
        let ct = match &ct_bin {
            Some(b) => {
                let c = cyclictest::run(
                    b,
                    cpu,
                    a.priority,
                    period_ns / 1000,
                    duration,
                    &a.out.join(format!("cyclictest-{tag}.hist")),
                )?;
                ctx.write_hgrm(&format!("floor-cyclictest-{tag}"), &c.latency)?;
                if rate == 1000.0 {
                    overlay.push(rmc_plots::Distribution {
                        label: "floor cyclictest wake-up".into(),
                        points: quantiles(&c.latency),
                    });
                }
                let v = json!({"latency_us": pct(&c.latency), "overflows": c.overflows, "max_us": c.max_us, "samples": c.latency.len()});
                floor.insert("cyclictest".into(), v.clone());
                Some(v)
            }
            None => {
                floor
                    .insert("cyclictest".into(), json!("skipped: cyclictest not installed (apt-get install rt-tests)"));
                None
            }
        };
        let mut runs: Vec<RunSpec> = Vec::new();
        for w in waits {
            runs.push(RunSpec { key: format!("event-{}-{tag}", w.name()), plant: "block", wait: w.name() });
        }
        for &w in &spinning_plant_waits {
            runs.push(RunSpec { key: format!("event-{}-spinplant-{tag}", w.name()), plant: "spin", wait: w.name() });
        }
        for r in &runs {
            p.next(&format!("rmc: event trigger, {} wait, {} plant, {rate:.0} Hz", r.wait, r.plant));
            let o =
                ctx.rmc(&r.key, Some(&scen), "realtime", &["--trigger", "event", "--wait", r.wait], r.plant, duration)?;
            let v = run_json(&o);
            if rate == 1000.0 && (r.wait != "block" && (r.plant == "block" || r.wait == "spin")) {
                overlay.push(rmc_plots::Distribution {
                    label: format!("{} (round trip)", label(r)),
                    points: hgrm_points(&a.out.join(format!("runs/{}/plant/rtt.hgrm", r.key))),
                });
            }
            stall_rows.push((format!("{} {rate:.0} Hz", label(r)), v.clone()));
            if r.plant == "spin" {
                rmc_spinning.insert(r.wait.into(), v);
            } else {
                rmc_event.insert(r.wait.into(), v);
            }
        }
        for &w in &periodic_waits {
            p.next(&format!("rmc: periodic trigger, {} wait, {rate:.0} Hz", w.name()));
            let o = ctx.rmc(
                &format!("periodic-{}-{tag}", w.name()),
                Some(&scen),
                "realtime",
                &["--trigger", "periodic", "--wait", w.name()],
                "block",
                duration,
            )?;
            let v = run_json(&o);
            stall_rows.push((format!("rmc periodic {}, blocking plant {rate:.0} Hz", w.name()), v.clone()));
            rmc_periodic.insert(w.name().into(), v);
        }
        // Tables.
        text += &header(&format!(
            "Q1 round trip, rmc (rmc-sim → rmcd → rmc-sim, event trigger) against the physical floor and the blocking-plant floors, {rate:.0} Hz"
        ));
        let _ = writeln!(text, "{:<34} {}", "physical floor (both spin)", cells(&pf));
        for w in waits {
            let f = &floor[&format!("blocking_plant_{}", w.name())]["rtt_us"];
            let r = &rmc_event[w.name()]["rtt_us"];
            let qb = ratio(r, f);
            let qp = ratio(r, &pf);
            let _ = writeln!(text, "{:<34} {}", format!("blocking-plant floor, {}", w.name()), cells(f));
            let _ = writeln!(text, "{:<34} {}", format!("rmc {}, blocking plant", w.name()), cells(r));
            let _ = writeln!(text, "{:<34} {}", "  / blocking-plant floor", ratio_cells(&qb));
            let _ = writeln!(text, "{:<34} {}", "  / physical floor", ratio_cells(&qp));
            targets.push(target(
                format!(
                    "{rate:.0} Hz {}, blocking plant: round trip p50 and p99 ≤ 1.2 × blocking-plant floor",
                    w.name()
                ),
                &qb,
                ["p50", "p99"],
                1.2,
            ));
            rmc_event[w.name()]["ratio_to_floor"] = qb;
            rmc_event[w.name()]["ratio_to_physical_floor"] = qp;
        }
        for &w in &spinning_plant_waits {
            let r = &rmc_spinning[w.name()]["rtt_us"];
            let qp = ratio(r, &pf);
            let _ = writeln!(text, "{:<34} {}", format!("rmc {}, spinning plant", w.name()), cells(r));
            let _ = writeln!(text, "{:<34} {}", "  / physical floor", ratio_cells(&qp));
            let f = &floor[&format!("blocking_plant_{}", w.name())]["rtt_us"];
            let _ = writeln!(text, "{:<34} {}", "  / blocking-plant floor", ratio_cells(&ratio(r, f)));
            rmc_spinning[w.name()]["ratio_to_physical_floor"] = qp;
        }
        let uds = &floor["unix_socket"]["rtt_us"];
        let _ = writeln!(text, "{:<34} {}", "unix socket (blocking) floor", cells(uds));
        let _ = writeln!(
            text,
            "{:<34} {}",
            "rmc block / unix socket",
            ratio_cells(&ratio(&rmc_event["block"]["rtt_us"], uds))
        );
        text += &header(&format!(
            "Q1b rmcd's response (state published → torque published) against the physical floor's round trip, {rate:.0} Hz"
        ));
        let _ = writeln!(text, "{:<34} {}", "physical floor, round trip", cells(&pf));
        for r in &runs {
            let v = if r.plant == "spin" { &rmc_spinning[r.wait] } else { &rmc_event[r.wait] };
            let resp = &v["response_us"];
            let _ = writeln!(text, "{:<34} {}", label(r), cells(resp));
            let q = ratio(resp, &pf);
            let _ = writeln!(text, "{:<34} {}", "  / physical floor", ratio_cells(&q));
            if r.plant == "spin" {
                rmc_spinning[r.wait]["response_ratio_to_physical_floor"] = q;
            } else {
                rmc_event[r.wait]["response_ratio_to_physical_floor"] = q;
            }
        }
        if rate == 1000.0 {
            let resp = &rmc_spinning["spin"]["response_us"];
            let (p50, p99) = (resp["p50"].as_f64().unwrap_or(f64::NAN), resp["p99"].as_f64().unwrap_or(f64::NAN));
            let fp50 = pf["p50"].as_f64().unwrap_or(f64::NAN);
            targets.push((
                "1 kHz event/spin, spinning plant: response p50 ≤ 2 × physical floor's p50 round trip, p99 ≤ 10 µs"
                    .into(),
                p50 <= 2.0 * fp50 && p99 <= 10.0,
                format!("p50 {p50:.2} µs (×{:.2} of {fp50:.2} µs), p99 {p99:.2} µs", p50 / fp50),
            ));
        }
        text += &format!(
            "\nQ1c where the response goes, per phase (µs; state_age: the plant's send and the wait's detection; compute: screening, law, shaping; send: iceoryx2 loan + copy + delivery; notify: the command event, none for a polling plant; bookkeeping: after the torque is out), {rate:.0} Hz\n{:<34} {:>10} {:>10} {:>10} {:>10} {:>10}\n",
            "", "p50", "p99", "p99.9", "p99.99", "max"
        );
        for r in &runs {
            let v = if r.plant == "spin" { &rmc_spinning[r.wait] } else { &rmc_event[r.wait] };
            let _ = writeln!(text, "{}", label(r));
            for ph in ["state_age", "compute", "send", "notify", "bookkeeping", "response"] {
                let c = &v["phases_us"][ph];
                if c["count"].as_u64().unwrap_or(0) > 0 {
                    let _ = writeln!(text, "{:<34} {}", format!("  {ph}"), cells(c));
                } else {
                    let _ = writeln!(text, "{:<34} {:>10}", format!("  {ph}"), "none");
                }
            }
        }
        text += &header(&format!("Q2 periodic trigger: rmcd's wake-up lateness against cyclictest, {rate:.0} Hz"));
        if let Some(c) = &ct {
            let _ = writeln!(text, "{:<34} {}", "cyclictest (floor)", cells(&c["latency_us"]));
        } else {
            let _ = writeln!(text, "{:<34} skipped: cyclictest not installed", "cyclictest (floor)");
        }
        for &w in &periodic_waits {
            let l = &rmc_periodic[w.name()]["wake_lateness_us"];
            let _ = writeln!(text, "{:<34} {}", format!("rmcd periodic {}", w.name()), cells(l));
            if let Some(c) = &ct {
                let q = ratio(l, &c["latency_us"]);
                let _ = writeln!(text, "{:<34} {}", format!("{} / cyclictest", w.name()), ratio_cells(&q));
                targets.push(target(
                    format!("{rate:.0} Hz periodic {}: wake-up p99 and p99.9 ≤ cyclictest's", w.name()),
                    &q,
                    ["p99", "p999"],
                    1.0,
                ));
                rmc_periodic[w.name()]["ratio_to_cyclictest"] = q;
            }
        }
        // Misses: rmc's against the host's (cyclictest's wake-ups later than the deadline).
        let deadline_us = deadline_ns / 1000;
        let host = ct.as_ref().map(|c| {
            let n = over(&a.out.join(format!("cyclictest-{tag}.hist")), deadline_us, c);
            (n, c["samples"].as_u64().unwrap_or(0))
        });
        text += &format!(
            "\nQ1d misses at {rate:.0} Hz (plant side: states without a torque by the {deadline_us} µs deadline), against the host's wake-ups later than the deadline (cyclictest, same CPU, priority and period, the same bench run)\n"
        );
        let share = |m: u64, n: u64| if n > 0 { 100.0 * m as f64 / n as f64 } else { f64::NAN };
        if let Some((m, n)) = host {
            let _ =
                writeln!(text, "{:<34} {:>8} of {:>8}  {:>7.3} %", "host: cyclictest over deadline", m, n, share(m, n));
        }
        let mut misses_json = serde_json::Map::new();
        let mut miss_row = |name: String, v: &Value, text: &mut String| {
            let (m, n) = (v["misses"].as_u64().unwrap_or(0), v["plant_cycles"].as_u64().unwrap_or(0));
            let _ = writeln!(text, "{:<34} {:>8} of {:>8}  {:>7.3} %", name, m, n, share(m, n));
            misses_json.insert(name, json!({"misses": m, "states": n, "percent": share(m, n)}));
        };
        for r in &runs {
            let v = if r.plant == "spin" { &rmc_spinning[r.wait] } else { &rmc_event[r.wait] };
            miss_row(label(r), v, &mut text);
        }
        for &w in &periodic_waits {
            miss_row(format!("rmc periodic {}, blocking plant", w.name()), &rmc_periodic[w.name()], &mut text);
        }
        if let Some((m, n)) = host {
            misses_json
                .insert("host_cyclictest_over_deadline".into(), json!({"samples": m, "of": n, "percent": share(m, n)}));
        }
        if rate == 10_000.0 {
            let pct_of = |v: &Value| share(v["misses"].as_u64().unwrap_or(0), v["plant_cycles"].as_u64().unwrap_or(0));
            for (name, v) in [
                ("10 kHz event/hybrid, blocking plant: misses ≤ 0.1 %", &rmc_event["hybrid"]),
                ("10 kHz event/spin, spinning plant: misses ≤ 0.1 %", &rmc_spinning["spin"]),
            ] {
                let x = pct_of(v);
                let h = host
                    .map(|(m, n)| format!("; host (cyclictest over {deadline_us} µs) {:.3} %", share(m, n)))
                    .unwrap_or_default();
                targets.push((name.into(), x <= 0.1, format!("{x:.3} %{h}")));
            }
        }
        summary[tag.as_str()] = json!({"floor": floor, "rmc_event": rmc_event, "rmc_spinning_plant": rmc_spinning, "rmc_periodic": rmc_periodic, "misses": misses_json});
    }
    text = physical_text + &text;

    // Lockstep throughput.
    p.next("floor: the physical floor in lockstep (both spin, as fast as answers come)");
    let lf = ctx.iox_floor(Wait::Spin, PingWait::Spin, 0, 100_000_000)?;
    let floor_rate = lf.sent as f64 / lf.wall_s.max(1e-9);
    let floor_rtt_us = pct(&lf.rtt);
    let mut lock = serde_json::Map::new();
    text += "\nQ3 lockstep throughput (rmc-sim --mode lockstep --wait spin, rmcd --wait spin; each side rests within the real-time budget)\n";
    let _ = writeln!(
        text,
        "{:<34} {:>12.0} round trips/s (round trip p50 {:.2} µs)",
        "physical floor, lockstep",
        floor_rate,
        floor_rtt_us["p50"].as_f64().unwrap_or(f64::NAN)
    );
    let panda = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/panda.toml");
    for (name, cfg, target_rate) in [("kelly-2link", None, 250_000.0), ("panda", Some(panda.as_path()), 150_000.0)] {
        p.next(&format!("rmc: lockstep, {name}"));
        let s = match cfg {
            Some(c) => rmc_config::Scenario::load(c)?,
            None => rmc_config::Scenario::default_scenario(),
        };
        let physics_ns = scaling::plant_cycle_ns(&s, 2000, if quick { 5 } else { 15 }).map_err(|e| anyhow!("{e}"))?;
        let o = ctx.rmc(&format!("lockstep-{name}"), cfg, "lockstep", &["--wait", "spin"], "spin", duration)?;
        let r = o.sim_json()["cycles_per_s"].as_f64().unwrap_or(0.0);
        let cycle_ns = 1e9 / r.max(1e-9);
        let floor_cycle_ns = 1e9 / floor_rate.max(1e-9);
        let ceiling = 1e9 / (physics_ns + floor_cycle_ns);
        let rest_share = o.sim_json()["budget_rest_ms"].as_f64().unwrap_or(0.0) * 1e-3
            / o.sim_json()["wall_s"].as_f64().unwrap_or(1.0).max(1e-9);
        let daemon_rest_share = o.serve_json()["wait_outcomes"]["budget_rest_ms"].as_f64().unwrap_or(0.0) * 1e-3
            / o.sim_json()["wall_s"].as_f64().unwrap_or(1.0).max(1e-9);
        let _ = writeln!(
            text,
            "{:<34} {:>12.0} cycles/s  (target ≥ {target_rate:.0}; ×{:.2} of the floor's round trips/s)",
            name,
            r,
            r / floor_rate
        );
        let _ = writeln!(
            text,
            "{:<34} cycle {:.2} µs = plant physics {:.2} µs (Plant::step + measure, {} substeps, in process) + floor round trip {:.2} µs + the rest {:.2} µs (rests for the budget: plant {:.1} %, daemon {:.1} % of the time); ceiling with this physics {:.0} cycles/s",
            "",
            cycle_ns * 1e-3,
            physics_ns * 1e-3,
            s.plant().substeps,
            floor_cycle_ns * 1e-3,
            (cycle_ns - physics_ns - floor_cycle_ns) * 1e-3,
            100.0 * rest_share,
            100.0 * daemon_rest_share,
            ceiling
        );
        targets.push((
            format!("lockstep {name} ≥ {target_rate:.0} cycles/s"),
            r >= target_rate,
            format!("{r:.0} cycles/s (physics alone {:.2} µs a cycle)", physics_ns * 1e-3),
        ));
        stall_rows.push((format!("lockstep {name}"), run_json(&o)));
        lock.insert(
            name.into(),
            json!({"cycles_per_s": r, "target": target_rate, "ratio_to_floor": r / floor_rate, "cycle_us": cycle_ns * 1e-3, "physics_us": physics_ns * 1e-3, "substeps": s.plant().substeps, "ceiling_with_physics_cycles_per_s": ceiling, "plant_rest_share": rest_share, "daemon_rest_share": daemon_rest_share, "run": run_json(&o)}),
        );
    }
    summary["lockstep"] = json!({"floor_round_trips_per_s": floor_rate, "floor_rtt_us": floor_rtt_us, "rmc": lock});

    // Round trip against joint count, and against pairs on one host.
    let mut memory = Vec::new();
    if !quick {
        let mut by_joints = vec![(2usize, summary["1000hz"]["rmc_event"]["hybrid"].clone())];
        let pf = summary["physical_floor"]["rtt_us"].clone();
        let bf = summary["1000hz"]["floor"]["blocking_plant_hybrid"]["rtt_us"].clone();
        text += &header("Q4 round trip against joint count (1 kHz, event, hybrid, blocking plant)");
        for (n, file) in [(6usize, "ur5.toml"), (7, "panda.toml")] {
            p.next(&format!("rmc: {n} joints ({file}), 1 kHz"));
            let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples").join(file);
            let o =
                ctx.rmc(&format!("joints-{n}"), Some(&cfg), "realtime", &["--wait", "hybrid"], "block", duration)?;
            by_joints.push((n, run_json(&o)));
        }
        for (n, r) in &by_joints {
            let _ = writeln!(text, "{:<34} {}", format!("{n} joints, round trip"), cells(&r["rtt_us"]));
            let _ =
                writeln!(text, "{:<34} {}", "  / blocking-plant hybrid floor", ratio_cells(&ratio(&r["rtt_us"], &bf)));
            let _ = writeln!(text, "{:<34} {}", "  / physical floor", ratio_cells(&ratio(&r["rtt_us"], &pf)));
            let _ = writeln!(text, "{:<34} {}", format!("{n} joints, rmcd compute"), cells(&r["compute_us"]));
            memory.push((format!("{n} joints"), r.clone()));
        }
        summary["by_joints"] = json!(by_joints.iter().map(|(n, r)| json!({"joints": n, "run": r})).collect::<Vec<_>>());
        text += &header(
            "Q5 round trip against sim/daemon pairs on one host (1 kHz, event, hybrid, blocking plant, 2 joints)",
        );
        let mut by_pairs = Vec::new();
        for k in [1usize, 2, 4] {
            p.next(&format!("rmc: {k} pair(s) at once"));
            let outs = pairs_at_once(&ctx, k, &scenario_at(&a.out, 1000.0)?)?;
            let mut h = rmc_latency::histogram();
            let mut misses = 0;
            for (i, o) in outs.iter().enumerate() {
                let path = a.out.join(format!("runs/pairs{k}-{i}/plant/rtt.hgrm"));
                merge_hgrm(&mut h, &path);
                misses += o.sim_json()["misses"].as_u64().unwrap_or(0);
            }
            let v = json!({"pairs": k, "rtt_us": pct(&h), "misses": misses});
            let _ = writeln!(
                text,
                "{:<34} {}   misses {misses}",
                format!("{k} pair(s), all round trips"),
                cells(&v["rtt_us"])
            );
            let _ =
                writeln!(text, "{:<34} {}", "  / blocking-plant hybrid floor", ratio_cells(&ratio(&v["rtt_us"], &bf)));
            let _ = writeln!(text, "{:<34} {}", "  / physical floor", ratio_cells(&ratio(&v["rtt_us"], &pf)));
            by_pairs.push(v);
        }
        summary["by_pairs"] = json!(by_pairs);
    }
    // Throttling and stalls: the control thread's spin loops (gaps > 10 ms) and responses > 10 ms.
    text += "\nQ6a real-time throttling and stalls per run (daemon: gaps > 10 ms in its spin loops, i.e. off its CPU, and responses > 10 ms; rests the budget asked for)\n";
    let _ = writeln!(
        text,
        "{:<44} {:>10} {:>12} {:>12} {:>12} {:>10}",
        "", "spin gaps", "longest ms", "resp >10 ms", "rests /s", "rest %"
    );
    let mut stalls_json = serde_json::Map::new();
    for (name, r) in &stall_rows {
        let st = &r["stalls"];
        let wall = r["plant_wall_s"].as_f64().unwrap_or(0.0).max(1e-9);
        let rests = r["wait_outcomes"]["budget_rests"].as_f64().unwrap_or(0.0);
        let rest_ms = r["wait_outcomes"]["budget_rest_ms"].as_f64().unwrap_or(0.0);
        let _ = writeln!(
            text,
            "{:<44} {:>10} {:>12.1} {:>12} {:>12.0} {:>10.1}",
            name,
            st["spin_gaps"],
            st["longest_spin_gap_ms"].as_f64().unwrap_or(0.0),
            st["responses_over"],
            rests / wall,
            100.0 * rest_ms * 1e-3 / wall
        );
        stalls_json.insert(name.clone(), st.clone());
    }
    summary["stalls"] = Value::Object(stalls_json);
    // Memory, page faults, allocations.
    text += "\nQ6 memory and real-time hygiene per run (resident kB at start → end, peak; per cycle in steady state)\n";
    let mut mem_rows = vec![("1 kHz event hybrid".to_string(), summary["1000hz"]["rmc_event"]["hybrid"].clone())];
    mem_rows.push((
        "1 kHz event spin, spinning plant".to_string(),
        summary["1000hz"]["rmc_spinning_plant"]["spin"].clone(),
    ));
    mem_rows.extend(memory);
    for (name, r) in &mem_rows {
        let _ = writeln!(
            text,
            "{:<22} rmcd {} → {} kB (peak {}), rmc-sim {} → {} kB (peak {}); rmcd page faults/cycle {}, allocations/cycle {} (iceoryx2's publisher loan), rmc-sim allocations/cycle {}",
            name,
            r["rss_kb"]["rmcd"][0],
            r["rss_kb"]["rmcd"][1],
            r["rss_kb"]["rmcd"][2],
            r["rss_kb"]["rmc_sim"][0],
            r["rss_kb"]["rmc_sim"][1],
            r["rss_kb"]["rmc_sim"][2],
            r["page_faults_per_cycle"],
            r["allocations_per_cycle"],
            r["sim_allocations_per_cycle"]
        );
    }

    // Scaling of the math.
    if !a.no_scaling {
        p.next("in process: control step and dynamics against joint count");
        let (per, batches) = if quick { (200, 5) } else { (2000, 15) };
        let mut rows = Vec::new();
        for n in [2usize, 4, 6, 8, 10, 12, 14, 16] {
            let m = rmc_dynamics::toml_model::from_str(&scaling::synthetic_chain_toml(n), "synthetic")
                .map_err(|e| anyhow!("{e}"))?;
            rows.push(scaling::measure(&m, per, batches));
        }
        for name in ["kelly-2link", "ur5", "panda"] {
            rows.push(scaling::measure(&rmc_dynamics::builtin(name).map_err(|e| anyhow!("{e}"))?, per, batches));
        }
        text += "\nQ7 cost against joint count (ns per call, median)\n";
        let _ = writeln!(
            text,
            "{:<14} {:>6} {:>12} {:>12} {:>9} {:>9} {:>9} {:>9} {:>9}",
            "model", "joints", "step pre", "step online", "RNEA", "CRBA", "Coriolis", "ABA", "CRBA+Chol"
        );
        for r in &rows {
            let _ = writeln!(
                text,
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
        let synth: Vec<&scaling::Row> = rows.iter().filter(|r| r.model.starts_with("chain")).collect();
        let series = |label: &str, f: fn(&scaling::Row) -> f64, c: usize| {
            rmc_plots::Series::new(label, synth.iter().map(|r| (r.joints as f64, f(r))).collect(), c)
        };
        rmc_plots::chart(
            &a.out.join("scaling.png"),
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
        summary["scaling_ns"] = json!(rows);
    }

    // The same window: the pair and cyclictest side by side.
    if let (Some(w), Some(b)) = (a.window, &ct_bin) {
        p.next(&format!("window: the pair at 1 kHz and cyclictest side by side for {w} s"));
        let scen = scenario_at(&a.out, 1000.0)?;
        let hist = a.out.join("window-cyclictest.hist");
        let (b2, prio) = (b.clone(), a.priority.saturating_sub(1));
        let ct = std::thread::spawn(move || cyclictest::run(&b2, cpu, prio, 1000, w, &hist));
        let o = ctx.rmc("window", Some(&scen), "realtime", &["--wait", "hybrid"], "block", w)?;
        let c = ct.join().map_err(|_| anyhow!("cyclictest thread panicked"))??;
        let stalls =
            over(&a.out.join("window-cyclictest.hist"), 800, &json!({"max_us": c.max_us, "overflows": c.overflows}));
        let _ = writeln!(
            text,
            "\nQ8 the same {w} s window at 1 kHz: rmc misses {} of {} states; cyclictest (CPU {cpu}, SCHED_FIFO {prio}) wake-ups later than 800 µs: {stalls} of {}",
            o.sim_json()["misses"],
            o.sim_json()["cycles"],
            c.latency.len()
        );
        summary["window"] = json!({"seconds": w, "rmc": run_json(&o), "cyclictest_latency_us": pct(&c.latency), "cyclictest_over_deadline": stalls});
    }

    if !overlay.is_empty() {
        rmc_plots::percentiles(
            &a.out.join("latency.png"),
            "round trip at 1 kHz: rmc against the physical floor and the blocking-plant floors",
            "µs",
            &overlay,
        )?;
    }
    text += "\nTargets\n";
    for (what, ok, fig) in &targets {
        let _ = writeln!(text, "  {} {what}: {fig}", if *ok { "MET   " } else { "MISSED" });
    }
    summary["targets"] =
        json!(targets.iter().map(|(w, ok, f)| json!({"target": w, "met": ok, "figure": f})).collect::<Vec<_>>());
    summary["wall_s"] = json!(p.start.elapsed().as_secs_f64());
    std::fs::write(a.out.join("bench-summary.json"), serde_json::to_string_pretty(&summary)?)?;
    std::fs::write(a.out.join("bench-report.txt"), &text)?;
    println!("{text}");
    println!(
        "machine: {} ({} cores, kernel {}); SCHED_FIFO granted: {}. Files: {}/bench-summary.json, bench-report.txt, *.hgrm, latency.png{}, runs/",
        summary["machine"]["cpu_model"].as_str().unwrap_or("?"),
        summary["machine"]["cores"],
        summary["machine"]["kernel"].as_str().unwrap_or("?"),
        summary["machine"]["sched_fifo_granted"],
        a.out.display(),
        if a.no_scaling { "" } else { ", scaling.png" }
    );
    Ok(())
}

/// A ratio target: both percentiles `keys` of the ratios `q` at most `limit`.
fn target(what: String, q: &Value, keys: [&str; 2], limit: f64) -> (String, bool, String) {
    let r = |k: &str| q[k].as_f64().unwrap_or(f64::NAN);
    let ok = keys.iter().all(|k| r(k) <= limit);
    let name = |k: &str| if k == "p999" { "p99.9".to_string() } else { k.to_string() };
    (what, ok, format!("{} ×{:.2}, {} ×{:.2}", name(keys[0]), r(keys[0]), name(keys[1]), r(keys[1])))
}

/// Samples of cyclictest's histogram above `limit_us` (overflows included).
fn over(hist: &Path, limit_us: u64, c: &Value) -> u64 {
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
    n + c["overflows"].as_u64().unwrap_or(0)
}

fn quantiles(h: &Histogram<u64>) -> Vec<(f64, f64)> {
    if h.is_empty() {
        return Vec::new();
    }
    h.iter_quantiles(5).map(|v| (v.quantile_iterated_to(), v.value_iterated_to() as f64 / 1000.0)).collect()
}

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

/// The figures of one rmc run that the tables use.
fn run_json(o: &PairOutcome) -> Value {
    let m = &o.serve_json()["metrics"];
    json!({
        "rtt_us": o.sim_json()["rtt_us"],
        "response_us": m["response_us"],
        "phases_us": {
            "state_age": m["state_age_us"], "compute": m["compute_us"], "send": m["send_us"],
            "notify": m["notify_us"], "bookkeeping": m["bookkeeping_us"], "response": m["response_us"],
        },
        "notifies_skipped": o.serve_json()["notifies_skipped"],
        "wait_outcomes": o.serve_json()["wait_outcomes"],
        "stalls": o.serve_json()["stalls"],
        "rt_budget": o.serve_json()["rt_budget"],
        "plant_wait": o.sim_json()["wait"],
        "plant_wall_s": o.sim_json()["wall_s"],
        "plant_budget_rests": o.sim_json()["budget_rests"],
        "compute_us": m["compute_us"],
        "wake_lateness_us": m["wake_lateness_us"],
        "plant_wake_lateness_us": o.sim_json()["wake_lateness_us"],
        "misses": o.sim_json()["misses"],
        "late": o.sim_json()["late"],
        "plant_cycles": o.sim_json()["cycles"],
        "plant_overruns": o.sim_json()["plant_overruns"],
        "cycles_per_s": o.sim_json()["cycles_per_s"],
        "daemon_cycles": o.serve_json()["cycles"],
        "daemon_misses": o.serve_json()["deadline_misses"],
        "faults": o.serve_json()["faults"],
        "realtime_granted": o.serve_json()["realtime_granted"].as_bool().unwrap_or(false) && o.sim_json()["realtime"]["granted"].as_bool().unwrap_or(false),
        "page_faults_per_cycle": o.serve_json()["page_faults_per_cycle"],
        "allocations_per_cycle": o.serve_json()["allocations"]["steady_state_per_cycle"],
        "sim_allocations_per_cycle": o.sim_json()["allocations_per_cycle"],
        "rss_kb": {"rmcd": [o.serve_rss_kb.0, o.serve_rss_kb.1, o.serve_rss_kb.2], "rmc_sim": [o.sim_rss_kb.0, o.sim_rss_kb.1, o.sim_rss_kb.2]},
    })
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
