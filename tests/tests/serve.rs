//! `rmc-sim` and `rmcd serve` as two processes over real shared memory.
//!
//! They run on a loaded two-vCPU VM in a debug build: they assert behaviour (what is answered,
//! counted, faulted, on both sides), never speed; the speed figures are rmc-bench's.
use rmc_tests::{
    Guard, NO_MISS_FAULT, NotifySocket, assert_answers_agree, bin, json_of, scenario_text_with, scenario_with,
    unique_robot, until_state,
};
use std::process::Command;
use std::sync::Mutex;
use std::time::Duration;

static SERIAL: Mutex<()> = Mutex::new(());
fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

/// Starts `rmcd serve` and waits for its READY=1 (sd_notify), as systemd would.
fn daemon(robot: &str, extra: &[&str]) -> Guard {
    let sock = NotifySocket::new(robot);
    let mut c = Command::new(bin("rmcd"));
    c.args(["serve", "--robot", robot, "--json", "--quiet", "--priority", "0"])
        .args(extra)
        .env("NOTIFY_SOCKET", &sock.path);
    let g = Guard::spawn(&mut c);
    assert!(sock.wait_for("READY=1", Duration::from_secs(60)), "rmcd serve never became ready");
    g
}

fn sim(robot: &str, extra: &[&str]) -> Guard {
    let mut c = Command::new(bin("rmc-sim"));
    c.args(["--robot", robot, "--json", "--quiet", "--connect-timeout", "20"]).args(extra);
    Guard::spawn(&mut c)
}

/// `plant_wait`: rmc-sim's `--wait` (block: it waits on the command event; spin: it polls, and
/// the daemon leaves out its notifications).
fn full_run(trigger: &str, wait: &str, plant_wait: &str) {
    let robot = unique_robot(&format!("{trigger}-{wait}-{plant_wait}"));
    let cfg = scenario_with("full-run", &[NO_MISS_FAULT]);
    let cfg = cfg.to_str().unwrap();
    let d = daemon(&robot, &["--config", cfg, "--trigger", trigger, "--wait", wait, "--duration", "30"]);
    let p = sim(&robot, &["--config", cfg, "--mode", "realtime", "--duration", "2", "--wait", plant_wait])
        .wait(Duration::from_secs(60));
    assert!(p.status.success(), "{}", String::from_utf8_lossy(&p.stderr));
    let ps = json_of(&p);
    d.signal(15);
    let dout = d.wait(Duration::from_secs(60));
    assert!(dout.status.success(), "{}", String::from_utf8_lossy(&dout.stderr));
    let ds = json_of(&dout);
    // Every answer the daemon sent reached the plant (in time or late), each side counting on
    // its own; the plant answered nothing it did not receive.
    let (answered, _, misses, published) = assert_answers_agree(&ps, &ds);
    assert!(answered > 0, "{trigger}/{wait}: {ps}");
    assert_eq!(ds["metrics"]["response_us"]["count"], ds["cycles"], "one response time per answer: {ds}");
    eprintln!(
        "{trigger}/{wait}, plant {plant_wait}: {answered} of {published} states answered in time, {misses} misses"
    );
    // A polling plant's answers go out without the event; a blocking plant's with it.
    let skipped = if plant_wait == "spin" { ds["cycles"].as_u64().unwrap() } else { 0 };
    assert_eq!(ds["notifies_skipped"], skipped, "{ds}");
    // Spin and hybrid waits warm the law before the states of a real-time plant (2000 of
    // them, each due most of a period after the last answer) or the periodic trigger's clock;
    // blocking never does.
    let warm_ups = ds["wait_outcomes"]["warm_ups"].as_u64().unwrap();
    if wait != "block" {
        assert!(warm_ups > 0, "{trigger}/{wait}: no warm-up: {ds}");
    } else {
        assert_eq!(warm_ups, 0, "{trigger}/{wait}: {ds}");
    }
    assert_eq!(ps["wait"], plant_wait);
    assert_eq!(ds["page_faults"]["major"], 0);
    // The plant's end was announced (END_OF_RUN): the daemon went inactive, not to a fault.
    assert_eq!(ds["plant_runs_ended"], 1, "{ds}");
    assert_eq!(ds["faults"], 0, "{ds}");
    assert_eq!(ds["state"], "inactive", "{ds}");
}

