//! The operator's commands on a running cell (`cell run`, real processes): `cell hold
//! arm1` holds the arm on its path and `cell resume arm1` finishes the task; `cell stop
//! arm1` ends the running task `stopped` and, after `cell reset arm1`, the next task runs;
//! with no cell running the commands say so and fail.

use std::time::{Duration, Instant};

use cell_ipc::services::{self, create_node};
use cell_ipc::{ExecutorMode, ServiceNames};
use cell_tests::unique_root;

/// `cell <args>`: exit code and what it printed (stdout, then stderr).
fn cell(args: &[&str]) -> (i32, String) {
    let (code, out, err) = cell_tests::run_to_end(cell_tests::cell_command("cell").args(args));
    (code, format!("{out}{err}"))
}

#[test]
fn with_no_cell_running_the_commands_say_so_and_fail() {
    let root = unique_root("operator-none");
    for command in ["stop", "hold", "resume", "reset"] {
        let (code, text) = cell(&[command, "arm1", "--root", &root]);
        assert_eq!(code, 1, "{text}");
        assert!(text.contains("no executor runs arm `arm1`"), "{text}");
    }
    let (code, text) = cell(&["hold", "arm7", "--root", &root]);
    assert_eq!(code, 1, "{text}");
    assert!(text.contains("`arm7` is not an arm of this cell"), "{text}");
}

#[test]
fn hold_and_resume_finish_the_task_and_stop_then_reset_lets_the_next_one_run() {
    let root = unique_root("operator");
    let (mut run, lines) = cell_tests::spawn_with_lines(
        cell_tests::cell_command("cell")
            .args(["run", "--no-log", "--root", &root])
            .stderr(std::process::Stdio::null()),
    );
    let mut out = Vec::new();
    let wait_for = |prefix: &str, out: &mut Vec<String>| {
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(60) {
            if let Ok(line) = lines.recv_timeout(Duration::from_millis(50)) {
                let found = line.starts_with(prefix);
                out.push(line);
                if found {
                    return;
                }
            }
        }
        panic!("no `{prefix}` in {out:#?}");
    };
    wait_for("executing  lid flip", &mut out);
    // Only now: a node on the root before `cell run` starts would be a cell it refuses.
    let names = ServiceNames::new(&root);
    let node = create_node(&names.node("operator-test")).unwrap();
    let states = services::state_subscriber(&node, &names, "arm1").unwrap();
    let latest = || cell_tests::newest_state(&states);
    std::thread::sleep(Duration::from_millis(800));
    let (code, text) = cell(&["hold", "arm1", "--root", &root]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("arm1: Hold taken; Executing ->"), "{text}");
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

    wait_for("executing  L reorientation", &mut out);
    std::thread::sleep(Duration::from_millis(800));
    let (code, text) = cell(&["stop", "arm1", "--root", &root]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("Stop taken"), "{text}");
    wait_for("aborted    L reorientation", &mut out);
    let (code, text) = cell(&["reset", "arm1", "--root", &root]);
    assert_eq!(code, 0, "{text}");
    assert!(text.contains("Reset taken"), "{text}");

    drop(states);
    drop(node);
    out.extend(lines.iter());
    run.wait().unwrap();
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
