//! Faults and holds: a bad or stray measurement, a robot that cannot be commanded, an
//! underrun and the late segment that resumes it.

use super::*;

#[test]
fn a_nan_measurement_faults_with_its_own_reason_and_holds_the_command() {
    let (mut ex, mut sim) = setup();
    submit(&mut ex, move_j1(1, 0, 1, 0.0, 1.0, 2.0)).unwrap();
    run(&mut ex, &mut sim, 100);
    let commanded = ex.command().positions_rad;
    let mut measured = sim.state();
    measured.positions_rad[3] = f64::NAN;
    let command = ex.tick(DT, &measured);
    assert_eq!(ex.mode(), ExecutorMode::Fault);
    let status = ex.status();
    assert_eq!(status.last_abort, FailureReason::InvalidMeasurement);
    assert_eq!(status.last_aborted_plan, 1);
    // The command stays where it was, finite, at rest.
    assert_eq!(command.positions_rad, commanded);
    assert_eq!(command.velocities_rad_s, [0.0; 6]);
    // An infinite velocity is as bad.
    let (mut ex, sim) = setup();
    let mut measured = sim.state();
    measured.velocities_rad_s[0] = f64::INFINITY;
    ex.tick(DT, &measured);
    assert_eq!(ex.status().last_abort, FailureReason::InvalidMeasurement);
}

#[test]
fn a_tracking_error_beyond_tolerance_faults_and_holds() {
    let (mut ex, mut sim) = setup();
    submit(&mut ex, move_j1(1, 0, 1, 0.0, 1.0, 2.0)).unwrap();
    run(&mut ex, &mut sim, 100);
    // The arm is knocked 0.1 rad off its command.
    let mut measured = sim.state();
    measured.positions_rad[1] += 0.1;
    ex.tick(DT, &measured);
    assert_eq!(ex.mode(), ExecutorMode::Fault);
    assert_eq!(ex.status().last_abort, FailureReason::PathTolerance);
    let why = submit(&mut ex, move_j1(2, 0, 1, 0.0, 0.1, 1.0)).unwrap_err();
    assert_eq!(why.reason, RejectReason::NotReady);
    assert!(ex.apply(Order::Resume, &measured).is_err());
    assert_eq!(ex.apply(Order::Reset, &measured), Ok(ExecutorMode::Idle));
}

#[test]
fn a_measurement_a_few_ticks_off_in_time_is_on_the_path_and_a_stuck_one_is_not() {
    let (mut ex, mut sim) = setup();
    submit(&mut ex, move_j1(1, 0, 1, 0.0, 1.0, 2.0)).unwrap();
    run(&mut ex, &mut sim, 250);
    // Mid-move J1 runs near 0.8 rad/s: feedback from three ticks ago is 0.01 rad behind
    // the last command, within the window; the arm is on its path.
    let mut commands = Vec::new();
    for _ in 0..3 {
        let measured = sim.state();
        commands.push(ex.tick(DT, &measured));
        sim.cycle(commands.last().unwrap(), DT);
    }
    let mut late = sim.state();
    late.positions_rad = commands[0].positions_rad;
    ex.tick(DT, &late);
    assert_eq!(ex.mode(), ExecutorMode::Executing);
    // An arm that stopped there falls off the window's end within a few ticks.
    let mut stuck_for = 0;
    while ex.mode() != ExecutorMode::Fault {
        ex.tick(DT, &late);
        stuck_for += 1;
        assert!(stuck_for < 200, "a stuck arm never faulted");
    }
    assert_eq!(ex.status().last_abort, FailureReason::PathTolerance);
}

