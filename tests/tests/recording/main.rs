//! The recording of a default `cell run`, read back with rerun's own decoder: the robot
//! moves, the part ends at the last task's goal, the plan's placements, grasps and graph are
//! there, the joint series has as many samples as the rate limit allows, and the file is
//! one the viewer reads as written (`recording_problems`: every column of its declared
//! type, a footer that indexes every chunk) — checked with the rerun crates the workspace
//! builds, so the tests need no rerun CLI.

use std::collections::HashMap;
use std::io::BufReader;
use std::path::Path;
use std::process::Command;

use cell_config::{CellConfig, parse_tasks};
use cell_planner::graph::PartPlan;
use cell_planner::plan::RequestPlanner;
use cell_robot::RobotModel;
use nalgebra::Isometry3;
use re_log_encoding::DecoderApp;
use rerun::log::{Chunk, LogMsg};

mod read;
mod rrd_check;

use read::{TIMELINE, chunks_by_entity, has_component, poses, sample_times};
use rrd_check::recording_problems;

/// The world pose of the last default task's goal, as the planner defines it.
fn last_goal() -> Isometry3<f64> {
    let config = CellConfig::default();
    let tasks = parse_tasks(cell_config::DEFAULT_TASKS_TOML, "tasks").expect("tasks");
    let task = tasks.last().expect("a task");
    let robot = RobotModel::builtin().expect("robot");
    let mut planner = RequestPlanner::new(&config, robot, &config.arms[0]);
    let (part, _) = planner.part(&task.object, task.scale).expect("part");
    let [x, y, yaw, placement] = task.to;
    PartPlan::world_pose(
        &part.planar[placement as usize],
        x,
        y,
        yaw,
        config.table.surface_z_m,
    )
}

/// "logging arm1: N samples logged, D dropped" → (N, D).
fn logged_and_dropped(summary: &str) -> (u64, u64) {
    let line = summary
        .lines()
        .find(|l| l.starts_with("logging arm1:"))
        .unwrap_or_else(|| panic!("no logging line in {summary}"));
    let numbers: Vec<u64> = line
        .split(|c: char| !c.is_ascii_digit())
        .filter_map(|w| w.parse().ok())
        .collect();
    // The arm's name carries a digit: "1", then N, then D.
    (numbers[1], numbers[2])
}

