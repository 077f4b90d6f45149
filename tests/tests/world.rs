//! The cell's world state through `cell run`: a task without `from` moves the part the
//! arm's previous task left, from where the physics has it, and is refused when there is
//! no part or another one; a part left in the hand by a stopped task is put down, or the
//! next task is planned from the grip.

use std::time::{Duration, Instant};

use cell_ipc::services::{self, create_node};
use cell_ipc::{PartStatus, ServiceNames};
use cell_tests::run::{Run, cell};
use cell_tests::{summary_row, unique_root};

/// A task that brings an L into the scene, and one that moves it on from there.
const BRING_AN_L: &str = "[[task]]\nname = \"bring an L\"\nobject = \"l\"\nfrom = [0.6, -0.3, 0.3, 0]\nto = [0.65, -0.1, 1.2, 2]\n";
const MOVE_IT_ON: &str =
    "[[task]]\nname = \"move it on\"\nobject = \"l\"\nto = [0.55, -0.25, 0.0, 0]\n";

/// `tasks` written to a task file in a scratch folder of `test`'s.
fn task_file(test: &str, tasks: &[&str]) -> std::path::PathBuf {
    let file = cell_tests::scratch_dir(test).join("tasks.toml");
    std::fs::write(&file, tasks.join("\n")).unwrap();
    file
}

/// `cell run --no-log --tasks FILE` to its end: its exit code and stdout.
fn run_tasks(test: &str, tasks: &[&str]) -> (Option<i32>, String) {
    let file = task_file(test, tasks);
    let out = cell_tests::cell_command("cell")
        .args(["run", "--no-log", "--tasks", file.to_str().unwrap()])
        .args(["--root", &unique_root(test)])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    (out.status.code(), text)
}

