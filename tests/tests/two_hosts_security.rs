//! Who may drive the arm across hosts, tried as an intruder would, through `cell run` on
//! two hosts (network namespaces joined by a veth pair; see `cell_tests::hosts`):
//!
//! 1. Without security (`mode = "none"`) an intruder's stop reaches the arm: the control,
//!    so that "nothing happened" below means something.
//! 2. With mutual TLS the default tasks complete while intruders on the arm host's network
//!    try plain TCP, TLS without a certificate, a certificate of another CA, an expired one,
//!    one of the cell's CA with another name, and the arm host's own certificate sending
//!    stops and segments: every task done, no link lost, the arm host's bridge received
//!    exactly what the planner host's sent, and the refusals counted with their reasons in
//!    the bridge's stop line and in `cell status`.
//! 3. A certificate that expires during a run closes the link: the arm holds, the planner
//!    ends the task with `LinkLost`.
//!
//! Needs root (CI runs as root); it fails, saying why, where the namespaces cannot be made.

use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use cell_certs::issue::{self, HostSpec};
use cell_certs::{Role, ca_cert_path, ca_key_path};
use cell_tests::hosts::{Host, PLANNER_IP, SplitCell, TwoHosts, split_cell, split_cell_plain};
use cell_tests::lines::{keep_lines, read_until, wait_for, wait_until_done};
use cell_tests::{Terminated, scratch_dir, workspace_binary};
use time::OffsetDateTime;

type Lines = Arc<Mutex<Vec<String>>>;

fn text(lines: &Lines) -> String {
    lines.lock().expect("lines").join("\n")
}

/// The arm host's `cell run --arms-only` on `split`, up and serving; its stderr lines.
fn start_arm_host(hosts: &TwoHosts, split: &SplitCell, dir: &Path) -> (Terminated, Lines, u32) {
    let mut child = hosts.start_arm_cell(&workspace_binary("cell"), &split.arms, dir);
    let pid = child.id();
    let lines = keep_lines(child.stderr.take().expect("piped stderr"));
    let guard = Terminated(vec![child]);
    assert!(
        wait_for(&lines, "bridge: serving", Duration::from_secs(60)),
        "the arm host did not start:\n{}",
        text(&lines)
    );
    (guard, lines, pid)
}

/// The intruder, run from the arm host's network for `seconds` against `endpoint`.
fn intrude(hosts: &TwoHosts, endpoint: &str, seconds: f64, tls: &[&Path]) -> String {
    let out = hosts
        .command(Host::Arm, &workspace_binary("intruder"))
        .arg(endpoint)
        .arg(seconds.to_string())
        .args(["cell", "arm1"])
        .args(tls)
        .output()
        .expect("run the intruder");
    format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    )
}

/// `cell status` beside `pid` (its host's namespaces) with `config`, asked until it
/// shows `want` or 10 s pass; the last answer.
fn status_beside(hosts: &TwoHosts, pid: u32, config: &Path, want: &str) -> String {
    let mut status = String::new();
    let deadline = Instant::now() + Duration::from_secs(10);
    while Instant::now() < deadline && !status.contains(want) {
        std::thread::sleep(Duration::from_millis(200));
        let out = hosts
            .beside(pid, &workspace_binary("cell"))
            .arg("status")
            .arg("--config")
            .arg(config)
            .output()
            .expect("cell status");
        status = String::from_utf8_lossy(&out.stdout).into_owned();
    }
    status
}

/// The number before `what` in the bridge's stop line among `lines`.
fn stop_count(lines: &str, what: &str) -> u64 {
    let line = lines
        .lines()
        .find(|l| l.contains("bridge: stopped;"))
        .unwrap_or_else(|| panic!("no bridge stop line in:\n{lines}"));
    let at = line
        .find(what)
        .unwrap_or_else(|| panic!("no `{what}` in {line}"));
    line[..at]
        .trim_end()
        .rsplit(|c: char| !c.is_ascii_digit())
        .next()
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count before `{what}` in {line}"))
}

fn planner_run(hosts: &TwoHosts, config: &Path, dir: &Path) -> std::process::Command {
    let mut command = hosts.command(Host::Planner, &workspace_binary("cell"));
    command
        .args(["run", "--no-log", "--config"])
        .arg(config)
        .current_dir(dir)
        .stderr(Stdio::piped());
    command
}

#[test]
fn only_the_cells_own_hosts_move_the_arm() {
    let hosts = TwoHosts::create().unwrap_or_else(|e| {
        panic!("this test runs the cell on two hosts made of network namespaces and needs root for them: {e}")
    });
    let dir = scratch_dir("two-hosts-security");
    control_an_intruders_stop_reaches_an_unsecured_arm(&hosts, &dir.join("plain"));
    let to_executing = intruders_are_refused_and_the_tasks_complete(&hosts, &dir.join("mtls"));
    an_expiring_certificate_closes_the_link(&hosts, &dir.join("expiry"), to_executing);
}

