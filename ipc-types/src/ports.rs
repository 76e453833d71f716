//! Opening a robot's services with the contract's QoS, the one place both sides share.
//!
//! Every port is created before the real-time loop starts; `send`, `receive`, `notify` and
//! `Listener::try_wait` do not allocate (measured in the daemon's tests).
use crate::access::ForeignOwner;
use crate::{Channel, JointState, TorqueCommand, qos, service_name};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::{event, publish_subscribe};
use std::fmt;
use std::time::{Duration, Instant};

/// The iceoryx2 service type rmc uses (inter-process).
pub type Ipc = ipc::Service;
/// State publisher.
pub type StatePublisher = Publisher<Ipc, JointState, ()>;
/// State subscriber.
pub type StateSubscriber = Subscriber<Ipc, JointState, ()>;
/// Command publisher.
pub type CommandPublisher = Publisher<Ipc, TorqueCommand, ()>;
/// Command subscriber.
pub type CommandSubscriber = Subscriber<Ipc, TorqueCommand, ()>;

/// A port could not be opened: which service, and why.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum PortError {
    /// Another process already holds the single publisher slot of this service (a second
    /// controller of one robot, a second plant).
    #[error("{service}: another process already publishes here (only one may)")]
    AlreadyDriven {
        /// The service, e.g. `rmc/arm0/command`.
        service: String,
    },
    /// The robot name breaks the rule of [`crate::validate_robot_name`].
    #[error("{name}: robot name: expected {rule}")]
    BadRobotName {
        /// The name given.
        name: String,
        /// What a name must be.
        rule: &'static str,
    },
    /// Another user's iceoryx2 files keep this process out (or would keep that user out of
    /// what this root process creates): who owns them, which, and how to proceed.
    #[error("{service}: {owner}")]
    PermissionDenied {
        /// The node or service being opened.
        service: String,
        /// The owner and the files.
        owner: Box<ForeignOwner>,
    },
    /// iceoryx2 refused for another reason.
    #[error("{service}: {reason}")]
    Open {
        /// The node or service being opened.
        service: String,
        /// iceoryx2's error, with a hint where one is known.
        reason: String,
    },
}

impl PortError {
    /// The node or service (or robot name) the error is about.
    pub fn service(&self) -> &str {
        match self {
            PortError::AlreadyDriven { service }
            | PortError::PermissionDenied { service, .. }
            | PortError::Open { service, .. } => service,
            PortError::BadRobotName { name, .. } => name,
        }
    }
}

/// The error of iceoryx2's `e` while opening `service`: [`PortError::PermissionDenied`] when
/// another user's files explain it (iceoryx2 says `InsufficientPermissions`, or a bare
/// `InternalError` when it cannot even enter its directories), else [`PortError::Open`].
fn err(service: &str, e: impl fmt::Debug) -> PortError {
    let reason = format!("{e:?}");
    if (reason.contains("Permission") || reason.contains("InternalError"))
        && let Some(owner) = crate::access::diagnose()
    {
        return PortError::PermissionDenied { service: service.to_string(), owner: Box::new(owner) };
    }
    PortError::Open { service: service.to_string(), reason }
}

/// Checks `robot` against the naming rule.
fn check_robot(robot: &str) -> Result<(), PortError> {
    crate::validate_robot_name(robot).map_err(|rule| PortError::BadRobotName { name: robot.to_string(), rule })
}

/// A node and the four services of one robot.
#[derive(Debug)]
pub struct RobotServices {
    /// The node (one per process).
    pub node: Node<Ipc>,
    /// `rmc/<robot>/state`, pub/sub.
    pub state: publish_subscribe::PortFactory<Ipc, JointState, ()>,
    /// `rmc/<robot>/state`, event.
    pub state_event: event::PortFactory<Ipc>,
    /// `rmc/<robot>/command`, pub/sub.
    pub command: publish_subscribe::PortFactory<Ipc, TorqueCommand, ()>,
    /// `rmc/<robot>/command`, event.
    pub command_event: event::PortFactory<Ipc>,
    robot: String,
}

