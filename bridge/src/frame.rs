//! What one bridge sends the other: an envelope around a `cell_ipc::wire` frame.
//!
//! | bytes | content |
//! |---|---|
//! | 0‥4 | magic `RGCB` |
//! | 4 | envelope version ([`ENVELOPE_VERSION`]) |
//! | 5 | 1 = heartbeat, 2 = message |
//! | 6‥8 | zero |
//! | 8‥16 | link generation (u64 little-endian) |
//! | 16‥24 | the sender's session id (its start time, ns since 1970) |
//! | 24‥32 | sequence: counts up from 1 with every envelope of that session |
//! | 32‥40 | message: correlation id; heartbeat: zero |
//! | 40‥ | message: one wire frame; heartbeat: nothing |
//!
//! The generation is how the two ends agree which frames belong to the link as it is now:
//! each end counts up when it declares the link lost, adopts a higher count it hears, and
//! drops frames of a lower one (see [`crate::link`]). The session and sequence let a
//! receiver refuse a frame it has had before or one of a session that is over
//! ([`crate::replay`]). A correlation id pairs a request with its reply; a state sample
//! has 0.

/// The four bytes every envelope starts with.
pub const ENVELOPE_MAGIC: [u8; 4] = *b"RGCB";
/// The envelope version this build writes and reads.
pub const ENVELOPE_VERSION: u8 = 2;
/// Bytes before the wire frame.
pub const ENVELOPE_LEN: usize = 40;

const HEARTBEAT: u8 = 1;
const MESSAGE: u8 = 2;

/// Who sent an envelope, and its place among that sender's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stamp {
    pub session: u64,
    pub sequence: u64,
}

/// A sender's stamps: one session, sequences counting up.
#[derive(Debug)]
pub struct Stamper {
    session: u64,
    sequence: u64,
}

impl Stamper {
    pub fn new(session: u64) -> Self {
        Self {
            session,
            sequence: 0,
        }
    }

    pub fn session(&self) -> u64 {
        self.session
    }

    /// The next envelope's stamp.
    pub fn stamp(&mut self) -> Stamp {
        self.sequence = self.sequence.saturating_add(1);
        Stamp {
            session: self.session,
            sequence: self.sequence,
        }
    }
}

/// A decoded envelope.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Envelope<'a> {
    Heartbeat {
        generation: u64,
        stamp: Stamp,
    },
    Message {
        generation: u64,
        stamp: Stamp,
        correlation: u64,
        frame: &'a [u8],
    },
}

impl Envelope<'_> {
    pub fn generation(&self) -> u64 {
        match self {
            Envelope::Heartbeat { generation, .. } | Envelope::Message { generation, .. } => {
                *generation
            }
        }
    }

    pub fn stamp(&self) -> Stamp {
        match self {
            Envelope::Heartbeat { stamp, .. } | Envelope::Message { stamp, .. } => *stamp,
        }
    }
}

/// Why an envelope was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EnvelopeError {
    #[error("envelope ends after {0} bytes, {ENVELOPE_LEN} needed")]
    Short(usize),
    #[error("envelope does not start with RGCB (got {0:02x?})")]
    Magic([u8; 4]),
    #[error(
        "envelope version {0}, this build speaks {ENVELOPE_VERSION}; run the same release on both hosts"
    )]
    Version(u8),
    #[error("envelope kind {0} is neither heartbeat (1) nor message (2)")]
    Kind(u8),
    #[error("envelope bytes 6..8 are {0:02x?}, not zero")]
    Reserved([u8; 2]),
    #[error("a heartbeat carries {0} bytes after its header")]
    HeartbeatBody(usize),
    #[error("a heartbeat's correlation field is {0}, not zero")]
    HeartbeatCorrelation(u64),
    #[error("sequence 0: a sender's sequences start at 1")]
    NoSequence,
}

fn header(out: &mut Vec<u8>, kind: u8, generation: u64, stamp: Stamp, correlation: u64) {
    out.clear();
    out.extend_from_slice(&ENVELOPE_MAGIC);
    out.extend_from_slice(&[ENVELOPE_VERSION, kind, 0, 0]);
    for word in [generation, stamp.session, stamp.sequence, correlation] {
        out.extend_from_slice(&word.to_le_bytes());
    }
}

/// A heartbeat at `generation`, written to `out`.
pub fn heartbeat(out: &mut Vec<u8>, generation: u64, stamp: Stamp) {
    header(out, HEARTBEAT, generation, stamp, 0);
}

