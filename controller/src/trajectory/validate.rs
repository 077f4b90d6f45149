//! Segment validation, in two halves:
//!
//! - [`check_segment`]: everything a segment carries, against the arm's limits: counts,
//!   flags, finite numbers, time, the part pose, the gripper, and the *motion* between the
//!   knots (each interval's cubic: its position extrema, its peak speed, its
//!   acceleration and its jerk). It needs nothing of the executor's state, so the IPC thread runs it
//!   before a segment is queued.
//! - [`check_continuation`]: sequence and continuity with where the arm will be when the
//!   segment starts. The control logic runs it against its live state; it neither
//!   allocates nor formats.
//!
//! A refusal is a [`Rejection`]: the wire's reason code, the waypoint and joint, and the
//! values that were wrong. Its text is made where it is shown (`Display`).

use cell_ipc::hermite::HermiteCubic;
use cell_ipc::{
    GripperCommand, RejectReason, SEGMENT_CAPACITY, SEGMENT_REPLACES_FLAG,
    SEGMENT_SETS_PART_POSE_FLAG, TrajectorySegment, Waypoint,
};

use crate::driver::Joints;

mod rejection;

pub use rejection::{Problem, Rejection, WaypointField};

/// Every flag bit this executor knows.
pub const KNOWN_SEGMENT_FLAGS: u32 = SEGMENT_SETS_PART_POSE_FLAG | SEGMENT_REPLACES_FLAG;

/// Relative slack on speed and acceleration limits, for rounding in the sender's maths.
const LIMIT_SLACK: f64 = 1e-6;
/// Absolute slack on position limits (rad), for the same reason.
const POSITION_SLACK_RAD: f64 = 1e-9;

/// What a segment must stay within.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionLimits {
    pub lower_rad: Joints,
    pub upper_rad: Joints,
    pub velocity_rad_s: Joints,
    pub acceleration_rad_s2: Joints,
    pub jerk_rad_s3: Joints,
    /// Longest segment (s).
    pub max_duration_s: f64,
    /// Shortest time between two waypoints (s).
    pub min_interval_s: f64,
    /// Gripper widths lie in 0 … this (m).
    pub stroke_m: f64,
    /// The robot base in the world (m), and how far from it a part pose may lie (m).
    pub base_m: [f64; 3],
    pub part_reach_m: f64,
    /// A plan's last segment must end this close to rest (rad/s): nothing follows it,
    /// and the arm cannot stop from speed within one tick.
    pub rest_velocity_rad_s: Joints,
}

/// Where the arm is when a new segment would start: the current command at rest, or the
/// end of the last accepted segment.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SegmentStart {
    pub positions_rad: Joints,
    pub velocities_rad_s: Joints,
    /// The plan and segment index the next segment must continue, if a plan is open.
    pub continues: Option<(u64, u32)>,
}

/// How closely a segment must continue its predecessor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Continuity {
    /// Per joint.
    pub position_rad: Joints,
    pub velocity_rad_s: Joints,
}

/// Everything `segment` carries, against `limits`. Nothing about a segment is used
/// when this fails.
pub fn check_segment(segment: &TrajectorySegment, limits: &MotionLimits) -> Result<(), Rejection> {
    let count = segment.waypoint_count;
    if count == 0 || count as usize > SEGMENT_CAPACITY {
        return Err(Rejection::new(
            RejectReason::Capacity,
            Problem::WaypointCount { count },
        ));
    }
    if segment.segment_count == 0 || segment.segment_index >= segment.segment_count {
        return Err(Rejection::new(
            RejectReason::Malformed,
            Problem::SegmentIndex {
                index: segment.segment_index,
                count: segment.segment_count,
            },
        ));
    }
    if segment.flags & !KNOWN_SEGMENT_FLAGS != 0 {
        return Err(Rejection::new(
            RejectReason::UnknownFlags,
            Problem::UnknownFlags {
                flags: segment.flags,
                unknown: segment.flags & !KNOWN_SEGMENT_FLAGS,
            },
        ));
    }
    if segment.flags & SEGMENT_SETS_PART_POSE_FLAG != 0 {
        check_part_pose(segment, limits)?;
    }
    check_replacement_fields(segment)?;
    let waypoints = segment.waypoints();
    for (k, w) in waypoints.iter().enumerate() {
        check_waypoint(w, limits).map_err(|(r, joint)| r.at(k, joint))?;
    }
    check_times(waypoints, limits)?;
    if segment.segment_index + 1 == segment.segment_count {
        check_ends_at_rest(waypoints, limits)?;
    }
    for (k, pair) in waypoints.windows(2).enumerate() {
        check_interval(&pair[0], &pair[1], limits).map_err(|(r, joint)| r.at(k, Some(joint)))?;
    }
    Ok(())
}

