//! The operator's commands on a running cell (`cell run`, real processes): `cell hold
//! arm1` holds the arm on its path and `cell resume arm1` finishes the task; `cell stop
//! arm1` ends the running task `stopped` and the next task waits for `cell reset arm1`;
//! with no cell running the commands say so and fail; `cell speed arm1 30` slows the
//! running task within the joints' limits and `cell speed arm1 100` brings it back.

use std::time::{Duration, Instant};

use cell_ipc::services::{self, create_node};
use cell_ipc::{ExecutorMode, ServiceNames};
use cell_tests::unique_root;

use cell_tests::run::{Run, cell, sample_states};

#[test]
fn with_no_cell_running_the_commands_say_so_and_fail() {
    let root = unique_root("operator-none");
    for command in [
        &["stop", "arm1"][..],
        &["hold", "arm1"],
        &["resume", "arm1"],
        &["reset", "arm1"],
        &["speed", "arm1", "50"],
    ] {
        let (code, text) = cell(&[command, &["--root", &root]].concat());
        assert_eq!(code, 1, "{text}");
        assert!(text.contains("no executor runs arm `arm1`"), "{text}");
    }
    let (code, text) = cell(&["speed", "arm1", "130", "--root", &root]);
    assert_eq!(code, 1, "{text}");
    assert!(
        text.contains("PERCENT must be a number from 0 to 100"),
        "{text}"
    );
    let (code, text) = cell(&["hold", "arm7", "--root", &root]);
    assert_eq!(code, 1, "{text}");
    assert!(text.contains("`arm7` is not an arm of this cell"), "{text}");
}

#[test]
fn hold_and_resume_finish_the_task_and_stop_then_reset_lets_the_next_one_run() {
    let mut run = Run::start("operator");
    let root = run.root.clone();
    run.wait_for("executing  lid flip");
    // Only now: a node on the root before `cell run` starts would be a cell it refuses.
    let names = ServiceNames::new(&root);
    let node = create_node(&names.node("operator-test")).unwrap();
    let states = services::state_subscriber(&node, &names, "arm1").unwrap();
    let latest = || cell_tests::newest_state(&states);
    std::thread::sleep(Duration::from_millis(800));
    let (code, text) = cell(&["hold", "arm1", "--root", &root]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("arm1: Hold taken (stands within"), "{text}");
    assert!(text.contains("; Executing ->"), "{text}");
    // Held on the path: the clock ramps down, then the arm stands still.
    let start = Instant::now();
    let held = loop {
        let s = latest();
        if ExecutorMode::try_from(s.mode).ok() == Some(ExecutorMode::Holding) {
            break s;
        }
        assert!(start.elapsed() < Duration::from_secs(3), "not holding");
    };
    std::thread::sleep(Duration::from_millis(500));
    let still = latest();
    let moved = (0..6)
        .map(|j| (still.commanded_positions_rad[j] - held.commanded_positions_rad[j]).abs())
        .fold(0.0, f64::max);
    assert!(moved < 1e-9, "the held arm's command moved {moved} rad");
    assert_eq!(still.active_plan_id, held.active_plan_id);
    let (code, text) = cell(&["resume", "arm1", "--root", &root]);
    assert_eq!(code, 0, "{text}");
    assert!(
        text.contains("Resume taken; Holding -> Executing"),
        "{text}"
    );

    run.wait_for("executing  L reorientation");
    std::thread::sleep(Duration::from_millis(800));
    let (code, text) = cell(&["stop", "arm1", "--root", &root]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("Stop taken"), "{text}");
    run.wait_for("aborted    L reorientation");
    // An operator's stop stands: the next task waits for the operator's reset.
    run.read_for(Duration::from_millis(1500));
    assert!(
        !run.out
            .iter()
            .any(|l| l.starts_with("executing  cross relocation")),
        "the next task ran before the reset: {:#?}",
        run.out
    );
    let held = latest();
    assert_eq!(
        held.operator_hold, 1,
        "the stopped arm is not held for the operator"
    );
    let (code, text) = cell(&["reset", "arm1", "--root", &root]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("Reset taken"), "{text}");

    drop(states);
    drop(node);
    let out = run.finish();
    let text = out.join("\n");
    assert!(
        cell_tests::summary_row(&out, "lid flip on the pin").ends_with("done"),
        "{text}"
    );
    assert!(
        cell_tests::summary_row(&out, "L reorientation").ends_with("aborted: Stopped"),
        "{text}"
    );
    assert!(
        cell_tests::summary_row(&out, "cross relocation").ends_with("done"),
        "{text}"
    );
}

