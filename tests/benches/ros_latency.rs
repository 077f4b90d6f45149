//! The ROS 2 face's latency, against rclpy's own, in one run (every ROS process in a network
//! namespace with only a loopback, on a domain of its own):
//!
//! - `/joint_states` from the executor's tick to an rclpy callback: the stamp is the
//!   executor's sample time on the wall clock (its clock mapped by the smallest read delay
//!   `cell-ros` has seen, so the figure is at most that delay low), then
//! - the same topic from an rclpy publisher (stamped when it sends) to an rclpy callback:
//!   what a ROS 2 system's own hop costs here;
//! - a FollowJointTrajectory goal's send to the first `/joint_states` that moves, in rclpy.
//!
//! Run as root: `cargo bench -p cell-tests --bench ros_latency` (after `cargo build
//! --release --workspace`, which builds the binaries it spawns). Makes the rclpy venv on
//! its first run.

use std::process::{Child, Stdio};
use std::time::Duration;

use cell_tests::ros::{LoopbackOnly, rclpy_venv};
use cell_tests::{Terminated, scratch_dir, workspace_binary};
use serde_json::Value;

const DOMAIN: u16 = 31;
const SECONDS: f64 = 20.0;
const GOALS: usize = 20;

fn numbers(report: &Value, key: &str) -> Vec<f64> {
    report[key]
        .as_array()
        .unwrap_or_else(|| panic!("no {key} in {report}"))
        .iter()
        .map(|v| v.as_f64().unwrap() * 1e-6)
        .collect()
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn line(what: &str, mut ms: Vec<f64>) -> (f64, f64) {
    ms.sort_by(f64::total_cmp);
    let (p50, p99) = (percentile(&ms, 0.5), percentile(&ms, 0.99));
    println!(
        "{what:<44} n = {:>5}  p50 {p50:>7.3} ms  p99 {p99:>7.3} ms  max {:>7.3} ms",
        ms.len(),
        ms[ms.len() - 1]
    );
    (p50, p99)
}

fn main() {
    let venv = rclpy_venv();
    let ns = LoopbackOnly::create("bench").expect("a network namespace (run as root)");
    let dir = scratch_dir("ros-bench");
    let config = dir.join("cell.toml");
    std::fs::write(
        &config,
        format!("[ros]\nenabled = true\ndomain_id = {DOMAIN}\ncontrol = \"when_idle\"\n"),
    )
    .unwrap();
    std::fs::write(dir.join("none.toml"), "").unwrap();
    let run: Child = ns
        .command(&workspace_binary("cell"))
        .args([
            "run",
            "--serve",
            "--no-log",
            "--root",
            "ros-bench",
            "--config",
        ])
        .arg(&config)
        .arg("--tasks")
        .arg(dir.join("none.toml"))
        .current_dir(&dir)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let _cell = Terminated(vec![run]);
    std::thread::sleep(Duration::from_secs(3));
    let python = |args: &[&str]| -> Value {
        let out = ns
            .python(&venv, DOMAIN, "bench_states.py")
            .args(args)
            .output()
            .unwrap();
        let text = String::from_utf8_lossy(&out.stdout);
        text.lines()
            .rev()
            .find_map(|l| serde_json::from_str(l).ok())
            .unwrap_or_else(|| panic!("{text}{}", String::from_utf8_lossy(&out.stderr)))
    };
    let seconds = SECONDS.to_string();
    println!("/joint_states at 100 Hz, {SECONDS} s each; {GOALS} goals");
    let face = line(
        "executor tick → cell-ros → rclpy callback",
        numbers(&python(&["listen", &seconds]), "latency_ns"),
    );
    // The baseline, with the cell's face still publishing on the same topic: the rclpy
    // listener hears both, so take only the talker's (stamped within the last 50 ms of
    // the wall clock and ahead of any executor sample cannot be told apart: run the
    // talker on a domain of its own instead).
    let talker = ns
        .python(&venv, DOMAIN + 1, "bench_states.py")
        .args(["talk", &(SECONDS + 8.0).to_string()])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let _talker = Terminated(vec![talker]);
    let out = ns
        .python(&venv, DOMAIN + 1, "bench_states.py")
        .args(["listen", &seconds])
        .output()
        .unwrap();
    let baseline: Value = serde_json::from_slice(
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .last()
            .unwrap()
            .as_bytes(),
    )
    .unwrap();
    let rclpy = line(
        "rclpy publisher → rclpy callback (baseline)",
        numbers(&baseline, "latency_ns"),
    );
    println!(
        "ratio face / rclpy: p50 {:.2}×, p99 {:.2}×",
        face.0 / rclpy.0,
        face.1 / rclpy.1
    );
    line(
        "goal sent → first moving /joint_states",
        numbers(&python(&["goals", &GOALS.to_string()]), "first_motion_ns"),
    );
}
