//! EGM round trip through the executor against a bare UDP echo, in one run.
//!
//! The bench plays the robot controller: every 4 ms it sends an `EgmRobot` message to a
//! real `executor` process (driver "egm", no simulated controller) and times the answer
//! (`EgmSensor`). The answer comes from the control tick the message started, so the
//! round trip is the loop's wake-up latency plus one tick's work plus the loopback's two
//! ways. The baseline is a thread that echoes each datagram at once, timed the same way.
//! `cargo bench -p cell-tests --bench egm_round_trip` (EGM_BENCH_SECONDS, default 10).

use std::net::UdpSocket;
use std::process::Stdio;
use std::time::{Duration, Instant};

const CYCLE: Duration = Duration::from_millis(4);

fn robot_message(seqno: u32) -> Vec<u8> {
    let home = cell_robot::HOME.map(f64::to_degrees);
    cell_tests::egm_robot_message(seqno, &home, true)
}

/// Round trips (µs) of `count` exchanges with whatever answers on `port`, one per cycle.
fn round_trips(socket: &UdpSocket, port: u16, count: u32) -> (Vec<f64>, u32) {
    socket.set_read_timeout(Some(CYCLE)).unwrap();
    let mut buf = [0u8; 2048];
    let mut out = Vec::with_capacity(count as usize);
    let mut unanswered = 0;
    let mut next = Instant::now();
    for seqno in 1..=count {
        next += CYCLE;
        if let Some(wait) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        // Answers to earlier messages that came late are not this one's.
        socket.set_nonblocking(true).unwrap();
        while socket.recv_from(&mut buf).is_ok() {}
        socket.set_nonblocking(false).unwrap();
        let sent = Instant::now();
        socket
            .send_to(&robot_message(seqno), ("127.0.0.1", port))
            .unwrap();
        match socket.recv_from(&mut buf) {
            Ok(_) => out.push(sent.elapsed().as_secs_f64() * 1e6),
            Err(_) => unanswered += 1,
        }
    }
    (out, unanswered)
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn describe(name: &str, mut v: Vec<f64>, unanswered: u32) -> f64 {
    v.sort_by(f64::total_cmp);
    let p50 = percentile(&v, 0.5);
    println!(
        "{name:<28} p50 {p50:>7.1} µs  p99 {:>7.1} µs  max {:>8.1} µs  ({} answered, {unanswered} not within 4 ms)",
        percentile(&v, 0.99),
        v[v.len() - 1],
        v.len()
    );
    p50
}

fn main() {
    let seconds: u32 = std::env::var("EGM_BENCH_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(10);
    let count = seconds * 250;
    let port = 39_000 + (std::process::id() % 1000) as u16;
    let dir = cell_tests::scratch_dir("egm-bench");
    let (_, default, _) =
        cell_tests::run_to_end(cell_tests::cell_command("cell").args(["config", "default"]));
    let config = dir.join("egm.toml");
    std::fs::write(
        &config,
        default
            // The executor's driver line (the gripper has a `driver` too).
            .replace(
                "driver = \"sim\"                      # \"sim\" (simulated IRB140",
                "driver = \"egm\"                      # \"sim\" (simulated IRB140",
            )
            .replace("port = 6511", &format!("port = {port}"))
            .replace("simulate_robot = true", "simulate_robot = false"),
    )
    .unwrap();

    // Baseline: a bare echo on its own thread.
    let echo = UdpSocket::bind("127.0.0.1:0").unwrap();
    let echo_port = echo.local_addr().unwrap().port();
    std::thread::spawn(move || {
        let mut buf = [0u8; 2048];
        while let Ok((n, from)) = echo.recv_from(&mut buf) {
            let _ = echo.send_to(&buf[..n], from);
        }
    });
    let robot = UdpSocket::bind("127.0.0.1:0").unwrap();
    let (echo_rtt, echo_lost) = round_trips(&robot, echo_port, count);

    let mut executor = cell_tests::cell_command("executor")
        .args(["--arm", "arm1", "--log-sink", "none", "--root"])
        .arg(cell_tests::unique_root("egm-bench"))
        .arg("--config")
        .arg(&config)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Until the executor's control loop runs, its answers come from the start-up wait.
    let _ = round_trips(&robot, port, 500);
    let (egm_rtt, egm_lost) = round_trips(&robot, port, count);
    cell_tests::signal(&mut executor, "-TERM");
    let out = executor.wait_with_output().unwrap();
    let log = String::from_utf8_lossy(&out.stderr);

    println!("EGM round trip, robot message sent → sensor answer received, {seconds} s at 250 Hz:");
    let echo_p50 = describe("bare UDP echo (thread)", echo_rtt, echo_lost);
    let egm_p50 = describe("executor (EGM driver)", egm_rtt, egm_lost);
    println!("ratio of medians: {:.1}×", egm_p50 / echo_p50);
    for line in log
        .lines()
        .filter(|l| l.contains("stopped after") || l.contains("EGM:"))
    {
        println!("{line}");
    }
}
