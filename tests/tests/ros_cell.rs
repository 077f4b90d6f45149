//! The cell's own ROS 2 interfaces (cell_msgs, built from `ros/interfaces/cell_msgs`)
//! through `cell run --serve`, from real rclpy (Kilted, Fast DDS) in a loopback-only
//! network namespace: a part moved by the MovePart action to its goal, an object the cell
//! does not know refused with why, a cancel, the world state, the operator's commands.

use cell_tests::ros::ServingCell;
use serde_json::Value;

const DOMAIN: u16 = 24;

fn move_part(cell: &ServingCell, case: &str) -> Value {
    cell.script("cell.py", &[case])
}

#[test]
fn a_move_part_goal_runs_as_a_cell_task_to_its_goal_and_an_unknown_object_is_refused_with_why() {
    let cell = ServingCell::serve("ros-cell-move", DOMAIN, "when_idle", Some(""));
    let moved = move_part(&cell, "move");
    assert_eq!(moved["accepted"], true, "{moved}");
    assert_eq!(moved["status"], 4, "SUCCEEDED: {moved}");
    assert_eq!(moved["success"], true, "{moved}");
    assert_eq!(moved["outcome"], "done", "{moved}");
    // The pose error is the planner's measure, within the cell's default tolerance (1 mm).
    let error_m = moved["position_error"].as_f64().expect("a pose error");
    assert!((0.0..1e-3).contains(&error_m), "{moved}");
    assert!(moved["angle_error"].as_f64().is_some(), "{moved}");
    for phase in ["queued", "planned", "executing"] {
        assert!(
            moved["phases"]
                .as_array()
                .unwrap()
                .iter()
                .any(|p| p == phase),
            "feedback lacks {phase}: {moved}"
        );
    }
    assert!(moved["top_percent"].as_f64().unwrap() > 50.0, "{moved}");
    // The world state shows the L resting at its goal, (0.65, -0.1).
    let arm = &moved["world"][0];
    assert_eq!(arm["arm"], "arm1", "{moved}");
    assert_eq!(arm["part_object"], "l", "{moved}");
    assert_eq!(arm["part_status"], "resting", "{moved}");
    assert_eq!(arm["mode"], "idle", "{moved}");
    let at = arm["part_position"].as_array().unwrap();
    let (x, y) = (at[0].as_f64().unwrap(), at[1].as_f64().unwrap());
    assert!((x - 0.65).abs() < 0.05 && (y + 0.1).abs() < 0.05, "{moved}");

    let unknown = move_part(&cell, "unknown");
    assert_eq!(unknown["status"], 6, "ABORTED: {unknown}");
    assert_eq!(unknown["success"], false, "{unknown}");
    assert_eq!(unknown["reason"], "unknown_object", "{unknown}");
    assert!(
        unknown["text"]
            .as_str()
            .unwrap()
            .contains("unknown object `teapot`"),
        "{unknown}"
    );
    assert!(unknown["position_error"].is_null(), "{unknown}");

    // The cell's own lines say where the ROS tasks came from.
    let err = std::fs::read_to_string(cell.dir.join("cell.err")).unwrap_or_default();
    assert!(
        err.contains("ros: move `ros move` handed to the cell"),
        "{err}"
    );
}

#[test]
fn a_cancelled_move_stops_its_arm_and_commands_are_answered_with_what_the_cell_said() {
    let cell = ServingCell::serve("ros-cell-cancel", DOMAIN + 1, "when_idle", Some(""));
    let cancelled = move_part(&cell, "cancel");
    assert_eq!(cancelled["cancel_return_code"], 0, "{cancelled}");
    assert_eq!(cancelled["status"], 5, "CANCELED: {cancelled}");
    assert_eq!(cancelled["outcome"], "cancelled", "{cancelled}");
    // The cell let the task go and its arm came to rest: idle, holding the part or not.
    let world = &cancelled["world"][0];
    assert_ne!(world["mode"], "executing", "{cancelled}");

    let commands = cell.script("cell.py", &["commands"]);
    let answers = commands["answers"].as_array().unwrap();
    let answer = |i: usize| {
        (
            &answers[i]["accepted"],
            answers[i]["message"].as_str().unwrap(),
        )
    };
    assert_eq!(answer(0).0, true, "speed 40 %: {commands}");
    assert_eq!(answer(1).0, false, "{commands}");
    assert!(answer(1).1.contains("`jump` is no command"), "{commands}");
    assert_eq!(answer(2).0, false, "{commands}");
    assert!(
        answer(2).1.contains("`arm9` is not an arm of this cell"),
        "{commands}"
    );
    assert_eq!(answer(3).0, true, "speed 100 %: {commands}");
}

#[test]
fn with_control_off_a_move_is_refused_with_why() {
    let cell = ServingCell::serve("ros-cell-off", DOMAIN + 2, "off", Some(""));
    let refused = move_part(&cell, "move");
    assert_eq!(refused["status"], 6, "{refused}");
    assert_eq!(refused["outcome"], "refused", "{refused}");
    assert!(
        refused["text"]
            .as_str()
            .unwrap()
            .contains("control is \"off\""),
        "{refused}"
    );
}

#[test]
fn a_move_planned_while_a_ros_trajectory_starts_waits_for_it_then_runs() {
    let cell = ServingCell::serve("ros-cell-wait", DOMAIN + 3, "when_idle", Some(""));
    let both = cell.script("cell.py", &["while_planned"]);
    // The trajectory began while the cell planned the move (the arm was idle): it runs.
    assert_eq!(both["follow_status"], 4, "the trajectory SUCCEEDED: {both}");
    assert_eq!(both["follow_code"], 0, "{both}");
    // The move's plan, made from the arm at rest, was stale: it waited and was planned again.
    assert_eq!(both["move_status"], 4, "the move SUCCEEDED: {both}");
    assert_eq!(both["move_outcome"], "done", "{both}");
    let err = std::fs::read_to_string(cell.dir.join("cell.err")).unwrap_or_default();
    assert!(
        err.contains("waits: ") && err.contains("(not this planner's)"),
        "the planner should say the move waited:\n{err}"
    );
}
