//! The executor process over real shared memory: it runs accepted segments, rejects
//! malformed ones with their reason without moving, and leaves nothing behind on SIGTERM.

use std::collections::BTreeSet;
use std::io::Read;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use cell_ipc::services::{self, RequestClient, create_node};
use cell_ipc::{
    AckStatus, ExecutorMode, JointState, RejectReason, SEGMENT_CAPACITY, SegmentAck, ServiceNames,
    TrajectorySegment, Waypoint,
};
use cell_tests::unique_root;

const TIMEOUT: Duration = Duration::from_secs(10);

fn shm_entries() -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for dir in ["/dev/shm", "/tmp/iceoryx2"] {
        for entry in walk(std::path::Path::new(dir)) {
            out.insert(entry);
        }
    }
    out
}

fn walk(dir: &std::path::Path) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for e in entries.flatten() {
        let path = e.path();
        if path.is_dir() {
            out.extend(walk(&path));
        } else {
            out.push(path.display().to_string());
        }
    }
    out
}

fn latest_state(subscriber: &services::StateSubscriber) -> JointState {
    let start = Instant::now();
    loop {
        if let Some(sample) = subscriber.latest().unwrap() {
            let state = *sample.payload();
            state.validate().unwrap();
            return state;
        }
        assert!(start.elapsed() < TIMEOUT, "no JointState");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn send(
    client: &RequestClient<TrajectorySegment, SegmentAck>,
    segment: &TrajectorySegment,
) -> SegmentAck {
    cell_tests::segment_ack(client, segment)
}

/// J1 from `q0` by `delta` in `duration` s, smooth, rest to rest.
fn move_j1(plan: u64, q0: [f64; 6], delta: f64, duration: f64) -> TrajectorySegment {
    let mut s = TrajectorySegment {
        plan_id: plan,
        ..TrajectorySegment::default()
    };
    let n = 41;
    for k in 0..n {
        let u = k as f64 / (n - 1) as f64;
        let mut q = q0;
        q[0] += delta * (1.0 - (std::f64::consts::PI * u).cos()) / 2.0;
        let mut v = [0.0; 6];
        v[0] = delta * std::f64::consts::PI * (std::f64::consts::PI * u).sin() / (2.0 * duration);
        s.waypoints[k] = Waypoint {
            time_from_start_s: u * duration,
            positions_rad: q,
            velocities_rad_s: v,
            ..Waypoint::default()
        };
    }
    s.waypoint_count = n as u32;
    s
}

fn spawn_executor(root: &str) -> Child {
    cell_tests::cell_command("executor")
        .args(["--arm", "arm1", "--root", root])
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn executor")
}

#[test]
fn executes_valid_segments_rejects_malformed_ones_and_cleans_up() {
    let before = shm_entries();
    let root = unique_root("executor");
    let mut executor = spawn_executor(&root);
    {
        let names = ServiceNames::new(&root);
        let node = create_node("executor-test").unwrap();
        let state = services::state_subscriber(&node, &names, "arm1").unwrap();
        let client = services::trajectory_client(&node, &names, "arm1").unwrap();
        let q0 = latest_state(&state).positions_rad;

        let ack = send(&client, &move_j1(1, q0, 0.3, 1.0));
        assert_eq!(
            ack.validate(),
            Ok((AckStatus::Accepted, RejectReason::None)),
            "{}",
            ack.text.to_display()
        );
        std::thread::sleep(Duration::from_millis(1500));
        let moved = latest_state(&state);
        assert!(
            (moved.positions_rad[0] - (q0[0] + 0.3)).abs() < 1e-6,
            "{:?}",
            moved.positions_rad
        );
        assert_eq!(moved.mode, ExecutorMode::Idle.code());
        let here = moved.positions_rad;

        for (segment, expected) in malformed_segments(here) {
            let ack = send(&client, &segment);
            assert_eq!(
                ack.validate(),
                Ok((AckStatus::Rejected, expected)),
                "plan {}: {}",
                segment.plan_id,
                ack.text.to_display()
            );
            assert!(!ack.text.to_display().is_empty());
        }
        std::thread::sleep(Duration::from_millis(200));
        let after = latest_state(&state);
        assert_eq!(
            after.positions_rad, here,
            "a rejected segment moved the arm"
        );
        assert_eq!(after.mode, ExecutorMode::Idle.code());
        assert!(after.tick > 100 && after.timing.nominal_period_s == 0.004);
    }
    let status = Command::new("kill")
        .args(["-TERM", &executor.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success());
    let exit = executor.wait().unwrap();
    let mut stderr = String::new();
    executor
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    assert!(exit.success(), "executor exited with {exit}: {stderr}");
    assert!(stderr.contains("stopped after"), "{stderr}");
    let leaked: Vec<String> = shm_entries()
        .difference(&before)
        .filter(|e| !e.ends_with("global_mgmt"))
        .cloned()
        .collect();
    assert!(leaked.is_empty(), "left behind: {leaked:?}");
}

/// Segments from `here` that the executor must refuse, each with the reason it must give.
fn malformed_segments(here: [f64; 6]) -> Vec<(TrajectorySegment, RejectReason)> {
    let mut nan = move_j1(2, here, 0.2, 1.0);
    nan.waypoints[20].positions_rad[3] = f64::NAN;
    let mut over_limit = move_j1(3, here, 0.2, 1.0);
    over_limit.waypoints[30].positions_rad[1] = 2.5;
    let fast = move_j1(4, here, 2.0, 0.2);
    let mut backwards = move_j1(5, here, 0.2, 1.0);
    backwards.waypoints[10].time_from_start_s = 0.9;
    let mut jump = move_j1(6, here, 0.2, 1.0);
    for w in &mut jump.waypoints[..41] {
        w.positions_rad[2] += 0.3;
    }
    let mut over_capacity = move_j1(7, here, 0.2, 1.0);
    over_capacity.waypoint_count = SEGMENT_CAPACITY as u32 + 1;
    // All knots at one position, the middle one moving at 3.4 rad/s: a swing of J1
    // between accepted knots.
    let mut swing = move_j1(8, here, 0.0, 2.0);
    swing.waypoints[20].velocities_rad_s[0] = 3.4;
    // 0 → 3.4 rad/s within 4 ms.
    let mut kick = move_j1(9, here, 0.0, 1.0);
    kick.segment_count = 2;
    kick.waypoint_count = 2;
    kick.waypoints[1].time_from_start_s = 0.004;
    kick.waypoints[1].velocities_rad_s[0] = 3.4;
    let mut endless = move_j1(10, here, 0.0, 1.0);
    endless.waypoints[40].time_from_start_s = 1e300;
    let mut squeeze = move_j1(11, here, 0.2, 1.0);
    squeeze.waypoints[5].gripper_width_m = -5.0;
    let mut flagged = move_j1(12, here, 0.2, 1.0);
    flagged.flags = 0x80;
    let mut far_part = move_j1(13, here, 0.2, 1.0);
    far_part.flags = cell_ipc::SEGMENT_SETS_PART_POSE_FLAG;
    far_part.part_pose.translation_m = [1e300, 0.0, 0.0];
    vec![
        (nan, RejectReason::NonFinite),
        (over_limit, RejectReason::JointLimit),
        (fast, RejectReason::VelocityLimit),
        (backwards, RejectReason::TimeNotMonotonic),
        (jump, RejectReason::Discontinuous),
        (over_capacity, RejectReason::Capacity),
        (swing, RejectReason::AccelerationLimit),
        (kick, RejectReason::AccelerationLimit),
        (endless, RejectReason::Timing),
        (squeeze, RejectReason::GripperWidth),
        (flagged, RejectReason::UnknownFlags),
        (far_part, RejectReason::PartPose),
    ]
}

#[test]
fn an_unknown_arm_is_refused_with_the_arms_listed() {
    let out = cell_tests::cell_command("executor")
        .args(["--arm", "left"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--arm `left` is not an arm of this cell; arms: arm1"),
        "{stderr}"
    );
}
