//! The immutable robot model: a serial chain of 1-DOF joints (revolute or prismatic) from a
//! fixed base, each moving a rigid body whose inertia already includes every link rigidly
//! attached to it (fixed joints are merged at load time), with each joint's armature, damping
//! and frictionloss ([`JointDynamics`]). Several consecutive joints may move the same link (an
//! MJCF body with several joints): the bodies between them are massless frames.

use crate::aligned::{AlignedJoint, snap_signed_permutation};
use crate::error::ModelError;
use crate::spatial::{Inertia, Mat3, Motion, Transform, Vec3, axis_angle, cross, mul_mm, mul_mtv};
use nalgebra::{SMatrix, SVector};

/// Largest number of moving joints a model may have. Every fixed-capacity buffer in rmc is
/// sized by it.
pub const MAX_JOINTS: usize = 16;
/// Longest robot name (it becomes part of shared-memory file names, so the IPC layer and the
/// scenario's validation both apply this rule).
pub const MAX_ROBOT_NAME: usize = 48;

/// Checks a robot name: 1 to [`MAX_ROBOT_NAME`] characters of `[A-Za-z0-9_-]`.
pub fn validate_robot_name(name: &str) -> Result<(), &'static str> {
    if name.is_empty() || name.len() > MAX_ROBOT_NAME {
        return Err("1 to 48 characters");
    }
    if !name.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-') {
        return Err("only letters, digits, '_' and '-'");
    }
    Ok(())
}

/// Number of standard inertial parameters per rigid body.
pub const PARAMS_PER_BODY: usize = 10;

/// A joint-space vector (entries past the model's joint count are zero and ignored).
pub type JointVector = SVector<f64, MAX_JOINTS>;
/// A joint-space matrix (only the top-left n×n block is meaningful).
pub type JointMatrix = SMatrix<f64, MAX_JOINTS, MAX_JOINTS>;

/// Builds a [`JointVector`] from the first `values.len()` entries (at most [`MAX_JOINTS`]).
pub fn joint_vector(values: &[f64]) -> JointVector {
    let mut v = JointVector::zeros();
    for (dst, src) in v.iter_mut().zip(values) {
        *dst = *src;
    }
    v
}

/// The kind of a moving joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    /// Rotation about the joint axis (rad).
    Revolute,
    /// Translation along the joint axis (m).
    Prismatic,
}

/// Joint limits as far as they are known.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointLimits {
    /// `(lower, upper)` position limits (rad or m).
    pub position: Option<(f64, f64)>,
    /// Velocity limit (rad/s or m/s), symmetric.
    pub velocity: Option<f64>,
    /// Effort limit (N·m or N), symmetric.
    pub effort: Option<f64>,
}

/// The per-joint drive and friction parameters of a moving joint, as MuJoCo and Pinocchio
/// model them.
///
/// * `armature` (kg·m² for a revolute joint, kg for a prismatic one): the rotor inertia of the
///   drive reflected through its gear, `a = I_rotor · N²`. It adds to the diagonal of the
///   joint-space inertia, `M_ii += a_i` (MuJoCo's `dof_armature`, Pinocchio's
///   `model.armature`), so it is part of `M` and of the parameter vector Θ.
/// * `damping` (N·m·s/rad or N·s/m): viscous friction `τ_i = −damping · q̇_i` (MuJoCo's
///   `dof_damping`, applied in `qfrc_passive`, not in `qfrc_bias`).
/// * `frictionloss` (N·m or N): dry (Coulomb) friction of magnitude `frictionloss` (MuJoCo's
///   `dof_frictionloss`, solved there as a constraint; the plant applies it as the smooth
///   `−frictionloss · tanh(q̇_i / ε)`).
///
/// Damping and frictionloss are not part of `M`, `C` or `G`: the dynamics algorithms ignore
/// them, the plant applies them as friction, and the certificate bounds them.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointDynamics {
    /// Reflected rotor inertia (kg·m² or kg), ≥ 0.
    pub armature: f64,
    /// Viscous damping coefficient (N·m·s/rad or N·s/m), ≥ 0.
    pub damping: f64,
    /// Dry-friction level (N·m or N), ≥ 0.
    pub frictionloss: f64,
}

