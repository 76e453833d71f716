//! rmc-sim as a separate process, driven by the test controller over real iceoryx2 shared
//! memory, in both modes.
use rmc_tests::{Guard, bin, json_of, unique_robot};
use std::process::Command;
use std::sync::Mutex;
use std::time::Duration;

/// The tests share two vCPUs: run them one at a time so that real-time runs are not starved by
/// the spinning of a parallel lockstep run.
static SERIAL: Mutex<()> = Mutex::new(());

fn serial() -> std::sync::MutexGuard<'static, ()> {
    SERIAL.lock().unwrap_or_else(|e| e.into_inner())
}

fn controller(robot: &str, extra: &[&str]) -> Guard {
    let mut c = Command::new(bin("rmc-test-controller"));
    c.args(["--robot", robot]).args(extra);
    if !extra.contains(&"--idle-exit") {
        c.args(["--idle-exit", "1.5"]);
    }
    Guard::spawn(&mut c)
}

fn sim(robot: &str, extra: &[&str]) -> Guard {
    let mut c = Command::new(bin("rmc-sim"));
    c.args(["--robot", robot, "--json", "--quiet", "--connect-timeout", "20", "--resend-ms", "5000"]).args(extra);
    Guard::spawn(&mut c)
}

fn tmpdir(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("rmc-test-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn lockstep_pairs_every_state_with_its_torque() {
    let _serial = serial();
    let robot = unique_robot("pair");
    let dir = tmpdir("pair");
    let log = dir.join("ctl.log");
    let ctl = controller(&robot, &["--log", log.to_str().unwrap()]);
    let out = sim(&robot, &["--mode", "lockstep", "--duration", "1.0"]).wait(Duration::from_secs(60));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let s = json_of(&out);
    assert_eq!(s["cycles"], 1000);
    assert_eq!(s["answered"], 1000);
    for k in ["misses", "misses_late_state", "late", "out_of_order", "invalid", "resends"] {
        assert_eq!(s[k], 0, "{k}: {s}");
    }
    assert_eq!(s["rtt_us"]["count"], 1000);
    let ctl_out = ctl.wait(Duration::from_secs(10));
    assert!(ctl_out.status.success());
    let seqs: Vec<u64> = std::fs::read_to_string(&log)
        .unwrap()
        .lines()
        .map(|l| l.split_whitespace().next().unwrap().parse().unwrap())
        .collect();
    assert_eq!(seqs, (0..1000).collect::<Vec<u64>>(), "the controller saw every seq once, in order");
}

fn lockstep_truth(seed: &str, tag: &str) -> String {
    let robot = unique_robot(tag);
    let dir = tmpdir(tag);
    let _ctl = controller(&robot, &[]);
    let out =
        sim(&robot, &["--mode", "lockstep", "--duration", "0.5", "--seed", seed, "--record", dir.to_str().unwrap()])
            .wait(Duration::from_secs(60));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(json_of(&out)["recorded_rows"], 500);
    let theta = std::fs::read_to_string(dir.join("theta.json")).unwrap();
    assert!(theta.contains("link_masses_kg"));
    std::fs::read_to_string(dir.join("truth.csv")).unwrap()
}

#[test]
fn lockstep_is_bit_identical_per_seed_and_differs_across_seeds() {
    let _serial = serial();
    let a = lockstep_truth("7", "det-a");
    let b = lockstep_truth("7", "det-b");
    let c = lockstep_truth("8", "det-c");
    assert_eq!(a.lines().count(), 501);
    assert!(a.starts_with("t_s,seq,answered,q1,q2,qd1,qd2,tau1,tau2"));
    assert_eq!(a, b, "same seed, same run");
    assert_ne!(a, c, "another seed draws another plant");
}

#[test]
fn realtime_accounts_for_every_cycle_and_counts_faults() {
    let _serial = serial();
    let robot = unique_robot("rt");
    let dir = tmpdir("rt");
    let log = dir.join("ctl.log");
    // seq 100 unanswered, 200 answered 3 ms late (deadline 0.8 ms), 300 with a wrong seq, 400 NaN.
    let _ctl = controller(
        &robot,
        &["--skip", "100", "--delay", "200:3000", "--wrong-seq", "300", "--nan", "400", "--log", log.to_str().unwrap()],
    );
    let out = sim(&robot, &["--mode", "realtime", "--duration", "1.0", "--drop-state", "500", "--nan-state", "600"])
        .wait(Duration::from_secs(60));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let s = json_of(&out);
    let n = |k: &str| s[k].as_u64().unwrap();
    assert_eq!(n("cycles") + n("plant_overruns"), 1000, "every period is published or lost to a host stall: {s}");
    assert_eq!(n("answered") + n("misses"), n("cycles"), "every cycle is answered or missed: {s}");
    // A host stall can swallow any period (a plant overrun): then the fault injected there never
    // happened, and only the accounting above is owed for it.
    let lost = n("plant_overruns") > 0;
    assert!(
        n("misses") + n("plant_overruns") >= 5,
        "skip, late, wrong seq, NaN and the dropped state each miss (or their period was lost): {s}"
    );
    assert!(n("misses_late_state") <= n("misses"), "the plant's own late states are some of the misses: {s}");
    assert!(n("late") >= 1 || lost, "the delayed answer is counted late: {s}");
    assert!(n("invalid") >= 1 || lost, "{s}");
    assert!(n("dropped_states") == 1 || (n("dropped_states") == 0 && lost), "state 500 dropped: {s}");
    assert_eq!(s["rtt_us"]["count"].as_u64().unwrap(), n("answered"));
    assert!(s["wake_lateness_us"]["count"].as_u64().unwrap() >= n("cycles"));
    std::thread::sleep(Duration::from_millis(1700));
    let text = std::fs::read_to_string(&log).unwrap();
    // The answer with a wrong seq is out of order — when state 300 was published at all: a host
    // stall can swallow that period (a plant overrun), and then no answer was given to it.
    let got = |seq: u64| text.lines().any(|l| l.split(' ').next() == Some(&seq.to_string()));
    if got(300) {
        assert!(n("out_of_order") >= 1, "state 300 reached the controller: {s}");
    } else {
        assert!(n("plant_overruns") >= 1, "state 300 was lost, so a period was: {s}");
    }
    if got(600) {
        assert!(
            text.lines().any(|l| l.starts_with("600 ") && l.ends_with("NaN")),
            "injected NaN reached the controller"
        );
    } else {
        assert!(n("plant_overruns") >= 1, "state 600 was lost, so a period was: {s}");
    }
    assert!(!text.lines().any(|l| l.starts_with("500 ")), "the dropped state was not sent");
}

#[test]
fn a_second_controller_and_a_second_plant_are_refused() {
    let _serial = serial();
    let robot = unique_robot("excl");
    let first = controller(&robot, &["--idle-exit", "20"]);
    std::thread::sleep(Duration::from_millis(500));
    let mut c = Command::new(bin("rmc-test-controller"));
    c.args(["--robot", &robot, "--claim-timeout", "0.3"]);
    let second = Guard::spawn(&mut c).wait(Duration::from_secs(20));
    assert_eq!(second.status.code(), Some(3), "{}", String::from_utf8_lossy(&second.stderr));
    assert!(String::from_utf8_lossy(&second.stderr).contains("only one may"));
    // Two plants for one robot: the second is refused too.
    let plant = sim(&robot, &["--mode", "realtime", "--duration", "30"]);
    std::thread::sleep(Duration::from_millis(500));
    let other = sim(&robot, &["--mode", "realtime", "--duration", "1"]).wait(Duration::from_secs(20));
    assert_eq!(other.status.code(), Some(3), "{}", String::from_utf8_lossy(&other.stderr));
    assert!(String::from_utf8_lossy(&other.stderr).contains("another plant"));
    drop(plant);
    drop(first);
}

#[test]
fn survives_the_controller_dying_and_coming_back() {
    let _serial = serial();
    let robot = unique_robot("restart");
    let first = controller(&robot, &[]);
    let plant = sim(&robot, &["--mode", "realtime", "--duration", "3.0"]);
    std::thread::sleep(Duration::from_millis(1200));
    drop(first); // kill -9
    std::thread::sleep(Duration::from_millis(600));
    let _second = controller(&robot, &[]);
    let out = plant.wait(Duration::from_secs(60));
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let s = json_of(&out);
    let n = |k: &str| s[k].as_u64().unwrap();
    assert_eq!(n("cycles") + n("plant_overruns"), 3000);
    assert_eq!(n("answered") + n("misses"), n("cycles"));
    assert!(n("misses") >= 300, "the gap is counted as misses: {s}");
    assert!(n("answered") >= 1500, "the new controller took over: {s}");
}

#[test]
fn sigterm_stops_cleanly_with_a_summary() {
    let _serial = serial();
    let robot = unique_robot("term");
    let _ctl = controller(&robot, &[]);
    let plant = sim(&robot, &["--mode", "realtime", "--duration", "60"]);
    std::thread::sleep(Duration::from_millis(1500));
    plant.signal(15);
    let out = plant.wait(Duration::from_secs(20));
    assert!(out.status.success());
    let s = json_of(&out);
    assert!(s["cycles"].as_u64().unwrap() > 100);
    assert!(s["plant_time_s"].as_f64().unwrap() < 59.0);
}

#[test]
fn a_bad_scenario_fails_with_file_line_and_key() {
    let _serial = serial();
    let dir = tmpdir("bad");
    let path = dir.join("bad.toml");
    std::fs::write(&path, "[robot]\nbuiltin = \"kelly-2link\"\n[plant]\nperiod_s = \"fast\"\n").unwrap();
    let out = Command::new(bin("rmc-sim")).args(["--config", path.to_str().unwrap()]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("bad.toml:4:") && e.contains("plant.period_s"), "{e}");
    std::fs::write(&path, "[robot]\nbuiltin = \"kelly-2link\"\n[plant]\ninitial_q = [0.1]\ninitial_qd = [1, 2, 3]\n")
        .unwrap();
    let out = Command::new(bin("rmc-sim")).args(["--config", path.to_str().unwrap()]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("bad.toml:5:1: plant.initial_qd: 2 values"), "{e}");
    let out = Command::new(bin("rmc-sim")).args(["--duration", "-1"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = Command::new(bin("rmc-sim")).args(["--print-default-config"]).output().unwrap();
    assert!(String::from_utf8_lossy(&out.stdout).contains("[plant.uncertainty]"));
}
