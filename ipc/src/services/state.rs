//! `<root>/<arm>/state`: the executor publishes its `JointState`, anyone may read the
//! newest one (latest-value semantics).

use iceoryx2::node::Node;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::sample::Sample;

use super::{EVENT_SENT, Endpoint, Ipc, IpcError, ServiceNames, with_events};
use crate::messages::JointState;

type StateFactory =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, JointState, ()>;

fn state_service(node: &Node<Ipc>, name: &str) -> Result<StateFactory, IpcError> {
    let service_name = name
        .try_into()
        .map_err(|e| IpcError::new(format!("use service name `{name}`"), e))?;
    // Latest-value semantics: a slow reader sees the newest state, never a backlog, and a
    // late subscriber gets the last published one at once.
    node.service_builder(&service_name)
        .publish_subscribe::<JointState>()
        .enable_safe_overflow(true)
        .subscriber_max_buffer_size(1)
        .history_size(1)
        .max_publishers(2)
        .max_subscribers(16)
        .open_or_create()
        .map_err(|e| IpcError::new(format!("open service `{name}`"), e))
}

/// Publisher of `<root>/<arm>/state` (the executor).
pub type StatePublisher = Endpoint<Publisher<Ipc, JointState, ()>>;
/// Subscriber of `<root>/<arm>/state`.
pub type StateSubscriber = Endpoint<Subscriber<Ipc, JointState, ()>>;

pub fn state_publisher(
    node: &Node<Ipc>,
    names: &ServiceNames,
    arm: &str,
) -> Result<StatePublisher, IpcError> {
    let name = names.state(arm);
    let port = state_service(node, &name)?
        .publisher_builder()
        .create()
        .map_err(|e| IpcError::new(format!("create publisher on `{name}`"), e))?;
    with_events(node, &name, port)
}

pub fn state_subscriber(
    node: &Node<Ipc>,
    names: &ServiceNames,
    arm: &str,
) -> Result<StateSubscriber, IpcError> {
    let name = names.state(arm);
    let port = state_service(node, &name)?
        .subscriber_builder()
        .create()
        .map_err(|e| IpcError::new(format!("create subscriber on `{name}`"), e))?;
    with_events(node, &name, port)
}

impl StatePublisher {
    /// Publishes `state`; with `wake`, also notifies subscribers sleeping in a WaitSet
    /// (a syscall: the control loop passes `false` and lets readers poll at their rate).
    pub fn publish(&self, state: &JointState, wake: bool) -> Result<(), IpcError> {
        self.port
            .loan_uninit()
            .map_err(|e| IpcError::new("loan a state sample", e))?
            .write_payload(*state)
            .send()
            .map_err(|e| IpcError::new("publish a state sample", e))?;
        if wake {
            self.notify(EVENT_SENT);
        }
        Ok(())
    }
}

impl StatePublisher {
    /// Publishes `state` without waking anyone; false when no sample could be loaned or
    /// sent. Builds no error value, so the control loop can call it every tick.
    pub fn try_publish(&self, state: &JointState) -> bool {
        match self.port.loan_uninit() {
            Ok(sample) => sample.write_payload(*state).send().is_ok(),
            Err(_) => false,
        }
    }
}

impl StateSubscriber {
    /// The newest state, if one arrived since the last call. Validate before use.
    pub fn latest(&self) -> Result<Option<Sample<Ipc, JointState, ()>>, IpcError> {
        let _ = self.port.update_connections();
        let mut newest = None;
        while let Some(sample) = self
            .port
            .receive()
            .map_err(|e| IpcError::new("receive a state sample", e))?
        {
            newest = Some(sample);
        }
        Ok(newest)
    }
}
