//! Modbus frames for function codes 3 (read holding registers) and 16 (write multiple
//! registers), over RTU and TCP, without I/O.
//!
//! A frame is a unit id and a PDU (function code and data). RTU appends a CRC-16 (the
//! Modbus polynomial 0xA001, reflected, initial 0xFFFF, low byte first); TCP prefixes the
//! MBAP header (transaction id, protocol id 0, the length of what follows, unit id) and
//! has no CRC. Decoders take the bytes received so far and answer with a frame and how
//! many bytes it used, [`FrameError::Incomplete`] when more are needed, or an error that
//! says what is wrong; a reader of a byte stream drops one byte on an error and tries
//! again (RTU) or drops the connection's garbage (TCP).

/// Registers one request may carry here: the 2F-85 needs three, Modbus allows 123.
pub const MAX_REGISTERS: usize = 16;

/// The longest frame this codec builds or accepts (bytes): MBAP header or unit id,
/// function, address, count, byte count, the registers, CRC.
pub const MAX_FRAME: usize = 7 + 6 + 2 * MAX_REGISTERS + 2;

pub const READ_HOLDING_REGISTERS: u8 = 0x03;
pub const WRITE_MULTIPLE_REGISTERS: u8 = 0x10;

/// Up to [`MAX_REGISTERS`] register values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Registers {
    values: [u16; MAX_REGISTERS],
    len: u8,
}

impl Registers {
    /// `values`, or `None` when there are more than [`MAX_REGISTERS`].
    pub fn new(values: &[u16]) -> Option<Self> {
        if values.len() > MAX_REGISTERS {
            return None;
        }
        let mut out = Self {
            values: [0; MAX_REGISTERS],
            len: values.len() as u8,
        };
        out.values[..values.len()].copy_from_slice(values);
        Some(out)
    }

    pub fn as_slice(&self) -> &[u16] {
        &self.values[..usize::from(self.len)]
    }
}

/// What a client asks of a server.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Request {
    ReadHolding { start: u16, count: u16 },
    WriteMultiple { start: u16, values: Registers },
}

impl Request {
    pub fn function(&self) -> u8 {
        match self {
            Request::ReadHolding { .. } => READ_HOLDING_REGISTERS,
            Request::WriteMultiple { .. } => WRITE_MULTIPLE_REGISTERS,
        }
    }
}

/// What a server answers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Response {
    ReadHolding {
        values: Registers,
    },
    WriteMultiple {
        start: u16,
        count: u16,
    },
    /// The server refused the request: the function it was for and the exception code
    /// (1 illegal function, 2 illegal address, 3 illegal value, 4 device failure, …).
    Exception {
        function: u8,
        code: u8,
    },
}

/// Why bytes are not a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameError {
    /// Not enough bytes yet for the frame they begin.
    Incomplete,
    /// The RTU checksum does not match: noise on the line or a misaligned read.
    BadCrc,
    /// A function code this codec does not speak.
    UnknownFunction(u8),
    /// A TCP frame whose protocol id is not 0 (not Modbus).
    NotModbus,
    /// Lengths, counts or byte counts that contradict each other or the limits.
    Malformed,
}

impl std::fmt::Display for FrameError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FrameError::Incomplete => write!(f, "the frame is not complete yet"),
            FrameError::BadCrc => write!(f, "CRC mismatch"),
            FrameError::UnknownFunction(code) => write!(f, "unknown function code {code:#04x}"),
            FrameError::NotModbus => write!(f, "MBAP protocol id is not 0"),
            FrameError::Malformed => write!(f, "lengths or counts that do not add up"),
        }
    }
}

impl std::error::Error for FrameError {}

/// A frame's bytes in a fixed buffer.
#[derive(Clone, Copy)]
pub struct Frame {
    bytes: [u8; MAX_FRAME],
    len: usize,
}

impl Default for Frame {
    fn default() -> Self {
        Self {
            bytes: [0; MAX_FRAME],
            len: 0,
        }
    }
}

impl std::fmt::Debug for Frame {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, b) in self.as_bytes().iter().enumerate() {
            if i > 0 {
                write!(f, " ")?;
            }
            write!(f, "{b:02X}")?;
        }
        Ok(())
    }
}

impl Frame {
    pub fn as_bytes(&self) -> &[u8] {
        &self.bytes[..self.len]
    }

    fn push(&mut self, b: u8) {
        self.bytes[self.len] = b;
        self.len += 1;
    }

    fn push_u16(&mut self, v: u16) {
        self.push((v >> 8) as u8);
        self.push(v as u8);
    }
}

