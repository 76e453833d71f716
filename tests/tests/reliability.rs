//! Faults survived, with real processes: kill -9 of either side twenty times, SIGSTOP of
//! either side, CPU load, the per-cycle recording cut by kill -9, and a short soak.
use rmc_tests::{Guard, NotifySocket, bin, json_of, unique_robot};
use serde_json::Value;
use std::process::Command;
use std::sync::Mutex;
use std::time::{Duration, Instant};

static SERIAL: Mutex<()> = Mutex::new(());
fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn daemon(robot: &str, extra: &[&str]) -> Guard {
    let mut c = Command::new(bin("rmcd"));
    c.args(["serve", "--robot", robot, "--json", "--quiet"]).args(extra);
    Guard::spawn(&mut c)
}

fn sim(robot: &str, extra: &[&str]) -> Guard {
    let mut c = Command::new(bin("rmc-sim"));
    c.args(["--robot", robot, "--json", "--quiet", "--connect-timeout", "30", "--mode", "realtime"]).args(extra);
    Guard::spawn(&mut c)
}

/// A small deterministic generator of "random points" (xorshift), so that a failure replays.
struct Points(u64);
impl Points {
    fn ms(&mut self, lo: u64, hi: u64) -> u64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        lo + self.0 % (hi - lo)
    }
}

fn status(robot: &str) -> Option<Value> {
    let o = Command::new(bin("rmcd")).args(["status", "--robot", robot, "--json", "--timeout", "1"]).output().ok()?;
    serde_json::from_slice(&o.stdout).ok()
}

/// Polls `rmcd status` until the law is active; the time it took.
fn until_active(robot: &str, limit: Duration) -> Option<Duration> {
    let t = Instant::now();
    while t.elapsed() < limit {
        if status(robot).is_some_and(|s| s["state"] == "active") {
            return Some(t.elapsed());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    None
}

fn n(v: &Value, k: &str) -> u64 {
    v[k].as_u64().unwrap_or_else(|| panic!("{k} in {v}"))
}

#[test]
fn plant_killed_20_times_the_daemon_recovers_by_itself_each_time() {
    let _s = serial();
    let robot = unique_robot("kill-plant");
    let d = daemon(&robot, &["--duration", "120"]);
    let mut pts = Points(0x9e37_79b9_7f4a_7c15);
    let mut worst = Duration::ZERO;
    for i in 0..20 {
        let p = sim(&robot, &["--duration", "60", "--seed", &i.to_string()]);
        // The law takes over the new run by itself (a stale fault of the previous run clears).
        let t = until_active(&robot, Duration::from_secs(30)).unwrap_or_else(|| panic!("run {i}: never active again"));
        worst = worst.max(t);
        std::thread::sleep(Duration::from_millis(pts.ms(50, 700)));
        drop(p); // kill -9 at a random point
    }
    // A last, complete run: no stale resource, every seq answered or counted as a miss.
    let last = sim(&robot, &["--duration", "2"]).wait(Duration::from_secs(60));
    assert!(
        last.status.success(),
        "no stale-resource or second-publisher error: {}",
        String::from_utf8_lossy(&last.stderr)
    );
    let s = json_of(&last);
    assert_eq!(n(&s, "answered") + n(&s, "misses"), n(&s, "cycles"), "{s}");
    assert!(n(&s, "answered") as f64 >= 0.95 * n(&s, "cycles") as f64, "{s}");
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(60)));
    assert!(n(&ds, "new_runs") >= 20, "{ds}");
    assert_eq!(
        n(&ds, "stale_recoveries"),
        n(&ds, "faults"),
        "every fault was a dead plant's silence, and cleared: {ds}"
    );
    eprintln!("kill -9 of the plant ×20: back to active within {worst:?} of each restart (status polled at 50 Hz)");
}

