//! The fixed-rate control thread: absolute-deadline sleeping, real-time scheduling when
//! permitted, one driver cycle and one `JointState` per tick.
//!
//! It talks to the IPC thread only through two bounded lock-free queues; segments arrive
//! boxed (allocated by the IPC thread) and go back the same way to be freed there.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use anyhow::Context;
use cell_ipc::services::{self, create_node};
use cell_ipc::{
    CommandKind, ExecutorMode, JointState, LoopTiming, Pose, ServiceNames, TrajectorySegment,
};
use crossbeam::queue::ArrayQueue;

use super::Executor;
use crate::driver::RobotDriver;
use crate::logging::LogTap;
use crate::trajectory::Rejection;

/// From the IPC thread to the control thread.
pub enum ToControl {
    Segment {
        id: u64,
        segment: Box<TrajectorySegment>,
    },
    Command {
        id: u64,
        kind: CommandKind,
    },
}

/// From the control thread back.
pub enum FromControl {
    Segment {
        id: u64,
        result: Result<(), Rejection>,
    },
    Command {
        id: u64,
        result: Result<ExecutorMode, String>,
    },
    /// A segment to free.
    Spent(Box<TrajectorySegment>),
}

/// How the control thread runs.
#[derive(Debug, Clone)]
pub struct LoopSettings {
    pub rate_hz: f64,
    pub realtime_priority: u32,
    pub cpu: i32,
    pub names: ServiceNames,
    pub arm: String,
}

/// Timing statistics of a finished loop.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LoopReport {
    pub ticks: u64,
    pub overruns: u64,
    pub max_jitter_s: f64,
    pub realtime: bool,
    /// Samples handed to the logger, and dropped because it had fallen behind.
    pub log_samples: u64,
    pub log_dropped: u64,
    /// Wake-up lateness (time past each deadline), for percentiles.
    pub lateness: LatenessHistogram,
}

/// Wake-up lateness in 1 µs bins up to 50 ms (the last bin collects the rest). Allocated
/// once, before the loop starts.
#[derive(Debug, Clone, PartialEq)]
pub struct LatenessHistogram {
    bins: Vec<u32>,
}

impl Default for LatenessHistogram {
    fn default() -> Self {
        Self {
            bins: vec![0; 50_000],
        }
    }
}

impl LatenessHistogram {
    fn record(&mut self, lateness_s: f64) {
        let bin = ((lateness_s.max(0.0) * 1e6) as usize).min(self.bins.len() - 1);
        self.bins[bin] = self.bins[bin].saturating_add(1);
    }

    /// The `p`-quantile (0 … 1) in seconds, `None` without samples.
    pub fn quantile(&self, p: f64) -> Option<f64> {
        let total: u64 = self.bins.iter().map(|&c| c as u64).sum();
        if total == 0 {
            return None;
        }
        let target = ((total as f64) * p).ceil().max(1.0) as u64;
        let mut seen = 0;
        for (bin, &count) in self.bins.iter().enumerate() {
            seen += count as u64;
            if seen >= target {
                return Some(bin as f64 * 1e-6);
            }
        }
        None
    }

    /// The largest recorded lateness (s).
    pub fn max(&self) -> Option<f64> {
        self.bins
            .iter()
            .rposition(|&c| c > 0)
            .map(|bin| bin as f64 * 1e-6)
    }
}

/// The queues between the threads.
pub struct Channels {
    pub to_control: ArrayQueue<ToControl>,
    pub from_control: ArrayQueue<FromControl>,
    pub stop: AtomicBool,
}

impl Channels {
    pub fn new(capacity: usize) -> Arc<Self> {
        Arc::new(Self {
            to_control: ArrayQueue::new(capacity),
            from_control: ArrayQueue::new(4 * capacity),
            stop: AtomicBool::new(false),
        })
    }
}

/// Starts the control thread.
pub fn spawn(
    mut executor: Executor,
    mut driver: Box<dyn RobotDriver>,
    settings: LoopSettings,
    channels: Arc<Channels>,
    mut log: Option<LogTap>,
) -> std::io::Result<JoinHandle<anyhow::Result<LoopReport>>> {
    std::thread::Builder::new()
        .name(format!("control-{}", settings.arm))
        .spawn(move || {
            let realtime = make_realtime(&settings);
            let node = create_node(&format!("executor-{}-control", settings.arm))?;
            let state = services::state_publisher(&node, &settings.names, &settings.arm)
                .context("state publisher")?;
            let period = 1.0 / settings.rate_hz;
            let period_ns = (period * 1e9).round() as i64;
            let mut report = LoopReport {
                realtime,
                ..Default::default()
            };
            let mut timing = LoopTiming {
                nominal_period_s: period,
                ..Default::default()
            };
            let mut deadline = now();
            let mut last_wake = deadline;
            let mut clock_s = 0.0;
            while !channels.stop.load(Ordering::Relaxed) {
                deadline = add_ns(deadline, period_ns);
                sleep_until(deadline);
                let wake = now();
                let measured_period = elapsed_s(last_wake, wake);
                last_wake = wake;
                report.lateness.record(elapsed_s(deadline, wake));
                if report.ticks > 0 {
                    timing.last_period_s = measured_period;
                    timing.max_jitter_s = timing.max_jitter_s.max((measured_period - period).abs());
                }

                serve_inputs(&mut executor, driver.as_ref(), &channels);
                let measured = driver.state();
                let command = executor.tick(period, &measured);
                if let Some(part) = executor.take_part_to_place() {
                    driver.place_part(part);
                }
                let measured = driver.cycle(&command, period);
                while let Some(spent) = executor.take_spent() {
                    // Freed on the IPC thread; if its queue is full, freed here (rare).
                    let _ = channels.from_control.push(FromControl::Spent(spent));
                }
                clock_s += period;
                report.ticks += 1;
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
                // A failed publish (no memory left) is counted as an overrun, never blocks.
                if state.publish(&message, false).is_err() {
                    timing.overruns += 1;
                }
                if elapsed_s(deadline, now()) > period {
                    timing.overruns += 1;
                }
            }
            report.overruns = timing.overruns;
            report.log_samples = timing.log_samples;
            report.log_dropped = timing.log_dropped;
            report.max_jitter_s = timing.max_jitter_s;
            Ok(report)
        })
}

