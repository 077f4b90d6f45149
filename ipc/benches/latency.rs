//! One-way latency (round trip / 2) of a `JointState` and a full `TrajectorySegment`
//! between two threads with their own iceoryx2 nodes, against a Unix-domain-socket +
//! serde (postcard) baseline and the cell's cross-host frames (`cell_ipc::wire`, encoded
//! and decoded with validation) over the same kind of socket, in the same run. The iceoryx2 sides spin on receive(); the
//! socket sides block in read(), as a socket user would; messages go through the same
//! loan-and-write path the cell uses (one copy into shared memory).
//! Run with `cargo bench -p cell-ipc --bench latency`.

use std::io::{Read, Write};
use std::os::unix::net::UnixStream;
use std::time::Instant;

use cell_ipc::services::{Ipc, create_node};
use cell_ipc::wire::{self, WireMessage};
use cell_ipc::{JointState, SEGMENT_CAPACITY, TrajectorySegment, Waypoint};
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

#[derive(Serialize, Deserialize)]
struct JointStateWire {
    tick: u64,
    time_s: f64,
    positions: [f64; 6],
    velocities: [f64; 6],
    commanded_positions: [f64; 6],
    commanded_velocities: [f64; 6],
    gripper_width_m: f64,
    part_pose: [f64; 7],
    part_attached: u32,
    mode: u32,
    active_plan_id: u64,
    active_segment: u32,
    active_waypoint: u32,
    queued_segments: u32,
    last_completed_plan_id: u64,
    last_abort: u32,
    last_aborted_plan_id: u64,
    timing: [f64; 3],
    /// Overruns, samples logged, samples dropped, failed publishes.
    counters: [u64; 4],
}

#[derive(Serialize, Deserialize)]
struct WaypointWire {
    t: f64,
    q: [f64; 6],
    v: [f64; 6],
    gripper: u32,
    width: f64,
}

#[derive(Serialize, Deserialize)]
struct SegmentWire {
    plan_id: u64,
    index: u32,
    count: u32,
    flags: u32,
    part_pose: [f64; 7],
    waypoints: Vec<WaypointWire>,
}

/// What the benchmark needs of a message: a sequence number and its serde mirror.
trait Message: Copy + std::fmt::Debug + ZeroCopySend + Send + 'static {
    type Wire: Serialize + for<'de> Deserialize<'de>;
    fn sample(sequence: u64) -> Self;
    fn sequence(&self) -> u64;
    fn to_wire(&self) -> Self::Wire;
    fn from_wire(wire: Self::Wire) -> Self;
}

impl Message for JointState {
    type Wire = JointStateWire;
    fn sample(sequence: u64) -> Self {
        JointState {
            tick: sequence,
            positions_rad: [0.1; 6],
            ..JointState::default()
        }
    }
    fn sequence(&self) -> u64 {
        self.tick
    }
    fn to_wire(&self) -> JointStateWire {
        JointStateWire {
            tick: self.tick,
            time_s: self.time_s,
            positions: self.positions_rad,
            velocities: self.velocities_rad_s,
            commanded_positions: self.commanded_positions_rad,
            commanded_velocities: self.commanded_velocities_rad_s,
            gripper_width_m: self.gripper_width_m,
            part_pose: pose_array(&self.part_pose),
            part_attached: self.part_attached,
            mode: self.mode,
            active_plan_id: self.active_plan_id,
            active_segment: self.active_segment,
            active_waypoint: self.active_waypoint,
            queued_segments: self.queued_segments,
            last_completed_plan_id: self.last_completed_plan_id,
            last_abort: self.last_abort,
            last_aborted_plan_id: self.last_aborted_plan_id,
            timing: [
                self.timing.nominal_period_s,
                self.timing.last_period_s,
                self.timing.max_jitter_s,
            ],
            counters: [
                self.timing.overruns,
                self.timing.log_samples,
                self.timing.log_dropped,
                self.timing.publish_failures,
            ],
        }
    }
    fn from_wire(w: JointStateWire) -> Self {
        JointState {
            tick: w.tick,
            time_s: w.time_s,
            positions_rad: w.positions,
            velocities_rad_s: w.velocities,
            ..JointState::default()
        }
    }
}

