//! A Robotiq 2F-85 over Modbus (RTU or TCP), on a thread of its own: the control thread
//! never waits on gripper I/O. It hands jaw targets over, and takes status reports back,
//! through bounded lock-free queues; the thread writes a target when it changes and
//! reads the status otherwise, `poll_hz` times a second.
//!
//! At start (and on each reset) the thread activates the gripper (rACT 0 → 1, waiting for
//! gSTA = activation complete) and calibrates the stroke: it closes the fingers fully and
//! opens them fully, and takes the positions they report as closed and open (a close that
//! stops on an object keeps the last closed end). The
//! activation itself moves the fingers through their stroke, so nothing may be between
//! them then. A target is then rPR (0 … 255, from the opening by the calibrated stroke),
//! rSP from `[gripper] jaw_speed_m_s` over the 2F-85's 20–150 mm/s, rFR from
//! `[gripper.robotiq] force`. A close asks for fully closed: the fingers stop on what is
//! between them and gOBJ says whether something was.

use std::net::SocketAddr;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use cell_config::CellConfig;
use cell_gripper::client::{Client, Counters, ExchangeError};
use cell_gripper::modbus::{Registers, Request, Response, Transport};
use cell_gripper::port::Port;
use cell_gripper::robotiq::{
    ACTION_REQUEST_REGISTER, ActionRequest, Activation, Object, REGISTERS, STATUS_REGISTER, Status,
    Stroke,
};
use crossbeam::queue::ArrayQueue;

use super::GripperTarget;

/// Where the gripper stands, as the driver sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GripperHealth {
    #[default]
    Ready,
    /// Activating (at start or after a reset): commands wait.
    Activating,
    /// No valid answer within the timeout.
    Silent,
    /// The gripper reported this gFLT code.
    Fault(u8),
    /// The activation or the calibration did not finish in time.
    ActivationFailed,
    /// The gripper reports itself not activated any more (it was power-cycled or reset
    /// by someone else): its stroke and state are unknown until a new activation.
    Deactivated,
}

/// One status report of the thread.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GripperReport {
    pub health: GripperHealth,
    /// The opening the fingers report (m).
    pub width_m: f64,
    pub object: Object,
    /// gPO.
    pub position: u8,
    pub counters: Counters,
    /// Activations asked for before this report: a report from before the last reset
    /// says nothing of the gripper since.
    pub generation: u32,
}

/// Where the gripper is and how to reach it.
#[derive(Debug, Clone)]
pub enum Endpoint {
    Tcp(SocketAddr),
    Rtu { device: PathBuf, baud: u32 },
}

impl std::fmt::Display for Endpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Endpoint::Tcp(a) => write!(f, "Modbus TCP {a}"),
            Endpoint::Rtu { device, baud } => {
                write!(f, "Modbus RTU on {} at {baud} baud", device.display())
            }
        }
    }
}

/// How the thread drives the gripper.
#[derive(Debug, Clone)]
pub struct RobotiqSettings {
    pub endpoint: Endpoint,
    pub unit_id: u8,
    pub timeout: Duration,
    pub poll_period: Duration,
    pub speed: u8,
    pub force: u8,
    pub activation_timeout: Duration,
    pub stroke_m: f64,
}

impl RobotiqSettings {
    /// The settings of the `index`-th arm's gripper in `cell`.
    pub fn of_cell(cell: &CellConfig, index: usize) -> anyhow::Result<Self> {
        let r = &cell.gripper.robotiq;
        let endpoint = match r.transport.as_str() {
            "rtu" => Endpoint::Rtu {
                device: PathBuf::from(&r.device),
                baud: r.baud,
            },
            _ => {
                let text = r.address_of(index).unwrap_or_default();
                Endpoint::Tcp(text.parse().map_err(|_| {
                    anyhow::anyhow!(
                        "[gripper.robotiq] address {:?} (arm {index}: {text:?}) is not host:port",
                        r.address
                    )
                })?)
            }
        };
        // The 2F-85 moves its fingers at 20 … 150 mm/s over rSP 0 … 255.
        let v = cell.gripper.jaw_speed_m_s;
        let speed = ((v - 0.020) / 0.130 * 255.0).round().clamp(0.0, 255.0) as u8;
        Ok(Self {
            endpoint,
            unit_id: r.unit_id,
            timeout: Duration::from_millis(u64::from(r.timeout_ms)),
            poll_period: Duration::from_secs_f64(1.0 / r.poll_hz),
            speed,
            force: r.force,
            activation_timeout: Duration::from_secs_f64(r.activation_timeout_s),
            stroke_m: cell.gripper.stroke_m,
        })
    }
}

/// What the control thread asks of the gripper thread.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Order {
    Target(GripperTarget),
    /// Activate again; the reports after it carry this generation.
    Reactivate(u32),
}

/// The control thread's end of the gripper thread.
pub struct RobotiqLink {
    orders: Arc<ArrayQueue<Order>>,
    reports: Arc<ArrayQueue<GripperReport>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    latest: GripperReport,
    last_target: Option<GripperTarget>,
    generation: u32,
    /// Orders the full queue refused (the thread far behind).
    pub dropped: u64,
}

/// Orders and reports in flight at most.
const QUEUE: usize = 16;

