//! The bridge's latency against local, in one run, on two "hosts" of this machine (network
//! namespaces joined by a veth pair, each with its own shared memory; see
//! `cell_tests::hosts`):
//!
//! - request → planned event and → first motion tick, as `first_motion` measures them:
//!   planner and executor on one host, then the planner on one and the executor on the
//!   other (`cell run --arms-only` there, a planner-side `cell-bridge` here);
//! - a segment's round trip: sent to the remote executor through the bridges, timed to
//!   its acknowledgement;
//! - `JointState` one-way: a publisher stamps each state with the wall clock (both hosts
//!   share this machine's clock) and a subscriber on the other side reads it, through
//!   iceoryx2 alone, then through both bridges and the veth link;
//! - the handshake: a Zenoh client session opened to the planner host's bridge, start to
//!   connected.
//!
//! All of it twice in one run, over plain TCP (`mode = "none"`) and over mutual TLS with
//! the access control, and the TLS/TCP ratios of the medians at the end.
//!
//! Run as root: `cargo bench -p cell-tests --bench cross_host` (after `cargo build
//! --release --workspace`, which builds the binaries it spawns).

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use cell_ipc::services::{self, create_node};
use cell_ipc::{JointState, ServiceNames};
use cell_tests::hosts::{Host, PLANNER_IP, SplitCell, TwoHosts, split_cell, split_cell_plain};
use cell_tests::latency::{first_motion, summary, wall_clock_s};
use cell_tests::{Terminated, scratch_dir, workspace_binary};

/// What a re-started copy of this bench does, and the cell file it uses.
const ROLE: &str = "CELL_CROSS_HOST_ROLE";
const CELL_FILE: &str = "CELL_CROSS_HOST_CELL";
const RUNS: u64 = 10;
const STATES: usize = 2000;
/// The root of the split cell (the bridges' keys carry it).
const ROOT: &str = "cell";

fn main() {
    match std::env::var(ROLE).as_deref() {
        Ok("motion") => motion(),
        Ok("states") => states(),
        Ok("stamp") => stamp(&std::env::var("CELL_STAMP_ROOT").expect("stamp root")),
        _ => outer(),
    }
}

/// `MEDIAN name value` lines a role printed, for the ratios.
fn medians(out: &str) -> Vec<(String, f64)> {
    out.lines()
        .filter_map(|l| {
            let mut words = l.strip_prefix("MEDIAN ")?.split_whitespace();
            Some((words.next()?.to_string(), words.next()?.parse().ok()?))
        })
        .collect()
}

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values.get(values.len() / 2).copied().unwrap_or(f64::NAN)
}

fn me() -> std::path::PathBuf {
    std::env::current_exe().expect("bench executable")
}

/// Waits for `what` on `child`'s stderr (piped), forwarding nothing; panics after 60 s.
fn wait_ready(child: &mut Child, what: &str) {
    use std::io::{BufRead, BufReader};
    let stderr = child.stderr.take().expect("piped stderr");
    let (tx, rx) = std::sync::mpsc::channel();
    let what = what.to_string();
    std::thread::spawn(move || {
        let mut said = false;
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            if !said && line.contains(&what) {
                said = true;
                let _ = tx.send(());
            }
        }
    });
    rx.recv_timeout(Duration::from_secs(60))
        .expect("the child did not become ready");
}

fn outer() {
    let hosts = TwoHosts::create().unwrap_or_else(|e| {
        panic!("this bench needs root for its two network namespaces: {e}");
    });
    let dir = scratch_dir("cross-host");
    let plain = split_cell_plain(&dir.join("tcp"));
    let secure = split_cell(&dir.join("tls"));
    // CELL_CROSS_HOST_TLS_FIRST=1 runs the TLS half first, to see what the order does.
    let (tcp, tls) = if std::env::var("CELL_CROSS_HOST_TLS_FIRST").as_deref() == Ok("1") {
        let tls = one_setup(&hosts, &dir, &secure, "tls");
        (one_setup(&hosts, &dir, &plain, "tcp"), tls)
    } else {
        let tcp = one_setup(&hosts, &dir, &plain, "tcp");
        (tcp, one_setup(&hosts, &dir, &secure, "tls"))
    };
    println!("TLS / TCP, medians:");
    for (name, t) in &tls {
        if let Some((_, p)) = tcp.iter().find(|(n, _)| n == name) {
            println!("  {name:<28} {t:>9.3} / {p:>9.3} = {:.2}×", t / p);
        }
    }
}

