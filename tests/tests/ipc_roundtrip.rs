//! Every message type crosses a process boundary over real iceoryx2 shared memory and
//! arrives equal to what was sent, in both directions.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use cell_ipc::ServiceNames;
use cell_ipc::services::{self, create_node};
use cell_tests::{samples, unique_root};

const TIMEOUT: Duration = Duration::from_secs(10);

/// Collects responses of `pending` until `count` arrived or the timeout passes.
macro_rules! collect {
    ($endpoint:expr, $pending:expr, $count:expr) => {{
        let start = Instant::now();
        let mut out = Vec::new();
        while out.len() < $count && start.elapsed() < TIMEOUT {
            while let Some(response) = $pending.receive().expect("receive a response") {
                out.push(*response.payload());
            }
            if out.len() < $count {
                $endpoint.wait(Duration::from_millis(50));
            }
        }
        out
    }};
}

#[test]
fn every_message_type_round_trips_between_processes() {
    let root = unique_root("ipc");
    let arm = "arm1";
    let mut peer = Command::new(env!("CARGO_BIN_EXE_ipc-peer"))
        .args([&root, arm])
        .stdout(Stdio::piped())
        .spawn()
        .expect("spawn ipc-peer");
    let mut line = String::new();
    BufReader::new(peer.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();
    assert_eq!(line.trim(), "ready", "peer did not come up");

    let names = ServiceNames::new(&root);
    let node = create_node("ipc-roundtrip-test").unwrap();

    // Peer → us, publish-subscribe.
    let state = services::state_subscriber(&node, &names, arm).unwrap();
    let start = Instant::now();
    let received = loop {
        if let Some(sample) = state.latest().unwrap() {
            break *sample.payload();
        }
        assert!(start.elapsed() < TIMEOUT, "no JointState arrived");
        state.wait(Duration::from_millis(50));
    };
    assert_eq!(received, samples::joint_state());
    assert!(received.validate().is_ok());

    // Us → peer and back, request-response: the peer answers with the samples only when
    // what it received equals the sample request.
    let plan = services::plan_client(&node, &names).unwrap();
    let pending = plan.send(&samples::placement_request()).unwrap();
    let events = collect!(plan, pending, samples::plan_events().len());
    assert_eq!(events, samples::plan_events());
    for event in &events {
        event.validate().unwrap();
    }

    let trajectory = services::trajectory_client(&node, &names, arm).unwrap();
    let pending = trajectory.send(&samples::segment()).unwrap();
    let acks = collect!(trajectory, pending, 1);
    assert_eq!(acks, [samples::segment_ack()]);

    let command = services::command_client(&node, &names, arm).unwrap();
    let pending = command.send(&samples::command()).unwrap();
    let acks = collect!(command, pending, 1);
    assert_eq!(acks, [samples::command_ack()]);

    let status = peer.wait().unwrap();
    assert!(status.success(), "peer exited with {status}");
}

#[test]
fn a_mismatching_request_is_detected_by_the_peer() {
    // Proves the comparison on the far side can fail: a changed field gets a marked answer.
    let root = unique_root("ipc-mismatch");
    let arm = "arm1";
    let mut peer = Command::new(env!("CARGO_BIN_EXE_ipc-peer"))
        .args([&root, arm])
        .stdout(Stdio::piped())
        .spawn()
        .expect("spawn ipc-peer");
    let mut line = String::new();
    BufReader::new(peer.stdout.take().unwrap())
        .read_line(&mut line)
        .unwrap();

    let names = ServiceNames::new(&root);
    let node = create_node("ipc-mismatch-test").unwrap();
    let trajectory = services::trajectory_client(&node, &names, arm).unwrap();
    let mut segment = samples::segment();
    segment.waypoints[200].positions_rad[4] += 1e-12;
    let pending = trajectory.send(&segment).unwrap();
    let acks = collect!(trajectory, pending, 1);
    assert_eq!(acks.len(), 1);
    assert_eq!(
        acks[0].text.as_str(),
        Some("peer: segment differs from the sample")
    );

    let command = services::command_client(&node, &names, arm).unwrap();
    let pending = command.send(&samples::command()).unwrap();
    let _ = collect!(command, pending, 1);
    assert!(peer.wait().unwrap().success());
}
