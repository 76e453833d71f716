//! What the people who run rmcd see, against real processes: the Prometheus endpoint scraped by
//! a real HTTP client and parsed by a real parser, MCAP recordings (read by the `mcap` crate's
//! own reader, after a clean stop and after `kill -9` of the writer), `rmcd export`, the fleet
//! view (`rmcd status --all`), remote lifecycle requests refused without the daemon's opt-in,
//! journald priorities, and — when iceoryx2's Zenoh tunnel is installed — the status of a
//! robot read from a second iceoryx2 domain through it.
//!
//! They run on a loaded two-vCPU VM in a debug build: they assert behaviour, never speed.
use rmc_tests::{Guard, NO_MISS_FAULT, NotifySocket, bin, json_of, scenario_with, unique_robot, until_state};
use std::io::{BufRead, Read, Write};
use std::net::TcpStream;
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::sync::mpsc::{Receiver, channel};
use std::time::{Duration, Instant};

static SERIAL: Mutex<()> = Mutex::new(());
fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// A running `rmcd serve`, its stderr lines streamed.
struct Daemon {
    guard: Guard,
    lines: Receiver<String>,
}

impl Daemon {
    /// Starts `rmcd serve --robot R --json --quiet --priority 0 EXTRA…`, waits for READY=1.
    fn start(robot: &str, extra: &[&str]) -> Daemon {
        let sock = NotifySocket::new(robot);
        let mut c = Command::new(bin("rmcd"));
        c.args(["serve", "--robot", robot, "--json", "--quiet", "--priority", "0"])
            .args(extra)
            .env("NOTIFY_SOCKET", &sock.path)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        let mut child = c.spawn().expect("spawn rmcd serve");
        let stderr = child.stderr.take().expect("stderr");
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for l in std::io::BufReader::new(stderr).lines().map_while(Result::ok) {
                let _ = tx.send(l);
            }
        });
        assert!(sock.wait_for("READY=1", Duration::from_secs(90)), "rmcd serve never became ready");
        Daemon { guard: Guard(Some(child)), lines }
    }

    /// The first stderr line containing `needle` within `limit`.
    fn line_with(&self, needle: &str, limit: Duration) -> String {
        let t = Instant::now();
        while t.elapsed() < limit {
            if let Ok(l) = self.lines.recv_timeout(Duration::from_millis(100))
                && l.contains(needle)
            {
                return l;
            }
        }
        panic!("no stderr line with {needle:?} within {limit:?}");
    }

    /// The metrics address from `metrics on http://ADDR/metrics`.
    fn metrics_addr(&self) -> String {
        let l = self.line_with("metrics on http://", Duration::from_secs(30));
        l.split("http://").nth(1).and_then(|r| r.strip_suffix("/metrics")).expect("address").to_string()
    }

    /// SIGTERM, then the summary JSON.
    fn stop(self) -> serde_json::Value {
        self.guard.signal(15);
        let out = self.guard.wait(Duration::from_secs(60));
        assert!(out.status.success(), "rmcd serve failed: {:?}", out.status);
        json_of(&out)
    }
}

fn sim(robot: &str, extra: &[&str]) -> Guard {
    let mut c = Command::new(bin("rmc-sim"));
    c.args(["--robot", robot, "--json", "--quiet", "--connect-timeout", "30"]).args(extra);
    Guard::spawn(&mut c)
}

/// One HTTP/1.1 request over a plain TCP stream: (status code, headers, body).
fn http(addr: &str, request: &str) -> (u16, String, String) {
    let mut s = TcpStream::connect(addr).expect("connect to the metrics endpoint");
    s.set_read_timeout(Some(Duration::from_secs(20))).unwrap();
    s.write_all(request.as_bytes()).unwrap();
    let mut raw = String::new();
    s.read_to_string(&mut raw).expect("response");
    let (head, body) = raw.split_once("\r\n\r\n").unwrap_or_else(|| panic!("no header end: {raw:?}"));
    let code = head.split(' ').nth(1).and_then(|c| c.parse().ok()).unwrap_or(0);
    (code, head.to_string(), body.to_string())
}

fn get_metrics(addr: &str) -> String {
    let (code, head, body) = http(addr, "GET /metrics HTTP/1.1\r\nHost: rmc\r\nUser-Agent: test\r\n\r\n");
    assert_eq!(code, 200, "{head}");
    assert!(head.contains("Content-Type: text/plain; version=0.0.4"), "{head}");
    body
}

