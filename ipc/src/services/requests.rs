//! The cell's request-response services (`plan`, `trajectory`, `command`, `cancel`,
//! `tasks`):
//! their QoS, and typed clients and servers that wake the other side on every message.

use iceoryx2::active_request::ActiveRequest;
use iceoryx2::node::Node;
use iceoryx2::pending_response::PendingResponse;
use iceoryx2::port::client::Client;
use iceoryx2::port::server::Server;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::{BackpressureStrategy, ZeroCopySend};

use super::{
    EVENT_RESPONDED, EVENT_SENT, Endpoint, Ipc, IpcError, MAX_OPEN_PLAN_REQUESTS,
    MAX_SEGMENTS_IN_FLIGHT, PLAN_EVENT_BUFFER, ServiceNames, with_events,
};
use crate::messages::{
    CancelAck, CancelRequest, CommandAck, ExecutorCommand, PlacementRequest, PlanEvent, SegmentAck,
    TaskSubmission, TaskUpdate, TrajectorySegment,
};

/// QoS of one request-response conversation.
struct RequestQos {
    max_active_requests_per_client: usize,
    max_response_buffer_size: usize,
    max_clients: usize,
    /// The server drops a response its client's full buffer cannot take instead of
    /// waiting for the client to read: a client that stops reading cannot stall it.
    discard_when_full: bool,
}

const PLAN_QOS: RequestQos = RequestQos {
    max_active_requests_per_client: MAX_OPEN_PLAN_REQUESTS,
    max_response_buffer_size: PLAN_EVENT_BUFFER,
    max_clients: 16,
    discard_when_full: false,
};
const TRAJECTORY_QOS: RequestQos = RequestQos {
    max_active_requests_per_client: MAX_SEGMENTS_IN_FLIGHT,
    max_response_buffer_size: 2,
    max_clients: 8,
    discard_when_full: false,
};
const CANCEL_QOS: RequestQos = RequestQos {
    max_active_requests_per_client: 2,
    max_response_buffer_size: 2,
    max_clients: 8,
    discard_when_full: false,
};
const COMMAND_QOS: RequestQos = RequestQos {
    max_active_requests_per_client: 4,
    max_response_buffer_size: 2,
    max_clients: 8,
    discard_when_full: false,
};

/// Tasks handed to a running cell: a few open per client, their updates buffered while the
/// client reads (the launcher sends progress at most every [`TASK_PROGRESS_EVERY`]).
const TASK_QOS: RequestQos = RequestQos {
    max_active_requests_per_client: MAX_OPEN_TASKS,
    max_response_buffer_size: 16,
    max_clients: 8,
    discard_when_full: true,
};

/// Most tasks one client of `<root>/tasks` may have open at once.
pub const MAX_OPEN_TASKS: usize = 32;

/// The launcher forwards a task's progress at most this often.
pub const TASK_PROGRESS_EVERY: std::time::Duration = std::time::Duration::from_millis(250);

type RequestFactory<Req, Resp> =
    iceoryx2::service::port_factory::request_response::PortFactory<Ipc, Req, (), Resp, ()>;

fn request_service<Req, Resp>(
    node: &Node<Ipc>,
    name: &str,
    qos: &RequestQos,
) -> Result<RequestFactory<Req, Resp>, IpcError>
where
    Req: std::fmt::Debug + ZeroCopySend + Copy,
    Resp: std::fmt::Debug + ZeroCopySend + Copy,
{
    let service_name = name
        .try_into()
        .map_err(|e| IpcError::new(format!("use service name `{name}`"), e))?;
    node.service_builder(&service_name)
        .request_response::<Req, Resp>()
        .enable_safe_overflow_for_requests(false)
        .enable_safe_overflow_for_responses(false)
        .max_active_requests_per_client(qos.max_active_requests_per_client)
        .max_response_buffer_size(qos.max_response_buffer_size)
        .max_loaned_requests(2)
        .max_clients(qos.max_clients)
        // Two servers: a restarted process can come up before its dead predecessor is
        // cleaned away.
        .max_servers(2)
        .open_or_create()
        .map_err(|e| IpcError::new(format!("open service `{name}`"), e))
}

/// Client side of a request-response service.
pub type RequestClient<Req, Resp> = Endpoint<Client<Ipc, Req, (), Resp, ()>>;
/// Server side of a request-response service.
pub type RequestServer<Req, Resp> = Endpoint<Server<Ipc, Req, (), Resp, ()>>;
/// An open request on the client side: receive its responses here.
pub type Pending<Req, Resp> = PendingResponse<Ipc, Req, (), Resp, ()>;
/// A request on the server side: respond through it.
pub type Active<Req, Resp> = ActiveRequest<Ipc, Req, (), Resp, ()>;

fn client<Req, Resp>(
    node: &Node<Ipc>,
    name: &str,
    qos: &RequestQos,
) -> Result<RequestClient<Req, Resp>, IpcError>
where
    Req: std::fmt::Debug + ZeroCopySend + Copy,
    Resp: std::fmt::Debug + ZeroCopySend + Copy,
{
    let factory = request_service::<Req, Resp>(node, name, qos)?;
    let port = factory
        .client_builder()
        .create()
        .map_err(|e| IpcError::new(format!("create client on `{name}`"), e))?;
    with_events(node, name, port)
}

