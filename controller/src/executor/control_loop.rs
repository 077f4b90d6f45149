//! The fixed-rate control thread: absolute-deadline sleeping, real-time scheduling when
//! permitted, one driver cycle and one `JointState` per tick.
//!
//! It talks to the IPC thread only through bounded lock-free queues ([`Channels`]);
//! segments arrive in boxes from a pool allocated at start-up and go back to it, and the
//! state goes out through a queue to a publisher thread, so the loop neither allocates,
//! frees, locks nor makes a syscall other than its clock and its sleep.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use anyhow::Context;
use cell_ipc::services::{self, create_node};
use cell_ipc::{
    ExecutorMode, FixedText, JointState, LoopTiming, Pose, ServiceNames, TrajectorySegment,
};
use crossbeam::queue::ArrayQueue;

pub use super::realtime::LatenessHistogram;
use super::realtime::make_realtime;
use super::tick_clock::TickClock;
use super::{CommandRefusal, Executor, Order};
use crate::clock::{elapsed_s, now};
use crate::driver::{DriverCounters, GripperHealth, RobotDriver};
use crate::logging::LogTap;
use crate::trajectory::Rejection;

/// From the control thread back to the IPC thread: the answer to each input, as values
/// (the IPC thread makes the texts).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ControlResult {
    Segment {
        id: u64,
        result: Result<(), Rejection>,
    },
    Command {
        id: u64,
        result: Result<ExecutorMode, CommandRefusal>,
    },
}

/// How the control thread runs.
#[derive(Debug, Clone)]
pub struct LoopSettings {
    pub rate_hz: f64,
    pub realtime_priority: u32,
    pub cpu: i32,
    /// Hold `/dev/cpu_dma_latency` at 0 while running (with a real-time priority).
    pub low_latency_idle: bool,
    pub names: ServiceNames,
    pub arm: String,
    /// Called on the control thread with `true` once it is set up, just before the first
    /// tick, and with `false` after the last (tests count allocations in between).
    pub realtime_section: Option<fn(bool)>,
}

/// Timing statistics of a finished loop.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LoopReport {
    pub ticks: u64,
    pub overruns: u64,
    pub max_jitter_s: f64,
    /// Longest time from a wake-up to the end of its tick's work (s): an overrun with a
    /// short tick was a late wake-up.
    pub max_work_s: f64,
    pub realtime: bool,
    /// Samples handed to the logger, and dropped because it had fallen behind.
    pub log_samples: u64,
    pub log_dropped: u64,
    /// Ticks slept through when the thread was frozen (woken more than two periods late);
    /// counted in `overruns` too.
    pub skipped_ticks: u64,
    /// Results that found the result queue full (never, by construction; counted to prove it).
    pub lost_results: u64,
    /// State samples that could not be published.
    pub publish_failures: u64,
    /// Wake-up lateness (time past each deadline), for percentiles.
    pub lateness: LatenessHistogram,
    /// What the driver counted of the robot's messages.
    pub driver: DriverCounters,
    /// What a Robotiq gripper's link counted, when the arm has one.
    pub gripper: Option<cell_gripper::client::Counters>,
}

/// How many inputs may be in flight between the threads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChannelSizes {
    /// Segments handed over and not yet answered.
    pub segments: usize,
    /// Commands handed over and not yet answered.
    pub commands: usize,
    /// The executor's own queue ([`ExecutorSettings::queue_capacity`](super::ExecutorSettings)).
    pub executor_queue: usize,
}

