//! Logging the executor to rerun without ever blocking the control thread.
//!
//! The control thread hands `JointState` samples to a [`LogTap`]: a bounded crossbeam
//! channel with a rate limit. A sample is sent with `try_send`; when the logger thread has
//! fallen behind and the channel is full, the sample is dropped and counted. Changes of
//! mode, plan or grip bypass the rate limit so the text log misses none of them (unless
//! dropped). The logger thread (`rerun_logger`, with the `rerun` feature) turns samples into
//! the robot's link transforms, the gripper, the part and time series.

#[cfg(feature = "rerun")]
pub mod rerun_logger;
#[cfg(test)]
mod tests;

use std::thread::JoinHandle;

use cell_config::recording::LogSettings;
use cell_config::robot::{GripperModel, RobotModel};
use cell_ipc::{JointState, LoopTiming};
use crossbeam::channel::{Receiver, Sender, TrySendError, bounded};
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
        let Some(stream) = cell_config::recording::open(settings)? else {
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

/// The control thread's end of the logger channel.
pub struct LogTap {
    sender: Sender<JointState>,
    period_s: f64,
    next_due_s: f64,
    last: Option<Transitions>,
}

/// What makes a sample worth sending at once.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Transitions {
    mode: u32,
    plan: u64,
    attached: u32,
    last_abort: u32,
    done: u64,
}

impl Transitions {
    fn of(state: &JointState) -> Self {
        Self {
            mode: state.mode,
            plan: state.active_plan_id,
            attached: state.part_attached,
            last_abort: state.last_abort,
            done: state.last_completed_plan_id,
        }
    }
}

impl LogTap {
    /// A channel of `capacity` samples, at most `rate_hz` regular samples per second.
    pub fn new(capacity: usize, rate_hz: f64) -> (Self, Receiver<JointState>) {
        let (sender, receiver) = bounded(capacity);
        let tap = Self {
            sender,
            period_s: 1.0 / rate_hz,
            next_due_s: 0.0,
            last: None,
        };
        (tap, receiver)
    }

    /// Offers this tick's state; counts what was sent and what was dropped in `timing`.
    /// Never blocks and never allocates.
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
        match self.sender.try_send(sample) {
            Ok(()) => timing.log_samples += 1,
            Err(TrySendError::Full(_)) => timing.log_dropped += 1,
            // The logger thread has ended (its sink failed): nothing more will be logged.
            Err(TrySendError::Disconnected(_)) => timing.log_dropped += 1,
        }
    }
}
