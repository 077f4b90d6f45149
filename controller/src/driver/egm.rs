//! [`EgmDriver`]: an arm on a robot controller over ABB Externally Guided Motion.
//!
//! The controller is the UDP client: it sends an `EgmRobot` message every 4 ms to the
//! arm's port, and the driver answers each with the tick's command as `EgmSensor`. The
//! robot paces the loop: a tick runs on each message ([`RobotDriver::wait_for_robot`]),
//! with the loop's deadline as the longest wait. Datagrams from any address but the
//! configured robot's, and anything [`cell_egm::wire::RobotMessage::decode`] refuses, are
//! counted and ignored: they never move the arm. With no message for the timeout the
//! driver reports the robot silent; motors off, EGM not running and RAPID stopped are
//! reported from the robot's own message. The gripper and the part are simulated beside
//! the arm ([`Hand`]). Nothing on the tick's path allocates.

use std::io::ErrorKind;
use std::net::{IpAddr, SocketAddr, UdpSocket};
use std::os::fd::AsRawFd;
use std::time::Duration;

use cell_egm::wire::{RobotMessage, RobotReadiness, SensorReply};
use cell_egm::{JOINTS, to_radians};
use cell_robot::RobotModel;
use nalgebra::Isometry3;

use super::hand::Hand;
use super::{
    DriverCommand, DriverCounters, DriverHealth, DriverState, Joints, RobotDriver, TickStart,
};
use crate::clock::{add_ns, elapsed_ns, now};

/// Lost messages in a row the trajectory keeps time over (the robot's cycles): 100 ms.
const MAX_CATCH_UP_CYCLES: u32 = 25;

/// Why the robot is not ready for the control loop yet.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum NotReady {
    #[error("no EGM message yet on udp port {port} from {robot_ip}")]
    Silent { port: u16, robot_ip: IpAddr },
    #[error("the robot reports {0:?}")]
    Robot(DriverHealth),
}

/// Where the robot's messages come from, and how long silence may last.
#[derive(Debug, Clone, PartialEq)]
pub struct EgmSettings {
    /// The UDP port to listen on (all interfaces).
    pub port: u16,
    /// The controller's address: the only source accepted.
    pub robot_ip: IpAddr,
    /// No message for this long: the robot is silent.
    pub timeout: Duration,
}

/// An IRB140 over EGM with the simulated 2F-85.
pub struct EgmDriver {
    socket: UdpSocket,
    settings: EgmSettings,
    timeout_ns: i64,
    robot_model: RobotModel,
    base: Isometry3<f64>,
    hand: Hand,
    /// Where answers go: the source of the last accepted message.
    robot: Option<SocketAddr>,
    last: Option<RobotMessage>,
    /// When the last accepted message came (monotonic).
    heard: Option<libc::timespec>,
    q: Joints,
    qd: Joints,
    /// The tick began with a robot message.
    fresh: bool,
    /// The robot's cycles since the last tick it started, from its sequence numbers.
    cycles: u32,
    reply: SensorReply,
    seqno: u32,
    epoch: libc::timespec,
    counters: DriverCounters,
    buf: [u8; 2048],
}

impl EgmDriver {
    /// Binds the arm's port.
    pub fn bind(
        settings: EgmSettings,
        robot_model: RobotModel,
        hand: Hand,
        base: Isometry3<f64>,
    ) -> std::io::Result<Self> {
        let socket = UdpSocket::bind(("0.0.0.0", settings.port))?;
        socket.set_nonblocking(true)?;
        Ok(Self {
            socket,
            timeout_ns: settings.timeout.as_nanos() as i64,
            settings,
            robot_model,
            base,
            hand,
            robot: None,
            last: None,
            heard: None,
            q: [0.0; JOINTS],
            qd: [0.0; JOINTS],
            fresh: false,
            cycles: 0,
            reply: SensorReply::new(),
            seqno: 0,
            epoch: now(),
            counters: DriverCounters::default(),
            buf: [0; 2048],
        })
    }

    /// Before the control loop starts: waits until the robot reports itself ready,
    /// answering each message with its own measured position (so a controller whose EGM
    /// stopped for want of answers starts again). `waiting` is told every `every` while
    /// nothing usable came; it returns false to give up.
    pub fn wait_until_ready(
        &mut self,
        every: Duration,
        mut waiting: impl FnMut(&NotReady) -> bool,
    ) -> Result<(), NotReady> {
        let mut next_word = add_ns(now(), every.as_nanos() as i64);
        loop {
            let deadline = add_ns(now(), 100_000_000);
            if let TickStart::Robot { .. } = self.wait_for_robot(&deadline) {
                let hold = DriverCommand {
                    positions_rad: self.q,
                    velocities_rad_s: [0.0; JOINTS],
                    gripper: super::GripperTarget {
                        width_m: self.hand.width_m(),
                        close: false,
                    },
                };
                self.answer(&hold);
                if self.state().health == DriverHealth::Ready {
                    // The loop counts from its own start.
                    self.counters = DriverCounters::default();
                    return Ok(());
                }
            }
            if elapsed_ns(next_word, now()) >= 0 {
                next_word = add_ns(now(), every.as_nanos() as i64);
                let why = match (self.last, self.state().health) {
                    (None, _) => NotReady::Silent {
                        port: self.settings.port,
                        robot_ip: self.settings.robot_ip,
                    },
                    (Some(_), health) => NotReady::Robot(health),
                };
                if !waiting(&why) {
                    return Err(why);
                }
            }
        }
    }

