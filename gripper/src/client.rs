//! A Modbus client (the driver's side) over a [`Port`]: one request, one answer, within
//! a timeout. Whatever else arrives (random bytes, frames with a bad CRC, answers from
//! another unit or to another transaction, short reads) is counted and skipped; nothing
//! allocates after construction.

use std::time::{Duration, Instant};

use crate::modbus::{FrameError, MAX_FRAME, Request, Response, Transport};
use crate::port::Port;

/// What the client skipped and missed.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counters {
    /// Requests sent.
    pub requests: u64,
    /// Answers that came and matched.
    pub answers: u64,
    /// Bytes dropped because they did not begin a frame (garbage, bad lengths).
    pub malformed: u64,
    /// RTU frames whose CRC did not match.
    pub bad_crc: u64,
    /// Well-formed frames from another unit, or for another transaction.
    pub foreign: u64,
    /// Requests with no answer within the timeout.
    pub timeouts: u64,
    /// Exception answers (the gripper refused the request).
    pub exceptions: u64,
}

/// Why an exchange gave no answer.
#[derive(Debug)]
pub enum ExchangeError {
    /// Nothing matching came within the timeout.
    Timeout,
    /// The transport failed (connection closed, device gone).
    Io(std::io::Error),
}

impl std::fmt::Display for ExchangeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ExchangeError::Timeout => write!(f, "no answer in time"),
            ExchangeError::Io(e) => write!(f, "{e}"),
        }
    }
}

pub struct Client {
    port: Port,
    transport: Transport,
    unit: u8,
    transaction: u16,
    buf: [u8; 4 * MAX_FRAME],
    len: usize,
    pub counters: Counters,
}

impl Client {
    pub fn new(port: Port, transport: Transport, unit: u8) -> Self {
        Self {
            port,
            transport,
            unit,
            transaction: 0,
            buf: [0; 4 * MAX_FRAME],
            len: 0,
            counters: Counters::default(),
        }
    }

    /// Sends `request` and waits up to `timeout` for its answer.
    pub fn exchange(
        &mut self,
        request: &Request,
        timeout: Duration,
    ) -> Result<Response, ExchangeError> {
        // Bytes left from an earlier exchange are stale: a late answer must not be taken
        // for this one's.
        if self.len > 0 {
            self.counters.malformed += self.len as u64;
            self.len = 0;
        }
        self.transaction = self.transaction.wrapping_add(1);
        let frame = self
            .transport
            .encode_request(self.unit, self.transaction, request);
        self.port
            .send(frame.as_bytes())
            .map_err(ExchangeError::Io)?;
        self.counters.requests += 1;
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(response) = self.take_frame() {
                self.counters.answers += 1;
                if matches!(response, Response::Exception { .. }) {
                    self.counters.exceptions += 1;
                }
                return Ok(response);
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                self.counters.timeouts += 1;
                return Err(ExchangeError::Timeout);
            }
            if self.len == self.buf.len() {
                // A full buffer with no frame in it is garbage.
                self.counters.malformed += self.len as u64;
                self.len = 0;
            }
            let n = self
                .port
                .receive(&mut self.buf[self.len..], left)
                .map_err(ExchangeError::Io)?;
            self.len += n;
        }
    }

    /// The matching answer at the front of the buffer, skipping what is not one.
    fn take_frame(&mut self) -> Option<Response> {
        while self.len > 0 {
            match self.transport.decode_response(&self.buf[..self.len]) {
                Ok(decoded) => {
                    self.consume(decoded.used);
                    let ours = decoded.unit == self.unit
                        && (self.transport == Transport::Rtu
                            || decoded.transaction == self.transaction);
                    if ours {
                        return Some(decoded.message);
                    }
                    self.counters.foreign += 1;
                }
                Err(FrameError::Incomplete) => return None,
                Err(FrameError::BadCrc) => {
                    self.counters.bad_crc += 1;
                    self.consume(1);
                }
                Err(_) => {
                    self.counters.malformed += 1;
                    self.consume(1);
                }
            }
        }
        None
    }

    fn consume(&mut self, n: usize) {
        let n = n.min(self.len);
        self.buf.copy_within(n..self.len, 0);
        self.len -= n;
    }
}
