//! Lifecycle (`inactive` → `active` → `fault`, back to `inactive` by reset), fault detection,
//! safe torques and output shaping. Pure functions of the state; no I/O.
use rmc_dynamics::{JointVector, Model, Workspace, gravity};

/// The daemon's state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum Lifecycle {
    /// Answering with the safe torque, waiting for `activate`.
    Inactive = 0,
    /// The control law drives the robot.
    Active = 1,
    /// A fault happened: safe torque until `reset`.
    Fault = 2,
}

impl Lifecycle {
    /// Every state, in number order.
    pub const ALL: [Lifecycle; 3] = [Lifecycle::Inactive, Lifecycle::Active, Lifecycle::Fault];
    /// Its name where people read it (status, summaries, logs): `inactive`, `active`, `fault`.
    pub fn name(self) -> &'static str {
        match self {
            Lifecycle::Inactive => "inactive",
            Lifecycle::Active => "active",
            Lifecycle::Fault => "fault",
        }
    }
    /// From its number (as in the status message and the `lifecycle` of [`super::rt_loop::Shared`]);
    /// a number past the last state reads as `Fault`.
    pub fn from_u32(v: u32) -> Lifecycle {
        match v {
            0 => Lifecycle::Inactive,
            1 => Lifecycle::Active,
            _ => Lifecycle::Fault,
        }
    }
}

/// Why the daemon went to fault.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum FaultCause {
    /// No fault.
    None = 0,
    /// A state with NaN/Inf or the wrong joint count.
    InvalidState = 1,
    /// A joint beyond its position limit.
    PositionLimit = 2,
    /// A joint beyond its velocity limit.
    VelocityLimit = 3,
    /// No fresh state for `stale_periods` periods.
    StaleState = 4,
    /// `max_consecutive_misses` deadline misses in a row.
    DeadlineMisses = 5,
    /// ‖e‖ left the certified envelope by more than the margin: the plant is outside Ψ.
    EnvelopeExceeded = 6,
    /// The law produced a non-finite torque (absurd but finite state values).
    NonFiniteTorque = 7,
}

impl FaultCause {
    /// A short description.
    pub fn text(self) -> &'static str {
        match self {
            FaultCause::None => "none",
            FaultCause::InvalidState => "invalid state (non-finite or wrong joint count)",
            FaultCause::PositionLimit => "joint position limit exceeded",
            FaultCause::VelocityLimit => "joint velocity limit exceeded",
            FaultCause::StaleState => "stale state (plant gone)",
            FaultCause::DeadlineMisses => "consecutive deadline misses",
            FaultCause::EnvelopeExceeded => "tracking error left the certified envelope (plant outside Ψ?)",
            FaultCause::NonFiniteTorque => "the law's torque was not finite (absurd state values)",
        }
    }
    /// From its number.
    pub fn from_u32(v: u32) -> FaultCause {
        match v {
            1 => FaultCause::InvalidState,
            2 => FaultCause::PositionLimit,
            3 => FaultCause::VelocityLimit,
            4 => FaultCause::StaleState,
            5 => FaultCause::DeadlineMisses,
            6 => FaultCause::EnvelopeExceeded,
            7 => FaultCause::NonFiniteTorque,
            _ => FaultCause::None,
        }
    }
}

/// Position and velocity limits of the model, per joint (±∞ where unknown).
#[derive(Debug, Clone)]
pub struct Limits {
    lo: JointVector,
    hi: JointVector,
    vmax: JointVector,
    n: usize,
}

impl Limits {
    /// From the model, widened by `margin` (rad, rad/s).
    pub fn of(model: &Model, margin: f64) -> Limits {
        let n = model.dof();
        let mut l = Limits {
            lo: JointVector::repeat(f64::NEG_INFINITY),
            hi: JointVector::repeat(f64::INFINITY),
            vmax: JointVector::repeat(f64::INFINITY),
            n,
        };
        for (i, j) in model.joints().iter().enumerate() {
            if let Some((a, b)) = j.limits.position {
                l.lo[i] = a - margin;
                l.hi[i] = b + margin;
            }
            if let Some(v) = j.limits.velocity {
                l.vmax[i] = v * 1.5 + margin;
            }
        }
        l
    }
    /// The first violated limit.
    #[inline]
    pub fn check(&self, q: &JointVector, qd: &JointVector) -> Option<FaultCause> {
        for i in 0..self.n {
            if q[i] < self.lo[i] || q[i] > self.hi[i] {
                return Some(FaultCause::PositionLimit);
            }
            if qd[i].abs() > self.vmax[i] {
                return Some(FaultCause::VelocityLimit);
            }
        }
        None
    }
}

/// The safe torque: zero, `−K_d q̇`, or `G0(q) − K_d q̇`.
#[inline]
pub fn safe_torque(
    kind: rmc_config::SafeTorque,
    model: &Model,
    ws: &mut Workspace,
    kd: &JointVector,
    q: &JointVector,
    qd: &JointVector,
) -> JointVector {
    match kind {
        rmc_config::SafeTorque::Zero => JointVector::zeros(),
        rmc_config::SafeTorque::Damping => -kd.component_mul(qd),
        rmc_config::SafeTorque::GravityDamping => gravity(model, ws, q) - kd.component_mul(qd),
    }
}

/// Per-joint saturation and an optional rate limit. Returns whether anything was clipped.
#[inline]
pub fn shape(
    tau: &mut JointVector,
    last: &JointVector,
    limit: &JointVector,
    rate: Option<&JointVector>,
    dt: f64,
    n: usize,
) -> bool {
    let mut clipped = false;
    for i in 0..n {
        let mut t = if tau[i].is_finite() { tau[i] } else { 0.0 };
        if let Some(r) = rate {
            let step = r[i] * dt;
            let c = t.clamp(last[i] - step, last[i] + step);
            clipped |= c != t;
            t = c;
        }
        let c = t.clamp(-limit[i], limit[i]);
        clipped |= c != t || !tau[i].is_finite();
        tau[i] = c;
    }
    clipped
}