/// Removes the resources of nodes whose processes died (after `kill -9`); returns how many.
pub fn cleanup_dead_nodes() -> usize {
    let mut removed = 0;
    let _ = Node::<Ipc>::list(Config::global_config(), |state| {
        if let NodeState::Dead(view) = state
            && view.try_remove_stale_resources().is_ok()
        {
            removed += 1;
        }
        CallbackProgression::Continue
    });
    removed
}

/// Quiets iceoryx2's own logging to errors unless `IOX2_LOG_LEVEL` says otherwise (it warns
/// on every start without a config file).
pub fn quiet_iceoryx_logs() {
    set_log_level_from_env_or(LogLevel::Error);
}

/// The contract's QoS of a robot's pub/sub channel (`qos::STATE_*`, `qos::COMMAND_*`).
#[derive(Debug, Clone, Copy)]
struct ChannelQos {
    max_publishers: usize,
    max_subscribers: usize,
    buffer: usize,
}

/// A pub/sub service and its event service of the same name.
type ChannelFactories<T> = (publish_subscribe::PortFactory<Ipc, T, ()>, event::PortFactory<Ipc>);

/// Opens (or creates) `rmc/<robot>/<channel>` carrying `T` with `q` (no history, newest sample
/// wins, at most `qos::MAX_NODES` nodes) and its event service.
fn open_channel<T: fmt::Debug + ZeroCopySend>(
    node: &Node<Ipc>,
    robot: &str,
    channel: Channel,
    q: ChannelQos,
) -> Result<ChannelFactories<T>, PortError> {
    let mut buf = [0u8; crate::SERVICE_NAME_BYTES];
    let name = service_name(&mut buf, robot, channel).to_string();
    let sn: ServiceName = name.as_str().try_into().map_err(|e| err(&name, e))?;
    let pubsub = node
        .service_builder(&sn)
        .publish_subscribe::<T>()
        .max_publishers(q.max_publishers)
        .max_subscribers(q.max_subscribers)
        .max_nodes(qos::MAX_NODES)
        .history_size(0)
        .subscriber_max_buffer_size(q.buffer)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| err(&name, e))?;
    let event =
        node.service_builder(&sn).event().max_nodes(qos::MAX_NODES).open_or_create().map_err(|e| err(&name, e))?;
    Ok((pubsub, event))
}

/// For a root process: whether the robot's services were created by another user, whose
/// processes could not open the `rw-------` files root creates next to them (root's ports
/// would never connect). The static files are `<root>/services/<prefix><hash>.service`.
fn foreign_services(robot: &str, hashes: &[&str]) -> Result<(), PortError> {
    let me = crate::access::Identity::current();
    if me.uid != 0 {
        return Ok(());
    }
    let (root, prefix) = crate::access::iceoryx_root_and_prefix();
    let entries: Vec<crate::access::Entry> = hashes
        .iter()
        .filter_map(|h| crate::access::Entry::of(&root.join("services").join(format!("{prefix}{h}.service"))))
        .collect();
    match crate::access::foreign_owner(&entries, &me) {
        Some(owner) => Err(PortError::PermissionDenied { service: format!("rmc/{robot}"), owner: Box::new(owner) }),
        None => Ok(()),
    }
}

impl RobotServices {
    /// Creates a node named `node_name` and opens (or creates) the robot's services.
    pub fn open(node_name: &str, robot: &str) -> Result<RobotServices, PortError> {
        use iceoryx2::service::port_factory::PortFactory as _;
        check_robot(robot)?;
        cleanup_dead_nodes();
        let node = supervisor_node(node_name)?;
        let (state, state_event) = open_channel::<JointState>(
            &node,
            robot,
            Channel::State,
            ChannelQos {
                max_publishers: qos::STATE_MAX_PUBLISHERS,
                max_subscribers: qos::STATE_MAX_SUBSCRIBERS,
                buffer: qos::STATE_BUFFER,
            },
        )?;
        let (command, command_event) = open_channel::<TorqueCommand>(
            &node,
            robot,
            Channel::Command,
            ChannelQos {
                max_publishers: qos::COMMAND_MAX_PUBLISHERS,
                max_subscribers: qos::COMMAND_MAX_SUBSCRIBERS,
                buffer: qos::COMMAND_BUFFER,
            },
        )?;
        foreign_services(
            robot,
            &[
                state.service_hash().as_str(),
                state_event.service_hash().as_str(),
                command.service_hash().as_str(),
                command_event.service_hash().as_str(),
            ],
        )?;
        Ok(RobotServices { node, state, state_event, command, command_event, robot: robot.to_string() })
    }

