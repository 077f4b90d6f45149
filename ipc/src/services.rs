//! Service names and typed endpoints with the QoS each conversation needs.
//!
//! | service | pattern | QoS |
//! |---|---|---|
//! | `<root>/plan` | request-response `PlacementRequest` → stream of `PlanEvent` | no overflow: nothing lost |
//! | `<root>/<arm>/trajectory` | request-response `TrajectorySegment` → `SegmentAck` | no overflow |
//! | `<root>/<arm>/command` | request-response `ExecutorCommand` → `CommandAck` | no overflow |
//! | `<root>/tasks` | request-response `TaskSubmission` → stream of `TaskUpdate` | server discards what a full client buffer cannot take |
//! | `<root>/<arm>/state` | publish-subscribe `JointState` | latest value: buffer 1, history 1, overflow on |
//! | `<root>/<arm>/link` | publish-subscribe `LinkState` (remote arms only) | latest value |
//!
//! Each service has an event service of the same name beside it. Whoever sends data
//! notifies it, so the other side can sleep in a WaitSet on [`Endpoint::listener`] instead
//! of polling. A wake-up only means "look again": drain the port after it.
//!
//! `<root>` is `cell` in production; tests pick their own root so they never meet a
//! running cell.

use std::time::Duration;

use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::{
    CallbackProgression, EventId, LogLevel, NodeBuilder, NodeName, WaitSet,
    set_log_level_from_env_or,
};
use iceoryx2::service::ipc;
use iceoryx2::waitset::WaitSetRunResult;

mod requests;
mod root;
mod state;

pub use requests::{
    Active, MAX_OPEN_TASKS, Pending, RequestClient, RequestServer, TASK_PROGRESS_EVERY,
    cancel_client, cancel_server, command_client, command_server, plan_client, plan_server,
    task_client, task_server, trajectory_client, trajectory_server,
};
pub use root::{Occupant, RootTaken, claim_root, occupants, remove_dead_nodes};
pub use state::{
    LatestPublisher, LatestSubscriber, LinkPublisher, LinkSubscriber, StatePublisher,
    StateSubscriber, link_publisher, link_subscriber, state_publisher, state_subscriber,
};

/// The iceoryx2 service flavour of the cell: inter-process, shared memory.
pub type Ipc = ipc::Service;

/// Root of the production service names.
pub const DEFAULT_ROOT: &str = "cell";

/// Event id a sender of requests or samples notifies with.
pub const EVENT_SENT: EventId = EventId::new(1);
/// Event id a sender of responses notifies with.
pub const EVENT_RESPONDED: EventId = EventId::new(2);

/// Most requests a plan client may have open at once. Shared memory for responses is
/// reserved per open request up front, so this is a window, not a queue length: a client
/// with more work waits for terminal events before sending more.
pub const MAX_OPEN_PLAN_REQUESTS: usize = 64;
/// Events buffered per open plan request; the planner coalesces progress events when a
/// client reads slowly.
pub const PLAN_EVENT_BUFFER: usize = 16;
/// Segments a planner may have in flight to one executor (look-ahead bound).
pub const MAX_SEGMENTS_IN_FLIGHT: usize = 8;

/// An iceoryx2 call failed; `what` says which.
#[derive(Debug, thiserror::Error)]
#[error("cannot {what}: {detail}")]
pub struct IpcError {
    pub what: String,
    pub detail: String,
}

impl IpcError {
    pub fn new(what: impl Into<String>, detail: impl std::fmt::Debug) -> Self {
        Self {
            what: what.into(),
            detail: format!("{detail:?}"),
        }
    }
}

/// The service names of one cell.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ServiceNames {
    root: String,
}

impl Default for ServiceNames {
    fn default() -> Self {
        Self::new(DEFAULT_ROOT)
    }
}

impl ServiceNames {
    pub fn new(root: &str) -> Self {
        Self {
            root: root.to_string(),
        }
    }

    pub fn root(&self) -> &str {
        &self.root
    }

    pub fn plan(&self) -> String {
        format!("{}/plan", self.root)
    }

    pub fn trajectory(&self, arm: &str) -> String {
        format!("{}/{arm}/trajectory", self.root)
    }

    pub fn state(&self, arm: &str) -> String {
        format!("{}/{arm}/state", self.root)
    }

    pub fn command(&self, arm: &str) -> String {
        format!("{}/{arm}/command", self.root)
    }

