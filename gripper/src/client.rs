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
        // Bytes left from an earlier exchange, or arrived since, are stale: a late answer
        // must not be taken for this one's (RTU answers carry no transaction id).
        loop {
            self.counters.malformed += self.len as u64;
            self.len = 0;
            let n = self
                .port
                .receive(&mut self.buf, Duration::ZERO)
                .map_err(ExchangeError::Io)?;
            if n == 0 {
                break;
            }
            self.len = n;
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

#[cfg(test)]
mod tests {
    use std::io::{Read, Write};

    use super::*;
    use crate::modbus::Registers;
    use crate::port::Pty;
    use crate::robotiq::STATUS_REGISTER;

    const READ: Request = Request::ReadHolding {
        start: STATUS_REGISTER,
        count: 3,
    };

    /// A client on the slave side of a pty, and the master for the test to play the
    /// gripper on.
    fn line() -> (Client, std::fs::File, Pty) {
        let pty = Pty::open().unwrap();
        let port = Port::open_serial(&pty.slave_path, 115_200).unwrap();
        let master = pty.master.try_clone().unwrap();
        (Client::new(port, Transport::Rtu, 9), master, pty)
    }

    #[test]
    fn noise_before_the_answer_is_counted_and_skipped() {
        let (mut client, mut master, _pty) = line();
        let answer = Response::ReadHolding {
            values: Registers::new(&[0x3100, 0x0000, 0x0300]).unwrap(),
        };
        let gripper = std::thread::spawn(move || {
            let mut buf = [0u8; 64];
            let n = master.read(&mut buf).unwrap();
            let request = Transport::Rtu.decode_request(&buf[..n]).unwrap();
            assert_eq!(request.message, READ);
            let good = Transport::Rtu.encode_response(9, 0, &answer);
            let foreign = Transport::Rtu.encode_response(7, 0, &answer);
            let mut bad = good.as_bytes().to_vec();
            *bad.last_mut().unwrap() ^= 0xFF;
            master.write_all(&[0xFF, 0x00, 0x13]).unwrap();
            master.write_all(&bad).unwrap();
            master.write_all(foreign.as_bytes()).unwrap();
            master.write_all(good.as_bytes()).unwrap();
        });
        let got = client.exchange(&READ, Duration::from_secs(2)).unwrap();
        gripper.join().unwrap();
        assert_eq!(got, answer);
        let c = client.counters;
        assert_eq!((c.requests, c.answers, c.timeouts), (1, 1, 0));
        assert!(c.bad_crc >= 1, "{c:?}");
        assert!(c.foreign >= 1, "{c:?}");
        assert!(c.malformed >= 3, "{c:?}");
    }

    #[test]
    fn no_answer_is_a_counted_timeout_and_a_late_one_is_not_taken_for_the_next() {
        let (mut client, mut master, _pty) = line();
        let started = Instant::now();
        let late = client.exchange(&READ, Duration::from_millis(50));
        assert!(matches!(late, Err(ExchangeError::Timeout)));
        assert!(started.elapsed() >= Duration::from_millis(50));
        assert_eq!(client.counters.timeouts, 1);
        // The first request's answer comes late, before the second request goes out.
        let mut buf = [0u8; 64];
        let _ = master.read(&mut buf).unwrap();
        let old = Response::ReadHolding {
            values: Registers::new(&[1, 1, 1]).unwrap(),
        };
        let late_answer = Transport::Rtu.encode_response(9, 0, &old);
        master.write_all(late_answer.as_bytes()).unwrap();
        std::thread::sleep(Duration::from_millis(20));
        let new = Response::ReadHolding {
            values: Registers::new(&[2, 2, 2]).unwrap(),
        };
        let gripper = std::thread::spawn(move || {
            let _ = master.read(&mut buf).unwrap();
            master
                .write_all(Transport::Rtu.encode_response(9, 0, &new).as_bytes())
                .unwrap();
        });
        let got = client.exchange(&READ, Duration::from_secs(2)).unwrap();
        gripper.join().unwrap();
        assert_eq!(got, new);
        assert_eq!(
            client.counters.malformed,
            late_answer.as_bytes().len() as u64
        );
    }
}
