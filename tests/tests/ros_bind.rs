//! The face takes DDS traffic only on the interface the cell file names (loopback by
//! default): from another host every port it listens on is closed, while it still serves on
//! the loopback. The cell runs in a network namespace with a veth link to a second one, the
//! other host; a plain socket beside the face shows the probe sees an open port as open.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use cell_tests::hosts::ip;
use cell_tests::ros::{LoopbackOnly, ServingCell, scripts};
use serde_json::Value;

const DOMAIN: u16 = 31;

/// The UDP ports `program` listens on in namespace `ns`, each with its bound address.
fn listening(ns: &str, program: &str) -> Vec<(String, u16)> {
    let out = Command::new("ip")
        .args(["netns", "exec", ns, "ss", "-ulnpH"])
        .output()
        .expect("ss from iproute2");
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .filter(|l| l.contains(&format!("((\"{program}\"")))
        .filter_map(|l| {
            let local = l.split_whitespace().nth(3)?;
            let (address, port) = local.rsplit_once(':')?;
            Some((address.to_string(), port.parse().ok()?))
        })
        .collect()
}

/// A veth link between namespaces `cell` (10.77.0.1) and `other` (10.77.0.2), up; the
/// name of its end in `cell`.
fn veth(cell: &str, other: &str) -> String {
    let tag = std::process::id() % 100_000;
    let (here, there) = (format!("vc{tag}a"), format!("vc{tag}b"));
    #[rustfmt::skip]
    ip(&["link", "add", &here, "netns", cell, "type", "veth", "peer", "name", &there, "netns", other]).unwrap();
    ip(&["-n", cell, "addr", "add", "10.77.0.1/24", "dev", &here]).unwrap();
    ip(&["-n", other, "addr", "add", "10.77.0.2/24", "dev", &there]).unwrap();
    ip(&["-n", cell, "link", "set", &here, "up"]).unwrap();
    ip(&["-n", other, "link", "set", &there, "up"]).unwrap();
    here
}

#[test]
fn from_another_host_every_port_of_the_face_is_closed() {
    let cell = ServingCell::serve("ros-bind", DOMAIN, "when_idle", Some(""));
    let other = LoopbackOnly::create("ros-bind-peer").expect("a second namespace");
    let here = veth(&cell.ns.name, &other.name);

    // The face's sockets, once it serves (its discovery and user ports, unicast and
    // multicast, and its sender's).
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut ports = Vec::new();
    while ports.len() < 4 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(300));
        ports = listening(&cell.ns.name, "cell-ros");
    }
    assert!(ports.len() >= 4, "cell-ros listens on {ports:?}");
    for (address, port) in &ports {
        assert_eq!(
            address, "0.0.0.0%lo",
            "port {port} is bound to {address}, not kept to lo"
        );
    }
    // A plain socket open to every interface, beside the face: the probe's positive control.
    let mut open = Command::new("ip")
        .args(["netns", "exec", &cell.ns.name, "python3", "-c"])
        .arg("import socket, time\ns = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)\ns.bind(('0.0.0.0', 47999))\ntime.sleep(60)")
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let mut args: Vec<String> = vec![
        scripts().join("probe.py").display().to_string(),
        "10.77.0.1".into(),
    ];
    args.extend(ports.iter().map(|(_, p)| p.to_string()));
    args.push("47999".into());
    let out = Command::new("ip")
        .args(["netns", "exec", &other.name, "python3"])
        .args(&args)
        .output()
        .unwrap();
    let _ = open.kill();
    let _ = open.wait();
    let text = String::from_utf8_lossy(&out.stdout);
    let seen: Value = serde_json::from_str(text.trim()).unwrap_or_else(|e| {
        panic!(
            "probe.py: {e}: {text}{}",
            String::from_utf8_lossy(&out.stderr)
        )
    });
    assert_eq!(
        seen["47999"], "open",
        "the probe must see an open port: {seen}"
    );
    for (_, port) in &ports {
        assert_eq!(
            seen[port.to_string()],
            "closed",
            "port {port} took a datagram from another host: {seen}"
        );
    }
    // And the face still serves on its loopback: states reach rclpy there.
    let heard = cell.script("cell.py", &["commands"]);
    assert_eq!(heard["answers"][0]["accepted"], true, "{heard}");
    ip(&["-n", &cell.ns.name, "link", "delete", &here]).ok();
}