/// The motion, state and handshake measurements on `split` (`label` says which link);
/// the medians the planner host's parts printed.
fn one_setup(
    hosts: &TwoHosts,
    dir: &std::path::Path,
    split: &SplitCell,
    label: &str,
) -> Vec<(String, f64)> {
    std::fs::create_dir_all(dir.join(label)).expect("scratch");
    let planner_config = split.planner.display().to_string();
    let arm_config = split.arms.display().to_string();
    let cell = workspace_binary("cell");
    let mut found = Vec::new();
    let mut in_planner_host = |role: &str| {
        let out = hosts
            .command(Host::Planner, &me())
            .env(ROLE, role)
            .env(CELL_FILE, &planner_config)
            .env("CELL_CROSS_HOST_LABEL", label)
            .env(
                "CELL_CROSS_HOST_ARMS_CERTS",
                split.store.display().to_string(),
            )
            .current_dir(dir)
            .stderr(Stdio::inherit())
            .output()
            .expect("run the planner host's part");
        let text = String::from_utf8_lossy(&out.stdout);
        print!("{text}");
        assert!(
            out.status.success(),
            "the planner host's part ({role}) failed"
        );
        found.extend(medians(&text));
    };

    // The arm host runs its cell, as an operator would start it there.
    let mut arm = hosts.start_arm_cell(&cell, &split.arms, dir);
    wait_ready(&mut arm, "bridge: serving");
    let arm_cell = Terminated(vec![arm]);
    in_planner_host("motion");
    drop(arm_cell);

    // States: the arm host has only its bridge and a stamping publisher.
    let mut bridge = hosts
        .command(Host::Arm, &workspace_binary("cell-bridge"))
        .args(["--side", "arms", "--config", &arm_config])
        .stderr(Stdio::piped())
        .spawn()
        .expect("start the arm host's bridge");
    wait_ready(&mut bridge, "bridge: serving");
    let stamp = hosts
        .beside(bridge.id(), &me())
        .env(ROLE, "stamp")
        .env("CELL_STAMP_ROOT", ROOT)
        .spawn()
        .expect("start the stamping publisher");
    let _arm_side = Terminated(vec![stamp, bridge]);
    in_planner_host("states");
    found
}

