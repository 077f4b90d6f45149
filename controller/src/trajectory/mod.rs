//! Trajectory segments on the executor side.
//!
//! - [`check_segment`]: everything a segment carries, against the arm's limits, including
//!   the motion between its knots (IPC thread, before the segment is queued).
//! - [`check_continuation`]: sequence and continuity with the live state (control logic,
//!   allocation-free).
//! - [`sample`]: cubic Hermite interpolation between waypoints (positions and
//!   velocities), as ROS 2's joint_trajectory_controller does.

mod interpolate;
mod validate;

pub use interpolate::sample;
pub use validate::{
    Continuity, KNOWN_SEGMENT_FLAGS, MotionLimits, Problem, Rejection, SegmentStart, WaypointField,
    check_continuation, check_segment,
};
