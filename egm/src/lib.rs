//! ABB Externally Guided Motion (EGM), joint mode, as the cell speaks it.
//!
//! The robot controller (IRC5) is the UDP client: every 4 ms it sends an `EgmRobot`
//! message (measured joints in degrees, motor, EGM and RAPID states) to the sensor's port;
//! the sensor answers each with an `EgmSensor` message (joint targets in degrees, speed
//! references in degrees per second). Here:
//!
//! - [`proto`]: the message types generated from ABB's `egm.proto` (vendored in `proto/`).
//! - [`wire`]: the sensor's side of the exchange on the control thread: [`wire::RobotMessage`]
//!   decodes an `EgmRobot` datagram without allocating and refuses anything malformed;
//!   [`wire::SensorReply`] encodes the answer into a reused buffer.
//! - [`robot`]: the robot's side, simulated: [`robot::Irc5`] plays the controller (joint
//!   servo with the IRB140's limits and a lag, convergence, the RAPID communication
//!   timeout); the `egm-sim` binary runs it on a socket.
//!
//! Units cross the protocol boundary in one place: [`to_degrees`] and [`to_radians`].

pub mod robot;
pub mod wire;

/// The messages of `egm.proto` (package `abb.egm`), generated at build time.
#[allow(clippy::all, missing_docs)]
pub mod proto {
    include!(concat!(env!("OUT_DIR"), "/abb.egm.rs"));
}

/// Joints of the IRB140.
pub const JOINTS: usize = 6;

/// The port a sensor listens on by convention (the controller's UDP device setting).
pub const DEFAULT_SENSOR_PORT: u16 = 6511;

/// The IRC5's EGM cycle.
pub const CYCLE_S: f64 = 0.004;

/// Radians (the cell) to degrees (EGM).
pub fn to_degrees(rad: &[f64; JOINTS]) -> [f64; JOINTS] {
    rad.map(f64::to_degrees)
}

/// Degrees (EGM) to radians (the cell).
pub fn to_radians(deg: &[f64; JOINTS]) -> [f64; JOINTS] {
    deg.map(f64::to_radians)
}
