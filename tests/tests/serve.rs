//! `rmc-sim` and `rmcd serve` as two processes over real shared memory.
use rmc_tests::{Guard, NotifySocket, bin, json_of, unique_robot};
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

fn full_run(trigger: &str, wait: &str) {
    let robot = unique_robot(&format!("{trigger}-{wait}"));
    let d = daemon(&robot, &["--trigger", trigger, "--wait", wait, "--duration", "4"]);
    let p = sim(&robot, &["--mode", "realtime", "--duration", "2"]).wait(Duration::from_secs(60));
    assert!(p.status.success(), "{}", String::from_utf8_lossy(&p.stderr));
    let ps = json_of(&p);
    let dout = d.wait(Duration::from_secs(60));
    assert!(dout.status.success(), "{}", String::from_utf8_lossy(&dout.stderr));
    let ds = json_of(&dout);
    let n = |v: &serde_json::Value, k: &str| v[k].as_u64().unwrap();
    // Every state the plant published was answered, in time or late; the daemon saw them all.
    assert_eq!(n(&ps, "answered") + n(&ps, "misses"), n(&ps, "cycles"));
    // (Nearly) every state is answered in time, by either trigger: the periodic clock locks
    // its phase a lead after the plant's publications (a clock that followed late states
    // drifted past the deadline and missed about half of them at 10 kHz).
    assert!(n(&ps, "answered") as f64 >= 0.9 * n(&ps, "cycles") as f64, "{trigger}/{wait}: {ps}");
    assert!(n(&ds, "cycles") + 20 >= n(&ps, "answered"), "{ds} vs {ps}");
    assert!(ds["metrics"]["response_us"]["count"].as_u64().unwrap() > 0);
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
        full_run("event", wait);
    }
}

#[test]
fn periodic_trigger_answers_the_newest_state() {
    let _s = serial();
    full_run("periodic", "hybrid");
}

#[test]
fn lockstep_runs_far_faster_than_real_time_with_the_default_hybrid_wait() {
    // A lockstep plant publishes as soon as it has its torque. A hybrid wait that expected each
    // state a period after the last slept through most of every period (about 1,000 to 2,400
    // cycles/s at 1 kHz); it now expects the last inter-arrival.
    let _s = serial();
    let robot = unique_robot("lockstep-hybrid");
    let d = daemon(&robot, &["--wait", "hybrid", "--duration", "30"]);
    let p = sim(&robot, &["--mode", "lockstep", "--duration", "4"]).wait(Duration::from_secs(60));
    assert!(p.status.success(), "{}", String::from_utf8_lossy(&p.stderr));
    let ps = json_of(&p);
    assert!(ps["cycles_per_s"].as_f64().unwrap() >= 8000.0, "{ps}");
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(60)));
    assert_eq!(ds["faults"], 0, "{ds}");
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
    let d = daemon(&robot, &["--duration", "2.5", "--out", out.to_str().unwrap()]);
    let p = sim(&robot, &["--mode", "lockstep", "--duration", "1", "--nan-state", "300"]).wait(Duration::from_secs(60));
    assert!(p.status.success());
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
    let d = daemon(&robot, &["--duration", "5"]);
    let first = sim(&robot, &["--mode", "realtime", "--duration", "30"]);
    std::thread::sleep(Duration::from_millis(1500));
    drop(first); // kill -9
    std::thread::sleep(Duration::from_millis(500));
    let again = sim(&robot, &["--mode", "realtime", "--duration", "1"]).wait(Duration::from_secs(60));
    assert!(again.status.success(), "no stale-resource error: {}", String::from_utf8_lossy(&again.stderr));
    let s = json_of(&again);
    assert!(s["answered"].as_u64().unwrap() >= 900, "the daemon answered the new plant: {s}");
    let ds = json_of(&d.wait(Duration::from_secs(60)));
    assert!(ds["cycles"].as_u64().unwrap() >= 2000);
}

#[test]
fn daemon_killed_and_restarted_plant_recovers() {
    let _s = serial();
    let robot = unique_robot("dkill");
    let first = daemon(&robot, &["--duration", "30"]);
    let p = sim(&robot, &["--mode", "realtime", "--duration", "4"]);
    std::thread::sleep(Duration::from_millis(1500));
    drop(first); // kill -9 of the controller
    std::thread::sleep(Duration::from_millis(300));
    let second = daemon(&robot, &["--duration", "4"]);
    let out = p.wait(Duration::from_secs(60));
    let s = json_of(&out);
    let n = |k: &str| s[k].as_u64().unwrap();
    assert_eq!(n("answered") + n("misses"), n("cycles"));
    assert!(n("misses") >= 100, "the gap is counted: {s}");
    assert!(n("answered") >= 1000, "the restarted daemon took over: {s}");
    drop(second);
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
}

