//! `rmcd model`: load a model and print its joints, M, C, G and, on request, inverse or
//! forward dynamics.
use super::parse;
use anyhow::{Result, bail};
use clap::{ArgGroup, Args};
use rmc_dynamics::{
    JointKind, JointMatrix, JointVector, Model, ModelSource, UrdfOptions, Vec3, Workspace, coriolis_matrix, crba,
    forward_dynamics, gravity, joint_vector, rnea, toml_model,
};
use serde_json::json;
use std::path::PathBuf;

/// Arguments of `rmcd model`.
#[derive(Debug, Args)]
#[command(group(ArgGroup::new("source").required(true).args(["builtin", "urdf", "mjcf", "model"])))]
#[command(group(ArgGroup::new("chain").multiple(true).args(["urdf", "mjcf"])))]
pub struct ModelArgs {
    /// A built-in model: slotine-li-2link, kelly-2link, panda, ur5, ur5e.
    #[arg(long, value_name = "NAME")]
    pub builtin: Option<String>,
    /// A URDF file; the chain runs from --base to --tip.
    #[arg(long, value_name = "FILE")]
    pub urdf: Option<PathBuf>,
    /// An MJCF (MuJoCo XML) file; the chain runs from --base to --tip (bodies).
    #[arg(long, value_name = "FILE")]
    pub mjcf: Option<PathBuf>,
    /// URDF base link or MJCF base body (default: the root link, the MJCF world).
    #[arg(long, value_name = "LINK", requires = "chain")]
    pub base: Option<String>,
    /// URDF tip link or MJCF tip body (default: the single leaf, or the end of the only moving branch).
    #[arg(long, value_name = "LINK", requires = "chain")]
    pub tip: Option<String>,
    /// Hold a URDF or MJCF joint at a value (rad or m; MJCF: its qpos); repeatable.
    #[arg(long, value_name = "JOINT=VALUE", requires = "chain", allow_hyphen_values = true)]
    pub lock: Vec<String>,
    /// Armature (reflected rotor inertia, kg·m² or kg) per joint in chain order, or one value
    /// for all: sets it for a URDF (which has none), overrides the model's otherwise.
    #[arg(long, value_name = "A1,A2,...")]
    pub armature: Option<String>,
    /// Use a named keyframe of the model (MJCF <keyframe>) as --q.
    #[arg(long, value_name = "NAME", conflicts_with = "q")]
    pub keyframe: Option<String>,
    /// A model in rmc's TOML format.
    #[arg(long, value_name = "FILE.toml")]
    pub model: Option<PathBuf>,
    /// Gravity in the base frame, m/s² (default: the model's, −9.81 along z for URDF).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub gravity: Option<String>,
    /// Joint positions (rad or m), one per joint in chain order.
    #[arg(long, value_name = "Q1,Q2,...", allow_hyphen_values = true, required_unless_present_any = ["export_toml", "keyframe"])]
    pub q: Option<String>,
    /// Joint velocities (rad/s or m/s); default zeros.
    #[arg(long, value_name = "QD1,...", allow_hyphen_values = true)]
    pub qd: Option<String>,
    /// Joint accelerations: also print the inverse-dynamics torque τ = M q̈ + C q̇ + G.
    #[arg(long, value_name = "QDD1,...", allow_hyphen_values = true)]
    pub qdd: Option<String>,
    /// Joint torques: also print the forward-dynamics acceleration q̈ = M⁻¹ (τ − C q̇ − G).
    #[arg(long, value_name = "TAU1,...", allow_hyphen_values = true)]
    pub tau: Option<String>,
    /// Print one JSON object with keys joints, armature, damping, frictionloss, M, sigma_M
    /// ([σmin, σmax]), C, G (and tau / qdd when asked).
    #[arg(long)]
    pub json: bool,
    /// Print the loaded model in rmc's TOML format (fixed joints merged) and exit.
    #[arg(long)]
    pub export_toml: bool,
}

impl ModelArgs {
    /// The model the arguments name.
    pub fn source(&self) -> Result<ModelSource> {
        Ok(if let Some(name) = &self.builtin {
            ModelSource::Builtin(name.clone())
        } else if self.urdf.is_some() || self.mjcf.is_some() {
            let lock = self.lock.iter().map(|l| parse::lock(l)).collect::<Result<Vec<_>>>()?;
            let opts =
                UrdfOptions { base: self.base.clone(), tip: self.tip.clone(), lock, gravity: None, armature: None };
            match (&self.urdf, &self.mjcf) {
                (Some(path), _) => ModelSource::Urdf(path.clone(), opts),
                (_, Some(path)) => ModelSource::Mjcf(path.clone(), opts),
                _ => unreachable!("one of them is set"),
            }
        } else if let Some(path) = &self.model {
            ModelSource::Toml(path.clone())
        } else {
            bail!("one of --builtin, --urdf, --mjcf or --model is required")
        })
    }
}

