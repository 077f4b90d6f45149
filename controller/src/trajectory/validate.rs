//! Segment validation: finite numbers, joint and speed limits, monotonic time, continuity
//! with where the arm will be when the segment starts, capacity, gripper codes.

use cell_ipc::{RejectReason, TrajectorySegment};

use crate::driver::Joints;

/// The arm's limits (from the URDF).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    pub lower_rad: Joints,
    pub upper_rad: Joints,
    pub velocity_rad_s: Joints,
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

/// Why a segment is refused.
#[derive(Debug, Clone, PartialEq)]
pub struct Rejection {
    pub reason: RejectReason,
    pub waypoint: Option<usize>,
    pub joint: Option<usize>,
    pub text: String,
}

impl Rejection {
    fn new(
        reason: RejectReason,
        waypoint: Option<usize>,
        joint: Option<usize>,
        text: String,
    ) -> Self {
        Self {
            reason,
            waypoint,
            joint,
            text,
        }
    }
}

/// Checks `segment` against the limits and the start state; nothing about it is used
/// when this fails.
pub fn validate_segment(
    segment: &TrajectorySegment,
    limits: &JointLimits,
    start: &SegmentStart,
    continuity_tolerance_rad: f64,
) -> Result<(), Rejection> {
    segment
        .validate()
        .map_err(|d| Rejection::new(d.reason, d.waypoint_index, None, d.error.to_string()))?;
    match start.continues {
        Some((plan, index)) if segment.plan_id == plan && segment.segment_index != index + 1 => {
            return Err(Rejection::new(
                RejectReason::OutOfSequence,
                None,
                None,
                format!(
                    "plan {plan}: expected segment {}, got {}",
                    index + 1,
                    segment.segment_index
                ),
            ));
        }
        Some((plan, _)) if segment.plan_id != plan && segment.segment_index != 0 => {
            return Err(Rejection::new(
                RejectReason::OutOfSequence,
                None,
                None,
                format!(
                    "a new plan must start at segment 0, got {}",
                    segment.segment_index
                ),
            ));
        }
        None if segment.segment_index != 0 => {
            return Err(Rejection::new(
                RejectReason::OutOfSequence,
                None,
                None,
                format!(
                    "no plan is open: expected segment 0 of a new plan, got {}",
                    segment.segment_index
                ),
            ));
        }
        _ => {}
    }
    let waypoints = segment.waypoints();
    if waypoints[0].time_from_start_s != 0.0 {
        return Err(Rejection::new(
            RejectReason::TimeNotMonotonic,
            Some(0),
            None,
            format!(
                "the first waypoint must be at 0 s, not {} s",
                waypoints[0].time_from_start_s
            ),
        ));
    }
    for (k, w) in waypoints.iter().enumerate() {
        for j in 0..6 {
            let (q, v) = (w.positions_rad[j], w.velocities_rad_s[j]);
            if q < limits.lower_rad[j] || q > limits.upper_rad[j] {
                return Err(Rejection::new(
                    RejectReason::JointLimit,
                    Some(k),
                    Some(j),
                    format!(
                        "waypoint {k}: J{} = {q:.4} rad is outside [{:.4}, {:.4}]",
                        j + 1,
                        limits.lower_rad[j],
                        limits.upper_rad[j]
                    ),
                ));
            }
            if v.abs() > limits.velocity_rad_s[j] * (1.0 + 1e-9) {
                return Err(Rejection::new(
                    RejectReason::VelocityLimit,
                    Some(k),
                    Some(j),
                    format!(
                        "waypoint {k}: J{} at {v:.4} rad/s exceeds {:.4} rad/s",
                        j + 1,
                        limits.velocity_rad_s[j]
                    ),
                ));
            }
        }
        // Moving between two waypoints faster than the speed limit is also over it.
        if k > 0 {
            let previous = &waypoints[k - 1];
            let dt = w.time_from_start_s - previous.time_from_start_s;
            for j in 0..6 {
                let mean = (w.positions_rad[j] - previous.positions_rad[j]).abs() / dt;
                if mean > limits.velocity_rad_s[j] * (1.0 + 1e-6) {
                    return Err(Rejection::new(
                        RejectReason::VelocityLimit,
                        Some(k),
                        Some(j),
                        format!(
                            "waypoints {}–{k}: J{} needs {mean:.4} rad/s, over {:.4} rad/s",
                            k - 1,
                            j + 1,
                            limits.velocity_rad_s[j]
                        ),
                    ));
                }
            }
        }
    }
    let first = &waypoints[0];
    for j in 0..6 {
        let gap = (first.positions_rad[j] - start.positions_rad[j]).abs();
        if gap > continuity_tolerance_rad {
            return Err(Rejection::new(
                RejectReason::Discontinuous,
                Some(0),
                Some(j),
                format!(
                    "J{} starts at {:.4} rad but the arm will be at {:.4} rad ({gap:.4} rad apart, tolerance {continuity_tolerance_rad} rad)",
                    j + 1,
                    first.positions_rad[j],
                    start.positions_rad[j]
                ),
            ));
        }
        let jump = (first.velocities_rad_s[j] - start.velocities_rad_s[j]).abs();
        if jump > limits.velocity_rad_s[j] * 0.01 {
            return Err(Rejection::new(
                RejectReason::Discontinuous,
                Some(0),
                Some(j),
                format!(
                    "J{} starts at {:.4} rad/s but moves at {:.4} rad/s",
                    j + 1,
                    first.velocities_rad_s[j],
                    start.velocities_rad_s[j]
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use cell_ipc::Waypoint;

    const LIMITS: JointLimits = JointLimits {
        lower_rad: [-3.1, -1.57, -4.01, -3.49, -2.0, -6.98],
        upper_rad: [3.1, 1.92, 0.87, 3.49, 2.0, 6.98],
        velocity_rad_s: [3.49, 3.49, 4.54, 6.3, 6.3, 7.85],
    };
    const REST: SegmentStart = SegmentStart {
        positions_rad: [0.0; 6],
        velocities_rad_s: [0.0; 6],
        continues: None,
    };

    fn segment(points: &[(f64, [f64; 6])]) -> TrajectorySegment {
        let mut s = TrajectorySegment {
            plan_id: 7,
            waypoint_count: points.len() as u32,
            ..TrajectorySegment::default()
        };
        for (k, (t, q)) in points.iter().enumerate() {
            s.waypoints[k] = Waypoint {
                time_from_start_s: *t,
                positions_rad: *q,
                ..Waypoint::default()
            };
        }
        s
    }

    fn reason(s: &TrajectorySegment, start: &SegmentStart) -> RejectReason {
        validate_segment(s, &LIMITS, start, 0.01)
            .expect_err("accepted a bad segment")
            .reason
    }

    #[test]
    fn a_slow_move_from_rest_is_accepted() {
        let s = segment(&[(0.0, [0.0; 6]), (1.0, [0.5, 0.0, 0.0, 0.0, 0.0, 0.0])]);
        assert_eq!(validate_segment(&s, &LIMITS, &REST, 0.01), Ok(()));
    }

    #[test]
    fn each_defect_has_its_reason() {
        let nan = segment(&[(0.0, [0.0; 6]), (1.0, [f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0])]);
        assert_eq!(reason(&nan, &REST), RejectReason::NonFinite);
        let over = segment(&[(0.0, [0.0; 6]), (3.0, [0.0, 1.95, 0.0, 0.0, 0.0, 0.0])]);
        let e = validate_segment(&over, &LIMITS, &REST, 0.01).unwrap_err();
        assert_eq!(
            (e.reason, e.waypoint, e.joint),
            (RejectReason::JointLimit, Some(1), Some(1))
        );
        assert!(e.text.contains("J2 = 1.9500 rad"), "{}", e.text);
        let fast = segment(&[(0.0, [0.0; 6]), (0.1, [1.0, 0.0, 0.0, 0.0, 0.0, 0.0])]);
        assert_eq!(reason(&fast, &REST), RejectReason::VelocityLimit);
        let backwards = segment(&[(0.0, [0.0; 6]), (1.0, [0.1; 6]), (0.5, [0.2; 6])]);
        assert_eq!(reason(&backwards, &REST), RejectReason::TimeNotMonotonic);
        let jump = segment(&[
            (0.0, [0.2, 0.0, 0.0, 0.0, 0.0, 0.0]),
            (1.0, [0.3, 0.0, 0.0, 0.0, 0.0, 0.0]),
        ]);
        assert_eq!(reason(&jump, &REST), RejectReason::Discontinuous);
        let mut empty = segment(&[(0.0, [0.0; 6])]);
        empty.waypoint_count = 0;
        assert_eq!(reason(&empty, &REST), RejectReason::Capacity);
        let mut late = segment(&[(0.0, [0.0; 6]), (1.0, [0.1; 6])]);
        late.segment_index = 3;
        late.segment_count = 5;
        assert_eq!(reason(&late, &REST), RejectReason::OutOfSequence);
    }

    #[test]
    fn a_following_segment_must_continue_the_last_one() {
        let open = SegmentStart {
            continues: Some((7, 0)),
            ..REST
        };
        let mut next = segment(&[(0.0, [0.0; 6]), (1.0, [0.1; 6])]);
        next.segment_index = 1;
        next.segment_count = 3;
        assert_eq!(validate_segment(&next, &LIMITS, &open, 0.01), Ok(()));
        next.segment_index = 2;
        assert_eq!(reason(&next, &open), RejectReason::OutOfSequence);
    }
}
