//! The control thread neither allocates nor frees once it runs.
//!
//! This binary installs a counting global allocator that counts only on threads that
//! asked for it: the control thread does, through `LoopSettings::realtime_section`, from
//! its first tick to its last. The test then drives the real loop, the real IPC server
//! and real shared memory through everything a cell does: a plan split in two segments,
//! a segment refused by the IPC thread's checks and one refused by the control thread's
//! continuity check, a bad command, a hold and a resume, a stop, a reset, a second plan,
//! and logging through the tap. Not one allocation may happen on the control thread:
//! with the simulated arm, and with the EGM driver against a simulated IRC5 on a thread
//! (decoding, answering, counting), and with a Robotiq 2F-85 over Modbus TCP (the jaw
//! commands handed to the gripper's thread, its reports taken back), each with the
//! default cell's physics hand (a part in a rapier world stepped on a thread of its own).
//! The tests share the counters, so an allocation in any fails all.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use cell_config::CellConfig;
use cell_controller::executor::control_loop::{self, Channels, LoopSettings};
use cell_controller::executor::server::ExecutorServer;
use cell_controller::executor::setup::{self, HOME};
use cell_controller::logging::LogTap;
use cell_ipc::services::{self, RequestClient, StateSubscriber, create_node};
use cell_ipc::{
    AckStatus, CommandAck, CommandKind, ExecutorCommand, ExecutorMode, JointState, RejectReason,
    SegmentAck, ServiceNames, TrajectorySegment, Waypoint,
};
use cell_robot::{GripperModel, RobotModel};
use nalgebra::Isometry3;

struct Counting;

thread_local! {
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);
static FREES: AtomicU64 = AtomicU64::new(0);

fn counting() -> bool {
    COUNTING.with(|c| c.get())
}