/// `message` as a wire frame in an envelope, written to `out`.
pub fn message<M: cell_ipc::wire::WireMessage>(
    out: &mut Vec<u8>,
    generation: u64,
    stamp: Stamp,
    correlation: u64,
    message: &M,
    scratch: &mut Vec<u8>,
) {
    header(out, MESSAGE, generation, stamp, correlation);
    cell_ipc::wire::encode(message, scratch);
    out.extend_from_slice(scratch);
}

/// Reads an envelope; the wire frame inside is the caller's to decode.
pub fn open(bytes: &[u8]) -> Result<Envelope<'_>, EnvelopeError> {
    if bytes.len() < ENVELOPE_LEN {
        return Err(EnvelopeError::Short(bytes.len()));
    }
    let magic = [bytes[0], bytes[1], bytes[2], bytes[3]];
    if magic != ENVELOPE_MAGIC {
        return Err(EnvelopeError::Magic(magic));
    }
    if bytes[4] != ENVELOPE_VERSION {
        return Err(EnvelopeError::Version(bytes[4]));
    }
    if bytes[6..8] != [0, 0] {
        return Err(EnvelopeError::Reserved([bytes[6], bytes[7]]));
    }
    let word = |at: usize| {
        let mut w = [0u8; 8];
        w.copy_from_slice(&bytes[at..at + 8]);
        u64::from_le_bytes(w)
    };
    let generation = word(8);
    let stamp = Stamp {
        session: word(16),
        sequence: word(24),
    };
    let correlation = word(32);
    if stamp.sequence == 0 {
        return Err(EnvelopeError::NoSequence);
    }
    match bytes[5] {
        HEARTBEAT if bytes.len() != ENVELOPE_LEN => {
            Err(EnvelopeError::HeartbeatBody(bytes.len() - ENVELOPE_LEN))
        }
        HEARTBEAT if correlation != 0 => Err(EnvelopeError::HeartbeatCorrelation(correlation)),
        HEARTBEAT => Ok(Envelope::Heartbeat { generation, stamp }),
        MESSAGE => Ok(Envelope::Message {
            generation,
            stamp,
            correlation,
            frame: &bytes[ENVELOPE_LEN..],
        }),
        kind => Err(EnvelopeError::Kind(kind)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use cell_ipc::{CommandKind, ExecutorCommand};

    #[test]
    fn a_heartbeat_and_a_message_come_back_as_sent() {
        let mut out = Vec::new();
        let mut stamper = Stamper::new(0xdead_beef);
        let first = stamper.stamp();
        heartbeat(&mut out, 7, first);
        assert_eq!(
            open(&out),
            Ok(Envelope::Heartbeat {
                generation: 7,
                stamp: Stamp {
                    session: 0xdead_beef,
                    sequence: 1
                }
            })
        );
        let command = ExecutorCommand::new(42, CommandKind::Stop);
        let mut scratch = Vec::new();
        let second = stamper.stamp();
        message(&mut out, 3, second, 99, &command, &mut scratch);
        let Ok(Envelope::Message {
            generation: 3,
            stamp,
            correlation: 99,
            frame,
        }) = open(&out)
        else {
            panic!("not the message sent: {:?}", open(&out));
        };
        assert_eq!(stamp.sequence, 2);
        let mut back = ExecutorCommand::new(0, CommandKind::Reset);
        cell_ipc::wire::decode_into(frame, &mut back).expect("a valid command");
        assert_eq!(back, command);
    }

    #[test]
    fn every_damaged_header_is_refused_with_its_reason() {
        let mut good = Vec::new();
        heartbeat(&mut good, 1, Stamper::new(2).stamp());
        for len in 0..ENVELOPE_LEN {
            assert_eq!(open(&good[..len]), Err(EnvelopeError::Short(len)));
        }
        let damaged = |at: usize, value: u8| {
            let mut b = good.clone();
            b[at] = value;
            open(&b).map(|_| ())
        };
        assert!(matches!(damaged(0, b'X'), Err(EnvelopeError::Magic(_))));
        assert_eq!(damaged(4, 1), Err(EnvelopeError::Version(1)));
        assert_eq!(damaged(4, ENVELOPE_VERSION), Ok(()));
        assert_eq!(damaged(5, 9), Err(EnvelopeError::Kind(9)));
        assert_eq!(damaged(7, 1), Err(EnvelopeError::Reserved([0, 1])));
        assert_eq!(damaged(24, 0), Err(EnvelopeError::NoSequence));
        assert_eq!(damaged(32, 5), Err(EnvelopeError::HeartbeatCorrelation(5)));
        let mut long = good.clone();
        long.push(0);
        assert_eq!(open(&long), Err(EnvelopeError::HeartbeatBody(1)));
    }
}
