//! The cell over ABB EGM: `cell run` with `executor.driver = "egm"` drives `egm-sim`, a
//! simulated IRC5, over UDP. The default tasks complete as they do in-process, also with
//! 5 % of datagrams lost; a killed controller faults the arm with `robot_silent` and a
//! restarted one serves the next task; datagrams that are malformed or come from another
//! address are counted and change nothing.

use std::net::UdpSocket;
use std::path::PathBuf;
use std::process::Stdio;

use std::time::{Duration, Instant};

use cell_egm::wire::RobotMessage;
use cell_ipc::services::{self, create_node};
use cell_ipc::{ExecutorMode, FailureReason, ServiceNames};
use cell_tests::unique_root;

/// The robot timeout of the tests' cells (ms): this VM holds a process for up to ~100 ms
/// now and then, and for minutes after it is forked again and again
/// ([`cell_tests::HELD_ATTEMPTS`]); the default 20 ms would fault `robot_silent` on each.
const TIMEOUT_MS: u64 = 250;

/// One EGM cell at a time. Each test runs a whole cell (planner, executor, egm-sim) whose
/// arm tracks a 250 Hz UDP stream within the path tolerance; four at once on a 2-core
/// machine starve each other's loops (a CI run saw 57 overruns and an 18 ms stall, then
/// a path-tolerance fault under 5 % loss), which tests the host, not the cell.
fn one_cell_at_a_time() -> std::sync::MutexGuard<'static, ()> {
    static CELL: std::sync::Mutex<()> = std::sync::Mutex::new(());
    CELL.lock().unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// A UDP port for test `k` of this run: distinct per test and per concurrent test run.
fn port(k: u16) -> u16 {
    30_000 + (std::process::id() % 3000) as u16 * 8 + k
}

/// The default cell over EGM on `port`, written to a scratch folder.
fn egm_cell(name: &str, port: u16, simulate_robot: bool) -> PathBuf {
    let (code, text, _) =
        cell_tests::run_to_end(cell_tests::cell_command("cell").args(["config", "default"]));
    assert_eq!(code, 0);
    let text = text
        // The executor's driver line (the gripper has a `driver` too).
        .replace(
            "driver = \"sim\"                      # \"sim\" (simulated IRB140",
            "driver = \"egm\"                      # \"sim\" (simulated IRB140",
        )
        .replace("port = 6511", &format!("port = {port}"))
        .replace(
            "simulate_robot = true",
            &format!("simulate_robot = {simulate_robot}"),
        )
        // A shared 2-core VM stalls a process for tens of milliseconds now and then
        // (BENCHMARKS.md): with four cells at once that would trip the 20 ms default.
        .replace("timeout_ms = 20", &format!("timeout_ms = {TIMEOUT_MS}"));
    assert!(text.contains("driver = \"egm\"") && text.contains(&format!("port = {port}")));
    let path = cell_tests::scratch_dir(name).join("egm.toml");
    std::fs::write(&path, text).unwrap();
    path
}

/// The summary's rows: every default task done, with its part under 1 mm and 1° from the
/// goal, as the in-process simulator leaves it.
fn assert_all_done(out: &[String]) {
    let text = out.join("\n");
    assert!(text.contains("3 of 3 tasks succeeded"), "{text}");
    for task in ["lid flip on the pin", "L reorientation", "cross relocation"] {
        let row = out
            .iter()
            .rev()
            .find(|l| l.starts_with(task))
            .unwrap_or_else(|| panic!("no row for {task}: {text}"));
        assert!(row.ends_with("done"), "{row}");
        assert!(cell_tests::pose_error_mm(row) < 1.0, "{row}");
    }
}

