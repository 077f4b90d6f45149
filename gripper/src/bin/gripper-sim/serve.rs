//! Serving the simulated gripper over Modbus TCP (one client at a time) or Modbus RTU on
//! a pseudo-terminal, until a stop signal.

use std::io::{ErrorKind, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::path::Path;
use std::sync::atomic::Ordering;
use std::time::Duration;

use anyhow::{Context, bail};
use cell_gripper::modbus::MAX_FRAME;
use cell_gripper::port::Pty;

use super::device::Sim;
use super::signals::STOP;

pub const TICK: Duration = Duration::from_millis(2);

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

pub fn serve_tcp(sim: &mut Sim, listen: SocketAddr) -> anyhow::Result<()> {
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

pub fn serve_rtu(sim: &mut Sim, link: &Path) -> anyhow::Result<()> {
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
