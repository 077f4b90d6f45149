//! The gripper command → status round trip the driver's thread pays, over Modbus TCP on
//! loopback and over Modbus RTU on a pseudo-terminal pair: a status read (function 3) and
//! an action write (function 16), each answered by the simulated 2F-85 on a thread of its
//! own. The baseline in the same run is a bare echo of a frame of the same size over the
//! same pipe (no codec, no gripper): the ratio is what the Modbus layer and the simulated
//! gripper add to the transport itself.
//!
//! `cargo bench -p cell-gripper --bench round_trip`

use std::io::{Read, Write};
use std::net::TcpListener;
use std::time::{Duration, Instant};

use cell_gripper::client::Client;
use cell_gripper::modbus::{Registers, Request, Transport};
use cell_gripper::port::{Port, Pty};
use cell_gripper::robotiq::{ACTION_REQUEST_REGISTER, ActionRequest, STATUS_REGISTER};
use cell_gripper::simulated::{SimulatedConfig, SimulatedGripper};

const ROUNDS: usize = 3000;

/// Serves Modbus requests (or, with `echo`, echoes bytes) on `pipe` until it closes.
fn serve(mut pipe: impl Read + Write, transport: Transport, echo: bool) {
    let mut gripper = SimulatedGripper::new(SimulatedConfig {
        activation_s: 0.0,
        ..SimulatedConfig::default()
    });
    let (mut buf, mut len) = ([0u8; 512], 0);
    loop {
        let n = match pipe.read(&mut buf[len..]) {
            Ok(0) | Err(_) => return,
            Ok(n) => n,
        };
        if echo {
            if pipe.write_all(&buf[..n]).is_err() {
                return;
            }
            continue;
        }
        len += n;
        while let Ok(d) = transport.decode_request(&buf[..len]) {
            let answer = gripper.answer(&d.message);
            let frame = transport.encode_response(d.unit, d.transaction, &answer);
            if pipe.write_all(frame.as_bytes()).is_err() {
                return;
            }
            buf.copy_within(d.used..len, 0);
            len -= d.used;
        }
    }
}

/// p50, p99 and max of `samples` (µs).
fn summary(mut samples: Vec<f64>) -> (f64, f64, f64) {
    samples.sort_by(f64::total_cmp);
    let at = |q: f64| samples[((samples.len() - 1) as f64 * q) as usize];
    (at(0.5), at(0.99), samples[samples.len() - 1])
}

fn timed(mut once: impl FnMut()) -> (f64, f64, f64) {
    for _ in 0..100 {
        once();
    }
    let samples = (0..ROUNDS)
        .map(|_| {
            let t = Instant::now();
            once();
            t.elapsed().as_secs_f64() * 1e6
        })
        .collect();
    summary(samples)
}

fn modbus(client: &mut Client) -> [(f64, f64, f64); 2] {
    let read = Request::ReadHolding {
        start: STATUS_REGISTER,
        count: 3,
    };
    let mut position = 0u8;
    let timeout = Duration::from_millis(500);
    let status = timed(|| {
        client.exchange(&read, timeout).expect("status");
    });
    let write = timed(|| {
        position = position.wrapping_add(1);
        let values = Registers::new(
            &ActionRequest {
                activate: true,
                go_to: true,
                position,
                speed: 255,
                force: 100,
                ..ActionRequest::default()
            }
            .to_registers(),
        )
        .expect("three registers");
        client
            .exchange(
                &Request::WriteMultiple {
                    start: ACTION_REQUEST_REGISTER,
                    values,
                },
                timeout,
            )
            .expect("write");
    });
    [status, write]
}

/// A frame-sized write and its echo, through `port`.
fn echo(port: &mut Port, bytes: usize) -> (f64, f64, f64) {
    let out = vec![0x5Au8; bytes];
    let mut back = vec![0u8; bytes];
    timed(|| {
        port.send(&out).expect("send");
        let mut got = 0;
        while got < bytes {
            got += port
                .receive(&mut back[got..], Duration::from_millis(500))
                .expect("echo");
        }
    })
}

fn tcp_pair(echo: bool) -> Port {
    let listener = TcpListener::bind("127.0.0.1:0").expect("listen");
    let address = listener.local_addr().expect("address");
    std::thread::spawn(move || {
        let (stream, _) = listener.accept().expect("accept");
        stream.set_nodelay(true).expect("nodelay");
        serve(stream, Transport::Tcp, echo);
    });
    Port::connect_tcp(address, Duration::from_secs(1)).expect("connect")
}

fn rtu_pair(echo: bool) -> Port {
    let pty = Pty::open().expect("pty");
    let path = pty.slave_path.clone();
    std::thread::spawn(move || {
        let Pty { master, .. } = pty;
        serve(master, Transport::Rtu, echo);
    });
    Port::open_serial(&path, 115_200).expect("open the pty")
}

fn row(what: &str, (p50, p99, max): (f64, f64, f64), base: (f64, f64, f64)) {
    println!(
        "{what:<34} p50 {p50:7.1} µs  p99 {p99:7.1} µs  max {max:8.1} µs  ({:.2}x the bare echo's p50)",
        p50 / base.0
    );
}

fn main() {
    println!("gripper command -> status round trip, {ROUNDS} rounds each");
    // Frame sizes: a status read's answer over TCP is 15 bytes, over RTU 11.
    let mut tcp = Client::new(tcp_pair(false), Transport::Tcp, 9);
    let tcp_base = echo(&mut tcp_pair(true), 15);
    let [status, write] = modbus(&mut tcp);
    row("TCP loopback, bare echo (15 B)", tcp_base, tcp_base);
    row("TCP, status read (function 3)", status, tcp_base);
    row("TCP, action write (function 16)", write, tcp_base);
    let mut rtu = Client::new(rtu_pair(false), Transport::Rtu, 9);
    let rtu_base = echo(&mut rtu_pair(true), 11);
    let [status, write] = modbus(&mut rtu);
    row("RTU on a pty, bare echo (11 B)", rtu_base, rtu_base);
    row("RTU on a pty, status read", status, rtu_base);
    row("RTU on a pty, action write", write, rtu_base);
    println!(
        "(a pty has no baud rate: on a real 115200 baud line an 8-byte request and an 11-byte answer add about {:.0} µs of wire time)",
        (8.0 + 11.0) * 10.0 / 115_200.0 * 1e6
    );
}