fn serve_inputs(executor: &mut Executor, driver: &dyn RobotDriver, channels: &Channels) {
    // A few per tick keeps the tick's work bounded.
    for _ in 0..4 {
        let Some(input) = channels.to_control.pop() else {
            return;
        };
        let output = match input {
            ToControl::Segment { id, segment } => match executor.submit(segment) {
                Ok(()) => FromControl::Segment { id, result: Ok(()) },
                Err((why, segment)) => {
                    let _ = channels.from_control.push(FromControl::Spent(segment));
                    FromControl::Segment {
                        id,
                        result: Err(why),
                    }
                }
            },
            ToControl::Command { id, kind } => FromControl::Command {
                id,
                result: executor.apply(kind, &driver.state()),
            },
        };
        let _ = channels.from_control.push(output);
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
        mode: status.mode.code(),
        active_plan_id: status.plan_id,
        active_segment: status.segment,
        active_waypoint: status.waypoint,
        queued_segments: status.queued,
        last_completed_plan_id: status.last_done_plan,
        last_abort: status.last_abort.code(),
        timing: *timing,
    }
}

/// SCHED_FIFO, locked memory and CPU pinning when permitted; warns when not.
fn make_realtime(settings: &LoopSettings) -> bool {
    let mut ok = true;
    if settings.realtime_priority > 0 {
        let param = libc::sched_param {
            sched_priority: settings.realtime_priority as i32,
        };
        // SAFETY: plain syscalls on the calling thread with valid arguments.
        let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
        if rc != 0 {
            ok = false;
            eprintln!(
                "executor: warning: SCHED_FIFO priority {} not permitted ({}); the control loop runs with normal priority and more jitter",
                settings.realtime_priority,
                std::io::Error::last_os_error()
            );
        }
        // SAFETY: as above.
        if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } != 0 {
            eprintln!(
                "executor: warning: cannot lock memory ({}); page faults may add latency",
                std::io::Error::last_os_error()
            );
        }
    }
    if settings.cpu >= 0 {
        // SAFETY: a zeroed cpu_set_t is valid; CPU_SET writes within it.
        unsafe {
            let mut set: libc::cpu_set_t = std::mem::zeroed();
            libc::CPU_SET(settings.cpu as usize, &mut set);
            if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
                eprintln!(
                    "executor: warning: cannot pin the control thread to CPU {}",
                    settings.cpu
                );
            }
        }
    }
    ok
}

fn now() -> libc::timespec {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: valid pointer to a timespec.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts
}

fn add_ns(ts: libc::timespec, ns: i64) -> libc::timespec {
    let total = ts.tv_nsec + ns;
    libc::timespec {
        tv_sec: ts.tv_sec + total.div_euclid(1_000_000_000),
        tv_nsec: total.rem_euclid(1_000_000_000) as _,
    }
}

fn elapsed_s(from: libc::timespec, to: libc::timespec) -> f64 {
    (to.tv_sec - from.tv_sec) as f64 + (to.tv_nsec - from.tv_nsec) as f64 * 1e-9
}

/// Sleeps until the absolute monotonic time `deadline` (no drift from relative sleeps).
fn sleep_until(deadline: libc::timespec) {
    loop {
        // SAFETY: valid timespec pointers; TIMER_ABSTIME with CLOCK_MONOTONIC.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &deadline,
                std::ptr::null_mut(),
            )
        };
        if rc != libc::EINTR {
            return;
        }
    }
}

/// Waits for the control thread to end after `stop` was set.
pub fn join(handle: JoinHandle<anyhow::Result<LoopReport>>) -> anyhow::Result<LoopReport> {
    let deadline = std::time::Instant::now() + Duration::from_secs(5);
    while !handle.is_finished() && std::time::Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(5));
    }
    handle
        .join()
        .map_err(|_| anyhow::anyhow!("the control thread panicked"))?
}
