//! The `planner` binary as a user runs it: JSON shapes and exit statuses.

use serde_json::Value;

fn planner(args: &[&str]) -> (i32, String, String) {
    cell_tests::run_to_end(cell_tests::cell_command("planner").args(args))
}

#[test]
fn plan_json_reports_a_sequence_with_moments_and_motion() {
    let (code, stdout, stderr) = planner(&[
        "plan",
        "--object",
        "1t1p",
        "--from",
        "0.45,-0.1,0,0",
        "--to",
        "0.5,0.05,0.5,5",
        "--json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let v: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["success"], true);
    assert_eq!(v["reason"], Value::Null);
    let regrasps = v["regrasps"].as_u64().unwrap();
    let moments = v["moments"].as_array().unwrap();
    // One pick and one place per transfer; transfers = regrasps + 1.
    assert_eq!(moments.len() as u64, 2 * (regrasps + 1));
    for m in moments {
        assert!(matches!(m["kind"].as_str(), Some("pick" | "place")));
        assert_eq!(m["joints"].as_array().unwrap().len(), 6);
        assert_eq!(m["tcp"]["translation_m"].as_array().unwrap().len(), 3);
    }
    assert!(v["waypoints"].as_u64().unwrap() > 10);
    assert!(v["duration_s"].as_f64().unwrap() > 1.0);
    assert!(v["timings_ms"]["search"].as_f64().is_some());
}

#[test]
fn an_unreachable_start_exits_2_with_the_reason() {
    let (code, stdout, _) = planner(&[
        "plan",
        "--object",
        "l",
        "--from",
        "0.93,0.55,0,0",
        "--to",
        "0.5,0,0,1",
        "--json",
    ]);
    assert_eq!(code, 2);
    let v: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["success"], false);
    assert_eq!(v["reason"], "start_unreachable");
}

#[test]
fn bad_input_exits_1_and_says_what_is_expected() {
    let (code, _, stderr) = planner(&[
        "plan",
        "--object",
        "l",
        "--from",
        "0.5,0",
        "--to",
        "0.5,0,0,1",
    ]);
    assert_eq!(code, 1);
    assert!(
        stderr.contains("--from: got 2 values, expected 4"),
        "{stderr}"
    );
    let (code, _, stderr) = planner(&["placements", "--object", "teapot", "--support", "pin"]);
    assert_eq!(code, 1);
    assert!(stderr.contains("unknown object `teapot`"), "{stderr}");
}

#[test]
fn placements_json_has_the_documented_fields() {
    let (code, stdout, stderr) = planner(&[
        "placements",
        "--object",
        "l",
        "--support",
        "pin",
        "--pin-length",
        "0.04",
        "--json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let v: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(v["support"], "pin");
    assert_eq!(v["pin_length_m"], 0.04);
    let list = v["placements"].as_array().unwrap();
    assert!(!list.is_empty());
    for p in list {
        assert_eq!(p["kind"], "pin");
        let tip = p["pin_tip_m"].as_array().unwrap();
        assert!((tip[2].as_f64().unwrap() - 0.04).abs() < 1e-9);
        assert_eq!(p["contacts_m"].as_array().unwrap().len(), 3);
        assert_eq!(p["rotation_xyzw"].as_array().unwrap().len(), 4);
    }
}

#[test]
fn fk_output_fed_to_ik_returns_the_joints() {
    let q = "0.4,0.3,-0.5,1.0,0.6,-0.8";
    let (code, stdout, _) = planner(&["fk", "--joints", q]);
    assert_eq!(code, 0);
    let fk: Value = serde_json::from_str(&stdout).unwrap();
    let mut pose: Vec<f64> = serde_json::from_value(fk["flange"]["translation_m"].clone()).unwrap();
    pose.extend(serde_json::from_value::<Vec<f64>>(fk["flange"]["rotation_xyzw"].clone()).unwrap());
    let pose = pose
        .iter()
        .map(|v| format!("{v:.17}"))
        .collect::<Vec<_>>()
        .join(",");
    let (code, stdout, _) = planner(&["ik", "--pose", &pose]);
    assert_eq!(code, 0);
    let ik: Value = serde_json::from_str(&stdout).unwrap();
    let wanted: Vec<f64> = q.split(',').map(|s| s.parse().unwrap()).collect();
    let found = ik["solutions"].as_array().unwrap().iter().any(|s| {
        s.as_array()
            .unwrap()
            .iter()
            .zip(&wanted)
            .all(|(a, b)| (a.as_f64().unwrap() - b).abs() < 1e-9)
    });
    assert!(found, "{stdout}");
}