impl RobotiqLink {
    /// Connects, activates and calibrates the gripper (waiting for it, up to the
    /// activation timeout), then leaves it to its thread. An error says what failed.
    pub fn start(settings: RobotiqSettings) -> anyhow::Result<Self> {
        let mut gripper = Gripper::new(settings);
        let deadline = Instant::now() + gripper.settings.activation_timeout;
        gripper.activate(deadline).map_err(|e| {
            anyhow::anyhow!(
                "the Robotiq gripper on {} did not activate: {e} (is it powered and wired, unit id {}? [gripper.robotiq])",
                gripper.settings.endpoint,
                gripper.settings.unit_id
            )
        })?;
        let orders = Arc::new(ArrayQueue::new(QUEUE));
        let reports = Arc::new(ArrayQueue::new(QUEUE));
        let stop = Arc::new(AtomicBool::new(false));
        gripper.stop = Some(stop.clone());
        let latest = gripper.report();
        let (rx, tx, halt) = (orders.clone(), reports.clone(), stop.clone());
        let thread = std::thread::Builder::new()
            .name("gripper".into())
            .spawn(move || gripper.run(&rx, &tx, &halt))?;
        Ok(Self {
            orders,
            reports,
            stop,
            thread: Some(thread),
            latest,
            last_target: None,
            generation: 0,
            dropped: 0,
        })
    }

    /// Hands a new target over (only when it changed). Does not block or allocate.
    pub fn command(&mut self, target: GripperTarget) {
        if self.last_target == Some(target) {
            return;
        }
        self.last_target = Some(target);
        if self.orders.push(Order::Target(target)).is_err() {
            self.dropped += 1;
        }
    }

    /// Asks for a new activation (a reset after a fault or silence).
    pub fn reactivate(&mut self) {
        self.last_target = None;
        self.generation = self.generation.wrapping_add(1);
        if self
            .orders
            .push(Order::Reactivate(self.generation))
            .is_err()
        {
            self.dropped += 1;
        }
        self.latest.health = GripperHealth::Activating;
        self.latest.generation = self.generation;
    }

    /// The newest report. Does not block or allocate.
    pub fn poll(&mut self) -> GripperReport {
        while let Some(report) = self.reports.pop() {
            if report.generation == self.generation {
                self.latest = report;
            }
        }
        self.latest
    }

    pub fn latest(&self) -> GripperReport {
        self.latest
    }
}

impl Drop for RobotiqLink {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}

/// Why an activation failed.
#[derive(Debug)]
enum ActivationError {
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
struct Gripper {
    settings: RobotiqSettings,
    client: Option<Client>,
    stroke: Stroke,
    status: Status,
    health: GripperHealth,
    /// The last valid answer.
    heard: Instant,
    /// The target to write, and whether it was written.
    target: Option<GripperTarget>,
    written: bool,
    /// Counters of connections before the current one.
    past: Counters,
    generation: u32,
    /// Set when the executor shuts down: a re-activation in progress gives up.
    stop: Option<Arc<AtomicBool>>,
}

impl Gripper {
    fn new(settings: RobotiqSettings) -> Self {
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

    fn counters(&self) -> Counters {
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

    fn report(&self) -> GripperReport {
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
    fn exchange(&mut self, request: &Request) -> Result<Response, String> {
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

    fn write(&mut self, request: ActionRequest) -> Result<(), String> {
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

    fn read_status(&mut self) -> Result<Status, String> {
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

    fn go_to(&mut self, position: u8) -> Result<(), String> {
        self.write(ActionRequest {
            activate: true,
            go_to: true,
            position,
            speed: self.settings.speed,
            force: self.settings.force,
            ..ActionRequest::default()
        })
    }

    fn stopping(&self) -> bool {
        self.stop
            .as_ref()
            .is_some_and(|s| s.load(Ordering::Relaxed))
    }

    /// Polls the status until `done` holds, a fault shows or the deadline passes.
    fn wait_for(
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
    fn activate(&mut self, deadline: Instant) -> Result<(), ActivationError> {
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
    fn run(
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
    fn cycle(&mut self) {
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

#[cfg(test)]
mod tests {
    use super::*;

    fn settings(address: SocketAddr, activation_s: f64) -> RobotiqSettings {
        RobotiqSettings {
            endpoint: Endpoint::Tcp(address),
            unit_id: 9,
            timeout: Duration::from_millis(50),
            poll_period: Duration::from_millis(10),
            speed: 255,
            force: 100,
            activation_timeout: Duration::from_secs_f64(activation_s),
            stroke_m: 0.085,
        }
    }

    #[test]
    fn no_gripper_there_is_a_clear_error_within_the_activation_timeout() {
        // A port nothing listens on: bind one, note it, let it go.
        let address = std::net::TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap();
        let started = Instant::now();
        let Err(e) = RobotiqLink::start(settings(address, 0.3)) else {
            panic!("activated a gripper that is not there");
        };
        let text = format!("{e:#}");
        assert!(started.elapsed() < Duration::from_secs(2), "{text}");
        assert!(text.contains("did not activate"), "{text}");
        assert!(text.contains(&address.to_string()), "{text}");
        assert!(text.contains("unit id 9"), "{text}");
    }

    #[test]
    fn the_cells_jaw_speed_and_address_become_rsp_and_the_arms_port() {
        let mut cell = CellConfig::default();
        cell.gripper.robotiq.address = "10.0.0.5:502".into();
        cell.gripper.jaw_speed_m_s = 0.150;
        let s = RobotiqSettings::of_cell(&cell, 2).unwrap();
        assert_eq!(s.speed, 255);
        assert!(matches!(s.endpoint, Endpoint::Tcp(a) if a.to_string() == "10.0.0.5:504"));
        cell.gripper.jaw_speed_m_s = 0.020;
        assert_eq!(RobotiqSettings::of_cell(&cell, 0).unwrap().speed, 0);
        cell.gripper.jaw_speed_m_s = 0.1;
        // 100 mm/s is 80 of the 130 mm/s above the slowest: 157 of 255.
        assert_eq!(RobotiqSettings::of_cell(&cell, 0).unwrap().speed, 157);
    }
}
