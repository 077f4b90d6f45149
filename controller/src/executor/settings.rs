//! How an arm's control logic is set up (path and goal tolerances, braking and ramp
//! limits, queue, timeouts), which [`super::setup`] builds from the cell file.

use crate::driver::Joints;
use crate::trajectory::Continuity;

/// When a plan's arm counts as arrived.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GoalTolerance {
    /// Every joint this close to the plan's last waypoint (rad) ...
    pub position_rad: Joints,
    /// ... and slower than this (rad/s) ...
    pub velocity_rad_s: Joints,
    /// ... within this long after the last segment's clock ended (s).
    pub time_s: f64,
}

/// Settings of the control logic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExecutorSettings {
    /// Per joint (rad).
    pub path_tolerance_rad: Joints,
    /// How closely a segment must continue the motion before it.
    pub continuity: Continuity,
    pub goal: GoalTolerance,
    /// Braking deceleration per joint (rad/s²), when no path is left to stop on.
    pub stop_deceleration_rad_s2: Joints,
    /// No joint's commanded acceleration exceeds this while the trajectory clock changes
    /// its rate (a stop, a hold, a speed change) (rad/s²).
    pub ramp_acceleration_rad_s2: Joints,
    pub stroke_m: f64,
    /// Position limits, for clamping the braking fallback.
    pub lower_rad: Joints,
    pub upper_rad: Joints,
    /// Most segments queued (accepted, not started).
    pub queue_capacity: usize,
    /// The control period the stop predictions tick at (s).
    pub tick_s: f64,
    /// How long the arm holds at an underrun for the plan's next segment (s).
    pub underrun_timeout_s: f64,
    /// A plan is complete once its part has rested this long after its last motion (s)...
    pub rest_time_s: f64,
    /// ... or once this long has passed waiting for it (s); the planner then judges the
    /// pose the part has.
    pub settle_timeout_s: f64,
}

/// Ticks of commanded path the measurement is checked against (16 ms at 250 Hz)...
pub const PATH_WINDOW_TICKS: usize = 4;
/// ... and ticks ahead of the last command, along its velocity (8 ms).
pub const PATH_LOOKAHEAD_TICKS: usize = 2;