/// The seconds of motion a `planned    TASK: …, D s of motion in …` line states.
fn planned_motion_s(line: &str) -> f64 {
    let before = line.split(" s of motion").next().unwrap();
    before.rsplit(' ').next().unwrap().parse().unwrap()
}

#[test]
fn speed_30_slows_the_running_task_within_the_limits_and_100_brings_it_back() {
    let mut run = Run::start("operator-speed");
    let root = run.root.clone();
    let (planned, started) = run.wait_for("planned    lid flip");
    let motion_s = planned_motion_s(&planned);
    run.wait_for("executing  lid flip");
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let sampler = sample_states(root.clone(), "arm1", stop.clone());
    std::thread::sleep(Duration::from_millis(600));
    let (code, text) = cell(&["speed", "arm1", "30", "--root", &root]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("arm1: speed 30 % taken"), "{text}");
    let slow_from = Instant::now();
    std::thread::sleep(Duration::from_millis(2500));
    let (code, text) = cell(&["speed", "arm1", "100", "--root", &root]);
    assert_eq!(code, 0, "{text}");
    let slow_s = slow_from.elapsed().as_secs_f64();
    let (_, done) = run.wait_for("done       lid flip");
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let states = sampler.join().unwrap();
    let out = run.finish();
    let text = out.join("\n");
    assert!(
        cell_tests::summary_row(&out, "lid flip on the pin").ends_with("done"),
        "{text}"
    );

    // Slowed: the clock ran at 30 % ...
    let slowest = states.iter().map(|s| s.time_scale).fold(1.0, f64::min);
    assert!((slowest - 0.3).abs() < 1e-9, "slowest clock {slowest}");
    assert_eq!(states.last().unwrap().time_scale, 1.0, "not back at 100 %");
    // ... so the task took longer than its motion by most of what 30 % cost: at 30 % for
    // `slow_s` seconds the clock lost 0.7·slow_s (the rest of its time beyond the motion
    // is grasping and settling, which only adds).
    let took = (done - started).as_secs_f64();
    eprintln!("lid flip: {took:.2} s for {motion_s:.2} s of motion, {slow_s:.2} s at 30 %");
    assert!(
        took - motion_s >= 0.7 * slow_s - 0.2,
        "{took:.2} s for {motion_s:.2} s of motion, {slow_s:.2} s at 30 %"
    );
    // Within the limits every tick seen, through both changes: speed from the commanded
    // velocity, acceleration from consecutive ticks (with the velocity step a segment may
    // start with, as the executor's own property tests allow).
    let config = cell_config::CellConfig::default();
    let speed = cell_robot::RobotModel::builtin().unwrap().velocity_limits();
    let accel = config.robot.acceleration_limits_rad_s2;
    let dt = 1.0 / config.executor.rate_hz;
    let start_step = config.executor.velocity_continuity_tolerance_rad_s.max() / dt;
    let mut pairs = 0;
    for w in states.windows(2) {
        let (a, b) = (&w[0], &w[1]);
        for (j, (v, limit)) in b.commanded_velocities_rad_s.iter().zip(speed).enumerate() {
            assert!(v.abs() <= limit * (1.0 + 1e-6), "J{} at {v} rad/s", j + 1);
        }
        if b.tick != a.tick + 1 || a.active_plan_id != b.active_plan_id {
            continue;
        }
        pairs += 1;
        for (j, limit) in accel.iter().enumerate() {
            let dv = b.commanded_velocities_rad_s[j] - a.commanded_velocities_rad_s[j];
            assert!(
                dv.abs() / dt <= limit * (1.0 + 1e-6) + start_step,
                "J{} at {} rad/s² (tick {})",
                j + 1,
                dv.abs() / dt,
                b.tick
            );
        }
    }
    assert!(
        pairs > 200,
        "only {pairs} consecutive ticks seen of {}",
        states.len()
    );
}