    /// The robot name.
    pub fn robot(&self) -> &str {
        &self.robot
    }

    fn single_publisher<T: fmt::Debug>(
        &self,
        service: Channel,
        timeout: Duration,
        mut create: impl FnMut() -> Result<T, iceoryx2::port::publisher::PublisherCreateError>,
    ) -> Result<T, PortError> {
        let mut buf = [0u8; crate::SERVICE_NAME_BYTES];
        let name = service_name(&mut buf, &self.robot, service).to_string();
        let start = Instant::now();
        loop {
            match create() {
                Ok(p) => return Ok(p),
                Err(iceoryx2::port::publisher::PublisherCreateError::ExceedsMaxSupportedPublishers) => {
                    // A crashed holder is only detected once its node is cleaned up.
                    cleanup_dead_nodes();
                    if start.elapsed() >= timeout {
                        return Err(PortError::AlreadyDriven { service: name });
                    }
                    std::thread::sleep(Duration::from_millis(20));
                }
                Err(e) => return Err(err(&name, e)),
            }
        }
    }

    /// The state publisher (the plant's side); waits up to `timeout` for a crashed previous
    /// holder to be cleaned up.
    pub fn state_publisher(&self, timeout: Duration) -> Result<StatePublisher, PortError> {
        self.single_publisher(Channel::State, timeout, || self.state.publisher_builder().create())
    }
    /// The command publisher (the controller's side). A second controller of the same robot
    /// gets [`PortError::AlreadyDriven`].
    pub fn command_publisher(&self, timeout: Duration) -> Result<CommandPublisher, PortError> {
        self.single_publisher(Channel::Command, timeout, || self.command.publisher_builder().create())
    }
    /// A state subscriber.
    pub fn state_subscriber(&self) -> Result<StateSubscriber, PortError> {
        self.state.subscriber_builder().create().map_err(|e| err("state subscriber", e))
    }
    /// A command subscriber.
    pub fn command_subscriber(&self) -> Result<CommandSubscriber, PortError> {
        self.command.subscriber_builder().create().map_err(|e| err("command subscriber", e))
    }
    /// Notifier of the state event.
    pub fn state_notifier(&self) -> Result<Notifier<Ipc>, PortError> {
        self.state_event.notifier_builder().create().map_err(|e| err("state notifier", e))
    }
    /// Listener of the state event.
    pub fn state_listener(&self) -> Result<Listener<Ipc>, PortError> {
        self.state_event.listener_builder().create().map_err(|e| err("state listener", e))
    }
    /// Notifier of the command event.
    pub fn command_notifier(&self) -> Result<Notifier<Ipc>, PortError> {
        self.command_event.notifier_builder().create().map_err(|e| err("command notifier", e))
    }
    /// Listener of the command event.
    pub fn command_listener(&self) -> Result<Listener<Ipc>, PortError> {
        self.command_event.listener_builder().create().map_err(|e| err("command listener", e))
    }
    /// Subscribers currently connected to the state service.
    pub fn state_subscribers(&self) -> usize {
        self.state.dynamic_config().number_of_subscribers()
    }
    /// Publishers currently connected to the command service.
    pub fn command_publishers(&self) -> usize {
        self.command.dynamic_config().number_of_publishers()
    }
}

