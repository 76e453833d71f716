//! The Panda and UR5 URDFs (and the built-ins generated from them) against Pinocchio's values
//! in `fixtures/*_pinocchio.json` (made by `fixtures/make_fixtures.py`), to 1e-9, with the
//! armature Pinocchio was given (`model.armature`): the URDFs load with it as `--armature`.
mod common;
use common::*;
use rmc_dynamics::*;
use serde_json::Value;
use std::path::Path;

fn vec_of(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

fn mat_of(v: &Value) -> JointMatrix {
    let mut m = JointMatrix::zeros();
    for (i, row) in v.as_array().unwrap().iter().enumerate() {
        for (j, x) in vec_of(row).into_iter().enumerate() {
            m[(i, j)] = x;
        }
    }
    m
}

fn doc(fixture: &str) -> Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(fixture);
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The armature Pinocchio was given.
fn armature(fixture: &str) -> Vec<f64> {
    vec_of(&doc(fixture)["armature"])
}

/// The largest relative error of any compared quantity.
fn check(model: &Model, fixture: &str) -> f64 {
    let doc = doc(fixture);
    assert_eq!(model.armature().as_slice()[..model.dof()], vec_of(&doc["armature"])[..], "armature of {fixture}");
    assert!(model.armature().iter().any(|a| *a > 0.0), "{fixture}: the fixtures carry armature");
    let names: Vec<String> =
        doc["joints"].as_array().unwrap().iter().map(|v| v.as_str().unwrap().to_string()).collect();
    assert_eq!(model.joint_names(), names);
    let n = model.dof();
    let mut ws = Workspace::new();
    let states = doc["states"].as_array().unwrap();
    assert!(states.len() >= 8);
    let mut worst: f64 = 0.0;
    let mut rel = |d: f64, scale: f64| worst = worst.max(d / scale.max(1.0));
    for s in states {
        let q = joint_vector(&vec_of(&s["q"]));
        let qd = joint_vector(&vec_of(&s["qd"]));
        let qdd = joint_vector(&vec_of(&s["qdd"]));
        let tol = 1e-9;
        let tau = rnea(model, &mut ws, &q, &qd, &qdd);
        let tau_ref = joint_vector(&vec_of(&s["tau"]));
        assert!(vec_diff(&tau, &tau_ref, n) < tol, "rnea {fixture}");
        rel(vec_diff(&tau, &tau_ref, n), tau_ref.abs().max());
        let m = mass_matrix(model, &mut ws, &q);
        assert!(mat_diff(&m, &mat_of(&s["M"]), n) < tol, "crba {fixture}");
        rel(mat_diff(&m, &mat_of(&s["M"]), n), mat_of(&s["M"]).abs().max());
        let mut mp = JointMatrix::zeros();
        crba_portable(model, &mut ws, &q, &mut mp);
        assert!(mat_diff(&mp, &mat_of(&s["M"]), n) < tol, "crba_portable {fixture}");
        let mut c = JointMatrix::zeros();
        coriolis_matrix(model, &mut ws, &q, &qd, &mut c);
        assert!(mat_diff(&c, &mat_of(&s["C"]), n) < tol, "coriolis {fixture}");
        let g = gravity(model, &mut ws, &q);
        assert!(vec_diff(&g, &joint_vector(&vec_of(&s["G"])), n) < tol, "gravity {fixture}");
        let tau_in = joint_vector(&vec_of(&s["tau_in"]));
        let qdd_ref = joint_vector(&vec_of(&s["qdd_fd"]));
        // Forward dynamics amplifies by cond(M): compare relative to the magnitude.
        let scale = 1.0 + qdd_ref.norm();
        assert!(vec_diff(&forward_dynamics_aba(model, &mut ws, &q, &qd, &tau_in), &qdd_ref, n) < tol * scale);
        assert!(vec_diff(&forward_dynamics_cholesky(model, &mut ws, &q, &qd, &tau_in), &qdd_ref, n) < tol * scale);
        rel(vec_diff(&forward_dynamics_aba(model, &mut ws, &q, &qd, &tau_in), &qdd_ref, n), qdd_ref.abs().max());
        // Pinocchio's kinetic energy counts the rotors (½ Σ a q̇²), as rmc's does.
        let t_ref = s["kinetic"].as_f64().unwrap();
        assert!((kinetic_energy(model, &mut ws, &q, &qd) - t_ref).abs() < tol);
        rel((kinetic_energy(model, &mut ws, &q, &qd) - t_ref).abs(), t_ref);
        assert!((potential_energy(model, &mut ws, &q) - s["potential"].as_f64().unwrap()).abs() < tol);
    }
    eprintln!("{fixture}: max relative error against Pinocchio {worst:.2e}");
    worst
}

fn fixture_urdf(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name)
}

