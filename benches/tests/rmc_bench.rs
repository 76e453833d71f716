//! `rmc-bench --quick` end to end: every floor and rmc figure, the ratios and the files.
use serde_json::Value;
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
    let s: Value = serde_json::from_str(&std::fs::read_to_string(out.join("bench-summary.json")).unwrap()).unwrap();
    for k in ["cpu_model", "kernel", "cores", "sched_fifo_granted"] {
        assert!(!s["machine"][k].is_null(), "machine.{k}");
    }
    let r = &s["1000hz"];
    for w in ["spin", "block", "hybrid"] {
        let floor = &r["floor"][format!("blocking_plant_{w}")];
        assert!(floor["rtt_us"]["p50"].as_f64().unwrap() > 0.0, "{floor}");
        assert!(floor["sent"].as_u64().unwrap() >= 500, "1 s at 1 kHz, less the periods lost to host stalls: {floor}");
        let rmc = &r["rmc_event"][w];
        assert!(rmc["rtt_us"]["p99"].as_f64().unwrap() > 0.0, "{rmc}");
        assert!(rmc["plant_cycles"].as_u64().unwrap() >= 500, "{rmc}");
        // The ratio is rmc over the floor of the same run, not a constant.
        let q = rmc["ratio_to_floor"]["p50"].as_f64().unwrap();
        let want = rmc["rtt_us"]["p50"].as_f64().unwrap() / floor["rtt_us"]["p50"].as_f64().unwrap();
        assert!((q - want).abs() < 1e-9 * want, "{q} vs {want}");
        // And against the physical floor (both processes spin) of the same run.
        let qp = rmc["ratio_to_physical_floor"]["p50"].as_f64().unwrap();
        let wantp = rmc["rtt_us"]["p50"].as_f64().unwrap() / r["floor"]["physical"]["rtt_us"]["p50"].as_f64().unwrap();
        assert!((qp - wantp).abs() < 1e-9 * wantp, "{qp} vs {wantp}");
        assert!(out.join(format!("floor-iox-{w}-1000hz.hgrm")).exists());
    }
    // The physical floor (both processes spin) is measured, with its histogram.
    let phys = s["physical_floor"]["rtt_us"]["p50"].as_f64().unwrap();
    assert!(phys > 0.0 && out.join("floor-physical-1000hz.hgrm").exists(), "{}", s["physical_floor"]);
    assert!(r["floor"]["unix_socket"]["rtt_us"]["p50"].as_f64().unwrap() > 0.0);
    // cyclictest: measured when installed, said to be skipped otherwise.
    let ct = &r["floor"]["cyclictest"];
    assert!(ct["latency_us"]["p99"].as_f64().is_some() || ct.as_str().is_some_and(|t| t.contains("skipped")), "{ct}");
    assert!(r["rmc_periodic"]["hybrid"]["wake_lateness_us"]["p99"].as_f64().is_some());
    for m in ["kelly-2link", "panda"] {
        assert!(s["lockstep"]["rmc"][m]["cycles_per_s"].as_f64().unwrap() > 1000.0);
    }
    assert!(s["lockstep"]["floor_round_trips_per_s"].as_f64().unwrap() > 1000.0);
    assert!(!s["targets"].as_array().unwrap().is_empty());
    let png = std::fs::read(out.join("latency.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    for t in ["Q0 the physical floor", "Q1 round trip", "/ blocking-plant floor", "/ physical floor", "Targets"] {
        assert!(stdout.contains(t), "{t}: {stdout}");
    }
    let _ = std::fs::remove_dir_all(&out);
}
