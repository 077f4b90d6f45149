//! Latest-value services: `<root>/<arm>/state`, where the executor publishes its
//! `JointState`, and `<root>/<arm>/link`, where a bridge publishes the `LinkState` of a
//! remote arm. Anyone may read the newest sample.

use iceoryx2::node::Node;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::ZeroCopySend;
use iceoryx2::sample::Sample;

use super::{EVENT_SENT, Endpoint, Ipc, IpcError, ServiceNames, with_events};
use crate::messages::{JointState, LinkState};

type LatestFactory<T> = iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, T, ()>;

fn latest_service<T>(node: &Node<Ipc>, name: &str) -> Result<LatestFactory<T>, IpcError>
where
    T: std::fmt::Debug + ZeroCopySend + Copy,
{
    let service_name = name
        .try_into()
        .map_err(|e| IpcError::new(format!("use service name `{name}`"), e))?;
    // Latest-value semantics: a slow reader sees the newest state, never a backlog, and a
    // late subscriber gets the last published one at once.
    node.service_builder(&service_name)
        .publish_subscribe::<T>()
        .enable_safe_overflow(true)
        .subscriber_max_buffer_size(1)
        .history_size(1)
        .max_publishers(2)
        .max_subscribers(16)
        .open_or_create()
        .map_err(|e| IpcError::new(format!("open service `{name}`"), e))
}

/// Publisher of a latest-value service.
pub type LatestPublisher<T> = Endpoint<Publisher<Ipc, T, ()>>;
/// Subscriber of a latest-value service.
pub type LatestSubscriber<T> = Endpoint<Subscriber<Ipc, T, ()>>;
/// Publisher of `<root>/<arm>/state` (the executor).
pub type StatePublisher = LatestPublisher<JointState>;
/// Subscriber of `<root>/<arm>/state`.
pub type StateSubscriber = LatestSubscriber<JointState>;
/// Publisher of `<root>/<arm>/link` (the planner host's bridge).
pub type LinkPublisher = LatestPublisher<LinkState>;
/// Subscriber of `<root>/<arm>/link` (the planner).
pub type LinkSubscriber = LatestSubscriber<LinkState>;

fn latest_publisher<T>(node: &Node<Ipc>, name: &str) -> Result<LatestPublisher<T>, IpcError>
where
    T: std::fmt::Debug + ZeroCopySend + Copy,
{
    let port = latest_service::<T>(node, name)?
        .publisher_builder()
        .create()
        .map_err(|e| IpcError::new(format!("create publisher on `{name}`"), e))?;
    with_events(node, name, port)
}

fn latest_subscriber<T>(node: &Node<Ipc>, name: &str) -> Result<LatestSubscriber<T>, IpcError>
where
    T: std::fmt::Debug + ZeroCopySend + Copy,
{
    let port = latest_service::<T>(node, name)?
        .subscriber_builder()
        .create()
        .map_err(|e| IpcError::new(format!("create subscriber on `{name}`"), e))?;
    with_events(node, name, port)
}

pub fn state_publisher(
    node: &Node<Ipc>,
    names: &ServiceNames,
    arm: &str,
) -> Result<StatePublisher, IpcError> {
    latest_publisher(node, &names.state(arm))
}

pub fn state_subscriber(
    node: &Node<Ipc>,
    names: &ServiceNames,
    arm: &str,
) -> Result<StateSubscriber, IpcError> {
    latest_subscriber(node, &names.state(arm))
}

pub fn link_publisher(
    node: &Node<Ipc>,
    names: &ServiceNames,
    arm: &str,
) -> Result<LinkPublisher, IpcError> {
    latest_publisher(node, &names.link(arm))
}

pub fn link_subscriber(
    node: &Node<Ipc>,
    names: &ServiceNames,
    arm: &str,
) -> Result<LinkSubscriber, IpcError> {
    latest_subscriber(node, &names.link(arm))
}

impl<T: std::fmt::Debug + ZeroCopySend + Copy> LatestPublisher<T> {
    /// Publishes `state`; with `wake`, also notifies subscribers sleeping in a WaitSet
    /// (a syscall: the control loop passes `false` and lets readers poll at their rate).
    pub fn publish(&self, state: &T, wake: bool) -> Result<(), IpcError> {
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

impl<T: std::fmt::Debug + ZeroCopySend + Copy> LatestSubscriber<T> {
    /// The newest sample, if one arrived since the last call. Validate before use.
    pub fn latest(&self) -> Result<Option<Sample<Ipc, T, ()>>, IpcError> {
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
