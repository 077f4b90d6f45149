//! A Robotiq 2F-85 over Modbus (RTU or TCP), on a thread of its own: the control thread
//! never waits on gripper I/O. It hands jaw targets over, and takes status reports back,
//! through bounded lock-free queues; the thread writes a target when it changes and
//! reads the status otherwise, `poll_hz` times a second.
//!
//! At start (and on each reset) the thread activates the gripper (rACT 0 → 1, waiting for
//! gSTA = activation complete) and calibrates the stroke: it closes the fingers fully and
//! opens them fully, and takes the positions they report as closed and open (a close that
//! stops on an object keeps the last closed end). The
//! activation itself moves the fingers through their stroke, so nothing may be between
//! them then. A target is then rPR (0 … 255, from the opening by the calibrated stroke),
//! rSP from `[gripper] jaw_speed_m_s` over the 2F-85's 20–150 mm/s, rFR from
//! `[gripper.robotiq] force`. A close asks for fully closed: the fingers stop on what is
//! between them and gOBJ says whether something was.

mod device;
mod link;
#[cfg(test)]
mod tests;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::time::Duration;

use cell_config::CellConfig;
use cell_gripper::client::Counters;
use cell_gripper::robotiq::Object;

use super::{GripperHealth, GripperTarget};

pub use link::RobotiqLink;

/// One status report of the thread.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GripperReport {
    pub health: GripperHealth,
    /// The opening the fingers report (m).
    pub width_m: f64,
    pub object: Object,
    /// gPO.
    pub position: u8,
    pub counters: Counters,
    /// Activations asked for before this report: a report from before the last reset
    /// says nothing of the gripper since.
    pub generation: u32,
}

/// Where the gripper is and how to reach it.
#[derive(Debug, Clone)]
pub enum Endpoint {
    Tcp(SocketAddr),
    Rtu { device: PathBuf, baud: u32 },
}

impl std::fmt::Display for Endpoint {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Endpoint::Tcp(a) => write!(f, "Modbus TCP {a}"),
            Endpoint::Rtu { device, baud } => {
                write!(f, "Modbus RTU on {} at {baud} baud", device.display())
            }
        }
    }
}

/// How the thread drives the gripper.
#[derive(Debug, Clone)]
pub struct RobotiqSettings {
    pub endpoint: Endpoint,
    pub unit_id: u8,
    pub timeout: Duration,
    pub poll_period: Duration,
    pub speed: u8,
    pub force: u8,
    pub activation_timeout: Duration,
    pub stroke_m: f64,
}

impl RobotiqSettings {
    /// The settings of the `index`-th arm's gripper in `cell`.
    pub fn of_cell(cell: &CellConfig, index: usize) -> anyhow::Result<Self> {
        let r = &cell.gripper.robotiq;
        let endpoint = match r.transport.as_str() {
            "rtu" => Endpoint::Rtu {
                device: PathBuf::from(&r.device),
                baud: r.baud,
            },
            _ => {
                let text = r.address_of(index).unwrap_or_default();
                Endpoint::Tcp(text.parse().map_err(|_| {
                    anyhow::anyhow!(
                        "[gripper.robotiq] address {:?} (arm {index}: {text:?}) is not host:port",
                        r.address
                    )
                })?)
            }
        };
        // The 2F-85 moves its fingers at 20 … 150 mm/s over rSP 0 … 255.
        let v = cell.gripper.jaw_speed_m_s;
        let speed = ((v - 0.020) / 0.130 * 255.0).round().clamp(0.0, 255.0) as u8;
        Ok(Self {
            endpoint,
            unit_id: r.unit_id,
            timeout: Duration::from_millis(u64::from(r.timeout_ms)),
            poll_period: Duration::from_secs_f64(1.0 / r.poll_hz),
            speed,
            force: r.force,
            activation_timeout: Duration::from_secs_f64(r.activation_timeout_s),
            stroke_m: cell.gripper.stroke_m,
        })
    }
}

/// What the control thread asks of the gripper thread.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Order {
    Target(GripperTarget),
    /// Activate again; the reports after it carry this generation.
    Reactivate(u32),
}
