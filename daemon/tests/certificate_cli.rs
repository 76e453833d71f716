//! `rmcd bound` and the Monte Carlo campaign: the certified example stays in its envelope.
use rmc_config::{LawName, Scenario};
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

#[test]
fn monte_carlo_campaign_never_leaves_the_certified_envelope() {
    let s = Scenario::load(&example("slotine-li.toml")).unwrap();
    let certs = rmcd::setup::certificates(&s, rmcd::setup::CertOptions::default()).unwrap();
    let (name, env) = rmcd::campaign::envelope(&certs).expect("the example is certified");
    assert_eq!(name, "paper");
    // Small N in the test; `rmcd campaign --plants 200` for the full campaign.
    let o = rmcd::campaign::CampaignOptions {
        plants: 4,
        duration_s: 1.0,
        settle_s: 0.5,
        envelope: Some(&env),
        equal_torque: false,
        progress: false,
    };
    let res = rmcd::campaign::run(&s, &[LawName::Paper, LawName::PdGravity], &o).unwrap();
    let r = &res[0];
    assert_eq!(r.runs.len(), 4 + 2 + 2 * 3, "4 draws + lower, upper + each of 2 bodies and the payload high/low");
    assert!(r.checked && !res[1].checked, "only the certified law is held to the envelope");
    assert_eq!(r.violations(), 0, "worst ratio {}", r.worst_ratio());
    assert!(r.worst_ratio() > 0.0 && r.worst_ratio() < 1.0);
    assert!(r.worst_settled() < env.ultimate());
    assert!(r.mean_rms_error() > 0.0 && r.peak_torque() > 0.0);
    // Chatter and saturation are measured for every run (slotine-li's k_a = 300 amplifies the
    // sensor noise into a jittery torque at 10 kHz: counted, whatever it is).
    assert_eq!(r.runs.iter().filter(|x| x.effort.cycles > 0).count(), r.runs.len());
    assert_eq!((res[1].violations(), res[1].worst_ratio()), (0, 0.0), "a baseline is not checked");
    // An envelope far too tight is violated: the check can fail.
    let mut tight = env;
    if let rmc_control::certificate::Envelope::Paper { v_f, v0, .. } = &mut tight {
        *v_f *= 1e-8;
        *v0 *= 1e-8;
    }
    let o = rmcd::campaign::CampaignOptions { plants: 1, envelope: Some(&tight), ..o };
    assert!(rmcd::campaign::run(&s, &[LawName::Paper], &o).unwrap()[0].violations() > 0);
}

#[test]
fn the_default_scenario_runs_smooth_and_inside_its_envelope() {
    let s = Scenario::default_scenario();
    let certs = rmcd::setup::certificates(&s, rmcd::setup::CertOptions::default()).unwrap();
    let (_, env) = rmcd::campaign::envelope(&certs).expect("the default scenario is certified");
    let o = rmcd::campaign::CampaignOptions {
        plants: 1,
        duration_s: 3.0,
        settle_s: 1.0,
        envelope: Some(&env),
        equal_torque: false,
        progress: false,
    };
    let r = &rmcd::campaign::run(&s, &[LawName::Paper], &o).unwrap()[0];
    assert_eq!(r.violations(), 0);
    assert_eq!((r.chattering_runs(), r.saturating_runs()), (0, 0), "worst flip rate {}", r.worst_flip_rate());
}

#[test]
fn equal_torque_scales_a_baseline_to_the_paper_laws_peak() {
    let s = Scenario::load(&example("slotine-li.toml")).unwrap();
    let (d, settle) = (0.5, 0.25);
    let f = rmcd::campaign::equal_torque_scale(&s, LawName::PdGravity, d, settle).unwrap();
    assert!(f > 1e-3 && f < 1e3, "{f}");
    let g = rmcd::setup::gains(&s);
    let peak = |law, g| {
        let mut c = s.clone();
        c.file.plant.draw.mode = rmc_config::DrawMode::Nominal;
        let mut p = rmc_plant_sim::Plant::from_scenario(&c, s.plant().seed).unwrap();
        rmcd::campaign::run_one(&s, &mut p, law, g, None, d, settle).unwrap().peak_torque
    };
    let want = peak(LawName::Paper, g);
    let got = peak(LawName::PdGravity, rmcd::campaign::scaled(LawName::PdGravity, g, f));
    assert!((got - want).abs() <= 0.05 * want, "pd-gravity ×{f}: peak {got} N·m vs the paper law's {want} N·m");
}

#[test]
fn campaign_cli_prints_a_table_per_law() {
    let out = Command::new(env!("CARGO_BIN_EXE_rmcd"))
        .args(["campaign", "--plants", "1", "--duration", "0.3", "--laws", "paper,pd-gravity,adaptive", "--config"])
        .arg(example("slotine-li.toml"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let s = String::from_utf8_lossy(&out.stdout);
    for l in ["paper", "pd-gravity", "adaptive", "RMS ‖e‖ (rad)", "violations", "chatter", "saturate"] {
        assert!(s.contains(l), "{s}");
    }
    let out = Command::new(env!("CARGO_BIN_EXE_rmcd")).args(["campaign", "--laws", "magic"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("unknown law 'magic'"));
}
