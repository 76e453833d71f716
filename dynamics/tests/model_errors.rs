//! Bad models are rejected with an error naming the element and what was expected.
use rmc_dynamics::*;

const INERTIAL: &str = r#"<inertial><origin xyz="0 0 0.1"/><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#;

fn link(name: &str) -> String {
    format!(r#"<link name="{name}">{INERTIAL}</link>"#)
}

fn joint(name: &str, kind: &str, parent: &str, child: &str, extra: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/><origin xyz="0 0 0.2"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="2"/>{extra}</joint>"#
    )
}

fn robot(body: &str) -> String {
    format!(r#"<robot name="r">{body}</robot>"#)
}

fn two_link() -> String {
    robot(
        &[
            link("base"),
            link("a"),
            link("b"),
            joint("j1", "revolute", "base", "a", ""),
            joint("j2", "revolute", "a", "b", ""),
        ]
        .concat(),
    )
}

fn err(text: &str, opts: &UrdfOptions) -> String {
    urdf::from_str(text, opts).expect_err("must be rejected").to_string()
}

#[test]
fn a_good_urdf_loads() {
    let m = urdf::from_str(&two_link(), &UrdfOptions::default()).unwrap();
    assert_eq!(m.joint_names(), ["j1", "j2"]);
    assert_eq!(m.joints()[0].limits.position, Some((-1.0, 1.0)));
    assert_eq!(m.joints()[0].limits.effort, Some(10.0));
}

#[test]
fn malformed_xml() {
    let e = err("<robot name='r'><link name='a'>", &UrdfOptions::default());
    assert!(e.contains("<robot>") && e.contains("well-formed"), "{e}");
}

#[test]
fn undefined_link() {
    let text = robot(&[link("base"), joint("j1", "revolute", "base", "ghost", "")].concat());
    let e = err(&text, &UrdfOptions::default());
    assert!(e.contains("joint 'j1'") && e.contains("ghost"), "{e}");
}

#[test]
fn missing_inertial_on_a_moving_link() {
    let text =
        robot(&[link("base"), r#"<link name="a"/>"#.to_string(), joint("j1", "revolute", "base", "a", "")].concat());
    let e = err(&text, &UrdfOptions::default());
    assert!(e.contains("link 'a'") && e.contains("mass must be > 0"), "{e}");
}

#[test]
fn negative_mass_and_bad_inertia() {
    let bad_mass = two_link().replacen(r#"<mass value="1"/>"#, r#"<mass value="-2"/>"#, 2);
    let e = err(&bad_mass, &UrdfOptions::default());
    assert!(e.contains("<inertial>") && e.contains("mass"), "{e}");
    let bad_inertia = two_link().replace(r#"izz="0.01""#, r#"izz="0.5""#);
    let e = err(&bad_inertia, &UrdfOptions::default());
    assert!(e.contains("triangle inequality") && e.contains("<inertial>"), "{e}");
}

#[test]
fn kinematic_loop_and_several_roots() {
    let looped = robot(
        &[link("a"), link("b"), joint("j1", "revolute", "a", "b", ""), joint("j2", "revolute", "b", "a", "")].concat(),
    );
    let e = err(&looped, &UrdfOptions::default());
    assert!(e.contains("loop") || e.contains("root"), "{e}");
    let two_parents = robot(
        &[
            link("a"),
            link("b"),
            link("c"),
            joint("j1", "revolute", "a", "c", ""),
            joint("j2", "revolute", "b", "c", ""),
        ]
        .concat(),
    );
    let e = err(&two_parents, &UrdfOptions::default());
    assert!(e.contains("link 'c'") && e.contains("'j1' and 'j2'"), "{e}");
    let roots = robot(&[link("a"), link("b"), link("c"), joint("j1", "revolute", "a", "b", "")].concat());
    let e = err(&roots, &UrdfOptions::default());
    assert!(e.contains("single root") && e.contains("--base"), "{e}");
}

#[test]
fn unsupported_joint_type() {
    let text = robot(&[link("base"), link("a"), joint("j1", "floating", "base", "a", "")].concat());
    let e = err(&text, &UrdfOptions::default());
    assert!(e.contains("joint 'j1'") && e.contains("floating"), "{e}");
}

#[test]
fn mimic_needs_a_lock() {
    let text = robot(
        &[
            link("base"),
            link("a"),
            link("b"),
            joint("j1", "revolute", "base", "a", ""),
            joint("j2", "revolute", "a", "b", r#"<mimic joint="j1" multiplier="1"/>"#),
        ]
        .concat(),
    );
    let e = err(&text, &UrdfOptions::default());
    assert!(e.contains("joint 'j2'") && e.contains("mimics 'j1'") && e.contains("--lock j2="), "{e}");
    let opts = UrdfOptions { lock: vec![("j2".into(), 0.5)], ..Default::default() };
    assert_eq!(urdf::from_str(&text, &opts).unwrap().dof(), 1);
}

#[test]
fn branches_tips_and_locks() {
    let tree = robot(
        &[
            link("base"),
            link("a"),
            link("left"),
            link("right"),
            joint("j1", "revolute", "base", "a", ""),
            joint("jl", "prismatic", "a", "left", ""),
            joint("jr", "prismatic", "a", "right", ""),
        ]
        .concat(),
    );
    let e = err(&tree, &UrdfOptions::default());
    assert!(e.contains("jl → left") && e.contains("jr → right") && e.contains("--tip"), "{e}");
    // Choosing a tip still leaves a moving joint off the chain.
    let e = err(&tree, &UrdfOptions { tip: Some("left".into()), ..Default::default() });
    assert!(e.contains("joint 'jr'") && e.contains("off the chain"), "{e}");
    // Locking it merges the branch.
    let opts = UrdfOptions { tip: Some("left".into()), lock: vec![("jr".into(), 0.1)], ..Default::default() };
    let m = urdf::from_str(&tree, &opts).unwrap();
    assert_eq!(m.joint_names(), ["j1", "jl"]);
    assert!((m.links()[0].mass - 2.0).abs() < 1e-12, "the locked branch's mass rides on link a");
    // Unknown names.
    let e = err(&tree, &UrdfOptions { tip: Some("nope".into()), ..Default::default() });
    assert!(e.contains("tip link 'nope'"), "{e}");
    let e = err(&tree, &UrdfOptions { base: Some("nope".into()), ..Default::default() });
    assert!(e.contains("base link 'nope'"), "{e}");
    let e = err(&tree, &UrdfOptions { lock: vec![("nope".into(), 0.0)], ..Default::default() });
    assert!(e.contains("--lock nope"), "{e}");
    let e = err(&tree, &UrdfOptions { tip: Some("left".into()), lock: vec![("jr".into(), 5.0)], ..Default::default() });
    assert!(e.contains("--lock jr=5") && e.contains("limits"), "{e}");
}

#[test]
fn thousands_of_links() {
    // 3000 fixed links with a moving joint at each end: loads, merging everything.
    let mut body = vec![link("base"), link("l0"), joint("j_first", "revolute", "base", "l0", "")];
    for i in 1..3000 {
        body.push(link(&format!("l{i}")));
        body.push(joint(&format!("f{i}"), "fixed", &format!("l{}", i - 1), &format!("l{i}"), ""));
    }
    body.push(link("tip"));
    body.push(joint("j_last", "revolute", "l2999", "tip", ""));
    let m = urdf::from_str(&robot(&body.concat()), &UrdfOptions::default()).unwrap();
    assert_eq!(m.dof(), 2);
    assert!((m.links()[0].mass - 3000.0).abs() < 1e-9);
    // And more moving joints than MAX_JOINTS is refused.
    let mut body = vec![link("base")];
    for i in 0..20 {
        body.push(link(&format!("m{i}")));
        let parent = if i == 0 { "base".to_string() } else { format!("m{}", i - 1) };
        body.push(joint(&format!("j{i}"), "revolute", &parent, &format!("m{i}"), ""));
    }
    let e = err(&robot(&body.concat()), &UrdfOptions::default());
    assert!(e.contains("at most 16"), "{e}");
}

#[test]
fn load_file_names_the_file() {
    let e = urdf::load_file("/nonexistent/robot.urdf".as_ref(), &UrdfOptions::default()).unwrap_err().to_string();
    assert!(e.starts_with("/nonexistent/robot.urdf:"), "{e}");
}

const TOML_OK: &str = r#"
name = "t"
[[joint]]
name = "j1"
type = "revolute"
link = "a"
axis = [0, 0, 1]
inertial = { mass = 1.0, com = [0.1, 0, 0], inertia = { ixx = 0.01, iyy = 0.01, izz = 0.01 } }
"#;

fn toml_err(text: &str) -> String {
    toml_model::from_str(text, "arm.toml").expect_err("must be rejected").to_string()
}

#[test]
fn toml_model_errors_name_file_line_and_key() {
    assert_eq!(toml_model::from_str(TOML_OK, "arm.toml").unwrap().dof(), 1);
    let e = toml_err(&TOML_OK.replace("link = \"a\"", "link = \"a\"\ncolour = \"red\""));
    assert!(e.starts_with("arm.toml:7:1") && e.contains("colour"), "{e}");
    let e = toml_err(&TOML_OK.replace("axis = [0, 0, 1]", "axis = [0, 1]"));
    assert!(e.starts_with("arm.toml:7:") && e.contains("joint[0].axis"), "{e}");
    let e = toml_err(&TOML_OK.replace("mass = 1.0", "mass = \"heavy\""));
    assert!(e.contains("joint[0].inertial.mass") && e.contains(":8:"), "{e}");
    let e = toml_err(&TOML_OK.replace("axis = [0, 0, 1]\n", ""));
    assert!(e.contains("joint[0] ('j1').axis"), "{e}");
    let e = toml_err(&TOML_OK.replace("mass = 1.0", "mass = -1.0"));
    assert!(e.contains("('j1').inertial") && e.contains("mass must be > 0"), "{e}");
    let e = toml_err(&TOML_OK.replace("type = \"revolute\"", "type = \"ball\""));
    assert!(e.contains("joint[0].type") && e.contains("revolute"), "{e}");
    let e = toml_err("name = \"t\"\njoint = []\n");
    assert!(e.contains("at least one moving"), "{e}");
    let e = toml_err(
        &TOML_OK.replace("link = \"a\"", "link = \"a\"\nrpy = [0, 0, 0]\nrotation = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]"),
    );
    assert!(e.contains("either rpy or rotation"), "{e}");
    let e = toml_err(&TOML_OK.replace("mass = 1.0", "mass = nan"));
    assert!(e.contains("finite"), "{e}");
}

#[test]
fn unknown_builtin_lists_the_names() {
    let e = builtin("puma").unwrap_err().to_string();
    assert!(e.contains("'puma'") && e.contains("panda") && e.contains("kelly-2link"), "{e}");
}

#[test]
fn zero_mass_unknown_joint_types_and_mimic_chains() {
    let zero = two_link().replacen(r#"<mass value="1"/>"#, r#"<mass value="0"/>"#, 2);
    let e = err(&zero, &UrdfOptions::default());
    assert!(e.contains("mass"), "zero mass: {e}");
    for kind in ["planar", "teleport"] {
        let text = robot(&[link("base"), link("a"), joint("j1", kind, "base", "a", "")].concat());
        let r = std::panic::catch_unwind(|| urdf::from_str(&text, &UrdfOptions::default()));
        let e = r.expect("no panic").expect_err("rejected").to_string();
        assert!(e.contains("j1") || e.contains(kind), "joint type {kind}: {e}");
    }
    let chain = robot(
        &[
            link("base"),
            link("a"),
            link("b"),
            link("c"),
            joint("j1", "revolute", "base", "a", ""),
            joint("j2", "revolute", "a", "b", r#"<mimic joint="j1" multiplier="1"/>"#),
            joint("j3", "revolute", "b", "c", r#"<mimic joint="j2" multiplier="-1"/>"#),
        ]
        .concat(),
    );
    let e = err(&chain, &UrdfOptions::default());
    assert!(e.contains("mimics"), "{e}");
    let opts = UrdfOptions { lock: vec![("j2".into(), 0.0), ("j3".into(), 0.0)], ..Default::default() };
    assert_eq!(urdf::from_str(&chain, &opts).unwrap().dof(), 1, "locked mimic chain loads");
}

#[test]
fn toml_joint_dynamics_keys() {
    let m = toml_model::from_str(
        &TOML_OK.replace("axis = [0, 0, 1]", "axis = [0, 0, 1]\narmature = 0.2\ndamping = 1.5\nfrictionloss = 0.3"),
        "arm.toml",
    )
    .unwrap();
    let d = m.joints()[0].dynamics;
    assert_eq!((d.armature, d.damping, d.frictionloss), (0.2, 1.5, 0.3));
    let e = toml_err(&TOML_OK.replace("axis = [0, 0, 1]", "axis = [0, 0, 1]\ndamping = -1.0"));
    assert!(e.contains("joint[0] ('j1').damping") && e.contains("≥ 0"), "{e}");
    let e = toml_err(&TOML_OK.replace("axis = [0, 0, 1]", "axis = [0, 0, 1]\narmature = nan"));
    assert!(e.contains("armature") && e.contains("finite"), "{e}");
    let fixed = format!("{TOML_OK}\n[[joint]]\nname = \"tool\"\ntype = \"fixed\"\nlink = \"t\"\narmature = 0.1\n");
    let e = toml_err(&fixed);
    assert!(e.contains("joint[1] ('tool').armature") && e.contains("fixed joint"), "{e}");
    let e = toml_err(&TOML_OK.replace("axis = [0, 0, 1]", "axis = [0, 0, 1]\nfriction = 0.3"));
    assert!(e.contains("friction") && e.contains(":8:"), "unknown key: {e}");
}
