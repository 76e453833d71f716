//! Faults survived, with real processes: kill -9 of either side twenty times, SIGSTOP of
//! either side, CPU load, the per-cycle recording cut by kill -9, and a short soak.
//!
//! These run on a loaded two-vCPU VM in a debug build: they assert what happens (faults,
//! recoveries, every answer accounted on both sides), never how fast. Scenario edits relax the
//! limits a test is not about (the consecutive-miss fault; the stale limit where a VM stall
//! could be mistaken for a dead plant).
use rmc_tests::{
    Guard, NO_MISS_FAULT, NotifySocket, assert_answers_agree, bin, json_of, scenario_with, status, unique_robot,
    until_state,
};
use serde_json::Value;
use std::path::Path;
use std::process::Command;
use std::sync::Mutex;
use std::time::Duration;

static SERIAL: Mutex<()> = Mutex::new(());
fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn daemon(robot: &str, config: &Path, extra: &[&str]) -> Guard {
    let mut c = Command::new(bin("rmcd"));
    c.args(["serve", "--robot", robot, "--json", "--quiet", "--config"]).arg(config).args(extra);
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

fn n(v: &Value, k: &str) -> u64 {
    v[k].as_u64().unwrap_or_else(|| panic!("{k} in {v}"))
}

#[test]
fn plant_killed_20_times_the_daemon_recovers_by_itself_each_time() {
    let _s = serial();
    let robot = unique_robot("kill-plant");
    let cfg = scenario_with("kill-plant", &[NO_MISS_FAULT]);
    let d = daemon(&robot, &cfg, &["--duration", "600"]);
    let pid = d.id();
    let mut pts = Points(0x9e37_79b9_7f4a_7c15);
    let mut worst = Duration::ZERO;
    for i in 0..20 {
        let p = sim(&robot, &["--duration", "60", "--seed", &i.to_string()]);
        // The law takes over the new run by itself (the previous run's stale fault clears).
        let t = until_state(&robot, pid, "active", Duration::from_secs(60))
            .unwrap_or_else(|| panic!("run {i}: never active again: {:?}", status(&robot)));
        worst = worst.max(t);
        std::thread::sleep(Duration::from_millis(pts.ms(50, 700)));
        drop(p); // kill -9 at a random point
        // The dead plant's silence is a stale-state fault before the next run starts, so that
        // every run is a recovery to check (not a plant that came back before it was missed).
        until_state(&robot, pid, "fault", Duration::from_secs(60))
            .unwrap_or_else(|| panic!("run {i}: the dead plant was never called stale: {:?}", status(&robot)));
    }
    // A last, complete run: no stale resource, every state accounted on both sides.
    let last = sim(&robot, &["--duration", "2"]).wait(Duration::from_secs(60));
    assert!(
        last.status.success(),
        "no stale-resource or second-publisher error: {}",
        String::from_utf8_lossy(&last.stderr)
    );
    let s = json_of(&last);
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(60)));
    assert!(n(&ds, "new_runs") >= 20, "{ds}");
    assert!(n(&ds, "faults") >= 20, "one stale fault per kill: {ds}");
    assert_eq!(
        n(&ds, "stale_recoveries"),
        n(&ds, "faults"),
        "every fault was a dead plant's silence, and cleared: {ds}"
    );
    assert_eq!(n(&ds, "replayed_states"), 0, "a restarted plant's states are its own run, not replays: {ds}");
    assert_eq!(ds["fault_cause"], "none", "{ds}");
    assert!(n(&s, "answered") > 0, "{s}");
    eprintln!(
        "kill -9 of the plant ×20: a stale fault each time, back to active within {worst:?} of each restart (status polled at 50 Hz); last run {} of {} answered in time",
        s["answered"], s["cycles"]
    );
}

#[test]
fn daemon_killed_20_times_the_plant_counts_every_seq_and_recovers() {
    let _s = serial();
    let robot = unique_robot("kill-daemon");
    let cfg = scenario_with("kill-daemon", &[NO_MISS_FAULT]);
    let p = sim(&robot, &["--duration", "600"]);
    let mut pts = Points(0x2545_f491_4f6c_dd1d);
    for i in 0..20 {
        let d = daemon(&robot, &cfg, &[]);
        if until_state(&robot, d.id(), "active", Duration::from_secs(60)).is_none() {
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
    let d = daemon(&robot, &cfg, &[]);
    until_state(&robot, d.id(), "active", Duration::from_secs(60)).expect("the last daemon takes over");
    std::thread::sleep(Duration::from_millis(500));
    p.signal(15);
    let s = json_of(&p.wait(Duration::from_secs(30)));
    assert!(n(&s, "misses") > 0, "the dead daemons' periods were counted as misses: {s}");
    assert_eq!(n(&s, "invalid"), 0, "{s}");
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(30)));
    assert_eq!(n(&ds, "faults"), 0, "{ds}");
    assert!(n(&ds, "cycles") > 0, "the last daemon answered: {ds}");
    // What the last daemon answered reached the plant (in time or late); the earlier daemons'
    // answers are in the plant's counts too, so its total is at least the last daemon's.
    assert!(n(&s, "answered") + n(&s, "late") + n(&s, "out_of_order") + 1 >= n(&ds, "cycles"), "{s}\n{ds}");
}

