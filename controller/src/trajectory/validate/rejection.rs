//! A refused segment as a value: the wire's reason code, where in the segment, and what
//! was wrong with the numbers found; its text is made only where it is shown.

use cell_ipc::{ExecutorMode, RejectReason, SEGMENT_CAPACITY};

/// Which number of a waypoint was not finite.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum WaypointField {
    Time,
    Position,
    Velocity,
    GripperWidth,
}

/// What was wrong, with the values involved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Problem {
    WaypointCount {
        count: u32,
    },
    SegmentIndex {
        index: u32,
        count: u32,
    },
    UnknownFlags {
        flags: u32,
        /// The bits of `flags` the executor does not know.
        unknown: u32,
    },
    PartPoseInvalid,
    /// The flagged part's name is not text, or is empty, or its scale is not in 0.1 … 10.
    PartObjectInvalid {
        scale: f64,
    },
    PartOutOfReach {
        distance_m: f64,
        reach_m: f64,
    },
    NotFinite {
        field: WaypointField,
    },
    FirstTimeNotZero {
        time_s: f64,
    },
    TimeNotIncreasing {
        time_s: f64,
        previous_s: f64,
    },
    IntervalTooShort {
        interval_s: f64,
        min_s: f64,
    },
    TooLong {
        duration_s: f64,
        max_s: f64,
    },
    UnknownGripperCode {
        code: u32,
    },
    GripperWidth {
        width_m: f64,
        stroke_m: f64,
    },
    /// At a waypoint (`at_s` = its time) or at the extremum of the motion after it.
    PositionLimit {
        value_rad: f64,
        lower_rad: f64,
        upper_rad: f64,
        at_s: f64,
    },
    SpeedLimit {
        value_rad_s: f64,
        limit_rad_s: f64,
        at_s: f64,
    },
    AccelerationLimit {
        value_rad_s2: f64,
        limit_rad_s2: f64,
        at_s: f64,
    },
    /// Over the interval from `at_s` (a cubic's jerk is constant on it).
    JerkLimit {
        value_rad_s3: f64,
        limit_rad_s3: f64,
        at_s: f64,
    },
    NotReady {
        mode: ExecutorMode,
    },
    QueueFull {
        queued: u32,
    },
    OutOfSequence {
        plan: u64,
        expected: u32,
        got: u32,
    },
    NewPlanNotAtZero {
        got: u32,
    },
    PlanOpen {
        plan: u64,
        expected: u32,
    },
    PositionGap {
        start_rad: f64,
        arm_rad: f64,
        tolerance_rad: f64,
    },
    EndsMoving {
        velocity_rad_s: f64,
        tolerance_rad_s: f64,
    },
    VelocityGap {
        start_rad_s: f64,
        arm_rad_s: f64,
        tolerance_rad_s: f64,
    },
    /// The replacement fields do not fit the flag (index, plan, time).
    ReplacementFields {
        flagged: bool,
        index: u32,
        replaces: u64,
        at_s: f64,
    },
    /// The plan to replace is not the one running (`running` = 0: none).
    ReplaceNotRunning {
        replaces: u64,
        running: u64,
    },
    /// The time to replace from has passed (or comes within the next tick).
    ReplaceTooLate {
        at_s: f64,
        now_s: f64,
    },
    /// The running plan's motion at that time has not been streamed yet, or it ends
    /// before it.
    ReplaceBeyondMotion {
        at_s: f64,
        known_s: f64,
        plan_complete: bool,
    },
    /// Another replacement of the running plan is already pending.
    ReplacePending {
        plan: u64,
    },
}

/// Why a segment is refused.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rejection {
    pub reason: RejectReason,
    pub waypoint: Option<usize>,
    pub joint: Option<usize>,
    pub problem: Problem,
}

impl Rejection {
    pub(super) fn new(reason: RejectReason, problem: Problem) -> Self {
        Self {
            reason,
            waypoint: None,
            joint: None,
            problem,
        }
    }

    pub(super) fn at(mut self, waypoint: usize, joint: Option<usize>) -> Self {
        self.waypoint = Some(waypoint);
        self.joint = joint;
        self
    }
}

