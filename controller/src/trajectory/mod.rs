//! Trajectory segments on the executor side.
//!
//! - [`validate_segment`]: everything a segment must satisfy before the executor accepts
//!   it; a rejection names the waypoint, joint and limit.
//! - [`sample`]: cubic Hermite interpolation between waypoints (positions and
//!   velocities), as ROS 2's joint_trajectory_controller does.

mod interpolate;
mod validate;

pub use interpolate::sample;
pub use validate::{JointLimits, Rejection, SegmentStart, validate_segment};
