//! The gripper thread's side: activating and calibrating the 2F-85, writing targets,
//! reading its status over Modbus, `poll_hz` times a second ([`Gripper::run`]).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use cell_gripper::client::{Client, Counters, ExchangeError};
use cell_gripper::modbus::{Registers, Request, Response, Transport};
use cell_gripper::port::Port;
use cell_gripper::robotiq::{
    ACTION_REQUEST_REGISTER, ActionRequest, Activation, Object, REGISTERS, STATUS_REGISTER, Status,
    Stroke,
};
use crossbeam::queue::ArrayQueue;

use super::GripperTarget;

use super::{Endpoint, GripperHealth, GripperReport, Order, RobotiqSettings};

/// Why an activation failed.
#[derive(Debug)]
pub(super) enum ActivationError {
    Link(String),
    Fault(u8),
    Timeout(&'static str),
}

impl std::fmt::Display for ActivationError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ActivationError::Link(e) => write!(f, "{e}"),
            ActivationError::Fault(code) => write!(
                f,
                "fault {code:#04x}: {}",
                cell_gripper::robotiq::fault_text(*code)
            ),
            ActivationError::Timeout(what) => write!(f, "{what} did not finish in time"),
        }
    }
}

/// The thread's side: the connection and what it knows of the gripper.
pub(super) struct Gripper {
    pub(super) settings: RobotiqSettings,
    pub(super) client: Option<Client>,
    pub(super) stroke: Stroke,
    pub(super) status: Status,
    pub(super) health: GripperHealth,
    /// The last valid answer.
    pub(super) heard: Instant,
    /// The target to write, and whether it was written.
    pub(super) target: Option<GripperTarget>,
    pub(super) written: bool,
    /// Counters of connections before the current one.
    pub(super) past: Counters,
    pub(super) generation: u32,
    /// Set when the executor shuts down: a re-activation in progress gives up.
    pub(super) stop: Option<Arc<AtomicBool>>,
}

impl Gripper {
    pub(super) fn new(settings: RobotiqSettings) -> Self {
        let stroke = Stroke {
            stroke_m: settings.stroke_m,
            ..Stroke::NOMINAL_2F85
        };
        Self {
            settings,
            client: None,
            stroke,
            status: Status::default(),
            health: GripperHealth::Activating,
            heard: Instant::now(),
            target: None,
            written: true,
            past: Counters::default(),
            generation: 0,
            stop: None,
        }
    }

    pub(super) fn counters(&self) -> Counters {
        let now = self.client.as_ref().map(|c| c.counters).unwrap_or_default();
        let p = &self.past;
        Counters {
            requests: p.requests + now.requests,
            answers: p.answers + now.answers,
            malformed: p.malformed + now.malformed,
            bad_crc: p.bad_crc + now.bad_crc,
            foreign: p.foreign + now.foreign,
            timeouts: p.timeouts + now.timeouts,
            exceptions: p.exceptions + now.exceptions,
        }
    }

    pub(super) fn report(&self) -> GripperReport {
        GripperReport {
            health: self.health,
            width_m: self.stroke.width_m(self.status.position),
            object: self.status.object,
            position: self.status.position,
            counters: self.counters(),
            generation: self.generation,
        }
    }

    /// One exchange, connecting first when there is no connection; a failed transport
    /// is dropped (and reconnected next time).
    pub(super) fn exchange(&mut self, request: &Request) -> Result<Response, String> {
        if self.client.is_none() {
            let transport = match &self.settings.endpoint {
                Endpoint::Tcp(address) => {
                    Port::connect_tcp(*address, self.settings.timeout).map(|p| (p, Transport::Tcp))
                }
                Endpoint::Rtu { device, baud } => {
                    Port::open_serial(device, *baud).map(|p| (p, Transport::Rtu))
                }
            };
            let (port, transport) =
                transport.map_err(|e| format!("cannot reach {}: {e}", self.settings.endpoint))?;
            self.client = Some(Client::new(port, transport, self.settings.unit_id));
        }
        let Some(client) = self.client.as_mut() else {
            return Err("no connection".into());
        };
        match client.exchange(request, self.settings.timeout) {
            Ok(response) => {
                self.heard = Instant::now();
                Ok(response)
            }
            Err(ExchangeError::Timeout) => Err(format!(
                "no answer from {} within {} ms",
                self.settings.endpoint,
                self.settings.timeout.as_millis()
            )),
            Err(ExchangeError::Io(e)) => {
                if let Some(c) = self.client.take() {
                    let n = c.counters;
                    let p = &mut self.past;
                    p.requests += n.requests;
                    p.answers += n.answers;
                    p.malformed += n.malformed;
                    p.bad_crc += n.bad_crc;
                    p.foreign += n.foreign;
                    p.timeouts += n.timeouts;
                    p.exceptions += n.exceptions;
                }
                Err(format!("{}: {e}", self.settings.endpoint))
            }
        }
    }

    pub(super) fn write(&mut self, request: ActionRequest) -> Result<(), String> {
        let Some(values) = Registers::new(&request.to_registers()) else {
            return Err("an action request that does not fit a frame".into());
        };
        match self.exchange(&Request::WriteMultiple {
            start: ACTION_REQUEST_REGISTER,
            values,
        })? {
            Response::WriteMultiple { .. } => Ok(()),
            Response::Exception { code, .. } => {
                Err(format!("the gripper refused the write (exception {code})"))
            }
            Response::ReadHolding { .. } => Err("a read answer to a write".into()),
        }
    }