impl std::fmt::Display for Rejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if let Some(k) = self.waypoint {
            write!(f, "waypoint {k}: ")?;
        }
        let j = self.joint.map_or(0, |j| j + 1);
        match self.problem {
            p @ (Problem::WaypointCount { .. }
            | Problem::SegmentIndex { .. }
            | Problem::UnknownFlags { .. }
            | Problem::PartPoseInvalid
            | Problem::PartObjectInvalid { .. }
            | Problem::PartOutOfReach { .. }) => segment_text(p, f),
            p @ (Problem::NotFinite { .. }
            | Problem::FirstTimeNotZero { .. }
            | Problem::TimeNotIncreasing { .. }
            | Problem::IntervalTooShort { .. }
            | Problem::TooLong { .. }
            | Problem::UnknownGripperCode { .. }
            | Problem::GripperWidth { .. }) => waypoint_text(p, f),
            p @ (Problem::PositionLimit { .. }
            | Problem::SpeedLimit { .. }
            | Problem::AccelerationLimit { .. }
            | Problem::JerkLimit { .. }
            | Problem::EndsMoving { .. }
            | Problem::PositionGap { .. }
            | Problem::VelocityGap { .. }) => joint_text(p, j, f),
            p @ (Problem::NotReady { .. }
            | Problem::QueueFull { .. }
            | Problem::OutOfSequence { .. }
            | Problem::NewPlanNotAtZero { .. }
            | Problem::PlanOpen { .. }) => sequence_text(p, f),
            p @ (Problem::ReplacementFields { .. }
            | Problem::ReplaceNotRunning { .. }
            | Problem::ReplaceTooLate { .. }
            | Problem::ReplaceBeyondMotion { .. }
            | Problem::ReplacePending { .. }) => replacement_text(p, f),
        }
    }
}

/// The segment's own fields and the part it places.
fn segment_text(p: Problem, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
    match p {
        Problem::WaypointCount { count } => {
            write!(
                f,
                "waypoint_count {count} is outside 1 … {SEGMENT_CAPACITY}"
            )
        }
        Problem::SegmentIndex { index, count } => {
            write!(
                f,
                "segment_index {index} is not below segment_count {count}"
            )
        }
        Problem::UnknownFlags { flags, unknown } => {
            write!(f, "flags {flags:#x} carry unknown bits {unknown:#x}")
        }
        Problem::PartPoseInvalid => {
            write!(f, "part_pose is not a finite pose with a unit quaternion")
        }
        Problem::PartObjectInvalid { scale } => write!(
            f,
            "the placed part needs an object name (UTF-8, not empty) and an object_scale in 0.1 … 10 (got {scale})"
        ),
        Problem::PartOutOfReach {
            distance_m,
            reach_m,
        } => write!(
            f,
            "part_pose is {distance_m:.3e} m from the robot base, beyond the cell's {reach_m:.2} m"
        ),
        // (The caller hands over only the problems above.)
        other => write!(f, "{other:?}"),
    }
}

/// A waypoint's values, times and gripper command.
fn waypoint_text(p: Problem, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
    match p {
        Problem::NotFinite { field } => {
            let name = match field {
                WaypointField::Time => "time_from_start_s",
                WaypointField::Position => "positions_rad",
                WaypointField::Velocity => "velocities_rad_s",
                WaypointField::GripperWidth => "gripper_width_m",
            };
            write!(f, "{name} is not finite")
        }
        Problem::FirstTimeNotZero { time_s } => {
            write!(f, "the first waypoint must be at 0 s, not {time_s} s")
        }
        Problem::TimeNotIncreasing { time_s, previous_s } => {
            write!(f, "{time_s} s does not follow {previous_s} s")
        }
        Problem::IntervalTooShort { interval_s, min_s } => write!(
            f,
            "{interval_s:.3e} s after the previous waypoint, under the {min_s} s minimum"
        ),
        Problem::TooLong { duration_s, max_s } => write!(
            f,
            "the segment lasts {duration_s:.3e} s, over the {max_s} s maximum; split it"
        ),
        Problem::UnknownGripperCode { code } => write!(f, "unknown gripper code {code}"),
        Problem::GripperWidth { width_m, stroke_m } => write!(
            f,
            "gripper width {width_m} m is outside 0 … {stroke_m} m (the stroke)"
        ),
        // (The caller hands over only the problems above.)
        other => write!(f, "{other:?}"),
    }
}

