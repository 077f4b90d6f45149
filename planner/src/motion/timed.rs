//! What timing produces and works within: a timed waypoint, the limits it is timed for,
//! and the wire's knot of one (for the cubic the executor follows). A leaf of `motion`.

use cell_ipc::{GripperCommand, Waypoint};

use crate::kinematics::Joints;

/// A knot of a timed trajectory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimedWaypoint {
    pub time_s: f64,
    pub positions: Joints,
    pub velocities: Joints,
    pub gripper: GripperCommand,
    pub gripper_width_m: f64,
}

/// How the executor will run the waypoints: its shortest waypoint interval and its limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TimingLimits {
    pub speed_rad_s: Joints,
    pub accel_rad_s2: Joints,
    pub jerk_rad_s3: Joints,
    /// No two waypoints closer in time than this (s).
    pub min_interval_s: f64,
}

/// The wire's knot of a timed waypoint (for the cubic the executor follows).
pub fn knot(w: &TimedWaypoint) -> Waypoint {
    Waypoint {
        time_from_start_s: w.time_s,
        positions_rad: w.positions,
        velocities_rad_s: w.velocities,
        ..Waypoint::default()
    }
}