#[test]
fn event_trigger_answers_every_state_in_each_wait_strategy() {
    let _s = serial();
    for wait in ["block", "spin", "hybrid"] {
        full_run("event", wait, "block");
    }
}

#[test]
fn a_spinning_plant_is_answered_by_every_wait_strategy_without_notifications() {
    let _s = serial();
    for wait in ["block", "spin", "hybrid"] {
        full_run("event", wait, "spin");
    }
    full_run("periodic", "hybrid", "spin");
}

#[test]
fn lockstep_spinning_on_both_sides_pairs_every_state() {
    // Both poll: the plant flags ANSWER_POLLED, the daemon spins; each rests within the
    // real-time budget. Every state is answered exactly once, without notifications.
    let _s = serial();
    let robot = unique_robot("lockstep-spin");
    let cfg = scenario_with("lockstep-spin", &[NO_MISS_FAULT]);
    let d = daemon(&robot, &["--config", cfg.to_str().unwrap(), "--wait", "spin", "--duration", "120"]);
    let p = sim(&robot, &["--mode", "lockstep", "--duration", "3", "--wait", "spin"]).wait(Duration::from_secs(120));
    assert!(p.status.success(), "{}", String::from_utf8_lossy(&p.stderr));
    let ps = json_of(&p);
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(60)));
    assert_answers_agree(&ps, &ds);
    assert_eq!(ps["answered"], 3000, "{ps}");
    assert_eq!(ps["misses"], 0, "{ps}");
    assert_eq!(ds["notifies_skipped"], ds["cycles"], "{ds}");
    assert_eq!(ds["faults"], 0, "{ds}");
    assert!(ds["rt_budget"]["busy_fraction"].as_f64().is_some(), "the summary carries the budget: {ds}");
}

#[test]
fn a_dedicated_core_is_refused_while_the_kernel_throttles() {
    let _s = serial();
    let throttled = rmc_rt::budget::RtBudget::read().is_some_and(|b| !b.unlimited());
    let robot = unique_robot("dedicated");
    let mut c = Command::new(bin("rmcd"));
    c.args(["serve", "--robot", &robot, "--quiet", "--priority", "0", "--duration", "1", "--dedicated-core"]);
    let out = Guard::spawn(&mut c).wait(Duration::from_secs(30));
    let err = String::from_utf8_lossy(&out.stderr);
    // The default wait is hybrid: a dedicated core needs spin, whatever the kernel.
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("needs wait = spin"), "{err}");
    if throttled {
        let mut c = Command::new(bin("rmcd"));
        c.args(["serve", "--robot", &robot, "--quiet", "--priority", "0", "--duration", "1", "--dedicated-core"])
            .args(["--wait", "spin"]);
        let out = Guard::spawn(&mut c).wait(Duration::from_secs(30));
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert!(err.contains("dedicated core refused") && err.contains("sched_rt_runtime_us = -1"), "{err}");
    }
}

#[test]
fn periodic_trigger_answers_the_newest_state() {
    let _s = serial();
    full_run("periodic", "hybrid", "block");
}