impl JointDynamics {
    /// Checks that every coefficient is finite and ≥ 0, naming the joint otherwise.
    pub fn check(&self, joint: &str) -> Result<(), ModelError> {
        for (key, v, unit) in [
            ("armature", self.armature, "kg·m² or kg"),
            ("damping", self.damping, "N·m·s/rad or N·s/m"),
            ("frictionloss", self.frictionloss, "N·m or N"),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(ModelError::new(
                    format!("joint '{joint}' {key}"),
                    format!("a finite value ≥ 0 {unit}, got {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// One moving joint and the body it moves.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// Joint name (from the model file).
    pub name: String,
    /// Name of the link this joint moves.
    pub link: String,
    /// Revolute or prismatic.
    pub kind: JointKind,
    /// Unit axis in the joint (child body) frame.
    pub axis: Vec3,
    /// `X_T`: from the parent body frame to the joint frame at `q = 0`.
    pub origin: Transform,
    /// Limits, where known.
    pub limits: JointLimits,
    /// Armature, damping and frictionloss.
    pub dynamics: JointDynamics,
}

impl Joint {
    /// `ⁱX_λ(q) = X_J(q) X_T`: revolute `E = Rot(a, q)ᵀ E_T`, `r = r_T`; prismatic `E = E_T`,
    /// `r = r_T + E_Tᵀ a q`.
    #[inline]
    pub fn transform(&self, q: f64) -> Transform {
        match self.kind {
            JointKind::Revolute => {
                Transform { rot: rotate_rows(&self.axis, q, &self.origin.rot), trans: self.origin.trans }
            }
            JointKind::Prismatic => {
                Transform { rot: self.origin.rot, trans: self.origin.trans + mul_mtv(&self.origin.rot, &self.axis) * q }
            }
        }
    }
    /// `⁰S = ⁰X_i S` given `x0 = ⁱX_0`: revolute `(Eᵀa, r × Eᵀa)`, prismatic `(0, Eᵀa)`.
    #[inline]
    pub fn subspace_in_base(&self, x0: &Transform) -> Motion {
        let a = mul_mtv(&x0.rot, &self.axis);
        match self.kind {
            JointKind::Revolute => Motion { ang: a, lin: cross(&x0.trans, &a) },
            JointKind::Prismatic => Motion { ang: Vec3::zeros(), lin: a },
        }
    }
    /// The motion subspace `S` in the child frame: `(a, 0)` revolute, `(0, a)` prismatic.
    #[inline]
    pub fn motion_subspace(&self) -> Motion {
        match self.kind {
            JointKind::Revolute => Motion { ang: self.axis, lin: Vec3::zeros() },
            JointKind::Prismatic => Motion { ang: Vec3::zeros(), lin: self.axis },
        }
    }
}

/// `Rot(a, q)ᵀ E`, with the rows of `E` mixed directly for the coordinate axes (the common case
/// in URDFs) and Rodrigues' formula otherwise.
#[inline]
fn rotate_rows(axis: &Vec3, q: f64, e: &Mat3) -> Mat3 {
    let plane = coordinate_plane(axis);
    if plane.is_none() {
        return mul_mm(&axis_angle(axis, -q), e);
    }
    let (s, c) = crate::trig::sin_cos(q);
    // Rows a, b of E become (c·row_a + s·row_b, c·row_b − s·row_a); the third row is kept.
    let mix = |a: usize, b: usize| {
        let mut m = *e;
        for k in 0..3 {
            let (ra, rb) = (e[(a, k)], e[(b, k)]);
            m[(a, k)] = c * ra + s * rb;
            m[(b, k)] = c * rb - s * ra;
        }
        m
    };
    // One arm per plane, so that each mix is compiled with constant rows (a shared
    // `mix(a, b)` with run-time rows measured ~10 % slower in the portable CRBA).
    match plane {
        Some((0, 1)) => mix(0, 1),
        Some((1, 2)) => mix(1, 2),
        _ => mix(2, 0),
    }
}

/// For a unit coordinate axis z, x or y, the coordinates `(a, b)` of the plane a rotation about
/// it turns, ordered so that the rotation takes `e_a` towards `e_b`: `(0, 1)`, `(1, 2)`,
/// `(2, 0)`. `None` for any other axis (including the negative ones).
#[inline]
pub(crate) fn coordinate_plane(axis: &Vec3) -> Option<(usize, usize)> {
    match (axis.x, axis.y, axis.z) {
        (0.0, 0.0, 1.0) => Some((0, 1)),
        (1.0, 0.0, 0.0) => Some((1, 2)),
        (0.0, 1.0, 0.0) => Some((2, 0)),
        _ => None,
    }
}

/// What a segment's joint does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SegmentJoint {
    /// Revolute about a (not necessarily normalised) axis.
    Revolute(Vec3),
    /// Prismatic along an axis.
    Prismatic(Vec3),
    /// Rigid: the link is merged into the body before it.
    Fixed,
}

/// One joint-plus-link step of a chain description, the common currency of every loader.
#[derive(Clone, Debug, PartialEq)]
pub struct Segment {
    /// Joint name.
    pub joint: String,
    /// Joint type and axis.
    pub kind: SegmentJoint,
    /// Pose of the joint (child link) frame in the parent link frame at `q = 0`.
    pub origin: Transform,
    /// Child link name.
    pub link: String,
    /// The child link's inertia in its own frame (zero for a massless link).
    pub inertia: Inertia,
    /// Limits (ignored for fixed joints).
    pub limits: JointLimits,
    /// Armature, damping and frictionloss (ignored for fixed joints).
    pub dynamics: JointDynamics,
}

/// A rigid-body model of a serial chain. Immutable; the algorithms take a [`crate::Workspace`].
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    name: String,
    base_link: String,
    tip_link: String,
    joints: Vec<Joint>,
    links: Vec<Inertia>,
    payload: Inertia,
    bodies: Vec<Inertia>,
    /// The joints' armatures `a_i` (entries past `n` are zero), kept beside `joints` for the
    /// algorithms' inner loops.
    armature: JointVector,
    tip: Transform,
    gravity: Vec3,
    keyframes: Vec<(String, Vec<f64>)>,
    /// Every joint's [`AlignedJoint`] structure, when all of them have it (ABA's fast path).
    aligned: Option<Vec<AlignedJoint>>,
}

/// Checks one segment (a physical inertia, a finite origin) and returns its joint's unit
/// axis `a / ‖a‖` (`None` for a fixed segment; a zero or non-finite axis is an error).
fn segment_axis(s: &Segment) -> Result<Option<Vec3>, ModelError> {
    let element = format!("joint '{}'", s.joint);
    s.inertia.check_physical(true).map_err(|m| ModelError::new(format!("link '{}'", s.link), m))?;
    let origin_ok = s.origin.trans.iter().chain(s.origin.rot.iter()).all(|v| v.is_finite());
    if !origin_ok {
        return Err(ModelError::new(element, "origin must be finite numbers"));
    }
    match s.kind {
        SegmentJoint::Revolute(a) | SegmentJoint::Prismatic(a) => {
            let n = a.norm();
            if !n.is_finite() || n < 1e-9 {
                return Err(ModelError::new(element, "axis must be a non-zero finite 3-vector"));
            }
            Ok(Some(a / n))
        }
        SegmentJoint::Fixed => Ok(None),
    }
}

/// Checks a chain built from segments: 1 to [`MAX_JOINTS`] moving joints, every body's
/// merged inertia physical (massless only where [`massless_allowed`]), finite gravity,
/// unique joint names.
fn check_chain(joints: &[Joint], links: &[Inertia], gravity: &Vec3) -> Result<(), ModelError> {
    if joints.is_empty() {
        return Err(ModelError::new("chain", "at least one moving (revolute or prismatic) joint"));
    }
    if joints.len() > MAX_JOINTS {
        return Err(ModelError::new("chain", format!("at most {MAX_JOINTS} moving joints, found {}", joints.len())));
    }
    for (i, (j, b)) in joints.iter().zip(links).enumerate() {
        b.check_physical(massless_allowed(joints, i))
            .map_err(|m| ModelError::new(format!("link '{}' (moved by joint '{}')", j.link, j.name), m))?;
    }
    if !gravity.iter().all(|g| g.is_finite()) {
        return Err(ModelError::new("gravity", "three finite numbers (m/s²)"));
    }
    let mut names: Vec<&str> = joints.iter().map(|j| j.name.as_str()).collect();
    names.sort_unstable();
    if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
        return Err(ModelError::new(format!("joint '{}'", w[0]), "joint names must be unique"));
    }
    Ok(())
}

/// The default gravity: −9.81 m/s² along the base z axis.
pub const DEFAULT_GRAVITY: [f64; 3] = [0.0, 0.0, -9.81];

impl Model {
    /// Builds a model from a base link and the chain of segments that follows it. Fixed
    /// segments are merged into the body before them (or into the base, before the first
    /// moving joint, where they carry no dynamics); the transforms of trailing fixed segments
    /// become the tip transform.
    pub fn from_segments(
        name: &str,
        base_link: &str,
        segments: &[Segment],
        gravity: Vec3,
    ) -> Result<Model, ModelError> {
        let mut joints: Vec<Joint> = Vec::new();
        let mut links: Vec<Inertia> = Vec::new();
        // Transform from the current body frame (base or last moving body) to the frame of
        // the link most recently merged into it.
        let mut pending = Transform::identity();
        let mut tip_link = base_link.to_string();
        for s in segments {
            let axis = segment_axis(s)?;
            // The frame of this segment's link, relative to the current body frame.
            let mut link_in_body = s.origin.compose(&pending);
            // A right-angle frame is exactly one: its rotation's rounding (10⁻¹⁶) is dropped.
            if let Some(p) = snap_signed_permutation(&link_in_body.rot) {
                link_in_body.rot = p;
            }
            match (s.kind, axis) {
                (SegmentJoint::Fixed, _) | (_, None) => {
                    if let Some(last) = links.last_mut() {
                        *last += s.inertia.expressed_in_parent(&link_in_body);
                    }
                    pending = link_in_body;
                }
                (kind, Some(axis)) => {
                    check_limits(&s.joint, &s.limits)?;
                    s.dynamics.check(&s.joint)?;
                    joints.push(Joint {
                        name: s.joint.clone(),
                        link: s.link.clone(),
                        kind: if matches!(kind, SegmentJoint::Prismatic(_)) {
                            JointKind::Prismatic
                        } else {
                            JointKind::Revolute
                        },
                        axis,
                        origin: link_in_body,
                        limits: s.limits,
                        dynamics: s.dynamics,
                    });
                    links.push(s.inertia);
                    pending = Transform::identity();
                }
            }
            tip_link = s.link.clone();
        }
        check_chain(&joints, &links, &gravity)?;
        let bodies = links.clone();
        let armature = joint_vector(&joints.iter().map(|j| j.dynamics.armature).collect::<Vec<_>>());
        let aligned = joints
            .iter()
            .map(|j| match j.kind {
                JointKind::Revolute => AlignedJoint::detect(&j.axis, &j.origin.rot),
                JointKind::Prismatic => None,
            })
            .collect::<Option<Vec<_>>>();
        Ok(Model {
            name: name.to_string(),
            base_link: base_link.to_string(),
            tip_link,
            joints,
            links,
            payload: Inertia::zero(),
            bodies,
            armature,
            tip: pending,
            gravity,
            keyframes: Vec::new(),
            aligned,
        })
    }

    /// Every joint's frame structure when all are revolute about a coordinate axis with a
    /// right-angle tree rotation ([`crate::aligned`]); `None` otherwise.
    #[inline]
    pub fn aligned_joints(&self) -> Option<&[AlignedJoint]> {
        self.aligned.as_deref()
    }
    /// Model name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// The base link (fixed to the world).
    pub fn base_link(&self) -> &str {
        &self.base_link
    }
    /// The tip link (payloads attach to its frame).
    pub fn tip_link(&self) -> &str {
        &self.tip_link
    }
    /// Number of moving joints `n`.
    #[inline]
    pub fn dof(&self) -> usize {
        self.joints.len()
    }
    /// The moving joints in chain order.
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }
    /// Joint names in chain order.
    pub fn joint_names(&self) -> Vec<&str> {
        self.joints.iter().map(|j| j.name.as_str()).collect()
    }
    /// Gravity in the base frame (m/s²).
    pub fn gravity(&self) -> Vec3 {
        self.gravity
    }
    /// Transform from the last moving body's frame to the tip link's frame.
    pub fn tip_transform(&self) -> &Transform {
        &self.tip
    }
    /// Body `i`'s inertia in its frame, including any payload on the last body.
    #[inline]
    pub fn body(&self, i: usize) -> &Inertia {
        &self.bodies[i]
    }
    /// The link inertias without the payload.
    pub fn links(&self) -> &[Inertia] {
        &self.links
    }
    /// The payload, expressed in the last moving body's frame.
    pub fn payload(&self) -> &Inertia {
        &self.payload
    }
    /// The joints' armatures `a_i` (kg·m² or kg) as a joint vector: `M(q) = M_rigid(q) + diag(a)`.
    #[inline]
    pub fn armature(&self) -> &JointVector {
        &self.armature
    }
    /// The joints' viscous damping coefficients (N·m·s/rad or N·s/m), in chain order.
    pub fn damping(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.dynamics.damping).collect()
    }
    /// The joints' dry-friction levels (N·m or N), in chain order.
    pub fn frictionloss(&self) -> Vec<f64> {
        self.joints.iter().map(|j| j.dynamics.frictionloss).collect()
    }

