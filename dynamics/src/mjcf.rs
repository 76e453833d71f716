//! MJCF (MuJoCo XML) import: the serial chain between a base and a tip body, with MuJoCo's
//! joint armature, damping and frictionloss, actuator force limits and keyframes.
//!
//! Geometry is ignored (geoms, meshes, sites, cameras, lights, materials, contacts, sensors);
//! everything that changes `M`, `C` or `G`, or the joint friction, is read or refused by name.
//! The conventions, as MuJoCo defines them (<https://mujoco.readthedocs.io/en/stable/XMLreference.html>)
//! and as checked against the `mujoco` package's `mj_fullM` and `qfrc_bias`
//! (`tests/fixtures/make_mujoco_fixtures.py`):
//!
//! * **Frames.** A `<body>`'s `pos` and orientation place its frame in its parent's frame. A
//!   hinge joint rotates the body about `axis` (default `0 0 1`) through the point `pos`
//!   (default origin), both in the body's own frame — unlike URDF, whose joint origin *is* the
//!   child frame. A slide joint translates the body along `axis`. Several joints in one body
//!   compose in the order they appear, each axis in the frame the joints before it have moved:
//!   `X_body(q) = X_pose · Π_k [T(p_k) Rot(a_k, q_k − ref_k) T(−p_k)]`.
//! * **`ref`.** The joint value at which the body sits at its XML pose: the motion is by
//!   `q − ref` (`qpos0 = ref`), so `q`, the ranges and the keyframes are MuJoCo's `qpos`.
//! * **Orientation** of bodies, frames and inertials: at most one of `quat` (`w x y z`,
//!   normalised here as MuJoCo does), `axisangle` (`x y z angle`), `euler` (three angles about
//!   the axes of `<compiler eulerseq>`, default `xyz`; a lowercase letter is an axis that moves
//!   with the frame, an uppercase one a fixed axis), `xyaxes` (x, then y made orthogonal to
//!   it) or `zaxis` (the shortest rotation taking z there).
//! * **Angles.** `<compiler angle>` is `degree` by default (Menagerie files say `radian`); it
//!   applies to `euler`, `axisangle`, and a hinge's `range` and `ref` — not to quaternions.
//! * **Inertial.** `<inertial mass pos [orientation] diaginertia|fullinertia>`: the inertia
//!   about the centre of mass `pos`, in the inertial frame; `fullinertia` is
//!   `M11 M22 M33 M12 M13 M23`. A body without `<inertial>` would take its mass from its geoms
//!   (`inertiafromgeom="auto"`), which a geometry-free import cannot do: that is an error
//!   naming the body (a body without geoms is massless; with `inertiafromgeom="false"` every
//!   body without `<inertial>` is).
//! * **Defaults.** `<default>` classes nest (the outermost is `main`); an element's `class`
//!   picks one, a body's `childclass` sets it for the subtree, and a class inherits every
//!   attribute it does not set from its parent. Read here: `joint` and the actuator defaults
//!   (`general`, `motor`, `position`, … share one slot, as in MuJoCo).
//! * **Joint dynamics.** `armature` adds to `M_ii`; `damping` is `−d q̇`, `frictionloss` dry
//!   friction — both friction of the plant ([`crate::JointDynamics`]). A joint `stiffness`
//!   (spring) is refused.
//! * **Effort limits.** From the actuators on the joint: `|gear| · max|forcerange|` when the
//!   force is limited (`forcelimited`, or `autolimits` with a `forcerange`), else for a `<motor>`
//!   `|gear| · max|ctrlrange|` when the control is limited; several actuators add up; the joint's
//!   own `actuatorfrcrange` caps the sum.
//! * **Gravity** is `<option gravity>` (default `0 0 −9.81`, zero with
//!   `<flag gravity="disable"/>`) in the world frame, expressed in the base body's frame.
//! * **Keyframes.** `<key name qpos>`, `qpos` in the file's joint order; the chain's entries
//!   become [`Model::keyframes`].
//!
//! * **`<frame>`** elements place the bodies (and geoms) inside them by their pose, with their
//!   `childclass`.
//!
//! Free and ball joints, tendons, equality constraints, `<include>`, joint springs
//! (`stiffness`), `inertiafromgeom="true"`, mass-changing compiler options and elements a
//! serial-chain import does not know (composites, replicates, flexes, attachments) are errors
//! that name the element. Every error reads `file:line: <element name="…">: expected …`.

use crate::error::ModelError;
use crate::model::{DEFAULT_GRAVITY, JointDynamics, JointLimits, Model, Segment, SegmentJoint};
use crate::spatial::{Inertia, Mat3, Transform, Vec3, axis_angle};
use crate::urdf::UrdfOptions;
use roxmltree::{Document, Node};
use std::collections::{HashMap, HashSet};
use std::path::Path;

/// Which chain to take out of an MJCF file: the same options as for URDF (`base`, `tip` are
/// body names, `lock` joint names with their `qpos` values; `gravity` overrides the file's,
/// in the base frame; `armature` overrides the file's).
pub type MjcfOptions = UrdfOptions;

/// Loads the chain from an MJCF file. Every error names the file (and the line).
pub fn load_file(path: &Path, opts: &MjcfOptions) -> Result<Model, ModelError> {
    let origin = path.display().to_string();
    let text = std::fs::read(path)
        .map_err(|e| ModelError::new("file", format!("a readable MJCF file: {e}")).in_file(&origin))?;
    let text =
        String::from_utf8(text).map_err(|e| ModelError::new("file", format!("UTF-8 text: {e}")).in_file(&origin))?;
    from_str(&text, &origin, opts)
}

/// Attribute values with the line they were written on (an element's own, or a default's).
type Attrs<'a> = HashMap<&'a str, (&'a str, u32)>;

/// One `<default>` class: joint and actuator attributes, inherited ones merged in.
#[derive(Clone, Default)]
struct Class<'a> {
    joint: Attrs<'a>,
    actuator: Attrs<'a>,
}

/// The actuator elements of `<actuator>` (and their default slots).
const ACTUATORS: &[&str] =
    &["general", "motor", "position", "velocity", "intvelocity", "damper", "cylinder", "muscle", "adhesion"];

#[derive(Clone, Copy, PartialEq, Eq)]
enum FromGeom {
    Auto,
    True,
    False,
}

struct Ctx<'a> {
    origin: &'a str,
    doc: &'a Document<'a>,
    degrees: bool,
    eulerseq: [u8; 3],
    autolimits: bool,
    from_geom: FromGeom,
    classes: HashMap<&'a str, Class<'a>>,
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Hinge,
    Slide,
}

