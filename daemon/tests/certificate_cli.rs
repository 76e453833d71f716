//! `rmcd bound`: the certificate of the examples, as JSON and as text (the Monte Carlo campaign
//! that checks it is the harness's: harness/tests/campaign.rs).
use serde_json::Value;
use std::path::Path;
use std::process::Command;

fn example(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples").join(name)
}

#[test]
fn bound_json_has_the_documented_keys_and_certifies_the_example() {
    let out = Command::new(env!("CARGO_BIN_EXE_rmcd"))
        .args(["bound", "--json", "--config"])
        .arg(example("slotine-li.toml"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(!String::from_utf8_lossy(&out.stderr).contains("designing gains"), "no progress lines with --json");
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    for k in ["rho", "c", "d", "gamma"] {
        assert_eq!(v[k].as_array().unwrap().len(), 4, "{k}");
    }
    for k in ["epsilon", "e_bound", "es_bound"] {
        assert!(v[k].as_f64().unwrap() > 0.0, "{k}");
    }
    assert_eq!(v["feasible"], true);
    assert_eq!(v["guaranteed"], true);
    assert!(v["warnings"].is_array());
    // The best certificate is named and the set carries both: Theorem 1 and the sampled-data tube.
    assert_eq!(v["best"], "paper");
    let names: Vec<&str> = v["certificates"].as_array().unwrap().iter().map(|c| c["name"].as_str().unwrap()).collect();
    assert_eq!(names, ["paper", "sampled-tube"]);
    for c in v["certificates"].as_array().unwrap() {
        assert!(c["feasible"].is_boolean() && c["notes"].is_array(), "{c}");
    }
    // The tube's constants carry the cross block X next to A1, and the own stiffness's signed
    // range inside [−L_ii, L_ii]: X_ii = A1_ii − L_ii + max(|b_i − lo_i|, |b_i − hi_i|) ≤ A1_ii + b_i.
    let tube = &v["certificates"][1]["constants"];
    let (a1, x, b) = (&tube["A1"], &tube["X"], &tube["weights"]["b"]);
    let diag = tube["quantities"]["l_id_diag"].as_array().unwrap();
    assert_eq!(diag.len(), 2, "{tube}");
    for (i, r) in diag.iter().enumerate() {
        let (lo, hi) = (r[0].as_f64().unwrap(), r[1].as_f64().unwrap());
        assert!(lo <= hi, "{r}");
        let (xi, ai, bi) = (x[i][i].as_f64().unwrap(), a1[i][i].as_f64().unwrap(), b[i].as_f64().unwrap());
        assert!(xi <= ai + bi * (1.0 + 1e-12) && xi > 0.0, "X_ii = {xi}, A1_ii + b_i = {}", ai + bi);
        assert_eq!(x[i][1 - i], a1[i][1 - i], "off the diagonal X is A1");
    }
    // The suggestion either meets [controller.design] e_bound or says what limits it.
    let sg = &v["suggestion"];
    assert_eq!(sg["k_a"].as_array().unwrap().len(), 2, "{sg}");
    if sg["feasible"] == true {
        assert!(sg["e_bound"].as_f64().unwrap() <= 0.1 + 1e-9 || sg["meets_target"] == false, "{sg}");
    } else {
        assert!(!sg["limited_by"].as_array().unwrap().is_empty(), "{sg}");
    }
    // Text output carries units and the verdict.
    // (--no-cache: the JSON run above kept its quantities, and a read shows no enclosing.)
    let out = Command::new(env!("CARGO_BIN_EXE_rmcd"))
        .args(["bound", "--no-cache", "--config"])
        .arg(example("kelly.toml"))
        .output()
        .unwrap();
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(
        s.contains("ρ14") && s.contains("N·m") && s.contains("verdict: INFEASIBLE") && s.contains("raise k_a"),
        "{s}"
    );
    // A long run shows progress on stderr — the enclosures and the design's sweeps, with the
    // best certificate so far — and only in text mode (the JSON run above prints none).
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(
        e.contains("enclosing the tube") && e.contains("designing gains on the") && e.contains("refinement sweep 1"),
        "{e}"
    );
    assert!(
        e.contains("no decrease (γ − η =") || e.contains("Q̃ not positive definite") || e.contains("best ‖e‖ ≤"),
        "{e}"
    );
    // A bad file is a clear error.
    let out = Command::new(env!("CARGO_BIN_EXE_rmcd")).args(["bound", "--config", "/no/such.toml"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/no/such.toml"));
}

/// The torque's worst age grows by the arm's actuation delay: `h = (m + 1)P + D + δ_a`
/// (DERIVATION.md (4.1)).
#[test]
fn the_hold_includes_the_actuation_delay() {
    let mut s = rmc_config::Scenario::default_scenario();
    let (p, d) = (s.plant().period_s, s.deadline_s);
    assert_eq!(rmcd::setup::hold_s(&s).unwrap(), p + d);
    s.file.plant.actuation_delay_s = 0.25 * p;
    assert_eq!(rmcd::setup::hold_s(&s).unwrap(), p + d + 0.25 * p);
    s.file.controller.design.misses = 1;
    assert_eq!(rmcd::setup::hold_s(&s).unwrap(), 2.0 * p + d + 0.25 * p);
}

/// The model quantities are kept between runs (rmcd::cache): a second `rmcd bound` reads them,
/// says so, and certifies exactly what the first computed; a damaged entry is computed again.
#[test]
fn a_second_bound_reads_the_quantities_from_the_cache() {
    let dir = std::env::temp_dir().join(format!("rmc-cache-cli-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let run = |extra: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_rmcd"))
            .env("RMC_CACHE_DIR", &dir)
            .env_remove("RMC_CACHE")
            .args(["bound", "--config"])
            .arg(example("kelly.toml"))
            .args(extra)
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        out
    };
    let tube = |out: &std::process::Output| {
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        let mut t = v["certificates"][1]["constants"].clone();
        // What the cache adds to the method, and the refinement's wall time, aside.
        let q = &mut t["quantities"];
        let m = q["method"].as_str().unwrap().split("; read from the cache").next().unwrap().to_string();
        q["method"] = Value::String(m);
        q["refined"] = Value::Null;
        (t, v["suggestion"].clone())
    };
    let first = run(&["--json"]);
    let files: Vec<_> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    assert!(
        files.iter().any(|f| f.starts_with("tube-")) && files.iter().any(|f| f.starts_with("theorem1-")),
        "{files:?}"
    );
    let text = run(&[]);
    let e = String::from_utf8_lossy(&text.stderr);
    assert!(e.contains("from the cache, not recomputed") && !e.contains("enclosing the tube"), "{e}");
    assert!(String::from_utf8_lossy(&text.stdout).contains("read from the cache"));
    let second = run(&["--json"]);
    assert_eq!(tube(&first), tube(&second), "the same certificate and design from the kept quantities");
    // Damage every tube entry: they are computed again, and kept again, whole.
    for f in std::fs::read_dir(&dir).unwrap() {
        let p = f.unwrap().path();
        if p.file_name().unwrap().to_string_lossy().starts_with("tube-") {
            std::fs::write(&p, "rmc tube quantities\nkey x\n").unwrap();
        }
    }
    let again = run(&[]);
    assert!(String::from_utf8_lossy(&again.stderr).contains("enclosing the tube"));
    let read = run(&[]);
    let e = String::from_utf8_lossy(&read.stderr);
    assert!(e.contains("from the cache, not recomputed") && !e.contains("enclosing the tube"), "{e}");
    // --no-cache neither reads nor writes.
    let _ = std::fs::remove_dir_all(&dir);
    let off = run(&["--no-cache"]);
    assert!(String::from_utf8_lossy(&off.stderr).contains("enclosing the tube"));
    assert!(!dir.exists(), "nothing written");
}