#[test]
fn lockstep_with_the_default_hybrid_wait_pairs_every_state() {
    // A lockstep plant publishes as soon as it has its torque; the hybrid wait expects it then
    // (serve/expect.rs, unit-tested: a wait that expected each state a period after the last
    // slept through most of every period). Here: the whole lockstep run, every state answered
    // exactly once, no fault. (Its speed is rmc-bench's lockstep figure.)
    let _s = serial();
    let robot = unique_robot("lockstep-hybrid");
    let cfg = scenario_with("lockstep", &[NO_MISS_FAULT]);
    let d = daemon(&robot, &["--config", cfg.to_str().unwrap(), "--wait", "hybrid", "--duration", "120"]);
    let p = sim(&robot, &["--mode", "lockstep", "--duration", "4"]).wait(Duration::from_secs(120));
    assert!(p.status.success(), "{}", String::from_utf8_lossy(&p.stderr));
    let ps = json_of(&p);
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(60)));
    assert_answers_agree(&ps, &ds);
    assert_eq!(ps["answered"], 4000, "4 s at 1 kHz in lockstep: every state answered: {ps}");
    assert_eq!(ps["misses"], 0, "{ps}");
    assert_eq!(ds["faults"], 0, "{ds}");
    eprintln!("lockstep, hybrid wait: {:.0} cycles/s", ps["cycles_per_s"].as_f64().unwrap());
}

#[test]
fn a_second_daemon_for_the_same_robot_is_refused() {
    let _s = serial();
    let robot = unique_robot("dup");
    let _first = daemon(&robot, &["--duration", "10"]);
    let mut c = Command::new(bin("rmcd"));
    c.args(["serve", "--robot", &robot, "--quiet", "--priority", "0", "--duration", "1"]);
    let second = Guard::spawn(&mut c).wait(Duration::from_secs(30));
    assert_eq!(second.status.code(), Some(3), "{}", String::from_utf8_lossy(&second.stderr));
    assert!(String::from_utf8_lossy(&second.stderr).contains("another controller already drives"));
}

#[test]
fn a_nan_state_faults_within_one_cycle() {
    let _s = serial();
    let robot = unique_robot("nan");
    let out = std::env::temp_dir().join(format!("rmc-serve-nan-{}", std::process::id()));
    let cfg = scenario_with("nan", &[NO_MISS_FAULT]);
    let d = daemon(&robot, &["--config", cfg.to_str().unwrap(), "--duration", "60", "--out", out.to_str().unwrap()]);
    let p = sim(&robot, &["--mode", "lockstep", "--duration", "1", "--nan-state", "300"]).wait(Duration::from_secs(60));
    assert!(p.status.success());
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(60)));
    // The fault report carries the last states, the NaN one last.
    let last = ds["fault_last_states"].as_array().unwrap();
    assert!(last.len() >= 10 && last.last().unwrap()["seq"] == 300, "{ds}");
    // Every cycle is in the per-cycle recording, nothing dropped.
    assert_eq!(ds["records_dropped"], 0);
    let csv = std::fs::read_to_string(out.join("cycles.csv")).unwrap();
    assert_eq!(csv.lines().count() as u64 - 1, ds["cycles"].as_u64().unwrap());
    assert_eq!(ds["recorded_cycles"], ds["cycles"]);
    assert!(csv.starts_with("seq,stamp_ns,state,q1,q2,qd1,qd2,q_des1,q_des2,tau1,tau2,state_age_ns"));
    let rec = rmcd::record::parse_csv(&csv, "cycles.csv").unwrap();
    assert_eq!((rec.torn, rec.rows.len() as u64), (0, ds["cycles"].as_u64().unwrap()), "every line checks (CRC)");
    assert!(rec.rows.iter().filter(|r| r.state != 1).all(|r| r.q_des[0].is_nan()), "no q_des where not active");
    for f in ["response.hgrm", "compute.hgrm", "serve-summary.json", "intervals.hlog"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let hlog = std::fs::read_to_string(out.join("intervals.hlog")).unwrap();
    assert!(hlog.contains("#[StartTime:") && hlog.lines().any(|l| l.starts_with("Tag=response,")), "{hlog}");
    let _ = std::fs::remove_dir_all(&out);
    assert_eq!(ds["fault_cause"], "invalid state (non-finite or wrong joint count)", "{ds}");
    assert_eq!(ds["invalid_states"], 1);
    assert_eq!(ds["faults"], 1);
    assert_eq!(ds["active_cycles"], 300, "active for seqs 0..299, safe from the NaN on: {ds}");
}

