//! rmc's wire format: the `#[repr(C)]` messages that `rmc-sim` (or a hardware driver) and
//! `rmcd` exchange over iceoryx2 shared memory, and the service names they use.
//!
//! ```text
//! rmc/<robot>/state    JointState     plant → controller   (pub/sub + event of the same name)
//! rmc/<robot>/command  TorqueCommand  controller → plant   (pub/sub + event; one publisher only)
//! ```
//!
//! All times are `CLOCK_MONOTONIC` nanoseconds, shared by every process on the host, so one-way
//! latencies are exact. Vectors are sized for [`MAX_JOINTS`]; `joint_count` says how many entries
//! are meaningful, the rest are zero. The layout is fixed by tests (`tests/layout.rs`): changing a
//! field is a wire-format break and needs a new `type_name` version.

use iceoryx2::prelude::ZeroCopySend;

/// The largest number of joints a message carries: the model's own capacity, so a message always
/// holds every joint a loadable model has.
pub use rmc_dynamics::MAX_JOINTS;

/// Bits of [`JointState::flags`].
pub mod state_flags {
    /// The state comes from a simulator, not hardware.
    pub const SIMULATED: u32 = 1 << 0;
    /// A fault was injected into this state on purpose (tests).
    pub const FAULT_INJECTED: u32 = 1 << 1;
    /// The same seq is sent again because no answer came (lockstep mode).
    pub const RESEND: u32 = 1 << 2;
    /// The plant applied its miss policy in the previous period.
    pub const PREVIOUS_MISSED: u32 = 1 << 3;
    /// The plant is stopping: its last state, which wants no answer; the silence after it is
    /// not a fault (the controller goes inactive and waits for the next run).
    pub const END_OF_RUN: u32 = 1 << 4;
    /// The plant polls its command subscriber for this state's answer until the state's
    /// deadline, without waiting on the command event (a spinning plant: a fieldbus master, a
    /// hardware-in-the-loop rig): the controller may leave out its event notification, whose
    /// syscall (and, on a virtual machine, the wake-up interrupt it sends) is most of an
    /// answer's cost. A plant that may block for the answer leaves this bit clear.
    pub const ANSWER_POLLED: u32 = 1 << 5;
    /// Every bit defined above; a state with any other bit set is from a newer (or broken)
    /// protocol and is rejected, counted, unanswered.
    pub const KNOWN: u32 = SIMULATED | FAULT_INJECTED | RESEND | PREVIOUS_MISSED | END_OF_RUN | ANSWER_POLLED;
}

/// Bits of [`TorqueCommand::status`].
pub mod command_status {
    /// The control law is active.
    pub const ACTIVE: u32 = 1 << 0;
    /// A safe torque (inactive or fault), not the control law.
    pub const SAFE: u32 = 1 << 1;
    /// The controller is in fault.
    pub const FAULT: u32 = 1 << 2;
    /// At least one joint was saturated or rate-limited.
    pub const SATURATED: u32 = 1 << 3;
}

/// Joint state sample k, published by the plant at `t_k`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("rmc::JointState.v1")]
#[repr(C)]
pub struct JointState {
    /// Sample number k, starting at 0, +1 per period.
    pub seq: u64,
    /// The plant's own time of this sample (simulated time, or the driver's clock), ns.
    pub plant_time_ns: u64,
    /// `CLOCK_MONOTONIC` when the sample was published, ns.
    pub stamp_ns: u64,
    /// Number of meaningful joints.
    pub joint_count: u32,
    /// [`state_flags`] bits.
    pub flags: u32,
    /// Joint positions, rad or m.
    pub q: [f64; MAX_JOINTS],
    /// Joint velocities, rad/s or m/s.
    pub qd: [f64; MAX_JOINTS],
}

/// The torque that answers [`JointState`] `seq`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("rmc::TorqueCommand.v1")]
#[repr(C)]
pub struct TorqueCommand {
    /// The seq of the state this torque answers.
    pub seq: u64,
    /// That state's `stamp_ns`, echoed, so the plant can measure the round trip.
    pub state_stamp_ns: u64,
    /// `CLOCK_MONOTONIC` when this command was published, ns.
    pub stamp_ns: u64,
    /// Number of meaningful joints.
    pub joint_count: u32,
    /// [`command_status`] bits.
    pub status: u32,
    /// Joint torques (N·m) or forces (N).
    pub tau: [f64; MAX_JOINTS],
}

impl Default for JointState {
    fn default() -> Self {
        Self {
            seq: 0,
            plant_time_ns: 0,
            stamp_ns: 0,
            joint_count: 0,
            flags: 0,
            q: [0.0; MAX_JOINTS],
            qd: [0.0; MAX_JOINTS],
        }
    }
}