#[test]
fn daemon_killed_20_times_the_plant_counts_every_seq_and_recovers() {
    let _s = serial();
    let robot = unique_robot("kill-daemon");
    let p = sim(&robot, &["--duration", "300"]);
    let mut pts = Points(0x2545_f491_4f6c_dd1d);
    for i in 0..20 {
        let d = daemon(&robot, &[]);
        if until_active(&robot, Duration::from_secs(30)).is_none() {
            d.signal(15);
            let o = d.wait(Duration::from_secs(10));
            panic!(
                "daemon {i}: never active: {}\n{}",
                String::from_utf8_lossy(&o.stdout),
                String::from_utf8_lossy(&o.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(pts.ms(20, 500)));
        let out = {
            d.signal(9);
            d.wait(Duration::from_secs(10))
        };
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.contains("another") && !err.contains("publishers"), "daemon {i}: {err}");
    }
    let d = daemon(&robot, &[]);
    until_active(&robot, Duration::from_secs(30)).expect("the last daemon takes over");
    std::thread::sleep(Duration::from_millis(500));
    p.signal(15);
    let s = json_of(&p.wait(Duration::from_secs(30)));
    assert_eq!(n(&s, "answered") + n(&s, "misses"), n(&s, "cycles"), "every seq answered or a miss: {s}");
    assert!(n(&s, "misses") > 0, "the dead daemons' periods were counted as misses: {s}");
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(30)));
    assert!(n(&ds, "cycles") >= 300, "{ds}");
}

#[test]
fn sigstop_of_either_side_is_counted_and_survived() {
    let _s = serial();
    // The daemon stopped 50 ms, then 2 s: the plant counts misses, the watchdog goes quiet.
    let robot = unique_robot("stop-daemon");
    let sock = NotifySocket::new("stop");
    let mut c = Command::new(bin("rmcd"));
    c.args(["serve", "--robot", &robot, "--json", "--quiet"])
        .env("NOTIFY_SOCKET", &sock.path)
        .env("WATCHDOG_USEC", "200000");
    let d = Guard::spawn(&mut c);
    assert!(sock.wait_for("READY=1", Duration::from_secs(60)));
    let p = sim(&robot, &["--duration", "8"]);
    until_active(&robot, Duration::from_secs(30)).expect("active");
    std::thread::sleep(Duration::from_millis(500));
    d.signal(libc_sig::SIGSTOP);
    std::thread::sleep(Duration::from_millis(50));
    d.signal(libc_sig::SIGCONT);
    std::thread::sleep(Duration::from_millis(1000));
    let _backlog = sock.collect(Duration::from_millis(1));
    d.signal(libc_sig::SIGSTOP);
    let quiet = sock.collect(Duration::from_millis(2000));
    d.signal(libc_sig::SIGCONT);
    // (A ping already in flight when the signal landed may arrive in the first few ms.)
    assert!(
        !quiet.iter().any(|(t, m)| m.contains("WATCHDOG=1") && *t > Duration::from_millis(20)),
        "no watchdog ping while stopped: {quiet:?}"
    );
    let after = sock.collect(Duration::from_millis(1500));
    assert!(after.iter().any(|(_, m)| m.contains("WATCHDOG=1")), "pings resume after SIGCONT: {after:?}");
    let s = json_of(&p.wait(Duration::from_secs(60)));
    assert_eq!(n(&s, "answered") + n(&s, "misses"), n(&s, "cycles"), "{s}");
    assert!(n(&s, "misses") >= 1500, "2 s without a controller are ~2000 misses: {s}");
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(30)));
    assert!(n(&ds, "skipped_states") + n(&ds, "deadline_misses") > 0, "the daemon saw the gap: {ds}");

    // The plant stopped 50 ms (no fault), then 2 s (a stale-state fault, as specified).
    let robot = unique_robot("stop-plant");
    let d = daemon(&robot, &["--duration", "30"]);
    let p = sim(&robot, &["--duration", "6"]);
    until_active(&robot, Duration::from_secs(30)).expect("active");
    std::thread::sleep(Duration::from_millis(500));
    p.signal(libc_sig::SIGSTOP);
    std::thread::sleep(Duration::from_millis(50));
    p.signal(libc_sig::SIGCONT);
    std::thread::sleep(Duration::from_millis(800));
    let mid = status(&robot).expect("status");
    assert_eq!(mid["state"], "active", "50 ms is under the 200 ms stale limit: {mid}");
    p.signal(libc_sig::SIGSTOP);
    std::thread::sleep(Duration::from_millis(2000));
    p.signal(libc_sig::SIGCONT);
    let s = json_of(&p.wait(Duration::from_secs(60)));
    assert!(n(&s, "plant_overruns") >= 1500, "the plant counts the periods it lost: {s}");
    assert_eq!(n(&s, "answered") + n(&s, "misses"), n(&s, "cycles"), "{s}");
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(30)));
    assert_eq!(n(&ds, "faults"), 1, "{ds}");
    assert_eq!(ds["fault_cause"], "stale state (plant gone)", "{ds}");
}