fn parse(body: &str) -> prometheus_parse::Scrape {
    prometheus_parse::Scrape::parse(body.lines().map(|l| Ok(l.to_string()))).expect("the exposition parses")
}

fn value(scrape: &prometheus_parse::Scrape, metric: &str, label: Option<(&str, &str)>) -> f64 {
    let s = scrape
        .samples
        .iter()
        .find(|s| s.metric == metric && label.is_none_or(|(k, v)| s.labels.get(k) == Some(v)))
        .unwrap_or_else(|| panic!("{metric} {label:?} missing"));
    match s.value {
        prometheus_parse::Value::Counter(v)
        | prometheus_parse::Value::Gauge(v)
        | prometheus_parse::Value::Untyped(v) => v,
        _ => panic!("{metric}: not a number"),
    }
}

#[test]
fn metrics_are_scraped_from_a_live_daemon_and_agree_with_its_summary() {
    let _s = serial();
    let robot = unique_robot("metrics");
    let cfg = scenario_with("metrics", &[NO_MISS_FAULT]);
    let d =
        Daemon::start(&robot, &["--config", cfg.to_str().unwrap(), "--metrics", "127.0.0.1:0", "--duration", "120"]);
    let addr = d.metrics_addr();
    let p = sim(&robot, &["--config", cfg.to_str().unwrap(), "--duration", "3"]);
    until_state(&robot, d.guard.id(), "active", Duration::from_secs(60)).expect("active");
    std::thread::sleep(Duration::from_millis(1500));

    // While running: a real scrape, parsed.
    let body = get_metrics(&addr);
    let scrape = parse(&body);
    for s in &scrape.samples {
        assert_eq!(s.labels.get("robot"), Some(robot.as_str()), "{} carries the robot", s.metric);
        assert!(s.metric.starts_with("rmc_"), "{}", s.metric);
    }
    for name in [
        "rmc_cycles_total",
        "rmc_deadline_misses_total",
        "rmc_faults_total",
        "rmc_screened_states_total",
        "rmc_lifecycle_state",
        "rmc_tracking_error_norm_radians",
        "rmc_tracking_error_envelope_radians",
        "rmc_realtime_granted",
        "rmc_fifo_priority",
        "rmc_control_requests_total",
    ] {
        assert!(scrape.samples.iter().any(|s| s.metric == name), "{name} in the scrape");
    }
    assert!(scrape.docs["rmc_deadline_misses_total"].contains("late answers are counted by the plant"));
    assert_eq!(value(&scrape, "rmc_lifecycle_state", None), 1.0, "active");
    assert!(value(&scrape, "rmc_cycles_total", None) > 0.0);
    for kind in ["duplicate", "replay", "gap", "invalid"] {
        value(&scrape, "rmc_screened_states_total", Some(("kind", kind)));
    }
    // Histograms: monotone buckets, +Inf = _count, sum ≥ 0; the response time has values.
    for h in
        ["rmc_response_time_seconds", "rmc_state_age_seconds", "rmc_compute_time_seconds", "rmc_wake_lateness_seconds"]
    {
        let s = scrape.samples.iter().find(|s| s.metric == h).unwrap_or_else(|| panic!("{h}"));
        let prometheus_parse::Value::Histogram(b) = &s.value else { panic!("{h}: not a histogram") };
        assert!(b.windows(2).all(|w| w[0].less_than < w[1].less_than && w[0].count <= w[1].count), "{h}: {b:?}");
        assert_eq!(b.first().unwrap().less_than, 1e-6, "{h}: µs buckets");
        let inf = b.last().unwrap();
        assert!(inf.less_than.is_infinite());
        assert_eq!(inf.count, value(&scrape, &format!("{h}_count"), None), "{h}: +Inf bucket = _count");
        assert!(value(&scrape, &format!("{h}_sum"), None) >= 0.0);
    }
    assert!(value(&scrape, "rmc_response_time_seconds_count", None) > 0.0, "a second's histograms handed over");

    // Other paths and methods: 404; a client that sends nothing does not block a second scrape.
    assert_eq!(http(&addr, "GET / HTTP/1.1\r\n\r\n").0, 404);
    assert_eq!(http(&addr, "POST /metrics HTTP/1.1\r\nContent-Length: 0\r\n\r\n").0, 404);
    assert_eq!(http(&addr, "GET /metricsx HTTP/1.1\r\n\r\n").0, 404);
    let silent = TcpStream::connect(&addr).unwrap();
    let slow = {
        let mut s = TcpStream::connect(&addr).unwrap();
        s.write_all(b"GET /met").unwrap(); // and never the rest
        s
    };
    let t = Instant::now();
    let again = get_metrics(&addr);
    assert!(t.elapsed() < rmcd::serve::http::HEAD_TIMEOUT, "the scrape did not wait for the silent clients");
    assert!(again.contains("rmc_cycles_total"));
    drop((silent, slow));
    // OpenMetrics on request, as Prometheus asks.
    let (code, head, om) = http(
        &addr,
        "GET /metrics HTTP/1.1\r\nAccept: application/openmetrics-text;version=1.0.0,text/plain;q=0.5\r\n\r\n",
    );
    assert_eq!(code, 200);
    assert!(head.contains("application/openmetrics-text") && om.ends_with("# EOF\n"), "{head}");

    // After the plant's run: the counters stop moving; the last scrape agrees with the summary.
    let ps = p.wait(Duration::from_secs(120));
    assert!(ps.status.success());
    let mut last = String::new();
    let t = Instant::now();
    loop {
        std::thread::sleep(Duration::from_millis(300));
        let b = get_metrics(&addr);
        let s = parse(&b);
        if value(&s, "rmc_plant_runs_ended_total", None) >= 1.0 && b == last {
            break;
        }
        last = b;
        assert!(t.elapsed() < Duration::from_secs(30), "the counters never settled");
    }
    let scrape = parse(&last);
    let ds = d.stop();
    let n = |k: &str| ds[k].as_f64().unwrap_or_else(|| panic!("{k} in {ds}"));
    assert_eq!(value(&scrape, "rmc_cycles_total", None), n("cycles"));
    assert_eq!(value(&scrape, "rmc_active_cycles_total", None), n("active_cycles"));
    assert_eq!(value(&scrape, "rmc_deadline_misses_total", None), n("deadline_misses"));
    assert_eq!(value(&scrape, "rmc_faults_total", None), n("faults"));
    assert_eq!(value(&scrape, "rmc_screened_states_total", Some(("kind", "duplicate"))), n("duplicate_states"));
    assert_eq!(value(&scrape, "rmc_screened_states_total", Some(("kind", "replay"))), n("replayed_states"));
    assert_eq!(value(&scrape, "rmc_screened_states_total", Some(("kind", "gap"))), n("seq_gaps"));
    assert_eq!(value(&scrape, "rmc_screened_states_total", Some(("kind", "invalid"))), n("invalid_states"));
    assert_eq!(value(&scrape, "rmc_plant_runs_ended_total", None), n("plant_runs_ended"));
    // The histograms count at most the cycles (the last second may not be handed over yet).
    assert!(value(&scrape, "rmc_response_time_seconds_count", None) <= n("cycles"));
    eprintln!(
        "metrics: {} cycles, {} misses agree between the scrape and the summary",
        n("cycles"),
        n("deadline_misses")
    );
}