impl Default for TorqueCommand {
    fn default() -> Self {
        Self { seq: 0, state_stamp_ns: 0, stamp_ns: 0, joint_count: 0, status: 0, tau: [0.0; MAX_JOINTS] }
    }
}

/// The daemon's status, published at 10 Hz on `rmc/<robot>/status`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("rmc::DaemonStatus.v3")]
#[repr(C)]
pub struct DaemonStatus {
    /// `CLOCK_MONOTONIC` at publication, ns.
    pub stamp_ns: u64,
    /// Cycles answered.
    pub cycles: u64,
    /// Deadline misses (the daemon's own clock).
    pub deadline_misses: u64,
    /// Faults entered.
    pub faults: u64,
    /// Last state seq answered.
    pub last_seq: u64,
    /// Response-time percentiles so far: p50, p99, p99.9, max (ns).
    pub response_ns: [u64; 4],
    /// ‖e‖ at the last active cycle (rad), NaN when unknown.
    pub e_norm: f64,
    /// The certified envelope at that cycle (rad), NaN when not certified.
    pub envelope: f64,
    /// 0 inactive, 1 active, 2 fault.
    pub state: u32,
    /// Fault cause code (0: none).
    pub fault_cause: u32,
    /// SCHED_FIFO priority granted (0: none).
    pub fifo_priority: u32,
    /// CPU the control thread is pinned to (−1: none).
    pub cpu: i32,
    /// 1 when everything asked for (FIFO, affinity, mlockall) was granted.
    pub realtime_granted: u32,
    /// Joints.
    pub joint_count: u32,
    /// The daemon's process id: a status from a daemon that died stays readable (history 1),
    /// this and the stamp's age tell it apart from the running one's.
    pub pid: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// `CLOCK_MONOTONIC` when the daemon started serving, ns.
    pub started_ns: u64,
    /// The daemon's host and boot (`/proc/sys/kernel/random/boot_id`, 16 bytes): equal to a
    /// reader's exactly when both share one `CLOCK_MONOTONIC`, so that the age of `stamp_ns` is
    /// meaningful; a status from another host (through the tunnel) is judged by its arrivals.
    pub boot_id: [u8; 16],
    /// The daemon's host name, UTF-8, NUL-padded (cut at [`HOST_NAME_BYTES`] bytes).
    pub host: [u8; HOST_NAME_BYTES],
    /// 1 when the daemon accepts lifecycle requests from other hosts
    /// (`rmc/<robot>/remote-control`, `[service] remote_control = true`).
    pub remote_control: u32,
    /// Remote lifecycle requests refused so far.
    pub remote_refused: u32,
}

/// Bytes of [`DaemonStatus::host`].
pub const HOST_NAME_BYTES: usize = 64;

impl DaemonStatus {
    /// The host name, up to its first NUL.
    pub fn host_name(&self) -> &str {
        let end = self.host.iter().position(|&b| b == 0).unwrap_or(HOST_NAME_BYTES);
        match core::str::from_utf8(&self.host[..end]) {
            Ok(s) => s,
            Err(e) => core::str::from_utf8(&self.host[..e.valid_up_to()]).unwrap_or(""),
        }
    }
}

impl Default for DaemonStatus {
    fn default() -> Self {
        Self {
            stamp_ns: 0,
            cycles: 0,
            deadline_misses: 0,
            faults: 0,
            last_seq: 0,
            response_ns: [0; 4],
            e_norm: f64::NAN,
            envelope: f64::NAN,
            state: 0,
            fault_cause: 0,
            fifo_priority: 0,
            cpu: -1,
            realtime_granted: 0,
            joint_count: 0,
            pid: 0,
            reserved: 0,
            started_ns: 0,
            boot_id: [0; 16],
            host: [0; HOST_NAME_BYTES],
            remote_control: 0,
            remote_refused: 0,
        }
    }
}

/// A status older than this (ns) is not a running daemon's: it publishes at 10 Hz.
pub const STATUS_STALE_NS: u64 = 1_000_000_000;

/// A lifecycle request, published on `rmc/<robot>/control` by `rmcd ctl` on the daemon's host,
/// or on `rmc/<robot>/remote-control` by `rmcd ctl --remote` on another (through the tunnel).
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("rmc::ControlRequest.v1")]
#[repr(C)]
pub struct ControlRequest {
    /// `CLOCK_MONOTONIC` at publication, ns.
    pub stamp_ns: u64,
    /// 1 activate, 2 deactivate, 3 reset.
    pub command: u32,
    /// Reserved, zero.
    pub reserved: u32,
}

/// What is wrong with a received message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MessageError {
    /// `joint_count` differs from the receiver's model.
    JointCount {
        /// Joints the receiver expects.
        expected: u32,
        /// Joints the message says it has.
        got: u32,
    },
    /// A value is NaN or infinite.
    NonFinite {
        /// Which vector (`q`, `qd`, `tau`).
        field: &'static str,
        /// Joint index.
        joint: usize,
    },
}

