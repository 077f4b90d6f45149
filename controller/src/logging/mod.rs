//! Logging the executor to rerun without ever blocking the control thread.
//!
//! The control thread hands `JointState` samples to a [`LogTap`]: a bounded lock-free
//! queue (crossbeam's `ArrayQueue`) with a rate limit, which the logger thread polls. A
//! channel would be simpler but its `try_send` takes a mutex and wakes the receiver with a
//! futex: a lock the real-time thread could wait on. When the logger has fallen behind and
//! the queue is full, the sample is dropped and counted. Changes of
//! mode, plan or grip bypass the rate limit so the text log misses none of them (unless
//! dropped). The logger thread (`rerun_logger`, with the `rerun` feature) turns samples into
//! the robot's link transforms, the gripper, the part and time series.

#[cfg(feature = "rerun")]
pub mod rerun_logger;
#[cfg(test)]
mod tests;

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use cell_ipc::{JointState, LoopTiming};
use cell_recording::LogSettings;
use cell_robot::{GripperModel, RobotModel};
use crossbeam::queue::ArrayQueue;
use nalgebra::Isometry3;

/// What the logger thread did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoggerReport {
    pub samples: u64,
    /// Whether the sink failed (logging stopped early).
    pub failed: bool,
}

/// A running logger: the tap for the control thread and the logger thread's handle.
pub struct Logging {
    pub tap: LogTap,
    pub thread: JoinHandle<LoggerReport>,
}

/// Opens the sink of `settings` and starts the logger thread of arm `arm` for a loop at
/// `loop_rate_hz`; `None` with the `none` sink (or a build without rerun, with a warning).
pub fn start(
    settings: &LogSettings,
    arm: &str,
    robot: &RobotModel,
    gripper: &GripperModel,
    base: Isometry3<f64>,
    loop_rate_hz: f64,
) -> anyhow::Result<Option<Logging>> {
    #[cfg(feature = "rerun")]
    {
        let Some(stream) = cell_recording::open(settings)? else {
            return Ok(None);
        };
        let (tap, samples) = LogTap::new(
            settings.queue_capacity,
            settings.state_rate_hz.min(loop_rate_hz),
        );
        let scene = rerun_logger::ArmScene {
            arm: arm.to_string(),
            robot: robot.clone(),
            gripper: gripper.clone(),
            base,
        };
        let thread = rerun_logger::spawn(stream, scene, samples)?;
        Ok(Some(Logging { tap, thread }))
    }
    #[cfg(not(feature = "rerun"))]
    {
        let _ = (arm, robot, gripper, base, loop_rate_hz);
        if settings.is_enabled() {
            eprintln!("warning: built without the `rerun` feature; nothing is logged");
        }
        Ok(None)
    }
}

/// The queue between the control thread and the logger thread: lock-free, polled by the
/// logger, so handing a sample over never takes a lock or wakes a thread.
struct TapQueue {
    samples: ArrayQueue<JointState>,
    /// Set when the control thread drops its tap: the logger drains and ends.
    closed: AtomicBool,
}

/// How often the logger thread looks for samples.
const POLL_PERIOD: Duration = Duration::from_millis(10);

/// The logger thread's end of the tap.
pub struct LogSamples {
    queue: Arc<TapQueue>,
}

impl LogSamples {
    /// The next sample, waiting for one; `None` once the tap is dropped and all is read.
    pub fn next(&self) -> Option<JointState> {
        loop {
            if let Some(sample) = self.queue.samples.pop() {
                return Some(sample);
            }
            if self.queue.closed.load(Ordering::Acquire) {
                // A last sample may have landed between the pop and the flag.
                return self.queue.samples.pop();
            }
            std::thread::sleep(POLL_PERIOD);
        }
    }

    /// What is queued now, without waiting.
    pub fn try_iter(&self) -> impl Iterator<Item = JointState> + '_ {
        std::iter::from_fn(|| self.queue.samples.pop())
    }
}

/// The control thread's end of the logger queue.
pub struct LogTap {
    queue: Arc<TapQueue>,
    period_s: f64,
    next_due_s: f64,
    last: Option<Transitions>,
}

impl Drop for LogTap {
    fn drop(&mut self) {
        self.queue.closed.store(true, Ordering::Release);
    }
}

/// What makes a sample worth sending at once.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Transitions {
    mode: u32,
    plan: u64,
    attached: u32,
    last_abort: u32,
    aborted: u64,
    done: u64,
}

impl Transitions {
    fn of(state: &JointState) -> Self {
        Self {
            mode: state.mode,
            plan: state.active_plan_id,
            attached: state.part_attached,
            last_abort: state.last_abort,
            aborted: state.last_aborted_plan_id,
            done: state.last_completed_plan_id,
        }
    }
}

impl LogTap {
    /// A queue of `capacity` samples, at most `rate_hz` regular samples per second.
    pub fn new(capacity: usize, rate_hz: f64) -> (Self, LogSamples) {
        let queue = Arc::new(TapQueue {
            samples: ArrayQueue::new(capacity.max(1)),
            closed: AtomicBool::new(false),
        });
        let tap = Self {
            queue: queue.clone(),
            period_s: 1.0 / rate_hz,
            next_due_s: 0.0,
            last: None,
        };
        (tap, LogSamples { queue })
    }

    /// Offers this tick's state; counts what was sent and what was dropped in `timing`.
    /// Never blocks, never locks and never allocates.
    pub fn offer(&mut self, state: &JointState, timing: &mut LoopTiming) {
        let transitions = Transitions::of(state);
        let changed = self.last != Some(transitions);
        if !changed && state.time_s < self.next_due_s {
            return;
        }
        self.last = Some(transitions);
        if state.time_s >= self.next_due_s {
            // Due times advance on a fixed grid, so the rate holds on average.
            self.next_due_s = (self.next_due_s + self.period_s).max(state.time_s);
        }
        let mut sample = *state;
        sample.timing = *timing;
        // A full queue means the logger has fallen behind (or ended): drop and count.
        match self.queue.samples.push(sample) {
            Ok(()) => timing.log_samples += 1,
            Err(_) => timing.log_dropped += 1,
        }
    }
}