/// Runs workspace binary `name` in a scratch folder; its stdout and the folder, after
/// checking it succeeded.
fn run_in_scratch(name: &str, args: &[&str]) -> (String, std::path::PathBuf) {
    let mut command = cell_tests::cell_command(name);
    let out = command.args(args).output().expect("run the binary");
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{name} {args:?}: {stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let dir = command
        .get_current_dir()
        .expect("scratch folder")
        .to_path_buf();
    (stdout, dir)
}

/// The recording a cell on service root `root` writes from its scratch folder: out/cell.rrd
/// named for the root.
fn recording_of(root: &str) -> String {
    format!("out/cell.{root}.rrd")
}

/// The files of `dir`/out other than `keep`: per-process files left unmerged.
fn unmerged(dir: &Path, keep: &[String]) -> Vec<String> {
    std::fs::read_dir(dir.join("out"))
        .unwrap()
        .flatten()
        .map(|e| format!("out/{}", e.file_name().to_string_lossy()))
        .filter(|n| !keep.contains(n))
        .collect()
}

#[test]
fn the_recording_of_a_default_run_holds_the_whole_cell() {
    let root = cell_tests::unique_root("recording");
    let (stdout, dir) = run_in_scratch("cell", &["run", "--root", &root]);
    let name = recording_of(&root);
    let file = dir.join(&name);
    assert!(
        stdout.contains(&format!("recording written to {name}")),
        "{stdout}"
    );
    assert!(!stdout.contains("cut short"), "{stdout}");
    let leftovers = unmerged(&dir, &[name]);
    assert!(
        leftovers.is_empty(),
        "per-process files not merged: {leftovers:?}"
    );
    let chunks = chunks_by_entity(&file);

    // The robot moves: a link's pose takes many different values over the executor clock.
    let link = poses(&chunks, "/world/arm1/robot/link_3");
    assert!(link.len() > 100, "{} link_3 poses", link.len());
    let moved = link.iter().any(|(_, p)| {
        (p.translation.vector - link[0].1.translation.vector).norm() > 0.05
            || p.rotation.angle_to(&link[0].1.rotation) > 0.1
    });
    assert!(moved, "link_3 never moved");

    // The part's last logged pose is the last task's goal.
    let part = poses(&chunks, "/world/parts/arm1");
    let (_, last) = part.last().expect("part poses");
    let goal = last_goal();
    let error = goal.inverse() * last;
    assert!(
        error.translation.vector.norm() < 1e-3 && error.rotation.angle() < 1f64.to_radians(),
        "part ends at {last:?}, goal {goal:?}"
    );

    assert_plans_and_scene_logged(&chunks);
    assert_joint_series_at_its_rate(&chunks, &stdout);

    // The viewer reads the file as it was written.
    assert_eq!(recording_problems(&file), Vec::<String>::new());
}

/// The plans' placements, grasps and the regrasp graph, the scene, the grasp weld and
/// the part's speed are in the recording.
fn assert_plans_and_scene_logged(chunks: &HashMap<String, Vec<Chunk>>) {
    // The plans' placements, grasps and the regrasp graph.
    assert!(has_component(
        chunks,
        "/world/plans/arm1/step_0/part",
        "Mesh3D:vertex_positions"
    ));
    assert!(has_component(
        chunks,
        "/world/plans/arm1/step_0/grasps",
        "LineStrips3D:strips"
    ));
    assert!(has_component(chunks, "/graph/arm1", "GraphNodes:node_ids"));
    assert!(has_component(chunks, "/graph/arm1", "GraphEdges:edges"));
    assert!(has_component(
        chunks,
        "/world/parts/arm1",
        "Mesh3D:vertex_positions"
    ));
    assert!(has_component(chunks, "/world/pin", "Cylinders3D:lengths"));
    // The grasp weld while held, and the part's speed as it settles.
    assert!(has_component(
        chunks,
        "/world/arm1/gripper/weld",
        "LineStrips3D:strips"
    ));
    let speeds = sample_times(chunks, "/series/arm1/part_speed_mm_s", TIMELINE);
    assert!(speeds.len() > 100, "{} part speed samples", speeds.len());
    assert!(has_component(chunks, "/log/arm1", "TextLog:text"));
}

/// The joint series holds the rate limit's samples over the run (the summary in `stdout`
/// says how many were logged and dropped), plus the ones sent at once at transitions.
fn assert_joint_series_at_its_rate(chunks: &HashMap<String, Vec<Chunk>>, stdout: &str) {
    // The joint series: the rate limit (50 Hz) over the run, plus the samples sent at once
    // for mode, plan and grip changes (those follow another sample closer than the
    // period), less what was dropped.
    let rate = CellConfig::default().logging.state_rate_hz;
    let times = sample_times(chunks, "/series/arm1/joints_measured_rad", TIMELINE);
    let (logged, dropped) = logged_and_dropped(stdout);
    let span_s = (times[times.len() - 1] - times[0]) as f64 * 1e-9;
    // As the tap decides: a sample at least a period after the last regular one is regular.
    let period_ns = (1e9 / rate) as i64;
    let mut last_regular = i64::MIN / 2;
    let mut extra = 0;
    for &t in &times {
        if t - last_regular >= period_ns - 1_000_000 {
            last_regular = t;
        } else {
            extra += 1;
        }
    }
    let regular = (times.len() - extra) as f64;
    assert!(
        times.len() as u64 >= logged,
        "{} samples in the file, {logged} logged by the time of the summary",
        times.len()
    );
    assert!(
        regular >= 0.95 * rate * span_s - dropped as f64 && regular <= rate * span_s + 2.0,
        "{regular} regular samples (and {extra} at transitions) over {span_s:.1} s at {rate} Hz, {dropped} dropped"
    );
    assert!(
        extra < times.len() / 4,
        "{extra} of {} samples at transitions",
        times.len()
    );
}

#[test]
fn two_cells_on_two_roots_in_one_folder_write_two_recordings() {
    let dir = cell_tests::scratch_dir("two-recordings");
    let roots = [
        cell_tests::unique_root("rec-a"),
        cell_tests::unique_root("rec-b"),
    ];
    let runs: Vec<_> = roots
        .iter()
        .map(|root| {
            Command::new(cell_tests::workspace_binary("cell"))
                .args(["run", "--root", root])
                .current_dir(&dir)
                .stdout(std::process::Stdio::piped())
                .stderr(std::process::Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    let names: Vec<String> = roots.iter().map(|r| recording_of(r)).collect();
    for (run, name) in runs.into_iter().zip(&names) {
        let out = run.wait_with_output().unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout);
        assert!(
            out.status.success(),
            "{stdout}\n{}",
            String::from_utf8_lossy(&out.stderr)
        );
        assert!(stdout.contains("3 of 3 tasks succeeded"), "{stdout}");
        assert!(
            stdout.contains(&format!("recording written to {name}")),
            "{stdout}"
        );
        // Each file holds its own cell's arm: decodable, with the robot in it.
        let chunks = chunks_by_entity(&dir.join(name));
        assert!(poses(&chunks, "/world/arm1/robot/link_3").len() > 100);
        assert_eq!(recording_problems(&dir.join(name)), Vec::<String>::new());
    }
    assert_eq!(unmerged(&dir, &names), Vec::<String>::new());
}

#[test]
fn inspect_logs_every_placement_with_its_grasps_and_the_placement_graph() {
    let (_, dir) = run_in_scratch(
        "planner",
        &[
            "inspect",
            "--object",
            "1t1p",
            "--support",
            "mixed",
            "--out",
            "lid.rrd",
        ],
    );
    let file = dir.join("lid.rrd");
    assert_eq!(recording_problems(&file), Vec::<String>::new());
    let chunks = chunks_by_entity(&file);

    let config = CellConfig::default();
    let robot = RobotModel::builtin().expect("robot");
    let mut planner = RequestPlanner::new(&config, robot, &config.arms[0]);
    let (part, _) = planner.part("1t1p", 1.0).expect("part");
    let count = |prefix: &str| {
        chunks
            .keys()
            .filter(|e| {
                e.strip_prefix(prefix)
                    .and_then(|rest| rest.strip_suffix("/part"))
                    .is_some_and(|n| n.parse::<usize>().is_ok())
            })
            .count()
    };
    assert_eq!(count("/inspect/P"), part.planar.len());
    assert_eq!(count("/inspect/Q"), part.pin.len());
    for (i, _) in part.pin.iter().enumerate() {
        let entity = format!("/inspect/Q{i}");
        assert!(has_component(
            &chunks,
            &format!("{entity}/part"),
            "Mesh3D:vertex_positions"
        ));
        assert!(has_component(
            &chunks,
            &format!("{entity}/part/grasps"),
            "LineStrips3D:strips"
        ));
        assert!(has_component(
            &chunks,
            &format!("{entity}/pin"),
            "LineStrips3D:strips"
        ));
    }
    // One graph node per placement.
    let nodes: usize = chunks["/graph/object"]
        .iter()
        .flat_map(|c| {
            c.iter_component::<rerun::components::GraphNode>(
                rerun::GraphNodes::descriptor_node_ids().component,
            )
        })
        .map(|batch| batch.len())
        .sum();
    assert_eq!(nodes, part.planar.len() + part.pin.len());
    assert!(has_component(&chunks, "/graph/object", "GraphEdges:edges"));
}

/// A recording of `rows` scalars at `entity`, one chunk a row so the file holds many
/// messages.
fn write_scalars(path: &Path, entity: &str, rows: usize) -> std::path::PathBuf {
    let stream = rerun::RecordingStreamBuilder::new(cell_recording::APPLICATION_ID)
        .recording_id("merge-test")
        .save(path)
        .expect("file sink");
    for i in 0..rows {
        stream.set_time_sequence("step", i as i64);
        stream
            .log(entity, &rerun::Scalars::single(i as f64))
            .expect("log");
        stream.flush_blocking().expect("flush");
    }
    drop(stream);
    path.to_path_buf()
}

/// The recording check finds what the viewer would trip on: a sound file passes, a file
/// cut short has no footer, and a column of text filed as the scalars of `Scalars` is
/// named with its entity.
#[test]
fn the_recording_check_refuses_a_cut_file_and_a_mistyped_column() {
    let dir = cell_tests::scratch_dir("recording-check");
    let sound = write_scalars(&dir.join("sound.rrd"), "a", 10);
    assert_eq!(recording_problems(&sound), Vec::<String>::new());

    let cut = dir.join("cut.rrd");
    let bytes = std::fs::read(&sound).unwrap();
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let problems = recording_problems(&cut);
    assert!(
        problems.iter().any(|p| p.contains("no footer")),
        "{problems:?}"
    );

    let mistyped = dir.join("mistyped.rrd");
    let stream = rerun::RecordingStreamBuilder::new(cell_recording::APPLICATION_ID)
        .save(&mistyped)
        .expect("file sink");
    let text: rerun::external::arrow::array::ArrayRef =
        std::sync::Arc::new(rerun::external::arrow::array::StringArray::from(vec![
            "not a number",
        ]));
    stream
        .log_serialized_batches(
            "b",
            false,
            [rerun::SerializedComponentBatch::new(
                text,
                rerun::Scalars::descriptor_scalars(),
            )],
        )
        .expect("log");
    drop(stream);
    let problems = recording_problems(&mistyped);
    assert!(
        problems
            .iter()
            .any(|p| p.starts_with("/b:Scalars:scalars: rows are not rerun.components.Scalar")),
        "{problems:?}"
    );
}

/// Two processes' files of one recording, the second cut short as a killed process
/// leaves it: the merge keeps both up to the break and announces the recording once.
#[test]
fn merging_keeps_a_file_cut_short_and_announces_the_recording_once() {
    let dir = cell_tests::scratch_dir("merge");
    let write =
        |name: &str, entity: &str, rows: usize| write_scalars(&dir.join(name), entity, rows);
    let first = write("a.rrd", "a", 20);
    let second = write("b.rrd", "b", 20);
    let bytes = std::fs::read(&second).unwrap();
    std::fs::write(&second, &bytes[..bytes.len() * 2 / 3]).unwrap();

    let merged = dir.join("merged.rrd");
    let missing = dir.join("never-written.rrd");
    let report =
        cell_recording::merge_files(&[first.clone(), second.clone(), missing.clone()], &merged)
            .expect("merge");
    assert_eq!(report.missing, [missing]);
    assert_eq!(report.cut_short, [second]);

    let chunks = chunks_by_entity(&merged);
    let a_rows = sample_times(&chunks, "/a", "step").len();
    let b_rows = sample_times(&chunks, "/b", "step").len();
    assert_eq!(a_rows, 20);
    assert!((1..20).contains(&b_rows), "{b_rows} rows of the cut file");
    let file = std::fs::File::open(&merged).unwrap();
    let announcements = DecoderApp::decode_lazy(BufReader::new(file))
        .filter(|m| matches!(m, Ok(LogMsg::SetStoreInfo(_))))
        .count();
    assert_eq!(announcements, 1);
}

/// Every text logged at `entity` (TextLog), in file order.
fn texts(chunks: &HashMap<String, Vec<Chunk>>, entity: &str) -> Vec<String> {
    let component = rerun::TextLog::descriptor_text().component;
    chunks
        .get(entity)
        .into_iter()
        .flatten()
        .flat_map(|c| c.iter_component::<rerun::components::Text>(component))
        .flat_map(|batch| {
            batch
                .iter()
                .map(|t| t.as_str().to_string())
                .collect::<Vec<_>>()
        })
        .collect()
}

/// A request whose first choice of transfer fails in motion (its retreat line is blocked)
/// and is planned again without it: the recording names that banned transfer with its
/// motion failure under `graph/arm1/rejected`, beside the grasps found infeasible and
/// why, and the task is done.
#[test]
fn the_candidates_a_request_dropped_are_in_the_recording_with_their_reasons() {
    let tasks = cell_tests::scratch_dir("rejected").join("tasks.toml");
    std::fs::write(
        &tasks,
        "[[task]]\nname = \"L past a blocked retreat\"\nobject = \"l\"\nfrom = [0.45, 0.1, 0.3, 0]\nto = [0.5, 0.05, 1.0, 1]\n",
    )
    .unwrap();
    let root = cell_tests::unique_root("rejected");
    let tasks = tasks.to_str().unwrap();
    let (stdout, dir) = run_in_scratch("cell", &["run", "--root", &root, "--tasks", tasks]);
    assert!(stdout.contains("1 of 1 tasks succeeded"), "{stdout}");
    let file = dir.join(recording_of(&root));
    assert_eq!(recording_problems(&file), Vec::<String>::new());
    let rejected = texts(&chunks_by_entity(&file), "/graph/arm1/rejected");
    assert!(
        rejected
            .iter()
            .any(|t| t.contains("candidates dropped: 1 transfers banned after a motion failure")),
        "{rejected:#?}"
    );
    assert!(
        rejected.iter().any(
            |t| t.starts_with("banned transfer start, planar placement 0")
                && t.contains("its motion failed (transfer 0: the retreat line is impossible")
        ),
        "{rejected:#?}"
    );
    assert!(
        rejected
            .iter()
            .any(|t| t.starts_with("grasp ") && t.contains(": collision at the")),
        "{rejected:#?}"
    );
}