    pub fn cancel(&self) -> String {
        format!("{}/cancel", self.root)
    }

    pub fn tasks(&self) -> String {
        format!("{}/tasks", self.root)
    }

    pub fn link(&self, arm: &str) -> String {
        format!("{}/{arm}/link", self.root)
    }

    /// The planner's own wake-up: its planning workers tell its service loop they have
    /// news (an event service within the one process).
    pub fn planner_wake(&self) -> String {
        format!("{}/planner/wake", self.root)
    }

    /// The node name of a process role on this root (`cell/executor-arm1`): whoever lists
    /// the live nodes can tell which processes serve which root.
    pub fn node(&self, role: &str) -> String {
        format!("{}/{role}", self.root)
    }
}

/// A node named `name` (shown by `iox2 node list`); creating one also cleans up what dead
/// processes left behind.
pub fn create_node(name: &str) -> Result<Node<Ipc>, IpcError> {
    // iceoryx2 warns on every start that it runs without a config file; keep its log to
    // errors unless IOX2_LOG_LEVEL asks for more.
    set_log_level_from_env_or(LogLevel::Error);
    let node_name =
        NodeName::new(name).map_err(|e| IpcError::new(format!("use node name `{name}`"), e))?;
    NodeBuilder::new()
        .name(&node_name)
        .create::<Ipc>()
        .map_err(|e| match not_permitted() {
            Some(why) => IpcError {
                what: format!("create node `{name}`"),
                detail: why,
            },
            None => IpcError::new(format!("create node `{name}`"), e),
        })
}

/// Where iceoryx2 keeps its node and service files (its segments are in `/dev/shm`).
pub const SERVICE_FILES: &str = "/tmp/iceoryx2";

/// Why this user cannot use the cell's services, when that is why: the folder of
/// iceoryx2's files belongs to another user and is closed to this one.
pub fn not_permitted() -> Option<String> {
    use std::os::unix::fs::MetadataExt;
    let dir = std::path::Path::new(SERVICE_FILES);
    let meta = std::fs::metadata(dir).ok()?;
    let denied = std::fs::read_dir(dir.join("services"))
        .or_else(|_| std::fs::read_dir(dir))
        .is_err_and(|e| e.kind() == std::io::ErrorKind::PermissionDenied);
    if !denied {
        return None;
    }
    // SAFETY: geteuid has no preconditions and cannot fail.
    let me = unsafe { libc::geteuid() };
    let owner = user_name(meta.uid()).unwrap_or_else(|| format!("uid {}", meta.uid()));
    Some(format!(
        "permission denied: the cell's services ({SERVICE_FILES} and its segments in /dev/shm, mode {:03o}) belong to user `{owner}`, and this command runs as {}; only that user can command or watch the cell: run it as `{owner}` (e.g. `sudo -u {owner} cell …`)",
        meta.mode() & 0o777,
        user_name(me).map_or_else(|| format!("uid {me}"), |n| format!("`{n}`"))
    ))
}

/// The login name of `uid`, from /etc/passwd.
fn user_name(uid: u32) -> Option<String> {
    let passwd = std::fs::read_to_string("/etc/passwd").ok()?;
    passwd.lines().find_map(|line| {
        let mut fields = line.split(':');
        let name = fields.next()?;
        let id: u32 = fields.nth(1)?.parse().ok()?;
        (id == uid).then(|| name.to_string())
    })
}

/// A port plus the notifier and listener of its paired event service.
pub struct Endpoint<P> {
    pub port: P,
    notifier: Notifier<Ipc>,
    listener: Listener<Ipc>,
}

impl<P> Endpoint<P> {
    /// Attach this to a WaitSet to sleep until the other side sent something.
    pub fn listener(&self) -> &Listener<Ipc> {
        &self.listener
    }

    /// Sleeps until the other side notifies or `timeout` passes (for a process with only
    /// this one thing to wait for; others attach [`Self::listener`] to a WaitSet).
    pub fn wait(&self, timeout: std::time::Duration) {
        let _ = self.listener.timed_wait(|_| {}, timeout);
    }

    /// Consumes pending wake-ups, so the next WaitSet wait blocks until new data.
    pub fn drain_wakeups(&self) {
        let _ = self.listener.try_wait(|_| {});
    }