    /// A copy with other joint dynamics (armature, damping, frictionloss), one per joint;
    /// every coefficient must be finite and ≥ 0.
    pub fn with_joint_dynamics(&self, dynamics: &[JointDynamics]) -> Result<Model, ModelError> {
        if dynamics.len() != self.dof() {
            return Err(ModelError::new(
                "joint dynamics",
                format!(
                    "{} entries (one per joint: {}), got {}",
                    self.dof(),
                    self.joint_names().join(", "),
                    dynamics.len()
                ),
            ));
        }
        let mut m = self.clone();
        for (j, d) in m.joints.iter_mut().zip(dynamics) {
            d.check(&j.name)?;
            j.dynamics = *d;
        }
        m.armature = joint_vector(&dynamics.iter().map(|d| d.armature).collect::<Vec<_>>());
        Ok(m)
    }

    /// A copy with other armatures (kg·m² or kg, one per joint, finite and ≥ 0), damping and
    /// frictionloss unchanged.
    pub fn with_armature(&self, armature: &[f64]) -> Result<Model, ModelError> {
        self.check_len("armature", armature)?;
        let d: Vec<JointDynamics> =
            self.joints.iter().zip(armature).map(|(j, &a)| JointDynamics { armature: a, ..j.dynamics }).collect();
        self.with_joint_dynamics(&d)
    }

