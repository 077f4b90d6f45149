//! Segment validation: every limit and malformation refused with its reason and the
//! values involved, and valid motion accepted.

use cell_ipc::{Pose, Waypoint};

use super::*;

/// The default cell's limits for an arm at the origin.
fn limits() -> MotionLimits {
    let config = cell_config::CellConfig::default();
    let robot = cell_robot::RobotModel::builtin().unwrap();
    let gripper = cell_robot::GripperModel::new(config.gripper.clone());
    crate::executor::setup::motion_limits(
        &config,
        &robot,
        &gripper,
        &nalgebra::Isometry3::identity(),
    )
}

const REST: SegmentStart = SegmentStart {
    positions_rad: [0.0; 6],
    velocities_rad_s: [0.0; 6],
    continues: None,
};
const CONTINUITY: Continuity = Continuity {
    position_rad: [0.01; 6],
    velocity_rad_s: [0.01; 6],
};

fn segment(points: &[(f64, [f64; 6], [f64; 6])]) -> TrajectorySegment {
    let mut s = TrajectorySegment {
        plan_id: 7,
        waypoint_count: points.len() as u32,
        ..TrajectorySegment::default()
    };
    for (k, (t, q, v)) in points.iter().enumerate() {
        s.waypoints[k] = Waypoint {
            time_from_start_s: *t,
            positions_rad: *q,
            velocities_rad_s: *v,
            ..Waypoint::default()
        };
    }
    s
}

/// `s` as the first of two segments of its plan: it may end moving.
fn mid_plan(mut s: TrajectorySegment) -> TrajectorySegment {
    s.segment_count = 2;
    s
}

fn j1(value: f64) -> [f64; 6] {
    [value, 0.0, 0.0, 0.0, 0.0, 0.0]
}

fn rejection(s: &TrajectorySegment) -> Rejection {
    check_segment(s, &limits()).expect_err("accepted a bad segment")
}

/// A smooth rest-to-rest move of J1 by `delta` in `duration` (cosine profile), `n` knots.
fn cosine_move(delta: f64, duration: f64, n: usize) -> TrajectorySegment {
    let points: Vec<_> = (0..n)
        .map(|k| {
            let u = k as f64 / (n - 1) as f64;
            let w = std::f64::consts::PI / duration;
            (
                u * duration,
                j1(delta * (1.0 - (std::f64::consts::PI * u).cos()) / 2.0),
                j1(delta * w * (std::f64::consts::PI * u).sin() / 2.0),
            )
        })
        .collect();
    segment(&points)
}

#[test]
fn a_smooth_move_within_the_limits_is_accepted() {
    let s = cosine_move(1.0, 2.0, 41);
    assert_eq!(check_segment(&s, &limits()), Ok(()));
    assert_eq!(check_continuation(&s, &REST, &CONTINUITY), Ok(()));
}

#[test]
fn a_swing_between_knots_at_one_position_is_refused() {
    // All knots at -0.5 rad, the middle one moving at 3.4 rad/s: the cubic swings J1 out
    // to 2.52 rad and back between accepted knots.
    let q = j1(-0.5);
    let s = segment(&[(0.0, q, [0.0; 6]), (1.0, q, j1(3.4)), (2.0, q, [0.0; 6])]);
    let e = rejection(&s);
    assert_eq!(e.reason, RejectReason::AccelerationLimit, "{e}");
    assert_eq!((e.waypoint, e.joint), (Some(0), Some(0)));
    // With acceleration allowed, the position excursion is caught by itself.
    let lax = MotionLimits {
        acceleration_rad_s2: [1e9; 6],
        ..limits()
    };
    let mut q2 = [0.0; 6];
    q2[1] = -1.4;
    let (down, up) = (
        [0.0, -3.4, 0.0, 0.0, 0.0, 0.0],
        [0.0, 3.4, 0.0, 0.0, 0.0, 0.0],
    );
    // Out at -3.4 rad/s and back at +3.4: the cubic dips to -1.825 rad between the knots.
    let s = mid_plan(segment(&[(0.0, q2, down), (0.5, q2, up)]));
    let e = check_segment(&s, &lax).unwrap_err();
    assert_eq!(e.reason, RejectReason::JointLimit, "{e}");
    assert_eq!(e.joint, Some(1));
    match e.problem {
        Problem::PositionLimit {
            value_rad, at_s, ..
        } => {
            assert!(value_rad < limits().lower_rad[1], "{value_rad}");
            assert!(at_s > 0.0 && at_s < 0.5, "{at_s}");
        }
        other => panic!("{other:?}"),
    }
    assert!(e.to_string().contains("J2 reaches"), "{e}");
}

#[test]
fn a_speed_peak_between_knots_is_refused() {
    // Both knots within the speed limit, but the cubic between them peaks above it.
    let lax = MotionLimits {
        acceleration_rad_s2: [1e9; 6],
        ..limits()
    };
    // Equal end speeds v and mean slope m: the cubic peaks at (3m - v) / 2 = 3.5 rad/s.
    let s = mid_plan(segment(&[(0.0, j1(0.0), j1(2.0)), (1.0, j1(3.0), j1(2.0))]));
    let e = check_segment(&s, &lax).unwrap_err();
    assert_eq!(e.reason, RejectReason::VelocityLimit, "{e}");
    assert!(matches!(e.problem, Problem::SpeedLimit { at_s, .. } if at_s > 0.0 && at_s < 1.0));
}

