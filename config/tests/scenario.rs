//! The scenario file: defaults, the commented default file, and errors that point at the key.
use rmc_config::{DEFAULT_SCENARIO, Scenario, ScenarioFile};
use std::path::Path;

fn load(text: &str) -> Result<Scenario, String> {
    Scenario::from_str(text, "s.toml", Path::new(".")).map_err(|e| e.to_string())
}

#[test]
fn the_default_scenario_is_valid_and_complete() {
    let s = Scenario::default_scenario();
    assert_eq!(s.robot(), "arm0");
    assert_eq!(s.model.dof(), 2);
    assert_eq!(s.deadline_s, 0.0008);
    assert_eq!(s.psi.dimension(), 2 * 5 + 4);
    assert_eq!(s.disturbance_bound, 0.3);
    assert_eq!(s.model.gravity().norm(), 0.0, "the default arm moves in the horizontal plane");
    assert!(s.viscous.is_some() && s.coulomb.is_some());
    // The minimal file gets the same defaults as the commented one where it is silent.
    let minimal = load("[robot]\nbuiltin = \"kelly-2link\"\n").unwrap();
    assert_eq!(minimal.plant().period_s, 0.001);
    assert_eq!(minimal.plant().substeps, 4);
    assert_eq!(minimal.deadline_s, 0.001);
    assert_eq!(minimal.torque_limit, vec![f64::INFINITY; 2]);
    assert_eq!((minimal.plant().actuation_delay_s, s.plant().actuation_delay_s), (0.0, 0.0));
    // Round trip through serde keeps everything.
    let file: ScenarioFile = toml::from_str(DEFAULT_SCENARIO).unwrap();
    assert_eq!(toml::from_str::<ScenarioFile>(&toml::to_string(&file).unwrap()).unwrap(), file);
}

#[test]
fn errors_name_file_line_and_key() {
    let base = "[robot]\nbuiltin = \"kelly-2link\"\n[plant]\nperiod_s = 0.001\n";
    let e = load(&format!("{base}colour = 1\n")).unwrap_err();
    assert!(e.starts_with("s.toml:5:1") && e.contains("colour"), "{e}");
    let e = load(&format!("{base}substeps = \"four\"\n")).unwrap_err();
    assert!(e.starts_with("s.toml:5:") && e.contains("plant.substeps"), "{e}");
    let e = load(&base.replace("0.001", "-1")).unwrap_err();
    assert!(e.starts_with("s.toml:4:1: plant.period_s:") && e.contains("got -1"), "{e}");
    let e = load(&format!("{base}deadline_s = 0.002\n")).unwrap_err();
    assert!(e.contains("s.toml:5:1: plant.deadline_s") && e.contains("≤ period_s"), "{e}");
    for bad in ["-0.0001", "0.017", "nan"] {
        let e = load(&format!("{base}actuation_delay_s = {bad}\n")).unwrap_err();
        assert!(e.contains("s.toml:5:1: plant.actuation_delay_s") && e.contains("0 to 16 periods"), "{bad}: {e}");
    }
    assert_eq!(load(&format!("{base}actuation_delay_s = 0.016\n")).unwrap().plant().actuation_delay_s, 0.016);
    let e = load(&format!("{base}initial_q = [0.1, 0.2, 0.3]\n")).unwrap_err();
    assert!(e.contains("plant.initial_q") && e.contains("2 values (one per joint)"), "{e}");
    let e = load(&format!("{base}torque_limit = [10, -1]\n")).unwrap_err();
    assert!(e.contains("plant.torque_limit") && e.contains("> 0"), "{e}");
    let e = load(&format!("{base}miss_policy = \"panic\"\n")).unwrap_err();
    assert!(e.contains("plant.miss_policy") && e.contains("hold"), "{e}");
    let e = load(&format!("{base}[plant.friction.viscous]\nvalue = [1.0, nan]\n")).unwrap_err();
    assert!(e.contains("s.toml:6:1: plant.friction.viscous.value") && e.contains("finite"), "{e}");
    let e = load(&format!("{base}[plant.disturbance]\nconstant = [1.0, 1.0]\nbound = 1.0\n")).unwrap_err();
    assert!(e.contains("plant.disturbance.bound") && e.contains("1.414"), "{e}");
    let e = load(&format!("{base}[[plant.uncertainty.link]]\nlink = \"link9\"\n")).unwrap_err();
    assert!(e.contains("plant.uncertainty.link[0].link") && e.contains("link1, link2"), "{e}");
    let e = load(&format!("{base}[plant.draw]\nmode = \"corner\"\ncorner = \"sideways\"\n")).unwrap_err();
    assert!(e.contains("plant.draw.corner") && e.contains("10 digits"), "{e}");
    let e = load(&format!("{base}[plant.payload]\nmass = [2.0, 1.0]\n")).unwrap_err();
    assert!(e.contains("plant.payload.mass"), "{e}");
    let e = load("[robot]\nbuiltin = \"kelly-2link\"\nmodel = \"x.toml\"\n").unwrap_err();
    assert!(e.contains("robot: exactly one of builtin, urdf, mjcf or model"), "{e}");
    let e = load("[robot]\nname = \"a/b\"\nbuiltin = \"kelly-2link\"\n").unwrap_err();
    assert!(e.contains("s.toml:2:1: robot.name"), "{e}");
    let e = load("[robot]\nurdf = \"missing.urdf\"\n").unwrap_err();
    assert!(e.contains("robot:") && e.contains("missing.urdf"), "{e}");
    let e = load(&format!("{base}[timing]\nwarm_us = 1000\n")).unwrap_err();
    assert!(e.contains("timing.warm_us") && e.contains("shorter than the period (1000 µs), got 1000"), "{e}");
    assert_eq!(load(&format!("{base}[timing]\nwarm_us = 0\n")).unwrap().file.timing.warm_us, 0);
    let e = load("[robot\n").unwrap_err();
    assert!(e.starts_with("s.toml:1:"), "{e}");
    let e = Scenario::load(Path::new("/no/such/scenario.toml")).unwrap_err().to_string();
    assert!(e.starts_with("/no/such/scenario.toml: a readable scenario file"), "{e}");
}

