//! The supervised cell survives what an operator does to its processes: a killed
//! launcher takes its children with it, a frozen child thaws and the run goes on.

use std::process::{Child, Stdio};
use std::sync::mpsc::Receiver;
use std::time::{Duration, Instant};

use cell_tests::unique_root;

/// Pids of processes whose command line names service root `root`.
fn processes_on(root: &str) -> Vec<u32> {
    let mut pids = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(cmdline) = std::fs::read(entry.path().join("cmdline")) else {
            continue;
        };
        let args: Vec<&[u8]> = cmdline.split(|b| *b == 0).collect();
        if args
            .windows(2)
            .any(|w| w[0] == b"--root" && w[1] == root.as_bytes())
        {
            pids.push(pid);
        }
    }
    pids
}

/// `cell run --no-log --root ROOT` with its stdout lines on a channel.
fn cell_run(root: &str) -> (Child, Receiver<String>) {
    cell_tests::spawn_with_lines(
        cell_tests::cell_command("cell")
            .args(["run", "--no-log", "--root", root])
            .stderr(Stdio::null()),
    )
}

fn wait_for_line(lines: &Receiver<String>, prefix: &str) {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(60) {
        if let Ok(line) = lines.recv_timeout(Duration::from_millis(100))
            && line.starts_with(prefix)
        {
            return;
        }
    }
    panic!("no line starting with `{prefix}`");
}

use cell_tests::signal_pid as signal;

fn child_pid(root: &str, program: &str) -> u32 {
    let start = Instant::now();
    loop {
        for pid in processes_on(root) {
            let cmdline = std::fs::read(format!("/proc/{pid}/cmdline")).unwrap_or_default();
            let first = cmdline.split(|b| *b == 0).next().unwrap_or_default();
            if first.ends_with(program.as_bytes()) {
                return pid;
            }
        }
        assert!(start.elapsed() < Duration::from_secs(10), "no {program}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_killed_launcher_takes_its_children_within_two_seconds() {
    let root = unique_root("kill-launcher");
    let (mut run, lines) = cell_run(&root);
    wait_for_line(&lines, "executing");
    assert_eq!(processes_on(&root).len(), 3, "launcher, executor, planner");
    signal(run.id(), "-KILL");
    run.wait().unwrap();
    let killed = Instant::now();
    while !processes_on(&root).is_empty() {
        assert!(
            killed.elapsed() < Duration::from_secs(2),
            "still running 2 s after the launcher died: {:?}",
            processes_on(&root)
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // Nothing of the dead cell stands in the way of the next one on the same root.
    let (code, stdout, stderr) = cell_tests::run_to_end(
        cell_tests::cell_command("cell").args(["run", "--no-log", "--root", &root]),
    );
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    assert!(stdout.contains("3 of 3 tasks succeeded"), "{stdout}");
}

#[test]
fn a_child_whose_launcher_is_not_its_parent_stops_by_itself() {
    // The second line behind the parent-death signal: a child told it was launched by a
    // process that is not its parent (as after re-parenting) ends within a second.
    let root = unique_root("orphan");
    let started = Instant::now();
    for program in [
        &["executor", "--arm", "arm1"][..],
        &["planner", "serve"][..],
    ] {
        let mut child = cell_tests::cell_command(program[0])
            .args(&program[1..])
            .args(["--root", &root, "--log-sink", "none"])
            .env(cell_ipc::supervision::LAUNCHER_PID_ENV, "1")
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let begun = Instant::now();
        while child.try_wait().unwrap().is_none() {
            if begun.elapsed() > Duration::from_secs(5) {
                let _ = child.kill();
                let _ = child.wait();
                panic!(
                    "{} still running 5 s after it started as an orphan",
                    program[0]
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let out = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            stderr.contains("the launcher (pid 1) is gone"),
            "{}: {stderr}",
            program[0]
        );
    }
    assert!(started.elapsed() < Duration::from_secs(10));
}

#[test]
fn freezing_each_child_for_three_seconds_does_not_stop_the_run() {
    let root = unique_root("freeze");
    let (mut run, lines) = cell_run(&root);
    wait_for_line(&lines, "executing");
    for program in ["executor", "planner"] {
        let pid = child_pid(&root, program);
        signal(pid, "-STOP");
        std::thread::sleep(Duration::from_secs(3));
        signal(pid, "-CONT");
        std::thread::sleep(Duration::from_millis(500));
    }
    let out: Vec<String> = lines.iter().collect();
    let status = run.wait().unwrap();
    let text = out.join("\n");
    assert!(status.success(), "{text}");
    assert!(text.contains("3 of 3 tasks succeeded"), "{text}");
}

#[test]
fn a_killed_executor_aborts_its_task_and_the_restarted_one_runs_the_rest() {
    let root = unique_root("kill-executor-run");
    let (mut run, lines) = cell_run(&root);
    wait_for_line(&lines, "executing");
    let executor = child_pid(&root, "executor");
    signal(executor, "-KILL");
    let out: Vec<String> = lines.iter().collect();
    run.wait().unwrap();
    let text = out.join("\n");
    cell_tests::assert_first_task_ended_and_the_rest_done(&out, "aborted: ExecutorGone");
    assert!(text.contains("2 of 3 tasks succeeded"), "{text}");
    assert!(processes_on(&root).is_empty(), "{:?}", processes_on(&root));
}

#[test]
fn a_second_cell_on_a_served_root_is_refused_and_one_on_its_own_root_runs_beside() {
    let root = unique_root("one-cell");
    let (mut first, lines) = cell_run(&root);
    wait_for_line(&lines, "submitted");
    let asked = Instant::now();
    let (code, stdout, stderr) = cell_tests::run_to_end(
        cell_tests::cell_command("cell").args(["run", "--no-log", "--root", &root]),
    );
    assert!(
        asked.elapsed() < Duration::from_secs(1),
        "took {:?}",
        asked.elapsed()
    );
    assert_eq!(code, 1, "{stdout}\n{stderr}");
    assert!(
        stderr.contains(&format!("service root `{root}` is already served by"))
            && stderr.contains("executor-arm1 (pid")
            && stderr.contains("--root NAME"),
        "{stderr}"
    );
    // A standalone executor for the served arm is refused the same way.
    let (code, _, stderr) = cell_tests::run_to_end(cell_tests::cell_command("executor").args([
        "--arm",
        "arm1",
        "--root",
        &root,
        "--log-sink",
        "none",
    ]));
    assert_eq!(code, 1);
    assert!(
        stderr.contains("is already served by executor-arm1"),
        "{stderr}"
    );
    // A cell on a root of its own runs beside the first, and both finish.
    let (code, stdout, stderr) = cell_tests::run_to_end(cell_tests::cell_command("cell").args([
        "run",
        "--no-log",
        "--root",
        &unique_root("one-cell-other"),
    ]));
    assert_eq!(code, 0, "{stdout}\n{stderr}");
    assert!(stdout.contains("3 of 3 tasks succeeded"), "{stdout}");
    let out: Vec<String> = lines.iter().collect();
    assert!(first.wait().unwrap().success(), "{}", out.join("\n"));
    assert!(out.join("\n").contains("3 of 3 tasks succeeded"));
}
