//! `gripper-sim`: a simulated Robotiq 2F-85 behind Modbus TCP, or Modbus RTU on a
//! pseudo-terminal (for tests without an RS-485 adapter).
//!
//! It serves the gripper's registers ([`cell_gripper::simulated`]): activation time,
//! fingers at the requested speed, stopping on an object. Beside a running cell
//! (`--root`) the object is where the executor's simulated world says closing jaws meet
//! the part (its state's `jaw_contact_width_m`); otherwise `--object-mm` sets a fixed
//! width, and `--absent` says no part is ever between the fingers. `--fault` and
//! `--silent-after-s` inject a gripper fault and a gripper that stops answering. It counts
//! what it received and prints the counts when it stops.

use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use cell_config::Cell;
use cell_gripper::modbus::{FrameError, MAX_FRAME, Transport};
use cell_gripper::port::Pty;
use cell_gripper::simulated::{SimulatedConfig, SimulatedGripper};
use cell_ipc::ServiceNames;
use cell_ipc::services::{self, create_node};
use clap::Parser;

#[derive(Parser)]
#[command(
    name = "gripper-sim",
    version,
    about = "A simulated Robotiq 2F-85 answering Modbus TCP, or Modbus RTU on a pseudo-terminal"
)]
struct Args {
    /// Cell file ([gripper.robotiq]: transport, address, device, unit id); the embedded
    /// default when omitted.
    #[arg(long)]
    config: Option<PathBuf>,
    /// The arm whose gripper this plays; the cell's first when omitted.
    #[arg(long)]
    arm: Option<String>,
    /// "tcp" or "rtu" (default: [gripper.robotiq] transport).
    #[arg(long)]
    transport: Option<String>,
    /// TCP: where to listen (default: the arm's [gripper.robotiq] address).
    #[arg(long)]
    listen: Option<SocketAddr>,
    /// RTU: the path to link to the pseudo-terminal a driver opens as its serial device
    /// (default: [gripper.robotiq] device). An existing file there that is not a link is
    /// never replaced.
    #[arg(long)]
    pty_link: Option<PathBuf>,
    /// Modbus unit id to answer to (default: [gripper.robotiq] unit_id).
    #[arg(long)]
    unit_id: Option<u8>,
    /// The cell's service root: the object between the fingers comes from the arm's
    /// executor (its simulated world).
    #[arg(long)]
    root: Option<String>,
    /// Without --root: an object this wide (mm) is always between the fingers.
    #[arg(long)]
    object_mm: Option<f64>,
    /// No part is ever between the fingers: a close runs to fully closed.
    #[arg(long)]
    absent: bool,
    /// Raise this gFLT code (e.g. 0x0E, overcurrent) ...
    #[arg(long, value_parser = parse_code)]
    fault: Option<u8>,
    /// ... this long after start (s); without it, when the process gets SIGUSR1.
    #[arg(long)]
    fault_after_s: Option<f64>,
    /// Stop answering this long after start (s): a gripper whose line went dead.
    #[arg(long)]
    silent_after_s: Option<f64>,
    /// Before every Nth answer, send noise the driver must skip: in turn random bytes,
    /// the answer corrupted (a bad CRC over RTU, a foreign protocol id over TCP), the
    /// answer from another unit id, and the answer cut short.
    #[arg(long)]
    noise_every: Option<u64>,
    /// From the activation request to activation complete (s).
    #[arg(long, default_value_t = 1.5)]
    activation_s: f64,
}

fn parse_code(text: &str) -> Result<u8, String> {
    let parsed = match text.strip_prefix("0x").or_else(|| text.strip_prefix("0X")) {
        Some(hex) => u8::from_str_radix(hex, 16),
        None => text.parse(),
    };
    match parsed {
        Ok(code) if (1..=15).contains(&code) => Ok(code),
        _ => Err(format!(
            "{text:?} is not a gFLT code: give 1 … 15 (e.g. 0x0E for overcurrent)"
        )),
    }
}

static STOP: AtomicBool = AtomicBool::new(false);
static FAULT_SIGNALLED: AtomicBool = AtomicBool::new(false);

extern "C" fn request_stop(_: libc::c_int) {
    STOP.store(true, Ordering::Relaxed);
}

