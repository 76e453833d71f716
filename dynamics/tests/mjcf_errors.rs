//! MJCF import: bad files are refused with `file:line: <element>: expected …`, never a panic;
//! the options (base, tip, lock, armature) and the conventions the MuJoCo fixtures do not cover.
use rmc_dynamics::*;
use std::path::Path;

const ARM: &str = r#"<mujoco model="arm">
  <compiler angle="radian"/>
  <worldbody>
    <body name="b1" pos="0 0 0.1">
      <inertial mass="1" pos="0 0 0.1" diaginertia="0.01 0.01 0.01"/>
      <joint name="j1" axis="0 0 1" range="-1 1" damping="0.5"/>
      <body name="b2" pos="0 0 0.2">
        <inertial mass="1" pos="0.1 0 0" diaginertia="0.01 0.01 0.01"/>
        <joint name="j2" axis="0 1 0"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"#;

fn load(text: &str) -> Result<Model, ModelError> {
    mjcf::from_str(text, "arm.xml", &MjcfOptions::default())
}

fn err(text: &str) -> String {
    let r = std::panic::catch_unwind(|| load(text));
    r.expect("no panic").expect_err("must be rejected").to_string()
}

/// `text` with `old` replaced by `new` (which must occur).
fn with(old: &str, new: &str) -> String {
    assert!(ARM.contains(old), "{old}");
    ARM.replacen(old, new, 1)
}

#[test]
fn a_good_file_loads() {
    let m = load(ARM).unwrap();
    assert_eq!(m.joint_names(), ["j1", "j2"]);
    assert_eq!(m.joints()[0].limits.position, Some((-1.0, 1.0)));
    assert_eq!(m.damping(), [0.5, 0.0]);
    assert_eq!(m.tip_link(), "b2");
    assert_eq!(m.base_link(), "world");
}