#[test]
fn plant_killed_and_restarted_daemon_recovers() {
    let _s = serial();
    let robot = unique_robot("kill");
    let cfg = scenario_with("kill", &[NO_MISS_FAULT]);
    let d = daemon(&robot, &["--config", cfg.to_str().unwrap(), "--duration", "120"]);
    let first = sim(&robot, &["--mode", "realtime", "--duration", "30"]);
    until_state(&robot, d.id(), "active", Duration::from_secs(60)).expect("active");
    drop(first); // kill -9
    until_state(&robot, d.id(), "fault", Duration::from_secs(60)).expect("the dead plant's silence: a stale fault");
    let again = sim(&robot, &["--mode", "realtime", "--duration", "1"]).wait(Duration::from_secs(60));
    assert!(again.status.success(), "no stale-resource error: {}", String::from_utf8_lossy(&again.stderr));
    let s = json_of(&again);
    assert!(s["answered"].as_u64().unwrap() > 0, "the daemon answered the new plant: {s}");
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(60)));
    assert_eq!(
        (ds["new_runs"].as_u64(), ds["faults"].as_u64(), ds["stale_recoveries"].as_u64()),
        (Some(1), Some(1), Some(1)),
        "{ds}"
    );
    assert_eq!(ds["plant_runs_ended"], 1, "the second run ended on purpose: {ds}");
    assert_eq!(ds["state"], "inactive", "{ds}");
}

#[test]
fn daemon_killed_and_restarted_plant_recovers() {
    let _s = serial();
    let robot = unique_robot("dkill");
    let cfg = scenario_with("dkill", &[NO_MISS_FAULT]);
    let cfg = cfg.to_str().unwrap();
    let first = daemon(&robot, &["--config", cfg, "--duration", "120"]);
    let p = sim(&robot, &["--mode", "realtime", "--duration", "600"]);
    until_state(&robot, first.id(), "active", Duration::from_secs(60)).expect("active");
    drop(first); // kill -9 of the controller
    std::thread::sleep(Duration::from_millis(300));
    let second = daemon(&robot, &["--config", cfg, "--duration", "120"]);
    until_state(&robot, second.id(), "active", Duration::from_secs(60)).expect("the restarted daemon takes over");
    std::thread::sleep(Duration::from_millis(500));
    p.signal(15);
    let s = json_of(&p.wait(Duration::from_secs(60)));
    second.signal(15);
    let ds = json_of(&second.wait(Duration::from_secs(60)));
    let n = |k: &str| s[k].as_u64().unwrap();
    assert!(n("misses") >= 100, "the 300 ms without a controller are counted: {s}");
    assert!(ds["cycles"].as_u64().unwrap() > 0, "{ds}");
    // The second daemon's answers all reached the plant; the first one's are in its counts too.
    assert!(n("answered") + n("late") + n("out_of_order") + 1 >= ds["cycles"].as_u64().unwrap(), "{s}\n{ds}");
    assert_eq!(ds["faults"], 0, "{ds}");
}

