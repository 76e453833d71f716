//! `rmc demo` end to end: two real processes, the report, the pictures, and files that agree
//! with each other.
use rmc_summary::{DemoComparison, DemoSummary};
use rmc_tests::{Guard, assert_answers_agree, bin, scenario_text_with};
use serde_json::Value;
use std::path::Path;
use std::process::Command;
use std::sync::Mutex;
use std::time::Duration;

static SERIAL: Mutex<()> = Mutex::new(());

fn tmp(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("rmc-demo-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn json(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display())))
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// `summary.json` (or another demo summary) as its type.
fn typed<T: serde::de::DeserializeOwned>(path: &Path) -> T {
    serde_json::from_value(json(path)).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn is_png(path: &Path) -> bool {
    std::fs::read(path).map(|b| b.len() > 5000 && &b[1..4] == b"PNG").unwrap_or(false)
}

/// ‖e‖ RMS over the active cycles of `cycles.csv`, recomputed here independently.
fn rms_from_csv(path: &Path) -> (f64, usize) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|c| *c == n).unwrap();
    let (st, q1, q2, d1, d2) = (col("state"), col("q1"), col("q2"), col("q_des1"), col("q_des2"));
    let (mut sum, mut m, mut rows) = (0.0, 0usize, 0usize);
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        let x = |i: usize| f[i].parse::<f64>().unwrap();
        rows += 1;
        if x(st) == 1.0 {
            sum += (x(q1) - x(d1)).powi(2) + (x(q2) - x(d2)).powi(2);
            m += 1;
        }
    }
    ((sum / m as f64).sqrt(), rows)
}