struct JointSpec {
    name: String,
    element: String,
    kind: Kind,
    pos: Vec3,
    axis: Vec3,
    reference: f64,
    range: Option<(f64, f64)>,
    actuator_range: Option<f64>,
    dynamics: JointDynamics,
    /// Index in the file's qpos.
    qpos: usize,
}

struct Body {
    name: String,
    element: String,
    parent: Option<usize>,
    /// ᴮX_P: parent frame → this body's frame before its joints move.
    pose: Transform,
    joints: Vec<JointSpec>,
    /// Own inertia in the body frame.
    inertia: Inertia,
    /// Whether it has an `<inertial>`.
    has_inertial: bool,
    /// Line of a geom whose mass the body would need, when it has no `<inertial>`.
    geom_mass: Option<u32>,
    children: Vec<usize>,
}

/// The element as errors name it: `<joint name="j1">` or `<joint>`.
fn element_name(n: &Node) -> String {
    match n.attribute("name") {
        Some(name) => format!("<{} name=\"{name}\">", n.tag_name().name()),
        None => format!("<{}>", n.tag_name().name()),
    }
}

impl<'a> Ctx<'a> {
    fn line(&self, n: &Node) -> u32 {
        self.doc.text_pos_at(n.range().start).row
    }
    fn err_at(&self, line: u32, element: impl Into<String>, message: impl Into<String>) -> ModelError {
        ModelError { origin: Some(format!("{}:{line}", self.origin)), element: element.into(), message: message.into() }
    }
    fn err(&self, n: &Node, message: impl Into<String>) -> ModelError {
        self.err_at(self.line(n), element_name(n), message)
    }

    /// An attribute of `n`, or of its class's defaults for this kind of element (`slot`).
    fn get(&self, n: &Node<'a, 'a>, slot: Option<&Attrs<'a>>, attr: &str) -> Option<(&'a str, u32)> {
        if let Some(v) = n.attribute(attr) {
            return Some((v, self.line(n)));
        }
        slot.and_then(|s| s.get(attr).copied())
    }

    /// `count` finite numbers (any count when `count` is 0) from an attribute's text.
    fn numbers(&self, n: &Node, attr: &str, (text, line): (&str, u32), count: usize) -> Result<Vec<f64>, ModelError> {
        let mut out = Vec::new();
        for w in text.split_whitespace() {
            match w.parse::<f64>() {
                Ok(x) if x.is_finite() => out.push(x),
                _ => {
                    return Err(self.err_at(
                        line,
                        format!("{} {attr}", element_name(n)),
                        format!("expected finite numbers, got '{w}'"),
                    ));
                }
            }
        }
        if count > 0 && out.len() != count {
            return Err(self.err_at(
                line,
                format!("{} {attr}", element_name(n)),
                format!("expected {count} numbers, got {} ('{}')", out.len(), text.trim()),
            ));
        }
        Ok(out)
    }

    fn vec3(&self, n: &Node, attr: &str, v: (&str, u32)) -> Result<Vec3, ModelError> {
        let x = self.numbers(n, attr, v, 3)?;
        Ok(Vec3::new(x[0], x[1], x[2]))
    }

    fn angle(&self, x: f64) -> f64 {
        if self.degrees { x.to_radians() } else { x }
    }

    /// The orientation of a frame (body, frame, inertial): at most one of quat, axisangle,
    /// euler, xyaxes, zaxis; the rotation matrix of the frame in its parent.
    fn orientation(&self, n: &Node) -> Result<Mat3, ModelError> {
        let given: Vec<&str> = ["quat", "axisangle", "euler", "xyaxes", "zaxis"]
            .into_iter()
            .filter(|a| n.attribute(*a).is_some())
            .collect();
        if given.len() > 1 {
            return Err(self.err(n, format!("expected at most one orientation, got {}", given.join(" and "))));
        }
        let line = self.line(n);
        let Some(&which) = given.first() else { return Ok(Mat3::identity()) };
        let v = (n.attribute(which).unwrap_or_default(), line);
        let bad = |what: &str| self.err_at(line, format!("{} {which}", element_name(n)), what.to_string());
        Ok(match which {
            "quat" => {
                let q = self.numbers(n, which, v, 4)?;
                quat_matrix(&q).ok_or_else(|| bad("expected a non-zero quaternion w x y z"))?
            }
            "axisangle" => {
                let a = self.numbers(n, which, v, 4)?;
                let axis = Vec3::new(a[0], a[1], a[2]);
                if axis.norm() < 1e-12 {
                    return Err(bad("expected a non-zero axis x y z and an angle"));
                }
                axis_angle(&axis.normalize(), self.angle(a[3]))
            }
            "euler" => {
                let e = self.numbers(n, which, v, 3)?;
                let mut r = Mat3::identity();
                for (k, &c) in self.eulerseq.iter().enumerate() {
                    let axis = match c.to_ascii_lowercase() {
                        b'x' => Vec3::x(),
                        b'y' => Vec3::y(),
                        _ => Vec3::z(),
                    };
                    let rk = axis_angle(&axis, self.angle(e[k]));
                    // Lowercase: about the moving frame's axis (post-multiply); uppercase: fixed.
                    r = if c.is_ascii_lowercase() { r * rk } else { rk * r };
                }
                r
            }
            "xyaxes" => {
                let a = self.numbers(n, which, v, 6)?;
                let x = Vec3::new(a[0], a[1], a[2]);
                let y = Vec3::new(a[3], a[4], a[5]);
                if x.norm() < 1e-12 {
                    return Err(bad("expected a non-zero x axis"));
                }
                let x = x.normalize();
                let y = y - x * x.dot(&y);
                if y.norm() < 1e-12 {
                    return Err(bad("expected a y axis not parallel to the x axis"));
                }
                let y = y.normalize();
                Mat3::from_columns(&[x, y, x.cross(&y)])
            }
            _ => {
                let z = self.vec3(n, which, v)?;
                if z.norm() < 1e-12 {
                    return Err(bad("expected a non-zero z axis"));
                }
                z_axis_matrix(&z.normalize())
            }
        })
    }

    /// `pos` and orientation of a frame-like element as ᶜX_P.
    fn pose(&self, n: &Node) -> Result<Transform, ModelError> {
        let p = match n.attribute("pos") {
            Some(v) => self.vec3(n, "pos", (v, self.line(n)))?,
            None => Vec3::zeros(),
        };
        Ok(Transform::from_pose(&self.orientation(n)?, &p))
    }
}