#[test]
fn a_bad_scenario_is_rejected_with_a_clear_error() {
    let dir = std::env::temp_dir().join(format!("rmc-serve-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("bad.toml");
    std::fs::write(&f, "[robot]\nbuiltin = \"kelly-2link\"\n[timing]\ntrigger = \"sometimes\"\n").unwrap();
    let out = Command::new(bin("rmcd")).args(["serve", "--config", f.to_str().unwrap()]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("bad.toml:4:") && e.contains("timing.trigger"), "{e}");
    // A command-line override is checked as the file's key is.
    let out = Command::new(bin("rmcd")).args(["serve", "--warm-us", "1000", "--duration", "1"]).output().unwrap();
    assert!(!out.status.success());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("--warm-us 1000: expected a lead shorter than the period (1000 µs)"), "{e}");
}

/// The times of the `WATCHDOG=1` messages among `msgs`.
fn pings(msgs: &[(Duration, String)]) -> Vec<Duration> {
    msgs.iter().filter(|(_, m)| m.contains("WATCHDOG=1")).map(|(t, _)| *t).collect()
}

#[test]
fn watchdog_pings_stop_when_the_loop_stalls() {
    let _s = serial();
    let robot = unique_robot("wd");
    let sock = NotifySocket::new("wd");
    let cfg = scenario_with("wd", &[NO_MISS_FAULT]);
    let mut c = Command::new(bin("rmcd"));
    c.args(["serve", "--robot", &robot, "--quiet", "--priority", "0", "--duration", "60", "--inject-stall", "2"])
        .args(["--config", cfg.to_str().unwrap()])
        .env("NOTIFY_SOCKET", &sock.path)
        .env("WATCHDOG_USEC", "200000");
    let d = Guard::spawn(&mut c);
    assert!(sock.wait_for("READY=1", Duration::from_secs(60)));
    let _plant = sim(&robot, &["--mode", "realtime", "--duration", "30"]);
    let msgs = sock.collect(Duration::from_millis(6000));
    let pings = pings(&msgs);
    assert!(msgs.iter().any(|(_, m)| m.contains("STATUS=state")), "STATUS lines: {msgs:?}");
    // Pings every 100 ms while the loop runs, then, once the loop hangs (2 s after it
    // started), none for the rest: the last ping is followed by silence to the end.
    assert!(pings.len() >= 3, "pings while healthy: {pings:?}");
    let last = *pings.last().unwrap();
    assert!(Duration::from_millis(6000) - last >= Duration::from_millis(2500), "pings stop for good: {pings:?}");
    drop(d);
}

#[test]
fn consecutive_deadline_misses_fault_and_withhold_the_watchdog() {
    // A deadline of 1 µs: every answer is late by the daemon's own clock. After
    // max_consecutive_misses (20) in a row: the fault; the loop still runs (STATUS lines go on,
    // safe torques are answered) but the watchdog is no longer pinged, since deadlines do not hold.
    let _s = serial();
    let robot = unique_robot("misses");
    let sock = NotifySocket::new("misses");
    let cfg = scenario_with("misses", &[("deadline_s = 0.0008", "deadline_s = 0.000001")]);
    let mut c = Command::new(bin("rmcd"));
    c.args(["serve", "--robot", &robot, "--json", "--quiet", "--priority", "0", "--duration", "60"])
        .args(["--config", cfg.to_str().unwrap()])
        .env("NOTIFY_SOCKET", &sock.path)
        .env("WATCHDOG_USEC", "200000");
    let d = Guard::spawn(&mut c);
    assert!(sock.wait_for("READY=1", Duration::from_secs(60)));
    let before = pings(&sock.collect(Duration::from_millis(600)));
    assert!(!before.is_empty(), "a healthy daemon pings before any plant runs: {before:?}");
    let plant = sim(&robot, &["--mode", "lockstep", "--duration", "3600"]);
    until_state(&robot, d.id(), "fault", Duration::from_secs(60)).expect("the consecutive-miss fault");
    let _ = sock.collect(Duration::from_millis(300)); // a ping already in flight
    let cycles = |m: &[(Duration, String)]| {
        m.iter()
            .filter_map(|(_, t)| t.split(", ").nth(1)?.strip_suffix(" cycles")?.parse::<u64>().ok())
            .collect::<Vec<_>>()
    };
    // STATUS comes once a second from the supervisor, which a loaded machine may delay: collect
    // for at least 2 s, and on until two STATUS lines came (at most 20 s).
    let mut after = Vec::new();
    let t0 = std::time::Instant::now();
    while t0.elapsed() < Duration::from_secs(20) && (t0.elapsed() < Duration::from_secs(2) || cycles(&after).len() < 2)
    {
        after.extend(sock.collect(Duration::from_millis(500)));
    }
    assert!(pings(&after).is_empty(), "no watchdog ping once deadlines do not hold: {after:?}");
    let c = cycles(&after);
    assert!(c.len() >= 2 && c.last() > c.first(), "the loop runs on (STATUS cycles grow): {after:?}");
    drop(plant);
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(60)));
    assert_eq!(ds["fault_cause"], "consecutive deadline misses", "{ds}");
    assert_eq!(ds["faults"], 1, "{ds}");
    assert!(ds["deadline_misses"].as_u64().unwrap() >= 20, "{ds}");
}