/// On the planner host: first motion with a local executor, then with the remote one.
fn motion() {
    let config = std::env::var(CELL_FILE).expect("cell file");
    let local = cell_tests::unique_root("cross-host-local");
    let processes = Terminated(vec![
        cell_tests::spawn_executor(&local),
        cell_tests::spawn_planner(&local),
    ]);
    std::thread::sleep(Duration::from_millis(800));
    let (local_planned, local_motion) = first_motion(&local, RUNS);
    drop(processes);

    let spawn = |program: &str, args: &[&str]| -> Child {
        Command::new(workspace_binary(program))
            .args(args)
            .args(["--config", &config, "--root", ROOT])
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn")
    };
    let processes = Terminated(vec![
        spawn("cell-bridge", &["--side", "planner"]),
        spawn("planner", &["serve"]),
    ]);
    wait_for_link();
    let (remote_planned, remote_motion) = first_motion(ROOT, RUNS);
    let trips = segment_round_trips(ROOT, 200);
    drop(processes);
    println!("MEDIAN segment_round_trip_ms {}", median(trips.clone()));
    println!(
        "segment → its acknowledgement, bridged: {}",
        summary(trips, "ms")
    );
    // Planning time varies from run to run by more than the link costs: the gap between
    // the planned event and the plan's first tick, per run, is what streaming adds.
    let gap = |planned: &[f64], motion: &[f64]| -> Vec<f64> {
        planned.iter().zip(motion).map(|(p, m)| m - p).collect()
    };
    println!(
        "MEDIAN request_to_motion_ms {}",
        median(remote_motion.clone())
    );
    let local_gap = gap(&local_planned, &local_motion);
    let remote_gap = gap(&remote_planned, &remote_motion);
    println!(
        "request → planned event, local:      {}",
        summary(local_planned, "ms")
    );
    println!(
        "request → planned event, bridged:    {}",
        summary(remote_planned, "ms")
    );
    println!(
        "request → first motion tick, local:   {}",
        summary(local_motion, "ms")
    );
    println!(
        "request → first motion tick, bridged: {}",
        summary(remote_motion, "ms")
    );
    println!(
        "planned → first motion, local:   {}",
        summary(local_gap, "ms")
    );
    println!(
        "planned → first motion, bridged: {}",
        summary(remote_gap, "ms")
    );
}

/// `n` segments sent to arm1's executor through the planner host's bridge, one at a time,
/// each timed from the request to its acknowledgement (ms). They are empty, so the
/// executor refuses them without moving: the trip, not the motion, is what is timed.
fn segment_round_trips(root: &str, n: usize) -> Vec<f64> {
    let names = ServiceNames::new(root);
    let node = create_node("cross-host-bench-segments").expect("node");
    let client = services::trajectory_client(&node, &names, "arm1").expect("client");
    let segment = Box::<cell_ipc::TrajectorySegment>::default();
    (0..n)
        .map(|_| {
            let start = Instant::now();
            let pending = client.send(&segment).expect("send a segment");
            loop {
                if pending.receive().expect("the answer").is_some() {
                    return start.elapsed().as_secs_f64() * 1e3;
                }
                assert!(start.elapsed() < Duration::from_secs(5), "no answer in 5 s");
                std::hint::spin_loop();
            }
        })
        .collect()
}