/// Blocks until `listener` has an event or `CLOCK_MONOTONIC` reaches `deadline_ns`, then drains
/// the listener. Returns whether an event came.
///
/// This polls the listener's socket with `ppoll` (nanosecond timeout, an hrtimer), because
/// `Listener::timed_wait` sets `SO_RCVTIMEO`, which the kernel rounds up to scheduler ticks:
/// a 0.8 ms wait became 4 ms on a HZ=250 guest. No allocation.
pub fn wait_event_until(listener: &Listener<Ipc>, deadline_ns: u64) -> bool {
    use iceoryx2::prelude::FileDescriptorBased;
    // SAFETY: the descriptor stays owned by the listener, which outlives this call.
    let fd = unsafe { listener.file_descriptor().native_handle() };
    loop {
        let now = rmc_rt::now_ns();
        if now >= deadline_ns {
            return false;
        }
        let left = deadline_ns - now;
        let ts = libc::timespec {
            tv_sec: (left / 1_000_000_000) as libc::time_t,
            tv_nsec: (left % 1_000_000_000) as libc::c_long,
        };
        let mut pfd = libc::pollfd { fd, events: libc::POLLIN, revents: 0 };
        // SAFETY: one valid pollfd, a valid timespec, no signal mask.
        let rc = unsafe { libc::ppoll(&mut pfd, 1, &ts, std::ptr::null()) };
        if rc > 0 {
            let _ = listener.try_wait(|_| {});
            return true;
        }
        if rc == 0 {
            return false;
        }
        if std::io::Error::last_os_error().raw_os_error() != Some(libc::EINTR) {
            return false;
        }
    }
}

/// The status and control services of one robot (the daemon's supervisor side and the CLI).
#[derive(Debug)]
pub struct SupervisorServices {
    /// The node.
    pub node: Node<Ipc>,
    /// `rmc/<robot>/status`.
    pub status: publish_subscribe::PortFactory<Ipc, crate::DaemonStatus, ()>,
    /// `rmc/<robot>/control`: requests from this host.
    pub control: publish_subscribe::PortFactory<Ipc, crate::ControlRequest, ()>,
    /// `rmc/<robot>/remote-control`: requests from other hosts, through the tunnel.
    pub remote_control: publish_subscribe::PortFactory<Ipc, crate::ControlRequest, ()>,
}

/// A node of this process for the supervisor side or the CLI (no signal handlers).
pub fn supervisor_node(node_name: &str) -> Result<Node<Ipc>, PortError> {
    let name: NodeName = node_name.try_into().map_err(|e| err(node_name, e))?;
    NodeBuilder::new()
        .name(&name)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .map_err(|e| err(node_name, e))
}

/// Who opens a supervisor service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The daemon: opens or creates with the contract's QoS, exactly. A service of the same
    /// name with other settings (a mirror the tunnel made of another host's robot of the same
    /// name) is an error naming the service.
    Daemon,
    /// A reader or requester (`rmcd status`, `rmcd ctl`): opens what exists whatever its QoS
    /// (on a watching host the tunnel mirrors a remote daemon's services with the local
    /// iceoryx2 defaults), and creates with the contract's QoS only what does not exist yet.
    Client,
}

/// The contract's QoS of `rmc/<robot>/status`: the daemon plus the tunnel publish (2), history 1
/// (a late reader on the daemon's host gets the last status at once), newest sample wins.
fn status_qos<T: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend>(
    b: iceoryx2::service::builder::publish_subscribe::Builder<T, (), Ipc>,
) -> iceoryx2::service::builder::publish_subscribe::Builder<T, (), Ipc> {
    b.max_publishers(2)
        .max_subscribers(8)
        .max_nodes(qos::MAX_NODES)
        .history_size(1)
        .subscriber_max_buffer_size(1)
        .enable_safe_overflow(true)
}

/// The contract's QoS of `rmc/<robot>/control` and `rmc/<robot>/remote-control`: requesters
/// (and the tunnel) publish, the daemon (and the tunnel) subscribe, nothing is kept.
fn control_qos<T: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend>(
    b: iceoryx2::service::builder::publish_subscribe::Builder<T, (), Ipc>,
) -> iceoryx2::service::builder::publish_subscribe::Builder<T, (), Ipc> {
    b.max_publishers(8)
        .max_subscribers(4)
        .max_nodes(qos::MAX_NODES)
        .history_size(0)
        .subscriber_max_buffer_size(8)
        .enable_safe_overflow(true)
}

