//! The ROS 2 face through `cell run`, against real rclpy (Kilted, Fast DDS, from PyPI): every
//! ROS process of a test in a network namespace with only a loopback, on a domain of its own.

use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use cell_tests::ros::{LoopbackOnly, rclpy_venv};
use cell_tests::{Terminated, scratch_dir, spawn_with_lines, unique_root, workspace_binary};
use serde_json::Value;

/// The domain the tests' cell file names (not 0: the face must take it from the file).
const DOMAIN: u16 = 17;

/// One lid flip on the pin: about 20 s of motion.
const ONE_TASK: &str = "[[task]]\nname = \"lid flip\"\nobject = \"1t1p\"\nfrom = [0.45, -0.1, 0.0, 0]\nto = [0.5, 0.05, 0.5, 5]\nsupport = \"pin\"\n";

struct RosCell {
    ns: LoopbackOnly,
    dir: PathBuf,
    root: String,
}

impl RosCell {
    fn new(test: &str) -> Self {
        let ns = LoopbackOnly::create(test).unwrap_or_else(|e| {
            panic!("the ROS 2 tests run every ROS process in a network namespace with only a loopback and need root for it: {e}")
        });
        let dir = scratch_dir(test);
        std::fs::write(
            dir.join("cell.toml"),
            format!("[ros]\nenabled = true\ndomain_id = {DOMAIN}\n"),
        )
        .unwrap();
        std::fs::write(dir.join("tasks.toml"), ONE_TASK).unwrap();
        Self {
            ns,
            dir,
            root: unique_root(test),
        }
    }

    /// `cell run` of the one task in the namespace; stdout as lines, stderr into cell.err.
    fn run(&self) -> (Child, Receiver<String>) {
        let err = std::fs::File::create(self.dir.join("cell.err")).unwrap();
        spawn_with_lines(
            self.ns
                .command(&workspace_binary("cell"))
                .args(["run", "--no-log", "--root", &self.root, "--config"])
                .arg(self.dir.join("cell.toml"))
                .arg("--tasks")
                .arg(self.dir.join("tasks.toml"))
                .current_dir(&self.dir)
                .stderr(err),
        )
    }

    fn stderr(&self) -> String {
        std::fs::read_to_string(self.dir.join("cell.err")).unwrap_or_default()
    }

    /// `joint_states.py` listening for `seconds` after its first message.
    fn listen(&self, venv: &Path, seconds: f64) -> Child {
        self.ns
            .python(venv, DOMAIN, "joint_states.py")
            .arg(seconds.to_string())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start the rclpy listener")
    }
}

/// The listener's message lines and its summary.
fn heard(listener: Child, cell: &RosCell) -> (Vec<Value>, Value) {
    let out = listener.wait_with_output().expect("the rclpy listener");
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<Value> = text
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect();
    let summary = lines
        .iter()
        .find_map(|l| l.get("summary").cloned())
        .unwrap_or_else(|| {
            panic!(
                "the listener said no summary:\n{text}\n{}\ncell:\n{}",
                String::from_utf8_lossy(&out.stderr),
                cell.stderr()
            )
        });
    assert!(
        summary.get("error").is_none(),
        "{summary}\ncell:\n{}",
        cell.stderr()
    );
    let messages = lines
        .into_iter()
        .filter(|l| l.get("stamp_ns").is_some())
        .collect();
    (messages, summary)
}

