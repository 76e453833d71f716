//! rmc's own TOML model format: a serial chain written out joint by joint.
//!
//! ```toml
//! name = "two-link"
//! base = "base"                 # optional, default "base"
//! gravity = [0.0, 0.0, -9.81]   # optional, m/s² in the base frame
//!
//! [[joint]]
//! name = "shoulder"
//! type = "revolute"             # revolute | prismatic | fixed
//! link = "upper_arm"            # the link this joint moves
//! xyz = [0.0, 0.0, 0.1]         # joint origin in the previous link's frame (m), default 0
//! rpy = [0.0, 0.0, 0.0]         # URDF roll-pitch-yaw (rad), default 0; or `rotation` (3×3 rows)
//! axis = [0.0, 0.0, 1.0]        # required for revolute and prismatic joints
//! limits = { lower = -3.1, upper = 3.1, velocity = 2.0, effort = 50.0 }   # all optional
//! inertial = { mass = 1.0, com = [0.5, 0.0, 0.0], inertia = { ixx = 0.01, iyy = 0.1, izz = 0.1 } }
//! armature = 0.1                # reflected rotor inertia (kg·m², kg if prismatic), default 0
//! damping = 1.0                 # viscous friction −damping·q̇ (N·m·s/rad), default 0
//! frictionloss = 0.5            # dry friction level (N·m), default 0
//! ```
//!
//! `inertia` is about the centre of mass in the link frame (`ixy`, `ixz`, `iyz` default to 0);
//! a fixed joint's link is merged into the body before it. `armature` adds to `M_ii` (as in
//! MuJoCo and Pinocchio); `damping` and `frictionloss` are friction the plant applies (see
//! [`crate::JointDynamics`]); all three must be ≥ 0 and are refused on a fixed joint.
//! Unknown keys are errors.

use crate::error::ModelError;
use crate::model::{JointDynamics, JointKind, JointLimits, Model, Segment, SegmentJoint};
use crate::spatial::{Inertia, Mat3, Transform, Vec3, rpy};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::Path;

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    name: String,
    #[serde(default = "default_base")]
    base: String,
    #[serde(default)]
    gravity: Option<[f64; 3]>,
    #[serde(rename = "joint")]
    joints: Vec<JointEntry>,
}

fn default_base() -> String {
    "base".into()
}

#[derive(Debug, Deserialize, Serialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
enum JointType {
    Revolute,
    Prismatic,
    Fixed,
}

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct JointEntry {
    name: String,
    #[serde(rename = "type")]
    kind: JointType,
    link: String,
    #[serde(default)]
    xyz: [f64; 3],
    #[serde(default)]
    rpy: Option<[f64; 3]>,
    #[serde(default)]
    rotation: Option<[[f64; 3]; 3]>,
    #[serde(default)]
    axis: Option<[f64; 3]>,
    #[serde(default)]
    limits: Option<LimitsEntry>,
    #[serde(default)]
    inertial: Option<InertialEntry>,
    #[serde(default)]
    armature: Option<f64>,
    #[serde(default)]
    damping: Option<f64>,
    #[serde(default)]
    frictionloss: Option<f64>,
}

#[derive(Debug, Deserialize, Serialize, Default)]
#[serde(deny_unknown_fields)]
struct LimitsEntry {
    #[serde(default)]
    lower: Option<f64>,
    #[serde(default)]
    upper: Option<f64>,
    #[serde(default)]
    velocity: Option<f64>,
    #[serde(default)]
    effort: Option<f64>,
}

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct InertialEntry {
    mass: f64,
    #[serde(default)]
    com: [f64; 3],
    inertia: InertiaEntry,
}

#[derive(Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct InertiaEntry {
    ixx: f64,
    iyy: f64,
    izz: f64,
    #[serde(default)]
    ixy: f64,
    #[serde(default)]
    ixz: f64,
    #[serde(default)]
    iyz: f64,
}

/// A TOML document that failed to parse or to match its schema, located as precisely as toml
/// allows: `origin:line:column: key.path: message`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TomlError {
    /// The file (or other origin) of the text.
    pub origin: String,
    /// 1-based line and column, where known.
    pub position: Option<(usize, usize)>,
    /// Dotted key path of the offending value (`joint[2].axis`), where known.
    pub path: String,
    /// What was expected.
    pub message: String,
}

impl std::fmt::Display for TomlError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.origin)?;
        if let Some((l, c)) = self.position {
            write!(f, ":{l}:{c}")?;
        }
        if !self.path.is_empty() && self.path != "." {
            write!(f, ": {}", self.path)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for TomlError {}

/// 1-based (line, column) of a byte offset.
pub fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let offset = offset.min(text.len());
    let before = &text.as_bytes()[..offset];
    let line = before.iter().filter(|&&b| b == b'\n').count() + 1;
    let line_start = before.iter().rposition(|&b| b == b'\n').map_or(0, |p| p + 1);
    let col = String::from_utf8_lossy(&before[line_start..]).chars().count() + 1;
    (line, col)
}