#[test]
fn a_velocity_step_within_one_tick_is_refused_for_its_acceleration() {
    // 0 → 3.4 rad/s within 4 ms: about 850 rad/s² against a 6.98 rad/s² limit.
    let s = mid_plan(segment(&[
        (0.0, j1(0.0), j1(0.0)),
        (0.004, j1(0.0068), j1(3.4)),
    ]));
    let e = rejection(&s);
    assert_eq!(e.reason, RejectReason::AccelerationLimit);
    match e.problem {
        Problem::AccelerationLimit {
            value_rad_s2,
            limit_rad_s2,
            ..
        } => {
            assert!(value_rad_s2.abs() > 800.0, "{value_rad_s2}");
            assert_eq!(limit_rad_s2, 6.9813);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn timing_caps_refuse_endless_segments_and_crowded_knots() {
    let s = segment(&[(0.0, j1(0.0), [0.0; 6]), (1e300, j1(0.0), [0.0; 6])]);
    let e = rejection(&s);
    assert_eq!((e.reason, e.waypoint), (RejectReason::Timing, Some(1)));
    assert!(matches!(e.problem, Problem::TooLong { .. }));
    let s = segment(&[(0.0, j1(0.0), [0.0; 6]), (0.0001, j1(0.0), [0.0; 6])]);
    let e = rejection(&s);
    assert!(matches!(e.problem, Problem::IntervalTooShort { .. }), "{e}");
}

#[test]
fn gripper_flags_and_part_pose_are_checked() {
    let base = cosine_move(0.2, 1.0, 11);
    let mut s = base;
    s.waypoints[3].gripper_width_m = -5.0;
    let e = rejection(&s);
    assert_eq!(
        (e.reason, e.waypoint),
        (RejectReason::GripperWidth, Some(3))
    );
    let mut s = base;
    s.waypoints[3].gripper_width_m = 0.2;
    assert_eq!(rejection(&s).reason, RejectReason::GripperWidth);
    let mut s = base;
    s.waypoints[2].gripper = 9;
    assert_eq!(rejection(&s).reason, RejectReason::GripperCommand);

    let mut s = base;
    s.flags = 0b1100;
    let e = rejection(&s);
    assert_eq!(e.reason, RejectReason::UnknownFlags);
    assert!(e.to_string().contains("unknown bits 0xc"), "{e}");

    let mut s = base;
    s.flags = SEGMENT_SETS_PART_POSE_FLAG;
    s.part_pose = Pose {
        translation_m: [1e300, 0.0, 0.0],
        ..Pose::IDENTITY
    };
    assert_eq!(rejection(&s).reason, RejectReason::PartPose);
    s.part_pose.translation_m = [0.5, 0.1, 0.02];
    // A placed part needs its name and a sane scale.
    let e = rejection(&s);
    assert_eq!(e.reason, RejectReason::PartPose);
    assert!(e.to_string().contains("object name"), "{e}");
    s.object = cell_ipc::FixedText::truncated("l");
    s.object_scale = 0.0;
    assert!(rejection(&s).to_string().contains("got 0"));
    s.object_scale = 1.0;
    assert_eq!(check_segment(&s, &limits()), Ok(()));
    s.part_pose.rotation_xyzw = [0.0; 4];
    assert_eq!(rejection(&s).reason, RejectReason::NonFinite);
}

#[test]
fn each_structural_defect_has_its_reason() {
    let base = cosine_move(0.2, 1.0, 11);
    let mut s = base;
    s.waypoints[4].positions_rad[3] = f64::NAN;
    let e = rejection(&s);
    assert_eq!((e.reason, e.waypoint), (RejectReason::NonFinite, Some(4)));
    let mut s = base;
    s.waypoints[4].time_from_start_s = 0.1;
    let e = rejection(&s);
    assert_eq!(
        (e.reason, e.waypoint),
        (RejectReason::TimeNotMonotonic, Some(4))
    );
    let mut s = base;
    s.waypoints[0].time_from_start_s = 0.01;
    assert_eq!(rejection(&s).reason, RejectReason::TimeNotMonotonic);
    let mut s = base;
    s.waypoint_count = 0;
    assert_eq!(rejection(&s).reason, RejectReason::Capacity);
    s.waypoint_count = SEGMENT_CAPACITY as u32 + 1;
    assert_eq!(rejection(&s).reason, RejectReason::Capacity);
    let mut s = base;
    s.segment_index = 3;
    s.segment_count = 3;
    assert_eq!(rejection(&s).reason, RejectReason::Malformed);
    let mut s = base;
    s.waypoints[1].positions_rad[1] = 2.5;
    let e = rejection(&s);
    assert_eq!(
        (e.reason, e.waypoint, e.joint),
        (RejectReason::JointLimit, Some(1), Some(1))
    );
    let fast = cosine_move(2.0, 0.2, 21);
    assert_eq!(rejection(&fast).reason, RejectReason::VelocityLimit);
    // A plan's last segment that ends moving; the same is fine mid-plan.
    let mut s = segment(&[(0.0, j1(0.0), [0.0; 6]), (1.0, j1(0.5), j1(0.5))]);
    let e = rejection(&s);
    assert_eq!(
        (e.reason, e.waypoint),
        (RejectReason::Discontinuous, Some(1))
    );
    assert!(matches!(e.problem, Problem::EndsMoving { .. }), "{e}");
    s.segment_count = 2;
    assert_eq!(check_segment(&s, &limits()), Ok(()));
}

#[test]
fn a_following_segment_must_continue_the_last_one() {
    let open = SegmentStart {
        continues: Some((7, 0)),
        ..REST
    };
    let mut next = cosine_move(0.1, 1.0, 11);
    next.segment_index = 1;
    next.segment_count = 3;
    assert_eq!(check_continuation(&next, &open, &CONTINUITY), Ok(()));
    next.segment_index = 2;
    let e = check_continuation(&next, &open, &CONTINUITY).unwrap_err();
    assert_eq!(e.reason, RejectReason::OutOfSequence);
    // Another plan while this one is open.
    next.plan_id = 8;
    next.segment_index = 0;
    let e = check_continuation(&next, &open, &CONTINUITY).unwrap_err();
    assert!(
        matches!(
            e.problem,
            Problem::PlanOpen {
                plan: 7,
                expected: 1
            }
        ),
        "{e}"
    );
    // Nothing open: only a segment 0.
    next.segment_index = 1;
    assert_eq!(
        check_continuation(&next, &REST, &CONTINUITY)
            .unwrap_err()
            .reason,
        RejectReason::OutOfSequence
    );
}

#[test]
fn continuity_covers_position_and_velocity() {
    let s = cosine_move(0.1, 1.0, 11);
    let moved = SegmentStart {
        positions_rad: j1(0.3),
        ..REST
    };
    let e = check_continuation(&s, &moved, &CONTINUITY).unwrap_err();
    assert_eq!((e.reason, e.joint), (RejectReason::Discontinuous, Some(0)));
    assert!(matches!(e.problem, Problem::PositionGap { .. }));
    let moving = SegmentStart {
        velocities_rad_s: j1(0.5),
        ..REST
    };
    let e = check_continuation(&s, &moving, &CONTINUITY).unwrap_err();
    assert!(matches!(e.problem, Problem::VelocityGap { .. }), "{e}");
}

#[test]
fn the_checked_cubic_is_the_interpolated_one() {
    let a = Waypoint {
        time_from_start_s: 0.3,
        positions_rad: j1(0.2),
        velocities_rad_s: j1(-0.7),
        ..Waypoint::default()
    };
    let b = Waypoint {
        time_from_start_s: 0.9,
        positions_rad: j1(0.5),
        velocities_rad_s: j1(1.1),
        ..Waypoint::default()
    };
    let cubic = HermiteCubic::new(&a, &b, 0);
    for tau in [0.0, 0.1, 0.33, 0.6] {
        let (q, v, _) = crate::trajectory::sample(&[a, b], 0.3 + tau);
        assert!((cubic.position(tau) - q[0]).abs() < 1e-12);
        assert!((cubic.velocity(tau) - v[0]).abs() < 1e-12);
    }
}

#[test]
fn an_acceleration_changed_faster_than_the_jerk_limit_is_refused() {
    // Rest to rest over h with both ends still: the cubic's jerk is 12·Δq/h³ and its
    // acceleration at the ends 6·Δq/h². J1 by 4 mrad over 60 ms: 222 rad/s³ and
    // 6.7 rad/s², within J1's 349 and 6.98; by 0.9 mrad over 30 ms: 6 rad/s², within, but
    // 400 rad/s³, over: the jerk is what refuses it.
    let within = mid_plan(segment(&[
        (0.0, j1(0.0), [0.0; 6]),
        (0.06, j1(0.004), [0.0; 6]),
    ]));
    check_segment(&within, &limits()).expect("222 rad/s³ is within 349");
    let over = mid_plan(segment(&[
        (0.0, j1(0.0), [0.0; 6]),
        (0.03, j1(0.0009), [0.0; 6]),
    ]));
    let e = rejection(&over);
    assert_eq!(e.reason, RejectReason::JerkLimit, "{e}");
    assert_eq!((e.waypoint, e.joint), (Some(0), Some(0)));
    match e.problem {
        Problem::JerkLimit {
            value_rad_s3,
            limit_rad_s3,
            at_s,
        } => {
            assert!((value_rad_s3.abs() - 400.0).abs() < 1e-6, "{value_rad_s3}");
            assert_eq!((limit_rad_s3, at_s), (limits().jerk_rad_s3[0], 0.0));
        }
        other => panic!("{other:?}"),
    }
    assert!(e.to_string().contains("rad/s³"), "{e}");
}