    pub(super) fn read_status(&mut self) -> Result<Status, String> {
        match self.exchange(&Request::ReadHolding {
            start: STATUS_REGISTER,
            count: REGISTERS as u16,
        })? {
            Response::ReadHolding { values } if values.as_slice().len() == REGISTERS => {
                let v = values.as_slice();
                let status = Status::from_registers([v[0], v[1], v[2]]);
                self.status = status;
                Ok(status)
            }
            Response::Exception { code, .. } => {
                Err(format!("the gripper refused the read (exception {code})"))
            }
            _ => Err("an answer that is not the status".into()),
        }
    }

    pub(super) fn go_to(&mut self, position: u8) -> Result<(), String> {
        self.write(ActionRequest {
            activate: true,
            go_to: true,
            position,
            speed: self.settings.speed,
            force: self.settings.force,
            ..ActionRequest::default()
        })
    }

    pub(super) fn stopping(&self) -> bool {
        self.stop
            .as_ref()
            .is_some_and(|s| s.load(Ordering::Relaxed))
    }

    /// Polls the status until `done` holds, a fault shows or the deadline passes.
    pub(super) fn wait_for(
        &mut self,
        deadline: Instant,
        what: &'static str,
        done: impl Fn(&Status) -> bool,
    ) -> Result<Status, ActivationError> {
        loop {
            match self.read_status() {
                Ok(s) if cell_gripper::robotiq::fault_is_major(s.fault) => {
                    return Err(ActivationError::Fault(s.fault));
                }
                Ok(s) if done(&s) => return Ok(s),
                Ok(_) => {}
                Err(e) if Instant::now() >= deadline => return Err(ActivationError::Link(e)),
                Err(_) => {}
            }
            if Instant::now() >= deadline || self.stopping() {
                return Err(ActivationError::Timeout(what));
            }
            std::thread::sleep(self.settings.poll_period);
        }
    }

    /// Reset, activate, calibrate the stroke, and open fully.
    pub(super) fn activate(&mut self, deadline: Instant) -> Result<(), ActivationError> {
        self.health = GripperHealth::Activating;
        let retry = |g: &mut Self, request: ActionRequest| loop {
            match g.write(request) {
                Ok(()) => return Ok(()),
                Err(e) if Instant::now() >= deadline || g.stopping() => {
                    return Err(ActivationError::Link(e));
                }
                Err(_) => std::thread::sleep(g.settings.poll_period),
            }
        };
        retry(self, ActionRequest::default())?;
        retry(
            self,
            ActionRequest {
                activate: true,
                ..ActionRequest::default()
            },
        )?;
        self.wait_for(deadline, "the activation", |s| {
            s.activated && s.activation == Activation::Complete
        })?;
        let stopped = |s: &Status| s.object != Object::Moving;
        self.go_to(255).map_err(ActivationError::Link)?;
        let closed = self.wait_for(deadline, "the stroke calibration (closing)", stopped)?;
        self.go_to(0).map_err(ActivationError::Link)?;
        let open = self.wait_for(deadline, "the stroke calibration (opening)", stopped)?;
        // Fingers that stopped on something did not reach the stroke's end (a part left
        // in the hand at a re-activation): the last calibration's end stands.
        let closed_position = if closed.object == Object::ContactClosing {
            eprintln!(
                "executor: gripper: the calibration's close stopped on an object at position {}; keeping closed = {}",
                closed.position, self.stroke.closed_position
            );
            self.stroke.closed_position
        } else {
            closed.position
        };
        self.stroke = Stroke {
            open_position: open.position,
            closed_position: closed_position.max(open.position.saturating_add(1)),
            stroke_m: self.settings.stroke_m,
        };
        self.target = None;
        self.written = true;
        self.heard = Instant::now();
        self.health = GripperHealth::Ready;
        Ok(())
    }

    /// The thread's loop: orders in, one exchange per period, a report out.
    pub(super) fn run(
        &mut self,
        orders: &ArrayQueue<Order>,
        reports: &ArrayQueue<GripperReport>,
        stop: &AtomicBool,
    ) {
        let mut next = Instant::now();
        while !stop.load(Ordering::Relaxed) {
            let mut reactivate = false;
            while let Some(order) = orders.pop() {
                match order {
                    Order::Target(t) => {
                        self.target = Some(t);
                        self.written = false;
                    }
                    Order::Reactivate(generation) => {
                        self.generation = generation;
                        reactivate = true;
                    }
                }
            }
            if reactivate {
                self.health = GripperHealth::Activating;
                reports.force_push(self.report());
                let deadline = Instant::now() + self.settings.activation_timeout;
                if self.activate(deadline).is_err() {
                    self.health = GripperHealth::ActivationFailed;
                }
            } else if self.health != GripperHealth::ActivationFailed {
                self.cycle();
            }
            reports.force_push(self.report());
            next += self.settings.poll_period;
            let now = Instant::now();
            if next > now {
                std::thread::sleep(next - now);
            } else {
                next = now;
            }
        }
    }

    /// One period: write a changed target, else read the status; judge health.
    pub(super) fn cycle(&mut self) {
        let result = match (self.written, self.target) {
            (false, Some(target)) => {
                let position = if target.close {
                    255
                } else {
                    self.stroke.position(target.width_m)
                };
                self.go_to(position).map(|()| self.written = true)
            }
            _ => self.read_status().map(|_| ()),
        };
        // Once not ready, the gripper stays so until a new activation.
        if self.health != GripperHealth::Ready {
            return;
        }
        let activated = self.status.activated && self.status.activation == Activation::Complete;
        if self.heard.elapsed() > self.settings.timeout {
            self.health = GripperHealth::Silent;
        } else if result.is_ok() && self.status.fault != 0 {
            self.health = GripperHealth::Fault(self.status.fault);
        } else if result.is_ok() && !activated {
            self.health = GripperHealth::Deactivated;
        }
    }
}