impl Message for TrajectorySegment {
    type Wire = SegmentWire;
    fn sample(sequence: u64) -> Self {
        let mut s = TrajectorySegment {
            plan_id: sequence,
            waypoint_count: SEGMENT_CAPACITY as u32,
            ..TrajectorySegment::default()
        };
        for (k, w) in s.waypoints.iter_mut().enumerate() {
            *w = Waypoint {
                time_from_start_s: k as f64 * 0.01,
                positions_rad: [k as f64 * 1e-3; 6],
                ..Waypoint::default()
            };
        }
        s
    }
    fn sequence(&self) -> u64 {
        self.plan_id
    }
    fn to_wire(&self) -> SegmentWire {
        SegmentWire {
            plan_id: self.plan_id,
            index: self.segment_index,
            count: self.segment_count,
            flags: self.flags,
            part_pose: pose_array(&self.part_pose),
            waypoints: self
                .waypoints()
                .iter()
                .map(|w| WaypointWire {
                    t: w.time_from_start_s,
                    q: w.positions_rad,
                    v: w.velocities_rad_s,
                    gripper: w.gripper,
                    width: w.gripper_width_m,
                })
                .collect(),
        }
    }
    fn from_wire(w: SegmentWire) -> Self {
        let mut s = TrajectorySegment {
            plan_id: w.plan_id,
            segment_index: w.index,
            segment_count: w.count,
            flags: w.flags,
            ..TrajectorySegment::default()
        };
        for (k, wp) in w.waypoints.iter().enumerate().take(SEGMENT_CAPACITY) {
            s.waypoints[k] = Waypoint {
                time_from_start_s: wp.t,
                positions_rad: wp.q,
                velocities_rad_s: wp.v,
                gripper: wp.gripper,
                _reserved: 0,
                gripper_width_m: wp.width,
            };
        }
        s.waypoint_count = w.waypoints.len() as u32;
        s
    }
}

fn pose_array(p: &cell_ipc::Pose) -> [f64; 7] {
    let [x, y, z] = p.translation_m;
    let [qx, qy, qz, qw] = p.rotation_xyzw;
    [x, y, z, qx, qy, qz, qw]
}

fn percentiles(mut one_way_us: Vec<f64>) -> (f64, f64) {
    one_way_us.sort_by(f64::total_cmp);
    let at = |p: f64| one_way_us[((one_way_us.len() - 1) as f64 * p).round() as usize];
    (at(0.5), at(0.99))
}

type PubSub<M> = iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, M, ()>;

fn service<M: Message>(node: &iceoryx2::node::Node<Ipc>, root: &str, suffix: &str) -> PubSub<M> {
    let name = format!("{root}/{suffix}");
    node.service_builder(&name.as_str().try_into().expect("name"))
        .publish_subscribe::<M>()
        .subscriber_max_buffer_size(4)
        .open_or_create()
        .expect("service")
}

/// iceoryx2: ping and pong publish-subscribe services, each side polling.
fn iceoryx2_round_trips<M: Message>(name: &str, iterations: usize) -> (f64, f64) {
    let root = format!("bench-latency-{}-{name}", std::process::id());
    let echo_root = root.clone();
    let ready = std::sync::Arc::new(std::sync::Barrier::new(2));
    let echo_ready = ready.clone();
    let echo_root_service = move || {
        let node = create_node("bench-echo").expect("node");
        let ping = service::<M>(&node, &echo_root, "ping")
            .subscriber_builder()
            .create()
            .expect("subscriber");
        let pong = service::<M>(&node, &echo_root, "pong")
            .publisher_builder()
            .create()
            .expect("publisher");
        echo_ready.wait();
        for _ in 0..iterations {
            let sample = loop {
                if let Some(s) = ping.receive().expect("receive") {
                    break s;
                }
            };
            let value = *sample.payload();
            pong.send_copy(value).expect("send");
        }
    };
    let echo = std::thread::spawn(echo_root_service);
    let node = create_node("bench-ping").expect("node");
    let ping = service::<M>(&node, &root, "ping")
        .publisher_builder()
        .create()
        .expect("publisher");
    let pong = service::<M>(&node, &root, "pong")
        .subscriber_builder()
        .create()
        .expect("subscriber");
    ready.wait();
    std::thread::sleep(std::time::Duration::from_millis(50));
    let mut times = Vec::with_capacity(iterations);
    for i in 0..iterations {
        let message = M::sample(i as u64);
        let t = Instant::now();
        ping.loan_uninit()
            .expect("loan")
            .write_payload(message)
            .send()
            .expect("send");
        let back = loop {
            if let Some(s) = pong.receive().expect("receive") {
                break *s.payload();
            }
        };
        times.push(t.elapsed().as_secs_f64() * 1e6 / 2.0);
        assert_eq!(back.sequence(), i as u64);
    }
    echo.join().expect("echo thread");
    percentiles(times)
}

fn write_frame(stream: &mut UnixStream, bytes: &[u8]) {
    stream
        .write_all(&(bytes.len() as u32).to_le_bytes())
        .expect("write");
    stream.write_all(bytes).expect("write");
}

