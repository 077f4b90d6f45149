//! The simulated gripper behind the wire: its registers, the object between its fingers
//! (none, a fixed width, or where the cell's physics says the jaws meet the part), the
//! faults and silence it is told to show, and the counts it prints.

use std::sync::atomic::Ordering;
use std::time::Instant;

use cell_gripper::modbus::{FrameError, MAX_FRAME, Transport};
use cell_gripper::simulated::{SimulatedConfig, SimulatedGripper};
use cell_ipc::services::{self};

use super::signals::FAULT_SIGNALLED;

/// What gripper-sim counts.
#[derive(Default)]
pub struct Counts {
    pub reads: u64,
    pub writes: u64,
    pub malformed_bytes: u64,
    pub bad_crc: u64,
    pub foreign: u64,
    pub exceptions: u64,
    pub unanswered: u64,
    pub connections: u64,
}

impl std::fmt::Display for Counts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} status reads, {} action writes, {} exceptions answered; ignored: {} malformed bytes, {} bad CRC, {} for other units, {} while silent; {} connection(s)",
            self.reads,
            self.writes,
            self.exceptions,
            self.malformed_bytes,
            self.bad_crc,
            self.foreign,
            self.unanswered,
            self.connections
        )
    }
}

/// The simulated gripper and what it knows of its surroundings.
pub struct Sim {
    pub gripper: SimulatedGripper,
    pub config: SimulatedConfig,
    pub unit: u8,
    pub transport: Transport,
    pub started: Instant,
    pub stepped: Instant,
    /// The fault to raise, and when (s after start; none: on SIGUSR1).
    pub fault: Option<(u8, Option<f64>)>,
    pub silent_after_s: Option<f64>,
    pub said_silent: bool,
    pub object: ObjectSource,
    pub counts: Counts,
    pub stroke_m: f64,
    pub noise_every: Option<u64>,
    /// A state of the arm's executor came.
    pub heard_cell: bool,
    pub answers: u64,
    /// xorshift state of the noise.
    pub seed: u64,
}

pub enum ObjectSource {
    Absent,
    Fixed(f64),
    /// The executor's state, and the contact width it last said.
    Cell(Box<services::StateSubscriber>, Option<f64>),
}

impl Sim {
    /// The fingers' position (counts) where an opening of `width_m` is, rounded towards
    /// closed so the fingers reach what they stop on.
    pub fn position_of(&self, width_m: f64) -> u8 {
        let c = &self.config;
        let span = f64::from(c.closed_position) - f64::from(c.open_position);
        let closed_by = 1.0 - (width_m / self.stroke_m).clamp(0.0, 1.0);
        (f64::from(c.open_position) + closed_by * span)
            .ceil()
            .clamp(0.0, 255.0) as u8
    }

    /// Lets the time since the last step pass; takes the object and faults as they are now.
    pub fn step(&mut self) {
        let now = Instant::now();
        let object = match &mut self.object {
            ObjectSource::Absent => None,
            ObjectSource::Fixed(w) => Some(*w),
            ObjectSource::Cell(state, last) => {
                // A sample comes only when the executor published a new one.
                if let Ok(Some(sample)) = state.latest() {
                    let w = sample.payload().jaw_contact_width_m;
                    if !self.heard_cell {
                        eprintln!(
                            "gripper-sim: the arm's executor is heard: objects come from its world"
                        );
                        self.heard_cell = true;
                    }
                    *last = (w >= 0.0).then_some(w);
                }
                *last
            }
        };
        let at = object.map(|w| self.position_of(w));
        self.gripper.set_object(at);
        let due = |after_s: Option<f64>| match after_s {
            Some(s) => self.started.elapsed().as_secs_f64() >= s,
            None => FAULT_SIGNALLED.load(Ordering::Relaxed),
        };
        if let Some((code, after_s)) = self.fault
            && due(after_s)
        {
            eprintln!(
                "gripper-sim: fault {code:#04x} ({}) raised",
                cell_gripper::robotiq::fault_text(code)
            );
            self.gripper.inject_fault(code);
            self.fault = None;
        }
        self.gripper
            .step(now.duration_since(self.stepped).as_secs_f64());
        self.stepped = now;
    }

