//! What one bridge sends the other: an envelope around a `cell_ipc::wire` frame.
//!
//! | bytes | content |
//! |---|---|
//! | 0‥4 | magic `RGCB` |
//! | 4 | envelope version ([`ENVELOPE_VERSION`]) |
//! | 5 | 1 = heartbeat, 2 = message |
//! | 6‥8 | zero |
//! | 8‥16 | link generation (u64 little-endian) |
//! | 16‥24 | heartbeat: the sender's session id; message: correlation id |
//! | 24‥ | message: one wire frame; heartbeat: nothing |
//!
//! The generation is how the two ends agree which frames belong to the link as it is now:
//! each end counts up when it declares the link lost, adopts a higher count it hears, and
//! drops frames of a lower one (see [`crate::link`]). A correlation id pairs a request
//! with its reply; a state sample has 0.

/// The four bytes every envelope starts with.
pub const ENVELOPE_MAGIC: [u8; 4] = *b"RGCB";
/// The envelope version this build writes and reads.
pub const ENVELOPE_VERSION: u8 = 1;
/// Bytes before the wire frame.
pub const ENVELOPE_LEN: usize = 24;

const HEARTBEAT: u8 = 1;
const MESSAGE: u8 = 2;

/// A decoded envelope.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Envelope<'a> {
    Heartbeat {
        generation: u64,
        session: u64,
    },
    Message {
        generation: u64,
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
}

fn header(out: &mut Vec<u8>, kind: u8, generation: u64, id: u64) {
    out.clear();
    out.extend_from_slice(&ENVELOPE_MAGIC);
    out.extend_from_slice(&[ENVELOPE_VERSION, kind, 0, 0]);
    out.extend_from_slice(&generation.to_le_bytes());
    out.extend_from_slice(&id.to_le_bytes());
}

/// A heartbeat of `session` at `generation`, written to `out`.
pub fn heartbeat(out: &mut Vec<u8>, generation: u64, session: u64) {
    header(out, HEARTBEAT, generation, session);
}

/// `message` as a wire frame in an envelope, written to `out`.
pub fn message<M: cell_ipc::wire::WireMessage>(
    out: &mut Vec<u8>,
    generation: u64,
    correlation: u64,
    message: &M,
    scratch: &mut Vec<u8>,
) {
    header(out, MESSAGE, generation, correlation);
    cell_ipc::wire::encode(message, scratch);
    out.extend_from_slice(scratch);
}

/// Reads an envelope; the wire frame inside is the caller's to decode.
pub fn open(bytes: &[u8]) -> Result<Envelope<'_>, EnvelopeError> {
    if bytes.len() < ENVELOPE_LEN {
        return Err(EnvelopeError::Short(bytes.len()));
    }
    let magic: [u8; 4] = bytes[0..4].try_into().expect("four bytes");
    if magic != ENVELOPE_MAGIC {
        return Err(EnvelopeError::Magic(magic));
    }
    if bytes[4] != ENVELOPE_VERSION {
        return Err(EnvelopeError::Version(bytes[4]));
    }
    if bytes[6..8] != [0, 0] {
        return Err(EnvelopeError::Reserved([bytes[6], bytes[7]]));
    }
    let word = |at: usize| u64::from_le_bytes(bytes[at..at + 8].try_into().expect("eight bytes"));
    let (generation, id) = (word(8), word(16));
    match bytes[5] {
        HEARTBEAT if bytes.len() == ENVELOPE_LEN => Ok(Envelope::Heartbeat {
            generation,
            session: id,
        }),
        HEARTBEAT => Err(EnvelopeError::HeartbeatBody(bytes.len() - ENVELOPE_LEN)),
        MESSAGE => Ok(Envelope::Message {
            generation,
            correlation: id,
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
        heartbeat(&mut out, 7, 0xdead_beef);
        assert_eq!(
            open(&out),
            Ok(Envelope::Heartbeat {
                generation: 7,
                session: 0xdead_beef
            })
        );
        let command = ExecutorCommand::new(42, CommandKind::Stop);
        let mut scratch = Vec::new();
        message(&mut out, 3, 99, &command, &mut scratch);
        let Ok(Envelope::Message {
            generation: 3,
            correlation: 99,
            frame,
        }) = open(&out)
        else {
            panic!("not the message sent: {:?}", open(&out));
        };
        let mut back = ExecutorCommand::new(0, CommandKind::Reset);
        cell_ipc::wire::decode_into(frame, &mut back).expect("a valid command");
        assert_eq!(back, command);
    }

    #[test]
    fn every_damaged_header_is_refused_with_its_reason() {
        let mut good = Vec::new();
        heartbeat(&mut good, 1, 2);
        for len in 0..ENVELOPE_LEN {
            assert_eq!(open(&good[..len]), Err(EnvelopeError::Short(len)));
        }
        let damaged = |at: usize, value: u8| {
            let mut b = good.clone();
            b[at] = value;
            open(&b).map(|_| ())
        };
        assert!(matches!(damaged(0, b'X'), Err(EnvelopeError::Magic(_))));
        assert_eq!(damaged(4, 2), Err(EnvelopeError::Version(2)));
        assert_eq!(damaged(4, ENVELOPE_VERSION), Ok(()));
        assert_eq!(damaged(5, 9), Err(EnvelopeError::Kind(9)));
        assert_eq!(damaged(7, 1), Err(EnvelopeError::Reserved([0, 1])));
        let mut long = good.clone();
        long.push(0);
        assert_eq!(open(&long), Err(EnvelopeError::HeartbeatBody(1)));
    }
}