/// Deserializes TOML text into `T`, with errors that name the origin, line, column and key path.
pub fn parse_toml<T: DeserializeOwned>(text: &str, origin: &str) -> Result<T, TomlError> {
    let de = toml::Deserializer::new(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        // Some syntax errors (a control character in a comment) carry no message of their
        // own: fall back to the last line of the full report, then to a plain statement.
        let mut message = inner.message().trim().to_string();
        if message.is_empty() {
            let full = inner.to_string();
            message = full
                .lines()
                .map(str::trim)
                .rfind(|l| {
                    let excerpt = l.split_once('|').is_some_and(|(n, _)| n.trim().chars().all(|c| c.is_ascii_digit()));
                    !l.is_empty() && !excerpt && !l.starts_with("TOML parse error") && !l.starts_with('^')
                })
                .unwrap_or("")
                .to_string();
        }
        if message.is_empty() {
            message = "valid TOML (malformed syntax or a control character here)".into();
        }
        TomlError { origin: origin.to_string(), position: inner.span().map(|s| line_col(text, s.start)), path, message }
    })
}

/// Loads a TOML model file.
pub fn load_file(path: &Path) -> Result<Model, ModelError> {
    let origin = path.display().to_string();
    let text = std::fs::read(path)
        .map_err(|e| ModelError::new("file", format!("a readable TOML model file: {e}")).in_file(&origin))?;
    let text =
        String::from_utf8(text).map_err(|e| ModelError::new("file", format!("UTF-8 text: {e}")).in_file(&origin))?;
    from_str(&text, &origin)
}

/// Parses a TOML model; `origin` names the source in errors.
pub fn from_str(text: &str, origin: &str) -> Result<Model, ModelError> {
    let file: ModelFile = parse_toml(text, origin).map_err(|e| ModelError {
        origin: Some(match e.position {
            Some((l, c)) => format!("{origin}:{l}:{c}"),
            None => origin.to_string(),
        }),
        element: if e.path.is_empty() || e.path == "." { "document".into() } else { e.path },
        message: e.message,
    })?;
    build(&file).map_err(|e| e.in_file(origin))
}

fn vec3(v: &[f64; 3]) -> Vec3 {
    Vec3::new(v[0], v[1], v[2])
}

fn build(file: &ModelFile) -> Result<Model, ModelError> {
    let mut segments = Vec::with_capacity(file.joints.len());
    for (k, j) in file.joints.iter().enumerate() {
        let element = |key: &str| format!("joint[{k}] ('{}').{key}", j.name);
        let rotation = match (&j.rpy, &j.rotation) {
            (Some(_), Some(_)) => return Err(ModelError::new(element("rotation"), "either rpy or rotation, not both")),
            (Some(a), None) => rpy(a[0], a[1], a[2]),
            (None, Some(r)) => {
                let m = Mat3::new(r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2]);
                if (m.transpose() * m - Mat3::identity()).norm() > 1e-9 || (m.determinant() - 1.0).abs() > 1e-9 {
                    return Err(ModelError::new(
                        element("rotation"),
                        "a proper rotation matrix (orthonormal, det = +1)",
                    ));
                }
                m
            }
            (None, None) => Mat3::identity(),
        };
        let kind = match (j.kind, j.axis) {
            (JointType::Fixed, _) => SegmentJoint::Fixed,
            (_, None) => return Err(ModelError::new(element("axis"), "an axis [x, y, z] for a moving joint")),
            (JointType::Revolute, Some(a)) => SegmentJoint::Revolute(vec3(&a)),
            (JointType::Prismatic, Some(a)) => SegmentJoint::Prismatic(vec3(&a)),
        };
        let inertia = match &j.inertial {
            None => Inertia::zero(),
            Some(i) => {
                let t = &i.inertia;
                let ic = Mat3::new(t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz);
                let inertia = Inertia::from_com(i.mass, &vec3(&i.com), &ic);
                inertia
                    .check_physical(j.kind == JointType::Fixed)
                    .map_err(|m| ModelError::new(element("inertial"), m))?;
                inertia
            }
        };
        let l = j.limits.as_ref();
        let position = match (l.and_then(|l| l.lower), l.and_then(|l| l.upper)) {
            (Some(lo), Some(hi)) => Some((lo, hi)),
            (None, None) => None,
            _ => return Err(ModelError::new(element("limits"), "both lower and upper, or neither")),
        };
        if j.kind == JointType::Fixed
            && let Some((key, _)) = [("armature", j.armature), ("damping", j.damping), ("frictionloss", j.frictionloss)]
                .into_iter()
                .find(|(_, v)| v.is_some())
        {
            return Err(ModelError::new(element(key), "no armature, damping or frictionloss on a fixed joint"));
        }
        let dynamics = JointDynamics {
            armature: j.armature.unwrap_or(0.0),
            damping: j.damping.unwrap_or(0.0),
            frictionloss: j.frictionloss.unwrap_or(0.0),
        };
        for (key, v) in
            [("armature", dynamics.armature), ("damping", dynamics.damping), ("frictionloss", dynamics.frictionloss)]
        {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(ModelError::new(element(key), format!("a finite value ≥ 0, got {v}")));
            }
        }
        segments.push(Segment {
            joint: j.name.clone(),
            kind,
            origin: Transform::from_pose(&rotation, &vec3(&j.xyz)),
            link: j.link.clone(),
            inertia,
            limits: JointLimits { position, velocity: l.and_then(|l| l.velocity), effort: l.and_then(|l| l.effort) },
            dynamics,
        });
    }
    let g = file.gravity.unwrap_or(crate::model::DEFAULT_GRAVITY);
    Model::from_segments(&file.name, &file.base, &segments, vec3(&g))
}

