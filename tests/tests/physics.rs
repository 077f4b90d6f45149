//! The simulated cell obeys physics, through `cell run` with its supervised children: a
//! grasp 50 mm off the part closes on nothing, one 20 mm off lands a finger on the part
//! and stops the arm there, a part released above the table drops
//! and is judged where it lands, a lean on a slippery pin slides and is caught before the
//! regrasp, and the same task run
//! twice ends with the part at the same place.

use cell_tests::{run_to_end, scratch_dir, unique_root};

/// One L transfer without a regrasp (placement 0 to placement 0, another spot and yaw).
const L_TRANSFER: &str = "[[task]]\nname = \"L transfer\"\nobject = \"l\"\nfrom = [0.6, -0.3, 0.3, 0]\nto = [0.55, -0.1, 0.9, 0]\nsupport = \"planar\"\n";

/// `cell run --no-log` on a cell file of `cell` (the defaults plus these lines) and the
/// task list `tasks`: exit code, stdout, stderr.
fn cell_run(test: &str, cell: &str, tasks: &str) -> (i32, String, String) {
    let dir = scratch_dir(test);
    let cell_file = dir.join("cell.toml");
    let task_file = dir.join("tasks.toml");
    std::fs::write(&cell_file, cell).unwrap();
    std::fs::write(&task_file, tasks).unwrap();
    run_to_end(
        cell_tests::cell_command("cell")
            .args(["run", "--no-log", "--config"])
            .arg(&cell_file)
            .arg("--tasks")
            .arg(&task_file)
            .args(["--root", &unique_root(test)]),
    )
}

/// The `[x, y, z]` a `done` or `failed` line reports for the part.
fn part_position(line: &str) -> [f64; 3] {
    let inside = line
        .rsplit_once('[')
        .and_then(|(_, rest)| rest.split_once(']'))
        .map(|(inside, _)| inside)
        .unwrap_or_else(|| panic!("no part position in {line:?}"));
    let v: Vec<f64> = inside
        .split(',')
        .map(|v| v.trim().parse().unwrap())
        .collect();
    [v[0], v[1], v[2]]
}

fn line_starting<'a>(stdout: &'a str, start: &str) -> &'a str {
    stdout
        .lines()
        .find(|l| l.starts_with(start))
        .unwrap_or_else(|| panic!("no line starting {start:?} in\n{stdout}"))
}

#[test]
fn a_transfer_under_physics_is_judged_from_where_the_part_came_to_rest() {
    let (code, stdout, stderr) = cell_run("physics-transfer", "", L_TRANSFER);
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    let done = line_starting(&stdout, "done       L transfer");
    // The error is measured, not zero by construction: nonzero (the done line has it to
    // 0.1 µm; physics leaves a few µm), and within the tolerance.
    let mm: f64 = done
        .split("rests ")
        .nth(1)
        .and_then(|r| r.split(" mm").next())
        .and_then(|v| v.parse().ok())
        .unwrap();
    assert!(mm > 0.0 && mm < 1.0, "{done}");
    let at = part_position(done);
    assert!(
        (at[0] - 0.55).abs() < 0.1 && (at[1] + 0.1).abs() < 0.1,
        "{done}"
    );
    assert!(stdout.contains("1 of 1 tasks succeeded"), "{stdout}");
}

#[test]
fn the_same_task_run_twice_leaves_the_part_at_the_same_place() {
    let first = cell_run("physics-repeat-1", "", L_TRANSFER);
    let second = cell_run("physics-repeat-2", "", L_TRANSFER);
    let a = part_position(line_starting(&first.1, "done       L transfer"));
    let b = part_position(line_starting(&second.1, "done       L transfer"));
    for k in 0..3 {
        assert!(
            (a[k] - b[k]).abs() <= 1e-6,
            "axis {k}: {a:?} vs {b:?}\n{}\n{}",
            first.1,
            second.1
        );
    }
}

#[test]
fn a_part_set_off_its_pose_is_missed_at_the_lift_and_left_where_it_was() {
    // The simulated part (an L, 30 mm thick across y) is set 50 mm from where the task
    // says, along the table's y; the plan grasps where it expects the part, closes on
    // nothing and stops at the lift. (At 20 mm a finger lands on the L: the next test.)
    let (code, stdout, stderr) = cell_run(
        "physics-miss",
        "[physics]\npart_offset_m = [0.0, 0.05, 0.0]\n",
        L_TRANSFER,
    );
    assert_eq!(code, 1, "{stdout}\n{stderr}");
    let failed = line_starting(&stdout, "aborted    L transfer");
    assert!(failed.contains("GraspMissed"), "{failed}");
    let at = part_position(failed);
    // Where it was set: the task's start shifted 50 mm along y, within the nudge a
    // finger may give it (the frame origin is the L's corner, near the start spot).
    assert!(
        (at[0] - 0.6).abs() < 0.05 && (at[1] + 0.25).abs() < 0.05 && at[2].abs() < 0.002,
        "{failed}"
    );
    assert!(stdout.contains("0 of 1 tasks succeeded"), "{stdout}");
}

