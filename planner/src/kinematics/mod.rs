//! Inverse kinematics of the arm.
//!
//! - [`ArmKinematics::solutions`]: every joint solution of a flange pose within the URDF's
//!   limits, including the extra turns of J4 (±200°) and J6 (±400°).
//! - [`ArmKinematics::nearest`]: the solution closest to a seed, keeping J4/J6 continuous
//!   past ±180° (what motion generation wants).
//! - [`ArmKinematics::forward`]: the analytic (OPW) forward model, for cross-checks against
//!   the URDF chain of [`cell_robot::RobotModel`].
//!
//! This is the only module that speaks `rs-opw-kinematics` (and its glam types).

mod opw;

pub use opw::{ArmKinematics, Joints, irb140_parameters};

#[cfg(test)]
mod tests;
