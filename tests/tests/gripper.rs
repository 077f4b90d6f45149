//! The cell with a Robotiq 2F-85 over Modbus: `cell run` with `[gripper] driver =
//! "robotiq"` activates the gripper, closes and opens it over the wire, and takes the
//! grip from what the gripper reports (gOBJ). `gripper-sim` plays the gripper, over TCP
//! and over RTU on a pseudo-terminal; a killed one faults the arm with `gripper_silent`
//! and a restarted one serves the next task; an injected fault faults it with
//! `gripper_fault` and the code; a close on nothing ends `grasp_missed`; noise on the
//! line is counted and changes nothing.

use std::path::{Path, PathBuf};
use std::process::{Child, Stdio};

use std::time::{Duration, Instant};

use cell_tests::unique_root;

/// One cell at a time: each runs planner, executor, physics and gripper-sim on 2 cores.
fn one_cell_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    static CELL: std::sync::Mutex<()> = std::sync::Mutex::new(());
    CELL.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// A TCP port for test `k` of this run, distinct per test and per concurrent run.
fn port(k: u16) -> u16 {
    40_000 + (std::process::id() % 3000) as u16 * 8 + k
}

/// How the tests' gripper is reached.
enum Line {
    Tcp(u16),
    /// RTU on a pseudo-terminal linked at this path.
    Rtu(PathBuf),
}

/// The default cell with a Robotiq gripper on `line`; `cell run` starts gripper-sim
/// when `simulate`. Written to a scratch folder.
fn robotiq_cell(name: &str, line: &Line, simulate: bool) -> PathBuf {
    let (code, text, _) =
        cell_tests::run_to_end(cell_tests::cell_command("cell").args(["config", "default"]));
    assert_eq!(code, 0);
    let mut out = Vec::new();
    for l in text.lines() {
        let l = if l.starts_with("driver = \"sim\"") && l.contains("simulated jaws") {
            "driver = \"robotiq\"".to_string()
        } else if l.starts_with("simulate = true") {
            format!("simulate = {simulate}")
        } else {
            match line {
                Line::Tcp(port) if l.starts_with("address = \"127.0.0.1:5020\"") => {
                    format!("address = \"127.0.0.1:{port}\"")
                }
                Line::Rtu(_) if l.starts_with("transport = \"tcp\"") => {
                    "transport = \"rtu\"".to_string()
                }
                Line::Rtu(path) if l.starts_with("device = \"/dev/ttyUSB0\"") => {
                    format!("device = \"{}\"", path.display())
                }
                _ => l.to_string(),
            }
        };
        out.push(l);
    }
    let text = out.join("\n");
    assert!(text.contains("driver = \"robotiq\""), "{text}");
    let path = cell_tests::scratch_dir(name).join("robotiq.toml");
    std::fs::write(&path, text).unwrap();
    let (code, said, err) = cell_tests::run_to_end(
        cell_tests::cell_command("cell")
            .args(["config", "check"])
            .arg(&path),
    );
    assert_eq!(code, 0, "{said}{err}");
    path
}

/// Runs `cell run` to its end: its stdout lines and whether it exited 0.
fn run_to_end(config: &Path, root: &str) -> (Vec<String>, bool) {
    let (mut run, lines) = cell_tests::cell_run_logged(config, root);
    let out: Vec<String> = lines.iter().collect();
    (out, run.wait().unwrap().success())
}

