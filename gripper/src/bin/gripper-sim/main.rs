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

mod device;
mod serve;
mod signals;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, bail};
use cell_config::Cell;
use cell_gripper::modbus::Transport;
use cell_gripper::simulated::{SimulatedConfig, SimulatedGripper};
use cell_ipc::ServiceNames;
use cell_ipc::services::{self, create_node};
use clap::Parser;

use device::{Counts, ObjectSource, Sim};
use serve::{serve_rtu, serve_tcp};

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

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("gripper-sim: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: Args) -> anyhow::Result<()> {
    check(&args)?;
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
    signals::install();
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

/// The arguments' ranges.
fn check(args: &Args) -> anyhow::Result<()> {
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
    Ok(())
}
