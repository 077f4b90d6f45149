//! An executor and its simulated arm built from the cell file, as the `executor` binary,
//! the loop benchmark and the tests use them.

use cell_config::CellConfig;
use cell_config::robot::{GripperModel, RobotModel};
use cell_ipc::services::MAX_SEGMENTS_IN_FLIGHT;
use nalgebra::Isometry3;

use super::{Executor, ExecutorSettings};
use crate::driver::{RobotDriver, SimDriver};
use crate::trajectory::JointLimits;

/// The arm's rest pose: flange pointing down above the workspace.
pub const HOME: [f64; 6] = [0.0, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0];

/// The control logic and a simulated IRB140 + 2F-85 at `base`, resting at [`HOME`].
pub fn simulated_arm(
    config: &CellConfig,
    robot: RobotModel,
    base: Isometry3<f64>,
) -> (Executor, SimDriver) {
    let limits = JointLimits {
        lower_rad: robot.lower_limits(),
        upper_rad: robot.upper_limits(),
        velocity_rad_s: robot.velocity_limits(),
    };
    let gripper = GripperModel::new(config.gripper.clone());
    let stop = config.executor.stop_deceleration_fraction;
    let settings = ExecutorSettings {
        path_tolerance_rad: config.executor.path_tolerance_rad,
        continuity_tolerance_rad: config.executor.continuity_tolerance_rad,
        stop_deceleration_rad_s2: config.robot.acceleration_limits_rad_s2.map(|a| a * stop),
        time_scale_rate: stop,
        stroke_m: gripper.stroke_m(),
        queue_capacity: MAX_SEGMENTS_IN_FLIGHT,
    };
    let driver = SimDriver::new(robot, gripper, base, HOME);
    let executor = Executor::new(settings, limits, &driver.state());
    (executor, driver)
}
