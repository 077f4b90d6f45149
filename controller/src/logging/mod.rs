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
mod tap;
#[cfg(test)]
mod tests;

use std::thread::JoinHandle;

use cell_recording::LogSettings;
use cell_robot::{GripperModel, RobotModel};
use nalgebra::Isometry3;

pub use tap::{LogSamples, LogTap, LoggerReport};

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