    /// Takes one datagram: true when it is a robot message to act on.
    fn accept(&mut self, len: usize, from: SocketAddr) -> bool {
        if from.ip() != self.settings.robot_ip {
            self.counters.foreign += 1;
            return false;
        }
        let Ok(message) = RobotMessage::decode(&self.buf[..len]) else {
            self.counters.malformed += 1;
            return false;
        };
        let previous = self.q;
        self.q = to_radians(&message.joints_deg);
        match self.last {
            Some(last) if message.seqno > last.seqno => {
                let gap = message.seqno - last.seqno;
                self.counters.missed += u64::from(gap - 1);
                // A longer gap is a controller that stopped and went on, not lost messages.
                self.cycles += if gap <= MAX_CATCH_UP_CYCLES { gap } else { 1 };
                let dt_ms = message.tm_ms.wrapping_sub(last.tm_ms);
                self.qd = if (1..1000).contains(&dt_ms) {
                    std::array::from_fn(|j| (self.q[j] - previous[j]) / (f64::from(dt_ms) * 1e-3))
                } else {
                    [0.0; JOINTS]
                };
            }
            // The first message, or a controller that started its count again.
            _ => {
                self.qd = [0.0; JOINTS];
                self.cycles += 1;
            }
        }
        self.last = Some(message);
        self.heard = Some(now());
        self.robot = Some(from);
        true
    }

    /// Sends the command to the robot: the answer to its message, or on a tick whose
    /// message did not come, unasked (EGM takes a correction at any time), so the robot
    /// never misses a step of the path.
    fn answer(&mut self, command: &DriverCommand) {
        let Some(robot) = self.robot else { return };
        self.seqno = self.seqno.wrapping_add(1);
        let tm_ms = (elapsed_ns(self.epoch, now()) / 1_000_000) as u32;
        let bytes = self.reply.encode(
            self.seqno,
            tm_ms,
            &command.positions_rad,
            &command.velocities_rad_s,
        );
        // A lost answer is like a lost datagram: the controller keeps its last target.
        let _ = self.socket.send_to(bytes, robot);
    }

    pub fn robot_model(&self) -> &RobotModel {
        &self.robot_model
    }

    fn flange(&self) -> Isometry3<f64> {
        self.base * self.robot_model.flange(&self.q)
    }
}

impl RobotDriver for EgmDriver {
    fn state(&self) -> DriverState {
        let silent = self
            .heard
            .is_none_or(|heard| elapsed_ns(heard, now()) > self.timeout_ns);
        let health = match (silent, self.last.map(|m| m.readiness())) {
            (true, _) | (_, None) => DriverHealth::Silent,
            (false, Some(RobotReadiness::Ready)) => DriverHealth::Ready,
            (false, Some(RobotReadiness::MotorsOff)) => DriverHealth::MotorsOff,
            (false, Some(RobotReadiness::EgmNotRunning)) => DriverHealth::EgmNotRunning,
            (false, Some(RobotReadiness::RapidStopped)) => DriverHealth::RapidStopped,
        };
        DriverState {
            health,
            converged: self.last.and_then(|m| m.convergence_met),
            fresh: self.fresh,
            ..self.hand.with_arm(self.q, self.qd)
        }
    }

    fn cycle(&mut self, command: &DriverCommand, dt_s: f64) -> DriverState {
        self.answer(command);
        self.hand.command(command.gripper);
        let flange = self.flange();
        self.hand.step(dt_s, &flange);
        self.state()
    }

    fn place_part(&mut self, part: &cell_sim::PartPlacement) {
        self.hand.place_part(part);
    }

    fn reset(&mut self) {
        self.hand.reset();
    }

    fn gripper_counters(&self) -> Option<cell_gripper::client::Counters> {
        self.hand.gripper_counters()
    }

    fn robot_paced(&self) -> bool {
        true
    }

    fn wait_for_robot(&mut self, deadline: &libc::timespec) -> TickStart {
        loop {
            let mut heard = false;
            loop {
                match self.socket.recv_from(&mut self.buf) {
                    Ok((len, from)) => heard |= self.accept(len, from),
                    Err(e) if e.kind() == ErrorKind::WouldBlock => break,
                    // ICMP errors of an earlier answer (port unreachable) and the like.
                    Err(_) => break,
                }
            }
            if heard {
                self.fresh = true;
                let cycles = std::mem::take(&mut self.cycles);
                return TickStart::Robot { cycles };
            }
            let left = elapsed_ns(now(), *deadline);
            if left <= 0 {
                self.fresh = false;
                self.counters.timeouts += 1;
                return TickStart::Deadline;
            }
            let mut poll = libc::pollfd {
                fd: self.socket.as_raw_fd(),
                events: libc::POLLIN,
                revents: 0,
            };
            let wait = libc::timespec {
                tv_sec: (left / 1_000_000_000) as libc::time_t,
                tv_nsec: (left % 1_000_000_000) as libc::c_long,
            };
            // SAFETY: one valid pollfd, a valid timeout, no signal mask change.
            unsafe { libc::ppoll(&mut poll, 1, &wait, std::ptr::null()) };
        }
    }

    fn counters(&self) -> DriverCounters {
        self.counters
    }
}
