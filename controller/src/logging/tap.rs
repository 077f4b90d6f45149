//! The control thread's side of logging: the [`LogTap`] it hands samples to without ever
//! blocking, the logger thread's [`LogSamples`] that polls them, and the
//! [`LoggerReport`] the logger thread ends with. [`super::start`] makes the pair;
//! [`super::rerun_logger`] reads it.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use cell_ipc::{JointState, LoopTiming};
use crossbeam::queue::ArrayQueue;

/// What the logger thread did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoggerReport {
    pub samples: u64,
    /// Whether the sink failed (logging stopped early).
    pub failed: bool,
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