    fn notify(&self, id: EventId) {
        // A lost wake-up only delays the peer until its own timeout; never an error.
        let _ = self.notifier.notify_with_custom_event_id(id);
    }
}

type EventFactory = iceoryx2::service::port_factory::event::PortFactory<Ipc>;

fn event_service(node: &Node<Ipc>, name: &str) -> Result<EventFactory, IpcError> {
    let service_name = name
        .try_into()
        .map_err(|e| IpcError::new(format!("use service name `{name}`"), e))?;
    node.service_builder(&service_name)
        .event()
        .max_listeners(16)
        .max_notifiers(16)
        .open_or_create()
        .map_err(|e| IpcError::new(format!("open event service `{name}`"), e))
}

/// A wake-up another thread sends the one that listens on `<root>/planner/wake`.
pub struct Wake {
    notifier: Notifier<Ipc>,
}

impl Wake {
    /// Wakes the listener (a lost wake-up only delays it until its own timeout).
    pub fn notify(&self) {
        let _ = self.notifier.notify_with_custom_event_id(EVENT_SENT);
    }
}

/// A [`Wake`] of `names`' planner, on `node` (one per thread).
pub fn planner_wake(node: &Node<Ipc>, names: &ServiceNames) -> Result<Wake, IpcError> {
    let name = names.planner_wake();
    let notifier = event_service(node, &name)?
        .notifier_builder()
        .create()
        .map_err(|e| IpcError::new(format!("create notifier on `{name}`"), e))?;
    Ok(Wake { notifier })
}

/// What [`planner_wake`]'s wake-ups arrive at: attach it to the planner's WaitSet.
pub fn planner_wake_listener(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<Listener<Ipc>, IpcError> {
    let name = names.planner_wake();
    event_service(node, &name)?
        .listener_builder()
        .create()
        .map_err(|e| IpcError::new(format!("create listener on `{name}`"), e))
}

fn event_pair(node: &Node<Ipc>, name: &str) -> Result<(Notifier<Ipc>, Listener<Ipc>), IpcError> {
    let event = event_service(node, name)?;
    let notifier = event
        .notifier_builder()
        .create()
        .map_err(|e| IpcError::new(format!("create notifier on `{name}`"), e))?;
    let listener = event
        .listener_builder()
        .create()
        .map_err(|e| IpcError::new(format!("create listener on `{name}`"), e))?;
    Ok((notifier, listener))
}

/// `port`, connected, with the event pair of its service `name`.
fn with_events<P: UpdateConnections>(
    node: &Node<Ipc>,
    name: &str,
    port: P,
) -> Result<Endpoint<P>, IpcError> {
    let _ = port.update_connections();
    let (notifier, listener) = event_pair(node, name)?;
    Ok(Endpoint {
        port,
        notifier,
        listener,
    })
}

/// Calls `step` on every wake-up of `waitset` until `step` fails or SIGINT/SIGTERM
/// arrives (then returns `Ok`).
pub fn run_waitset<E: From<IpcError>>(
    waitset: &WaitSet<Ipc>,
    mut step: impl FnMut() -> Result<(), E>,
) -> Result<(), E> {
    run_waitset_timed(waitset, || step().map(|()| Duration::MAX))
}

/// As [`run_waitset`], but `step` also says how long the next wait may last at most, and
/// runs again when that time passes without a wake-up.
///
/// Only SIGINT and SIGTERM end the loop. Any other signal that interrupts the wait
/// (SIGCONT after a SIGSTOP, SIGWINCH, a debugger attaching) makes the WaitSet return
/// `Interrupt`; that is no reason to stop, so the loop waits again. A real SIGINT is seen
/// as a termination request by the next wait, which checks for it first.
pub fn run_waitset_timed<E: From<IpcError>>(
    waitset: &WaitSet<Ipc>,
    mut step: impl FnMut() -> Result<Duration, E>,
) -> Result<(), E> {
    let mut timeout = step()?;
    loop {
        let result = waitset
            .wait_and_process_once_with_timeout(|_| CallbackProgression::Continue, timeout)
            .map_err(|e| E::from(IpcError::new("wait in the WaitSet", e)))?;
        match result {
            WaitSetRunResult::TerminationRequest | WaitSetRunResult::StopRequest => return Ok(()),
            WaitSetRunResult::Interrupt => continue,
            WaitSetRunResult::AllEventsHandled => timeout = step()?,
        }
    }
}
