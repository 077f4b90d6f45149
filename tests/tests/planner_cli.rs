//! The `planner` binary as a user runs it: JSON shapes and exit statuses.

use serde_json::Value;

use cell_tests::LID_FLIP;

fn planner(args: &[&str]) -> (i32, String, String) {
    cell_tests::run_to_end(cell_tests::cell_command("planner").args(args))
}

#[test]
fn plan_json_reports_a_sequence_with_moments_and_motion() {
    let (code, stdout, stderr) = planner(&[&LID_FLIP[..], &["--json"]].concat());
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

/// `--alternatives 3`: three distinct plans (another first transfer each), cheapest to
/// execute first, and the report is the cheapest's.
#[test]
fn alternatives_are_distinct_and_ordered_by_their_motion_time() {
    let (code, stdout, stderr) = planner(
        &[
            &LID_FLIP[..],
            &["--support", "pin", "--alternatives", "3", "--json"],
        ]
        .concat(),
    );
    assert_eq!(code, 0, "{stderr}");
    let v: Value = serde_json::from_str(&stdout).unwrap();
    let alternatives = v["alternatives"].as_array().unwrap();
    assert_eq!(alternatives.len(), 3, "{stdout}");
    let costs: Vec<f64> = alternatives
        .iter()
        .map(|a| a["cost_s"].as_f64().unwrap())
        .collect();
    assert!(costs.windows(2).all(|w| w[0] <= w[1]), "{costs:?}");
    assert!((v["duration_s"].as_f64().unwrap() - costs[0]).abs() < 1e-9);
    let firsts: Vec<(String, u64)> = alternatives
        .iter()
        .map(|a| {
            (
                a["sequence"][1].to_string(),
                a["grasps"][0].as_u64().unwrap(),
            )
        })
        .collect();
    for (i, a) in firsts.iter().enumerate() {
        assert!(!firsts[..i].contains(a), "{firsts:?}");
    }
    let mut found: Vec<u64> = alternatives
        .iter()
        .map(|a| a["found"].as_u64().unwrap())
        .collect();
    found.sort_unstable();
    assert_eq!(found, [0, 1, 2]);
    let (code, _, stderr) = planner(&[
        "plan",
        "--object",
        "l",
        "--from",
        "0.6,-0.3,0.3,0",
        "--to",
        "0.65,-0.1,1.2,2",
        "--alternatives",
        "11",
    ]);
    assert_eq!(code, 1);
    assert!(
        stderr.contains("--alternatives 11: give 1 to 10"),
        "{stderr}"
    );
}

/// `--alternatives 3 --no-motion`: the sequences alone, ranked by the joint-distance bound
/// on their execution time, which the same plans' motion never beats.
#[test]
fn without_motion_alternatives_are_ranked_by_a_bound_their_motion_respects() {
    let run = |extra: &[&str]| {
        let args = [
            &LID_FLIP[..],
            &["--support", "pin", "--alternatives", "3", "--json"],
            extra,
        ]
        .concat();
        let (code, stdout, stderr) = planner(&args);
        assert_eq!(code, 0, "{stderr}");
        let v: Value = serde_json::from_str(&stdout).unwrap();
        v["alternatives"].as_array().unwrap().clone()
    };
    let bounded = run(&["--no-motion"]);
    assert_eq!(bounded.len(), 3);
    let bounds: Vec<f64> = bounded
        .iter()
        .map(|a| a["cost_s"].as_f64().unwrap())
        .collect();
    assert!(bounds.windows(2).all(|w| w[0] <= w[1]), "{bounds:?}");
    assert!(bounds[0] > 0.5, "{bounds:?}");
    for a in &bounded {
        assert_eq!(a["cost_of"], "joint_distance_bound");
    }
    // The same searches with motion: each sequence's motion takes at least its bound.
    let mut compared = 0;
    for timed in run(&[]) {
        assert_eq!(timed["cost_of"], "motion");
        let same = bounded
            .iter()
            .find(|b| b["sequence"] == timed["sequence"] && b["grasps"] == timed["grasps"]);
        if let Some(b) = same {
            let (bound, motion) = (
                b["cost_s"].as_f64().unwrap(),
                timed["cost_s"].as_f64().unwrap(),
            );
            assert!(
                bound <= motion,
                "bound {bound} s over the motion's {motion} s"
            );
            compared += 1;
        }
    }
    assert!(
        compared >= 1,
        "no sequence found both with and without motion"
    );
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
    // Every lean the construction finds for a 40 mm pin, not only the ones physics keeps
    // (none of the `l`'s holds nudged on a 40 mm pin).
    let cell = cell_tests::scratch_dir("placements-json").join("cell.toml");
    std::fs::write(&cell, "[planner]\nrobust_placements = false\n").unwrap();
    let (code, stdout, stderr) = planner(&[
        "--config",
        cell.to_str().unwrap(),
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

#[test]
fn a_placement_the_part_does_not_have_is_bad_input_naming_the_range() {
    let (code, stdout, stderr) = planner(&[
        "plan",
        "--object",
        "l",
        "--from",
        "0.5,0,0,9",
        "--to",
        "0.5,0.1,0,1",
    ]);
    assert_eq!(code, 1, "{stdout}");
    assert!(
        stderr.contains("--from: placement 9 is out of range: `l` has 5 planar placements (0 … 4)"),
        "{stderr}"
    );
}

#[test]
fn a_pose_off_the_table_is_bad_input_naming_the_table() {
    let (code, _, stderr) = planner(&[
        "plan",
        "--object",
        "l",
        "--from",
        "0.5,0,0,0",
        "--to",
        "40,0,0,1",
    ]);
    assert_eq!(code, 1);
    assert!(
        stderr.contains(
            "--to: (40, 0) m is off the table, which spans x 0.15 … 0.95 m and y -0.6 … 0.6 m"
        ),
        "{stderr}"
    );
}

#[test]
fn an_ik_seed_outside_the_joint_limits_is_refused() {
    let (code, stdout, stderr) = planner(&[
        "ik",
        "--pose",
        "0.5,0,0.5,0,1,0,0",
        "--seed",
        "100,0,0,0,1.5,0",
    ]);
    assert_eq!(code, 1, "{stdout}");
    assert!(
        stderr.contains("--seed: J1 = 100 rad is outside"),
        "{stderr}"
    );
}

#[test]
fn a_negative_value_reaches_the_range_check() {
    let (code, _, stderr) = planner(&[
        "placements",
        "--object",
        "l",
        "--support",
        "pin",
        "--mu",
        "-1",
    ]);
    assert_eq!(code, 1);
    assert!(stderr.contains("--mu -1 is outside"), "{stderr}");
}

#[test]
fn output_into_a_closed_pipe_ends_quietly() {
    use std::io::Read;
    // About 340 kB of JSON: far more than a pipe holds, so the writer meets the closed end.
    let mut child = cell_tests::cell_command("planner")
        .args(["grasps", "--object", "cross", "--density", "64", "--json"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = [0u8; 4096];
    child.stdout.take().unwrap().read_exact(&mut first).unwrap();
    // The reader is gone, as `| head -c 4096` leaves it.
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!stderr.contains("panicked"), "{stderr}");
    use std::os::unix::process::ExitStatusExt;
    assert!(
        out.status.success() || out.status.signal() == Some(libc_sigpipe()),
        "{:?} {stderr}",
        out.status
    );
}

/// SIGPIPE's number on Linux.
fn libc_sigpipe() -> i32 {
    13
}

/// A 50 mm cube as a CAD tool exports it: ASCII STL in millimetres.
fn cube_stl_in_millimetres(path: &std::path::Path) {
    let c = |i: usize| if i == 1 { 50.0 } else { 0.0 };
    let corner = |bits: usize| [c(bits & 1), c((bits >> 1) & 1), c((bits >> 2) & 1)];
    // Each face as two triangles, counter-clockwise seen from outside.
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let mut text = String::from("solid cube\n");
    for q in quads {
        for tri in [[q[0], q[1], q[2]], [q[0], q[2], q[3]]] {
            text.push_str("facet normal 0 0 0\nouter loop\n");
            for v in tri {
                let p = corner(v);
                text.push_str(&format!("vertex {} {} {}\n", p[0], p[1], p[2]));
            }
            text.push_str("endloop\nendfacet\n");
        }
    }
    text.push_str("endsolid cube\n");
    std::fs::write(path, text).unwrap();
}

/// `planner placements` of a file in millimetres, flat on the table.
fn planar_in_millimetres(file: &str) -> [&str; 7] {
    [
        "placements",
        "--object",
        file,
        "--support",
        "planar",
        "--scale",
        "0.001",
    ]
}

#[test]
fn a_mesh_in_millimetres_is_refused_with_a_hint_that_works() {
    let path = cell_tests::scratch_dir("mm-cube").join("cube_mm.stl");
    cube_stl_in_millimetres(&path);
    let file = path.to_str().unwrap();
    let (code, _, stderr) = planner(&["placements", "--object", file, "--support", "planar"]);
    assert_eq!(code, 1);
    assert!(stderr.contains("pass --scale 0.001"), "{stderr}");
    let (code, stdout, stderr) = planner(&[&planar_in_millimetres(file)[..], &["--json"]].concat());
    assert_eq!(code, 0, "{stderr}");
    let v: Value = serde_json::from_str(&stdout).unwrap();
    assert!(!v["placements"].as_array().unwrap().is_empty(), "{stdout}");
}

#[test]
fn a_330k_triangle_sphere_gets_its_planar_placements_and_a_larger_mesh_is_refused() {
    let dir = cell_tests::scratch_dir("big-mesh");
    let sphere = dir.join("sphere.stl");
    let count = cell_tests::meshes::write_sphere_stl(&sphere, 330_000, 0.05).unwrap();
    assert!((320_000..340_000).contains(&count), "{count}");
    let file = sphere.to_str().unwrap();
    let (code, stdout, stderr) = planner(&[
        "placements",
        "--object",
        file,
        "--support",
        "planar",
        "--json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    // A ball rolls: no facet of it holds the centre of mass with the stability margin.
    let v: Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(
        v["placements"].as_array().map(Vec::len),
        Some(0),
        "{stdout}"
    );
    // Past the limit: refused at once, with the size and what to do.
    let limit = cell_planner::object::MAX_TRIANGLES;
    let large = dir.join("large.stl");
    let count = cell_tests::meshes::write_sphere_stl(&large, limit + 50_000, 0.05).unwrap();
    assert!(count > limit, "{count}");
    let file = large.to_str().unwrap();
    let (code, _, stderr) = planner(&["placements", "--object", file, "--support", "planar"]);
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.contains(&format!("has {count} triangles"))
            && stderr.contains(&format!("up to {limit}"))
            && stderr.contains("simplify"),
        "{stderr}"
    );
}

#[test]
fn a_file_of_two_separate_parts_is_refused_as_such() {
    let dir = cell_tests::scratch_dir("two-parts");
    let one = dir.join("one.stl");
    cube_stl_in_millimetres(&one);
    // The same cube twice, the second 100 mm along x: one file, two bodies.
    let text = std::fs::read_to_string(&one).unwrap();
    let moved: String = text
        .lines()
        .map(|l| match l.strip_prefix("vertex ") {
            Some(rest) => {
                let c: Vec<f64> = rest.split(' ').map(|v| v.parse().unwrap()).collect();
                format!("vertex {} {} {}\n", c[0] + 100.0, c[1], c[2])
            }
            None => format!("{l}\n"),
        })
        .collect();
    let two = dir.join("two.stl");
    std::fs::write(
        &two,
        text.replace("endsolid cube\n", "") + &moved.replacen("solid cube\n", "", 1),
    )
    .unwrap();
    let file = two.to_str().unwrap();
    let (code, _, stderr) = planner(&planar_in_millimetres(file));
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("2 separate pieces"), "{stderr}");
}
