//! The bridge's wire frames: every message round-trips, and truncated, mutated or
//! hostile frames are refused with their reason.

use super::*;
use crate::codes::{
    CommandKind, ExecutorMode, FailureReason, GripperCommand, PlanEventKind, RejectReason,
    SupportMode,
};
use crate::messages::{
    CommandAck, ExecutorCommand, JointState, LoopTiming, MessageProblem, PlacementRequest,
    PlanEvent, SegmentAck, TablePose, TrajectorySegment,
};

fn text<const N: usize>(s: &str) -> FixedText<N> {
    FixedText::new(s).unwrap()
}

fn request() -> PlacementRequest {
    PlacementRequest {
        request_id: 0x0102_0304_0506_0708,
        arm: text("arm2"),
        object: text("parts/bracket v2.stl"),
        object_scale: 0.5,
        start: TablePose {
            x_m: 0.45,
            y_m: -0.125,
            yaw_rad: 1.25,
            placement_id: 3,
            _reserved: 0,
        },
        goal: TablePose {
            x_m: 0.5,
            y_m: 0.2,
            yaw_rad: -2.0,
            placement_id: 1,
            _reserved: 0,
        },
        support: SupportMode::Pin.code(),
        start_from: crate::StartFrom::World.code(),
    }
}

fn segment(waypoints: usize) -> TrajectorySegment {
    let mut s = TrajectorySegment {
        plan_id: 77,
        segment_index: 2,
        segment_count: 5,
        waypoint_count: waypoints as u32,
        flags: crate::SEGMENT_SETS_PART_POSE_FLAG,
        part_pose: Pose {
            translation_m: [0.5, 0.1, 0.02],
            rotation_xyzw: [0.0, 0.0, 0.6, 0.8],
        },
        ..TrajectorySegment::default()
    };
    for (k, w) in s.waypoints[..waypoints].iter_mut().enumerate() {
        w.time_from_start_s = k as f64 * 0.004;
        w.positions_rad = [0.1, -0.2, 0.3, 0.0, 1.5, k as f64 * 1e-3];
        w.velocities_rad_s = [0.0, 0.0, 0.0, 0.0, 0.0, 0.25];
        w.gripper = if k == 0 {
            GripperCommand::Open.code()
        } else {
            GripperCommand::Keep.code()
        };
        w.gripper_width_m = 0.085;
    }
    s
}

fn state() -> JointState {
    JointState {
        tick: 123_456,
        time_s: 493.824,
        positions_rad: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6],
        velocities_rad_s: [-0.1; 6],
        commanded_positions_rad: [0.11, 0.21, 0.31, 0.41, 0.51, 0.61],
        commanded_velocities_rad_s: [0.05; 6],
        gripper_width_m: 0.04,
        part_pose: Pose::IDENTITY,
        part_attached: 1,
        part_status: crate::PartStatus::Held.code(),
        part_object: text("parts/bracket.stl"),
        part_scale: 1.25,
        jaw_contact_width_m: 0.0312,
        gripper_fault: 0x0E,
        mode: ExecutorMode::Executing.code(),
        active_plan_id: 9,
        active_segment: 1,
        active_waypoint: 17,
        queued_segments: 3,
        last_completed_plan_id: 8,
        last_abort: FailureReason::Stopped.code(),
        executor_pid: 4242,
        last_aborted_plan_id: 5,
        speed_fraction: 0.5,
        time_scale: 0.45,
        operator_hold: 1,
        abort_joint: 2,
        abort_error: 0.01,
        stop_distance_rad: 0.2,
        timing: LoopTiming {
            nominal_period_s: 0.004,
            last_period_s: 0.00401,
            max_jitter_s: 2e-5,
            overruns: 1,
            log_samples: 2,
            log_dropped: 3,
            publish_failures: 4,
            driver_malformed: 5,
            driver_foreign: 6,
            driver_missed: 7,
            driver_timeouts: 8,
        },
    }
}

fn round_trip<M: WireMessage + PartialEq + std::fmt::Debug + Clone>(message: &M, blank: M) {
    let mut frame = Vec::new();
    encode(message, &mut frame);
    let mut back = blank;
    decode_into(&frame, &mut back).unwrap();
    assert_eq!(&back, message);
}