fn rows(m: &JointMatrix, n: usize) -> Vec<Vec<f64>> {
    (0..n).map(|i| (0..n).map(|j| m[(i, j)]).collect()).collect()
}

fn entries(v: &JointVector, n: usize) -> Vec<f64> {
    v.iter().take(n).copied().collect()
}

fn print_matrix(title: &str, m: &JointMatrix, n: usize) {
    println!("{title}");
    for i in 0..n {
        let row: Vec<String> = (0..n).map(|j| format!("{:>12.6}", m[(i, j)])).collect();
        println!("  [{}]", row.join(" "));
    }
}

fn print_vector(title: &str, v: &JointVector, n: usize) {
    let row: Vec<String> = (0..n).map(|i| format!("{:>12.6}", v[i])).collect();
    println!("{title}\n  [{}]", row.join(" "));
}

/// Runs `rmcd model`: loads the model ([`load`]), reads the state ([`Point::of`]), evaluates
/// the dynamics there ([`Dynamics::at`]) and prints them (JSON or text).
pub fn run(args: &ModelArgs) -> Result<()> {
    let model = load(args)?;
    if args.export_toml {
        print!("{}", toml_model::to_toml(&model));
        return Ok(());
    }
    let point = Point::of(args, &model)?;
    let d = Dynamics::at(&model, &point);
    if args.json {
        print_json(&model, &d);
    } else {
        print_text(&model, &point.q, &d);
    }
    Ok(())
}

/// The model the arguments name, with `--gravity` and `--armature` applied.
fn load(args: &ModelArgs) -> Result<Model> {
    let mut model: Model = args.source()?.load()?;
    if let Some(g) = &args.gravity {
        let g = parse::numbers("--gravity", g)?;
        if g.len() != 3 {
            bail!("--gravity: expected three numbers X,Y,Z (m/s²), got {}", g.len());
        }
        model = model.with_gravity(Vec3::new(g[0], g[1], g[2]));
    }
    if let Some(a) = &args.armature {
        let a = parse::numbers("--armature", a)?;
        let a = if a.len() == 1 { vec![a[0]; model.dof()] } else { a };
        model = model.with_armature(&a).map_err(|e| {
            let what = if e.element == "armature" { e.message } else { e.to_string() };
            anyhow::anyhow!("--armature: {what}")
        })?;
    }
    Ok(model)
}

/// The state asked for: `q` (or a keyframe's), `q̇` (default zeros), and optionally `q̈`
/// (inverse dynamics) and `τ` (forward dynamics).
struct Point {
    q: JointVector,
    qd: JointVector,
    qdd: Option<JointVector>,
    tau: Option<JointVector>,
}

impl Point {
    /// From `--q`/`--keyframe`, `--qd`, `--qdd`, `--tau`, each checked against the joint count.
    fn of(args: &ModelArgs, model: &Model) -> Result<Point> {
        let vector = |option: &str, text: &Option<String>| -> Result<Option<JointVector>> {
            match text {
                None => Ok(None),
                Some(t) => Ok(Some(model.check_len(option, &parse::numbers(option, t)?)?)),
            }
        };
        let q = match (&args.keyframe, vector("--q", &args.q)?) {
            (Some(k), _) => match model.keyframe(k) {
                Some(q) => joint_vector(q),
                None => {
                    let names: Vec<&str> = model.keyframes().iter().map(|(n, _)| n.as_str()).collect();
                    if names.is_empty() {
                        bail!("--keyframe {k}: the model has no keyframes (MJCF <keyframe> only)")
                    }
                    bail!("--keyframe {k}: expected one of the model's keyframes {}", names.join(", "))
                }
            },
            (None, Some(q)) => q,
            (None, None) => bail!("--q is required"),
        };
        let qd = vector("--qd", &args.qd)?.unwrap_or_else(JointVector::zeros);
        Ok(Point { q, qd, qdd: vector("--qdd", &args.qdd)?, tau: vector("--tau", &args.tau)? })
    }
}

/// The dynamics at a [`Point`]: `M(q)` (CRBA), `C(q, q̇)` (Christoffel), `G(q)`, σmin/σmax of
/// `M`, and on request `τ = M q̈ + C q̇ + G` (RNEA) and `q̈ = M⁻¹ (τ − C q̇ − G)`.
struct Dynamics {
    m: JointMatrix,
    c: JointMatrix,
    g: JointVector,
    sigma: (f64, f64),
    tau: Option<JointVector>,
    acc: Option<JointVector>,
}