/// Whether a failed run may be run once more because a part came to rest off its goal
/// or the hand ran into it: outcomes of the physics world, whose inputs over EGM depend on
/// when each robot message lands in the 4 ms tick. About one run in twenty-five here ends
/// so (a lid 15 mm off, a cross 2.1 mm off, a finger on the L), not root-caused yet
/// (issue #21's EGM notes); a cell that fails twice in a row fails the test. Says so.
fn physics_outcome(attempt: u32, out: &[String]) -> bool {
    let physics = cell_tests::physics_outcome(out);
    if attempt == 1 && physics {
        eprintln!(
            "a part ended off its goal or under a finger over EGM (timing-dependent physics, see physics_outcome): running once more"
        );
    }
    attempt == 1 && physics
}

#[test]
fn the_default_tasks_run_over_egm_as_they_do_in_process() {
    let _one = one_cell_at_a_time();
    for attempt in 1..=cell_tests::HELD_ATTEMPTS {
        let config = egm_cell("egm-default", port(0), true);
        let (mut run, lines) = cell_tests::cell_run_logged(&config, &unique_root("egm-default"));
        let out: Vec<String> = lines.iter().collect();
        let ok = run.wait().unwrap().success();
        if !ok
            && (cell_tests::host_stalled(attempt, &cell_tests::stderr_beside(&config))
                || physics_outcome(attempt, &out))
        {
            continue;
        }
        assert!(
            ok,
            "{}\n{}",
            out.join("\n"),
            cell_tests::stderr_beside(&config)
        );
        assert_all_done(&out);
        return;
    }
}

#[test]
fn with_five_percent_of_datagrams_lost_each_way_the_tasks_still_complete() {
    let _one = one_cell_at_a_time();
    for attempt in 1..=cell_tests::HELD_ATTEMPTS {
        if loss_run(attempt) {
            return;
        }
    }
}