type Qos<T> = fn(
    iceoryx2::service::builder::publish_subscribe::Builder<T, (), Ipc>,
) -> iceoryx2::service::builder::publish_subscribe::Builder<T, (), Ipc>;

fn open_pubsub<T: std::fmt::Debug + iceoryx2::prelude::ZeroCopySend>(
    node: &Node<Ipc>,
    name: &str,
    role: Role,
    qos: Qos<T>,
) -> Result<publish_subscribe::PortFactory<Ipc, T, ()>, PortError> {
    let sn: ServiceName = name.try_into().map_err(|e| err(name, e))?;
    if role == Role::Client
        && let Ok(f) = node.service_builder(&sn).publish_subscribe::<T>().open()
    {
        return Ok(f);
    }
    qos(node.service_builder(&sn).publish_subscribe::<T>()).open_or_create().map_err(|e| {
        let hint = match role {
            Role::Daemon => " (a service of this name with other settings exists: another host's robot of the same name, mirrored by the tunnel? robot names must be unique across a site)",
            Role::Client => "",
        };
        match err(name, e) {
            PortError::Open { service, reason } => PortError::Open { service, reason: format!("{reason}{hint}") },
            other => other,
        }
    })
}

/// Opens (or creates) `rmc/<robot>/status` for `role`.
pub fn open_status(
    node: &Node<Ipc>,
    robot: &str,
    role: Role,
) -> Result<publish_subscribe::PortFactory<Ipc, crate::DaemonStatus, ()>, PortError> {
    check_robot(robot)?;
    let mut buf = [0u8; crate::SERVICE_NAME_BYTES];
    let name = service_name(&mut buf, robot, Channel::Status).to_string();
    open_pubsub(node, &name, role, status_qos::<crate::DaemonStatus>)
}

/// The robots whose `rmc/<robot>/status` service exists in this host's iceoryx2 (a running
/// daemon's, a dead one's not yet cleaned up, or one the tunnel brought from another host),
/// sorted.
pub fn robots_with_status() -> Result<Vec<String>, PortError> {
    use iceoryx2::service::Service as _;
    let mut robots = Vec::new();
    Ipc::list(Config::global_config(), |details| {
        let name = details.static_details.name().as_str();
        if let Some(robot) = name.strip_prefix("rmc/").and_then(|r| r.strip_suffix("/status"))
            && crate::validate_robot_name(robot).is_ok()
            && matches!(
                details.static_details.messaging_pattern(),
                iceoryx2::service::static_config::messaging_pattern::MessagingPattern::PublishSubscribe(_)
            )
        {
            robots.push(robot.to_string());
        }
        CallbackProgression::Continue
    })
    .map_err(|e| err("listing the iceoryx2 services", e))?;
    robots.sort();
    robots.dedup();
    Ok(robots)
}

impl SupervisorServices {
    /// Opens (or creates) the status, control and remote-control services, as the daemon does
    /// ([`Role::Daemon`]).
    pub fn open(node_name: &str, robot: &str) -> Result<SupervisorServices, PortError> {
        Self::open_as(node_name, robot, Role::Daemon)
    }

    /// Opens the three services for `role`.
    pub fn open_as(node_name: &str, robot: &str, role: Role) -> Result<SupervisorServices, PortError> {
        check_robot(robot)?;
        let node = supervisor_node(node_name)?;
        let status = open_status(&node, robot, role)?;
        let mut buf = [0u8; crate::SERVICE_NAME_BYTES];
        let cname = service_name(&mut buf, robot, Channel::Control).to_string();
        let control = open_pubsub(&node, &cname, role, control_qos::<crate::ControlRequest>)?;
        let rname = service_name(&mut buf, robot, Channel::RemoteControl).to_string();
        let remote_control = open_pubsub(&node, &rname, role, control_qos::<crate::ControlRequest>)?;
        Ok(SupervisorServices { node, status, control, remote_control })
    }
}