/// The rotation of a quaternion `w x y z` (normalised), `None` for a zero one.
fn quat_matrix(q: &[f64]) -> Option<Mat3> {
    let norm = q.iter().map(|x| x * x).sum::<f64>().sqrt();
    if !(norm > 1e-12) {
        return None;
    }
    let (w, x, y, z) = (q[0] / norm, q[1] / norm, q[2] / norm, q[3] / norm);
    Some(Mat3::new(
        1.0 - 2.0 * (y * y + z * z),
        2.0 * (x * y - w * z),
        2.0 * (x * z + w * y),
        2.0 * (x * y + w * z),
        1.0 - 2.0 * (x * x + z * z),
        2.0 * (y * z - w * x),
        2.0 * (x * z - w * y),
        2.0 * (y * z + w * x),
        1.0 - 2.0 * (x * x + y * y),
    ))
}

/// MuJoCo's `zaxis`: the rotation about `e_z × z` by the angle between them taking `e_z` to
/// the unit vector `z` (a half turn about x when `z = −e_z`).
fn z_axis_matrix(z: &Vec3) -> Mat3 {
    let c = Vec3::z().cross(z);
    let s = c.norm();
    let axis = if s < 1e-10 { Vec3::x() } else { c / s };
    axis_angle(&axis, s.atan2(z.z))
}

/// Parses MJCF text and extracts the chain selected by `opts`; `origin` names the source in
/// errors (`origin:line: element: …`). The steps: the sections and `<compiler>`/`<option>`,
/// the default classes, the body tree, the actuators' effort limits, the keyframes, the
/// locks, then the chain from base to tip as segments of [`Model::from_segments`].
pub fn from_str(text: &str, origin: &str, opts: &MjcfOptions) -> Result<Model, ModelError> {
    let doc = Document::parse(text).map_err(|e| {
        let p = e.pos();
        ModelError {
            origin: Some(format!("{origin}:{}:{}", p.row, p.col)),
            element: "<mujoco>".into(),
            message: format!("expected well-formed XML: {e}"),
        }
    })?;
    let root = doc.root_element();
    let mut cx = Ctx {
        origin,
        doc: &doc,
        degrees: true,
        eulerseq: *b"xyz",
        autolimits: true,
        from_geom: FromGeom::Auto,
        classes: HashMap::new(),
    };
    if root.tag_name().name() != "mujoco" {
        return Err(cx.err(&root, "expected the root element <mujoco>"));
    }
    let sections: Vec<Node> = root.children().filter(Node::is_element).collect();
    let gravity = read_sections(&mut cx, &sections)?;
    // Defaults: the outermost <default> is "main"; nested ones inherit.
    for s in sections.iter().filter(|s| s.has_tag_name("default")) {
        let parent = cx.classes.get("main").cloned().unwrap_or_default();
        defaults(&mut cx, s, "main", parent)?;
    }
    cx.classes.entry("main").or_default();
    let (bodies, qpos, joint_order) = body_tree(&cx, &sections)?;
    let (names, joint_body) = index_names(&bodies, origin)?;
    let mut effort: HashMap<String, f64> = HashMap::new();
    for s in sections.iter().filter(|s| s.has_tag_name("actuator")) {
        for a in s.children().filter(Node::is_element) {
            actuator(&cx, &a, &joint_body, &mut effort)?;
        }
    }
    let keys = keyframes(&cx, &sections, qpos, &joint_order)?;
    let locks = locks(opts, &bodies, &joint_body, origin)?;
    let model_name = root.attribute("model").unwrap_or("mjcf");
    let chain = Chain { bodies: &bodies, names: &names, locks: &locks, origin };
    let (base, tip) = chain.ends(opts)?;
    let g = match opts.gravity {
        Some(g) => Vec3::new(g[0], g[1], g[2]),
        None => chain.world_to_base(base)?.rot * gravity,
    };
    let segments = chain.segments(&chain.path(base, tip), tip, &effort)?;
    let model = Model::from_segments(model_name, &bodies[base].name, &segments, g).map_err(|e| e.in_file(origin))?;
    // Keyframes of the chain's joints.
    let chain_qpos: Vec<usize> = model
        .joints()
        .iter()
        .map(|j| {
            let (bi, k) = joint_body[&j.name];
            bodies[bi].joints[k].qpos
        })
        .collect();
    let keyframes = keys.into_iter().map(|(name, q)| (name, chain_qpos.iter().map(|&i| q[i]).collect())).collect();
    let model = model.with_keyframes(keyframes);
    match &opts.armature {
        Some(a) => model.with_armature(a).map_err(|e| e.in_file(origin)),
        None => Ok(model),
    }
}

/// Reads `<compiler>` into `cx` and returns `<option>`'s gravity (world frame; zero with
/// `<flag gravity="disable"/>`); refuses `<include>`, non-empty `<tendon>`/`<equality>` and
/// unknown sections.
fn read_sections(cx: &mut Ctx, sections: &[Node]) -> Result<Vec3, ModelError> {
    let mut gravity = Vec3::new(DEFAULT_GRAVITY[0], DEFAULT_GRAVITY[1], DEFAULT_GRAVITY[2]);
    for s in sections {
        match s.tag_name().name() {
            "compiler" => compiler(cx, s)?,
            "option" => {
                if let Some(g) = s.attribute("gravity") {
                    gravity = cx.vec3(s, "gravity", (g, cx.line(s)))?;
                }
                for f in s.children().filter(|c| c.has_tag_name("flag")) {
                    if f.attribute("gravity") == Some("disable") {
                        gravity = Vec3::zeros();
                    }
                }
            }
            "include" => {
                return Err(cx.err(
                    s,
                    "expected no <include> (not supported: load the included robot file itself, or inline it)",
                ));
            }
            "tendon" | "equality" => {
                if let Some(c) = s.children().find(Node::is_element) {
                    return Err(cx.err(
                        &c,
                        format!(
                            "expected no <{}> elements (tendons and equality constraints couple joints, which a serial-chain model cannot represent)",
                            s.tag_name().name()
                        ),
                    ));
                }
            }
            "default" | "worldbody" | "actuator" | "keyframe" | "asset" | "visual" | "statistic" | "size"
            | "contact" | "sensor" | "custom" | "extension" | "deformable" => {}
            other => {
                return Err(cx.err(
                    s,
                    format!("expected an MJCF section (compiler, option, default, asset, worldbody, actuator, keyframe, …), got <{other}>"),
                ));
            }
        }
    }
    Ok(gravity)
}

