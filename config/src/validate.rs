//! Loading and validating a scenario against its robot model.
use crate::schema::*;
use rmc_dynamics::toml_model::parse_toml;
use rmc_dynamics::{JointBox, Model, ModelSource, ParameterBox, PayloadBox, UrdfOptions, Vec3};
use std::fmt;
use std::path::{Path, PathBuf};

/// A scenario that cannot be used: `file:line:column: key: what was expected`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ConfigError {
    /// The scenario file (or `<default>`).
    pub origin: String,
    /// 1-based line and column, where known.
    pub position: Option<(usize, usize)>,
    /// Dotted key path, e.g. `plant.friction.viscous.value`.
    pub key: String,
    /// What was expected, and what was found.
    pub message: String,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.origin)?;
        if let Some((l, c)) = self.position {
            write!(f, ":{l}:{c}")?;
        }
        if !self.key.is_empty() {
            write!(f, ": {}", self.key)?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ConfigError {}

/// A parsed, validated scenario with its model loaded and every per-joint vector expanded.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Where it came from.
    pub origin: String,
    /// The file as parsed.
    pub file: ScenarioFile,
    /// The robot model with the parameters of the model file.
    pub model: Model,
    /// The uncertainty box Ψ around them.
    pub psi: ParameterBox,
    /// Deadline after each state (s).
    pub deadline_s: f64,
    /// Miss damping per joint (N·m·s/rad).
    pub miss_damping: Vec<f64>,
    /// Initial positions.
    pub initial_q: Vec<f64>,
    /// Initial velocities.
    pub initial_qd: Vec<f64>,
    /// Actuator limits per joint (N·m), `f64::INFINITY` where none.
    pub torque_limit: Vec<f64>,
    /// Disturbance: constant part per joint.
    pub disturbance_constant: Vec<f64>,
    /// Disturbance: (amplitude per joint, frequency Hz, phase rad).
    pub disturbance_sinusoids: Vec<(Vec<f64>, f64, f64)>,
    /// Disturbance: noise amplitude per joint.
    pub disturbance_noise: Vec<f64>,
    /// The declared bound on ‖T_d‖ (N·m).
    pub disturbance_bound: f64,
    /// Viscous friction (nominal per joint, relative range).
    pub viscous: Option<(Vec<f64>, f64)>,
    /// Coulomb friction (nominal per joint, relative range, smoothing rad/s).
    pub coulomb: Option<(Vec<f64>, f64, f64)>,
    /// Gaz friction (φ1, φ2, φ3 per joint, relative range of φ1).
    pub gaz: Option<([Vec<f64>; 3], f64)>,
    /// Velocity scale ε (rad/s) of every smooth dry-friction term `tanh(q̇/ε)`: the Coulomb
    /// friction's and the model's `frictionloss`; `[plant.friction.coulomb] smoothing`,
    /// default 0.01 rad/s.
    pub friction_smoothing: f64,
    /// `trajectory.file` resolved against the scenario's folder.
    pub trajectory_file: Option<PathBuf>,
    /// The law's gains per joint: k_a (N·m·s/rad), k_c (N·m·s/rad³), μ (1/s); a scalar in the
    /// file is repeated for every joint.
    pub k_a: Vec<f64>,
    /// See `k_a`.
    pub k_c: Vec<f64>,
    /// See `k_a`.
    pub mu: Vec<f64>,
    /// The design limits per joint: largest k_a, k_c, μ.
    pub design_max: [Vec<f64>; 3],
    /// Every file the scenario was read from: the scenario itself (when loaded from a file),
    /// the URDF, MJCF or TOML model, the trajectory CSV.
    pub files: Vec<PathBuf>,
}

struct Ctx<'a> {
    origin: &'a str,
    text: &'a str,
}

impl Ctx<'_> {
    fn err(&self, key: &str, message: impl Into<String>) -> ConfigError {
        ConfigError {
            origin: self.origin.to_string(),
            position: locate(self.text, key),
            key: key.to_string(),
            message: message.into(),
        }
    }
    fn finite(&self, key: &str, v: f64) -> Result<f64, ConfigError> {
        if v.is_finite() { Ok(v) } else { Err(self.err(key, format!("a finite number, got {v}"))) }
    }
    fn in_range(&self, key: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<f64, ConfigError> {
        if v >= lo && v <= hi { Ok(v) } else { Err(self.err(key, format!("a value in [{lo}, {hi}]{unit}, got {v}"))) }
    }
    /// One value per joint, or one value for all.
    fn per_joint(&self, key: &str, v: &[f64], n: usize) -> Result<Vec<f64>, ConfigError> {
        let out = match v.len() {
            1 => vec![v[0]; n],
            k if k == n => v.to_vec(),
            k => return Err(self.err(key, format!("{n} values (one per joint) or one value for all, got {k}"))),
        };
        for (i, x) in out.iter().enumerate() {
            if !x.is_finite() {
                return Err(self.err(key, format!("finite numbers, entry {} is {x}", i + 1)));
            }
        }
        Ok(out)
    }
    fn non_negative(&self, key: &str, v: &[f64]) -> Result<(), ConfigError> {
        match v.iter().find(|x| !(**x >= 0.0)) {
            Some(x) => Err(self.err(key, format!("values ≥ 0, got {x}"))),
            None => Ok(()),
        }
    }
}

