//! `egm-sim`: a simulated IRC5 robot controller running EGM joint streaming over UDP.
//!
//! Every 4 ms by its own clock it sends `EgmRobot` to the sensor (the executor), and it
//! follows the `EgmSensor` corrections it receives with [`cell_egm::robot::Irc5`]. It can
//! drop, delay and jitter datagrams (both ways) to test a sensor with, and logs what a
//! controller would: lost corrections, communication timeouts, restarts.

use std::collections::VecDeque;
use std::net::{IpAddr, SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use cell_config::Cell;
use cell_egm::proto::EgmSensor;
use cell_egm::robot::{Irc5, Irc5Event, Irc5Settings};
use cell_egm::{CYCLE_S, JOINTS, to_radians};
use clap::Parser;
use prost::Message;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

#[derive(Parser)]
#[command(
    name = "egm-sim",
    version,
    about = "A simulated IRC5 streaming EGM joint feedback to a sensor over UDP"
)]
struct Args {
    /// Cell file (arm, port, robot address, limits); the embedded default when omitted.
    #[arg(long)]
    config: Option<PathBuf>,
    /// The arm this controller plays; the cell's first when omitted.
    #[arg(long)]
    arm: Option<String>,
    /// Where the sensor listens (default: 127.0.0.1 and the arm's [executor.egm] port).
    #[arg(long)]
    sensor: Option<SocketAddr>,
    /// Address to send from (default: [executor.egm] robot_address).
    #[arg(long)]
    bind: Option<IpAddr>,
    /// Fraction of datagrams lost each way, 0 … 0.5.
    #[arg(long, default_value_t = 0.0)]
    loss: f64,
    /// Extra delay of every datagram sent (ms).
    #[arg(long, default_value_t = 0.0)]
    delay_ms: f64,
    /// Random extra delay, uniform in 0 … JITTER (ms).
    #[arg(long, default_value_t = 0.0)]
    jitter_ms: f64,
    /// The joint servo's lag (ms), 0 … 100.
    #[arg(long, default_value_t = 15.0)]
    lag_ms: f64,
    /// RAPID's \CommTimeout (s): EGM stops after this long without a correction.
    #[arg(long, default_value_t = 1.0)]
    comm_timeout_s: f64,
    /// Where the arm stands at start (rad, "q1,…,q6"); the cell's home pose by default.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    initial_joints: Option<Vec<f64>>,
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

/// The simulated servo's acceleration over the planning limits.
const SERVO_ACCELERATION_HEADROOM: f64 = 2.0;

static STOP: AtomicBool = AtomicBool::new(false);

extern "C" fn request_stop(_: libc::c_int) {
    STOP.store(true, Ordering::Relaxed);
}

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("egm-sim: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// What egm-sim counts, as a controller's event log would.
#[derive(Default)]
struct Counts {
    sent: u64,
    dropped_out: u64,
    received: u64,
    dropped_in: u64,
    unreadable: u64,
    foreign: u64,
    /// The longest time between two of the controller's cycles (s): over its 4 ms, the
    /// host held this process (a late wake-up, a stalled vCPU), and the sensor heard
    /// nothing for that long. Tests read it to tell a host stall from a cell fault.
    longest_cycle_s: f64,
}

fn run(args: Args) -> anyhow::Result<()> {
    check(&args)?;
    let cell = Cell::load(args.config.as_deref())?;
    let config = &cell.config;
    let index = cell
        .arm_index(args.arm.as_deref())
        .map_err(anyhow::Error::msg)?;
    let egm = &config.executor.egm;
    let sensor = args
        .sensor
        .unwrap_or_else(|| SocketAddr::from(([127, 0, 0, 1], egm.port_of(index))));
    let bind: IpAddr = match args.bind {
        Some(ip) => ip,
        None => egm
            .robot_address
            .parse()
            .context("executor.egm.robot_address")?,
    };
    let robot = cell_robot::RobotModel::for_cell(&cell).context("loading the robot model")?;
    // The cell file's acceleration limits are what the planner plans with (ABB publishes
    // none for the IRB140); the servo has the headroom a real drive has over a plan.
    let servo_acceleration = config
        .robot
        .acceleration_limits_rad_s2
        .map(|a| a * SERVO_ACCELERATION_HEADROOM);
    let mut settings = Irc5Settings::irb140(&robot, servo_acceleration);
    settings.lag_s = args.lag_ms * 1e-3;
    settings.comm_timeout_s = args.comm_timeout_s;
    let q0 = initial_joints(&args)?;
    let socket =
        UdpSocket::bind((bind, 0)).with_context(|| format!("binding a UDP socket on {bind}"))?;
    socket.set_nonblocking(true)?;
    install_signals();
    eprintln!(
        "egm-sim: streaming EgmRobot every {:.0} ms to {sensor} from {} (loss {:.0} %, delay {} ms + jitter {} ms, servo lag {} ms)",
        CYCLE_S * 1e3,
        socket.local_addr()?,
        args.loss * 100.0,
        args.delay_ms,
        args.jitter_ms,
        args.lag_ms
    );
    // A robot controller keeps its cycle whatever else runs: the same real-time priority
    // as the executor's control thread, when permitted.
    realtime(config.executor.realtime_priority);
    let counts = run_cycles(Irc5::new(settings, q0), &socket, sensor, &args);
    eprintln!("egm-sim: stopped: {}", counts.line());
    Ok(())
}

/// The arguments' ranges.
fn check(args: &Args) -> anyhow::Result<()> {
    if !(0.0..=0.5).contains(&args.loss) {
        bail!("--loss {} is out of range: give 0 … 0.5", args.loss);
    }
    if !(0.0..=100.0).contains(&args.lag_ms) {
        bail!("--lag-ms {} is out of range: give 0 … 100", args.lag_ms);
    }
    if !(args.delay_ms >= 0.0 && args.jitter_ms >= 0.0 && args.delay_ms + args.jitter_ms <= 1000.0)
    {
        bail!("--delay-ms and --jitter-ms must be ≥ 0 and add up to at most 1000");
    }
    if !(args.comm_timeout_s > 0.0 && args.comm_timeout_s <= 600.0) {
        bail!(
            "--comm-timeout-s {} is out of range: give 0 < s ≤ 600",
            args.comm_timeout_s
        );
    }
    Ok(())
}

/// Where the arm starts: `--initial-joints`, or home.
fn initial_joints(args: &Args) -> anyhow::Result<[f64; JOINTS]> {
    Ok(match &args.initial_joints {
        Some(q) if q.len() == JOINTS && q.iter().all(|v| v.is_finite()) => {
            std::array::from_fn(|i| q[i])
        }
        Some(q) => bail!(
            "--initial-joints takes 6 finite joint values in radians (\"q1,…,q6\"), not {q:?}"
        ),
        None => cell_robot::HOME,
    })
}

/// SIGTERM and SIGINT end the cycle loop.
fn install_signals() {
    // SAFETY: installing a handler that only stores to an atomic.
    unsafe {
        libc::signal(
            libc::SIGTERM,
            request_stop as *const () as libc::sighandler_t,
        );
        libc::signal(
            libc::SIGINT,
            request_stop as *const () as libc::sighandler_t,
        );
    }
}

/// The controller's cycle until a stop signal: every 4 ms a step of the arm and an
/// EgmRobot message out (lost, delayed and jittered as asked), corrections taken in
/// between. Returns what it counted.
fn run_cycles(mut irc5: Irc5, socket: &UdpSocket, sensor: SocketAddr, args: &Args) -> Counts {
    let mut rng = StdRng::seed_from_u64(args.seed);
    let mut counts = Counts::default();
    let mut outbox: VecDeque<(Instant, Vec<u8>)> = VecDeque::new();
    let cycle = Duration::from_secs_f64(CYCLE_S);
    let mut next_cycle = Instant::now();
    let mut last_cycle: Option<Instant> = None;
    let mut next_report = Instant::now() + Duration::from_secs(10);
    let mut buf = [0u8; 2048];
    while !STOP.load(Ordering::Relaxed) {
        let wake = outbox
            .front()
            .map_or(next_cycle, |(at, _)| (*at).min(next_cycle));
        if let Some(wait) = wake.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        receive(
            socket,
            sensor,
            &mut buf,
            &mut irc5,
            &mut rng,
            args.loss,
            &mut counts,
        );
        let now = Instant::now();
        if now >= next_cycle {
            if let Some(last) = last_cycle.replace(now) {
                counts.longest_cycle_s = counts.longest_cycle_s.max((now - last).as_secs_f64());
            }
            match irc5.step(CYCLE_S) {
                Some(Irc5Event::CommTimeout) => eprintln!(
                    "egm-sim: ERR_UDPUC_COMM: no correction for {} s; EGM stopped, holding",
                    args.comm_timeout_s
                ),
                Some(Irc5Event::EgmRestarted) | None => {}
            }
            let bytes = irc5.message().encode_to_vec();
            if rng.random_bool(args.loss) {
                counts.dropped_out += 1;
            } else {
                let extra = args.delay_ms + rng.random_range(0.0..=args.jitter_ms);
                outbox.push_back((now + Duration::from_secs_f64(extra * 1e-3), bytes));
            }
            next_cycle += cycle;
            if now > next_cycle + 2 * cycle {
                // Frozen or starved: the controller's clock does not run the lost cycles.
                next_cycle = now + cycle;
            }
        }
        while let Some((at, _)) = outbox.front() {
            if *at > now {
                break;
            }
            let (_, bytes) = outbox.pop_front().expect("front exists");
            // A sensor that is not there yet (connection refused) is like a lost datagram.
            if socket.send_to(&bytes, sensor).is_ok() {
                counts.sent += 1;
            }
        }
        if now >= next_report {
            next_report += Duration::from_secs(10);
            eprintln!("egm-sim: {}", counts.line());
        }
    }
    counts
}

impl Counts {
    fn line(&self) -> String {
        format!(
            "{} sent ({} dropped), {} corrections received ({} dropped, {} unreadable, {} from elsewhere), longest cycle {:.1} ms",
            self.sent,
            self.dropped_out,
            self.received,
            self.dropped_in,
            self.unreadable,
            self.foreign,
            self.longest_cycle_s * 1e3
        )
    }
}

/// Takes every correction waiting on the socket.
fn receive(
    socket: &UdpSocket,
    sensor: SocketAddr,
    buf: &mut [u8],
    irc5: &mut Irc5,
    rng: &mut StdRng,
    loss: f64,
    counts: &mut Counts,
) {
    while let Ok((n, from)) = socket.recv_from(buf) {
        if from.ip() != sensor.ip() {
            counts.foreign += 1;
            continue;
        }
        if rng.random_bool(loss) {
            counts.dropped_in += 1;
            continue;
        }
        let Some((positions, velocities)) = corrections(&buf[..n]) else {
            counts.unreadable += 1;
            continue;
        };
        counts.received += 1;
        if irc5.on_sensor(positions, velocities) == Some(Irc5Event::EgmRestarted) {
            eprintln!("egm-sim: corrections again: EGMRunJoint restarted");
        }
    }
}

/// Joint targets (rad) and speed references (rad/s) of an `EgmSensor` datagram.
fn corrections(bytes: &[u8]) -> Option<([f64; JOINTS], [f64; JOINTS])> {
    let message = EgmSensor::decode(bytes).ok()?;
    let joints = message.planned?.joints?.joints;
    if joints.len() != JOINTS {
        return None;
    }
    let speeds = message
        .speed_ref
        .and_then(|s| s.joints)
        .map(|j| j.joints)
        .filter(|j| j.len() == JOINTS)
        .unwrap_or_else(|| vec![0.0; JOINTS]);
    let deg = |v: &[f64]| -> [f64; JOINTS] { std::array::from_fn(|i| v[i]) };
    Some((to_radians(&deg(&joints)), to_radians(&deg(&speeds))))
}

/// SCHED_FIFO at `priority` (0: don't) and locked memory, or a warning why not.
fn realtime(priority: u32) {
    if priority == 0 {
        return;
    }
    let param = libc::sched_param {
        sched_priority: priority as i32,
    };
    // SAFETY: plain syscalls on this process with valid arguments.
    unsafe {
        if libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) != 0 {
            eprintln!(
                "egm-sim: warning: SCHED_FIFO priority {priority} not permitted ({}); the controller's cycle will jitter",
                std::io::Error::last_os_error()
            );
        }
        libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE);
    }
}