/// The body tree of every `<worldbody>` (body 0 is the world), with the number of qpos
/// entries and the joint names in qpos order.
fn body_tree(cx: &Ctx, sections: &[Node]) -> Result<(Vec<Body>, usize, Vec<String>), ModelError> {
    let mut bodies = vec![Body {
        name: "world".into(),
        element: "<worldbody>".into(),
        parent: None,
        pose: Transform::identity(),
        joints: Vec::new(),
        inertia: Inertia::zero(),
        has_inertial: false,
        geom_mass: None,
        children: Vec::new(),
    }];
    let mut qpos = 0usize;
    let mut joint_order: Vec<String> = Vec::new();
    for w in sections.iter().filter(|s| s.has_tag_name("worldbody")) {
        body_children(cx, w, 0, Transform::identity(), "main", &mut bodies, &mut qpos, &mut joint_order)?;
    }
    Ok((bodies, qpos, joint_order))
}

/// Body name → index, and joint name → (body, index in the body); names must be unique.
#[allow(clippy::type_complexity)] // the two indices, named in the doc
fn index_names<'b>(
    bodies: &'b [Body],
    origin: &str,
) -> Result<(HashMap<&'b str, usize>, HashMap<String, (usize, usize)>), ModelError> {
    let mut names: HashMap<&str, usize> = HashMap::new();
    for (i, b) in bodies.iter().enumerate() {
        if names.insert(b.name.as_str(), i).is_some() {
            return Err(ModelError::new(format!("body '{}'", b.name), "body names must be unique").in_file(origin));
        }
    }
    let mut joint_body: HashMap<String, (usize, usize)> = HashMap::new();
    for (bi, b) in bodies.iter().enumerate() {
        for (k, j) in b.joints.iter().enumerate() {
            if joint_body.insert(j.name.clone(), (bi, k)).is_some() {
                return Err(ModelError::new(j.element.clone(), "joint names must be unique").in_file(origin));
            }
        }
    }
    Ok((names, joint_body))
}

/// The `<key>`s of every `<keyframe>` (unnamed ones are `key<k>`), each `qpos` of `qpos`
/// values in the file's joint order `joint_order`.
fn keyframes(
    cx: &Ctx,
    sections: &[Node],
    qpos: usize,
    joint_order: &[String],
) -> Result<Vec<(String, Vec<f64>)>, ModelError> {
    let mut keys: Vec<(String, Vec<f64>)> = Vec::new();
    for s in sections.iter().filter(|s| s.has_tag_name("keyframe")) {
        for key in s.children().filter(Node::is_element) {
            if !key.has_tag_name("key") {
                return Err(cx.err(&key, "expected <key> elements in <keyframe>"));
            }
            let name = key.attribute("name").map_or_else(|| format!("key{}", keys.len()), str::to_string);
            if let Some(v) = key.attribute("qpos") {
                let q = cx.numbers(&key, "qpos", (v, cx.line(&key)), 0)?;
                if q.len() != qpos {
                    return Err(cx.err(
                        &key,
                        format!(
                            "expected qpos of {qpos} values (one per joint: {}), got {}",
                            joint_order.join(", "),
                            q.len()
                        ),
                    ));
                }
                keys.push((name, q));
            }
        }
    }
    Ok(keys)
}

/// The locked joints of `opts.lock` with their values: each a joint of the file, held at a
/// finite value inside its range.
fn locks<'o>(
    opts: &'o MjcfOptions,
    bodies: &[Body],
    joint_body: &HashMap<String, (usize, usize)>,
    origin: &str,
) -> Result<HashMap<&'o str, f64>, ModelError> {
    let mut locks: HashMap<&str, f64> = HashMap::new();
    for (name, value) in &opts.lock {
        let Some(&(bi, k)) = joint_body.get(name) else {
            return Err(
                ModelError::new(format!("--lock {name}"), "the name of a joint in the MJCF file").in_file(origin)
            );
        };
        let j = &bodies[bi].joints[k];
        if !value.is_finite() {
            return Err(ModelError::new(format!("--lock {name}"), "a finite value").in_file(origin));
        }
        if let Some((lo, hi)) = j.range
            && (*value < lo - 1e-12 || *value > hi + 1e-12)
        {
            return Err(ModelError::new(
                format!("--lock {name}={value}"),
                format!("a value inside the joint's range [{lo}, {hi}]"),
            )
            .in_file(origin));
        }
        locks.insert(name.as_str(), *value);
    }
    Ok(locks)
}

/// The moving segment of joint `j` of body `link`, whose frame so far is `cur`, and the
/// transform that remains after it: the segment's origin is `P · cur` with `P` the pose
/// `(Rot(a, −ref), p)` of a hinge or `(I, −a ref)` of a slide; `(I, −p)` remains after a hinge
/// (its rotation is about `p`), nothing after a slide. The effort limit is the actuators' sum
/// capped by the joint's `actuatorfrcrange`, none unless `> 0`.
fn joint_segment(j: &JointSpec, link: &str, cur: &Transform, effort: &HashMap<String, f64>) -> (Segment, Transform) {
    let (pre, post) = match j.kind {
        Kind::Hinge => (
            Transform::from_pose(&axis_angle(&j.axis, -j.reference), &j.pos),
            Transform::from_pose(&Mat3::identity(), &-j.pos),
        ),
        Kind::Slide => (Transform::from_pose(&Mat3::identity(), &(j.axis * -j.reference)), Transform::identity()),
    };
    let limits = JointLimits {
        position: j.range,
        velocity: None,
        effort: match (effort.get(&j.name), j.actuator_range) {
            (Some(&e), Some(c)) => Some(e.min(c)),
            (Some(&e), None) => Some(e),
            (None, c) => c,
        }
        .filter(|e| *e > 0.0),
    };
    let segment = Segment {
        joint: j.name.clone(),
        kind: match j.kind {
            Kind::Hinge => SegmentJoint::Revolute(j.axis),
            Kind::Slide => SegmentJoint::Prismatic(j.axis),
        },
        origin: pre.compose(cur),
        link: link.to_string(),
        inertia: Inertia::zero(),
        limits,
        dynamics: j.dynamics,
    };
    (segment, post)
}

/// `T(p) Rot(a, v − ref) T(−p)` (hinge) or `T(a (v − ref))` (slide) as ᴮ'X_B: the motion of a
/// joint held at `v`.
fn joint_motion(j: &JointSpec, v: f64) -> Transform {
    match j.kind {
        Kind::Hinge => {
            let r = axis_angle(&j.axis, v - j.reference);
            Transform::from_pose(&r, &(j.pos - r * j.pos))
        }
        Kind::Slide => Transform::from_pose(&Mat3::identity(), &(j.axis * (v - j.reference))),
    }
}

