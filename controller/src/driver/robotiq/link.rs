//! The control thread's end of the gripper thread ([`RobotiqLink`]): it starts the
//! thread, hands it jaw targets and reactivations, and reads its reports, never waiting.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Instant;

use crossbeam::queue::ArrayQueue;

use super::GripperTarget;

use super::device::Gripper;
use super::{GripperHealth, GripperReport, Order, RobotiqSettings};

/// The control thread's end of the gripper thread.
pub struct RobotiqLink {
    orders: Arc<ArrayQueue<Order>>,
    reports: Arc<ArrayQueue<GripperReport>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    latest: GripperReport,
    last_target: Option<GripperTarget>,
    generation: u32,
    /// Orders the full queue refused (the thread far behind).
    pub dropped: u64,
}

/// Orders and reports in flight at most.
const QUEUE: usize = 16;

impl RobotiqLink {
    /// Connects, activates and calibrates the gripper (waiting for it, up to the
    /// activation timeout), then leaves it to its thread. An error says what failed.
    pub fn start(settings: RobotiqSettings) -> anyhow::Result<Self> {
        let mut gripper = Gripper::new(settings);
        let deadline = Instant::now() + gripper.settings.activation_timeout;
        gripper.activate(deadline).map_err(|e| {
            anyhow::anyhow!(
                "the Robotiq gripper on {} did not activate: {e} (is it powered and wired, unit id {}? [gripper.robotiq])",
                gripper.settings.endpoint,
                gripper.settings.unit_id
            )
        })?;
        let orders = Arc::new(ArrayQueue::new(QUEUE));
        let reports = Arc::new(ArrayQueue::new(QUEUE));
        let stop = Arc::new(AtomicBool::new(false));
        gripper.stop = Some(stop.clone());
        let latest = gripper.report();
        let (rx, tx, halt) = (orders.clone(), reports.clone(), stop.clone());
        let thread = std::thread::Builder::new()
            .name("gripper".into())
            .spawn(move || gripper.run(&rx, &tx, &halt))?;
        Ok(Self {
            orders,
            reports,
            stop,
            thread: Some(thread),
            latest,
            last_target: None,
            generation: 0,
            dropped: 0,
        })
    }

    /// Hands a new target over (only when it changed). Does not block or allocate.
    pub fn command(&mut self, target: GripperTarget) {
        if self.last_target == Some(target) {
            return;
        }
        self.last_target = Some(target);
        if self.orders.push(Order::Target(target)).is_err() {
            self.dropped += 1;
        }
    }

    /// Asks for a new activation (a reset after a fault or silence).
    pub fn reactivate(&mut self) {
        self.last_target = None;
        self.generation = self.generation.wrapping_add(1);
        if self
            .orders
            .push(Order::Reactivate(self.generation))
            .is_err()
        {
            self.dropped += 1;
        }
        self.latest.health = GripperHealth::Activating;
        self.latest.generation = self.generation;
    }

    /// The newest report. Does not block or allocate.
    pub fn poll(&mut self) -> GripperReport {
        while let Some(report) = self.reports.pop() {
            if report.generation == self.generation {
                self.latest = report;
            }
        }
        self.latest
    }

    pub fn latest(&self) -> GripperReport {
        self.latest
    }
}

impl Drop for RobotiqLink {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}