#[test]
fn payload_and_overrides_shape_the_box() {
    let s = load(
        "[robot]\nbuiltin = \"kelly-2link\"\n[plant.uncertainty]\nmass = 0.1\n[[plant.uncertainty.link]]\nlink = \"link2\"\nmass_range = [3.0, 5.0]\n[plant.payload]\nmass = [0.0, 2.0]\n",
    )
    .unwrap();
    assert_eq!(s.psi.bodies[1].mass, (3.0, 5.0));
    assert!((s.psi.bodies[0].mass.0 - 23.902 * 0.9).abs() < 1e-12);
    let mid = s.psi.midpoint(&s.model).unwrap();
    assert!((mid.payload().mass - 1.0).abs() < 1e-12);
    assert!((mid.links()[1].mass - 4.0).abs() < 1e-12);
}

#[test]
fn joint_dynamics_keys_armature_uncertainty_and_mjcf() {
    // [robot] armature sets the model's; [plant.uncertainty] armature/damping/frictionloss widen
    // the joint intervals and add the joint block to Ψ's unit coordinates.
    let s = load(
        "[robot]\nbuiltin = \"kelly-2link\"\narmature = [0.4, 0.1]\n[plant.uncertainty]\nmass = 0.1\narmature = 0.25\n",
    )
    .unwrap();
    assert_eq!(s.model.armature().as_slice()[..2], [0.4, 0.1]);
    assert_eq!(s.psi.dimension(), 2 * 5 + 2 * 3);
    assert_eq!(s.psi.joints[0].armature, (0.30000000000000004, 0.5));
    let (lo, hi) = s.psi.theta_interval(&s.model);
    assert_eq!(lo.len(), 10 * 3 + 2);
    assert_eq!((lo[30], hi[30]), (0.30000000000000004, 0.5));
    assert_eq!((lo[31], hi[31]), (0.07500000000000001, 0.125));
    // The nominal model is the midpoint: the armature itself.
    let mid = s.psi.midpoint(&s.model).unwrap();
    assert!((mid.armature()[0] - 0.4).abs() < 1e-15);
    // Without joint uncertainty the layout is the old one.
    let ready = "[plant]\ninitial_q = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]\n";
    let s = load(&format!("[robot]\nbuiltin = \"panda\"\n{ready}")).unwrap();
    assert_eq!(s.psi.dimension(), 7 * 5);
    assert_eq!(s.model.damping(), vec![1.0; 7]);
    // Per-link overrides reach the joint that moves the link.
    let s = load(&format!(
        "[robot]\nbuiltin = \"panda\"\n{ready}[[plant.uncertainty.link]]\nlink = \"panda_link7\"\ndamping = 0.5\n"
    ))
    .unwrap();
    assert_eq!(s.psi.joints[6].damping, (0.5, 1.5));
    assert_eq!(s.psi.joints[5].damping, (1.0, 1.0));
    assert_eq!(s.psi.dimension(), 7 * 5 + 7 * 3);
    // Errors name the key.
    let e = load("[robot]\nbuiltin = \"kelly-2link\"\narmature = [0.4, 0.1, 0.2]\n").unwrap_err();
    assert!(e.contains("s.toml:3:1: robot.armature") && e.contains("2 values"), "{e}");
    let e = load("[robot]\nbuiltin = \"kelly-2link\"\narmature = [-0.4]\n").unwrap_err();
    assert!(e.contains("robot.armature") && e.contains("≥ 0"), "{e}");
    let e = load("[robot]\nbuiltin = \"kelly-2link\"\n[plant.uncertainty]\ndamping = 2.0\n").unwrap_err();
    assert!(e.contains("plant.uncertainty.damping") && e.contains("[0, 1]"), "{e}");
    let e = load("[robot]\nbuiltin = \"kelly-2link\"\ntip = \"x\"\n").unwrap_err();
    assert!(e.contains("urdf and mjcf models only"), "{e}");
    let e = load(
        "[robot]\nbuiltin = \"kelly-2link\"\narmature = [0.2]\n[plant.uncertainty]\narmature = 0.5\n[plant.draw]\nmode = \"explicit\"\nu = [0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5]\n",
    )
    .unwrap_err();
    assert!(e.contains("plant.draw.u") && e.contains("16 unit coordinates") && e.contains("3 per joint"), "{e}");
}