fn numbers(v: &Value, key: &str) -> Vec<f64> {
    v[key]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// Every measured position vector the executor of `root`'s arm1 publishes while `run` is
/// set (read every 0.5 ms: the executor publishes every 4 ms), by its bits.
fn record_states(root: &str, run: Arc<AtomicBool>) -> std::thread::JoinHandle<HashSet<[u64; 6]>> {
    let root = root.to_string();
    std::thread::spawn(move || {
        let node =
            cell_ipc::services::create_node(&format!("ros-test-{}", std::process::id())).unwrap();
        let names = cell_ipc::ServiceNames::new(&root);
        let mut seen = HashSet::new();
        let mut states = None;
        while run.load(Ordering::Relaxed) {
            if states.is_none() {
                states = cell_ipc::services::state_subscriber(&node, &names, "arm1").ok();
            }
            if let Some(s) = states.as_ref().and_then(|s| s.latest().ok().flatten()) {
                seen.insert(s.positions_rad.map(f64::to_bits));
            }
            std::thread::sleep(Duration::from_micros(500));
        }
        seen
    })
}

#[test]
fn rclpy_hears_the_joint_states_of_the_executor_at_the_configured_rate() {
    let venv = rclpy_venv();
    let cell = RosCell::new("ros-states");
    let recording = Arc::new(AtomicBool::new(true));
    let recorder = record_states(&cell.root, recording.clone());
    let (run, lines) = cell.run();
    let mut guard = Terminated(vec![run]);
    let listener = cell.listen(&venv, 4.0);
    let (messages, summary) = heard(listener, &cell);
    recording.store(false, Ordering::Relaxed);
    let executor_states = recorder.join().unwrap();
    // The rate within 10 % of the cell file's 100 Hz.
    let rate = summary["rate_hz"].as_f64().unwrap();
    assert!((90.0..=110.0).contains(&rate), "{rate} Hz: {summary}");
    // The URDF's names, in order.
    let names: Vec<&str> = messages[0]["names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|n| n.as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6"
        ]
    );
    // The positions are the executor's (to the last digit or so the JSON between the
    // listener and this test keeps; a few may fall between the recorder's reads).
    let executor_states: Vec<[f64; 6]> = executor_states
        .into_iter()
        .map(|bits| bits.map(f64::from_bits))
        .collect();
    let found = messages
        .iter()
        .filter(|m| {
            let q: Vec<f64> = numbers(m, "positions");
            executor_states
                .iter()
                .any(|s| s.iter().zip(&q).all(|(a, b)| (a - b).abs() <= 1e-12))
        })
        .count();
    assert!(
        found * 100 >= messages.len() * 95,
        "{found} of {} messages carry a state the executor published",
        messages.len()
    );
    // The arm moved while the listener listened, and stamps follow the executor's ticks:
    // increasing, 10 ms apart at 100 Hz (whole ticks of 4 ms: 8 or 12 ms).
    let first = numbers(&messages[0], "positions");
    let last = numbers(messages.last().unwrap(), "positions");
    assert!(
        first.iter().zip(&last).any(|(a, b)| (a - b).abs() > 1e-3),
        "the arm never moved"
    );
    let stamps: Vec<i64> = messages
        .iter()
        .map(|m| m["stamp_ns"].as_i64().unwrap())
        .collect();
    let gaps: Vec<i64> = stamps.windows(2).map(|w| w[1] - w[0]).collect();
    assert!(gaps.iter().all(|g| *g > 0), "stamps go back: {gaps:?}");
    let mean = gaps.iter().sum::<i64>() as f64 / gaps.len() as f64;
    assert!((9.0e6..11.0e6).contains(&mean), "mean stamp gap {mean} ns");
    // The stamp is the executor's sample time on the wall clock: before the message
    // arrived, and not by more than a few ticks.
    for m in &messages {
        let age = m["received_ns"].as_i64().unwrap() - m["stamp_ns"].as_i64().unwrap();
        assert!(
            (0..100_000_000).contains(&age),
            "a message arrived {age} ns after its stamp"
        );
    }
    // Speed scaling: the executor's trajectory clock rate, in percent.
    assert_eq!(summary["speed_scaling"].as_f64(), Some(100.0), "{summary}");
    // What the face's participant announces to rclpy of its type.
    let publishers = summary["publishers"].as_array().unwrap();
    assert!(
        publishers
            .iter()
            .any(|p| p["node"] == "cell_ros" && p["type"] == "sensor_msgs/msg/JointState"),
        "{summary}"
    );
    let done = cell_tests::wait_for_line(
        &lines,
        "1 of 1 tasks succeeded",
        &cell.dir.join("cell.toml"),
    );
    assert!(done.iter().any(|l| l.contains("lid flip")), "{done:?}");
    let _ = guard.0.pop().map(|mut c| c.wait());
}

