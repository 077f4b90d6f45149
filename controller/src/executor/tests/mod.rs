//! The control logic tick by tick against the simulated driver.

use cell_config::{CellConfig, GripperConfig};
use cell_ipc::{GripperCommand, RejectReason, Waypoint};
use cell_robot::{GripperModel, RobotModel};
use nalgebra::Isometry3;

use super::*;
use crate::driver::hand::{ExactHand, Hand};
use crate::driver::{DriverHealth, RobotDriver, SimDriver};
use crate::trajectory::{MotionLimits, Rejection, check_segment};

const DT: f64 = 0.004;
const HOME: Joints = [0.0, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0];

mod faults;
mod limits;
mod origin;
mod streaming;

/// The default cell's executor settings and a simulated arm at HOME.
fn setup() -> (Executor, SimDriver) {
    let config = CellConfig::default();
    let robot = RobotModel::builtin().unwrap();
    let mut settings = setup::executor_settings(&config, &robot);
    settings.queue_capacity = 8;
    let sim = SimDriver::new(
        robot,
        Hand::exact(ExactHand::new(GripperModel::new(GripperConfig::default()))),
        Isometry3::identity(),
        HOME,
    );
    (Executor::new(settings, &sim.state()), sim)
}

/// The default cell's limits for an arm at the origin.
fn limits() -> MotionLimits {
    let config = CellConfig::default();
    let robot = RobotModel::builtin().unwrap();
    let gripper = GripperModel::new(config.gripper.clone());
    setup::motion_limits(&config, &robot, &gripper, &Isometry3::identity())
}

/// What the IPC thread and the control thread together do with a segment.
fn submit(ex: &mut Executor, segment: Box<TrajectorySegment>) -> Result<(), Rejection> {
    check_segment(&segment, &limits())?;
    ex.submit(segment).map_err(|(why, _)| why)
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
            sim.place_part(&part);
        }
        sim.cycle(&command, DT);
    }
}

#[test]
fn an_accepted_segment_runs_to_its_end() {
    let (mut ex, mut sim) = setup();
    submit(&mut ex, move_j1(1, 0, 1, 0.0, 0.5, 1.0)).unwrap();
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
    let why = submit(&mut ex, bad).unwrap_err();
    assert_eq!(why.reason, RejectReason::NonFinite);
    let before = sim.state().positions_rad;
    run(&mut ex, &mut sim, 100);
    assert_eq!(sim.state().positions_rad, before);
    assert_eq!(ex.status().queued, 0);
    // A segment that does not start where the arm is, too.
    let why = submit(&mut ex, move_j1(2, 0, 1, 0.3, 0.5, 1.0)).unwrap_err();
    assert_eq!(why.reason, RejectReason::Discontinuous);
}

#[test]
fn hold_stops_on_the_path_and_resume_finishes() {
    let (mut ex, mut sim) = setup();
    submit(&mut ex, move_j1(1, 0, 1, 0.0, 1.0, 2.0)).unwrap();
    run(&mut ex, &mut sim, 200);
    ex.apply(Order::Hold, &sim.state()).unwrap();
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
    ex.apply(Order::Resume, &sim.state()).unwrap();
    run(&mut ex, &mut sim, 1000);
    assert_eq!(ex.mode(), ExecutorMode::Idle);
    assert!((sim.state().positions_rad[0] - 1.0).abs() < 1e-9);
}

#[test]
fn stop_decelerates_and_drops_the_queue() {
    let (mut ex, mut sim) = setup();
    submit(&mut ex, move_j1(1, 0, 2, 0.0, 1.0, 2.0)).unwrap();
    submit(&mut ex, move_j1(1, 1, 2, 1.0, -1.0, 2.0)).unwrap();
    run(&mut ex, &mut sim, 200);
    ex.apply(Order::Stop, &sim.state()).unwrap();
    run(&mut ex, &mut sim, 400);
    let status = ex.status();
    assert_eq!(status.mode, ExecutorMode::Holding);
    assert_eq!(status.queued, 0);
    assert_eq!(status.last_abort, FailureReason::Stopped);
    assert_eq!(status.last_aborted_plan, 1);
    assert_eq!(status.plans_done, 0);
    // A stopped executor takes nothing until it is reset or resumed: a segment queued
    // now would wait unseen.
    assert_eq!(ex.tick(DT, &sim.state()).velocities_rad_s, [0.0; 6]);
    let here = ex.command().positions_rad[0];
    let why = submit(&mut ex, move_j1(2, 0, 1, here, 0.1, 1.0)).unwrap_err();
    assert_eq!(why.reason, RejectReason::NotReady);
    ex.apply(Order::Reset, &sim.state()).unwrap();
    submit(&mut ex, move_j1(2, 0, 1, here, 0.1, 1.0)).unwrap();
}