#[test]
fn a_metrics_address_that_cannot_be_bound_is_a_startup_error_naming_it() {
    let _s = serial();
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = taken.local_addr().unwrap().to_string();
    let run = |args: &[&str]| {
        let mut c = Command::new(bin("rmcd"));
        c.args(["serve", "--robot", &unique_robot("bind"), "--priority", "0", "--duration", "5"]).args(args);
        Guard::spawn(&mut c).wait(Duration::from_secs(90))
    };
    let out = run(&["--metrics", &addr]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(&format!("--metrics {addr}: cannot listen there")), "{err}");
    assert!(!err.contains("panicked"));
    let out = run(&["--metrics", "nonsense"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--metrics nonsense: expected ADDRESS:PORT"));
    // The scenario's key: the same, naming the file and the key.
    let cfg = scenario_with("bind", &[("# metrics = \"127.0.0.1:9464\"", &format!("metrics = \"{addr}\""))]);
    let out = run(&["--config", cfg.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains(cfg.to_str().unwrap()) && err.contains("service.metrics") && err.contains(&addr), "{err}");
    let cfg = scenario_with("bind", &[("# metrics = \"127.0.0.1:9464\"", "metrics = \"not an address\"")]);
    let out = run(&["--config", cfg.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("service.metrics") && err.contains("HOST:PORT"), "{err}");
    drop(taken);
}

/// The messages of an MCAP file by the `mcap` crate's own streaming reader, up to its first
/// error (a torn end): (schema name, log times and payloads).
fn mcap_crate_messages(bytes: &[u8]) -> (String, Vec<(u64, Vec<u8>)>) {
    let mut schema = String::new();
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(bytes).expect("an MCAP file") {
        let Ok(m) = m else { break };
        if let Some(s) = &m.channel.schema {
            schema = s.name.clone();
        }
        out.push((m.log_time, m.data.to_vec()));
    }
    (schema, out)
}

#[test]
fn recordings_are_mcap_that_export_back_to_the_same_csv() {
    let _s = serial();
    let robot = unique_robot("mcap");
    let dir = std::env::temp_dir().join(format!("rmc-mcap-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let (serve_dir, plant_dir) = (dir.join("serve"), dir.join("plant"));
    let cfg = scenario_with("mcap", &[NO_MISS_FAULT]);
    let d = Daemon::start(
        &robot,
        &["--config", cfg.to_str().unwrap(), "--out", serve_dir.to_str().unwrap(), "--duration", "120"],
    );
    let p = sim(
        &robot,
        &[
            "--config",
            cfg.to_str().unwrap(),
            "--mode",
            "lockstep",
            "--duration",
            "2",
            "--record",
            plant_dir.to_str().unwrap(),
        ],
    )
    .wait(Duration::from_secs(120));
    assert!(p.status.success(), "{}", String::from_utf8_lossy(&p.stderr));
    let ds = d.stop();

    // cycles.mcap: every recorded cycle, the mcap crate's reader and rmc's agree, CSV equal.
    let bytes = std::fs::read(serve_dir.join("cycles.mcap")).unwrap();
    let (schema, msgs) = mcap_crate_messages(&bytes);
    assert_eq!(schema, "rmc_msgs/msg/Cycle");
    assert_eq!(msgs.len() as u64, ds["recorded_cycles"].as_u64().unwrap(), "{ds}");
    let rec = rmcd::record::parse_mcap(&bytes, "cycles.mcap").unwrap();
    assert_eq!((rec.torn, rec.n, rec.rows.len()), (0, 2, msgs.len()), "a finished file, complete");
    let csv = std::fs::read_to_string(serve_dir.join("cycles.csv")).unwrap();
    let from_csv = rmcd::record::parse_csv(&csv, "cycles.csv").unwrap();
    assert_eq!(lines(&from_csv.rows, 2), lines(&rec.rows, 2), "the two files hold the same records");
    // The schema names every field with its unit; log times are Unix time.
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let s = summary.schemas.values().next().unwrap();
    let text = String::from_utf8_lossy(&s.data);
    for f in rmcd::record::FIELDS {
        let named = |l: &&str| l.split_whitespace().nth(1) == Some(f.name) && l.contains(&format!("# [{}] ", f.unit));
        assert!(text.lines().any(|l| named(&l)), "{} with its unit in\n{text}", f.name);
    }
    let year_2020_ns = 1_577_836_800_000_000_000u64;
    assert!(msgs.iter().all(|(t, _)| *t > year_2020_ns), "log times are Unix time");

    // rmcd export: the same CSV, byte for byte; the plant's truth likewise.
    let out = Command::new(bin("rmcd")).arg("export").arg(serve_dir.join("cycles.mcap")).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(String::from_utf8(out.stdout).unwrap(), csv, "export of cycles.mcap = cycles.csv");
    let tcsv = dir.join("truth-export.csv");
    let out = Command::new(bin("rmcd"))
        .arg("export")
        .arg(plant_dir.join("truth.mcap"))
        .arg("-o")
        .arg(&tcsv)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let truth = std::fs::read_to_string(plant_dir.join("truth.csv")).unwrap();
    assert_eq!(std::fs::read_to_string(&tcsv).unwrap(), truth, "export of truth.mcap = truth.csv");
    assert_eq!(truth.lines().count() - 1, 2000, "2 s of lockstep at 1 kHz");
    // Not a recording: an error naming it, exit 2.
    let out = Command::new(bin("rmcd")).arg("export").arg(serve_dir.join("cycles.csv")).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("cycles.csv"));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn cycles_mcap_survives_kill_9_of_its_writer_up_to_the_last_chunk() {
    let _s = serial();
    let robot = unique_robot("mcap-kill");
    let dir = std::env::temp_dir().join(format!("rmc-mcap-kill-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cfg = scenario_with("mcap-kill", &[NO_MISS_FAULT]);
    let d = Daemon::start(
        &robot,
        &["--config", cfg.to_str().unwrap(), "--out", dir.to_str().unwrap(), "--duration", "120"],
    );
    let p = sim(&robot, &["--config", cfg.to_str().unwrap(), "--duration", "30"]);
    until_state(&robot, d.guard.id(), "active", Duration::from_secs(60)).expect("active");
    std::thread::sleep(Duration::from_millis(3500));
    d.guard.signal(9);
    let _ = d.guard.wait(Duration::from_secs(10));
    drop(p);
    let bytes = std::fs::read(dir.join("cycles.mcap")).expect("cycles.mcap is there");
    // The standard reader: every message of every finished chunk, then the torn end.
    let (schema, msgs) = mcap_crate_messages(&bytes);
    assert_eq!(schema, "rmc_msgs/msg/Cycle");
    assert!(msgs.len() >= 1000, "chunks are finished every second: {} messages after 3.5 s", msgs.len());
    assert!(mcap::Summary::read(&bytes).map(|s| s.is_none()).unwrap_or(true), "no summary: it was killed");
    let rec = rmcd::record::parse_mcap(&bytes, "cycles.mcap").expect("what was written reads back");
    assert_eq!((rec.torn, rec.rows.len()), (1, msgs.len()), "cut short, detected, never misread");
    assert!(rec.rows.windows(2).all(|w| w[1].seq > w[0].seq), "in order");
    assert!(rec.rows.iter().all(|r| r.q[..2].iter().all(|x| x.is_finite()) && r.state <= 2));
    // The same cycles as the CSV record written beside it (which is flushed per 64 KiB).
    let csv = rmcd::record::parse_csv(&std::fs::read_to_string(dir.join("cycles.csv")).unwrap(), "cycles.csv").unwrap();
    let common = csv.rows.len().min(rec.rows.len());
    assert!(common > 0);
    assert_eq!(lines(&csv.rows[..common], 2), lines(&rec.rows[..common], 2), "the MCAP and CSV records agree");
    // Export still works, and says the file was cut short.
    let out = Command::new(bin("rmcd")).arg("export").arg(dir.join("cycles.mcap")).output().unwrap();
    assert!(out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("cut short after"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(String::from_utf8_lossy(&out.stdout).lines().count(), msgs.len() + 1);
    eprintln!("kill -9 after 3.5 s: {} cycles readable from cycles.mcap ({} bytes)", msgs.len(), bytes.len());
    let _ = std::fs::remove_dir_all(&dir);
}

/// Records as their CSV lines (so that NaN compares equal to NaN, bit for bit in the text).
fn lines(rows: &[rmcd::record::CycleRecord], n: usize) -> Vec<String> {
    rows.iter()
        .map(|r| {
            let mut l = String::new();
            rmcd::record::format_csv_line(r, n, &mut l);
            l
        })
        .collect()
}

fn status_all() -> (Option<i32>, serde_json::Value) {
    let o = Command::new(bin("rmcd")).args(["status", "--all", "--json", "--timeout", "1"]).output().unwrap();
    (o.status.code(), serde_json::from_slice(&o.stdout).unwrap_or(serde_json::Value::Null))
}

fn entry<'a>(all: &'a serde_json::Value, robot: &str) -> Option<&'a serde_json::Value> {
    all.as_array()?.iter().find(|e| e["robot"] == robot)
}

#[test]
fn status_all_lists_every_daemon_and_tells_a_dead_one() {
    let _s = serial();
    let (a, b) = (unique_robot("fleet-a"), unique_robot("fleet-b"));
    let da = Daemon::start(&a, &["--duration", "120"]);
    let db = Daemon::start(&b, &["--duration", "120"]);
    let (_, all) = status_all();
    let (ea, eb) = (entry(&all, &a).expect("a listed"), entry(&all, &b).expect("b listed"));
    assert_eq!((ea["pid"].as_u64(), eb["pid"].as_u64()), (Some(da.guard.id() as u64), Some(db.guard.id() as u64)));
    assert_eq!(
        (ea["fresh"].clone(), ea["local"].clone(), ea["state"].clone()),
        (true.into(), true.into(), "inactive".into())
    );
    // The table names both.
    let o = Command::new(bin("rmcd")).args(["status", "--all"]).output().unwrap();
    let t = String::from_utf8_lossy(&o.stdout);
    assert!(t.starts_with("ROBOT") && t.contains(&a) && t.contains(&b), "{t}");
    // kill -9 of one: its last status stays readable, and is called gone; exit code 1.
    let pid_b = db.guard.id();
    db.guard.signal(9);
    let _ = db.guard.wait(Duration::from_secs(10));
    std::thread::sleep(Duration::from_millis(1500));
    let (code, all) = status_all();
    // Its service may linger (a dead node is cleaned up lazily): then listed as not fresh, with
    // its last status if one is still readable.
    if let Some(eb) = entry(&all, &b) {
        assert_eq!(eb["fresh"], false, "{eb}");
        assert!(eb["pid"].is_null() || eb["pid"].as_u64() == Some(pid_b as u64), "{eb}");
        assert_eq!(code, Some(1), "a robot gone: exit 1");
    }
    assert_eq!(entry(&all, &a).expect("a still listed")["fresh"], true);
    drop(da);
}

#[test]
fn remote_lifecycle_requests_are_refused_without_the_daemons_opt_in() {
    let _s = serial();
    use rmc_ipc_types::ports::{Role, SupervisorServices};
    let send_remote = |robot: &str, command: u32| {
        rmc_ipc_types::ports::quiet_iceoryx_logs();
        let sup =
            SupervisorServices::open_as(&format!("test-remote-{}", std::process::id()), robot, Role::Client).unwrap();
        let publisher = sup.remote_control.publisher_builder().create().unwrap();
        for _ in 0..5 {
            publisher
                .send_copy(rmc_ipc_types::ControlRequest { stamp_ns: rmc_rt::now_ns(), command, reserved: 0 })
                .unwrap();
            std::thread::sleep(Duration::from_millis(100));
        }
    };
    const DEACTIVATE: u32 = 2;
    // Default: remote_control = false. A request on rmc/<robot>/remote-control changes nothing.
    let robot = unique_robot("remote-off");
    let cfg = scenario_with("remote-off", &[NO_MISS_FAULT]);
    let d = Daemon::start(&robot, &["--config", cfg.to_str().unwrap(), "--duration", "120"]);
    let p = sim(&robot, &["--config", cfg.to_str().unwrap(), "--duration", "30"]);
    until_state(&robot, d.guard.id(), "active", Duration::from_secs(60)).expect("active");
    send_remote(&robot, DEACTIVATE);
    std::thread::sleep(Duration::from_millis(500));
    assert!(until_state(&robot, d.guard.id(), "active", Duration::from_secs(5)).is_some(), "still active");
    let line = d.line_with("refused a lifecycle request from another host", Duration::from_secs(10));
    assert!(line.contains("remote_control = true"), "{line}");
    // rmcd ctl --remote says why before sending; a local request still works.
    let o = Command::new(bin("rmcd")).args(["ctl", "deactivate", "--remote", "--robot", &robot]).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("refuses lifecycle requests from other hosts"));
    let o = Command::new(bin("rmcd")).args(["ctl", "deactivate", "--robot", &robot]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    drop(p);
    let ds = d.stop();
    let c = &ds["control_requests"];
    assert!(c["remote_refused"].as_u64().unwrap() >= 5, "{c}");
    assert_eq!((c["remote_forwarded"].as_u64(), c["remote_control_enabled"].as_bool()), (Some(0), Some(false)), "{c}");
    assert!(c["local"].as_u64().unwrap() >= 1, "{c}");

    // Opted in: the same request is applied.
    let robot = unique_robot("remote-on");
    let cfg = scenario_with("remote-on", &[NO_MISS_FAULT, ("remote_control = false", "remote_control = true ")]);
    let d = Daemon::start(&robot, &["--config", cfg.to_str().unwrap(), "--duration", "120"]);
    let p = sim(&robot, &["--config", cfg.to_str().unwrap(), "--duration", "30"]);
    until_state(&robot, d.guard.id(), "active", Duration::from_secs(60)).expect("active");
    send_remote(&robot, DEACTIVATE);
    assert!(until_state(&robot, d.guard.id(), "inactive", Duration::from_secs(10)).is_some(), "deactivated remotely");
    drop(p);
    let ds = d.stop();
    assert!(ds["control_requests"]["remote_forwarded"].as_u64().unwrap() >= 1, "{ds}");
    assert_eq!(ds["control_requests"]["remote_refused"], 0);
}

#[test]
fn log_lines_carry_syslog_priorities_only_when_stderr_is_the_journal() {
    let _s = serial();
    use std::os::unix::fs::MetadataExt;
    let dir = std::env::temp_dir().join(format!("rmc-journal-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let run = |tag: &str, journal: bool, args: &[&str]| -> (Option<i32>, String) {
        let path = dir.join(format!("{tag}.log"));
        let f = std::fs::File::create(&path).unwrap();
        let m = f.metadata().unwrap();
        let mut c = Command::new(bin("rmcd"));
        c.args(args).stdout(Stdio::null()).stderr(f);
        if journal {
            c.env("JOURNAL_STREAM", format!("{}:{}", m.dev(), m.ino()));
        } else {
            c.env("JOURNAL_STREAM", format!("{}:{}", m.dev(), m.ino() + 1)); // another file: inherited, not ours
        }
        let code = c.status().unwrap().code();
        (code, std::fs::read_to_string(&path).unwrap())
    };
    let robot = unique_robot("journal");
    let serve = ["serve", "--robot", &robot, "--priority", "0", "--duration", "0.5"];
    let (code, text) = run("serve", true, &serve);
    assert_eq!(code, Some(0), "{text}");
    assert!(text.lines().any(|l| l.starts_with("<6>rmcd: serving robot")), "{text}");
    assert!(text.lines().all(|l| l.starts_with('<')), "every line has its priority:\n{text}");
    let (code, text) = run("error", true, &["serve", "--robot", &robot, "--metrics", "nonsense"]);
    assert_eq!(code, Some(2));
    assert!(text.starts_with("<3>rmcd: --metrics nonsense"), "{text}");
    let (_, text) = run("plain", false, &serve);
    assert!(text.lines().any(|l| l.starts_with("rmcd: serving robot")) && !text.contains("<6>"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The tunnel binary, if installed (PATH or `RMC_TUNNEL_BIN`).
fn tunnel_bin() -> Option<std::path::PathBuf> {
    if let Some(p) = std::env::var_os("RMC_TUNNEL_BIN") {
        return Some(p.into());
    }
    std::env::split_paths(&std::env::var_os("PATH")?).map(|d| d.join("iox2-link-tunnel-zenoh")).find(|p| p.is_file())
}

/// Needs iceoryx2's tunnel binary (~400 crates to build, longer than CI's budget allows beside
/// the suite), so it is `#[ignore]`d — listed as ignored in every run, never a silent pass — and
/// run where the tunnel is installed:
/// `cargo test -p rmc-tests --test operators -- --ignored tunnel`.
#[test]
#[ignore = "needs iox2-link-tunnel-zenoh (cargo install --locked iceoryx2-integrations-zenoh-link-tunnel-cli@0.10.0); run with --ignored"]
fn the_tunnel_carries_status_between_two_iceoryx2_domains() {
    let tunnel = tunnel_bin().expect(
        "iox2-link-tunnel-zenoh is not installed: cargo install --locked iceoryx2-integrations-zenoh-link-tunnel-cli@0.10.0, or set RMC_TUNNEL_BIN",
    );
    let _s = serial();
    // Host B: a second iceoryx2 domain on this machine (own prefix and root), through its own
    // config file in the working folder; the two tunnels meet over Zenoh on loopback only
    // (multicast scouting off).
    let base = std::env::temp_dir().join(format!("rmc-tunnel-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&base);
    let (a_dir, b_dir) = (base.join("a"), base.join("b"));
    std::fs::create_dir_all(b_dir.join("config")).unwrap();
    std::fs::create_dir_all(&a_dir).unwrap();
    let prefix = format!("iox2t{}_", std::process::id() % 100_000);
    std::fs::write(
        b_dir.join("config/iceoryx2.toml"),
        format!("[global]\nroot-path = \"{}/\"\nprefix = \"{prefix}\"\n", base.join("iox2-b").display()),
    )
    .unwrap();
    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let scouting = "scouting: { multicast: { enabled: false }, gossip: { enabled: false } }";
    std::fs::write(
        a_dir.join("zenoh.json5"),
        format!("{{ mode: \"peer\", listen: {{ endpoints: [\"tcp/127.0.0.1:{port}\"] }}, {scouting} }}"),
    )
    .unwrap();
    std::fs::write(
        b_dir.join("zenoh.json5"),
        format!("{{ mode: \"peer\", listen: {{ endpoints: [\"tcp/127.0.0.1:0\"] }}, connect: {{ endpoints: [\"tcp/127.0.0.1:{port}\"] }}, {scouting} }}"),
    )
    .unwrap();
    let start_tunnel = |dir: &std::path::Path| {
        let mut c = Command::new(bin("rmcd"));
        c.args(["tunnel", "--control", "--bin"])
            .arg(&tunnel)
            .arg("--zenoh-config")
            .arg(dir.join("zenoh.json5"))
            .current_dir(dir);
        Guard::spawn(&mut c)
    };
    let robot = unique_robot("tunnel");
    let cfg = scenario_with("tunnel", &[NO_MISS_FAULT, ("remote_control = false", "remote_control = true ")]);
    let d = Daemon::start(&robot, &["--config", cfg.to_str().unwrap(), "--duration", "120"]);
    let p = sim(&robot, &["--config", cfg.to_str().unwrap(), "--duration", "30"]);
    until_state(&robot, d.guard.id(), "active", Duration::from_secs(60)).expect("active");
    let in_b = |args: &[&str]| Command::new(bin("rmcd")).args(args).current_dir(&b_dir).output().unwrap();
    // Two domains indeed: without the tunnel, host B sees nothing of host A.
    let o = in_b(&["status", "--all", "--json", "--timeout", "1"]);
    let all: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap_or_default();
    assert!(entry(&all, &robot).is_none(), "host B sees {robot} without a tunnel: {all}");
    let ta = start_tunnel(&a_dir);
    let tb = start_tunnel(&b_dir);
    // From host B: the robot of host A, listed, fresh, active.
    let t = Instant::now();
    let seen = loop {
        let o = in_b(&["status", "--all", "--json", "--timeout", "2"]);
        let all: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap_or_default();
        if let Some(e) = entry(&all, &robot).filter(|e| e["fresh"] == true) {
            break e.clone();
        }
        assert!(t.elapsed() < Duration::from_secs(60), "host B never saw {robot} through the tunnel: {all}");
        std::thread::sleep(Duration::from_millis(500));
    };
    // What the tunnel costs, for the operator's note (printed with --nocapture).
    let rss = |pid: u32| {
        std::fs::read_to_string(format!("/proc/{pid}/status")).ok().and_then(|s| {
            s.lines().find(|l| l.starts_with("VmRSS:")).map(|l| l.trim_start_matches("VmRSS:").trim().to_string())
        })
    };
    eprintln!(
        "tunnel: host B listed {robot} {:.1} s after the tunnels started; tunnel RSS {:?} (A), {:?} (B)",
        t.elapsed().as_secs_f64(),
        rss(ta.id()),
        rss(tb.id())
    );
    assert_eq!((seen["state"].clone(), seen["pid"].as_u64()), ("active".into(), Some(d.guard.id() as u64)), "{seen}");
    // A lifecycle request from host B, over remote-control (the daemon opted in).
    let o = in_b(&["ctl", "deactivate", "--remote", "--robot", &robot]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(until_state(&robot, d.guard.id(), "inactive", Duration::from_secs(10)).is_some());
    drop(p);
    let ds = d.stop();
    assert!(ds["control_requests"]["remote_forwarded"].as_u64().unwrap() >= 1, "{ds}");
    drop((ta, tb));
    let _ = std::fs::remove_dir_all(&base);
    for e in std::fs::read_dir("/dev/shm").into_iter().flatten().flatten() {
        if e.file_name().to_string_lossy().starts_with(&prefix) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}
