//! The serde schema of the scenario file. Units are in the key names or the doc comments.
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The whole file.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// `[robot]`: which robot, which model.
    pub robot: RobotSection,
    /// `[plant]`: the true plant that rmc-sim plays.
    #[serde(default)]
    pub plant: PlantSection,
    /// `[controller]`: the law and its gains.
    #[serde(default)]
    pub controller: ControllerSection,
    /// `[trajectory]`: the desired motion.
    #[serde(default)]
    pub trajectory: TrajectorySection,
    /// `[timing]`: how the daemon keeps time.
    #[serde(default)]
    pub timing: TimingSection,
    /// `[safety]`: lifecycle, faults and output shaping of the daemon.
    #[serde(default)]
    pub safety: SafetySection,
    /// `[service]`: what the daemon offers operators (metrics, remote control).
    #[serde(default)]
    pub service: ServiceSection,
}

/// `[service]`.
#[derive(Debug, Clone, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ServiceSection {
    /// Serve Prometheus metrics (`GET /metrics`) on this address, `HOST:PORT` or a port
    /// (then on 127.0.0.1); absent: no metrics endpoint.
    #[serde(default)]
    pub metrics: Option<String>,
    /// Accept lifecycle requests (activate, deactivate, reset) from other hosts, which arrive on
    /// `rmc/<robot>/remote-control` through the tunnel; refused (and counted) when false.
    #[serde(default)]
    pub remote_control: bool,
}

/// What starts a control cycle.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum Trigger {
    /// The plant is the clock: wait for state k, answer with torque k.
    #[default]
    Event,
    /// The daemon's own absolute-time clock; each cycle reads the newest state.
    Periodic,
}

/// How the control thread waits.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum WaitStrategy {
    /// Block on the iceoryx2 listener (or the clock).
    Block,
    /// Busy-poll, in windows bounded by one period.
    Spin,
    /// Sleep until just before the expected arrival, spin a bounded window, then block.
    #[default]
    Hybrid,
}

/// `[timing]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TimingSection {
    /// Cycle trigger.
    #[serde(default)]
    pub trigger: Trigger,
    /// Wait strategy.
    #[serde(default)]
    pub wait: WaitStrategy,
    /// Spin window after the expected arrival (µs), hybrid and spin.
    #[serde(default = "default_spin_us")]
    pub spin_us: u64,
    /// Hybrid: wake this long before the expected arrival (µs).
    #[serde(default = "default_early_us")]
    pub wake_early_us: u64,
    /// Spin and hybrid waits: this long before the expected state or the periodic trigger's tick
    /// (µs), run the law's answer path on the last state and keep nothing, so that its code and
    /// data are in the caches when the state arrives after the idle part of the period; 0: never.
    /// Not in lockstep (the state follows the command at once).
    #[serde(default = "default_warm_us")]
    pub warm_us: u64,
    /// CPU of the control thread (default: the last CPU).
    #[serde(default)]
    pub cpu: Option<usize>,
    /// SCHED_FIFO priority of the control thread (0: do not ask).
    #[serde(default = "default_priority")]
    pub priority: u8,
    /// Refuse to run when SCHED_FIFO, affinity or mlockall is refused.
    #[serde(default)]
    pub require_realtime: bool,
    /// The control thread owns its CPU (isolcpus, nohz_full, and real-time throttling off:
    /// `sched_rt_runtime_us = -1`): the spin wait spins the whole period and never rests or
    /// blocks. Needs `wait = "spin"`; refused at start while the kernel throttles.
    #[serde(default)]
    pub dedicated_core: bool,
}

fn default_spin_us() -> u64 {
    50
}
fn default_early_us() -> u64 {
    100
}
fn default_warm_us() -> u64 {
    20
}
fn default_priority() -> u8 {
    80
}

impl Default for TimingSection {
    fn default() -> Self {
        Self {
            trigger: Trigger::Event,
            wait: WaitStrategy::Hybrid,
            spin_us: default_spin_us(),
            wake_early_us: default_early_us(),
            warm_us: default_warm_us(),
            cpu: None,
            priority: default_priority(),
            require_realtime: false,
            dedicated_core: false,
        }
    }
}

/// The torque applied while inactive or in fault.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum SafeTorque {
    /// τ = 0.
    Zero,
    /// τ = −K_d q̇.
    #[default]
    Damping,
    /// τ = G0(q) − K_d q̇.
    GravityDamping,
}