/// Reads `<compiler>`.
fn compiler(cx: &mut Ctx, n: &Node) -> Result<(), ModelError> {
    if let Some(a) = n.attribute("angle") {
        cx.degrees = match a {
            "degree" => true,
            "radian" => false,
            _ => return Err(cx.err(n, format!("angle: expected degree or radian, got '{a}'"))),
        };
    }
    if let Some(s) = n.attribute("eulerseq") {
        let b = s.as_bytes();
        if b.len() != 3 || !b.iter().all(|c| b"xyzXYZ".contains(c)) {
            return Err(cx.err(n, format!("eulerseq: expected three of x, y, z, X, Y, Z, got '{s}'")));
        }
        cx.eulerseq = [b[0], b[1], b[2]];
    }
    if let Some(a) = n.attribute("autolimits") {
        cx.autolimits = bool_attr(cx, n, "autolimits", a)?;
    }
    if let Some(a) = n.attribute("inertiafromgeom") {
        cx.from_geom = match a {
            "auto" => FromGeom::Auto,
            "true" => FromGeom::True,
            "false" => FromGeom::False,
            _ => return Err(cx.err(n, format!("inertiafromgeom: expected auto, true or false, got '{a}'"))),
        };
        if cx.from_geom == FromGeom::True {
            return Err(cx.err(
                n,
                "inertiafromgeom: expected auto or false (true takes every mass from the geoms, which rmc does not compute)",
            ));
        }
    }
    if let Some(a) = n.attribute("coordinate")
        && a != "local"
    {
        return Err(cx.err(n, format!("coordinate: expected local, got '{a}'")));
    }
    for attr in ["boundmass", "boundinertia", "settotalmass"] {
        if let Some(v) = n.attribute(attr)
            && v.trim().parse::<f64>().map_or(true, |x| x > 0.0)
        {
            return Err(
                cx.err(n, format!("{attr}: expected none (it changes the masses, which rmc does not do), got '{v}'"))
            );
        }
    }
    Ok(())
}

fn bool_attr(cx: &Ctx, n: &Node, attr: &str, v: &str) -> Result<bool, ModelError> {
    match v {
        "true" => Ok(true),
        "false" => Ok(false),
        _ => Err(cx.err(n, format!("{attr}: expected true or false, got '{v}'"))),
    }
}

/// Reads one `<default>` (class `name`, inheriting `parent`) and its nested classes.
fn defaults<'a>(cx: &mut Ctx<'a>, n: &Node<'a, 'a>, name: &'a str, mut class: Class<'a>) -> Result<(), ModelError> {
    let line = |c: &Node| cx.doc.text_pos_at(c.range().start).row;
    for c in n.children().filter(Node::is_element) {
        let tag = c.tag_name().name();
        let slot = if tag == "joint" {
            Some(&mut class.joint)
        } else if ACTUATORS.contains(&tag) {
            Some(&mut class.actuator)
        } else {
            None
        };
        if let Some(slot) = slot {
            let l = line(&c);
            for a in c.attributes() {
                slot.insert(a.name(), (a.value(), l));
            }
        }
    }
    if cx.classes.insert(name, class.clone()).is_some() && name != "main" {
        return Err(cx.err(n, format!("expected unique class names, '{name}' is defined twice")));
    }
    for c in n.children().filter(|c| c.has_tag_name("default")) {
        let Some(child) = c.attribute("class") else {
            return Err(cx.err(&c, "expected a class name on a nested <default>"));
        };
        defaults(cx, &c, child, class.clone())?;
    }
    Ok(())
}

/// Reads the children of a body (or of the world body, or of a `<frame>` in it, with `pre` the
/// frame's pose) into `bodies`.
#[allow(clippy::too_many_arguments)]
fn body_children<'a>(
    cx: &Ctx<'a>,
    n: &Node<'a, 'a>,
    parent: usize,
    pre: Transform,
    childclass: &'a str,
    bodies: &mut Vec<Body>,
    qpos: &mut usize,
    joint_order: &mut Vec<String>,
) -> Result<(), ModelError> {
    for c in n.children().filter(Node::is_element) {
        match c.tag_name().name() {
            "body" => {
                let class = c.attribute("childclass").unwrap_or(childclass);
                if !cx.classes.contains_key(class) {
                    return Err(cx.err(&c, format!("childclass: expected a <default> class, got '{class}'")));
                }
                let index = bodies.len();
                let name = c.attribute("name").map_or_else(|| format!("body{index}"), str::to_string);
                let pose = cx.pose(&c)?.compose(&pre);
                bodies.push(Body {
                    name,
                    element: element_name(&c),
                    parent: Some(parent),
                    pose,
                    joints: Vec::new(),
                    inertia: Inertia::zero(),
                    has_inertial: false,
                    geom_mass: None,
                    children: Vec::new(),
                });
                bodies[parent].children.push(index);
                body(cx, &c, index, class, bodies, qpos, joint_order)?;
            }
            "frame" => {
                let class = c.attribute("childclass").unwrap_or(childclass);
                let pose = cx.pose(&c)?.compose(&pre);
                if c.children()
                    .any(|k| k.has_tag_name("joint") || k.has_tag_name("freejoint") || k.has_tag_name("inertial"))
                {
                    return Err(cx.err(&c, "expected only bodies, geoms and sites in a <frame>"));
                }
                body_children(cx, &c, parent, pose, class, bodies, qpos, joint_order)?;
                if c.children().any(|k| k.has_tag_name("geom"))
                    && parent > 0
                    && cx.from_geom == FromGeom::Auto
                    && bodies[parent].geom_mass.is_none()
                {
                    bodies[parent].geom_mass = Some(cx.line(&c));
                }
            }
            _ => {}
        }
    }
    Ok(())
}

/// Reads one `<body>`'s joints, inertial and children.
#[allow(clippy::too_many_arguments)]
fn body<'a>(
    cx: &Ctx<'a>,
    n: &Node<'a, 'a>,
    index: usize,
    class: &'a str,
    bodies: &mut Vec<Body>,
    qpos: &mut usize,
    joint_order: &mut Vec<String>,
) -> Result<(), ModelError> {
    let mut inertial: Option<Inertia> = None;
    let mut geom_line = None;
    for c in n.children().filter(Node::is_element) {
        match c.tag_name().name() {
            "inertial" => {
                if inertial.is_some() {
                    return Err(cx.err(&c, "expected one <inertial> per body"));
                }
                inertial = Some(inertial_of(cx, &c)?);
            }
            "joint" => {
                let j = joint(cx, &c, class, &bodies[index].name, bodies[index].joints.len(), *qpos)?;
                *qpos += 1;
                joint_order.push(j.name.clone());
                bodies[index].joints.push(j);
            }
            "freejoint" => {
                return Err(cx.err(
                    &c,
                    "expected a hinge or slide joint (a free joint makes a floating base, which rmc does not model)",
                ));
            }
            "geom" => {
                geom_line.get_or_insert(cx.line(&c));
            }
            "body" | "frame" => {}
            "site" | "camera" | "light" | "plugin" => {}
            other => {
                return Err(cx.err(
                    &c,
                    format!("expected body, joint, inertial, geom, site, camera, light or frame in a <body>, got <{other}> (not supported)"),
                ));
            }
        }
    }
    match inertial {
        Some(i) => {
            bodies[index].inertia = i;
            bodies[index].has_inertial = true;
        }
        None => {
            if cx.from_geom == FromGeom::Auto {
                bodies[index].geom_mass = geom_line;
            }
        }
    }
    body_children(cx, n, index, Transform::identity(), class, bodies, qpos, joint_order)
}