/// URDF roll-pitch-yaw of a rotation matrix, when it reproduces the matrix to 1e-15.
fn to_rpy(r: &Mat3) -> Option<[f64; 3]> {
    let pitch = (-r[(2, 0)]).atan2((r[(0, 0)].powi(2) + r[(1, 0)].powi(2)).sqrt());
    let roll = r[(2, 1)].atan2(r[(2, 2)]);
    let yaw = r[(1, 0)].atan2(r[(0, 0)]);
    ((rpy(roll, pitch, yaw) - r).norm() < 1e-15).then_some([roll, pitch, yaw])
}

fn fmt_vec(v: &Vec3) -> String {
    format!("[{:?}, {:?}, {:?}]", v.x, v.y, v.z)
}

fn write_origin(out: &mut String, x: &Transform) {
    let (r, p) = x.pose();
    if p.norm() > 0.0 {
        let _ = writeln!(out, "xyz = {}", fmt_vec(&p));
    }
    if (r - Mat3::identity()).norm() > 0.0 {
        match to_rpy(&r) {
            Some(a) => {
                let _ = writeln!(out, "rpy = [{:?}, {:?}, {:?}]", a[0], a[1], a[2]);
            }
            None => {
                let row = |i: usize| format!("[{:?}, {:?}, {:?}]", r[(i, 0)], r[(i, 1)], r[(i, 2)]);
                let _ = writeln!(out, "rotation = [{}, {}, {}]", row(0), row(1), row(2));
            }
        }
    }
}

/// Writes a model in this format (fixed joints already merged; the tip frame, if it differs
/// from the last body's, as a trailing massless fixed joint). `from_str(to_toml(m))` gives `m`
/// back to rounding.
pub fn to_toml(model: &Model) -> String {
    let mut out = String::new();
    let g = model.gravity();
    let _ = writeln!(out, "name = {:?}\nbase = {:?}\ngravity = {}", model.name(), model.base_link(), fmt_vec(&g));
    for (j, link) in model.joints().iter().zip(model.links()) {
        let _ = writeln!(out, "\n[[joint]]\nname = {:?}", j.name);
        let kind = if j.kind == JointKind::Revolute { "revolute" } else { "prismatic" };
        let _ = writeln!(out, "type = \"{kind}\"\nlink = {:?}", j.link);
        write_origin(&mut out, &j.origin);
        let _ = writeln!(out, "axis = {}", fmt_vec(&j.axis));
        let mut lim = Vec::new();
        if let Some((lo, hi)) = j.limits.position {
            lim.push(format!("lower = {lo:?}, upper = {hi:?}"));
        }
        if let Some(v) = j.limits.velocity {
            lim.push(format!("velocity = {v:?}"));
        }
        if let Some(e) = j.limits.effort {
            lim.push(format!("effort = {e:?}"));
        }
        if !lim.is_empty() {
            let _ = writeln!(out, "limits = {{ {} }}", lim.join(", "));
        }
        let c = link.com();
        let i = link.inertia_about_com();
        let _ = writeln!(
            out,
            "inertial = {{ mass = {:?}, com = {}, inertia = {{ ixx = {:?}, iyy = {:?}, izz = {:?}, ixy = {:?}, ixz = {:?}, iyz = {:?} }} }}",
            link.mass,
            fmt_vec(&c),
            i[(0, 0)],
            i[(1, 1)],
            i[(2, 2)],
            i[(0, 1)],
            i[(0, 2)],
            i[(1, 2)]
        );
        let d = &j.dynamics;
        for (key, v) in [("armature", d.armature), ("damping", d.damping), ("frictionloss", d.frictionloss)] {
            if v != 0.0 {
                let _ = writeln!(out, "{key} = {v:?}");
            }
        }
    }
    let tip = model.tip_transform();
    if *tip != Transform::identity() || model.tip_link() != model.joints().last().map_or("", |j| j.link.as_str()) {
        let _ = writeln!(
            out,
            "\n[[joint]]\nname = \"{}_fixed\"\ntype = \"fixed\"\nlink = {:?}",
            model.tip_link(),
            model.tip_link()
        );
        write_origin(&mut out, tip);
    }
    out
}