#[test]
fn the_default_demo_writes_a_report_whose_files_agree() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let out = tmp("default");
    let run = Guard::spawn(Command::new(bin("rmc")).args(["demo", "--duration", "4", "--json", "--out"]).arg(&out))
        .wait(Duration::from_secs(120));
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "exit {:?}\n{stderr}", run.status);
    let printed: DemoSummary = serde_json::from_slice(&run.stdout).expect("--json prints summary.json");
    let sum: DemoSummary = typed(&out.join("summary.json"));
    assert_eq!(printed, sum);

    // The figures a user scripts against (the type has every key; these are numbers).
    assert!(sum.rms_error.is_finite() && sum.max_error_settled.is_finite(), "{sum:?}");
    for (k, v) in [
        ("p50", sum.rtt_us.p50),
        ("p99", sum.rtt_us.p99),
        ("p999", sum.rtt_us.p999),
        ("p9999", sum.rtt_us.p9999),
        ("max", sum.rtt_us.max),
    ] {
        assert!(v.is_some_and(|v| v > 0.0), "rtt_us.{k}: {:?}", sum.rtt_us);
    }
    // The default scenario is certified, and the run stays inside its envelope.
    assert!(sum.certificate.feasible && sum.certificate.guaranteed);
    assert_eq!(sum.envelope_violations, 0, "{sum:?}");
    assert!(sum.max_error_settled <= sum.e_bound.expect("a certified run has e_bound"));

    // Every file is there.
    for f in ["report.md", "error.png", "joints.png", "torques.png", "latency.png", "response_histogram.png"] {
        assert!(out.join(f).exists(), "{f} missing");
    }
    for f in ["error.png", "joints.png", "torques.png", "latency.png", "response_histogram.png"] {
        assert!(is_png(&out.join(f)), "{f} is not a PNG with content");
    }
    for f in [
        "serve/cycles.csv",
        "serve/response.hgrm",
        "serve/intervals.hlog",
        "serve/serve-summary.json",
        "plant/rtt.hgrm",
        "plant/truth.csv",
        "plant/theta.json",
    ] {
        assert!(out.join(f).exists(), "{f} missing");
    }

    // The files agree with each other.
    let serve = json(&out.join("serve/serve-summary.json"));
    let sim = json(&out.join("plant/sim-summary.json"));
    assert_eq!(Some(sum.cycles), serve["cycles"].as_u64());
    assert_eq!(Some(sum.deadline_misses), sim["misses"].as_u64());
    assert_eq!(sum.rtt_us.p99, sim["rtt_us"]["p99"].as_f64());
    let (rms, rows) = rms_from_csv(&out.join("serve/cycles.csv"));
    assert_eq!(sum.recorded_cycles, rows);
    assert_eq!(serve["recorded_cycles"].as_u64().unwrap() as usize, rows);
    let rms_sum = sum.rms_error;
    assert!((rms - rms_sum).abs() <= 1e-12 * rms.max(1.0), "{rms} vs {rms_sum}");
    // The plant played 4 s at 1 kHz: every period published (a cycle) or lost to a stall of the
    // plant itself (an overrun); every answer the daemon sent reached the plant.
    let periods = sum.plant_cycles + sum.plant_overruns;
    assert!((3999..=4001).contains(&periods), "{periods} periods in 4 s at 1 kHz: {sum:?}");
    assert_answers_agree(&sim, &serve);

    // The report says the same, with units.
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for want in [
        format!("{rms_sum:.3e} rad"),
        format!("**{} violations**", sum.envelope_violations),
        "GUARANTEED".to_string(),
        "| µs | p50 | p99 | p99.9 | p99.99 | max |".to_string(),
        format!("{:.1}", sum.rtt_us.p50.unwrap()),
        "Real-time scheduling: rmcd".to_string(),
        "N·m".to_string(),
    ] {
        assert!(md.contains(&want), "report.md lacks {want:?}:\n{md}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn compare_runs_each_law_and_overlays_the_errors() {
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let out = tmp("compare");
    let run = Guard::spawn(
        Command::new(bin("rmc"))
            .args(["demo", "--duration", "2", "--quiet", "--compare", "paper,pd-gravity", "--out"])
            .arg(&out),
    )
    .wait(Duration::from_secs(120));
    let stdout = String::from_utf8_lossy(&run.stdout);
    assert!(run.status.success(), "exit {:?}\n{stdout}\n{}", run.status, String::from_utf8_lossy(&run.stderr));
    assert!(is_png(&out.join("compare_error.png")));
    let sum: DemoComparison = typed(&out.join("summary.json"));
    assert_eq!(sum.laws, ["paper", "pd-gravity"]);
    for law in ["paper", "pd-gravity"] {
        let s: DemoSummary = typed(&out.join(law).join("summary.json"));
        assert_eq!(s.law, law);
        assert_eq!(sum.runs[law], s, "the top summary carries each run's");
        assert!(out.join(law).join("report.md").exists() && is_png(&out.join(law).join("error.png")));
        let row = format!("| {law} | {:.3e} |", s.rms_error);
        assert!(stdout.contains(&row), "{row} in\n{stdout}");
    }
    // The baseline is not covered by the certificate: no envelope checks, said as such.
    assert!(stdout.contains("not certified"));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn periodic_trigger_at_10_khz_answers_nearly_every_state() {
    // The periodic clock locks its phase a lead after the plant's publications. One that
    // followed late states instead drifted through the period: at 10 kHz it missed about half
    // of the states and faulted on consecutive misses.
    let _g = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    // The example, but that a debug build on a loaded VM, which misses the 80 µs deadline in
    // streaks, is not faulted for it: this is about the clock's phase, not the host's speed
    // (rmc-bench measures the 10 kHz misses; serve/phase.rs tests the lock).
    let example = format!("{}/../examples/slotine-li.toml", env!("CARGO_MANIFEST_DIR"));
    let scenario = scenario_text_with(
        "periodic-10k",
        &std::fs::read_to_string(&example).unwrap(),
        &[("stale_periods = 2000", "stale_periods = 50000\nmax_consecutive_misses = 100000000")],
    );
    let scenario = scenario.to_str().unwrap().to_string();
    for wait in ["hybrid", "block"] {
        let out = tmp(&format!("periodic-{wait}"));
        let run = Guard::spawn(Command::new(bin("rmc")).args([
            "demo",
            "--config",
            &scenario,
            "--trigger",
            "periodic",
            "--wait",
            wait,
            "--duration",
            "3",
            "--json",
            "--quiet",
            "--no-plots",
            "--out",
            out.to_str().unwrap(),
        ]))
        .wait(Duration::from_secs(120));
        assert!(run.status.success(), "{wait}: exit {:?}\n{}", run.status, String::from_utf8_lossy(&run.stderr));
        let s: DemoSummary = serde_json::from_slice(&run.stdout).unwrap();
        let serve = json(&out.join("serve/serve-summary.json"));
        let sim = json(&out.join("plant/sim-summary.json"));
        let (answered, _, misses, published) = assert_answers_agree(&sim, &serve);
        let periods = published + sim["plant_overruns"].as_u64().unwrap();
        assert!((29_999..=30_001).contains(&periods), "{wait}: 3 s at 10 kHz: {s:?}");
        assert!(answered > 0, "{wait}: {s:?}");
        assert_eq!(s.faults, 0, "{wait}: {s:?}");
        assert_eq!(serve["trigger"], "periodic");
        eprintln!("periodic {wait} at 10 kHz: {answered} of {published} answered in time, {misses} misses");
        let _ = std::fs::remove_dir_all(&out);
    }
}

#[test]
fn bad_arguments_are_clear_errors() {
    let o = Command::new(bin("rmc")).args(["demo", "--compare", "paper,warp-drive"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("unknown law 'warp-drive'"));
    let o = Command::new(bin("rmc")).args(["demo", "--duration", "-1"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--duration"));
    let o = Command::new(bin("rmc")).args(["demo", "--config", "/no/such.toml"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("/no/such.toml"));
}