/// `[safety]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SafetySection {
    /// Activate the law as soon as states flow.
    #[serde(default = "default_true")]
    pub autostart: bool,
    /// Torque while inactive or in fault.
    #[serde(default)]
    pub safe_torque: SafeTorque,
    /// K_d of the safe torque (N·m·s/rad, per joint or one for all).
    #[serde(default)]
    pub damping: Option<Vec<f64>>,
    /// A state older than this many periods is stale: fault (plant gone).
    #[serde(default = "default_stale")]
    pub stale_periods: u32,
    /// This many consecutive deadline misses: fault.
    #[serde(default = "default_misses")]
    pub max_consecutive_misses: u32,
    /// Fault when ‖e(t)‖ exceeds (1 + margin) × the certified envelope (certified scenarios).
    #[serde(default = "default_margin")]
    pub envelope_margin: f64,
    /// Per-joint output saturation (N·m); default: plant.torque_limit.
    #[serde(default)]
    pub torque_limit: Option<Vec<f64>>,
    /// Per-joint torque-rate limit (N·m/s); none by default.
    #[serde(default)]
    pub torque_rate_limit: Option<Vec<f64>>,
}

fn default_true() -> bool {
    true
}
fn default_stale() -> u32 {
    50
}
fn default_misses() -> u32 {
    20
}
fn default_margin() -> f64 {
    0.5
}

impl Default for SafetySection {
    fn default() -> Self {
        Self {
            autostart: true,
            safe_torque: SafeTorque::Damping,
            damping: None,
            stale_periods: default_stale(),
            max_consecutive_misses: default_misses(),
            envelope_margin: default_margin(),
            torque_limit: None,
            torque_rate_limit: None,
        }
    }
}

/// A control law of `control/`.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum LawName {
    /// The paper's law: nominal feedforward on the desired trajectory, PD on e_s, −k_c‖e‖² e_s.
    #[default]
    Paper,
    /// PD on e_s plus nominal gravity G0(q).
    PdGravity,
    /// The paper's law with k_c = 0.
    PdFeedforward,
    /// Computed torque with the nominal model: M0(q)(q̈_d − K_v ė − K_p e) + C0 q̇ + G0.
    ComputedTorque,
    /// Slotine–Li passivity-based law with fixed nominal parameters.
    SlotineLi,
    /// Sliding mode with a boundary layer.
    SlidingMode,
    /// Adaptive Slotine–Li (regressor, projection onto Ψ).
    Adaptive,
}

/// Where the paper's feedforward is evaluated.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum FeedforwardMode {
    /// M0, C0, G0 tabulated along the known trajectory before activation.
    #[default]
    Precomputed,
    /// One modified-RNEA pass per cycle.
    Online,
}

/// `[controller]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ControllerSection {
    /// The law.
    #[serde(default)]
    pub law: LawName,
    /// Feedforward mode of the paper's law.
    #[serde(default)]
    pub feedforward: FeedforwardMode,
    /// k_a: PD gain on the sliding vector e_s (N·m·s/rad); one number (the paper's scalar
    /// gain) or one per joint (diagonal K_a).
    #[serde(default = "default_k_a")]
    pub k_a: Gain,
    /// k_c: gain of the robust term −‖e‖² K_c e_s (N·m·s/rad³), scalar or per joint.
    #[serde(default = "default_k_c")]
    pub k_c: Gain,
    /// μ: Λ = μ I, or diag(μ_i) per joint (1/s).
    #[serde(default = "default_mu")]
    pub mu: Gain,
    /// Sliding mode: switching gain (N·m).
    #[serde(default = "default_k_s")]
    pub k_s: f64,
    /// Sliding mode: boundary-layer width φ (rad/s).
    #[serde(default = "default_phi")]
    pub boundary_layer: f64,
    /// Adaptive law: adaptation gain Γ = γ I.
    #[serde(default = "default_gamma")]
    pub adaptation_gain: f64,
    /// Gain design for `rmcd bound`.
    #[serde(default)]
    pub design: DesignSection,
}

fn default_k_a() -> Gain {
    Gain::Scalar(200.0)
}
fn default_k_c() -> Gain {
    Gain::Scalar(1000.0)
}
fn default_mu() -> Gain {
    Gain::Scalar(2.0)
}