fn read_frame(stream: &mut UnixStream, buffer: &mut Vec<u8>) {
    let mut len = [0u8; 4];
    stream.read_exact(&mut len).expect("read");
    buffer.resize(u32::from_le_bytes(len) as usize, 0);
    stream.read_exact(buffer).expect("read");
}

/// Unix stream socket, each message serialised with postcard both ways.
fn socket_round_trips<M: Message>(iterations: usize) -> (f64, f64) {
    let (mut a, mut b) = UnixStream::pair().expect("socket pair");
    let echo = std::thread::spawn(move || {
        let mut buffer = Vec::new();
        for _ in 0..iterations {
            read_frame(&mut b, &mut buffer);
            let value = M::from_wire(postcard::from_bytes(&buffer).expect("decode"));
            write_frame(
                &mut b,
                &postcard::to_allocvec(&value.to_wire()).expect("encode"),
            );
        }
    });
    let mut buffer = Vec::new();
    let mut times = Vec::with_capacity(iterations);
    for i in 0..iterations {
        let message = M::sample(i as u64);
        let t = Instant::now();
        write_frame(
            &mut a,
            &postcard::to_allocvec(&message.to_wire()).expect("encode"),
        );
        read_frame(&mut a, &mut buffer);
        let back = M::from_wire(postcard::from_bytes(&buffer).expect("decode"));
        times.push(t.elapsed().as_secs_f64() * 1e6 / 2.0);
        assert_eq!(back.sequence(), i as u64);
    }
    echo.join().expect("echo thread");
    percentiles(times)
}

/// Unix stream socket, each message as a `cell_ipc::wire` frame both ways (encoded into a
/// reused buffer, decoded in place and validated). Returns p50, p99 and the frame size.
fn wire_round_trips<M: Message + WireMessage>(iterations: usize) -> (f64, f64, usize) {
    let (mut a, mut b) = UnixStream::pair().expect("socket pair");
    let echo = std::thread::spawn(move || {
        let (mut frame, mut out) = (Vec::new(), Vec::new());
        let mut value = M::sample(0);
        for _ in 0..iterations {
            read_frame(&mut b, &mut frame);
            wire::decode_into(&frame, &mut value).expect("decode");
            wire::encode(&value, &mut out);
            write_frame(&mut b, &out);
        }
    });
    let (mut frame, mut out) = (Vec::new(), Vec::new());
    let mut back = M::sample(0);
    let mut times = Vec::with_capacity(iterations);
    for i in 0..iterations {
        let message = M::sample(i as u64);
        let t = Instant::now();
        wire::encode(&message, &mut out);
        write_frame(&mut a, &out);
        read_frame(&mut a, &mut frame);
        wire::decode_into(&frame, &mut back).expect("decode");
        times.push(t.elapsed().as_secs_f64() * 1e6 / 2.0);
        assert_eq!(back.sequence(), i as u64);
    }
    echo.join().expect("echo thread");
    let (p50, p99) = percentiles(times);
    (p50, p99, out.len())
}

fn main() {
    println!("one-way latency (round trip / 2) between two threads, µs");
    println!(
        "{:<20} {:>10} {:>12} {:>12} {:>12}",
        "message", "bytes", "transport", "p50", "p99"
    );
    for (name, size, ice, uds, frames) in [
        (
            "JointState",
            std::mem::size_of::<JointState>(),
            iceoryx2_round_trips::<JointState>("state", 20_000),
            socket_round_trips::<JointState>(20_000),
            wire_round_trips::<JointState>(20_000),
        ),
        (
            "TrajectorySegment",
            std::mem::size_of::<TrajectorySegment>(),
            iceoryx2_round_trips::<TrajectorySegment>("segment", 5_000),
            socket_round_trips::<TrajectorySegment>(5_000),
            wire_round_trips::<TrajectorySegment>(5_000),
        ),
    ] {
        println!(
            "{name:<20} {size:>10} {:>12} {:>12.2} {:>12.2}",
            "iceoryx2", ice.0, ice.1
        );
        println!(
            "{:<20} {:>10} {:>12} {:>12.2} {:>12.2}",
            "", "", "uds+postcard", uds.0, uds.1
        );
        println!(
            "{:<20} {:>10} {:>12} {:>12.2} {:>12.2}",
            "", frames.2, "uds+wire", frames.0, frames.1
        );
        println!(
            "{:<20} {:>10} {:>12} {:>12.1}x {:>11.1}x  socket / iceoryx2",
            "",
            "",
            "ratio",
            uds.0 / ice.0,
            uds.1 / ice.1
        );
        println!(
            "{:<20} {:>10} {:>12} {:>12.2}x {:>11.2}x  wire / postcard, same socket",
            "",
            "",
            "ratio",
            frames.0 / uds.0,
            frames.1 / uds.1
        );
    }
}
