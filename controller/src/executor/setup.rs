//! An executor and its simulated arm built from the cell file, as the `executor` binary,
//! the loop benchmark and the tests use them.

use cell_config::CellConfig;
use cell_config::robot::{GripperModel, RobotModel};
use cell_ipc::services::MAX_SEGMENTS_IN_FLIGHT;
use nalgebra::Isometry3;

use super::control_loop::ChannelSizes;
use super::{Executor, ExecutorSettings};
use crate::driver::{RobotDriver, SimDriver};
use crate::trajectory::{Continuity, MotionLimits};

/// The arm's rest pose: flange pointing down above the workspace.
pub const HOME: [f64; 6] = [0.0, 0.0, 0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0];

/// How far beyond the gripper's reach a part pose may lie (m): a part may rest a little
/// outside what the arm can take, never kilometres away.
const PART_REACH_MARGIN_M: f64 = 0.25;

/// Segments the executor keeps queued ahead of the active one.
pub const QUEUE_CAPACITY: usize = MAX_SEGMENTS_IN_FLIGHT;

/// Commands handed to the control thread and not yet answered.
const COMMANDS_IN_FLIGHT: usize = 16;

/// What every segment for an arm at `base` must stay within (the URDF's position and
/// speed limits, the cell file's acceleration limits, timing caps, the stroke, the reach).
pub fn motion_limits(
    config: &CellConfig,
    robot: &RobotModel,
    gripper: &GripperModel,
    base: &Isometry3<f64>,
) -> MotionLimits {
    let b = base.translation.vector;
    MotionLimits {
        lower_rad: robot.lower_limits(),
        upper_rad: robot.upper_limits(),
        velocity_rad_s: robot.velocity_limits(),
        acceleration_rad_s2: config.robot.acceleration_limits_rad_s2,
        max_duration_s: config.executor.max_segment_duration_s,
        min_interval_s: config.executor.min_waypoint_interval_s,
        stroke_m: gripper.stroke_m(),
        base_m: [b.x, b.y, b.z],
        part_reach_m: robot.flange_reach_bound_m()
            + config.gripper.tcp_offset_m
            + PART_REACH_MARGIN_M,
        rest_velocity_rad_s: config.executor.velocity_continuity_tolerance_rad_s,
    }
}

/// The control logic's settings from the cell file.
pub fn executor_settings(config: &CellConfig, robot: &RobotModel) -> ExecutorSettings {
    let e = &config.executor;
    let stop = e.stop_deceleration_fraction;
    ExecutorSettings {
        path_tolerance_rad: e.path_tolerance_rad,
        continuity: Continuity {
            position_rad: e.continuity_tolerance_rad,
            velocity_rad_s: e.velocity_continuity_tolerance_rad_s,
        },
        stop_deceleration_rad_s2: config.robot.acceleration_limits_rad_s2.map(|a| a * stop),
        time_scale_rate: stop,
        stroke_m: config.gripper.stroke_m,
        lower_rad: robot.lower_limits(),
        upper_rad: robot.upper_limits(),
        queue_capacity: QUEUE_CAPACITY,
        underrun_timeout_s: e.underrun_timeout_s,
    }
}

/// How many inputs may be in flight between the executor's threads.
pub fn channel_sizes() -> ChannelSizes {
    ChannelSizes {
        segments: 2 * MAX_SEGMENTS_IN_FLIGHT,
        commands: COMMANDS_IN_FLIGHT,
        executor_queue: QUEUE_CAPACITY,
    }
}

/// The control logic and a simulated IRB140 + 2F-85 at `base`, resting at [`HOME`].
pub fn simulated_arm(
    config: &CellConfig,
    robot: RobotModel,
    base: Isometry3<f64>,
) -> (Executor, SimDriver) {
    let settings = executor_settings(config, &robot);
    let gripper = GripperModel::new(config.gripper.clone());
    let driver = SimDriver::new(robot, gripper, base, HOME);
    let executor = Executor::new(settings, &driver.state());
    (executor, driver)
}