/// A gain of the law: one number for every joint (the paper's scalar gain) or one per joint
/// (a diagonal gain matrix).
#[derive(Debug, Clone, Serialize, PartialEq)]
#[serde(untagged)]
pub enum Gain {
    /// The same value for every joint.
    Scalar(f64),
    /// One value per joint.
    PerJoint(Vec<f64>),
}

impl Gain {
    /// The values as a slice (one entry for a scalar).
    pub fn values(&self) -> &[f64] {
        match self {
            Gain::Scalar(v) => std::slice::from_ref(v),
            Gain::PerJoint(v) => v,
        }
    }
    /// Whether it is one number.
    pub fn is_scalar(&self) -> bool {
        matches!(self, Gain::Scalar(_))
    }
}

impl<'de> Deserialize<'de> for Gain {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Gain, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = Gain;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number, or an array of numbers (one per joint)")
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<Gain, E> {
                Ok(Gain::Scalar(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<Gain, E> {
                Ok(Gain::Scalar(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<Gain, E> {
                Ok(Gain::Scalar(v as f64))
            }
            fn visit_seq<A: serde::de::SeqAccess<'de>>(self, mut seq: A) -> Result<Gain, A::Error> {
                let mut out = Vec::new();
                while let Some(x) = seq.next_element::<f64>()? {
                    out.push(x);
                }
                Ok(Gain::PerJoint(out))
            }
        }
        d.deserialize_any(V)
    }
}
fn default_k_s() -> f64 {
    5.0
}
fn default_phi() -> f64 {
    0.05
}
fn default_gamma() -> f64 {
    0.01
}

impl Default for ControllerSection {
    fn default() -> Self {
        Self {
            law: LawName::Paper,
            feedforward: FeedforwardMode::Precomputed,
            k_a: default_k_a(),
            k_c: default_k_c(),
            mu: default_mu(),
            k_s: default_k_s(),
            boundary_layer: default_phi(),
            adaptation_gain: default_gamma(),
            design: DesignSection::default(),
        }
    }
}

/// `[controller.design]`: what `rmcd bound` should look for.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DesignSection {
    /// The requested ultimate bound on ‖e‖ (rad); none: only report.
    #[serde(default)]
    pub e_bound: Option<f64>,
    /// Largest k_a allowed (scalar or per joint).
    #[serde(default = "default_k_a_max")]
    pub k_a_max: Gain,
    /// Largest k_c allowed (scalar or per joint).
    #[serde(default = "default_k_c_max")]
    pub k_c_max: Gain,
    /// Largest μ allowed (scalar or per joint).
    #[serde(default = "default_mu_max")]
    pub mu_max: Gain,
    /// Deadline misses in a row that the sampled-data certificate covers, with the plant's
    /// `hold` miss policy: the torque's age is then at most `(misses + 1) P + D`.
    #[serde(default)]
    pub misses: u32,
    /// Design per-joint gains (`true`) or one scalar gain each, as the paper's law (`false`).
    #[serde(default = "default_per_joint")]
    pub per_joint: bool,
}

fn default_per_joint() -> bool {
    true
}

fn default_k_a_max() -> Gain {
    Gain::Scalar(5000.0)
}
fn default_k_c_max() -> Gain {
    Gain::Scalar(1e6)
}
fn default_mu_max() -> Gain {
    Gain::Scalar(50.0)
}

impl Default for DesignSection {
    fn default() -> Self {
        Self {
            e_bound: None,
            k_a_max: default_k_a_max(),
            k_c_max: default_k_c_max(),
            mu_max: default_mu_max(),
            misses: 0,
            per_joint: default_per_joint(),
        }
    }
}

/// The kind of desired trajectory.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum TrajectoryKind {
    /// q_d,i = offset_i + amplitude_i sin(2π f_i t + phase_i).
    #[default]
    Sinusoid,
    /// Quintic (minimum-jerk, rest-to-rest) segments through waypoints.
    Quintic,
    /// Slotine–Li's benchmark: q_d1 = 30°(1 − cos 2πt), q_d2 = 45°(1 − cos 2πt).
    SlotineLi,
    /// Samples from a CSV file (time, q_d…[, q̇_d…, q̈_d…]); a C² cubic spline when only q_d.
    Csv,
}

/// `[trajectory]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct TrajectorySection {
    /// The kind.
    #[serde(default)]
    pub kind: TrajectoryKind,
    /// Sinusoid: amplitude per joint (rad), or one for all.
    #[serde(default)]
    pub amplitude: Option<Vec<f64>>,
    /// Sinusoid: frequency per joint (Hz).
    #[serde(default)]
    pub frequency_hz: Option<Vec<f64>>,
    /// Sinusoid: phase per joint (rad).
    #[serde(default)]
    pub phase_rad: Option<Vec<f64>>,
    /// Sinusoid: offset per joint (rad); default `plant.initial_q`.
    #[serde(default)]
    pub offset: Option<Vec<f64>>,
    /// Quintic: waypoints (rad), the first is the start.
    #[serde(default)]
    pub waypoints: Option<Vec<Vec<f64>>>,
    /// Quintic: duration of each segment (s).
    #[serde(default)]
    pub durations_s: Option<Vec<f64>>,
    /// CSV: the file.
    #[serde(default)]
    pub file: Option<PathBuf>,
}

