//! `planner plan --json --waypoints`: a plan a user can take to other tools.

use cell_tests::LID_FLIP;
use serde_json::Value;

fn planner(args: &[&str]) -> (i32, String, String) {
    cell_tests::run_to_end(cell_tests::cell_command("planner").args(args))
}

/// `--waypoints`: every move with its kind, its path and its timed waypoints, which start
/// and end on its path, at rest where the arm stops, and add up to the plan's duration.
#[test]
fn plan_json_waypoints_give_every_move_its_path_and_timing() {
    let (code, stdout, stderr) = planner(&[&LID_FLIP[..], &["--json", "--waypoints"]].concat());
    assert_eq!(code, 0, "{stderr}");
    let v: Value = serde_json::from_str(&stdout).unwrap();
    let moves = v["moves"].as_array().unwrap();
    let kinds: Vec<&str> = moves.iter().map(|m| m["kind"].as_str().unwrap()).collect();
    assert_eq!(
        kinds[..8],
        [
            "transit", "approach", "close", "lift", "transfer", "place", "release", "retreat"
        ],
        "{kinds:?}"
    );
    assert_eq!(kinds.last(), Some(&"transit"));
    let joints = |value: &Value| -> Vec<f64> {
        value
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    };
    let (mut total, mut count) = (0.0, 0);
    for m in moves {
        let (path, waypoints) = (
            m["path"].as_array().unwrap(),
            m["waypoints"].as_array().unwrap(),
        );
        assert_eq!(
            joints(&waypoints[0]["q"]),
            joints(&path[0]),
            "{}",
            m["kind"]
        );
        let (first, last) = (&waypoints[0], &waypoints[waypoints.len() - 1]);
        assert_eq!(
            joints(&last["q"]),
            joints(&path[path.len() - 1]),
            "{}",
            m["kind"]
        );
        assert_eq!(first["t"], 0.0);
        assert!(
            joints(&first["qd"])
                .iter()
                .chain(&joints(&last["qd"]))
                .all(|v| *v == 0.0)
        );
        let times: Vec<f64> = waypoints.iter().map(|w| w["t"].as_f64().unwrap()).collect();
        assert!(
            times.windows(2).all(|t| t[1] > t[0]),
            "{}: {times:?}",
            m["kind"]
        );
        assert_eq!(m["duration_s"].as_f64(), times.last().copied());
        assert!((m["start_s"].as_f64().unwrap() - total).abs() < 1e-9);
        total += times[times.len() - 1];
        count += waypoints.len();
    }
    assert!((total - v["duration_s"].as_f64().unwrap()).abs() < 1e-9);
    // Each move's first waypoint after the first repeats the one before on the stream.
    assert_eq!(
        count - (moves.len() - 1),
        v["waypoints"].as_u64().unwrap() as usize
    );
    // The gripper commands ride on the close and release moves' first waypoints.
    for (kind, command) in [("close", "close"), ("release", "open")] {
        let m = moves.iter().find(|m| m["kind"] == kind).unwrap();
        assert_eq!(m["waypoints"][0]["gripper"]["command"], command, "{kind}");
    }
    let (code, _, stderr) = planner(&[&LID_FLIP[..], &["--waypoints"]].concat());
    assert_eq!(code, 2, "--waypoints without --json: {stderr}");
}