mod libc_sig {
    pub const SIGSTOP: i32 = 19;
    pub const SIGCONT: i32 = 18;
}

#[test]
fn cpu_load_on_either_core_is_counted_not_fatal() {
    let _s = serial();
    if Command::new("stress-ng").arg("--version").output().is_err() {
        panic!("stress-ng is needed (apt-get install stress-ng; .ci/run installs it)");
    }
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    for (what, cpu) in [("the other core", 0usize), ("the daemon's core", cores - 1)] {
        let robot = unique_robot("load");
        let d = daemon(&robot, &["--duration", "30"]);
        let mut stress = Command::new("stress-ng");
        stress.args(["--cpu", "1", "--taskset", &cpu.to_string(), "--timeout", "5s", "--quiet"]);
        let st = Guard::spawn(&mut stress);
        let s = json_of(&sim(&robot, &["--duration", "4"]).wait(Duration::from_secs(60)));
        let _ = st.wait(Duration::from_secs(30));
        d.signal(15);
        let ds = json_of(&d.wait(Duration::from_secs(30)));
        assert_eq!(n(&s, "answered") + n(&s, "misses"), n(&s, "cycles"), "{s}");
        assert!(n(&s, "answered") > n(&s, "cycles") / 2, "{what}: the SCHED_FIFO loop keeps running: {s}");
        eprintln!(
            "stress-ng on {what}: {} of {} states answered in time, {} misses, round trip p99 {} µs, max {} µs; daemon faults {}",
            s["answered"], s["cycles"], s["misses"], s["rtt_us"]["p99"], s["rtt_us"]["max"], ds["faults"]
        );
    }
}

#[test]
fn the_cycle_record_survives_kill_9_of_its_writer() {
    let _s = serial();
    let robot = unique_robot("torn");
    let dir = std::env::temp_dir().join(format!("rmc-torn-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let d = daemon(&robot, &["--out", dir.to_str().unwrap()]);
    let p = sim(&robot, &["--duration", "30"]);
    until_active(&robot, Duration::from_secs(30)).expect("active");
    std::thread::sleep(Duration::from_millis(2500));
    d.signal(9);
    let _ = d.wait(Duration::from_secs(10));
    drop(p);
    let text = std::fs::read_to_string(dir.join("cycles.csv")).expect("cycles.csv is there");
    let (c, torn) = rmcd::demo::analysis::Cycles::parse(&text, "cycles.csv").expect("what was flushed reads back");
    assert!(c.len() >= 500, "{} records up to the last flush", c.len());
    assert!(torn <= 1, "at most the last record is torn, and it is detected: {torn}");
    assert!(c.seq.windows(2).all(|w| w[1] > w[0]), "records in order, none misread");
    assert!(c.q.iter().flatten().all(|x| x.is_finite()));
    // A record cut anywhere is detected, never misread.
    for cut in [text.len() - 1, text.len() - 10, text.len() - 40] {
        let (c2, t2) = rmcd::demo::analysis::Cycles::parse(&text[..cut], "cut.csv").unwrap();
        assert_eq!(t2, 1);
        assert!(c2.len() < c.len() + 1 && c2.len() + 2 >= c.len());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_short_soak_accounts_for_every_cycle() {
    let _s = serial();
    let dir = std::env::temp_dir().join(format!("rmc-soak-{}", std::process::id()));
    let secs = std::env::var("RMC_SOAK_SECONDS").unwrap_or_else(|_| "60".into());
    let out = Guard::spawn(Command::new(bin("rmcd")).args(["soak", "--duration", &secs, "--json", "--out"]).arg(&dir))
        .wait(Duration::from_secs(secs.parse::<u64>().unwrap() + 120));
    let acc: Value =
        serde_json::from_slice(&out.stdout).unwrap_or_else(|_| panic!("{}", String::from_utf8_lossy(&out.stderr)));
    assert!(out.status.success(), "{acc}");
    assert_eq!(acc["every_cycle_accounted"], true, "{acc}");
    assert_eq!(acc["no_memory_growth"], true, "{acc}");
    assert!(n(&acc, "states_published") >= 900 * secs.parse::<u64>().unwrap(), "{acc}");
    eprintln!("soak {secs} s: {acc}");
    let _ = std::fs::remove_dir_all(&dir);
}