/// A replacement names another plan and a time on its clock, and is a new plan's first
/// segment; any other segment leaves the fields at 0.
fn check_replacement_fields(segment: &TrajectorySegment) -> Result<(), Rejection> {
    let flagged = segment.flags & SEGMENT_REPLACES_FLAG != 0;
    let (replaces, at_s) = (segment.replaces_plan_id, segment.replace_at_s);
    let fits = if flagged {
        segment.segment_index == 0
            && replaces != 0
            && replaces != segment.plan_id
            && at_s.is_finite()
            && at_s >= 0.0
    } else {
        replaces == 0 && at_s == 0.0
    };
    if fits {
        return Ok(());
    }
    Err(Rejection::new(
        RejectReason::Malformed,
        Problem::ReplacementFields {
            flagged,
            index: segment.segment_index,
            replaces,
            at_s,
        },
    ))
}

fn check_part_pose(segment: &TrajectorySegment, limits: &MotionLimits) -> Result<(), Rejection> {
    if !segment.part_pose.is_valid() {
        return Err(Rejection::new(
            RejectReason::NonFinite,
            Problem::PartPoseInvalid,
        ));
    }
    let named = segment.object.as_str().is_some_and(|name| !name.is_empty());
    let scale = segment.object_scale;
    if !(named && scale.is_finite() && (0.1..=10.0).contains(&scale)) {
        return Err(Rejection::new(
            RejectReason::PartPose,
            Problem::PartObjectInvalid { scale },
        ));
    }
    let t = segment.part_pose.translation_m;
    let distance_m = (0..3)
        .map(|i| (t[i] - limits.base_m[i]).powi(2))
        .sum::<f64>()
        .sqrt();
    if distance_m > limits.part_reach_m {
        return Err(Rejection::new(
            RejectReason::PartPose,
            Problem::PartOutOfReach {
                distance_m,
                reach_m: limits.part_reach_m,
            },
        ));
    }
    Ok(())
}

/// One knot: finite, within the position and speed limits, a known gripper code and a
/// width within the stroke.
fn check_waypoint(w: &Waypoint, limits: &MotionLimits) -> Result<(), (Rejection, Option<usize>)> {
    let not_finite = |field| {
        (
            Rejection::new(RejectReason::NonFinite, Problem::NotFinite { field }),
            None,
        )
    };
    if !w.time_from_start_s.is_finite() {
        return Err(not_finite(WaypointField::Time));
    }
    if !w.positions_rad.iter().all(|v| v.is_finite()) {
        return Err(not_finite(WaypointField::Position));
    }
    if !w.velocities_rad_s.iter().all(|v| v.is_finite()) {
        return Err(not_finite(WaypointField::Velocity));
    }
    if !w.gripper_width_m.is_finite() {
        return Err(not_finite(WaypointField::GripperWidth));
    }
    if GripperCommand::try_from(w.gripper).is_err() {
        return Err((
            Rejection::new(
                RejectReason::GripperCommand,
                Problem::UnknownGripperCode { code: w.gripper },
            ),
            None,
        ));
    }
    if !(0.0..=limits.stroke_m).contains(&w.gripper_width_m) {
        return Err((
            Rejection::new(
                RejectReason::GripperWidth,
                Problem::GripperWidth {
                    width_m: w.gripper_width_m,
                    stroke_m: limits.stroke_m,
                },
            ),
            None,
        ));
    }
    for j in 0..6 {
        check_position(w.positions_rad[j], j, w.time_from_start_s, limits)
            .map_err(|r| (r, Some(j)))?;
        check_speed(w.velocities_rad_s[j], j, w.time_from_start_s, limits)
            .map_err(|r| (r, Some(j)))?;
    }
    Ok(())
}