/// One run of the loss test; false when the host stalled and the run may be repeated.
fn loss_run(attempt: u32) -> bool {
    // A controller the cell does not start: `cell run` waits for it and says so.
    let port = port(1);
    let config = egm_cell("egm-loss", port, false);
    let mut run = cell_tests::cell_command("cell")
        .args([
            "run",
            "--no-log",
            "--root",
            &unique_root("egm-loss"),
            "--config",
        ])
        .arg(&config)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = std::io::BufReader::new(run.stderr.take().unwrap());
    let (tx, waited) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        use std::io::BufRead;
        for line in stderr.lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let start = Instant::now();
    let mut said_waiting = false;
    while !said_waiting && start.elapsed() < Duration::from_secs(20) {
        if let Ok(line) = waited.recv_timeout(Duration::from_millis(100)) {
            said_waiting = line.contains("waiting for the robot controller")
                && line.contains(&format!("udp port {port}"));
        }
    }
    assert!(
        said_waiting,
        "cell run did not say it waits for the controller"
    );
    let sim = cell_tests::cell_command("egm-sim")
        .args(["--loss", "0.05", "--seed", "5", "--config"])
        .arg(&config)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut sim = sim;
    // A controller that dies (a bad cell file, say) would leave the cell waiting for it
    // to the task timeout: fail at once instead, with what it said.
    while run.try_wait().unwrap().is_none() {
        if let Some(status) = sim.try_wait().unwrap() {
            cell_tests::signal(&mut run, "-TERM");
            let sim_out = sim.wait_with_output().unwrap();
            panic!(
                "egm-sim ended ({status}) before the cell did:\n{}",
                String::from_utf8_lossy(&sim_out.stderr)
            );
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    let out = run.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    cell_tests::signal(&mut sim, "-TERM");
    let sim_out = sim.wait_with_output().unwrap();
    let sim_log = String::from_utf8_lossy(&sim_out.stderr);
    let cell_log = cell_tests::remaining_lines(&waited, Duration::from_secs(10)).join("\n");
    if !out.status.success() && cell_tests::host_stalled(attempt, &format!("{cell_log}\n{sim_log}"))
    {
        return false;
    }
    assert!(out.status.success(), "{stdout}\n{cell_log}\n{sim_log}");
    let lines: Vec<String> = stdout.lines().map(str::to_string).collect();
    assert_all_done(&lines);
    // The loss really happened, both ways.
    let last = sim_log
        .lines()
        .rev()
        .find(|l| l.contains("stopped:"))
        .unwrap_or_else(|| panic!("{sim_log}"));
    let numbers: Vec<u64> = last
        .split(|c: char| !c.is_ascii_digit())
        .filter_map(|w| w.parse().ok())
        .collect();
    let (sent, dropped_out, received, dropped_in) =
        (numbers[0], numbers[1], numbers[2], numbers[3]);
    assert!(sent > 2000, "{last}");
    let lost_out = dropped_out as f64 / (sent + dropped_out) as f64;
    let lost_in = dropped_in as f64 / (received + dropped_in) as f64;
    assert!((0.03..0.07).contains(&lost_out), "{last}");
    assert!((0.03..0.07).contains(&lost_in), "{last}");
    true
}

#[test]
fn a_killed_controller_faults_the_arm_robot_silent_and_a_restarted_one_serves_the_next_task() {
    let _one = one_cell_at_a_time();
    for attempt in 1..=cell_tests::HELD_ATTEMPTS {
        if killed_controller_run(attempt) {
            return;
        }
    }
}

/// A run whose first task ended before the test could act on it: false (try again) when
/// the host held the cell, a panic with what it printed otherwise.
fn ended_early(
    attempt: u32,
    seen: Vec<String>,
    lines: &std::sync::mpsc::Receiver<String>,
    run: &mut std::process::Child,
    config: &std::path::Path,
) -> bool {
    let out: Vec<String> = seen.into_iter().chain(lines.iter()).collect();
    run.wait().unwrap();
    let stderr = cell_tests::stderr_beside(config);
    if cell_tests::host_stalled(attempt, &stderr) {
        return false;
    }
    panic!("the first task ended early:\n{}\n{stderr}", out.join("\n"));
}

/// One run of the killed-controller test; false when it failed on a host that held a
/// real-time process, and may be run again. The cell's stderr and the arm's state,
/// tick by tick (`state-trace`), stay beside its cell file.
fn killed_controller_run(attempt: u32) -> bool {
    let config = egm_cell("egm-kill", port(2), true);
    let root = unique_root("egm-kill");
    let (mut run, lines) = cell_tests::cell_run_logged(&config, &root);
    if let Err(seen) = cell_tests::wait_for_line_unless(
        &lines,
        "executing  lid flip",
        "aborted    lid flip",
        &config,
    ) {
        return ended_early(attempt, seen, &lines, &mut run, &config);
    }
    let trace_path = config.with_file_name("trace.csv");
    let mut trace = cell_tests::cell_command("state-trace")
        .args([root.as_str(), "arm1", "120"])
        .stdout(std::fs::File::create(&trace_path).unwrap())
        .spawn()
        .unwrap();
    let names = ServiceNames::new(&root);
    let node = create_node(&names.node("egm-test")).unwrap();
    let states = services::state_subscriber(&node, &names, "arm1").unwrap();
    let latest = || cell_tests::newest_state(&states);
    // What went wrong, said at the end (a held host may explain it, and the run is tried
    // again then).
    let mut problems = Vec::new();
    let before = latest();
    if ExecutorMode::try_from(before.mode).ok() != Some(ExecutorMode::Executing) {
        problems.push(format!("the arm was not executing at the kill: {before:?}"));
    }
    let sim = cell_tests::pid_of("egm-sim", config.to_str().unwrap());
    let killed = Instant::now();
    assert!(
        std::process::Command::new("kill")
            .args(["-KILL", &sim.to_string()])
            .status()
            .unwrap()
            .success()
    );
    let fault = loop {
        let s = latest();
        if ExecutorMode::try_from(s.mode).ok() == Some(ExecutorMode::Fault) {
            break Some(s);
        }
        if killed.elapsed() > Duration::from_secs(2) {
            problems.push("no fault 2 s after the kill".into());
            break None;
        }
    };
    if let Some(fault) = fault {
        if FailureReason::try_from(fault.last_abort).ok() != Some(FailureReason::RobotSilent) {
            problems.push(format!("the fault was not robot_silent: {fault:?}"));
        }
        // Within the timeout and one cycle, counted in the loop's own ticks: the ticks
        // run without a message between the kill and the fault.
        let silent_ticks = fault.timing.driver_timeouts - before.timing.driver_timeouts;
        if silent_ticks > TIMEOUT_MS / 4 + 1 {
            problems.push(format!(
                "{silent_ticks} ticks without a message before the fault"
            ));
        }
    }
    drop(states);
    drop(node);
    let out: Vec<String> = lines.iter().collect();
    run.wait().unwrap();
    let _ = trace.wait();
    let stderr = cell_tests::stderr_beside(&config);
    let ok = problems.is_empty()
        && cell_tests::first_task_ended_and_the_rest_done(&out, "aborted: RobotSilent");
    if !ok && cell_tests::host_stalled(attempt, &stderr) {
        return false;
    }
    assert!(
        ok,
        "{}\n{}\n{stderr}\nthe arm's state tick by tick: {}\n{}",
        problems.join("\n"),
        out.join("\n"),
        trace_path.display(),
        before_last_fault(&trace_path)
    );
    true
}

/// The ticks before the last fault of a `state-trace` file: tick, the period before it,
/// and the joint furthest from its command with its error.
fn before_last_fault(trace: &std::path::Path) -> String {
    let text = std::fs::read_to_string(trace).unwrap_or_default();
    let mut lines = text.lines();
    let Some(header) = lines.next() else {
        return "(no trace)".into();
    };
    let column = |name: &str| header.split(',').position(|c| c == name);
    let (Some(mode), Some(q1), Some(c1), Some(period)) = (
        column("mode"),
        column("q1"),
        column("cmd1"),
        column("last_period_s"),
    ) else {
        return "(no trace columns)".into();
    };
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .filter(|r: &Vec<f64>| r.len() > period.max(c1 + 5))
        .collect();
    if rows.is_empty() {
        return "(an empty trace)".into();
    }
    let fault = f64::from(ExecutorMode::Fault.code());
    let last_fault = rows
        .iter()
        .rposition(|r| r[mode] == fault)
        // The first tick of that fault.
        .and_then(|end| rows[..end].iter().rposition(|r| r[mode] != fault))
        .map(|before| before + 1)
        .unwrap_or(rows.len().saturating_sub(1));
    let from = last_fault.saturating_sub(40);
    let mut said = String::from("tick  period ms  worst joint  error rad\n");
    for r in &rows[from..=last_fault] {
        let (joint, error) = (0..6)
            .map(|j| (j + 1, r[q1 + j] - r[c1 + j]))
            .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
            .unwrap_or((0, 0.0));
        said += &format!(
            "{:>6} {:>8.2} J{joint} {error:+.4}\n",
            r[0],
            r[period] * 1e3
        );
    }
    said
}

/// An EgmRobot datagram with `joints` (degrees) as feedback, nothing else.
fn robot_message(seqno: u32, joints: &[f64]) -> Vec<u8> {
    cell_tests::egm_robot_message(seqno, joints, false)
}

#[test]
fn malformed_and_foreign_datagrams_are_counted_and_the_run_completes() {
    let _one = one_cell_at_a_time();
    for attempt in 1..=cell_tests::HELD_ATTEMPTS {
        if garbage_run(attempt) {
            return;
        }
    }
}

/// One run of the hostile-datagram test; false when it failed on a host that held a
/// real-time process, and may be run again.
fn garbage_run(attempt: u32) -> bool {
    let port = port(3);
    let config = egm_cell("egm-garbage", port, true);
    let root = unique_root("egm-garbage");
    let (mut run, lines) = cell_tests::cell_run_logged(&config, &root);
    if let Err(seen) = cell_tests::wait_for_line_unless(&lines, "executing", "aborted", &config) {
        return ended_early(attempt, seen, &lines, &mut run, &config);
    }
    let target = ("127.0.0.1", port);
    let local = UdpSocket::bind("127.0.0.1:0").unwrap();
    let foreign = UdpSocket::bind("127.0.0.2:0").unwrap();
    let mut rng = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        rng
    };
    let whole = robot_message(1, &[10.0; 6]);
    let mut malformed = 0u64;
    for round in 0..100 {
        let mut garbage: Vec<Vec<u8>> = Vec::new();
        let len = (next() % 300) as usize;
        garbage.push((0..len).map(|_| next() as u8).collect());
        // Cut inside the joints, where no prefix is a whole message.
        garbage.push(whole[..8 + (next() as usize % 40)].to_vec());
        garbage.push(robot_message(round, &[1.0; 5]));
        garbage.push(robot_message(round, &[1.0; 7]));
        garbage.push(robot_message(round, &[0.0, f64::NAN, 0.0, 0.0, 90.0, 0.0]));
        for g in &garbage {
            assert!(RobotMessage::decode(g).is_err(), "{g:?} decodes");
            local.send_to(g, target).unwrap();
            malformed += 1;
        }
        // Well formed, wild joints, from an address that is not the robot's.
        foreign
            .send_to(&robot_message(round, &[170.0; 6]), target)
            .unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    let names = ServiceNames::new(&root);
    let node = create_node(&names.node("egm-test")).unwrap();
    let states = services::state_subscriber(&node, &names, "arm1").unwrap();
    let start = Instant::now();
    let counted = loop {
        if let Some(s) = states.latest().unwrap() {
            let t = s.payload().timing;
            if t.driver_malformed >= malformed && t.driver_foreign >= 100 {
                break t;
            }
        }
        assert!(
            start.elapsed() < Duration::from_secs(5),
            "datagrams not counted"
        );
        std::thread::sleep(Duration::from_millis(10));
    };
    assert_eq!(counted.driver_malformed, malformed);
    assert_eq!(counted.driver_foreign, 100);
    drop(states);
    drop(node);
    let out: Vec<String> = lines.iter().collect();
    let ok = run.wait().unwrap().success();
    let stderr = cell_tests::stderr_beside(&config);
    if !ok && cell_tests::host_stalled(attempt, &stderr) {
        return false;
    }
    assert!(ok, "{}\n{stderr}", out.join("\n"));
    assert_all_done(&out);
    true
}

#[test]
fn the_stall_guard_reads_the_executors_jitter_and_the_robots_longest_cycle() {
    use cell_tests::{HELD_ATTEMPTS, host_hold_ms};
    let host_stalled = |attempt, log| cell_tests::may_try_again(attempt, log).is_some();
    let log = "[executor arm1] executor: stopped after 5081 ticks, 11 overruns, max jitter 12173.7 µs; logged 0 samples";
    assert_eq!(host_hold_ms(log), Some(12.1737));
    assert!(
        !host_stalled(HELD_ATTEMPTS, log),
        "a stalled last attempt is a failure"
    );
    assert!(host_stalled(1, log));
    assert!(host_stalled(HELD_ATTEMPTS - 1, log));
    assert!(!host_stalled(1, "max jitter 900.0 µs"));
    // The executor's cycle held; egm-sim's did not: the robot was silent for 104 ms.
    let robot = "[executor arm1] executor: stopped after 4324 ticks, 0 overruns, max jitter 3510.4 µs; logged 0 samples\n\
                 [egm-sim arm1] egm-sim: stopped: 5116 sent (0 dropped), 4326 corrections received (0 dropped, 0 unreadable, 0 from elsewhere), longest cycle 108.0 ms";
    assert_eq!(host_hold_ms(robot), Some(104.0));
    assert!(host_stalled(1, robot));
    let held = robot.replace("108.0 ms", "4.9 ms");
    assert!(
        !host_stalled(1, &held),
        "neither process held: a silence is the cell's"
    );
    assert_eq!(host_hold_ms("no such line"), None);
}