/// CRC-16/MODBUS of `bytes`.
pub fn crc16(bytes: &[u8]) -> u16 {
    let mut crc = 0xFFFF_u16;
    for &b in bytes {
        crc ^= u16::from(b);
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xA001
            } else {
                crc >> 1
            };
        }
    }
    crc
}

fn u16_at(bytes: &[u8], at: usize) -> u16 {
    u16::from_be_bytes([bytes[at], bytes[at + 1]])
}

/// Whether a request of `count` registers is one this codec carries.
fn count_ok(count: u16) -> bool {
    (1..=MAX_REGISTERS as u16).contains(&count)
}

fn push_request_pdu(frame: &mut Frame, request: &Request) {
    frame.push(request.function());
    match request {
        Request::ReadHolding { start, count } => {
            frame.push_u16(*start);
            frame.push_u16(*count);
        }
        Request::WriteMultiple { start, values } => {
            let values = values.as_slice();
            frame.push_u16(*start);
            frame.push_u16(values.len() as u16);
            frame.push((2 * values.len()) as u8);
            for v in values {
                frame.push_u16(*v);
            }
        }
    }
}

fn push_response_pdu(frame: &mut Frame, response: &Response) {
    match response {
        Response::ReadHolding { values } => {
            let values = values.as_slice();
            frame.push(READ_HOLDING_REGISTERS);
            frame.push((2 * values.len()) as u8);
            for v in values {
                frame.push_u16(*v);
            }
        }
        Response::WriteMultiple { start, count } => {
            frame.push(WRITE_MULTIPLE_REGISTERS);
            frame.push_u16(*start);
            frame.push_u16(*count);
        }
        Response::Exception { function, code } => {
            frame.push(function | 0x80);
            frame.push(*code);
        }
    }
}

/// The length of the request PDU `pdu` begins, from its function code and byte count.
fn request_pdu_len(pdu: &[u8]) -> Result<usize, FrameError> {
    let function = *pdu.first().ok_or(FrameError::Incomplete)?;
    match function {
        READ_HOLDING_REGISTERS => Ok(5),
        WRITE_MULTIPLE_REGISTERS => {
            let byte_count = *pdu.get(5).ok_or(FrameError::Incomplete)?;
            Ok(6 + usize::from(byte_count))
        }
        other => Err(FrameError::UnknownFunction(other)),
    }
}

/// The length of the response PDU `pdu` begins.
fn response_pdu_len(pdu: &[u8]) -> Result<usize, FrameError> {
    let function = *pdu.first().ok_or(FrameError::Incomplete)?;
    match function {
        READ_HOLDING_REGISTERS => {
            let byte_count = *pdu.get(1).ok_or(FrameError::Incomplete)?;
            Ok(2 + usize::from(byte_count))
        }
        WRITE_MULTIPLE_REGISTERS => Ok(5),
        f if f == READ_HOLDING_REGISTERS | 0x80 || f == WRITE_MULTIPLE_REGISTERS | 0x80 => Ok(2),
        other => Err(FrameError::UnknownFunction(other)),
    }
}

fn parse_request_pdu(pdu: &[u8]) -> Result<Request, FrameError> {
    match pdu[0] {
        READ_HOLDING_REGISTERS => {
            let count = u16_at(pdu, 3);
            if !count_ok(count) {
                return Err(FrameError::Malformed);
            }
            Ok(Request::ReadHolding {
                start: u16_at(pdu, 1),
                count,
            })
        }
        _ => {
            let count = u16_at(pdu, 3);
            let byte_count = usize::from(pdu[5]);
            if !count_ok(count) || byte_count != 2 * usize::from(count) {
                return Err(FrameError::Malformed);
            }
            let mut values = [0_u16; MAX_REGISTERS];
            for (k, v) in values.iter_mut().take(usize::from(count)).enumerate() {
                *v = u16_at(pdu, 6 + 2 * k);
            }
            Ok(Request::WriteMultiple {
                start: u16_at(pdu, 1),
                values: Registers {
                    values,
                    len: count as u8,
                },
            })
        }
    }
}

fn parse_response_pdu(pdu: &[u8]) -> Result<Response, FrameError> {
    match pdu[0] {
        READ_HOLDING_REGISTERS => {
            let byte_count = usize::from(pdu[1]);
            if byte_count == 0 || byte_count % 2 != 0 || byte_count / 2 > MAX_REGISTERS {
                return Err(FrameError::Malformed);
            }
            let mut values = [0_u16; MAX_REGISTERS];
            for (k, v) in values.iter_mut().take(byte_count / 2).enumerate() {
                *v = u16_at(pdu, 2 + 2 * k);
            }
            Ok(Response::ReadHolding {
                values: Registers {
                    values,
                    len: (byte_count / 2) as u8,
                },
            })
        }
        WRITE_MULTIPLE_REGISTERS => Ok(Response::WriteMultiple {
            start: u16_at(pdu, 1),
            count: u16_at(pdu, 3),
        }),
        f => Ok(Response::Exception {
            function: f & 0x7F,
            code: pdu[1],
        }),
    }
}