extern "C" fn request_fault(_: libc::c_int) {
    FAULT_SIGNALLED.store(true, Ordering::Relaxed);
}

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("gripper-sim: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// What gripper-sim counts.
#[derive(Default)]
struct Counts {
    reads: u64,
    writes: u64,
    malformed_bytes: u64,
    bad_crc: u64,
    foreign: u64,
    exceptions: u64,
    unanswered: u64,
    connections: u64,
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
struct Sim {
    gripper: SimulatedGripper,
    config: SimulatedConfig,
    unit: u8,
    transport: Transport,
    started: Instant,
    stepped: Instant,
    /// The fault to raise, and when (s after start; none: on SIGUSR1).
    fault: Option<(u8, Option<f64>)>,
    silent_after_s: Option<f64>,
    said_silent: bool,
    object: ObjectSource,
    counts: Counts,
    stroke_m: f64,
    noise_every: Option<u64>,
    /// A state of the arm's executor came.
    heard_cell: bool,
    answers: u64,
    /// xorshift state of the noise.
    seed: u64,
}

enum ObjectSource {
    Absent,
    Fixed(f64),
    /// The executor's state, and the contact width it last said.
    Cell(Box<services::StateSubscriber>, Option<f64>),
}

impl Sim {
    /// The fingers' position (counts) where an opening of `width_m` is, rounded towards
    /// closed so the fingers reach what they stop on.
    fn position_of(&self, width_m: f64) -> u8 {
        let c = &self.config;
        let span = f64::from(c.closed_position) - f64::from(c.open_position);
        let closed_by = 1.0 - (width_m / self.stroke_m).clamp(0.0, 1.0);
        (f64::from(c.open_position) + closed_by * span)
            .ceil()
            .clamp(0.0, 255.0) as u8
    }

    /// Lets the time since the last step pass; takes the object and faults as they are now.
    fn step(&mut self) {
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

    fn random(&mut self) -> u64 {
        self.seed ^= self.seed << 13;
        self.seed ^= self.seed >> 7;
        self.seed ^= self.seed << 17;
        self.seed
    }

    /// Something that is not the answer, sent before it (see `--noise-every`).
    fn noise(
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

    fn silent(&mut self) -> bool {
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
    fn serve(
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

/// Waits up to `timeout` for `fd` to be readable.
fn readable(fd: std::os::fd::RawFd, timeout: Duration) -> bool {
    let mut poll = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    // SAFETY: one valid pollfd for the duration of the call.
    let n = unsafe { libc::poll(&mut poll, 1, timeout.as_millis() as libc::c_int) };
    n > 0
}

const TICK: Duration = Duration::from_millis(2);

fn run(args: Args) -> anyhow::Result<()> {
    if !(args.activation_s >= 0.0 && args.activation_s <= 60.0) {
        bail!(
            "--activation-s {} is out of range: give 0 … 60",
            args.activation_s
        );
    }
    if let Some(w) = args.object_mm
        && !(w.is_finite() && w >= 0.0)
    {
        bail!("--object-mm {w} is not a width: give a number of millimetres ≥ 0");
    }
    if !(args.fault_after_s.is_none_or(|s| s >= 0.0)
        && args.silent_after_s.is_none_or(|s| s >= 0.0))
    {
        bail!("--fault-after-s and --silent-after-s must be ≥ 0");
    }
    let cell = Cell::load(args.config.as_deref())?;
    let config = &cell.config;
    let index = cell
        .arm_index(args.arm.as_deref())
        .map_err(anyhow::Error::msg)?;
    let arm = config
        .arms
        .get(index)
        .map(|a| a.name.clone())
        .unwrap_or_else(|| "arm1".into());
    let r = &config.gripper.robotiq;
    let transport = match args.transport.as_deref().unwrap_or(&r.transport) {
        "tcp" => Transport::Tcp,
        "rtu" => Transport::Rtu,
        other => bail!("--transport {other:?}: give \"tcp\" or \"rtu\""),
    };
    let node = create_node(&format!("gripper-sim-{arm}-{}", std::process::id()))?;
    let object = match (&args.root, args.object_mm) {
        _ if args.absent => ObjectSource::Absent,
        (Some(root), _) => ObjectSource::Cell(
            Box::new(services::state_subscriber(
                &node,
                &ServiceNames::new(root),
                &arm,
            )?),
            None,
        ),
        (None, Some(mm)) => ObjectSource::Fixed(mm * 1e-3),
        (None, None) => ObjectSource::Absent,
    };
    let sim_config = SimulatedConfig {
        activation_s: args.activation_s,
        ..SimulatedConfig::default()
    };
    let now = Instant::now();
    let mut sim = Sim {
        gripper: SimulatedGripper::new(sim_config),
        config: sim_config,
        unit: args.unit_id.unwrap_or(r.unit_id),
        transport,
        started: now,
        stepped: now,
        fault: args.fault.map(|c| (c, args.fault_after_s)),
        silent_after_s: args.silent_after_s,
        said_silent: false,
        object,
        counts: Counts::default(),
        stroke_m: config.gripper.stroke_m,
        noise_every: args.noise_every.filter(|n| *n > 0),
        heard_cell: false,
        answers: 0,
        seed: 0x9E37_79B9_7F4A_7C15,
    };
    // SAFETY: installing a handler that only stores to an atomic.
    unsafe {
        libc::signal(
            libc::SIGTERM,
            request_stop as *const () as libc::sighandler_t,
        );
        libc::signal(
            libc::SIGINT,
            request_stop as *const () as libc::sighandler_t,
        );
        libc::signal(
            libc::SIGUSR1,
            request_fault as *const () as libc::sighandler_t,
        );
    }
    let result = match transport {
        Transport::Tcp => {
            let listen = match args.listen {
                Some(a) => a,
                None => r
                    .address_of(index)
                    .and_then(|a| a.parse().ok())
                    .context("[gripper.robotiq] address is not host:port")?,
            };
            serve_tcp(&mut sim, listen)
        }
        Transport::Rtu => {
            let link = args
                .pty_link
                .clone()
                .unwrap_or_else(|| PathBuf::from(&r.device));
            serve_rtu(&mut sim, &link)
        }
    };
    eprintln!("gripper-sim: stopped: {}", sim.counts);
    result
}

fn serve_tcp(sim: &mut Sim, listen: SocketAddr) -> anyhow::Result<()> {
    let listener = TcpListener::bind(listen).with_context(|| {
        format!(
            "cannot listen on {listen} (another gripper-sim there? set [gripper.robotiq] address)"
        )
    })?;
    listener.set_nonblocking(true)?;
    eprintln!(
        "gripper-sim: a 2F-85 (unit {}) on Modbus TCP {listen}",
        sim.unit
    );
    let mut client: Option<TcpStream> = None;
    let mut buf = [0u8; 8 * MAX_FRAME];
    let mut len = 0;
    while !STOP.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((stream, _)) => {
                // A new connection replaces the old: a driver that reconnected.
                stream.set_nodelay(true)?;
                client = Some(stream);
                len = 0;
                sim.counts.connections += 1;
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => {}
            Err(e) => return Err(e.into()),
        }
        let Some(stream) = client.as_mut() else {
            sim.step();
            std::thread::sleep(TICK);
            continue;
        };
        use std::os::fd::AsRawFd;
        if !readable(stream.as_raw_fd(), TICK) {
            sim.step();
            continue;
        }
        match stream.read(&mut buf[len..]) {
            Ok(0) => client = None,
            Ok(n) => {
                len += n;
                let mut send = |bytes: &[u8]| stream.write_all(bytes);
                if sim.serve(&mut buf, &mut len, &mut send).is_err() {
                    client = None;
                }
            }
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(_) => client = None,
        }
    }
    Ok(())
}

fn serve_rtu(sim: &mut Sim, link: &Path) -> anyhow::Result<()> {
    match std::fs::symlink_metadata(link) {
        Ok(meta) if meta.file_type().is_symlink() => std::fs::remove_file(link)
            .with_context(|| format!("cannot replace the old link {}", link.display()))?,
        Ok(_) => bail!(
            "{} exists and is not a link gripper-sim made: refusing to replace it (a real serial device?); give --pty-link another path",
            link.display()
        ),
        Err(_) => {}
    }
    let mut pty = Pty::open().context("cannot open a pseudo-terminal")?;
    std::os::unix::fs::symlink(&pty.slave_path, link).with_context(|| {
        format!(
            "cannot link {} to {}",
            link.display(),
            pty.slave_path.display()
        )
    })?;
    eprintln!(
        "gripper-sim: a 2F-85 (unit {}) on Modbus RTU at {} ({})",
        sim.unit,
        link.display(),
        pty.slave_path.display()
    );
    let mut buf = [0u8; 8 * MAX_FRAME];
    let mut len = 0;
    let result = (|| -> anyhow::Result<()> {
        use std::os::fd::AsRawFd;
        while !STOP.load(Ordering::Relaxed) {
            if !readable(pty.master.as_raw_fd(), TICK) {
                sim.step();
                continue;
            }
            match pty.master.read(&mut buf[len..]) {
                Ok(n) => {
                    len += n;
                    let master = &mut pty.master;
                    let mut send = |bytes: &[u8]| master.write_all(bytes);
                    sim.serve(&mut buf, &mut len, &mut send)?;
                }
                // EIO: no driver has the slave open; wait for one.
                Err(e) if e.raw_os_error() == Some(libc::EIO) => std::thread::sleep(TICK),
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => return Err(e.into()),
            }
        }
        Ok(())
    })();
    let _ = std::fs::remove_file(link);
    result
}
