//! The hardware boundary (as ros2_control splits hardware from control): the control loop
//! only sees [`RobotDriver`].
//!
//! - [`SimDriver`]: the simulated IRB140, in-process, paced by the loop's own clock.
//! - [`EgmDriver`]: a robot controller over ABB Externally Guided Motion (UDP), which
//!   paces the loop with its messages.
//!
//! Both carry the simulated 2F-85 and part ([`hand::Hand`]: in a physics world, or
//! attached by rule): the gripper is not on EGM.

pub mod egm;
pub mod hand;
pub mod robotiq;
mod sim;

pub use egm::{EgmDriver, NotReady};
pub use sim::SimDriver;

use nalgebra::Isometry3;

/// Joint values, J1 first (rad or rad/s).
pub type Joints = [f64; 6];

/// What the jaws are told to do.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperTarget {
    /// Target opening (m). When closing, the expected part width.
    pub width_m: f64,
    /// Closing on a part: stop at contact and hold it.
    pub close: bool,
}

/// One tick's command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriverCommand {
    pub positions_rad: Joints,
    pub velocities_rad_s: Joints,
    pub gripper: GripperTarget,
}

/// What the driver measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriverState {
    pub positions_rad: Joints,
    pub velocities_rad_s: Joints,
    pub gripper_width_m: f64,
    /// Where the part is (world), when the driver knows.
    pub part_pose: Option<Isometry3<f64>>,
    pub part_attached: bool,
    /// How long the part has been at rest (not held, slower than the cell's rest speeds)
    /// (s); infinite where nothing moves it but the hand (the exact hand, no part).
    pub part_rest_s: f64,
    /// Collisions of the hand with a part it does not hold since the driver began
    /// (physics); the executor faults on each new one.
    pub hand_collisions: u32,
    /// Whether the robot can be commanded; the executor faults when it cannot.
    pub health: DriverHealth,
    /// Whether the gripper can be commanded (always ready when simulated beside the part).
    pub gripper: GripperHealth,
    /// The opening at which closing jaws would meet the part as the simulated world has
    /// it (m); negative when none lies between them.
    pub jaw_contact_width_m: f64,
    /// The robot's own "converged on the target" flag, where it sends one (EGM's
    /// `mciConvergenceMet`); the executor's goal check wants it too.
    pub converged: Option<bool>,
    /// Measured this tick. False when a robot-paced tick ran without the robot's message:
    /// the values are the last ones, and say nothing of where the arm is now.
    pub fresh: bool,
}

/// Whether the robot behind a driver can be commanded, and if not, why.
/// Where the gripper stands, as the driver sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum GripperHealth {
    #[default]
    Ready,
    /// Activating (at start or after a reset): commands wait.
    Activating,
    /// No valid answer within the timeout.
    Silent,
    /// The gripper reported this gFLT code.
    Fault(u8),
    /// The activation or the calibration did not finish in time.
    ActivationFailed,
    /// The gripper reports itself not activated any more (it was power-cycled or reset
    /// by someone else): its stroke and state are unknown until a new activation.
    Deactivated,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DriverHealth {
    #[default]
    Ready,
    /// No message from the robot within the driver's timeout.
    Silent,
    MotorsOff,
    /// The controller's EGM motion is not running (stopped or in error).
    EgmNotRunning,
    /// The controller's RAPID program is stopped.
    RapidStopped,
}

/// What a driver counted of the robot's messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct DriverCounters {
    /// Datagrams that were not a well-formed robot message (ignored).
    pub malformed: u64,
    /// Datagrams from an address other than the robot's (ignored).
    pub foreign: u64,
    /// Robot messages missing from the sequence (lost on the way).
    pub missed: u64,
    /// Ticks run without a robot message (the loop's deadline passed first).
    pub timeouts: u64,
}

/// How a tick began.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum TickStart {
    /// The loop's clock reached the deadline (a clock-paced driver, or a robot-paced one
    /// whose message did not come in time).
    Deadline,
    /// The robot's message arrived, this many of the robot's cycles after the one that
    /// started the last robot tick (more than one when messages were lost on the way).
    Robot { cycles: u32 },
}

/// A robot the executor can drive at a fixed rate.
pub trait RobotDriver: Send {
    /// The latest measurement, without commanding.
    fn state(&self) -> DriverState;

    /// Sends this tick's command, lets `dt_s` pass, and returns the new measurement.
    /// Must not allocate, lock or block: it runs on the control thread.
    fn cycle(&mut self, command: &DriverCommand, dt_s: f64) -> DriverState;

    /// Tells the driver which part rests where (a simulator puts it in its world; a real
    /// cell ignores it).
    fn place_part(&mut self, _part: &cell_sim::PartPlacement) {}

    /// The operator reset the arm: devices that need it start anew (a Robotiq gripper is
    /// activated again). Must not block.
    fn reset(&mut self) {}

    /// True when the robot paces the loop (a tick per robot message).
    fn robot_paced(&self) -> bool {
        false
    }

    /// A robot-paced driver waits here for the robot's next message, until the absolute
    /// monotonic `deadline` at most. Must not allocate.
    fn wait_for_robot(&mut self, _deadline: &libc::timespec) -> TickStart {
        TickStart::Deadline
    }

    fn counters(&self) -> DriverCounters {
        DriverCounters::default()
    }

    /// What the gripper's Modbus link counted, when the arm has a Robotiq gripper.
    fn gripper_counters(&self) -> Option<cell_gripper::client::Counters> {
        None
    }
}