    /// Named joint configurations (MJCF `<keyframe>`s), one value per joint in chain order.
    pub fn keyframes(&self) -> &[(String, Vec<f64>)] {
        &self.keyframes
    }
    /// The configuration of a named keyframe.
    pub fn keyframe(&self, name: &str) -> Option<&[f64]> {
        self.keyframes.iter().find(|(k, _)| k == name).map(|(_, q)| q.as_slice())
    }
    /// A copy carrying named configurations (each of `n` values; others are dropped).
    pub fn with_keyframes(&self, keyframes: Vec<(String, Vec<f64>)>) -> Model {
        let mut m = self.clone();
        m.keyframes = keyframes.into_iter().filter(|(_, q)| q.len() == self.dof()).collect();
        m
    }

    /// A copy with another gravity vector (base frame, m/s²).
    pub fn with_gravity(&self, gravity: Vec3) -> Model {
        let mut m = self.clone();
        m.gravity = gravity;
        m
    }

    /// A copy carrying a payload rigidly attached to the tip link: `mass`, centre of mass and
    /// inertia about it given in the tip link frame.
    pub fn with_payload(&self, mass: f64, com_in_tip: &Vec3, inertia_com: &Mat3) -> Result<Model, ModelError> {
        let p = Inertia::from_com(mass, com_in_tip, inertia_com);
        p.check_physical(true).map_err(|m| ModelError::new("payload", m))?;
        let mut params = self.parameters();
        let off = PARAMS_PER_BODY * self.dof();
        params[off..off + PARAMS_PER_BODY].copy_from_slice(&p.expressed_in_parent(&self.tip).to_parameters());
        self.with_parameters(&params)
    }

