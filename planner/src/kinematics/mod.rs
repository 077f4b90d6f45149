//! Inverse kinematics of the arm.
//!
//! - [`ArmKinematics::solutions`]: every joint solution of a flange pose within the URDF's
//!   limits, including the extra turns of J4 (±200°) and J6 (±400°).
//! - [`ArmKinematics::nearest`]: the solution closest to a seed, keeping J4/J6 continuous
//!   past ±180° (what motion generation wants).
//! - [`ArmKinematics::forward`]: the analytic (OPW) forward model, for cross-checks against
//!   the URDF chain of [`cell_robot::RobotModel`].
//!
//! Away from singular poses `nearest` takes the closed-form solutions from [`regular`],
//! which computes them as the crate does, to the bit, without the crate's singular-pose
//! machinery and its forward-kinematics checks; near them it asks the crate.
//!
//! This is the only module that speaks `rs-opw-kinematics` (and its glam types).

mod opw;
mod regular;

pub use opw::{ArmKinematics, irb140_parameters};

/// Joint values, radians, J1 first.
pub type Joints = [f64; cell_robot::JOINT_COUNT];

#[cfg(test)]
mod tests;