#[test]
fn a_robot_that_cannot_be_commanded_faults_with_its_reason_and_refuses_reset_until_back() {
    for (health, reason) in [
        (DriverHealth::Silent, FailureReason::RobotSilent),
        (DriverHealth::MotorsOff, FailureReason::MotorsOff),
        (DriverHealth::EgmNotRunning, FailureReason::EgmNotRunning),
        (DriverHealth::RapidStopped, FailureReason::RapidStopped),
    ] {
        let (mut ex, mut sim) = setup();
        submit(&mut ex, move_j1(1, 0, 1, 0.0, 1.0, 2.0)).unwrap();
        run(&mut ex, &mut sim, 100);
        let mut measured = sim.state();
        let before = ex.tick(DT, &measured);
        measured.health = health;
        // A silent robot sends nothing: its last values are all there is.
        measured.fresh = health != DriverHealth::Silent;
        let held = ex.tick(DT, &measured);
        assert_eq!(ex.mode(), ExecutorMode::Fault);
        assert_eq!(
            (ex.status().last_abort, ex.status().last_aborted_plan),
            (reason, 1)
        );
        assert_eq!(held.velocities_rad_s, [0.0; 6]);
        if measured.fresh {
            // A robot that reports itself unable is held where it says it stands.
            assert_eq!(held.positions_rad, measured.positions_rad);
        } else {
            // Silence: held where it was last told to be (it may still hear), not moving on.
            assert_eq!(held.positions_rad, before.positions_rad);
            assert_ne!(held.positions_rad, measured.positions_rad);
        }
        assert_eq!(
            ex.apply(Order::Reset, &measured),
            Err(CommandRefusal::RobotNotReady(reason))
        );
        // The controller comes back elsewhere (restarted where its arm stood, or stopped
        // short of the commands it missed): the hold moves to it, and the arm with it
        // goes nowhere before the reset.
        measured.health = DriverHealth::Ready;
        measured.fresh = true;
        measured.positions_rad[0] -= 0.3;
        for _ in 0..5 {
            let hold = ex.tick(DT, &measured);
            assert_eq!(hold.positions_rad, measured.positions_rad);
            assert_eq!(hold.velocities_rad_s, [0.0; 6]);
        }
        assert_eq!(ex.apply(Order::Reset, &measured), Ok(ExecutorMode::Idle));
        assert_eq!(ex.command().positions_rad, measured.positions_rad);
    }
}

#[test]
fn a_fault_of_the_executors_own_holds_where_it_faulted_when_the_robot_moves_on() {
    // Off its path: the hold is the measured position then, and stays there (the robot is
    // commanded to it), unlike a fault of the robot's own.
    let (mut ex, mut sim) = setup();
    submit(&mut ex, move_j1(1, 0, 1, 0.0, 1.0, 2.0)).unwrap();
    run(&mut ex, &mut sim, 100);
    let mut measured = sim.state();
    measured.positions_rad[0] += 0.2;
    ex.tick(DT, &measured);
    assert_eq!(ex.status().last_abort, FailureReason::PathTolerance);
    let hold = ex.command().positions_rad;
    measured.positions_rad[0] += 0.1;
    assert_eq!(ex.tick(DT, &measured).positions_rad, hold);
}

#[test]
fn an_underrun_stops_and_holds() {
    let (mut ex, mut sim) = setup();
    // Segment 0 of 2 arrives; segment 1 never does.
    submit(&mut ex, move_j1(1, 0, 2, 0.0, 0.4, 1.0)).unwrap();
    run(&mut ex, &mut sim, 400);
    assert_eq!(ex.mode(), ExecutorMode::Holding);
    assert!((sim.state().positions_rad[0] - 0.4).abs() < 1e-9);
    // Past the underrun timeout the plan is aborted with its reason; the arm stays.
    let timeout_ticks = (CellConfig::default().executor.underrun_timeout_s / DT) as usize;
    run(&mut ex, &mut sim, timeout_ticks + 2);
    let status = ex.status();
    assert_eq!(status.mode, ExecutorMode::Idle);
    assert_eq!(
        (status.last_abort, status.last_aborted_plan),
        (FailureReason::Underrun, 1)
    );
    assert!((sim.state().positions_rad[0] - 0.4).abs() < 1e-9);
    // Ready for the next plan.
    submit(&mut ex, move_j1(2, 0, 1, 0.4, -0.4, 1.0)).unwrap();
    run(&mut ex, &mut sim, 300);
    assert_eq!(ex.status().last_done_plan, 2);
}

#[test]
fn a_late_segment_resumes_the_held_plan() {
    let (mut ex, mut sim) = setup();
    submit(&mut ex, move_j1(1, 0, 2, 0.0, 0.4, 1.0)).unwrap();
    run(&mut ex, &mut sim, 500);
    assert_eq!(ex.mode(), ExecutorMode::Holding);
    submit(&mut ex, move_j1(1, 1, 2, 0.4, 0.3, 1.0)).unwrap();
    run(&mut ex, &mut sim, 400);
    let status = ex.status();
    assert_eq!(
        (status.mode, status.last_done_plan),
        (ExecutorMode::Idle, 1)
    );
    assert!((sim.state().positions_rad[0] - 0.7).abs() < 1e-9);
}