#[test]
fn cell_cancel_drops_a_queued_task_and_brings_a_running_one_to_rest_on_its_path() {
    let nobody = unique_root("operator-cancel-none");
    let (code, text) = cell(&["cancel", "cross relocation", "--root", &nobody]);
    assert_eq!(code, 1, "{text}");
    assert!(text.contains("no cell is running tasks on root"), "{text}");

    let mut run = Run::start("operator-cancel");
    let root = run.root.clone();
    run.wait_for("executing  lid flip");
    // The third task has not started: it leaves the queue.
    let (code, text) = cell(&["cancel", "cross relocation", "--root", &root]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("cancelled before it started"), "{text}");
    let (code, text) = cell(&["cancel", "no such task", "--root", &root]);
    assert_eq!(code, 1, "{text}");
    assert!(
        text.contains("no task `no such task` in this run"),
        "{text}"
    );

    // The running one: the planner replaces its plan from a little ahead of the arm by a
    // slow-down along the same path; the executor completes that and stands idle (no stop
    // to lift, no reset), and the next task runs.
    let names = ServiceNames::new(&root);
    let node = create_node(&names.node("cancel-test")).unwrap();
    let states = services::state_subscriber(&node, &names, "arm1").unwrap();
    std::thread::sleep(Duration::from_millis(600));
    let before = cell_tests::newest_state(&states);
    assert_ne!(before.active_plan_id, 0, "lid flip is not moving");
    let (code, text) = cell(&["cancel", "lid flip on the pin", "--root", &root]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("its arm stops on its path"), "{text}");
    let start = Instant::now();
    let mut modes = Vec::new();
    let rested = loop {
        let s = cell_tests::newest_state(&states);
        let mode = ExecutorMode::try_from(s.mode).unwrap();
        if modes.last() != Some(&mode) {
            modes.push(mode);
        }
        if s.last_completed_plan_id & cell_ipc::REST_PLAN_IDS != 0 {
            break s;
        }
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "the arm did not come to rest: modes {modes:?}, last abort {} of plan {}",
            s.last_abort,
            s.last_aborted_plan_id
        );
        std::thread::sleep(Duration::from_millis(2));
    };
    assert_eq!(rested.last_aborted_plan_id, before.active_plan_id);
    assert_eq!(
        rested.last_abort,
        cell_ipc::FailureReason::Replaced.code(),
        "replaced, not stopped"
    );
    assert!(
        modes
            .iter()
            .all(|m| [ExecutorMode::Executing, ExecutorMode::Idle].contains(m)),
        "no stop, no hold, no fault: {modes:?}"
    );
    assert_eq!(rested.commanded_velocities_rad_s, [0.0; 6]);
    let (code, text) = cell(&["cancel", "lid flip on the pin", "--root", &root]);
    assert_eq!(code, 1, "{text}");
    assert!(text.contains("has already ended: cancelled"), "{text}");
    drop(states);
    drop(node);
    let out = run.finish();
    let text = out.join("\n");
    assert!(
        cell_tests::summary_row(&out, "lid flip on the pin")
            .ends_with("cancelled (stopped on its path)"),
        "{text}"
    );
    assert!(
        cell_tests::summary_row(&out, "cross relocation").ends_with("cancelled (never started)"),
        "{text}"
    );
    assert!(
        cell_tests::summary_row(&out, "L reorientation").ends_with("done"),
        "{text}"
    );
    assert!(!text.contains("executing  cross relocation"), "{text}");
}