#[test]
#[allow(clippy::approx_constant)] // the Menagerie's keyframe, as written in the file
fn mjcf_robots_and_their_keyframes() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../dynamics/tests/fixtures/menagerie/franka_emika_panda");
    let text = "[robot]\nmjcf = \"panda_nohand.xml\"\n[plant]\ninitial_keyframe = \"home\"\n";
    let s = Scenario::from_str(text, "s.toml", &dir).unwrap();
    assert_eq!(s.model.dof(), 7);
    assert_eq!(s.initial_q, [0.0, 0.0, 0.0, -1.57079, 0.0, 1.57079, -0.7853]);
    assert_eq!(s.torque_limit, [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]);
    assert!(s.files.iter().any(|f| f.ends_with("panda_nohand.xml")));
    let s = Scenario::from_str("[robot]\nmjcf = \"panda_nohand.xml\"\ntip = \"link4\"\n", "s.toml", &dir).unwrap_err();
    assert!(s.to_string().contains("off the chain"), "{s}");
    let s = Scenario::from_str(
        "[robot]\nmjcf = \"panda_nohand.xml\"\ntip = \"link4\"\nlock = { joint5 = 0.0, joint6 = 1.0, joint7 = 0.0 }\n[plant]\ninitial_q = [0, 0, 0, -1.5]\n",
        "s.toml",
        &dir,
    )
    .unwrap();
    assert_eq!(s.model.dof(), 4);
    let e = Scenario::from_str(
        "[robot]\nmjcf = \"panda_nohand.xml\"\n[plant]\ninitial_keyframe = \"away\"\n",
        "s.toml",
        &dir,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("plant.initial_keyframe") && e.contains("home") && e.contains("'away'"), "{e}");
    let e = load("[robot]\nbuiltin = \"kelly-2link\"\n[plant]\ninitial_keyframe = \"home\"\n").unwrap_err();
    assert!(e.contains("has none"), "{e}");
}

#[test]
fn an_mjcf_body_with_two_joints_gets_a_box() {
    // The massless frame between the two joints keeps a zero mass range; the body's own
    // uncertainty goes on the last joint's body.
    let dir = std::env::temp_dir().join(format!("rmc-two-joints-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("arm.xml"),
        r#"<mujoco><worldbody><body name="b" pos="0 0 0.1">
             <inertial mass="2" pos="0.1 0 0" diaginertia="0.01 0.02 0.02"/>
             <joint name="yaw" axis="0 0 1" armature="0.1"/><joint name="pitch" axis="0 1 0" armature="0.1"/>
           </body></worldbody></mujoco>"#,
    )
    .unwrap();
    let text = "[robot]\nmjcf = \"arm.xml\"\n[plant.uncertainty]\nmass = 0.1\narmature = 0.5\n[[plant.uncertainty.link]]\nlink = \"b\"\nmass_range = [1.0, 3.0]\n";
    let s = Scenario::from_str(text, "s.toml", &dir).unwrap();
    assert_eq!(s.model.joint_names(), ["yaw", "pitch"]);
    assert_eq!(s.psi.bodies[0].mass, (0.0, 0.0));
    assert_eq!(s.psi.bodies[1].mass, (1.0, 3.0));
    let mid = s.psi.midpoint(&s.model).unwrap();
    assert_eq!(mid.links()[1].mass, 2.0);
    let corner = s.psi.at(&s.model, &vec![1.0; s.psi.dimension()]).unwrap();
    assert_eq!((corner.links()[0].mass, corner.links()[1].mass), (0.0, 3.0));
    assert!((corner.armature()[1] - 0.15).abs() < 1e-15);
    let _ = std::fs::remove_dir_all(dir);
}