impl Dynamics {
    fn at(model: &Model, p: &Point) -> Dynamics {
        let n = model.dof();
        let mut ws = Workspace::new();
        let mut m = JointMatrix::zeros();
        let mut c = JointMatrix::zeros();
        crba(model, &mut ws, &p.q, &mut m);
        coriolis_matrix(model, &mut ws, &p.q, &p.qd, &mut c);
        let g = gravity(model, &mut ws, &p.q);
        let tau = p.qdd.map(|a| rnea(model, &mut ws, &p.q, &p.qd, &a));
        let acc = p.tau.map(|t| forward_dynamics(model, &mut ws, &p.q, &p.qd, &t));
        let eig = m.view((0, 0), (n, n)).clone_owned().symmetric_eigenvalues();
        Dynamics { m, c, g, sigma: (eig.min(), eig.max()), tau, acc }
    }
}

/// One JSON object: joints, armature, damping, frictionloss, M, sigma_M, C, G (tau, qdd).
fn print_json(model: &Model, d: &Dynamics) {
    let n = model.dof();
    let mut obj = json!({
        "joints": model.joint_names(),
        "armature": entries(model.armature(), n),
        "damping": model.damping(),
        "frictionloss": model.frictionloss(),
        "M": rows(&d.m, n),
        "sigma_M": [d.sigma.0, d.sigma.1],
        "C": rows(&d.c, n),
        "G": entries(&d.g, n),
    });
    if let Some(t) = &d.tau {
        obj["tau"] = json!(entries(t, n));
    }
    if let Some(a) = &d.acc {
        obj["qdd"] = json!(entries(a, n));
    }
    println!("{obj}");
}

/// The text report: the model's header and joints ([`print_joints`]), then M, C, G (τ, q̈)
/// with their units.
fn print_text(model: &Model, q: &JointVector, d: &Dynamics) {
    let n = model.dof();
    print_joints(model, q);
    let revolute = model.joints().iter().all(|j| j.kind == JointKind::Revolute);
    let [um, uc, ut, ua] = if revolute {
        ["kg·m²", "kg·m²/s", "N·m", "rad/s²"]
    } else {
        ["kg·m², kg·m or kg by joint pair", "kg·m²/s, kg·m/s or kg/s", "N·m or N", "rad/s² or m/s²"]
    };
    print_matrix(&format!("M(q) ({um}), armature included:"), &d.m, n);
    println!("  σmin(M) = {:.6}, σmax(M) = {:.6} ({um})", d.sigma.0, d.sigma.1);
    print_matrix(&format!("C(q, q̇), Christoffel ({uc}):"), &d.c, n);
    print_vector(&format!("G(q) ({ut}):"), &d.g, n);
    if let Some(t) = &d.tau {
        print_vector(&format!("τ = M q̈ + C q̇ + G ({ut}):"), t, n);
    }
    if let Some(a) = &d.acc {
        print_vector(&format!("q̈ = M⁻¹ (τ − C q̇ − G) ({ua}):"), a, n);
    }
}

/// The model's name, base and tip, moving mass and gravity; each joint with its kind, axis,
/// position `q`, limits and (when set) armature, damping and friction loss.
fn print_joints(model: &Model, q: &JointVector) {
    let n = model.dof();
    let total_mass: f64 = (0..n).map(|i| model.body(i).mass).sum();
    println!(
        "model {} — {n} joints, base '{}', tip '{}', moving mass {total_mass:.4} kg, gravity [{}] m/s²",
        model.name(),
        model.base_link(),
        model.tip_link(),
        model.gravity().iter().map(|x| format!("{x}")).collect::<Vec<_>>().join(", ")
    );
    println!("joints (chain order):");
    for (i, j) in model.joints().iter().enumerate() {
        let (kind, unit) = match j.kind {
            JointKind::Revolute => ("revolute", "rad"),
            JointKind::Prismatic => ("prismatic", "m"),
        };
        let limits = j.limits.position.map_or("unlimited".to_string(), |(lo, hi)| format!("[{lo}, {hi}] {unit}"));
        println!(
            "  {i:>2} {:<24} {kind:<9} axis [{:.3}, {:.3}, {:.3}]  q = {:.6} {unit}  limits {limits}",
            j.name, j.axis.x, j.axis.y, j.axis.z, q[i]
        );
        let d = &j.dynamics;
        if *d != rmc_dynamics::JointDynamics::default() {
            println!(
                "     armature {} {}  damping {} {}  frictionloss {} {}",
                d.armature,
                if j.kind == JointKind::Revolute { "kg·m²" } else { "kg" },
                d.damping,
                if j.kind == JointKind::Revolute { "N·m·s/rad" } else { "N·s/m" },
                d.frictionloss,
                if j.kind == JointKind::Revolute { "N·m" } else { "N" },
            );
        }
    }
}