/// The (line, column) of `key = …` in the table its path names, found by scanning the text
/// (toml reports positions only for syntax and type errors).
fn locate(text: &str, key: &str) -> Option<(usize, usize)> {
    let (table, leaf) = match key.rsplit_once('.') {
        Some((t, l)) => (t, l),
        None => ("", key),
    };
    // Drop array indices: `plant.disturbance.sinusoid[1]` → `plant.disturbance.sinusoid`.
    let table: String = table.split('.').map(|p| p.split('[').next().unwrap_or(p)).collect::<Vec<_>>().join(".");
    let leaf = leaf.split('[').next().unwrap_or(leaf);
    let mut current = String::new();
    let mut header_line = None;
    for (i, line) in text.lines().enumerate() {
        let t = line.trim_start();
        if let Some(h) = t
            .strip_prefix("[[")
            .and_then(|s| s.split("]]").next())
            .or_else(|| t.strip_prefix('[').and_then(|s| s.split(']').next()))
        {
            current = h.trim().to_string();
            if current == format!("{table}.{leaf}") {
                header_line = Some((i + 1, 1));
            }
            continue;
        }
        if current == table
            && let Some(rest) = t.strip_prefix(leaf)
            && rest.trim_start().starts_with('=')
        {
            return Some((i + 1, line.len() - t.len() + 1));
        }
    }
    header_line
}

/// A metrics address: a port, an IP address with a port, or a host name with a port (resolved
/// when the daemon binds it).
fn metrics_address_ok(m: &str) -> bool {
    let m = m.trim();
    if m.parse::<u16>().is_ok() || m.parse::<std::net::SocketAddr>().is_ok() {
        return true;
    }
    match m.rsplit_once(':') {
        Some((host, port)) => {
            port.parse::<u16>().is_ok()
                && !host.is_empty()
                && host.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'.')
        }
        None => false,
    }
}

fn relative(base: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() { p.to_path_buf() } else { base.join(p) }
}