fn check_position(q: f64, j: usize, at_s: f64, limits: &MotionLimits) -> Result<(), Rejection> {
    let (lower_rad, upper_rad) = (limits.lower_rad[j], limits.upper_rad[j]);
    if q < lower_rad - POSITION_SLACK_RAD || q > upper_rad + POSITION_SLACK_RAD {
        return Err(Rejection::new(
            RejectReason::JointLimit,
            Problem::PositionLimit {
                value_rad: q,
                lower_rad,
                upper_rad,
                at_s,
            },
        ));
    }
    Ok(())
}

fn check_speed(v: f64, j: usize, at_s: f64, limits: &MotionLimits) -> Result<(), Rejection> {
    let limit_rad_s = limits.velocity_rad_s[j];
    if v.abs() > limit_rad_s * (1.0 + LIMIT_SLACK) {
        return Err(Rejection::new(
            RejectReason::VelocityLimit,
            Problem::SpeedLimit {
                value_rad_s: v,
                limit_rad_s,
                at_s,
            },
        ));
    }
    Ok(())
}

/// Time starts at 0, increases by at least the minimum interval, and ends within the cap.
fn check_times(waypoints: &[Waypoint], limits: &MotionLimits) -> Result<(), Rejection> {
    let first = waypoints[0].time_from_start_s;
    if first != 0.0 {
        return Err(Rejection::new(
            RejectReason::TimeNotMonotonic,
            Problem::FirstTimeNotZero { time_s: first },
        )
        .at(0, None));
    }
    for (k, pair) in waypoints.windows(2).enumerate() {
        let (previous_s, time_s) = (pair[0].time_from_start_s, pair[1].time_from_start_s);
        if time_s <= previous_s {
            return Err(Rejection::new(
                RejectReason::TimeNotMonotonic,
                Problem::TimeNotIncreasing { time_s, previous_s },
            )
            .at(k + 1, None));
        }
        if time_s - previous_s < limits.min_interval_s {
            return Err(Rejection::new(
                RejectReason::Timing,
                Problem::IntervalTooShort {
                    interval_s: time_s - previous_s,
                    min_s: limits.min_interval_s,
                },
            )
            .at(k + 1, None));
        }
    }
    let duration_s = waypoints[waypoints.len() - 1].time_from_start_s;
    if duration_s > limits.max_duration_s {
        return Err(Rejection::new(
            RejectReason::Timing,
            Problem::TooLong {
                duration_s,
                max_s: limits.max_duration_s,
            },
        )
        .at(waypoints.len() - 1, None));
    }
    Ok(())
}

fn check_ends_at_rest(waypoints: &[Waypoint], limits: &MotionLimits) -> Result<(), Rejection> {
    let last = waypoints.len() - 1;
    for (j, &velocity_rad_s) in waypoints[last].velocities_rad_s.iter().enumerate() {
        if velocity_rad_s.abs() > limits.rest_velocity_rad_s[j] {
            return Err(Rejection::new(
                RejectReason::Discontinuous,
                Problem::EndsMoving {
                    velocity_rad_s,
                    tolerance_rad_s: limits.rest_velocity_rad_s[j],
                },
            )
            .at(last, Some(j)));
        }
    }
    Ok(())
}