#[test]
fn every_message_comes_back_as_it_was_sent() {
    round_trip(&request(), PlacementRequest::default());
    let mut event = PlanEvent::new(41, PlanEventKind::Aborted);
    event.reason = FailureReason::ExecutorGone.code();
    event.regrasps = 2;
    event.segments = 6;
    event.plan_time_s = 0.031;
    event.duration_s = 12.5;
    event.alternatives = 3;
    event.runner_up_s = [12.9, 14.25, 0.0];
    event.from_hand = 1;
    event.progress = 0.75;
    event.part_goal.translation_m = [0.5, 0.0, 0.01];
    event.text = text("executor arm1 is gone");
    round_trip(&event, PlanEvent::new(0, PlanEventKind::Accepted));
    round_trip(&segment(1), TrajectorySegment::default());
    round_trip(&segment(SEGMENT_CAPACITY), TrajectorySegment::default());
    let mut replacing = segment(5);
    replacing.flags |= crate::SEGMENT_REPLACES_FLAG;
    replacing.replaces_plan_id = 41;
    replacing.replace_at_s = 2.75;
    round_trip(&replacing, TrajectorySegment::default());
    let segment = segment(40);
    round_trip(
        &SegmentAck::rejected(&segment, RejectReason::JointLimit, "J2 past its limit"),
        SegmentAck::accepted(&TrajectorySegment::default()),
    );
    round_trip(
        &ExecutorCommand::new(7, CommandKind::Reset),
        ExecutorCommand::new(0, CommandKind::Stop),
    );
    round_trip(
        &ExecutorCommand::speed(8, 0.3),
        ExecutorCommand::new(0, CommandKind::Stop),
    );
    let ack = CommandAck {
        sequence: 7,
        accepted: 1,
        mode: ExecutorMode::Idle.code(),
        text: text("reset"),
    };
    round_trip(&ack, CommandAck { sequence: 0, ..ack });
    round_trip(&state(), JointState::default());
}

#[test]
fn the_bytes_are_little_endian_whatever_the_host() {
    let mut frame = Vec::new();
    encode(
        &ExecutorCommand::new(0x0102_0304_0506_0708, CommandKind::Resume),
        &mut frame,
    );
    let kind = CommandKind::Resume.code().to_le_bytes();
    let mut expected = b"RGCW".to_vec();
    expected.extend_from_slice(&[WIRE_VERSION, WireKind::ExecutorCommand as u8, 0, 0]);
    expected.extend_from_slice(&[8, 7, 6, 5, 4, 3, 2, 1]);
    expected.extend_from_slice(&kind);
    expected.extend_from_slice(&[0; 4]);
    expected.extend_from_slice(&[0; 8]);
    assert_eq!(frame, expected);
    // A speed override carries its fraction as IEEE-754 bits, little-endian.
    encode(&ExecutorCommand::speed(1, 0.5), &mut frame);
    assert_eq!(frame[frame.len() - 8..], 0.5f64.to_bits().to_le_bytes());
}

#[test]
fn a_segment_sends_only_its_waypoints_and_clears_the_rest() {
    let mut short = Vec::new();
    encode(&segment(2), &mut short);
    let mut long = Vec::new();
    encode(&segment(3), &mut long);
    assert_eq!(long.len() - short.len(), 8 + 48 + 48 + 4 + 8);
    // Decoded over a full segment, the waypoints past the count are zero again.
    let mut into = segment(SEGMENT_CAPACITY);
    decode_into(&short, &mut into).unwrap();
    assert_eq!(into, segment(2));
}

#[test]
fn every_cut_short_frame_is_refused() {
    let mut frame = Vec::new();
    encode(&segment(5), &mut frame);
    let mut into = TrajectorySegment::default();
    for len in 0..frame.len() {
        let error = decode_into(&frame[..len], &mut into).unwrap_err();
        assert!(matches!(error, WireError::Short { .. }), "{len}: {error}");
    }
    frame.push(0);
    assert_eq!(
        decode_into(&frame, &mut into).unwrap_err(),
        WireError::Trailing(1)
    );
}

