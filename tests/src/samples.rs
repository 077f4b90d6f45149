//! One fully populated message of every type. Every field holds a value that differs from
//! its default, so a field lost or garbled in transit shows up as a mismatch.

use cell_ipc::{
    CommandAck, ExecutorCommand, ExecutorMode, FailureReason, FixedText, GripperCommand,
    JointState, LoopTiming, PlacementRequest, PlanEvent, PlanEventKind, Pose, RejectReason,
    SEGMENT_CAPACITY, SegmentAck, SupportMode, TablePose, TrajectorySegment, Waypoint,
};

pub fn pose() -> Pose {
    let (s, c) = (0.3f64).sin_cos();
    Pose {
        translation_m: [0.45, -0.125, 0.0375],
        rotation_xyzw: [0.0, 0.0, s, c],
    }
}

pub fn placement_request() -> PlacementRequest {
    PlacementRequest {
        request_id: 0x1234_5678_9abc,
        arm: FixedText::new("arm-α").unwrap(),
        object: FixedText::new("/home/cell/parts/bracket v2.stl").unwrap(),
        object_scale: 1.2,
        start: TablePose {
            x_m: 0.4,
            y_m: -0.2,
            yaw_rad: 1.25,
            placement_id: 3,
            _reserved: 0,
        },
        goal: TablePose {
            x_m: 0.6,
            y_m: 0.15,
            yaw_rad: -2.5,
            placement_id: 1,
            _reserved: 0,
        },
        support: SupportMode::Pin.code(),
        start_from: cell_ipc::StartFrom::Request.code(),
    }
}

/// The full event stream of one successful request.
pub fn plan_events() -> Vec<PlanEvent> {
    let id = placement_request().request_id;
    let mut planned = PlanEvent::new(id, PlanEventKind::Planned);
    planned.regrasps = 2;
    planned.segments = 7;
    planned.plan_time_s = 0.0042;
    planned.duration_s = 31.5;
    planned.part_goal = pose();
    planned.text = FixedText::new("via pin placement 5 then planar 2").unwrap();
    let mut executing = planned;
    executing.kind = PlanEventKind::Executing.code();
    executing.progress = 0.5;
    let mut done = executing;
    done.kind = PlanEventKind::Done.code();
    done.part_final = pose();
    done.progress = 1.0;
    let mut aborted = PlanEvent::new(id, PlanEventKind::Aborted);
    aborted.reason = FailureReason::PathTolerance.code();
    aborted.text = FixedText::truncated(&"x".repeat(500));
    vec![
        PlanEvent::new(id, PlanEventKind::Accepted),
        planned,
        executing,
        aborted,
        done,
    ]
}

pub fn segment() -> TrajectorySegment {
    let mut segment = TrajectorySegment {
        plan_id: placement_request().request_id,
        segment_index: 2,
        segment_count: 7,
        waypoint_count: SEGMENT_CAPACITY as u32,
        flags: cell_ipc::messages::SEGMENT_SETS_PART_POSE_FLAG,
        part_pose: pose(),
        object: cell_ipc::FixedText::truncated("3t2s"),
        object_scale: 1.5,
        ..TrajectorySegment::default()
    };
    for (i, w) in segment.waypoints.iter_mut().enumerate() {
        let t = i as f64 * 0.004;
        *w = Waypoint {
            time_from_start_s: t,
            positions_rad: std::array::from_fn(|j| (t + j as f64).sin()),
            velocities_rad_s: std::array::from_fn(|j| (t + j as f64).cos()),
            gripper: [
                GripperCommand::Keep,
                GripperCommand::Open,
                GripperCommand::Close,
            ][i % 3]
                .code(),
            _reserved: 0,
            gripper_width_m: 0.001 * (i % 85) as f64,
        };
    }
    segment
}

pub fn segment_ack() -> SegmentAck {
    let mut ack = SegmentAck::rejected(
        &segment(),
        RejectReason::VelocityLimit,
        "waypoint 17: J3 at 5.1 rad/s exceeds 4.54 rad/s",
    );
    ack.waypoint_index = 17;
    ack.joint_index = 2;
    ack
}

pub fn joint_state() -> JointState {
    JointState {
        tick: 987_654,
        time_s: 3950.616,
        positions_rad: [0.1, -0.2, 0.3, -0.4, 0.5, -0.6],
        velocities_rad_s: [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
        commanded_positions_rad: [0.11, -0.21, 0.31, -0.41, 0.51, -0.61],
        commanded_velocities_rad_s: [-1.0, -2.0, -3.0, -4.0, -5.0, -6.0],
        gripper_width_m: 0.042,
        part_pose: pose(),
        part_attached: 1,
        part_status: cell_ipc::PartStatus::Held.code(),
        part_object: FixedText::new("parts/bracket.stl").expect("short name"),
        part_scale: 0.8,
        jaw_contact_width_m: 0.031,
        gripper_fault: 0x0E,
        mode: ExecutorMode::Executing.code(),
        active_plan_id: 77,
        active_segment: 3,
        active_waypoint: 141,
        queued_segments: 2,
        last_completed_plan_id: 76,
        last_abort: FailureReason::Stopped.code(),
        executor_pid: 4321,
        last_aborted_plan_id: 75,
        speed_fraction: 0.3,
        time_scale: 0.29,
        operator_hold: 0,
        abort_joint: 4,
        abort_error: 0.012,
        stop_distance_rad: 0.17,
        timing: LoopTiming {
            nominal_period_s: 0.004,
            last_period_s: 0.00401,
            max_jitter_s: 0.00031,
            overruns: 5,
            log_samples: 1234,
            log_dropped: 17,
            publish_failures: 3,
            driver_malformed: 11,
            driver_foreign: 2,
            driver_missed: 40,
            driver_timeouts: 6,
        },
    }
}

pub fn command() -> ExecutorCommand {
    ExecutorCommand::speed(41, 0.35)
}

pub fn command_ack() -> CommandAck {
    CommandAck {
        sequence: 41,
        accepted: 1,
        mode: ExecutorMode::Holding.code(),
        text: FixedText::new("holding at tick 987654").unwrap(),
    }
}