/// A joint past its limits, or not continuing the arm's motion (joint `j`, 1 … 6).
fn joint_text(p: Problem, j: usize, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
    match p {
        Problem::PositionLimit {
            value_rad,
            lower_rad,
            upper_rad,
            at_s,
        } => write!(
            f,
            "J{j} reaches {value_rad:.4} rad at {at_s:.4} s, outside [{lower_rad:.4}, {upper_rad:.4}]"
        ),
        Problem::SpeedLimit {
            value_rad_s,
            limit_rad_s,
            at_s,
        } => write!(
            f,
            "J{j} moves at {value_rad_s:.4} rad/s at {at_s:.4} s, over its {limit_rad_s:.4} rad/s"
        ),
        Problem::AccelerationLimit {
            value_rad_s2,
            limit_rad_s2,
            at_s,
        } => write!(
            f,
            "J{j} accelerates at {value_rad_s2:.4} rad/s² at {at_s:.4} s, over its {limit_rad_s2:.4} rad/s²"
        ),
        Problem::JerkLimit {
            value_rad_s3,
            limit_rad_s3,
            at_s,
        } => write!(
            f,
            "J{j}'s acceleration changes at {value_rad_s3:.1} rad/s³ from {at_s:.4} s to the next waypoint, over its {limit_rad_s3:.1} rad/s³ (robot.jerk_limits_rad_s3)"
        ),
        Problem::EndsMoving {
            velocity_rad_s,
            tolerance_rad_s,
        } => write!(
            f,
            "the plan's last segment ends with J{j} at {velocity_rad_s:.4} rad/s; it must end at rest (within {tolerance_rad_s} rad/s)"
        ),
        Problem::PositionGap {
            start_rad,
            arm_rad,
            tolerance_rad,
        } => write!(
            f,
            "J{j} starts at {start_rad:.4} rad but the arm will be at {arm_rad:.4} rad (tolerance {tolerance_rad} rad)"
        ),
        Problem::VelocityGap {
            start_rad_s,
            arm_rad_s,
            tolerance_rad_s,
        } => write!(
            f,
            "J{j} starts at {start_rad_s:.4} rad/s but the arm will move at {arm_rad_s:.4} rad/s (tolerance {tolerance_rad_s} rad/s)"
        ),
        // (The caller hands over only the problems above.)
        other => write!(f, "{other:?}"),
    }
}

/// Where the segment stands in the executor's queue and its plan.
fn sequence_text(p: Problem, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
    match p {
        Problem::NotReady { mode } => write!(
            f,
            "executor is {}: it takes no motion while stopping, after a stop (send resume or reset) or in a fault (send reset)",
            mode.name()
        ),
        Problem::QueueFull { queued } => write!(
            f,
            "{queued} segments are queued already; wait for one to start"
        ),
        Problem::OutOfSequence {
            plan,
            expected,
            got,
        } => write!(f, "plan {plan}: expected segment {expected}, got {got}"),
        Problem::NewPlanNotAtZero { got } => {
            write!(f, "a new plan must start at segment 0, got {got}")
        }
        Problem::PlanOpen { plan, expected } => write!(
            f,
            "plan {plan} is open and expects its segment {expected}; finish it, or stop or reset the executor"
        ),
        // (The caller hands over only the problems above.)
        other => write!(f, "{other:?}"),
    }
}

/// A replacement of the running plan.
fn replacement_text(p: Problem, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
    match p {
        Problem::ReplacementFields {
            flagged,
            index,
            replaces,
            at_s,
        } => match flagged {
            true => write!(
                f,
                "a replacement must be segment 0 of a new plan naming another plan (not 0) and a finite time >= 0; got segment {index}, plan {replaces}, {at_s} s"
            ),
            false => write!(
                f,
                "replaces_plan_id {replaces} and replace_at_s {at_s} must be 0 without the replaces flag"
            ),
        },
        Problem::ReplaceNotRunning { replaces, running } => match running {
            0 => write!(f, "cannot replace plan {replaces}: no plan is running"),
            _ => write!(
                f,
                "cannot replace plan {replaces}: plan {running} is running"
            ),
        },
        Problem::ReplaceTooLate { at_s, now_s } => write!(
            f,
            "cannot replace from {at_s:.3} s: the running plan is already at {now_s:.3} s; choose a later time"
        ),
        Problem::ReplaceBeyondMotion {
            at_s,
            known_s,
            plan_complete,
        } => match plan_complete {
            true => write!(
                f,
                "cannot replace from {at_s:.3} s: the running plan's motion ends at {known_s:.3} s"
            ),
            false => write!(
                f,
                "cannot replace from {at_s:.3} s: the running plan's motion is known up to {known_s:.3} s; stream its segments first or replace earlier"
            ),
        },
        Problem::ReplacePending { plan } => write!(
            f,
            "cannot replace: a replacement of plan {plan} is already pending"
        ),

        // (The caller hands over only the problems above.)
        other => write!(f, "{other:?}"),
    }
}