/// Until the planner-side bridge says the link to arm1's host is up.
fn wait_for_link() {
    let names = ServiceNames::new(ROOT);
    let node = create_node("cross-host-bench-link").expect("node");
    let link = services::link_subscriber(&node, &names, "arm1").expect("link");
    let deadline = Instant::now() + Duration::from_secs(30);
    while Instant::now() < deadline {
        if let Some(s) = link.latest().expect("link state")
            && s.payload().up == 1
        {
            // And the executor's state comes across.
            std::thread::sleep(Duration::from_millis(300));
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    panic!("the link to the arm host did not come up within 30 s");
}

/// One-way delays (µs) of `STATES` stamped states on `root`'s arm1.
fn one_way(root: &str) -> Vec<f64> {
    let names = ServiceNames::new(root);
    let node = create_node("cross-host-bench-states").expect("node");
    let state = services::state_subscriber(&node, &names, "arm1").expect("state");
    let mut delays = Vec::with_capacity(STATES);
    let mut last_tick = 0;
    let deadline = Instant::now() + Duration::from_secs(60);
    while delays.len() < STATES && Instant::now() < deadline {
        if let Some(s) = state.latest().expect("state") {
            let arrived = wall_clock_s();
            let s = *s.payload();
            if s.tick != last_tick {
                last_tick = s.tick;
                delays.push((arrived - s.time_s) * 1e6);
            }
        }
        std::hint::spin_loop();
    }
    delays
}

/// On the planner host: state delays from a local publisher, then across the bridges.
fn states() {
    let config = std::env::var(CELL_FILE).expect("cell file");
    let local = cell_tests::unique_root("cross-host-states");
    let publisher = Terminated(vec![
        Command::new(me())
            .env(ROLE, "stamp")
            .env("CELL_STAMP_ROOT", &local)
            .spawn()
            .expect("start the local publisher"),
    ]);
    std::thread::sleep(Duration::from_millis(300));
    let local_delays = one_way(&local);
    drop(publisher);
    let bridge = Terminated(vec![
        Command::new(workspace_binary("cell-bridge"))
            .args(["--side", "planner", "--config", &config, "--root", ROOT])
            .stderr(Stdio::null())
            .spawn()
            .expect("start the planner host's bridge"),
    ]);
    wait_for_link();
    let bridged_delays = one_way(ROOT);
    let handshakes = handshakes();
    drop(bridge);
    println!("MEDIAN state_one_way_us {}", median(bridged_delays.clone()));
    println!("MEDIAN handshake_ms {}", median(handshakes.clone()));
    println!(
        "[{}] handshake (client session to the planner host's bridge): {}",
        std::env::var("CELL_CROSS_HOST_LABEL").unwrap_or_default(),
        summary(handshakes, "ms")
    );
    println!(
        "[{}]",
        std::env::var("CELL_CROSS_HOST_LABEL").unwrap_or_default()
    );
    println!(
        "JointState one-way, local (iceoryx2):          {}",
        summary(local_delays, "µs")
    );
    println!(
        "JointState one-way, bridged (Zenoh over veth): {}",
        summary(bridged_delays, "µs")
    );
}

/// Opens 20 Zenoh client sessions to the planner host's bridge, one after another, each
/// with the arm host's certificate when the link is TLS; how long each took (ms).
fn handshakes() -> Vec<f64> {
    use zenoh::Wait;
    let tls = std::env::var("CELL_CROSS_HOST_LABEL").as_deref() == Ok("tls");
    let certs =
        std::path::PathBuf::from(std::env::var("CELL_CROSS_HOST_ARMS_CERTS").unwrap_or_default());
    let (scheme, mut settings) = ("tcp", vec![("mode", "\"client\"".to_string())]);
    let scheme = if tls {
        let file = |p: std::path::PathBuf| format!("\"{}\"", p.display());
        settings.push((
            "transport/link/tls/root_ca_certificate",
            file(cell_certs::ca_cert_path(&certs)),
        ));
        settings.push(("transport/link/tls/enable_mtls", "true".into()));
        settings.push((
            "transport/link/tls/connect_certificate",
            file(cell_certs::Role::Arms.cert_path(&certs)),
        ));
        settings.push((
            "transport/link/tls/connect_private_key",
            file(cell_certs::Role::Arms.key_path(&certs)),
        ));
        "tls"
    } else {
        scheme
    };
    let endpoint = format!("[\"{scheme}/{PLANNER_IP}:7447\"]");
    settings.push(("connect/endpoints", endpoint));
    settings.push(("scouting/multicast/enabled", "false".into()));
    (0..20)
        .map(|_| {
            let mut config = zenoh::Config::default();
            for (key, value) in &settings {
                config.insert_json5(key, value).expect("a zenoh setting");
            }
            let start = Instant::now();
            let session = zenoh::open(config).wait().expect("a session to the bridge");
            let took = start.elapsed().as_secs_f64() * 1e3;
            let _ = session.close().wait();
            took
        })
        .collect()
}

/// Publishes a `JointState` every 4 ms (the executor's rate) whose `time_s` is the wall
/// clock at publishing, until killed.
fn stamp(root: &str) {
    let names = ServiceNames::new(root);
    let node = create_node("cross-host-bench-stamp").expect("node");
    let publisher = services::state_publisher(&node, &names, "arm1").expect("publisher");
    let mut state = JointState {
        executor_pid: std::process::id(),
        ..JointState::default()
    };
    state.part_pose = cell_ipc::Pose::IDENTITY;
    loop {
        state.tick += 1;
        state.time_s = wall_clock_s();
        publisher.publish(&state, true).expect("publish");
        if node.wait(Duration::from_millis(4)).is_err() {
            return;
        }
    }
}
