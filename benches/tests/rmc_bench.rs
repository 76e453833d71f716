//! `rmc-bench --quick` end to end: every floor and rmc figure, the ratios and the files.
use rmc_benches::summary::{self, BenchSummary, Cyclictest};
use std::process::Command;

#[test]
fn quick_bench_measures_rmc_against_its_floors() {
    let out = std::env::temp_dir().join(format!("rmc-bench-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let run = Command::new(env!("CARGO_BIN_EXE_rmc-bench"))
        .args(["--quick", "--duration", "1", "--no-scaling", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&run.stdout);
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{stdout}\n{stderr}");
    // Progress with the planned total up front.
    assert!(stderr.contains("about") && stderr.contains("[ 1/"), "{stderr}");
    let text = std::fs::read_to_string(out.join(summary::FILE)).unwrap();
    let s: BenchSummary = serde_json::from_str(&text).unwrap();
    assert!(!s.machine.cpu_model.is_empty() && !s.machine.kernel.is_empty() && s.machine.cores > 0);
    let r = s.at_1khz.as_ref().expect("the 1 kHz figures");
    for w in ["spin", "block", "hybrid"] {
        let floor = r.floor.blocking_plant(w);
        assert!(floor.rtt_us.p50.unwrap() > 0.0, "{floor:?}");
        assert!(floor.sent >= 500, "1 s at 1 kHz, less the periods lost to host stalls: {floor:?}");
        let rmc = &r.rmc_event[w];
        assert!(rmc.rtt_us.p99.unwrap() > 0.0, "{rmc:?}");
        assert!(rmc.plant_cycles >= 500, "{rmc:?}");
        // The ratio is rmc over the floor of the same run, not a constant.
        let q = rmc.ratio_to_floor.as_ref().unwrap().p50.unwrap();
        let want = rmc.rtt_us.p50.unwrap() / floor.rtt_us.p50.unwrap();
        assert!((q - want).abs() < 1e-9 * want, "{q} vs {want}");
        // And against the physical floor (both processes spin) of the same run.
        let qp = rmc.ratio_to_physical_floor.as_ref().unwrap().p50.unwrap();
        let wantp = rmc.rtt_us.p50.unwrap() / r.floor.physical.rtt_us.p50.unwrap();
        assert!((qp - wantp).abs() < 1e-9 * wantp, "{qp} vs {wantp}");
        assert!(out.join(format!("floor-iox-{w}-1000hz.hgrm")).exists());
    }
    // The physical floor (both processes spin) is measured, with its histogram.
    let phys = s.physical_floor.as_ref().expect("the physical floor");
    assert!(phys.rtt_us.p50.unwrap() > 0.0 && out.join("floor-physical-1000hz.hgrm").exists(), "{phys:?}");
    assert!(r.floor.unix_socket.rtt_us.p50.unwrap() > 0.0);
    // cyclictest: measured when installed, said to be skipped otherwise.
    match &r.floor.cyclictest {
        Cyclictest::Measured { latency_us, .. } => assert!(latency_us.p99.is_some()),
        Cyclictest::Skipped(why) => assert!(why.contains("skipped"), "{why}"),
    }
    assert!(r.rmc_periodic["hybrid"].wake_lateness_us.p99.is_some());
    // Every run's misses, split into the plant's own late states and the controller's share.
    assert!(!r.misses.runs.is_empty());
    for (name, m) in &r.misses.runs {
        assert!(m.states >= 500 && m.plant_late_states <= m.misses, "{name}: {m:?}");
        let ours = 100.0 * (m.misses - m.plant_late_states) as f64 / m.states as f64;
        assert!((m.controller_percent.unwrap() - ours).abs() < 1e-9, "{name}: {m:?}");
    }
    for m in ["kelly-2link", "panda"] {
        assert!(s.lockstep.rmc[m].cycles_per_s > 1000.0);
    }
    assert!(s.lockstep.floor_round_trips_per_s > 1000.0);
    assert!(!s.targets.is_empty());
    // The file keeps its keys.
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for k in ["machine", "1000hz", "physical_floor", "lockstep", "stalls", "targets", "rt_budget", "wall_s"] {
        assert!(!v[k].is_null(), "{k}");
    }
    let png = std::fs::read(out.join("latency.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    for t in [
        "Q0 the physical floor",
        "Q1 round trip",
        "/ blocking-plant floor",
        "/ physical floor",
        "plant sent late",
        "Targets",
    ] {
        assert!(stdout.contains(t), "{t}: {stdout}");
    }
    let _ = std::fs::remove_dir_all(&out);
}
