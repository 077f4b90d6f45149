//! The cell's messages between machines: an explicit, versioned byte format.
//!
//! In shared memory the messages are `#[repr(C)]` structs, which is right between
//! processes of one build on one host. Between hosts nothing about layout, padding or byte
//! order may be assumed, so a bridge sends frames of this format instead:
//!
//! | bytes | content |
//! |---|---|
//! | 0‥4 | magic `RGCW` |
//! | 4 | format version ([`WIRE_VERSION`]) |
//! | 5 | message kind ([`WireKind`]) |
//! | 6‥8 | zero |
//! | 8‥ | the fields in declaration order |
//!
//! Integers are fixed-width little-endian, `f64` its IEEE-754 bits little-endian, text a
//! `u16` byte length and that much UTF-8 (never more than its field holds), a segment only
//! its `waypoint_count` waypoints. Reserved fields are not sent (they arrive as zero). A
//! frame must be exactly as long as its content: a short or over-long frame is refused,
//! and so is a message whose `validate()` fails, exactly as a local receiver would.

use crate::messages::{MessageError, Pose, SEGMENT_CAPACITY};
use crate::text::FixedText;

/// The four bytes every frame starts with.
pub const WIRE_MAGIC: [u8; 4] = *b"RGCW";
/// The format version this build writes and reads.
pub const WIRE_VERSION: u8 = 4;
/// Bytes before a message's fields.
pub const HEADER_LEN: usize = 8;

/// Which message a frame carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum WireKind {
    PlacementRequest = 1,
    PlanEvent = 2,
    TrajectorySegment = 3,
    SegmentAck = 4,
    ExecutorCommand = 5,
    CommandAck = 6,
    JointState = 7,
}

impl WireKind {
    fn from_byte(byte: u8) -> Option<Self> {
        use WireKind::*;
        [
            PlacementRequest,
            PlanEvent,
            TrajectorySegment,
            SegmentAck,
            ExecutorCommand,
            CommandAck,
            JointState,
        ]
        .into_iter()
        .find(|k| *k as u8 == byte)
    }
}