#[test]
fn a_killed_cell_ros_comes_back_and_leaves_the_running_task_alone() {
    let venv = rclpy_venv();
    let cell = RosCell::new("ros-kill");
    let (run, lines) = cell.run();
    let _guard = Terminated(vec![run]);
    let listener = cell.listen(&venv, 10.0);
    let config = cell.dir.join("cell.toml");
    // The task is under way (planned, moving) and the listener hears the first face.
    let started = Instant::now();
    while !cell.stderr().contains("planner: serving") {
        assert!(
            started.elapsed() < Duration::from_secs(60),
            "{}",
            cell.stderr()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_secs(3));
    let first = cell_tests::pid_of("cell-ros", &cell.root);
    cell_tests::signal_pid(first, "-KILL");
    while !cell.stderr().contains("cell: cell-ros restarted") {
        assert!(
            started.elapsed() < Duration::from_secs(90),
            "{}",
            cell.stderr()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_ne!(cell_tests::pid_of("cell-ros", &cell.root), first);
    // It died while the task ran, and the task was not touched.
    assert!(
        cell.stderr().contains(&format!(
            "cell-ros (pid {first}) was killed by signal 9 while serving lid flip"
        )),
        "{}",
        cell.stderr()
    );
    let (messages, _) = heard(listener, &cell);
    let summary = cell_tests::wait_for_line(&lines, "1 of 1 tasks succeeded", &config);
    let row = cell_tests::summary_row(&summary, "lid flip");
    assert!(row.ends_with("done"), "{row}");
    // The listener heard states before the kill and again from the new face after it.
    let received: Vec<i64> = messages
        .iter()
        .map(|m| m["received_ns"].as_i64().unwrap())
        .collect();
    let (at, gap) = received
        .windows(2)
        .enumerate()
        .map(|(i, w)| (i, w[1] - w[0]))
        .max_by_key(|(_, g)| *g)
        .unwrap();
    assert!(
        gap > 100_000_000,
        "no gap in the states: the face was not killed? ({gap} ns)"
    );
    assert!(
        at > 50 && received.len() - at > 50,
        "{at} states before the gap, {} after",
        received.len() - at
    );
}

#[test]
fn the_type_hashes_of_the_face_are_those_of_the_generated_packages() {
    let venv = rclpy_venv();
    // Every type the rosidl generator described, in the wheels and in the control_msgs
    // package built from the repository's definitions.
    let files = [
        "share/control_msgs/action/FollowJointTrajectory.json",
        "share/sensor_msgs/msg/JointState.json",
        "share/std_msgs/msg/Float64.json",
        "share/trajectory_msgs/msg/JointTrajectory.json",
        "share/action_msgs/srv/CancelGoal.json",
        "share/action_msgs/msg/GoalStatusArray.json",
        "share/cell_msgs/action/MovePart.json",
        "share/cell_msgs/msg/WorldState.json",
        "share/cell_msgs/srv/Command.json",
    ];
    let mut checked = 0;
    for file in files {
        let text =
            std::fs::read_to_string(venv.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        let description: Value = serde_json::from_str(&text).unwrap();
        for entry in description["type_hashes"].as_array().unwrap() {
            let name = entry["type_name"].as_str().unwrap();
            let theirs = entry["hash_string"].as_str().unwrap();
            let ours =
                cell_ros::type_hash::type_hash(name).unwrap_or_else(|e| panic!("{name}: {e}"));
            assert_eq!(ours, theirs, "{name} (from {file})");
            checked += 1;
        }
    }
    assert!(checked >= 30, "only {checked} types checked");
    // What `cell-ros --type-hashes` lists is these.
    let out = std::process::Command::new(workspace_binary("cell-ros"))
        .arg("--type-hashes")
        .output()
        .unwrap();
    for line in String::from_utf8(out.stdout).unwrap().lines() {
        let (name, hash) = line.split_once(' ').unwrap();
        assert_eq!(
            cell_ros::type_hash::type_hash(name).unwrap(),
            hash,
            "{line}"
        );
    }
}