/// The newest state of `arm1` on `root` once it shows the part held clear of the table
/// (30 s at most).
fn once_carried(states: &services::StateSubscriber) -> cell_ipc::JointState {
    let z = cell_config::CellConfig::default().table.surface_z_m;
    let start = Instant::now();
    loop {
        let s = cell_tests::newest_state(states);
        if s.part_status == PartStatus::Held.code() && s.part_pose.translation_m[2] > z + 0.03 {
            return s;
        }
        assert!(start.elapsed() < Duration::from_secs(30), "never carried");
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// The first task brings an L into the scene; the second, without `from`, moves it on from
/// where it came to rest (its segments place no part: the plan grips the L where the
/// physics left it, or the grasp closes on air); the third names another part and the
/// fourth runs on an arm whose scene is empty.
#[test]
fn a_task_without_from_moves_the_part_the_last_task_left() {
    let cross =
        "[[task]]\nname = \"another part\"\nobject = \"cross\"\nto = [0.3, -0.05, 0.8, 3]\n";
    let (code, stdout) = run_tasks("world-from", &[BRING_AN_L, MOVE_IT_ON, cross]);
    let lines: Vec<String> = stdout.lines().map(str::to_string).collect();
    let text = &stdout;
    assert_eq!(code, Some(1), "{text}");
    assert!(
        summary_row(&lines, "bring an L").ends_with("done"),
        "{text}"
    );
    assert!(
        summary_row(&lines, "move it on").ends_with("done"),
        "{text}"
    );
    assert!(
        cell_tests::pose_error_mm(&summary_row(&lines, "move it on")) < 5.0,
        "{text}"
    );
    assert!(
        summary_row(&lines, "another part").ends_with("failed: InvalidRequest"),
        "{text}"
    );
    assert!(
        stdout.contains("arm `arm1`'s part is `l` at scale 1, not `cross`"),
        "{text}"
    );
}

#[test]
fn a_first_task_without_from_is_refused_with_the_reason() {
    let (code, stdout) = run_tasks("world-empty", &[MOVE_IT_ON]);
    assert_eq!(code, Some(1), "{stdout}");
    assert!(
        stdout.contains("arm `arm1` has no part in its scene"),
        "{stdout}"
    );
}

/// A task stopped by the operator while the hand carries its part: `cell status` shows the
/// part held; after `cell reset` the cell puts it down flat by itself (the state shows it
/// resting, no task running), and the next task, without `from`, moves it on from there.
#[test]
fn a_part_held_when_its_task_is_stopped_is_put_down_and_the_next_task_moves_it_on() {
    let tasks = task_file("world-recovery", &[BRING_AN_L, MOVE_IT_ON]);
    let mut run = Run::start_with("world-recovery", &["--tasks", tasks.to_str().unwrap()]);
    let root = run.root.clone();
    run.wait_for("executing  bring an L");
    let names = ServiceNames::new(&root);
    let node = create_node(&names.node("world-test")).unwrap();
    let states = services::state_subscriber(&node, &names, "arm1").unwrap();
    let latest = || cell_tests::newest_state(&states);
    // Stop while the part is carried clear of the table.
    once_carried(&states);
    let (code, text) = cell(&["stop", "arm1", "--root", &root]);
    assert_eq!(code, 0, "{text}");
    run.wait_for("aborted    bring an L");
    let (code, text) = cell(&["status", "--root", &root]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("part `l` (scale 1) held at"), "{text}");

    let (code, text) = cell(&["reset", "arm1", "--root", &root]);
    assert_eq!(code, 0, "{text}");
    // Put down by the cell's own plan: resting, and no client's task running yet.
    let start = Instant::now();
    let rested = loop {
        let s = latest();
        if s.part_status == PartStatus::Resting.code() && s.last_completed_plan_id >= 1 << 62 {
            break s;
        }
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "not put down: {s:?}\n{:#?}",
            run.out
        );
        std::thread::sleep(Duration::from_millis(5));
    };
    let [x, y, _] = rested.part_pose.translation_m;
    assert!(
        (0.2..0.9).contains(&x) && (-0.6..0.6).contains(&y),
        "put down at {x}, {y}"
    );
    run.wait_for("done       move it on");
    let out = run.finish();
    let text = out.join("\n");
    assert!(
        summary_row(&out, "bring an L").ends_with("aborted: Stopped"),
        "{text}"
    );
    assert!(summary_row(&out, "move it on").ends_with("done"), "{text}");
}

/// `[tasks] retries = 1`: the executor frozen (SIGSTOP) while it carries the part is
/// stalled past the stall timeout and stopped; once it runs again the cell puts the part
/// down and runs the task again from there, and it is done after one retry.
#[test]
fn a_task_aborted_while_its_part_is_carried_is_retried_from_where_the_part_was_put_down() {
    let config = cell_tests::cell_file(
        "world-retry",
        &[
            ("stall_timeout_s = 10.0", "stall_timeout_s = 1.0"),
            ("retries = 0", "retries = 1"),
        ],
    );
    let tasks = task_file("world-retry", &[BRING_AN_L]);
    let args = [
        "--config",
        config.to_str().unwrap(),
        "--tasks",
        tasks.to_str().unwrap(),
    ];
    let mut run = Run::start_with("world-retry", &args);
    let root = run.root.clone();
    run.wait_for("executing  bring an L");
    let names = ServiceNames::new(&root);
    let node = create_node(&names.node("world-test")).unwrap();
    let states = services::state_subscriber(&node, &names, "arm1").unwrap();
    let carried = once_carried(&states);
    cell_tests::signal_pid(carried.executor_pid, "-STOP");
    std::thread::sleep(Duration::from_millis(2000));
    cell_tests::signal_pid(carried.executor_pid, "-CONT");
    run.wait_for("retrying   bring an L: ExecutorStalled");
    run.wait_for("done       bring an L");
    let out = run.finish();
    let text = out.join("\n");
    assert!(
        summary_row(&out, "bring an L").ends_with("done (after 1 retry)"),
        "{text}"
    );
    assert!(text.contains("1 of 1 tasks succeeded"), "{text}");
    assert!(
        out.iter()
            .any(|l| l == "1 retries, 1 held part(s) put down by the cell"),
        "{text}"
    );
}

/// `planner.held_part = "plan_from_hand"`: a task stopped while the hand carries its part
/// leaves it in the hand; after `cell reset` the next task, without `from`, is planned from
/// the grip (its plan begins with a place, and the cell puts nothing down by itself), and
/// it is done.
#[test]
fn with_plan_from_hand_the_next_task_starts_from_the_grip() {
    let config = cell_tests::cell_file(
        "world-from-hand",
        &[(
            r#"held_part = "put_down""#,
            r#"held_part = "plan_from_hand""#,
        )],
    );
    let tasks = task_file("world-from-hand", &[BRING_AN_L, MOVE_IT_ON]);
    let args = [
        "--config",
        config.to_str().unwrap(),
        "--tasks",
        tasks.to_str().unwrap(),
    ];
    let mut run = Run::start_with("world-from-hand", &args);
    let root = run.root.clone();
    run.wait_for("executing  bring an L");
    let names = ServiceNames::new(&root);
    let node = create_node(&names.node("world-test")).unwrap();
    let states = services::state_subscriber(&node, &names, "arm1").unwrap();
    once_carried(&states);
    let (code, text) = cell(&["stop", "arm1", "--root", &root]);
    assert_eq!(code, 0, "{text}");
    run.wait_for("aborted    bring an L");
    let (code, text) = cell(&["reset", "arm1", "--root", &root]);
    assert_eq!(code, 0, "{text}");
    let (planned, _) = run.wait_for("planned    move it on");
    assert!(
        planned.contains("from the hand (it begins with a place)"),
        "{planned}"
    );
    run.wait_for("done       move it on");
    let out = run.finish();
    let text = out.join("\n");
    assert!(summary_row(&out, "move it on").ends_with("done"), "{text}");
    assert!(
        !text.contains("put down by the cell"),
        "the cell put the part down itself:\n{text}"
    );
}