#[test]
fn status_and_ctl_drive_the_lifecycle_through_iceoryx2() {
    let _s = serial();
    let robot = unique_robot("ctl");
    let cfg = scenario_with("ctl", &[NO_MISS_FAULT]);
    let d = daemon(&robot, &["--config", cfg.to_str().unwrap(), "--duration", "120"]);
    // NaN states from seq 12000 (12 s in) for 50 ms: an invalid-state fault, which only `reset`
    // clears. The daemon answers the newest state (a stalled cycle skips the ones in between),
    // so on a loaded host a single NaN state can go unseen: 50 of them cannot. The lifecycle
    // commands that change the state come after the fault.
    let nan: Vec<String> = (12000..12050).flat_map(|k| ["--nan-state".to_string(), k.to_string()]).collect();
    let mut sim_args = vec!["--mode", "realtime", "--duration", "60"];
    sim_args.extend(nan.iter().map(String::as_str));
    let _p = sim(&robot, &sim_args);
    until_state(&robot, d.id(), "active", Duration::from_secs(60)).expect("active");
    std::thread::sleep(Duration::from_millis(1500)); // the status's percentiles fill once a second
    let rmcd = |args: &[&str]| Command::new(bin("rmcd")).args(args).args(["--robot", &robot]).output().unwrap();
    let said = |o: &std::process::Output, state: &str| {
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert_eq!(String::from_utf8_lossy(&o.stdout), format!("robot {robot}: {state}\n"));
    };
    let st = rmcd(&["status", "--json"]);
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
    let v: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
    assert_eq!(v["state"], "active");
    assert_eq!(v["pid"], d.id(), "{v}");
    assert!(v["cycles"].as_u64().unwrap() > 0);
    assert!(v["response_us"]["p50"].as_f64().unwrap() > 0.0);
    // `reset` is refused (no effect) while not in fault.
    assert_eq!(rmcd(&["ctl", "reset"]).status.code(), Some(1), "reset outside a fault does nothing");
    until_state(&robot, d.id(), "fault", Duration::from_secs(60)).expect("the NaN state faults");
    said(&rmcd(&["ctl", "reset"]), "inactive");
    said(&rmcd(&["ctl", "activate"]), "active");
    said(&rmcd(&["ctl", "deactivate"]), "inactive");
    said(&rmcd(&["ctl", "activate"]), "active");
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(60)));
    assert_eq!(ds["faults"], 1, "{ds}");
    let invalid = ds["invalid_states"].as_u64().unwrap();
    assert!((1..=50).contains(&invalid), "the NaN states seen, none after them: {ds}");
    assert!(ds["active_cycles"].as_u64().unwrap() < ds["cycles"].as_u64().unwrap(), "some cycles were safe: {ds}");
    let none =
        Command::new(bin("rmcd")).args(["status", "--robot", "nobody-here", "--timeout", "0.3"]).output().unwrap();
    assert_eq!(none.status.code(), Some(2));
}

#[test]
fn require_realtime_refuses_to_run_without_it() {
    // CPU 999 does not exist: the affinity is refused. With require_realtime = true that is a
    // start-up error; with the default (false) a warning, and the daemon serves.
    let _s = serial();
    let strict = scenario_with("strict", &[("require_realtime = false", "require_realtime = true")]);
    let robot = unique_robot("strict");
    let o = Command::new(bin("rmcd"))
        .args(["serve", "--robot", &robot, "--quiet", "--cpu", "999", "--duration", "1", "--config"])
        .arg(&strict)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("require_realtime") && err.contains("999"), "{err}");
    let lax = Command::new(bin("rmcd"))
        .args(["serve", "--robot", &unique_robot("lax"), "--quiet", "--cpu", "999", "--duration", "0.5", "--json"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&lax.stderr);
    assert!(lax.status.success(), "{err}");
    assert!(err.contains("warning") && err.contains("999"), "the refusal is said: {err}");
    assert_eq!(json_of(&lax)["realtime_granted"], false);
}

