//! Segment streaming across processes: moves longer than a segment run through `cell run`
//! without a fault, a late or missing segment ends in a terminal state within a bound,
//! and the planner's watchdog ends a plan its executor stops making progress on.

use std::process::Stdio;
use std::time::{Duration, Instant};

use cell_ipc::services::{self, RequestClient, StateSubscriber, create_node};
use cell_ipc::{
    AckStatus, CommandKind, ExecutorCommand, ExecutorMode, FailureReason, JointState, PlanEvent,
    PlanEventKind, RejectReason, SegmentAck, ServiceNames, TrajectorySegment, Waypoint,
};
use cell_tests::{Terminated, run_to_end, scratch_dir, unique_root};

/// The default cell with `replace` applied to its text, written to a scratch file.
use cell_tests::cell_file;

#[test]
fn moves_longer_than_a_segment_run_end_to_end_in_cell_run() {
    // Fine collision steps and long approaches: the IK points of one straight approach
    // no longer fit in a segment of 256 waypoints, so the planner splits moves mid-motion.
    let cell = cell_file(
        "long-moves",
        &[
            ("collision_step_m = 0.002 ", "collision_step_m = 0.0005"),
            ("approach_distance_m = 0.05 ", "approach_distance_m = 0.2  "),
        ],
    );
    let tasks = scratch_dir("long-moves-tasks").join("tasks.toml");
    std::fs::write(
        &tasks,
        "[[task]]\nname = \"L\"\nobject = \"l\"\nfrom = [0.6, -0.3, 0.3, 0]\nto = [0.65, -0.1, 1.2, 2]\n\n\
         [[task]]\nname = \"cross\"\nobject = \"cross\"\nfrom = [0.35, -0.3, 0.0, 0]\nto = [0.3, -0.05, 0.8, 3]\n",
    )
    .unwrap();
    // How many moves the L's plan has, from the planner's own report.
    let (code, plan, _) = run_to_end(cell_tests::cell_command("planner").args([
        "plan",
        "--config",
        cell.to_str().unwrap(),
        "--object",
        "l",
        "--from",
        "0.6,-0.3,0.3,0",
        "--to",
        "0.65,-0.1,1.2,2",
    ]));
    assert_eq!(code, 0, "{plan}");
    let moves: u32 = plan
        .lines()
        .find_map(|l| l.strip_prefix("motion: "))
        .and_then(|l| l.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .expect("a motion line");
    let (code, stdout, stderr) = run_to_end(cell_tests::cell_command("cell").args([
        "run",
        "--no-log",
        "--config",
        cell.to_str().unwrap(),
        "--tasks",
        tasks.to_str().unwrap(),
        "--root",
        &unique_root("long-moves"),
    ]));
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    assert!(stdout.contains("2 of 2 tasks succeeded"), "{stdout}");
    let segments: u32 = stdout
        .lines()
        .find(|l| l.starts_with("planned    L:"))
        .and_then(|l| l.rsplit(" in ").next())
        .and_then(|l| l.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .expect("the L's planned line");
    assert!(
        segments > moves,
        "{segments} segments for {moves} moves: nothing was split\n{stdout}"
    );
}

const TIMEOUT: Duration = Duration::from_secs(20);

fn latest(state: &StateSubscriber) -> Option<JointState> {
    state.latest().unwrap().map(|s| *s.payload())
}

fn wait_state(
    state: &StateSubscriber,
    what: &str,
    done: impl Fn(&JointState) -> bool,
) -> JointState {
    let start = Instant::now();
    loop {
        if let Some(s) = latest(state)
            && done(&s)
        {
            return s;
        }
        assert!(start.elapsed() < TIMEOUT, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn send(client: &RequestClient<TrajectorySegment, SegmentAck>, s: &TrajectorySegment) {
    let ack = cell_tests::segment_ack(client, s);
    assert_eq!(
        ack.validate().unwrap().0,
        AckStatus::Accepted,
        "{}",
        ack.text.to_display()
    );
}

/// Half `index` (0 or 1) of a 2 s J1 move by `delta` from `q0`: the first half ends at
/// full speed, so the executor must stop on the path if the second is late.
fn half(plan: u64, index: u32, q0: [f64; 6], delta: f64) -> TrajectorySegment {
    let n = 51;
    let mut s = TrajectorySegment {
        plan_id: plan,
        segment_index: index,
        segment_count: 2,
        waypoint_count: n as u32,
        ..TrajectorySegment::default()
    };
    for k in 0..n {
        let t = k as f64 / (n - 1) as f64;
        let u = (t + f64::from(index)) / 2.0;
        let mut q = q0;
        q[0] += delta * (1.0 - (std::f64::consts::PI * u).cos()) / 2.0;
        let mut v = [0.0; 6];
        v[0] = delta * std::f64::consts::PI * (std::f64::consts::PI * u).sin() / 4.0;
        s.waypoints[k] = Waypoint {
            time_from_start_s: t,
            positions_rad: q,
            velocities_rad_s: v,
            ..Waypoint::default()
        };
    }
    s
}

#[test]
fn a_late_segment_resumes_and_a_missing_one_aborts_within_the_underrun_timeout() {
    let cell = cell_file(
        "underrun",
        &[("underrun_timeout_s = 5.0", "underrun_timeout_s = 1.0")],
    );
    let root = unique_root("underrun");
    let executor = cell_tests::cell_command("executor")
        .args(["--arm", "arm1", "--root", &root, "--log-sink", "none"])
        .arg("--config")
        .arg(&cell)
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let _running = Terminated(vec![executor]);
    let names = ServiceNames::new(&root);
    let node = create_node("underrun-test").unwrap();
    let state = services::state_subscriber(&node, &names, "arm1").unwrap();
    let client = services::trajectory_client(&node, &names, "arm1").unwrap();
    let q0 = wait_state(&state, "the executor", |_| true).commanded_positions_rad;

    // Plan 1: the second half comes 1.5 s after the first ended.
    send(&client, &half(1, 0, q0, 0.6));
    let held = wait_state(&state, "the underrun hold", |s| {
        s.mode == ExecutorMode::Holding.code() && s.active_plan_id == 1
    });
    assert_eq!(held.commanded_velocities_rad_s, [0.0; 6]);
    assert!(held.commanded_positions_rad[0] < q0[0] + 0.3 + 1e-9);
    std::thread::sleep(Duration::from_millis(500));
    send(&client, &half(1, 1, q0, 0.6));
    let done = wait_state(&state, "plan 1 done", |s| s.last_completed_plan_id == 1);
    assert!((done.commanded_positions_rad[0] - (q0[0] + 0.6)).abs() < 1e-9);

    // Plan 2: the second half never comes.
    let q1 = done.commanded_positions_rad;
    let sent = Instant::now();
    send(&client, &half(2, 0, q1, -0.6));
    let ended = wait_state(&state, "plan 2's end", |s| s.last_aborted_plan_id == 2);
    let took = sent.elapsed();
    assert_eq!(ended.last_abort, FailureReason::Underrun.code());
    assert_eq!(ended.mode, ExecutorMode::Idle.code());
    // One second of motion, about one of ramping down, one of holding.
    assert!(took < Duration::from_secs(6), "took {took:?}");
}

/// Every event of `pending` until its terminal one; `on_event` sees each as it comes.
fn events_to_the_end(
    pending: &cell_ipc::services::Pending<cell_ipc::PlacementRequest, PlanEvent>,
    mut on_event: impl FnMut(PlanEventKind),
) -> PlanEvent {
    events_to_the_end_with(pending, |e| {
        if let Some(e) = e {
            on_event(e.validate().unwrap().0);
        }
    })
}

/// A client of `root`'s planner and arm1's state, on a node named `name`, once the
/// executor publishes (and half a second more, for the planner to come up).
fn client_of(
    root: &str,
    name: &str,
) -> (
    iceoryx2::node::Node<services::Ipc>,
    RequestClient<cell_ipc::PlacementRequest, PlanEvent>,
    StateSubscriber,
) {
    let names = ServiceNames::new(root);
    let node = create_node(name).unwrap();
    let plans = services::plan_client(&node, &names).unwrap();
    let state = services::state_subscriber(&node, &names, "arm1").unwrap();
    wait_state(&state, "the executor", |_| true);
    std::thread::sleep(Duration::from_millis(500));
    (node, plans, state)
}

#[test]
fn an_operators_long_hold_is_waited_for_and_a_frozen_executor_is_a_stall() {
    let cell = cell_file(
        "stall",
        &[("stall_timeout_s = 10.0", "stall_timeout_s = 1.0")],
    );
    let root = unique_root("stall");
    let spawn = |args: &[&str]| {
        cell_tests::cell_command(args[0])
            .args(&args[1..])
            .args(["--root", &root, "--log-sink", "none", "--config"])
            .arg(&cell)
            .stderr(Stdio::null())
            .spawn()
            .unwrap()
    };
    let running = Terminated(vec![
        spawn(&["executor", "--arm", "arm1"]),
        spawn(&["planner", "serve"]),
    ]);
    let executor_pid = running.0[0].id();
    let (node, plans, state) = client_of(&root, "stall-test");
    let names = ServiceNames::new(&root);
    let commands = services::command_client(&node, &names, "arm1").unwrap();

    // An operator holds the arm for 2.5 s, longer than the stall timeout, then resumes:
    // the hold is on purpose, the plan is not stalled, and it completes.
    let pending = plans
        .send(&cell_tests::l_request(1, "l", 0.4, -0.15))
        .unwrap();
    let mut held: Option<Instant> = None;
    let last = events_to_the_end(&pending, |kind| {
        if kind == PlanEventKind::Executing && held.is_none() {
            let _ = commands
                .send(&ExecutorCommand::new(1, CommandKind::Hold))
                .unwrap();
            held = Some(Instant::now());
        }
        if held.is_some_and(|at| at.elapsed() > Duration::from_millis(2500)) {
            let _ = commands
                .send(&ExecutorCommand::new(2, CommandKind::Resume))
                .unwrap();
            held = Some(Instant::now() + Duration::from_secs(3600));
        }
    });
    let (kind, _) = last.validate().unwrap();
    assert_eq!(kind, PlanEventKind::Done, "{}", last.text.to_display());

    // A frozen executor (SIGSTOP) publishes nothing: after the stall timeout the plan is
    // aborted, and once it runs again the stop the planner sent reaches it.
    let pending = plans
        .send(&cell_tests::l_request(2, "l", 0.4, -0.15))
        .unwrap();
    let mut frozen = false;
    let last = events_to_the_end(&pending, |kind| {
        if kind == PlanEventKind::Executing && !frozen {
            cell_tests::signal_pid(executor_pid, "-STOP");
            frozen = true;
        }
    });
    cell_tests::signal_pid(executor_pid, "-CONT");
    let (kind, reason) = last.validate().unwrap();
    assert_eq!(
        (kind, reason),
        (PlanEventKind::Aborted, FailureReason::ExecutorStalled),
        "{}",
        last.text.to_display()
    );
    assert!(
        last.text.to_display().contains("published nothing"),
        "{}",
        last.text.to_display()
    );
    // Nothing of the abandoned plan is left to run.
    let after = wait_state(&state, "the stop", |s| s.last_aborted_plan_id == 2);
    assert_eq!(after.queued_segments, 0);
    drop(running);
}

#[test]
fn hostile_segments_leave_a_running_executor_where_it_was() {
    // The executor binary's own test covers each refusal; here a flood of them while a
    // plan is open must not disturb it: the plan still completes.
    let root = unique_root("hostile-flood");
    let executor = cell_tests::cell_command("executor")
        .args(["--arm", "arm1", "--root", &root, "--log-sink", "none"])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let _running = Terminated(vec![executor]);
    let names = ServiceNames::new(&root);
    let node = create_node("hostile-flood-test").unwrap();
    let state = services::state_subscriber(&node, &names, "arm1").unwrap();
    let client = services::trajectory_client(&node, &names, "arm1").unwrap();
    let q0 = wait_state(&state, "the executor", |_| true).commanded_positions_rad;
    send(&client, &half(7, 0, q0, 0.4));
    let mut bad = half(8, 0, q0, 0.4);
    bad.waypoints[10].velocities_rad_s[2] = 4.0;
    for _ in 0..50 {
        let pending = client.send(&bad).unwrap();
        let start = Instant::now();
        loop {
            if let Some(ack) = pending.receive().unwrap() {
                assert_eq!(ack.payload().validate().unwrap().0, AckStatus::Rejected);
                break;
            }
            assert!(start.elapsed() < TIMEOUT, "no ack");
            std::thread::sleep(Duration::from_millis(1));
        }
    }
    send(&client, &half(7, 1, q0, 0.4));
    let done = wait_state(&state, "plan 7 done", |s| s.last_completed_plan_id == 7);
    assert!((done.commanded_positions_rad[0] - (q0[0] + 0.4)).abs() < 1e-9);
}

#[test]
fn a_running_plan_is_replaced_over_ipc_and_a_discontinuous_replacement_is_refused() {
    let root = unique_root("replace");
    let running = Terminated(vec![
        cell_tests::cell_command("executor")
            .args(["--arm", "arm1", "--root", &root, "--log-sink", "none"])
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    ]);
    let names = ServiceNames::new(&root);
    let node = create_node("replace-test").unwrap();
    let state = services::state_subscriber(&node, &names, "arm1").unwrap();
    let client = services::trajectory_client(&node, &names, "arm1").unwrap();
    let q0 = wait_state(&state, "the executor", |_| true).positions_rad;
    // Plan 1: J1 by 0.6 rad in 2 s, in two halves.
    let second = half(1, 1, q0, 0.6);
    send(&client, &half(1, 0, q0, 0.6));
    send(&client, &second);
    wait_state(&state, "plan 1 running", |s| s.active_plan_id == 1);

    // From 1.2 s on plan 1's clock (knot 10 of its second half): to J1 = q0 + 0.1 at
    // rest in 1.5 s.
    let knot = second.waypoints[10];
    assert!((knot.time_from_start_s - 0.2).abs() < 1e-12);
    let mut replacement = TrajectorySegment {
        plan_id: 2,
        flags: cell_ipc::SEGMENT_REPLACES_FLAG,
        replaces_plan_id: 1,
        replace_at_s: 1.2,
        waypoint_count: 2,
        ..TrajectorySegment::default()
    };
    replacement.waypoints[0] = Waypoint {
        time_from_start_s: 0.0,
        ..knot
    };
    let mut end = q0;
    end[0] += 0.1;
    replacement.waypoints[1] = Waypoint {
        time_from_start_s: 1.5,
        positions_rad: end,
        ..Waypoint::default()
    };
    let mut off = replacement;
    off.waypoints[0].velocities_rad_s[0] += 0.2;
    let ack = cell_tests::segment_ack(&client, &off);
    let text = ack.text.to_display().to_string();
    assert_eq!(
        ack.validate(),
        Ok((AckStatus::Rejected, RejectReason::Discontinuous)),
        "{text}"
    );
    assert!(text.contains("rad/s"), "{text}");
    // A state from after the refusal (the newest sample may have been read already, so
    // wait for one published since).
    std::thread::sleep(Duration::from_millis(50));
    assert_eq!(
        wait_state(&state, "a state after the refusal", |_| true).active_plan_id,
        1,
        "the old plan runs on"
    );

    send(&client, &replacement);
    let switched = wait_state(&state, "plan 2 running", |s| s.active_plan_id == 2);
    assert_eq!(switched.last_aborted_plan_id, 1);
    assert_eq!(switched.last_abort, FailureReason::Replaced.code());
    let done = wait_state(&state, "plan 2 done", |s| s.last_completed_plan_id == 2);
    assert!((done.commanded_positions_rad[0] - end[0]).abs() < 1e-9);
    // Plan 1's own end (q0 + 0.6) was never reached.
    assert!(done.positions_rad[0] < q0[0] + 0.3);
    drop(running);
}

/// Every event of `pending` until its terminal one; `on_event` sees each, and `None`
/// every 5 ms between them.
fn events_to_the_end_with(
    pending: &cell_ipc::services::Pending<cell_ipc::PlacementRequest, PlanEvent>,
    mut on_event: impl FnMut(Option<&PlanEvent>),
) -> PlanEvent {
    let start = Instant::now();
    loop {
        assert!(start.elapsed() < TIMEOUT * 2, "no terminal event");
        while let Some(e) = pending.receive().unwrap() {
            let e = *e.payload();
            on_event(Some(&e));
            if e.validate().unwrap().0.is_terminal() {
                return e;
            }
        }
        on_event(None);
        std::thread::sleep(Duration::from_millis(5));
    }
}

mod repair;
