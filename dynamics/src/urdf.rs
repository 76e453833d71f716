//! URDF import: the serial chain between a base and a tip link.
//!
//! Fixed joints, locked joints and rigidly attached side branches are merged into the body
//! they ride on; meshes and other geometry are ignored. A moving joint off the chain, a mimic
//! joint or a floating/planar joint is an error unless it is locked.
//!
//! `<dynamics damping="…" friction="…"/>` become the joint's viscous `damping` and dry
//! `frictionloss`; URDF has no armature, which [`UrdfOptions::armature`] supplies.

use crate::error::ModelError;
use crate::model::{DEFAULT_GRAVITY, Joint, JointDynamics, JointKind, JointLimits, Model, Segment, SegmentJoint};
use crate::spatial::{Inertia, Mat3, Transform, Vec3, rpy};
use std::collections::{HashMap, HashSet, VecDeque};
use std::path::Path;

/// Which chain to take out of a URDF.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UrdfOptions {
    /// The base link (fixed to the world); default: the root of the tree.
    pub base: Option<String>,
    /// The tip link; default: the single leaf, or the end of the only moving branch.
    pub tip: Option<String>,
    /// Joints held at a given value (rad or m); each becomes fixed.
    pub lock: Vec<(String, f64)>,
    /// Gravity in the base frame (m/s²); default `[0, 0, −9.81]`.
    pub gravity: Option<[f64; 3]>,
    /// Armature (reflected rotor inertia, kg·m² or kg) per moving joint in chain order, which
    /// URDF cannot say; default none (zero). MJCF files carry their own and ignore it.
    pub armature: Option<Vec<f64>>,
}

/// Loads the chain from a URDF file. Every error names the file.
pub fn load_file(path: &Path, opts: &UrdfOptions) -> Result<Model, ModelError> {
    let origin = path.display().to_string();
    let text = std::fs::read(path)
        .map_err(|e| ModelError::new("file", format!("a readable URDF file: {e}")).in_file(&origin))?;
    let text =
        String::from_utf8(text).map_err(|e| ModelError::new("file", format!("UTF-8 text: {e}")).in_file(&origin))?;
    from_str(&text, opts).map_err(|e| e.in_file(origin))
}

fn pose(p: &urdf_rs::Pose) -> Transform {
    Transform::from_pose(&rpy(p.rpy[0], p.rpy[1], p.rpy[2]), &Vec3::new(p.xyz[0], p.xyz[1], p.xyz[2]))
}

fn link_inertia(l: &urdf_rs::Link) -> Result<Inertia, ModelError> {
    let i = &l.inertial;
    let t = &i.inertia;
    let frame = pose(&i.origin);
    let (r, c) = frame.pose();
    let ic = Mat3::new(t.ixx, t.ixy, t.ixz, t.ixy, t.iyy, t.iyz, t.ixz, t.iyz, t.izz);
    let element = || format!("link '{}' <inertial>", l.name);
    if !i.mass.value.is_finite() || i.mass.value < 0.0 {
        return Err(ModelError::new(element(), format!("mass ≥ 0 kg, got {}", i.mass.value)));
    }
    let inertia = Inertia::from_com(i.mass.value, &c, &(r * ic * r.transpose()));
    if i.mass.value == 0.0 {
        // A massless link (a frame marker) carries no inertia.
        if ic.norm() > 0.0 {
            return Err(ModelError::new(element(), "a link with zero mass must have zero inertia"));
        }
        return Ok(Inertia::zero());
    }
    inertia.check_physical(false).map_err(|m| ModelError::new(element(), m))?;
    Ok(inertia)
}

/// Parses URDF text and extracts the chain selected by `opts`: the link tree, the locks, the
/// base (given or the unique root), the tip (given, the only leaf, or the end of the only
/// moving branch), each link's rigidly attached inertia, then one segment per joint from base
/// to tip.
pub fn from_str(text: &str, opts: &UrdfOptions) -> Result<Model, ModelError> {
    let robot = urdf_rs::read_from_string(text)
        .map_err(|e| ModelError::new("<robot>", format!("well-formed URDF XML: {e}")))?;
    let tree = Tree::new(&robot)?;
    let locks = tree.locks(opts)?;
    let base = tree.base(opts)?;
    let (order, seen) = tree.breadth_first(base)?;
    let tip = tree.tip(opts, base, &order, &seen, &locks)?;
    let chain = tree.path_to(base, &tip);
    let on_chain: HashSet<usize> = chain.iter().copied().collect();
    let rigid = tree.rigid_inertias(&order, &on_chain, &locks, (base, &tip))?;
    let mut segments = Vec::with_capacity(chain.len());
    for &ji in &chain {
        segments.push(chain_segment(&robot.joints[ji], &locks, &rigid)?);
    }
    let g = opts.gravity.unwrap_or(DEFAULT_GRAVITY);
    let model = Model::from_segments(&robot.name, base, &segments, Vec3::new(g[0], g[1], g[2]))?;
    match &opts.armature {
        Some(a) => model.with_armature(a),
        None => Ok(model),
    }
}