/// The queues between the IPC thread and the control thread, all lock-free and bounded so
/// that nothing is ever lost: segment boxes come from a pool of fixed size whose free list
/// holds them all (returning one cannot fail), and the IPC thread hands over no more
/// inputs than the result queue has room for answers.
pub struct Channels {
    pub sizes: ChannelSizes,
    pub segments: ArrayQueue<(u64, Box<TrajectorySegment>)>,
    /// Commands travel apart from segments, so a flood of segments never delays a stop.
    pub commands: ArrayQueue<(u64, Order)>,
    pub results: ArrayQueue<ControlResult>,
    /// Segment boxes not in use, allocated once.
    pub free: ArrayQueue<Box<TrajectorySegment>>,
    /// Each tick's state, for the publisher thread (the newest replaces the oldest).
    pub states: ArrayQueue<JointState>,
    /// The publisher thread, woken by each tick's state (an unpark: an atomic swap and,
    /// when it sleeps, one futex wake; no allocation, no lock).
    pub publisher: std::sync::OnceLock<std::thread::Thread>,
    /// A stop the IPC thread could not queue: the control thread stops at its next tick.
    pub urgent_stop: AtomicBool,
    /// Ends the control thread.
    pub stop: AtomicBool,
}

impl Channels {
    pub fn new(sizes: ChannelSizes) -> Arc<Self> {
        // Boxes can be waiting to be taken, queued in the executor, active, or spent and
        // on their way back.
        let pool = sizes.segments + 2 * (sizes.executor_queue + 1);
        let free = ArrayQueue::new(pool);
        for _ in 0..pool {
            let _ = free.push(Box::new(TrajectorySegment::default()));
        }
        Arc::new(Self {
            sizes,
            segments: ArrayQueue::new(sizes.segments.max(1)),
            commands: ArrayQueue::new(sizes.commands.max(1)),
            results: ArrayQueue::new((sizes.segments + sizes.commands).max(1)),
            free,
            states: ArrayQueue::new(4),
            urgent_stop: AtomicBool::new(false),
            stop: AtomicBool::new(false),
            publisher: std::sync::OnceLock::new(),
        })
    }

    /// Returns a box to the pool (the free list has room for every box).
    pub fn recycle(&self, segment: Box<TrajectorySegment>) {
        let _ = self.free.push(segment);
    }
}

/// The running loop: the control thread and the thread that publishes its state.
pub struct RunningLoop {
    control: JoinHandle<LoopReport>,
    publisher: JoinHandle<u64>,
}

/// Starts the state publisher and the control thread. The publisher is ready (its node
/// and port exist) before the first tick.
pub fn spawn(
    executor: Executor,
    driver: Box<dyn RobotDriver>,
    settings: LoopSettings,
    channels: Arc<Channels>,
    log: Option<LogTap>,
) -> anyhow::Result<RunningLoop> {
    let publisher = spawn_state_publisher(&settings, channels.clone())?;
    let control = std::thread::Builder::new()
        .name(format!("control-{}", settings.arm))
        .spawn(move || run_control(executor, driver, &settings, &channels, log))?;
    Ok(RunningLoop { control, publisher })
}

/// Publishes the control thread's newest `JointState` on `<root>/<arm>/state` as soon as
/// each tick hands it over (the tick wakes this thread). iceoryx2 allocates a little shared state for every loaned sample
/// (and more when subscribers come and go), so publishing lives here rather than on the
/// control thread, which only hands states over through a lock-free queue.
fn spawn_state_publisher(
    settings: &LoopSettings,
    channels: Arc<Channels>,
) -> anyhow::Result<JoinHandle<u64>> {
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    let (names, arm, rate_hz) = (
        settings.names.clone(),
        settings.arm.clone(),
        settings.rate_hz,
    );
    let handle = std::thread::Builder::new()
        .name(format!("state-{arm}"))
        .spawn(move || {
            let port = create_node(&names.node(&format!("executor-{arm}-state")))
                .map_err(anyhow::Error::from)
                .and_then(|node| {
                    let state = services::state_publisher(&node, &names, &arm)
                        .context("state publisher")?;
                    Ok((node, state))
                });
            let (_node, state) = match port {
                Ok(p) => {
                    let _ = ready_tx.send(Ok(()));
                    p
                }
                Err(e) => {
                    let _ = ready_tx.send(Err(e));
                    return 0;
                }
            };
            let _ = channels.publisher.set(std::thread::current());
            // Woken by each tick; a loop that stopped ticking still sees `stop` within two
            // periods.
            let longest_wait = Duration::from_secs_f64(2.0 / rate_hz);
            let mut failures = 0u64;
            while !channels.stop.load(Ordering::Relaxed) {
                std::thread::park_timeout(longest_wait);
                let mut newest = None;
                while let Some(s) = channels.states.pop() {
                    newest = Some(s);
                }
                if let Some(mut message) = newest {
                    message.timing.publish_failures = failures;
                    if !state.try_publish(&message) {
                        failures += 1;
                    }
                }
            }
            failures
        })?;
    ready_rx
        .recv()
        .map_err(|_| anyhow::anyhow!("the state publisher thread ended during start-up"))??;
    Ok(handle)
}