#[test]
fn watchdog_pings_stop_when_the_loop_stalls() {
    let _s = serial();
    let robot = unique_robot("wd");
    let sock = NotifySocket::new("wd");
    let mut c = Command::new(bin("rmcd"));
    c.args(["serve", "--robot", &robot, "--quiet", "--priority", "0", "--duration", "6", "--inject-stall", "2.5"])
        .env("NOTIFY_SOCKET", &sock.path)
        .env("WATCHDOG_USEC", "200000");
    let d = Guard::spawn(&mut c);
    assert!(sock.wait_for("READY=1", Duration::from_secs(60)));
    let _plant = sim(&robot, &["--mode", "realtime", "--duration", "10"]);
    let msgs = sock.collect(Duration::from_millis(4500));
    let pings: Vec<Duration> = msgs.iter().filter(|(_, m)| m.contains("WATCHDOG=1")).map(|(t, _)| *t).collect();
    assert!(msgs.iter().any(|(_, m)| m.contains("STATUS=state")), "STATUS lines: {msgs:?}");
    assert!(pings.iter().filter(|t| t.as_secs_f64() < 2.0).count() >= 5, "pings while healthy: {pings:?}");
    assert!(pings.iter().all(|t| t.as_secs_f64() < 3.2), "pings after the stall: {pings:?}");
    drop(d);
}

#[test]
fn status_and_ctl_drive_the_lifecycle_through_iceoryx2() {
    let _s = serial();
    let robot = unique_robot("ctl");
    let d = daemon(&robot, &["--duration", "8"]);
    let _p = sim(&robot, &["--mode", "realtime", "--duration", "7"]);
    std::thread::sleep(Duration::from_millis(1500));
    let rmcd = |args: &[&str]| Command::new(bin("rmcd")).args(args).args(["--robot", &robot]).output().unwrap();
    let st = rmcd(&["status", "--json"]);
    assert!(st.status.success(), "{}", String::from_utf8_lossy(&st.stderr));
    let v: serde_json::Value = serde_json::from_slice(&st.stdout).unwrap();
    assert_eq!(v["state"], "active");
    assert!(v["cycles"].as_u64().unwrap() > 100);
    assert!(v["response_us"]["p50"].as_f64().unwrap() > 0.0);
    let off = rmcd(&["ctl", "deactivate"]);
    assert!(
        off.status.success() && String::from_utf8_lossy(&off.stdout).contains("inactive"),
        "{}",
        String::from_utf8_lossy(&off.stderr)
    );
    let on = rmcd(&["ctl", "activate"]);
    assert!(on.status.success() && String::from_utf8_lossy(&on.stdout).contains("active"));
    let ds = json_of(&d.wait(Duration::from_secs(60)));
    assert!(ds["active_cycles"].as_u64().unwrap() < ds["cycles"].as_u64().unwrap(), "some cycles were safe: {ds}");
    let none =
        Command::new(bin("rmcd")).args(["status", "--robot", "nobody-here", "--timeout", "0.3"]).output().unwrap();
    assert_eq!(none.status.code(), Some(2));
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
    let d = daemon(&robot, &["--config", example, "--duration", "20"]);
    let p = sim(&robot, &["--config", plant_cfg.to_str().unwrap(), "--mode", "lockstep", "--duration", "4"])
        .wait(Duration::from_secs(120));
    assert!(p.status.success(), "{}", String::from_utf8_lossy(&p.stderr));
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(60)));
    assert_eq!(ds["fault_cause"], "tracking error left the certified envelope (plant outside Ψ?)", "{ds}");
    assert!(ds["envelope_checks"].as_u64().unwrap() > 0);
    // And the certified plant itself does not trip it.
    let robot = unique_robot("env-ok");
    let d = daemon(&robot, &["--config", example, "--duration", "20"]);
    let p = sim(&robot, &["--config", example, "--mode", "lockstep", "--duration", "2"]).wait(Duration::from_secs(120));
    assert!(p.status.success());
    d.signal(15);
    let ds = json_of(&d.wait(Duration::from_secs(60)));
    assert_eq!(ds["faults"], 0, "never the envelope: {ds}");
    assert_eq!(ds["plant_runs_ended"], 1, "{ds}");
    assert!(ds["envelope_checks"].as_u64().unwrap() >= 19_000, "{ds}");
    let _ = std::fs::remove_dir_all(dir);
}
