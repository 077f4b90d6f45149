//! The sensor's side of an EGM exchange, fit for a control thread.
//!
//! [`RobotMessage::decode`] reads the fields of an `EgmRobot` datagram the cell uses
//! (header, measured joints, motor / EGM / RAPID state, convergence) straight from the
//! bytes: no allocation, no panic, and an [`DecodeError`] naming what was wrong for
//! anything truncated, malformed, of the wrong joint count or not finite. Fields it does
//! not use are skipped by their wire type, as protobuf requires. [`SensorReply`] keeps
//! one `EgmSensor` and one byte buffer and rewrites them each cycle.

use prost::Message;

use crate::proto::{self, egm_header::MessageType};
use crate::{JOINTS, to_degrees};

/// Why a datagram is not a usable `EgmRobot` message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    #[error("the message ends inside a field")]
    Truncated,
    #[error("a varint runs past 10 bytes")]
    VarintTooLong,
    #[error("field {field} has wire type {wire}, which it cannot have")]
    WireType { field: u32, wire: u8 },
    #[error("field number 0 or a group (wire types 3, 4), which EGM never sends")]
    Unsupported,
    #[error("{count} joint values where the IRB140 has 6")]
    JointCount { count: usize },
    #[error("joint {joint} is not a finite number")]
    NotFinite { joint: usize },
    #[error("no measured joints (feedBack.joints)")]
    NoFeedback,
    #[error("message type {mtype}, where the robot sends DATA (2)")]
    NotData { mtype: u64 },
}

/// What the cell reads of one `EgmRobot` message.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RobotMessage {
    pub seqno: u32,
    /// The controller's send time stamp (ms).
    pub tm_ms: u32,
    /// Measured joints (degrees).
    pub joints_deg: [f64; JOINTS],
    /// `EgmMotorState` code: 1 on, 2 off, 0 absent or undefined.
    pub motor_state: i32,
    /// `EgmMCIState` code: 1 error, 2 stopped, 3 running, 0 absent or undefined.
    pub mci_state: i32,
    /// `mciConvergenceMet`, where the controller sends it.
    pub convergence_met: Option<bool>,
    /// `EgmRapidCtrlExecState` code: 1 stopped, 2 running, 0 absent or undefined.
    pub rapid_state: i32,
}

/// The robot's state as the cell needs it to command.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RobotReadiness {
    Ready,
    MotorsOff,
    /// EGM is not running on the controller (stopped or in error): no EGMRunJoint active.
    EgmNotRunning,
    RapidStopped,
}

impl RobotMessage {
    /// Decodes one datagram.
    pub fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let mut message = Self::default();
        let mut mtype = None;
        let mut joints = None;
        let mut r = Reader(bytes);
        while !r.is_empty() {
            let (field, wire) = r.key()?;
            match (field, wire) {
                (1, 2) => {
                    let mut h = Reader(r.bytes()?);
                    while !h.is_empty() {
                        match h.key()? {
                            (1, 0) => message.seqno = h.varint()? as u32,
                            (2, 0) => message.tm_ms = h.varint()? as u32,
                            (3, 0) => mtype = Some(h.varint()?),
                            (f @ 1..=3, w) => {
                                return Err(DecodeError::WireType { field: f, wire: w });
                            }
                            (_, w) => h.skip(w)?,
                        }
                    }
                }
                (2, 2) => {
                    let mut feedback = Reader(r.bytes()?);
                    while !feedback.is_empty() {
                        match feedback.key()? {
                            (1, 2) => {
                                joints =
                                    Some(read_joints(feedback.bytes()?, &mut message.joints_deg)?)
                            }
                            (1, w) => return Err(DecodeError::WireType { field: 1, wire: w }),
                            (_, w) => feedback.skip(w)?,
                        }
                    }
                }
                (4, 2) => message.motor_state = read_state(r.bytes()?)?,
                (5, 2) => message.mci_state = read_state(r.bytes()?)?,
                (6, 0) => message.convergence_met = Some(r.varint()? != 0),
                (8, 2) => message.rapid_state = read_state(r.bytes()?)?,
                (f @ (1 | 2 | 4 | 5 | 6 | 8), w) => {
                    return Err(DecodeError::WireType { field: f, wire: w });
                }
                (_, w) => r.skip(w)?,
            }
        }
        match mtype {
            Some(2) => {}
            other => {
                return Err(DecodeError::NotData {
                    mtype: other.unwrap_or(0),
                });
            }
        }
        match joints {
            Some(JOINTS) => Ok(message),
            Some(count) => Err(DecodeError::JointCount { count }),
            None => Err(DecodeError::NoFeedback),
        }
    }

    /// Whether the controller is ready to be commanded, and if not, why.
    pub fn readiness(&self) -> RobotReadiness {
        use proto::egm_mci_state::MciStateType;
        use proto::egm_motor_state::MotorStateType;
        use proto::egm_rapid_ctrl_exec_state::RapidCtrlExecStateType;
        if self.motor_state != MotorStateType::MotorsOn as i32 {
            RobotReadiness::MotorsOff
        } else if self.rapid_state != RapidCtrlExecStateType::RapidRunning as i32 {
            RobotReadiness::RapidStopped
        } else if self.mci_state != MciStateType::MciRunning as i32 {
            RobotReadiness::EgmNotRunning
        } else {
            RobotReadiness::Ready
        }
    }
}

