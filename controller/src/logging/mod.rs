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

use cell_ipc::{JointState, LoopTiming};
use crossbeam::channel::{Receiver, Sender, TrySendError, bounded};

/// What the logger thread did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoggerReport {
    pub samples: u64,
    /// Whether the sink failed (logging stopped early).
    pub failed: bool,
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