/// The segment of chain joint `j`: its frame (a locked joint's motion baked in), fixed
/// unless it moves, its limits (a position range unless continuous or `upper ≤ lower`;
/// velocity and effort when `> 0`), its damping and friction, and the child link's rigid
/// inertia from `rigid`.
fn chain_segment(
    j: &urdf_rs::Joint,
    locks: &HashMap<&str, f64>,
    rigid: &HashMap<&str, Inertia>,
) -> Result<Segment, ModelError> {
    let (origin, moving) = joint_frame(j, locks)?;
    let axis = Vec3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
    let kind = match (moving, &j.joint_type) {
        (false, _) => SegmentJoint::Fixed,
        (true, urdf_rs::JointType::Prismatic) => SegmentJoint::Prismatic(axis),
        (true, _) => SegmentJoint::Revolute(axis),
    };
    let l = &j.limit;
    let limits = JointLimits {
        position: (j.joint_type != urdf_rs::JointType::Continuous && l.upper > l.lower).then_some((l.lower, l.upper)),
        velocity: (l.velocity > 0.0).then_some(l.velocity),
        effort: (l.effort > 0.0).then_some(l.effort),
    };
    let dynamics = j.dynamics.as_ref().map_or(JointDynamics::default(), |d| JointDynamics {
        armature: 0.0,
        damping: d.damping,
        frictionloss: d.friction,
    });
    Ok(Segment {
        joint: j.name.clone(),
        kind,
        origin,
        link: j.child.link.clone(),
        inertia: rigid[j.child.link.as_str()],
        limits,
        dynamics,
    })
}

/// The link tree of a URDF: links and joints by name, each link's parent joint and child
/// joints.
struct Tree<'r> {
    robot: &'r urdf_rs::Robot,
    link_index: HashMap<&'r str, usize>,
    joint_index: HashMap<&'r str, usize>,
    parent_of: HashMap<&'r str, usize>,
    children: HashMap<&'r str, Vec<usize>>,
}