/// Why a frame was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WireError {
    #[error("frame ends after {got} bytes, {needed} needed")]
    Short { needed: usize, got: usize },
    #[error(
        "frame does not start with RGCW (got {0:02x?}); is the other end a regrasp cell bridge?"
    )]
    Magic([u8; 4]),
    #[error(
        "frame has wire format version {got}, this build speaks {WIRE_VERSION}; run the same release on both hosts"
    )]
    Version { got: u8 },
    #[error("frame carries unknown message kind {0}")]
    UnknownKind(u8),
    #[error("frame carries a {got:?}, a {expected:?} was expected")]
    OtherKind { expected: WireKind, got: WireKind },
    #[error("header bytes 6..8 are {0:02x?}, not zero")]
    Reserved([u8; 2]),
    #[error("frame has {0} bytes after its message")]
    Trailing(usize),
    #[error("text field `{field}` is {len} bytes, it holds {capacity}")]
    TextTooLong {
        field: &'static str,
        len: usize,
        capacity: usize,
    },
    #[error("text field `{field}` is not UTF-8")]
    NotUtf8 { field: &'static str },
    #[error("segment says {0} waypoints, it holds 1 … {SEGMENT_CAPACITY}")]
    WaypointCount(u32),
    #[error(transparent)]
    Invalid(#[from] MessageError),
}

/// A message that crosses hosts in this format.
pub trait WireMessage: Sized {
    const KIND: WireKind;
    /// The message's fields, in order.
    fn put(&self, out: &mut Writer<'_>);
    /// Reads the fields `put` wrote into `self` (in place: a segment is large).
    fn take(&mut self, input: &mut Reader<'_>) -> Result<(), WireError>;
    /// The receiver's check of the decoded message.
    fn check(&self) -> Result<(), MessageError>;
}

/// Appends `message` as one frame to `out` (cleared first).
pub fn encode<M: WireMessage>(message: &M, out: &mut Vec<u8>) {
    out.clear();
    out.extend_from_slice(&WIRE_MAGIC);
    out.extend_from_slice(&[WIRE_VERSION, M::KIND as u8, 0, 0]);
    message.put(&mut Writer(out));
}

/// The kind of message `frame` carries, after checking its header.
pub fn frame_kind(frame: &[u8]) -> Result<WireKind, WireError> {
    if frame.len() < HEADER_LEN {
        return Err(WireError::Short {
            needed: HEADER_LEN,
            got: frame.len(),
        });
    }
    let magic: [u8; 4] = frame[0..4].try_into().expect("four bytes");
    if magic != WIRE_MAGIC {
        return Err(WireError::Magic(magic));
    }
    if frame[4] != WIRE_VERSION {
        return Err(WireError::Version { got: frame[4] });
    }
    if frame[6..8] != [0, 0] {
        return Err(WireError::Reserved([frame[6], frame[7]]));
    }
    WireKind::from_byte(frame[5]).ok_or(WireError::UnknownKind(frame[5]))
}

/// Decodes `frame` into `message` and validates it. On error `message` holds no
/// meaning and must not be used.
pub fn decode_into<M: WireMessage>(frame: &[u8], message: &mut M) -> Result<(), WireError> {
    let kind = frame_kind(frame)?;
    if kind != M::KIND {
        return Err(WireError::OtherKind {
            expected: M::KIND,
            got: kind,
        });
    }
    let mut input = Reader {
        bytes: frame,
        at: HEADER_LEN,
    };
    message.take(&mut input)?;
    if input.at != frame.len() {
        return Err(WireError::Trailing(frame.len() - input.at));
    }
    message.check()?;
    Ok(())
}

/// Decodes a frame into a fresh message.
pub fn decode<M: WireMessage + Default>(frame: &[u8]) -> Result<M, WireError> {
    let mut message = M::default();
    decode_into(frame, &mut message)?;
    Ok(message)
}

/// Where [`WireMessage::put`] writes.
pub struct Writer<'a>(&'a mut Vec<u8>);

impl Writer<'_> {
    pub fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    pub fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    pub fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_bits().to_le_bytes());
    }
    pub fn f64s(&mut self, values: &[f64]) {
        values.iter().for_each(|&v| self.f64(v));
    }
    pub fn text<const N: usize>(&mut self, text: &FixedText<N>) {
        // A text that does not decode locally is sent empty; the sender validated it.
        let s = text.as_str().unwrap_or("");
        self.0.extend_from_slice(&(s.len() as u16).to_le_bytes());
        self.0.extend_from_slice(s.as_bytes());
    }
    pub fn pose(&mut self, pose: &Pose) {
        self.f64s(&pose.translation_m);
        self.f64s(&pose.rotation_xyzw);
    }
}

/// Where [`WireMessage::take`] reads.
pub struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    /// The next `len` bytes.
    fn slice(&mut self, len: usize) -> Result<&[u8], WireError> {
        let end = self.at + len;
        let slice = self.bytes.get(self.at..end).ok_or(WireError::Short {
            needed: end,
            got: self.bytes.len(),
        })?;
        self.at = end;
        Ok(slice)
    }
    fn bytes<const K: usize>(&mut self) -> Result<[u8; K], WireError> {
        Ok(self.slice(K)?.try_into().expect("K bytes"))
    }
    pub fn u32(&mut self) -> Result<u32, WireError> {
        self.bytes::<4>().map(u32::from_le_bytes)
    }
    pub fn u64(&mut self) -> Result<u64, WireError> {
        self.bytes::<8>().map(u64::from_le_bytes)
    }
    pub fn f64(&mut self) -> Result<f64, WireError> {
        self.bytes::<8>()
            .map(|b| f64::from_bits(u64::from_le_bytes(b)))
    }
    pub fn f64s(&mut self, into: &mut [f64]) -> Result<(), WireError> {
        for v in into {
            *v = self.f64()?;
        }
        Ok(())
    }
    pub fn text<const N: usize>(&mut self, field: &'static str) -> Result<FixedText<N>, WireError> {
        let len = u16::from_le_bytes(self.bytes::<2>()?) as usize;
        if len > N {
            return Err(WireError::TextTooLong {
                field,
                len,
                capacity: N,
            });
        }
        let text =
            std::str::from_utf8(self.slice(len)?).map_err(|_| WireError::NotUtf8 { field })?;
        Ok(FixedText::new(text).expect("length checked against the capacity"))
    }
    pub fn pose(&mut self) -> Result<Pose, WireError> {
        let mut pose = Pose::IDENTITY;
        self.f64s(&mut pose.translation_m)?;
        self.f64s(&mut pose.rotation_xyzw)?;
        Ok(pose)
    }
}

mod messages;

#[cfg(test)]
mod tests;
