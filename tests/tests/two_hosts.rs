//! The planner on one host, the arm on another, over mutual TLS as a user sets them up:
//! two network namespaces joined by a veth pair, each process with its own shared memory.
//! The default tasks complete across the bridges; a link cut mid-task stops the arm on its path and holds it, the planner ends
//! that task with `LinkLost`, and once the link is back the next tasks complete.
//!
//! Needs root (CI runs as root). Where the namespaces cannot be made the test fails and
//! says why; it never passes without having run.

use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use cell_tests::hosts::{Host, TwoHosts, split_cell};
use cell_tests::lines::{
    child_pid, keep_lines, read_until, read_until_or, wait_for, wait_until_done,
};
use cell_tests::{Terminated, assert_first_task_ended_and_the_rest_done, scratch_dir};

#[test]
fn tasks_run_across_hosts_and_a_link_cut_holds_the_arm_and_ends_the_task_with_link_lost() {
    let hosts = TwoHosts::create().unwrap_or_else(|e| {
        panic!("this test runs the cell on two hosts made of network namespaces and needs root for them: {e}")
    });
    let dir = scratch_dir("two-hosts");
    // The normal setup: mutual TLS, each host with only its own certificate.
    let split = split_cell(&dir);
    let config = split.planner.display().to_string();
    let arm_config = split.arms.display().to_string();
    let cell = cell_tests::workspace_binary("cell");

    let mut arm_host = hosts.start_arm_cell(&cell, &split.arms, &dir);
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
    let status = arm_status(&hosts, arm_pid, &cell, &arm_config, "arm1: Holding");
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