/// `[robot]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct RobotSection {
    /// Robot name: the `<robot>` of the `rmc/<robot>/…` services.
    #[serde(default = "default_robot_name")]
    pub name: String,
    /// A built-in model (`slotine-li-2link`, `kelly-2link`, `panda`, `ur5`, `ur5e`).
    #[serde(default)]
    pub builtin: Option<String>,
    /// A URDF file.
    #[serde(default)]
    pub urdf: Option<PathBuf>,
    /// An MJCF (MuJoCo XML) file.
    #[serde(default)]
    pub mjcf: Option<PathBuf>,
    /// URDF/MJCF base link (body).
    #[serde(default)]
    pub base: Option<String>,
    /// URDF/MJCF tip link (body).
    #[serde(default)]
    pub tip: Option<String>,
    /// URDF/MJCF joints locked at a value (rad or m).
    #[serde(default)]
    pub lock: BTreeMap<String, f64>,
    /// A model in rmc's TOML format.
    #[serde(default)]
    pub model: Option<PathBuf>,
    /// Gravity in the base frame (m/s²), overriding the model's.
    #[serde(default)]
    pub gravity: Option<[f64; 3]>,
    /// Armature (reflected rotor inertia, kg·m² or kg) per joint, or one for all, overriding
    /// the model's (URDF has none; MJCF and TOML models may carry their own).
    #[serde(default)]
    pub armature: Option<Vec<f64>>,
}

fn default_robot_name() -> String {
    "arm0".into()
}

/// How the plant treats a torque that did not arrive by the deadline.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum MissPolicy {
    /// Keep applying the last torque received.
    #[default]
    Hold,
    /// Apply zero torque.
    Zero,
    /// Apply `−miss_damping · q̇`.
    Damp,
}

/// The integrator of the true dynamics.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum Integrator {
    /// Classical 4th-order Runge–Kutta with the torque held over the period.
    #[default]
    Rk4,
}

/// `[plant]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PlantSection {
    /// Control period P (s).
    #[serde(default = "default_period")]
    pub period_s: f64,
    /// Deadline D ≤ P after each state's publication (s); default P.
    #[serde(default)]
    pub deadline_s: Option<f64>,
    /// The arm's own actuation delay δ_a (s): a torque takes effect at the joints δ_a after the
    /// controller's answer reaches the plant (the drive's bus and current loop), on top of the
    /// controller's response; 0 to 16 periods, default 0. The plant keeps the torques in flight
    /// and switches to each at its time; the sampled-data certificate adds δ_a to the torque's
    /// worst age `h`.
    #[serde(default)]
    pub actuation_delay_s: f64,
    /// Integrator.
    #[serde(default)]
    pub integrator: Integrator,
    /// Integrator substeps per period.
    #[serde(default = "default_substeps")]
    pub substeps: u32,
    /// What a missed deadline does.
    #[serde(default)]
    pub miss_policy: MissPolicy,
    /// Damping for `miss_policy = "damp"` (N·m·s/rad per joint, or one value for all).
    #[serde(default)]
    pub miss_damping: Option<Vec<f64>>,
    /// Initial joint positions (rad or m); default zeros (or `initial_keyframe`).
    #[serde(default)]
    pub initial_q: Option<Vec<f64>>,
    /// Initial joint positions from a named `<keyframe>` of an MJCF model (instead of
    /// `initial_q`).
    #[serde(default)]
    pub initial_keyframe: Option<String>,
    /// Initial joint velocities; default zeros.
    #[serde(default)]
    pub initial_qd: Option<Vec<f64>>,
    /// Actuator limits |τ_i| (N·m), enforced by the plant whatever it receives; default: the
    /// model's effort limits, else none.
    #[serde(default)]
    pub torque_limit: Option<Vec<f64>>,
    /// Seed of every random draw of the plant (parameters, noise).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// The box Ψ of the inertial parameters.
    #[serde(default)]
    pub uncertainty: UncertaintySection,
    /// An unknown payload at the tip.
    #[serde(default)]
    pub payload: Option<PayloadSection>,
    /// How the true parameters Θ are drawn from Ψ.
    #[serde(default)]
    pub draw: DrawSection,
    /// Joint friction.
    #[serde(default)]
    pub friction: FrictionSection,
    /// A bounded external disturbance torque.
    #[serde(default)]
    pub disturbance: DisturbanceSection,
    /// Sensor noise and quantization.
    #[serde(default)]
    pub sensor: SensorSection,
}

