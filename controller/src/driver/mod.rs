//! The hardware boundary (as ros2_control splits hardware from control): the control loop
//! only sees [`RobotDriver`]. [`SimDriver`] simulates the IRB140 and the 2F-85; a real
//! ABB EGM driver would implement the same trait.

mod sim;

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
}

/// A robot the executor can drive at a fixed rate.
pub trait RobotDriver: Send {
    /// The latest measurement, without commanding.
    fn state(&self) -> DriverState;

    /// Sends this tick's command, lets `dt_s` pass, and returns the new measurement.
    /// Must not allocate, lock or block: it runs on the control thread.
    fn cycle(&mut self, command: &DriverCommand, dt_s: f64) -> DriverState;

    /// Tells the driver where the part rests (a simulator puts it in its scene; a real
    /// robot ignores it).
    fn place_part(&mut self, _pose: Isometry3<f64>) {}
}
