//! `rmcd model` end to end: output, JSON keys, and one-line errors with exit code 2.
use rmc_dynamics::{JointMatrix, Workspace, builtin, crba, joint_vector, rnea};
use serde_json::Value;
use std::process::{Command, Output};

fn rmcd(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_rmcd")).args(args).output().expect("run rmcd")
}

fn fixture(name: &str) -> String {
    format!("{}/../dynamics/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn json_output_agrees_with_the_library() {
    let q = "0.2,-0.4,0.1,-1.9,0.3,1.4,-0.5";
    let out = rmcd(&[
        "model",
        "--builtin",
        "panda",
        "--q",
        q,
        "--qd",
        "0.1,0,0,0,0,0,0.2",
        "--qdd",
        "1,0,0,0,0,0,0",
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["joints"].as_array().unwrap().len(), 7);
    assert_eq!(v["joints"][0], "panda_joint1");
    assert!(v.get("qdd").is_none());
    let model = builtin("panda").unwrap();
    let mut ws = Workspace::new();
    let qv = joint_vector(&[0.2, -0.4, 0.1, -1.9, 0.3, 1.4, -0.5]);
    let mut m = JointMatrix::zeros();
    crba(&model, &mut ws, &qv, &mut m);
    for i in 0..7 {
        for j in 0..7 {
            assert!((v["M"][i][j].as_f64().unwrap() - m[(i, j)]).abs() < 1e-12);
        }
    }
    let tau = rnea(
        &model,
        &mut ws,
        &qv,
        &joint_vector(&[0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.2]),
        &joint_vector(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
    );
    for i in 0..7 {
        assert!((v["tau"][i].as_f64().unwrap() - tau[i]).abs() < 1e-12);
    }
    assert_eq!(v["C"].as_array().unwrap().len(), 7);
    assert_eq!(v["G"].as_array().unwrap().len(), 7);
}

#[test]
fn forward_dynamics_inverts_inverse_dynamics_through_the_cli() {
    let out =
        rmcd(&["model", "--builtin", "kelly-2link", "--q", "0.3,-0.5", "--qd", "1,2", "--qdd", "0.5,-1.5", "--json"]);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let tau: Vec<String> = v["tau"].as_array().unwrap().iter().map(|x| x.to_string()).collect();
    let out = rmcd(&[
        "model",
        "--builtin",
        "kelly-2link",
        "--q",
        "0.3,-0.5",
        "--qd",
        "1,2",
        "--tau",
        &tau.join(","),
        "--json",
    ]);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!((v["qdd"][0].as_f64().unwrap() - 0.5).abs() < 1e-9);
    assert!((v["qdd"][1].as_f64().unwrap() + 1.5).abs() < 1e-9);
}

#[test]
fn text_output_names_joints_and_units() {
    let out = rmcd(&["model", "--urdf", &fixture("ur5_robot.urdf"), "--q=-0.5,0,0,0,0,0", "--qdd", "0,0,0,0,0,1"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let s = String::from_utf8(out.stdout).unwrap();
    for needle in ["shoulder_pan_joint", "wrist_3_joint", "M(q) (kg·m²)", "G(q) (N·m)", "τ = M q̈ + C q̇ + G (N·m)"]
    {
        assert!(s.contains(needle), "missing {needle} in\n{s}");
    }
}

#[test]
fn urdf_lock_and_gravity_options() {
    let out = rmcd(&[
        "model",
        "--urdf",
        &fixture("panda.urdf"),
        "--tip",
        "panda_hand_tcp",
        "--lock",
        "panda_finger_joint1=0",
        "--lock",
        "panda_finger_joint2=0",
        "--gravity",
        "0,0,0",
        "--q",
        "0,0,0,-1.5,0,1.5,0",
        "--json",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["G"].as_array().unwrap().iter().all(|g| g.as_f64().unwrap() == 0.0));
}

#[test]
fn export_toml_round_trips() {
    let out = rmcd(&["model", "--urdf", &fixture("ur5_robot.urdf"), "--export-toml"]);
    assert!(out.status.success());
    let dir = std::env::temp_dir().join(format!("rmc-export-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("ur5.toml");
    std::fs::write(&path, &out.stdout).unwrap();
    let a = rmcd(&["model", "--model", path.to_str().unwrap(), "--q", "0.1,0.2,0.3,0.4,0.5,0.6", "--json"]);
    let b = rmcd(&["model", "--urdf", &fixture("ur5_robot.urdf"), "--q", "0.1,0.2,0.3,0.4,0.5,0.6", "--json"]);
    let (a, b): (Value, Value) =
        (serde_json::from_slice(&a.stdout).unwrap(), serde_json::from_slice(&b.stdout).unwrap());
    for i in 0..6 {
        for j in 0..6 {
            assert!((a["M"][i][j].as_f64().unwrap() - b["M"][i][j].as_f64().unwrap()).abs() < 1e-12);
        }
    }
    let _ = std::fs::remove_dir_all(dir);
}

fn assert_fails(args: &[&str], needles: &[&str]) {
    let out = rmcd(args);
    assert_eq!(out.status.code(), Some(2), "{args:?}");
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: missing '{n}' in: {err}");
    }
    if !args.is_empty() && needles.iter().all(|n| !n.starts_with("error:")) {
        assert_eq!(err.trim_end().lines().count(), 1, "one line: {err}");
    }
}

#[test]
fn bad_input_is_a_one_line_error_with_exit_code_2() {
    assert_fails(&["model", "--builtin", "panda", "--q", "0,0"], &["--q", "7 values", "got 2"]);
    assert_fails(&["model", "--builtin", "panda", "--q", "0,0,0,0,0,0,zero"], &["--q", "'zero' is not a number"]);
    assert_fails(&["model", "--builtin", "kelly-2link", "--q", "0,0", "--qd", "1"], &["--qd", "2 values"]);
    assert_fails(&["model", "--builtin", "kelly-2link", "--q", "0,0", "--tau", "1,inf"], &["--tau", "finite"]);
    assert_fails(&["model", "--builtin", "nope", "--q", "0"], &["built-in model 'nope'", "panda"]);
    assert_fails(&["model", "--urdf", "/no/such.urdf", "--q", "0"], &["/no/such.urdf", "readable"]);
    assert_fails(&["model", "--urdf", &fixture("panda.urdf"), "--tip", "hand", "--q", "0"], &["tip link 'hand'"]);
    assert_fails(&["model", "--urdf", &fixture("panda.urdf"), "--lock", "x", "--q", "0"], &["--lock x", "JOINT=VALUE"]);
    assert_fails(&["model", "--urdf", &fixture("panda.urdf"), "--lock", "ghost=1", "--q", "0"], &["--lock ghost"]);
    assert_fails(&["model", "--builtin", "ur5", "--gravity", "1,2", "--q", "0,0,0,0,0,0"], &["--gravity", "three"]);
    // A malformed URDF and an unphysical inertia.
    let dir = std::env::temp_dir().join(format!("rmc-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.urdf");
    std::fs::write(&bad, "<robot name='x'><link name='a'>").unwrap();
    assert_fails(&["model", "--urdf", bad.to_str().unwrap(), "--q", "0"], &["bad.urdf", "well-formed"]);
    let unphysical = dir.join("unphysical.urdf");
    let text = std::fs::read_to_string(fixture("ur5_robot.urdf"))
        .unwrap()
        .replace("<mass value=\"8.393\"/>", "<mass value=\"-8.393\"/>");
    std::fs::write(&unphysical, text).unwrap();
    assert_fails(
        &["model", "--urdf", unphysical.to_str().unwrap(), "--q", "0"],
        &["unphysical.urdf", "upper_arm_link", "mass"],
    );
    let _ = std::fs::remove_dir_all(dir);
    // clap's own errors: missing source.
    assert_fails(&["model", "--q", "0"], &["error:", "--builtin"]);
}

#[test]
fn mjcf_armature_and_keyframes_through_the_cli() {
    let panda = fixture("menagerie/franka_emika_panda/panda_nohand.xml");
    let out = rmcd(&["model", "--mjcf", &panda, "--keyframe", "home", "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["joints"][6], "joint7");
    assert_eq!(v["armature"][0], 0.1);
    assert_eq!(v["damping"][6], 1.0);
    let sigma = [v["sigma_M"][0].as_f64().unwrap(), v["sigma_M"][1].as_f64().unwrap()];
    assert!(sigma[0] > 0.1 && sigma[1] > sigma[0], "the armature lifts σmin(M) above 0.1: {sigma:?}");
    // The human-readable listing names the joint dynamics.
    let out = rmcd(&["model", "--mjcf", &panda, "--keyframe", "home"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("armature 0.1 kg·m²  damping 1 N·m·s/rad") && text.contains("σmin(M)"), "{text}");
    // --armature sets a URDF's and overrides a model's; one value is for every joint.
    let out =
        rmcd(&["model", "--urdf", &fixture("ur5_robot.urdf"), "--armature", "0.2", "--q", "0,0,0,0,0,0", "--json"]);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["armature"], serde_json::json!([0.2, 0.2, 0.2, 0.2, 0.2, 0.2]));
    let bare = rmcd(&["model", "--urdf", &fixture("ur5_robot.urdf"), "--q", "0,0,0,0,0,0", "--json"]);
    let b: Value = serde_json::from_slice(&bare.stdout).unwrap();
    let diff = v["M"][5][5].as_f64().unwrap() - b["M"][5][5].as_f64().unwrap();
    assert!((diff - 0.2).abs() < 1e-12, "M_66 grows by the armature: {diff}");
    // Errors: exit 2, one line, naming what was wrong.
    assert_fails(&["model", "--mjcf", "/no/such.xml", "--q", "0"], &["/no/such.xml", "readable"]);
    assert_fails(&["model", "--mjcf", &panda, "--keyframe", "away"], &["--keyframe away", "home"]);
    assert_fails(&["model", "--builtin", "panda", "--keyframe", "home"], &["--keyframe home", "no keyframes"]);
    assert_fails(
        &["model", "--builtin", "kelly-2link", "--armature", "0.1,0.2,0.3", "--q", "0,0"],
        &["--armature", "2 values"],
    );
    assert_fails(&["model", "--builtin", "kelly-2link", "--armature", "0.1,-1", "--q", "0,0"], &["--armature", "≥ 0"]);
    assert_fails(&["model", "--mjcf", &panda, "--tip", "link9", "--q", "0"], &["tip body 'link9'"]);
    let dir = std::env::temp_dir().join(format!("rmc-bad-mjcf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let ball = dir.join("ball.xml");
    let text = std::fs::read_to_string(&panda)
        .unwrap()
        .replace("<joint name=\"joint3\"/>", "<joint name=\"joint3\" type=\"ball\"/>");
    std::fs::write(&ball, text).unwrap();
    assert_fails(
        &["model", "--mjcf", ball.to_str().unwrap(), "--q", "0"],
        &["ball.xml:", "<joint name=\"joint3\">", "ball"],
    );
    let _ = std::fs::remove_dir_all(dir);
}