impl<'r> Tree<'r> {
    /// Indexes the robot's links and joints: unique names, joints between defined links, one
    /// parent joint per link (a tree).
    fn new(robot: &'r urdf_rs::Robot) -> Result<Tree<'r>, ModelError> {
        let mut link_index: HashMap<&str, usize> = HashMap::new();
        for (i, l) in robot.links.iter().enumerate() {
            if link_index.insert(l.name.as_str(), i).is_some() {
                return Err(ModelError::new(format!("link '{}'", l.name), "link names must be unique"));
            }
        }
        let mut joint_index: HashMap<&str, usize> = HashMap::new();
        let mut parent_of: HashMap<&str, usize> = HashMap::new();
        let mut children: HashMap<&str, Vec<usize>> = HashMap::new();
        for (i, j) in robot.joints.iter().enumerate() {
            let element = || format!("joint '{}'", j.name);
            if joint_index.insert(j.name.as_str(), i).is_some() {
                return Err(ModelError::new(element(), "joint names must be unique"));
            }
            for (role, l) in [("parent", &j.parent.link), ("child", &j.child.link)] {
                if !link_index.contains_key(l.as_str()) {
                    return Err(ModelError::new(element(), format!("{role} link '{l}' is not defined by any <link>")));
                }
            }
            if let Some(prev) = parent_of.insert(j.child.link.as_str(), i) {
                return Err(ModelError::new(
                    format!("link '{}'", j.child.link),
                    format!(
                        "one parent joint (a tree), but it is the child of '{}' and '{}' (a kinematic loop)",
                        robot.joints[prev].name, j.name
                    ),
                ));
            }
            children.entry(j.parent.link.as_str()).or_default().push(i);
        }
        Ok(Tree { robot, link_index, joint_index, parent_of, children })
    }

    /// The child joints of link `l`.
    fn children_of(&self, l: &str) -> &[usize] {
        self.children.get(l).map(Vec::as_slice).unwrap_or(&[])
    }

    /// The locks of `opts`: each a revolute, continuous or prismatic joint of the URDF, held
    /// at a finite value inside its limits.
    fn locks<'o>(&self, opts: &'o UrdfOptions) -> Result<HashMap<&'o str, f64>, ModelError> {
        let mut locks: HashMap<&str, f64> = HashMap::new();
        for (name, value) in &opts.lock {
            let Some(&ji) = self.joint_index.get(name.as_str()) else {
                return Err(ModelError::new(format!("--lock {name}"), "the name of a joint in the URDF"));
            };
            let j = &self.robot.joints[ji];
            if !value.is_finite() {
                return Err(ModelError::new(format!("--lock {name}"), "a finite value"));
            }
            match j.joint_type {
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Prismatic => {
                    let (lo, hi) = (j.limit.lower, j.limit.upper);
                    if hi > lo && (*value < lo - 1e-12 || *value > hi + 1e-12) {
                        return Err(ModelError::new(
                            format!("--lock {name}={value}"),
                            format!("a value inside the joint's limits [{lo}, {hi}]"),
                        ));
                    }
                }
                urdf_rs::JointType::Continuous => {}
                _ => {
                    return Err(ModelError::new(
                        format!("--lock {name}"),
                        "a revolute, continuous or prismatic joint (others cannot be locked)",
                    ));
                }
            }
            locks.insert(name.as_str(), *value);
        }
        Ok(locks)
    }

    /// The base link: `opts.base`, or the unique root of the tree.
    fn base<'s>(&'s self, opts: &'s UrdfOptions) -> Result<&'s str, ModelError> {
        if let Some(b) = &opts.base {
            if !self.link_index.contains_key(b.as_str()) {
                return Err(ModelError::new(format!("base link '{b}'"), "the name of a link in the URDF"));
            }
            return Ok(b.as_str());
        }
        let roots: Vec<&str> =
            self.robot.links.iter().map(|l| l.name.as_str()).filter(|n| !self.parent_of.contains_key(n)).collect();
        match roots.as_slice() {
            [r] => Ok(r),
            [] => Err(ModelError::new("<robot>", "a root link (every link has a parent: a kinematic loop)")),
            many => Err(ModelError::new(
                "<robot>",
                format!("a single root link, found {}: choose one with --base", many.join(", ")),
            )),
        }
    }

    /// The links of the subtree under `base` in breadth-first order, and the same as a set.
    fn breadth_first<'s>(&'s self, base: &'s str) -> Result<(Vec<&'s str>, HashSet<&'s str>), ModelError> {
        let mut order: Vec<&str> = Vec::new();
        let mut seen: HashSet<&str> = HashSet::new();
        let mut queue = VecDeque::from([base]);
        while let Some(l) = queue.pop_front() {
            if !seen.insert(l) {
                return Err(ModelError::new(format!("link '{l}'"), "a tree (found a kinematic loop)"));
            }
            order.push(l);
            for &ji in self.children_of(l) {
                queue.push_back(self.robot.joints[ji].child.link.as_str());
            }
        }
        Ok((order, seen))
    }

    /// Whether joint `ji` moves: not fixed, not locked.
    fn is_moving(&self, ji: usize, locks: &HashMap<&str, f64>) -> bool {
        let j = &self.robot.joints[ji];
        j.joint_type != urdf_rs::JointType::Fixed && !locks.contains_key(j.name.as_str())
    }

    /// The joints from `base` down to `link`, in chain order.
    fn path_to(&self, base: &str, link: &str) -> Vec<usize> {
        let mut path = Vec::new();
        let mut l = link;
        while l != base {
            let Some(&ji) = self.parent_of.get(l) else { break };
            path.push(ji);
            l = self.robot.joints[ji].parent.link.as_str();
        }
        path.reverse();
        path
    }

    /// The tip link: `opts.tip` (a link below the base), else the only leaf under the base,
    /// else the child of the deepest moving joint when every moving joint is on one branch.
    fn tip(
        &self,
        opts: &UrdfOptions,
        base: &str,
        order: &[&str],
        seen: &HashSet<&str>,
        locks: &HashMap<&str, f64>,
    ) -> Result<String, ModelError> {
        if let Some(t) = &opts.tip {
            if !self.link_index.contains_key(t.as_str()) {
                return Err(ModelError::new(format!("tip link '{t}'"), "the name of a link in the URDF"));
            }
            if !seen.contains(t.as_str()) {
                return Err(ModelError::new(format!("tip link '{t}'"), format!("a link below the base link '{base}'")));
            }
            return Ok(t.clone());
        }
        let leaves: Vec<&str> = order.iter().copied().filter(|l| !self.children.contains_key(l)).collect();
        if let [leaf] = leaves.as_slice() {
            return Ok(leaf.to_string());
        }
        // The end of the only moving branch.
        let joints = &self.robot.joints;
        let moving: Vec<usize> = order
            .iter()
            .filter_map(|l| self.parent_of.get(l).copied())
            .filter(|&ji| seen.contains(joints[ji].parent.link.as_str()) && self.is_moving(ji, locks))
            .collect();
        if moving.is_empty() {
            return Err(ModelError::new(
                format!("tree under '{base}'"),
                "at least one moving (revolute, continuous or prismatic) joint that is not locked",
            ));
        }
        let deepest = moving.iter().copied().find(|&m| {
            let p = self.path_to(base, &joints[m].child.link);
            moving.iter().all(|o| p.contains(o))
        });
        match deepest {
            Some(m) => Ok(joints[m].child.link.clone()),
            None => Err(self.split_error(base, &leaves, locks)),
        }
    }

    /// The error for moving joints on several branches: where the chain splits and the
    /// moving joints of each branch, `[j3, j4 → leaf]`.
    fn split_error(&self, base: &str, leaves: &[&str], locks: &HashMap<&str, f64>) -> ModelError {
        let paths: Vec<(&str, Vec<&str>)> = leaves
            .iter()
            .map(|leaf| {
                let p = self
                    .path_to(base, leaf)
                    .into_iter()
                    .filter(|&ji| self.is_moving(ji, locks))
                    .map(|ji| self.robot.joints[ji].name.as_str())
                    .collect();
                (*leaf, p)
            })
            .collect();
        let common = (0..)
            .take_while(|&k| {
                let first = paths[0].1.get(k);
                first.is_some() && paths.iter().all(|(_, p)| p.get(k) == first)
            })
            .count();
        let branches: Vec<String> = paths
            .iter()
            .map(|(leaf, p)| {
                let rest = &p[common..];
                if rest.is_empty() { format!("[→ {leaf}]") } else { format!("[{} → {leaf}]", rest.join(", ")) }
            })
            .collect();
        let after = if common > 0 { format!(" after '{}'", paths[0].1[common - 1]) } else { String::new() };
        ModelError::new(
            format!("tree under '{base}'"),
            format!(
                "moving joints on a single branch, but the chain splits{after} into {}; choose one with --tip, or --lock the others",
                branches.join(" ")
            ),
        )
    }

    /// The inertia of each link plus everything rigidly attached to it off the chain, in its
    /// frame: `I_l = I_link + Σ_{off-chain child c} ˡX_c* I_c ᶜX_l` (leaves first); an
    /// off-chain joint that moves is an error naming the chain `(base, tip)`.
    fn rigid_inertias<'s>(
        &self,
        order: &[&'s str],
        on_chain: &HashSet<usize>,
        locks: &HashMap<&str, f64>,
        (base, tip): (&str, &str),
    ) -> Result<HashMap<&'s str, Inertia>, ModelError> {
        let mut rigid: HashMap<&str, Inertia> = HashMap::new();
        for &l in order.iter().rev() {
            let mut total = link_inertia(&self.robot.links[self.link_index[l]])?;
            for &ji in self.children_of(l) {
                if on_chain.contains(&ji) {
                    continue;
                }
                let j = &self.robot.joints[ji];
                let x = joint_frame(j, locks)?;
                if x.1 {
                    return Err(ModelError::new(
                        format!("joint '{}'", j.name),
                        format!(
                            "a fixed or locked joint off the chain '{base}' → '{tip}', but it moves: --lock {}=VALUE or choose another --tip",
                            j.name
                        ),
                    ));
                }
                total += rigid[j.child.link.as_str()].expressed_in_parent(&x.0);
            }
            rigid.insert(l, total);
        }
        Ok(rigid)
    }
}