impl Scenario {
    /// Loads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ConfigError> {
        let origin = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| ConfigError {
            origin: origin.clone(),
            position: None,
            key: String::new(),
            message: format!("a readable scenario file: {e}"),
        })?;
        let text = String::from_utf8(bytes).map_err(|e| ConfigError {
            origin: origin.clone(),
            position: None,
            key: String::new(),
            message: format!("UTF-8 text: {e}"),
        })?;
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let mut s = Self::from_str(&text, &origin, &dir)?;
        s.files.insert(0, path.to_path_buf());
        Ok(s)
    }

    /// The files of this scenario that a user other than `uid` could change: writable by group
    /// or others, owned by someone else (neither `uid` nor root), or in a folder others can
    /// write without the sticky bit. One line per problem, naming the file.
    pub fn insecure_files(&self, uid: u32) -> Vec<String> {
        use std::os::unix::fs::{MetadataExt, PermissionsExt};
        let mut out = Vec::new();
        for f in &self.files {
            let Ok(m) = std::fs::metadata(f) else { continue };
            let mode = m.permissions().mode() & 0o7777;
            if mode & 0o022 != 0 {
                out.push(format!(
                    "{}: writable by {} (mode {mode:04o})",
                    f.display(),
                    if mode & 0o002 != 0 { "everyone" } else { "its group" }
                ));
            }
            if m.uid() != uid && m.uid() != 0 {
                out.push(format!("{}: owned by another user (uid {})", f.display(), m.uid()));
            }
            let dir = f.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
            if let Ok(d) = std::fs::metadata(dir) {
                let dm = d.permissions().mode();
                if dm & 0o002 != 0 && dm & 0o1000 == 0 {
                    out.push(format!(
                        "{}: in {}, which everyone can write (mode {:04o}, no sticky bit)",
                        f.display(),
                        dir.display(),
                        dm & 0o7777
                    ));
                }
            }
        }
        out
    }

    /// The built-in default scenario.
    pub fn default_scenario() -> Scenario {
        Self::from_str(crate::DEFAULT_SCENARIO, "<default scenario>", Path::new("."))
            .unwrap_or_else(|e| panic!("the built-in default scenario is invalid: {e}"))
    }

    /// Parses and validates scenario text; `dir` resolves relative paths. The sections are
    /// checked in file order (robot, plant, controller, trajectory, timing, safety, service),
    /// so the first error of the file is the one reported.
    pub fn from_str(text: &str, origin: &str, dir: &Path) -> Result<Scenario, ConfigError> {
        let file: ScenarioFile = parse_toml(text, origin).map_err(|e| ConfigError {
            origin: origin.to_string(),
            position: e.position,
            key: if e.path == "." { String::new() } else { e.path },
            message: e.message,
        })?;
        let cx = Ctx { origin, text };
        let (model, mut files) = cx.robot(&file.robot, dir)?;
        let n = model.dof();
        let plant = cx.plant(&file.plant, &model)?;
        let psi = cx.uncertainty(&file.plant, &model)?;
        let friction = cx.friction(&file.plant.friction, n)?;
        let disturbance = cx.disturbance(&file.plant.disturbance, n)?;
        cx.sensor(&file.plant.sensor)?;
        let gains = cx.controller(&file.controller, n)?;
        let trajectory_file = cx.trajectory(&file.trajectory, n, dir)?;
        cx.timing(&file.timing, file.plant.period_s)?;
        cx.safety(&file.safety, n)?;
        cx.service(&file.service)?;
        files.extend(trajectory_file.clone());
        Ok(Scenario {
            files,
            trajectory_file,
            origin: origin.to_string(),
            file,
            model,
            psi,
            deadline_s: plant.deadline_s,
            miss_damping: plant.miss_damping,
            initial_q: plant.initial_q,
            initial_qd: plant.initial_qd,
            torque_limit: plant.torque_limit,
            disturbance_constant: disturbance.constant,
            disturbance_sinusoids: disturbance.sinusoids,
            disturbance_noise: disturbance.noise,
            disturbance_bound: disturbance.bound,
            viscous: friction.viscous,
            friction_smoothing: friction.coulomb.as_ref().map_or(0.01, |c| c.2),
            coulomb: friction.coulomb,
            gaz: friction.gaz,
            k_a: gains.k_a,
            k_c: gains.k_c,
            mu: gains.mu,
            design_max: gains.design_max,
        })
    }

    /// The robot name.
    pub fn robot(&self) -> &str {
        &self.file.robot.name
    }
    /// The plant section.
    pub fn plant(&self) -> &PlantSection {
        &self.file.plant
    }
    /// The controller section.
    pub fn controller(&self) -> &ControllerSection {
        &self.file.controller
    }
    /// The trajectory section.
    pub fn trajectory(&self) -> &TrajectorySection {
        &self.file.trajectory
    }
    /// Expands a per-joint list (one value, or one per joint) for `key`.
    pub fn per_joint(&self, key: &str, v: &[f64]) -> Result<Vec<f64>, ConfigError> {
        let cx = Ctx { origin: &self.origin, text: "" };
        cx.per_joint(key, v, self.model.dof())
    }
    /// An error about `key` of this scenario.
    pub fn error(&self, key: &str, message: impl Into<String>) -> ConfigError {
        ConfigError { origin: self.origin.clone(), position: None, key: key.to_string(), message: message.into() }
    }
}

/// The `[plant]` figures of a [`Scenario`] expanded per joint.
struct PlantFigures {
    deadline_s: f64,
    miss_damping: Vec<f64>,
    initial_q: Vec<f64>,
    initial_qd: Vec<f64>,
    torque_limit: Vec<f64>,
}

/// The `[plant.friction]` terms of a [`Scenario`], expanded per joint.
struct FrictionFigures {
    viscous: Option<(Vec<f64>, f64)>,
    coulomb: Option<(Vec<f64>, f64, f64)>,
    gaz: Option<([Vec<f64>; 3], f64)>,
}

/// The `[plant.disturbance]` terms of a [`Scenario`], expanded per joint, and their bound.
struct DisturbanceFigures {
    constant: Vec<f64>,
    sinusoids: Vec<(Vec<f64>, f64, f64)>,
    noise: Vec<f64>,
    bound: f64,
}

/// The `[controller]` gains of a [`Scenario`], expanded per joint.
struct GainFigures {
    k_a: Vec<f64>,
    k_c: Vec<f64>,
    mu: Vec<f64>,
    design_max: [Vec<f64>; 3],
}