#[test]
fn panda_urdf_matches_pinocchio() {
    let opts = UrdfOptions {
        lock: vec![("panda_finger_joint1".into(), 0.0), ("panda_finger_joint2".into(), 0.0)],
        armature: Some(armature("panda_pinocchio.json")),
        ..Default::default()
    };
    let model = urdf::load_file(&fixture_urdf("panda.urdf"), &opts).unwrap();
    assert_eq!(model.dof(), 7);
    assert_eq!(model.tip_link(), "panda_link7");
    check(&model, "panda_pinocchio.json");
}

#[test]
fn panda_builtin_matches_pinocchio() {
    let model = builtin("panda").unwrap();
    assert_eq!(model.tip_link(), "panda_hand_tcp");
    check(&model, "panda_pinocchio.json");
}

#[test]
fn ur5_urdf_and_builtin_match_pinocchio() {
    let a = armature("ur5_pinocchio.json");
    let opts = UrdfOptions { armature: Some(a.clone()), ..Default::default() };
    let model = urdf::load_file(&fixture_urdf("ur5_robot.urdf"), &opts).unwrap();
    assert_eq!(model.tip_link(), "wrist_3_link");
    check(&model, "ur5_pinocchio.json");
    // The built-in ur5 has no armature of its own (example-robot-data gives none).
    let model = builtin("ur5").unwrap();
    assert!(model.armature().iter().all(|x| *x == 0.0));
    assert_eq!(model.tip_link(), "tool0");
    check(&model.with_armature(&a).unwrap(), "ur5_pinocchio.json");
}

#[test]
fn urdf_dynamics_element_gives_damping_and_frictionloss() {
    let full = std::fs::read_to_string(fixture_urdf("ur5_robot.urdf")).unwrap();
    let at = full.find("name=\"elbow_joint\"").unwrap();
    let (head, tail) = full.split_at(at);
    let text =
        format!("{head}{}", tail.replacen("damping=\"0.0\" friction=\"0.0\"", "damping=\"2.5\" friction=\"0.7\"", 1));
    let model = urdf::from_str(&text, &UrdfOptions::default()).unwrap();
    let d = model.joints()[2].dynamics;
    assert_eq!((d.armature, d.damping, d.frictionloss), (0.0, 2.5, 0.7));
    assert_eq!(model.damping(), [0.0, 0.0, 2.5, 0.0, 0.0, 0.0]);
    let e = urdf::from_str(&text, &UrdfOptions { armature: Some(vec![0.1; 3]), ..Default::default() }).unwrap_err();
    assert!(e.to_string().contains("armature") && e.to_string().contains("6 values"), "{e}");
}

#[test]
fn toml_export_round_trips() {
    for name in BUILTIN_NAMES {
        let m = builtin(name).unwrap();
        let back = toml_model::from_str(&toml_model::to_toml(&m), "roundtrip").unwrap();
        assert_eq!(back.joint_names(), m.joint_names());
        let (a, b) = (m.parameters(), back.parameters());
        assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-12), "{name}");
        let dynamics = |m: &Model| m.joints().iter().map(|j| j.dynamics).collect::<Vec<_>>();
        assert_eq!(dynamics(&back), dynamics(&m), "{name}: armature, damping, frictionloss");
        let mut ws = Workspace::new();
        let q = joint_vector(&[0.3, -0.2, 0.5, -1.0, 0.4, 0.9, -0.6][..m.dof()]);
        let (ma, mb) = (mass_matrix(&m, &mut ws, &q), mass_matrix(&back, &mut ws, &q));
        assert!(mat_diff(&ma, &mb, m.dof()) < 1e-12);
    }
}