/// `<inertial>`: the body-frame inertia.
fn inertial_of(cx: &Ctx, n: &Node) -> Result<Inertia, ModelError> {
    let line = cx.line(n);
    let mass = match n.attribute("mass") {
        Some(v) => cx.numbers(n, "mass", (v, line), 1)?[0],
        None => return Err(cx.err(n, "mass: expected a mass (kg)")),
    };
    if !(mass >= 0.0) {
        return Err(cx.err(n, format!("mass: expected a mass ≥ 0 kg, got {mass}")));
    }
    let pos = match n.attribute("pos") {
        Some(v) => cx.vec3(n, "pos", (v, line))?,
        None => return Err(cx.err(n, "pos: expected the centre of mass x y z (m)")),
    };
    let ic = match (n.attribute("diaginertia"), n.attribute("fullinertia")) {
        (Some(_), Some(_)) => return Err(cx.err(n, "expected diaginertia or fullinertia, not both")),
        (Some(v), None) => {
            let d = cx.numbers(n, "diaginertia", (v, line), 3)?;
            Mat3::from_diagonal(&Vec3::new(d[0], d[1], d[2]))
        }
        (None, Some(v)) => {
            if ["quat", "axisangle", "euler", "xyaxes", "zaxis"].iter().any(|a| n.attribute(*a).is_some()) {
                return Err(cx.err(n, "expected no orientation with fullinertia (it is given in the body frame)"));
            }
            let f = cx.numbers(n, "fullinertia", (v, line), 6)?;
            // M11 M22 M33 M12 M13 M23
            Mat3::new(f[0], f[3], f[4], f[3], f[1], f[5], f[4], f[5], f[2])
        }
        (None, None) => return Err(cx.err(n, "expected diaginertia or fullinertia (kg·m²)")),
    };
    let r = cx.orientation(n)?;
    let inertia = Inertia::from_com(mass, &pos, &(r * ic * r.transpose()));
    if mass == 0.0 {
        if ic.norm() > 0.0 {
            return Err(cx.err(n, "expected zero inertia with zero mass"));
        }
        return Ok(Inertia::zero());
    }
    inertia.check_physical(false).map_err(|m| cx.err(n, format!("expected a physical inertia: {m}")))?;
    Ok(inertia)
}

/// A `<joint>`'s attributes: its own, else its class's (`class`, or the body's childclass).
struct JointAttrs<'c, 'a> {
    cx: &'c Ctx<'a>,
    n: &'c Node<'a, 'a>,
    slot: Option<&'c Attrs<'a>>,
}

impl<'a> JointAttrs<'_, 'a> {
    /// The attribute's value and line.
    fn get(&self, a: &str) -> Option<(&'a str, u32)> {
        self.cx.get(self.n, self.slot, a)
    }

    /// A one-number attribute, if given.
    fn scalar(&self, a: &str) -> Result<Option<f64>, ModelError> {
        match self.get(a) {
            Some(v) => Ok(Some(self.cx.numbers(self.n, a, v, 1)?[0])),
            None => Ok(None),
        }
    }

    /// A `*limited` flag: `true`, `false`, or `auto` (the default: limited when `<compiler
    /// autolimits>` is on and the range is `given`).
    fn limited(&self, flag: &str, given: bool) -> Result<bool, ModelError> {
        match self.get(flag) {
            Some(("true", _)) => Ok(true),
            Some(("false", _)) => Ok(false),
            Some(("auto", _)) | None => Ok(self.cx.autolimits && given),
            Some((v, l)) => Err(self.cx.err_at(
                l,
                format!("{} {flag}", element_name(self.n)),
                format!("expected true, false or auto, got '{v}'"),
            )),
        }
    }

    /// `type`: hinge (the default) or slide; ball and free joints are refused.
    fn kind(&self) -> Result<Kind, ModelError> {
        match self.get("type").map(|v| v.0) {
            None | Some("hinge") => Ok(Kind::Hinge),
            Some("slide") => Ok(Kind::Slide),
            Some(t @ ("ball" | "free")) => Err(self.cx.err(
                self.n,
                format!("type: expected hinge or slide, got {t} (ball and free joints are not supported)"),
            )),
            Some(t) => Err(self.cx.err(self.n, format!("type: expected hinge or slide, got '{t}'"))),
        }
    }

    /// The position range `lower < upper` (in radians or metres per `to_unit`) when the
    /// joint is limited; a limited joint without a range is an error.
    fn range(&self, to_unit: impl Fn(f64) -> f64) -> Result<Option<(f64, f64)>, ModelError> {
        let (cx, n) = (self.cx, self.n);
        match self.get("range") {
            Some(v) if self.limited("limited", true)? => {
                let r = cx.numbers(n, "range", v, 2)?;
                let (lo, hi) = (to_unit(r[0]), to_unit(r[1]));
                if !(lo < hi) {
                    return Err(cx.err_at(
                        v.1,
                        format!("{} range", element_name(n)),
                        format!("expected lower < upper, got {} {}", r[0], r[1]),
                    ));
                }
                Ok(Some((lo, hi)))
            }
            Some(_) => Ok(None),
            None => {
                if self.get("limited").map(|v| v.0) == Some("true") {
                    return Err(cx.err(n, "range: expected a range for a limited joint"));
                }
                Ok(None)
            }
        }
    }

    /// Armature, damping and frictionloss (default 0, each `≥ 0`); a non-zero `stiffness`
    /// (a joint spring, not modelled) is refused.
    fn dynamics(&self) -> Result<JointDynamics, ModelError> {
        if let Some(s) = self.scalar("stiffness")?
            && s != 0.0
        {
            return Err(self
                .cx
                .err(self.n, format!("stiffness: expected 0 (a joint spring is not modelled), got {s}")));
        }
        let dynamics = JointDynamics {
            armature: self.scalar("armature")?.unwrap_or(0.0),
            damping: self.scalar("damping")?.unwrap_or(0.0),
            frictionloss: self.scalar("frictionloss")?.unwrap_or(0.0),
        };
        for (key, v) in
            [("armature", dynamics.armature), ("damping", dynamics.damping), ("frictionloss", dynamics.frictionloss)]
        {
            if v < 0.0 {
                return Err(self.cx.err(self.n, format!("{key}: expected a value ≥ 0, got {v}")));
            }
        }
        Ok(dynamics)
    }
}