#[test]
fn sigterm_ends_with_safe_torques_and_a_clean_exit() {
    let _s = serial();
    let robot = unique_robot("term");
    let d = daemon(&robot, &[]);
    // An hour of plant time: lockstep runs at tens of thousands of cycles per second, so the
    // plant is still running when the daemon gets its SIGTERM.
    let p = sim(&robot, &["--mode", "lockstep", "--duration", "3600", "--resend-ms", "100"]);
    std::thread::sleep(Duration::from_millis(1500));
    d.signal(15);
    let out = d.wait(Duration::from_secs(30));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let ds = json_of(&out);
    assert_eq!(ds["state"], "inactive", "left in the safe state: {ds}");
    assert!(ds["cycles"].as_u64().unwrap() > ds["active_cycles"].as_u64().unwrap(), "safe answers after SIGTERM: {ds}");
    drop(p);
}

#[test]
fn a_plant_outside_the_certified_box_trips_the_envelope_fault() {
    let _s = serial();
    let robot = unique_robot("env");
    let example = concat!(env!("CARGO_MANIFEST_DIR"), "/../examples/slotine-li.toml");
    // The same arm, but the true plant carries a large disturbance the certificate never allowed.
    let dir = std::env::temp_dir().join(format!("rmc-env-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let plant_cfg = dir.join("outside.toml");
    let text = std::fs::read_to_string(example).unwrap().replace(
        "noise = [0.02, 0.02] # N·m\nbound = 0.05",
        "constant = [40.0, -40.0]\nnoise = [0.02, 0.02]\nbound = 60.0",
    );
    assert!(text.contains("constant = [40.0, -40.0]"));
    std::fs::write(&plant_cfg, text).unwrap();
    // The daemon's scenario is the example's, but that neither a deadline miss nor a VM stall
    // can fault it first: lockstep has no deadline that matters, and the test is about the
    // envelope (a debug build on a loaded VM misses the 80 µs deadline in streaks).
    let tolerant = scenario_text_with(
        "env",
        &std::fs::read_to_string(example).unwrap(),
        &[("stale_periods = 2000", "stale_periods = 50000\nmax_consecutive_misses = 100000000")],
    );
    let example = tolerant.to_str().unwrap();
    let d = daemon(&robot, &["--config", example, "--duration", "300"]);
    let p = sim(&robot, &["--config", plant_cfg.to_str().unwrap(), "--mode", "lockstep", "--duration", "4"])
        .wait(Duration::from_secs(120));
    assert!(p.status.success(), "{}", String::from_utf8_lossy(&p.stderr));
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(60)));
    assert_eq!(ds["fault_cause"], "tracking error left the certified envelope (plant outside Ψ?)", "{ds}");
    assert!(ds["envelope_checks"].as_u64().unwrap() > 0);
    // And the certified plant itself does not trip it.
    let robot = unique_robot("env-ok");
    let d = daemon(&robot, &["--config", example, "--duration", "300"]);
    let p = sim(&robot, &["--config", example, "--mode", "lockstep", "--duration", "2"]).wait(Duration::from_secs(120));
    assert!(p.status.success());
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(60)));
    assert_eq!(ds["faults"], 0, "never the envelope: {ds}");
    assert_eq!(ds["plant_runs_ended"], 1, "{ds}");
    assert!(ds["envelope_checks"].as_u64().unwrap() >= 19_000, "{ds}");
    let _ = std::fs::remove_dir_all(dir);
}
