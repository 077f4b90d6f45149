//! The control logic tick by tick against the simulated driver.

use cell_config::GripperConfig;
use cell_config::robot::{GripperModel, RobotModel};
use cell_ipc::{RejectReason, Waypoint};
use nalgebra::Isometry3;

use super::*;
use crate::driver::{RobotDriver, SimDriver};

const DT: f64 = 0.004;
const HOME: Joints = [0.0, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0];

fn setup() -> (Executor, SimDriver) {
    let robot = RobotModel::builtin().unwrap();
    let limits = JointLimits {
        lower_rad: robot.lower_limits(),
        upper_rad: robot.upper_limits(),
        velocity_rad_s: robot.velocity_limits(),
    };
    let sim = SimDriver::new(
        robot,
        GripperModel::new(GripperConfig::default()),
        Isometry3::identity(),
        HOME,
    );
    let settings = ExecutorSettings {
        path_tolerance_rad: 0.05,
        continuity_tolerance_rad: 0.01,
        stop_deceleration_rad_s2: [7.0, 7.0, 9.0, 12.5, 12.5, 15.7],
        time_scale_rate: 1.0,
        stroke_m: 0.085,
        queue_capacity: 8,
    };
    (Executor::new(settings, limits, &sim.state()), sim)
}

/// J1 from HOME by `delta` over `duration` seconds, rest to rest, smooth (cosine).
fn move_j1(
    plan: u64,
    index: u32,
    count: u32,
    from: f64,
    delta: f64,
    duration: f64,
) -> Box<TrajectorySegment> {
    let mut s = Box::new(TrajectorySegment {
        plan_id: plan,
        segment_index: index,
        segment_count: count,
        ..TrajectorySegment::default()
    });
    let n = 51;
    for k in 0..n {
        let u = k as f64 / (n - 1) as f64;
        let mut q = HOME;
        q[0] = from + delta * (1.0 - (std::f64::consts::PI * u).cos()) / 2.0;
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

fn run(executor: &mut Executor, sim: &mut SimDriver, ticks: usize) {
    for _ in 0..ticks {
        let measured = sim.state();
        let command = executor.tick(DT, &measured);
        if let Some(part) = executor.take_part_to_place() {
            sim.place_part(part);
        }
        sim.cycle(&command, DT);
    }
}

#[test]
fn an_accepted_segment_runs_to_its_end() {
    let (mut ex, mut sim) = setup();
    ex.submit(move_j1(1, 0, 1, 0.0, 0.5, 1.0)).unwrap();
    run(&mut ex, &mut sim, 20);
    assert_eq!(ex.mode(), ExecutorMode::Executing);
    run(&mut ex, &mut sim, 300);
    assert_eq!(ex.mode(), ExecutorMode::Idle);
    assert!((sim.state().positions_rad[0] - 0.5).abs() < 1e-9);
    assert_eq!((ex.status().plans_done, ex.status().last_done_plan), (1, 1));
}

#[test]
fn a_rejected_segment_changes_nothing() {
    let (mut ex, mut sim) = setup();
    let mut bad = move_j1(1, 0, 1, 0.0, 0.5, 1.0);
    bad.waypoints[10].positions_rad[2] = f64::NAN;
    let (why, _) = ex.submit(bad).unwrap_err();
    assert_eq!(why.reason, RejectReason::NonFinite);
    let before = sim.state().positions_rad;
    run(&mut ex, &mut sim, 100);
    assert_eq!(sim.state().positions_rad, before);
    assert_eq!(ex.status().queued, 0);
    // A segment that does not start where the arm is, too.
    let (why, _) = ex.submit(move_j1(2, 0, 1, 0.3, 0.5, 1.0)).unwrap_err();
    assert_eq!(why.reason, RejectReason::Discontinuous);
}

#[test]
fn hold_stops_on_the_path_and_resume_finishes() {
    let (mut ex, mut sim) = setup();
    ex.submit(move_j1(1, 0, 1, 0.0, 1.0, 2.0)).unwrap();
    run(&mut ex, &mut sim, 200);
    ex.apply(CommandKind::Hold, &sim.state()).unwrap();
    run(&mut ex, &mut sim, 400);
    assert_eq!(ex.mode(), ExecutorMode::Holding);
    let held = sim.state().positions_rad;
    assert!(held[0] > 0.1 && held[0] < 1.0, "{held:?}");
    // On the path: only J1 moved.
    assert!(
        held[1..]
            .iter()
            .zip(&HOME[1..])
            .all(|(a, b)| (a - b).abs() < 1e-12)
    );
    run(&mut ex, &mut sim, 50);
    assert_eq!(sim.state().positions_rad, held, "moved while holding");
    ex.apply(CommandKind::Resume, &sim.state()).unwrap();
    run(&mut ex, &mut sim, 1000);
    assert_eq!(ex.mode(), ExecutorMode::Idle);
    assert!((sim.state().positions_rad[0] - 1.0).abs() < 1e-9);
}

#[test]
fn stop_decelerates_and_drops_the_queue() {
    let (mut ex, mut sim) = setup();
    ex.submit(move_j1(1, 0, 2, 0.0, 1.0, 2.0)).unwrap();
    ex.submit(move_j1(1, 1, 2, 1.0, -1.0, 2.0)).unwrap();
    run(&mut ex, &mut sim, 200);
    ex.apply(CommandKind::Stop, &sim.state()).unwrap();
    run(&mut ex, &mut sim, 400);
    let status = ex.status();
    assert_eq!(status.mode, ExecutorMode::Holding);
    assert_eq!(status.queued, 0);
    assert_eq!(status.last_abort, FailureReason::Stopped);
    assert_eq!(status.plans_done, 0);
}

#[test]
fn a_tracking_error_beyond_tolerance_faults_and_holds() {
    let (mut ex, mut sim) = setup();
    ex.submit(move_j1(1, 0, 1, 0.0, 1.0, 2.0)).unwrap();
    run(&mut ex, &mut sim, 100);
    // The arm is knocked 0.1 rad off its command.
    let mut measured = sim.state();
    measured.positions_rad[1] += 0.1;
    ex.tick(DT, &measured);
    assert_eq!(ex.mode(), ExecutorMode::Fault);
    assert_eq!(ex.status().last_abort, FailureReason::PathTolerance);
    let (why, _) = ex.submit(move_j1(2, 0, 1, 0.0, 0.1, 1.0)).unwrap_err();
    assert_eq!(why.reason, RejectReason::NotReady);
    assert!(ex.apply(CommandKind::Resume, &measured).is_err());
    assert_eq!(
        ex.apply(CommandKind::Reset, &measured),
        Ok(ExecutorMode::Idle)
    );
}

#[test]
fn an_underrun_stops_and_holds() {
    let (mut ex, mut sim) = setup();
    // Segment 0 of 2 arrives; segment 1 never does.
    ex.submit(move_j1(1, 0, 2, 0.0, 0.4, 1.0)).unwrap();
    run(&mut ex, &mut sim, 400);
    assert_eq!(ex.mode(), ExecutorMode::Holding);
    assert!((sim.state().positions_rad[0] - 0.4).abs() < 1e-9);
}

#[test]
fn gripper_commands_take_effect_at_their_waypoints() {
    let (mut ex, mut sim) = setup();
    let mut s = move_j1(1, 0, 1, 0.0, 0.2, 1.0);
    s.waypoints[0].gripper = GripperCommand::Open.code();
    s.waypoints[0].gripper_width_m = 0.05;
    s.waypoints[50].gripper = GripperCommand::Close.code();
    s.waypoints[50].gripper_width_m = 0.02;
    ex.submit(s).unwrap();
    run(&mut ex, &mut sim, 100);
    assert_eq!(
        ex.command().gripper,
        GripperTarget {
            width_m: 0.05,
            close: false
        }
    );
    run(&mut ex, &mut sim, 200);
    assert!(ex.command().gripper.close);
}