/// The `<joint>` number `k` of `body` (`qpos` its index in the file's qpos): kind, axis
/// (normalised, default z), pos, `ref` and range (degrees converted for a hinge), the
/// actuator force range `max |actuatorfrcrange|`, and the joint dynamics.
fn joint<'a>(
    cx: &Ctx<'a>,
    n: &Node<'a, 'a>,
    childclass: &'a str,
    body: &str,
    k: usize,
    qpos: usize,
) -> Result<JointSpec, ModelError> {
    let class = n.attribute("class").unwrap_or(childclass);
    let Some(cls) = cx.classes.get(class) else {
        return Err(cx.err(n, format!("class: expected a <default> class, got '{class}'")));
    };
    let at = JointAttrs { cx, n, slot: Some(&cls.joint) };
    let kind = at.kind()?;
    let name = n.attribute("name").map_or_else(|| format!("{body}_joint{k}"), str::to_string);
    let axis = match at.get("axis") {
        Some(v) => cx.vec3(n, "axis", v)?,
        None => Vec3::z(),
    };
    if axis.norm() < 1e-12 {
        return Err(cx.err(n, "axis: expected a non-zero axis x y z"));
    }
    let pos = match at.get("pos") {
        Some(v) => cx.vec3(n, "pos", v)?,
        None => Vec3::zeros(),
    };
    let to_unit = |x: f64| if kind == Kind::Hinge { cx.angle(x) } else { x };
    let reference = to_unit(at.scalar("ref")?.unwrap_or(0.0));
    let range = at.range(to_unit)?;
    let actuator_range = match at.get("actuatorfrcrange") {
        Some(v) if at.limited("actuatorfrclimited", true)? => {
            let r = cx.numbers(n, "actuatorfrcrange", v, 2)?;
            Some(r[0].abs().max(r[1].abs()))
        }
        _ => None,
    };
    let dynamics = at.dynamics()?;
    Ok(JointSpec {
        element: element_name(n),
        name,
        kind,
        pos,
        axis: axis.normalize(),
        reference,
        range,
        actuator_range,
        dynamics,
        qpos,
    })
}

/// One actuator: adds its force bound to its joint's effort limit.
fn actuator(
    cx: &Ctx,
    n: &Node,
    joints: &HashMap<String, (usize, usize)>,
    effort: &mut HashMap<String, f64>,
) -> Result<(), ModelError> {
    let tag = n.tag_name().name();
    if tag == "plugin" {
        return Ok(());
    }
    if !ACTUATORS.contains(&tag) {
        return Err(cx.err(n, format!("expected an actuator ({}), got <{tag}>", ACTUATORS.join(", "))));
    }
    let class = n.attribute("class").unwrap_or("main");
    let Some(cls) = cx.classes.get(class) else {
        return Err(cx.err(n, format!("class: expected a <default> class, got '{class}'")));
    };
    let slot = Some(&cls.actuator);
    let get = |a: &str| cx.get(n, slot, a);
    let joint = match (n.attribute("joint"), n.attribute("jointinparent")) {
        (Some(j), _) | (None, Some(j)) => j,
        (None, None) => {
            if n.attribute("tendon").is_some() {
                return Err(cx.err(n, "expected a joint transmission (tendons are not supported)"));
            }
            return Ok(()); // site or body transmissions exert no joint torque of their own
        }
    };
    if !joints.contains_key(joint) {
        return Err(cx.err(n, format!("joint: expected the name of a joint, got '{joint}'")));
    }
    let gear = match get("gear") {
        Some(v) => cx.numbers(n, "gear", v, 0)?.first().copied().unwrap_or(1.0),
        None => 1.0,
    };
    let limited = |flag: &str, range: &str| -> Result<Option<f64>, ModelError> {
        let Some(v) = get(range) else { return Ok(None) };
        let on = match get(flag).map(|f| f.0) {
            Some("true") => true,
            Some("false") => false,
            _ => cx.autolimits,
        };
        if !on {
            return Ok(None);
        }
        let r = cx.numbers(n, range, v, 2)?;
        Ok(Some(r[0].abs().max(r[1].abs()) * gear.abs()))
    };
    let bound = match limited("forcelimited", "forcerange")? {
        Some(f) => Some(f),
        None if tag == "motor" => limited("ctrllimited", "ctrlrange")?,
        None => None,
    };
    if let Some(b) = bound {
        *effort.entry(joint.to_string()).or_insert(0.0) += b;
    }
    Ok(())
}

/// The body tree and the chain through it.
struct Chain<'a> {
    bodies: &'a [Body],
    names: &'a HashMap<&'a str, usize>,
    locks: &'a HashMap<&'a str, f64>,
    origin: &'a str,
}

