//! Helpers for the cross-process tests: sample messages both sides build identically, and
//! unique service roots so tests never meet each other or a running cell.

mod stdout_lines;
pub use stdout_lines::{remaining_lines, spawn_with_lines};
pub mod hosts;
pub mod latency;
pub mod lines;
pub mod meshes;
pub mod ros;
pub mod run;
pub mod samples;

use std::time::{SystemTime, UNIX_EPOCH};

/// A service root no other test run uses.
pub fn unique_root(test: &str) -> String {
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    format!("test-{test}-{}-{nanos}", std::process::id())
}

/// Path of a workspace binary next to the running test executable (`target/<profile>/`).
/// `cargo test --workspace` builds every package's binaries before running tests.
pub fn workspace_binary(name: &str) -> std::path::PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/<test> → target/<profile>/<name>
    let dir = exe
        .parent()
        .and_then(|deps| deps.parent())
        .expect("target directory");
    let path = dir.join(name);
    assert!(
        path.exists(),
        "{} is not built; run the tests with `cargo test --workspace`",
        path.display()
    );
    path
}

/// A fresh scratch folder for one process (its `out/` recording lands there). The first
/// call of a test binary removes the folders of earlier test runs whose process is gone,
/// so recordings do not pile up in the temp folder.
pub fn scratch_dir(test: &str) -> std::path::PathBuf {
    static CLEAN: std::sync::Once = std::sync::Once::new();
    let parent = std::env::temp_dir().join("cell-tests");
    CLEAN.call_once(|| remove_stale_scratch(&parent));
    let dir = parent.join(unique_root(test));
    std::fs::create_dir_all(&dir).expect("scratch folder");
    dir
}

/// Removes `test-<name>-<pid>-<nanos>` folders whose pid is no longer running.
fn remove_stale_scratch(parent: &std::path::Path) {
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let pid = name.rsplit('-').nth(1).and_then(|p| p.parse::<u32>().ok());
        if let Some(pid) = pid
            && !std::path::Path::new(&format!("/proc/{pid}")).exists()
        {
            let _ = std::fs::remove_dir_all(entry.path());
        }
    }
}

/// `name` from the workspace, run in its own scratch folder so the recordings of parallel
/// tests never meet.
pub fn cell_command(name: &str) -> std::process::Command {
    let mut command = std::process::Command::new(workspace_binary(name));
    command.current_dir(scratch_dir(name));
    command
}

/// The default cell's lid flip, as `planner plan` takes it.
pub const LID_FLIP: [&str; 7] = [
    "plan",
    "--object",
    "1t1p",
    "--from",
    "0.45,-0.1,0,0",
    "--to",
    "0.5,0.05,0.5,5",
];

