//! FollowJointTrajectory through `cell run --serve` as MoveIt's controller manager sends it,
//! from real rclpy (Kilted, Fast DDS) with control_msgs built from the repository's
//! definitions; every ROS process in a network namespace with only a loopback.

use cell_tests::ros::ServingCell;
use serde_json::Value;

const DOMAIN: u16 = 23;

/// `cell run --serve` on domain 23 with `control`, and `follow.py CASE` against it.
struct Cell(ServingCell);

impl Cell {
    fn serve(test: &str, control: &str, tasks: Option<&str>) -> Self {
        Self(ServingCell::serve(test, DOMAIN, control, tasks))
    }

    fn follow(&self, case: &str) -> Value {
        self.0.script("follow.py", &[case])
    }
}

impl std::ops::Deref for Cell {
    type Target = ServingCell;
    fn deref(&self) -> &ServingCell {
        &self.0
    }
}

fn joint(report: &Value, when: &str, name: &str) -> f64 {
    report[when][name].as_f64().unwrap()
}

/// The report's goal ended with `status` and `code`, its text containing `text`, and the
/// arm where it was.
fn refused(report: &Value, code: i64, text: &str) {
    assert_eq!(report["status"], 6, "{report}");
    assert_eq!(report["error_code"], code, "{report}");
    let why = report["error_string"].as_str().unwrap();
    assert!(why.contains(text), "`{why}` lacks `{text}`");
    assert_eq!(report["before"], report["after"], "the arm moved: {report}");
    assert_eq!(report["feedback"], 0, "{report}");
}

#[test]
fn a_follow_joint_trajectory_client_moves_the_arm_and_its_bad_goals_are_refused_with_why() {
    let cell = Cell::serve("ros-follow", "when_idle", Some(""));
    // Two joints through three points, the names in another order than the arm's.
    let moved = cell.follow("move");
    assert_eq!(
        (moved["status"].as_i64(), moved["error_code"].as_i64()),
        (Some(4), Some(0)),
        "{moved}"
    );
    let tolerance = 1e-3;
    for (name, delta) in [
        ("joint_1", -0.20),
        ("joint_3", 0.15),
        ("joint_2", 0.0),
        ("joint_6", 0.0),
    ] {
        let (before, after) = (joint(&moved, "before", name), joint(&moved, "after", name));
        assert!(
            (after - before - delta).abs() < tolerance,
            "{name}: {before} → {after}"
        );
    }
    assert!(moved["feedback"].as_i64().unwrap() >= 30, "{moved}");
    assert_eq!(
        moved["feedback_indices"],
        serde_json::json!([0, 1, 2]),
        "{moved}"
    );
    // Refused, with the code and the reason, and the arm never moved.
    refused(&cell.follow("unknown"), -2, "unknown here: joint_7");
    refused(&cell.follow("past_limit"), -1, "outside [-3.1416, 3.1416]");
    refused(&cell.follow("far_first"), -1, "J1 starts at");
    // Cancelled mid-goal: CANCELED, the arm standing on the path short of the goal.
    let cancel = cell.follow("cancel");
    assert_eq!(cancel["status"], 5, "{cancel}");
    assert_eq!(cancel["cancel_return_code"], 0, "{cancel}");
    let (from, at_cancel, to) = (
        joint(&cancel, "before", "joint_1"),
        joint(&cancel, "at_cancel", "joint_1"),
        joint(&cancel, "before", "joint_1") + 1.2,
    );
    let stood = joint(&cancel, "after", "joint_1");
    assert!(
        at_cancel > from + 0.01 && stood > at_cancel && stood < to - 0.1,
        "{from} {at_cancel} {stood} {to}: {cancel}"
    );
    let speed: f64 = cancel["after_velocity"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_f64().unwrap().abs())
        .sum();
    assert!(speed < 1e-6, "still moving: {cancel}");
    for other in ["joint_2", "joint_3", "joint_4", "joint_5", "joint_6"] {
        assert!(
            (joint(&cancel, "after", other) - joint(&cancel, "before", other)).abs() < 1e-9,
            "{other} left the path"
        );
    }
    // The topic takes the same trajectory, with no result.
    let topic = cell.follow("topic");
    assert!(
        (joint(&topic, "after", "joint_1") - joint(&topic, "before", "joint_1") + 0.20).abs()
            < tolerance,
        "{topic}"
    );
}

#[test]
fn with_control_off_ros_watches_and_every_goal_is_refused_with_why() {
    let cell = Cell::serve("ros-off", "off", Some(""));
    refused(&cell.follow("move"), -1, "control is \"off\"");
}

#[test]
fn a_trajectory_while_a_cell_task_runs_is_refused_and_the_task_goes_on() {
    let cell = Cell::serve("ros-busy", "when_idle", None);
    let busy = cell.follow("while_task");
    assert_eq!(busy["status"], 6, "{busy}");
    let why = busy["error_string"].as_str().unwrap();
    assert!(why.contains("runs a cell task"), "{why}");
}

#[test]
fn a_client_that_leaves_mid_goal_leaves_the_arm_at_rest_on_its_path() {
    let cell = Cell::serve("ros-vanish", "when_idle", Some(""));
    let left = cell.follow("vanish");
    let (from, at_exit) = (
        joint(&left, "before", "joint_1"),
        joint(&left, "at_exit", "joint_1"),
    );
    // The executor's own state, read over iceoryx2 once the arm has had time to stop.
    std::thread::sleep(std::time::Duration::from_secs(2));
    let node =
        cell_ipc::services::create_node(&format!("ros-test-{}", std::process::id())).unwrap();
    let names = cell_ipc::ServiceNames::new(&cell.root);
    let states = cell_ipc::services::state_subscriber(&node, &names, "arm1").unwrap();
    let state = cell_tests::newest_state(&states);
    let stood = state.positions_rad[0];
    // On the path (joint_1 only), past where the client left, well short of the goal's
    // end (from + 1.2 rad at 6 s), and standing.
    assert!(
        stood > at_exit && stood < from + 1.0,
        "{from} {at_exit} {stood}"
    );
    assert!(
        state.velocities_rad_s.iter().all(|v| v.abs() < 1e-9),
        "{state:?}"
    );
    let err = std::fs::read_to_string(cell.dir.join("cell.err")).unwrap_or_default();
    assert!(
        err.contains("the client of the running goal is gone"),
        "{err}"
    );
}
