//! `cell submit TASKS.toml` into a cell that `cell run --serve` keeps up: the tasks join the
//! cell's queue, the submitter hears them to their end, the cell's summary has them, and a
//! task the cell cannot take is refused with why.

use std::time::Duration;

use cell_tests::{Terminated, scratch_dir, spawn_with_lines, unique_root};

const TASKS: &str = r#"
[[task]]
name = "L over"
object = "l"
from = [0.45, -0.1, 0.0, 0]
to = [0.5, 0.05, 0.3, 0]
support = "planar"

[[task]]
name = "teapot"
object = "teapot"
from = [0.45, -0.1, 0.0, 0]
to = [0.5, 0.05, 0.3, 0]

[[task]]
name = "on the left arm"
arm = "left"
object = "l"
to = [0.5, 0.05, 0.3, 0]
"#;

#[test]
fn submitted_tasks_run_in_a_serving_cell_and_one_it_cannot_take_is_refused_with_why() {
    let root = unique_root("cell-submit");
    let dir = scratch_dir("cell-submit");
    let empty = dir.join("none.toml");
    std::fs::write(&empty, "").unwrap();
    let tasks = dir.join("tasks.toml");
    std::fs::write(&tasks, TASKS).unwrap();
    // Before any cell serves the root: said, and nothing hangs.
    let (code, _, stderr) = cell_tests::run_to_end(cell_tests::cell_command("cell").args([
        "submit",
        tasks.to_str().unwrap(),
        "--root",
        &root,
    ]));
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("no cell takes tasks on root"), "{stderr}");

    let (run, lines) = spawn_with_lines(
        cell_tests::cell_command("cell")
            .args(["run", "--serve", "--no-log", "--root", &root, "--tasks"])
            .arg(&empty)
            .stderr(std::process::Stdio::null()),
    );
    let mut guard = Terminated(vec![run]);
    // The launcher takes tasks once its children are up: until then submit says no cell
    // takes them.
    let deadline = std::time::Instant::now() + Duration::from_secs(90);
    let (code, out, err) = loop {
        let (code, out, err) = cell_tests::run_to_end(cell_tests::cell_command("cell").args([
            "submit",
            tasks.to_str().unwrap(),
            "--root",
            &root,
        ]));
        if !err.contains("no cell takes tasks") || std::time::Instant::now() > deadline {
            break (code, out, err);
        }
        std::thread::sleep(Duration::from_millis(500));
    };
    assert_eq!(code, 1, "one task fails, so submit fails\n{out}\n{err}");
    for said in [
        "queued     L over",
        "planned    L over:",
        "done       L over: the part rests",
        "ended      teapot: failed: UnknownObject (unknown object `teapot`",
        "refused    on the left arm: task `on the left arm` names arm `left`, but the cell's arms are arm1",
        "1 of 3 tasks succeeded",
    ] {
        assert!(
            out.contains(said),
            "submit should say `{said}`:\n{out}\n{err}"
        );
    }
    // The cell took them into its own queue and summary.
    cell_tests::signal(&mut guard.0[0], "-TERM");
    let mut run = guard.0.pop().unwrap();
    let status = run.wait().unwrap();
    let out = cell_tests::remaining_lines(&lines, Duration::from_secs(10)).join("\n");
    assert!(
        !status.success(),
        "a task failed, so the cell run fails\n{out}"
    );
    for said in [
        "received   L over (submitted to the running cell)",
        "received   teapot (submitted to the running cell)",
        "1 of 2 tasks succeeded",
    ] {
        assert!(out.contains(said), "the cell should say `{said}`:\n{out}");
    }
    assert!(!out.contains("received   on the left arm"), "{out}");
}