impl core::fmt::Display for MessageError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            MessageError::JointCount { expected, got } => {
                write!(f, "joint_count: expected {expected}, got {got}")
            }
            MessageError::NonFinite { field, joint } => write!(f, "{field}[{joint}]: expected a finite number"),
        }
    }
}

fn check_count(expected: usize, got: u32) -> Result<usize, MessageError> {
    if got as usize != expected || expected > MAX_JOINTS {
        return Err(MessageError::JointCount { expected: expected as u32, got });
    }
    Ok(expected)
}

fn check_finite(field: &'static str, v: &[f64]) -> Result<(), MessageError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(joint) => Err(MessageError::NonFinite { field, joint }),
        None => Ok(()),
    }
}

impl JointState {
    /// Checks the joint count against the receiver's and that `q`, `q̇` are finite.
    pub fn validate(&self, joints: usize) -> Result<(), MessageError> {
        let n = check_count(joints, self.joint_count)?;
        check_finite("q", &self.q[..n])?;
        check_finite("qd", &self.qd[..n])
    }
}

impl TorqueCommand {
    /// Checks the joint count against the receiver's and that `τ` is finite.
    pub fn validate(&self, joints: usize) -> Result<(), MessageError> {
        let n = check_count(joints, self.joint_count)?;
        check_finite("tau", &self.tau[..n])
    }
}

/// Quality of service of the services, part of the wire contract: whoever creates a service
/// fixes these, and an opener with other values is refused by iceoryx2.
pub mod qos {
    /// State: one plant (or driver) per robot.
    pub const STATE_MAX_PUBLISHERS: usize = 1;
    /// State: the controller plus monitors.
    pub const STATE_MAX_SUBSCRIBERS: usize = 8;
    /// State: samples a subscriber holds before the oldest is overwritten (safe overflow).
    pub const STATE_BUFFER: usize = 4;
    /// Command: exactly one controller may drive a robot.
    pub const COMMAND_MAX_PUBLISHERS: usize = 1;
    /// Command: the plant plus monitors.
    pub const COMMAND_MAX_SUBSCRIBERS: usize = 4;
    /// Command: deep enough that late answers are seen and counted rather than overwritten.
    pub const COMMAND_BUFFER: usize = 16;
    /// Nodes that may open one service.
    pub const MAX_NODES: usize = 16;
}

/// The robot-name rule (one definition, in the model crate, so that the scenario's validation
/// does not link iceoryx2): it becomes part of shared-memory file names.
pub use rmc_dynamics::model::{MAX_ROBOT_NAME, validate_robot_name};

/// The iceoryx2 service names of one robot (`rmc/<robot>/…`). Each pub/sub service has an
/// event service of the same name that wakes its subscriber.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    /// `rmc/<robot>/state`: [`JointState`], plant → controller.
    State,
    /// `rmc/<robot>/command`: [`TorqueCommand`], controller → plant.
    Command,
    /// `rmc/<robot>/status`: the daemon's status, daemon → anyone.
    Status,
    /// `rmc/<robot>/control`: lifecycle requests from this host, CLI → daemon.
    Control,
    /// `rmc/<robot>/remote-control`: lifecycle requests from other hosts (the only control
    /// service the tunnel bridges), refused unless the daemon opted in.
    RemoteControl,
}

impl Channel {
    /// The last component of the service name.
    pub fn suffix(self) -> &'static str {
        match self {
            Channel::State => "state",
            Channel::Command => "command",
            Channel::Status => "status",
            Channel::Control => "control",
            Channel::RemoteControl => "remote-control",
        }
    }
}

/// Bytes of a service-name buffer: `rmc/` + the longest robot name + `/remote-control` fit.
pub const SERVICE_NAME_BYTES: usize = 80;

/// Writes `rmc/<robot>/<channel>` into `buf` and returns it (no allocation).
pub fn service_name<'a>(buf: &'a mut [u8; SERVICE_NAME_BYTES], robot: &str, channel: Channel) -> &'a str {
    let parts: [&[u8]; 4] = [b"rmc/", robot.as_bytes(), b"/", channel.suffix().as_bytes()];
    let mut len = 0;
    for p in parts {
        let end = (len + p.len()).min(buf.len());
        buf[len..end].copy_from_slice(&p[..end - len]);
        len = end;
    }
    // Only ASCII was copied when the robot name is valid; fall back to the valid prefix.
    match core::str::from_utf8(&buf[..len]) {
        Ok(s) => s,
        Err(e) => core::str::from_utf8(&buf[..e.valid_up_to()]).unwrap_or(""),
    }
}

pub mod access;
pub mod ports;