#[test]
fn floating_and_ball_joints_name_the_element_and_line() {
    let e = err(&with(r#"<joint name="j2" axis="0 1 0"/>"#, "<freejoint/>"));
    assert!(e.starts_with("arm.xml:9: <freejoint>") && e.contains("free joint"), "{e}");
    let e = err(&with(r#"<joint name="j2" axis="0 1 0"/>"#, r#"<joint name="j2" type="ball"/>"#));
    assert!(e.starts_with("arm.xml:9: <joint name=\"j2\">") && e.contains("ball"), "{e}");
    let e = err(&with(r#"<joint name="j1""#, r#"<joint name="j1" type="free""#));
    assert!(e.starts_with("arm.xml:6:") && e.contains("free"), "{e}");
}

#[test]
fn tendons_and_equality_constraints_are_refused() {
    let tendon = with(
        "</worldbody>",
        "</worldbody>\n  <tendon>\n    <fixed name=\"t\"><joint joint=\"j1\" coef=\"1\"/></fixed>\n  </tendon>",
    );
    let e = err(&tendon);
    assert!(e.starts_with("arm.xml:14: <fixed name=\"t\">") && e.contains("tendon"), "{e}");
    let eq =
        with("</worldbody>", "</worldbody>\n  <equality>\n    <joint joint1=\"j1\" joint2=\"j2\"/>\n  </equality>");
    let e = err(&eq);
    assert!(e.starts_with("arm.xml:14: <joint>") && e.contains("equality"), "{e}");
    // Empty sections are harmless.
    assert!(load(&with("</worldbody>", "</worldbody><tendon/><equality/>")).is_ok());
}

#[test]
fn a_body_whose_mass_would_come_from_geoms_is_named() {
    let text = with(
        r#"<inertial mass="1" pos="0.1 0 0" diaginertia="0.01 0.01 0.01"/>"#,
        r#"<geom type="box" size="0.1 0.1 0.1"/>"#,
    );
    let e = err(&text);
    assert!(e.starts_with("arm.xml:8: <body name=\"b2\">") && e.contains("geoms") && e.contains("<inertial>"), "{e}");
    // With inertiafromgeom="false" the body is massless instead, and a massless moving body
    // at the tip is refused by the model.
    let e =
        err(&text.replace(r#"<compiler angle="radian"/>"#, r#"<compiler angle="radian" inertiafromgeom="false"/>"#));
    assert!(e.contains("link 'b2'") && e.contains("mass"), "{e}");
    // Geoms on a body welded to the world do not matter.
    let base = ARM.replacen("<worldbody>", "<worldbody><body name=\"stand\"><geom size=\"0.1\"/>", 1).replacen(
        "</worldbody>",
        "</body></worldbody>",
        1,
    );
    assert_eq!(load(&base).unwrap().dof(), 2);
}

#[test]
fn bad_numbers_and_arity() {
    let e = err(&with(r#"pos="0 0 0.2""#, r#"pos="0 zero 0.2""#));
    assert!(e.starts_with("arm.xml:7: <body name=\"b2\"> pos") && e.contains("'zero'"), "{e}");
    let e = err(&with(r#"pos="0 0 0.2""#, r#"pos="0 0.2""#));
    assert!(e.starts_with("arm.xml:7: <body name=\"b2\"> pos") && e.contains("expected 3 numbers, got 2"), "{e}");
    let e = err(&with(r#"range="-1 1""#, r#"range="-1 1 2""#));
    assert!(e.starts_with("arm.xml:6: <joint name=\"j1\"> range") && e.contains("expected 2"), "{e}");
    let e = err(&with(r#"range="-1 1""#, r#"range="1 -1""#));
    assert!(e.contains("lower < upper"), "{e}");
    let e = err(&with(r#"damping="0.5""#, r#"damping="nan""#));
    assert!(e.starts_with("arm.xml:6:") && e.contains("damping") && e.contains("finite"), "{e}");
    let e = err(&with(r#"damping="0.5""#, r#"damping="-1""#));
    assert!(e.contains("damping") && e.contains("≥ 0"), "{e}");
    let e = err(&with(
        r#"diaginertia="0.01 0.01 0.01"/>
      <joint name="j1""#,
        r#"diaginertia="0.01 0.01 0.5"/>
      <joint name="j1""#,
    ));
    assert!(e.starts_with("arm.xml:5: <inertial>") && e.contains("triangle"), "{e}");
    let e = err(&with(r#"<body name="b2" pos="0 0 0.2">"#, r#"<body name="b2" pos="0 0 0.2" quat="0 0 0 0">"#));
    assert!(e.contains("quat") && e.contains("non-zero"), "{e}");
    let e = err(&with(r#"<body name="b2" pos="0 0 0.2">"#, r#"<body name="b2" quat="1 0 0 0" euler="0 0 1">"#));
    assert!(e.contains("at most one orientation"), "{e}");
    let e = err(&with(r#"<inertial mass="1" pos="0 0 0.1""#, r#"<inertial pos="0 0 0.1""#));
    assert!(e.starts_with("arm.xml:5: <inertial>") && e.contains("mass"), "{e}");
}

#[test]
fn malformed_xml_names_line_and_column() {
    let e = err(&ARM.replace("</body>\n    </body>", "</body>"));
    assert!(e.starts_with("arm.xml:") && e.contains("well-formed XML"), "{e}");
    let e = err("<robot name='r'/>");
    assert!(e.starts_with("arm.xml:1: <robot") && e.contains("<mujoco>"), "{e}");
    let e = err(&with("<worldbody>", "<include file=\"other.xml\"/>\n  <worldbody>"));
    assert!(e.starts_with("arm.xml:3: <include>") && e.contains("not supported"), "{e}");
    let e = err(&with("<worldbody>", "<wurldbody/>\n  <worldbody>"));
    assert!(e.starts_with("arm.xml:3: <wurldbody>"), "{e}");
    let e = err(&with(r#"<joint name="j2" axis="0 1 0"/>"#, r#"<joint name="j2" class="nope"/>"#));
    assert!(e.starts_with("arm.xml:9:") && e.contains("class") && e.contains("'nope'"), "{e}");
    let e = err(&with(r#"<compiler angle="radian"/>"#, r#"<compiler angle="gradian"/>"#));
    assert!(e.starts_with("arm.xml:2: <compiler>") && e.contains("degree or radian"), "{e}");
}

#[test]
fn missing_file_and_keyframes() {
    let e = mjcf::load_file(Path::new("/nonexistent/arm.xml"), &MjcfOptions::default()).unwrap_err().to_string();
    assert!(e.starts_with("/nonexistent/arm.xml:") && e.contains("readable"), "{e}");
    let keys = with("</worldbody>", "</worldbody>\n  <keyframe><key name=\"up\" qpos=\"0.5 -0.25\"/></keyframe>");
    assert_eq!(load(&keys).unwrap().keyframe("up"), Some(&[0.5, -0.25][..]));
    let e = err(&keys.replace("0.5 -0.25", "0.5"));
    assert!(e.starts_with("arm.xml:13: <key name=\"up\">") && e.contains("2 values"), "{e}");
}

#[test]
fn degrees_are_the_default_for_ranges_and_refs() {
    let deg = ARM.replace(r#"<compiler angle="radian"/>"#, "").replace(r#"range="-1 1""#, r#"range="-90 45""#);
    let m = load(&deg).unwrap();
    let (lo, hi) = m.joints()[0].limits.position.unwrap();
    assert!((lo + std::f64::consts::FRAC_PI_2).abs() < 1e-15 && (hi - std::f64::consts::FRAC_PI_4).abs() < 1e-15);
    // ref: the body sits at its XML pose when q = ref, so q = ref gives the pose of q = 0
    // without ref.
    let with_ref =
        ARM.replacen(r#"<joint name="j2" axis="0 1 0"/>"#, r#"<joint name="j2" axis="0 1 0" ref="0.7"/>"#, 1);
    let (a, b) = (load(ARM).unwrap(), load(&with_ref).unwrap());
    let mut ws = Workspace::new();
    let ga = gravity(&a, &mut ws, &joint_vector(&[0.3, 0.0]));
    let gb = gravity(&b, &mut ws, &joint_vector(&[0.3, 0.7]));
    assert!((ga - gb).norm() < 1e-12, "{ga} vs {gb}");
}

#[test]
fn several_joints_in_one_body_are_massless_frames_then_the_body() {
    let two = with(
        r#"<joint name="j2" axis="0 1 0"/>"#,
        r#"<joint name="j2" axis="0 1 0"/><joint name="j3" axis="1 0 0" pos="0.05 0 0"/>"#,
    );
    let m = load(&two).unwrap();
    assert_eq!(m.joint_names(), ["j1", "j2", "j3"]);
    assert_eq!(m.joints()[1].link, "b2");
    assert_eq!(m.links()[1].mass, 0.0);
    assert_eq!(m.links()[2].mass, 1.0);
    let mut ws = Workspace::new();
    let mut mm = JointMatrix::zeros();
    crba(&m, &mut ws, &joint_vector(&[0.1, 0.2, 0.3]), &mut mm);
    let sub = mm.view((0, 0), (3, 3)).clone_owned();
    assert!(sub.symmetric_eigenvalues().min() > 0.0, "{sub}");
    // Its parameters round-trip (the massless frame included).
    assert!(m.with_parameters(&m.parameters()).is_ok());
}

#[test]
fn base_tip_lock_and_armature_options() {
    // Lock j1: one joint left; its value is baked into the pose.
    let opts = MjcfOptions { lock: vec![("j1".into(), 0.5)], ..Default::default() };
    let m = mjcf::from_str(ARM, "arm.xml", &opts).unwrap();
    assert_eq!(m.joint_names(), ["j2"]);
    // Base b1 after locking j1: gravity is expressed in b1's frame (turned by 0.5 about z: z stays).
    let opts = MjcfOptions { base: Some("b1".into()), lock: vec![("j1".into(), 0.5)], ..Default::default() };
    let m = mjcf::from_str(ARM, "arm.xml", &opts).unwrap();
    assert_eq!((m.base_link(), m.joint_names()), ("b1", vec!["j2"]));
    assert!((m.gravity() - Vec3::new(0.0, 0.0, -9.81)).norm() < 1e-12);
    // Base b1 without the lock: b1 moves relative to the world.
    let e = mjcf::from_str(ARM, "arm.xml", &MjcfOptions { base: Some("b1".into()), ..Default::default() })
        .unwrap_err()
        .to_string();
    assert!(e.contains("joint") && e.contains("j1") && e.contains("--lock j1="), "{e}");
    let e = mjcf::from_str(ARM, "arm.xml", &MjcfOptions { tip: Some("nope".into()), ..Default::default() })
        .unwrap_err()
        .to_string();
    assert!(e.contains("tip body 'nope'"), "{e}");
    let m = mjcf::from_str(ARM, "arm.xml", &MjcfOptions { tip: Some("b1".into()), ..Default::default() }).unwrap_err();
    assert!(m.to_string().contains("off the chain"), "{m}");
    let e = mjcf::from_str(ARM, "arm.xml", &MjcfOptions { lock: vec![("j1".into(), 2.0)], ..Default::default() })
        .unwrap_err()
        .to_string();
    assert!(e.contains("--lock j1=2") && e.contains("range"), "{e}");
    let m =
        mjcf::from_str(ARM, "arm.xml", &MjcfOptions { armature: Some(vec![0.2, 0.3]), ..Default::default() }).unwrap();
    assert_eq!(m.armature().as_slice()[..2], [0.2, 0.3]);
}