#[test]
fn a_finger_landing_on_a_part_set_20_mm_off_stops_the_arm_and_leaves_the_part_in_place() {
    // The grasp opens 2 mm wider than the L on each side, so a part 20 mm off along the
    // closing axis is under a descending finger, either way: the hand pushes it into the
    // table far harder than `hand_collision_force_n`, the arm stops there and faults
    // HandCollision. Set 20 mm one way and then the other, the part is left where it was
    // set each time: the two rest 40 mm apart along y, level on the table (not pressed
    // into it, not shoved aside).
    let run = |test: &str, dy: f64| {
        let (code, stdout, stderr) = cell_run(
            test,
            &format!("[physics]\npart_offset_m = [0.0, {dy}, 0.0]\n"),
            L_TRANSFER,
        );
        assert_eq!(code, 1, "{stdout}\n{stderr}");
        let aborted = line_starting(&stdout, "aborted    L transfer");
        assert!(aborted.contains("HandCollision"), "{aborted}");
        part_position(aborted)
    };
    let plus = run("physics-crash-plus", 0.02);
    let minus = run("physics-crash-minus", -0.02);
    let apart = [plus[0] - minus[0], plus[1] - minus[1], plus[2] - minus[2]];
    assert!(
        apart[0].abs() < 5e-4 && (apart[1] - 0.04).abs() < 5e-4 && apart[2].abs() < 5e-4,
        "{plus:?} and {minus:?} are {apart:?} apart, not [0, 0.04, 0]"
    );
    assert!(
        plus[2].abs() < 5e-4 && minus[2].abs() < 5e-4,
        "{plus:?} {minus:?}"
    );
}

#[test]
fn a_part_released_above_the_table_drops_and_fails_off_its_goal_by_the_fall() {
    // The simulated table stands 10 mm below the cell file's: the part is set on it, the
    // release happens 10 mm above it, and the part comes to rest 10 mm below its goal.
    let (code, stdout, stderr) = cell_run(
        "physics-drop",
        "[physics]\ntable_offset_m = -0.01\n",
        L_TRANSFER,
    );
    assert_eq!(code, 1, "{stdout}\n{stderr}");
    let failed = line_starting(&stdout, "failed     L transfer");
    assert!(failed.contains("PartOffGoal"), "{failed}");
    let row = line_starting(&stdout, "L transfer ");
    // The pose error column: the number before "mm".
    let words: Vec<&str> = row.split_whitespace().collect();
    let mm: f64 = words
        .windows(2)
        .find(|w| w[1] == "mm")
        .and_then(|w| w[0].parse().ok())
        .unwrap_or_else(|| panic!("no pose error in {row:?}"));
    assert!((mm - 10.0).abs() < 1.5, "{row}");
}

#[test]
fn a_lean_past_its_friction_angle_slides_and_robust_placements_refuse_it() {
    // Pin and table at μ 0.05: the planner's leans are made for its μ 0.5, so most are
    // past their friction angle. Without the robustness filter the plan leans the lid on
    // the pin, the lean slides, and the planner, checking the lean where the arm comes
    // back for the lid, stops the task there with the error (PartOffGoal). With
    // it, no lean of the lid holds when nudged on so slippery a cell, and the planner
    // refuses the request before anything moves.
    let lid = "[[task]]\nname = \"lid flip\"\nobject = \"1t1p\"\nfrom = [0.45, -0.1, 0.0, 0]\nto = [0.5, 0.05, 0.5, 5]\nsupport = \"pin\"\n";
    let slippery = "[physics]\npin_friction = 0.05\ntable_friction = 0.05\n";
    let (code, stdout, stderr) = cell_run(
        "physics-slippery",
        &format!("{slippery}[planner]\nrobust_placements = false\n"),
        lid,
    );
    assert_eq!(code, 1, "{stdout}\n{stderr}");
    assert!(
        stdout.contains("lid flip: PartOffGoal (regrasp 1: the part rests"),
        "{stdout}\n{stderr}"
    );
    assert!(stdout.contains("0 of 1 tasks succeeded"), "{stdout}");
    let (code, stdout, stderr) = cell_run("physics-slippery-robust", slippery, lid);
    assert_eq!(code, 1, "{stdout}\n{stderr}");
    let failed = line_starting(&stdout, "failed     lid flip");
    assert!(
        failed.contains("NoCommonGrasp") || failed.contains("GraphDisconnected"),
        "{failed}"
    );
    assert!(!stdout.contains("executing  lid flip"), "{stdout}");
}