fn server<Req, Resp>(
    node: &Node<Ipc>,
    name: &str,
    qos: &RequestQos,
) -> Result<RequestServer<Req, Resp>, IpcError>
where
    Req: std::fmt::Debug + ZeroCopySend + Copy,
    Resp: std::fmt::Debug + ZeroCopySend + Copy,
{
    let factory = request_service::<Req, Resp>(node, name, qos)?;
    let strategy = if qos.discard_when_full {
        BackpressureStrategy::DiscardData
    } else {
        BackpressureStrategy::RetryUntilDelivered
    };
    let port = factory
        .server_builder()
        .backpressure_strategy(strategy)
        .create()
        .map_err(|e| IpcError::new(format!("create server on `{name}`"), e))?;
    with_events(node, name, port)
}

impl<Req, Resp> RequestClient<Req, Resp>
where
    Req: std::fmt::Debug + ZeroCopySend + Copy,
    Resp: std::fmt::Debug + ZeroCopySend + Copy,
{
    /// Sends `request` (written straight into shared memory) and wakes the server.
    pub fn send(&self, request: &Req) -> Result<Pending<Req, Resp>, IpcError> {
        let _ = self.port.update_connections();
        let pending = self
            .port
            .loan_uninit()
            .map_err(|e| IpcError::new("loan a request", e))?
            .write_payload(*request)
            .send()
            .map_err(|e| IpcError::new("send a request", e))?;
        self.notify(EVENT_SENT);
        Ok(pending)
    }
}

impl<Req, Resp> RequestServer<Req, Resp>
where
    Req: std::fmt::Debug + ZeroCopySend + Copy,
    Resp: std::fmt::Debug + ZeroCopySend + Copy,
{
    /// The next request, if any. Validate its payload before use.
    pub fn receive(&self) -> Result<Option<Active<Req, Resp>>, IpcError> {
        self.port
            .receive()
            .map_err(|e| IpcError::new("receive a request", e))
    }

    /// Sends `response` on `request` and wakes the client.
    pub fn respond(&self, request: &Active<Req, Resp>, response: &Resp) -> Result<(), IpcError> {
        request
            .loan_uninit()
            .map_err(|e| IpcError::new("loan a response", e))?
            .write_payload(*response)
            .send()
            .map_err(|e| IpcError::new("send a response", e))?;
        self.notify(EVENT_RESPONDED);
        Ok(())
    }
}

/// Client of `<root>/plan`.
pub fn plan_client(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<RequestClient<PlacementRequest, PlanEvent>, IpcError> {
    client(node, &names.plan(), &PLAN_QOS)
}

/// Server of `<root>/plan` (the planner).
pub fn plan_server(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<RequestServer<PlacementRequest, PlanEvent>, IpcError> {
    server(node, &names.plan(), &PLAN_QOS)
}

/// Client of `<root>/<arm>/trajectory` (the planner).
pub fn trajectory_client(
    node: &Node<Ipc>,
    names: &ServiceNames,
    arm: &str,
) -> Result<RequestClient<TrajectorySegment, SegmentAck>, IpcError> {
    client(node, &names.trajectory(arm), &TRAJECTORY_QOS)
}

/// Server of `<root>/<arm>/trajectory` (the executor).
pub fn trajectory_server(
    node: &Node<Ipc>,
    names: &ServiceNames,
    arm: &str,
) -> Result<RequestServer<TrajectorySegment, SegmentAck>, IpcError> {
    server(node, &names.trajectory(arm), &TRAJECTORY_QOS)
}

/// Client of `<root>/<arm>/command`.
pub fn command_client(
    node: &Node<Ipc>,
    names: &ServiceNames,
    arm: &str,
) -> Result<RequestClient<ExecutorCommand, CommandAck>, IpcError> {
    client(node, &names.command(arm), &COMMAND_QOS)
}

/// Server of `<root>/<arm>/command` (the executor).
pub fn command_server(
    node: &Node<Ipc>,
    names: &ServiceNames,
    arm: &str,
) -> Result<RequestServer<ExecutorCommand, CommandAck>, IpcError> {
    server(node, &names.command(arm), &COMMAND_QOS)
}

/// Client of `<root>/cancel` (`cell cancel`).
pub fn cancel_client(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<RequestClient<CancelRequest, CancelAck>, IpcError> {
    client(node, &names.cancel(), &CANCEL_QOS)
}

/// Server of `<root>/cancel` (the launcher running the tasks).
pub fn cancel_server(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<RequestServer<CancelRequest, CancelAck>, IpcError> {
    server(node, &names.cancel(), &CANCEL_QOS)
}

/// Client of `<root>/tasks` (`cell submit`, the ROS 2 face).
pub fn task_client(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<RequestClient<TaskSubmission, TaskUpdate>, IpcError> {
    client(node, &names.tasks(), &TASK_QOS)
}

/// Server of `<root>/tasks` (the launcher running the tasks).
pub fn task_server(
    node: &Node<Ipc>,
    names: &ServiceNames,
) -> Result<RequestServer<TaskSubmission, TaskUpdate>, IpcError> {
    server(node, &names.tasks(), &TASK_QOS)
}