/// Phase 1: plain TCP. Returns nothing; panics unless the intruder's stop held the arm.
fn control_an_intruders_stop_reaches_an_unsecured_arm(hosts: &TwoHosts, dir: &Path) {
    std::fs::create_dir_all(dir).expect("scratch");
    let split = split_cell_plain(dir);
    let (arm_guard, arm_log, arm_pid) = start_arm_host(hosts, &split, dir);
    assert!(text(&arm_log).contains("WARNING: bridge.security.mode = \"none\""));
    let (mut planner, lines) =
        cell_tests::spawn_with_lines(&mut planner_run(hosts, &split.planner, dir));
    let planner_log = keep_lines(planner.stderr.take().expect("piped stderr"));
    let mut seen = Vec::new();
    read_until(&lines, "executing", Duration::from_secs(120), &mut seen);
    let said = intrude(hosts, &format!("tcp/{PLANNER_IP}:7447"), 2.0, &[]);
    let status = status_beside(hosts, arm_pid, &split.arms, "held by the operator");
    let _ = std::process::Command::new("kill")
        .args(["-TERM", &planner.id().to_string()])
        .status();
    let _ = planner.wait();
    assert!(
        status.contains("held by the operator"),
        "without security the intruder's stop must reach the arm (the control): {status}\nintruder: {said}\narm host:\n{}\nplanner host:\n{}",
        text(&arm_log),
        text(&planner_log)
    );
    assert!(said.contains("intruder: sent"), "{said}");
    drop(arm_guard);
}

/// A certificate of the cell's CA (the one in `store`) named `cn`, valid from `from` to
/// `to` (seconds from now), written to `dir/NAME.pem` and `.key`; the two paths.
fn issue_odd(store: &Path, dir: &Path, name: &str, cn: &str, from: i64, to: i64) -> [PathBuf; 2] {
    let now = OffsetDateTime::now_utc();
    let ca_der =
        cell_certs::read::pem_blocks(&std::fs::read(ca_cert_path(store)).unwrap()).remove(0);
    let ca_key = std::fs::read_to_string(ca_key_path(store)).unwrap();
    let spec = HostSpec {
        common_name: cn.into(),
        sans: vec![cn.into()],
        not_before: now + time::Duration::seconds(from),
        not_after: now + time::Duration::seconds(to),
    };
    let made = issue::make_host(&spec, &ca_der, &ca_key).expect("make a certificate");
    let (cert, key) = (
        dir.join(format!("{name}.pem")),
        dir.join(format!("{name}.key")),
    );
    issue::write_file(&cert, &made.cert_pem, 0o644).unwrap();
    issue::write_file(&key, &made.key_pem, 0o600).unwrap();
    [cert, key]
}

/// The six intruders at once, while the first task runs: what each said, by name.
fn six_intruders(
    hosts: &TwoHosts,
    split: &SplitCell,
    foreign: &Path,
    expired: &[PathBuf; 2],
    renamed: &[PathBuf; 2],
) -> Vec<(String, String)> {
    let ca = ca_cert_path(&split.store);
    let stolen = [
        Role::Arms.cert_path(&split.store),
        Role::Arms.key_path(&split.store),
    ];
    let tls = format!("tls/{PLANNER_IP}:7447");
    let with = |pair: &[PathBuf; 2]| vec![ca.clone(), pair[0].clone(), pair[1].clone()];
    let attempts: Vec<(&str, String, Vec<PathBuf>)> = vec![
        ("plain TCP", format!("tcp/{PLANNER_IP}:7447"), vec![]),
        ("TLS, no certificate", tls.clone(), vec![ca.clone()]),
        (
            "another CA",
            tls.clone(),
            with(&[Role::Arms.cert_path(foreign), Role::Arms.key_path(foreign)]),
        ),
        ("expired", tls.clone(), with(expired)),
        ("another name", tls.clone(), with(renamed)),
        ("the arm host's own", tls.clone(), with(&stolen)),
    ];
    std::thread::scope(|s| {
        let runs: Vec<_> = attempts
            .iter()
            .map(|(what, endpoint, files)| {
                s.spawn(move || {
                    let files: Vec<&Path> = files.iter().map(PathBuf::as_path).collect();
                    (what.to_string(), intrude(hosts, endpoint, 2.0, &files))
                })
            })
            .collect();
        runs.into_iter()
            .map(|r| r.join().expect("intruder thread"))
            .collect()
    })
}