#[test]
fn gripper_commands_take_effect_at_their_waypoints() {
    let (mut ex, mut sim) = setup();
    let mut s = move_j1(1, 0, 1, 0.0, 0.2, 1.0);
    s.waypoints[0].gripper = GripperCommand::Open.code();
    s.waypoints[0].gripper_width_m = 0.05;
    s.waypoints[50].gripper = GripperCommand::Close.code();
    s.waypoints[50].gripper_width_m = 0.02;
    submit(&mut ex, s).unwrap();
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

/// A smooth rest-to-rest motion of all six joints over `duration_s`, sampled at `n`
/// knots: joint j moves by `amplitude[j]·(1 − cos(k_j·π·t/T))` from HOME, so it starts and
/// ends at rest; J1 (k = 1) only ever moves forward.
fn smooth_motion(duration_s: f64, n: usize, amplitude: [f64; 6]) -> Vec<Waypoint> {
    const K: [f64; 6] = [1.0, 2.0, 3.0, 2.0, 1.0, 2.0];
    (0..n)
        .map(|i| {
            let t = duration_s * i as f64 / (n - 1) as f64;
            let mut q = HOME;
            let mut v = [0.0; 6];
            for j in 0..6 {
                let w = K[j] * std::f64::consts::PI / duration_s;
                q[j] += amplitude[j] * (1.0 - (w * t).cos());
                v[j] = amplitude[j] * w * (w * t).sin();
            }
            Waypoint {
                time_from_start_s: t,
                positions_rad: q,
                velocities_rad_s: v,
                ..Waypoint::default()
            }
        })
        .collect()
}

/// `waypoints` as plan `plan` in segments of the given lengths (in waypoints), each
/// starting at the previous one's last waypoint, as the planner splits long moves.
fn split(plan: u64, waypoints: &[Waypoint], lengths: &[usize]) -> Vec<Box<TrajectorySegment>> {
    cell_ipc::split_into_segments(plan, waypoints, |k| lengths.get(k).copied())
}

/// The measurement of an arm that follows its command exactly.
fn following(command: &DriverCommand) -> DriverState {
    DriverState {
        positions_rad: command.positions_rad,
        velocities_rad_s: command.velocities_rad_s,
        gripper_width_m: command.gripper.width_m,
        part_pose: None,
        part_attached: false,
        part_rest_s: f64::INFINITY,
        hand_collisions: 0,
        health: crate::driver::DriverHealth::Ready,
        gripper: crate::driver::GripperHealth::Ready,
        jaw_contact_width_m: -1.0,
        converged: None,
        fresh: true,
    }
}

#[test]
fn a_speed_override_slows_the_clock_and_zero_holds_on_the_path() {
    let (mut ex, mut sim) = setup();
    submit(&mut ex, move_j1(1, 0, 1, 0.0, 1.0, 2.0)).unwrap();
    run(&mut ex, &mut sim, 100);
    let full = ex.command().velocities_rad_s[0];
    ex.apply(Order::Speed(0.3), &sim.state()).unwrap();
    run(&mut ex, &mut sim, 50);
    let status = ex.status();
    assert_eq!((status.speed_fraction, status.time_scale), (0.3, 0.3));
    // 30 % of the planned speed at this point of the path.
    let t = ex.active.as_ref().unwrap().t;
    let (_, planned, _) =
        crate::trajectory::sample(ex.active.as_ref().unwrap().segment.waypoints(), t);
    assert!((ex.command().velocities_rad_s[0] - 0.3 * planned[0]).abs() < 1e-12);
    assert!(ex.command().velocities_rad_s[0] < full);
    // 0 %: the arm stands on its path, still executing the plan.
    ex.apply(Order::Speed(0.0), &sim.state()).unwrap();
    run(&mut ex, &mut sim, 50);
    let held = sim.state().positions_rad;
    run(&mut ex, &mut sim, 100);
    assert_eq!(sim.state().positions_rad, held);
    assert_eq!(ex.mode(), ExecutorMode::Executing);
    assert!(ex.status().operator_hold);
    // Back to 100 %: the plan finishes where it was going.
    ex.apply(Order::Speed(1.0), &sim.state()).unwrap();
    run(&mut ex, &mut sim, 600);
    assert_eq!(ex.status().last_done_plan, 1);
    assert!((sim.state().positions_rad[0] - 1.0).abs() < 1e-9);
}

#[test]
fn a_plan_is_done_only_once_the_arm_arrives_and_a_held_back_joint_fails_the_goal() {
    // Healthy: done, at the goal.
    let (mut ex, mut sim) = setup();
    submit(&mut ex, move_j1(1, 0, 1, 0.0, 0.5, 1.0)).unwrap();
    run(&mut ex, &mut sim, 300);
    assert_eq!(ex.status().last_done_plan, 1);
    // J1 held back 0.02 rad: within the path tolerance all the way, short of the goal
    // tolerance at the end.
    let (mut ex, mut sim) = setup();
    sim.hold_back(0, 0.02);
    submit(&mut ex, move_j1(1, 0, 1, 0.0, 0.5, 1.0)).unwrap();
    run(&mut ex, &mut sim, 260);
    let waiting = ex.status();
    assert_eq!(waiting.last_done_plan, 0, "done before the arm arrived");
    assert_eq!(waiting.last_abort, FailureReason::None);
    run(&mut ex, &mut sim, 300);
    let status = ex.status();
    assert_eq!(status.last_done_plan, 0);
    assert_eq!(status.last_abort, FailureReason::GoalToleranceViolated);
    assert_eq!(status.last_aborted_plan, 1);
    assert_eq!(status.abort_joint, 1);
    assert!((status.abort_error - 0.02).abs() < 1e-6, "{status:?}");
    // The next plan runs.
    assert_eq!(ex.mode(), ExecutorMode::Idle);
    submit(&mut ex, move_j1(2, 0, 1, 0.5, -0.5, 1.0)).unwrap();
}

#[test]
fn a_path_tolerance_fault_names_the_joint_that_strayed() {
    let (mut ex, mut sim) = setup();
    sim.hold_back(3, 0.2);
    let mut segment = move_j1(1, 0, 1, 0.0, 0.5, 1.0);
    // J4 moves too, so its held-back servo falls behind.
    for w in segment
        .waypoints
        .iter_mut()
        .take(segment.waypoint_count as usize)
    {
        w.positions_rad[3] = w.positions_rad[0];
        w.velocities_rad_s[3] = w.velocities_rad_s[0];
    }
    submit(&mut ex, segment).unwrap();
    run(&mut ex, &mut sim, 300);
    let status = ex.status();
    assert_eq!(status.last_abort, FailureReason::PathTolerance);
    assert_eq!(status.abort_joint, 4);
    assert!(
        status.abort_error > 0.05 && status.abort_error < 0.06,
        "{status:?}"
    );
}

/// A new plan `plan` that replaces plan 1 from `at_s`: from `q, qd` to J1 = `to` at rest
/// over `duration` s (one cubic).
fn replacement(
    plan: u64,
    at_s: f64,
    q: Joints,
    qd: Joints,
    to: f64,
    duration: f64,
) -> Box<TrajectorySegment> {
    let mut s = Box::new(TrajectorySegment {
        plan_id: plan,
        flags: cell_ipc::SEGMENT_REPLACES_FLAG,
        replaces_plan_id: 1,
        replace_at_s: at_s,
        waypoint_count: 2,
        ..TrajectorySegment::default()
    });
    s.waypoints[0] = Waypoint {
        positions_rad: q,
        velocities_rad_s: qd,
        ..Waypoint::default()
    };
    let mut end = q;
    end[0] = to;
    s.waypoints[1] = Waypoint {
        time_from_start_s: duration,
        positions_rad: end,
        ..Waypoint::default()
    };
    s
}

#[test]
fn a_replacement_takes_over_at_its_time_and_one_that_cannot_be_continuous_is_refused() {
    let (mut ex, mut sim) = setup();
    let old = move_j1(1, 0, 1, 0.0, 1.0, 2.0);
    let old_path = old.waypoints().to_vec();
    submit(&mut ex, old).unwrap();
    run(&mut ex, &mut sim, 100);
    let at = 1.0;
    let (q, qd, _) = crate::trajectory::sample(&old_path, at);

    // Refused, each with its reason, while the old plan runs on.
    let mut off = replacement(2, at, q, qd, 0.2, 1.5);
    off.waypoints[0].positions_rad[0] += 0.05;
    let why = submit(&mut ex, off).unwrap_err();
    assert_eq!(why.reason, RejectReason::Discontinuous, "{why}");
    let mut slower = replacement(2, at, q, qd, 0.2, 1.5);
    slower.waypoints[0].velocities_rad_s[0] *= 0.5;
    let why = submit(&mut ex, slower).unwrap_err();
    assert_eq!(why.reason, RejectReason::Discontinuous, "{why}");
    let why = submit(&mut ex, replacement(2, 0.2, q, qd, 0.2, 1.5)).unwrap_err();
    assert_eq!(why.reason, RejectReason::Replacement);
    assert!(why.to_string().contains("already at 0.40"), "{why}");
    let why = submit(&mut ex, replacement(2, 2.5, q, qd, 0.2, 1.5)).unwrap_err();
    assert!(why.to_string().contains("motion ends at 2.000 s"), "{why}");
    let mut other = replacement(2, at, q, qd, 0.2, 1.5);
    other.replaces_plan_id = 9;
    let why = submit(&mut ex, other).unwrap_err();
    assert!(why.to_string().contains("plan 1 is running"), "{why}");
    assert_eq!(ex.status().plan_id, 1);
    assert_eq!(ex.status().last_abort, FailureReason::None);

    // Accepted: the old path until 1.0 s, the new one from there, to 1e-9 rad.
    let new = replacement(2, at, q, qd, 0.2, 1.5);
    let new_path = new.waypoints().to_vec();
    submit(&mut ex, new).unwrap();
    let mut worst: f64 = 0.0;
    let mut switched = false;
    for k in 101..=((at + 1.5) / DT) as usize {
        run(&mut ex, &mut sim, 1);
        let clock = k as f64 * DT;
        let expected = if clock < at - 1e-9 {
            crate::trajectory::sample(&old_path, clock).0
        } else {
            switched = true;
            crate::trajectory::sample(&new_path, clock - at).0
        };
        for (commanded, planned) in ex.command().positions_rad.iter().zip(expected) {
            worst = worst.max((commanded - planned).abs());
        }
    }
    assert!(switched);
    assert!(worst < 1e-9, "{worst:e} rad off the planned paths");
    run(&mut ex, &mut sim, 5);
    let status = ex.status();
    assert_eq!(status.last_abort, FailureReason::Replaced);
    assert_eq!(status.last_aborted_plan, 1);
    assert_eq!(status.last_done_plan, 2);
    assert!((sim.state().positions_rad[0] - 0.2).abs() < 1e-9);
}

#[test]
fn replacement_fields_must_fit_the_flag() {
    let (q, qd) = (HOME, [0.0; 6]);
    let mut s = replacement(2, 1.0, q, qd, 0.2, 1.5);
    s.replaces_plan_id = 2;
    let why = check_segment(&s, &limits()).unwrap_err();
    assert_eq!(why.reason, RejectReason::Malformed);
    let mut s = replacement(2, 1.0, q, qd, 0.2, 1.5);
    s.flags = 0;
    let why = check_segment(&s, &limits()).unwrap_err();
    assert!(
        why.to_string().contains("without the replaces flag"),
        "{why}"
    );
    let mut s = replacement(2, f64::NAN, q, qd, 0.2, 1.5);
    s.segment_index = 0;
    assert!(check_segment(&s, &limits()).is_err());
}

#[test]
fn an_operators_stop_stands_until_lifted_and_a_reset_never_stops_a_moving_arm_dead() {
    for (order, operator) in [(Order::Stop, true), (Order::CellStop, false)] {
        let (mut ex, mut sim) = setup();
        submit(&mut ex, move_j1(1, 0, 1, 0.0, 1.0, 2.0)).unwrap();
        run(&mut ex, &mut sim, 100);
        // Moving: a reset would stop the arm dead; refused, the plan runs on.
        assert_eq!(
            ex.apply(Order::Reset, &sim.state()),
            Err(CommandRefusal::Moving(ExecutorMode::Executing))
        );
        assert_eq!(ex.status().plan_id, 1);
        ex.apply(order, &sim.state()).unwrap();
        run(&mut ex, &mut sim, 300);
        assert_eq!(ex.mode(), ExecutorMode::Holding);
        // The planner goes on by itself only after a stop the cell sent.
        assert_eq!(ex.status().operator_hold, operator, "{order:?}");
        assert_eq!(ex.apply(Order::Reset, &sim.state()), Ok(ExecutorMode::Idle));
        assert!(!ex.status().operator_hold);
    }
}