fn default_period() -> f64 {
    0.001
}
fn default_substeps() -> u32 {
    4
}
fn default_seed() -> u64 {
    1
}

impl Default for PlantSection {
    fn default() -> Self {
        Self {
            period_s: default_period(),
            deadline_s: None,
            actuation_delay_s: 0.0,
            integrator: Integrator::Rk4,
            substeps: default_substeps(),
            miss_policy: MissPolicy::Hold,
            miss_damping: None,
            initial_q: None,
            initial_keyframe: None,
            initial_qd: None,
            torque_limit: None,
            seed: default_seed(),
            uncertainty: UncertaintySection::default(),
            payload: None,
            draw: DrawSection::default(),
            friction: FrictionSection::default(),
            disturbance: DisturbanceSection::default(),
            sensor: SensorSection::default(),
        }
    }
}

/// `[plant.uncertainty]`: half-widths of Ψ around the model's parameters.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct UncertaintySection {
    /// Relative half-width of every mass: m ∈ m₀ (1 ± mass).
    #[serde(default)]
    pub mass: f64,
    /// Absolute half-width of every centre-of-mass coordinate (m).
    #[serde(default)]
    pub com: f64,
    /// Relative half-width of every inertia about the centre of mass.
    #[serde(default)]
    pub inertia: f64,
    /// Relative half-width of every joint's armature: a ∈ a₀ (1 ± armature). Default 0: known.
    #[serde(default)]
    pub armature: f64,
    /// Relative half-width of every joint's viscous damping (the model's `damping`).
    #[serde(default)]
    pub damping: f64,
    /// Relative half-width of every joint's dry friction (the model's `frictionloss`).
    #[serde(default)]
    pub frictionloss: f64,
    /// Per-link overrides, `[[plant.uncertainty.link]]`.
    #[serde(default)]
    pub link: Vec<LinkUncertainty>,
}

/// `[[plant.uncertainty.link]]`: one link's own box.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct LinkUncertainty {
    /// The link's name.
    pub link: String,
    /// Absolute mass range [lo, hi] (kg).
    #[serde(default)]
    pub mass_range: Option<[f64; 2]>,
    /// Relative mass half-width.
    #[serde(default)]
    pub mass: Option<f64>,
    /// Centre-of-mass half-width (m).
    #[serde(default)]
    pub com: Option<f64>,
    /// Relative inertia half-width.
    #[serde(default)]
    pub inertia: Option<f64>,
    /// Relative armature half-width of the joint that moves this link.
    #[serde(default)]
    pub armature: Option<f64>,
    /// Relative damping half-width of the joint that moves this link.
    #[serde(default)]
    pub damping: Option<f64>,
    /// Relative frictionloss half-width of the joint that moves this link.
    #[serde(default)]
    pub frictionloss: Option<f64>,
}

/// `[plant.payload]`: a solid sphere rigidly held at the tip.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PayloadSection {
    /// Mass range [lo, hi] (kg).
    pub mass: [f64; 2],
    /// Nominal centre of mass in the tip frame (m).
    #[serde(default)]
    pub com: [f64; 3],
    /// Half-width of the centre-of-mass box (m).
    #[serde(default)]
    pub com_range: f64,
    /// Sphere radius (m); 0 is a point mass.
    #[serde(default)]
    pub radius: f64,
}

