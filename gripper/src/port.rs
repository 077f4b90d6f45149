//! The byte pipes a Modbus frame travels: a TCP stream, or a serial line (an RS-485
//! adapter's tty, or a pseudo-terminal in tests), set raw 8N1 at a baud rate with termios.
//! Reads wait at most a given time (poll), so the thread that owns a port never hangs on
//! a gripper that stopped answering.

use std::io::{self, Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd, RawFd};
use std::os::unix::fs::OpenOptionsExt;
use std::path::Path;
use std::time::Duration;

/// A connected transport.
pub enum Port {
    Tcp(TcpStream),
    Serial(std::fs::File),
}

impl Port {
    /// Connects to a Modbus TCP server within `timeout`.
    pub fn connect_tcp(address: SocketAddr, timeout: Duration) -> io::Result<Port> {
        let stream = TcpStream::connect_timeout(&address, timeout)?;
        stream.set_nodelay(true)?;
        Ok(Port::Tcp(stream))
    }

    /// Opens a serial device raw, 8 data bits, no parity, one stop bit, at `baud`.
    pub fn open_serial(path: &Path, baud: u32) -> io::Result<Port> {
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .custom_flags(libc::O_NOCTTY)
            .open(path)?;
        set_raw(file.as_raw_fd(), baud)?;
        Ok(Port::Serial(file))
    }

    /// Writes all of `bytes`.
    pub fn send(&mut self, bytes: &[u8]) -> io::Result<()> {
        match self {
            Port::Tcp(s) => s.write_all(bytes),
            Port::Serial(f) => f.write_all(bytes),
        }
    }

    /// Reads what has arrived into `buf`, waiting up to `timeout` for the first byte:
    /// `Ok(0)` when nothing came in time; an error when the peer closed or failed.
    pub fn receive(&mut self, buf: &mut [u8], timeout: Duration) -> io::Result<usize> {
        if !wait_readable(self.fd(), timeout)? {
            return Ok(0);
        }
        let n = match self {
            Port::Tcp(s) => s.read(buf)?,
            Port::Serial(f) => f.read(buf)?,
        };
        if n == 0 && !buf.is_empty() {
            return Err(io::Error::new(
                io::ErrorKind::UnexpectedEof,
                "the other end closed the connection",
            ));
        }
        Ok(n)
    }

    fn fd(&self) -> RawFd {
        match self {
            Port::Tcp(s) => s.as_raw_fd(),
            Port::Serial(f) => f.as_raw_fd(),
        }
    }
}

/// Waits until `fd` has bytes (true) or `timeout` passes (false).
fn wait_readable(fd: RawFd, timeout: Duration) -> io::Result<bool> {
    let mut poll = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    let ms = timeout.as_millis().min(i32::MAX as u128) as libc::c_int;
    // SAFETY: one valid pollfd for the duration of the call.
    let n = unsafe { libc::poll(&mut poll, 1, ms) };
    match n {
        n if n < 0 => {
            let e = io::Error::last_os_error();
            if e.kind() == io::ErrorKind::Interrupted {
                Ok(false)
            } else {
                Err(e)
            }
        }
        0 => Ok(false),
        _ => Ok(true),
    }
}

/// The termios speed constant of a baud rate.
fn speed(baud: u32) -> io::Result<libc::speed_t> {
    Ok(match baud {
        9600 => libc::B9600,
        19200 => libc::B19200,
        38400 => libc::B38400,
        57600 => libc::B57600,
        115_200 => libc::B115200,
        230_400 => libc::B230400,
        460_800 => libc::B460800,
        921_600 => libc::B921600,
        _ => {
            return Err(io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("{baud} baud is not a rate this serial port supports"),
            ));
        }
    })
}

/// Sets `fd` raw (no echo, no line editing, no flow control), 8N1, at `baud`; reads
/// return what has arrived (VMIN 0, VTIME 0: the caller polls).
fn set_raw(fd: RawFd, baud: u32) -> io::Result<()> {
    let speed = speed(baud)?;
    // SAFETY: termios is plain data; tcgetattr fills it for a valid fd.
    let mut t: libc::termios = unsafe { std::mem::zeroed() };
    if unsafe { libc::tcgetattr(fd, &mut t) } != 0 {
        return Err(io::Error::last_os_error());
    }
    // SAFETY: t is a valid termios for the calls below.
    unsafe {
        libc::cfmakeraw(&mut t);
        libc::cfsetispeed(&mut t, speed);
        libc::cfsetospeed(&mut t, speed);
    }
    t.c_cflag &= !(libc::PARENB | libc::CSTOPB | libc::CSIZE | libc::CRTSCTS);
    t.c_cflag |= libc::CS8 | libc::CLOCAL | libc::CREAD;
    t.c_cc[libc::VMIN] = 0;
    t.c_cc[libc::VTIME] = 0;
    // SAFETY: a valid fd and termios.
    if unsafe { libc::tcsetattr(fd, libc::TCSANOW, &t) } != 0 {
        return Err(io::Error::last_os_error());
    }
    Ok(())
}

/// A pseudo-terminal pair: the simulator keeps the master, a driver opens the slave's
/// path as if it were an RS-485 adapter's tty.
pub struct Pty {
    pub master: std::fs::File,
    /// The slave's device path (`/dev/pts/N`).
    pub slave_path: std::path::PathBuf,
    /// The slave held open so the master does not see a hang-up between drivers.
    _slave: OwnedFd,
}

impl Pty {
    pub fn open() -> io::Result<Pty> {
        let (mut master, mut slave) = (-1, -1);
        let mut name = [0 as libc::c_char; 128];
        // SAFETY: valid out-pointers; the name buffer is large enough for a pts path.
        let r = unsafe {
            libc::openpty(
                &mut master,
                &mut slave,
                name.as_mut_ptr(),
                std::ptr::null(),
                std::ptr::null(),
            )
        };
        if r != 0 {
            return Err(io::Error::last_os_error());
        }
        // SAFETY: openpty returned two fds we now own.
        let (master, slave) =
            unsafe { (OwnedFd::from_raw_fd(master), OwnedFd::from_raw_fd(slave)) };
        set_raw(master.as_raw_fd(), 115_200)?;
        set_raw(slave.as_raw_fd(), 115_200)?;
        // SAFETY: openpty wrote a NUL-terminated path into name.
        let path = unsafe { std::ffi::CStr::from_ptr(name.as_ptr()) };
        Ok(Pty {
            master: std::fs::File::from(master),
            slave_path: path.to_string_lossy().into_owned().into(),
            _slave: slave,
        })
    }
}