mod libc_sig {
    pub const SIGSTOP: i32 = 19;
    pub const SIGCONT: i32 = 18;
}

#[test]
fn sigstop_of_either_side_is_counted_and_survived() {
    let _s = serial();
    // Stale after 0.5 s: a 50 ms stop plus a VM stall stays under it, 2 s does not.
    let cfg = scenario_with("stop", &[NO_MISS_FAULT, ("stale_periods = 200", "stale_periods = 500")]);
    // The daemon stopped 50 ms, then 2 s: the plant counts misses, the watchdog goes quiet.
    let robot = unique_robot("stop-daemon");
    let sock = NotifySocket::new("stop");
    let mut c = Command::new(bin("rmcd"));
    c.args(["serve", "--robot", &robot, "--json", "--quiet", "--config"])
        .arg(&cfg)
        .env("NOTIFY_SOCKET", &sock.path)
        .env("WATCHDOG_USEC", "200000");
    let d = Guard::spawn(&mut c);
    assert!(sock.wait_for("READY=1", Duration::from_secs(60)));
    let p = sim(&robot, &["--duration", "8"]);
    until_state(&robot, d.id(), "active", Duration::from_secs(60)).expect("active");
    std::thread::sleep(Duration::from_millis(500));
    d.signal(libc_sig::SIGSTOP);
    std::thread::sleep(Duration::from_millis(50));
    d.signal(libc_sig::SIGCONT);
    std::thread::sleep(Duration::from_millis(1000));
    let _backlog = sock.collect(Duration::from_millis(1));
    d.signal(libc_sig::SIGSTOP);
    let quiet = sock.collect(Duration::from_millis(2000));
    d.signal(libc_sig::SIGCONT);
    // Pinging every 100 ms, a running daemon sends ~20 pings in 2 s; a stopped one none but the
    // one that may have been in flight when the signal landed.
    let pings_while_stopped = quiet.iter().filter(|(_, m)| m.contains("WATCHDOG=1")).count();
    assert!(pings_while_stopped <= 1, "no watchdog ping while stopped: {quiet:?}");
    let after = sock.collect(Duration::from_millis(1500));
    assert!(after.iter().any(|(_, m)| m.contains("WATCHDOG=1")), "pings resume after SIGCONT: {after:?}");
    let s = json_of(&p.wait(Duration::from_secs(60)));
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(30)));
    assert_answers_agree(&s, &ds);
    assert!(n(&s, "misses") >= 1500, "2 s without a controller are ~2000 misses: {s}");
    assert!(n(&ds, "skipped_states") + n(&ds, "deadline_misses") > 0, "the daemon saw the gap: {ds}");

    // The plant stopped 50 ms (no fault), then 2 s (a stale-state fault, as specified).
    let robot = unique_robot("stop-plant");
    let d = daemon(&robot, &cfg, &["--duration", "30"]);
    let p = sim(&robot, &["--duration", "6"]);
    until_state(&robot, d.id(), "active", Duration::from_secs(60)).expect("active");
    std::thread::sleep(Duration::from_millis(500));
    p.signal(libc_sig::SIGSTOP);
    std::thread::sleep(Duration::from_millis(50));
    p.signal(libc_sig::SIGCONT);
    std::thread::sleep(Duration::from_millis(800));
    let mid = status(&robot).expect("status");
    assert_eq!(mid["state"], "active", "50 ms is under the 500 ms stale limit: {mid}");
    p.signal(libc_sig::SIGSTOP);
    std::thread::sleep(Duration::from_millis(2000));
    p.signal(libc_sig::SIGCONT);
    let s = json_of(&p.wait(Duration::from_secs(60)));
    assert!(n(&s, "plant_overruns") >= 1500, "the plant counts the periods it lost: {s}");
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(30)));
    assert_answers_agree(&s, &ds);
    assert_eq!(n(&ds, "faults"), 1, "{ds}");
    assert_eq!(ds["fault_cause"], "stale state (plant gone)", "{ds}");
}