fn run_control(
    mut executor: Executor,
    mut driver: Box<dyn RobotDriver>,
    settings: &LoopSettings,
    channels: &Channels,
    mut log: Option<LogTap>,
) -> LoopReport {
    let realtime = make_realtime(
        settings.realtime_priority,
        settings.cpu,
        settings.low_latency_idle,
    );
    let period = 1.0 / settings.rate_hz;
    let mut report = LoopReport {
        realtime: realtime.scheduled,
        ..Default::default()
    };
    let mut timing = LoopTiming {
        nominal_period_s: period,
        ..Default::default()
    };
    let mut clock_s = 0.0;
    let mut lost = 0;
    if let Some(hook) = settings.realtime_section {
        hook(true);
    }
    let mut ticks = TickClock::new(period, driver.robot_paced());
    while !channels.stop.load(Ordering::Relaxed) {
        let tick = ticks.wait(driver.as_mut());
        report.lateness.record(tick.late_s);
        timing.overruns += tick.missed;
        report.skipped_ticks += tick.missed;
        if report.ticks > 0 {
            timing.last_period_s = tick.measured_period_s;
            let jitter = (tick.measured_period_s - period).abs();
            timing.max_jitter_s = timing.max_jitter_s.max(jitter);
        }
        let (wake, dt) = (tick.wake, tick.dt_s);

        serve_inputs(&mut executor, driver.as_mut(), channels, &mut lost);
        let measured = driver.state();
        let command = executor.tick(dt, &measured);
        if let Some(part) = executor.take_part_to_place() {
            driver.place_part(&part);
        }
        let measured = driver.cycle(&command, dt);
        while let Some(spent) = executor.take_spent() {
            channels.recycle(spent);
        }
        clock_s += dt;
        report.ticks += 1;
        let counted = driver.counters();
        timing.driver_malformed = counted.malformed;
        timing.driver_foreign = counted.foreign;
        timing.driver_missed = counted.missed;
        timing.driver_timeouts = counted.timeouts;
        let mut message = joint_state(
            &executor,
            &measured,
            &command,
            clock_s,
            report.ticks,
            &timing,
        );
        if let Some(tap) = log.as_mut() {
            tap.offer(&message, &mut timing);
            message.timing = timing;
        }
        // The newest state replaces the oldest when the publisher lags: lock-free either way.
        channels.states.force_push(message);
        if let Some(publisher) = channels.publisher.get() {
            publisher.unpark();
        }
        let end = now();
        report.max_work_s = report.max_work_s.max(elapsed_s(wake, end));
        if ticks.overran(end) {
            timing.overruns += 1;
        }
    }
    if let Some(hook) = settings.realtime_section {
        hook(false);
    }
    report.lost_results = lost;
    report.driver = driver.counters();
    report.gripper = driver.gripper_counters();
    report.overruns = timing.overruns;
    report.log_samples = timing.log_samples;
    report.log_dropped = timing.log_dropped;
    report.max_jitter_s = timing.max_jitter_s;
    report
}

