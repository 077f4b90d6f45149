//! The planner on one host, the arm on another: two network namespaces joined by a veth
//! pair, each process with its own shared memory. The default tasks complete across the
//! bridges; a link cut mid-task stops the arm on its path and holds it, the planner ends
//! that task with `LinkLost`, and once the link is back the next tasks complete.
//!
//! Needs root (CI runs as root). Where the namespaces cannot be made the test fails and
//! says why; it never passes without having run.

use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::Stdio;
use std::sync::mpsc::Receiver;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use cell_tests::hosts::{Host, TwoHosts, split_cell};
use cell_tests::{Terminated, assert_first_task_ended_and_the_rest_done, scratch_dir};

/// Lines of a child's stderr, kept for the assertions and for a failure's message.
fn keep_lines(reader: impl std::io::Read + Send + 'static) -> Arc<Mutex<Vec<String>>> {
    let lines = Arc::new(Mutex::new(Vec::new()));
    let sink = lines.clone();
    std::thread::spawn(move || {
        for line in BufReader::new(reader).lines().map_while(Result::ok) {
            sink.lock().expect("lines").push(line);
        }
    });
    lines
}

fn wait_for(lines: &Arc<Mutex<Vec<String>>>, text: &str, within: Duration) -> bool {
    let deadline = Instant::now() + within;
    while Instant::now() < deadline {
        if lines
            .lock()
            .expect("lines")
            .iter()
            .any(|l| l.contains(text))
        {
            return true;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    false
}

/// Stdout lines until one contains `text`; all lines read so far go to `seen`.
fn read_until(rx: &Receiver<String>, text: &str, within: Duration, seen: &mut Vec<String>) {
    read_until_or(rx, text, within, seen, String::new);
}

/// [`read_until`], with `context` (the other host's log) in the failure's message.
fn read_until_or(
    rx: &Receiver<String>,
    text: &str,
    within: Duration,
    seen: &mut Vec<String>,
    context: impl Fn() -> String,
) {
    let deadline = Instant::now() + within;
    while let Some(left) = deadline.checked_duration_since(Instant::now()) {
        match rx.recv_timeout(left) {
            Ok(line) => {
                let found = line.contains(text);
                seen.push(line);
                if found {
                    return;
                }
            }
            Err(_) => break,
        }
    }
    panic!(
        "no line with `{text}` within {within:?}:\n{}\narm host:\n{}",
        seen.join("\n"),
        context()
    );
}

#[test]
fn tasks_run_across_hosts_and_a_link_cut_holds_the_arm_and_ends_the_task_with_link_lost() {
    let hosts = TwoHosts::create().unwrap_or_else(|e| {
        panic!("this test runs the cell on two hosts made of network namespaces and needs root for them: {e}")
    });
    let dir = scratch_dir("two-hosts");
    let cell_file = split_cell(&dir);
    let config = cell_file.display().to_string();
    let cell = cell_tests::workspace_binary("cell");

    let mut arm_host = hosts.start_arm_cell(&cell, &cell_file, &dir);
    let arm_pid = arm_host.id();
    let arm_log = keep_lines(arm_host.stderr.take().expect("piped stderr"));
    let _arm_host = Terminated(vec![arm_host]);
    let arm_text = || arm_log.lock().expect("lines").join("\n");
    assert!(
        wait_for(&arm_log, "bridge: serving", Duration::from_secs(60)),
        "the arm host did not start:\n{}",
        arm_text()
    );

    // 1. The default tasks, planned on one host and executed on the other.
    let planner_run = || {
        let mut command = hosts.command(Host::Planner, &cell);
        command
            .args(["run", "--no-log", "--config", &config])
            .current_dir(&dir);
        command
    };
    let out = planner_run().output().expect("run the planner host");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success() && stdout.contains("3 of 3 tasks succeeded"),
        "across the link:\n{stdout}\n{}\narm host:\n{}",
        String::from_utf8_lossy(&out.stderr),
        arm_text()
    );
    assert!(
        wait_for(&arm_log, "link up", Duration::from_secs(1)),
        "{}",
        arm_text()
    );

    // 2. The same tasks again; the link goes down while the first executes.
    let mut command = planner_run();
    command.stderr(Stdio::piped());
    let (mut planner_host, lines) = cell_tests::spawn_with_lines(&mut command);
    let planner_log = keep_lines(planner_host.stderr.take().expect("piped stderr"));
    let mut seen = Vec::new();
    read_until(
        &lines,
        "executing  lid flip on the pin",
        Duration::from_secs(120),
        &mut seen,
    );
    std::thread::sleep(Duration::from_millis(700));
    hosts.set_link(false);
    read_until(
        &lines,
        "aborted    lid flip on the pin: LinkLost",
        Duration::from_secs(10),
        &mut seen,
    );
    // The arm was stopped on its path and holds, on its own host.
    let status = arm_status(&hosts, arm_pid, &cell, &config, "arm1: Holding");
    assert!(
        status.contains("arm1: Holding"),
        "the arm does not hold after the cut: {status}\n{}",
        arm_text()
    );
    assert!(
        arm_text().contains("arm1: stopping the arm on its path"),
        "{}",
        arm_text()
    );
    std::thread::sleep(Duration::from_secs(1));
    hosts.set_link(true);
    let code = wait_until_done(&mut planner_host, &lines, &mut seen);
    let context = format!(
        "{}\nplanner host:\n{}\narm host:\n{}",
        seen.join("\n"),
        planner_log.lock().expect("lines").join("\n"),
        arm_text()
    );
    assert_eq!(code, Some(1), "one task must have failed: {context}");
    assert!(
        seen.iter().any(|l| l == "2 of 3 tasks succeeded"),
        "{context}"
    );
    assert_first_task_ended_and_the_rest_done(&seen, "aborted: LinkLost");
    assert!(
        arm_text().contains("link lost") && arm_text().matches("link up").count() >= 2,
        "the arm host's bridge saw no loss and return: {context}"
    );
    eprintln!("{context}");

    bridge_killed_mid_task(&planner_run, arm_pid, &arm_text);
}

/// `cell status` beside the arm host's cell (pid `arm_pid`), asked every 200 ms for up to
/// 10 s until it shows `want`; the last answer.
fn arm_status(hosts: &TwoHosts, arm_pid: u32, cell: &Path, config: &str, want: &str) -> String {
    let mut status = String::new();
    let deadline = Instant::now() + Duration::from_secs(10);
    while Instant::now() < deadline && !status.contains(want) {
        std::thread::sleep(Duration::from_millis(200));
        let out = hosts
            .beside(arm_pid, cell)
            .args(["status", "--config", config])
            .output()
            .expect("cell status on the arm host");
        status = String::from_utf8_lossy(&out.stdout).into_owned();
    }
    status
}

/// Phase 3: the arm host's bridge is killed mid-task. Its launcher restarts it, the arm holds
/// once its queued segments run out (the executor's underrun stop), the planner ends
/// the task with LinkLost, and the next tasks run over the new bridge.
fn bridge_killed_mid_task(
    planner_run: &dyn Fn() -> std::process::Command,
    arm_pid: u32,
    arm_text: &dyn Fn() -> String,
) {
    let mut command = planner_run();
    command.stderr(Stdio::null());
    let (mut planner_host, lines) = cell_tests::spawn_with_lines(&mut command);
    let mut seen = Vec::new();
    read_until_or(
        &lines,
        "executing  lid flip on the pin",
        Duration::from_secs(120),
        &mut seen,
        arm_text,
    );
    let bridge_pid = child_pid(arm_pid, "cell-bridge");
    let killed = std::process::Command::new("kill")
        .args(["-KILL", &bridge_pid.to_string()])
        .status()
        .expect("kill");
    assert!(killed.success());
    let code = wait_until_done(&mut planner_host, &lines, &mut seen);
    let context = format!("{}\narm host:\n{}", seen.join("\n"), arm_text());
    assert_eq!(code, Some(1), "{context}");
    assert_first_task_ended_and_the_rest_done(&seen, "aborted: LinkLost");
    assert!(
        arm_text().contains("bridge (pid") && arm_text().contains("bridge restarted"),
        "the arm host's launcher did not restart its bridge: {context}"
    );
}

/// The pid of `parent`'s child running `name`.
fn child_pid(parent: u32, name: &str) -> u32 {
    let out = std::process::Command::new("pgrep")
        .args(["-P", &parent.to_string(), "-x", name])
        .output()
        .expect("pgrep");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .next()
        .and_then(|l| l.trim().parse().ok())
        .unwrap_or_else(|| panic!("no child `{name}` of pid {parent}"))
}

/// Waits up to 400 s for `child` to exit, collecting its stdout lines; its exit code.
fn wait_until_done(
    child: &mut std::process::Child,
    lines: &Receiver<String>,
    seen: &mut Vec<String>,
) -> Option<i32> {
    let deadline = Instant::now() + Duration::from_secs(400);
    let code = loop {
        while let Ok(line) = lines.try_recv() {
            seen.push(line);
        }
        if let Some(status) = child.try_wait().expect("poll the child") {
            break status.code();
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("the planner host did not finish:\n{}", seen.join("\n"));
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    // The reader thread may still hold the last lines.
    std::thread::sleep(Duration::from_millis(200));
    while let Ok(line) = lines.try_recv() {
        seen.push(line);
    }
    code
}