    pub fn random(&mut self) -> u64 {
        self.seed ^= self.seed << 13;
        self.seed ^= self.seed >> 7;
        self.seed ^= self.seed << 17;
        self.seed
    }

    /// Something that is not the answer, sent before it (see `--noise-every`).
    pub fn noise(
        &mut self,
        answer: &[u8],
        transaction: u16,
        response: &cell_gripper::modbus::Response,
        send: &mut dyn FnMut(&[u8]) -> std::io::Result<()>,
    ) -> std::io::Result<()> {
        let kind = (self.answers / self.noise_every.unwrap_or(1)) % 4;
        let mut bytes = [0u8; MAX_FRAME];
        match kind {
            0 => {
                let n = 1 + (self.random() % 8) as usize;
                for b in &mut bytes[..n] {
                    *b = self.random() as u8;
                }
                send(&bytes[..n])
            }
            1 => {
                let n = answer.len();
                bytes[..n].copy_from_slice(answer);
                match self.transport {
                    // The CRC's last byte flipped.
                    Transport::Rtu => bytes[n - 1] ^= 0xA5,
                    // A protocol id that is not Modbus.
                    Transport::Tcp => bytes[3] = 1,
                }
                send(&bytes[..n])
            }
            2 => {
                let other = self.unit.wrapping_add(1).max(1);
                let frame = self.transport.encode_response(other, transaction, response);
                send(frame.as_bytes())
            }
            _ => send(&answer[..answer.len() / 2]),
        }
    }

    pub fn silent(&mut self) -> bool {
        let silent = self
            .silent_after_s
            .is_some_and(|s| self.started.elapsed().as_secs_f64() >= s);
        if silent && !self.said_silent {
            eprintln!("gripper-sim: silent from now on (--silent-after-s)");
            self.said_silent = true;
        }
        silent
    }

    /// Answers every complete request at the front of `buf[..*len]` through `send`,
    /// skipping (and counting) what is not one; keeps an incomplete tail.
    pub fn serve(
        &mut self,
        buf: &mut [u8],
        len: &mut usize,
        send: &mut dyn FnMut(&[u8]) -> std::io::Result<()>,
    ) -> std::io::Result<()> {
        let mut at = 0;
        while at < *len {
            match self.transport.decode_request(&buf[at..*len]) {
                Ok(decoded) => {
                    at += decoded.used;
                    if decoded.unit != self.unit {
                        self.counts.foreign += 1;
                        continue;
                    }
                    if self.silent() {
                        self.counts.unanswered += 1;
                        continue;
                    }
                    self.step();
                    match decoded.message {
                        cell_gripper::modbus::Request::ReadHolding { .. } => self.counts.reads += 1,
                        cell_gripper::modbus::Request::WriteMultiple { .. } => {
                            self.counts.writes += 1
                        }
                    }
                    let response = self.gripper.answer(&decoded.message);
                    if matches!(response, cell_gripper::modbus::Response::Exception { .. }) {
                        self.counts.exceptions += 1;
                    }
                    let frame =
                        self.transport
                            .encode_response(self.unit, decoded.transaction, &response);
                    self.answers += 1;
                    if let Some(n) = self.noise_every
                        && self.answers.is_multiple_of(n)
                    {
                        self.noise(frame.as_bytes(), decoded.transaction, &response, send)?;
                    }
                    send(frame.as_bytes())?;
                }
                Err(FrameError::Incomplete) => break,
                Err(FrameError::BadCrc) => {
                    self.counts.bad_crc += 1;
                    at += 1;
                }
                Err(_) => {
                    self.counts.malformed_bytes += 1;
                    at += 1;
                }
            }
        }
        buf.copy_within(at..*len, 0);
        *len -= at;
        if *len == buf.len() {
            // A full buffer holding no request is garbage.
            self.counts.malformed_bytes += *len as u64;
            *len = 0;
        }
        Ok(())
    }
}