/// A gripper-sim the test starts itself (the cell file says `simulate = false`), its
/// stderr into `gripper-sim.err` beside the cell file.
fn gripper_sim(config: &Path, args: &[&str]) -> Child {
    let log = std::fs::File::create(config.with_file_name("gripper-sim.err")).unwrap();
    let child = cell_tests::cell_command("gripper-sim")
        .arg("--config")
        .arg(config)
        .args(args)
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .unwrap();
    let start = Instant::now();
    while !std::fs::read_to_string(config.with_file_name("gripper-sim.err"))
        .unwrap_or_default()
        .contains("on Modbus")
    {
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "gripper-sim did not start"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child
}

/// Stops a gripper-sim the test started and returns what it printed.
fn stop(mut sim: Child, config: &Path) -> String {
    cell_tests::signal(&mut sim, "-INT");
    let _ = sim.wait();
    std::fs::read_to_string(config.with_file_name("gripper-sim.err")).unwrap_or_default()
}

/// Every default task done, its part under 1 mm from the goal.
fn assert_all_done(out: &[String], config: &Path) {
    let text = out.join("\n");
    assert!(
        text.contains("3 of 3 tasks succeeded"),
        "{text}\n{}",
        cell_tests::stderr_beside(config)
    );
    for task in ["lid flip on the pin", "L reorientation", "cross relocation"] {
        let row = cell_tests::summary_row(out, task);
        assert!(cell_tests::pose_error_mm(&row) < 1.0, "{row}");
    }
}

/// The numbers of the executor's `executor: gripper: …` line: requests, answers,
/// timeouts, exceptions, malformed bytes, bad CRC, foreign frames.
fn gripper_counts(stderr: &str) -> [u64; 7] {
    let line = stderr
        .lines()
        .find(|l| l.contains("executor: gripper:"))
        .unwrap_or_else(|| panic!("no gripper counts in {stderr}"));
    let numbers: Vec<u64> = line
        .split(|c: char| !c.is_ascii_digit())
        .filter_map(|w| w.parse().ok())
        .collect();
    // The arm's name (arm1) leads the line.
    let n = numbers.len();
    assert!(n >= 7, "{line}");
    std::array::from_fn(|i| numbers[n - 7 + i])
}

#[test]
fn the_default_tasks_complete_over_modbus_tcp_against_gripper_sim() {
    let _one = one_cell_at_a_time();
    let config = robotiq_cell("robotiq-tcp", &Line::Tcp(port(0)), true);
    let (out, ok) = run_to_end(&config, &unique_root("robotiq-tcp"));
    assert!(
        ok,
        "{}\n{}",
        out.join("\n"),
        cell_tests::stderr_beside(&config)
    );
    assert_all_done(&out, &config);
    let err = cell_tests::stderr_beside(&config);
    assert!(err.contains("on Modbus TCP 127.0.0.1"), "{err}");
    let [requests, answers, ..] = gripper_counts(&err);
    // Activation, calibration, every close and open, and the status polled at 100 Hz.
    assert!(requests > 1000 && answers >= requests - 5, "{err}");
}

#[test]
fn the_default_tasks_complete_over_modbus_rtu_on_a_pseudo_terminal() {
    let _one = one_cell_at_a_time();
    let link = cell_tests::scratch_dir("robotiq-rtu").join("ttyGRIPPER");
    let config = robotiq_cell("robotiq-rtu", &Line::Rtu(link.clone()), true);
    let (out, ok) = run_to_end(&config, &unique_root("robotiq-rtu"));
    assert!(
        ok,
        "{}\n{}",
        out.join("\n"),
        cell_tests::stderr_beside(&config)
    );
    assert_all_done(&out, &config);
    let err = cell_tests::stderr_beside(&config);
    assert!(err.contains("on Modbus RTU at"), "{err}");
    assert!(!link.exists(), "gripper-sim left its pty link behind");
}

#[test]
fn noise_on_the_rtu_line_is_counted_and_the_run_completes() {
    let _one = one_cell_at_a_time();
    let link = cell_tests::scratch_dir("robotiq-noise").join("ttyGRIPPER");
    let config = robotiq_cell("robotiq-noise", &Line::Rtu(link), false);
    let root = unique_root("robotiq-noise");
    let sim = gripper_sim(&config, &["--root", &root, "--noise-every", "3"]);
    let (out, ok) = run_to_end(&config, &root);
    let said = stop(sim, &config);
    assert!(
        ok,
        "{}\n{}\n{said}",
        out.join("\n"),
        cell_tests::stderr_beside(&config)
    );
    assert_all_done(&out, &config);
    let [
        requests,
        answers,
        _timeouts,
        exceptions,
        malformed,
        bad_crc,
        foreign,
    ] = gripper_counts(&cell_tests::stderr_beside(&config));
    // A third of the answers came after noise of four kinds in turn: each kind was met.
    assert!(requests > 1000, "{requests} requests");
    assert!(
        malformed > 0 && bad_crc > 0 && foreign > 0,
        "{}",
        cell_tests::stderr_beside(&config)
    );
    assert!(
        answers + 20 >= requests && exceptions == 0,
        "{}",
        cell_tests::stderr_beside(&config)
    );
}

#[test]
fn a_killed_gripper_sim_faults_gripper_silent_and_a_restarted_one_serves_the_next_task() {
    let _one = one_cell_at_a_time();
    let config = robotiq_cell("robotiq-kill", &Line::Tcp(port(1)), true);
    let root = unique_root("robotiq-kill");
    let (mut run, lines) = cell_tests::cell_run_logged(&config, &root);
    let mut out = cell_tests::wait_for_line(&lines, "executing  lid flip", &config);
    std::thread::sleep(Duration::from_millis(500));
    let pid = cell_tests::pid_of("gripper-sim", config.to_str().unwrap());
    assert!(
        std::process::Command::new("kill")
            .args(["-KILL", &pid.to_string()])
            .status()
            .unwrap()
            .success()
    );
    out.extend(lines.iter());
    run.wait().unwrap();
    let err = cell_tests::stderr_beside(&config);
    cell_tests::assert_first_task_ended_and_the_rest_done(&out, "aborted: GripperSilent");
    assert!(err.contains("its gripper is re-activated"), "{err}");
}

#[test]
fn an_injected_fault_faults_the_arm_with_gripper_fault_and_its_code() {
    let _one = one_cell_at_a_time();
    let config = robotiq_cell("robotiq-fault", &Line::Tcp(port(2)), false);
    let root = unique_root("robotiq-fault");
    let sim = gripper_sim(&config, &["--root", &root, "--fault", "0x0E"]);
    let (mut run, lines) = cell_tests::cell_run_logged(&config, &root);
    let mut out = cell_tests::wait_for_line(&lines, "executing  lid flip", &config);
    std::thread::sleep(Duration::from_millis(500));
    let raised = std::process::Command::new("kill")
        .args(["-USR1", &sim.id().to_string()])
        .status()
        .unwrap();
    assert!(raised.success());
    out.extend(lines.iter());
    run.wait().unwrap();
    let said = stop(sim, &config);
    let text = out.join("\n");
    assert!(
        cell_tests::summary_row(&out, "lid flip on the pin").ends_with("aborted: GripperFault"),
        "{text}\n{said}"
    );
    assert!(
        text.contains("gripper fault 0x0e: overcurrent triggered"),
        "{text}"
    );
    assert!(said.contains("fault 0x0e"), "{said}");
}

#[test]
fn a_close_on_nothing_ends_grasp_missed_at_the_lift() {
    let _one = one_cell_at_a_time();
    let config = robotiq_cell("robotiq-absent", &Line::Tcp(port(3)), false);
    let root = unique_root("robotiq-absent");
    let sim = gripper_sim(&config, &["--absent"]);
    let (out, _) = run_to_end(&config, &root);
    stop(sim, &config);
    // The world's pads touched each part, but the gripper felt nothing: no plan lifts.
    for task in ["lid flip on the pin", "L reorientation", "cross relocation"] {
        let row = cell_tests::summary_row(&out, task);
        assert!(row.ends_with("aborted: GraspMissed"), "{}", out.join("\n"));
    }
}

/// Rewrites the lines of `config` that start with a prefix of `edits` to its text.
fn rewrite(config: &Path, edits: &[(&str, String)]) {
    let text = std::fs::read_to_string(config).unwrap();
    let lines: Vec<String> = text
        .lines()
        .map(|l| {
            edits
                .iter()
                .find(|(prefix, _)| l.starts_with(prefix))
                .map_or_else(|| l.to_string(), |(_, new)| new.clone())
        })
        .collect();
    std::fs::write(config, lines.join("\n")).unwrap();
}

#[test]
fn the_robotiq_gripper_runs_beside_the_egm_arm_and_with_the_exact_hand() {
    let _one = one_cell_at_a_time();
    // The arm over EGM (egm-sim), the jaws over Modbus (gripper-sim), the physics world.
    for attempt in 1..=cell_tests::HELD_ATTEMPTS {
        let config = robotiq_cell("robotiq-egm", &Line::Tcp(port(4)), true);
        rewrite(
            &config,
            &[
                ("driver = \"sim\"", "driver = \"egm\"".to_string()),
                ("port = 6511", format!("port = {}", port(5))),
                // A shared 2-core VM stalls a process now and then (see the EGM tests).
                ("timeout_ms = 20 ", "timeout_ms = 250".to_string()),
            ],
        );
        let (out, ok) = run_to_end(&config, &unique_root("robotiq-egm"));
        if !ok && attempt == 1 && cell_tests::physics_outcome(&out) {
            eprintln!("a physics outcome over EGM: running once more");
            continue;
        }
        if !ok && cell_tests::host_stalled(attempt, &cell_tests::stderr_beside(&config)) {
            continue;
        }
        assert!(
            ok,
            "{}\n{}",
            out.join("\n"),
            cell_tests::stderr_beside(&config)
        );
        assert_all_done(&out, &config);
        let err = cell_tests::stderr_beside(&config);
        assert!(
            err.contains("egm-sim") && err.contains("on Modbus TCP"),
            "{err}"
        );
        break;
    }
    // The exact hand: the part attaches by rule, the gripper still has to feel it.
    let config = robotiq_cell("robotiq-exact", &Line::Tcp(port(6)), true);
    rewrite(
        &config,
        &[("enabled = true", "enabled = false".to_string())],
    );
    let (out, ok) = run_to_end(&config, &unique_root("robotiq-exact"));
    assert!(
        ok,
        "{}\n{}",
        out.join("\n"),
        cell_tests::stderr_beside(&config)
    );
    assert_all_done(&out, &config);
}