#[test]
fn a_foreign_header_is_named() {
    let mut frame = Vec::new();
    encode(&state(), &mut frame);
    let mut into = JointState::default();
    let mut bad = frame.clone();
    bad[0] = b'X';
    assert!(matches!(
        decode_into(&bad, &mut into),
        Err(WireError::Magic(_))
    ));
    let mut bad = frame.clone();
    bad[4] = WIRE_VERSION + 1;
    let error = decode_into(&bad, &mut into).unwrap_err();
    assert_eq!(
        error,
        WireError::Version {
            got: WIRE_VERSION + 1
        }
    );
    assert!(error.to_string().contains("same release"), "{error}");
    let mut bad = frame.clone();
    bad[5] = 99;
    assert_eq!(
        decode_into(&bad, &mut into).unwrap_err(),
        WireError::UnknownKind(99)
    );
    let mut bad = frame.clone();
    bad[7] = 1;
    assert_eq!(
        decode_into(&bad, &mut into).unwrap_err(),
        WireError::Reserved([0, 1])
    );
    let mut command = ExecutorCommand::new(0, CommandKind::Stop);
    assert_eq!(
        decode_into(&frame, &mut command).unwrap_err(),
        WireError::OtherKind {
            expected: WireKind::ExecutorCommand,
            got: WireKind::JointState
        }
    );
}

#[test]
fn texts_and_counts_over_capacity_are_refused() {
    let mut frame = Vec::new();
    encode(&request(), &mut frame);
    // The arm name's length field follows the 8-byte request id.
    let at = HEADER_LEN + 8;
    frame[at..at + 2].copy_from_slice(&200u16.to_le_bytes());
    let error = decode_into(&frame, &mut PlacementRequest::default()).unwrap_err();
    assert_eq!(
        error,
        WireError::TextTooLong {
            field: "arm",
            len: 200,
            capacity: crate::ARM_NAME_CAPACITY
        }
    );

    let mut frame = Vec::new();
    encode(&request(), &mut frame);
    frame[at + 2] = 0xff; // the first byte of "arm2"
    assert_eq!(
        decode_into(&frame, &mut PlacementRequest::default()).unwrap_err(),
        WireError::NotUtf8 { field: "arm" }
    );

    let mut frame = Vec::new();
    encode(&segment(1), &mut frame);
    // plan id, then segment index and count, then the waypoint count.
    let at = HEADER_LEN + 16;
    for count in [0u32, SEGMENT_CAPACITY as u32 + 1, u32::MAX] {
        frame[at..at + 4].copy_from_slice(&count.to_le_bytes());
        assert_eq!(
            decode_into(&frame, &mut TrajectorySegment::default()).unwrap_err(),
            WireError::WaypointCount(count)
        );
    }
}

#[test]
fn a_decoded_message_is_validated_as_a_local_one_is() {
    let mut bad = state();
    bad.positions_rad[4] = f64::NAN;
    let mut frame = Vec::new();
    encode(&bad, &mut frame);
    match decode_into(&frame, &mut JointState::default()).unwrap_err() {
        WireError::Invalid(e) => {
            assert_eq!((e.field, e.index), ("positions_rad", Some(4)));
            assert!(matches!(e.problem, MessageProblem::NotFinite(v) if v.is_nan()));
        }
        other => panic!("{other}"),
    }
    let mut bad = request();
    bad.support = 9;
    encode(&bad, &mut frame);
    assert!(matches!(
        decode_into(&frame, &mut PlacementRequest::default()),
        Err(WireError::Invalid(_))
    ));
}

#[test]
fn random_bytes_never_panic_and_are_refused_or_valid() {
    // xorshift64*: reproducible without a dependency.
    let mut seed = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        seed ^= seed >> 12;
        seed ^= seed << 25;
        seed ^= seed >> 27;
        seed.wrapping_mul(0x2545_f491_4f6c_dd1d)
    };
    let mut valid = Vec::new();
    encode(&segment(3), &mut valid);
    let mut into = TrajectorySegment::default();
    let mut state_into = JointState::default();
    for _ in 0..20_000 {
        // Half pure noise, half a valid frame with a few bytes flipped.
        let frame: Vec<u8> = if next() % 2 == 0 {
            let len = (next() % 512) as usize;
            (0..len).map(|_| next() as u8).collect()
        } else {
            let mut f = valid.clone();
            for _ in 0..1 + next() % 4 {
                let i = (next() as usize) % f.len();
                f[i] ^= next() as u8 | 1;
            }
            f
        };
        if decode_into(&frame, &mut into).is_ok() {
            let mut again = Vec::new();
            encode(&into, &mut again);
            assert_eq!(again, frame, "an accepted frame is what encoding gives");
        }
        let _ = decode_into(&frame, &mut state_into);
        let _ = frame_kind(&frame);
    }
}