#[test]
fn cpu_load_on_either_core_is_counted_not_fatal() {
    let _s = serial();
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let cfg = scenario_with("load", &[NO_MISS_FAULT]);
    for (what, cpu) in [("the other core", 0usize), ("the daemon's core", cores - 1)] {
        let robot = unique_robot("load");
        let d = daemon(&robot, &cfg, &["--duration", "60"]);
        let burn = Guard::spawn(Command::new(bin("rmc-burn")).args(["--cpu", &cpu.to_string(), "--seconds", "5"]));
        let s = json_of(&sim(&robot, &["--duration", "4"]).wait(Duration::from_secs(60)));
        let b = burn.wait(Duration::from_secs(60));
        assert!(b.status.success(), "rmc-burn on CPU {cpu}: {}", String::from_utf8_lossy(&b.stderr));
        assert!(json_of(&b)["iterations"].as_u64().unwrap() > 0, "the load ran");
        d.signal(15);
        let ds = json_of(&d.wait(Duration::from_secs(30)));
        assert_answers_agree(&s, &ds);
        assert_eq!(n(&ds, "faults"), 0, "{what}: load is counted, not fatal: {ds}");
        assert!(n(&ds, "cycles") > 0, "{what}: {ds}");
        eprintln!(
            "rmc-burn on {what}: {} of {} states answered in time, {} misses, round trip p99 {} µs, max {} µs",
            s["answered"], s["cycles"], s["misses"], s["rtt_us"]["p99"], s["rtt_us"]["max"]
        );
    }
}

#[test]
fn the_cycle_record_survives_kill_9_of_its_writer() {
    let _s = serial();
    let robot = unique_robot("torn");
    let dir = std::env::temp_dir().join(format!("rmc-torn-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let cfg = scenario_with("torn", &[NO_MISS_FAULT]);
    let d = daemon(&robot, &cfg, &["--out", dir.to_str().unwrap()]);
    let p = sim(&robot, &["--duration", "30"]);
    until_state(&robot, d.id(), "active", Duration::from_secs(60)).expect("active");
    std::thread::sleep(Duration::from_millis(2500));
    d.signal(9);
    let _ = d.wait(Duration::from_secs(10));
    drop(p);
    let text = std::fs::read_to_string(dir.join("cycles.csv")).expect("cycles.csv is there");
    let rec = rmcd::record::parse_csv(&text, "cycles.csv").expect("what was flushed reads back");
    assert!(rec.rows.len() >= 500, "{} records up to the last flush", rec.rows.len());
    assert!(rec.torn <= 1, "at most the last record is torn, and it is detected: {}", rec.torn);
    assert!(rec.rows.windows(2).all(|w| w[1].seq > w[0].seq), "records in order, none misread");
    assert!(rec.rows.iter().all(|r| r.q[..2].iter().all(|x| x.is_finite())));
    // The last complete record, cut anywhere: detected as torn, never misread.
    let whole = &text[..text.rfind('\n').unwrap() + 1];
    let start = whole[..whole.len() - 1].rfind('\n').unwrap() + 1;
    let complete = rmcd::record::parse_csv(whole, "whole.csv").unwrap().rows.len();
    for cut in (start + 1..whole.len()).step_by(7).chain([whole.len() - 1]) {
        let c = rmcd::record::parse_csv(&whole[..cut], "cut.csv").unwrap();
        assert_eq!((c.torn, c.rows.len()), (1, complete - 1), "cut at byte {cut} of the last record");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_short_soak_accounts_for_every_cycle() {
    let _s = serial();
    let dir = std::env::temp_dir().join(format!("rmc-soak-{}", std::process::id()));
    let secs = std::env::var("RMC_SOAK_SECONDS").unwrap_or_else(|_| "60".into());
    let cfg = scenario_with("soak", &[NO_MISS_FAULT]);
    // The miss rate is a property of the host (and of this debug build beside others); the
    // verdict's miss limit is tested in soak.rs. Here: every state accounted on both sides.
    let out = Guard::spawn(
        Command::new(bin("rmc"))
            .args(["soak", "--duration", &secs, "--json", "--max-miss-rate", "1", "--config"])
            .arg(&cfg)
            .arg("--out")
            .arg(&dir),
    )
    .wait(Duration::from_secs(secs.parse::<u64>().unwrap() + 180));
    let acc: Value =
        serde_json::from_slice(&out.stdout).unwrap_or_else(|_| panic!("{}", String::from_utf8_lossy(&out.stderr)));
    assert!(out.status.success(), "{acc}");
    let a: rmc_tests::SoakSummary = rmc_tests::typed(&acc, "the soak's account");
    assert!(a.every_cycle_accounted && a.daemon_answers_agree && a.no_memory_growth, "{acc}");
    assert_eq!(a.faults, 0, "{acc}");
    assert!(a.states_published >= 900 * secs.parse::<u64>().unwrap(), "{acc}");
    assert!(a.miss_rate.is_some() && a.max_miss_rate == 1.0, "{acc}");
    eprintln!("soak {secs} s: {acc}");
    let _ = std::fs::remove_dir_all(&dir);
}
