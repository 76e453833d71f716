//! The scenario file: defaults, the commented default file, and errors that point at the key.
use config::{DEFAULT_SCENARIO, Scenario, ScenarioFile};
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
