//! The cell's world state through `cell run`: a task without `from` moves the part the
//! arm's previous task left, from where the physics has it, and is refused when there is
//! no part or another one.

use cell_tests::{summary_row, unique_root};

/// The first task brings an L into the scene; the second, without `from`, moves it on from
/// where it came to rest (its segments place no part: the plan grips the L where the
/// physics left it, or the grasp closes on air); the third names another part and the
/// fourth runs on an arm whose scene is empty.
#[test]
fn a_task_without_from_moves_the_part_the_last_task_left() {
    let dir = cell_tests::scratch_dir("world-from");
    let tasks = dir.join("tasks.toml");
    std::fs::write(
        &tasks,
        r#"
[[task]]
name = "bring an L"
object = "l"
from = [0.6, -0.3, 0.3, 0]
to = [0.65, -0.1, 1.2, 2]

[[task]]
name = "move it on"
object = "l"
to = [0.55, -0.25, 0.0, 0]

[[task]]
name = "another part"
object = "cross"
to = [0.3, -0.05, 0.8, 3]
"#,
    )
    .unwrap();
    let out = cell_tests::cell_command("cell")
        .args(["run", "--no-log", "--tasks", tasks.to_str().unwrap()])
        .args(["--root", &unique_root("world-from")])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<String> = stdout.lines().map(str::to_string).collect();
    let text = format!("{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(summary_row(&lines, "bring an L").ends_with("done"), "{text}");
    assert!(summary_row(&lines, "move it on").ends_with("done"), "{text}");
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
    let dir = cell_tests::scratch_dir("world-empty");
    let tasks = dir.join("tasks.toml");
    std::fs::write(
        &tasks,
        "[[task]]\nname = \"nothing there\"\nobject = \"l\"\nto = [0.65, -0.1, 1.2, 2]\n",
    )
    .unwrap();
    let out = cell_tests::cell_command("cell")
        .args(["run", "--no-log", "--tasks", tasks.to_str().unwrap()])
        .args(["--root", &unique_root("world-empty")])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.contains("arm `arm1` has no part in its scene"),
        "{stdout}"
    );
}