/// How Θ is drawn.
#[derive(Debug, Clone, Copy, Deserialize, Serialize, PartialEq, Eq, Default)]
#[serde(rename_all = "lowercase")]
pub enum DrawMode {
    /// Uniform in Ψ, seeded by `plant.seed`.
    #[default]
    Uniform,
    /// The midpoint of Ψ (the controller's nominal Θ0).
    Nominal,
    /// A named corner of Ψ (`draw.corner`).
    Corner,
    /// Explicit unit coordinates (`draw.u`).
    Explicit,
}

/// `[plant.draw]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct DrawSection {
    /// The mode.
    #[serde(default)]
    pub mode: DrawMode,
    /// For `corner`: `lower` (every coordinate at its low end), `upper`, or a string of 0/1,
    /// one per unit coordinate.
    #[serde(default)]
    pub corner: Option<String>,
    /// For `explicit`: unit coordinates in [0, 1], 5 per body (mass, com x, y, z, inertia
    /// scale), then 4 for the payload (mass, com x, y, z) if there is one, then 3 per joint
    /// (armature, damping, frictionloss) if any of them is uncertain.
    #[serde(default)]
    pub u: Option<Vec<f64>>,
}

/// A per-joint coefficient with its uncertainty.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Coefficient {
    /// Nominal value per joint (or one value for all).
    pub value: Vec<f64>,
    /// Relative half-width of the true value around the nominal.
    #[serde(default)]
    pub range: f64,
}

/// `[plant.friction.coulomb]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct CoulombSection {
    /// Nominal Coulomb level per joint (N·m).
    pub value: Vec<f64>,
    /// Relative half-width.
    #[serde(default)]
    pub range: f64,
    /// Velocity scale of the smooth sign `tanh(q̇ / smoothing)` (rad/s).
    #[serde(default = "default_smoothing")]
    pub smoothing: f64,
}

fn default_smoothing() -> f64 {
    0.01
}

/// `[plant.friction.gaz]`: `τ_f = φ1/(1+e^(−φ2(q̇+φ3))) − φ1/(1+e^(−φ2 φ3))` (Gaz et al. 2019).
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GazSection {
    /// φ1 per joint (N·m).
    pub phi1: Vec<f64>,
    /// φ2 per joint (s/rad).
    pub phi2: Vec<f64>,
    /// φ3 per joint (rad/s).
    pub phi3: Vec<f64>,
    /// Relative half-width applied to φ1.
    #[serde(default)]
    pub range: f64,
}

/// `[plant.friction]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct FrictionSection {
    /// Viscous `b q̇` (N·m·s/rad).
    #[serde(default)]
    pub viscous: Option<Coefficient>,
    /// Coulomb `f_c tanh(q̇/ε)`.
    #[serde(default)]
    pub coulomb: Option<CoulombSection>,
    /// Gaz's sigmoid model.
    #[serde(default)]
    pub gaz: Option<GazSection>,
}

/// One sinusoid of the disturbance.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Sinusoid {
    /// Amplitude per joint (N·m).
    pub amplitude: Vec<f64>,
    /// Frequency (Hz).
    pub frequency_hz: f64,
    /// Phase (rad).
    #[serde(default)]
    pub phase_rad: f64,
}

/// `[plant.disturbance]`: `T_d(t) = constant + Σ a sin(2πft + φ) + noise`, noise uniform in
/// ±`noise` per joint (seeded).
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct DisturbanceSection {
    /// Constant part per joint (N·m).
    #[serde(default)]
    pub constant: Option<Vec<f64>>,
    /// Sinusoids, `[[plant.disturbance.sinusoid]]`.
    #[serde(default)]
    pub sinusoid: Vec<Sinusoid>,
    /// Noise amplitude per joint (N·m).
    #[serde(default)]
    pub noise: Option<Vec<f64>>,
    /// The declared bound on ‖T_d‖ (N·m); must cover the worst case of the terms above.
    /// Default: that worst case.
    #[serde(default)]
    pub bound: Option<f64>,
}

/// `[plant.sensor]`.
#[derive(Debug, Clone, Deserialize, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct SensorSection {
    /// Uniform position noise half-width (rad or m).
    #[serde(default)]
    pub position_noise: f64,
    /// Uniform velocity noise half-width (rad/s or m/s).
    #[serde(default)]
    pub velocity_noise: f64,
    /// Encoder quantization step (rad or m); 0 = none.
    #[serde(default)]
    pub encoder_step: f64,
}