/// The transform from a joint's parent link to its child link frame, with a locked joint's
/// motion baked in, and whether the joint still moves. Errors on unsupported joint types.
fn joint_frame(j: &urdf_rs::Joint, locks: &HashMap<&str, f64>) -> Result<(Transform, bool), ModelError> {
    let origin = pose(&j.origin);
    let element = || format!("joint '{}'", j.name);
    let kind = match j.joint_type {
        urdf_rs::JointType::Fixed => return Ok((origin, false)),
        urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => JointKind::Revolute,
        urdf_rs::JointType::Prismatic => JointKind::Prismatic,
        ref other => {
            return Err(ModelError::new(
                element(),
                format!("a revolute, continuous, prismatic or fixed joint, got {other:?}").to_lowercase(),
            ));
        }
    };
    let axis = Vec3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
    let norm = axis.norm();
    if !norm.is_finite() || norm < 1e-9 {
        return Err(ModelError::new(format!("joint '{}' <axis>", j.name), "a non-zero xyz"));
    }
    match locks.get(j.name.as_str()) {
        Some(&value) => {
            let tmp = Joint {
                name: j.name.clone(),
                link: j.child.link.clone(),
                kind,
                axis: axis / norm,
                origin,
                limits: JointLimits::default(),
                dynamics: JointDynamics::default(),
            };
            Ok((tmp.transform(value), false))
        }
        None => {
            if let Some(m) = &j.mimic {
                return Err(ModelError::new(
                    element(),
                    format!("an independent joint, but it mimics '{}': lock it with --lock {}=VALUE", m.joint, j.name),
                ));
            }
            Ok((origin, true))
        }
    }
}