impl Chain<'_> {
    /// `ᵇX_W`: world → base transform, the product of the rigid poses from the world down
    /// to `base` (the base must be welded to the world; gravity is expressed through it).
    fn world_to_base(&self, base: usize) -> Result<Transform, ModelError> {
        let mut x_world_base = Transform::identity();
        let mut up = Vec::new();
        let mut b = base;
        while let Some(p) = self.bodies[b].parent {
            up.push(b);
            b = p;
        }
        for &b in up.iter().rev() {
            x_world_base = self.rigid_transform(b, "base", base)?.compose(&x_world_base);
        }
        Ok(x_world_base)
    }

    /// The segments of the chain along `path` (base to `tip`): every moving joint, a weld per
    /// body without one, a tip frame where the tip body's frame is not its last joint's.
    /// `effort` holds the actuators' limits by joint name.
    fn segments(&self, path: &[usize], tip: usize, effort: &HashMap<String, f64>) -> Result<Vec<Segment>, ModelError> {
        let on_path: HashSet<usize> = path.iter().copied().collect();
        let mut segments: Vec<Segment> = Vec::new();
        // ˢX_P: from the last segment's frame to the frame of the body whose children come next.
        let mut offset = Transform::identity();
        for &bi in path {
            let b = &self.bodies[bi];
            // Before the first moving joint everything is welded to the base and carries no dynamics.
            let moves =
                segments.iter().any(|s| s.kind != SegmentJoint::Fixed) || b.joints.iter().any(|j| self.moving(j));
            let inertia = if moves { self.rigid_inertia(bi, &on_path, tip)? } else { Inertia::zero() };
            let mut cur = b.pose.compose(&offset);
            let mut last_moving: Option<usize> = None;
            for j in &b.joints {
                if let Some(&v) = self.locks.get(j.name.as_str()) {
                    cur = joint_motion(j, v).compose(&cur);
                    continue;
                }
                let (segment, post) = joint_segment(j, &b.name, &cur, effort);
                segments.push(segment);
                last_moving = Some(segments.len() - 1);
                cur = post;
            }
            let fixed = |joint: String, origin: Transform, inertia: Inertia| Segment {
                joint,
                kind: SegmentJoint::Fixed,
                origin,
                link: b.name.clone(),
                inertia,
                limits: JointLimits::default(),
                dynamics: JointDynamics::default(),
            };
            match last_moving {
                Some(k) => {
                    segments[k].inertia = inertia.expressed_in_parent(&cur);
                    if bi == tip && cur != Transform::identity() {
                        // The tip frame is the body's frame, not the last joint's.
                        segments.push(fixed(format!("{}_frame", b.name), cur, Inertia::zero()));
                    }
                    offset = cur;
                }
                None => {
                    segments.push(fixed(format!("{}_weld", b.name), cur, inertia));
                    offset = Transform::identity();
                }
            }
        }
        Ok(segments)
    }

    fn moving(&self, j: &JointSpec) -> bool {
        !self.locks.contains_key(j.name.as_str())
    }
    fn find(&self, what: &str, name: &str) -> Result<usize, ModelError> {
        self.names.get(name).copied().ok_or_else(|| {
            ModelError::new(format!("{what} body '{name}'"), "the name of a body in the MJCF file").in_file(self.origin)
        })
    }
    /// The bodies from below `base` down to `tip`.
    fn path(&self, base: usize, tip: usize) -> Vec<usize> {
        let mut p = Vec::new();
        let mut b = tip;
        while b != base {
            p.push(b);
            match self.bodies[b].parent {
                Some(x) => b = x,
                None => break,
            }
        }
        p.reverse();
        p
    }
    fn below(&self, base: usize, b: usize) -> bool {
        let mut x = Some(b);
        while let Some(i) = x {
            if i == base {
                return true;
            }
            x = self.bodies[i].parent;
        }
        false
    }
    /// The base and tip bodies: given, or the world and the single leaf (or the end of the only
    /// moving branch).
    fn ends(&self, opts: &MjcfOptions) -> Result<(usize, usize), ModelError> {
        let base = match &opts.base {
            Some(b) => self.find("base", b)?,
            None => 0,
        };
        let tip = match &opts.tip {
            Some(t) => {
                let t = self.find("tip", t)?;
                if t == base || !self.below(base, t) {
                    return Err(ModelError::new(
                        format!("tip body '{}'", self.bodies[t].name),
                        format!("a body below the base body '{}'", self.bodies[base].name),
                    )
                    .in_file(self.origin));
                }
                t
            }
            None => {
                let under: Vec<usize> = (0..self.bodies.len()).filter(|&b| b != base && self.below(base, b)).collect();
                let leaves: Vec<usize> =
                    under.iter().copied().filter(|&b| self.bodies[b].children.is_empty()).collect();
                let moving: Vec<usize> =
                    under.iter().copied().filter(|&b| self.bodies[b].joints.iter().any(|j| self.moving(j))).collect();
                if moving.is_empty() {
                    return Err(ModelError::new(
                        format!("tree under '{}'", self.bodies[base].name),
                        "at least one moving (hinge or slide) joint that is not locked",
                    )
                    .in_file(self.origin));
                }
                if let [leaf] = leaves.as_slice() {
                    *leaf
                } else {
                    let deepest = moving.iter().copied().find(|&m| moving.iter().all(|&o| self.below(o, m)));
                    match deepest {
                        Some(m) => m,
                        None => {
                            let names: Vec<&str> = leaves.iter().map(|&l| self.bodies[l].name.as_str()).collect();
                            return Err(ModelError::new(
                                format!("tree under '{}'", self.bodies[base].name),
                                format!(
                                    "moving joints on a single branch, but it splits into branches ending at {}; choose one with --tip, or --lock the others",
                                    names.join(", ")
                                ),
                            )
                            .in_file(self.origin));
                        }
                    }
                }
            }
        };
        Ok((base, tip))
    }
    /// ᴮX_P of a body that must not move (every joint locked): its pose and locked motions.
    fn rigid_transform(&self, b: usize, role: &str, of: usize) -> Result<Transform, ModelError> {
        let body = &self.bodies[b];
        let mut x = body.pose;
        for j in &body.joints {
            match self.locks.get(j.name.as_str()) {
                Some(&v) => x = joint_motion(j, v).compose(&x),
                None => {
                    return Err(ModelError::new(
                        j.element.clone(),
                        format!(
                            "a fixed or locked joint between the world and the {role} body '{}', but it moves: --lock {}=VALUE or choose another --{role}",
                            self.bodies[of].name, j.name
                        ),
                    )
                    .in_file(self.origin));
                }
            }
        }
        Ok(x)
    }
    /// A body's inertia plus that of everything rigidly attached to it off the chain, in its
    /// frame (after its own joints).
    fn rigid_inertia(&self, b: usize, on_path: &HashSet<usize>, tip: usize) -> Result<Inertia, ModelError> {
        let body = &self.bodies[b];
        if let Some(line) = body.geom_mass.filter(|_| !body.has_inertial) {
            return Err(ModelError {
                origin: Some(format!("{}:{line}", self.origin)),
                element: body.element.clone(),
                message: "expected an <inertial> (its mass would come from its geoms, which rmc does not compute: add an <inertial>, or set <compiler inertiafromgeom=\"false\"> if they are massless)".into(),
            });
        }
        let mut total = body.inertia;
        for &c in &body.children {
            if on_path.contains(&c) {
                continue;
            }
            let x = self.rigid_transform(c, "tip", tip).map_err(|e| {
                if e.message.contains("it moves") {
                    let mut e = e;
                    e.message = format!(
                        "a fixed or locked joint off the chain (it moves the body '{}' hanging from '{}'): --lock it or choose another --tip",
                        self.bodies[c].name, body.name
                    );
                    e
                } else {
                    e
                }
            })?;
            total += self.rigid_inertia(c, on_path, tip)?.expressed_in_parent(&x);
        }
        Ok(total)
    }
}