/// Takes this tick's inputs: an urgent stop first, then every queued command, then a few
/// segments (each only checked for continuity here; the IPC thread checked the rest).
fn serve_inputs(
    executor: &mut Executor,
    driver: &mut dyn RobotDriver,
    channels: &Channels,
    lost: &mut u64,
) {
    if channels.urgent_stop.swap(false, Ordering::AcqRel) {
        // Whoever sent it, the arm stops now; the command itself follows from the queue
        // and says whose stop it is.
        let _ = executor.apply(Order::CellStop, &driver.state());
    }
    while let Some((id, order)) = channels.commands.pop() {
        let result = executor.apply(order, &driver.state());
        if order.is_reset() && result.is_ok() {
            driver.reset();
        }
        if channels
            .results
            .push(ControlResult::Command { id, result })
            .is_err()
        {
            *lost += 1;
        }
    }
    // A few segments per tick keeps the tick's work bounded.
    for _ in 0..4 {
        let Some((id, segment)) = channels.segments.pop() else {
            break;
        };
        let result = match executor.submit(segment) {
            Ok(()) => Ok(()),
            Err((why, segment)) => {
                channels.recycle(segment);
                Err(why)
            }
        };
        if channels
            .results
            .push(ControlResult::Segment { id, result })
            .is_err()
        {
            *lost += 1;
        }
    }
}

fn joint_state(
    executor: &Executor,
    measured: &crate::driver::DriverState,
    command: &crate::driver::DriverCommand,
    clock_s: f64,
    tick: u64,
    timing: &LoopTiming,
) -> JointState {
    let status = executor.status();
    JointState {
        tick,
        time_s: clock_s,
        positions_rad: measured.positions_rad,
        velocities_rad_s: measured.velocities_rad_s,
        commanded_positions_rad: command.positions_rad,
        commanded_velocities_rad_s: command.velocities_rad_s,
        gripper_width_m: measured.gripper_width_m,
        part_pose: measured
            .part_pose
            .map_or(Pose::IDENTITY, |p| Pose::from_isometry(&p)),
        part_attached: u32::from(measured.part_attached),
        part_status: executor.part_status(measured).code(),
        part_object: executor
            .scene_part()
            .and_then(|p| FixedText::new(p.name.as_str()).ok())
            .unwrap_or_default(),
        part_scale: executor.scene_part().map_or(0.0, |p| p.scale),
        jaw_contact_width_m: measured.jaw_contact_width_m,
        gripper_fault: match measured.gripper {
            GripperHealth::Fault(code) => u32::from(code),
            GripperHealth::ActivationFailed => cell_ipc::GRIPPER_ACTIVATION_FAILED,
            GripperHealth::Deactivated => cell_ipc::GRIPPER_NOT_ACTIVATED,
            _ => 0,
        },
        mode: status.mode.code(),
        active_plan_id: status.plan_id,
        active_segment: status.segment,
        active_waypoint: status.waypoint,
        queued_segments: status.queued,
        last_completed_plan_id: status.last_done_plan,
        last_abort: status.last_abort.code(),
        executor_pid: std::process::id(),
        last_aborted_plan_id: status.last_aborted_plan,
        speed_fraction: status.speed_fraction,
        time_scale: status.time_scale,
        operator_hold: u32::from(status.operator_hold),
        abort_joint: status.abort_joint,
        abort_error: status.abort_error,
        stop_distance_rad: status.stop_distance_rad,
        timing: *timing,
    }
}

/// Waits for the control and publisher threads to end after `stop` was set.
pub fn join(running: RunningLoop) -> anyhow::Result<LoopReport> {
    let deadline = std::time::Instant::now() + Duration::from_secs(5);
    while !running.control.is_finished() && std::time::Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut report = running
        .control
        .join()
        .map_err(|_| anyhow::anyhow!("the control thread panicked"))?;
    report.publish_failures = running
        .publisher
        .join()
        .map_err(|_| anyhow::anyhow!("the state publisher thread panicked"))?;
    Ok(report)
}

#[cfg(test)]
mod tests;