    /// Length of the parameter vector Θ: `10 (n + 1) + n` (10 per body, 10 for the payload,
    /// one armature per joint).
    pub fn parameter_count(&self) -> usize {
        PARAMS_PER_BODY * (self.dof() + 1) + self.dof()
    }

    /// Offset in Θ of the first armature entry, `10 (n + 1)`: entry `armature_offset() + i` is
    /// joint i's armature.
    pub fn armature_offset(&self) -> usize {
        PARAMS_PER_BODY * (self.dof() + 1)
    }

    /// The parameter vector Θ, on which `M`, `C` and `G` depend linearly: for each body in
    /// chain order its 10 standard parameters `[m, m cx, m cy, m cz, Ixx, Ixy, Ixz, Iyy, Iyz,
    /// Izz]` (inertia about the body frame origin, in the body frame), then the payload's, in
    /// the last body's frame, then the n joint armatures `[a_1 … a_n]`.
    pub fn parameters(&self) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.parameter_count());
        for b in &self.links {
            out.extend_from_slice(&b.to_parameters());
        }
        out.extend_from_slice(&self.payload.to_parameters());
        out.extend(self.joints.iter().map(|j| j.dynamics.armature));
        out
    }

    /// A copy with another parameter vector Θ (same layout as [`Model::parameters`]). Each
    /// body must stay physically consistent (positive mass, triangle inequality); the payload
    /// may be massless; each armature must be finite and ≥ 0.
    pub fn with_parameters(&self, theta: &[f64]) -> Result<Model, ModelError> {
        if theta.len() != self.parameter_count() {
            return Err(ModelError::new(
                "parameters",
                format!(
                    "{} values (10 per body, 10 for the payload, one armature per joint), got {}",
                    self.parameter_count(),
                    theta.len()
                ),
            ));
        }
        let mut m = self.clone();
        let (inertial, armature) = theta.split_at(self.armature_offset());
        for (j, &a) in m.joints.iter_mut().zip(armature) {
            if !(a >= 0.0 && a.is_finite()) {
                return Err(ModelError::new(
                    format!("armature of joint '{}'", j.name),
                    format!("a finite value ≥ 0 (kg·m² or kg), got {a}"),
                ));
            }
            j.dynamics.armature = a;
        }
        m.armature = joint_vector(armature);
        for (i, chunk) in inertial.chunks_exact(PARAMS_PER_BODY).enumerate() {
            let mut p = [0.0; PARAMS_PER_BODY];
            p.copy_from_slice(chunk);
            let inertia = Inertia::from_parameters(&p);
            if i < self.dof() {
                inertia
                    .check_physical(massless_allowed(&self.joints, i))
                    .map_err(|msg| ModelError::new(format!("parameters of body '{}'", self.joints[i].link), msg))?;
                m.links[i] = inertia;
            } else {
                inertia.check_physical(true).map_err(|msg| ModelError::new("payload parameters", msg))?;
                m.payload = inertia;
            }
        }
        m.bodies = m.links.clone();
        if let Some(last) = m.bodies.last_mut() {
            *last += m.payload;
        }
        Ok(m)
    }

    /// Checks that `v` has exactly `n` entries, naming `what` otherwise.
    pub fn check_len(&self, what: &str, v: &[f64]) -> Result<JointVector, ModelError> {
        if v.len() != self.dof() {
            return Err(ModelError::new(
                what,
                format!("{} values (one per joint: {}), got {}", self.dof(), self.joint_names().join(", "), v.len()),
            ));
        }
        if let Some(i) = v.iter().position(|x| !x.is_finite()) {
            return Err(ModelError::new(what, format!("finite numbers, entry {} is {}", i + 1, v[i])));
        }
        Ok(joint_vector(v))
    }
}

/// Whether body `i` may be massless: when the next joint moves the same link, the body is the
/// massless frame between two joints of one link (an MJCF body with several joints); the link's
/// inertia rides on the last of them.
fn massless_allowed(joints: &[Joint], i: usize) -> bool {
    joints.get(i + 1).is_some_and(|next| next.link == joints[i].link)
}

fn check_limits(joint: &str, l: &JointLimits) -> Result<(), ModelError> {
    let element = || format!("joint '{joint}' limit");
    if let Some((lo, hi)) = l.position
        && (!(lo <= hi) || lo.is_nan() || hi.is_nan())
    {
        return Err(ModelError::new(element(), format!("lower ≤ upper, got lower={lo} upper={hi}")));
    }
    if let Some(v) = l.velocity
        && !(v > 0.0)
    {
        return Err(ModelError::new(element(), format!("velocity > 0, got {v}")));
    }
    if let Some(e) = l.effort
        && !(e > 0.0)
    {
        return Err(ModelError::new(element(), format!("effort > 0, got {e}")));
    }
    Ok(())
}