/// A frame of either transport: the unit it is addressed to and what it says.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Decoded<T> {
    pub unit: u8,
    /// The MBAP transaction id (TCP); 0 over RTU.
    pub transaction: u16,
    pub message: T,
    /// Bytes of the input the frame took.
    pub used: usize,
}

/// The two Modbus transports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transport {
    Rtu,
    Tcp,
}

impl Transport {
    /// `request` to `unit` as a frame (`transaction` is the MBAP id over TCP).
    pub fn encode_request(self, unit: u8, transaction: u16, request: &Request) -> Frame {
        self.encode(unit, transaction, |f| push_request_pdu(f, request))
    }

    /// `response` from `unit` as a frame.
    pub fn encode_response(self, unit: u8, transaction: u16, response: &Response) -> Frame {
        self.encode(unit, transaction, |f| push_response_pdu(f, response))
    }

    fn encode(self, unit: u8, transaction: u16, pdu: impl FnOnce(&mut Frame)) -> Frame {
        let mut frame = Frame::default();
        match self {
            Transport::Rtu => {
                frame.push(unit);
                pdu(&mut frame);
                let crc = crc16(frame.as_bytes());
                frame.push(crc as u8);
                frame.push((crc >> 8) as u8);
            }
            Transport::Tcp => {
                frame.push_u16(transaction);
                frame.push_u16(0);
                frame.push_u16(0); // length, set below
                frame.push(unit);
                pdu(&mut frame);
                let length = (frame.len - 6) as u16;
                frame.bytes[4..6].copy_from_slice(&length.to_be_bytes());
            }
        }
        frame
    }

    /// The request at the start of `bytes`.
    pub fn decode_request(self, bytes: &[u8]) -> Result<Decoded<Request>, FrameError> {
        self.decode(bytes, request_pdu_len, parse_request_pdu)
    }

    /// The response at the start of `bytes`.
    pub fn decode_response(self, bytes: &[u8]) -> Result<Decoded<Response>, FrameError> {
        self.decode(bytes, response_pdu_len, parse_response_pdu)
    }

    fn decode<T>(
        self,
        bytes: &[u8],
        pdu_len: fn(&[u8]) -> Result<usize, FrameError>,
        parse: fn(&[u8]) -> Result<T, FrameError>,
    ) -> Result<Decoded<T>, FrameError> {
        match self {
            Transport::Rtu => {
                let unit = *bytes.first().ok_or(FrameError::Incomplete)?;
                let len = pdu_len(&bytes[1..])?;
                let total = 1 + len + 2;
                if total > MAX_FRAME {
                    return Err(FrameError::Malformed);
                }
                if bytes.len() < total {
                    return Err(FrameError::Incomplete);
                }
                let crc = u16::from_le_bytes([bytes[total - 2], bytes[total - 1]]);
                if crc != crc16(&bytes[..total - 2]) {
                    return Err(FrameError::BadCrc);
                }
                Ok(Decoded {
                    unit,
                    transaction: 0,
                    message: parse(&bytes[1..1 + len])?,
                    used: total,
                })
            }
            Transport::Tcp => {
                if bytes.len() < 7 {
                    return Err(FrameError::Incomplete);
                }
                if u16_at(bytes, 2) != 0 {
                    return Err(FrameError::NotModbus);
                }
                let length = usize::from(u16_at(bytes, 4));
                if !(2..=MAX_FRAME - 6).contains(&length) {
                    return Err(FrameError::Malformed);
                }
                let total = 6 + length;
                if bytes.len() < total {
                    return Err(FrameError::Incomplete);
                }
                let pdu = &bytes[7..total];
                // The MBAP length says the frame is all here: a PDU that wants more or
                // fewer bytes contradicts it.
                match pdu_len(pdu) {
                    Ok(len) if len == pdu.len() => {}
                    Ok(_) | Err(FrameError::Incomplete) => return Err(FrameError::Malformed),
                    Err(e) => return Err(e),
                }
                Ok(Decoded {
                    unit: bytes[6],
                    transaction: u16_at(bytes, 0),
                    message: parse(pdu)?,
                    used: total,
                })
            }
        }
    }
}

#[cfg(test)]
mod tests;