// SAFETY: forwards to the system allocator; the counters are atomics and the flag a
// const-initialised thread-local without destructor, so neither allocates.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if counting() {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        if counting() {
            FREES.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.dealloc(ptr, layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        if counting() {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if counting() {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn realtime_section(entering: bool) {
    COUNTING.with(|c| c.set(entering));
}

const TIMEOUT: Duration = Duration::from_secs(20);

/// J1 from `from` by `delta` over `duration` s, rest to rest (cosine), as segment `index`
/// of `count`; with `count` 2 the plan is split at the middle of the move.
fn half_of_a_move(plan: u64, index: u32, from: f64, delta: f64) -> TrajectorySegment {
    let (n, duration) = (41, 1.0);
    let mut s = TrajectorySegment {
        plan_id: plan,
        segment_index: index,
        segment_count: 2,
        waypoint_count: n as u32,
        ..TrajectorySegment::default()
    };
    for k in 0..n {
        // The whole move spans 2 s; this segment is its first or second half.
        let t = k as f64 / (n - 1) as f64 * duration;
        let u = (t + f64::from(index) * duration) / (2.0 * duration);
        let mut q = HOME;
        q[0] = from + delta * (1.0 - (std::f64::consts::PI * u).cos()) / 2.0;
        let mut v = [0.0; 6];
        v[0] = delta * std::f64::consts::PI * (std::f64::consts::PI * u).sin() / (4.0 * duration);
        s.waypoints[k] = Waypoint {
            time_from_start_s: t,
            positions_rad: q,
            velocities_rad_s: v,
            ..Waypoint::default()
        };
    }
    // The second half closes the jaws (on nothing: the part lies elsewhere) and opens
    // them again: the jaw commands reach the hand, or the gripper's thread.
    if index == 1 {
        s.waypoints[0].gripper = cell_ipc::GripperCommand::Close.code();
        s.waypoints[0].gripper_width_m = 0.03;
        s.waypoints[n / 2].gripper = cell_ipc::GripperCommand::Open.code();
        s.waypoints[n / 2].gripper_width_m = 0.085;
    }
    if index == 0 {
        // Each plan puts a part in the physics world: loaded and stepped on the physics
        // thread; the control thread only hands the placement over.
        s.flags = cell_ipc::SEGMENT_SETS_PART_POSE_FLAG;
        s.part_pose = cell_ipc::Pose {
            translation_m: [0.5, -0.3, 0.0],
            ..cell_ipc::Pose::IDENTITY
        };
        s.object = cell_ipc::FixedText::truncated("3t2s");
    }
    s
}

struct Client {
    trajectory: RequestClient<TrajectorySegment, SegmentAck>,
    commands: RequestClient<ExecutorCommand, CommandAck>,
    state: StateSubscriber,
}

impl Client {
    fn send(&self, segment: &TrajectorySegment) -> SegmentAck {
        let pending = self.trajectory.send(segment).unwrap();
        let start = Instant::now();
        loop {
            if let Some(ack) = pending.receive().unwrap() {
                return *ack.payload();
            }
            assert!(start.elapsed() < TIMEOUT, "no ack");
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    fn command(&self, kind: u32) -> CommandAck {
        self.send_command(ExecutorCommand {
            sequence: 9,
            kind,
            origin: 0,
            speed_fraction: 0.0,
        })
    }

    fn send_command(&self, command: ExecutorCommand) -> CommandAck {
        let pending = self.commands.send(&command).unwrap();
        let start = Instant::now();
        loop {
            if let Some(ack) = pending.receive().unwrap() {
                return *ack.payload();
            }
            assert!(start.elapsed() < TIMEOUT, "no command ack");
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    fn wait_for(&self, what: &str, done: impl Fn(&JointState) -> bool) -> JointState {
        let start = Instant::now();
        loop {
            if let Some(sample) = self.state.latest().unwrap() {
                let state = *sample.payload();
                if done(&state) {
                    return state;
                }
            }
            assert!(start.elapsed() < TIMEOUT, "timed out waiting for {what}");
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

/// Fails with the executor's reason (and the arm's state) unless `ack` accepts.
fn assert_accepted(ack: &SegmentAck, client: &Client) {
    if !matches!(ack.validate(), Ok((AckStatus::Accepted, _))) {
        let state = client.state.latest().ok().flatten().map(|s| *s.payload());
        panic!(
            "segment {} of plan {} refused: {:?}, {}\nthe arm's latest state: {state:?}",
            ack.segment_index,
            ack.plan_id,
            ack.validate(),
            ack.text.to_display()
        );
    }
}

fn mode(state: &JointState) -> ExecutorMode {
    ExecutorMode::try_from(state.mode).unwrap()
}

#[test]
fn the_control_thread_never_allocates_through_a_whole_cell_session() {
    let config = CellConfig::default();
    let robot = RobotModel::builtin().unwrap();
    let (executor, driver) =
        setup::simulated_arm(&config, robot, Isometry3::identity()).expect("simulated arm");
    session(&config, executor, Box::new(driver), "sim");
}

/// A simulated IRC5 on its own thread, streaming to `port` every 4 ms until `running`
/// turns false.
fn robot_controller(port: u16, running: Arc<AtomicBool>) -> std::thread::JoinHandle<()> {
    use cell_egm::robot::{Irc5, Irc5Settings};
    use prost::Message;
    std::thread::spawn(move || {
        let config = CellConfig::default();
        let robot = RobotModel::builtin().unwrap();
        let settings = Irc5Settings::irb140(
            &robot,
            config.robot.acceleration_limits_rad_s2.map(|a| 2.0 * a),
        );
        let mut irc5 = Irc5::new(settings, HOME);
        let socket = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
        socket.set_nonblocking(true).unwrap();
        let mut buf = [0u8; 2048];
        let mut next = Instant::now();
        while running.load(Ordering::Relaxed) {
            next += Duration::from_millis(4);
            if let Some(wait) = next.checked_duration_since(Instant::now()) {
                std::thread::sleep(wait);
            }
            while let Ok((n, _)) = socket.recv_from(&mut buf) {
                let reply = cell_egm::proto::EgmSensor::decode(&buf[..n]).unwrap();
                let deg = |j: Option<cell_egm::proto::EgmJoints>| -> [f64; 6] {
                    let j = j.unwrap().joints;
                    std::array::from_fn(|i| j[i].to_radians())
                };
                irc5.on_sensor(
                    deg(reply.planned.unwrap().joints),
                    deg(reply.speed_ref.unwrap().joints),
                );
            }
            irc5.step(0.004);
            let _ = socket.send_to(&irc5.message().encode_to_vec(), ("127.0.0.1", port));
        }
    })
}

#[test]
fn the_control_thread_never_allocates_with_the_egm_driver_either() {
    let port = 41_000 + (std::process::id() % 1000) as u16;
    let running = Arc::new(AtomicBool::new(true));
    let robot_thread = robot_controller(port, running.clone());
    let mut config = CellConfig::default();
    config.executor.driver = "egm".into();
    config.executor.egm.port = port;
    // A loaded test machine stalls threads now and then; this test is about allocation.
    config.executor.egm.timeout_ms = 200;
    let robot = RobotModel::builtin().unwrap();
    let (executor, driver) =
        setup::arm(&config, robot, Isometry3::identity(), 0, |_| true).unwrap();
    session(&config, executor, driver, "egm");
    running.store(false, Ordering::Relaxed);
    robot_thread.join().unwrap();
}

/// A 2F-85 behind Modbus TCP on a thread: `cell_gripper`'s simulated gripper answering
/// one connection at a time on `port` until `running` turns false.
/// Returns the action requests it was written.
fn gripper_server(port: u16, running: Arc<AtomicBool>) -> std::thread::JoinHandle<u64> {
    use cell_gripper::modbus::Transport;
    use cell_gripper::simulated::{SimulatedConfig, SimulatedGripper};
    use std::io::{Read, Write};
    let listener = std::net::TcpListener::bind(("127.0.0.1", port)).unwrap();
    listener.set_nonblocking(true).unwrap();
    std::thread::spawn(move || {
        let mut gripper = SimulatedGripper::new(SimulatedConfig {
            activation_s: 0.05,
            ..SimulatedConfig::default()
        });
        let mut stepped = Instant::now();
        let mut stream: Option<std::net::TcpStream> = None;
        let (mut buf, mut len) = ([0u8; 256], 0);
        let mut writes = 0;
        while running.load(Ordering::Relaxed) {
            gripper.step(stepped.elapsed().as_secs_f64());
            stepped = Instant::now();
            if let Ok((s, _)) = listener.accept() {
                s.set_read_timeout(Some(Duration::from_millis(2))).unwrap();
                stream = Some(s);
                len = 0;
            }
            let Some(s) = stream.as_mut() else {
                std::thread::sleep(Duration::from_millis(2));
                continue;
            };
            let read = s.read(&mut buf[len..]);
            match read {
                Ok(0) => {
                    stream = None;
                    continue;
                }
                Ok(n) => len += n,
                Err(_) => continue,
            }
            while let Ok(decoded) = Transport::Tcp.decode_request(&buf[..len]) {
                writes += u64::from(matches!(
                    decoded.message,
                    cell_gripper::modbus::Request::WriteMultiple { .. }
                ));
                let answer = gripper.answer(&decoded.message);
                let frame =
                    Transport::Tcp.encode_response(decoded.unit, decoded.transaction, &answer);
                let _ = s.write_all(frame.as_bytes());
                buf.copy_within(decoded.used..len, 0);
                len -= decoded.used;
            }
        }
        writes
    })
}

#[test]
fn the_control_thread_never_allocates_with_the_robotiq_gripper_either() {
    let port = 43_000 + (std::process::id() % 1000) as u16;
    let running = Arc::new(AtomicBool::new(true));
    let gripper_thread = gripper_server(port, running.clone());
    let mut config = CellConfig::default();
    config.gripper.driver = "robotiq".into();
    config.gripper.robotiq.address = format!("127.0.0.1:{port}");
    // A loaded test machine stalls threads now and then; this test is about allocation.
    config.gripper.robotiq.timeout_ms = 500;
    let robot = RobotModel::builtin().unwrap();
    let (executor, driver) =
        setup::arm(&config, robot, Isometry3::identity(), 0, |_| true).unwrap();
    assert!(driver.gripper_counters().is_some(), "a Robotiq link");
    session(&config, executor, driver, "robotiq");
    running.store(false, Ordering::Relaxed);
    let writes = gripper_thread.join().unwrap();
    // Reset and activation, the calibration's close and open, then each plan's close and
    // open (and the re-activation of the session's reset).
    assert!(writes > 4, "{writes} action requests reached the gripper");
}

/// What the session does through the executor's services: plan 1 in two segments with a
/// speed override, a hold and a resume, refused segments and commands, plan 2 stopped
/// half-way, a reset and plan 3.
fn drive_session(client: &Client) {
    // Plan 1 in two segments, with a hold and a resume in the middle.
    assert_accepted(&client.send(&half_of_a_move(1, 0, 0.0, 0.6)), client);
    // Refused by the IPC thread (a NaN) and by the control thread (plan 1 is open).
    let mut nan = half_of_a_move(5, 0, 0.0, 0.6);
    nan.waypoints[3].positions_rad[2] = f64::NAN;
    let ack = client.send(&nan);
    assert_eq!(
        ack.validate(),
        Ok((AckStatus::Rejected, RejectReason::NonFinite))
    );
    let ack = client.send(&half_of_a_move(6, 0, 0.0, 0.6));
    assert_eq!(
        ack.validate(),
        Ok((AckStatus::Rejected, RejectReason::OutOfSequence))
    );
    assert_eq!(client.command(77).accepted, 0, "an unknown command code");
    let too_fast = client.send_command(ExecutorCommand::speed(10, 1.5));
    assert_eq!(too_fast.accepted, 0, "a speed over 100 %");
    client.wait_for("plan 1 running", |s| s.active_plan_id == 1);
    // A speed override and back, while moving.
    assert_eq!(
        client
            .send_command(ExecutorCommand::speed(11, 0.4))
            .accepted,
        1
    );
    client.wait_for("40 %", |s| s.time_scale == 0.4);
    assert_eq!(
        client
            .send_command(ExecutorCommand::speed(12, 1.0))
            .accepted,
        1
    );
    assert_eq!(client.command(CommandKind::Hold.code()).accepted, 1);
    client.wait_for("the hold", |s| mode(s) == ExecutorMode::Holding);
    assert_accepted(&client.send(&half_of_a_move(1, 1, 0.0, 0.6)), client);
    assert_eq!(client.command(CommandKind::Resume.code()).accepted, 1);
    let done = client.wait_for("plan 1 done", |s| s.last_completed_plan_id == 1);
    assert!((done.commanded_positions_rad[0] - 0.6).abs() < 1e-9);

    // Plan 2 stopped half-way, then a reset and plan 3.
    assert_accepted(&client.send(&half_of_a_move(2, 0, 0.6, -0.6)), client);
    client.wait_for("plan 2 running", |s| s.active_plan_id == 2);
    assert_eq!(client.command(CommandKind::Stop.code()).accepted, 1);
    let stopped = client.wait_for("the stop", |s| s.last_aborted_plan_id == 2);
    assert_eq!(mode(&stopped), ExecutorMode::Holding);
    assert_eq!(client.command(CommandKind::Reset.code()).accepted, 1);
    let idle = client.wait_for("idle", |s| mode(s) == ExecutorMode::Idle);
    let from = idle.commanded_positions_rad[0];
    assert_accepted(&client.send(&half_of_a_move(3, 0, from, 0.2)), client);
    assert_accepted(&client.send(&half_of_a_move(3, 1, from, 0.2)), client);
    client.wait_for("plan 3 done", |s| s.last_completed_plan_id == 3);
}

/// Drives the real loop with `driver`, the real IPC server and real shared memory through
/// a whole session, and checks that the control thread never allocated.
fn session(
    config: &CellConfig,
    executor: cell_controller::executor::Executor,
    driver: Box<dyn cell_controller::driver::RobotDriver>,
    name: &str,
) {
    let root = format!("alloc-test-{name}-{}", std::process::id());
    let names = ServiceNames::new(&root);
    let robot = RobotModel::builtin().unwrap();
    let gripper = GripperModel::new(config.gripper.clone());
    let base = Isometry3::identity();
    let limits = setup::motion_limits(config, &robot, &gripper, &base);
    let channels = Channels::new(setup::channel_sizes());

    // The IPC thread, as the executor binary runs it.
    let serving = Arc::new(AtomicBool::new(true));
    let server_thread = {
        let (channels, names, serving, root) = (
            channels.clone(),
            names.clone(),
            serving.clone(),
            root.clone(),
        );
        std::thread::spawn(move || {
            let node = create_node(&format!("{root}-server")).unwrap();
            let mut server = ExecutorServer::new(&node, &names, "arm1", channels, limits).unwrap();
            while serving.load(Ordering::Relaxed) {
                server.step().unwrap();
                std::thread::sleep(Duration::from_micros(500));
            }
            server.counts()
        })
    };
    // A logger thread that reads the tap.
    let (tap, samples) = LogTap::new(256, 50.0);
    let logger = std::thread::spawn(move || {
        let mut n = 0u64;
        while samples.next().is_some() {
            n += 1;
        }
        n
    });
    let settings = LoopSettings {
        rate_hz: 250.0,
        realtime_priority: 0,
        cpu: -1,
        low_latency_idle: false,
        names: names.clone(),
        arm: "arm1".into(),
        realtime_section: Some(realtime_section),
    };
    let control =
        control_loop::spawn(executor, driver, settings, channels.clone(), Some(tap)).unwrap();

    let node = create_node(&format!("{root}-client")).unwrap();
    let client = Client {
        trajectory: services::trajectory_client(&node, &names, "arm1").unwrap(),
        commands: services::command_client(&node, &names, "arm1").unwrap(),
        state: services::state_subscriber(&node, &names, "arm1").unwrap(),
    };
    client.wait_for("the first state", |s| s.tick > 10);

    drive_session(&client);

    channels.stop.store(true, Ordering::Relaxed);
    let report = control_loop::join(control).unwrap();
    serving.store(false, Ordering::Relaxed);
    let counts = server_thread.join().unwrap();
    let logged = logger.join().unwrap();

    assert!(report.ticks > 500, "{} ticks", report.ticks);
    assert_eq!(report.lost_results, 0);
    assert!(
        logged > 20 && logged == report.log_samples,
        "{logged} samples logged"
    );
    assert_eq!(counts.segments_rejected, 2);
    assert_eq!(
        (
            ALLOCATIONS.load(Ordering::Relaxed),
            FREES.load(Ordering::Relaxed)
        ),
        (0, 0),
        "allocations and frees on the control thread after start-up"
    );
}