/// The validation of each section of the scenario file, in file order.
impl Ctx<'_> {
    /// `[robot]`: the name, exactly one model source, then the model loaded with the
    /// section's gravity and armature; returns it with the model file (if any).
    fn robot(&self, r: &RobotSection, dir: &Path) -> Result<(Model, Vec<PathBuf>), ConfigError> {
        if let Err(m) = rmc_dynamics::model::validate_robot_name(&r.name) {
            return Err(self.err("robot.name", format!("a robot name of {m}, got '{}'", r.name)));
        }
        let chain = || UrdfOptions {
            base: r.base.clone(),
            tip: r.tip.clone(),
            lock: r.lock.iter().map(|(k, v)| (k.clone(), *v)).collect(),
            gravity: None,
            armature: None,
        };
        let source = match (&r.builtin, &r.urdf, &r.mjcf, &r.model) {
            (Some(b), None, None, None) => ModelSource::Builtin(b.clone()),
            (None, Some(u), None, None) => ModelSource::Urdf(relative(dir, u), chain()),
            (None, None, Some(m), None) => ModelSource::Mjcf(relative(dir, m), chain()),
            (None, None, None, Some(m)) => ModelSource::Toml(relative(dir, m)),
            _ => return Err(self.err("robot", "exactly one of builtin, urdf, mjcf or model")),
        };
        if !matches!(source, ModelSource::Urdf(..) | ModelSource::Mjcf(..))
            && (r.base.is_some() || r.tip.is_some() || !r.lock.is_empty())
        {
            return Err(self.err("robot", "base, tip and lock apply to urdf and mjcf models only"));
        }
        let mut files = Vec::new();
        if let ModelSource::Urdf(p, _) | ModelSource::Mjcf(p, _) | ModelSource::Toml(p) = &source {
            files.push(p.clone());
        }
        let mut model = source.load().map_err(|e| self.err("robot", e.to_string()))?;
        if let Some(g) = r.gravity {
            for x in g {
                self.finite("robot.gravity", x)?;
            }
            model = model.with_gravity(Vec3::new(g[0], g[1], g[2]));
        }
        if let Some(a) = &r.armature {
            let a = self.per_joint("robot.armature", a, model.dof())?;
            self.non_negative("robot.armature", &a)?;
            model = model.with_armature(&a).map_err(|e| self.err("robot.armature", e.to_string()))?;
        }
        Ok((model, files))
    }

    /// `[plant]` timing, the miss damping, the initial state (inside the joint limits) and
    /// the actuator limits (the model's efforts where the file gives none).
    fn plant(&self, p: &PlantSection, model: &Model) -> Result<PlantFigures, ConfigError> {
        let n = model.dof();
        self.in_range("plant.period_s", p.period_s, 1e-5, 1.0, " s")?;
        let deadline_s = p.deadline_s.unwrap_or(p.period_s);
        if !(deadline_s > 0.0 && deadline_s <= p.period_s) {
            return Err(
                self.err("plant.deadline_s", format!("0 < deadline ≤ period_s = {} s, got {deadline_s} s", p.period_s))
            );
        }
        self.in_range("plant.actuation_delay_s", p.actuation_delay_s, 0.0, 16.0 * p.period_s, " s (0 to 16 periods)")?;
        if !(1..=1000).contains(&p.substeps) {
            return Err(self.err("plant.substeps", format!("1 to 1000 substeps per period, got {}", p.substeps)));
        }
        let miss_damping = self.per_joint("plant.miss_damping", p.miss_damping.as_deref().unwrap_or(&[1.0]), n)?;
        self.non_negative("plant.miss_damping", &miss_damping)?;
        let initial_q = self.initial_q(p, model)?;
        let initial_qd = self.per_joint("plant.initial_qd", p.initial_qd.as_deref().unwrap_or(&[0.0]), n)?;
        for (i, j) in model.joints().iter().enumerate() {
            if let Some((lo, hi)) = j.limits.position
                && !(lo..=hi).contains(&initial_q[i])
            {
                return Err(self.err(
                    "plant.initial_q",
                    format!("joint '{}' inside its limits [{lo}, {hi}], got {}", j.name, initial_q[i]),
                ));
            }
        }
        let torque_limit = match &p.torque_limit {
            Some(v) => self.positive_limits("plant.torque_limit", v, n, "N·m")?,
            None => model.joints().iter().map(|j| j.limits.effort.unwrap_or(f64::INFINITY)).collect(),
        };
        Ok(PlantFigures { deadline_s, miss_damping, initial_q, initial_qd, torque_limit })
    }

    /// The initial positions: `plant.initial_q` per joint (default 0), or the model's keyframe
    /// `plant.initial_keyframe` (not both).
    fn initial_q(&self, p: &PlantSection, model: &Model) -> Result<Vec<f64>, ConfigError> {
        match (&p.initial_q, &p.initial_keyframe) {
            (Some(_), Some(_)) => {
                Err(self.err("plant.initial_keyframe", "either initial_q or initial_keyframe, not both"))
            }
            (None, Some(k)) => match model.keyframe(k) {
                Some(q) => Ok(q.to_vec()),
                None => {
                    let names: Vec<&str> = model.keyframes().iter().map(|(n, _)| n.as_str()).collect();
                    Err(self.err(
                        "plant.initial_keyframe",
                        if names.is_empty() {
                            format!("a keyframe of the model, but it has none (MJCF <keyframe> only), got '{k}'")
                        } else {
                            format!("one of the model's keyframes {}, got '{k}'", names.join(", "))
                        },
                    ))
                }
            },
            (q, None) => self.per_joint("plant.initial_q", q.as_deref().unwrap_or(&[0.0]), model.dof()),
        }
    }

    /// One limit per joint (or one for all), every one `> 0` (`unit` names them).
    fn positive_limits(&self, key: &str, v: &[f64], n: usize, unit: &str) -> Result<Vec<f64>, ConfigError> {
        let v = self.per_joint(key, v, n)?;
        if let Some(x) = v.iter().find(|x| !(**x > 0.0)) {
            return Err(self.err(key, format!("limits > 0 {unit}, got {x}")));
        }
        Ok(v)
    }

    /// Ψ: `[plant.uncertainty]` (the relative box around every body and joint, then each
    /// `[[plant.uncertainty.link]]` override), `[plant.payload]`, checked against the model,
    /// and the `[plant.draw]` that picks a plant inside it.
    fn uncertainty(&self, p: &PlantSection, model: &Model) -> Result<ParameterBox, ConfigError> {
        let u = &p.uncertainty;
        self.in_range("plant.uncertainty.mass", u.mass, 0.0, 0.99, "")?;
        self.in_range("plant.uncertainty.inertia", u.inertia, 0.0, 0.99, "")?;
        self.in_range("plant.uncertainty.com", u.com, 0.0, 1.0, " m")?;
        self.in_range("plant.uncertainty.armature", u.armature, 0.0, 1.0, "")?;
        self.in_range("plant.uncertainty.damping", u.damping, 0.0, 1.0, "")?;
        self.in_range("plant.uncertainty.frictionloss", u.frictionloss, 0.0, 1.0, "")?;
        let mut psi = ParameterBox::around(model, u.mass, u.com, u.inertia)
            .map_err(|e| self.err("plant.uncertainty", e.message))?;
        for (b, j) in psi.joints.iter_mut().zip(model.joints()) {
            *b = JointBox::around(&j.dynamics, u.armature, u.damping, u.frictionloss);
        }
        for (k, l) in u.link.iter().enumerate() {
            self.link_uncertainty(k, l, model, &mut psi)?;
        }
        if let Some(pl) = &p.payload {
            psi.payload = Some(self.payload(pl)?);
        }
        psi.validate(model).map_err(|e| self.err("plant.uncertainty", e.to_string()))?;
        self.draw(&p.draw, &psi)?;
        Ok(psi)
    }

    /// `[[plant.uncertainty.link]]` number `k`: narrows or widens the box of one moving link
    /// (its body's mass, centre of mass, inertia; its joint's armature, damping, frictionloss).
    fn link_uncertainty(
        &self,
        k: usize,
        l: &LinkUncertainty,
        model: &Model,
        psi: &mut ParameterBox,
    ) -> Result<(), ConfigError> {
        let key = |leaf: &str| format!("plant.uncertainty.link[{k}].{leaf}");
        // The last joint that moves the link carries its inertia (an MJCF body with several
        // joints has massless frames before it).
        let Some(i) = model.joints().iter().rposition(|j| j.link == l.link) else {
            let links: Vec<&str> = model.joints().iter().map(|j| j.link.as_str()).collect();
            return Err(
                self.err(&key("link"), format!("one of the moving links {}, got '{}'", links.join(", "), l.link))
            );
        };
        let m0 = model.links()[i].mass;
        let b = &mut psi.bodies[i];
        if let Some(rel) = l.mass {
            self.in_range(&key("mass"), rel, 0.0, 0.99, "")?;
            b.mass = (m0 * (1.0 - rel), m0 * (1.0 + rel));
        }
        if let Some([lo, hi]) = l.mass_range {
            if !(lo > 0.0 && hi >= lo && hi.is_finite()) {
                return Err(self.err(&key("mass_range"), format!("0 < lo ≤ hi (kg), got [{lo}, {hi}]")));
            }
            b.mass = (lo, hi);
        }
        if let Some(c) = l.com {
            b.com_half = self.in_range(&key("com"), c, 0.0, 1.0, " m")?;
        }
        if let Some(rel) = l.inertia {
            self.in_range(&key("inertia"), rel, 0.0, 0.99, "")?;
            b.inertia_scale = (1.0 - rel, 1.0 + rel);
        }
        let d = &model.joints()[i].dynamics;
        let jb = &mut psi.joints[i];
        let iv = |x: f64, r: f64| (x * (1.0 - r), x * (1.0 + r));
        if let Some(rel) = l.armature {
            jb.armature = iv(d.armature, self.in_range(&key("armature"), rel, 0.0, 1.0, "")?);
        }
        if let Some(rel) = l.damping {
            jb.damping = iv(d.damping, self.in_range(&key("damping"), rel, 0.0, 1.0, "")?);
        }
        if let Some(rel) = l.frictionloss {
            jb.frictionloss = iv(d.frictionloss, self.in_range(&key("frictionloss"), rel, 0.0, 1.0, "")?);
        }
        Ok(())
    }

    /// `[plant.payload]`: a mass range `0 ≤ lo ≤ hi`, a centre of mass and its range, a radius.
    fn payload(&self, pl: &PayloadSection) -> Result<PayloadBox, ConfigError> {
        let [lo, hi] = pl.mass;
        if !(lo >= 0.0 && hi >= lo && hi.is_finite()) {
            return Err(self.err("plant.payload.mass", format!("a range 0 ≤ lo ≤ hi (kg), got [{lo}, {hi}]")));
        }
        for c in pl.com {
            self.finite("plant.payload.com", c)?;
        }
        self.in_range("plant.payload.com_range", pl.com_range, 0.0, 1.0, " m")?;
        self.in_range("plant.payload.radius", pl.radius, 0.0, 1.0, " m")?;
        Ok(PayloadBox {
            mass: (lo, hi),
            com_center: Vec3::new(pl.com[0], pl.com[1], pl.com[2]),
            com_half: pl.com_range,
            radius: pl.radius,
        })
    }

    /// `[plant.draw]`: a corner names one bit per unit coordinate of Ψ (or lower/upper); an
    /// explicit draw gives every unit coordinate in [0, 1].
    fn draw(&self, d: &DrawSection, psi: &ParameterBox) -> Result<(), ConfigError> {
        match d.mode {
            DrawMode::Corner => {
                let c = d.corner.as_deref().unwrap_or("");
                if corner_coordinates(c, psi.dimension()).is_none() {
                    return Err(self.err(
                        "plant.draw.corner",
                        format!("lower, upper or {} digits 0/1 (one per unit coordinate), got '{c}'", psi.dimension()),
                    ));
                }
            }
            DrawMode::Explicit => {
                let uv = d.u.as_deref().unwrap_or(&[]);
                if uv.len() != psi.dimension() || uv.iter().any(|x| !(0.0..=1.0).contains(x)) {
                    return Err(self.err(
                        "plant.draw.u",
                        format!("{} unit coordinates in [0, 1] ({}), got {}", psi.dimension(), psi.layout(), uv.len()),
                    ));
                }
            }
            DrawMode::Uniform | DrawMode::Nominal => {}
        }
        Ok(())
    }

    /// `[plant.friction]`: viscous, Coulomb (with its smoothing velocity) and Gaz terms, each
    /// per joint, non-negative, with a relative range < 1.
    fn friction(&self, f: &FrictionSection, n: usize) -> Result<FrictionFigures, ConfigError> {
        let viscous = match &f.viscous {
            Some(c) => {
                let v = self.per_joint("plant.friction.viscous.value", &c.value, n)?;
                self.non_negative("plant.friction.viscous.value", &v)?;
                self.in_range("plant.friction.viscous.range", c.range, 0.0, 0.99, "")?;
                Some((v, c.range))
            }
            None => None,
        };
        let coulomb = match &f.coulomb {
            Some(c) => {
                let v = self.per_joint("plant.friction.coulomb.value", &c.value, n)?;
                self.non_negative("plant.friction.coulomb.value", &v)?;
                self.in_range("plant.friction.coulomb.range", c.range, 0.0, 0.99, "")?;
                if !(c.smoothing > 0.0 && c.smoothing.is_finite()) {
                    return Err(self.err(
                        "plant.friction.coulomb.smoothing",
                        format!("a velocity > 0 rad/s, got {}", c.smoothing),
                    ));
                }
                Some((v, c.range, c.smoothing))
            }
            None => None,
        };
        let gaz = match &f.gaz {
            Some(g) => {
                let p1 = self.per_joint("plant.friction.gaz.phi1", &g.phi1, n)?;
                let p2 = self.per_joint("plant.friction.gaz.phi2", &g.phi2, n)?;
                let p3 = self.per_joint("plant.friction.gaz.phi3", &g.phi3, n)?;
                self.non_negative("plant.friction.gaz.phi1", &p1)?;
                self.non_negative("plant.friction.gaz.phi2", &p2)?;
                self.in_range("plant.friction.gaz.range", g.range, 0.0, 0.99, "")?;
                Some(([p1, p2, p3], g.range))
            }
            None => None,
        };
        Ok(FrictionFigures { viscous, coulomb, gaz })
    }

    /// `[plant.disturbance]`: constant, sinusoids and noise per joint, and the declared bound
    /// `b ≥ ‖c‖ + Σ‖a_k‖ + ‖noise‖` (the worst case of the terms; that sum when not given).
    fn disturbance(&self, dist: &DisturbanceSection, n: usize) -> Result<DisturbanceFigures, ConfigError> {
        let constant = self.per_joint("plant.disturbance.constant", dist.constant.as_deref().unwrap_or(&[0.0]), n)?;
        let noise = self.per_joint("plant.disturbance.noise", dist.noise.as_deref().unwrap_or(&[0.0]), n)?;
        self.non_negative("plant.disturbance.noise", &noise)?;
        let mut sinusoids = Vec::new();
        for (k, s) in dist.sinusoid.iter().enumerate() {
            let key = |leaf: &str| format!("plant.disturbance.sinusoid[{k}].{leaf}");
            let a = self.per_joint(&key("amplitude"), &s.amplitude, n)?;
            self.in_range(&key("frequency_hz"), s.frequency_hz, 0.0, 1e4, " Hz")?;
            self.finite(&key("phase_rad"), s.phase_rad)?;
            sinusoids.push((a, s.frequency_hz, s.phase_rad));
        }
        let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let worst = norm(&constant) + sinusoids.iter().map(|(a, _, _)| norm(a)).sum::<f64>() + norm(&noise);
        let bound = match dist.bound {
            Some(b) if b.is_finite() && b >= worst - 1e-12 => b,
            Some(b) => {
                return Err(self.err(
                    "plant.disturbance.bound",
                    format!("a bound ≥ the worst case of the terms, {worst:.6} N·m, got {b}"),
                ));
            }
            None => worst,
        };
        Ok(DisturbanceFigures { constant, sinusoids, noise, bound })
    }

    /// `[plant.sensor]`: the noise amplitudes and the encoder step in their ranges.
    fn sensor(&self, s: &SensorSection) -> Result<(), ConfigError> {
        self.in_range("plant.sensor.position_noise", s.position_noise, 0.0, 1.0, " rad")?;
        self.in_range("plant.sensor.velocity_noise", s.velocity_noise, 0.0, 100.0, " rad/s")?;
        self.in_range("plant.sensor.encoder_step", s.encoder_step, 0.0, 1.0, " rad")?;
        Ok(())
    }

    /// `[controller]` gains: one number for all joints or one per joint, all `≥ 0` and finite,
    /// `μ > 0` (Λ positive definite); the scalar gains finite `≥ 0`; the design bound `> 0`.
    fn controller(&self, c: &ControllerSection, n: usize) -> Result<GainFigures, ConfigError> {
        let mut gains: Vec<Vec<f64>> = Vec::new();
        for (key, g) in [
            ("controller.k_a", &c.k_a),
            ("controller.k_c", &c.k_c),
            ("controller.mu", &c.mu),
            ("controller.design.k_a_max", &c.design.k_a_max),
            ("controller.design.k_c_max", &c.design.k_c_max),
            ("controller.design.mu_max", &c.design.mu_max),
        ] {
            let v = self.per_joint(key, g.values(), n)?;
            if let Some(x) = v.iter().find(|x| !(**x >= 0.0)) {
                return Err(self.err(key, format!("finite gains ≥ 0, got {x}")));
            }
            gains.push(v);
        }
        for (key, v) in [
            ("controller.k_s", c.k_s),
            ("controller.boundary_layer", c.boundary_layer),
            ("controller.adaptation_gain", c.adaptation_gain),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return Err(self.err(key, format!("a finite gain ≥ 0, got {v}")));
            }
        }
        if let Some(x) = gains[2].iter().find(|x| !(**x > 0.0)) {
            return Err(
                self.err("controller.mu", format!("μ > 0 for every joint (Λ must be positive definite), got {x}"))
            );
        }
        if let Some(e) = c.design.e_bound
            && !(e > 0.0 && e.is_finite())
        {
            return Err(self.err("controller.design.e_bound", format!("a bound > 0 rad, got {e}")));
        }
        let mut gains = gains.into_iter();
        let mut next = || gains.next().unwrap_or_default();
        let (k_a, k_c, mu) = (next(), next(), next());
        Ok(GainFigures { k_a, k_c, mu, design_max: [next(), next(), next()] })
    }

    /// `[trajectory]` shapes: per-joint vectors and `n` values per waypoint (the trajectory
    /// itself is built and checked by control/); returns `trajectory.file` resolved in `dir`.
    fn trajectory(&self, t: &TrajectorySection, n: usize, dir: &Path) -> Result<Option<PathBuf>, ConfigError> {
        for (key, v) in [
            ("trajectory.amplitude", &t.amplitude),
            ("trajectory.frequency_hz", &t.frequency_hz),
            ("trajectory.phase_rad", &t.phase_rad),
            ("trajectory.offset", &t.offset),
        ] {
            if let Some(v) = v {
                self.per_joint(key, v, n)?;
            }
        }
        if let Some(w) = &t.waypoints {
            for (i, p) in w.iter().enumerate() {
                if p.len() != n {
                    return Err(self.err(
                        "trajectory.waypoints",
                        format!("{n} values per waypoint, waypoint {} has {}", i + 1, p.len()),
                    ));
                }
            }
        }
        Ok(t.file.as_ref().map(|f| relative(dir, f)))
    }

    /// `[timing]`: the priority (1..=99, 0 none), a CPU of this machine, a dedicated core only
    /// with the spin wait, a spin window within the period `period_s`.
    fn timing(&self, tm: &TimingSection, period_s: f64) -> Result<(), ConfigError> {
        if !(1..=99).contains(&tm.priority) && tm.priority != 0 {
            return Err(
                self.err("timing.priority", format!("a SCHED_FIFO priority 1..=99 (0: none), got {}", tm.priority))
            );
        }
        let cpus = std::thread::available_parallelism().map(|c| c.get()).unwrap_or(1);
        if let Some(c) = tm.cpu
            && c >= cpus
        {
            return Err(self.err("timing.cpu", format!("a CPU of this machine, 0..={}, got {c}", cpus - 1)));
        }
        if tm.dedicated_core && tm.wait != WaitStrategy::Spin {
            return Err(self.err(
                "timing.dedicated_core",
                "a dedicated core spins the whole period: it needs wait = \"spin\"".to_string(),
            ));
        }
        if tm.warm_us as f64 >= period_s * 1e6 {
            return Err(self.err(
                "timing.warm_us",
                format!("a warm-up lead shorter than the period ({} µs), got {}", period_s * 1e6, tm.warm_us),
            ));
        }
        if tm.spin_us as f64 > period_s * 1e6 {
            return Err(self.err(
                "timing.spin_us",
                format!("a spin window ≤ the period ({} µs), got {}", period_s * 1e6, tm.spin_us),
            ));
        }
        Ok(())
    }

    /// `[safety]`: damping `≥ 0`, torque and rate limits `> 0` per joint, the envelope margin
    /// in range, at least one stale period and one miss before a fault.
    fn safety(&self, sf: &SafetySection, n: usize) -> Result<(), ConfigError> {
        if let Some(d) = &sf.damping {
            self.non_negative("safety.damping", &self.per_joint("safety.damping", d, n)?)?;
        }
        if let Some(d) = &sf.torque_limit {
            self.positive_limits("safety.torque_limit", d, n, "N·m")?;
        }
        if let Some(d) = &sf.torque_rate_limit {
            self.positive_limits("safety.torque_rate_limit", d, n, "N·m/s")?;
        }
        self.in_range("safety.envelope_margin", sf.envelope_margin, 0.0, 1e6, "")?;
        if sf.stale_periods == 0 || sf.max_consecutive_misses == 0 {
            return Err(self.err("safety", "stale_periods and max_consecutive_misses ≥ 1"));
        }
        Ok(())
    }

    /// `[service]`: the metrics address is `HOST:PORT` or a port.
    fn service(&self, s: &ServiceSection) -> Result<(), ConfigError> {
        if let Some(m) = &s.metrics
            && !metrics_address_ok(m)
        {
            return Err(self.err(
                "service.metrics",
                format!("an address HOST:PORT (e.g. \"127.0.0.1:9464\") or a port number, got {m:?}"),
            ));
        }
        Ok(())
    }
}

/// Unit coordinates of a named corner of a box of dimension `k`.
pub fn corner_coordinates(name: &str, k: usize) -> Option<Vec<f64>> {
    match name {
        "lower" => Some(vec![0.0; k]),
        "upper" => Some(vec![1.0; k]),
        bits if bits.len() == k && bits.bytes().all(|b| b == b'0' || b == b'1') => {
            Some(bits.bytes().map(|b| if b == b'1' { 1.0 } else { 0.0 }).collect())
        }
        _ => None,
    }
}
