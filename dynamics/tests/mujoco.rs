//! The MJCF import against MuJoCo itself: `fixtures/*_mujoco.json`, made by
//! `fixtures/make_mujoco_fixtures.py` with the `mujoco` package from the Menagerie Panda and
//! UR5e (meshes stripped) and from `fixtures/mjcf_conventions.xml`. At every stored state:
//! `M` (with armature) equals `mj_fullM`, `C(q, q̇) q̇ + G(q)` equals `qfrc_bias`, `G` alone
//! `qfrc_bias` at `q̇ = 0`, to 1e-9 relative; the joint names and order, the armature, damping
//! and frictionloss, the ranges and keyframes are MuJoCo's; `−damping·q̇` is `qfrc_passive`;
//! the kinetic energy (rotors included) and the changes of potential energy are MuJoCo's.
mod common;
use common::*;
use rmc_dynamics::*;
use serde_json::Value;
use std::path::{Path, PathBuf};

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

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name)
}

/// The largest relative errors over the states: M, bias, G, energies.
fn check(model: &Model, json: &str) -> [f64; 4] {
    let doc: Value = serde_json::from_str(&std::fs::read_to_string(fixture(json)).unwrap()).unwrap();
    let names: Vec<String> =
        doc["joints"].as_array().unwrap().iter().map(|v| v.as_str().unwrap().to_string()).collect();
    assert_eq!(model.joint_names(), names, "{json}: joint names and order");
    let n = model.dof();
    for (i, j) in model.joints().iter().enumerate() {
        assert_eq!(j.dynamics.armature, doc["armature"][i].as_f64().unwrap(), "{json} armature {}", j.name);
        assert_eq!(j.dynamics.damping, doc["damping"][i].as_f64().unwrap(), "{json} damping {}", j.name);
        assert_eq!(j.dynamics.frictionloss, doc["frictionloss"][i].as_f64().unwrap(), "{json} frictionloss {}", j.name);
        match (&doc["range"][i], j.limits.position) {
            (Value::Null, None) => {}
            (r, Some((lo, hi))) if !r.is_null() => {
                let r = vec_of(r);
                assert!((lo - r[0]).abs() < 1e-12 && (hi - r[1]).abs() < 1e-12, "{json} range {}", j.name);
            }
            (r, p) => panic!("{json} range of {}: MuJoCo {r}, rmc {p:?}", j.name),
        }
    }
    // (A TOML built-in carries no keyframes.)
    for (name, q) in doc["keyframes"].as_object().unwrap().iter().filter(|_| !model.keyframes().is_empty()) {
        assert_eq!(model.keyframe(name).expect("keyframe"), vec_of(q).as_slice(), "{json} keyframe {name}");
    }
    let mut ws = Workspace::new();
    let mut worst = [0.0f64; 4];
    let states = doc["states"].as_array().unwrap();
    assert!(states.len() >= 8);
    // MuJoCo's potential energy also counts the bodies welded to the world, a constant: compare
    // differences from the first state.
    let q0 = joint_vector(&vec_of(&states[0]["q"]));
    let (u0, u0_ref) = (potential_energy(model, &mut ws, &q0), states[0]["potential"].as_f64().unwrap());
    for s in states {
        let q = joint_vector(&vec_of(&s["q"]));
        let qd = joint_vector(&vec_of(&s["qd"]));
        let m_ref = mat_of(&s["M"]);
        let m = mass_matrix(model, &mut ws, &q);
        let rel = |d: f64, scale: f64| d / scale.max(1e-300);
        worst[0] = worst[0].max(rel(mat_diff(&m, &m_ref, n), m_ref.abs().max()));
        let bias_ref = joint_vector(&vec_of(&s["bias"]));
        let b = bias(model, &mut ws, &q, &qd);
        worst[1] = worst[1].max(rel(vec_diff(&b, &bias_ref, n), bias_ref.abs().max()));
        let g_ref = joint_vector(&vec_of(&s["G"]));
        let g = gravity(model, &mut ws, &q);
        worst[2] = worst[2].max(rel(vec_diff(&g, &g_ref, n), g_ref.abs().max()));
        // C from the Christoffel matrix too: C q̇ + G is the same bias.
        let mut c = JointMatrix::zeros();
        coriolis_matrix(model, &mut ws, &q, &qd, &mut c);
        worst[1] = worst[1].max(rel(vec_diff(&(c * qd + g), &bias_ref, n), bias_ref.abs().max()));
        // Damping is MuJoCo's passive force −d q̇ (no springs in these files).
        let passive = joint_vector(&vec_of(&s["passive"]));
        let damping = joint_vector(&model.damping());
        assert!(vec_diff(&(-damping.component_mul(&qd)), &passive, n) < 1e-12, "{json}: passive force");
        let (t_ref, u_ref) = (s["kinetic"].as_f64().unwrap(), s["potential"].as_f64().unwrap());
        let t = kinetic_energy(model, &mut ws, &q, &qd);
        let du = potential_energy(model, &mut ws, &q) - u0;
        let du_ref = u_ref - u0_ref;
        worst[3] =
            worst[3].max(rel((t - t_ref).abs(), t_ref.abs()).max(rel((du - du_ref).abs(), du_ref.abs().max(1.0))));
    }
    for (what, w) in ["M", "C q̇ + G", "G", "energy"].iter().zip(worst) {
        eprintln!("{json}: max relative error of {what} against MuJoCo: {w:.2e}");
        assert!(w < 1e-9, "{json}: {what} differs from MuJoCo by {w:e} relative");
    }
    worst
}

#[test]
fn menagerie_panda_matches_mujoco() {
    let model =
        mjcf::load_file(&fixture("menagerie/franka_emika_panda/panda_nohand.xml"), &Default::default()).unwrap();
    assert_eq!(model.dof(), 7);
    assert_eq!(model.tip_link(), "link7");
    assert_eq!(model.joints()[0].limits.effort, Some(87.0));
    assert_eq!(model.joints()[6].limits.effort, Some(12.0));
    check(&model, "panda_mujoco.json");
}

#[test]
fn menagerie_ur5e_matches_mujoco() {
    let model = mjcf::load_file(&fixture("menagerie/universal_robots_ur5e/ur5e.xml"), &Default::default()).unwrap();
    assert_eq!(model.dof(), 6);
    assert_eq!(model.joints()[0].limits.effort, Some(150.0));
    assert_eq!(model.joints()[5].limits.effort, Some(28.0));
    check(&model, "ur5e_mujoco.json");
}

#[test]
fn builtin_ur5e_is_the_menagerie_ur5e() {
    // The built-in ur5e (generated from the MJCF, plus the flange as tip) against MuJoCo.
    let model = builtin("ur5e").unwrap();
    assert_eq!(model.tip_link(), "attachment_site");
    check(&model, "ur5e_mujoco.json");
}

#[test]
fn mjcf_conventions_match_mujoco() {
    let model = mjcf::load_file(&fixture("mjcf_conventions.xml"), &Default::default()).unwrap();
    // Effort limits: forcerange × gear, a motor's ctrlrange × gear, none without actuator.
    let effort: Vec<Option<f64>> = model.joints().iter().map(|j| j.limits.effort).collect();
    assert_eq!(effort, [Some(80.0), Some(120.0), None, Some(20.0), Some(10.0), None]);
    assert_eq!(model.tip_link(), "hand");
    check(&model, "conventions_mujoco.json");
}