/// Reads `EgmJoints` (field 1, repeated double, packed or not) into `out`; returns the
/// count, refusing more than `out` holds and values that are not finite.
fn read_joints(bytes: &[u8], out: &mut [f64; JOINTS]) -> Result<usize, DecodeError> {
    let mut count = 0;
    let mut put = |value: f64, count: &mut usize| {
        if *count >= JOINTS {
            return Err(DecodeError::JointCount { count: *count + 1 });
        }
        if !value.is_finite() {
            return Err(DecodeError::NotFinite { joint: *count });
        }
        out[*count] = value;
        *count += 1;
        Ok(())
    };
    let mut r = Reader(bytes);
    while !r.is_empty() {
        match r.key()? {
            (1, 1) => put(r.fixed64()?, &mut count)?,
            (1, 2) => {
                let mut packed = Reader(r.bytes()?);
                while !packed.is_empty() {
                    put(packed.fixed64()?, &mut count)?;
                }
            }
            (1, w) => return Err(DecodeError::WireType { field: 1, wire: w }),
            (_, w) => r.skip(w)?,
        }
    }
    Ok(count)
}

/// Reads the one enum field (1) of a state message; 0 when absent.
fn read_state(bytes: &[u8]) -> Result<i32, DecodeError> {
    let mut state = 0;
    let mut r = Reader(bytes);
    while !r.is_empty() {
        match r.key()? {
            (1, 0) => state = r.varint()? as i32,
            (1, w) => return Err(DecodeError::WireType { field: 1, wire: w }),
            (_, w) => r.skip(w)?,
        }
    }
    Ok(state)
}

/// Protobuf wire format over a byte slice.
struct Reader<'a>(&'a [u8]);

impl<'a> Reader<'a> {
    fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    fn take(&mut self, n: usize) -> Result<&'a [u8], DecodeError> {
        if n > self.0.len() {
            return Err(DecodeError::Truncated);
        }
        let (head, rest) = self.0.split_at(n);
        self.0 = rest;
        Ok(head)
    }

    fn varint(&mut self) -> Result<u64, DecodeError> {
        let mut value = 0u64;
        for i in 0..10 {
            let byte = self.take(1)?[0];
            value |= u64::from(byte & 0x7f) << (7 * i);
            if byte & 0x80 == 0 {
                return Ok(value);
            }
        }
        Err(DecodeError::VarintTooLong)
    }

    fn key(&mut self) -> Result<(u32, u8), DecodeError> {
        let key = self.varint()?;
        let field = (key >> 3) as u32;
        let wire = (key & 7) as u8;
        if field == 0 || key >> 3 > u64::from(u32::MAX) || wire == 3 || wire == 4 {
            return Err(DecodeError::Unsupported);
        }
        Ok((field, wire))
    }

    fn fixed64(&mut self) -> Result<f64, DecodeError> {
        let bytes = self.take(8)?;
        let mut raw = [0u8; 8];
        raw.copy_from_slice(bytes);
        Ok(f64::from_le_bytes(raw))
    }

    fn bytes(&mut self) -> Result<&'a [u8], DecodeError> {
        let len = self.varint()?;
        let len = usize::try_from(len).map_err(|_| DecodeError::Truncated)?;
        self.take(len)
    }

    fn skip(&mut self, wire: u8) -> Result<(), DecodeError> {
        match wire {
            0 => self.varint().map(drop),
            1 => self.take(8).map(drop),
            2 => self.bytes().map(drop),
            5 => self.take(4).map(drop),
            _ => Err(DecodeError::Unsupported),
        }
    }
}

/// The sensor's answer, kept between cycles: after the first, encoding allocates nothing.
pub struct SensorReply {
    message: proto::EgmSensor,
    bytes: Vec<u8>,
}

impl Default for SensorReply {
    fn default() -> Self {
        Self::new()
    }
}

impl SensorReply {
    pub fn new() -> Self {
        let joints = || proto::EgmJoints {
            joints: Vec::with_capacity(JOINTS),
        };
        Self {
            message: proto::EgmSensor {
                header: Some(proto::EgmHeader {
                    seqno: Some(0),
                    tm: Some(0),
                    mtype: Some(MessageType::MsgtypeCorrection as i32),
                }),
                planned: Some(proto::EgmPlanned {
                    joints: Some(joints()),
                    ..Default::default()
                }),
                speed_ref: Some(proto::EgmSpeedRef {
                    joints: Some(joints()),
                    ..Default::default()
                }),
            },
            bytes: Vec::with_capacity(256),
        }
    }

    /// Encodes a correction: joint targets (rad) and speed references (rad/s), with the
    /// sensor's own sequence number and time stamp (ms).
    pub fn encode(
        &mut self,
        seqno: u32,
        tm_ms: u32,
        positions_rad: &[f64; JOINTS],
        velocities_rad_s: &[f64; JOINTS],
    ) -> &[u8] {
        let m = &mut self.message;
        if let Some(h) = m.header.as_mut() {
            h.seqno = Some(seqno);
            h.tm = Some(tm_ms);
        }
        if let Some(j) = m.planned.as_mut().and_then(|p| p.joints.as_mut()) {
            j.joints.clear();
            j.joints.extend_from_slice(&to_degrees(positions_rad));
        }
        if let Some(j) = m.speed_ref.as_mut().and_then(|s| s.joints.as_mut()) {
            j.joints.clear();
            j.joints.extend_from_slice(&to_degrees(velocities_rad_s));
        }
        self.bytes.clear();
        // A Vec grows as needed: encoding into it cannot run out of room.
        let _ = m.encode(&mut self.bytes);
        &self.bytes
    }
}

#[cfg(test)]
mod tests;