/// Runs `command` to its end: exit code (-1 when killed by a signal), stdout and stderr.
pub fn run_to_end(command: &mut std::process::Command) -> (i32, String, String) {
    let out = command.output().expect("run the binary");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `executor --arm arm1` on service root `root`, its stderr silenced.
pub fn spawn_executor(root: &str) -> std::process::Child {
    cell_command("executor")
        .args(["--arm", "arm1", "--root", root])
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawn executor")
}

/// `planner serve` on service root `root`, its stderr silenced.
pub fn spawn_planner(root: &str) -> std::process::Child {
    cell_command("planner")
        .args(["serve", "--root", root])
        .stderr(std::process::Stdio::null())
        .spawn()
        .expect("spawn planner")
}

/// Sends `signal` ("-STOP", "-CONT", …) to process `pid`.
pub fn signal_pid(pid: u32, signal: &str) {
    let status = std::process::Command::new("kill")
        .args([signal, &pid.to_string()])
        .status()
        .expect("kill");
    assert!(status.success(), "kill {signal} {pid}");
}

/// Sends `signal` ("-TERM", "-KILL") to `child` and reaps it.
pub fn signal(child: &mut std::process::Child, signal: &str) {
    std::process::Command::new("kill")
        .args([signal, &child.id().to_string()])
        .status()
        .expect("kill");
    child.wait().expect("reap the child");
}

/// Children that get SIGTERM and are reaped when this is dropped (also when a test fails).
pub struct Terminated(pub Vec<std::process::Child>);

impl Drop for Terminated {
    fn drop(&mut self) {
        // Never panics: this may run while a failed test unwinds.
        for child in &mut self.0 {
            let _ = std::process::Command::new("kill")
                .args(["-TERM", &child.id().to_string()])
                .status();
            let _ = child.wait();
        }
    }
}

/// A request on `arm1` for `object` from (x, y, 0.3 rad, placement 0) to
/// (0.55, 0.0, 1.2 rad, placement 2), mixed support: the L task the process tests share.
pub fn l_request(id: u64, object: &str, x: f64, y: f64) -> cell_ipc::PlacementRequest {
    use cell_ipc::{FixedText, SupportMode, TablePose};
    let pose = |x_m, y_m, yaw_rad, placement_id| TablePose {
        x_m,
        y_m,
        yaw_rad,
        placement_id,
        _reserved: 0,
    };
    cell_ipc::PlacementRequest {
        request_id: id,
        arm: FixedText::new("arm1").expect("short name"),
        object: FixedText::new(object).expect("short name"),
        object_scale: 1.0,
        start: pose(x, y, 0.3, 0),
        goal: pose(0.55, 0.0, 1.2, 2),
        support: SupportMode::Mixed.code(),
        start_from: cell_ipc::StartFrom::Request.code(),
    }
}

/// The last summary row of `task` in `cell run`'s output, empty when there is none.
pub fn summary_row(out: &[String], task: &str) -> String {
    out.iter()
        .rev()
        .find(|l| l.starts_with(task))
        .cloned()
        .unwrap_or_default()
}

/// Whether the default tasks' rows after a fault injected during the first say it
/// ended with `outcome` and the two after it were done.
pub fn first_task_ended_and_the_rest_done(out: &[String], outcome: &str) -> bool {
    summary_row(out, "lid flip on the pin").ends_with(outcome)
        && ["L reorientation", "cross relocation"]
            .iter()
            .all(|task| summary_row(out, task).ends_with("done"))
}

/// [`first_task_ended_and_the_rest_done`], or a panic with the rows.
pub fn assert_first_task_ended_and_the_rest_done(out: &[String], outcome: &str) {
    assert!(
        first_task_ended_and_the_rest_done(out, outcome),
        "{}",
        out.join("\n")
    );
}

/// An `EgmRobot` datagram as a controller sends it: feedback `joints_deg`, and when
/// `ready`, motors on, EGM running and RAPID running.
pub fn egm_robot_message(seqno: u32, joints_deg: &[f64], ready: bool) -> Vec<u8> {
    use cell_egm::proto::{
        EgmFeedBack, EgmHeader, EgmJoints, EgmMciState, EgmMotorState, EgmRapidCtrlExecState,
        EgmRobot,
    };
    use prost::Message;
    EgmRobot {
        header: Some(EgmHeader {
            seqno: Some(seqno),
            tm: Some(seqno.wrapping_mul(4)),
            mtype: Some(2),
        }),
        feed_back: Some(EgmFeedBack {
            joints: Some(EgmJoints {
                joints: joints_deg.to_vec(),
            }),
            ..Default::default()
        }),
        motor_state: ready.then_some(EgmMotorState { state: 1 }),
        mci_state: ready.then_some(EgmMciState { state: 3 }),
        rapid_exec_state: ready.then_some(EgmRapidCtrlExecState { state: 2 }),
        mci_convergence_met: ready.then_some(true),
        ..Default::default()
    }
    .encode_to_vec()
}

/// The pid of the running `program` whose command line contains `needle`.
pub fn pid_of(program: &str, needle: &str) -> u32 {
    let start = std::time::Instant::now();
    loop {
        for entry in std::fs::read_dir("/proc").unwrap().flatten() {
            let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
                continue;
            };
            let cmdline = std::fs::read(entry.path().join("cmdline")).unwrap_or_default();
            let text = String::from_utf8_lossy(&cmdline);
            let first = text.split('\0').next().unwrap_or_default();
            if first.ends_with(program) && text.contains(needle) {
                return pid;
            }
        }
        assert!(
            start.elapsed() < std::time::Duration::from_secs(10),
            "no {program}"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// The newest state `states` has, waiting for one if none is new (up to 10 s).
pub fn newest_state(states: &cell_ipc::services::StateSubscriber) -> cell_ipc::JointState {
    let start = std::time::Instant::now();
    loop {
        if let Some(s) = states.latest().expect("read the state") {
            return *s.payload();
        }
        assert!(
            start.elapsed() < std::time::Duration::from_secs(10),
            "no state from the executor in 10 s"
        );
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
}

/// `cell run --no-log` on `config`, its stdout as lines, its stderr into `cell.err`
/// beside the cell file ([`stderr_beside`]).
pub fn cell_run_logged(
    config: &std::path::Path,
    root: &str,
) -> (std::process::Child, std::sync::mpsc::Receiver<String>) {
    let log = std::fs::File::create(config.with_file_name("cell.err")).expect("cell.err");
    spawn_with_lines(
        cell_command("cell")
            .args(["run", "--no-log", "--root", root, "--config"])
            .arg(config)
            .stderr(log),
    )
}

/// What [`cell_run_logged`] on `config` printed on stderr.
pub fn stderr_beside(config: &std::path::Path) -> String {
    std::fs::read_to_string(config.with_file_name("cell.err")).unwrap_or_default()
}

/// The lines of `lines` up to the first that starts with `prefix`, or `Err` with them
/// when one starting with `unless` comes first or the output ends (within 60 s; panics
/// with what came and the cell's stderr otherwise).
pub fn wait_for_line_unless(
    lines: &std::sync::mpsc::Receiver<String>,
    prefix: &str,
    unless: &str,
    config: &std::path::Path,
) -> Result<Vec<String>, Vec<String>> {
    let start = std::time::Instant::now();
    let mut seen = Vec::new();
    while start.elapsed() < std::time::Duration::from_secs(60) {
        match lines.recv_timeout(std::time::Duration::from_millis(100)) {
            Ok(line) => {
                let (found, other) = (line.starts_with(prefix), line.starts_with(unless));
                seen.push(line);
                if found {
                    return Ok(seen);
                }
                if other {
                    return Err(seen);
                }
            }
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => return Err(seen),
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
        }
    }
    panic!(
        "no line starting with `{prefix}` in {seen:#?}\n{}",
        stderr_beside(config)
    );
}

/// The lines of `lines` up to the first that starts with `prefix` (within 60 s; panics
/// with what came and the cell's stderr otherwise).
pub fn wait_for_line(
    lines: &std::sync::mpsc::Receiver<String>,
    prefix: &str,
    config: &std::path::Path,
) -> Vec<String> {
    let start = std::time::Instant::now();
    let mut seen = Vec::new();
    while start.elapsed() < std::time::Duration::from_secs(60) {
        if let Ok(line) = lines.recv_timeout(std::time::Duration::from_millis(100)) {
            let found = line.starts_with(prefix);
            seen.push(line);
            if found {
                return seen;
            }
        }
    }
    panic!(
        "no line starting with `{prefix}` in {seen:#?}\n{}",
        stderr_beside(config)
    );
}

/// The pose error (mm) of a summary row (`… 0.091 mm 0.05°  done`).
pub fn pose_error_mm(row: &str) -> f64 {
    row.split(" mm ")
        .next()
        .and_then(|s| s.split_whitespace().last())
        .and_then(|s| s.parse().ok())
        .unwrap_or_else(|| panic!("no pose error in {row}"))
}

/// Whether a run's output shows a physics outcome (a part off its goal, a finger on it):
/// over EGM about one run in twenty-five ends so (see tests/egm.rs); anything else is the
/// cell's fault.
pub fn physics_outcome(out: &[String]) -> bool {
    out.iter().any(|l| {
        l.starts_with("failed") && l.contains("PartOffGoal")
            || l.starts_with("aborted") && l.contains("HandCollision")
    })
}

/// A longer hold than this (ms) of a real-time process says the host stalled it.
pub const HOST_STALL_MS: f64 = 5.0;

/// The longest hold of the real-time processes a run's stderr reports (ms): the
/// executor's largest cycle jitter and egm-sim's longest cycle past its 4 ms. A shared
/// 2-core VM now and then holds a process for tens of milliseconds, SCHED_FIFO or not;
/// when that is egm-sim, the executor hears nothing and faults `robot_silent` on a cycle
/// of its own that held.
pub fn host_hold_ms(stderr: &str) -> Option<f64> {
    let after = |key: &'static str| {
        stderr
            .lines()
            .filter_map(move |l| l.split(key).nth(1))
            .filter_map(|rest| rest.split_whitespace().next()?.parse::<f64>().ok())
    };
    let jitter = after("max jitter ").map(|us| us / 1e3);
    let robot = after("longest cycle ").map(|ms| ms - 4.0);
    jitter.chain(robot).reduce(f64::max)
}

/// How many times a real-time run may be tried while each failure came with a host hold.
/// This VM (a Firecracker microVM) is snapshotted and forked now and then: for minutes
/// after a restore its memory pages in from the snapshot and the host holds processes
/// for ~100 ms again and again (a CI run saw every EGM test held so, twice each). The
/// attempts are spread over that with [`wait_for_a_calm_host`].
pub const HELD_ATTEMPTS: u32 = 5;

/// Whether a failed run may be tried again: not on its last attempt, and only when the
/// host demonstrably held a real-time process ([`host_hold_ms`]); a failure without a
/// hold is the cell's.
pub fn may_try_again(attempt: u32, stderr: &str) -> Option<f64> {
    host_hold_ms(stderr).filter(|ms| attempt < HELD_ATTEMPTS && *ms > HOST_STALL_MS)
}

/// [`may_try_again`], said, and when so, after waiting for the host to calm down.
pub fn host_stalled(attempt: u32, stderr: &str) -> bool {
    let Some(ms) = may_try_again(attempt, stderr) else {
        return false;
    };
    eprintln!(
        "the host held a real-time process for {ms:.1} ms (over {HOST_STALL_MS} ms): this run tests the host, not the cell; trying again (attempt {} of {HELD_ATTEMPTS})",
        attempt + 1
    );
    wait_for_a_calm_host(std::time::Duration::from_secs(60));
    true
}

/// Waits until this process sleeps 1 ms at a time for 5 s without waking more than
/// [`HOST_STALL_MS`] late (at most `within`); says what it saw.
pub fn wait_for_a_calm_host(within: std::time::Duration) {
    use std::time::{Duration, Instant};
    let start = Instant::now();
    let mut calm_since = Instant::now();
    let mut worst_ms: f64 = 0.0;
    while start.elapsed() < within {
        let before = Instant::now();
        std::thread::sleep(Duration::from_millis(1));
        let late_ms = (before.elapsed().as_secs_f64() - 1e-3) * 1e3;
        worst_ms = worst_ms.max(late_ms);
        if late_ms > HOST_STALL_MS {
            calm_since = Instant::now();
        } else if calm_since.elapsed() >= Duration::from_secs(5) {
            eprintln!(
                "the host is calm again after {:.1} s (worst wake-up {worst_ms:.1} ms late)",
                start.elapsed().as_secs_f64()
            );
            return;
        }
    }
    eprintln!(
        "the host still holds this process after {:.0} s (worst wake-up {worst_ms:.1} ms late); trying anyway",
        within.as_secs_f64()
    );
}

/// Sends `segment` and waits (up to 20 s) for the executor's ack.
pub fn segment_ack(
    client: &cell_ipc::services::RequestClient<cell_ipc::TrajectorySegment, cell_ipc::SegmentAck>,
    segment: &cell_ipc::TrajectorySegment,
) -> cell_ipc::SegmentAck {
    let pending = client.send(segment).expect("send the segment");
    let start = std::time::Instant::now();
    loop {
        if let Some(response) = pending.receive().expect("read the ack") {
            return *response.payload();
        }
        assert!(
            start.elapsed() < std::time::Duration::from_secs(20),
            "no ack"
        );
        client.wait(std::time::Duration::from_millis(2));
    }
}

/// The default cell file with each `(from, to)` replaced (each `from` must be in it),
/// written to `test`'s scratch directory.
pub fn cell_file(test: &str, replace: &[(&str, &str)]) -> std::path::PathBuf {
    let mut text = cell_config::DEFAULT_CELL_TOML.to_string();
    for (from, to) in replace {
        assert!(text.contains(from), "the default cell has no `{from}`");
        text = text.replace(from, to);
    }
    let path = scratch_dir(test).join("cell.toml");
    std::fs::write(&path, text).expect("write the cell file");
    path
}