/// The motion between two knots, joint by joint: position extrema within the limits,
/// the peak speed within the speed limit, the acceleration (linear in time, so its
/// largest magnitude is at an end) within the acceleration limit, and the jerk (constant)
/// within the jerk limit.
fn check_interval(
    a: &Waypoint,
    b: &Waypoint,
    limits: &MotionLimits,
) -> Result<(), (Rejection, usize)> {
    let t0 = a.time_from_start_s;
    for j in 0..6 {
        let cubic = HermiteCubic::new(a, b, j);
        for tau in cubic.stationary_times().into_iter().flatten() {
            check_position(cubic.position(tau), j, t0 + tau, limits).map_err(|r| (r, j))?;
        }
        if let Some(tau) = cubic.speed_peak_time() {
            check_speed(cubic.velocity(tau), j, t0 + tau, limits).map_err(|r| (r, j))?;
        }
        let limit_rad_s2 = limits.acceleration_rad_s2[j];
        let [first, last] = cubic.end_accelerations();
        for (tau, value_rad_s2) in [(0.0, first), (cubic.h, last)] {
            if !within(value_rad_s2, limit_rad_s2 * (1.0 + LIMIT_SLACK)) {
                return Err((
                    Rejection::new(
                        RejectReason::AccelerationLimit,
                        Problem::AccelerationLimit {
                            value_rad_s2,
                            limit_rad_s2,
                            at_s: t0 + tau,
                        },
                    ),
                    j,
                ));
            }
        }
        let (value_rad_s3, limit_rad_s3) = (6.0 * cubic.c3, limits.jerk_rad_s3[j]);
        if !within(value_rad_s3, limit_rad_s3 * (1.0 + LIMIT_SLACK)) {
            return Err((
                Rejection::new(
                    RejectReason::JerkLimit,
                    Problem::JerkLimit {
                        value_rad_s3,
                        limit_rad_s3,
                        at_s: t0,
                    },
                ),
                j,
            ));
        }
    }
    Ok(())
}

/// |value| ≤ limit, false for NaN (a cubic of finite knots can still overflow).
fn within(value: f64, limit: f64) -> bool {
    value.abs() <= limit
}

/// Sequence and continuity of an already checked `segment` with `start`. Allocation-free:
/// the control logic calls it.
pub fn check_continuation(
    segment: &TrajectorySegment,
    start: &SegmentStart,
    tolerance: &Continuity,
) -> Result<(), Rejection> {
    let got = segment.segment_index;
    let sequence = |problem| Err(Rejection::new(RejectReason::OutOfSequence, problem));
    match start.continues {
        Some((plan, index)) if segment.plan_id == plan && got != index + 1 => {
            return sequence(Problem::OutOfSequence {
                plan,
                expected: index + 1,
                got,
            });
        }
        Some((plan, index)) if segment.plan_id != plan => {
            return sequence(Problem::PlanOpen {
                plan,
                expected: index + 1,
            });
        }
        None if got != 0 => return sequence(Problem::NewPlanNotAtZero { got }),
        _ => {}
    }
    let first = &segment.waypoints()[0];
    for j in 0..6 {
        let (start_rad, arm_rad) = (first.positions_rad[j], start.positions_rad[j]);
        if !within(start_rad - arm_rad, tolerance.position_rad[j]) {
            return Err(Rejection::new(
                RejectReason::Discontinuous,
                Problem::PositionGap {
                    start_rad,
                    arm_rad,
                    tolerance_rad: tolerance.position_rad[j],
                },
            )
            .at(0, Some(j)));
        }
        let (start_rad_s, arm_rad_s) = (first.velocities_rad_s[j], start.velocities_rad_s[j]);
        if !within(start_rad_s - arm_rad_s, tolerance.velocity_rad_s[j]) {
            return Err(Rejection::new(
                RejectReason::Discontinuous,
                Problem::VelocityGap {
                    start_rad_s,
                    arm_rad_s,
                    tolerance_rad_s: tolerance.velocity_rad_s[j],
                },
            )
            .at(0, Some(j)));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests;
