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
    // The suggestion either meets [controller.design] e_bound or says what limits it.
    let sg = &v["suggestion"];
    assert_eq!(sg["k_a"].as_array().unwrap().len(), 2, "{sg}");
    if sg["feasible"] == true {
        assert!(sg["e_bound"].as_f64().unwrap() <= 0.1 + 1e-9 || sg["meets_target"] == false, "{sg}");
    } else {
        assert!(!sg["limited_by"].as_array().unwrap().is_empty(), "{sg}");
    }
    // Text output carries units and the verdict.
    let out = Command::new(env!("CARGO_BIN_EXE_rmcd"))
        .args(["bound", "--config"])
        .arg(example("kelly.toml"))
        .output()
        .unwrap();
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(
        s.contains("ρ14") && s.contains("N·m") && s.contains("verdict: INFEASIBLE") && s.contains("raise k_a"),
        "{s}"
    );
    // A bad file is a clear error.
    let out = Command::new(env!("CARGO_BIN_EXE_rmcd")).args(["bound", "--config", "/no/such.toml"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("/no/such.toml"));
}