/// Phase 2: mutual TLS against six intruders. Returns how long it took from the arm
/// host's start to the first task's execution (phase 3 times its certificate by it).
fn intruders_are_refused_and_the_tasks_complete(hosts: &TwoHosts, dir: &Path) -> Duration {
    std::fs::create_dir_all(dir).expect("scratch");
    let split = split_cell(dir);
    let odd = dir.join("odd");
    std::fs::create_dir_all(&odd).unwrap();
    let foreign = odd.join("foreign");
    let config = cell_config::Cell::from_file(&split.planner)
        .expect("cell")
        .config;
    issue::init(&config, "cell", &foreign, 30).expect("another CA");
    let expired = issue_odd(
        &split.store,
        &odd,
        "expired",
        "cell-arms",
        -86_400 * 3,
        -86_400,
    );
    let renamed = issue_odd(&split.store, &odd, "renamed", "cell-intruder", -60, 86_400);

    let started = Instant::now();
    let (arm_guard, arm_log, _) = start_arm_host(hosts, &split, dir);
    let (mut planner, lines) =
        cell_tests::spawn_with_lines(&mut planner_run(hosts, &split.planner, dir));
    let planner_pid = planner.id();
    let planner_log = keep_lines(planner.stderr.take().expect("piped stderr"));
    let mut seen = Vec::new();
    read_until(&lines, "executing", Duration::from_secs(120), &mut seen);
    let to_executing = started.elapsed();

    let said = six_intruders(hosts, &split, &foreign, &expired, &renamed);
    let status = status_beside(hosts, planner_pid, &split.planner, "an expired certificate");
    let code = wait_until_done(&mut planner, &lines, &mut seen);
    std::thread::sleep(Duration::from_millis(300));
    drop(arm_guard);
    std::thread::sleep(Duration::from_millis(300));
    let (planner_text, arm_text) = (text(&planner_log), text(&arm_log));
    let context = format!(
        "{}\nintruders: {said:#?}\nstatus: {status}\nplanner host:\n{planner_text}\narm host:\n{arm_text}",
        seen.join("\n")
    );
    assert_eq!(code, Some(0), "every task must complete: {context}");
    assert!(
        seen.iter().any(|l| l == "3 of 3 tasks succeeded"),
        "{context}"
    );
    // No link lost while the planner host ran: the arm host's bridge saw the link come up
    // once (it sees it go when the planner host's run ends, and only then).
    assert!(
        !planner_text.contains("link lost") && !seen.iter().any(|l| l.contains("LinkLost")),
        "no link lost: {context}"
    );
    assert_eq!(arm_text.matches("link up").count(), 1, "{context}");
    // What the planner host's bridge sent, the arm host's received: nothing else.
    let sent = stop_count(&planner_text, "messages sent");
    assert!(sent > 10, "{context}");
    assert_eq!(stop_count(&arm_text, "received"), sent, "{context}");
    for what in ["malformed", "replayed", "out of range"] {
        assert_eq!(stop_count(&arm_text, what), 0, "{what}: {context}");
    }
    // The intruders who got a session heard nothing of the arm.
    for (what, out) in &said[4..] {
        assert!(out.contains("received 0"), "{what}: {out}\n{context}");
    }
    // Each refusal counted with its reason, in the stop line and in `cell status`.
    let stop_line = planner_text
        .lines()
        .find(|l| l.contains("bridge: stopped;"))
        .expect("stop line");
    for reason in [
        "not TLS",
        "no client certificate",
        "a certificate of another CA",
        "an expired certificate",
    ] {
        assert!(
            stop_line.contains(reason),
            "`{reason}` not counted: {stop_line}\n{context}"
        );
        assert!(
            status.contains(reason),
            "`{reason}` not in cell status: {status}"
        );
    }
    assert!(
        stop_count(&planner_text, "unexpected peers") >= 1,
        "{context}"
    );
    assert!(
        planner_text.contains("presented certificate name `cell-intruder`"),
        "{context}"
    );
    eprintln!("{context}");
    to_executing
}

/// Phase 3: the arm host's certificate expires about two seconds into the first task's
/// motion.
fn an_expiring_certificate_closes_the_link(hosts: &TwoHosts, dir: &Path, to_executing: Duration) {
    std::fs::create_dir_all(dir).expect("scratch");
    let split = split_cell(dir);
    let arm_certs = split.arms.parent().expect("host folder").join("certs");
    let life = to_executing.as_secs() as i64 + 3;
    issue_odd(&split.store, &arm_certs, "arms", "cell-arms", -60, life);
    let (arm_guard, arm_log, arm_pid) = start_arm_host(hosts, &split, dir);
    assert!(
        text(&arm_log).contains("expires in 0 days"),
        "{}",
        text(&arm_log)
    );
    // The link does not come back (the certificate stays expired): the tasks still waiting
    // for it are given up after 30 s without news, not the default five minutes.
    let mut run = planner_run(hosts, &split.planner, dir);
    run.args(["--task-timeout-s", "30"]);
    let (mut planner, lines) = cell_tests::spawn_with_lines(&mut run);
    let planner_log = keep_lines(planner.stderr.take().expect("piped stderr"));
    let mut seen = Vec::new();
    read_until(&lines, "LinkLost", Duration::from_secs(120), &mut seen);
    let status = status_beside(hosts, arm_pid, &split.arms, "arm1: Holding");
    let code = wait_until_done(&mut planner, &lines, &mut seen);
    let context = format!(
        "{}\nstatus: {status}\nplanner host:\n{}\narm host:\n{}",
        seen.join("\n"),
        text(&planner_log),
        text(&arm_log)
    );
    assert_eq!(code, Some(1), "{context}");
    assert!(seen.iter().any(|l| l.contains("executing")), "{context}");
    assert!(text(&arm_log).contains("link lost"), "{context}");
    assert!(
        status.contains("arm1: Holding"),
        "the arm must hold: {context}"
    );
    eprintln!("{context}");
    drop(arm_guard);
}
